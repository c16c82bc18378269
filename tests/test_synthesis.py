"""Synthesis meets G.A-G.C after smoothing, across apertures, slopes and parameter sets."""
import math

import numpy as np
import pytest

from walkover.gait.checks import check_gait
from walkover.synthesis.synthesize import SynthesisError, synthesize
from walkover.theory.params import Params
from walkover.theory.vcg import endpoint_data, proposition1

GAITS = ["gait_j1", "gait_j2", "gait_uphill", "gait_lc", "gait_paper"]


@pytest.mark.parametrize("name", GAITS)
def test_gait_meets_specifications_after_smoothing(name, request):
    g = request.getfixturevalue(name)
    report = check_gait(g)
    assert report.passed, report.text()
    assert 0 < g.eigenvalue < 1 and g.delta > 0
    th = np.linspace(0, g.theta_b, 8001)[1:-1]
    q = g.curve.sigma(th)
    heights = np.array([g.model.swing_foot_height(x) for x in q[::10]])
    assert heights.min() > 0  # swing foot above the ground between impacts
    assert np.all(q[:, 0] > 0) and np.all(q[:, 0] < math.pi)


@pytest.mark.parametrize("name", ["gait_j1", "gait_j2", "gait_uphill"])
def test_free_horizon_of_optimizer_matches_closed_form_theta_b(name, request):
    g = request.getfixturevalue(name)
    assert g.solver["theta_b_optimizer"] == pytest.approx(proposition1(g.params, g.beta).theta_b, abs=1e-6)


def test_j2_gives_faster_convergence_than_j1(gait_j1, gait_j2):
    assert gait_j2.eigenvalue < gait_j1.eigenvalue


def test_uphill_gait_has_slope(gait_uphill):
    assert gait_uphill.params.slope_deg == 2.0 and check_gait(gait_uphill).passed


@pytest.mark.parametrize("beta", [30, 40, 50, 60])
def test_apertures_of_fig11(beta):
    g = synthesize(Params(), beta, "J1")
    assert check_gait(g).passed


def test_fixed_tangent_is_honoured():
    g = synthesize(Params(), 45, "J1", tangent=160.0)
    assert g.tangent_deg == pytest.approx(160.0)
    assert check_gait(g).passed


def test_no_gait_when_proposition2_set_is_empty():
    with pytest.raises(SynthesisError) as e:
        synthesize(Params(), 90, "J1")
    assert e.value.code == 3 and "Proposition 2" in str(e.value)


def test_inadmissible_tangent_names_the_condition():
    with pytest.raises(SynthesisError) as e:
        synthesize(Params(), 45, "J1", tangent=250.0)
    ep = endpoint_data(Params(), math.radians(45), math.radians(250.0))
    failing = [k for k, v in ep.conditions.items() if (v <= 0 if k.startswith("23") else v < 0)]
    assert e.value.code == 3 and failing
    assert all(f"({k})" in str(e.value) for k in failing)


def test_impossible_clearance_fails_with_solver_status():
    from walkover.synthesis.synthesize import Margins

    with pytest.raises(SynthesisError) as e:
        synthesize(Params(), 45, "J1", margins=Margins(clearance=3.0))
    assert e.value.code == 4 and "swing-foot clearance" in str(e.value)


@pytest.mark.parametrize("kw,match", [({"beta_deg": 0}, "beta"), ({"cost": "J3"}, "cost"), ({"nodes": 3}, "nodes"),
                                       ({"relabel": "mirror"}, "relabel")])
def test_bad_arguments(kw, match):
    args = {"params": Params(), "beta_deg": 45, **kw}
    with pytest.raises(ValueError, match=match):
        synthesize(**args)


def test_legendre_and_radau_transcriptions_give_the_same_gait(gait_j1):
    """The transcription is a choice, not part of the problem: two schemes converge to one gait."""
    radau = synthesize(Params(), 45.0, "J1", scheme="radau")
    assert radau.solver["transcription"] == "radau collocation"
    assert abs(radau.tangent_deg - gait_j1.tangent_deg) < 0.05
    assert abs(radau.theta_dot_b / gait_j1.theta_dot_b - 1) < 1e-3
    assert abs(radau.eigenvalue - gait_j1.eigenvalue) < 1e-3
    assert np.abs(radau.curve.sigma(gait_j1.theta) - gait_j1.q).max() < 5e-3
