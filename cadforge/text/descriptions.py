"""Deterministic, auditable text of a sample: :func:`record_facts` (JSON-ready facts of the validated record),
:func:`deterministic_descriptions` (``text/descriptions.json``), :func:`template_paraphrases` (an LLM-free
``text/llm_descriptions.jsonl`` row) and :func:`write_text_files`. Every number of every text is a fact printed by
:func:`fmt_mm` (0.1 resolution), :func:`sig` (3 digits) or as a count: ``text_numbers ⊆ allowed_numbers(facts)``.

Features are named by their ``name`` (or the words of their ``semantic_type``, see
:func:`cadforge.text.facts.display_name`) and described by the phrases of :mod:`cadforge.text.phrases`.
The *body* of a part is the chain of features from its result back through each feature's ``target``
(``boolean_join(target=body, tool=boss)``, ``chamfer(target=body.top_outer_edges())``): the chain's first
feature is the base the part is built on, the later ones are its visible features (caption phrases);
everything else (tools, moved copies, sketches) is construction. No text names the generator
(``template``, ``level``, ``seed``...; :data:`cadforge.text.facts.GENERATOR_TEXT`).
"""

from __future__ import annotations

import json
import os
import random
import re
from pathlib import Path
from typing import Any

from cadforge.text.facts import (
    FACTS_VERSION,
    GENERATOR_TEXT,
    allowed_numbers,
    fmt_mm,
    record_facts,
    sig,
    text_numbers,
    words,
)
from cadforge.text.phrases import (
    HOLE_OPS,
    OP_PHRASES,
    PATTERN_OPS,
    RAW_SELECTOR_WORDS,
    SELECTOR_WORDS,
    SKETCH_PHRASES,
    STEP_TEMPLATES,
    step_template,
)

__all__ = ["FACTS_VERSION", "HOLE_OPS", "OP_PHRASES", "PATTERN_OPS", "PURPOSES", "SKETCH_PHRASES", "STEP_TEMPLATES",
           "allowed_numbers", "construction_step", "deterministic_descriptions", "feature_phrases", "fmt_mm",
           "record_facts", "sig", "template_paraphrases", "text_numbers", "write_text_files"]

PURPOSES = {"plate": "a flat part that mounts or covers other components", "stock": "raw material for machining",
            "flange": "a part that joins pipes, shafts or housings with bolts",
            "spacer": "a part that keeps two components apart", "bracket": "a part that supports other components",
            "enclosure": "a housing that surrounds and protects components"}
_WORDS = ("zero", "one", "two", "three", "four", "five", "six", "seven", "eight", "nine", "ten", "eleven", "twelve")
_POSITION_ARGS = ("origin", "center", "position")
_PLACEMENT_OPS = ("OP_TRANSLATE", "OP_ROTATE")


def _count(n: int, words_: bool) -> str:
    return ("no" if n == 0 else _WORDS[n]) if words_ and 0 <= n < len(_WORDS) else str(n)


def _plural(n: int, noun: str, words_: bool = False) -> str:
    many = "vertices" if noun == "vertex" else noun + ("es" if noun.endswith(("s", "sh")) else "s")
    return f"{_count(n, words_)} {noun if n == 1 else many}"


def _a(text: str) -> str:
    head = text.split(" ")[0]
    an = head[:1] in "aeioAEIO8" or head.split(".")[0] in ("11", "18") or head in tuple("FHLMNRSX")
    return ("an " if an else "a ") + text


_ARTICLE = re.compile(r"\b([Aa]) (?=([0-9][0-9.]*|[aeioAEIO][A-Za-z]*)\b)")


def _articles(text: str) -> str:
    """``a 80 mm plate`` -> ``an 80 mm plate``, ``a outer chamfer`` -> ``an outer chamfer`` (as :func:`_a` spells them)."""
    def fix(m: re.Match[str]) -> str:
        head = m.group(2).split(".")[0]
        vowel = not head[0].isdigit() or head.startswith("8") or head in ("11", "18") or (
            len(head) == 5 and head[:2] in ("11", "18"))
        return m.group(1) + ("n " if vowel else " ")

    return _ARTICLE.sub(fix, text)


def _join(items: list[str]) -> str:
    return items[0] if len(items) == 1 else ", ".join(items[:-1]) + " and " + items[-1]


def _triple(values: list[Any], units: str) -> str:
    return "(" + ", ".join(fmt_mm(v) for v in values) + f") {units}"


class _Namer:
    """Readable references to features as seen from one step (the running solid is "the body")."""

    def __init__(self, facts: dict[str, Any]):
        self.features: list[dict[str, Any]] = facts["features"]
        self.by_id = {f["id"]: f for f in self.features}
        result = next((f for f in reversed(self.features) if f["returns"] == "solid"), None)
        chain: list[str] = []
        while result is not None and result["id"] not in chain:
            chain.append(result["id"])
            body = self.by_id.get(result["body"] or "")
            result = body if body is not None and body["returns"] == "solid" else None
        self.chain = set(chain)
        self.base = chain[-1] if chain else None
        names = [f["name"] for f in self.features]
        self.ambiguous = {n for n in names if names.count(n) > 1}

    def tool(self, f: dict[str, Any]) -> dict[str, Any]:
        """The feature a boolean's tool was made by, through the placements that moved it."""
        tool = self.by_id[f["refs"]["tool"]["ref"]]
        seen = {tool["id"]}
        while tool["op"] in _PLACEMENT_OPS and tool["body"] in self.by_id and tool["body"] not in seen:
            tool = self.by_id[tool["body"]]
            seen.add(tool["id"])
        return tool

    def visible(self, f: dict[str, Any]) -> bool:
        """A feature of the body after its base (a caption phrase), placements excepted."""
        return f["id"] in self.chain and f["id"] != self.base and f["op"] not in _PLACEMENT_OPS

    def ref(self, ref_id: str, step: int) -> str:
        f = self.by_id[ref_id]
        body = next((g for g in reversed(self.features[:step - 1]) if g["id"] in self.chain), None)
        if body is not None and f is body and f["id"] != self.base:
            return "the body"
        return f"the {f['name']}" + (f" from step {f['step']}" if f["name"] in self.ambiguous else "")

    def selection(self, data: dict[str, Any], step: int) -> str:
        if "select" in data:
            what = SELECTOR_WORDS.get(data["select"], words(data["select"]))
        else:
            entity = "edges" if "edges" in data else "faces"
            what = RAW_SELECTOR_WORDS[entity].get(data[entity], f"selected {entity}")
        return f"the {what} of {self.ref(data['ref'], step)}"

    def any_ref(self, data: Any, step: int) -> str:
        """A stored reference: a feature, a selection on one, a named base plane or a list of them."""
        if isinstance(data, list):
            return _join([self.any_ref(d, step) for d in data])
        if isinstance(data, str):
            return f"the {data} plane"
        return self.selection(data, step) if len(data) > 1 else self.ref(data["ref"], step)


def _dim_fields(f: dict[str, Any], units: str) -> dict[str, Any]:
    fields: dict[str, Any] = {}
    for d in f["dims"]:
        v = d["value"]
        fields[d["arg"] + "_n"] = "none" if v is None else str(v) if d["unit"] == "count" else fmt_mm(v)
        fields[d["arg"]] = fields[d["arg"] + "_n"] + {"deg": "°", "length": f" {units}"}.get(d["unit"], "")
    return fields


def _point_fields(f: dict[str, Any], fields: dict[str, Any], units: str) -> None:
    for name, pts in f["points"].items():
        if pts and isinstance(pts[0], list):
            continue  # a list of points: only its count is written
        fields[name] = _triple(pts, units)
        moved = any(fmt_mm(v) != "0" for v in pts)
        if name in _POSITION_ARGS and moved:
            fields["at"] = " at " + fields[name]
        elif name == "offset" and moved:
            fields["off_txt"] = " offset by " + fields[name]
        elif name == "boss_center" and moved:
            fields["boss_at"] = " at " + fields[name]
    size = f["points"].get("size")
    if size and len(size) == 3:  # the wedge's [dx, dy, dz]
        for key, v in zip(("length", "width", "height"), size):
            fields[key + "_n"], fields[key] = fmt_mm(v), f"{fmt_mm(v)} {units}"


def _fields(f: dict[str, Any], namer: _Namer, units: str) -> dict[str, Any]:
    raw, opt, step = {d["arg"]: d["value"] for d in f["dims"]}, f["options"], f["step"]
    fields: dict[str, Any] = {"semantic_words": words(f["semantic_type"]), "at": "", "off_txt": "", "boss_at": ""}
    fields.update(_dim_fields(f, units))
    fields.update({k: str(v) for k, v in opt.items()})
    for name, data in f["refs"].items():
        fields[name] = namer.any_ref(data, step)
    if isinstance(opt.get("plane"), str):
        fields["plane"] = f"the {opt['plane']} plane"
    for name, values in f["lists"].items():
        fields[name + "_txt"] = f"{len(values)} open {'face' if len(values) == 1 else 'faces'}" if values else "every face closed"
    fields["faces_txt"] = f"{fields['faces']} open" if "faces" in f["refs"] else fields.get("faces_to_remove_txt", "every face closed")
    _point_fields(f, fields, units)
    if "depth" in raw:
        fields["depth_txt"] = "through all" if raw["depth"] is None else f"{fields['depth']} deep"
        fields["in_face"] = f" {fields['depth_txt']} in {fields.get('target')}{fields['at']}"
    fields["along"] = f" along the {opt['axis']} axis" if "axis" in opt and opt["axis"] != "Z" else ""
    for key, arg, text in (("ang_txt", "angle", " at an angle of {}"), ("taper_txt", "taper", " with a {} draft"),
                           ("start_txt", "start_angle", " starting at {}"),
                           ("corner_txt", "corner_radius", " with {} corner radii"),
                           ("inner_txt", "inner_radius", " with a bore of radius {}")):
        fields[key] = text.format(fields[arg]) if raw.get(arg) else ""
    if raw.get("offset") and "offset" not in f["points"]:
        fields["off_txt"] = f" offset by {fields['offset']}"
    fields["on_plane"] = f" on {fields.get('plane')}{fields['at']}{fields['ang_txt']}"
    fields["dir_txt"] = {"reverse": " in the reverse direction", "both": " symmetrically"}.get(opt.get("direction"), "")
    fields["ruled_txt"] = "ruled " if opt.get("ruled") else ""
    fields["tube_kind"] = "tube" if raw.get("inner_radius") else "solid rod"
    ltx = raw.get("ltx")
    fields["top_txt"] = "" if ltx is None else " with a ridge on top" if fmt_mm(ltx) == "0" else f" with a {fields['ltx']} top face"
    across = f"{fields['diameter']} across corners" if raw.get("diameter") is not None else ""
    fields["across_txt"] = across or (f"of circumradius {fields['radius']}" if raw.get("radius") is not None else "")
    profile = opt.get("profile")
    fields["face_profile"] = (f"a circle of diameter {fields.get('width')}" if profile == "circle"
                              else f"a {fields.get('width_n')} x {fields.get('height')} rectangle")
    fields["a_noun"] = _a(f["phrase"])
    sizes = [f"{words(d['arg'])} {fields[d['arg']]}" for d in f["dims"] if d["value"] is not None]
    fields["dims_txt"] = f" with {_join(sizes)}" if sizes else ""
    plane = opt.get("plane")
    fields["mirror_plane"] = (f"the {plane} plane" if isinstance(plane, str)
                              else f"the plane normal to the {opt.get('axis', 'X')} axis")
    return fields


def construction_step(f: dict[str, Any], facts: dict[str, Any], numbered: bool = True) -> str:
    """A feature fact's construction step, ``"2. Round the vertical edges of the plate ..."`` (unnumbered: a clause)."""
    text = _articles(step_template(f["key"]).format_map(_fields(f, _Namer(facts), facts["units"])))
    return f"{f['step']}. {text}." if numbered else text[:1].lower() + text[1:]


def _hole_np(f: dict[str, Any], mm: dict[str, str], v: dict[str, Any], words_: bool) -> tuple[str, str]:
    n, op = f["holes"], f["op"]
    if op == "OP_HOLE_PATTERN":
        holes = f"{_count(n, words_)} {'hole' if n == 1 else 'holes'} of radius {mm['radius']}"
        return f"a pattern of {holes}", f"patterns of {holes}"
    d = mm["diameter"]
    holes = f"{_count(n, True)} {d} {'hole' if n == 1 else 'holes'}" if words_ else f"{_plural(n, 'hole')} of {d}"
    kind = f"{mm['radius']} radius bolt circle" if op == "OP_BOLT_CIRCLE" else f"{v['columns']} x {v['rows']} grid"
    return f"{_a(kind)} of {holes}", f"{kind}s of {holes}"


def _feature_np(f: dict[str, Any], facts: dict[str, Any], namer: _Namer, words_: bool) -> tuple[str, str] | None:
    """(singular phrase, plural core) of a visible feature for captions; None for construction steps."""
    if not namer.visible(f) or f["returns"] != "solid":
        return None
    op, opt, sem = f["op"], f["options"], words(f["semantic_type"])
    v = {d["arg"]: d["value"] for d in f["dims"]}
    mm = {k: f"{fmt_mm(x)} {facts['units']}" for k, x in v.items() if x is not None}
    tool = namer.by_id.get(f["refs"].get("tool", {}).get("ref", ""), {}).get("name", "")
    if op in ("OP_BOOLEAN_JOIN", "OP_BOOLEAN_CUT") and "_" in tool:  # a program identifier (``screw_flat_1_tool``)
        noun = ("added " if op == "OP_BOOLEAN_JOIN" else "") + sem  # captions say what the cut or join makes
        many = noun.endswith(("s", "teeth"))  # ``oil slots``, ``lock teeth``: already a plural
        return (noun, f"sets of {noun}") if many else (_a(noun), noun + ("es" if noun.endswith("sh") else "s"))
    nouns = {"OP_COUNTERBORE": "counterbored hole", "OP_COUNTERSINK": "countersunk hole",
             "OP_THREADED_HOLE": "tapped hole", "OP_RECTANGULAR_POCKET": "pocket", "OP_SLOT_CUT": "slot"}
    if op in ("OP_HOLE", "OP_COUNTERBORE", "OP_COUNTERSINK", "OP_THREADED_HOLE", "OP_BOSS", "OP_RIB"):
        size = mm["thickness" if op == "OP_RIB" else "major_diameter" if op == "OP_THREADED_HOLE" else "diameter"]
        noun = nouns.get(op, sem)
        return _a(f"{size} {noun}"), f"{noun}{'es' if noun.endswith('s') else 's'} of {size}"
    if op in ("OP_RECTANGULAR_POCKET", "OP_SLOT_CUT"):
        size = f"{fmt_mm(v['length'])} x {mm['width']}"
        return _a(f"{size} {nouns[op]}"), f"{nouns[op]}s of {size}"
    if op in ("OP_HOLE_PATTERN", "OP_HOLE_GRID", "OP_BOLT_CIRCLE"):
        return _hole_np(f, mm, v, words_)
    simple = {"OP_FILLET": f"{mm.get('radius')} {'rounded corners' if 'corner' in sem else 'fillets'}",
              "OP_CHAMFER": f"{mm.get('distance')} chamfers", "OP_SHELL": f"a {mm.get('thickness')} shell wall",
              "OP_BOOLEAN_JOIN": _a(f"added {tool}"), "OP_BOOLEAN_CUT": _a(f"{tool} cutout"),
              "OP_MIRROR": "mirror symmetry across " + _fields(f, namer, facts["units"])["mirror_plane"]}
    if op in ("OP_LINEAR_PATTERN", "OP_CIRCULAR_PATTERN"):
        how = "in a row" if op == "OP_LINEAR_PATTERN" else f"around the {opt.get('axis', 'Z')} axis"
        target = namer.by_id.get(f["body"] or "", {}).get("name", "body")
        simple[op] = f"{_count(v['count'], words_)} copies of the {target} {how}"
    text = simple.get(op) or _a(sem)
    return text, f"sets of {text}"


def feature_phrases(facts: dict[str, Any], words_: bool = True) -> list[str]:
    """Caption noun phrases of the part's visible features, identical ones merged with a count."""
    namer, found = _Namer(facts), dict[str, list[Any]]()
    for np in filter(None, (_feature_np(f, facts, namer, words_) for f in facts["features"])):
        found.setdefault(np[0], [np[1], 0])[1] += 1
    return [text if n == 1 else f"{_count(n, words_)} {plural}" for text, (plural, n) in found.items()]


def _size(facts: dict[str, Any]) -> str:
    s = facts["size"]
    return f"{fmt_mm(s['length'])} x {fmt_mm(s['width'])} x {fmt_mm(s['height'])} {facts['units']}"


def _family_words(facts: dict[str, Any]) -> str:
    text = words(str(facts.get("family") or ""))
    return text if text.replace(" ", "").isalpha() and not GENERATOR_TEXT.search(text) else ""


def _noun(facts: dict[str, Any], pick: int = 0) -> str:
    family, options = _family_words(facts), [words(facts["category"])]
    if family:
        options.insert(0, " ".join(w.upper() if len(w) == 1 else w for w in family.split(" ")))
    return str(options[pick % len(options)])


def _check(facts: dict[str, Any], tree: dict[str, Any]) -> None:
    if [f["id"] for f in facts["features"]] != [n["id"] for n in tree["features"]]:
        raise ValueError("the facts do not belong to this feature tree")


def _parameter_text(p: dict[str, Any], units: str) -> str:
    unit = {"deg": "°", "count": "", "": ""}.get(p.get("unit", "mm"), f" {units}")
    return f"{words(p['name'])} {fmt_mm(p['value'])}{unit} ({words(p['semantic_type'])}{', derived' if p['derived'] else ''})"


def _description(facts: dict[str, Any], namer: _Namer, size: str) -> str:
    features, u, b = facts["features"], facts["units"], facts["bbox"]
    about = str(facts.get("family_description") or "").rstrip(".")
    category = words(facts["category"])
    intro = (f"This is a parametric {category} part" + (f" ({about[:1].lower()}{about[1:]})" if about else "")
             + (f"; {_a(category)} is {PURPOSES[facts['category']]}." if facts["category"] in PURPOSES else "."))
    body = []
    for f in features:
        named = f" '{f['name']}'" if f["named"] and f["name"] != f["phrase"] else ""
        body.append(f"Step {f['step']} ({f['phrase']}{named}): {construction_step(f, facts, numbered=False)}.")
    holes = [f"{f['holes']} from the {f['phrase']} of step {f['step']}" for f in features if f["holes"]]
    params = [_parameter_text(p, u) for p in facts["parameters"]]
    return " ".join([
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


def deterministic_descriptions(facts: dict[str, Any], tree: dict[str, Any]) -> dict[str, Any]:
    """The ``text/descriptions.json`` content of a sample, rendered only from its facts.

    Args:
        facts: the output of :func:`record_facts`.
        tree: the feature tree the facts were taken from (its feature ids are checked against them).

    Returns:
        ``caption``, ``short_caption``, ``summary``, ``description``, ``deterministic_caption``,
        ``construction_steps`` (one per feature, in tree order) and ``facts``, in this order.
    """
    _check(facts, tree)
    features, u, size, noun = facts["features"], facts["units"], _size(facts), _noun(facts)
    steps, nps, namer = [construction_step(f, facts) for f in features], feature_phrases(facts), _Namer(facts)
    base = namer.by_id.get(namer.base or "")
    caption = "A" + _a(f"{size} {noun}")[1:] + (f" built on {_a(base['phrase'])}" if base else "")
    caption += f", with {_join(nps)}." if nps else "."
    shown = list(dict.fromkeys(namer.tool(f)["phrase"] if "tool" in f["refs"] else f["phrase"]
                               for f in features if _feature_np(f, facts, namer, True)))[:3]
    short = noun[:1].upper() + noun[1:] + (f" with {_join(shown)}" if shown else "")
    summary = (f"{caption} It is built from {_plural(facts['feature_count'], 'feature', True)} and carries "
               f"{_plural(facts['hole_count'], 'hole', True)}. The solid has {_plural(facts['faces'], 'face')} and a "
               f"volume of about {sig(facts['volume'])} {u}³.")
    det = " | ".join([words(facts["category"]), *([_family_words(facts)] if _family_words(facts) else []),
                      _plural(facts["feature_count"], "feature"), size, _plural(facts["hole_count"], "hole"),
                      _plural(facts["pattern_count"], "pattern"), _plural(facts["fillet_count"], "fillet"),
                      _plural(facts["chamfer_count"], "chamfer"), _plural(facts["faces"], "face")])
    return {"caption": caption, "short_caption": short, "summary": summary,
            "description": _description(facts, namer, size), "deterministic_caption": det,
            "construction_steps": steps, "facts": facts}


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
        ``{"caption", "description", "prompts" (3 distinct), "source": "template", "prompt_template_version": None}``
        (``source`` says the row was filled in from fixed phrasings rather than by an LLM).
    """
    _check(facts, tree)
    rng = random.Random(seed)
    words_ = rng.random() < 0.5
    nps, u, s = feature_phrases(facts, words_=words_), facts["units"], facts["size"]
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
    n_holes, n_feat = _plural(facts["hole_count"], "hole", words_), facts["feature_count"]
    counts = rng.choice([f"It has {n_holes} and {_plural(n_feat, 'modeling step', words_)}.",
                         f"Its history holds {_plural(n_feat, 'feature', words_)}, giving {n_holes} in the solid."])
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
