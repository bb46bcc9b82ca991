"""Where :func:`cadforge.data.open_release` reads samples from: a release folder or a Hub-ready export.

Both sources index one split as a list of :class:`SampleRef` (sample id, level, template, category and where
the sample lives) and read one sample's raw fields for the chosen modalities with ``fetch``. The item keys are
the same for both (:data:`cadforge.data.release_dataset.ITEM_KEYS`), so a model trains on either unchanged.

* :class:`FolderSource`: ``splits/<split>.txt`` (through :func:`cadforge.release.layout.split_list_path`) gives
  the order, ``dataset_manifest.json`` the level / template / category; a sample's files are read on demand.
* :class:`ParquetSource`: ``data/*/<split>-*.parquet`` (``cadforge export --to hf``) read with pyarrow. Only
  the key columns are read to index; a sample is read from its row group (the row groups last read are kept
  per process, so sequential reading decodes each row group once).

Sources hold paths and plain values only (their caches are dropped when pickled), so a dataset built on them
crosses into ``DataLoader`` worker processes (fork or spawn).
"""

from __future__ import annotations

import io
import json
from collections import OrderedDict
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from cadforge.geometry.view_set import VIEW_NAMES
from cadforge.release.layout import MANIFEST_FILE, split_list_path

if TYPE_CHECKING:
    import pyarrow as pa
    import pyarrow.parquet as pq
    from PIL import Image

Raw = dict[str, Any]

TEXT_FIELDS = ("caption", "short_caption", "summary", "description", "deterministic_caption")
"""The description strings of ``text/descriptions.json`` an item carries (plus ``construction_steps``)."""

_PARQUET_COLUMNS: dict[str, tuple[str, ...]] = {
    "code": ("program", "training_ir", "feature_tree"),
    "text": (*TEXT_FIELDS, "construction_steps", "llm_descriptions"),
    "pointcloud": ("points", "normals", "face_ids"),
    "step": ("step",),
    "mesh": ("mesh_glb",),
    "brep": ("brep",),
}
_KEY_COLUMNS = ("sample_id", "level", "template", "category")
_ROW_GROUP_CACHE = 4


@dataclass(frozen=True)
class SampleRef:
    """One sample of the split: its key fields and where it lives (``relpath``, or file/row group/row)."""

    sample_id: str
    level: int
    template: str
    category: str
    relpath: str = ""
    file: int = -1
    row_group: int = -1
    row: int = -1


def _decode_png(data: bytes) -> Image.Image:
    from PIL import Image

    image = Image.open(io.BytesIO(data))
    image.load()
    return image


def _llm_first(rows: list[dict[str, Any]]) -> tuple[str | None, str | None]:
    first = rows[0] if rows else {}
    return first.get("caption"), first.get("description")


class FolderSource:
    """Samples of a release folder (``dataset_manifest.json``, ``splits/``, ``shard_*/cf_*/``)."""

    kind = "release"

    def __init__(self, root: Path) -> None:
        self.root = root
        manifest = root / MANIFEST_FILE
        if not manifest.is_file():
            raise FileNotFoundError(f"{manifest}: not a release folder (no {MANIFEST_FILE})")
        self._manifest = manifest

    def index(self, split: str) -> list[SampleRef]:
        """The split's samples in the order of ``splits/<split>.txt``."""
        listing = self.root / split_list_path(split)
        if not listing.is_file():
            raise FileNotFoundError(f"{listing}: the release has no sample list for split {split!r}")
        entries = {e["relpath"]: e for e in json.loads(self._manifest.read_text(encoding="utf-8"))["samples"]}
        refs = []
        for line in listing.read_text(encoding="utf-8").splitlines():
            relpath = line.strip()
            if not relpath:
                continue
            entry = entries.get(relpath)
            if entry is None:
                raise ValueError(f"{listing}: {relpath} is not a sample of {MANIFEST_FILE}")
            refs.append(SampleRef(sample_id=entry["sample_id"], level=int(entry["level"]),
                                  template=entry["template"], category=entry["category"], relpath=relpath))
        return refs

    def fetch(self, ref: SampleRef, modalities: tuple[str, ...]) -> Raw:
        folder = self.root / ref.relpath
        if not folder.is_dir():
            raise FileNotFoundError(f"{folder}: sample folder of {ref.sample_id} is missing")
        raw: Raw = {}
        for modality in modalities:
            raw.update(getattr(self, f"_read_{modality}")(folder))
        return raw

    @staticmethod
    def _read_code(folder: Path) -> Raw:
        return {"program": (folder / "program.py").read_text(encoding="utf-8"),
                "training_ir": (folder / "training_ir.txt").read_text(encoding="utf-8"),
                "feature_tree": (folder / "feature_tree.json").read_text(encoding="utf-8")}

    @staticmethod
    def _read_text(folder: Path) -> Raw:
        desc = json.loads((folder / "text" / "descriptions.json").read_text(encoding="utf-8"))
        llm_path = folder / "text" / "llm_descriptions.jsonl"
        rows = [json.loads(line) for line in llm_path.read_text(encoding="utf-8").splitlines() if line.strip()] \
            if llm_path.is_file() else []
        llm_caption, llm_description = _llm_first(rows)
        return {**{k: desc.get(k) for k in TEXT_FIELDS}, "construction_steps": list(desc.get("construction_steps", [])),
                "llm_caption": llm_caption, "llm_description": llm_description}

    @staticmethod
    def _read_pointcloud(folder: Path) -> Raw:
        with np.load(folder / "point_cloud.npz") as cloud:
            return {"points": cloud["points"].astype(np.float32), "normals": cloud["normals"].astype(np.float32),
                    "face_ids": cloud["face_ids"].astype(np.int32)}

    @staticmethod
    def _read_images(folder: Path) -> Raw:
        return {"images": [_decode_png((folder / "images" / "canonical" / name).read_bytes()) for name in VIEW_NAMES]}

    @staticmethod
    def _read_step(folder: Path) -> Raw:
        return {"step": (folder / "model.step").read_bytes()}

    @staticmethod
    def _read_mesh(folder: Path) -> Raw:
        path = folder / "model.glb"
        return {"mesh_glb": path.read_bytes() if path.is_file() else None}

    @staticmethod
    def _read_brep(folder: Path) -> Raw:
        return {"brep": json.loads((folder / "brep.json").read_text(encoding="utf-8"))}

    @staticmethod
    def _read_metadata(folder: Path) -> Raw:
        return {"metadata": json.loads((folder / "metadata.json").read_text(encoding="utf-8"))}


def _image_columns(schema: pa.Schema) -> list[str]:
    """The ``datasets.Image`` columns of an export, in schema order (one per view, in ``VIEW_NAMES`` order)."""
    meta = (schema.metadata or {}).get(b"huggingface")
    if meta is None:
        raise ValueError("the export's Parquet schema carries no datasets features (b'huggingface' metadata)")
    features = json.loads(meta)["info"]["features"]
    return [name for name, f in features.items() if isinstance(f, dict) and f.get("_type") == "Image"]


class ParquetSource:
    """Samples of a Hub-ready export folder (``data/<config>/<split>-NNNNN-of-MMMMM.parquet``)."""

    kind = "hf"
    modalities = ("code", "text", "pointcloud", "images", "step", "mesh", "brep")

    def __init__(self, root: Path) -> None:
        self.root = root
        self.files: list[Path] = []
        self._images: list[str] = []
        self._cache: OrderedDict[tuple[int, int, tuple[str, ...]], pa.Table] = OrderedDict()
        self._handles: dict[int, pq.ParquetFile] = {}

    @staticmethod
    def split_files(root: Path, split: str) -> list[Path]:
        return sorted(p for p in (root / "data").rglob(f"{split}-*.parquet") if p.is_file())

    def index(self, split: str) -> list[SampleRef]:
        import pyarrow.parquet as pq

        self.files = self.split_files(self.root, split)
        if not self.files:
            raise FileNotFoundError(f"{self.root / 'data'}: the export has no Parquet file of split {split!r}")
        refs: list[SampleRef] = []
        for number, path in enumerate(self.files):
            handle = pq.ParquetFile(path)
            if number == 0:
                self._images = _image_columns(handle.schema_arrow)
                if len(self._images) != len(VIEW_NAMES):
                    raise ValueError(f"{path}: {len(self._images)} image columns, expected one per view "
                                     f"({len(VIEW_NAMES)})")
            for group in range(handle.metadata.num_row_groups):
                keys = handle.read_row_group(group, columns=list(_KEY_COLUMNS)).to_pydict()
                refs += [SampleRef(sample_id=sid, level=int(level), template=tpl, category=cat, file=number,
                                   row_group=group, row=row)
                         for row, (sid, level, tpl, cat) in enumerate(zip(*(keys[c] for c in _KEY_COLUMNS),
                                                                          strict=True))]
        return refs

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state["_cache"], state["_handles"] = OrderedDict(), {}
        return state

    def _row(self, ref: SampleRef, columns: tuple[str, ...]) -> dict[str, pa.Scalar]:
        import pyarrow.parquet as pq

        key = (ref.file, ref.row_group, columns)
        table = self._cache.get(key)
        if table is None:
            handle = self._handles.get(ref.file)
            if handle is None:
                handle = self._handles[ref.file] = pq.ParquetFile(self.files[ref.file])
            table = handle.read_row_group(ref.row_group, columns=list(columns))
            self._cache[key] = table
            while len(self._cache) > _ROW_GROUP_CACHE:
                self._cache.popitem(last=False)
        else:
            self._cache.move_to_end(key)
        return {name: table.column(name)[ref.row] for name in columns}

    def fetch(self, ref: SampleRef, modalities: tuple[str, ...]) -> Raw:
        columns: list[str] = []
        for modality in modalities:
            columns += self._images if modality == "images" else _PARQUET_COLUMNS[modality]
        row = self._row(ref, tuple(columns)) if columns else {}
        raw: Raw = {}
        for modality in modalities:
            if modality == "images":
                raw["images"] = [_decode_png(row[c]["bytes"].as_py()) for c in self._images]
            elif modality == "pointcloud":
                raw.update(points=_vectors(row["points"]), normals=_vectors(row["normals"]),
                           face_ids=row["face_ids"].values.to_numpy(zero_copy_only=False).astype(np.int32))
            elif modality == "text":
                llm_caption, llm_description = _llm_first(row["llm_descriptions"].as_py() or [])
                raw.update({k: row[k].as_py() for k in TEXT_FIELDS},
                           construction_steps=list(row["construction_steps"].as_py() or []),
                           llm_caption=llm_caption, llm_description=llm_description)
            else:
                raw.update({c: row[c].as_py() for c in _PARQUET_COLUMNS[modality]})
        return raw


def _vectors(cell: Any) -> np.ndarray:
    """An ``(N, 3)`` float32 array from one list-of-3-vectors cell, without going through Python lists."""
    return np.asarray(cell.values.flatten().to_numpy(zero_copy_only=False), dtype=np.float32).reshape(-1, 3)
