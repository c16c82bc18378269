"""`walkover basin` and `walkover robustness`: many MuJoCo runs of one gait, mapped."""
from __future__ import annotations

import hashlib
import os

from walkover.cli.common import EXIT_OK, UsageError, emit_json, finite_float, load_gait, progress
from walkover.common.outputs import usable_folder
from walkover.common.values import integer, real

MAX_GRID = 100  # points per axis


def _span(text: str | None, name: str):
    """'A:B' with A < B, or None."""
    if text is None:
        return None
    try:
        a, b = (float(v) for v in text.split(":"))
    except ValueError:
        raise UsageError(f"{name} '{text}' must be A:B (two numbers)") from None
    real(f"{name} start", a)
    real(f"{name} end", b)
    if not a < b:
        raise UsageError(f"{name} '{text}' needs A < B")
    return a, b


def _digest(path: str) -> str:
    with open(path, "rb") as fh:
        return hashlib.sha256(fh.read()).hexdigest()


def _folder_outputs(folder: str, names, gait: str) -> None:
    """The output folder is usable and none of the files written into it is the gait file."""
    from walkover.common.outputs import OutputError, same_file

    usable_folder("--output", folder)
    for name in names:
        if same_file(os.path.join(folder, name), gait):
            raise OutputError(f"--output {folder}: would write {name} over the input {gait}; choose another folder")


def _executor(a) -> None:
    integer("--workers", a.workers, low=1, high=256)
    if a.executor == "ray":
        try:
            import ray  # noqa: F401
        except ImportError:
            raise UsageError("--executor ray needs Ray: pip install 'walkover[ray]'") from None


def cmd_basin(a) -> int:
    from walkover.common.files import write_atomic
    from walkover.physics.arguments import check_run_arguments
    from walkover.workflows.basin import basin_figure, default_grid, reduced_prediction, refined, run_basin, summary

    gait = load_gait(a.gait)
    integer("--grid", a.grid, low=2, high=MAX_GRID)
    integer("--steps", a.steps, low=2, high=200)
    real("--tol", a.tol, low=0.0, high=1.0)
    _executor(a)
    mode = "pushes" if a.pushes else "start"
    x, y = _span(a.x, "--x"), _span(a.y, "--y")
    if mode == "start":
        if x is not None and x[0] <= 0:
            raise UsageError(f"--x {a.x}: theta_dot at theta_a must be > 0 rad/s")
        bound = 1.0 if a.off == "h" else 50.0
        if y is not None and max(abs(y[0]), abs(y[1])) > bound:
            raise UsageError(f"--y {a.y}: the {a.off} offset must stay within +-{bound:g} "
                             f"{'rad' if a.off == 'h' else 'rad/s'}")
    else:
        if y is not None and not (0.0 <= y[0] and y[1] <= 1.0):
            raise UsageError(f"--y {a.y}: the push phase is a fraction of a period, within 0:1")
        integer("--push-step", a.push_step, low=1, high=a.steps - 1)
        real("--push-duration", a.push_duration, low=0.0, high=10.0)
    check_run_arguments(gait, a.steps)
    _folder_outputs(a.output, ("basin.json", "basin_map.png"), a.gait)
    grid = default_grid(gait, a.grid, mode, a.off, a.steps, x, y, a.push_step, a.push_duration, a.tol)
    progress(f"basin of {a.gait}: {a.grid} x {a.grid} {'pushes' if a.pushes else 'starts'}, {a.steps} steps each, "
             f"{a.workers} worker(s) -> {a.output}/")
    rows = run_basin(os.path.abspath(a.gait), _digest(a.gait), grid, a.output, a.workers, a.executor)
    progress("the reduced model's prediction on the same grid ...")
    result = summary(gait, grid, rows, reduced_prediction(gait, grid), reduced_prediction(gait, refined(grid)))
    path = os.path.join(a.output, "basin.json")
    import json

    from walkover.common.values import json_safe

    write_atomic(path, json.dumps(json_safe(result), indent=1, allow_nan=False))
    fig = basin_figure(result, a.output)
    c = result["counts"]
    print(f"{result['recovered_fraction']:.1%} of {len(rows)} points recovered within {a.steps} steps "
          f"({c['recovered']} recovered, {c['slow']} slower, {c['fell']} fell); reduced model (18): "
          f"{result['reduced']['recovered_fraction']:.1%}, same class at {result['agreement_with_reduced']:.1%} "
          f"of the points")
    print(f"wrote {path} and {fig}")
    if a.json:
        emit_json(result)
    return EXIT_OK


def _campaign_args(p) -> None:
    p.add_argument("--workers", type=int, default=max(1, (os.cpu_count() or 2)), help="parallel processes")
    p.add_argument("--executor", choices=["local", "ray"], default="local",
                   help="local processes, or a Ray cluster (RAY_ADDRESS, else a local Ray instance)")
    p.add_argument("-o", "--output", required=True, help="output folder (finished points are kept: a rerun resumes)")
    p.add_argument("--json", action="store_true", help="print the result as one JSON object on the last line")


def add_parser(sub) -> None:
    b = sub.add_parser("basin", help="map the basin of attraction of a gait in MuJoCo (and the reduced model)",
                       description="Walk a grid of starts around the limit cycle (theta_dot at theta_a against a hip "
                                   "offset off the constraint), or with --pushes a grid of hip pushes (force against "
                                   "phase), K steps each; class each point as recovered, slower convergence or "
                                   "fell. Writes OUT/basin.json and OUT/basin_map.png, with the reduced model's "
                                   "(18) prediction on the same axes.")
    b.add_argument("gait", help="gait file written by 'walkover synth'")
    b.add_argument("--grid", type=int, default=20, help="points per axis (default 20: 400 runs)")
    b.add_argument("--steps", type=int, default=8, help="steps per run (default 8)")
    b.add_argument("--pushes", action="store_true",
                   help="grid of hip pushes along the slope (N, < 0 backwards) against the push's start phase")
    b.add_argument("--off", choices=["h", "hdot"], default="h",
                   help="start grids: offset the hip angle (h, rad) or the hip rate (hdot, rad/s) at theta_a")
    b.add_argument("--x", default=None, help="x range A:B: theta_dot at theta_a in rad/s (default 0.2 to 2 times "
                                             "the cycle's), or with --pushes the force in N (default +-half the weight)")
    b.add_argument("--y", default=None, help="y range A:B: the offset (default +-0.15 rad or +-3 rad/s), or with "
                                             "--pushes the phase in periods (default 0 to 1)")
    b.add_argument("--push-step", type=int, default=2, help="--pushes: the step the push starts in (default 2)")
    b.add_argument("--push-duration", type=finite_float, default=0.45, help="--pushes: seconds (default 0.45, Fig. 10)")
    b.add_argument("--tol", type=finite_float, default=0.01,
                   help="converged: theta_dot at impact within this fraction of the fixed point (default 0.01)")
    _campaign_args(b)
    b.set_defaults(func=cmd_basin)
