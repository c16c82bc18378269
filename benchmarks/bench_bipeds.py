"""The bipeds' walk in MuJoCo (RK4, 0.5 ms, the VHC controller as a Python callback of compiled C): real-time
factors, medians of several walks, as a table.

Run: .venv/bin/python benchmarks/bench_bipeds.py [--repeats 3] [--steps 10]
Each robot's default gait (0.5 m steps at 0.6 m/s) is synthesized once, walked once unmeasured (the
controller's C is compiled then), then walked `--repeats` times from +15 % off its cycle.
"""
from __future__ import annotations

import argparse
import statistics
import time

from walkover.gait.biped import BipedSpec
from walkover.physics.biped import walk_biped
from walkover.synthesis.biped import synthesize_biped

ROBOTS = (("threelink", 0.05), ("rabbit", 0.05), ("acrobot", -0.05))  # (robot, clearance): the compass gait scuffs


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--steps", type=int, default=10)
    a = ap.parse_args()
    print(f"{'robot':10s} {'steps':>5s} {'simulated (s)':>13s} {'median wall (s)':>15s} {'real-time factor':>16s} {'runs':>4s}")
    for name, clearance in ROBOTS:
        g = synthesize_biped(name, BipedSpec(0.5, 0.6, clearance=clearance))
        walk_biped(g, 2)
        runs = []
        for _ in range(a.repeats):
            t0 = time.perf_counter()
            r = walk_biped(g, a.steps, start_scale=1.15)
            runs.append((time.perf_counter() - t0, r.sim_seconds))
        wall = statistics.median(w for w, _ in runs)
        sim = statistics.median(s for _, s in runs)
        print(f"{name:10s} {a.steps:5d} {sim:13.2f} {wall:15.2f} {statistics.median(s / w for w, s in runs):15.2f}x "
              f"{a.repeats:4d}")


if __name__ == "__main__":
    main()
