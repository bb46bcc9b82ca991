"""The Parquet tables of a release: ``parquet/{train,val,test}.parquet``, one row per sample.

:func:`parquet_schema` is the Arrow schema of every split's table (its columns are documented in
:data:`PARQUET_COLUMN_DOCS`, which the Croissant file carries). The packager feeds rows to
:class:`_SplitWriters`, which buffers them per split and flushes them in row groups of :data:`ROW_GROUP_SIZE`
(zstd, with statistics), each through :func:`cadforge.fsio.atomic_write` (a temporary file beside it, fsynced,
renamed into place and its folder fsynced on close).
"""

from __future__ import annotations

import contextlib
from pathlib import Path
from typing import TYPE_CHECKING

from cadforge.errors import CadforgeError
from cadforge.fsio import atomic_write, make_dirs
from cadforge.release.layout import SPLITS

if TYPE_CHECKING:
    import pyarrow as pa

ROW_GROUP_SIZE = 256

ParquetRow = dict[str, object]
"""One row of a split's table: column name -> value."""


def parquet_schema() -> pa.Schema:
    """The Arrow schema of every split's table."""
    import pyarrow as pa

    i32, i64, f64, s = pa.int32(), pa.int64(), pa.float64(), pa.string()
    return pa.schema([
        ("sample_id", s), ("relpath", s), ("split", s), ("slot", i64), ("level", i32), ("template", s),
        ("category", s), ("seed", i64), ("attempt", i32), ("num_features", i32), ("num_operations", i32),
        ("operations", s), ("op_counts", s), ("tree_nodes", i32), ("history_depth", i32),
        ("dependency_edges", i32), ("num_parameters", i32), ("faces", i32), ("edges", i32), ("vertices", i32),
        ("volume", f64), ("area", f64), ("bbox_x", f64), ("bbox_y", f64), ("bbox_z", f64),
        ("aspect_ratio", f64), ("program_lines", i32), ("ir_tokens", i32), ("program", s),
        ("feature_tree", s), ("training_ir", s), ("caption", s), ("description", s),
        ("construction_steps", s), ("llm_caption", s), ("llm_description", s), ("llm_source", s),
        ("signature", s), ("solid_hash", s),
    ])


PARQUET_COLUMN_DOCS = {
    "sample_id": "sample id (cf_<slot:07d>)", "relpath": "sample folder relative to the release root",
    "split": "train, val or test", "slot": "slot number (1-based)", "level": "complexity level 1-4",
    "template": "template family", "category": "part category", "seed": "the template seed",
    "attempt": "attempt number that was accepted", "num_features": "features (non-construction nodes)",
    "num_operations": "operations in the feature tree (all nodes)",
    "operations": "OP_ tokens in construction order, space-separated",
    "op_counts": "JSON object: OP_ token -> count", "tree_nodes": "feature tree nodes",
    "history_depth": "longest dependency chain", "dependency_edges": "dependency edges",
    "num_parameters": "declared parameters", "faces": "B-Rep faces", "edges": "B-Rep edges",
    "vertices": "B-Rep vertices", "volume": "solid volume (mm^3)", "area": "surface area (mm^2)",
    "bbox_x": "bounding box size X (mm)", "bbox_y": "bounding box size Y (mm)", "bbox_z": "bounding box size Z (mm)",
    "aspect_ratio": "largest / smallest bounding box side", "program_lines": "program lines",
    "ir_tokens": "training IR tokens", "program": "program.py text", "feature_tree": "feature_tree.json text",
    "training_ir": "training_ir.txt text", "caption": "deterministic caption (text/descriptions.json)",
    "description": "deterministic description (text/descriptions.json)",
    "construction_steps": "JSON list of construction step sentences",
    "llm_caption": "caption of the first row of text/llm_descriptions.jsonl",
    "llm_description": "description of the first row of text/llm_descriptions.jsonl",
    "llm_source": "source of that row (template paraphrase or an LLM)",
    "signature": "construction signature (sha256)", "solid_hash": "quantized solid signature (sha256)",
}


class _SplitWriters:
    """One ParquetWriter per split, fed row by row, flushed every ROW_GROUP_SIZE rows."""

    def __init__(self, folder: Path, row_group_size: int | None = None) -> None:
        import pyarrow.parquet as pq

        self.schema = parquet_schema()
        self.size = row_group_size or ROW_GROUP_SIZE
        self.paths = {name: folder / f"{name}.parquet" for name in SPLITS}
        make_dirs(folder)
        self._files = contextlib.ExitStack()
        handles = {name: self._files.enter_context(atomic_write(p, "wb")) for name, p in self.paths.items()}
        self.writers = {name: pq.ParquetWriter(handles[name], self.schema, compression="zstd",
                                               compression_level=3, write_statistics=True)
                        for name in SPLITS}
        self.buffers: dict[str, list[ParquetRow]] = {name: [] for name in SPLITS}
        self.rows = dict.fromkeys(SPLITS, 0)
        self.row_groups = dict.fromkeys(SPLITS, 0)

    def add(self, split: str, record: ParquetRow) -> None:
        self.buffers[split].append(record)
        if len(self.buffers[split]) >= self.size:
            self._flush(split)

    def _flush(self, split: str) -> None:
        import pyarrow as pa

        rows = self.buffers[split]
        if rows:
            table = pa.Table.from_pylist(rows, schema=self.schema)
            self.writers[split].write_table(table, row_group_size=self.size)
            self.rows[split] += len(rows)
            self.row_groups[split] += 1
            self.buffers[split] = []

    def close(self) -> None:
        """Flush and close every split; the files move into place, fsynced, with their folder."""
        for name in SPLITS:
            self._flush(name)
            self.writers[name].close()
        self._files.close()

    def abort(self) -> None:
        """Close the writers and remove the temporary files; the destinations are untouched."""
        for name in SPLITS:
            with contextlib.suppress(Exception):
                self.writers[name].close()
        with contextlib.suppress(_Aborted):
            self._files.__exit__(_Aborted, _Aborted(), None)


class _Aborted(CadforgeError):
    """Raised into the open atomic writes by :meth:`_SplitWriters.abort`, so each removes its temporary file."""
