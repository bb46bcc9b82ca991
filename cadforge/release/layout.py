"""Release folder layout, shared with the real dataset so its tools read ours."""

from __future__ import annotations

from cadforge.geometry.view_set import VIEW_NAMES

SAMPLE_PREFIX = "cf"
STAGING_DIR = ".staging"
STATE_FILE = ".cadforge/state.sqlite"

MANIFEST_FILE = "dataset_manifest.json"
QUALITY_FILE = "quality_report.json"
SCHEDULER_FILE = "scheduler_report.json"
CROISSANT_FILE = "croissant.json"
README_FILE = "README.md"
"""The packaged files at the release root (:mod:`cadforge.release.packager` writes them)."""

SAMPLE_FILES = (
    "program.py", "feature_tree.json", "training_ir.txt", "model.step", "model.glb", "point_cloud.npz", "brep.json",
    "text/descriptions.json", "text/llm_descriptions.jsonl",
    *(f"images/canonical/{name}" for name in VIEW_NAMES),
)
"""Every file of a complete sample besides ``metadata.json`` (which lists their hashes)."""

CONTENT_HASH_FILES = {"program": "program.py", "tree": "feature_tree.json", "ir": "training_ir.txt",
                      "step": "model.step", "mesh": "model.glb", "pointcloud": "point_cloud.npz"}
"""Per-sample hashes that the dataset manifest carries (metadata.json holds timings, so not it)."""

MODALITIES: dict[str, tuple[str, ...]] = {
    "code": ("program.py", "feature_tree.json", "training_ir.txt"),
    "step": ("model.step",),
    "mesh": ("model.glb",),
    "pointcloud": ("point_cloud.npz",),
    "images": tuple(p for p in SAMPLE_FILES if p.startswith("images/")),
    "brep": ("brep.json",),
    "text": ("text/descriptions.json", "text/llm_descriptions.jsonl"),
    "metadata": ("metadata.json",),
}
"""The sample files by modality (every file of ``SAMPLE_FILES`` plus ``metadata.json``)."""

SPLITS = ("train", "validation", "test")
"""The split names of a release, in order (Parquet ``split`` column, manifest keys, Croissant, API, loader)."""

_SPLIT_FILE_STEMS = {"train": "train", "validation": "val", "test": "test"}
"""The file stem of each split: the real FllumaOne layout's names (``splits/val.txt``), so its loader reads ours."""


def split_file_stem(split: str) -> str:
    """``val`` for ``validation``; ``train``/``test`` as named. Raises ``ValueError`` for a name not in ``SPLITS``."""
    try:
        return _SPLIT_FILE_STEMS[split]
    except KeyError:
        raise ValueError(f"unknown split {split!r} (expected one of {', '.join(SPLITS)})") from None


def split_list_path(split: str) -> str:
    """``splits/val.txt`` for ``validation``: the split's sample list, relative to the release root."""
    return f"splits/{split_file_stem(split)}.txt"


def split_table_path(split: str) -> str:
    """``parquet/val.parquet`` for ``validation``: the split's Parquet table, relative to the release root."""
    return f"parquet/{split_file_stem(split)}.parquet"


def sample_id(index: int) -> str:
    """``cf_0000012`` for slot 12."""
    return f"{SAMPLE_PREFIX}_{index:07d}"


def sample_relpath(index: int) -> str:
    """``shard_0000/cf_0000012``: shards of 1,000 samples, as in the real dataset."""
    return f"shard_{index // 1000:04d}/{sample_id(index)}"
