"""A biped gait walked in MuJoCo: the VHC controller for n - 1 outputs, exact impacts, the legs renamed.

The constraint is implemented as h(q) = q_a - phi(s(q)) = 0 with s the stance foot-to-hip angle, which
the gait problem keeps monotone, and phi the gait's actuated joints against s; tau is the feedback
linearization of h'' = -Kp h - Kd h'. At a touchdown the plastic impact comes from MuJoCo's own mass
matrix and foot Jacobian, then the legs swap names so the stance foot is always the chain's root.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import mujoco
import numpy as np
from scipy.interpolate import CubicSpline

from walkover.common.compiled import Compiled
from walkover.common.values import BadValue
from walkover.physics import native_biped
from walkover.physics.biped_control import phase_function, torque_function
from walkover.physics.controller import continuation
from walkover.physics.native import timers_off
from walkover.physics.values import BipedImpact, BipedSample
from walkover.theory.biped import load, relabelling, symbolic, wrap
from walkover.theory.biped_vcg import vcg_functions

BIPED_KP, BIPED_KD = 1e4, 200.0
TOUCHDOWN_REACH = 0.5  # a touchdown counts once the swing foot is this fraction of the step ahead of the stance foot


class BipedController:
    """tau for one biped gait: the gait's actuated joints as cubic splines of the phase s (continued past its end)."""

    def __init__(self, gait, kp: float = BIPED_KP, kd: float = BIPED_KD):
        self.name, self.gait, self.kp, self.kd = gait.robot, gait, kp, kd
        sym = symbolic(gait.robot)
        hip = np.array([np.array(sym["hip"](x)).ravel() for x in gait.q])
        s = np.arctan2(hip[:, 1], hip[:, 0])  # decreasing along the step
        keep = np.concatenate([[True], np.diff(s) < 0])
        self.s_a, self.s_b = float(s[0]), float(s[-1])
        # increasing in x = s_a - s, so that past the end means x > x_end, as in controller.continuation
        spline = CubicSpline(self.s_a - s[keep], gait.q[keep, 1:])
        self._x, self._c = spline.x, spline.c  # c[k, interval, joint]: the cubic's coefficients
        self.x_end = float(self._x[-1])
        self._end = [spline(self.x_end, k) for k in range(3)]
        n = len(gait.q[0])
        self._f = Compiled(torque_function(gait.robot))
        self._phase = Compiled(phase_function(gait.robot))
        self.n, self.last_h = n, np.zeros(n - 1)

    def phase(self, q) -> float:
        return self._phase(list(q))[0]

    def _phi(self, s: float):
        x = self.s_a - s
        if x > self.x_end:
            e0, e1, e2 = self._end
            vals = [continuation(e0[i], e1[i], e2[i], x - self.x_end) for i in range(len(e0))]
            p0, p1, p2 = (np.array([v[k] for v in vals]) for k in range(3))
        else:
            i = min(max(int(np.searchsorted(self._x, x, side="right")) - 1, 0), len(self._x) - 2)
            c3, c2, c1, c0 = self._c[:, i, :]
            dx = x - self._x[i]
            p0 = ((c3 * dx + c2) * dx + c1) * dx + c0
            p1 = (3 * c3 * dx + 2 * c2) * dx + c1
            p2 = 6 * c3 * dx + 2 * c2
        return p0, -p1, p2  # d/ds = -d/dx; d2/ds2 = d2/dx2

    def __call__(self, q, qd):
        s = self.phase(q)
        p0, p1, p2 = self._phi(s)
        out = self._f([*q, *qd, *p0, *p1, *p2, self.kp, self.kd])
        m = self.n - 1
        tau, h = np.asarray(out[:m]), np.asarray(out[m:2 * m])
        self.last_h = h
        return tau, h, np.asarray(out[2 * m:3 * m]), s


@dataclass
class BipedRun:
    robot: str
    steps_requested: int
    impacts: list[BipedImpact] = field(default_factory=list)
    fell: bool = False
    fall_reason: str = ""
    sim_seconds: float = 0.0
    mass_matrix_error: float = 0.0
    scuff_depth: float = 0.0  # deepest the swing foot went below the ground before touchdown could count (m)
    native: bool = False  # the controller ran as MuJoCo's C callback
    t: list = field(default_factory=list)
    q: list = field(default_factory=list)
    root: list = field(default_factory=list)

    @property
    def steps_completed(self) -> int:
        return len(self.impacts)


class _Walker:
    """The robot's MJCF with the stance foot pinned at the root; joint coordinates as in theory.biped."""

    def __init__(self, name: str, timestep: float):
        robot = load(name)
        self.m = mujoco.MjModel.from_xml_path(robot.xml)
        self.m.opt.timestep = timestep
        # RK4 as for the acrobot's walkover: semi-implicit Euler's first-order error shifted the light compass
        # gait's cycle (0.4 % in theta_dot_b, 2 % in the period at 0.5 ms)
        self.m.opt.integrator = mujoco.mjtIntegrator.mjINT_RK4
        self.d = mujoco.MjData(self.m)
        self.n = robot.n
        self.foot = {k: mujoco.mj_name2id(self.m, mujoco.mjtObj.mjOBJ_SITE, f"foot{k}") for k in (1, 2)}
        self.hip = mujoco.mj_name2id(self.m, mujoco.mjtObj.mjOBJ_SITE, "hip")
        self.pin = mujoco.mj_name2id(self.m, mujoco.mjtObj.mjOBJ_EQUALITY, "pin1")
        self.anchor = self.m.body_mocapid[mujoco.mj_name2id(self.m, mujoco.mjtObj.mjOBJ_BODY, "anchor1")]
        self.d.eq_active[:] = 0
        self.d.eq_active[self.pin] = 1

    def place(self, root_x: float, q, qd) -> None:
        self.d.qpos[:] = np.r_[root_x, 0.0, q]
        self.d.qvel[:] = np.r_[0.0, 0.0, qd]
        mujoco.mj_kinematics(self.m, self.d)
        self.d.mocap_pos[self.anchor] = self.d.site_xpos[self.foot[1]]
        mujoco.mj_forward(self.m, self.d)

    def q(self):
        return self.d.qpos[2:].copy(), self.d.qvel[2:].copy()

    def site(self, k):
        x = self.d.site_xpos[k]
        return np.array([x[0], x[2]])

    def foot_jacobian(self, k):
        jac = np.zeros((3, self.m.nv))
        mujoco.mj_jacSite(self.m, self.d, jac, None, self.foot[k])
        return jac[[0, 2]]

    def mass_matrix(self):
        M = np.zeros((self.m.nv, self.m.nv))
        mujoco.mj_fullM(self.m, self.d, M)
        return M


def walk_biped(gait, steps: int = 10, kp: float = BIPED_KP, kd: float = BIPED_KD, timestep: float = 5e-4,
               start_scale: float = 1.0, sample_every: int = 20, observers=(), pushes=(), native: bool | str = True
               ) -> BipedRun:
    """Walk `steps` steps from q+ at theta_dot = start_scale * delta * theta_dot_b* under the VHC controller.
    `observers` hear each BipedSample (.sample), BipedImpact (.impact) and push window (.disturbance) as it
    happens; `pushes` (physics.values.Push on the "hip") act at the hip point, in the world frame. `native`
    runs the controller as MuJoCo's own C callback (physics.native_biped) where a C compiler is present, and
    (without pushes) the loop's physics steps in C too; "callback" only the controller; False neither, a Python
    callback of the same compiled functions. All three take the same steps."""
    for push in pushes:
        if push.body != "hip":
            raise BadValue(f"a biped is pushed at its hip, not its {push.body!r} (Push(body='hip'))")
    name, n = gait.robot, len(gait.q[0])
    F = vcg_functions(name)
    sym = symbolic(name)
    R, _ = relabelling(name)
    ctrl = BipedController(gait, kp, kd)
    w = _Walker(name, timestep)
    dq0 = np.array(F["field"](gait.q[0], gait.u[0], np.zeros(n - 1))[0]).ravel()
    w.place(0.0, gait.q[0], dq0 * start_scale * gait.delta * gait.theta_dot_b)
    run = BipedRun(name, steps)
    act = np.arange(w.m.nu)
    stats = {"h": 0.0, "fn": math.inf, "t0": 0.0}
    mid = 0.5 * (ctrl.s_a + ctrl.s_b)
    hip_body = int(w.m.site_bodyid[w.hip])
    active = [False] * len(pushes)

    def callback(m, d):
        q, qd = d.qpos[2:], d.qvel[2:]
        tau, h, _, _ = ctrl(q, qd)
        d.ctrl[act] = tau

    so = native_biped.library(name) if native else None
    source = native_biped.NativeBipedControl(so, ctrl) if so is not None else ctrl  # .last_h: the latest h
    state = np.zeros(mujoco.mj_stateSize(w.m, mujoco.mjtState.mjSTATE_INTEGRATION))
    reach, max_step_time = TOUCHDOWN_REACH * gait.spec.step_length, 4 * gait.period
    stepper = native_biped.BipedSteps(so, w, state, reach, mid, max_step_time, sample_every) \
        if so is not None and native is True and not pushes else None
    run.native = so is not None
    De = sym["De"]
    mujoco.set_mjcb_control(source.callback if so is not None else callback)
    with timers_off():  # MuJoCo's profiling timers read no clock (native.timers_off)
        try:
            mujoco.mj_forward(w.m, w.d)
            M0 = w.mass_matrix()
            run.mass_matrix_error = float(np.abs(M0 - np.array(De(w.d.qpos[2:]))).max())
            k, prev_h = 0, None
            while len(run.impacts) < steps:
                if stepper is not None:  # the steps where nothing happens; this iteration is Python's
                    k, prev_h, run.scuff_depth = stepper(k, prev_h, stats, run.scuff_depth)
                q, qd = w.q()
                foot, root, hip = w.site(w.foot[2]), w.site(w.foot[1]), w.site(w.hip)
                s = ctrl.phase(q)
                # as the literature does, a swing foot that dips below the ground before it is half a step ahead
                # (straight legs passing at mid-stance) scuffs: it is measured, not counted as a touchdown
                ahead = foot[0] - root[0] > reach
                if prev_h is not None and foot[1] <= 0.0 < prev_h and ahead and s < mid:
                    _touchdown(w, state)
                    _impact(w, run, sym, R, stats)
                    for obs in observers:
                        obs.impact(run.impacts[-1])
                    prev_h = None
                    continue
                if s >= mid or not ahead:
                    run.scuff_depth = max(run.scuff_depth, -float(foot[1]))
                if hip[1] < 0.2 or not np.all(np.isfinite(w.d.qvel)):
                    run.fell, run.fall_reason = True, f"fell (hip at {hip[1]:.2f} m) at t = {w.d.time:.3f} s"
                    break
                if w.d.time - stats["t0"] > max_step_time:
                    run.fell, run.fall_reason = True, f"no touchdown within {max_step_time:.2f} s at t = {w.d.time:.3f} s"
                    break
                stats["h"] = max(stats["h"], float(np.abs(source.last_h).max()))  # at this state: mj_step's forward
                ef = np.flatnonzero(w.d.efc_type == mujoco.mjtConstraint.mjCNSTR_EQUALITY)
                if ef.size >= 3:
                    stats["fn"] = min(stats["fn"], float(w.d.efc_force[ef[2]]))
                if k % sample_every == 0:
                    run.t.append(float(w.d.time))
                    run.q.append(q)
                    run.root.append(root)
                    if observers:
                        smp = BipedSample(float(w.d.time), len(run.impacts), q, qd, float(root[0]), float(root[1]),
                                          np.array(source.last_h, float), w.d.ctrl[act].copy())
                        for obs in observers:
                            obs.sample(smp)
                if pushes:
                    _apply_pushes(w, pushes, active, hip_body, observers)
                mujoco.mj_getState(w.m, w.d, state, mujoco.mjtState.mjSTATE_INTEGRATION)
                prev_h = foot[1]
                mujoco.mj_step(w.m, w.d)
                k += 1
        finally:
            mujoco.set_mjcb_control(None)
    run.sim_seconds = float(w.d.time)
    return run


def _apply_pushes(w: _Walker, pushes, active: list, body: int, observers) -> None:
    """The force of every push whose window holds the current time, at the hip point (MuJoCo applies
    xfrc_applied at the body's centre of mass, hence the moment); observers hear each window open and close."""
    t = float(w.d.time)
    total = np.zeros(3)
    for i, push in enumerate(pushes):
        on = push.start <= t < push.start + push.duration
        if on != active[i]:
            active[i] = on
            for obs in observers:
                obs.disturbance(push, on, t)
        if on:
            total += np.array([push.force[0], 0.0, push.force[1]])
    arm = w.d.site_xpos[w.hip] - w.d.xipos[body]
    w.d.xfrc_applied[body] = np.r_[total, np.cross(arm, total)]


def _touchdown(w: _Walker, state) -> None:
    """Roll back the step and bisect its length until the swing foot is on the ground."""
    m, d = w.m, w.d
    h0 = m.opt.timestep
    lo, hi = 0.0, 1.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        mujoco.mj_setState(m, d, state, mujoco.mjtState.mjSTATE_INTEGRATION)
        m.opt.timestep = mid * h0
        mujoco.mj_step(m, d)
        mujoco.mj_kinematics(m, d)
        if d.site_xpos[w.foot[2]][2] > 0.0:
            lo = mid
        else:
            hi = mid
        if hi - lo < 1e-12:
            break
    m.opt.timestep = h0
    mujoco.mj_forward(m, d)


def _impact(w: _Walker, run: BipedRun, sym, R, stats) -> None:
    """The plastic impact at the landing foot from MuJoCo's M and foot Jacobian, then the legs swap names."""
    d = w.d
    q, qd = w.q()
    D = np.array(sym["D"](q))
    thd = float(-(D @ qd)[0] / D[0, 0])
    M = w.mass_matrix()
    J = w.foot_jacobian(2)
    v = d.qvel.copy()
    MiJt = np.linalg.solve(M, J.T)
    lam = -np.linalg.solve(J @ MiJt, J @ v)
    vplus = v + MiJt @ lam
    trailing = float((w.foot_jacobian(1) @ vplus)[1])
    foot = w.site(w.foot[2])
    q_new = wrap(R @ q + relabelling(run.robot)[1])
    qd_new = R @ vplus[2:]
    run.impacts.append(BipedImpact(len(run.impacts) + 1, float(d.time), thd, q, qd, lam, trailing, stats["h"],
                                   stats["fn"], qd_new))
    t = float(d.time)
    w.place(float(foot[0]), q_new, qd_new)
    d.time = t
    stats.update(h=0.0, fn=math.inf, t0=t)


__all__ = ["BipedController", "BipedImpact", "BipedRun", "walk_biped", "BIPED_KP", "BIPED_KD"]
