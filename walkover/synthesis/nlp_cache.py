"""Built NLPs kept on disk between runs, keyed by the problem's structure and the code that derives it.

Building a transcription (expressions, common subexpressions, IPOPT's derivatives) costs about a
second; loading the built expression graph costs a few hundredths. The key hashes the problem's
structural arguments, the transcription, CasADi's version and the source of the theory and
synthesis layers, so a change to any equation builds afresh. A cache entry that cannot be read is
rebuilt; a cache folder that cannot be written is skipped. The folder is `common.cache.cache_dir`
(WALKOVER_CACHE_DIR; off turns it off).
Most of a restored NLP's second is CasADi deriving IPOPT's derivatives; `compile_libraries` compiles the
NLP and those derivatives to C beside its entry once (`walkover cache build`), and later builds load them.
Small derived values (the energy envelope's bound per aperture) are kept the same way as JSON.
"""
from __future__ import annotations

import contextlib
import functools
import hashlib
import json
import os
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

import casadi as ca

from walkover.common import cache
from walkover.common.cache import cache_dir
from walkover.common.files import atomic_output, write_atomic

FORMAT = 1  # bump when the layout of a saved entry changes


@functools.cache
def _source_digest() -> str:
    """The theory and synthesis layers' source: the NLP is a function of it."""
    h = hashlib.sha256()
    root = Path(__file__).resolve().parent.parent
    for layer in ("theory", "synthesis"):
        for f in sorted((root / layer).glob("*.py")):
            h.update(f.name.encode())
            h.update(f.read_bytes())
    return h.hexdigest()


def entry_path(key: tuple, kind: str = "nlp", suffix: str = ".casadi") -> Path | None:
    """Where what `key` names is kept (None with the cache off); the source digest is in the name, so an edit of
    the theory or synthesis layers never reads an old entry."""
    folder = cache_dir()
    if folder is None:
        return None
    text = repr((FORMAT, key, ca.__version__, _source_digest()))
    return folder / f"{kind}-{hashlib.sha256(text.encode()).hexdigest()[:32]}{suffix}"


def load_json(path: Path | None):
    """The JSON value saved at `path`, or None if there is none or it cannot be read."""
    if path is None or not path.is_file():
        return None
    try:
        value = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    cache.mark_used(path)
    return value


def save_json(path: Path | None, value) -> None:
    """Save a JSON value at `path`, atomically; skip on failure."""
    if path is None:
        return
    with contextlib.suppress(OSError):
        path.parent.mkdir(parents=True, exist_ok=True)
        write_atomic(path, json.dumps(value))


def load(path: Path | None) -> list | None:
    """The objects saved at `path` in order, or None if there is none or it cannot be read."""
    if path is None or not path.is_file():
        return None
    try:
        reader = ca.FileDeserializer(str(path))
        count = int(reader.unpack())
        return [reader.unpack() for _ in range(count)]
    except Exception:  # a truncated or foreign file is a miss: the caller rebuilds and replaces it
        return None


def save(path: Path | None, objects: list) -> None:
    """Save CasADi-serializable objects (Functions, DMs, strings, ints) at `path`, atomically; skip on failure."""
    if path is None:
        return
    with contextlib.suppress(OSError):
        path.parent.mkdir(parents=True, exist_ok=True)
        with atomic_output(path) as tmp:
            writer = ca.FileSerializer(tmp)
            writer.pack(len(objects))
            for obj in objects:
                writer.pack(obj)
            del writer  # closes the file


def mark_used(entry: Path) -> None:
    """Mark the entry and its library used (common.cache.mark_used)."""
    for f in (entry, library_path(entry)):
        cache.mark_used(f)


def library_path(entry: Path | None) -> Path | None:
    """Where the compiled library of the NLP saved at `entry` is kept."""
    return None if entry is None else entry.with_suffix(".so")


def build(ocp, method, key: tuple):
    """`ocp.method(method)`, restored from the cache when this structure was built before (with its compiled
    library where there is one); the result's `cache_entry` says where it is kept."""
    path = entry_path((key, repr(method)))
    objects = load(path)
    nlp = None
    if objects is not None:
        library = library_path(path)
        for lib in ([str(library)] if library.is_file() else []) + [None]:
            try:
                nlp = method.restore(ocp, objects, lib)
                break
            except Exception:  # a library that does not load, or an entry of another layout: without it, or rebuilt
                continue
        if nlp is not None:
            mark_used(path)
    if nlp is None:
        nlp = ocp.method(method)
        save(path, nlp.to_objects())
    nlp.cache_entry = path
    return nlp


# The derivative code is one long straight line: -O1 makes IPOPT's solves about 10 % faster (J1 at 45 deg 0.049-0.051 s
# against 0.055-0.056 s on a quiet hour, the budgeted synth at 45 deg 0.49-0.54 s against 0.56-0.61 s, one process,
# one-off scripts) but takes three times longer to compile
# (29 s against 11 s for the plain collocation's 5 MB of C, 95 s against 28 s for the budgeted one's 13 MB).
# Small libraries get -O1, large ones -O0: `cache build` compiles them side by side, so the wall time stays
# that of the largest at -O0
COMPILE_FLAGS = ("-shared", "-fPIC")
OPTIMIZED_BELOW = 8_000_000  # bytes of C


def optimization(c_bytes: int) -> str:
    """The optimization flag a library of this much C is compiled with."""
    return "-O1" if c_bytes < OPTIMIZED_BELOW else "-O0"


def compiler() -> str | None:
    """The C compiler libraries are built with, or None."""
    return shutil.which("cc") or shutil.which("gcc")


def compile_libraries(nlps: list, progress=None, jobs: int | None = None) -> list[dict]:
    """Compile each built NLP's functions (`compiled_functions`) to a shared library beside its cache entry,
    `jobs` compilers at a time; skip one already compiled. Returns per NLP its entry, library, and whether it
    was compiled or already there, with the seconds it took. The caller checks `compiler()` and the cache."""
    report, pending = [], []
    if any(nlp.cache_entry is None for nlp in nlps):
        raise ValueError("the NLP cache is off (WALKOVER_CACHE_DIR=off): there is nowhere to keep a compiled library")
    with tempfile.TemporaryDirectory() as tmp:
        for k, nlp in enumerate(nlps):
            library = library_path(nlp.cache_entry)
            row = {"entry": str(nlp.cache_entry), "library": str(library)}
            report.append(row)
            if library.is_file():
                row.update(status="already compiled", seconds=0.0)
                continue
            gen = ca.CodeGenerator(f"nlp{k}.c", {"with_header": False})
            for f in nlp.compiled_functions():
                gen.add(f)
            gen.generate(tmp + os.sep)
            src = os.path.join(tmp, f"nlp{k}.c")
            row["c_bytes"] = os.path.getsize(src)
            pending.append((row, src, os.path.join(tmp, f"nlp{k}.so")))
        running = []
        while pending or running:
            while pending and len(running) < (jobs or os.cpu_count() or 1):
                row, src, out = pending.pop(0)
                flags = (optimization(row["c_bytes"]), *COMPILE_FLAGS)
                if progress:
                    progress(f"  compiling {Path(row['library']).name} ({row['c_bytes'] / 1e6:.1f} MB of C, {flags[0]}) ...")
                proc = subprocess.Popen([compiler(), *flags, src, "-o", out, "-lm"],
                                        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
                running.append((row, out, proc, time.perf_counter()))
            row, out, proc, t0 = running.pop(0)
            _, err = proc.communicate()
            row["seconds"] = time.perf_counter() - t0
            if proc.returncode != 0:
                row.update(status="failed", error=err.decode(errors="replace").strip()[-400:])
                continue
            try:
                with atomic_output(Path(row["library"])) as dest:
                    shutil.copyfile(out, dest)
            except OSError as e:  # the cache folder cannot be written
                row.update(status="failed", error=f"cannot write {row['library']}: {e.strerror or e}")
                continue
            row["status"] = "compiled"
            if progress:
                progress(f"  compiled {Path(row['library']).name} in {row['seconds']:.1f} s")
    return report
