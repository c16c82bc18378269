"""Buildable gaits: budgets on the limit cycle, GRF-aware synthesis, a walkover that needs no pin."""
import json
import subprocess
import sys

import numpy as np
import pytest

from walkover.checks import check_gait
from walkover.params import Params
from walkover.runner import run
from walkover.synthesis import Budgets, Margins, synthesize, synthesize_pin_free
from walkover.validation import evaluate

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
    out = tmp_path / "g.json"
    r = subprocess.run([sys.executable, "-m", "walkover", "synth", "--beta", "45", "--max-torque", "0.5", "-o", str(out),
                        "--json"], capture_output=True, text=True, timeout=300)
    assert r.returncode == 4 and "binding constraint: torque budget" in r.stderr and not out.exists()
    assert json.loads(r.stdout.strip().splitlines()[-1])["binding"] == "torque budget"
