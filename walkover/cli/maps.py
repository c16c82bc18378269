"""`walkover basin` and `walkover robustness`: many MuJoCo runs of one gait, mapped."""
from __future__ import annotations

import hashlib
import os

from walkover.cli.common import (
    EXIT_OK,
    UsageError,
    add_executor_arguments,
    check_executor,
    emit_json,
    finite_float,
    load_gait,
    progress,
)
from walkover.common.outputs import usable_folder
from walkover.common.values import integer, real
from walkover.physics import KD, KP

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


def cmd_basin(a) -> int:
    from walkover.common.files import write_atomic
    from walkover.physics.arguments import check_run_arguments
    from walkover.workflows.basin import basin_figure, default_grid, reduced_prediction, refined, run_basin, summary

    gait = load_gait(a.gait)
    integer("--grid", a.grid, low=2, high=MAX_GRID)
    integer("--steps", a.steps, low=2, high=200)
    real("--tol", a.tol, low=0.0, high=1.0)
    check_executor(a)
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
    grid = default_grid(gait, a.grid, mode, a.off, a.steps, x, y, a.push_step, a.push_duration, a.tol, a.contact)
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


def cmd_robustness(a) -> int:
    import json

    from walkover.common.files import write_atomic
    from walkover.common.values import json_safe
    from walkover.physics.arguments import MAX_STEPS, check_run_arguments
    from walkover.workflows.robustness import parse_vary, robustness_figures, run_robustness, specs, summary

    gait = load_gait(a.gait)
    if not a.vary:
        raise UsageError("give at least one --vary NAME=A:B:N, e.g. --vary m=0.8:1.2:9")
    axes = {}
    for text in a.vary:
        name, values = parse_vary(text)
        if name in axes:
            raise UsageError(f"--vary {name} is given twice; give each axis once")
        axes[name] = values
    pair = None
    if a.map:
        pair = tuple(x.strip() for x in a.map.split(","))
        if len(pair) != 2 or pair[0] == pair[1] or not all(x in axes for x in pair):
            raise UsageError(f"--map '{a.map}' must name two different --vary axes, e.g. --map m,delay")
    integer("--steps", a.steps, low=4, high=MAX_STEPS)
    integer("--seed", a.seed, low=0)
    check_executor(a)
    check_run_arguments(gait, a.steps)
    _folder_outputs(a.output, ("robustness.json", "robustness.png", "robustness_map.png"), a.gait)
    real("--kp", a.kp, low=0.0)
    real("--kd", a.kd, low=0.0)
    todo = specs(os.path.abspath(a.gait), _digest(a.gait), axes, pair, a.steps, a.seed, (a.kp, a.kd), a.contact)
    progress(f"robustness of {a.gait}: {len(todo)} runs of {a.steps} steps ({', '.join(axes)}"
             f"{'; map ' + ' x '.join(pair) if pair else ''}), {a.workers} worker(s) -> {a.output}/")
    rows = run_robustness(todo, a.output, a.workers, a.executor)
    result = summary(gait, axes, pair, rows, a.steps, (a.kp, a.kd))
    path = os.path.join(a.output, "robustness.json")
    write_atomic(path, json.dumps(json_safe(result), indent=1, allow_nan=False))
    figs = robustness_figures(result, a.output)
    for ax in result["axes"]:
        t = result["tolerated"][ax["name"]]
        span = (f"walks from {t['walks_from']:g} to {t['walks_to']:g} {ax['unit']}" if t["walks"] else "never walks")
        print(f"  {ax['name']:12s} {t['walks']:3d}/{t['of']:<3d} settings walk {a.steps} steps; {span}")
    print(f"wrote {path} and {', '.join(figs)}")
    if a.json:
        emit_json(result)
    return EXIT_OK


def _campaign_args(p) -> None:
    add_executor_arguments(p)
    p.add_argument("--contact", choices=["pin", "hinge"], default="pin",
                   help="the stance foot: pin, MuJoCo's weld (default); hinge, an exact hinge to the ground, moved at "
                        "each impact (no constraint to solve, faster; see the README's benchmarks)")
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
    b.add_argument("--x", default=None, help="x range A:B (--x=-3:3 when A < 0): theta_dot at theta_a in rad/s "
                                             "(default 0.2 to 2 times the cycle's), or with --pushes the force in N "
                                             "(default +-half the weight)")
    b.add_argument("--y", default=None, help="y range A:B (write --y=-0.1:0.1 when A < 0): the offset (default "
                                             "+-0.15 rad or +-3 rad/s), or with --pushes the phase in periods "
                                             "(default 0 to 1)")
    b.add_argument("--push-step", type=int, default=2, help="--pushes: the step the push starts in (default 2)")
    b.add_argument("--push-duration", type=finite_float, default=0.45, help="--pushes: seconds (default 0.45, Fig. 10)")
    b.add_argument("--tol", type=finite_float, default=0.01,
                   help="converged: theta_dot at impact within this fraction of the fixed point (default 0.01)")
    _campaign_args(b)
    b.set_defaults(func=cmd_basin)
    r = sub.add_parser("robustness", help="model mismatch, sensor noise, delay, torque limit, slope and friction "
                                          "sweeps of a gait in MuJoCo",
                       description="Walk the gait with one thing changed at a time: the simulated robot's m, lc, Iz or "
                                   "l as a factor of the gait's (the controller keeps the gait's model), the slope "
                                   "(deg), sensor noise on q (rad) and qd (rad/s), a control delay (ms), a hip torque "
                                   "limit (N m), mu (frictional contact instead of the pin), or servo_kp (Section X's "
                                   "servo hip instead of the motor). Each run starts 15 %% "
                                   "off the cycle and reports the measured fixed point, eigenvalue, whether it walks "
                                   "and its margins. Writes OUT/robustness.json and OUT/robustness.png, and with "
                                   "--map A,B a 2-D map OUT/robustness_map.png.")
    r.add_argument("gait", help="gait file written by 'walkover synth'")
    r.add_argument("--vary", action="append", default=[], metavar="NAME=A:B:N",
                   help="an axis: N values from A to B (or a comma list); NAME is m, lc, Iz, l, slope, noise_q, "
                        "noise_qd, delay, torque_limit, mu or servo_kp (the servo hip of Section X). Repeat for more "
                        "axes")
    r.add_argument("--map", default=None, metavar="A,B", help="also the 2-D grid over two of the --vary axes")
    r.add_argument("--steps", type=int, default=20, help="steps per run (default 20)")
    r.add_argument("--seed", type=int, default=0, help="seed of the sensor noise (default 0)")
    r.add_argument("--kp", type=finite_float, default=KP, help=f"controller gain Kp (default {KP:g}); high gains "
                   "amplify sensor noise, low ones track the constraint loosely")
    r.add_argument("--kd", type=finite_float, default=KD, help=f"controller gain Kd (default {KD:g})")
    _campaign_args(r)
    r.set_defaults(func=cmd_robustness)
