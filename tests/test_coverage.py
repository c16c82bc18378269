"""Synthesis wherever Proposition 2 admits a tangent: eased margins, and the nearest gait to budgets."""
import json
import math
import re

import pytest
from command_line import walkover

from walkover.gait.checks import check_gait
from walkover.gait.gait import Gait
from walkover.gait.specs import Budgets, Margins
from walkover.synthesis.synthesize import SynthesisError, synthesize_robust, synthesize_within_budgets
from walkover.theory.params import Params


def test_the_default_epsilon_is_eased_where_it_cannot_be_met():
    """beta = 65 deg (Table I) admits tangents, but (34) with epsilon = 1 has no solution there: the
    retry at a smaller epsilon finds a gait that passes every check, and says which epsilon it used."""
    gait, _ = synthesize_robust(Params(), 65.0)
    assert check_gait(gait).passed
    assert gait.margins["epsilon"] < 1.0 and "could not be met" in gait.solver["eased"]
    assert 0 < gait.eigenvalue < 1 - Margins().epsilon2


def test_default_budgets_met_by_the_elastic_solve_give_the_hard_retrys_gait():
    """beta = 50 deg (Table I): the budgets cannot be met at epsilon 1 and can at the eased 0.3. With the default
    budgets that retry is the elastic solve (each budget's excess a variable); its least excess is zero, and its gait
    is the hard retry's (the budgets as constraints, as when given on the command line): an exact penalty."""
    budgets = Budgets(max_torque=20.0, min_normal=-3.0)
    soft = synthesize_within_budgets(Params(), 50.0, budgets=budgets, hard=False, ease=True)
    hard = synthesize_within_budgets(Params(), 50.0, budgets=budgets, hard=True, ease=True)
    assert soft.solver["budgets_met"] and hard.solver["budgets_met"]
    assert "excess" in soft.solver and "excess" not in hard.solver  # the two solves are different NLPs
    assert max(abs(v) for v in soft.solver["excess"].values()) < 1e-6
    assert soft.margins["epsilon"] == hard.margins["epsilon"] == 0.3
    assert soft.limits == hard.limits == budgets.to_dict() and soft.name == hard.name  # it claims its budgets
    for key in ("theta_dot_b", "eigenvalue", "period", "delta"):
        assert getattr(soft, key) == pytest.approx(getattr(hard, key), rel=1e-7), key
    assert soft.budgets["tau_peak"] <= 20.0 and soft.budgets["grf_min_normal"] >= -3.0
    assert check_gait(soft).passed


@pytest.mark.slow
def test_an_epsilon_given_is_kept():
    with pytest.raises(SynthesisError) as e:
        synthesize_robust(Params(), 65.0, ease=False)
    assert e.value.code == 4


@pytest.mark.slow
def test_default_budgets_that_cannot_be_met_give_the_nearest_gait_and_explicit_ones_stay_hard(tmp_path):
    out = tmp_path / "g.json"
    r = walkover("synth", "--beta", "55", "-o", str(out), "--json", timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    s = json.loads(r.stdout.strip().splitlines()[-1])
    assert s["budgets_met"] is False and "nearest" in s["file_name"]
    unmet = s["unmet_budgets"]["max_torque"]
    assert unmet["asked"] == 20.0 and unmet["achieved"] == s["tau_peak"] > 20.0 and unmet["unit"] == "N m"
    assert s["tau_peak"] < 0.5 * s["unbudgeted_tau_peak"]  # the elastic solve is far nearer than the plain gait
    assert "budget not met: max_torque asked 20 N m" in r.stdout
    # the try at epsilon 1 that cannot meet them stops where IPOPT would enter its restoration phase and names the
    # budget its last iterate violates, not the row restoration would have given on
    assert re.search(r"epsilon 1, 40 intervals: IPOPT did not converge \(Stopped_At_Restoration_Phase\) for beta=55; "
                     r"binding constraint: torque budget \(violated by [0-9.]+ N m\)", r.stderr), r.stderr[-2000:]
    assert "initial state of q" not in r.stderr
    assert check_gait(Gait.load(str(out))).passed
    hard = tmp_path / "h.json"
    r = walkover("synth", "--beta", "55", "--max-torque", "20", "--min-normal", "-3", "-o", str(hard), timeout=600)
    assert r.returncode == 4 and "binding constraint" in r.stderr and not hard.exists()


@pytest.mark.slow
def test_an_elastic_solve_stopped_with_every_constraint_met_is_the_nearest_gait(tmp_path):
    """beta = 60 deg (Table I): the elastic solve meets every constraint but not IPOPT's optimality tolerance
    by its iteration limit. That iterate is a gait (the excess is a variable of the problem), far nearer the
    budgets than the unbudgeted gait; its torque stays within the budget plus the excess it claims."""
    out = tmp_path / "g.json"
    r = walkover("synth", "--beta", "60", "-o", str(out), "--json", timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    s = json.loads(r.stdout.strip().splitlines()[-1])
    assert s["budgets_met"] is False and s["tau_peak"] < 0.5 * s["unbudgeted_tau_peak"]
    gait = Gait.load(str(out))
    assert check_gait(gait).passed
    excess = gait.solver["excess"]
    assert s["tau_peak"] <= (20.0 + excess["tau_excess"]) * (1 + 1e-2)  # the smoothed curve, between nodes


def test_the_free_aperture_is_no_worse_than_any_fixed_one():
    """--beta auto: the aperture as a decision variable. Its J1 objective is at most that of every fixed
    aperture tried (each solved with the same problem), the choice does not depend on the range around
    it, and the gait passes every check and walks in MuJoCo."""
    from walkover.physics.runner import run
    from walkover.synthesis.synthesize import synthesize, synthesize_best_aperture
    from walkover.validation.evaluate import evaluate

    best = synthesize_best_aperture(Params(), (20.0, 60.0))
    assert 20.0 < best.beta_deg < 60.0 and check_gait(best).passed
    for beta in (30.0, 40.0, 45.0, 50.0, 55.0):
        assert best.solver["objective"] <= synthesize(Params(), beta).solver["objective"] + 1e-9, beta
    assert synthesize_best_aperture(Params(), (30.0, 50.0)).beta_deg == pytest.approx(best.beta_deg, abs=1e-3)
    res = run(best, steps=20, initial_theta_dot=1.15 * best.delta * best.theta_dot_b)
    verdict = evaluate(best, res, perturbed=True)
    assert verdict["passed"], [c for c in verdict["checks"] if not c["passed"]]


@pytest.mark.slow
def test_the_steepest_slope_is_bracketed_to_a_tenth_of_a_degree_and_walks():
    from walkover.physics.runner import run
    from walkover.synthesis.synthesize import synthesize_steepest
    from walkover.validation.evaluate import evaluate

    g = synthesize_steepest(Params(), 45.0)
    lo, hi = g.solver["steepest_slope_bracket_deg"]
    assert g.params.slope_deg == lo and 0 < hi - lo <= 0.1 and check_gait(g).passed
    assert [t["walkable"] for t in g.solver["slope_search"] if t["slope_deg"] == hi] == [False]
    with pytest.raises(SynthesisError):
        synthesize_robust(Params(slope_deg=lo + 0.5), 45.0, ease=False)
    res = run(g, steps=20, initial_theta_dot=1.15 * g.delta * g.theta_dot_b)
    verdict = evaluate(g, res, perturbed=True)
    assert verdict["passed"] and not res.fell, [c for c in verdict["checks"] if not c["passed"]]


@pytest.mark.slow
def test_the_steepest_slope_under_the_default_budgets_is_one_interval_of_tries_and_its_gait_walks_within_them():
    """With the default budgets held hard, the search's record is one interval from level ground (every slope it
    calls walkable below every one it does not), the bracket is a tenth of a degree, a slope 0.5 deg steeper has no
    gait within the same budgets, and MuJoCo walks the steepest gait with its re-checked torque and normal force."""
    from walkover.physics.runner import run
    from walkover.synthesis.synthesize import DEFAULT_BUDGETS, synthesize_steepest
    from walkover.validation.evaluate import evaluate

    g = synthesize_steepest(Params(), 45.0, budgets=DEFAULT_BUDGETS)
    lo, hi = g.solver["steepest_slope_bracket_deg"]
    walkable = [t["slope_deg"] for t in g.solver["slope_search"] if t["walkable"]]
    unwalkable = [t["slope_deg"] for t in g.solver["slope_search"] if not t["walkable"]]
    assert max(walkable) == lo == g.params.slope_deg < hi == min(unwalkable) and hi - lo <= 0.1
    assert g.solver["budgets_met"] and check_gait(g).passed
    assert g.budgets["tau_peak"] <= DEFAULT_BUDGETS.max_torque and g.budgets["grf_min_normal"] >= DEFAULT_BUDGETS.min_normal
    with pytest.raises(SynthesisError):
        synthesize_within_budgets(Params(slope_deg=lo + 0.5), 45.0, budgets=DEFAULT_BUDGETS, hard=True)
    res = run(g, steps=20, initial_theta_dot=1.15 * g.delta * g.theta_dot_b)
    verdict = evaluate(g, res, perturbed=True)
    assert verdict["passed"] and not res.fell, [c for c in verdict["checks"] if not c["passed"]]


@pytest.mark.slow  # the default run's longest test; the 155 deg B-spline gait walks there
def test_proposition_2s_sliver_has_gaits_on_the_b_splines_that_walk_in_mujoco():
    """beta = 140 deg lies in Proposition 2's sliver (tangents 278.75-286.25 deg for Table I). The collocation's
    smoothed curve misses the re-checks there; the same problem on the B-splines of the graph formulation gives a
    gait that passes every check, with its tangent inside the band, and MuJoCo walks it to the predicted cycle."""
    import math

    from walkover.physics.runner import run
    from walkover.theory.vcg import admissible_tangents
    from walkover.validation.evaluate import evaluate, start_speed

    with pytest.raises(SynthesisError) as e:
        synthesize_robust(Params(), 140.0, ease=False)
    assert e.value.code == 4
    gait, _ = synthesize_robust(Params(), 140.0, ease=False, fallback="spline")
    assert gait.solver["scheme"] == "spline" and "legendre collocation found no gait" in gait.solver["fallback"]
    assert check_gait(gait).passed
    (lo, hi), = admissible_tangents(Params(), math.radians(140.0)).degrees()
    assert lo <= gait.tangent_deg <= hi
    res = run(gait, steps=30, initial_theta_dot=start_speed(gait, 0.05))
    assert not res.fell and res.steps_completed == 30
    ev = evaluate(gait, res)
    assert ev["measured"]["theta_dot_b"] == pytest.approx(gait.theta_dot_b, rel=2e-3)
    assert ev["measured"]["eigenvalue"] == pytest.approx(gait.eigenvalue, abs=0.02)
    assert ev["passed"], [c for c in ev["checks"] if not c["passed"]]


@pytest.mark.slow
def test_synth_falls_back_to_the_b_splines_only_when_no_transcription_is_named(tmp_path):
    out = tmp_path / "g.json"
    r = walkover("synth", "--beta", "140", "--no-budgets", "-o", str(out), timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    assert "note: legendre collocation found no gait" in r.stdout
    assert Gait.load(out).solver["scheme"] == "spline"
    r = walkover("synth", "--beta", "140", "--no-budgets", "--transcription", "legendre", "-o", str(tmp_path / "h.json"),
                 timeout=600)
    assert r.returncode == 4 and not (tmp_path / "h.json").exists()


def test_lc_04_at_70_deg_has_a_gait_from_the_energy_envelopes_path_and_it_walks_to_its_cycle():
    """At 70 deg for lc = 0.4 the cubic start finds no gait on either transcription; the envelope's path of least
    V (theory.envelope), smoothed, starts IPOPT near the curves that can meet (34). The gait passes every check and
    its tangent lies in Proposition 2's band. It sweeps q2 fast near its middle and end, so the run's default
    timestep is finer than 0.5 ms (physics.arguments.default_timestep), and MuJoCo walks it to the predicted
    fixed point and eigenvalue."""

    from walkover.physics.arguments import default_timestep
    from walkover.synthesis.synthesize import ENVELOPE_SPANS, envelope_start, synthesize

    params = Params(lc=0.4)
    guess = envelope_start(params, 70.0)
    gait = synthesize(params, 70.0, "J1", "auto", nodes=ENVELOPE_SPANS[0], margins=Margins(epsilon=0.1), scheme="spline",
                      guess=guess)
    assert default_timestep(gait) < 5e-4
    _passes_check_and_walks_to_its_cycle(gait, params, steps=6)


def _passes_check_and_walks_to_its_cycle(gait, params, steps):
    """The gait passes check_gait, its tangent lies in Proposition 2's band, and MuJoCo walks it from 5 % off the
    cycle to the predicted fixed point and eigenvalue."""
    from walkover.physics.runner import run
    from walkover.theory.vcg import admissible_tangents
    from walkover.validation.evaluate import evaluate, start_speed

    assert check_gait(gait).passed
    (lo, hi), = admissible_tangents(params, math.radians(gait.beta_deg)).degrees()
    assert lo <= gait.tangent_deg <= hi
    res = run(gait, steps=steps, initial_theta_dot=start_speed(gait, 0.05))
    assert not res.fell and res.steps_completed == steps
    ev = evaluate(gait, res)
    assert ev["measured"]["theta_dot_b"] == pytest.approx(gait.theta_dot_b, rel=1e-4)
    assert ev["measured"]["eigenvalue"] == pytest.approx(gait.eigenvalue, abs=0.01)


def test_table_i_at_70_deg_has_no_gait_that_keeps_the_hip_off_the_ground():
    """Kept 5 cm above the ground (the default hip floor), the hip leaves Table I no energy margin at 70 deg (the
    envelope's bound is negative), so synth says no gait exists (exit 3) before any solve, instead of trying every
    retry."""
    from walkover.synthesis import ocp

    solves = []
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(ocp.TranscribedNlp, "solve", lambda *a, **k: solves.append(a))
        with pytest.raises(SynthesisError) as e:
            synthesize_robust(Params(), 70.0, fallback="spline")
    assert e.value.code == 3 and "hip 0.05 m above the ground" in str(e.value) and not solves


def test_a_gait_whose_hip_dips_below_its_claimed_floor_fails_check(gait_j1):
    """check_gait recomputes the hip's least height along the curve against the floor the file claims."""
    from dataclasses import replace as copy

    low = min(gait_j1.model.hip_heights(gait_j1.q))
    assert check_gait(gait_j1).passed and low > Margins().hip_floor
    claims = copy(gait_j1, margins={**gait_j1.margins, "hip_floor": low + 0.01})
    failed = [i.name for i in check_gait(claims).items if not i.passed]
    assert len(failed) == 1 and "hip above the claimed floor" in failed[0]


@pytest.mark.slow
def test_synth_reaches_70_deg_for_lc_04_and_tries_everything_for_table_i_in_the_papers_w():
    """The whole retry chain at 70 deg: lc = 0.4 ends on the envelope's start with epsilon eased to 0.1; with the
    paper's W (no hip floor) Table I exits 4 after every try, its message giving the envelope's bound."""
    gait, _ = synthesize_robust(Params(lc=0.4), 70.0, fallback="spline")
    assert check_gait(gait).passed and gait.margins["epsilon"] <= 0.3 and "envelope" in gait.solver["start"]
    with pytest.raises(SynthesisError) as e:
        synthesize_robust(Params(), 70.0, margins=Margins(hip_floor=0.0), fallback="spline")
    assert e.value.code == 4 and "the energy envelope" in str(e.value)


def test_a_curve_that_801_samples_cannot_hold_is_written_on_3201_and_walks_to_its_cycle():
    """beta = 155 deg (Table I, Proposition 2's sliver): the B-spline solve converges, but its curve smoothed on
    the gait file's 801 samples misses a re-check, so synthesis smooths the same solution on FINE_SAMPLES. That
    gait passes every check, the 801-sample one does not, and MuJoCo walks it to its predicted cycle."""
    import walkover.synthesis.synthesize as S
    from walkover.physics.runner import run
    from walkover.validation.evaluate import evaluate, start_speed

    gait, sol = S.synthesize_robust(Params(), 155.0, scheme="spline")
    assert gait.solver["samples"] == S.FINE_SAMPLES and check_gait(gait).passed
    pr, _ = S._feasibility(Params(), 155.0, "physical")
    coarse = S._smoothed_gait(Params(), 155.0, "J1", math.radians(gait.tangent_deg), "physical", pr, sol,
                              Margins(**gait.margins), S.N_SAMPLES)
    assert not check_gait(coarse).passed
    res = run(gait, steps=30, initial_theta_dot=start_speed(gait, 0.01))
    assert not res.fell and res.steps_completed == 30
    ev = evaluate(gait, res)
    assert ev["measured"]["theta_dot_b"] == pytest.approx(gait.theta_dot_b, rel=2e-3)


def test_the_sliver_at_125_deg_has_a_gait_from_the_energy_envelopes_path_that_walks_to_its_cycle():
    """At 125 deg Table I admits tangents in a 5 deg band near 283 deg, where the cubic start finds no gait on
    either transcription. The envelope's path of least V (theory.envelope), kept 5 cm above the ground, starts
    IPOPT on 36 spans: the gait passes every check, its tangent lies in the band, and MuJoCo walks it to the
    predicted fixed point and eigenvalue."""
    from walkover.synthesis.synthesize import ENVELOPE_SPANS, envelope_start, synthesize

    params = Params()
    gait = synthesize(params, 125.0, "J1", "auto", nodes=ENVELOPE_SPANS[0], scheme="spline",
                      guess=envelope_start(params, 125.0))
    assert min(gait.model.hip_heights(gait.q)) >= Margins().hip_floor
    _passes_check_and_walks_to_its_cycle(gait, params, steps=12)


def test_the_hip_floor_is_a_row_of_the_nlp_and_names_itself_with_its_unit_where_it_binds():
    """The sliver gait at 125 deg brings its hip down to about 0.11 m. Asked to keep it 0.15 m up, IPOPT, from the
    same start, finds the problem infeasible and names the hip floor, in metres; without the row it would return
    a curve that only the re-check catches."""
    from walkover.synthesis.synthesize import ENVELOPE_SPANS, envelope_start, synthesize

    params = Params()
    with pytest.raises(SynthesisError) as e:
        synthesize(params, 125.0, "J1", "auto", nodes=ENVELOPE_SPANS[0], scheme="spline",
                   guess=envelope_start(params, 125.0), margins=Margins(hip_floor=0.15))
    assert e.value.code == 4
    assert re.search(r"binding constraint: hip floor \(violated by [0-9.e+-]+ m\)", str(e.value))


@pytest.mark.slow
def test_the_sliver_at_120_deg_needs_72_spans_from_the_envelopes_path_and_walks():
    """At 120 deg the curve IPOPT finds from the envelope's path on 36 spans misses its re-checks after smoothing
    (VCG residual 0.006); on 72 spans, the second of synth's span counts, it passes every check and walks."""
    from walkover.physics.runner import run
    from walkover.synthesis.synthesize import ENVELOPE_SPANS, envelope_start, synthesize
    from walkover.validation.evaluate import evaluate, start_speed

    params = Params()
    guess = envelope_start(params, 120.0)
    with pytest.raises(SynthesisError) as e:
        synthesize(params, 120.0, "J1", "auto", nodes=ENVELOPE_SPANS[0], scheme="spline", guess=guess)
    assert e.value.code == 4 and e.value.details.get("after_smoothing")
    gait = synthesize(params, 120.0, "J1", "auto", nodes=ENVELOPE_SPANS[1], scheme="spline", guess=guess)
    assert check_gait(gait).passed and min(gait.model.hip_heights(gait.q)) >= Margins().hip_floor
    res = run(gait, steps=12, initial_theta_dot=start_speed(gait, 0.05))
    assert not res.fell and res.steps_completed == 12
    assert evaluate(gait, res)["measured"]["theta_dot_b"] == pytest.approx(gait.theta_dot_b, rel=1e-4)


def test_the_free_tangents_starts_lie_in_proposition_2s_band_and_are_never_repeated():
    """Three starts inside the band where it is wide; where Proposition 2 admits a single tangent (Table I at 110
    deg, the sliver's first aperture) one start, since three solves from the same point fail alike."""
    from walkover.synthesis.synthesize import free_tangent_starts
    from walkover.theory.vcg import admissible_tangents, endpoint_data

    for beta_deg, count in ((45.0, 3), (110.0, 1)):
        beta = math.radians(beta_deg)
        adm = admissible_tangents(Params(), beta)
        starts = free_tangent_starts(adm)
        assert len(starts) == count, (beta_deg, starts)
        lo, hi = max(adm.intervals, key=lambda ab: ab[1] - ab[0])
        assert all(lo <= phi <= hi for phi in starts)
        assert all(endpoint_data(Params(), beta, phi).admissible for phi in starts)  # (23)-(24) hold at each
