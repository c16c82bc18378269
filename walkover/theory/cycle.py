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

from walkover.common.compiled import Batched, column
from walkover.theory.model import symbolic
from walkover.theory.reduced import reduced_terms, virtual_mass, virtual_potential

# scipy (0.7 s to import) is imported where it is used: the command line builds NLPs meanwhile (problem.prefetch)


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


def demands_expr(D, q, dq, ddq, w2, p):
    """Hip torque, stance-foot force, row 1 of (6) and qdd on the limit cycle, from sigma, sigma', sigma''
    and theta_dot^2 = w2 (an expression builder: the NLP inlines it, the checks evaluate it as a Function).

    qdd = sigma'' theta_dot^2 + sigma' (Psi1 + Psi2 theta_dot^2) (14)-(15). The velocity terms are
    quadratic in qd = sigma' theta_dot, hence linear in theta_dot^2: no square root, so the optimizer
    can impose budgets on these expressions and the checks evaluate the very same ones.
    """
    sym = symbolic()
    _, _, psi1, psi2 = reduced_terms()(q, dq, ddq, p)
    qdd = ddq * w2 + dq * (psi1 + psi2 * w2)
    zero2 = ca.DM.zeros(2)
    force = sym["grf"](q, zero2, qdd, p) + w2 * (sym["grf"](q, dq, zero2, p) - sym["grf"](q, zero2, zero2, p))
    lhs = ca.mtimes(D, qdd) + w2 * sym["coriolis"](q, dq, p) + sym["gradP"](q, p)
    # B = [0, 1]: row 1 of (6) must vanish on a solution of the pinned dynamics, row 2 is the hip torque
    return lhs[1], force, lhs[0], qdd


@functools.cache
def demands_function() -> ca.Function:
    """(q, sigma', sigma'', theta_dot^2, p) -> demands_expr as one CasADi function."""
    q, dq, ddq = ca.SX.sym("q", 2), ca.SX.sym("dq", 2), ca.SX.sym("ddq", 2)
    w2, p = ca.SX.sym("w2"), ca.SX.sym("p", 6)
    return ca.Function("cycle_demands", [q, dq, ddq, w2, p], list(demands_expr(symbolic()["D"](q, p), q, dq, ddq, w2, p)),
                       ["q", "dq", "ddq", "w2", "p"], ["tau", "force", "unactuated", "qdd"])


@functools.cache
def _cycle_grid() -> Batched:
    """`demands_function` and the swing foot's height at a cycle's samples in one call."""
    q, dq, ddq, w2, p = ca.SX.sym("q", 2), ca.SX.sym("dq", 2), ca.SX.sym("ddq", 2), ca.SX.sym("w2"), ca.SX.sym("p", 6)
    return Batched(ca.Function("cycle_profile", [q, dq, ddq, w2, p],
                               [*demands_function()(q, dq, ddq, w2, p), symbolic()["swing_foot"](q, p)[1]]))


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
    tau, force, resid, qdd, height = _cycle_grid().outputs(q.T, dq.T, ddq.T, w**2, column(p.vector()))
    from scipy.integrate import cumulative_trapezoid

    time = cumulative_trapezoid(1.0 / np.maximum(w, 1e-9), th, initial=0.0)
    return CycleProfile(th, time, q, dq * w[:, None], qdd.T, w, tau.reshape(-1), force.T, height.reshape(-1),
                        float(np.abs(resid).max()))


def friction_ratio(grf: np.ndarray) -> np.ndarray:
    """|Ft| / Fn per row of a (Ft, Fn) array: the friction a foot needs; infinite where Fn <= 0."""
    fn, ft = grf[:, 1], grf[:, 0]
    return np.where(fn > 0, np.abs(ft) / np.where(fn > 0, fn, 1.0), np.inf)


def demands(gait, profile: CycleProfile | None = None) -> dict:
    """Peak torque, normal force range, friction need, impact impulse, trailing-foot lift, clearance."""
    pr = profile or cycle_profile(gait)
    model = gait.model
    fn = pr.grf[:, 1]
    ratio = friction_ratio(pr.grf)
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
