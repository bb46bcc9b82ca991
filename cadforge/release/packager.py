"""Packaging a finished release: manifest, reports, splits, schemas, vocabularies, Parquet, card.

:func:`package_release` reads every accepted sample folder once (hashing each file against the
``files`` list of its ``metadata.json``) and writes, at the release root::

    dataset_manifest.json     spec, versions, template catalog, counts, every sample with its hashes
    quality_report.json       completeness per modality, duplicates, coverage, warnings
    scheduler_report.json     targets vs accepted, attempts, failures by reason, exhausted slots
    splits/{train,val,test}.txt   (the validation split's files keep the real layout's stem ``val``)
    schema/*.schema.json      JSON Schemas of every JSON file of the release
    vocab/{op_tokens,feature_labels,ir_tokens}.txt
    parquet/{train,val,test}.parquet
    README.md                 the dataset card
    croissant.json            Croissant 1.0 metadata

Every file is written through :mod:`cadforge.fsio` (a temporary name beside it, fsynced, moved into
place with ``os.replace``, its folder fsynced; new folders are fsynced into their parent), so when
:func:`package_release` returns every packaged file and folder is durable and the caller may mark
the release complete. Temporary files that a killed run left are removed first.
The output is a pure function of the inputs (spec, sample rows, attempt rows, targets and the
sample folders' bytes): no timestamps, no host names, sorted or slot-ordered everything, so
packaging the same release twice gives byte-identical files. Beyond that, everything except
``scheduler_report.json`` (a record of the run: wall times, workers, stage timings) is independent
of timings, so a regeneration of the same spec packages to the same manifest, splits, Parquet,
quality report, card and Croissant file (``metadata.json`` holds timings, so neither its hash
nor its timings reach those files).

Memory is bounded: Parquet rows are buffered per split and flushed in row groups of
:data:`~cadforge.release.parquet_tables.ROW_GROUP_SIZE`; only per-sample hashes (for duplicate
counts) and small counters are kept for the whole release. Sample folders are read by a small
thread pool, in slot order.

The pieces: :mod:`~cadforge.release.scan` reads a sample folder (:class:`~cadforge.release.scan.ScannedSample`),
:mod:`~cadforge.release.splits` assigns the splits, :mod:`~cadforge.release.reports` counts and builds the
quality and scheduler reports, :mod:`~cadforge.release.manifest` writes the manifest,
:mod:`~cadforge.release.quality_file` merges the quality report under its lock,
:mod:`~cadforge.release.package_files` writes the other files durably, :mod:`~cadforge.release.parquet_tables`
the Parquet tables, :mod:`~cadforge.release.dataset_card` the card and :mod:`~cadforge.release.croissant` the
Croissant file. This module only puts them in order.
"""

from __future__ import annotations

import os
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from cadforge.crashpoint import crash_point
from cadforge.fsio import sha256_file
from cadforge.release.dataset_card import dataset_card, level_split_counts
from cadforge.release.layout import (
    CROISSANT_FILE,
    MANIFEST_FILE,
    QUALITY_FILE,
    README_FILE,
    SCHEDULER_FILE,
    SPLITS,
    split_list_path,
    split_table_path,
)
from cadforge.release.manifest import build_manifest, template_catalog, write_manifest
from cadforge.release.package_files import (
    PACKAGED_FOLDERS,
    RELEASE_SCHEMAS,
    VOCAB_FILES,
    dump_json,
    remove_stale_packaging_temps,
    write_atomic,
    write_static_files,
)
from cadforge.release.package_rows import PackagedAttempt, PackagedSample
from cadforge.release.parquet_tables import _SplitWriters
from cadforge.release.quality_file import merge_quality_report, update_quality_report
from cadforge.release.reports import (
    DUPLICATE_HASHES,
    FAILED_EXPORT_REASONS,
    MAX_EXAMPLES,
    ReleaseTally,
    failed_export_count,
    quality_report,
    release_versions,
    release_warnings,
    scheduler_report,
)
from cadforge.release.scan import MANIFEST_HASHES, ScannedSample, ordered_map, scan_sample
from cadforge.release.spec import ReleaseSpec
from cadforge.release.splits import EmptySplitError, assign_splits, empty_splits, split_counts
from cadforge.release.storage import ReleasePath, ReleaseStorage

__all__ = [
    "CROISSANT_FILE", "DUPLICATE_HASHES", "FAILED_EXPORT_REASONS", "MANIFEST_FILE", "MANIFEST_HASHES", "MAX_EXAMPLES",
    "PACKAGED_FOLDERS", "QUALITY_FILE", "README_FILE", "RELEASE_SCHEMAS", "SCHEDULER_FILE", "ScannedSample",
    "assign_splits", "dump_json", "package_release", "package_samples", "remove_stale_packaging_temps", "scan_sample", "scheduler_report",
    "package_into", "split_counts", "template_catalog", "update_quality_report", "write_atomic",
]


@dataclass(frozen=True)
class _Vocabularies:
    op_tokens: list[str]
    labels: list[str]
    ir_tokens: list[str]

    @classmethod
    def load(cls) -> _Vocabularies:
        from cadforge.cad.training_ir import ir_vocabulary
        from cadforge.cad.vocabulary import OPERATIONS, feature_labels

        return cls(list(OPERATIONS), feature_labels(), list(ir_vocabulary()))


def _scan_all(root: Path, source: ReleasePath, rows: Sequence[PackagedSample], split_of: Mapping[str, str],
              workers: int) -> tuple[ReleaseTally, _SplitWriters]:
    """One pass over the sample folders under ``source``: the Parquet tables (in place under ``root`` when
    this returns) and the tally."""
    tally = ReleaseTally()
    writers = _SplitWriters(root / "parquet")
    try:
        for row, scan in zip(rows, ordered_map(lambda r: scan_sample(source, r), rows, workers), strict=True):
            tally.add(row, scan)
            split = split_of[row.relpath]
            writers.add(split, {**scan.record, "split": split})
        writers.close()
    except BaseException:
        writers.abort()
        raise
    tally.finish()
    return tally, writers


def _parquet_files(writers: _SplitWriters) -> dict[str, dict[str, Any]]:
    return {s: {"path": split_table_path(s), "sha256": sha256_file(writers.paths[s]),
                "bytes": writers.paths[s].stat().st_size, "rows": writers.rows[s]} for s in SPLITS}


def _refuse_empty_splits(spec: ReleaseSpec, splits: Mapping[str, Sequence[str]], rows: Sequence[PackagedSample]) -> None:
    """A template-disjoint release whose families leave a non-zero split empty is refused before anything is written."""
    empty = empty_splits(spec, splits)
    if empty and spec.template_disjoint_splits:
        wanted = sum(1 for share in spec.splits if share > 0)
        families = len({r.template for r in rows})
        raise EmptySplitError(f"template-disjoint splits leave the {', '.join(empty)} split empty: the {len(rows)} "
                              f"samples come from {families} template famil{'y' if families == 1 else 'ies'}, fewer than "
                              f"the {wanted} non-zero splits (select more families or turn template-disjoint splits off)")


def package_release(root: Path, spec: ReleaseSpec, samples: Sequence[Mapping[str, Any]],
                    attempts: Sequence[Mapping[str, Any]], targets: Mapping[int, int],
                    workers: int | None = None) -> dict[str, Any]:
    """Write the packaged files of a release whose sample folders are committed under ``root``.

    ``samples`` are the store's sample rows (``samples()``), ``attempts`` its attempt rows
    (``attempts()``), ``targets`` the per-level targets. Returns a small summary (counts, files written).
    """
    return package_samples(Path(root), spec, [PackagedSample.from_row(r) for r in samples],
                           [PackagedAttempt.from_row(a) for a in attempts], targets, workers)


def package_samples(root: Path, spec: ReleaseSpec, samples: Sequence[PackagedSample],
                    attempts: Sequence[PackagedAttempt], targets: Mapping[int, int],
                    workers: int | None = None, source: ReleasePath | None = None) -> dict[str, Any]:
    """:func:`package_release` on typed rows; ``source``: where the sample folders are read (default ``root``,
    a bucket's :class:`~upath.UPath` for :func:`package_into`)."""
    from cadforge.release.croissant import croissant_metadata
    from cadforge.release.sample import library_versions

    started = time.perf_counter()
    remove_stale_packaging_temps(root)
    rows, tried = sorted(samples, key=lambda r: r.slot), list(attempts)
    workers = workers if workers is not None else min(4, os.cpu_count() or 1)
    splits = assign_splits(spec, rows)
    _refuse_empty_splits(spec, splits, rows)
    split_of = {p: name for name, paths in splits.items() for p in paths}
    vocab = _Vocabularies.load()
    tally, writers = _scan_all(root, root if source is None else source, rows, split_of, workers)

    warnings: list[str] = []
    versions = release_versions(tally, library_versions, warnings)
    split_targets = split_counts(len(rows), spec.splits)
    warnings += release_warnings(rows, targets, splits, split_targets, tally, failed_export_count(tried))
    manifest = build_manifest(spec, versions, rows, targets, splits, split_targets)
    crash_point("package.parquet")
    write_manifest(root, manifest, rows, split_of)
    quality = quality_report(len(rows), tally, tried, vocab.op_tokens, vocab.labels, warnings)
    merge_quality_report(root, quality, replace_keys=set(quality))
    write_atomic(root / SCHEDULER_FILE, dump_json(scheduler_report(spec, rows, tried, targets)))
    write_static_files(root, splits, vocab.op_tokens, vocab.labels, vocab.ir_tokens)
    parquet_files = _parquet_files(writers)
    write_atomic(root / CROISSANT_FILE, dump_json(croissant_metadata(spec, manifest, parquet_files)))
    write_atomic(root / README_FILE, dataset_card(spec, manifest, quality, parquet_files,
                                                 level_split_counts((r.level, split_of[r.relpath]) for r in rows)))
    files = [MANIFEST_FILE, QUALITY_FILE, SCHEDULER_FILE, README_FILE, CROISSANT_FILE,
             *(split_list_path(s) for s in SPLITS), *(split_table_path(s) for s in SPLITS),
             *(f"schema/{s}.schema.json" for s in RELEASE_SCHEMAS), *VOCAB_FILES]
    return {"samples": len(rows), "splits": {s: len(splits[s]) for s in SPLITS},
            "row_groups": dict(writers.row_groups), "warnings": len(warnings), "problems": tally.problem_count,
            "files": files, "seconds": round(time.perf_counter() - started, 3)}


def package_into(storage: ReleaseStorage, spec: ReleaseSpec, samples: Sequence[PackagedSample],
                 attempts: Sequence[PackagedAttempt], targets: Mapping[int, int], workers: int | None = None,
                 work: Path | None = None) -> dict[str, Any]:
    """:func:`package_samples` into a release's storage.

    A local folder is packaged in place. A bucket is read sample by sample (streamed, no local copy of
    the samples); the packaged files (manifest, reports, splits, Parquet, card, Croissant: small beside the
    samples) are written into a local folder (``work``, else a temporary one) and uploaded, the manifest
    last (a bucket holding ``dataset_manifest.json`` is packaged); the local folder is removed afterwards.
    The quality report's keys other code added (``cadforge stats``) are kept, as in place.
    """
    if storage.is_local:
        return package_samples(Path(storage.location), spec, samples, attempts, targets, workers)
    import shutil
    import tempfile

    from cadforge.release.layout import QUALITY_FILE

    if work is not None:
        work.mkdir(parents=True, exist_ok=True)
    folder = Path(tempfile.mkdtemp(prefix="cadforge-package-", dir=work))
    try:
        storage.download(QUALITY_FILE, folder / QUALITY_FILE)
        summary = package_samples(folder, spec, samples, attempts, targets, workers, source=storage.root)
        storage.publish(folder, summary["files"])
        return summary
    finally:
        shutil.rmtree(folder, ignore_errors=True)
