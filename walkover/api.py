"""The functions of the public API that are more than a re-export: thin, typed wrappers over the layers."""
from __future__ import annotations

import os

from walkover.common.values import integer, real
from walkover.gait.checks import Report, check_gait
from walkover.gait.gait import Gait
from walkover.physics.runner import RunResult
from walkover.physics.runner import run as _run
from walkover.validation.evaluate import Thresholds, evaluate
from walkover.workflows.experiments import recorded_run


def load_gait(path: str | os.PathLike, verify: bool = True) -> Gait:
    """Read a gait file written by `walkover synth`; with verify, its claims must hold (GaitFileError if not)."""
    return Gait.load(path, verify)


def check(gait: Gait) -> Report:
    """G.A-G.C, budgets and the file's claims, recomputed from the gait's samples alone (`walkover check`)."""
    if not isinstance(gait, Gait):
        raise TypeError(f"gait must be a walkover Gait, got {type(gait).__name__}")
    return check_gait(gait)


def run(gait: Gait, steps: int = 20, **options) -> RunResult:
    """Walk the gait in MuJoCo under the VHC controller; options as `physics.runner.run` (robot, pushes, contact, ...)."""
    if not isinstance(gait, Gait):
        raise TypeError(f"gait must be a walkover Gait, got {type(gait).__name__}")
    return _run(gait, integer("steps", steps, low=1, high=100_000), **options)


def validate(gait: Gait, steps: int = 20, perturb: float = 0.15, thresholds: Thresholds = Thresholds(),
             **options) -> dict:
    """`walkover validate` from Python: run from theta_dot (1 + perturb) off the cycle and check it against the theory."""
    perturb = real("perturb", perturb, low=-0.9, high=10.0)
    result = run(gait, steps, initial_theta_dot=(1 + perturb) * gait.delta * gait.theta_dot_b, **options)
    return evaluate(gait, result, thresholds, perturbed=perturb != 0)


def record(gait: Gait, path: str | os.PathLike, steps: int = 20, rerun: str = "none", **options) -> dict:
    """A run recorded to an MCAP file at `path` (and to rerun, e.g. rerun="save:run.rrd"); returns its verdict."""
    _, verdict, _, _ = recorded_run(gait, integer("steps", steps, low=1, high=100_000),
                                    lambda r: evaluate(gait, r, perturbed=False), record=os.fspath(path),
                                    rerun=rerun, **options)
    return verdict


def replay(mcap_path: str | os.PathLike, rrd_path: str | os.PathLike) -> None:
    """The rerun review of a recording, from the MCAP file alone, saved as a .rrd file."""
    from walkover.recording.mcap import read_recording
    from walkover.recording.review import replay as _replay

    _replay(read_recording(os.fspath(mcap_path)), f"save:{os.fspath(rrd_path)}")
