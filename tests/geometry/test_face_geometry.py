"""The one pass of face/edge geometry (cadforge.geometry.face_geometry), the bulk triangulation reader
(cadforge.geometry.face_meshes) and the consumers' sharing of them, on real OpenCASCADE shapes."""

from __future__ import annotations

import json

import cadquery as cq
import numpy as np
import pytest
from OCP.BRep import BRep_Tool
from OCP.TopLoc import TopLoc_Location

from cadforge.cad.validity import topology_counts
from cadforge.geometry.brep_records import brep_records
from cadforge.geometry.face_geometry import solid_geometry
from cadforge.geometry.face_meshes import face_triangulations, read_triangulation
from cadforge.geometry.pointcloud import _face_areas, face_map, sample_surface
from cadforge.geometry.tessellation import triangulated_copy


def _shapes():
    return {
        "plate_holes": (cq.Workplane().box(60, 40, 8).edges("|Z").fillet(4)
                        .faces(">Z").workplane().rarray(40, 20, 2, 2).hole(5).val()),
        "sphere": cq.Workplane().sphere(5).val(),  # degenerated edges at the poles
        "cone": cq.Solid.makeCone(5, 0, 8),
        "boss": cq.Workplane().box(40, 40, 10).faces(">Z").workplane().circle(6).extrude(5).val(),
        "loft": cq.Workplane().rect(10, 10).workplane(offset=8).circle(4).loft().val(),
    }


SHAPES = _shapes()


@pytest.mark.parametrize("name", sorted(SHAPES))
def test_one_pass_matches_what_each_consumer_computed(name):
    shape = SHAPES[name]
    geo = solid_geometry(shape)
    faces = face_map(shape)
    assert [f.index for f in geo.faces] == list(range(len(faces)))
    assert all(g.face.IsSame(f) for g, f in zip(geo.faces, faces))
    np.testing.assert_array_equal(np.abs([g.area for g in geo.faces]), _face_areas(faces))
    assert geo.topology_counts() == topology_counts(shape)
    assert geo.solids == len(shape.Solids()) and geo.shells == len(shape.Shells())
    assert len(geo.edges) == len(list(shape._entities("Edge")))
    box, ref = geo.bounding_box, shape.BoundingBox()
    assert (box.xmin, box.ymin, box.zmin, box.xmax, box.ymax, box.zmax) == (
        ref.xmin, ref.ymin, ref.zmin, ref.xmax, ref.ymax, ref.zmax)
    assert geo.matches(shape) and not geo.matches(SHAPES["cone" if name != "cone" else "sphere"])


@pytest.mark.parametrize("name", sorted(SHAPES))
def test_bulk_triangulations_equal_the_node_by_node_read(name):
    meshed = triangulated_copy(SHAPES[name])
    faces = face_map(meshed)
    fast = face_triangulations(meshed, faces)
    for face, got in zip(faces, fast):
        ref = read_triangulation(BRep_Tool.Triangulation_s(face, TopLoc_Location()))
        assert got is not None and ref.uv is not None and got.uv is not None
        assert got.nodes.tobytes() == ref.nodes.tobytes()
        assert got.uv.tobytes() == ref.uv.tobytes()
        assert np.array_equal(got.triangles, ref.triangles)


def test_face_without_triangulation_gives_none():
    shape = SHAPES["boss"]
    assert face_triangulations(shape.wrapped, face_map(shape)) == [None] * len(shape.Faces())


@pytest.mark.parametrize("name", ["plate_holes", "boss", "loft"])
def test_shared_pass_gives_the_same_outputs(name):
    shape = SHAPES[name]
    geo = solid_geometry(shape)
    meshed = triangulated_copy(shape)
    assert json.dumps(brep_records(shape, geo)) == json.dumps(brep_records(shape))
    a = sample_surface(shape, 512, seed=3, meshed=meshed, geometry=geo)
    b = sample_surface(shape, 512, seed=3)
    for key in ("points", "normals", "face_ids"):
        assert getattr(a, key).tobytes() == getattr(b, key).tobytes()


def test_holes_points_stay_on_their_trimmed_faces():
    """Candidates far from every circular chord skip the classifier: none may land inside a hole."""
    shape = SHAPES["plate_holes"]
    cloud = sample_surface(shape, 4096, seed=5)
    pts = cloud.points.astype(np.float64)
    for cx in (-20.0, 20.0):
        for cy in (-10.0, 10.0):
            assert (np.hypot(pts[:, 0] - cx, pts[:, 1] - cy) >= 2.5 - 1e-5).all()
    boss = sample_surface(SHAPES["boss"], 4096, seed=5).points.astype(np.float64)
    top_of_base = np.abs(boss[:, 2] - 5.0) < 1e-9  # the base's top face keeps out of the boss's footprint
    assert (np.hypot(boss[top_of_base, 0], boss[top_of_base, 1]) >= 6.0 - 1e-5).all()
