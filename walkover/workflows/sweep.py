"""Sweeps over apertures, slopes and tangents: every point synthesized (and optionally validated)
in parallel processes, resumable (workflows.campaign), tabulated as CSV/JSON, mapped as a figure.
"""
from __future__ import annotations

import csv
import hashlib
import itertools
import json
import math
import os

import numpy as np

from walkover.common.files import atomic_output, write_atomic
from walkover.common.values import BadValue
from walkover.synthesis import NODES, SCHEME
from walkover.workflows.campaign import run_points

COLUMNS = ["key", "beta_deg", "slope_deg", "tangent", "cost", "status", "exit_code", "tangent_deg", "delta",
           "eigenvalue", "theta_dot_b", "period", "solve_seconds", "epsilon", "budgets_met", "tau_peak", "grf_min_normal",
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


def points(betas, slopes, tangents, cost: str, validate: bool, steps: int, problem: dict | None = None) -> list[dict]:
    """The grid; `problem` holds what every point shares with `synth` (robot overrides, margins, budgets,
    nodes, relabelling, defaults, ease), and its hash is in each key so a resumed sweep never mixes problems."""
    problem = problem or {}
    tag = hashlib.sha256(json.dumps(problem, sort_keys=True).encode()).hexdigest()[:8]
    out = []
    for b, s, t in itertools.product(betas, slopes, tangents):
        key = f"b{b:g}_s{s:g}_t{t}_{cost}_{tag}"
        out.append({"key": key, "beta_deg": b, "slope_deg": s, "tangent": t, "cost": cost, "validate": validate,
                    "steps": steps, "problem": problem})
    return out


def sweep_point(spec: dict) -> dict:
    """One point: synthesize, measure budgets, optionally validate. Never raises for a failed point."""
    from walkover.gait.specs import NO_BUDGETS, Budgets, Margins
    from walkover.synthesis.synthesize import SynthesisError, synthesize_as_asked
    from walkover.theory.cycle import demands
    from walkover.theory.params import Params

    row = {c: None for c in COLUMNS}
    row.update({k: spec[k] for k in ("key", "beta_deg", "slope_deg", "tangent", "cost")})
    tangent = "auto" if spec["tangent"] == "auto" else float(spec["tangent"])
    pb = spec.get("problem", {})
    try:
        g = synthesize_as_asked(Params(slope_deg=spec["slope_deg"]).with_overrides(pb.get("params")), spec["beta_deg"],
                                spec["cost"], tangent, pb.get("nodes", NODES), pb.get("relabel", "physical"),
                                Margins(**pb.get("margins", {})), Budgets(**pb["budgets"]) if "budgets" in pb else
                                NO_BUDGETS, pb.get("defaults", False), pb.get("ease", False),
                                scheme=pb.get("scheme", SCHEME), degree=pb.get("degree"),
                                phase=pb.get("phase"), fallback=pb.get("fallback"))
    except SynthesisError as e:
        # exit 3: Proposition 1 or 2 says no gait exists; exit 4: IPOPT did not converge (or budgets given failed)
        row.update(status="no_gait" if e.code == 3 else "not_converged", exit_code=e.code, message=str(e))
        return row
    except ValueError as e:
        row.update(status="bad_input", exit_code=2, message=str(e))
        return row
    bud = demands(g)
    row.update(status="ok", exit_code=0, tangent_deg=g.tangent_deg, delta=g.delta, eigenvalue=g.eigenvalue,
               theta_dot_b=g.theta_dot_b, period=g.period, solve_seconds=g.solver["solve_seconds"],
               epsilon=g.margins["epsilon"], budgets_met=g.solver.get("budgets_met", True),
               tau_peak=bud["tau_peak"], grf_min_normal=bud["grf_min_normal"],
               grf_max_friction_ratio=bud["grf_max_friction_ratio"], trailing_foot_lifts=bud["trailing_foot_lifts"],
               message="")
    if spec.get("validate"):  # MuJoCo is imported only by the workers that walk their gaits
        from walkover.physics.runner import run
        from walkover.validation.evaluate import evaluate

        res = run(g, steps=spec["steps"], initial_theta_dot=1.15 * g.delta * g.theta_dot_b)
        ev = evaluate(g, res)
        row.update(validated=bool(ev["passed"]), measured_theta_dot_b=ev["measured"]["theta_dot_b"],
                   measured_eigenvalue=ev["measured"]["eigenvalue"])
    return row


def band_width(spec: dict) -> float:
    """The width of Proposition 2's admissible tangent set at a point (degrees; 0 where it is empty)."""
    from walkover.theory.params import Params
    from walkover.theory.vcg import admissible_tangents

    pb = spec.get("problem", {})
    try:
        params = Params(slope_deg=spec["slope_deg"]).with_overrides(pb.get("params"))
        adm = admissible_tangents(params, math.radians(spec["beta_deg"]), pb.get("relabel", "physical"))
    except ValueError:  # bad input: the point itself reports it (sweep_point), wherever it runs
        return 0.0
    return 0.0 if adm.empty else sum(hi - lo for lo, hi in adm.degrees())


def run_sweep(specs: list[dict], out_dir: str, workers: int = 1, executor: str = "local", progress: bool = True) -> list:
    """Run the points not yet on disk; return all rows (finished earlier or now) in spec order. The points are
    handed out narrowest admissible band first: near the edges of Proposition 2's sets the solves retry (65 deg
    took 14 s of a 28 s sweep over 20-70 deg, and started last)."""
    return run_points(specs, out_dir, sweep_point, workers, executor, progress, "points",
                      lambda row: row["status"] != "ok", "without gait or failed", order=band_width,
                      meanwhile=_figure_tools)


def _figure_tools() -> None:
    """What sweep_figure draws with (matplotlib: 0.6 s to import)."""
    import walkover.workflows.figures  # noqa: F401


def write_tables(rows: list[dict], out_dir: str) -> tuple[str, str]:
    csv_path, json_path = os.path.join(out_dir, "sweep.csv"), os.path.join(out_dir, "sweep.json")
    with atomic_output(csv_path) as tmp, open(tmp, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=COLUMNS)
        w.writeheader()
        for r in rows:
            w.writerow({k: r.get(k) for k in COLUMNS})
    write_atomic(json_path, json.dumps(rows, indent=1))
    return csv_path, json_path


def map_classes(rows: list[dict]) -> dict:
    """The map's four kinds of point: a gait within its budgets, the nearest gait to budgets it could not
    meet, no gait exists (Proposition 1 or 2), and not converged."""
    ok = [r for r in rows if r["status"] == "ok"]
    return {"met": [r for r in ok if r.get("budgets_met", True)],
            "nearest": [r for r in ok if not r.get("budgets_met", True)],
            "no_gait": [r for r in rows if r["status"] == "no_gait"],
            "not_converged": [r for r in rows if r["status"] not in ("ok", "no_gait")]}


def sweep_figure(rows: list[dict], out_dir: str, params=None, relabel: str = "physical") -> str:
    """The map over (beta, tangent) or (beta, slope), and the Pareto view of the gaits found.

    Over tangents: Proposition 2's admissible band per beta shaded, the chosen tangent coloured by the
    eigenvalue. Over slopes: feasibility per (beta, slope) and the steepest slope found per beta. Both:
    "no gait exists" (Proposition 1 or 2, exit 3) and "not converged" (exit 4) are different marks, and a
    gait nearest to budgets it could not meet is hollow.
    """
    from walkover.theory.params import Params
    from walkover.theory.vcg import admissible_tangents
    from walkover.workflows import figures as F

    plt = F.plt
    params = params or Params()
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(7.16, 3.2))
    over_slope = len({r["slope_deg"] for r in rows}) > 1
    betas = sorted({r["beta_deg"] for r in rows})
    width = min(np.diff(betas)) if len(betas) > 1 else 5.0
    kinds = map_classes(rows)
    met, near, none, failed = (kinds[k] for k in ("met", "nearest", "no_gait", "not_converged"))
    ok = met + near
    if over_slope:
        def y(r):
            return r["slope_deg"]
        steep = {b: max((r["slope_deg"] for r in ok if r["beta_deg"] == b), default=None) for b in betas}
        xs = [b for b in betas if steep[b] is not None]
        if xs:
            a1.plot(xs, [steep[b] for b in xs], "-", color="k", lw=0.8, label="steepest slope with a gait")
        a1.set_ylabel("slope (deg, uphill > 0)")
    else:
        bands = {b: admissible_tangents(params, math.radians(b), relabel) for b in betas}
        for b, adm in bands.items():
            for lo, hi in ([] if adm.empty else adm.degrees()):
                a1.bar(b, hi - lo, bottom=lo, width=0.8 * width, color="#d5e8d4", edgecolor="none",
                       label="Prop. 2 admissible tangents" if b == betas[0] else None, zorder=0)

        def y(r):  # a point without a tangent sits mid-band (where its gait was sought)
            if r["tangent_deg"] is not None:
                return r["tangent_deg"]
            adm = bands[r["beta_deg"]]
            return float(np.mean(adm.degrees()[0])) if not adm.empty else 0.0
        a1.set_ylabel("tangent of $t(\\theta_b)$ (deg from $+q_1$)")
    if met:
        sc = a1.scatter([r["beta_deg"] for r in met], [y(r) for r in met], c=[r["eigenvalue"] for r in met],
                        cmap="viridis", vmin=0, vmax=1, s=28, marker="s", label="gait (colour: eigenvalue)", zorder=3)
        fig.colorbar(sc, ax=a1, label="eigenvalue $\\delta^2/M(\\theta_b)$")
    if near:
        a1.scatter([r["beta_deg"] for r in near], [y(r) for r in near], facecolors="none", edgecolors="k", s=28,
                   marker="s", label="nearest gait (budgets not met)", zorder=3)
    lo_y = a1.get_ylim()[0] if (met or near) else 0.0
    if none:
        a1.scatter([r["beta_deg"] for r in none], [y(r) if over_slope else lo_y for r in none], marker="x",
                   color="grey", s=30, label="no gait exists (Prop. 1/2, energy envelope)", zorder=3)
    if failed:
        a1.scatter([r["beta_deg"] for r in failed], [y(r) for r in failed], marker="v", color="#c0392b", s=30,
                   label="not converged (IPOPT)", zorder=3)
    a1.set_xlabel(r"aperture $\beta$ (deg)")
    a1.set_title("where a gait exists, and which")
    a1.legend(loc="upper center", bbox_to_anchor=(0.5, -0.2), ncol=2, fontsize=6, borderaxespad=0)
    if ok:
        sc2 = a2.scatter([r["eigenvalue"] for r in ok], [r["grf_min_normal"] for r in ok],
                         c=[r["tau_peak"] for r in ok], cmap="plasma", s=20, marker="o")
        fig.colorbar(sc2, ax=a2, label="peak hip torque (N m)")
        a2.axhline(0, color="k", lw=0.8)
    a2.set_xlabel("eigenvalue")
    a2.set_ylabel("min normal force on the cycle (N)")
    a2.set_title("the gaits found: stability vs force vs torque")
    fig.tight_layout()
    return F.save(fig, out_dir, "sweep_map.png")


__all__ = ["frange", "points", "band_width", "run_sweep", "sweep_point", "write_tables", "sweep_figure", "map_classes"]
