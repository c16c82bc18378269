"""What every command shares: exit codes, the usage error, argument types, JSON output and progress."""
from __future__ import annotations

import argparse
import contextlib
import json
import math
import sys
import time

from walkover.common.values import InvalidArgument, json_safe

EXIT_OK, EXIT_CHECK, EXIT_USAGE, EXIT_NO_GAIT, EXIT_SOLVER = 0, 1, 2, 3, 4


class UsageError(InvalidArgument):
    """Bad input: the message says what is wrong and what to do; the command exits 2 with nothing written."""


def finite_float(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not a number") from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"'{text}' is not a finite number")
    return v


def tangent_arg(text: str):
    return "auto" if text == "auto" else finite_float(text)


def emit_json(obj: dict) -> None:
    print(json.dumps(json_safe(obj), allow_nan=False))


def progress(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


@contextlib.contextmanager
def keeping_recording(command: str, path: str):
    """Ctrl-C or SIGTERM during a recorded run: say once where the recording so far is (cli.main then stays quiet)."""
    try:
        yield
    except (KeyboardInterrupt, SystemExit) as e:
        print(f"walkover {command}: interrupted; the recording so far is kept in {path}", file=sys.stderr)
        e.reported = True
        raise


def serve_until_interrupted(review, what: str) -> None:
    """Keep a served rerun review up until Ctrl-C or SIGTERM, then stop its server."""
    import signal

    def interrupt(signum, frame):
        raise KeyboardInterrupt

    # a shell's background job starts with SIGINT ignored, and SIGTERM's default would end walkover without
    # the exit handlers, leaving the server (its own session) running: both end the wait here instead
    previous = {s: signal.signal(s, interrupt) for s in (signal.SIGINT, signal.SIGTERM)}
    try:  # the announcement inside: a Ctrl-C right after it is the normal way to stop
        print(f"serving {what} until Ctrl-C (rerun --connect {review.url})", file=sys.stderr, flush=True)
        while True:
            time.sleep(1.0)
    except KeyboardInterrupt:
        pass
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
        review.stop()


def add_executor_arguments(p: argparse.ArgumentParser) -> None:
    """--workers and --executor, shared by every command that runs many points (sweep, basin, robustness)."""
    import os

    p.add_argument("--workers", type=int, default=max(1, (os.cpu_count() or 2)), help="parallel processes")
    p.add_argument("--executor", choices=["local", "ray"], default="local",
                   help="local processes, or a Ray cluster (RAY_ADDRESS, else a local Ray instance)")


def check_executor(a) -> None:
    """The worker count in range, and Ray importable when asked for (exit 2 before any work otherwise)."""
    from walkover.common.values import integer

    integer("--workers", a.workers, low=1, high=256)
    if a.executor == "ray":
        try:
            import ray  # noqa: F401
        except ImportError:
            raise UsageError("--executor ray needs Ray: pip install 'walkover[ray]'") from None


def load_gait(path: str):
    from walkover.gait.gait import Gait

    return Gait.load(path)
