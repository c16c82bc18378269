"""Buildable gaits: budgets on the limit cycle, GRF-aware synthesis, a walkover that needs no pin."""
import json
import re

import numpy as np
import pytest
from command_line import walkover

from walkover.gait.checks import check_gait
from walkover.physics.runner import run
from walkover.synthesis.synthesize import Budgets, Margins, synthesize, synthesize_pin_free
from walkover.theory.params import Params
from walkover.validation.evaluate import evaluate

KEYS = ("tau_peak", "grf_min_normal", "grf_max_friction_ratio", "impact_friction_ratio", "trailing_foot_lifts",
        "clearance_min")


def converged_extremes(res, steps_back=2):
    """Peak |tau|, min normal force and max friction ratio measured by MuJoCo over the last steps."""
    t0 = res.impacts[-1 - steps_back].time
    sel = (res.t > t0 + 1e-3) & (res.t < res.impacts[-1].time - 1e-3)
    fn, ft = res.grf[sel, 1], res.grf[sel, 0]
    return np.abs(res.tau[sel]).max(), fn.min(), (np.abs(ft) / fn).max() if fn.min() > 0 else np.inf


def test_every_gait_reports_its_budgets(gait_j1):
    for k in KEYS:
        assert k in gait_j1.budgets
    assert gait_j1.budgets["grf_min_normal"] < 0  # the paper's J1 gait needs the pin to pull
    assert gait_j1.budgets["trailing_foot_lifts"]


@pytest.fixture(scope="module")
def budgeted():
    return synthesize(Params(), 40.0, "J1", budgets=Budgets(max_torque=20.0, min_normal=-3.0))


def test_budgeted_gait_honours_budgets_in_mujoco(budgeted, gait_j1):
    g = budgeted
    assert check_gait(g).passed  # (19) and every specification after smoothing, budgets included (G.D)
    res = run(g, steps=10)
    tau, fn_min, _ = converged_extremes(res)
    assert tau <= 20.0 * 1.01 and fn_min >= -3.0 - 0.01 * g.model.weight  # measured independently by MuJoCo
    assert tau < gait_j1.budgets["tau_peak"] / 5  # far below the plain J1 gait


def test_the_budgets_hold_at_the_ends_of_the_cycle_too():
    """At 20 deg (Table I) the budgeted gait's torque peaks at theta_b, the collocation's last node, where no
    collocation point lies: the budget's rows there keep the smoothed gait within 20 N m on the default 40
    intervals, as MuJoCo measures it up to the impact."""
    from walkover.theory.cycle import cycle_profile

    g = synthesize(Params(), 20.0, "J1", budgets=Budgets(max_torque=20.0, min_normal=-3.0))
    tau = np.abs(cycle_profile(g).tau)
    assert g.solver["nodes"] == 40 and tau.max() <= 20.0 and tau.argmax() == len(tau) - 1
    measured, fn_min, _ = converged_extremes(run(g, steps=10))
    assert measured <= 20.0 * 1.01 and fn_min >= -3.0 - 0.01 * g.model.weight


def test_budgeted_and_plain_gaits_get_distinct_names(budgeted):
    plain = synthesize(Params(), 40.0, "J1")
    assert plain.name == "beta40-J1" and budgeted.name == "beta40-J1-tau20-fn-3"


@pytest.fixture(scope="module")
def pin_free():
    return synthesize_pin_free(Params(), friction=0.6)


def test_pin_free_gait_on_the_reduced_model(pin_free):
    b = pin_free.budgets
    assert b["grf_min_normal"] > 0 and b["grf_max_friction_ratio"] <= 0.6 and b["impact_friction_ratio"] <= 0.6
    assert b["trailing_foot_lifts"] and 0 < pin_free.eigenvalue < 1
    assert check_gait(pin_free).passed


def test_pin_free_gait_never_needs_the_pin_in_mujoco(pin_free):
    res = run(pin_free, steps=8)
    ev = evaluate(pin_free, res, perturbed=False)
    assert ev["steps_completed"] == 8 and not res.fell
    _, fn_min, ratio = converged_extremes(res)
    assert fn_min > 0.5 * pin_free.budgets["grf_min_normal"] and ratio <= 0.6 * 1.02  # the pin only pushes
    assert all(i.impulse[1] > 0 and abs(i.impulse[0]) <= 0.6 * i.impulse[1] for i in res.impacts)


def test_margin_cost_raises_the_normal_force_floor():
    base = synthesize(Params(), 30.0, "J1", margins=Margins(epsilon=0.1), budgets=Budgets(min_normal=0.0))
    best = synthesize(Params(), 30.0, "margin", margins=Margins(epsilon=0.1), budgets=Budgets(min_normal=0.0))
    assert best.budgets["grf_min_normal"] > base.budgets["grf_min_normal"] + 0.5


def test_infeasible_budget_exits_4_naming_the_binding_constraint(tmp_path):
    # the tangent searched as synth does by default: which row ends a failed solve most violated depends on IPOPT's
    # path, and from a fixed tangent of 160 deg it ends with the budgets met and the dynamics not
    out = tmp_path / "g.json"
    r = walkover("synth", "--beta", "45", "--max-torque", "0.5", "-o", str(out), "--json", timeout=300)
    assert r.returncode == 4 and "binding constraint: torque budget" in r.stderr and not out.exists()
    # the amount, with its unit: at the failed solve's end, or, where IPOPT's infeasibility heuristics stopped it
    # with every budget row met, on the unbudgeted gait
    assert re.search(r"torque budget \(violated by [0-9.e+-]+ N m( on the gait without budgets)?\)", r.stderr)
    assert json.loads(r.stdout.strip().splitlines()[-1])["binding"] == "torque budget"


# --- walking on MuJoCo's frictional contact, no pin ---

FRICTION_STEPS = 12  # frictional contact steps at 1e-4 s, below real time: 12 steps keep the suite within its minutes


@pytest.fixture(scope="module")
def pin_free_on_friction(pin_free):
    return run(pin_free, steps=FRICTION_STEPS, contact="friction", mu=0.8)


def test_pin_free_gait_walks_on_frictional_contact_to_the_predicted_cycle(pin_free, pin_free_on_friction):
    res = pin_free_on_friction
    ev = evaluate(pin_free, res, perturbed=False)
    assert res.steps_completed == FRICTION_STEPS and not res.fell
    assert abs(ev["measured"]["theta_dot_b"] / pin_free.theta_dot_b - 1) < 0.005
    assert abs(ev["measured"]["period"] / pin_free.period - 1) < 0.01
    c = ev["contact"]
    assert c["max_slip"] < 1e-3 and c["max_stance_lift"] < 1e-5  # the foot neither slides nor lifts
    assert ev["passed"], [x for x in ev["checks"] if not x["passed"]]
    assert all(i.trailing_foot_vz > 0 for i in res.impacts)


def test_frictional_contact_force_equals_the_pin_force_over_a_step(pin_free):
    """Leg 1 stance, first step: MuJoCo's contact force against the pin's, at equal phase."""
    pin = run(pin_free, steps=1, sample_every=1)
    fr = run(pin_free, steps=1, contact="friction", mu=0.8, sample_every=1)
    theta = np.linspace(0.05, 0.95, 19) * pin_free.theta_b
    a_, b_ = (r.t < r.impacts[0].time - 1e-3 for r in (pin, fr))  # the step only, theta rising
    for k in (0, 1):
        a = np.interp(theta, pin.theta[a_], pin.grf[a_, k])
        b = np.interp(theta, fr.theta[b_], fr.grf[b_, k])
        assert np.abs(a - b).max() < 0.03 * pin_free.model.weight
    assert abs(fr.impacts[0].theta_dot_minus / pin.impacts[0].theta_dot_minus - 1) < 0.005


def test_pin_free_gait_slips_when_friction_is_below_its_need(pin_free):
    need = pin_free.budgets["grf_max_friction_ratio"]
    res = run(pin_free, steps=3, contact="friction", mu=0.5 * need)
    assert res.fell and "slid" in res.fall_reason and res.max_slip > 0.04


def test_the_frictional_c_step_loop_takes_the_python_loops_steps(pin_free, gait_j1):
    """The C step loop on frictional contact (contact force, the trailing foot's contact coming back, slip and lift)
    against the Python loop with the same native controller: the same physics steps, impacts and falls."""
    from walkover.physics.native import library

    if library() is None or not library().stepping:
        pytest.skip("no C compiler or no libmujoco to link: the Python loop is the only one")
    need = pin_free.budgets["grf_max_friction_ratio"]
    for gait, mu, steps in ((pin_free, 0.8, 2), (pin_free, 0.5 * need, 3), (gait_j1, 0.8, 2)):
        a, b = (run(gait, steps=steps, contact="friction", mu=mu, native=n) for n in (True, "callback"))
        assert a.physics_steps == b.physics_steps and (a.fell, a.fall_reason) == (b.fell, b.fall_reason)
        assert [i.theta_dot_minus for i in a.impacts] == [i.theta_dot_minus for i in b.impacts]
        assert (a.max_slip, a.max_stance_lift) == (b.max_slip, b.max_stance_lift)
        for x, y in zip(a.impacts, b.impacts):
            assert (x.contact_lost, x.stance_lift, x.foot_drift) == (y.contact_lost, y.stance_lift, y.foot_drift)
            assert x.grf_min_normal == pytest.approx(y.grf_min_normal, rel=1e-12, abs=1e-12)
        for f in ("q", "qd", "tau", "h", "hip", "swing_foot"):
            assert np.array_equal(getattr(a, f), getattr(b, f)), f
        assert np.allclose(a.grf, b.grf, rtol=1e-12, atol=1e-12)


def test_gait_that_needs_the_pin_loses_its_footing_on_frictional_contact(gait_j1):
    assert gait_j1.budgets["grf_min_normal"] < 0  # the pin must pull
    res = run(gait_j1, steps=3, contact="friction", mu=0.8)
    ev = evaluate(gait_j1, res, perturbed=False)
    assert res.fell and res.fall_reason.startswith("stance foot") and res.steps_completed == 0 and not ev["passed"]
    assert ev["contact"]["max_stance_lift"] > 1e-3 or ev["contact"]["max_slip"] > 0.04


def test_synth_defaults_to_budgets_an_order_of_magnitude_below_plain_j1(tmp_path):
    def synth(*extra):
        out = tmp_path / f"g{len(extra)}.json"
        r = walkover("synth", "--beta", "45", *extra, "-o", str(out), "--json", timeout=300)
        assert r.returncode == 0, r.stderr
        return json.loads(r.stdout.strip().splitlines()[-1])

    default, plain = synth(), synth("--no-budgets")
    assert default["limits"]["max_torque"] == 20.0 and default["limits"]["min_normal"] == -3.0
    assert default["tau_peak"] <= 20.0 and default["grf_min_normal"] >= -3.0
    assert plain["limits"]["max_torque"] is None
    assert default["tau_peak"] <= plain["tau_peak"] / 10 and -default["grf_min_normal"] <= -plain["grf_min_normal"] / 10


def test_no_budgets_with_a_budget_is_refused(tmp_path):
    r = walkover("synth", "--beta", "45", "--no-budgets", "--max-torque", "9", "-o", str(tmp_path / "g.json"), timeout=300)
    assert r.returncode == 2 and "contradicts" in r.stderr and not (tmp_path / "g.json").exists()
