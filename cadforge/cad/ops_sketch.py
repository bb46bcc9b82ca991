"""Sketches, workplanes and sweep paths of the FllumaOne dialect.

Every closed sketch writes the token ``OP_SKETCH`` with ``profile_type=<type>`` (``polygon``,
``rectangle``, ``circle``, ...), the id base ``sketch``, the variable ``sketch`` and the role
``profile_definition``. Our extension keyword ``plane`` comes first after ``name`` (default
``'XY'``).

Conventions:

* Sketch coordinates are local to the sketch plane: for a named plane CadQuery's (``'XY'``: x = X,
  y = Y; ``'XZ'``: x = X, y = Z; ``'YZ'``: x = Y, y = Z); a workplane feature brings its own.
* On a face (``workplane_on_face``, ``sketch_on_face``) the plane is CadQuery's ``ProjectedOrigin``
  workplane of the face (:func:`cadforge.cad.kernel.face_workplane`): its origin is the global origin
  projected onto the face, so a centre ``[x, y]`` on a top face is the global point (x, y).
* ``sketch_polygon`` cleans what real programs write: repeated points (a closing point equal to the
  first one), collinear points and back-tracking spikes (a vertex whose edges run back on each
  other) are dropped before the face is built. A self-intersecting outline (the real
  ``cross_tab_profile_mount`` writes one, and the real runtime built it) is split at its crossings
  and the regions it encloses (the bounded faces of the split, whatever their winding) are fused
  into one face, e.g. a pentagram gives the star. Where those regions do not make one piece
  (loops that meet only at a crossing point, like a bow-tie's two triangles, or the real cross tab
  whose arm was written upside down: a bar and two tabs touching at corners), the points are
  read as the corners of a star-shaped outline listed out of order: they are taken in angular
  order around their centroid (the bow-tie becomes its square; the cross tab a plate under its
  boss, its steps cut as chamfers). An outline that gives no valid face even so is an error.
  ``closed=False`` asks for no closing edge: the points must then come back to the first point
  themselves (a profile is a closed face; open lines are ``path_polyline``'s).
* ``sketch_circle`` records ``segments`` (the real programs' polygon resolution) and draws an
  exact circle.
* ``sketch_on_face``'s ``profile='circle'`` draws a circle of diameter ``width`` (``height`` is
  recorded, not used); ``centered=False`` puts the profile's lower-left corner (of its bounding
  box) on ``center``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, TypeVar

import cadquery as cq
from OCP.BRepAlgoAPI import BRepAlgoAPI_Splitter
from OCP.TopTools import TopTools_ListOfShape

from cadforge.cad.kernel import Profile, face_workplane, local_face, offset_plane, place, sketch_face
from cadforge.cad.registry import (
    FACE,
    LENGTH,
    POINT2,
    SCALAR,
    Arg,
    Choice,
    Count,
    Flag,
    PlaneRef,
    PointList,
    operation,
)
from cadforge.cad.targets import FaceOn
from cadforge.errors import BuildError

Point2 = tuple[float, float]
KernelFn = TypeVar("KernelFn", bound=Callable[..., Any])
_PLANE = Arg("plane", PlaneRef(), "XY", "sketch plane: 'XY', 'XZ', 'YZ' or a workplane feature")
_CENTER = Arg("center", POINT2, (0, 0), "centre in plane coordinates")
_ANGLE = Arg("angle", SCALAR, 0, "rotation in the plane, degrees")


REAL_PROFILES = ("polygon", "rectangle", "circle")
"""The profile types of the real ``OP_SKETCH``; cadforge's other sketches are its own ops in the same style."""


def _circle_extra(args: dict[str, Any]) -> dict[str, Any]:
    return {} if "segments" in args else {"segments": 64}


def _sketch_op(profile_type: str, semantic: str, args: list[Arg]) -> Callable[[KernelFn], KernelFn]:
    """The declaration of a closed sketch: the real ``OP_SKETCH`` told apart by ``profile_type`` (polygon,
    rectangle, circle), or, for cadforge's own profiles, ``OP_SKETCH_<TYPE>`` with the id base
    ``sketch_<type>`` (the method name), as the dialect names ops it has no row for."""
    if profile_type in REAL_PROFILES:
        return operation("OP_SKETCH", returns="sketch", base="sketch", variable="sketch", role="profile_definition",
                         semantic=semantic, ir_fixed={"profile_type": profile_type}, args=args,
                         ir_extra=_circle_extra if profile_type == "circle" else None)
    return operation(f"OP_SKETCH_{profile_type.upper()}", returns="sketch", base=f"sketch_{profile_type}", variable="sketch",
                     role="profile_definition", semantic=semantic, args=args)


def _path_op(token: str, semantic: str, args: list[Arg]) -> Callable[[KernelFn], KernelFn]:
    return operation(token, returns="path", base=token.removeprefix("OP_").lower(), variable="path",
                     role="profile_definition", semantic=semantic, args=args)


def _profile(plane: cq.Plane, face: cq.Face) -> Profile:
    return Profile(plane, place(face, plane))


def _sketch(plane: cq.Plane, build: Callable[[cq.Sketch], cq.Sketch], center: Point2, angle: float = 0) -> Profile:
    sk = cq.Sketch().push([cq.Location(cq.Vector(center[0], center[1], 0), cq.Vector(0, 0, 1), angle)])
    return _profile(plane, sketch_face(build(sk)))


def _positive(where: str, **values: float) -> None:
    for name, value in values.items():
        if not value > 0:
            raise BuildError(f"{where}: {name} must be positive, got {value:g}")


def clean_polygon(points: list[Point2], where: str = "sketch_polygon") -> list[Point2]:
    """The vertices of a simple polygon through ``points``: repeats, collinear points and spikes dropped.

    The result is counter-clockwise (a positive area in the sketch plane).
    """
    pts = [(float(x), float(y)) for x, y in points]
    scale = max([abs(c) for p in pts for c in p] + [1.0])
    tol = 1e-9 * scale
    changed = True
    while changed and len(pts) >= 3:
        changed = False
        for i, cur in enumerate(pts):
            prev, nxt = pts[i - 1], pts[(i + 1) % len(pts)]
            ax, ay = cur[0] - prev[0], cur[1] - prev[1]
            bx, by = nxt[0] - cur[0], nxt[1] - cur[1]
            la, lb = math.hypot(ax, ay), math.hypot(bx, by)
            if la < tol or lb < tol or abs(ax * by - ay * bx) <= 1e-9 * la * lb:
                del pts[i]
                changed = True
                break
    if len(pts) < 3:
        raise BuildError(f"{where}: the points enclose no area (fewer than 3 corners once repeated and collinear points are dropped)")
    area = sum(pts[i - 1][0] * p[1] - p[0] * pts[i - 1][1] for i, p in enumerate(pts)) / 2
    return pts if area > 0 else pts[::-1]


def _polygon_wire(pts: list[Point2]) -> cq.Wire:
    return cq.Wire.makePolygon([cq.Vector(x, y, 0) for x, y in pts], close=True)


def enclosed_regions(pts: list[Point2]) -> list[cq.Face]:
    """The bounded faces into which the closed polyline through ``pts`` splits its plane (z = 0).

    OCCT's general fuse (``BRepAlgoAPI_Splitter``) splits a frame face larger than the outline by
    the outline's edges; the pieces that do not reach the frame are the enclosed regions.
    """
    xs, ys = [p[0] for p in pts], [p[1] for p in pts]
    margin = max(max(xs) - min(xs), max(ys) - min(ys), 1.0)
    x0, x1, y0, y1 = min(xs) - margin, max(xs) + margin, min(ys) - margin, max(ys) + margin
    frame = local_face(_polygon_wire([(x0, y0), (x1, y0), (x1, y1), (x0, y1)]))
    arguments, tools = TopTools_ListOfShape(), TopTools_ListOfShape()
    arguments.Append(frame.wrapped)
    for i, end in enumerate(pts):
        tools.Append(cq.Edge.makeLine(cq.Vector(*pts[i - 1], 0), cq.Vector(*end, 0)).wrapped)
    splitter = BRepAlgoAPI_Splitter()
    splitter.SetArguments(arguments)
    splitter.SetTools(tools)
    splitter.Build()
    if not splitter.IsDone():  # pragma: no cover - OCCT splits planar line arrangements reliably
        return []
    inset = 1e-6 * margin
    regions = []
    for face in cq.Shape.cast(splitter.Shape()).Faces():
        box = face.BoundingBox()
        if box.xmin > x0 + inset and box.xmax < x1 - inset and box.ymin > y0 + inset and box.ymax < y1 - inset:
            regions.append(face)
    return regions


def _fused_region(pts: list[Point2]) -> cq.Face | None:
    """The enclosed regions of a self-intersecting outline fused into one face, or None if they are not one piece."""
    regions = enclosed_regions(pts)
    if not regions:
        return None
    merged = regions[0].fuse(*regions[1:]).clean() if len(regions) > 1 else regions[0]
    faces = merged.Faces()
    if len(faces) != 1:
        return None
    face = local_face(faces[0].outerWire(), list(faces[0].innerWires()))
    return face if face.isValid() else None


def star_order(pts: list[Point2]) -> list[Point2]:
    """``pts`` in angular order around their centroid (the vertex mean), ties broken by distance."""
    cx, cy = sum(p[0] for p in pts) / len(pts), sum(p[1] for p in pts) / len(pts)
    return sorted(pts, key=lambda p: (math.atan2(p[1] - cy, p[0] - cx), math.hypot(p[0] - cx, p[1] - cy)))


def _polygon_face(points: list[Point2], where: str) -> cq.Face:
    """The face of a polygon outline; a self-intersecting one is repaired (see the module docstring)."""
    pts = clean_polygon(points, where)
    face = local_face(_polygon_wire(pts))
    if face.isValid():
        return face
    fused = _fused_region(pts)
    if fused is not None:
        return fused
    star = clean_polygon(star_order(pts), where)
    face = local_face(_polygon_wire(star))
    if not face.isValid():
        raise BuildError(f"{where}: the outline crosses itself and neither its enclosed regions nor its points in "
                         "angular order make one face")
    return face


# workplanes ---------------------------------------------------------------------------------
@operation("OP_WORKPLANE", returns="plane", base="workplane", variable="workplane", role="profile_definition",
           semantic="workplane",
           args=[Arg("plane", Choice("XY", "XZ", "YZ"), "XY"), Arg("offset", LENGTH, 0, "along the normal")])
def workplane(plane: str, offset: float) -> cq.Plane:
    """A base plane moved along its normal."""
    return offset_plane(cq.Plane.named(plane), offset)


@operation("OP_WORKPLANE_ON_FACE", returns="plane", base="workplane_on_face", variable="workplane", role="profile_definition",
           semantic="face_workplane",
           args=[Arg("target", FACE), Arg("offset", LENGTH, 0, "along the outward normal")])
def workplane_on_face(target: FaceOn, offset: float) -> cq.Plane:
    """The workplane of a planar face (CadQuery's ProjectedOrigin workplane), moved along its outward normal."""
    return face_workplane(target.face, offset, "workplane_on_face")


def _face_sketch_extra(args: dict[str, Any]) -> dict[str, Any]:
    """What the IR writes of ``sketch_on_face`` when the call left it out, and the ``workplane`` it names."""
    extra: dict[str, Any] = {}
    if "center" not in args:
        extra["center"] = [0, 0]
    if "centered" not in args:
        extra["centered"] = True
    target = args.get("target")
    if isinstance(target, dict) and "ref" in target:
        selector = target.get("select", "top_face")
        extra["workplane"] = {"feature": target["ref"], "selector": selector, "source": f"{target['ref']}.{selector}"}
    return extra


@operation("OP_SKETCH_ON_FACE", returns="sketch", base="face_sketch", variable="sketch", role="profile_definition",
           semantic="face_sketch", ir_extra=_face_sketch_extra,
           args=[Arg("target", FACE), Arg("profile", Choice("rectangle", "circle")), Arg("width", LENGTH),
                 Arg("height", LENGTH), Arg("center", POINT2, (0, 0), "global X/Y on the face"),
                 Arg("centered", Flag(), True, "centre the profile on center (else its lower-left corner)")])
def sketch_on_face(target: FaceOn, profile: str, width: float, height: float, center: Point2, centered: bool) -> Profile:
    """A rectangle (or a circle of diameter ``width``) on a planar face of a solid."""
    _positive("sketch_on_face", width=width, height=height)
    plane = face_workplane(target.face, 0.0, "sketch_on_face")
    w, h = (width, height) if profile == "rectangle" else (width, width)
    cx, cy = center if centered else (center[0] + w / 2, center[1] + h / 2)
    if profile == "rectangle":
        return _sketch(plane, lambda s: s.rect(w, h), (cx, cy))
    return _sketch(plane, lambda s: s.circle(w / 2), (cx, cy))


# closed sketches ----------------------------------------------------------------------------
@_sketch_op("polygon", "polygon_profile",
            [_PLANE, Arg("points", PointList(3), doc="the outline's vertices [[x, y], ...]"),
             Arg("closed", Flag(), True, "join the last point to the first")])
def sketch_polygon(plane: cq.Plane, points: list[Point2], closed: bool) -> Profile:
    """A polygon through the given points (see the module docstring for the cleaning)."""
    if not closed:
        first, last = points[0], points[-1]
        if math.hypot(first[0] - last[0], first[1] - last[1]) > 1e-9 * max(1.0, *map(abs, first)):
            raise BuildError("sketch_polygon: closed=False needs points that come back to the first point "
                             "(a profile is closed; an open line is a path_polyline)")
    return _profile(plane, _polygon_face(points, "sketch_polygon"))


@_sketch_op("rectangle", "rectangle_profile",
            [_PLANE, Arg("width", LENGTH, doc="along local x"), Arg("height", LENGTH, doc="along local y"),
             _CENTER, _ANGLE])
def sketch_rectangle(plane: cq.Plane, width: float, height: float, center: Point2, angle: float) -> Profile:
    """A rectangle centred on ``center``."""
    _positive("sketch_rectangle", width=width, height=height)
    return _sketch(plane, lambda s: s.rect(width, height), center, angle)


@_sketch_op("circle", "circle_profile",
            [_PLANE, Arg("radius", LENGTH), Arg("segments", Count(3), 64, "polygon resolution, recorded (the circle is exact)"),
             _CENTER])
def sketch_circle(plane: cq.Plane, radius: float, segments: int, center: Point2) -> Profile:
    """An exact circle (``segments`` is recorded only)."""
    _positive("sketch_circle", radius=radius)
    return _sketch(plane, lambda s: s.circle(radius), center)


@_sketch_op("rounded_rectangle", "rounded_rectangle_profile",
            [_PLANE, Arg("width", LENGTH), Arg("height", LENGTH), Arg("corner_radius", LENGTH), _CENTER, _ANGLE])
def sketch_rounded_rectangle(plane: cq.Plane, width: float, height: float, corner_radius: float,
                             center: Point2, angle: float) -> Profile:
    """A rectangle with rounded corners."""
    _positive("sketch_rounded_rectangle", width=width, height=height, corner_radius=corner_radius)
    if corner_radius * 2 >= min(width, height):
        raise BuildError("sketch_rounded_rectangle: corner_radius must be below half the smaller side")
    return _sketch(plane, lambda s: s.rect(width, height).reset().vertices().fillet(corner_radius), center, angle)


@_sketch_op("annulus", "annulus_profile",
            [_PLANE, Arg("outer_radius", LENGTH), Arg("inner_radius", LENGTH), _CENTER])
def sketch_annulus(plane: cq.Plane, outer_radius: float, inner_radius: float, center: Point2) -> Profile:
    """A ring between two concentric circles."""
    _positive("sketch_annulus", inner_radius=inner_radius)
    if inner_radius >= outer_radius:
        raise BuildError("sketch_annulus: inner_radius must be smaller than outer_radius")
    return _sketch(plane, lambda s: s.circle(outer_radius).circle(inner_radius, mode="s"), center)


@_sketch_op("regular_polygon", "regular_polygon_profile",
            [_PLANE, Arg("sides", Count(3)), Arg("diameter", LENGTH, doc="circumscribed diameter"), _CENTER, _ANGLE])
def sketch_regular_polygon(plane: cq.Plane, sides: int, diameter: float, center: Point2, angle: float) -> Profile:
    """A regular polygon (one vertex on local +x before ``angle``)."""
    _positive("sketch_regular_polygon", diameter=diameter)
    return _sketch(plane, lambda s: s.regularPolygon(diameter / 2, sides), center, angle)


@_sketch_op("slot", "slot_profile",
            [_PLANE, Arg("length", LENGTH, doc="distance between the end centres"), Arg("width", LENGTH),
             _CENTER, _ANGLE])
def sketch_slot(plane: cq.Plane, length: float, width: float, center: Point2, angle: float) -> Profile:
    """An obround slot along local x."""
    _positive("sketch_slot", length=length, width=width)
    return _sketch(plane, lambda s: s.slot(length, width), center, angle)


@_sketch_op("arc_profile", "arc_profile",
            [_PLANE, Arg("width", LENGTH), Arg("height", LENGTH, doc="height of the straight sides"),
             Arg("arc_height", LENGTH, doc="rise of the top arc above the sides"), _CENTER])
def sketch_arc_profile(plane: cq.Plane, width: float, height: float, arc_height: float, center: Point2) -> Profile:
    """A tombstone profile: a rectangle whose top side is a circular arc (base centred on ``center``)."""
    _positive("sketch_arc_profile", width=width, height=height, arc_height=arc_height)
    cx, cy = center
    p = [cq.Vector(cx + x, cy + y, 0) for x, y in
         [(-width / 2, 0), (width / 2, 0), (width / 2, height), (0, height + arc_height), (-width / 2, height)]]
    edges = [cq.Edge.makeLine(p[0], p[1]), cq.Edge.makeLine(p[1], p[2]),
             cq.Edge.makeThreePointArc(p[2], p[3], p[4]), cq.Edge.makeLine(p[4], p[0])]
    return _profile(plane, local_face(cq.Wire.assembleEdges(edges)))


@_sketch_op("spline", "spline_profile",
            [_PLANE, Arg("points", PointList(3), doc="points of a closed smooth curve")])
def sketch_spline(plane: cq.Plane, points: list[Point2]) -> Profile:
    """A closed periodic spline through the given points."""
    edge = cq.Edge.makeSpline([cq.Vector(x, y, 0) for x, y in points], periodic=True)
    face = local_face(cq.Wire.assembleEdges([edge]))
    if not face.isValid():
        raise BuildError("sketch_spline: the closed curve crosses itself")
    return _profile(plane, face)


# paths --------------------------------------------------------------------------------------
@_path_op("OP_PATH_POLYLINE", "sweep_path",
          [_PLANE, Arg("points", PointList(2), doc="open polyline vertices")])
def path_polyline(plane: cq.Plane, points: list[Point2]) -> cq.Wire:
    """An open polyline path in a plane."""
    return cq.Wire.makePolygon([plane.toWorldCoords(p) for p in points], close=False)


@_path_op("OP_PATH_BEND", "bent_path",
          [_PLANE, Arg("length_a", LENGTH, doc="first leg, along local +y"),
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


@_path_op("OP_PATH_ARC", "arc_path",
          [_PLANE, Arg("radius", LENGTH), Arg("angle", SCALAR, 90, "sweep angle, degrees")])
def path_arc(plane: cq.Plane, radius: float, angle: float) -> cq.Wire:
    """A circular arc starting at the plane origin along local +y, turning toward +x."""
    _positive("path_arc", radius=radius)
    if not 0 < angle < 360:
        raise BuildError("path_arc: angle must be in (0, 360)")

    def at(theta_deg: float) -> cq.Vector:
        t = math.radians(theta_deg)
        return plane.toWorldCoords((radius - radius * math.cos(t), radius * math.sin(t)))

    return cq.Wire.assembleEdges([cq.Edge.makeThreePointArc(at(0), at(angle / 2), at(angle))])
