"""The command-line contract: exit codes, JSON last line, no half-written files, no tracebacks."""
import json
import re
import subprocess
import sys
import tempfile

import pytest
from command_line import walkover

WORKDIR = tempfile.mkdtemp(prefix="walkover-cli-")  # default recordings/ land here, not in the checkout


def run(*args, timeout=300):
    return walkover(*args, timeout=timeout, cwd=WORKDIR)


def test_a_forked_command_is_what_a_new_interpreter_runs(tmp_path, gait_j1):
    """The tests' `walkover(...)` (forked from a process that imported the package) gives the exit code, stdout
    and stderr that `python -m walkover` gives: successes, usage errors and refused inputs."""
    gait = tmp_path / "g.json"
    gait_j1.save(gait)
    cases = [["--version"], ["synth", "--bogus"], ["synth", "--beta", "nan", "-o", str(tmp_path / "x.json")],
             ["check", str(gait), "--json"], ["check", str(tmp_path / "missing.json")]]
    codes = set()
    for args in cases:
        forked = walkover(*args, cwd=tmp_path)
        codes.add(forked.returncode)
        new = subprocess.run([sys.executable, "-m", "walkover", *args], capture_output=True, text=True, cwd=tmp_path,
                             timeout=120)
        assert (forked.returncode, forked.stdout, forked.stderr) == (new.returncode, new.stdout, new.stderr), args
    assert codes == {0, 2}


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
    # the same infeasible clearance as test_synthesis's library test, where IPOPT fails: the energy envelope,
    # asked before any solve, finds no configuration 3 m above the ground
    (["--beta", "45", "--clearance", "3"], 3, "no VHC exists"),
    (["--beta", "nan"], 2, "not a finite number"),
    (["--beta", "200"], 2, "must lie in [5, 170]"),
    (["--beta", "45", "--params", "m=-1"], 2, "m=-1"),
    (["--beta", "45", "--params", "lc=abc"], 2, "not a number"),
    (["--beta", "45", "--cost", "J3"], 2, "invalid choice"),
    (["--beta", "45", "--nodes", "3"], 2, "nodes=3 must be >= 10"),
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


@pytest.fixture(scope="module")
def gait_file(tmp_path_factory, gait_j2):
    path = tmp_path_factory.mktemp("g") / "j2.json"
    gait_j2.save(path)
    return path


def test_validate_json_contract(gait_file):
    r = run("validate", str(gait_file), "--steps", "8", "--json")
    assert " inf" not in r.stdout.rsplit("\n", 2)[0]  # a pinned run has no friction ratio: n/a, not inf
    assert r.returncode == 0, r.stdout[-2000:]
    out = json.loads(r.stdout.strip().splitlines()[-1])
    for key in ("steps_completed", "fell", "impact_map_error", "mass_matrix_error", "real_time_factor"):
        assert key in out
    for key in ("theta_dot_b", "eigenvalue", "period"):
        assert key in out["predicted"] and key in out["measured"]
    for key in ("min_normal", "max_friction_ratio", "predicted_min_normal"):
        assert key in out["grf"]
    assert out["steps_completed"] == 8 and "step   8/8" in r.stderr


def test_disturb_json_contract(gait_file):
    r = run("disturb", str(gait_file), "--json", "--steps", "12")
    out = json.loads(r.stdout.strip().splitlines()[-1])
    assert r.returncode == 0 and out["recovered"] and out["recovery_steps"] >= 1 and not out["fell"]


def test_disturb_reports_fall_with_exit_1(gait_file):
    r = run("disturb", str(gait_file), "--push=-60,0", "--start", "1.0", "--duration", "0.5", "--json")
    out = json.loads(r.stdout.strip().splitlines()[-1])
    assert r.returncode == 1 and out["fell"] and out["fall_reason"] and "Traceback" not in r.stderr
    text = r.stdout.rsplit("\n", 2)[0]  # the report, without the JSON line
    assert "None" not in text and "nan" not in text and " inf" not in text  # n/a where there is no number
    assert not re.search(r"n/a (N|rad/s)\b", text)  # and no unit after it
    lines = text.splitlines()
    why = next(k for k, line in enumerate(lines) if line.strip().startswith("why it failed:"))
    assert why < next(k for k, line in enumerate(lines) if "[FAIL]" in line)  # the reason comes first
    assert out["fall_reason"] in lines[why]


@pytest.mark.parametrize("args,match", [
    (["--steps", "0"], "steps=0"),
    (["--kp", "-1"], "kp=-1"),
    (["--robot-params", "m=-2"], "m=-2"),
    (["--thresholds", "speed=1"], "unknown threshold"),
    (["--timestep", "0.1"], "timestep=0.1"),
    (["--contact", "friction", "--mu", "-1"], "mu=-1"),
    (["--contact", "glue"], "invalid choice"),
])
def test_validate_bad_input(gait_file, args, match):
    r = run("validate", str(gait_file), *args)
    assert r.returncode == 2 and match in r.stderr and "Traceback" not in r.stderr


@pytest.mark.parametrize("content,match", [("{bad", "not JSON"), ('{"schema": "x"}', "unknown schema")])
def test_validate_bad_gait_file(tmp_path, content, match):
    (tmp_path / "g.json").write_text(content)
    for cmd in ("validate", "disturb"):
        r = run(cmd, str(tmp_path / "g.json"))
        assert r.returncode == 2 and match in r.stderr and "Traceback" not in r.stderr
    r = run("validate", str(tmp_path / "missing.json"))
    assert r.returncode == 2 and "no such file" in r.stderr


def test_disturb_bad_force(gait_file):
    r = run("disturb", str(gait_file), "--push", "abc")
    assert r.returncode == 2 and "FX,FZ" in r.stderr
    r = run("disturb", str(gait_file), "--push", "1,0")
    assert r.returncode == 2 and "--start" in r.stderr


def test_cache_command_refuses_what_it_cannot_do_and_lists_what_is_kept(tmp_path):
    """`walkover cache`: with the cache off, or for fewer intervals than synth accepts, exit 2 saying what to do;
    `show` lists the built NLPs and which are compiled and counts the rest; `clear` removes what walkover keeps
    (NLPs with their libraries, envelope bounds, native libraries) and nothing else, and with `--unused-for DAYS`
    only what no run has loaded for that long."""
    import os
    import time

    env = {**os.environ, "WALKOVER_CACHE_DIR": "off"}
    r = walkover("cache", "build", env=env, cwd=WORKDIR, timeout=60)
    assert r.returncode == 2 and "WALKOVER_CACHE_DIR" in r.stderr and "Traceback" not in r.stderr
    env["WALKOVER_CACHE_DIR"] = str(tmp_path)
    r = walkover("cache", "build", "--nodes", "3", env=env, cwd=WORKDIR, timeout=60)
    assert r.returncode == 2 and "nodes" in r.stderr and not list(tmp_path.iterdir())
    r = walkover("cache", "build", "--robot", "rabbit", "--transcription", "spline", env=env, cwd=WORKDIR, timeout=60)
    assert r.returncode == 2 and "acrobot's" in r.stderr and not list(tmp_path.iterdir())
    a_old, b_old = "envelope-" + "a" * 32 + ".json", "walkover_control-" + "a" * 16 + ".so"
    a_new, b_new = "envelope-" + "b" * 32 + ".json", "walkover_control-" + "b" * 16 + ".so"
    for name in ("nlp-a.casadi", "nlp-a.so", "nlp-b.casadi", "notes.txt", "other-lib.so", a_old, b_old, a_new, b_new):
        (tmp_path / name).write_bytes(b"x" * 1000)
    r = walkover("cache", "show", "--json", env=env, cwd=WORKDIR, timeout=60)
    shown = json.loads(r.stdout.strip().splitlines()[-1])
    assert r.returncode == 0 and [e["compiled"] for e in shown["entries"]] == [True, False]
    assert shown["envelope_bounds"] == 2 and len(shown["native_libraries"]) == 2 and "2 native library" in r.stdout
    r = walkover("cache", "clear", "--unused-for", "-1", env=env, cwd=WORKDIR, timeout=60)
    assert r.returncode == 2 and "--unused-for" in r.stderr and len(list(tmp_path.iterdir())) == 9
    old = time.time() - 40 * 86400.0
    for name in ("nlp-a.casadi", "nlp-a.so", a_old, b_old, "other-lib.so"):  # last loaded 40 days ago; the rest today
        os.utime(tmp_path / name, (old, old))
    r = walkover("cache", "clear", "--unused-for", "30", env=env, cwd=WORKDIR, timeout=60)
    assert r.returncode == 0 and sorted(p.name for p in tmp_path.iterdir()) == sorted(
        [a_new, "nlp-b.casadi", "notes.txt", "other-lib.so", b_new])  # files not named as walkover's stay
    (tmp_path / "nlp-b.so").write_bytes(b"x" * 1000)
    r = walkover("cache", "clear", "--json", env=env, cwd=WORKDIR, timeout=60)
    assert r.returncode == 0 and sorted(p.name for p in tmp_path.iterdir()) == ["notes.txt", "other-lib.so"]
    removed = json.loads(r.stdout.strip().splitlines()[-1])["removed"]
    assert sorted(os.path.basename(f) for f in removed) == sorted([a_new, "nlp-b.casadi", "nlp-b.so", b_new])  # once each
