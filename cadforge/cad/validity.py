"""Kernel validity checks of a built solid."""

from __future__ import annotations

from typing import Any

import cadquery as cq
from OCP.BRep import BRep_Tool
from OCP.BRepCheck import BRepCheck_Analyzer
from OCP.BRepGProp import BRepGProp
from OCP.GProp import GProp_GProps


def mass_properties(shape: cq.Shape | Any) -> dict[str, float]:
    """Volume and surface area from BRepGProp."""
    wrapped = getattr(shape, "wrapped", shape)
    vol, area = GProp_GProps(), GProp_GProps()
    BRepGProp.VolumeProperties_s(wrapped, vol)
    BRepGProp.SurfaceProperties_s(wrapped, area)
    return {"volume": vol.Mass(), "area": area.Mass()}


def topology_counts(shape: cq.Shape) -> dict[str, int]:
    """Numbers of distinct faces, edges and vertices (TopExp maps)."""
    return {"faces": len(shape.Faces()), "edges": len(shape.Edges()), "vertices": len(shape.Vertices())}


def check_solid(shape: cq.Shape) -> dict[str, Any]:
    """Check a shape is exactly one BRepCheck-valid solid with closed shells and positive volume.

    Returns:
        ``{"ok", "reason", "message", "brep_valid", "solids", "closed", "volume", "area"}``; ``reason`` is
        None when ok, else ``invalid_solid``.
    """
    report: dict[str, Any] = {"brep_valid": bool(BRepCheck_Analyzer(shape.wrapped).IsValid()),
                              "solids": len(shape.Solids())}
    shells = shape.Shells()
    report["closed"] = bool(shells) and all(BRep_Tool.IsClosed_s(s.wrapped) for s in shells)
    report.update(mass_properties(shape))
    problems = []
    if not report["brep_valid"]:
        problems.append("BRepCheck_Analyzer reports the shape invalid")
    if report["solids"] != 1:
        problems.append(f"{report['solids']} solids instead of exactly one")
    if not report["closed"]:
        problems.append("a shell is open")
    if not report["volume"] > 0:
        problems.append(f"volume {report['volume']:.6g} is not positive")
    report["ok"] = not problems
    report["reason"] = None if not problems else "invalid_solid"
    report["message"] = "; ".join(problems)
    return report
