"""The training IR: a compact, line-based text form of the feature tree.

Grammar (one record per line, fields separated by single spaces)::

    PART <name> CAT <category> UNITS <units> SEED <int>
    PARAM <name> <value> [MIN <v>] [MAX <v>] [EXPR <expression>] SEM <semantic_type>
    F <id> OP_<NAME> SEM <label> ROLE <role> DEP <ids...|-> [ARGS <arg>=<value> ...]
    END

It extends the real dataset's grammar with the arguments on each ``F`` line (those that differ
from the operation's defaults), so an IR fully determines the construction and
``tree -> IR -> tree`` is the identity. :func:`cadforge.cad.render.tree_to_ir` writes it;
:func:`ir_to_tree` reads it back. Argument values:

* numbers ``12.5`` ``4``; parameters ``width``; expressions ``width/2-wall`` (no spaces);
* strings ``'XY'``; ``True`` ``False`` ``None``;
* features ``@base``; selectors ``@base.faces('>Z')`` ``@base.edges('|Z')``;
* lists and points ``[width,0]`` ``[[0,0],[a,0],[a,b]]`` ``[@s1,@s2]``.
"""

from __future__ import annotations

import ast
import re
from typing import Any

from cadforge.cad.expressions import Const, Name, parse_expression
from cadforge.cad.feature_tree import add_feature, part_shell
from cadforge.cad.parameters import SEMANTIC_TYPES
from cadforge.cad.part import SCHEMA_VERSION
from cadforge.cad.registry import ROLES
from cadforge.cad.vocabulary import OPERATIONS, feature_labels
from cadforge.errors import FormatError

KEYWORDS = ("PART", "CAT", "UNITS", "SEED", "PARAM", "MIN", "MAX", "EXPR", "SEM", "F", "ROLE", "DEP", "ARGS", "END")


# parsing ----------------------------------------------------------------------------------------
def _split_top(text: str, line: int) -> list[str]:
    items, depth, quote, start = [], 0, False, 0
    for i, ch in enumerate(text):
        if ch == "'":
            quote = not quote
        elif quote:
            continue
        elif ch in "[(":
            depth += 1
        elif ch in "])":
            depth -= 1
            if depth < 0:
                raise FormatError(f"unbalanced brackets in {text!r}", line=line)
        elif ch == "," and depth == 0:
            items.append(text[start:i])
            start = i + 1
    if depth or quote:
        raise FormatError(f"unbalanced brackets or quotes in {text!r}", line=line)
    items.append(text[start:])
    return items


_SEL_RE = re.compile(r"^@([A-Za-z_][A-Za-z0-9_]*)(?:\.(faces|edges)\('([^']*)'\))?$")


def _parse_value(text: str, params: set[str], line: int) -> Any:
    if not text:
        raise FormatError("empty argument value", line=line)
    if text.startswith("["):
        if not text.endswith("]"):
            raise FormatError(f"malformed list {text!r}", line=line)
        inner = text[1:-1]
        return [] if not inner else [_parse_value(t, params, line) for t in _split_top(inner, line)]
    if text.startswith("@"):
        m = _SEL_RE.match(text)
        if not m:
            raise FormatError(f"malformed feature reference {text!r}", line=line)
        ref, entity, selector = m.groups()
        return {"ref": ref, entity: selector} if entity else {"ref": ref}
    if text.startswith("'"):
        try:
            value = ast.literal_eval(text)
        except (ValueError, SyntaxError):
            raise FormatError(f"malformed string {text!r}", line=line) from None
        return value
    if text in ("True", "False", "None"):
        return {"True": True, "False": False, "None": None}[text]
    try:
        expr = parse_expression(text, known=dict.fromkeys(params))
    except FormatError as exc:
        raise FormatError(str(exc), line=line) from None
    if isinstance(expr, Const):
        return expr.value
    if isinstance(expr, Name):
        return {"param": expr.name}
    return {"expr": expr.to_text()}


def _number(text: str, line: int, what: str) -> int | float:
    try:
        value = ast.literal_eval(text)
    except (ValueError, SyntaxError):
        value = None
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise FormatError(f"{what} must be a number, got {text!r}", line=line)
    return value


def _expect(fields: list[str], i: int, keyword: str, line: int) -> None:
    if i >= len(fields) or fields[i] != keyword:
        got = fields[i] if i < len(fields) else "end of line"
        raise FormatError(f"expected {keyword}, got {got!r}", line=line)


def _header(line: str) -> dict[str, Any]:
    head = line.split(" ")
    if len(head) != 8 or head[0] != "PART" or head[2] != "CAT" or head[4] != "UNITS" or head[6] != "SEED":
        raise FormatError("first line must be 'PART <name> CAT <category> UNITS <units> SEED <int>'", line=1)
    seed = _number(head[7], 1, "SEED")
    return {"name": head[1], "category": head[3], "units": head[5], "seed": seed}


def _param_record(fields: list[str], n: int, names: set[str]) -> dict[str, Any]:
    """A ``PARAM`` line as a tree parameter (its expression may name the earlier ones)."""
    if len(fields) < 5:
        raise FormatError("PARAM needs a name, a value and SEM <type>", line=n)
    p: dict[str, Any] = {"name": fields[1], "value": _number(fields[2], n, "PARAM value"), "min": None, "max": None,
                         "semantic_type": None, "expr": None}
    i = 3
    for key in ("MIN", "MAX"):
        if i < len(fields) and fields[i] == key:
            p[key.lower()] = _number(fields[i + 1] if i + 1 < len(fields) else "", n, key)
            i += 2
    if i < len(fields) and fields[i] == "EXPR":
        try:
            p["expr"] = parse_expression(fields[i + 1], known=dict.fromkeys(names)).to_text()
        except (FormatError, IndexError) as exc:
            raise FormatError(f"bad EXPR: {exc}", line=n) from None
        i += 2
    _expect(fields, i, "SEM", n)
    if i + 2 != len(fields):
        raise FormatError("PARAM line must end with SEM <semantic_type>", line=n)
    p["semantic_type"] = fields[i + 1]
    return p


def _feature_record(fields: list[str], n: int, names: set[str]) -> dict[str, Any]:
    """An ``F`` line as a tree node (arguments as given; defaults are filled in by the Part API)."""
    if len(fields) < 9:
        raise FormatError("F line needs: F <id> OP_<X> SEM <label> ROLE <role> DEP <ids|->", line=n)
    _expect(fields, 3, "SEM", n)
    _expect(fields, 5, "ROLE", n)
    _expect(fields, 7, "DEP", n)
    deps: list[str] = []
    i = 8
    while i < len(fields) and fields[i] != "ARGS":
        if fields[i] != "-":
            deps.append(fields[i])
        i += 1
    if fields[2] not in OPERATIONS:
        raise FormatError(f"unknown operation {fields[2]!r}", line=n)
    given: dict[str, Any] = {}
    for item in fields[i + 1:]:
        key, sep, value = item.partition("=")
        if not sep:
            raise FormatError(f"argument {item!r} is not name=value", line=n)
        if key in given:
            raise FormatError(f"argument {key!r} given twice", line=n)
        given[key] = _parse_value(value, names, n)
    return {"id": fields[1], "op": fields[2], "label": fields[4], "role": fields[6], "args": given, "deps": deps}


def _check_through_part(tree: dict[str, Any], features: list[tuple[int, dict[str, Any]]]) -> dict[str, Any]:
    """Load the parsed records as a Part (defaults, deps and selectors checked and filled in); its tree."""
    try:
        part = part_shell(tree)
    except FormatError:
        raise
    except Exception as exc:
        raise FormatError(str(exc), line=2) from None
    for n, node in features:
        try:
            add_feature(part, node, f"F {node['id']}")
        except Exception as exc:
            raise FormatError(str(exc), line=n) from None
    return part.to_tree()


def ir_to_tree(text: str) -> dict[str, Any]:
    """Parse a training IR into a feature tree, then check it by loading it as a Part.

    Raises:
        FormatError: malformed IR, naming the line.
        CadforgeError: a semantic problem (unknown operation, bad argument, ...), naming the feature.
    """
    raw = text.split("\n")
    if raw and raw[-1] == "":
        raw.pop()
    if not raw:
        raise FormatError("empty IR", line=1)
    tree: dict[str, Any] = {"schema_version": SCHEMA_VERSION, "part": _header(raw[0]),
                            "parameters": [], "features": [], "result": ""}
    features: list[tuple[int, dict[str, Any]]] = []
    names: set[str] = set()
    ended = False
    for n, line_text in enumerate(raw[1:], start=2):
        if ended:
            raise FormatError("text after END", line=n)
        fields = line_text.split(" ")
        if fields[0] == "END" and len(fields) == 1:
            ended = True
        elif fields[0] == "PARAM":
            param = _param_record(fields, n, names)
            names.add(param["name"])
            tree["parameters"].append(param)
        elif fields[0] == "F":
            features.append((n, _feature_record(fields, n, names)))
        else:
            raise FormatError(f"unknown record {fields[0]!r}", line=n)
    if not ended:
        raise FormatError("missing END", line=len(raw) + 1)
    return _check_through_part(tree, features)


def tokenize_ir(text: str) -> list[str]:
    """Split an IR into model tokens: keywords, names, numbers, strings, punctuation and ``<nl>``."""
    tokens: list[str] = []
    for line in text.splitlines():
        tokens += _TOKEN_RE.findall(line)
        tokens.append("<nl>")
    return tokens


_TOKEN_RE = re.compile(r"OP_[A-Z0-9_]+|[A-Za-z_][A-Za-z0-9_]*|\d+\.\d*(?:e[-+]?\d+)?|\d+(?:e[-+]?\d+)?|'[^']*'|[\[\](),=@.+\-*/]")


def ir_vocabulary() -> list[str]:
    """The closed part of the IR vocabulary (names and numbers are open tokens)."""
    vocab = ["<nl>", "<num>", "<name>"] + list(KEYWORDS) + list(OPERATIONS)
    vocab += feature_labels() + list(ROLES) + list(SEMANTIC_TYPES)
    for spec in OPERATIONS.values():
        vocab += [a.name for a in spec.args]
        for a in spec.args:
            vocab += [repr(o) for o in getattr(a.kind, "options", ())]
    vocab += ["faces", "edges", "True", "False", "None", "'XY'", "'XZ'", "'YZ'"]
    vocab += list("[](),=@.+-*/")
    out: list[str] = []
    for tok in vocab:
        if tok not in out:
            out.append(tok)
    return out
