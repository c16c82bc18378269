"""The servomotor hip of Section X: a position servo at the hip commanded to q2 = phi^i(q1).

The gait's curve is cut where q1(theta) turns, so each piece is a graph q2 = phi^i(q1); the
region Q_i holding the measured q is the piece whose stretch of theta(q) contains theta(q). The
servo's own PD loop (MuJoCo's position actuator, gains kp and kv) does the rest: no model in the loop.
"""
from __future__ import annotations

import bisect
from dataclasses import dataclass

import numpy as np

from walkover.common.values import real


@dataclass(frozen=True)
class ServoHip:
    """A position servo at the hip: torque = kp (setpoint - q2) - kv qd2 (N m/rad, N m s/rad)."""

    kp: float
    kv: float

    def __post_init__(self):
        object.__setattr__(self, "kp", real("servo kp", self.kp, low=0.0))
        object.__setattr__(self, "kv", real("servo kv", self.kv, low=0.0, strict=False))

    @classmethod
    def critically_damped(cls, kp: float, params) -> ServoHip:
        """kv = 2 sqrt(kp J), J = Iz + m (l - lc)^2 the swing leg's inertia about the hip."""
        kp = real("servo kp", kp, low=0.0)
        return cls(kp, 2.0 * (kp * (params.Iz + params.m * (params.l - params.lc) ** 2)) ** 0.5)


@dataclass(frozen=True)
class GraphPiece:
    """One stretch [theta_lo, theta_hi] of the curve on which q1 is monotone: q2 = phi(q1) there."""

    theta_lo: float
    theta_hi: float
    q1: np.ndarray  # increasing
    q2: np.ndarray

    def phi(self, q1: float) -> float:
        """phi^i(q1), held at the piece's ends outside its q1 range."""
        return float(np.interp(q1, self.q1, self.q2))


def graph_pieces(gait, n: int = 4001) -> list[GraphPiece]:
    """The curve cut at the turning points of q1(theta) (sign changes of sigma_1'): two or three for a walkover."""
    th = np.linspace(0.0, gait.theta_b, n)
    q, dq, _ = gait.curve.derivatives(th)
    turns = np.nonzero(np.diff(np.sign(dq[:, 0])))[0] + 1
    bounds = [0, *turns.tolist(), n - 1]
    pieces = []
    for a, b in zip(bounds[:-1], bounds[1:]):
        q1, q2 = q[a:b + 1, 0], q[a:b + 1, 1]
        order = np.argsort(q1)
        pieces.append(GraphPiece(float(th[a]), float(th[b]), q1[order], q2[order]))
    return pieces


class ServoSetpoint:
    """The setpoint the servo is sent: phi^i(q1) in the region Q_i that the measured q lies in."""

    def __init__(self, gait, phase):
        self.pieces = graph_pieces(gait)
        self._cuts = [p.theta_hi for p in self.pieces[:-1]]
        self._phase = phase  # q -> theta(q), the controller's phase

    def region(self, q) -> int:
        return bisect.bisect_right(self._cuts, self._phase(q))

    def __call__(self, q) -> float:
        return self.pieces[self.region(q)].phi(q[0])


__all__ = ["ServoHip", "GraphPiece", "graph_pieces", "ServoSetpoint"]
