"""A Monte Carlo as 16 shards on dask.distributed, merged, checked against one process.

    python examples/python/dask_monte_carlo.py [SAMPLES] [SCHEDULER_ADDRESS]

Without an address a LocalCluster on this machine is started; give a scheduler address
(tcp://host:8786) to run the same shards on a real cluster. Sample i draws from its own random
stream, so shard a..b flies exactly samples a..b of the whole run and the merged result equals
the single-process result exactly.
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

import paradyn

ROOT = Path(__file__).resolve().parents[2]
SCENARIO = str(ROOT / "configs" / "sirac.json")
DISPERSIONS = [
    {"path": "store.mass", "distribution": "normal", "sd": "1 %"},
    {"path": "store.cd", "distribution": "normal", "sd": "5 %"},
    {"path": "parachutes.drag.cd", "distribution": "normal", "sd": "5 %"},
    {"path": "parachutes.drag.filling.c", "distribution": "normal", "sd": "10 %"},
    {"path": "sequence.timer1.trigger.time", "distribution": "uniform", "half_width": "20 ms"},
    {"path": "release.velocity", "distribution": "uniform", "half_width": "2 m/s"},
]
LIMITS = {"max_impact_velocity": "7 m/s", "max_opening_load": {"drag": "45 kN"}}


def shard(a: int, b: int, samples: int, seed: int) -> paradyn.MonteCarloPart:
    """Fly samples a..b (runs on a dask worker)."""
    return paradyn.monte_carlo(SCENARIO, DISPERSIONS, samples, seed, limits=LIMITS, sample_range=(a, b))


def bounds(samples: int, shards: int) -> list[tuple[int, int]]:
    return [(k * samples // shards, (k + 1) * samples // shards) for k in range(shards)]


def run(samples: int = 100_000, shards: int = 16, seed: int = 1, address: str | None = None, workers: int = 2) -> dict:
    from dask.distributed import Client, LocalCluster

    cluster = None
    if address is None:
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None)
        address = cluster.scheduler_address
    try:
        with Client(address) as client:
            t0 = time.perf_counter()
            futures = [client.submit(shard, a, b, samples, seed, pure=False) for a, b in bounds(samples, shards)]
            parts = client.gather(futures)
            merged = paradyn.merge_monte_carlo(parts)
            t_dask = time.perf_counter() - t0
    finally:
        if cluster is not None:
            cluster.close()
    t0 = time.perf_counter()
    single = paradyn.monte_carlo(SCENARIO, DISPERSIONS, samples, seed, limits=LIMITS)
    t_single = time.perf_counter() - t0
    return {"merged": merged, "single": single, "identical": merged == single, "t_dask": t_dask, "t_single": t_single}


if __name__ == "__main__":
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 100_000
    addr = sys.argv[2] if len(sys.argv) > 2 else None
    r = run(n, address=addr)
    print(r["merged"]["findings"][-1])
    print(f"16 shards on dask: {r['t_dask']:.1f} s; one process: {r['t_single']:.1f} s")
    print("merged == single-process:", r["identical"])
    sys.exit(0 if r["identical"] else 1)
