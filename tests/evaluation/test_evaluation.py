"""The text-to-program benchmark: gates, metrics, report, resume and editability.

Expected values are computed here by hand (formulas written out, Chamfer distance by brute
force on clouds built in this process), not by the evaluator's own functions.
"""

from __future__ import annotations

import difflib
import json
import re
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("cadquery")

from cadforge.evaluation import (  # noqa: E402
    FAILURE_CLASSES,
    GATES,
    SandboxConfig,
    SandboxServer,
    build_report,
    classify_error,
    cloud_metrics,
    compare,
    evaluate,
    evaluate_edits,
    lcs_pairs,
    load_references,
    multiset_prf,
    parametric_coverage,
    parse_program,
    probe_sandbox,
    static_gates,
    summarize,
)
from cadforge.evaluation.gates import harness_class  # noqa: E402
from cadforge.evaluation.program_metrics import token_ops  # noqa: E402
from cadforge.evaluation.references import prediction_key  # noqa: E402
from cadforge.evaluation.runner import EVALUATOR_VERSION, evaluate_row, side_path  # noqa: E402

ISOLATION = "bwrap" if probe_sandbox(SandboxConfig())["ok"] else "none"  # metrics do not depend on it
CONFIG = SandboxConfig(isolation=ISOLATION, timeout_s=60.0)
TEMPLATES = ["rect_stock", "drilled_plate", "circular_flange", "adapter_plate"]
DIALECT = Path(__file__).resolve().parents[1] / "data" / "dialect"
TWO_BOXES = """params = Parameters()
params.add('gap', 100.0, min=1.0, max=500.0, semantic_type='offset')
params.add('s', 5.0, min=1.0, max=50.0, semantic_type='overall_length')
params.add('w', 10.0, min=1.0, max=50.0, semantic_type='overall_length')

part = Part('two_boxes', category='probe', parameters=params, seed=0, sample_id='two_boxes', units='mm')
a = part.box(name='big', length=params['w'], width=params['w'], height=params['w'], semantic_type='main_body')
b = part.box(name='small', length=params['s'], width=params['s'], height=params['s'], origin=[params['gap'], 0, 0], \
semantic_type='main_body')
c = part.boolean_join(name='both', target=a, tool=b, semantic_type='joined_body')

__all__ = ['part']
"""


# --- helpers computing expectations by hand ------------------------------------------------

def hand_chamfer(pred: np.ndarray, ref: np.ndarray, lo, hi) -> float:
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    centre, scale = (lo + hi) / 2, (hi - lo).max() / 2
    p, r = (pred - centre) / scale, (ref - centre) / scale
    d2 = (p ** 2).sum(1)[:, None] + (r ** 2).sum(1)[None, :] - 2 * p @ r.T
    d2 = np.maximum(d2, 0.0)
    return 0.5 * d2.min(axis=1).mean() + 0.5 * d2.min(axis=0).mean()


def cloud_in_process(text: str, seed: int, tmp: Path) -> np.ndarray:
    from cadforge.cad.program import load_program
    from cadforge.geometry.pointcloud import sample_surface
    from cadforge.geometry.step import read_step, write_step

    part = load_program(text)
    solid = read_step(write_step(part.build(), tmp / "hand.step", product=part.name))
    return np.asarray(sample_surface(solid, point_count=2048, seed=seed).points, dtype=np.float64)


def call_lines(text: str) -> list[int]:
    return [i for i, line in enumerate(text.split("\n")) if re.match(r"^\w+ = part\.\w+\(", line)]


# --- unit tests (no sandbox) -----------------------------------------------------------------

def test_static_gates():
    assert static_gates("part = (\n")[1]["class"] == "syntax"
    assert static_gates("def f():\n    return 1\nreturn 2\n")[1]["gate"] == "syntax"  # compile-time error
    passed, failure, _ = static_gates("x = 1\ndef f():\n    part = 2\n")
    assert passed == ["syntax"] and failure == {"gate": "part_defined", "class": "no_part",
                                                "message": "no module-level assignment to `part`"}
    assert static_gates("if True:\n    part = 1\n")[:2] == (["syntax", "part_defined"], None)
    assert static_gates("x" * 1_000_001)[1]["class"] == "syntax"


def test_operations_come_from_the_syntax_tree_not_a_regex():
    text = ("s = 'part.box(length=1)'  # part.fillet(...) in a comment\n"
            "alias = part.chamfer\n"                      # not called
            "other.part.boolean_cut(target=x)\n"          # not the name `part`
            "b = part.box(name='b', length=params['a'])\n"
            "h = part.hole_pattern(name='h', target=part.box(name='c', length=params['a']).top_face(), radius=1)\n")
    assert parse_program(text).ops == ["box", "hole_pattern", "box"]  # source order, nested call included
    assert parse_program("part = (").ops == []


def test_tree_and_ir_operations_are_the_dialect_methods():
    """A tree's nodes name their method; an IR's tokens map back to it (OP_SKETCH by its profile_type)."""
    from cadforge.cad.program import load_program

    for path in sorted(DIALECT.glob("*.py")):
        text = path.read_text()
        ops = parse_program(text).ops
        assert token_ops(path.with_suffix(".ir").read_text(), "ir") == ops, path.stem
        assert token_ops(json.dumps(load_program(text).to_tree()), "tree") == ops, path.stem
    ir = "F sketch_001 OP_SKETCH SEM s ROLE profile_definition PARAMS height=@h profile_type=rectangle width=@w\n"
    assert token_ops(ir, "ir") == ["sketch_rectangle"]
    assert token_ops("F x OP_FACE_EXTRUDE_CUT SEM s ROLE functional_cut\n", "ir") == ["extrude_on_face"]


def test_operation_metrics_by_hand():
    pred, ref = ["box", "hole_pattern", "hole_pattern", "fillet"], ["box", "hole_pattern", "fillet", "chamfer"]
    p, r, f1 = multiset_prf(pred, ref)
    assert (p, r) == (3 / 4, 3 / 4) and f1 == pytest.approx(0.75)
    assert len(lcs_pairs(pred, ref)) == 3
    assert multiset_prf([], []) == (1.0, 1.0, 1.0) and multiset_prf([], ["box"]) == (0.0, 0.0, 0.0)
    assert len(lcs_pairs(["a", "b", "c"], ["c", "b", "a"])) == 1


REF_PROGRAM = """params = Parameters()
params.add('a', 10, min=1, max=20, semantic_type='overall_length')
params.add('r', 5, min=0.5, max=10, expression='a / 2', semantic_type='hole_radius')

part = Part('p', category='probe', parameters=params, seed=0, sample_id='p', units='mm')
base = part.box(name='base', length=params['a'], width=params['a'], height=params['a'], semantic_type='main_body')
h = part.hole_pattern(name='h', target=base.top_face(), radius=params['r'], depth='through', \
positions=[[0, 0], [params['a'], 0]], semantic_type='mounting_hole')

__all__ = ['part']
"""


def test_argument_and_parameter_accuracy_by_hand():
    ref = REF_PROGRAM
    renamed = (ref.replace("base =", "body =").replace("base.", "body.").replace("h =", "bore =").replace("min=1,", "min=1.0,")
               .replace("'overall_length'", "'length'"))  # a parameter's free semantic type is not compared
    m = compare(parse_program(renamed), parse_program(ref))
    assert (m["op_f1"], m["arg_matched"], m["arg_agree"], m["param_accuracy"]) == (1.0, 2, 2, 1.0)
    changed = ref.replace("[[0, 0],", "[[1, 0],").replace("'a', 10,", "'a', 12,")
    m = compare(parse_program(changed), parse_program(ref))
    assert (m["op_f1"], m["arg_accuracy"], m["param_accuracy"]) == (1.0, 1 / 2, 1 / 2)
    assert m["arg_keywords"] == 9 and m["arg_keywords_agree"] == 8  # 4 + 5 keywords (name= is a label), one differs
    m = compare(parse_program(ref.replace("name='h'", "name='holes'")), parse_program(ref))
    assert (m["arg_accuracy"], m["arg_value_accuracy"]) == (1.0, 1.0)
    m = compare(parse_program(ref.replace("'a / 2'", "'a * 0.5'")), parse_program(ref))
    assert m["param_accuracy"] == 1 / 2  # the expression is part of a declaration
    # coverage: 5 params[...] references, 3 literals (0, 0 and 0) in the modeling calls; header and params.add not
    cov = parametric_coverage(ref)
    assert (cov["parametric"], cov["literal"]) == (5, 3) and cov["coverage"] == 5 / 8
    assert parametric_coverage("part = (")["coverage"] is None


def test_chamfer_and_fscore_by_hand():
    pred, ref = np.array([[0.0, 0, 0]]), np.array([[1.0, 0, 0], [0.0, 0, 0]])
    m = cloud_metrics(pred, ref, [0, 0, 0], [1, 0, 0])  # centre (0.5,0,0), scale 0.5
    # normalized: P = {(-1,0,0)}, R = {(1,0,0), (-1,0,0)}: d(P->R) = 0, d(R->P) = (4 + 0) / 2 = 2
    assert m["chamfer"] == pytest.approx(0.5 * 0 + 0.5 * 2)
    assert m["fscore_precision"] == 1.0 and m["fscore_recall"] == 0.5 and m["fscore"] == pytest.approx(2 / 3)
    s = summarize([1.0, 2.0, 3.0, 4.0])
    assert (s["mean"], s["median"], s["max"]) == (2.5, 2.5, 4.0)
    assert s["p90"] == pytest.approx(3.7) and s["p95"] == pytest.approx(3.85)


def test_failure_classes():
    assert classify_error(["AttributeError"], "'Part' object has no attribute 'frobnicate'", "load") \
        == "unknown_operation"
    assert classify_error(["OperationError"], "box_1: unexpected keyword argument 'lenght'", "load") == "bad_keyword"
    assert classify_error(["SelectorError"], "resolved to no faces", "build") == "unresolved_selector"
    assert classify_error(["MemoryError"], "", "load") == "memory"
    assert classify_error(["PermissionError", "OSError"], "[Errno 1]", "load") == "sandbox_denied"
    assert classify_error(["FormatError"], "the program defines no module-level `part`", "load") == "no_part"
    assert classify_error(["BuildError"], "kernel error", "build") == "build_error"
    assert classify_error(["ZeroDivisionError"], "division by zero", "load") == "exec_error"
    # first match wins, in the real harness's order: syntax, unknown attribute, unexpected keyword, unresolved reference
    assert classify_error(["SyntaxError"], "has no attribute", "syntax") == "syntax"
    assert classify_error(["TypeError"], "'x' has no attribute 'y'; unexpected keyword", "load") == "unknown_operation"
    assert classify_error(["SelectorError"], "unexpected keyword argument", "build") == "bad_keyword"
    assert classify_error(["BuildError"], "kernel error AttributeError: 'NoneType' object has no attribute 'w'",
                          "build") == "build_error"  # a kernel failure the build wraps stays one
    assert [harness_class(c) for c in ("syntax", "unknown_operation", "bad_keyword", "unresolved_selector",
                                        "build_error", "missing", None)] == [
        "syntax_error", "unknown_attribute", "unexpected_keyword", "unresolved_reference", "other", "other", None]
    assert list(FAILURE_CLASSES)[:4] == ["syntax", "unknown_operation", "bad_keyword", "unresolved_selector"]


def test_report_is_deterministic_and_tabulates_failures():
    def row(sid, level, failed, cls, cd):
        gates = {g: (failed is None or GATES.index(g) < GATES.index(failed)) for g in GATES}
        return {"sample_id": sid, "level": level, "gates": gates, "failed_gate": failed, "failure_class": cls,
                "message": "", "code_similarity": 0.5, "op_precision": 1.0, "op_recall": 1.0, "op_f1": 1.0,
                "op_lcs": 1.0, "arg_matched": 2, "arg_agree": 1, "chamfer": cd, "fscore": 1.0 if cd == 0 else 0.0}
    rows = [row("cf_3", 2, "build", "unresolved_selector", None), row("cf_1", 1, None, None, 0.0),
            row("cf_2", 1, None, None, 0.002), row("cf_4", 2, "syntax", "syntax", None)]
    a, b = build_report(rows, {"split": "test"}), build_report(list(reversed(rows)), {"split": "test"})
    assert json.dumps(a) == json.dumps(b)
    assert [r["sample_id"] for r in a["rows"]] == ["cf_1", "cf_2", "cf_3", "cf_4"]
    assert a["failures"]["build"]["classes"] == {"unresolved_selector": {"count": 1, "examples": ["cf_3"]}}
    assert a["failures"]["syntax"]["failed"] == 1
    by_level = {r["level"]: r for r in a["by_level"]}
    assert by_level["L1"]["cd_n"] == 2 and by_level["L1"]["mean_cd"] == pytest.approx(0.001)
    assert by_level["L2"]["build"] == 0.0 and by_level["L2"]["test_n"] == 2
    names = [h["metric"] for h in a["headline"]]
    assert names[:8] == ["Test samples", "Python syntax-valid rate", "Required part definition rate", "Load rate",
                         "Build rate", "Kernel solid-valid rate", "STEP-export-valid rate", "Chamfer-evaluated samples"]
    assert a["summary"]["gate_rates"]["build"] == 0.5 and a["summary"]["arg_accuracy"] == 0.5
    assert "0.5" in a["definitions"]["chamfer_convention"]


# --- through the sandbox ---------------------------------------------------------------------

@pytest.fixture(scope="module")
def release(tmp_path_factory):
    from cadforge.release.embedded import generate_release
    from cadforge.release.spec import ReleaseSpec

    out = tmp_path_factory.mktemp("eval") / "release"
    spec = ReleaseSpec(samples=4, seed=1, templates=TEMPLATES, quotas=(25, 25, 25, 25), splits=(50, 0, 50))
    assert generate_release(out, spec, workers=2, progress=False).complete
    return out


@pytest.fixture(scope="module")
def refs(release):
    return {r.template: r for r in load_references(release, "all")}


@pytest.fixture(scope="module")
def server():
    with SandboxServer(CONFIG) as srv:
        yield srv


def _preds(path: Path, rows: dict[str, str]) -> Path:
    path.write_text("".join(json.dumps({"sample_id": k, "prediction": v}) + "\n" for k, v in rows.items()))
    return path


def test_reference_programs_score_perfectly_and_the_run_resumes(release, refs, tmp_path):
    preds = _preds(tmp_path / "pred.jsonl", {r.relpath: r.text("program") for r in refs.values()})
    out = tmp_path / "report.json"
    result = evaluate(release, preds, out, split="all", workers=2, config=CONFIG)
    s = result.report["summary"]
    assert result.evaluated == 4 and s["n"] == 4
    assert all(rate == 1.0 for rate in s["gate_rates"].values())
    assert s["chamfer"]["n"] == 4 and s["chamfer"]["max"] == 0.0 and s["fscore"] == 1.0
    for key in ("code_similarity", "op_precision", "op_recall", "op_f1", "op_lcs", "arg_accuracy",
                "arg_value_accuracy", "param_accuracy"):
        assert s[key] == 1.0, key
    assert all(entry["failed"] == 0 for entry in result.report["failures"].values())
    assert [r["level"] for r in result.report["by_level"]] == ["L1", "L2", "L3", "L4"]
    first = out.read_bytes()
    # interrupt: lose the last two rows, leave a torn line; mark one prediction as having
    # killed the evaluator twice; the re-run evaluates one, reuses two, records one crash
    rows_path = side_path(out, ".rows.jsonl")
    lines = rows_path.read_text().splitlines(keepends=True)
    kept, lost = lines[:2], [json.loads(x) for x in lines[2:]]
    rows_path.write_text("".join(kept) + lines[2][:40])
    side_path(out, ".attempts.jsonl").write_text("".join(json.dumps({"key": lost[1]["key"]}) + "\n" for _ in range(3)))
    again = evaluate(release, preds, out, split="all", workers=1, config=CONFIG)
    assert (again.evaluated, again.reused) == (1, 2)
    by_id = {r["sample_id"]: r for r in again.report["rows"]}
    assert by_id[lost[1]["sample_id"]]["failure_class"] == "crash"
    assert by_id[lost[0]["sample_id"]]["chamfer"] == 0.0
    # once the crash marker is gone, the same inputs give the same report bytes
    side_path(out, ".attempts.jsonl").unlink()
    rows_path.write_text("".join(kept))
    assert evaluate(release, preds, out, split="all", workers=1, config=CONFIG).evaluated == 2
    assert out.read_bytes() == first


@pytest.mark.parametrize("fmt", ["tree", "ir"])
def test_tree_and_ir_predictions(fmt, refs, server):
    ref = refs["circular_flange"]
    row = evaluate_row(ref, ref.text(fmt), fmt, "k", server, 2048)
    assert all(row["gates"].values()), row["message"]
    assert row["chamfer"] == 0.0 and row["op_f1"] == 1.0 and row["code_similarity"] == 1.0
    assert row["arg_accuracy"] == 1.0


def test_a_dialect_program_without_an_import_line_is_scored(tmp_path):
    """Real-dialect predictions (no import line: the runtime provides Parameters and Part) pass every gate and
    score; an import line changes nothing but the text; an edited parameter moves the geometry."""
    from .test_evaluation_sandbox import BASE, make_release

    ids = ["cf_0000001", "cf_0000002", "cf_0000003"]
    release = make_release(tmp_path / "release", ids)
    assert "import" not in BASE and BASE.startswith("params = Parameters()\n")
    wider = BASE.replace("params.add('w', 10.0,", "params.add('w', 12.0,")
    preds = _preds(tmp_path / "pred.jsonl", {ids[0]: BASE, ids[1]: "from cadforge import Part, Parameters\n" + BASE,
                                             ids[2]: wider})
    result = evaluate(release, preds, tmp_path / "report.json", split="test", config=CONFIG)
    rows = {r["sample_id"]: r for r in result.report["rows"]}
    for sid in ids:
        row = rows[sid]
        assert all(row["gates"].values()) and row["failure_class"] is None and row["harness_class"] is None, row["message"]
        assert (row["op_precision"], row["op_recall"], row["op_f1"], row["op_lcs"]) == (1.0, 1.0, 1.0, 1.0)
        assert (row["parametric_coverage"], row["param_refs"], row["param_literals"]) == (1.0, 3, 0)
    assert rows[ids[0]]["chamfer"] == 0.0 and rows[ids[0]]["code_similarity"] == 1.0
    assert (rows[ids[0]]["arg_accuracy"], rows[ids[0]]["param_accuracy"]) == (1.0, 1.0)
    assert rows[ids[1]]["chamfer"] == 0.0 and rows[ids[1]]["code_similarity"] < 1.0
    assert rows[ids[2]]["chamfer"] > 0 and rows[ids[2]]["param_accuracy"] == 1 / 2
    s = result.report["summary"]
    assert s["parametric_coverage"] == 1.0 and s["parametric_coverage_n"] == 3
    assert set(result.report["harness_failures"].values()) == {0}
    names = [h["metric"] for h in result.report["headline"]]
    assert "Parametric coverage (mean over parsed predictions)" in names


def _run(ref, server, pred):
    key = prediction_key(ref.sample_id, pred, "program", 2048, ref.seed, EVALUATOR_VERSION)
    return evaluate_row(ref, pred, "program", key, server, 2048)


def _gates_up_to(row, failed):
    want = {g: (failed is None or GATES.index(g) < GATES.index(failed)) for g in GATES}
    assert row["gates"] == want and row["failed_gate"] == failed, row["message"]


def _replace_line(lines, at, new):
    return "\n".join(lines[:at] + [new] + lines[at + 1:])


def test_perturbed_predictions_move_exactly_the_expected_gates(refs, server, tmp_path):
    ref = refs["circular_flange"]
    text = ref.text("program")
    lines = text.split("\n")
    calls = call_lines(text)
    n = len(calls)
    assert n >= 3
    ref_cloud = ref.points()

    def similarity(pred):
        return difflib.SequenceMatcher(None, pred, text).ratio()

    # a parameter a call reads changed (+10%, within its range; derived values load as written, so not one of those)
    used = "\n".join(lines[i] for i in calls)
    pline = next(i for i, line in enumerate(lines) if line.startswith("params.add(") and "expression=" not in line
                 and f"params[{line.split(chr(39))[1]!r}]" in used)
    m = re.match(r"params\.add\('(\w+)', ([0-9.]+), min=([0-9.]+), max=([0-9.]+)", lines[pline])
    new_value = round(float(m.group(2)) * 1.1, 3)
    assert new_value <= float(m.group(4))
    pred = _replace_line(lines, pline, lines[pline].replace(f", {m.group(2)},", f", {new_value},", 1))
    row = _run(ref, server, pred)
    _gates_up_to(row, None)
    n_params = sum(1 for line in lines if line.startswith("params.add("))
    assert (row["op_f1"], row["op_lcs"], row["arg_accuracy"]) == (1.0, 1.0, 1.0)
    assert row["param_accuracy"] == pytest.approx((n_params - 1) / n_params)
    assert row["code_similarity"] == pytest.approx(similarity(pred))
    assert row["chamfer"] > 0
    assert row["chamfer"] == pytest.approx(hand_chamfer(cloud_in_process(pred, ref.seed, tmp_path), ref_cloud,
                                                        ref.bbox_min, ref.bbox_max), rel=1e-6)

    # an operation removed (the last one)
    pred = "\n".join(lines[:calls[-1]] + lines[calls[-1] + 1:])
    row = _run(ref, server, pred)
    _gates_up_to(row, None)
    assert (row["op_precision"], row["op_recall"], row["op_lcs"]) == (1.0, (n - 1) / n, (n - 1) / n)
    assert row["op_f1"] == pytest.approx(2 * (n - 1) / (2 * n - 1))
    assert (row["arg_matched"], row["arg_agree"]) == (n - 1, n - 1)
    assert row["chamfer"] == pytest.approx(hand_chamfer(cloud_in_process(pred, ref.seed, tmp_path), ref_cloud,
                                                        ref.bbox_min, ref.bbox_max), rel=1e-6)

    # a syntax error: every gate fails, no operation is read
    pred = text + "part = (\n"
    row = _run(ref, server, pred)
    _gates_up_to(row, "syntax")
    assert row["failure_class"] == "syntax" and row["chamfer"] is None
    assert (row["op_precision"], row["op_recall"], row["op_f1"], row["op_lcs"]) == (0.0, 0.0, 0.0, 0.0)
    assert row["code_similarity"] == pytest.approx(similarity(pred))


def test_broken_predictions_fail_exactly_the_expected_gate(refs, server):
    ref = refs["circular_flange"]
    text = ref.text("program")
    lines = text.split("\n")
    calls = call_lines(text)
    n = len(calls)

    # an unknown operation: fails to load
    last = lines[calls[-1]]
    method = re.search(r"= part\.(\w+)\(", last).group(1)
    pred = _replace_line(lines, calls[-1], last.replace(f"part.{method}(", "part.frobnicate("))
    row = _run(ref, server, pred)
    _gates_up_to(row, "load")
    assert row["failure_class"] == "unknown_operation"
    assert (row["op_precision"], row["op_recall"], row["op_lcs"]) == ((n - 1) / n,) * 3
    assert (row["arg_matched"], row["arg_agree"]) == (n - 1, n - 1)

    # a misspelt keyword: fails to load; operations all match, one call's arguments do not
    first = lines[calls[0]]
    kw = re.search(r"\((\w+)=", first).group(1)
    pred = _replace_line(lines, calls[0], first.replace(f"({kw}=", f"({kw}_typo=", 1))
    row = _run(ref, server, pred)
    _gates_up_to(row, "load")
    assert row["failure_class"] == "bad_keyword" and row["op_f1"] == 1.0
    assert (row["arg_matched"], row["arg_agree"]) == (n, n - 1)

    # an argument value changed (the base body's first parameter reference written as a larger literal): builds;
    # op F1 blind, argument accuracy not
    at = calls[0]
    ref_arg = re.search(r"\b(\w+)=params\['(\w+)'\]", lines[at])
    value = float(re.search(rf"^params\.add\('{ref_arg.group(2)}', ([0-9.]+),", text, re.M).group(1))
    pred = _replace_line(lines, at, lines[at].replace(ref_arg.group(0), f"{ref_arg.group(1)}={value * 1.1:.3f}", 1))
    row = _run(ref, server, pred)
    _gates_up_to(row, None)
    assert row["op_f1"] == 1.0 and (row["arg_matched"], row["arg_agree"]) == (n, n - 1)
    assert row["chamfer"] > 0

    # a selector that resolves to nothing: loads, fails to build
    assert ".top_face()" in text
    pred = text.replace(".top_face()", ".faces('%TORUS')", 1)
    row = _run(ref, server, pred)
    _gates_up_to(row, "build")
    assert row["failure_class"] == "unresolved_selector" and row["op_f1"] == 1.0

    # an invalid solid: two disjoint boxes joined
    row = _run(ref, server, TWO_BOXES)
    _gates_up_to(row, "solid_valid")
    assert row["failure_class"] == "invalid_solid" and "2 solids" in row["message"]
    assert (row["op_f1"], row["op_lcs"]) == (0.0, 0.0)


def test_editability_of_the_release_programs(release, refs, tmp_path):
    ids = [refs[t].sample_id for t in ("rect_stock", "circular_flange")]
    report = evaluate_edits(release, tmp_path / "edits.json", split="all", sample_ids=ids,
                            config=SandboxConfig(isolation=ISOLATION, timeout_s=600.0))
    s = report["summary"]
    assert s["probed"] == 2 and s["moved_rate"] >= 0.99 and s["dead_parameters"] == []
    assert report["meets_release_bar"] is True
    assert 0 < s["parametric_coverage"] <= 1
    assert s["counted_edits"] == s["moved"] + s["no_change"] + s["broke"]
    saved = json.loads((tmp_path / "edits.json").read_text())
    assert saved["summary"] == s and (tmp_path / "edits.json.rows.jsonl").is_file()
