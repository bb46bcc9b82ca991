"""The words of the deterministic text: a noun and a construction-step sentence per operation.

Phrases are keyed by the operation's *phrase key* (:func:`phrase_key`): its ``OP_*`` token, except
for the closed sketches, keyed by their profile type (``OP_SKETCH/polygon``, ``OP_SKETCH/circle``, ...):
the real ones share ``OP_SKETCH`` (told apart by ``profile_type``), cadforge's own may write
``OP_SKETCH_<TYPE>``. :data:`OP_PHRASES` has a noun for every token of the vocabulary (``OP_SKETCH``
included), :data:`SKETCH_PHRASES` one per profile type, and
:data:`STEP_TEMPLATES` a ``str.format`` sentence per phrase key. The fields of a sentence are the
operation's argument names (the value with its unit; ``<arg>_n`` without it; ``<arg>_count`` for
lists) and the computed clauses of :func:`cadforge.text.descriptions._fields` (``at``, ``along``,
``on_plane``, ``depth_txt``, ``in_face``, ``off_txt``, ...).

No sentence names the generator (``template``, ``level``): the text describes the part only.
"""

from __future__ import annotations

SKETCH_TOKEN = "OP_SKETCH"

# phrase key | noun | construction step (continuation lines are indented)
_VOCABULARY = """
OP_PLATE | plate | Create a {width_n} x {height} plate, {thickness} thick{at}
OP_BOX | rectangular block | Create a {length_n} x {width_n} x {height} rectangular block{at}
OP_CYLINDER | cylinder | Create a cylinder of radius {radius} and height {height}{along}{at}
OP_SPHERE | sphere | Create a sphere of radius {radius}{at}
OP_TORUS | torus | Create a torus of major radius {major_radius} and minor radius {minor_radius}{at}
OP_WEDGE | wedge | Create a wedge {length} long, {width} wide and {height} high{top_txt}{at}
OP_CAPSULE | capsule | Create a capsule of radius {radius} and overall height {height}{at}
OP_ELLIPSOID | ellipsoid | Create an ellipsoid with semi-axes of {radii}{at}
OP_CONE | cone | Create a cone of bottom radius {bottom_radius}, top radius {top_radius} and height {height}{along}{at}
OP_TUBE | tube | Create a tube of outer radius {outer_radius}, inner radius {inner_radius}, height {height}{along}{at}
OP_PRISM | polygonal prism | Create a {sides}-sided prism {across_txt} and {height} long{along}{at}
OP_SWEEP_TUBE | swept tube | Sweep a round profile of radius {radius} along a {path_length} path with a {path_mid_length}
    middle run, offset {path_offset} and rising {path_height}
OP_LOFT_ADAPTER | loft adapter | Loft an adapter from radius {lower_radius} up to radius {upper_radius} over a height of
    {height}
OP_REVOLVED_BUSHING | revolved bushing | Revolve a bushing of inner radius {inner_radius} and outer radius {outer_radius}
    with a {section_height} high section
OP_CLIPPED_OFFSET_STOCK | clipped offset stock | Clip a sphere of radius {sphere_radius} to a {clip_size} block and offset
    its surface by {offset_distance}
OP_STANDOFF_ARRAY_PLATE | standoff plate | Create a {width_n} x {height} plate, {thickness} thick, with
    {positions_count} standoffs of radius {standoff_radius} and height {standoff_height} and holes of radius {hole_radius}
OP_SENSOR_MOUNT_PLATE | sensor mount plate | Create a {width_n} x {height} plate, {thickness} thick, with
    {hole_positions_count} holes of radius {hole_radius}, a boss of radius {boss_radius} and height {boss_height}{boss_at}
    and a {chamfer_distance} chamfer
OP_BOSSED_PLATE | bossed plate | Create a {width_n} x {height} plate, {thickness} thick, with {hole_positions_count} holes
    of radius {hole_radius} and a boss of radius {boss_radius} and height {boss_height}{boss_at}
OP_SHELLED_COVER_PLATE | shelled cover plate | Create a {width_n} x {height} plate, {thickness} thick, with
    {hole_positions_count} holes of radius {hole_radius}, shelled to a {shell_thickness} wall leaving
    {shell_faces_to_remove_txt}
OP_RIBBED_SUPPORT_PLATE | ribbed support plate | Create a {width_n} x {height} plate, {thickness} thick, with
    {hole_positions_count} holes of radius {hole_radius} and a rib {rib_length} long, {rib_width} wide and {rib_height}
    high, offset {rib_offset_y} along Y
OP_MIRRORED_LUG_PLATE | mirrored lug plate | Create a {width_n} x {height} plate, {thickness} thick, with
    {hole_positions_count} holes of radius {hole_radius} and mirrored lugs {lug_length} long, {lug_width} wide and
    {lug_height} high, {lug_offset_x} from the centre along X
OP_ASYMMETRIC_TAB_PROFILE_FOOT | tab foot | Create a foot plate {thickness} thick with one tab, {hole_positions_count} holes
    of radius {hole_radius} and a {pocket_length_n} x {pocket_width} top pocket {pocket_height} deep
OP_WORKPLANE | offset workplane | Set up a workplane on {plane}{off_txt}
OP_WORKPLANE_ON_FACE | face workplane | Set up a workplane on {target}{off_txt}
OP_SKETCH_ON_FACE | face sketch | Sketch {face_profile} on {target}{at}
OP_SKETCH/polygon | polygon sketch | Sketch a closed polygon through {points_count} points on {plane}
OP_SKETCH/rectangle | rectangle sketch | Sketch a {width_n} x {height} rectangle{on_plane}
OP_SKETCH/circle | circle sketch | Sketch a circle of radius {radius}{on_plane}
OP_SKETCH/rounded_rectangle | rounded rectangle sketch | Sketch a {width_n} x {height} rectangle{corner_txt}{on_plane}
OP_SKETCH/annulus | ring sketch | Sketch a ring of outer radius {outer_radius} and inner radius {inner_radius}{on_plane}
OP_SKETCH/regular_polygon | regular polygon sketch | Sketch a {sides}-sided regular polygon {diameter} across
    corners{on_plane}
OP_SKETCH/slot | slot sketch | Sketch a slot {length} between end centres and {width} wide{on_plane}
OP_SKETCH/arc_profile | arch sketch | Sketch an arch {width} wide with {height} sides and a {arc_height} rise{on_plane}
OP_SKETCH/spline | spline sketch | Sketch a closed spline profile through {points_count} points on {plane}
OP_PATH_POLYLINE | polyline path | Draw an open polyline path through {points_count} points on {plane}
OP_PATH_BEND | bent path | Draw a path with legs of {length_a} and {length_b} and a {bend_radius} bend on {plane}
OP_PATH_ARC | arc path | Draw an arc path of radius {radius} spanning {angle} on {plane}
OP_EXTRUDE | extrusion | Extrude {profile} by {height}{dir_txt}{taper_txt}
OP_REVOLVE | revolved body | Revolve {profile} by {angle} about the {axis} axis
OP_LOFT | loft | Loft a {ruled_txt}solid through {profiles_count} sections: {profiles}
OP_SWEEP | sweep | Sweep {profile} along {path}
OP_PIPE | pipe | Sweep a {tube_kind} of radius {radius}{inner_txt} along {path}
OP_BOOLEAN_JOIN | union | Join {tool} to {target}
OP_BOOLEAN_CUT | boolean cut | Cut {tool} from {target}
OP_BOOLEAN_INTERSECT | intersection | Intersect {target} with {tool}, keeping the common volume
OP_TRANSLATE | translation | Move {target} by {offset}
OP_ROTATE | rotation | Rotate {target} by {angle} about the {axis} axis
OP_LINEAR_PATTERN | linear pattern | Repeat {target} as {count} copies, each moved by {step} from the one before
OP_CIRCULAR_PATTERN | circular pattern | Repeat {target} as {count} copies over {angle} about the {axis} axis
OP_MIRROR | mirror | Mirror {target} across {mirror_plane} and join the copy
OP_SPLIT | split | Split {target} at {plane}{off_txt}, keeping the {keep} side
OP_HOLE_PATTERN | hole pattern | Drill {positions_count} holes of radius {radius} {depth_txt} in {target}
OP_RECTANGULAR_POCKET | pocket | Sink a {length_n} x {width} pocket {depth} deep{corner_txt} into {target}{at}{ang_txt}
OP_FACE_EXTRUDE_ADD | face extrusion | Extrude {sketch} by {height} out of {target} as a {semantic_words}
OP_FACE_EXTRUDE_CUT | face cut | Cut {sketch} into {target} {depth_txt} as a {semantic_words}
OP_PROFILE_CUT | profile cut | Cut {profile} {depth} deep into {target}{off_txt} as a {semantic_words}
OP_THREADED_HOLE | threaded hole | Tap a {major_diameter} threaded hole of {pitch} pitch, {depth} deep, in {target}{off_txt}
OP_HOLE | hole | Drill a {diameter} {semantic_words}{in_face}
OP_COUNTERBORE | counterbored hole | Drill a {diameter} hole, counterbored {cbore_diameter} by {cbore_depth},{in_face}
OP_COUNTERSINK | countersunk hole | Drill a {diameter} hole with a {csk_diameter} countersink of {csk_angle},{in_face}
OP_HOLE_GRID | hole grid | Drill {columns} x {rows} holes of {diameter} at {column_spacing} by {row_spacing}{in_face}
OP_BOLT_CIRCLE | bolt circle | Drill a {count}-hole bolt circle of {diameter} holes, radius {radius}{start_txt}{in_face}
OP_BOSS | boss | Add a {semantic_words} of diameter {diameter} and height {height} on {target}{at}
OP_SLOT_CUT | slot | Cut a slot {length} between end centres and {width} wide {depth_txt} into {target}{at}{ang_txt}
OP_RIB | rib | Add a {thickness} thick {semantic_words} from {sketch} to {target}
OP_GROOVE | groove | Cut a {semantic_words} into {target} by revolving {sketch} by {angle} about the {axis} axis
OP_FILLET | fillet | Round {target} with a {radius} fillet
OP_CHAMFER | chamfer | Chamfer {target} by {distance}
OP_SHELL | shell | Shell {target} to a {thickness} wall, leaving {faces_txt}
"""
_ROWS = [row.split(" | ") for row in _VOCABULARY.replace("\n    ", " ").strip().splitlines()]

_NOUNS: dict[str, str] = {key: noun for key, noun, _ in _ROWS}
SKETCH_PHRASES: dict[str, str] = {key.split("/", 1)[1]: noun for key, noun, _ in _ROWS if "/" in key}
"""Noun of every sketch profile type (``sketch_<type>`` methods: ``polygon``, ``rounded_rectangle``, ...)."""
STEP_TEMPLATES: dict[str, str] = {key: step for key, _, step in _ROWS}
"""Imperative construction-step sentence of every phrase key (``str.format`` fields)."""


def sketch_type(method: str) -> str | None:
    """The profile type of a closed-sketch method (``sketch_slot`` -> ``slot``); None for other methods."""
    kind = method[len("sketch_"):] if method.startswith("sketch_") else None
    return kind if kind in SKETCH_PHRASES else None


def phrase_key(op: str, method: str) -> str:
    """The key of :data:`STEP_TEMPLATES` for a feature: ``OP_SKETCH/<profile type>`` for a sketch (whether its
    token is the real ``OP_SKETCH`` or one of cadforge's ``OP_SKETCH_<TYPE>``), its token otherwise."""
    kind = sketch_type(method)
    return f"{SKETCH_TOKEN}/{kind}" if kind else op


GENERIC_STEP = "Add {a_noun}{dims_txt}"
"""The step of an operation the table has no row for yet (its noun is its method's words)."""


def _op_phrases() -> dict[str, str]:
    from cadforge.cad.vocabulary import BY_METHOD

    out: dict[str, str] = {}
    for spec in BY_METHOD.values():
        for token in spec.tokens:
            key = phrase_key(token, spec.method)
            out[token] = "sketch" if token == SKETCH_TOKEN else _NOUNS.get(key, spec.method.replace("_", " "))
    return out


OP_PHRASES: dict[str, str] = _op_phrases()
"""Human-readable noun of every ``OP_*`` token of the vocabulary (``OP_SKETCH``: "sketch"; each sketch's own
noun is in :data:`SKETCH_PHRASES`)."""

HOLE_OPS = ("OP_HOLE", "OP_COUNTERBORE", "OP_COUNTERSINK", "OP_THREADED_HOLE", "OP_HOLE_PATTERN", "OP_HOLE_GRID",
            "OP_BOLT_CIRCLE", "OP_STANDOFF_ARRAY_PLATE", "OP_SENSOR_MOUNT_PLATE", "OP_BOSSED_PLATE",
            "OP_SHELLED_COVER_PLATE", "OP_RIBBED_SUPPORT_PLATE", "OP_MIRRORED_LUG_PLATE", "OP_ASYMMETRIC_TAB_PROFILE_FOOT")
"""Tokens whose features drill holes (the composite plates carry theirs)."""
PATTERN_OPS = ("OP_LINEAR_PATTERN", "OP_CIRCULAR_PATTERN", "OP_HOLE_PATTERN", "OP_HOLE_GRID", "OP_BOLT_CIRCLE",
               "OP_MIRROR")
"""Tokens counted as pattern features."""
CHAMFER_OPS = ("OP_CHAMFER", "OP_SENSOR_MOUNT_PLATE")
FILLET_OPS = ("OP_FILLET",)

SELECTOR_WORDS: dict[str, str] = {
    "top_face": "top face", "bottom_face": "bottom face", "right_face": "right face", "left_face": "left face",
    "back_face": "back face", "front_face": "front face", "top_outer_edges": "top outer edges",
    "pocket_edges": "pocket edges", "top_edges": "top edges", "bottom_edges": "bottom edges",
    "vertical_edges": "vertical edges", "x_edges": "edges along X", "y_edges": "edges along Y",
    "circular_edges": "circular edges", "right_edges": "right edges", "left_edges": "left edges",
    "back_edges": "back edges", "front_edges": "front edges"}
"""Words of the named selectors (``x.top_face()``); others are spelt from their name."""
RAW_SELECTOR_WORDS: dict[str, dict[str, str]] = {
    "edges": {"|Z": "vertical edges", "|X": "edges along X", "|Y": "edges along Y", ">Z": "top edges",
              "<Z": "bottom edges", ">X": "right edges", "<X": "left edges", ">Y": "back edges",
              "<Y": "front edges", "#Z": "horizontal edges", "%CIRCLE": "circular edges", "%LINE": "straight edges"},
    "faces": {">Z": "top face", "<Z": "bottom face", ">X": "right face", "<X": "left face",
              ">Y": "back face", "<Y": "front face", "%PLANE": "planar faces", "%CYLINDER": "cylindrical faces"}}
"""Words of raw CadQuery selector strings (``x.edges('|Z')``); others read "the selected edges"."""


def phrase(key: str, method: str) -> str:
    """The noun of a phrase key (an operation without a row: the words of its method)."""
    return _NOUNS.get(key, method.replace("_", " "))


def step_template(key: str) -> str:
    """The construction-step sentence of a phrase key (:data:`GENERIC_STEP` for an operation without a row)."""
    return STEP_TEMPLATES.get(key, GENERIC_STEP)
