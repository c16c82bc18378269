"""`walkover demo`, `figures`, `sweep` and `render`: the researcher's workflows."""
from __future__ import annotations

import sys

from walkover.cli.common import (
    EXIT_OK,
    EXIT_USAGE,
    UsageError,
    add_executor_arguments,
    check_executor,
    finite_float,
    load_gait,
    progress,
)
from walkover.common.outputs import Output, plan_outputs, usable_folder
from walkover.common.values import integer, real
from walkover.synthesis import SCHEME

MAX_POINTS = 10_000  # a sweep grid; each point is a solve of about a second


def cmd_demo(a) -> int:
    from walkover.workflows.demo import run_demo

    usable_folder("--out", a.out)
    return run_demo(a.out, quick=a.quick)


def cmd_figures(a) -> int:
    from walkover.workflows.demo import run_figures

    usable_folder("--out", a.out)
    return run_figures(a.out)


def cmd_sweep(a) -> int:
    from walkover.cli.synth import problem_from_arguments
    from walkover.workflows.sweep import frange, points, run_sweep, sweep_figure, write_tables

    try:
        betas, slopes = frange(a.beta), frange(a.slope)
        tangents = ["auto"] if a.tangent == "auto" else frange(a.tangent)
    except ValueError as e:
        raise UsageError(str(e)) from None
    from walkover.physics.arguments import MAX_STEPS
    from walkover.synthesis.synthesize import check_arguments
    from walkover.theory.params import Params

    for b in betas:
        check_arguments(b)
    for s in slopes:
        Params(slope_deg=s)
    check_executor(a)
    integer("--steps", a.steps, low=1, high=MAX_STEPS)
    if len(betas) * len(slopes) * len(tangents) > MAX_POINTS:
        raise UsageError(f"the grid has {len(betas) * len(slopes) * len(tangents)} points, more than {MAX_POINTS}; "
                         "use coarser steps")
    pb = problem_from_arguments(a)
    usable_folder("--output", a.output)
    problem = sweep_problem(a, pb)
    specs = points(betas, slopes, tangents, a.cost, a.validate, a.steps, problem)
    progress(f"sweep: {len(specs)} points, {a.workers} worker(s), executor {a.executor} -> {a.output}/")
    rows = run_sweep(specs, a.output, a.workers, a.executor)
    csv_path, json_path = write_tables(rows, a.output)
    fig = sweep_figure(rows, a.output, pb["params"], a.relabel)
    ok = sum(r["status"] == "ok" for r in rows)
    print(f"{ok}/{len(rows)} points have a gait; tables {csv_path}, {json_path}; figure {fig}")
    return EXIT_OK


def sweep_problem(a, pb: dict) -> dict:
    """What every point of a sweep shares with `synth`, as plain values (`pb` from `problem_from_arguments`)."""
    problem = {"params": a.params, "margins": pb["margins"].to_dict(), "budgets": pb["budgets"].to_dict(),
               "defaults": pb["defaults"], "ease": pb["ease"], "nodes": a.nodes, "relabel": a.relabel}
    if pb["scheme"] != SCHEME:  # only then, so the keys of sweeps on the default transcription stay as they were
        problem["scheme"] = pb["scheme"]
    problem.update({k: pb[k] for k in ("degree", "phase", "fallback") if pb[k] is not None})
    return problem


def cmd_render(a) -> int:
    from walkover.recording.video import RenderError, choose_backend

    try:
        backend = choose_backend()  # before mujoco makes a GL context
    except RenderError as e:
        print(f"walkover render: {e}", file=sys.stderr)
        return EXIT_USAGE
    from walkover.recording.video import frames_from_samples, write_mp4

    if not a.output.endswith(".mp4"):
        raise UsageError(f"-o {a.output}: the output must end in .mp4")
    integer("--steps", a.steps, low=1, high=1000)
    integer("--width", a.width, low=16, high=4096)
    integer("--height", a.height, low=16, high=4096)
    real("--fps", a.fps, low=0.0, high=1000.0)
    for note in plan_outputs([Output("-o", a.output, "mp4")], inputs=[a.input], force=a.force):
        progress(note)
    if a.input.endswith(".mcap"):
        from walkover.recording.mcap import RecordingError, read_recording
        from walkover.theory.params import Params

        try:
            rec = read_recording(a.input)
        except RecordingError as e:
            print(f"walkover render: {e}", file=sys.stderr)
            return EXIT_USAGE
        params, samples = Params.from_dict(rec.metadata["robot_params"]), rec.samples
    else:
        from walkover.physics.runner import run

        gait = load_gait(a.input)
        progress(f"walking {a.input} for {a.steps} steps in MuJoCo ...")
        res = run(gait, a.steps)
        params = gait.params
        samples = {"t": res.t, "q1": res.q[:, 0], "q2": res.q[:, 1], "stance": res.stance,
                   "stance_x": _stance_x(res)}
    progress(f"rendering with MUJOCO_GL={backend} at {a.fps:g} fps ...")
    try:
        n = write_mp4(frames_from_samples(params, samples, a.fps, a.width, a.height), a.output, a.fps)
    except RenderError as e:
        print(f"walkover render: {e}", file=sys.stderr)
        return EXIT_USAGE
    print(f"wrote {a.output}: {n} frames, {n / a.fps:.1f} s")
    return EXIT_OK


def _stance_x(res):
    """Stance-foot position along the ground per sample (the foot stays put between impacts)."""
    import numpy as np

    x = np.zeros(len(res.t))
    bounds = [0.0] + [i.time for i in res.impacts]
    feet = [0.0]
    for k in range(1, len(bounds)):
        sel = res.t >= bounds[k]
        if sel.any():
            feet.append(res.swing_foot[np.argmax(sel) - 1, 0] if np.argmax(sel) > 0 else feet[-1])
    for k, b in enumerate(bounds):
        x[res.t >= b] = feet[min(k, len(feet) - 1)]
    return x


def add_parser(sub) -> None:
    from walkover.cli.synth import add_problem_arguments

    d = sub.add_parser("demo", help="the paper's story end to end, checked in MuJoCo, with recordings and figures",
                       description="Synthesize the beta = pi/4 gaits (J1, J2), validate both in MuJoCo, show what the "
                                   "paper's relabelling does in physics, run the 'paper' push, walk 2 degrees uphill; "
                                   "write recordings (MCAP and rerun) and figures; print a summary table.")
    d.add_argument("--out", default="recordings", help="output folder (default recordings/)")
    d.add_argument("--quick", action="store_true", help="fewer steps per run (for tests)")
    d.set_defaults(func=cmd_demo)
    fg = sub.add_parser("figures", help="regenerate the paper's figures from real runs (PNG)")
    fg.add_argument("--out", default="recordings/figures", help="output folder (default recordings/figures)")
    fg.set_defaults(func=cmd_figures)
    sw = sub.add_parser("sweep", help="synthesize (and validate) a grid of apertures, slopes and tangents in parallel",
                        description="Every point is synthesized in a worker process; finished points are kept in "
                                    "OUT/points, so a rerun resumes. Writes OUT/sweep.csv, OUT/sweep.json and "
                                    "OUT/sweep_map.png (feasibility, eigenvalue, and the Pareto view of min normal "
                                    "force vs eigenvalue vs peak torque vs period).")
    sw.add_argument("--beta", required=True, help="apertures: A:B:STEP (inclusive), a number or a comma list")
    sw.add_argument("--slope", default="0", help="slopes in degrees, same syntax (default 0)")
    sw.add_argument("--tangent", default="auto", help="'auto' or tangent angles in degrees, same syntax")
    add_problem_arguments(sw, costs=("J1", "J2"))
    sw.add_argument("--validate", action="store_true", help="also validate every gait in MuJoCo")
    sw.add_argument("--steps", type=int, default=12, help="steps per validation (default 12)")
    add_executor_arguments(sw)
    sw.add_argument("-o", "--output", required=True, help="output folder")
    sw.set_defaults(func=cmd_sweep)
    rd = sub.add_parser("render", help="headless MuJoCo video (mp4) of a gait or a recorded run",
                        description="A gait file is walked in MuJoCo first; a .mcap recording is rendered from its "
                                    "samples. Uses EGL, else OSMesa (MUJOCO_GL overrides).")
    rd.add_argument("input", help="GAIT.json or RUN.mcap")
    rd.add_argument("-o", "--output", required=True, help="the mp4 to write")
    rd.add_argument("--force", action="store_true", help="replace an existing -o file even if it is not a video")
    rd.add_argument("--steps", type=int, default=6, help="steps to walk for a gait file (default 6)")
    rd.add_argument("--fps", type=finite_float, default=30.0)
    rd.add_argument("--width", type=int, default=640)
    rd.add_argument("--height", type=int, default=480)
    rd.set_defaults(func=cmd_render)

