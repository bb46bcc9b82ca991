"""Kernel helpers shared by the operation modules: planes, profiles, tools and booleans.

Face-placed features work in :func:`face_workplane`, CadQuery's workplane on the face with
``centerOption="ProjectedOrigin"`` (what ``solid.faces(">Z").workplane()`` gives): its origin is
the global origin projected onto the face plane, so a position ``[x, y]`` on a top face is the
global point (x, y) on that face. Its x axis is global +X on faces normal to Z, else Z x normal;
its y axis is normal x x (on a bottom face y runs along -Y; on side faces y is +Z).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import cadquery as cq
from cadquery.occ_impl.shapes import Mixin3D
from OCP.Bnd import Bnd_Box
from OCP.BRepBndLib import BRepBndLib

from cadforge.errors import BuildError


def run_booleans_sequentially() -> None:
    """Make every CadQuery boolean run sequentially (idempotent; applied when this module loads).

    CadQuery asks OCCT to run booleans in parallel (``Shape._bool_op`` and the builders of its
    free functions, also inside ``Solid.sweep`` and others), which starts OCCT's thread pool. A
    process forked after that (the sandbox forks one child per candidate, from test processes and
    Celery workers that built parts themselves) inherits the pool's locks but not its threads,
    and hangs in its next boolean. Sequential booleans also make results independent of the
    core count.
    """
    from cadquery.occ_impl import shapes

    bool_op = shapes.Shape._bool_op
    if getattr(bool_op, "sequential", False):
        return

    def sequential_bool_op(self: Any, args: Any, tools: Any, op: Any, parallel: bool = False) -> Any:
        return bool_op(self, args, tools, op, parallel=False)

    setattr(sequential_bool_op, "sequential", True)  # noqa: B010  (marks the patch: applied once)
    setattr(shapes.Shape, "_bool_op", sequential_bool_op)  # noqa: B010  (OCCT's own API, patched)
    set_options = getattr(shapes, "_set_builder_options", None)
    if set_options is not None:
        def sequential_builder_options(builder: Any, tol: Any) -> None:
            set_options(builder, tol)
            builder.SetRunParallel(False)

        setattr(shapes, "_set_builder_options", sequential_builder_options)  # noqa: B010


run_booleans_sequentially()


@dataclass(frozen=True)
class Profile:
    """A closed planar sketch: one face (outer wire plus holes) lying on ``plane``."""

    plane: cq.Plane
    face: cq.Face

    @property
    def outer(self) -> cq.Wire:
        return self.face.outerWire()

    @property
    def inners(self) -> list[cq.Wire]:
        return list(self.face.innerWires())


AXES = {"X": cq.Vector(1, 0, 0), "Y": cq.Vector(0, 1, 0), "Z": cq.Vector(0, 0, 1)}


def plane_from_face(face: cq.Face, offset: float = 0.0) -> cq.Plane:
    """The sketch plane of a planar face.

    Origin: the centre of the face's bounding box, projected onto the face plane, moved by
    ``offset`` along the outward normal. x direction: global +X when the normal is (anti)parallel
    to Z, else Z x normal (so local y points up on side faces).
    """
    if face.geomType() != "PLANE":
        raise BuildError(f"face is a {face.geomType().lower()}, not a plane; sketch on a planar face")
    centre = face.Center()
    normal = face.normalAt(centre).normalized()
    box_centre = face.BoundingBox().center
    origin = box_centre - normal * (box_centre - centre).dot(normal) + normal * offset
    if abs(normal.z) > 0.999:
        x_dir = cq.Vector(1, 0, 0)
    else:
        x_dir = cq.Vector(0, 0, 1).cross(normal).normalized()
    return cq.Plane(origin=origin, xDir=x_dir, normal=normal)


def require_planar(face: cq.Face, where: str) -> cq.Face:
    """``face`` if it is planar (face features need a plane to sit on)."""
    if face.geomType() != "PLANE":
        raise BuildError(f"{where}: the selected face is a {face.geomType().lower()}, not a plane; "
                         "select a planar face (e.g. top_face())")
    return face


def face_workplane(face: cq.Face, offset: float = 0.0, where: str = "face") -> cq.Plane:
    """CadQuery's ``ProjectedOrigin`` workplane on a planar face, moved ``offset`` along its outward normal.

    See the module docstring: origin = the global origin projected onto the face plane; x = +X
    on faces normal to Z, else Z x normal.
    """
    require_planar(face, where)
    centre = face.Center()
    normal = face.normalAt(centre).normalized()
    x_dir = cq.Vector(0, 0, 1).cross(normal)
    if x_dir.Length < 1e-6:
        x_dir = cq.Vector(1, 0, 0)
    origin = normal * (centre.dot(normal) + offset)
    return cq.Plane(origin=origin, xDir=x_dir.normalized(), normal=normal)


def on_plane(profile: Profile, plane: cq.Plane) -> Profile:
    """``profile`` laid on ``plane``: as it is when it already lies in that plane, else carried over.

    Carrying keeps the profile's local coordinates: the point (u, v) of its own sketch plane
    becomes the point (u, v) of ``plane`` (a sketch drawn on XY lands on a top face at the same
    global X/Y).
    """
    own = profile.plane
    distance = abs((profile.face.Center() - plane.origin).dot(plane.zDir))
    if own.zDir.cross(plane.zDir).Length < 1e-6 and distance < 1e-6 * max(1.0, size_of(profile.face)):
        return Profile(plane, profile.face)
    carried = profile.face.moved(plane.location * own.location.inverse)
    return Profile(plane, carried)


def shifted(profile: Profile, dx: float, dy: float) -> Profile:
    """``profile`` moved by (dx, dy) in its plane's coordinates."""
    if dx == 0 and dy == 0:
        return profile
    move = profile.plane.xDir * dx + profile.plane.yDir * dy
    return Profile(profile.plane, profile.face.translate(move))


def prism(face: cq.Face, direction: cq.Vector, start: float, length: float) -> cq.Solid:
    """The face (with its holes) moved ``start`` along the unit ``direction`` and swept ``length`` along it."""
    if length <= 0:
        raise BuildError(f"extrusion length must be positive, got {length:g}")
    unit = direction.normalized()
    if start:
        face = face.translate(unit * start)
    return cq.Solid.extrudeLinear(face.outerWire(), list(face.innerWires()), unit * length)


def through_length(shape: cq.Shape) -> float:
    """A tool length that crosses ``shape`` from any of its faces (twice its bounding diagonal)."""
    return size_of(shape) * 2


def offset_plane(plane: cq.Plane, offset: float) -> cq.Plane:
    """``plane`` moved by ``offset`` along its normal."""
    return cq.Plane(origin=plane.origin + plane.zDir * offset, xDir=plane.xDir, normal=plane.zDir)


def place(face: cq.Face, plane: cq.Plane) -> cq.Face:
    """Move a face drawn in local XY coordinates onto ``plane``."""
    return face.moved(plane.location)


def local_face(wire: cq.Wire, inners: list[cq.Wire] | None = None) -> cq.Face:
    return cq.Face.makeFromWires(wire, inners or [])


def sketch_face(sketch: cq.Sketch) -> cq.Face:
    faces = sketch._faces.Faces()
    if len(faces) != 1:
        raise BuildError(f"sketch produced {len(faces)} faces, expected 1")
    return faces[0]


def rotate_2d(point: tuple[float, float], angle_deg: float) -> tuple[float, float]:
    a = math.radians(angle_deg)
    x, y = point
    return (x * math.cos(a) - y * math.sin(a), x * math.sin(a) + y * math.cos(a))


def size_of(shape: cq.Shape) -> float:
    """Diagonal of the shape's (fast, slightly loose) bounding box: a scale for tool lengths."""
    box = Bnd_Box()
    BRepBndLib.Add_s(shape.wrapped, box, False)
    return max(math.sqrt(box.SquareExtent()), 1e-6)


def single_solid(shape: cq.Shape) -> cq.Shape:
    """Unwrap a compound holding exactly one solid; anything else is returned unchanged."""
    solids = shape.Solids()
    if len(solids) == 1 and not isinstance(shape, cq.Solid):
        return solids[0]
    return shape


def require_solid(shape: object, where: str) -> cq.Shape:
    if not isinstance(shape, cq.Shape) or not shape.Solids():
        raise BuildError(f"{where}: expected a solid")
    return shape


def solid_body(shape: object, where: str) -> Mixin3D:
    """``shape`` as a 3D body (a solid or a compound of solids: what fillets, chamfers and shells work on)."""
    body = require_solid(shape, where)
    if not isinstance(body, Mixin3D):  # pragma: no cover - every shape holding solids is one
        raise BuildError(f"{where}: expected a solid")
    return body


def fuse(target: cq.Shape, *tools: cq.Shape) -> cq.Shape:
    return single_solid(target.fuse(*tools).clean())


def cut(target: cq.Shape, *tools: cq.Shape) -> cq.Shape:
    return single_solid(target.cut(*tools).clean())


def intersect(target: cq.Shape, *tools: cq.Shape) -> cq.Shape:
    return single_solid(target.intersect(*tools).clean())


def extrude_profile(profile: Profile, distance: float, start: float = 0.0, taper: float = 0.0) -> cq.Shape:
    """Extrude a profile along its plane normal from ``start`` (along the normal) by ``distance``."""
    if abs(distance) < 1e-9:
        raise BuildError("extrusion distance is zero")
    face = profile.face
    if start:
        face = face.translate(profile.plane.zDir * start)
    vec = profile.plane.zDir * distance
    return cq.Solid.extrudeLinear(face.outerWire(), list(face.innerWires()), vec, taper)


def cylinder_tool(plane: cq.Plane, position: tuple[float, float], radius: float, depth: float,
                  lead: float) -> cq.Solid:
    """A cylinder starting ``lead`` above ``plane`` at a local position, going ``depth`` into it."""
    point = plane.toWorldCoords(position) + plane.zDir * lead
    return cq.Solid.makeCylinder(radius, depth + lead, point, -plane.zDir)


def cone_tool(plane: cq.Plane, position: tuple[float, float], r_top: float, r_bottom: float,
              height: float) -> cq.Solid:
    point = plane.toWorldCoords(position)
    return cq.Solid.makeCone(r_top, r_bottom, height, point, -plane.zDir)
