"""The scripts in examples/ run against the public API and say what they measured."""
import pathlib
import subprocess
import sys

import pytest
import rerun.chunk as rc

EXAMPLES = pathlib.Path(__file__).parent.parent / "examples"


@pytest.fixture(scope="module")
def gait_file(tmp_path_factory, gait_j1):
    path = tmp_path_factory.mktemp("ex") / "g.json"
    gait_j1.save(path)
    return path


def _run(*args, cwd):
    return subprocess.run([sys.executable, *map(str, args)], capture_output=True, text=True, cwd=cwd, timeout=600)


def test_validate_example_reports_prediction_and_measurement(gait_file, tmp_path):
    r = _run(EXAMPLES / "validate_gait.py", gait_file, 12, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    line = next(x for x in r.stdout.splitlines() if x.strip().startswith("theta_dot_b"))
    predicted, measured = float(line.split()[2]), float(line.split()[4])
    assert abs(measured / predicted - 1) < 5e-3


def test_push_sweep_example_recovers_small_push_and_reports_each(gait_file, tmp_path):
    r = _run(EXAMPLES / "push_sweep.py", gait_file, "--quick", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    rows = [x for x in r.stdout.splitlines() if x.strip().endswith(("recovered", "converging")) or "fell" in x]
    assert len(rows) == 2 and "recovered" in rows[0]


def test_replay_example_writes_a_review_rerun_can_read(gait_file, tmp_path):
    r = _run(EXAMPLES / "replay_rerun.py", gait_file, tmp_path / "out", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    entities = {ch.entity_path for ch in rc.RrdReader(str(tmp_path / "out" / "run.rrd")).store().stream()}
    assert {"/plots/theta_dot/theta_dot", "/robot/world/legs"} <= entities
