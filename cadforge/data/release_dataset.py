"""A map-style dataset over one split of a release folder or of its Hub-ready export.

:func:`open_release` returns a :class:`ReleaseDataset`: ``len(ds)`` samples, ``ds[i]`` a dict with the keys
below (numpy arrays, PIL images, ``str``, ``int``, ``bytes``), picklable, so ``torch.utils.data.DataLoader(ds,
batch_size=..., num_workers=..., collate_fn=collate_samples)`` takes it as is (torch's default collate works too
when no modality yields PIL images or ``bytes``; ``image_format="numpy"`` gives the views as one array).

Every item: ``sample_id`` (str), ``split`` (str), ``level`` (int), ``template`` (str), ``category`` (str); then by
modality:

* ``code``: ``program``, ``training_ir``, ``feature_tree`` (its JSON text), all ``str``;
* ``text``: ``caption``, ``short_caption``, ``summary``, ``description``, ``deterministic_caption`` (``str``),
  ``construction_steps`` (``list[str]``), ``llm_caption``, ``llm_description`` (first row of
  ``llm_descriptions``; ``str`` or None);
* ``pointcloud``: ``points``, ``normals`` (float32 ``(N, 3)``), ``face_ids`` (int32 ``(N,)``); with
  ``normalize_points=True`` the points are centred at the centre of their bounding box and scaled so the farthest
  lies on the unit sphere, and ``points_center`` (float32 ``(3,)``) and ``points_scale`` (float) are added:
  ``original = points * points_scale + points_center`` (normals are unchanged by this similarity);
* ``images``: the eight canonical views in :data:`cadforge.geometry.view_set.VIEW_NAMES` order, as a list of PIL
  images (``image_format="pil"``) or one uint8 array ``(8, H, W)`` (``"numpy"``);
* ``step``: ``model.step`` bytes; ``mesh``: ``mesh_glb`` (``model.glb`` bytes, None where the sample has none);
  ``brep``: the ``brep.json`` record (dict); ``metadata``: ``metadata.json`` (dict; release folders only).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any, Literal

import numpy as np

from cadforge.data.sources import FolderSource, ParquetSource, SampleRef
from cadforge.release.layout import MANIFEST_FILE, SPLITS

MODALITIES = ("code", "text", "pointcloud", "images", "step", "mesh", "brep", "metadata")
"""What a dataset may read (``metadata`` from release folders only)."""

DEFAULT_MODALITIES = ("code", "text", "pointcloud", "images")
SPLIT_ALIASES = {"val": "validation", "valid": "validation", "dev": "validation"}
"""Split names accepted besides :data:`cadforge.release.layout.SPLITS`."""

Item = dict[str, Any]
Source = FolderSource | ParquetSource


def resolve_split(split: str) -> str:
    """``validation`` for ``val``; a name of ``SPLITS`` as is; ``ValueError`` for anything else."""
    name = SPLIT_ALIASES.get(split, split)
    if name not in SPLITS:
        raise ValueError(f"unknown split {split!r} (expected one of {', '.join(SPLITS)}; 'val' means validation)")
    return name


def _modalities(modalities: Iterable[str], source: Source) -> tuple[str, ...]:
    if isinstance(modalities, str):
        modalities = (modalities,)
    chosen = tuple(dict.fromkeys(modalities))
    unknown = [m for m in chosen if m not in MODALITIES]
    if unknown:
        raise ValueError(f"unknown modality {', '.join(map(repr, unknown))} (expected some of {', '.join(MODALITIES)})")
    if isinstance(source, ParquetSource):
        missing = [m for m in chosen if m not in source.modalities]
        if missing:
            raise ValueError(f"modality {', '.join(map(repr, missing))} is not in a Hub-ready export "
                             f"(it is read from release folders only)")
    return chosen


def _levels(levels: Iterable[int | str] | int | str | None) -> frozenset[int] | None:
    if levels is None:
        return None
    if isinstance(levels, (int, str)):
        levels = (levels,)
    out = set()
    for level in levels:
        text = str(level).upper().removeprefix("L")
        if not text.isdigit() or not 1 <= int(text) <= 4:
            raise ValueError(f"unknown level {level!r} (expected 1-4 or 'L1'-'L4')")
        out.add(int(text))
    return frozenset(out)


def _open_source(path: Path) -> Source:
    if not path.exists():
        raise FileNotFoundError(f"{path}: no such release or export folder")
    if not path.is_dir():
        raise ValueError(f"{path}: not a folder (expected a release folder or a Hub-ready export)")
    if (path / MANIFEST_FILE).is_file():
        return FolderSource(path)
    if (path / "data").is_dir():
        return ParquetSource(path)
    raise ValueError(f"{path}: neither a release folder (no {MANIFEST_FILE}) nor a Hub-ready export (no data/)")


def _normalize(points: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """Points centred at their bounding-box centre and scaled into the unit sphere; the centre and scale."""
    center = ((points.min(axis=0) + points.max(axis=0)) / 2).astype(np.float32)
    shifted = points - center
    scale = float(np.linalg.norm(shifted, axis=1).max()) if len(points) else 1.0
    scale = scale if scale > 0 else 1.0
    return (shifted / np.float32(scale)).astype(np.float32), center, scale


class ReleaseDataset:
    """One split of a release or export, filtered, as a map-style dataset (see the module docstring)."""

    def __init__(self, source: Source, split: str, refs: Sequence[SampleRef], modalities: tuple[str, ...], *,
                 normalize_points: bool = False, image_format: Literal["pil", "numpy"] = "pil") -> None:
        self.source, self.split, self.refs = source, split, list(refs)
        self.modalities, self.normalize_points, self.image_format = modalities, normalize_points, image_format

    def __len__(self) -> int:
        return len(self.refs)

    @property
    def sample_ids(self) -> list[str]:
        return [r.sample_id for r in self.refs]

    def __getitem__(self, index: int) -> Item:
        if not isinstance(index, (int, np.integer)):
            raise TypeError(f"index must be an int, got {type(index).__name__}")
        if not -len(self.refs) <= index < len(self.refs):
            raise IndexError(f"index {index} out of range for {len(self.refs)} samples")
        ref = self.refs[int(index)]
        item: Item = {"sample_id": ref.sample_id, "split": self.split, "level": ref.level,
                      "template": ref.template, "category": ref.category}
        item.update(self.source.fetch(ref, self.modalities))
        if self.normalize_points and "points" in item:
            item["points"], item["points_center"], item["points_scale"] = _normalize(item["points"])
        if self.image_format == "numpy" and "images" in item:
            item["images"] = np.stack([np.asarray(image) for image in item["images"]])
        return item

    def __repr__(self) -> str:
        return (f"ReleaseDataset({self.source.root}, split={self.split!r}, samples={len(self)}, "
                f"modalities={self.modalities})")


def open_release(path_or_export: str | Path, split: str = "train", *,
                 modalities: Iterable[str] = DEFAULT_MODALITIES, levels: Iterable[int | str] | int | str | None = None,
                 templates: Iterable[str] | str | None = None, normalize_points: bool = False,
                 image_format: Literal["pil", "numpy"] = "pil") -> ReleaseDataset:
    """Open one split of a release folder or of a ``cadforge export --to hf`` folder as a map-style dataset.

    ``split``: ``train``, ``validation`` (or ``val``) or ``test``. ``levels`` (1-4 or ``"L3"``) and
    ``templates`` (family names) keep only the matching samples. Raises ``FileNotFoundError`` for a missing
    folder or split file and ``ValueError`` for an unknown split, modality or level, a folder that is neither a
    release nor an export, or a filter that leaves no sample.
    """
    path = Path(path_or_export)
    name = resolve_split(split)
    if image_format not in ("pil", "numpy"):
        raise ValueError(f"unknown image_format {image_format!r} (expected 'pil' or 'numpy')")
    source = _open_source(path)
    chosen = _modalities(modalities, source)
    wanted_levels = _levels(levels)
    wanted_templates = frozenset((templates,) if isinstance(templates, str) else templates) \
        if templates is not None else None
    refs = source.index(name)
    kept = [r for r in refs if (wanted_levels is None or r.level in wanted_levels)
            and (wanted_templates is None or r.template in wanted_templates)]
    if not kept:
        present = sorted({f"L{r.level}/{r.template}" for r in refs})
        raise ValueError(f"{path}: no sample of split {name!r} matches levels={sorted(wanted_levels or [])} "
                         f"templates={sorted(wanted_templates or [])} ({len(refs)} samples in the split: "
                         f"{', '.join(present[:12]) or 'none'}{' ...' if len(present) > 12 else ''})")
    return ReleaseDataset(source, name, kept, chosen, normalize_points=normalize_points, image_format=image_format)


def collate_samples(batch: Sequence[Item]) -> dict[str, Any]:
    """Collate items into a batch without torch: equal-shape arrays stacked, ints as an int64 array, the rest
    (str, PIL images, bytes, dicts, ragged arrays) as lists. Usable as a ``DataLoader`` ``collate_fn``."""
    if not batch:
        raise ValueError("collate_samples: empty batch")
    out: dict[str, Any] = {}
    for key in batch[0]:
        values = [item[key] for item in batch]
        if all(isinstance(v, np.ndarray) for v in values) and len({v.shape for v in values}) == 1:
            out[key] = np.stack(values)
        elif all(isinstance(v, (int, np.integer)) and not isinstance(v, bool) for v in values):
            out[key] = np.asarray(values, dtype=np.int64)
        elif all(isinstance(v, float) for v in values):
            out[key] = np.asarray(values, dtype=np.float64)
        else:
            out[key] = values
    return out
