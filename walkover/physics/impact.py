"""Touchdown and impact: locate the touchdown inside a physics step, then apply the exact plastic impact.

The touchdown is found by rolling back the last step and searching its length (Illinois) so the foot
lands on the ground; the impact is the rigid plastic map from MuJoCo's own mass matrix and foot
Jacobian, and the legs' names swap so the stance foot is always the root of MuJoCo's chain.
"""
from __future__ import annotations

import mujoco
import numpy as np

from walkover.physics.scene import FOOT_RADIUS, Walker
from walkover.physics.values import Impact
from walkover.theory.model import velocity_relabel


def locate_touchdown(walker: Walker, prev_state: np.ndarray) -> None:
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


def foot_mark(walker: Walker) -> np.ndarray:
    """Where the stance foot is and the stance leg's angle: the start of a step, for drift and slip."""
    return np.r_[walker.stance_foot(), walker.joint_coordinates()[0]]


def stance_slip(walker: Walker, foot_start: np.ndarray, st: np.ndarray | None = None, q1: float | None = None) -> float:
    """How far the stance foot slid since foot_start (m), its rolling (radius x leg rotation) taken out."""
    st = walker.stance_foot() if st is None else st
    q1 = walker.joint_coordinates()[0] if q1 is None else q1
    return float(abs(st[0] - foot_start[0] + FOOT_RADIUS * (q1 - foot_start[2])))


def impact(walker, ctrl, analytic, step: int, stats, lost: float, mu: float) -> Impact:
    """The exact plastic impact at the landing foot, from MuJoCo's own M and foot Jacobian.

    The landing leg becomes MuJoCo's leg 1, the root of the chain (see Walker.swap_legs). Pinned: the
    landing foot's pin takes over. Frictional contact: the impact is applied if its impulse lies in
    the cone, else left to MuJoCo's contact, which then slides. MuJoCo's own soft impact would spread it over one physics
    step, during which the controller sees half pre-, half post-impact velocities (26 N m for
    0.25 ms); the transient that followed needed mu = 0.8 where the gait needs 0.6. The trailing
    foot's contact waits until it clears SWING_CONTACT_CLEARANCE: MuJoCo's convex contact pushes a
    foot that leaves the ground while sliding (70 N measured), where rigid contact gives none.
    """
    m, d = walker.model, walker.data
    foot_start, lift = stats.foot_start, stats.stance_lift
    mujoco.mj_forward(m, d)
    q_minus, qd_minus = walker.coordinates()
    thd_minus = ctrl(q_minus, qd_minus).theta_dot
    old = walker.stance
    # the extended state the impact acts on: the stance foot is soft-pinned and moves a little (up to 4e-5 m/s);
    # on the hinge it is at rest
    foot_v = walker.foot_velocity(old)
    friction = walker.contact == "friction"
    if friction:
        moved = stance_slip(walker, foot_start)
    else:
        moved = float(np.linalg.norm(walker.stance_foot() - foot_start[:2]))
        lift = lost = 0.0  # frictional quantities
    if walker.contact == "hinge":
        impulse, trailing_vz = walker.hinge_impact()
    else:
        if not friction:
            d.eq_active[walker.eq[old]] = 0  # the impact frees the trailing foot
        walker.swap_legs()  # the landing leg becomes the root of MuJoCo's chain
        landing, trailing = 1, 2
        qvel, impulse = walker.plastic_impact(landing)
        trailing_vz = float(walker.foot_velocity(trailing, qvel)[1])
        if not friction:
            walker.set_anchor(landing)
            d.eq_active[walker.eq[landing]] = 1
        if not friction or (impulse[1] > 0 and abs(impulse[0]) <= mu * impulse[1]):
            d.qvel[:] = qvel
        mujoco.mj_forward(m, d)
    q_plus, qd_plus = walker.coordinates()
    hp, hdp = ctrl.constraint_error(q_plus, qd_plus)
    qed_plus, _ = analytic.impact_ext(q_minus, np.r_[qd_minus, foot_v])
    predicted = velocity_relabel("physical") @ qed_plus[:2]  # (9) on the measured extended state, relabelled
    _, still = analytic.delta_map(q_minus, qd_minus, "physical")  # (9)-(11) with the stance foot at rest
    return Impact(step, float(d.time), old, q_minus, qd_minus, q_plus, qd_plus, impulse, thd_minus, hp, hdp,
                  trailing_vz, predicted, moved, stats.fn_min, stats.ratio_max, stats.h_max, float(lift), float(lost),
                  still)
