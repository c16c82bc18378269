"""`walkover validate` and `walkover disturb`: a gait walked in MuJoCo and compared with the theory."""
from __future__ import annotations

import argparse
import math
import sys

from walkover.cli.common import (
    EXIT_CHECK,
    EXIT_OK,
    UsageError,
    emit_json,
    finite_float,
    keeping_recording,
    load_gait,
    progress,
    serve_until_interrupted,
)
from walkover.physics import KD, KP
from walkover.theory.params import ParamsError


def _thresholds(text: str | None):
    """--thresholds name=value,...: the same parser and checks as the library's Thresholds."""
    from dataclasses import fields

    from walkover.common.values import parse_assignments
    from walkover.validation.evaluate import Thresholds

    try:
        return Thresholds(**parse_assignments(text, {f.name for f in fields(Thresholds)}, "threshold"))
    except (TypeError, ValueError) as e:
        raise UsageError(f"--thresholds: {e}") from None


def _physics_setup(a, gait):
    """The simulated robot and every run option, checked (with the outputs) before anything runs."""
    from walkover.physics.arguments import check_run_arguments

    try:
        robot = gait.params.with_overrides(a.robot_params)
    except ParamsError as e:
        raise UsageError(f"invalid --robot-params: {e}") from None
    a.servo = _servo(a, gait)
    robot, a.timestep, a.integrator = check_run_arguments(
        gait, a.steps, robot=robot, kp=a.kp, kd=a.kd, torque_limit=a.torque_limit, timestep=a.timestep,
        integrator=a.integrator, contact=a.contact, mu=a.mu, hip=a.servo)
    _plan_recording(a, gait)
    return robot


def _servo(a, gait):
    """The servo hip of --hip servo (None for the motor); its gains checked."""
    from walkover.physics.servo import ServoHip

    if a.hip != "servo":
        if a.servo_kv is not None:
            raise UsageError("--servo-kv needs --hip servo")
        return None
    if a.servo_kv is None:
        return ServoHip.critically_damped(a.servo_kp, gait.params)
    return ServoHip(a.servo_kp, a.servo_kv)


def _plan_recording(a, gait) -> None:
    """--record and --rerun save: are checked against the gait file and each other before the run."""
    from walkover.workflows.experiments import plan_recording

    a.record, notes = plan_recording(gait.name, a.record, a.rerun, inputs=[a.gait], force=a.force)
    for note in notes:
        progress(note)


def _stepprogress(steps_total: int, predicted: float):
    def report(n, total, imp):
        print(f"  step {n:3d}/{total}: theta_dot at impact {imp.theta_dot_minus:8.4f} rad/s "
              f"(predicted fixed point {predicted:.4f})", file=sys.stderr, flush=True)
    return report


def _number(v, fmt: str = ".4g", unit: str = "") -> str:
    """A number (with its unit) as text, or a bare n/a where there is none (a run too short to measure
    it, a ratio with Fn <= 0)."""
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "n/a"
    text = format(v, fmt) if isinstance(v, float) else str(v)
    return f"{text} {unit}" if unit else text


def _friction_ratio(r) -> str:
    return "n/a (the normal force is not positive throughout)" if r is None or not math.isfinite(r) else f"{r:.3g}"


def _print_checks(result: dict) -> None:
    if result["fell"]:  # the reason first: the checks after a fall fail because of it
        print(f"  why it failed: {result['fall_reason']}")
    for c in result["checks"]:
        mark = "ok  " if c["passed"] else "FAIL"
        print(f"  [{mark}] {c['name']:66s} {_number(c['value']):>10s}  ({c['limit']})")


def _recorded(a, gait, robot, verdict, pushes=(), initial_theta_dot=None):
    from walkover.workflows.experiments import recorded_run

    with keeping_recording(a.command, a.record or "recordings/"):
        return recorded_run(gait, a.steps, verdict, robot=robot, record=a.record, rerun=a.rerun, pushes=pushes,
                            initial_theta_dot=initial_theta_dot, progress=_stepprogress(a.steps, gait.theta_dot_b),
                            kp=a.kp, kd=a.kd, torque_limit=a.torque_limit, timestep=a.timestep,
                            integrator=a.integrator, contact=a.contact, mu=a.mu, bind=a.bind, hip=a.servo)


def _finish_review(review, path) -> None:
    print(f"recording: {path}  (open with: rerun {path}   or: walkover replay {path} --save OUT.rrd)")
    if review.enabled:
        if review.kind == "save":
            print(f"rerun recording: {review.arg}  (open with: rerun {review.arg})")
        elif review.kind == "serve":
            serve_until_interrupted(review, "the review")


def cmd_validate(a) -> int:
    from walkover.gait.biped import is_biped_file
    from walkover.validation.evaluate import evaluate, start_speed

    if is_biped_file(a.gait):
        from walkover.cli.bipeds import validate_biped

        return validate_biped(a)
    th = _thresholds(a.thresholds)
    gait = load_gait(a.gait)
    wd0 = start_speed(gait, a.perturb)
    robot = _physics_setup(a, gait)
    how = (f"servo hip kp={a.servo.kp:g} N m/rad, kv={a.servo.kv:.3g} N m s/rad" if a.servo else
           f"kp={a.kp:g}, kd={a.kd:g}")
    progress(f"validating {a.gait} in MuJoCo: {a.steps} steps, {a.integrator} at {a.timestep:g} s, "
             f"{how}, start perturbed by {a.perturb:+.0%} in theta_dot")
    res, out, path, review = _recorded(a, gait, robot, lambda r: _with_servo(evaluate(gait, r, th, a.perturb != 0),
                                                                             gait, r, a.servo),
                                       initial_theta_dot=wd0)
    _report_physics(out, res)
    _finish_review(review, path)
    out["recording"] = path
    if a.json:
        emit_json(out)
    return EXIT_OK if out["passed"] else EXIT_CHECK


def _with_servo(out: dict, gait, res, servo) -> dict:
    """The servo hip's report: its gains, the graph pieces phi^i, and how far the walk is from the curve."""
    if servo is None:
        return out
    from walkover.physics.servo import graph_pieces

    pieces = graph_pieces(gait)
    out["hip"] = {"kind": "servo", "kp": servo.kp, "kv": servo.kv,
                  "regions": [{"theta": [p.theta_lo, p.theta_hi], "q1": [float(p.q1[0]), float(p.q1[-1])]}
                              for p in pieces],
                  "peak_constraint_error": max((i.max_abs_h for i in res.impacts), default=float("nan")),
                  "peak_torque": float(abs(res.tau).max()) if res.tau.size else float("nan")}
    return out


def _report_physics(out: dict, res) -> None:
    p, m = out["predicted"], out["measured"]
    print(f"{out['gait']}: {out['steps_completed']} steps" + (f", FELL: {out['fall_reason']}" if out["fell"] else ""))
    print(f"  {'':14s} {'predicted':>12s} {'measured':>12s}")
    for k in ("theta_dot_b", "eigenvalue", "period"):
        print(f"  {k:14s} {_number(p[k], '12.5f'):>12s} {_number(m[k], '12.5f'):>12s}")
    g, c = out["grf"], out["contact"]
    who = {"friction": "contact", "hinge": "hinge"}.get(c["mode"], "pin")
    print(f"  stance-foot normal force ({who}): min {_number(g['min_normal'], '.3f', 'N')} (predicted "
          f"{_number(g['predicted_min_normal'], '.3f', 'N')}, weight {g['weight']:.3f} N); max |Ft|/Fn "
          f"{_friction_ratio(g['max_friction_ratio'])}", end="")
    if c["mode"] == "friction":
        print(f"\n  frictional contact, mu = {c['mu']:g}: stance foot slip <= {c['max_slip'] * 1e3:.3f} mm/step (rolling "
              f"taken out), lift <= {c['max_stance_lift'] * 1e6:.2f} um, contact force absent in "
              f"<= {c['max_contact_lost']:.1%} of a step" + (f"; {c['failure']}" if "failure" in c else ""))
    elif not math.isfinite(g["min_normal"]):
        print("; no step settled, so nothing to say about a real foot")
    else:
        print(f"; a real foot would {'lift' if g['real_foot_would_lift'] else 'stay down'}"
              f"{' and slip' if g['real_foot_would_slip'] else ''} at mu = {g['mu']}")
    if "hip" in out:
        s = out["hip"]
        cuts = ", ".join(f"{r['theta'][1]:.3f}" for r in s["regions"][:-1])
        print(f"  servo hip (kp {s['kp']:g} N m/rad, kv {s['kv']:.3g} N m s/rad): {len(s['regions'])} regions "
              f"q2 = phi^i(q1), cut at theta = {cuts} rad; peak |h| {_number(s['peak_constraint_error'], '.3g')}, "
              f"peak servo torque {_number(s['peak_torque'], '.4g', 'N m')}")
    print(f"  real-time factor {out['real_time_factor']:.1f}x ({res.physics_steps} physics steps in {res.wall_seconds:.1f} s)")
    _print_checks(out)
    print("all checks passed" if out["passed"] else "some checks FAILED")


def push_argument(a):
    """--push FX,FZ with --start, --duration and --body as a Push, or None for the command's default push."""
    from walkover.physics.runner import Push

    if a.push is None:
        return None
    try:
        fx, fz = (finite_float(x) for x in a.push.split(","))
    except (ValueError, argparse.ArgumentTypeError):
        raise UsageError(f"--push '{a.push}' must be FX,FZ in newtons (e.g. --push=-0.9,0)") from None
    if a.start is None or a.duration is None:
        raise UsageError("--push needs --start and --duration (seconds)")
    return Push((fx, fz), a.start, a.duration, a.body)


def cmd_disturb(a) -> int:
    from walkover.gait.biped import is_biped_file
    from walkover.validation.evaluate import check_push, evaluate, paper_push, recovery

    if is_biped_file(a.gait):
        from walkover.cli.bipeds import disturb_biped

        return disturb_biped(a, push_argument(a))
    th = _thresholds(a.thresholds)
    gait = load_gait(a.gait)
    push = push_argument(a) or paper_push(gait)
    check_push(gait, a.steps, push)
    robot = _physics_setup(a, gait)
    progress(f"disturbing {a.gait}: force {push.force} N on the {push.body} from t = {push.start:.3f} s "
              f"for {push.duration:.3f} s; {a.steps} steps")
    res, out, path, review = _recorded(
        a, gait, robot, lambda r: {**evaluate(gait, r, th, False), **recovery(gait, r, push)}, [push])
    _report_physics(out, res)
    _finish_review(review, path)
    out["recording"] = path
    after = (f"after {out['recovery_steps']} step(s)" if out["recovery_steps"] is not None
             else "(theta_dot at impact never came back within 1 % of the fixed point)")
    print(f"  recovered: {out['recovered']} {after}; min theta_dot after the push "
          f"{_number(out['min_theta_dot_after_push'], '.3f', 'rad/s')}; peak |h| {_number(out['peak_constraint_error'], '.3g')}")
    if a.json:
        emit_json(out)
    return EXIT_OK if out["recovered"] else EXIT_CHECK


def _physics_args(p: argparse.ArgumentParser, steps: int) -> None:
    p.add_argument("gait", help="gait file written by 'walkover synth'")
    p.add_argument("--steps", type=int, default=steps, help=f"impacts to simulate (default {steps})")
    p.add_argument("--contact", choices=["pin", "hinge", "friction"], default="pin",
                   help="pin: a weld holds the stance foot (the paper's assumption, default); hinge: the stance foot is "
                        "an exact hinge to the ground, moved at each impact (no constraint to solve, faster); friction: "
                        "no pin, 0.2 mm feet on MuJoCo's frictional contact (reports slip, lift and lost contact; see "
                        "the README)")
    p.add_argument("--mu", type=finite_float, default=0.6, help="friction coefficient for --contact friction")
    p.add_argument("--robot-params", default=None,
                   help="simulate a robot with other parameters than the gait's (model mismatch), e.g. m=0.33")
    p.add_argument("--kp", type=finite_float, default=KP, help=f"controller gain Kp (default {KP:g})")
    p.add_argument("--kd", type=finite_float, default=KD, help=f"controller gain Kd (default {KD:g})")
    p.add_argument("--torque-limit", type=finite_float, default=None, help="saturate the hip torque (N m)")
    p.add_argument("--timestep", type=finite_float, default=None,
                   help="MuJoCo timestep in s (default 5e-4 pinned, 1e-4 with --contact friction)")
    p.add_argument("--integrator", choices=["rk4", "euler"], default=None,
                   help="rk4: controller inside every stage (default when pinned); euler: torque held over each step "
                        "(default with --contact friction)")
    p.add_argument("--hip", choices=["motor", "servo"], default="motor",
                   help="motor: a torque motor under tau* (default); servo: Section X's position servo commanded to "
                        "q2 = phi^i(q1) in the region of Q the measured q lies in")
    p.add_argument("--servo-kp", type=finite_float, default=3000.0, help="--hip servo: stiffness (N m/rad, default 3000)")
    p.add_argument("--servo-kv", type=finite_float, default=None,
                   help="--hip servo: damping (N m s/rad; default critically damped, 2 sqrt(kp J) with J the swing "
                        "leg's inertia about the hip)")
    p.add_argument("--thresholds", default=None, help="override check thresholds, e.g. fixed_point_rtol=0.01,mu=0.8")
    p.add_argument("--json", action="store_true", help="print the result as one JSON object on the last line")
    p.add_argument("--record", default=None, help="MCAP recording path (default recordings/<gait>-<time>.mcap)")
    p.add_argument("--rerun", default="none", help="also review in rerun: save:PATH.rrd | serve | connect:URL | none")
    p.add_argument("--bind", default="127.0.0.1",
                   help="address --rerun serve listens on (default 127.0.0.1, this machine only; 0.0.0.0 opens it to "
                        "the network)")
    p.add_argument("--force", action="store_true",
                   help="replace an existing --record or --rerun save: file even if it is not a recording")


def add_parser(sub) -> None:
    v = sub.add_parser("validate", help="execute a gait in MuJoCo and compare with the theory",
                       description="Walk the gait in MuJoCo (pinned foot, or frictional contact) under the VHC controller and "
                                   "check the fixed point, eigenvalue, period, hybrid invariance, impact map, mass "
                                   "matrix and ground reaction forces against the predictions. Exit 0: walked all "
                                   "steps and every check passed; 1: a check failed or it fell; 2: bad input.")
    _physics_args(v, 20)
    v.add_argument("--perturb", type=finite_float, default=0.15,
                   help="start with theta_dot this fraction off the limit cycle, to measure the eigenvalue (default 0.15)")
    v.set_defaults(func=cmd_validate)

    db = sub.add_parser("disturb", help="push the walking robot and measure its recovery (Fig. 10)",
                        description="Walk the gait and apply a force window. The 'paper' preset pushes the hip "
                                    "backwards with 0.15 x the robot's weight for 0.45 s, from 0.55 periods into step 6 "
                                    "(close to a halt in step 7 for the beta = 45 deg J1 gait). Exit 0 if it recovered "
                                    "(theta_dot at impact back within 1% of the fixed point), 1 if not or it fell.")
    _physics_args(db, 16)
    db.add_argument("--preset", choices=["paper"], default="paper", help="the push of Fig. 10 (default)")
    db.add_argument("--push", default=None, help="FX,FZ in N (slope frame, +x = walking direction); replaces the "
                    "preset. Write --push=-0.9,0 when FX is negative")
    db.add_argument("--start", type=finite_float, default=None, help="push start time (s)")
    db.add_argument("--duration", type=finite_float, default=None, help="push duration (s)")
    db.add_argument("--body", choices=["hip", "stance", "swing"], default="hip", help="where the push acts")
    db.set_defaults(func=cmd_disturb)

