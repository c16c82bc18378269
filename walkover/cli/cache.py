"""`walkover cache`: the disk cache of built NLPs; `build` compiles synth's NLPs to C once, so that later
runs load IPOPT's derivatives in milliseconds instead of deriving them for a second or more."""
from __future__ import annotations

import re
import time
from pathlib import Path

from walkover.cli.common import EXIT_OK, EXIT_SOLVER, UsageError, emit_json, progress
from walkover.common.values import integer, real
from walkover.synthesis import DEFAULT_DEGREE, DEFAULT_NODES, MAX_NODES, MIN_NODES, SCHEME

CACHEABLE = ("legendre", "radau", "spline")  # a Bezier design's NLP is small: it builds in a fraction of a second
NATIVE = re.compile(r"[A-Za-z0-9_]+-[0-9a-f]{16}\.so")  # common.compiled.build_library's names (an NLP's has 32)


def _folder() -> Path:
    from walkover.synthesis import nlp_cache

    folder = nlp_cache.cache_dir()
    if folder is None:
        raise UsageError("the NLP cache is off (WALKOVER_CACHE_DIR=off): set WALKOVER_CACHE_DIR to a folder, or unset "
                         "it for ~/.cache/walkover")
    return folder


def _need_compiler() -> None:
    from walkover.synthesis import nlp_cache

    if nlp_cache.compiler() is None:
        raise UsageError("no C compiler (cc or gcc) on PATH: install one (e.g. apt-get install gcc) to compile the "
                         "NLPs; synth works without, deriving IPOPT's derivatives in each run")


def cmd_cache_build(a) -> int:
    folder = _folder()
    if a.jobs is not None:
        integer("--jobs (compilers at a time)", a.jobs, low=1, high=64)
    if a.robot != "acrobot":
        return _build_biped(a, folder)
    nodes = DEFAULT_NODES[a.transcription] if a.nodes is None else integer("--nodes", a.nodes, low=MIN_NODES,
                                                                                high=MAX_NODES)
    _need_compiler()
    from walkover.synthesis.problem import compile_structures, structures

    wanted = structures(a.relabel, "fixed" if a.fixed_tangent else "auto", nodes, DEFAULT_DEGREE[a.transcription],
                        a.transcription, "J1", True)
    progress(f"building and compiling {len(wanted)} NLP(s) of synth ({nodes} {a.transcription} "
             f"{'intervals' if a.transcription != 'spline' else 'spans'}, {a.relabel} relabelling, "
             f"{'fixed' if a.fixed_tangent else 'free'} tangent; plain and budgeted) into {folder} ...")
    report = compile_structures(wanted, progress, a.jobs)
    return _report(a, folder, report, lambda row: "budgeted" if row["structure"]["grf"] else "plain")


def _build_biped(a, folder) -> int:
    """A biped's NLP as `synth --robot R` solves it by default (its collocation, no torque budget)."""
    from walkover.synthesis import nlp_cache

    if a.transcription != SCHEME or a.fixed_tangent or a.relabel != "physical":
        raise UsageError("--transcription, --fixed-tangent and --relabel are the acrobot's; a biped's NLP is its own "
                         "collocation (give --nodes for another interval count)")
    from walkover.synthesis.biped import NODES, biped_nlp

    nodes = NODES if a.nodes is None else integer("--nodes (collocation intervals)", a.nodes, low=8, high=120)
    _need_compiler()
    progress(f"building and compiling {a.robot}'s NLP ({nodes} collocation intervals, no torque budget) into "
             f"{folder} ...")
    report = nlp_cache.compile_libraries([biped_nlp(a.robot, nodes)], progress, a.jobs)
    return _report(a, folder, report, lambda row: a.robot)


def _report(a, folder, report, kind) -> int:
    for row in report:
        extra = f" in {row['seconds']:.1f} s" if row["status"] == "compiled" else ""
        print(f"  {kind(row):9s} {row['status']}{extra}: {row['library']}")
        if row["status"] == "failed":
            print(f"    the compiler said: {row['error']}")
    if a.json:
        emit_json({"folder": str(folder), "libraries": report})
    return EXIT_SOLVER if any(r["status"] == "failed" for r in report) else EXIT_OK


def _kept(folder: Path) -> list[tuple[Path, ...]]:
    """What walkover keeps in the folder, as the groups `clear` removes together: each NLP entry with its compiled
    library (or a library whose entry is gone), each energy-envelope bound, each native library (the controllers,
    the grids). Other files are not walkover's and are left alone."""
    if not folder.is_dir():
        return []
    entries = sorted(folder.glob("nlp-*.casadi"))
    groups = [(e, e.with_suffix(".so")) for e in entries]
    paired = {e.with_suffix(".so") for e in entries}
    groups += [(f,) for f in sorted(folder.glob("nlp-*.so")) if f not in paired]
    groups += [(f,) for f in sorted(folder.glob("envelope-*.json"))]
    groups += [(f,) for f in sorted(folder.glob("*-*.so")) if NATIVE.fullmatch(f.name)]
    return groups


def cmd_cache_show(a) -> int:
    folder = _folder()
    entries = sorted(folder.glob("nlp-*.casadi")) if folder.is_dir() else []
    rows = [{"entry": str(e), "bytes": e.stat().st_size, "compiled": e.with_suffix(".so").is_file()} for e in entries]
    other = [g[0] for g in _kept(folder) if not g[0].name.startswith("nlp-")]
    envelopes = [f for f in other if f.suffix == ".json"]
    other_bytes = sum(f.stat().st_size for f in other)
    print(f"{folder}: {len(rows)} built NLP(s), {sum(r['compiled'] for r in rows)} compiled, "
          f"{sum(r['bytes'] for r in rows) / 1e6:.1f} MB of expression graphs; {len(envelopes)} energy-envelope "
          f"bound(s) and {len(other) - len(envelopes)} native library(ies), {other_bytes / 1e6:.1f} MB")
    for r in rows:
        print(f"  {Path(r['entry']).name}  {r['bytes'] / 1e6:7.1f} MB  {'compiled' if r['compiled'] else ''}")
    if a.json:
        emit_json({"folder": str(folder), "entries": rows, "envelope_bounds": len(envelopes),
                   "native_libraries": [str(f) for f in other if f.suffix == ".so"]})
    return EXIT_OK


def cmd_cache_clear(a) -> int:
    folder = _folder()
    days = None if a.unused_for is None else real("--unused-for", a.unused_for, low=0.0, strict=False)
    groups = _kept(folder)
    if days is not None:  # each run that loads a file marks it used (common.cache.mark_used); a group goes by its first
        cutoff = time.time() - days * 86400.0
        groups = [g for g in groups if g[0].stat().st_mtime < cutoff]
    gone = [f for g in groups for f in g if f.is_file()]
    for f in gone:
        f.unlink(missing_ok=True)
    kept = "" if days is None else f", those unused for {days:g} days; the rest are kept"
    print(f"removed {len(gone)} file(s) from {folder}{kept}; what they held is built afresh when next needed")
    if a.json:
        emit_json({"folder": str(folder), "removed": [str(f) for f in gone]})
    return EXIT_OK


def add_parser(sub) -> None:
    c = sub.add_parser("cache", help="the disk cache of built NLPs: show it, compile synth's NLPs to C, clear it",
                       description="Built NLPs are kept in WALKOVER_CACHE_DIR (default ~/.cache/walkover). `build` "
                                   "compiles synth's two NLPs (plain and budgeted) to C once, about half a minute "
                                   "with gcc; synth then starts its solves in milliseconds instead of a second.")
    cs = c.add_subparsers(dest="cache_command", required=True, metavar="ACTION")
    b = cs.add_parser("build", help="build and compile synth's NLPs (default: its default options)")
    b.add_argument("--robot", choices=("acrobot", "threelink", "rabbit"), default="acrobot",
                   help="whose NLP: the acrobot's two (default), or a biped's, as `synth --robot R` solves it "
                        "(about 25 s for threelink, 100 s for rabbit)")
    b.add_argument("--transcription", choices=CACHEABLE, default=SCHEME,
                   help=f"the transcription synth will use (default {SCHEME})")
    b.add_argument("--nodes", type=int, default=None,
                   help="collocation intervals or B-spline spans (default: the transcription's, as synth)")
    b.add_argument("--relabel", choices=("physical", "paper"), default="physical",
                   help="the leg relabelling synth will use (default physical)")
    b.add_argument("--fixed-tangent", action="store_true", help="for synth with a given --tangent (default: auto)")
    b.add_argument("--jobs", type=int, default=None, help="compilers at a time (default: one per core)")
    b.add_argument("--json", action="store_true", help="print what was compiled as JSON on the last line")
    b.set_defaults(func=cmd_cache_build)
    s = cs.add_parser("show", help="list the built NLPs and which are compiled, and count the rest")
    s.add_argument("--json", action="store_true", help="print the list as JSON on the last line")
    s.set_defaults(func=cmd_cache_show)
    k = cs.add_parser("clear", help="remove what walkover keeps there: the built NLPs with their compiled libraries, "
                                    "the energy-envelope bounds and the native libraries (all built again when needed)")
    k.add_argument("--unused-for", type=float, default=None, metavar="DAYS",
                   help="only what no run has loaded for DAYS days (each code version builds its own, so they pile "
                        "up; default: all)")
    k.add_argument("--json", action="store_true", help="print what was removed as JSON on the last line")
    k.set_defaults(func=cmd_cache_clear)
