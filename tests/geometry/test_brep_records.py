"""Tests for cadforge.geometry.brep_records on real OpenCASCADE shapes (no mocks)."""

from __future__ import annotations

import copy
import json
import math

import cadquery as cq
import pytest
from jsonschema import Draft202012Validator

from cadforge.geometry.brep_records import brep_records, load_brep_schema, validate_brep_records


def _box():
    return cq.Workplane().box(10, 20, 30).val()


def _plate_with_hole():
    # 40 x 40 x 10 plate, through hole of diameter 8 (radius 4) on the Z axis.
    return cq.Workplane().box(40, 40, 10).faces(">Z").workplane().hole(8).val()


def _l_shape():
    pts = [(0, 0), (20, 0), (20, 5), (5, 5), (5, 20), (0, 20)]
    return cq.Workplane().polyline(pts).close().extrude(10).val()


def _filleted_box():
    return cq.Workplane().box(20, 20, 20).edges("|Z").fillet(3).val()


def _part():
    return (cq.Workplane().box(60, 40, 10).edges("|Z").fillet(4)
            .faces(">Z").workplane().rarray(40, 20, 2, 2).hole(5).val())


SHAPES = {
    "box": _box,
    "plate_hole": _plate_with_hole,
    "l_shape": _l_shape,
    "filleted_box": _filleted_box,
    "part": _part,
    "sphere": lambda: cq.Workplane().sphere(5).val(),
    "cone": lambda: cq.Solid.makeCone(5, 0, 10),
    "torus": lambda: cq.Solid.makeTorus(10, 2),
    "pocket": lambda: (cq.Workplane().box(40, 40, 10).faces(">Z").workplane()
                       .rect(10, 10).cutBlind(-4).val()),
    "loft": lambda: cq.Workplane().rect(10, 10).workplane(offset=10).circle(4).loft().val(),
    "open_face": lambda: cq.Face.makePlane(10, 10),
}


def _by_kind(doc, kind, **match):
    return [r for r in doc[kind] if all(r[k] == v for k, v in match.items())]


@pytest.fixture(scope="module")
def docs():
    return {name: (make(), brep_records(make())) for name, make in SHAPES.items()}


def test_schema_is_valid_draft_2020_12():
    schema = load_brep_schema()
    assert schema["$schema"] == "https://json-schema.org/draft/2020-12/schema"
    Draft202012Validator.check_schema(schema)


@pytest.mark.parametrize("name", sorted(SHAPES))
def test_counts_schema_and_numbering(docs, name):
    shape, doc = docs[name]
    validate_brep_records(doc)
    assert doc["counts"]["faces"] == len(shape.Faces()) == len(doc["faces"])
    # cadquery's Edges() skips degenerated edges (sphere poles, cone apex);
    # the records keep them, numbered like every edge in TopExp.MapShapes.
    kept = [e for e in doc["edges"] if not e["is_degenerated"]]
    assert doc["counts"]["edges"] == len(doc["edges"])
    assert len(kept) == len(shape.Edges())
    assert doc["counts"]["edges"] == len(list(shape._entities("Edge")))
    assert doc["counts"]["vertices"] == len(shape.Vertices()) == len(doc["vertices"])
    assert doc["counts"]["shells"] == len(shape.Shells())
    assert doc["counts"]["solids"] == len(shape.Solids())
    # cadquery lists sub-shapes in TopExp.MapShapes order: ids must match it.
    for face, rec in zip(shape.Faces(), doc["faces"]):
        assert rec["area"] == pytest.approx(face.Area(), rel=1e-6)
    for edge, rec in zip(shape.Edges(), kept):
        assert rec["length"] == pytest.approx(edge.Length(), rel=1e-6, abs=1e-9)
    for vert, rec in zip(shape.Vertices(), doc["vertices"]):
        assert rec["point"] == pytest.approx(list(vert.toTuple()), abs=1e-7)
    # every edge use in a loop is reflected in the edge's face list
    for f in doc["faces"]:
        for loop in f["loops"]:
            for eid in loop["edge_ids"]:
                assert f["id"] in doc["edges"][eid]["faces"]
    assert json.loads(json.dumps(doc, allow_nan=False)) == doc


def test_box(docs):
    shape, doc = docs["box"]
    faces = doc["faces"]
    assert [f["surface_type"] for f in faces] == ["plane"] * 6
    normals = sorted(tuple(f["normal"]) for f in faces)
    expected = sorted(tuple(s * (i == k) + 0.0 for k in range(3))
                      for i in range(3) for s in (1.0, -1.0))
    assert normals == expected
    for f in faces:
        assert math.isclose(sum(c * c for c in f["normal"]), 1.0)
        c, n = cq.Vector(*f["centroid"]), cq.Vector(*f["normal"])
        assert shape.isInside(c - n * 0.01) and not shape.isInside(c + n * 0.01)
        assert f["radius"] is None and f["axis"] is None
        assert len(f["loops"]) == 1 and f["loops"][0]["outer"]
        assert len(f["loops"][0]["edge_ids"]) == 4
    assert sum(f["area"] for f in faces) == pytest.approx(shape.Area())
    assert sum(f["area"] for f in faces) == pytest.approx(2 * (200 + 300 + 600))
    assert len(doc["edges"]) == 12
    for e in doc["edges"]:
        assert e["curve_type"] == "line"
        assert e["convexity"] == "convex"
        assert len(e["faces"]) == 2
        assert not e["is_seam"] and not e["is_degenerated"]
        assert e["vertices"][0] != e["vertices"][1]
    assert sorted(e["length"] for e in doc["edges"]) == [10.0] * 4 + [20.0] * 4 + [30.0] * 4


def test_mirrored_shape_keeps_outward_normals_and_convexity():
    shape = _l_shape().mirror("YZ")
    doc = brep_records(shape)
    assert [e["convexity"] for e in doc["edges"]].count("concave") == 1
    box = _box().mirror("XY")
    for f in brep_records(box)["faces"]:
        c, n = cq.Vector(*f["centroid"]), cq.Vector(*f["normal"])
        assert box.isInside(c - n * 0.01) and not box.isInside(c + n * 0.01)


def test_plate_with_through_hole(docs):
    _, doc = docs["plate_hole"]
    cyl = _by_kind(doc, "faces", surface_type="cylinder")
    assert len(cyl) == 1  # OCCT makes one periodic cylindrical face with a seam
    assert cyl[0]["radius"] == pytest.approx(4.0)
    assert cyl[0]["normal"] is None
    assert cyl[0]["area"] == pytest.approx(2 * math.pi * 4 * 10)
    assert cyl[0]["axis"]["origin"][:2] == pytest.approx([0, 0])
    assert [abs(c) for c in cyl[0]["axis"]["direction"]] == pytest.approx([0, 0, 1])
    circles = _by_kind(doc, "edges", curve_type="circle")
    assert len(circles) == 2
    for e in circles:
        assert e["length"] == pytest.approx(2 * math.pi * 4)
        assert e["convexity"] == "convex"  # the rim of a hole: 90 deg of material
        assert cyl[0]["id"] in e["faces"] and len(e["faces"]) == 2
        assert e["vertices"][0] == e["vertices"][1]  # closed edge
    seams = _by_kind(doc, "edges", is_seam=True)
    assert len(seams) == 1
    assert seams[0]["convexity"] == "seam" and seams[0]["faces"] == [cyl[0]["id"]]
    (loop,) = cyl[0]["loops"]
    assert loop["edge_ids"].count(seams[0]["id"]) == 2  # both seam orientations
    top = [f for f in doc["faces"] if f["normal"] == [0.0, 0.0, 1.0]][0]
    assert sorted(lp["outer"] for lp in top["loops"]) == [False, True]


def test_boss_base_is_concave_and_top_rim_convex():
    shape = (cq.Workplane().box(40, 40, 10).faces(">Z").workplane()
             .circle(5).extrude(5).val())
    doc = brep_records(shape)
    circles = {e["vertices"][0]: e for e in _by_kind(doc, "edges", curve_type="circle")}
    by_z = {doc["vertices"][v]["point"][2]: e["convexity"] for v, e in circles.items()}
    assert by_z == {5.0: "concave", 10.0: "convex"}


def test_l_shape_has_exactly_one_concave_edge(docs):
    _, doc = docs["l_shape"]
    concave = _by_kind(doc, "edges", convexity="concave")
    assert len(concave) == 1
    pts = [doc["vertices"][v]["point"] for v in concave[0]["vertices"]]
    assert sorted(p[2] for p in pts) == [0.0, 10.0]
    assert all(p[:2] == [5.0, 5.0] for p in pts)
    assert len(_by_kind(doc, "edges", convexity="convex")) == len(doc["edges"]) - 1


def test_pocket_floor_and_corners_are_concave(docs):
    _, doc = docs["pocket"]
    assert len(_by_kind(doc, "edges", convexity="concave")) == 8
    assert len(_by_kind(doc, "edges", convexity="convex")) == 16


def test_filleted_box_has_smooth_fillet_boundaries(docs):
    _, doc = docs["filleted_box"]
    types = {f["id"]: f["surface_type"] for f in doc["faces"]}
    cyl = [f for f in doc["faces"] if f["surface_type"] == "cylinder"]
    assert len(cyl) == 4 and all(f["radius"] == pytest.approx(3.0) for f in cyl)
    boundaries = [e for e in doc["edges"]
                  if sorted(types[i] for i in e["faces"]) == ["cylinder", "plane"]
                  and e["curve_type"] == "line"]
    assert len(boundaries) == 8
    assert all(e["convexity"] == "smooth" for e in boundaries)
    # top/bottom rims (lines and fillet arcs) stay convex
    rims = [e for e in doc["edges"] if e["convexity"] == "convex"]
    assert len(rims) == 16
    assert {e["curve_type"] for e in rims} == {"line", "circle"}
    assert not _by_kind(doc, "edges", convexity="concave")


def test_sphere_cone_torus(docs):
    _, sphere = docs["sphere"]
    (f,) = sphere["faces"]
    assert f["surface_type"] == "sphere" and f["radius"] == pytest.approx(5.0)
    assert f["area"] == pytest.approx(4 * math.pi * 25)
    assert f["centroid"] == pytest.approx([0, 0, 0], abs=1e-6)
    degen = _by_kind(sphere, "edges", is_degenerated=True)
    assert len(degen) == 2
    assert all(e["length"] == 0.0 and e["convexity"] == "seam" for e in degen)
    assert len(_by_kind(sphere, "edges", is_seam=True)) == 1

    _, cone = docs["cone"]
    (c,) = _by_kind(cone, "faces", surface_type="cone")
    assert c["radius"] is None and c["axis"]["direction"] == [0.0, 0.0, 1.0]
    (base,) = _by_kind(cone, "edges", curve_type="circle")
    assert base["convexity"] == "convex"

    _, torus = docs["torus"]
    (t,) = torus["faces"]
    assert t["surface_type"] == "torus"
    assert (t["radius"], t["minor_radius"]) == pytest.approx((10.0, 2.0))
    assert all(e["convexity"] == "seam" for e in torus["edges"])


def test_open_face_has_boundary_edges(docs):
    _, doc = docs["open_face"]
    assert doc["counts"]["shells"] == 0 and doc["counts"]["solids"] == 0
    assert [e["convexity"] for e in doc["edges"]] == ["boundary"] * 4


def test_input_types():
    wp = cq.Workplane().box(1, 2, 3)
    ref = json.dumps(brep_records(wp.val()))
    assert json.dumps(brep_records(wp)) == ref
    assert json.dumps(brep_records(wp.val().wrapped)) == ref
    with pytest.raises(TypeError):
        brep_records("not a shape")


def test_deterministic(docs):
    shape, doc = docs["part"]
    assert json.dumps(brep_records(shape)) == json.dumps(brep_records(shape))
    assert json.dumps(brep_records(_part())) == json.dumps(doc)


@pytest.mark.parametrize(
    "corrupt, path",
    [
        (lambda d: d["faces"][2].__setitem__("normal", [1.0, 0.0]), "faces[2].normal"),
        (lambda d: d["edges"][1].__setitem__("convexity", "sharp"), "edges[1].convexity"),
        (lambda d: d["faces"][0].__setitem__("surface_type", "nurbs"), "faces[0].surface_type"),
        (lambda d: d["vertices"][3].pop("point"), "vertices[3]"),
        (lambda d: d["counts"].__setitem__("faces", -1), "counts.faces"),
        (lambda d: d.__setitem__("schema_version", "2.0"), "schema_version"),
        (lambda d: d["counts"].__setitem__("edges", 99), "counts.edges"),
        (lambda d: d["edges"][0].__setitem__("faces", [0, 999]), "edges[0].faces"),
        (lambda d: d["faces"][1].__setitem__("id", 7), "faces[1].id"),
    ],
)
def test_corrupted_doc_names_field(docs, corrupt, path):
    doc = copy.deepcopy(docs["box"][1])
    corrupt(doc)
    with pytest.raises(ValueError) as exc:
        validate_brep_records(doc)
    assert str(exc.value).startswith(path), str(exc.value)
