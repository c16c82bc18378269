"""The command-line contract: exit codes, JSON last line, no half-written files, no tracebacks."""
import json
import subprocess
import sys

import pytest


def run(*args, timeout=300):
    return subprocess.run([sys.executable, "-m", "walkover", *args], capture_output=True, text=True, timeout=timeout)


def test_synth_writes_file_and_json(tmp_path):
    out = tmp_path / "g.json"
    r = run("synth", "--beta", "45", "-o", str(out), "--json")
    assert r.returncode == 0, r.stderr
    summary = json.loads(r.stdout.strip().splitlines()[-1])
    for key in ("beta_deg", "slope_deg", "cost", "tangent_deg", "delta", "eigenvalue", "theta_dot_b", "period",
                "theta_b", "solve_seconds", "iterations"):
        assert key in summary
    assert 0 < summary["eigenvalue"] < 1 and out.exists()
    r = run("check", str(out), "--json")
    assert r.returncode == 0 and json.loads(r.stdout.strip().splitlines()[-1])["passed"]


@pytest.mark.parametrize("args,code,match", [
    (["--beta", "90"], 3, "Proposition 2"),
    (["--beta", "45", "--tangent", "250"], 3, "Proposition 2 condition"),
    (["--beta", "45", "--clearance", "3"], 4, "did not converge"),
    (["--beta", "nan"], 2, "not a finite number"),
    (["--beta", "200"], 2, "between 0 and 180"),
    (["--beta", "45", "--params", "m=-1"], 2, "m=-1"),
    (["--beta", "45", "--params", "lc=abc"], 2, "not a number"),
    (["--beta", "45", "--cost", "J3"], 2, "invalid choice"),
    (["--beta", "45", "--nodes", "3"], 2, "too few"),
    (["--beta", "45", "--slope", "45"], 2, "slope"),
])
def test_synth_failures(tmp_path, args, code, match):
    out = tmp_path / "g.json"
    r = run("synth", *args, "-o", str(out))
    assert r.returncode == code, (r.stdout, r.stderr)
    assert match in r.stderr
    assert "Traceback" not in r.stderr
    assert not out.exists()
    assert not list(tmp_path.iterdir())


def test_check_bad_and_dishonest_files(tmp_path, gait_j1):
    (tmp_path / "junk.json").write_text("garbage")
    r = run("check", str(tmp_path / "junk.json"))
    assert r.returncode == 2 and "not JSON" in r.stderr and "Traceback" not in r.stderr
    gait_j1.save(tmp_path / "g.json")
    d = json.loads((tmp_path / "g.json").read_text())
    d["eigenvalue"] = 0.01
    (tmp_path / "lie.json").write_text(json.dumps(d))
    r = run("check", str(tmp_path / "lie.json"))
    assert r.returncode == 1 and "FAIL" in r.stdout and "claimed eigenvalue" in r.stdout


def test_help_documents_commands():
    r = run("synth", "--help")
    assert r.returncode == 0 and "--tangent" in r.stdout and "exit" in r.stdout.lower()
