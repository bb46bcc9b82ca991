"""Durable file writes: the one way cadforge writes a file in place.

Every writer goes through :func:`atomic_write` (or its shorthands): the data goes to a temporary
name in the destination's own folder, the file is flushed and fsynced, renamed onto the
destination with ``os.replace`` and then the folder is fsynced, so after a crash the path holds
either the old bytes or the new ones, never a torn file, and a completed write survives power
loss. The file is created with ``open()``, so its mode follows the process umask (not the 0600
of ``tempfile.mkstemp``). The temporary name carries the pid, the thread and a counter, so
concurrent writers of one path (threads or processes) never share a temporary file.
"""

from __future__ import annotations

import contextlib
import itertools
import json
import os
import re
import threading
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any

__all__ = ["atomic_write", "clean_text", "fsync_path", "temp_name", "write_bytes", "write_json", "write_text"]

_COUNTER = itertools.count()
_SURROGATES = re.compile("[\ud800-\udfff]")


def clean_text(text: str) -> str:
    """``text`` with every lone surrogate (which UTF-8 cannot encode) replaced by U+FFFD."""
    return _SURROGATES.sub("\ufffd", text)


def fsync_path(path: str | os.PathLike) -> None:
    """fsync one file or folder by path."""
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def temp_name(path: str | os.PathLike) -> Path:
    """A temporary name beside ``path``, unique to this process, thread and call."""
    path = Path(path)
    return path.with_name(f".{path.name}.tmp-{os.getpid()}-{threading.get_ident() % 100000}-{next(_COUNTER)}")


@contextlib.contextmanager
def atomic_write(path: str | os.PathLike, mode: str = "w", *, fsync: bool = True) -> Iterator[IO[Any]]:
    """Open a temporary file beside ``path``; on success fsync it, rename it onto ``path`` and
    fsync the folder. On any exception the temporary file is removed and ``path`` is untouched.

    Text modes write UTF-8 with ``\\n`` line endings. ``fsync=False`` keeps the atomic rename but
    skips both fsyncs (for files inside a staging folder that is fsynced as a whole later).
    """
    if mode not in ("w", "wb"):
        raise ValueError(f"atomic_write mode must be 'w' or 'wb', got {mode!r}")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = temp_name(path)
    kwargs: dict[str, Any] = {"encoding": "utf-8", "newline": "\n"} if mode == "w" else {}
    try:
        with open(tmp, "x" + mode[1:], **kwargs) as fh:
            yield fh
            fh.flush()
            if fsync:
                os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise
    if fsync:
        fsync_path(path.parent)


def write_bytes(path: str | os.PathLike, data: bytes, *, fsync: bool = True) -> None:
    """Write ``data`` to ``path`` durably (see :func:`atomic_write`)."""
    with atomic_write(path, "wb", fsync=fsync) as fh:
        fh.write(data)


def write_text(path: str | os.PathLike, text: str, *, fsync: bool = True) -> None:
    """Write ``text`` as UTF-8 to ``path`` durably; lone surrogates become U+FFFD."""
    write_bytes(path, clean_text(text).encode("utf-8"), fsync=fsync)


def write_json(path: str | os.PathLike, obj: Any, *, indent: int | None = 2, sort_keys: bool = False,
               fsync: bool = True) -> None:
    """Write ``obj`` as JSON (UTF-8, trailing newline, NaN refused) to ``path`` durably."""
    text = json.dumps(obj, indent=indent, sort_keys=sort_keys, ensure_ascii=False, allow_nan=False) + "\n"
    write_text(path, text, fsync=fsync)
