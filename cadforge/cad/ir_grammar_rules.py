"""The tables of the training-IR grammar that :mod:`cadforge.cad.ir_grammar` checks.

:data:`RULES` (rule id: the rule, ``(chosen)`` marking the strict reading taken where the facts file is
silent), the seven :data:`ROLES`, the named :data:`SELECTORS`, :data:`OPS` (the facts file's table: op token:
id base, role, DEP/TARGET shape, PARAMS keys the IR always writes) and :data:`SHAPES` (per shape the TARGET
forms it takes).
"""

from __future__ import annotations

from typing import NamedTuple

__all__ = ["FIRST_SOLID", "KEYWORDS", "OPS", "PROFILE_OPS", "RESERVED_KEYS", "ROLES", "RULES", "SELECTORS", "SHAPES",
           "SKETCH_KEYS", "OpSpec"]

RULES: dict[str, str] = {  # rule id: the rule; (chosen): the strict, plausible reading where the facts file is silent
    "blank-line": "no blank line",
    "trailing-space": "no trailing whitespace on a line (a carriage return included)",
    "spacing": "fields separated by single spaces: no tab, no double or leading space",
    "line-kind": "every line starts with PART, PARAM, F or END",
    "line-order": "PART first, then the PARAM lines, then the F lines (at least one: chosen), then END",
    "end": "the file ends with END alone on its line and exactly one newline; nothing after END",
    "header": "PART <sample_id> CAT <category> UNITS mm SEED <int>; id [a-z0-9][a-z0-9_]*, seed >= 0 (chosen)",
    "param-syntax": "PARAM <name> <value> MIN <v> MAX <v> [EXPR <expr>] SEM <sem>; name [a-z][a-z0-9_]* (chosen)",
    "param-bounds": "every PARAM has MIN and MAX, the derived ones too",
    "param-order": "PARAM lines in alphabetical order: Python's sorted(), i.e. code points (chosen)",
    "param-duplicate": "one PARAM line per name",
    "param-range": "MIN <= value <= MAX (chosen)",
    "number": "shortest form: -?digits[.digits], no +, exponent, leading/trailing zeros or -0; 3 not 3.0 (see format_number)",
    "sem": "a semantic type (PARAM and F) is a lowercase snake word [a-z][a-z0-9_]* (chosen)",
    "expr-syntax": "EXPR: names, numbers, + - * /, unary -, parentheses, min()/max() of 2+ arguments (chosen: the examples')",
    "expr-name": "EXPR names only declared PARAMs, declared anywhere in the file (a later one too)",
    "expr-cycle": "no PARAM's EXPR depends on itself (chosen)",
    "expr-value": "a derived value is its EXPR's on the written values, to half a unit of its last decimal (chosen)",
    "f-syntax": "F <id> OP_<TOKEN> SEM <sem> ROLE <role> [DEP <ids>] [TARGET <refs>] [PARAMS k=v ...]",
    "f-keyword-order": "DEP, TARGET, PARAMS at most once each, in this order",
    "op-token": "the op token is OP_ and upper-case words [A-Z0-9]+ joined by _",
    "id-format": "an id is <base>_NNN: a snake base, exactly three digits",
    "id-counter": "per base the counter runs 001, 002, ... in order of appearance; no id twice",
    "id-base": "the id base is the op's: the table's, else the token in lower case (chosen)",
    "role": "ROLE is one of the seven roles",
    "op-role": "a table op has its table role; box/cylinder primary_body iff no earlier line made a solid (chosen)",
    "list-spacing": "no spaces inside DEP, TARGET, lists and dicts",
    "dep": "DEP ids comma-separated, well formed, unique (chosen)",
    "dep-ref": "every DEP id is defined on an earlier F line",
    "target": "TARGET is one or two refs <id> or <id>.top_face|top_outer_edges|pocket_edges (or another name of SELECTORS)",
    "target-ref": "every TARGET id is defined on an earlier F line",
    "target-dep": "every TARGET id is also in DEP (chosen: DEP lists what the call consumes)",
    "target-kind": "TARGET of a table op has the op's shape (face, edges, sketch, two solids...: _SHAPES, chosen)",
    "op-keywords": "a table op carries DEP/TARGET/PARAMS as its shape says (none for primitives, DEP only for moves...)",
    "params-syntax": "a PARAMS entry is key=value with a lowercase snake key",
    "params-order": "PARAMS keys in alphabetical order (code points)",
    "params-duplicate": "one PARAMS entry per key",
    "op-params": "a table op writes its OPS keys (others may follow); never name/semantic_type/target/tool",
    "hole-count": "count of OP_HOLE_PATTERN (hole_count of OP_BOSSED_PLATE: chosen) = its number of positions",
    "value": "a value: number, @name, -@name, THROUGH, bare word (None too: chosen), [v,...], {k:v,...}; no arithmetic",
    "param-ref": "@name names a declared PARAM",
    "through": "'through' (quoted or in any other spelling) is written THROUGH",
    "bare-string": "strings are written bare, without quotes",
    "value-bool": "booleans are written 1 / 0, never True/False",
    "dict-order": "the keys of a {k:v} dict are snake words, unique and alphabetical (chosen)",
}

ROLES = ("primary_body", "secondary_feature", "functional_feature", "functional_cut", "finishing_feature",
         "pattern_feature", "profile_definition")
SELECTORS = ("top_face", "top_outer_edges", "pocket_edges",
             # cadforge's further named selectors (its extension, like its extra ops; cadforge.cad.handles.NAMED_SELECTORS)
             "bottom_face", "right_face", "left_face", "back_face", "front_face", "top_step_face", "bottom_step_face",
             "top_edges", "bottom_edges",
             "vertical_edges", "x_edges", "y_edges", "circular_edges", "right_edges", "left_edges", "back_edges", "front_edges")
FIRST_SOLID = "primary_body|secondary_feature"  # box / cylinder: primary_body if first solid, else secondary


class OpSpec(NamedTuple):
    """A row of the facts file's table: id base, role, shape (see _SHAPES), PARAMS keys always written."""
    base: str
    role: str
    shape: str
    params: tuple[str, ...] = ()
    no_params: bool = False


def _op(base: str, role: str, shape: str, params: str = "", no_params: bool = False) -> OpSpec:
    return OpSpec(base, role, shape, tuple(params.split()), no_params)


_PB, _SF, _FF, _FC = "primary_body", "secondary_feature", "functional_feature", "functional_cut"
_THREAD = ("depth direction end_finishes interference major_diameter max_helix_segments offset offset_mode pitch simple"
           " thread_segments_per_turn")
_PLATE = "height hole_positions hole_radius thickness width"
OPS: dict[str, OpSpec] = {
    "OP_HOLE_PATTERN": _op("hole", _FF, "face", "count depth positions radius"),
    "OP_TRANSLATE": _op("translate", _SF, "dep", "offset"),
    "OP_BOOLEAN_JOIN": _op("join", _SF, "pair", no_params=True),
    "OP_SKETCH": _op("sketch", "profile_definition", "none", "profile_type"),
    "OP_EXTRUDE": _op("extrude", _SF, "profile", "height"),
    "OP_RECTANGULAR_POCKET": _op("pocket", _FC, "face", "depth length width"),
    "OP_PLATE": _op("plate", _PB, "none", "height thickness width"),
    "OP_BOX": _op("box", FIRST_SOLID, "none", "height length width"),
    "OP_CYLINDER": _op("cylinder", FIRST_SOLID, "none", "height radius"),
    "OP_CHAMFER": _op("chamfer", "finishing_feature", "edges", "distance"),
    "OP_FILLET": _op("fillet", "finishing_feature", "edges", "radius"),
    "OP_MIRROR": _op("mirror", "pattern_feature", "dep", "axis"),
    "OP_SWEEP_TUBE": _op("sweep_tube", _PB, "none", "path_height path_length path_mid_length path_offset profile_segments radius"),
    "OP_LOFT": _op("loft", _SF, "dep", no_params=True),
    "OP_SKETCH_ON_FACE": _op("face_sketch", "profile_definition", "face", "center centered height profile width workplane"),
    "OP_FACE_EXTRUDE_ADD": _op("face_add", _FF, "sketch_face", "operation"),
    "OP_FACE_EXTRUDE_CUT": _op("face_cut", _FC, "sketch_face", "operation"),
    "OP_PROFILE_CUT": _op("profile_cut", _FF, "face_any", "depth direction extra_cut_length offset offset_mode"),
    "OP_LOFT_ADAPTER": _op("loft_adapter", _PB, "none", "height lower_radius segments upper_radius"),
    "OP_CIRCULAR_PATTERN": _op("circular_pattern", "pattern_feature", "dep", "count"),
    "OP_REVOLVE": _op("revolve", _SF, "profile"),
    "OP_LINEAR_PATTERN": _op("linear_pattern", "pattern_feature", "dep", "count step"),
    "OP_BOOLEAN_CUT": _op("cut", _FF, "pair", no_params=True),
    "OP_BOOLEAN_INTERSECT": _op("intersect", _SF, "pair", no_params=True),
    "OP_SHELL": _op("shell", _SF, "solid", "faces_to_remove thickness"),
    "OP_ELLIPSOID": _op("ellipsoid", _PB, "none", "radii"),
    "OP_THREADED_HOLE": _op("threaded_hole", _FF, "face", _THREAD),
    "OP_REVOLVED_BUSHING": _op("revolved_bushing", _PB, "none", "inner_radius outer_radius section_height"),
    "OP_CAPSULE": _op("capsule", _PB, "none", "height radius"), "OP_SPHERE": _op("sphere", _PB, "none", "radius"),
    "OP_TORUS": _op("torus", _PB, "none", "major_radius minor_radius"), "OP_WEDGE": _op("wedge", _PB, "none", ""),
    "OP_CLIPPED_OFFSET_STOCK": _op("clipped_offset_stock", _PB, "none", "clip_size offset_distance sphere_radius"),
    "OP_STANDOFF_ARRAY_PLATE": _op("standoff_array_plate", _PB, "none",
                                   "height hole_radius positions standoff_height standoff_radius thickness width"),
    "OP_SENSOR_MOUNT_PLATE": _op("sensor_mount_plate", _PB, "none", f"{_PLATE} boss_center boss_height boss_radius chamfer_distance"),
    "OP_BOSSED_PLATE": _op("bossed_plate", _PB, "none", f"{_PLATE} boss_center boss_height boss_radius hole_count"),
    "OP_SHELLED_COVER_PLATE": _op("shelled_cover_plate", _PB, "none", f"{_PLATE} shell_faces_to_remove shell_thickness"),
    "OP_RIBBED_SUPPORT_PLATE": _op("ribbed_support_plate", _PB, "none", f"{_PLATE} rib_height rib_length rib_offset_y rib_width"),
    "OP_MIRRORED_LUG_PLATE": _op("mirrored_lug_plate", _PB, "none", f"{_PLATE} lug_height lug_length lug_offset_x lug_width"),
}
PROFILE_OPS = ("OP_SKETCH", "OP_SKETCH_ON_FACE")
SKETCH_KEYS = {"polygon": ("closed", "points"), "rectangle": ("height", "width"), "circle": ("radius", "segments")}
RESERVED_KEYS = ("name", "semantic_type", "target", "tool")
KEYWORDS = ("DEP", "TARGET", "PARAMS")

SHAPES: dict[str, tuple[tuple[str, ...], ...]] = {  # per shape the TARGET forms it takes, a ref as "kind.selector"
    "none": (), "dep": (), "solid": (("solid.",),), "profile": (("profile.",),), "face": (("solid.top_face",),),
    "edges": (("solid.top_outer_edges",), ("solid.pocket_edges",), ("solid.top_face",)), "pair": (("solid.", "solid."),),
    "sketch_face": (("profile.", "solid.top_face"),), "face_any": (("solid.top_face",), ("profile.", "solid.top_face")),
}
