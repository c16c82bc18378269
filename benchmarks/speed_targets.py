"""Issue #13's speed targets against what this machine measures: medians of repeated runs, as a table.

Run: .venv/bin/python benchmarks/speed_targets.py [--repeats 3] [--skip-sweep]
Command-line rows are whole processes (start, imports, NLP builds, solves, file writing); the
others time the solve inside one warm process.
"""
from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time

from walkover.synthesis.synthesize import synthesize, synthesize_pin_free
from walkover.theory.params import Params

WALKOVER = [sys.executable, "-m", "walkover"]


def _wall(cmd) -> float:
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, capture_output=True)
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--skip-sweep", action="store_true")
    a = ap.parse_args()
    rows = []
    synthesize(Params(), 45, "J1")  # build once
    rows.append(("paper's problem, beta = 45 J1: IPOPT solve", 0.05,
                 statistics.median(synthesize(Params(), 45, "J1").solver["solve_seconds"] for _ in range(a.repeats))))
    synthesize_pin_free(Params())
    rows.append(("pin-free search: IPOPT solves", 0.5, statistics.median(
        synthesize_pin_free(Params()).solver["solve_seconds"] for _ in range(a.repeats))))
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "g.json")
        rows.append(("`walkover synth --beta 45` (default budgets), whole process", 2.0, statistics.median(
            _wall([*WALKOVER, "synth", "--beta", "45", "-o", out, "--force"]) for _ in range(a.repeats))))
        rows.append(("`walkover synth --beta 45 --no-budgets`, whole process", None, statistics.median(
            _wall([*WALKOVER, "synth", "--beta", "45", "--no-budgets", "-o", out, "--force"])
            for _ in range(a.repeats))))
        if not a.skip_sweep:
            rows.append(("`walkover sweep --beta 20:70:5 --workers 2` (default budgets)", 10.0, statistics.median(
                _wall([*WALKOVER, "sweep", "--beta", "20:70:5", "--workers", "2", "-o", os.path.join(tmp, f"s{k}")])
                for k in range(a.repeats))))
    print(f"| case | target (s) | measured median of {a.repeats} (s) | met |")
    print("|---|---|---|---|")
    for name, target, got in rows:
        print(f"| {name} | {'' if target is None else f'{target:g}'} | {got:.3f} | "
              f"{'' if target is None else ('yes' if got <= target else 'no')} |")


if __name__ == "__main__":
    main()
