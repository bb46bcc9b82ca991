"""Writing the packaged files of a release durably and deterministically.

Every packaged file goes through :func:`write_atomic` (:func:`cadforge.fsio.write_bytes`: a temporary name
beside it, fsynced, renamed into place, its folder fsynced) and JSON through :func:`dump_json` (2-space indent,
UTF-8, trailing newline). :func:`write_static_files` writes the split lists, the JSON Schemas and the
vocabularies; :func:`remove_stale_packaging_temps` removes what a killed packaging run left.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from importlib import resources
from pathlib import Path

from cadforge.crashpoint import crash_point
from cadforge.fsio import remove_stale_temps, write_bytes
from cadforge.release.layout import SPLITS, split_list_path

PACKAGED_FOLDERS = ("", "splits", "parquet", "schema", "vocab")
"""The folders (relative to the release root) that packaging writes files into."""

RELEASE_SCHEMAS = ("feature_tree", "brep", "metadata", "dataset_manifest", "quality_report", "scheduler_report")
"""Schemas copied into ``<release>/schema/`` (``<name>.schema.json``)."""

VOCAB_FILES = ("vocab/op_tokens.txt", "vocab/feature_labels.txt", "vocab/ir_tokens.txt")


def write_atomic(path: Path, data: str | bytes) -> None:
    """Write one packaged file durably (:func:`cadforge.fsio.write_bytes`); ``str`` is written as UTF-8."""
    write_bytes(path, data.encode("utf-8") if isinstance(data, str) else data)
    crash_point("package.file")


def remove_stale_packaging_temps(root: Path) -> list[str]:
    """Remove the temporary files a killed packaging run left in the packaged folders."""
    removed: list[str] = []
    for rel in PACKAGED_FOLDERS:
        removed += [f"{rel}/{name}".lstrip("/") for name in remove_stale_temps(root / rel)]
    return removed


def dump_json(obj: object) -> str:
    """The release's JSON text form: 2-space indent, UTF-8, trailing newline."""
    return json.dumps(obj, indent=2, ensure_ascii=False, allow_nan=False) + "\n"


def _lines(items: Sequence[str]) -> str:
    return "".join(f"{item}\n" for item in items)


def write_static_files(root: Path, splits: Mapping[str, Sequence[str]], op_tokens: Sequence[str],
                       labels: Sequence[str], ir_tokens: Sequence[str]) -> None:
    """``splits/<split>.txt``, ``schema/<name>.schema.json`` and ``vocab/*.txt``, in that order."""
    for name in SPLITS:
        write_atomic(root / split_list_path(name), _lines(splits[name]))
    for name in RELEASE_SCHEMAS:
        text = resources.files("cadforge.schema").joinpath(f"{name}.schema.json").read_bytes()
        write_atomic(root / "schema" / f"{name}.schema.json", text)
    for rel, items in zip(VOCAB_FILES, (op_tokens, labels, ir_tokens), strict=True):
        write_atomic(root / rel, _lines(items))

