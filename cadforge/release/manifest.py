"""The dataset manifest of a release: ``dataset_manifest.json``.

:func:`build_manifest` assembles its head (spec, versions, template catalog, counts, layout) and
:func:`write_manifest` writes it with the sample list streamed one compact object per line (greppable,
diffable, never held as one string for a large release).
"""

from __future__ import annotations

import json
from collections import Counter
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from cadforge.crashpoint import crash_point
from cadforge.fsio import atomic_write
from cadforge.release.layout import MANIFEST_FILE, SAMPLE_FILES, SPLITS, split_list_path, split_table_path
from cadforge.release.package_files import dump_json
from cadforge.release.package_rows import PackagedSample
from cadforge.release.scan import MANIFEST_HASHES
from cadforge.release.spec import ReleaseSpec

Json = dict[str, Any]


def template_catalog(spec: ReleaseSpec) -> list[Json]:
    """``{name, category, level, description}`` of every family the spec allows (level, name order)."""
    from cadforge.templates import all_templates

    chosen = set(spec.templates) if spec.templates is not None else None
    return [{"name": t.name, "category": t.category, "level": t.level, "description": t.description}
            for t in all_templates() if chosen is None or t.name in chosen]


def build_manifest(spec: ReleaseSpec, versions: Any, rows: Sequence[PackagedSample], targets: Mapping[int, int],
                   splits: Mapping[str, Sequence[str]], split_targets: Sequence[int]) -> Json:
    """The manifest without its ``samples`` list (which :func:`write_manifest` appends)."""
    per_level = Counter(r.level for r in rows)
    return {
        "schema_version": "1.0",
        "name": spec.name,
        "spec": spec.model_dump(mode="json"),
        "versions": versions,
        "template_catalog": template_catalog(spec),
        "counts": {
            "samples": len(rows),
            "targets": {f"L{lvl}": int(targets[lvl]) for lvl in sorted(targets)},
            "per_level": {f"L{lvl}": per_level.get(lvl, 0) for lvl in sorted(set(targets) | set(per_level))},
            "per_split": {name: len(splits[name]) for name in SPLITS},
            "split_targets": dict(zip(SPLITS, split_targets, strict=False)),
            "split_files": {name: {"samples": len(splits[name]), "list": split_list_path(name),
                                   "table": split_table_path(name)} for name in SPLITS},
            "per_template": dict(sorted(Counter(r.template for r in rows).items())),
            "per_category": dict(sorted(Counter(r.category for r in rows).items())),
        },
        "layout": {"sample_files": ["metadata.json", *SAMPLE_FILES], "splits": {s: split_list_path(s) for s in SPLITS},
                   "parquet": {s: split_table_path(s) for s in SPLITS}},
        "view_conventions": view_conventions(spec.image_size),
    }


def view_conventions(image_size: int) -> Json:
    """The canonical views' cameras (:func:`cadforge.geometry.view_set.view_conventions`) for the release's image size."""
    from cadforge.geometry.view_set import view_conventions as conventions

    out: Json = json.loads(json.dumps(conventions(image_size)))
    return out


def manifest_entry(row: PackagedSample, split: str) -> Json:
    """One sample's line of the manifest's ``samples`` list."""
    return {"sample_id": row.sample_id, "slot": row.slot, "relpath": row.relpath, "split": split, "level": row.level,
            "template": row.template, "category": row.category,
            "hashes": {k: row.hash(k) for k in MANIFEST_HASHES}}


def write_manifest(root: Path, manifest: Json, rows: Sequence[PackagedSample], split_of: Mapping[str, str]) -> None:
    """Write ``dataset_manifest.json`` durably, the sample list one compact object per line."""
    with atomic_write(root / MANIFEST_FILE) as fh:
        head = dump_json(manifest).rstrip("\n")
        fh.write(head[:-1].rstrip() + ',\n  "samples": [')
        for i, r in enumerate(rows):
            entry = manifest_entry(r, split_of[r.relpath])
            fh.write(("\n    " if i == 0 else ",\n    ") + json.dumps(entry, ensure_ascii=False, separators=(", ", ": ")))
        fh.write("\n  ]\n}\n" if rows else "]\n}\n")
    crash_point("package.file")
