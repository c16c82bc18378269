"""Where the default budgets of `walkover synth` hold: each aperture solved as the command line does.

Run: .venv/bin/python benchmarks/default_budgets.py [--beta 20,25,...] [--max-torque NM --min-normal N]
One process, so the first row includes the NLP builds. Prints a table.
"""
from __future__ import annotations

import argparse
import time

from walkover.synthesis.synthesize import DEFAULT_BUDGETS, Budgets, SynthesisError, synthesize_within_budgets
from walkover.theory.params import Params


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--beta", default="20,25,30,35,40,45,50,55,60")
    ap.add_argument("--max-torque", type=float, default=DEFAULT_BUDGETS.max_torque, help="other budgets, to compare")
    ap.add_argument("--min-normal", type=float, default=DEFAULT_BUDGETS.min_normal)
    a = ap.parse_args()
    budgets = Budgets(max_torque=a.max_torque, min_normal=a.min_normal)
    print("| beta (deg) | result | epsilon | intervals | peak torque (N m) | min normal force (N) | eigenvalue | "
          "period (s) | plain J1 peak torque (N m) | wall (s) |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for beta in (float(b) for b in a.beta.split(",")):
        t0 = time.perf_counter()
        try:
            g = synthesize_within_budgets(Params(), beta, budgets=budgets)
        except SynthesisError as e:
            print(f"| {beta:g} | exit {e.code}: {e.details.get('binding', '')} | | | | | | | | "
                  f"{time.perf_counter() - t0:.1f} |")
            continue
        b = g.budgets
        print(f"| {beta:g} | ok | {g.margins['epsilon']:g} | {g.solver['nodes']} | {b['tau_peak']:.2f} | "
              f"{b['grf_min_normal']:.2f} | {g.eigenvalue:.3f} | {g.period:.2f} | "
              f"{g.solver['unbudgeted']['tau_peak']:.1f} | {time.perf_counter() - t0:.1f} |")


if __name__ == "__main__":
    main()
