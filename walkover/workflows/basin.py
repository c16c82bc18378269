"""The basin of attraction of a gait's limit cycle, mapped in MuJoCo and predicted by the reduced model.

A grid of starts (theta_dot at theta_a against a hip offset off the constraint manifold) or of pushes
(hip force against the phase at which it starts) is walked K steps; every point is classed as
recovered, slower convergence or fell. The reduced hybrid system (18) predicts the same classes.
"""
from __future__ import annotations

import functools
import hashlib
import json
from dataclasses import asdict, dataclass

import numpy as np

from walkover.workflows.campaign import run_points

CLASSES = ("recovered", "slow", "fell")  # within tol by step K / walked K steps but not yet within tol / fell
# the off-manifold axes of a start grid: what is offset at theta_a, and in which unit
OFFSETS = {"h": ("hip angle offset dq2 at theta_a", "rad"), "hdot": ("hip rate offset dqd2 at theta_a", "rad/s")}


@dataclass(frozen=True)
class BasinGrid:
    """The map's axes. mode 'start': x = theta_dot at theta_a (rad/s), y = an offset (OFFSETS[off]);
    mode 'pushes': x = hip force along the slope (N, < 0 backwards), y = its start as a fraction of
    the predicted period into step `push_step`, lasting `push_duration` s."""

    mode: str
    x: tuple[float, ...]
    y: tuple[float, ...]
    steps: int = 8
    tol: float = 0.01  # relative error of theta_dot at impact that counts as converged
    off: str = "h"
    push_step: int = 2
    push_duration: float = 0.45
    contact: str = "pin"  # the stance foot: MuJoCo's weld ("pin") or the exact hinge ("hinge")

    def axes(self) -> tuple[tuple[str, str], tuple[str, str]]:
        if self.mode == "pushes":
            return ("hip push force along the slope", "N"), (f"push start into step {self.push_step}", "periods")
        return ("theta_dot at theta_a", "rad/s"), OFFSETS[self.off]


def default_grid(gait, n: int, mode: str = "start", off: str = "h", steps: int = 8, x=None, y=None,
                 push_step: int = 2, push_duration: float = 0.45, tol: float = 0.01,
                 contact: str = "pin") -> BasinGrid:
    """An n x n grid around the cycle: theta_dot from 0.2 to 2 times the fixed point's delta theta_dot_b*
    against +-0.15 rad (h) or +-3 rad/s (hdot); pushes of up to half the weight either way over one period."""
    if mode == "pushes":
        w = gait.model.weight
        x = x or (-0.5 * w, 0.5 * w)
        y = y or (0.0, 1.0 - 1.0 / n)
    else:
        wd = gait.delta * gait.theta_dot_b
        x = x or (0.2 * wd, 2.0 * wd)
        y = y or ((-0.15, 0.15) if off == "h" else (-3.0, 3.0))
    xs = tuple(float(v) for v in np.linspace(x[0], x[1], n))
    ys = tuple(float(v) for v in np.linspace(y[0], y[1], n))
    return BasinGrid(mode, xs, ys, steps, tol, off, push_step, push_duration, contact)


def specs(gait_path: str, gait_digest: str, grid: BasinGrid) -> list[dict]:
    """One spec per grid point; the gait's digest and the grid's settings are in every key, so a resumed map
    never mixes gaits or settings."""
    settings = {k: v for k, v in asdict(grid).items() if k not in ("x", "y")}
    if settings["contact"] == "pin":  # a weld map keeps the keys of maps that predate the choice, so they resume
        del settings["contact"]
    tag = hashlib.sha256((gait_digest + json.dumps(settings, sort_keys=True)).encode()).hexdigest()[:10]
    return [{"key": f"{grid.mode}_{i:03d}_{j:03d}_{tag}", "gait": gait_path, "i": i, "j": j, "x": x, "y": y,
             **settings} for j, y in enumerate(grid.y) for i, x in enumerate(grid.x)]


@functools.lru_cache(maxsize=4)
@functools.lru_cache(maxsize=4)  # a worker walks many points of one gait
def _gait(path: str):
    from walkover.gait.gait import Gait

    return Gait.load(path)


def _push(gait, spec):
    from walkover.physics.values import Push

    start = (spec["push_step"] - 1 + spec["y"]) * gait.period
    return Push((spec["x"], 0.0), start=start, duration=spec["push_duration"], body="hip")


def classify(theta_dot_minus, walked: bool, fixed_point: float, tol: float, first: int = 0) -> tuple[str, int | None]:
    """(class, steps to converge): the impacts counted from impact `first` until theta_dot at impact stays within
    tol of the fixed point to the end of the run."""
    if not walked:
        return "fell", None
    err = np.abs(np.asarray(theta_dot_minus[first:], float) / fixed_point - 1.0)
    if err.size == 0 or err[-1] > tol:
        return "slow", None
    outside = np.nonzero(err > tol)[0]
    return "recovered", int(outside[-1] + 2 if outside.size else 1)


def basin_point(spec: dict) -> dict:
    """One grid point walked in MuJoCo. Never raises for a point that falls."""
    from walkover.physics.runner import run

    gait = _gait(spec["gait"])
    kw = {"sample_every": 1_000_000, "contact": spec.get("contact", "pin")}
    if spec["mode"] == "pushes":
        push = _push(gait, spec)
        res = run(gait, spec["steps"], pushes=[push], **kw)
        first = sum(i.time < push.start + push.duration for i in res.impacts)
    else:
        offset = (spec["y"], 0.0) if spec["off"] == "h" else (0.0, spec["y"])
        res = run(gait, spec["steps"], initial_theta_dot=spec["x"], initial_offset=offset, **kw)
        first = 0
    wd = [i.theta_dot_minus for i in res.impacts]
    walked = not res.fell and res.steps_completed == spec["steps"]
    cls, n = classify(wd, walked, gait.theta_dot_b, spec["tol"], first)
    return {"key": spec["key"], "i": spec["i"], "j": spec["j"], "x": spec["x"], "y": spec["y"], "class": cls,
            "steps_to_converge": n, "steps_walked": res.steps_completed, "fall_reason": res.fall_reason,
            "theta_dot_minus": wd, "wall_seconds": res.wall_seconds, "sim_seconds": res.sim_seconds}


def reduced_prediction(gait, grid: BasinGrid) -> list[dict]:
    """The reduced hybrid system (18) on the same grid: the VHC held exactly, so a start's hip offset does not
    enter (every row of a start grid is the same), and a push acts through push_terms."""
    from walkover.theory.reduced import push_terms, simulate_reduced_batch, terms

    th = np.linspace(0.0, gait.theta_b, 2001)
    q, dq, ddq = gait.curve.derivatives(th)
    _, _, psi1, psi2 = terms(gait.params, q, dq, ddq)
    cells = [(i, j, x, y) for j, y in enumerate(grid.y) for i, x in enumerate(grid.x)]
    if grid.mode == "pushes":
        gain = np.array(push_terms()(q.T, dq.T, gait.params.vector())).T
        pushes = [_push(gait, {"x": x, "y": y, "push_step": grid.push_step, "push_duration": grid.push_duration})
                  for _, _, x, y in cells]
        ends = np.array([p.start + p.duration for p in pushes])
        wd, tt, fell = simulate_reduced_batch(th, psi1, psi2, gait.delta, np.full(len(cells), gait.delta *
                                              gait.theta_dot_b), grid.steps, gain, [p.force for p in pushes],
                                              [p.start for p in pushes], grid.push_duration)
        first = [int(np.sum(tt[k] < ends[k])) for k in range(len(cells))]
    else:
        wd, tt, fell = simulate_reduced_batch(th, psi1, psi2, gait.delta, [x for _, _, x, _ in cells], grid.steps)
        first = [0] * len(cells)
    out = []
    for k, (i, j, x, y) in enumerate(cells):
        cls, n = classify(wd[k], not fell[k], gait.theta_dot_b, grid.tol, first[k])
        out.append({"i": i, "j": j, "x": x, "y": y, "class": cls, "steps_to_converge": n})
    return out


def run_basin(gait_path: str, gait_digest: str, grid: BasinGrid, out_dir: str, workers: int = 1,
              executor: str = "local", progress: bool = True) -> list[dict]:
    return run_points(specs(gait_path, gait_digest, grid), out_dir, basin_point, workers, executor, progress,
                      "points", lambda row: row["class"] == "fell", "fell")


def refined(grid: BasinGrid, factor: int = 4) -> BasinGrid:
    """The same ranges `factor` times finer: the reduced model is cheap, so its boundary is drawn finer."""
    def fine(v):
        return tuple(float(x) for x in np.linspace(v[0], v[-1], factor * (len(v) - 1) + 1))
    return BasinGrid(grid.mode, fine(grid.x), fine(grid.y), grid.steps, grid.tol, grid.off, grid.push_step,
                     grid.push_duration)


def summary(gait, grid: BasinGrid, rows: list[dict], reduced: list[dict], reduced_fine: list[dict] | None = None) -> dict:
    """The JSON the command writes: the grid, every point, the recovered fraction, and the reduced model's (on the
    grid, and on a finer one for its boundary)."""
    (xn, xu), (yn, yu) = grid.axes()
    agree = np.mean([(a["class"] == "recovered") == (b["class"] == "recovered") for a, b in zip(rows, reduced)])
    count = {c: sum(r["class"] == c for r in rows) for c in CLASSES}
    return {
        "gait": gait.name, "mode": grid.mode, "steps": grid.steps, "tol": grid.tol,
        "x": {"name": xn, "unit": xu, "values": list(grid.x)}, "y": {"name": yn, "unit": yu, "values": list(grid.y)},
        "fixed_point_theta_dot_b": gait.theta_dot_b, "start_theta_dot_on_cycle": gait.delta * gait.theta_dot_b,
        "push_duration": grid.push_duration if grid.mode == "pushes" else None,
        "points": rows, "counts": count, "recovered_fraction": count["recovered"] / len(rows),
        "reduced": {"points": reduced,
                    "recovered_fraction": sum(r["class"] == "recovered" for r in reduced) / len(reduced),
                    "fine": reduced_fine or []},
        "agreement_with_reduced": float(agree),
    }


def basin_figure(result: dict, out_dir: str) -> str:
    """Recovered points coloured by the steps they took to converge, slower ones hollow, falls as crosses; the
    MuJoCo basin's boundary solid and the reduced model's dashed."""
    from walkover.workflows import figures as F

    plt = F.plt
    xs, ys = np.array(result["x"]["values"]), np.array(result["y"]["values"])
    pts = result["points"]
    fig, ax = plt.subplots(figsize=(5.2, 4.0))
    rec = [p for p in pts if p["class"] == "recovered"]
    slow = [p for p in pts if p["class"] == "slow"]
    fell = [p for p in pts if p["class"] == "fell"]
    if rec:
        sc = ax.scatter([p["x"] for p in rec], [p["y"] for p in rec], c=[p["steps_to_converge"] for p in rec],
                        cmap="viridis_r", vmin=1, vmax=result["steps"], marker="s", s=22, label="recovered")
        fig.colorbar(sc, ax=ax, label=f"impacts until within {100 * result['tol']:g} % of the fixed point")
    if slow:
        ax.scatter([p["x"] for p in slow], [p["y"] for p in slow], facecolors="none", edgecolors="k", marker="s",
                   s=22, label=f"walks, not yet within tol after {result['steps']} steps")
    if fell:
        ax.scatter([p["x"] for p in fell], [p["y"] for p in fell], marker="x", color="#c0392b", s=14, lw=0.8,
                   label="fell")
    for which, style, label in ((pts, "-", "basin boundary (MuJoCo)"),
                                (result["reduced"]["fine"] or result["reduced"]["points"], "--",
                                 "basin boundary (reduced model (18))")):
        gx, gy = sorted({p["x"] for p in which}), sorted({p["y"] for p in which})
        grid = np.zeros((len(gy), len(gx)))
        for p in which:
            grid[gy.index(p["y"]), gx.index(p["x"])] = p["class"] == "recovered"
        if 0 < grid.sum() < grid.size and len(gx) > 1 and len(gy) > 1:
            ax.contour(gx, gy, grid, levels=[0.5], colors="k", linestyles=style, linewidths=1.2)
            ax.plot([], [], "k" + style, label=label)
    dx, dy = (np.ptp(v) / max(len(v) - 1, 1) / 2 for v in (xs, ys))
    ax.set_xlim(xs.min() - dx, xs.max() + dx)
    ax.set_ylim(ys.min() - dy, ys.max() + dy)
    if result["mode"] == "start":
        ax.axvline(result["start_theta_dot_on_cycle"], color="grey", lw=0.6, ls=":")
        ax.axhline(0.0, color="grey", lw=0.6, ls=":")
        ax.plot(result["start_theta_dot_on_cycle"], 0.0, "*", color="w", mec="k", ms=10, label="limit cycle")
    ax.set_xlabel(f"{result['x']['name']} ({result['x']['unit']})")
    ax.set_ylabel(f"{result['y']['name']} ({result['y']['unit']})")
    ax.set_title(f"basin of attraction of {result['gait']}: {result['recovered_fraction']:.0%} of the grid "
                 f"recovers in {result['steps']} steps", fontsize=8)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=2, fontsize=6)
    fig.tight_layout()
    return F.save(fig, out_dir, "basin_map.png")


__all__ = ["BasinGrid", "CLASSES", "OFFSETS", "default_grid", "specs", "basin_point", "classify",
           "reduced_prediction", "refined", "run_basin", "summary", "basin_figure"]
