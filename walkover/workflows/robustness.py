"""How much model error, sensor noise, delay, torque saturation and slope a gait tolerates, in MuJoCo.

Each axis is swept with the others at their nominal values (and any pair as a 2-D map). The controller
keeps the gait's model throughout, so a changed robot parameter is a model mismatch. Every point walks
K steps from 15 % off the cycle and reports the measured fixed point, eigenvalue and margins.
"""
from __future__ import annotations

import dataclasses
import functools
import hashlib
import itertools
import json
import math
from dataclasses import dataclass

import numpy as np

from walkover.common.values import BadValue
from walkover.physics import KD, KP
from walkover.workflows.campaign import run_points


@dataclass(frozen=True)
class Axis:
    name: str
    meaning: str
    unit: str
    nominal: float | None  # the value that changes nothing (None: taken from the gait, e.g. its slope)


AXES = {a.name: a for a in (
    Axis("m", "leg mass of the simulated robot", "x the gait's", 1.0),
    Axis("lc", "COM offset of the simulated robot", "x the gait's", 1.0),
    Axis("Iz", "leg inertia of the simulated robot", "x the gait's", 1.0),
    Axis("l", "leg length of the simulated robot", "x the gait's", 1.0),
    Axis("slope", "ground slope the robot walks on", "deg", None),
    Axis("noise_q", "sensor noise on q (standard deviation)", "rad", 0.0),
    Axis("noise_qd", "sensor noise on qd (standard deviation)", "rad/s", 0.0),
    Axis("delay", "control delay", "ms", 0.0),
    Axis("torque_limit", "hip torque limit", "N m", math.inf),
    Axis("mu", "friction coefficient (frictional contact instead of the pin)", "1", math.nan),
    Axis("servo_kp", "servo hip stiffness (Section X; critically damped)", "N m/rad", math.nan),
)}
PERTURB = 0.15  # start this fraction off the cycle's theta_dot, so the eigenvalue can be measured
STEADY = 2e-3  # a walk's last quarter of impacts within this relative spread of theta_dot: a steady cycle


def parse_vary(text: str) -> tuple[str, list[float]]:
    """'name=A:B:N' (N values from A to B inclusive) or 'name=v1,v2,...'."""
    name, eq, rng = text.partition("=")
    name = name.strip()
    if not eq or name not in AXES:
        raise BadValue(f"--vary '{text}': give NAME=A:B:N with NAME one of {', '.join(AXES)}")
    try:
        if ":" in rng:
            a, b, n = rng.split(":")
            a, b, n = float(a), float(b), int(n)
            if not (math.isfinite(a) and math.isfinite(b)) or b < a or not 2 <= n <= 200:
                raise ValueError
            values = [float(v) for v in np.linspace(a, b, n)]
        else:
            values = [float(v) for v in rng.split(",")]
            if not all(math.isfinite(v) for v in values):
                raise ValueError
    except ValueError:
        raise BadValue(f"--vary '{text}': the range must be A:B:N (A <= B, 2 <= N <= 200 points) or a comma "
                       "list of finite numbers") from None
    low = {"m": 0.0, "lc": 0.0, "Iz": 0.0, "l": 0.0, "noise_q": -1e-300, "noise_qd": -1e-300, "delay": -1e-300,
           "torque_limit": 0.0, "mu": 0.0, "servo_kp": 0.0}.get(name)
    if low is not None and min(values) <= low:
        raise BadValue(f"--vary {name}: values must be {'>= 0' if low < 0 else '> 0'} ({AXES[name].unit})")
    if name == "slope" and max(abs(v) for v in values) >= 30:
        raise BadValue("--vary slope: |slope| must stay below 30 deg")
    if name == "delay" and max(values) > 500:
        raise BadValue("--vary delay: at most 500 ms")
    return name, values


def specs(gait_path: str, gait_digest: str, axes: dict[str, list[float]], pair: tuple[str, str] | None,
          steps: int, seed: int = 0, gains: tuple[float, float] = (KP, KD), contact: str = "pin") -> list[dict]:
    """One-at-a-time sweeps of every axis, plus the pair's product grid; keys carry the gait's digest.

    contact: the pinned walker of every point but mu's, MuJoCo's weld ("pin") or the exact hinge ("hinge")."""
    out, seen = [], set()

    def add(setting: dict, group: str):
        tag = json.dumps(setting, sort_keys=True)
        walker = "" if contact == "pin" else f":{contact}"  # weld keys as before the choice: old maps resume
        key = hashlib.sha256((gait_digest + tag + f"{steps}:{seed}:{gains[0]!r}:{gains[1]!r}{walker}").encode()
                             ).hexdigest()[:16]
        if key in seen:
            for s in out:
                if s["key"] == key:
                    s["groups"].append(group)
            return
        seen.add(key)
        out.append({"key": key, "gait": gait_path, "setting": setting, "steps": steps, "seed": seed,
                    "kp": gains[0], "kd": gains[1], "contact": contact, "groups": [group]})

    for name, values in axes.items():
        for v in values:
            add({name: v}, name)
    if pair:
        a, b = pair
        for va, vb in itertools.product(axes[a], axes[b]):
            add({a: va, b: vb}, f"{a},{b}")
    return out


@functools.lru_cache(maxsize=4)
def _gait(path: str):
    from walkover.gait.gait import Gait

    return Gait.load(path)


def run_options(gait, setting: dict, seed: int = 0, contact: str = "pin") -> dict:
    """The run's arguments for one setting (the simulated robot, sensing, torque limit, contact); `contact` is the
    pinned walker's ("pin" or "hinge"), replaced by frictional contact on the mu axis."""
    from walkover.physics.values import Sensing

    p = gait.params
    robot = dataclasses.replace(p, **{k: getattr(p, k) * v for k, v in setting.items() if k in ("m", "lc", "Iz", "l")})
    if "slope" in setting:
        robot = dataclasses.replace(robot, slope_deg=setting["slope"])
    sensing = Sensing(setting.get("noise_q", 0.0), setting.get("noise_qd", 0.0), setting.get("delay", 0.0) / 1e3, seed)
    opts = {"robot": robot, "sensing": sensing if sensing.active else None, "contact": contact}
    if math.isfinite(setting.get("torque_limit", math.inf)):
        opts["torque_limit"] = setting["torque_limit"]
    if "mu" in setting:
        opts.update(contact="friction", mu=setting["mu"])
    if "servo_kp" in setting:
        from walkover.physics.servo import ServoHip

        if sensing.active:
            raise BadValue("the servo hip reads the joints itself: do not map servo_kp against noise or delay")
        opts["hip"] = ServoHip.critically_damped(setting["servo_kp"], p)
    return opts


def robustness_point(spec: dict) -> dict:
    """One setting walked in MuJoCo. Never raises for a point that falls or names an impossible robot."""
    from walkover.physics.runner import run
    from walkover.theory.params import ParamsError
    from walkover.validation.evaluate import evaluate

    gait = _gait(spec["gait"])
    row = {"key": spec["key"], "setting": spec["setting"], "groups": spec["groups"], "walks": False}
    try:
        opts = run_options(gait, spec["setting"], spec["seed"], spec.get("contact", "pin"))
    except (ParamsError, BadValue) as e:
        return {**row, "status": "invalid", "message": str(e)}
    res = run(gait, spec["steps"], initial_theta_dot=(1 + PERTURB) * gait.delta * gait.theta_dot_b, sample_every=10,
              kp=spec["kp"], kd=spec["kd"], **opts)
    ev = evaluate(gait, res, perturbed=True)
    m = ev["measured"]
    walks = not res.fell and res.steps_completed == spec["steps"]
    eig = m["eigenvalue"]
    w = np.array([i.theta_dot_minus for i in res.impacts])
    tail = w[-max(3, len(w) // 4):] if w.size else w
    spread = float(np.ptp(tail) / np.mean(tail)) if tail.size else math.nan
    return {**row, "status": "walks" if walks else "fell", "walks": walks, "fall_reason": res.fall_reason,
            "cycle_spread": spread,
            "steps_walked": res.steps_completed, "theta_dot_b": m["theta_dot_b"], "eigenvalue": eig,
            "period": m["period"],
            "fixed_point_error": m["theta_dot_b"] / gait.theta_dot_b - 1 if walks else math.nan,
            "stability_margin": 1 - abs(eig) if walks and math.isfinite(eig) else math.nan,
            "grf_min_normal": ev["grf"]["min_normal"],
            "tau_peak": float(np.abs(res.tau).max()) if res.tau.size else math.nan,
            "h_peak": max((i.max_abs_h for i in res.impacts), default=math.nan),
            "real_time_factor": res.real_time_factor}


def run_robustness(specs_: list[dict], out_dir: str, workers: int = 1, executor: str = "local",
                   progress: bool = True) -> list[dict]:
    return run_points(specs_, out_dir, robustness_point, workers, executor, progress, "runs",
                      lambda row: not row["walks"], "fell or invalid")


def summary(gait, axes: dict[str, list[float]], pair, rows: list[dict], steps: int,
            gains: tuple[float, float] = (KP, KD)) -> dict:
    def axis(name):
        a = AXES[name]
        nominal = gait.params.slope_deg if a.nominal is None else a.nominal
        return {"name": name, "meaning": a.meaning, "unit": a.unit, "values": axes[name], "nominal": nominal}

    for r in rows:  # from the stored spread, so a changed threshold needs no rerun
        r["steady"] = bool(r["walks"] and r.get("cycle_spread", math.inf) < STEADY)
    per_axis = {n: [r for r in rows if n in r["groups"]] for n in axes}
    tolerated = {}
    for n, rs in per_axis.items():
        ok = [r["setting"][n] for r in rs if r["walks"]]
        tolerated[n] = {"walks_from": min(ok) if ok else None, "walks_to": max(ok) if ok else None,
                        "walks": sum(r["walks"] for r in rs), "of": len(rs)}
    return {"gait": gait.name, "steps": steps, "perturb": PERTURB, "kp": gains[0], "kd": gains[1],
            "predicted": {"theta_dot_b": gait.theta_dot_b, "eigenvalue": gait.eigenvalue, "period": gait.period},
            "axes": [axis(n) for n in axes], "pair": list(pair) if pair else None, "points": rows,
            "tolerated": tolerated}


def robustness_figures(result: dict, out_dir: str) -> list[str]:
    """One panel per axis (fixed-point error and eigenvalue, falls marked), and the pair's 2-D map."""
    from walkover.workflows import figures as F

    plt = F.plt
    axes, pts = result["axes"], result["points"]
    fig, panels = plt.subplots(len(axes), 1, figsize=(5.2, 2.3 * len(axes)), squeeze=False)
    for ax, a in zip(panels[:, 0], axes):
        rs = sorted((r for r in pts if a["name"] in r["groups"]), key=lambda r: r["setting"][a["name"]])
        x = [r["setting"][a["name"]] for r in rs]
        walk = [r for r in rs if r["walks"]]
        steady = [r for r in walk if r.get("steady", True)]
        ax.plot([r["setting"][a["name"]] for r in steady], [r["eigenvalue"] for r in steady], "o-", ms=3, color="C0",
                label="measured eigenvalue (steady cycles)")
        ax.axhline(result["predicted"]["eigenvalue"], color="C0", ls=":", lw=0.8, label="predicted eigenvalue")
        ax.set_ylabel("eigenvalue", color="C0")
        ax2 = ax.twinx()
        ax2.plot([r["setting"][a["name"]] for r in walk], [100 * r["fixed_point_error"] for r in walk], "s-", ms=3,
                 color="C1", label="fixed point error")
        ax2.set_ylabel("fixed point error (%)", color="C1")
        ax2.grid(False)
        falls = [r for r in rs if not r["walks"]]
        if falls:
            ax.scatter([r["setting"][a["name"]] for r in falls], [0.0] * len(falls), marker="x", color="#c0392b",
                       zorder=4, label="fell / invalid")
        wobbly = [r for r in walk if not r.get("steady", True)]
        if wobbly:
            ax.scatter([r["setting"][a["name"]] for r in wobbly], [0.0] * len(wobbly), marker="s", facecolors="none",
                       edgecolors="k", zorder=4, label="walks, no steady cycle")
        if a["nominal"] is not None and math.isfinite(a["nominal"]) and x and min(x) <= a["nominal"] <= max(x):
            ax.axvline(a["nominal"], color="grey", lw=0.6, ls="--")
        ax.set_xlabel(f"{a['meaning']} ({a['unit']})")
        eigs = [r["eigenvalue"] for r in steady if r["eigenvalue"] is not None and math.isfinite(r["eigenvalue"])]
        eigs += [result["predicted"]["eigenvalue"], 0.0]
        ax.set_ylim(min(eigs) - 0.05, max(eigs) + 0.05)
        h1, l1 = ax.get_legend_handles_labels()
        h2, l2 = ax2.get_legend_handles_labels()
        ax.legend(h1 + h2, l1 + l2, fontsize=6, loc="best")
    fig.suptitle(f"robustness of {result['gait']}: {result['steps']} steps from {result['perturb']:.0%} off the "
                 f"cycle, kp = {result['kp']:g}, kd = {result['kd']:g}; the controller keeps the gait's model",
                 fontsize=7)
    fig.tight_layout()
    paths = [F.save(fig, out_dir, "robustness.png")]
    if result["pair"]:
        a, b = result["pair"]
        rs = [r for r in pts if f"{a},{b}" in r["groups"]]
        fig, ax = plt.subplots(figsize=(5.2, 4.0))
        steady = [r for r in rs if r.get("steady")]
        unsteady = [r for r in rs if r["walks"] and not r.get("steady")]
        if steady:
            sc = ax.scatter([r["setting"][a] for r in steady], [r["setting"][b] for r in steady],
                            c=[r["eigenvalue"] for r in steady], cmap="viridis", vmin=0, vmax=1, marker="s", s=40,
                            label="steady cycle (colour: eigenvalue)")
            fig.colorbar(sc, ax=ax, label="measured eigenvalue")
        if unsteady:
            ax.scatter([r["setting"][a] for r in unsteady], [r["setting"][b] for r in unsteady], facecolors="none",
                       edgecolors="k", marker="s", s=40, label=f"walks, no steady cycle (spread > {STEADY:g})")
        falls = [r for r in rs if not r["walks"]]
        if falls:
            ax.scatter([r["setting"][a] for r in falls], [r["setting"][b] for r in falls], marker="x",
                       color="#c0392b", s=30, label="fell / invalid")
        ax.legend(fontsize=6, loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=2)
        ua, ub = (next(x for x in axes if x["name"] == n) for n in (a, b))
        ax.set_xlabel(f"{ua['meaning']} ({ua['unit']})")
        ax.set_ylabel(f"{ub['meaning']} ({ub['unit']})")
        ax.set_title(f"{result['gait']}: where it walks, and how stably", fontsize=8)
        fig.tight_layout()
        paths.append(F.save(fig, out_dir, "robustness_map.png"))
    return paths


__all__ = ["AXES", "Axis", "parse_vary", "specs", "run_options", "robustness_point", "run_robustness", "summary",
           "robustness_figures"]
