"""Real-time factor of `walkover validate` (controller in the loop, exact impacts, GRF every step).

Run: .venv/bin/python benchmarks/bench_validate.py [--repeats 5] [--steps 10]
Medians of repeated runs of the beta = 45 deg J2 gait on the pin, and of the pin-free gait on
MuJoCo's frictional contact (mu = 0.6), as two tables.
"""
from __future__ import annotations

import argparse
import statistics

from walkover.physics.runner import run
from walkover.synthesis.synthesize import synthesize, synthesize_pin_free
from walkover.theory.params import Params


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
    free = synthesize_pin_free(Params(), friction=0.6)
    print("\n| frictional contact, pin-free gait | timestep (s) | control callback | median real-time factor | "
          "fixed-point rel. error (last impact) | runs |")
    print("|---|---|---|---|---|---|")
    for h, native in ((1e-4, True), (1e-4, False), (2.5e-4, True)):
        rtf, err = [], []
        for _ in range(a.repeats):
            r = run(free, steps=max(2, a.steps // 3), contact="friction", mu=0.6, timestep=h, native=native)
            rtf.append(r.real_time_factor)
            err.append(abs(r.impacts[-1].theta_dot_minus / free.theta_dot_b - 1))
        print(f"| euler | {h:g} | {'native' if native else 'Python'} | {statistics.median(rtf):.1f}x | "
              f"{statistics.median(err):.1e} | {a.repeats} |")


if __name__ == "__main__":
    main()
