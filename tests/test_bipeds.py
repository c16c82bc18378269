"""Planar bipeds beyond the acrobot (Section X): the model derived from the MJCF against MuJoCo, the leg
swap and impact, the n-DOF VCG's reduced dynamics, and gaits synthesized and walked in MuJoCo."""
import json
import math

import mujoco
import numpy as np
import pytest
from command_line import walkover

from walkover.gait.biped import BipedGait
from walkover.gait.biped_checks import check_biped, cycle_profile
from walkover.physics.biped import walk_biped
from walkover.synthesis.biped import default_spec, synthesize_biped
from walkover.theory.biped import load, relabelling, symbolic, wrap
from walkover.theory.biped_vcg import drift, integrate_mv, vcg_functions

ROBOTS = ("threelink", "rabbit")


def _mujoco(name):
    m = mujoco.MjModel.from_xml_path(load(name).xml)
    d = mujoco.MjData(m)
    d.eq_active[:] = 0  # the unpinned model: the stance foot's slides are free
    return m, d


@pytest.mark.parametrize("name", ROBOTS)
def test_the_model_derived_from_the_mjcf_is_mujocos(name):
    """Mass matrix and bias forces (Coriolis and gravity) of the extended model, at random states, to 1e-9."""
    m, d = _mujoco(name)
    sym, n = symbolic(name), load(name).n
    rng = np.random.default_rng(1)
    for _ in range(6):
        q, qd, pfd = rng.uniform(-math.pi, math.pi, n), rng.uniform(-4, 4, n), rng.uniform(-1, 1, 2)
        d.qpos[:], d.qvel[:] = np.r_[rng.uniform(-1, 1, 2), q], np.r_[pfd, qd]
        mujoco.mj_forward(m, d)
        M = np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, d, M)
        assert np.abs(M - np.array(sym["De"](q))).max() < 1e-9
        # the symbolic bias is taken with the foot at rest; MuJoCo's with the foot moving must equal it, since a
        # uniform translation of the whole robot creates no Coriolis force (Galilean invariance)
        assert np.abs(d.qfrc_bias - np.array(sym["bias_e"](q, qd)).ravel()).max() < 1e-9


@pytest.mark.parametrize("name", ROBOTS)
def test_swapping_the_legs_twice_changes_nothing(name):
    R, c = relabelling(name)
    q = np.random.default_rng(2).uniform(-2, 2, load(name).n)
    assert np.allclose(R @ R, np.eye(len(q)), atol=1e-12)
    assert np.allclose(wrap(R @ (R @ q + c) + c - q), 0.0, atol=1e-12)
    sym = symbolic(name)
    # the swap is physical: the new stance foot is where the old swing foot was, the old one where the new swing foot is
    qn = R @ q + c
    foot = np.array(sym["swing_foot"](q)).ravel()
    assert np.allclose(np.array(sym["swing_foot"](qn)).ravel(), -foot, atol=1e-12)


@pytest.mark.parametrize("name", ROBOTS)
def test_the_plastic_impact_agrees_with_mujocos(name):
    """(9) on the unpinned symbolic model against MuJoCo's own M and foot Jacobian, same extended state."""
    m, d = _mujoco(name)
    sym, n = symbolic(name), load(name).n
    rng = np.random.default_rng(3)
    q, qd = rng.uniform(-2, 2, n), rng.uniform(-3, 3, n)
    d.qpos[:], d.qvel[:] = np.r_[0.0, 0.0, q], np.r_[0.0, 0.0, qd]
    mujoco.mj_forward(m, d)
    M = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, M)
    site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "foot2")
    jac = np.zeros((3, m.nv))
    mujoco.mj_jacSite(m, d, jac, None, site)
    J = jac[[0, 2]]
    MiJt = np.linalg.solve(M, J.T)
    lam = -np.linalg.solve(J @ MiJt, J @ d.qvel)
    qe_plus, impulse = (np.array(x).ravel() for x in sym["impact"](q, np.r_[0.0, 0.0, qd]))
    assert np.abs(qe_plus - (d.qvel + MiJt @ lam)).max() < 1e-9 and np.abs(impulse - lam).max() < 1e-9
    assert np.abs(np.array(sym["E"](q)) @ qe_plus).max() < 1e-12  # the landing foot stops


def _cli(*args, cwd):
    return walkover(*args, cwd=cwd, timeout=600)


@pytest.fixture(scope="module")
def threelink_file(tmp_path_factory):
    """The three-link gait as `walkover synth --robot threelink` writes it (0.5 m steps at 0.6 m/s)."""
    folder = tmp_path_factory.mktemp("threelink")
    r = _cli("synth", "--robot", "threelink", "--step-length", "0.5", "--speed", "0.6", "-o", "tl.json", "--json",
             cwd=folder)
    assert r.returncode == 0, r.stderr
    return folder / "tl.json"


@pytest.fixture(scope="module")
def threelink(threelink_file):
    return BipedGait.load(threelink_file)


def test_robots_and_the_biped_gait_file_through_the_command_line(threelink_file):
    r = _cli("robots", "--json", cwd=threelink_file.parent)
    assert r.returncode == 0
    listed = {x["robot"]: x for x in json.loads(r.stdout.strip().splitlines()[-1])["robots"]}
    assert set(listed) == {"acrobot", "threelink", "rabbit"} and listed["rabbit"]["dof"] == 5
    assert len(listed["rabbit"]["motors"]) == 4 and "Chevallereau" in listed["rabbit"]["source"]
    r = _cli("validate", str(threelink_file), "--steps", "8", "--json", cwd=threelink_file.parent)
    assert r.returncode == 0, r.stdout + r.stderr
    out = json.loads(r.stdout.strip().splitlines()[-1])
    assert out["passed"] and abs(out["measured"]["eigenvalue"] - out["predicted"]["eigenvalue"]) < 1e-3
    r = _cli("validate", str(threelink_file), "--contact", "friction", cwd=threelink_file.parent)
    assert r.returncode == 2 and "not available for biped gaits" in r.stderr
    r = _cli("check", str(threelink_file), "--json", cwd=threelink_file.parent)
    assert r.returncode == 0 and json.loads(r.stdout.strip().splitlines()[-1])["passed"], r.stdout
    d = json.loads(threelink_file.read_text())
    d["theta_dot_b"] *= 1.01  # a claim the samples do not support
    tampered = threelink_file.parent / "tampered.json"
    tampered.write_text(json.dumps(d))
    r = _cli("check", str(tampered), cwd=threelink_file.parent)
    assert r.returncode == 1 and "FAIL" in r.stdout and "theta_dot_b" in r.stdout


def test_every_vcg_solution_is_regular_by_mujocos_mass_matrix(threelink):
    """(D sigma')_1 = -D11 on the VCG, with D from MuJoCo: the unactuated row never loses rank."""
    g = threelink
    m, d = _mujoco("threelink")
    B = load("threelink").B()
    for q, u in zip(g.q[::10], g.u[::10]):
        d.qpos[:] = np.r_[0.0, 0.0, q]
        mujoco.mj_forward(m, d)
        M = np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, d, M)
        D = M[2:, 2:]
        dq = np.array(drift(len(q))).ravel() + np.linalg.solve(D, B @ u)
        assert (D @ dq)[0] == pytest.approx(-D[0, 0], rel=1e-12)


@pytest.mark.parametrize("name", ROBOTS)
def test_the_vcg_from_joint_slopes_is_the_vcg_with_d_inverse_b(name):
    """sigma' = f + g~ w (the problem's input) and sigma' = f + D^-1 B u (38) are one system: with u the w amounts
    to, the two give the same sigma', and sigma'' agrees once u' is the derivative of that u along the motion."""
    import casadi as ca

    F, n = vcg_functions(name), load(name).n
    q, w, wr = ca.SX.sym("q", n), ca.SX.sym("w", n - 1), ca.SX.sym("wr", n - 1)
    dq, ddq, u = F["slopes"](q, w, wr)
    du = ca.jtimes(u, q, dq) + ca.jtimes(u, w, wr)  # d/dtheta u(q(theta), w(theta))
    both = ca.Function("both", [q, w, wr], [dq, ddq, *F["field"](q, u, du)])
    rng = np.random.default_rng(3)
    for _ in range(5):
        a, b, c, e = (np.array(x).ravel() for x in both(rng.uniform(-1.5, 1.5, n), rng.normal(size=n - 1),
                                                           rng.normal(size=n - 1)))
        assert np.abs(a - c).max() < 1e-12 and np.abs(b - e).max() < 1e-9 * max(1.0, np.abs(b).max())


def test_the_closed_form_virtual_mass_and_potential_match_integrating_37(threelink):
    g = threelink
    F = vcg_functions("threelink")
    th = g.theta
    v = np.gradient(g.u, th, axis=0)
    M37, V37 = integrate_mv("threelink", th, g.q, g.u, v)
    M, dV = (np.array(x).ravel() for x in F["mv"](g.q.T, np.tile(g.q[0], (len(th), 1)).T))
    assert M37[-1] == pytest.approx(M[-1], rel=2e-3) and M[0] == pytest.approx(1.0, abs=1e-12)
    assert g.M_b == pytest.approx(M[-1], rel=1e-9)


def _swings_forward_under_the_hip(g):
    """The literature's step: the swing foot stays below the hip and moves forward from behind the stance foot to
    the step length, and comes down onto the ground at touchdown."""
    sym = symbolic(g.robot)
    q = np.asarray(g.q)
    foot, hip = np.array(sym["swing_foot"](q.T)), np.array(sym["hip"](q.T))
    assert np.all(foot[1] < hip[1] - 0.3) and np.all(np.diff(foot[0]) > 0)
    vz = (np.array(sym["swing_foot_jac"](q[-1])) @ np.array(vcg_functions(g.robot)["field"](q[-1], g.u[-1],
                                                                                            np.zeros(q.shape[1] - 1))[0]))
    assert vz[1] * g.theta_dot_b <= -g.spec.landing_speed + 1e-6


def test_the_three_link_gait_swings_its_leg_under_the_hip_and_through_its_scuff(threelink):
    """Straight legs of equal length cannot clear the ground at mid-stance (the foot is at l (cos a_stance - 1)
    when the swing leg points down): the gait's swing foot meets or dips below it there (the clearance allows
    it), touchdown detection ignores that and measures it, and every impact is a real one, at the step length."""
    g = threelink
    _swings_forward_under_the_hip(g)
    assert g.q[0, 2] < math.pi < g.q[-1, 2]  # q3 passes pi: the legs pass each other
    foot_z = np.array(symbolic("threelink")["swing_foot"](g.q[1:-1].T))[1]
    assert foot_z.min() < 1e-3 and g.scuff_depth == pytest.approx(max(0.0, -foot_z.min()), abs=1e-12)
    run = walk_biped(g, steps=3)
    assert not run.fell and run.steps_completed == 3
    assert run.scuff_depth == pytest.approx(g.scuff_depth, rel=0.05, abs=1e-4)
    assert np.allclose([i.q_minus for i in run.impacts], g.q[-1], atol=1e-4)


def test_a_torque_budget_bounds_the_motors_and_one_no_gait_meets_exits_4(threelink, tmp_path):
    """--max-torque is a hard budget for a biped: `check` recomputes the cycle's torques from the samples and
    finds them within it, well below the unbudgeted gait's peak, and the gait walks; a budget no gait meets
    exits 4, writes nothing and says, in N m, what the request needs without it."""
    free_peak = float(np.abs(cycle_profile(threelink)["tau"]).max())
    budget = round(0.75 * free_peak, 1)
    r = _cli("synth", "--robot", "threelink", "--max-torque", str(budget), "-o", "b.json", cwd=tmp_path)
    assert r.returncode == 0, r.stdout + r.stderr
    g = BipedGait.load(tmp_path / "b.json")
    peak = next(c for c in check_biped(g) if c["name"] == "peak motor torque on the cycle (N m)")
    assert g.spec.max_torque == budget and peak["passed"] and peak["value"] < 0.8 * free_peak
    run = walk_biped(g, steps=3)
    assert not run.fell and run.steps_completed == 3
    r = _cli("synth", "--robot", "threelink", "--max-torque", "2", "-o", "x.json", cwd=tmp_path)
    assert r.returncode == 4 and "within 2 N m" in r.stdout and f"{free_peak:.3g} N m" in r.stdout
    assert not (tmp_path / "x.json").exists()


def test_synth_gives_a_biped_the_options_it_takes(tmp_path):
    """--landing-speed, --friction and --nodes reach the gait problem, and what is not given keeps the biped's
    default (the file's spec records them, and `check`
    finds the foot landing at the asked speed); compass gaits take them too."""
    r = _cli("synth", "--robot", "acrobot", "--gait", "compass", "--landing-speed", "0.5", "--friction", "0.9",
             "--nodes", "20", "-o", "cg.json", "--json", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    d = json.loads((tmp_path / "cg.json").read_text())
    assert d["spec"]["landing_speed"] == 0.5 and d["spec"]["mu"] == 0.9 and d["spec"]["clearance"] == -0.05
    assert d["spec"]["gamma"] == default_spec("acrobot").gamma  # the biped's own weight, not the walkover's
    assert len(d["theta"]) == 1 + 4 * 20  # 20 intervals of 3 Legendre points and their ends
    g = BipedGait.load(tmp_path / "cg.json")
    landing = next(c for c in check_biped(g) if c["name"].startswith("the swing foot comes down"))
    assert landing["passed"] and landing["value"] <= -0.49
    # the compass gait is the acrobot's, yet its recording is a biped walk's: replayed as one
    _cli("validate", "cg.json", "--steps", "3", "--record", "cg.mcap", cwd=tmp_path)
    rp = _cli("replay", "cg.mcap", "--save", "cg.rrd", cwd=tmp_path)
    assert rp.returncode == 0 and "samples of acrobot" in rp.stdout, rp.stderr


def test_the_period_at_the_fixed_point_is_the_line_through_the_last_steps():
    """Durations affine in the theta_dot^2 each step starts from give back the duration at the fixed point
    exactly, from the last quarter of the steps (at least three); steps too alike for a line give the mean."""
    from walkover.validation.evaluate import _period_at

    fixed, T = 0.7, 0.8333
    x = fixed + 0.2 * 0.78 ** np.arange(12)  # converging at eigenvalue 0.78
    durations = T - 1.3 * (x - fixed) + np.r_[5.0, np.zeros(11)]  # the first step's outlier is not used
    assert _period_at(fixed, x, durations, math.nan) == pytest.approx(T, abs=1e-12)
    assert _period_at(fixed, np.full(5, fixed), np.full(5, T), 0.5) == 0.5


def test_settling_steps_are_the_fewest_that_shrink_the_start_below_one_percent():
    from walkover.validation.evaluate import settling_steps

    for lam, p in ((0.776, 0.15), (0.645, 0.15), (0.3, 0.5)):
        k = settling_steps(lam, p) - 2  # the steps for the deviation, then two for the fits
        assert p * lam**k <= 0.01 < p * lam ** (k - 1)
    assert settling_steps(0.5, 0.0) == 3


def test_the_native_callback_takes_the_python_callbacks_steps_exactly(threelink):
    """The controller as MuJoCo's own C callback (phase, splines, continuation and torques in C) against the
    Python callback of the same compiled functions: the same impacts, samples and h, to the last bit."""
    a = walk_biped(threelink, 2, start_scale=1.1, native=False)
    b = walk_biped(threelink, 2, start_scale=1.1, native=True)
    if not b.native:
        pytest.skip("no C compiler: the native callback falls back to the Python one")
    assert not a.native and a.steps_completed == b.steps_completed == 2
    for x, y in zip(a.impacts, b.impacts):
        assert x.time == y.time and np.array_equal(x.qd_plus, y.qd_plus) and x.max_abs_h == y.max_abs_h
    assert np.array_equal(np.array(a.q), np.array(b.q)) and a.scuff_depth == b.scuff_depth


def test_the_c_step_loop_takes_the_python_loops_steps_exactly(threelink):
    """walk_biped's uneventful steps in C (native_biped.biped_steps) against the Python loop with the same native
    controller: the same samples (at another sampling too), impacts with their extremes, scuff, and fall."""
    if not walk_biped(threelink, 1, native=True).native:
        pytest.skip("no C compiler: the Python loop is the only one")
    for kw in ({"start_scale": 1.1}, {"start_scale": 1.15, "sample_every": 7}, {"start_scale": 0.3}):
        a, b = walk_biped(threelink, 3, native=True, **kw), walk_biped(threelink, 3, native="callback", **kw)
        assert (a.steps_completed, a.fell, a.fall_reason) == (b.steps_completed, b.fell, b.fall_reason)
        assert a.t == b.t and np.array_equal(np.array(a.q), np.array(b.q)) and a.scuff_depth == b.scuff_depth
        assert [(x.time, x.max_abs_h, x.grf_min_normal) for x in a.impacts] == \
            [(y.time, y.max_abs_h, y.grf_min_normal) for y in b.impacts]
        assert all(np.array_equal(x.qd_plus, y.qd_plus) for x, y in zip(a.impacts, b.impacts))
    assert b.fell and "hip" in b.fall_reason and a.steps_completed == 0  # the slow start falls back


def test_the_three_link_gait_walks_in_mujoco_at_its_predicted_cycle(threelink):
    """10 % off the cycle: theta_dot at impact approaches the fixed point at the predicted eigenvalue."""
    g = threelink
    assert g.speed == pytest.approx(0.6, rel=1e-6) and 0 < g.eigenvalue < 1
    run = walk_biped(g, steps=5, start_scale=1.1)
    assert not run.fell and run.steps_completed == 5 and run.mass_matrix_error < 1e-9
    w = np.array([i.theta_dot_minus for i in run.impacts])
    dev = w**2 - g.theta_dot_b**2
    assert np.allclose(dev[1:] / dev[:-1], g.eigenvalue, atol=0.02)
    assert all(i.max_abs_h < 1e-4 and i.grf_min_normal > 0 and i.trailing_foot_vz > -1e-6 for i in run.impacts)


@pytest.mark.slow
def test_rabbit_walks_in_mujoco_at_its_predicted_cycle():
    g = synthesize_biped("rabbit", default_spec("rabbit"))
    _swings_forward_under_the_hip(g)
    run = walk_biped(g, steps=6, start_scale=1.1)
    assert not run.fell and run.steps_completed == 6
    w = np.array([i.theta_dot_minus for i in run.impacts])
    dev = w**2 - g.theta_dot_b**2
    assert np.allclose(dev[1:] / dev[:-1], g.eigenvalue, atol=0.02)
    assert all(i.trailing_foot_vz > 0 and i.grf_min_normal > 0 for i in run.impacts)
    from walkover.validation.evaluate import evaluate_biped

    assert evaluate_biped(g, run, 6)["measured"]["period"] == pytest.approx(g.period, rel=0.01)  # at the fixed point


def test_the_generic_derivation_reproduces_the_acrobots_own_model():
    """mjcf/acrobot.xml through theory.biped against the hand-derived model of theory.model (Table I)."""
    from walkover.theory.model import symbolic as acrobot_symbolic
    from walkover.theory.params import Params

    p = Params().vector()
    sym, ref = symbolic("acrobot"), acrobot_symbolic()
    for q in np.random.default_rng(4).uniform(-3, 3, (5, 2)):
        qd = np.array([0.7, -1.3])
        assert np.allclose(np.array(sym["D"](q)), np.array(ref["D"](q, p)), atol=1e-12)
        assert np.allclose(np.array(sym["gradP"](q)).ravel(), np.array(ref["gradP"](q, p)).ravel(), atol=1e-12)
        assert np.allclose(np.array(sym["coriolis"](q, qd)).ravel(), np.array(ref["coriolis"](q, qd, p)).ravel(),
                           atol=1e-12)
        assert np.allclose(np.array(sym["swing_foot"](q)).ravel(), np.array(ref["swing_foot"](q, p)).ravel(),
                           atol=1e-12)


@pytest.mark.slow
def test_the_acrobots_compass_gait_walks_through_its_scuff():
    """The swing leg passes under the hip; its straight legs dip the foot below the ground at mid-stance, which
    touchdown detection ignores (as the literature does); the walk converges to the predicted cycle at the
    predicted rate (with RK4: semi-implicit Euler at 0.5 ms shifted this light gait's cycle by 0.4 %)."""
    from walkover.validation.evaluate import evaluate_biped

    g = synthesize_biped("acrobot", default_spec("acrobot"))
    assert g.scuff_depth > 1e-3 and 2.0 < g.q[0, 1] < math.pi < g.q[-1, 1]  # q2 passes pi: the leg swings down
    run = walk_biped(g, steps=12, start_scale=1.15)
    assert not run.fell and run.steps_completed == 12 and run.scuff_depth > 1e-3
    w = np.array([i.theta_dot_minus for i in run.impacts])
    x = np.diff(w**2)
    assert np.allclose(x[1:5] / x[:4], g.eigenvalue, atol=0.01)
    out = evaluate_biped(g, run, 12)
    assert out["passed"], [c for c in out["checks"] if not c["passed"]]
    assert abs(out["measured"]["theta_dot_b"] / g.theta_dot_b - 1) < 2e-4

@pytest.mark.parametrize("params", ["", "lc=0.3,Iz=0.05", "slope_deg=5"])
def test_a_multi_revolution_walkover_cannot_clear_the_ground(params, tmp_path):
    """Paper, Section X: 'the swing leg performs a fixed number of revolutions'. A full turn passes the swing leg
    through the ground's normal, pointing down, where its foot is at l (sin q1 - 1) <= 0: checked on the model,
    and `synth --revolutions 1` says so with exit 3."""
    from walkover.theory.model import symbolic as acrobot_symbolic
    from walkover.theory.params import Params

    p = Params().with_overrides(params or None)
    foot = acrobot_symbolic()["swing_foot"]
    for q1 in np.linspace(0.05, math.pi - 0.05, 41):
        z = float(foot([q1, -math.pi / 2 - q1], p.vector())[1])  # swing leg along -(ground normal)
        assert z == pytest.approx(p.l * (math.sin(q1) - 1), abs=1e-12) and z <= 1e-12
    r = _cli("synth", "--beta", "45", "--revolutions", "1", "-o", "g.json", cwd=tmp_path)
    assert r.returncode == 3 and "no gait exists" in r.stdout and not (tmp_path / "g.json").exists()


def test_a_biped_walk_reviewed_in_rerun_carries_the_walk(threelink_file, tmp_path):
    """`validate BIPED.json --rerun save:FILE` writes a rerun recording whose joint plots are the walk's samples
    and whose impact plot is the walk's theta_dot at each impact, read back with rerun's own reader; the
    drawn links are MuJoCo's capsules, whose ends match the model's swing foot."""
    import rerun.chunk as rc

    from walkover.recording.biped_geometry import link_segments

    rrd = tmp_path / "walk.rrd"
    r = _cli("validate", str(threelink_file), "--steps", "8", "--json", "--rerun", f"save:{rrd}", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout.strip().splitlines()[-1])
    chunks = {}
    for ch in rc.RrdReader(str(rrd)).store().stream():
        chunks.setdefault(ch.entity_path, []).append(ch.to_record_batch())
    for e in ("/robot/world/links", "/robot/world/hip", "/robot/world/paths/step001", "/plots/q/q1", "/plots/q/q3",
              "/plots/theta_dot/measured", "/plots/h/max_abs_h", "/events"):
        assert e in chunks, (e, sorted(chunks))

    def scalars(entity):
        rows = [(t, v[0]) for rb in chunks[entity] if "Scalars:scalars" in rb.schema.names
                for t, v in zip(rb.column("sim_time").cast("int64").to_pylist(), rb.column("Scalars:scalars").to_pylist())]
        return np.array([v for _, v in sorted(rows)])

    measured = scalars("/plots/theta_dot/measured")
    assert np.allclose(measured, [i["theta_dot_minus"] for i in out["impacts"]], rtol=0, atol=1e-12)
    g = BipedGait.load(threelink_file)
    run = walk_biped(g, 8, start_scale=1.15)
    assert np.allclose(scalars("/plots/q/q2"), np.array(run.q)[:, 1], rtol=0, atol=1e-12)
    sym = symbolic("threelink")
    q = np.array(run.q)[7]
    ends = link_segments("threelink", (0.0, 0.0), q)
    foot = np.array(sym["swing_foot"](q)).ravel()
    assert np.min(np.linalg.norm(ends.reshape(-1, 2) - foot, axis=1)) < 1e-9
    refused = _cli("validate", str(threelink_file), "--rerun", "save:walk.json", cwd=tmp_path)
    assert refused.returncode == 2 and ".rrd" in refused.stderr and not (tmp_path / "walk.json").exists()


def test_a_biped_walk_is_recorded_to_mcap_and_replays(threelink_file, tmp_path):
    """`validate BIPED.json --record FILE.mcap` streams every sample and impact (the walk's own values, read
    back with CRCs), poses every link on /tf with a URDF of the capsules, stores the verdict last, and
    `walkover replay` turns the file into the same rerun review as the live one."""
    from walkover.recording.mcap import read_recording

    mcap = tmp_path / "walk.mcap"
    r = _cli("validate", str(threelink_file), "--steps", "8", "--json", "--record", str(mcap), cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout.strip().splitlines()[-1])
    rec = read_recording(str(mcap))
    run = walk_biped(BipedGait.load(threelink_file), 8, start_scale=1.15)
    assert rec.robot == "threelink" and rec.counts["/walker/biped_state"] == len(run.t)
    assert np.allclose([m.q for _, m in rec.biped_samples], np.array(run.q), rtol=0, atol=1e-12)
    assert np.allclose([i.theta_dot_minus for i in rec.impacts], [i["theta_dot_minus"] for i in out["impacts"]],
                       rtol=0, atol=1e-12)
    assert rec.counts["/tf"] > 0 and all(f'name="{n}"' in rec.robot_description
                                         for n in ("stance_leg", "torso", "swing_leg"))
    assert rec.metadata["result"]["passed"] is True and rec.gait().robot == "threelink"
    info = _cli("info", str(mcap), cwd=tmp_path)
    assert info.returncode == 0 and "robot: threelink" in info.stdout
    rrd = tmp_path / "replay.rrd"
    rp = _cli("replay", str(mcap), "--save", str(rrd), cwd=tmp_path)
    assert rp.returncode == 0 and rrd.stat().st_size > 0, rp.stderr
    # two walks side by side: each under its own root, its impacts the recording's own
    import rerun.chunk as rc

    both = tmp_path / "both.rrd"
    rp = _cli("replay", str(mcap), str(mcap), "--labels", "first,second", "--save", str(both), cwd=tmp_path)
    assert rp.returncode == 0, rp.stderr
    chunks = {}
    for ch in rc.RrdReader(str(both)).store().stream():
        chunks.setdefault(ch.entity_path, []).append(ch.to_record_batch())
    for root in ("/runs/1", "/runs/2"):
        assert all(f"{root}/{e}" in chunks for e in ("robot/world/links", "plots/q/q1", "events")), sorted(chunks)
        measured = [v[0] for rb in chunks[f"{root}/plots/theta_dot/measured"] if "Scalars:scalars" in rb.schema.names
                    for v in rb.column("Scalars:scalars").to_pylist()]
        assert np.allclose(sorted(measured), sorted(i.theta_dot_minus for i in rec.impacts), rtol=0, atol=1e-12)
    mixed = _cli("replay", str(mcap), str(tmp_path / "not-there.mcap"), "--save", str(tmp_path / "x.rrd"), cwd=tmp_path)
    assert mixed.returncode == 2


def test_a_pushed_biped_recovers_and_a_zero_push_changes_nothing(threelink_file):
    """A zero force is the unpushed walk to the last bit; the default push (20 % of the weight forward at the hip
    for 0.1 s) moves theta_dot at impact off the fixed point by more than 1 %, and it comes back within 1 %."""
    from walkover.physics.values import Push
    from walkover.validation.evaluate import biped_push, biped_recovery

    g = BipedGait.load(threelink_file)
    plain = walk_biped(g, 3)
    zero = walk_biped(g, 3, pushes=[Push((0.0, 0.0), 1.0, 0.1, "hip")])
    assert [i.theta_dot_minus for i in zero.impacts] == [i.theta_dot_minus for i in plain.impacts]
    push = biped_push(g)
    run = walk_biped(g, 14, pushes=[push])  # the eigenvalue is about 0.78: ten steps bring 11 % back within 1 %
    after = [i.theta_dot_minus / g.theta_dot_b - 1 for i in run.impacts if i.time >= push.start + push.duration]
    assert abs(after[0]) > 0.01 and abs(after[-1]) < 0.01
    assert biped_recovery(g, run, push)["recovered"]


@pytest.mark.slow
def test_walkover_disturb_pushes_a_biped_records_and_refuses_other_bodies(threelink_file, tmp_path):
    """`walkover disturb BIPED.json` says the walk recovered, records both ends of the push window, exits 0,
    and refuses a push on another body than the hip (exit 2)."""
    from walkover.recording.mcap import read_recording

    mcap = tmp_path / "push.mcap"
    r = _cli("disturb", str(threelink_file), "--steps", "14", "--record", str(mcap), "--json", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout.strip().splitlines()[-1])["recovered"] is True
    assert read_recording(str(mcap)).counts["/walker/disturbance"] == 2
    bad = _cli("disturb", str(threelink_file), "--push=5,0", "--start", "1", "--duration", "0.1", "--body", "stance",
               cwd=tmp_path)
    assert bad.returncode == 2 and "hip" in bad.stderr
