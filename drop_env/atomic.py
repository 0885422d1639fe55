"""Atomic file writes: a reader of the path sees the old file or the whole new one, never a part.

Every writer goes to a temporary file of its own in the destination's folder (a hidden
name ``.NAME.<pid>.<random>.tmp``, created exclusively, so concurrent writers of one path
never share it), flushed and ``fsync``-ed, then renamed over the destination with
``os.replace`` (atomic within one file system), and the folder is ``fsync``-ed so that the
rename itself survives a power cut. When the write fails (a full disk, an exception in the
writer, Ctrl-C) the temporary file is removed, the destination is left as it was, and the
error propagates unchanged. Of concurrent writers of one path the last rename wins; each
reader gets one writer's whole file.

- :func:`write_bytes` and :func:`write_text` write a value;
- :func:`write_npz` writes a dict of arrays as ``np.savez`` does;
- :func:`write_atomic` hands the open temporary file to a callback, for any other format
  (``write_atomic(path, lambda fh: csv.writer(fh).writerows(rows), text=True, newline="")``);
- :func:`fsync_dir` syncs a folder, for callers that rename something themselves (a folder).

A temporary file is left behind only if the process is killed outright (SIGKILL, power
loss) while writing; its hidden name ends in ``.tmp`` and nothing reads it.
"""
from __future__ import annotations

import os
import secrets
from pathlib import Path
from typing import Callable


def fsync_dir(folder) -> None:
    """Flush ``folder``'s entries (a file created or renamed in it) to disk. A no-op where
    folders cannot be opened (Windows)."""
    if os.name != "posix":
        return
    fd = os.open(folder, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _open_temp(path: Path) -> tuple[int, Path]:
    """A new file of this process's own next to ``path``, created exclusively with the
    permissions an ordinary new file gets (0666 less the umask)."""
    while True:
        tmp = path.with_name(f".{path.name}.{os.getpid()}.{secrets.token_hex(6)}.tmp")
        try:
            return os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_BINARY", 0), 0o666), tmp
        except FileExistsError:  # another writer drew the same name: draw again
            continue


def write_atomic(path, write: Callable, *, text: bool = False, encoding: str = "utf-8",
                 newline: str | None = None) -> Path:
    """Replace ``path`` atomically by what ``write(fh)`` writes to an open file (binary, or
    text in ``encoding`` with ``newline`` as :func:`open` takes it when ``text``); returns
    ``path``. The folder must exist."""
    path = Path(path)
    fd, tmp = _open_temp(path)
    try:
        with (open(fd, "w", encoding=encoding, newline=newline) if text else open(fd, "wb")) as fh:
            write(fh)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    fsync_dir(path.parent)
    return path


def write_bytes(path, data: bytes) -> Path:
    """Replace ``path`` atomically by ``data``."""
    return write_atomic(path, lambda fh: fh.write(data))


def write_text(path, text: str, *, encoding: str = "utf-8", newline: str | None = None) -> Path:
    """Replace ``path`` atomically by ``text``."""
    return write_atomic(path, lambda fh: fh.write(text), text=True, encoding=encoding, newline=newline)


def write_npz(path, arrays: dict) -> Path:
    """Replace ``path`` atomically by an uncompressed ``.npz`` of ``arrays`` (``np.savez``;
    the name is used as given, no ``.npz`` is appended)."""
    import numpy as np

    return write_atomic(path, lambda fh: np.savez(fh, **arrays))
