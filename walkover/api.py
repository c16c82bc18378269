"""The functions of the public API that are more than a re-export: thin, typed wrappers over the layers."""
from __future__ import annotations

import os

from walkover.common.outputs import Output, plan_outputs
from walkover.common.values import instance
from walkover.gait.checks import Report, check_gait
from walkover.gait.gait import Gait
from walkover.physics.runner import RunResult
from walkover.physics.runner import run as _run
from walkover.validation.evaluate import Thresholds, evaluate, start_speed
from walkover.workflows.experiments import plan_recording, recorded_run


def load_gait(path: str | os.PathLike, verify: bool = True) -> Gait:
    """Read a gait file written by `walkover synth`; with verify, its claims must hold (GaitFileError if not)."""
    return Gait.load(path, verify)


def check(gait: Gait) -> Report:
    """G.A-G.C, budgets and the file's claims, recomputed from the gait's samples alone (`walkover check`)."""
    instance("gait", gait, Gait)
    return check_gait(gait)


def run(gait: Gait, steps: int = 20, **options) -> RunResult:
    """Walk the gait in MuJoCo under the VHC controller; options as `physics.runner.run` (robot, pushes, contact, ...)."""
    instance("gait", gait, Gait)
    return _run(gait, steps, **options)


def validate(gait: Gait, steps: int = 20, perturb: float = 0.15, thresholds: Thresholds = Thresholds(),
             **options) -> dict:
    """`walkover validate` from Python: run from theta_dot (1 + perturb) off the cycle and check it against the theory."""
    instance("gait", gait, Gait)
    instance("thresholds", thresholds, Thresholds)
    result = run(gait, steps, initial_theta_dot=start_speed(gait, perturb), **options)
    return evaluate(gait, result, thresholds, perturbed=perturb != 0)


def record(gait: Gait, path: str | os.PathLike, steps: int = 20, rerun: str = "none", force: bool = False,
           **options) -> dict:
    """A run recorded to an MCAP file at `path` (and to rerun, e.g. rerun="save:run.rrd"); returns its verdict.

    The outputs are checked first, as on the command line: an existing file that is not a recording is
    replaced only with force=True.
    """
    instance("path", path, (str, os.PathLike))
    plan_recording("", os.fspath(path), rerun, force=force, names=("path", "rerun"))
    _, verdict, _, _ = recorded_run(gait, steps, lambda r: evaluate(gait, r, perturbed=False), record=os.fspath(path),
                                    rerun=rerun, **options)
    return verdict


def replay(mcap_path: str | os.PathLike, rrd_path: str | os.PathLike, force: bool = False) -> None:
    """The rerun review of a recording, from the MCAP file alone, saved as a .rrd file."""
    from walkover.recording.mcap import read_recording
    from walkover.recording.review import replay as _replay

    instance("mcap_path", mcap_path, (str, os.PathLike))
    instance("rrd_path", rrd_path, (str, os.PathLike))
    plan_outputs([Output("rrd_path", os.fspath(rrd_path), "rrd")], inputs=[os.fspath(mcap_path)], force=force)
    _replay(read_recording(os.fspath(mcap_path)), f"save:{os.fspath(rrd_path)}")
