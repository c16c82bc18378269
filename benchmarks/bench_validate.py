"""Real-time factor of `walkover validate` (controller in the loop, exact impacts, GRF every step).

Run: .venv/bin/python benchmarks/bench_validate.py [--repeats 5] [--steps 10]
Medians of repeated runs of the beta = 45 deg J2 gait, as a table.
"""
from __future__ import annotations

import argparse
import statistics

from walkover.params import Params
from walkover.runner import run
from walkover.synthesis import synthesize


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--steps", type=int, default=10)
    a = ap.parse_args()
    gait = synthesize(Params(), 45, "J2")
    run(gait, steps=1)  # compile the controller once
    print("| integrator | timestep (s) | control callback | median real-time factor | median physics steps/s | "
          "fixed-point rel. error | runs |")
    print("|---|---|---|---|---|---|---|")
    cases = (("rk4", 5e-4, True), ("rk4", 5e-4, False), ("euler", 5e-4, True), ("rk4", 1e-3, True))
    for integ, h, native in cases:
        rtf, sps, err = [], [], []
        for _ in range(a.repeats):
            r = run(gait, steps=a.steps, integrator=integ, timestep=h, native=native)
            rtf.append(r.real_time_factor)
            sps.append(r.physics_steps / r.wall_seconds)
            err.append(abs(r.impacts[-1].theta_dot_minus / gait.theta_dot_b - 1))
        kind = "native" if native else "Python"
        print(f"| {integ} | {h:g} | {kind} | {statistics.median(rtf):.1f}x | {statistics.median(sps):,.0f} | "
              f"{statistics.median(err):.1e} | {a.repeats} |")


if __name__ == "__main__":
    main()
