"""The fault corpus: bad and hostile inputs get a clear exit 2, false claims exit 1, and nothing is damaged.

Every command runs in-process through `walkover.cli.main.main`, so an exception escaping it is a
traceback and fails the case. Inputs are hashed before and after each case.
"""
import fcntl
import hashlib
import json
import math
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time

import pytest

import walkover
from walkover.cli.main import main

ROOT = os.geteuid() == 0


@pytest.fixture(scope="module")
def corpus(tmp_path_factory, gait_j1):
    return build_corpus(tmp_path_factory.mktemp("corpus"), gait_j1)


def build_corpus(d, gait):
    """A folder with a gait file, a short recording, links to both, foreign, special and hostile files."""
    gait.save(d / "g.json")
    cwd = os.getcwd()
    os.chdir(d)
    try:
        assert main(["validate", "g.json", "--steps", "3", "--perturb", "0", "--record", "run.mcap"]) in (0, 1)
    finally:
        os.chdir(cwd)
    os.symlink(d / "g.json", d / "g-link.json")
    os.link(d / "g.json", d / "g-hard.json")
    os.symlink(d / "run.mcap", d / "run-link.rrd")
    os.symlink(d / "run.mcap", d / "run-link.mcap")
    (d / "notes.txt").write_text("a researcher's notes\n")
    (d / "magic.mcap").write_bytes(b"\x89MCAP0\r\n")
    (d / "empty.mcap").write_bytes(b"")
    (d / "garbage.mcap").write_bytes(os.urandom(4096))
    (d / "a-folder").mkdir()
    os.mkfifo(d / "fifo.json")
    os.mkfifo(d / "fifo.mcap")
    g = json.loads((d / "g.json").read_text())
    (d / "inf.json").write_text(json.dumps(g).replace('"theta_dot_b": ' + json.dumps(g["theta_dot_b"]),
                                                      '"theta_dot_b": Infinity'))
    (d / "deep.json").write_text("[" * 100_000 + "]" * 100_000)
    big = dict(g, theta=[k * g["theta_b"] / 999_999 for k in range(1_000_000)])
    (d / "huge.json").write_text(json.dumps(big))
    return d


def tampered(d: dict, key, new) -> dict:
    """A copy of gait file `d` with one claim changed (`new`, or a plausible lie made from the true value)."""
    d = json.loads(json.dumps(d))
    box, field = (d[key[0]], key[1]) if isinstance(key, tuple) else (d, key)
    box[field] = _tamper(box[field]) if new is None else new
    return d


def _digest(folder) -> dict:
    out = {}
    for name in sorted(os.listdir(folder)):
        p = os.path.join(folder, name)
        if os.path.isfile(p) and not name.startswith("fifo"):
            out[name] = hashlib.sha256(open(p, "rb").read()).hexdigest()
        else:
            out[name] = "special"
    return out


def _cli(folder, argv, capsys):
    """(exit code, stdout, stderr) of one in-process command, in `folder`."""
    cwd = os.getcwd()
    os.chdir(folder)
    try:
        code = main(argv)
    finally:
        os.chdir(cwd)
    out = capsys.readouterr()
    return code, out.out, out.err


# (argv, expected message fragment): each must exit 2, leave every file as it was, create nothing
REFUSED = [
    # an output that is an input (directly, through a symlink or a hard link)
    (["validate", "g.json", "--record", "g.json"], "is the input"),
    (["disturb", "g.json", "--record", "g.json"], "is the input"),
    (["validate", "g.json", "--record", "g-link.json"], "is the input"),
    (["validate", "g.json", "--record", "g-hard.json"], "is the input"),
    (["validate", "g-link.json", "--record", "g-hard.json"], "is the input"),
    (["recover", "run.mcap", "-o", "run.mcap"], "is the input"),
    (["recover", "run.mcap", "-o", "run-link.mcap"], "is the input"),
    (["replay", "run.mcap", "--save", "run-link.rrd"], "is the input"),
    # two outputs of one command on one file
    (["validate", "g.json", "--record", "same.rrd", "--rerun", "save:same.rrd"], "both name"),
    (["validate", "g.json", "--record", "new.mcap", "--rerun", "save:run-link.rrd"], "exists and is not a"),
    # an existing file of another kind where an output would go
    (["validate", "g.json", "--record", "notes.txt"], "exists and is not a MCAP recording"),
    (["recover", "run.mcap", "-o", "g.json"], "exists and is not a MCAP recording"),
    (["synth", "--beta", "45", "-o", "notes.txt"], "exists and is not a gait file"),
    (["synth", "--beta", "45", "-o", "run.mcap"], "exists and is not a gait file"),
    # unusable output paths, for every writer
    (["synth", "--beta", "45", "-o", "a-folder"], "is a folder"),
    (["synth", "--beta", "45", "-o", ""], "the path is empty"),
    (["synth", "--beta", "45", "-o", "missing/g.json"], "does not exist"),
    (["synth", "--beta", "45", "-o", "notes.txt/g.json"], "is a file, not a folder"),
    (["synth", "--beta", "45", "-o", "fifo.json"], "not a regular file"),
    (["validate", "g.json", "--record", "a-folder"], "is a folder"),
    (["validate", "g.json", "--record", ""], "the path is empty"),
    (["validate", "g.json", "--record", "missing/r.mcap"], "does not exist"),
    (["validate", "g.json", "--record", "g.json/r.mcap"], "is a file, not a folder"),
    (["validate", "g.json", "--record", "fifo.mcap"], "not a regular file"),
    # a word meant as "no recording" is not taken as a file name (every run is recorded)
    (["validate", "g.json", "--record", "none"], "every run is recorded to MCAP"),
    (["disturb", "g.json", "--record", "Off"], "every run is recorded to MCAP"),
    (["validate", "g.json", "--record", "r.mcap", "--rerun", "save:missing/r.rrd"], "does not exist"),
    (["validate", "g.json", "--record", "r.mcap", "--rerun", "save:notes.txt/r.rrd"], "is a file, not a folder"),
    (["replay", "run.mcap", "--save", "missing/r.rrd"], "does not exist"),
    (["replay", "run.mcap", "--save", "notes.txt/r.rrd"], "is a file, not a folder"),
    (["recover", "run.mcap", "-o", "a-folder"], "is a folder"),
    (["recover", "run.mcap", "-o", ""], "the path is empty"),
    (["recover", "run.mcap", "-o", "missing/r.mcap"], "does not exist"),
    (["demo", "--out", "notes.txt"], "is a file, not a folder"),
    (["figures", "--out", "notes.txt/figs"], "is a file, not a folder"),
    (["sweep", "--beta", "40", "--output", "notes.txt"], "is a file, not a folder"),
    # bad sinks
    (["validate", "g.json", "--rerun", "connect:garbage"], "rerun+http://HOST:PORT/proxy"),
    (["validate", "g.json", "--rerun", "save:x.txt"], "must be one of"),
    (["validate", "g.json", "--rerun", "bogus"], "must be one of"),
    (["replay", "run.mcap", "--serve", "--bind", "not-an-address"], "not an IP address"),
    # bad recordings
    (["info", "magic.mcap"], "not a readable MCAP file"),
    (["replay", "magic.mcap", "--save", "m.rrd"], "cannot read it"),
    (["info", "a-folder"], "is a folder"),
    (["replay", "a-folder", "--save", "m.rrd"], "is a folder"),
    (["info", "empty.mcap"], "empty"),
    (["info", "garbage.mcap"], "not an MCAP file"),
    (["info", "fifo.mcap"], "not a regular file"),
    (["recover", "magic.mcap", "-o", "r.mcap"], "nothing to salvage"),
    (["info", "g.json"], "not an MCAP file"),
    # bad gait files
    (["check", "inf.json"], "Infinity"),
    (["check", "deep.json"], "nested too deeply"),
    (["check", "fifo.json"], "not a regular file"),
    (["check", "a-folder"], "is a folder"),
    (["check", "huge.json"], "'theta' must be a list of 200 to 20000"),
    (["validate", "fifo.json"], "not a regular file"),
    (["validate", "missing.json"], "no such file"),
    # bad options to synth (refused before any solve)
    (["synth", "--beta", "45", "--gamma", "-1", "-o", "x.json"], "gamma=-1"),
    (["synth", "--beta", "45", "--epsilon", "0", "-o", "x.json"], "epsilon=0"),
    (["synth", "--beta", "45", "--hip-floor", "-0.1", "-o", "x.json"], "hip_floor=-0.1"),
    (["synth", "--robot", "rabbit", "--hip-floor", "0.1", "-o", "x.json"], "--hip-floor is the acrobot walkover's"),
    (["synth", "--beta", "179.999", "-o", "x.json"], "[5, 170]"),
    (["synth", "--beta", "0.001", "-o", "x.json"], "[5, 170]"),
    (["synth", "--beta", "45", "--nodes", "100000", "-o", "x.json"], "nodes=100000"),
    (["synth", "--beta", "45", "--min-normal", "1e9", "-o", "x.json"], "not below the robot's weight"),
    (["synth", "--beta", "45", "--max-torque", "-1", "-o", "x.json"], "max_torque=-1"),
    (["synth", "--no-pin", "--friction", "-1", "-o", "x.json"], "friction=-1"),
    (["synth", "--beta", "auto", "--beta-range", "60:20", "-o", "x.json"], "LO < HI"),
    (["synth", "--beta", "auto", "--beta-range", "20:xx", "-o", "x.json"], "must be LO:HI"),
    (["synth", "--beta", "auto", "--beta-range", "1:60", "-o", "x.json"], "[5, 170]"),
    (["synth", "--beta", "auto", "--tangent", "120", "-o", "x.json"], "does not combine"),
    (["synth", "--beta", "45", "--slope", "max", "--no-pin", "-o", "x.json"], "pick one"),
    (["sweep", "--beta", "40:50:10", "--max-torque", "-1", "-o", "sw"], "max_torque=-1"),
    (["synth", "--beta", "45", "--clearance", "-1", "-o", "x.json"], "clearance=-1"),
    # runaway or nonsensical run options
    (["validate", "g.json", "--timestep", "1e-9"], "timestep=1e-09"),
    (["validate", "g.json", "--steps", "1000000000"], "steps=1000000000"),
    (["validate", "g.json", "--steps", "0"], "steps=0"),
    (["validate", "g.json", "--steps", "10000", "--timestep", "1e-5"], "samples"),
    (["validate", "g.json", "--perturb", "-1"], "perturb=-1"),
    (["validate", "g.json", "--thresholds", "fixed_point_rtol=-1"], "fixed_point_rtol=-1"),
    (["validate", "g.json", "--thresholds", "mu=nan"], "not a finite number"),
    (["validate", "g.json", "--torque-limit", "0"], "torque_limit=0"),
    (["disturb", "g.json", "--push=-1,0", "--start", "1000", "--duration", "1"], "the push starts after the run ends"),
    (["disturb", "g.json", "--push=-1,0", "--start", "1", "--duration", "-1"], "duration=-1"),
    (["sweep", "--beta", "5:170:0.001", "--output", "sw"], "more than"),
    (["sweep", "--beta", "200", "--output", "sw"], "[5, 170]"),
    (["sweep", "--beta", "40", "--workers", "0", "--output", "sw"], "--workers=0"),
    # the maps, the servo hip, the bipeds and multi-revolution walkovers
    (["basin", "g.json", "--grid", "1", "-o", "bm"], "--grid=1"),
    (["basin", "fifo.json", "-o", "bm"], "not a regular file"),
    (["basin", "g.json", "--pushes", "--y", "0:2", "-o", "bm"], "within 0:1"),
    (["basin", "g.json", "--off", "hdot", "--y=-80:80", "-o", "bm"], "+-50"),
    (["robustness", "g.json", "-o", "rb"], "--vary"),
    (["robustness", "g.json", "--vary", "m=0:1:3", "-o", "rb"], "> 0"),
    (["robustness", "g.json", "--vary", "m=0.9,1", "--map", "m,delay", "-o", "rb"], "--map"),
    (["robustness", "g.json", "--vary", "delay=0,900", "-o", "rb"], "500 ms"),
    (["validate", "g.json", "--servo-kv", "3"], "--servo-kv needs --hip servo"),
    (["validate", "g.json", "--hip", "servo", "--servo-kp", "-5"], "servo kp=-5"),
    (["synth", "--robot", "threelink", "--speed", "0", "-o", "x.json"], "--speed=0"),
    (["synth", "--beta", "45", "--step-length", "0.5", "-o", "x.json"], "walking gaits"),
    (["synth", "--robot", "rabbit", "--gait", "compass", "-o", "x.json"], "compass is the acrobot's"),
    (["synth", "--beta", "45", "--revolutions", "-1", "-o", "x.json"], "revolutions=-1"),
    (["synth", "--beta", "45", "--method", "bezier", "--degree", "40", "-o", "x.json"], "Bezier degree=40"),
    (["synth", "--beta", "45", "--method", "bezier", "--nodes", "100", "-o", "x.json"], "Gauss points"),
    (["synth", "--robot", "rabbit", "--phase", "swing", "-o", "x.json"], "--phase"),
    (["synth", "--robot", "threelink", "--max-torque=-1", "-o", "x.json"], "--max-torque=-1"),
    (["synth", "--robot", "threelink", "--impact-cone", "0.5", "-o", "x.json"], "--impact-cone is the acrobot walkover's"),
    (["synth", "--robot", "threelink", "--params", "m=1", "-o", "x.json"], "--params is the acrobot walkover's"),
    (["synth", "--robot", "rabbit", "--beta", "45", "-o", "x.json"], "--beta is the acrobot walkover's"),
    (["synth", "--robot", "threelink", "--landing-speed=-1", "-o", "x.json"], "--landing-speed=-1"),
    (["synth", "--robot", "threelink", "--clearance", "2", "-o", "x.json"], "--clearance=2"),
    (["synth", "--beta", "45", "--landing-speed", "0.2", "-o", "x.json"], "walking gaits"),
    (["cache", "build", "--nodes", "3"], "nodes=3"),
    (["cache", "build", "--jobs", "0"], "--jobs"),
    (["cache", "build", "--robot", "rabbit", "--transcription", "spline"], "acrobot's"),
    (["cache", "build", "--robot", "threelink", "--nodes", "500"], "--nodes"),
]
if ROOT:
    UNWRITABLE = []  # root writes anywhere; the permission checks cannot be exercised
else:
    UNWRITABLE = [(["synth", "--beta", "45", "-o", "/proc/g.json"], "cannot create files")]


@pytest.mark.parametrize("argv,match", REFUSED + UNWRITABLE, ids=lambda x: " ".join(x) if isinstance(x, list) else "")
def test_refused_with_exit_2_and_nothing_touched(corpus, capsys, argv, match):
    before = _digest(corpus)
    code, out, err = _cli(corpus, argv, capsys)
    assert code == 2, (out, err)
    assert match in err, err
    assert _digest(corpus) == before  # inputs byte-identical, no new file, no stray .part


def test_a_pipe_closed_early_ends_quietly(corpus):
    """`walkover info X | head -1`: the reader is gone before walkover writes (its read end closed at once)."""
    proc = subprocess.Popen([sys.executable, "-m", "walkover", "info", "run.mcap"], cwd=corpus,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    proc.stdout.close()
    err = proc.stderr.read().decode()
    proc.wait(60)
    assert "Traceback" not in err and "BrokenPipe" not in err, err
    assert proc.returncode == 0


def test_outputs_honour_the_umask(tmp_path, gait_j1):
    old = os.umask(0o022)
    try:
        gait_j1.save(tmp_path / "g.json")
        from walkover.common.files import write_atomic

        write_atomic(tmp_path / "t.csv", "a,b\n")
    finally:
        os.umask(old)
    assert oct((tmp_path / "g.json").stat().st_mode & 0o777) == oct(0o644)
    assert oct((tmp_path / "t.csv").stat().st_mode & 0o777) == oct(0o644)


def test_json_runs_print_an_error_object_on_exit_2(corpus, capsys):
    code, out, _ = _cli(corpus, ["validate", "g.json", "--record", "g.json", "--json"], capsys)
    last = json.loads(out.strip().splitlines()[-1])
    assert code == 2 and last["exit_code"] == 2 and "is the input" in last["error"]


def test_a_biped_gait_file_is_a_gait_file_to_replace_and_a_foreign_one_is_not(tmp_path):
    """A gait written again over an earlier biped gait file replaces it with a note (both schemas are gait files);
    a JSON file of another schema stays refused without --force."""
    from walkover.common.outputs import Output, OutputError, plan_outputs

    (tmp_path / "tl.json").write_text('{"schema": "walkover.biped-gait/1", "robot": "threelink"}')
    (tmp_path / "x.json").write_text('{"schema": "something.else/1"}')
    notes = plan_outputs([Output("-o", str(tmp_path / "tl.json"), "gait")])
    assert any("replacing the earlier gait file" in n for n in notes)
    with pytest.raises(OutputError, match="not a gait file"):
        plan_outputs([Output("-o", str(tmp_path / "x.json"), "gait")])


def test_force_replaces_a_foreign_file_and_an_earlier_recording_is_replaced_with_a_note(corpus, capsys, tmp_path):
    import shutil

    for name in ("g.json", "run.mcap"):
        shutil.copy(corpus / name, tmp_path / name)
    (tmp_path / "old.txt").write_text("not a recording")
    code, _, err = _cli(tmp_path, ["recover", "run.mcap", "-o", "old.txt", "--force"], capsys)
    assert code == 0 and "--force given" in err, err
    assert (tmp_path / "old.txt").read_bytes().startswith(b"\x89MCAP0\r\n")
    code, _, err = _cli(tmp_path, ["recover", "run.mcap", "-o", "old.txt"], capsys)
    assert code == 0 and "replacing the earlier MCAP recording old.txt" in err


CLAIMS = [("tangent_deg", 10.0)] + [(("budgets", k), None) for k in (
    "tau_peak", "grf_min_normal", "grf_max_normal", "grf_max_friction_ratio", "impact_impulse",
    "impact_friction_ratio", "trailing_foot_vz", "trailing_foot_lifts", "clearance_min", "weight")] + [
    (("margins", "clearance"), 0.3), (("margins", "epsilon1"), 0.6), ("delta", None), ("eigenvalue", None),
    ("theta_dot_b", None), ("period", None), ("theta_b", None)]


def _tamper(value):
    if isinstance(value, bool):
        return not value
    if isinstance(value, list):
        return [1.1 * v for v in value]
    if value is None:  # an infinite friction ratio claimed finite
        return 0.05
    return 1.1 * value if value else 0.5


@pytest.mark.parametrize("key,new", CLAIMS, ids=lambda x: ".".join(x) if isinstance(x, tuple) else str(x))
def test_each_tampered_claim_fails_check(tmp_path, capsys, gait_pin_free_file, key, new):
    d = tampered(json.loads(gait_pin_free_file.read_text()), key, new)
    (tmp_path / "t.json").write_text(json.dumps(d))
    code, out, err = _cli(tmp_path, ["check", "t.json"], capsys)
    assert code == 1, (out, err)
    assert "FAIL" in out and "Traceback" not in err


def test_an_honest_file_passes_check(tmp_path, capsys, gait_pin_free_file):
    code, out, _ = _cli(gait_pin_free_file.parent, ["check", gait_pin_free_file.name], capsys)
    assert code == 0 and "FAIL" not in out


@pytest.fixture(scope="module")
def gait_pin_free_file(tmp_path_factory):
    """The pin-free gait: every budget field is set, and its friction ratio is finite."""
    from walkover.synthesis.synthesize import synthesize_pin_free
    from walkover.theory.params import Params

    path = tmp_path_factory.mktemp("pinfree") / "nopin.json"
    synthesize_pin_free(Params()).save(path)
    return path


API_MISUSE = [
    (lambda g: walkover.run(g, steps=2.5), TypeError, "steps"),
    (lambda g: walkover.run(g, steps="3"), TypeError, "steps"),
    (lambda g: walkover.run(g, timestep=0), ValueError, "timestep"),
    (lambda g: walkover.run(g, mu=-1), ValueError, "mu"),
    (lambda g: walkover.run(g, kp=None), TypeError, "kp"),
    (lambda g: walkover.run(g, robot="m=1"), TypeError, "robot"),
    (lambda g: walkover.run(g, pushes=[{"force": (1, 0)}]), TypeError, "pushes[0]"),
    (lambda g: walkover.run(g, contact="glue"), ValueError, "contact"),
    (lambda g: walkover.run(g, integrator="rk45"), ValueError, "integrator"),
    (lambda g: walkover.run(None), TypeError, "gait"),
    (lambda g: walkover.run({"theta": []}), TypeError, "gait"),
    (lambda g: walkover.validate(g, perturb="x"), TypeError, "perturb"),
    (lambda g: walkover.validate(None), TypeError, "gait"),
    (lambda g: walkover.check("g.json"), TypeError, "gait"),
    (lambda g: walkover.Budgets(max_torque="abc"), TypeError, "max_torque"),
    (lambda g: walkover.Budgets(friction=-1), ValueError, "friction"),
    (lambda g: walkover.Margins(gamma=-1), ValueError, "gamma"),
    (lambda g: walkover.Push(None, 1.0, 1.0), TypeError, "force"),
    (lambda g: walkover.Push((1.0, 0.0), "soon", 1.0), TypeError, "start"),
    (lambda g: walkover.synthesize(None, 45.0), TypeError, "params"),
    (lambda g: walkover.synthesize(walkover.Params(), "45"), TypeError, "beta_deg"),
    (lambda g: walkover.synthesize(walkover.Params(), 45.0, nodes=2.5), TypeError, "nodes"),
    (lambda g: walkover.synthesize(walkover.Params(), 45.0, cost="J9"), ValueError, "cost"),
    (lambda g: walkover.synthesize_pin_free(walkover.Params(), friction=-1), ValueError, "friction"),
    (lambda g: walkover.synthesize_pin_free(None), TypeError, "params"),
    (lambda g: walkover.Params(m="0.3"), ValueError, "m="),
    (lambda g: walkover.load_gait(None), TypeError, None),
]


@pytest.mark.parametrize("call,error,name", API_MISUSE, ids=[str(k) for k in range(len(API_MISUSE))])
def test_public_api_names_the_bad_argument(gait_j1, call, error, name):
    with pytest.raises(error) as info:
        call(gait_j1)
    assert name is None or name in str(info.value)


def test_two_runs_at_once_in_one_process_are_refused_clearly(gait_j1):
    """MuJoCo's control callback is process-global: a second concurrent run must not corrupt the first."""
    started, release, errors = threading.Event(), threading.Event(), []

    class Hold:
        def sample(self, smp):
            if not started.is_set():
                started.set()
                release.wait(30)

        def impact(self, imp):
            pass

        def disturbance(self, push, active, t):
            pass

        def event(self, t, text, level="info"):
            pass

    def first():
        try:
            errors.append(walkover.run(gait_j1, 2, observers=[Hold()]))
        except Exception as e:  # noqa: BLE001 - reported below
            errors.append(e)

    t = threading.Thread(target=first)
    t.start()
    assert started.wait(60)
    with pytest.raises(RuntimeError, match="another walkover run is in progress"):
        walkover.run(gait_j1, 2)
    release.set()
    t.join(60)
    alone = walkover.run(gait_j1, 2)
    assert errors[0].steps_completed == 2
    # the interrupted-by-nobody first run equals a run made alone
    assert [i.theta_dot_minus for i in errors[0].impacts] == [i.theta_dot_minus for i in alone.impacts]


def test_mujoco_warnings_reach_the_result_not_the_working_folder(gait_j1, tmp_path, monkeypatch):
    """An unstable run (absurd gains) makes MuJoCo warn; the warning is kept and no MUJOCO_LOG.TXT appears."""
    monkeypatch.chdir(tmp_path)
    res = walkover.run(gait_j1, 1, kp=1e14, kd=1e10, native=False)
    assert res.warnings and any("unstable" in w.lower() or "nan" in w.lower() for w in res.warnings), res.warnings
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()


def _listening_ports() -> dict[int, set[str]]:
    """Local TCP ports in LISTEN state and the addresses they are bound to, from /proc/net/tcp{,6}."""
    out: dict[int, set[str]] = {}
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        if not os.path.exists(table):
            continue
        for line in open(table).readlines()[1:]:
            local, state = line.split()[1], line.split()[3]
            if state == "0A":
                addr, port = local.split(":")
                out.setdefault(int(port, 16), set()).add(addr)
    return out


@pytest.fixture
def serve_turn():
    """The rerun server's ports are one resource: the tests that serve take turns, whichever worker runs them."""
    with open(os.path.join(tempfile.gettempdir(), "walkover-tests-serve.lock"), "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        yield


def _serve(corpus, sigint_ignored=False):
    """`walkover replay run.mcap --serve` once it serves (SIGINT ignored from the start, as in a shell's
    background job, if asked)."""
    ports = (9876, 9090)
    if any(p in _listening_ports() for p in ports):
        pytest.skip("a rerun server already listens on 9876/9090")
    ignore = (lambda: signal.signal(signal.SIGINT, signal.SIG_IGN)) if sigint_ignored else None
    proc = subprocess.Popen([sys.executable, "-m", "walkover", "replay", "run.mcap", "--serve"], cwd=corpus,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=ignore)
    deadline = time.monotonic() + 60
    line = ""
    while "serving" not in line:  # the review is sent and walkover waits for Ctrl-C
        if proc.poll() is not None or time.monotonic() > deadline:
            proc.kill()
            pytest.fail(f"walkover did not serve: {proc.communicate()}")
        line = proc.stderr.readline()
    return proc, ports


def _stopped(proc, ports, sig):
    """Send `sig`; walkover must exit 0 and take the server with it."""
    proc.send_signal(sig)
    try:
        proc.wait(30)
    except subprocess.TimeoutExpired:
        proc.kill()
        raise
    assert proc.returncode == 0
    deadline = time.monotonic() + 10
    while any(p in _listening_ports() for p in ports) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert not any(p in _listening_ports() for p in ports)  # the server went away with walkover


def test_serve_binds_to_loopback_only(corpus, serve_turn):
    proc, ports = _serve(corpus)
    try:
        listening = _listening_ports()
        for p in ports:  # 0100007F is 127.0.0.1 in /proc's byte order
            assert listening[p] <= {"0100007F", "00000000000000000000000001000000"}, listening[p]
    finally:
        _stopped(proc, ports, signal.SIGINT)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["ctrl-c", "sigterm"])
def test_a_served_review_stops_on_ctrl_c_or_sigterm_even_started_in_the_background(corpus, serve_turn, sig):
    """Started with SIGINT ignored (a shell's `&`), walkover still stops on Ctrl-C as it says, and SIGTERM
    (`kill`) does not leave the server, which runs in a session of its own, behind."""
    proc, ports = _serve(corpus, sigint_ignored=True)
    _stopped(proc, ports, sig)


KILL_AFTER = """
import os, sys
import mcap.writer
from walkover.recording.salvage import recover
add, n = mcap.writer.Writer.add_message, [0]
def dying(self, *a, **k):
    n[0] += 1
    if n[0] == int(sys.argv[3]):
        os._exit(9)  # what SIGKILL does: no cleanup, no footer
    return add(self, *a, **k)
mcap.writer.Writer.add_message = dying
recover(sys.argv[1], sys.argv[2])
"""


def test_a_killed_recover_leaves_a_file_that_recover_reads(corpus, tmp_path):
    from walkover.recording.salvage import recover

    r = subprocess.run([sys.executable, "-c", KILL_AFTER, str(corpus / "run.mcap"), str(tmp_path / "part.mcap"),
                        "1500"], capture_output=True, text=True, timeout=120)
    assert r.returncode == 9, r.stderr
    assert [p.name for p in tmp_path.iterdir()] == ["part.mcap"]  # no stray temporary file
    out = recover(str(tmp_path / "part.mcap"), str(tmp_path / "fixed.mcap"))
    assert not out["source_was_complete"] and out["messages"] > 0 and math.isfinite(out["messages"])


def test_ctrl_c_during_an_ipopt_solve_stops_synth_with_130_and_writes_nothing(tmp_path):
    """SIGINT in the middle of the budgeted solve: the solve stops, synth says "interrupted" and exits 130, and no
    gait file appears. (Raised inside IPOPT's callback, CasADi swallowed it: the solve failed, the synthesis went
    on to its eased retry and wrote that gait, exit 0.)"""
    out = tmp_path / "g.json"
    # Ctrl-C as in a terminal, even where this run was started with SIGINT ignored (a shell's `&`, some CI)
    proc = subprocess.Popen([sys.executable, "-m", "walkover", "synth", "--beta", "45", "-o", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    budgeted, lines = False, []
    for line in proc.stderr:  # the solve after "with budgets:" is the budgeted one, of about 50 iterations
        lines.append(line)
        budgeted = budgeted or "with budgets:" in line
        if budgeted and "IPOPT iteration 25" in line:
            break
    assert budgeted and "IPOPT iteration 25" in lines[-1], "".join(lines)
    proc.send_signal(signal.SIGINT)
    rest = proc.stderr.read()
    assert proc.wait(timeout=60) == 130, "".join(lines) + rest
    assert "walkover synth: interrupted" in rest and "Traceback" not in rest and not out.exists()
