"""Does MuJoCo agree with the theory? Metrics and pass/fail checks of a run against its gait.

Every threshold is an option with a default; a failing check says by how much.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields

import numpy as np

from walkover.common.values import BadValue, real
from walkover.theory.cycle import cycle_profile, friction_ratio


@dataclass(frozen=True)
class Thresholds:
    fixed_point_rtol: float = 0.005
    eigenvalue_atol: float = 0.02
    period_rtol: float = 0.01
    invariance: float = 0.01  # sin(angle) of post-impact velocity off the curve's tangent
    h_plus: float = 1e-3  # |h| right after impact
    # |qd+ measured - P qed+[:2]|, qed+ the plastic impact (9) on the measured extended state (the stance
    # foot's creep included): round-off, 1e-13 rad/s measured. The paper's still-foot map is off by the creep
    # (5e-5 rad/s pinned), reported as impact_map_error_still_foot
    impact_map: float = 1e-9
    impact_map_friction: float = 1e-9
    mass_matrix: float = 1e-9
    grf_rtol: float = 0.02  # measured vs predicted min normal force, relative to max(|pred|, weight)
    pin_drift: float = 1e-6  # m per step
    mu: float = 0.6  # friction coefficient of a real foot, for the lift/slip report
    slip: float = 1e-3  # frictional contact: stance-foot sliding per step, rolling taken out (m)
    lift: float = 1e-4  # frictional contact: how high the stance foot may rise (m)

    def __post_init__(self):
        for f in fields(self):
            real(f.name, getattr(self, f.name), low=0.0)  # a zero or negative tolerance can never pass

    def to_dict(self) -> dict:
        return asdict(self)


def measured_cycle(result, skip: int = 0) -> dict:
    """Fixed point, eigenvalue (ratio of successive deviations of theta_dot^2 at impact) and period."""
    w = np.array([i.theta_dot_minus for i in result.impacts[skip:]])
    times = np.array([i.time for i in result.impacts[skip:]])
    out = {"theta_dot_b": math.nan, "eigenvalue": math.nan, "period": math.nan}
    if len(w) < 3:
        return out
    tail = max(3, len(w) // 4)
    wb = float(np.mean(w[-tail:]))
    out["theta_dot_b"] = wb
    out["period"] = float(np.mean(np.diff(times)[-tail:]))
    dev = w**2 - wb**2
    noise = max(np.abs(dev[-tail:]).max(), 1e-12)
    use = np.flatnonzero(np.abs(dev[:-1]) > 20 * noise)  # pairs well above the converged noise
    if use.size:
        a, b = dev[use], dev[use + 1]
        out["eigenvalue"] = float(a @ b / (a @ a))
    return out


def _invariance(result, gait, controller_params=None) -> tuple[float, float, list]:
    """Largest |h+| and sin(angle) between qd+ and the constraint's tangent line after each impact, and the
    controller's reading (theta_dot, h) right after each."""
    from walkover.physics.controller import VHCController

    ctrl = VHCController(gait, params=controller_params)
    worst_angle, worst_h, after = 0.0, 0.0, []
    for imp in result.impacts:
        out = ctrl(imp.q_plus, imp.qd_plus)
        after.append(out)
        _, dh, _ = gait.curve.h(imp.q_plus)
        n = np.linalg.norm(dh) * np.linalg.norm(imp.qd_plus)
        worst_angle = max(worst_angle, abs(float(dh @ imp.qd_plus)) / n if n > 0 else 0.0)
        worst_h = max(worst_h, abs(out.h))
    return worst_angle, worst_h, after


def start_speed(gait, perturb: float) -> float:
    """theta_dot right after the first impact, `perturb` (a fraction) off the limit cycle's delta * theta_dot_b."""
    perturb = real("perturb", perturb, low=-0.9, high=10.0)
    return (1 + perturb) * gait.delta * gait.theta_dot_b


def _settled_grf(result) -> tuple[float, float]:
    """Min normal force and max friction ratio over converged steps (theta_dot at impact within 0.2 %)."""
    wb = measured_cycle(result)["theta_dot_b"]
    settled = [i for i in result.impacts if math.isfinite(wb) and abs(i.theta_dot_minus / wb - 1) < 2e-3][1:]
    settled = settled or result.impacts[-3:]
    return (min((i.grf_min_normal for i in settled), default=math.nan),
            max((i.grf_max_ratio for i in settled), default=math.nan))


def _contact(result, th: Thresholds, check) -> dict:
    """Frictional contact only: slip, lift and the trailing foot's take-off, checked; the summary either way."""
    contact = {"mode": result.contact, "mu": result.mu, "max_slip": 0.0, "max_stance_lift": 0.0,
               "max_contact_lost": 0.0}
    if result.contact != "friction":
        return contact
    contact.update(max_slip=result.max_slip, max_stance_lift=result.max_stance_lift,
                   max_contact_lost=max((i.contact_lost for i in result.impacts), default=0.0))
    # a foot that lost its footing ends the run, so the failing step is measured too
    if result.fell and result.fall_reason.startswith("stance foot"):
        contact["failure"] = result.fall_reason
    check("stance foot slip per step, rolling taken out (m)", contact["max_slip"], f"<= {th.slip}",
          contact["max_slip"] <= th.slip and "slid" not in result.fall_reason)
    check("stance foot lift (m)", contact["max_stance_lift"], f"<= {th.lift}",
          contact["max_stance_lift"] <= th.lift and "lifted" not in result.fall_reason)
    trailing = [i.trailing_foot_vz for i in result.impacts]
    check("trailing foot leaves the ground at every impact (rigid impact law)", min(trailing, default=math.nan),
          "> 0", bool(trailing) and min(trailing) > 0)
    return contact


def evaluate(gait, result, thresholds: Thresholds = Thresholds(), perturbed: bool = True) -> dict:
    """The metrics and checks of `walkover validate` as one JSON-ready dict."""
    th = thresholds
    predicted = {"theta_dot_b": gait.theta_dot_b, "eigenvalue": gait.eigenvalue, "period": gait.period}
    measured = measured_cycle(result)
    profile = cycle_profile(gait)
    fn_pred = float(profile.grf[:, 1].min())
    fn_min, ratio = _settled_grf(result)
    friction = result.contact == "friction"
    imp_err = max((float(np.abs(i.qd_plus - i.predicted_qd_plus).max()) for i in result.impacts), default=math.nan)
    still_err = max((float(np.abs(i.qd_plus - i.still_foot_qd_plus).max()) for i in result.impacts), default=math.nan)
    drift = max((i.foot_drift for i in result.impacts), default=math.nan)
    angle, hplus, after = _invariance(result, gait) if result.impacts else (math.nan, math.nan, [])
    trailing = [i.trailing_foot_vz for i in result.impacts]
    checks = []

    def check(name, value, limit, ok):
        checks.append({"name": name, "value": value, "limit": limit, "passed": bool(ok)})

    check("walked all steps", result.steps_completed, f"= {result.steps_requested}",
          result.steps_completed == result.steps_requested and not result.fell)
    rel = abs(measured["theta_dot_b"] / predicted["theta_dot_b"] - 1)
    check("fixed point theta_dot_b: rel. error", rel, f"<= {th.fixed_point_rtol}", rel <= th.fixed_point_rtol)
    if perturbed:
        err = abs(measured["eigenvalue"] - predicted["eigenvalue"])
        check("eigenvalue: abs. error", err, f"<= {th.eigenvalue_atol}", err <= th.eigenvalue_atol)
    rel = abs(measured["period"] / predicted["period"] - 1)
    check("period: rel. error", rel, f"<= {th.period_rtol}", rel <= th.period_rtol)
    check("hybrid invariance: post-impact velocity off the constraint (sin)", angle, f"<= {th.invariance}",
          angle <= th.invariance)
    check("hybrid invariance: |h| after impact", hplus, f"<= {th.h_plus}", hplus <= th.h_plus)
    lim = th.impact_map_friction if friction else th.impact_map
    check("impact vs analytic plastic impact (9) on the same extended state (rad/s)", imp_err, f"<= {lim}",
          imp_err <= lim)
    which = "D, the pinned block of D_e" if result.contact == "hinge" else "D_e"  # the hinge has no free foot
    check(f"MuJoCo mass matrix vs analytic {which}", result.mass_matrix_error, f"<= {th.mass_matrix}",
          result.mass_matrix_error <= th.mass_matrix)
    contact = _contact(result, th, check)
    grf_err = abs(fn_min - fn_pred) / max(abs(fn_pred), gait.model.weight)
    check("min normal force vs prediction: error / max(|predicted|, weight)", grf_err, f"<= {th.grf_rtol}",
          grf_err <= th.grf_rtol)
    if not friction:
        check("pinned foot drift per step (m)", drift, f"<= {th.pin_drift}", drift <= th.pin_drift)
    check("swing foot stays above the ground between impacts (times below)", result.penetrations, "= 0",
          result.penetrations == 0)
    return {
        "gait": gait.name, "contact": contact, "steps_completed": result.steps_completed, "fell": result.fell,
        "fall_reason": result.fall_reason, "predicted": predicted, "measured": measured,
        "impact_map_error": imp_err, "impact_map_error_still_foot": still_err,
        "mass_matrix_error": result.mass_matrix_error,
        "hybrid_invariance": {"max_velocity_off_constraint": angle, "max_h_plus": hplus},
        "grf": {
            "min_normal": fn_min, "max_friction_ratio": ratio, "predicted_min_normal": fn_pred,
            "predicted_max_friction_ratio": float(friction_ratio(profile.grf).max()), "weight": gait.model.weight,
            "real_foot_would_lift": bool(fn_min < 0), "real_foot_would_slip": bool(ratio > th.mu), "mu": th.mu,
            "trailing_foot_lifts_every_impact": bool(all(v > 0 for v in trailing)) if trailing else False,
        },
        "swing_foot_penetrations": result.penetrations, "min_swing_height": result.min_swing_height,
        "pin_drift_max": drift, "real_time_factor": result.real_time_factor, "sim_seconds": result.sim_seconds,
        "wall_seconds": result.wall_seconds, "integrator": result.integrator, "timestep": result.timestep,
        "impacts": [{"step": i.step, "time": i.time, "theta_dot_minus": i.theta_dot_minus,
                     "theta_dot_plus": float(out.theta_dot), "impulse": [float(x) for x in i.impulse],
                     "h_plus": float(out.h)} for i, out in zip(result.impacts, after)],
        "checks": checks, "passed": all(c["passed"] for c in checks),
    }


PAPER_PUSH_FRACTION = 0.15  # of the robot's weight: close to a halt in step 7 for the beta = 45 deg J1 gait
PAPER_PUSH_DURATION = 0.45  # s, as in Fig. 10 (t = 5.9 s to 6.35 s)
PAPER_PUSH_PHASE = 0.55  # start, as a fraction of the predicted period into step 6


def paper_push(gait):
    """Fig. 10: a push against the walking direction at the hip for 0.45 s during step 6."""
    from walkover.physics.runner import Push

    T = gait.period
    return Push((-PAPER_PUSH_FRACTION * gait.model.weight, 0.0), start=(5 + PAPER_PUSH_PHASE) * T,
                duration=PAPER_PUSH_DURATION, body="hip")


def check_push(gait, steps: int, push) -> None:
    """A push must start while the robot still walks: before about `steps` predicted periods have passed."""
    end = steps * gait.period
    if push.start >= end:
        raise BadValue(f"the push starts after the run ends: at t = {push.start:g} s, while {steps} steps take about "
                       f"{end:.3g} s ({gait.period:.3g} s each); start it earlier or walk more steps")


def recovery(gait, result, push, tol: float = 0.01) -> dict:
    """Steps after the push until theta_dot at impact is within tol of theta_dot_b*, and peak errors."""
    end = push.start + push.duration
    after = [i for i in result.impacts if i.time >= end]
    steps, recovered = None, False
    for n, imp in enumerate(after, 1):
        if abs(imp.theta_dot_minus / gait.theta_dot_b - 1) <= tol:
            steps, recovered = n, not result.fell
            break
    window = result.t >= push.start
    return {
        "recovered": bool(recovered and not result.fell),
        "recovery_steps": steps,
        "fell": result.fell,
        "fall_reason": result.fall_reason,
        "peak_constraint_error": float(np.abs(result.h[window]).max()) if window.any() else math.nan,
        "min_theta_dot_after_push": float(result.theta_dot[window].min()) if window.any() else math.nan,
        "push": {"force": list(push.force), "start": push.start, "duration": push.duration, "body": push.body,
                 "impulse": push.impulse.tolist()},
    }


def evaluate_biped(gait, run, steps: int, perturbed: bool = True) -> dict:
    """The checks of `walkover validate` for a biped's walk (physics.biped.walk_biped): the measured cycle (the
    fixed point by Aitken's extrapolation of theta_dot^2 at impact, the eigenvalue from successive changes)
    against the gait's prediction, the model against MuJoCo, the constraint error and the feet."""
    w = np.array([i.theta_dot_minus for i in run.impacts])
    times = np.array([i.time for i in run.impacts])
    durations = np.diff(times)  # whole steps, impact to impact: step k + 1 starts from impact k's state
    measured = {"theta_dot_b": math.nan, "eigenvalue": math.nan,
                "period": float(np.mean(durations[-max(3, len(durations) // 4):])) if durations.size else math.nan}
    x = w**2
    if x.size >= 3:
        dx = np.diff(x)
        use = np.flatnonzero(np.abs(dx[:-1]) > 1e-3 * x[-1])  # pairs of successive changes above the noise
        lam = float(dx[use + 1] @ dx[use] / (dx[use] @ dx[use])) if use.size else 0.0
        if perturbed and use.size:
            measured["eigenvalue"] = lam
        # the Poincare map is linear near its fixed point: Aitken's extrapolation of theta_dot^2 at impact
        fixed = x[-1] + lam * dx[-1] / (1 - lam) if abs(1 - lam) > 1e-9 else x[-1]
        measured["theta_dot_b"] = float(math.sqrt(fixed)) if fixed > 0 else math.nan
        measured["period"] = _period_at(fixed, x[:-1], durations, measured["period"])
    checks = []

    def check(name, value, limit, ok):
        checks.append({"name": name, "value": value, "limit": limit, "passed": bool(ok)})

    check("walked all steps", run.steps_completed, f"= {steps}", run.steps_completed == steps and not run.fell)
    err = abs(measured["theta_dot_b"] / gait.theta_dot_b - 1)
    check("fixed point theta_dot_b: rel. error", err, "<= 0.005", err <= 0.005)
    if perturbed:
        e = abs(measured["eigenvalue"] - gait.eigenvalue)
        check("eigenvalue: abs. error", e, "<= 0.02", e <= 0.02)
    rel = abs(measured["period"] / gait.period - 1)
    check("period: rel. error", rel, "<= 0.01", rel <= 0.01)
    check("MuJoCo mass matrix vs the model derived from the MJCF", run.mass_matrix_error, "<= 1e-09",
          run.mass_matrix_error <= 1e-9)
    hmax = max((i.max_abs_h for i in run.impacts), default=math.nan)
    check("peak constraint error |h| (rad)", hmax, "<= 0.001", hmax <= 1e-3)
    fn = min((i.grf_min_normal for i in run.impacts), default=math.nan)
    check("stance foot normal force (N)", fn, "> 0", fn > 0)
    trail = min((i.trailing_foot_vz for i in run.impacts), default=math.nan)
    check("trailing foot leaves the ground at impact (m/s)", trail, ">= -1e-6", trail >= -1e-6)
    off = _biped_off_constraint(gait, run)
    check("hybrid invariance: post-impact velocity off the constraint (sin)", off, "<= 0.01", off <= 0.01)
    err, fn_min, fn_pred = _biped_grf_error(gait, run, measured["theta_dot_b"])
    measured["min_normal_force"] = fn_min
    check("min normal force vs prediction: error / max(|predicted|, weight)", err, "<= 0.02", err <= 0.02)
    return {"measured": measured, "checks": checks, "passed": all(c["passed"] for c in checks),
            "predicted_min_normal_force": fn_pred}


def settling_steps(eigenvalue: float, perturb: float, within: float = 0.01, fit: int = 2) -> int:
    """Steps a walk started `perturb` off its cycle needs before the start's deviation, shrinking by the
    eigenvalue per step, is below `within`, plus `fit` steps for the extrapolations to use."""
    if perturb <= within or not 0.0 < eigenvalue < 1.0:
        return fit + 1
    return int(math.ceil(math.log(within / perturb) / math.log(eigenvalue))) + fit


def _period_at(fixed: float, x: np.ndarray, durations: np.ndarray, settled: float) -> float:
    """A step's duration at the fixed point theta_dot^2 = `fixed`: near it the duration is affine in the
    theta_dot^2 the step starts from (at the impact before it), so a line through the last quarter (at least
    three) of the measured (x, duration) pairs, extrapolated as Aitken's is for theta_dot; `settled` (the last
    steps' mean) where those steps start too alike to fit a line."""
    x, durations = x[-max(3, x.size // 4):], durations[-max(3, x.size // 4):]
    if x.size < 2 or np.ptp(x) <= 1e-6 * abs(fixed) or not math.isfinite(fixed):
        return settled
    slope, intercept = np.polyfit(x, durations, 1)
    return float(intercept + slope * fixed)


def _biped_off_constraint(gait, run) -> float:
    """The largest sin of the angle between a post-impact velocity and sigma'(theta_a), the curve's direction
    where the next step starts (0: the impact lands on the constraint manifold, hybrid invariance)."""
    from walkover.theory.biped_vcg import vcg_functions

    n = len(gait.q[0])
    a = np.array(vcg_functions(gait.robot)["field"](gait.q[0], gait.u[0], np.zeros(n - 1))[0]).ravel()
    worst = 0.0
    for imp in run.impacts:
        v = np.asarray(imp.qd_plus, float)
        cos = float(v @ a / (np.linalg.norm(v) * np.linalg.norm(a)))
        worst = max(worst, math.sqrt(max(0.0, 1 - cos**2)) if cos > 0 else 1.0)
    return worst if run.impacts else math.nan


def _biped_grf_error(gait, run, theta_dot_b: float) -> tuple[float, float, float]:
    """The settled steps' lowest stance-foot normal force against the limit cycle's (gait.biped_checks.
    cycle_profile), relative to the larger of the prediction and the weight; steps are settled when theta_dot
    at impact is within 0.2 % of the measured fixed point (the last three if none are)."""
    from walkover.gait.biped_checks import cycle_profile
    from walkover.theory.biped import load

    grf = cycle_profile(gait)["grf"]
    pred = float(grf[:, 1].min()) if grf is not None else math.nan
    settled = [i for i in run.impacts if math.isfinite(theta_dot_b) and abs(i.theta_dot_minus / theta_dot_b - 1) < 2e-3]
    settled = settled[1:] or run.impacts[-3:]
    fn = min((i.grf_min_normal for i in settled), default=math.nan)
    return abs(fn - pred) / max(abs(pred), load(gait.robot).weight), fn, pred


BIPED_PUSH = (0.2, 0.1, 2.5)  # a biped's default push: this fraction of its weight forward, for s, from step periods


def biped_push(gait):
    """The default push for a biped (not the paper's, which is the acrobot's): BIPED_PUSH[0] of the robot's
    weight forward at the hip for BIPED_PUSH[1] s, from BIPED_PUSH[2] step periods in (mid-way through step 3)."""
    from walkover.physics.values import Push
    from walkover.theory.biped import load

    share, duration, periods = BIPED_PUSH
    return Push((share * load(gait.robot).weight, 0.0), periods * gait.period, duration, "hip")


def biped_recovery(gait, run, push, tol: float = 0.01) -> dict:
    """Steps after a push until theta_dot at impact is within tol of theta_dot_b* again, the lowest theta_dot at
    an impact after it, and the peak |h| of the steps it touched."""
    end = push.start + push.duration
    after = [i for i in run.impacts if i.time >= end]
    steps = next((n for n, imp in enumerate(after, 1) if abs(imp.theta_dot_minus / gait.theta_dot_b - 1) <= tol), None)
    touched = [i for i in run.impacts if i.time >= push.start]
    return {
        "recovered": bool(steps is not None and not run.fell),
        "recovery_steps": steps,
        "fell": run.fell,
        "fall_reason": run.fall_reason,
        "peak_constraint_error": max((i.max_abs_h for i in touched), default=math.nan),
        "min_theta_dot_after_push": min((i.theta_dot_minus for i in touched), default=math.nan),
        "push": {"force": list(push.force), "start": push.start, "duration": push.duration, "body": push.body,
                 "impulse": push.impulse.tolist()},
    }

