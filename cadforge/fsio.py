"""Durable file writes: the one way cadforge writes a file in place.

Every writer goes through :func:`atomic_write` (or its shorthands): the data goes to a temporary
name in the destination's own folder, the file is flushed and fsynced, renamed onto the
destination with ``os.replace`` and then the folder is fsynced, so after a crash the path holds
either the old bytes or the new ones, never a torn file, and a completed write survives power
loss. The file is created with ``open()``, so its mode follows the process umask (not the 0600
of ``tempfile.mkstemp``). The temporary name carries the pid, the thread and a counter, so
concurrent writers of one path (threads or processes) never share a temporary file.

Folders are committed the same way: a staging folder is fsynced as a whole (:func:`fsync_tree`)
and moved onto its destination by :func:`replace_folder`, which never removes the old folder
before the new one is in place (an atomic exchange where the kernel has ``renameat2``, else the
old folder is renamed aside first); :func:`recover_asides` settles what a crash between those
renames left. :func:`remove_stale_temps` removes the temporary files of writers that died.
"""

from __future__ import annotations

import contextlib
import ctypes
import errno
import hashlib
import itertools
import json
import os
import re
import shutil
import threading
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any

from cadforge.crashpoint import crash_point

StrPath = str | os.PathLike[str]
ReadablePath = StrPath | Any
"""A local path, or a path object with its own ``open`` (a UPath of an object store)."""
"""A path as the functions here take it."""

__all__ = ["atomic_write", "clean_text", "exchange_paths", "file_digest", "fsync_path", "fsync_tree", "make_dirs",
           "process_alive", "read_json", "recover_asides", "remove_stale_temps", "replace_folder", "sha256_file",
           "sha256_text", "temp_name", "write_bytes", "write_json", "write_text"]

_COUNTER = itertools.count()
_SURROGATES = re.compile("[\ud800-\udfff]")
_TEMP_RE = re.compile(r"^\.(?P<name>.+)\.tmp-(?P<pid>\d+)(?:-\d+-\d+)?$")
_ASIDE_RE = re.compile(r"^\.(?P<name>.+)\.aside-\d+-\d+$")


def clean_text(text: str) -> str:
    """``text`` with every lone surrogate (which UTF-8 cannot encode) replaced by U+FFFD."""
    return _SURROGATES.sub("\ufffd", text)


def fsync_path(path: StrPath) -> None:
    """fsync one file or folder by path."""
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def make_dirs(folder: StrPath, *, fsync: bool = True) -> Path:
    """``mkdir -p folder``; with ``fsync``, the parent of every folder it created is fsynced, so
    a durable write into a new folder does not vanish with its folder's directory entry."""
    folder = Path(folder)
    if folder.is_dir():
        return folder
    missing = []
    probe = folder
    while not probe.exists() and probe != probe.parent:
        missing.append(probe)
        probe = probe.parent
    folder.mkdir(parents=True, exist_ok=True)
    if fsync:
        for created in reversed(missing):
            fsync_path(created.parent)
    return folder


def fsync_tree(root: StrPath) -> None:
    """fsync every file and folder under ``root``, folders after their files (deepest first).

    The files are flushed concurrently (a few threads that end before this returns): on a
    journaling filesystem each fsync waits for a journal commit, and concurrent fsyncs share
    them, ~4x faster than one after another for a sample folder.
    """
    from concurrent.futures import ThreadPoolExecutor

    walk = list(os.walk(os.fspath(root)))
    files = [os.path.join(folder, name) for folder, _dirs, names in walk for name in names]
    if len(files) > 1:
        with ThreadPoolExecutor(max_workers=min(8, len(files))) as pool:
            list(pool.map(fsync_path, files))
    else:
        for name in files:
            fsync_path(name)
    for folder, _dirs, _names in reversed(walk):
        fsync_path(folder)


def temp_name(path: StrPath) -> Path:
    """A temporary name beside ``path``, unique to this process, thread and call."""
    path = Path(path)
    return path.with_name(f".{path.name}.tmp-{os.getpid()}-{threading.get_ident() % 100000}-{next(_COUNTER)}")


@contextlib.contextmanager
def atomic_write(path: StrPath, mode: str = "w", *, fsync: bool = True) -> Iterator[IO[Any]]:
    """Open a temporary file beside ``path``; on success fsync it, rename it onto ``path`` and
    fsync the folder. On any exception the temporary file is removed and ``path`` is untouched.

    Text modes write UTF-8 with ``\\n`` line endings. ``fsync=False`` keeps the atomic rename but
    skips both fsyncs (for files inside a staging folder that is fsynced as a whole later).
    """
    if mode not in ("w", "wb"):
        raise ValueError(f"atomic_write mode must be 'w' or 'wb', got {mode!r}")
    path = Path(path)
    make_dirs(path.parent, fsync=fsync)
    tmp = temp_name(path)
    kwargs: dict[str, Any] = {"encoding": "utf-8", "newline": "\n"} if mode == "w" else {}
    try:
        with open(tmp, "x" + mode[1:], **kwargs) as fh:
            yield fh
            fh.flush()
            if fsync:
                os.fsync(fh.fileno())
                crash_point("fsio.written")
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise
    if fsync:
        fsync_path(path.parent)


def write_bytes(path: StrPath, data: bytes, *, fsync: bool = True) -> None:
    """Write ``data`` to ``path`` durably (see :func:`atomic_write`)."""
    with atomic_write(path, "wb", fsync=fsync) as fh:
        fh.write(data)


def write_text(path: StrPath, text: str, *, fsync: bool = True) -> None:
    """Write ``text`` as UTF-8 to ``path`` durably; lone surrogates become U+FFFD."""
    write_bytes(path, clean_text(text).encode("utf-8"), fsync=fsync)


def write_json(path: StrPath, obj: Any, *, indent: int | None = 2, sort_keys: bool = False,
               fsync: bool = True) -> None:
    """Write ``obj`` as JSON (UTF-8, trailing newline, NaN refused) to ``path`` durably."""
    text = json.dumps(obj, indent=indent, sort_keys=sort_keys, ensure_ascii=False, allow_nan=False) + "\n"
    write_text(path, text, fsync=fsync)


# folders ------------------------------------------------------------------------------------------
_RENAME_EXCHANGE = 2
_AT_FDCWD = -100


def _renameat2() -> Any:
    try:
        fn = ctypes.CDLL(None, use_errno=True).renameat2
    except (OSError, AttributeError):
        return None
    fn.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
    fn.restype = ctypes.c_int
    return fn


def exchange_paths(a: StrPath, b: StrPath) -> bool:
    """Atomically swap two paths (Linux ``renameat2(RENAME_EXCHANGE)``); False where that is not supported."""
    fn = _renameat2()
    if fn is None:
        return False
    if fn(_AT_FDCWD, os.fsencode(os.fspath(a)), _AT_FDCWD, os.fsencode(os.fspath(b)), _RENAME_EXCHANGE) == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.EINVAL, errno.ENOSYS, errno.EXDEV, errno.ENOTSUP, errno.EOPNOTSUPP, errno.EPERM):
        return False
    raise OSError(err, os.strerror(err), os.fspath(b))


def aside_name(path: StrPath) -> Path:
    """The name an old folder is moved to, beside itself, while its replacement moves in."""
    path = Path(path)
    return path.with_name(f".{path.name}.aside-{os.getpid()}-{next(_COUNTER)}")


def _fsync_parents(*paths: Path) -> None:
    for folder in dict.fromkeys(p.parent for p in paths):
        fsync_path(folder)


def replace_folder(new: StrPath, final: StrPath, *, exchange: bool = True) -> None:
    """Move the folder ``new`` onto ``final`` (same filesystem); the old ``final``, if any, is removed last.

    ``new`` should be durable already (:func:`fsync_tree`). Without an old folder this is one
    rename. With one, ``final`` is never missing a complete folder: where the kernel can, the two
    are exchanged atomically; otherwise the old one is renamed aside (``.<name>.aside-*`` beside
    it), the new one renamed in. Either way the parent folders are fsynced before the old folder
    is deleted, and a crash in between is settled by :func:`recover_asides`.
    """
    new, final = Path(new), Path(final)
    if not final.exists():
        os.rename(new, final)
        crash_point("commit.renamed")
        _fsync_parents(new, final)
        return
    if exchange and exchange_paths(new, final):
        crash_point("commit.exchanged")
        _fsync_parents(new, final)
        shutil.rmtree(new, ignore_errors=True)  # now the old folder
        return
    aside = aside_name(final)
    os.rename(final, aside)
    crash_point("commit.aside")
    os.rename(new, final)
    crash_point("commit.renamed")
    _fsync_parents(new, final)
    shutil.rmtree(aside, ignore_errors=True)


def recover_asides(folder: StrPath) -> list[str]:
    """Settle the folders that :func:`replace_folder` set aside in ``folder`` before a crash.

    An aside folder whose name is taken again was replaced: it is removed. One whose name is free
    is the old folder of a replacement that never moved in: it is renamed back (it was complete).
    Returns the names restored.
    """
    folder = Path(folder)
    restored: list[str] = []
    try:
        names = sorted(os.listdir(folder))
    except FileNotFoundError:
        return restored
    changed = False
    for name in names:
        m = _ASIDE_RE.match(name)
        if m is None:
            continue
        target = folder / m.group("name")
        if target.exists():
            shutil.rmtree(folder / name, ignore_errors=True)
        else:
            os.rename(folder / name, target)
            restored.append(target.name)
            changed = True
    if changed:
        fsync_path(folder)
    return restored


def process_alive(pid: int) -> bool:
    """True unless no process ``pid`` exists (another user's process counts as alive)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def remove_stale_temps(folder: StrPath, names: set[str] | None = None) -> list[str]:
    """Remove the temporary files (:func:`temp_name`) in ``folder`` whose writer process is gone.

    ``names``: only temporaries of these destination names. Returns the names removed.
    """
    removed: list[str] = []
    try:
        entries = sorted(os.listdir(folder))
    except FileNotFoundError:
        return removed
    for entry in entries:
        m = _TEMP_RE.match(entry)
        if m is None or (names is not None and m.group("name") not in names):
            continue
        pid = int(m.group("pid"))
        if pid == os.getpid() or process_alive(pid):  # a writer that may still be at work
            continue
        with contextlib.suppress(FileNotFoundError):
            os.unlink(os.path.join(folder, entry))
            removed.append(entry)
    return removed


# reading and hashing ------------------------------------------------------------------------------
def _open(path: ReadablePath, mode: str, **kwargs: Any) -> IO[Any]:
    """Open a local path, or any path object with its own ``open`` (a UPath of an object store)."""
    opener = getattr(path, "open", None)
    return opener(mode, **kwargs) if callable(opener) else open(path, mode, **kwargs)  # noqa: SIM115


def file_digest(path: ReadablePath) -> tuple[str, int]:
    """The SHA-256 (hex) and the size in bytes of a file (a local path or a UPath), read in 1 MiB blocks."""
    h = hashlib.sha256()
    size = 0
    with _open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
            size += len(block)
    return h.hexdigest(), size


def sha256_file(path: StrPath) -> str:
    """The SHA-256 (hex) of a file."""
    return file_digest(path)[0]


def sha256_text(text: str) -> str:
    """The SHA-256 (hex) of a text's UTF-8 bytes."""
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def read_json(path: ReadablePath) -> Any:
    """The JSON document in a UTF-8 file, local or a UPath (``OSError`` / ``ValueError`` when unreadable)."""
    with _open(path, "r", encoding="utf-8") as fh:
        return json.load(fh)
