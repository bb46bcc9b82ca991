"""Where a release's committed files live: a local folder, or an fsspec URL such as ``s3://bucket/prefix``.

:func:`storage_for` gives the :class:`ReleaseStorage` of a location; the engine commits samples through
it and the reconcilers adopt or remove what it holds:

* :meth:`~ReleaseStorage.commit` moves a finished staging folder (always on a local disk) to its final
  key: locally today's atomic rename (:func:`~cadforge.release.execution.commit_sample`); on object
  storage every file is uploaded under its final key, ``metadata.json`` LAST, so a sample prefix whose
  ``metadata.json`` exists is complete (an upload cut short leaves a prefix without it, which never
  verifies and is removed);
* :meth:`~ReleaseStorage.unrecorded` lists the shard entries without a sample row,
  :meth:`~ReleaseStorage.verified_metadata` checks one entry's hashes, :meth:`~ReleaseStorage.remove`
  deletes it;
* :meth:`~ReleaseStorage.publish` uploads packaged files (the manifest last).

The readers (packager scan, ``cadforge verify``, ``stats``, ``export``) take a :data:`ReleasePath`: a plain
:class:`pathlib.Path` for a local folder (no fsspec in the way) or a :class:`upath.UPath` over fsspec for a
URL, and read only through path methods (``open``, ``read_bytes``, ``iterdir``, ``is_file``) and the helpers
here (:func:`read_json`, :func:`file_digest`, :func:`list_files`), so one code path serves both. Endpoint and
credentials of ``s3://`` come from the standard AWS environment that s3fs and boto3 read
(``AWS_ENDPOINT_URL``, ``AWS_ACCESS_KEY_ID``, ``AWS_SECRET_ACCESS_KEY``, ``AWS_REGION``).
"""

from __future__ import annotations

import hashlib
import logging
import os
import re
import shutil
import time
from abc import ABC, abstractmethod
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any, TypeVar, Union

from cadforge.crashpoint import crash_point
from cadforge.fsio import file_digest as file_digest  # local paths and UPaths alike
from cadforge.fsio import read_json as read_json
from cadforge.release.layout import MANIFEST_FILE, SAMPLE_PREFIX, sample_relpath

if TYPE_CHECKING:
    from upath import UPath

ReleasePath = Union[Path, "UPath"]
"""A release root or a path in it: a local :class:`~pathlib.Path` or a :class:`upath.UPath` (a URL)."""

SAMPLE_FOLDER_RE = re.compile(rf"^{re.escape(SAMPLE_PREFIX)}_(\d{{7,}})$")
"""The name of a sample folder in a shard (its slot in the group)."""
_URL_RE = re.compile(r"^[A-Za-z][A-Za-z0-9+.\-]*://")
_BLOCK = 1 << 20
_T = TypeVar("_T")
_PERMANENT = (FileNotFoundError, FileExistsError, PermissionError, IsADirectoryError, NotADirectoryError)
log = logging.getLogger("cadforge.storage")
RETRY_S = 120.0
"""How long :class:`ObjectStorage` retries a write (or a check before one) that fails for want of the server."""


def is_url(location: object) -> bool:
    """Whether ``location`` is an fsspec URL (``s3://...``, ``memory://...``) rather than a local path."""
    return isinstance(location, str) and bool(_URL_RE.match(location)) and not location.startswith("file://")


def release_path(location: str | os.PathLike[str] | ReleasePath) -> ReleasePath:
    """The readers' path of a location: a :class:`~pathlib.Path` for a local one, a ``UPath`` for a URL."""
    if isinstance(location, Path):
        return location
    if isinstance(location, str):
        if is_url(location):
            return _upath(location)
        return Path(location.removeprefix("file://"))
    if isinstance(location, os.PathLike):
        return Path(location)
    return location  # already a UPath


def _upath(url: str) -> UPath:
    """A UPath of ``url`` whose filesystem keeps no listings cache: a long-running reader (the API, the
    reconciler) must see objects that other processes wrote or removed since its last listing."""
    from upath import UPath

    return UPath(url, use_listings_cache=False)


# reading helpers (either path kind) -----------------------------------------------------------------
def read_text(path: ReleasePath) -> str | None:
    """A file's text exactly as stored (no newline translation); None when it cannot be read as UTF-8."""
    try:
        with path.open("rb") as fh:
            return bytes(fh.read()).decode("utf-8")
    except (OSError, UnicodeDecodeError):
        return None


def list_files(folder: ReleasePath) -> dict[str, int]:
    """``{relative posix path: size}`` of every file under ``folder`` ({} when there is none)."""
    if isinstance(folder, Path):
        out: dict[str, int] = {}
        for dirpath, dirnames, filenames in os.walk(folder):
            dirnames.sort()
            for name in filenames:
                full = os.path.join(dirpath, name)
                rel = os.path.relpath(full, folder).replace(os.sep, "/")
                try:
                    out[rel] = os.lstat(full).st_size
                except FileNotFoundError:
                    continue
        return out
    base = folder.path.rstrip("/")
    try:
        found = folder.fs.find(base, detail=True)
    except FileNotFoundError:
        return {}
    return {key[len(base) + 1:]: int(info.get("size") or 0) for key, info in sorted(found.items())
            if key.startswith(base + "/") and info.get("type") != "directory"}


def fetch_folder(folder: UPath, local: Path) -> Path:
    """Copy every object under the bucket prefix ``folder`` into the local folder ``local`` with one listing and
    one batch of concurrent downloads (fsspec's), instead of a metadata request and a read per file; returns
    ``local``. A reader of a whole sample (the packager's scan) then reads it as a local folder."""
    files = list_files(folder)
    for rel in files:
        (local / rel).parent.mkdir(parents=True, exist_ok=True)
    local.mkdir(parents=True, exist_ok=True)
    if files:
        base = folder.path.rstrip("/")
        folder.fs.get([f"{base}/{rel}" for rel in files], [str(local / rel) for rel in files])
    return local


def verified_metadata(folder: ReleasePath, raise_transient: bool = False) -> dict[str, Any] | None:
    """The metadata of a committed sample folder whose every listed file hash verifies, else None.

    ``raise_transient``: a read that fails :func:`transient`-ly (a bucket's server away) raises instead of
    counting as a folder that does not verify (which its caller would remove)."""
    try:
        meta = read_json(folder / "metadata.json")
        for entry in meta["files"]:
            if file_digest(folder / entry["path"])[0] != entry["sha256"]:
                return None
        return meta if isinstance(meta, dict) else None
    except (OSError, ValueError, KeyError, TypeError) as exc:
        if raise_transient and transient(exc):
            raise
        return None


def remove_path(path: Path) -> None:
    """Remove a local folder (not following a link) or a file."""
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path, ignore_errors=True)
    else:
        path.unlink(missing_ok=True)


ShardEntry = tuple[str, bool, list[tuple[str, Union[bool, None]]]]
"""(shard name, is a folder, [(entry name, is a folder; None: not known yet)])"""


def _unrecorded(entries: Iterable[ShardEntry], recorded: set[str],
                is_folder: Callable[[str], bool]) -> Iterator[tuple[int | None, str]]:
    """(slot, relpath) of every shard entry not in ``recorded`` (``is_folder(relpath)`` where not known)."""
    for shard, shard_is_dir, children in entries:
        if not shard_is_dir:
            yield None, shard
            continue
        for name, known in children:
            rel = f"{shard}/{name}"
            if rel in recorded:
                continue
            m = SAMPLE_FOLDER_RE.match(name)
            slot = int(m.group(1)) if m else None
            is_dir = known if known is not None else is_folder(rel)
            if slot is None or not is_dir or sample_relpath(slot) != rel:
                yield None, rel
            else:
                yield slot, rel


# the storages ---------------------------------------------------------------------------------------
class ReleaseStorage(ABC):
    """The committed files of one release: :class:`LocalStorage` or :class:`ObjectStorage`."""

    location: str
    root: ReleasePath

    @property
    @abstractmethod
    def is_local(self) -> bool: ...

    def path(self, rel: str) -> ReleasePath:
        return self.root / rel

    @abstractmethod
    def commit(self, staging: Path, relpath: str) -> None:
        """Move the local ``staging`` folder to ``relpath`` (complete or not at all); ``staging`` is consumed."""

    @abstractmethod
    def remove(self, relpath: str) -> None:
        """Remove a folder (prefix) or file; nothing there is fine."""

    @abstractmethod
    def exists(self, relpath: str) -> bool: ...

    @abstractmethod
    def shard_entries(self) -> Iterator[ShardEntry]:
        """Every ``shard_*`` name at the root, in name order, with its entries (:data:`ShardEntry`)."""

    @abstractmethod
    def upload(self, local: Path, relpath: str) -> None:
        """Put the local file ``local`` at ``relpath`` (durably, whole or not at all)."""

    @abstractmethod
    def download(self, relpath: str, local: Path) -> bool:
        """Copy ``relpath`` to the local file ``local``; False when there is no such file."""

    def verified_metadata(self, relpath: str) -> dict[str, Any] | None:
        return verified_metadata(self.path(relpath))

    def unrecorded(self, recorded: set[str]) -> Iterator[tuple[int | None, str]]:
        """(slot, relpath) of every shard entry without a sample row, in path order; the slot is None
        for an entry that cannot be a sample folder (a stray file, a foreign name, a stray shard file)."""
        return _unrecorded(self.shard_entries(), recorded, lambda rel: self.path(rel).is_dir())

    def read_bytes(self, relpath: str) -> bytes:
        return self.path(relpath).read_bytes()

    def open(self, relpath: str, mode: str = "rb") -> IO[Any]:
        handle: IO[Any] = self.path(relpath).open(mode)
        return handle

    def publish(self, folder: Path, files: Iterable[str]) -> None:
        """Upload the packaged ``files`` (relative to the local ``folder``), :data:`MANIFEST_FILE` last."""
        names = sorted(set(files), key=lambda f: (f == MANIFEST_FILE, f))
        for rel in names:
            self.upload(folder / rel, rel)


class LocalStorage(ReleaseStorage):
    """A release folder on a local (or mounted) filesystem."""

    def __init__(self, root: str | os.PathLike[str]) -> None:
        self.root: Path = Path(root)
        self.location = str(self.root)

    @property
    def is_local(self) -> bool:
        return True

    def path(self, rel: str) -> Path:
        return self.root / rel

    def commit(self, staging: Path, relpath: str) -> None:
        from cadforge.release.execution import commit_sample

        m = SAMPLE_FOLDER_RE.match(relpath.rsplit("/", 1)[-1])
        if m is None or sample_relpath(int(m.group(1))) != relpath:
            raise ValueError(f"{relpath!r} is not a sample folder's path")
        commit_sample(self.root, staging, int(m.group(1)))

    def remove(self, relpath: str) -> None:
        remove_path(self.root / relpath)

    def exists(self, relpath: str) -> bool:
        return (self.root / relpath).exists()

    def shard_entries(self) -> Iterator[ShardEntry]:
        for shard in sorted(self.root.glob("shard_*")):
            if not shard.is_dir():
                yield shard.name, False, []
            else:  # whether an entry is a folder is asked only of those without a row (one stat each)
                yield shard.name, True, [(e.name, None) for e in sorted(shard.iterdir())]

    def upload(self, local: Path, relpath: str) -> None:
        from cadforge.fsio import write_bytes

        if local.resolve() != (self.root / relpath).resolve():
            write_bytes(self.root / relpath, local.read_bytes())

    def download(self, relpath: str, local: Path) -> bool:
        try:
            data = (self.root / relpath).read_bytes()
        except FileNotFoundError:
            return False
        local.parent.mkdir(parents=True, exist_ok=True)
        local.write_bytes(data)
        return True


def transient(exc: BaseException) -> bool:
    """Whether a storage call's failure may pass (a connection refused or reset, a timeout, a 5xx or throttling
    reply: s3fs raises OSError or botocore/aiohttp errors), unlike a missing key or a refused permission."""
    if isinstance(exc, _PERMANENT):
        return False
    if isinstance(exc, (OSError, TimeoutError)):
        return True
    return type(exc).__module__.split(".")[0] in ("botocore", "aiobotocore", "aiohttp")


class ObjectStorage(ReleaseStorage):
    """A release under an fsspec URL (``s3://bucket/prefix``): one object per file, no folders, no renames.

    Writes (and the checks a commit makes first) are retried while their failure is :func:`transient`, for
    ``retry_s`` at most (a server restarting, a network blip): a sample is not lost for an outage that short.
    """

    def __init__(self, url: str, retry_s: float = RETRY_S) -> None:
        self.location = url.rstrip("/")
        self.root: UPath = _upath(self.location)
        self.fs: Any = self.root.fs
        self.base: str = self.root.path.rstrip("/")
        self.retry_s = retry_s

    def _retry(self, call: Callable[..., _T], *args: Any) -> _T:
        """``call(*args)``, again after a short pause while it fails transiently and ``retry_s`` is not spent."""
        deadline, pause = time.monotonic() + self.retry_s, 0.2
        while True:
            try:
                return call(*args)
            except Exception as exc:
                if not transient(exc) or time.monotonic() + pause > deadline:
                    raise
                log.warning("%s: %s; retrying in %.1f s", self.location, exc, pause)
            time.sleep(pause)
            pause = min(pause * 2, 5.0)

    @property
    def is_local(self) -> bool:
        return False

    def key(self, relpath: str) -> str:
        return f"{self.base}/{relpath}".rstrip("/")

    def commit(self, staging: Path, relpath: str) -> None:
        """Upload every file of ``staging`` under ``relpath``, ``metadata.json`` last; remove ``staging``.

        A prefix already there (an unadopted earlier upload) first loses its ``metadata.json``, so it is
        never complete with a mix of old and new files; keys the new folder does not have are removed.
        """
        crash_point("commit.staged")
        files = sorted(list_files(staging))
        if "metadata.json" not in files:
            raise ValueError(f"{staging} holds no metadata.json (not a finished sample)")
        target = self.key(relpath)
        old = set(self._retry(list_files, self.root / relpath))
        if "metadata.json" in old:
            self._retry(self.fs.rm_file, f"{target}/metadata.json")
        rest = [f for f in files if f != "metadata.json"]
        if rest:
            self._retry(self.fs.put, [str(staging / f) for f in rest], [f"{target}/{f}" for f in rest])
        crash_point("commit.uploaded")
        self._retry(self.fs.put_file, str(staging / "metadata.json"), f"{target}/metadata.json")
        crash_point("commit.synced")
        stale = sorted(old - set(files))
        if stale:
            self._retry(self.fs.rm, [f"{target}/{f}" for f in stale])
        self.fs.invalidate_cache(target)
        shutil.rmtree(staging, ignore_errors=True)

    def remove(self, relpath: str) -> None:
        key = self.key(relpath)
        keys = [f"{key}/{f}" for f in self._retry(list_files, self.root / relpath)]
        try:
            if self._retry(self.fs.isfile, key):
                keys.append(key)
        except FileNotFoundError:
            pass
        if keys:
            self._retry(self.fs.rm, keys)
        self.fs.invalidate_cache(key)

    def verified_metadata(self, relpath: str) -> dict[str, Any] | None:
        """As for a folder, reads retried: a server away for a while is not a sample that fails to verify."""
        self.fs.invalidate_cache(self.key(relpath))
        return self._retry(verified_metadata, self.path(relpath), True)

    def exists(self, relpath: str) -> bool:
        self.fs.invalidate_cache(self.key(relpath))
        return bool(self._retry(self.fs.exists, self.key(relpath)))

    def _ls(self, key: str) -> list[tuple[str, bool | None]]:
        try:
            listed = self.fs.ls(key, detail=True, refresh=True)
        except FileNotFoundError:
            return []
        out: list[tuple[str, bool | None]] = []
        for info in listed:
            name = str(info["name"]).rstrip("/").rsplit("/", 1)[-1]
            if name:
                out.append((name, info.get("type") == "directory"))
        return sorted(set(out), key=lambda e: e[0])

    def unrecorded(self, recorded: set[str]) -> Iterator[tuple[int | None, str]]:
        """As for a folder; an empty prefix (a folder entry that a server such as SeaweedFS keeps for a while
        after its last object went) holds nothing and is left out."""
        for slot, rel in super().unrecorded(recorded):
            if list_files(self.path(rel)) or self.fs.isfile(self.key(rel)):
                yield slot, rel

    def shard_entries(self) -> Iterator[ShardEntry]:
        for name, is_dir in self._ls(self.base):
            if not name.startswith("shard_"):
                continue
            yield (name, True, self._ls(self.key(name))) if is_dir else (name, False, [])

    def upload(self, local: Path, relpath: str) -> None:
        self._retry(self.fs.put_file, str(local), self.key(relpath))
        self.fs.invalidate_cache(self.key(relpath))

    def download(self, relpath: str, local: Path) -> bool:
        if not self.fs.isfile(self.key(relpath)):
            return False
        local.parent.mkdir(parents=True, exist_ok=True)
        try:
            self.fs.get_file(self.key(relpath), str(local))
        except FileNotFoundError:
            return False
        return True

    def is_empty(self) -> bool:
        return not self._ls(self.base)


def storage_for(location: str | os.PathLike[str] | ReleaseStorage, root: str | None = None) -> ReleaseStorage:
    """The storage of ``location`` (a local path or an fsspec URL), or of its sub-folder ``root``."""
    if isinstance(location, ReleaseStorage):
        location = location.location
    text = os.fspath(location) if not isinstance(location, str) else location
    if is_url(text):
        return ObjectStorage(f"{text.rstrip('/')}/{root}" if root else text)
    path = Path(text.removeprefix("file://"))
    return LocalStorage(path / root if root else path)


def default_state_dir(location: str) -> Path:
    """The local work folder (SQLite state, staging) of a release on a URL: ``~/.cache/cadforge/<sha256[:16]>``."""
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "cadforge"
    return base / hashlib.sha256(location.rstrip("/").encode("utf-8")).hexdigest()[:16]
