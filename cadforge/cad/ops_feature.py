"""Features placed on a face or built from a sketch: holes and hole patterns, pockets, bosses,
slots, face extrusions and profile cuts, threaded holes, ribs, grooves, and the dress-up
operations fillet, chamfer, shell.

Conventions (stable; the dialect leaves them open):

* A face-placed feature takes ``target`` = a face selection (``plate.top_face()``,
  ``x.faces('>X')``); its kernel receives :class:`~cadforge.cad.targets.FaceOn` and cuts or adds
  on ``FaceOn.solid``, the solid the face was selected on. The face must be planar.
* Positions and offsets (``positions``, ``position``, ``offset``) are coordinates in CadQuery's
  ``ProjectedOrigin`` workplane on the face (:func:`cadforge.cad.kernel.face_workplane`): on a
  top face they are global X/Y, as ``solid.faces('>Z').workplane().pushPoints(...)`` reads them.
* Cuts go against the face's outward normal, additions along it. A depth of ``'through'``
  (None for the kernel) cuts through everything behind the face; a blind depth is measured
  from the face. Cutting tools start a little outside the face (``lead``) so that they never
  leave a skin of coplanar material.
* ``extrude_on_face`` and ``profile_cut_on_face`` take any sketch: one that already lies in the
  face's plane (``sketch_on_face``) is used as it is; any other is carried onto the face's
  workplane keeping its local coordinates (:func:`cadforge.cad.kernel.on_plane`).
  ``extrude_on_face``: ``operation='join'`` needs ``height`` (outward); ``'cut'`` takes ``depth``
  (inward; left out: through all). ``profile_cut_on_face``'s ``offset`` moves the profile in the
  face's workplane; ``offset_mode`` is ``'face'`` (the only mode seen);
  ``direction='inward'`` cuts into the solid, ``'outward'`` cuts the material standing in front
  of the face. Its tool starts ``extra_cut_length`` (0.1 mm) outside the face.
* Threaded holes are *cosmetic*: the kernel drills the ISO minor diameter
  (``major_diameter - 1.0825 * pitch``); the thread (major diameter, pitch) is recorded in the
  feature tree and the IR, as in most CAD systems; no helical geometry is modeled.
* fillet and chamfer take ``target`` = an edge selection (:class:`~cadforge.cad.targets.EdgesOn`;
  ``x.top_outer_edges()``, ``x.pocket_edges()``, ``x.edges('|Z')``; see
  :mod:`cadforge.cad.selectors`) and round or bevel those edges of ``EdgesOn.solid``.
* shell hollows ``target`` inward to a wall ``thickness``; ``faces_to_remove`` are indices into
  the solid's ``Faces()`` list (CadQuery's order) and open those faces; the ``faces`` extension
  gives them as a face selection instead. No face removed: a closed hollow solid.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import cadquery as cq

from cadforge.cad.handles import NAMED_SELECTORS, FaceSelection
from cadforge.cad.kernel import (
    AXES,
    Profile,
    cone_tool,
    cut,
    cylinder_tool,
    extrude_profile,
    face_workplane,
    fuse,
    on_plane,
    place,
    prism,
    require_solid,
    rotate_2d,
    shifted,
    size_of,
    sketch_face,
    solid_body,
    through_length,
)
from cadforge.cad.registry import (
    DEPTH,
    FACE,
    FACES,
    LENGTH,
    OPTIONAL_LENGTH,
    POINT2,
    POINTS2,
    SCALAR,
    Arg,
    Choice,
    Count,
    FeatureRef,
    IntList,
    Kind,
    Scope,
    Selection,
    Variant,
    operation,
)
from cadforge.cad.selectors import resolve_faces
from cadforge.cad.targets import EdgesOn, FaceOn, FacesOn
from cadforge.errors import ArgumentTypeError, BuildError, SelectorError


class EdgeTarget(Selection):
    """An edge selection, or a face selection standing for that face's edges.

    Real programs chamfer ``x.top_face()`` as well as ``x.top_outer_edges()``; a face selection is
    stored as such (``{"ref": .., "select": "top_face"}``) and the kernel receives
    :class:`FacesOn`, whose faces' edges it then dresses (see :func:`edges_of`).
    """

    def __init__(self) -> None:
        super().__init__("edges")
        self.python_type = "EdgeSelection | FaceSelection"

    def encode(self, value: Any, where: str, part: Scope) -> Any:
        if isinstance(value, FaceSelection):
            return FACES.encode(value, where, part)
        return super().encode(value, where, part)


class FaceName(Kind):
    """None, or the faces a named face selector picks on the operation's own target, written by name.

    ``faces=body.top_face()`` is recorded as ``'top_face'`` (the IR writes ``faces=top_face``;
    ``faces='top_face'`` says the same), and resolved on the target solid when the feature builds.
    """

    name = "face_name|None"
    python_type = "FaceSelection | str | None"

    def encode(self, value: Any, where: str, part: Scope) -> Any:
        if value is None:
            return None
        name = value.selector if isinstance(value, FaceSelection) else value
        if not isinstance(name, str) or NAMED_SELECTORS.get(name, ("", ""))[0] != "faces":
            faces = ", ".join(n for n, (entity, _) in NAMED_SELECTORS.items() if entity == "faces")
            raise ArgumentTypeError(f"{where}: expected a named face selection ({faces}), got {value!r}")
        return name


EDGE_TARGET = EdgeTarget()
FACE_NAME = FaceName()


def edges_of(target: EdgesOn | FacesOn) -> EdgesOn:
    """The edges to dress: the selected edges, or every edge of the selected faces (each once)."""
    if isinstance(target, EdgesOn):
        return target
    edges: list[cq.Edge] = []
    for face in target.faces:
        edges.extend(e for e in face.Edges() if not any(e.isSame(k) for k in edges))
    return EdgesOn(target.solid, edges)

_TARGET_FACE = Arg("target", FACE, doc="the planar face the feature sits on (e.g. base.top_face())")
_TARGET_SOLID = Arg("target", FeatureRef("solid"), doc="the solid to modify")
_DEPTH = Arg("depth", DEPTH, "through", "'through' or a depth from the face")
_POSITION = Arg("position", POINT2, [0, 0], "centre in the face's workplane (global X/Y on a top face)")
_OFFSET = Arg("offset", POINT2, [0, 0], "shift in the face's workplane (global X/Y on a top face)")
_OFFSET_MODE = Arg("offset_mode", Choice("face"), "face", "offsets are face-workplane coordinates")
_DIRECTION = Arg("direction", Choice("inward", "outward"), "inward", "cut into the solid or in front of the face")
_SKETCH = Arg("sketch", FeatureRef("sketch"))

EXTRA_CUT_LENGTH = 0.1
"""How far (mm) a profile cut's tool starts outside its face (written to the IR as extra_cut_length)."""

THREAD_SETTINGS: dict[str, Any] = {"end_finishes": ["fade", "fade"], "interference": 0.2, "max_helix_segments": 64,
                                   "simple": False, "thread_segments_per_turn": 24}
"""The thread settings the IR records for a threaded hole (cosmetic: the kernel drills the minor diameter)."""


def _positive(where: str, **values: float) -> None:
    for name, value in values.items():
        if not value > 0:
            raise BuildError(f"{where}: {name} must be positive, got {value:g}")


def _lead(solid: cq.Shape) -> float:
    return size_of(solid) * 0.01


def _cut_length(solid: cq.Shape, depth: float | None) -> float:
    return through_length(solid) if depth is None else depth


def _drill(target: FaceOn, centres: Sequence[tuple[float, float]], radius: float, depth: float | None,
           where: str) -> cq.Shape:
    """Cut round holes normal to the target face at workplane positions ``centres``."""
    solid = require_solid(target.solid, where)
    if depth is not None:
        _positive(where, depth=depth)
    plane = face_workplane(target.face, where=where)
    lead = _lead(solid)
    tools = [cylinder_tool(plane, c, radius, _cut_length(solid, depth), lead) for c in centres]
    return cut(solid, *tools)


def _offset(position: Sequence[float], local: tuple[float, float]) -> tuple[float, float]:
    return (position[0] + local[0], position[1] + local[1])


# holes ----------------------------------------------------------------------------------------
@operation("OP_HOLE_PATTERN", returns="solid", base="hole", variable="holes", role="functional_feature",
           semantic="mounting_hole",
           args=[_TARGET_FACE, Arg("radius", LENGTH), _DEPTH,
                 Arg("positions", POINTS2, doc="hole centres in the face's workplane (global X/Y on a top face)")],
           ir_extra=lambda args: {"count": len(args["positions"])})
def hole_pattern(target: FaceOn, radius: float, depth: float | None, positions: list[tuple[float, float]]) -> cq.Shape:
    """Equal round holes at the given positions of a face."""
    _positive("hole_pattern", radius=radius)
    return _drill(target, positions, radius, depth, "hole_pattern")


@operation("OP_HOLE", returns="solid", base="hole", variable="hole", role="functional_cut", semantic="through_hole",
           args=[_TARGET_FACE, Arg("diameter", LENGTH), _DEPTH, _POSITION])
def hole(target: FaceOn, diameter: float, depth: float | None, position: tuple[float, float]) -> cq.Shape:
    """One drilled hole normal to a face."""
    _positive("hole", diameter=diameter)
    return _drill(target, [position], diameter / 2, depth, "hole")


@operation("OP_COUNTERBORE", returns="solid", base="counterbore", variable="counterbore", role="functional_cut",
           semantic="counterbored_hole",
           args=[_TARGET_FACE, Arg("diameter", LENGTH), Arg("cbore_diameter", LENGTH), Arg("cbore_depth", LENGTH),
                 _DEPTH, _POSITION])
def counterbore(target: FaceOn, diameter: float, cbore_diameter: float, cbore_depth: float, depth: float | None,
                position: tuple[float, float]) -> cq.Shape:
    """A hole with a flat-bottomed counterbore."""
    if not cbore_diameter > diameter > 0 or cbore_depth <= 0:
        raise BuildError("counterbore: need cbore_diameter > diameter > 0 and cbore_depth > 0")
    if depth is not None and depth <= cbore_depth:
        raise BuildError("counterbore: depth must exceed cbore_depth")
    solid = require_solid(target.solid, "counterbore")
    plane = face_workplane(target.face, where="counterbore")
    lead = _lead(solid)
    return cut(solid, cylinder_tool(plane, position, diameter / 2, _cut_length(solid, depth), lead),
               cylinder_tool(plane, position, cbore_diameter / 2, cbore_depth, lead))


@operation("OP_COUNTERSINK", returns="solid", base="countersink", variable="countersink", role="functional_cut",
           semantic="countersunk_hole",
           args=[_TARGET_FACE, Arg("diameter", LENGTH), Arg("csk_diameter", LENGTH),
                 Arg("csk_angle", SCALAR, 90, "included angle, degrees"), _DEPTH, _POSITION])
def countersink(target: FaceOn, diameter: float, csk_diameter: float, csk_angle: float, depth: float | None,
                position: tuple[float, float]) -> cq.Shape:
    """A hole with a conical countersink."""
    if not csk_diameter > diameter > 0 or not 30 <= csk_angle <= 150:
        raise BuildError("countersink: need csk_diameter > diameter > 0 and csk_angle in [30, 150]")
    solid = require_solid(target.solid, "countersink")
    plane = face_workplane(target.face, where="countersink")
    lead = _lead(solid)
    cone_h = (csk_diameter - diameter) / 2 / math.tan(math.radians(csk_angle / 2))
    return cut(solid, cylinder_tool(plane, position, diameter / 2, _cut_length(solid, depth), lead),
               cone_tool(plane, position, csk_diameter / 2, diameter / 2, cone_h),
               cylinder_tool(plane, position, csk_diameter / 2, 0, lead))


@operation("OP_HOLE_GRID", returns="solid", base="hole_grid", variable="holes", role="functional_feature",
           semantic="hole_grid",
           args=[_TARGET_FACE, Arg("diameter", LENGTH), Arg("columns", Count(1)), Arg("rows", Count(1)),
                 Arg("column_spacing", LENGTH), Arg("row_spacing", LENGTH), _DEPTH, _POSITION])
def hole_grid(target: FaceOn, diameter: float, columns: int, rows: int, column_spacing: float, row_spacing: float,
              depth: float | None, position: tuple[float, float]) -> cq.Shape:
    """A rectangular grid of equal holes centred on ``position`` (columns along the workplane x)."""
    _positive("hole_grid", diameter=diameter)
    centres = [_offset(position, ((i - (columns - 1) / 2) * column_spacing, (j - (rows - 1) / 2) * row_spacing))
               for j in range(rows) for i in range(columns)]
    return _drill(target, centres, diameter / 2, depth, "hole_grid")


@operation("OP_BOLT_CIRCLE", returns="solid", base="bolt_circle", variable="holes", role="functional_feature",
           semantic="bolt_circle",
           args=[_TARGET_FACE, Arg("diameter", LENGTH), Arg("count", Count(2)), Arg("radius", LENGTH),
                 Arg("start_angle", SCALAR, 0, "degrees from the workplane x axis"), _DEPTH, _POSITION])
def bolt_circle(target: FaceOn, diameter: float, count: int, radius: float, start_angle: float, depth: float | None,
                position: tuple[float, float]) -> cq.Shape:
    """Equal holes evenly spaced on a circle around ``position``."""
    _positive("bolt_circle", diameter=diameter, radius=radius)
    centres = [_offset(position, rotate_2d((radius, 0), start_angle + 360 * i / count)) for i in range(count)]
    return _drill(target, centres, diameter / 2, depth, "bolt_circle")


@operation("OP_THREADED_HOLE", returns="solid", base="threaded_hole", variable="thread", role="functional_feature",
           semantic="threaded_hole",
           args=[_TARGET_FACE, Arg("major_diameter", LENGTH, doc="nominal thread diameter"), Arg("pitch", LENGTH),
                 Arg("depth", LENGTH), _OFFSET, _OFFSET_MODE, Arg("direction", Choice("inward"), "inward")],
           ir_fixed=THREAD_SETTINGS, ir_extra=lambda args: _face_defaults(args, ("offset", "offset_mode", "direction")))
def threaded_hole_on_face(target: FaceOn, major_diameter: float, pitch: float, depth: float, offset: tuple[float, float],
                          offset_mode: str, direction: str) -> cq.Shape:
    """A tapped hole (cosmetic thread: the minor diameter is drilled to ``depth``)."""
    _positive("threaded_hole_on_face", major_diameter=major_diameter, pitch=pitch, depth=depth)
    minor = major_diameter - 1.0825 * pitch
    if minor <= 0:
        raise BuildError(f"threaded_hole_on_face: pitch {pitch:g} is too coarse for major_diameter {major_diameter:g}")
    return _drill(target, [offset], minor / 2, depth, "threaded_hole_on_face")


# face cuts and additions ----------------------------------------------------------------------
def _sketch_on(target: FaceOn, sketch: cq.Sketch, position: Sequence[float], angle: float, where: str) -> Profile:
    """A CadQuery sketch (drawn about the origin) rotated, moved to ``position`` and laid on the face."""
    plane = face_workplane(target.face, where=where)
    local = sketch_face(sketch).rotate(cq.Vector(0, 0, 0), cq.Vector(0, 0, 1), angle) if angle else sketch_face(sketch)
    local = local.translate(cq.Vector(position[0], position[1], 0))
    return Profile(plane, place(local, plane))


def _face_cut(target: FaceOn, profile: Profile, depth: float | None, direction: str, where: str,
              lead: float | None = None) -> cq.Shape:
    """Cut ``profile`` (lying on the target face) ``depth`` into the solid (or in front of the face: outward)."""
    solid = require_solid(target.solid, where)
    if depth is not None:
        _positive(where, depth=depth)
    lead = _lead(solid) if lead is None else lead
    normal = profile.plane.zDir
    length = _cut_length(solid, depth)
    if direction == "outward":  # the tool starts on the face: a lead would bite into the solid behind it
        return cut(solid, prism(profile.face, normal, 0, length))
    return cut(solid, prism(profile.face, -normal, -lead, length + lead))


@operation("OP_RECTANGULAR_POCKET", returns="solid", base="pocket", variable="pocket", role="functional_cut",
           semantic="pocket",
           args=[_TARGET_FACE, Arg("length", LENGTH, doc="along the workplane x"), Arg("width", LENGTH, doc="along y"),
                 Arg("depth", LENGTH), Arg("corner_radius", LENGTH, 0), _POSITION,
                 Arg("angle", SCALAR, 0, "rotation in the face, degrees")])
def rectangular_pocket(target: FaceOn, length: float, width: float, depth: float, corner_radius: float,
                       position: tuple[float, float], angle: float) -> cq.Shape:
    """A blind rectangular pocket (optionally with rounded corners) sunk into a face."""
    _positive("rectangular_pocket", length=length, width=width, depth=depth)
    if corner_radius < 0 or corner_radius * 2 >= min(length, width):
        raise BuildError(f"rectangular_pocket: corner_radius {corner_radius:g} must be in [0, half the smaller side)")
    sketch = cq.Sketch().rect(length, width)
    if corner_radius > 0:
        sketch = sketch.reset().vertices().fillet(corner_radius)
    profile = _sketch_on(target, sketch, position, angle, "rectangular_pocket")
    return _face_cut(target, profile, depth, "inward", "rectangular_pocket")


@operation("OP_SLOT_CUT", returns="solid", base="slot_cut", variable="slot", role="functional_cut", semantic="slot",
           args=[_TARGET_FACE, Arg("length", LENGTH, doc="distance between the end centres"), Arg("width", LENGTH),
                 _DEPTH, _POSITION, Arg("angle", SCALAR, 0)])
def slot_cut(target: FaceOn, length: float, width: float, depth: float | None, position: tuple[float, float],
             angle: float) -> cq.Shape:
    """An obround slot cut into a face (through all by default)."""
    _positive("slot_cut", length=length, width=width)
    profile = _sketch_on(target, cq.Sketch().slot(length, width), position, angle, "slot_cut")
    return _face_cut(target, profile, depth, "inward", "slot_cut")


@operation("OP_BOSS", returns="solid", base="boss", variable="boss", role="functional_feature", semantic="round_boss",
           args=[_TARGET_FACE, Arg("diameter", LENGTH), Arg("height", LENGTH), _POSITION])
def boss(target: FaceOn, diameter: float, height: float, position: tuple[float, float]) -> cq.Shape:
    """A cylindrical boss standing on a face."""
    _positive("boss", diameter=diameter, height=height)
    profile = _sketch_on(target, cq.Sketch().circle(diameter / 2), position, 0, "boss")
    return _join(target.solid, prism(profile.face, profile.plane.zDir, 0, height), "boss")


def _join(solid: cq.Shape, tool: cq.Shape, where: str) -> cq.Shape:
    """``solid`` joined with a tool standing on its face; a tool that touches no material is an error."""
    body = require_solid(solid, where)
    joined = fuse(body, tool)
    if len(joined.Solids()) > len(body.Solids()):
        raise BuildError(f"{where}: the added material does not touch the solid (is it placed over a hole or "
                         "pocket, or outside the face?)")
    return joined


def _face_defaults(args: dict[str, Any], keys: tuple[str, ...]) -> dict[str, Any]:
    """The face-placement keywords the real IR always writes, at their defaults when the call left them out."""
    defaults = {"offset": [0, 0], "offset_mode": "face", "direction": "inward"}
    return {k: defaults[k] for k in keys if k not in args}


def _extrude_on_face_extra(args: dict[str, Any]) -> dict[str, Any]:
    """A cut that gives no depth goes through all: the IR says ``depth=THROUGH``."""
    return {"depth": "through"} if args.get("operation") == "cut" and "depth" not in args and "height" not in args else {}


def _extrude_on_face_token(args: dict[str, Any]) -> str:
    return "OP_FACE_EXTRUDE_CUT" if args.get("operation") == "cut" else "OP_FACE_EXTRUDE_ADD"


@operation("OP_FACE_EXTRUDE_ADD", returns="solid", base="face_add", variable="boss", role="functional_feature",
           semantic="raised_boss",
           args=[_TARGET_FACE, _SKETCH, Arg("height", OPTIONAL_LENGTH, None, "operation='join': outward extent"),
                 Arg("depth", OPTIONAL_LENGTH, None, "operation='cut': inward depth (left out: through all)"),
                 Arg("operation", Choice("join", "cut"))],
           variants={"OP_FACE_EXTRUDE_CUT": Variant(base="face_cut", role="functional_cut", variable="recess",
                                                    semantic="face_recess")},
           token_for=_extrude_on_face_token, ir_extra=_extrude_on_face_extra)
def extrude_on_face(target: FaceOn, sketch: Profile, height: float | None, depth: float | None,
                    operation: str) -> cq.Shape:
    """Extrude a sketch on a face: outward and joined (``'join'``) or inward and cut (``'cut'``)."""
    plane = face_workplane(target.face, where="extrude_on_face")
    profile = on_plane(sketch, plane)
    if operation == "join":
        if height is None or depth is not None:
            raise BuildError("extrude_on_face: operation='join' takes height (the outward extent), not depth")
        _positive("extrude_on_face", height=height)
        return _join(target.solid, prism(profile.face, plane.zDir, 0, height), "extrude_on_face")
    if height is not None:
        raise BuildError("extrude_on_face: operation='cut' takes depth (inward; left out: through all), not height")
    return _face_cut(target, profile, depth, "inward", "extrude_on_face")


@operation("OP_PROFILE_CUT", returns="solid", base="profile_cut", variable="profile_cut", role="functional_feature",
           semantic="profile_cut",
           args=[_TARGET_FACE, Arg("profile", FeatureRef("sketch")), Arg("depth", LENGTH), _OFFSET, _OFFSET_MODE,
                 _DIRECTION],
           ir_fixed={"extra_cut_length": EXTRA_CUT_LENGTH},
           ir_extra=lambda args: _face_defaults(args, ("offset", "offset_mode", "direction")))
def profile_cut_on_face(target: FaceOn, profile: Profile, depth: float, offset: tuple[float, float], offset_mode: str,
                        direction: str) -> cq.Shape:
    """Cut a sketch ``depth`` into a face, shifted by ``offset`` in the face's workplane."""
    plane = face_workplane(target.face, where="profile_cut_on_face")
    placed = shifted(on_plane(profile, plane), offset[0], offset[1])
    return _face_cut(target, placed, depth, direction, "profile_cut_on_face", lead=EXTRA_CUT_LENGTH)


# sketch-based features on a solid ------------------------------------------------------------
@operation("OP_RIB", returns="solid", base="rib", variable="rib", role="secondary_feature", semantic="stiffening_rib",
           args=[_TARGET_SOLID, _SKETCH, Arg("thickness", LENGTH)])
def rib(target: cq.Shape, sketch: Profile, thickness: float) -> cq.Shape:
    """A web of ``thickness`` centred on a sketch plane, joined to the target."""
    _positive("rib", thickness=thickness)
    return fuse(require_solid(target, "rib"), extrude_profile(sketch, thickness, start=-thickness / 2))


@operation("OP_GROOVE", returns="solid", base="groove", variable="groove", role="functional_cut",
           semantic="turned_groove",
           args=[_TARGET_SOLID, _SKETCH, Arg("axis", Choice("Z", "X", "Y"), "Z"), Arg("angle", SCALAR, 360)])
def groove(target: cq.Shape, sketch: Profile, axis: str, angle: float) -> cq.Shape:
    """Revolve a sketch about a global axis through the origin and cut it from the target."""
    tool = cq.Solid.revolve(sketch.outer, sketch.inners, angle, cq.Vector(0, 0, 0), AXES[axis])
    return cut(require_solid(target, "groove"), tool)


# dress-up -------------------------------------------------------------------------------------
def _dress(where: str, what: str, build: Any) -> cq.Shape:
    try:
        body: cq.Shape = build()
    except BuildError:
        raise
    except Exception as exc:  # OCCT reports a failed fillet/chamfer/offset as StdFail_NotDone and friends
        raise BuildError(f"{where}: OpenCASCADE could not {what} ({type(exc).__name__}: {exc})") from exc
    if not body.isValid():
        raise BuildError(f"{where}: OpenCASCADE could not {what} (the result is not a valid solid)")
    return body


@operation("OP_FILLET", returns="solid", base="fillet", variable="fillet", role="finishing_feature",
           semantic="edge_fillet", args=[Arg("target", EDGE_TARGET, doc="the edges to round (or a face: its edges)"),
                                          Arg("radius", LENGTH)])
def fillet(target: EdgesOn | FacesOn, radius: float) -> cq.Shape:
    """Round the selected edges."""
    _positive("fillet", radius=radius)
    target = edges_of(target)
    body = solid_body(target.solid, "fillet")
    return _dress("fillet", f"round {len(target.edges)} edge(s) with radius {radius:g}",
                  lambda: body.fillet(radius, target.edges))


@operation("OP_CHAMFER", returns="solid", base="chamfer", variable="chamfer", role="finishing_feature",
           semantic="outer_chamfer", args=[Arg("target", EDGE_TARGET, doc="the edges to bevel (or a face: its edges)"),
                                            Arg("distance", LENGTH)])
def chamfer(target: EdgesOn | FacesOn, distance: float) -> cq.Shape:
    """Bevel the selected edges (equal distances)."""
    _positive("chamfer", distance=distance)
    target = edges_of(target)
    body = solid_body(target.solid, "chamfer")
    return _dress("chamfer", f"bevel {len(target.edges)} edge(s) by {distance:g}",
                  lambda: body.chamfer(distance, None, target.edges))


def _faces_of(solid: cq.Shape, indices: Sequence[int], faces: FacesOn | None) -> list[cq.Face]:
    """The faces to open: by index into ``solid.Faces()``, or the selected faces matched onto ``solid``."""
    own = solid.Faces()
    if faces is not None:
        if indices:
            raise BuildError("shell: give faces_to_remove or faces, not both")
        return [_matching_face(own, f) for f in faces.faces]
    bad = [i for i in indices if not 0 <= i < len(own)]
    if bad:
        raise BuildError(f"shell: faces_to_remove {bad} out of range: the solid has {len(own)} faces (0..{len(own) - 1})")
    return [own[i] for i in dict.fromkeys(indices)]


def _matching_face(own: list[cq.Face], face: cq.Face) -> cq.Face:
    for candidate in own:
        if candidate.isSame(face):
            return candidate
    for candidate in own:
        if (candidate.geomType() == face.geomType() and abs(candidate.Area() - face.Area()) < 1e-6
                and (candidate.Center() - face.Center()).Length < 1e-6):
            return candidate
    raise SelectorError("shell: a selected face is not a face of the target solid")


@operation("OP_SHELL", returns="solid", base="shell", variable="shell", role="secondary_feature",
           semantic="shelled_body", ir_extra=lambda args: {} if "faces_to_remove" in args else {"faces_to_remove": []},
           args=[_TARGET_SOLID, Arg("thickness", LENGTH, doc="wall thickness (inward)"),
                 Arg("faces_to_remove", IntList(), [], "indices into the solid's Faces() list"),
                 Arg("faces", FACE_NAME, None, "the face to open, as a named face selection of the target (instead of indices)")])
def shell(target: cq.Shape, thickness: float, faces_to_remove: list[int], faces: str | None) -> cq.Shape:
    """Hollow the target inward to a wall ``thickness``, opening the chosen faces (none: a closed hollow)."""
    _positive("shell", thickness=thickness)
    body = solid_body(target, "shell")
    solid = require_solid(target, "shell")
    opened = _faces_of(solid, faces_to_remove, None if faces is None else FacesOn(solid, resolve_faces(solid, faces, None)))
    what = f"shell to a wall of {thickness:g}"
    try:  # arc joins cope with curved faces; intersection joins with some polyhedral corners arcs miss
        return _dress("shell", what, lambda: body.hollow(opened, -thickness, kind="arc"))
    except BuildError:
        return _dress("shell", what, lambda: body.hollow(opened, -thickness, kind="intersection"))
