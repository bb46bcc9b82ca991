"""Reading a release's reference samples and a predictions file (evaluator side only).

Reference data (programs, trees, IR, point clouds, bounding boxes) are read here, by the
evaluator, and never enter the sandbox: a prediction only ever receives its seed and the
point count.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np

from cadforge.errors import InputError, ManifestError
from cadforge.release.layout import SPLITS, split_list_path

FORMATS = ("program", "tree", "ir")
REFERENCE_FILES = {"program": "program.py", "tree": "feature_tree.json", "ir": "training_ir.txt"}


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
    _texts: dict[str, str] = field(default_factory=dict, repr=False)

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
    from cadforge.release.stats_reading import read_manifest

    try:
        header, _ = read_manifest(release)
    except (ManifestError, OSError, ValueError):
        return 2048
    return int((header.get("spec") or {}).get("point_count", 2048))


_SPLIT_ALIASES = {"val": "validation"}


def split_relpaths(release: Path, split: str) -> list[str]:
    """Sample folders of a split (``all``: every split), sorted, without duplicates."""
    names = SPLITS if split == "all" else (_SPLIT_ALIASES.get(split, split),)
    rels: set[str] = set()
    for name in names:
        if name not in SPLITS:
            raise InputError(f"unknown split {split!r} (expected all or one of {', '.join(SPLITS)}; 'val' means validation)")
        listed = split_list_path(name)  # splits/val.txt for validation (the real layout's stem)
        path = release / listed
        if not path.is_file():
            if split == "all":
                continue
            raise InputError(f"{release}: no {listed}")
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


MAX_LINE_BYTES = 16 << 20
"""A predictions row longer than this (bytes, newline included) is skipped while reading, never
held whole: a prediction longer than :data:`~cadforge.evaluation.gates.MAX_PREDICTION_CHARS`
(1,000,000 characters) fails the syntax gate anyway, and 16 MiB holds that many characters
even when every one is written as a JSON surrogate-pair escape."""
BAD_ROWS_SHOWN = 20
_HEAD_BYTES = 4096


@dataclass(frozen=True)
class BadRow:
    """A predictions row that could not be used, and why (1-based line number)."""

    line: int
    reason: str


@dataclass
class Predictions:
    """What :func:`read_predictions` read: the texts by sample id and what it skipped."""

    path: Path
    texts: dict[str, str] = field(default_factory=dict)
    rows: int = 0
    duplicates: int = 0
    bad: list[BadRow] = field(default_factory=list)

    @property
    def parsed(self) -> int:
        """Rows that parsed into a sample id and a prediction (duplicates included)."""
        return self.rows - len(self.bad)


@dataclass(frozen=True)
class InputSummary:
    """The predictions file against the references of the split (reported before the run)."""

    predictions: Predictions
    references: int
    missing: int
    unknown_ids: int

    def stats(self) -> dict[str, Any]:
        """The ``predictions`` section of the report (counts, and the first bad rows)."""
        p = self.predictions
        return {"rows": p.rows, "parsed": p.parsed, "bad_rows": len(p.bad), "duplicates": p.duplicates,
                "unknown_ids": self.unknown_ids, "missing": self.missing,
                "bad_lines": [{"line": b.line, "reason": b.reason} for b in p.bad[:BAD_ROWS_SHOWN]]}

    def lines(self) -> list[str]:
        """The bad rows (at most :data:`BAD_ROWS_SHOWN`) and the summary line, for stderr."""
        p = self.predictions
        out = [f"{p.path}:{b.line}: {b.reason}" for b in p.bad[:BAD_ROWS_SHOWN]]
        if len(p.bad) > BAD_ROWS_SHOWN:
            out.append(f"{p.path}: ... and {len(p.bad) - BAD_ROWS_SHOWN} more bad rows")
        out.append(f"predictions: {p.parsed} rows parsed, {len(p.bad)} failed to parse, {p.duplicates} duplicates, "
                   f"{self.unknown_ids} with an unknown sample id; {self.missing} of {self.references} reference "
                   f"samples have no prediction")
        return out


def summarize_inputs(preds: Predictions, known: set[str]) -> InputSummary:
    """Counts of the predictions against the reference sample ids ``known``."""
    return InputSummary(preds, len(known), len(known - set(preds.texts)), len(set(preds.texts) - known))


def _physical_lines(fh: BinaryIO, limit: int) -> Iterator[tuple[int, bytes | None]]:
    """``(line number, bytes)`` per line; ``bytes`` is None for a line over ``limit``, whose rest
    is read and dropped in 1 MiB pieces (never held)."""
    number = 0
    while True:
        chunk = fh.readline(limit + 1)
        if not chunk:
            return
        number += 1
        if len(chunk) > limit:
            while not chunk.endswith(b"\n"):
                chunk = fh.readline(1 << 20)
                if not chunk:
                    break
            yield number, None
        else:
            yield number, chunk


def _check_head(path: Path, head: bytes) -> None:
    if not head:
        raise InputError(f"{path}: empty predictions file (expected UTF-8 JSON lines "
                         "{\"sample_id\": ..., \"prediction\": ...})")
    if head.startswith((b"\xff\xfe", b"\xfe\xff")):
        raise InputError(f"{path}: UTF-16 or UTF-32 (byte-order mark); predictions must be UTF-8 JSON lines")
    if b"\x00" in head:
        raise InputError(f"{path}: a NUL byte at byte {head.index(0) + 1} (binary, or UTF-16 without a byte-order "
                         "mark); predictions must be UTF-8 JSON lines")


def _parse_row(raw: bytes, fmt: str) -> tuple[str, str] | str:
    """``(sample_id, text)`` of one row, or the reason it cannot be used."""
    try:
        line = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        return f"not valid UTF-8 (byte {exc.start + 1})"
    try:
        row = json.loads(line)
    except RecursionError:
        return "not JSON (nested too deeply)"
    except ValueError as exc:
        return f"not JSON ({getattr(exc, 'msg', exc)}, column {getattr(exc, 'colno', '?')})"
    except MemoryError:
        return "not JSON (out of memory)"
    if not isinstance(row, dict):
        return f"a JSON {type(row).__name__}, not an object with sample_id and prediction"
    sid, value = row.get("sample_id"), row.get("prediction")
    if not isinstance(sid, str) or not sid.strip():
        return "no sample_id" if sid is None else f"sample_id is {type(sid).__name__} {str(sid)[:40]!r}, not a " \
            "non-empty string"
    if value is None:
        return "no prediction"
    try:
        text = prediction_text(value, fmt)
    except (RecursionError, ValueError):
        return "prediction nested too deeply"
    if text is None:
        allowed = "a string or a JSON object" if fmt == "tree" else "a string"
        return f"prediction is {type(value).__name__}, not {allowed}"
    return normalize_id(sid), text


def read_predictions(path: Path, fmt: str) -> Predictions:
    """The predictions of a UTF-8 JSON-lines file of ``{"sample_id", "prediction"}`` rows.

    The file is read line by line with at most :data:`MAX_LINE_BYTES` of a line in memory.
    The first row of a sample wins; later ones count as ``duplicates``. Blank lines are
    skipped; every other row that is not valid UTF-8 JSON, not an object, or has a
    ``sample_id`` that is not a non-empty string or a ``prediction`` that is not a string
    (a string or an object for ``--format tree``) is a :class:`BadRow`.

    Raises:
        InputError: the file cannot be read, is empty, is not UTF-8 (a UTF-16 byte-order mark,
            NUL bytes) or has no row that parses.
    """
    path = Path(path)
    preds = Predictions(path)
    try:
        fh = open(path, "rb")  # noqa: SIM115
    except OSError as exc:
        raise InputError(f"{path}: cannot read predictions ({exc})") from None
    with fh:
        _check_head(path, fh.peek(_HEAD_BYTES)[:_HEAD_BYTES])
        for number, raw in _physical_lines(fh, MAX_LINE_BYTES):
            if number == 1 and raw is not None and raw.startswith(b"\xef\xbb\xbf"):
                raw = raw[3:]  # a UTF-8 byte-order mark
            if raw is not None and not raw.strip():
                continue
            preds.rows += 1
            parsed = _parse_row(raw, fmt) if raw is not None else f"row longer than {MAX_LINE_BYTES >> 20} MiB"
            if isinstance(parsed, str):
                preds.bad.append(BadRow(number, parsed))
            elif parsed[0] in preds.texts:
                preds.duplicates += 1
            else:
                preds.texts[parsed[0]] = parsed[1]
    if not preds.rows:
        raise InputError(f"{path}: no prediction rows (only blank lines)")
    if not preds.parsed:
        first = preds.bad[0]
        raise InputError(f"{path}: no parsable prediction row ({preds.rows} rows; line {first.line}: {first.reason})")
    return preds


def prediction_key(sample_id: str, text: str, fmt: str, point_count: int, seed: int, version: str) -> str:
    """Identity of one evaluation (a stored row is reused only under the same key)."""
    blob = json.dumps([version, sample_id, fmt, point_count, seed, text], ensure_ascii=False)
    return hashlib.sha256(blob.encode("utf-8", "surrogatepass")).hexdigest()
