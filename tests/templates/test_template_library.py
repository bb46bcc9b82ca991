"""The template library: every family builds, edits and varies; the library covers the vocabulary.

Per family (parametrized, so ``pytest -n 2`` spreads them): seeds ``0 .. CADFORGE_LIBRARY_SEEDS-1``
(default 4) each build one valid solid with a construction signature of their own, and the
editability probe on ``CADFORGE_LIBRARY_EDIT_SEEDS`` seeds (default 1) finds no dead parameter.

Library-wide: at least :data:`MIN_FAMILIES` families, every level 1-4 present, every OP token of
the vocabulary used by some family and at least :data:`MIN_FEATURE_LABELS` feature labels in use
(collected from the recorded constructions of :data:`COVERAGE_SEEDS` seeds per family; recording
does not build, so this is cheap). These are the paper's figures; they fail until the library is
complete, by design. What registration and recording already enforce (a level in 1-4, unique
family names, known tokens, labels and roles) is checked by making them refuse a bad one.
"""

from __future__ import annotations

import os

import pytest

from cadforge.cad.coverage import parametric_coverage
from cadforge.cad.editability import probe_edits
from cadforge.cad.feature_tree import tree_to_part
from cadforge.cad.ir_grammar import check_ir
from cadforge.cad.vocabulary import OPERATIONS
from cadforge.errors import OperationError
from cadforge.templates import LEVELS, TEMPLATES, all_templates, template

LIBRARY_SEEDS = range(int(os.environ.get("CADFORGE_LIBRARY_SEEDS", "4")))
EDIT_SEEDS = range(int(os.environ.get("CADFORGE_LIBRARY_EDIT_SEEDS", "1")))
COVERAGE_SEEDS = range(int(os.environ.get("CADFORGE_COVERAGE_SEEDS", "16")))
MIN_FAMILIES = 53
MIN_FEATURE_LABELS = 60
"""The paper's 60 labels; ours are the CamelCase operation labels (one per method of the vocabulary)."""

FAMILIES = all_templates()
NAMES = [t.name for t in FAMILIES]


@pytest.fixture(scope="module")
def recorded():
    """``{family: [(op, label) of every node, for every coverage seed]}`` (recorded, not built)."""
    out = {}
    for t in FAMILIES:
        out[t.name] = [(node.op, node.label) for seed in COVERAGE_SEEDS for node in t.generate(seed).nodes]
    return out


@pytest.mark.parametrize("family", FAMILIES, ids=NAMES)
def test_family_builds_valid_distinct_solids(family):
    failures, signatures = [], {}
    for seed in LIBRARY_SEEDS:
        part = family.generate(seed)
        if not part.validate():
            failures.append(f"seed {seed}: {part.last_validation.get('reason', 'invalid')}: "
                            f"{part.last_validation.get('message', '')[:200]}")
        sig = part.signature()
        assert sig not in signatures, f"seeds {signatures[sig]} and {seed} share a construction signature"
        signatures[sig] = seed
        assert part.seed == seed and part.category == family.category
    assert not failures, "\n".join(failures)


@pytest.mark.parametrize("family", FAMILIES, ids=NAMES)
def test_family_has_no_dead_parameters(family):
    for seed in EDIT_SEEDS:
        part = family.generate(seed)
        assert part.validate(), f"seed {seed} does not build a valid solid"
        assert part.params.independent(), "the family declares no editable parameter"
        report = probe_edits(part, until_moved=True)  # the same dead parameters, fewer rebuilds
        assert not report.dead_parameters, (
            f"seed {seed}: parameters {report.dead_parameters} never move the geometry "
            f"({report.count('no_change')} no-change, {report.count('broke')} broke of {len(report.counted)} edits)")


def test_family_metadata():
    for t in FAMILIES:
        assert t.category and t.category == t.category.strip()
        assert t.description, f"{t.name} has no docstring description"


def test_template_rejects_a_bad_level_and_a_duplicate_name():
    def build(sampler, part):
        """A family that must never register."""

    with pytest.raises(OperationError, match=r"template 'no_such_level': level must be 1-4"):
        template("no_such_level", level=5, category="test")(build)
    taken = FAMILIES[0]
    with pytest.raises(OperationError, match=rf"template {taken.name!r} registered twice"):
        template(taken.name, level=taken.level, category=taken.category)(build)
    assert "no_such_level" not in TEMPLATES and TEMPLATES[taken.name] is taken


def test_recording_rejects_a_bad_semantic_type_role_or_token():
    part = FAMILIES[0].generate(0)
    size = part.params[part.params.independent()[0].name]
    with pytest.raises(OperationError, match=r"semantic_type 'Tea Pot' must be a lowercase snake word"):
        part.box(name="b", length=size, width=size, height=size, semantic_type="Tea Pot")
    with pytest.raises(OperationError, match=r"unexpected keyword argument 'role'"):
        part.box(name="b", length=size, width=size, height=size, role="decoration")
    tree = part.to_tree()
    tree["features"][0]["method"] = "teapot"
    with pytest.raises(OperationError, match=r"unknown operation method 'teapot'"):
        tree_to_part(tree)


@pytest.mark.parametrize("family", FAMILIES, ids=NAMES)
def test_family_speaks_the_dialect(family):
    """Every seed's IR passes the strict grammar check, its program has no import line and no arithmetic
    inside a modeling call, and the family's mean parametric coverage is at least 0.8 (a release's mean,
    the issue's floor of 0.9, is checked by tests/release/test_stats.py; the families average 0.94)."""
    ratios = []
    for seed in LIBRARY_SEEDS:
        part = family.generate(seed)
        ir = part.to_ir()
        assert check_ir(ir) == [], f"seed {seed}: {check_ir(ir)[:3]}"
        program = part.to_program()
        assert "import" not in program and program.endswith("__all__ = ['part']\n")
        calls = [line.split(" = part.", 1)[1] for line in program.splitlines() if " = part." in line]
        assert not [c for c in calls if any(op in c.replace("-params[", "") for op in (" * ", " / ", " + ", " - "))], seed
        ratios.append(parametric_coverage(program).ratio)
    assert sum(ratios) / len(ratios) >= 0.8, f"mean parametric coverage {sum(ratios) / len(ratios):.3f} < 0.8"


def test_library_size_and_levels():
    assert len(FAMILIES) >= MIN_FAMILIES, f"{len(FAMILIES)} families, want >= {MIN_FAMILIES}"
    levels = {t.level for t in FAMILIES}
    assert levels == set(LEVELS), f"levels present: {sorted(levels)}"


def test_every_op_token_is_used(recorded):
    used = {op for nodes in recorded.values() for op, _ in nodes}
    unknown = used - set(OPERATIONS)
    assert not unknown, f"families use tokens outside the vocabulary: {sorted(unknown)}"
    unused = [t for t in OPERATIONS if t not in used]
    assert not unused, f"{len(unused)} of {len(OPERATIONS)} OP tokens used by no family: {unused}"


def test_feature_labels_in_use(recorded):
    used = {label for nodes in recorded.values() for _, label in nodes}
    assert len(used) >= MIN_FEATURE_LABELS, f"{len(used)} feature labels in use, want >= {MIN_FEATURE_LABELS}"
