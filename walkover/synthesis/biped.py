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
from walkover.synthesis.problem import REGULARITY
from walkover.theory.biped import load, relabelling, symbolic, wrap
from walkover.theory.biped_vcg import curve_functions, drift, vcg_functions
from walkover.theory.vcg import clearance_floor

PARAMETERS = ("step_length", "speed", "epsilon", "epsilon1", "epsilon2", "clearance", "gamma", "mu", "f_min", "w_cost",
              "hip_rate", "landing_speed", "max_torque")


def _description(name: str):
    return importlib.import_module(f"walkover.mjcf.{name}")


def default_spec(name: str, step_length: float = 0.5, speed: float = 0.6) -> BipedSpec:
    """The robot's gait request at a step length (m) and speed (m/s), with its own clearance (mjcf/<name>.py)."""
    return BipedSpec(step_length, speed, clearance=_description(name).CLEARANCE)


def _walking(ocp: Ocp, name: str, p: dict, q, dq, ddq, z, phase, end: dict, qm, qp, dq_a, delta, z_a, measure=1.0,
             budget: bool = False):
    """What a walking gait must meet whatever represents its curve, given along it in the VCG clock theta
    (q, dq = sigma', ddq = sigma'', z = theta_dot^2 and phase = theta / theta_b at a path point; `end` the
    same at theta_b with the clock t there; dq_a = sigma'(theta_a)): hybrid invariance, the fixed point,
    the impact's cone, the step, (19) with margins, the stance foot's cone, clearance, the limits, the
    torque budget if asked and the cost. `measure` is dtheta per unit of the Ocp's independent variable."""
    sym, F, curve = symbolic(name), vcg_functions(name), curve_functions(name)
    qd_plus, impulse, trailing_vz = F["impact"](end["q"], end["dq"])
    ocp.subject_to("terminal", "hybrid invariance", qd_plus - delta * dq_a, 0.0, 0.0, "rad/rad")
    ocp.subject_to("terminal", "fixed point of the Poincare map", delta**2 * end["z"] - z_a, 0.0, 0.0,
                   "(rad/s)^2")
    ocp.subject_to("terminal", "impact impulse in the cone", ca.vertcat(impulse[1], p["mu"] * impulse[1] - impulse[0],
                                                                        p["mu"] * impulse[1] + impulse[0]), 0.0, np.inf,
                   "N s per rad/s of theta_dot")
    ocp.subject_to("terminal", "the trailing foot leaves the ground", trailing_vz, 0.0, np.inf,
                   "m/s per rad/s of theta_dot")
    ocp.subject_to("terminal", "speed", p["step_length"] - p["speed"] * end["t"], 0.0, 0.0, "m")
    # a foot that reached the ground from below (the clearance allows a scuff) would meet it without an impact
    landing_vz = curve["foot_vz"](end["q"], end["dq"], end["z"])
    ocp.subject_to("terminal", "the swing foot comes down onto the ground", -landing_vz - p["landing_speed"], 0.0, np.inf,
                   "m/s")
    ocp.subject_to("scalar", "swing foot lands at the step length", sym["swing_foot"](qm) - ca.vertcat(p["step_length"], 0.0),
                   0.0, 0.0, "m")
    eig = delta**2 / F["mv"](qm, qp)[0]
    ocp.subject_to("scalar", "eigenvalue bounds (35)", ca.vertcat(eig - p["epsilon1"], 1 - p["epsilon2"] - eig), 0.0,
                   np.inf, "(a pure number)")
    ocp.subject_to("path", "theta_dot^2 stays positive (19b)", z - p["epsilon"], 0.0, np.inf, "(rad/s)^2")
    foot = sym["swing_foot"](q)
    ocp.subject_to("path", "swing-foot clearance", foot[1] - clearance_floor(p["clearance"], phase), 0.0, np.inf, "m")
    psi1, psi2 = curve["psi"](q, dq, ddq)
    tau, _ = curve["torques"](q, dq, ddq, z)
    if budget:
        # at the cycle's ends too: the three-link gait's torque peaks at theta = 0 without a budget, and with one the
        # ends were where it was exceeded (16.23 N m at theta_b for a 16 N m budget)
        ocp.subject_to("path", "motor torque budget |tau| <= max_torque (N m)",
                       ca.vertcat(p["max_torque"] - tau, p["max_torque"] + tau), 0.0, np.inf, "N m", ends=True)
    grf = curve["grf"](q, dq, ddq, z)
    ocp.subject_to("path", "stance foot: normal force and friction cone",
                   ca.vertcat(grf[1] - p["f_min"], p["mu"] * grf[1] - grf[0], p["mu"] * grf[1] + grf[0]), 0.0, np.inf, "N")
    # walking: the hip moves forward throughout the step, so the stance foot-to-hip angle is a monotone phase
    ocp.subject_to("path", "the hip moves forward", ca.mtimes(sym["hip_jac"](q)[0, :], dq) - p["hip_rate"], 0.0, np.inf,
                   "m/rad")
    angles = sym["angles"](q)
    for what, (lo, hi) in getattr(_description(name), "GAIT_LIMITS", {}).items():
        kind, idx = what
        expr = angles[idx] if kind == "angle" else q[idx]
        ocp.subject_to("path", f"gait limit on {kind} {idx}", expr, lo, hi, "rad")
    zs = ca.fmax(z, 1e-6)
    ocp.lagrange = p["w_cost"] * ca.sumsqr(tau) / ca.sqrt(zs) / p["step_length"] * measure
    return psi1, psi2


def _declared(ocp: Ocp, name: str, between: tuple = ()):
    """The free step (q-, delta, theta_dot_a^2) and the named parameters every formulation shares, with the
    formulation's own variables `between` ((name, size) pairs) declared after q-."""
    n = load(name).n
    qm = ocp.variable("q_minus", n)
    own = [ocp.variable(k, size) for k, size in between]
    delta, z_a = ocp.variable("delta", lb=0.05, ub=1.5), ocp.variable("z_a", lb=0.0)
    p = {k: ocp.parameter(k) for k in PARAMETERS}
    offset = ocp.parameter("offset", n)  # c of q+ = R q- + c, its multiples of 2 pi chosen at solve time
    R, _ = relabelling(name)
    return qm, ca.mtimes(ca.DM(R), qm) + offset, delta, z_a, p, own


@functools.cache
def biped_problem(name: str, budget: bool = False) -> Ocp:
    """States sigma, the actuated joints' slopes w (the VCG's input in the form without D^-1, vcg_functions
    "slopes"), z = theta_dot^2 along the limit cycle (dz/dtheta = 2 (Psi1 + Psi2 z), (14)-(15)) and the clock t;
    z(theta_a) = delta^2 z(theta_b) makes the step a fixed point, and z > 0 along it is (19b)."""
    robot, F = load(name), vcg_functions(name)
    n = robot.n
    ocp = Ocp()
    q, w, z = ocp.state("q", n, "rad"), ocp.state("w", n - 1, "rad/rad"), ocp.state("z", unit="(rad/s)^2")
    t = ocp.state("t", unit="s")
    v = ocp.control("v", n - 1)
    theta_b = ocp.variable("theta_b", lb=0.05, ub=4.0)
    qm, qp, delta, z_a, p, (w_a,) = _declared(ocp, name, (("w_a", n - 1),))
    dq, ddq, u = F["slopes"](q, w, v)
    dq_a = F["slopes"](qp, w_a, ca.DM.zeros(n - 1))[0]
    ocp.subject_to("terminal", "final configuration q-", q - qm, 0.0, 0.0, "rad")
    psi1, psi2 = _walking(ocp, name, p, q, dq, ddq, z, ocp.tau, {"q": q, "dq": dq, "z": z, "t": t}, qm, qp, dq_a,
                          delta, z_a, budget=budget)
    zs = ca.fmax(z, 1e-6)
    ocp.ode, ocp.horizon = ca.vertcat(dq, v, 2 * (psi1 + psi2 * z), 1.0 / ca.sqrt(zs)), theta_b
    ocp.x_initial = ca.vertcat(qp, w_a, z_a, 0.0)
    ocp.smoothing = p["gamma"] * ca.sumsqr(ocp.control_rate)
    for k, expr in (("q", q), ("u", u), ("theta", ocp.tau * theta_b), ("z", z), ("t", t)):
        ocp.output(k, expr)
    return ocp


@functools.cache
def biped_bezier_problem(name: str, degree: int, budget: bool = False) -> Ocp:
    """The HZD design of Section XI for a planar biped: the actuated joints q2..qn are Bezier polynomials of
    `degree` in the normalized phase tau of xi = c . q (c the robot's BEZIER_PHASE), their end coefficients
    q+ and q-, the inner ones decision variables; states z = theta_dot^2, the clock t and the VCG clock
    theta, whose rate along tau, -(D sigma'_tau)_1 / D11, is (12) and is bounded below (constraint (i)).
    The curve enters the same constraints as the VCG's, converted to theta; hybrid invariance at its ends
    is the literature's coefficient relation on the second and second-to-last coefficients."""
    from math import comb

    robot, sym = load(name), symbolic(name)
    n = robot.n
    ocp = Ocp()
    z, t, th = ocp.state("z", unit="(rad/s)^2"), ocp.state("t", unit="s"), ocp.state("theta", unit="rad")
    theta_b = ocp.variable("theta_b", lb=0.05, ub=4.0)
    # the inner coefficients alpha_1 .. alpha_{M-1}, joint by joint
    qm, qp, delta, z_a, p, (inner,) = _declared(ocp, name, (("alpha", (n - 1) * (degree - 1)),))
    c = ca.DM(_description(name).BEZIER_PHASE)
    alpha = ca.horzcat(qp[1:], ca.reshape(inner, n - 1, degree - 1), qm[1:])
    tau = ocp.tau
    y = ca.mtimes(alpha, ca.vertcat(*[comb(degree, j) * tau**j * (1 - tau) ** (degree - j) for j in range(degree + 1)]))
    xi = ca.dot(c, qp) + tau * ca.dot(c, qm - qp)
    q = ca.vertcat((xi - ca.dot(c[1:], y)) / c[0], y)
    dq_tau = ca.jacobian(q, tau)
    D = sym["D"](q)
    rate = -ca.mtimes(D, dq_tau)[0] / D[0, 0]  # dtheta/dtau: (D sigma'_theta)_1 = -D11 on the VCG
    dq = dq_tau / rate
    ddq = ca.jacobian(dq, tau) / rate
    ends = {k: ca.substitute(dq, tau, ca.DM(v)) for k, v in (("a", 0.0), ("b", 1.0))}
    psi1, psi2 = _walking(ocp, name, p, q, dq, ddq, z, th / theta_b, {"q": qm, "dq": ends["b"], "z": z, "t": t}, qm, qp,
                          ends["a"], delta, z_a, measure=rate, budget=budget)
    ocp.subject_to("path", "regularity (12)", rate - REGULARITY * theta_b, 0.0, np.inf, "rad")
    ocp.subject_to("terminal", "theta(1) = theta_b", th - theta_b, 0.0, 0.0, "rad")
    zs = ca.fmax(z, 1e-6)
    ocp.ode = ca.vertcat(2 * (psi1 + psi2 * z) * rate, rate / ca.sqrt(zs), rate)
    ocp.x_initial = ca.vertcat(z_a, 0.0, 0.0)
    u = curve_functions(name)["u"](q, dq)
    for k, expr in (("q", q), ("u", u), ("theta", th), ("z", z), ("t", t)):
        ocp.output(k, expr)
    return ocp


METHODS = ("vcg", "bezier")


class BipedSynthesisError(RuntimeError):
    """IPOPT did not converge; `status`, `iterations` and `solve_seconds` say how it ended."""

    def __init__(self, message: str, sol):
        super().__init__(message)
        self.status, self.iterations, self.solve_seconds = sol.status, sol.iterations, sol.solve_seconds


BEZIER_DEGREE = 5  # the HZD literature's 4-6
# MUMPS's weighted-matching permutation took most of IPOPT's time on these KKT systems and bought no
# iterations (its row scaling, which the compass gait needs, stays on); the monotone barrier update
# halved the three-link biped's iterations
IPOPT = (("ipopt.mumps_permuting_scaling", 0), ("ipopt.mu_strategy", "monotone"))
NODES = 24  # collocation intervals: 30 moved theta_dot_b by at most 2.2e-4 rad/s, at 1.4x the solve time


@functools.cache
def biped_nlp(name: str, nodes: int, method: str = "vcg", degree: int = BEZIER_DEGREE, budget: bool = False):
    """The built NLP, kept on disk (nlp_cache); the robot's MJCF and description are in the key, since their
    numbers are inside the expression graph. `budget`: with the motor torque budget's rows."""
    import hashlib
    from importlib import resources

    folder = resources.files("walkover.mjcf")
    digest = hashlib.sha256(b"".join((folder / f"{name}{ext}").read_bytes() for ext in (".xml", ".py"))).hexdigest()
    if method == "bezier":
        return nlp_cache.build(biped_bezier_problem(name, degree, budget), Collocation(nodes, 3, "legendre", IPOPT),
                               ("biped-bezier", name, degree, budget, digest))
    return nlp_cache.build(biped_problem(name, budget), Collocation(nodes, 3, "legendre", IPOPT),
                           ("biped", name, budget, digest))


def nominal_posture(name: str, step_length: float) -> np.ndarray:
    """q- of the robot's nominal posture at touchdown (mjcf/<name>.py), the initial guess's end."""
    return np.asarray(importlib.import_module(f"walkover.mjcf.{name}").touchdown_posture(step_length), float)


def _bumps(n: int, shape: tuple, tau: np.ndarray) -> np.ndarray:
    """A start's shape on the actuated joints (rows tau, columns q2..qn): the amplitudes joint by joint if there
    are (n - 1) times as many, else the same on every joint (InitialGuess.bump's terms)."""
    from walkover.synthesis.synthesize import InitialGuess

    shape = tuple(shape)
    per = [shape[j::n - 1] for j in range(n - 1)] if shape and len(shape) % (n - 1) == 0 and n > 2 else [shape] * (n - 1)
    return np.column_stack([InitialGuess(None, a).bump(tau) for a in per])


def _guess(name: str, q_minus: np.ndarray, offset: np.ndarray, period: float, shape: tuple = ()):
    """A straight line in joint space from q+ to q- (plus a start's shape on the actuated joints), with u by
    least squares on the VCG (and the actuated slopes w of its field), delta by least squares on hybrid
    invariance, and the clock at the asked period."""
    robot, sym, F = load(name), symbolic(name), vcg_functions(name)
    n = robot.n
    R, _ = relabelling(name)
    q_plus = R @ q_minus + offset
    theta_b = float(q_plus[0] - q_minus[0])
    f = np.array(drift(n)).reshape(-1)
    tau = np.linspace(0.0, 1.0, 401)
    qs = q_plus[None, :] + tau[:, None] * (q_minus - q_plus)[None, :]
    qs[:, 1:] += _bumps(n, shape, tau)
    slopes = np.gradient(qs, tau * theta_b, axis=0)
    us = np.array([np.linalg.lstsq(np.linalg.solve(np.array(sym["D"](x)), robot.B()), d - f, rcond=None)[0]
                   for x, d in zip(qs, slopes)])
    # the VCG's slopes there, and the actuated joints' slopes w the problem carries
    ws = np.array(F["field"](qs.T, us.T, np.zeros_like(us).T)[0]).T[:, 1:]
    vs = np.gradient(ws, tau * theta_b, axis=0)
    z = np.full(len(tau), (theta_b / period) ** 2)
    dq_b = np.array(F["slopes"](q_minus, ws[-1], vs[-1])[0]).reshape(-1)
    dq_a = np.array(F["slopes"](q_plus, ws[0], vs[0])[0]).reshape(-1)
    qd_plus = np.array(F["impact"](q_minus, dq_b)[0]).reshape(-1)
    delta = float(np.clip(qd_plus @ dq_a / (dq_a @ dq_a), 0.1, 1.4))

    def x_guess(t):
        t = np.atleast_1d(t)
        cols = [np.interp(t, tau, c) for c in np.column_stack([qs, ws, z]).T]
        return np.column_stack([*cols, t * period])

    def v_guess(t):
        return np.column_stack([np.interp(np.atleast_1d(t), tau, c) for c in vs.T])

    return x_guess, v_guess, {"theta_b": theta_b, "q_minus": q_minus, "w_a": ws[0], "delta": delta, "z_a": z[0]}


def _bezier_guess(name: str, degree: int, q_minus: np.ndarray, offset: np.ndarray, period: float, shape: tuple = ()):
    """The Bezier design's start: the VCG's straight-line guess, its inner coefficients on the line (plus the
    start's shape at their Greville abscissae j / M), theta and the clock advancing evenly."""
    n = load(name).n
    x_vcg, _, variables = _guess(name, q_minus, offset, period, shape)
    R, _ = relabelling(name)
    q_plus = R @ q_minus + offset
    j = np.arange(1, degree) / degree
    inner = q_plus[1:, None] + (q_minus - q_plus)[1:, None] * j[None, :] + _bumps(n, shape, j).T
    theta_b, z_a = variables["theta_b"], variables["z_a"]

    def x_guess(t):
        t = np.atleast_1d(t)
        return np.column_stack([np.full(len(t), z_a), t * period, t * theta_b])

    return x_guess, (lambda t: np.zeros((len(np.atleast_1d(t)), 0))), {
        "theta_b": theta_b, "q_minus": q_minus, "delta": variables["delta"], "z_a": z_a,
        "alpha": inner.reshape(-1, order="F")}


def synthesize_biped(name: str, spec: BipedSpec, nodes: int = NODES, q_minus_guess=None, progress=None,
                     method: str = "vcg", degree: int | None = None, shape: tuple = ()) -> BipedGait:
    """Solve the biped gait problem; RuntimeError with IPOPT's status if it does not converge. `method`:
    "vcg" (the n-DOF VCG) or "bezier" (the HZD design of Section XI, `degree` M); `shape`: a start's shape."""
    from walkover.common.values import choice, integer

    choice("method", method, METHODS)
    degree = integer("Bezier degree", BEZIER_DEGREE if degree is None else degree, low=3, high=12)
    q_minus = nominal_posture(name, spec.step_length) if q_minus_guess is None else np.asarray(q_minus_guess, float)
    R, c = relabelling(name)
    offset = c + (wrap(R @ q_minus + c) - (R @ q_minus + c))  # c up to multiples of 2 pi: q+ inside (-pi, pi]
    period = spec.step_length / spec.speed
    if method == "bezier":
        x_guess, v_guess, variables = _bezier_guess(name, degree, q_minus, offset, period, shape)
    else:
        x_guess, v_guess, variables = _guess(name, q_minus, offset, period, shape)
    budget = spec.max_torque is not None
    nlp = biped_nlp(name, nodes, method, degree, budget)
    pars = {**{k: getattr(spec, k) for k in PARAMETERS}, "offset": offset}
    pars["max_torque"] = spec.max_torque if budget else 0.0  # a parameter only the budgeted NLP reads
    sol = nlp.solve(pars, variables, x_guess, v_guess, progress=progress)
    if not sol.success:
        worst = max(sol.violations, key=sol.violations.get)
        unit = nlp.ocp.unit(worst)
        raise BipedSynthesisError(f"{name}: IPOPT did not converge ({sol.status}); largest violation: {worst} "
                                  f"({sol.violations[worst]:.3g}{' ' + unit if unit else ''})", sol)
    z, out = sol.z, {k: v[:, 0] if v.shape[1] == 1 else v for k, v in sol.outputs.items()}
    qm = np.asarray(z["q_minus"])
    qp = R @ qm + offset
    M_b = float(vcg_functions(name)["mv"](qm, qp)[0])
    delta = z["delta"]
    solver = {"status": sol.status, "iterations": sol.iterations, "solve_seconds": sol.solve_seconds, "cost": sol.cost,
              "offset": offset.tolist(), "method": method, **({"degree": degree} if method == "bezier" else {})}
    tag = f"-bezier{degree}" if method == "bezier" else ""
    return BipedGait(name, spec, out["theta"], out["q"], out["u"].reshape(len(out["theta"]), -1), float(delta), M_b,
                     float(delta**2 / M_b), float(math.sqrt(out["z"][-1])), float(out["t"][-1]), solver,
                     f"{name}-L{spec.step_length:g}-v{spec.speed:g}{tag}")


__all__ = ["BipedSpec", "BipedGait", "biped_problem", "biped_bezier_problem", "synthesize_biped", "nominal_posture",
           "default_spec"]
