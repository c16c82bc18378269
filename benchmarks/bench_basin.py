"""Throughput of `walkover basin`: a 400-point map (20 x 20 starts) of 8 steps each, on 2 workers.

Run: .venv/bin/python benchmarks/bench_basin.py [--repeats 3] [--grid 20] [--workers 2] [--contacts pin,hinge]
Each repeat is the whole command in a fresh output folder (process start, the runs, the reduced
model's prediction and the figure); the gait is the README's J1 (walkover synth --beta 45 --no-budgets),
walked on MuJoCo's weld (`--contact pin`, the default) and on the exact hinge (`--contact hinge`).
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--grid", type=int, default=20)
    ap.add_argument("--steps", type=int, default=8)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--contacts", default="pin,hinge", help="the stance feet to time, comma-separated")
    a = ap.parse_args()
    n = a.grid * a.grid
    print("| map | stance foot | points | steps each | workers | median wall (s) | simulated (s) | runs | recovered |")
    print("|---|---|---|---|---|---|---|---|---|")
    exe = [sys.executable, "-m", "walkover"]
    with tempfile.TemporaryDirectory() as tmp:
        gait = os.path.join(tmp, "g45.json")
        subprocess.run([*exe, "synth", "--beta", "45", "--no-budgets", "-o", gait], check=True, capture_output=True)
        for contact in a.contacts.split(","):
            walls, sims, frac = [], [], None
            for k in range(a.repeats):
                out = os.path.join(tmp, f"basin-{contact}{k}")
                t0 = time.perf_counter()
                subprocess.run([*exe, "basin", gait, "--grid", str(a.grid), "--steps", str(a.steps), "--workers",
                                str(a.workers), "--contact", contact, "-o", out], check=True, capture_output=True)
                walls.append(time.perf_counter() - t0)
                with open(os.path.join(out, "basin.json")) as fh:
                    res = json.load(fh)
                sims.append(sum(p["sim_seconds"] for p in res["points"]))
                frac = res["recovered_fraction"]
            foot = "weld" if contact == "pin" else contact
            print(f"| basin, starts | {foot} | {n} | {a.steps} | {a.workers} | {statistics.median(walls):.1f} | "
                  f"{statistics.median(sims):.0f} | {a.repeats} | {frac:.1%} |", flush=True)


if __name__ == "__main__":
    main()
