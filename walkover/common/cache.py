"""The one folder where walkover keeps what it builds once and reuses: NLPs and the C compiled from them, and the
controller's native libraries. WALKOVER_CACHE_DIR names it (default $XDG_CACHE_HOME/walkover, else
~/.cache/walkover); WALKOVER_CACHE_DIR=off keeps nothing between runs."""
from __future__ import annotations

import contextlib
import os
from pathlib import Path

OFF = ("", "off", "0", "no")


def cache_dir() -> Path | None:
    """Where built things are kept, or None when caching is off."""
    env = os.environ.get("WALKOVER_CACHE_DIR")
    if env is not None:
        return None if env.strip().lower() in OFF else Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "walkover"


def mark_used(path) -> None:
    """Set a kept file's modification time to now: `walkover cache clear --unused-for` keeps what was used lately,
    and a file is written once but read by every run."""
    with contextlib.suppress(OSError):
        os.utime(path)
