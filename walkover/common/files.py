"""Atomic file output: a write that fails or is interrupted leaves the old file (or none), never half a file."""
from __future__ import annotations

import contextlib
import os
import stat
import tempfile


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


@contextlib.contextmanager
def atomic_output(path: str | os.PathLike, suffix: str = ".part"):
    """Yield a temporary path beside `path`; on success it replaces `path`, on any error it is removed."""
    path = os.fspath(path)
    folder = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(dir=folder, prefix="." + os.path.basename(path) + ".", suffix=suffix)
    os.fchmod(fd, 0o666 & ~_umask())  # mkstemp makes 0600; an output should honour the umask like open() does
    os.close(fd)
    try:
        yield tmp
        os.replace(tmp, path)
    finally:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)


def regular_file(path, error=OSError, max_bytes: int | None = None) -> None:
    """`path` names a readable regular file (not a folder, pipe or device), at most max_bytes long; else `error`."""
    try:
        st = os.stat(path)
    except FileNotFoundError:
        raise error(f"{path}: no such file") from None
    except OSError as e:
        raise error(f"{path}: cannot read it ({e.strerror})") from None
    if stat.S_ISDIR(st.st_mode):
        raise error(f"{path}: is a folder, not a file")
    if not stat.S_ISREG(st.st_mode):
        raise error(f"{path}: is not a regular file (a pipe, device or socket); give a file")
    if max_bytes is not None and st.st_size > max_bytes:
        raise error(f"{path}: is {st.st_size / 1e6:.1f} MB, more than the {max_bytes / 1e6:.0f} MB this reader accepts")
    if not os.access(path, os.R_OK):
        raise error(f"{path}: cannot read it (permission denied)")


def write_atomic(path: str | os.PathLike, data: str | bytes) -> None:
    """Write text or bytes to `path` atomically."""
    with atomic_output(path) as tmp, open(tmp, "wb" if isinstance(data, bytes) else "w") as fh:
        fh.write(data)
