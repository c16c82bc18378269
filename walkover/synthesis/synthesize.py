"""Gait synthesis, steps 1-7 of Section IX: feasibility, the solve of `problem.gait_problem`, smoothing.

The optimizer's solution is smoothed per footnote 8 (a clamped spline in the commuting
coordinates) and every specification is re-checked on the smoothed curve.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass, replace

import numpy as np

from walkover.common.values import BadValue, choice, instance, integer, real
from walkover.gait.checks import check_gait
from walkover.gait.gait import Gait
from walkover.gait.specs import (
    BUDGET_DEMANDS,
    DEFAULT_BUDGETS,
    NO_BUDGETS,
    Budgets,
    Margins,
    budget_violations,
    unmet_budgets,
)
from walkover.synthesis import (
    DEFAULT_DEGREE,
    DEFAULT_NODES,
    MAX_BEZIER_NODES,
    MIN_NODES,
    SCHEME,
    TRANSCRIPTIONS,
    check_arguments,
    nlp_cache,
)
from walkover.synthesis.problem import (
    BEZIER_PHASE,
    EASED_IPOPT,
    ELASTIC_VARIABLES,
    GRF_COSTS,
    GRF_PARAMETERS,
    PHASES,
    phase_slope,
    prefetch,
    structures,
    transcription,
)
from walkover.theory.cycle import demands
from walkover.theory.envelope import energy_envelope
from walkover.theory.model import RELABELS
from walkover.theory.params import Params
from walkover.theory.reduced import limit_cycle, virtual_mass, virtual_potential
from walkover.theory.vcg import Coordinates, admissible_tangents, endpoint_data, proposition1, violated_conditions

# scipy (0.7 s to import) is imported where it is used: the command line builds NLPs meanwhile (problem.prefetch)
COSTS = ("J1", "J2", "margin", "effort")
# the NLP's budget constraints and the Budgets field each one enforces (an unset budget is never "binding")
BUDGET_CONSTRAINTS = {"normal-force budget": "min_normal", "friction cone": "friction", "torque budget": "max_torque",
                      "impact friction cone": "impact_cone"}
NO_LIMIT = 1e6  # stands for "no budget" inside the NLP
TIGHTEN = 0.98
FN_MARGIN = 0.15  # of the weight: the normal force's cushion, as the smoothed curve dips ~0.5 N below its nodes
ELASTIC_WEIGHT = 100.0  # per budget's worth of excess: far above any J1 or J2, so the excess goes to its least
# where a smoothed curve missed a check: finer collocation intervals (the paper's problem, with budgets)
# or B-spline spans
RETRY_NODES = {"legendre": (80, 60), "radau": (80, 60), "spline": (24, 24), "bezier": (24, 24)}
N_SAMPLES = 801
# the gait file's samples where a curve smoothed on N_SAMPLES misses a re-check: the B-spline gaits of the sliver
# at 155 and 160 deg pass on 3201 (their smoothed theta_dot_b was off by 0.24-0.66 % on 801)
FINE_SAMPLES = 3201


class SynthesisError(Exception):
    """Synthesis refused or failed; `code` is the CLI exit code (3: no gait exists, 4: no convergence)."""

    def __init__(self, code: int, message: str, details: dict | None = None):
        super().__init__(message)
        self.code, self.details = code, details or {}


@dataclass(frozen=True)
class InitialGuess:
    """Where IPOPT starts: the tangent at theta_b (degrees; None tries the usual starts in turn) and a shape,
    amplitudes a_k (rad of q2) of sin(pi tau) sin(k pi tau), k = 1, 2, ..., added to the default guess's
    shape coordinate; the terms keep its end values and slopes, so its boundary conditions still hold."""

    tangent_deg: float | None = None
    shape: tuple = ()
    # (theta / theta_b, q2) of a curve to start from instead of the cubic, e.g. the energy envelope's path
    # (envelope_start); its ends need not meet the end slopes, IPOPT mends them
    path: tuple = ()

    def bump(self, tau, r: int = 0) -> np.ndarray:
        """The shape term's r-th derivative in tau (r = 0, 1, 2)."""
        tau = np.asarray(tau, float)
        out = np.zeros_like(tau)
        for k, a in enumerate(self.shape, start=1):
            w1, wk = math.pi, k * math.pi
            s1, c1, sk, ck = np.sin(w1 * tau), np.cos(w1 * tau), np.sin(wk * tau), np.cos(wk * tau)
            out += a * (s1 * sk if r == 0 else w1 * c1 * sk + wk * s1 * ck if r == 1 else
                        -(w1**2 + wk**2) * s1 * sk + 2 * w1 * wk * c1 * ck)
        return out


DEFAULT_GUESS = InitialGuess()


def _hermite_guess(params: Params, f_sign: float, theta_b: float, qp, qm, u_a: float, u_b: float, graph: bool = False,
                   guess: InitialGuess = DEFAULT_GUESS):
    """A VCG solution meeting every boundary condition: a cubic s(theta) in commuting coordinates, as the
    states (q, u, V) of (38) and control u', or with `graph` as the states (q2, w = q2', V) that the
    B-splines are fitted to (their controls follow from the splines, so the control guess is u' either way).
    The guess's shape enters s in q2's units (scaled by G' at q+)."""
    from scipy.interpolate import CubicSpline

    c = Coordinates(params, f_sign)
    t0, s0, s1 = c.t(qp)[0], c.s(qp)[0], c.s(qm)[0]
    if guess.path:
        tau_p, q2_p = np.asarray(guess.path, float).T
        spline = CubicSpline(tau_p * theta_b, c.G(q2_p)[0])
    else:
        spline = CubicSpline([0.0, theta_b], [s0, s1], bc_type=((1, u_a), (1, u_b)))
    scale = c.G(qp[1])[1][0]

    def S(th, r=0):
        return spline(th, r) + scale * guess.bump(np.asarray(th) / theta_b, r) / theta_b**r

    def state(tau):
        th = np.asarray(tau) * theta_b
        q = c.q_of_ts(t0 + th, S(th))
        # the potential is a running integral, so each phase enters it once (Radau repeats the nodes)
        ths, first, back = np.unique(th, return_index=True, return_inverse=True)
        V = virtual_potential(params, ths, q[first], f_sign)[back] if len(ths) > 2 else np.zeros_like(th)
        if graph:
            return np.column_stack([q[:, 1], S(th, 1) / c.G(q[:, 1])[1], V])
        return np.column_stack([q, S(th, 1), V])

    return state, (lambda tau: S(np.asarray(tau) * theta_b, 2))


def _bezier_guess(params: Params, pr, ep, k: float, guess: InitialGuess = DEFAULT_GUESS):
    """The Bezier design's start: a cubic Hermite q2(xi) in the phase xi = q1 + k q2 with the end slopes that
    hybrid invariance fixes, plus the guess's shape; states (q2, dq2/dxi, V), control d2q2/dxi2."""
    from scipy.interpolate import CubicSpline

    c = Coordinates(params, pr.f_sign)
    qp, qm = pr.q_plus, pr.q_minus
    xi_p, xi_m = qp[0] + k * qp[1], qm[0] + k * qm[1]
    T = xi_m - xi_p

    def slope(qe, u):  # as bezier_problem states it
        return float(phase_slope()(qe[1], u, k, pr.f_sign, params.vector()))

    H = CubicSpline([0.0, 1.0], [qp[1], qm[1]], bc_type=((1, T * slope(qp, ep.u_a)), (1, T * slope(qm, ep.u_b))))

    def Y(tau, r=0):
        return H(tau, r) + guess.bump(tau, r)

    def state(tau):
        tau = np.asarray(tau, float)
        q2 = Y(tau)
        q = np.column_stack([xi_p + tau * T - k * q2, q2])
        ths, first, back = np.unique(c.t(q) - c.t(qp)[0], return_index=True, return_inverse=True)
        V = virtual_potential(params, ths, q[first], pr.f_sign)[back] if len(ths) > 2 else np.zeros_like(tau)
        return np.column_stack([q2, Y(tau, 1) / T, V])

    return state, (lambda tau: Y(np.asarray(tau, float), 2) / T**2)


def _angle_deg(phi: float) -> float:
    return math.degrees(phi) % 360.0


def _checked_arguments(params, beta_deg, cost, tangent, nodes, relabel, margins, budgets, scheme):
    """The public boundary's argument checks (shared with the command line, which reports them as exit 2)."""
    instance("params", params, Params)
    check_arguments(beta_deg, nodes)
    choice("cost", cost, COSTS)
    if tangent != "auto":
        real("tangent", tangent)
    choice("relabel", relabel, RELABELS)
    choice("scheme", scheme, TRANSCRIPTIONS)
    if scheme == "bezier":
        integer("nodes (a Bezier design's Gauss points)", nodes, low=MIN_NODES, high=MAX_BEZIER_NODES)
    instance("margins", margins, Margins)
    instance("budgets", budgets, Budgets)
    weight = 2 * params.m * params.g * math.cos(params.slope)
    if budgets.min_normal is not None and budgets.min_normal >= weight:
        # over a periodic step the normal force and the landing impulse together carry the weight exactly
        raise BadValue(f"min_normal={budgets.min_normal:g} N is not below the robot's weight {weight:.4g} N: over a "
                       "step the normal force and a landing impulse that pushes carry exactly the weight, so the "
                       "force cannot stay above it; ask for less")


def _feasibility(params, beta_deg, relabel):
    """Propositions 1 and 2 at this aperture, or SynthesisError(3) saying which fails."""
    beta = math.radians(beta_deg)
    pr = proposition1(params, beta)
    if not pr.feasible:
        raise SynthesisError(3, f"no gait exists for beta={beta_deg:g}: {pr.reason}")
    adm = admissible_tangents(params, beta, relabel)
    if adm.empty:
        raise SynthesisError(3, f"no gait exists for beta={beta_deg:g} ({relabel} relabelling): the admissible "
                                "tangent set of Proposition 2, conditions (23)-(24), is empty")
    return pr, adm


# the free tangent's bounds sit this far inside Proposition 2's band; from beta = 64 deg (Table I) the paper's
# gaits press on them (benchmarks/continuation.py --bound-pad measures a narrower pad)
BOUND_PAD_DEG = 2.0


def tangent_band(adm, pad_deg: float = 2.0) -> tuple[float, float]:
    """Proposition 2's widest admissible interval of tangents (rad), `pad_deg` in from each end (a quarter of it
    where it is narrower): the free tangent's starts lie in the band padded by 2 degrees, clear of the
    conditions' boundary, and its bounds are the band padded by BOUND_PAD_DEG."""
    lo, hi = max(adm.intervals, key=lambda ab: ab[1] - ab[0])
    pad = min(math.radians(pad_deg), 0.25 * (hi - lo))
    return (lo + pad, hi - pad) if hi - lo > 1e-9 else (lo, hi)


def free_tangent_starts(adm) -> list[float]:
    """The free tangent's starts (rad): the middle of `tangent_band`, then its quarter points; one where the band
    is a single tangent (Table I at 110 deg), since IPOPT from one start three times fails three times alike."""
    inner = tangent_band(adm)
    return list(dict.fromkeys(inner[0] + f * (inner[1] - inner[0]) for f in (0.5, 0.25, 0.75)))


def _fixed_tangent(params, beta, tangent, relabel, adm, margins):
    """A given tangent must satisfy Proposition 2, the transversality margin and (35) before any solve."""
    phi = math.radians(float(tangent))
    ep = endpoint_data(params, beta, phi, relabel)
    if not ep.admissible:
        bad = violated_conditions(ep.conditions)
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
    return phi


def _parameters(params, beta, pr, margins, cost, phi0, budgets, beta_free=False, from_path=False) -> dict:
    """The gait problem's named parameters for one solve (the aperture is one unless it is free).

    The hip floor row holds margins.hip_floor only `from_path` (IPOPT started from the envelope's path, drawn above
    the floor); from the cubic start, which dips below it in the sliver, it keeps W's own edge, hip >= 0: held at
    5 cm there, IPOPT failed at 135 deg on 12 spans, where it converges in 37 iterations (out of reach, at -1e6 m,
    the row took IPOPT 1 s per iteration at 30 deg for lc = 0.4). check_gait holds every gait to the floor."""
    w_j1, w_j2 = {"J1": (1.0, 0.0), "J2": (0.0, 1.0)}.get(cost, (0.0, 0.0))
    values = {**({} if beta_free else {"beta": beta}), "p": params.vector(), "f_sign": pr.f_sign, "epsilon": margins.epsilon,
              "epsilon1": margins.epsilon1, "epsilon2": margins.epsilon2, "clearance": margins.clearance,
              "hip_floor": margins.hip_floor if from_path else 0.0, "gamma": margins.gamma, "w_j1": w_j1, "w_j2": w_j2,
              "phi": phi0, "transversality": margins.transversality}
    if budgets.active or cost in GRF_COSTS:
        def cone(x):  # no budget: mu 0 and the cone's rows offset out of reach (cone_off below)
            return 0.0 if x is None else TIGHTEN * float(x)

        tau_max, f_min = _nlp_limits(params, budgets)
        values.update(zip(GRF_PARAMETERS, [f_min, cone(budgets.friction), tau_max,
                                           cone(budgets.impact_cone), 1.0 if cost == "margin" else 0.0,
                                           1e-3 if cost == "effort" else 0.0]))
        # elastic budgets: each excess costs ELASTIC_WEIGHT per budget's worth (unused when the excess is held at 0)
        values.update(w_elastic=ELASTIC_WEIGHT, tau_scale=max(float(budgets.max_torque or 1.0), 1e-3),
                      fn_scale=_nlp_weight(params), cone_off=0.0 if budgets.friction is not None else NO_LIMIT,
                      impact_cone_off=0.0 if budgets.impact_cone is not None else NO_LIMIT)
    return values


VIOLATED = 1e-6  # a budget's rows violated beyond this at a failed solve are what binds


def _binding(violations: dict, budgets: Budgets, params, ocp) -> tuple[str, str]:
    """The constraint a failed solve names, and by how much it is violated, in the unit the problem declares.
    A budget violated at the end: the problem without budgets has solutions, so a budget is what binds (the
    one violated most, torque against its own budget, forces against the weight); otherwise the worst row."""
    budget_rows = {k: v for k, v in violations.items()
                   if k in BUDGET_CONSTRAINTS and getattr(budgets, BUDGET_CONSTRAINTS[k]) is not None and v > VIOLATED}
    if budget_rows:
        scale = {"torque budget": abs(budgets.max_torque or 1.0) or 1.0}
        worst = max(budget_rows, key=lambda k: budget_rows[k] / scale.get(k, _nlp_weight(params)))
        return worst, f"{budget_rows[worst]:.3g} {ocp.unit(worst)}"
    worst = max((k for k in violations if k not in BUDGET_CONSTRAINTS), key=violations.get)
    unit = ocp.unit(worst)
    return worst, f"{violations[worst]:.3g}" + (f" {unit}" if unit else "")


def _not_converged(status: str, beta_deg: float, worst: str, amount: str, details: dict) -> SynthesisError:
    """A failed solve's error: IPOPT's status, the binding constraint with its violation, and what to try."""
    hint = ("relax the budgets (--max-torque, --min-normal, --friction, --impact-cone)" if worst in BUDGET_CONSTRAINTS
            else "try --tangent auto or another tangent, a smaller --clearance, more --nodes, or a smaller epsilon")
    return SynthesisError(4, f"IPOPT did not converge ({status}) for beta={beta_deg:g}; binding constraint: {worst} "
                             f"(violated by {amount}); {hint}.", {**details, "binding": worst})


def _names_its_cause(e: SynthesisError) -> bool:
    """A failed budgeted solve whose named row is what failed: a budget row, or a smoothed curve's re-check. Else
    it ended in IPOPT's restoration phase, where the budget rows hold and others give."""
    return e.details.get("binding") in BUDGET_CONSTRAINTS or bool(e.details.get("after_smoothing"))


def _binding_budget(first: SynthesisError, plain: Gait, params, budgets: Budgets, beta_deg: float) -> SynthesisError:
    """A failed budgeted solve that ended with every budget row met (IPOPT's infeasibility heuristics stop in its
    restoration phase, where other rows give) as the budgets binding: the problem without them has a gait. The
    budget named is the one that gait misses by most (`_misses`)."""
    unmet, scaled = unmet_budgets(plain.budgets, budgets), _misses(plain, params, budgets)
    if _names_its_cause(first) or not unmet:
        return first
    key = max(scaled, key=scaled.get)
    miss = unmet[key]
    worst = next(name for name, field in BUDGET_CONSTRAINTS.items() if field == key)
    amount = f"{abs(miss['achieved'] - miss['asked']):.3g}" + (f" {miss['unit']}" if miss["unit"] else "")
    return _not_converged(first.details["attempts"][-1]["status"], beta_deg, worst,
                          f"{amount} on the gait without budgets", first.details)


def _nlp_weight(params) -> float:
    """The weight the NLP's normal-force cushion and elastic scale are measured in (2 m g)."""
    return 2 * params.m * params.g


def _nlp_limits(params, budgets: Budgets) -> tuple[float, float]:
    """The torque bound and normal-force floor the NLP imposes: inside the budgets by a cushion, so the
    smoothed curve still honours them (2 % of the torque, FN_MARGIN of the weight); unbounded if unset."""
    tau_max = NO_LIMIT if budgets.max_torque is None else TIGHTEN * float(budgets.max_torque)
    f_min = -NO_LIMIT if budgets.min_normal is None else float(budgets.min_normal) + FN_MARGIN * _nlp_weight(params)
    return tau_max, f_min


def _warm_guess(sol):
    """A converged solution of a neighbouring problem as the next one's starting point (continuation)."""
    tau, once = np.unique(sol.tau, return_index=True)
    x = sol.x[once]
    mid = (np.arange(len(sol.v)) + 0.5) / len(sol.v)

    def state(t):
        return np.column_stack([np.interp(np.asarray(t, float), tau, x[:, i]) for i in range(x.shape[1])])

    return state, (lambda t: np.interp(np.asarray(t, float), mid, sol.v[:, 0]))


def _solve(nlp, params, beta, pr, margins, cost, budgets, relabel, starts, bounds_phi, grf, progress=None, warm=None,
           warm_only=False, beta_bounds=None, elastic=None, guess: InitialGuess = DEFAULT_GUESS, phase=None,
           limits=None):
    """IPOPT from each starting tangent in turn until one converges (from `warm`, a neighbouring problem's
    solution, first if given); returns (solution, attempts). `phase`: a Bezier design's; `limits`: what ends each
    solve early or how IPOPT starts, as keywords of `TranscribedNlp.solve` (`max_iterations`, `restoration`, `ipopt`)."""
    bezier = "phase_k" in nlp.ocp.names("parameter")
    attempts, sol = [], None
    for phi0 in ([None] if warm is not None else []) + ([] if warm_only else list(starts)):
        if phi0 is None:
            phi0 = warm.z.get("phi_free", starts[0])
            x_g, v_g = _warm_guess(warm)
            start = {k: warm.z[k] for k in ("theta_b", "V_b") if k in warm.z}
        else:
            ep0 = endpoint_data(params, beta, phi0, relabel)
            if bezier:
                x_g, v_g = _bezier_guess(params, pr, ep0, PHASES[phase], guess)
            else:
                x_g, v_g = _hermite_guess(params, pr.f_sign, pr.theta_b, pr.q_plus, pr.q_minus, ep0.u_a, ep0.u_b,
                                          graph="q2" in nlp.ocp.names("state"), guess=guess)
            start = {"V_b": float(x_g(np.array([0.0, 0.5, 1.0]))[-1, -1])}
        bounds = {}
        if "theta_b" in nlp.ocp.names("variable"):  # the collocation of (38) finds theta_b; the graph knows it
            start.setdefault("theta_b", pr.theta_b)
            bounds["theta_b"] = (0.5 * pr.theta_b, 2.0 * pr.theta_b)
        if bounds_phi is not None:
            start["phi_free"], bounds["phi_free"] = phi0, bounds_phi
        if grf:
            start["margin"], bounds["margin"] = 0.0, (0.0, np.inf if cost == "margin" else 0.0)
            for name in ELASTIC_VARIABLES:  # hard budgets hold the excess at 0; elastic ones start where `elastic` says
                start[name], bounds[name] = (elastic[name], (0.0, np.inf)) if elastic else (0.0, (0.0, 0.0))
        if beta_bounds is not None:
            start["beta_free"], bounds["beta_free"] = beta, beta_bounds
        if progress:
            progress(f"  IPOPT from tangent {_angle_deg(phi0):.1f} deg" + (" (warm start)" if not attempts and warm
                                                                          is not None else "") + " ...")
        values = _parameters(params, beta, pr, margins, cost, phi0, budgets, beta_bounds is not None,
                             from_path=bool(guess.path))
        if bezier:
            values["phase_k"] = PHASES[phase]
        sol = nlp.solve(values, start, x_g, v_g, bounds, progress, feasible=ELASTIC_FEASIBLE if elastic else None,
                        **(limits or {}))
        attempts.append({"start_deg": _angle_deg(phi0), "status": sol.status, "iterations": sol.iterations,
                         "solve_seconds": sol.solve_seconds})
        if _usable(sol, elastic):
            break
    return sol, attempts


# an elastic solve's last iterate with every constraint met to this (in each constraint's unit) is a gait
ELASTIC_FEASIBLE = 1e-6


def _usable(sol, elastic) -> bool:
    """A converged solution, or an elastic one IPOPT stopped at its iteration limit with every constraint
    met: every such iterate is a gait (the budgets' excess is a variable), only maybe not the least excess
    (at 60 deg, Table I: 60.3 N m against the unbudgeted gaits' 282 N m and more, where the cost still moved
    by 1e-4 at the 150th iteration). The elastic solve returns its feasible iterate of least cost (`_solve`),
    not its last, since whether the last is feasible is round-off's choice: at 60 deg the 150th iterate is
    feasible under one MUMPS ordering and not under another, where the nearest gait would be the 282 N m one."""
    return sol.success or bool(elastic) and sol.status == "Maximum_Iterations_Exceeded" and max(
        sol.violations.values(), default=np.inf) <= ELASTIC_FEASIBLE


def synthesize(
    params: Params,
    beta_deg: float,
    cost: str = "J1",
    tangent: float | str = "auto",
    nodes: int | None = None,
    relabel: str = "physical",
    margins: Margins = Margins(),
    budgets: Budgets = NO_BUDGETS,
    scheme: str = SCHEME,
    degree: int | None = None,
    phase: str | None = None,
    progress=None,
    guess: InitialGuess = DEFAULT_GUESS,
) -> Gait:
    """Steps 1-7 of Section IX: feasibility (Props. 1-2), the OCP, smoothing and re-checks.

    `budgets` bound the hip torque and stance-foot forces on the limit cycle (Section X); the
    default is the paper's problem without them. `scheme` chooses the transcription: "spline", B-splines
    of the graph formulation (`nodes` spans), or "legendre" / "radau" collocation of the extended VCG (38)
    (`nodes` intervals), or "bezier", the HZD design of Section XI: one Bezier polynomial of `degree` in the
    stance-leg phase (`nodes` Gauss points); None takes DEFAULT_NODES. `degree` is the polynomials' (None:
    DEFAULT_DEGREE). `progress(text)`, if given, hears each stage and IPOPT's progress; `guess` sets IPOPT's start.
    """
    nodes = _resolution(scheme, nodes)
    return _synthesize(params, beta_deg, cost, tangent, nodes, relabel, margins, budgets, scheme, degree, progress,
                       guess=guess, phase=phase)[0]


def _resolution(scheme: str, nodes: int | None) -> int:
    """The intervals or spans asked for, or the transcription's default."""
    return DEFAULT_NODES[choice("scheme", scheme, TRANSCRIPTIONS)] if nodes is None else nodes


def _synthesize(params, beta_deg, cost, tangent, nodes, relabel, margins, budgets, scheme=SCHEME, degree=None,
                progress=None, warm=None, warm_only=False, beta_range=None, elastic=None, guess=DEFAULT_GUESS,
                phase=None, limits=None):
    """synthesize(), also returning the optimizer's solution; `warm` starts IPOPT from a neighbouring solution.
    `beta_range` (degrees): the aperture is a decision variable there, started from `beta_deg`."""
    degree, phase = _degree(scheme, degree), _phase(scheme, phase)
    _checked_arguments(params, beta_deg, cost, tangent, nodes, relabel, margins, budgets, scheme)
    beta = math.radians(beta_deg)
    pr, adm = _feasibility(params, beta_deg, relabel)
    tangent_free = tangent == "auto"
    # the transversality margin cannot exceed what Proposition 2's set offers at this aperture
    both = np.minimum(adm.conditions[2], adm.conditions[3])[adm.admissible]
    margins = replace(margins, transversality=min(margins.transversality, 0.5 * float(both.max())))
    if tangent_free:
        starts, bounds_phi = free_tangent_starts(adm), tangent_band(adm, BOUND_PAD_DEG)
        if guess.tangent_deg is not None:
            starts = [min(max(math.radians(guess.tangent_deg), bounds_phi[0]), bounds_phi[1])]
    else:
        starts, bounds_phi = [_fixed_tangent(params, beta, tangent, relabel, adm, margins)], None
    grf = budgets.active or cost in GRF_COSTS
    if progress:
        progress(f"  the NLP: {_method_text(scheme, nodes, degree, phase)}"
                 + (", budgets " + str({k: v for k, v in budgets.to_dict().items() if v is not None}) if grf else ""))
    beta_bounds = None
    if beta_range is not None:  # the tangent's band moves with beta: Proposition 2's rows in the NLP bound it
        beta_bounds = tuple(math.radians(b) for b in beta_range)
        bounds_phi = (math.radians(90.0), math.radians(270.0)) if bounds_phi is not None else None
    nlp = transcription(relabel, tangent_free, nodes, degree, grf, scheme, beta_bounds is not None)
    sol, attempts = _solve(nlp, params, beta, pr, margins, cost, budgets, relabel, starts, bounds_phi, grf, progress,
                           warm, warm_only, beta_bounds, elastic, guess, phase, limits)
    if not _usable(sol, elastic):
        raise _not_converged(sol.status, beta_deg, *_binding(sol.violations, budgets, params, nlp.ocp),
                             {"attempts": attempts})
    if beta_bounds is not None:
        beta_deg = round(math.degrees(sol.z["beta_free"]), 9)
        pr, _ = _feasibility(params, beta_deg, relabel)
    phi_opt = sol.z["phi_free"] if tangent_free else starts[0]
    try:
        return _finished(params, beta_deg, cost, phi_opt, relabel, pr, sol, margins, attempts, nodes, degree, scheme,
                         phase, elastic, budgets)
    except SynthesisError as e:  # the solve converged and its curve failed a re-check: say what the solve took
        e.details.setdefault("attempts", attempts)
        raise


def _finished(params, beta_deg, cost, phi_opt, relabel, pr, sol, margins, attempts, nodes, degree, scheme, phase,
              elastic, budgets):
    """The converged solution smoothed into a gait, its solve recorded, and re-checked; where the smoothed gait
    misses a re-check, smoothed again on FINE_SAMPLES samples before the miss is reported."""
    try:
        return _finished_on(N_SAMPLES, params, beta_deg, cost, phi_opt, relabel, pr, sol, margins, attempts, nodes,
                            degree, scheme, phase, elastic, budgets)
    except SynthesisError as e:
        if not e.details.get("after_smoothing"):
            raise
        try:
            return _finished_on(FINE_SAMPLES, params, beta_deg, cost, phi_opt, relabel, pr, sol, margins, attempts,
                                nodes, degree, scheme, phase, elastic, budgets)
        except SynthesisError:
            raise e from None


def _finished_on(samples, params, beta_deg, cost, phi_opt, relabel, pr, sol, margins, attempts, nodes, degree, scheme,
                 phase, elastic, budgets):
    gait = _smoothed_gait(params, beta_deg, cost, phi_opt, relabel, pr, sol, margins, samples)
    gait.solver = {
        "status": sol.status, "iterations": sum(a["iterations"] for a in attempts),
        "solve_seconds": sum(a["solve_seconds"] for a in attempts), "attempts": attempts, "nodes": nodes,
        "degree": degree, "theta_b_optimizer": sol.z.get("theta_b", pr.theta_b),
        "transcription": {"spline": "B-splines of the graph formulation", "bezier": "one Bezier polynomial"}.get(
            scheme, f"{scheme} collocation"),
        "method": _method_text(scheme, nodes, degree, phase), "scheme": scheme,
        **({"phase": phase} if phase else {}),
        "objective": sol.cost,
        "binding": sorted((k for k, m in sol.multipliers.items() if m > 1e-6), key=lambda k: -sol.multipliers[k]),
        "samples": samples,
    }
    gait.name += _method_tag(gait)
    if elastic:  # a nearest gait claims no budget (its file names none); `unmet_budgets` says how far it is
        gait.solver["excess"] = {k: sol.z[k] for k in ELASTIC_VARIABLES}
        if not sol.success:
            kept = "" if sol.best_iteration is None else f", its feasible iterate of least cost (iteration {sol.best_iteration})"
            gait.solver["elastic_stop"] = (f"the elastic solve stopped at IPOPT's iteration limit ({sol.iterations} "
                                           f"iterations){kept} with every constraint met to {ELASTIC_FEASIBLE:g}: the "
                                           "least excess reached by then, not proven the least")
        return _rechecked(gait, NO_BUDGETS), sol
    return _rechecked(gait, budgets), sol


def _degree(scheme: str, degree: int | None) -> int:
    """The polynomials' degree asked for, or the transcription's default; a Bezier curve's within reason."""
    degree = DEFAULT_DEGREE[choice("scheme", scheme, TRANSCRIPTIONS)] if degree is None else degree
    if scheme == "bezier":
        return integer("Bezier degree", degree, low=3, high=12)
    return integer("degree", degree, low=1 if scheme in ("legendre", "radau") else 2, high=9)


def _phase(scheme: str, phase: str | None) -> str | None:
    """A Bezier design's phase variable (default: the literature's stance-leg angle); the VCG's is its own."""
    if scheme != "bezier":
        if phase is not None:
            raise BadValue(f"phase={phase!r} is a Bezier design's phase variable; the VCG finds its own (use "
                           "scheme='bezier')")
        return None
    return choice("phase", BEZIER_PHASE if phase is None else phase, tuple(PHASES))


def _method_text(scheme: str, nodes: int, degree: int, phase: str | None = None) -> str:
    """How the curve was represented, for messages and the gait file."""
    if scheme == "bezier":
        return (f"one Bezier polynomial of degree {degree} in the {phase} phase q1 + {PHASES[phase]:g} q2 (Section XI), "
                f"constraints on {nodes} Gauss points")
    if scheme == "spline":
        return f"{nodes} B-spline spans of degree {degree} (the graph formulation)"
    return f"{nodes} intervals of {scheme} collocation, degree {degree}"


def _method_tag(gait: Gait) -> str:
    """A Bezier design's name says so, so it never takes a VCG gait's default file name."""
    if gait.solver.get("scheme") != "bezier":
        return ""
    phase = gait.solver["phase"]
    return f"-bezier{gait.solver['degree']}" + ("" if phase == BEZIER_PHASE else f"-{phase}")


def _budget_suffix(budgets: Budgets) -> str:
    """The budgets in the gait's name, so a budgeted and a plain gait never share default file names."""
    tags = {"max_torque": "tau", "min_normal": "fn", "friction": "mu", "impact_cone": "cone"}
    return "".join(f"-{tags[k]}{v:g}" for k, v in budgets.to_dict().items() if v is not None)


def _rechecked(gait: Gait, budgets: Budgets) -> Gait:
    """The smoothed gait's budgets and G.A-G.C, measured again; SynthesisError(4) if they fail."""
    gait.limits = budgets.to_dict()
    gait.name += _budget_suffix(budgets)
    if not math.isfinite(gait.theta_dot_b):  # the solver's curve met (19), the smoothed one does not: no cycle
        raise SynthesisError(4, "the smoothed gait has no limit cycle: conditions (19) fail on its curve. Try more "
                             "--nodes.", {"after_smoothing": True})
    gait.budgets = demands(gait)
    over = budget_violations(gait.budgets, budgets)
    if over:
        raise SynthesisError(4, "the smoothed gait exceeds its budgets: " + "; ".join(over) + ". Try more --nodes.",
                             {"binding": over[0], "after_smoothing": True})
    report = check_gait(gait)
    if not report.passed:
        bad = "; ".join(f"{i.name} = {i.value:.3g} (needs {i.limit})" for i in report.failures())
        raise SynthesisError(4, f"the smoothed gait fails re-checks: {bad}. Try more --nodes.", {"after_smoothing": True})
    return gait


PIN_FREE_SEARCH = [(b, e) for b in (30.0, 25.0, 35.0, 20.0, 40.0) for e in (0.1, 0.3)]


def synthesize_pin_free(params: Params, friction: float = 0.6, progress=None, **kw) -> Gait:
    """Section X's open question: search aperture and energy margin (the tangent is a decision variable)
    for a walkover with Fn > 0, |Ft| <= mu Fn through the step and the impulse inside the cone."""
    instance("params", params, Params)
    friction = real("friction", friction, low=0.0)
    tried = []
    for beta, eps in PIN_FREE_SEARCH:
        if progress:
            progress(f"  trying beta = {beta:g} deg, epsilon = {eps:g} ...")
        try:
            g = synthesize(params, beta, "margin", "auto", margins=Margins(epsilon=eps),
                           budgets=Budgets(min_normal=0.0, friction=friction, impact_cone=friction), progress=progress,
                           **kw)
        except SynthesisError as e:
            tried.append(f"beta={beta:g}, eps={eps:g}: {e}")
            continue
        if g.budgets["grf_min_normal"] > 0 and g.budgets["trailing_foot_lifts"]:
            g.solver["pin_free_search"] = tried + [f"beta={beta:g}, eps={eps:g}: found"]
            return g
        tried.append(f"beta={beta:g}, eps={eps:g}: normal force not positive")
    raise SynthesisError(4, f"no pin-free walkover found for mu = {friction:g}; tried: " + " | ".join(tried),
                         {"tried": tried})


def _smoothed_gait(params, beta_deg, cost, phi, relabel, pr, sol, margins, samples: int | None = None) -> Gait:
    """Footnote 8: clamped spline through the solution's points, reparametrized by the exact clock t."""
    beta = math.radians(beta_deg)
    ep = endpoint_data(params, beta, phi, relabel)
    c = Coordinates(params, pr.f_sign)
    q = sol.outputs["q"]  # each formulation states its configuration
    t = c.t(q) - c.t(pr.q_plus)[0]
    # the ends are the exact q+ and q-; between them each abscissa once (Radau's last collocation point is
    # the next node), strictly inside (0, theta_b)
    once = np.r_[np.abs(np.diff(t)) > 1e-12 * pr.theta_b, True]
    inner = once & (t > 1e-9 * pr.theta_b) & (t < (1 - 1e-9) * pr.theta_b)
    t = np.r_[0.0, t[inner], pr.theta_b]
    s = np.r_[c.s(pr.q_plus)[0], c.s(q[inner]), c.s(pr.q_minus)[0]]
    if np.any(np.diff(t) <= 0):
        raise SynthesisError(4, f"the optimizer's curve for beta={beta_deg:g} runs backwards in the VCG clock t between "
                                "solution points, so it cannot be smoothed; try more --nodes or a larger --epsilon",
                             {"after_smoothing": True})
    from scipy.interpolate import CubicSpline

    S = CubicSpline(t, s, bc_type=((1, ep.u_a), (1, ep.u_b)))
    theta = np.linspace(0.0, pr.theta_b, samples or N_SAMPLES)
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
    gait.name = _gait_name(params, beta_deg, cost, relabel)
    return gait


def _gait_name(params, beta_deg, cost, relabel) -> str:
    """The problem in a gait's name (budgets are appended), which is also its default file name."""
    return (f"beta{beta_deg:g}-{cost}" + (f"-slope{params.slope_deg:g}" if params.slope_deg else "")
            + ("-paper-relabel" if relabel == "paper" else ""))



EASED_EPSILONS = (0.3, 0.1)  # (34)'s energy margin where 1.0 cannot be met (beta = 65 solves at 0.1)


def _margin_ladder(margins: Margins, ease: bool) -> list[Margins]:
    return [margins] + ([replace(margins, epsilon=e) for e in EASED_EPSILONS if e < margins.epsilon] if ease else [])


def synthesize_robust(params: Params, beta_deg: float, cost: str = "J1", tangent: float | str = "auto",
                      nodes: int | None = None, relabel: str = "physical", margins: Margins = Margins(),
                      ease: bool = True, progress=None, scheme: str = SCHEME, degree: int | None = None,
                      phase: str | None = None, fallback: str | None = None):
    """The paper's problem (no budgets) with retries: a smaller energy margin epsilon of (34) where the
    asked one cannot be met (if `ease`), finer nodes where the smoothed curve misses a re-check, and, if
    every try fails and `fallback` names another transcription, the same tries on that one (at its own
    default resolution; `solver["fallback"]` says so). Returns (gait, solution); the gait's `margins` say
    which epsilon it was solved with, its `solver["scheme"]` which transcription."""
    nodes = _resolution(scheme, nodes)
    finer = max(nodes, RETRY_NODES[scheme][0])
    ladder, gait = _margin_ladder(margins, ease), None
    _no_vhc_can(params, beta_deg, margins, relabel)  # where the energy envelope rules every gait out, solve nothing
    try:
        gait, sol, m = _first_success(params, beta_deg, cost, tangent, relabel, NO_BUDGETS, [(margins, [nodes, finer])],
                                      progress, scheme=scheme, degree=degree, phase=phase)
    except SynthesisError as e:
        if e.code != 4:
            raise
        first = e
    if gait is None:  # the eased margins, less those no VHC can meet here
        eased = [x for x in ladder[1:] if x.epsilon <= _largest_epsilon(params, beta_deg, margins, relabel)]
        skipped = [x for x in ladder[1:] if x not in eased]
        if skipped and progress:
            progress(f"  epsilon {', '.join(f'{x.epsilon:g}' for x in skipped)} skipped: the energy envelope allows "
                     f"about {_envelope(params, beta_deg, margins, relabel)[0]:.3g} here")
        try:
            if eased:
                gait, sol, m = _first_success(params, beta_deg, cost, tangent, relabel, NO_BUDGETS,
                                              [(x, [nodes, finer]) for x in eased], progress, scheme=scheme,
                                              degree=degree, phase=phase, limits={"ipopt": EASED_IPOPT.get(scheme, ())})
        except SynthesisError as e:
            if e.code != 4:
                raise
    from_envelope = []
    if gait is None and scheme == ENVELOPE_SCHEME:
        gait, sol, m, from_envelope = _from_envelope(params, beta_deg, cost, tangent, relabel, [margins, *eased],
                                                     progress, degree, phase)
    if gait is None:
        tried = ", ".join(f"{x.epsilon:g}" for x in [margins, *eased])
        beyond = f"; not {', '.join(f'{x.epsilon:g}' for x in skipped)}, beyond the energy envelope" if skipped else ""
        also = (f"; and epsilon {', '.join(f'{x.epsilon:g}' for x in from_envelope)} from the energy envelope's path on "
                f"{', '.join(map(str, ENVELOPE_SPANS[:-1]))} and {ENVELOPE_SPANS[-1]} spans" if from_envelope else "")
        failure = SynthesisError(4, f"{first} (tried epsilon {tried}{beyond}; {nodes} and {finer} {_unit(scheme)}"
                                    f"{also})", first.details)
        if fallback is None or fallback == scheme:  # the last try: say how far (34) can be met at all
            raise SynthesisError(4, f"{failure}{_envelope_note(params, beta_deg, margins, relabel)}",
                                 first.details) from None
        return _on_fallback(failure, params, beta_deg, cost, tangent, relabel, margins, ease, progress, scheme,
                            fallback, phase)
    if m is not margins:
        gait.solver["eased"] = f"epsilon {margins.epsilon:g} of (34) could not be met; solved with {m.epsilon:g}"
        if progress:
            progress(f"  note: {gait.solver['eased']}")
    return gait, sol


def _from_envelope(params, beta_deg, cost, tangent, relabel, ladder, progress, degree, phase):
    """synthesize_robust's last try: each margin of `ladder` the envelope allows, from the envelope's path
    (envelope_start) on ENVELOPE_SPANS B-spline spans. (gait, solution, margins, margins tried); the first
    three are None where every try failed."""
    allowed = [m for m in ladder if m.epsilon <= _largest_epsilon(params, beta_deg, m, relabel)]
    if not allowed:
        return None, None, None, []
    if progress:
        progress("  from the energy envelope's path (walkover.theory.envelope) instead of the cubic start:")
    guess = envelope_start(params, beta_deg, allowed[0].clearance, relabel, allowed[0].hip_floor)
    for m in allowed:
        for spans in ENVELOPE_SPANS:
            if progress:
                progress(f"  epsilon {m.epsilon:g}, {spans} spans, from the envelope's path:")
            try:
                gait, sol = _synthesize(params, beta_deg, cost, tangent, spans, relabel, m, NO_BUDGETS,
                                        ENVELOPE_SCHEME, degree, progress=progress, guess=guess, phase=phase)
            except SynthesisError as e:
                if e.code != 4:
                    raise
                if progress:
                    progress(f"  epsilon {m.epsilon:g}, {spans} spans, from the envelope's path: {e}")
                if not e.details.get("after_smoothing"):
                    break  # more spans only help a smoothed curve that missed a check
                continue
            gait.solver["start"] = "the energy envelope's path (walkover.theory.envelope), smoothed"
            return gait, sol, m, allowed
    return None, None, None, allowed


ENVELOPE_SCHEME = "spline"  # the envelope's path is a graph q2(theta), the B-splines' own coordinates
ENVELOPE_GRID = {"n_theta": 201, "n_q2": 2001}  # 0.25 s; the bound it gives is within 0.03 of a 4x finer grid's
ENVELOPE_SLACK = 0.05  # an eased epsilon this far beyond the coarse bound is still tried
ENVELOPE_SMOOTHING = 0.0075  # of theta_b: the Gaussian's width that rounds the envelope path's sweeps off
# B-spline spans for the envelope's start (24 converge to curves that miss the clearance), then twice as many
# while the smoothed curve misses a re-check (Table I's sliver: 120 deg passes on 72, 115 deg only on 144)
ENVELOPE_SPANS = (36, 72, 144)


@functools.lru_cache(maxsize=64)
def _envelope(params, beta_deg, margins, relabel) -> tuple[float | None, str]:
    """The energy envelope's largest epsilon of (34) here for the margins' clearance and hip floor (theory.envelope,
    coarse grid), or None and why there is none. Kept in the cache folder (nlp_cache), as every synth asks."""
    key = (repr(params), float(beta_deg), margins.clearance, relabel, margins.hip_floor, ENVELOPE_GRID)
    path = nlp_cache.entry_path(key, "envelope", ".json")
    saved = nlp_cache.load_json(path)
    if isinstance(saved, list) and len(saved) == 2:
        return (None if saved[0] is None else float(saved[0])), str(saved[1])
    env, why = _envelope_here(params, beta_deg, margins.clearance, relabel, margins.hip_floor)
    bound = None if env is None else env.max_epsilon
    nlp_cache.save_json(path, [bound, why])
    return bound, why


@functools.lru_cache(maxsize=64)
def _envelope_here(params, beta_deg, clearance, relabel, hip_floor):
    """(the EnergyEnvelope on the coarse grid, "") or (None, why there is none)."""
    try:
        return energy_envelope(params, math.radians(beta_deg), clearance, relabel, hip_floor=hip_floor,
                               **ENVELOPE_GRID), ""
    except ValueError as e:
        return None, str(e)


def envelope_start(params: Params, beta_deg: float, clearance: float = 0.05, relabel: str = "physical",
                   hip_floor: float = Margins().hip_floor) -> InitialGuess:
    """IPOPT's start along the path of least V (theory.envelope) smoothed by a Gaussian: where the energy margin
    (34) leaves little room, curves near it are the ones that can meet (34), and the cubic start lies far
    from them (beta = 70 deg with lc = 0.4). Raises SynthesisError(3) where the envelope has no path."""
    from scipy.ndimage import gaussian_filter1d

    env, why = _envelope_here(params, beta_deg, clearance, relabel, hip_floor)
    if env is None:
        raise SynthesisError(3, f"no VHC exists here: {why} (the energy envelope, walkover.theory.envelope)")
    tau = env.theta / env.theta[-1]
    q2 = gaussian_filter1d(env.q2, ENVELOPE_SMOOTHING * (len(tau) - 1), mode="nearest")
    return InitialGuess(tangent_deg=math.degrees(env.tangent), path=tuple(zip(tau.tolist(), q2.tolist())))


def _largest_epsilon(params, beta_deg, margins, relabel) -> float:
    """The largest epsilon worth trying here: the envelope's bound and its slack (infinite where it has none)."""
    bound, _ = _envelope(params, beta_deg, margins, relabel)
    return math.inf if bound is None else bound + ENVELOPE_SLACK


def _no_vhc_can(params, beta_deg, margins, relabel) -> None:
    """Raise SynthesisError(3) where the energy envelope shows that no VHC keeps (34) with any epsilon > 0 inside W,
    above the clearance and the hip floor (its coarse bound below -ENVELOPE_SLACK, within which the 4x finer grid's
    has stayed), or that no such curve joins q+ to q- at all."""
    bound, why = _envelope(params, beta_deg, margins, relabel)
    floor = (f" and the hip {margins.hip_floor:g} m above the ground (--hip-floor 0 is the paper's W, which lets the "
             "stance leg lie on the ground)") if margins.hip_floor > 0 else ""
    if bound is None and why.startswith("no "):
        raise SynthesisError(3, f"no gait exists at beta = {beta_deg:g} deg inside W, above the clearance{floor}: {why}")
    if bound is not None and bound + ENVELOPE_SLACK <= 0:
        raise SynthesisError(3, f"no gait exists at beta = {beta_deg:g} deg: no VHC meets (34) with any epsilon > 0 "
                                f"inside W, above the clearance{floor}; the energy envelope (walkover.theory.envelope) "
                                f"bounds epsilon by {bound:.3g}")


def _envelope_note(params, beta_deg, margins, relabel) -> str:
    """What the energy envelope (theory.envelope) says about the margin epsilon any VHC can meet here."""
    bound, why = _envelope(params, beta_deg, margins, relabel)
    if bound is None:
        return f"; the energy envelope: {why}"
    if bound <= 0:
        return (f"; no VHC at this aperture meets (19b) at all: the energy envelope (walkover.theory.envelope) "
                f"leaves its left side at least {-bound:.3g} above 0")
    return (f"; no VHC at this aperture meets (34) with epsilon above about {bound:.3g} "
            "(the energy envelope, walkover.theory.envelope)")


def _on_fallback(failure, params, beta_deg, cost, tangent, relabel, margins, ease, progress, scheme, fallback, phase):
    """synthesize_robust's tries again on the fallback transcription, after `failure` on `scheme`."""
    if progress:
        progress(f"  no gait on {scheme} collocation; the same problem on "
                 f"{_method_text(fallback, _resolution(fallback, None), _degree(fallback, None))}:")
    try:
        gait, sol = synthesize_robust(params, beta_deg, cost, tangent, None, relabel, margins, ease, progress, fallback,
                                      None, phase)
    except SynthesisError as second:
        if second.code != 4:
            raise
        raise SynthesisError(4, f"{failure}; on {fallback} too: {second}", second.details) from None
    gait.solver["fallback"] = (f"{scheme} collocation found no gait ({str(failure).split(';')[0]}); "
                               f"solved on {gait.solver['method']}")
    if progress:
        progress(f"  note: {gait.solver['fallback']}")
    return gait, sol


def _unit(scheme: str) -> str:
    return {"spline": "spans", "bezier": "Gauss points"}.get(scheme, "intervals")


def _first_success(params, beta_deg, cost, tangent, relabel, budgets, tries, progress, warm=None, scheme=SCHEME,
                   degree=None, phase=None, limits=None):
    """Solve at each (margins, interval counts) in turn until one succeeds; returns (gait, solution, margins)
    or raises the first failure. More intervals are tried only where a smoothed curve missed a check.
    `warm`: start every solve from this neighbouring solution alone; `limits`: keywords of each solve (`_solve`)."""
    first = None
    for m, counts in tries:
        for k in dict.fromkeys(counts):
            if progress:
                progress(f"  epsilon {m.epsilon:g}, {k} {_unit(scheme)}" + (", with budgets:" if budgets.active else ":"))
            try:
                gait, sol = _synthesize(params, beta_deg, cost, tangent, k, relabel, m, budgets, scheme, degree,
                                        progress=progress, warm=warm, warm_only=warm is not None, phase=phase,
                                        limits=limits)
            except SynthesisError as e:
                if e.code != 4:
                    raise
                first = first or e
                if progress:
                    progress(f"  epsilon {m.epsilon:g}, {k} {_unit(scheme)}: {_try_failed(e, budgets)}")
                if not e.details.get("after_smoothing"):
                    break  # more intervals only help a smoothed curve that missed a check or a budget
                continue
            return gait, sol, m
    raise first


def _try_failed(e: SynthesisError, budgets: Budgets) -> str:
    """A failed try as its progress line says it. Where budgets are asked for and a solve ends unconverged with
    no budget row violated, the row it names is not what binds (IPOPT's restoration phase holds the budgets and
    gives elsewhere, as `_binding_budget` says), so the line gives IPOPT's status instead of that row's advice."""
    attempts = e.details.get("attempts")
    if not budgets.active or not attempts or _names_its_cause(e):
        return str(e)
    last = attempts[-1]
    return f"IPOPT found no gait within the budgets ({last['status']} after {last['iterations']} iterations)"


def synthesize_within_budgets(params: Params, beta_deg: float, cost: str = "J1", tangent: float | str = "auto",
                              nodes: int | None = None, relabel: str = "physical", margins: Margins = Margins(),
                              budgets: Budgets = DEFAULT_BUDGETS, progress=None, hard: bool = True,
                              ease: bool = False, scheme: str = SCHEME, degree: int | None = None,
                              phase: str | None = None, fallback: str | None = None, limits: dict | None = None) -> Gait:
    """The gait problem under budgets, retrying where they bind: a smaller energy margin, then finer nodes.

    The unbudgeted problem is solved first: if it fails, so would every retry, and its error is
    raised at once; if it succeeds, its demands are kept in `solver["unbudgeted"]`. A smaller epsilon
    in (34) lets the step slow down, which lower torques need (beta = 50 failed at epsilon = 1 and
    solved at 0.3); more nodes keep the smoothed curve inside a budget its spline overshot (beta = 20).
    `hard`: budgets no retry meets raise SynthesisError(4) naming the binding constraint. Otherwise
    the nearest gait is returned (`_nearest`: the budgets made elastic), with `solver["budgets_met"]
    = False` and, per budget not met, what was asked and what was achieved. `fallback`: the transcription to
    solve the unbudgeted problem on where `scheme` finds no gait; the budgets are then met on it too. `limits`:
    keywords of each hard budgeted solve (`_solve`), say a longer iteration budget.
    """
    if progress:
        progress("  first without budgets, for comparison:")
    nodes = _resolution(scheme, nodes)
    # the budgeted NLP is built on the other core while the unbudgeted problem is solved
    prefetch(*structures(relabel, tangent, nodes, _degree(scheme, degree), scheme, cost, True)[1:])
    plain, plain_sol = synthesize_robust(params, beta_deg, cost, tangent, nodes, relabel, margins, ease, progress,
                                         scheme, degree, phase, fallback)
    if plain.solver["scheme"] != scheme:  # solved on the fallback: the budgeted solves start from its solution
        scheme, nodes, degree = plain.solver["scheme"], _resolution(plain.solver["scheme"], None), None
    finer = max(nodes, RETRY_NODES[scheme][1])
    needed = {key: plain.budgets[key] for key in ("tau_peak", "grf_min_normal")}
    eased = replace(margins, epsilon=min(plain.margins["epsilon"], 0.3))
    # budgets that may be missed are retried at the eased epsilon by the elastic solve alone: its least excess is
    # zero where the hard retry would succeed, and where that retry fails (150 iterations) it is the nearest gait
    tries = [(m, [nodes, finer]) for m in dict.fromkeys([replace(margins, epsilon=plain.margins["epsilon"])]
                                                         + ([eased] if hard else []))]
    try:
        # from the unbudgeted solution only: it converges wherever the Hermite starts did, in half the time
        gait, _, _ = _first_success(params, beta_deg, cost, tangent, relabel, budgets, tries, progress, warm=plain_sol,
                                    scheme=scheme, degree=degree, phase=phase,
                                    limits=limits if hard else HARD_BEFORE_ELASTIC.get(scheme))
        gait.solver.update(unbudgeted=needed, budgets_met=True, **_fallback_note(plain))
        return gait
    except SynthesisError as e:
        first = _binding_budget(e, plain, params, budgets, beta_deg)
    if hard:
        raise SynthesisError(4, f"{first} No retry (epsilon 0.3; {finer} {_unit(scheme)}) met the budgets "
                                f"{_budgets_text(budgets)} "
                                "either; pass looser budgets, or --no-budgets for the paper's unconstrained gait.",
                             first.details)
    best = _nearest(params, beta_deg, cost, tangent, nodes, relabel, eased, budgets, plain, plain_sol, progress, scheme,
                    degree, phase)
    met = _met_by_elastic(best, plain, budgets)
    if met is not None:
        met.solver.update(unbudgeted=needed, budgets_met=True, **_fallback_note(plain))
        if progress:
            progress(f"  the elastic solve met every budget at epsilon {eased.epsilon:g}")
        return met
    if ease and (best is plain or "elastic_stop" in best.solver):  # not proven least: the nearest of those found
        best = _nearer(_nearer(best, plain, params, budgets), _slowest(
            params, beta_deg, cost, tangent, nodes, relabel, margins, plain, plain_sol, progress, scheme, degree,
            phase), params, budgets)
    best.solver.update(unbudgeted=needed, budgets_met=False, unmet_budgets=unmet_budgets(best.budgets, budgets),
                       **_fallback_note(plain))
    # never a plain name
    best.name = _gait_name(params, beta_deg, cost, relabel) + _method_tag(best) + "-nearest" + _budget_suffix(budgets)
    if progress:
        progress("  the budgets cannot all be met; the nearest gait reached: "
                 + "; ".join(describe_unmet(best.solver["unmet_budgets"])))
    return best


# what ends the hard budgeted solve early where the elastic solve follows it (the default budgets); the elastic
# solve starts from the unbudgeted solution, not from this one, and its least excess is zero wherever the hard
# solve succeeds, so past these it finds the gait.
# - Its own iteration limit, below the NLP's that the elastic solve shares (150 on the collocation, 200 on the
#   B-splines). Converged hard solves took at most 73 and 90 iterations on the collocation (benchmarks/coverage.py
#   --trace, 20-70 and 110-170 deg, Table I and lc = 0.4; 80 and 92 under MUMPS's minimum-degree ordering) and 33
#   and 47 on the B-splines (benchmarks/sweep_points.py --transcription spline --trace, 20-70 deg, both robots).
# - On the collocation, IPOPT's restoration phase: of the sweep's hard solves at 20-65 deg, Table I and lc = 0.4
#   (benchmarks/restoration.py, from IPOPT's own log), none of the 12 that converged entered it, and each of the 8
#   that failed entered it after 18-42 iterations and stayed until stopped (59-83 iterations). The paper's problem
#   keeps the phase: some of its converged solves pass through it (--plain, 120-140 deg)
HARD_BEFORE_ELASTIC = {"legendre": {"max_iterations": 100, "restoration": False}, "spline": {"max_iterations": 60}}

# the elastic solve's start: each excess this fraction (of the torque, of 2 m g) beyond what the unbudgeted gait
# needs. One start: a second from 5 % changed no row of the coverage benchmark (J1, 20-70 and 110-170 deg, Table
# I and lc = 0.4, the default budgets) and cost a 150-iteration solve wherever the first failed (65 deg: 1.4 s)
ELASTIC_SLACK = 0.01


def _met_by_elastic(gait: Gait, plain: Gait, budgets: Budgets) -> Gait | None:
    """The elastic solve's gait as one that meets `budgets` (it claims them, and is re-checked against them)
    where its smoothed curve misses none; None where it misses one, or is the unbudgeted gait."""
    if gait is plain or unmet_budgets(gait.budgets, budgets):
        return None
    name, limits, stop = gait.name, gait.limits, gait.solver.pop("elastic_stop", None)  # no excess: the least
    try:
        return _rechecked(gait, budgets)
    except SynthesisError:
        gait.name, gait.limits = name, limits
        if stop is not None:
            gait.solver["elastic_stop"] = stop
        return None


def _slowest(params, beta_deg, cost, tangent, nodes, relabel, margins, plain, plain_sol, progress, scheme, degree,
             phase) -> Gait | None:
    """The paper's problem at the smallest eased epsilon (a slower step needs less torque and pull), from the
    unbudgeted solution; None where it is that gait already or does not converge."""
    slow = replace(margins, epsilon=EASED_EPSILONS[-1])
    if plain.margins["epsilon"] <= slow.epsilon:
        return None
    if progress:
        progress(f"  the paper's problem at epsilon {slow.epsilon:g}, the slowest eased step, for a nearer gait:")
    try:
        gait, _ = _synthesize(params, beta_deg, cost, tangent, nodes, relabel, slow, NO_BUDGETS, scheme, degree,
                              progress=progress, warm=plain_sol, phase=phase)
    except SynthesisError:
        return None
    gait.solver["eased"] = (f"the unbudgeted gait at epsilon {plain.margins['epsilon']:g} of (34) was further from the "
                            f"budgets; this one has {slow.epsilon:g}")
    return gait


def _nearer(best: Gait, other: Gait | None, params, budgets: Budgets) -> Gait:
    """Of two gaits, the one whose demands miss the budgets by less, each miss in its budget's own scale (the
    torque budget, the weight, a friction ratio): the elastic solve's measure."""
    if other is None:
        return best
    return other if sum(_misses(other, params, budgets).values()) < sum(_misses(best, params, budgets).values()) else best


def _misses(gait: Gait, params, budgets: Budgets) -> dict:
    """Per budget a gait misses, by how much in the budget's own scale (the torque budget, the weight, a friction
    ratio's 1): the elastic solve's measure."""
    scale = {"max_torque": budgets.max_torque or 1.0, "min_normal": _nlp_weight(params)}
    return {k: abs(v["achieved"] - v["asked"]) / scale.get(k, 1.0) for k, v in unmet_budgets(gait.budgets, budgets).items()}


def _fallback_note(plain: Gait) -> dict:
    return {"fallback": plain.solver["fallback"]} if "fallback" in plain.solver else {}


def _nearest(params, beta_deg, cost, tangent, nodes, relabel, margins, budgets, plain, plain_sol, progress,
             scheme=SCHEME, degree=None, phase=None) -> Gait:
    """The gait nearest to budgets that cannot be met: the budgets made elastic (each excess a decision
    variable, penalized by ELASTIC_WEIGHT per budget's worth), started from the unbudgeted solution,
    where every excess is exactly what that gait needs; the unbudgeted gait if even this fails."""
    tau_max, f_min = _nlp_limits(params, budgets)
    need_tau, need_fn = plain.budgets["tau_peak"], plain.budgets["grf_min_normal"]
    excess = {"tau_excess": 0.0 if budgets.max_torque is None else max(0.0, (1 + ELASTIC_SLACK) * need_tau - tau_max),
              "fn_excess": 0.0 if budgets.min_normal is None else
              max(0.0, f_min - need_fn + ELASTIC_SLACK * _nlp_weight(params))}
    if progress:
        progress(f"  nearest gait: the budgets made elastic, from the unbudgeted gait (excess "
                 f"{excess['tau_excess']:.4g} N m, {excess['fn_excess']:.4g} N)")
    try:
        gait, _ = _synthesize(params, beta_deg, cost, tangent, nodes, relabel, margins, budgets, scheme, degree,
                              progress=progress, warm=plain_sol, warm_only=True, elastic=excess, phase=phase)
        return gait
    except SynthesisError as e:
        if progress:
            what = "solve's gait missed a re-check" if e.details.get("after_smoothing") else "solve did not converge"
            progress(f"  the elastic {what} ({str(e).split(';')[0]})")
    if progress:
        progress("  the nearest gait is the unbudgeted one")
    return plain


def synthesize_as_asked(params: Params, beta_deg: float, cost: str, tangent, nodes: int | None, relabel: str,
                        margins: Margins, budgets: Budgets, defaults: bool, ease: bool, progress=None,
                        scheme: str = SCHEME, degree: int | None = None, phase: str | None = None,
                        fallback: str | None = None, limits: dict | None = None) -> Gait:
    """What `walkover synth` and every point of `walkover sweep` solve: under budgets, the defaults
    yielding the nearest gait where they cannot be met and budgets given staying hard; without
    budgets, the paper's problem. `ease`: the default epsilon may be eased. `fallback`: where `scheme`
    finds no gait for the unbudgeted problem, solve on this transcription instead (the command line's
    FALLBACK_SCHEME when no --transcription is given). `limits`: keywords of each hard budgeted solve (`_solve`)."""
    if budgets.active:
        return synthesize_within_budgets(params, beta_deg, cost, tangent, nodes, relabel, margins, budgets, progress,
                                         hard=not defaults, ease=ease, scheme=scheme, degree=degree, phase=phase,
                                         fallback=fallback, limits=limits)
    return synthesize_robust(params, beta_deg, cost, tangent, nodes, relabel, margins, ease, progress, scheme,
                             degree, phase, fallback)[0]


def synthesize_best_aperture(params: Params, beta_range_deg: tuple[float, float], cost: str = "J1",
                             nodes: int | None = None, relabel: str = "physical", margins: Margins = Margins(),
                             progress=None, scheme: str = SCHEME, degree: int | None = None,
                      phase: str | None = None) -> Gait:
    """The aperture as a decision variable in [lo, hi] degrees (with the tangent), for the paper's problem:
    the optimizer starts at the middle of the range, where Propositions 1 and 2 must admit a gait."""
    lo, hi = (real("beta range", b) for b in beta_range_deg)
    nodes = _resolution(scheme, nodes)
    check_arguments(lo, nodes)
    check_arguments(hi, nodes)
    if not lo < hi:
        raise BadValue(f"the aperture range {lo:g}:{hi:g} must be increasing")
    signs = {_feasibility(params, b, relabel)[0].f_sign for b in (lo, 0.5 * (lo + hi), hi)}
    if len(signs) > 1:
        raise SynthesisError(3, f"the orientation of f (step 3) changes within beta {lo:g}:{hi:g}; split the range")
    gait, _ = _synthesize(params, 0.5 * (lo + hi), cost, "auto", nodes, relabel, margins, NO_BUDGETS, scheme, degree,
                          progress=progress, beta_range=(lo, hi), phase=phase)
    gait.solver["beta_range_deg"] = [lo, hi]
    return gait


SLOPE_RESOLUTION = 0.1  # degrees: the steepest slope is bracketed this tightly
SLOPE_LIMIT = 29.0  # degrees: Params refuses |slope| >= 30
# each budgeted solve of the search may take this many iterations, not the NLP's 150: a solve that runs out calls
# its slope unwalkable and moves the bracket below walkable slopes. With the default budgets at 45 deg, 6.0 deg ran
# out at 150 (epsilon 0.3: violation 1e-8 by then) and the search bracketed [5.94, 6.0] deg; with 250, [6.375,
# 6.4375] deg, and 30 and 50 deg 0.44 and 0.75 deg steeper, 40 deg the same (benchmarks/slope_search.py)
SLOPE_SEARCH_LIMITS = {"ipopt": (("ipopt.max_iter", 250),)}


def synthesize_steepest(params: Params, beta_deg: float, cost: str = "J1", tangent: float | str = "auto",
                        nodes: int | None = None, relabel: str = "physical", margins: Margins = Margins(),
                        budgets: Budgets = NO_BUDGETS, progress=None, resolution: float = SLOPE_RESOLUTION,
                        scheme: str = SCHEME, degree: int | None = None,
                      phase: str | None = None, limits: dict | None = SLOPE_SEARCH_LIMITS) -> Gait:
    """The steepest uphill slope with a stable gait at this aperture, under these margins and budgets
    (all hard), to `resolution` degrees: doubling from 1 degree until a slope fails, then bisection.
    `limits`: keywords of each budgeted solve (`_solve`; None: the NLP's own iteration limit).

    A slope counts as walkable when the gait problem is solved there (Propositions 1-2, (19), the
    margins and the budgets); the search assumes walkable slopes form an interval from level ground,
    and `solver["slope_search"]` lists every slope tried with its outcome so that can be checked.
    """
    tried = []

    def attempt(slope):
        p = replace(params, slope_deg=round(slope, 6))
        try:
            g = synthesize_as_asked(p, beta_deg, cost, tangent, nodes, relabel, margins, budgets, defaults=False,
                                    ease=False, scheme=scheme, degree=degree, phase=phase, limits=limits)
        except SynthesisError as e:
            tried.append({"slope_deg": p.slope_deg, "walkable": False, "why": str(e).split(";")[0]})
            if progress:
                progress(f"  slope {p.slope_deg:.3f} deg: no gait ({tried[-1]['why']})")
            return None
        tried.append({"slope_deg": p.slope_deg, "walkable": True, "eigenvalue": g.eigenvalue})
        if progress:
            progress(f"  slope {p.slope_deg:.3f} deg: gait, eigenvalue {g.eigenvalue:.3f}")
        return g

    best = attempt(params.slope_deg)
    if best is None:
        raise SynthesisError(4, f"no gait at the starting slope {params.slope_deg:g} deg for beta={beta_deg:g}, so "
                                "there is no steepest slope to search for; " + tried[-1]["why"], {"slope_search": tried})
    lo, hi, step = params.slope_deg, None, 1.0
    while hi is None:  # every bracket end is a slope tried, as `attempt` rounds it
        s_try = round(min(lo + step, SLOPE_LIMIT), 6)
        g = attempt(s_try)
        if g is None:
            hi = s_try
        else:
            best, lo = g, s_try
            if s_try >= SLOPE_LIMIT:
                hi = s_try
            step *= 2
    while hi - lo > resolution:
        mid = round(0.5 * (lo + hi), 6)
        g = attempt(mid)
        if g is None:
            hi = mid
        else:
            best, lo = g, mid
    best.solver["slope_search"] = tried
    best.solver["steepest_slope_bracket_deg"] = [lo, hi]
    best.name = _gait_name(best.params, beta_deg, cost, relabel) + _method_tag(best) + "-steepest" + _budget_suffix(budgets)
    return best


def describe_unmet(unmet: dict) -> list[str]:
    """`unmet_budgets` as text, one budget each: what was asked and what was achieved, with units."""
    def unit(v):
        return f" {v['unit']}" if v["unit"] else ""

    return [f"{k} asked {v['asked']:g}{unit(v)}, achieved {v['achieved']:.4g}{unit(v)}" for k, v in unmet.items()]


def _budgets_text(budgets: Budgets) -> str:
    return ", ".join(f"{k} {v:g} {BUDGET_DEMANDS[k][1]}".strip() for k, v in budgets.to_dict().items() if v is not None)


__all__ = ["SynthesisError", "synthesize", "synthesize_pin_free", "synthesize_within_budgets", "synthesize_robust",
           "synthesize_as_asked", "synthesize_steepest", "synthesize_best_aperture", "COSTS",
           "Margins", "Budgets", "NO_BUDGETS", "DEFAULT_BUDGETS"]
