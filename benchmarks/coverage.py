"""Coverage of `walkover synth` over the apertures: the paper's problem and the default budgets.

Run: .venv/bin/python benchmarks/coverage.py [--beta 20:70:5] [--params lc=0.4]
Each aperture is solved as the command line does it (`--no-budgets`, then the defaults; the collocation, and
the B-splines where it finds no gait), and every returned gait is re-checked with `check_gait`. One process:
the first row includes the NLP builds.
"""
from __future__ import annotations

import argparse
import math
import time

from walkover.gait.checks import check_gait
from walkover.synthesis import FALLBACK_SCHEME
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


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--beta", default="20:70:5", help="start:stop:step in degrees (stop included), or several, "
                    "comma-separated (e.g. 20:70:5,110:170:5)")
    ap.add_argument("--params", default="", help="robot overrides, e.g. lc=0.4")
    a = ap.parse_args()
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
        g, e, t = _timed(lambda b=beta: synthesize_robust(params, b, fallback=FALLBACK_SCHEME)[0])
        row += (["ok", g.solver["scheme"], f"{g.margins['epsilon']:g}", "pass" if check_gait(g).passed else "FAIL"]
                if g else [f"exit {e.code}", "", "", ""]) + [f"{t:.1f}"]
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


if __name__ == "__main__":
    main()
