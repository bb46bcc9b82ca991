"""Re-read a packaged release and check it end to end (``cadforge verify``).

:func:`verify_release` trusts nothing but the bytes on disk. It checks that

* the manifest, reports, schemas, vocabularies, splits, Parquet files, card and Croissant file
  exist, and the JSON files validate against the release's own ``schema/`` copies;
* every sample of the manifest has its folder, a ``metadata.json`` that validates and agrees with
  the manifest (ids, level, template, hashes, its own sha256), and every file of its ``files``
  list with the listed size and sha256; the feature tree, B-Rep records and text files parse
  and validate;
* no partial folder is left: no folder under ``shard_*`` that the manifest does not list, no
  unlisted file in a sample folder, nothing in ``.staging``, no packager temporary file;
* the splits are disjoint, cover the manifest exactly and agree with each sample's split, and no
  split with a non-zero share in the spec is empty; the Parquet row counts and ids match the splits;
* no construction signature repeats; the per-level counts match the manifest's targets.

The result is ``{"ok", "samples", "problems" (the first 50), "problem_count", "checks"}`` where
``checks`` counts what was checked (files hashed, documents validated, ...).

The release may be a local folder or an fsspec URL (``s3://bucket/prefix``): every read goes through path
methods and :mod:`cadforge.release.storage`'s helpers, and a sample folder is listed once (one request on a
bucket) for both its files' presence and the unlisted-file check.
"""

from __future__ import annotations

import json
import os
import re
import zipfile
from collections import Counter
from collections.abc import Iterator
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor
from functools import lru_cache
from importlib import resources
from pathlib import Path
from typing import Any

from cadforge.release.layout import (
    CONTENT_HASH_FILES,
    CROISSANT_FILE,
    MANIFEST_FILE,
    QUALITY_FILE,
    README_FILE,
    SAMPLE_FILES,
    SCHEDULER_FILE,
    SPLITS,
    STAGING_DIR,
    split_list_path,
    split_table_path,
)
from cadforge.release.package_files import RELEASE_SCHEMAS
from cadforge.release.storage import ReleasePath, file_digest, list_files, read_json, release_path

MAX_PROBLEMS = 50
HASH_KEYS = ("program", "tree", "ir", "step", "mesh", "pointcloud", "signature", "solid")
PARALLEL_MIN_SAMPLES = 256
_SHARD_RE = re.compile(r"^shard_\d{4}$")
_TMP_RE = re.compile(r"^\..+\.tmp-\d+(?:-\d+-\d+)?$")  # cadforge.fsio.temp_name


class _Report:
    def __init__(self) -> None:
        self.problems: list[str] = []
        self.count = 0
        self.checks: Counter[str] = Counter()

    def problem(self, message: str) -> None:
        self.count += 1
        if len(self.problems) < MAX_PROBLEMS:
            self.problems.append(message)

    def merge(self, problems: list[str], checks: dict[str, int]) -> None:
        for p in problems:
            self.problem(p)
        self.checks.update(checks)


@lru_cache(maxsize=4)
def _validators(schema_dir: str) -> dict[str, Any]:
    """Draft 2020-12 validators of the release's schemas (the packaged copy where one is missing)."""
    import jsonschema

    out = {}
    for name in ("feature_tree", "brep", "metadata", "dataset_manifest", "quality_report", "scheduler_report"):
        path = release_path(schema_dir) / f"{name}.schema.json"
        try:
            schema = read_json(path)
        except (OSError, ValueError):
            schema = json.loads(resources.files("cadforge.schema").joinpath(f"{name}.schema.json").read_text())
        out[name] = jsonschema.Draft202012Validator(_inline_refs(schema))
    return out


def _inline_refs(schema: dict[str, Any]) -> dict[str, Any]:
    """The schema with every bare, non-recursive ``{"$ref": "#/$defs/x"}`` replaced by its target.

    Equivalent under draft 2020-12 (a ``$ref`` without siblings is its target) and about twice as
    fast to validate with, since no reference is resolved per instance node.
    """
    defs = schema.get("$defs", {})
    prefix = "#/$defs/"

    def walk(node: Any, stack: frozenset[str]) -> Any:
        if isinstance(node, dict):
            ref = node.get("$ref")
            if len(node) == 1 and isinstance(ref, str) and ref.startswith(prefix):
                name = ref[len(prefix):]
                if name in defs and name not in stack:
                    return walk(defs[name], stack | {name})
                return node
            return {k: (v if k == "$defs" else walk(v, stack)) for k, v in node.items()}
        if isinstance(node, list):
            return [walk(x, stack) for x in node]
        return node

    inlined: dict[str, Any] = walk(schema, frozenset())
    return inlined


def _schema_error(validator: Any, doc: Any) -> str | None:
    import jsonschema

    if validator.is_valid(doc):
        return None
    best = jsonschema.exceptions.best_match(validator.iter_errors(doc))
    if best is None:
        return None
    where = "$" + "".join(f"[{p}]" if isinstance(p, int) else f".{p}" for p in best.absolute_path)
    return f"{where}: {best.message[:200]}"


# one sample ---------------------------------------------------------------------------------
def check_sample(root: str, entry: dict[str, Any]) -> tuple[list[str], dict[str, int], str | None]:
    """Problems, check counts and the metadata's signature of one manifest entry."""
    problems: list[str] = []
    checks: Counter[str] = Counter()
    sid = entry.get("sample_id", "?")
    base = release_path(root)
    folder = base / entry.get("relpath", "")
    validators = _validators(str(base / "schema"))
    checks["samples"] += 1
    present = list_files(folder)
    if not present and not folder.is_dir():
        return [f"{sid}: sample folder {entry.get('relpath')} is missing"], dict(checks), None
    meta_path = folder / "metadata.json"
    try:
        meta = read_json(meta_path)
    except FileNotFoundError:
        return [f"{sid}: metadata.json is missing"], dict(checks), None
    except (OSError, ValueError) as exc:
        return [f"{sid}: metadata.json does not parse: {exc}"], dict(checks), None
    error = _schema_error(validators["metadata"], meta)
    checks["documents_validated"] += 1
    if error:
        return [f"{sid}: metadata.json violates its schema at {error}"], dict(checks), None
    for key in ("sample_id", "relpath", "level", "template", "category"):
        if meta.get(key) != entry.get(key):
            problems.append(f"{sid}: metadata {key} {meta.get(key)!r} differs from the manifest's {entry.get(key)!r}")
    for key in HASH_KEYS:
        if meta["hashes"].get(key) != (entry.get("hashes") or {}).get(key):
            problems.append(f"{sid}: metadata hash {key!r} differs from the manifest")
    listed: dict[str, dict[str, Any]] = {}
    for f in meta["files"]:
        if f["path"] in listed:
            problems.append(f"{sid}: {f['path']} is listed twice in metadata.json")
        listed[f["path"]] = f
    for rel in SAMPLE_FILES:
        if rel not in listed:
            problems.append(f"{sid}: metadata.json does not list {rel}")
    for rel, f in listed.items():
        path = folder / rel
        if rel not in present:
            problems.append(f"{sid}: {rel} is missing")
            continue
        digest, size = file_digest(path)
        checks["files_hashed"] += 1
        checks["bytes_hashed"] += size
        if size != f["bytes"]:
            problems.append(f"{sid}: {rel} has {size} bytes, metadata.json says {f['bytes']}")
        if digest != f["sha256"]:
            problems.append(f"{sid}: {rel} sha256 mismatch")
    for key, rel in CONTENT_HASH_FILES.items():
        if rel in listed and listed[rel]["sha256"] != (entry.get("hashes") or {}).get(key):
            problems.append(f"{sid}: the manifest's {key} hash is not the sha256 of {rel}")
    known = set(listed) | {"metadata.json"}
    for rel in sorted(present, key=lambda r: (r.split("/")[:-1], r)):  # os.walk's order, folders sorted
        if rel not in known:
            problems.append(f"{sid}: unlisted file {rel} (a partial write?)")
    problems += _check_documents(folder, sid, listed, set(present), validators, checks)
    return problems, dict(checks), meta["hashes"].get("signature")


def _check_documents(folder: ReleasePath, sid: str, listed: dict[str, dict[str, Any]], present: set[str],
                     validators: dict[str, Any], checks: Counter[str]) -> list[str]:
    """The files of the folder (``present``) that hold documents: parsed and validated."""
    problems: list[str] = []
    for rel, schema in (("feature_tree.json", "feature_tree"), ("brep.json", "brep")):
        if rel not in listed or rel not in present:
            continue
        try:
            doc = read_json(folder / rel)
        except (OSError, ValueError) as exc:
            problems.append(f"{sid}: {rel} does not parse: {exc}")
            continue
        checks["documents_validated"] += 1
        error = _schema_error(validators[schema], doc)
        if error:
            problems.append(f"{sid}: {rel} violates its schema at {error}")
        elif schema == "brep":
            for key in ("faces", "edges", "vertices"):
                if doc["counts"][key] != len(doc[key]):
                    problems.append(f"{sid}: brep.json counts.{key} != len({key})")
    text = folder / "text" / "descriptions.json"
    if "text/descriptions.json" in present:
        try:
            if not isinstance(read_json(text), dict):
                problems.append(f"{sid}: text/descriptions.json is not an object")
            checks["documents_parsed"] += 1
        except (OSError, ValueError) as exc:
            problems.append(f"{sid}: text/descriptions.json does not parse: {exc}")
    llm = folder / "text" / "llm_descriptions.jsonl"
    if "text/llm_descriptions.jsonl" in present:
        try:
            with llm.open("r", encoding="utf-8") as fh:
                for n, line in enumerate(fh, start=1):
                    if line.strip() and not isinstance(json.loads(line), dict):
                        raise ValueError(f"line {n} is not an object")
            checks["documents_parsed"] += 1
        except (OSError, ValueError) as exc:
            problems.append(f"{sid}: text/llm_descriptions.jsonl does not parse: {exc}")
    cloud = folder / "point_cloud.npz"
    if "point_cloud.npz" in present:
        try:
            with cloud.open("rb") as raw, zipfile.ZipFile(raw) as zf:
                if "points.npy" not in zf.namelist():
                    problems.append(f"{sid}: point_cloud.npz has no 'points' array")
            checks["documents_parsed"] += 1
        except (OSError, zipfile.BadZipFile) as exc:
            problems.append(f"{sid}: point_cloud.npz is not a valid npz: {exc}")
    return problems


# the release --------------------------------------------------------------------------------
def _map_samples(root: ReleasePath, entries: list[dict[str, Any]],
                 workers: int) -> Iterator[tuple[list[str], dict[str, int], str | None]]:
    if not isinstance(root, Path) and workers > 1:  # a bucket: requests overlap on threads (no fork of s3fs)
        with ThreadPoolExecutor(max_workers=workers) as threads:
            yield from threads.map(lambda e: check_sample(str(root), e), entries)
        return
    if workers <= 1 or len(entries) < PARALLEL_MIN_SAMPLES:
        for e in entries:
            yield check_sample(str(root), e)
        return
    import multiprocessing

    _validators(str(root / "schema"))  # built once here, inherited by the forked workers
    with ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("fork")) as pool:
        yield from pool.map(check_sample, [str(root)] * len(entries), entries, chunksize=32)


def verify_release(root: Path | str | ReleasePath, workers: int | None = None) -> dict[str, Any]:
    """Check a packaged release (a folder or a URL); ``{"ok": bool, "samples": n, "problems": [...], "checks": {...}}``."""
    root = release_path(root)
    rep = _Report()
    _validators.cache_clear()  # the schema folder may have changed since an earlier call
    validators = _validators(str(root / "schema"))
    manifest = _read_manifest(root, validators, rep)
    if manifest is None:
        return _result(rep, 0)
    entries: list[dict[str, Any]] = manifest["samples"]
    _check_release_files(root, validators, rep)
    signatures = _check_manifest(manifest, entries, rep)
    _check_samples(root, entries, workers, signatures, rep)
    _check_folders(root, {e["relpath"] for e in entries}, rep)
    split_sets = _check_splits(root, entries, rep)
    _check_split_shares(manifest["spec"].get("splits"), split_sets, rep)
    _check_parquet(root, split_sets, rep)
    _check_croissant(root / CROISSANT_FILE, rep)
    return _result(rep, len(entries))


def _read_manifest(root: ReleasePath, validators: dict[str, Any], rep: _Report) -> dict[str, Any] | None:
    """The dataset manifest, or None (with the problem recorded) when it is unreadable or invalid."""
    try:
        manifest: dict[str, Any] = read_json(root / MANIFEST_FILE)
    except (OSError, ValueError) as exc:
        rep.problem(f"{MANIFEST_FILE}: cannot be read: {exc}")
        return None
    error = _schema_error(validators["dataset_manifest"], manifest)
    rep.checks["documents_validated"] += 1
    if error:
        rep.problem(f"{MANIFEST_FILE} violates its schema at {error}")
        return None
    return manifest


def _check_release_files(root: ReleasePath, validators: dict[str, Any], rep: _Report) -> None:
    """The schema copies, the quality and scheduler reports, the vocabularies and the README."""
    for name in RELEASE_SCHEMAS:
        path = root / "schema" / f"{name}.schema.json"
        try:
            read_json(path)
            rep.checks["schemas"] += 1
        except (OSError, ValueError):
            rep.problem(f"schema/{name}.schema.json is missing or does not parse")
    for name, schema in ((QUALITY_FILE, "quality_report"), (SCHEDULER_FILE, "scheduler_report")):
        try:
            error = _schema_error(validators[schema], read_json(root / name))
            rep.checks["documents_validated"] += 1
            if error:
                rep.problem(f"{name} violates its schema at {error}")
        except (OSError, ValueError) as exc:
            rep.problem(f"{name}: cannot be read: {exc}")
    for rel in ("vocab/op_tokens.txt", "vocab/feature_labels.txt", "vocab/ir_tokens.txt", README_FILE):
        path = root / rel
        if not path.is_file() or path.stat().st_size == 0:
            rep.problem(f"{rel} is missing or empty")


def _check_manifest(manifest: dict[str, Any], entries: list[dict[str, Any]], rep: _Report) -> Counter[str]:
    """Manifest-internal consistency: unique ids, folders and signatures, counts that match the targets.

    Returns the manifest's construction signatures, counted.
    """
    ids = Counter(e["sample_id"] for e in entries)
    relpaths = Counter(e["relpath"] for e in entries)
    for what, counter in (("sample_id", ids), ("relpath", relpaths)):
        for value, k in sorted(counter.items()):
            if k > 1:
                rep.problem(f"manifest: {what} {value} appears {k} times")
    signatures: Counter[str] = Counter(e["hashes"]["signature"] for e in entries)
    for sig, k in sorted(signatures.items()):
        if k > 1:
            holders = [e["sample_id"] for e in entries if e["hashes"]["signature"] == sig]
            rep.problem(f"duplicate construction signature {sig[:12]}... in {', '.join(holders[:5])}")
    rep.checks["signatures"] += len(signatures)
    n, counts = len(entries), manifest["counts"]
    per_level = Counter(f"L{e['level']}" for e in entries)
    for lvl in sorted(set(counts["targets"]) | set(per_level)):
        if per_level.get(lvl, 0) != counts["targets"].get(lvl, 0):
            rep.problem(f"{lvl}: {per_level.get(lvl, 0)} samples, the manifest's target is {counts['targets'].get(lvl, 0)}")
        if per_level.get(lvl, 0) != counts["per_level"].get(lvl, 0):
            rep.problem(f"{lvl}: {per_level.get(lvl, 0)} samples, the manifest's counts say {counts['per_level'].get(lvl, 0)}")
    if counts["samples"] != n:
        rep.problem(f"manifest counts.samples {counts['samples']} != {n} listed samples")
    if manifest["spec"].get("samples") != n:
        rep.problem(f"the spec asks for {manifest['spec'].get('samples')} samples, the manifest lists {n}")
    return signatures


def _check_samples(root: ReleasePath, entries: list[dict[str, Any]], workers: int | None, signatures: Counter[str],
                   rep: _Report) -> None:
    """Every sample, in manifest order; then signatures repeated in metadata.json but not in the manifest."""
    workers = workers if workers is not None else min(8, os.cpu_count() or 1)
    meta_signatures: Counter[str] = Counter()
    for problems, checks, signature in _map_samples(root, entries, workers):
        rep.merge(problems, checks)
        if signature is not None:
            meta_signatures[signature] += 1
    for sig, k in sorted(meta_signatures.items()):
        if k > 1 and signatures.get(sig, 0) <= 1:
            rep.problem(f"duplicate construction signature {sig[:12]}... in {k} metadata.json files")


def _result(rep: _Report, n: int) -> dict[str, Any]:
    return {"ok": rep.count == 0, "samples": n, "problems": rep.problems, "problem_count": rep.count,
            "checks": dict(sorted(rep.checks.items()))}


def _check_folders(root: ReleasePath, listed: set[str], rep: _Report) -> None:
    staging = root / STAGING_DIR
    if staging.is_dir():
        leftovers = sorted(p.name for p in staging.iterdir())
        if leftovers:
            rep.problem(f"{STAGING_DIR} holds {len(leftovers)} leftover entr{'y' if len(leftovers) == 1 else 'ies'} "
                        f"({', '.join(leftovers[:3])})")
    shards: list[ReleasePath] = sorted(root.iterdir(), key=lambda p: p.name)
    for shard in shards:
        if not shard.name.startswith("shard_"):
            continue
        if not shard.is_dir() or not _SHARD_RE.match(shard.name):
            rep.problem(f"{shard.name}: not a shard folder")
            continue
        rep.checks["shards"] += 1
        children: list[ReleasePath] = sorted(shard.iterdir(), key=lambda p: p.name)
        for child in children:
            rel = f"{shard.name}/{child.name}"
            if not child.is_dir():
                rep.problem(f"{rel}: stray file in a shard folder")
            elif rel not in listed:
                if isinstance(root, Path) or list_files(child):  # a bucket's empty prefix holds nothing
                    rep.problem(f"{rel}: folder not in the manifest (a partial or unrecorded sample)")
            else:
                rep.checks["sample_folders"] += 1
    for sub in ("", "splits", "parquet", "schema", "vocab"):
        folder = root / sub if sub else root
        if folder.is_dir():
            for name in sorted(p.name for p in folder.iterdir()):
                if _TMP_RE.match(name):
                    rep.problem(f"{sub + '/' if sub else ''}{name}: leftover temporary file")


def _check_splits(root: ReleasePath, entries: list[dict[str, Any]], rep: _Report) -> dict[str, set[str]]:
    sets: dict[str, set[str]] = {}
    for split in SPLITS:
        rel = split_list_path(split)
        try:
            lines = [line for line in (root / rel).read_text(encoding="utf-8").splitlines() if line]
        except OSError:
            rep.problem(f"{rel} is missing")
            lines = []
        dup = [p for p, k in Counter(lines).items() if k > 1]
        if dup:
            rep.problem(f"{rel} lists {len(dup)} path(s) twice ({dup[0]})")
        sets[split] = set(lines)
        rep.checks["split_entries"] += len(lines)
    for i, a in enumerate(SPLITS):
        for b in SPLITS[i + 1:]:
            both = sets[a] & sets[b]
            if both:
                rep.problem(f"splits {a} and {b} overlap in {len(both)} sample(s) ({sorted(both)[0]})")
    union = set().union(*sets.values())
    listed = {e["relpath"] for e in entries}
    if union - listed:
        rep.problem(f"the splits list {len(union - listed)} folder(s) not in the manifest ({sorted(union - listed)[0]})")
    if listed - union:
        rep.problem(f"{len(listed - union)} manifest sample(s) are in no split ({sorted(listed - union)[0]})")
    wrong = [e["sample_id"] for e in entries if e["relpath"] not in sets.get(e["split"], set())]
    if wrong:
        rep.problem(f"{len(wrong)} sample(s) are not in the split file the manifest names ({wrong[0]})")
    return sets


def _check_split_shares(shares: Any, split_sets: dict[str, set[str]], rep: _Report) -> None:
    """A split with a non-zero share that holds no sample is a problem (``load_dataset(..., split=...)`` fails on it)."""
    if not isinstance(shares, list) or len(shares) != len(SPLITS):
        return  # the manifest schema reports a malformed spec
    for split, share in zip(SPLITS, shares, strict=True):
        if isinstance(share, (int, float)) and share > 0 and not split_sets.get(split):
            rep.problem(f"the {split} split is empty although the spec gives it {share:g}% "
                        f"({split_list_path(split)} lists no sample)")


def _check_parquet(root: ReleasePath, split_sets: dict[str, set[str]], rep: _Report) -> None:
    import pyarrow.parquet as pq

    from cadforge.release.parquet_tables import parquet_schema

    expected = parquet_schema().names
    for split in SPLITS:
        rel, listing = split_table_path(split), split_list_path(split)
        try:
            pf = pq.ParquetFile(root / rel if isinstance(root, Path) else (root / rel).open("rb"))
        except Exception as exc:  # noqa: BLE001 - any unreadable file is a problem to report
            rep.problem(f"{rel} cannot be read: {exc}")
            continue
        missing = [c for c in expected if c not in pf.schema_arrow.names]
        if missing:
            rep.problem(f"{rel} lacks column(s) {', '.join(missing[:5])}")
        rows = pf.metadata.num_rows
        rep.checks["parquet_rows"] += rows
        if rows != len(split_sets[split]):
            rep.problem(f"{rel} has {rows} rows, {listing} lists {len(split_sets[split])}")
        if "relpath" in pf.schema_arrow.names and "split" in pf.schema_arrow.names:
            table = pf.read(columns=["relpath", "split"])
            paths = table.column("relpath").to_pylist()
            if set(paths) != split_sets[split] or len(paths) != len(set(paths)):
                rep.problem(f"{rel} rows are not the samples of {listing}")
            if any(s != split for s in table.column("split").to_pylist()):
                rep.problem(f"{rel} has rows of another split (its split column must be {split!r})")


def _check_croissant(path: ReleasePath, rep: _Report) -> None:
    from cadforge.release.croissant import check_croissant_structure

    try:
        doc = read_json(path)
    except (OSError, ValueError) as exc:
        rep.problem(f"croissant.json cannot be read: {exc}")
        return
    for p in check_croissant_structure(doc):
        rep.problem(f"croissant.json: {p}")
    for item in doc.get("distribution", []):
        if item.get("@type") == "cr:FileObject" and item.get("contentUrl"):
            target = path.parent / item["contentUrl"]
            if not target.is_file():
                rep.problem(f"croissant.json: {item['contentUrl']} is missing")
            elif file_digest(target)[0] != item.get("sha256"):
                rep.problem(f"croissant.json: sha256 of {item['contentUrl']} differs")
            else:
                rep.checks["croissant_files"] += 1
    rep.checks["documents_validated"] += 1
