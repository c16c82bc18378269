"""Recording overhead on validate: MCAP and rerun save as `walkover validate` writes them, against both off.

Run: .venv/bin/python benchmarks/bench_recording.py [--repeats 5] [--steps 20]
The beta = 45 deg J2 gait on MuJoCo's weld and on the exact hinge. "off" is the run alone; the
other rows are workflows.experiments.recorded_run, the path `walkover validate` takes, timed until
the files are finished (its observers write from a second thread while the C loop steps).
"""
from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time

from walkover.physics.runner import run
from walkover.synthesis.synthesize import synthesize
from walkover.theory.params import Params
from walkover.workflows.experiments import recorded_run


def once(gait, steps, contact: str, mcap: bool, rrd: bool, folder: str) -> tuple[float, float]:
    """(wall seconds until every file is finished, simulated seconds)."""
    t0 = time.perf_counter()
    if mcap:
        res, *_ = recorded_run(gait, steps, lambda r: {}, record=os.path.join(folder, "b.mcap"), contact=contact,
                               rerun=f"save:{os.path.join(folder, 'b.rrd')}" if rrd else "none")
    else:
        res = run(gait, steps=steps, contact=contact)
    return time.perf_counter() - t0, res.sim_seconds


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--steps", type=int, default=20)
    a = ap.parse_args()
    gait = synthesize(Params(), 45, "J2")
    run(gait, steps=1)
    print(f"| pin | recording | median wall (s), {a.steps} steps | real-time factor | overhead | runs |")
    print("|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as folder:
        for contact in ("pin", "hinge"):
            base = None
            for label, mcap, rrd in (("off", False, False), ("MCAP", True, False), ("MCAP + rerun save", True, True)):
                runs = [once(gait, a.steps, contact, mcap, rrd, folder) for _ in range(a.repeats)]
                wall = statistics.median(w for w, _ in runs)
                base = base or wall
                print(f"| {'weld' if contact == 'pin' else contact} | {label} | {wall:.2f} | {runs[0][1] / wall:.1f}x | "
                      f"{100 * (wall / base - 1):+.0f}% | {a.repeats} |", flush=True)


if __name__ == "__main__":
    main()
