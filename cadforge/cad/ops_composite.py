"""Composite bodies of the FllumaOne dialect: one call builds a whole small part.

Every composite is a ``primary_body`` whose token is ``OP_<METHOD>``, id base the method name,
variable the method name or what the real programs bind (:data:`VARIABLES`), default semantic type
the method name. The dialect names their keywords but not
their geometry; what follows is our reading, chosen so that the names and the values of the real
programs (and of tests/data/dialect) make one connected solid:

* The plate composites (``standoff_array_plate``, ``sensor_mount_plate``, ``bossed_plate``,
  ``shelled_cover_plate``, ``ribbed_support_plate``, ``mirrored_lug_plate``) start from a plate as
  ``plate`` builds it (``width`` along X, ``height`` along Y, ``thickness`` along Z, centred in
  X/Y, bottom on z = 0). Positions (``positions``, ``hole_positions``, ``boss_center``) are global
  X/Y. Holes of ``hole_radius`` go through everything at their positions.
* ``standoff_array_plate``: a round standoff (``standoff_radius``, ``standoff_height``) stands on
  the top face at every position, and the hole runs through standoff and plate.
* ``bossed_plate`` / ``sensor_mount_plate``: a round boss on the top face at ``boss_center``;
  the sensor mount also breaks the plate's top outline and the boss's top rim with a
  ``chamfer_distance`` chamfer.
* ``shelled_cover_plate``: the plate is hollowed inward with walls ``shell_thickness`` thick,
  opened at the faces ``shell_faces_to_remove`` (indices into the plain plate's faces, in the
  order OCCT's box gives them: 0 -X, 1 +X, 2 -Y, 3 +Y, 4 bottom, 5 top), then the holes are cut.
* ``ribbed_support_plate``: two ribs (``rib_length`` along X, ``rib_width`` along Y,
  ``rib_height`` up from the top face) centred at y = +/- ``rib_offset_y`` (one rib when it is 0).
* ``mirrored_lug_plate``: a lug block (``lug_length`` along X, ``lug_width`` along Y,
  ``lug_height`` up from z = 0) centred at x = ``lug_offset_x``, y = 0, and its mirror image at
  x = -``lug_offset_x`` (a lug outside the plate, as with ``width / 2 + lug_length / 2``, touches
  its end face and is fused to it).
* ``asymmetric_tab_profile_foot``: a foot plate ``thickness`` thick (bottom on z = 0) whose outline
  ``profile`` names; the one outline known, ``'tab_profile_<N>'`` (the real program writes
  ``'tab_profile_18'``), is read as a rectangular foot with ONE tab, N mm wide along Y, on its +X
  end (hence asymmetric). The foot is sized from the holes and the pocket: it reaches a wall
  ``w = max(2 * hole_radius, 2)`` beyond every hole edge and beyond the pocket, and is at least N
  wide along X; the tab sticks out N / 2 from the foot's +X end, centred on y = 0, and is no wider
  than the foot. A name without a number (``'tab_profile'``) uses N = the foot's size along X.
  The pocket (``pocket_length`` along X, ``pocket_width`` along Y, ``pocket_height`` deep, which
  must stay below ``thickness``) is cut from the top face, centred on the origin; then the holes
  go through at ``hole_positions`` (global X/Y). For the real program (holes at (+/-3.12,
  +/-16.8), a 13.1 x 10.1 pocket) this gives an 18.02 x 40.98 foot with a 9 x 18 tab.
* ``sweep_tube``: a round rod of ``radius`` swept along a polyline that starts at the origin along
  +X, runs ``path_mid_length``, jogs by ``path_offset`` along Y and ``path_height`` along Z, and
  runs on to x = ``path_length`` (mitred corners). ``profile_segments`` is recorded (the
  profile is an exact circle, like ``sketch_circle``).
* ``loft_adapter``: the loft from a circle of ``lower_radius`` on z = 0 to one of ``upper_radius``
  at z = ``height`` (an exact truncated cone); ``segments`` is recorded.
* ``revolved_bushing``: the rectangle ``inner_radius``..``outer_radius`` x 0..``section_height``
  revolved about Z (a sleeve standing on z = 0).
* ``clipped_offset_stock``: a sphere of ``sphere_radius`` centred on the origin clipped by a cube
  of edge ``clip_size`` centred on the origin, then grown by ``offset_distance`` (an OCCT offset
  with rounded edges).
"""

from __future__ import annotations

import re
from collections.abc import Callable
from typing import Any, TypeVar

import cadquery as cq
from OCP.BRepOffset import BRepOffset_Skin
from OCP.BRepOffsetAPI import BRepOffsetAPI_MakeOffsetShape
from OCP.GeomAbs import GeomAbs_Arc

from cadforge.cad.kernel import cut, fuse, intersect, single_solid, solid_body
from cadforge.cad.registry import LENGTH, POINT2, POINTS2, Arg, Choice, Count, IntList, Scope, operation
from cadforge.errors import ArgumentTypeError, BuildError

Point2 = tuple[float, float]
KernelFn = TypeVar("KernelFn", bound=Callable[..., Any])
_PLATE_ARGS = [Arg("width", LENGTH, doc="plate size along X"), Arg("height", LENGTH, doc="plate size along Y"),
               Arg("thickness", LENGTH, doc="plate size along Z")]


def _composite(method: str, args: list[Arg], ir_extra: Callable[[dict[str, Any]], dict[str, Any]] | None = None,
               ) -> Callable[[KernelFn], KernelFn]:
    """The declaration every composite shares (token OP_<METHOD>, base/semantic the method, primary_body).

    The program variable is the method name, except where the real programs bind another
    (:data:`VARIABLES`).
    """
    return operation(f"OP_{method.upper()}", returns="solid", base=method, variable=VARIABLES.get(method, method),
                     role="primary_body", semantic=method, args=args, ir_extra=ir_extra)


VARIABLES = {"clipped_offset_stock": "stock", "ribbed_support_plate": "ribbed_plate",
             "asymmetric_tab_profile_foot": "asymmetric_tab_foot"}
"""Program variables of the composites as the real programs bind them."""


def _positive(where: str, **values: float) -> None:
    for name, value in values.items():
        if not value > 0:
            raise BuildError(f"{where}: {name} must be positive, got {value:g}")


def _one_solid(shape: cq.Shape, where: str, hint: str) -> cq.Shape:
    shape = single_solid(shape)
    if len(shape.Solids()) != 1:
        raise BuildError(f"{where}: the parts do not join into one solid ({len(shape.Solids())} pieces); {hint}")
    return shape


def _plate(where: str, width: float, height: float, thickness: float) -> cq.Solid:
    _positive(where, width=width, height=height, thickness=thickness)
    return cq.Solid.makeBox(width, height, thickness, cq.Vector(-width / 2, -height / 2, 0))


def _post(radius: float, z0: float, height: float, at: Point2) -> cq.Solid:
    return cq.Solid.makeCylinder(radius, height, cq.Vector(at[0], at[1], z0))


def _drill(body: cq.Shape, where: str, radius: float, positions: list[Point2]) -> cq.Shape:
    """``body`` with a vertical hole of ``radius`` through all of it at every position."""
    if not positions:
        return body
    _positive(where, hole_radius=radius)
    box = body.BoundingBox()
    depth = box.zlen + 2
    tools = [_post(radius, box.zmin - 1, depth, p) for p in positions]
    return cut(body, *tools)


def _chamfer_top(body: cq.Shape, distance: float, where: str) -> cq.Shape:
    """Chamfer the outer outlines of the faces of ``body`` that point up (a plate's top outline, a boss's rim)."""
    _positive(where, chamfer_distance=distance)
    up = [f for f in body.Faces() if f.geomType() == "PLANE" and f.normalAt(f.Center()).z > 0.999]
    edges = [e for f in up for e in f.outerWire().Edges()]
    try:
        result = solid_body(body, where).chamfer(distance, None, edges)
    except Exception as exc:  # OCCT: Standard_Failure when the chamfer does not fit
        raise BuildError(f"{where}: chamfer_distance {distance:g} does not fit the top edges ({exc})") from None
    return single_solid(result)


# plate composites --------------------------------------------------------------------------
@_composite("standoff_array_plate",
            [*_PLATE_ARGS, Arg("hole_radius", LENGTH), Arg("positions", POINTS2, doc="standoff centres, global X/Y"),
             Arg("standoff_radius", LENGTH), Arg("standoff_height", LENGTH, doc="above the top face")])
def standoff_array_plate(width: float, height: float, thickness: float, hole_radius: float, positions: list[Point2],
                         standoff_radius: float, standoff_height: float) -> cq.Shape:
    """A plate with a drilled round standoff at every position."""
    where = "standoff_array_plate"
    base = _plate(where, width, height, thickness)
    _positive(where, standoff_radius=standoff_radius, standoff_height=standoff_height)
    if hole_radius >= standoff_radius:
        raise BuildError(f"{where}: hole_radius ({hole_radius:g}) must be smaller than standoff_radius ({standoff_radius:g})")
    body = fuse(base, *[_post(standoff_radius, thickness, standoff_height, p) for p in positions])
    body = _one_solid(body, where, "put the standoffs on the plate")
    return _drill(body, where, hole_radius, positions)


def _bossed(where: str, width: float, height: float, thickness: float, boss_radius: float, boss_height: float,
            hole_radius: float, hole_positions: list[Point2], boss_center: Point2) -> cq.Shape:
    base = _plate(where, width, height, thickness)
    _positive(where, boss_radius=boss_radius, boss_height=boss_height)
    body = _one_solid(fuse(base, _post(boss_radius, thickness, boss_height, boss_center)), where,
                      "put boss_center on the plate")
    return _drill(body, where, hole_radius, hole_positions)


@_composite("sensor_mount_plate",
            [*_PLATE_ARGS, Arg("hole_radius", LENGTH), Arg("hole_positions", POINTS2), Arg("boss_radius", LENGTH),
             Arg("boss_height", LENGTH), Arg("chamfer_distance", LENGTH), Arg("boss_center", POINT2)])
def sensor_mount_plate(width: float, height: float, thickness: float, hole_radius: float, hole_positions: list[Point2],
                       boss_radius: float, boss_height: float, chamfer_distance: float, boss_center: Point2) -> cq.Shape:
    """A drilled plate with a round sensor boss; the top outline and the boss rim are chamfered."""
    where = "sensor_mount_plate"
    body = _bossed(where, width, height, thickness, boss_radius, boss_height, 0.0, [], boss_center)
    body = _chamfer_top(body, chamfer_distance, where)
    return _drill(body, where, hole_radius, hole_positions)


@_composite("bossed_plate",
            [*_PLATE_ARGS, Arg("boss_radius", LENGTH), Arg("boss_height", LENGTH), Arg("hole_radius", LENGTH),
             Arg("hole_positions", POINTS2), Arg("boss_center", POINT2)],
            ir_extra=lambda args: {"hole_count": len(args["hole_positions"])})
def bossed_plate(width: float, height: float, thickness: float, boss_radius: float, boss_height: float,
                 hole_radius: float, hole_positions: list[Point2], boss_center: Point2) -> cq.Shape:
    """A drilled plate with a round boss on its top face."""
    return _bossed("bossed_plate", width, height, thickness, boss_radius, boss_height, hole_radius, hole_positions,
                   boss_center)


@_composite("shelled_cover_plate",
            [*_PLATE_ARGS, Arg("hole_radius", LENGTH), Arg("hole_positions", POINTS2), Arg("shell_thickness", LENGTH),
             Arg("shell_faces_to_remove", IntList(), [], "plate faces left open: 0 -X, 1 +X, 2 -Y, 3 +Y, 4 bottom, 5 top")])
def shelled_cover_plate(width: float, height: float, thickness: float, hole_radius: float, hole_positions: list[Point2],
                        shell_thickness: float, shell_faces_to_remove: list[int]) -> cq.Shape:
    """A plate hollowed inward (open at the listed faces), then drilled."""
    where = "shelled_cover_plate"
    base = _plate(where, width, height, thickness)
    _positive(where, shell_thickness=shell_thickness)
    faces = base.Faces()
    bad = [i for i in shell_faces_to_remove if not 0 <= i < len(faces)]
    if bad:
        raise BuildError(f"{where}: shell_faces_to_remove {bad} out of range 0..{len(faces) - 1}")
    open_flat = any(i in (4, 5) for i in shell_faces_to_remove)
    room = min(width / 2, height / 2, thickness if open_flat else thickness / 2)
    if shell_thickness >= room:
        raise BuildError(f"{where}: shell_thickness {shell_thickness:g} leaves no cavity (it must stay below {room:g})")
    try:
        shelled = base.hollow([faces[i] for i in sorted(set(shell_faces_to_remove))], -shell_thickness, kind="intersection")
    except Exception as exc:  # OCCT: Standard_Failure when the offset fails
        raise BuildError(f"{where}: OCCT could not shell the plate ({exc})") from None
    return _drill(single_solid(shelled), where, hole_radius, hole_positions)


@_composite("ribbed_support_plate",
            [*_PLATE_ARGS, Arg("hole_radius", LENGTH), Arg("hole_positions", POINTS2), Arg("rib_length", LENGTH),
             Arg("rib_width", LENGTH), Arg("rib_height", LENGTH), Arg("rib_offset_y", LENGTH)])
def ribbed_support_plate(width: float, height: float, thickness: float, hole_radius: float, hole_positions: list[Point2],
                         rib_length: float, rib_width: float, rib_height: float, rib_offset_y: float) -> cq.Shape:
    """A drilled plate with two ribs along X on its top face, at y = +/- rib_offset_y."""
    where = "ribbed_support_plate"
    base = _plate(where, width, height, thickness)
    _positive(where, rib_length=rib_length, rib_width=rib_width, rib_height=rib_height)
    ribs = [cq.Solid.makeBox(rib_length, rib_width, rib_height,
                             cq.Vector(-rib_length / 2, y - rib_width / 2, thickness))
            for y in sorted({rib_offset_y, -rib_offset_y})]
    body = _one_solid(fuse(base, *ribs), where, "keep the ribs on the plate (rib_offset_y within height / 2)")
    return _drill(body, where, hole_radius, hole_positions)


@_composite("mirrored_lug_plate",
            [*_PLATE_ARGS, Arg("hole_radius", LENGTH), Arg("hole_positions", POINTS2), Arg("lug_length", LENGTH),
             Arg("lug_width", LENGTH), Arg("lug_height", LENGTH), Arg("lug_offset_x", LENGTH, doc="x of the lug centre")])
def mirrored_lug_plate(width: float, height: float, thickness: float, hole_radius: float, hole_positions: list[Point2],
                       lug_length: float, lug_width: float, lug_height: float, lug_offset_x: float) -> cq.Shape:
    """A drilled plate with a lug block at x = lug_offset_x and its mirror image at -lug_offset_x."""
    where = "mirrored_lug_plate"
    base = _plate(where, width, height, thickness)
    _positive(where, lug_length=lug_length, lug_width=lug_width, lug_height=lug_height)
    lugs = [cq.Solid.makeBox(lug_length, lug_width, lug_height, cq.Vector(x - lug_length / 2, -lug_width / 2, 0))
            for x in sorted({lug_offset_x, -lug_offset_x})]
    body = _one_solid(fuse(base, *lugs), where, "lug_offset_x must keep the lugs at or inside the plate's ends")
    return _drill(body, where, hole_radius, hole_positions)


# profiled foot ------------------------------------------------------------------------------
class OutlineName(Choice):
    """A free snake word naming an outline (``'tab_profile_18'``): no fixed list, the kernel reads it."""

    def __init__(self) -> None:
        super().__init__()
        self.name = "outline"

    def encode(self, value: Any, where: str, part: Scope) -> Any:
        if not isinstance(value, str) or not re.fullmatch(r"[a-z][a-z0-9_]*", value):
            raise ArgumentTypeError(f"{where}: expected an outline name, a snake word like 'tab_profile_18', got {value!r}")
        return value


_TAB_PROFILE = re.compile(r"tab_profile(?:_(\d+(?:_\d+)?))?")


def _tab_outline(where: str, profile: str, holes: list[Point2], hole_radius: float, pocket: Point2) -> list[Point2]:
    """The foot outline ``profile`` names (see the module docstring), counter-clockwise, global X/Y."""
    match = _TAB_PROFILE.fullmatch(profile)
    if match is None:
        raise BuildError(f"{where}: unknown profile {profile!r}; the known outline is 'tab_profile_<N>' (N: tab width, mm)")
    wall = max(2 * hole_radius, 2.0)
    half_x = max([abs(x) + hole_radius + wall for x, _ in holes] + [pocket[0] / 2 + wall])
    half_y = max([abs(y) + hole_radius + wall for _, y in holes] + [pocket[1] / 2 + wall])
    tab = float(match.group(1).replace("_", ".")) if match.group(1) else 2 * half_x
    _positive(where, **{"the tab width in profile": tab})
    half_x = max(half_x, tab / 2)
    half_tab = min(tab, 2 * half_y) / 2
    x1, x2 = half_x, half_x + tab / 2
    return [(-half_x, -half_y), (x1, -half_y), (x1, -half_tab), (x2, -half_tab), (x2, half_tab), (x1, half_tab),
            (x1, half_y), (-half_x, half_y)]


@_composite("asymmetric_tab_profile_foot",
            [Arg("profile", OutlineName(), doc="outline name: 'tab_profile_<N>', a foot with one N mm tab on +X"),
             Arg("thickness", LENGTH, doc="plate size along Z"), Arg("hole_radius", LENGTH),
             Arg("hole_positions", POINTS2, doc="through holes, global X/Y"),
             Arg("pocket_length", LENGTH, doc="top pocket along X"), Arg("pocket_width", LENGTH, doc="top pocket along Y"),
             Arg("pocket_height", LENGTH, doc="top pocket depth")])
def asymmetric_tab_profile_foot(profile: str, thickness: float, hole_radius: float, hole_positions: list[Point2],
                                pocket_length: float, pocket_width: float, pocket_height: float) -> cq.Shape:
    """A foot plate with one tab on its +X end, a centred top pocket and through holes."""
    where = "asymmetric_tab_profile_foot"
    _positive(where, thickness=thickness, hole_radius=hole_radius, pocket_length=pocket_length,
              pocket_width=pocket_width, pocket_height=pocket_height)
    if pocket_height >= thickness:
        raise BuildError(f"{where}: pocket_height ({pocket_height:g}) must be below thickness ({thickness:g})")
    outline = _tab_outline(where, profile, hole_positions, hole_radius, (pocket_length, pocket_width))
    wire = cq.Wire.makePolygon([cq.Vector(x, y, 0) for x, y in outline], close=True)
    foot = cq.Solid.extrudeLinear(wire, [], cq.Vector(0, 0, thickness))
    pocket = cq.Solid.makeBox(pocket_length, pocket_width, pocket_height + 1,
                              cq.Vector(-pocket_length / 2, -pocket_width / 2, thickness - pocket_height))
    return _drill(_one_solid(cut(foot, pocket), where, "the pocket splits the foot"), where, hole_radius, hole_positions)


# round composites --------------------------------------------------------------------------
@_composite("sweep_tube",
            [Arg("radius", LENGTH, doc="rod radius"), Arg("path_length", LENGTH, doc="x of the path's end"),
             Arg("path_mid_length", LENGTH, doc="x where the path jogs"), Arg("path_offset", LENGTH, doc="jog along Y"),
             Arg("path_height", LENGTH, doc="jog along Z"),
             Arg("profile_segments", Count(3), doc="profile resolution, recorded (the circle is exact)")])
def sweep_tube(radius: float, path_length: float, path_mid_length: float, path_offset: float, path_height: float,
               profile_segments: int) -> cq.Shape:
    """A round rod along a jogged polyline from the origin (see the module docstring)."""
    where = "sweep_tube"
    _positive(where, radius=radius, path_length=path_length, path_mid_length=path_mid_length)
    if path_mid_length >= path_length:
        raise BuildError(f"{where}: path_mid_length ({path_mid_length:g}) must be shorter than path_length ({path_length:g})")
    points = [cq.Vector(0, 0, 0), cq.Vector(path_mid_length, 0, 0)]
    if abs(path_offset) > 1e-9 or abs(path_height) > 1e-9:
        points.append(cq.Vector(path_mid_length, path_offset, path_height))
    points.append(cq.Vector(path_length, path_offset, path_height))
    legs = [(b - a).Length for a, b in zip(points, points[1:])]
    if min(legs) <= 2 * radius and len(points) > 2:
        raise BuildError(f"{where}: a leg of the path ({min(legs):g}) is not longer than the rod's diameter ({2 * radius:g})")
    path = cq.Wire.makePolygon(points, close=False)
    profile = cq.Wire.makeCircle(radius, points[0], path.tangentAt(0))
    return _one_solid(cq.Solid.sweep(profile, [], path, True, False, None, "right"), where, "shorten the jog")


@_composite("loft_adapter",
            [Arg("lower_radius", LENGTH, doc="radius on z = 0"), Arg("upper_radius", LENGTH, doc="radius at z = height"),
             Arg("height", LENGTH), Arg("segments", Count(3), doc="section resolution, recorded (the circles are exact)")])
def loft_adapter(lower_radius: float, upper_radius: float, height: float, segments: int) -> cq.Shape:
    """A round reducer: the loft between two circles (an exact truncated cone)."""
    _positive("loft_adapter", lower_radius=lower_radius, upper_radius=upper_radius, height=height)
    return cq.Solid.makeCone(lower_radius, upper_radius, height)


@_composite("revolved_bushing",
            [Arg("inner_radius", LENGTH), Arg("outer_radius", LENGTH), Arg("section_height", LENGTH, doc="length along Z")])
def revolved_bushing(inner_radius: float, outer_radius: float, section_height: float) -> cq.Shape:
    """A sleeve: a rectangular section revolved about Z, standing on z = 0."""
    where = "revolved_bushing"
    _positive(where, inner_radius=inner_radius, section_height=section_height)
    if inner_radius >= outer_radius:
        raise BuildError(f"{where}: inner_radius ({inner_radius:g}) must be smaller than outer_radius ({outer_radius:g})")
    corners = [(inner_radius, 0.0), (outer_radius, 0.0), (outer_radius, section_height), (inner_radius, section_height)]
    section = cq.Face.makeFromWires(cq.Wire.makePolygon([cq.Vector(x, 0, z) for x, z in corners], close=True))
    return single_solid(cq.Solid.revolve(section, 360, cq.Vector(0, 0, 0), cq.Vector(0, 0, 1)))


@_composite("clipped_offset_stock",
            [Arg("sphere_radius", LENGTH), Arg("clip_size", LENGTH, doc="edge of the clipping cube"),
             Arg("offset_distance", LENGTH, doc="outward growth of the clipped body")])
def clipped_offset_stock(sphere_radius: float, clip_size: float, offset_distance: float) -> cq.Shape:
    """A sphere clipped by a centred cube, grown outward by ``offset_distance``."""
    where = "clipped_offset_stock"
    _positive(where, sphere_radius=sphere_radius, clip_size=clip_size)
    if offset_distance < 0:
        raise BuildError(f"{where}: offset_distance must not be negative, got {offset_distance:g}")
    half = clip_size / 2
    ball = cq.Solid.makeSphere(sphere_radius, cq.Vector(), angleDegrees1=-90, angleDegrees2=90)
    clipped = single_solid(intersect(ball, cq.Solid.makeBox(clip_size, clip_size, clip_size, cq.Vector(-half, -half, -half))))
    if offset_distance < 1e-9:
        return clipped
    builder = BRepOffsetAPI_MakeOffsetShape()
    builder.PerformByJoin(clipped.wrapped, offset_distance, 1e-6, BRepOffset_Skin, False, False, GeomAbs_Arc)
    if not builder.IsDone():
        raise BuildError(f"{where}: OCCT could not grow the clipped body by {offset_distance:g}")
    grown = single_solid(cq.Shape.cast(builder.Shape()))
    if not grown.Solids():
        grown = cq.Solid.makeSolid(cq.Shell(grown.Shells()[0].wrapped)) if grown.Shells() else grown
    return _one_solid(grown, where, "the offset did not close")
