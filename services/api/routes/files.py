"""``/releases/{id}/files/{path}``: a file of a release folder, and nothing outside it."""

from __future__ import annotations

import mimetypes
from pathlib import Path

from fastapi import APIRouter, HTTPException
from fastapi.responses import FileResponse

from cadforge.release.layout import STAGING_DIR
from services.common import store

from ..deps import ConnDep, ReleaseId, SettingsDep, release_or_404

router = APIRouter()


@router.get("/releases/{release_id}/files/{path:path}", response_class=FileResponse,
            responses={404: {"description": "no such file"}})
def release_file(release_id: ReleaseId, path: str, conn: ConnDep, settings: SettingsDep) -> FileResponse:
    """A file of the release folder; anything outside it (or hidden, or partial) is 404."""
    release = release_or_404(conn, release_id)
    target = safe_release_path(store.release_dir(Path(settings.storage), release["root"]), path)
    if target is None:
        raise HTTPException(404, "no such file in this release")
    media = mimetypes.guess_type(target.name)[0] or "application/octet-stream"
    return FileResponse(target, media_type=media)


def safe_release_path(root: Path, path: str) -> Path | None:
    """``root/path`` if it is a regular file inside ``root`` (no traversal, no hidden parts, no escaping link)."""
    if not path or "\x00" in path or "\\" in path or path.startswith("/"):
        return None
    parts = path.split("/")
    if any(p in ("", ".", "..") or p.startswith(".") for p in parts):
        return None  # also hides .staging (partial folders) and .cadforge
    try:
        base = root.resolve(strict=True)
        target = (base / Path(*parts)).resolve(strict=True)
    except (OSError, RuntimeError, ValueError):
        return None
    if not target.is_relative_to(base) or not target.is_file() or STAGING_DIR in target.relative_to(base).parts:
        return None
    return target
