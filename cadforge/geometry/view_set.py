"""The eight canonical views of a sample: file names, directions and up vectors (plain data, no kernel
import, so the release layout can name the image files without loading OpenCASCADE)."""

from __future__ import annotations

Vec3 = tuple[float, float, float]

_DIRECTIONS: dict[str, tuple[Vec3, Vec3]] = {
    "00_pos_x.png": ((1.0, 0.0, 0.0), (0.0, 0.0, 1.0)),
    "01_neg_x.png": ((-1.0, 0.0, 0.0), (0.0, 0.0, 1.0)),
    "02_pos_y.png": ((0.0, 1.0, 0.0), (0.0, 0.0, 1.0)),
    "03_neg_y.png": ((0.0, -1.0, 0.0), (0.0, 0.0, 1.0)),
    "04_pos_z_top.png": ((0.0, 0.0, 1.0), (0.0, 1.0, 0.0)),
    "05_neg_z_bottom.png": ((0.0, 0.0, -1.0), (0.0, 1.0, 0.0)),
    "06_iso_posx_posy_posz.png": ((1.0, 1.0, 1.0), (0.0, 0.0, 1.0)),
    "07_iso_negx_negy_posz.png": ((-1.0, -1.0, 1.0), (0.0, 0.0, 1.0)),
}
#: The eight view file names, in canonical order.
VIEW_NAMES = tuple(_DIRECTIONS)



def view_directions() -> dict[str, tuple[Vec3, Vec3]]:
    """Return the eight canonical views.

    Returns:
        PNG file name (in :data:`VIEW_NAMES` order) -> ``(direction, up)``:
        ``direction`` points from the part toward the camera (not normalised for
        the isometric views), ``up`` appears pointing up in the image.
    """
    return {name: _DIRECTIONS[name] for name in VIEW_NAMES}
