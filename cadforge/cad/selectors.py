"""Resolve the face and edge selectors of a result handle against the solid its feature produced.

A program names topology through zero-argument methods on a result (``plate.top_face()``,
``holes.top_outer_edges()``, ``pocket.pocket_edges()``) or through CadQuery selector strings
(``x.faces('>X')``, ``x.edges('|Z')``). :func:`resolve_faces` and :func:`resolve_edges` turn one
such selector into the faces or edges of ``shape`` (the feature's solid); ``before`` is the solid
the feature started from (the value of its first solid dependency), or None for a feature that
consumed no solid. Nothing matching raises :class:`cadforge.errors.SelectorError` naming the
selector.

Named selectors (the choices are ours; the dialect only names them):

* ``top_face``, ``bottom_face``, ``right_face``, ``left_face``, ``back_face``, ``front_face``:
  the *planar* face farthest along +Z, -Z, +X, -X, +Y, -Y among the planar faces whose outward
  normal points that way (a positive component along the direction), measured at the face's
  centre; faces level within :data:`TOLERANCE` tie, and the largest (then the one whose centre
  comes first in x, y, z) wins. Exactly one face is returned. A curved face is never a
  ``top_face``: faces of a sphere or a torus have none, and asking is a SelectorError.
* ``top_outer_edges``: the edges of the outer wire of ``top_face`` (the part's top outline,
  not the rims of holes or pockets opened in that face).
* ``pocket_edges``: the edges the feature created around what it cut: the edges of ``shape``
  with no geometric twin in ``before`` (same curve type, centre and length within
  :data:`TOLERANCE`). For a pocket these are its rim, its floor outline and its sharp wall
  corners, i.e. every edge of the pocket, which is what a "pocket finish" fillet rounds (a
  rounded pocket's tangent wall seams are left out, as below); edges of ``before`` that the cut
  trimmed count as new. Filleting and chamfering the whole set proved more robust in
  OpenCASCADE than the rim and floor loops alone (those fail on rotated pockets whose sharp wall
  corners are left square). Needs ``before``.
* The further names of :data:`cadforge.cad.handles.NAMED_SELECTORS` (``vertical_edges``,
  ``top_edges``, ``circular_edges`` ...) stand for their CadQuery strings (``'|Z'``, ``'>Z'``,
  ``'%CIRCLE'`` ...) and resolve as those.
* A face selector where edges are wanted (``chamfer(target=solid.top_face(), ...)``, seen in
  real programs): every edge of that face (outer and inner wires).

Any other selector is a CadQuery selector string, resolved by
``cq.Workplane().add(shape).faces(selector)`` / ``.edges(selector)`` (CadQuery's own order).

Edge selections never hold edges that bound no corner: *seams* (the line where a closed surface
such as a drilled hole's cylinder meets itself) and *smooth* edges (two faces meeting
tangentially: a slot's flat walls and round ends, a rounded pocket's wall seams). No fillet or
chamfer can follow them (OpenCASCADE fails), and ``'|Z'`` on a drilled or slotted plate would
otherwise pick them; a selection left with nothing is a SelectorError.
"""

from __future__ import annotations

import math

import cadquery as cq
from OCP.BRep import BRep_Tool
from OCP.TopAbs import TopAbs_EDGE, TopAbs_FACE
from OCP.TopExp import TopExp
from OCP.TopoDS import TopoDS
from OCP.TopTools import TopTools_IndexedDataMapOfShapeListOfShape

from cadforge.cad.handles import NAMED_SELECTORS as HANDLE_SELECTORS
from cadforge.errors import SelectorError

TOLERANCE = 1e-4
"""Distance (mm) under which two faces are level, or two edges or faces are the same geometry."""

FACE_DIRECTIONS: dict[str, tuple[float, float, float]] = {
    "top_face": (0.0, 0.0, 1.0),
    "bottom_face": (0.0, 0.0, -1.0),
    "right_face": (1.0, 0.0, 0.0),
    "left_face": (-1.0, 0.0, 0.0),
    "back_face": (0.0, 1.0, 0.0),
    "front_face": (0.0, -1.0, 0.0),
}
"""The named face selectors and the direction each looks along."""

EDGE_SELECTORS = ("top_outer_edges", "pocket_edges")
"""The named edge selectors."""

NAMED_SELECTORS = (*FACE_DIRECTIONS, *EDGE_SELECTORS)


def resolve_faces(shape: cq.Shape, selector: str, before: cq.Shape | None = None) -> list[cq.Face]:
    """The faces of ``shape`` that ``selector`` names (never empty)."""
    if selector in FACE_DIRECTIONS:
        return [named_face(shape, selector)]
    if selector in EDGE_SELECTORS or HANDLE_SELECTORS.get(selector, ("faces",))[0] == "edges":
        raise SelectorError(f"{selector} selects edges, not faces")
    found = [f for f in _cq_select(shape, "faces", _cq_string(selector)) if isinstance(f, cq.Face)]
    if not found:
        raise SelectorError(f"faces({selector!r}) matches no face of the solid")
    return found


def resolve_edges(shape: cq.Shape, selector: str, before: cq.Shape | None = None) -> list[cq.Edge]:
    """The edges of ``shape`` that ``selector`` names (never empty)."""
    if selector == "top_outer_edges":
        edges = named_face(shape, "top_face").outerWire().Edges()
    elif selector == "pocket_edges":
        edges = pocket_edges(shape, before)
    elif selector in FACE_DIRECTIONS:
        edges = named_face(shape, selector).Edges()
    else:
        edges = [e for e in _cq_select(shape, "edges", _cq_string(selector)) if isinstance(e, cq.Edge)]
        if not edges:
            raise SelectorError(f"edges({selector!r}) matches no edge of the solid")
    kept = _without_seams(shape, edges)
    if not kept:
        raise SelectorError(f"edges({selector!r}) matches only seam or smooth edges of the solid (no corner)")
    return kept


def named_face(shape: cq.Shape, selector: str) -> cq.Face:
    """The planar face farthest along a named direction (ties: the largest); see the module docstring."""
    direction = cq.Vector(*FACE_DIRECTIONS[selector])
    candidates: list[tuple[float, cq.Face]] = []
    for face in shape.Faces():
        if face.geomType() != "PLANE":
            continue
        centre = face.Center()
        if face.normalAt(centre).dot(direction) <= 1e-3:
            continue
        candidates.append((centre.dot(direction), face))
    if not candidates:
        raise SelectorError(f"{selector}: the solid has no planar face facing {_direction_name(direction)}")
    farthest = max(level for level, _ in candidates)
    level_faces = [face for level, face in candidates if level >= farthest - TOLERANCE]
    return max(level_faces, key=_face_rank)


def pocket_edges(shape: cq.Shape, before: cq.Shape | None) -> list[cq.Edge]:
    """The edges of ``shape`` that ``before`` lacks (what the feature cut); see the module docstring."""
    if before is None:
        raise SelectorError("pocket_edges: the feature started from no solid, so no edge of it is new")
    old_edges = before.Edges()
    new_edges = [e for e in shape.Edges() if not any(_same_edge(e, o) for o in old_edges)]
    if not new_edges:
        raise SelectorError("pocket_edges: the feature created no new edge")
    return new_edges


# helpers ----------------------------------------------------------------------------------------
def _cq_string(selector: str) -> str:
    """The CadQuery string a further named selector stands for (a raw string is itself)."""
    named = HANDLE_SELECTORS.get(selector)
    return named[1] if named is not None and named[1] is not None else selector


def _cq_select(shape: cq.Shape, entity: str, selector: str) -> list[cq.Shape]:
    if not isinstance(selector, str) or not selector.strip():
        raise SelectorError(f"{entity} selector {selector!r} is not a selector string")
    workplane = cq.Workplane().add(shape)
    try:
        picked = workplane.faces(selector) if entity == "faces" else workplane.edges(selector)
        return list(picked.vals())  # type: ignore[arg-type]
    except Exception as exc:  # CadQuery's parser raises pyparsing and ValueError types
        reason = str(exc).splitlines()[0][:120] if str(exc) else type(exc).__name__
        raise SelectorError(f"{entity}({selector!r}) is not a valid CadQuery selector: {reason}") from exc


def _without_seams(shape: cq.Shape, edges: list[cq.Edge]) -> list[cq.Edge]:
    """``edges`` less those that bound no corner: seams (a closed face meeting itself) and smooth
    edges (two faces meeting tangentially, as a slot's flat walls meet its round ends)."""
    ancestors = TopTools_IndexedDataMapOfShapeListOfShape()
    TopExp.MapShapesAndAncestors_s(shape.wrapped, TopAbs_EDGE, TopAbs_FACE, ancestors)
    kept = []
    for edge in edges:
        if not ancestors.Contains(edge.wrapped):
            kept.append(edge)
            continue
        faces = [cq.Face(TopoDS.Face_s(f)) for f in ancestors.FindFromKey(edge.wrapped)]
        if any(BRep_Tool.IsClosed_s(edge.wrapped, f.wrapped) for f in faces):
            continue
        if len(faces) == 2 and _tangent(edge, faces[0], faces[1]):
            continue
        kept.append(edge)
    return kept


def _tangent(edge: cq.Edge, a: cq.Face, b: cq.Face) -> bool:
    """Whether two faces meet without a crease along ``edge`` (equal outward normals at three points)."""
    for t in (0.25, 0.5, 0.75):
        point = edge.positionAt(t)
        if a.normalAt(point).dot(b.normalAt(point)) < 1 - 1e-6:
            return False
    return True


def _face_rank(face: cq.Face) -> tuple[float, float, float, float]:
    """Sort key of the face a tie goes to: the largest area, then the lowest centre x, y, z."""
    c = face.Center()
    return (round(face.Area(), 6), -round(c.x, 6), -round(c.y, 6), -round(c.z, 6))


def _same_edge(a: cq.Edge, b: cq.Edge) -> bool:
    return (a.geomType() == b.geomType() and abs(a.Length() - b.Length()) < TOLERANCE
            and (a.Center() - b.Center()).Length < TOLERANCE)


def _direction_name(direction: cq.Vector) -> str:
    for axis, value in zip("XYZ", direction.toTuple(), strict=True):
        if not math.isclose(value, 0.0, abs_tol=1e-9):
            return ("+" if value > 0 else "-") + axis
    return str(direction.toTuple())  # pragma: no cover - the six directions are axes


__all__ = ["EDGE_SELECTORS", "FACE_DIRECTIONS", "NAMED_SELECTORS", "TOLERANCE", "named_face", "pocket_edges",
           "resolve_edges", "resolve_faces"]
