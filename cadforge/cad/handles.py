"""Handles returned by modeling operations, and the topology selectors they offer.

Each operation returns a :class:`Handle` bound to a variable in the program. Solid handles offer
recorded selectors: the real dialect's ``x.top_face()``, ``x.top_outer_edges()`` and
``x.pocket_edges()``, our further named ones (:data:`NAMED_SELECTORS`), and raw CadQuery selector
strings (``x.faces('>X')``, ``x.edges('|Z')``; a string that one of the names stands for is
recorded as that name, since the training IR's TARGET can only write names). A selector is
resolved (:mod:`cadforge.cad.selectors`) against the solid that its feature produced, so it does
not drift when later features change the part.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import TYPE_CHECKING

from cadforge.errors import ArgumentTypeError

if TYPE_CHECKING:  # pragma: no cover
    from cadforge.cad.part import Part

NAMED_SELECTORS: dict[str, tuple[str, str | None]] = {
    "top_face": ("faces", ">Z"), "bottom_face": ("faces", "<Z"), "right_face": ("faces", ">X"),
    "left_face": ("faces", "<X"), "back_face": ("faces", ">Y"), "front_face": ("faces", "<Y"),
    "top_step_face": ("faces", ">Z[-2]"), "bottom_step_face": ("faces", "<Z[1]"),
    "top_outer_edges": ("edges", None), "pocket_edges": ("edges", None),
    "top_edges": ("edges", ">Z"), "bottom_edges": ("edges", "<Z"), "vertical_edges": ("edges", "|Z"),
    "x_edges": ("edges", "|X"), "y_edges": ("edges", "|Y"), "circular_edges": ("edges", "%CIRCLE"),
    "right_edges": ("edges", ">X"), "left_edges": ("edges", "<X"), "back_edges": ("edges", ">Y"),
    "front_edges": ("edges", "<Y"),
}
"""Named selectors: entity (``faces``/``edges``) and the CadQuery selector each stands for (None: computed)."""

_BY_STRING = {(entity, sel): name for name, (entity, sel) in NAMED_SELECTORS.items() if sel is not None}
_BY_STRING.update({("faces", "+Z"): "top_face", ("faces", "-Z"): "bottom_face", ("faces", "+X"): "right_face",
                   ("faces", "-X"): "left_face", ("faces", "+Y"): "back_face", ("faces", "-Y"): "front_face"})
FACE_NAMES = {sel: name for (entity, sel), name in _BY_STRING.items() if entity == "faces"}

_SELECTOR_RE = re.compile(r"^[<>|#+\-%]?[A-Za-z][A-Za-z0-9_]*(\[-?\d+\])?$")


def check_selector(selector: object, where: str) -> str:
    """Validate a selector string (a single CadQuery selector term, no spaces)."""
    if not isinstance(selector, str) or not _SELECTOR_RE.match(selector):
        raise ArgumentTypeError(f"{where}: selector {selector!r} is not a single CadQuery selector term "
                                "such as '>Z', '|Z', '%CIRCLE' or '>Z[1]'")
    return selector


@dataclass(frozen=True)
class Handle:
    """The result of one modeling step (a solid, sketch, workplane or path).

    Attributes:
        part: the part whose history holds the step.
        index: position of the step in the history.
        kind: ``solid``, ``sketch``, ``plane`` or ``path``.
    """

    part: Part
    index: int
    kind: str

    @property
    def id(self) -> str:
        """The feature id (``hole_001``)."""
        return self.part.nodes[self.index].id

    def _require_solid(self, what: str) -> None:
        if self.kind != "solid":
            raise ArgumentTypeError(f"{self.id}: {what}() needs a solid feature, this is a {self.kind}")

    def _named(self, name: str) -> FaceSelection | EdgeSelection:
        self._require_solid(name)
        entity = NAMED_SELECTORS[name][0]
        return FaceSelection(self, name) if entity == "faces" else EdgeSelection(self, name)

    def faces(self, selector: str) -> FaceSelection:
        """Faces of this feature's solid chosen by a CadQuery selector, e.g. ``'>X'`` (recorded by name when it has one)."""
        self._require_solid("faces")
        selector = check_selector(selector, f"{self.id}.faces")
        return FaceSelection(self, _BY_STRING.get(("faces", selector), selector))

    def edges(self, selector: str) -> EdgeSelection:
        """Edges of this feature's solid chosen by a CadQuery selector, e.g. ``'|Z'`` (recorded by name when it has one)."""
        self._require_solid("edges")
        selector = check_selector(selector, f"{self.id}.edges")
        return EdgeSelection(self, _BY_STRING.get(("edges", selector), selector))

    # the real dialect's selectors
    def top_face(self) -> FaceSelection:
        """The planar face farthest along +Z (ties: the largest)."""
        return FaceSelection(self, "top_face") if self.kind == "solid" else self.faces(">Z")

    def top_outer_edges(self) -> EdgeSelection:
        """The edges of the top face's outer boundary."""
        self._require_solid("top_outer_edges")
        return EdgeSelection(self, "top_outer_edges")

    def pocket_edges(self) -> EdgeSelection:
        """The edges this feature's cut created (the rim and floor edges of a pocket)."""
        self._require_solid("pocket_edges")
        return EdgeSelection(self, "pocket_edges")

    # further named selectors
    def bottom_face(self) -> FaceSelection:
        """The planar face farthest along -Z."""
        return FaceSelection(self, "bottom_face") if self.kind == "solid" else self.faces("<Z")

    def right_face(self) -> FaceSelection:
        """The planar face farthest along +X."""
        return self.faces(">X")

    def left_face(self) -> FaceSelection:
        """The planar face farthest along -X."""
        return self.faces("<X")

    def back_face(self) -> FaceSelection:
        """The planar face farthest along +Y."""
        return self.faces(">Y")

    def front_face(self) -> FaceSelection:
        """The planar face farthest along -Y."""
        return self.faces("<Y")

    def top_step_face(self) -> FaceSelection:
        """The faces of the second-highest level facing along Z (a plate's top beside a raised pad)."""
        return self.faces(">Z[-2]")

    def bottom_step_face(self) -> FaceSelection:
        """The faces of the second-lowest level facing along Z (a hollow box's inside floor)."""
        return self.faces("<Z[1]")

    def top_edges(self) -> EdgeSelection:
        """Edges farthest along +Z."""
        return self.edges(">Z")

    def bottom_edges(self) -> EdgeSelection:
        """Edges farthest along -Z."""
        return self.edges("<Z")

    def vertical_edges(self) -> EdgeSelection:
        """Straight edges parallel to Z."""
        return self.edges("|Z")

    def x_edges(self) -> EdgeSelection:
        """Straight edges parallel to X."""
        return self.edges("|X")

    def y_edges(self) -> EdgeSelection:
        """Straight edges parallel to Y."""
        return self.edges("|Y")

    def circular_edges(self) -> EdgeSelection:
        """Circular edges."""
        return self.edges("%CIRCLE")

    def right_edges(self) -> EdgeSelection:
        """Edges farthest along +X."""
        return self.edges(">X")

    def left_edges(self) -> EdgeSelection:
        """Edges farthest along -X."""
        return self.edges("<X")

    def back_edges(self) -> EdgeSelection:
        """Edges farthest along +Y."""
        return self.edges(">Y")

    def front_edges(self) -> EdgeSelection:
        """Edges farthest along -Y."""
        return self.edges("<Y")


@dataclass(frozen=True)
class FaceSelection:
    """A recorded face selector on a feature (a name of :data:`NAMED_SELECTORS` or a CadQuery string)."""

    handle: Handle
    selector: str


@dataclass(frozen=True)
class EdgeSelection:
    """A recorded edge selector on a feature (a name of :data:`NAMED_SELECTORS` or a CadQuery string)."""

    handle: Handle
    selector: str
