"""Coverage of `walkover synth` over the apertures: the paper's problem and the default budgets.

Run: .venv/bin/python benchmarks/coverage.py [--beta 20:70:5] [--params lc=0.4] [--trace]
Each aperture is solved as the command line does it (`--no-budgets`, then the defaults; the collocation, and
the B-splines where it finds no gait), and every returned gait is re-checked with `check_gait`. One process:
the first row includes the NLP builds. `--trace` lists every IPOPT solve behind the table (transcription,
budgeted or elastic, status, iterations, wall) and ends with the largest iteration counts per kind of solve.
"""
from __future__ import annotations

import argparse
import math
import time

from walkover.gait.checks import check_gait
from walkover.synthesis import FALLBACK_SCHEME, ocp
from walkover.synthesis.problem import ELASTIC_VARIABLES
from walkover.synthesis.synthesize import DEFAULT_BUDGETS, SynthesisError, synthesize_robust, synthesize_within_budgets
from walkover.theory.params import Params
from walkover.theory.vcg import admissible_tangents
from walkover.workflows.sweep import frange


def _timed(f):
    t0 = time.perf_counter()
    try:
        return f(), None, time.perf_counter() - t0
    except SynthesisError as e:
        return None, e, time.perf_counter() - t0


def solve_kind(variables: dict) -> str:
    """What an IPOPT solve of synthesis is, from its starting variables: the paper's problem (plain), a budgeted
    one with its excess held at 0 (budgeted), or one whose excess starts above 0 (elastic)."""
    if any(variables.get(k, 0.0) > 0.0 for k in ELASTIC_VARIABLES):
        return "elastic"
    return "budgeted" if ELASTIC_VARIABLES[0] in variables else "plain"


def traced_solves(rows: list, where: dict):
    """Wrap `TranscribedNlp.solve` so each IPOPT solve is listed as it ends, with the aperture it served."""
    solve = ocp.TranscribedNlp.solve

    def traced(nlp, parameters, variables, *args, **kw):
        sol = solve(nlp, parameters, variables, *args, **kw)
        row = {**where, "nlp": type(nlp).__name__, "kind": solve_kind(variables), "status": sol.status,
               "converged": sol.success, "iterations": sol.iterations, "seconds": sol.solve_seconds}
        rows.append(row)
        print("  trace: " + ", ".join(f"{k} {v:.2f}" if isinstance(v, float) else f"{k} {v}" for k, v in row.items()),
              flush=True)
        return sol

    ocp.TranscribedNlp.solve = traced


def trace_summary(rows: list) -> None:
    print("\n| solves | transcription | kind | converged | most iterations | total wall (s) |")
    print("|---|---|---|---|---|---|")
    keys = sorted({(r["nlp"], r["kind"], r["converged"]) for r in rows})
    for nlp, kind, ok in keys:
        sel = [r for r in rows if (r["nlp"], r["kind"], r["converged"]) == (nlp, kind, ok)]
        print(f"| {len(sel)} | {nlp} | {kind} | {'yes' if ok else 'no'} | {max(r['iterations'] for r in sel)} | "
              f"{sum(r['seconds'] for r in sel):.1f} |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--beta", default="20:70:5", help="start:stop:step in degrees (stop included), or several, "
                    "comma-separated (e.g. 20:70:5,110:170:5)")
    ap.add_argument("--params", default="", help="robot overrides, e.g. lc=0.4")
    ap.add_argument("--trace", action="store_true", help="list every IPOPT solve, then a summary by kind")
    a = ap.parse_args()
    trace, where = [], {}
    if a.trace:
        traced_solves(trace, where)
    params = Params().with_overrides(a.params or None)
    print(f"robot: {params.to_dict()}")
    print("| beta (deg) | Prop. 2 tangents (deg) | --no-budgets | transcription | epsilon | check | wall (s) | "
          "default budgets | peak torque (N m) | min Fn (N) | check | wall (s) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    betas = [b for part in a.beta.split(",") for b in frange(part)]
    for beta in betas:
        adm = admissible_tangents(params, math.radians(beta), "physical")
        band = "none" if adm.empty else ", ".join(f"[{x:.1f}, {y:.1f}]" for x, y in adm.degrees())
        row = [f"{beta:g}", band]
        where.update(beta=beta, budgets="none")
        g, e, t = _timed(lambda b=beta: synthesize_robust(params, b, fallback=FALLBACK_SCHEME)[0])
        row += (["ok", g.solver["scheme"], f"{g.margins['epsilon']:g}", "pass" if check_gait(g).passed else "FAIL"]
                if g else [f"exit {e.code}", "", "", ""]) + [f"{t:.1f}"]
        where["budgets"] = "default"
        b, e, t = _timed(lambda b=beta: synthesize_within_budgets(params, b, budgets=DEFAULT_BUDGETS, hard=False,
                                                                 ease=True, fallback=FALLBACK_SCHEME))
        if b is not None:
            met = "met" if b.solver.get("budgets_met") else "nearest"
            row += [met, f"{b.budgets['tau_peak']:.1f}", f"{b.budgets['grf_min_normal']:.2f}",
                    "pass" if check_gait(b).passed else "FAIL"]
        else:
            row += [f"exit {e.code}", "", "", ""]
        row.append(f"{t:.1f}")
        print("| " + " | ".join(row) + " |", flush=True)
    if a.trace:
        trace_summary(trace)


if __name__ == "__main__":
    main()
