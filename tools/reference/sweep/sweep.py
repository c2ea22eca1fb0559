#!/usr/bin/env python3
"""A random sweep of model-2 scenarios against the independent reference (issue 11's kind of
sweep, kept in the repository so that it can be run again at any time).

Each scenario is a random SIRAC-like drop (the family of ../random/make_cases.py) with model 2's
features drawn at random too: a release heading, half of the cases with a two- or three-row
direction-form wind table (veering with height), clusters of 1–3 canopies, a reefed drag chute
(one or two stages, some with their own filling constants), the fill-distance law, and one case
in six released from 2500–5000 m (the stiff descent). The reference is ../paradyn_ref.py (scipy
DOP853 at rtol = atol = 1e-12); paradyn runs at its default tolerance. Quantities are compared at
the tolerances of the CLI reference test (tests/cli/simulate.rs): 2e-6 relative for impact time,
velocity, downrange and crossrange (the crossrange relative to the range), landing east/north
(relative to the range), fill starts, stage starts and event times; 4e-6 for peak loads and the
peak load factor. A failure is also compared at rtol = atol = 1e-8 (printed beside it), so
that a difference that shrinks with the tolerance can be told from one that does not.

Usage: python3 tools/reference/sweep/sweep.py PARADYN_BINARY [N] [SEED] [WORKDIR]
       (defaults 60, 1225, target/reference-sweep; the reference outputs are cached in WORKDIR
       by case content, so a second run against another binary reruns only paradyn)
Needs numpy and scipy for the reference (tools/reference/run.sh makes tools/reference/.venv);
the reference runs under the Python running this script. Exits 1 if any comparison fails.
"""
import concurrent.futures as cf
import hashlib
import json
import os
import random
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
REF = os.path.join(HERE, "..", "paradyn_ref.py")


def scenario(rng, k):
    u = rng.uniform

    def filling():
        f = {"a": u(0.0, 1.0), "b": u(4.0 / 3.0, 4.0), "c": u(1.5, 5.0)}
        return f

    def chute(name, area, c, count):
        s = u(*area) / count
        f = filling()
        f["c"] = u(*c)
        return {"name": name, "count": count, "mass": f"{u(0.01, 0.15) * s ** 0.5} kg", "area": f"{s} m2",
                "cd": u(0.45, 0.8), "added_mass_coefficient": u(0.1, 0.7), "filling": f}

    high = rng.random() < 1.0 / 6.0
    pilot = chute("pilot", (1.0, 4.0), (2.0, 7.0), rng.choice([1, 1, 2]))
    drag = chute("drag", (20.0, 70.0), (1.5, 5.0), rng.choice([1, 1, 2, 3]))
    if rng.random() < 0.3:
        drag["filling"]["law"] = "distance"
    r = rng.random()
    if r < 0.25:
        drag["reefing"] = [{"drag_area_ratio": u(0.08, 0.5), "disreef_after": f"{u(0.2, 1.5)} s"}]
    elif r < 0.4:
        r1 = u(0.08, 0.3)
        t1 = u(0.2, 0.8)
        drag["reefing"] = [{"drag_area_ratio": r1, "disreef_after": f"{t1} s"},
                           {"drag_area_ratio": u(r1 + 0.1, 0.7), "disreef_after": f"{t1 + u(0.2, 1.0)} s"}]
    if "reefing" in drag and rng.random() < 0.4:
        drag["reefing"][0]["filling"] = filling()
    d = {
        "name": f"model-2 sweep drop {k:03d}",
        "release": {"altitude": f"{u(2500, 5000) if high else u(250, 900)} m", "velocity": f"{u(25, 90)} m/s",
                    "angle": f"{u(-10, 10)} deg", "heading": f"{u(0, 360)} deg"},
        "atmosphere": {"model": "isa", "ground_elevation": f"{u(0, 2000)} m", "temperature_offset": f"{u(-20, 20)} K"},
        "store": {"mass": f"{u(50, 250)} kg", "area": f"{u(0.02, 0.2)} m2", "cd": u(0.15, 0.5)},
        "parachutes": [pilot, drag],
        "sequence": [
            {"name": "release", "trigger": {"time": "0 s"},
             "actions": [{"deploy": "pilot", "line_stretch_delay": f"{u(0, 0.1)} s"}]},
            {"name": "timer1", "trigger": {"time": f"{u(3, 10)} s"},
             "actions": [{"release": "pilot"},
                         {"impulse": {"force": f"{u(100, 600)} N", "duration": f"{u(0.03, 0.2)} s",
                                      "angle": f"{u(0, 5)} deg"}}]},
            {"name": "rocket", "trigger": {"after": "timer1", "delay": f"{u(1, 4)} s"},
             "actions": [{"deploy": "drag", "line_stretch_delay": f"{u(0.3, 0.8)} s"},
                         {"impulse": {"force": f"{u(0, 300)} N", "duration": f"{u(0.05, 0.2)} s",
                                      "angle": f"{u(0, 5)} deg"}}]},
        ],
    }
    if rng.random() < 0.5:
        rows = [{"height": "0 m", "speed": f"{u(0, 12)} m/s", "direction": f"{u(0, 360)} deg"}]
        h = 0.0
        for _ in range(rng.choice([1, 2])):
            h += u(50, 400)
            rows.append({"height": f"{h} m", "speed": f"{u(0, 15)} m/s", "direction": f"{u(0, 360)} deg"})
        d["wind"] = rows
    return d


def reference(path, cache):
    key = hashlib.sha256(open(path, "rb").read()).hexdigest()[:16]
    out = os.path.join(cache, key + ".json")
    if not os.path.exists(out):
        p = subprocess.run([sys.executable, REF, path], capture_output=True, text=True)
        if p.returncode != 0:
            return None, p.stderr.strip().splitlines()[-1:] or ["reference failed"]
        with open(out + ".tmp", "w") as f:
            f.write(p.stdout)
        os.replace(out + ".tmp", out)
    with open(out) as f:
        return json.load(f), None


def compare(got, ref):
    """[(label, paradyn, reference, relative difference, tolerance)]"""
    rows = []

    def cmp(label, a, b, tol, scale=None):
        if a is None and b is None:
            return
        if a is None or b is None:
            rows.append((label, a, b, float("inf"), tol))
            return
        rows.append((label, a, b, abs(a - b) / max(abs(b) if scale is None else scale, 1e-9), tol))

    gi, ri = got["impact"], ref["impact"]
    rng_scale = max(ri["range"], 1.0)
    cmp("impact.time", gi["time"], ri["time"], 2e-6)
    cmp("impact.velocity", gi["velocity"], ri["velocity"], 2e-6)
    cmp("impact.downrange", gi.get("downrange"), ri["downrange"], 2e-6, rng_scale)
    cmp("impact.crossrange", gi.get("crossrange"), ri["crossrange"], 2e-6, rng_scale)
    for k in ("east", "north"):
        cmp(f"impact.{k}", gi.get(k), ri.get(k), 2e-6, rng_scale)
    for pg, pr in zip(got["parachutes"], ref["parachutes"]):
        for k in ("fill_start_time", "fill_start_velocity"):
            cmp(f"{pr['name']}.{k}", pg.get(k), pr.get(k), 2e-6)
        cmp(f"{pr['name']}.peak_load", pg.get("peak_load"), pr.get("peak_load"), 4e-6)
        for sg, sr in zip(pg.get("stages", []), pr.get("stages", [])):
            for k in ("start_time", "start_velocity"):
                cmp(f"{pr['name']}.stages[{sr['number']}].{k}", sg.get(k), sr.get(k), 2e-6)
    lf = ref.get("peak_load_factor")
    if isinstance(lf, dict):
        lf = lf.get("value")
    cmp("peak_load_factor", got.get("peak_load_factor"), lf, 4e-6)
    by_name = {e["name"]: e for e in ref.get("events", [])}
    for eg in got.get("events", []):
        er = by_name.get(eg["name"])
        if er is not None and (er.get("time") is not None or eg.get("time") is not None):
            cmp(f"event {eg['name']}.time", eg.get("time"), er.get("time"), 2e-6)
    return rows


def main():
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    exe = os.path.abspath(sys.argv[1])
    n = int(sys.argv[2]) if len(sys.argv) > 2 else 60
    seed = int(sys.argv[3]) if len(sys.argv) > 3 else 1225
    work = sys.argv[4] if len(sys.argv) > 4 else os.path.join(HERE, "..", "..", "..", "target", "reference-sweep")
    cases, cache = os.path.join(work, "cases"), os.path.join(work, "ref")
    os.makedirs(cases, exist_ok=True)
    os.makedirs(cache, exist_ok=True)
    rng = random.Random(seed)
    paths = []
    for k in range(n):
        p = os.path.join(cases, f"s{seed}_{k:03d}.json")
        with open(p, "w") as f:
            json.dump(scenario(rng, k), f, indent=1)
            f.write("\n")
        paths.append(p)
    with cf.ThreadPoolExecutor(max_workers=os.cpu_count() or 2) as pool:
        refs = list(pool.map(lambda p: reference(p, cache), paths))
    failed, worst = 0, {}
    for p, (ref, err) in zip(paths, refs):
        name = os.path.basename(p)
        if ref is None:
            print(f"{name}: the reference failed: {err[0]}")
            failed += 1
            continue
        run = subprocess.run([exe, "simulate", p, "--format", "json"], capture_output=True, text=True)
        if run.returncode != 0:
            print(f"{name}: paradyn failed (exit {run.returncode}): {run.stderr.strip()}")
            failed += 1
            continue
        tight = None
        for label, a, b, d, tol in compare(json.loads(run.stdout), ref):
            kind = label.split(".")[-1] if "." in label else label
            if d > worst.get(kind, (0.0,))[0]:
                worst[kind] = (d, tol, name, label)
            if d > tol:
                # The same comparison at rtol = atol = 1e-8, to tell a difference that shrinks
                # with the tolerance (the default's accuracy on an ill-conditioned quantity)
                # from one that does not (a defect); the failure counts either way.
                if tight is None:
                    t = subprocess.run([exe, "simulate", p, "--format", "json", "--set", "solver.rtol=1e-8",
                                        "--set", "solver.atol=1e-8"], capture_output=True, text=True)
                    tight = {r[0]: r[3] for r in compare(json.loads(t.stdout), ref)} if t.returncode == 0 else {}
                at8 = tight.get(label)
                note = f"; at rtol 1e-8: {at8:.1e}" if at8 is not None else ""
                print(f"{name}: FAIL {label}: paradyn {a} reference {b} rel {d:.3e} > {tol:.0e}{note}")
                failed += 1
    print(f"{n} cases (seed {seed}); worst relative differences:")
    for kind, (d, tol, name, label) in sorted(worst.items(), key=lambda kv: -kv[1][0] / kv[1][1]):
        print(f"  {kind:22s} {d:.2e} (tolerance {tol:.0e})  {name} {label}")
    print("FAILED" if failed else "all within tolerance")
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
