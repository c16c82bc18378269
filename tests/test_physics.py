"""MuJoCo against the analytic model and the reduced-order predictions (issue: physics validation)."""
import math

import mujoco
import numpy as np
import pytest

from walkover.physics.runner import Push, run
from walkover.physics.scene import Walker
from walkover.theory.model import Acrobot, symbolic
from walkover.theory.params import Params
from walkover.validation.evaluate import evaluate, paper_push, recovery

ROBOTS = [Params(), Params(lc=0.35, m=0.5, Iz=0.04, l=0.9), Params(slope_deg=2.0)]
rng = np.random.default_rng(7)


@pytest.mark.parametrize("p", ROBOTS)
@pytest.mark.parametrize("stance", [1, 2])
def test_mujoco_mass_matrix_and_bias_equal_analytic_model(p, stance):
    w = Walker.create(p)
    sym = symbolic()
    for _ in range(4):
        q = rng.uniform([0.3, -2.5], [2.8, 2.5])
        qd = rng.normal(size=2) * 2
        w.place(q, qd, stance)
        T = w.extended_velocity_map(q)
        assert np.allclose(T.T @ w.mass_matrix() @ T, np.array(sym["De"](q, p.vector())), atol=1e-9)
        # bias: T^T (qfrc_bias + M Tdot qd); Tdot qd is the swing foot's velocity-product acceleration
        Tdot_qd = np.zeros(4)
        if stance == 2:
            eps = 1e-6
            Jf = lambda x, qd=qd: np.array(sym["swing_foot_jac"](x, p.vector())) @ qd  # noqa: E731
            Tdot_qd[[w.qvel.address["x"], w.qvel.address["z"]]] = (Jf(q + eps * qd) - Jf(q - eps * qd)) / (2 * eps)
        lhs = T.T @ (w.data.qfrc_bias + w.mass_matrix() @ Tdot_qd)
        assert np.allclose(lhs, np.array(sym["bias_e"](q, qd, p.vector())).ravel(), atol=1e-7 if stance == 2 else 1e-9)


@pytest.mark.parametrize("p", ROBOTS)
@pytest.mark.parametrize("stance", [1, 2])
def test_joint_coordinates_equal_geometric_reading(p, stance):
    w = Walker.create(p)
    for _ in range(4):
        q, qd = rng.uniform([0.3, -2.5], [2.8, 2.5]), rng.normal(size=2)
        w.place(q, qd, stance, foot_x=rng.uniform(-3, 3))
        gq, gqd = w.coordinates()
        assert np.allclose(gq, q, atol=1e-12) and np.allclose(gqd, qd, atol=1e-12)
        assert np.allclose(w.joint_coordinates(), [*q, *qd], atol=1e-12)


def test_contact_at_the_end_of_the_chain_creeps_at_jdot_qd_over_b():
    """Why Walker.swap_legs exists: MuJoCo's contact acceleration leaves dJ/dt qd out.

    After a step in contact, the foot's normal velocity is (dJ/dt qd)_n / b with b = 2/(d * 2h):
    zero for the root foot, whose position is the slide joints, not zero for the other foot.
    """
    h = 2.5e-4
    b = 2 / (0.9999 * 2 * h)
    for stance in (1, 2):
        w = Walker.create(Params(), timestep=h, contact="friction", integrator="euler")
        w.place([1.45, 0.4], [-0.3, -2.5], stance=stance)
        w.set_foot_contact(stance, True)
        w.set_foot_contact(3 - stance, False)
        m, d = w.model, w.data
        mujoco.mj_Euler(m, d)
        mujoco.mj_forward(m, d)
        J0, qv, qp = w.foot_jacobian(stance), d.qvel.copy(), d.qpos.copy()
        mujoco.mj_integratePos(m, d.qpos, qv, 1e-7)
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        jdot_n = (w.R.T @ ((w.foot_jacobian(stance) - J0) / 1e-7 @ qv))[1]
        d.qpos[:] = qp
        mujoco.mj_forward(m, d)
        vz = (w.R.T @ (w.foot_jacobian(stance) @ d.qvel))[1]
        if stance == 1:
            assert abs(jdot_n) < 1e-9 and abs(vz) < 1e-5  # the soft contact's own residual only
        else:
            assert jdot_n / b > 1e-3 and abs(vz / (jdot_n / b) - 1) < 0.01


@pytest.mark.parametrize("p", ROBOTS)
def test_swapping_legs_keeps_the_physical_state(p):
    """Frictional contact renames the legs at touchdown: every point, velocity and the energy stay put."""
    w = Walker.create(p, contact="friction")
    for _ in range(4):
        w.place(rng.uniform([0.3, -2.5], [2.8, 2.5]), rng.normal(size=2), 1, foot_x=rng.uniform(-3, 3))
        d = w.data
        d.qvel[[w.qvel.address["x"], w.qvel.address["z"]]] = rng.normal(size=2)  # a moving root too
        mujoco.mj_forward(w.model, d)
        pos = {n: w.point(n) for n in ("foot1", "foot2", "hip")}
        vel = {leg: w.foot_jacobian(leg) @ d.qvel for leg in (1, 2)}
        energy = 0.5 * d.qvel @ w.mass_matrix() @ d.qvel
        w.swap_legs()
        assert np.allclose(w.point("foot1"), pos["foot2"], atol=1e-12)
        assert np.allclose(w.point("foot2"), pos["foot1"], atol=1e-12)
        assert np.allclose(w.point("hip"), pos["hip"], atol=1e-12)
        assert np.allclose(w.foot_jacobian(1) @ d.qvel, vel[2], atol=1e-12)
        assert np.allclose(w.foot_jacobian(2) @ d.qvel, vel[1], atol=1e-12)
        assert math.isclose(0.5 * d.qvel @ w.mass_matrix() @ d.qvel, energy, rel_tol=1e-12)
        assert w.foot_contact(1) and not w.foot_contact(2)


@pytest.mark.parametrize("p", ROBOTS)
@pytest.mark.parametrize("stance", [1, 2])
def test_mujoco_impact_equals_analytic_delta(p, stance):
    a, w = Acrobot(p), Walker.create(p)
    for beta in (math.radians(30), math.pi / 4):
        qm = np.array([(math.pi - beta) / 2, beta - math.pi])
        qdm = np.array([-1.5, 4.0])
        w.place(qm, qdm, stance)
        qvel, impulse = w.plastic_impact(w.swing)
        new = w.swing
        w.data.qvel[:] = qvel
        w.data.eq_active[w.eq[w.stance]] = 0
        w.data.eq_active[w.eq[new]] = 1
        mujoco.mj_kinematics(w.model, w.data)
        q_plus, qd_plus = w.coordinates()
        qp, qdp = a.delta_map(qm, qdm, "physical")
        assert np.allclose(q_plus, qp, atol=1e-12)
        assert np.allclose(qd_plus, qdp, atol=1e-9)
        assert np.allclose(impulse, a.impact(qm, qdm)[1], atol=1e-9)


@pytest.mark.parametrize("p", ROBOTS)
def test_pin_force_is_newtons_law_on_the_centre_of_mass(p):
    w = Walker.create(p)
    sym = symbolic()
    j = w.qvel.address
    for _ in range(3):
        q, qd = rng.uniform([0.3, -2.5], [2.8, 2.5]), rng.normal(size=2)
        w.ctrl["hip"] = rng.normal() * 3
        w.place(q, qd, 1)
        d = w.data
        qed = d.qvel[[j["q1"], j["q2"], j["x"], j["z"]]]
        qedd = d.qacc[[j["q1"], j["q2"], j["x"], j["z"]]]
        newton = np.array(sym["newton"](q, qed, qedd, p.vector())).ravel()
        assert np.allclose(w.pin_force(), newton, atol=1e-9)


@pytest.fixture(scope="module")
def runs(gait_j1, gait_j2):
    out = {}
    for name, g in (("J1", gait_j1), ("J2", gait_j2)):
        res = run(g, steps=20, initial_theta_dot=1.15 * g.delta * g.theta_dot_b)
        out[name] = (g, res, evaluate(g, res))
    return out


@pytest.mark.parametrize("name", ["J1", "J2"])
def test_gait_walks_and_converges_to_prediction(runs, name):
    g, res, ev = runs[name]
    assert res.steps_completed == 20 and not res.fell
    m, p = ev["measured"], ev["predicted"]
    assert m["theta_dot_b"] == pytest.approx(p["theta_dot_b"], rel=5e-3)
    assert m["eigenvalue"] == pytest.approx(p["eigenvalue"], abs=0.02)
    assert m["period"] == pytest.approx(p["period"], rel=1e-2)
    assert ev["passed"], [c for c in ev["checks"] if not c["passed"]]


@pytest.mark.parametrize("name", ["J1", "J2"])
def test_the_converged_cycle_repeats_from_step_to_step(runs, name):
    """Issue #14's clean measurement at the default 0.5 ms: the cycle's theta_dot at impact is steady to 1e-5 from
    step to step (the start's 15 % has decayed to 1e-7 by then), and the measured eigenvalue is the predicted one
    within 0.002. A cubic curve (S'' with a kink at every sample) made J1 wander by 4e-5."""
    g, res, ev = runs[name]
    w = np.array([i.theta_dot_minus for i in res.impacts[-6:]])
    assert np.abs(np.diff(w)).max() / w.mean() < 1e-5
    assert ev["measured"]["eigenvalue"] == pytest.approx(ev["predicted"]["eigenvalue"], abs=2e-3)


@pytest.mark.parametrize("name", ["J1", "J2"])
def test_physics_identities_along_the_run(runs, name):
    g, res, ev = runs[name]
    assert ev["mass_matrix_error"] < 1e-9
    # MuJoCo's impact and (9) on the same measured extended state: round-off; the paper's map assumes the stance
    # foot at rest and is off by the weld's creep
    assert ev["impact_map_error"] < 1e-9 < ev["impact_map_error_still_foot"] < 1e-3
    assert max(i.foot_drift for i in res.impacts) < 1e-6
    assert ev["grf"]["trailing_foot_lifts_every_impact"]  # the physical relabelling lifts the trailing foot
    assert res.penetrations == 0


@pytest.mark.parametrize("name", ["J1", "J2"])
def test_every_impact_is_listed_and_scales_theta_dot_by_delta(runs, name):
    """validate's `impacts`: on the constraint, theta_dot+ = delta theta_dot- at every impact (17)."""
    g, res, ev = runs[name]
    assert [i["step"] for i in ev["impacts"]] == list(range(1, 21))
    for i in ev["impacts"][1:]:  # the first lands from the perturbed start, off the converged cycle
        assert i["theta_dot_plus"] == pytest.approx(g.delta * i["theta_dot_minus"], rel=1e-4)
        assert abs(i["h_plus"]) < 1e-5 and i["impulse"][1] > 0


def test_the_stance_foot_is_the_root_so_every_step_measures_the_same_force(runs):
    """With the landing leg renamed MuJoCo's root at every touchdown, no leg-to-leg alternation is left in the
    step's minimum normal force (on the pin at the end of the chain it alternated by 0.15 N)."""
    g, res, _ = runs["J2"]
    assert {i.stance_before for i in res.impacts} == {1}
    fn = np.array([i.grf_min_normal for i in res.impacts[10:]])
    assert fn.max() - fn.min() < 1e-3


def test_reduced_model_grf_and_torque_equal_mujoco_on_the_converged_cycle(runs):
    from walkover.theory.cycle import cycle_profile

    g, res, _ = runs["J2"]
    prof = cycle_profile(g)
    assert prof.unactuated_residual < 1e-6
    t0, t1 = res.impacts[-2].time, res.impacts[-1].time
    sel = (res.t > t0 + 0.005) & (res.t < t1 - 0.005)
    fn = np.interp(res.theta[sel], prof.theta, prof.grf[:, 1])
    ft = np.interp(res.theta[sel], prof.theta, prof.grf[:, 0])
    tau = np.interp(res.theta[sel], prof.theta, prof.tau)
    scale_f = np.abs(prof.grf).max()
    assert np.abs(res.grf[sel, 1] - fn).max() < 0.01 * scale_f
    assert np.abs(res.grf[sel, 0] - ft).max() < 0.01 * scale_f
    assert np.abs(res.tau[sel] - tau).max() < 0.01 * np.abs(prof.tau).max()


def test_uphill_gait_climbs(gait_uphill):
    res = run(gait_uphill, steps=10)
    assert res.steps_completed == 10
    a = gait_uphill.params.slope
    world_height = res.hip[:, 0] * math.sin(a) + res.hip[:, 1] * math.cos(a)
    step_idx = [np.searchsorted(res.t, i.time) for i in res.impacts]
    heights = world_height[np.minimum(step_idx, len(res.t) - 1)]
    assert np.all(np.diff(heights) > 0) and heights[-1] - world_height[0] > 0.2


def test_gait_for_other_parameters_validates_on_that_robot(gait_lc):
    res = run(gait_lc, steps=12, initial_theta_dot=1.15 * gait_lc.delta * gait_lc.theta_dot_b)
    ev = evaluate(gait_lc, res)
    assert ev["passed"], [c for c in ev["checks"] if not c["passed"]]


def test_paper_relabelling_is_caught_in_physics(gait_paper):
    res = run(gait_paper, steps=3)
    ev = evaluate(gait_paper, res)
    inv = next(c for c in ev["checks"] if c["name"].startswith("hybrid invariance: post-impact"))
    assert not inv["passed"] and inv["value"] > 0.1  # the post-impact velocity leaves the constraint


def test_paper_push_is_survived_and_recovered(gait_j1):
    push = paper_push(gait_j1)
    res = run(gait_j1, steps=12, pushes=[push])
    rec = recovery(gait_j1, res, push)
    assert rec["recovered"] and not rec["fell"] and rec["recovery_steps"] <= 6
    assert rec["min_theta_dot_after_push"] < 0.5 * res.theta_dot[res.t < push.start].min()  # close to a halt


def test_far_larger_push_is_reported_as_fall(gait_j1):
    push = paper_push(gait_j1)
    big = Push((5 * push.force[0], 0.0), push.start, push.duration)
    res = run(gait_j1, steps=12, pushes=[big])
    assert res.fell and res.fall_reason and not recovery(gait_j1, res, big)["recovered"]


def test_model_mismatch_runs_and_reports(gait_j2):
    res = run(gait_j2, steps=8, robot=Params(m=0.33))
    ev = evaluate(gait_j2, res, perturbed=False)
    # the simulated robot is the heavier one (MuJoCo's mass matrix is checked against its model), it walks
    assert ev["steps_completed"] == 8 and not ev["fell"] and ev["mass_matrix_error"] < 1e-9
    assert res.impacts[-1].theta_dot_minus != pytest.approx(run(gait_j2, steps=8).impacts[-1].theta_dot_minus, rel=1e-9)


def test_native_callback_equals_python_callback(gait_j2):
    from walkover.physics.native import library

    if library() is None:
        pytest.skip("no C compiler: the Python callback is the only one")
    a, b = run(gait_j2, steps=3, native=True), run(gait_j2, steps=3, native=False)
    assert len(a.t) == len(b.t)
    assert np.allclose(a.tau, b.tau, rtol=0, atol=1e-7) and np.allclose(a.h, b.h, rtol=0, atol=1e-12)
    assert all(abs(x.theta_dot_minus - y.theta_dot_minus) < 1e-9 for x, y in zip(a.impacts, b.impacts))


def test_a_run_with_mujocos_timers_off_takes_the_same_steps_and_restores_the_timer_callback(gait_j2, monkeypatch):
    """MuJoCo's profiling timers are switched off for a run (native.timers_off: they cost a third of a bare RK4
    step here) and back on afterwards; the physics is the same to the bit, on the weld and the hinge."""
    import contextlib

    import mujoco

    from walkover.physics import native

    if native._no_clock() is None:
        pytest.skip("no C compiler: the timers stay on")

    class Seen:  # an observer: is MuJoCo's timer callback set while the run reports to it?
        def __init__(self):
            self.clocks = set()

        def sample(self, smp):
            self.clocks.add(mujoco.get_mjcb_time() is not None)

        def impact(self, imp):
            self.sample(imp)

        def event(self, *args):
            self.sample(args)

        disturbance = event

    for contact in ("pin", "hinge"):
        seen = Seen()
        off = run(gait_j2, steps=2, contact=contact, observers=[seen])
        assert seen.clocks == {True} and mujoco.get_mjcb_time() is None
        with monkeypatch.context() as mp:
            mp.setattr(native, "timers_off", contextlib.nullcontext)
            on = run(gait_j2, steps=2, contact=contact)
        assert off.physics_steps == on.physics_steps
        for f in ("q", "qd", "tau", "h", "grf", "swing_foot"):
            assert np.array_equal(getattr(off, f), getattr(on, f)), (contact, f)
        assert [i.theta_dot_minus for i in off.impacts] == [i.theta_dot_minus for i in on.impacts]


def test_native_step_loop_takes_the_python_loops_steps(gait_j2):
    """The C step loop and the Python loop (same native controller) take the same physics steps and measure the
    same things, through a push window and a fall."""
    from walkover.physics.native import library

    if library() is None or not library().stepping:
        pytest.skip("no C compiler or no libmujoco to link: the Python loop is the only one")
    push = Push((-0.9, 0.3), 1.1 * gait_j2.period, 0.4)
    for kw in ({"pushes": [push], "initial_theta_dot": 1.1 * gait_j2.delta * gait_j2.theta_dot_b},
               {"initial_theta_dot": 0.3 * gait_j2.delta * gait_j2.theta_dot_b}):
        a, b = run(gait_j2, steps=3, native=True, **kw), run(gait_j2, steps=3, native="callback", **kw)
        assert a.physics_steps == b.physics_steps and (a.fell, a.fall_reason) == (b.fell, b.fall_reason)
        assert [i.theta_dot_minus for i in a.impacts] == [i.theta_dot_minus for i in b.impacts]
        assert [(i.grf_min_normal, i.grf_max_ratio, i.max_abs_h, i.time) for i in a.impacts] == \
            [(i.grf_min_normal, i.grf_max_ratio, i.max_abs_h, i.time) for i in b.impacts]
        for f in ("q", "qd", "tau", "h", "grf", "hip", "swing_foot"):
            assert np.array_equal(getattr(a, f), getattr(b, f)), f
        assert np.allclose(a.theta, b.theta, rtol=0, atol=1e-12)
        assert (a.penetrations, a.min_swing_height) == (b.penetrations, b.min_swing_height)
    assert b.fell and "rolled back" in b.fall_reason


@pytest.mark.parametrize("cache", ["folder", "off"])
def test_native_code_is_kept_in_the_one_cache_folder_or_nowhere_when_it_is_off(tmp_path, monkeypatch, cache):
    """WALKOVER_CACHE_DIR governs the NLPs and the controller's native libraries alike; off, a library is compiled for
    the process and nothing is kept. Either way the compiled function computes what CasADi does."""
    import casadi as ca

    from walkover.common.compiled import Compiled

    folder = tmp_path / "cache"
    monkeypatch.setenv("WALKOVER_CACHE_DIR", str(folder) if cache == "folder" else "off")
    x = ca.SX.sym("x", 2)
    f = ca.Function(f"probe_{cache}", [x], [ca.vertcat(ca.sin(x[0]) * x[1], x[0] ** 3)])
    c = Compiled(f)
    if not c.native:
        pytest.skip("no C compiler")
    assert np.allclose(c([0.3, -2.0]), np.array(f([0.3, -2.0])).ravel(), rtol=1e-15, atol=0)
    kept = sorted(p.name for p in folder.glob("*.so")) if folder.exists() else []
    assert (len(kept) == 1 and kept[0].startswith(f"probe_{cache}_flat-")) if cache == "folder" else kept == []


@pytest.mark.parametrize("compiler", [True, False])
def test_a_batch_of_points_is_evaluated_as_casadis_map_evaluates_it(monkeypatch, compiler):
    """common.compiled.Batched (the energy envelope's grid rows, a gait's samples): the C loop over points, and
    without a C compiler CasADi's own map, give f.map(n) to the bit, with (k, 1) columns and scalars holding for
    every point, whole or split into f's outputs."""
    import shutil

    from walkover.common.compiled import Batched
    from walkover.theory.reduced import virtual_functions

    if not compiler:
        monkeypatch.setattr(shutil, "which", lambda name: None)
    f = virtual_functions()
    b = Batched(f)
    if compiler and not b.native:
        pytest.skip("no C compiler")
    assert b.native == compiler
    q = np.random.default_rng(0).uniform(-3, 3, (2, 257))
    q_plus, p = np.array([[0.4], [-2.5]]), np.asarray(Params(lc=0.4).vector(), float).reshape(-1, 1)
    got = b(q, q_plus, -1.0, p)
    want = np.vstack([np.array(x) for x in f.map(257)(q, np.tile(q_plus, 257), -1.0, np.tile(p, 257))])
    assert got.shape == (2, 257) and np.array_equal(got, want)
    M, dV = b.outputs(q, q_plus, -1.0, p)  # split as f's outputs, each (k, n)
    assert np.array_equal(M, want[:1]) and np.array_equal(dV, want[1:])


def test_an_interrupted_run_hands_on_every_sample_the_c_loop_wrote(gait_j2, monkeypatch):
    """Ctrl-C reaches Python as the C loop returns, before its rows are taken: the run still hands its observers
    every row C wrote, and they are the first samples of the same run uninterrupted."""
    from walkover.physics import native

    full = run(gait_j2, steps=3)
    written, original = [], native.NativeSteps.__call__

    def interrupted(self, entry):
        code = original(self, entry)
        written.append(self.state.nrows)
        if len(written) == 3:
            raise KeyboardInterrupt
        return code

    class Blocks:
        def __init__(self):
            self.t = []

        def samples(self, block):
            self.t.extend(block.columns["t"].tolist())

        def impact(self, imp):
            pass

    got = Blocks()
    monkeypatch.setattr(native.NativeSteps, "__call__", interrupted)
    with pytest.raises(KeyboardInterrupt):
        run(gait_j2, steps=3, observers=[got])
    assert written[-1] > 0 and len(got.t) == sum(written)
    assert got.t == full.t[:len(got.t)].tolist()
