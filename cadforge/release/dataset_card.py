"""The dataset cards: the release folder's ``README.md`` and the Hugging Face export's ``README.md``.

Both are Hugging Face dataset cards: YAML front matter (license, names, languages, creators, sizes, task
categories, tags, ``configs`` and, for the export, ``dataset_info``), then the card's sections (summary,
how to load, fields, how the data was made, view conventions, splits, limitations, license, citation, verify).

- :func:`dataset_card` renders the release folder's card from the spec, the manifest, the quality report and
  the Parquet files; its ``configs`` point at ``parquet/<stem>.parquet`` per split, so
  ``datasets.load_dataset(<release folder>, split="validation")`` reads the rows.
- :func:`render_export_card` renders the export's card from an :class:`ExportCard` (the exporter fills it).

The text is a pure function of its inputs (no dates, no host names): the same release gives the same card.
The sections both cards share are in :mod:`cadforge.release.card_sections`. The release's data license
(:data:`DATA_LICENSE`, :data:`DATA_LICENSE_URL`) is stated in the cards and in the Croissant file.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import yaml

from cadforge.release import card_sections as sections
from cadforge.release.card_sections import DATA_LICENSE, DATA_LICENSE_URL
from cadforge.release.layout import MODALITIES, SPLITS
from cadforge.release.spec import ReleaseSpec

__all__ = ["DATA_LICENSE", "DATA_LICENSE_URL", "TAGS", "TASK_CATEGORIES", "CardColumn", "CardConfig", "ExportCard",
           "dataset_card", "front_matter", "level_split_counts", "render_export_card", "size_category"]

TASK_CATEGORIES = ("text-to-3d", "image-to-3d", "text-generation")
"""Hub task ids the data serves: text -> solid/program, views -> solid/program, program text generation."""
TAGS = ("cad", "b-rep", "step", "code-generation", "point-cloud", "mesh", "multimodal", "synthetic")

Json = dict[str, Any]


@dataclass(frozen=True)
class CardConfig:
    """One ``configs`` entry: a config name and its data files per split."""

    name: str  # "default", "L1".."L4"
    data_files: dict[str, str]  # split name -> path glob relative to the card's folder


@dataclass(frozen=True)
class CardColumn:
    """One row of the card's field table."""

    name: str
    dtype: str  # human readable, e.g. "Image (PNG)", "float32[2048,3]"
    description: str


@dataclass(frozen=True)
class ExportCard:
    """What the export's card is rendered from."""

    manifest: dict[str, Any]  # the release's dataset_manifest.json head (name, spec, versions, counts, template_catalog...)
    configs: list[CardConfig]
    dataset_info: list[dict[str, Any]]  # HF ``dataset_info`` entries (config_name, features, splits, sizes)
    columns: list[CardColumn]
    files_note: str = ""  # e.g. shard count and sizes


# front matter ----------------------------------------------------------------------------------------
def size_category(n: int) -> str:
    """The Hub's ``size_categories`` bucket of ``n`` rows."""
    for bound, name in ((1_000, "n<1K"), (10_000, "1K<n<10K"), (100_000, "10K<n<100K"), (1_000_000, "100K<n<1M"),
                        (10_000_000, "1M<n<10M")):
        if n < bound:
            return name
    return "10M<n<100M"


def front_matter(pretty_name: str, samples: int, configs: Sequence[CardConfig],
                 dataset_info: Sequence[Mapping[str, Any]] = ()) -> list[str]:
    """The YAML front matter block (``---`` lines included) of a card."""
    data: Json = {
        "license": DATA_LICENSE.lower(),
        "pretty_name": pretty_name,
        "language": ["en"],
        "language_creators": ["machine-generated"],
        "annotations_creators": ["machine-generated"],
        "multilinguality": ["monolingual"],
        "source_datasets": ["original"],
        "size_categories": [size_category(samples)],
        "task_categories": list(TASK_CATEGORIES),
        "tags": list(TAGS),
    }
    entries = [c for c in configs if c.data_files]
    if entries:
        data["configs"] = [{"config_name": c.name,
                            "data_files": [{"split": s, "path": p} for s, p in c.data_files.items()],
                            **({"default": True} if c.name == "default" and len(entries) > 1 else {})}
                           for c in entries]
    if dataset_info:
        data["dataset_info"] = [dict(d) for d in dataset_info]
    text = yaml.safe_dump(data, sort_keys=False, allow_unicode=True, default_flow_style=False, width=10_000)
    return ["---", *text.rstrip("\n").split("\n"), "---", ""]


# the release folder's card ---------------------------------------------------------------------------
def dataset_card(spec: ReleaseSpec, manifest: Json, quality: Json, parquet_files: Json,
                 level_splits: Mapping[str, Mapping[str, int]] | None = None) -> str:
    """README.md of the release folder (Hugging Face front matter, then the card).

    ``level_splits`` (``{split: {"L3": samples, ...}}``), when given, adds the samples per level of each split."""
    n = manifest["counts"]["samples"]
    config = CardConfig("default", {s: parquet_files[s]["path"] for s in SPLITS if parquet_files[s]["rows"] > 0})
    lines = [*front_matter(spec.name, n, [config]),
             *sections.summary(manifest, "release"), *_load_release(config, level_splits), *_fields(_release_columns()),
             *_counts(manifest, {s: parquet_files[s]["rows"] for s in SPLITS}, "parquet rows"),
             *sections.how_made(manifest), *sections.views(manifest),
             *sections.splits(manifest, spec.template_disjoint_splits, level_splits),
             *_layout(spec), *_quality(quality, n), *sections.limitations(), *sections.license_section(),
             *sections.citation(manifest), *_verify_release()]
    return "\n".join(lines)


def level_split_counts(levels: Iterable[tuple[int, str]]) -> dict[str, dict[str, int]]:
    """``{split: {"L<level>": samples}}`` of ``(level, split)`` pairs, every split of :data:`SPLITS` present."""
    out: dict[str, dict[str, int]] = {s: {} for s in SPLITS}
    for level, split in levels:
        row = out.setdefault(split, {})
        row[f"L{level}"] = row.get(f"L{level}", 0) + 1
    return {s: dict(sorted(row.items())) for s, row in out.items()}


def _release_columns() -> list[CardColumn]:
    """The release Parquet's columns: Arrow type, and the field's description (schema metadata or the docs table)."""
    from cadforge.release import parquet_tables

    docs: Mapping[str, str] = getattr(parquet_tables, "PARQUET_COLUMN_DOCS", {})
    out = []
    for f in parquet_tables.parquet_schema():
        meta = f.metadata or {}
        desc = meta.get(b"description", b"").decode() or docs.get(f.name, "")
        out.append(CardColumn(f.name, _arrow_type(f.type), desc))
    return out


def _arrow_type(t: Any) -> str:
    """An Arrow type in short words: ``list<string>``, ``list<struct{op: string, count: int32}>``, ``float64``."""
    import pyarrow as pa

    if pa.types.is_list(t) or pa.types.is_large_list(t) or pa.types.is_fixed_size_list(t):
        size = f", {t.list_size}" if pa.types.is_fixed_size_list(t) else ""
        return f"list<{_arrow_type(t.value_type)}{size}>"
    if pa.types.is_struct(t):
        return "struct{" + ", ".join(f"{t.field(i).name}: {_arrow_type(t.field(i).type)}" for i in range(t.num_fields)) + "}"
    if pa.types.is_map(t):
        return f"map<{_arrow_type(t.key_type)}, {_arrow_type(t.item_type)}>"
    return {"double": "float64", "float": "float32"}.get(str(t), str(t))


def _load_release(config: CardConfig, level_splits: Mapping[str, Mapping[str, int]] | None) -> list[str]:
    split = "validation" if "validation" in config.data_files else next(iter(config.data_files), "train")
    present = sorted(lv for lv, n in (level_splits or {}).get(split, {}).items() if n > 0)
    levels = f", levels=({present[-1][1:]},)" if present else ""
    return [
        "## How to load",
        "",
        "The Parquet tables (one row per sample: ids, counts, measures, program, feature tree, IR, text) with "
        "🤗 Datasets; the card's `configs` name the split files:",
        "",
        "```python",
        "from datasets import load_dataset",
        "",
        f'rows = load_dataset("path/to/this/folder", split="{split}")',
        'print(rows[0]["sample_id"], rows[0]["caption"])',
        "```",
        "",
        "Every modality of a sample (views, point cloud, STEP, mesh, B-Rep records, text) with cadforge's loader, "
        "a map-style dataset that a PyTorch `DataLoader` accepts as is:",
        "",
        "```python",
        "from cadforge.data import open_release",
        "",
        f'ds = open_release("path/to/this/folder", split="{split}", modalities=("images", "pointcloud", "text"){levels})',
        "sample = ds[0]",
        "```",
        "",
        "For the Hub, convert the folder into typed Parquet shards (views as images, points as arrays, STEP and "
        "GLB as bytes, per-level configs): `cadforge export <this folder> --to hf OUT`; "
        "`--to webdataset OUT` writes tar shards.",
        "",
    ]


def _counts(manifest: Json, split_rows: Mapping[str, int], rows_label: str) -> list[str]:
    """Samples per level, per split and per template family."""
    counts = manifest["counts"]
    spec = manifest.get("spec", {})
    return [
        "## Counts",
        "",
        "| level | target | samples |",
        "| --- | ---: | ---: |",
        *(f"| {lvl} | {counts['targets'].get(lvl, 0):,} | {counts['per_level'].get(lvl, 0):,} |"
          for lvl in counts["per_level"]),
        f"| all | {spec.get('samples', counts['samples']):,} | {counts['samples']:,} |",
        "",
        f"| split | samples | {rows_label} |",
        "| --- | ---: | ---: |",
        *(f"| {s} | {counts['per_split'].get(s, 0):,} | {split_rows.get(s, 0):,} |" for s in SPLITS),
        "",
        f"Template families: {len(manifest['template_catalog'])} allowed, {len(counts['per_template'])} used.",
        "",
        "| family | category | level | samples |",
        "| --- | --- | ---: | ---: |",
        *(f"| {t['name']} | {t['category']} | L{t['level']} | {counts['per_template'].get(t['name'], 0):,} |"
          for t in manifest["template_catalog"]),
        "",
    ]


def _layout(spec: ReleaseSpec) -> list[str]:
    """The files of the release and of a sample folder."""
    return [
        "## Layout",
        "",
        "The folder keeps the FllumaOne-100K release layout, so tools written for that dataset read it.",
        "",
        "```",
        "dataset_manifest.json      spec, versions, template_catalog, counts, view conventions, every sample with hashes",
        "quality_report.json        completeness per modality, duplicates, coverage, warnings",
        "scheduler_report.json      targets vs accepted, attempts, failures by reason",
        "splits/{train,val,test}.txt  sample folders (relative paths), one per line (val.txt: the validation split)",
        "parquet/{train,val,test}.parquet  one row per sample (val.parquet: the validation split)",
        "schema/*.schema.json       JSON Schemas of the JSON files",
        "vocab/op_tokens.txt, feature_labels.txt, ir_tokens.txt",
        "croissant.json             Croissant 1.0 metadata",
        "shard_NNNN/cf_NNNNNNN/     one folder per sample (1,000 per shard)",
        "```",
        "",
        "Files of a sample folder:",
        "",
        "| file | content |",
        "| --- | --- |",
        "| `metadata.json` | ids, level, template, parameters, operations, counts, measures, validation, "
        "sha256 and size of every other file |",
        "| `program.py` | the parametric program (leaves a module-level `part`) |",
        "| `feature_tree.json` | the construction history (schema `schema/feature_tree.schema.json`) |",
        "| `training_ir.txt` | the line-based training IR |",
        "| `model.step` | the solid, AP214 STEP (millimetres) |",
        "| `model.glb` | a triangle mesh of the solid in millimetres with per-face ids (STEP face order) |",
        f"| `point_cloud.npz` | `points` ({spec.point_count} x 3), `normals`, `face_ids` (STEP face order) |",
        "| `brep.json` | per-face, per-edge and per-vertex records with adjacency (schema `schema/brep.schema.json`) |",
        "| `text/descriptions.json` | deterministic caption, short caption, summary, description, construction steps |",
        "| `text/llm_descriptions.jsonl` | paraphrased captions/descriptions/prompts, one JSON object per line |",
        f"| `images/canonical/*.png` | eight canonical views ({spec.image_size} px): "
        + ", ".join(f"`{p.rsplit('/', 1)[1]}`" for p in MODALITIES["images"]) + " |",
        "",
    ]


def _quality(quality: Json, n: int) -> list[str]:
    """Completeness, duplicates, coverage and warnings of the release."""
    return [
        "## Quality",
        "",
        *(f"- {m}: {c['complete']:,} of {n:,} complete" for m, c in quality["completeness"].items()),
        f"- exact duplicates by construction signature: {quality['duplicates']['signature']['duplicates']}, "
        f"by solid: {quality['duplicates']['solid']['duplicates']}",
        f"- operation tokens used: {quality['operation_coverage']['used']} of "
        f"{quality['operation_coverage']['vocabulary']}; feature labels used: "
        f"{quality['feature_label_coverage']['used']} of {quality['feature_label_coverage']['vocabulary']}",
        *(f"- warning: {w}" for w in quality["warnings"]),
        "",
    ]


def _verify_release() -> list[str]:
    return [
        "## Verify",
        "",
        "```",
        "cadforge verify <this folder>",
        "```",
        "",
        "re-reads every sample and checks every sha256 against `metadata.json`, the JSON Schemas, that no "
        "partial or unlisted sample folder exists, that the splits are disjoint, non-empty where their share is "
        "not zero and cover the manifest, that no construction signature repeats, and that the Parquet row counts "
        "and per-level counts match.",
        "",
    ]
def _fields(columns: Sequence[CardColumn]) -> list[str]:
    if not columns:
        return []
    return ["## Fields", "", "| column | type | description |", "| --- | --- | --- |",
            *(f"| `{c.name}` | {sections.table_cell(c.dtype)} | {sections.table_cell(c.description)} |" for c in columns), ""]


# the export's card -----------------------------------------------------------------------------------
def render_export_card(card: ExportCard) -> str:
    """README.md of a Hugging Face export (front matter with ``configs`` and ``dataset_info``, then the card)."""
    manifest = card.manifest
    n = manifest["counts"]["samples"]
    split_rows = _export_split_rows(card)
    disjoint = bool(manifest.get("spec", {}).get("template_disjoint_splits"))
    lines = [*front_matter(manifest.get("name", "cadforge-release"), n, card.configs, card.dataset_info),
             *sections.summary(manifest, "export"), *_load_export(card), *_fields(card.columns),
             *_counts(manifest, split_rows, "exported rows"), *_config_table(card), *sections.how_made(manifest),
             *sections.views(manifest), *sections.splits(manifest, disjoint, _export_level_splits(card)),
             *_export_files(card), *sections.limitations(), *sections.license_section(),
             *sections.citation(manifest), *_verify_export()]
    return "\n".join(lines)


def _export_split_rows(card: ExportCard) -> dict[str, int]:
    """Rows per split of the ``default`` config (or the sum over the configs when there is none)."""
    infos = [d for d in card.dataset_info if d.get("config_name") == "default"] or list(card.dataset_info)
    out: dict[str, int] = {}
    for info in infos:
        for s in info.get("splits", []):
            out[s["name"]] = out.get(s["name"], 0) + int(s.get("num_examples", 0))
    return out


def _load_export(card: ExportCard) -> list[str]:
    names = [c.name for c in card.configs if c.data_files]
    level = next((c for c in card.configs if c.name != "default" and "validation" in c.data_files), None)
    level = level or next((c for c in card.configs if c.data_files), CardConfig("default", {"train": ""}))
    split = "validation" if "validation" in level.data_files else next(iter(level.data_files))
    image = next((c.name for c in card.columns if c.dtype.lower().startswith("image")), None)
    points = next((c.name for c in card.columns if c.name == "points"), None)
    show = [f'row["{image}"].size  # a PIL image'] if image else []
    show += ['np.asarray(row["points"]).shape  # (points, 3)'] if points else []
    default = next((c for c in card.configs if c.name == "default" and c.data_files), level)
    stream_split = next(iter(default.data_files))
    filters = f", levels=({level.name[1:]},)" if level.name[1:].isdigit() else ""
    return [
        "## How to load",
        "",
        f"Configs: {', '.join(f'`{c}`' for c in names)} (`default` holds every level, `L1`..`L4` one level each).",
        "",
        "```python",
        "import numpy as np",
        "from datasets import load_dataset",
        "",
        f'ds = load_dataset("path/or/hub-id", "{level.name}", split="{split}")',
        "row = ds[0]",
        *show,
        "",
        "# streaming: rows are read shard by shard, nothing is downloaded up front",
        f'for row in load_dataset("path/or/hub-id", "{default.name}", split="{stream_split}", streaming=True).take(4):',
        '    print(row["sample_id"], row["caption"])',
        "```",
        "",
        "cadforge's loader reads an export as it reads a release folder (a map-style dataset for a PyTorch "
        "`DataLoader`, with level/template filters and optional point-cloud normalisation):",
        "",
        "```python",
        "from cadforge.data import open_release",
        "",
        f'ds = open_release("path/to/export", split="{split}"{filters}, normalize_points=True)',
        "sample = ds[0]",
        "```",
        "",
    ]


def _config_table(card: ExportCard) -> list[str]:
    rows = []
    for info in card.dataset_info:
        per = {s["name"]: int(s.get("num_examples", 0)) for s in info.get("splits", [])}
        size = info.get("dataset_size")
        rows.append(f"| {info.get('config_name', '?')} | " + " | ".join(f"{per.get(s, 0):,}" for s in SPLITS)
                    + f" | {sections.bytes_text(size) if isinstance(size, int) else '?'} |")
    if not rows:
        return []
    return ["Rows per config and split:", "", "| config | " + " | ".join(SPLITS) + " | size |",
            "| --- |" + " ---: |" * (len(SPLITS) + 1), *rows, ""]


def _export_files(card: ExportCard) -> list[str]:
    lines = ["## Files", "",
             "`data/L<level>/<split>-NNNNN-of-MMMMM.parquet`: Parquet shards of bounded size, one row per sample, "
             "grouped by level (config `L<level>` reads one level's folder, `default` every level's); each shard's "
             "schema metadata holds the 🤗 Datasets features and a description per column.", ""]
    return [*lines, card.files_note.strip(), ""] if card.files_note.strip() else lines


def _verify_export() -> list[str]:
    return [
        "## Verify",
        "",
        "Every row traces back to its release: the sha256 of its `step` bytes equals the `model.step` hash in the "
        "release's `dataset_manifest.json` (and in the sample's `metadata.json`). The release itself is checked by:",
        "",
        "```",
        "cadforge verify <release folder>",
        "```",
        "",
    ]

def _export_level_splits(card: ExportCard) -> dict[str, dict[str, int]]:
    """``{split: {level: rows}}`` from the per-level configs' ``dataset_info``."""
    out: dict[str, dict[str, int]] = {}
    for info in card.dataset_info:
        name = str(info.get("config_name", ""))
        if name.startswith("L") and name[1:].isdigit():
            for s in info.get("splits", []):
                out.setdefault(s["name"], {})[name] = int(s.get("num_examples", 0))
    return out
