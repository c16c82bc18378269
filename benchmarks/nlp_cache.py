"""What the disk cache of built NLPs saves: each of synth's four NLPs built from scratch, then from the cache.

Run: .venv/bin/python benchmarks/nlp_cache.py [--repeats 3]
Each measurement is a fresh process with its own empty (cold) or filled (warm) cache folder, so no
in-process memo hides a build; medians of the repeats, as a table.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile

CASES = [("legendre", 40, False), ("legendre", 40, True), ("spline", 12, False), ("spline", 12, True)]

PROBE = """
import json, sys, time
import casadi as ca
import walkover.synthesis.ocp as O
from walkover.synthesis import nlp_cache
T = {"load": 0.0, "nlpsol": 0.0}
load, nlpsol = nlp_cache.load, ca.nlpsol
def timed(key, f):
    def g(*a, **k):
        t = time.perf_counter(); r = f(*a, **k); T[key] += time.perf_counter() - t; return r
    return g
nlp_cache.load, O.ca.nlpsol = timed("load", load), timed("nlpsol", nlpsol)
from walkover.synthesis.problem import transcription
scheme, nodes, grf = sys.argv[1], int(sys.argv[2]), sys.argv[3] == "1"
t = time.perf_counter()
transcription("physical", True, nodes, 3, grf, scheme)
T["total"] = time.perf_counter() - t
print(json.dumps(T))
"""


def _probe(folder: str, case) -> dict:
    scheme, nodes, grf = case
    out = subprocess.run([sys.executable, "-c", PROBE, scheme, str(nodes), "1" if grf else "0"], check=True,
                         capture_output=True, text=True, env={**os.environ, "WALKOVER_CACHE_DIR": folder})
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeats", type=int, default=3)
    a = ap.parse_args()
    print("| NLP | built from scratch (s) | from the cache (s) | of which loading (s) | of which IPOPT's derivatives (s) |")
    print("|---|---|---|---|---|")
    for case in CASES:
        cold, warm = [], []
        for _ in range(a.repeats):
            with tempfile.TemporaryDirectory() as folder:
                cold.append(_probe(folder, case)["total"])
                warm.append(_probe(folder, case))
        name = f"{case[0]} {case[1]}, " + ("budgeted" if case[2] else "plain")
        print(f"| {name} | {statistics.median(cold):.2f} | {statistics.median(w['total'] for w in warm):.2f} | "
              f"{statistics.median(w['load'] for w in warm):.2f} | {statistics.median(w['nlpsol'] for w in warm):.2f} |")


if __name__ == "__main__":
    main()
