"""``cadforge export RELEASE --to webdataset OUT``: the release as WebDataset tar shards.

One sample is one key (its sample id) whose members are the sample's files, so ``webdataset.WebDataset``
groups them back into one record: the eight views as ``<key>.00_pos_x.png`` ... ``<key>.07_iso_negx_negy_posz.png``,
``<key>.npz`` (point cloud), ``<key>.step``, ``<key>.glb`` (mesh), ``<key>.json`` (metadata), ``<key>.py``
(program), ``<key>.txt`` (training IR), ``<key>.tree.json`` (feature tree), ``<key>.brep.json``,
``<key>.descriptions.json`` and ``<key>.llm_descriptions.jsonl`` (:data:`MEMBER_SUFFIXES`). The members are the
files a sample's ``metadata.json`` lists, each checked against its recorded sha256 as it is read.

Shards are ``{split}-NNNNN.tar`` (split names of :data:`cadforge.release.layout.SPLITS`; the samples in the
order of the split's list), each at most ``max_shard_bytes`` (a new shard starts before a sample that would
cross it). The bytes are deterministic: members sorted by name within a sample, USTAR headers with fixed
mode, mtime, uid/gid and empty user/group names. Each shard is written to a temporary name and renamed into
place; one sample is in memory at a time.
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import json
import tarfile
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import IO

from cadforge.errors import ReleaseError
from cadforge.fsio import atomic_write
from cadforge.release.layout import SPLITS, split_list_path
from cadforge.release.storage import ReleasePath, release_path

METADATA_FILE = "metadata.json"

MEMBER_SUFFIXES: dict[str, str] = {
    METADATA_FILE: "json", "program.py": "py", "training_ir.txt": "txt", "feature_tree.json": "tree.json",
    "model.step": "step", "model.glb": "glb", "point_cloud.npz": "npz", "brep.json": "brep.json",
    "text/descriptions.json": "descriptions.json", "text/llm_descriptions.jsonl": "llm_descriptions.jsonl",
}
"""Sample file -> tar member suffix (``<key>.<suffix>``); a view ``images/canonical/00_pos_x.png`` becomes
``00_pos_x.png`` and any other file its base name (so a file added to the layout is exported, not dropped)."""

_BLOCK = tarfile.BLOCKSIZE
_RECORD = tarfile.RECORDSIZE
_MTIME = 0


@dataclass(frozen=True)
class WebDatasetExport:
    """What :func:`write_webdataset` wrote: the shard files (in order), samples and bytes in all."""

    shards: list[Path]
    samples: int
    total_bytes: int


@dataclass(frozen=True)
class _Member:
    name: str
    data: bytes


class WebDatasetExportError(ReleaseError, ValueError):
    """The release cannot be exported as it is (a sample file missing or not matching its hash)."""


def member_suffix(relpath: str) -> str:
    """The member suffix of a sample file (:data:`MEMBER_SUFFIXES`, else the file's base name)."""
    return MEMBER_SUFFIXES.get(relpath, relpath.rsplit("/", 1)[-1])


def _padded(size: int) -> int:
    return -(-size // _BLOCK) * _BLOCK


def _tar_bytes(members: list[_Member]) -> int:
    """Bytes these members take in a tar: a header block each and the data padded to blocks."""
    return sum(_BLOCK + _padded(len(m.data)) for m in members)


def _shard_bytes(content: int) -> int:
    """A shard's file size: its members, the two zero end blocks, padded to a whole tar record."""
    return -(-(content + 2 * _BLOCK) // _RECORD) * _RECORD


def _sample_members(release: ReleasePath, relpath: str) -> list[_Member]:
    """The members of one sample: metadata.json and every file it lists, hash-checked, sorted by name."""
    folder = release / relpath
    meta_path = folder / METADATA_FILE
    if not meta_path.is_file():
        raise WebDatasetExportError(f"sample {relpath}: {METADATA_FILE} is missing")
    meta_bytes = meta_path.read_bytes()
    meta = json.loads(meta_bytes)
    key = str(meta.get("sample_id") or relpath.rsplit("/", 1)[-1])
    members = [_Member(f"{key}.{member_suffix(METADATA_FILE)}", meta_bytes)]
    for entry in meta.get("files", []):
        rel, digest = entry["path"], entry["sha256"]
        path = folder / rel
        if not path.is_file():
            raise WebDatasetExportError(f"sample {relpath}: {rel} is missing (metadata.json lists it)")
        data = path.read_bytes()
        if hashlib.sha256(data).hexdigest() != digest:
            raise WebDatasetExportError(f"sample {relpath}: {rel} does not match its sha256 in metadata.json")
        members.append(_Member(f"{key}.{member_suffix(rel)}", data))
    names = [m.name for m in members]
    if len(set(names)) != len(names):
        raise WebDatasetExportError(f"sample {relpath}: two files map to one tar member name ({sorted(names)})")
    return sorted(members, key=lambda m: m.name)


def _tarinfo(member: _Member) -> tarfile.TarInfo:
    info = tarfile.TarInfo(member.name)
    info.size, info.mtime, info.mode, info.type = len(member.data), _MTIME, 0o644, tarfile.REGTYPE
    info.uid = info.gid = 0
    info.uname = info.gname = ""
    return info


def split_relpaths(release: ReleasePath, split: str) -> list[str]:
    """The sample folders of ``split`` in the order of its list (``splits/val.txt`` for ``validation``)."""
    path = release / split_list_path(split)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: the release has no sample list for split {split!r}")
    return [line.strip() for line in path.read_text(encoding="utf-8").splitlines() if line.strip()]


class _ShardWriter:
    """Writes the shards of one split, starting a new one before a sample that would cross the bound."""

    def __init__(self, out: Path, split: str, max_shard_bytes: int) -> None:
        self.out, self.split, self.limit = out, split, max_shard_bytes
        self.shards: list[Path] = []
        self._content = 0
        self._handle: _OpenShard | None = None

    def add(self, relpath: str, members: list[_Member]) -> None:
        size = _tar_bytes(members)
        if _shard_bytes(size) > self.limit:
            raise WebDatasetExportError(f"sample {relpath} needs {_shard_bytes(size)} bytes in a tar shard, "
                                        f"more than max_shard_bytes={self.limit}")
        if self._handle is None or _shard_bytes(self._content + size) > self.limit:
            self._open_next()
        assert self._handle is not None
        for member in members:
            self._handle.tar.addfile(_tarinfo(member), io.BytesIO(member.data))
        self._content += size

    def _open_next(self) -> None:
        self.close()
        path = self.out / f"{self.split}-{len(self.shards):05d}.tar"
        self._handle = _OpenShard(path)
        self.shards.append(path)
        self._content = 0

    def close(self) -> None:
        if self._handle is not None:
            self._handle.close()
            self._handle = None

    def abort(self) -> None:
        if self._handle is not None:
            self._handle.abort()
            self._handle = None


class _OpenShard:
    """An open shard: the atomic temporary file and the tar stream writing into it."""

    def __init__(self, path: Path) -> None:
        self._cm = atomic_write(path, "wb")
        self._fh: IO[bytes] = self._cm.__enter__()
        self.tar = tarfile.open(fileobj=self._fh, mode="w", format=tarfile.USTAR_FORMAT)

    def close(self) -> None:
        self.tar.close()
        self._cm.__exit__(None, None, None)

    def abort(self) -> None:
        err = WebDatasetExportError("export aborted")
        with contextlib.suppress(WebDatasetExportError):
            self._cm.__exit__(type(err), err, None)


def _iter_split(release: ReleasePath, split: str) -> Iterator[tuple[str, list[_Member]]]:
    for relpath in split_relpaths(release, split):
        yield relpath, _sample_members(release, relpath)


def write_webdataset(release: Path | str | ReleasePath, out: Path, *, max_shard_bytes: int) -> WebDatasetExport:
    """Write ``release`` as WebDataset shards ``{split}-NNNNN.tar`` into the folder ``out``.

    Raises ``ValueError`` for a bound too small for a sample, ``FileNotFoundError`` for a missing
    release or split list, :class:`WebDatasetExportError` for a sample file that is missing or altered.
    """
    release, out = release_path(release), Path(out)
    if max_shard_bytes <= 0:
        raise ValueError(f"max_shard_bytes must be positive, got {max_shard_bytes}")
    if not release.is_dir():
        raise FileNotFoundError(f"{release}: no such release folder")
    out.mkdir(parents=True, exist_ok=True)
    shards: list[Path] = []
    samples = 0
    for split in SPLITS:
        writer = _ShardWriter(out, split, max_shard_bytes)
        try:
            for relpath, members in _iter_split(release, split):
                writer.add(relpath, members)
                samples += 1
        except BaseException:
            writer.abort()
            for path in (*shards, *writer.shards):
                path.unlink(missing_ok=True)
            raise
        writer.close()
        shards += writer.shards
    return WebDatasetExport(shards=shards, samples=samples, total_bytes=sum(p.stat().st_size for p in shards))
