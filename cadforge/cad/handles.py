"""Handles returned by modeling operations, and the topology selectors they offer.

Each operation returns a :class:`Handle` bound to a variable in the program. Solid handles
offer explicit, recorded selectors: ``base.top_face()``, ``base.faces('>X')``,
``base.edges('|Z')``. A selector is resolved against the solid that its feature produced,
so it does not drift when later features change the part.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import TYPE_CHECKING

from cadforge.errors import ArgumentTypeError

if TYPE_CHECKING:  # pragma: no cover
    from cadforge.cad.part import Part

NAMED_FACES = {
    "top_face": ">Z",
    "bottom_face": "<Z",
    "right_face": ">X",
    "left_face": "<X",
    "back_face": ">Y",
    "front_face": "<Y",
}
"""Named face selectors and the direction selector each stands for."""

FACE_NAMES = {sel: name for name, sel in NAMED_FACES.items()}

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
        """The feature id (also the variable name in the canonical program)."""
        return self.part.nodes[self.index].id

    def named(self, name: str) -> Handle:
        """Give this feature a readable id (and program variable name); returns the handle."""
        self.part.rename(self.index, name)
        return self

    def _require_solid(self, what: str) -> None:
        if self.kind != "solid":
            raise ArgumentTypeError(f"{self.id}: {what}() needs a solid feature, this is a {self.kind}")

    def faces(self, selector: str) -> FaceSelection:
        """Faces of this feature's solid chosen by a CadQuery selector, e.g. ``'>Z'``."""
        self._require_solid("faces")
        return FaceSelection(self, check_selector(selector, f"{self.id}.faces"))

    def edges(self, selector: str) -> EdgeSelection:
        """Edges of this feature's solid chosen by a CadQuery selector, e.g. ``'|Z'``."""
        self._require_solid("edges")
        return EdgeSelection(self, check_selector(selector, f"{self.id}.edges"))

    def top_face(self) -> FaceSelection:
        """The face farthest along +Z."""
        return self.faces(">Z")

    def bottom_face(self) -> FaceSelection:
        """The face farthest along -Z."""
        return self.faces("<Z")

    def right_face(self) -> FaceSelection:
        """The face farthest along +X."""
        return self.faces(">X")

    def left_face(self) -> FaceSelection:
        """The face farthest along -X."""
        return self.faces("<X")

    def back_face(self) -> FaceSelection:
        """The face farthest along +Y."""
        return self.faces(">Y")

    def front_face(self) -> FaceSelection:
        """The face farthest along -Y."""
        return self.faces("<Y")


@dataclass(frozen=True)
class FaceSelection:
    """A recorded face selector on a feature."""

    handle: Handle
    selector: str


@dataclass(frozen=True)
class EdgeSelection:
    """A recorded edge selector on a feature."""

    handle: Handle
    selector: str
