"""Packaging a finished release: manifest, reports, splits, schemas, vocabularies, Parquet, card.

:func:`package_release` reads every accepted sample folder once (hashing each file against the
``files`` list of its ``metadata.json``) and writes, at the release root::

    dataset_manifest.json     spec, versions, template catalog, counts, every sample with its hashes
    quality_report.json       completeness per modality, duplicates, coverage, warnings
    scheduler_report.json     targets vs accepted, attempts, failures by reason, exhausted slots
    splits/{train,val,test}.txt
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

The Parquet tables are written by :mod:`cadforge.release.parquet_tables`, the dataset card is
rendered by :mod:`cadforge.release.dataset_card` and the Croissant file by :mod:`cadforge.release.croissant`.
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
import random
from collections import Counter
from collections.abc import Iterable, Iterator
from concurrent.futures import ThreadPoolExecutor
from importlib import resources
from pathlib import Path
from typing import Any

from cadforge.crashpoint import crash_point
from cadforge.fsio import atomic_write, remove_stale_temps, write_bytes
from cadforge.release.dataset_card import dataset_card
from cadforge.release.layout import CONTENT_HASH_FILES, MODALITIES, SAMPLE_FILES, SPLITS
from cadforge.release.parquet_tables import _SplitWriters
from cadforge.release.planner import derive_seed
from cadforge.release.sample import sha256_file
from cadforge.release.spec import ReleaseSpec

MANIFEST_HASHES = ("program", "tree", "ir", "step", "pointcloud", "signature", "solid")
DUPLICATE_HASHES = ("program", "tree", "ir", "signature", "solid")
FAILED_EXPORT_REASONS = ("export_error", "step_error")
MAX_EXAMPLES = 5
RELEASE_SCHEMAS = ("feature_tree", "brep", "metadata", "dataset_manifest", "quality_report", "scheduler_report")
"""Schemas copied into ``<release>/schema/`` (``<name>.schema.json``)."""

MANIFEST_FILE = "dataset_manifest.json"
QUALITY_FILE = "quality_report.json"
SCHEDULER_FILE = "scheduler_report.json"
CROISSANT_FILE = "croissant.json"
README_FILE = "README.md"

_CAPTION_KEYS = ("caption", "short_caption", "deterministic_caption", "summary")
_DESCRIPTION_KEYS = ("description", "summary")


# durable, deterministic writing -----------------------------------------------------------------
PACKAGED_FOLDERS = ("", "splits", "parquet", "schema", "vocab")
"""The folders (relative to the release root) that packaging writes files into."""


def write_atomic(path: Path, data: str | bytes) -> None:
    """Write one packaged file durably (:func:`cadforge.fsio.write_bytes`); ``str`` is written as UTF-8."""
    write_bytes(path, data.encode("utf-8") if isinstance(data, str) else data)
    crash_point("package.file")


def remove_stale_packaging_temps(root: Path) -> list[str]:
    """Remove the temporary files a killed packaging run left in the packaged folders."""
    removed: list[str] = []
    for rel in PACKAGED_FOLDERS:
        removed += [f"{rel}/{name}".lstrip("/") for name in remove_stale_temps(root / rel)]
    return removed


def dump_json(obj: Any) -> str:
    """The release's JSON text form: 2-space indent, UTF-8, trailing newline."""
    return json.dumps(obj, indent=2, ensure_ascii=False, allow_nan=False) + "\n"


def _share(part: int, whole: int) -> float:
    return round(part / whole, 6) if whole else 0.0


# splits ---------------------------------------------------------------------------------------
def split_counts(n: int, percentages: Iterable[float]) -> list[int]:
    """Samples per split by largest-remainder rounding (ties go to the earlier split)."""
    exact = [n * p / 100.0 for p in percentages]
    counts = [int(x) for x in exact]
    order = sorted(range(len(exact)), key=lambda i: (-(exact[i] - counts[i]), i))
    for i in order[: n - sum(counts)]:
        counts[i] += 1
    return counts


def assign_splits(spec: ReleaseSpec, samples: list[dict]) -> dict[str, list[str]]:
    """``{split: sorted relpaths}`` for the sample rows (needs ``relpath`` and ``template``).

    Without ``template_disjoint_splits`` the relpaths (slot order) are shuffled with a seed derived
    from ``spec.seed`` and cut into train/val/test at the largest-remainder counts of
    ``spec.splits``: the sizes are exact.

    With ``template_disjoint_splits`` whole template families go to one split. The families
    (sorted by name) are shuffled with a seed derived from ``spec.seed``; in that order each
    family goes to the split whose remaining quota (target count minus samples already given to
    it) is largest, ties to the earlier split. A split with a 0% share never receives a family,
    and a split ends at most one family's sample count above its target, so the ratios are met up
    to the granularity of the families (few families or one dominant family give coarse splits;
    the achieved counts are in the manifest and deviations are warned about in the quality report).
    """
    rows = sorted(samples, key=lambda r: r["slot"])
    targets = split_counts(len(rows), spec.splits)
    out: dict[str, list[str]] = {name: [] for name in SPLITS}
    if not spec.template_disjoint_splits:
        relpaths = [r["relpath"] for r in rows]
        random.Random(derive_seed(spec.seed, "splits")).shuffle(relpaths)
        start = 0
        for name, count in zip(SPLITS, targets):
            out[name] = sorted(relpaths[start:start + count])
            start += count
        return out
    families: dict[str, list[str]] = {}
    for r in rows:
        families.setdefault(r["template"], []).append(r["relpath"])
    order = sorted(families)
    random.Random(derive_seed(spec.seed, "split-families")).shuffle(order)
    assigned = [0, 0, 0]
    for family in order:
        i = max(range(3), key=lambda k: (targets[k] - assigned[k], -k))
        assigned[i] += len(families[family])
        out[SPLITS[i]].extend(families[family])
    return {name: sorted(paths) for name, paths in out.items()}


# per-sample scan --------------------------------------------------------------------------------
def _load_json(path: Path) -> Any:
    with open(path, encoding="utf-8") as fh:
        return json.load(fh)


def _first_text(doc: dict, keys: tuple[str, ...]) -> str | None:
    for key in keys:
        value = doc.get(key)
        if isinstance(value, str) and value:
            return value
    return None


def scan_sample(root: Path, row: dict) -> dict[str, Any]:
    """Read one sample folder: per-modality completeness, problems, coverage sets and its Parquet row."""
    folder = root / row["relpath"]
    status: dict[str, str] = {}
    problems: list[str] = []
    sid = row["sample_id"]
    meta: dict | None = None
    try:
        meta = _load_json(folder / "metadata.json")
        if not isinstance(meta, dict):
            raise ValueError("not an object")
    except FileNotFoundError:
        status["metadata"] = "missing"
        problems.append(f"{sid}: metadata.json missing")
        meta = None
    except (OSError, ValueError) as exc:
        status["metadata"] = "invalid"
        problems.append(f"{sid}: metadata.json unreadable: {exc}")
        meta = None
    listed: dict[str, str] = {}
    if meta is not None:
        listed = {f.get("path"): f.get("sha256") for f in meta.get("files", []) if isinstance(f, dict)}
        mismatch = []
        if meta.get("sample_id") != sid or meta.get("relpath") != row["relpath"]:
            mismatch.append("sample_id/relpath")
        mhashes = meta.get("hashes") or {}
        mismatch += [k for k in MANIFEST_HASHES if mhashes.get(k) != row["hashes"].get(k)]
        unlisted = [p for p in SAMPLE_FILES if p not in listed]
        if mismatch:
            status["metadata"] = "hash_mismatch"
            problems.append(f"{sid}: metadata.json disagrees with the state on {', '.join(mismatch)}")
        elif unlisted:
            status["metadata"] = "missing"
            problems.append(f"{sid}: metadata.json does not list {', '.join(unlisted[:3])}")
        else:
            status["metadata"] = "ok"
    file_sha: dict[str, str] = {}
    for modality, paths in MODALITIES.items():
        if modality == "metadata":
            continue
        state = "ok"
        for rel in paths:
            path = folder / rel
            if not path.is_file():
                state = "missing"
                problems.append(f"{sid}: {rel} missing")
                break
            digest = sha256_file(path)
            file_sha[rel] = digest
            if rel not in listed or listed[rel] != digest:
                state = "hash_mismatch"
                problems.append(f"{sid}: {rel} sha256 differs from metadata.json")
                break
        status[modality] = state
    for key, rel in CONTENT_HASH_FILES.items():
        if rel in file_sha and row["hashes"].get(key) != file_sha[rel]:
            if status.get(_modality_of(rel)) == "ok":
                status[_modality_of(rel)] = "hash_mismatch"
            problems.append(f"{sid}: {rel} sha256 differs from the recorded {key} hash")

    labels: list[str] = []
    tree_text = _read_text(folder / "feature_tree.json")
    if tree_text is not None:
        with contextlib.suppress(ValueError, TypeError, KeyError):
            labels = sorted({n["label"] for n in json.loads(tree_text)["features"]})
    texts: dict = {}
    with contextlib.suppress(OSError, ValueError):
        texts = _load_json(folder / "text" / "descriptions.json")
        texts = texts if isinstance(texts, dict) else {}
    llm: dict = {}
    llm_text = _read_text(folder / "text" / "llm_descriptions.jsonl")
    if llm_text:
        with contextlib.suppress(ValueError):
            first = json.loads(llm_text.splitlines()[0])
            llm = first if isinstance(first, dict) else {}
    m = meta or {}
    counts = m.get("counts") or {}
    bbox = (m.get("bbox") or {}).get("size") or [None, None, None]
    operations = m.get("operations") or []
    steps = texts.get("construction_steps")
    record = {
        "sample_id": sid, "relpath": row["relpath"], "slot": row["slot"], "level": row["level"],
        "template": row["template"], "category": row["category"], "seed": row.get("seed"),
        "attempt": row.get("attempt"),
        "num_features": m.get("num_features"), "num_operations": len(operations) if meta else None,
        "operations": " ".join(operations) if meta else None,
        "op_counts": json.dumps(m.get("op_counts") or {}, sort_keys=True) if meta else None,
        "tree_nodes": counts.get("tree_nodes"), "history_depth": counts.get("depth"),
        "dependency_edges": counts.get("dependency_edges"), "num_parameters": counts.get("parameters"),
        "faces": counts.get("faces"), "edges": counts.get("edges"), "vertices": counts.get("vertices"),
        "volume": m.get("volume"), "area": m.get("area"),
        "bbox_x": bbox[0], "bbox_y": bbox[1], "bbox_z": bbox[2],
        "aspect_ratio": (m.get("bbox") or {}).get("aspect_ratio"),
        "program_lines": counts.get("program_lines"), "ir_tokens": counts.get("ir_tokens"),
        "program": _read_text(folder / "program.py"), "feature_tree": tree_text,
        "training_ir": _read_text(folder / "training_ir.txt"),
        "caption": _first_text(texts, _CAPTION_KEYS), "description": _first_text(texts, _DESCRIPTION_KEYS),
        "construction_steps": json.dumps(steps, ensure_ascii=False) if isinstance(steps, list) else None,
        "llm_caption": llm.get("caption") if isinstance(llm.get("caption"), str) else None,
        "llm_description": llm.get("description") if isinstance(llm.get("description"), str) else None,
        "llm_source": llm.get("source") if isinstance(llm.get("source"), str) else None,
        "signature": row["hashes"].get("signature"), "solid_hash": row["hashes"].get("solid"),
    }
    return {"status": status, "problems": problems, "operations": sorted(set(operations)), "labels": labels,
            "versions": m.get("versions"), "record": record}


def _modality_of(rel: str) -> str:
    return next(k for k, paths in MODALITIES.items() if rel in paths)


def _read_text(path: Path) -> str | None:
    try:
        with open(path, encoding="utf-8", newline="") as fh:
            return fh.read()
    except (OSError, UnicodeDecodeError):
        return None


def _ordered_map(fn, items: list, workers: int, chunk: int = 64) -> Iterator:
    """``map(fn, items)`` in order, on a thread pool, with at most ``chunk * 2`` results pending."""
    if workers <= 1:
        yield from map(fn, items)
        return
    with ThreadPoolExecutor(max_workers=workers) as pool:
        pending = None
        for start in range(0, len(items), chunk):
            batch = [pool.submit(fn, item) for item in items[start:start + chunk]]
            if pending is not None:
                for fut in pending:
                    yield fut.result()
            pending = batch
        for fut in pending or []:
            yield fut.result()


# reports --------------------------------------------------------------------------------------
def template_catalog(spec: ReleaseSpec) -> list[dict]:
    """``{name, category, level, description}`` of every family the spec allows (level, name order)."""
    from cadforge.templates import all_templates

    chosen = set(spec.templates) if spec.templates is not None else None
    return [{"name": t.name, "category": t.category, "level": t.level, "description": t.description}
            for t in all_templates() if chosen is None or t.name in chosen]


def scheduler_report(spec: ReleaseSpec, samples: list[dict], attempts: list[dict],
                     targets: dict[int, int]) -> dict:
    """Targets vs accepted, attempts, duplicate retries, failures by reason, exhausted slots."""
    from cadforge.release.layout import sample_id

    accepted = Counter(r["level"] for r in samples)
    per_level = {f"L{lvl}": {"target": int(targets.get(lvl, 0)), "accepted": accepted.get(lvl, 0),
                             "missing": max(0, int(targets.get(lvl, 0)) - accepted.get(lvl, 0))}
                 for lvl in sorted(set(targets) | set(accepted))}
    ordered = sorted(attempts, key=lambda a: (a["slot"], a["attempt"]))
    failures: dict[str, dict] = {}
    per_slot = Counter(a["slot"] for a in ordered)
    wall = [a["wall_s"] for a in ordered if isinstance(a.get("wall_s"), (int, float))]
    for a in ordered:
        if a["outcome"] == "accepted":
            continue
        entry = failures.setdefault(a["outcome"], {"count": 0, "examples": []})
        entry["count"] += 1
        if len(entry["examples"]) < MAX_EXAMPLES:
            entry["examples"].append({"sample_id": sample_id(a["slot"]), "slot": a["slot"], "attempt": a["attempt"],
                                      "template": a["template"], "seed": a["seed"],
                                      "message": (a.get("message") or "")[:500]})
    done = {r["slot"] for r in samples}
    exhausted = sorted(s for s, n in per_slot.items() if s not in done and n >= spec.max_attempts)
    unfilled = [s for s in range(1, spec.samples + 1) if s not in done]
    templates_tried = Counter(a["template"] for a in ordered)
    templates_failed = Counter(a["template"] for a in ordered if a["outcome"] != "accepted")
    stage_totals: dict[str, float] = {}
    for r in samples:
        for stage, seconds in (r.get("timings") or {}).items():
            if isinstance(seconds, (int, float)):
                stage_totals[stage] = stage_totals.get(stage, 0.0) + seconds
    return {
        "schema_version": "1.0",
        "targets": per_level,
        "samples": {"target": spec.samples, "accepted": len(samples), "unfilled": len(unfilled)},
        "attempts": {"total": len(ordered), "accepted": sum(a["outcome"] == "accepted" for a in ordered),
                     "failed": sum(a["outcome"] != "accepted" for a in ordered),
                     "per_accepted_sample": round(len(ordered) / len(samples), 6) if samples else None,
                     "max_per_slot": spec.max_attempts},
        "duplicate_signature_retries": failures.get("duplicate_signature", {}).get("count", 0),
        "failures": {reason: failures[reason] for reason in sorted(failures)},
        "failures_by_template": {t: {"attempts": templates_tried[t], "failed": templates_failed[t]}
                                 for t in sorted(templates_tried)},
        "exhausted_slots": {"count": len(exhausted), "slots": exhausted[:1000]},
        "worker_seconds": {"total": round(sum(wall), 3), "mean_per_attempt": round(sum(wall) / len(wall), 6)
                           if wall else None},
        "stage_seconds_mean": {k: round(v / len(samples), 6) for k, v in sorted(stage_totals.items())},
    }


# the packager -----------------------------------------------------------------------------------
def package_release(root: Path, spec: ReleaseSpec, samples: list[dict], attempts: list[dict],
                    targets: dict[int, int], workers: int | None = None) -> dict:
    """Write the packaged files of a release whose sample folders are committed under ``root``.

    ``samples`` are :meth:`ReleaseState.samples` rows, ``attempts`` :meth:`ReleaseState.attempts`
    rows, ``targets`` the per-level targets. Returns a small summary (counts, files written).
    """
    import time

    from cadforge.cad.vocabulary import OPERATIONS, feature_labels
    from cadforge.cad.training_ir import ir_vocabulary
    from cadforge.release.sample import library_versions

    started = time.perf_counter()
    root = Path(root)
    remove_stale_packaging_temps(root)
    rows = sorted(samples, key=lambda r: r["slot"])
    workers = workers if workers is not None else min(4, os.cpu_count() or 1)
    splits = assign_splits(spec, rows)
    split_of = {p: name for name, paths in splits.items() for p in paths}
    op_tokens, labels = list(OPERATIONS), feature_labels()
    catalog = template_catalog(spec)
    warnings: list[str] = []

    # one pass over the sample folders: parquet rows, completeness, coverage, duplicates
    modality = {m: Counter() for m in MODALITIES}
    incomplete: list[dict] = []
    problem_count = incomplete_count = 0
    op_use, label_use = Counter(), Counter()
    seen: dict[str, set[bytes]] = {k: set() for k in DUPLICATE_HASHES}
    dup_counts = dict.fromkeys(DUPLICATE_HASHES, 0)
    versions_seen: dict[str, dict] = {}
    writers = _SplitWriters(root / "parquet")
    try:
        for row, scan in zip(rows, _ordered_map(lambda r: scan_sample(root, r), rows, workers)):
            for m, state in scan["status"].items():
                modality[m][state] += 1
            if scan["problems"]:
                problem_count += len(scan["problems"])
                incomplete_count += 1
                if len(incomplete) < 50:
                    incomplete.append({"sample_id": row["sample_id"], "problems": scan["problems"][:5]})
            op_use.update(scan["operations"])
            label_use.update(scan["labels"])
            for key in DUPLICATE_HASHES:
                value = row["hashes"].get(key)
                if value is None:
                    continue
                digest = bytes.fromhex(value) if len(value) == 64 else value.encode()
                if digest in seen[key]:
                    dup_counts[key] += 1
                else:
                    seen[key].add(digest)
            if scan["versions"] is not None:
                versions_seen.setdefault(json.dumps(scan["versions"], sort_keys=True), scan["versions"])
            record = scan["record"]
            record["split"] = split_of[row["relpath"]]
            writers.add(record["split"], record)
        writers.close()
    except BaseException:
        writers.abort()
        raise
    distinct = {k: len(v) for k, v in seen.items()}
    del seen

    n = len(rows)
    if versions_seen:
        versions = next(iter(versions_seen.values()))
        if len(versions_seen) > 1:
            warnings.append(f"samples were made with {len(versions_seen)} different library version sets; "
                            "the manifest lists the first")
    else:
        versions = library_versions()
    per_level = Counter(r["level"] for r in rows)
    for lvl in sorted(targets):
        if per_level.get(lvl, 0) != targets[lvl]:
            warnings.append(f"L{lvl}: {per_level.get(lvl, 0)} accepted samples, target {targets[lvl]}")
    split_targets = split_counts(n, spec.splits)
    for name, target in zip(SPLITS, split_targets):
        if len(splits[name]) != target:
            warnings.append(f"split {name}: {len(splits[name])} samples, target {target} "
                            "(template-disjoint splits assign whole families)")
    for key, count in dup_counts.items():
        if count and key in ("signature", "solid", "program"):
            warnings.append(f"{count} exact duplicate(s) by {key} hash")
    for m, counter in modality.items():
        if counter.get("ok", 0) != n:
            warnings.append(f"modality {m}: {n - counter.get('ok', 0)} of {n} samples incomplete or mismatched")
    failed_exports = sum(a["outcome"] in FAILED_EXPORT_REASONS for a in attempts)
    if failed_exports:
        warnings.append(f"{failed_exports} attempt(s) failed at export (step_error/export_error)")

    manifest = {
        "schema_version": "1.0",
        "name": spec.name,
        "spec": spec.model_dump(mode="json"),
        "versions": versions,
        "template_catalog": catalog,
        "counts": {
            "samples": n,
            "targets": {f"L{lvl}": int(targets[lvl]) for lvl in sorted(targets)},
            "per_level": {f"L{lvl}": per_level.get(lvl, 0) for lvl in sorted(set(targets) | set(per_level))},
            "per_split": {name: len(splits[name]) for name in SPLITS},
            "split_targets": dict(zip(SPLITS, split_targets)),
            "per_template": dict(sorted(Counter(r["template"] for r in rows).items())),
            "per_category": dict(sorted(Counter(r["category"] for r in rows).items())),
        },
        "layout": {"sample_files": ["metadata.json", *SAMPLE_FILES], "splits": {s: f"splits/{s}.txt" for s in SPLITS},
                   "parquet": {s: f"parquet/{s}.parquet" for s in SPLITS}},
    }
    crash_point("package.parquet")
    with atomic_write(root / MANIFEST_FILE) as fh:
        # The sample list is written one compact object per line (greppable, diffable, streamed).
        head = dump_json(manifest).rstrip("\n")
        fh.write(head[:-1].rstrip() + ',\n  "samples": [')
        for i, r in enumerate(rows):
            entry = {"sample_id": r["sample_id"], "slot": r["slot"], "relpath": r["relpath"],
                     "split": split_of[r["relpath"]], "level": r["level"], "template": r["template"],
                     "category": r["category"], "hashes": {k: r["hashes"].get(k) for k in MANIFEST_HASHES}}
            fh.write(("\n    " if i == 0 else ",\n    ") + json.dumps(entry, ensure_ascii=False, separators=(", ", ": ")))
        fh.write("\n  ]\n}\n" if rows else "]\n}\n")
    crash_point("package.file")

    quality = {
        "schema_version": "1.0",
        "samples": n,
        "completeness": {m: {"complete": c.get("ok", 0), "missing": c.get("missing", 0),
                             "invalid": c.get("invalid", 0), "hash_mismatch": c.get("hash_mismatch", 0),
                             "share": _share(c.get("ok", 0), n), "files": list(MODALITIES[m])}
                         for m, c in modality.items()},
        "incomplete_samples": {"count": incomplete_count, "problems": problem_count, "examples": incomplete},
        "duplicates": {k: {"duplicates": dup_counts[k], "distinct": distinct[k]} for k in DUPLICATE_HASHES},
        "failed_exports": {"count": failed_exports,
                           "by_reason": {r: sum(a["outcome"] == r for a in attempts) for r in FAILED_EXPORT_REASONS}},
        "operation_coverage": {
            "tokens": {t: {"samples": op_use.get(t, 0), "share": _share(op_use.get(t, 0), n)} for t in op_tokens},
            "used": sum(1 for t in op_tokens if op_use.get(t)), "vocabulary": len(op_tokens),
            "never_used": [t for t in op_tokens if not op_use.get(t)],
            "unknown": sorted(t for t in op_use if t not in OPERATIONS),
        },
        "feature_label_coverage": {
            "labels": {lab: {"samples": label_use.get(lab, 0), "share": _share(label_use.get(lab, 0), n)}
                       for lab in labels},
            "used": sum(1 for lab in labels if label_use.get(lab)), "vocabulary": len(labels),
            "never_used": [lab for lab in labels if not label_use.get(lab)],
            "unknown": sorted(set(label_use) - set(labels)),
        },
        "warnings": warnings,
    }
    _write_quality(root, quality, replace_keys=set(quality))
    write_atomic(root / SCHEDULER_FILE, dump_json(scheduler_report(spec, rows, attempts, targets)))
    for name in SPLITS:
        write_atomic(root / "splits" / f"{name}.txt", "".join(f"{p}\n" for p in splits[name]))
    for name in RELEASE_SCHEMAS:
        text = resources.files("cadforge.schema").joinpath(f"{name}.schema.json").read_bytes()
        write_atomic(root / "schema" / f"{name}.schema.json", text)
    write_atomic(root / "vocab" / "op_tokens.txt", "".join(f"{t}\n" for t in op_tokens))
    write_atomic(root / "vocab" / "feature_labels.txt", "".join(f"{t}\n" for t in labels))
    write_atomic(root / "vocab" / "ir_tokens.txt", "".join(f"{t}\n" for t in ir_vocabulary()))

    from cadforge.release.croissant import croissant_metadata

    parquet_files = {s: {"path": f"parquet/{s}.parquet", "sha256": sha256_file(writers.paths[s]),
                         "bytes": writers.paths[s].stat().st_size, "rows": writers.rows[s]} for s in SPLITS}
    write_atomic(root / CROISSANT_FILE, dump_json(croissant_metadata(spec, manifest, parquet_files)))
    write_atomic(root / README_FILE, dataset_card(spec, manifest, quality, parquet_files))
    files = [MANIFEST_FILE, QUALITY_FILE, SCHEDULER_FILE, README_FILE, CROISSANT_FILE,
             *(f"splits/{s}.txt" for s in SPLITS), *(f"parquet/{s}.parquet" for s in SPLITS),
             *(f"schema/{s}.schema.json" for s in RELEASE_SCHEMAS),
             "vocab/op_tokens.txt", "vocab/feature_labels.txt", "vocab/ir_tokens.txt"]
    return {"samples": n, "splits": {s: len(splits[s]) for s in SPLITS},
            "row_groups": dict(writers.row_groups), "warnings": len(warnings), "problems": problem_count,
            "files": files, "seconds": round(time.perf_counter() - started, 3)}


# quality report merging -------------------------------------------------------------------------
@contextlib.contextmanager
def _report_lock(root: Path) -> Iterator[None]:
    lock_dir = root / ".cadforge"
    lock_dir.mkdir(parents=True, exist_ok=True)
    with open(lock_dir / "quality_report.lock", "a") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


def _write_quality(root: Path, values: dict, replace_keys: set[str]) -> None:
    """Merge ``values`` into quality_report.json under a lock: keys written by other code survive."""
    path = root / QUALITY_FILE
    with _report_lock(root):
        current: dict = {}
        with contextlib.suppress(FileNotFoundError, ValueError):
            loaded = _load_json(path)
            current = loaded if isinstance(loaded, dict) else {}
        for key in replace_keys:
            current.pop(key, None)
        current.update(values)
        write_atomic(path, json.dumps(current, indent=2, sort_keys=True, ensure_ascii=False, allow_nan=False) + "\n")


def update_quality_report(root: Path, key: str, value: Any) -> dict:
    """Set one top-level key of ``<root>/quality_report.json`` (atomic; other keys are kept).

    The report's keys are written sorted, so the file is the same whatever order keys were added
    in. Re-packaging replaces the packager's own keys and keeps keys added here. Returns the report.
    """
    if not isinstance(key, str) or not key:
        raise ValueError("the key must be a non-empty string")
    json.dumps(value, allow_nan=False)  # refuse what the report could not hold, before touching it
    root = Path(root)
    _write_quality(root, {key: value}, replace_keys={key})
    return _load_json(root / QUALITY_FILE)
