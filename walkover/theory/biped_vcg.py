"""The VCG and the reduced dynamics of a planar biped with one degree of underactuation (Section X).

sigma' = f + g(sigma) u with f = -e1 and g = D^-1 B (n x (n-1)): every solution is regular, since
(D sigma')_1 = -D11 < 0 (B's first row is zero). q1 is cyclic in the kinetic energy (the other
hinges are relative), so the acrobot's closed forms carry over: M = (D11(sigma)/D11(q+))^2 and
dV/dtheta = -dP/dq1(sigma) D11(sigma) / D11(q+)^2; integrate_mv integrates (37) as the cross-check.
"""
from __future__ import annotations

import functools

import casadi as ca
import numpy as np
from scipy.integrate import cumulative_simpson

from walkover.theory.biped import load, relabelling, symbolic


def drift(n: int) -> ca.DM:
    """f = -e1: theta advances as the stance link turns forward (q1 decreases), as for the acrobot."""
    f = ca.DM.zeros(n)
    f[0] = -1.0
    return f


@functools.cache
def curve_functions(name: str) -> dict[str, ca.Function]:
    """Along any regular VHC q = sigma(s) given by q, dq = sigma' and ddq = sigma'' (whatever its parameter s):
    Psi1, Psi2 of its reduced dynamics (15), and the actuated torques, the unactuated row and the stance foot's
    force (tangential, normal) on the reduced dynamics' motion at s_dot^2 = w2, the swing foot's vertical
    velocity there (at touchdown: whether the foot comes down onto the ground), and the VCG's input u that the
    curve amounts to in theta's parametrization (sigma' = f + D^-1 B u, so u = B^T D (sigma' - f))."""
    robot, sym = load(name), symbolic(name)
    n = robot.n
    B = ca.DM(robot.B())
    q, dq, ddq = ca.SX.sym("q", n), ca.SX.sym("dq", n), ca.SX.sym("ddq", n)
    D = sym["D"](q)
    den = ca.mtimes(D, dq)[0]  # B-perp D sigma' (B's first row is zero): regularity (12) is den != 0
    gradP = sym["gradP"](q)
    psi1 = -gradP[0] / den
    psi2 = -(ca.mtimes(D, ddq)[0] + sym["coriolis"](q, dq)[0]) / den
    w2 = ca.SX.sym("w2")
    qdd = ddq * w2 + dq * (psi1 + psi2 * w2)
    full = ca.mtimes(D, qdd) + w2 * sym["coriolis"](q, dq) + gradP  # the coriolis term is quadratic in qd
    zero = ca.DM.zeros(n)
    grf = sym["grf"](q, zero, qdd) + w2 * (sym["grf"](q, dq, zero) - sym["grf"](q, zero, zero))  # qd = dq s_dot
    return {
        "psi": ca.Function("psi", [q, dq, ddq], [psi1, psi2], ["q", "dq", "ddq"], ["psi1", "psi2"]),
        "torques": ca.Function("torques", [q, dq, ddq, w2], [ca.mtimes(B.T, full), full[0]],
                               ["q", "dq", "ddq", "w2"], ["tau", "unactuated"]),
        "grf": ca.Function("grf", [q, dq, ddq, w2], [grf], ["q", "dq", "ddq", "w2"], ["grf"]),
        "u": ca.Function("u", [q, dq], [ca.mtimes(B.T, ca.mtimes(D, dq - drift(n)))], ["q", "dq"], ["u"]),
        "foot_vz": ca.Function("foot_vz", [q, dq, w2],
                               [ca.mtimes(sym["swing_foot_jac"](q)[1, :], dq) * ca.sqrt(ca.fmax(w2, 0.0))],
                               ["q", "dq", "w2"], ["vz"]),
    }


@functools.cache
def vcg_functions(name: str) -> dict[str, ca.Function]:
    """sigma' and sigma'' of the extended VCG (38), the same from the actuated joints' slopes w and their rate
    (with the u they amount to), Psi1, Psi2 (15), the closed-form M, dV/dtheta, the
    post-impact velocity P Delta (relabelled) and the actuated torques on the limit cycle."""
    robot, sym, curve = load(name), symbolic(name), curve_functions(name)
    n = robot.n
    B = ca.DM(robot.B())
    q, u, v = ca.SX.sym("q", n), ca.SX.sym("u", n - 1), ca.SX.sym("v", n - 1)
    q_plus = ca.SX.sym("q_plus", n)
    D = sym["D"](q)
    g = ca.solve(D, B)
    dq = drift(n) + ca.mtimes(g, u)
    ddq = ca.jtimes(dq, q, dq) + ca.mtimes(g, v)  # f is constant: d/dtheta (g u) = (dg/dq sigma') u + g u'
    psi1, psi2 = curve["psi"](q, dq, ddq)  # B-perp D sigma' = -D11 on the VCG
    gradP = sym["gradP"](q)
    d11, d11p = D[0, 0], sym["D"](q_plus)[0, 0]
    M = (d11 / d11p) ** 2
    dV = -gradP[0] * d11 / d11p**2
    w2 = ca.SX.sym("w2")  # theta_dot^2
    tau, unactuated = curve["torques"](q, dq, ddq, w2)
    # the same VCG with the actuated joints' slopes w as its input: D^-1 B u = g~ w with g~ = [-D_1j / D11; I],
    # the same columns since row 1 of D g~ vanishes; no solve with D, so its graph is a fifth the size
    w, w_rate = ca.SX.sym("w", n - 1), ca.SX.sym("w_rate", n - 1)
    slope1 = -ca.dot(D[0, 1:].T, w) / d11
    dq_w = drift(n) + ca.vertcat(slope1, w)
    ddq_w = ca.vertcat(ca.jtimes(slope1, q, dq_w) + ca.dot(ca.jacobian(slope1, w).T, w_rate), w_rate)
    u_w = curve["u"](q, dq_w)
    R, _ = relabelling(name)
    qd_minus = ca.SX.sym("qd_minus", n)
    qe_plus, impulse = sym["impact"](q, ca.vertcat(0, 0, qd_minus))
    qd_plus = ca.mtimes(ca.DM(R), qe_plus[2:])
    return {
        "field": ca.Function("field", [q, u, v], [dq, ddq], ["q", "u", "v"], ["dq", "ddq"]),
        "slopes": ca.Function("slopes", [q, w, w_rate], [dq_w, ddq_w, u_w], ["q", "w", "w_rate"], ["dq", "ddq", "u"]),
        "psi": ca.Function("psi", [q, u, v], [psi1, psi2]),
        "mv": ca.Function("mv", [q, q_plus], [M, dV]),
        "torques": ca.Function("torques", [q, u, v, w2], [tau, unactuated], ["q", "u", "v", "w2"], ["tau", "unactuated"]),
        "impact": ca.Function("impact", [q, qd_minus], [qd_plus, impulse, qe_plus[1]], ["q", "qd_minus"],
                              ["qd_plus", "impulse", "trailing_vz"]),
    }


def integrate_mv(name: str, theta, q, u, v):
    """M and V along a curve by integrating (37): dM/dtheta = -2 Psi2 M, dV/dtheta = -Psi1 M (trapezoid/Simpson)."""
    f = vcg_functions(name)["psi"]
    p1, p2 = (np.array(x).reshape(-1) for x in f(np.asarray(q).T, np.asarray(u).T, np.asarray(v).T))
    M = np.exp(cumulative_simpson(-2 * p2, x=theta, initial=0.0))
    V = cumulative_simpson(-p1 * M, x=theta, initial=0.0)
    return M, V


__all__ = ["drift", "curve_functions", "vcg_functions", "integrate_mv"]
