"""The face and edge selectors of result handles (cadforge.cad.selectors), on plain CadQuery solids."""

from __future__ import annotations

import math

import cadquery as cq
import pytest

from cadforge.cad.selectors import named_face, resolve_edges, resolve_faces
from cadforge.errors import SelectorError


def _box(x: float, y: float, z: float, at: tuple[float, float, float] = (0, 0, 0)) -> cq.Solid:
    """A box centred in X/Y on ``at``, rising from at.z."""
    return cq.Solid.makeBox(x, y, z, cq.Vector(at[0] - x / 2, at[1] - y / 2, at[2]))


def _drilled_plate() -> cq.Shape:
    plate = _box(60, 40, 5)
    holes = [cq.Solid.makeCylinder(2, 20, cq.Vector(px, 0, -5)) for px in (-20, 20)]
    return plate.cut(*holes).clean()


def _pocketed(before: cq.Shape, corner: float = 0.0) -> cq.Shape:
    sketch = cq.Sketch().rect(20, 10)
    if corner:
        sketch = sketch.reset().vertices().fillet(corner)
    floor = sketch._faces.Faces()[0].translate(cq.Vector(0, 0, 3))
    return before.cut(cq.Solid.extrudeLinear(floor.outerWire(), [], cq.Vector(0, 0, 5))).clean()


def test_top_face_is_the_farthest_planar_face_up():
    body = _box(40, 30, 10).fuse(cq.Solid.makeCylinder(5, 8, cq.Vector(10, 0, 10))).clean()
    top = resolve_faces(body, "top_face")
    assert len(top) == 1
    assert top[0].Center().z == pytest.approx(18)
    assert top[0].Area() == pytest.approx(math.pi * 25)


def test_named_faces_look_along_their_axes():
    box = _box(40, 30, 10, at=(5, -3, 2))
    expected = {"top_face": (2, 12.0), "bottom_face": (2, 2.0), "right_face": (0, 25.0), "left_face": (0, -15.0),
                "back_face": (1, 12.0), "front_face": (1, -18.0)}
    for name, (axis, level) in expected.items():
        (face,) = resolve_faces(box, name)
        assert face.Center().toTuple()[axis] == pytest.approx(level), name


def test_level_faces_tie_to_the_largest():
    small = _box(5, 5, 10, at=(-30, 0, 0))
    large = _box(20, 20, 10, at=(30, 0, 0))
    both = cq.Compound.makeCompound([small, large])
    assert named_face(both, "top_face").Area() == pytest.approx(400)


def test_a_face_not_facing_the_direction_is_no_candidate():
    # a cylinder lying along X has planar end discs facing +-X only: no top face
    lying = cq.Solid.makeCylinder(5, 20, cq.Vector(0, 0, 0), cq.Vector(1, 0, 0))
    with pytest.raises(SelectorError, match="top_face"):
        resolve_faces(lying, "top_face")
    (right,) = resolve_faces(lying, "right_face")
    assert right.Center().x == pytest.approx(20)


def test_curved_faces_are_never_named_faces():
    with pytest.raises(SelectorError, match=r"top_face: the solid has no planar face facing \+Z"):
        resolve_faces(cq.Solid.makeSphere(5), "top_face")


def test_top_outer_edges_are_the_outline_not_the_hole_rims():
    edges = resolve_edges(_drilled_plate(), "top_outer_edges")
    assert len(edges) == 4
    assert all(e.geomType() == "LINE" and e.Center().z == pytest.approx(5) for e in edges)


def test_top_outer_edges_follow_lines_and_arcs():
    clipped = _box(60, 34, 20).intersect(cq.Solid.makeCylinder(28, 30)).clean()
    edges = resolve_edges(clipped, "top_outer_edges")
    assert sorted(e.geomType() for e in edges) == ["CIRCLE"] * 2 + ["LINE"] * 2
    assert clipped.chamfer(0.5, None, edges).isValid()


def test_pocket_edges_are_every_edge_the_pocket_made():
    before = _drilled_plate()
    after = _pocketed(before)
    edges = resolve_edges(after, "pocket_edges", before)
    assert len(edges) == 12  # 4 on the rim, 4 round the floor, 4 wall corners; no hole rim
    assert sorted(round(e.Center().z, 6) for e in edges) == [3.0] * 4 + [4.0] * 4 + [5.0] * 4
    assert after.fillet(0.5, edges).isValid()


def test_pocket_edges_with_rounded_corners_can_be_filleted():
    before = _drilled_plate()
    after = _pocketed(before, corner=2.0)
    edges = resolve_edges(after, "pocket_edges", before)
    assert len(edges) == 16  # 8 on the rim, 8 round the floor; the 8 tangent wall seams bound no corner
    assert after.fillet(0.4, edges).isValid()


def test_pocket_edges_need_a_starting_solid_and_a_change():
    plate = _drilled_plate()
    with pytest.raises(SelectorError, match="pocket_edges: the feature started from no solid"):
        resolve_edges(plate, "pocket_edges", None)
    with pytest.raises(SelectorError, match="created no new edge"):
        resolve_edges(plate, "pocket_edges", plate)


def test_a_face_selector_where_edges_are_wanted_gives_the_face_edges():
    ring = cq.Solid.makeCylinder(10, 5).cut(cq.Solid.makeCylinder(4, 5)).clean()
    edges = resolve_edges(ring, "top_face")
    assert sorted(round(e.radius(), 6) for e in edges) == [4.0, 10.0]


def test_cadquery_selector_strings_pass_through():
    box = _box(40, 30, 10)
    assert len(resolve_edges(box, "|Z")) == 4
    assert len(resolve_faces(box, ">X")) == 1
    # CadQuery's indexed form orders the faces normal to Z along +Z: [0] the bottom, [1] the top
    assert [f.Center().z for f in resolve_faces(box, ">Z[0]") + resolve_faces(box, ">Z[1]")] == pytest.approx([0, 10])
    assert len(resolve_edges(_drilled_plate(), "%CIRCLE")) == 4


def test_a_selector_matching_nothing_is_named():
    with pytest.raises(SelectorError, match=r"faces\('%CYLINDER'\) matches no face"):
        resolve_faces(_box(4, 4, 4), "%CYLINDER")
    with pytest.raises(SelectorError, match=r"edges\('%CIRCLE'\) matches no edge"):
        resolve_edges(_box(4, 4, 4), "%CIRCLE")


def test_a_malformed_selector_is_named():
    with pytest.raises(SelectorError, match=r"faces\('>>Q'\) is not a valid CadQuery selector"):
        resolve_faces(_box(4, 4, 4), ">>Q")


def test_edge_names_are_not_face_selectors():
    with pytest.raises(SelectorError, match="top_outer_edges selects edges"):
        resolve_faces(_box(4, 4, 4), "top_outer_edges")


def test_further_names_stand_for_their_cadquery_strings():
    box = _box(40, 30, 10)
    assert len(resolve_edges(box, "vertical_edges")) == 4
    assert all(e.Center().z == pytest.approx(10) for e in resolve_edges(box, "top_edges"))
    with pytest.raises(SelectorError, match=r"edges\('circular_edges'\) matches no edge"):
        resolve_edges(box, "circular_edges")
    with pytest.raises(SelectorError, match="vertical_edges selects edges"):
        resolve_faces(box, "vertical_edges")


def test_seam_and_smooth_edges_are_never_selected():
    plate = _drilled_plate()
    assert len(cq.Workplane().add(plate).edges("|Z").vals()) == 6  # CadQuery counts each hole's seam
    edges = resolve_edges(plate, "|Z")
    assert len(edges) == 4
    assert plate.fillet(1.0, edges).isValid()
    with pytest.raises(SelectorError, match="matches only seam or smooth edges"):
        resolve_edges(cq.Solid.makeCylinder(3, 5), "|Z")
    slotted = _box(60, 40, 5).cut(cq.Workplane().slot2D(20, 6).extrude(5).val()).clean()
    assert len(cq.Workplane().add(slotted).edges("|Z").vals()) == 8
    assert len(resolve_edges(slotted, "|Z")) == 4  # the slot's tangent wall joints are left out
