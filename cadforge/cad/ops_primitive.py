"""Primitive solids: box, plate, cylinder, cone, sphere, torus, wedge, tube, prism.

Placement rule for all primitives: ``origin`` is the centre of the base (boxes, plates,
wedges, prisms: centred in the base plane; cylinders, cones and tubes: the centre of the
bottom disc), the body rises along ``axis`` (default Z). Spheres and tori are centred on
``origin``.
"""

from __future__ import annotations

import math

import cadquery as cq

from cadforge.cad.registry import LENGTH, POINT3, Arg, Choice, Count, operation
from cadforge.errors import BuildError

ORIGIN = (0, 0, 0)
_AXIS_ARG = Arg("axis", Choice("Z", "X", "Y"), "Z", "direction the body rises along")
_ORIGIN_ARG = Arg("origin", POINT3, ORIGIN, "centre of the base")


def _positive(where: str, **values: float) -> None:
    for name, value in values.items():
        if value <= 0:
            raise BuildError(f"{where}: {name} must be positive, got {value:g}")


def _along(axis: str, shape: cq.Shape, origin: tuple[float, float, float]) -> cq.Shape:
    """Rotate a Z-up shape built at the world origin onto ``axis`` and move it to ``origin``."""
    if axis == "X":
        shape = shape.rotate((0, 0, 0), (0, 1, 0), 90)
    elif axis == "Y":
        shape = shape.rotate((0, 0, 0), (1, 0, 0), -90)
    return shape.translate(cq.Vector(*origin))


@operation("OP_BOX", returns="solid", labels=("stock_block", "base_block", "mounting_block"),
           role="base_feature",
           args=[Arg("length", LENGTH, doc="size along X"), Arg("width", LENGTH, doc="size along Y"),
                 Arg("height", LENGTH, doc="size along Z"), _ORIGIN_ARG])
def box(length: float, width: float, height: float, origin: tuple[float, float, float]) -> cq.Shape:
    """A rectangular block."""
    _positive("box", length=length, width=width, height=height)
    return cq.Solid.makeBox(length, width, height, cq.Vector(origin) - cq.Vector(length / 2, width / 2, 0))


@operation("OP_PLATE", returns="solid", labels=("base_plate", "mounting_plate", "cover_plate"),
           role="base_feature",
           args=[Arg("length", LENGTH), Arg("width", LENGTH), Arg("thickness", LENGTH), _ORIGIN_ARG])
def plate(length: float, width: float, thickness: float, origin: tuple[float, float, float]) -> cq.Shape:
    """A flat rectangular plate (a box whose smallest size is its thickness)."""
    _positive("plate", length=length, width=width, thickness=thickness)
    return cq.Solid.makeBox(length, width, thickness, cq.Vector(origin) - cq.Vector(length / 2, width / 2, 0))


@operation("OP_CYLINDER", returns="solid", labels=("cylindrical_stock", "shaft_body", "round_boss_body"),
           role="base_feature",
           args=[Arg("radius", LENGTH), Arg("height", LENGTH), _AXIS_ARG, _ORIGIN_ARG])
def cylinder(radius: float, height: float, axis: str, origin: tuple[float, float, float]) -> cq.Shape:
    """A solid cylinder."""
    _positive("cylinder", radius=radius, height=height)
    return _along(axis, cq.Solid.makeCylinder(radius, height), origin)


@operation("OP_CONE", returns="solid", labels=("conical_body", "tapered_tip"), role="base_feature",
           args=[Arg("bottom_radius", LENGTH), Arg("top_radius", LENGTH), Arg("height", LENGTH),
                 _AXIS_ARG, _ORIGIN_ARG])
def cone(bottom_radius: float, top_radius: float, height: float, axis: str, origin: tuple[float, float, float]) -> cq.Shape:
    """A cone or truncated cone (``top_radius`` may be 0)."""
    _positive("cone", height=height)
    if bottom_radius < 0 or top_radius < 0 or bottom_radius + top_radius <= 0:
        raise BuildError("cone: radii must be non-negative and not both zero")
    return _along(axis, cq.Solid.makeCone(bottom_radius, top_radius, height), origin)


@operation("OP_SPHERE", returns="solid", labels=("spherical_body", "ball_knob"), role="base_feature",
           args=[Arg("radius", LENGTH), Arg("origin", POINT3, ORIGIN, "centre")])
def sphere(radius: float, origin: tuple[float, float, float]) -> cq.Shape:
    """A full sphere."""
    _positive("sphere", radius=radius)
    return cq.Solid.makeSphere(radius, cq.Vector(origin), angleDegrees1=-90, angleDegrees2=90)


@operation("OP_TORUS", returns="solid", labels=("toroidal_ring", "o_ring_body"), role="base_feature",
           args=[Arg("major_radius", LENGTH), Arg("minor_radius", LENGTH), Arg("origin", POINT3, ORIGIN, "centre")])
def torus(major_radius: float, minor_radius: float, origin: tuple[float, float, float]) -> cq.Shape:
    """A torus around the Z axis."""
    _positive("torus", minor_radius=minor_radius)
    if major_radius <= minor_radius:
        raise BuildError("torus: major_radius must exceed minor_radius")
    return cq.Solid.makeTorus(major_radius, minor_radius, cq.Vector(origin))


@operation("OP_WEDGE", returns="solid", labels=("wedge_block", "ramp_block"), role="base_feature",
           args=[Arg("length", LENGTH, doc="base size along X"), Arg("width", LENGTH, doc="size along Y"),
                 Arg("height", LENGTH), Arg("top_length", LENGTH, doc="length of the top face (0: a ridge)"),
                 _ORIGIN_ARG])
def wedge(length: float, width: float, height: float, top_length: float, origin: tuple[float, float, float]) -> cq.Shape:
    """A wedge: a block whose top face is shortened to ``top_length`` from the -X end."""
    _positive("wedge", length=length, width=width, height=height)
    if not 0 <= top_length < length:
        raise BuildError("wedge: top_length must be in [0, length)")
    x0 = -length / 2
    pts = [(x0, 0), (x0 + length, 0), (x0 + top_length, height)] + ([(x0, height)] if top_length > 0 else [])
    wire = cq.Wire.makePolygon([cq.Vector(x, -width / 2, z) for x, z in pts], close=True)
    solid = cq.Solid.extrudeLinear(wire, [], cq.Vector(0, width, 0))
    return solid.translate(cq.Vector(*origin))


@operation("OP_TUBE", returns="solid", labels=("tube_body", "sleeve_body", "spacer_body"), role="base_feature",
           args=[Arg("outer_radius", LENGTH), Arg("inner_radius", LENGTH), Arg("height", LENGTH),
                 _AXIS_ARG, _ORIGIN_ARG])
def tube(outer_radius: float, inner_radius: float, height: float, axis: str, origin: tuple[float, float, float]) -> cq.Shape:
    """A hollow cylinder."""
    _positive("tube", inner_radius=inner_radius, height=height)
    if inner_radius >= outer_radius:
        raise BuildError("tube: inner_radius must be smaller than outer_radius")
    solid = cq.Solid.makeCylinder(outer_radius, height).cut(cq.Solid.makeCylinder(inner_radius, height))
    return _along(axis, solid.Solids()[0], origin)


@operation("OP_PRISM", returns="solid", labels=("polygonal_prism", "hex_body"), role="base_feature",
           args=[Arg("sides", Count(3)), Arg("diameter", LENGTH, doc="circumscribed diameter"),
                 Arg("height", LENGTH), _AXIS_ARG, _ORIGIN_ARG])
def prism(sides: int, diameter: float, height: float, axis: str, origin: tuple[float, float, float]) -> cq.Shape:
    """A regular polygonal prism (one vertex on +X)."""
    _positive("prism", diameter=diameter, height=height)
    r = diameter / 2
    pts = [cq.Vector(r * math.cos(2 * math.pi * i / sides), r * math.sin(2 * math.pi * i / sides), 0)
           for i in range(sides)]
    solid = cq.Solid.extrudeLinear(cq.Wire.makePolygon(pts, close=True), [], cq.Vector(0, 0, height))
    return _along(axis, solid, origin)
