"""LLM-enriched text of a release, checked against the record (``cadforge enrich``).

Every sample of a packaged release gets ``text/llm_descriptions.jsonl`` from :mod:`cadforge.text.llm_client` (a
local LLM behind an OpenAI-compatible endpoint, each answer checked against the record, the deterministic
paraphrase where the answers keep failing the check); what a sample records about it, and the counts over a
release, are :mod:`cadforge.text.enrichment_record`'s. This module is the release-folder half: which samples to
do, writing them, the journal, re-packaging.

:func:`enrich_release` enriches a packaged release in place:

* per sample, the new ``llm_descriptions.jsonl`` and ``metadata.json`` (its ``files`` sha256/bytes and a
  ``text_enrichment`` record) are written into a hard-linked copy of the sample folder, which is swapped with
  the live folder in one ``renameat2(RENAME_EXCHANGE)``: a reader or a kill -9 sees the old or the new sample,
  never a mix. Where the filesystem cannot exchange, both files are replaced one after the other (jsonl, then
  metadata) and a torn sample is redone by the next run. The folder is committed like a new sample
  (:func:`cadforge.release.execution.commit_sample`, which moves it with :func:`cadforge.fsio.replace_folder`);
* a journal ``.cadforge/enrich.jsonl`` gets one fsynced line per finished sample; a re-run skips journaled
  samples (same model and prompt template version) and adopts finished but unjournaled ones without asking
  the LLM again;
* at the end the release is re-packaged with :func:`cadforge.release.packager.package_samples` (manifest,
  Parquet ``llm_*`` columns, Croissant, card) and ``quality_report.json`` gets a ``text_enrichment`` key
  counting rows accepted, retried and replaced, by mismatch type. Every sample folder is self-consistent at
  every moment (with the exchange), so ``verify_release`` passes even on a release killed mid-run; only its
  Parquet ``llm_*`` columns and the report lag until the re-run finishes.

A sample whose requests keep failing in transport (:class:`~cadforge.text.llm_client.TransientError`) is left as
it was and counted ``unavailable`` (a re-run picks it up). A refused request
(:class:`~cadforge.text.llm_client.PermanentError`) stops the run.
"""

from __future__ import annotations

import contextlib
import errno
import json
import os
import re
import shutil
import sys
import threading
import time
from collections import Counter
from concurrent.futures import FIRST_COMPLETED, Future, ThreadPoolExecutor, wait
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import httpx

from cadforge.errors import EnrichError, PermanentError, TransientError
from cadforge.fsio import exchange_paths, read_json, recover_asides, remove_stale_temps, sha256_file, sha256_text, write_bytes
from cadforge.release.layout import MANIFEST_FILE, SCHEDULER_FILE, STATE_FILE, sample_relpath
from cadforge.release.package_rows import PackagedAttempt, PackagedSample
from cadforge.text.enrichment_record import EnrichmentRecord, enrichment_counts, is_current, llm_row_text, mismatch_tally
from cadforge.text.faithfulness import MISMATCH_TYPES
from cadforge.text.llm_client import (
    PROMPT_TEMPLATE_VERSION,
    ChatClient,
    EnrichResult,
    EnrichSettings,
    SampleRecord,
    enrich_record,
    enrich_settings,
)

JOURNAL_FILE = ".cadforge/enrich.jsonl"
STAGING_DIR = ".cadforge/enrich-staging"
LLM_FILE = "text/llm_descriptions.jsonl"
REPORT_KEY = "text_enrichment"
_REWRITTEN = (LLM_FILE, "metadata.json")
"""The files enrichment rewrites in a sample folder, in the order they are written without an exchange."""


# writing a sample -------------------------------------------------------------------------------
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


# the journal ------------------------------------------------------------------------------------
class Journal:
    """``.cadforge/enrich.jsonl``: one fsynced line per finished sample (a torn last line is dropped)."""

    def __init__(self, path: Path):
        self.path = path
        path.parent.mkdir(parents=True, exist_ok=True)
        self.entries: dict[str, dict[str, Any]] = {}
        data = path.read_bytes() if path.exists() else b""
        if data and not data.endswith(b"\n"):  # killed while appending: drop the torn line
            data = data[:data.rfind(b"\n") + 1]
            with open(path, "r+b") as fh:
                fh.truncate(len(data))
                os.fsync(fh.fileno())
        for line in data.decode("utf-8", "replace").splitlines():
            with contextlib.suppress(ValueError, TypeError, KeyError):
                entry = json.loads(line)
                self.entries[entry["sample_id"]] = entry
        self._fh = open(path, "a", encoding="utf-8")

    def done(self, sample_id: str, model: str) -> bool:
        return is_current(self.entries.get(sample_id), model)

    def append(self, entry: dict[str, Any]) -> None:
        self._fh.write(json.dumps(entry, ensure_ascii=False, sort_keys=True) + "\n")
        self._fh.flush()
        os.fsync(self._fh.fileno())
        self.entries[entry["sample_id"]] = entry

    def close(self) -> None:
        self._fh.close()


# the release ------------------------------------------------------------------------------------
def _load_manifest(root: Path) -> dict[str, Any]:
    try:
        manifest = read_json(root / MANIFEST_FILE)
    except (OSError, ValueError):
        manifest = None
    if not isinstance(manifest, dict) or not isinstance(manifest.get("samples"), list):
        raise EnrichError(f"{root}: no readable {MANIFEST_FILE} (not a packaged release)")
    return manifest


def _manifest_rows(manifest: dict[str, Any]) -> list[PackagedSample]:
    """The manifest's sample entries as rows (seed and attempt left to the metadata)."""
    return [PackagedSample(slot=e["slot"], sample_id=e["sample_id"], relpath=e["relpath"], level=e["level"],
                           template=e["template"], category=e["category"], seed=None, attempt=None,
                           hashes=e["hashes"], timings={}) for e in manifest["samples"]]


@dataclass
class SampleOutcome:
    """What became of one sample in a run (``status``: accepted, replaced, adopted, unavailable, error,
    not_attempted)."""

    sample_id: str
    relpath: str
    status: str
    source: str | None = None
    attempts: int = 0
    failures: list[list[str]] = field(default_factory=list)
    llm_sha256: str | None = None
    error: str | None = None

    @property
    def finished(self) -> bool:
        return self.status in ("accepted", "replaced", "adopted")

    def journal_entry(self, model: str) -> dict[str, Any]:
        return {"sample_id": self.sample_id, "relpath": self.relpath, "model": model,
                "prompt_template_version": PROMPT_TEMPLATE_VERSION, "source": self.source,
                "attempts": self.attempts, "llm_sha256": self.llm_sha256}


def _model(settings: EnrichSettings) -> str:
    """The model of checked settings (:class:`ChatClient` refuses settings without one)."""
    if not settings.model:
        raise EnrichError("no LLM model: give --model (or CADFORGE_LLM_MODEL)")
    return settings.model


def _enrich_sample(root: Path, entry: PackagedSample, client: ChatClient, exchange: bool, force: bool,
                   stop: threading.Event) -> SampleOutcome:
    sid = entry.sample_id
    out = SampleOutcome(sid, entry.relpath, "not_attempted")
    if stop.is_set():
        return out
    folder = root / entry.relpath
    for sub in (folder, folder / "text"):  # a run killed mid-write (no exchange) left a temporary file beside one
        remove_stale_temps(sub)
    try:
        rec = SampleRecord.load(folder)
    except (OSError, ValueError, KeyError) as exc:
        out.status, out.error = "error", f"{sid}: cannot read the sample: {exc}"
        return out
    if not force and is_enriched(folder, rec.metadata, _model(client.settings)):
        te = rec.metadata[REPORT_KEY]
        out.status, out.source, out.attempts = "adopted", te["source"], te["attempts"]
        out.llm_sha256 = sha256_file(folder / LLM_FILE)
        return out
    try:
        result = enrich_record(client, rec)
    except TransientError as exc:
        out.status, out.error = "unavailable", str(exc)
        return out
    except PermanentError as exc:
        stop.set()
        out.status, out.error = "error", str(exc)
        return out
    try:
        files = sample_update(rec.metadata, result)
        commit_enriched(root, entry, files, exchange)
    except (OSError, EnrichError) as exc:
        stop.set()
        out.status, out.error = "error", f"{sid}: cannot write the sample: {exc}"
        return out
    out.status = "accepted" if result.source == "llm" else "replaced"
    out.source, out.attempts, out.failures = result.source, result.attempts, result.failures
    out.llm_sha256 = files.llm_sha256
    return out


def _stored_record(root: Path, relpath: str) -> object:
    try:
        meta = read_json(root / relpath / "metadata.json")
    except (OSError, ValueError):
        return None
    return meta.get(REPORT_KEY) if isinstance(meta, dict) else None


def enrichment_report(root: Path, entries: list[dict[str, Any]] | None = None) -> dict[str, Any]:
    """The ``text_enrichment`` key of quality_report.json, counted over every sample's metadata.json."""
    root = Path(root)
    entries = entries if entries is not None else _load_manifest(root)["samples"]
    return enrichment_counts(_stored_record(root, e["relpath"]) for e in entries)


def _rows_from_folders(root: Path) -> tuple[list[PackagedSample], list[PackagedAttempt]]:
    """The rows of a release without a state, from its manifest and metadata (every attempt accepted)."""
    samples, attempts = [], []
    for e in _manifest_rows(_load_manifest(root)):
        meta = read_json(root / e.relpath / "metadata.json")
        samples.append(PackagedSample(slot=e.slot, sample_id=e.sample_id, relpath=e.relpath, level=e.level,
                                      template=e.template, category=e.category, seed=meta["seed"],
                                      attempt=meta["attempt"], hashes=e.hashes, timings=meta.get("timings", {})))
        attempts.append(PackagedAttempt(slot=e.slot, attempt=meta["attempt"], template=e.template, seed=meta["seed"],
                                        outcome="accepted", message="", wall_s=None))
    return samples, attempts


def repackage(root: Path) -> dict[str, Any]:
    """Re-run the packager over a release's sample folders (manifest, reports, Parquet, Croissant, card).

    The sample and attempt rows come from the release state (``.cadforge/state.sqlite``); a release without
    one (a copied or downloaded release) is re-packaged from its manifest and metadata, keeping its scheduler
    report as it was.
    """
    from cadforge.release.package_files import write_atomic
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
    spec = ReleaseSpec.model_validate(_load_manifest(root)["spec"])
    rows, tried = _rows_from_folders(root)
    keep: bytes | None = None
    with contextlib.suppress(OSError):
        keep = (root / SCHEDULER_FILE).read_bytes()
    summary = package_samples(root, spec, rows, tried, Planner(spec).targets)
    if keep is not None:
        write_atomic(root / SCHEDULER_FILE, keep)
    return summary


class _Progress:
    def __init__(self, total: int, enabled: bool) -> None:
        self.total, self.enabled, self.done, self.shown, self.last = total, enabled, 0, -1, 0.0
        self.started = time.time()

    def update(self, counts: Counter[str], final: bool = False) -> None:
        self.done += 0 if final else 1
        now = time.time()
        if not self.enabled or (not final and now - self.last < 1.0 and self.done != self.total) or \
                (final and self.shown == self.done):
            return
        self.last, self.shown = now, self.done
        rate = self.done / max(now - self.started, 1e-9)
        shown = " ".join(f"{k} {v}" for k, v in sorted(counts.items()) if v)
        end = "\n" if final or not sys.stderr.isatty() else "\r"
        sys.stderr.write(f"enrich: {self.done}/{self.total} {shown} ({rate:.2f}/s){end}")
        sys.stderr.flush()


@dataclass
class _RunTally:
    """The counts of a run: outcomes, mismatches of the rejected answers, the first errors."""

    counts: Counter[str] = field(default_factory=Counter)
    mismatches: Counter[str] = field(default_factory=Counter)
    errors: list[str] = field(default_factory=list)
    consecutive_unavailable: int = 0

    def add(self, out: SampleOutcome, journal: Journal, settings: EnrichSettings, stop: threading.Event) -> None:
        """Count a finished sample, journal it when done; stop the run when the endpoint seems down."""
        self.counts[out.status] += 1
        if out.finished:
            self.consecutive_unavailable = 0
            self.mismatches.update(mismatch_tally(out.failures))
            journal.append(out.journal_entry(_model(settings)))
        elif out.status in ("unavailable", "error"):
            if len(self.errors) < 10 and out.error is not None:
                self.errors.append(out.error)
            self.consecutive_unavailable += out.status == "unavailable"
            if self.consecutive_unavailable >= max(3, settings.concurrency):
                stop.set()  # the endpoint is down: stop asking, a re-run resumes


def _run_samples(root: Path, todo: list[PackagedSample], client: ChatClient, exchange: bool, force: bool,
                 journal: Journal, progress: bool) -> _RunTally:
    """Enrich ``todo`` on a thread pool (at most ``2 * concurrency`` queued), journaling each finished sample."""
    settings = client.settings
    tally = _RunTally()
    stop = threading.Event()
    bar = _Progress(len(todo), progress)
    submitted = 0
    pending: set[Future[SampleOutcome]] = set()
    queue = iter(todo)
    with client, ThreadPoolExecutor(max_workers=settings.concurrency, thread_name_prefix="enrich") as pool:
        try:
            while True:
                while not stop.is_set() and len(pending) < 2 * settings.concurrency:
                    entry = next(queue, None)
                    if entry is None:
                        break
                    submitted += 1
                    pending.add(pool.submit(_enrich_sample, root, entry, client, exchange, force, stop))
                if not pending:
                    break
                finished, pending = wait(pending, return_when=FIRST_COMPLETED)
                for fut in finished:
                    tally.add(fut.result(), journal, settings, stop)
                    bar.update(tally.counts)
        except BaseException:  # Ctrl-C: in-flight samples finish or give up, no more start
            stop.set()
            raise
        finally:
            bar.update(tally.counts, final=True)
    tally.counts["not_attempted"] += len(todo) - submitted
    return tally


def _settle_folders(root: Path, entries: list[PackagedSample]) -> None:
    """Empty the staging folder and settle what a run killed inside a folder swap left (:func:`recover_asides`)."""
    shutil.rmtree(root / STAGING_DIR, ignore_errors=True)
    for shard in sorted({(root / e.relpath).parent for e in entries}):
        recover_asides(shard)


def enrich_release(root: Path, settings: EnrichSettings, *, force: bool = False, limit: int | None = None,
                   progress: bool = False, transport: httpx.BaseTransport | None = None) -> dict[str, Any]:
    """Enrich every sample of a packaged release in place (resumable), re-package it and update its report.

    Args:
        root: the release folder (it has ``dataset_manifest.json``).
        settings: endpoint, model and limits.
        force: redo samples already enriched by this model and prompt template version.
        limit: only the first ``limit`` samples of the manifest (the report still counts all).
        progress: print progress to stderr.
        transport: an httpx transport (tests).

    Returns:
        A summary: counts per outcome, requests and transport retries, mismatches by type, seconds and
        throughput, ``complete`` (every sample considered is enriched) and ``errors`` (the first few).
    """
    from cadforge.release.quality_file import update_quality_report

    root = Path(root)
    manifest = _load_manifest(root)
    every = _manifest_rows(manifest)
    entries = every[:limit] if limit is not None else every
    started = time.perf_counter()
    client = ChatClient(settings, transport=transport)
    _settle_folders(root, every)
    exchange = exchange_supported(root)
    journal = Journal(root / JOURNAL_FILE)
    model = _model(settings)
    todo = [e for e in entries if force or not journal.done(e.sample_id, model)]
    try:
        run = _run_samples(root, todo, client, exchange, force, journal, progress)
    finally:
        journal.close()
    run.counts["skipped"] = len(entries) - len(todo)
    shutil.rmtree(root / STAGING_DIR, ignore_errors=True)
    llm_seconds = time.perf_counter() - started
    packaged = repackage(root)
    report = enrichment_report(root, manifest["samples"])
    update_quality_report(root, REPORT_KEY, report)
    done = sum(1 for e in entries if journal.done(e.sample_id, model))
    enriched = run.counts["accepted"] + run.counts["replaced"]
    return {
        "release": str(root), "model": settings.model, "endpoint": re.sub(r"//[^/@]*@", "//", client.endpoint),
        "prompt_template_version": PROMPT_TEMPLATE_VERSION, "samples": len(entries), "done": done,
        "complete": done == len(entries),
        "outcomes": {k: run.counts[k] for k in ("accepted", "replaced", "adopted", "skipped", "unavailable", "error",
                                                "not_attempted")},
        "mismatches": {t: run.mismatches[t] for t in MISMATCH_TYPES},
        "requests": dict(sorted(client.stats.items())),
        "atomic_exchange": exchange,
        "seconds": round(time.perf_counter() - started, 3), "seconds_llm": round(llm_seconds, 3),
        "seconds_package": packaged.get("seconds"),
        "samples_per_second": round(enriched / llm_seconds, 3) if enriched else 0.0,
        "quality_report": report, "errors": run.errors,
    }


def enrich_command(release: Path, llm_url: str | None, model: str | None, concurrency: int | None = None, *,
                   timeout: float | None = None, max_retries: int | None = None, max_attempts: int | None = None,
                   force: bool = False, limit: int | None = None, progress: bool = True) -> int:
    """The body of ``cadforge enrich RELEASE --llm-url URL --model NAME``: prints a JSON summary.

    Returns the exit code: 0 every sample is enriched, 1 some are left (endpoint unavailable or refusing;
    re-run to resume), 2 bad input (not a packaged release, no endpoint or model, bad settings).
    """
    try:
        settings = enrich_settings(url=llm_url, model=model, concurrency=concurrency, timeout=timeout,
                                   max_retries=max_retries, max_attempts=max_attempts)
        if limit is not None and limit < 0:
            raise EnrichError(f"--limit must be at least 0, got {limit}")
        summary = enrich_release(Path(release), settings, force=force, limit=limit, progress=progress)
    except EnrichError as exc:
        sys.stderr.write(f"error: {exc}\n")
        return 2
    sys.stdout.write(json.dumps(summary, indent=2) + "\n")
    if not summary["complete"]:
        left = summary["samples"] - summary["done"]
        sys.stderr.write(f"error: {left} sample(s) not enriched ({'; '.join(summary['errors'][:3])}); "
                         "re-run to resume\n")
        return 1
    return 0
