"""The facts of a validated record, the only source of every number the sample's text writes.

:func:`record_facts` reads a feature tree (schema 2.0: ``part.sample_id``, parameters with their
``expression``, features with ``method``, ``name``, ``semantic_type``, CamelCase ``label``) and the
built solid, and returns JSON-ready facts: identity, size, mass and topology, counts, the evaluated
parameters and one entry per feature with its evaluated dimensions. Every number a text writes is
a fact printed by :func:`fmt_mm` (0.1 resolution), :func:`sig` (3 digits) or as a count:
``text_numbers(text) ⊆ allowed_numbers(facts)``.

Readings of the tree that the contract leaves open (recorded here, kept stable):

* a feature's readable ``display`` name is its ``name`` when the call gave one (not the default,
  its id) and the name is a plain word sequence (letters, ``_``, ``-``, spaces; digits only glued to
  a word, as in ``boss_1``; no ``M6``/``R5`` and no generator word); otherwise the words of its
  ``semantic_type``;
* the unit of a ``SCALAR`` argument is degrees when its name says angle (``angle``, ``csk_angle``,
  ``start_angle``) or ``taper``, none otherwise; a parameter takes the unit of the arguments that
  reference it (``mm`` when none does);
* the generator's words (``template``, ``level``) are not written into the facts: the family is
  ``family`` and the complexity ``complexity``.
"""

from __future__ import annotations

import re
from collections import Counter
from collections.abc import Callable, Iterator
from typing import TYPE_CHECKING, Any

from cadforge.cad.expressions import parse_expression
from cadforge.cad.registry import (
    Choice,
    Count,
    Depth,
    FeatureList,
    FeatureRef,
    Flag,
    IntList,
    Length,
    PlaneRef,
    Point,
    PointList,
    Scalar,
    Selection,
)
from cadforge.cad.validity import mass_properties, topology_counts
from cadforge.cad.vocabulary import BY_METHOD
from cadforge.errors import CadforgeError, FormatError
from cadforge.text.phrases import CHAMFER_OPS, FILLET_OPS, HOLE_OPS, PATTERN_OPS, phrase, phrase_key

if TYPE_CHECKING:
    from cadforge.geometry.face_geometry import SolidGeometry

FACTS_VERSION = 2

GENERATOR_WORDS = re.compile(r"\b(?:templates?|levels?)\b", re.IGNORECASE)
"""Words of the generator that no text of a sample may contain, nor the facts it carries (issue 14)."""
GENERATOR_TEXT = re.compile(r"\b(?:templates?|levels?|famil(?:y|ies)|generators?|generated|seeds?|L[1-4]|cf_[0-9]+)\b",
                            re.IGNORECASE)
"""The same and more for the prose (captions, descriptions, steps, prompts): the template, level, seed and sample id
are fields of the record (its facts name them ``family``, ``complexity``, ``seed``, ``sample_id``), never words."""
_WORDS = ("zero", "one", "two", "three", "four", "five", "six", "seven", "eight", "nine", "ten", "eleven", "twelve")
_NUM_RE = re.compile(r"(?<![A-Za-z0-9_.\-])(?:(?<=[\s(,\[])-|^-)?[0-9]+(?:\.[0-9]+)?(?![A-Za-z0-9_])"
                     r"|\b(?:" + "|".join(_WORDS) + r")\b", re.IGNORECASE)
_PLAIN_NAME = re.compile(r"[A-Za-z][A-Za-z0-9_\- ]*")
_MR_TOKEN = re.compile(r"(?<![A-Za-z0-9_])[MR][0-9]")
_ANGLE_ARG = re.compile(r"angle|taper")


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


def words(snake: str) -> str:
    """A snake word as text (``corner_holes`` -> ``corner holes``); kept as is when spaces would free a digit."""
    spaced = snake.replace("_", " ")
    return snake if text_numbers(spaced) or _MR_TOKEN.search(spaced) else spaced


def display_name(node: dict[str, Any]) -> str:
    """The readable name of a feature node (see the module docstring)."""
    name = str(node.get("name") or "")
    plain = (name != node["id"] and _PLAIN_NAME.fullmatch(name) is not None and not GENERATOR_TEXT.search(
        name.replace("_", " ")) and not _MR_TOKEN.search(name))
    text = words(name) if plain else ""
    if not text or text_numbers(text):
        text = words(node["semantic_type"])
    return text


def parameter_values(parameters: list[dict[str, Any]]) -> dict[str, Any]:
    """Current value of every parameter: declared values as they are, derived ones from their ``expression``
    (an expression that names an undeclared parameter keeps its written value, as the runtime does).

    Raises:
        FormatError: an expression depends on itself.
    """
    by_name = {p["name"]: p for p in parameters}
    values: dict[str, Any] = {}

    def lookup(name: str, stack: tuple[str, ...]) -> float:
        if name in values:
            return float(values[name])
        if name not in by_name or name in stack:
            why = "is not declared" if name not in by_name else "depends on itself"
            raise FormatError(f"parameter {stack[-1] if stack else name!r}: {name!r} {why}")
        p = by_name[name]
        expr = parse_expression(p["expression"]) if p.get("expression") else None
        if expr is not None and all(n in by_name for n in expr.names()):
            values[name] = expr.evaluate(lambda n: lookup(n, (*stack, name)))
        else:  # independent, or (a real program) an expression naming an undeclared parameter: its value as written
            values[name] = p["value"]
        return float(values[name])

    for p in parameters:
        lookup(p["name"], ())
    return values


def _value(data: Any, values: dict[str, Any], digits: int | None = 6) -> Any:
    """The number a stored scalar stands for: ``{"param": x}``, ``{"neg": x}`` or a literal."""
    if isinstance(data, dict):
        data = values[data["param"]] if "param" in data else -values[data["neg"]]
    return data if digits is None or data is None or isinstance(data, int) else round(float(data), digits) + 0.0


def _unit(kind: Any, arg: str) -> str:
    if isinstance(kind, Count):
        return "count"
    if isinstance(kind, Scalar):
        return "deg" if _ANGLE_ARG.search(arg) else "scalar"
    return "length"


def _dim(arg: str, data: Any, unit: str, values: dict[str, Any], semantic: dict[str, str]) -> dict[str, Any]:
    ref = data if isinstance(data, dict) else {}
    name = ref.get("param") or ref.get("neg")
    return {"arg": arg, "value": _value(data, values), "unit": unit, "param": name,
            "negated": "neg" in ref, "semantic_type": semantic.get(name) if name else None}


def _points(data: Any, values: dict[str, Any]) -> list[Any]:
    return [[_value(v, values) for v in p] if isinstance(p, list) else _value(p, values) for p in data]


def _hole_count(op: str, value: dict[str, Any], points: dict[str, Any]) -> int:
    if op not in HOLE_OPS:
        return 0
    if op == "OP_HOLE_GRID":
        return int(value.get("rows") or 0) * int(value.get("columns") or 0)
    if op == "OP_BOLT_CIRCLE":
        return int(value.get("count") or 0)
    for arg in ("positions", "hole_positions"):
        if arg in points:
            return len(points[arg])
    return 1


def _feature_facts(step: int, node: dict[str, Any], semantic: dict[str, str], values: dict[str, Any]) -> dict[str, Any]:
    spec = BY_METHOD[node["method"]]
    key = phrase_key(node["op"], spec.method)
    dims: list[dict[str, Any]] = []
    options: dict[str, Any] = {}
    points: dict[str, Any] = {}
    refs: dict[str, Any] = {}
    lists: dict[str, list[int]] = {}
    for arg in spec.args:
        given = arg.name in node["args"]
        if not given and arg.required:
            raise FormatError(f"feature {node['id']} ({spec.method}): missing argument {arg.name!r}")
        data, kind = node["args"][arg.name] if given else arg.default, arg.kind
        if isinstance(kind, Depth):
            dims.append(_dim(arg.name, None if data in (None, "through") else data, "length", values, semantic))
        elif isinstance(kind, (Length, Count)):
            dims.append(_dim(arg.name, data, _unit(kind, arg.name), values, semantic))
        elif isinstance(kind, (Choice, Flag)):
            options[arg.name] = data
        elif isinstance(kind, (Point, PointList)):
            points[arg.name] = _points(data or [], values)
        elif isinstance(kind, IntList):
            lists[arg.name] = list(data or [])
        elif isinstance(kind, (FeatureRef, FeatureList, PlaneRef, Selection)) and data is not None:
            refs[arg.name] = data
        elif data is None or isinstance(data, (str, bool)):  # another kind of word (an outline name)
            options[arg.name] = data
        if isinstance(kind, (PointList, FeatureList, IntList)):  # "through 3 points", "through 2 sections"
            dims.append({"arg": arg.name + "_count", "value": len(data or []), "unit": "count", "param": None,
                         "negated": False, "semantic_type": None})
    value = {d["arg"]: d["value"] for d in dims}
    target = refs.get("target")
    body = target["ref"] if isinstance(target, dict) and "ref" in target else None
    return {"step": step, "id": node["id"], "op": node["op"], "method": node["method"], "key": key,
            "phrase": phrase(key, node["method"]), "label": node["label"], "semantic_type": node["semantic_type"],
            "role": node["role"], "name": display_name(node), "named": display_name(node) != words(node["semantic_type"]),
            "returns": spec.returns, "deps": list(node["deps"]), "body": body, "dims": dims, "options": options,
            "points": points, "lists": lists, "refs": refs, "holes": _hole_count(node["op"], value, points)}


def _parameter_units(features: list[dict[str, Any]]) -> dict[str, str]:
    units: dict[str, str] = {}
    for f in features:
        for d in f["dims"]:
            if d["param"]:
                units.setdefault(d["param"], {"deg": "deg", "count": "count", "scalar": ""}.get(d["unit"], "mm"))
    return units


def record_facts(tree: dict[str, Any], shape: Any, *, level: int, template: str,
                 mass: dict[str, Any] | None = None, geometry: SolidGeometry | None = None) -> dict[str, Any]:
    """JSON-ready facts of a validated record (a feature tree and its built solid).

    Args:
        tree: the part's feature tree (``part.to_tree()``, schema 2.0).
        shape: the built solid (``part.build()``).
        level: the family's complexity (recorded as ``complexity``).
        template: the family name (recorded as ``family``).
        mass: the solid's ``volume`` and ``area`` when the caller has them already
            (:func:`cadforge.cad.validity.check_solid` computes both); computed here otherwise.
        geometry: the solid's :func:`cadforge.geometry.face_geometry.solid_geometry` when the caller has it
            (its bounding box and counts are the ones read here from ``shape`` otherwise).

    Returns:
        A dict in a fixed key order: identity; bbox (0.1 mm) and its sides sorted as length/width/height; volume and
        area (3 significant digits, and raw); topology, feature, per-OP, hole, pattern, fillet and chamfer counts;
        the parameters; one entry per feature with its evaluated dimensions.
    """
    about = _family_description(template)
    values = parameter_values(tree["parameters"])
    semantic = {p["name"]: p["semantic_type"] for p in tree["parameters"]}
    features = [_feature_facts(i + 1, n, semantic, values) for i, n in enumerate(tree["features"])]
    units = _parameter_units(features)
    bb = shape.BoundingBox() if geometry is None else geometry.bounding_box
    mass = mass if mass is not None else mass_properties(shape)
    topology = topology_counts(shape) if geometry is None else geometry.topology_counts()
    solids = len(shape.Solids()) if geometry is None else geometry.solids
    box = {"x": float(fmt_mm(bb.xlen)), "y": float(fmt_mm(bb.ylen)), "z": float(fmt_mm(bb.zlen))}
    size = sorted(box.values(), reverse=True)
    ops = dict(Counter(f["op"] for f in features))  # first-use order
    diameters = {float(fmt_mm(d["value"] * (2 if "radius" in d["arg"] else 1))) for f in features if f["op"] in HOLE_OPS
                 for d in f["dims"] if d["arg"] in ("diameter", "major_diameter", "radius", "hole_radius")}
    return {
        "facts_version": FACTS_VERSION, "sample_id": tree["part"]["sample_id"], "category": tree["part"]["category"],
        "family": template, "family_description": about, "complexity": level,
        "units": tree["part"]["units"], "seed": tree["part"]["seed"], "bbox": box,
        "bbox_min": [float(fmt_mm(v)) for v in (bb.xmin, bb.ymin, bb.zmin)],
        "bbox_max": [float(fmt_mm(v)) for v in (bb.xmax, bb.ymax, bb.zmax)],
        "size": {"length": size[0], "width": size[1], "height": size[2]},
        "volume": sig(mass["volume"]), "volume_raw": _value(mass["volume"], values),
        "surface_area": sig(mass["area"]), "surface_area_raw": _value(mass["area"], values),
        **topology, "solids": solids,
        "feature_count": len(features), "parameter_count": len(tree["parameters"]), "op_counts": ops,
        "hole_count": sum(f["holes"] for f in features), "hole_feature_count": sum(ops.get(o, 0) for o in HOLE_OPS),
        "hole_diameters": sorted(diameters), "pattern_count": sum(ops.get(o, 0) for o in PATTERN_OPS),
        "fillet_count": sum(ops.get(o, 0) for o in FILLET_OPS), "chamfer_count": sum(ops.get(o, 0) for o in CHAMFER_OPS),
        "parameters": [{"name": p["name"], "value": _value(values[p["name"]], values), "semantic_type": p["semantic_type"],
                        "unit": units.get(p["name"], _guess_unit(p["semantic_type"])),
                        "derived": bool(p.get("expression")), "expression": p.get("expression")}
                       for p in tree["parameters"]],
        "features": features,
    }


def _guess_unit(semantic_type: str) -> str:
    """The unit of a parameter no argument references directly (an input of derived ones only)."""
    parts = semantic_type.split("_")
    return "deg" if "angle" in parts else "count" if "count" in parts else "mm"


def _family_description(template: str, lookup: Callable[[str], Any] | None = None) -> str:
    """The family's one-line description, when it writes no number and no generator word."""
    from cadforge.templates import get_template

    try:
        desc = str((lookup or get_template)(template).description)
    except CadforgeError:
        return ""
    return "" if re.search(r"[0-9]", desc) or text_numbers(desc) or GENERATOR_TEXT.search(desc) else desc
