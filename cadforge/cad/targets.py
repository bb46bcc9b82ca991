"""What a face-, edge- or faces-selection argument resolves to for an operation's kernel.

A dialect call such as ``part.hole_pattern(target=plate.top_face(), ...)`` names a face of an
earlier feature's solid; its kernel receives :class:`FaceOn`: that solid and the selected face,
so the feature cuts the solid it found the face on.
"""

from __future__ import annotations

from dataclasses import dataclass

import cadquery as cq


@dataclass(frozen=True)
class FaceOn:
    """One selected face and the solid it belongs to."""

    solid: cq.Shape
    face: cq.Face


@dataclass(frozen=True)
class EdgesOn:
    """Selected edges and the solid they belong to."""

    solid: cq.Shape
    edges: list[cq.Edge]


@dataclass(frozen=True)
class FacesOn:
    """Selected faces (every match) and the solid they belong to."""

    solid: cq.Shape
    faces: list[cq.Face]


__all__ = ["FaceOn", "EdgesOn", "FacesOn"]
