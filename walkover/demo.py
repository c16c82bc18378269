"""`walkover demo`: the paper's story end to end on this machine, with a summary table.

Synthesizes the beta = pi/4 gaits (J1, J2), the paper-relabelling comparison and the 2 degree
uphill gait, re-checks each from its file, and writes everything under recordings/.
"""
from __future__ import annotations

import os
import sys
import time

from .checks import check_gait
from .gait import Gait
from .params import Params
from .synthesis import synthesize

CASES = (
    ("beta45-J1", Params(), 45.0, "J1", "physical"),
    ("beta45-J2", Params(), 45.0, "J2", "physical"),
    ("beta45-J2-paper-relabel", Params(), 45.0, "J2", "paper"),
    ("beta45-J1-uphill2", Params(slope_deg=2.0), 45.0, "J1", "physical"),
)


def _say(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def run_demo(out_dir: str = "recordings") -> int:
    os.makedirs(out_dir, exist_ok=True)
    rows, ok_all = [], True
    t_start = time.perf_counter()
    for i, (name, params, beta, cost, relabel) in enumerate(CASES, 1):
        _say(f"[{i}/{len(CASES)}] synthesizing {name} ...")
        gait = synthesize(params, beta, cost, relabel=relabel)
        path = os.path.join(out_dir, f"demo-{name}.json")
        gait.save(path)
        report = check_gait(Gait.load(path))
        ok_all &= report.passed
        rows.append((name, gait, report.passed, path))
    print(f"\n{'gait':26s} {'tangent':>8s} {'delta':>7s} {'eigen':>7s} {'thdot_b':>8s} {'period':>7s} {'solve s':>8s}  checks")
    for name, g, passed, _ in rows:
        print(f"{name:26s} {g.tangent_deg:8.2f} {g.delta:7.4f} {g.eigenvalue:7.4f} {g.theta_dot_b:8.4f} {g.period:7.4f} "
              f"{g.solver['solve_seconds']:8.3f}  {'pass' if passed else 'FAIL'}")
    print(f"\ngait files in {out_dir}/ (inspect with 'walkover check FILE'); total {time.perf_counter() - t_start:.1f} s")
    return 0 if ok_all else 1
