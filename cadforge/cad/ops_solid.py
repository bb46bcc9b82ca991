"""Solids from sketches (extrude, revolve, loft, sweep), booleans, transforms and patterns."""

from __future__ import annotations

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
    operation,
)
from cadforge.errors import BuildError

_TARGET = Arg("target", FeatureRef("solid"), doc="the solid to modify")
_TOOL = Arg("tool", FeatureRef("solid"), doc="the solid to combine with the target")
_SKETCH = Arg("sketch", FeatureRef("sketch"))
_AXIS = Arg("axis", Choice("Z", "X", "Y"), "Z", "global axis through the origin")
_MODE = Arg("mode", Choice("add", "cut"), "add", "join the copies to the target or cut them from it")


@operation("OP_EXTRUDE", returns="solid", labels=("extruded_solid", "extruded_plate", "extruded_profile_body"),
           role="base_feature",
           args=[_SKETCH, Arg("distance", LENGTH),
                 Arg("direction", Choice("normal", "reverse", "both"), "normal", "'both' is symmetric"),
                 Arg("taper", SCALAR, 0, "draft angle, degrees")])
def extrude(sketch: Profile, distance: float, direction: str, taper: float) -> cq.Shape:
    """Extrude a sketch along its plane normal."""
    if distance <= 0:
        raise BuildError(f"extrude: distance must be positive, got {distance:g}")
    if direction == "normal":
        return extrude_profile(sketch, distance, taper=taper)
    if direction == "reverse":
        return extrude_profile(sketch, -distance, taper=taper)
    return extrude_profile(sketch, distance, start=-distance / 2, taper=taper)


@operation("OP_REVOLVE", returns="solid", labels=("revolved_body", "turned_profile"), role="base_feature",
           args=[_SKETCH, Arg("angle", SCALAR, 360, "degrees"), _AXIS])
def revolve(sketch: Profile, angle: float, axis: str) -> cq.Shape:
    """Revolve a sketch about a global axis."""
    if not 0 < angle <= 360:
        raise BuildError("revolve: angle must be in (0, 360]")
    return cq.Solid.revolve(sketch.outer, sketch.inners, angle, cq.Vector(0, 0, 0), AXES[axis])


@operation("OP_LOFT", returns="solid", labels=("lofted_transition", "lofted_body"), role="primary_feature",
           args=[Arg("sections", FeatureList("sketch")), Arg("ruled", Flag(), False)])
def loft(sections: list[Profile], ruled: bool) -> cq.Shape:
    """A solid through two or more section sketches (outer wires)."""
    return cq.Solid.makeLoft([s.outer for s in sections], ruled)


@operation("OP_SWEEP", returns="solid", labels=("swept_profile_body",), role="primary_feature",
           args=[_SKETCH, Arg("path", FeatureRef("path")),
                 Arg("transition", Choice("round", "right", "transformed"), "round")])
def sweep(sketch: Profile, path: cq.Wire, transition: Literal["round", "right", "transformed"]) -> cq.Shape:
    """Sweep a sketch (placed at the path's start) along a path."""
    return single_solid(cq.Solid.sweep(sketch.outer, sketch.inners, path, True, False, None, transition))


@operation("OP_SWEEP_TUBE", returns="solid", labels=("swept_tube", "pipe_run"), role="primary_feature",
           args=[Arg("path", FeatureRef("path")), Arg("radius", LENGTH),
                 Arg("inner_radius", OPTIONAL_LENGTH, None, "bore radius (None: solid rod)")])
def sweep_tube(path: cq.Wire, radius: float, inner_radius: float | None) -> cq.Shape:
    """A round tube (or rod) along a path, mitred where a polyline path turns.

    Mitred ("right") corners keep every face a plane or a cylinder. Rounded corners would be
    surfaces of revolution, and OCCT's STEP round trip returns such a face with the complement
    of its angle (a 90 degree elbow comes back as 270 degrees), so half of such parts failed the
    STEP reload check."""
    if radius <= 0 or (inner_radius is not None and not 0 < inner_radius < radius):
        raise BuildError("sweep_tube: need 0 < inner_radius < radius")
    start = path.startPoint()
    tangent = path.tangentAt(0)
    outer = cq.Wire.makeCircle(radius, start, tangent)
    inners = [cq.Wire.makeCircle(inner_radius, start, tangent)] if inner_radius else []
    return single_solid(cq.Solid.sweep(outer, inners, path, True, False, None, "right"))


# booleans -----------------------------------------------------------------------------------
@operation("OP_JOIN", returns="solid", labels=("joined_body", "merged_feature"), role="primary_feature",
           args=[_TARGET, _TOOL])
def join(target: cq.Shape, tool: cq.Shape) -> cq.Shape:
    """Boolean union."""
    return fuse(require_solid(target, "join"), require_solid(tool, "join"))


@operation("OP_CUT", returns="solid", labels=("cut_body", "clearance_cut"), role="secondary_feature",
           args=[_TARGET, _TOOL])
def cut_solid(target: cq.Shape, tool: cq.Shape) -> cq.Shape:
    """Boolean difference (target minus tool)."""
    return cut(require_solid(target, "cut"), require_solid(tool, "cut"))


@operation("OP_INTERSECT", returns="solid", labels=("intersected_body", "trimmed_envelope"),
           role="primary_feature", args=[_TARGET, _TOOL])
def intersect_solid(target: cq.Shape, tool: cq.Shape) -> cq.Shape:
    """Boolean intersection."""
    return intersect(require_solid(target, "intersect"), require_solid(tool, "intersect"))


# transforms ---------------------------------------------------------------------------------
@operation("OP_TRANSLATE", returns="solid", labels=("positioned_body",), role="construction",
           args=[_TARGET, Arg("offset", POINT3)])
def translate(target: cq.Shape, offset: tuple[float, float, float]) -> cq.Shape:
    """Move a solid."""
    return target.translate(cq.Vector(*offset))


@operation("OP_ROTATE", returns="solid", labels=("rotated_body",), role="construction",
           args=[_TARGET, _AXIS, Arg("angle", SCALAR, doc="degrees")])
def rotate(target: cq.Shape, axis: str, angle: float) -> cq.Shape:
    """Rotate a solid about a global axis through the origin."""
    return target.rotate(cq.Vector(0, 0, 0), AXES[axis], angle)


# patterns -----------------------------------------------------------------------------------
def _combine(target: cq.Shape, copies: list[cq.Shape], mode: str) -> cq.Shape:
    return fuse(target, *copies) if mode == "add" else cut(target, *copies)


@operation("OP_LINEAR_PATTERN", returns="solid", labels=("linear_feature_pattern", "fin_array"),
           role="pattern_feature",
           args=[_TARGET, _TOOL, Arg("count", Count(2)), Arg("spacing", LENGTH),
                 Arg("direction", Choice("X", "Y", "Z"), "X"), _MODE])
def linear_pattern(target: cq.Shape, tool: cq.Shape, count: int, spacing: float, direction: str, mode: str) -> cq.Shape:
    """``count`` copies of a tool solid, ``spacing`` apart along an axis, joined to or cut from the target."""
    step = AXES[direction] * spacing
    return _combine(require_solid(target, "linear_pattern"), [tool.translate(step * i) for i in range(count)], mode)


@operation("OP_CIRCULAR_PATTERN", returns="solid", labels=("circular_feature_pattern", "spoke_array"),
           role="pattern_feature",
           args=[_TARGET, _TOOL, Arg("count", Count(2)), Arg("angle", SCALAR, 360, "total angle, degrees"), _AXIS, _MODE])
def circular_pattern(target: cq.Shape, tool: cq.Shape, count: int, angle: float, axis: str, mode: str) -> cq.Shape:
    """``count`` copies of a tool rotated about a global axis (evenly over 360, else spanning ``angle``)."""
    step = angle / count if abs(angle - 360) < 1e-9 else angle / (count - 1)
    copies = [tool.rotate(cq.Vector(0, 0, 0), AXES[axis], step * i) for i in range(count)]
    return _combine(require_solid(target, "circular_pattern"), copies, mode)


@operation("OP_MIRROR", returns="solid", labels=("mirrored_half", "symmetric_body"), role="pattern_feature",
           args=[_TARGET, Arg("plane", Choice("YZ", "XZ", "XY"), "YZ", "mirror plane through the origin")])
def mirror(target: cq.Shape, plane: Literal["YZ", "XZ", "XY"]) -> cq.Shape:
    """Join a solid with its mirror image."""
    return fuse(target, target.mirror(plane))


@operation("OP_SPLIT", returns="solid", labels=("split_half", "trimmed_body"), role="secondary_feature",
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
