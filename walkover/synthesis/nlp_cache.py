"""Built NLPs kept on disk between runs, keyed by the problem's structure and the code that derives it.

Building a transcription (expressions, common subexpressions, IPOPT's derivatives) costs about a
second; loading the built expression graph costs a few hundredths. The key hashes the problem's
structural arguments, the transcription, CasADi's version and the source of the theory and
synthesis layers, so a change to any equation builds afresh. A cache entry that cannot be read is
rebuilt; a cache folder that cannot be written is skipped. WALKOVER_CACHE_DIR names the folder
(default: $XDG_CACHE_HOME/walkover or ~/.cache/walkover); WALKOVER_CACHE_DIR=off turns it off.
"""
from __future__ import annotations

import contextlib
import functools
import hashlib
import os
from pathlib import Path

import casadi as ca

from walkover.common.files import atomic_output

FORMAT = 1  # bump when the layout of a saved entry changes


def cache_dir() -> Path | None:
    """Where built NLPs are kept, or None when caching is off."""
    env = os.environ.get("WALKOVER_CACHE_DIR")
    if env is not None:
        return None if env.strip().lower() in ("", "off", "0", "no") else Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "walkover"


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


def entry_path(key: tuple) -> Path | None:
    folder = cache_dir()
    if folder is None:
        return None
    text = repr((FORMAT, key, ca.__version__, _source_digest()))
    return folder / f"nlp-{hashlib.sha256(text.encode()).hexdigest()[:32]}.casadi"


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


def build(ocp, method, key: tuple):
    """`ocp.method(method)`, restored from the cache when this structure was built before."""
    path = entry_path((key, repr(method)))
    objects = load(path)
    if objects is not None:
        try:
            return method.restore(ocp, objects)
        except Exception:  # an entry of another layout: rebuild it
            pass
    nlp = ocp.method(method)
    save(path, nlp.to_objects())
    return nlp
