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
    "program.py", "feature_tree.json", "training_ir.txt", "model.step", "point_cloud.npz", "brep.json",
    "text/descriptions.json", "text/llm_descriptions.jsonl",
    *(f"images/canonical/{name}" for name in VIEW_NAMES),
)
"""Every file of a complete sample besides ``metadata.json`` (which lists their hashes)."""

CONTENT_HASH_FILES = {"program": "program.py", "tree": "feature_tree.json", "ir": "training_ir.txt",
                      "step": "model.step", "pointcloud": "point_cloud.npz"}
"""Per-sample hashes that the dataset manifest carries (metadata.json holds timings, so not it)."""

MODALITIES: dict[str, tuple[str, ...]] = {
    "code": ("program.py", "feature_tree.json", "training_ir.txt"),
    "step": ("model.step",),
    "pointcloud": ("point_cloud.npz",),
    "images": tuple(p for p in SAMPLE_FILES if p.startswith("images/")),
    "brep": ("brep.json",),
    "text": ("text/descriptions.json", "text/llm_descriptions.jsonl"),
    "metadata": ("metadata.json",),
}
"""The sample files by modality (every file of ``SAMPLE_FILES`` plus ``metadata.json``)."""

SPLITS = ("train", "val", "test")
"""The splits of a release, in order (``splits/<split>.txt``, ``parquet/<split>.parquet``)."""


def sample_id(index: int) -> str:
    """``cf_0000012`` for slot 12."""
    return f"{SAMPLE_PREFIX}_{index:07d}"


def sample_relpath(index: int) -> str:
    """``shard_0000/cf_0000012``: shards of 1,000 samples, as in the real dataset."""
    return f"shard_{index // 1000:04d}/{sample_id(index)}"
