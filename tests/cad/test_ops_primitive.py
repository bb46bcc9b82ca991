"""The dialect's primitives: declarations as the contract's table has them, kernels valid and placed by the conventions."""

from __future__ import annotations

import math
import re

import pytest

from cadforge.cad import ops_primitive as P
from cadforge.cad.program import load_program
from cadforge.cad.validity import check_solid
from cadforge.cad.vocabulary import BY_METHOD
from cadforge.errors import BuildError

ORIGIN = (0.0, 0.0, 0.0)

# method: (keywords in order, token, base, variable, role, first-solid rule, semantic)
TABLE = {
    "plate": (["width", "height", "thickness", "origin"], "OP_PLATE", "plate", "plate", "primary_body", False, "base_plate"),
    "box": (["length", "width", "height", "origin"], "OP_BOX", "box", "box", "primary_body", True, "main_body"),
    "cylinder": (["radius", "height", "axis", "origin"], "OP_CYLINDER", "cylinder", "cylinder", "primary_body", True,
                 "cylindrical_body"),
    "sphere": (["radius", "origin"], "OP_SPHERE", "sphere", "sphere", "primary_body", False, "spherical_body"),
    "torus": (["major_radius", "minor_radius", "origin"], "OP_TORUS", "torus", "torus", "primary_body", False, "toroidal_ring"),
    "wedge": (["size", "ltx", "length", "width", "height", "origin"], "OP_WEDGE", "wedge", "wedge", "primary_body", False, "wedge_block"),
    "capsule": (["radius", "height", "origin"], "OP_CAPSULE", "capsule", "capsule", "primary_body", False, "capsule_body"),
    "ellipsoid": (["radii", "origin"], "OP_ELLIPSOID", "ellipsoid", "ellipsoid", "primary_body", False, "ellipsoid_body"),
    "cone": (["bottom_radius", "top_radius", "height", "axis", "origin"], "OP_CONE", "cone", "cone", "primary_body", True,
             "conical_body"),
    "tube": (["outer_radius", "inner_radius", "height", "axis", "origin"], "OP_TUBE", "tube", "tube", "primary_body", True,
             "tube_body"),
    "prism": (["sides", "diameter", "height", "axis", "origin", "radius"], "OP_PRISM", "prism", "prism", "primary_body", True,
              "polygonal_prism"),
}


@pytest.mark.parametrize("method", sorted(TABLE))
def test_declaration_follows_the_contract(method):
    keywords, token, base, variable, role, first_solid, semantic = TABLE[method]
    spec = BY_METHOD[method]
    assert [a.name for a in spec.args] == keywords
    assert (spec.token, spec.base, spec.variable, spec.role, spec.first_solid_rule, spec.semantic) == (
        token, base, variable, role, first_solid, semantic)
    assert spec.returns == "solid"
    assert spec.kernel.__module__ == "cadforge.cad.ops_primitive"


def _bounds(shape):
    b = shape.BoundingBox()
    return tuple(round(v, 6) for v in (b.xmin, b.xmax, b.ymin, b.ymax, b.zmin, b.zmax))


def _valid(shape):
    report = check_solid(shape)
    assert report["ok"], report["message"]
    return report


# values of the kind the real primitive-stock and plate programs carry
@pytest.mark.parametrize("build, bounds, volume", [
    (lambda: P.plate(60.0, 36.0, 9.0, ORIGIN), (-30, 30, -18, 18, 0, 9), 60 * 36 * 9),
    (lambda: P.box(14.0, 40.0, 12.0, ORIGIN), (-7, 7, -20, 20, -6, 6), 14 * 40 * 12),
    (lambda: P.cylinder(5.0, 11.0, "Z", ORIGIN), (-5, 5, -5, 5, 0, 11), math.pi * 25 * 11),
    (lambda: P.cylinder(3.0, 10.0, "X", (1.0, 2.0, 3.0)), (1, 11, -1, 5, 0, 6), math.pi * 9 * 10),
    (lambda: P.sphere(9.5, ORIGIN), (-9.5, 9.5, -9.5, 9.5, -9.5, 9.5), 4 / 3 * math.pi * 9.5 ** 3),
    (lambda: P.torus(10.0, 3.0, ORIGIN), (-13, 13, -13, 13, -3, 3), 2 * math.pi ** 2 * 10 * 9),
    (lambda: P.capsule(5.0, 11.0, ORIGIN), (-5, 5, -5, 5, -5.5, 5.5), math.pi * 25 * 1 + 4 / 3 * math.pi * 125),
    (lambda: P.capsule(2.0, 4.0, ORIGIN), (-2, 2, -2, 2, -2, 2), 4 / 3 * math.pi * 8),
    (lambda: P.ellipsoid((7.0, 4.0, 6.0), ORIGIN), (-7, 7, -4, 4, -6, 6), 4 / 3 * math.pi * 7 * 4 * 6),
    (lambda: P.ellipsoid((5.0, 5.0, 5.0), (0.0, 0.0, 5.0)), (-5, 5, -5, 5, 0, 10), 4 / 3 * math.pi * 125),
    (lambda: P.cone(5.0, 2.0, 8.0, "Z", ORIGIN), (-5, 5, -5, 5, 0, 8), math.pi * 8 / 3 * (25 + 10 + 4)),
    (lambda: P.cone(5.0, 0.0, 8.0, "Y", ORIGIN), (-5, 5, 0, 8, -5, 5), math.pi * 8 / 3 * 25),
    (lambda: P.tube(9.0, 4.0, 10.0, "Z", ORIGIN), (-9, 9, -9, 9, 0, 10), math.pi * (81 - 16) * 10),
    (lambda: P.prism(6, 20.0, 5.0, "Z", ORIGIN, None), (-10, 10, -10 * math.sqrt(3) / 2, 10 * math.sqrt(3) / 2, 0, 5),
     1.5 * math.sqrt(3) * 100 * 5),
    (lambda: P.prism(4, None, 5.0, "Z", ORIGIN, 2.0), (-2, 2, -2, 2, 0, 5), 8 * 5),
])
def test_primitive_is_valid_and_placed_by_the_conventions(build, bounds, volume):
    shape = build()
    report = _valid(shape)
    assert _bounds(shape) == pytest.approx(bounds, abs=1e-5)
    # 1e-3: BRepGProp's default integration of the ellipsoid's (exact) NURBS face is off by about 4e-4
    assert report["volume"] == pytest.approx(volume, rel=1e-3)


@pytest.mark.parametrize("size, ltx, volume", [
    ((10.0, 15.0, 10.0), 4.0, (10 + 4) / 2 * 10 * 15),   # a top 4 long
    ((7.0, 4.0, 5.5), 0.0, 7 * 5.5 / 2 * 4),               # a ridge
    ((6.0, 4.0, 5.0), 6.0, 6 * 4 * 5),                     # ltx = dx: a box
    ((6.0, 4.0, 5.0), 8.0, (6 + 8) / 2 * 5 * 4),           # an overhanging top
])
def test_wedge_top_is_ltx_long_and_flush_with_the_minus_x_end(size, ltx, volume):
    shape = P.wedge(size, ltx, None, None, None, ORIGIN)
    report = _valid(shape)
    dx, dy, dz = size
    assert report["volume"] == pytest.approx(volume, rel=1e-9)
    assert _bounds(shape) == pytest.approx((-dx / 2, max(dx, ltx) - dx / 2, -dy / 2, dy / 2, 0, dz))
    top = [f for f in shape.Faces() if f.Center().z > dz - 1e-9]
    if ltx > 0:
        (face,) = top
        fb = face.BoundingBox()
        assert (fb.xmin, fb.xmax) == pytest.approx((-dx / 2, -dx / 2 + ltx))


def test_wedge_by_length_width_height_defaults_to_a_top_half_as_long():
    # the real wedge_stock programs write either size=[l, w, h], ltx= or length=, width=, height= (no ltx)
    by_size = P.wedge((10.1, 13.1, 10.64), 10.1 / 2, None, None, None, ORIGIN)
    by_names = P.wedge(None, None, 10.1, 13.1, 10.64, ORIGIN)
    report = _valid(by_names)
    assert report["volume"] == pytest.approx((10.1 + 5.05) / 2 * 10.64 * 13.1, rel=1e-9)
    assert _bounds(by_names) == pytest.approx(_bounds(by_size))
    ridge = P.wedge(None, 0.0, 6.0, 4.0, 5.0, (1.0, 0.0, 0.0))
    assert _valid(ridge)["volume"] == pytest.approx(6 * 5 / 2 * 4)
    assert _bounds(ridge) == pytest.approx((-2, 4, -2, 2, 0, 5))


def test_wedge_program_writes_the_form_it_was_given():
    source = (
        "params = Parameters()\n"
        "params.add('height', 10.64, min=4.0, max=28.0, semantic_type='primitive_height')\n"
        "params.add('length', 10.1, min=8.0, max=32.0, semantic_type='primitive_length')\n"
        "params.add('width', 13.1, min=5.0, max=21.0, semantic_type='primitive_width')\n\n"
        "part = Part('w', category='wedge_stock', parameters=params, seed=1, sample_id='w', units='mm')\n"
        "wedge = part.wedge(name='body', length=params['length'], width=params['width'], height=params['height'], "
        "semantic_type='primitive_stock')\n\n__all__ = ['part']\n")
    part = load_program(source)
    assert part.validate()
    assert "length=params['length'], width=params['width'], height=params['height']" in part.to_program()
    assert "size=" not in part.to_program() and "ltx=" not in part.to_program()
    assert "PARAMS height=@height length=@length width=@width\n" in part.to_ir()
    part = load_program(source.replace("length=params['length'], ", "size=[1.0, 2.0, 3.0], length=params['length'], "))
    with pytest.raises(BuildError, match="give either size or length/width/height"):
        part.build()


def test_box_is_centred_so_a_seed_placed_by_its_centre_sinks_into_the_plate():
    # a jaw seed of height h placed at z = t/2 + h/2 - 0.2 over a plate t thick, as the real clamp programs place it
    t, h = 9.0, 13.5
    base = P.plate(86.0, 42.0, t, ORIGIN)
    jaw = P.box(15.5, 42.0, h, ORIGIN).translate((35.25, 0, t / 2 + h / 2 - 0.2))
    _valid(base.fuse(jaw).clean())


@pytest.mark.parametrize("call, message", [
    (lambda: P.plate(10.0, 0.0, 2.0, ORIGIN), "plate: size y must be positive"),
    (lambda: P.box(-1.0, 2.0, 2.0, ORIGIN), "box: size x must be positive"),
    (lambda: P.torus(3.0, 3.0, ORIGIN), "torus: major_radius"),
    (lambda: P.wedge((5.0, 5.0, 5.0), -1.0, None, None, None, ORIGIN), "wedge: ltx must not be negative"),
    (lambda: P.wedge((5.0, 0.0, 5.0), 1.0, None, None, None, ORIGIN), "wedge: size[1] must be positive"),
    (lambda: P.wedge(None, None, 5.0, -2.0, 5.0, ORIGIN), "wedge: width must be positive"),
    (lambda: P.wedge((5.0, 5.0, 5.0), 1.0, 5.0, None, None, ORIGIN), "wedge: give either size or length/width/height"),
    (lambda: P.wedge(None, 1.0, 5.0, 5.0, None, ORIGIN), "wedge: give size=[dx, dy, dz] or all of length, width, height "
                                                         "(missing height)"),
    (lambda: P.wedge(None, None, None, None, None, ORIGIN), "missing length, width, height"),
    (lambda: P.capsule(3.0, 5.0, ORIGIN), "capsule: height (5) must be at least twice the radius"),
    (lambda: P.ellipsoid((1.0, 0.0, 1.0), ORIGIN), "ellipsoid: radii[1] must be positive"),
    (lambda: P.cone(0.0, 0.0, 3.0, "Z", ORIGIN), "cone: bottom_radius and top_radius"),
    (lambda: P.tube(3.0, 3.0, 3.0, "Z", ORIGIN), "tube: inner_radius (3) must be smaller"),
    (lambda: P.prism(6, 10.0, 3.0, "Z", ORIGIN, 5.0), "prism: give exactly one of diameter and radius"),
    (lambda: P.prism(6, None, 3.0, "Z", ORIGIN, None), "prism: give exactly one of diameter and radius"),
])
def test_bad_values_name_the_feature_and_argument(call, message):
    with pytest.raises(BuildError, match=re.escape(message)):
        call()
