"""Croissant 1.0 metadata (``croissant.json``) of a packaged release.

The distribution lists the three Parquet files (FileObjects with sha256) and FileSets over the sample
folders by file kind. One RecordSet per split (``train``, ``validation``, ``test``; a split with no rows has
none) exposes the scalar Parquet columns of that split's file, so ``Dataset(...).records("validation")`` reads
one split. Each sample FileSet has its RecordSet (sample folder, file name, content or path), so every
FileSet is read by a RecordSet: ``records("images")`` yields the views as images.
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
    ("sample-metadata", "metadata.json of every sample", ("text/plain", "application/json"), "metadata.json", "sc:Text"),
    ("sample-programs", "program.py of every sample", ("text/plain", "text/x-python"), "program.py", "sc:Text"),
    ("sample-feature-trees", "feature_tree.json of every sample", ("text/plain", "application/json"), "feature_tree.json", "sc:Text"),
    ("sample-training-ir", "training_ir.txt of every sample", ("text/plain",), "training_ir.txt", "sc:Text"),
    ("sample-step", "model.step (AP214, millimetres) of every sample", ("text/plain", "model/step"), "model.step", "sc:Text"),
    ("sample-meshes", "model.glb (binary glTF triangle mesh, millimetres, per-vertex face ids) of every sample",
     ("model/gltf-binary", "text/plain"), "model.glb", "sc:Text"),
    ("sample-point-clouds", "point_cloud.npz (points, normals, face ids) of every sample", ("application/x-npz", "text/plain"),
     "point_cloud.npz", "sc:Text"),
    ("sample-brep", "brep.json (per-face/edge/vertex records) of every sample", ("text/plain", "application/json"), "brep.json",
     "sc:Text"),
    ("sample-descriptions", "text/descriptions.json of every sample", ("text/plain", "application/json"), "text/descriptions.json",
     "sc:Text"),
    ("sample-llm-descriptions", "text/llm_descriptions.jsonl of every sample", ("text/plain", "application/jsonlines"),
     "text/llm_descriptions.jsonl", "sc:Text"),
    ("sample-images", "the eight canonical line views of every sample", ("image/png",), "images/canonical/*.png",
     "sc:ImageObject"),
)
"""``(id, description, encodingFormats, file under a sample folder, content dataType)``: a FileSet each, read by
one RecordSet each (one record per file: its sample folder, its file name and its content). mlcroissant reads a
file by the first of its formats it knows: ``text/plain`` stands first for text files whose own type it would
parse (JSON) or does not know, so their content comes as one text; binary files list it last (read as bytes)."""

_BINARY_FILE_SETS = {"sample-meshes", "sample-point-clouds"}
"""FileSets whose content is binary: their RecordSets give the file path, not the bytes."""

_SAMPLE_DIR_REGEX = r"^(?:.*/)?(shard_\d{4}/cf_\d{7})/.*$"
_FILE_NAME_REGEX = r"^(?:.*/)?shard_\d{4}/cf_\d{7}/(.*)$"

_DATA_TYPES = {"string": "sc:Text", "int32": "sc:Integer", "int64": "sc:Integer", "double": "sc:Float",
               "float": "sc:Float", "bool": "sc:Boolean"}


def _split_record_set(split: str, columns: list[tuple[str, str, str]]) -> dict[str, Any]:
    """One RecordSet per split: its Parquet file's scalar columns (lists and structs stay in the Parquet file)."""
    from cadforge.release.layout import split_table_path

    return {
        "@type": "cr:RecordSet", "@id": split, "name": split,
        "description": f"The {split} split: one record per sample, the rows of {split_table_path(split)}.",
        "key": {"@id": f"{split}/sample_id"},
        "field": [{"@type": "cr:Field", "@id": f"{split}/{name}", "name": name, "description": doc, "dataType": kind,
                   "source": {"fileObject": {"@id": f"parquet-{split}"}, "extract": {"column": name}}}
                  for name, kind, doc in columns],
    }


def _file_record_set(file_id: str, description: str, data_type: str) -> dict[str, Any]:
    """The records of one sample FileSet: sample folder, file name and content (or path, for binary files)."""
    src = {"fileSet": {"@id": file_id}}
    binary = file_id in _BINARY_FILE_SETS
    rs = file_id.removeprefix("sample-")  # a RecordSet's @id must differ from its FileSet's
    content = ({"@type": "cr:Field", "@id": f"{rs}/path", "name": "path", "dataType": "sc:Text",
                "description": "the file's path (binary content: read it with numpy.load or trimesh)",
                "source": {**src, "extract": {"fileProperty": "fullpath"}}} if binary else
               {"@type": "cr:Field", "@id": f"{rs}/content", "name": "content", "dataType": data_type,
                "description": "the file's content", "source": {**src, "extract": {"fileProperty": "content"}}})
    return {
        "@type": "cr:RecordSet", "@id": rs, "name": rs, "description": f"One record per file: {description}.",
        "field": [
            {"@type": "cr:Field", "@id": f"{rs}/relpath", "name": "relpath", "dataType": "sc:Text",
             "description": "the sample folder (the relpath column of the split tables)",
             "source": {**src, "extract": {"fileProperty": "fullpath"}, "transform": {"regex": _SAMPLE_DIR_REGEX}}},
            {"@type": "cr:Field", "@id": f"{rs}/file", "name": "file", "dataType": "sc:Text",
             "description": "the file's path inside its sample folder",
             "source": {**src, "extract": {"fileProperty": "fullpath"}, "transform": {"regex": _FILE_NAME_REGEX}}},
            content,
        ],
    }


def croissant_metadata(spec: ReleaseSpec, manifest: dict[str, Any], parquet_files: dict[str, Any]) -> dict[str, Any]:
    """The Croissant document. ``parquet_files[split]`` holds ``path``, ``sha256`` and ``rows`` of each file.

    ``version``, ``url`` and ``datePublished`` come from the spec (``version`` defaults to
    :data:`~cadforge.release.spec.DEFAULT_VERSION`; ``url`` and ``datePublished`` are left out when unset).
    """
    from cadforge.release.dataset_card import DATA_LICENSE_URL
    from cadforge.release.layout import SPLITS
    from cadforge.release.parquet_tables import PARQUET_COLUMN_DOCS, parquet_schema
    from cadforge.release.spec import DEFAULT_VERSION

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
    for file_id, description, fmt, name, _kind in SAMPLE_FILE_SETS:
        distribution.append({"@type": "cr:FileSet", "@id": file_id, "name": file_id, "description": description,
                             "encodingFormat": fmt[0] if len(fmt) == 1 else list(fmt), "includes": [f"shard_*/*/{name}"]})
    columns = [(f.name, _DATA_TYPES[str(f.type)], PARQUET_COLUMN_DOCS.get(f.name, f.name))
               for f in parquet_schema() if str(f.type) in _DATA_TYPES]
    record_sets = [_split_record_set(split, columns) for split in SPLITS if parquet_files[split]["rows"]]
    record_sets += [_file_record_set(file_id, description, kind) for file_id, description, _f, _n, kind in SAMPLE_FILE_SETS]
    levels = ", ".join(f"{lvl} {n}" for lvl, n in counts["per_level"].items())
    doc: dict[str, Any] = {
        "@context": CONTEXT,
        "@type": "sc:Dataset",
        "name": spec.name,
        "description": (f"A code-native CAD dataset of {counts['samples']} samples generated by cadforge "
                        f"{versions.get('cadforge', '?')} on OpenCASCADE: parametric programs, feature trees, "
                        f"training IR, STEP solids, meshes, B-Rep records, point clouds, canonical views and text "
                        f"descriptions. Levels: {levels}. Splits: "
                        + ", ".join(f"{s} {counts['per_split'][s]}" for s in SPLITS) + "."),
        "conformsTo": CROISSANT_VERSION,
        "license": DATA_LICENSE_URL,
        "version": spec.version or DEFAULT_VERSION,
        "keywords": ["CAD", "B-Rep", "STEP", "parametric CAD", "code generation", "point cloud"],
        "creator": {"@type": "sc:Organization", "name": "cadforge"},
        "citeAs": f"{spec.name}: generated with cadforge {versions.get('cadforge', '?')}, "
                  f"spec seed {spec.seed}, {counts['samples']} samples.",
        "isLiveDataset": False,
        "distribution": distribution,
        "recordSet": record_sets,
    }
    if spec.url:
        doc["url"] = spec.url
    if spec.date_published:
        doc["datePublished"] = spec.date_published.isoformat()
    return doc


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
            if not {"column", "fileProperty"} & set(src.get("extract", {})):
                problems.append(f"field {f.get('@id')}: no extract.column or extract.fileProperty")
    used = {(f.get("source", {}).get("fileSet") or {}).get("@id") for rs in doc.get("recordSet", []) for f in rs.get("field", [])}
    for item in doc.get("distribution", []):
        if item.get("@type") == "cr:FileSet" and item.get("@id") not in used:
            problems.append(f"FileSet {item.get('@id')} is read by no RecordSet")
    return problems
