"""The walking acrobot, derived once from its Lagrangian in CasADi SX (paper Section III, App. A).

Every consumer (optimizer, controller, checks, MuJoCo comparison, plots) evaluates these
expressions; nothing here is typed twice. Each leg's COM sits at lc from its *own* foot, so any
lc works; the paper's printed D, P hold at lc = l/2 only. On a slope q1 is measured from the slope
surface and gravity is rotated, so S-, S+, W and the impact map keep their flat-ground form.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from walkover.common.values import BadValue
from walkover.theory.params import Params

RELABELS = ("physical", "paper")

# Velocity relabelling at impact. The true change of coordinates after the legs swap is
# q -> (q1 + q2 + pi, -q2); its Jacobian P maps velocities. The paper's (11) uses -I, which agrees
# with P on positions only (FIELD-NOTES §1 erratum); kept for reproducing the paper.
_VELOCITY_RELABEL = {
    "physical": np.array([[1.0, 1.0], [0.0, -1.0]]),
    "paper": -np.eye(2),
}


def velocity_relabel(relabel: str) -> np.ndarray:
    """Matrix mapping post-impact velocities to the relabelled coordinates (11) / FIELD-NOTES §1."""
    try:
        return _VELOCITY_RELABEL[relabel]
    except KeyError:
        raise BadValue(f"unknown relabel '{relabel}'; choose one of {RELABELS}") from None




def control_field(D):
    """g = D^-1 B (20) from an already evaluated mass matrix D (an expression builder: the NLP inlines it)."""
    return ca.solve(D, ca.DM([0.0, 1.0]))


def other_leg(a, r, w, wr):
    """The leg relabelling on one leg's absolute angle a and the relative hip angle r, with rates:
    q -> (q1 + q2 + pi, -q2), velocities by its Jacobian P = velocity_relabel("physical") (FIELD-NOTES §1).

    It maps (stance, swing) coordinates with one leg standing to those with the other leg standing,
    and is its own inverse mod 2 pi. Plain arithmetic, so it serves floats, NumPy and CasADi alike.
    """
    return a + r + math.pi, -r, w + wr, -wr


def relabel_position(q) -> np.ndarray:
    """Configuration relabelling R (10): exact on S-, where it equals (q1 + q2 + pi, -q2)."""
    q = np.asarray(q, dtype=float)
    return np.array([math.pi - q[0], -q[1]])


def _unit(a):
    return ca.vertcat(ca.cos(a), ca.sin(a))


def _cross(a, b):
    return a[0] * b[1] - a[1] * b[0]


def _christoffel(D, q, qd):
    """The Christoffel form of C in (6), for comparison with the paper's printed matrix."""
    C = ca.SX.zeros(2, 2)
    for k in range(2):
        for j in range(2):
            C[k, j] = sum(
                0.5 * (ca.jacobian(D[k, j], q)[i] + ca.jacobian(D[k, i], q)[j] - ca.jacobian(D[i, j], q)[k]) * qd[i]
                for i in range(2)
            )
    return C


def _impact(De, E, qed_minus, pin):
    """(9): post-impact extended velocity and impulse when the swing foot, E = d(foot2)/d(qe), is pinned."""
    Dinv_Et = ca.solve(De, E.T)
    Lam_gain = -ca.inv(ca.mtimes(E, Dinv_Et))  # impulse = Lam_gain E qed-
    impulse = pin(ca.mtimes(Lam_gain, ca.mtimes(E, qed_minus)))
    return qed_minus + pin(ca.mtimes(Dinv_Et, impulse)), impulse


@functools.cache
def symbolic() -> dict[str, ca.Function]:
    """CasADi functions of the model; each takes the parameter vector p = Params.vector() last."""
    q = ca.SX.sym("q", 2)
    qd = ca.SX.sym("qd", 2)
    qdd = ca.SX.sym("qdd", 2)
    pf = ca.SX.sym("pf", 2)  # stance-foot position (unpinned model)
    pfd = ca.SX.sym("pfd", 2)
    p = ca.SX.sym("p", 6)
    m, l, lc, Iz, g, slope = (p[i] for i in range(6))
    q1, q2 = q[0], q[1]

    e = _unit
    qe, qed = ca.vertcat(q, pf), ca.vertcat(qd, pfd)
    hip = pf + l * e(q1)
    com1 = pf + lc * e(q1)
    com2 = hip + (l - lc) * e(q1 + q2)
    foot2 = hip + l * e(q1 + q2)

    def vel(x):
        return ca.jtimes(x, qe, qed)

    T = 0.5 * m * (ca.sumsqr(vel(com1)) + ca.sumsqr(vel(com2))) + 0.5 * Iz * (
        qd[0] ** 2 + (qd[0] + qd[1]) ** 2
    )

    def height(x):  # height above the level world, x measured in the slope frame
        return ca.sin(slope) * x[0] + ca.cos(slope) * x[1]

    P = m * g * (height(com1) + height(com2))
    De = ca.hessian(T, qed)[0]
    # Euler-Lagrange: De qedd + bias = B tau + J_foot^T lambda, bias = d/dt(dT/dqd) - De qedd - dT/dq + dP/dq
    bias_e = ca.jtimes(ca.mtimes(De, qed), qe, qed) - ca.gradient(T, qe) + ca.gradient(P, qe)

    def pin(x):
        return ca.substitute([x], [ca.vertcat(pf, pfd)], [ca.DM.zeros(4)])[0]

    D = pin(De[:2, :2])
    gradP = pin(ca.gradient(P, q))
    coriolis = pin(bias_e[:2]) - gradP  # C(q, qd) qd
    C = _christoffel(D, q, qd)
    B = ca.DM([0.0, 1.0])
    tau = ca.SX.sym("tau")
    qdd_fwd = ca.solve(D, B * tau - coriolis - gradP)
    # stance-foot reaction (slope frame) when the foot is pinned: rows 3-4 of the unpinned EL equations
    grf = pin(ca.mtimes(De[2:, :2], qdd) + bias_e[2:])
    # impact (9): swing foot becomes pinned; E = d(foot2)/d(qe)
    E = ca.jacobian(foot2, qe)
    qed_plus, impulse = _impact(De, E, ca.vertcat(qd, ca.DM.zeros(2)), pin)  # (9): the stance foot at rest
    qed_any = ca.SX.sym("qed", 4)
    qed_plus_any, impulse_any = _impact(De, E, qed_any, pin)  # any extended velocity, e.g. a measured one
    Omega = ca.jacobian(qed_plus[:2], qd)
    Ee = pin(E)
    # angular momentum of the whole robot about a world point r (slope frame), unpinned velocities
    r = ca.SX.sym("r", 2)
    Lr = m * (_cross(com1 - r, vel(com1)) + _cross(com2 - r, vel(com2))) + Iz * (2 * qd[0] + qd[1])
    foot2p, hipp = pin(foot2), pin(hip)
    # Newton on the centre of mass: the ground force sum m a_com - (total weight), unpinned accelerations
    qedd = ca.SX.sym("qedd", 4)

    def acc(x):
        return ca.mtimes(ca.jacobian(x, qe), qedd) + ca.jtimes(ca.jtimes(x, qe, qed), qe, qed)

    g_vec = g * ca.vertcat(-ca.sin(slope), -ca.cos(slope))  # gravity in the slope frame
    newton = m * (acc(com1) + acc(com2)) - 2 * m * g_vec
    fns = {
        "D": ca.Function("D", [q, p], [D]),
        "g": ca.Function("g", [q, p], [control_field(D)]),
        "C": ca.Function("C", [q, qd, p], [C]),
        "coriolis": ca.Function("coriolis", [q, qd, p], [coriolis]),
        "gradP": ca.Function("gradP", [q, p], [gradP]),
        "P": ca.Function("P", [q, p], [pin(P)]),
        "T": ca.Function("T", [q, qd, p], [pin(T)]),
        "forward": ca.Function("forward", [q, qd, tau, p], [qdd_fwd]),
        "grf": ca.Function("grf", [q, qd, qdd, p], [grf]),
        "De": ca.Function("De", [q, p], [pin(De)]),
        "E": ca.Function("E", [q, p], [Ee]),
        "Omega": ca.Function("Omega", [q, p], [pin(Omega)]),
        "impact": ca.Function("impact", [q, qd, p], [qed_plus, impulse]),
        "impact_ext": ca.Function("impact_ext", [q, qed_any, p], [qed_plus_any, impulse_any]),
        "hip": ca.Function("hip", [q, p], [hipp]),
        "hip_jac": ca.Function("hip_jac", [q, p], [ca.jacobian(hipp, q)]),
        "swing_foot": ca.Function("swing_foot", [q, p], [foot2p]),
        "swing_foot_jac": ca.Function("swing_foot_jac", [q, p], [ca.jacobian(foot2p, q)]),
        "coms": ca.Function("coms", [q, p], [pin(com1), pin(com2)]),
        "momentum_ext": ca.Function("momentum_ext", [q, qd, pf, pfd, r, p], [Lr]),
        "newton": ca.Function("newton", [q, qed, qedd, p], [ca.substitute([newton], [pf], [ca.DM.zeros(2)])[0]]),
        "bias_e": ca.Function("bias_e", [q, qd, p], [pin(bias_e)]),
    }
    return fns


def _np(x) -> np.ndarray:
    a = np.array(x, dtype=float)
    return a.reshape(-1) if a.shape[1:] == (1,) else a


@dataclass(frozen=True)
class Acrobot:
    """The model bound to numeric parameters, evaluated with NumPy (named, semantic accessors)."""

    params: Params

    @functools.cached_property
    def p(self) -> list[float]:
        return self.params.vector()

    def D(self, q) -> np.ndarray:
        """Mass matrix D(q) (7)."""
        return _np(symbolic()["D"](q, self.p))

    def C(self, q, qd) -> np.ndarray:
        """Coriolis matrix C(q, qd) (7), Christoffel form."""
        return _np(symbolic()["C"](q, qd, self.p))

    def g(self, q) -> np.ndarray:
        """Control vector field g = D^-1 B of the VCG (20)."""
        return _np(symbolic()["g"](q, self.p))

    def g_rows(self, qs) -> np.ndarray:
        """g at each row of qs, in one CasADi call (rows)."""
        return np.array(symbolic()["g"](np.asarray(qs, float).T, self.p)).T

    def coriolis(self, q, qd) -> np.ndarray:
        """C(q, qd) qd."""
        return _np(symbolic()["coriolis"](q, qd, self.p))

    def gradP(self, q) -> np.ndarray:
        """Gradient of the potential energy P (7)."""
        return _np(symbolic()["gradP"](q, self.p))

    def potential(self, q) -> float:
        return float(symbolic()["P"](q, self.p))

    def kinetic(self, q, qd) -> float:
        return float(symbolic()["T"](q, qd, self.p))

    def forward(self, q, qd, tau) -> np.ndarray:
        """Accelerations from (6)."""
        return _np(symbolic()["forward"](q, qd, tau, self.p))

    def grf(self, q, qd, qdd) -> np.ndarray:
        """Ground force on the pinned stance foot, slope frame [tangential, normal] (N)."""
        return _np(symbolic()["grf"](q, qd, qdd, self.p))

    def Omega(self, q) -> np.ndarray:
        """Impact velocity map Omega(q-) (9)."""
        return _np(symbolic()["Omega"](q, self.p))

    def impact(self, q, qd) -> tuple[np.ndarray, np.ndarray]:
        """Unpinned post-impact velocities (qd1, qd2, old stance foot vx, vy) and the impulse (N s)."""
        a, b = symbolic()["impact"](q, qd, self.p)
        return _np(a), _np(b)

    def impact_ext(self, q, qed) -> tuple[np.ndarray, np.ndarray]:
        """The plastic impact (9) on any extended velocity (qd1, qd2, stance foot vx, vz): (qed+, impulse)."""
        a, b = symbolic()["impact_ext"](q, qed, self.p)
        return _np(a), _np(b)

    def delta_map(self, q, qd, relabel: str = "physical") -> tuple[np.ndarray, np.ndarray]:
        """Impact map Delta (11) with the chosen velocity relabelling."""
        return relabel_position(q), velocity_relabel(relabel) @ self.Omega(q) @ np.asarray(qd, float)

    def hip(self, q) -> np.ndarray:
        return _np(symbolic()["hip"](q, self.p))

    def swing_foot(self, q) -> np.ndarray:
        return _np(symbolic()["swing_foot"](q, self.p))

    def swing_foot_height(self, q) -> float:
        """p^v(q): swing-foot height above the (possibly sloped) ground line."""
        return float(self.swing_foot(q)[1])

    def swing_foot_heights(self, qs) -> np.ndarray:
        """p^v at each row of qs, in one CasADi call."""
        return np.array(symbolic()["swing_foot"](np.asarray(qs, float).T, self.p))[1]

    def hip_heights(self, qs) -> np.ndarray:
        """The hip's height above the (possibly sloped) ground line at each row of qs."""
        return np.array(symbolic()["hip"](np.asarray(qs, float).T, self.p))[1]

    def swing_foot_velocity(self, q, qd) -> np.ndarray:
        return _np(symbolic()["swing_foot_jac"](q, self.p)) @ np.asarray(qd, float)

    @property
    def weight(self) -> float:
        """Total weight 2 m g (N)."""
        return 2 * self.params.m * self.params.g
