"""Reduced (zero) dynamics on the constraint manifold: Section IV-B/C, (14)-(19).

Two independent routes: the closed form of FIELD-NOTES §1 (the q1-momentum p = (D qd)_1 obeys
dp/dt = -dP/dq1, so M = (D11(sigma2)/D11(q2+))^2) and the paper's Psi1, Psi2 of (15) integrated
as in (16). Tests hold them against each other.
"""
from __future__ import annotations

import functools
import math
from dataclasses import asdict, dataclass

import casadi as ca
import numpy as np

from walkover.common.compiled import Batched, column
from walkover.theory.model import symbolic
from walkover.theory.params import Params

# scipy (0.7 s to import) is imported where it is used: the command line builds NLPs meanwhile (problem.prefetch)


@functools.cache
def reduced_terms() -> ca.Function:
    """(q, sigma', sigma'', p) -> D11, dP/dq1, Psi1, Psi2 (15) as one CasADi function."""
    q, dq, ddq = ca.SX.sym("q", 2), ca.SX.sym("dq", 2), ca.SX.sym("ddq", 2)
    p = ca.SX.sym("p", 6)
    sym = symbolic()
    D = sym["D"](q, p)
    gradP = sym["gradP"](q, p)
    Bperp = ca.DM([[-1.0, 0.0]])
    den = ca.mtimes(Bperp, ca.mtimes(D, dq))
    psi1 = -ca.mtimes(Bperp, gradP) / den  # (15a)
    psi2 = -ca.mtimes(Bperp, ca.mtimes(D, ddq) + sym["coriolis"](q, dq, p)) / den  # (15b)
    return ca.Function("reduced_terms", [q, dq, ddq, p], [D[0, 0], gradP[0], psi1, psi2])


@functools.cache
def push_terms() -> ca.Function:
    """(q, sigma', p) -> d(theta_ddot)/dF: the reduced dynamics' response to a force F (slope frame) at the hip.

    On the constraint manifold only the unactuated row of (6) shapes theta: (D sigma')_1 theta_ddot + ... =
    Q_1 with Q = J_hip^T F, so theta_ddot gains J_hip[:, 0] . F / (D sigma')_1 (the hip torque absorbs row 2).
    """
    q, dq, p = ca.SX.sym("q", 2), ca.SX.sym("dq", 2), ca.SX.sym("p", 6)
    sym = symbolic()
    den = ca.mtimes(sym["D"](q, p), dq)[0]
    return ca.Function("push_terms", [q, dq, p], [sym["hip_jac"](q, p)[:, 0] / den])


def terms(params: Params, q, dq=None, ddq=None):
    """D11, dP/dq1, Psi1, Psi2 (15) at the rows of q (with sigma', sigma'' for Psi)."""
    q = np.atleast_2d(q)
    dq = np.ones_like(q) if dq is None else np.atleast_2d(dq)
    ddq = np.zeros_like(q) if ddq is None else np.atleast_2d(ddq)
    out = reduced_terms()(q.T, dq.T, ddq.T, params.vector())
    return tuple(np.array(x).reshape(-1) for x in out)


def mass_ratio(d11, d11_plus):
    """M(theta) (16a) in closed form: (D11(sigma2) / D11(q2+))^2 (FIELD-NOTES §1)."""
    return (d11 / d11_plus) ** 2


def potential_rate(f_sign, dP_dq1, d11, d11_plus):
    """dV/dtheta (16b) in closed form: -f_sign dP/dq1(sigma) D11(sigma2) / D11(q2+)^2."""
    return -f_sign * dP_dq1 * d11 / d11_plus**2


@functools.cache
def virtual_functions() -> ca.Function:
    """(q, q+, f_sign, p) -> M (16a) and dV/dtheta (16b) in closed form (FIELD-NOTES §1).

    M = (D11(sigma2) / D11(q2+))^2 and dV/dtheta = -f_sign dP/dq1(sigma) D11(sigma2) / D11(q2+)^2: the
    q1-momentum (D qd)_1 obeys d/dt (D qd)_1 = -dP/dq1, and (D sigma')_1 = -f_sign D11 on every VCG curve.
    """
    q, q_plus, fs, p = ca.SX.sym("q", 2), ca.SX.sym("q_plus", 2), ca.SX.sym("f_sign"), ca.SX.sym("p", 6)
    sym = symbolic()
    d11, d11_plus = sym["D"](q, p)[0, 0], sym["D"](q_plus, p)[0, 0]
    M = mass_ratio(d11, d11_plus)
    dV = potential_rate(fs, sym["gradP"](q, p)[0], d11, d11_plus)
    return ca.Function("virtual", [q, q_plus, fs, p], [M, dV], ["q", "q_plus", "f_sign", "p"], ["M", "dV"])


@functools.cache
def virtual_grid() -> Batched:
    """`virtual_functions` at many configurations in one call (a curve's samples, a grid of the envelope)."""
    return Batched(virtual_functions())


def virtual_mass(params: Params, q2, q2_plus: float) -> np.ndarray:
    """M(theta) (16a) at the hip angles q2 along a curve with q2(theta_a) = q2_plus."""
    q2 = np.atleast_1d(np.asarray(q2, float))
    q = np.vstack([np.zeros_like(q2), q2])
    return virtual_grid().outputs(q, column([0.0, float(q2_plus)]), 1.0, column(params.vector()))[0][0]


def virtual_potential(params: Params, theta, q, f_sign: float = 1.0) -> np.ndarray:
    """V(theta) (16b): the closed-form rate integrated along the samples q(theta) (V(theta_a) = 0)."""
    q = np.atleast_2d(np.asarray(q, float))
    rate = virtual_grid().outputs(q.T, column(q[0]), float(f_sign), column(params.vector()))[1][0]
    from scipy.integrate import cumulative_simpson

    return cumulative_simpson(rate, x=theta, initial=0.0)


@dataclass(frozen=True)
class LimitCycle:
    """The hybrid limit cycle of (18) predicted from M, V and delta (Section IV-C)."""

    delta: float
    M_b: float  # M(theta_b)
    V_b: float  # V(theta_b)
    V_max: float
    eigenvalue: float  # delta^2 / M(theta_b), the Poincare map's eigenvalue
    theta_dot_b: float  # fixed point: theta_dot just before impact (nan if none)
    period: float  # step period on the limit cycle (s)
    margin_19a: float  # min(eigenvalue, 1 - eigenvalue): > 0 iff (19a)
    margin_19b: float  # -(V_b delta^2 / (M_b - delta^2) + V_max): > 0 iff (19b)

    @property
    def exists_and_stable(self) -> bool:
        """Conditions (19a) and (19b)."""
        return self.margin_19a > 0 and self.margin_19b > 0

    def to_dict(self) -> dict:
        return {k: float(v) for k, v in asdict(self).items()}


def limit_cycle(theta, M, V, delta: float) -> LimitCycle:
    """Fixed point, eigenvalue and period from samples of M, V on [0, theta_b] (M(0) = 1)."""
    theta, M, V = (np.asarray(x, float) for x in (theta, M, V))
    Mb, Vb, Vmax = float(M[-1]), float(V[-1]), float(V.max())
    d2 = delta**2
    eig = d2 / Mb
    m19a = min(eig, 1 - eig)
    m19b = -(Vb * d2 / (Mb - d2) + Vmax) if Mb != d2 else -math.inf
    if m19a > 0 and m19b > 0:
        w2 = -2 * Vb / (Mb - d2)  # theta_dot_b^2 at the fixed point
        speed = np.sqrt(np.maximum((d2 * w2 - 2 * V) / M, 0.0))
        from scipy.integrate import simpson

        period = float(simpson(1.0 / speed, x=theta))
        wb = math.sqrt(w2)
    else:
        wb, period = math.nan, math.nan
    return LimitCycle(float(delta), Mb, Vb, Vmax, float(eig), wb, period, float(m19a), float(m19b))


@dataclass
class ReducedRun:
    """A simulation of the reduced hybrid system (18)."""

    theta_dot_b: np.ndarray  # theta_dot just before each impact
    impact_times: np.ndarray
    fell: bool


def simulate_reduced(theta, psi1, psi2, delta: float, theta_dot_0: float, steps: int = 20,
                     push=None) -> ReducedRun:
    """Integrate theta'' = Psi1 + Psi2 theta'^2 and jump theta_dot <- delta theta_dot at theta_b (18).

    `push` = (gain, force, start, duration) adds gain(theta) . force to theta'' during [start, start +
    duration): a hip force (slope frame) on the constrained robot, with gain the samples of push_terms.
    """
    from scipy.interpolate import CubicSpline

    theta = np.asarray(theta, float)
    p1, p2 = CubicSpline(theta, psi1), CubicSpline(theta, psi2)
    theta_b = theta[-1]
    if push is not None:
        gain, force, start, duration = push
        pg = CubicSpline(theta, np.asarray(gain, float) @ np.asarray(force, float))
        window = (start, start + duration)
    else:
        pg, window = None, (math.inf, math.inf)

    def rhs(_, x, pushed):
        return [x[1], p1(x[0]) + p2(x[0]) * x[1] ** 2 + (pg(x[0]) if pushed else 0.0)]

    def reach(_, x, __):
        return x[0] - theta_b

    def fall_back(_, x, __):
        return x[1]

    reach.terminal, reach.direction = True, 1
    fall_back.terminal, fall_back.direction = True, -1
    t0, wd, out, times = 0.0, theta_dot_0, [], []
    for _ in range(steps):
        end = _step(rhs, (reach, fall_back), t0, [0.0, wd], window)
        if end is None:
            return ReducedRun(np.array(out), np.array(times), True)
        t0, wb = end
        out.append(wb)
        times.append(t0)
        wd = delta * wb
    return ReducedRun(np.array(out), np.array(times), False)


def simulate_reduced_batch(theta, psi1, psi2, delta: float, theta_dot_0, steps: int, gain=None, force=None,
                           start=None, duration=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(18) for many starts and pushes at once: theta_dot^2 = z obeys dz/dtheta = 2 (Psi1 + Psi2 z + gain . F),
    integrated by RK4 over theta on the samples' grid (an odd count: stages at every other sample), with
    time from dt/dtheta = 1/theta_dot. Returns (theta_dot at each impact, impact times, fell) per start;
    a start that rolls back (z reaches 0) has nan from its fall on. simulate_reduced is the reference."""
    theta = np.asarray(theta, float)
    if theta.size % 2 == 0:
        raise ValueError("the theta grid needs an odd number of samples")
    wd0 = np.atleast_1d(np.asarray(theta_dot_0, float))
    n = wd0.size
    pf = np.zeros((theta.size, n)) if gain is None else np.asarray(gain, float) @ np.asarray(force, float).reshape(-1, 2).T
    t0s = np.full(n, np.inf) if start is None else np.broadcast_to(np.asarray(start, float), (n,))
    t1s = t0s + (0.0 if duration is None else np.broadcast_to(np.asarray(duration, float), (n,)))
    p1, p2 = np.asarray(psi1, float)[:, None], np.asarray(psi2, float)[:, None]
    z, t = wd0**2, np.zeros(n)
    out, times, fell = np.full((n, steps), np.nan), np.full((n, steps), np.nan), np.zeros(n, bool)

    def f(i, z, t):
        pushed = (t0s <= t) & (t < t1s)
        zz = np.maximum(z, 1e-300)
        return 2 * (p1[i, 0] + p2[i, 0] * z + np.where(pushed, pf[i], 0.0)), 1.0 / np.sqrt(zz)

    for k in range(steps):
        alive = ~fell
        for i in range(0, theta.size - 2, 2):
            hstep = theta[i + 2] - theta[i]
            k1z, k1t = f(i, z, t)
            k2z, k2t = f(i + 1, z + 0.5 * hstep * k1z, t + 0.5 * hstep * k1t)
            k3z, k3t = f(i + 1, z + 0.5 * hstep * k2z, t + 0.5 * hstep * k2t)
            k4z, k4t = f(i + 2, z + hstep * k3z, t + hstep * k3t)
            low = np.minimum.reduce([z + 0.5 * hstep * k1z, z + 0.5 * hstep * k2z, z + hstep * k3z])
            z = z + hstep / 6 * (k1z + 2 * k2z + 2 * k3z + k4z)
            t = t + hstep / 6 * (k1t + 2 * k2t + 2 * k3t + k4t)
            fell |= alive & ((z <= 0) | (low <= 0))
            alive = ~fell
        out[alive, k] = np.sqrt(z[alive])
        times[alive, k] = t[alive]
        z = np.where(alive, delta**2 * z, 1.0)
    return out, times, fell


def _step(rhs, events, t0, x0, window, horizon: float = 60.0):
    """One step to theta_b: (time, theta_dot) there, or None if it rolls back first. The push window's
    ends are integration breakpoints, so the solver never steps across the force's jump."""
    from scipy.integrate import solve_ivp

    cuts = sorted({t0, *(c for c in window if t0 < c < t0 + horizon), t0 + horizon})
    x = x0
    for a, b in zip(cuts[:-1], cuts[1:]):
        pushed = window[0] <= 0.5 * (a + b) < window[1]
        sol = solve_ivp(rhs, (a, b), x, events=events, rtol=1e-11, atol=1e-12, args=(pushed,))
        if sol.t_events[0].size:
            return float(sol.t_events[0][0]), float(sol.y_events[0][0][1])
        if sol.t_events[1].size:
            return None
        x = sol.y[:, -1]
    return None
