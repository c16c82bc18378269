"""Sweeps over apertures, slopes and tangents: every point synthesized (and optionally validated)
in parallel processes, resumable, tabulated as CSV/JSON, mapped as a figure.

Each finished point is written atomically to DIR/points/<key>.json, so an interrupted sweep picks
up where it stopped. Executors: local processes (default) or a Ray cluster (`--executor ray`).
"""
from __future__ import annotations

import csv
import itertools
import json
import math
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed

from walkover.common.files import atomic_output, write_atomic
from walkover.common.values import BadValue

COLUMNS = ["key", "beta_deg", "slope_deg", "tangent", "cost", "status", "exit_code", "tangent_deg", "delta",
           "eigenvalue", "theta_dot_b", "period", "solve_seconds", "tau_peak", "grf_min_normal",
           "grf_max_friction_ratio", "trailing_foot_lifts", "validated", "measured_theta_dot_b",
           "measured_eigenvalue", "message"]


def frange(text: str) -> list[float]:
    """'A:B:STEP' (inclusive) or a single number or a comma list."""
    text = text.strip()
    if ":" in text:
        parts = text.split(":")
        if len(parts) != 3:
            raise BadValue(f"range '{text}' must be A:B:STEP")
        a, b, step = (float(x) for x in parts)
        if not all(math.isfinite(x) for x in (a, b, step)) or step <= 0 or b < a:
            raise BadValue(f"range '{text}' needs finite A <= B and STEP > 0")
        n = int(math.floor((b - a) / step + 1e-9)) + 1
        return [round(a + i * step, 10) for i in range(n)]
    vals = [float(x) for x in text.split(",")]
    if not all(math.isfinite(v) for v in vals):
        raise BadValue(f"'{text}' holds non-finite numbers")
    return vals


def points(betas, slopes, tangents, cost: str, validate: bool, steps: int) -> list[dict]:
    out = []
    for b, s, t in itertools.product(betas, slopes, tangents):
        key = f"b{b:g}_s{s:g}_t{t}_{cost}"
        out.append({"key": key, "beta_deg": b, "slope_deg": s, "tangent": t, "cost": cost, "validate": validate,
                    "steps": steps})
    return out


def sweep_point(spec: dict) -> dict:
    """One point: synthesize, measure budgets, optionally validate. Never raises for a failed point."""
    from walkover.physics.runner import run
    from walkover.synthesis.synthesize import SynthesisError, synthesize
    from walkover.theory.cycle import demands
    from walkover.theory.params import Params
    from walkover.validation.evaluate import evaluate

    row = {c: None for c in COLUMNS}
    row.update({k: spec[k] for k in ("key", "beta_deg", "slope_deg", "tangent", "cost")})
    tangent = "auto" if spec["tangent"] == "auto" else float(spec["tangent"])
    try:
        g = synthesize(Params(slope_deg=spec["slope_deg"]), spec["beta_deg"], spec["cost"], tangent)
    except SynthesisError as e:
        row.update(status="no_gait" if e.code == 3 else "solver_failed", exit_code=e.code, message=str(e))
        return row
    except ValueError as e:
        row.update(status="bad_input", exit_code=2, message=str(e))
        return row
    bud = demands(g)
    row.update(status="ok", exit_code=0, tangent_deg=g.tangent_deg, delta=g.delta, eigenvalue=g.eigenvalue,
               theta_dot_b=g.theta_dot_b, period=g.period, solve_seconds=g.solver["solve_seconds"],
               tau_peak=bud["tau_peak"], grf_min_normal=bud["grf_min_normal"],
               grf_max_friction_ratio=bud["grf_max_friction_ratio"], trailing_foot_lifts=bud["trailing_foot_lifts"],
               message="")
    if spec.get("validate"):
        res = run(g, steps=spec["steps"], initial_theta_dot=1.15 * g.delta * g.theta_dot_b)
        ev = evaluate(g, res)
        row.update(validated=bool(ev["passed"]), measured_theta_dot_b=ev["measured"]["theta_dot_b"],
                   measured_eigenvalue=ev["measured"]["eigenvalue"])
    return row


def _bar(done: int, total: int, failed: int, t0: float) -> None:
    width = 30
    frac = done / total if total else 1.0
    eta = (time.perf_counter() - t0) / done * (total - done) if done else float("nan")
    bar = "#" * int(width * frac) + "." * (width - int(width * frac))
    print(f"\r[{bar}] {done}/{total} points ({failed} without gait or failed) ETA {eta:5.0f} s", end="",
          file=sys.stderr, flush=True)


def run_sweep(specs: list[dict], out_dir: str, workers: int = 1, executor: str = "local", progress: bool = True) -> list:
    """Run the points not yet on disk; return all rows (finished earlier or now) in spec order."""
    pdir = os.path.join(out_dir, "points")
    os.makedirs(pdir, exist_ok=True)
    todo = [s for s in specs if not os.path.exists(os.path.join(pdir, s["key"] + ".json"))]
    if progress and len(todo) < len(specs):
        print(f"resuming: {len(specs) - len(todo)} of {len(specs)} points already done", file=sys.stderr)
    t0, done, failed = time.perf_counter(), len(specs) - len(todo), 0

    def finish(row):
        nonlocal done, failed
        write_atomic(os.path.join(pdir, row["key"] + ".json"), json.dumps(row))
        done += 1
        failed += row["status"] != "ok"
        if progress:
            _bar(done, len(specs), failed, t0)

    if executor == "ray":
        import ray

        started = not ray.is_initialized()
        if started:
            ray.init(address=os.environ.get("RAY_ADDRESS"), num_cpus=None if os.environ.get("RAY_ADDRESS") else workers,
                     include_dashboard=False, log_to_driver=False)
        remote = ray.remote(sweep_point)
        pending = [remote.remote(s) for s in todo]
        while pending:
            ready, pending = ray.wait(pending, num_returns=1)
            finish(ray.get(ready[0]))
        if started:
            ray.shutdown()
    elif workers <= 1:
        for s in todo:
            finish(sweep_point(s))
    else:
        import multiprocessing as mp

        with ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("spawn")) as pool:
            for fut in as_completed([pool.submit(sweep_point, s) for s in todo]):
                finish(fut.result())
    if progress:
        print(file=sys.stderr)
    rows = []
    for s in specs:
        with open(os.path.join(pdir, s["key"] + ".json")) as fh:
            rows.append(json.load(fh))
    return rows


def write_tables(rows: list[dict], out_dir: str) -> tuple[str, str]:
    csv_path, json_path = os.path.join(out_dir, "sweep.csv"), os.path.join(out_dir, "sweep.json")
    with atomic_output(csv_path) as tmp, open(tmp, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=COLUMNS)
        w.writeheader()
        for r in rows:
            w.writerow({k: r.get(k) for k in COLUMNS})
    write_atomic(json_path, json.dumps(rows, indent=1))
    return csv_path, json_path


def sweep_figure(rows: list[dict], out_dir: str) -> str:
    """Feasibility / eigenvalue map over (beta, slope or tangent), and a Pareto view of the feasible gaits."""
    from walkover.workflows import figures as F

    plt = F.plt
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4.2))
    ys = "slope_deg" if len({r["slope_deg"] for r in rows}) > 1 else "tangent"
    def yval(r):
        return r["tangent_deg"] if ys == "tangent" and r["tangent_deg"] is not None else (
            r[ys] if r[ys] != "auto" else 0.0)
    ok = [r for r in rows if r["status"] == "ok"]
    bad = [r for r in rows if r["status"] != "ok"]
    if ok:
        sc = a1.scatter([r["beta_deg"] for r in ok], [yval(r) for r in ok], c=[r["eigenvalue"] for r in ok],
                        cmap="viridis", vmin=0, vmax=1, s=60, marker="s")
        fig.colorbar(sc, ax=a1, label="eigenvalue")
    if bad:
        a1.scatter([r["beta_deg"] for r in bad], [yval(r) if isinstance(yval(r), float) else 0.0 for r in bad],
                   marker="x", color="#c0392b", s=50, label="no gait / not converged")
        a1.legend(fontsize=7)
    a1.set_xlabel("beta (deg)")
    a1.set_ylabel("slope (deg)" if ys == "slope_deg" else "tangent (deg)")
    a1.set_title("feasibility and Poincare eigenvalue", fontsize=9)
    if ok:
        sc2 = a2.scatter([r["eigenvalue"] for r in ok], [r["grf_min_normal"] for r in ok],
                         c=[r["tau_peak"] for r in ok], s=[20 + 30 * r["period"] for r in ok], cmap="plasma")
        fig.colorbar(sc2, ax=a2, label="peak hip torque (N m)")
        a2.axhline(0, color="k", lw=0.8)
    a2.set_xlabel("eigenvalue")
    a2.set_ylabel("min normal force on the cycle (N)")
    a2.set_title("Pareto view (marker size: step period)", fontsize=9)
    fig.tight_layout()
    return F.save(fig, out_dir, "sweep_map.png")


__all__ = ["frange", "points", "run_sweep", "sweep_point", "write_tables", "sweep_figure"]
