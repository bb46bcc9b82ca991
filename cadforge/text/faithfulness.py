"""Faithfulness check of LLM-written text against the facts of its record (:func:`check_answer`).

An answer is ``{"caption", "description", "prompts": [3 strings]}``. It is faithful when every number, count and
unit it writes matches a fact of the record (:func:`cadforge.text.descriptions.record_facts`) within the rounding
it is written at, and it names no feature the record lacks. Every problem is a :class:`Mismatch` of one of
:data:`MISMATCH_TYPES`:

``number``
    a number that is no fact of the record, at the precision it is written (``43`` and ``43.5`` both match 43.5;
    ``23400`` matches 23408.4 to three significant digits). Numbers are found as :func:`text_numbers` finds them
    (after unit-glued digits such as ``80mm`` are split), plus the words thirteen..ninety-nine and ``M6``/``R5``.
``count``
    a count of holes, features/steps, operation types, patterns, fillets, chamfers, faces, edges, vertices,
    parameters or copies (``four holes``, ``no holes``, ``6 faces``) that is not the record's.
``unit``
    a unit other than mm, mm², mm³ and degrees (cm, m, inch, %, radians, kg, N, ...), or a right number with the unit of
    another quantity (the volume written in mm²).
``invented_feature``
    a feature word (hole, fillet, chamfer, slot, pocket, boss, rib, fin, thread, countersink, counterbore, groove,
    pattern, shell, mirror, cutout, keyway, knurl, teeth) for a feature the record does not have, unless negated
    (``no chamfers``, ``without holes``).
``generator_word``
    a word of the generator (``template``, ``level``): the text describes the part, not how it was sampled.
``malformed`` / ``empty_field``
    not a JSON object of the expected shape / an empty caption, description or prompt.

The checker is deliberately strict: a false alarm costs one retry or a template paraphrase, a miss is a fact
mismatch in the dataset.
"""

from __future__ import annotations

import json
import re
from collections import Counter
from collections.abc import Iterable
from dataclasses import asdict, dataclass
from typing import Any

from cadforge.errors import MalformedAnswer
from cadforge.text.facts import GENERATOR_WORDS, allowed_numbers
from cadforge.text.phrases import CHAMFER_OPS, HOLE_OPS, PATTERN_OPS

CHECKER_VERSION = 2
MISMATCH_TYPES = ("number", "count", "unit", "invented_feature", "generator_word", "malformed", "empty_field")
PROMPT_COUNT = 3


@dataclass(frozen=True)
class Mismatch:
    """One problem of an answer: its type, the field (``caption``, ``prompts[1]``...), the text and why."""

    type: str
    field: str
    text: str
    detail: str

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    def __str__(self) -> str:
        return f"{self.field}: {self.detail}"




def mismatch_types(mismatches: Iterable[Mismatch]) -> list[str]:
    """The distinct types of ``mismatches`` in :data:`MISMATCH_TYPES` order."""
    found = {m.type for m in mismatches}
    return [t for t in MISMATCH_TYPES if t in found]


# parsing ----------------------------------------------------------------------------------------
_THINK_RE = re.compile(r"<think>.*?</think>", re.DOTALL | re.IGNORECASE)
_FENCE_RE = re.compile(r"```[A-Za-z0-9_-]*[ \t]*\n?(.*?)```", re.DOTALL)


def parse_answer(content: Any) -> dict[str, Any]:
    """The JSON object of a chat answer: bare, in a Markdown fence, after ``<think>`` or among prose.

    Raises:
        MalformedAnswer: no JSON object can be read.
    """
    if not isinstance(content, str) or not content.strip():
        raise MalformedAnswer("the answer is empty")
    text = _THINK_RE.sub("", content).strip()
    candidates = [m.group(1).strip() for m in _FENCE_RE.finditer(text)] + [text]
    for candidate in candidates:
        try:
            value = json.loads(candidate)
        except ValueError:
            start = candidate.find("{")
            if start < 0:
                continue
            try:
                value, _ = json.JSONDecoder().raw_decode(candidate[start:])
            except ValueError:
                continue
        if isinstance(value, dict):
            return value
    raise MalformedAnswer("no JSON object in the answer: " + text[:120].replace("\n", " "))


# the facts of a record, by kind ------------------------------------------------------------------
def _floats(values: Iterable[Any]) -> list[float]:
    out = []
    for v in values:
        if isinstance(v, (list, tuple)):
            out += _floats(v)
        elif isinstance(v, (int, float)) and not isinstance(v, bool) and v is not None:
            out.append(float(v))
    return out


_FEATURE_RULES: tuple[tuple[str, str, tuple[str, ...], tuple[str, ...]], ...] = (
    # canonical name, surface forms, phrase keys (OP tokens; OP_SKETCH/<profile_type>) that make it, semantic-type
    # substrings that evidence it
    ("countersink", r"countersunk|countersinks?|countersinking", ("OP_COUNTERSINK",), ("countersunk", "countersink")),
    ("counterbore", r"counterbor(?:e|es|ed|ing)|spot[- ]?fac(?:e|ed|es|ing)", ("OP_COUNTERBORE",), ("counterbore",)),
    ("thread", r"thread(?:s|ed|ing)?|tapped|taps?", ("OP_THREADED_HOLE",), ("tapped", "thread")),
    ("hole", r"holes?|drill(?:s|ed|ing)?|perforat\w*", HOLE_OPS, ("hole",)),
    ("bore", r"bores?|bored", HOLE_OPS + ("OP_TUBE", "OP_SKETCH/annulus", "OP_REVOLVED_BUSHING"), ("bore",)),
    ("fillet", r"fillet(?:s|ed|ing)?|rounded (?:edges?|corners?)|round(?:ed)? (?:edge|corner)s?|blend(?:s|ed)?",
     ("OP_FILLET", "OP_SKETCH/rounded_rectangle"), ("fillet", "corner_round", "rounded")),
    ("chamfer", r"chamfer(?:s|ed|ing)?|bevel(?:s|ed|led|ing)?", CHAMFER_OPS, ("chamfer", "bevel", "edge_break")),
    ("slot", r"slots?|slotted", ("OP_SLOT_CUT", "OP_SKETCH/slot"), ("slot",)),
    ("pocket", r"pockets?|pocketed|recess(?:es|ed)?", ("OP_RECTANGULAR_POCKET", "OP_ASYMMETRIC_TAB_PROFILE_FOOT"),
     ("pocket", "recess")),
    ("boss", r"boss(?:es)?|standoffs?", ("OP_BOSS", "OP_BOSSED_PLATE", "OP_SENSOR_MOUNT_PLATE", "OP_STANDOFF_ARRAY_PLATE"),
     ("boss", "standoff")),
    ("rib", r"ribs?|ribbed|gussets?|webs?", ("OP_RIB", "OP_RIBBED_SUPPORT_PLATE"), ("rib", "gusset")),
    ("fin", r"fins?|finned", (), ("fin",)),
    ("groove", r"groov(?:e|es|ed|ing)|undercuts?", ("OP_GROOVE",), ("groove",)),
    ("pattern", r"patterns?|patterned|arrays?|arrayed|bolt circles?|(?:evenly|equally) spaced",
     PATTERN_OPS, ("pattern", "array", "bolt_circle", "bolt_grid", "hole_row", "hole_grid")),
    ("shell", r"shell(?:s|ed)?|hollowed", ("OP_SHELL", "OP_SHELLED_COVER_PLATE"), ("shelled", "hollowed", "shell")),
    ("mirror", r"mirror(?:s|ed|ing)?", ("OP_MIRROR", "OP_MIRRORED_LUG_PLATE"), ("mirror",)),
    ("cutout", r"cut-?outs?", ("OP_BOOLEAN_CUT", "OP_PROFILE_CUT", "OP_FACE_EXTRUDE_CUT"), ("cut",)),
    ("keyway", r"keyways?|keyseats?", (), ("keyway",)),
    ("knurl", r"knurl(?:s|ed|ing)?", (), ("knurl",)),
    ("teeth", r"teeth|tooth|toothed|gears?", (), ("tooth", "gear")),
)
_FEATURE_RES = [(name, re.compile(rf"\b(?:{forms})\b", re.IGNORECASE)) for name, forms, _, _ in _FEATURE_RULES]


def _snake(label: str) -> str:
    """``HolePattern`` -> ``hole_pattern`` (feature labels are CamelCase, evidence substrings snake)."""
    return re.sub(r"(?<=[a-z0-9])(?=[A-Z])", "_", label).lower()


class RecordIndex:
    """The facts of one record, indexed for the checker: numbers by kind, count sets, features present."""

    def __init__(self, facts: dict[str, Any]):
        self.facts = facts
        feats = facts.get("features", [])
        kinds: dict[str, list[float]] = {"length": [], "angle": [], "area": [], "volume": [], "count": []}
        kinds["length"] += _floats([list(facts.get("bbox", {}).values()), facts.get("bbox_min", []),
                                    facts.get("bbox_max", []), list(facts.get("size", {}).values()),
                                    facts.get("hole_diameters", [])])
        kinds["area"] += _floats([facts.get("surface_area"), facts.get("surface_area_raw")])
        kinds["volume"] += _floats([facts.get("volume"), facts.get("volume_raw")])
        ops = facts.get("op_counts", {})
        kinds["count"] += _floats([facts.get(k) for k in ("faces", "edges", "vertices", "solids", "feature_count",
                                                          "parameter_count", "hole_count", "hole_feature_count",
                                                          "pattern_count", "fillet_count", "chamfer_count")])
        kinds["count"] += _floats([list(ops.values()), len(ops)])
        for p in facts.get("parameters", []):
            unit = p.get("unit", "deg" if p.get("semantic_type") == "angle" else "mm")
            kinds["angle" if unit == "deg" else "length"] += _floats([p.get("value")])  # the text writes them in mm
            if unit == "count":
                kinds["count"] += _floats([p.get("value")])
        for f in feats:
            kinds["count"] += _floats([f.get("holes", 0)])
            kinds["length"] += _floats(list(f.get("points", {}).values()))
            for d in f.get("dims", []):
                kind = {"deg": "angle", "count": "count"}.get(d.get("unit"), "length")
                kinds[kind] += _floats([d.get("value")])
                if kind == "length" and isinstance(d.get("value"), (int, float)):
                    if "radius" in d["arg"]:  # a radius may be written as its diameter, and back
                        kinds["length"].append(2.0 * d["value"])
                    elif "diameter" in d["arg"]:
                        kinds["length"].append(d["value"] / 2.0)
        self.kinds = {k: sorted(set(v)) for k, v in kinds.items()}
        self.any = sorted(set(allowed_numbers(facts)) | {v for vs in self.kinds.values() for v in vs})
        self.present = self._present(facts)
        self.counts = self._count_sets(facts)

    @staticmethod
    def _present(facts: dict[str, Any]) -> set[str]:
        """Features the record has: by its phrase keys (OP tokens, sketch profile types), its features' semantic
        types, or the names it gives its part and features (``ribbed_heatsink_mount``, a box called ``fin``); never
        by the generic family description."""
        feats = facts.get("features", [])
        ops = {f.get("op") for f in feats} | {f.get("key") for f in feats}
        labels = [str(f.get("semantic_type", "")) for f in feats] + [_snake(str(f.get("label", ""))) for f in feats]
        names = " ".join(str(x).replace("_", " ") for x in
                         [facts.get("family", facts.get("template", "")), facts.get("sample_id", facts.get("name", ""))]
                         + [f.get(k, "") for f in feats for k in ("name", "semantic_type", "phrase")])
        present = {name for (name, _forms, op_tokens, evidence), (_n, pattern) in zip(_FEATURE_RULES, _FEATURE_RES)
                   if ops & set(op_tokens) or any(e in lab for e in evidence for lab in labels)
                   or pattern.search(names)}
        dims = [d for f in feats for d in f.get("dims", []) if d.get("value")]
        if any(d.get("arg") == "corner_radius" for d in dims):
            present.add("fillet")  # rounded corners of a pocket or a rounded rectangle
        if any(d.get("arg") == "inner_radius" for d in dims):
            present.add("bore")  # a tube's, a bushing's or a pipe's bore
        return present

    @staticmethod
    def _count_sets(facts: dict[str, Any]) -> dict[str, set[float]]:
        feats = facts.get("features", [])
        ops = facts.get("op_counts", {})
        holes = [f for f in feats if f.get("op") in HOLE_OPS]
        hole_set = {float(facts.get("hole_count", 0))}
        named = sum(f.get("returns") == "solid" and bool(re.search(r"\bholes?\b", str(f.get("name", ""))))
                    for f in feats)
        if named:  # cuts the record itself names holes ("hole 1".."hole 7" profile cuts)
            hole_set.add(float(named))
        if holes:
            hole_set |= {float(f["holes"]) for f in holes}
            for key in {f["op"] for f in holes} | {f.get("semantic_type") for f in holes}:
                hole_set.add(float(sum(f["holes"] for f in holes if key in (f["op"], f.get("semantic_type")))))
            sizes: Counter[tuple[Any, ...]] = Counter()  # holes of one kind and size (a caption merges them)
            for f in holes:
                size = tuple(d.get("value") for d in f.get("dims", [])
                             if d["arg"] in ("diameter", "major_diameter", "radius", "hole_radius"))
                sizes[(f["op"], size)] += f["holes"]
            hole_set |= {float(n) for n in sizes.values()}
            hole_set |= {float(d["value"]) for f in holes for d in f.get("dims", [])
                         if d.get("unit") == "count" and d.get("value") is not None}
        patterns = {float(facts.get("pattern_count", 0))} | {float(ops[o]) for o in PATTERN_OPS if o in ops}
        copies = {float(d["value"]) for f in feats if f.get("op") in ("OP_LINEAR_PATTERN", "OP_CIRCULAR_PATTERN")
                  for d in f.get("dims", []) if d.get("arg") == "count" and d.get("value") is not None} or {0.0}
        n_feat = float(facts.get("feature_count", len(feats)))
        visible = float(sum(f.get("returns", "solid") == "solid" for f in feats))
        params = facts.get("parameters", [])
        return {
            "hole": hole_set, "hole_feature": {float(facts.get("hole_feature_count", 0))},
            "pattern": patterns, "operation_type": {float(len(ops))},
            "feature": {n_feat, visible}, "operation": {n_feat, visible, float(len(ops))},
            "fillet": {float(facts.get("fillet_count", 0))}, "chamfer": {float(facts.get("chamfer_count", 0))},
            "face": {float(facts.get("faces", -1))}, "edge": {float(facts.get("edges", -1))},
            "vertex": {float(facts.get("vertices", -1))}, "solid": {float(facts.get("solids", 1))},
            "parameter": {float(len(params)), float(sum(not p.get("derived") for p in params))},
            "copy": copies,
        }


def record_index(facts: dict[str, Any] | RecordIndex) -> RecordIndex:
    return facts if isinstance(facts, RecordIndex) else RecordIndex(facts)


# scanning text ----------------------------------------------------------------------------------
_ONES = ("zero", "one", "two", "three", "four", "five", "six", "seven", "eight", "nine", "ten", "eleven", "twelve",
         "thirteen", "fourteen", "fifteen", "sixteen", "seventeen", "eighteen", "nineteen")
_TENS = ("twenty", "thirty", "forty", "fifty", "sixty", "seventy", "eighty", "ninety")
_WORD_RE = (r"\b(?:(?:" + "|".join(_TENS) + r")(?:[- ](?:" + "|".join(_ONES[1:10]) + r"))?|"
            + "|".join(_ONES) + r")\b")
_DEC_RE = r"(?<![A-Za-z0-9_.\-])(?:(?<=[\s(,\[])-|^-)?[0-9]+(?:\.[0-9]+)?(?![A-Za-z0-9_])"
_NUMBER_RE = re.compile(rf"{_DEC_RE}|(?P<word>{_WORD_RE})|"
                        r"(?<![A-Za-z0-9_])(?P<pre>(?-i:[MR]))(?P<pv>[0-9]+(?:\.[0-9]+)?)"
                        r"(?![A-Za-z0-9_])", re.IGNORECASE)
_UNIT_RE = re.compile(
    r"[ \t]{0,2}-?(?P<u>mm(?:²|\^2|2(?![0-9]))|mm(?:³|\^3|3(?![0-9]))|mm|millimet(?:er|re)s?|"
    r"sq(?:uare|\.)? ?(?:mm|millimet(?:er|re)s?)|cubic (?:mm|millimet(?:er|re)s?)|°|deg(?:rees?|s)?|"
    r"cm(?:²|³|\^2|\^3|2|3)?|centimet(?:er|re)s?|km|kilomet(?:er|re)s?|met(?:er|re)s?|m(?:²|³|\^2|\^3)?|"
    r"µm|um|microns?|inch(?:es)?|in\.|\"|''|ft|feet|foot|rad(?:ians?|s)?|%|percent|"
    r"kg|g|grams?|kilograms?|lbs?|pounds?|[kMG]?Pa|N)(?![A-Za-z0-9])",
    re.IGNORECASE)
_GLUED_RE = re.compile(r"(?<![A-Za-z_])([0-9]+(?:\.[0-9]+)?)(mm|cm|µm|um|km|m|in|inch|inches|ft|deg|rad|x)"
                       r"(?=[^A-Za-z0-9]|$)", re.IGNORECASE)
_UNIT_KIND = (("area", r"mm(?:²|\^2|2)|sq.*"), ("volume", r"mm(?:³|\^3|3)|cubic.*"), ("length", r"mm|millimet.*"),
              ("angle", r"°|deg.*"))
_PUNCT = set(".;:!?()[]{}")
_STOP = {"of", "with", "and", "or", "by", "at", "in", "on", "to", "from", "for", "the", "a", "an", "its", "their",
         "is", "are", "was", "were", "has", "have", "had", "each", "per", "every", "step", "steps", "than", "into",
         "through", "along", "about", "around", "across", "between", "plus", "but", "which", "that", "where",
         "while", "it", "this", "these", "those", "x", "as", "over", "under", "after", "before", "then"}
_NEGATION = {"no", "not", "without", "none", "zero", "neither", "nor", "lacks", "lacking", "lack", "free", "instead",
             "rather"}
_NEGATION_STOP = {"with", "has", "have", "but", "plus", "featuring", "including", "includes", "carries", "carrying",
                  "while", "though", "although", "yet"}
# noun (head of a counted phrase) -> (count set, words allowed between the count and the noun, qualifiers or None)
_COUNT_NOUNS: tuple[tuple[str, str, int, frozenset[str] | None], ...] = (
    ("hole_feature", r"hole features?", 1, None),
    ("pattern", r"pattern features?|patterns?", 1, None),
    ("operation_type", r"(?:operation|feature) types?|(?:types|kinds) of operations?", 1, None),
    ("feature", r"(?:modell?ing |construction )?(?:features?|steps?)", 2, None),
    ("operation", r"(?:modell?ing )?operations?", 1, None),
    ("hole", r"holes?", 4, None),
    ("fillet", r"fillets?", 1, None),
    ("chamfer", r"chamfers?", 1, None),
    ("face", r"faces?", 1, frozenset({"b-rep", "brep", "topological", "boundary", "total"})),
    ("edge", r"edges?", 1, frozenset({"b-rep", "brep", "topological", "boundary", "total"})),
    ("vertex", r"vertices|vertexes|vertex", 1, frozenset({"b-rep", "brep", "topological", "boundary", "total"})),
    ("solid", r"solids?", 1, frozenset({"b-rep", "brep", "closed", "valid"})),
    ("parameter", r"parameters?", 2, None),
    ("copy", r"copies|instances", 2, None),
)
_COUNT_RE = re.compile(r"\b(?:" + "|".join(f"(?P<{name}>{forms})" for name, forms, _, _ in _COUNT_NOUNS) + r")\b",
                       re.IGNORECASE)
_COUNT_SPEC = {name: (window, quals) for name, _, window, quals in _COUNT_NOUNS}
_PAIR_RE = re.compile(r"\b(?:(pair)\s+of|dozen(?:\s+of)?)\s+(?:[A-Za-z\-]+\s+){0,3}$", re.IGNORECASE)
_SINGLE = {"single": 1.0, "lone": 1.0, "sole": 1.0}
_FOREIGN_WORDS_RE = re.compile(r"\b(?:cm|centimet(?:er|re)s?|met(?:er|re)s|inch(?:es)?|feet|microns?|"
                               r"radians?|kilomet(?:er|re)s?|kilograms?|grams?|pounds?)\b", re.IGNORECASE)


def normalize_text(text: str) -> str:
    """The text with unicode minus, spaces, ``×`` and thousands separators made plain and unit-glued digits split."""
    text = text.replace("\u2212", "-").replace("\u2013", "-").replace("\u00d7", " x ")
    text = re.sub(r"[\u00a0\u2009\u202f]", " ", text)
    text = re.sub(r"(?<=[0-9]),(?=[0-9]{3}(?![0-9]))", "", text)
    text = re.sub(r"(?<![0-9A-Za-z.])\.([0-9])", r"0.\1", text)
    text = re.sub(r"(?<=[0-9])-(?=[0-9])", " to ", text)
    return _GLUED_RE.sub(lambda m: f"{m.group(1)} {m.group(2)}", text)


@dataclass
class _Num:
    start: int
    end: int
    text: str
    value: float
    written: str  # the digits as written, for the rounding tolerance; "" for words
    unit: str | None = None
    counted: bool = False


def _number_value(m: re.Match[str]) -> tuple[float, str]:
    if m.group("word"):
        words = re.split(r"[- ]", m.group("word").lower())
        total = 0.0
        for w in words:
            total += float(_ONES.index(w)) if w in _ONES else 10.0 * (_TENS.index(w) + 2)
        return total, ""
    if m.group("pre"):
        return float(m.group("pv")), m.group("pv")
    return float(m.group(0)), m.group(0).lstrip("-")


def scan_numbers(text: str) -> list[_Num]:
    """The numbers of a normalized text with their spans, the unit after each (shared along ``a x b x c mm``)."""
    nums = []
    for m in _NUMBER_RE.finditer(text):
        value, written = _number_value(m)
        num = _Num(m.start(), m.end(), m.group(0), value, written)
        if m.group("pre"):
            num.unit = "mm"
        else:
            um = _UNIT_RE.match(text, m.end())
            if um:
                num.unit, num.end = um.group("u"), um.end()
        nums.append(num)
    for a, b in zip(reversed(nums[:-1]), reversed(nums[1:])):  # "68 x 68 x 43.5 mm": the unit applies to all
        if a.unit is None and b.unit is not None and re.fullmatch(r"\s*x\s*", text[a.end:b.start], re.I):
            a.unit = b.unit
    return nums


def _within(value: float, written: str, targets: Iterable[float]) -> bool:
    """True when ``value`` as written (its decimals or significant digits) is a rounding of one of ``targets``."""
    if written and "." in written:
        tol = 0.5 * 10.0 ** -len(written.split(".")[1])
    elif written:
        digits = written.lstrip("0") or "0"
        zeros = len(digits) - len(digits.rstrip("0"))
        tol = 0.5 * 10.0 ** zeros if len(digits) - zeros >= 2 and zeros else 0.5
    else:
        tol = 1e-9
    return any(abs(value - t) <= tol + 1e-9 for t in targets)


def _unit_kind(unit: str) -> str:
    for kind, pattern in _UNIT_KIND:
        if re.fullmatch(pattern, unit, re.IGNORECASE):
            return kind
    return "foreign"


def _tokens(text: str, nums: list[_Num]) -> list[tuple[int, int, str, Any]]:
    """Words, numbers (with their unit) and punctuation of a text, in order."""
    toks: list[tuple[int, int, str, Any]] = [(n.start, n.end, "num", n) for n in nums]
    taken = [(n.start, n.end) for n in nums]
    for m in re.finditer(r"[A-Za-z][A-Za-z'\-]*|[.;:!?()\[\]{}]", text):
        if not any(s <= m.start() < e for s, e in taken):
            kind = "punct" if m.group(0) in _PUNCT else "word"
            toks.append((m.start(), m.end(), kind, m.group(0).lower()))
    return sorted(toks, key=lambda t: t[0])


def _count_before(text: str, toks: list[Any], index: int, window: int,
                  quals: frozenset[str] | None) -> tuple[float, Any] | None:
    """The count written before token ``index`` (``four ... holes``, ``no holes``), as (value, number or None)."""
    start = toks[index][0] if index < len(toks) else len(text)
    pair = _PAIR_RE.search(text[max(0, start - 80):start])
    if pair:
        return (2.0 if pair.group(1) else 12.0), None
    words = 0
    i = index - 1
    while i >= 0:
        _s, _e, kind, value = toks[i]
        if kind == "punct":
            return None
        if kind == "num":
            if value.unit is not None:  # a dimension ("8 mm") between the count and the noun
                i -= 1
                continue
            return value.value, value
        if value in ("no", "without", "none"):
            return 0.0, None
        if value in _SINGLE:
            return _SINGLE[value], None
        if value in _STOP or words >= window or (quals is not None and value not in quals):
            return None
        words += 1
        i -= 1
    return None


def _negated(toks: list[Any], index: int) -> bool:
    for _s, _e, kind, value in reversed(toks[max(0, index - 6):index]):
        if kind == "punct":
            return False
        if kind == "num":
            if value.unit is None and value.value == 0:
                return True
            continue
        if value in _NEGATION:
            return True
        if value in _NEGATION_STOP:
            return False
    return False


def check_text(text: str, facts: dict[str, Any] | RecordIndex, field: str = "text") -> list[Mismatch]:
    """The mismatches of one text against a record (numbers, counts, units, invented features)."""
    index = record_index(facts)
    norm = normalize_text(text)
    nums = scan_numbers(norm)
    toks = _tokens(norm, nums)
    starts = [t[0] for t in toks]
    out: list[Mismatch] = []

    def token_at(pos: int) -> int:
        import bisect
        return bisect.bisect_left(starts, pos)

    for m in _COUNT_RE.finditer(norm):
        noun = m.lastgroup or ""  # every alternative of _COUNT_RE is a named group
        window, quals = _COUNT_SPEC[noun]
        found = _count_before(norm, toks, token_at(m.start()), window, quals)
        if found is None:
            continue
        value, num = found
        if num is not None:
            num.counted = True
        if value not in index.counts[noun]:
            shown = num.text if num is not None else ("no" if value == 0 else str(int(value)))
            have = " or ".join(str(int(v)) for v in sorted(index.counts[noun]))
            out.append(Mismatch("count", field, f"{shown} {m.group(0)}",
                                f"'{shown} {m.group(0)}' but the record has {have}"))
    for num in nums:
        if num.counted:
            continue
        kind = _unit_kind(num.unit) if num.unit else None
        if kind == "foreign":
            out.append(Mismatch("unit", field, num.text.strip(), f"unit '{num.unit}' (only mm, mm², mm³, degrees)"))
            continue
        pool = index.kinds[kind] if kind else index.any
        if _within(num.value, num.written, pool):
            continue
        physical = [k for k in ("length", "area", "volume", "angle")
                    if k != kind and _within(num.value, num.written, index.kinds[k])]
        if kind and physical:
            out.append(Mismatch("unit", field, num.text.strip(),
                                f"{num.text.strip()} is a {physical[0]} of the record, not a {kind}"))
        else:
            out.append(Mismatch("number", field, num.text.strip(), f"{num.text.strip()} is not a fact of the record"))
    for m in _FOREIGN_WORDS_RE.finditer(norm):
        if not any(n.start <= m.start() < n.end for n in nums):
            out.append(Mismatch("unit", field, m.group(0), f"unit word '{m.group(0)}' (only mm, mm², mm³, degrees)"))
    for m in GENERATOR_WORDS.finditer(norm):
        out.append(Mismatch("generator_word", field, m.group(0),
                            f"'{m.group(0)}' names the generator, not the part"))
    for name, pattern in _FEATURE_RES:
        if name in index.present:
            continue
        for m in pattern.finditer(norm):
            if not _negated(toks, token_at(m.start())):
                out.append(Mismatch("invented_feature", field, m.group(0),
                                    f"'{m.group(0)}' but the record has no {name}"))
    return out


def check_answer(answer: Any, facts: dict[str, Any] | RecordIndex) -> list[Mismatch]:
    """Every mismatch of a parsed answer (``{"caption", "description", "prompts"}``) against a record.

    An empty list means the answer is faithful. Shape problems (not an object, a missing key, a value of the wrong
    type, not exactly three distinct prompts) are ``malformed``; empty strings are ``empty_field``.
    """
    if not isinstance(answer, dict):
        return [Mismatch("malformed", "answer", type(answer).__name__, "the answer is not a JSON object")]
    index = record_index(facts)
    out: list[Mismatch] = []
    texts: list[tuple[str, str]] = []
    for key in ("caption", "description"):
        value = answer.get(key)
        if not isinstance(value, str):
            out.append(Mismatch("malformed", key, repr(value)[:60], f"'{key}' is missing or not a string"))
        elif not value.strip():
            out.append(Mismatch("empty_field", key, "", f"'{key}' is empty"))
        else:
            texts.append((key, value))
    prompts = answer.get("prompts")
    if not isinstance(prompts, list) or not all(isinstance(p, str) for p in prompts):
        out.append(Mismatch("malformed", "prompts", repr(prompts)[:60], "'prompts' is not a list of strings"))
    else:
        if len(prompts) != PROMPT_COUNT:
            out.append(Mismatch("malformed", "prompts", str(len(prompts)),
                                f"{len(prompts)} prompts, {PROMPT_COUNT} are asked for"))
        distinct = {" ".join(p.lower().split()) for p in prompts if p.strip()}
        for i, p in enumerate(prompts):
            if not p.strip():
                out.append(Mismatch("empty_field", f"prompts[{i}]", "", f"prompt {i + 1} is empty"))
            else:
                texts.append((f"prompts[{i}]", p))
        if len(distinct) < len([p for p in prompts if p.strip()]):
            out.append(Mismatch("malformed", "prompts", "", "the prompts are not distinct"))
    for key, text in texts:
        out += check_text(text, index, key)
    return out


def clean_answer(answer: dict[str, Any]) -> dict[str, Any]:
    """The three fields of an accepted answer, stripped (other keys of the answer are dropped)."""
    return {"caption": answer["caption"].strip(), "description": answer["description"].strip(),
            "prompts": [p.strip() for p in answer["prompts"]]}
