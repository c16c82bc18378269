"""The `walkover` command line: synth, check (and the physics commands as they land).

Exit codes: 0 success, 1 a check failed, 2 bad input, 3 no gait exists, 4 the solver failed.
Human-readable text goes to stdout; with --json the last stdout line is one JSON object.
"""
from __future__ import annotations

import argparse
import json
import math
import sys

from . import __version__
from .params import Params, ParamsError

EXIT_OK, EXIT_CHECK, EXIT_USAGE, EXIT_NO_GAIT, EXIT_SOLVER = 0, 1, 2, 3, 4


class UsageError(Exception):
    pass


def finite_float(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not a number") from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"'{text}' is not a finite number")
    return v


def tangent_arg(text: str):
    return "auto" if text == "auto" else finite_float(text)


def _emit_json(obj: dict) -> None:
    print(json.dumps(obj, allow_nan=True))


def _progress(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def cmd_synth(a) -> int:
    from .synthesis import Margins, SynthesisError, synthesize

    if not 0 < a.beta < 180:
        raise UsageError(f"--beta {a.beta:g} must lie strictly between 0 and 180 degrees")
    if a.nodes < 10:
        raise UsageError(f"--nodes {a.nodes} is too few; use at least 10")
    if a.clearance < 0:
        raise UsageError(f"--clearance {a.clearance:g} must be >= 0 (m)")
    if a.epsilon <= 0:
        raise UsageError(f"--epsilon {a.epsilon:g} must be > 0")
    try:
        params = Params(slope_deg=a.slope).with_overrides(a.params)
    except ParamsError as e:
        raise UsageError(f"invalid parameters: {e}") from None
    margins = Margins(epsilon=a.epsilon, clearance=a.clearance, gamma=a.gamma)
    _progress(f"synthesizing beta={a.beta:g} deg, slope={params.slope_deg:g} deg, cost {a.cost}, "
              f"tangent {a.tangent}, {a.relabel} relabelling, {a.nodes} intervals ...")
    try:
        gait = synthesize(params, a.beta, a.cost, a.tangent, a.nodes, a.relabel, margins)
    except SynthesisError as e:
        print(f"walkover synth: {e}", file=sys.stderr)
        if a.json:
            _emit_json({"error": str(e), "exit_code": e.code, **e.details})
        return e.code
    gait.save(a.output)
    summary = synth_summary(gait)
    print(f"wrote {a.output}")
    for k, v in summary.items():
        if not isinstance(v, (dict, list)):
            print(f"  {k:16s} {v}")
    if a.json:
        _emit_json(summary)
    return EXIT_OK


def synth_summary(gait) -> dict:
    return {
        "file_name": gait.name,
        "beta_deg": gait.beta_deg,
        "slope_deg": gait.params.slope_deg,
        "cost": gait.cost,
        "relabel": gait.relabel,
        "tangent_deg": gait.tangent_deg,
        "delta": gait.delta,
        "eigenvalue": gait.eigenvalue,
        "theta_dot_b": gait.theta_dot_b,
        "period": gait.period,
        "theta_b": gait.theta_b,
        "solve_seconds": gait.solver.get("solve_seconds"),
        "iterations": gait.solver.get("iterations"),
        "status": gait.solver.get("status"),
        "budgets": gait.budgets,
    }


def cmd_check(a) -> int:
    from .checks import check_gait
    from .gait import Gait, GaitFileError

    try:
        gait = Gait.load(a.gait, verify=False)
    except GaitFileError as e:
        print(f"walkover check: {e}", file=sys.stderr)
        return EXIT_USAGE
    report = check_gait(gait)
    print(f"{a.gait}: beta={gait.beta_deg:g} deg, cost {gait.cost}, {gait.relabel} relabelling")
    print(report.text())
    print("all specifications hold" if report.passed else f"{len(report.failures())} check(s) FAILED")
    if a.json:
        _emit_json(report.to_dict())
    return EXIT_OK if report.passed else EXIT_CHECK


def cmd_demo(a) -> int:
    from .demo import run_demo

    return run_demo(a.out)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="walkover",
        description="Design stable walkover gaits for the walking acrobot (Kao-Vukovich & Maggiore), "
                    "check them, and execute them in MuJoCo.",
    )
    p.add_argument("--version", action="version", version=f"walkover {__version__}")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")

    s = sub.add_parser("synth", help="synthesize a gait (Sections VIII-IX) and write a gait file",
                       description="Solve the optimal control problem (28)-(36) for one aperture and write the "
                                   "smoothed gait. Exit 0: written; 2: bad input; 3: no gait exists for this "
                                   "aperture (Proposition 1 or 2 fails); 4: the solver did not converge.")
    s.add_argument("--beta", type=finite_float, required=True, help="leg aperture at impact, degrees, in (0, 180)")
    s.add_argument("--slope", type=finite_float, default=0.0, help="ground slope in degrees, positive uphill (default 0)")
    s.add_argument("--cost", choices=["J1", "J2"], default="J1",
                   help="J1: path length; J2: Poincare eigenvalue delta^2/M(theta_b) (frees the tangent). Default J1")
    s.add_argument("--tangent", type=tangent_arg, default="auto",
                   help="angle of t(theta_b) in the (q1, q2) plane, degrees from +q1, or 'auto' (a decision variable)")
    s.add_argument("--nodes", type=int, default=40, help="collocation intervals (default 40, at least 10)")
    s.add_argument("--params", default=None, help="robot parameters, e.g. m=0.3,l=1,lc=0.4,Iz=0.025 (Table I default)")
    s.add_argument("--clearance", type=finite_float, default=0.05,
                   help="swing-foot clearance c (m): height >= c sin^2(pi theta/theta_b) (default 0.05)")
    s.add_argument("--epsilon", type=finite_float, default=1.0, help="energy margin epsilon of (34) (default 1.0)")
    s.add_argument("--gamma", type=finite_float, default=1e-4, help="weight of the smoothing term J_reg (default 1e-4)")
    s.add_argument("--relabel", choices=["physical", "paper"], default="physical",
                   help="velocity relabelling at impact: physical (correct, default) or the paper's (11)")
    s.add_argument("-o", "--output", required=True, help="gait file to write (JSON, schema walkover.gait/1)")
    s.add_argument("--json", action="store_true", help="print a JSON summary as the last line")
    s.set_defaults(func=cmd_synth)

    c = sub.add_parser("check", help="re-check G.A-G.C of a gait file from its samples",
                       description="Recompute endpoints and safe set (G.A), hybrid invariance and delta > 0 (G.B), "
                                   "and conditions (19) (G.C) from the file's samples alone. Exit 0 only if all hold.")
    c.add_argument("gait", help="gait file written by 'walkover synth'")
    c.add_argument("--json", action="store_true", help="print the report as JSON on the last line")
    c.set_defaults(func=cmd_check)

    d = sub.add_parser("demo", help="the paper's story end to end: synthesize, check, summarize",
                       description="Synthesize the beta = pi/4 gaits (J1, J2), the paper-relabelling comparison "
                                   "and the 2 degree uphill gait; re-check each; print a summary table.")
    d.add_argument("--out", default="recordings", help="output folder (default recordings/)")
    d.set_defaults(func=cmd_demo)
    return p


def main(argv=None) -> int:
    parser = build_parser()
    a = parser.parse_args(argv)
    try:
        return a.func(a)
    except UsageError as e:
        print(f"walkover {a.command}: {e}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print(f"walkover {a.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
