"""Outputs checked before any work starts: writable, distinct from every input and from each other,
and never replacing a file of another kind unless forced.

Commands call `plan_outputs` first, so a bad path costs no solve or run and touches nothing.
"""
from __future__ import annotations

import os
import stat
from dataclasses import dataclass

from walkover.common.values import BadValue

# the first bytes of each kind of file walkover writes, and a marker (or one of several) in its head; a file
# that starts otherwise is "foreign"
SIGNATURES = {
    "gait": (b"{", (b"walkover.gait/1", b"walkover.biped-gait/1")),  # a JSON object whose first key is the schema
    "mcap": (b"\x89MCAP0\r\n", None),
    "rrd": (b"RRF2", None),
    "mp4": (b"", b"ftyp"),  # an ISO media file: a box of type 'ftyp' comes first
    "layout": (b"{", b"configById"),  # a Foxglove layout
}
KIND_NAMES = {"gait": "gait file", "mcap": "MCAP recording", "rrd": "rerun recording", "mp4": "video",
              "layout": "Foxglove layout"}


class OutputError(BadValue):
    """An output that must not be written (the message says why and what to do)."""


@dataclass(frozen=True)
class Output:
    """One file a command will write: the option that names it, its path and its kind (a SIGNATURES key)."""

    option: str
    path: str
    kind: str


def _identity(path: str):
    """(device, inode) of an existing file, following symlinks; None if it does not exist."""
    try:
        st = os.stat(path)
    except OSError:
        return None
    return st.st_dev, st.st_ino


def _same(a: str, b: str) -> bool:
    """Whether two paths name one file: through symlinks (realpath) or hard links (inode)."""
    if os.path.realpath(a) == os.path.realpath(b):
        return True
    ia, ib = _identity(a), _identity(b)
    return ia is not None and ia == ib


same_file = _same


def _is_kind(path: str, kind: str) -> bool:
    magic, marker = SIGNATURES[kind]
    try:
        with open(path, "rb") as fh:
            head = fh.read(4096)
    except OSError:
        return False
    markers = (marker,) if isinstance(marker, bytes) else (marker or ())
    return head.lstrip().startswith(magic) and (not markers or any(m in head for m in markers))


def _writable_place(out: Output) -> None:
    """The folder exists, is a folder, and takes new files; the path itself is a replaceable regular file."""
    p = out.path
    if not p or not p.strip():
        raise OutputError(f"{out.option}: the path is empty; give a file name")
    if p.endswith(os.sep) or os.path.isdir(p):
        raise OutputError(f"{out.option} {p}: is a folder; give a file name inside it")
    folder = os.path.dirname(os.path.abspath(p))
    if not os.path.exists(folder):
        raise OutputError(f"{out.option} {p}: the folder {folder} does not exist; create it first")
    if not os.path.isdir(folder):
        raise OutputError(f"{out.option} {p}: {folder} is a file, not a folder")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise OutputError(f"{out.option} {p}: cannot create files in {folder} (permission denied)")
    if os.path.lexists(p):
        try:
            st = os.stat(p)
        except OSError as e:
            raise OutputError(f"{out.option} {p}: cannot use it ({e.strerror})") from None
        if not stat.S_ISREG(st.st_mode):
            raise OutputError(f"{out.option} {p}: is not a regular file (a pipe, device or socket); choose a file name")
        if not os.access(p, os.W_OK):
            raise OutputError(f"{out.option} {p}: the existing file is read-only or immutable; remove it or choose "
                              "another name")


def plan_outputs(outputs, inputs=(), force: bool = False) -> list[str]:
    """Check every output before work starts; returns notes such as 'replacing an earlier recording'.

    `outputs` are Output values (None entries are skipped), `inputs` paths the command reads. Refused:
    an unusable place, an output that is an input or another output (symlinks and hard links included),
    and, unless `force`, an existing file that is not of the output's own kind.
    """
    outs = [o for o in outputs if o is not None]
    notes = []
    for o in outs:
        _writable_place(o)
        for i in inputs:
            if i and _same(o.path, i):
                raise OutputError(f"{o.option} {o.path}: is the input {i}; writing it would destroy the input. "
                                  "Choose another output name")
    for n, a in enumerate(outs):
        for b in outs[n + 1:]:
            if _same(a.path, b.path):
                raise OutputError(f"{a.option} and {b.option} both name {a.path}; one would overwrite the other. "
                                  "Give them different names")
    for o in outs:
        if os.path.exists(o.path):
            what = KIND_NAMES[o.kind]
            if _is_kind(o.path, o.kind):
                notes.append(f"replacing the earlier {what} {o.path}")
            elif force:
                notes.append(f"replacing {o.path} (not a {what}; --force given)")
            else:
                raise OutputError(f"{o.option} {o.path}: exists and is not a {what}; refusing to overwrite it. "
                                  "Choose another name, or pass --force to replace it")
    return notes


def usable_folder(option: str, path: str) -> None:
    """A folder that exists or can be made: not a file, not under a file, writable."""
    if not path or not path.strip():
        raise OutputError(f"{option}: the path is empty; give a folder")
    p = os.path.abspath(path)
    while not os.path.exists(p):
        p = os.path.dirname(p)
    if not os.path.isdir(p):
        raise OutputError(f"{option} {path}: {p} is a file, not a folder")
    if not os.access(p, os.W_OK | os.X_OK):
        raise OutputError(f"{option} {path}: cannot create files in {p} (permission denied)")
