"""Writing an enriched sample into its folder (:mod:`cadforge.release.enrichment`).

The new ``text/llm_descriptions.jsonl`` and ``metadata.json`` (its ``files`` sha256/bytes and the
``text_enrichment`` record, :func:`sample_update`) go into a hard-linked copy of the sample folder, committed like
a new sample (:func:`cadforge.release.execution.commit_sample`: fsynced, swapped with the live folder by
:func:`cadforge.fsio.replace_folder`, the old folder removed last), so a reader or a kill -9 sees the old or the
new sample, never a mix. Where the filesystem cannot exchange folders (:func:`exchange_supported`), both files
are replaced one after the other (jsonl, then metadata) and a torn sample is redone by the next run
(:func:`is_enriched` is false for it).
"""

from __future__ import annotations

import errno
import json
import os
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from cadforge.errors import EnrichError
from cadforge.fsio import exchange_paths, sha256_file, sha256_text, write_bytes
from cadforge.release.layout import sample_relpath
from cadforge.release.package_rows import PackagedSample
from cadforge.text.enrichment_record import EnrichmentRecord, is_current, llm_row_text
from cadforge.text.llm_client import EnrichResult

STAGING_DIR = ".cadforge/enrich-staging"
LLM_FILE = "text/llm_descriptions.jsonl"
REPORT_KEY = "text_enrichment"
_REWRITTEN = (LLM_FILE, "metadata.json")
"""The files enrichment rewrites in a sample folder, in the order they are written without an exchange."""


def exchange_supported(root: Path) -> bool:
    """Whether sample folders of ``root`` can be swapped atomically (probed in the staging folder)."""
    staging = Path(root) / STAGING_DIR
    probe_a, probe_b = staging / ".probe-a", staging / ".probe-b"
    for p in (probe_a, probe_b):
        shutil.rmtree(p, ignore_errors=True)
        p.mkdir(parents=True)
    (probe_a / "a").touch()
    try:
        return exchange_paths(probe_a, probe_b) and (probe_b / "a").exists()
    finally:
        for p in (probe_a, probe_b):
            shutil.rmtree(p, ignore_errors=True)


@dataclass(frozen=True)
class EnrichedFiles:
    """The rewritten files of an enriched sample and the record its metadata.json now holds."""

    jsonl: bytes
    metadata: bytes
    llm_sha256: str
    record: EnrichmentRecord


def sample_update(meta: dict[str, Any], result: EnrichResult) -> EnrichedFiles:
    """The new jsonl and metadata.json bytes of a sample, and its ``text_enrichment`` record."""
    line = llm_row_text(result.row)
    jsonl, digest = line.encode("utf-8"), sha256_text(line)
    record = EnrichmentRecord.of(result)
    new = dict(meta)
    new["files"] = [dict(f, sha256=digest, bytes=len(jsonl)) if f["path"] == LLM_FILE else f for f in meta["files"]]
    if not any(f["path"] == LLM_FILE for f in new["files"]):
        raise EnrichError(f"{meta.get('sample_id')}: metadata.json does not list {LLM_FILE}")
    new[REPORT_KEY] = record.as_json()
    return EnrichedFiles(jsonl, (json.dumps(new, indent=2) + "\n").encode("utf-8"), digest, record)


def _link_or_copy(src: Path, dst: Path) -> None:
    try:
        os.link(src, dst)
    except OSError:
        shutil.copy2(src, dst)


def _stage_sample(folder: Path, stage: Path, new_files: dict[str, bytes]) -> None:
    """A copy of ``folder`` in ``stage``: hard links to its files but ``new_files``, which are written."""
    for dirpath, _dirs, names in os.walk(folder):
        rel_dir = Path(dirpath).relative_to(folder)
        (stage / rel_dir).mkdir(parents=True, exist_ok=True)
        for name in names:
            rel = (rel_dir / name).as_posix()
            if rel not in new_files:
                _link_or_copy(Path(dirpath) / name, stage / rel)
    for rel, data in new_files.items():
        write_bytes(stage / rel, data, fsync=False)


def commit_enriched(root: Path, entry: PackagedSample, files: EnrichedFiles, exchange: bool) -> None:
    """Put the new jsonl and metadata.json into a sample folder, atomically when ``exchange``.

    With ``exchange`` the sample is staged (hard links and the two new files) and committed like a new one
    (:func:`cadforge.release.execution.commit_sample`: fsynced, swapped in, the old folder removed last).
    Without, the two files are replaced in place, jsonl first (metadata.json names its hash).
    """
    from cadforge.release.execution import commit_sample

    folder = root / entry.relpath
    new_files = dict(zip(_REWRITTEN, (files.jsonl, files.metadata), strict=True))
    if not exchange:
        for rel, data in new_files.items():
            write_bytes(folder / rel, data)
        return
    if sample_relpath(entry.slot) != entry.relpath:
        raise OSError(errno.EINVAL, f"the manifest puts slot {entry.slot} elsewhere than its folder", str(folder))
    stage = root / STAGING_DIR / folder.name
    shutil.rmtree(stage, ignore_errors=True)
    _stage_sample(folder, stage, new_files)
    commit_sample(root, stage, entry.slot)


def is_enriched(folder: Path, meta: dict[str, Any], model: str) -> bool:
    """A sample finished by this model and prompt template version, its jsonl hash matching its metadata."""
    if not is_current(meta.get(REPORT_KEY) or {}, model):
        return False
    listed = next((f["sha256"] for f in meta.get("files", []) if f.get("path") == LLM_FILE), None)
    try:
        return listed == sha256_file(folder / LLM_FILE)
    except OSError:
        return False
