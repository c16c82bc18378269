"""The virtual constraint generator (20) and the feasibility results of Sections V-VII.

f = [-1, 0] is constant and g = D^-1 B depends on q2 only, so [f, g] = 0 (footnote 7). The
functions t(q) = F(q2) - q1 and s(q) = G(q2), F' = -D12/D11, G' = det D / D11, are global
coordinates in which the VCG reads dt/dtheta = 1, ds/dtheta = u (FIELD-NOTES §1). They make
Proposition 1, theta_b and the endpoint data of Proposition 2 closed-form.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from walkover.common.compiled import Batched, column
from walkover.theory.model import control_field, symbolic, velocity_relabel
from walkover.theory.params import Params

F_ACR = np.array([-1.0, 0.0])
CONDITION_NAMES = ("23a", "23b", "24a", "24b")
N_SAFE = -np.array([2.0, 1.0])  # normal to the boundary lines of W used in (24)


def endpoints(beta):
    """q+ in S+ and q- in S- fixed by the aperture beta (3); numbers or CasADi symbols."""
    qp = [(beta + math.pi) / 2, math.pi - beta]
    qm = [(math.pi - beta) / 2, beta - math.pi]
    if isinstance(beta, (ca.SX, ca.MX)):
        return ca.vertcat(*qp), ca.vertcat(*qm)
    return np.array(qp, dtype=float), np.array(qm, dtype=float)


def safe_set(q):
    """The four I_j(q) whose non-positivity defines the safe set W (4), imposed as (36).

    Takes one configuration as a CasADi vector, or configurations as the rows of a NumPy array.
    """
    symbolic_q = isinstance(q, (ca.SX, ca.MX, ca.DM))
    q1, q2 = (q[0], q[1]) if symbolic_q else (np.asarray(q)[..., 0], np.asarray(q)[..., 1])
    terms = [q2 + 2 * q1 - 2 * math.pi, -2 * q1 - q2, -q1, q1 - math.pi]
    return ca.vertcat(*terms) if symbolic_q else np.stack(terms, axis=-1)


def clearance_floor(clearance, phase):
    """The least swing-foot height the gait problem asks at phase theta / theta_b: clearance sin^2(pi phase),
    zero at both ends where a foot is on the ground. Numbers, NumPy arrays or CasADi symbols."""
    symbolic_phase = isinstance(phase, (ca.SX, ca.MX, ca.DM)) or isinstance(clearance, (ca.SX, ca.MX, ca.DM))
    return clearance * (ca.sin if symbolic_phase else np.sin)(math.pi * phase) ** 2


def admissible_parts(cond) -> list:
    """Each condition of Proposition 2 on its margin, in the order of CONDITION_NAMES: (23) strict, (24) not."""
    return [cond[0] > 0, cond[1] > 0, cond[2] >= 0, cond[3] >= 0]


def admissible(cond):
    """Proposition 2's test on the margins of (23a), (23b), (24a), (24b) (numbers or arrays of them)."""
    a, b, c, d = admissible_parts(cond)
    return a & b & c & d


def violated_conditions(cond: dict) -> list[str]:
    """Names of the conditions of Proposition 2 that fail, for an error message."""
    return [k for k, ok in zip(CONDITION_NAMES, admissible_parts([cond[k] for k in CONDITION_NAMES])) if not ok]


@functools.cache
def coordinate_functions() -> dict[str, ca.Function]:
    """F(q2), G(q2) in closed form from the model's D (D11, D12 are affine in cos q2)."""
    q2 = ca.SX.sym("q2")
    p = ca.SX.sym("p", 6)
    D = symbolic()["D"]

    def at(angle):
        return D(ca.vertcat(0, angle), p)

    D_half, D_zero = at(math.pi / 2), at(0.0)
    a, b = D_half[0, 0], D_zero[0, 0] - D_half[0, 0]  # D11 = a + b cos q2
    c, d = D_half[0, 1], D_zero[0, 1] - D_half[0, 1]  # D12 = c + d cos q2
    d22 = D_half[1, 1]
    # continuous antiderivative of 1/(a + b cos x) from 0 (no branch jumps at x = pi)
    k = ca.sqrt((a - b) / (a + b))
    integral = 2 / ca.sqrt(a**2 - b**2) * (q2 / 2 - ca.atan((1 - k) * ca.sin(q2) / ((1 + k) + (1 - k) * ca.cos(q2))))
    alpha, beta0 = d / b, c - a * d / b  # D12 = alpha D11 + beta0
    F = -(alpha * q2 + beta0 * integral)
    G = d22 * q2 - ((d**2 / b) * ca.sin(q2) + (2 * c * d / b - a * d**2 / b**2) * q2 + beta0**2 * integral)
    dF, dG = ca.jacobian(F, q2), ca.jacobian(G, q2)
    return {
        "F": ca.Function("F", [q2, p], [F, dF, ca.jacobian(dF, q2)]),
        "G": ca.Function("G", [q2, p], [G, dG, ca.jacobian(dG, q2)]),
    }


@functools.cache
def _coordinate_grid() -> Batched:
    """F, F', F'', G, G', G'' at a whole array of q2 in one call (a gait's samples, Newton's iterates)."""
    q2, p = ca.SX.sym("q2"), ca.SX.sym("p", 6)
    f = coordinate_functions()
    return Batched(ca.Function("coordinates", [q2, p], [ca.vertcat(*f["F"](q2, p), *f["G"](q2, p))]))


@dataclass(frozen=True)
class Coordinates:
    """Commuting coordinates (t, s) for one robot; f_sign orients f as in step 3 of Section IX."""

    params: Params
    f_sign: float = 1.0

    @functools.cached_property
    def _p(self):
        return self.params.vector()

    def F(self, q2):
        """F(q2) with F' = -D12/D11, and its first two derivatives."""
        return tuple(self._grid(q2)[:3])

    def G(self, q2):
        """G(q2) with G' = det D / D11 > 0, and its first two derivatives."""
        return tuple(self._grid(q2)[3:])

    def _grid(self, q2) -> np.ndarray:
        """Rows F, F', F'', G, G', G'' at the q2 given."""
        return _coordinate_grid()(np.atleast_1d(np.asarray(q2, float)).reshape(-1), column(self._p))

    def t(self, q) -> np.ndarray:
        """t(q) = f_sign (F(q2) - q1): the VCG's clock, dt/dtheta = 1 for every control."""
        q = np.atleast_2d(q)
        return self.f_sign * (self.F(q[:, 1])[0] - q[:, 0])

    def s(self, q) -> np.ndarray:
        """s(q) = G(q2): ds/dtheta = u along the VCG."""
        q = np.atleast_2d(q)
        return self.G(q[:, 1])[0]

    def dt(self, q) -> np.ndarray:
        """Row gradient of t at q."""
        q = np.asarray(q, float)
        return self.f_sign * np.array([-1.0, self.F(q[1])[1][0]])

    def ds(self, q) -> np.ndarray:
        q = np.asarray(q, float)
        return np.array([0.0, self.G(q[1])[1][0]])

    def q2_of_s(self, s, guess=None) -> np.ndarray:
        """Invert s = G(q2) (G is strictly increasing) by Newton's method, from `guess` if given."""
        s = np.atleast_1d(np.asarray(s, float))
        if guess is None:
            G0, dG0, _ = self.G(np.array([0.0, 2 * math.pi]))
            q2 = s / ((G0[1] - G0[0]) / (2 * math.pi))  # G = linear + periodic
        else:
            q2 = np.broadcast_to(np.asarray(guess, float), s.shape).copy()
        for _ in range(50):
            Gv, dGv, _ = self.G(q2)
            step = (Gv - s) / dGv
            q2 = q2 - step
            # quadratic convergence: once a step is this small the next one is round-off
            if np.max(np.abs(step)) < 1e-9:
                Gv, dGv, _ = self.G(q2)
                return q2 - (Gv - s) / dGv
        return q2

    def q_of_ts(self, t, s, q2_guess=None) -> np.ndarray:
        """Configuration at coordinates (t, s): the inverse of the coordinate map."""
        q2 = self.q2_of_s(s, q2_guess)
        q1 = self.F(q2)[0] - np.asarray(t, float) * self.f_sign
        return np.column_stack([q1, q2])


@dataclass(frozen=True)
class Proposition1:
    """Outcome of Proposition 1 and step 3 of Section IX for one aperture."""

    feasible: bool
    theta_b: float  # phase length of the step, fixed by beta (footnote 7)
    f_sign: float  # +1 if f = [-1, 0] reaches q- from q+, -1 if f had to be reversed
    q_plus: np.ndarray
    q_minus: np.ndarray
    reason: str = ""


def proposition1(params: Params, beta: float, tol: float = 1e-9) -> Proposition1:
    """q+ and q- can be joined iff they lie on different g-orbits, i.e. t(q+) != t(q-) (Prop. 1)."""
    qp, qm = endpoints(beta)
    c = Coordinates(params)
    gap = float(c.t(qm)[0] - c.t(qp)[0])
    if abs(gap) < tol:
        return Proposition1(False, 0.0, 1.0, qp, qm, "q+ and q- lie on a common orbit of g (Proposition 1)")
    return Proposition1(True, abs(gap), math.copysign(1.0, gap), qp, qm)


@dataclass(frozen=True)
class Endpoint:
    """Endpoint data of Proposition 2 for one tangent t(theta_b) = (cos phi, sin phi)."""

    phi: float
    admissible: bool
    conditions: dict  # (23a), (23b), (24a), (24b): margins, > 0 (>= 0 for 24) means satisfied
    tangent_a: np.ndarray  # t(theta_a) = Theta(t(theta_b)) (22)
    dsigma_a: np.ndarray  # sigma'(theta_a)
    dsigma_b: np.ndarray  # sigma'(theta_b)
    u_a: float  # (27)
    u_b: float  # (26)
    delta: float  # (17)


@functools.cache
def endpoint_function(relabel: str) -> ca.Function:
    """(beta, phi, p) -> conditions (23a, 23b, 24a, 24b), t_a, sigma'_a, sigma'_b, u_a, u_b, delta.

    One expression graph serves the numeric Proposition 2 scan and the optimizer, where the
    tangent angle phi may be a decision variable.
    """
    beta, phi = ca.SX.sym("beta"), ca.SX.sym("phi")
    p = ca.SX.sym("p", 6)
    qp, qm = endpoints(beta)
    Ff = coordinate_functions()["F"]
    f_sign = ca.sign((Ff(qm[1], p)[0] - qm[0]) - (Ff(qp[1], p)[0] - qp[0]))  # step 3: orient f
    f = f_sign * ca.DM(F_ACR)
    D = symbolic()["D"]
    gm, gp = control_field(D(qm, p)), control_field(D(qp, p))

    def det(a, b):
        return a[0] * b[1] - a[1] * b[0]

    mu = ca.sign(det(f, gm))  # constant on Q (footnote 5)
    PO = ca.mtimes(ca.DM(velocity_relabel(relabel)), symbolic()["Omega"](qm, p))
    tb = ca.vertcat(ca.cos(phi), ca.sin(phi))
    w = ca.mtimes(PO, tb)
    ta = w / ca.norm_2(w)  # Theta(t_b) (22)
    n = ca.DM(N_SAFE)
    cond = ca.vertcat(mu * det(tb, gm), mu * det(ta, gp), ca.dot(tb, n), ca.dot(ta, n))
    yb = ca.solve(ca.horzcat(f, gm), tb)  # (26)
    ya = ca.solve(ca.horzcat(f, gp), ta)  # (27)
    dsb, dsa = tb / yb[0], ta / ya[0]
    delta = ca.dot(dsa, ca.mtimes(PO, dsb)) / ca.dot(dsa, dsa)  # (17)
    return ca.Function(
        "endpoint", [beta, phi, p], [cond, ta, dsa, dsb, yb[1] / yb[0], ya[1] / ya[0], delta],
        ["beta", "phi", "p"], ["cond", "tangent_a", "dsigma_a", "dsigma_b", "u_b", "u_a", "delta"],
    )


def endpoint_data(params: Params, beta: float, phi: float, relabel: str = "physical") -> Endpoint:
    """Theta (22), the conditions (23)-(24), u_a, u_b (26)-(27) and delta (17) for tangent angle phi."""
    r = endpoint_function(relabel)(beta=beta, phi=phi, p=params.vector())
    cond = dict(zip(CONDITION_NAMES, np.array(r["cond"]).reshape(-1).tolist()))
    ok = admissible([cond[k] for k in CONDITION_NAMES])
    vec = {k: np.array(r[k]).reshape(-1) for k in ("tangent_a", "dsigma_a", "dsigma_b")}
    return Endpoint(phi, bool(ok), cond, vec["tangent_a"], vec["dsigma_a"], vec["dsigma_b"],
                    float(r["u_a"]), float(r["u_b"]), float(r["delta"]))


@dataclass
class AdmissibleSet:
    """Tangent angles phi of t(theta_b) admitted by Proposition 2, with delta^2 along them."""

    beta: float
    relabel: str
    phi: np.ndarray
    admissible: np.ndarray
    delta: np.ndarray
    conditions: np.ndarray  # rows (23a), (23b), (24a), (24b) at each phi
    intervals: list = field(default_factory=list)  # [(phi_lo, phi_hi)] in radians, in [0, 2 pi)

    @property
    def empty(self) -> bool:
        return not bool(self.admissible.any())

    def degrees(self) -> list[tuple[float, float]]:
        return [(math.degrees(a), math.degrees(b)) for a, b in self.intervals]


def admissible_tangents(params: Params, beta: float, relabel: str = "physical", n: int = 1440) -> AdmissibleSet:
    """Sample the unit circle of t(theta_b) and keep the directions meeting (23)-(24) (Prop. 2)."""
    phi = np.arange(n) * (2 * math.pi / n)
    r = endpoint_function(relabel).map(n)(beta, phi.reshape(1, -1), params.vector())
    cond = np.array(r[0])
    ok = admissible(cond)
    delta = np.array(r[6]).reshape(-1)
    intervals = []
    if ok.any() and not ok.all():
        start = np.argmax(~ok)  # begin the scan at an inadmissible sample so runs do not wrap
        run = None
        for j in range(1, n + 1):
            i = (start + j) % n
            if ok[i] and run is None:
                run = i
            if run is not None and (not ok[i] or j == n):
                last = (i - 1) % n
                intervals.append((phi[run], phi[last] if phi[last] >= phi[run] else phi[last] + 2 * math.pi))
                run = None
    elif ok.all():
        intervals = [(0.0, 2 * math.pi)]
    return AdmissibleSet(beta, relabel, phi, ok, delta, cond, intervals)
