#!/usr/bin/env python3
"""High drops for the stiffly stable descent (ROS34PW2 in long last pieces, issue 12): the
twenty random SIRAC-like drops of ../random/cases/ released from a seeded uniform 2500–6000 m
above ground instead, so that the fully open descent lasts minutes and the simulator finishes
it with its Rosenbrock stepper. Everything else in each case is unchanged.

Usage: python3 make_cases.py [SEED]     (default 1215)
Then:  for c in cases/*.json; do ../.venv/bin/python ../paradyn_ref.py $c > out/$(basename $c); done
"""
import glob
import json
import os
import random
import sys

here = os.path.dirname(os.path.abspath(__file__))
rng = random.Random(int(sys.argv[1]) if len(sys.argv) > 1 else 1215)
for path in sorted(glob.glob(os.path.join(here, "..", "random", "cases", "*.json"))):
    with open(path) as f:
        d = json.load(f)
    d["name"] = d["name"].replace("random", "high random")
    d["release"]["altitude"] = f"{rng.uniform(2500, 6000)} m"
    with open(os.path.join(here, "cases", os.path.basename(path)), "w") as f:
        json.dump(d, f, indent=1)
        f.write("\n")
