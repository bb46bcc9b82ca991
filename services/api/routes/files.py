"""``/releases/{id}/files/{path}``: a file of a release folder (or of its bucket prefix), and nothing outside it."""

from __future__ import annotations

import mimetypes
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from fastapi import APIRouter, HTTPException
from fastapi.responses import FileResponse, Response, StreamingResponse

from cadforge.release.layout import STAGING_DIR
from cadforge.release.storage import LocalStorage, ObjectStorage, storage_for

from ..deps import ConnDep, ReleaseId, SettingsDep, release_or_404

router = APIRouter()


@router.get("/releases/{release_id}/files/{path:path}", response_class=FileResponse,
            responses={404: {"description": "no such file"}})
def release_file(release_id: ReleaseId, path: str, conn: ConnDep, settings: SettingsDep) -> Response:
    """A file of the release folder (streamed from a bucket); anything outside it (or hidden, or partial) is 404."""
    release = release_or_404(conn, release_id)
    root = storage_for(settings.storage, release["root"])
    media = mimetypes.guess_type(path.rsplit("/", 1)[-1])[0] or "application/octet-stream"
    if isinstance(root, ObjectStorage):
        size = safe_object_size(root, path)
        if size is None:
            raise HTTPException(404, "no such file in this release")
        return StreamingResponse(_chunks(root, path), media_type=media, headers={"Content-Length": str(size)})
    assert isinstance(root, LocalStorage)
    target = safe_release_path(root.root, path)
    if target is None:
        raise HTTPException(404, "no such file in this release")
    return FileResponse(target, media_type=media)


def _safe_parts(path: str) -> list[str] | None:
    """The parts of a relative path with no traversal and no hidden part (which hides ``.staging`` and
    ``.cadforge``), else None."""
    if not path or "\x00" in path or "\\" in path or path.startswith("/"):
        return None
    parts = path.split("/")
    if any(p in ("", ".", "..") or p.startswith(".") for p in parts):
        return None
    return parts


def safe_object_size(root: ObjectStorage, path: str) -> int | None:
    """The size of the object ``root/path`` if ``path`` is safe and names a file (not a prefix), else None."""
    if _safe_parts(path) is None:
        return None
    try:
        info: dict[str, Any] = root.fs.info(root.key(path))
    except (FileNotFoundError, OSError, ValueError):
        return None
    return int(info.get("size") or 0) if info.get("type") == "file" else None


def _chunks(root: ObjectStorage, path: str, size: int = 1 << 20) -> Iterator[bytes]:
    with root.open(path, "rb") as fh:
        while block := fh.read(size):
            yield bytes(block)


def safe_release_path(root: Path, path: str) -> Path | None:
    """``root/path`` if it is a regular file inside ``root`` (no traversal, no hidden parts, no escaping link)."""
    parts = _safe_parts(path)
    if parts is None:
        return None
    try:
        base = root.resolve(strict=True)
        target = (base / Path(*parts)).resolve(strict=True)
    except (OSError, RuntimeError, ValueError):
        return None
    if not target.is_relative_to(base) or not target.is_file() or STAGING_DIR in target.relative_to(base).parts:
        return None
    return target
