"""Walking gaits for planar bipeds from the n-DOF VCG (Section X), in the same OCP language as the acrobot's.

States sigma (n), u (n-1), V and the clock t; control v = u' (38); free theta_b, q-, u(theta_a) and
delta. Hybrid invariance is delta sigma'(theta_a) = P Delta(q-) sigma'(theta_b); the swing foot lands at
the step length; (19) with margins; the stance foot's force stays in a friction cone; the cost is the
integral of the squared motor torques per metre walked (the HZD literature's).
"""
from __future__ import annotations

import functools
import importlib
import math

import casadi as ca
import numpy as np

from walkover.gait.biped import BipedGait, BipedSpec
from walkover.synthesis import nlp_cache
from walkover.synthesis.ocp import Collocation, Ocp
from walkover.theory.biped import load, relabelling, symbolic, wrap
from walkover.theory.biped_vcg import drift, vcg_functions

PARAMETERS = ("step_length", "speed", "epsilon", "epsilon1", "epsilon2", "clearance", "gamma", "mu", "f_min", "w_cost",
              "hip_rate")


@functools.cache
def biped_problem(name: str) -> Ocp:
    """States sigma, u, z = theta_dot^2 along the limit cycle (dz/dtheta = 2 (Psi1 + Psi2 z), (14)-(15)) and the
    clock t; z(theta_a) = delta^2 z(theta_b) makes the step a fixed point, and z > 0 along it is (19b)."""
    robot, sym, F = load(name), symbolic(name), vcg_functions(name)
    n = robot.n
    limits = getattr(importlib.import_module(f"walkover.mjcf.{name}"), "GAIT_LIMITS", {})
    ocp = Ocp()
    q, u, z, t = ocp.state("q", n), ocp.state("u", n - 1), ocp.state("z"), ocp.state("t")
    v = ocp.control("v", n - 1)
    theta_b = ocp.variable("theta_b", lb=0.05, ub=4.0)
    qm, u_a = ocp.variable("q_minus", n), ocp.variable("u_a", n - 1)
    delta, z_a = ocp.variable("delta", lb=0.05, ub=1.5), ocp.variable("z_a", lb=0.0)
    p = {k: ocp.parameter(k) for k in PARAMETERS}
    offset = ocp.parameter("offset", n)  # c of q+ = R q- + c, its multiples of 2 pi chosen at solve time
    R, _ = relabelling(name)
    qp = ca.mtimes(ca.DM(R), qm) + offset
    dq, ddq = F["field"](q, u, v)
    psi1, psi2 = F["psi"](q, u, v)
    M_b = F["mv"](qm, qp)[0]
    zs = ca.fmax(z, 1e-6)
    ocp.ode, ocp.horizon = ca.vertcat(dq, v, 2 * (psi1 + psi2 * z), 1.0 / ca.sqrt(zs)), theta_b
    ocp.x_initial = ca.vertcat(qp, u_a, z_a, 0.0)
    dq_a = drift(n) + ca.mtimes(ca.solve(sym["D"](qp), ca.DM(robot.B())), u_a)
    qd_plus, impulse, trailing_vz = F["impact"](q, dq)  # at the end: q = q-, dq = sigma'(theta_b)
    ocp.subject_to("terminal", "final configuration q-", q - qm, 0.0, 0.0)
    ocp.subject_to("terminal", "hybrid invariance", qd_plus - delta * dq_a, 0.0, 0.0)
    ocp.subject_to("terminal", "fixed point of the Poincare map", delta**2 * z - z_a, 0.0, 0.0)
    ocp.subject_to("terminal", "impact impulse in the cone", ca.vertcat(impulse[1], p["mu"] * impulse[1] - impulse[0],
                                                                        p["mu"] * impulse[1] + impulse[0]), 0.0, np.inf)
    ocp.subject_to("terminal", "the trailing foot leaves the ground", trailing_vz, 0.0, np.inf)
    ocp.subject_to("terminal", "speed", p["step_length"] - p["speed"] * t, 0.0, 0.0)
    foot_m = sym["swing_foot"](qm)
    ocp.subject_to("scalar", "swing foot lands at the step length", foot_m - ca.vertcat(p["step_length"], 0.0), 0.0, 0.0)
    eig = delta**2 / M_b
    ocp.subject_to("scalar", "eigenvalue bounds (35)", ca.vertcat(eig - p["epsilon1"], 1 - p["epsilon2"] - eig), 0.0,
                   np.inf)
    ocp.subject_to("path", "theta_dot^2 stays positive (19b)", z - p["epsilon"], 0.0, np.inf)
    foot = sym["swing_foot"](q)
    ocp.subject_to("path", "swing-foot clearance", foot[1] - p["clearance"] * ca.sin(math.pi * ocp.tau) ** 2, 0.0,
                   np.inf)
    tau, _ = F["torques"](q, u, v, z)
    zero = ca.DM.zeros(n)
    qdd = ddq * z + dq * (psi1 + psi2 * z)
    grf = sym["grf"](q, zero, qdd) + z * (sym["grf"](q, dq, zero) - sym["grf"](q, zero, zero))
    ocp.subject_to("path", "stance foot: normal force and friction cone",
                   ca.vertcat(grf[1] - p["f_min"], p["mu"] * grf[1] - grf[0], p["mu"] * grf[1] + grf[0]), 0.0, np.inf)
    # walking: the hip moves forward throughout the step, so the stance foot-to-hip angle is a monotone phase
    ocp.subject_to("path", "the hip moves forward", ca.mtimes(sym["hip_jac"](q)[0, :], dq) - p["hip_rate"], 0.0, np.inf)
    angles = sym["angles"](q)
    for what, (lo, hi) in limits.items():
        kind, idx = what
        expr = angles[idx] if kind == "angle" else q[idx]
        ocp.subject_to("path", f"gait limit on {kind} {idx}", expr, lo, hi)
    ocp.lagrange = p["w_cost"] * ca.sumsqr(tau) / ca.sqrt(zs) / p["step_length"]
    ocp.smoothing = p["gamma"] * ca.sumsqr(ocp.control_rate)
    return ocp


@functools.cache
def biped_nlp(name: str, nodes: int):
    """The built NLP, kept on disk (nlp_cache); the robot's MJCF and description are in the key, since their
    numbers are inside the expression graph."""
    import hashlib
    from importlib import resources

    folder = resources.files("walkover.mjcf")
    digest = hashlib.sha256(b"".join((folder / f"{name}{ext}").read_bytes() for ext in (".xml", ".py"))).hexdigest()
    return nlp_cache.build(biped_problem(name), Collocation(nodes, 3, "legendre"), ("biped", name, digest))


def nominal_posture(name: str, step_length: float) -> np.ndarray:
    """q- of the robot's nominal posture at touchdown (mjcf/<name>.py), the initial guess's end."""
    return np.asarray(importlib.import_module(f"walkover.mjcf.{name}").touchdown_posture(step_length), float)


def _guess(name: str, q_minus: np.ndarray, offset: np.ndarray, period: float):
    """A straight line in joint space from q+ to q-, with u by least squares on the VCG, V integrated along it,
    delta by least squares on hybrid invariance, and the clock at the asked period."""
    robot, sym, F = load(name), symbolic(name), vcg_functions(name)
    n = robot.n
    R, _ = relabelling(name)
    q_plus = R @ q_minus + offset
    theta_b = float(q_plus[0] - q_minus[0])
    slope = (q_minus - q_plus) / theta_b
    f = np.array(drift(n)).reshape(-1)
    tau = np.linspace(0.0, 1.0, 401)
    qs = q_plus[None, :] + tau[:, None] * (q_minus - q_plus)[None, :]
    us = np.array([np.linalg.lstsq(np.linalg.solve(np.array(sym["D"](x)), robot.B()), slope - f, rcond=None)[0]
                   for x in qs])
    vs = np.gradient(us, tau * theta_b, axis=0)
    z = np.full(len(tau), (theta_b / period) ** 2)
    dq_b = np.array(F["field"](q_minus, us[-1], vs[-1])[0]).reshape(-1)
    dq_a = np.array(F["field"](q_plus, us[0], vs[0])[0]).reshape(-1)
    qd_plus = np.array(F["impact"](q_minus, dq_b)[0]).reshape(-1)
    delta = float(np.clip(qd_plus @ dq_a / (dq_a @ dq_a), 0.1, 1.4))

    def x_guess(t):
        t = np.atleast_1d(t)
        cols = [np.interp(t, tau, c) for c in np.column_stack([qs, us, z]).T]
        return np.column_stack([*cols, t * period])

    def v_guess(t):
        return np.column_stack([np.interp(np.atleast_1d(t), tau, c) for c in vs.T])

    return x_guess, v_guess, {"theta_b": theta_b, "q_minus": q_minus, "u_a": us[0], "delta": delta, "z_a": z[0]}


def synthesize_biped(name: str, spec: BipedSpec, nodes: int = 30, q_minus_guess=None, progress=None) -> BipedGait:
    """Solve the biped gait problem; RuntimeError with IPOPT's status if it does not converge."""
    robot = load(name)
    n = robot.n
    q_minus = nominal_posture(name, spec.step_length) if q_minus_guess is None else np.asarray(q_minus_guess, float)
    R, c = relabelling(name)
    offset = c + (wrap(R @ q_minus + c) - (R @ q_minus + c))  # c up to multiples of 2 pi: q+ inside (-pi, pi]
    period = spec.step_length / spec.speed
    x_guess, v_guess, variables = _guess(name, q_minus, offset, period)
    nlp = biped_nlp(name, nodes)
    pars = {**{k: getattr(spec, k) for k in PARAMETERS}, "offset": offset}
    sol = nlp.solve(pars, variables, x_guess, v_guess, progress=progress)
    if not sol.success:
        worst = max(sol.violations, key=sol.violations.get)
        raise RuntimeError(f"{name}: IPOPT did not converge ({sol.status}); largest violation: {worst} "
                           f"({sol.violations[worst]:.3g})")
    z = sol.z
    qm = np.asarray(z["q_minus"])
    qp = R @ qm + offset
    M_b = float(vcg_functions(name)["mv"](qm, qp)[0])
    delta = z["delta"]
    theta = sol.tau * z["theta_b"]
    x = sol.x
    return BipedGait(name, spec, theta, x[:, :n], x[:, n:2 * n - 1], float(delta), M_b,
                     float(delta**2 / M_b), float(math.sqrt(x[-1, 2 * n - 1])), float(x[-1, -1]),
                     {"status": sol.status, "iterations": sol.iterations, "solve_seconds": sol.solve_seconds,
                      "cost": sol.cost, "offset": offset.tolist()}, f"{name}-L{spec.step_length:g}-v{spec.speed:g}")


__all__ = ["BipedSpec", "BipedGait", "biped_problem", "synthesize_biped", "nominal_posture"]
