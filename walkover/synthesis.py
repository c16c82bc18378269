"""Gait synthesis: the optimal control problem (28)-(36) for the extended VCG (38), solved by IPOPT.

The problem is stated once in `gait_problem` in its own words (states q, u, V; control v = u';
free theta_b and, for an automatic tangent, the tangent angle phi); `Collocation` transcribes it.
The optimizer's solution is smoothed per footnote 8 (a clamped spline in the commuting
coordinates) and every specification is re-checked on the smoothed curve.
"""
from __future__ import annotations

import functools
import math
from dataclasses import asdict, dataclass, replace

import casadi as ca
import numpy as np
from scipy.integrate import cumulative_simpson
from scipy.interpolate import CubicSpline

from .checks import check_gait
from .gait import Gait
from .model import RELABELS, symbolic
from .ocp import Collocation, Constraint, Ocp
from .params import Params
from .reduced import limit_cycle, terms, virtual_mass, virtual_potential
from .vcg import F_ACR, Coordinates, admissible_tangents, endpoint_data, endpoint_function, proposition1

COSTS = ("J1", "J2")
MIN_NODES = 10
N_SAMPLES = 801


class SynthesisError(Exception):
    """Synthesis refused or failed; `code` is the CLI exit code (3: no gait exists, 4: no convergence)."""

    def __init__(self, code: int, message: str, details: dict | None = None):
        super().__init__(message)
        self.code, self.details = code, details or {}


@dataclass(frozen=True)
class Margins:
    """Design margins of (34)-(35), the swing-foot clearance and the smoothing weight gamma."""

    epsilon: float = 1.0  # (34): kinetic reserve 1/2 M theta_dot^2 over the virtual-potential barrier
    epsilon1: float = 0.01  # (35) lower bound on the eigenvalue
    epsilon2: float = 0.05  # (35) 1 - upper bound on the eigenvalue
    clearance: float = 0.05  # swing-foot height >= clearance * sin^2(pi theta / theta_b) (m)
    gamma: float = 1e-4  # weight of the smoothing term, integral of u''^2
    # <t, n> >= this in (24) at both ends, so the swing foot lands and the trailing foot lifts with a margin;
    # capped at half the largest margin Proposition 2's tangent set allows at the aperture
    transversality: float = 0.3

    def to_dict(self) -> dict:
        return asdict(self)


@functools.cache
def gait_problem(relabel: str, tangent_free: bool) -> Ocp:
    """(28)-(36) with the extended VCG (38); data (beta, robot, margins, weights) are parameters."""
    x = ca.SX.sym("x", 4)  # q1, q2, u, V
    v = ca.SX.sym("v")  # u' (38)
    z = ca.SX.sym("z", 3 if tangent_free else 2)  # theta_b, V(theta_b), [phi]
    par = ca.SX.sym("par", 17)
    beta, p, f_sign = par[0], par[1:7], par[7]
    eps, eps1, eps2, clearance, gamma, w_j1, w_j2, phi_fixed, kappa = (par[i] for i in range(8, 17))
    theta_b, V_b = z[0], z[1]
    phi = z[2] if tangent_free else phi_fixed
    q, u, V = x[:2], x[2], x[3]
    tau = ca.SX.sym("tau")
    sym = symbolic()
    ep = endpoint_function(relabel)(beta=beta, phi=phi, p=p)
    delta = ep["delta"]
    qp = ca.vertcat((beta + math.pi) / 2, math.pi - beta)
    qm = ca.vertcat((math.pi - beta) / 2, beta - math.pi)
    D = sym["D"](q, p)
    d11_plus = sym["D"](qp, p)[0, 0]
    M_b = (sym["D"](qm, p)[0, 0] / d11_plus) ** 2  # closed-form M(theta_b) (16a)
    dq = f_sign * ca.DM(F_ACR) + ca.solve(D, ca.DM([0.0, 1.0])) * u  # VCG (29)
    dV = -f_sign * sym["gradP"](q, p)[0] * D[0, 0] / d11_plus**2  # (16b) in closed form
    barrier = delta**2 * V_b / (M_b - delta**2)
    height = sym["swing_foot"](q, p)[1]
    W = ca.vertcat(q[1] + 2 * q[0] - 2 * math.pi, -2 * q[0] - q[1], -q[0], q[0] - math.pi)
    scalar = [Constraint("stability (34) at the endpoints", ca.vertcat(barrier, barrier + V_b) + eps, -np.inf, 0.0)]
    if tangent_free:
        scalar += [
            Constraint("eigenvalue bounds (35)", delta**2 / M_b - ca.vertcat(eps1, 1 - eps2), [0, -np.inf], [np.inf, 0]),
            Constraint("Proposition 2 (23)-(24) with transversality margin",
                       ep["cond"] - ca.vertcat(0, 0, kappa, kappa), [1e-6, 1e-6, 0, 0], np.inf),
        ]
    return Ocp(
        x=x, v=v, z=z, par=par, tau=tau,
        ode=ca.vertcat(dq, v, dV),
        horizon=theta_b,
        x_initial=ca.vertcat(qp, ep["u_a"], 0.0),  # (30), (32)
        terminal=[
            Constraint("final configuration q- (31)", q - qm, 0.0, 0.0),
            Constraint("final control u_b (33)", u - ep["u_b"], 0.0, 0.0),
            Constraint("V(theta_b)", V - V_b, 0.0, 0.0),
        ],
        path=[
            Constraint("safe set W (36)", W, -np.inf, 0.0),
            Constraint("swing-foot clearance", height - clearance * ca.sin(math.pi * tau) ** 2, 0.0, np.inf),
            Constraint("stability (34)", barrier + V + eps, -np.inf, 0.0),
        ],
        scalar=scalar,
        lagrange=w_j1 * ca.norm_2(dq),  # J1: path length
        mayer=w_j2 * delta**2 / M_b,  # J2: the eigenvalue
        smoothing=gamma,  # J_reg
    )


@functools.cache
def transcription(relabel: str, tangent_free: bool, nodes: int, degree: int = 3) -> Collocation:
    """The built NLP for one problem structure; reused across apertures, robots and margins."""
    return Collocation(gait_problem(relabel, tangent_free), intervals=nodes, degree=degree)


def _hermite_guess(params: Params, f_sign: float, theta_b: float, qp, qm, u_a: float, u_b: float):
    """A VCG solution meeting every boundary condition: a cubic s(theta) in commuting coordinates."""
    c = Coordinates(params, f_sign)
    t0, s0, s1 = c.t(qp)[0], c.s(qp)[0], c.s(qm)[0]
    S = CubicSpline([0.0, theta_b], [s0, s1], bc_type=((1, u_a), (1, u_b)))

    def state(tau):
        th = np.asarray(tau) * theta_b
        q = c.q_of_ts(t0 + th, S(th))
        V = virtual_potential(params, th, q, f_sign) if len(th) > 2 else np.zeros_like(th)
        return np.column_stack([q, S(th, 1), V])

    return state, (lambda tau: S(np.asarray(tau) * theta_b, 2)), S


def _angle_deg(phi: float) -> float:
    return math.degrees(phi) % 360.0


def synthesize(
    params: Params,
    beta_deg: float,
    cost: str = "J1",
    tangent: float | str = "auto",
    nodes: int = 40,
    relabel: str = "physical",
    margins: Margins = Margins(),
) -> Gait:
    """Steps 1-7 of Section IX: feasibility (Props. 1-2), the OCP, smoothing and re-checks."""
    if not (math.isfinite(beta_deg) and 0 < beta_deg < 180):
        raise ValueError(f"beta={beta_deg} degrees must lie in (0, 180)")
    if cost not in COSTS:
        raise ValueError(f"unknown cost '{cost}'; choose one of {COSTS}")
    if relabel not in RELABELS:
        raise ValueError(f"unknown relabel '{relabel}'; choose one of {RELABELS}")
    if nodes < MIN_NODES:
        raise ValueError(f"nodes={nodes} is too few; use at least {MIN_NODES}")
    beta = math.radians(beta_deg)
    pr = proposition1(params, beta)
    if not pr.feasible:
        raise SynthesisError(3, f"no gait exists for beta={beta_deg:g}: {pr.reason}")
    adm = admissible_tangents(params, beta, relabel)
    if adm.empty:
        raise SynthesisError(3, f"no gait exists for beta={beta_deg:g} ({relabel} relabelling): the admissible "
                                "tangent set of Proposition 2, conditions (23)-(24), is empty")
    tangent_free = tangent == "auto"
    # the transversality margin cannot exceed what Proposition 2's set offers at this aperture
    both = np.minimum(adm.conditions[2], adm.conditions[3])[adm.admissible]
    kappa = min(margins.transversality, 0.5 * float(both.max()))
    margins = replace(margins, transversality=kappa)
    if tangent_free:
        lo, hi = max(adm.intervals, key=lambda ab: ab[1] - ab[0])
        pad = min(math.radians(2.0), 0.25 * (hi - lo))
        bounds_phi = (lo + pad, hi - pad) if hi - lo > 1e-9 else (lo, hi)
        starts = [bounds_phi[0] + f * (bounds_phi[1] - bounds_phi[0]) for f in (0.5, 0.25, 0.75)]
    else:
        phi = math.radians(float(tangent))
        ep = endpoint_data(params, beta, phi, relabel)
        if not ep.admissible:
            bad = [k for k, val in ep.conditions.items() if (val <= 0 if k.startswith("23") else val < 0)]
            raise SynthesisError(3, f"tangent {float(tangent):g} deg violates Proposition 2 condition(s) "
                                    f"{', '.join('(' + b + ')' for b in bad)}; admissible tangents (deg): "
                                    + ", ".join(f"[{a:.1f}, {b:.1f}]" for a, b in adm.degrees()))
        thin = [k for k in ("24a", "24b") if ep.conditions[k] < margins.transversality]
        if thin:
            raise SynthesisError(3, f"tangent {float(tangent):g} deg meets (24) with less than the transversality margin "
                                    f"{margins.transversality} at {', '.join('(' + k + ')' for k in thin)}: the swing foot "
                                    "would graze the ground at impact or the trailing foot barely lift; pick another tangent")
        eig = ep.delta**2
        if not margins.epsilon1 < eig < 1 - margins.epsilon2:
            raise SynthesisError(3, f"tangent {float(tangent):g} deg gives eigenvalue delta^2 = {eig:.3g}, outside "
                                    f"(35) ({margins.epsilon1}, {1 - margins.epsilon2}); pick another tangent or --tangent auto")
        starts, bounds_phi = [phi], None
    w_j1, w_j2 = (1.0, 0.0) if cost == "J1" else (0.0, 1.0)
    col = transcription(relabel, tangent_free, nodes)
    attempts, sol = [], None
    for phi0 in starts:
        ep0 = endpoint_data(params, beta, phi0, relabel)
        x_g, v_g, _ = _hermite_guess(params, pr.f_sign, pr.theta_b, pr.q_plus, pr.q_minus, ep0.u_a, ep0.u_b)
        Vb0 = float(x_g(np.array([0.0, 0.5, 1.0]))[-1, 3])
        par = [beta, *params.vector(), pr.f_sign, margins.epsilon, margins.epsilon1, margins.epsilon2,
               margins.clearance, margins.gamma, w_j1, w_j2, phi0, margins.transversality]
        z0 = [pr.theta_b, Vb0] + ([phi0] if tangent_free else [])
        zb = ([0.5 * pr.theta_b, -np.inf] + ([bounds_phi[0]] if tangent_free else []),
              [2.0 * pr.theta_b, np.inf] + ([bounds_phi[1]] if tangent_free else []))
        sol = col.solve(par, z0, x_g, v_g, z_bounds=zb)
        attempts.append({"start_deg": _angle_deg(phi0), "status": sol.status, "iterations": sol.iterations,
                         "solve_seconds": sol.solve_seconds})
        if sol.success:
            break
    if not sol.success:
        worst = max(sol.violations.items(), key=lambda kv: kv[1])
        raise SynthesisError(4, f"IPOPT did not converge ({sol.status}) for beta={beta_deg:g}; most violated: "
                                f"{worst[0]} by {worst[1]:.3g}. Try --tangent auto or another tangent, a smaller "
                                "--clearance, more --nodes, or a smaller epsilon.", {"attempts": attempts})
    phi_opt = float(sol.z[2]) if tangent_free else phi
    gait = _smoothed_gait(params, beta_deg, cost, phi_opt, relabel, pr, sol, margins)
    gait.solver = {
        "status": sol.status, "iterations": sum(a["iterations"] for a in attempts),
        "solve_seconds": sum(a["solve_seconds"] for a in attempts), "attempts": attempts, "nodes": nodes,
        "degree": col.d, "transcription": "legendre collocation", "theta_b_optimizer": float(sol.z[0]),
        "binding": sorted((k for k, m in sol.multipliers.items() if m > 1e-6), key=lambda k: -sol.multipliers[k]),
    }
    report = check_gait(gait)
    if not report.passed:
        bad = "; ".join(f"{i.name} = {i.value:.3g} (needs {i.limit})" for i in report.failures())
        raise SynthesisError(4, f"the smoothed gait fails re-checks: {bad}. Try more --nodes.")
    return gait


def _smoothed_gait(params, beta_deg, cost, phi, relabel, pr, sol, margins) -> Gait:
    """Footnote 8: clamped spline through the collocation states, reparametrized by the exact clock t."""
    beta = math.radians(beta_deg)
    ep = endpoint_data(params, beta, phi, relabel)
    c = Coordinates(params, pr.f_sign)
    q = sol.x[:, :2]
    t = c.t(q) - c.t(pr.q_plus)[0]
    s = c.s(q)
    t[0], t[-1] = 0.0, pr.theta_b
    s[0], s[-1] = c.s(pr.q_plus)[0], c.s(pr.q_minus)[0]
    S = CubicSpline(t, s, bc_type=((1, ep.u_a), (1, ep.u_b)))
    theta = np.linspace(0.0, pr.theta_b, N_SAMPLES)
    qs = c.q_of_ts(c.t(pr.q_plus)[0] + theta, S(theta))
    qs[0], qs[-1] = pr.q_plus, pr.q_minus
    us = S(theta, 1)
    gait = Gait(params=params, beta_deg=float(beta_deg), cost=cost, tangent_deg=_angle_deg(phi), relabel=relabel,
                theta=theta, q=qs, u=us, delta=ep.delta, eigenvalue=math.nan, theta_dot_b=math.nan,
                period=math.nan, theta_b=pr.theta_b, f_sign=pr.f_sign, margins=margins.to_dict())
    fine = np.linspace(0.0, pr.theta_b, 4001)
    qf = gait.curve.sigma(fine)
    lc = limit_cycle(fine, virtual_mass(params, qf[:, 1], pr.q_plus[1]), virtual_potential(params, fine, qf, pr.f_sign), ep.delta)
    gait.eigenvalue, gait.theta_dot_b, gait.period = lc.eigenvalue, lc.theta_dot_b, lc.period
    gait.name = (f"beta{beta_deg:g}-{cost}" + (f"-slope{params.slope_deg:g}" if params.slope_deg else "")
                 + ("-paper-relabel" if relabel == "paper" else ""))
    return gait


__all__ = ["Margins", "SynthesisError", "synthesize", "gait_problem", "transcription", "COSTS",
           "cumulative_simpson", "terms"]
