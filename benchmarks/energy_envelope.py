"""The largest energy margin epsilon of (34) any VHC can have, per aperture (theory.envelope), beside what
`walkover synth` reaches.

Run: .venv/bin/python benchmarks/energy_envelope.py [--beta 20:70:5] [--params lc=0.4] [--clearance 0.05]
                                                  [--grid 801,6001] [--hip-floor 0.05]
Each row: the bound (the lower envelope of V over the safe set and the clearance, maximized over
Proposition 2's tangents), the tangent where it is reached, and the same bound on a grid twice as fine in
t and q2 (its discretization error). `--hip-floor H` also keeps the hip H metres above the ground (W lets it
touch the ground at q1 = 0).
"""
from __future__ import annotations

import argparse
import math
import time

from walkover.theory.envelope import energy_envelope
from walkover.theory.params import Params
from walkover.workflows.sweep import frange


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--beta", default="20:70:5")
    ap.add_argument("--params", default="")
    ap.add_argument("--clearance", type=float, default=0.05)
    ap.add_argument("--grid", default="801,6001")
    ap.add_argument("--hip-floor", type=float, default=0.0)
    a = ap.parse_args()
    params = Params().with_overrides(a.params) if a.params else Params()
    nt, nq = (int(x) for x in a.grid.split(","))
    print(f"robot {params.to_dict()}, clearance {a.clearance:g} m, hip floor {a.hip_floor:g} m")
    print("| beta (deg) | largest epsilon (34) admits | tangent (deg) | delta | max V* | V*(theta_b) | "
          "same, grid x2 | seconds |")
    print("|---|---|---|---|---|---|---|---|")
    for b in frange(a.beta):
        t0 = time.perf_counter()
        e = energy_envelope(params, math.radians(b), a.clearance, n_theta=nt, n_q2=nq, hip_floor=a.hip_floor)
        fine = energy_envelope(params, math.radians(b), a.clearance, n_theta=2 * nt - 1, n_q2=2 * nq - 1,
                               hip_floor=a.hip_floor)
        print(f"| {b:g} | {e.max_epsilon:.3f} | {math.degrees(e.tangent):.2f} | {e.delta:.4f} | {e.V.max():.3f} | "
              f"{e.V[-1]:.3f} | {fine.max_epsilon:.3f} | {time.perf_counter() - t0:.1f} |", flush=True)


if __name__ == "__main__":
    main()
