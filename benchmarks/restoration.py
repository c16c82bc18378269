"""Which of `walkover sweep`'s IPOPT solves pass through IPOPT's restoration phase, from IPOPT's own log.

Run: .venv/bin/python benchmarks/restoration.py [sweep options, e.g. --beta 20:70:5 --params lc=0.4] [--plain]
The sweep's points (`sweep_problem`, `sweep_point`) one after another, every budgeted solve (the hard ones,
listed as "budgeted" as in coverage.py --trace, and the elastic ones; with --plain, the paper's problem's
too) run with IPOPT's log on (print_level 5), whose iteration lines end in "r" inside the restoration phase.
The hard solve before the elastic one runs as it did before it stopped at that phase
(`synthesize.HARD_BEFORE_ELASTIC` without `restoration`), so the table shows what the stop rests on: whether
a hard solve that converges ever enters the phase, and how long the failing ones stay.
"""
from __future__ import annotations

import contextlib
import io
import re
import sys

import casadi as ca
from coverage import solve_kind
from sweep_points import sweep_specs

from walkover.synthesis import ocp
from walkover.synthesis import synthesize as S
from walkover.workflows.sweep import band_width, sweep_point

ITERATION = re.compile(r"^\s*(\d+)(r?) ", re.M)


def _logged(nlpsol):
    def make(name, solver, nlp, opts):
        return nlpsol(name, solver, nlp, {**opts, "ipopt.print_level": 5})
    return make


def restoration_runs(log: str) -> tuple[list[int], int | None]:
    """The lengths of the runs of successive restoration iterations in one IPOPT log, and the first such iteration."""
    runs, current, first = [], 0, None
    for k, resto in ITERATION.findall(log):
        if resto:
            current += 1
            first = int(k) if first is None else first
        elif current:
            runs, current = runs + [current], 0
    return runs + ([current] if current else []), first


def main() -> None:
    argv = sys.argv[1:]
    plain = "--plain" in argv
    _, specs = sweep_specs([x for x in argv if x != "--plain"])
    ca.nlpsol = _logged(ca.nlpsol)
    for scheme, limits in S.HARD_BEFORE_ELASTIC.items():
        S.HARD_BEFORE_ELASTIC[scheme] = {k: v for k, v in limits.items() if k != "restoration"}
    solve, rows, where = ocp.TranscribedNlp.solve, [], {}

    def traced(nlp, parameters, variables, *args, **kw):
        kind = solve_kind(variables)
        if kind == "plain" and not plain:
            with contextlib.redirect_stdout(io.StringIO()):  # its log is not asked for
                return solve(nlp, parameters, variables, *args, **kw)
        log = io.StringIO()
        with contextlib.redirect_stdout(log):
            sol = solve(nlp, parameters, variables, *args, **kw)
        runs, first = restoration_runs(log.getvalue())
        rows.append({**where, "nlp": type(nlp).__name__, "kind": kind, "status": sol.status, "converged": sol.success,
                     "iterations": sol.iterations, "seconds": sol.solve_seconds, "restoration": sum(runs),
                     "first": first, "runs": runs})
        return sol

    ocp.TranscribedNlp.solve = traced
    for spec in sorted(specs, key=band_width):  # as run_sweep hands them out
        where.update(beta=spec["beta_deg"])
        sweep_point(spec)
    print("| beta (deg) | transcription | solve | status | iterations | wall (s) | in restoration | entered at | runs |")
    print("|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['beta']:g} | {r['nlp']} | {r['kind']} | {r['status']} | {r['iterations']} | {r['seconds']:.2f} | "
              f"{r['restoration']} | "
              f"{'' if r['first'] is None else r['first']} | {', '.join(map(str, r['runs']))} |")
    print()
    print("| transcription | solve | converged | solves | entered restoration | most restoration iterations |")
    print("|---|---|---|---|---|---|")
    for key in sorted({(r["nlp"], r["kind"], r["converged"]) for r in rows}):
        group = [r for r in rows if (r["nlp"], r["kind"], r["converged"]) == key]
        print(f"| {key[0]} | {key[1]} | {'yes' if key[2] else 'no'} | {len(group)} | "
              f"{sum(r['restoration'] > 0 for r in group)} | {max(r['restoration'] for r in group)} |")


if __name__ == "__main__":
    main()
