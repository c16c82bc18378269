"""The bipeds' synthesis and walk: IPOPT solve times of the default gait (issue #15's targets: RABBIT 1.5 s,
three-link 0.5 s) and real-time factors in MuJoCo (RK4, 0.5 ms): the loop's steps in C around the VHC controller
as MuJoCo's own C callback, that callback under the Python loop, and a Python callback of the same compiled C;
medians of several runs, as tables.

Run: .venv/bin/python benchmarks/bench_bipeds.py [--repeats 3] [--steps 10]
Each robot's default gait (0.5 m steps at 0.6 m/s) is solved `--repeats` times after the NLP is built (the
first solve, unmeasured), walked once unmeasured (the controller's C is compiled then), then walked
`--repeats` times from +15 % off its cycle.
"""
from __future__ import annotations

import argparse
import statistics
import time

from walkover.physics.biped import walk_biped
from walkover.synthesis.biped import default_spec, synthesize_biped

ROBOTS = ("threelink", "rabbit", "acrobot")  # the acrobot walks the compass gait


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--steps", type=int, default=10)
    a = ap.parse_args()
    gaits = {}
    print(f"{'robot':10s} {'median IPOPT solve (s)':>22s} {'target (s)':>10s} {'iterations':>10s} {'runs':>4s}")
    for name in ROBOTS:
        spec = default_spec(name)
        gaits[name] = synthesize_biped(name, spec)
        solves = [synthesize_biped(name, spec).solver for _ in range(a.repeats)]
        target = {"rabbit": "1.5", "threelink": "0.5"}.get(name, "")
        print(f"{name:10s} {statistics.median(x['solve_seconds'] for x in solves):22.3f} {target:>10s} "
              f"{solves[0]['iterations']:10d} {a.repeats:4d}")
    print()
    print(f"{'robot':10s} {'loop':>10s} {'steps':>5s} {'simulated (s)':>13s} {'median wall (s)':>15s} "
          f"{'real-time factor':>16s} {'runs':>4s}")
    for name in ROBOTS:
        g = gaits[name]
        for native in (True, "callback", False):
            walk_biped(g, 2, native=native)
            runs = []
            for _ in range(a.repeats):
                t0 = time.perf_counter()
                r = walk_biped(g, a.steps, start_scale=1.15, native=native)
                runs.append((time.perf_counter() - t0, r.sim_seconds))
            wall = statistics.median(w for w, _ in runs)
            sim = statistics.median(s for _, s in runs)
            kind = {True: "C steps", "callback": "C callback"}.get(native, "Python") if r.native else "Python"
            print(f"{name:10s} {kind:>10s} {a.steps:5d} {sim:13.2f} {wall:15.2f} "
                  f"{statistics.median(s / w for w, s in runs):15.2f}x {a.repeats:4d}")


if __name__ == "__main__":
    main()
