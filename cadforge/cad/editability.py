"""Editability probe: move each declared parameter and check the part rebuilds and changes.

Each independent parameter is moved by -25%, -10%, +10% and +25% of its value, clamped to its
[min, max]. An edit is classified as

* ``moved``: rebuilt into a valid solid whose geometry changed;
* ``no_change``: rebuilt valid, geometry identical (the parameter did nothing there);
* ``broke``: failed to build or to validate (the gate and message are kept);
* ``clamped_noop``: clamping gave back the original value, so nothing was edited (not counted).

A parameter is *dead* when none of its edits moved the geometry. Geometry change is judged on a
fingerprint (volume, area, bounding box, centre of mass and the volume inertia tensor), each
component compared relative to its own scale with tolerance :data:`CHANGE_TOLERANCE`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

import cadquery as cq
import numpy as np
from numpy.typing import NDArray
from OCP.Bnd import Bnd_Box
from OCP.BRepBndLib import BRepBndLib
from OCP.BRepGProp import BRepGProp
from OCP.GProp import GProp_GProps

from cadforge.cad.part import Part
from cadforge.errors import CadforgeError, ParameterError

EDIT_FRACTIONS = (-0.25, -0.10, 0.10, 0.25)
CHANGE_TOLERANCE = 1e-7


def geometry_fingerprint(shape: cq.Shape) -> dict[str, NDArray[np.float64]]:
    """Volume, area, bbox, centre of mass and inertia tensor of a solid."""
    vol, area = GProp_GProps(), GProp_GProps()
    BRepGProp.VolumeProperties_s(shape.wrapped, vol)
    BRepGProp.SurfaceProperties_s(shape.wrapped, area)
    box = Bnd_Box()
    BRepBndLib.Add_s(shape.wrapped, box, False)  # fast and deterministic; exact enough to see change
    bb = dict(zip(("xmin", "ymin", "zmin", "xmax", "ymax", "zmax"), box.Get()))
    com = vol.CentreOfMass()
    mat = vol.MatrixOfInertia()
    inertia = np.array([[mat.Value(i, j) for j in (1, 2, 3)] for i in (1, 2, 3)])
    return {"volume": np.array([vol.Mass()]), "area": np.array([area.Mass()]),
            "bbox": np.array([bb["xmin"], bb["ymin"], bb["zmin"], bb["xmax"], bb["ymax"], bb["zmax"]]),
            "centre": np.array([com.X(), com.Y(), com.Z()]), "inertia": inertia.ravel()}


def geometry_changed(a: dict[str, NDArray[np.float64]], b: dict[str, NDArray[np.float64]]) -> bool:
    """True when two fingerprints differ beyond the tolerance."""
    diag = float(np.linalg.norm(a["bbox"][3:] - a["bbox"][:3])) or 1.0
    scales = {"volume": abs(a["volume"][0]) or 1.0, "area": abs(a["area"][0]) or 1.0, "bbox": diag,
              "centre": diag, "inertia": float(np.abs(a["inertia"]).max()) or 1.0}
    return any(bool(np.abs(a[k] - b[k]).max() > CHANGE_TOLERANCE * scales[k]) for k in scales)


@dataclass
class EditResult:
    parameter: str
    fraction: float
    old: float
    new: float
    outcome: str
    message: str = ""


@dataclass
class EditReport:
    edits: list[EditResult] = field(default_factory=list)

    @property
    def counted(self) -> list[EditResult]:
        return [e for e in self.edits if e.outcome != "clamped_noop"]

    def count(self, outcome: str) -> int:
        return sum(e.outcome == outcome for e in self.edits)

    @property
    def moved_rate(self) -> float:
        counted = self.counted
        return sum(e.outcome == "moved" for e in counted) / len(counted) if counted else 1.0

    @property
    def dead_parameters(self) -> list[str]:
        names = list(dict.fromkeys(e.parameter for e in self.edits))
        return [n for n in names if not any(e.parameter == n and e.outcome == "moved" for e in self.edits)]

    def to_dict(self) -> dict[str, Any]:
        return {"edits": [asdict(e) for e in self.edits], "moved": self.count("moved"),
                "no_change": self.count("no_change"), "broke": self.count("broke"),
                "clamped_noop": self.count("clamped_noop"), "moved_rate": self.moved_rate,
                "dead_parameters": self.dead_parameters}


def _bound(value: float | None) -> float:
    if value is None:  # pragma: no cover - Parameters.add gives every independent parameter both bounds
        raise ParameterError("an independent parameter without a bound")
    return value


def probe_edits(part: Part, fractions: Sequence[float] = EDIT_FRACTIONS, until_moved: bool = False) -> EditReport:
    """Run the editability probe on a part (its parameters are restored afterwards).

    ``until_moved``: stop probing a parameter at its first ``moved`` edit. The dead parameters are the
    same (a parameter is dead when no edit moved it); the counts then cover only the edits made.
    """
    reference = geometry_fingerprint(part.build())
    report = EditReport()
    saved = part.params.snapshot()
    for param in part.params.independent():
        original = param.value
        for frac in fractions:
            new = min(max(original * (1 + frac), _bound(param.min)), _bound(param.max))
            new = round(new, 9)
            if new == original:
                report.edits.append(EditResult(param.name, frac, original, new, "clamped_noop"))
                continue
            try:
                part.params.set(param.name, new)
                ok = part.validate()
                if not ok:
                    outcome, message = "broke", part.last_validation.get("message", "")
                else:
                    changed = geometry_changed(reference, geometry_fingerprint(part.build()))
                    outcome, message = ("moved" if changed else "no_change"), ""
            except CadforgeError as exc:
                outcome, message = "broke", str(exc)
            finally:
                part.params.restore(saved)
            report.edits.append(EditResult(param.name, frac, original, new, outcome, message))
            if until_moved and outcome == "moved":
                break
    return report
