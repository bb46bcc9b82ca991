"""The Parquet tables of a release: ``parquet/{train,val,test}.parquet``, one row per sample.

Columns are typed: ``operations`` and ``construction_steps`` are lists of strings, ``op_counts`` a map
written as a list of ``{op, count}`` (``datasets`` reads no Arrow map type), ``parameters`` a list of structs.

:func:`parquet_schema` is the Arrow schema of every split's table (its columns are documented in
:data:`PARQUET_COLUMN_DOCS`, which the Croissant file carries). The packager feeds rows to
:class:`_SplitWriters`, which buffers them per split and flushes them in row groups of :data:`ROW_GROUP_SIZE`
(zstd, with statistics), each through :func:`cadforge.fsio.atomic_write` (a temporary file beside it, fsynced,
renamed into place and its folder fsynced on close).
"""

from __future__ import annotations

import contextlib
from pathlib import Path, PurePosixPath
from typing import TYPE_CHECKING

from cadforge.errors import CadforgeError
from cadforge.fsio import atomic_write, make_dirs
from cadforge.release.layout import SPLITS, split_table_path

if TYPE_CHECKING:
    import pyarrow as pa

ROW_GROUP_SIZE = 256

ParquetRow = dict[str, object]
"""One row of a split's table: column name -> value."""


def parquet_schema() -> pa.Schema:
    """The Arrow schema of every split's table; each field carries its description (field metadata ``description``)."""
    import pyarrow as pa

    i32, i64, f64, s = pa.int32(), pa.int64(), pa.float64(), pa.string()
    strings = pa.list_(s)
    columns: list[tuple[str, pa.DataType]] = [
        ("sample_id", s), ("relpath", s), ("split", s), ("slot", i64), ("level", i32), ("template", s),
        ("category", s), ("seed", i64), ("attempt", i32), ("num_features", i32), ("num_operations", i32),
        ("operations", strings), ("op_counts", pa.list_(pa.struct([("op", s), ("count", i32)]))),
        ("parameters", pa.list_(pa.struct([("name", s), ("value", f64), ("min", f64), ("max", f64),
                                           ("semantic_type", s), ("expression", s)]))),
        ("tree_nodes", i32), ("history_depth", i32),
        ("dependency_edges", i32), ("num_parameters", i32), ("faces", i32), ("edges", i32), ("vertices", i32),
        ("volume", f64), ("area", f64), ("bbox_x", f64), ("bbox_y", f64), ("bbox_z", f64),
        ("aspect_ratio", f64), ("program_lines", i32), ("ir_tokens", i32), ("program", s),
        ("feature_tree", s), ("training_ir", s), ("caption", s), ("short_caption", s), ("summary", s),
        ("description", s), ("construction_steps", strings), ("llm_caption", s), ("llm_description", s),
        ("llm_source", s), ("signature", s), ("solid_hash", s),
    ]
    return pa.schema([pa.field(name, kind, metadata={b"description": PARQUET_COLUMN_DOCS[name].encode()})
                      for name, kind in columns])


PARQUET_COLUMN_DOCS = {
    "sample_id": "sample id (cf_<slot:07d>)", "relpath": "sample folder relative to the release root",
    "split": "train, validation or test", "slot": "slot number (1-based)", "level": "complexity level 1-4",
    "template": "template family", "category": "part category", "seed": "the template seed",
    "attempt": "attempt number that was accepted", "num_features": "features (non-construction nodes)",
    "num_operations": "operations in the feature tree (all nodes)",
    "operations": "OP_ tokens in construction order",
    "op_counts": "OP_ token -> count (a map, as a list of {op, count} entries sorted by op)",
    "parameters": "declared parameters of the feature tree: name, value, min, max, semantic_type, expression "
                  "(null unless derived)", "tree_nodes": "feature tree nodes",
    "history_depth": "longest dependency chain", "dependency_edges": "dependency edges",
    "num_parameters": "declared parameters", "faces": "B-Rep faces", "edges": "B-Rep edges",
    "vertices": "B-Rep vertices", "volume": "solid volume (mm^3)", "area": "surface area (mm^2)",
    "bbox_x": "bounding box size X (mm)", "bbox_y": "bounding box size Y (mm)", "bbox_z": "bounding box size Z (mm)",
    "aspect_ratio": "largest / smallest bounding box side", "program_lines": "program lines",
    "ir_tokens": "training IR tokens", "program": "program.py text", "feature_tree": "feature_tree.json text",
    "training_ir": "training_ir.txt text", "caption": "deterministic caption (text/descriptions.json)",
    "short_caption": "short caption (text/descriptions.json)", "summary": "one-sentence summary (text/descriptions.json)",
    "description": "deterministic description (text/descriptions.json)",
    "construction_steps": "construction step sentences, one per feature in tree order",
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
        self.paths = {name: folder / PurePosixPath(split_table_path(name)).name for name in SPLITS}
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
