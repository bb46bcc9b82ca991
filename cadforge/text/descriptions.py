"""Deterministic, auditable text of a sample: :func:`record_facts` (JSON-ready facts of the validated record),
:func:`deterministic_descriptions` (``text/descriptions.json``), :func:`template_paraphrases` (an LLM-free
``text/llm_descriptions.jsonl`` row) and :func:`write_text_files`. Every number of every text is a fact printed by
:func:`fmt_mm` (0.1 resolution), :func:`sig` (3 digits) or as a count: ``text_numbers ⊆ allowed_numbers(facts)``.
"""

from __future__ import annotations

import json
import os
import random
import re
from collections import Counter
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from cadforge.cad.expressions import parse_expression
from cadforge.cad.registry import (
    Choice,
    Count,
    FeatureList,
    FeatureRef,
    Flag,
    Length,
    PlaneRef,
    Point,
    PointList,
    Scalar,
    Selection,
)
from cadforge.cad.validity import mass_properties, topology_counts
from cadforge.cad.vocabulary import OPERATIONS
from cadforge.errors import CadforgeError
from cadforge.templates import get_template

FACTS_VERSION = 1

# token | noun | construction step (continuation lines are indented; fields come from _fields)
_VOCABULARY = """
OP_BOX | rectangular block | Create a {length_n} x {width_n} x {height} rectangular block{at}
OP_PLATE | plate | Create a {length_n} x {width} plate, {thickness} thick{at}
OP_CYLINDER | cylinder | Create a cylinder of radius {radius} and height {height}{along}{at}
OP_CONE | cone | Create a cone of bottom radius {bottom_radius}, top radius {top_radius} and height {height}{along}{at}
OP_SPHERE | sphere | Create a sphere of radius {radius}{at}
OP_TORUS | torus | Create a torus of major radius {major_radius} and minor radius {minor_radius}{at}
OP_WEDGE | wedge | Create a wedge {length} long, {width} wide and {height} high with a {top_length} top face{at}
OP_TUBE | tube | Create a tube of outer radius {outer_radius}, inner radius {inner_radius}, height {height}{along}{at}
OP_PRISM | polygonal prism | Create a {sides}-sided prism {diameter} across corners and {height} long{along}{at}
OP_WORKPLANE | offset workplane | Set up a workplane on the {plane} plane{off_txt}
OP_SKETCH_ON_FACE | face workplane | Set up a workplane on {face}{off_txt}
OP_SKETCH_RECT | rectangle sketch | Sketch a {width_n} x {height} rectangle{on_plane}
OP_SKETCH_ROUNDED_RECT | rounded rectangle sketch | Sketch a {width_n} x {height} rectangle{corner_txt}{on_plane}
OP_SKETCH_CIRCLE | circle sketch | Sketch a circle of radius {radius}{on_plane}
OP_SKETCH_ANNULUS | ring sketch | Sketch a ring of outer radius {outer_radius} and inner radius {inner_radius}{on_plane}
OP_SKETCH_POLYGON | polygon sketch | Sketch a {sides}-sided regular polygon {diameter} across corners{on_plane}
OP_SKETCH_SLOT | slot sketch | Sketch a slot {length} between end centres and {width} wide{on_plane}
OP_SKETCH_POLYLINE | polyline sketch | Sketch a closed polyline profile through {points_count} points on {plane}
OP_SKETCH_ARC_PROFILE | arch sketch | Sketch an arch {width} wide with {height} sides and a {arc_height} rise{on_plane}
OP_SKETCH_SPLINE | spline sketch | Sketch a closed spline profile through {points_count} points on {plane}
OP_PATH_POLYLINE | polyline path | Draw an open polyline path through {points_count} points on {plane}
OP_PATH_BEND | bent path | Draw a path with legs of {length_a} and {length_b} and a {bend_radius} bend on {plane}
OP_PATH_ARC | arc path | Draw an arc path of radius {radius} spanning {angle} on {plane}
OP_EXTRUDE | extrusion | Extrude {sketch} by {distance}{dir_txt}{taper_txt}
OP_REVOLVE | revolved body | Revolve {sketch} by {angle} about the {axis} axis
OP_LOFT | loft | Loft a {ruled_txt}solid through {sections_count} sections: {sections}
OP_SWEEP | sweep | Sweep {sketch} along {path}
OP_SWEEP_TUBE | swept tube | Sweep a {tube_kind} of radius {radius}{inner_txt} along {path}
OP_JOIN | union | Join {tool} to {target}
OP_CUT | boolean cut | Cut {tool} from {target}
OP_INTERSECT | intersection | Intersect {target} with {tool}, keeping the common volume
OP_TRANSLATE | translation | Move {target} by {offset}
OP_ROTATE | rotation | Rotate {target} by {angle} about the {axis} axis
OP_LINEAR_PATTERN | linear pattern | {mode_verb} {count} copies of {tool} spaced {spacing} along {direction}{onto}
OP_CIRCULAR_PATTERN | circular pattern | {mode_verb} {count} copies of {tool} over {angle} about {axis}{onto}
OP_MIRROR | mirror | Mirror {target} across the {plane} plane and join the copy
OP_SPLIT | split | Split {target} at the {plane} plane{off_txt}, keeping the {keep} side
OP_HOLE | hole | Drill a {diameter} {label_words}{in_face}
OP_COUNTERBORE | counterbored hole | Drill a {diameter} hole, counterbored {cbore_diameter} by {cbore_depth},{in_face}
OP_COUNTERSINK | countersunk hole | Drill a {diameter} hole with a {csk_diameter} countersink of {csk_angle},{in_face}
OP_THREADED_HOLE | threaded hole | Tap a {diameter} threaded hole of {pitch} pitch{in_face}
OP_HOLE_PATTERN | hole row | Drill a row of {count} holes of diameter {diameter} spaced {spacing}{ang_txt}{in_face}
OP_HOLE_GRID | hole grid | Drill {columns} x {rows} holes of {diameter} at {column_spacing} by {row_spacing}{in_face}
OP_BOLT_CIRCLE | bolt circle | Drill a {count}-hole bolt circle of {diameter} holes, radius {radius}{start_txt}{in_face}
OP_POCKET | pocket | Sink a {length_n} x {width} pocket {depth} deep{corner_txt} into {face}{at}{ang_txt}
OP_BOSS | boss | Add a {label_words} of diameter {diameter} and height {height} on {face}{at}
OP_SLOT_CUT | slot | Cut a slot {length} between end centres and {width} wide {depth_txt} into {face}{at}{ang_txt}
OP_FACE_EXTRUDE_ADD | face extrusion | Extrude {sketch} by {distance} onto {target} as a {label_words}
OP_FACE_EXTRUDE_CUT | face cut | Cut {sketch} into {target} {depth_txt} as a {label_words}
OP_PROFILE_CUT | profile cut | Cut {sketch} through {target} as a {label_words}
OP_RIB | rib | Add a {thickness} thick {label_words} from {sketch} to {target}
OP_GROOVE | groove | Cut a {label_words} into {target} by revolving {sketch} by {angle} about the {axis} axis
OP_FILLET | fillet | Round {edges} with a {radius} fillet
OP_CHAMFER | chamfer | Chamfer {edges} by {distance}
OP_SHELL | shell | Shell {target} to a {thickness} wall, opening {faces}
"""
_ROWS = [row.split(" | ") for row in _VOCABULARY.replace("\n    ", " ").strip().splitlines()]
OP_PHRASES = {token: noun for token, noun, _ in _ROWS}
"""Human-readable noun of every ``OP_*`` token."""
STEP_TEMPLATES = {token: step for token, _, step in _ROWS}
"""Imperative construction-step sentence of every ``OP_*`` token (``str.format`` fields)."""
HOLE_OPS = ("OP_HOLE", "OP_COUNTERBORE", "OP_COUNTERSINK", "OP_THREADED_HOLE", "OP_HOLE_PATTERN", "OP_HOLE_GRID",
            "OP_BOLT_CIRCLE")
PATTERN_OPS = ("OP_LINEAR_PATTERN", "OP_CIRCULAR_PATTERN", "OP_HOLE_PATTERN", "OP_HOLE_GRID", "OP_BOLT_CIRCLE",
               "OP_MIRROR")
PURPOSES = {"plate": "a flat part that mounts or covers other components", "stock": "raw material for machining",
            "flange": "a part that joins pipes, shafts or housings with bolts",
            "spacer": "a part that keeps two components apart", "bracket": "a part that supports other components",
            "enclosure": "a housing that surrounds and protects components"}
_SELECTOR_WORDS = {"edges": {"|Z": "vertical edges", "|X": "edges along X", "|Y": "edges along Y", ">Z": "top edges",
                             "<Z": "bottom edges", ">X": "right edges", "<X": "left edges", ">Y": "back edges",
                             "<Y": "front edges", "#Z": "horizontal edges", "%CIRCLE": "circular edges"},
                   "faces": {">Z": "top face", "<Z": "bottom face", ">X": "right face", "<X": "left face",
                             ">Y": "back face", "<Y": "front face", "%PLANE": "planar faces"}}
_NAMEISH = re.compile(r"[A-Za-z_]+")
_WORDS = ("zero", "one", "two", "three", "four", "five", "six", "seven", "eight", "nine", "ten", "eleven", "twelve")
_NUM_RE = re.compile(r"(?<![A-Za-z0-9_.\-])(?:(?<=[\s(,\[])-|^-)?[0-9]+(?:\.[0-9]+)?(?![A-Za-z0-9_])"
                     r"|\b(?:" + "|".join(_WORDS) + r")\b", re.IGNORECASE)


def fmt_mm(x: float) -> str:
    """A length or angle at 0.1 resolution without trailing zeros: ``12``, ``12.5``, ``-3``."""
    return "0" if (text := f"{float(x):.1f}".rstrip("0").rstrip(".")) == "-0" else text


def sig(x: float, digits: int = 3) -> float | int:
    """``x`` rounded to ``digits`` significant digits, an int when whole (so ``str()`` prints ``123000``)."""
    value = float(f"{float(x):.{digits}g}")
    return int(value) if value.is_integer() and abs(value) < 1e15 else value


def text_numbers(text: str) -> list[float]:
    """Numbers written in a text, in order: decimals (``-`` after a space, ``(``, ``,`` or ``[``) and the words
    zero..twelve. Digits glued to letters, digits, ``.``, ``-`` or ``_`` (ids like ``boss_1``) are not numbers."""
    found = [m.group(0) for m in _NUM_RE.finditer(text)]
    return [float(_WORDS.index(w.lower())) if w.lower() in _WORDS else float(w) for w in found]


def _leaves(data: Any) -> Iterator[float]:
    if isinstance(data, (dict, list, tuple)):
        for value in data.values() if isinstance(data, dict) else data:
            yield from _leaves(value)
    elif isinstance(data, (int, float)) and not isinstance(data, bool):
        yield data


def allowed_numbers(facts: dict[str, Any]) -> set[float]:
    """Every number a text may contain: each numeric fact as is, at 0.1 resolution and to 3 digits."""
    return {float(v) for x in _leaves(facts) for v in (x, fmt_mm(x), sig(x))}


def _value(data: Any, values: dict[str, Any] | None = None, digits: int | None = 6) -> Any:
    if isinstance(data, dict):
        known = values or {}
        data = known[data["param"]] if "param" in data else parse_expression(data["expr"]).evaluate(known.__getitem__)
    return data if digits is None or data is None or isinstance(data, int) else round(float(data), digits) + 0.0


def _feature_facts(step: int, node: dict[str, Any], semantic: dict[str, Any], values: dict[str, Any]) -> dict[str, Any]:
    spec = OPERATIONS[node["op"]]
    dims, options, points, refs = [], {}, {}, {}
    for arg in spec.args:
        data, kind = node["args"].get(arg.name, None if arg.required else arg.default), arg.kind
        if isinstance(kind, (Length, Scalar, Count)):
            ref = data if isinstance(data, dict) else {}
            unit = "deg" if isinstance(kind, Scalar) else "count" if isinstance(kind, Count) else "length"
            dims.append({"arg": arg.name, "value": _value(data, values), "unit": unit, "param": ref.get("param"),
                         "expr": ref.get("expr"), "semantic_type": None if ref.get("param") is None else semantic.get(ref["param"])})
        elif isinstance(kind, (Choice, Flag)):
            options[arg.name] = data
        elif isinstance(kind, (Point, PointList)):
            points[arg.name] = [[_value(v, values) for v in p] if isinstance(p, list) else _value(p, values)
                                for p in data]
        elif isinstance(kind, (FeatureRef, FeatureList, PlaneRef, Selection)):
            refs[arg.name] = data
        if isinstance(kind, (PointList, FeatureList)):  # "through 3 points", "through 2 sections"
            dims.append({"arg": arg.name + "_count", "value": len(data), "unit": "count", "param": None, "expr": None,
                         "semantic_type": None})
    value = {d["arg"]: d["value"] for d in dims}
    holes = {"OP_HOLE_PATTERN": value.get("count"), "OP_BOLT_CIRCLE": value.get("count"),
             "OP_HOLE_GRID": (value.get("rows") or 0) * (value.get("columns") or 0)}.get(node["op"], 1)
    return {"step": step, "id": node["id"], "op": node["op"], "phrase": OP_PHRASES[node["op"]], "label": node["label"],
            "role": node["role"],
            "name": (node["id"] if _NAMEISH.fullmatch(node["id"]) else node["label"]).replace("_", " "),
            "returns": spec.returns, "deps": list(node["deps"]), "dims": dims, "options": options, "points": points,
            "refs": refs, "holes": holes if node["op"] in HOLE_OPS else 0}


def record_facts(tree: dict[str, Any], shape: Any, *, level: int, template: str, mass: dict[str, Any] | None = None) -> dict[str, Any]:
    """JSON-ready facts of a validated record (a feature tree and its built solid).

    Args:
        tree: the part's feature tree (``part.to_tree()``).
        shape: the built solid (``part.build()``).
        level: the template's complexity level.
        template: the template family name.
        mass: the solid's ``volume`` and ``area`` when the caller has them already
            (:func:`cadforge.cad.validity.check_solid` computes both); computed here otherwise.

    Returns:
        A dict in a fixed key order: identity; bbox (0.1 mm) and its sides sorted as length/width/height; volume and
        area (3 significant digits, and raw); topology, feature, per-OP, hole, pattern, fillet and chamfer counts;
        the parameters; one entry per feature with its evaluated dimensions.
    """
    try:
        desc = get_template(template).description
    except CadforgeError:
        desc = ""
    values: dict[str, float] = {}
    for p in tree["parameters"]:
        values[p["name"]] = _value({"expr": p["expr"]} if p.get("expr") else p["value"], values, None)
    semantic = {p["name"]: p["semantic_type"] for p in tree["parameters"]}
    features = [_feature_facts(i + 1, n, semantic, values) for i, n in enumerate(tree["features"])]
    bb = shape.BoundingBox()
    mass = mass if mass is not None else mass_properties(shape)
    box = {"x": float(fmt_mm(bb.xlen)), "y": float(fmt_mm(bb.ylen)), "z": float(fmt_mm(bb.zlen))}
    size = sorted(box.values(), reverse=True)
    ops = dict(Counter(f["op"] for f in features))  # first-use order
    diameters = {float(fmt_mm(d["value"])) for f in features if f["op"] in HOLE_OPS for d in f["dims"]
                 if d["arg"] == "diameter"}
    return {
        "facts_version": FACTS_VERSION, "name": tree["part"]["name"], "category": tree["part"]["category"],
        "template": template, "template_description": "" if text_numbers(desc) or re.search(r"[0-9]", desc) else desc, "level": level,
        "units": tree["part"]["units"], "seed": tree["part"]["seed"], "bbox": box,
        "bbox_min": [float(fmt_mm(v)) for v in (bb.xmin, bb.ymin, bb.zmin)],
        "bbox_max": [float(fmt_mm(v)) for v in (bb.xmax, bb.ymax, bb.zmax)],
        "size": {"length": size[0], "width": size[1], "height": size[2]},
        "volume": sig(mass["volume"]), "volume_raw": _value(mass["volume"]),
        "surface_area": sig(mass["area"]), "surface_area_raw": _value(mass["area"]),
        **topology_counts(shape), "solids": len(shape.Solids()),
        "feature_count": len(features), "parameter_count": len(tree["parameters"]), "op_counts": ops,
        "hole_count": sum(f["holes"] for f in features), "hole_feature_count": sum(ops.get(o, 0) for o in HOLE_OPS),
        "hole_diameters": sorted(diameters), "pattern_count": sum(ops.get(o, 0) for o in PATTERN_OPS),
        "fillet_count": ops.get("OP_FILLET", 0), "chamfer_count": ops.get("OP_CHAMFER", 0),
        "parameters": [{"name": p["name"], "value": _value(values[p["name"]]), "semantic_type": p["semantic_type"],
                        "derived": bool(p.get("expr")), "expr": p.get("expr")} for p in tree["parameters"]],
        "features": features,
    }


def _count(n: int, words: bool) -> str:
    return ("no" if n == 0 else _WORDS[n]) if words and 0 <= n < len(_WORDS) else str(n)


def _plural(n: int, noun: str, words: bool = False) -> str:
    many = "vertices" if noun == "vertex" else noun + ("es" if noun.endswith(("s", "sh")) else "s")
    return f"{_count(n, words)} {noun if n == 1 else many}"


def _a(text: str) -> str:
    head = text.split(" ")[0]
    an = head[:1] in "aeioAEIO8" or head.split(".")[0] in ("11", "18") or head in tuple("FHLMNRSX")
    return ("an " if an else "a ") + text


def _join(items: list[str]) -> str:
    return items[0] if len(items) == 1 else ", ".join(items[:-1]) + " and " + items[-1]


class _Namer:
    """Readable references to features as seen from one step (the running solid is "the body")."""

    def __init__(self, facts: dict[str, Any]):
        self.features = facts["features"]
        self.by_id = {f["id"]: f for f in self.features}
        self.tools = {f["refs"]["tool"]["ref"] for f in self.features if "tool" in f["refs"]}

    def ref(self, ref_id: str, step: int) -> str:
        f = self.by_id[ref_id]
        body = next((g for g in reversed(self.features[:step - 1])
                     if g["returns"] == "solid" and g["id"] not in self.tools), None)
        if body is not None and f is body and "target" in f["refs"]:
            return "the body"
        return f"the {f['name']}" if _NAMEISH.fullmatch(f["id"]) else f"the {f['name']} from step {f['step']}"

    def selection(self, data: dict[str, Any], step: int) -> str:
        entity = "edges" if "edges" in data else "faces"
        return f"the {_SELECTOR_WORDS[entity].get(data[entity], f'selected {entity}')} of {self.ref(data['ref'], step)}"


def _fields(f: dict[str, Any], namer: _Namer, units: str) -> dict[str, Any]:
    raw, opt, step = {d["arg"]: d["value"] for d in f["dims"]}, f["options"], f["step"]
    fields: dict[str, Any] = {"label_words": f["label"].replace("_", " "), "at": ""}
    for d in f["dims"]:
        v = d["value"]
        fields[d["arg"] + "_n"] = "none" if v is None else str(v) if d["unit"] == "count" else fmt_mm(v)
        fields[d["arg"]] = fields[d["arg"] + "_n"] + {"deg": "°", "length": f" {units}"}.get(d["unit"], "")
    fields.update({k: str(v) for k, v in opt.items()})
    for name, data in f["refs"].items():
        if isinstance(data, list):
            fields[name] = _join([namer.ref(d["ref"], step) for d in data])
        elif isinstance(data, str):
            fields[name] = f"the {data} plane"
        else:
            fields[name] = namer.selection(data, step) if len(data) == 2 else namer.ref(data["ref"], step)
    for name, pts in f["points"].items():
        text = "" if name == "points" else "(" + ", ".join(fmt_mm(v) for v in pts) + f") {units}"
        if name == "offset" or (name != "points" and any(fmt_mm(v) != "0" for v in pts)):
            fields["offset" if name == "offset" else "at"] = text if name == "offset" else " at " + text
    if "depth" in raw:
        fields["depth_txt"] = "through all" if raw["depth"] is None else f"{fields['depth']} deep"
        fields["in_face"] = f" {fields['depth_txt']} in {fields.get('face')}{fields['at']}"
    fields["along"] = f" along the {opt['axis']} axis" if "axis" in opt else ""
    for key, arg, text in (("off_txt", "offset", " offset by {}"), ("ang_txt", "angle", " at an angle of {}"),
                           ("taper_txt", "taper", " with a {} draft"), ("start_txt", "start_angle", " starting at {}"),
                           ("corner_txt", "corner_radius", " with {} corner radii"),
                           ("inner_txt", "inner_radius", " with a bore of radius {}")):
        fields[key] = text.format(fields[arg]) if raw.get(arg) else ""
    fields["on_plane"] = f" on {fields.get('plane')}{fields['at']}{fields['ang_txt']}"
    fields["dir_txt"] = {"reverse": " in the reverse direction", "both": " symmetrically"}.get(opt.get("direction"), "")
    fields["ruled_txt"] = "ruled " if opt.get("ruled") else ""
    fields["tube_kind"] = "solid rod" if "inner_radius" in raw and raw["inner_radius"] is None else "tube"
    verb, prep = ("Cut", "from") if opt.get("mode") == "cut" else ("Join", "to")
    fields["mode_verb"], fields["onto"] = verb, f" {prep} {fields.get('target')}"
    return fields


def construction_step(f: dict[str, Any], facts: dict[str, Any], numbered: bool = True) -> str:
    """A feature fact's construction step, ``"2. Round the vertical edges of the plate ..."`` (unnumbered: a clause)."""
    text = STEP_TEMPLATES[f["op"]].format_map(_fields(f, _Namer(facts), facts["units"]))
    return f"{f['step']}. {text}." if numbered else text[:1].lower() + text[1:]


def _feature_np(f: dict[str, Any], facts: dict[str, Any], tools: set[str], words: bool) -> tuple[str, str] | None:
    """(singular phrase, plural core) of a visible feature for captions; None for construction-only steps."""
    if f["id"] in tools or f["role"] == "construction" or f["returns"] != "solid" or "target" not in f["refs"]:
        return None
    op, label, opt = f["op"], f["label"].replace("_", " "), f["options"]
    v = {d["arg"]: d["value"] for d in f["dims"]}
    mm = {k: f"{fmt_mm(x)} {facts['units']}" for k, x in v.items() if x is not None}
    tool = next((g["name"] for g in facts["features"] if g["id"] == f["refs"].get("tool", {}).get("ref")), "")
    nouns = {"OP_COUNTERBORE": "counterbored hole", "OP_COUNTERSINK": "countersunk hole",
             "OP_THREADED_HOLE": "tapped hole", "OP_POCKET": "pocket", "OP_SLOT_CUT": "slot"}
    if op in ("OP_HOLE", "OP_COUNTERBORE", "OP_COUNTERSINK", "OP_THREADED_HOLE", "OP_BOSS", "OP_RIB"):
        size, noun = mm["thickness" if op == "OP_RIB" else "diameter"], nouns.get(op, label)
        return _a(f"{size} {noun}"), f"{noun}{'es' if noun.endswith('s') else 's'} of {size}"
    if op in ("OP_POCKET", "OP_SLOT_CUT"):
        size = f"{fmt_mm(v['length'])} x {mm['width']}"
        return _a(f"{size} {nouns[op]}"), f"{nouns[op]}s of {size}"
    if op in ("OP_HOLE_PATTERN", "OP_HOLE_GRID", "OP_BOLT_CIRCLE"):
        n, d = f["holes"], mm["diameter"]
        holes = f"{_count(n, True)} {d} {'hole' if n == 1 else 'holes'}" if words else f"{_plural(n, 'hole')} of {d}"
        kind = ("row" if op == "OP_HOLE_PATTERN" else f"{mm['radius']} radius bolt circle" if op == "OP_BOLT_CIRCLE"
                else f"{v['columns']} x {v['rows']} grid")
        return f"{_a(kind)} of {holes}", f"{kind}s of {holes}"
    simple = {"OP_FILLET": f"{mm.get('radius')} {'rounded corners' if f['label'] == 'corner_round' else 'fillets'}",
              "OP_CHAMFER": f"{mm.get('distance')} chamfers", "OP_SHELL": f"a {mm.get('thickness')} shell wall",
              "OP_JOIN": _a(f"added {tool}"), "OP_CUT": _a(f"{tool} cutout"),
              "OP_MIRROR": f"mirror symmetry about the {opt.get('plane')} plane"}
    if op in ("OP_LINEAR_PATTERN", "OP_CIRCULAR_PATTERN"):
        how = "in a row" if op == "OP_LINEAR_PATTERN" else f"around the {opt['axis']} axis"
        kind = "cut" if opt.get("mode") == "cut" else "added"
        simple[op] = f"{_count(v['count'], words)} {kind} copies of the {tool} {how}"
    text = simple.get(op) or _a(label)
    return text, f"sets of {text}"


def feature_phrases(facts: dict[str, Any], words: bool = True) -> list[str]:
    """Caption noun phrases of the part's visible features, identical ones merged with a count."""
    tools, found = _Namer(facts).tools, dict[str, list[Any]]()
    for np in filter(None, (_feature_np(f, facts, tools, words) for f in facts["features"])):
        found.setdefault(np[0], [np[1], 0])[1] += 1
    return [text if n == 1 else f"{_count(n, words)} {plural}" for text, (plural, n) in found.items()]


def _size(facts: dict[str, Any]) -> str:
    s = facts["size"]
    return f"{fmt_mm(s['length'])} x {fmt_mm(s['width'])} x {fmt_mm(s['height'])} {facts['units']}"


def _noun(facts: dict[str, Any], pick: int = 0) -> str:
    words, options = facts["template"].replace("_", " "), [facts["category"]]
    if re.fullmatch(r"[A-Za-z ]+", words):
        options.insert(0, " ".join(w.upper() if len(w) == 1 else w for w in words.split(" ")))
    return str(options[pick % len(options)])


def deterministic_descriptions(facts: dict[str, Any], tree: dict[str, Any]) -> dict[str, Any]:
    """The ``text/descriptions.json`` content of a sample, rendered only from its facts.

    Args:
        facts: the output of :func:`record_facts`.
        tree: the feature tree the facts were taken from (its feature ids are checked against them).

    Returns:
        ``caption``, ``short_caption``, ``summary``, ``description``, ``deterministic_caption``,
        ``construction_steps`` (one per feature, in tree order) and ``facts``, in this order.
    """
    if [f["id"] for f in facts["features"]] != [n["id"] for n in tree["features"]]:
        raise ValueError("the facts do not belong to this feature tree")
    features, u, size, noun, b = facts["features"], facts["units"], _size(facts), _noun(facts), facts["bbox"]
    steps, nps, namer = [construction_step(f, facts) for f in features], feature_phrases(facts), _Namer(facts)
    base = next((f for f in features if f["returns"] == "solid" and "target" not in f["refs"]
                 and f["id"] not in namer.tools), None)
    caption = "A" + _a(f"{size} {noun}")[1:] + (f" built on {_a(base['phrase'])}" if base else "")
    caption += f", with {_join(nps)}." if nps else "."
    shown = list(dict.fromkeys(namer.by_id[f["refs"]["tool"]["ref"]]["phrase"] if "tool" in f["refs"] else f["phrase"]
                               for f in features if _feature_np(f, facts, namer.tools, True)))[:3]
    short = noun[:1].upper() + noun[1:] + (f" with {_join(shown)}" if shown else "")
    summary = (f"{caption} It is built from {_plural(facts['feature_count'], 'feature', True)} and carries "
               f"{_plural(facts['hole_count'], 'hole', True)}. The solid has {_plural(facts['faces'], 'face')} and a "
               f"volume of about {sig(facts['volume'])} {u}³.")
    about = facts["template_description"].rstrip(".")
    intro = (f"This {facts['category']} part comes from the {facts['template']} template at level {facts['level']}"
             + (f" ({about[:1].lower()}{about[1:]})" if about else "")
             + (f"; {_a(facts['category'])} is {PURPOSES[facts['category']]}." if facts["category"] in PURPOSES
                else "."))
    body = []
    for f in features:
        named = f" '{f['id']}'" if _NAMEISH.fullmatch(f["id"]) and f["name"] != f["phrase"] else ""
        body.append(f"Step {f['step']} ({f['phrase']}{named}): {construction_step(f, facts, numbered=False)}.")
    holes = [f"{f['holes']} from the {f['phrase']} of step {f['step']}" for f in features if f["holes"]]
    params = [f"{p['name'] if re.search('[0-9]', p['name']) else p['name'].replace('_', ' ')} {fmt_mm(p['value'])}"
              + ("°" if p["semantic_type"] == "angle" else f" {u}")
              + f" ({p['semantic_type']}{', derived' if p['derived'] else ''})" for p in facts["parameters"]]
    description = " ".join([
        intro, f"Its overall size is {size} (length x width x height).",
        f"The construction history has {_plural(facts['feature_count'], 'feature')} using "
        f"{_plural(len(facts['op_counts']), 'operation type')}.", *body,
        f"It carries {_plural(facts['hole_count'], 'hole')} in total" + (f": {_join(holes)}." if holes else "."),
        f"It has {_plural(facts['pattern_count'], 'pattern feature')}, {_plural(facts['fillet_count'], 'fillet')} "
        f"and {_plural(facts['chamfer_count'], 'chamfer')}.",
        *([f"It is driven by {_plural(len(params), 'parameter')}: {'; '.join(params)}."] if params else []),
        f"The validated B-Rep solid has {_plural(facts['faces'], 'face')}, {_plural(facts['edges'], 'edge')} and "
        f"{_plural(facts['vertices'], 'vertex')}, a volume of about {sig(facts['volume'])} {u}³ and a surface "
        f"area of about {sig(facts['surface_area'])} {u}²; its bounding box measures {fmt_mm(b['x'])} {u} in X, "
        f"{fmt_mm(b['y'])} {u} in Y and {fmt_mm(b['z'])} {u} in Z."])
    det = " | ".join([facts["category"], facts["template"], f"level {facts['level']}",
                      _plural(facts["feature_count"], "feature"), size, _plural(facts["hole_count"], "hole"),
                      _plural(facts["pattern_count"], "pattern"), _plural(facts["fillet_count"], "fillet"),
                      _plural(facts["chamfer_count"], "chamfer"), _plural(facts["faces"], "face")])
    return {"caption": caption, "short_caption": short, "summary": summary, "description": description,
            "deterministic_caption": det, "construction_steps": steps, "facts": facts}


# paraphrases --------------------------------------------------------------------------------
_PROMPTS = ("Model {a_size_noun}{with_txt}.", "Create {a_noun} about {l} long, {w} wide and {h} tall{feat_txt}.",
            "I need a CAD model of {a_noun}{colon_txt}, overall {size}.", "Design {a_noun} ({size}){that_txt}.",
            "Build a parametric {noun}{with_txt}; keep the envelope at {size}.",
            "Can you make {a_noun} measuring {size}{with_txt}?", "Generate {a_noun} part: {steps_txt}.")
_CAPTIONS = ("{a_size_noun}{with_txt}.", "{noun} of {size}{with_txt}.", "parametric {noun}, {size}{with_txt}.")
_INTROS = ("This is {a_noun} of {size}.", "The part is {a_noun} measuring {size}.",
           "Here, {a_noun} with an overall size of {size} is modeled.")
_SEQUENCE = ("To build it, {steps_txt}.", "The model is made as follows: {steps_txt}.", "Construction: {steps_txt}.")


def template_paraphrases(facts: dict[str, Any], tree: dict[str, Any], seed: int) -> dict[str, Any]:
    """One ``llm_descriptions.jsonl`` row made without an LLM, deterministic for (facts, tree, seed).

    Args:
        facts: the output of :func:`record_facts`.
        tree: the feature tree the facts were taken from.
        seed: picks among the phrasings through ``random.Random(seed)``.

    Returns:
        ``{"caption", "description", "prompts" (3 distinct), "source": "template", "prompt_template_version": None}``.
    """
    if [f["id"] for f in facts["features"]] != [n["id"] for n in tree["features"]]:
        raise ValueError("the facts do not belong to this feature tree")
    rng = random.Random(seed)
    words = rng.random() < 0.5
    nps, u, s = feature_phrases(facts, words=words), facts["units"], facts["size"]
    noun, size, listed = _noun(facts, rng.randrange(2)), _size(facts), _join(nps) if nps else ""
    steps = [construction_step(f, facts, numbered=False) for f in facts["features"]]
    seq = [("then " if 0 < i < len(steps) - 1 else "finally " if i else "first " if len(steps) > 1 else "") + t
           for i, t in enumerate(steps)]
    f = {"noun": noun, "a_noun": _a(noun), "size": size, "a_size_noun": _a(f"{size} {noun}"),
         "l": f"{fmt_mm(s['length'])} {u}", "w": f"{fmt_mm(s['width'])} {u}", "h": f"{fmt_mm(s['height'])} {u}",
         "with_txt": f" with {listed}" if nps else "",
         "feat_txt": f", featuring {listed}" if nps else "", "colon_txt": f": {listed}" if nps else "",
         "that_txt": f" that has {listed}" if nps else "", "steps_txt": "; ".join(seq)}
    prompts = [p.format_map(f) for p in rng.sample(_PROMPTS, 3)]
    caption = rng.choice(_CAPTIONS).format_map(f)
    caption = caption[:1].upper() + caption[1:]
    n_holes, n_feat = _plural(facts["hole_count"], "hole", words), facts["feature_count"]
    counts = rng.choice([f"It has {n_holes} and {_plural(n_feat, 'modeling step', words)}.",
                         f"Its history holds {_plural(n_feat, 'feature', words)}, giving {n_holes} in the solid."])
    brep = (f"The B-Rep has {_plural(facts['faces'], 'face')} and {_plural(facts['edges'], 'edge')}, enclosing about "
            f"{sig(facts['volume'])} {u}³.")
    description = " ".join([rng.choice(_INTROS).format_map(f), rng.choice(_SEQUENCE).format_map(f), counts, brep])
    return {"caption": caption, "description": description, "prompts": prompts, "source": "template",
            "prompt_template_version": None}


# files --------------------------------------------------------------------------------------
def write_text_files(sample_dir: str | os.PathLike[str], descriptions: dict[str, Any], llm_rows: list[dict[str, Any]], *,
                     fsync: bool = True) -> list[Path]:
    """Write ``text/descriptions.json`` and ``text/llm_descriptions.jsonl`` in a sample folder, each atomically.

    Args:
        sample_dir: the sample folder (``text/`` is created in it).
        descriptions: the output of :func:`deterministic_descriptions`.
        llm_rows: rows such as :func:`template_paraphrases` returns, written one JSON object per line.
        fsync: make each write durable (:func:`cadforge.fsio.write_text`); the release pipeline passes
            False, as it fsyncs the whole staging folder before committing it.

    Returns:
        The two paths written, descriptions first.
    """
    from cadforge.fsio import write_text

    folder = Path(sample_dir) / "text"
    desc_path, rows_path = folder / "descriptions.json", folder / "llm_descriptions.jsonl"
    write_text(desc_path, json.dumps(descriptions, indent=2, ensure_ascii=False) + "\n", fsync=fsync)
    write_text(rows_path, "".join(json.dumps(row, ensure_ascii=False, sort_keys=False) + "\n" for row in llm_rows),
               fsync=fsync)
    return [desc_path, rows_path]

