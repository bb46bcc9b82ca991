"""Kernel helpers for face-placed features: the ProjectedOrigin face workplane and profiles laid on it."""

from __future__ import annotations

import cadquery as cq
import pytest

from cadforge.cad.kernel import Profile, face_workplane, on_plane, prism, require_planar, shifted, through_length
from cadforge.cad.selectors import named_face
from cadforge.errors import BuildError


def _box(x: float, y: float, z: float, at: tuple[float, float, float] = (0, 0, 0)) -> cq.Solid:
    return cq.Solid.makeBox(x, y, z, cq.Vector(at[0] - x / 2, at[1] - y / 2, at[2]))


def _tuple(v: cq.Vector) -> tuple[float, float, float]:
    return tuple(round(c, 9) + 0.0 for c in v.toTuple())  # type: ignore[return-value]


def test_top_face_workplane_keeps_global_xy():
    # an off-centre box: the workplane origin is the global origin projected, not the face centre
    top = named_face(_box(20, 10, 4, at=(30, -7, 1)), "top_face")
    plane = face_workplane(top)
    assert _tuple(plane.origin) == (0, 0, 5)
    assert _tuple(plane.xDir) == (1, 0, 0) and _tuple(plane.zDir) == (0, 0, 1)
    assert _tuple(plane.toWorldCoords((30, -7))) == (30, -7, 5)


def test_offset_moves_the_workplane_along_the_outward_normal():
    bottom = named_face(_box(20, 10, 4, at=(0, 0, 1)), "bottom_face")
    plane = face_workplane(bottom, offset=2)
    assert _tuple(plane.origin) == (0, 0, -1)
    assert _tuple(plane.zDir) == (0, 0, -1)
    assert _tuple(plane.yDir) == (0, -1, 0)  # CadQuery's convention: x stays +X, so y runs along -Y


def test_side_face_workplane_follows_cadquery():
    right = named_face(_box(20, 10, 4), "right_face")
    plane = face_workplane(right)
    assert _tuple(plane.origin) == (10, 0, 0)
    assert _tuple(plane.xDir) == (0, 1, 0)  # Z x normal
    assert _tuple(plane.yDir) == (0, 0, 1)
    reference = cq.Workplane().add(_box(20, 10, 4)).faces(">X").workplane().plane
    assert _tuple(reference.origin) == _tuple(plane.origin)
    assert _tuple(reference.xDir) == _tuple(plane.xDir)


def test_a_curved_face_has_no_workplane():
    side = cq.Solid.makeCylinder(3, 5).Faces()
    curved = next(f for f in side if f.geomType() == "CYLINDER")
    with pytest.raises(BuildError, match="hole: the selected face is a cylinder, not a plane"):
        face_workplane(curved, where="hole")
    assert require_planar(named_face(_box(2, 2, 2), "top_face"), "x").geomType() == "PLANE"


def _xy_square(size: float, at: tuple[float, float] = (0, 0)) -> Profile:
    face = cq.Sketch().rect(size, size)._faces.Faces()[0].translate(cq.Vector(at[0], at[1], 0))
    return Profile(cq.Plane.named("XY"), face)


def test_a_profile_on_another_plane_is_carried_keeping_its_coordinates():
    plane = face_workplane(named_face(_box(40, 40, 6), "top_face"))
    carried = on_plane(_xy_square(4, at=(5, -3)), plane)
    assert _tuple(carried.face.Center()) == (5, -3, 6)
    assert carried.plane is plane


def test_a_profile_already_on_the_face_plane_is_kept():
    plane = face_workplane(named_face(_box(40, 40, 6), "top_face"))
    lifted = _xy_square(4, at=(5, -3)).face.translate(cq.Vector(0, 0, 6))
    own = Profile(cq.Plane(origin=(5, -3, 6), xDir=(0, 1, 0), normal=(0, 0, 1)), lifted)  # same plane, other axes
    kept = on_plane(own, plane)
    assert _tuple(kept.face.Center()) == (5, -3, 6)


def test_shifted_and_prism():
    plane = face_workplane(named_face(_box(40, 40, 6), "top_face"))
    moved = shifted(on_plane(_xy_square(4), plane), 3, 2)
    assert _tuple(moved.face.Center()) == (3, 2, 6)
    solid = prism(moved.face, -plane.zDir, -1, 3)
    bb = solid.BoundingBox()
    assert (bb.zmin, bb.zmax) == pytest.approx((4, 7))
    assert solid.Volume() == pytest.approx(48)
    with pytest.raises(BuildError, match="extrusion length must be positive"):
        prism(moved.face, plane.zDir, 0, 0)


def test_through_length_crosses_the_solid():
    box = _box(30, 20, 10)
    assert through_length(box) >= 2 * (30**2 + 20**2 + 10**2) ** 0.5
