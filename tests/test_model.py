"""The Lagrangian model against independent computations and the paper's printed formulas."""
import math

import numpy as np
import pytest

from walkover.theory.model import Acrobot, symbolic, velocity_relabel
from walkover.theory.params import Params, ParamsError

PARAMS = [Params(), Params(lc=0.35, m=0.5, Iz=0.04, l=0.9), Params(slope_deg=2.0)]
rng = np.random.default_rng(0)
QS = [rng.uniform([-1, -4], [4, 4]) for _ in range(5)]


def independent_energies(p: Params):
    """Kinematics typed independently here (COM of each leg at lc from its own foot)."""

    def coms(q):
        e = lambda a: np.array([math.cos(a), math.sin(a)])  # noqa: E731
        hip = p.l * e(q[0])
        return p.lc * e(q[0]), hip + (p.l - p.lc) * e(q[0] + q[1])

    def jac(fun, q, h=1e-6):
        return np.column_stack([(fun(q + h * ei) - fun(q - h * ei)) / (2 * h) for ei in np.eye(2)])

    def T(q, qd):
        v1 = jac(lambda x: coms(x)[0], q) @ qd
        v2 = jac(lambda x: coms(x)[1], q) @ qd
        return 0.5 * p.m * (v1 @ v1 + v2 @ v2) + 0.5 * p.Iz * (qd[0] ** 2 + (qd[0] + qd[1]) ** 2)

    def P(q):
        c1, c2 = coms(q)
        up = np.array([math.sin(p.slope), math.cos(p.slope)])
        return p.m * p.g * (up @ c1 + up @ c2)

    return T, P


def grad5(f, x, h=1e-3):
    """Five-point central differences (error O(h^4))."""
    out = []
    for ei in np.eye(len(x)):
        out.append((-f(x + 2 * h * ei) + 8 * f(x + h * ei) - 8 * f(x - h * ei) + f(x - 2 * h * ei)) / (12 * h))
    return np.array(out)


@pytest.mark.parametrize("p", PARAMS)
def test_mass_matrix_symmetric_positive_definite(p):
    a = Acrobot(p)
    for q in QS:
        D = a.D(q)
        assert np.allclose(D, D.T, atol=0)
        assert np.all(np.linalg.eigvalsh(D) > 0)


@pytest.mark.parametrize("p", PARAMS)
def test_D_C_gradP_equal_finite_differences_of_independent_energies(p):
    a = Acrobot(p)
    T, P = independent_energies(p)
    for q in QS:
        qd = rng.normal(size=2)
        # T is quadratic in qd: its Hessian from exact polarisation
        D_fd = np.array([[T(q, ei + ej) - T(q, ei - ej) for ej in np.eye(2)] for ei in np.eye(2)]) / 2
        assert np.allclose(a.D(q), D_fd, atol=1e-9)
        assert np.allclose(a.gradP(q), grad5(P, q), atol=1e-9)
        # C qd = (dD/dq . qd) qd - dT/dq  (Lagrange's equation less D qdd and dP/dq)
        Dq_dot = grad5(lambda x, qd=qd: a.D(x) @ qd, q).T @ qd  # d/dt (D(q) qd) at fixed qd
        dTdq = grad5(lambda x, qd=qd: T(x, qd), q)
        assert np.allclose(a.coriolis(q, qd), Dq_dot - dTdq, atol=1e-9)
        assert np.allclose(a.C(q, qd) @ qd, a.coriolis(q, qd), atol=1e-12)


def test_paper_printed_formulas_hold_at_half_length():
    p = Params()  # Table I: lc = l/2
    a = Acrobot(p)
    m, l, lc, Iz, G = p.m, p.l, p.lc, p.Iz, p.g
    for q in QS:
        c2, s2 = math.cos(q[1]), math.sin(q[1])
        D7 = np.array([[m * (2 * lc**2 + l**2 + 2 * l * lc * c2) + 2 * Iz, m * (lc**2 + l * lc * c2) + Iz],
                       [m * (lc**2 + l * lc * c2) + Iz, m * lc**2 + Iz]])
        assert np.allclose(a.D(q), D7, atol=1e-12)
        qd = rng.normal(size=2)
        C7 = -m * l * lc * s2 * np.array([[qd[1], qd[0] + qd[1]], [-qd[0], 0.0]])
        assert np.allclose(a.C(q, qd), C7, atol=1e-12)
        P7 = G * math.sin(q[0]) * (m * lc + m * l) + G * math.sin(q[0] + q[1]) * m * lc
        assert a.potential(q) == pytest.approx(P7, abs=1e-12)
        s1, s12, c1, c12 = math.sin(q[0]), math.sin(q[0] + q[1]), math.cos(q[0]), math.cos(q[0] + q[1])
        De = np.array(symbolic()["De"](q, p.vector()))
        assert De[0, 2] == pytest.approx((-l * m - lc * m) * s1 - lc * m * s12, abs=1e-12)
        assert De[0, 3] == pytest.approx((l * m + lc * m) * c1 + lc * m * c12, abs=1e-12)
        assert De[1, 2] == pytest.approx(-lc * m * s12, abs=1e-12)
        assert De[1, 3] == pytest.approx(lc * m * c12, abs=1e-12)
        assert np.allclose(De[2:, 2:], 2 * m * np.eye(2), atol=1e-12)
        E = np.array(symbolic()["E"](q, p.vector()))
        E_A = np.array([[-l * s12 - l * s1, -l * s12, 1, 0], [l * c12 + l * c1, l * c12, 0, 1]])
        assert np.allclose(E, E_A, atol=1e-12)


def test_printed_D_is_wrong_off_half_length():
    """The paper puts the swing COM at lc from the hip: only consistent at lc = l/2 (FIELD-NOTES §1)."""
    p = Params(lc=0.4)
    m, l, lc, Iz = p.m, p.l, p.lc, p.Iz
    D7_11 = m * (2 * lc**2 + l**2 + 2 * l * lc) + 2 * Iz
    assert abs(Acrobot(p).D([0.3, 0.0])[0, 0] - D7_11) > 1e-3


def _impact_cases():
    for p in PARAMS:
        for beta in (math.radians(30), math.pi / 4, math.radians(60)):
            qm = np.array([(math.pi - beta) / 2, beta - math.pi])
            yield p, qm, np.array([-2.0, 3.5])


@pytest.mark.parametrize("p,qm,qd", list(_impact_cases()))
def test_impact_pins_new_foot_and_conserves_momentum_about_it(p, qm, qd):
    a = Acrobot(p)
    qe_plus, impulse = a.impact(qm, qd)
    E = np.array(symbolic()["E"](qm, p.vector()))
    assert np.allclose(E @ qe_plus, 0.0, atol=1e-12)  # new stance foot at rest
    r = a.swing_foot(qm)
    L = symbolic()["momentum_ext"]
    before = float(L(qm, qd, [0, 0], [0, 0], r, p.vector()))
    after = float(L(qm, qe_plus[:2], [0, 0], qe_plus[2:], r, p.vector()))
    assert after == pytest.approx(before, abs=1e-12)
    assert impulse[1] > 0  # the ground pushes up on the landing foot


@pytest.mark.parametrize("p,qm,qd", list(_impact_cases()))
def test_physical_relabelling_reproduces_old_stance_foot_velocity(p, qm, qd):
    """The test the paper's map fails: J_swing(q+) qd+ must equal the old stance foot's velocity."""
    a = Acrobot(p)
    qe_plus, _ = a.impact(qm, qd)
    qp, qd_plus = a.delta_map(qm, qd, "physical")
    assert np.allclose(a.swing_foot_velocity(qp, qd_plus), qe_plus[2:], atol=1e-12)
    _, qd_paper = a.delta_map(qm, qd, "paper")
    v_paper = a.swing_foot_velocity(qp, qd_paper)
    assert v_paper[0] == pytest.approx(qe_plus[2], abs=1e-12)
    assert v_paper[1] == pytest.approx(-qe_plus[3], abs=1e-12)  # vertical component flipped
    assert abs(qe_plus[3]) > 1e-3


def test_velocity_relabel_is_jacobian_of_coordinate_change():
    P = velocity_relabel("physical")
    q = np.array([1.1, -2.2])
    change = lambda x: np.array([x[0] + x[1] + math.pi, -x[1]])  # noqa: E731
    J = np.column_stack([(change(q + 1e-6 * e) - change(q - 1e-6 * e)) / 2e-6 for e in np.eye(2)])
    assert np.allclose(J, P, atol=1e-9)
    with pytest.raises(ValueError, match="unknown relabel"):
        velocity_relabel("mirror")


@pytest.mark.parametrize("bad,match", [({"m": -1}, "m="), ({"lc": 1.2}, "lc="), ({"Iz": 0}, "Iz="),
                                        ({"slope_deg": 31}, "slope"), ({"l": float("nan")}, "finite")])
def test_params_validated(bad, match):
    with pytest.raises(ParamsError, match=match):
        Params(**bad)


def test_params_overrides():
    assert Params().with_overrides("m=0.5, lc=0.4").lc == 0.4
    with pytest.raises(ParamsError, match="unknown parameter 'mass'"):
        Params().with_overrides("mass=1")
    with pytest.raises(ParamsError, match="not a number"):
        Params().with_overrides("m=heavy")
