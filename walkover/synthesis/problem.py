"""The gait problem (28)-(36) on the extended VCG (38), stated once in the OCP language.

States q, u and V; control v = u'; free theta_b, V(theta_b) and, for an automatic tangent, the
tangent angle phi of t(theta_b). Aperture, robot, margins and cost weights are named parameters,
so one built NLP serves every aperture, robot and margin of the same structure.
"""
from __future__ import annotations

import functools
import math

import casadi as ca
import numpy as np

from walkover.synthesis.ocp import Collocation, CollocationNlp, Ocp
from walkover.theory.cycle import demands_expr
from walkover.theory.model import control_field, symbolic
from walkover.theory.reduced import mass_ratio, potential_rate
from walkover.theory.vcg import F_ACR, endpoint_function, endpoints, safe_set

# names of the budget parameters, in the order of gait.specs.BUDGET_NAMES, and the two cost weights
GRF_PARAMETERS = ("f_min", "mu", "tau_max", "mu_impact", "w_margin", "w_effort")
# elastic budgets: how far the torque and normal-force budgets may be exceeded (bounded to 0 when they are
# hard), each excess penalized in the cost with this weight per unit of the budget's own scale
ELASTIC_VARIABLES = ("tau_excess", "fn_excess")


def _limit_cycle_demands(D, d11_plus, q, dq, u, v, V, V_b, delta, M_b, p):
    """Hip torque and stance-foot force at a path point of the limit cycle (Section X), as SX."""
    w2 = -2 * V_b / (M_b - delta**2)  # theta_dot_b*^2 on the limit cycle
    g_vec = control_field(D)
    ddq = ca.mtimes(ca.jacobian(g_vec, q), dq) * u + g_vec * v  # sigma'' from the extended VCG
    speed2 = (delta**2 * w2 - 2 * V) / mass_ratio(D[0, 0], d11_plus)  # theta_dot^2 from the energy of (18)
    tau, force, _, _ = demands_expr(D, q, dq, ddq, speed2, p)
    return tau, force


def _budgets(ocp: Ocp, D, d11_plus, q, dq, u, v, V, V_b, delta, M_b, p, qm, ep) -> tuple:
    """Budget constraints (path and impact) and the margin / effort cost terms."""
    f_min, mu, tau_max, mu_imp, w_margin, w_effort = (ocp.parameter(n) for n in GRF_PARAMETERS)
    s_margin = ocp.variable("margin", lb=0.0)
    tau_excess, fn_excess = (ocp.variable(n, lb=0.0) for n in ELASTIC_VARIABLES)
    w_elastic, tau_scale, fn_scale = ocp.parameter("w_elastic"), ocp.parameter("tau_scale"), ocp.parameter("fn_scale")
    # a cone without a budget is switched off by an offset: a huge mu instead would still force Fn >= 0
    cone_off, impact_off = ocp.parameter("cone_off"), ocp.parameter("impact_cone_off")
    hip_torque, force = _limit_cycle_demands(D, d11_plus, q, dq, u, v, V, V_b, delta, M_b, p)
    ocp.subject_to("path", "normal-force budget", force[1] - f_min - s_margin + fn_excess, 0.0, np.inf)
    ocp.subject_to("path", "friction cone", ca.vertcat(mu * force[1] - force[0], mu * force[1] + force[0]) + cone_off,
                   0.0, np.inf)
    ocp.subject_to("path", "torque budget", ca.vertcat(tau_max + tau_excess - hip_torque, tau_max + tau_excess + hip_torque),
                   0.0, np.inf)
    _, impulse = symbolic()["impact"](qm, ep["dsigma_b"], p)  # the cone is homogeneous in theta_dot_b > 0
    ocp.subject_to("scalar", "impact friction cone", ca.vertcat(impulse[1], mu_imp * impulse[1] - impulse[0] + impact_off,
                                                                 mu_imp * impulse[1] + impulse[0] + impact_off), 0.0, np.inf)
    elastic = w_elastic * (tau_excess / tau_scale + fn_excess / fn_scale)
    return w_effort * hip_torque**2, w_margin * s_margin - elastic


@functools.cache
def gait_problem(relabel: str, tangent_free: bool, grf: bool = False, beta_free: bool = False) -> Ocp:
    """(28)-(36) with the extended VCG (38). With `grf`, budgets on the hip torque and the stance-foot force;
    with `beta_free`, the aperture is a decision variable (its bounds given at solve time)."""
    ocp = Ocp()
    q, u, V = ocp.state("q", 2), ocp.state("u"), ocp.state("V")
    v = ocp.control("v")  # u' (38)
    theta_b = ocp.variable("theta_b")
    V_b = ocp.variable("V_b")  # V(theta_b)
    beta = ocp.variable("beta_free") if beta_free else ocp.parameter("beta")
    p, f_sign = ocp.parameter("p", 6), ocp.parameter("f_sign")
    eps, eps1, eps2 = ocp.parameter("epsilon"), ocp.parameter("epsilon1"), ocp.parameter("epsilon2")
    clearance, gamma = ocp.parameter("clearance"), ocp.parameter("gamma")
    w_j1, w_j2 = ocp.parameter("w_j1"), ocp.parameter("w_j2")
    phi_fixed, kappa = ocp.parameter("phi"), ocp.parameter("transversality")
    phi = ocp.variable("phi_free") if tangent_free else phi_fixed
    sym = symbolic()
    ep = endpoint_function(relabel)(beta=beta, phi=phi, p=p)
    delta = ep["delta"]
    qp, qm = endpoints(beta)
    D = sym["D"](q, p)
    d11_plus = sym["D"](qp, p)[0, 0]
    M_b = mass_ratio(sym["D"](qm, p)[0, 0], d11_plus)  # closed-form M(theta_b) (16a)
    dq = f_sign * ca.DM(F_ACR) + control_field(D) * u  # VCG (29)
    dV = potential_rate(f_sign, sym["gradP"](q, p)[0], D[0, 0], d11_plus)  # (16b) in closed form
    barrier = delta**2 * V_b / (M_b - delta**2)
    ocp.ode, ocp.horizon, ocp.x_initial = ca.vertcat(dq, v, dV), theta_b, ca.vertcat(qp, ep["u_a"], 0.0)  # (30), (32)
    ocp.subject_to("terminal", "final configuration q- (31)", q - qm, 0.0, 0.0)
    ocp.subject_to("terminal", "final control u_b (33)", u - ep["u_b"], 0.0, 0.0)
    ocp.subject_to("terminal", "V(theta_b)", V - V_b, 0.0, 0.0)
    ocp.subject_to("path", "safe set W (36)", safe_set(q), -np.inf, 0.0)
    ocp.subject_to("path", "swing-foot clearance",
                   sym["swing_foot"](q, p)[1] - clearance * ca.sin(math.pi * ocp.tau) ** 2, 0.0, np.inf)
    ocp.subject_to("path", "stability (34)", barrier + V + eps, -np.inf, 0.0)
    ocp.subject_to("scalar", "stability (34) at the endpoints", ca.vertcat(barrier, barrier + V_b) + eps, -np.inf, 0.0)
    effort_term, margin_term = (_budgets(ocp, D, d11_plus, q, dq, u, v, V, V_b, delta, M_b, p, qm, ep) if grf else (0.0, 0.0))
    # (35) and Proposition 2 with the transversality margin: constant rows when the tangent is fixed (checked
    # before solving, with a message), constraints on phi when it is free
    ocp.subject_to("scalar", "eigenvalue bounds (35)", delta**2 / M_b - ca.vertcat(eps1, 1 - eps2), [0, -np.inf],
                   [np.inf, 0])
    ocp.subject_to("scalar", "Proposition 2 (23)-(24) with transversality margin",
                   ep["cond"] - ca.vertcat(0, 0, kappa, kappa), [1e-6, 1e-6, 0, 0], np.inf)
    ocp.lagrange = w_j1 * ca.norm_2(dq) + effort_term  # J1: path length
    ocp.mayer = w_j2 * delta**2 / M_b - margin_term  # J2: the eigenvalue
    ocp.smoothing = gamma  # J_reg
    return ocp


@functools.cache
def transcription(relabel: str, tangent_free: bool, nodes: int, degree: int = 3, grf: bool = False,
                  scheme: str = "legendre", beta_free: bool = False) -> CollocationNlp:
    """The built NLP for one problem structure; reused across apertures, robots and margins."""
    # second derivatives of the force and torque expressions cost more than they save: quasi-Newton there
    ipopt = (("ipopt.hessian_approximation", "limited-memory"), ("ipopt.max_iter", 150)) if grf else ()
    return gait_problem(relabel, tangent_free, grf, beta_free).method(Collocation(nodes, degree, scheme, ipopt))
