"""Executes a gait in MuJoCo under the VHC controller: touchdown location, exact impacts, GRF, falls.

The controller runs inside MuJoCo's control callback, so RK4 (default) integrates the closed
loop itself at fourth order; `euler` holds the torque over each step like a sampled controller.
Per step: mj_forward (kinematics, controller, constraint forces of the current state), the guard,
then the integrator. A touchdown is located inside the step by the Illinois method on the step
length, then the exact plastic impact is applied from MuJoCo's own mass matrix and foot Jacobian.
"""
from __future__ import annotations

import collections
import contextlib
import dataclasses
import math
import threading
import time
from dataclasses import dataclass

import mujoco
import numpy as np

from walkover.gait.gait import Gait
from walkover.physics import KD, KP
from walkover.physics.arguments import DEFAULT_STEPPING, MAX_STEPS, check_run_arguments
from walkover.physics.controller import VHCController
from walkover.physics.impact import foot_mark, impact, locate_touchdown, stance_slip
from walkover.physics.scene import FOOT_RADIUS, FORCE, TORQUE, Walker
from walkover.physics.servo import ServoHip, ServoSetpoint
from walkover.physics.values import BODIES, READING_BATCH, SAMPLE_FIELDS, Impact, Push, RunResult, Sample, Samples, Sensing
from walkover.theory.cycle import friction_ratio
from walkover.theory.model import Acrobot, symbolic
from walkover.theory.params import Params

SWING_CONTACT_CLEARANCE = 1e-3  # m: the trailing foot's contact comes back once it is this high
LIFT_FAILURE = 5e-3  # m: a stance foot this far up has lost the ground
SLIP_FAILURE = 0.05  # m in one step
REPORT_ROWS = 256  # the Python loop hands its samples on this many at a time (the C loop: a buffer at a time)
# MuJoCo's warnings and the control callback are process-global: one run at a time per process
_RUN_LOCK = threading.Lock()

__all__ = ["BODIES", "DEFAULT_STEPPING", "MAX_STEPS", "check_run_arguments", "Impact", "Push", "RunResult", "Sample",
           "Samples", "Sensing", "run", "controller_in_loop"]


class SampledController:
    """tau* as a sampled controller: read the (noisy) joints once per physics step, hold the torque over the
    step, and apply it `delay` later. Calling it does one sample; it is called once per physics step."""

    def __init__(self, walker: Walker, ctrl: VHCController, sensing: Sensing):
        self.walker, self.ctrl, self.sensing = walker, ctrl, sensing
        self.rng = np.random.default_rng(sensing.seed)
        self.errors, self.row = [], 0
        lag = sensing.lag(walker.model.opt.timestep)
        self.pending: collections.deque = collections.deque([0.0] * lag)  # commands on their way to the motor

    def __call__(self):
        w = self.walker
        q1, q2, v1, v2 = w.joint_coordinates()
        if self.row == len(self.errors):
            self.errors, self.row = self.sensing.reading_errors(self.rng, READING_BATCH).tolist(), 0
        e = self.errors[self.row]
        self.row += 1
        out = self.ctrl((q1 + e[0], q2 + e[1]), (v1 + e[2], v2 + e[3]))
        self.pending.append(out.tau)
        tau = self.pending.popleft()
        w.ctrl["hip"] = tau if (w.stance == 1) else -tau
        return out


def _servo_callback(walker: Walker, ctrl: VHCController, hip: ServoHip):
    """Section X's servo hip as MuJoCo's control callback: the setpoint phi^i(q1) goes to the position servo;
    the VHC controller only reads h and theta for the record (its torque is not applied)."""
    setpoint = ServoSetpoint(ctrl.gait, ctrl.phase)

    def callback(_m, _d):
        q1, q2, v1, v2 = walker.joint_coordinates()
        out = ctrl((q1, q2), (v1, v2))
        target = setpoint((q1, q2))
        # MuJoCo's hip joint is q2 itself (leg 1 stands), up to the 2 pi the wrap may have taken off
        walker.ctrl["hip_servo"] = float(walker.qpos["q2"]) + (target - q2)
        walker.ctrl["hip"] = 0.0
        ctrl.last = dataclasses.replace(out, tau=hip.kp * (target - q2) - hip.kv * v2)

    return callback


@contextlib.contextmanager
def controller_in_loop(walker: Walker, ctrl: VHCController, native: bool = True, sensing: Sensing | None = None,
                       hip: ServoHip | None = None, stepping: bool = False):
    """Install tau* as MuJoCo's control callback (process-global) for the duration of a run, with MuJoCo's
    profiling timers off (native.timers_off). Yields a function returning the controller's latest output."""
    from walkover.physics.native import timers_off

    with timers_off(), _controller(walker, ctrl, native, sensing, hip, stepping) as last:
        yield last


@contextlib.contextmanager
def _controller(walker: Walker, ctrl: VHCController, native: bool, sensing: Sensing | None, hip: ServoHip | None,
                stepping: bool = False):
    """tau* as MuJoCo's control callback (process-global) while the context lasts.

    Yields a function returning the controller's latest output. Runs use the native callback
    (walkover.native) when it can be built; the Python callback computes the same numbers. With
    `sensing` (noise or delay) there is no callback: the yielded function is a SampledController,
    called once per physics step before the integrator, or, when the physics steps run in C
    (`stepping`), the C loop samples the native controller itself and the function reads its output.
    """
    if sensing is not None and sensing.active:
        if stepping:
            from walkover.physics.native import NativeLoop, library

            loop = NativeLoop(library(), walker, ctrl)
            yield lambda: loop.last
        else:
            yield SampledController(walker, ctrl, sensing)
        return
    if hip is not None:
        mujoco.set_mjcb_control(_servo_callback(walker, ctrl, hip))
        try:
            yield lambda: ctrl.last
        finally:
            mujoco.set_mjcb_control(None)
        return
    loop = None
    if native and (walker.contact != "friction" or walker.stance_leg == 1):
        from walkover.physics.native import NativeLoop, library

        so = library()
        loop = NativeLoop(so, walker, ctrl) if so is not None else None
    if loop is not None:
        mujoco.set_mjcb_control(loop.callback)
        last = lambda: loop.last  # noqa: E731
    else:
        def callback(_m, _d):
            q1, q2, v1, v2 = walker.joint_coordinates()
            tau = ctrl((q1, q2), (v1, v2)).tau
            walker.ctrl["hip"] = tau if (walker.stance == 1) else -tau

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
    if walker.contact == "hinge":  # the foot's rows of D_e need free feet: the pinned block D(q) is what it has
        return float(np.abs(M - De(q)[:2, :2]).max())
    T = walker.extended_velocity_map(q)
    return float(np.abs(T.T @ M @ T - De(q)).max())


@dataclass
class StepStats:
    """What one step measures as it goes; reset at every impact."""

    start_time: float
    foot_start: np.ndarray  # stance foot position and stance-leg angle at the step's start
    k_step: int  # physics-step count at the step's start
    fn_min: float = math.inf
    ratio_max: float = 0.0
    h_max: float = 0.0
    stance_lift: float = 0.0
    lost: int = 0  # physics steps without stance contact force (frictional contact)
    below: bool = False  # swing foot currently below the ground


class Episode:
    """One run's loop state: the walker, its controller and what the run has measured so far."""

    def __init__(self, gait, walker, ctrl, steps, pushes, observers, progress, max_step_time, sample_every, mu):
        self.gait, self.walker, self.ctrl, self.steps = gait, walker, ctrl, steps
        self.pushes, self.observers, self.progress = pushes, observers, progress
        self.max_step_time, self.sample_every, self.mu = max_step_time, sample_every, mu
        self.friction = walker.contact == "friction"
        self.analytic = Acrobot(gait.params)
        p = walker.params.vector()
        self.De = lambda q: np.array(symbolic()["De"](q, p))
        m = walker.model
        self.integrate = (mujoco.mj_Euler if m.opt.integrator == mujoco.mjtIntegrator.mjINT_EULER
                          else (lambda m_, d_: mujoco.mj_RungeKutta(m_, d_, 4)))
        self.prev_state = np.zeros(mujoco.mj_stateSize(m, mujoco.mjtState.mjSTATE_INTEGRATION))
        self.impacts: list[Impact] = []
        self.blocks: list[Samples] = []  # the samples reported so far
        self.rows: list[Sample] = []  # the Python loop's samples not yet reported
        self.fell, self.reason = False, ""
        self.penetrations, self.min_h, self.max_slip, self.max_lift = 0, math.inf, 0.0, 0.0
        self.k, self.prev_height, self.mm_err = 0, None, 0.0
        self.push_state = [False] * len(pushes)
        self.stats = StepStats(walker.data.time, foot_mark(walker), 0)

    def _state(self):
        """Swing foot, stance foot, (q1, q2, qd1, qd2) and theta at the current state."""
        w = self.walker
        sw, st = w.swing_foot(), w.stance_foot()
        q1, q2, v1, v2 = w.joint_coordinates()
        return sw, st, (q1, q2, v1, v2), self.ctrl.phase((q1, q2))

    def _touchdown_due(self, sw, st, theta) -> bool:
        """A genuine downward crossing of the ground ahead of the stance foot, late in the step."""
        return (self.prev_height is not None and sw[1] <= 0.0 < self.prev_height and sw[0] > st[0]
                and theta > 0.5 * self.gait.theta_b)

    def _land(self) -> None:
        """Locate the touchdown, apply the impact, report it and start the next step's measurements."""
        w, d, s = self.walker, self.walker.data, self.stats
        locate_touchdown(w, self.prev_state)
        imp = impact(w, self.ctrl, self.analytic, len(self.impacts) + 1, s, s.lost / max(self.k - s.k_step, 1), self.mu)
        self.impacts.append(imp)
        self._report_samples()
        for obs in self.observers:
            obs.impact(imp)
        if self.progress:
            self.progress(len(self.impacts), self.steps, imp)
        self.mm_err = max(self.mm_err, _mass_matrix_error(w, self.De))
        self.stats = StepStats(d.time, foot_mark(w), self.k)
        _set_pushes(w, self.pushes, d.time)
        mujoco.mj_forward(w.model, d)

    def _check_fall(self, q1, hip, theta, st) -> bool:
        w, d = self.walker, self.walker.data
        self.fell, self.reason = _fall(q1, hip, theta, self.gait.theta_b, d, self.stats.start_time, self.max_step_time)
        if self.friction:
            slip = stance_slip(w, self.stats.foot_start, st, q1)
            self.max_slip, self.max_lift = max(self.max_slip, slip), max(self.max_lift, float(st[1]))
            if not self.fell:
                self.fell, self.reason = _foot_failure(st, slip, d.time)
        if self.fell:
            self._report_samples()
            for obs in self.observers:
                obs.event(d.time, f"fell: {self.reason}", "error")
        return self.fell

    def _report_pushes(self) -> None:
        t = self.walker.data.time
        for n, p in enumerate(self.pushes):
            if p.active(t) != self.push_state[n]:
                self.push_state[n] = not self.push_state[n]
                self._report_samples()
                for obs in self.observers:
                    obs.disturbance(p, self.push_state[n], t)

    def _measure(self, out, grf, st, sw, theta) -> None:
        """Per-step extremes of the ground force and constraint error, and swing-foot clearance."""
        s = self.stats
        s.stance_lift = max(s.stance_lift, st[1])
        if self.k > s.k_step or not self.friction:  # a contact's force in its very first step is still building up
            s.lost += grf[1] <= 0.0
            s.fn_min = min(s.fn_min, grf[1])
            s.ratio_max = max(s.ratio_max, float(friction_ratio(np.array([grf]))[0]))
        s.h_max = max(s.h_max, abs(out.h))
        if 0.0 < theta < 0.98 * self.gait.theta_b:
            self.min_h = min(self.min_h, sw[1])
            if sw[1] < -1e-4 and not s.below:
                self.penetrations += 1
            s.below = sw[1] < -1e-4

    def _sample(self, x, out, theta, grf, hip, sw, st) -> None:
        smp = Sample(self.walker.data.time, len(self.impacts), self.walker.stance, theta, out.theta_dot, x[0], x[1],
                     x[2], x[3], out.tau, out.h, out.hdot, grf[0], grf[1], float(friction_ratio(np.array([grf]))[0]),
                     hip[0], hip[1], sw[0], sw[1], st[0], st[1])
        self.rows.append(smp)
        if len(self.rows) >= REPORT_ROWS:
            self._report_samples()

    def _report_samples(self, block: Samples | None = None) -> None:
        """Hand the observers the Python loop's pending samples (or the C loop's `block`) before anything else."""
        if block is None:
            if not self.rows:
                return
            block, self.rows = Samples.of(self.rows), []
        self.blocks.append(block)
        block.deliver(self.observers)

    def _advance(self, sw) -> None:
        w, m, d = self.walker, self.walker.model, self.walker.data
        mujoco.mj_getState(m, d, self.prev_state, mujoco.mjtState.mjSTATE_INTEGRATION)
        self.prev_height = sw[1]
        self.integrate(m, d)
        self.k += 1
        _set_pushes(w, self.pushes, d.time)
        mujoco.mj_forward(m, d)

    def loop(self, last_output, stepper=None) -> None:
        """Physics steps until `steps` impacts or a fall; every quantity is read at the state the controller saw.

        With a `stepper` (native.NativeSteps) the physics steps run in C and come back here only for what
        needs Python; both loops take the same steps and measure the same things (a test holds them equal).
        """
        try:
            if stepper is not None:
                self._native_loop(last_output, stepper)
            else:
                self._python_loop(last_output)
        finally:  # an interrupted run still hands on what it measured, the rows C wrote before it included
            if stepper is not None:
                self._native_samples(stepper.take_samples())
            self._report_samples()

    def _python_loop(self, last_output) -> None:
        w = self.walker
        while len(self.impacts) < self.steps:
            sw, st, x, theta = self._state()
            if self._touchdown_due(sw, st, theta):
                self._land()
                if len(self.impacts) == self.steps:
                    break  # the run ends at its last impact
                sw, st, x, theta = self._state()
            if self.friction and not w.foot_contact(w.swing) and sw[1] > SWING_CONTACT_CLEARANCE:
                w.set_foot_contact(w.swing, True)
            hip = w.point("hip")
            if self._check_fall(x[0], hip, theta, st):
                break
            self._report_pushes()
            out = last_output()  # evaluated by the control callback in mj_forward at this very state
            grf = w.stance_force()
            self._measure(out, grf, st, sw, theta)
            if self.k % self.sample_every == 0:
                self._sample(x, out, theta, grf, hip, sw, st)
            self._advance(sw)

    def _to_native(self, st) -> None:
        s, n = self.stats, st
        n.theta_b, n.max_step_time, n.step_start = self.gait.theta_b, self.max_step_time, s.start_time
        n.sample_every, n.k, n.k_step = self.sample_every, self.k, s.k_step
        n.have_prev, n.prev_height = self.prev_height is not None, self.prev_height or 0.0
        n.fn_min, n.ratio_max, n.h_max, n.stance_lift, n.below = s.fn_min, s.ratio_max, s.h_max, s.stance_lift, s.below
        n.penetrations, n.min_h = self.penetrations, self.min_h
        n.lost, n.max_slip, n.max_lift = s.lost, self.max_slip, self.max_lift
        for i, v in enumerate(s.foot_start):
            n.foot_start[i] = v
        for i, on in enumerate(self.push_state):
            n.push_state[i] = on

    def _from_native(self, n) -> None:
        s = self.stats
        self.k, self.prev_height = n.k, n.prev_height if n.have_prev else None
        s.fn_min, s.ratio_max, s.h_max, s.stance_lift, s.below = n.fn_min, n.ratio_max, n.h_max, n.stance_lift, bool(n.below)
        self.penetrations, self.min_h = n.penetrations, n.min_h
        s.lost, self.max_slip, self.max_lift = n.lost, n.max_slip, n.max_lift

    def _native_loop(self, last_output, stepper) -> None:
        from walkover.physics.native import FALL, NOISE, PUSH, SAMPLE, TOUCHDOWN

        stepper.pushes(self.pushes)
        entry = 0
        while len(self.impacts) < self.steps:
            self._to_native(stepper.state)
            code = stepper(entry)
            self._from_native(stepper.state)
            self._native_samples(stepper.take_samples())  # all before whatever made C return
            entry = 0
            if code == TOUCHDOWN:
                self._land()
                if len(self.impacts) == self.steps:
                    break
            elif code in (FALL, PUSH):
                sw, st, x, theta = self._state()
                if code == FALL and self._check_fall(x[0], self.walker.point("hip"), theta, st):
                    break
                self._report_pushes()
                entry = 1
            elif code == SAMPLE:  # the buffer was full; the step that filled it goes on to the integrator
                entry = 2
            elif code == NOISE:  # the reading errors ran out before the step's reading
                stepper.draw_errors()
                entry = 1

    def _native_samples(self, rows: np.ndarray) -> None:
        """Samples the C loop wrote (native.SAMPLE_COLUMNS), completed as `_sample` completes them and reported."""
        if not len(rows):
            return
        from walkover.physics.native import SAMPLE_COLUMNS

        col = dict(zip(SAMPLE_COLUMNS, np.ascontiguousarray(rows.T)))
        col["step"] = np.full(len(rows), len(self.impacts), dtype=np.int64)
        col["stance"] = np.full(len(rows), self.walker.stance, dtype=np.int64)
        col["friction_ratio"] = friction_ratio(np.column_stack([col["grf_tangential"], col["grf_normal"]]))
        self._report_samples(Samples({k: col[k] for k in SAMPLE_FIELDS}))

    def result(self, wall: float, timestep: float, integrator: str) -> RunResult:
        smp = Samples.concatenate(self.blocks)
        col = smp.columns

        def pair(a, b):
            return np.column_stack([col[a], col[b]])

        return RunResult(
            gait_name=self.gait.name, steps_requested=self.steps, steps_completed=len(self.impacts), fell=self.fell,
            fall_reason=self.reason, timestep=timestep, integrator=integrator, impacts=self.impacts,
            penetrations=self.penetrations, min_swing_height=float(self.min_h), mass_matrix_error=self.mm_err,
            wall_seconds=wall, sim_seconds=float(self.walker.data.time), physics_steps=self.k, pushes=self.pushes,
            contact=self.walker.contact, mu=self.mu if self.friction else math.nan, max_slip=self.max_slip,
            max_stance_lift=self.max_lift, t=col["t"], q=pair("q1", "q2"), qd=pair("qd1", "qd2"), tau=col["tau"],
            theta=col["theta"], theta_dot=col["theta_dot"], h=col["h"], hdot=col["hdot"],
            grf=pair("grf_tangential", "grf_normal"), stance=col["stance"].astype(int), hip=pair("hip_x", "hip_z"),
            swing_foot=pair("swing_x", "swing_z"), samples=smp,
        )


def run(
    gait: Gait,
    steps: int = 20,
    robot: Params | None = None,
    kp: float = KP,
    kd: float = KD,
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
    native: bool | str = True,
    initial_offset: tuple[float, float] = (0.0, 0.0),
    sensing: Sensing | None = None,
    hip: ServoHip | None = None,
) -> RunResult:
    """Walk `steps` steps from q+ at theta_dot = delta * theta_dot_b* (or initial_theta_dot).

    `native`: True runs the controller and (pinned) the physics steps in C, "callback" only the controller,
    False neither; all three take the same steps. `initial_offset` = (dq2 in rad, dqd2 in rad/s) starts
    the hip off the constraint manifold by that much (h, hdot != 0); `sensing` gives the controller
    noisy, delayed readings (a sampled controller). `hip` = ServoHip(kp, kv) walks with Section X's
    position servo at the hip instead of the torque motor under tau*.

    `robot` is the simulated robot (default: the gait's); the controller always uses the gait's
    model, so a different robot tests model mismatch. Observers (e.g. a `recording.mcap.Recorder`) get
    `samples(Samples)` (blocks of consecutive samples; an observer with only `sample(Sample)` gets them one by
    one), `impact(Impact)`, `disturbance(push, active, t)` and `event(t, text, level)` as the run goes.
    timestep and integrator default by contact (DEFAULT_STEPPING).
    """
    robot, timestep, integrator = check_run_arguments(
        gait, steps, robot=robot, kp=kp, kd=kd, torque_limit=torque_limit, timestep=timestep, integrator=integrator,
        pushes=pushes, initial_theta_dot=initial_theta_dot, sample_every=sample_every, max_step_time=max_step_time,
        contact=contact, mu=mu, initial_offset=initial_offset, sensing=sensing, hip=hip)
    if not _RUN_LOCK.acquire(blocking=False):
        raise RuntimeError("another walkover run is in progress in this process: MuJoCo's control callback and "
                           "warning handler are process-global, so run them one after another or in separate "
                           "processes (walkover sweep does)")
    try:
        with _mujoco_warnings(observers) as warnings:
            result = _run(gait, steps, robot, kp, kd, torque_limit, timestep, integrator, pushes, initial_theta_dot,
                          sample_every, max_step_time, progress, observers, contact, mu, native, initial_offset,
                          sensing, hip)
        result.warnings = warnings
        for text in warnings:
            for o in observers:
                if hasattr(o, "event"):
                    o.event(result.sim_seconds, f"MuJoCo warning: {text}", "warning")
        return result
    finally:
        _RUN_LOCK.release()


@contextlib.contextmanager
def _mujoco_warnings(observers):
    """MuJoCo's warnings go to the run's observers (and its result), not to MUJOCO_LOG.TXT in the working folder."""
    caught = []

    def handler(text):
        caught.append(str(text))

    previous = mujoco.get_mju_user_warning()
    mujoco.set_mju_user_warning(handler)
    try:
        yield caught
    finally:
        mujoco.set_mju_user_warning(previous)


def _run(gait, steps, robot, kp, kd, torque_limit, timestep, integrator, pushes, initial_theta_dot, sample_every,
         max_step_time, progress, observers, contact, mu, native, initial_offset, sensing, hip) -> RunResult:
    walker = Walker.create(robot, timestep, integrator, contact, mu, None if hip is None else (hip.kp, hip.kv))
    ctrl = VHCController(gait, kp, kd, torque_limit)
    pushes = list(pushes or [])
    wd0 = initial_theta_dot if initial_theta_dot is not None else gait.delta * gait.theta_dot_b
    _, dq, _ = gait.curve.derivatives([0.0])
    dq2, dqd2 = initial_offset
    walker.place(gait.q[0] + np.array([0.0, dq2]), dq[0] * wd0 + np.array([0.0, dqd2]), stance=1, foot_x=0.0)
    max_step_time = max_step_time or (8.0 * gait.period if math.isfinite(gait.period) else 20.0)
    ep = Episode(gait, walker, ctrl, steps, pushes, list(observers), progress, max_step_time, sample_every, mu)
    wall0 = time.perf_counter()
    stepper = None if hip is not None else _native_steps(walker, ep, native, sensing)
    with controller_in_loop(walker, ctrl, native, sensing, hip, stepper is not None) as last_output:
        _set_pushes(walker, pushes, walker.data.time)
        mujoco.mj_forward(walker.model, walker.data)
        ep.mm_err = _mass_matrix_error(walker, ep.De)
        ep.loop(last_output, stepper)
    return ep.result(time.perf_counter() - wall0, timestep, integrator)


def _native_steps(walker, ep, native, sensing):
    """The C step loop for a run under the native controller, or None (then Python steps)."""
    from walkover.physics.native import MAXPUSH, NativeSteps, library

    if native is not True or len(ep.pushes) > MAXPUSH:  # the C loop's push table is fixed-size; more step in Python
        return None
    so = library()
    if so is None or not so.stepping:
        return None
    stepper = NativeSteps(so, walker, ep.prev_state)
    if sensing is not None and sensing.active:
        stepper.sample(sensing)
    n = stepper.state
    n.clearance, n.foot_radius, n.lift_failure, n.slip_failure = (SWING_CONTACT_CLEARANCE, FOOT_RADIUS, LIFT_FAILURE,
                                                                  SLIP_FAILURE)
    return stepper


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
        d.xfrc_applied[body, FORCE] += force
        d.xfrc_applied[body, TORQUE] += np.cross(point - d.xipos[body], force)  # applied at the COM plus a moment


def _foot_failure(st: np.ndarray, slip: float, t: float) -> tuple[bool, str]:
    """Frictional contact: a stance foot that lifts or slides this far has lost its footing."""
    if st[1] > LIFT_FAILURE:
        return True, f"stance foot lifted {st[1] * 1e3:.1f} mm off the ground at t = {t:.3f} s"
    if slip > SLIP_FAILURE:
        return True, f"stance foot slid {slip * 1e3:.0f} mm at t = {t:.3f} s"
    return False, ""


