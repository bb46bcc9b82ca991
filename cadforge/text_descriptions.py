"""Deterministic, auditable text for a sample: facts, descriptions, template paraphrases.

:func:`record_facts` reduces a validated record (feature tree + built solid) to JSON-ready facts;
:func:`deterministic_descriptions` renders ``text/descriptions.json`` from them;
:func:`template_paraphrases` writes one ``text/llm_descriptions.jsonl`` row without an LLM; and
:func:`write_text_files` stores both atomically. Every number in every text is printed by
:func:`fmt_mm` (0.1 resolution), :func:`fmt_sig` (3 significant digits) or as a count, from a
value in the facts, so :func:`text_numbers` of any text is a subset of :func:`allowed_numbers`.
Digits glued to identifier characters (``boss_1``, ``l_bracket2``) are not numbers of the text.
"""

from __future__ import annotations

import json
import os
import random
import re
import tempfile
from pathlib import Path
from typing import Any

from .expressions import parse_expression
from .operations import (OPERATIONS, Choice, Count, FeatureList, FeatureRef, Flag, Length, PlaneRef, Point,
                         PointList, Scalar, Selection, ensure_registered)
from .validation import mass_properties, topology_counts

FACTS_VERSION = 1
ensure_registered()

OP_PHRASES = {
    "OP_BOX": "rectangular block", "OP_PLATE": "plate", "OP_CYLINDER": "cylinder", "OP_CONE": "cone",
    "OP_SPHERE": "sphere", "OP_TORUS": "torus", "OP_WEDGE": "wedge", "OP_TUBE": "tube",
    "OP_PRISM": "polygonal prism", "OP_WORKPLANE": "offset workplane", "OP_SKETCH_ON_FACE": "face workplane",
    "OP_SKETCH_RECT": "rectangle sketch", "OP_SKETCH_ROUNDED_RECT": "rounded rectangle sketch",
    "OP_SKETCH_CIRCLE": "circle sketch", "OP_SKETCH_ANNULUS": "ring sketch", "OP_SKETCH_POLYGON": "polygon sketch",
    "OP_SKETCH_SLOT": "slot sketch", "OP_SKETCH_POLYLINE": "polyline sketch",
    "OP_SKETCH_ARC_PROFILE": "arched profile sketch", "OP_SKETCH_SPLINE": "spline sketch",
    "OP_PATH_POLYLINE": "polyline path", "OP_PATH_BEND": "bent path", "OP_PATH_ARC": "arc path",
    "OP_EXTRUDE": "extrusion", "OP_REVOLVE": "revolved body", "OP_LOFT": "loft", "OP_SWEEP": "sweep",
    "OP_SWEEP_TUBE": "swept tube", "OP_JOIN": "union", "OP_CUT": "boolean cut", "OP_INTERSECT": "intersection",
    "OP_TRANSLATE": "translation", "OP_ROTATE": "rotation", "OP_LINEAR_PATTERN": "linear pattern",
    "OP_CIRCULAR_PATTERN": "circular pattern", "OP_MIRROR": "mirror", "OP_SPLIT": "split", "OP_HOLE": "hole",
    "OP_COUNTERBORE": "counterbored hole", "OP_COUNTERSINK": "countersunk hole",
    "OP_THREADED_HOLE": "threaded hole", "OP_HOLE_PATTERN": "hole row", "OP_HOLE_GRID": "hole grid",
    "OP_BOLT_CIRCLE": "bolt circle", "OP_POCKET": "pocket", "OP_BOSS": "boss", "OP_SLOT_CUT": "slot",
    "OP_FACE_EXTRUDE_ADD": "face extrusion", "OP_FACE_EXTRUDE_CUT": "face cut", "OP_PROFILE_CUT": "profile cut",
    "OP_RIB": "rib", "OP_GROOVE": "groove", "OP_FILLET": "fillet", "OP_CHAMFER": "chamfer", "OP_SHELL": "shell",
}
"""Human-readable noun for every ``OP_*`` token."""

_SKETCH_ON = " on {plane}{at}"
STEP_TEMPLATES = {
    "OP_BOX": "Create a {length} x {width} x {height} rectangular block{at}",
    "OP_PLATE": "Create a {length} x {width} plate, {thickness} thick{at}",
    "OP_CYLINDER": "Create a cylinder of radius {radius} and height {height} along the {axis} axis{at}",
    "OP_CONE": "Create a cone of bottom radius {bottom_radius}, top radius {top_radius} and height {height} "
               "along the {axis} axis{at}",
    "OP_SPHERE": "Create a sphere of radius {radius}{at}",
    "OP_TORUS": "Create a torus of major radius {major_radius} and minor radius {minor_radius}{at}",
    "OP_WEDGE": "Create a wedge {length} long, {width} wide and {height} high with a {top_length} top face{at}",
    "OP_TUBE": "Create a tube of outer radius {outer_radius}, inner radius {inner_radius} and height {height} "
               "along the {axis} axis{at}",
    "OP_PRISM": "Create a {sides}-sided prism, {diameter} across corners and {height} long, along the {axis} axis{at}",
    "OP_WORKPLANE": "Set up a workplane on the {plane} plane{off_txt}",
    "OP_SKETCH_ON_FACE": "Set up a workplane on {face}{off_txt}",
    "OP_SKETCH_RECT": "Sketch a {width} x {height} rectangle" + _SKETCH_ON + "{ang_txt}",
    "OP_SKETCH_ROUNDED_RECT": "Sketch a {width} x {height} rounded rectangle with {corner_radius} corner radius"
                              + _SKETCH_ON + "{ang_txt}",
    "OP_SKETCH_CIRCLE": "Sketch a circle of radius {radius}" + _SKETCH_ON,
    "OP_SKETCH_ANNULUS": "Sketch a ring of outer radius {outer_radius} and inner radius {inner_radius}" + _SKETCH_ON,
    "OP_SKETCH_POLYGON": "Sketch a {sides}-sided regular polygon, {diameter} across corners," + _SKETCH_ON + "{ang_txt}",
    "OP_SKETCH_SLOT": "Sketch a slot {length} between end centres and {width} wide" + _SKETCH_ON + "{ang_txt}",
    "OP_SKETCH_POLYLINE": "Sketch a closed polyline profile through {npoints} points on {plane}",
    "OP_SKETCH_ARC_PROFILE": "Sketch an arched profile {width} wide with {height} straight sides and a {arc_height} "
                             "arc rise" + _SKETCH_ON,
    "OP_SKETCH_SPLINE": "Sketch a closed spline profile through {npoints} points on {plane}",
    "OP_PATH_POLYLINE": "Draw an open polyline path through {npoints} points on {plane}",
    "OP_PATH_BEND": "Draw a bent path with legs of {length_a} and {length_b} and a {bend_radius} bend radius on {plane}",
    "OP_PATH_ARC": "Draw an arc path of radius {radius} spanning {angle} on {plane}",
    "OP_EXTRUDE": "Extrude {sketch} by {distance}{dir_txt}{taper_txt}",
    "OP_REVOLVE": "Revolve {sketch} by {angle} about the {axis} axis",
    "OP_LOFT": "Loft a {ruled_txt}solid through {nsections} sections: {sections}",
    "OP_SWEEP": "Sweep {sketch} along {path}",
    "OP_SWEEP_TUBE": "Sweep a {tube_kind} of radius {radius}{inner_txt} along {path}",
    "OP_JOIN": "Join {tool} to {target}",
    "OP_CUT": "Cut {tool} from {target}",
    "OP_INTERSECT": "Intersect {target} with {tool}, keeping the common volume",
    "OP_TRANSLATE": "Move {target} by {offset}",
    "OP_ROTATE": "Rotate {target} by {angle} about the {axis} axis",
    "OP_LINEAR_PATTERN": "{mode_verb} {count} copies of {tool}, spaced {spacing} along {direction}, {mode_prep} {target}",
    "OP_CIRCULAR_PATTERN": "{mode_verb} {count} copies of {tool}, spread over {angle} about the {axis} axis, "
                           "{mode_prep} {target}",
    "OP_MIRROR": "Mirror {target} across the {plane} plane and join the copy",
    "OP_SPLIT": "Split {target} at the {plane} plane{off_txt}, keeping the {keep} side",
    "OP_HOLE": "Drill a {diameter} {label_words} {depth_txt} in {face}{at}",
    "OP_COUNTERBORE": "Drill a {diameter} counterbored hole with a {cbore_diameter} counterbore {cbore_depth} deep, "
                      "{depth_txt}, in {face}{at}",
    "OP_COUNTERSINK": "Drill a {diameter} countersunk hole with a {csk_diameter} countersink of {csk_angle}, "
                      "{depth_txt}, in {face}{at}",
    "OP_THREADED_HOLE": "Tap a {diameter} threaded hole of {pitch} pitch {depth_txt} in {face}{at}",
    "OP_HOLE_PATTERN": "Drill a row of {count} {diameter} holes spaced {spacing}{ang_txt} {depth_txt} in {face}{at}",
    "OP_HOLE_GRID": "Drill a {columns} x {rows} grid of {diameter} holes spaced {column_spacing} by {row_spacing} "
                    "{depth_txt} in {face}{at}",
    "OP_BOLT_CIRCLE": "Drill a {count}-hole bolt circle of {diameter} holes on radius {radius}{start_txt} "
                      "{depth_txt} in {face}{at}",
    "OP_POCKET": "Sink a {length} x {width} pocket {depth} deep{corner_txt} into {face}{at}{ang_txt}",
    "OP_BOSS": "Add a {label_words} of diameter {diameter} and height {height} on {face}{at}",
    "OP_SLOT_CUT": "Cut a slot {length} between end centres and {width} wide {depth_txt} into {face}{at}{ang_txt}",
    "OP_FACE_EXTRUDE_ADD": "Extrude {sketch} outward by {distance} and join it to {target} as a {label_words}",
    "OP_FACE_EXTRUDE_CUT": "Cut {sketch} into {target} {depth_txt} as a {label_words}",
    "OP_PROFILE_CUT": "Cut {sketch} through {target} as a {label_words}",
    "OP_RIB": "Add a {thickness} thick {label_words} from {sketch} to {target}",
    "OP_GROOVE": "Cut a {label_words} into {target} by revolving {sketch} by {angle} about the {axis} axis",
    "OP_FILLET": "Round {edges} with a {radius} fillet",
    "OP_CHAMFER": "Chamfer {edges} by {distance}",
    "OP_SHELL": "Shell {target} to a {thickness} wall, opening {faces}",
}
"""Imperative construction-step sentence per token (``str.format`` fields from :func:`_fields`)."""

HOLE_OPS = ("OP_HOLE", "OP_COUNTERBORE", "OP_COUNTERSINK", "OP_THREADED_HOLE", "OP_HOLE_PATTERN", "OP_HOLE_GRID",
            "OP_BOLT_CIRCLE")
PATTERN_OPS = ("OP_LINEAR_PATTERN", "OP_CIRCULAR_PATTERN", "OP_HOLE_PATTERN", "OP_HOLE_GRID", "OP_BOLT_CIRCLE",
               "OP_MIRROR")
PURPOSES = {
    "plate": "a flat part that mounts, carries or covers other components",
    "flange": "a part that joins pipes, shafts or housings with bolts through its hole circle",
    "bracket": "a structural part that supports or attaches other components",
    "enclosure": "a housing that surrounds and protects components",
    "spacer": "a part that keeps two components a fixed distance apart",
    "stock": "raw material for machining",
}
_EDGE_WORDS = {"|Z": "vertical edges", "|X": "edges parallel to X", "|Y": "edges parallel to Y",
               ">Z": "top edges", "<Z": "bottom edges", ">X": "right edges", "<X": "left edges", ">Y": "back edges",
               "<Y": "front edges", "#Z": "horizontal edges", "#X": "edges perpendicular to X",
               "#Y": "edges perpendicular to Y", "%CIRCLE": "circular edges", "%LINE": "straight edges"}
_FACE_WORDS = {">Z": "top face", "<Z": "bottom face", ">X": "right face", "<X": "left face", ">Y": "back face",
               "<Y": "front face", "%PLANE": "planar faces", "%CYLINDER": "cylindrical faces"}
_WORDS = ("zero", "one", "two", "three", "four", "five", "six", "seven", "eight", "nine", "ten", "eleven", "twelve")
_NUM_RE = re.compile(r"(?<![A-Za-z0-9_.])(?:(?<=[\s(,\[])-|^-)?[0-9]+(?:\.[0-9]+)?(?![A-Za-z0-9_])"
                     r"|\b(?:" + "|".join(_WORDS) + r")\b", re.IGNORECASE)


# numbers ------------------------------------------------------------------------------------
def fmt_mm(x: float) -> str:
    """A length or angle at 0.1 resolution without trailing zeros: ``12``, ``12.5``, ``-3``."""
    text = f"{float(x):.1f}".rstrip("0").rstrip(".")
    return "0" if text in ("-0", "") else text


def fmt_sig(x: float, digits: int = 3) -> str:
    """``x`` to ``digits`` significant digits, in plain notation: ``123000``, ``0.0123``."""
    value = sig(x, digits)
    return str(int(value)) if value == int(value) else repr(value)


def sig(x: float, digits: int = 3) -> float | int:
    """``x`` rounded to ``digits`` significant digits (an int when whole)."""
    value = float(f"{float(x):.{digits}g}")
    return int(value) if value == int(value) and abs(value) < 1e15 else value


def text_numbers(text: str) -> list[float]:
    """Numbers written in a text: decimal literals and the count words zero..twelve.

    Digits glued to letters, digits or ``_`` (identifiers such as ``boss_1``) are not read.
    """
    out = []
    for match in _NUM_RE.finditer(text):
        token = match.group(0)
        low = token.lower()
        out.append(float(_WORDS.index(low)) if low in _WORDS else float(token))
    return out


def _numeric_leaves(data: Any):
    if isinstance(data, bool) or data is None or isinstance(data, str):
        return
    if isinstance(data, (int, float)):
        yield data
    elif isinstance(data, dict):
        for value in data.values():
            yield from _numeric_leaves(value)
    elif isinstance(data, (list, tuple)):
        for value in data:
            yield from _numeric_leaves(value)


def allowed_numbers(facts: dict) -> set[float]:
    """Every number a text may contain: each numeric fact, as is, at 0.1 resolution and to 3 digits."""
    allowed: set[float] = set()
    for value in _numeric_leaves(facts):
        allowed.update((float(value), float(fmt_mm(value)), float(fmt_sig(value))))
    return allowed


# facts --------------------------------------------------------------------------------------
def _unit(kind) -> str:
    return "deg" if isinstance(kind, Scalar) else "count" if isinstance(kind, Count) else "length"


def _evaluator(tree: dict):
    values: dict[str, float] = {}
    for p in tree["parameters"]:
        values[p["name"]] = (parse_expression(p["expr"]).evaluate(values.__getitem__)
                             if p.get("expr") else float(p["value"]))

    def evaluate(data):
        if data is None or isinstance(data, (int, float)):
            return data
        if "param" in data:
            return values[data["param"]]
        return parse_expression(data["expr"]).evaluate(values.__getitem__)

    return values, evaluate


def _r6(x):
    return None if x is None else (int(x) if isinstance(x, int) else round(float(x), 6) + 0.0)


def _readable(node: dict) -> str:
    return node["id"].replace("_", " ") if re.fullmatch(r"[A-Za-z_]+", node["id"]) else node["label"].replace("_", " ")


def _feature_facts(step: int, node: dict, semantic: dict, evaluate) -> dict:
    spec = OPERATIONS[node["op"]]
    dims, options, points, refs = [], {}, {}, {}
    for arg in spec.args:
        data = node["args"].get(arg.name, None if arg.required else arg.default)
        kind = arg.kind
        if isinstance(kind, (Length, Scalar, Count)):
            param = data.get("param") if isinstance(data, dict) else None
            dims.append({"arg": arg.name, "value": _r6(evaluate(data)), "unit": _unit(kind), "param": param,
                         "expr": data.get("expr") if isinstance(data, dict) else None,
                         "semantic_type": semantic.get(param)})
        elif isinstance(kind, (Choice, Flag)):
            options[arg.name] = data
        elif isinstance(kind, Point):
            points[arg.name] = [_r6(evaluate(v)) for v in data]
        elif isinstance(kind, PointList):
            points[arg.name] = [[_r6(evaluate(v)) for v in p] for p in data]
        elif isinstance(kind, (FeatureRef, FeatureList, PlaneRef, Selection)):
            refs[arg.name] = data
    value = {d["arg"]: d["value"] for d in dims}
    holes = {"OP_HOLE_PATTERN": value.get("count"), "OP_BOLT_CIRCLE": value.get("count"),
             "OP_HOLE_GRID": (value.get("rows") or 0) * (value.get("columns") or 0)}.get(node["op"], 1)
    return {"step": step, "id": node["id"], "op": node["op"], "phrase": OP_PHRASES[node["op"]],
            "label": node["label"], "role": node["role"], "name": _readable(node), "returns": spec.returns,
            "deps": list(node["deps"]), "dims": dims, "options": options, "points": points, "refs": refs,
            "holes": holes if node["op"] in HOLE_OPS else 0}


def record_facts(tree: dict, shape, *, level: int, template: str) -> dict:
    """JSON-ready facts of a validated record (feature tree plus its built solid).

    Args:
        tree: the part's feature tree (``part.to_tree()``).
        shape: the built solid (``part.build()``).
        level: the template's complexity level.
        template: the template family name.

    Returns:
        A dict with a fixed key order: identity, bounding box and sorted size, volume and area
        (3 significant digits and raw), topology counts, feature/op/hole/pattern counts and one
        entry per feature with its evaluated dimensions.
    """
    from .errors import CadforgeError
    from .templates import get_template

    values, evaluate = _evaluator(tree)
    semantic = {p["name"]: p["semantic_type"] for p in tree["parameters"]}
    features = [_feature_facts(i + 1, n, semantic, evaluate) for i, n in enumerate(tree["features"])]
    bb = shape.BoundingBox()
    box = {"x": float(fmt_mm(bb.xlen)), "y": float(fmt_mm(bb.ylen)), "z": float(fmt_mm(bb.zlen))}
    size = sorted(box.values(), reverse=True)
    mass = mass_properties(shape)
    ops: dict[str, int] = {}
    for f in features:
        ops[f["op"]] = ops.get(f["op"], 0) + 1
    try:
        desc = get_template(template).description
    except CadforgeError:
        desc = ""
    diameters = sorted({float(fmt_mm(d["value"])) for f in features if f["op"] in HOLE_OPS
                        for d in f["dims"] if d["arg"] == "diameter"})
    return {
        "facts_version": FACTS_VERSION, "name": tree["part"]["name"], "category": tree["part"]["category"],
        "template": template, "template_description": desc if not re.search(r"[0-9]", desc) else "",
        "level": level, "units": tree["part"]["units"], "seed": tree["part"]["seed"],
        "bbox": box, "bbox_min": [float(fmt_mm(v)) for v in (bb.xmin, bb.ymin, bb.zmin)],
        "bbox_max": [float(fmt_mm(v)) for v in (bb.xmax, bb.ymax, bb.zmax)],
        "size": {"length": size[0], "width": size[1], "height": size[2]},
        "volume": sig(mass["volume"]), "volume_raw": _r6(mass["volume"]),
        "surface_area": sig(mass["area"]), "surface_area_raw": _r6(mass["area"]),
        **topology_counts(shape), "solids": len(shape.Solids()),
        "feature_count": len(features), "parameter_count": len(tree["parameters"]), "op_counts": ops,
        "hole_count": sum(f["holes"] for f in features), "hole_feature_count": sum(ops.get(o, 0) for o in HOLE_OPS),
        "hole_diameters": diameters, "pattern_count": sum(ops.get(o, 0) for o in PATTERN_OPS),
        "fillet_count": ops.get("OP_FILLET", 0), "chamfer_count": ops.get("OP_CHAMFER", 0),
        "parameters": [{"name": p["name"], "value": _r6(values[p["name"]]), "semantic_type": p["semantic_type"],
                        "derived": bool(p.get("expr")), "expr": p.get("expr")} for p in tree["parameters"]],
        "features": features,
    }


# phrases ------------------------------------------------------------------------------------
def _count(n: int, words: bool) -> str:
    return _WORDS[n] if words and 0 <= n < len(_WORDS) else str(n)


def _plural(n: int, noun: str, words: bool = False) -> str:
    many = "vertices" if noun == "vertex" else noun + ("es" if noun.endswith(("s", "sh")) else "s")
    return f"{_count(n, words)} {noun if n == 1 else many}"


def _a(text: str) -> str:
    head = text.split(" ")[0]
    vowel = head[:1].lower() in "aeio8" or head.split(".")[0] in ("11", "18")
    return ("an " if vowel else "a ") + text


def _join(items: list[str]) -> str:
    return items[0] if len(items) == 1 else ", ".join(items[:-1]) + " and " + items[-1]


def _cap(text: str) -> str:
    return text[:1].upper() + text[1:]


def _low(text: str) -> str:
    return text[:1].lower() + text[1:]


def _dim(f: dict, arg: str):
    return next(d["value"] for d in f["dims"] if d["arg"] == arg)


def _with_unit(value, unit: str, units: str) -> str:
    if value is None:
        return "none"
    return f"{fmt_mm(value)}°" if unit == "deg" else str(value) if unit == "count" else f"{fmt_mm(value)} {units}"


class _Namer:
    """Readable references to features, as seen from one step."""

    def __init__(self, facts: dict):
        self.by_id = {f["id"]: f for f in facts["features"]}
        self.features = facts["features"]

    def ref(self, ref_id: str, step: int) -> str:
        f = self.by_id[ref_id]
        latest = next((g for g in reversed(self.features[:step - 1]) if g["returns"] == "solid"), None)
        if latest is f and "target" in f["refs"]:
            return "the body"
        if re.fullmatch(r"[A-Za-z_]+", f["id"]):
            return "the " + f["name"]
        return f"the {f['name']} from step {f['step']}"

    def selection(self, data: dict, step: int) -> str:
        owner = self.ref(data["ref"], step)
        if "edges" in data:
            return f"the {_EDGE_WORDS.get(data['edges'], 'selected edges')} of {owner}"
        return f"the {_FACE_WORDS.get(data['faces'], 'selected faces')} of {owner}"


def _fields(f: dict, namer: _Namer, units: str) -> dict:
    fields: dict[str, Any] = {"label_words": f["label"].replace("_", " ")}
    raw = {d["arg"]: d["value"] for d in f["dims"]}
    for d in f["dims"]:
        fields[d["arg"]] = _with_unit(d["value"], d["unit"], units)
    fields.update({k: str(v) for k, v in f["options"].items()})
    for name, data in f["refs"].items():
        if isinstance(data, list):
            fields[name] = _join([namer.ref(d["ref"], f["step"]) for d in data])
            fields["nsections"] = str(len(data))
        elif isinstance(data, str):
            fields[name] = f"the {data} plane"
        elif len(data) == 2:
            fields[name] = namer.selection(data, f["step"])
        else:
            fields[name] = namer.ref(data["ref"], f["step"])
    fields["at"] = ""
    for name, pts in f["points"].items():
        if name == "points":
            fields["npoints"] = str(len(pts))
        elif name == "offset":
            fields["offset"] = "(" + ", ".join(fmt_mm(v) for v in pts) + f") {units}"
        elif any(fmt_mm(v) != "0" for v in pts):
            fields["at"] = " at (" + ", ".join(fmt_mm(v) for v in pts) + f") {units}"
    if "depth" in raw:
        fields["depth_txt"] = "through all" if raw["depth"] is None else f"{fields['depth']} deep"
    fields["off_txt"] = f" offset by {fields['offset']}" if raw.get("offset") else ""
    fields["ang_txt"] = f" at an angle of {fields['angle']}" if raw.get("angle") else ""
    fields["taper_txt"] = f" with a {fields['taper']} draft" if raw.get("taper") else ""
    fields["start_txt"] = f" starting at {fields['start_angle']}" if raw.get("start_angle") else ""
    fields["corner_txt"] = f" with {fields['corner_radius']} corner radii" if raw.get("corner_radius") else ""
    fields["dir_txt"] = {"reverse": " in the reverse direction", "both": " symmetrically about its plane"}.get(
        f["options"].get("direction"), "")
    fields["ruled_txt"] = "ruled " if f["options"].get("ruled") else ""
    fields["tube_kind"] = "solid rod" if "inner_radius" in raw and raw["inner_radius"] is None else "tube"
    fields["inner_txt"] = f" with a bore of radius {fields['inner_radius']}" if raw.get("inner_radius") else ""
    cut = f["options"].get("mode") == "cut"
    fields["mode_verb"], fields["mode_prep"] = ("Cut", "from") if cut else ("Join", "to")
    return fields


def construction_step(f: dict, facts: dict) -> str:
    """The numbered construction step of one feature fact, e.g. ``"2. Round the vertical edges ..."``."""
    text = STEP_TEMPLATES[f["op"]].format_map(_fields(f, _Namer(facts), facts["units"]))
    return f"{f['step']}. {text}."


def _feature_np(f: dict, facts: dict, tools: set[str], words: bool) -> tuple[str, str | None] | None:
    """A short noun phrase for captions (singular, plural core) or None for construction-only steps."""
    u = facts["units"]
    v = {d["arg"]: d["value"] for d in f["dims"]}
    mm = {k: f"{fmt_mm(x)} {u}" for k, x in v.items() if isinstance(x, (int, float))}
    op, label = f["op"], f["label"].replace("_", " ")
    tool = f["refs"].get("tool", {}).get("ref")
    tool_name = next((g["name"] for g in facts["features"] if g["id"] == tool), "")
    if f["id"] in tools or f["role"] == "construction" or f["returns"] != "solid" or "target" not in f["refs"]:
        return None
    if op == "OP_HOLE" or op in ("OP_COUNTERBORE", "OP_COUNTERSINK", "OP_THREADED_HOLE", "OP_BOSS", "OP_RIB"):
        size = mm["thickness"] if op == "OP_RIB" else mm["diameter"]
        noun = {"OP_COUNTERBORE": "counterbored hole", "OP_COUNTERSINK": "countersunk hole",
                "OP_THREADED_HOLE": "tapped hole", "OP_BOSS": label, "OP_RIB": label}.get(op, label)
        return _a(f"{size} {noun}"), f"{size} {noun}{'es' if noun.endswith('s') else 's'}"
    if op == "OP_HOLE_PATTERN":
        return f"{_count(v['count'], words)} {mm['diameter']} holes in a row", None
    if op == "OP_HOLE_GRID":
        n = v["rows"] * v["columns"]
        return f"{_count(n, words)} {mm['diameter']} holes in a {v['columns']} x {v['rows']} grid", None
    if op == "OP_BOLT_CIRCLE":
        return f"{_count(v['count'], words)} {mm['diameter']} holes on a {mm['radius']} radius bolt circle", None
    if op in ("OP_POCKET", "OP_SLOT_CUT"):
        noun = "pocket" if op == "OP_POCKET" else "slot"
        return _a(f"{mm['length']} x {mm['width']} {noun}"), f"{mm['length']} x {mm['width']} {noun}s"
    if op == "OP_FILLET":
        return (f"{mm['radius']} rounded corners" if f["label"] == "corner_round" else f"{mm['radius']} fillets"), None
    if op == "OP_CHAMFER":
        return f"{mm['distance']} chamfers", None
    if op == "OP_SHELL":
        return f"a {mm['thickness']} shell wall", None
    if op in ("OP_FACE_EXTRUDE_ADD", "OP_FACE_EXTRUDE_CUT", "OP_PROFILE_CUT", "OP_GROOVE"):
        return _a(label), label + "s"
    if op == "OP_JOIN":
        return _a(f"added {tool_name}"), None
    if op == "OP_CUT":
        return _a(f"{tool_name} cutout"), None
    if op == "OP_INTERSECT":
        return f"a shape trimmed by the {tool_name}", None
    if op in ("OP_LINEAR_PATTERN", "OP_CIRCULAR_PATTERN"):
        how = "in a row" if op == "OP_LINEAR_PATTERN" else f"around the {f['options']['axis']} axis"
        kind = "cut" if f["options"].get("mode") == "cut" else "added"
        return f"{_count(v['count'], words)} {kind} copies of the {tool_name} {how}", None
    if op == "OP_MIRROR":
        return f"mirror symmetry about the {f['options']['plane']} plane", None
    if op == "OP_SPLIT":
        return f"a cut at the {f['options']['plane']} plane", None
    return None


def feature_phrases(facts: dict, words: bool = True) -> list[str]:
    """Caption noun phrases of the part's visible features, identical ones merged with a count."""
    tools = {f["refs"]["tool"]["ref"] for f in facts["features"] if "tool" in f["refs"]}
    found: list[list] = []
    for f in facts["features"]:
        np = _feature_np(f, facts, tools, words)
        if np is None:
            continue
        same = next((item for item in found if item[0] == np[0] and np[1]), None)
        if same:
            same[2] += 1
        else:
            found.append([np[0], np[1], 1])
    return [text if n == 1 else f"{_count(n, words)} {plural}" for text, plural, n in found]


def _size(facts: dict) -> str:
    s = facts["size"]
    return f"{fmt_mm(s['length'])} x {fmt_mm(s['width'])} x {fmt_mm(s['height'])} {facts['units']}"


def _noun(facts: dict, pick: int = 0) -> str:
    words = facts["template"].replace("_", " ")
    options = [facts["category"]]
    if re.fullmatch(r"[A-Za-z ]+", words):
        options.insert(0, " ".join(w.upper() if len(w) == 1 else w for w in words.split(" ")))
    return options[pick % len(options)]


def _counts_sentence(facts: dict) -> str:
    holes = [f"{f['holes']} from the {f['phrase']} of step {f['step']}" for f in facts["features"] if f["holes"]]
    text = f"It carries {_plural(facts['hole_count'], 'hole')} in total" + (f": {_join(holes)}." if holes else ".")
    parts = [_plural(facts["pattern_count"], "pattern feature"), _plural(facts["fillet_count"], "fillet"),
             _plural(facts["chamfer_count"], "chamfer")]
    return f"{text} It has {_join(parts)}."


def _brep_sentence(facts: dict) -> str:
    b, u = facts["bbox"], facts["units"]
    return (f"The validated B-Rep solid has {_plural(facts['faces'], 'face')}, {_plural(facts['edges'], 'edge')} and "
            f"{_plural(facts['vertices'], 'vertex')}, a volume of about {fmt_sig(facts['volume'])} {u}³ and a surface "
            f"area of about {fmt_sig(facts['surface_area'])} {u}²; its bounding box measures {fmt_mm(b['x'])} {u} in X, "
            f"{fmt_mm(b['y'])} {u} in Y and {fmt_mm(b['z'])} {u} in Z.")


def _param_text(p: dict, units: str) -> str:
    name = p["name"].replace("_", " ") if not re.search(r"[0-9]", p["name"]) else p["name"]
    value = f"{fmt_mm(p['value'])}°" if p["semantic_type"] == "angle" else f"{fmt_mm(p['value'])} {units}"
    return f"{name} {value} ({p['semantic_type']}{', derived' if p['derived'] else ''})"


def deterministic_descriptions(facts: dict, tree: dict) -> dict:
    """The ``text/descriptions.json`` content of a sample, rendered only from its facts.

    Args:
        facts: the output of :func:`record_facts`.
        tree: the feature tree the facts were taken from (its feature order is checked).

    Returns:
        ``caption, short_caption, summary, description, deterministic_caption, construction_steps, facts``.
    """
    if [f["id"] for f in facts["features"]] != [n["id"] for n in tree["features"]]:
        raise ValueError("facts do not belong to this feature tree")
    steps = [construction_step(f, facts) for f in facts["features"]]
    nps = feature_phrases(facts, words=True)
    noun, size = _noun(facts), _size(facts)
    with_txt = f" with {_join(nps)}" if nps else ""
    caption = _cap(_a(f"{size} {noun}{with_txt}."))
    shown = _short_features(facts)
    short = _cap(noun) + (f" with {_join([f['phrase'] for f in shown])}" if shown else "")
    summary = (f"{caption} It is built from {_plural(facts['feature_count'], 'feature')} and carries "
               f"{_plural(facts['hole_count'], 'hole', True)}. The solid has {_plural(facts['faces'], 'face')} and a "
               f"volume of about {fmt_sig(facts['volume'])} {facts['units']}³.")
    purpose = PURPOSES.get(facts["category"], "a mechanical part")
    intro = (f"This {facts['category']} part comes from the {facts['template']} template at level {facts['level']}"
             + (f" ({_low(facts['template_description'].rstrip('.'))})" if facts["template_description"] else "")
             + f"; a {facts['category']} is {purpose}.")
    body = " ".join(f"Step {s.split('. ', 1)[0]} makes the {f['name']} ({f['phrase']}): {_low(s.split('. ', 1)[1])}"
                    for s, f in zip(steps, facts["features"]))
    params = "; ".join(_param_text(p, facts["units"]) for p in facts["parameters"])
    description = " ".join(filter(None, [
        intro, f"Its overall size is {size} (length x width x height).",
        f"The construction history has {_plural(facts['feature_count'], 'feature')} "
        f"using {_plural(len(facts['op_counts']), 'operation type')}.", body, _counts_sentence(facts),
        f"It is driven by {_plural(facts['parameter_count'], 'parameter')}: {params}." if params else "",
        _brep_sentence(facts)]))
    det = (f"{facts['category']} | {facts['template']} | level {facts['level']} | "
           f"{_plural(facts['feature_count'], 'feature')} | {size} | {_plural(facts['hole_count'], 'hole')} | "
           f"{_plural(facts['pattern_count'], 'pattern')} | {_plural(facts['fillet_count'], 'fillet')} | "
           f"{_plural(facts['chamfer_count'], 'chamfer')} | {_plural(facts['faces'], 'face')}")
    return {"caption": caption, "short_caption": short, "summary": summary, "description": description,
            "deterministic_caption": det, "construction_steps": steps, "facts": facts}


def _short_features(facts: dict) -> list[dict]:
    tools = {f["refs"]["tool"]["ref"] for f in facts["features"] if "tool" in f["refs"]}
    seen, out = set(), []
    for f in facts["features"]:
        if _feature_np(f, facts, tools, True) is not None and f["phrase"] not in seen:
            seen.add(f["phrase"])
            out.append(f)
    return out[:3]


# paraphrases --------------------------------------------------------------------------------
_PROMPTS = (
    "Model {a_size_noun}{with_txt}.",
    "Create {a_noun} about {l} long, {w} wide and {h} tall{feat_txt}.",
    "I need a CAD model of {a_noun}{colon_txt}, overall {size}.",
    "Design {a_noun} ({size}){that_txt}.",
    "Build a parametric {noun}{with_txt}; keep the envelope at {size}.",
    "Can you make {a_noun} measuring {size}{with_txt}?",
    "Generate {a_noun} part: {steps_txt}.",
)
_CAPTIONS = ("{A_size_noun}{with_txt}.", "{Noun} of {size}{with_txt}.", "Parametric {noun}, {size}{with_txt}.")
_INTROS = ("This is {a_noun} of {size}.", "The part is {a_noun} measuring {size}.",
           "Here, {a_noun} with an overall size of {size} is modeled.")
_SEQUENCE = ("To build it, {steps_txt}.", "The model is made as follows: {steps_txt}.", "Construction: {steps_txt}.")


def template_paraphrases(facts: dict, tree: dict, seed: int) -> dict:
    """One ``llm_descriptions.jsonl`` row made without an LLM, deterministic for (facts, tree, seed).

    Args:
        facts: the output of :func:`record_facts`.
        tree: the feature tree the facts were taken from.
        seed: chooses among the phrasings (``random.Random(seed)``).

    Returns:
        ``{"caption", "description", "prompts" (3 distinct), "source": "template", "prompt_template_version": None}``.
    """
    if [f["id"] for f in facts["features"]] != [n["id"] for n in tree["features"]]:
        raise ValueError("facts do not belong to this feature tree")
    rng = random.Random(seed)
    words = rng.random() < 0.5
    nps = feature_phrases(facts, words=words)
    noun, size, s, u = _noun(facts, rng.randrange(2)), _size(facts), facts["size"], facts["units"]
    steps = [_low(construction_step(f, facts).split(". ", 1)[1].rstrip(".")) for f in facts["features"]]
    seq = [("first " if i == 0 and len(steps) > 1 else "finally " if i == len(steps) - 1 and i else "then " if i else "")
           + step for i, step in enumerate(steps)]
    f = {"noun": noun, "Noun": _cap(noun), "a_noun": _a(noun), "size": size, "a_size_noun": _a(f"{size} {noun}"),
         "A_size_noun": _cap(_a(f"{size} {noun}")), "l": f"{fmt_mm(s['length'])} {u}",
         "w": f"{fmt_mm(s['width'])} {u}", "h": f"{fmt_mm(s['height'])} {u}",
         "with_txt": f" with {_join(nps)}" if nps else "", "feat_txt": f", featuring {_join(nps)}" if nps else "",
         "colon_txt": f": {_join(nps)}" if nps else "", "that_txt": f" that has {_join(nps)}" if nps else "",
         "steps_txt": "; ".join(seq)}
    prompts = [p.format_map(f) for p in rng.sample(_PROMPTS, 3)]
    caption = rng.choice(_CAPTIONS).format_map(f)
    holes = facts["hole_count"]
    counts = (f"It has {_plural(holes, 'hole', words)} and {_plural(facts['feature_count'], 'modeling step', words)}."
              if rng.random() < 0.5 else
              f"Its history holds {_plural(facts['feature_count'], 'feature', words)}, giving "
              f"{_plural(holes, 'hole', words)} in the finished solid.")
    brep = (f"The B-Rep has {_plural(facts['faces'], 'face')} and {_plural(facts['edges'], 'edge')}, enclosing about "
            f"{fmt_sig(facts['volume'])} {u}³.")
    description = " ".join([rng.choice(_INTROS).format_map(f), rng.choice(_SEQUENCE).format_map(f), counts, brep])
    return {"caption": caption, "description": description, "prompts": prompts, "source": "template",
            "prompt_template_version": None}


# files --------------------------------------------------------------------------------------
def _atomic_write(path: Path, text: str) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="\n") as handle:
            handle.write(text)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def write_text_files(sample_dir, descriptions: dict, llm_rows: list[dict]) -> list[Path]:
    """Write ``text/descriptions.json`` and ``text/llm_descriptions.jsonl`` under a sample folder, atomically.

    Args:
        sample_dir: the sample folder (``text/`` is created in it).
        descriptions: the output of :func:`deterministic_descriptions`.
        llm_rows: rows such as :func:`template_paraphrases` returns, one JSON object per line.

    Returns:
        The two paths written, descriptions first.
    """
    folder = Path(sample_dir) / "text"
    folder.mkdir(parents=True, exist_ok=True)
    desc_path, rows_path = folder / "descriptions.json", folder / "llm_descriptions.jsonl"
    _atomic_write(desc_path, json.dumps(descriptions, indent=2, ensure_ascii=False) + "\n")
    _atomic_write(rows_path, "".join(json.dumps(row, ensure_ascii=False, sort_keys=False) + "\n" for row in llm_rows))
    return [desc_path, rows_path]


__all__ = ["OP_PHRASES", "STEP_TEMPLATES", "record_facts", "deterministic_descriptions", "template_paraphrases",
           "write_text_files", "text_numbers", "allowed_numbers", "fmt_mm", "fmt_sig", "sig", "construction_step",
           "feature_phrases"]
