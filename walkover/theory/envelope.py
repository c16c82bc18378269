"""The largest energy margin (34) any VHC can have at one aperture: a bound no optimizer can beat.

In the commuting coordinates every regular VHC is a graph s = S(t) with t = theta (FIELD-NOTES), and
M(theta) (16a) and dV/dtheta (16b) depend on the configuration alone. So V(theta) of every curve is the
integral of a function of its points, and no curve inside the safe set W and above the swing foot's
clearance can have V below the integral of that function's pointwise minimum over the admissible
configurations at each t: the lower envelope V*. Condition (34), V(theta) + kappa V(theta_b) <= -epsilon
with kappa = delta^2 / (M(theta_b) - delta^2), then needs max V* + kappa V*(theta_b) <= -epsilon for some
tangent Proposition 2 admits, so minus that maximum is the largest epsilon any gait can have.
The bound is a relaxation (it ignores the end slopes and lets the curve jump in s at fixed t, which
costs nothing in V), computed on a grid of t and q2.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from walkover.theory.model import symbolic
from walkover.theory.params import Params
from walkover.theory.reduced import virtual_functions
from walkover.theory.vcg import Coordinates, admissible_tangents, endpoints, proposition1, safe_set

Q2_PAD = 0.5  # rad beyond [-pi, pi]: the curve's q2 may leave the principal range near the ends


@dataclass(frozen=True)
class EnergyEnvelope:
    """The lower envelope V*(theta) of (16b) over every admissible configuration, and what (34) can reach."""

    beta: float
    theta: np.ndarray  # [0, theta_b]
    V: np.ndarray  # V*(theta): no admissible VHC has V below it anywhere
    q2: np.ndarray  # where the pointwise minimum sits (it jumps: no smooth curve follows it)
    M_b: float  # M(theta_b), closed form (16a)
    tangent: float  # rad: the admissible tangent at which (34) can reach furthest
    delta: float  # delta (17) at that tangent
    max_epsilon: float  # the largest epsilon (34) admits for any VHC: -(max V* + kappa V*(theta_b))


def energy_envelope(params: Params, beta: float, clearance: float = 0.05, relabel: str = "physical",
                    n_theta: int = 801, n_q2: int = 6001) -> EnergyEnvelope:
    """V* at `beta` (rad) for the safe set W (36) and the clearance profile of the gait problem,
    clearance * sin^2(pi theta / theta_b), and the largest epsilon of (34) over Proposition 2's tangents."""
    pr = proposition1(params, beta)
    if not pr.feasible:
        raise ValueError(f"Proposition 1 fails at beta = {math.degrees(beta):g} deg: {pr.reason}")
    c = Coordinates(params, pr.f_sign)
    qp, qm = endpoints(beta)
    t_plus = float(c.t(qp)[0])
    theta = np.linspace(0.0, pr.theta_b, n_theta)
    q2 = np.linspace(-math.pi - Q2_PAD, math.pi + Q2_PAD, n_q2)
    F = c.F(q2)[0]
    p = np.tile(np.asarray(params.vector(), float).reshape(-1, 1), n_q2)
    foot, rates = symbolic()["swing_foot"].map(n_q2), virtual_functions().map(n_q2)
    q_plus = np.tile(qp.reshape(-1, 1), n_q2)
    r_min, at = np.empty(n_theta), np.empty(n_theta)
    for i, th in enumerate(theta):
        q = np.column_stack([F - pr.f_sign * (t_plus + th), q2])  # q1 from t = f_sign (F(q2) - q1)
        if i in (0, n_theta - 1):  # the ends are q+ and q-
            q = (qp if i == 0 else qm)[None, :]
            r_min[i] = float(np.array(virtual_functions()(q.T, qp, pr.f_sign, params.vector())[1]).reshape(-1)[0])
            at[i] = q[0, 1]
            continue
        ok = (safe_set(q) <= 0.0).all(axis=1)
        ok &= np.array(foot(q.T, p))[1] >= clearance * math.sin(math.pi * th / pr.theta_b) ** 2
        if not ok.any():
            raise ValueError(f"no configuration at theta = {th:.4g} rad is in W above the clearance: no VHC exists")
        rate = np.array(rates(q.T, q_plus, pr.f_sign, p)[1]).reshape(-1)
        k = np.flatnonzero(ok)[np.argmin(rate[ok])]
        r_min[i], at[i] = rate[k], q2[k]
    V = np.concatenate([[0.0], np.cumsum(0.5 * (r_min[1:] + r_min[:-1]) * np.diff(theta))])
    M_b = float(np.array(virtual_functions()(qm.reshape(-1, 1), qp, pr.f_sign, params.vector())[0]).reshape(-1)[0])
    adm = admissible_tangents(params, beta, relabel)
    d2 = adm.delta**2
    usable = adm.admissible & (d2 > 0) & (d2 < M_b)  # (19a)
    if not usable.any():
        raise ValueError(f"no tangent Proposition 2 admits at beta = {math.degrees(beta):g} deg meets (19a)")
    kappa = d2[usable] / (M_b - d2[usable])
    reach = V.max() + kappa * V[-1]  # (34)'s left side at its worst theta, for each tangent
    j = int(np.argmin(reach))
    return EnergyEnvelope(beta, theta, V, at, M_b, float(adm.phi[usable][j]), float(np.sqrt(d2[usable][j])),
                          float(-reach[j]))


__all__ = ["EnergyEnvelope", "energy_envelope"]
