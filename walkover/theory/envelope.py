"""The largest energy margin (34) any VHC can have at one aperture: a bound no optimizer can beat.

In the commuting coordinates every regular VHC is a graph s = S(t) with t = theta (FIELD-NOTES), and
M(theta) (16a) and dV/dtheta (16b) depend on the configuration alone. So V(theta) of every curve is the
integral of a function of its points. On a grid of t and q2 (q2 <-> s is one to one), a dynamic program
finds, for each t, the least V any curve from q+ can have there while it stays inside the safe set W and
above the swing foot's clearance: V*. Condition (34), V(theta) + kappa V(theta_b) <= -epsilon with
kappa = delta^2 / (M(theta_b) - delta^2), then needs max V* + kappa V*(theta_b) <= -epsilon for some
tangent Proposition 2 admits, so minus that is the largest epsilon any gait can have. The program lets a
curve sweep q2 at a fixed t through admissible configurations (which costs nothing in V) and ignores the
end slopes, so it bounds from above what smooth curves reach.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from walkover.common.compiled import Batched, column
from walkover.theory.model import symbolic
from walkover.theory.params import Params
from walkover.theory.reduced import virtual_grid, virtual_mass
from walkover.theory.vcg import Coordinates, admissible_tangents, clearance_floor, endpoints, proposition1, safe_set

Q2_PAD = 0.5  # rad beyond [-pi, pi]: the curve's q2 may leave the principal range near the ends


@dataclass(frozen=True)
class EnergyEnvelope:
    """The lower envelope V*(theta) of (16b) over every admissible configuration, and what (34) can reach."""

    beta: float
    theta: np.ndarray  # [0, theta_b]
    V: np.ndarray  # V*(theta): no admissible VHC from q+ has V below it at theta
    V_b: float  # the least V(theta_b) of a curve from q+ to q-
    q2: np.ndarray  # q2(theta) of a curve reaching V_b; it sweeps q2 at fixed theta, where no smooth curve can
    M_b: float  # M(theta_b), closed form (16a)
    tangent: float  # rad: the admissible tangent at which (34) can reach furthest
    delta: float  # delta (17) at that tangent
    max_epsilon: float  # the largest epsilon (34) admits for any VHC: -(max V* + kappa V*(theta_b))


def energy_envelope(params: Params, beta: float, clearance: float = 0.05, relabel: str = "physical",
                    n_theta: int = 801, n_q2: int = 6001, hip_floor: float = 0.0) -> EnergyEnvelope:
    """V* at `beta` (rad) for the safe set W (36) and the clearance profile of the gait problem,
    clearance * sin^2(pi theta / theta_b), and the largest epsilon of (34) over Proposition 2's tangents.
    `hip_floor` (m): the hip also kept this high above the ground (W's own edge q1 = 0 puts it on the ground)."""
    pr = proposition1(params, beta)
    if not pr.feasible:
        raise ValueError(f"Proposition 1 fails at beta = {math.degrees(beta):g} deg: {pr.reason}")
    c = Coordinates(params, pr.f_sign)
    qp, qm = endpoints(beta)
    t_plus = float(c.t(qp)[0])
    theta = np.linspace(0.0, pr.theta_b, n_theta)
    q2 = np.linspace(-math.pi - Q2_PAD, math.pi + Q2_PAD, n_q2)
    F = c.F(q2)[0]
    p = column(params.vector())
    foot, hip, rates = _grid_functions()
    q_plus = column(qp)
    dtheta = theta[1] - theta[0]
    ends = (int(np.argmin(np.abs(q2 - qp[1]))), int(np.argmin(np.abs(q2 - qm[1]))))
    V, least, came = np.full(n_q2, np.inf), np.empty(n_theta), np.empty((n_theta, n_q2), dtype=np.int64)
    V[ends[0]], rate_before = 0.0, None
    for i, th in enumerate(theta):
        q = np.column_stack([F - pr.f_sign * (t_plus + th), q2])  # q1 from t = f_sign (F(q2) - q1)
        ok = (safe_set(q) <= 0.0).all(axis=1)
        ok &= foot(q.T, p)[1] >= clearance_floor(clearance, th / pr.theta_b)
        if hip_floor > 0:
            ok &= hip(q.T, p)[1] >= hip_floor
        if i in (0, n_theta - 1):
            ok[ends[0 if i == 0 else 1]] = True  # q+ and q- themselves (the foot is on the ground there)
        elif not ok.any():
            raise ValueError(f"no configuration at theta = {th:.4g} rad is in W above the clearance"
                             f"{' and the hip floor' if hip_floor > 0 else ''}: no VHC exists")
        rate = rates(q.T, q_plus, pr.f_sign, p)[1]  # (M, dV/dtheta) per point
        if rate_before is not None:  # a step in t at fixed q2 (trapezoid)
            V = V + 0.5 * (rate_before + rate) * dtheta
        V = np.where(ok, V, np.inf)
        V, came[i] = _sweep(V, ok)  # then any sweep in q2 inside a run of admissible cells
        least[i], rate_before = V.min(), rate
    V_b = float(V[ends[1]])
    if not math.isfinite(V_b):
        raise ValueError(f"no curve inside W and above the clearance{' and the hip floor' if hip_floor > 0 else ''} "
                         "joins q+ to q-: no VHC exists")
    path = np.empty(n_theta, dtype=np.int64)
    path[-1] = ends[1]
    for i in range(n_theta - 1, 0, -1):
        path[i - 1] = came[i][path[i]]  # where the sweep at theta_i started: reached in t at that q2
    M_b = float(virtual_mass(params, qm[1], qp[1])[0])
    adm = admissible_tangents(params, beta, relabel)
    d2 = adm.delta**2
    usable = adm.admissible & (d2 > 0) & (d2 < M_b)  # (19a)
    if not usable.any():
        raise ValueError(f"no tangent Proposition 2 admits at beta = {math.degrees(beta):g} deg meets (19a)")
    kappa = d2[usable] / (M_b - d2[usable])
    reach = least.max() + kappa * V_b  # (34)'s left side at its worst theta, for each tangent
    j = int(np.argmin(reach))
    return EnergyEnvelope(beta, theta, least, V_b, q2[path], M_b, float(adm.phi[usable][j]),
                          float(np.sqrt(d2[usable][j])), float(-reach[j]))


@functools.cache
def _grid_functions() -> tuple[Batched, Batched, Batched]:
    """The swing foot, the hip and (M, dV/dtheta) (16) at a whole row of the grid per call."""
    return Batched(symbolic()["swing_foot"]), Batched(symbolic()["hip"]), virtual_grid()


def _sweep(V: np.ndarray, ok: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Within each run of admissible cells, the least V of the run, and for each cell the cell it comes from."""
    out, source = np.full_like(V, np.inf), np.arange(V.size)
    edges = np.flatnonzero(np.diff(np.r_[0, ok.astype(np.int8), 0]))
    for a, b in zip(edges[::2], edges[1::2]):
        k = a + int(np.argmin(V[a:b]))
        out[a:b], source[a:b] = V[k], k
    return out, source


__all__ = ["EnergyEnvelope", "energy_envelope"]
