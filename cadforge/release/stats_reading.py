"""Reading a packaged release for its statistics: the manifest, streamed, and each sample's figures.

:func:`read_manifest` gives the manifest without its sample list and an iterator over the
entries; :func:`read_samples` reads, for each entry and in manifest order, only the numbers and
names the statistics need (:class:`SampleFigures`), with a small thread pool.
"""

from __future__ import annotations

import json
from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, replace
from typing import Any

from cadforge.errors import ManifestError
from cadforge.release.layout import MANIFEST_FILE
from cadforge.release.storage import ReleasePath, release_path

_SAMPLES_LINE = '"samples": ['

INT_MEASURES = ("program_lines", "tree_nodes", "features", "depth", "dependency_edges", "parameters",
                "ir_tokens", "faces", "edges", "vertices")
"""Integer measures of ``metadata.json``'s ``counts``."""

READ_THREADS = 4
READ_CHUNK = 256


def read_manifest(root: ReleasePath) -> tuple[dict[str, Any], Iterator[dict[str, Any]]]:
    """The manifest without its sample list, and an iterator over the sample entries.

    The packager writes the sample list one compact JSON object per line after a
    ``"samples": [`` line, so it is streamed line by line; a manifest in any other JSON layout is
    loaded whole instead.
    """
    path = release_path(root) / MANIFEST_FILE
    if not path.is_file():
        raise ManifestError(f"{root} holds no {MANIFEST_FILE}")
    header = _streamed_header(path)
    if header is not None:
        return header, _stream_samples(path)
    try:
        whole = json.loads(path.read_text(encoding="utf-8"))
    except ValueError as exc:
        raise ManifestError(f"{path} is not valid JSON: {exc}") from None
    if not isinstance(whole, dict):
        raise ManifestError(f"{path} is not a JSON object")
    samples = whole.pop("samples", []) or []
    return whole, iter(samples)


def _streamed_header(path: ReleasePath) -> dict[str, Any] | None:
    """The manifest's keys before its ``"samples": [`` line, or None when it is not laid out so."""
    head: list[str] = []
    with path.open("r", encoding="utf-8") as fh:
        for line in fh:
            if line.strip() == _SAMPLES_LINE:
                break
            head.append(line)
        else:
            return None
    if not head:
        return None
    text = "".join(head).rstrip()
    try:
        header = json.loads(text.rstrip(",") + "\n}")
    except ValueError:
        return None
    return header if isinstance(header, dict) else None


def _stream_samples(path: ReleasePath) -> Iterator[dict[str, Any]]:
    with path.open("r", encoding="utf-8") as fh:
        for line in fh:
            if line.strip() == _SAMPLES_LINE:
                break
        for line in fh:
            item = line.strip().rstrip(",")
            if not item or item in ("]", "}", "]}"):
                continue
            if item.startswith("{"):
                yield json.loads(item)


@dataclass(frozen=True)
class SampleFigures:
    """What the statistics read of one sample: its entry, metadata figures and feature labels.

    ``error`` names what could not be read; without ``metadata.json`` figures (``level`` None) the
    sample is unreadable, without ``feature_tree.json`` only ``labels`` is None.
    """

    entry: dict[str, Any]
    level: int | None = None
    template: str | None = None
    counts: dict[str, int] | None = None
    aspect: float = 0.0
    ops: tuple[str, ...] = ()
    op_counts: tuple[tuple[str, int], ...] = ()
    coverage: float | None = None
    labels: tuple[str, ...] | None = None
    error: str | None = None

    @property
    def readable(self) -> bool:
        return self.level is not None


def read_sample(root: ReleasePath, entry: dict[str, Any]) -> SampleFigures:
    """Only the numbers and names the statistics need, from one sample folder."""
    folder = root / entry["relpath"]
    try:
        meta = json.loads((folder / "metadata.json").read_text(encoding="utf-8"))
        counts = meta["counts"]
        figures = SampleFigures(
            entry=entry,
            level=int(meta.get("level", entry.get("level"))),
            template=meta.get("template") or meta.get("template_family") or entry.get("template"),
            counts={k: int(counts[k]) for k in INT_MEASURES},
            aspect=float(meta["bbox"]["aspect_ratio"]),
            ops=tuple(sorted(set(meta.get("operations") or []))),
            op_counts=tuple(sorted((str(k), int(v)) for k, v in (meta.get("op_counts") or {}).items())),
            coverage=float(meta["parametric_coverage"]["ratio"]) if "parametric_coverage" in meta else None,
        )
    except (OSError, ValueError, KeyError, TypeError) as exc:
        return SampleFigures(entry=entry, error=f"metadata.json: {type(exc).__name__}: {exc}")
    try:
        tree = json.loads((folder / "feature_tree.json").read_text(encoding="utf-8"))
        labels = tuple(node["label"] for node in tree["features"])
    except (OSError, ValueError, KeyError, TypeError) as exc:
        return replace(figures, error=f"feature_tree.json: {type(exc).__name__}: {exc}")
    return replace(figures, labels=labels)


def _chunks(items: Iterator[dict[str, Any]], size: int) -> Iterator[list[dict[str, Any]]]:
    chunk: list[dict[str, Any]] = []
    for item in items:
        chunk.append(item)
        if len(chunk) >= size:
            yield chunk
            chunk = []
    if chunk:
        yield chunk


def read_samples(root: ReleasePath, entries: Iterator[dict[str, Any]], threads: int = READ_THREADS) -> Iterator[SampleFigures]:
    """Read sample folders with a small thread pool, in manifest order, a chunk at a time."""
    if threads <= 1:
        for entry in entries:
            yield read_sample(root, entry)
        return
    with ThreadPoolExecutor(max_workers=threads) as pool:
        for chunk in _chunks(entries, READ_CHUNK):
            yield from pool.map(lambda e: read_sample(root, e), chunk)
