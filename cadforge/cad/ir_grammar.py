"""A strict checker of the real FllumaOne-100K training-IR grammar (``shared/reference/fllumaone-dialect.md``).

The grammar, one record per line, fields separated by single spaces::

    PART <sample_id> CAT <category> UNITS mm SEED <int>
    PARAM <name> <value> MIN <v> MAX <v> [EXPR <expression>] SEM <semantic_type>
    F <id> OP_<TOKEN> SEM <semantic_type> ROLE <role> [DEP <id>,...] [TARGET <ref>,...] [PARAMS k=v ...]
    END

:func:`check_ir` returns every :class:`GrammarProblem` (line, rule id, message); :func:`assert_ir`
raises :class:`~cadforge.errors.FormatError` on the first; :func:`format_number` writes a number in
the form the checker wants. :data:`OPS` holds the facts file's table (op token: id base, role,
DEP/TARGET shape, PARAMS keys the IR always writes); a token outside it may be any ``OP_<TOKEN>``
with the id base ``<token>`` in lower case and any of the seven roles.

The rules follow, by id; ``(chosen)`` marks the strict, plausible reading taken where the facts
file is silent. This list (:data:`RULES`) is the one place they are stated.
"""

from __future__ import annotations

import ast
import math
import re
from dataclasses import dataclass, field
from decimal import Decimal
from typing import Union

from cadforge.cad.ir_grammar_rules import (
    FIRST_SOLID,
    KEYWORDS,
    OPS,
    PROFILE_OPS,
    RESERVED_KEYS,
    ROLES,
    RULES,
    SELECTORS,
    SKETCH_KEYS,
    OpSpec,
)
from cadforge.cad.ir_grammar_rules import SHAPES as _SHAPES
from cadforge.errors import FormatError

__all__ = ["FIRST_SOLID", "KEYWORDS", "OPS", "PROFILE_OPS", "RESERVED_KEYS", "ROLES", "RULES", "SELECTORS", "SKETCH_KEYS",
           "GrammarProblem", "OpSpec", "Value", "assert_ir", "check_ir", "format_number"]
__doc__ = (__doc__ or "") + "\n" + "\n".join(f"* ``{rule}``: {text}." for rule, text in RULES.items()) + "\n"

_NAME = re.compile(r"[a-z][a-z0-9_]*")
_SAMPLE = re.compile(r"[a-z0-9][a-z0-9_]*")
_SEED = re.compile(r"0|[1-9][0-9]*")
_ID = re.compile(r"([a-z][a-z0-9_]*)_([0-9]{3})")
_TOKEN = re.compile(r"OP_[A-Z][A-Z0-9]*(?:_[A-Z0-9]+)*")
_NUMBER = re.compile(r"-?(?:0|[1-9][0-9]*)(?:\.[0-9]*[1-9])?")
_NUMBER_LIKE = re.compile(r"[+-]?\.?[0-9]")
_WORD = re.compile(r"[A-Za-z_][A-Za-z0-9_]*(?:\.[A-Za-z_][A-Za-z0-9_]*)*")
_VALUE_TOKEN = re.compile(r"'[^']*'|\"[^\"]*\"|[\[\]{},:]|[^\[\]{},:'\"]+")
_EXPR_CHARS = re.compile(r"[a-z0-9_.+\-*/(),]+")
_EXPR_NUMBER = re.compile(r"(?<![a-z0-9_.])[0-9][0-9a-z_.]*")


@dataclass(frozen=True)
class GrammarProblem:
    """One violation: the 1-based line, the rule id (a key of :data:`RULES`) and what is wrong."""
    line: int
    rule: str
    message: str


Value = Union[int, float, str, list["Value"], dict[str, "Value"]]  # @name / -@name stay strings


@dataclass
class _State:
    declared: set[str]
    problems: list[GrammarProblem] = field(default_factory=list)
    params: dict[str, tuple[int, str, str | None]] = field(default_factory=dict)  # name -> (line, value, expr)
    last_param: str = ""
    seen_params: set[str] = field(default_factory=set)
    features: dict[str, str] = field(default_factory=dict)  # id -> "profile" | "solid"
    counters: dict[str, int] = field(default_factory=dict)
    solid_seen: bool = False

    def add(self, line: int, rule: str, message: str) -> None:
        self.problems.append(GrammarProblem(line, rule, message))


def format_number(value: float) -> str:
    """The shortest form of a number: ``3`` for 3.0, ``0.55``, ``-0.57``, positional, never ``-0``."""
    if isinstance(value, int):  # bool too: 1 / 0
        return str(int(value))
    if not math.isfinite(value):
        raise ValueError(f"{value!r} has no IR form")
    if value == int(value):
        return str(int(value))
    text = format(Decimal(repr(value)), "f")
    return text.rstrip("0").rstrip(".") if "." in text else text


def _check_number(text: str, line: int, st: _State | None) -> bool:
    """Whether ``text`` is a number in shortest form (else a ``number`` problem, when ``st`` is given)."""
    ok = bool(_NUMBER.fullmatch(text)) and text != "-0"
    shortest = format_number(float(text)) if ok and "." in text else text
    if st is not None and (not ok or shortest != text):
        st.add(line, "number", f"{text!r} should be written {shortest}" if ok else f"{text!r} is not a number in shortest form")
    return ok and shortest == text


class _Malformed(Exception):
    """A PARAMS value or an EXPR outside the grammar."""


class _ValueParser:
    """Recursive descent over the tokens of one PARAMS value; problems go to the state, bad structure aborts."""

    def __init__(self, text: str, line: int, st: _State):
        self.text, self.line, self.st, self.pos = text, line, st, 0
        self.tokens: list[str] = _VALUE_TOKEN.findall(text)

    def parse(self) -> Value | None:
        try:
            if "".join(self.tokens) != self.text:
                raise _Malformed("an unclosed quote")
            value = self._value()
            if self.pos != len(self.tokens):
                raise _Malformed(f"unexpected {self.tokens[self.pos]!r}")
            return value
        except _Malformed as exc:
            self.st.add(self.line, "value", f"malformed value {self.text!r}: {exc}")
            return None

    def _take(self) -> str:
        self.pos += 1
        return self.tokens[self.pos - 1] if self.pos <= len(self.tokens) else ""

    def _value(self) -> Value:
        token = self._take()
        if token in ("[", "{"):
            return self._sequence("]" if token == "[" else "}")
        if token[:1] in ("'", '"'):
            content = token[1:-1]
            rule = "through" if content.lower() == "through" else "bare-string"
            self.st.add(self.line, rule, f"{token} is written {'THROUGH' if rule == 'through' else content}")
            return "THROUGH" if rule == "through" else content
        if token in ("", "]", "}", ",", ":"):
            raise _Malformed(f"a value expected, not {token or 'the end'!r}")
        return self._atom(token)

    def _sequence(self, close: str) -> Value:
        """A list ``[v,...]`` or a dict ``{k:v,...}`` (its opening bracket taken)."""
        items: list[Value] = []
        keys: list[str] = []
        while self.tokens[self.pos:self.pos + 1] != [close]:
            if items and self._take() != ",":
                raise _Malformed(f"',' or {close!r} expected")
            if close == "}":
                keys.append(self._take())
                if not _NAME.fullmatch(keys[-1]) or self._take() != ":":
                    raise _Malformed(f"a dict entry key:value expected at {keys[-1]!r}")
                if keys[-1] in keys[:-1] or keys[-1] < max(keys[:-1], default=""):
                    self.st.add(self.line, "dict-order", f"dict key {keys[-1]!r} out of alphabetical order or repeated")
            items.append(self._value())
        self.pos += 1
        return dict(zip(keys, items)) if close == "}" else items

    def _atom(self, atom: str) -> Value:
        if atom.startswith(("@", "-@")):
            name = atom.split("@", 1)[1]
            if not _NAME.fullmatch(name):
                raise _Malformed(f"parameter reference {atom!r} (no arithmetic inside calls)")
            if name not in self.st.declared:
                self.st.add(self.line, "param-ref", f"@{name} names no declared PARAM")
            return atom
        if _NUMBER_LIKE.match(atom):
            if not _check_number(atom, self.line, self.st):
                return atom
            return float(atom) if "." in atom else int(atom)
        if not _WORD.fullmatch(atom):
            raise _Malformed(f"{atom!r}")
        if atom in ("True", "False", "true", "false"):
            self.st.add(self.line, "value-bool", f"boolean {atom} is written {1 if atom.lower() == 'true' else 0}")
        elif atom.lower() == "through" and atom != "THROUGH":
            self.st.add(self.line, "through", f"{atom} is written THROUGH")
        return atom


_EXPR_NODES = (ast.Expression, ast.BinOp, ast.UnaryOp, ast.Name, ast.Constant, ast.Call, ast.Load, ast.Add, ast.Sub,
               ast.Mult, ast.Div, ast.USub)


def _parse_expr(expr: str) -> tuple[ast.Expression, list[str]]:
    """The tree of an EXPR and the names it reads; raises :class:`_Malformed` outside the grammar."""
    if not _EXPR_CHARS.fullmatch(expr):
        raise _Malformed("characters outside names, numbers, + - * / ( ) ,")
    try:
        tree = ast.parse(expr, mode="eval")
    except SyntaxError as exc:
        raise _Malformed("not an expression") from exc
    names = []
    for node in ast.walk(tree):
        if not isinstance(node, _EXPR_NODES) or (isinstance(node, ast.Constant) and type(node.value) not in (int, float)):
            raise _Malformed(f"{type(node).__name__} is outside the grammar")
        if isinstance(node, ast.Call):
            if not isinstance(node.func, ast.Name) or node.func.id not in ("min", "max") or len(node.args) < 2 \
                    or node.keywords:
                raise _Malformed("the only calls are min(a,b,...) and max(a,b,...)")
        elif isinstance(node, ast.Name) and not any(isinstance(n, ast.Call) and n.func is node for n in ast.walk(tree)):
            names.append(node.id)
    return tree, names


def _check_exprs(st: _State) -> None:
    values = {name: float(value) for name, (_, value, _) in st.params.items() if _check_number(value, 0, None)}
    graph: dict[str, list[str]] = {}
    for name, (line, value, expr) in st.params.items():
        if expr is None:
            continue
        try:
            tree, names = _parse_expr(expr)
        except _Malformed as exc:
            st.add(line, "expr-syntax", f"EXPR {expr!r} of {name}: {exc}")
            continue
        graph[name] = names
        # numbers inside an EXPR are the program's expression text (spaces removed): `max(2.0,height*0.088)` is real
        unknown = [n for n in names if n not in st.declared]
        for n in unknown:
            st.add(line, "expr-name", f"EXPR of {name} names {n!r}, not a declared PARAM")
        try:  # the tree holds only the nodes of _EXPR_NODES: safe to evaluate
            result = float(eval(compile(tree, "<EXPR>", "eval"), {"__builtins__": {}, "min": min, "max": max}, values))
        except (ArithmeticError, NameError, TypeError):
            continue
        decimals = len(value.partition(".")[2])  # the written value may be rounded to its digits
        if not unknown and name in values and abs(float(value) - result) > 0.5 * 10.0 ** -decimals + 1e-9 * abs(result):
            st.add(line, "expr-value", f"{name} is {value} but its EXPR {expr} gives {format_number(result)}")
    _check_cycles(graph, st)


def _check_cycles(graph: dict[str, list[str]], st: _State) -> None:
    for start in graph:
        seen, pending = set(), list(graph[start])
        while pending and start not in seen:
            name = pending.pop()
            pending.extend(graph.get(name, []) if name not in seen else [])
            seen.add(name)
        if start in seen:
            st.add(st.params[start][0], "expr-cycle", f"the EXPR of {start} depends on {start}")


def _check_header(tokens: list[str], line: int, st: _State) -> None:
    shape = len(tokens) == 8 and [tokens[i] for i in (0, 2, 4, 5, 6)] == ["PART", "CAT", "UNITS", "mm", "SEED"]
    if not shape:
        st.add(line, "header", f"the header is not PART <sample_id> CAT <category> UNITS mm SEED <int>: {' '.join(tokens)!r}")
    elif not _SAMPLE.fullmatch(tokens[1]) or not _NAME.fullmatch(tokens[3]) or not _SEED.fullmatch(tokens[7]):
        st.add(line, "header", f"malformed sample id {tokens[1]!r}, category {tokens[3]!r} or seed {tokens[7]!r}")


def _check_param(tokens: list[str], line: int, st: _State) -> None:
    if len(tokens) < 3:
        st.add(line, "param-syntax", "a PARAM line needs a name and a value")
        return
    name, value, rest = tokens[1], tokens[2], tokens[3:]
    if name in st.seen_params:
        st.add(line, "param-duplicate", f"PARAM {name} is declared twice")
        return
    st.seen_params.add(name)
    if name < st.last_param:
        st.add(line, "param-order", f"PARAM {name} comes after {st.last_param} (alphabetical order)")
    st.last_param = max(st.last_param, name)
    if "MIN" not in rest or "MAX" not in rest:
        st.add(line, "param-bounds", f"PARAM {name} lacks {'MIN' if 'MIN' not in rest else 'MAX'}")
    elif not (rest[:1] == ["MIN"] and rest[2:3] == ["MAX"] and (
            (len(rest) == 6 and rest[4] == "SEM") or (len(rest) == 8 and rest[4] == "EXPR" and rest[6] == "SEM"))):
        st.add(line, "param-syntax", f"PARAM {name}: fields are not MIN <v> MAX <v> [EXPR <e>] SEM <sem>")
    elif not _NAME.fullmatch(name):
        st.add(line, "param-syntax", f"parameter name {name!r} is not a lowercase snake word")
    else:
        numbers_ok = all([_check_number(text, line, st) for text in (value, rest[1], rest[3])])
        if not _NAME.fullmatch(rest[-1]):
            st.add(line, "sem", f"semantic type {rest[-1]!r} is not a lowercase snake word")
        if numbers_ok and not float(rest[1]) <= float(value) <= float(rest[3]):
            st.add(line, "param-range", f"{name} = {value} is outside [{rest[1]}, {rest[3]}]")
        st.params[name] = (line, value, rest[5] if len(rest) == 8 else None)


def _split_keywords(rest: list[str], line: int, st: _State) -> dict[str, list[str]]:
    """``{DEP|TARGET|PARAMS: its fields}``, rejoining a field a space split (``a, b``, ``[1, 2]``: list-spacing)."""
    parts: dict[str, list[str]] = {}
    pos, last = 0, -1
    while pos < len(rest):
        keyword, pos = rest[pos], pos + 1
        if keyword not in KEYWORDS:
            st.add(line, "f-syntax", f"unexpected {keyword!r} where DEP, TARGET or PARAMS belongs")
            break
        if keyword in parts or KEYWORDS.index(keyword) < last:
            st.add(line, "f-keyword-order", f"{keyword} out of the order DEP, TARGET, PARAMS (or repeated)")
        last, items = max(last, KEYWORDS.index(keyword)), list[str]()
        while pos < len(rest) and rest[pos] not in KEYWORDS and (keyword == "PARAMS" or not items):
            text, pos = rest[pos], pos + 1
            while pos < len(rest) and rest[pos] not in KEYWORDS and (
                    text.endswith(",") or text.count("[") > text.count("]") or text.count("{") > text.count("}")):
                st.add(line, "list-spacing", f"a space inside {text + ' ' + rest[pos]!r}")
                text, pos = text + rest[pos], pos + 1
            items.append(text)
        if not items:
            st.add(line, "f-syntax", f"{keyword} without a value")
        parts.setdefault(keyword, items)
    return parts


def _check_id(fid: str, op: str, line: int, st: _State) -> None:
    match = _ID.fullmatch(fid)
    if not match:
        st.add(line, "id-format", f"id {fid!r} is not <base>_NNN (three digits)")
        return
    base, number = match.group(1), int(match.group(2))
    expected = st.counters.get(base, 0) + 1
    if fid in st.features or number != expected:
        st.add(line, "id-counter", f"id {fid}: the {base} counter expects {base}_{expected:03d}")
    st.counters[base] = max(number, st.counters.get(base, 0))
    want = OPS[op].base if op in OPS else op[3:].lower()
    if _TOKEN.fullmatch(op) and base != want:
        st.add(line, "id-base", f"id {fid}: the id base of {op} is {want!r}")


def _check_role(op: str, role: str, line: int, st: _State) -> None:
    """The seven roles; a table op's own; box/cylinder primary_body iff no earlier line made a solid."""
    want = OPS[op].role if op in OPS else role
    if want == FIRST_SOLID:
        want = "secondary_feature" if st.solid_seen else "primary_body"
    if role not in ROLES:
        st.add(line, "role", f"ROLE {role!r} is not one of {', '.join(ROLES)}")
    elif role != want:
        st.add(line, "op-role", f"the role of {op} is {want}{' (the first solid)' * (op in ('OP_BOX', 'OP_CYLINDER'))}")


def _check_refs(parts: dict[str, list[str]], line: int, st: _State) -> tuple[list[str], list[tuple[str, str]]]:
    """DEP ids and TARGET refs ``(id, selector)`` (no refs where a TARGET ref is faulty)."""
    deps = "".join(parts.get("DEP", [])).split(",") if parts.get("DEP") else []
    for i, fid in enumerate(deps):
        if not _NAME.fullmatch(fid) or fid in deps[:i]:
            st.add(line, "dep", f"DEP {','.join(deps)!r}: {'repeated' if fid in deps[:i] else 'malformed'} id {fid!r}")
        elif fid not in st.features:
            st.add(line, "dep-ref", f"DEP {fid} is not defined on an earlier F line")
    text, refs, problems = "".join(parts.get("TARGET", [])), [], len(st.problems)
    for ref in text.split(",") if text else []:
        fid, dot, selector = ref.partition(".")
        if not _NAME.fullmatch(fid) or (dot and selector not in SELECTORS):
            st.add(line, "target", f"TARGET ref {ref!r} is not <id> or <id>.{'|'.join(SELECTORS)}")
        elif fid not in st.features:
            st.add(line, "target-ref", f"TARGET {fid} is not defined on an earlier F line")
        elif fid not in deps:
            st.add(line, "target-dep", f"TARGET {fid} is not in DEP")
        refs.append((fid, selector))
    if len(refs) > 2:
        st.add(line, "target", f"TARGET {text!r} has more than two refs")
    return deps, refs if len(st.problems) == problems else []


def _family(selector: str) -> str:
    """A named selector as the table's shapes see it: any face name is a face, any edge name is edges (chosen)."""
    if selector.endswith("_face"):
        return "top_face"
    if selector.endswith("_edges") and selector != "pocket_edges":
        return "top_outer_edges"
    return selector


def _check_shape(op: str, parts: dict[str, list[str]], refs: list[tuple[str, str]], line: int, st: _State) -> None:
    spec = OPS.get(op)
    if spec is None:
        return
    forms = _SHAPES[spec.shape]
    for keyword, wanted in (("DEP", spec.shape != "none"), ("TARGET", bool(forms)), ("PARAMS", not spec.no_params)):
        if keyword in parts and not wanted and keyword == "PARAMS":
            continue  # cadforge's extension keywords (a ruled loft) may give a PARAMS-less table op its PARAMS (chosen)
        if keyword == "DEP" and keyword in parts and not wanted and op == "OP_SKETCH" and "plane=" in " ".join(parts.get("PARAMS", [])):
            continue  # a sketch drawn on a workplane feature (cadforge's plane=) consumes it
        if keyword in parts and not wanted:
            st.add(line, "op-keywords", f"{op} carries no {keyword}")
        elif keyword not in parts and wanted and (keyword != "PARAMS" or spec.params):
            st.add(line, "op-keywords", f"{op} needs {keyword}")
    form = tuple(f"{st.features.get(fid)}.{_family(selector)}" for fid, selector in refs)
    if forms and refs and form not in forms:
        accepted = " or ".join(",".join(f) for f in forms)
        st.add(line, "target-kind", f"TARGET of {op} is {','.join(form)}, expected {accepted}")


def _check_params(parts: dict[str, list[str]], line: int, st: _State) -> dict[str, Value | None]:
    result: dict[str, Value | None] = {}
    for entry in parts.get("PARAMS", []):
        key, eq, raw = entry.partition("=")
        if not eq or not _NAME.fullmatch(key) or not raw:
            st.add(line, "params-syntax", f"PARAMS entry {entry!r} is not key=value")
        elif key in result:
            st.add(line, "params-duplicate", f"PARAMS key {key} appears twice")
        else:
            if key < max(result, default=""):
                st.add(line, "params-order", f"PARAMS key {key} comes after {max(result)} (alphabetical order)")
            result[key] = _ValueParser(raw, line, st).parse()
    return result


def _check_op_params(op: str, params: dict[str, Value | None], line: int, st: _State) -> None:
    for key in RESERVED_KEYS:
        if key in params:
            st.add(line, "op-params", f"{key} is never a PARAMS key")
    spec = OPS.get(op)
    if spec is None or not params:  # no PARAMS at all: op-keywords says so
        return
    required = list(spec.params) + list(SKETCH_KEYS.get(str(params.get("profile_type")), ()) if op == "OP_SKETCH" else ())
    if op == "OP_SKETCH" and params.get("profile_type", "polygon") not in SKETCH_KEYS:
        st.add(line, "op-params", f"profile_type of OP_SKETCH is one of {', '.join(SKETCH_KEYS)}")
    if op in ("OP_FACE_EXTRUDE_ADD", "OP_FACE_EXTRUDE_CUT"):
        operation = "join" if op.endswith("ADD") else "cut"
        if params.get("operation", operation) != operation:
            st.add(line, "op-params", f"operation of {op} is {operation}")
        required += [] if "height" in params or "depth" in params else ["height"]
    missing = [key for key in required if key not in params]
    if missing:
        st.add(line, "op-params", f"{op} lacks PARAMS {', '.join(missing)}")
    for count, positions in (("count", "positions"), ("hole_count", "hole_positions")):
        listed, number = params.get(positions), params.get(count)
        if count in spec.params and isinstance(listed, list) and isinstance(number, int) and number != len(listed):
            st.add(line, "hole-count", f"{count}={number} but {positions} lists {len(listed)}")


def _check_feature(tokens: list[str], line: int, st: _State) -> None:
    if len(tokens) < 7 or tokens[3] != "SEM" or tokens[5] != "ROLE":
        st.add(line, "f-syntax", "an F line starts F <id> OP_<TOKEN> SEM <sem> ROLE <role>")
        return
    fid, op, sem, role = tokens[1], tokens[2], tokens[4], tokens[6]
    parts = _split_keywords(tokens[7:], line, st)
    if not _TOKEN.fullmatch(op):
        st.add(line, "op-token", f"{op!r} is not OP_<TOKEN>")
    _check_id(fid, op, line, st)
    if not _NAME.fullmatch(sem):
        st.add(line, "sem", f"semantic type {sem!r} is not a lowercase snake word")
    _check_role(op, role, line, st)
    deps, refs = _check_refs(parts, line, st)
    _check_shape(op, parts, refs, line, st)
    _check_op_params(op, _check_params(parts, line, st), line, st)
    moved = op in ("OP_TRANSLATE", "OP_MIRROR") and bool(deps) and all(st.features.get(d) == "profile" for d in deps)
    profile = op in PROFILE_OPS or (op not in OPS and role == "profile_definition") or moved
    st.features.setdefault(fid, "profile" if profile else "solid")  # a sketch, or a sketch moved (a loft's profiles)
    st.solid_seen = st.solid_seen or not profile


def _lines(text: str, st: _State) -> list[str]:
    if not text.endswith("\n"):
        st.add(text.count("\n") + 1, "end", "the file does not end with a newline")
    lines = (text[:-1] if text.endswith("\n") else text).split("\n")
    if len(lines) > 1 and not lines[-1].strip():
        st.add(len(lines), "end", "blank lines after END (a single newline ends the file)")
        while len(lines) > 1 and not lines[-1].strip():
            lines.pop()
    return lines


def check_ir(text: str) -> list[GrammarProblem]:
    """Every problem of a training IR against the real grammar, in line order (none: it conforms)."""
    st = _State({line.split()[1] for line in text.split("\n") if line.split()[:1] == ["PARAM"] and len(line.split()) > 1})
    in_features, end_line = False, 0
    for number, line in enumerate(_lines(text, st), 1):
        if not line.strip():
            st.add(number, "blank-line", "blank line")
            continue
        if line != line.rstrip():
            st.add(number, "trailing-space", "trailing whitespace")
        if "\t" in line.rstrip() or "  " in line.rstrip() or line.startswith(" "):
            st.add(number, "spacing", "fields are separated by single spaces")
        tokens = line.split()
        if end_line:
            st.add(number, "end", f"{tokens[0]} after END")
        if number == 1:
            _check_header(tokens, number, st)
        if tokens[0] == "PART":
            if number > 1:
                st.add(number, "line-order", "PART is the first line, and only it")
        elif tokens[0] == "PARAM":
            if in_features:
                st.add(number, "line-order", "a PARAM line after an F line")
            _check_param(tokens, number, st)
        elif tokens[0] == "F":
            in_features = True
            _check_feature(tokens, number, st)
        elif tokens[0] == "END":
            if len(tokens) > 1 or not (in_features or end_line):
                st.add(number, "end" if len(tokens) > 1 else "line-order", "END alone on its line, after an F line")
            end_line = end_line or number
        else:
            st.add(number, "line-kind", f"a line starting {tokens[0]!r}")
    if not end_line:
        st.add(number, "end", "the IR does not end with END")
    _check_exprs(st)
    return sorted(st.problems, key=lambda p: p.line)


def assert_ir(text: str) -> None:
    """Raise :class:`FormatError` (with the line) on the first problem of :func:`check_ir`."""
    problems = check_ir(text)
    if problems:
        raise FormatError(f"[{problems[0].rule}] {problems[0].message}", line=problems[0].line)
