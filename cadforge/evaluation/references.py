"""Reading a release's reference samples and a predictions file (evaluator side only).

Reference data (programs, trees, IR, point clouds, bounding boxes) are read here, by the
evaluator, and never enter the sandbox: a prediction only ever receives its seed and the
point count.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

FORMATS = ("program", "tree", "ir")
REFERENCE_FILES = {"program": "program.py", "tree": "feature_tree.json", "ir": "training_ir.txt"}
SPLITS = ("train", "val", "test")


class InputError(ValueError):
    """A release, split or predictions file that cannot be evaluated (exit code 2)."""


@dataclass
class Reference:
    """One reference sample of a release."""

    sample_id: str
    relpath: str
    folder: Path
    level: int | None
    seed: int
    bbox_min: list[float]
    bbox_max: list[float]
    template: str | None = None
    _texts: dict = field(default_factory=dict, repr=False)

    def text(self, fmt: str = "program") -> str:
        """The reference in a prediction format (program, tree or IR text)."""
        if fmt not in self._texts:
            self._texts[fmt] = (self.folder / REFERENCE_FILES[fmt]).read_text(encoding="utf-8")
        return self._texts[fmt]

    def points(self) -> np.ndarray:
        """The reference point cloud (``points`` of ``point_cloud.npz``), float64."""
        with np.load(self.folder / "point_cloud.npz", allow_pickle=False) as data:
            return np.asarray(data["points"], dtype=np.float64)


def release_point_count(release: Path) -> int:
    """The point count of the release's spec (2048 when the manifest does not say)."""
    from ..release.stats import ManifestError, read_manifest

    try:
        header, _ = read_manifest(release)
    except (ManifestError, OSError, ValueError):
        return 2048
    return int((header.get("spec") or {}).get("point_count", 2048))


def split_relpaths(release: Path, split: str) -> list[str]:
    """Sample folders of a split (``all``: every split), sorted, without duplicates."""
    names = SPLITS if split == "all" else (split,)
    rels: set[str] = set()
    for name in names:
        path = release / "splits" / f"{name}.txt"
        if not path.is_file():
            if split == "all":
                continue
            raise InputError(f"{release}: no splits/{name}.txt")
        rels.update(line.strip() for line in path.read_text(encoding="utf-8").splitlines() if line.strip())
    if not rels:
        raise InputError(f"{release}: split {split!r} lists no samples")
    return sorted(rels)


def load_references(release: Path, split: str) -> list[Reference]:
    """The reference samples of a split, sorted by sample id."""
    release = Path(release)
    if not release.is_dir():
        raise InputError(f"{release}: no such release folder")
    refs = []
    for rel in split_relpaths(release, split):
        folder = release / rel
        try:
            meta = json.loads((folder / "metadata.json").read_text(encoding="utf-8"))
        except (OSError, ValueError) as exc:
            raise InputError(f"{folder}: cannot read metadata.json ({exc})") from None
        bbox = meta.get("bbox") or {}
        level = meta.get("level", meta.get("complexity_level"))
        if isinstance(level, str) and level.upper().startswith("L"):
            level = int(level[1:])
        refs.append(Reference(sample_id=meta.get("sample_id") or Path(rel).name, relpath=rel, folder=folder,
                              level=level if isinstance(level, int) else None, seed=int(meta.get("seed", 0)),
                              bbox_min=list(bbox.get("min") or []), bbox_max=list(bbox.get("max") or []),
                              template=meta.get("template") or meta.get("template_family")))
    refs.sort(key=lambda r: r.sample_id)
    for ref in refs:
        if len(ref.bbox_min) != 3 or len(ref.bbox_max) != 3:  # fall back to the cloud's own box
            pts = ref.points()
            ref.bbox_min, ref.bbox_max = pts.min(axis=0).tolist(), pts.max(axis=0).tolist()
    return refs


def normalize_id(value: object) -> str:
    """``shard_0000/cf_0000012`` or ``cf_0000012`` -> ``cf_0000012``."""
    return str(value).strip().rstrip("/").rsplit("/", 1)[-1]


def prediction_text(value: object, fmt: str) -> str | None:
    """The prediction as text: a string as is, a JSON object (tree format) as canonical JSON."""
    if isinstance(value, str):
        return value
    if fmt == "tree" and isinstance(value, dict):
        return json.dumps(value, indent=2, ensure_ascii=False) + "\n"
    return None


def read_predictions(path: Path, fmt: str) -> tuple[dict[str, str], dict]:
    """``{sample_id: text}`` from a JSON-lines file, and counts of what was skipped.

    The first row of a sample wins; later ones count as ``duplicates``. Rows that are not JSON
    objects with ``sample_id`` and a text ``prediction`` count as ``bad_rows``.
    """
    preds: dict[str, str] = {}
    stats = {"rows": 0, "bad_rows": 0, "duplicates": 0}
    try:
        fh = open(path, encoding="utf-8", errors="replace")
    except OSError as exc:
        raise InputError(f"{path}: cannot read predictions ({exc})") from None
    with fh:
        for line in fh:
            if not line.strip():
                continue
            stats["rows"] += 1
            try:
                row = json.loads(line)
            except ValueError:
                stats["bad_rows"] += 1
                continue
            text = prediction_text(row.get("prediction"), fmt) if isinstance(row, dict) else None
            if text is None or not isinstance(row, dict) or row.get("sample_id") in (None, ""):
                stats["bad_rows"] += 1
                continue
            sid = normalize_id(row["sample_id"])
            if sid in preds:
                stats["duplicates"] += 1
                continue
            preds[sid] = text
    return preds, stats


def prediction_key(sample_id: str, text: str, fmt: str, point_count: int, seed: int, version: str) -> str:
    """Identity of one evaluation (a stored row is reused only under the same key)."""
    blob = json.dumps([version, sample_id, fmt, point_count, seed, text], ensure_ascii=False)
    blob = blob.encode("utf-8", "surrogatepass")
    return hashlib.sha256(blob).hexdigest()
