"""Runs `walkover ...` for the tests, each call in a process of its own, as a shell would.

The processes are forked from one that imported the package once (multiprocessing's forkserver), so a call
pays for its own work and not for the 1.4 s of imports (numpy, CasADi, SciPy, MuJoCo) a new interpreter
pays. A call that needs a new interpreter (signals, the console script) uses subprocess itself, and so does
`walkover` here for `render` and for calls that set MUJOCO_* variables: mujoco picks its GL backend from
MUJOCO_GL when it is imported, and `render` sets that variable before it imports mujoco.
"""
from __future__ import annotations

import atexit
import io
import multiprocessing
import os
import subprocess
import sys
import tempfile
import traceback

# What the commands import before their work starts. rerun comes before the modules that import it lazily.
PRELOAD = ["rerun", "scipy.interpolate", "scipy.integrate", "walkover.cli.main", "walkover.physics.runner",
           "walkover.theory.reduced", "walkover.synthesis.synthesize", "walkover.recording.mcap",
           "walkover.recording.review"]
_context = None


def _forkserver():
    global _context
    if _context is None:
        _context = multiprocessing.get_context("forkserver")
        _context.set_forkserver_preload(PRELOAD)
    return _context


def _command(args, cwd, env, out_path, err_path):
    """The child: the caller's folder and environment, stdout and stderr to files, then the command line."""
    os.chdir(cwd)
    os.environ.clear()
    os.environ.update(env)
    for fd, path in ((1, out_path), (2, err_path)):
        opened = os.open(path, os.O_WRONLY | os.O_TRUNC)
        os.dup2(opened, fd)
        os.close(opened)
    sys.stdout = io.TextIOWrapper(io.FileIO(1, "w", closefd=False), encoding="utf-8")
    sys.stderr = io.TextIOWrapper(io.FileIO(2, "w", closefd=False), encoding="utf-8", errors="backslashreplace",
                                  line_buffering=True)
    sys.argv = ["walkover", *args]
    from walkover.cli.main import main

    try:
        code = main(list(args))
    except SystemExit as e:  # argparse's usage errors
        code = e.code if isinstance(e.code, int) else (0 if e.code is None else 1)
        if not isinstance(e.code, int | None):
            print(e.code, file=sys.stderr)
    except BaseException:  # noqa: BLE001 - what the interpreter does with an uncaught exception
        traceback.print_exc()
        code = 1
    atexit._run_exitfuncs()
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)


def walkover(*args, cwd=None, env=None, timeout=600) -> subprocess.CompletedProcess:
    """`walkover ARGS` in `cwd` with `env` (default: this process's), stdout and stderr captured as text."""
    args = [str(a) for a in args]
    env = dict(os.environ if env is None else env)
    if args[:1] == ["render"] or any(k.startswith("MUJOCO_") and env.get(k) != os.environ.get(k)
                                     for k in {*env, *os.environ}):
        return subprocess.run([sys.executable, "-m", "walkover", *args], capture_output=True, text=True, cwd=cwd,
                              env=env, timeout=timeout)
    with tempfile.TemporaryDirectory(prefix="walkover-cli-") as tmp:
        out, err = os.path.join(tmp, "stdout"), os.path.join(tmp, "stderr")
        for path in (out, err):
            open(path, "w").close()
        proc = _forkserver().Process(target=_command, args=(args, os.path.abspath(cwd or os.getcwd()),
                                                             env, out, err))
        proc.start()
        proc.join(timeout)
        if proc.exitcode is None:
            proc.kill()
            proc.join()
            raise subprocess.TimeoutExpired(["walkover", *args], timeout)
        with open(out, encoding="utf-8") as f, open(err, encoding="utf-8") as g:
            return subprocess.CompletedProcess(["walkover", *args], proc.exitcode, f.read(), g.read())
