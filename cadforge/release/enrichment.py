"""LLM-enriched text of a release, checked against the record (``cadforge enrich``).

Every sample of a packaged release gets ``text/llm_descriptions.jsonl`` from :mod:`cadforge.text.llm_client` (a
local LLM behind an OpenAI-compatible endpoint, each answer checked against the record, the deterministic
paraphrase where the answers keep failing the check).

:func:`enrich_release` enriches a packaged release in place:

* per sample, the new ``llm_descriptions.jsonl`` and ``metadata.json`` (its ``files`` sha256/bytes and a
  ``text_enrichment`` record) are written into a hard-linked copy of the sample folder, which is swapped with
  the live folder in one ``renameat2(RENAME_EXCHANGE)``: a reader or a kill -9 sees the old or the new sample,
  never a mix. Where the filesystem cannot exchange, both files are replaced one after the other (jsonl, then
  metadata) and a torn sample is redone by the next run;
* a journal ``.cadforge/enrich.jsonl`` gets one fsynced line per finished sample; a re-run skips journaled
  samples (same model and prompt template version) and adopts finished but unjournaled ones without asking
  the LLM again;
* at the end the release is re-packaged with :func:`cadforge.release.packager.package_release` (manifest,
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
import hashlib
import json
import os
import re
import shutil
import sys
import threading
import time
from collections import Counter
from concurrent.futures import FIRST_COMPLETED, Future, ThreadPoolExecutor, wait
from pathlib import Path
from typing import Any

import httpx

from cadforge.fsio import exchange_paths, fsync_path, fsync_tree, remove_stale_temps, write_bytes
from cadforge.release.sample import sha256_file
from cadforge.text.faithfulness import CHECKER_VERSION, MISMATCH_TYPES
from cadforge.text.llm_client import (
    PROMPT_TEMPLATE_SHA256,
    PROMPT_TEMPLATE_VERSION,
    ChatClient,
    EnrichError,
    EnrichResult,
    EnrichSettings,
    PermanentError,
    SampleRecord,
    TransientError,
    enrich_record,
    enrich_settings,
)

JOURNAL_FILE = ".cadforge/enrich.jsonl"
STAGING_DIR = ".cadforge/enrich-staging"
LLM_FILE = "text/llm_descriptions.jsonl"
REPORT_KEY = "text_enrichment"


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


def _link_or_copy(src: Path, dst: Path) -> None:
    try:
        os.link(src, dst)
    except OSError:
        shutil.copy2(src, dst)


def sample_update(meta: dict, row: dict, result: EnrichResult) -> tuple[bytes, bytes, dict]:
    """The new jsonl and metadata.json bytes of a sample, and its ``text_enrichment`` record."""
    jsonl = (json.dumps(row, ensure_ascii=False) + "\n").encode("utf-8")
    record = {"model": row.get("model"), "prompt_template_version": PROMPT_TEMPLATE_VERSION,
              "prompt_template_sha256": PROMPT_TEMPLATE_SHA256, "checker_version": CHECKER_VERSION,
              "source": result.source, "attempts": result.attempts, "failures": result.failures}
    new = dict(meta)
    new["files"] = [dict(f, sha256=hashlib.sha256(jsonl).hexdigest(), bytes=len(jsonl)) if f["path"] == LLM_FILE
                    else f for f in meta["files"]]
    if not any(f["path"] == LLM_FILE for f in new["files"]):
        raise EnrichError(f"{meta.get('sample_id')}: metadata.json does not list {LLM_FILE}")
    new["text_enrichment"] = record
    return jsonl, (json.dumps(new, indent=2) + "\n").encode("utf-8"), record


def commit_sample(root: Path, folder: Path, jsonl: bytes, metadata: bytes, exchange: bool) -> None:
    """Put the new jsonl and metadata.json into a sample folder, atomically when ``exchange``."""
    staging = root / STAGING_DIR
    stage = staging / folder.name
    shutil.rmtree(stage, ignore_errors=True)
    if exchange:
        for dirpath, _dirs, names in os.walk(folder):
            rel_dir = Path(dirpath).relative_to(folder)
            (stage / rel_dir).mkdir(parents=True, exist_ok=True)
            for name in names:
                rel = (rel_dir / name).as_posix()
                if rel not in (LLM_FILE, "metadata.json"):
                    _link_or_copy(Path(dirpath) / name, stage / rel)
        write_bytes(stage / LLM_FILE, jsonl, fsync=False)
        write_bytes(stage / "metadata.json", metadata, fsync=False)
        fsync_tree(stage)  # the links' inodes are the live folder's, already durable; cheap to repeat
        if not exchange_paths(stage, folder):
            raise OSError(errno.ENOTSUP, "the filesystem refused RENAME_EXCHANGE", str(folder))
        fsync_path(folder.parent)
        fsync_path(staging)
        shutil.rmtree(stage, ignore_errors=True)  # the old folder, removed only now that the new one is in place
        return
    for rel, data in ((LLM_FILE, jsonl), ("metadata.json", metadata)):  # jsonl first: metadata names its hash
        write_bytes(folder / rel, data)


def is_enriched(folder: Path, meta: dict, model: str) -> bool:
    """A sample finished by this model and prompt template version, its jsonl hash matching its metadata."""
    te = meta.get("text_enrichment") or {}
    if te.get("model") != model or te.get("prompt_template_version") != PROMPT_TEMPLATE_VERSION:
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
        self.entries: dict[str, dict] = {}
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
        e = self.entries.get(sample_id)
        return bool(e) and e.get("model") == model and e.get("prompt_template_version") == PROMPT_TEMPLATE_VERSION

    def append(self, entry: dict) -> None:
        self._fh.write(json.dumps(entry, ensure_ascii=False, sort_keys=True) + "\n")
        self._fh.flush()
        os.fsync(self._fh.fileno())
        self.entries[entry["sample_id"]] = entry

    def close(self) -> None:
        self._fh.close()


# the release ------------------------------------------------------------------------------------
def _load_manifest(root: Path) -> dict:
    from cadforge.release.packager import MANIFEST_FILE

    try:
        manifest = json.loads((root / MANIFEST_FILE).read_text(encoding="utf-8"))
        assert isinstance(manifest.get("samples"), list)
        return manifest
    except (OSError, ValueError, AssertionError):
        raise EnrichError(f"{root}: no readable {MANIFEST_FILE} (not a packaged release)") from None


def _enrich_sample(root: Path, entry: dict, client: ChatClient, exchange: bool, force: bool,
                   stop: threading.Event) -> dict:
    sid = entry["sample_id"]
    out: dict[str, Any] = {"sample_id": sid, "relpath": entry["relpath"]}
    if stop.is_set():
        return {**out, "status": "not_attempted"}
    folder = root / entry["relpath"]
    for sub in (folder, folder / "text"):  # a run killed mid-write (no exchange) left a temporary file beside one
        remove_stale_temps(sub)
    try:
        rec = SampleRecord.load(folder)
    except (OSError, ValueError, KeyError) as exc:
        return {**out, "status": "error", "error": f"{sid}: cannot read the sample: {exc}"}
    model = client.settings.model
    if not force and is_enriched(folder, rec.metadata, model):
        te = rec.metadata["text_enrichment"]
        return {**out, "status": "adopted", "source": te["source"], "attempts": te["attempts"],
                "llm_sha256": sha256_file(folder / LLM_FILE)}
    try:
        result = enrich_record(client, rec)
    except TransientError as exc:
        return {**out, "status": "unavailable", "error": str(exc), "kind": exc.kind}
    except PermanentError as exc:
        stop.set()
        return {**out, "status": "error", "error": str(exc)}
    try:
        jsonl, metadata, _record = sample_update(rec.metadata, result.row, result)
        commit_sample(root, folder, jsonl, metadata, exchange)
    except (OSError, EnrichError) as exc:
        stop.set()
        return {**out, "status": "error", "error": f"{sid}: cannot write the sample: {exc}"}
    return {**out, "status": "accepted" if result.source == "llm" else "replaced", "source": result.source,
            "attempts": result.attempts, "failures": result.failures,
            "llm_sha256": hashlib.sha256(jsonl).hexdigest()}


def enrichment_report(root: Path, entries: list[dict] | None = None) -> dict:
    """The ``text_enrichment`` key of quality_report.json, counted over every sample's metadata.json."""
    root = Path(root)
    entries = entries if entries is not None else _load_manifest(root)["samples"]
    rows: Counter = Counter()
    mismatches: Counter = Counter()
    replaced_by: Counter = Counter()
    models: Counter = Counter()
    versions: Counter = Counter()
    answers = rejected = 0
    for e in entries:
        try:
            te = json.loads((root / e["relpath"] / "metadata.json").read_text(encoding="utf-8")).get(REPORT_KEY)
        except (OSError, ValueError):
            te = None
        if not isinstance(te, dict):
            rows["not_enriched"] += 1
            continue
        rows["enriched"] += 1
        models[str(te.get("model"))] += 1
        versions[str(te.get("prompt_template_version"))] += 1
        failures = te.get("failures") or []
        answers += int(te.get("attempts") or 0)
        rejected += len(failures)
        for types in failures:
            mismatches.update(set(types))
        if failures:
            rows["retried"] += 1
        if te.get("source") == "llm":
            rows["accepted"] += 1
            rows["accepted_first_attempt" if not failures else "accepted_after_retry"] += 1
        else:
            rows["replaced"] += 1
            replaced_by.update({t for types in failures for t in types})
    return {
        "checker_version": CHECKER_VERSION, "prompt_template_version": PROMPT_TEMPLATE_VERSION,
        "samples": len(entries), "enriched": rows["enriched"], "not_enriched": rows["not_enriched"],
        "rows": {k: rows[k] for k in ("accepted", "accepted_first_attempt", "accepted_after_retry", "retried",
                                       "replaced")},
        "answers": answers, "rejected_answers": rejected,
        "mismatches": {t: mismatches[t] for t in MISMATCH_TYPES},
        "replaced_by_type": {t: replaced_by[t] for t in MISMATCH_TYPES},
        "models": dict(sorted(models.items())), "prompt_template_versions": dict(sorted(versions.items())),
    }


def repackage(root: Path) -> dict:
    """Re-run the packager over a release's sample folders (manifest, reports, Parquet, Croissant, card).

    The sample and attempt rows come from the release state (``.cadforge/state.sqlite``); a release without
    one (a copied or downloaded release) is re-packaged from its manifest and metadata, keeping its scheduler
    report as it was.
    """
    from cadforge.release.layout import STATE_FILE
    from cadforge.release.packager import SCHEDULER_FILE, package_release, write_atomic
    from cadforge.release.planner import Planner
    from cadforge.release.spec import ReleaseSpec

    root = Path(root)
    keep: bytes | None = None
    if (root / STATE_FILE).is_file():
        from cadforge.release.state import ReleaseState

        state = ReleaseState(root / STATE_FILE)
        try:
            spec = ReleaseSpec.model_validate_json(state.stored_spec())
            samples, attempts = state.samples(), state.attempts()
        finally:
            state.close()
    else:
        manifest = _load_manifest(root)
        spec = ReleaseSpec.model_validate(manifest["spec"])
        samples, attempts = [], []
        for e in manifest["samples"]:
            meta = json.loads((root / e["relpath"] / "metadata.json").read_text(encoding="utf-8"))
            samples.append({"slot": e["slot"], "sample_id": e["sample_id"], "relpath": e["relpath"],
                            "level": e["level"], "template": e["template"], "category": e["category"],
                            "attempt": meta["attempt"], "seed": meta["seed"], "signature": e["hashes"]["signature"],
                            "hashes": e["hashes"], "timings": meta.get("timings", {})})
            attempts.append({"slot": e["slot"], "attempt": meta["attempt"], "template": e["template"],
                             "seed": meta["seed"], "outcome": "accepted", "message": "", "wall_s": None,
                             "worker": None})
        with contextlib.suppress(OSError):
            keep = (root / SCHEDULER_FILE).read_bytes()
    summary = package_release(root, spec, samples, attempts, Planner(spec).targets)
    if keep is not None:
        write_atomic(root / SCHEDULER_FILE, keep)
    return summary


class _Progress:
    def __init__(self, total: int, enabled: bool):
        self.total, self.enabled, self.done, self.shown, self.last = total, enabled, 0, -1, 0.0
        self.started = time.time()

    def update(self, counts: Counter, final: bool = False) -> None:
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


def _run_samples(root: Path, todo: list[dict], client: ChatClient, exchange: bool, force: bool, journal: Journal,
                 progress: bool) -> tuple[Counter, Counter, list[str]]:
    """Enrich ``todo`` on a thread pool (at most ``2 * concurrency`` queued), journaling each finished sample."""
    settings = client.settings
    counts: Counter = Counter()
    mismatches: Counter = Counter()
    errors: list[str] = []
    stop = threading.Event()
    bar = _Progress(len(todo), progress)
    consecutive_unavailable = submitted = 0
    pending: set[Future] = set()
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
                for out in (fut.result() for fut in finished):
                    status = out["status"]
                    counts[status] += 1
                    if status in ("accepted", "replaced", "adopted"):
                        consecutive_unavailable = 0
                        for types in out.get("failures", []):
                            mismatches.update(set(types))
                        journal.append({"sample_id": out["sample_id"], "relpath": out["relpath"],
                                        "model": settings.model, "prompt_template_version": PROMPT_TEMPLATE_VERSION,
                                        "source": out["source"], "attempts": out["attempts"],
                                        "llm_sha256": out["llm_sha256"]})
                    elif status in ("unavailable", "error"):
                        if len(errors) < 10:
                            errors.append(out["error"])
                        consecutive_unavailable += status == "unavailable"
                        if consecutive_unavailable >= max(3, settings.concurrency):
                            stop.set()  # the endpoint is down: stop asking, a re-run resumes
                    bar.update(counts)
        except BaseException:  # Ctrl-C: in-flight samples finish or give up, no more start
            stop.set()
            raise
        finally:
            bar.update(counts, final=True)
    counts["not_attempted"] += len(todo) - submitted
    return counts, mismatches, errors


def enrich_release(root: Path, settings: EnrichSettings, *, force: bool = False, limit: int | None = None,
                   progress: bool = False, transport: httpx.BaseTransport | None = None) -> dict:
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
    root = Path(root)
    manifest = _load_manifest(root)
    entries = manifest["samples"][:limit] if limit is not None else manifest["samples"]
    started = time.perf_counter()
    client = ChatClient(settings, transport=transport)
    shutil.rmtree(root / STAGING_DIR, ignore_errors=True)
    exchange = exchange_supported(root)
    journal = Journal(root / JOURNAL_FILE)
    todo = [e for e in entries if force or not journal.done(e["sample_id"], settings.model)]
    try:
        counts, mismatches, errors = _run_samples(root, todo, client, exchange, force, journal, progress)
    finally:
        journal.close()
    counts["skipped"] = len(entries) - len(todo)
    shutil.rmtree(root / STAGING_DIR, ignore_errors=True)
    llm_seconds = time.perf_counter() - started
    packaged = repackage(root)
    from cadforge.release.packager import update_quality_report

    report = enrichment_report(root, manifest["samples"])
    update_quality_report(root, REPORT_KEY, report)
    done = sum(1 for e in entries if journal.done(e["sample_id"], settings.model))
    enriched = counts["accepted"] + counts["replaced"]
    return {
        "release": str(root), "model": settings.model, "endpoint": re.sub(r"//[^/@]*@", "//", client.endpoint),
        "prompt_template_version": PROMPT_TEMPLATE_VERSION, "samples": len(entries), "done": done,
        "complete": done == len(entries),
        "outcomes": {k: counts[k] for k in ("accepted", "replaced", "adopted", "skipped", "unavailable", "error",
                                            "not_attempted")},
        "mismatches": {t: mismatches[t] for t in MISMATCH_TYPES},
        "requests": dict(sorted(client.stats.items())),
        "atomic_exchange": exchange,
        "seconds": round(time.perf_counter() - started, 3), "seconds_llm": round(llm_seconds, 3),
        "seconds_package": packaged.get("seconds"),
        "samples_per_second": round(enriched / llm_seconds, 3) if enriched else 0.0,
        "quality_report": report, "errors": errors,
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
