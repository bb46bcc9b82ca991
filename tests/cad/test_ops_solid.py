"""The dialect's solid operations: declarations per the contract, kernels valid and placed by the conventions."""

from __future__ import annotations

import math

import cadquery as cq
import pytest

from cadforge.cad import ops_primitive as P
from cadforge.cad import ops_sketch as S
from cadforge.cad import ops_solid as D
from cadforge.cad.kernel import Profile
from cadforge.cad.validity import check_solid
from cadforge.cad.vocabulary import BY_METHOD
from cadforge.errors import BuildError

ORIGIN = (0.0, 0.0, 0.0)
XY = cq.Plane.named("XY")
# method: (keywords in order, token, base, variable, role, first-solid rule, semantic)
TABLE = {
    "extrude": (["profile", "height", "direction", "taper"], "OP_EXTRUDE", "extrude", "solid", "secondary_feature", False,
                "extruded_body"),
    "revolve": (["profile", "angle", "axis"], "OP_REVOLVE", "revolve", "revolved", "secondary_feature", False, "revolved_solid"),
    "loft": (["profiles", "ruled"], "OP_LOFT", "loft", "loft", "secondary_feature", False, "lofted_body"),
    "sweep": (["profile", "path", "transition"], "OP_SWEEP", "sweep", "swept", "secondary_feature", False, "swept_body"),
    "pipe": (["path", "radius", "inner_radius"], "OP_PIPE", "pipe", "pipe", "primary_body", True, "pipe_run"),
    "boolean_join": (["target", "tool"], "OP_BOOLEAN_JOIN", "join", "join", "secondary_feature", False, "joined_body"),
    "boolean_cut": (["target", "tool"], "OP_BOOLEAN_CUT", "cut", "cut", "functional_feature", False, "cut_body"),
    "boolean_intersect": (["target", "tool"], "OP_BOOLEAN_INTERSECT", "intersect", "intersect", "secondary_feature", False,
                          "intersected_body"),
    "translate": (["target", "offset"], "OP_TRANSLATE", "translate", "moved", "secondary_feature", False, "placement"),
    "rotate": (["target", "angle", "axis"], "OP_ROTATE", "rotate", "rotated", "secondary_feature", False, "rotation"),
    "linear_pattern": (["target", "count", "step"], "OP_LINEAR_PATTERN", "linear_pattern", "linear_pattern", "pattern_feature", False,
                       "linear_array"),
    "circular_pattern": (["target", "count", "angle", "axis"], "OP_CIRCULAR_PATTERN", "circular_pattern", "circular_pattern",
                         "pattern_feature", False, "circular_array"),
    "mirror": (["target", "axis", "plane"], "OP_MIRROR", "mirror", "mirror", "pattern_feature", False, "mirrored_body"),
    "split": (["target", "plane", "offset", "keep"], "OP_SPLIT", "split", "split", "secondary_feature", False, "split_body"),
}


@pytest.mark.parametrize("method", sorted(TABLE))
def test_declaration_follows_the_contract(method):
    keywords, token, base, variable, role, first_solid, semantic = TABLE[method]
    spec = BY_METHOD[method]
    assert [a.name for a in spec.args] == keywords
    assert (spec.token, spec.base, spec.variable, spec.role, spec.first_solid_rule, spec.semantic) == (
        token, base, variable, role, first_solid, semantic)
    assert spec.kernel.__module__ == "cadforge.cad.ops_solid"


def test_mirror_plane_defaults_to_none_and_transforms_take_solids_or_sketches():
    assert BY_METHOD["mirror"].arg("plane").default is None
    for method in ("translate", "rotate"):
        assert BY_METHOD[method].arg("target").kind.kinds == ("solid", "sketch")
    # the real IR gives moves, patterns and mirrors a DEP but no TARGET; booleans and extrusions a TARGET
    for method in ("translate", "rotate", "linear_pattern", "circular_pattern", "mirror"):
        assert BY_METHOD[method].arg("target").kind.place == "dep"
    for method, arg in [("boolean_join", "tool"), ("boolean_cut", "target"), ("extrude", "profile"), ("revolve", "profile")]:
        assert BY_METHOD[method].arg(arg).kind.place == "target"


def _valid(shape, solids=1):
    report = check_solid(shape) if solids == 1 else {"ok": len(shape.Solids()) == solids, "message": "", "volume": shape.Volume()}
    assert report["ok"], report["message"]
    return report


def _bounds(shape):
    b = shape.BoundingBox()
    return (b.xmin, b.xmax, b.ymin, b.ymax, b.zmin, b.zmax)


def _square(size=10.0, plane=XY):
    return S.sketch_rectangle(plane, size, size, (0.0, 0.0), 0.0)


@pytest.mark.parametrize("direction, z", [("normal", (0, 4)), ("reverse", (-4, 0)), ("both", (-2, 2))])
def test_extrude_directions(direction, z):
    solid = D.extrude(_square(), 4.0, direction, 0.0)
    assert _valid(solid)["volume"] == pytest.approx(400.0)
    assert _bounds(solid)[4:] == pytest.approx(z)


def test_extrude_on_a_side_plane_and_with_taper():
    solid = D.extrude(_square(plane=cq.Plane.named("XZ")), 5.0, "normal", 0.0)
    assert _bounds(solid)[2:4] == pytest.approx((-5.0, 0.0))  # XZ's normal is -Y
    assert _valid(D.extrude(_square(), 4.0, "normal", 5.0))["volume"] < 400.0
    with pytest.raises(BuildError, match="extrude: height must be positive"):
        D.extrude(_square(), 0.0, "normal", 0.0)


def test_revolve_lays_x_on_the_radius_and_y_on_z():
    # a ring section centred on the sketch's x axis, as the real revolved-boss programs draw it
    section = S.sketch_polygon(XY, [(6.0, -5.0), (10.0, -5.0), (10.0, 5.0), (6.0, 5.0)], True)
    ring = D.revolve(section, 360.0, "Z")
    assert _valid(ring)["volume"] == pytest.approx(math.pi * (100 - 36) * 10)
    assert _bounds(ring) == pytest.approx((-10, 10, -10, 10, -5, 5))
    tipped = D.revolve(section, 360.0, "X")
    assert _bounds(tipped) == pytest.approx((-5, 5, -10, 10, -10, 10))
    quarter = D.revolve(section, 90.0, "Z")
    assert _valid(quarter)["volume"] == pytest.approx(math.pi * 64 * 10 / 4)
    assert _bounds(quarter)[0] == pytest.approx(0.0) and _bounds(quarter)[2] == pytest.approx(0.0)


def test_revolve_of_a_profile_touching_the_axis_and_one_crossing_it():
    solid = D.revolve(S.sketch_polygon(XY, [(0.0, 0.0), (4.0, 0.0), (0.0, 6.0)], True), 360.0, "Z")
    assert _valid(solid)["volume"] == pytest.approx(math.pi * 16 * 6 / 3)
    with pytest.raises(BuildError, match="crosses the revolution axis"):
        D.revolve(_square(), 360.0, "Z")


def test_revolve_keeps_the_sketch_plane_coordinates():
    # a profile drawn on a moved XZ plane revolves the same as on XY: only its plane coordinates count
    section = S.sketch_rectangle(cq.Plane.named("XZ"), 4.0, 6.0, (8.0, 3.0), 0.0)
    moved = D.translate(section, (5.0, 5.0, 5.0))
    assert isinstance(moved, Profile)
    assert _bounds(D.revolve(moved, 360.0, "Z")) == pytest.approx((-10, 10, -10, 10, 0, 6))


def test_loft_of_a_circle_and_a_lifted_rectangle():
    bottom = S.sketch_circle(XY, 15.0, 32, (0.0, 0.0))
    top = D.translate(S.sketch_rectangle(XY, 20.0, 14.0, (0.0, 0.0), 0.0), (0.0, 0.0, 40.0))
    solid = D.loft([bottom, top], False)
    _valid(solid)
    assert _bounds(solid)[4:] == pytest.approx((0.0, 40.0), abs=1e-6)
    ruled = D.loft([S.sketch_annulus(XY, 10.0, 4.0, (0.0, 0.0)),
                    D.translate(S.sketch_annulus(XY, 6.0, 3.0, (0.0, 0.0)), (0.0, 0.0, 10.0))], True)
    assert _valid(ruled)["volume"] == pytest.approx(math.pi * 10 / 3 * ((100 + 60 + 36) - (16 + 12 + 9)), rel=1e-6)


def test_sweep_and_pipe_along_paths():
    path = S.path_bend(cq.Plane.named("XZ"), 30.0, 25.0, 8.0)
    start = cq.Plane(origin=path.startPoint(), xDir=(1, 0, 0), normal=path.tangentAt(0))
    _valid(D.sweep(S.sketch_circle(start, 3.0, 32, (0.0, 0.0)), path, "right"))
    poly = S.path_polyline(XY, [(0.0, 0.0), (30.0, 0.0), (30.0, 20.0)])
    tube = D.pipe(poly, 4.0, 2.5)
    assert _valid(tube)["volume"] > 0
    with pytest.raises(BuildError, match="pipe: need"):
        D.pipe(poly, 4.0, 4.0)


def test_booleans():
    plate = P.plate(40.0, 30.0, 5.0, ORIGIN)
    boss = P.cylinder(5.0, 8.0, "Z", (0.0, 0.0, 4.0))
    assert _valid(D.boolean_join(plate, boss))["volume"] == pytest.approx(6000 + math.pi * 25 * 7)
    assert _valid(D.boolean_cut(plate, boss))["volume"] == pytest.approx(6000 - math.pi * 25)
    block, drum = P.box(60.0, 34.0, 20.0, ORIGIN), P.cylinder(28.0, 24.0, "Z", (0.0, 0.0, -12.0))
    assert _valid(D.boolean_intersect(block, drum))["volume"] < 60 * 34 * 20
    with pytest.raises(BuildError, match="boolean_intersect: the target and the tool do not overlap"):
        D.boolean_intersect(plate, P.sphere(2.0, (100.0, 0.0, 0.0)))
    with pytest.raises(BuildError, match="boolean_cut: the tool removes the whole target"):
        D.boolean_cut(boss, P.box(50.0, 50.0, 50.0, ORIGIN))


def test_translate_and_rotate_solids_and_sketches():
    box = P.box(2.0, 2.0, 2.0, ORIGIN)
    assert _bounds(D.translate(box, (1.0, 2.0, 3.0))) == pytest.approx((0, 2, 1, 3, 2, 4))
    turned = D.rotate(P.box(10.0, 2.0, 2.0, (5.0, 0.0, 0.0)), 90.0, "Z")
    assert _bounds(turned) == pytest.approx((-1, 1, 0, 10, -1, 1))
    sketch = D.rotate(S.sketch_rectangle(XY, 4.0, 2.0, (5.0, 0.0), 0.0), 90.0, "X")
    assert isinstance(sketch, Profile)
    assert sketch.plane.zDir.toTuple() == pytest.approx((0.0, -1.0, 0.0))
    assert sketch.face.Center().toTuple() == pytest.approx((5.0, 0.0, 0.0))
    assert _bounds(D.extrude(sketch, 3.0, "normal", 0.0))[2:4] == pytest.approx((-3.0, 0.0))


def test_linear_pattern_is_the_union_of_count_copies():
    lug = P.box(6.0, 5.0, 8.0, (-22.5, 12.0, 4.0))
    row = D.linear_pattern(lug, 4, (15.0, 0.0, 0.0))
    _valid(row, solids=4)
    assert _bounds(row)[:2] == pytest.approx((-25.5, 25.5))
    overlapping = D.linear_pattern(P.box(6.0, 5.0, 8.0, ORIGIN), 3, (4.0, 0.0, 0.0))
    assert _valid(overlapping)["volume"] == pytest.approx((6 + 8) * 5 * 8)
    with pytest.raises(BuildError, match="step must not be zero"):
        D.linear_pattern(lug, 2, (0.0, 0.0, 0.0))


@pytest.mark.parametrize("count, angle, last", [(6, 360.0, 300.0), (3, 90.0, 90.0)])
def test_circular_pattern_steps(count, angle, last):
    pin = P.box(4.0, 2.0, 2.0, (10.0, 0.0, 0.0))
    ring = D.circular_pattern(pin, count, angle, "Z")
    _valid(ring, solids=count)
    centres = sorted(round(math.degrees(math.atan2(s.Center().y, s.Center().x)) % 360, 6) for s in ring.Solids())
    assert centres[-1] == pytest.approx(last)


def test_mirror_axis_is_the_normal_of_the_mirror_plane_and_plane_wins():
    jaw = P.box(10.0, 30.0, 14.0, (30.0, 0.0, 10.0))
    pair = D.mirror(jaw, "X", None)
    _valid(pair, solids=2)
    assert _bounds(pair)[:2] == pytest.approx((-35.0, 35.0))
    same = D.mirror(jaw, "Y", None)  # the jaw is symmetric about XZ: its image is itself
    assert _valid(same)["volume"] == pytest.approx(10 * 30 * 14)
    assert _bounds(D.mirror(jaw, "Y", "YZ"))[:2] == pytest.approx((-35.0, 35.0))
    plate = P.plate(86.0, 30.0, 9.0, ORIGIN)
    assert _valid(D.boolean_join(plate, pair))["volume"] == pytest.approx(86 * 30 * 9 + 2 * 10 * 30 * 14 - 2 * 10 * 30 * 6)


def test_split_keeps_one_side():
    block = P.box(20.0, 10.0, 10.0, ORIGIN)
    assert _valid(D.split(block, "YZ", 5.0, "positive"))["volume"] == pytest.approx(500.0)
    assert _valid(D.split(block, "XY", 0.0, "negative"))["volume"] == pytest.approx(1000.0)
    with pytest.raises(BuildError, match="split: nothing"):
        D.split(block, "XY", 50.0, "positive")
