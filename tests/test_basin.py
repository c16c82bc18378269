"""The basin of attraction: MuJoCo against the reduced model (18), the classes, and the command."""
import json

import numpy as np
import pytest
from command_line import walkover

from walkover.theory.reduced import push_terms, simulate_reduced, simulate_reduced_batch, terms
from walkover.workflows.basin import _push, basin_point, classify, default_grid, reduced_prediction


@pytest.fixture(scope="module")
def j1_file(gait_j1, tmp_path_factory):
    path = tmp_path_factory.mktemp("basin") / "j1.json"
    gait_j1.save(path)
    return str(path)


def _reduced(g):
    th = np.linspace(0, g.theta_b, 2001)
    q, dq, ddq = g.curve.derivatives(th)
    _, _, p1, p2 = terms(g.params, q, dq, ddq)
    return th, p1, p2, np.array(push_terms()(q.T, dq.T, g.params.vector())).T


BASE = {"i": 0, "j": 0, "key": "k", "steps": 5, "tol": 0.01, "off": "h", "push_step": 2, "push_duration": 0.45}


@pytest.mark.parametrize("push, contact", [((-0.9, 0.3), "pin"), ((-1.5, 0.5), "pin"), ((1.5, 0.2), "pin"),
                                           ((-1.5, 0.5), "hinge")])
def test_a_pushed_walk_in_mujoco_follows_the_reduced_model(gait_j1, j1_file, push, contact):
    """The hip push enters the zero dynamics through push_terms (J_hip^T F on the unactuated row): MuJoCo's
    theta_dot at every impact, before and after the push, agrees with the reduced model to 5e-4, on the weld
    and on the exact hinge."""
    g = gait_j1
    spec = {**BASE, "gait": j1_file, "mode": "pushes", "x": push[0], "y": push[1], "contact": contact}
    row = basin_point(spec)
    th, p1, p2, gain = _reduced(g)
    p = _push(g, spec)
    r = simulate_reduced(th, p1, p2, g.delta, g.delta * g.theta_dot_b, 5, push=(gain, p.force, p.start, p.duration))
    assert row["steps_walked"] == 5 and not r.fell
    assert np.abs(np.array(row["theta_dot_minus"]) / r.theta_dot_b - 1).max() < 5e-4
    # the push really changed the walk: the step it ends in is off the fixed point by far more than that
    assert np.abs(r.theta_dot_b / g.theta_dot_b - 1).max() > 1e-2


def test_starts_on_the_manifold_fall_or_recover_as_the_reduced_model_says(gait_j1, j1_file):
    g = gait_j1
    wd = g.delta * g.theta_dot_b
    th, p1, p2, _ = _reduced(g)
    for x, expected in ((0.8 * wd, "fell"), (1.3 * wd, "recovered")):
        row = basin_point({**BASE, "gait": j1_file, "mode": "start", "x": x, "y": 0.0})
        r = simulate_reduced(th, p1, p2, g.delta, x, 5)
        assert row["class"] == expected == classify(r.theta_dot_b, not r.fell, g.theta_dot_b, 0.01)[0]
        if expected == "fell":
            assert "rolled back" in row["fall_reason"]
        else:
            assert np.abs(np.array(row["theta_dot_minus"]) / r.theta_dot_b - 1).max() < 1e-4


def test_the_batch_reduced_model_agrees_with_the_event_located_one(gait_j1):
    g = gait_j1
    th, p1, p2, gain = _reduced(g)
    wd = g.delta * g.theta_dot_b
    starts = np.array([0.5, 1.0, 1.5]) * wd
    out, _, fell = simulate_reduced_batch(th, p1, p2, g.delta, starts, 4)
    for k, s in enumerate(starts):
        r = simulate_reduced(th, p1, p2, g.delta, s, 4)
        assert fell[k] == r.fell
        if not r.fell:
            assert np.allclose(out[k], r.theta_dot_b, rtol=1e-5)
    F, t0 = np.array([[0.8, 0.2], [-0.9, 0.0], [-1.5, 0.0]]), np.array([2.0, 1.8, 1.2])
    out, _, fell = simulate_reduced_batch(th, p1, p2, g.delta, [wd] * 3, 4, gain, F, t0, 0.45)
    for k in range(3):
        r = simulate_reduced(th, p1, p2, g.delta, wd, 4, push=(gain, F[k], t0[k], 0.45))
        n = len(r.theta_dot_b)
        assert fell[k] == r.fell and np.allclose(out[k, :n], r.theta_dot_b, rtol=2e-3)
    assert not fell[0] and fell[2]  # the grid's two outcomes, both seen


def test_classes():
    fp = 5.0
    assert classify([4.0, 4.9, 4.99, 5.01], True, fp, 0.01) == ("recovered", 3)
    assert classify([5.0, 5.0], True, fp, 0.01) == ("recovered", 1)
    assert classify([4.0, 4.5, 4.8], True, fp, 0.01) == ("slow", None)
    assert classify([4.0, 5.0, 4.0, 5.0], True, fp, 0.01) == ("recovered", 4)
    assert classify([5.0], False, fp, 0.01) == ("fell", None)


def test_the_reduced_start_grid_ignores_the_hip_offset(gait_j1):
    grid = default_grid(gait_j1, 4, steps=8)
    red = reduced_prediction(gait_j1, grid)
    by_x = {}
    for p in red:
        by_x.setdefault(p["i"], set()).add(p["class"])
    assert all(len(v) == 1 for v in by_x.values())
    assert red[0]["class"] == "fell" and red[-1]["class"] == "recovered"


def _cli(*args, cwd):
    return walkover(*args, cwd=cwd, timeout=300)


@pytest.mark.long
def test_basin_command_maps_resumes_and_refuses_bad_input(j1_file, tmp_path):
    out = tmp_path / "map"
    r = _cli("basin", j1_file, "--grid", "2", "--steps", "3", "--workers", "1", "-o", str(out), "--json", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    res = json.loads(r.stdout.strip().splitlines()[-1])
    on_file = json.loads((out / "basin.json").read_text())
    assert res["recovered_fraction"] == on_file["recovered_fraction"] and len(on_file["points"]) == 4
    assert (out / "basin_map.png").stat().st_size > 10_000
    assert {p["class"] for p in on_file["points"]} <= {"recovered", "slow", "fell"}
    assert res["counts"]["fell"] >= 2  # the grid's slow column (0.2 x the cycle's theta_dot) rolls back
    again = _cli("basin", j1_file, "--grid", "2", "--steps", "3", "--workers", "1", "-o", str(out), cwd=tmp_path)
    assert again.returncode == 0 and "4 of 4 points already done" in again.stderr
    # the exact hinge is another map (its points are walked, not the weld's reused) with the same classes
    hinge = _cli("basin", j1_file, "--grid", "2", "--steps", "3", "--workers", "1", "--contact", "hinge", "-o", str(out),
                 "--json", cwd=tmp_path)
    assert hinge.returncode == 0 and "already done" not in hinge.stderr, hinge.stderr
    rows = json.loads(hinge.stdout.strip().splitlines()[-1])["points"]
    assert sorted((p["i"], p["j"], p["class"]) for p in rows) == \
        sorted((p["i"], p["j"], p["class"]) for p in on_file["points"])
    for bad, match in ((["--grid", "1"], "--grid=1 must be >= 2"), (["--x", "3:1"], "needs A < B"),
                       (["--pushes", "--y", "0:2"], "within 0:1")):
        r = _cli("basin", j1_file, *bad, "-o", str(tmp_path / "bad"), cwd=tmp_path)
        assert r.returncode == 2 and match in r.stderr and "Traceback" not in r.stderr
        assert not (tmp_path / "bad").exists()
    r = _cli("basin", "basin.json", "-o", ".", cwd=out)  # the map's own JSON as the gait: refused before any run
    assert r.returncode == 2 and "Traceback" not in r.stderr
