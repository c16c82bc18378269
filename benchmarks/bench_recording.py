"""Recording overhead on validate: MCAP on and rerun save on, against both off.

Run: .venv/bin/python benchmarks/bench_recording.py [--repeats 5] [--steps 10]
"""
from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time

from walkover.physics.runner import run
from walkover.recording.mcap import Recorder
from walkover.recording.review import LiveReview, Review
from walkover.synthesis.synthesize import synthesize
from walkover.theory.params import Params


def once(gait, steps, mcap: bool, rrd: bool, folder: str) -> float:
    t0 = time.perf_counter()
    review = Review(f"save:{os.path.join(folder, 'b.rrd')}" if rrd else "none", gait.name, gait.params)
    live = LiveReview(review) if rrd else None
    if mcap:
        with Recorder(os.path.join(folder, "b.mcap"), gait, gait.params) as rec:
            run(gait, steps=steps, observers=[rec] + ([live] if live else []))
    else:
        run(gait, steps=steps, observers=[live] if live else [])
    if live:
        live.flush()
        review.close()
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--steps", type=int, default=10)
    a = ap.parse_args()
    gait = synthesize(Params(), 45, "J2")
    run(gait, steps=1)
    rows = []
    with tempfile.TemporaryDirectory() as folder:
        for label, mcap, rrd in (("off", False, False), ("MCAP", True, False), ("rerun save", False, True),
                                 ("MCAP + rerun save", True, True)):
            times = [once(gait, a.steps, mcap, rrd, folder) for _ in range(a.repeats)]
            rows.append((label, statistics.median(times)))
    base = rows[0][1]
    print(f"| recording | median wall (s), {a.steps} steps | overhead | runs |")
    print("|---|---|---|---|")
    for label, t in rows:
        print(f"| {label} | {t:.2f} | {100 * (t / base - 1):+.0f}% | {a.repeats} |")


if __name__ == "__main__":
    main()
