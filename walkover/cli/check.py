"""`walkover check`: G.A-G.C (and budgets) recomputed from a gait file's samples."""
from __future__ import annotations

from walkover.cli.common import EXIT_CHECK, EXIT_OK, emit_json


def _check_biped(a) -> int:
    from walkover.gait.biped import BipedGait
    from walkover.gait.biped_checks import check_biped

    gait = BipedGait.load(a.gait)
    rows = check_biped(gait)
    print(f"{a.gait}: {gait.robot}, step {gait.spec.step_length:g} m at {gait.spec.speed:g} m/s")
    for c in rows:
        print(f"  [{'ok  ' if c['passed'] else 'FAIL'}] {c['name']:66s} {c['value']:>10.4g}  ({c['limit']})")
    passed = all(c["passed"] for c in rows)
    print("all claims hold" if passed else f"{sum(not c['passed'] for c in rows)} check(s) FAILED")
    if a.json:
        emit_json({"passed": passed, "checks": rows})
    return EXIT_OK if passed else EXIT_CHECK


def cmd_check(a) -> int:
    from walkover.gait.biped import is_biped_file
    from walkover.gait.checks import check_gait
    from walkover.gait.gait import Gait

    if is_biped_file(a.gait):
        return _check_biped(a)
    gait = Gait.load(a.gait, verify=False)  # a bad file is an InvalidArgument: main reports it as exit 2
    report = check_gait(gait)
    print(f"{a.gait}: beta={gait.beta_deg:g} deg, cost {gait.cost}, {gait.relabel} relabelling")
    print(report.text())
    print("all specifications hold" if report.passed else f"{len(report.failures())} check(s) FAILED")
    if a.json:
        emit_json(report.to_dict())
    return EXIT_OK if report.passed else EXIT_CHECK


def add_parser(sub) -> None:
    c = sub.add_parser("check", help="re-check G.A-G.C of a gait file from its samples",
                       description="Recompute endpoints and safe set (G.A), hybrid invariance and delta > 0 (G.B), "
                                   "and conditions (19) (G.C) from the file's samples alone. Exit 0 only if all hold.")
    c.add_argument("gait", help="gait file written by 'walkover synth'")
    c.add_argument("--json", action="store_true", help="print the report as JSON on the last line")
    c.set_defaults(func=cmd_check)

