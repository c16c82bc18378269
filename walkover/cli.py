"""The `walkover` command line: synth, check (and the physics commands as they land).

Exit codes: 0 success, 1 a check failed, 2 bad input, 3 no gait exists, 4 the solver failed.
Human-readable text goes to stdout; with --json the last stdout line is one JSON object.
"""
from __future__ import annotations

import argparse
import json
import math
import os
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
    from .gait import json_safe

    print(json.dumps(json_safe(obj), allow_nan=False))


def _progress(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def cmd_synth(a) -> int:
    from .synthesis import (
        DEFAULT_BUDGETS,
        Budgets,
        Margins,
        SynthesisError,
        synthesize,
        synthesize_pin_free,
        synthesize_within_budgets,
    )

    if a.beta is None and not a.no_pin:
        raise UsageError("--beta is required (or --no-pin, which searches the aperture)")
    a.beta = 30.0 if a.beta is None else a.beta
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
    for name in ("max_torque", "friction", "impact_cone"):
        v = getattr(a, name)
        if v is not None and v <= 0:
            raise UsageError(f"--{name.replace('_', '-')} {v:g} must be > 0")
    budgets = Budgets(max_torque=a.max_torque, min_normal=a.min_normal, friction=a.friction,
                      impact_cone=a.impact_cone)
    if a.no_budgets and budgets.active:
        raise UsageError("--no-budgets contradicts --max-torque/--min-normal/--friction/--impact-cone; pick one")
    defaults = not budgets.active and not a.no_budgets
    budgets = DEFAULT_BUDGETS if defaults else budgets
    if a.no_pin:
        _progress(f"searching a pin-free walkover (mu = {a.friction or 0.6:g}) over apertures and energy margins ...")
        try:
            gait = synthesize_pin_free(params, a.friction or 0.6, _progress, nodes=a.nodes, relabel=a.relabel)
        except SynthesisError as e:
            print(f"walkover synth: {e}", file=sys.stderr)
            if a.json:
                _emit_json({"error": str(e), "exit_code": e.code})
            return e.code
        return _write_gait(a, gait)
    _progress(f"synthesizing beta={a.beta:g} deg, slope={params.slope_deg:g} deg, cost {a.cost}, "
              f"tangent {a.tangent}, {a.relabel} relabelling, {a.nodes} intervals, budgets {budgets.to_dict()} ...")
    try:
        if defaults:  # the default budgets come with retries (synthesize_within_budgets); budgets you set do not
            gait = synthesize_within_budgets(params, a.beta, a.cost, a.tangent, a.nodes, a.relabel, margins, budgets,
                                             _progress)
        else:
            gait = synthesize(params, a.beta, a.cost, a.tangent, a.nodes, a.relabel, margins, budgets)
    except SynthesisError as e:
        print(f"walkover synth: {e}", file=sys.stderr)
        if a.json:
            _emit_json({"error": str(e), "exit_code": e.code, **e.details})
        return e.code
    return _write_gait(a, gait)


def _write_gait(a, gait) -> int:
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
        **gait.budgets,
        **{f"unbudgeted_{k}": v for k, v in gait.solver.get("unbudgeted", {}).items()},
        "budgets": gait.budgets,
        "limits": gait.limits,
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

    return run_demo(a.out, quick=a.quick)


def cmd_figures(a) -> int:
    from .demo import run_figures

    return run_figures(a.out)


def _load_gait(path: str):
    from .gait import Gait, GaitFileError

    try:
        return Gait.load(path)
    except GaitFileError as e:
        raise UsageError(str(e)) from None


def _thresholds(text: str | None):
    from dataclasses import fields, replace

    from .validation import Thresholds

    th = Thresholds()
    if not text:
        return th
    known = {f.name for f in fields(th)}
    changes = {}
    for item in text.split(","):
        k, _, v = item.partition("=")
        k = k.strip()
        if k not in known:
            raise UsageError(f"unknown threshold '{k}'; known: {', '.join(sorted(known))}")
        try:
            changes[k] = finite_float(v)
        except argparse.ArgumentTypeError as e:
            raise UsageError(f"threshold {k}: {e}") from None
    return replace(th, **changes)


def _physics_setup(a):
    gait = _load_gait(a.gait)
    if a.steps < 1:
        raise UsageError(f"--steps {a.steps} must be >= 1")
    from .runner import DEFAULT_STEPPING

    default_h, default_integrator = DEFAULT_STEPPING[a.contact]
    a.timestep = default_h if a.timestep is None else a.timestep
    a.integrator = a.integrator or default_integrator
    if not a.mu > 0:
        raise UsageError(f"--mu {a.mu:g} must be > 0 (a friction coefficient)")
    if not (a.kp > 0 and a.kd > 0):
        raise UsageError("--kp and --kd must be > 0")
    if not 0 < a.timestep <= 0.005:
        raise UsageError(f"--timestep {a.timestep:g} must lie in (0, 0.005] s")
    try:
        robot = gait.params.with_overrides(a.robot_params)
    except ParamsError as e:
        raise UsageError(f"invalid --robot-params: {e}") from None
    if a.torque_limit is not None and a.torque_limit <= 0:
        raise UsageError("--torque-limit must be > 0")
    if not math.isfinite(gait.theta_dot_b):
        raise UsageError(f"{a.gait}: the gait has no limit cycle (conditions (19) fail); nothing to validate")
    return gait, robot


def _step_progress(steps_total: int, predicted: float):
    def report(n, total, imp):
        print(f"  step {n:3d}/{total}: theta_dot at impact {imp.theta_dot_minus:8.4f} rad/s "
              f"(predicted fixed point {predicted:.4f})", file=sys.stderr, flush=True)
    return report


def _print_checks(result: dict) -> None:
    for c in result["checks"]:
        mark = "ok  " if c["passed"] else "FAIL"
        v = c["value"]
        vs = f"{v:.4g}" if isinstance(v, float) else str(v)
        print(f"  [{mark}] {c['name']:66s} {vs:>10s}  ({c['limit']})")


def _recorded(a, gait, robot, verdict, pushes=(), initial_theta_dot=None):
    from .experiments import recorded_run
    from .review import SinkError, parse_sink

    try:
        parse_sink(a.rerun)
    except SinkError as e:
        raise UsageError(str(e)) from None
    try:
        return recorded_run(gait, a.steps, verdict, robot=robot, record=a.record, rerun=a.rerun, pushes=pushes,
                            initial_theta_dot=initial_theta_dot, progress=_step_progress(a.steps, gait.theta_dot_b),
                            kp=a.kp, kd=a.kd, torque_limit=a.torque_limit, timestep=a.timestep,
                            integrator=a.integrator, contact=a.contact, mu=a.mu)
    except (KeyboardInterrupt, SystemExit):
        print(f"walkover {a.command}: interrupted; the recording so far is kept in {a.record or 'recordings/'}",
              file=sys.stderr)
        raise


def _finish_review(review, path) -> None:
    print(f"recording: {path}  (open with: rerun {path}   or: walkover replay {path} --save OUT.rrd)")
    if review.enabled:
        if review.kind == "save":
            print(f"rerun recording: {review.arg}  (open with: rerun {review.arg})")
        elif review.kind == "serve":
            print("serving the review until Ctrl-C ...", file=sys.stderr, flush=True)
            try:
                while True:
                    import time

                    time.sleep(1.0)
            except KeyboardInterrupt:
                pass


def cmd_validate(a) -> int:
    from .validation import evaluate

    gait, robot = _physics_setup(a)
    th = _thresholds(a.thresholds)
    _progress(f"validating {a.gait} in MuJoCo: {a.steps} steps, {a.integrator} at {a.timestep:g} s, "
              f"kp={a.kp:g}, kd={a.kd:g}, start perturbed by {a.perturb:+.0%} in theta_dot")
    wd0 = (1 + a.perturb) * gait.delta * gait.theta_dot_b
    res, out, path, review = _recorded(a, gait, robot, lambda r: evaluate(gait, r, th, a.perturb != 0),
                                       initial_theta_dot=wd0)
    _report_physics(out, res)
    _finish_review(review, path)
    out["recording"] = path
    if a.json:
        _emit_json(out)
    return EXIT_OK if out["passed"] else EXIT_CHECK


def _report_physics(out: dict, res) -> None:
    p, m = out["predicted"], out["measured"]
    print(f"{out['gait']}: {out['steps_completed']} steps" + (f", FELL: {out['fall_reason']}" if out["fell"] else ""))
    print(f"  {'':14s} {'predicted':>12s} {'measured':>12s}")
    for k in ("theta_dot_b", "eigenvalue", "period"):
        print(f"  {k:14s} {p[k]:12.5f} {m[k]:12.5f}")
    g, c = out["grf"], out["contact"]
    who = "contact" if c["mode"] == "friction" else "pin"
    print(f"  stance-foot normal force ({who}): min {g['min_normal']:.3f} N (predicted {g['predicted_min_normal']:.3f} N, "
          f"weight {g['weight']:.3f} N); max |Ft|/Fn {g['max_friction_ratio']:.3g}", end="")
    if c["mode"] == "friction":
        print(f"\n  frictional contact, mu = {c['mu']:g}: stance foot slip <= {c['max_slip'] * 1e3:.3f} mm/step (rolling "
              f"taken out), lift <= {c['max_stance_lift'] * 1e6:.2f} um, contact force absent in "
              f"<= {c['max_contact_lost']:.1%} of a step" + (f"; {c['failure']}" if "failure" in c else ""))
    else:
        print(f"; a real foot would {'lift' if g['real_foot_would_lift'] else 'stay down'}"
              f"{' and slip' if g['real_foot_would_slip'] else ''} at mu = {g['mu']}")
    print(f"  real-time factor {out['real_time_factor']:.1f}x ({res.physics_steps} physics steps in {res.wall_seconds:.1f} s)")
    _print_checks(out)
    print("all checks passed" if out["passed"] else "some checks FAILED")


def cmd_disturb(a) -> int:
    from .runner import Push
    from .validation import evaluate, paper_push, recovery

    gait, robot = _physics_setup(a)
    if a.force is not None:
        try:
            fx, fz = (finite_float(x) for x in a.force.split(","))
        except (ValueError, argparse.ArgumentTypeError):
            raise UsageError(f"--force '{a.force}' must be FX,FZ in newtons (e.g. --force=-0.9,0)") from None
        if a.start is None or a.duration is None:
            raise UsageError("--force needs --start and --duration (seconds)")
        try:
            push = Push((fx, fz), a.start, a.duration, a.body)
        except ValueError as e:
            raise UsageError(str(e)) from None
    else:
        push = paper_push(gait)
    _progress(f"disturbing {a.gait}: force {push.force} N on the {push.body} from t = {push.start:.3f} s "
              f"for {push.duration:.3f} s; {a.steps} steps")
    th = _thresholds(a.thresholds)
    res, out, path, review = _recorded(
        a, gait, robot, lambda r: {**evaluate(gait, r, th, False), **recovery(gait, r, push)}, [push])
    _report_physics(out, res)
    _finish_review(review, path)
    out["recording"] = path
    print(f"  recovered: {out['recovered']} after {out['recovery_steps']} step(s); min theta_dot after the push "
          f"{out['min_theta_dot_after_push']:.3f} rad/s; peak |h| {out['peak_constraint_error']:.3g}")
    if a.json:
        _emit_json(out)
    return EXIT_OK if out["recovered"] else EXIT_CHECK


def _physics_args(p: argparse.ArgumentParser, steps: int) -> None:
    p.add_argument("gait", help="gait file written by 'walkover synth'")
    p.add_argument("--steps", type=int, default=steps, help=f"impacts to simulate (default {steps})")
    p.add_argument("--contact", choices=["pin", "friction"], default="pin",
                   help="pin: a weld holds the stance foot (the paper's assumption, default); friction: no pin, "
                        "0.2 mm feet on MuJoCo's frictional contact (reports slip, lift and lost contact; see the README)")
    p.add_argument("--mu", type=finite_float, default=0.6, help="friction coefficient for --contact friction")
    p.add_argument("--robot-params", default=None,
                   help="simulate a robot with other parameters than the gait's (model mismatch), e.g. m=0.33")
    p.add_argument("--kp", type=finite_float, default=1e4, help="controller gain Kp (default 1e4)")
    p.add_argument("--kd", type=finite_float, default=200.0, help="controller gain Kd (default 200)")
    p.add_argument("--torque-limit", type=finite_float, default=None, help="saturate the hip torque (N m)")
    p.add_argument("--timestep", type=finite_float, default=None,
                   help="MuJoCo timestep in s (default 5e-4 pinned, 1e-4 with --contact friction)")
    p.add_argument("--integrator", choices=["rk4", "euler"], default=None,
                   help="rk4: controller inside every stage (default when pinned); euler: torque held over each step "
                        "(default with --contact friction)")
    p.add_argument("--thresholds", default=None, help="override check thresholds, e.g. fixed_point_rtol=0.01,mu=0.8")
    p.add_argument("--json", action="store_true", help="print the result as one JSON object on the last line")
    p.add_argument("--record", default=None, help="MCAP recording path (default recordings/<gait>-<time>.mcap)")
    p.add_argument("--rerun", default="none", help="also review in rerun: save:PATH.rrd | serve | connect:URL | none")


def cmd_info(a) -> int:
    from .recording import RecordingError, recording_info

    try:
        info = recording_info(a.file)
    except RecordingError as e:
        print(f"walkover info: {e}", file=sys.stderr)
        return EXIT_USAGE
    print(f"{info['file']}: gait {info['gait']}, walkover {info['version']}, recorded {info['wall_clock_start']}")
    print(f"  {info['steps']} steps, {info['duration_s']:.2f} s of simulation, {info['messages']} messages")
    for topic, n in sorted(info["topics"].items()):
        print(f"    {topic:22s} {n}")
    print(f"  robot: {info['robot_params']}")
    print(f"  attachments: {', '.join(info['attachments']) or 'none'}")
    if info["finished_run"]:
        print(f"  checks passed: {info['checks_passed']}")
    else:
        print("  no result record: the run did not finish (interrupted or killed)")
    if a.json:
        _emit_json(info)
    return EXIT_OK


def cmd_replay(a) -> int:
    from .recording import RecordingError, read_recording
    from .review import replay

    if bool(a.save) == bool(a.serve):
        raise UsageError("give exactly one of --save OUT.rrd or --serve")
    if a.save and not a.save.endswith(".rrd"):
        raise UsageError(f"--save {a.save}: the output must end in .rrd")
    try:
        rec = read_recording(a.file)
    except RecordingError as e:
        print(f"walkover replay: {e}", file=sys.stderr)
        return EXIT_USAGE
    sink = f"save:{a.save}" if a.save else "serve"
    review = replay(rec, sink)
    if a.save:
        print(f"wrote {a.save} ({len(rec.impacts)} steps, {len(rec.samples['t'])} samples); open with: rerun {a.save}")
    else:
        print(f"serving {a.file} until Ctrl-C (rerun --connect {review.url})", file=sys.stderr)
        try:
            import time

            while True:
                time.sleep(1.0)
        except KeyboardInterrupt:
            pass
    return EXIT_OK


def cmd_recover(a) -> int:
    from .recording import RecordingError, recover

    try:
        out = recover(a.file, a.output)
    except RecordingError as e:
        print(f"walkover recover: {e}", file=sys.stderr)
        return EXIT_USAGE
    state = "was already complete" if out["source_was_complete"] else "had a torn end"
    print(f"wrote {a.output}: {out['messages']} messages on {out['channels']} channels, {out['metadata']} metadata "
          f"records, {out['attachments']} attachments (the source {state})")
    return EXIT_OK


def cmd_sweep(a) -> int:
    from .sweep import frange, points, run_sweep, sweep_figure, write_tables

    try:
        betas, slopes = frange(a.beta), frange(a.slope)
        tangents = ["auto"] if a.tangent == "auto" else frange(a.tangent)
    except ValueError as e:
        raise UsageError(str(e)) from None
    if any(not 0 < b < 180 for b in betas):
        raise UsageError("every --beta must lie strictly between 0 and 180 degrees")
    if any(abs(s) >= 30 for s in slopes):
        raise UsageError("every --slope must satisfy |slope| < 30 degrees")
    if a.workers < 1:
        raise UsageError("--workers must be >= 1")
    specs = points(betas, slopes, tangents, a.cost, a.validate, a.steps)
    _progress(f"sweep: {len(specs)} points, {a.workers} worker(s), executor {a.executor} -> {a.output}/")
    if a.executor == "ray":
        try:
            import ray  # noqa: F401
        except ImportError:
            raise UsageError("--executor ray needs Ray: pip install 'walkover[ray]'") from None
    rows = run_sweep(specs, a.output, a.workers, a.executor)
    csv_path, json_path = write_tables(rows, a.output)
    fig = sweep_figure(rows, a.output)
    ok = sum(r["status"] == "ok" for r in rows)
    print(f"{ok}/{len(rows)} points have a gait; tables {csv_path}, {json_path}; figure {fig}")
    return EXIT_OK


def cmd_render(a) -> int:
    from .render import RenderError, choose_backend

    try:
        backend = choose_backend()  # before mujoco makes a GL context
    except RenderError as e:
        print(f"walkover render: {e}", file=sys.stderr)
        return EXIT_USAGE
    from .render import frames_from_samples, write_mp4

    if not a.output.endswith(".mp4"):
        raise UsageError(f"-o {a.output}: the output must end in .mp4")
    if a.input.endswith(".mcap"):
        from .params import Params
        from .recording import RecordingError, read_recording

        try:
            rec = read_recording(a.input)
        except RecordingError as e:
            print(f"walkover render: {e}", file=sys.stderr)
            return EXIT_USAGE
        params, samples = Params.from_dict(rec.metadata["robot_params"]), rec.samples
    else:
        from .runner import run

        gait = _load_gait(a.input)
        _progress(f"walking {a.input} for {a.steps} steps in MuJoCo ...")
        res = run(gait, a.steps)
        params = gait.params
        samples = {"t": res.t, "q1": res.q[:, 0], "q2": res.q[:, 1], "stance": res.stance,
                   "stance_x": _stance_x(res)}
    _progress(f"rendering with MUJOCO_GL={backend} at {a.fps:g} fps ...")
    try:
        n = write_mp4(frames_from_samples(params, samples, a.fps, a.width, a.height), a.output, a.fps)
    except RenderError as e:
        print(f"walkover render: {e}", file=sys.stderr)
        return EXIT_USAGE
    print(f"wrote {a.output}: {n} frames, {n / a.fps:.1f} s")
    return EXIT_OK


def _stance_x(res):
    """Stance-foot position along the ground per sample (the foot stays put between impacts)."""
    import numpy as np

    x = np.zeros(len(res.t))
    bounds = [0.0] + [i.time for i in res.impacts]
    feet = [0.0]
    for k in range(1, len(bounds)):
        sel = res.t >= bounds[k]
        if sel.any():
            feet.append(res.swing_foot[np.argmax(sel) - 1, 0] if np.argmax(sel) > 0 else feet[-1])
    for k, b in enumerate(bounds):
        x[res.t >= b] = feet[min(k, len(feet) - 1)]
    return x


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
    s.add_argument("--beta", type=finite_float, default=None, help="leg aperture at impact, degrees, in (0, 180)")
    s.add_argument("--slope", type=finite_float, default=0.0, help="ground slope in degrees, positive uphill (default 0)")
    s.add_argument("--cost", choices=["J1", "J2", "margin", "effort"], default="J1",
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
    s.add_argument("--no-pin", action="store_true",
                   help="search aperture, tangent and energy margin for a walkover needing no pin (Fn > 0, friction "
                        "--friction, default 0.6, impulse in the cone)")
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

    d = sub.add_parser("demo", help="the paper's story end to end, checked in MuJoCo, with recordings and figures",
                       description="Synthesize the beta = pi/4 gaits (J1, J2), validate both in MuJoCo, show what the "
                                   "paper's relabelling does in physics, run the 'paper' push, walk 2 degrees uphill; "
                                   "write recordings (MCAP and rerun) and figures; print a summary table.")
    d.add_argument("--out", default="recordings", help="output folder (default recordings/)")
    d.add_argument("--quick", action="store_true", help="fewer steps per run (for tests)")
    d.set_defaults(func=cmd_demo)
    fg = sub.add_parser("figures", help="regenerate the paper's figures from real runs (PNG)")
    fg.add_argument("--out", default="recordings/figures", help="output folder (default recordings/figures)")
    fg.set_defaults(func=cmd_figures)
    sw = sub.add_parser("sweep", help="synthesize (and validate) a grid of apertures, slopes and tangents in parallel",
                        description="Every point is synthesized in a worker process; finished points are kept in "
                                    "OUT/points, so a rerun resumes. Writes OUT/sweep.csv, OUT/sweep.json and "
                                    "OUT/sweep_map.png (feasibility, eigenvalue, and the Pareto view of min normal "
                                    "force vs eigenvalue vs peak torque vs period).")
    sw.add_argument("--beta", required=True, help="apertures: A:B:STEP (inclusive), a number or a comma list")
    sw.add_argument("--slope", default="0", help="slopes in degrees, same syntax (default 0)")
    sw.add_argument("--tangent", default="auto", help="'auto' or tangent angles in degrees, same syntax")
    sw.add_argument("--cost", choices=["J1", "J2"], default="J1")
    sw.add_argument("--validate", action="store_true", help="also validate every gait in MuJoCo")
    sw.add_argument("--steps", type=int, default=12, help="steps per validation (default 12)")
    sw.add_argument("--workers", type=int, default=max(1, (os.cpu_count() or 2)), help="parallel processes")
    sw.add_argument("--executor", choices=["local", "ray"], default="local",
                    help="local processes, or a Ray cluster (RAY_ADDRESS, else a local Ray instance)")
    sw.add_argument("-o", "--output", required=True, help="output folder")
    sw.set_defaults(func=cmd_sweep)
    rd = sub.add_parser("render", help="headless MuJoCo video (mp4) of a gait or a recorded run",
                        description="A gait file is walked in MuJoCo first; a .mcap recording is rendered from its "
                                    "samples. Uses EGL, else OSMesa (MUJOCO_GL overrides).")
    rd.add_argument("input", help="GAIT.json or RUN.mcap")
    rd.add_argument("-o", "--output", required=True, help="the mp4 to write")
    rd.add_argument("--steps", type=int, default=6, help="steps to walk for a gait file (default 6)")
    rd.add_argument("--fps", type=finite_float, default=30.0)
    rd.add_argument("--width", type=int, default=640)
    rd.add_argument("--height", type=int, default=480)
    rd.set_defaults(func=cmd_render)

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
    db.add_argument("--force", default=None, help="FX,FZ in N (slope frame, +x = walking direction); replaces the "
                    "preset. Write --force=-0.9,0 when FX is negative")
    db.add_argument("--start", type=finite_float, default=None, help="push start time (s)")
    db.add_argument("--duration", type=finite_float, default=None, help="push duration (s)")
    db.add_argument("--body", choices=["hip", "stance", "swing"], default="hip", help="where the push acts")
    db.set_defaults(func=cmd_disturb)

    i = sub.add_parser("info", help="what is in a recording (from its summary, without reading it all)")
    i.add_argument("file", help="an MCAP recording")
    i.add_argument("--json", action="store_true", help="print the summary as JSON on the last line")
    i.set_defaults(func=cmd_info)
    r = sub.add_parser("replay", help="review a recording in rerun, from the MCAP alone")
    r.add_argument("file", help="an MCAP recording")
    r.add_argument("--save", default=None, help="write a .rrd file with the review layout")
    r.add_argument("--serve", action="store_true", help="serve it to a rerun viewer (gRPC and web viewer) until Ctrl-C")
    r.set_defaults(func=cmd_replay)
    rc = sub.add_parser("recover", help="salvage a recording whose writer was killed (no footer)")
    rc.add_argument("file", help="the broken MCAP file")
    rc.add_argument("-o", "--output", required=True, help="the salvaged MCAP file to write")
    rc.set_defaults(func=cmd_recover)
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
