"""`walkover synth`: the gait problem for one aperture, written as a gait file."""
from __future__ import annotations

import math
import sys

from walkover.cli.common import EXIT_OK, UsageError, emit_json, finite_float, progress, tangent_arg
from walkover.common.outputs import Output, plan_outputs
from walkover.theory.params import Params, ParamsError


def cmd_synth(a) -> int:
    from walkover.synthesis.synthesize import SynthesisError, check_arguments, synthesize_as_asked, synthesize_pin_free

    if a.beta is None and not a.no_pin:
        raise UsageError("--beta is required (or --no-pin, which searches the aperture)")
    a.beta = 30.0 if a.beta is None else a.beta
    check_arguments(a.beta, a.nodes)
    problem = problem_from_arguments(a, a.slope)
    params, margins, budgets = problem["params"], problem["margins"], problem["budgets"]
    for note in plan_outputs([Output("-o", a.output, "gait")], force=a.force):
        progress(note)
    if a.no_pin:
        progress(f"searching a pin-free walkover (mu = {a.friction or 0.6:g}) over apertures and energy margins ...")
        try:
            gait = synthesize_pin_free(params, a.friction or 0.6, progress, nodes=a.nodes, relabel=a.relabel)
        except SynthesisError as e:
            print(f"walkover synth: {e}", file=sys.stderr)
            if a.json:
                emit_json({"error": str(e), "exit_code": e.code})
            return e.code
        return _write_gait(a, gait)
    progress(f"synthesizing beta={a.beta:g} deg, slope={params.slope_deg:g} deg, cost {a.cost}, "
              f"tangent {a.tangent}, {a.relabel} relabelling, {a.nodes} intervals, budgets {budgets.to_dict()} ...")
    try:
        gait = synthesize_as_asked(params, a.beta, a.cost, a.tangent, a.nodes, a.relabel, margins, budgets,
                                   problem["defaults"], problem["ease"], progress)
    except SynthesisError as e:
        print(f"walkover synth: {e}", file=sys.stderr)
        if a.json:
            emit_json({"error": str(e), "exit_code": e.code, **e.details})
        return e.code
    return _write_gait(a, gait)


def _write_gait(a, gait) -> int:
    gait.save(a.output)
    summary = synth_summary(gait)
    print(f"wrote {a.output}")
    for k, v in summary.items():
        if isinstance(v, float) and not math.isfinite(v):
            print(f"  {k:16s} n/a")  # e.g. no friction ratio where the normal force is not positive throughout
        elif not isinstance(v, (dict, list)):
            print(f"  {k:16s} {v}")
    for k, v in summary.get("unmet_budgets", {}).items():
        print(f"  budget not met: {k} asked {v['asked']:g} {v['unit']}, achieved {v['achieved']:.4g} {v['unit']} "
              "(the nearest gait the continuation reached; pass looser budgets to meet them)".replace("  (", " ("))
    if "eased" in gait.solver:
        print(f"  note: {gait.solver['eased']}")
    if a.json:
        emit_json(summary)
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
        "epsilon": gait.margins.get("epsilon"),
        "budgets_met": gait.solver.get("budgets_met", True),  # a budget a gait file claims was checked on writing
        **({"unmet_budgets": gait.solver["unmet_budgets"]} if "unmet_budgets" in gait.solver else {}),
        **gait.budgets,
        **{f"unbudgeted_{k}": v for k, v in gait.solver.get("unbudgeted", {}).items()},
        "budgets": gait.budgets,
        "limits": gait.limits,
    }


def add_problem_arguments(s, costs=("J1", "J2", "margin", "effort")) -> None:
    """The robot, cost, budget, margin and transcription options `synth` and `sweep` share, with one meaning."""
    s.add_argument("--cost", choices=list(costs), default="J1",
                   help="J1: path length; J2: Poincare eigenvalue delta^2/M(theta_b) (frees the tangent); margin: "
                        "maximize the minimum normal-force margin; effort: integral of tau^2. Default J1")
    s.add_argument("--max-torque", type=finite_float, default=None, help="hip torque budget |tau| <= NM on the cycle")
    s.add_argument("--min-normal", type=finite_float, default=None,
                   help="stance-foot normal force >= N on the cycle (negative: an allowed pin pull)")
    s.add_argument("--friction", type=finite_float, default=None, help="friction cone |Ft| <= MU Fn through the step")
    s.add_argument("--impact-cone", type=finite_float, default=None, help="impulse inside the cone |Lt| <= MU Ln")
    s.add_argument("--no-budgets", action="store_true",
                   help="the paper's unconstrained OCP; by default |tau| <= 20 N m and Fn >= -3 N apply when no budget "
                        "option is given (a plain J1 gait needs ~220 N m and a 32 N pin pull at beta = 45)")
    s.add_argument("--nodes", type=int, default=40, help="collocation intervals (default 40, at least 10)")
    s.add_argument("--params", default=None, help="robot parameters, e.g. m=0.3,l=1,lc=0.4,Iz=0.025 (Table I default)")
    s.add_argument("--clearance", type=finite_float, default=0.05,
                   help="swing-foot clearance c (m): height >= c sin^2(pi theta/theta_b) (default 0.05)")
    s.add_argument("--epsilon", type=finite_float, default=None,
                   help="energy margin epsilon of (34) (default 1.0, eased to 0.3 or 0.1 where 1.0 cannot be met, and "
                        "said so; an epsilon you give is kept)")
    s.add_argument("--gamma", type=finite_float, default=1e-4, help="weight of the smoothing term J_reg (default 1e-4)")
    s.add_argument("--relabel", choices=["physical", "paper"], default="physical",
                   help="velocity relabelling at impact: physical (correct, default) or the paper's (11)")


def problem_from_arguments(a, slope_deg: float = 0.0) -> dict:
    """What `add_problem_arguments` gave, checked: robot, margins, budgets, and whether the defaults apply."""
    from walkover.synthesis.synthesize import DEFAULT_BUDGETS, Budgets, Margins, check_arguments

    check_arguments(30.0, a.nodes)
    try:
        params = Params(slope_deg=slope_deg).with_overrides(a.params)
    except ParamsError as e:
        raise UsageError(f"invalid parameters: {e}") from None
    ease = a.epsilon is None  # the default epsilon may be eased where it cannot be met; one you set may not
    margins = Margins(epsilon=1.0 if ease else a.epsilon, clearance=a.clearance, gamma=a.gamma)
    budgets = Budgets(max_torque=a.max_torque, min_normal=a.min_normal, friction=a.friction,
                      impact_cone=a.impact_cone)
    if a.no_budgets and budgets.active:
        raise UsageError("--no-budgets contradicts --max-torque/--min-normal/--friction/--impact-cone; pick one")
    defaults = not budgets.active and not a.no_budgets
    return {"params": params, "margins": margins, "budgets": DEFAULT_BUDGETS if defaults else budgets,
            "defaults": defaults, "ease": ease}


def add_parser(sub) -> None:
    s = sub.add_parser("synth", help="synthesize a gait (Sections VIII-IX) and write a gait file",
                       description="Solve the optimal control problem (28)-(36) for one aperture and write the "
                                   "smoothed gait. Exit 0: written; 2: bad input; 3: no gait exists for this "
                                   "aperture (Proposition 1 or 2 fails); 4: the solver did not converge or the budgets "
                                   "cannot be met (the binding constraint is named).")
    s.add_argument("--beta", type=finite_float, default=None, help="leg aperture at impact, degrees, in [5, 170]")
    s.add_argument("--slope", type=finite_float, default=0.0, help="ground slope in degrees, positive uphill (default 0)")
    add_problem_arguments(s)
    s.add_argument("--no-pin", action="store_true",
                   help="search aperture, tangent and energy margin for a walkover needing no pin (Fn > 0, friction "
                        "--friction, default 0.6, impulse in the cone)")
    s.add_argument("--tangent", type=tangent_arg, default="auto",
                   help="angle of t(theta_b) in the (q1, q2) plane, degrees from +q1, or 'auto' (a decision variable)")
    s.add_argument("-o", "--output", required=True, help="gait file to write (JSON, schema walkover.gait/1)")
    s.add_argument("--json", action="store_true", help="print a JSON summary as the last line")
    s.add_argument("--force", action="store_true", help="replace an existing -o file even if it is not a gait file")
    s.set_defaults(func=cmd_synth)

