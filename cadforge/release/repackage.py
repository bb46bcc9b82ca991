"""Re-packaging a release whose sample folders changed after packaging (``cadforge enrich``).

:func:`repackage` re-runs :func:`cadforge.release.packager.package_samples` over a release's sample folders.
The rows come from the release state (``.cadforge/state.sqlite``) where there is one; a release without one (a
copied or downloaded release) is re-packaged from its manifest and metadata, keeping its scheduler report as it
was (that report records the run, which the folders cannot tell).
"""

from __future__ import annotations

import contextlib
from pathlib import Path
from typing import Any

from cadforge.errors import ManifestError
from cadforge.fsio import read_json
from cadforge.release.layout import MANIFEST_FILE, SCHEDULER_FILE, STATE_FILE
from cadforge.release.package_files import write_atomic
from cadforge.release.package_rows import PackagedAttempt, PackagedSample


def read_manifest(root: Path) -> dict[str, Any]:
    """The ``dataset_manifest.json`` of a packaged release (:class:`ManifestError` when there is none)."""
    try:
        manifest = read_json(root / MANIFEST_FILE)
    except (OSError, ValueError):
        manifest = None
    if not isinstance(manifest, dict) or not isinstance(manifest.get("samples"), list):
        raise ManifestError(f"{root}: no readable {MANIFEST_FILE} (not a packaged release)")
    return manifest


def manifest_rows(manifest: dict[str, Any]) -> list[PackagedSample]:
    """The manifest's sample entries as rows (seed, attempt and timings are the metadata's)."""
    return [PackagedSample(slot=e["slot"], sample_id=e["sample_id"], relpath=e["relpath"], level=e["level"],
                           template=e["template"], category=e["category"], seed=None, attempt=None,
                           hashes=e["hashes"], timings={}) for e in manifest["samples"]]


def rows_from_folders(root: Path, manifest: dict[str, Any]) -> tuple[list[PackagedSample], list[PackagedAttempt]]:
    """The rows of a release without a state, from its manifest and metadata (one accepted attempt per sample)."""
    samples, attempts = [], []
    for e in manifest_rows(manifest):
        meta = read_json(root / e.relpath / "metadata.json")
        samples.append(PackagedSample(slot=e.slot, sample_id=e.sample_id, relpath=e.relpath, level=e.level,
                                      template=e.template, category=e.category, seed=meta["seed"],
                                      attempt=meta["attempt"], hashes=e.hashes, timings=meta.get("timings", {})))
        attempts.append(PackagedAttempt(slot=e.slot, attempt=meta["attempt"], template=e.template, seed=meta["seed"],
                                        outcome="accepted", message="", wall_s=None))
    return samples, attempts


def repackage(root: Path) -> dict[str, Any]:
    """Re-run the packager over a release's sample folders (manifest, reports, Parquet, Croissant, card)."""
    from cadforge.release.packager import package_release, package_samples
    from cadforge.release.planner import Planner
    from cadforge.release.spec import ReleaseSpec

    root = Path(root)
    if (root / STATE_FILE).is_file():
        from cadforge.release.sqlite_store import SqliteReleaseStore

        store = SqliteReleaseStore(root / STATE_FILE)
        try:
            spec = ReleaseSpec.model_validate_json(store.stored_spec() or "")
            samples, attempts = store.samples(), store.attempts()
        finally:
            store.close()
        return package_release(root, spec, samples, attempts, Planner(spec).targets)
    manifest = read_manifest(root)
    spec = ReleaseSpec.model_validate(manifest["spec"])
    rows, tried = rows_from_folders(root, manifest)
    keep: bytes | None = None
    with contextlib.suppress(OSError):
        keep = (root / SCHEDULER_FILE).read_bytes()
    summary = package_samples(root, spec, rows, tried, Planner(spec).targets)
    if keep is not None:
        write_atomic(root / SCHEDULER_FILE, keep)
    return summary
