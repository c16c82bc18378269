"""The steepest-slope search (`walkover synth --slope max`) with its budgeted solves' iteration budget and without.

Run: .venv/bin/python benchmarks/slope_search.py [--beta 30,40,45,50] [--no-budgets] [--params lc=0.4]
For each aperture, `synthesize_steepest` twice: with `synthesize.SLOPE_SEARCH_LIMITS` (what the command runs)
and with each hard budgeted solve stopped at its NLP's own iteration limit (150 on the collocation). Prints the
bracket, every slope tried with its outcome, and the wall of each search: where a solve that ran out of iterations
called a walkable slope unwalkable, the bracket lies lower.
"""
from __future__ import annotations

import argparse
import time

from walkover.synthesis import synthesize as S
from walkover.theory.params import Params


def search(params: Params, beta: float, budgets, limits) -> tuple:
    t0 = time.perf_counter()
    try:
        g = S.synthesize_steepest(params, beta, budgets=budgets, limits=limits)
    except S.SynthesisError as e:
        return None, str(e).split(";")[0], time.perf_counter() - t0
    tried = " ".join(f"{t['slope_deg']:g}{'+' if t['walkable'] else '-'}" for t in g.solver["slope_search"])
    return g.solver["steepest_slope_bracket_deg"], tried, time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--beta", default="30,40,45,50", help="apertures in degrees, comma-separated")
    ap.add_argument("--no-budgets", action="store_true", help="the paper's problem (the limits then change nothing)")
    ap.add_argument("--params", default=None, help="robot overrides, e.g. lc=0.4")
    a = ap.parse_args()
    params = Params().with_overrides(a.params) if a.params else Params()
    budgets = S.NO_BUDGETS if a.no_budgets else S.DEFAULT_BUDGETS
    print("| beta (deg) | budgeted solves stop at | bracket (deg) | slopes tried (+ gait, - none) | wall (s) |")
    print("|---|---|---|---|---|")
    for beta in (float(b) for b in a.beta.split(",")):
        for name, limits in ((f"{dict(S.SLOPE_SEARCH_LIMITS['ipopt'])['ipopt.max_iter']} iterations",
                              S.SLOPE_SEARCH_LIMITS), ("the NLP's limit", None)):
            bracket, tried, wall = search(params, beta, budgets, limits)
            shown = "none" if bracket is None else f"[{bracket[0]:g}, {bracket[1]:g}]"
            print(f"| {beta:g} | {name} | {shown} | {tried} | {wall:.1f} |", flush=True)


if __name__ == "__main__":
    main()
