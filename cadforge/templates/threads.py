"""Thread parameters shared by the families that tap holes."""

from __future__ import annotations

from cadforge.cad.expressions import Name
from cadforge.templates import Sampler


def thread_param(s: Sampler, prefix: str, lo: float, hi: float) -> tuple[Name, Name]:
    """Declare a nominal thread diameter and a pitch that always leaves a positive minor diameter.

    ``<prefix>_diameter`` in [lo, hi] and ``<prefix>_pitch`` in [0.5, 0.35 + 0.15 * lo], so the
    minor diameter ``diameter - 1.0825 * pitch`` of the cosmetic thread stays positive.
    """
    diameter = s.param(f"{prefix}_diameter", lo, hi, "thread_major_diameter")
    pitch = s.param(f"{prefix}_pitch", 0.5, 0.35 + lo * 0.15, "thread_pitch", 0.05)
    return diameter, pitch
