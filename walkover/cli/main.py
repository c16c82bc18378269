"""The `walkover` command line: one parser, one module per command group.

Exit codes: 0 success, 1 a check failed, 2 bad input, 3 no gait exists, 4 the solver failed.
Human-readable text goes to stdout; with --json the last stdout line is one JSON object.
"""
from __future__ import annotations

import argparse
import os
import sys

from walkover._version import __version__
from walkover.cli import bipeds, cache, check, maps, physics, recordings, synth, workflow
from walkover.cli.common import EXIT_OK, EXIT_USAGE, emit_json
from walkover.common.values import InvalidArgument


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="walkover",
        description="Design stable walkover gaits for the walking acrobot (Kao-Vukovich & Maggiore), "
                    "check them, and execute them in MuJoCo.",
    )
    p.add_argument("--version", action="version", version=f"walkover {__version__}")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for module in (synth, check, workflow, physics, maps, bipeds, recordings, cache):
        module.add_parser(sub)
    return p


def main(argv=None) -> int:
    parser = build_parser()
    a = parser.parse_args(argv)
    try:
        return a.func(a)
    except InvalidArgument as e:  # UsageError and every library argument check
        print(f"walkover {a.command}: {e}", file=sys.stderr)
        if getattr(a, "json", False):
            emit_json({"error": str(e), "exit_code": EXIT_USAGE})
        return EXIT_USAGE
    except BrokenPipeError:  # `walkover info X | head -1`: the reader left; end quietly
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return EXIT_OK
    except KeyboardInterrupt as e:
        if not getattr(e, "reported", False):
            print(f"walkover {a.command}: interrupted", file=sys.stderr)
        return 130
    except SystemError as e:  # Ctrl-C landing inside a CasADi conversion surfaces as this, caused by it
        if not isinstance(e.__cause__ or e.__context__, KeyboardInterrupt):
            raise
        print(f"walkover {a.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
