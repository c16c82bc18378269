"""The VHC controller: feedback linearisation of h(q) = 0 (tau* of Section IV-A) with gains Kp, Kd.

Its model is the analytic one (model.py) with its own parameters, which may differ from the
simulated robot's. The geometric part h, dh, d2h comes from gait.implicit_function, the dynamics
from model.symbolic: the controller retypes neither.
"""
from __future__ import annotations

import bisect
import functools
from dataclasses import dataclass

import casadi as ca
import numpy as np

from walkover.common.compiled import Compiled
from walkover.common.values import real
from walkover.gait.gait import Gait, implicit_function
from walkover.physics import KD, KP
from walkover.theory.model import control_field, symbolic
from walkover.theory.params import Params
from walkover.theory.vcg import Coordinates


@functools.cache
def torque_function() -> ca.Function:
    """(q, qd, [S, S', S''], [Kp, Kd], p, f_sign, t+) -> tau*, h, hdot, theta_dot."""
    q, qd, S3 = ca.SX.sym("q", 2), ca.SX.sym("qd", 2), ca.SX.sym("S", 3)
    K, p = ca.SX.sym("K", 2), ca.SX.sym("p", 6)
    fs, tp = ca.SX.sym("f_sign"), ca.SX.sym("t_plus")
    _, h, dh, d2h = implicit_function()(q, S3, p, fs, tp)
    sym = symbolic()
    D = sym["D"](q, p)
    drift = ca.solve(D, -sym["coriolis"](q, qd, p) - sym["gradP"](q, p))
    gain = control_field(D)
    hdot = ca.dot(dh, qd)
    Lf2 = ca.dot(dh, drift) + ca.mtimes([qd.T, d2h, qd])
    LgLf = ca.dot(dh, gain)
    tau = (-K[0] * h - K[1] * hdot - Lf2) / LgLf
    theta, *_ = implicit_function()(q, S3, p, fs, tp)
    dtheta = ca.jacobian(theta, q)
    return ca.Function("tau_star", [q, qd, S3, K, p, fs, tp], [tau, h, hdot, ca.mtimes(dtheta, qd)])


BLEND = 0.002  # rad of theta beyond either end of the curve over which the continuation's curvature fades to zero


def continuation(s0: float, s1: float, s2: float, x: float) -> tuple[float, float, float]:
    """S, S', S'' at x = theta - theta_end beyond an end of the curve (x > 0 past theta_b, x < 0 before 0): S''
    fades linearly from the end's value to 0 over BLEND, then S runs on along a straight line. C2 at the end, so
    a touchdown a little late sees no torque jump, while a step that arrives off the curve keeps driving the
    swing foot down to the ground (a polynomial's own extrapolation can turn it back up so that it misses the
    ground, and the quintic's grows fast: S'' = 480 at 0.09 rad before 0 on the J1 gait, against -2.5 at 0)."""
    w = min(max(x, -BLEND), BLEND)
    r, a = abs(w), s2 / BLEND
    S2 = s2 - a * r
    S1 = s1 + s2 * w - 0.5 * a * w * r
    S0 = s0 + s1 * w + 0.5 * s2 * w * w - a * w * w * r / 6
    return S0 + S1 * (x - w), S1, S2


# `continuation` for the native callbacks, operation for operation, so that both callbacks take the Python
# controllers' steps to the last bit
CONTINUATION_C = r"""
static void continuation(double s0, double s1, double s2, double x, double blend, double* S) {
  double w = x < -blend ? -blend : (x < blend ? x : blend), r = fabs(w), a = s2 / blend;
  double S2 = s2 - a * r, S1 = s1 + s2 * w - 0.5 * a * w * r;
  double S0 = s0 + s1 * w + 0.5 * s2 * w * w - a * w * w * r / 6;
  S[0] = S0 + S1 * (x - w); S[1] = S1; S[2] = S2;
}
"""


class _Curve:
    """Fast scalar evaluation of the gait's S (quintic, or a legacy file's cubic) and its first two derivatives, with
    `continuation` beyond both ends (the native callback computes the same, operation for operation)."""

    def __init__(self, spline):
        k = spline.c.shape[0]
        if k not in (4, 6):
            raise ValueError(f"the controller evaluates cubic and quintic curves, got degree {k - 1}")
        self.x = spline.x.tolist()
        # per interval: c5, c4, c3, c2, c1, c0; a cubic's c5 = c4 = 0, which the Horner forms below reduce to the
        # cubic's own exactly (0 * dx + 0 = 0 and 0 + c3 = c3 in floating point)
        self.c = np.vstack([np.zeros((6 - k, spline.c.shape[1])), spline.c]).T.tolist()
        self.n = len(self.x) - 2
        self.start, self.end = self._piece(0, self.x[0]), self._piece(self.n, self.x[-1])

    def _piece(self, i: int, t: float) -> tuple[float, float, float]:
        c5, c4, c3, c2, c1, c0 = self.c[i]
        dx = t - self.x[i]
        return (((((c5 * dx + c4) * dx + c3) * dx + c2) * dx + c1) * dx + c0,
                (((5 * c5 * dx + 4 * c4) * dx + 3 * c3) * dx + 2 * c2) * dx + c1,
                ((20 * c5 * dx + 12 * c4) * dx + 6 * c3) * dx + 2 * c2)

    def __call__(self, t: float) -> tuple[float, float, float]:
        if t > self.x[-1]:
            return continuation(*self.end, t - self.x[-1])
        if t < self.x[0]:
            return continuation(*self.start, t - self.x[0])
        return self._piece(min(max(bisect.bisect_right(self.x, t) - 1, 0), self.n), t)


@dataclass
class ControllerOutput:
    tau: float
    h: float
    hdot: float
    theta: float
    theta_dot: float


@functools.cache
def phase_function() -> ca.Function:
    """(q, p, f_sign, t+) -> theta(q) = t(q) - t(q+)."""
    q, p = ca.SX.sym("q", 2), ca.SX.sym("p", 6)
    fs, tp = ca.SX.sym("f_sign"), ca.SX.sym("t_plus")
    theta = implicit_function()(q, ca.DM.zeros(3), p, fs, tp)[0]
    return ca.Function("phase", [q, p, fs, tp], [theta])


@functools.cache
def _compiled() -> tuple[Compiled, Compiled]:
    return Compiled(phase_function()), Compiled(torque_function())


class VHCController:
    """tau* for one gait; `params` is the controller's model (defaults to the gait's robot)."""

    def __init__(self, gait: Gait, kp: float = KP, kd: float = KD, torque_limit: float | None = None,
                 params: Params | None = None):
        kp, kd = real("kp", kp, low=0.0), real("kd", kd, low=0.0)
        torque_limit = real("torque_limit", torque_limit, low=0.0, allow_none=True)
        self.gait, self.kp, self.kd, self.torque_limit = gait, kp, kd, torque_limit
        self.params = params or gait.params
        # the controller's own clock t(q) uses the controller's model; t+ follows from the gait's q+
        coords = Coordinates(self.params, gait.f_sign)
        t_plus = float(coords.t(gait.q[0])[0])
        self._S = _Curve(gait.curve.S)
        self._phase, self._tau = _compiled()
        tail = [*self.params.vector(), gait.f_sign, t_plus]
        self._phase_tail = tail
        self._tau_tail = [kp, kd, *tail]
        self.native = self._phase.native and self._tau.native

    def phase(self, q) -> float:
        """theta(q) = t(q) - t(q+) in the controller's model."""
        return self._phase([q[0], q[1], *self._phase_tail])[0]

    def __call__(self, q, qd) -> ControllerOutput:
        theta = self._phase([q[0], q[1], *self._phase_tail])[0]
        S0, S1, S2 = self._S(theta)
        tau, h, hdot, thd = self._tau([q[0], q[1], qd[0], qd[1], S0, S1, S2, *self._tau_tail])
        lim = self.torque_limit
        if lim is not None:
            tau = -lim if tau < -lim else (lim if tau > lim else tau)
        self.last = out = ControllerOutput(tau, h, hdot, theta, thd)
        return out

    def constraint_error(self, q, qd) -> tuple[float, float]:
        """(h, hdot) at a state: zero on the constraint manifold Gamma."""
        out = self(q, qd)
        return out.h, out.hdot
