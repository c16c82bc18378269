"""What a gait asks of the robot on its limit cycle, from the reduced model (Section X).

On the cycle q = sigma(theta), qd = sigma' theta_dot, qdd = sigma'' theta_dot^2 + sigma' theta_ddot,
with theta_dot from the energy of (18) and theta_ddot = Psi1 + Psi2 theta_dot^2. The hip torque
follows from (6) and the stance-foot force from the unpinned model's extra rows.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import casadi as ca
import numpy as np
from scipy.integrate import cumulative_trapezoid

from .model import symbolic
from .reduced import terms, virtual_mass, virtual_potential


@dataclass
class CycleProfile:
    """Samples along one step on the limit cycle."""

    theta: np.ndarray
    time: np.ndarray  # from the start of the step (s)
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    theta_dot: np.ndarray
    tau: np.ndarray
    grf: np.ndarray  # (tangential, normal) on the stance foot, slope frame (N)
    swing_height: np.ndarray
    unactuated_residual: float  # max |row 1 of (6)|: zero iff the cycle is a solution of the pinned dynamics


@functools.cache
def _cycle_terms():
    """(q, qd, qdd, p) -> (D qdd + C qd + grad P, stance-foot force, swing-foot height), mapped over columns."""
    q, qd, qdd, p = ca.SX.sym("q", 2), ca.SX.sym("qd", 2), ca.SX.sym("qdd", 2), ca.SX.sym("p", 6)
    sym = symbolic()
    lhs = ca.mtimes(sym["D"](q, p), qdd) + sym["coriolis"](q, qd, p) + sym["gradP"](q, p)
    return ca.Function("cycle_terms", [q, qd, qdd, p], [lhs, sym["grf"](q, qd, qdd, p), sym["swing_foot"](q, p)[1]])


def cycle_profile(gait, n: int = 2001) -> CycleProfile:
    """q, qd, qdd, tau and the stance-foot force along the limit cycle (needs (19) to hold)."""
    if not math.isfinite(gait.theta_dot_b):
        raise ValueError("the gait has no limit cycle (conditions (19) fail)")
    p = gait.params
    th = np.linspace(0.0, gait.theta_b, n)
    q, dq, ddq = gait.curve.derivatives(th)
    M = virtual_mass(p, q[:, 1], q[0, 1])
    V = virtual_potential(p, th, q, gait.f_sign)
    w = np.sqrt(np.maximum((gait.delta**2 * gait.theta_dot_b**2 - 2 * V) / M, 0.0))
    _, _, psi1, psi2 = terms(p, q, dq, ddq)
    wdd = psi1 + psi2 * w**2
    qd = dq * w[:, None]
    qdd = ddq * (w**2)[:, None] + dq * wdd[:, None]
    lhs, force, height = (np.array(x) for x in _cycle_terms()(q.T, qd.T, qdd.T, p.vector()))
    tau = lhs[1]  # B = [0, 1]: the first row of (6) must vanish, the second is the hip torque
    resid = float(np.abs(lhs[0]).max())
    grf = force.T
    height = height.reshape(-1)
    time = cumulative_trapezoid(1.0 / np.maximum(w, 1e-9), th, initial=0.0)
    return CycleProfile(th, time, q, qd, qdd, w, tau, grf, height, resid)


def budgets(gait, profile: CycleProfile | None = None) -> dict:
    """Peak torque, normal force range, friction need, impact impulse, trailing-foot lift, clearance."""
    pr = profile or cycle_profile(gait)
    model = gait.model
    fn, ft = pr.grf[:, 1], pr.grf[:, 0]
    ratio = np.where(fn > 0, np.abs(ft) / np.where(fn > 0, fn, 1.0), np.inf)
    qm, qdm = pr.q[-1], pr.qd[-1]
    qe_plus, impulse = model.impact(qm, qdm)
    trailing = float(qe_plus[3])  # the old stance foot's vertical velocity just after impact
    return {
        "tau_peak": float(np.abs(pr.tau).max()),
        "grf_min_normal": float(fn.min()),
        "grf_max_normal": float(fn.max()),
        "grf_max_friction_ratio": float(ratio.max()),
        "impact_impulse": [float(impulse[0]), float(impulse[1])],
        "impact_friction_ratio": float(abs(impulse[0]) / impulse[1]) if impulse[1] > 0 else math.inf,
        "trailing_foot_vz": trailing,
        "trailing_foot_lifts": bool(trailing > 0),
        "clearance_min": float(pr.swing_height[1:-1].min()),
        "weight": float(model.weight),
    }
