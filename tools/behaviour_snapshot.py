"""Run the commands whose outputs a refactor must keep, and compare two snapshots number by number.

    python tools/behaviour_snapshot.py record DIR      # demo, synth (README tour), 20-step validate --json
    python tools/behaviour_snapshot.py compare A B     # every number of A against B, max relative error

Timings (wall, solve seconds, real-time factor), paths and wall-clock dates differ between runs and
are left out; every other number is compared as |a - b| / max(|a|, |b|, 1) <= 1e-9.
"""
from __future__ import annotations

import glob
import json
import math
import os
import subprocess
import sys

from mcap.reader import make_reader

SKIP = {"solve_seconds", "wall_seconds", "real_time_factor", "recording", "wall_clock_start", "command",
        "attempts", "file", "version", "mcap", "rrd"}
COMMANDS = {
    "synth_default": ["synth", "--beta", "45", "-o", "{d}/g45b.json", "--json"],
    "synth_plain": ["synth", "--beta", "45", "--no-budgets", "-o", "{d}/g45.json", "--json"],
    "synth_nopin": ["synth", "--no-pin", "-o", "{d}/nopin.json", "--json"],
    "check_plain": ["check", "{d}/g45.json", "--json"],
    "validate_plain": ["validate", "{d}/g45.json", "--steps", "20", "--record", "{d}/v.mcap", "--json"],
}


def walkover() -> list[str]:
    return [sys.executable, "-m", "walkover"]


def _value(text: str):
    try:
        return json.loads(text)
    except ValueError:
        return text


def record(folder: str) -> None:
    os.makedirs(folder, exist_ok=True)
    out = {}
    for name, args in COMMANDS.items():
        r = subprocess.run(walkover() + [a.format(d=folder) for a in args], capture_output=True, text=True)
        out[name] = {"exit": r.returncode, "json": json.loads(r.stdout.strip().splitlines()[-1])}
        print(f"{name}: exit {r.returncode}", file=sys.stderr)
    demo = os.path.join(folder, "demo")
    r = subprocess.run(walkover() + ["demo", "--out", demo], capture_output=True, text=True)
    out["demo_exit"] = r.returncode
    out["demo_gaits"] = {os.path.basename(p): json.load(open(p)) for p in sorted(glob.glob(f"{demo}/demo-*.json"))}
    results = {}
    for p in sorted(glob.glob(f"{demo}/demo-*.mcap")):
        with open(p, "rb") as fh:
            meta = {m.name: m.metadata for m in make_reader(fh).iter_metadata()}
        results[os.path.basename(p)] = {k: _value(v) for k, v in meta.get("result", {}).items()}
    out["demo_results"] = results
    with open(os.path.join(folder, "snapshot.json"), "w") as fh:
        json.dump(out, fh)
    print(f"wrote {folder}/snapshot.json (demo exit {r.returncode})", file=sys.stderr)


def _walk(a, b, path, worst, missing):
    if isinstance(a, dict) and isinstance(b, dict):
        for k in set(a) | set(b):
            if k in SKIP:
                continue
            if k not in a or k not in b:
                missing.append(f"{path}/{k}")
                continue
            _walk(a[k], b[k], f"{path}/{k}", worst, missing)
    elif isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            missing.append(f"{path} (length {len(a)} vs {len(b)})")
            return
        for i, (x, y) in enumerate(zip(a, b)):
            _walk(x, y, f"{path}[{i}]", worst, missing)
    elif isinstance(a, (int, float)) and isinstance(b, (int, float)) and not isinstance(a, bool):
        if math.isnan(a) and math.isnan(b):
            return
        # relative above 1, absolute below: a round-off-level value (a 5e-16 residual) has no relative error
        err = abs(a - b) / max(abs(a), abs(b), 1.0) if a != b else 0.0
        worst.append((err, path, a, b))
    elif a != b:
        missing.append(f"{path}: {a!r} vs {b!r}")


def compare(a_dir: str, b_dir: str) -> int:
    a = json.load(open(os.path.join(a_dir, "snapshot.json")))
    b = json.load(open(os.path.join(b_dir, "snapshot.json")))
    worst, missing = [], []
    _walk(a, b, "", worst, missing)
    worst.sort(reverse=True)
    print(f"{len(worst)} numbers compared; largest relative difference {worst[0][0]:.3g} at {worst[0][1]}")
    for err, path, x, y in worst[:5]:
        print(f"  {err:.3g}  {path}: {x!r} vs {y!r}")
    for m in missing[:20]:
        print(f"  differs: {m}")
    ok = worst[0][0] <= 1e-9 and not missing
    print("agree to 1e-9" if ok else "DISAGREE")
    return 0 if ok else 1


if __name__ == "__main__":
    if len(sys.argv) == 3 and sys.argv[1] == "record":
        record(sys.argv[2])
    elif len(sys.argv) == 4 and sys.argv[1] == "compare":
        sys.exit(compare(sys.argv[2], sys.argv[3]))
    else:
        sys.exit(__doc__)
