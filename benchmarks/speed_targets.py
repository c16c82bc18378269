"""Issue #13's speed targets against what this machine measures: medians of repeated runs, as a table.

Run: .venv/bin/python benchmarks/speed_targets.py [--repeats 3] [--skip-sweep] [--transcriptions legendre,spline]
Each case is timed for each transcription (the default, Legendre collocation of (38), and B-splines of
the graph formulation), in a fresh cache folder of its own: once with IPOPT's derivatives derived from the
cached NLP, once with them compiled beforehand by `walkover cache build` (not timed; about 40 s), so no row
depends on what the user's cache holds. Command-line rows are whole processes (start, imports, NLPs from the
disk cache, solves, re-checks, file writing), after one unmeasured run that fills the folder. The solve rows
time IPOPT inside one warm process, after one unmeasured solve.
"""
from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time

from walkover.synthesis.problem import forget_builds
from walkover.synthesis.synthesize import synthesize, synthesize_pin_free
from walkover.theory.params import Params

WALKOVER = [sys.executable, "-m", "walkover"]


def _wall(cmd) -> float:
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, capture_output=True)
    return time.perf_counter() - t0


def _median_wall(cmd, repeats: int) -> float:
    _wall(cmd)  # fills the NLP cache
    return statistics.median(_wall(cmd) for _ in range(repeats))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--skip-sweep", action="store_true")
    ap.add_argument("--transcriptions", default="legendre,spline")
    a = ap.parse_args()
    rows = []
    for scheme in a.transcriptions.split(","):
        for compiled in (False, True):
            with tempfile.TemporaryDirectory() as tmp, tempfile.TemporaryDirectory() as cache:
                os.environ["WALKOVER_CACHE_DIR"] = cache  # this case's own NLP cache, for the processes and this one
                forget_builds()
                out, tr = os.path.join(tmp, "g.json"), ["--transcription", scheme]
                how = "NLPs compiled (`walkover cache build`)" if compiled else "NLPs from the cache, derivatives derived"
                if compiled:
                    subprocess.run([*WALKOVER, "cache", "build", *tr], check=True, capture_output=True)
                synthesize(Params(), 45, "J1", scheme=scheme)  # builds (or restores) the NLP once
                rows.append((f"paper's problem, beta = 45 J1: IPOPT solve, {how}", scheme, 0.05, statistics.median(
                    synthesize(Params(), 45, "J1", scheme=scheme).solver["solve_seconds"] for _ in range(a.repeats))))
                synthesize_pin_free(Params(), scheme=scheme)
                rows.append((f"pin-free search: IPOPT solves, {how}", scheme, 0.5, statistics.median(
                    synthesize_pin_free(Params(), scheme=scheme).solver["solve_seconds"] for _ in range(a.repeats))))
                rows.append((f"`walkover synth --beta 45` (default budgets), whole process, {how}", scheme, 2.0,
                             _median_wall([*WALKOVER, "synth", "--beta", "45", *tr, "-o", out, "--force"], a.repeats)))
                rows.append((f"`walkover synth --beta 45 --no-budgets`, whole process, {how}", scheme, None,
                             _median_wall([*WALKOVER, "synth", "--beta", "45", "--no-budgets", *tr, "-o", out,
                                           "--force"], a.repeats)))
                if not a.skip_sweep:
                    rows.append((f"`walkover sweep --beta 20:70:5 --workers 2` (default budgets), {how}", scheme, 10.0,
                                 statistics.median(_wall([*WALKOVER, "sweep", "--beta", "20:70:5", "--workers", "2",
                                                          *tr, "-o", os.path.join(tmp, f"s{k}")])
                                                   for k in range(a.repeats))))
    print(f"| case | transcription | target (s) | measured median of {a.repeats} (s) | met |")
    print("|---|---|---|---|---|")
    for name, scheme, target, got in rows:
        print(f"| {name} | {scheme} | {'' if target is None else f'{target:g}'} | {got:.3f} | "
              f"{'' if target is None else ('yes' if got <= target else 'no')} |")


if __name__ == "__main__":
    main()
