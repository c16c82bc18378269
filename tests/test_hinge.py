"""The exact hinge (`contact="hinge"`): a stance foot with no constraint to solve, against the analytic model and
against MuJoCo's weld (issue #14: physics fast and exact)."""
import numpy as np
import pytest

from walkover.physics.runner import run
from walkover.physics.scene import Walker
from walkover.theory.model import symbolic
from walkover.theory.params import Params
from walkover.validation.evaluate import evaluate, start_speed

ROBOTS = [Params(), Params(lc=0.35, m=0.5, Iz=0.04, l=0.9), Params(slope_deg=2.0)]
rng = np.random.default_rng(11)


@pytest.mark.parametrize("p", ROBOTS)
def test_the_hinge_walker_has_the_pinned_models_mass_matrix_bias_and_reaction(p):
    """Two joints and no constraint: MuJoCo's M and bias are the pinned block of D_e and bias_e, and the hinge's
    reaction (RNE's cfrc_int) is Newton's law on the centre of mass, as the weld's constraint force is."""
    w = Walker.create(p, contact="hinge")
    sym, pv = symbolic(), p.vector()
    assert (w.model.nv, w.model.neq) == (2, 0)
    for _ in range(4):
        q, qd = rng.uniform([0.3, -2.5], [2.8, 2.5]), rng.normal(size=2) * 2
        w.ctrl["hip"] = rng.normal() * 3
        w.place(q, qd, 1, foot_x=rng.uniform(-3, 3))
        assert np.allclose(w.joint_coordinates(), [*q, *qd], atol=1e-12)
        assert np.allclose(w.mass_matrix(), np.array(sym["De"](q, pv))[:2, :2], atol=1e-9)
        assert np.allclose(w.data.qfrc_bias, np.array(sym["bias_e"](q, qd, pv)).ravel()[:2], atol=1e-9)
        qed, qedd = np.r_[w.data.qvel, 0.0, 0.0], np.r_[w.data.qacc, 0.0, 0.0]
        assert np.allclose(w.pin_force(), np.array(sym["newton"](q, qed, qedd, pv)).ravel(), atol=1e-9)


def test_the_hinge_and_the_weld_feel_the_same_force_at_the_same_state():
    """Two independent readings of the stance foot's load: the weld's constraint force (MuJoCo's solver) and the
    hinge's joint reaction (MuJoCo's recursive Newton-Euler)."""
    p = Params()
    hinge, weld = Walker.create(p, contact="hinge"), Walker.create(p)
    for _ in range(4):
        q, qd, tau = rng.uniform([0.3, -2.5], [2.8, 2.5]), rng.normal(size=2), rng.normal() * 3
        for w in (hinge, weld):
            w.ctrl["hip"] = tau
            w.place(q, qd, 1)
        f = hinge.pin_force()
        # the weld's impedance d = 0.9999 leaves (1 - d) of its force to the constraint's regularisation
        assert np.abs(weld.pin_force() - f).max() <= 3e-4 * np.linalg.norm(f)


@pytest.fixture(scope="module")
def walks(gait_j1):
    start = start_speed(gait_j1, 0.15)
    out = {c: run(gait_j1, steps=20, initial_theta_dot=start, contact=c) for c in ("hinge", "pin")}
    return gait_j1, out, evaluate(gait_j1, out["hinge"])


def test_the_j1_gait_walks_on_the_hinge_to_its_cycle_cleanly(walks):
    """Issue #14's clean measurement on the exact pin: the fixed point within 1e-5, the cycle steady to 1e-5 from
    step to step, the eigenvalue within 0.002, MuJoCo's impact equal to (9) to round-off on a foot truly at rest."""
    g, res, ev = walks[0], walks[1]["hinge"], walks[2]
    assert res.steps_completed == 20 and not res.fell and ev["passed"], [c for c in ev["checks"] if not c["passed"]]
    assert ev["measured"]["theta_dot_b"] == pytest.approx(g.theta_dot_b, rel=1e-5)
    w = np.array([i.theta_dot_minus for i in res.impacts[-6:]])
    assert np.abs(np.diff(w)).max() / w.mean() < 1e-5
    assert ev["measured"]["eigenvalue"] == pytest.approx(g.eigenvalue, abs=2e-3)
    assert ev["impact_map_error"] < 1e-9 and ev["mass_matrix_error"] < 1e-9
    # the foot does not move at all, so the paper's still-foot map is the same map
    assert max(i.foot_drift for i in res.impacts) == 0.0
    assert ev["impact_map_error_still_foot"] < 1e-9
    assert ev["grf"]["trailing_foot_lifts_every_impact"] and res.penetrations == 0


def test_the_hinge_walks_the_welds_steps(walks):
    """Same gait, same start: theta_dot at every impact and each step's minimum normal force agree between the
    exact hinge and MuJoCo's soft weld to the weld's softness."""
    hinge, weld = walks[1]["hinge"], walks[1]["pin"]
    for a, b in zip(hinge.impacts, weld.impacts):
        assert a.theta_dot_minus == pytest.approx(b.theta_dot_minus, rel=2e-5)
    periods = [np.diff([i.time for i in r.impacts]) for r in (hinge, weld)]
    assert np.abs(periods[0] - periods[1]).max() < 2e-5  # s, against periods of 0.75 s
    assert [i.grf_min_normal for i in hinge.impacts[1:]] == pytest.approx(
        [i.grf_min_normal for i in weld.impacts[1:]], abs=0.05)


def test_the_hinges_c_step_loop_takes_the_python_loops_steps(gait_j2):
    from walkover.physics.native import library

    if library() is None or not library().stepping:
        pytest.skip("no C compiler or no libmujoco to link: the Python loop is the only one")
    kw = {"steps": 3, "contact": "hinge", "initial_theta_dot": 1.1 * gait_j2.delta * gait_j2.theta_dot_b}
    a, b = run(gait_j2, native=True, **kw), run(gait_j2, native="callback", **kw)
    assert a.physics_steps == b.physics_steps
    assert [(i.theta_dot_minus, i.grf_min_normal, i.grf_max_ratio, i.time) for i in a.impacts] == \
        [(i.theta_dot_minus, i.grf_min_normal, i.grf_max_ratio, i.time) for i in b.impacts]
    for f in ("q", "qd", "tau", "h", "grf", "hip", "swing_foot"):
        assert np.array_equal(getattr(a, f), getattr(b, f)), f


def test_the_hinge_stands_on_leg_one_only():
    from walkover.common.values import BadValue

    w = Walker.create(Params(), contact="hinge")
    with pytest.raises(BadValue, match="leg 1"):
        w.place((1.2, 2.0), (0.0, 0.0), stance=2)
