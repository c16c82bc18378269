"""`walkover synth`: the gait problem for one aperture, written as a gait file."""
from __future__ import annotations

import math
import sys

from walkover.cli.common import EXIT_OK, UsageError, emit_json, finite_float, progress, tangent_arg
from walkover.common.outputs import Output, plan_outputs
from walkover.common.values import integer
from walkover.synthesis import (
    DEFAULT_DEGREE,
    DEFAULT_NODES,
    FALLBACK_SCHEME,
    MAX_BEZIER_NODES,
    MAX_NODES,
    MIN_NODES,
    SCHEME,
    TRANSCRIPTIONS,
    check_arguments,
)
from walkover.theory.params import Params, ParamsError


def cmd_synth(a) -> int:
    if a.revolutions:
        return _no_multi_revolution_walkover(a)
    if a.robot != "acrobot" or a.gait == "compass":
        from walkover.cli.bipeds import synth_biped

        return synth_biped(a)
    if a.step_length is not None or a.speed is not None or a.landing_speed is not None:
        raise UsageError("--step-length, --speed and --landing-speed are for walking gaits: give --robot threelink or "
                         "rabbit, or --gait compass")
    if a.beta is None and not a.no_pin:
        raise UsageError("--beta is required (or --no-pin, which searches the aperture)")
    auto = a.beta == "auto"
    if auto and (a.no_pin or a.slope == "max" or a.tangent != "auto"):
        raise UsageError("--beta auto frees the aperture with the tangent; it does not combine with --no-pin, "
                         "--slope max or a fixed --tangent")
    beta_range = _beta_range(a.beta_range) if auto else None
    a.beta = 30.0 if a.beta is None else (0.5 * sum(beta_range) if auto else a.beta)
    resolve_nodes(a)
    check_arguments(a.beta, a.nodes)
    steepest = a.slope == "max"
    if steepest and a.no_pin:
        raise UsageError("--slope max and --no-pin search different things; pick one")
    problem = problem_from_arguments(a, 0.0 if steepest else a.slope)
    params, margins, budgets = problem["params"], problem["margins"], problem["budgets"]
    for note in plan_outputs([Output("-o", a.output, "gait")], force=a.force):
        progress(note)
    if not (a.no_pin or auto or steepest):
        _prefetch(a, params)
    from walkover.synthesis.synthesize import (
        SynthesisError,
        synthesize_as_asked,
        synthesize_best_aperture,
        synthesize_pin_free,
        synthesize_steepest,
    )

    if a.no_pin:
        progress(f"searching a pin-free walkover (mu = {a.friction or 0.6:g}) over apertures and energy margins ...")
        try:
            gait = synthesize_pin_free(params, a.friction or 0.6, progress, nodes=a.nodes, relabel=a.relabel,
                                       scheme=a.transcription, degree=a.degree, phase=a.phase)
        except SynthesisError as e:
            print(f"walkover synth: {e}", file=sys.stderr)
            if a.json:
                emit_json({"error": str(e), "exit_code": e.code})
            return e.code
        return _write_gait(a, gait)
    progress(f"synthesizing beta={a.beta:g} deg, slope={'steepest uphill' if steepest else f'{params.slope_deg:g} deg'}, "
             f"cost {a.cost}, tangent {a.tangent}, {a.relabel} relabelling, {method_text(a)}, budgets "
             f"{budgets.to_dict()} ...")
    try:
        if auto:  # the aperture is chosen on the paper's problem, then the budgets are met at it as synth does
            best = synthesize_best_aperture(params, beta_range, a.cost, a.nodes, a.relabel, margins, progress,
                                            a.transcription, a.degree, a.phase)
            progress(f"  the optimizer chose beta = {best.beta_deg:.4f} deg in [{beta_range[0]:g}, {beta_range[1]:g}]")
            gait = best if not budgets.active else synthesize_as_asked(
                params, best.beta_deg, a.cost, a.tangent, a.nodes, a.relabel, margins, budgets, problem["defaults"],
                problem["ease"], progress, a.transcription, a.degree, a.phase, problem["fallback"])
            gait.solver["beta_range_deg"] = list(beta_range)
        elif steepest:  # margins and budgets are hard here: a slope counts only if the gait meets them all
            gait = synthesize_steepest(params, a.beta, a.cost, a.tangent, a.nodes, a.relabel, margins, budgets,
                                       progress, scheme=a.transcription, degree=a.degree, phase=a.phase)
        else:
            gait = synthesize_as_asked(params, a.beta, a.cost, a.tangent, a.nodes, a.relabel, margins, budgets,
                                       problem["defaults"], problem["ease"], progress, a.transcription, a.degree, a.phase,
                                       problem["fallback"])
    except SynthesisError as e:
        print(f"walkover synth: {e}", file=sys.stderr)
        if a.json:
            emit_json({"error": str(e), "exit_code": e.code, **e.details})
        return e.code
    return _write_gait(a, gait)


def _write_gait(a, gait) -> int:
    from walkover.synthesis.synthesize import describe_unmet

    gait.save(a.output)
    summary = synth_summary(gait)
    print(f"wrote {a.output}")
    for k, v in summary.items():
        if isinstance(v, float) and not math.isfinite(v):
            print(f"  {k:16s} n/a")  # e.g. no friction ratio where the normal force is not positive throughout
        elif not isinstance(v, (dict, list)):
            print(f"  {k:16s} {v}")
    for text in describe_unmet(summary.get("unmet_budgets", {})):
        print(f"  budget not met: {text} (the nearest gait: the least excess the solver could reach; pass looser "
              "budgets to meet them)")
    for key in ("eased", "fallback", "elastic_stop"):
        if key in gait.solver:
            print(f"  note: {gait.solver[key]}")
    if a.json:
        emit_json(summary)
    return EXIT_OK


def synth_summary(gait) -> dict:
    return {
        "file_name": gait.name,
        "beta_deg": gait.beta_deg,
        **({"beta_range_deg": gait.solver["beta_range_deg"]} if "beta_range_deg" in gait.solver else {}),
        "slope_deg": gait.params.slope_deg,
        **({"steepest_slope_bracket_deg": gait.solver["steepest_slope_bracket_deg"]}
           if "steepest_slope_bracket_deg" in gait.solver else {}),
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


def beta_arg(text: str):
    return "auto" if text == "auto" else finite_float(text)


def _beta_range(text: str) -> tuple[float, float]:
    parts = text.split(":")
    try:
        lo, hi = (float(x) for x in parts)
    except ValueError:
        raise UsageError(f"--beta-range {text!r} must be LO:HI in degrees, e.g. 20:60") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
        raise UsageError(f"--beta-range {text!r} needs finite LO < HI")
    return lo, hi


def slope_arg(text: str):
    return "max" if text == "max" else finite_float(text)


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
    s.add_argument("--method", choices=["vcg", "bezier"], default="vcg",
                   help="vcg: the paper's search over all regular VHCs (default); bezier: the HZD design of Section XI, "
                        "q2 a Bezier polynomial of --degree in the normalized --phase (for the bipeds: the actuated "
                        "joints over the virtual stance leg), with regularity (12) as an inequality (the same "
                        "specifications, budgets and gait file)")
    s.add_argument("--degree", type=int, default=None,
                   help=f"the Bezier polynomial's degree M for --method bezier (default {DEFAULT_DEGREE['bezier']})")
    s.add_argument("--phase", choices=["stance", "bisector", "swing"], default=None,
                   help="the Bezier design's phase variable, normalized: the stance leg's angle q1 (default, the "
                        "literature's), the legs' bisector q1 + q2/2, or the swing leg's angle q1 + q2")
    s.add_argument("--transcription", choices=[t for t in TRANSCRIPTIONS if t != "bezier"], default=None,
                   help=f"how the VCG problem becomes an NLP: collocation of the extended VCG (38) on Legendre or Radau "
                        f"points, or B-splines of q2(theta) in the commuting coordinates (default: {SCHEME}, and "
                        f"{FALLBACK_SCHEME} where it finds no gait; a transcription you name is the only one tried)")
    s.set_defaults(fallback=None)
    s.add_argument("--nodes", type=int, default=None,
                   help="collocation intervals, B-spline spans or a Bezier design's Gauss points (default "
                        + ", ".join(f"{n} for {k}" for k, n in DEFAULT_NODES.items()) + f"; at least {MIN_NODES})")
    s.add_argument("--params", default=None, help="robot parameters, e.g. m=0.3,l=1,lc=0.4,Iz=0.025 (Table I default)")
    s.add_argument("--clearance", type=finite_float, default=None,
                   help="swing-foot clearance c (m): height >= c sin^2(pi theta/theta_b) (default 0.05; a biped's own, "
                        "-0.05 where straight legs scuff at mid-stance)")
    s.add_argument("--hip-floor", type=finite_float, default=None,
                   help="acrobot: least hip height (m) through the step (default 0.05; 0 is the paper's safe set W, "
                        "which lets the stance leg lie on the ground)")
    s.add_argument("--epsilon", type=finite_float, default=None,
                   help="energy margin epsilon of (34) (default 1.0, eased to 0.3 or 0.1 where 1.0 cannot be met, and "
                        "said so; an epsilon you give is kept)")
    s.add_argument("--gamma", type=finite_float, default=None,
                   help="weight of the smoothing term J_reg (default 1e-4; for --robot, 1e-6 on the joints' slopes)")
    s.add_argument("--relabel", choices=["physical", "paper"], default="physical",
                   help="velocity relabelling at impact: physical (correct, default) or the paper's (11)")


def _prefetch(a, params) -> None:
    """Start building the NLPs of one aperture's solve on the other core while the rest of synthesis (scipy
    among it) is imported; called once the arguments are checked, and not where no gait exists (Propositions
    1-2), so that such an answer never waits for a build."""
    from walkover.synthesis.problem import prefetch, structures
    from walkover.theory.vcg import admissible_tangents, proposition1

    beta = math.radians(a.beta)
    if not proposition1(params, beta).feasible or admissible_tangents(params, beta, a.relabel).empty:
        return
    degree = DEFAULT_DEGREE[a.transcription] if a.degree is None else a.degree
    prefetch(*structures(a.relabel, a.tangent, a.nodes, degree, a.transcription, a.cost, not a.no_budgets))
    import scipy.interpolate  # noqa: F401  (synthesis imports it where it is used; here it overlaps the builds)


def resolve_nodes(a) -> None:
    """--method bezier is its own transcription; --nodes defaults to the transcription's own resolution, and
    --degree is the Bezier design's."""
    if a.method == "bezier":
        if a.transcription not in (None, "bezier"):
            raise UsageError(f"--transcription {a.transcription} is for --method vcg; a Bezier design is one "
                             "polynomial (set its --degree and --nodes)")
        a.transcription = "bezier"
        integer("Bezier degree", DEFAULT_DEGREE["bezier"] if a.degree is None else a.degree, low=3, high=12)
        if a.nodes is not None:
            integer("--nodes (a Bezier design's Gauss points)", a.nodes, low=MIN_NODES, high=MAX_BEZIER_NODES)
    elif a.degree is not None or a.phase is not None:
        raise UsageError("--degree and --phase are the Bezier design's: give them with --method bezier")
    if a.transcription is None:  # the collocation, and the graph formulation where it finds no gait
        a.transcription, a.fallback = SCHEME, FALLBACK_SCHEME
    if a.nodes is None:
        a.nodes = DEFAULT_NODES[a.transcription]


def method_text(a) -> str:
    """The curve's representation in a progress line."""
    if a.transcription == "bezier":
        return f"a Bezier polynomial of degree {a.degree or DEFAULT_DEGREE['bezier']} on {a.nodes} Gauss points"
    return f"{a.nodes} " + ("B-spline spans" if a.transcription == "spline" else f"{a.transcription} collocation intervals")


def problem_from_arguments(a, slope_deg: float = 0.0) -> dict:
    """What `add_problem_arguments` gave, checked: robot, margins, budgets, and whether the defaults apply."""
    from walkover.gait.specs import DEFAULT_BUDGETS, Budgets, Margins

    resolve_nodes(a)
    integer("nodes", a.nodes, low=MIN_NODES, high=MAX_NODES)
    try:
        params = Params(slope_deg=slope_deg).with_overrides(a.params)
    except ParamsError as e:
        raise UsageError(f"invalid parameters: {e}") from None
    ease = a.epsilon is None  # the default epsilon may be eased where it cannot be met; one you set may not
    margins = Margins(epsilon=1.0 if ease else a.epsilon, clearance=0.05 if a.clearance is None else a.clearance,
                      **({} if a.gamma is None else {"gamma": a.gamma}),
                      **({} if a.hip_floor is None else {"hip_floor": a.hip_floor}))
    budgets = Budgets(max_torque=a.max_torque, min_normal=a.min_normal, friction=a.friction,
                      impact_cone=a.impact_cone)
    if a.no_budgets and budgets.active:
        raise UsageError("--no-budgets contradicts --max-torque/--min-normal/--friction/--impact-cone; pick one")
    defaults = not budgets.active and not a.no_budgets
    return {"params": params, "margins": margins, "budgets": DEFAULT_BUDGETS if defaults else budgets,
            "defaults": defaults, "ease": ease, "scheme": a.transcription, "fallback": a.fallback, "degree": a.degree,
            "phase": a.phase}


def _no_multi_revolution_walkover(a) -> int:
    """--revolutions K >= 1: no such gait exists for the acrobot, whatever its parameters (exit 3)."""
    from walkover.cli.common import EXIT_NO_GAIT

    integer("--revolutions", a.revolutions, low=0, high=100)
    if a.robot != "acrobot":
        raise UsageError("--revolutions is the acrobot's walkover; the bipeds walk")
    msg = (f"no gait exists with {a.revolutions} extra revolution(s) of the swing leg: a full turn takes the swing "
           "leg through the direction normal to the ground, pointing down, where its foot's height is "
           "l (sin q1 - 1) <= 0 (both legs have length l and the hip is l sin q1 above the ground), zero only with "
           "the stance leg exactly upright; the gait problem keeps the swing foot above the ground "
           "between impacts (a touch there is an impact), so no such walkover exists for any robot of Table I's "
           "kind. This is geometry, not Propositions 1-2")
    print(f"walkover synth: {msg}")
    if a.json:
        emit_json({"error": msg, "exit_code": EXIT_NO_GAIT})
    return EXIT_NO_GAIT


def add_parser(sub) -> None:
    s = sub.add_parser("synth", help="synthesize a gait (Sections VIII-IX) and write a gait file",
                       description="Solve the optimal control problem (28)-(36) for one aperture and write the "
                                   "smoothed gait. Exit 0: written; 2: bad input; 3: no gait exists for this "
                                   "aperture (Proposition 1 or 2 fails, or the energy envelope leaves no margin (34) inside W "
                                   "above the clearance and the hip floor); 4: the solver did not converge, or budgets you gave "
                                   "cannot be met (the binding constraint is named); the default budgets give the "
                                   "nearest gait instead, with budgets_met false.")
    from walkover.cli.bipeds import ROBOTS

    s.add_argument("--robot", choices=ROBOTS, default="acrobot",
                   help="acrobot (the paper's walkover, default), or a planar biped walking with the n-DOF VCG "
                        "(threelink: three-link biped with a torso; rabbit: RABBIT); see walkover robots")
    s.add_argument("--gait", choices=["walkover", "compass"], default="walkover",
                   help="acrobot: the paper's walkover (default), or a compass gait whose swing leg passes under the "
                        "hip (synthesized as the bipeds are; its straight legs scuff the ground at mid-stance, which "
                        "touchdown detection ignores, as the literature does)")
    s.add_argument("--revolutions", type=int, default=0,
                   help="acrobot: extra full turns of the swing leg before impact (default 0); K >= 1 exits 3 with "
                        "the reason no such walkover exists")
    s.add_argument("--step-length", type=finite_float, default=None, help="bipeds: step length (m, default 0.5)")
    s.add_argument("--speed", type=finite_float, default=None, help="bipeds: walking speed (m/s, default 0.6)")
    s.add_argument("--landing-speed", type=finite_float, default=None,
                   help="bipeds: least downward speed of the swing foot at touchdown (m/s, default 0.1)")
    s.add_argument("--beta", type=beta_arg, default=None,
                   help="leg aperture at impact, degrees, in [5, 170]; or 'auto': a decision variable in --beta-range, "
                        "chosen on the paper's problem (the budgets are then met at that aperture)")
    s.add_argument("--beta-range", default="20:60", help="LO:HI degrees for --beta auto (default 20:60)")
    s.add_argument("--slope", type=slope_arg, default=0.0,
                   help="ground slope in degrees, positive uphill (default 0), or 'max': the steepest uphill slope with "
                        "a gait meeting the margins and budgets, to 0.1 deg (slope_deg in the summary)")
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

