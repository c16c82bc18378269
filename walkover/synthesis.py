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
from scipy.interpolate import CubicSpline

from .budgets import budgets as budget_report
from .checks import check_gait
from .gait import Gait
from .model import RELABELS, symbolic
from .ocp import Collocation, Constraint, Ocp
from .params import Params
from .reduced import _terms, limit_cycle, virtual_mass, virtual_potential
from .vcg import F_ACR, Coordinates, admissible_tangents, endpoint_data, endpoint_function, proposition1

COSTS = ("J1", "J2", "margin", "effort")
NO_LIMIT = 1e6  # stands for "no budget" inside the NLP
TIGHTEN = 0.98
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


@dataclass(frozen=True)
class Budgets:
    """What the robot may be asked for on the limit cycle (Section X): None means no limit."""

    max_torque: float | None = None  # |tau| <= (N m)
    min_normal: float | None = None  # stance-foot normal force >= (N); negative allows a pin pull
    friction: float | None = None  # |Ft| <= mu Fn through the step
    impact_cone: float | None = None  # |Lambda_t| <= mu Lambda_n at the impact

    @property
    def active(self) -> bool:
        return any(v is not None for v in asdict(self).values())

    def to_dict(self) -> dict:
        return asdict(self)


NO_BUDGETS = Budgets()
# `walkover synth` without budget options: an order of magnitude below a plain J1 solve at beta = 45
# (about 220 N m and a 32 N pin pull on a 5.9 N robot); see synthesize_within_budgets
DEFAULT_BUDGETS = Budgets(max_torque=20.0, min_normal=-3.0)


@functools.cache
def gait_problem(relabel: str, tangent_free: bool, grf: bool = False) -> Ocp:
    """(28)-(36) with the extended VCG (38); data (beta, robot, margins, weights) are parameters.

    With `grf`, the limit cycle's q, qd, qdd (Section X: from sigma, u, u' and theta_dot) give the
    hip torque and the stance-foot force at every path point, and budgets constrain them.
    """
    x = ca.SX.sym("x", 4)  # q1, q2, u, V
    v = ca.SX.sym("v")  # u' (38)
    z = ca.SX.sym("z", (3 if tangent_free else 2) + (1 if grf else 0))  # theta_b, V(theta_b), [phi], [margin]
    par = ca.SX.sym("par", 23)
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
    path_grf, effort_term, margin_term = [], 0.0, 0.0
    if grf:
        f_min, mu, tau_max, mu_imp, w_margin, w_effort = (par[i] for i in range(17, 23))
        s_margin = z[-1]
        w2 = -2 * V_b / (M_b - delta**2)  # theta_dot_b*^2 on the limit cycle
        g_vec = ca.solve(D, ca.DM([0.0, 1.0]))
        ddq = ca.mtimes(ca.jacobian(g_vec, q), dq) * u + g_vec * v  # sigma'' from the extended VCG
        M = (D[0, 0] / d11_plus) ** 2
        speed2 = (delta**2 * w2 - 2 * V) / M  # theta_dot^2 from the energy of (18)
        _, _, psi1, psi2 = _terms()(q, dq, ddq, p)
        qdd = ddq * speed2 + dq * (psi1 + psi2 * speed2)
        # velocity terms are quadratic in qd = sigma' theta_dot, hence linear in theta_dot^2: no square root
        zero2 = ca.DM.zeros(2)
        force = sym["grf"](q, zero2, qdd, p) + speed2 * (sym["grf"](q, dq, zero2, p) - sym["grf"](q, zero2, zero2, p))
        hip_torque = (ca.mtimes(D, qdd) + speed2 * sym["coriolis"](q, dq, p) + sym["gradP"](q, p))[1]
        path_grf = [
            Constraint("normal-force budget", force[1] - f_min - s_margin, 0.0, np.inf),
            Constraint("friction cone", ca.vertcat(mu * force[1] - force[0], mu * force[1] + force[0]), 0.0, np.inf),
            Constraint("torque budget", ca.vertcat(tau_max - hip_torque, tau_max + hip_torque), 0.0, np.inf),
        ]
        _, impulse = sym["impact"](qm, ep["dsigma_b"], p)  # the cone is homogeneous in theta_dot_b > 0
        scalar.append(Constraint("impact friction cone", ca.vertcat(impulse[1], mu_imp * impulse[1] - impulse[0],
                                                                     mu_imp * impulse[1] + impulse[0]), 0.0, np.inf))
        effort_term = w_effort * hip_torque**2
        margin_term = w_margin * s_margin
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
            *path_grf,
        ],
        scalar=scalar,
        lagrange=w_j1 * ca.norm_2(dq) + effort_term,  # J1: path length
        mayer=w_j2 * delta**2 / M_b - margin_term,  # J2: the eigenvalue
        smoothing=gamma,  # J_reg
    )


@functools.cache
def transcription(relabel: str, tangent_free: bool, nodes: int, degree: int = 3, grf: bool = False) -> Collocation:
    """The built NLP for one problem structure; reused across apertures, robots and margins."""
    # second derivatives of the force and torque expressions cost more than they save: quasi-Newton there
    ipopt = {"ipopt.hessian_approximation": "limited-memory", "ipopt.max_iter": 300} if grf else None
    return Collocation(gait_problem(relabel, tangent_free, grf), intervals=nodes, degree=degree, ipopt=ipopt)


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

    return state, (lambda tau: S(np.asarray(tau) * theta_b, 2))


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
    budgets: Budgets = NO_BUDGETS,
) -> Gait:
    """Steps 1-7 of Section IX: feasibility (Props. 1-2), the OCP, smoothing and re-checks.

    `budgets` bound the hip torque and stance-foot forces on the limit cycle (Section X); the
    default is the paper's problem without them.
    """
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
    w_j1, w_j2 = {"J1": (1.0, 0.0), "J2": (0.0, 1.0)}.get(cost, (0.0, 0.0))
    grf = budgets.active or cost in ("margin", "effort")

    def lim(x):  # 2 % inside the budget, so the smoothed curve still honours it
        return NO_LIMIT if x is None else TIGHTEN * float(x)

    weight = 2 * params.m * params.g
    f_min = -NO_LIMIT if budgets.min_normal is None else float(budgets.min_normal) + (1 - TIGHTEN) * weight
    grf_par = [f_min, lim(budgets.friction), lim(budgets.max_torque), lim(budgets.impact_cone),
               1.0 if cost == "margin" else 0.0, 1e-3 if cost == "effort" else 0.0]
    col = transcription(relabel, tangent_free, nodes, grf=grf)
    attempts, sol = [], None
    for phi0 in starts:
        ep0 = endpoint_data(params, beta, phi0, relabel)
        x_g, v_g = _hermite_guess(params, pr.f_sign, pr.theta_b, pr.q_plus, pr.q_minus, ep0.u_a, ep0.u_b)
        Vb0 = float(x_g(np.array([0.0, 0.5, 1.0]))[-1, 3])
        par = [beta, *params.vector(), pr.f_sign, margins.epsilon, margins.epsilon1, margins.epsilon2,
               margins.clearance, margins.gamma, w_j1, w_j2, phi0, margins.transversality, *grf_par]
        z0 = [pr.theta_b, Vb0] + ([phi0] if tangent_free else []) + ([0.0] if grf else [])
        margin_ub = [np.inf if cost == "margin" else 0.0] if grf else []
        zb = ([0.5 * pr.theta_b, -np.inf] + ([bounds_phi[0]] if tangent_free else []) + ([0.0] if grf else []),
              [2.0 * pr.theta_b, np.inf] + ([bounds_phi[1]] if tangent_free else []) + margin_ub)
        sol = col.solve(par, z0, x_g, v_g, z_bounds=zb)
        attempts.append({"start_deg": _angle_deg(phi0), "status": sol.status, "iterations": sol.iterations,
                         "solve_seconds": sol.solve_seconds})
        if sol.success:
            break
    if not sol.success:
        worst = max(sol.violations.items(), key=lambda kv: kv[1])
        hint = ("relax the budgets (--max-torque, --min-normal, --friction, --impact-cone)"
                if grf and worst[0] in ("normal-force budget", "friction cone", "torque budget", "impact friction cone")
                else "try --tangent auto or another tangent, a smaller --clearance, more --nodes, or a smaller epsilon")
        raise SynthesisError(4, f"IPOPT did not converge ({sol.status}) for beta={beta_deg:g}; binding constraint: "
                                f"{worst[0]} (violated by {worst[1]:.3g}); {hint}.",
                             {"attempts": attempts, "binding": worst[0]})
    phi_opt = float(sol.z[2]) if tangent_free else phi
    gait = _smoothed_gait(params, beta_deg, cost, phi_opt, relabel, pr, sol, margins)
    gait.solver = {
        "status": sol.status, "iterations": sum(a["iterations"] for a in attempts),
        "solve_seconds": sum(a["solve_seconds"] for a in attempts), "attempts": attempts, "nodes": nodes,
        "degree": col.d, "transcription": "legendre collocation", "theta_b_optimizer": float(sol.z[0]),
        "binding": sorted((k for k, m in sol.multipliers.items() if m > 1e-6), key=lambda k: -sol.multipliers[k]),
    }
    gait.limits = budgets.to_dict()
    gait.budgets = budget_report(gait)
    over = budget_violations(gait.budgets, budgets)
    if over:
        raise SynthesisError(4, "the smoothed gait exceeds its budgets: " + "; ".join(over) + ". Try more --nodes.",
                             {"binding": over[0], "after_smoothing": True})
    report = check_gait(gait)
    if not report.passed:
        bad = "; ".join(f"{i.name} = {i.value:.3g} (needs {i.limit})" for i in report.failures())
        raise SynthesisError(4, f"the smoothed gait fails re-checks: {bad}. Try more --nodes.")
    return gait


def budget_violations(measured: dict, budgets: Budgets) -> list[str]:
    """Which budgets a gait's measured limit-cycle demands exceed (empty: all honoured)."""
    out = []
    if budgets.max_torque is not None and measured["tau_peak"] > budgets.max_torque:
        out.append(f"torque budget: peak {measured['tau_peak']:.3g} > {budgets.max_torque:g} N m")
    if budgets.min_normal is not None and measured["grf_min_normal"] < budgets.min_normal:
        out.append(f"normal-force budget: min {measured['grf_min_normal']:.3g} < {budgets.min_normal:g} N")
    if budgets.friction is not None and measured["grf_max_friction_ratio"] > budgets.friction:
        out.append(f"friction cone: |Ft|/Fn {measured['grf_max_friction_ratio']:.3g} > {budgets.friction:g}")
    if budgets.impact_cone is not None and measured["impact_friction_ratio"] > budgets.impact_cone:
        out.append(f"impact friction cone: {measured['impact_friction_ratio']:.3g} > {budgets.impact_cone:g}")
    return out


PIN_FREE_SEARCH = [(b, e) for b in (30.0, 25.0, 35.0, 20.0, 40.0) for e in (0.1, 0.3)]


def synthesize_pin_free(params: Params, friction: float = 0.6, progress=None, **kw) -> Gait:
    """Section X's open question: search aperture and energy margin (the tangent is a decision variable)
    for a walkover with Fn > 0, |Ft| <= mu Fn through the step and the impulse inside the cone."""
    tried = []
    for beta, eps in PIN_FREE_SEARCH:
        if progress:
            progress(f"  trying beta = {beta:g} deg, epsilon = {eps:g} ...")
        try:
            g = synthesize(params, beta, "margin", "auto", margins=Margins(epsilon=eps),
                           budgets=Budgets(min_normal=0.0, friction=friction, impact_cone=friction), **kw)
        except SynthesisError as e:
            tried.append(f"beta={beta:g}, eps={eps:g}: {e}")
            continue
        if g.budgets["grf_min_normal"] > 0 and g.budgets["trailing_foot_lifts"]:
            g.solver["pin_free_search"] = tried + [f"beta={beta:g}, eps={eps:g}: found"]
            return g
        tried.append(f"beta={beta:g}, eps={eps:g}: normal force not positive")
    raise SynthesisError(4, f"no pin-free walkover found for mu = {friction:g}; tried: " + " | ".join(tried),
                         {"tried": tried})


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



def synthesize_within_budgets(params: Params, beta_deg: float, cost: str = "J1", tangent: float | str = "auto",
                              nodes: int = 40, relabel: str = "physical", margins: Margins = Margins(),
                              budgets: Budgets = DEFAULT_BUDGETS, progress=None) -> Gait:
    """synthesize() under budgets, retrying where they bind: a smaller energy margin, then finer nodes.

    The unbudgeted problem is solved first: if it fails, so would every retry, and its error is
    raised at once; if it succeeds, its demands are kept in `solver["unbudgeted"]` for comparison.
    A smaller epsilon in (34) lets the step slow down, which lower torques need (beta = 50 failed at
    epsilon = 1 and solved at 0.3); more nodes keep the smoothed curve inside a budget its spline
    overshot (beta = 20). The gait's own `margins` and `solver` say which attempt succeeded.
    """
    plain = synthesize(params, beta_deg, cost, tangent, nodes, relabel, margins, NO_BUDGETS)
    eased = replace(margins, epsilon=min(margins.epsilon, 0.3))
    first, n = None, 0
    for m in dict.fromkeys([margins, eased]):
        for k in dict.fromkeys([nodes, max(nodes, 60)]):
            n += 1
            try:
                gait = synthesize(params, beta_deg, cost, tangent, k, relabel, m, budgets)
            except SynthesisError as e:
                if e.code != 4:
                    raise
                first = first or e
                if progress:
                    progress(f"  attempt {n} (epsilon {m.epsilon:g}, {k} intervals): {e}")
                if not e.details.get("after_smoothing"):
                    break  # more nodes only help a smoothed curve that overshot its budget
                continue
            gait.solver["unbudgeted"] = {key: plain.budgets[key] for key in ("tau_peak", "grf_min_normal")}
            return gait
    raise SynthesisError(4, f"{first} No retry (epsilon 0.3; 60 intervals) met the budgets {budgets.to_dict()} either; "
                            "pass looser budgets, or --no-budgets for the paper's unconstrained gait.", first.details)

__all__ = ["Margins", "Budgets", "NO_BUDGETS", "DEFAULT_BUDGETS", "SynthesisError", "synthesize", "synthesize_pin_free",
           "synthesize_within_budgets", "budget_violations", "gait_problem", "transcription", "COSTS"]
