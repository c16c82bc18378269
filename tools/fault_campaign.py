"""Run the fault corpus of tests/test_guard_rails.py against the real command line, one process per case.

Counts what a campaign reports: clear errors (the expected exit code and message), tracebacks,
wrong exit codes, hangs (no answer within --timeout s) and damaged files (any corpus file changed).

    python tools/fault_campaign.py [--timeout 60] [--json]
"""
from __future__ import annotations

import argparse
import contextlib
import importlib.util
import json
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _corpus_module():
    spec = importlib.util.spec_from_file_location("guard_rails", ROOT / "tests" / "test_guard_rails.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _case(folder: Path, argv, expect_code: int, match, timeout: float, digest) -> str:
    before = digest(folder)
    try:
        r = subprocess.run([sys.executable, "-m", "walkover", *argv], cwd=folder, capture_output=True, text=True,
                           timeout=timeout)
    except subprocess.TimeoutExpired:
        return "hang"
    if "Traceback" in r.stderr:
        return "traceback"
    if digest(folder) != before:
        return "damaged"
    if r.returncode != expect_code:
        return "wrong exit code"
    if match and match not in r.stderr + r.stdout:
        return "unclear message"
    return "clear"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--timeout", type=float, default=60.0)
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    from walkover import Params, synthesize, synthesize_pin_free

    mod = _corpus_module()
    tally: dict[str, dict[str, int]] = {}
    failures = []
    with tempfile.TemporaryDirectory() as tmp:
        corpus = Path(tmp) / "corpus"
        corpus.mkdir()
        with contextlib.redirect_stdout(sys.stderr):  # the corpus's own short run prints its report
            mod.build_corpus(corpus, synthesize(Params(), 45.0, "J1"))
        cases = [("refused (exit 2)", argv, 2, match) for argv, match in mod.REFUSED + mod.UNWRITABLE]
        claims = Path(tmp) / "claims"
        claims.mkdir()
        honest = json.loads(json.dumps(synthesize_pin_free(Params()).to_dict()))
        for n, (key, new) in enumerate(mod.CLAIMS):
            (claims / f"t{n}.json").write_text(json.dumps(mod.tampered(honest, key, new)))
        total = len(cases) + len(mod.CLAIMS)
        for k, (group, argv, code, match) in enumerate(cases, 1):
            out = _case(corpus, argv, code, match, a.timeout, mod._digest)
            tally.setdefault(group, {}).setdefault(out, 0)
            tally[group][out] += 1
            if out != "clear":
                failures.append((argv, out))
            print(f"[{k}/{total}] {out:16s} walkover {' '.join(argv)}", file=sys.stderr, flush=True)
        for n, (key, _) in enumerate(mod.CLAIMS):
            argv = ["check", f"t{n}.json"]
            out = _case(claims, argv, 1, "FAIL", a.timeout, mod._digest)
            tally.setdefault("tampered claim (exit 1)", {}).setdefault(out, 0)
            tally["tampered claim (exit 1)"][out] += 1
            if out != "clear":
                failures.append((argv + [str(key)], out))
            print(f"[{len(cases) + n + 1}/{total}] {out:16s} check with {key} tampered", file=sys.stderr, flush=True)
    kinds = ["clear", "unclear message", "traceback", "wrong exit code", "hang", "damaged"]
    print(f"{'group':26s} " + " ".join(f"{k:>15s}" for k in kinds))
    for group, counts in tally.items():
        print(f"{group:26s} " + " ".join(f"{counts.get(k, 0):15d}" for k in kinds))
    sums = {k: sum(c.get(k, 0) for c in tally.values()) for k in kinds}
    print(f"{'all ' + str(total) + ' cases':26s} " + " ".join(f"{sums[k]:15d}" for k in kinds))
    for argv, out in failures:
        print(f"  {out}: walkover {' '.join(argv)}")
    if a.json:
        print(json.dumps({"cases": total, **sums, "failures": [[" ".join(v), o] for v, o in failures]}))
    return 0 if not failures else 1


if __name__ == "__main__":
    sys.exit(main())
