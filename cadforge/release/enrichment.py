"""LLM-enriched text of a release, checked against the record (``cadforge enrich``).

Every sample of a packaged release gets ``text/llm_descriptions.jsonl`` from :mod:`cadforge.text.llm_client` (a
local LLM behind an OpenAI-compatible endpoint, each answer checked against the record, the deterministic
paraphrase where the answers keep failing the check); what a sample records about it, and the counts over a
release, are :mod:`cadforge.text.enrichment_record`'s. This module runs the release-folder half: which samples
to do, on a thread pool, and what to do with each outcome.

:func:`enrich_release` enriches a packaged release in place:

* per sample, the new ``llm_descriptions.jsonl`` and ``metadata.json`` (its ``files`` sha256/bytes and a
  ``text_enrichment`` record) are written into a hard-linked copy of the sample folder, which is swapped with
  the live folder in one ``renameat2(RENAME_EXCHANGE)``: a reader or a kill -9 sees the old or the new sample,
  never a mix. Where the filesystem cannot exchange, both files are replaced one after the other (jsonl, then
  metadata) and a torn sample is redone by the next run (:mod:`cadforge.release.enrichment_sample`);
* a journal ``.cadforge/enrich.jsonl`` (:mod:`cadforge.release.enrichment_journal`) gets one fsynced line per
  finished sample; a re-run skips journaled
  samples (same model and prompt template version) and adopts finished but unjournaled ones without asking
  the LLM again;
* at the end the release is re-packaged (:func:`cadforge.release.repackage.repackage`: manifest,
  Parquet ``llm_*`` columns, Croissant, card) and ``quality_report.json`` gets a ``text_enrichment`` key
  counting rows accepted, retried and replaced, by mismatch type. Every sample folder is self-consistent at
  every moment (with the exchange), so ``verify_release`` passes even on a release killed mid-run; only its
  Parquet ``llm_*`` columns and the report lag until the re-run finishes.

A sample whose requests keep failing in transport (:class:`~cadforge.text.llm_client.TransientError`) is left as
it was and counted ``unavailable`` (a re-run picks it up). A refused request
(:class:`~cadforge.text.llm_client.PermanentError`) stops the run.
"""

from __future__ import annotations

import json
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

from cadforge.errors import EnrichError, ManifestError, PermanentError, TransientError
from cadforge.fsio import read_json, recover_asides, remove_stale_temps, sha256_file
from cadforge.release.enrichment_journal import JOURNAL_FILE, Journal
from cadforge.release.enrichment_sample import (
    LLM_FILE,
    REPORT_KEY,
    STAGING_DIR,
    commit_enriched,
    exchange_supported,
    is_enriched,
    sample_update,
)
from cadforge.release.package_rows import PackagedSample
from cadforge.release.repackage import manifest_rows, read_manifest, repackage
from cadforge.text.enrichment_record import enrichment_counts, mismatch_tally
from cadforge.text.faithfulness import MISMATCH_TYPES
from cadforge.text.llm_client import (
    PROMPT_TEMPLATE_VERSION,
    ChatClient,
    EnrichSettings,
    SampleRecord,
    enrich_record,
    enrich_settings,
)

__all__ = ["JOURNAL_FILE", "LLM_FILE", "REPORT_KEY", "STAGING_DIR", "Journal", "SampleOutcome", "enrich_command",
           "enrich_release", "enrichment_report", "exchange_supported", "repackage"]


def _load_manifest(root: Path) -> dict[str, Any]:
    try:
        return read_manifest(root)
    except ManifestError as exc:
        raise EnrichError(str(exc)) from None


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
    every = manifest_rows(manifest)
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
