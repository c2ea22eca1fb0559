#!/usr/bin/env python3
"""Write N random SIRAC-like scenarios (seeded, deterministic) into cases/, the same family
as the simulator's property test (crates/paradyn-sim/tests/peaks.rs): pilot chute at
release, a timer that releases it with a charge, a rocket-extracted drag chute; every value
drawn around the paper's, ISA with ground elevation and temperature offset, half of them
with a two-row wind table. B is drawn in [4/3, 4] so that the jerk has a supremum.

Usage: python3 make_cases.py [N] [SEED]     (defaults 20, 2026)
Then:  for c in cases/*.json; do ../.venv/bin/python ../paradyn_ref.py $c > out/$(basename $c); done
"""
import json
import os
import random
import sys

here = os.path.dirname(os.path.abspath(__file__))
n = int(sys.argv[1]) if len(sys.argv) > 1 else 20
rng = random.Random(int(sys.argv[2]) if len(sys.argv) > 2 else 2026)
u = rng.uniform


def chute(name, area, c):
    s = u(*area)
    return {"name": name, "mass": f"{u(0.01, 0.15) * s ** 0.5} kg", "area": f"{s} m2", "cd": u(0.45, 0.8),
            "added_mass_coefficient": u(0.1, 0.7),
            "filling": {"a": u(0.0, 1.0), "b": u(4.0 / 3.0, 4.0), "c": u(*c)}}


os.makedirs(os.path.join(here, "cases"), exist_ok=True)
for k in range(n):
    d = {
        "name": f"random SIRAC-like drop {k:02d}",
        "release": {"altitude": f"{u(250, 900)} m", "velocity": f"{u(25, 90)} m/s", "angle": f"{u(-10, 10)} deg"},
        "atmosphere": {"model": "isa", "ground_elevation": f"{u(0, 2000)} m", "temperature_offset": f"{u(-20, 20)} K"},
        "store": {"mass": f"{u(50, 250)} kg", "area": f"{u(0.02, 0.2)} m2", "cd": u(0.15, 0.5)},
        "parachutes": [chute("pilot", (1.0, 4.0), (2.0, 7.0)), chute("drag", (20.0, 70.0), (1.5, 5.0))],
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
        d["wind"] = [{"height": "0 m", "speed": f"{u(-12, 12)} m/s"},
                     {"height": f"{u(50, 400)} m", "speed": f"{u(-15, 15)} m/s"}]
    with open(os.path.join(here, "cases", f"r{k:02d}.json"), "w") as f:
        json.dump(d, f, indent=1)
        f.write("\n")
