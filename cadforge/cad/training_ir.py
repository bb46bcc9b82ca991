"""Reading the training IR (the real FllumaOne-100K grammar) back into a feature tree.

:func:`cadforge.cad.render.tree_to_ir` writes the IR (its docstring states the grammar);
:mod:`cadforge.cad.ir_grammar` checks it strictly; :func:`ir_to_tree` reads it back through the
same checked operation calls a program makes. A real IR declares parameters alphabetically, so an
``EXPR`` may name a parameter declared after it.

The IR does not carry a feature's ``name=`` or its program variable: the tree read from an IR
names each feature by its id and binds it to the canonical variable (``holes``, ``join_2``).
PARAMS the operation's IR writes on its own (``ir_fixed`` such as ``profile_type``, and
``ir_extra`` such as a hole pattern's ``count`` when it equals the computed value) are dropped.
"""

from __future__ import annotations

import re
from typing import Any

from cadforge.cad.expressions import parse_expression
from cadforge.cad.feature_tree import add_feature, part_shell
from cadforge.cad.ir_grammar import SELECTORS
from cadforge.cad.part import SCHEMA_VERSION
from cadforge.cad.registry import (
    ROLES,
    Count,
    FeatureList,
    Flag,
    IntList,
    OpSpec,
    PlaneRef,
)
from cadforge.cad.vocabulary import BY_TOKEN, OPERATIONS
from cadforge.errors import FormatError

KEYWORDS = ("PART", "CAT", "UNITS", "SEED", "PARAM", "MIN", "MAX", "EXPR", "SEM", "F", "ROLE", "DEP", "TARGET", "PARAMS", "END")
_NUMBER = re.compile(r"^-?\d+(\.\d+)?$")


# values -----------------------------------------------------------------------------------------
def _split_top(text: str, line: int) -> list[str]:
    items, depth, start = [], 0, 0
    for i, ch in enumerate(text):
        if ch in "[{":
            depth += 1
        elif ch in "]}":
            depth -= 1
            if depth < 0:
                raise FormatError(f"unbalanced brackets in {text!r}", line=line)
        elif ch == "," and depth == 0:
            items.append(text[start:i])
            start = i + 1
    if depth:
        raise FormatError(f"unbalanced brackets in {text!r}", line=line)
    items.append(text[start:])
    return items


def parse_value(text: str, line: int) -> Any:
    """One PARAMS value as stored JSON (numbers stay as written: ints and floats)."""
    if text.startswith("[") and text.endswith("]"):
        inner = text[1:-1]
        return [] if not inner else [parse_value(t, line) for t in _split_top(inner, line)]
    if text.startswith("{") and text.endswith("}"):
        out: dict[str, Any] = {}
        for item in _split_top(text[1:-1], line) if text[1:-1] else []:
            key, sep, raw = item.partition(":")
            if not sep:
                raise FormatError(f"malformed dict entry {item!r}", line=line)
            out[key] = parse_value(raw, line)
        return out
    if _NUMBER.match(text):
        return float(text) if "." in text else int(text)
    if text.startswith("-@"):
        return {"neg": text[2:]}
    if text.startswith("@"):
        return {"param": text[1:]}
    if text == "THROUGH":
        return "through"
    if text == "None":
        return None
    if not re.fullmatch(r"[A-Za-z0-9_.\-]+", text):
        raise FormatError(f"malformed value {text!r}", line=line)
    return text


def _coerce(value: Any, kind: Any) -> Any:
    """A parsed value in the stored form its argument kind records (floats for lengths, bools for flags)."""
    if isinstance(value, list):
        return [_coerce(v, kind) for v in value]
    if isinstance(value, bool) or value is None or isinstance(value, dict):
        return value
    if isinstance(kind, Flag) and value in (0, 1):
        return bool(value)
    if isinstance(value, (int, float)):
        return int(value) if isinstance(kind, (Count, IntList)) else float(value)
    if isinstance(kind, PlaneRef) and value not in PlaneRef.NAMES:
        return {"ref": value}
    return value


# records ----------------------------------------------------------------------------------------
def _fields(fields: list[str], start: int, keywords: tuple[str, ...], line: int) -> dict[str, list[str]]:
    out: dict[str, list[str]] = {}
    current = None
    for tok in fields[start:]:
        if tok in keywords and tok not in out:
            current = tok
            out[tok] = []
        elif current is None:
            raise FormatError(f"unexpected {tok!r}", line=line)
        else:
            out[current].append(tok)
    return out


def _header(text: str) -> dict[str, Any]:
    f = text.split(" ")
    if len(f) != 8 or f[0] != "PART" or f[2] != "CAT" or f[4] != "UNITS" or f[6] != "SEED" or not f[7].lstrip("-").isdigit():
        raise FormatError("the first line must be PART <sample_id> CAT <category> UNITS <units> SEED <int>", line=1)
    return {"sample_id": f[1], "category": f[3], "units": f[5], "seed": int(f[7])}


def _number(text: str, line: int) -> int | float:
    if not _NUMBER.match(text):
        raise FormatError(f"{text!r} is not a number", line=line)
    return float(text) if "." in text else int(text)


def _param(fields: list[str], line: int) -> dict[str, Any]:
    if len(fields) < 3:
        raise FormatError("PARAM <name> <value> MIN <v> MAX <v> [EXPR <e>] SEM <type>", line=line)
    parts = _fields(fields, 3, ("MIN", "MAX", "EXPR", "SEM"), line)
    if "SEM" not in parts or len(parts["SEM"]) != 1 or any(len(v) != 1 for v in parts.values()):
        raise FormatError(f"PARAM {fields[1]}: malformed (each of MIN, MAX, EXPR, SEM takes one value; SEM is required)", line=line)
    expression = None
    if "EXPR" in parts:
        try:
            expression = parse_expression(parts["EXPR"][0]).to_source()
        except FormatError as exc:
            raise FormatError(f"PARAM {fields[1]}: {exc}", line=line) from None
    return {"name": fields[1], "value": _number(fields[2], line),
            "min": _number(parts["MIN"][0], line) if "MIN" in parts else None,
            "max": _number(parts["MAX"][0], line) if "MAX" in parts else None,
            "expression": expression, "semantic_type": parts["SEM"][0]}


def _spec_for(token: str, params: dict[str, Any], line: int) -> OpSpec:
    specs = BY_TOKEN.get(token)
    if not specs:
        raise FormatError(f"unknown op token {token}", line=line)
    for spec in specs:
        if all(params.get(k) == v for k, v in spec.ir_fixed.items()):
            return spec
    raise FormatError(f"{token}: no operation writes PARAMS {', '.join(f'{k}={params.get(k)}' for k in specs[0].ir_fixed)}", line=line)


def _feature(fields: list[str], line: int) -> dict[str, Any]:
    if len(fields) < 7 or fields[3] != "SEM" or fields[5] != "ROLE":
        raise FormatError("F <id> OP_<TOKEN> SEM <type> ROLE <role> [DEP ...] [TARGET ...] [PARAMS ...]", line=line)
    if fields[6] not in ROLES:
        raise FormatError(f"unknown role {fields[6]!r}", line=line)
    parts = _fields(fields, 7, ("DEP", "TARGET", "PARAMS"), line)
    deps = parts["DEP"][0].split(",") if parts.get("DEP") else []
    target = parts["TARGET"][0].split(",") if parts.get("TARGET") else []
    raw: dict[str, Any] = {}
    for entry in parts.get("PARAMS", []):
        key, sep, value = entry.partition("=")
        if not sep:
            raise FormatError(f"PARAMS entry {entry!r} is not key=value", line=line)
        raw[key] = parse_value(value, line)
    spec = _spec_for(fields[2], raw, line)
    args = _args(spec, raw, deps, target, line)
    return {"id": fields[1], "op": fields[2], "method": spec.method, "name": fields[1], "semantic_type": fields[4],
            "role": fields[6], "variable": "", "args": args, "deps": deps, "target": target}


def _ref(text: str, line: int) -> dict[str, Any]:
    ref, _, selector = text.partition(".")
    if selector and selector not in SELECTORS:
        raise FormatError(f"unknown selector {text!r}", line=line)
    return {"ref": ref, "select": selector} if selector else {"ref": ref}


def _args(spec: OpSpec, raw: dict[str, Any], deps: list[str], target: list[str], line: int) -> dict[str, Any]:
    args = {a.name: _coerce(raw[a.name], a.kind) for a in spec.args if a.kind.place == "params" and a.name in raw}
    _refs(spec, args, deps, target, line)
    extra = spec.ir_extra(args) if spec.ir_extra else {}
    unknown = set(raw) - {a.name for a in spec.args} - set(spec.ir_fixed) - set(extra)
    if unknown:
        raise FormatError(f"{spec.token}: unknown PARAMS {', '.join(sorted(unknown))}", line=line)
    if spec.ir_extra is not None:  # what the IR writes on its own when a call leaves it out is not a passed argument
        for key in [k for k in args if any(a.name == k and a.kind.place == "params" for a in spec.args)]:
            try:
                computed = spec.ir_extra({k: v for k, v in args.items() if k != key})
            except (KeyError, TypeError):  # the extra is computed from this very argument (a count from positions)
                continue
            if key in computed and args[key] == _coerce(computed[key], spec.arg(key).kind):
                del args[key]
    return {a.name: args[a.name] for a in spec.args if a.name in args}


def _refs(spec: OpSpec, args: dict[str, Any], deps: list[str], target: list[str], line: int) -> None:
    """Put the TARGET refs (sketches first, as the writer orders them) and the DEP-only refs into ``args``."""
    target_args = [a for a in spec.args if a.kind.place == "target"]
    ordered = sorted(target_args, key=lambda a: 0 if getattr(a.kind, "kinds", ()) == ("sketch",) else 1)
    refs = list(target)
    for arg in ordered:
        if refs:
            args[arg.name] = _ref(refs.pop(0), line)
    if refs:
        raise FormatError(f"{spec.token}: TARGET has more refs than {spec.method} takes", line=line)
    rest = [d for d in deps if d not in {t.split(".")[0] for t in target}]
    for arg in (a for a in spec.args if a.kind.place == "dep"):
        if isinstance(arg.kind, FeatureList):
            args[arg.name], rest = [{"ref": d} for d in rest], []
        elif rest:
            args[arg.name] = {"ref": rest.pop(0)}


def ir_to_tree(text: str) -> dict[str, Any]:
    """Parse a training IR into a feature tree (checked by replaying its calls).

    Raises:
        FormatError: a malformed line (with its number) or a construction that does not check.
    """
    lines = text.split("\n")
    if lines and lines[-1] == "":
        lines.pop()
    if not lines:
        raise FormatError("empty IR", line=1)
    header = _header(lines[0])
    parameters: list[dict[str, Any]] = []
    features: list[tuple[int, dict[str, Any]]] = []
    ended = False
    for n, text_line in enumerate(lines[1:], start=2):
        fields = text_line.split(" ")
        if ended:
            raise FormatError("text after END", line=n)
        if fields[0] == "PARAM":
            parameters.append(_param(fields, n))
        elif fields[0] == "F":
            features.append((n, _feature(fields, n)))
        elif text_line == "END":
            ended = True
        else:
            raise FormatError(f"unknown record {fields[0]!r}", line=n)
    if not ended:
        raise FormatError("missing END", line=len(lines) + 1)
    tree = {"schema_version": SCHEMA_VERSION, "part": header, "parameters": parameters, "features": [], "result": ""}
    part = part_shell(tree)
    for n, node in features:
        try:
            add_feature(part, node, f"line {n} ({node['id']})")
        except FormatError:
            raise
        except Exception as exc:
            raise FormatError(str(exc), line=n) from None
    return part.to_tree()


def tokenize_ir(text: str) -> list[str]:
    """Split an IR into model tokens: keywords, names, numbers, punctuation and ``<nl>``."""
    tokens: list[str] = []
    for line in text.splitlines():
        tokens += _TOKEN_RE.findall(line)
        tokens.append("<nl>")
    return tokens


_TOKEN_RE = re.compile(r"OP_[A-Z0-9_]+|[A-Za-z_][A-Za-z0-9_]*|\d+\.\d*|\d+|[\[\](){},=:@.+\-*/]")


def ir_vocabulary() -> list[str]:
    """The closed part of the IR vocabulary (names and numbers are open tokens)."""
    vocab = ["<nl>", "<num>", "<name>"] + list(KEYWORDS) + list(OPERATIONS) + list(ROLES) + list(SELECTORS)
    for spec in OPERATIONS.values():
        vocab += [a.name for a in spec.args] + list(spec.ir_fixed)
        for a in spec.args:
            vocab += list(getattr(a.kind, "options", ()))
    vocab += ["THROUGH", "None"] + list("[](){},=:@.+-*/")
    out: list[str] = []
    for tok in vocab:
        if tok not in out:
            out.append(tok)
    return out
