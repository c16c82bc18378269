"""The biped VHC controller's CasADi functions: the phase s(q) and the feedback linearization of
h(q) = q_a - phi(s(q)), shared by the Python callback (physics.biped) and the native one (physics.native_biped).
"""
from __future__ import annotations

import functools

import casadi as ca
import numpy as np

from walkover.theory.biped import load, symbolic


@functools.cache
def phase_function(name: str) -> ca.Function:
    """q -> s, the stance foot-to-hip angle (the controller's phase)."""
    qs = ca.SX.sym("q", load(name).n)
    hp = symbolic(name)["hip"](qs)
    return ca.Function("s", [qs], [ca.atan2(hp[1], hp[0])])


@functools.cache
def torque_function(name: str) -> ca.Function:
    """(q, qd, phi, phi', phi'' at s(q), Kp, Kd) -> tau, h, hdot, s."""
    robot, sym = load(name), symbolic(name)
    n = robot.n
    q, qd = ca.SX.sym("q", n), ca.SX.sym("qd", n)
    P0, P1, P2 = (ca.SX.sym(f"phi{k}", n - 1) for k in range(3))
    K = ca.SX.sym("K", 2)
    hip = sym["hip"](q)
    s = ca.atan2(hip[1], hip[0])
    ds = ca.gradient(s, q)
    d2s = ca.hessian(s, q)[0]
    sel = ca.DM(np.eye(n)[1:])  # q_a = q[1:]
    h = ca.mtimes(sel, q) - P0
    dh = sel - ca.mtimes(P1, ds.T)
    sdot = ca.dot(ds, qd)
    hdot = ca.mtimes(dh, qd)
    curv = -P2 * sdot**2 - P1 * ca.mtimes([qd.T, d2s, qd])  # d/dt(dh) qd
    D = sym["D"](q)
    B = ca.DM(robot.B())
    Dinv_B = ca.solve(D, B)
    drift = ca.solve(D, -sym["coriolis"](q, qd) - sym["gradP"](q))
    A = ca.mtimes(dh, Dinv_B)
    tau = ca.solve(A, -K[0] * h - K[1] * hdot - ca.mtimes(dh, drift) - curv)
    return ca.Function("biped_tau", [q, qd, P0, P1, P2, K], [tau, h, hdot, s])


__all__ = ["phase_function", "torque_function"]
