"""The reports of a packaged release: ``quality_report.json`` and ``scheduler_report.json``.

:class:`ReleaseTally` accumulates what the quality report needs over the scanned samples (completeness
per modality, problems, operation and feature-label use, duplicate hashes, library versions), keeping only
per-sample hashes and small counters; :func:`release_warnings`, :func:`quality_report` and
:func:`scheduler_report` turn it and the state's rows into the reports' JSON documents.
"""

from __future__ import annotations

import json
from collections import Counter
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from cadforge.release.layout import MODALITIES, SPLITS, sample_id
from cadforge.release.package_rows import PackagedAttempt, PackagedSample
from cadforge.release.scan import ScannedSample
from cadforge.release.spec import ReleaseSpec

DUPLICATE_HASHES = ("program", "tree", "ir", "signature", "solid")
FAILED_EXPORT_REASONS = ("export_error", "step_error")
MAX_EXAMPLES = 5
MAX_INCOMPLETE_EXAMPLES = 50

Json = dict[str, Any]


def share(part: int, whole: int) -> float:
    return round(part / whole, 6) if whole else 0.0


def _modality_counters() -> dict[str, Counter[str]]:
    return {m: Counter() for m in MODALITIES}


def _hash_sets() -> dict[str, set[bytes]]:
    return {k: set() for k in DUPLICATE_HASHES}


@dataclass
class ReleaseTally:
    """Counters over the scanned samples of a release, fed one sample at a time (:meth:`add`)."""

    modality: dict[str, Counter[str]] = field(default_factory=_modality_counters)
    incomplete: list[Json] = field(default_factory=list)
    problem_count: int = 0
    incomplete_count: int = 0
    op_use: Counter[str] = field(default_factory=Counter)
    label_use: Counter[str] = field(default_factory=Counter)
    dup_counts: dict[str, int] = field(default_factory=lambda: dict.fromkeys(DUPLICATE_HASHES, 0))
    distinct: dict[str, int] = field(default_factory=dict)
    versions_seen: dict[str, Any] = field(default_factory=dict)
    _seen: dict[str, set[bytes]] = field(default_factory=_hash_sets)

    def add(self, row: PackagedSample, scan: ScannedSample) -> None:
        for m, state in scan.status.items():
            self.modality[m][state] += 1
        if scan.problems:
            self.problem_count += len(scan.problems)
            self.incomplete_count += 1
            if len(self.incomplete) < MAX_INCOMPLETE_EXAMPLES:
                self.incomplete.append({"sample_id": row.sample_id, "problems": scan.problems[:5]})
        self.op_use.update(scan.operations)
        self.label_use.update(scan.labels)
        for key in DUPLICATE_HASHES:
            value = row.hash(key)
            if value is None:
                continue
            digest = bytes.fromhex(value) if len(value) == 64 else value.encode()
            if digest in self._seen[key]:
                self.dup_counts[key] += 1
            else:
                self._seen[key].add(digest)
        if scan.versions is not None:
            self.versions_seen.setdefault(json.dumps(scan.versions, sort_keys=True), scan.versions)

    def finish(self) -> None:
        """Count the distinct hashes and drop the hash sets (the only per-sample memory)."""
        self.distinct = {k: len(v) for k, v in self._seen.items()}
        self._seen = _hash_sets()


def release_versions(tally: ReleaseTally, fallback: Callable[[], dict[str, str]], warnings: list[str]) -> Any:
    """The library versions the manifest names: the first set the samples name (warned when several), else ``fallback()``."""
    if not tally.versions_seen:
        return fallback()
    if len(tally.versions_seen) > 1:
        warnings.append(f"samples were made with {len(tally.versions_seen)} different library version sets; "
                        "the manifest lists the first")
    return next(iter(tally.versions_seen.values()))


def release_warnings(rows: Sequence[PackagedSample], targets: Mapping[int, int], splits: Mapping[str, list[str]],
                     split_targets: Sequence[int], tally: ReleaseTally, failed_exports: int) -> list[str]:
    """The warnings of the quality report beyond the version one: levels, splits, duplicates, modalities, exports."""
    warnings: list[str] = []
    n = len(rows)
    per_level = Counter(r.level for r in rows)
    for lvl in sorted(targets):
        if per_level.get(lvl, 0) != targets[lvl]:
            warnings.append(f"L{lvl}: {per_level.get(lvl, 0)} accepted samples, target {targets[lvl]}")
    for name, target in zip(SPLITS, split_targets, strict=False):
        if len(splits[name]) != target:
            warnings.append(f"split {name}: {len(splits[name])} samples, target {target} "
                            "(template-disjoint splits assign whole families)")
    for key, count in tally.dup_counts.items():
        if count and key in ("signature", "solid", "program"):
            warnings.append(f"{count} exact duplicate(s) by {key} hash")
    for m, counter in tally.modality.items():
        if counter.get("ok", 0) != n:
            warnings.append(f"modality {m}: {n - counter.get('ok', 0)} of {n} samples incomplete or mismatched")
    if failed_exports:
        warnings.append(f"{failed_exports} attempt(s) failed at export (step_error/export_error)")
    return warnings


def failed_export_count(attempts: Sequence[PackagedAttempt]) -> int:
    return sum(a.outcome in FAILED_EXPORT_REASONS for a in attempts)


def _coverage(use: Counter[str], vocabulary: Sequence[str], n: int, entry: str) -> Json:
    return {
        entry: {t: {"samples": use.get(t, 0), "share": share(use.get(t, 0), n)} for t in vocabulary},
        "used": sum(1 for t in vocabulary if use.get(t)), "vocabulary": len(vocabulary),
        "never_used": [t for t in vocabulary if not use.get(t)],
        "unknown": sorted(set(use) - set(vocabulary)),
    }


def quality_report(n: int, tally: ReleaseTally, attempts: Sequence[PackagedAttempt], op_tokens: Sequence[str],
                   labels: Sequence[str], warnings: list[str]) -> Json:
    """The packager's keys of ``quality_report.json`` (call :meth:`ReleaseTally.finish` first)."""
    return {
        "schema_version": "1.0",
        "samples": n,
        "completeness": {m: {"complete": c.get("ok", 0), "missing": c.get("missing", 0),
                             "invalid": c.get("invalid", 0), "hash_mismatch": c.get("hash_mismatch", 0),
                             "share": share(c.get("ok", 0), n), "files": list(MODALITIES[m])}
                         for m, c in tally.modality.items()},
        "incomplete_samples": {"count": tally.incomplete_count, "problems": tally.problem_count,
                               "examples": tally.incomplete},
        "duplicates": {k: {"duplicates": tally.dup_counts[k], "distinct": tally.distinct[k]} for k in DUPLICATE_HASHES},
        "failed_exports": {"count": failed_export_count(attempts),
                           "by_reason": {r: sum(a.outcome == r for a in attempts) for r in FAILED_EXPORT_REASONS}},
        "operation_coverage": _coverage(tally.op_use, op_tokens, n, "tokens"),
        "feature_label_coverage": _coverage(tally.label_use, labels, n, "labels"),
        "warnings": warnings,
    }


# the scheduler report ---------------------------------------------------------------------------
def _failures(ordered: Sequence[PackagedAttempt]) -> dict[str, Json]:
    failures: dict[str, Json] = {}
    for a in ordered:
        if a.accepted:
            continue
        entry = failures.setdefault(a.outcome, {"count": 0, "examples": []})
        entry["count"] += 1
        if len(entry["examples"]) < MAX_EXAMPLES:
            entry["examples"].append({"sample_id": sample_id(a.slot), "slot": a.slot, "attempt": a.attempt,
                                      "template": a.template, "seed": a.seed, "message": (a.message or "")[:500]})
    return failures


def _stage_means(samples: Sequence[PackagedSample]) -> dict[str, float]:
    stage_totals: dict[str, float] = {}
    for r in samples:
        for stage, seconds in r.timings.items():
            if isinstance(seconds, (int, float)):
                stage_totals[stage] = stage_totals.get(stage, 0.0) + seconds
    return {k: round(v / len(samples), 6) for k, v in sorted(stage_totals.items())}


def scheduler_report(spec: ReleaseSpec, samples: Sequence[PackagedSample], attempts: Sequence[PackagedAttempt],
                     targets: Mapping[int, int]) -> Json:
    """Targets vs accepted, attempts, duplicate retries, failures by reason, exhausted slots."""
    accepted = Counter(r.level for r in samples)
    per_level = {f"L{lvl}": {"target": int(targets.get(lvl, 0)), "accepted": accepted.get(lvl, 0),
                             "missing": max(0, int(targets.get(lvl, 0)) - accepted.get(lvl, 0))}
                 for lvl in sorted(set(targets) | set(accepted))}
    ordered = sorted(attempts, key=lambda a: (a.slot, a.attempt))
    failures = _failures(ordered)
    per_slot = Counter(a.slot for a in ordered)
    wall = [a.wall_s for a in ordered if a.wall_s is not None]
    done = {r.slot for r in samples}
    exhausted = sorted(s for s, n in per_slot.items() if s not in done and n >= spec.max_attempts)
    unfilled = [s for s in range(1, spec.samples + 1) if s not in done]
    templates_tried = Counter(a.template for a in ordered)
    templates_failed = Counter(a.template for a in ordered if not a.accepted)
    return {
        "schema_version": "1.0",
        "targets": per_level,
        "samples": {"target": spec.samples, "accepted": len(samples), "unfilled": len(unfilled)},
        "attempts": {"total": len(ordered), "accepted": sum(a.accepted for a in ordered),
                     "failed": sum(not a.accepted for a in ordered),
                     "per_accepted_sample": round(len(ordered) / len(samples), 6) if samples else None,
                     "max_per_slot": spec.max_attempts},
        "duplicate_signature_retries": failures.get("duplicate_signature", {}).get("count", 0),
        "failures": {reason: failures[reason] for reason in sorted(failures)},
        "failures_by_template": {t: {"attempts": templates_tried[t], "failed": templates_failed[t]}
                                 for t in sorted(templates_tried)},
        "exhausted_slots": {"count": len(exhausted), "slots": exhausted[:1000]},
        "worker_seconds": {"total": round(sum(wall), 3), "mean_per_attempt": round(sum(wall) / len(wall), 6)
                           if wall else None},
        "stage_seconds_mean": _stage_means(samples),
    }
