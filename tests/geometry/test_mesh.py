"""model.glb (cadforge.geometry.mesh) read back by trimesh, against the sample's STEP file and point cloud;
the view conventions (cadforge.geometry.view_set) against the renderer."""

from __future__ import annotations

import inspect
import io
import json
import math

import cadquery as cq
import numpy as np
import pytest
import trimesh
from scipy.spatial import cKDTree

from cadforge.cad.validity import check_solid
from cadforge.geometry.mesh import FACE_ID_ATTRIBUTE, VOLUME_TOLERANCE, glb_bytes, mesh_from_triangulation, solid_mesh
from cadforge.geometry.pointcloud import face_map
from cadforge.geometry.step import read_step
from cadforge.geometry.tessellation import triangulated_copy
from cadforge.release.records import Candidate
from cadforge.release.sample import produce_sample
from cadforge.release.spec import ReleaseSpec
from cadforge.templates import get_template

# a sphere (pole fans), a cone the shared mesh leaves 1.1% short (refined), a bored turned part, a drilled
# plate, a filleted/shelled housing, a lofted duct, and a pillow block whose two faces' copies of a seam node
# differ by 3.4e-7 mm (open edges for trimesh until mesh._weld; sample cf_0001906 of a 2,000-sample release)
CASES = [("turned_primitive", 1), ("turned_primitive", 24), ("spacer_bushing", 0), ("drilled_plate", 1),
         ("shelled_enclosure", 0), ("lofted_duct_adapter", 0), ("bearing_pillow_housing", 49760491)]
SPEC = ReleaseSpec(samples=len(CASES), seed=1, image_size=64, point_count=512)


def _produce(root, slot: int, template: str, seed: int):
    candidate = Candidate(slot=slot, attempt=0, level=get_template(template).level, template=template, seed=seed)
    folder = root / f"s{slot}"
    outcome = produce_sample(candidate, SPEC.canonical_json(), str(folder))
    assert outcome.summary is not None, (template, seed, outcome.reason, outcome.message)
    return folder


@pytest.fixture(scope="module")
def samples(tmp_path_factory):
    root = tmp_path_factory.mktemp("mesh_samples")
    return {case: _produce(root, slot, *case) for slot, case in enumerate(CASES, start=1)}


def _load(folder) -> tuple[trimesh.Scene, trimesh.Trimesh]:
    scene = trimesh.load(folder / "model.glb", file_type="glb", process=False)
    assert isinstance(scene, trimesh.Scene) and len(scene.geometry) == 1
    return scene, next(iter(scene.geometry.values()))


def _closed(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    merged = mesh.copy()
    merged.merge_vertices()
    return merged


@pytest.mark.parametrize("case", CASES, ids=[c[0] for c in CASES])
def test_glb_is_a_watertight_mesh_in_mm_with_the_step_volume(samples, case):
    folder = samples[case]
    scene, mesh = _load(folder)
    solid = read_step(folder / "model.step")
    volume = check_solid(solid)["volume"]
    closed = _closed(mesh)
    assert closed.is_watertight and closed.is_winding_consistent
    assert closed.volume > 0  # outward winding: a reversed face would flip its share of the volume
    assert abs(closed.volume - volume) / volume < 0.01, (closed.volume, volume)
    # millimetres: the extents are the STEP part's (in metres they would be 1000 times smaller)
    bb = solid.BoundingBox()
    np.testing.assert_allclose(closed.extents, [bb.xlen, bb.ylen, bb.zlen], rtol=0.01, atol=0.05)
    assert mesh.units == "mm" and scene.metadata.get("units") == "mm"
    header = json.loads(_json_chunk((folder / "model.glb").read_bytes()))
    assert header["asset"]["extras"]["units"] == "mm"
    assert header["asset"]["version"] == "2.0"
    accessor = header["accessors"][header["meshes"][0]["primitives"][0]["attributes"][FACE_ID_ATTRIBUTE]]
    assert accessor["componentType"] == 5126 and accessor["type"] == "SCALAR"  # FLOAT: glTF has no int32 attribute


def _json_chunk(data: bytes) -> bytes:
    """The JSON chunk of a GLB (header: magic, version, length; chunk: length, type)."""
    assert data[:4] == b"glTF"
    length = int.from_bytes(data[12:16], "little")
    assert data[16:20] == b"JSON"
    return data[20:20 + length]


@pytest.mark.parametrize("case", CASES, ids=[c[0] for c in CASES])
def test_face_ids_are_the_point_clouds(samples, case):
    folder = samples[case]
    _, mesh = _load(folder)
    ids = mesh.vertex_attributes[FACE_ID_ATTRIBUTE].reshape(-1)
    assert len(ids) == len(mesh.vertices)
    assert np.array_equal(ids, np.round(ids))
    with np.load(folder / "point_cloud.npz") as npz:
        cloud_ids, points, normals = npz["face_ids"], npz["points"], npz["normals"]
    assert set(np.unique(ids).astype(int)) == set(np.unique(cloud_ids).tolist())
    assert np.unique(cloud_ids).size == len(face_map(read_step(folder / "model.step")))
    corner_ids = ids[mesh.faces]
    assert (corner_ids == corner_ids[:, :1]).all()  # a vertex belongs to one B-Rep face
    # every cloud point lies on its face's triangles, whose normals point the cloud's way (outward)
    tri_ids = corner_ids[:, 0].astype(int)
    agree = []
    for face_id in np.unique(cloud_ids):
        tris = np.flatnonzero(tri_ids == face_id)
        mine = cloud_ids == face_id
        _, nearest = cKDTree(mesh.triangles_center[tris]).query(points[mine])
        agree.append(np.einsum("ij,ij->i", mesh.face_normals[tris[nearest]], normals[mine]))
    assert (np.concatenate(agree) > 0.5).mean() > 0.98


@pytest.mark.parametrize("case", [CASES[1], CASES[2]], ids=["refined", "shared"])
def test_glb_bytes_are_deterministic(samples, tmp_path, case):
    again = _produce(tmp_path, 2, *case)
    data = (samples[case] / "model.glb").read_bytes()
    assert (again / "model.glb").read_bytes() == data
    # the file is a function of the STEP solid alone
    solid = read_step(samples[case] / "model.step")
    assert glb_bytes(solid_mesh(solid, check_solid(solid)["volume"])) == data


def test_a_coarse_shared_mesh_is_refined_for_the_glb(samples):
    cone = read_step(samples[CASES[1]] / "model.step")
    volume = check_solid(cone)["volume"]
    shared = mesh_from_triangulation(triangulated_copy(cone))
    assert abs(shared.volume - volume) / volume > 0.01  # what model.glb would be without refining
    mesh = solid_mesh(cone, volume)
    assert abs(mesh.volume - volume) / volume <= VOLUME_TOLERANCE
    assert mesh.meshing is not None and mesh.meshing["angular_deflection_rad"] < 0.4
    assert len(mesh.triangles) > len(shared.triangles)
    header = json.loads(_json_chunk((samples[CASES[1]] / "model.glb").read_bytes()))
    assert header["asset"]["extras"]["angular_deflection_rad"] == mesh.meshing["angular_deflection_rad"]
    plate = read_step(samples[CASES[3]] / "model.step")  # most parts keep the shared triangulation
    plate_mesh, plate_shared = solid_mesh(plate, check_solid(plate)["volume"]), triangulated_copy(plate)
    np.testing.assert_array_equal(plate_mesh.vertices, mesh_from_triangulation(plate_shared).vertices)
    assert plate_mesh.meshing is not None and plate_mesh.meshing["angular_deflection_rad"] == 0.4


def test_refining_stops_when_halving_the_deflections_barely_cuts_the_error(monkeypatch):
    # a knob whose knurl leaves the mesh 1.36 % short, then 1.00 % after one halving (1.36x, not the ~4x a curved
    # face's chordal error falls): refining on to 117K triangles (5 s) only reached 0.68 %
    import cadforge.geometry.mesh as mesh_module

    solid = get_template("knob").generate(1506347974).build()
    volume = check_solid(solid)["volume"]
    made = []
    real = mesh_module.mesh_from_triangulation

    def counted(*args, **kwargs):
        made.append(real(*args, **kwargs))
        return made[-1]

    monkeypatch.setattr(mesh_module, "mesh_from_triangulation", counted)
    mesh = solid_mesh(solid, volume)
    errors = [abs(m.volume - volume) / volume for m in made]
    assert len(made) == 2 and errors[0] > VOLUME_TOLERANCE and errors[1] * 1.5 > errors[0]
    assert mesh.triangles.shape == made[-1].triangles.shape and len(mesh.triangles) < 20_000
    assert mesh.meshing is not None and mesh.meshing["angular_deflection_rad"] == pytest.approx(0.2)


def test_metadata_lists_and_hashes_the_mesh(samples):
    import hashlib

    import jsonschema

    from cadforge.cad.feature_tree import load_schema

    folder = samples[CASES[3]]
    meta = json.loads((folder / "metadata.json").read_text())
    digest = hashlib.sha256((folder / "model.glb").read_bytes()).hexdigest()
    listed = {f["path"]: f for f in meta["files"]}
    assert listed["model.glb"]["sha256"] == digest == meta["hashes"]["mesh"]
    assert listed["model.glb"]["bytes"] == (folder / "model.glb").stat().st_size
    assert meta["timings"]["mesh"] >= 0 and "triangulate" in meta["timings"]
    jsonschema.validate(meta, load_schema("metadata"))
    del meta["hashes"]["mesh"]
    with pytest.raises(jsonschema.ValidationError, match="mesh"):
        jsonschema.validate(meta, load_schema("metadata"))


def test_reversed_faces_keep_the_outward_winding():
    cut = cq.Workplane().box(20, 20, 10).faces(">Z").workplane().hole(8).val()
    shape = cut.wrapped.Reversed()  # every face flips: outward triangles must turn inward (negative volume)
    for topo, sign in ((cut.wrapped, 1.0), (shape, -1.0)):
        mesh = mesh_from_triangulation(triangulated_copy(topo))
        closed = _closed(trimesh.Trimesh(mesh.vertices, mesh.triangles, process=False))
        assert closed.is_watertight
        assert math.isclose(sign * closed.volume, 20 * 20 * 10 - math.pi * 4 ** 2 * 10, rel_tol=0.01)


def test_unmeshed_shape_is_refused():
    with pytest.raises(ValueError, match="no triangulation"):
        mesh_from_triangulation(cq.Workplane().box(1, 2, 3).val().wrapped)


def test_glb_header_roundtrips_through_trimesh_bytes():
    mesh = mesh_from_triangulation(triangulated_copy(cq.Workplane().sphere(5).val()))
    loaded = trimesh.load(io.BytesIO(glb_bytes(mesh)), file_type="glb", process=False)
    geometry = next(iter(loaded.geometry.values()))
    np.testing.assert_array_equal(geometry.vertices, mesh.vertices.astype(np.float64))
    np.testing.assert_array_equal(geometry.faces, mesh.triangles)
    assert _closed(geometry).is_watertight  # the pole fans, whose corners coincide, were dropped


def test_view_conventions_describe_the_renderer():
    from cadforge.geometry.view_set import (
        VIEW_CONVENTIONS,
        VIEW_IMAGE_SIZE,
        VIEW_LINE_WIDTH,
        VIEW_MARGIN,
        VIEW_NAMES,
        view_conventions,
    )
    from cadforge.geometry.views import _view_frame, render_views

    assert json.loads(json.dumps(VIEW_CONVENTIONS)) == VIEW_CONVENTIONS
    defaults = inspect.signature(render_views).parameters
    assert defaults["margin"].default == VIEW_MARGIN == VIEW_CONVENTIONS["framing"]["margin"]
    assert defaults["line_width"].default == VIEW_LINE_WIDTH
    assert defaults["size"].default == VIEW_IMAGE_SIZE == VIEW_CONVENTIONS["image"]["width"]
    assert VIEW_CONVENTIONS["projection"].startswith("orthographic")
    assert view_conventions(128)["image"]["height"] == 128
    views = VIEW_CONVENTIONS["views"]
    assert [v["file"] for v in views] == [f"images/canonical/{n}" for n in VIEW_NAMES]
    for view in views:
        x, y, d = _view_frame(tuple(view["direction"]), tuple(view["up"]))
        np.testing.assert_allclose(view["image_x"], x, atol=1e-8)
        np.testing.assert_allclose(view["image_y"], y, atol=1e-8)
        np.testing.assert_allclose(view["camera_direction"], d, atol=1e-8)
