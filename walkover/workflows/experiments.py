"""A run with its recording: MCAP always, rerun if asked, the verdict as the file's last record.

Shared by the command line, the demo and the figures so every physics run is recorded the same way.
"""
from __future__ import annotations

import os
import sys

from walkover.common.outputs import Output, OutputError, plan_outputs
from walkover.physics.arguments import check_run_arguments
from walkover.physics.runner import run
from walkover.recording.background import Background
from walkover.recording.mcap import Recorder, default_path
from walkover.recording.review import LOOPBACK, LiveReview, Review, friction_limit, parse_sink


def plan_recording(gait_name: str, record: str | None, rerun: str, inputs=(), force: bool = False,
                   names=("--record", "--rerun save:")) -> tuple[str, list[str]]:
    """The MCAP path (the default one under recordings/ if none is given, its folder made) and the rerun
    .rrd, checked against the inputs and each other before the run; returns (MCAP path, notes)."""
    kind, arg = parse_sink(rerun)
    if record is not None and os.fspath(record).strip().lower() in ("none", "off", "no"):
        raise OutputError(f"{names[0]} {record}: every run is recorded to MCAP, so {names[0]} takes the recording's "
                          "path (default recordings/<gait>-<time>.mcap); name a file such as run.mcap "
                          "(--rerun none is what turns the rerun review off)")
    if record is None:
        record = default_path(gait_name)
        os.makedirs(os.path.dirname(record), exist_ok=True)
    outputs = [Output(names[0], os.fspath(record), "mcap"), Output(names[1], arg, "rrd") if kind == "save" else None]
    return os.fspath(record), plan_outputs(outputs, inputs=inputs, force=force)


def recorded_biped_walk(gait, steps: int, verdict, *, record: str, rerun: str = "none", start_scale: float = 1.0,
                        command: str = "", bind: str = LOOPBACK, pushes=()):
    """Walk a biped gait (physics.biped.walk_biped), streaming it to an MCAP file; `verdict(run) -> dict` is
    stored in the file and the walk is then reviewed in rerun. Returns (run, verdict dict, Review). A failure,
    Ctrl-C or SIGTERM still leaves a finished, readable file with everything recorded so far."""
    from walkover.physics.biped import walk_biped
    from walkover.recording.biped_review import BipedReview
    from walkover.recording.mcap import BipedRecorder

    settings = {"steps": steps, "start_scale": start_scale, "integrator": "rk4", "timestep": 5e-4,
                "pushes": [{"force": list(p.force), "start": p.start, "duration": p.duration, "body": p.body}
                           for p in pushes]}
    with BipedRecorder(record, gait, gait.robot, settings, command=command or " ".join(sys.argv)) as rec:
        res = walk_biped(gait, steps, start_scale=start_scale, observers=[rec], pushes=pushes)
        out = verdict(res)
        rec.result(out)
    review = BipedReview(rerun, gait, bind)
    review.walk(res)
    review.close()
    return res, out, review


def recorded_run(gait, steps: int, verdict, *, robot=None, record: str | None = None, rerun: str = "none",
                 pushes=(), initial_theta_dot=None, command: str = "", progress=None, bind: str = LOOPBACK,
                 **run_options):
    """Run `gait`, streaming to an MCAP file (and rerun); `verdict(result) -> dict` is stored in the file.

    Returns (result, verdict dict, MCAP path, Review). A failure, Ctrl-C or SIGTERM still leaves a
    finished, readable file with everything recorded so far.
    """
    check_run_arguments(gait, steps, robot=robot, pushes=pushes, initial_theta_dot=initial_theta_dot, **run_options)
    robot = robot or gait.params
    review = Review(rerun, gait.name, robot, bind=bind,
                    mu=friction_limit(gait, run_options.get("contact", "pin"), run_options.get("mu", 0.6)))
    path = record or plan_recording(gait.name, None, "none")[0]
    settings = {"steps": steps, "initial_theta_dot": initial_theta_dot, **run_options,
                "hip": (lambda h: None if h is None else {"kind": "servo", "kp": h.kp, "kv": h.kv})(run_options.get("hip")),
                "pushes": [{"force": list(p.force), "start": p.start, "duration": p.duration, "body": p.body}
                           for p in pushes]}
    live = LiveReview(review, pushes) if review.enabled else None
    review.predicted_cycle(gait)
    try:
        with Recorder(path, gait, robot, settings, command=command or " ".join(sys.argv)) as rec:
            observers = Background([rec] + ([live] if live else []))  # they write while the physics steps
            try:
                res = run(gait, steps, robot, pushes=list(pushes), initial_theta_dot=initial_theta_dot,
                          progress=progress, observers=[observers], **run_options)
            finally:
                observers.close()  # every call made, in order, before the file is finished
            if live:
                live.flush()
            out = verdict(res)
            rec.result(out)
    finally:
        if live and review.kind != "serve":
            review.close()
    return res, out, path, review
