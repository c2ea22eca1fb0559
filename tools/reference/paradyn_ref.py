#!/usr/bin/env python3
"""Independent Python reference implementation of the paradyn flight model.

Implements the model of docs/model.md (from the project's physics contract) (planar point-mass store + parachutes with
added mass, Cartesian state (x, h, vx, vh)), integrated piecewise between
breakpoints with scipy's DOP853.

Usage:  python paradyn_ref.py CASE.json [--rtol 1e-12] [--atol 1e-12] [--samples 2000]
Prints a JSON summary on stdout.
"""
import argparse
import json
import math
import sys

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import minimize_scalar

# --------------------------------------------------------------------------
# Constants (MODEL.md)
G0 = 9.80665
T0 = 288.15
P0 = 101325.0
LAPSE = 0.0065
R_AIR = 287.05287
H_TROP = 11000.0
H_TOP = 20000.0
T_TROP = T0 - LAPSE * H_TROP
P_TROP = P0 * (T_TROP / T0) ** (G0 / (LAPSE * R_AIR))

# --------------------------------------------------------------------------
# Units
UNITS = {
    "length": {"m": 1.0, "km": 1000.0, "ft": 0.3048},
    "speed": {"m/s": 1.0, "km/h": 1000.0 / 3600.0, "kn": 1852.0 / 3600.0, "ft/s": 0.3048},
    "mass": {"kg": 1.0, "g": 1e-3, "lb": 0.45359237},
    "area": {"m2": 1.0, "ft2": 0.3048 ** 2},
    "force": {"N": 1.0, "kN": 1000.0, "lbf": 4.4482216152605},
    "time": {"s": 1.0, "ms": 1e-3},
    "angle": {"rad": 1.0, "deg": math.pi / 180.0},
    "temperature": {"K": 1.0},
    "density": {"kg/m3": 1.0},
}


def q(value, dim):
    """Parse a quantity: bare number (SI) or "number unit" string."""
    if isinstance(value, bool):
        raise ValueError(f"bad quantity {value!r}")
    if isinstance(value, (int, float)):
        return float(value)
    if not isinstance(value, str):
        raise ValueError(f"bad quantity {value!r}")
    parts = value.strip().split()
    if len(parts) == 1:
        return float(parts[0])
    if len(parts) != 2:
        raise ValueError(f"bad quantity {value!r}")
    num, unit = parts
    table = UNITS[dim]
    if unit not in table:
        raise ValueError(f"unit {unit!r} is not a {dim} unit (in {value!r})")
    return float(num) * table[unit]


def num(value):
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"expected a bare number, got {value!r}")
    return float(value)


# --------------------------------------------------------------------------
# Atmosphere and wind. Both are evaluated "per band": the heights at which
# the right-hand side is not smooth (wind knots, tropopause) split the
# vertical into bands; within one integration piece the formula of one band
# is used (extended analytically a hair beyond its ends), and crossing a band
# boundary is a breakpoint.

class Atmosphere:
    def __init__(self, spec):
        spec = spec or {"model": "isa"}
        self.model = spec.get("model", "isa")
        if self.model == "isa":
            self.elev = q(spec.get("ground_elevation", 0.0), "length")
            self.dT = q(spec.get("temperature_offset", 0.0), "temperature")
        elif self.model == "constant":
            self.rho_c = q(spec["density"], "density")
        else:
            raise ValueError(f"unknown atmosphere model {self.model!r}")

    def breaks(self):
        """Heights above ground where rho is not smooth."""
        if self.model == "isa":
            return [H_TROP - self.elev]
        return []

    def rho(self, h, rep):
        """(rho, drho/dh) at height h using the layer containing height rep."""
        if self.model == "constant":
            return self.rho_c, 0.0
        z = h + self.elev
        zr = rep + self.elev
        if zr < H_TROP:
            tstd = T0 - LAPSE * z
            p = P0 * (tstd / T0) ** (G0 / (LAPSE * R_AIR))
            t = tstd + self.dT
            r = p / (R_AIR * t)
            dr = r * (-G0 / (R_AIR * tstd) + LAPSE / t)
            return r, dr
        if zr > H_TOP:
            raise ValueError("altitude above 20 km: outside the ISA model")
        p = P_TROP * math.exp(-G0 * (z - H_TROP) / (R_AIR * T_TROP))
        t = T_TROP + self.dT
        r = p / (R_AIR * t)
        return r, -r * G0 / (R_AIR * T_TROP)


class Wind:
    def __init__(self, spec):
        self.h = []
        self.w = []
        if spec:
            pts = sorted((q(p["height"], "length"), q(p["speed"], "speed")) for p in spec)
            self.h = [p[0] for p in pts]
            self.w = [p[1] for p in pts]
            if len(set(self.h)) != len(self.h):
                raise ValueError("duplicate wind heights")

    def breaks(self):
        return list(self.h)

    def wind(self, h, rep):
        """(w, dw/dh) at h using the table segment containing height rep."""
        n = len(self.h)
        if n == 0:
            return 0.0, 0.0
        if n == 1 or rep <= self.h[0]:
            return self.w[0], 0.0
        if rep >= self.h[-1]:
            return self.w[-1], 0.0
        j = int(np.searchsorted(self.h, rep)) - 1
        s = (self.w[j + 1] - self.w[j]) / (self.h[j + 1] - self.h[j])
        return self.w[j] + s * (h - self.h[j]), s

    def at(self, h):
        if not self.h:
            return 0.0
        return float(np.interp(h, self.h, self.w))


# --------------------------------------------------------------------------
# Scenario

class Chute:
    def __init__(self, spec):
        self.name = spec["name"]
        self.mass = q(spec["mass"], "mass")
        self.S = q(spec["area"], "area")
        self.cd = num(spec["cd"])
        self.cds = self.cd * self.S
        self.k = num(spec.get("added_mass_coefficient", 0.0))
        f = spec.get("filling", {})
        self.A = num(f.get("a", 1.0))
        self.B = num(f.get("b", 2.0))
        self.C = num(f.get("c", 1.0))
        if self.B < 1:
            raise ValueError("filling constant B must be >= 1")


class Scenario:
    def __init__(self, d):
        self.name = d.get("name", "")
        rel = d["release"]
        self.h0 = q(rel["altitude"], "length")
        self.v0 = q(rel["velocity"], "speed")
        self.theta0 = q(rel.get("angle", 0.0), "angle")
        self.atm = Atmosphere(d.get("atmosphere"))
        self.wind = Wind(d.get("wind"))
        st = d["store"]
        self.ms = q(st["mass"], "mass")
        self.cds_s = num(st["cd"]) * q(st["area"], "area")
        self.chutes = [Chute(c) for c in d.get("parachutes", [])]
        self.chute_index = {c.name: i for i, c in enumerate(self.chutes)}
        if len(self.chute_index) != len(self.chutes):
            raise ValueError("duplicate parachute names")
        self.rate_term = bool(d.get("model", {}).get("added_mass_rate_term", True))
        self.events = []
        names = set()
        for i, e in enumerate(d.get("sequence", [])):
            trg = e["trigger"]
            ev = {"index": i, "name": e.get("name", f"event{i}"), "actions": []}
            if "time" in trg:
                ev["kind"] = "time"
                ev["time"] = q(trg["time"], "time")
            elif "after" in trg:
                ev["kind"] = "after"
                ev["ref"] = trg["after"]
                ev["delay"] = q(trg.get("delay", 0.0), "time")
            elif "height_below" in trg:
                ev["kind"] = "height"
                ev["height"] = q(trg["height_below"], "length")
            else:
                raise ValueError(f"unknown trigger {trg!r}")
            for a in e.get("actions", []):
                if "deploy" in a:
                    if a["deploy"] not in self.chute_index:
                        raise ValueError(f"unknown parachute {a['deploy']!r}")
                    ev["actions"].append(("deploy", self.chute_index[a["deploy"]],
                                          q(a.get("line_stretch_delay", 0.0), "time")))
                elif "release" in a:
                    if a["release"] not in self.chute_index:
                        raise ValueError(f"unknown parachute {a['release']!r}")
                    ev["actions"].append(("release", self.chute_index[a["release"]]))
                elif "impulse" in a:
                    im = a["impulse"]
                    ev["actions"].append(("impulse", q(im["force"], "force"),
                                          q(im["duration"], "time"),
                                          q(im.get("angle", 0.0), "angle")))
                else:
                    raise ValueError(f"unknown action {a!r}")
            if ev["name"] in names:
                raise ValueError(f"duplicate event name {ev['name']!r}")
            names.add(ev["name"])
            self.events.append(ev)
        for ev in self.events:
            if ev["kind"] == "after" and ev["ref"] not in names:
                raise ValueError(f"event {ev['name']!r} refers to unknown event {ev['ref']!r}")
        # band boundaries (heights above ground where the rhs is not smooth)
        hb = sorted(set(b for b in self.wind.breaks() + self.atm.breaks() if b > 1e-9))
        self.hbreaks = hb


# --------------------------------------------------------------------------
# Dynamics for a frozen configuration ("snapshot")

class Snap:
    """Immutable configuration valid over one integration piece."""

    def __init__(self, sc, chute_states, impulses, band):
        self.sc = sc
        # chute_states: list of (status, t_s, t_f); status in
        # packed / deployed (waiting for line stretch) / filling / open / released
        self.cs = [tuple(c) for c in chute_states]
        self.imp = [tuple(i) for i in impulses]  # (F, delta)
        self.band = band  # (lo, hi)
        lo, hi = band
        if math.isinf(lo) and math.isinf(hi):
            self.rep = 0.0
        elif math.isinf(lo):
            self.rep = hi - 1.0
        elif math.isinf(hi):
            self.rep = lo + 1.0
        else:
            self.rep = 0.5 * (lo + hi)
        m = sc.ms
        for ch, (st, _, _) in zip(sc.chutes, self.cs):
            if st != "released":
                m += ch.mass
        self.m = m
        self.Tpar = sum(F * math.cos(d) for F, d in self.imp)
        self.Tperp = -sum(F * math.sin(d) for F, d in self.imp)

    def evaluate(self, t, y, full=False):
        sc = self.sc
        x, h, vx, vh = y
        rho, drho = sc.atm.rho(h, self.rep)
        w, dw = sc.wind.wind(h, self.rep)
        ux, uh = vx - w, vh
        Va = math.hypot(ux, uh)
        if Va > 0.0:
            ex, eh = ux / Va, uh / Va
        else:
            ex, eh = 1.0, 0.0
        nx, nh = -eh, ex
        wdot = dw * vh
        cds_tot = sc.cds_s
        ma = 0.0
        mad = 0.0
        per = []
        for ch, (st, ts, tf) in zip(sc.chutes, self.cs):
            if st == "filling":
                tau = max((t - ts) / tf, 0.0)
                sstar = ch.A * tau ** ch.B + (1.0 - ch.A) * tau * tau
                dsstar = (ch.A * ch.B * tau ** (ch.B - 1.0) + 2.0 * (1.0 - ch.A) * tau) / tf
            elif st == "open":
                sstar, dsstar = 1.0, 0.0
            else:
                per.append(None)
                continue
            cds = ch.cds * sstar
            dcds = ch.cds * dsstar
            c15 = cds ** 1.5
            mai = ch.k * rho * c15
            madi = ch.k * (drho * vh * c15 + 1.5 * rho * math.sqrt(cds) * dcds)
            cds_tot += cds
            ma += mai
            mad += madi
            per.append((cds, mai, madi))
        q_dyn = 0.5 * rho * Va * Va
        D = q_dyn * cds_tot
        m = self.m
        rate = mad * Va if sc.rate_term else 0.0
        apar = (self.Tpar - D - m * G0 * eh - rate + ma * wdot * ex) / (m + ma)
        aperp = (self.Tperp - m * G0 * ex) / m
        ax = apar * ex + aperp * nx
        ah = apar * eh + aperp * nh
        if not full:
            return ax, ah
        loads = []
        for p in per:
            if p is None:
                loads.append(0.0)
            else:
                cds, mai, madi = p
                Fi = q_dyn * cds + (madi * Va if sc.rate_term else 0.0) + mai * (apar - wdot * ex)
                loads.append(Fi)
        return {"ax": ax, "ah": ah, "apar": apar, "aperp": aperp, "Va": Va, "rho": rho,
                "loads": loads, "m": m, "ma": ma, "w": w}

    def rhs(self, t, y):
        ax, ah = self.evaluate(t, y)
        return [y[2], y[3], ax, ah]


# --------------------------------------------------------------------------
# Simulation

TTOL = 1e-12  # breakpoints closer than this (s) are the same instant


def choose_band(hbreaks, h, vh, tol=1e-8):
    """Band (lo, hi) of the height breakpoints the store is in / moving into."""
    below = [b for b in hbreaks if b < h - tol]
    above = [b for b in hbreaks if b > h + tol]
    at = [b for b in hbreaks if abs(b - h) <= tol]
    lo = below[-1] if below else -math.inf
    hi = above[0] if above else math.inf
    if at:
        if vh > 0:
            lo = at[0]
        else:
            hi = at[0]
    return lo, hi


class Simulation:
    def __init__(self, sc, rtol=1e-12, atol=1e-12, tmax=1e5):
        self.sc = sc
        self.rtol = rtol
        self.atol = atol
        self.tmax = tmax

    def run(self):
        sc = self.sc
        n = len(sc.chutes)
        cst = [["packed", None, None] for _ in range(n)]
        self.fill_info = [None] * n
        impulses = []  # [F, delta, t_end]
        fired = {}     # event name -> time
        self.fired_order = []  # (time, event, state snapshot after instant)
        pending_fill = {}  # chute idx -> t_s
        pending_fill_end = {}  # chute idx -> t_end
        segments = []
        t = 0.0
        th = sc.theta0
        y = np.array([0.0, sc.h0, sc.v0 * math.cos(th), sc.v0 * math.sin(th)])
        if sc.h0 <= 0:
            raise ValueError("release altitude must be above ground")
        height_pending = {ev["index"] for ev in sc.events if ev["kind"] == "height"}
        self.event_records = {}

        def air_speed(y):
            w = sc.wind.at(y[1])
            return math.hypot(y[2] - w, y[3])

        def start_fill(i, t, y):
            V0 = air_speed(y)
            if V0 <= 0:
                raise ValueError(f"parachute {sc.chutes[i].name}: zero airspeed at fill start")
            tf = sc.chutes[i].C * math.sqrt(sc.chutes[i].S) / V0
            cst[i] = ["filling", t, tf]
            pending_fill_end[i] = t + tf
            self.fill_info[i] = {"fill_start_time": t, "fill_start_velocity": V0,
                                 "fill_start_altitude": float(y[1]),
                                 "fill_time": tf, "fill_end_time": t + tf,
                                 "deploy_time": self.fill_info[i]["deploy_time"] if self.fill_info[i] else None}

        def event_time(ev):
            if ev["name"] in fired:
                return None
            if ev["kind"] == "time":
                return ev["time"]
            if ev["kind"] == "after":
                if ev["ref"] in fired:
                    return fired[ev["ref"]] + ev["delay"]
                return None
            return None

        def process_instant(t, y, height_hits):
            # 1. fills that end now
            for i, te in list(pending_fill_end.items()):
                if te <= t + TTOL:
                    if cst[i][0] == "filling":
                        cst[i][0] = "open"
                    del pending_fill_end[i]
            # 2. impulses that end now
            impulses[:] = [im for im in impulses if im[2] > t + TTOL]
            # 3. fills that start now
            for i, ts in list(pending_fill.items()):
                if ts <= t + TTOL:
                    del pending_fill[i]
                    if cst[i][0] == "deployed":
                        start_fill(i, t, y)
            # 4. events, in sequence order, including chained zero-delay ones
            any_fired = False
            while True:
                due = []
                for ev in sc.events:
                    if ev["name"] in fired:
                        continue
                    if ev["kind"] == "height":
                        if ev["index"] in height_hits:
                            due.append(ev)
                    else:
                        te = event_time(ev)
                        if te is not None and te <= t + TTOL:
                            due.append(ev)
                if not due:
                    break
                ev = min(due, key=lambda e: e["index"])
                fired[ev["name"]] = t
                height_pending.discard(ev["index"])
                any_fired = True
                changes = False
                for a in ev["actions"]:
                    if a[0] == "deploy":
                        i, dl = a[1], a[2]
                        if cst[i][0] != "packed":
                            raise ValueError(f"parachute {sc.chutes[i].name} deployed twice or after release")
                        cst[i] = ["deployed", None, None]
                        self.fill_info[i] = {"deploy_time": t}
                        changes = True
                        if dl <= TTOL:
                            start_fill(i, t, y)
                        else:
                            pending_fill[i] = t + dl
                    elif a[0] == "release":
                        i = a[1]
                        if cst[i][0] == "released":
                            raise ValueError(f"parachute {sc.chutes[i].name} released twice")
                        cst[i] = ["released", None, None]
                        pending_fill.pop(i, None)
                        pending_fill_end.pop(i, None)
                        changes = True
                    elif a[0] == "impulse":
                        F, dur, d = a[1], a[2], a[3]
                        if dur > TTOL:
                            impulses.append([F, d, t + dur])
                self.event_records[ev["name"]] = {
                    "name": ev["name"], "fired": True, "time": t, "altitude": float(y[1]),
                    "velocity": float(math.hypot(y[2], y[3])), "airspeed": air_speed(y)}
                self.fired_order.append({"time": t, "index": ev["index"], "name": ev["name"],
                                         "changes": changes,
                                         "state": [c[0] for c in cst]})
            return any_fired

        # events at t = 0: height triggers already satisfied
        hits0 = {ev["index"] for ev in sc.events if ev["kind"] == "height" and sc.h0 <= ev["height"]}
        process_instant(t, y, hits0)

        impact = None
        nseg_guard = 0
        while impact is None:
            nseg_guard += 1
            if nseg_guard > 100000:
                raise RuntimeError("too many segments")
            # next scheduled breakpoint
            cands = list(pending_fill.values()) + list(pending_fill_end.values()) + [im[2] for im in impulses]
            for ev in sc.events:
                te = event_time(ev)
                if te is not None:
                    cands.append(te)
            cands = [c for c in cands if c > t + TTOL]
            t_next = min(cands) if cands else self.tmax
            if t_next > self.tmax:
                t_next = self.tmax
            band = choose_band(sc.hbreaks, y[1], y[3])
            snap = Snap(sc, cst, [(im[0], im[1]) for im in impulses], band)
            evfuns = []
            kinds = []

            def ground(t_, y_):
                return y_[1]
            ground.terminal = True
            ground.direction = -1
            evfuns.append(ground)
            kinds.append(("ground", None))
            for idx in sorted(height_pending):
                H = sc.events[idx]["height"]
                if H <= 0:
                    continue
                f = (lambda H_: (lambda t_, y_: y_[1] - H_))(H)
                f.terminal = True
                f.direction = -1
                evfuns.append(f)
                kinds.append(("height", idx))
            lo, hi = band
            if not math.isinf(lo) and lo > 0:
                f = (lambda b: (lambda t_, y_: y_[1] - b))(lo)
                f.terminal = True
                f.direction = -1
                evfuns.append(f)
                kinds.append(("band", lo))
            if not math.isinf(hi):
                f = (lambda b: (lambda t_, y_: y_[1] - b))(hi)
                f.terminal = True
                f.direction = 1
                evfuns.append(f)
                kinds.append(("band", hi))
            sol = solve_ivp(snap.rhs, (t, t_next), y, method="DOP853", rtol=self.rtol,
                            atol=self.atol, dense_output=True, events=evfuns)
            if sol.status < 0:
                raise RuntimeError(sol.message)
            t1 = float(sol.t[-1])
            y1 = sol.y[:, -1].copy()
            if t1 > t:
                segments.append({"t0": t, "t1": t1, "sol": sol.sol, "snap": snap})
            if sol.status == 1:
                # which events are at this point (ties are possible)
                hits = set()
                is_ground = False
                for k, (kind, val) in enumerate(kinds):
                    hit = len(sol.t_events[k]) > 0 and abs(sol.t_events[k][-1] - t1) <= TTOL
                    if kind == "ground" and (hit or (abs(y1[1]) < 1e-9 and y1[3] < 0)):
                        is_ground = True
                    if kind == "height":
                        H = sc.events[val]["height"]
                        if hit or (abs(y1[1] - H) < 1e-9 and y1[3] < 0):
                            hits.add(val)
                if is_ground:
                    impact = (t1, y1)
                    break
                t, y = t1, y1
                process_instant(t, y, hits)
            else:
                t, y = t1, y1
                if t >= self.tmax:
                    raise RuntimeError("no ground impact before tmax")
                process_instant(t, y, set())
        self.segments = segments
        self.impact = impact
        self.fired = fired
        self.final_state = [c[0] for c in cst]
        return self

    # ---------------------------------------------------------------- peaks
    def sup(self, func, nsamp):
        """Supremum of func(snap, t, y) over all segments, including one-sided
        limits at segment ends.  Returns (value, time)."""
        best_v, best_t = -math.inf, None
        for seg in self.segments:
            t0, t1, sol, snap = seg["t0"], seg["t1"], seg["sol"], seg["snap"]
            ts = np.linspace(t0, t1, nsamp + 1)
            ys = sol(ts)
            vals = np.array([func(snap, ts[k], ys[:, k]) for k in range(len(ts))])
            cands = [(vals[0], ts[0]), (vals[-1], ts[-1])]
            for k in range(1, len(ts) - 1):
                if vals[k] > vals[k - 1] and vals[k] >= vals[k + 1]:
                    r = minimize_scalar(lambda s: -func(snap, s, sol(s)), bounds=(ts[k - 1], ts[k + 1]),
                                        method="bounded", options={"xatol": 1e-12, "maxiter": 500})
                    v = -r.fun
                    if v >= vals[k]:
                        cands.append((v, float(r.x)))
                    else:
                        cands.append((vals[k], ts[k]))
            for v, tt in cands:
                if v > best_v:
                    best_v, best_t = float(v), float(tt)
        return best_v, best_t

    def summary(self, nsamp=2000):
        sc = self.sc
        ti, yi = self.impact
        wi = sc.wind.at(0.0)
        out = {"name": sc.name}
        out["impact"] = {
            "time": float(ti),
            "velocity": float(math.hypot(yi[2], yi[3])),
            "vertical_velocity": float(yi[3]),
            "horizontal_velocity": float(yi[2]),
            "airspeed": float(math.hypot(yi[2] - wi, yi[3])),
            "range": float(yi[0]),
            "height_residual": float(yi[1]),
        }
        # parachutes
        chs = []
        for i, ch in enumerate(sc.chutes):
            fi = self.fill_info[i] or {}
            rec = {"name": ch.name,
                   "deploy_time": fi.get("deploy_time"),
                   "fill_start_time": fi.get("fill_start_time"),
                   "fill_start_velocity": fi.get("fill_start_velocity"),
                   "fill_start_altitude": fi.get("fill_start_altitude"),
                   "fill_time": fi.get("fill_time"),
                   "fill_end_time": fi.get("fill_end_time"),
                   "fully_open_before_impact": bool(fi.get("fill_end_time") is not None
                                                    and fi["fill_end_time"] <= ti),
                   "peak_load": None, "peak_load_time": None, "peak_load_g": None}
            if fi.get("fill_start_time") is not None:
                v, tt = self.sup(lambda snap, t, y, i=i: snap.evaluate(t, y, full=True)["loads"][i], nsamp)
                rec["peak_load"] = v
                rec["peak_load_time"] = tt
                # system mass at the peak (use the segment whose start is <= tt)
                m = None
                for seg in self.segments:
                    if seg["t0"] <= tt <= seg["t1"]:
                        m = seg["snap"].m
                        if tt < seg["t1"]:
                            break
                rec["peak_load_g"] = v / (m * G0)
            chs.append(rec)
        out["parachutes"] = chs

        def nfac(snap, t, y):
            ax, ah = snap.evaluate(t, y)
            return math.hypot(ax, ah + G0) / G0
        v, tt = self.sup(nfac, nsamp)
        out["peak_load_factor"] = {"value": v, "time": tt}

        # jerk inside smooth segments (central differences of a(t) on the dense output)
        best_j, best_jt = -math.inf, None
        for seg in self.segments:
            t0, t1, sol, snap = seg["t0"], seg["t1"], seg["sol"], seg["snap"]
            if t1 - t0 < 1e-6:
                continue
            dt = min(1e-5, (t1 - t0) / 10)

            def jf(s):
                s = min(max(s, t0 + dt), t1 - dt)
                a1 = np.array(snap.evaluate(s + dt, sol(s + dt)))
                a0 = np.array(snap.evaluate(s - dt, sol(s - dt)))
                return float(np.hypot(*(a1 - a0)) / (2 * dt))
            ts = np.linspace(t0 + dt, t1 - dt, min(nsamp, 400) + 1)
            vals = np.array([jf(s) for s in ts])
            k = int(np.argmax(vals))
            cand = [(vals[k], ts[k])]
            if 0 < k < len(ts) - 1:
                r = minimize_scalar(lambda s: -jf(s), bounds=(ts[k - 1], ts[k + 1]), method="bounded",
                                    options={"xatol": 1e-9})
                cand.append((-r.fun, float(r.x)))
            for vv, tt2 in cand:
                if vv > best_j:
                    best_j, best_jt = float(vv), float(tt2)
        out["peak_jerk_smooth"] = {"value": best_j, "time": best_jt,
                                   "note": "sup of |da/dt| inside smooth segments (finite differences); "
                                           "steps in a (impulses, end of filling, release) are jumps, excluded"}

        # events
        evs = []
        for ev in sc.events:
            if ev["name"] in self.event_records:
                evs.append(self.event_records[ev["name"]])
            else:
                evs.append({"name": ev["name"], "fired": False, "time": None, "altitude": None,
                            "velocity": None})
        evs.sort(key=lambda e: (math.inf if e["time"] is None else e["time"]))
        out["events"] = evs

        # stages and terminal velocities at ground density
        rho0, _ = sc.atm.rho(0.0, 0.0)
        boundaries = [(0.0, None, ["packed"] * len(sc.chutes))]
        for rec in self.fired_order:
            if rec["changes"] and rec["time"] <= ti:
                if boundaries and abs(boundaries[-1][0] - rec["time"]) <= TTOL:
                    names = boundaries[-1][1] or []
                    boundaries[-1] = (rec["time"], names + [rec["name"]], rec["state"])
                else:
                    boundaries.append((rec["time"], [rec["name"]], rec["state"]))
        stages = []
        for k, (t0, names, state) in enumerate(boundaries):
            t1 = boundaries[k + 1][0] if k + 1 < len(boundaries) else ti
            if t1 - t0 <= TTOL and k + 1 < len(boundaries):
                continue
            m = sc.ms
            cds = sc.cds_s
            dep, packed = [], []
            for ch, s in zip(sc.chutes, state):
                if s == "released":
                    continue
                m += ch.mass
                if s == "packed":
                    packed.append(ch.name)
                else:
                    dep.append(ch.name)
                    cds += ch.cds
            stages.append({"start_time": t0, "end_time": float(t1), "started_by": names,
                           "deployed": dep, "packed": packed, "mass": m, "drag_area": cds,
                           "terminal_velocity_ground": (math.sqrt(2 * m * G0 / (rho0 * cds))
                                                        if rho0 * cds > 0 else None)})
        out["terminal_velocity_ground"] = stages
        out["ground_density"] = rho0
        out["notes"] = ["snatch force needs line elasticity; not modelled",
                        "peak_load_g = peak_load / (m g) with m the system mass at the peak"]
        out["numerics"] = {"method": "DOP853", "rtol": self.rtol, "atol": self.atol,
                           "segments": len(self.segments), "samples_per_segment": nsamp}
        return out


def simulate_file(path, rtol=1e-12, atol=1e-12, nsamp=2000):
    with open(path) as f:
        d = json.load(f)
    sc = Scenario(d)
    sim = Simulation(sc, rtol=rtol, atol=atol).run()
    return sim.summary(nsamp)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("case")
    ap.add_argument("--rtol", type=float, default=1e-12)
    ap.add_argument("--atol", type=float, default=1e-12)
    ap.add_argument("--samples", type=int, default=2000)
    a = ap.parse_args(argv)
    out = simulate_file(a.case, a.rtol, a.atol, a.samples)
    json.dump(out, sys.stdout, indent=2)
    sys.stdout.write("\n")


if __name__ == "__main__":
    main()
