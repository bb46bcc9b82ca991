"""The per-sample pipeline: execute -> validate -> export, into a staging folder.

:func:`produce_sample` runs inside a sandboxed child (see :mod:`cadforge.release.execution`).
It writes every file of the sample into ``staging`` and returns an :class:`AttemptOutcome`: its
:class:`SampleSummary`, or a failure reason (one of :data:`FAILURE_REASONS`) and message. Crashes,
timeouts and memory exhaustion are classified by the parent from the sandbox outcome.
"""

from __future__ import annotations

import hashlib
import json
import platform
import time
from pathlib import Path
from typing import Any

from cadforge.errors import SampleFailure
from cadforge.fsio import sha256_file, sha256_text
from cadforge.fsio import write_text as _write_durably
from cadforge.release.layout import SAMPLE_FILES, sample_id, sample_relpath
from cadforge.release.records import AttemptOutcome, Candidate, SampleSummary

__all__ = ["FAILURE_REASONS", "produce_sample"]

FAILURE_REASONS = ("exec_error", "build_error", "invalid_solid", "step_error", "export_error", "timeout",
                   "crash", "oom", "duplicate_signature")
"""The fixed taxonomy of failed attempts."""

STEP_VOLUME_TOLERANCE = 1e-6


def write_text(path: Path, text: str) -> None:
    """A file of the staging folder (the commit fsyncs the folder as a whole)."""
    _write_durably(path, text, fsync=False)


def library_versions() -> dict[str, str]:
    import cadquery
    import numpy
    import OCP

    from cadforge import __version__

    return {"cadforge": __version__, "cadquery": cadquery.__version__,
            "ocp": getattr(OCP, "__version__", "unknown"), "numpy": numpy.__version__,
            "python": platform.python_version()}


def construction_counts(tree: dict[str, Any]) -> dict[str, int]:
    """Features (nodes that are not profile definitions: sketches, paths, workplanes), tree nodes, history depth,
    dependency edges, parameters."""
    depth: dict[str, int] = {}
    for node in tree["features"]:
        depth[node["id"]] = 1 + max((depth[d] for d in node["deps"]), default=0)
    return {"features": sum(n["role"] != "profile_definition" for n in tree["features"]),
            "tree_nodes": len(tree["features"]), "depth": max(depth.values(), default=0),
            "dependency_edges": sum(len(n["deps"]) for n in tree["features"]),
            "parameters": len(tree["parameters"])}


def solid_signature(measures: dict[str, Any]) -> str:
    """Hash of a solid's quantized mass properties and topology (exact-duplicate detection)."""
    from cadforge.cad.signature import quantize

    key = [quantize(measures["volume"]), quantize(measures["area"]), measures["faces"], measures["edges"],
           measures["vertices"], [quantize(v) for v in measures["bbox_size"]]]
    return hashlib.sha256(json.dumps(key).encode()).hexdigest()


def produce_sample(candidate: Candidate, spec_json: str, staging: str) -> AttemptOutcome:
    """Run one candidate through the pipeline, writing its files into ``staging``."""
    try:
        return AttemptOutcome(_produce(candidate, spec_json, Path(staging)))
    except SampleFailure as exc:
        return AttemptOutcome.failed(exc.reason, str(exc))


class _Laps:
    """Stage timings: each call records the seconds since the previous one (or since the start)."""

    def __init__(self, timings: dict[str, float]):
        self.timings, self.clock = timings, time.perf_counter()

    def __call__(self, stage: str) -> None:
        now = time.perf_counter()
        self.timings[stage] = round(now - self.clock, 6)
        self.clock = now


def _model(c: Candidate, lap: _Laps) -> tuple[Any, dict[str, Any], str, str, Any, dict[str, Any]]:
    """Execute the family's program, build and validate the solid: (family, tree, program, ir, shape, report)."""
    from cadforge.cad.validity import check_solid
    from cadforge.errors import CadforgeError
    from cadforge.templates import get_template

    try:
        family = get_template(c.template)
        part: Any = family.generate(c.seed, name=sample_id(c.slot))  # the modeling core is typed loosely
        tree = part.to_tree()
        program, ir = part.to_program(), part.to_ir()
    except Exception as exc:
        raise SampleFailure("exec_error", f"{type(exc).__name__}: {exc}") from None
    lap("exec")
    try:
        shape = part.build()
    except CadforgeError as exc:
        raise SampleFailure("build_error", str(exc)) from None
    lap("build")
    report = check_solid(shape)
    if not report["ok"]:
        raise SampleFailure("invalid_solid", report["message"])
    lap("validate")
    return family, tree, program, ir, shape, report


def _step_roundtrip(out: Path, shape: Any, report: dict[str, Any], product: str) -> tuple[Any, dict[str, Any], float]:
    """Write ``model.step`` and read it back: (the re-read solid, its check, the volume's relative difference)."""
    from cadforge.cad.validity import check_solid
    from cadforge.geometry.step_cloud import reread_step

    try:
        reread = reread_step(shape, out / "model.step", product=product, fsync=False)  # as cadforge replay does
        recheck = check_solid(reread)
        rel = abs(recheck["volume"] - report["volume"]) / report["volume"]
        faces, reread_faces = len(shape.Faces()), len(reread.Faces())
        if not recheck["ok"] or rel > STEP_VOLUME_TOLERANCE or faces != reread_faces:
            raise SampleFailure("step_error", f"STEP reload differs: valid={recheck['ok']} volume rel diff {rel:.3g} "
                                              f"faces {faces} -> {reread_faces}")
    except SampleFailure:
        raise
    except Exception as exc:
        raise SampleFailure("step_error", f"{type(exc).__name__}: {exc}") from None
    return reread, recheck, rel


def _produce(c: Candidate, spec_json: str, out: Path) -> SampleSummary:
    from cadforge.release.spec import ReleaseSpec

    spec = ReleaseSpec.model_validate_json(spec_json)
    timings: dict[str, float] = {}
    lap = _Laps(timings)
    family, tree, program, ir, shape, report = _model(c, lap)
    out.mkdir(parents=True, exist_ok=True)
    reread, recheck, rel = _step_roundtrip(out, shape, report, family.name)
    lap("step")
    try:
        geometry = _exports(out, tree, program, ir, reread, recheck, spec, c, family, timings)
    except SampleFailure:
        raise
    except Exception as exc:
        raise SampleFailure("export_error", f"{type(exc).__name__}: {exc}") from None
    metadata = _metadata(out, c, spec, family, tree, program, ir, geometry, report, recheck, rel, timings)
    write_text(out / "metadata.json", json.dumps(metadata, indent=2) + "\n")
    return SampleSummary(sample_id=metadata["sample_id"], relpath=metadata["relpath"], level=c.level,
                         template=family.name, category=family.category, hashes=metadata["hashes"],
                         timings=metadata["timings"])


def _metadata(out: Path, c: Candidate, spec: Any, family: Any, tree: dict[str, Any], program: str, ir: str,
              geometry: Any, report: dict[str, Any], recheck: dict[str, Any], rel: float,
              timings: dict[str, float]) -> dict[str, Any]:
    """The ``metadata.json`` document of a sample whose other files are written (``geometry``: the re-read
    solid's :func:`cadforge.geometry.face_geometry.solid_geometry`, whose box and counts the exports shared)."""
    from cadforge.cad.coverage import parametric_coverage
    from cadforge.cad.feature_tree import dumps_tree
    from cadforge.cad.signature import construction_signature
    from cadforge.cad.training_ir import tokenize_ir

    clock = time.perf_counter()
    bb = geometry.bounding_box
    size = [bb.xlen, bb.ylen, bb.zlen]
    measures = {"volume": recheck["volume"], "area": recheck["area"], **geometry.topology_counts(), "bbox_size": size}
    counts = construction_counts(tree)
    counts.update({"faces": measures["faces"], "edges": measures["edges"], "vertices": measures["vertices"],
                   "program_lines": program.count("\n"), "ir_tokens": len(tokenize_ir(ir))})
    coverage = parametric_coverage(program)
    op_counts: dict[str, int] = {}
    for node in tree["features"]:
        op_counts[node["op"]] = op_counts.get(node["op"], 0) + 1
    index = c.slot
    files = [{"path": rel_path, "sha256": sha256_file(out / rel_path), "bytes": (out / rel_path).stat().st_size}
             for rel_path in SAMPLE_FILES]
    file_sha = {f["path"]: f["sha256"] for f in files}
    hashes = {"program": sha256_text(program), "tree": sha256_text(dumps_tree(tree)), "ir": sha256_text(ir),
              "step": file_sha["model.step"], "mesh": file_sha["model.glb"], "pointcloud": file_sha["point_cloud.npz"],
              "signature": construction_signature(tree), "solid": solid_signature(measures)}
    smallest = min(v for v in size if v > 0)
    return {
        "schema_version": "1.0",
        "sample_id": sample_id(index), "index": index, "relpath": sample_relpath(index),
        "release": {"name": spec.name, "seed": spec.seed},
        "level": c.level, "complexity_level": f"L{c.level}",
        "template": family.name, "template_family": family.name, "category": family.category,
        "seed": c.seed, "attempt": c.attempt,
        "parameters": {p["name"]: p["value"] for p in tree["parameters"]},
        "operations": [n["op"] for n in tree["features"]], "op_counts": op_counts,
        "num_features": counts["features"], "counts": counts,
        "parametric_coverage": {"references": coverage.references, "literals": coverage.literals,
                                "ratio": round(coverage.ratio, 6)},
        "volume": measures["volume"], "area": measures["area"],
        "bbox": {"min": [bb.xmin, bb.ymin, bb.zmin], "max": [bb.xmax, bb.ymax, bb.zmax], "size": size,
                 "aspect_ratio": max(size) / smallest},
        "validation": {"brep_valid": report["brep_valid"], "solids": report["solids"], "closed": report["closed"],
                       "step_reload": {"valid": recheck["ok"], "volume_rel_diff": rel, "faces_equal": True}},
        "hashes": hashes,
        "timings": {**timings, "metadata": round(time.perf_counter() - clock, 6)},
        "versions": library_versions(),
        "files": files,
    }


def _exports(out: Path, tree: dict[str, Any], program: str, ir: str, solid: Any, mass: dict[str, Any], spec: Any,
             c: Candidate, family: Any, timings: dict[str, float]) -> Any:
    """Write every file but ``metadata.json``; return the solid's one pass of face/edge geometry
    (:func:`cadforge.geometry.face_geometry.solid_geometry`), shared by the cloud, the records, the text and the metadata."""
    from cadforge.cad.feature_tree import dumps_tree
    from cadforge.geometry.brep_records import brep_records
    from cadforge.geometry.face_geometry import solid_geometry
    from cadforge.geometry.face_meshes import face_triangulations
    from cadforge.geometry.mesh import solid_mesh, write_glb
    from cadforge.geometry.pointcloud import face_map
    from cadforge.geometry.step_cloud import write_surface_cloud
    from cadforge.geometry.tessellation import triangulated_copy
    from cadforge.geometry.views import render_views

    lap = _Laps(timings)
    write_text(out / "program.py", program)
    write_text(out / "feature_tree.json", dumps_tree(tree))
    write_text(out / "training_ir.txt", ir)
    lap("code")
    # Sample the re-read STEP solid, so face_ids index the STEP file's faces in TopExp order.
    # One triangulation serves the mesh, the point sampler and the views (its faces' arrays read once for
    # the first two); the commit fsyncs every file.
    meshed = triangulated_copy(solid)
    triangulations = face_triangulations(meshed, face_map(meshed))
    lap("triangulate")
    geometry = solid_geometry(solid)
    lap("geometry")
    write_glb(solid_mesh(solid, mass["volume"], meshed, triangulations), out / "model.glb", atomic=False)
    lap("mesh")
    write_surface_cloud(solid, out / "point_cloud.npz", point_count=spec.point_count, seed=c.seed, meshed=meshed,
                        geometry=geometry, atomic=False, triangulations=triangulations)  # as cadforge replay does
    lap("pointcloud")
    render_views(solid, out / "images" / "canonical", size=spec.image_size, meshed=meshed, atomic=False)
    lap("views")
    write_text(out / "brep.json", json.dumps(brep_records(solid, geometry), separators=(",", ":")) + "\n")  # compact: C encoder
    lap("brep")
    from cadforge.text.descriptions import deterministic_descriptions, record_facts, template_paraphrases, write_text_files

    facts = record_facts(tree, solid, level=c.level, template=family.name, mass=mass, geometry=geometry)
    write_text_files(out, deterministic_descriptions(facts, tree), [template_paraphrases(facts, tree, c.seed)],
                     fsync=False)
    lap("text")
    return geometry
