"""Reading one committed sample folder for packaging: :func:`scan_sample` -> :class:`ScannedSample`.

A scan hashes every file of the folder against the ``files`` list of its ``metadata.json`` and the
hashes the release state recorded, notes per modality whether the files are ``ok``, ``missing``,
``invalid`` or ``hash_mismatch`` (with a problem line for each), collects the operation tokens and
feature labels (for coverage) and builds the sample's Parquet row. :func:`ordered_map` runs scans on
a small thread pool, in slot order.
"""

from __future__ import annotations

import contextlib
import json
import tempfile
from collections.abc import Callable, Iterator, Mapping, Sequence
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

from cadforge.release.layout import CONTENT_HASH_FILES, MODALITIES, SAMPLE_FILES
from cadforge.release.package_rows import PackagedSample
from cadforge.release.parquet_tables import ParquetRow
from cadforge.release.storage import ReleasePath, fetch_folder, file_digest, read_json
from cadforge.release.storage import read_text as read_text

MANIFEST_HASHES = ("program", "tree", "ir", "step", "mesh", "pointcloud", "signature", "solid")
"""The per-sample hashes the manifest carries (and ``metadata.json`` must agree on)."""

_CAPTION_KEYS = ("caption", "short_caption", "deterministic_caption", "summary")
_DESCRIPTION_KEYS = ("description", "summary")


_T = TypeVar("_T")
_R = TypeVar("_R")


@dataclass
class ScannedSample:
    """What packaging learns from one sample folder."""

    status: dict[str, str] = field(default_factory=dict)
    """modality -> ``ok`` / ``missing`` / ``invalid`` / ``hash_mismatch``"""
    problems: list[str] = field(default_factory=list)
    operations: list[str] = field(default_factory=list)
    """the distinct operation tokens the sample uses, sorted"""
    labels: list[str] = field(default_factory=list)
    """the distinct feature labels of its tree, sorted"""
    versions: Any = None
    """the library versions its ``metadata.json`` names (None when unreadable)"""
    record: ParquetRow = field(default_factory=dict)
    """its Parquet row, without the ``split`` column"""


@dataclass(frozen=True)
class _SampleTexts:
    tree_text: str | None
    labels: list[str]
    texts: dict[str, Any]
    llm: dict[str, Any]


def scan_sample(root: ReleasePath, row: PackagedSample) -> ScannedSample:
    """Read one sample folder (local, or a bucket's prefix): per-modality completeness, problems, coverage
    sets and its Parquet row. A bucket's sample is first fetched whole into a temporary local folder, its
    objects downloaded concurrently (:func:`~cadforge.release.storage.fetch_folder`), and read there."""
    if not isinstance(root, Path):
        with tempfile.TemporaryDirectory(prefix="cadforge-scan-") as tmp:
            fetch_folder(root / row.relpath, Path(tmp) / row.relpath)
            return scan_sample(Path(tmp), row)
    folder = root / row.relpath
    scan = ScannedSample()
    meta = _read_metadata(folder, row, scan)
    listed = _check_metadata(meta, row, scan) if meta is not None else {}
    file_sha = _check_files(folder, row, listed, scan)
    _check_content_hashes(row, file_sha, scan)
    texts = _read_texts(folder)
    m = meta or {}
    operations = m.get("operations") or []
    scan.operations, scan.labels, scan.versions = sorted(set(operations)), texts.labels, m.get("versions")
    scan.record = _parquet_record(folder, row, meta, texts)
    return scan


def _read_metadata(folder: ReleasePath, row: PackagedSample, scan: ScannedSample) -> dict[str, Any] | None:
    try:
        meta = read_json(folder / "metadata.json")
        if not isinstance(meta, dict):
            raise ValueError("not an object")
        return meta
    except FileNotFoundError:
        scan.status["metadata"] = "missing"
        scan.problems.append(f"{row.sample_id}: metadata.json missing")
    except (OSError, ValueError) as exc:
        scan.status["metadata"] = "invalid"
        scan.problems.append(f"{row.sample_id}: metadata.json unreadable: {exc}")
    return None


def _check_metadata(meta: dict[str, Any], row: PackagedSample, scan: ScannedSample) -> dict[object, object]:
    """``metadata.json`` against the state; returns its ``files`` list as ``{path: sha256}``."""
    sid = row.sample_id
    listed: dict[object, object] = {f.get("path"): f.get("sha256") for f in meta.get("files", []) if isinstance(f, dict)}
    mismatch = []
    if meta.get("sample_id") != sid or meta.get("relpath") != row.relpath:
        mismatch.append("sample_id/relpath")
    mhashes = meta.get("hashes") or {}
    mismatch += [k for k in MANIFEST_HASHES if mhashes.get(k) != row.hash(k)]
    unlisted = [p for p in SAMPLE_FILES if p not in listed]
    if mismatch:
        scan.status["metadata"] = "hash_mismatch"
        scan.problems.append(f"{sid}: metadata.json disagrees with the state on {', '.join(mismatch)}")
    elif unlisted:
        scan.status["metadata"] = "missing"
        scan.problems.append(f"{sid}: metadata.json does not list {', '.join(unlisted[:3])}")
    else:
        scan.status["metadata"] = "ok"
    return listed


def _check_files(folder: ReleasePath, row: PackagedSample, listed: Mapping[object, object], scan: ScannedSample) -> dict[str, str]:
    """Hash every file of every modality but metadata against ``listed``; returns ``{path: sha256}`` of those read."""
    file_sha: dict[str, str] = {}
    for modality, paths in MODALITIES.items():
        if modality == "metadata":
            continue
        state = "ok"
        for rel in paths:
            path = folder / rel
            if not path.is_file():
                state = "missing"
                scan.problems.append(f"{row.sample_id}: {rel} missing")
                break
            digest = file_digest(path)[0]
            file_sha[rel] = digest
            if rel not in listed or listed[rel] != digest:
                state = "hash_mismatch"
                scan.problems.append(f"{row.sample_id}: {rel} sha256 differs from metadata.json")
                break
        scan.status[modality] = state
    return file_sha


def _check_content_hashes(row: PackagedSample, file_sha: Mapping[str, str], scan: ScannedSample) -> None:
    for key, rel in CONTENT_HASH_FILES.items():
        if rel in file_sha and row.hash(key) != file_sha[rel]:
            modality = _modality_of(rel)
            if scan.status.get(modality) == "ok":
                scan.status[modality] = "hash_mismatch"
            scan.problems.append(f"{row.sample_id}: {rel} sha256 differs from the recorded {key} hash")


def _modality_of(rel: str) -> str:
    return next(k for k, paths in MODALITIES.items() if rel in paths)


def _read_texts(folder: ReleasePath) -> _SampleTexts:
    labels: list[str] = []
    tree_text = read_text(folder / "feature_tree.json")
    if tree_text is not None:
        with contextlib.suppress(ValueError, TypeError, KeyError):
            labels = sorted({n["label"] for n in json.loads(tree_text)["features"]})
    texts: dict[str, Any] = {}
    with contextlib.suppress(OSError, ValueError):
        loaded = read_json(folder / "text" / "descriptions.json")
        texts = loaded if isinstance(loaded, dict) else {}
    llm: dict[str, Any] = {}
    llm_text = read_text(folder / "text" / "llm_descriptions.jsonl")
    if llm_text:
        with contextlib.suppress(ValueError):
            first = json.loads(llm_text.splitlines()[0])
            llm = first if isinstance(first, dict) else {}
    return _SampleTexts(tree_text, labels, texts, llm)


def _first_text(doc: Mapping[str, Any], keys: tuple[str, ...]) -> str | None:
    for key in keys:
        value = doc.get(key)
        if isinstance(value, str) and value:
            return value
    return None


def _text_or_none(doc: Mapping[str, Any], key: str) -> str | None:
    value = doc.get(key)
    return value if isinstance(value, str) else None


def _parquet_record(folder: ReleasePath, row: PackagedSample, meta: dict[str, Any] | None, texts: _SampleTexts) -> ParquetRow:
    m = meta or {}
    counts = m.get("counts") or {}
    bbox = (m.get("bbox") or {}).get("size") or [None, None, None]
    operations = m.get("operations") or []
    steps = texts.texts.get("construction_steps")
    return {
        "sample_id": row.sample_id, "relpath": row.relpath, "slot": row.slot, "level": row.level,
        "template": row.template, "category": row.category, "seed": row.seed, "attempt": row.attempt,
        "num_features": m.get("num_features"), "num_operations": len(operations) if meta else None,
        "operations": list(operations) if meta else None,
        "op_counts": [{"op": k, "count": v} for k, v in sorted((m.get("op_counts") or {}).items())] if meta else None,
        "parameters": _parameters(texts.tree_text),
        "tree_nodes": counts.get("tree_nodes"), "history_depth": counts.get("depth"),
        "dependency_edges": counts.get("dependency_edges"), "num_parameters": counts.get("parameters"),
        "faces": counts.get("faces"), "edges": counts.get("edges"), "vertices": counts.get("vertices"),
        "volume": m.get("volume"), "area": m.get("area"),
        "bbox_x": bbox[0], "bbox_y": bbox[1], "bbox_z": bbox[2],
        "aspect_ratio": (m.get("bbox") or {}).get("aspect_ratio"),
        "program_lines": counts.get("program_lines"), "ir_tokens": counts.get("ir_tokens"),
        "program": read_text(folder / "program.py"), "feature_tree": texts.tree_text,
        "training_ir": read_text(folder / "training_ir.txt"),
        "caption": _first_text(texts.texts, _CAPTION_KEYS), "description": _first_text(texts.texts, _DESCRIPTION_KEYS),
        "short_caption": _text_or_none(texts.texts, "short_caption"), "summary": _text_or_none(texts.texts, "summary"),
        "construction_steps": [str(x) for x in steps] if isinstance(steps, list) else None,
        "llm_caption": _text_or_none(texts.llm, "caption"),
        "llm_description": _text_or_none(texts.llm, "description"),
        "llm_source": _text_or_none(texts.llm, "source"),
        "signature": row.hash("signature"), "solid_hash": row.hash("solid"),
    }


PARAMETER_KEYS = ("name", "value", "min", "max", "semantic_type", "expression")


def _parameters(tree_text: str | None) -> list[dict[str, Any]] | None:
    """The feature tree's declared parameters (name, value, min, max, semantic_type, expression); None if unreadable."""
    if tree_text is None:
        return None
    try:
        declared = json.loads(tree_text)["parameters"]
        return [{k: p.get(k) for k in PARAMETER_KEYS} for p in declared]
    except (ValueError, TypeError, KeyError, AttributeError):
        return None


def ordered_map(fn: Callable[[_T], _R], items: Sequence[_T], workers: int, chunk: int = 64) -> Iterator[_R]:
    """``map(fn, items)`` in order, on a thread pool, with at most ``chunk * 2`` results pending."""
    if workers <= 1:
        yield from map(fn, items)
        return
    with ThreadPoolExecutor(max_workers=workers) as pool:
        pending: list[Future[_R]] | None = None
        for start in range(0, len(items), chunk):
            batch = [pool.submit(fn, item) for item in items[start:start + chunk]]
            if pending is not None:
                for fut in pending:
                    yield fut.result()
            pending = batch
        for fut in pending or []:
            yield fut.result()
