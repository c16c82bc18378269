"""Where `walkover sweep`'s time goes: its points one after another in one process, each timed.

Run: .venv/bin/python benchmarks/sweep_points.py [sweep options, e.g. --beta 20:70:5 --params lc=0.4] [--trace]
The points are the sweep's own (`sweep_problem`, `sweep_point`), in the order the sweep hands them out
(narrowest Proposition 2 band first), with the NLPs from the disk cache (`walkover cache build` first). The
sum of the points over the workers is a floor for the sweep's wall, before process starts and imports.
"""
from __future__ import annotations

import sys
import time

from coverage import trace_summary, traced_solves

from walkover.cli.main import build_parser
from walkover.cli.synth import problem_from_arguments
from walkover.cli.workflow import sweep_problem
from walkover.workflows.sweep import band_width, frange, points, sweep_point


def sweep_specs(argv: list[str]):
    """`walkover sweep`'s options parsed, and the points it would run with them (its own `sweep_problem`, `points`)."""
    a = build_parser().parse_args(["sweep", "-o", "unused", *argv])
    return a, points(frange(a.beta), frange(a.slope), ["auto"] if a.tangent == "auto" else frange(a.tangent), a.cost,
                     a.validate, a.steps, sweep_problem(a, problem_from_arguments(a)))


def main() -> None:
    argv = sys.argv[1:]
    trace = "--trace" in argv
    a, specs = sweep_specs([x for x in argv if x != "--trace"])
    rows, where = [], {}
    if trace:
        traced_solves(rows, where)
    print("| beta (deg) | slope (deg) | status | epsilon | IPOPT solves (s) | point (s) |")
    print("|---|---|---|---|---|---|")
    total = 0.0
    for spec in sorted(specs, key=band_width):  # as run_sweep hands them out
        where.update(beta=spec["beta_deg"], budgets="as swept")
        t0 = time.perf_counter()
        r = sweep_point(spec)
        wall = time.perf_counter() - t0
        total += wall
        solves = sum(x["seconds"] for x in rows if x["beta"] == spec["beta_deg"]) if trace else r["solve_seconds"]
        print(f"| {spec['beta_deg']:g} | {spec['slope_deg']:g} | {r['status']} | "
              f"{'' if r['epsilon'] is None else format(r['epsilon'], 'g')} | "
              f"{'' if solves is None else format(solves, '.2f')} | {wall:.2f} |", flush=True)
    print(f"\nall points: {total:.1f} s, {total / max(1, a.workers):.1f} s per worker with {a.workers} worker(s) "
          "if split perfectly")
    if trace:
        trace_summary(rows)


if __name__ == "__main__":
    main()
