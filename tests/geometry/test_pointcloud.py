"""Tests for cadforge.geometry.pointcloud on real OpenCASCADE shapes (no mocks)."""

from __future__ import annotations

import math
import os

import cadquery as cq
import numpy as np
import pytest
from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeVertex
from OCP.BRepClass3d import BRepClass3d_SolidClassifier
from OCP.BRepExtrema import BRepExtrema_DistShapeShape
from OCP.BRepMesh import BRepMesh_IncrementalMesh
from OCP.BRepTools import BRepTools
from OCP.GeomAbs import GeomAbs_Cone
from OCP.gp import gp_Pnt
from OCP.TopAbs import TopAbs_IN, TopAbs_OUT

from cadforge.geometry.pointcloud import (
    PointCloud,
    _allocate,
    _face_areas,
    _FaceEval,
    face_map,
    sample_surface,
    write_pointcloud_npz,
)

N = 2048


def _shapes():
    return {
        "box_hole": cq.Workplane().box(20, 10, 5).faces(">Z").workplane().hole(3).val(),
        "fillet_box": cq.Workplane().box(20, 10, 5).edges().fillet(1).val(),
        "sphere": cq.Workplane().sphere(5).val(),
        "torus": cq.Solid.makeTorus(10, 2),
        "loft": cq.Workplane().rect(10, 10).workplane(offset=8).circle(4).loft().val(),
    }


SHAPES = _shapes()
CLOUDS = {name: sample_surface(shape, N, seed=0) for name, shape in SHAPES.items()}


def _diag(shape) -> float:
    return shape.BoundingBox().DiagonalLength


@pytest.mark.parametrize("name", sorted(SHAPES))
def test_shapes_dtypes_and_unit_normals(name):
    cloud = CLOUDS[name]
    assert isinstance(cloud, PointCloud) and len(cloud) == N
    assert cloud.points.shape == (N, 3) and cloud.points.dtype == np.float32
    assert cloud.normals.shape == (N, 3) and cloud.normals.dtype == np.float32
    assert cloud.face_ids.shape == (N,) and cloud.face_ids.dtype == np.int32
    assert np.isfinite(cloud.points).all() and np.isfinite(cloud.normals).all()
    np.testing.assert_allclose(np.linalg.norm(cloud.normals, axis=1), 1.0, atol=1e-5)


@pytest.mark.parametrize("name", sorted(SHAPES))
def test_points_on_their_faces(name):
    shape, cloud = SHAPES[name], CLOUDS[name]
    faces = face_map(shape)
    tol = 1e-6 * _diag(shape)
    for i in range(0, N, 4):  # every 4th point keeps the suite fast
        vertex = BRepBuilderAPI_MakeVertex(gp_Pnt(*map(float, cloud.points[i]))).Vertex()
        dist = BRepExtrema_DistShapeShape(vertex, faces[cloud.face_ids[i]])
        assert dist.IsDone() and dist.Value() < tol, (i, dist.Value())


def test_points_on_exact_analytic_surfaces():
    sphere = CLOUDS["sphere"].points.astype(np.float64)
    np.testing.assert_allclose(np.linalg.norm(sphere, axis=1), 5.0, atol=1e-5)
    torus = CLOUDS["torus"].points.astype(np.float64)
    ring = np.hypot(torus[:, 0], torus[:, 1]) - 10.0
    np.testing.assert_allclose(np.hypot(ring, torus[:, 2]), 2.0, atol=1e-5)
    hole = CLOUDS["box_hole"]  # no point inside the drilled hole's footprint off the wall
    pts = hole.points.astype(np.float64)
    radial = np.hypot(pts[:, 0], pts[:, 1])
    assert (radial >= 1.5 - 1e-5).all()


@pytest.mark.parametrize("name", sorted(SHAPES))
def test_faces_with_area_get_points_and_counts_follow_area(name):
    shape, cloud = SHAPES[name], CLOUDS[name]
    faces = face_map(shape)
    areas = _face_areas(faces)
    counts = np.bincount(cloud.face_ids, minlength=len(faces))
    assert cloud.face_ids.min() >= 0 and cloud.face_ids.max() < len(faces)
    assert counts.sum() == N
    assert (counts[areas > 0.01 * areas.sum()] > 0).all()
    np.testing.assert_array_less(np.abs(counts - areas / areas.sum() * N), 1.0 + 1e-9)
    assert (np.diff(cloud.face_ids) >= 0).all()  # ordered by face id


@pytest.mark.parametrize("name", ["box_hole", "fillet_box", "sphere", "torus", "loft"])
def test_normals_point_outward(name):
    shape, cloud = SHAPES[name], CLOUDS[name]
    if name in ("sphere", "fillet_box"):  # convex about the centre
        assert (np.einsum("ij,ij->i", cloud.normals, cloud.points) > 0).all()
    classifier = BRepClass3d_SolidClassifier(shape.wrapped)
    step = 1e-3 * _diag(shape)
    pts, nrm = cloud.points.astype(np.float64), cloud.normals.astype(np.float64)
    wrong = 0
    for i in range(0, N, 8):
        classifier.Perform(gp_Pnt(*(pts[i] + step * nrm[i])), 1e-7)
        outside = classifier.State() == TopAbs_OUT
        classifier.Perform(gp_Pnt(*(pts[i] - step * nrm[i])), 1e-7)
        wrong += not (outside and classifier.State() == TopAbs_IN)
    assert wrong <= 2  # only points within `step` of an edge may fail this probe


def test_torus_normals_match_geometry():
    pts = CLOUDS["torus"].points.astype(np.float64)
    centre = np.column_stack([pts[:, 0], pts[:, 1], np.zeros(len(pts))])
    centre[:, :2] *= (10.0 / np.hypot(pts[:, 0], pts[:, 1]))[:, None]
    expected = (pts - centre) / 2.0
    np.testing.assert_allclose(CLOUDS["torus"].normals, expected, atol=1e-4)


def test_determinism_and_seed():
    shape = SHAPES["box_hole"]
    a, b = sample_surface(shape, N, seed=0), sample_surface(shape, N, seed=0)
    for key in ("points", "normals", "face_ids"):
        assert getattr(a, key).tobytes() == getattr(CLOUDS["box_hole"], key).tobytes()
        assert getattr(a, key).tobytes() == getattr(b, key).tobytes()
    c = sample_surface(shape, N, seed=1)
    assert not np.array_equal(a.points, c.points)


def test_input_types_and_existing_mesh_do_not_matter():
    shape = cq.Workplane().box(20, 10, 5).faces(">Z").workplane().hole(3).val()
    BRepMesh_IncrementalMesh(shape.wrapped, 0.01, False, 0.1, False)  # a caller's finer mesh
    for variant in (shape, shape.wrapped, cq.Workplane().add(shape)):
        cloud = sample_surface(variant, N, seed=0)
        assert cloud.points.tobytes() == CLOUDS["box_hole"].points.tobytes()


def test_face_map_order_and_types():
    shape = SHAPES["box_hole"]
    faces = face_map(shape)
    assert len(faces) == 7 and face_map(shape.wrapped)[3].IsSame(faces[3])
    assert all(f.IsSame(g.wrapped) for f, g in zip(faces, shape.Faces()))


def test_allocate_rules():
    assert _allocate(np.array([1.0, 1.0, 1.0]), 4).tolist() == [2, 1, 1]  # tie -> low id
    counts = _allocate(np.array([100.0, 1e-6, 1e-6, 50.0]), 10)
    assert counts.sum() == 10 and counts.tolist() == [5, 1, 1, 3]
    assert _allocate(np.array([5.0, 1.0, 1.0]), 2).tolist() == [2, 0, 0]  # fewer points than faces
    assert _allocate(np.array([0.0, 0.0]), 3).tolist() == [2, 1]


def test_small_counts_and_sphere_pole_normals():
    cone = cq.Solid.makeCone(5, 0, 8)  # apex on the cone face
    cloud = sample_surface(cone, 3, seed=2)
    assert len(cloud) == 3 and sorted(set(cloud.face_ids.tolist())) == [0, 1]
    assert len(sample_surface(cone, 0)) == 0
    with pytest.raises(ValueError):
        sample_surface(cone, -1)
    sphere = face_map(cq.Workplane().sphere(1).val())[0]
    evaluator = _FaceEval(sphere)
    uv = np.array([[0.3, math.pi / 2], [1.0, -math.pi / 2], [2.0, 0.0]])  # poles, equator
    pts, nrm = evaluator.normals(uv, np.array([math.pi, 0.0]), np.array([2 * math.pi, math.pi]))
    np.testing.assert_allclose(np.linalg.norm(nrm, axis=1), 1.0, atol=1e-12)
    np.testing.assert_allclose(nrm, pts, atol=1e-5)  # outward on the unit sphere
    apex = [f for f in face_map(cone) if _FaceEval(f).kind == GeomAbs_Cone][0]
    ev = _FaceEval(apex)
    u0, u1, v0, v1 = BRepTools.UVBounds_s(apex)
    vs = v1 if abs(ev.eval(np.array([[0.0, v1]]))[0][0, 2] - 8) < 1e-9 else v0
    centre, span = np.array([(u0 + u1) / 2, (v0 + v1) / 2]), np.array([u1 - u0, v1 - v0])
    pts, nrm = ev.normals(np.array([[1.0, vs]]), centre, span)
    np.testing.assert_allclose(pts[0], [0, 0, 8], atol=1e-9)
    assert abs(np.linalg.norm(nrm[0]) - 1) < 1e-12 and nrm[0, 2] > 0.5


def test_write_npz_roundtrip(tmp_path):
    cloud = CLOUDS["loft"]
    path = tmp_path / "cloud.npz"
    write_pointcloud_npz(path, cloud)
    with np.load(path) as data:
        assert sorted(data.files) == ["face_ids", "normals", "points"]
        assert data["points"].dtype == np.float32 and data["normals"].dtype == np.float32
        assert data["face_ids"].dtype == np.int32
        np.testing.assert_array_equal(data["points"], cloud.points)
        np.testing.assert_array_equal(data["face_ids"], cloud.face_ids)
    write_pointcloud_npz(str(path), cloud, normals=False, face_ids=False)  # overwrite in place
    with np.load(path) as data:
        assert data.files == ["points"]
    assert os.listdir(tmp_path) == ["cloud.npz"]  # no temp files left behind


def test_uv_box_fallback_without_mesh():
    from cadforge.geometry.pointcloud import _sample_face

    shape = cq.Workplane().box(20, 10, 5).faces(">Z").workplane().hole(3).val()
    top = [f for f in face_map(shape) if abs(_FaceEval(f).eval(np.zeros((1, 2)))[0][0, 2] - 2.5) < 1e-9]
    pts, nrm = _sample_face(np.random.default_rng(0), top[0], 200)  # face carries no mesh
    assert pts.shape == (200, 3) and np.allclose(pts[:, 2], 2.5)
    assert (np.hypot(pts[:, 0], pts[:, 1]) >= 1.5 - 1e-9).all()
    assert (np.abs(pts[:, 0]) <= 10 + 1e-9).all() and (np.abs(pts[:, 1]) <= 5 + 1e-9).all()
    np.testing.assert_allclose(nrm, np.tile([0.0, 0.0, 1.0], (200, 1)), atol=1e-12)
