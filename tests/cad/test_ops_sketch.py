"""The dialect's sketches, workplanes and paths: declarations per the contract, profiles valid and placed by the conventions."""

from __future__ import annotations

import math

import cadquery as cq
import pytest

from cadforge.cad import ops_primitive as P
from cadforge.cad import ops_sketch as S
from cadforge.cad.kernel import extrude_profile
from cadforge.cad.targets import FaceOn
from cadforge.cad.validity import check_solid
from cadforge.cad.vocabulary import BY_METHOD
from cadforge.errors import BuildError

XY = cq.Plane.named("XY")
SKETCHES = {  # method: (keywords in order, profile_type, semantic)
    "sketch_polygon": (["plane", "points", "closed"], "polygon", "polygon_profile"),
    "sketch_rectangle": (["plane", "width", "height", "center", "angle"], "rectangle", "rectangle_profile"),
    "sketch_circle": (["plane", "radius", "segments", "center"], "circle", "circle_profile"),
    "sketch_rounded_rectangle": (["plane", "width", "height", "corner_radius", "center", "angle"], "rounded_rectangle",
                                 "rounded_rectangle_profile"),
    "sketch_annulus": (["plane", "outer_radius", "inner_radius", "center"], "annulus", "annulus_profile"),
    "sketch_regular_polygon": (["plane", "sides", "diameter", "center", "angle"], "regular_polygon", "regular_polygon_profile"),
    "sketch_slot": (["plane", "length", "width", "center", "angle"], "slot", "slot_profile"),
    "sketch_arc_profile": (["plane", "width", "height", "arc_height", "center"], "arc_profile", "arc_profile"),
    "sketch_spline": (["plane", "points"], "spline", "spline_profile"),
}
OTHERS = {  # method: (keywords, token, base, variable, returns, semantic)
    "workplane": (["plane", "offset"], "OP_WORKPLANE", "workplane", "workplane", "plane", "workplane"),
    "workplane_on_face": (["target", "offset"], "OP_WORKPLANE_ON_FACE", "workplane_on_face", "workplane", "plane", "face_workplane"),
    "sketch_on_face": (["target", "profile", "width", "height", "center", "centered"], "OP_SKETCH_ON_FACE", "face_sketch",
                       "sketch", "sketch", "face_sketch"),
    "path_polyline": (["plane", "points"], "OP_PATH_POLYLINE", "path_polyline", "path", "path", "sweep_path"),
    "path_bend": (["plane", "length_a", "length_b", "bend_radius"], "OP_PATH_BEND", "path_bend", "path", "path", "bent_path"),
    "path_arc": (["plane", "radius", "angle"], "OP_PATH_ARC", "path_arc", "path", "path", "arc_path"),
}


@pytest.mark.parametrize("method", sorted(SKETCHES))
def test_sketch_declaration_follows_the_contract(method):
    keywords, profile_type, semantic = SKETCHES[method]
    spec = BY_METHOD[method]
    assert [a.name for a in spec.args] == keywords
    if profile_type in ("polygon", "rectangle", "circle"):  # the real OP_SKETCH, told apart by profile_type
        assert (spec.token, spec.base) == ("OP_SKETCH", "sketch")
        assert spec.ir_fixed == {"profile_type": profile_type}
    else:  # cadforge's own profiles: OP_<METHOD>, id base the method, as the dialect names ops it has no row for
        assert (spec.token, spec.base, spec.ir_fixed) == (f"OP_{method.upper()}", method, {})
    assert (spec.variable, spec.role, spec.returns) == ("sketch", "profile_definition", "sketch")
    assert spec.semantic == semantic
    assert spec.arg("plane").default == "XY"


@pytest.mark.parametrize("method", sorted(OTHERS))
def test_workplane_and_path_declarations_follow_the_contract(method):
    keywords, token, base, variable, returns, semantic = OTHERS[method]
    spec = BY_METHOD[method]
    assert [a.name for a in spec.args] == keywords
    assert (spec.token, spec.base, spec.variable, spec.returns, spec.semantic, spec.role) == (
        token, base, variable, returns, semantic, "profile_definition")


def test_sketch_on_face_ir_extra_writes_the_defaults_left_out():
    extra = BY_METHOD["sketch_on_face"].ir_extra
    assert extra is not None
    assert extra({"profile": "rectangle", "width": 1, "height": 2}) == {"center": [0, 0], "centered": True}
    assert extra({"center": [1, 2], "centered": False}) == {}


def _area(profile):
    return profile.face.Area()


def _solid(profile, height=3.0):
    solid = extrude_profile(profile, height)
    report = check_solid(solid)
    assert report["ok"], report["message"]
    return solid


# outlines of the kinds the real extruded-profile programs write (stepped, tabbed, trapezoid, chamfered octagon)
@pytest.mark.parametrize("points, area", [
    ([(-25.0, -23.0), (25.0, -23.0), (17.0, 23.0), (-17.0, 23.0)], (50 + 34) / 2 * 46),
    ([(-20.0, -10.0), (20.0, -10.0), (20.0, 12.0), (8.0, 12.0), (8.0, 4.0), (-10.0, 4.0), (-10.0, 14.0), (-20.0, 14.0)],
     40 * 14 + 10 * 10 + 12 * 8),  # body, left tab, right tab
    ([(-22.0, -30.0), (22.0, -30.0), (28.0, -24.0), (28.0, 24.0), (22.0, 30.0), (-22.0, 30.0), (-28.0, 24.0), (-28.0, -24.0)],
     56 * 60 - 4 * 18),
])
def test_polygon_outlines_extrude_to_valid_solids(points, area):
    profile = S.sketch_polygon(XY, points, True)
    _solid(profile)
    assert _area(profile) == pytest.approx(area, rel=1e-9)


def test_polygon_drops_repeats_collinear_points_and_spikes():
    # a closing point equal to the first, three collinear bottom points and an edge that runs back over the top
    points = [(1.5, 5.0), (-0.7, 5.0), (-1.5, 3.0), (-0.7, 3.0), (0.7, 3.0), (1.5, 3.0), (0.7, 5.0), (1.5, 5.0)]
    assert S.clean_polygon(points) == [(-0.7, 5.0), (-1.5, 3.0), (1.5, 3.0), (0.7, 5.0)]
    profile = S.sketch_polygon(XY, points, True)
    assert _area(profile) == pytest.approx((3.0 + 1.4) / 2 * 2)
    _solid(profile)


def test_clockwise_points_give_the_same_profile():
    square = [(0.0, 0.0), (4.0, 0.0), (4.0, 4.0), (0.0, 4.0)]
    a, b = S.sketch_polygon(XY, square, True), S.sketch_polygon(XY, square[::-1], True)
    assert _area(a) == pytest.approx(_area(b))
    assert check_solid(extrude_profile(b, 2.0))["volume"] == pytest.approx(32.0)


STAR = [(math.cos(math.radians(90 + 144 * i)), math.sin(math.radians(90 + 144 * i))) for i in range(5)]
# the real cross_tab_profile_mount outline (flluma_0005001): its arm was written upside down, so it crosses itself
REAL_CROSS_TAB = [(-15.16, -10.5), (15.16, -10.5), (15.16, 10.5), (22.14, 10.5), (22.14, -6.65), (-22.14, -6.65),
                  (-22.14, 10.5), (-15.16, 10.5)]


def test_a_self_intersecting_outline_splits_into_the_regions_it_encloses():
    assert len(S.enclosed_regions(STAR)) == 6  # five points and the pentagon
    assert len(S.enclosed_regions(REAL_CROSS_TAB)) == 3  # the bar and two tabs, meeting at corners only
    profile = S.sketch_polygon(XY, STAR, True)  # the regions fuse into the star
    inner = math.cos(math.radians(72)) / math.cos(math.radians(36))  # radius of the pentagon's corners
    star_area = 5 * math.sin(math.radians(36)) * inner  # ten triangles (centre, tip, inner corner)
    assert _area(profile) == pytest.approx(star_area, rel=1e-9)
    assert len(profile.face.outerWire().Vertices()) == 10
    _solid(profile)


@pytest.mark.parametrize("points, corners, area", [
    ([(0.0, 0.0), (4.0, 4.0), (4.0, 0.0), (0.0, 4.0)], [(0, 0), (4, 0), (4, 4), (0, 4)], 16.0),  # a bow-tie: its square
    (REAL_CROSS_TAB, [(-22.14, -6.65), (-15.16, -10.5), (15.16, -10.5), (22.14, -6.65), (22.14, 10.5), (-22.14, 10.5)],
     44.28 * 17.15 + (30.32 + 44.28) / 2 * 3.85),
])
def test_regions_that_touch_only_at_points_take_the_points_in_angular_order(points, corners, area):
    profile = S.sketch_polygon(XY, points, True)
    got = sorted((round(v.X, 6), round(v.Y, 6)) for v in profile.face.outerWire().Vertices())
    assert got == sorted(corners)
    assert _area(profile) == pytest.approx(area, rel=1e-9)
    _solid(profile)


def test_real_cross_tab_plate_joins_its_boss():
    plate = _solid(S.sketch_polygon(XY, REAL_CROSS_TAB, True), 7.2)
    boss = P.cylinder(5.14, 11.1, "Z", (0.0, 0.0, 4.95))
    report = check_solid(plate.fuse(boss).clean())
    assert report["ok"] and report["solids"] == 1


def test_star_order_sorts_around_the_vertex_mean():
    assert S.star_order([(1.0, 1.0), (-1.0, -1.0), (1.0, -1.0), (-1.0, 1.0)]) == [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0),
                                                                                   (-1.0, 1.0)]


@pytest.mark.parametrize("points, message", [
    ([(0.0, 0.0), (1.0, 1.0), (2.0, 2.0)], "enclose no area"),
    ([(0.0, 0.0), (0.0, 0.0), (1.0, 0.0)], "enclose no area"),
])
def test_bad_polygons_are_refused(points, message):
    with pytest.raises(BuildError, match=message):
        S.sketch_polygon(XY, points, True)


def test_open_polygon_must_come_back_to_its_first_point():
    ring = [(0.0, 0.0), (3.0, 0.0), (3.0, 2.0), (0.0, 0.0)]
    assert _area(S.sketch_polygon(XY, ring, False)) == pytest.approx(3.0)
    with pytest.raises(BuildError, match="closed=False"):
        S.sketch_polygon(XY, ring[:-1], False)


def test_circle_is_exact_whatever_the_segments():
    profile = S.sketch_circle(XY, 6.0, 16, (2.0, -1.0))
    assert _area(profile) == pytest.approx(math.pi * 36, rel=1e-9)
    assert profile.face.Center().toTuple() == pytest.approx((2.0, -1.0, 0.0))
    assert [e.geomType() for e in profile.outer.Edges()] == ["CIRCLE"]


@pytest.mark.parametrize("build, area", [
    (lambda pl: S.sketch_rectangle(pl, 20.0, 14.0, (0.0, 0.0), 0.0), 280.0),
    (lambda pl: S.sketch_rounded_rectangle(pl, 20.0, 14.0, 2.0, (1.0, 1.0), 15.0), 280.0 - (4 - math.pi) * 4),
    (lambda pl: S.sketch_annulus(pl, 8.0, 3.0, (0.0, 0.0)), math.pi * 55),
    (lambda pl: S.sketch_regular_polygon(pl, 6, 20.0, (0.0, 0.0), 0.0), 1.5 * math.sqrt(3) * 100),
    (lambda pl: S.sketch_slot(pl, 20.0, 6.0, (0.0, 0.0), 30.0), 20 * 6 + math.pi * 9),
    (lambda pl: S.sketch_arc_profile(pl, 10.0, 6.0, 5.0, (0.0, 0.0)), 60 + math.pi * 25 / 2),
    (lambda pl: S.sketch_spline(pl, [(5.0, 0.0), (0.0, 5.0), (-5.0, 0.0), (0.0, -5.0)]), None),
])
@pytest.mark.parametrize("plane", ["XY", "XZ", "YZ"])
def test_sketch_kinds_are_valid_on_every_named_plane(build, area, plane):
    profile = build(cq.Plane.named(plane))
    normal = cq.Plane.named(plane).zDir
    assert profile.face.normalAt(profile.face.Center()).cross(normal).Length < 1e-9
    if area is not None:
        assert _area(profile) == pytest.approx(area, rel=1e-6)
    _solid(profile)


def test_face_sketch_centre_is_global_xy_on_the_face():
    plate = P.plate(40.0, 30.0, 5.0, (3.0, 2.0, 0.0))
    top = FaceOn(plate, max(plate.Faces(), key=lambda f: f.Center().z))
    rect = S.sketch_on_face(top, "rectangle", 10.0, 6.0, (4.0, -2.0), True)
    assert rect.face.Center().toTuple() == pytest.approx((4.0, -2.0, 5.0))
    corner = S.sketch_on_face(top, "rectangle", 10.0, 6.0, (4.0, -2.0), False)
    assert corner.face.Center().toTuple() == pytest.approx((9.0, 1.0, 5.0))
    circle = S.sketch_on_face(top, "circle", 8.0, 8.0, (0.0, 0.0), True)
    assert _area(circle) == pytest.approx(math.pi * 16)
    plane = S.workplane_on_face(top, 2.0)
    assert plane.origin.toTuple() == pytest.approx((0.0, 0.0, 7.0))
    assert plane.zDir.toTuple() == pytest.approx((0.0, 0.0, 1.0))


def test_workplane_and_paths():
    plane = S.workplane("XZ", 4.0)
    assert plane.origin.toTuple() == pytest.approx((0.0, -4.0, 0.0))
    poly = S.path_polyline(XY, [(0.0, 0.0), (10.0, 0.0), (10.0, 5.0)])
    assert poly.Length() == pytest.approx(15.0)
    bend = S.path_bend(XY, 20.0, 15.0, 4.0)
    assert bend.endPoint().toTuple() == pytest.approx((15.0, 20.0, 0.0))
    arc = S.path_arc(XY, 10.0, 90.0)
    assert arc.endPoint().toTuple() == pytest.approx((10.0, 10.0, 0.0))
    with pytest.raises(BuildError, match="bend_radius"):
        S.path_bend(XY, 3.0, 15.0, 4.0)
