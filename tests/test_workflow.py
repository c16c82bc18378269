"""The researcher's workflow: demo, figures carrying the run's data, sweeps, video."""
import json
import math
import os
import re

import numpy as np
import pytest
from command_line import walkover

from walkover.physics.runner import run
from walkover.theory.params import Params
from walkover.theory.vcg import admissible_tangents
from walkover.workflows import figures as F
from walkover.workflows.sweep import points, run_sweep, sweep_point, write_tables


def cli(*args, env=None, timeout=600):
    return walkover(*args, timeout=timeout, env={**os.environ, **(env or {})})


@pytest.mark.long
def test_demo_end_to_end(tmp_path):
    r = cli("demo", "--quick", "--out", str(tmp_path))
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    assert "every outcome as expected" in r.stdout
    assert "caught: hybrid invariance fails in physics" in r.stdout and "recovered: True" in r.stdout
    assert "caught: stance foot" in r.stdout  # the J1 gait on frictional contact
    counts = [tuple(map(int, m)) for m in re.findall(r"^\[(\d+)/(\d+)\]", r.stderr, re.M)]
    assert counts[0] == (1, counts[0][1]) and all(k <= n for k, n in counts)  # progress shown, never past its total
    assert counts[-1][0] == counts[-1][1]
    for name in ("beta45-J1", "beta45-J2", "beta45-J2-paper-relabel", "beta45-J1-push", "beta45-J1-uphill2",
                 "pin-free-friction", "beta45-J1-friction"):
        assert (tmp_path / f"demo-{name}.mcap").stat().st_size > 0 and (tmp_path / f"demo-{name}.rrd").exists()
    figs = {p.name for p in (tmp_path / "figures").iterdir()}
    assert {"fig6_vhc_beta45.png", "fig7_grf.png", "fig8_strobe.png", "fig9_phase_portrait.png",
            "fig10_disturbance.png", "fig11_vhc_apertures.png", "fig12_vhc_uphill.png",
            "prop2_admissible_tangents.png", "pin_free_friction.png", "paper_claims.png", "biped_threelink.png"} <= figs
    assert (tmp_path / "demo-threelink.mcap").stat().st_size > 0 and "threelink (biped, pinned)" in r.stdout


def test_biped_figure_plots_the_walk_and_the_gait():
    """The biped figure's lines are the walk's theta_dot at every impact and its joint samples, and its hip path
    is the gait's own, by the same kinematics as the reviews."""
    from walkover.physics.biped import walk_biped
    from walkover.synthesis.biped import default_spec, synthesize_biped
    from walkover.theory.biped import symbolic

    g = synthesize_biped("threelink", default_spec("threelink"))
    walk = walk_biped(g, 3, start_scale=1.15)
    fig = F.biped_walk(g, walk)
    lines = _lines(fig)
    impacts = [ln for ln in lines if ln.get_marker() == "o"]
    assert len(impacts) == 1 and np.array_equal(impacts[0].get_ydata(), [i.theta_dot_minus for i in walk.impacts])
    q = np.asarray(walk.q)
    joints = [ln for ln in lines if len(ln.get_xdata()) == len(walk.t)]
    assert all(np.array_equal(ln.get_ydata(), q[:, j]) for j, ln in enumerate(joints)) and len(joints) == q.shape[1]
    hip = np.array(symbolic("threelink")["hip"](np.asarray(g.q)[-1])).ravel()
    assert np.allclose(fig.hips[-1], hip, atol=1e-9)


@pytest.fixture(scope="module")
def short_run(gait_j1):
    return run(gait_j1, steps=4, initial_theta_dot=1.2 * gait_j1.delta * gait_j1.theta_dot_b)


def _lines(fig):
    return [ln for ax in fig.axes for ln in ax.get_lines()]


def test_phase_portrait_plots_the_runs_samples(short_run, gait_j1):
    fig = F.phase_portrait(short_run, gait_j1)
    branches = [ln for ln in _lines(fig) if ln.get_linestyle() == "-" and len(ln.get_xdata()) > 2]
    assert np.array_equal(np.concatenate([ln.get_xdata() for ln in branches]), short_run.theta)
    assert np.array_equal(np.concatenate([ln.get_ydata() for ln in branches]), short_run.theta_dot)
    assert len(branches) == len(short_run.impacts)  # one branch per step (the run ends at its last impact)
    assert sum(ln.get_linestyle() == "--" for ln in _lines(fig)) == len(branches) - 1  # the impact jumps


def test_grf_figure_plots_the_pin_force(short_run, gait_j1):
    ln = _lines(F.ground_force(short_run, gait_j1))[0]
    assert np.array_equal(ln.get_xdata(), short_run.t) and np.array_equal(ln.get_ydata(), short_run.grf[:, 1])


def test_frictional_walk_figure_plots_the_contact_force():
    from walkover.synthesis.synthesize import synthesize_pin_free
    from walkover.theory.cycle import cycle_profile

    g = synthesize_pin_free(Params())
    res = run(g, steps=2, contact="friction", mu=0.6)
    fig = F.frictional_walk(res, g, cycle_profile(g), 0.6)
    fn, ratio = fig.axes[0].get_lines()[0], fig.axes[1].get_lines()[0]
    assert np.array_equal(fn.get_xdata(), res.t) and np.array_equal(fn.get_ydata(), res.grf[:, 1])
    assert np.allclose(ratio.get_ydata(), np.abs(res.grf[:, 0]) / res.grf[:, 1], equal_nan=True)


def test_strobe_and_curves_plot_the_gait(gait_j1):
    fig = F.strobe(gait_j1)
    q = gait_j1.curve.sigma(np.linspace(0, gait_j1.theta_b, 400))
    assert np.allclose(fig.hips, [gait_j1.model.hip(x) for x in q])
    curves = F.vhc_curves({"J1": gait_j1}, "t")
    ln = [x for x in _lines(curves) if x.get_label() == "J1"][0]
    expected = gait_j1.curve.sigma(np.linspace(0, gait_j1.theta_b, 600))
    assert np.allclose(np.column_stack([ln.get_xdata(), ln.get_ydata()]), expected)


def test_disturbance_figure_and_admissible_map():
    p = Params()
    fig = F.admissible_map(p, betas_deg=[45, 90])
    b, phi, d2 = fig.data["physical"]
    A = admissible_tangents(p, math.pi / 4, "physical", n=720)
    assert np.allclose(phi[b == 45], np.degrees(A.phi[A.admissible])) and not (b == 90).any()
    assert np.allclose(d2[b == 45], A.delta[A.admissible] ** 2)


SPECS = points([30.0, 45.0, 90.0], [0.0], ["auto"], "J1", False, 6)
NUMERIC = ["tangent_deg", "delta", "eigenvalue", "theta_dot_b", "period", "tau_peak", "grf_min_normal"]


def _same(rows_a, rows_b):
    assert [r["key"] for r in rows_a] == [r["key"] for r in rows_b]
    for a, b in zip(rows_a, rows_b):
        assert a["status"] == b["status"]
        for k in NUMERIC:
            if a[k] is None:
                assert b[k] is None
            else:
                assert a[k] == pytest.approx(b[k], rel=1e-9, abs=1e-12), k


def test_sweep_hands_out_the_narrowest_admissible_band_first(tmp_path):
    """The points start in the order of Proposition 2's band width (the solves near a set's edge retry and are
    slow), and the tables keep the order asked for."""
    from walkover.workflows.campaign import run_points
    from walkover.workflows.sweep import band_width

    specs = points([20.0, 65.0, 45.0, 80.0], [0.0], ["auto"], "J1", False, 1)
    widths = [band_width(s) for s in specs]
    for s, w in zip(specs, widths):
        adm = admissible_tangents(Params(), math.radians(s["beta_deg"]))
        assert w == (0.0 if adm.empty else sum(hi - lo for lo, hi in adm.degrees()))
    assert widths[3] == 0.0 and widths[1] < widths[2] < widths[0]  # 80 deg admits none; the band narrows with beta
    bad = points([45.0], [0.0], ["auto"], "J1", False, 1, {"params": "lc=-1"})[0]
    assert band_width(bad) == 0.0  # the point itself reports the bad robot (sweep_point: bad_input)
    started = []
    rows = run_points(specs, str(tmp_path), lambda s: started.append(s["beta_deg"]) or {"key": s["key"]},
                      progress=False, order=band_width)
    assert started == [80.0, 65.0, 45.0, 20.0]
    assert [r["key"] for r in rows] == [s["key"] for s in specs]


def test_a_campaign_runs_its_meanwhile_once_when_a_worker_has_no_point_left(tmp_path):
    """`meanwhile` (the sweep imports its figure's tools there) runs once, in a thread of the calling process,
    after the last point was handed out: here after two of three points on two workers, not before."""
    import threading

    from walkover.workflows.campaign import run_points

    specs = points([75.0, 80.0, 85.0], [0.0], ["auto"], "J1", False, 1)  # no gait: each point ends at once
    calls, ran = [], threading.Event()

    def meanwhile():
        calls.append((threading.current_thread() is not threading.main_thread(),
                      len(os.listdir(tmp_path / "points"))))
        ran.set()

    rows = run_points(specs, str(tmp_path), sweep_point, workers=2, progress=False, meanwhile=meanwhile)
    assert ran.wait(30) and [r["status"] for r in rows] == ["no_gait"] * 3
    assert len(calls) == 1 and calls[0][0] and calls[0][1] >= 2


@pytest.fixture(scope="module")
def serial_rows(tmp_path_factory):
    return run_sweep(SPECS, str(tmp_path_factory.mktemp("serial")), workers=1, progress=False)


def test_sweep_statuses(serial_rows):
    assert [r["status"] for r in serial_rows] == ["ok", "ok", "no_gait"]
    assert serial_rows[2]["exit_code"] == 3 and "Proposition 2" in serial_rows[2]["message"]


def test_parallel_sweep_equals_serial(serial_rows, tmp_path):
    _same(serial_rows, run_sweep(SPECS, str(tmp_path), workers=2, progress=False))


def test_interrupted_sweep_resumes(serial_rows, tmp_path):
    out = str(tmp_path)
    first = run_sweep(SPECS[:1], out, progress=False)  # as if interrupted after one point
    marker = os.path.join(out, "points", SPECS[0]["key"] + ".json")
    row = json.load(open(marker))
    row["message"] = "kept from the first run"
    json.dump(row, open(marker, "w"))
    rows = run_sweep(SPECS, out, progress=False)
    assert rows[0]["message"] == "kept from the first run"  # not recomputed
    _same(serial_rows, rows)
    csv_path, json_path = write_tables(rows, out)
    assert open(csv_path).read().count("\n") == len(SPECS) + 1 and len(json.load(open(json_path))) == len(SPECS)
    del first


@pytest.mark.slow
def test_ray_executor_matches_local(serial_rows, tmp_path):
    pytest.importorskip("ray")
    _same(serial_rows, run_sweep(SPECS, str(tmp_path), workers=2, executor="ray", progress=False))


def test_sweep_cli(tmp_path):
    r = cli("sweep", "--beta", "35:45:10", "--workers", "2", "-o", str(tmp_path))
    assert r.returncode == 0 and "2/2 points have a gait" in r.stdout
    assert (tmp_path / "sweep_map.png").exists() and (tmp_path / "sweep.csv").exists()
    r = cli("sweep", "--beta", "35:45:10", "-o", str(tmp_path))
    assert "resuming: 2 of 2 points already done" in r.stderr
    assert cli("sweep", "--beta", "40:30:10", "-o", str(tmp_path)).returncode == 2


def test_sweep_point_validates():
    row = sweep_point({"key": "k", "beta_deg": 45.0, "slope_deg": 0.0, "tangent": "auto", "cost": "J2",
                       "validate": True, "steps": 10})
    assert row["validated"] is True and row["measured_theta_dot_b"] == pytest.approx(row["theta_dot_b"], rel=5e-3)


@pytest.fixture(scope="module")
def mcap_file(tmp_path_factory, gait_j2):
    from walkover.recording.mcap import Recorder

    path = str(tmp_path_factory.mktemp("v") / "r.mcap")
    with Recorder(path, gait_j2, gait_j2.params) as rec:
        run(gait_j2, steps=2, observers=[rec])
    return path


def test_render_writes_playable_mp4(mcap_file, tmp_path):
    import imageio.v2 as imageio

    out = tmp_path / "walk.mp4"
    r = cli("render", mcap_file, "-o", str(out), "--fps", "15")
    if "no OpenGL backend" in r.stderr:
        pytest.skip("no GL backend on this machine: " + r.stderr[-200:])
    assert r.returncode == 0, r.stderr
    reader = imageio.get_reader(str(out))
    first = reader.get_data(0)
    assert reader.count_frames() > 10 and first.shape == (480, 640, 3) and first.std() > 1
    reader.close()


def test_render_without_gl_backend_names_the_package(mcap_file, tmp_path):
    out = tmp_path / "walk.mp4"
    for env in ({"MUJOCO_GL": "egl", "MUJOCO_EGL_DEVICE_ID": "99"}, {"MUJOCO_GL": "bogus"}):
        r = cli("render", mcap_file, "-o", str(out), env=env)
        assert r.returncode == 2 and "libegl1" in r.stderr and "libosmesa6" in r.stderr
        assert "Traceback" not in r.stderr and not out.exists()


def test_paper_claims_figure_judges_each_claim_from_the_data(gait_j1, gait_j2):
    """Each verdict follows from the plotted data: the eigenvalues, the cycle's force sign, the push run.
    A gait synthesized with Fn >= 0 (the pin-free one) must turn the force claim to 'does not hold'."""
    from walkover.synthesis.synthesize import synthesize_pin_free
    from walkover.theory.cycle import demands
    from walkover.validation.evaluate import paper_push

    push = paper_push(gait_j1)
    res = run(gait_j1, steps=9, pushes=[push])
    pin_free = synthesize_pin_free(Params())
    fig = F.paper_claims({"J1": gait_j1, "J2": gait_j2}, {"J1": 0.38, "J2": 0.18},
                         {"J1": gait_j1, "pin-free": pin_free}, res, push, gait_j1)
    c = fig.claims
    assert c["stable"] and gait_j1.eigenvalue < 1 and gait_j2.eigenvalue < 1
    assert c["min_normal"]["J1"] < 0 and c["min_normal"]["pin-free"] >= -1e-6
    assert math.isclose(c["min_normal"]["J1"], demands(gait_j1)["grf_min_normal"], rel_tol=0.05)
    assert c["normal_force_negative"] is False and "does NOT hold here" in fig.axes[1].get_title()
    after = res.t >= push.start + push.duration
    assert c["halt_theta_dot"] == res.theta_dot[after].min() < 0.5 * c["cycle_slowest_theta_dot"]
    assert c["halt"] and not res.fell and c["final_relative_error"] < 0.01
    blue = [ln for ln in fig.axes[2].get_lines() if len(ln.get_xdata()) == len(res.t)][0]
    assert np.array_equal(blue.get_ydata(), res.theta_dot)
    unstable = F.paper_claims({"J1": gait_j1}, {"J1": 1.2}, {"J1": gait_j1}, res, push, gait_j1)
    assert unstable.claims["stable"] is False


def test_sweep_solves_synths_problem_and_tells_the_failures_apart(tmp_path):
    """A sweep point is the same problem as `synth` with the same options: same budgets, same gait.
    "No gait exists" (Proposition 2, exit 3) and "not converged" (exit 4) stay apart in the rows and the map."""
    from walkover.cli.main import build_parser
    from walkover.cli.synth import problem_from_arguments
    from walkover.workflows.sweep import map_classes, sweep_figure

    a = build_parser().parse_args(["sweep", "--beta", "45", "--max-torque", "30", "-o", str(tmp_path)])
    pb = problem_from_arguments(a)
    problem = {"params": None, "margins": pb["margins"].to_dict(), "budgets": pb["budgets"].to_dict(),
               "defaults": pb["defaults"], "ease": pb["ease"], "nodes": 40, "relabel": "physical"}
    rows = [sweep_point(s) for s in points([45.0, 90.0], [0.0], ["auto"], "J1", False, 1, problem)]
    hard = dict(problem, budgets={**problem["budgets"], "max_torque": 0.5})
    rows += [sweep_point(s) for s in points([45.0], [0.0], ["auto"], "J1", False, 1, hard)]
    assert [r["status"] for r in rows] == ["ok", "no_gait", "not_converged"]
    assert [r["exit_code"] for r in rows] == [0, 3, 4] and rows[0]["budgets_met"] is True
    from walkover.gait.specs import Budgets
    from walkover.synthesis.synthesize import synthesize_within_budgets

    g = synthesize_within_budgets(Params(), 45.0, budgets=Budgets(max_torque=30.0), hard=True)
    assert rows[0]["tau_peak"] == pytest.approx(g.budgets["tau_peak"], rel=1e-9) and rows[0]["tau_peak"] <= 30.0
    assert points([45.0], [0.0], ["auto"], "J1", False, 1, problem)[0]["key"] != \
        points([45.0], [0.0], ["auto"], "J1", False, 1, hard)[0]["key"]  # a resumed sweep never mixes problems
    kinds = map_classes(rows)
    assert [len(kinds[k]) for k in ("met", "nearest", "no_gait", "not_converged")] == [1, 0, 1, 1]
    assert sweep_figure(rows, str(tmp_path)).endswith("sweep_map.png") and (tmp_path / "sweep_map.png").exists()
