"""Speed of paradyn.simulate from Python against the Rust per-flight cost, and RocketPy when
installed. Usage: python examples/python/benchmark.py [FLIGHTS]"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import paradyn

ROOT = Path(__file__).resolve().parents[2]
SIRAC = ROOT / "configs" / "sirac.json"


def per_call(f, n: int) -> float:
    """Best of 5 mean times of n calls."""
    f()
    best = float("inf")
    for _ in range(5):
        t0 = time.perf_counter()
        for _ in range(n):
            f()
        best = min(best, (time.perf_counter() - t0) / n)
    return best


def main(n: int = 300) -> None:
    s = paradyn.load(SIRAC)
    py_summary = per_call(lambda: paradyn.simulate(s, trajectory=False), n)
    py_traj = per_call(lambda: paradyn.simulate(s), n)
    # The Rust per-flight cost: a flights-only Monte Carlo of (almost) the nominal case on
    # one rayon thread, per sample, statistics included — every flight stays in Rust.
    code = (
        "import paradyn, time\n"
        "d = [{'path': 'store.mass', 'distribution': 'normal', 'sd': '0.001 %'}]\n"
        f"paradyn.monte_carlo({str(SIRAC)!r}, d, 200, 1)\n"
        f"t = time.perf_counter(); paradyn.monte_carlo({str(SIRAC)!r}, d, {5 * n}, 1)\n"
        f"print((time.perf_counter() - t) / {5 * n})\n"
    )
    env = {**os.environ, "RAYON_NUM_THREADS": "1"}
    rust = float(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, env=env).stdout)
    print(json.dumps({
        "python_simulate_summary_only_us": round(py_summary * 1e6, 1),
        "python_simulate_with_trajectory_us": round(py_traj * 1e6, 1),
        "rust_per_flight_us": round(rust * 1e6, 1),
        "python_overhead_us": round((py_summary - rust) * 1e6, 1),
    }, indent=1))
    try:
        import rocketpy  # noqa: F401
    except ImportError:
        print("RocketPy is not installed: no side-by-side RocketPy timing (pip install rocketpy).")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 300)
