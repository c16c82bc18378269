"""Many independent points (solves or MuJoCo runs) in parallel processes or on Ray, resumable.

Each finished point is written atomically to DIR/points/<key>.json, so an interrupted campaign picks
up where it stopped; `sweep`, `basin` and `robustness` all run through here.
"""
from __future__ import annotations

import json
import os
import sys
import threading
import time
from concurrent.futures import ProcessPoolExecutor, as_completed


def _bar(label: str, done: int, total: int, failed: int, failed_as: str, t0: float, started: int) -> None:
    width = 30
    frac = done / total if total else 1.0
    new = done - started
    eta = (time.perf_counter() - t0) / new * (total - done) if new else float("nan")
    bar = "#" * int(width * frac) + "." * (width - int(width * frac))
    print(f"\r[{bar}] {done}/{total} {label} ({failed} {failed_as}) ETA {eta:5.0f} s", end="", file=sys.stderr,
          flush=True)


def run_points(specs: list[dict], out_dir: str, work, workers: int = 1, executor: str = "local",
               progress: bool = True, label: str = "points", failed=lambda row: False,
               failed_as: str = "failed", order=None, meanwhile=None) -> list[dict]:
    """`work(spec) -> row` for every spec not yet on disk; returns all rows (earlier or now) in spec order.

    `work` must be a module-level function (it is sent to worker processes) that never raises for a
    point that merely fails; `failed(row)` counts such points in the progress line. `order(spec)`, if given,
    is a sort key: the points are handed out in its order, so the slow ones do not start last. `meanwhile()`, if
    given, runs in a thread of this process once a worker has no point left to take (such as importing what the
    caller draws its figure with), so it costs the points nothing and the figure waits less.
    """
    pdir = os.path.join(out_dir, "points")
    os.makedirs(pdir, exist_ok=True)
    todo = [s for s in specs if not os.path.exists(os.path.join(pdir, s["key"] + ".json"))]
    if order is not None:
        todo.sort(key=order)
    if progress and len(todo) < len(specs):
        print(f"resuming: {len(specs) - len(todo)} of {len(specs)} {label} already done", file=sys.stderr)
    t0, done, bad = time.perf_counter(), len(specs) - len(todo), 0
    started = done

    def finish(row):
        nonlocal done, bad
        from walkover.common.files import write_atomic

        write_atomic(os.path.join(pdir, row["key"] + ".json"), json.dumps(row))
        done += 1
        bad += bool(failed(row))
        if progress:
            _bar(label, done, len(specs), bad, failed_as, t0, started)

    if executor == "ray":
        import ray

        own = not ray.is_initialized()
        if own:
            ray.init(address=os.environ.get("RAY_ADDRESS"), num_cpus=None if os.environ.get("RAY_ADDRESS") else workers,
                     include_dashboard=False, log_to_driver=False)
        remote = ray.remote(work)
        pending = [remote.remote(s) for s in todo]
        while pending:
            ready, pending = ray.wait(pending, num_returns=1)
            finish(ray.get(ready[0]))
        if own:
            ray.shutdown()
    elif workers <= 1 or len(todo) <= 1:
        for s in todo:
            finish(work(s))
    else:
        import multiprocessing as mp

        n = min(workers, len(todo))
        with ProcessPoolExecutor(max_workers=n, mp_context=mp.get_context("spawn")) as pool:
            futures = [pool.submit(work, s) for s in todo]
            for k, fut in enumerate(as_completed(futures), start=1):
                finish(fut.result())
                if meanwhile is not None and len(todo) - k < n:  # a worker has no point left to take
                    threading.Thread(target=meanwhile, daemon=True).start()
                    meanwhile = None
    if progress and todo:
        print(file=sys.stderr)
    rows = []
    for s in specs:
        with open(os.path.join(pdir, s["key"] + ".json")) as fh:
            rows.append(json.load(fh))
    return rows


__all__ = ["run_points"]
