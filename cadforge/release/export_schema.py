"""The columns of a Hub-ready export (``cadforge export --to hf``): one row per sample.

:data:`EXPORT_COLUMNS` lists every column with its ``datasets`` feature, a human readable type and a
description. :func:`export_features` turns them into :class:`datasets.Features` (the Parquet files carry
them under the schema metadata key ``b"huggingface"``, the way ``datasets`` writes them) and
:func:`export_arrow_schema` into the Arrow schema of every shard, each field carrying its description
under the field metadata key ``b"description"``.

``op_counts`` is a map written as a list of ``{op, count}`` entries: the physical layout of a Parquet
MAP, but ``datasets`` has no map feature (it refuses an Arrow ``map<string, int32>`` column), so a MAP
column would make ``load_dataset`` fail; duckdb reads the list back as a map with ``map_from_entries``.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from cadforge.geometry.view_set import VIEW_NAMES

if TYPE_CHECKING:
    import datasets
    import pyarrow as pa

HF_METADATA_KEY = b"huggingface"
DESCRIPTION_KEY = b"description"


def view_column(file_name: str) -> str:
    """``06_iso_posx_posy_posz.png`` -> ``view_iso_posx_posy_posz``."""
    return "view_" + file_name.split("_", 1)[1].removesuffix(".png")


VIEW_COLUMNS = {view_column(name): name for name in VIEW_NAMES}
"""Image column -> the view's PNG file under ``images/canonical/``."""


@dataclass(frozen=True)
class ExportColumn:
    """One column of the export: its name, ``datasets`` feature (built lazily), type in words, description."""

    name: str
    kind: str
    dtype: str
    description: str


def _columns() -> tuple[ExportColumn, ...]:
    c = ExportColumn
    cols = [
        c("sample_id", "string", "string", "sample id (cf_<slot:07d>), the release's folder name"),
        c("split", "string", "string", "train, validation or test"),
        c("level", "int32", "int32", "complexity level 1-4 (the configs L1..L4)"),
        c("template", "string", "string", "the part family that generated the sample"),
        c("category", "string", "string", "part category"),
        c("seed", "int64", "int64", "the family's seed of this sample (replays it)"),
        c("num_features", "int32", "int32", "features of the feature tree"),
        c("operations", "list_string", "list<string>", "OP_ tokens in construction order"),
        c("op_counts", "op_counts", "map<string,int32> as list<{op, count}>", "OP_ token -> count"),
        c("parameters", "parameters", "list<{name, value, min, max, semantic_type, expression}>",
          "the declared parameters of the feature tree (mm or degrees; expression is null unless derived)"),
        c("volume", "float64", "float64", "solid volume (mm^3)"),
        c("area", "float64", "float64", "surface area (mm^2)"),
        c("bbox", "bbox", "{min, max, size: float64[3]}", "axis-aligned bounding box (mm)"),
        *(c(col, "image", "Image (PNG)", f"canonical view {name} (line drawing, see the card's view conventions)")
          for col, name in VIEW_COLUMNS.items()),
        c("points", "points", "float32[N,3]", "surface point cloud (mm), N = the release's point count"),
        c("normals", "points", "float32[N,3]", "unit surface normal at each point"),
        c("face_ids", "list_int32", "list<int32>", "B-Rep face id of each point (brep.faces[].id)"),
        c("step", "binary", "binary", "model.step bytes (STEP AP214, mm)"),
        c("mesh_glb", "binary", "binary", "model.glb bytes (triangle mesh in mm with per-face ids); null if absent"),
        c("brep", "brep", "struct (faces, edges, vertices, counts)", "brep.json: the B-Rep topology and geometry record"),
        c("program", "string", "string", "program.py: the parametric CadQuery-dialect program"),
        c("training_ir", "string", "string", "training_ir.txt: the token sequence for training"),
        c("feature_tree", "string", "string (JSON)", "feature_tree.json text"),
        c("caption", "string", "string", "deterministic caption"),
        c("short_caption", "string", "string", "short deterministic caption"),
        c("summary", "string", "string", "one-sentence summary"),
        c("description", "string", "string", "deterministic description of the part"),
        c("deterministic_caption", "string", "string", "the caption as the deterministic writer produced it"),
        c("construction_steps", "list_string", "list<string>", "one sentence per feature, in tree order"),
        c("facts", "string", "string (JSON)", "the facts the descriptions were written from"),
        c("llm_descriptions", "llm", "list<{caption, description, prompts, source, model, prompt_template_version}>",
          "text/llm_descriptions.jsonl rows (template paraphrases unless enriched by an LLM)"),
        c("hashes", "hashes", "struct of sha256 strings",
          "sha256 of each source file (step = model.step, ...) and the construction/solid signatures"),
    ]
    return tuple(cols)


EXPORT_COLUMNS = _columns()
HASH_FIELDS = ("program", "feature_tree", "training_ir", "step", "point_cloud", "brep", "mesh_glb",
               "signature", "solid")
"""The ``hashes`` struct's fields: file sha256 for the first seven, metadata signatures for the last two."""


def _brep_feature() -> dict[str, Any]:
    from datasets import List, Value

    f64, i32, s = Value("float64"), Value("int32"), Value("string")
    vec = List(f64, length=3)
    return {
        "schema_version": s,
        "counts": {k: i32 for k in ("faces", "edges", "vertices", "shells", "solids")},
        "faces": List({"id": i32, "surface_type": s, "area": f64, "centroid": vec, "orientation": s, "normal": vec,
                       "radius": f64, "minor_radius": f64, "axis": {"origin": vec, "direction": vec},
                       "loops": List({"outer": Value("bool"), "edge_ids": List(i32)})}),
        "edges": List({"id": i32, "curve_type": s, "length": f64, "convexity": s, "is_seam": Value("bool"),
                       "is_degenerated": Value("bool"), "vertices": List(i32), "faces": List(i32)}),
        "vertices": List({"id": i32, "point": vec}),
    }


def _feature(kind: str, points: int) -> Any:
    from datasets import Image, List, Value

    s = Value("string")
    simple = {"string": s, "int32": Value("int32"), "int64": Value("int64"), "float64": Value("float64"),
              "binary": Value("binary"), "image": Image(), "list_string": List(s), "list_int32": List(Value("int32"))}
    if kind in simple:
        return simple[kind]
    vec = List(Value("float64"), length=3)
    builders: dict[str, Callable[[], Any]] = {
        "op_counts": lambda: List({"op": s, "count": Value("int32")}),
        "parameters": lambda: List({"name": s, "value": Value("float64"), "min": Value("float64"),
                                    "max": Value("float64"), "semantic_type": s, "expression": s}),
        "bbox": lambda: {"min": vec, "max": vec, "size": vec},
        "points": lambda: List(List(Value("float32"), length=3), length=points),
        "brep": _brep_feature,
        "llm": lambda: List({"caption": s, "description": s, "prompts": List(s), "source": s, "model": s,
                             "prompt_template_version": s}),
        "hashes": lambda: dict.fromkeys(HASH_FIELDS, s),
    }
    return builders[kind]()


def export_features(points: int) -> datasets.Features:
    """The ``datasets`` features of every shard (``points`` per cloud)."""
    from datasets import Features

    return Features({col.name: _feature(col.kind, points) for col in EXPORT_COLUMNS})


def export_arrow_schema(points: int) -> pa.Schema:
    """The Arrow schema of every shard: the features' schema, each field with its description."""
    import pyarrow as pa

    features = export_features(points)
    base = features.arrow_schema
    docs = {col.name: col.description for col in EXPORT_COLUMNS}
    fields = [f.with_metadata({DESCRIPTION_KEY: docs[f.name].encode()}) for f in base]
    meta = dict(base.metadata or {})  # datasets' own b"huggingface" entry: {"info": {"features": ...}}
    if HF_METADATA_KEY not in meta:
        meta[HF_METADATA_KEY] = json.dumps({"info": {"features": features.to_dict()}}).encode()
    return pa.schema(fields, metadata=meta)
