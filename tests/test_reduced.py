"""Reduced dynamics: closed form vs (15)-(16), M(theta_b) = 1, and the reduced hybrid simulation."""
import numpy as np
import pytest
from scipy.integrate import cumulative_trapezoid

from walkover.theory.reduced import simulate_reduced, terms, virtual_mass, virtual_potential


@pytest.mark.parametrize("name", ["gait_j1", "gait_j2", "gait_uphill", "gait_lc"])
def test_closed_form_M_V_equal_integrals_of_psi(name, request):
    g = request.getfixturevalue(name)
    th = np.linspace(0, g.theta_b, 6001)
    q, dq, ddq = g.curve.derivatives(th)
    _, _, psi1, psi2 = terms(g.params, q, dq, ddq)
    M16 = np.exp(-2 * cumulative_trapezoid(psi2, th, initial=0))  # (16a)
    V16 = -cumulative_trapezoid(psi1 * M16, th, initial=0)  # (16b)
    M = virtual_mass(g.params, q[:, 1], q[0, 1])
    V = virtual_potential(g.params, th, q)
    assert np.allclose(M, M16, rtol=2e-4)
    assert np.allclose(V, V16, atol=2e-4 * np.abs(V).max())


@pytest.mark.parametrize("name", ["gait_j1", "gait_uphill", "gait_lc"])
def test_virtual_mass_is_one_at_impact_for_symmetric_gaits(name, request):
    g = request.getfixturevalue(name)
    assert virtual_mass(g.params, g.q[-1, 1], g.q[0, 1])[0] == pytest.approx(1.0, abs=1e-12)


@pytest.mark.parametrize("name", ["gait_j1", "gait_j2", "gait_uphill"])
def test_reduced_simulation_converges_to_predicted_fixed_point_at_predicted_rate(name, request):
    g = request.getfixturevalue(name)
    th = np.linspace(0, g.theta_b, 4001)
    q, dq, ddq = g.curve.derivatives(th)
    _, _, psi1, psi2 = terms(g.params, q, dq, ddq)
    run = simulate_reduced(th, psi1, psi2, g.delta, theta_dot_0=1.15 * g.delta * g.theta_dot_b, steps=14)
    assert not run.fell
    w = run.theta_dot_b
    assert w[-1] == pytest.approx(g.theta_dot_b, rel=1e-4)
    dev = w**2 - g.theta_dot_b**2
    ratios = dev[1:4] / dev[:3]
    assert np.allclose(ratios, g.eigenvalue, atol=0.01)
    periods = np.diff(run.impact_times)
    assert periods[-1] == pytest.approx(g.period, rel=1e-3)


def test_reduced_simulation_falls_back_without_energy(gait_j1):
    g = gait_j1
    th = np.linspace(0, g.theta_b, 2001)
    _, _, psi1, psi2 = terms(g.params, *g.curve.derivatives(th))
    assert simulate_reduced(th, psi1, psi2, g.delta, theta_dot_0=0.3, steps=3).fell
