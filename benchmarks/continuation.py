"""Where the paper's gaits end in aperture: the problem continued from a solved aperture in small steps.

Run: .venv/bin/python benchmarks/continuation.py [--beta 60:70:0.5] [--transcription spline] [--epsilon 0.1]
     [--bound-pad DEG]
The paper's problem (J1, no budgets, default margins but epsilon) is solved at the first aperture from the
default start, and each next aperture is started from the last gait that converged (`warm`, the
continuation issue #13 suggests). Each row: Proposition 2's admissible tangent band, the free tangent's
bounds inside it (synthesize.BOUND_PAD_DEG in from each end, 2 by default; --bound-pad sets it for this run),
whether IPOPT converged, the tangent it chose and how far it sits from the nearer bound, the gait's re-check,
the binding constraint of a failure. One process, one run.
"""
from __future__ import annotations

import argparse
import math

from walkover.gait.checks import check_gait
from walkover.gait.specs import NO_BUDGETS, Margins
from walkover.synthesis import synthesize as S
from walkover.synthesis.synthesize import SynthesisError, _synthesize, tangent_band
from walkover.theory.params import Params
from walkover.theory.vcg import admissible_tangents
from walkover.workflows.sweep import frange


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--beta", default="60:70:0.5", help="LO:HI:STEP in degrees (default 60:70:0.5)")
    ap.add_argument("--transcription", default="spline", choices=("spline", "legendre", "radau"))
    ap.add_argument("--nodes", type=int, default=None)
    ap.add_argument("--epsilon", type=float, default=0.1, help="epsilon of (34) (default 0.1, the CLI's last retry)")
    ap.add_argument("--bound-pad", type=float, default=None, help="the free tangent's bounds, degrees inside the band")
    a = ap.parse_args()
    if a.bound_pad is not None:
        S.BOUND_PAD_DEG = a.bound_pad
    from walkover.synthesis import DEFAULT_NODES

    nodes = a.nodes or DEFAULT_NODES[a.transcription]
    margins, params, warm = Margins(epsilon=a.epsilon), Params(), None
    print("| beta (deg) | admissible band (deg) | tangent bounds (deg) | result | tangent (deg) | from the nearer bound "
          "(deg) | check | binding |")
    print("|---|---|---|---|---|---|---|---|")
    for beta in frange(a.beta):
        try:
            adm = admissible_tangents(params, math.radians(beta))
            lo, hi = (math.degrees(x) for x in tangent_band(adm, S.BOUND_PAD_DEG))
            raw = max(adm.intervals, key=lambda ab: ab[1] - ab[0])
            band = f"[{math.degrees(raw[0]):.2f}, {math.degrees(raw[1]):.2f}] | [{lo:.2f}, {hi:.2f}]"
        except ValueError:
            print(f"| {beta:g} | none | | no gait exists (Proposition 2) | | | | |")
            continue
        try:
            g, sol = _synthesize(params, beta, "J1", "auto", nodes, "physical", margins, NO_BUDGETS, a.transcription,
                                 warm=warm)[:2]
        except SynthesisError as e:
            print(f"| {beta:g} | {band} | not converged | | | | {e.details.get('binding', '')} |")
            continue
        warm = sol
        inside = min(g.tangent_deg - lo, hi - g.tangent_deg)  # 0: on a bound
        print(f"| {beta:g} | {band} | gait | {g.tangent_deg:.3f} | {inside:.3f} | "
              f"{'pass' if check_gait(g).passed else 'FAIL'} | |")


if __name__ == "__main__":
    main()
