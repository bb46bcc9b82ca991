"""Croissant 1.0 metadata (``croissant.json``) of a packaged release.

The distribution lists the three Parquet files (FileObjects with sha256), a FileSet over them,
the dataset manifest and the split lists (FileObjects), and FileSets over the sample folders by
file kind. One RecordSet, ``samples``, exposes every Parquet column; its records come from the
Parquet FileSet, so the three splits read as one table with a ``split`` column.
"""

from __future__ import annotations

from typing import Any

from cadforge.release.spec import ReleaseSpec

CROISSANT_VERSION = "http://mlcommons.org/croissant/1.0"

CONTEXT = {
    "@language": "en",
    "@vocab": "https://schema.org/",
    "citeAs": "cr:citeAs",
    "column": "cr:column",
    "conformsTo": "dct:conformsTo",
    "cr": "http://mlcommons.org/croissant/",
    "rai": "http://mlcommons.org/croissant/RAI/",
    "data": {"@id": "cr:data", "@type": "@json"},
    "dataType": {"@id": "cr:dataType", "@type": "@vocab"},
    "dct": "http://purl.org/dc/terms/",
    "equivalentProperty": "cr:equivalentProperty",
    "examples": {"@id": "cr:examples", "@type": "@json"},
    "extract": "cr:extract",
    "field": "cr:field",
    "fileProperty": "cr:fileProperty",
    "fileObject": "cr:fileObject",
    "fileSet": "cr:fileSet",
    "format": "cr:format",
    "includes": "cr:includes",
    "isLiveDataset": "cr:isLiveDataset",
    "jsonPath": "cr:jsonPath",
    "key": "cr:key",
    "md5": "cr:md5",
    "parentField": "cr:parentField",
    "path": "cr:path",
    "recordSet": "cr:recordSet",
    "references": "cr:references",
    "regex": "cr:regex",
    "repeated": "cr:repeated",
    "replace": "cr:replace",
    "samplingRate": "cr:samplingRate",
    "sc": "https://schema.org/",
    "separator": "cr:separator",
    "source": "cr:source",
    "subField": "cr:subField",
    "transform": "cr:transform",
}
"""The Croissant 1.0 JSON-LD context, as the specification gives it."""

SAMPLE_FILE_SETS = (
    ("sample-metadata", "metadata.json of every sample", "application/json", ["shard_*/*/metadata.json"]),
    ("sample-programs", "program.py of every sample", "text/x-python", ["shard_*/*/program.py"]),
    ("sample-feature-trees", "feature_tree.json of every sample", "application/json",
     ["shard_*/*/feature_tree.json"]),
    ("sample-training-ir", "training_ir.txt of every sample", "text/plain", ["shard_*/*/training_ir.txt"]),
    ("sample-step", "model.step (AP214) of every sample", "model/step", ["shard_*/*/model.step"]),
    ("sample-point-clouds", "point_cloud.npz of every sample", "application/octet-stream",
     ["shard_*/*/point_cloud.npz"]),
    ("sample-brep", "brep.json (per-face/edge/vertex records) of every sample", "application/json",
     ["shard_*/*/brep.json"]),
    ("sample-text", "text/descriptions.json and text/llm_descriptions.jsonl of every sample", "application/json",
     ["shard_*/*/text/descriptions.json", "shard_*/*/text/llm_descriptions.jsonl"]),
    ("sample-images", "the eight canonical views of every sample", "image/png",
     ["shard_*/*/images/canonical/*.png"]),
)

_DATA_TYPES = {"string": "sc:Text", "int32": "sc:Integer", "int64": "sc:Integer", "double": "sc:Float",
               "float": "sc:Float", "bool": "sc:Boolean"}


def croissant_metadata(spec: ReleaseSpec, manifest: dict[str, Any], parquet_files: dict[str, Any]) -> dict[str, Any]:
    """The Croissant document. ``parquet_files[split]`` holds ``path`` and ``sha256`` of each file."""
    from cadforge.release.dataset_card import DATA_LICENSE_URL
    from cadforge.release.layout import SPLITS
    from cadforge.release.parquet_tables import PARQUET_COLUMN_DOCS, parquet_schema

    counts = manifest["counts"]
    versions = manifest["versions"]
    distribution: list[dict[str, Any]] = []
    for split in SPLITS:
        info = parquet_files[split]
        distribution.append({
            "@type": "cr:FileObject", "@id": f"parquet-{split}", "name": f"parquet-{split}",
            "description": f"The {split} split: one row per sample ({info['rows']} rows).",
            "contentUrl": info["path"], "encodingFormat": "application/x-parquet", "sha256": info["sha256"],
        })
    distribution.append({
        "@type": "cr:FileSet", "@id": "parquet-files", "name": "parquet-files",
        "description": "The Parquet files of all splits.", "encodingFormat": "application/x-parquet",
        "includes": ["parquet/*.parquet"],
    })
    for file_id, description, fmt, includes in SAMPLE_FILE_SETS:
        distribution.append({"@type": "cr:FileSet", "@id": file_id, "name": file_id, "description": description,
                             "encodingFormat": fmt, "includes": includes})
    fields = []
    for f in parquet_schema():
        fields.append({
            "@type": "cr:Field", "@id": f"samples/{f.name}", "name": f.name,
            "description": PARQUET_COLUMN_DOCS.get(f.name, f.name),
            "dataType": _DATA_TYPES.get(str(f.type), "sc:Text"),
            "source": {"fileSet": {"@id": "parquet-files"}, "extract": {"column": f.name}},
        })
    levels = ", ".join(f"{lvl} {n}" for lvl, n in counts["per_level"].items())
    return {
        "@context": CONTEXT,
        "@type": "sc:Dataset",
        "name": spec.name,
        "description": (f"A code-native CAD dataset of {counts['samples']} samples generated by cadforge "
                        f"{versions.get('cadforge', '?')} on OpenCASCADE: parametric programs, feature trees, "
                        f"training IR, STEP solids, B-Rep records, point clouds, canonical views and text "
                        f"descriptions. Levels: {levels}. Splits: "
                        + ", ".join(f"{s} {counts['per_split'][s]}" for s in SPLITS) + "."),
        "conformsTo": CROISSANT_VERSION,
        "license": DATA_LICENSE_URL,
        "version": "1.0.0",
        "keywords": ["CAD", "B-Rep", "STEP", "parametric CAD", "code generation", "point cloud"],
        "creator": {"@type": "sc:Organization", "name": "cadforge"},
        "citeAs": f"{spec.name}: generated with cadforge {versions.get('cadforge', '?')}, "
                  f"spec seed {spec.seed}, {counts['samples']} samples.",
        "isLiveDataset": False,
        "distribution": distribution,
        "recordSet": [{
            "@type": "cr:RecordSet", "@id": "samples", "name": "samples",
            "description": "One record per sample (the rows of parquet/{train,val,test}.parquet).",
            "key": {"@id": "samples/sample_id"},
            "field": fields,
        }],
    }


def check_croissant_structure(doc: dict[str, Any]) -> list[str]:
    """Structural checks of a Croissant 1.0 document (used when mlcroissant is not installed)."""
    problems = []
    if doc.get("conformsTo") != CROISSANT_VERSION:
        problems.append("conformsTo is not Croissant 1.0")
    if doc.get("@type") != "sc:Dataset":
        problems.append("@type is not sc:Dataset")
    for key in ("@context", "name", "description", "license", "distribution", "recordSet"):
        if key not in doc:
            problems.append(f"missing {key}")
    ids = set()
    for item in doc.get("distribution", []):
        ids.add(item.get("@id"))
        if item.get("@type") == "cr:FileObject":
            if not all(item.get(k) for k in ("@id", "name", "contentUrl", "encodingFormat", "sha256")):
                problems.append(f"FileObject {item.get('@id')}: missing a mandatory property")
        elif item.get("@type") == "cr:FileSet":
            if not all(item.get(k) for k in ("@id", "name", "encodingFormat", "includes")):
                problems.append(f"FileSet {item.get('@id')}: missing a mandatory property")
        else:
            problems.append(f"distribution item {item.get('@id')}: unknown @type {item.get('@type')}")
    for rs in doc.get("recordSet", []):
        for f in rs.get("field", []):
            src = f.get("source", {})
            ref = (src.get("fileSet") or src.get("fileObject") or {}).get("@id")
            if ref not in ids:
                problems.append(f"field {f.get('@id')}: source {ref!r} is not in the distribution")
            if "column" not in src.get("extract", {}):
                problems.append(f"field {f.get('@id')}: no extract.column")
    return problems
