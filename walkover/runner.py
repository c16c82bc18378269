"""Executes a gait in MuJoCo under the VHC controller: touchdown location, exact impacts, GRF, falls.

The controller runs inside MuJoCo's control callback, so RK4 (default) integrates the closed
loop itself at fourth order; `euler` holds the torque over each step like a sampled controller.
Per step: mj_forward (kinematics, controller, constraint forces of the current state), the guard,
then the integrator. A touchdown is located inside the step by the Illinois method on the step
length, then the exact plastic impact is applied from MuJoCo's own mass matrix and foot Jacobian.
"""
from __future__ import annotations

import contextlib
import math
import time
from dataclasses import dataclass, field

import mujoco
import numpy as np

from .controller import VHCController
from .gait import Gait
from .model import Acrobot, symbolic
from .params import Params
from .scene import FOOT_RADIUS, Walker

BODIES = ("hip", "stance", "swing")
# (timestep, integrator) by contact. Pinned: RK4 with tau* in its stages. Frictional: MuJoCo's
# contacts misbehave under RK4's stages (theta_dot at impact off by up to 12 %), so semi-implicit
# Euler, whose held torque biases the pin-free gait by -0.2 % in theta_dot_b (+1.7 % in its very
# sensitive period) at 2.5e-4 s and by -0.1 % (+0.6 %) at 1e-4 s.
DEFAULT_STEPPING = {"pin": (5e-4, "rk4"), "friction": (1e-4, "euler")}
SWING_CONTACT_CLEARANCE = 1e-3  # m: the trailing foot's contact comes back once it is this high
LIFT_FAILURE = 5e-3  # m: a stance foot this far up has lost the ground
SLIP_FAILURE = 0.05  # m in one step


@dataclass
class Push:
    """A force window: (fx, fz) in N, slope frame (+x = walking direction), on a body, from start for duration."""

    force: tuple[float, float]
    start: float
    duration: float
    body: str = "hip"  # hip (at the hip point) | stance | swing (at the leg's COM)

    def __post_init__(self):
        if self.body not in BODIES:
            raise ValueError(f"push body '{self.body}' must be one of {BODIES}")
        if not (self.duration > 0 and self.start >= 0 and all(math.isfinite(f) for f in self.force)):
            raise ValueError("a push needs a finite force, start >= 0 and duration > 0")

    def active(self, t: float) -> bool:
        return self.start <= t < self.start + self.duration

    @property
    def impulse(self) -> np.ndarray:
        return np.asarray(self.force, float) * self.duration


@dataclass
class Impact:
    step: int
    time: float
    stance_before: int  # MuJoCo leg standing before the impact (always 1 on frictional contact)
    q_minus: np.ndarray
    qd_minus: np.ndarray
    q_plus: np.ndarray
    qd_plus: np.ndarray
    impulse: np.ndarray  # on the landing foot, slope frame (tangential, normal), N s
    theta_dot_minus: float
    h_plus: float
    hdot_plus: float
    trailing_foot_vz: float  # old stance foot's normal velocity just after impact (> 0: it lifts)
    predicted_qd_plus: np.ndarray  # the analytic physical Delta applied to (q-, qd-)
    foot_drift: float  # pinned: how far the stance foot moved in the step; frictional: its slip (m)
    grf_min_normal: float  # over the step that ended here
    grf_max_ratio: float  # max |Ft|/Fn over the step (inf if Fn <= 0)
    max_abs_h: float  # peak constraint error over the step
    stance_lift: float = 0.0  # frictional contact: highest the stance foot rose above the ground over the step (m)
    contact_lost: float = 0.0  # frictional contact: fraction of the step's physics steps without stance contact force


@dataclass
class RunResult:
    """Everything a run measured. Arrays are sampled every `sample_every` physics steps."""

    gait_name: str
    steps_requested: int
    steps_completed: int
    fell: bool
    fall_reason: str
    timestep: float
    integrator: str
    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    tau: np.ndarray
    theta: np.ndarray
    theta_dot: np.ndarray
    h: np.ndarray
    hdot: np.ndarray
    grf: np.ndarray  # (tangential, normal) force on the stance foot, slope frame, N
    stance: np.ndarray
    hip: np.ndarray  # hip position, slope frame
    swing_foot: np.ndarray
    impacts: list[Impact] = field(default_factory=list)
    penetrations: int = 0  # times the swing foot went below the ground between impacts
    min_swing_height: float = math.inf
    mass_matrix_error: float = 0.0
    wall_seconds: float = 0.0
    sim_seconds: float = 0.0
    physics_steps: int = 0
    pushes: list[Push] = field(default_factory=list)
    contact: str = "pin"
    mu: float = math.nan
    max_slip: float = 0.0  # frictional contact, whole run (m): stance-foot sliding within a step, rolling taken out
    max_stance_lift: float = 0.0  # frictional contact, whole run (m)

    @property
    def real_time_factor(self) -> float:
        return self.sim_seconds / self.wall_seconds if self.wall_seconds > 0 else math.nan


@contextlib.contextmanager
def controller_in_loop(walker: Walker, ctrl: VHCController, native: bool = True):
    """Install tau* as MuJoCo's control callback (process-global) for the duration of a run.

    Yields a function returning the controller's latest output. Runs use the native callback
    (walkover.native) when it can be built; the Python callback computes the same numbers.
    """
    d = walker.data
    loop = None
    if native and (walker.contact == "pin" or walker.stance_leg == 1):
        from .native import NativeLoop, library

        so = library()
        loop = NativeLoop(so, walker, ctrl) if so is not None else None
    if loop is not None:
        mujoco.set_mjcb_control(loop.callback)
        last = lambda: loop.last  # noqa: E731
    else:
        def callback(_m, _d):
            q1, q2, v1, v2 = walker.joint_coordinates()
            tau = ctrl((q1, q2), (v1, v2)).tau
            d.ctrl[0] = tau if (walker.stance == 1) else -tau

        mujoco.set_mjcb_control(callback)
        last = lambda: ctrl.last  # noqa: E731
    try:
        yield last
    finally:
        mujoco.set_mjcb_control(None)


def _mass_matrix_error(walker: Walker, De) -> float:
    """|T^T M_mujoco T - D_e(q)|: MuJoCo's mass matrix against the analytic extended model."""
    q, _ = walker.coordinates()
    M = walker.mass_matrix()
    T = walker.extended_velocity_map(q)
    return float(np.abs(T.T @ M @ T - De(q)).max())


def run(
    gait: Gait,
    steps: int = 20,
    robot: Params | None = None,
    kp: float = 1e4,
    kd: float = 200.0,
    torque_limit: float | None = None,
    timestep: float | None = None,
    integrator: str | None = None,
    pushes: list[Push] | None = None,
    initial_theta_dot: float | None = None,
    sample_every: int = 4,
    max_step_time: float | None = None,
    progress=None,
    observers=(),
    contact: str = "pin",
    mu: float = 0.6,
    native: bool = True,
) -> RunResult:
    """Walk `steps` steps from q+ at theta_dot = delta * theta_dot_b* (or initial_theta_dot).

    `robot` is the simulated robot (default: the gait's); the controller always uses the gait's
    model, so a different robot tests model mismatch. Observers (e.g. a `recording.Recorder`) get
    `sample(...)`, `impact(imp)`, `disturbance(push, active, t)` and `event(t, text, level)` as the run goes.
    timestep and integrator default by contact (DEFAULT_STEPPING).
    """
    robot = robot or gait.params
    friction = contact == "friction"
    timestep = timestep or DEFAULT_STEPPING[contact][0]
    integrator = integrator or DEFAULT_STEPPING[contact][1]
    walker = Walker.create(robot, timestep, integrator, contact, mu)
    m, d = walker.model, walker.data
    ctrl = VHCController(gait, kp, kd, torque_limit)
    analytic = Acrobot(gait.params)
    De = lambda q: np.array(symbolic()["De"](q, robot.vector()))  # noqa: E731
    pushes = list(pushes or [])
    wd0 = initial_theta_dot if initial_theta_dot is not None else gait.delta * gait.theta_dot_b
    _, dq, _ = gait.curve.derivatives([0.0])
    walker.place(gait.q[0], dq[0] * wd0, stance=1, foot_x=0.0)
    max_step_time = max_step_time or (8.0 * gait.period if math.isfinite(gait.period) else 20.0)
    theta_b = gait.theta_b
    integrate = mujoco.mj_Euler if integrator == "euler" else (lambda m_, d_: mujoco.mj_RungeKutta(m_, d_, 4))
    keys = ("t", "q", "qd", "tau", "theta", "theta_dot", "h", "hdot", "grf", "stance", "hip", "swing_foot")
    rec = {k: [] for k in keys}
    impacts: list[Impact] = []
    prev_state = np.zeros(mujoco.mj_stateSize(m, mujoco.mjtState.mjSTATE_INTEGRATION))
    fell, reason = False, ""
    penetrations, below, min_h = 0, False, math.inf
    step_start, k, k_step, prev_height = d.time, 0, 0, None
    foot_start = _foot_mark(walker)
    fn_min, ratio_max, h_max = math.inf, 0.0, 0.0
    push_state = [False] * len(pushes)
    stance_lift, lost = 0.0, 0
    max_slip, max_lift = 0.0, 0.0  # over the whole run, the unfinished step included
    wall0 = time.perf_counter()
    with controller_in_loop(walker, ctrl, native) as last_output:
        _set_pushes(walker, pushes, d.time)
        mujoco.mj_forward(m, d)
        mm_err = _mass_matrix_error(walker, De)
        while len(impacts) < steps:
            sw, st = walker.swing_foot(), walker.stance_foot()
            q1, q2, v1, v2 = walker.joint_coordinates()
            theta = ctrl.phase((q1, q2))
            # touchdown: a genuine downward crossing ahead of the stance foot, late in the step
            if prev_height is not None and sw[1] <= 0.0 < prev_height and sw[0] > st[0] and theta > 0.5 * theta_b:
                _locate_touchdown(walker, prev_state)
                imp = _impact(walker, ctrl, analytic, len(impacts) + 1, foot_start, fn_min, ratio_max, h_max,
                              stance_lift, lost / max(k - k_step, 1), mu)
                impacts.append(imp)
                for obs in observers:
                    obs.impact(imp)
                if progress:
                    progress(len(impacts), steps, imp)
                mm_err = max(mm_err, _mass_matrix_error(walker, De))
                step_start, foot_start = d.time, _foot_mark(walker)
                fn_min, ratio_max, h_max, below, stance_lift, lost, k_step = math.inf, 0.0, 0.0, False, 0.0, 0, k
                _set_pushes(walker, pushes, d.time)
                mujoco.mj_forward(m, d)
                sw, st = walker.swing_foot(), walker.stance_foot()
                q1, q2, v1, v2 = walker.joint_coordinates()
                theta = ctrl.phase((q1, q2))
            if friction and not walker.foot_contact(walker.swing) and sw[1] > SWING_CONTACT_CLEARANCE:
                walker.set_foot_contact(walker.swing, True)
            hip = walker.point("hip")
            fell, reason = _fall(q1, hip, theta, theta_b, d, step_start, max_step_time)
            if friction:
                slip = stance_slip(walker, foot_start, st, q1)
                max_slip, max_lift = max(max_slip, slip), max(max_lift, float(st[1]))
                if not fell:
                    fell, reason = _foot_failure(st, slip, d.time)
            if fell:
                for obs in observers:
                    obs.event(d.time, f"fell: {reason}", "error")
                break
            for n, p in enumerate(pushes):
                if p.active(d.time) != push_state[n]:
                    push_state[n] = not push_state[n]
                    for obs in observers:
                        obs.disturbance(p, push_state[n], d.time)
            out = last_output()  # evaluated by the control callback in mj_forward at this very state
            grf = walker.stance_force()
            stance_lift = max(stance_lift, st[1])
            if k > k_step or not friction:  # a contact's force in its very first step is still building up
                lost += grf[1] <= 0.0
                fn_min = min(fn_min, grf[1])
                ratio_max = max(ratio_max, abs(grf[0]) / grf[1] if grf[1] > 0 else math.inf)
            h_max = max(h_max, abs(out.h))
            if 0.0 < theta < 0.98 * theta_b:
                min_h = min(min_h, sw[1])
                if sw[1] < -1e-4 and not below:
                    penetrations += 1
                below = sw[1] < -1e-4
            if k % sample_every == 0:
                sample = (d.time, (q1, q2), (v1, v2), out.tau, theta, out.theta_dot, out.h, out.hdot, grf,
                          walker.stance, hip, sw)
                for key, val in zip(keys, sample):
                    rec[key].append(val)
                for obs in observers:
                    obs.sample(*sample, st)
            mujoco.mj_getState(m, d, prev_state, mujoco.mjtState.mjSTATE_INTEGRATION)
            prev_height = sw[1]
            integrate(m, d)
            k += 1
            _set_pushes(walker, pushes, d.time)
            mujoco.mj_forward(m, d)
    wall = time.perf_counter() - wall0
    arr = {key: np.array(v, dtype=float) for key, v in rec.items()}
    arr["stance"] = arr["stance"].astype(int)
    return RunResult(
        gait_name=gait.name, steps_requested=steps, steps_completed=len(impacts), fell=fell, fall_reason=reason,
        timestep=timestep, integrator=integrator, impacts=impacts, penetrations=penetrations,
        min_swing_height=float(min_h), mass_matrix_error=mm_err, wall_seconds=wall, sim_seconds=float(d.time),
        physics_steps=k, pushes=pushes, contact=contact, mu=mu if friction else math.nan, max_slip=max_slip,
        max_stance_lift=max_lift, **arr,
    )


def _fall(q1, hip, theta, theta_b, d, step_start, max_step_time) -> tuple[bool, str]:
    """Falls are results, not exceptions."""
    t = d.time
    if not 0.0 <= q1 <= math.pi:
        return True, f"stance leg left [0, pi] (q1 = {q1:.3f}) at t = {t:.3f} s"
    if hip[1] < 0.0:
        return True, f"hip below the ground at t = {t:.3f} s"
    if theta < -0.05 * theta_b:
        return True, f"rolled back onto S+ (theta = {theta:.3f}) at t = {t:.3f} s"
    if t - step_start > max_step_time:
        return True, f"no impact within {max_step_time:.2f} s (t = {t:.3f} s)"
    if not np.all(np.isfinite(d.qvel)):
        return True, f"simulation diverged at t = {t:.3f} s"
    return False, ""


def _set_pushes(walker: Walker, pushes: list[Push], t: float) -> None:
    d = walker.data
    d.xfrc_applied[:] = 0.0
    for p in pushes:
        if not p.active(t):
            continue
        fw = walker.R @ np.asarray(p.force, float)  # slope frame -> world (x, z)
        force = np.array([fw[0], 0.0, fw[1]])
        if p.body == "hip":
            body, point = walker.body["leg1"], d.site_xpos[walker.site["hip"]]
        else:
            body = walker.body[f"leg{walker.stance if p.body == 'stance' else walker.swing}"]
            point = d.xipos[body]
        d.xfrc_applied[body, :3] += force
        d.xfrc_applied[body, 3:] += np.cross(point - d.xipos[body], force)  # applied at the COM plus a moment


def _locate_touchdown(walker: Walker, prev_state: np.ndarray) -> None:
    """Roll back one step and find the step length that lands the swing foot on the ground (Illinois)."""
    m, d = walker.model, walker.data
    h0 = m.opt.timestep
    foot = f"foot{walker.swing}"

    def height_after(alpha: float) -> float:
        mujoco.mj_setState(m, d, prev_state, mujoco.mjtState.mjSTATE_INTEGRATION)
        m.opt.timestep = alpha * h0
        mujoco.mj_step(m, d)
        mujoco.mj_kinematics(m, d)
        return walker.point(foot)[1]

    mujoco.mj_setState(m, d, prev_state, mujoco.mjtState.mjSTATE_INTEGRATION)
    mujoco.mj_kinematics(m, d)
    a, fa = 0.0, walker.point(foot)[1]
    b, fb = 1.0, height_after(1.0)
    c, fc, side = b, fb, 0
    try:
        for _ in range(100):
            c = (a * fb - b * fa) / (fb - fa)
            fc = height_after(c)
            if abs(fc) < 1e-13 or b - a < 1e-15:
                break
            if fc * fb > 0:
                b, fb = c, fc
                if side == -1:
                    fa /= 2
                side = -1
            else:
                a, fa = c, fc
                if side == 1:
                    fb /= 2
                side = 1
    finally:
        m.opt.timestep = h0


def _foot_mark(walker: Walker) -> np.ndarray:
    """Where the stance foot is and the stance leg's angle: the start of a step, for drift and slip."""
    return np.r_[walker.stance_foot(), walker.joint_coordinates()[0]]


def stance_slip(walker: Walker, foot_start: np.ndarray, st: np.ndarray | None = None, q1: float | None = None) -> float:
    """How far the stance foot slid since foot_start (m), its rolling (radius x leg rotation) taken out."""
    st = walker.stance_foot() if st is None else st
    q1 = walker.joint_coordinates()[0] if q1 is None else q1
    return float(abs(st[0] - foot_start[0] + FOOT_RADIUS * (q1 - foot_start[2])))


def _foot_failure(st: np.ndarray, slip: float, t: float) -> tuple[bool, str]:
    """Frictional contact: a stance foot that lifts or slides this far has lost its footing."""
    if st[1] > LIFT_FAILURE:
        return True, f"stance foot lifted {st[1] * 1e3:.1f} mm off the ground at t = {t:.3f} s"
    if slip > SLIP_FAILURE:
        return True, f"stance foot slid {slip * 1e3:.0f} mm at t = {t:.3f} s"
    return False, ""


def _impact(walker, ctrl, analytic, step, foot_start, fn_min, ratio_max, h_max, lift, lost, mu) -> Impact:
    """The exact plastic impact at the landing foot, from MuJoCo's own M and foot Jacobian.

    Pinned: the pins swap. Frictional contact: the landing leg becomes MuJoCo's leg 1 (see
    Walker.swap_legs) and the impact is applied if its impulse lies in the cone, else left to
    MuJoCo's contact, which then slides. MuJoCo's own soft impact would spread it over one physics
    step, during which the controller sees half pre-, half post-impact velocities (26 N m for
    0.25 ms); the transient that followed needed mu = 0.8 where the gait needs 0.6. The trailing
    foot's contact waits until it clears SWING_CONTACT_CLEARANCE: MuJoCo's convex contact pushes a
    foot that leaves the ground while sliding (70 N measured), where rigid contact gives none.
    """
    m, d = walker.model, walker.data
    mujoco.mj_forward(m, d)
    q_minus, qd_minus = walker.coordinates()
    thd_minus = ctrl(q_minus, qd_minus).theta_dot
    old = walker.stance
    friction = walker.contact == "friction"
    if friction:
        moved = stance_slip(walker, foot_start)
        walker.swap_legs()
        landing, trailing = 1, 2
    else:
        moved = float(np.linalg.norm(walker.stance_foot() - foot_start[:2]))
        landing, trailing = walker.swing, old
        lift = lost = 0.0  # frictional quantities
    qvel, impulse = walker.plastic_impact(landing)
    trailing_vz = float((walker.R.T @ (walker.foot_jacobian(trailing) @ qvel))[1])
    if not friction:
        d.eq_active[walker.eq[old]] = 0
        walker.set_anchor(landing)
        d.eq_active[walker.eq[landing]] = 1
    if not friction or (impulse[1] > 0 and abs(impulse[0]) <= mu * impulse[1]):
        d.qvel[:] = qvel
    mujoco.mj_forward(m, d)
    q_plus, qd_plus = walker.coordinates()
    hp, hdp = ctrl.constraint_error(q_plus, qd_plus)
    _, predicted = analytic.delta_map(q_minus, qd_minus, "physical")
    return Impact(step, float(d.time), old, q_minus, qd_minus, q_plus, qd_plus, impulse, thd_minus, hp, hdp,
                  trailing_vz, predicted, moved, fn_min, ratio_max, h_max, float(lift), float(lost))
