"""Speed of paradyn.simulate from Python against the Rust per-flight cost, and side by side
against the same drop modelled in RocketPy when it is installed (pip install rocketpy; skipped
with a message otherwise). Usage: python examples/python/benchmark.py [FLIGHTS]"""
from __future__ import annotations

import json
import logging
import os
import statistics
import subprocess
import sys
import time
import warnings
from pathlib import Path

import paradyn

ROOT = Path(__file__).resolve().parents[2]
SIRAC = ROOT / "configs" / "sirac.json"


def per_call(f, n: int, rounds: int = 5) -> float:
    """Best of `rounds` mean CPU times of this thread over n calls: time.thread_time, so that
    the time the process waits for a core on a busy machine does not count (the flights run on
    the calling thread, the Rust ones too)."""
    f()
    best = float("inf")
    for _ in range(rounds):
        t0 = time.thread_time()
        for _ in range(n):
            f()
        best = min(best, (time.thread_time() - t0) / n)
    return best


def costs(py_summary: float, py_traj: float, rust: float, rust_mc: float) -> dict:
    """The timings (s) in µs, the Python/Rust ratio, the overhead and the issue's target
    (``simulate`` costs at most 2x the Rust flight plus at most 50 µs)."""
    return {
        "python_simulate_summary_only_us": round(py_summary * 1e6, 1),
        "python_simulate_with_trajectory_us": round(py_traj * 1e6, 1),
        "rust_per_flight_us": round(rust * 1e6, 1),
        "rust_monte_carlo_per_sample_us": round(rust_mc * 1e6, 1),
        "ratio_python_over_rust": round(py_summary / rust, 3),
        "python_overhead_us": round((py_summary - rust) * 1e6, 1),
        "target": "python <= 2 x rust + 50 us",
        "target_met": py_summary <= 2 * rust + 50e-6,
    }


def main(n: int = 300) -> None:
    s = paradyn.load(SIRAC)
    # The Rust per-flight cost: the same summary-only flight flown n times inside Rust, nothing
    # converted for Python (one call: its own overhead is 1/n of one call's); its rounds
    # alternate with the Python calls' (best of 7 each), so that both see the same machine.
    py_summary = rust = float("inf")
    for _ in range(7):
        py_summary = min(py_summary, per_call(lambda: paradyn.simulate(s, trajectory=False), n, rounds=1))
        rust = min(rust, per_call(lambda: paradyn._native.fly_repeatedly(s, n), 1, rounds=1) / n)
    py_traj = per_call(lambda: paradyn.simulate(s), n)
    # Also a flights-only Monte Carlo of (almost) the nominal case on one rayon thread, per
    # sample, statistics included (the reference this script used before; dearer than a flight).
    code = (
        "import paradyn, time\n"
        "d = [{'path': 'store.mass', 'distribution': 'normal', 'sd': '0.001 %'}]\n"
        f"paradyn.monte_carlo({str(SIRAC)!r}, d, 200, 1)\n"
        f"t = time.perf_counter(); paradyn.monte_carlo({str(SIRAC)!r}, d, {5 * n}, 1)\n"
        f"print((time.perf_counter() - t) / {5 * n})\n"
    )
    env = {**os.environ, "RAYON_NUM_THREADS": "1"}
    rust_mc = float(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, env=env).stdout)
    print(json.dumps(costs(py_summary, py_traj, rust, rust_mc), indent=1))
    try:
        import rocketpy  # noqa: F401
    except ImportError:
        print("RocketPy is not installed: no side-by-side RocketPy timing (pip install rocketpy).")
        return
    side_by_side(s)


# The standard case (configs/sirac.json) in RocketPy, as close as RocketPy (1.x) allows. RocketPy's
# model is SIMPLER, so the comparison is generous to RocketPy: it has no canopy filling (each
# canopy is at full drag area the instant it deploys), no added-mass rate term (only a constant
# hemispheroid added mass, its own default: 0.34 kg pilot, 46.6 kg drag chute at sea level, against
# paradyn's k·ρ·(CdS)^1.5 of 0.44 kg and 135 kg at full open), no pyrotechnic impulses (400 N ×
# 0.05 s at timer1, 200 N × 0.1 s at the rocket: 20 N·s each), one constant mass, and no release of
# a canopy — the free fall 9–12.5 s is a third "parachute" whose drag area is the store's own.
# Under a parachute RocketPy drops the body drag, so the store's CdS is added to each canopy's.
RPY_STORE_CDS = 0.2 * 0.037          # store Cd × area, m2
RPY_PILOT_CDS = 0.5 * 2.26           # 1.13 m2, from release (0 s) to timer1 (9 s)
RPY_DRAG_CDS = 0.75 * 40.5           # 30.375 m2, from line stretch (12 s + 0.5 s) to the ground
RPY_MASS = 70.0 + 3.6                # store + drag chute (the pilot's 0.5 kg, gone at 9 s, is left out)
RPY_RELEASE = (1500 * 0.3048, 41.15)  # 457.2 m, 41.15 m/s horizontal


def rocketpy_drop():
    """(environment, rocket, fly) for the standard drop in RocketPy; fly() runs one Flight."""
    import numpy as np
    from rocketpy import Environment, Flight, PointMassRocket

    env = Environment(gravity=9.80665, latitude=0.0, longitude=0.0, elevation=0.0)
    env.set_atmospheric_model(type="standard_atmosphere")  # ISA, no wind
    rocket = PointMassRocket(radius=(0.037 / np.pi) ** 0.5, mass=RPY_MASS,
                             center_of_mass_without_motor=0.0, power_off_drag=0.2, power_on_drag=0.2)
    # RocketPy's triggers see pressure, height and state but not time: every canopy triggers at
    # release and its lag is the timer. RocketPy warns that the phases start together and
    # separates them by 1e-7 s; the resulting phases are pilot 0 s, free fall 9 s, drag 12.5 s.
    at_release = lambda p, h, y: True  # noqa: E731
    rocket.add_parachute("pilot", cd_s=RPY_PILOT_CDS + RPY_STORE_CDS, trigger=at_release,
                         sampling_rate=100, lag=0.0)
    rocket.add_parachute("free fall", cd_s=RPY_STORE_CDS, trigger=at_release,
                         sampling_rate=100, lag=9.0)
    rocket.add_parachute("drag", cd_s=RPY_DRAG_CDS + RPY_STORE_CDS, trigger=at_release,
                         sampling_rate=100, lag=12.5)
    h0, v0 = RPY_RELEASE
    # [t, x, y, z, vx, vy, vz, e0, e1, e2, e3, w1, w2, w3]: released level at h0, flying +x.
    start = [0.0, 0.0, 0.0, h0, v0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]

    def fly():
        return Flight(rocket, env, rail_length=1.0, inclination=0.0, heading=90.0,
                      initial_solution=start, simulation_mode="3 DOF")

    return env, rocket, fly


def side_by_side(s, rounds: int = 7, rpy_flights: int = 10, py_flights: int = 200) -> None:
    """Times RocketPy Flight (construction and solve) and paradyn.simulate (summary only) in
    alternating rounds in this one process, by this thread's CPU time (as ``per_call``);
    reports the medians over the rounds."""
    import numpy as np
    import rocketpy

    logging.getLogger("rocketpy").setLevel(logging.ERROR)  # the simultaneous-phase warnings
    warnings.filterwarnings("ignore", module="rocketpy")
    _, _, fly = rocketpy_drop()
    f = fly()
    sol = np.asarray(f.solution)
    ref = paradyn.simulate(s, trajectory=False).summary["impact"]
    rpy = {"time": float(f.t_final), "velocity": float(np.hypot(np.hypot(sol[-1, 4], sol[-1, 5]), sol[-1, 6])),
           "range": float(sol[-1, 1])}
    rpy_t, py_t = [], []
    for _ in range(rounds):
        t0 = time.thread_time()
        for _ in range(rpy_flights):
            fly()
        rpy_t.append((time.thread_time() - t0) / rpy_flights)
        t0 = time.thread_time()
        for _ in range(py_flights):
            paradyn.simulate(s, trajectory=False)
        py_t.append((time.thread_time() - t0) / py_flights)
    rpy_med, py_med = statistics.median(rpy_t), statistics.median(py_t)
    version = getattr(rocketpy, "__version__", None)
    if version is None:
        from importlib.metadata import version as _v
        version = _v("rocketpy")
    print(json.dumps({
        "rocketpy_version": version,
        "rocketpy_model": "simpler than paradyn's: no canopy filling, constant added mass only, no "
                          "impulses, constant mass (generous to RocketPy)",
        "impact_paradyn": {k: round(ref[k], 3) for k in ("time", "velocity", "range")},
        "impact_rocketpy": {k: round(v, 3) for k, v in rpy.items()},
        "rounds": rounds,
        "rocketpy_flight_median_us": round(rpy_med * 1e6, 1),
        "paradyn_simulate_summary_only_median_us": round(py_med * 1e6, 1),
        "speedup_paradyn_over_rocketpy": round(rpy_med / py_med, 1),
        "target_speedup": 500,
    }, indent=1))


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 300)
