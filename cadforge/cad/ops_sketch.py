"""Workplanes, closed sketches and sweep paths.

Sketch coordinates are local to the sketch plane: for a named plane the CadQuery convention
(``'XY'``: x=X, y=Y; ``'XZ'``: x=X, y=Z; ``'YZ'``: x=Y, y=Z); for a face workplane see
:func:`cadforge.cad.kernel.plane_from_face`.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import cadquery as cq

from cadforge.cad.kernel import Profile, local_face, offset_plane, place, plane_from_face, sketch_face
from cadforge.cad.registry import LENGTH, POINT2, SCALAR, Arg, Choice, Count, PlaneRef, PointList, Selection, operation
from cadforge.errors import BuildError

_PLANE = Arg("plane", PlaneRef(), "XY", "sketch plane: 'XY', 'XZ', 'YZ' or a workplane feature")
_CENTER = Arg("center", POINT2, (0, 0), "centre in plane coordinates")
_ANGLE = Arg("angle", SCALAR, 0, "rotation in the plane, degrees")


def _profile(plane: cq.Plane, face: cq.Face) -> Profile:
    return Profile(plane, place(face, plane))


def _sketch(plane: cq.Plane, build: Callable[[cq.Sketch], cq.Sketch], center: tuple[float, float], angle: float = 0) -> Profile:
    sk = cq.Sketch().push([cq.Location(cq.Vector(center[0], center[1], 0), cq.Vector(0, 0, 1), angle)])
    return _profile(plane, sketch_face(build(sk)))


def _positive(where: str, **values: float) -> None:
    for name, value in values.items():
        if value <= 0:
            raise BuildError(f"{where}: {name} must be positive, got {value:g}")


# workplanes ---------------------------------------------------------------------------------
@operation("OP_WORKPLANE", returns="plane", labels=("offset_workplane",), role="construction",
           args=[Arg("plane", Choice("XY", "XZ", "YZ"), "XY"), Arg("offset", LENGTH, 0, "along the normal")])
def workplane(plane: str, offset: float) -> cq.Plane:
    """A base plane moved along its normal."""
    return offset_plane(cq.Plane.named(plane), offset)


@operation("OP_SKETCH_ON_FACE", returns="plane", labels=("face_workplane",), role="construction",
           args=[Arg("face", Selection("faces", single=True)), Arg("offset", LENGTH, 0, "along the outward normal")])
def sketch_on_face(face: cq.Face, offset: float) -> cq.Plane:
    """A workplane on a planar face (origin at the face's bounding-box centre, normal outward)."""
    return plane_from_face(face, offset)


# closed sketches ----------------------------------------------------------------------------
@operation("OP_SKETCH_RECT", returns="sketch", labels=("rectangular_profile",), role="construction",
           args=[_PLANE, Arg("width", LENGTH), Arg("height", LENGTH), _CENTER, _ANGLE])
def sketch_rectangle(plane: cq.Plane, width: float, height: float, center: tuple[float, float], angle: float) -> Profile:
    """A rectangle (``width`` along local x, ``height`` along local y)."""
    _positive("sketch_rectangle", width=width, height=height)
    return _sketch(plane, lambda s: s.rect(width, height), center, angle)


@operation("OP_SKETCH_ROUNDED_RECT", returns="sketch", labels=("rounded_rect_profile",), role="construction",
           args=[_PLANE, Arg("width", LENGTH), Arg("height", LENGTH), Arg("corner_radius", LENGTH), _CENTER, _ANGLE])
def sketch_rounded_rectangle(plane: cq.Plane, width: float, height: float, corner_radius: float,
                             center: tuple[float, float], angle: float) -> Profile:
    """A rectangle with rounded corners."""
    _positive("sketch_rounded_rectangle", width=width, height=height, corner_radius=corner_radius)
    if corner_radius * 2 >= min(width, height):
        raise BuildError("sketch_rounded_rectangle: corner_radius must be below half the smaller side")
    return _sketch(plane, lambda s: s.rect(width, height).reset().vertices().fillet(corner_radius), center, angle)


@operation("OP_SKETCH_CIRCLE", returns="sketch", labels=("circular_profile",), role="construction",
           args=[_PLANE, Arg("radius", LENGTH), _CENTER])
def sketch_circle(plane: cq.Plane, radius: float, center: tuple[float, float]) -> Profile:
    """A circle."""
    _positive("sketch_circle", radius=radius)
    return _sketch(plane, lambda s: s.circle(radius), center)


@operation("OP_SKETCH_ANNULUS", returns="sketch", labels=("annular_profile",), role="construction",
           args=[_PLANE, Arg("outer_radius", LENGTH), Arg("inner_radius", LENGTH), _CENTER])
def sketch_annulus(plane: cq.Plane, outer_radius: float, inner_radius: float, center: tuple[float, float]) -> Profile:
    """A ring between two concentric circles."""
    _positive("sketch_annulus", inner_radius=inner_radius)
    if inner_radius >= outer_radius:
        raise BuildError("sketch_annulus: inner_radius must be smaller than outer_radius")
    return _sketch(plane, lambda s: s.circle(outer_radius).circle(inner_radius, mode="s"), center)


@operation("OP_SKETCH_POLYGON", returns="sketch", labels=("polygon_profile",), role="construction",
           args=[_PLANE, Arg("sides", Count(3)), Arg("diameter", LENGTH, doc="circumscribed diameter"), _CENTER, _ANGLE])
def sketch_polygon(plane: cq.Plane, sides: int, diameter: float, center: tuple[float, float], angle: float) -> Profile:
    """A regular polygon."""
    _positive("sketch_polygon", diameter=diameter)
    return _sketch(plane, lambda s: s.regularPolygon(diameter / 2, sides), center, angle)


@operation("OP_SKETCH_SLOT", returns="sketch", labels=("slot_profile",), role="construction",
           args=[_PLANE, Arg("length", LENGTH, doc="distance between the end centres"), Arg("width", LENGTH),
                 _CENTER, _ANGLE])
def sketch_slot(plane: cq.Plane, length: float, width: float, center: tuple[float, float], angle: float) -> Profile:
    """An obround slot."""
    _positive("sketch_slot", length=length, width=width)
    return _sketch(plane, lambda s: s.slot(length, width), center, angle)


@operation("OP_SKETCH_POLYLINE", returns="sketch", labels=("polyline_profile", "irregular_profile"),
           role="construction", args=[_PLANE, Arg("points", PointList(3), doc="vertices, closed automatically")])
def sketch_polyline(plane: cq.Plane, points: list[tuple[float, float]]) -> Profile:
    """A closed polygon through the given points."""
    wire = cq.Wire.makePolygon([cq.Vector(x, y, 0) for x, y in points], close=True)
    return _profile(plane, local_face(wire))


@operation("OP_SKETCH_ARC_PROFILE", returns="sketch", labels=("arched_profile",), role="construction",
           args=[_PLANE, Arg("width", LENGTH), Arg("height", LENGTH, doc="height of the straight sides"),
                 Arg("arc_height", LENGTH, doc="rise of the top arc above the sides"), _CENTER])
def sketch_arc_profile(plane: cq.Plane, width: float, height: float, arc_height: float, center: tuple[float, float]) -> Profile:
    """A tombstone profile: a rectangle whose top side is a circular arc (base centred on ``center``)."""
    _positive("sketch_arc_profile", width=width, height=height, arc_height=arc_height)
    cx, cy = center
    p = [cq.Vector(cx + x, cy + y, 0) for x, y in
         [(-width / 2, 0), (width / 2, 0), (width / 2, height), (0, height + arc_height), (-width / 2, height)]]
    edges = [cq.Edge.makeLine(p[0], p[1]), cq.Edge.makeLine(p[1], p[2]),
             cq.Edge.makeThreePointArc(p[2], p[3], p[4]), cq.Edge.makeLine(p[4], p[0])]
    return _profile(plane, local_face(cq.Wire.assembleEdges(edges)))


@operation("OP_SKETCH_SPLINE", returns="sketch", labels=("spline_profile", "organic_profile"),
           role="construction", args=[_PLANE, Arg("points", PointList(3), doc="points of a closed smooth curve")])
def sketch_spline(plane: cq.Plane, points: list[tuple[float, float]]) -> Profile:
    """A closed periodic spline through the given points."""
    edge = cq.Edge.makeSpline([cq.Vector(x, y, 0) for x, y in points], periodic=True)
    return _profile(plane, local_face(cq.Wire.assembleEdges([edge])))


# paths --------------------------------------------------------------------------------------
@operation("OP_PATH_POLYLINE", returns="path", labels=("sweep_path",), role="construction",
           args=[_PLANE, Arg("points", PointList(2), doc="open polyline vertices")])
def path_polyline(plane: cq.Plane, points: list[tuple[float, float]]) -> cq.Wire:
    """An open polyline path in a plane."""
    return cq.Wire.makePolygon([plane.toWorldCoords(p) for p in points], close=False)


@operation("OP_PATH_BEND", returns="path", labels=("bent_pipe_path",), role="construction",
           args=[_PLANE, Arg("length_a", LENGTH, doc="first leg, along local +y"),
                 Arg("length_b", LENGTH, doc="second leg, along local +x"), Arg("bend_radius", LENGTH)])
def path_bend(plane: cq.Plane, length_a: float, length_b: float, bend_radius: float) -> cq.Wire:
    """An L-shaped path with a circular bend, starting at the plane origin along local +y."""
    _positive("path_bend", bend_radius=bend_radius)
    if bend_radius >= min(length_a, length_b):
        raise BuildError("path_bend: bend_radius must be shorter than both legs")
    r = bend_radius
    w = plane.toWorldCoords
    c = (r, length_a - r)
    mid = (c[0] - r * math.cos(math.pi / 4), c[1] + r * math.sin(math.pi / 4))
    edges = [cq.Edge.makeLine(w((0, 0)), w((0, length_a - r))),
             cq.Edge.makeThreePointArc(w((0, length_a - r)), w(mid), w((r, length_a))),
             cq.Edge.makeLine(w((r, length_a)), w((length_b, length_a)))]
    return cq.Wire.assembleEdges(edges)


@operation("OP_PATH_ARC", returns="path", labels=("arc_path",), role="construction",
           args=[_PLANE, Arg("radius", LENGTH), Arg("angle", SCALAR, 90, "sweep angle, degrees")])
def path_arc(plane: cq.Plane, radius: float, angle: float) -> cq.Wire:
    """A circular arc starting at the plane origin along local +y, turning toward +x."""
    _positive("path_arc", radius=radius)
    if not 0 < angle < 360:
        raise BuildError("path_arc: angle must be in (0, 360)")

    def at(theta_deg: float) -> cq.Vector:
        t = math.radians(theta_deg)
        return plane.toWorldCoords((radius - radius * math.cos(t), radius * math.sin(t)))

    return cq.Wire.assembleEdges([cq.Edge.makeThreePointArc(at(0), at(angle / 2), at(angle))])

