"""Synthesis speed: NLP build time apart from solve time; medians of repeated runs, as a table.

Run: .venv/bin/python benchmarks/bench_synthesis.py [--repeats 5]
"""
from __future__ import annotations

import argparse
import statistics
import time

from walkover.synthesis.problem import forget_builds, transcription
from walkover.synthesis.synthesize import Budgets, Margins, synthesize, synthesize_within_budgets
from walkover.theory.params import Params

APERTURES = (30, 35, 40, 45, 50, 55)


def timed(fn):
    t0 = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeats", type=int, default=5)
    a = ap.parse_args()
    p = Params()
    rows = []
    for structure, free in (("tangent free (auto)", True), ("tangent fixed", False)):
        forget_builds()
        _, build = timed(lambda free=free: transcription("physical", free, 40))
        rows.append((f"build NLP, {structure}", build, build, 1))
    forget_builds()
    for cost in ("J1", "J2"):
        synthesize(p, 45, cost)  # warm: build once
        solves, walls = [], []
        for _ in range(a.repeats):
            g, wall = timed(lambda cost=cost: synthesize(p, 45, cost))
            solves.append(g.solver["solve_seconds"])
            walls.append(wall)
        rows.append((f"beta=45 {cost}", statistics.median(solves), statistics.median(walls), a.repeats))
    solves, walls = [], []
    for _ in range(a.repeats):
        s_tot, w_tot = 0.0, 0.0
        for b in APERTURES:
            g, wall = timed(lambda b=b: synthesize(p, b, "J1"))
            s_tot += g.solver["solve_seconds"]
            w_tot += wall
        solves.append(s_tot)
        walls.append(w_tot)
    rows.append((f"six apertures {APERTURES} J1, together", statistics.median(solves), statistics.median(walls), a.repeats))
    grf_cases = (
        ("pin-free walkover: beta=30, margin cost, Fn>=0, mu=0.6, impact cone 0.6, eps=0.1",
         dict(beta_deg=30, cost="margin", margins=Margins(epsilon=0.1),
              budgets=Budgets(min_normal=0.0, friction=0.6, impact_cone=0.6))),
        ("budgeted J1: beta=40, |tau|<=20 N m, Fn>=-3 N", dict(beta_deg=40, cost="J1",
                                                               budgets=Budgets(max_torque=20.0, min_normal=-3.0))),
    )
    for name, kw in grf_cases:
        synthesize(p, **kw)  # warm: build the GRF-aware NLP once
        solves, walls = [], []
        for _ in range(a.repeats):
            g, wall = timed(lambda kw=kw: synthesize(p, **kw))
            solves.append(g.solver["solve_seconds"])
            walls.append(wall)
        rows.append((name, statistics.median(solves), statistics.median(walls), a.repeats))
    solves, walls = [], []
    for _ in range(a.repeats):  # what `walkover synth --beta 45` runs: the plain solve, then the budgeted one
        g, wall = timed(lambda: synthesize_within_budgets(p, 45))
        solves.append(g.solver["solve_seconds"])
        walls.append(wall)
    rows.append(("default budgets (walkover synth): beta=45 J1, plain then |tau|<=20 N m, Fn>=-3 N",
                 statistics.median(solves), statistics.median(walls), a.repeats))
    print("| case | median IPOPT solve (s) | median synthesize() wall (s) | runs |")
    print("|---|---|---|---|")
    for name, s, w, n in rows:
        print(f"| {name} | {s:.3f} | {w:.3f} | {n} |")
    print("\nbuild rows: one-off CasADi/IPOPT construction, cached per process and reused by every later solve;")
    print("wall = feasibility (Props. 1-2) + solve + smoothing + re-checks of G.A-G.C.")


if __name__ == "__main__":
    main()
