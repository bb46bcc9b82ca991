"""Features shared by the turned-part families: flats, keyways, grooves and V grooves on round bodies."""

from __future__ import annotations

HEX_CORNER = 1.154701  # across-corners / across-flats of a hexagon
OCT_CORNER = 1.082392  # across-corners / across-flats of an octagon


def cut_flat(part, body, radius, depth, z0, height, side: str, name: str):
    """Mill a D-flat ``depth`` deep into a round body of ``radius`` over z in [z0, z0 + height].

    Returns the cut feature; its flat is ``flat.faces(side)`` (``'+X'``, ``'-X'``, ``'+Y'``, ``'-Y'``).
    """
    sign = 1 if side[0] == "+" else -1
    centre = radius if sign > 0 else -radius
    if side[1] == "X":
        tool = part.box(length=depth * 2, width=radius * 4, height=height, origin=(centre, 0, z0),
                        label="stock_block")
    else:
        tool = part.box(length=radius * 4, width=depth * 2, height=height, origin=(0, centre, z0),
                        label="stock_block")
    tool.named(f"{name}_tool")
    return part.cut_solid(target=body, tool=tool, label="clearance_cut").named(name)


def keyway_box(part, body, width, reach, z0, height, name: str = "keyway", side: str = "+Y"):
    """Cut a rectangular keyway from the axis out to ``reach`` (bore radius + key depth) on ``side``."""
    y = reach / 2 if side == "+Y" else -reach / 2
    tool = part.box(length=width, width=reach, height=height, origin=(0, y, z0), label="stock_block")
    tool.named(f"{name}_tool")
    return part.cut_solid(target=body, tool=tool, label="cut_body").named(name)


def groove_rect(part, radius, depth, z, width, name: str):
    """A rectangle on 'XZ' straddling ``radius`` (``depth`` inward and outward) at height ``z``."""
    return part.sketch_rectangle(plane="XZ", width=depth * 2, height=width, center=(radius, z),
                                 label="rectangular_profile").named(name)


def v_groove(part, body, radius, depth, top_width, z, name: str):
    """Cut a V belt groove (flanks at about 17 degrees) of ``top_width`` at ``radius`` around height ``z``."""
    ext = depth * 0.5
    pts = [(radius + ext, z - top_width / 2 - ext * 0.3), (radius - depth, z - top_width / 2 + depth * 0.3),
           (radius - depth, z + top_width / 2 - depth * 0.3), (radius + ext, z + top_width / 2 + ext * 0.3)]
    sk = part.sketch_polyline(plane="XZ", points=pts, label="polyline_profile").named(f"{name}_profile")
    return part.groove(target=body, sketch=sk, axis="Z", label="turned_groove").named(name)
