"""The gait problem (28)-(36), stated in the OCP language in three formulations with one set of specifications.

`gait_problem`: the extended VCG (38), states q, u and V, control v = u', free theta_b. `graph_problem`:
the commuting coordinates, where every VHC is the graph of q2(theta) and theta_b is known, states q2, q2'
and V, control q2''. `bezier_problem`: Section XI's HZD design, q2 a polynomial of a phase fixed a priori.
All free V(theta_b) and, for an automatic tangent, the tangent angle phi of
t(theta_b). Aperture, robot, margins and cost weights are named parameters, so one built NLP serves
every aperture, robot and margin of the same structure.
"""
from __future__ import annotations

import functools
import os
import threading
from concurrent.futures import Future

import casadi as ca
import numpy as np

from walkover.synthesis import nlp_cache
from walkover.synthesis.ocp import Collocation, Ocp, Spline, TranscribedNlp
from walkover.theory.cycle import demands_expr
from walkover.theory.model import control_field, symbolic
from walkover.theory.reduced import mass_ratio, potential_rate
from walkover.theory.vcg import F_ACR, clearance_floor, coordinate_functions, endpoint_function, endpoints, safe_set

# path constraints at two evenly spaced points inside each span besides its Gauss points: the swing foot's
# clearance leaked between points without them (0.2 mm at beta = 65.5 deg, 10 spans)
SPLINE_EXTRA = 2
# names of the budget parameters, in the order of gait.specs.BUDGET_NAMES, and the two cost weights
GRF_PARAMETERS = ("f_min", "mu", "tau_max", "mu_impact", "w_margin", "w_effort")
# elastic budgets: how far the torque and normal-force budgets may be exceeded (bounded to 0 when they are
# hard), each excess penalized in the cost with this weight per unit of the budget's own scale
ELASTIC_VARIABLES = ("tau_excess", "fn_excess")


def _limit_cycle_demands(D, d11_plus, q, dq, ddq, V, V_b, delta, M_b, p):
    """Hip torque and stance-foot force at a path point of the limit cycle (Section X), as SX."""
    w2 = -2 * V_b / (M_b - delta**2)  # theta_dot_b*^2 on the limit cycle
    speed2 = (delta**2 * w2 - 2 * V) / mass_ratio(D[0, 0], d11_plus)  # theta_dot^2 from the energy of (18)
    tau, force, _, _ = demands_expr(D, q, dq, ddq, speed2, p)
    return tau, force


def _budgets(ocp: Ocp, D, d11_plus, q, dq, ddq, V, V_b, delta, M_b, p, qm, ep) -> tuple:
    """Budget constraints (path and impact) and the margin / effort cost terms."""
    f_min, mu, tau_max, mu_imp, w_margin, w_effort = (ocp.parameter(n) for n in GRF_PARAMETERS)
    s_margin = ocp.variable("margin", lb=0.0)
    tau_excess, fn_excess = (ocp.variable(n, lb=0.0) for n in ELASTIC_VARIABLES)
    w_elastic, tau_scale, fn_scale = ocp.parameter("w_elastic"), ocp.parameter("tau_scale"), ocp.parameter("fn_scale")
    # a cone without a budget is switched off by an offset: a huge mu instead would still force Fn >= 0
    cone_off, impact_off = ocp.parameter("cone_off"), ocp.parameter("impact_cone_off")
    hip_torque, force = _limit_cycle_demands(D, d11_plus, q, dq, ddq, V, V_b, delta, M_b, p)
    # the torque and normal-force budgets hold at the cycle's ends too: at 20 deg (Table I) the torque peaks at
    # theta_b. The cone does not: with its rows there the pin-free search's first try (30 deg, epsilon 0.1) fails
    # and the gait it finds next slips in MuJoCo; the smoothed gait's re-check holds the cone at the ends
    ocp.subject_to("path", "normal-force budget", force[1] - f_min - s_margin + fn_excess, 0.0, np.inf,
                   "N", ends=True)
    ocp.subject_to("path", "friction cone", ca.vertcat(mu * force[1] - force[0], mu * force[1] + force[0]) + cone_off,
                   0.0, np.inf, "N")
    ocp.subject_to("path", "torque budget", ca.vertcat(tau_max + tau_excess - hip_torque, tau_max + tau_excess + hip_torque),
                   0.0, np.inf, "N m", ends=True)
    _, impulse = symbolic()["impact"](qm, ep["dsigma_b"], p)  # the cone is homogeneous in theta_dot_b > 0
    ocp.subject_to("scalar", "impact friction cone", ca.vertcat(impulse[1], mu_imp * impulse[1] - impulse[0] + impact_off,
                                                                 mu_imp * impulse[1] + impulse[0] + impact_off), 0.0, np.inf,
                   "N s per rad/s of theta_dot_b")
    elastic = w_elastic * (tau_excess / tau_scale + fn_excess / fn_scale)
    return w_effort * hip_torque**2, w_margin * s_margin - elastic


def _declared(ocp: Ocp, tangent_free: bool, beta_free: bool) -> dict:
    """The aperture, tangent, robot and margins every formulation of the gait problem names."""
    names = ("f_sign", "epsilon", "epsilon1", "epsilon2", "clearance", "hip_floor", "gamma", "w_j1", "w_j2")
    c = {"beta": ocp.variable("beta_free") if beta_free else ocp.parameter("beta"), "p": ocp.parameter("p", 6)}
    c.update({n: ocp.parameter(n) for n in names})
    phi_fixed, c["kappa"] = ocp.parameter("phi"), ocp.parameter("transversality")
    c["phi"] = ocp.variable("phi_free") if tangent_free else phi_fixed
    return c


def _specifications(ocp: Ocp, c: dict, relabel: str, grf: bool, q, dq, ddq, V, V_b, measure=1.0, phase=None) -> None:
    """(31)-(36), (19) and the costs along a VCG curve given as q, dq = sigma', ddq = sigma'' and V at a path point;
    `measure` is dtheta per unit of the Ocp's own independent variable, which the costs' integrals run over, and
    `phase` theta / theta_b there (default: the Ocp's tau, when its independent variable is theta)."""
    sym, p = symbolic(), c["p"]
    ep = endpoint_function(relabel)(beta=c["beta"], phi=c["phi"], p=p)
    delta = ep["delta"]
    qp, qm = endpoints(c["beta"])
    D = sym["D"](q, p)
    d11_plus = sym["D"](qp, p)[0, 0]
    M_b = mass_ratio(sym["D"](qm, p)[0, 0], d11_plus)  # closed-form M(theta_b) (16a)
    barrier = delta**2 * V_b / (M_b - delta**2)
    # V is in (rad/s)^2: 1/2 M theta_dot^2 + V is conserved and M (16a) is a pure number
    ocp.subject_to("path", "safe set W (36)", safe_set(q), -np.inf, 0.0, "rad")
    ocp.subject_to("path", "swing-foot clearance",
                   sym["swing_foot"](q, p)[1] - clearance_floor(c["clearance"], ocp.tau if phase is None else phase),
                   0.0, np.inf, "m")
    ocp.subject_to("path", "hip floor", sym["hip"](q, p)[1] - c["hip_floor"], 0.0, np.inf, "m")
    ocp.subject_to("path", "stability (34)", barrier + V + c["epsilon"], -np.inf, 0.0, "(rad/s)^2")
    ocp.subject_to("scalar", "stability (34) at the endpoints", ca.vertcat(barrier, barrier + V_b) + c["epsilon"],
                   -np.inf, 0.0, "(rad/s)^2")
    effort_term, margin_term = (_budgets(ocp, D, d11_plus, q, dq, ddq, V, V_b, delta, M_b, p, qm, ep) if grf
                                else (0.0, 0.0))
    # (35) and Proposition 2 with the transversality margin: constant rows when the tangent is fixed (checked
    # before solving, with a message), constraints on phi when it is free
    ocp.subject_to("scalar", "eigenvalue bounds (35)", delta**2 / M_b - ca.vertcat(c["epsilon1"], 1 - c["epsilon2"]),
                   [0, -np.inf], [np.inf, 0], "(a pure number)")
    ocp.subject_to("scalar", "Proposition 2 (23)-(24) with transversality margin",
                   ep["cond"] - ca.vertcat(0, 0, c["kappa"], c["kappa"]), [1e-6, 1e-6, 0, 0], np.inf,
                   "(a pure number)")
    ocp.lagrange = (c["w_j1"] * ca.norm_2(dq) + effort_term) * measure  # J1: path length
    ocp.mayer = c["w_j2"] * delta**2 / M_b - margin_term  # J2: the eigenvalue



def _potential_rate(c: dict, q):
    """dV/dtheta (16b) at q."""
    sym, p = symbolic(), c["p"]
    qp, _ = endpoints(c["beta"])
    return potential_rate(c["f_sign"], sym["gradP"](q, p)[0], sym["D"](q, p)[0, 0], sym["D"](qp, p)[0, 0])


@functools.cache
def gait_problem(relabel: str, tangent_free: bool, grf: bool = False, beta_free: bool = False) -> Ocp:
    """(28)-(36) with the extended VCG (38). With `grf`, budgets on the hip torque and the stance-foot force;
    with `beta_free`, the aperture is a decision variable (its bounds given at solve time)."""
    ocp = Ocp()
    # u in kg m^2: sigma' = f + g u with g = D^-1 B (20); V in (rad/s)^2, as 1/2 M theta_dot^2 + V is conserved
    q, u, V = ocp.state("q", 2, "rad"), ocp.state("u", unit="kg m^2"), ocp.state("V", unit="(rad/s)^2")
    v = ocp.control("v")  # u' (38)
    theta_b = ocp.variable("theta_b")
    V_b = ocp.variable("V_b")  # V(theta_b)
    c = _declared(ocp, tangent_free, beta_free)
    ep = endpoint_function(relabel)(beta=c["beta"], phi=c["phi"], p=c["p"])
    qp, qm = endpoints(c["beta"])
    g_vec = control_field(symbolic()["D"](q, c["p"]))
    dq = c["f_sign"] * ca.DM(F_ACR) + g_vec * u  # VCG (29)
    ddq = ca.mtimes(ca.jacobian(g_vec, q), dq) * u + g_vec * v  # sigma'' from the extended VCG
    ocp.ode, ocp.horizon, ocp.x_initial = ca.vertcat(dq, v, _potential_rate(c, q)), theta_b, ca.vertcat(qp, ep["u_a"], 0.0)
    ocp.subject_to("terminal", "final configuration q- (31)", q - qm, 0.0, 0.0, "rad")
    ocp.subject_to("terminal", "final control u_b (33)", u - ep["u_b"], 0.0, 0.0, "kg m^2")
    ocp.subject_to("terminal", "V(theta_b)", V - V_b, 0.0, 0.0, "(rad/s)^2")
    _specifications(ocp, c, relabel, grf, q, dq, ddq, V, V_b)
    ocp.smoothing = c["gamma"] * ca.sumsqr(ocp.control_rate)  # J_reg: u''^2
    ocp.output("q", q)
    return ocp


@functools.cache
def graph_problem(relabel: str, tangent_free: bool, grf: bool = False, beta_free: bool = False) -> Ocp:
    """The same problem in the commuting coordinates (FIELD-NOTES §1): t = theta, so the stance angle and
    theta_b = t(q-) - t(q+) follow from q2 in closed form, q1 = F(q2) - F(q2+) + q1+ - f_sign theta, and every
    VHC is the graph of one function q2(theta): the dynamics are the chain q2' = w, w' = a, with u = G'(q2) w."""
    ocp = Ocp()
    q2, w, V = ocp.state("q2", unit="rad"), ocp.state("w", unit="rad/rad"), ocp.state("V", unit="(rad/s)^2")
    a = ocp.control("a")  # q2''
    V_b = ocp.variable("V_b")
    c = _declared(ocp, tangent_free, beta_free)
    ep = endpoint_function(relabel)(beta=c["beta"], phi=c["phi"], p=c["p"])
    qp, qm = endpoints(c["beta"])
    F, G = coordinate_functions()["F"], coordinate_functions()["G"]
    F_q, dF, ddF = F(q2, c["p"])
    _, dG, ddG = G(q2, c["p"])
    theta_b = _clock(c, qm) - _clock(c, qp)
    q = ca.vertcat(F_q - F(qp[1], c["p"])[0] + qp[0] - c["f_sign"] * ocp.tau * theta_b, q2)
    dq = ca.vertcat(dF * w - c["f_sign"], w)  # sigma' = f_sign f + g u, exactly
    ddq = ca.vertcat(ddF * w**2 + dF * a, a)
    ocp.ode, ocp.horizon = ca.vertcat(w, a, _potential_rate(c, q)), theta_b
    ocp.x_initial = ca.vertcat(qp[1], ep["u_a"] / G(qp[1], c["p"])[1], 0.0)
    ocp.subject_to("terminal", "final configuration q- (31)", q2 - qm[1], 0.0, 0.0, "rad")
    ocp.subject_to("terminal", "final control u_b (33)", w - ep["u_b"] / G(qm[1], c["p"])[1], 0.0, 0.0, "rad/rad")
    ocp.subject_to("terminal", "V(theta_b)", V - V_b, 0.0, 0.0, "(rad/s)^2")
    _specifications(ocp, c, relabel, grf, q, dq, ddq, V, V_b)
    ddd_g = ca.jacobian(ddG, q2)
    ocp.smoothing = c["gamma"] * (ddd_g * w**3 + 3 * ddG * w * a + dG * ocp.control_rate) ** 2  # J_reg: u''^2
    ocp.output("q", q)
    return ocp


def _clock(c: dict, q):
    """The VCG clock t(q) = f_sign (F(q2) - q1) (commuting coordinates, FIELD-NOTES §1)."""
    return c["f_sign"] * (coordinate_functions()["F"](q[1], c["p"])[0] - q[0])


@functools.cache
def phase_slope() -> ca.Function:
    """dq2/dxi of sigma' = f_sign f + g u at a point q2 with control u, for the phase xi = q1 + k q2 (in graph
    coordinates dq2/dtheta = u / G'(q2) and dq1/dtheta = F'(q2) dq2/dtheta - f_sign): a Bezier design's end
    slopes from the endpoint data of Proposition 2."""
    q2, u, k, f_sign, p = ca.SX.sym("q2"), ca.SX.sym("u"), ca.SX.sym("k"), ca.SX.sym("f_sign"), ca.SX.sym("p", 6)
    dq2 = u / coordinate_functions()["G"](q2, p)[1]
    return ca.Function("phase_slope", [q2, u, k, f_sign, p],
                       [dq2 / ((coordinate_functions()["F"](q2, p)[1] + k) * dq2 - f_sign)])


# Bezier designs (Section XI): the phase xi = q1 + k q2 (k of PHASES), chosen a priori as the HZD literature does
PHASES = {"stance": 0.0, "bisector": 0.5, "swing": 1.0}  # the stance leg's angle, the legs' bisector, the swing leg's
BEZIER_PHASE = "stance"  # the literature's choice for the acrobot: tau(q) the normalized stance-leg (= hip) angle
BEZIER_REPORT = 400  # the polynomial is sampled this finely for the gait file's spline
REGULARITY = 0.25  # (12) as an inequality: the VCG clock advances at no less than this fraction of its mean rate


@functools.cache
def bezier_problem(relabel: str, tangent_free: bool, grf: bool = False, beta_free: bool = False) -> Ocp:
    """The HZD design of Section XI in the same words: the output h0 = q2 tracks h^d(tau), a polynomial in the
    normalized phase tau = (xi - xi+)/(xi- - xi+) of xi = q1 + k q2 (k a named parameter), transcribed as one
    B-spline span, which is a Bezier polynomial whose coefficients are the decision variables. States q2,
    w = dq2/dxi and V; control dq2'/dxi. The VCG clock is t(q) in closed form (commuting coordinates), so
    the curve enters (31)-(36) and the budgets exactly as a VCG solution does; regularity (12), which holds
    by construction there, is an inequality here (constraint (i) of Section XI), and hybrid invariance fixes
    the first two and (with a fixed tangent) the last two coefficients, the literature's relations."""
    ocp = Ocp()
    q2, w, V = ocp.state("q2", unit="rad"), ocp.state("w", unit="rad/rad"), ocp.state("V", unit="(rad/s)^2")
    a = ocp.control("a")
    V_b = ocp.variable("V_b")
    c = _declared(ocp, tangent_free, beta_free)
    k = ocp.parameter("phase_k")
    ep = endpoint_function(relabel)(beta=c["beta"], phi=c["phi"], p=c["p"])
    qp, qm = endpoints(c["beta"])
    xi_p, xi_m = qp[0] + k * qp[1], qm[0] + k * qm[1]
    F = coordinate_functions()["F"]
    q = ca.vertcat(xi_p + ocp.tau * (xi_m - xi_p) - k * q2, q2)
    _, dF, ddF = F(q2, c["p"])
    # t(q) = f_sign (F(q2) - q1) is the VCG clock: its rate along xi, and dq, ddq per theta by the chain rule
    rate = c["f_sign"] * ((dF + k) * w - 1)
    rate_d = c["f_sign"] * (ddF * w**2 + (dF + k) * a)
    dq_xi, ddq_xi = ca.vertcat(1 - k * w, w), ca.vertcat(-k * a, a)
    dq = dq_xi / rate
    ddq = (ddq_xi - dq * rate_d) / rate**2
    ocp.ode, ocp.horizon = ca.vertcat(w, a, _potential_rate(c, q) * rate), xi_m - xi_p

    def slope(qe, u):
        return phase_slope()(qe[1], u, k, c["f_sign"], c["p"])

    ocp.x_initial = ca.vertcat(qp[1], slope(qp, ep["u_a"]), 0.0)
    ocp.subject_to("terminal", "final configuration q- (31)", q2 - qm[1], 0.0, 0.0, "rad")
    ocp.subject_to("terminal", "final control u_b (33)", w - slope(qm, ep["u_b"]), 0.0, 0.0, "rad/rad")
    ocp.subject_to("terminal", "V(theta_b)", V - V_b, 0.0, 0.0, "(rad/s)^2")
    theta_b = _clock(c, qm) - _clock(c, qp)
    ocp.subject_to("path", "regularity (12)", rate * (xi_m - xi_p) / theta_b - REGULARITY, 0.0, np.inf,
                   "rad/rad")
    _specifications(ocp, c, relabel, grf, q, dq, ddq, V, V_b, measure=rate,
                    phase=(_clock(c, q) - _clock(c, qp)) / theta_b)
    ocp.output("q", q)  # no J_reg: a polynomial of low degree is smooth already, and the literature has none
    return ocp


# The paper's problem's eased retries (a smaller epsilon, synthesize_robust) start the collocation's bound multipliers
# and step its constraints' multipliers as IPOPT does by default: those are the hard cases, and there the start at
# 0.1 failed where 1 solved (45 deg at 18.5 deg uphill: epsilon 0.1 converged from 1, and from 0.1 no epsilon did;
# one-off)
EASED_IPOPT = {scheme: (("ipopt.bound_mult_init_val", 1.0), ("ipopt.alpha_for_y", "primal"))
               for scheme in ("legendre", "radau")}

GRF_COSTS = ("margin", "effort")  # costs of the limit cycle's forces: their NLP carries the budgets' rows


def structures(relabel: str, tangent, nodes: int, degree: int, scheme: str, cost: str, budgeted: bool) -> list[tuple]:
    """The NLP structures (arguments of `transcription`) that solving the gait problem builds: without
    budgets, then (`budgeted`) with them."""
    plain = (relabel, tangent == "auto", nodes, degree, cost in GRF_COSTS, scheme, False)
    return [plain] + ([(*plain[:4], True, *plain[5:])] if budgeted else [])


def compile_structures(structures: list[tuple], progress=None, jobs: int | None = None) -> list[dict]:
    """Build these NLP structures (argument tuples of `transcription`) and compile each into the disk cache, so
    that later processes load IPOPT's derivatives instead of deriving them (nlp_cache.compile_libraries)."""
    nlps = [transcription(*structure) for structure in structures]
    report = nlp_cache.compile_libraries(nlps, progress, jobs)
    for row, structure in zip(report, structures):
        row["structure"] = dict(zip(STRUCTURE_FIELDS, structure))
    return report


STRUCTURE_FIELDS = ("relabel", "tangent_free", "nodes", "degree", "grf", "scheme", "beta_free")


def transcription(relabel: str, tangent_free: bool, nodes: int, degree: int = 3, grf: bool = False,
                  scheme: str = "legendre", beta_free: bool = False) -> TranscribedNlp:
    """The built NLP for one problem structure; reused across apertures, robots and margins, and kept on disk.
    Built once per process: a caller asking for a structure that `prefetch` is building waits for it."""
    structure = (relabel, tangent_free, nodes, degree, grf, scheme, beta_free)
    built, mine = _claim(structure)
    if mine:
        _fulfil(built, structure)
    return built.result()


# CasADi builds NLPs with the GIL released; from 3.7 its symbolics are thread-safe, so a second core can
# build one NLP while this thread imports, solves or re-checks (before 3.7 everything stays in one thread)
PARALLEL_BUILDS = ("CASADI_WITH_THREADSAFE_SYMBOLICS" in ca.CasadiMeta.compiler_flags()
                   and "CASADI_WITH_PYTHON_GIL_RELEASE" in getattr(ca.CasadiMeta, "swig_flags", str)())
_built: dict[tuple, Future] = {}
_lock = threading.Lock()


def _claim(structure: tuple) -> tuple[Future, bool]:
    """The structure's future, and whether this caller is the one to build it."""
    with _lock:
        if structure in _built:
            return _built[structure], False
        built = _built[structure] = Future()
        return built, True


def _fulfil(built: Future, structure: tuple) -> None:
    try:
        built.set_result(_transcribe(*structure))
    except BaseException as e:
        with _lock:
            del _built[structure]  # the next caller builds it again and sees its own error
        built.set_exception(e)


def prefetch(*structures: tuple) -> None:
    """Start building these structures (argument tuples of `transcription`) on another thread, in order, where
    CasADi allows it; a no-op otherwise. An error is raised to whoever asks for that structure. The thread is
    not a daemon: the interpreter must not tear CasADi down under a build, so an exit waits for it."""
    if not PARALLEL_BUILDS:
        return

    def build() -> None:
        for structure in structures:
            built, mine = _claim(tuple(structure))
            if mine:
                _fulfil(built, tuple(structure))

    threading.Thread(target=build, name="walkover-nlp-builds").start()


def _after_fork() -> None:
    """A forked child has no building threads: what they were building is built afresh when asked for."""
    global _lock
    _lock = threading.Lock()
    for structure in [k for k, f in _built.items() if not f.done()]:
        del _built[structure]


os.register_at_fork(after_in_child=_after_fork)


def forget_builds() -> None:
    """Drop the NLPs built in this process (benchmarks time a fresh build)."""
    with _lock:
        _built.clear()


def _transcribe(relabel: str, tangent_free: bool, nodes: int, degree: int, grf: bool, scheme: str,
                beta_free: bool) -> TranscribedNlp:
    # in the collocation's many variables, second derivatives of the force and torque expressions cost more
    # than they save: quasi-Newton there; the spline's few variables converge better on the exact Hessian.
    # The quasi-Newton update as extra rows of the factorized system, not as Sherman-Morrison backsolves: about
    # the same iteration counts, 30-50 % less time per solve (one-off, J1 from 20 to 65 deg, the same gaits).
    # Budgets that cannot be met are told by IPOPT's infeasibility heuristics: at 50 deg the budgeted solve at
    # epsilon 1 stopped "infeasible" after 97 iterations in 1.6 s instead of running 150 in 10.4 s, Table I and
    # lc = 0.4 alike, and every gait from 20 to 65 deg came out the same (a one-off script logging every solve)
    ipopt = (("ipopt.hessian_approximation", "limited-memory"), ("ipopt.max_iter", 150),
             ("ipopt.limited_memory_aug_solver", "extended"),
             ("ipopt.expect_infeasible_problem", "yes")) if grf and scheme in ("legendre", "radau") else ()
    if scheme in ("legendre", "radau") and not grf:
        # the paper's problem converged within 123 iterations wherever it converged (J1, 20-70 deg, Table I and
        # lc = 0.4, every retry of synthesize_robust); a solve that has not by 200 is failing, at up to 20 ms an
        # iteration, and the retries' other starts and margins are where the time is better spent. The
        # infeasibility heuristics end some of those failing solves sooner (65 deg, Table I: the first start's
        # epsilon 1 solve stops after 138 iterations; 7.9 s to 5.0 s for synth --no-budgets, 160 deg 16.1 s to
        # 8.1 s), and every gait at 20-65 deg (Table I and lc = 0.4) and 145-160 deg came out the same (one-off).
        # The bound multipliers start at 0.1 instead of 1 (the eased retries excepted, EASED_IPOPT): the cubic
        # start violates (34), and with multipliers of 1 on the 1121 slacks' bounds IPOPT's first steps are short.
        # J1 at 45 deg took 16 iterations instead of 32, 35-60 deg 13-46 instead of 21-75. The constraints'
        # multipliers step by the length that least leaves the dual infeasibility (safeguarded), not by the
        # primal step's: J1 at 45 deg 13 iterations instead of 16, 20-60 deg 13-27 instead of 15-46 (Table I;
        # lc = 0.4 at 20 deg 21 instead of 82), the same optima
        ipopt = (("ipopt.max_iter", 200), ("ipopt.expect_infeasible_problem", "yes"), ("ipopt.bound_mult_init_val", 0.1),
                 ("ipopt.alpha_for_y", "safer-min-dual-infeas"))
    if scheme == "spline" and not grf:
        # the paper's problem on B-splines: the probing barrier update and MUMPS without its matching permutation
        # took J1 at 45 deg from 26 iterations to 17, and the same gaits from 20 to 55 deg
        ipopt = (("ipopt.mumps_permuting_scaling", 0), ("ipopt.mu_oracle", "probing"))
    if scheme == "spline" and grf:
        # where the default budgets fall back to the B-splines (the sliver from 110 deg, lc = 0.4 at 70 deg) no
        # hard budgeted solve converged, the elastic ones took at most 132 iterations, and every row of the
        # coverage benchmark came out as without this cap (benchmarks/coverage.py --trace); the 45 deg budgeted
        # solve takes 33 and the pin-free search's 28
        ipopt = (("ipopt.max_iter", 200),)
    if scheme in ("legendre", "radau"):
        # MUMPS orders the collocation's KKT systems by approximate minimum degree instead of its automatic choice:
        # the same solves to round-off in about 0.7 of the time. Against the automatic ordering, every row of
        # benchmarks/coverage.py --trace (20-70 and 110-170 deg, Table I and lc = 0.4) is the same except lc = 0.4
        # at 65 deg, whose elastic solve stops at its limit either way (nearest gait 427.3 N m against 147.1); the
        # plain collocation's solves took 139.5 s instead of 218.2 s (Table I), the pin-free search 0.36-0.45 s
        # instead of 0.59-0.68 s, and walkover sweep --beta 20:70:5 11.4-12.6 s instead of 14.8-15.1 s (three
        # interleaved runs each)
        ipopt += (("ipopt.mumps_pivot_order", 0),)
    if scheme == "spline":
        ocp, method = graph_problem(relabel, tangent_free, grf, beta_free), Spline(nodes, degree, 3, SPLINE_EXTRA, ipopt)
    elif scheme == "bezier":  # one span of `degree`: quadratures and path constraints on `nodes` Gauss points
        ocp = bezier_problem(relabel, tangent_free, grf, beta_free)
        method = Spline(1, degree, nodes, 6 * nodes, ipopt, BEZIER_REPORT)
    else:
        ocp, method = gait_problem(relabel, tangent_free, grf, beta_free), Collocation(nodes, degree, scheme, ipopt)
    return nlp_cache.build(ocp, method, (scheme, relabel, tangent_free, grf, beta_free))
