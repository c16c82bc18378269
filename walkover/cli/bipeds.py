"""The planar bipeds beyond the acrobot: `walkover robots`, `synth --robot`, `validate` of a biped gait file."""
from __future__ import annotations

from walkover.cli.common import (
    EXIT_CHECK,
    EXIT_OK,
    EXIT_SOLVER,
    UsageError,
    emit_json,
    keeping_recording,
    progress,
    serve_until_interrupted,
)
from walkover.common.outputs import Output, plan_outputs

ROBOTS = ("acrobot", "threelink", "rabbit")


def robots() -> list[dict]:
    """Every robot walkover models: degrees of freedom, motors, links and where its parameters come from."""
    from walkover.theory.biped import load

    out = [{"robot": "acrobot", "dof": 2, "motors": ["hip"], "links": ["stance leg", "swing leg"],
            "gaits": "walkover (synth --beta DEG); compass (synth --gait compass --step-length M --speed M/S)",
            "source": "Table I of Kao-Vukovich and Maggiore (mjcf/acrobot.xml)"}]
    for name in ROBOTS[1:]:
        r = load(name)
        out.append({"robot": name, "dof": r.n, "motors": list(r.actuated), "links": [k.name for k in r.links],
                    "gaits": "walking (synth --robot NAME --step-length M --speed M/S)", "source": r.citation})
    return out


def cmd_robots(a) -> int:
    rows = robots()
    for r in rows:
        print(f"{r['robot']:10s} {r['dof']} DOF, motors {', '.join(r['motors'])}; links {', '.join(r['links'])}")
        print(f"{'':10s} gaits: {r['gaits']}; parameters: {r['source']}")
    if a.json:
        emit_json({"robots": rows})
    return EXIT_OK


def synth_biped(a) -> int:
    """`walkover synth --robot threelink|rabbit`: a walking gait of the n-DOF VCG at a step length and speed."""
    from walkover.common.values import integer, real
    from walkover.synthesis.biped import NODES, default_spec, synthesize_biped

    if a.robot != "acrobot" and a.gait == "compass":
        raise UsageError("--gait compass is the acrobot's; the bipeds walk with their own gait")
    if a.method != "bezier" and a.degree is not None:
        raise UsageError("--degree is the Bezier design's: give it with --method bezier")
    if a.phase is not None or a.transcription is not None:
        raise UsageError("--phase and --transcription are the walkover's; a biped's Bezier phase is its virtual stance "
                         "leg (BEZIER_PHASE in mjcf/<robot>.py), and its VCG is collocated")
    a.step_length = 0.5 if a.step_length is None else a.step_length
    a.speed = 0.6 if a.speed is None else a.speed
    real("--step-length", a.step_length, low=0.05, high=1.5)
    real("--speed", a.speed, low=0.05, high=3.0)
    spec = _biped_spec(a, default_spec(a.robot, a.step_length, a.speed))
    nodes = integer("--nodes (collocation intervals)", NODES if a.nodes is None else a.nodes, low=8, high=120)
    for note in plan_outputs([Output("-o", a.output, "gait")], force=a.force):
        progress(note)
    kind = "compass" if a.robot == "acrobot" else "walking"
    progress(f"synthesizing a {a.robot} {kind} gait: step {a.step_length:g} m at {a.speed:g} m/s (building the NLP "
             "takes a while the first time) ...")
    try:
        gait = synthesize_biped(a.robot, spec, nodes=nodes, progress=progress, method=a.method, degree=a.degree)
    except RuntimeError as e:
        message = str(e)
        if spec.max_torque is not None:
            message += f"; asked: every motor within {spec.max_torque:g} N m. " + _unbudgeted_peak(a, spec, nodes)
        print(f"walkover synth: {message}")
        if a.json:
            emit_json({"error": message, "exit_code": EXIT_SOLVER})
        return EXIT_SOLVER
    gait.save(a.output)
    from walkover.gait.biped_checks import peak_torque

    summary = {"robot": gait.robot, "gait": "compass" if a.robot == "acrobot" else "walking",
               "scuff_depth": gait.scuff_depth, "peak_torque": peak_torque(gait),
               "step_length": spec.step_length, "speed": gait.speed, "delta": gait.delta,
               "eigenvalue": gait.eigenvalue, "theta_dot_b": gait.theta_dot_b, "period": gait.period,
               "theta_b": gait.theta_b, **gait.solver}
    print(f"wrote {a.output}")
    for k, v in summary.items():
        if k != "offset":
            print(f"  {k:16s} {v}")
    if a.json:
        emit_json(summary)
    return EXIT_OK


def _unbudgeted_peak(a, spec, nodes: int) -> str:
    """What the same request needs without the torque budget: the number a failed budget is measured against."""
    from dataclasses import replace

    from walkover.gait.biped_checks import peak_torque
    from walkover.synthesis.biped import synthesize_biped

    progress("solving the same request without the torque budget, to compare ...")
    try:
        free = synthesize_biped(a.robot, replace(spec, max_torque=None), nodes=nodes, method=a.method, degree=a.degree)
    except RuntimeError:
        return "Without the budget the request has no gait either: the budget is not what fails"
    peak = peak_torque(free)
    return f"Without it, the request's gait needs {peak if peak is not None else float('nan'):.3g} N m: raise " \
           "--max-torque towards that"


# the walkover's synth options a biped gait takes, as its BipedSpec field (in the same sense: the swing foot's
# clearance bump, the least theta_dot^2 along the step, J_reg's weight, the stance foot's friction cone and
# least normal force, every motor's torque bound), each with the bounds it is checked against
BIPED_SPEC_OPTIONS = {"clearance": ("clearance", -0.2, 0.5), "epsilon": ("epsilon", 0.0, 100.0),
                      "gamma": ("gamma", 0.0, 1.0), "friction": ("mu", 0.0, 5.0),
                      "min_normal": ("f_min", -1e4, 1e4), "landing_speed": ("landing_speed", 0.0, 10.0),
                      "max_torque": ("max_torque", 0.0, 1e4)}
# and those it does not: said, not ignored (option, its default)
WALKOVER_ONLY = (("beta", None), ("slope", 0.0), ("cost", "J1"), ("tangent", "auto"), ("impact_cone", None),
                 ("no_budgets", False), ("no_pin", False), ("params", None), ("hip_floor", None),
                 ("relabel", "physical"))


def _biped_spec(a, spec):
    """The robot's default request with the options given on the command line, checked; UsageError names an
    option the bipeds do not take."""
    from dataclasses import replace

    from walkover.common.values import real

    for name, default in WALKOVER_ONLY:
        if getattr(a, name, default) != default:
            raise UsageError(f"--{name.replace('_', '-')} is the acrobot walkover's; a biped gait takes --step-length, "
                             "--speed, --clearance, --epsilon, --gamma, --friction, --min-normal, --landing-speed, "
                             "--max-torque, --nodes and --method")
    given = {}
    for name, (field, low, high) in BIPED_SPEC_OPTIONS.items():
        value = getattr(a, name, None)
        if value is not None:
            given[field] = real(f"--{name.replace('_', '-')}", value, low=low, high=high, strict=False)
    return replace(spec, **given)


def _refuse_walkover_options(a) -> None:
    """The run options the bipeds do not take yet: said, not ignored."""
    for name in ("contact", "robot_params", "torque_limit", "hip"):
        default = {"contact": "pin", "hip": "motor"}.get(name)
        if getattr(a, name, default) != default:
            raise UsageError(f"--{name.replace('_', '-')} is not available for biped gaits yet; the biped run is "
                             "pinned, with the gait's robot")


def _finish_biped_review(record: str, review) -> None:
    """Where the walk's MCAP and rerun recordings are; a served review stays up until Ctrl-C."""
    print(f"recording: {record}  (open with Foxglove, or: walkover info {record})")
    if review.kind == "save":
        print(f"rerun recording: {review.arg}  (open with: rerun {review.arg})")
    elif review.kind == "serve":
        serve_until_interrupted(review, "the review")


def validate_biped(a) -> int:
    """`walkover validate` of a biped gait file: walked in MuJoCo and compared with its predicted cycle."""
    from walkover.common.values import integer, real
    from walkover.gait.biped import BipedGait
    from walkover.validation.evaluate import evaluate_biped, settling_steps
    from walkover.workflows.experiments import plan_recording, recorded_biped_walk

    gait = BipedGait.load(a.gait)
    integer("--steps", a.steps, low=3, high=200)
    real("--perturb", a.perturb, low=-0.5, high=1.0)
    _refuse_walkover_options(a)
    a.record, notes = plan_recording(gait.name, a.record, a.rerun, inputs=[a.gait], force=a.force)
    for note in notes:
        progress(note)
    progress(f"walking {a.gait} ({gait.robot}) in MuJoCo: {a.steps} steps, start {a.perturb:+.0%} off the cycle")
    with keeping_recording(a.command, a.record):
        run, out, review = recorded_biped_walk(gait, a.steps, lambda r: evaluate_biped(gait, r, a.steps, a.perturb != 0),
                                               record=a.record, rerun=a.rerun, start_scale=1 + a.perturb, bind=a.bind)
    checks, measured, passed = out["checks"], out["measured"], out["passed"]
    if run.scuff_depth > 1e-4:
        progress(f"  the swing foot scuffs the ground at mid-stance by up to {run.scuff_depth * 1e3:.1f} mm (ignored by "
                 "touchdown detection: straight legs of equal length cannot clear it)")
    print(f"{gait.name}: {run.steps_completed} steps" + (f", FELL: {run.fall_reason}" if run.fell else ""))
    print(f"  {'':14s} {'predicted':>12s} {'measured':>12s}")
    for k in ("theta_dot_b", "eigenvalue", "period"):
        print(f"  {k:14s} {getattr(gait, k):12.5f} {measured[k]:12.5f}")
    for c in checks:
        print(f"  [{'ok  ' if c['passed'] else 'FAIL'}] {c['name']:58s} {c['value']:>10.4g}  ({c['limit']})")
    print("all checks passed" if passed else "some checks FAILED")
    settle = settling_steps(gait.eigenvalue, abs(a.perturb))
    if not passed and not run.fell and a.steps < settle:
        print(f"  note: the start's {abs(a.perturb):.0%} off the cycle shrinks by the eigenvalue {gait.eigenvalue:.3f} "
              f"per step, so {a.steps} steps leave {abs(a.perturb) * gait.eigenvalue ** a.steps:.1%} of it; the period "
              f"and force checks compare a settled walk: try --steps {settle}")
    _finish_biped_review(a.record, review)
    if a.json:
        emit_json({"gait": gait.name, "robot": gait.robot, "steps_completed": run.steps_completed, "fell": run.fell,
                   "scuff_depth": run.scuff_depth,
                   "fall_reason": run.fall_reason, "passed": passed, "checks": checks,
                   "predicted": {k: getattr(gait, k) for k in ("theta_dot_b", "eigenvalue", "period")},
                   "measured": measured, "impacts": [{"step": i.step, "time": i.time,
                                                      "theta_dot_minus": i.theta_dot_minus} for i in run.impacts]})
    return EXIT_OK if passed else EXIT_CHECK


def disturb_biped(a, push) -> int:
    """`walkover disturb BIPED.json`: the walk pushed at the hip (by default validation.evaluate.biped_push),
    recorded and reviewed as validate's, and whether theta_dot at impact comes back to the fixed point."""
    from walkover.common.values import integer
    from walkover.gait.biped import BipedGait
    from walkover.validation.evaluate import biped_push, biped_recovery, evaluate_biped
    from walkover.workflows.experiments import plan_recording, recorded_biped_walk

    gait = BipedGait.load(a.gait)
    integer("--steps", a.steps, low=3, high=200)
    _refuse_walkover_options(a)
    push = push or biped_push(gait)
    if push.body != "hip":
        raise UsageError(f"--body {push.body}: a biped is pushed at its hip (--body hip)")
    if not 0 <= push.start < a.steps * gait.period:
        raise UsageError(f"--start {push.start:g} s is not within the walk's {a.steps} steps of {gait.period:.3g} s")
    if not 0 < push.duration <= gait.period:
        raise UsageError(f"--duration {push.duration:g} s must be positive and at most one step ({gait.period:.3g} s)")
    a.record, notes = plan_recording(gait.name, a.record, a.rerun, inputs=[a.gait], force=a.force)
    for note in notes:
        progress(note)
    progress(f"disturbing {a.gait} ({gait.robot}): force ({push.force[0]:.4g}, {push.force[1]:.4g}) N at the hip from "
             f"t = {push.start:.3f} s for "
             f"{push.duration:.3f} s; {a.steps} steps")
    run, out, review = recorded_biped_walk(
        gait, a.steps, lambda r: {**evaluate_biped(gait, r, a.steps, False), **biped_recovery(gait, r, push)},
        record=a.record, rerun=a.rerun, bind=a.bind, pushes=[push])
    print(f"{gait.name}: {run.steps_completed} steps" + (f", FELL: {run.fall_reason}" if run.fell else ""))
    after = (f"after {out['recovery_steps']} step(s)" if out["recovery_steps"] is not None
             else "(theta_dot at impact never came back within 1 % of the fixed point)")
    print(f"  recovered: {out['recovered']} {after}; min theta_dot at an impact after the push "
          f"{out['min_theta_dot_after_push']:.3f} rad/s (fixed point {gait.theta_dot_b:.3f} rad/s); peak |h| "
          f"{out['peak_constraint_error']:.3g} rad")
    _finish_biped_review(a.record, review)
    if a.json:
        emit_json({**out, "recording": a.record})
    return EXIT_OK if out["recovered"] else EXIT_CHECK


def add_parser(sub) -> None:
    r = sub.add_parser("robots", help="list the robots walkover models (acrobot, three-link biped, RABBIT)")
    r.add_argument("--json", action="store_true", help="print the list as one JSON object on the last line")
    r.set_defaults(func=cmd_robots)


__all__ = ["ROBOTS", "robots", "cmd_robots", "synth_biped", "validate_biped", "add_parser"]
