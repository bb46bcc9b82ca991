"""Solids from sketches (extrude, revolve, loft, sweep, pipe), booleans, transforms and patterns.

Conventions:

* ``extrude`` rises from the sketch plane along its normal (``direction='reverse'``: against it,
  ``'both'``: half each way).
* ``revolve``: the profile's local x is the radius and its local y the height: the profile is laid
  on the global XZ half-plane (local x -> X, local y -> Z) and revolved about the global Z axis
  (``axis`` 'X' / 'Y', our extension, then tips that Z axis onto X / Y, as for the primitives).
  A profile that crosses its own y axis (x < 0 and x > 0) is an error; a partial ``angle`` starts
  at the +X side and turns counter-clockwise about the axis.
* ``loft`` joins the outer outlines of its profiles in order (holes are lofted too when every
  profile has the same number of them).
* ``translate`` and ``rotate`` move a solid or a sketch (a sketch keeps its plane coordinates:
  the plane moves with it); ``rotate`` turns about a global axis through the origin.
* ``linear_pattern``: the union of ``count`` copies of the target, copy i moved by i * ``step``.
  ``circular_pattern``: the union of ``count`` copies turned about the global ``axis`` through the
  origin by ``angle / count`` (a full 360) or ``angle / (count - 1)`` (a partial angle).
  ``mirror``: the target joined with its image across the plane through the origin normal to
  ``axis`` ('X' -> the YZ plane); ``plane`` ('YZ' | 'XZ' | 'XY'), our extension, names the mirror
  plane itself and then wins over ``axis``. A pattern or mirror of a body that does not overlap
  its copies is several solids: join it to a body that connects them.
"""

from __future__ import annotations

import math
from typing import Literal

import cadquery as cq

from cadforge.cad.kernel import AXES, Profile, cut, extrude_profile, fuse, intersect, require_solid, single_solid, size_of
from cadforge.cad.registry import (
    LENGTH,
    OPTIONAL_LENGTH,
    POINT3,
    SCALAR,
    Arg,
    Choice,
    Count,
    FeatureList,
    FeatureRef,
    Flag,
    OptionalChoice,
    operation,
)
from cadforge.errors import BuildError

Vec3 = tuple[float, float, float]
_TARGET = Arg("target", FeatureRef("solid"), doc="the solid to operate on")
_TOOL = Arg("tool", FeatureRef("solid"), doc="the solid to combine with the target")
# moves, patterns and mirrors write their target as a DEP only (no TARGET), as the real IR does
_MOVABLE = Arg("target", FeatureRef("solid|sketch", place="dep"), doc="the solid or sketch to move")
_COPIED = Arg("target", FeatureRef("solid", place="dep"), doc="the solid to copy")
_PROFILE = Arg("profile", FeatureRef("sketch"))
_AXIS = Arg("axis", Choice("Z", "X", "Y"), "Z", "global axis through the origin")
_PLANE_NORMAL: dict[str, Literal["YZ", "XZ", "XY"]] = {"X": "YZ", "Y": "XZ", "Z": "XY"}


def _tip(axis: str, shape: cq.Shape) -> cq.Shape:
    """A shape built about global Z turned so that Z lies on ``axis``."""
    if axis == "X":
        return shape.rotate(cq.Vector(), cq.Vector(0, 1, 0), 90)
    if axis == "Y":
        return shape.rotate(cq.Vector(), cq.Vector(1, 0, 0), -90)
    return shape


def _rotated(v: cq.Vector, axis: cq.Vector, angle: float) -> cq.Vector:
    """``v`` turned by ``angle`` degrees about the unit ``axis`` through the origin (Rodrigues)."""
    a = math.radians(angle)
    k = axis.normalized()
    return v * math.cos(a) + k.cross(v) * math.sin(a) + k * (k.dot(v) * (1 - math.cos(a)))


# solids from sketches -----------------------------------------------------------------------
@operation("OP_EXTRUDE", returns="solid", base="extrude", variable="solid", role="secondary_feature",
           semantic="extruded_body",
           args=[_PROFILE, Arg("height", LENGTH, doc="extrusion length"),
                 Arg("direction", Choice("normal", "reverse", "both"), "normal", "'both' is symmetric about the sketch plane"),
                 Arg("taper", SCALAR, 0, "draft angle, degrees")])
def extrude(profile: Profile, height: float, direction: str, taper: float) -> cq.Shape:
    """Extrude a sketch along its plane normal."""
    if not height > 0:
        raise BuildError(f"extrude: height must be positive, got {height:g}")
    if direction == "normal":
        return extrude_profile(profile, height, taper=taper)
    if direction == "reverse":
        return extrude_profile(profile, -height, taper=taper)
    return extrude_profile(profile, height, start=-height / 2, taper=taper)


@operation("OP_REVOLVE", returns="solid", base="revolve", variable="revolved", role="secondary_feature",
           semantic="revolved_solid",
           args=[_PROFILE, Arg("angle", SCALAR, 360, "degrees"), Arg("axis", Choice("Z", "X", "Y"), "Z",
                                                                     "the global axis the profile's y axis is laid on")])
def revolve(profile: Profile, angle: float, axis: str) -> cq.Shape:
    """Revolve a sketch (x = radius, y = height) about the global Z axis (see the module docstring)."""
    if not 0 < angle <= 360:
        raise BuildError(f"revolve: angle must be in (0, 360], got {angle:g}")
    local = profile.face.moved(profile.plane.location.inverse)
    box = local.BoundingBox()
    eps = 1e-7 * max(1.0, box.DiagonalLength)
    if box.xmin < -eps and box.xmax > eps:
        raise BuildError(f"revolve: the profile crosses the revolution axis (its x runs from {box.xmin:g} to {box.xmax:g}); "
                         "draw it on one side of x = 0")
    section = local.moved(cq.Plane.named("XZ").location)
    solid = cq.Solid.revolve(section, angle, cq.Vector(0, 0, 0), cq.Vector(0, 0, 1))
    return _tip(axis, single_solid(solid))


def _loft_wires(wires: list[cq.Wire], ruled: bool) -> cq.Shape:
    return cq.Solid.makeLoft(wires, ruled)


@operation("OP_LOFT", returns="solid", base="loft", variable="loft", role="secondary_feature", semantic="lofted_body",
           args=[Arg("profiles", FeatureList("sketch"), doc="the sections, in order"),
                 Arg("ruled", Flag(), False, "straight faces between sections")])
def loft(profiles: list[Profile], ruled: bool) -> cq.Shape:
    """A solid through two or more section sketches."""
    solid = _loft_wires([p.outer for p in profiles], ruled)
    holes = [p.inners for p in profiles]
    if holes[0] and all(len(h) == len(holes[0]) for h in holes):
        for i in range(len(holes[0])):
            solid = cut(solid, _loft_wires([h[i] for h in holes], ruled))
    return single_solid(solid)


@operation("OP_SWEEP", returns="solid", base="sweep", variable="swept", role="secondary_feature", semantic="swept_body",
           args=[_PROFILE, Arg("path", FeatureRef("path")),
                 Arg("transition", Choice("round", "right", "transformed"), "round", "corner treatment at path kinks")])
def sweep(profile: Profile, path: cq.Wire, transition: Literal["round", "right", "transformed"]) -> cq.Shape:
    """Sweep a sketch (placed at the path's start) along a path."""
    return single_solid(cq.Solid.sweep(profile.outer, profile.inners, path, True, False, None, transition))


@operation("OP_PIPE", returns="solid", base="pipe", variable="pipe", role="primary_body", semantic="pipe_run",
           first_solid_rule=True,
           args=[Arg("path", FeatureRef("path")), Arg("radius", LENGTH),
                 Arg("inner_radius", OPTIONAL_LENGTH, None, "bore radius (None: a solid rod)")])
def pipe(path: cq.Wire, radius: float, inner_radius: float | None) -> cq.Shape:
    """A round tube (or rod) along a path, mitred where a polyline path turns.

    Mitred ("right") corners keep every face a plane or a cylinder. Rounded corners would be
    surfaces of revolution, and OCCT's STEP round trip returns such a face with the complement
    of its angle (a 90 degree elbow comes back as 270 degrees)."""
    if not radius > 0 or (inner_radius is not None and not 0 < inner_radius < radius):
        raise BuildError("pipe: need radius > 0 and 0 < inner_radius < radius")
    start = path.startPoint()
    tangent = path.tangentAt(0)
    outer = cq.Wire.makeCircle(radius, start, tangent)
    inners = [cq.Wire.makeCircle(inner_radius, start, tangent)] if inner_radius else []
    return single_solid(cq.Solid.sweep(outer, inners, path, True, False, None, "right"))


# booleans -----------------------------------------------------------------------------------
@operation("OP_BOOLEAN_JOIN", returns="solid", base="join", variable="join", role="secondary_feature",
           semantic="joined_body", args=[_TARGET, _TOOL])
def boolean_join(target: cq.Shape, tool: cq.Shape) -> cq.Shape:
    """Boolean union."""
    return fuse(require_solid(target, "boolean_join target"), require_solid(tool, "boolean_join tool"))


@operation("OP_BOOLEAN_CUT", returns="solid", base="cut", variable="cut", role="functional_feature",
           semantic="cut_body", args=[_TARGET, _TOOL])
def boolean_cut(target: cq.Shape, tool: cq.Shape) -> cq.Shape:
    """Boolean difference (target minus tool)."""
    result = cut(require_solid(target, "boolean_cut target"), require_solid(tool, "boolean_cut tool"))
    if not result.Solids():
        raise BuildError("boolean_cut: the tool removes the whole target")
    return result


@operation("OP_BOOLEAN_INTERSECT", returns="solid", base="intersect", variable="intersect", role="secondary_feature",
           semantic="intersected_body", args=[_TARGET, _TOOL])
def boolean_intersect(target: cq.Shape, tool: cq.Shape) -> cq.Shape:
    """Boolean intersection."""
    result = intersect(require_solid(target, "boolean_intersect target"), require_solid(tool, "boolean_intersect tool"))
    if not result.Solids():
        raise BuildError("boolean_intersect: the target and the tool do not overlap")
    return result


# transforms ---------------------------------------------------------------------------------
@operation("OP_TRANSLATE", returns="solid|sketch", base="translate", variable="moved", role="secondary_feature",
           semantic="placement", args=[_MOVABLE, Arg("offset", POINT3, doc="[dx, dy, dz]")])
def translate(target: cq.Shape | Profile, offset: Vec3) -> cq.Shape | Profile:
    """Move a solid, or a sketch with its plane."""
    v = cq.Vector(*offset)
    if isinstance(target, Profile):
        plane = cq.Plane(origin=target.plane.origin + v, xDir=target.plane.xDir, normal=target.plane.zDir)
        return Profile(plane, target.face.translate(v))
    return target.translate(v)


@operation("OP_ROTATE", returns="solid|sketch", base="rotate", variable="rotated", role="secondary_feature",
           semantic="rotation", args=[_MOVABLE, Arg("angle", SCALAR, doc="degrees, counter-clockwise about the axis"), _AXIS])
def rotate(target: cq.Shape | Profile, angle: float, axis: str) -> cq.Shape | Profile:
    """Turn a solid or a sketch about a global axis through the origin."""
    k = AXES[axis]
    if isinstance(target, Profile):
        p = target.plane
        plane = cq.Plane(origin=_rotated(p.origin, k, angle), xDir=_rotated(p.xDir, k, angle),
                         normal=_rotated(p.zDir, k, angle))
        return Profile(plane, target.face.rotate(cq.Vector(), k, angle))
    return target.rotate(cq.Vector(), k, angle)


# patterns -----------------------------------------------------------------------------------
@operation("OP_LINEAR_PATTERN", returns="solid", base="linear_pattern", variable="linear_pattern", role="pattern_feature",
           semantic="linear_array",
           args=[_COPIED, Arg("count", Count(2), doc="number of copies, the target included"),
                 Arg("step", POINT3, doc="[dx, dy, dz] between neighbouring copies")])
def linear_pattern(target: cq.Shape, count: int, step: Vec3) -> cq.Shape:
    """The union of ``count`` copies of a solid, copy i moved by i * step."""
    body = require_solid(target, "linear_pattern target")
    v = cq.Vector(*step)
    if v.Length < 1e-9:
        raise BuildError("linear_pattern: step must not be zero")
    return fuse(body, *[body.translate(v * i) for i in range(1, count)])


@operation("OP_CIRCULAR_PATTERN", returns="solid", base="circular_pattern", variable="circular_pattern",
           role="pattern_feature", semantic="circular_array",
           args=[_COPIED, Arg("count", Count(2), doc="number of copies, the target included"),
                 Arg("angle", SCALAR, 360, "total angle, degrees"), _AXIS])
def circular_pattern(target: cq.Shape, count: int, angle: float, axis: str) -> cq.Shape:
    """The union of ``count`` copies of a solid turned about a global axis (evenly over 360, else spanning ``angle``)."""
    if not 0 < angle <= 360:
        raise BuildError(f"circular_pattern: angle must be in (0, 360], got {angle:g}")
    body = require_solid(target, "circular_pattern target")
    step = angle / count if abs(angle - 360) < 1e-9 else angle / (count - 1)
    return fuse(body, *[body.rotate(cq.Vector(), AXES[axis], step * i) for i in range(1, count)])


@operation("OP_MIRROR", returns="solid", base="mirror", variable="mirror", role="pattern_feature",
           semantic="mirrored_body",
           args=[_COPIED, Arg("axis", Choice("X", "Y", "Z"), "X", "mirror across the plane through the origin normal to it"),
                 Arg("plane", OptionalChoice("YZ", "XZ", "XY"), None, "the mirror plane itself (wins over axis)")])
def mirror(target: cq.Shape, axis: str, plane: Literal["YZ", "XZ", "XY"] | None) -> cq.Shape:
    """Join a solid with its mirror image."""
    body = require_solid(target, "mirror target")
    mirror_plane = plane or _PLANE_NORMAL[axis]
    return fuse(body, body.mirror(mirror_plane))


@operation("OP_SPLIT", returns="solid", base="split", variable="split", role="secondary_feature", semantic="split_body",
           args=[_TARGET, Arg("plane", Choice("YZ", "XZ", "XY"), "XY"), Arg("offset", LENGTH, 0),
                 Arg("keep", Choice("positive", "negative"), "positive")])
def split(target: cq.Shape, plane: str, offset: float, keep: str) -> cq.Shape:
    """Keep the part of a solid on one side of a plane parallel to a base plane."""
    normal = {"YZ": AXES["X"], "XZ": AXES["Y"], "XY": AXES["Z"]}[plane]
    big = size_of(target) * 4
    centre = target.BoundingBox().center
    half: cq.Shape = cq.Solid.makeBox(big, big, big, cq.Vector(-big / 2, -big / 2, 0))
    if keep == "negative":
        half = half.mirror("XY")
    if plane == "YZ":
        half = half.rotate(cq.Vector(), cq.Vector(0, 1, 0), 90)
    elif plane == "XZ":
        half = half.rotate(cq.Vector(), cq.Vector(1, 0, 0), -90)
    lateral = centre - normal * centre.dot(normal)
    result = intersect(target, half.translate(lateral + normal * offset))
    if not result.Solids():
        raise BuildError("split: nothing of the solid lies on the kept side")
    return result
