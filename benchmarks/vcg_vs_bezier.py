"""The paper's open question (Section XII) measured: the VCG against a Bezier HZD design (Section XI).

Run: .venv/bin/python benchmarks/vcg_vs_bezier.py [--quick] [--json] [--starts N] [--degree M] [--only TEXT] [--out DIR]

Problems: the acrobot walkover at beta = 30, 45 and 60 deg and at 45 deg 2 deg uphill (the paper's problem:
J1, no budgets, default margins), the acrobot compass gait and RABBIT walking (0.5 m steps at 0.6 m/s,
the biped problem of Section X). Each problem is solved by each method from the same N random starts
(20; 5 with --quick), on one core, with the package's IPOPT options (the same for both: exact Hessian,
tol 1e-9, at most 400 iterations). Bezier designs use the literature's phase, the stance-leg (for RABBIT
the virtual-leg) angle; on the walkover the bisector phase q1 + q2/2 is tried too. Every gait that passes
`check` is walked 20 steps in MuJoCo with validate's checks (identical gaits, to 1e-6 in cost and
eigenvalue, are walked once). Prints a table; the last line is one JSON object. Writes DIR/comparison.json
and DIR/comparison.png (the curves and success rate against solve time).
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from walkover.workflows.comparison import PROBLEMS, random_guess, representable, solve, summary, walk

METHODS = ("vcg", "bezier", "bezier-bisector")
AXES = {"biped (rabbit)": ("q1, stance tibia (rad)", "q2, stance knee (rad)")}


def _methods(problem) -> list[tuple[str, str, str | None]]:
    """(label, method, phase) for a problem: the bisector phase is the walkover's."""
    rows = [("vcg", "vcg", None), ("bezier", "bezier", None)]
    return rows + ([("bezier-bisector", "bezier", "bisector")] if problem.walkover else [])


def _walk(gait):
    try:
        return walk(gait)
    except Exception as e:  # a gait that breaks the simulation does not walk; say why
        return False, f"{type(e).__name__}: {e}"


def run(starts: int, degree: int | None, progress, only: str | None = None) -> dict:
    results, gaits = [], {}
    for pi, problem in enumerate(PROBLEMS):
        if only and only.lower() not in problem.name.lower():
            continue  # the seeds stay the problem's own, so a partial run repeats the full run's starts
        guesses = [random_guess(np.random.default_rng(1000 * pi + s), problem) for s in range(starts)]
        per = {}
        for label, method, phase in _methods(problem):
            attempts, t0 = [], time.perf_counter()
            for s, guess in enumerate(guesses):
                a, g = solve(problem, method, s, guess, degree, phase)
                a.method = label
                attempts.append(a)
                if g is not None:
                    gaits[(problem.name, label, s)] = g
                if s == 0:
                    setup = time.perf_counter() - t0 - (a.solve_seconds if math.isfinite(a.solve_seconds) else 0.0)
            per[label] = {"attempts": attempts, "setup_seconds": setup}
            ok = sum(a.passes_check for a in attempts)
            progress(f"  {problem.name}: {label} {ok}/{starts} gaits ({time.perf_counter() - t0:.1f} s)")
        results.append((problem, per))
    # walk each distinct gait once, on both cores (the solves above were timed alone)
    keys, distinct = {}, {}
    for (pname, label, s), g in gaits.items():
        a = next(x for p, per in results if p.name == pname for x in per[label]["attempts"] if x.seed == s)
        key = (pname, label, round(a.cost, 6), round(a.eigenvalue, 6))
        keys[(pname, label, s)] = key
        distinct.setdefault(key, g)
    progress(f"walking {len(distinct)} distinct gaits of {len(gaits)} in MuJoCo ({len(distinct)} x 20 steps) ...")
    with ProcessPoolExecutor(max_workers=2) as pool:
        walked = dict(zip(distinct, pool.map(_walk, distinct.values())))
    out = {"problems": [], "methods": {}}
    pooled = {m: [] for m in METHODS}
    for problem, per in results:
        entry = {"name": problem.name, "kind": "walkover" if problem.walkover else f"biped ({problem.robot})"}
        for label, data in per.items():
            for a in data["attempts"]:
                if a.passes_check:
                    a.walks, why = walked[keys[(problem.name, label, a.seed)]]
                    a.why = a.why or why
            entry[label] = {**summary(data["attempts"]), "setup_seconds": data["setup_seconds"],
                            "attempts": [a.to_dict() for a in data["attempts"]]}
            pooled[label] += data["attempts"]
        best = min((a for a in per["vcg"]["attempts"] if a.passes_check), key=lambda a: a.cost, default=None)
        entry["representable"] = None if best is None else representable(gaits[(problem.name, "vcg", best.seed)],
                                                                          degree or 5)
        entry["curves"] = {label: _best_curve(per[label]["attempts"]) for label in per}
        out["problems"].append(entry)
    out["methods"] = {m: summary(v) for m, v in pooled.items() if v}
    return out


def _finite(x):
    """JSON has no NaN: undefined numbers (a method with no gait has no best cost) become null."""
    if isinstance(x, dict):
        return {k: _finite(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_finite(v) for v in x]
    if isinstance(x, (float, np.floating)):
        return float(x) if math.isfinite(x) else None
    if isinstance(x, np.integer):
        return int(x)
    return x


def _best_curve(attempts):
    ok = [a for a in attempts if a.passes_check]
    return None if not ok else np.asarray(min(ok, key=lambda a: a.cost).curve).tolist()


def table(out: dict) -> str:
    head = (f"{'problem':32s} {'method':16s} {'ok/starts':>9s} {'conv.':>6s} {'median s':>9s} {'p90 s':>8s} "
            f"{'best cost':>10s} {'eigenv.':>8s} {'tau pk':>8s} {'walk':>6s}")
    lines = [head, "-" * len(head)]
    for p in out["problems"]:
        for label in METHODS:
            if label not in p:
                continue
            s = p[label]
            ok = round(s["success_rate"] * s["starts"])
            lines.append(f"{p['name']:32s} {label:16s} {ok:>4d}/{s['starts']:<4d} {s['converged_rate']:6.0%} "
                         f"{s['median_solve_seconds']:9.3f} {s['p90_solve_seconds']:8.3f} {s['best_cost']:10.4f} "
                         f"{s['eigenvalue']:8.4f} {s['tau_peak']:8.1f} {s['validated']:6.0%}")
        rep = p.get("representable")
        if rep:
            lines.append(f"{'':32s} the best VCG gait in one Bezier phase: " + "; ".join(
                f"{k} {'monotone' if v['monotone'] else 'turns back ' + str(v['turns']) + 'x'}"
                + (f", fit error {v['fit_error_rad']:.3g} rad" if 'fit_error_rad' in v else "") for k, v in rep.items()))
    lines.append("-" * len(head))
    for m, s in out["methods"].items():
        lines.append(f"{'all problems':32s} {m:16s} {round(s['success_rate'] * s['starts']):>4d}/{s['starts']:<4d} "
                     f"{s['converged_rate']:6.0%} {s['median_solve_seconds']:9.3f} {s['p90_solve_seconds']:8.3f} "
                     f"{'':10s} {'':8s} {'':8s} {s['validated']:6.0%}")
    return "\n".join(lines)


def figure(out: dict, path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import NullFormatter

    probs = out["problems"]
    fig, axes = plt.subplots(2, 4, figsize=(12, 6.2))
    style = {"vcg": ("#c0392b", "-"), "bezier": ("#2c5fb8", "--"), "bezier-bisector": ("#16a085", ":")}
    for ax, p in zip(axes.flat, probs):
        for label, curve in p["curves"].items():
            if curve is not None:
                c = np.asarray(curve)
                ax.plot(c[:, 0], c[:, 1], color=style[label][0], ls=style[label][1], lw=1.5,
                        label=f"{label} ({p[label]['success_rate']:.0%})")
            else:
                ax.plot([], [], color=style[label][0], ls=style[label][1], label=f"{label}: no gait")
        ax.set_title(p["name"], fontsize=9)
        xl, yl = AXES.get(p["kind"], ("q1, stance leg (rad)", "q2, hip (rad)"))
        ax.set_xlabel(xl)
        ax.set_ylabel(yl)
        ax.legend(fontsize=7)
        ax.grid(alpha=0.3)
    ax = axes.flat[len(probs)]
    marks = dict(zip([p["name"] for p in probs], "osD^vP*X"))
    for p in probs:
        for label in METHODS:
            if label in p:
                s = p[label]
                ax.scatter(max(s["median_solve_seconds"], 1e-3), s["success_rate"], color=style[label][0],
                           marker=marks[p["name"]], s=40)
    for label in METHODS:
        ax.scatter([], [], color=style[label][0], marker="s", label=label)
    for name, m in marks.items():
        ax.scatter([], [], color="grey", marker=m, label=name)
    ax.set_xscale("log")
    ax.xaxis.set_minor_formatter(NullFormatter())  # matplotlib's minor labels overlap: these instead
    ax.set_xticks([0.1, 0.2, 0.5, 1, 2, 5, 10], ["0.1", "0.2", "0.5", "1", "2", "5", "10"])
    ax.set_xlabel("median IPOPT solve time (s)")
    ax.set_ylabel("success rate (passes check)")
    ax.set_ylim(-0.05, 1.05)
    ax.legend(fontsize=6, loc="center right")
    ax.grid(alpha=0.3)
    ax.set_title("success rate against solve time", fontsize=9)
    for a in axes.flat[len(probs) + 1:]:
        a.axis("off")
    fig.suptitle("VCG against a Bezier HZD design on the same problems (best gait of each method)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=130)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="5 random starts per problem instead of 20")
    ap.add_argument("--starts", type=int, default=None, help="random starts per problem (default 20, --quick 5)")
    ap.add_argument("--degree", type=int, default=None, help="the Bezier degree M (default 5)")
    ap.add_argument("--json", action="store_true", help="print only the last line, the JSON summary (no table)")
    ap.add_argument("--only", default=None, help="only the problems whose name contains this text (e.g. RABBIT)")
    ap.add_argument("--out", default="vcg_vs_bezier", help="folder for comparison.json and comparison.png")
    a = ap.parse_args()
    starts = a.starts or (5 if a.quick else 20)
    if not 1 <= starts <= 200:
        print(f"vcg_vs_bezier: --starts {starts} must be within 1..200", file=sys.stderr)
        return 2
    if os.path.exists(a.out) and not os.path.isdir(a.out):
        print(f"vcg_vs_bezier: --out {a.out} is a file; give a folder", file=sys.stderr)
        return 2
    os.makedirs(a.out, exist_ok=True)

    def progress(text):
        print(text, file=sys.stderr, flush=True)

    chosen = [p.name for p in PROBLEMS if not a.only or a.only.lower() in p.name.lower()]
    if not chosen:
        print(f"vcg_vs_bezier: --only {a.only!r} names none of the problems ({', '.join(p.name for p in PROBLEMS)})",
              file=sys.stderr)
        return 2
    progress(f"vcg_vs_bezier: {len(chosen)} problems, {starts} random starts each ...")
    out = run(starts, a.degree, progress, a.only)
    out["starts"], out["degree"] = starts, a.degree or 5
    with open(os.path.join(a.out, "comparison.json"), "w") as f:
        json.dump(_finite(out), f, indent=1)
    figure(out, os.path.join(a.out, "comparison.png"))
    if not a.json:
        print(table(out))
        print(f"wrote {a.out}/comparison.json and {a.out}/comparison.png")
    line = {"methods": {m: {k: s[k] for k in ("success_rate", "median_solve_seconds", "p90_solve_seconds", "validated")}
                        for m, s in out["methods"].items()},
            "problems": [{"name": p["name"], **{m: {k: p[m][k] for k in ("success_rate", "median_solve_seconds",
                                                                          "best_cost", "eigenvalue", "validated")}
                                                  for m in METHODS if m in p},
                          "representable": p["representable"]} for p in out["problems"]]}
    print(json.dumps(_finite(line)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
