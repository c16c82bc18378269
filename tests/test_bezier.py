"""The Bezier HZD design of Section XI against the VCG: its gaits are polynomials of the chosen phase, meet
the literature's coefficient relations of hybrid invariance, pass the same checks and walk in MuJoCo;
and the VCG's gaits need not be a graph over that phase (the paper's point)."""
import math
from math import comb

import numpy as np
import pytest
from command_line import walkover

from walkover.gait.checks import check_gait
from walkover.synthesis.problem import PHASES, REGULARITY
from walkover.synthesis.synthesize import InitialGuess, SynthesisError, synthesize
from walkover.theory.model import velocity_relabel
from walkover.theory.params import Params
from walkover.theory.vcg import Coordinates
from walkover.workflows.comparison import representable


def _bernstein(tau, degree):
    return np.column_stack([comb(degree, j) * tau**j * (1 - tau) ** (degree - j) for j in range(degree + 1)])


@pytest.fixture(scope="module")
def bezier45():
    return synthesize(Params(), 45.0, "J1", scheme="bezier")


@pytest.fixture(scope="module")
def vcg45():
    return synthesize(Params(), 45.0, "J1")


def test_a_bezier_gait_is_a_polynomial_of_its_phase_with_the_literatures_impact_relations(bezier45):
    """q2 is a polynomial of degree M in tau = (q1 - q1+) / (q1- - q1+) (fitted on the file's 801 samples, which
    went through the gait file's smoothing), alpha_0 = q2+, alpha_M = q2-, and the impact map sends the slope
    M (alpha_M - alpha_{M-1}) / T before impact to M (alpha_1 - alpha_0) / T after it (hybrid invariance)."""
    g, M = bezier45, bezier45.solver["degree"]
    assert M == 5 and g.solver["phase"] == "stance" and g.name == "beta45-J1-bezier5"
    q1, q2 = g.q[:, 0], g.q[:, 1]
    T = q1[-1] - q1[0]
    tau = (q1 - q1[0]) / T
    alpha = np.linalg.lstsq(_bernstein(tau, M), q2, rcond=None)[0]
    assert np.abs(_bernstein(tau, M) @ alpha - q2).max() < 2e-4
    assert alpha[0] == pytest.approx(q2[0], abs=2e-4) and alpha[-1] == pytest.approx(q2[-1], abs=2e-4)
    before = np.array([1.0, M * (alpha[-1] - alpha[-2]) / T])
    after = velocity_relabel(g.relabel) @ g.model.Omega(g.q[-1]) @ before
    assert after[1] / after[0] == pytest.approx(M * (alpha[1] - alpha[0]) / T, rel=2e-3)


def test_the_bezier_gait_is_regular_by_its_inequality_and_passes_every_check(bezier45):
    """Regularity (12), dt/dtau != 0 for the VCG clock t(q), is constraint (i) of Section XI here: the clock
    advances at no less than REGULARITY of its mean rate (the NLP holds it at its points)."""
    g = bezier45
    c = Coordinates(g.params, g.f_sign)
    t = c.t(g.q) - c.t(g.q[0])[0]
    tau = (g.q[:, 0] - g.q[0, 0]) / (g.q[-1, 0] - g.q[0, 0])
    rate = np.gradient(t, tau) / g.theta_b
    assert rate.min() > 0.95 * REGULARITY
    assert check_gait(g).passed


def test_the_bezier_gait_walks_in_mujoco_at_its_predicted_cycle(bezier45):
    from walkover.physics.runner import run
    from walkover.validation.evaluate import evaluate, start_speed

    out = evaluate(bezier45, run(bezier45, 12, initial_theta_dot=start_speed(bezier45, 0.15)))
    assert out["passed"], [c for c in out["checks"] if not c["passed"]]


def test_at_the_same_tangent_bound_both_methods_share_the_eigenvalue_and_the_vcg_is_shorter(bezier45, vcg45):
    """J1 drives both to the edge of Proposition 2's band, where delta and M(theta_b), hence the eigenvalue,
    depend on the tangent alone; the VCG, searching every regular VHC, finds the shorter curve."""
    assert bezier45.tangent_deg == pytest.approx(vcg45.tangent_deg, abs=0.05)
    assert bezier45.eigenvalue == pytest.approx(vcg45.eigenvalue, rel=1e-3)

    def length(g):
        return float(np.sum(np.linalg.norm(np.diff(g.q, axis=0), axis=1)))

    assert length(vcg45) < length(bezier45)


def test_the_vcg_gait_turns_back_in_the_stance_phase_which_a_bezier_design_cannot(vcg45, bezier45):
    """The paper's point (Section XI): the walkover's q1 reverses twice along the VCG's optimum, so no Bezier
    design over the stance-leg angle can represent it; its bisector q1 + q2/2 runs one way and carries a
    degree-5 fit to a few hundredths of a radian."""
    rep = representable(vcg45, 5)
    assert not rep["stance"]["monotone"] and rep["stance"]["turns"] == 2
    assert rep["bisector"]["monotone"] and rep["bisector"]["fit_error_rad"] < 0.1
    assert representable(bezier45, 5)["stance"]["monotone"]


def test_the_bisector_phase_is_a_choice_of_the_design():
    g = synthesize(Params(), 45.0, "J1", scheme="bezier", phase="bisector")
    assert g.solver["phase"] == "bisector" and g.name.endswith("-bezier5-bisector")
    xi = g.q[:, 0] + PHASES["bisector"] * g.q[:, 1]
    assert np.all(np.diff(xi) < 0) and check_gait(g).passed


def test_a_start_shape_keeps_the_ends_and_their_slopes():
    """InitialGuess.bump: sin(pi tau) sin(k pi tau) terms vanish with their slope at both ends; its derivatives
    agree with finite differences."""
    g = InitialGuess(None, (0.3, -0.2, 0.1))
    tau = np.linspace(0.0, 1.0, 20001)
    assert abs(g.bump(0.0)) < 1e-15 and abs(g.bump(1.0)) < 1e-12
    assert abs(g.bump(0.0, 1)) < 1e-12 and abs(g.bump(1.0, 1)) < 1e-12
    h = tau[1] - tau[0]
    assert np.allclose(np.gradient(g.bump(tau), h)[1:-1], g.bump(tau, 1)[1:-1], atol=1e-6)
    assert np.allclose(np.gradient(g.bump(tau, 1), h)[1:-1], g.bump(tau, 2)[1:-1], atol=1e-5)


def test_the_vcg_finds_the_30_degree_walkover_the_stance_phase_bezier_misses():
    """At beta = 30 the stance-phase Bezier design of degree 5 finds no gait (IPOPT: infeasible), while the
    VCG's does, and that gait is not a graph over the stance angle."""
    with pytest.raises(SynthesisError) as e:
        synthesize(Params(), 30.0, "J1", scheme="bezier")
    assert e.value.code == 4
    assert not representable(synthesize(Params(), 30.0, "J1"), 5)["stance"]["monotone"]


def test_a_biped_bezier_gait_is_a_polynomial_of_its_virtual_leg_and_walks():
    """The three-link biped: q2, q3 are degree-5 polynomials of the normalized stance-leg angle, and the gait
    walks in MuJoCo at its predicted cycle with validate's checks."""
    from walkover.gait.biped_checks import check_biped
    from walkover.physics.biped import walk_biped
    from walkover.synthesis.biped import default_spec, synthesize_biped
    from walkover.validation.evaluate import evaluate_biped

    g = synthesize_biped("threelink", default_spec("threelink"), method="bezier")
    assert g.solver["degree"] == 5 and g.name.endswith("-bezier5")
    q = np.asarray(g.q)
    tau = (q[:, 0] - q[0, 0]) / (q[-1, 0] - q[0, 0])
    alpha = np.linalg.lstsq(_bernstein(tau, 5), q[:, 1:], rcond=None)[0]
    assert np.abs(_bernstein(tau, 5) @ alpha - q[:, 1:]).max() < 1e-9
    assert all(c["passed"] for c in check_biped(g))
    out = evaluate_biped(g, walk_biped(g, 10, start_scale=1.15), 10)
    assert out["passed"], [c for c in out["checks"] if not c["passed"]]


def _cli(*args, cwd):
    return walkover(*args, cwd=cwd, timeout=600)


def test_synth_method_bezier_writes_the_same_gait_file(tmp_path):
    r = _cli("synth", "--beta", "45", "--method", "bezier", "--degree", "6", "--no-budgets", "-o", "b.json",
             cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    from walkover.gait.gait import Gait

    g = Gait.load(tmp_path / "b.json")
    assert g.solver["scheme"] == "bezier" and g.solver["degree"] == 6 and math.isfinite(g.eigenvalue)
    assert _cli("check", "b.json", cwd=tmp_path).returncode == 0


@pytest.mark.parametrize("args,match", [(("--method", "bezier", "--transcription", "spline"), "--transcription"),
                                        (("--degree", "5"), "--degree"), (("--phase", "swing"), "--phase"),
                                        (("--method", "bezier", "--degree", "2"), "degree")])
def test_bezier_options_that_do_not_fit_are_refused(tmp_path, args, match):
    r = _cli("synth", "--beta", "45", "--no-budgets", *args, "-o", "b.json", cwd=tmp_path)
    assert r.returncode == 2 and match in r.stderr and not (tmp_path / "b.json").exists()
