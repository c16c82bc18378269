"""VCG theory: commuting fields, Proposition 1 / theta_b by direct integration, Proposition 2 sets."""
import math

import casadi as ca
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from walkover.theory.model import Acrobot, symbolic, velocity_relabel
from walkover.theory.params import Params
from walkover.theory.vcg import F_ACR, Coordinates, admissible_tangents, endpoint_data, proposition1

PARAMS = [Params(), Params(lc=0.35, m=0.5, Iz=0.04), Params(slope_deg=2.0)]


@pytest.mark.parametrize("p", PARAMS)
def test_f_and_g_commute(p):
    q = ca.SX.sym("q", 2)
    g = ca.solve(symbolic()["D"](q, p.vector()), ca.DM([0, 1]))
    bracket = ca.Function("b", [q], [ca.mtimes(ca.jacobian(g, q), ca.DM(F_ACR))])  # [f, g] with f constant
    for qq in np.random.default_rng(1).uniform(-4, 4, size=(6, 2)):
        assert np.allclose(np.array(bracket(qq)), 0.0, atol=1e-14)


@pytest.mark.parametrize("p", PARAMS)
def test_commuting_coordinates_straighten_the_vcg(p):
    c, a = Coordinates(p), Acrobot(p)
    for q in np.random.default_rng(2).uniform(-4, 4, size=(6, 2)):
        g = np.linalg.solve(a.D(q), [0.0, 1.0])
        assert c.dt(q) @ F_ACR == pytest.approx(1.0, abs=1e-12)
        assert c.dt(q) @ g == pytest.approx(0.0, abs=1e-12)
        assert c.ds(q) @ F_ACR == pytest.approx(0.0, abs=1e-12)
        assert c.ds(q) @ g == pytest.approx(1.0, abs=1e-12)
    q2 = np.linspace(-7, 7, 57)  # across several branch points of tan(q2/2)
    assert np.all(np.diff(c.G(q2)[0]) > 0)
    s = c.G(q2)[0]
    assert np.allclose(c.q2_of_s(s), q2, atol=1e-12)


@pytest.mark.parametrize("beta_deg", [30, 45, 60, 100])
def test_theta_b_equals_direct_integration_of_f_flow_to_g_orbit(beta_deg):
    p = Params()
    a = Acrobot(p)
    pr = proposition1(p, math.radians(beta_deg))
    # the f-flow from q+ is the horizontal line q2 = q2+; follow the g-orbit through q- until it meets it
    def rhs(_, q):
        return np.linalg.solve(a.D(q), [0.0, 1.0]) * (1 if pr.q_plus[1] > pr.q_minus[1] else -1)
    hit = lambda _, q: q[1] - pr.q_plus[1]  # noqa: E731
    hit.terminal = True
    sol = solve_ivp(rhs, (0, 100), pr.q_minus, events=hit, rtol=1e-12, atol=1e-13)
    q1_meet = sol.y_events[0][0][0]
    assert pr.feasible
    assert pr.theta_b == pytest.approx(pr.q_plus[0] - q1_meet, abs=1e-8)


def test_theta_b_reference_value():
    assert proposition1(Params(), math.pi / 4).theta_b == pytest.approx(1.8232, abs=1e-4)


def test_proposition2_physical_map_at_table_I():
    p = Params()
    for b in (30, 45, 60):
        assert not admissible_tangents(p, math.radians(b)).empty
    for b in (80, 90, 100):
        assert admissible_tangents(p, math.radians(b)).empty
    A = admissible_tangents(p, math.pi / 4)
    (lo, hi), = A.degrees()
    assert lo == pytest.approx(117, abs=1.0) and hi == pytest.approx(218, abs=1.0)
    d2 = A.delta[A.admissible] ** 2
    assert 0.06 < d2.min() < 0.08 and 0.48 < d2.max() < 0.50


def test_proposition2_paper_map_at_table_I():
    p = Params()
    assert not admissible_tangents(p, math.pi / 4, "paper").empty
    for b in (150, 160, 170):
        assert admissible_tangents(p, math.radians(b), "paper").empty
    (lo, hi), = admissible_tangents(p, math.pi / 4, "paper").degrees()
    assert lo == pytest.approx(218, abs=1.5) and hi == pytest.approx(268, abs=1.5)


@pytest.mark.parametrize("relabel", ["physical", "paper"])
def test_endpoint_controls_give_hybrid_invariance(relabel):
    """(26)-(27): sigma' = f + g u at both ends, and P Omega sigma'_b = delta sigma'_a with delta > 0."""
    p = Params()
    a = Acrobot(p)
    pr = proposition1(p, math.pi / 4)
    A = admissible_tangents(p, math.pi / 4, relabel)
    phi = 0.5 * sum(A.intervals[0])
    e = endpoint_data(p, math.pi / 4, phi, relabel)
    assert e.admissible and e.delta > 0
    assert np.allclose(e.dsigma_b, F_ACR + np.linalg.solve(a.D(pr.q_minus), [0.0, 1.0]) * e.u_b, atol=1e-12)
    assert np.allclose(e.dsigma_a, F_ACR + np.linalg.solve(a.D(pr.q_plus), [0.0, 1.0]) * e.u_a, atol=1e-12)
    post = velocity_relabel(relabel) @ a.Omega(pr.q_minus) @ e.dsigma_b
    assert np.allclose(post, e.delta * e.dsigma_a, atol=1e-12)


def test_condition_24b_means_trailing_foot_lifts_with_physical_map():
    p = Params()
    a = Acrobot(p)
    pr = proposition1(p, math.pi / 4)
    for phi in np.radians(np.arange(120, 216, 8)):
        e = endpoint_data(p, math.pi / 4, phi)
        lift = a.swing_foot_velocity(pr.q_plus, e.dsigma_a)[1]
        assert (lift > 0) == (e.conditions["24b"] > 0)
