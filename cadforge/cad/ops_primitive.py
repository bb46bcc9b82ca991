"""Primitive solids of the FllumaOne dialect: plate, box, cylinder, sphere, torus, wedge, capsule,
ellipsoid, cone, tube, prism.

Geometry conventions (Z up; ``origin``, our extension keyword, moves the body by a vector):

* ``plate``: ``width`` along X, ``height`` along Y, ``thickness`` along Z; centred in X/Y, its
  bottom on z = 0 (it rises to z = thickness).
* ``box``: ``length`` along X, ``width`` along Y, ``height`` along Z; centred on the origin in X, Y
  **and Z** (CadQuery's ``box`` default). This departs from the contract's "bases on z = 0"
  because of the real programs: a box there is a seed that ``translate`` places by its centre.
  In the real ``pipe_clamp`` programs a jaw box of height h is moved to z = t/2 + h/2 - 0.2 over
  a plate of thickness t; with a box based on z = 0 two of three of those jaws float above the
  plate (a part of two solids), centred they sink into it. In ``heat_sink_base`` a box as large
  as the plate is moved up by t/2: centred it lies exactly level with the plate.
* ``cylinder``, ``cone``, ``tube``, ``prism``: the bottom disc (polygon) centred on the origin,
  the axis along ``axis`` (default Z; 'X' and 'Y' tip the Z-up body onto that axis).
* ``sphere``, ``torus`` (about Z), ``ellipsoid`` and ``capsule`` (axis Z, ``height`` overall with
  its caps) are centred on the origin, like the sphere they derive from.
* ``wedge``: ``size`` [dx, dy, dz]: a dx x dy base centred in X/Y on z = 0, its top face at z = dz,
  ``ltx`` long in X and flush with the base's -X end (OCCT's ``BRepPrimAPI_MakeWedge(dx, dy, dz,
  ltx)`` convention, with its height axis laid on Z); ``ltx = 0`` makes a ridge, ``ltx = dx`` a box.
  Real programs call it two ways, both accepted (every keyword is optional in the declaration; the
  kernel checks that exactly one form is given, and the program and IR write what the call passed):
  ``size=[dx, dy, dz], ltx=`` or ``length=, width=, height=`` (dx, dy, dz) with an optional ``ltx``.
  Without ``ltx`` the wedge has a top face half as long as its base (``ltx = dx / 2``): a ramp,
  not a ridge, the middle of the range the real programs give ``ltx`` (0.41 to 0.53 of the length).
* ``prism``: a regular polygon with one vertex on +X; ``diameter`` is the circumscribed diameter.
  Our extension: ``radius`` (circumscribed) may be given instead of ``diameter`` (a real
  ``prism_stock`` program writes ``radius=``); exactly one of the two.
"""

from __future__ import annotations

import math
from typing import Any

import cadquery as cq
from OCP.BRepBuilderAPI import BRepBuilderAPI_GTransform
from OCP.gp import gp_GTrsf, gp_Mat, gp_XYZ

from cadforge.cad.kernel import single_solid
from cadforge.cad.registry import LENGTH, OPTIONAL_LENGTH, POINT3, Arg, Choice, Count, Point, Resolver, Scope, operation
from cadforge.errors import BuildError

Vec3 = tuple[float, float, float]
ORIGIN = (0, 0, 0)
_AXIS_ARG = Arg("axis", Choice("Z", "X", "Y"), "Z", "direction the body rises along")
_ORIGIN_ARG = Arg("origin", POINT3, ORIGIN, "where the body's reference point goes (see the module docstring)")


def _positive(where: str, **values: float) -> None:
    for name, value in values.items():
        if not value > 0:
            raise BuildError(f"{where}: {name} must be positive, got {value:g}")


def _along(axis: str, shape: cq.Shape, origin: Vec3) -> cq.Shape:
    """Rotate a Z-up shape built at the world origin onto ``axis`` and move it to ``origin``."""
    if axis == "X":
        shape = shape.rotate(cq.Vector(), cq.Vector(0, 1, 0), 90)
    elif axis == "Y":
        shape = shape.rotate(cq.Vector(), cq.Vector(1, 0, 0), -90)
    return shape.translate(cq.Vector(*origin))


def _block(where: str, sx: float, sy: float, sz: float, z0: float, origin: Vec3) -> cq.Shape:
    _positive(where, **{"size x": sx, "size y": sy, "size z": sz})
    corner = cq.Vector(*origin) + cq.Vector(-sx / 2, -sy / 2, z0)
    return cq.Solid.makeBox(sx, sy, sz, corner)


@operation("OP_PLATE", returns="solid", base="plate", variable="plate", role="primary_body", semantic="base_plate",
           args=[Arg("width", LENGTH, doc="size along X"), Arg("height", LENGTH, doc="size along Y"),
                 Arg("thickness", LENGTH, doc="size along Z"), _ORIGIN_ARG])
def plate(width: float, height: float, thickness: float, origin: Vec3) -> cq.Shape:
    """A flat rectangular plate, centred in X/Y, its bottom on z = 0."""
    return _block("plate", width, height, thickness, 0.0, origin)


@operation("OP_BOX", returns="solid", base="box", variable="box", role="primary_body", semantic="main_body",
           first_solid_rule=True,
           args=[Arg("length", LENGTH, doc="size along X"), Arg("width", LENGTH, doc="size along Y"),
                 Arg("height", LENGTH, doc="size along Z"), _ORIGIN_ARG])
def box(length: float, width: float, height: float, origin: Vec3) -> cq.Shape:
    """A rectangular block centred on the origin (in Z too: see the module docstring)."""
    return _block("box", length, width, height, -height / 2, origin)


@operation("OP_CYLINDER", returns="solid", base="cylinder", variable="cylinder", role="primary_body",
           semantic="cylindrical_body", first_solid_rule=True,
           args=[Arg("radius", LENGTH), Arg("height", LENGTH), _AXIS_ARG, _ORIGIN_ARG])
def cylinder(radius: float, height: float, axis: str, origin: Vec3) -> cq.Shape:
    """A solid cylinder standing on its bottom disc."""
    _positive("cylinder", radius=radius, height=height)
    return _along(axis, cq.Solid.makeCylinder(radius, height), origin)


@operation("OP_SPHERE", returns="solid", base="sphere", variable="sphere", role="primary_body",
           semantic="spherical_body", args=[Arg("radius", LENGTH), _ORIGIN_ARG])
def sphere(radius: float, origin: Vec3) -> cq.Shape:
    """A full sphere centred on the origin."""
    _positive("sphere", radius=radius)
    return cq.Solid.makeSphere(radius, cq.Vector(*origin), angleDegrees1=-90, angleDegrees2=90)


@operation("OP_TORUS", returns="solid", base="torus", variable="torus", role="primary_body",
           semantic="toroidal_ring", args=[Arg("major_radius", LENGTH), Arg("minor_radius", LENGTH), _ORIGIN_ARG])
def torus(major_radius: float, minor_radius: float, origin: Vec3) -> cq.Shape:
    """A ring torus about the Z axis, centred on the origin."""
    _positive("torus", minor_radius=minor_radius)
    if major_radius <= minor_radius:
        raise BuildError(f"torus: major_radius ({major_radius:g}) must exceed minor_radius ({minor_radius:g})")
    return cq.Solid.makeTorus(major_radius, minor_radius, cq.Vector(*origin))


class OptionalPoint(Point):
    """A point (a list of lengths) or None: ``wedge``'s ``size``, which the ``length=`` form leaves out."""

    def __init__(self, dims: int):
        super().__init__(dims)
        self.name = f"point{dims}|None"
        self.python_type = "Sequence[Expr | float] | None"

    def encode(self, value: Any, where: str, part: Scope) -> Any:
        return None if value is None else super().encode(value, where, part)

    def resolve(self, data: Any, ctx: Resolver) -> Any:
        return None if data is None else super().resolve(data, ctx)


def _wedge_size(size: Vec3 | None, length: float | None, width: float | None, height: float | None) -> Vec3:
    """[dx, dy, dz] from exactly one of the two forms (``size``, or ``length``/``width``/``height``)."""
    separate = {"length": length, "width": width, "height": height}
    given = [name for name, value in separate.items() if value is not None]
    if size is not None and given:
        raise BuildError(f"wedge: give either size or length/width/height, not both (got size and {', '.join(given)})")
    if size is not None:
        return size
    if len(given) < 3:
        missing = [name for name in separate if name not in given]
        raise BuildError(f"wedge: give size=[dx, dy, dz] or all of length, width, height (missing {', '.join(missing)})")
    assert length is not None and width is not None and height is not None
    return (length, width, height)


@operation("OP_WEDGE", returns="solid", base="wedge", variable="wedge", role="primary_body", semantic="wedge_block",
           args=[Arg("size", OptionalPoint(3), None, "[dx, dy, dz]: base along X and Y, height along Z"),
                 Arg("ltx", OPTIONAL_LENGTH, None, "length of the top face along X (0: a ridge; default: half the base)"),
                 Arg("length", OPTIONAL_LENGTH, None, "dx, with width and height instead of size"),
                 Arg("width", OPTIONAL_LENGTH, None, "dy, with length and height instead of size"),
                 Arg("height", OPTIONAL_LENGTH, None, "dz, with length and width instead of size"), _ORIGIN_ARG])
def wedge(size: Vec3 | None, ltx: float | None, length: float | None, width: float | None, height: float | None,
          origin: Vec3) -> cq.Shape:
    """A wedge: a block whose top face is ``ltx`` long in X, flush with the base's -X end."""
    dx, dy, dz = _wedge_size(size, length, width, height)
    names = ("size[0]", "size[1]", "size[2]") if size is not None else ("length", "width", "height")
    _positive("wedge", **dict(zip(names, (dx, dy, dz))))
    if ltx is None:
        ltx = dx / 2
    if ltx < 0:
        raise BuildError(f"wedge: ltx must not be negative, got {ltx:g}")
    x0 = -dx / 2
    section = [(x0, 0.0), (x0 + dx, 0.0), (x0 + ltx, dz)] + ([(x0, dz)] if ltx > 1e-9 else [])
    if abs(ltx - dx) < 1e-9:
        section = [(x0, 0.0), (x0 + dx, 0.0), (x0 + dx, dz), (x0, dz)]
    wire = cq.Wire.makePolygon([cq.Vector(x, -dy / 2, z) for x, z in section], close=True)
    solid = cq.Solid.extrudeLinear(wire, [], cq.Vector(0, dy, 0))
    return solid.translate(cq.Vector(*origin))


@operation("OP_CAPSULE", returns="solid", base="capsule", variable="capsule", role="primary_body",
           semantic="capsule_body",
           args=[Arg("radius", LENGTH), Arg("height", LENGTH, doc="overall length along Z, caps included"), _ORIGIN_ARG])
def capsule(radius: float, height: float, origin: Vec3) -> cq.Shape:
    """A cylinder with hemispherical caps, ``height`` long overall along Z, centred on the origin."""
    _positive("capsule", radius=radius, height=height)
    if height < 2 * radius - 1e-9:
        raise BuildError(f"capsule: height ({height:g}) must be at least twice the radius ({radius:g})")
    straight = height - 2 * radius
    if straight < 1e-6:
        return sphere(radius, origin)
    # one revolved profile: a half-stadium (two quarter arcs joined by a line), exact surfaces
    half = straight / 2
    top, bottom = cq.Vector(0, 0, half + radius), cq.Vector(0, 0, -half - radius)
    s = math.sqrt(0.5) * radius
    edges = [cq.Edge.makeLine(bottom, top),
             cq.Edge.makeThreePointArc(top, cq.Vector(s, 0, half + s), cq.Vector(radius, 0, half)),
             cq.Edge.makeLine(cq.Vector(radius, 0, half), cq.Vector(radius, 0, -half)),
             cq.Edge.makeThreePointArc(cq.Vector(radius, 0, -half), cq.Vector(s, 0, -half - s), bottom)]
    face = cq.Face.makeFromWires(cq.Wire.assembleEdges(edges))
    solid = cq.Solid.revolve(face, 360, cq.Vector(0, 0, 0), cq.Vector(0, 0, 1))
    return single_solid(solid).translate(cq.Vector(*origin))


@operation("OP_ELLIPSOID", returns="solid", base="ellipsoid", variable="ellipsoid", role="primary_body",
           semantic="ellipsoid_body", args=[Arg("radii", POINT3, doc="[rx, ry, rz]: semi-axes along X, Y, Z"), _ORIGIN_ARG])
def ellipsoid(radii: Vec3, origin: Vec3) -> cq.Shape:
    """An ellipsoid centred on the origin (a unit sphere scaled by the radii)."""
    rx, ry, rz = radii
    _positive("ellipsoid", **{"radii[0]": rx, "radii[1]": ry, "radii[2]": rz})
    if abs(rx - ry) < 1e-9 and abs(ry - rz) < 1e-9:
        return sphere(rx, origin)
    unit = cq.Solid.makeSphere(1.0, cq.Vector(), angleDegrees1=-90, angleDegrees2=90)
    trsf = gp_GTrsf()
    trsf.SetVectorialPart(gp_Mat(rx, 0, 0, 0, ry, 0, 0, 0, rz))
    trsf.SetTranslationPart(gp_XYZ(0, 0, 0))
    builder = BRepBuilderAPI_GTransform(unit.wrapped, trsf, True)
    builder.Build()
    if not builder.IsDone():  # pragma: no cover - OCCT scales a sphere reliably
        raise BuildError("ellipsoid: OCCT could not scale the sphere")
    return single_solid(cq.Shape.cast(builder.Shape())).translate(cq.Vector(*origin))


@operation("OP_CONE", returns="solid", base="cone", variable="cone", role="primary_body", semantic="conical_body",
           first_solid_rule=True,
           args=[Arg("bottom_radius", LENGTH), Arg("top_radius", LENGTH), Arg("height", LENGTH), _AXIS_ARG, _ORIGIN_ARG])
def cone(bottom_radius: float, top_radius: float, height: float, axis: str, origin: Vec3) -> cq.Shape:
    """A cone or truncated cone standing on its bottom disc (``top_radius`` may be 0)."""
    _positive("cone", height=height)
    if bottom_radius < 0 or top_radius < 0 or bottom_radius + top_radius <= 0:
        raise BuildError("cone: bottom_radius and top_radius must be non-negative and not both zero")
    return _along(axis, cq.Solid.makeCone(bottom_radius, top_radius, height), origin)


@operation("OP_TUBE", returns="solid", base="tube", variable="tube", role="primary_body", semantic="tube_body",
           first_solid_rule=True,
           args=[Arg("outer_radius", LENGTH), Arg("inner_radius", LENGTH), Arg("height", LENGTH), _AXIS_ARG, _ORIGIN_ARG])
def tube(outer_radius: float, inner_radius: float, height: float, axis: str, origin: Vec3) -> cq.Shape:
    """A hollow cylinder standing on its bottom ring."""
    _positive("tube", inner_radius=inner_radius, height=height)
    if inner_radius >= outer_radius:
        raise BuildError(f"tube: inner_radius ({inner_radius:g}) must be smaller than outer_radius ({outer_radius:g})")
    ring = cq.Face.makeFromWires(cq.Wire.makeCircle(outer_radius, cq.Vector(), cq.Vector(0, 0, 1)),
                                 [cq.Wire.makeCircle(inner_radius, cq.Vector(), cq.Vector(0, 0, 1))])
    solid = cq.Solid.extrudeLinear(ring.outerWire(), list(ring.innerWires()), cq.Vector(0, 0, height))
    return _along(axis, solid, origin)


@operation("OP_PRISM", returns="solid", base="prism", variable="prism", role="primary_body", semantic="polygonal_prism",
           first_solid_rule=True,
           args=[Arg("sides", Count(3)), Arg("diameter", OPTIONAL_LENGTH, None, "circumscribed diameter"),
                 Arg("height", LENGTH), _AXIS_ARG, _ORIGIN_ARG,
                 Arg("radius", OPTIONAL_LENGTH, None, "circumscribed radius, instead of diameter")])
def prism(sides: int, diameter: float | None, height: float, axis: str, origin: Vec3, radius: float | None) -> cq.Shape:
    """A regular polygonal prism standing on its bottom polygon (one vertex on +X)."""
    if (diameter is None) == (radius is None):
        raise BuildError("prism: give exactly one of diameter and radius")
    r = diameter / 2 if diameter is not None else radius
    assert r is not None
    _positive("prism", radius=r, height=height)
    pts = [cq.Vector(r * math.cos(2 * math.pi * i / sides), r * math.sin(2 * math.pi * i / sides), 0)
           for i in range(sides)]
    solid = cq.Solid.extrudeLinear(cq.Wire.makePolygon(pts, close=True), [], cq.Vector(0, 0, height))
    return _along(axis, solid, origin)

