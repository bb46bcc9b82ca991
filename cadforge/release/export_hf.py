"""``cadforge export RELEASE --to hf OUT``: a Hugging Face Hub-ready folder of typed Parquet shards.

Layout of ``OUT``::

    README.md                                   the card (front matter with configs and dataset_info)
    cadforge_export.json                        the source release (name, seed, versions, counts) and every shard's sha256
    data/L<level>/<split>-NNNNN-of-MMMMM.parquet  one row per sample, the columns of export_schema.EXPORT_COLUMNS

Rows are grouped by level so the per-level configs (``L1``..``L4``) are plain file globs, and ``default``
reads ``data/*/<split>-*.parquet``. ``MMMMM`` counts the shards of one level and split. Each shard holds at
most ``max_shard_bytes`` (the bytes written so far, plus the uncompressed size of the buffered rows and a footer
reserve, are kept under it; a single sample larger than the bound gets a shard of its own). Samples are read one
by one (a small thread pool, in order) and written in row groups of at most :data:`ROW_GROUP_ROWS` rows or
:data:`ROW_GROUP_BYTES`; only one row group is in memory. Every file read from a sample folder is checked
against the sha256 its ``metadata.json`` lists, and ``model.step`` also against the manifest's ``step`` hash,
so each row's ``step`` bytes hash to the release's recorded value.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from cadforge.errors import ReleaseError
from cadforge.fsio import make_dirs
from cadforge.release.export_schema import (
    EXPORT_COLUMNS,
    HASH_FIELDS,
    VIEW_COLUMNS,
    export_arrow_schema,
    export_features,
)
from cadforge.release.layout import MANIFEST_FILE, README_FILE, SPLITS
from cadforge.release.scan import PARAMETER_KEYS, ordered_map
from cadforge.release.storage import ReleasePath, read_json, release_path

if TYPE_CHECKING:
    import numpy as np
    import pyarrow as pa
    import pyarrow.parquet as pq

ROW_GROUP_ROWS = 100
ROW_GROUP_BYTES = 64 * 1024 * 1024
_SHARD_RESERVE = 64 * 1024
"""Bytes kept free in a shard for its footer (schema and row group index), besides twice the features metadata."""
_ROW_GROUP_OVERHEAD = 24 * 1024
"""Bytes counted per row group for page headers and its column chunk metadata (95 leaf columns)."""
EXPORT_FILE = "cadforge_export.json"
_ARRAY_COLUMNS = ("points", "normals", "face_ids")
_STATS_COLUMNS = ["sample_id", "split", "level", "template", "category", "seed", "num_features", "volume", "area"]
_FILE_HASH_SOURCES = {"program": "program.py", "feature_tree": "feature_tree.json", "training_ir": "training_ir.txt",
                      "step": "model.step", "point_cloud": "point_cloud.npz", "brep": "brep.json",
                      "mesh_glb": "model.glb"}


class HfExportError(ReleaseError, ValueError):
    """The release cannot be exported as it is (a sample file missing, altered or malformed)."""


@dataclass(frozen=True)
class HfShard:
    """One written shard: its path under the export, level, split, rows, file bytes, Arrow bytes and sha256."""

    path: str
    level: int
    split: str
    rows: int
    bytes: int
    num_bytes: int
    sha256: str


@dataclass(frozen=True)
class HfExport:
    """What :func:`write_hf_export` wrote."""

    out: Path
    rows: int
    shards: list[HfShard]
    files: list[str]
    total_bytes: int


@dataclass
class _Row:
    """One sample's row: the plain values, its three arrays and the estimate of its uncompressed size."""

    values: dict[str, Any]
    arrays: dict[str, np.ndarray]
    estimate: int


# reading one sample -------------------------------------------------------------------------------------------
class _Folder:
    """A sample folder whose files are read only through their ``metadata.json`` sha256."""

    def __init__(self, root: ReleasePath, entry: Mapping[str, Any]) -> None:
        self.sample_id = str(entry["sample_id"])
        self.path = root / str(entry["relpath"])
        try:
            meta = read_json(self.path / "metadata.json")
        except (OSError, ValueError) as exc:
            raise HfExportError(f"{self.sample_id}: metadata.json cannot be read: {exc}") from exc
        if not isinstance(meta, dict) or meta.get("sample_id") != self.sample_id:
            raise HfExportError(f"{self.sample_id}: metadata.json is not this sample's")
        self.meta: dict[str, Any] = meta
        self.listed = {f.get("path"): f.get("sha256") for f in meta.get("files", []) if isinstance(f, dict)}
        self.read_bytes = 0

    def data(self, rel: str) -> bytes:
        if rel not in self.listed:
            raise HfExportError(f"{self.sample_id}: metadata.json does not list {rel} (a release from an older cadforge? "
                                "regenerate it)")
        try:
            blob = (self.path / rel).read_bytes()
        except OSError as exc:
            raise HfExportError(f"{self.sample_id}: {rel} cannot be read: {exc}") from exc
        if hashlib.sha256(blob).hexdigest() != self.listed[rel]:
            raise HfExportError(f"{self.sample_id}: {rel} sha256 differs from metadata.json")
        self.read_bytes += len(blob)
        return blob

    def text(self, rel: str) -> str:
        try:
            return self.data(rel).decode("utf-8")
        except UnicodeDecodeError as exc:
            raise HfExportError(f"{self.sample_id}: {rel} is not UTF-8") from exc

    def json(self, rel: str) -> Any:
        try:
            return json.loads(self.text(rel))
        except ValueError as exc:
            raise HfExportError(f"{self.sample_id}: {rel} is not valid JSON: {exc}") from exc


def _point_arrays(folder: _Folder, points: int) -> dict[str, np.ndarray]:
    import numpy as np

    try:
        with np.load(io.BytesIO(folder.data("point_cloud.npz")), allow_pickle=False) as npz:
            arrays = {"points": npz["points"].astype(np.float32), "normals": npz["normals"].astype(np.float32),
                      "face_ids": npz["face_ids"].astype(np.int32)}
    except (KeyError, ValueError, OSError) as exc:
        raise HfExportError(f"{folder.sample_id}: point_cloud.npz unreadable: {exc}") from exc
    for key in ("points", "normals"):
        if arrays[key].shape != (points, 3):
            raise HfExportError(f"{folder.sample_id}: point_cloud.npz {key} has shape {arrays[key].shape}, the release "
                                f"records ({points}, 3)")
    if arrays["face_ids"].shape != (points,):
        raise HfExportError(f"{folder.sample_id}: point_cloud.npz face_ids has shape {arrays['face_ids'].shape}")
    return arrays


def _llm_rows(text: str) -> list[dict[str, Any]]:
    rows = []
    for line in text.splitlines():
        if line.strip():
            rec = json.loads(line)
            prompts = rec.get("prompts") if isinstance(rec.get("prompts"), list) else []
            rows.append({"caption": rec.get("caption"), "description": rec.get("description"),
                         "prompts": [str(p) for p in prompts], "source": rec.get("source"), "model": rec.get("model"),
                         "prompt_template_version": None if rec.get("prompt_template_version") is None
                         else str(rec["prompt_template_version"])})
    return rows


def _text_columns(folder: _Folder) -> dict[str, Any]:
    texts = folder.json("text/descriptions.json")
    if not isinstance(texts, dict):
        raise HfExportError(f"{folder.sample_id}: text/descriptions.json is not an object")
    steps = texts.get("construction_steps")
    try:
        llm = _llm_rows(folder.text("text/llm_descriptions.jsonl"))
    except ValueError as exc:
        raise HfExportError(f"{folder.sample_id}: text/llm_descriptions.jsonl is not JSON lines: {exc}") from exc
    out: dict[str, Any] = {k: texts.get(k) if isinstance(texts.get(k), str) else None
                           for k in ("caption", "short_caption", "summary", "description", "deterministic_caption")}
    out["construction_steps"] = [str(s) for s in steps] if isinstance(steps, list) else None
    out["facts"] = json.dumps(texts["facts"], sort_keys=True, ensure_ascii=False) if "facts" in texts else None
    out["llm_descriptions"] = llm
    return out


def _parameters(tree: Any, sample_id: str) -> list[dict[str, Any]]:
    try:
        return [{k: p.get(k) for k in PARAMETER_KEYS} for p in tree["parameters"]]  # the release Parquet's keys
    except (TypeError, KeyError, AttributeError) as exc:
        raise HfExportError(f"{sample_id}: feature_tree.json has no readable parameters list") from exc


def read_sample_row(root: ReleasePath, entry: Mapping[str, Any], points: int) -> _Row:
    """The export row of one manifest entry, every file checked against its recorded sha256."""
    folder = _Folder(root, entry)
    meta, sid = folder.meta, folder.sample_id
    step = folder.data("model.step")
    if hashlib.sha256(step).hexdigest() != (entry.get("hashes") or {}).get("step"):
        raise HfExportError(f"{sid}: model.step sha256 differs from the manifest's step hash")
    tree_text = folder.text("feature_tree.json")
    try:
        tree = json.loads(tree_text)
    except ValueError as exc:
        raise HfExportError(f"{sid}: feature_tree.json is not valid JSON: {exc}") from exc
    bbox = meta.get("bbox") or {}
    values: dict[str, Any] = {
        "sample_id": sid, "split": entry["split"], "level": entry["level"], "template": entry["template"],
        "category": entry["category"], "seed": meta.get("seed"), "num_features": meta.get("num_features"),
        "operations": list(meta.get("operations") or []),
        "op_counts": [{"op": k, "count": v} for k, v in sorted((meta.get("op_counts") or {}).items())],
        "parameters": _parameters(tree, sid), "volume": meta.get("volume"), "area": meta.get("area"),
        "bbox": {k: bbox.get(k) for k in ("min", "max", "size")},
        **{col: {"bytes": folder.data(f"images/canonical/{name}"), "path": None} for col, name in VIEW_COLUMNS.items()},
        "step": step, "mesh_glb": folder.data("model.glb"), "brep": folder.json("brep.json"),
        "program": folder.text("program.py"), "training_ir": folder.text("training_ir.txt"), "feature_tree": tree_text,
        **_text_columns(folder),
    }
    hashes = meta.get("hashes") or {}
    values["hashes"] = {**{k: folder.listed.get(rel) for k, rel in _FILE_HASH_SOURCES.items()},
                        "signature": hashes.get("signature"), "solid": hashes.get("solid")}
    arrays = _point_arrays(folder, points)
    assert set(values["hashes"]) == set(HASH_FIELDS)
    return _Row(values, arrays, folder.read_bytes + sum(a.nbytes for a in arrays.values()))


# writing -------------------------------------------------------------------------------------------------------
def _table(rows: Sequence[_Row], schema: pa.Schema, points: int) -> pa.Table:
    """One row group: the plain columns through ``from_pylist``, the arrays straight from numpy."""
    import numpy as np
    import pyarrow as pa

    plain = pa.schema([f for f in schema if f.name not in _ARRAY_COLUMNS])
    table = pa.Table.from_pylist([r.values for r in rows], schema=plain)
    columns: dict[str, pa.Array] = {}
    for key in ("points", "normals"):
        flat = pa.array(np.concatenate([r.arrays[key].reshape(-1) for r in rows]), type=pa.float32())
        columns[key] = pa.FixedSizeListArray.from_arrays(pa.FixedSizeListArray.from_arrays(flat, 3), points)
    ids = [r.arrays["face_ids"] for r in rows]
    offsets = np.concatenate([[0], np.cumsum([len(a) for a in ids])]).astype(np.int32)
    columns["face_ids"] = pa.ListArray.from_arrays(pa.array(offsets), pa.array(np.concatenate(ids), type=pa.int32()))
    arrays = [columns[f.name].cast(f.type) if f.name in columns else table.column(f.name) for f in schema]
    return pa.Table.from_arrays(arrays, schema=schema)


@dataclass
class _Group:
    """The shards of one level and split, written one at a time under temporary names."""

    out: Path
    level: int
    split: str
    schema: pa.Schema
    max_bytes: int
    points: int
    done: list[tuple[Path, int, int]] = field(default_factory=list)
    """(temporary path, rows, Arrow bytes) of each closed shard"""
    _buffer: list[_Row] = field(default_factory=list)
    _writer: pq.ParquetWriter | None = None
    _path: Path | None = None
    _rows: int = 0
    _groups: int = 0
    _pending: int = 0
    _written: int = 0
    _num_bytes: int = 0

    @property
    def folder(self) -> Path:
        return self.out / "data" / f"L{self.level}"

    def add(self, row: _Row) -> None:
        """Add one row; a new shard starts first if the row could take this one past the bound.

        The bytes already written are the file's size on disk (the writer is unbuffered), the buffered rows
        count their uncompressed size (an upper bound of what they will take), the footer a fixed reserve.
        """
        footer = _SHARD_RESERVE + 2 * len(self.schema.metadata[b"huggingface"]) + (self._groups + 2) * _ROW_GROUP_OVERHEAD
        if self._rows + len(self._buffer) and self._written + self._pending + row.estimate + footer > self.max_bytes:
            self._close_shard()
        self._buffer.append(row)
        self._pending += row.estimate
        if len(self._buffer) >= ROW_GROUP_ROWS or self._pending >= ROW_GROUP_BYTES:
            self._flush()

    def _flush(self) -> None:
        import pyarrow.parquet as pq

        if not self._buffer:
            return
        if self._writer is None:
            make_dirs(self.folder)
            self._path = self.folder / f".{self.split}-{len(self.done):05d}.parquet.partial"
            self._writer = pq.ParquetWriter(self._path, self.schema, compression="zstd", compression_level=3,
                                            write_statistics=_STATS_COLUMNS, **_chunking())
        table = _table(self._buffer, self.schema, self.points)
        self._writer.write_table(table, row_group_size=len(self._buffer))
        self._rows += len(self._buffer)
        self._groups += 1
        self._num_bytes += table.nbytes
        self._buffer, self._pending = [], 0
        self._written = self._path.stat().st_size if self._path is not None else 0

    def _close_shard(self) -> None:
        self._flush()
        if self._writer is not None and self._path is not None:
            self._writer.close()
            self.done.append((self._path, self._rows, self._num_bytes))
        self._writer, self._path = None, None
        self._rows = self._groups = self._pending = self._written = self._num_bytes = 0

    def close(self) -> list[HfShard]:
        """Close the last shard and give every shard its final ``-NNNNN-of-MMMMM`` name."""
        self._close_shard()
        shards = []
        for index, (temp, rows, num_bytes) in enumerate(self.done):
            final = self.folder / f"{self.split}-{index:05d}-of-{len(self.done):05d}.parquet"
            os.replace(temp, final)
            digest = hashlib.sha256(final.read_bytes()).hexdigest()
            shards.append(HfShard(final.relative_to(self.out).as_posix(), self.level, self.split, rows,
                                  final.stat().st_size, num_bytes, digest))
        return shards

    def abort(self) -> None:
        if self._writer is not None:
            self._writer.close()
        for path in [p for p, _, _ in self.done] + ([self._path] if self._path else []):
            path.unlink(missing_ok=True)


def _chunking() -> dict[str, Any]:
    """Content-defined pages where pyarrow has them (21+): the Hub's storage then deduplicates a re-upload."""
    import pyarrow as pa

    return {"use_content_defined_chunking": True} if int(pa.__version__.split(".")[0]) >= 21 else {}


def _ordered_entries(manifest: Mapping[str, Any]) -> list[dict[str, Any]]:
    entries = list(manifest.get("samples") or [])
    bad = [e.get("sample_id") for e in entries if e.get("split") not in SPLITS]
    if bad:
        raise HfExportError(f"manifest sample {bad[0]} has split {next(e['split'] for e in entries if e.get('sample_id') == bad[0])!r}, "
                            f"not one of {', '.join(SPLITS)} (a release from an older cadforge: regenerate or repackage it)")
    if not entries:
        raise HfExportError("the release has no samples to export")
    return sorted(entries, key=lambda e: (int(e["level"]), SPLITS.index(e["split"]), int(e["slot"])))


def _write_rows(release: ReleasePath, out: Path, entries: Sequence[dict[str, Any]], points: int, max_bytes: int,
                workers: int) -> list[HfShard]:
    schema = export_arrow_schema(points)
    shards: list[HfShard] = []
    group: _Group | None = None
    rows: Iterator[_Row] = ordered_map(lambda e: read_sample_row(release, e, points), entries, workers, chunk=8)
    try:
        for entry, row in zip(entries, rows, strict=True):
            key = (int(entry["level"]), str(entry["split"]))
            if group is None or (group.level, group.split) != key:
                if group is not None:
                    shards += group.close()
                group = _Group(out, key[0], key[1], schema, max_bytes, points)
            group.add(row)
        if group is not None:
            shards += group.close()
    except BaseException:
        if group is not None:
            group.abort()
        raise
    return shards


# the card and the summary --------------------------------------------------------------------------------------
def _configs(shards: Sequence[HfShard]) -> list[Any]:
    """``default`` (every level) then ``L<n>`` for each level present; only splits with rows."""
    from cadforge.release.dataset_card import CardConfig

    present = [s for s in SPLITS if any(sh.split == s for sh in shards)]
    configs = [CardConfig("default", {s: f"data/*/{s}-*.parquet" for s in present})]
    for level in sorted({sh.level for sh in shards}):
        splits = [s for s in SPLITS if any(sh.split == s and sh.level == level for sh in shards)]
        configs.append(CardConfig(f"L{level}", {s: f"data/L{level}/{s}-*.parquet" for s in splits}))
    return configs


def _dataset_info(configs: Sequence[Any], shards: Sequence[HfShard], points: int) -> list[dict[str, Any]]:
    features = export_features(points)._to_yaml_list()
    infos = []
    for config in configs:
        level = None if config.name == "default" else int(config.name[1:])
        chosen = [sh for sh in shards if level is None or sh.level == level]
        splits = [{"name": s, "num_bytes": sum(sh.num_bytes for sh in chosen if sh.split == s),
                   "num_examples": sum(sh.rows for sh in chosen if sh.split == s)} for s in config.data_files]
        infos.append({"config_name": config.name, "features": features, "splits": splits,
                      "download_size": sum(sh.bytes for sh in chosen),
                      "dataset_size": sum(sh.num_bytes for sh in chosen)})
    return infos


def _card(manifest: Mapping[str, Any], shards: Sequence[HfShard], points: int) -> str:
    from cadforge.release.dataset_card import CardColumn, ExportCard, render_export_card

    configs = _configs(shards)
    columns = [CardColumn(c.name, c.dtype.replace("[N,3]", f"[{points},3]"), c.description) for c in EXPORT_COLUMNS]
    largest = max(sh.bytes for sh in shards)
    note = (f"{len(shards)} shard(s), {sum(sh.bytes for sh in shards):,} bytes in all, the largest {largest:,} bytes; "
            f"{EXPORT_FILE} lists each shard with its rows and sha256.")
    head = {k: v for k, v in manifest.items() if k != "samples"}
    return render_export_card(ExportCard(manifest=head, configs=configs, dataset_info=_dataset_info(configs, shards, points),
                                         columns=columns, files_note=note))


def _summary(manifest: Mapping[str, Any], shards: Sequence[HfShard], max_bytes: int) -> dict[str, Any]:
    spec = manifest.get("spec") or {}
    return {
        "format": "cadforge-hf-export", "format_version": "1.0",
        "release": {"name": manifest.get("name"), "seed": spec.get("seed"), "version": spec.get("version"),
                    "versions": manifest.get("versions"), "counts": manifest.get("counts")},
        "max_shard_bytes": max_bytes, "rows": sum(sh.rows for sh in shards),
        "shards": [{"path": sh.path, "level": sh.level, "split": sh.split, "rows": sh.rows, "bytes": sh.bytes,
                    "sha256": sh.sha256} for sh in shards],
        "columns": [{"name": c.name, "dtype": c.dtype, "description": c.description} for c in EXPORT_COLUMNS],
    }


def write_hf_export(release: Path | str | ReleasePath, out: Path, *, max_shard_bytes: int, workers: int = 2) -> HfExport:
    """Write ``release`` as a Hub-ready folder into ``out`` (created; the caller makes it atomic).

    Raises ``ValueError`` for a non-positive bound, ``FileNotFoundError`` for a missing release or manifest,
    :class:`HfExportError` for a sample that cannot be exported as recorded.
    """
    from cadforge.fsio import write_json, write_text

    release, out = release_path(release), Path(out)
    if max_shard_bytes <= 0:
        raise ValueError(f"max_shard_bytes must be positive, got {max_shard_bytes}")
    if not (release / MANIFEST_FILE).is_file():
        raise FileNotFoundError(f"{release}: no {MANIFEST_FILE} (not a packaged release folder)")
    try:
        import datasets  # noqa: F401 - the features, and what reads the export
    except ImportError as exc:  # pragma: no cover - a dependency of cadforge
        raise HfExportError("the hf export needs the 'datasets' package (pip install datasets)") from exc
    manifest = read_json(release / MANIFEST_FILE)
    points = int((manifest.get("spec") or {}).get("point_count") or 2048)
    entries = _ordered_entries(manifest)
    make_dirs(out)
    shards = _write_rows(release, out, entries, points, max_shard_bytes, workers)
    write_text(out / README_FILE, _card(manifest, shards, points))
    write_json(out / EXPORT_FILE, _summary(manifest, shards, max_shard_bytes), sort_keys=True)
    files = [README_FILE, EXPORT_FILE, *(sh.path for sh in shards)]
    return HfExport(out=out, rows=sum(sh.rows for sh in shards), shards=shards, files=files,
                    total_bytes=sum((out / f).stat().st_size for f in files))
