"""The eight canonical views of a sample: file names, directions and up vectors, and the conventions of the
rendering (plain data, no kernel import, so the release layout, manifest and cards can name and describe the
image files without loading OpenCASCADE)."""

from __future__ import annotations

from typing import Any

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

#: Defaults of :func:`cadforge.geometry.views.render_views` (a test checks they agree).
VIEW_MARGIN = 0.06
VIEW_LINE_WIDTH = 2
VIEW_IMAGE_SIZE = 512


def view_directions() -> dict[str, tuple[Vec3, Vec3]]:
    """Return the eight canonical views.

    Returns:
        PNG file name (in :data:`VIEW_NAMES` order) -> ``(direction, up)``:
        ``direction`` points from the part toward the camera (not normalised for
        the isometric views), ``up`` appears pointing up in the image.
    """
    return {name: _DIRECTIONS[name] for name in VIEW_NAMES}


def _cross(a: Vec3, b: Vec3) -> Vec3:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _unit(v: Vec3) -> list[float]:
    norm = sum(c * c for c in v) ** 0.5
    return [round(c / norm, 9) + 0.0 for c in v]  # + 0.0: no -0.0 in the JSON


def view_conventions(image_size: int = VIEW_IMAGE_SIZE) -> dict[str, Any]:
    """How the eight line views are made, as JSON-ready data (the manifest and the cards carry it).

    Args:
        image_size: The release's pixels per side (``ReleaseSpec.image_size``).

    Returns:
        ``views`` (one entry per PNG, in :data:`VIEW_NAMES` order: ``file``, ``direction`` from the part
        toward the camera, its unit vector ``camera_direction``, ``up`` and the unit image axes
        ``image_x = up x direction`` (right) and ``image_y = direction x image_x`` (up on screen), in
        model coordinates), ``projection``, ``framing``, ``image``, ``lines`` and ``units``.
    """
    views = []
    for name, (direction, up) in view_directions().items():
        x = _cross(up, direction)
        views.append({"file": f"images/canonical/{name}", "direction": list(direction),
                      "camera_direction": _unit(direction), "up": list(up), "image_x": _unit(x),
                      "image_y": _unit(_cross(direction, x))})
    return {
        "views": views,
        "projection": "orthographic (parallel projection along camera_direction; no perspective)",
        "framing": {
            "rule": "the bounding sphere (centre: centre of the tight axis-aligned bounding box, radius: half its "
                    "diagonal) fills the image less a margin on each side; the sphere centre maps to the image "
                    "centre; one scale for all eight views of a part, so sizes compare across views but not "
                    "across parts",
            "scale_px_per_mm": "image_size * (1 - 2 * margin) / (2 * radius)",
            "margin": VIEW_MARGIN,
            "pixel_of_point": "column = (image_size/2 - 0.5) + (p - centre).image_x * scale, "
                              "row = (image_size/2 - 0.5) - (p - centre).image_y * scale (rows grow downward)",
        },
        "image": {"width": image_size, "height": image_size, "format": "PNG", "mode": "L (8-bit grayscale)",
                  "background": 255, "line_colour": 0, "line_width_px": VIEW_LINE_WIDTH},
        "lines": {"hidden_lines": "removed", "algorithm": "OpenCASCADE HLRBRep_PolyAlgo on the shared triangulation",
                  "drawn": ["visible sharp edges", "visible boundaries of smooth (G1) edges such as fillets",
                            "visible outlines (silhouettes) of curved faces"]},
        "units": "mm",
    }


VIEW_CONVENTIONS: dict[str, Any] = view_conventions()
"""The view conventions at the default image size (512 px); :func:`view_conventions` for another size.

Plain JSON-serialisable data: per view the file, camera direction (from the part toward the camera), up
vector and image axes; the orthographic projection; the framing/scale rule (bounding sphere, margin 0.06);
image size and colours (black 2 px lines on white, 8-bit grayscale); hidden lines removed."""
