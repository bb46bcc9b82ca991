"""Program metrics, read from the syntax tree (nothing is executed).

* ``code_similarity``: :class:`difflib.SequenceMatcher` ratio on the raw program strings
  (default arguments, prediction first), with bounded work: texts are clipped to
  :data:`SIMILARITY_MAX_CHARS` and the matching stops after :data:`SIMILARITY_WORK` (see
  :class:`Similarity`).
* ``op_precision/recall/f1``: multiset overlap of the ``part.<op>(...)`` call names. Names come
  from :mod:`ast` ``Call`` nodes whose function is the attribute of the name ``part`` (an
  identifier that is not called, in a string or a comment, does not count), in source order.
* ``op_lcs``: length of the longest common subsequence of the two call-name sequences divided
  by the reference's length (order relative to the reference).
* ``arg_accuracy``: of the calls the LCS matches, the share whose arguments all agree;
  ``arg_value_accuracy``: of the keyword arguments of matched calls (union of both sides), the
  share with equal values. Values compare structurally: numbers numerically (``10 == 10.0``),
  ``params['x']`` by name, a variable bound to an earlier call by that call's LCS partner. The
  feature's free-text ``name=`` is not compared (a label, like the variable; the IR has none).
* ``param_accuracy``: of the declared parameters (``params.add(name, value, ...)``, union of
  both sides), the share declared on both sides with the same value, range and expression.
* ``parametric_coverage``: the share of numbers in modeling calls written as ``params[...]``
  (:func:`cadforge.cad.coverage.parametric_coverage`).

Programs are in the real dialect (no import line); a tree's operations are its nodes' ``method``,
an IR's its tokens (``OP_SKETCH`` told apart by ``profile_type``), so every format is compared in
the dialect's method names.
"""

from __future__ import annotations

import ast
import difflib
import itertools
import json
import re
from collections import Counter
from dataclasses import dataclass
from typing import Any

from cadforge.errors import CadforgeError

__all__ = ["ProgramInfo", "Similarity", "bounded_similarity", "code_similarity", "compare", "lcs_pairs", "multiset_prf",
           "parametric_coverage", "parse_program", "token_ops"]

MAX_CALLS = 20_000
_DEPTH = 60
PARAM_KEYS = ("min", "max", "expression")
"""What ``param_accuracy`` compares of a declaration besides its value (not its free semantic type)."""


class ProgramInfo:
    """The calls, bindings and parameter declarations of a parsed program."""

    def __init__(self, module: ast.Module | None):
        self.calls: list[ast.Call] = []
        self.bindings: dict[str, int] = {}
        self.params: dict[str, tuple[Any, ...]] = {}
        self._modeling_calls: list[ast.Call] | None = None
        if module is None:
            return
        found = [n for n in ast.walk(module) if isinstance(n, ast.Call) and isinstance(n.func, ast.Attribute)
                 and isinstance(n.func.value, ast.Name) and n.func.value.id == "part"]
        self._modeling_calls = found  # every part.<op>(...) call, for the coverage (no cap)
        self.calls = sorted(found, key=lambda n: (n.lineno, n.col_offset))[:MAX_CALLS]
        index = {id(c): i for i, c in enumerate(self.calls)}
        for stmt in module.body:
            if isinstance(stmt, ast.Assign) and len(stmt.targets) == 1 and isinstance(stmt.targets[0], ast.Name) \
                    and id(stmt.value) in index:
                self.bindings[stmt.targets[0].id] = index[id(stmt.value)]
            call = stmt.value if isinstance(stmt, ast.Expr) else None
            if isinstance(call, ast.Call) and isinstance(call.func, ast.Attribute) and call.func.attr == "add" \
                    and isinstance(call.func.value, ast.Name) and call.func.value.id == "params" and call.args \
                    and isinstance(call.args[0], ast.Constant) and isinstance(call.args[0].value, str):
                rest = tuple(_canon(a, {}, None) for a in call.args[1:])
                kws = tuple(sorted((k.arg or "**", _canon(k.value, {}, None)) for k in call.keywords
                                   if k.arg in PARAM_KEYS))
                self.params[call.args[0].value] = (rest, kws)

    @property
    def parsed(self) -> bool:
        """Whether a program was parsed (False: the empty info of a text that did not parse)."""
        return self._modeling_calls is not None

    def coverage(self) -> dict[str, Any]:
        """:func:`parametric_coverage` of the program parsed (without parsing it again)."""
        if self._modeling_calls is None:
            return {"parametric": 0, "literal": 0, "coverage": None}
        from cadforge.cad.coverage import calls_coverage

        cov = calls_coverage(self._modeling_calls)
        return {"parametric": cov.references, "literal": cov.literals, "coverage": cov.ratio}

    @property
    def ops(self) -> list[str]:
        return [c.func.attr for c in self.calls if isinstance(c.func, ast.Attribute)]  # every call is part.<op>


def parse_program(text: str) -> ProgramInfo:
    """:class:`ProgramInfo` of a program text (empty when it does not parse)."""
    try:
        return ProgramInfo(ast.parse(text))
    except (SyntaxError, ValueError, RecursionError, MemoryError):
        return ProgramInfo(None)


_PROFILE_TYPE = re.compile(r"(?:^| )profile_type=([A-Za-z0-9_]+)")


def _ir_method(line: str) -> str | None:
    """The Part method of one IR feature line (``OP_SKETCH`` is told apart by its ``profile_type``)."""
    from cadforge.cad.vocabulary import BY_TOKEN, OPERATIONS

    fields = line.split(" ")
    token = fields[2] if len(fields) > 2 else None
    if token is None:
        return None
    specs = BY_TOKEN.get(token, [])
    if len(specs) > 1:
        found = _PROFILE_TYPE.search(line)
        kind = found.group(1) if found else None
        return next((s.method for s in specs if s.ir_fixed.get("profile_type") == kind), token)
    return OPERATIONS[token].method if token in OPERATIONS else token


def token_ops(text: str, fmt: str) -> list[str]:
    """Operation method names of a feature tree (JSON, its nodes' ``method``) or training IR, without loading it."""
    from cadforge.cad.vocabulary import BY_TOKEN

    methods: list[str] = []
    if fmt == "tree":
        try:
            doc = json.loads(text)
            for node in doc.get("features", [])[:MAX_CALLS]:
                if isinstance(node, dict):
                    method, token = node.get("method"), node.get("op")
                    specs = BY_TOKEN.get(str(token), [])
                    methods.append(str(method) if isinstance(method, str) else specs[0].method if len(specs) == 1
                                   else str(token))
        except (ValueError, AttributeError, TypeError, RecursionError):
            return []
    elif fmt == "ir":
        lines = [line for line in text.split("\n") if line.startswith("F ")][:MAX_CALLS]
        methods = [m for m in map(_ir_method, lines) if m is not None]
    return methods


SIMILARITY_MAX_CHARS = 100_000
"""Longer texts are clipped to their first 100,000 characters for the similarity matching."""
SIMILARITY_WORK = 5_000_000
"""Budget of the similarity matching, in candidate positions examined (a few seconds at most;
the largest real comparisons, a 17 KB feature tree against a shuffled copy, take about 2.6
million). Over budget, the similarity is skipped."""


class _OverBudget(CadforgeError):
    """The similarity matching ran past its budget (caught where the matching starts)."""


class _BudgetedMatcher(difflib.SequenceMatcher):  # type: ignore[type-arg]  # str sequences
    """difflib's matcher, its work counted in candidate positions: each ``find_longest_match`` call looks up
    every element of its ``a`` range in ``b2j`` and is handed that element's whole position list, so its cost
    is known before it runs (one plus the list's length per element, summed by prefix sums) and a call that
    would run past the budget is not made (:class:`_OverBudget`). The values are difflib's own."""

    def __init__(self, a: str, b: str, limit: int):
        super().__init__(None, a, b)
        lengths = {key: len(positions) for key, positions in self.b2j.items()}  # type: ignore[attr-defined]
        self.cost = [0, *itertools.accumulate(1 + lengths.get(ch, 0) for ch in a)]
        self.left = limit

    def charge(self, alo: int, ahi: int) -> None:
        self.left -= self.cost[ahi] - self.cost[alo]
        if self.left < 0:
            raise _OverBudget

    def find_longest_match(self, alo: int = 0, ahi: int | None = None, blo: int = 0,
                           bhi: int | None = None) -> difflib.Match:
        self.charge(alo, len(self.cost) - 1 if ahi is None else ahi)
        return super().find_longest_match(alo, ahi, blo, bhi)  # type: ignore[arg-type]


@dataclass(frozen=True)
class Similarity:
    """A code-similarity value and how it was computed.

    ``note`` is ``None`` (the exact difflib ratio), ``"clipped"`` (a text was longer than
    :data:`SIMILARITY_MAX_CHARS`: matches are found in the clipped texts and divided by the
    full lengths, so the value is at most the exact ratio's upper bound ``2 min / sum``) or
    ``"skipped"`` (the matching ran past :data:`SIMILARITY_WORK`; ``value`` is None).
    """

    value: float | None
    note: str | None = None


def bounded_similarity(pred: str, ref: str) -> Similarity:
    """``difflib.SequenceMatcher(None, pred, ref).ratio()`` with bounded work (see :class:`Similarity`)."""
    total = len(pred) + len(ref)
    if not total:
        return Similarity(1.0)
    clipped = len(pred) > SIMILARITY_MAX_CHARS or len(ref) > SIMILARITY_MAX_CHARS
    a, b = pred[:SIMILARITY_MAX_CHARS], ref[:SIMILARITY_MAX_CHARS]
    matcher = _BudgetedMatcher(a, b, SIMILARITY_WORK)
    try:
        if a == b:  # difflib matches equal texts in one block, found by one call over the whole range
            matcher.charge(0, len(a))
            matches = len(a)
        else:
            matches = sum(block.size for block in matcher.get_matching_blocks())
    except _OverBudget:
        return Similarity(None, "skipped")
    except RecursionError:  # not expected: get_matching_blocks keeps its own queue
        return Similarity(None, "skipped")
    return Similarity(2.0 * matches / total, "clipped" if clipped else None)


def code_similarity(pred: str, ref: str) -> float | None:
    """The value of :func:`bounded_similarity` (None when it was skipped)."""
    return bounded_similarity(pred, ref).value


def multiset_prf(pred: list[str], ref: list[str]) -> tuple[float, float, float]:
    """Precision, recall and F1 of multiset overlap (both empty: 1, 1, 1)."""
    if not pred and not ref:
        return 1.0, 1.0, 1.0
    common = sum((Counter(pred) & Counter(ref)).values())
    p = common / len(pred) if pred else 0.0
    r = common / len(ref) if ref else 0.0
    return p, r, (0.0 if p + r == 0 else 2 * p * r / (p + r))


def lcs_pairs(a: list[str], b: list[str]) -> list[tuple[int, int]]:
    """Index pairs of one longest common subsequence (the same one for the same inputs)."""
    m, n = len(a), len(b)
    table = [[0] * (n + 1) for _ in range(m + 1)]
    for i in range(m - 1, -1, -1):
        row, below = table[i], table[i + 1]
        for j in range(n - 1, -1, -1):
            row[j] = below[j + 1] + 1 if a[i] == b[j] else max(below[j], row[j + 1])
    pairs, i, j = [], 0, 0
    while i < m and j < n:
        if a[i] == b[j]:
            pairs.append((i, j))
            i, j = i + 1, j + 1
        elif table[i + 1][j] >= table[i][j + 1]:
            i += 1
        else:
            j += 1
    return pairs


def _canon(node: ast.AST, bindings: dict[str, int], mapping: dict[int, int] | None, depth: int = 0) -> Any:
    """A comparable form of an argument expression (see the module docstring)."""
    if depth > _DEPTH:
        return ("deep",)
    def rec(n: ast.AST) -> Any:
        return _canon(n, bindings, mapping, depth + 1)

    if isinstance(node, ast.Constant):
        v = node.value
        if isinstance(v, (int, float)) and not isinstance(v, bool):
            return ("num", float(v))
        return ("const", type(v).__name__, repr(v))
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)) \
            and isinstance(node.operand, ast.Constant) and isinstance(node.operand.value, (int, float)) \
            and not isinstance(node.operand.value, bool):
        return ("num", float(node.operand.value) * (-1 if isinstance(node.op, ast.USub) else 1))
    if isinstance(node, ast.Name):
        if node.id in bindings:
            idx = bindings[node.id]
            return ("ref", idx if mapping is None else mapping.get(idx, ("unmatched", idx)))
        return ("name", node.id)
    if isinstance(node, ast.Subscript) and isinstance(node.value, ast.Name) and node.value.id == "params" \
            and isinstance(node.slice, ast.Constant):
        return ("param", repr(node.slice.value))
    if isinstance(node, ast.Attribute):
        return ("attr", rec(node.value), node.attr)
    if isinstance(node, ast.Call):
        return ("call", rec(node.func), tuple(rec(a) for a in node.args),
                tuple(sorted((k.arg or "**", rec(k.value)) for k in node.keywords)))
    if isinstance(node, (ast.List, ast.Tuple)):
        return ("seq", tuple(rec(e) for e in node.elts))
    if isinstance(node, ast.BinOp):
        return ("bin", type(node.op).__name__, rec(node.left), rec(node.right))
    if isinstance(node, ast.UnaryOp):
        return ("unary", type(node.op).__name__, rec(node.operand))
    return ("ast", _dump(node))


def _dump(node: ast.AST) -> str:
    """``ast.dump`` of a node, or a marker when it nests too deeply to dump."""
    try:
        return ast.dump(node)
    except RecursionError:
        return f"<deep {type(node).__name__}>"


LABEL_KEYWORDS = ("name",)
"""Keywords the argument metrics leave out: a feature's free-text ``name=`` is a label, like the variable it is
bound to (and the training IR does not carry it)."""


def _call_args(call: ast.Call, bindings: dict[str, int], mapping: dict[int, int] | None) -> Any:
    positional = tuple(_canon(a, bindings, mapping) for a in call.args)
    keywords = {(k.arg or "**"): _canon(k.value, bindings, mapping) for k in call.keywords if k.arg not in LABEL_KEYWORDS}
    return positional, keywords


def compare(pred: ProgramInfo, ref: ProgramInfo, pred_ops: list[str] | None = None) -> dict[str, Any]:
    """Operation, argument and parameter metrics of a prediction against the reference.

    Args:
        pred_ops: the prediction's operation names when they do not come from ``pred``'s calls
            (tree and IR predictions; their arguments then come from ``pred``, the canonical
            program rendered from the loaded prediction, when there is one).
    """
    p_ops = pred.ops if pred_ops is None else pred_ops
    r_ops = ref.ops
    precision, recall, f1 = multiset_prf(p_ops, r_ops)
    pairs = lcs_pairs(p_ops, r_ops)
    lcs = (len(pairs) / len(r_ops)) if r_ops else (1.0 if not p_ops else 0.0)
    arg_pairs = lcs_pairs(pred.ops, r_ops) if pred_ops is not None else pairs
    mapping = dict(arg_pairs)
    agree = kw_total = kw_agree = 0
    for i, j in arg_pairs:
        p_pos, p_kw = _call_args(pred.calls[i], pred.bindings, mapping)
        r_pos, r_kw = _call_args(ref.calls[j], ref.bindings, None)
        agree += p_pos == r_pos and p_kw == r_kw
        names = set(p_kw) | set(r_kw)
        kw_total += len(names)
        kw_agree += sum(1 for k in names if k in p_kw and k in r_kw and p_kw[k] == r_kw[k])
    matched = len(arg_pairs) if pred_ops is None else len(pairs)
    agree = min(agree, matched)
    names = set(pred.params) | set(ref.params)
    param_agree = sum(1 for k in names if k in pred.params and k in ref.params and pred.params[k] == ref.params[k])
    return {"op_precision": precision, "op_recall": recall, "op_f1": f1, "op_lcs": lcs,
            "pred_ops": len(p_ops), "ref_ops": len(r_ops), "arg_matched": matched, "arg_agree": agree,
            "arg_accuracy": (agree / matched) if matched else None,
            "arg_keywords": kw_total, "arg_keywords_agree": kw_agree,
            "arg_value_accuracy": (kw_agree / kw_total) if kw_total else None,
            "params_total": len(names), "params_agree": param_agree,
            "param_accuracy": (param_agree / len(names)) if names else None}


def parametric_coverage(text: str) -> dict[str, Any]:
    """Share of the numbers in a program's modeling calls that are reached through ``params[...]``.

    Counted by :func:`cadforge.cad.coverage.parametric_coverage` (the real dataset's users' measure:
    each ``params['x']`` reference for, each numeric literal against; the ``params.add`` lines and
    the ``Part(...)`` header are not modeling calls). A program that does not parse has no coverage.
    """
    from cadforge.cad.coverage import parametric_coverage as count
    from cadforge.errors import FormatError

    try:
        cov = count(text)
    except (FormatError, ValueError, RecursionError, MemoryError):
        return {"parametric": 0, "literal": 0, "coverage": None}
    return {"parametric": cov.references, "literal": cov.literals, "coverage": cov.ratio}
