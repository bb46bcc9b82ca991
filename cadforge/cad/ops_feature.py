"""Features placed on a face or built from a sketch: holes and hole patterns, pockets, bosses,
slots, face add/cut features, ribs, grooves, and the dress-up operations fillet, chamfer, shell.

Face-placed features take ``face`` (a face selector, e.g. ``base.top_face()``) and a
``position`` in that face's workplane coordinates (see
:func:`cadforge.cad.kernel.plane_from_face`); they cut or add along the face normal.
A ``depth`` of None means through all.

Threaded holes are *cosmetic*: the kernel drills the ISO minor diameter
(``diameter - 1.0825 * pitch``) and the thread (nominal diameter, pitch) is recorded in the
feature tree, as in most CAD systems; no helical geometry is modeled.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import cadquery as cq

from cadforge.cad.kernel import (
    Profile,
    cone_tool,
    cut,
    cylinder_tool,
    extrude_profile,
    fuse,
    place,
    plane_from_face,
    require_solid,
    rotate_2d,
    size_of,
    solid_body,
)
from cadforge.cad.registry import LENGTH, OPTIONAL_LENGTH, POINT2, SCALAR, Arg, Choice, Count, FeatureRef, Selection, operation
from cadforge.errors import BuildError

_TARGET = Arg("target", FeatureRef("solid"), doc="the solid to modify")
_FACE = Arg("face", Selection("faces", single=True), doc="the face the feature sits on")
_DEPTH = Arg("depth", OPTIONAL_LENGTH, None, "None: through all")
_POSITION = Arg("position", POINT2, (0, 0), "centre in the face's workplane coordinates")
_SKETCH = Arg("sketch", FeatureRef("sketch"))


def _depth(target: cq.Shape, depth: float | None) -> float:
    return size_of(target) * 2 if depth is None else depth


def _drill(target: cq.Shape, face: cq.Face, centres: Sequence[tuple[float, float]], radius: float, depth: float | None,
           where: str) -> cq.Shape:
    require_solid(target, where)
    if radius <= 0:
        raise BuildError(f"{where}: diameter must be positive")
    plane = plane_from_face(face)
    lead = size_of(target) * 0.01
    tools = [cylinder_tool(plane, c, radius, _depth(target, depth), lead) for c in centres]
    return cut(target, *tools)


def _offset(position: tuple[float, float], local: tuple[float, float]) -> tuple[float, float]:
    return (position[0] + local[0], position[1] + local[1])


@operation("OP_HOLE", returns="solid", labels=("through_hole", "blind_hole", "mounting_hole", "bore"),
           role="secondary_feature",
           args=[_TARGET, _FACE, Arg("diameter", LENGTH), _DEPTH, _POSITION])
def hole(target: cq.Shape, face: cq.Face, diameter: float, depth: float | None, position: tuple[float, float]) -> cq.Shape:
    """A drilled hole normal to a face."""
    return _drill(target, face, [position], diameter / 2, depth, "hole")


@operation("OP_COUNTERBORE", returns="solid", labels=("counterbored_hole",), role="secondary_feature",
           args=[_TARGET, _FACE, Arg("diameter", LENGTH), Arg("cbore_diameter", LENGTH),
                 Arg("cbore_depth", LENGTH), _DEPTH, _POSITION])
def counterbore(target: cq.Shape, face: cq.Face, diameter: float, cbore_diameter: float, cbore_depth: float,
                depth: float | None, position: tuple[float, float]) -> cq.Shape:
    """A hole with a flat-bottomed counterbore."""
    if not cbore_diameter > diameter > 0 or cbore_depth <= 0:
        raise BuildError("counterbore: need cbore_diameter > diameter > 0 and cbore_depth > 0")
    if depth is not None and depth <= cbore_depth:
        raise BuildError("counterbore: depth must exceed cbore_depth")
    plane = plane_from_face(face)
    lead = size_of(target) * 0.01
    tools = [cylinder_tool(plane, position, diameter / 2, _depth(target, depth), lead),
             cylinder_tool(plane, position, cbore_diameter / 2, cbore_depth, lead)]
    return cut(require_solid(target, "counterbore"), *tools)


@operation("OP_COUNTERSINK", returns="solid", labels=("countersunk_hole",), role="secondary_feature",
           args=[_TARGET, _FACE, Arg("diameter", LENGTH), Arg("csk_diameter", LENGTH),
                 Arg("csk_angle", SCALAR, 90, "included angle, degrees"), _DEPTH, _POSITION])
def countersink(target: cq.Shape, face: cq.Face, diameter: float, csk_diameter: float, csk_angle: float,
                depth: float | None, position: tuple[float, float]) -> cq.Shape:
    """A hole with a conical countersink."""
    if not csk_diameter > diameter > 0 or not 30 <= csk_angle <= 150:
        raise BuildError("countersink: need csk_diameter > diameter > 0 and csk_angle in [30, 150]")
    plane = plane_from_face(face)
    lead = size_of(target) * 0.01
    cone_h = (csk_diameter - diameter) / 2 / math.tan(math.radians(csk_angle / 2))
    tools = [cylinder_tool(plane, position, diameter / 2, _depth(target, depth), lead),
             cone_tool(plane, position, csk_diameter / 2, diameter / 2, cone_h),
             cylinder_tool(plane, position, csk_diameter / 2, 0, lead)]
    return cut(require_solid(target, "countersink"), *tools)


@operation("OP_THREADED_HOLE", returns="solid", labels=("tapped_hole",), role="secondary_feature",
           args=[_TARGET, _FACE, Arg("diameter", LENGTH, doc="nominal thread diameter"),
                 Arg("pitch", LENGTH), _DEPTH, _POSITION])
def threaded_hole(target: cq.Shape, face: cq.Face, diameter: float, pitch: float, depth: float | None,
                  position: tuple[float, float]) -> cq.Shape:
    """A tapped hole (cosmetic thread: the minor diameter is drilled)."""
    minor = diameter - 1.0825 * pitch
    if minor <= 0:
        raise BuildError("threaded_hole: pitch too coarse for the diameter")
    return _drill(target, face, [position], minor / 2, depth, "threaded_hole")


@operation("OP_HOLE_PATTERN", returns="solid", labels=("hole_row", "vent_holes"), role="pattern_feature",
           args=[_TARGET, _FACE, Arg("diameter", LENGTH), Arg("count", Count(2)), Arg("spacing", LENGTH),
                 Arg("angle", SCALAR, 0, "direction of the row in the face plane, degrees"), _DEPTH, _POSITION])
def hole_pattern(target: cq.Shape, face: cq.Face, diameter: float, count: int, spacing: float, angle: float,
                 depth: float | None, position: tuple[float, float]) -> cq.Shape:
    """A row of equal holes centred on ``position``."""
    centres = [_offset(position, rotate_2d(((i - (count - 1) / 2) * spacing, 0), angle)) for i in range(count)]
    return _drill(target, face, centres, diameter / 2, depth, "hole_pattern")


@operation("OP_HOLE_GRID", returns="solid", labels=("hole_grid", "bolt_grid"), role="pattern_feature",
           args=[_TARGET, _FACE, Arg("diameter", LENGTH), Arg("columns", Count(1)), Arg("rows", Count(1)),
                 Arg("column_spacing", LENGTH), Arg("row_spacing", LENGTH), _DEPTH, _POSITION])
def hole_grid(target: cq.Shape, face: cq.Face, diameter: float, columns: int, rows: int, column_spacing: float,
              row_spacing: float, depth: float | None, position: tuple[float, float]) -> cq.Shape:
    """A rectangular grid of equal holes centred on ``position``."""
    centres = [_offset(position, ((i - (columns - 1) / 2) * column_spacing, (j - (rows - 1) / 2) * row_spacing))
               for j in range(rows) for i in range(columns)]
    return _drill(target, face, centres, diameter / 2, depth, "hole_grid")


@operation("OP_BOLT_CIRCLE", returns="solid", labels=("bolt_circle", "flange_bolt_holes"), role="pattern_feature",
           args=[_TARGET, _FACE, Arg("diameter", LENGTH), Arg("count", Count(2)), Arg("radius", LENGTH),
                 Arg("start_angle", SCALAR, 0, "degrees"), _DEPTH, _POSITION])
def bolt_circle(target: cq.Shape, face: cq.Face, diameter: float, count: int, radius: float, start_angle: float,
                depth: float | None, position: tuple[float, float]) -> cq.Shape:
    """Equal holes evenly spaced on a circle around ``position``."""
    centres = [_offset(position, rotate_2d((radius, 0), start_angle + 360 * i / count)) for i in range(count)]
    return _drill(target, face, centres, diameter / 2, depth, "bolt_circle")


# face features ------------------------------------------------------------------------------
def _face_profile(face: cq.Face, sketch: cq.Sketch, position: tuple[float, float], angle: float = 0) -> Profile:
    plane = plane_from_face(face)
    loc = cq.Location(cq.Vector(position[0], position[1], 0), cq.Vector(0, 0, 1), angle)
    built = sketch.moved(loc)._faces.Faces()
    return Profile(plane, place(built[0], plane))


@operation("OP_POCKET", returns="solid", labels=("rect_pocket", "recess"), role="secondary_feature",
           args=[_TARGET, _FACE, Arg("length", LENGTH), Arg("width", LENGTH), Arg("depth", LENGTH),
                 Arg("corner_radius", LENGTH, 0), _POSITION, Arg("angle", SCALAR, 0)])
def pocket(target: cq.Shape, face: cq.Face, length: float, width: float, depth: float, corner_radius: float,
           position: tuple[float, float], angle: float) -> cq.Shape:
    """A blind rectangular pocket (optionally with rounded corners) sunk into a face."""
    if min(length, width, depth) <= 0 or corner_radius < 0 or corner_radius * 2 >= min(length, width):
        raise BuildError("pocket: need positive sizes and corner_radius below half the smaller side")
    sk = cq.Sketch().rect(length, width)
    if corner_radius > 0:
        sk = sk.reset().vertices().fillet(corner_radius)
    prof = _face_profile(face, sk, position, angle)
    lead = size_of(target) * 0.01
    return cut(require_solid(target, "pocket"), extrude_profile(prof, -(depth + lead), start=lead))


@operation("OP_BOSS", returns="solid", labels=("cylindrical_boss", "standoff_boss", "locating_pin"),
           role="secondary_feature",
           args=[_TARGET, _FACE, Arg("diameter", LENGTH), Arg("height", LENGTH), _POSITION])
def boss(target: cq.Shape, face: cq.Face, diameter: float, height: float, position: tuple[float, float]) -> cq.Shape:
    """A cylindrical boss standing on a face."""
    if diameter <= 0 or height <= 0:
        raise BuildError("boss: diameter and height must be positive")
    prof = _face_profile(face, cq.Sketch().circle(diameter / 2), position)
    return fuse(require_solid(target, "boss"), extrude_profile(prof, height))


@operation("OP_SLOT_CUT", returns="solid", labels=("slot_cutout", "adjustment_slot"), role="secondary_feature",
           args=[_TARGET, _FACE, Arg("length", LENGTH, doc="distance between end centres"), Arg("width", LENGTH),
                 _DEPTH, _POSITION, Arg("angle", SCALAR, 0)])
def slot_cut(target: cq.Shape, face: cq.Face, length: float, width: float, depth: float | None,
             position: tuple[float, float], angle: float) -> cq.Shape:
    """An obround slot cut into a face (through all when ``depth`` is None)."""
    if length <= 0 or width <= 0:
        raise BuildError("slot_cut: length and width must be positive")
    prof = _face_profile(face, cq.Sketch().slot(length, width), position, angle)
    lead = size_of(target) * 0.01
    return cut(require_solid(target, "slot_cut"), extrude_profile(prof, -(_depth(target, depth) + lead), start=lead))


@operation("OP_FACE_EXTRUDE_ADD", returns="solid", labels=("face_pad", "raised_pad", "mounting_ear"),
           role="secondary_feature", args=[_TARGET, _SKETCH, Arg("distance", LENGTH)])
def face_extrude_add(target: cq.Shape, sketch: Profile, distance: float) -> cq.Shape:
    """Extrude a sketch outward along its normal and join it to the target."""
    if distance <= 0:
        raise BuildError("face_extrude_add: distance must be positive")
    return fuse(require_solid(target, "face_extrude_add"), extrude_profile(sketch, distance))


@operation("OP_FACE_EXTRUDE_CUT", returns="solid", labels=("face_cutout", "service_opening", "window_cutout"),
           role="secondary_feature", args=[_TARGET, _SKETCH, Arg("depth", OPTIONAL_LENGTH, None)])
def face_extrude_cut(target: cq.Shape, sketch: Profile, depth: float | None) -> cq.Shape:
    """Extrude a sketch into the target (against its normal) and cut it."""
    lead = size_of(target) * 0.01
    return cut(require_solid(target, "face_extrude_cut"), extrude_profile(sketch, -(_depth(target, depth) + lead), start=lead))


@operation("OP_PROFILE_CUT", returns="solid", labels=("profile_cutout", "lightening_cut"),
           role="secondary_feature", args=[_TARGET, _SKETCH])
def profile_cut(target: cq.Shape, sketch: Profile) -> cq.Shape:
    """Cut a sketch through the whole target in both directions of its normal."""
    length = size_of(target) * 4
    return cut(require_solid(target, "profile_cut"), extrude_profile(sketch, length, start=-length / 2))


@operation("OP_RIB", returns="solid", labels=("stiffening_rib", "gusset_web", "cooling_fin"), role="secondary_feature",
           args=[_TARGET, _SKETCH, Arg("thickness", LENGTH)])
def rib(target: cq.Shape, sketch: Profile, thickness: float) -> cq.Shape:
    """A web of ``thickness`` centred on a sketch plane, joined to the target."""
    if thickness <= 0:
        raise BuildError("rib: thickness must be positive")
    return fuse(require_solid(target, "rib"), extrude_profile(sketch, thickness, start=-thickness / 2))


@operation("OP_GROOVE", returns="solid", labels=("turned_groove", "seal_groove"), role="secondary_feature",
           args=[_TARGET, _SKETCH, Arg("axis", Choice("Z", "X", "Y"), "Z"), Arg("angle", SCALAR, 360)])
def groove(target: cq.Shape, sketch: Profile, axis: str, angle: float) -> cq.Shape:
    """Revolve a sketch about a global axis and cut it from the target."""
    from cadforge.cad.kernel import AXES

    tool = cq.Solid.revolve(sketch.outer, sketch.inners, angle, cq.Vector(0, 0, 0), AXES[axis])
    return cut(require_solid(target, "groove"), tool)


# dress-up -----------------------------------------------------------------------------------
@operation("OP_FILLET", returns="solid", labels=("edge_fillet", "corner_round", "blend_fillet"),
           role="finishing_feature",
           args=[_TARGET, Arg("edges", Selection("edges")), Arg("radius", LENGTH)])
def fillet(target: cq.Shape, edges: list[cq.Edge], radius: float) -> cq.Shape:
    """Round the selected edges of the target."""
    if radius <= 0:
        raise BuildError("fillet: radius must be positive")
    body: cq.Shape = solid_body(target, "fillet").fillet(radius, edges)
    return body


@operation("OP_CHAMFER", returns="solid", labels=("edge_chamfer", "lead_in_chamfer"), role="finishing_feature",
           args=[_TARGET, Arg("edges", Selection("edges")), Arg("distance", LENGTH)])
def chamfer(target: cq.Shape, edges: list[cq.Edge], distance: float) -> cq.Shape:
    """Bevel the selected edges of the target (equal distances)."""
    if distance <= 0:
        raise BuildError("chamfer: distance must be positive")
    body: cq.Shape = solid_body(target, "chamfer").chamfer(distance, None, edges)
    return body


@operation("OP_SHELL", returns="solid", labels=("shelled_body", "hollowed_enclosure"), role="primary_feature",
           args=[_TARGET, Arg("faces", Selection("faces"), doc="faces to open"), Arg("thickness", LENGTH)])
def shell(target: cq.Shape, faces: list[cq.Face], thickness: float) -> cq.Shape:
    """Hollow the target inward to a wall ``thickness``, opening the selected faces."""
    if thickness <= 0:
        raise BuildError("shell: thickness must be positive")
    body: cq.Shape = solid_body(target, "shell").hollow(faces, -thickness, kind="intersection")
    return body

