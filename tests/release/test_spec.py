"""Unit tests of the release specification (cadforge/release/spec.py): bounds, validators, identity."""

from __future__ import annotations

import json
import math

import pytest
from pydantic import ValidationError

from cadforge.release.spec import (
    DEFAULT_QUOTAS,
    DEFAULT_SPLITS,
    MAX_ATTEMPTS,
    MAX_IMAGE,
    MAX_MEMORY_MB,
    MAX_POINTS,
    MAX_SAMPLES,
    MAX_TIMEOUT_S,
    MIN_IMAGE,
    MIN_MEMORY_MB,
    MIN_POINTS,
    MIN_TIMEOUT_S,
    PUBLISHING_FIELDS,
    ReleaseSpec,
)
from cadforge.templates import all_templates


def _error(**fields: object) -> ValidationError:
    with pytest.raises(ValidationError) as info:
        ReleaseSpec(**fields)
    return info.value


def _locations(error: ValidationError) -> set[str]:
    return {".".join(str(p) for p in e["loc"]) for e in error.errors()}


def _first_of_level(level: int) -> str:
    return next(t.name for t in all_templates() if t.level == level)


def test_defaults():
    spec = ReleaseSpec(samples=5)
    assert spec.name == "cadforge-release" and spec.seed == 0
    assert spec.quotas == DEFAULT_QUOTAS and spec.splits == DEFAULT_SPLITS
    assert spec.templates is None and spec.template_disjoint_splits is False
    assert (spec.point_count, spec.image_size, spec.max_attempts) == (2048, 512, 8)


def test_samples_is_required():
    assert "samples" in _locations(_error())


@pytest.mark.parametrize(("field", "low", "high"), [
    ("samples", 1, MAX_SAMPLES),
    ("seed", 0, 2**31 - 1),
    ("point_count", MIN_POINTS, MAX_POINTS),
    ("image_size", MIN_IMAGE, MAX_IMAGE),
    ("max_attempts", 1, MAX_ATTEMPTS),
    ("timeout_s", MIN_TIMEOUT_S, MAX_TIMEOUT_S),
    ("memory_mb", MIN_MEMORY_MB, MAX_MEMORY_MB),
])
def test_numeric_bounds_are_inclusive_and_enforced(field, low, high):
    base = {"samples": 10}
    assert getattr(ReleaseSpec(**{**base, field: low}), field) == low
    assert getattr(ReleaseSpec(**{**base, field: high}), field) == high
    step = 1 if isinstance(low, int) else 0.5
    for bad in (low - step, high + step):
        assert _locations(_error(**{**base, field: bad})) == {field}


@pytest.mark.parametrize("name", ["", "-leading-dash", "has space", "x" * 65, "slash/name"])
def test_bad_names_are_refused(name):
    assert _locations(_error(samples=1, name=name)) == {"name"}


def test_good_name_is_kept():
    assert ReleaseSpec(samples=1, name="A.b_c-9").name == "A.b_c-9"


@pytest.mark.parametrize("field", ["quotas", "splits"])
def test_percentages_must_sum_to_100(field):
    size = 4 if field == "quotas" else 3
    values = [10.0] * size
    error = _error(samples=1, **{field: values})
    assert _locations(error) == {field}
    assert f"must sum to 100, got {sum(values):g}" in str(error)


@pytest.mark.parametrize("bad", [-1.0, math.inf, math.nan])
@pytest.mark.parametrize("field", ["quotas", "splits"])
def test_percentages_must_be_finite_and_non_negative(field, bad):
    values = [100.0, 0.0, 0.0, 0.0][: 4 if field == "quotas" else 3]
    values[1] = bad
    error = _error(samples=1, **{field: values})
    assert _locations(error) == {field}
    assert "finite and non-negative" in str(error)


def test_percentages_need_the_right_arity():
    assert {loc.split(".")[0] for loc in _locations(_error(samples=1, quotas=[50.0, 50.0, 0.0]))} == {"quotas"}
    assert {loc.split(".")[0] for loc in _locations(_error(samples=1, splits=[50.0, 25.0, 25.0, 0.0]))} == {"splits"}


def test_percentages_become_floats_within_tolerance():
    spec = ReleaseSpec(samples=1, quotas=(0, 0, 100, 0), splits=(100 - 1e-9, 0, 1e-9))
    assert spec.quotas == (0.0, 0.0, 100.0, 0.0)
    assert all(isinstance(v, float) for v in spec.quotas + spec.splits)


def test_unknown_templates_are_named():
    error = _error(samples=1, templates=["no_such_family", "rect_stock", "nor_this"])
    assert "unknown template(s): no_such_family, nor_this" in str(error)


def test_level_quota_without_a_template_of_that_level():
    error = _error(samples=4, templates=[_first_of_level(1)])  # default quotas ask for all four levels
    assert "level L2 has a quota of 17% but no template of that level is selected" in str(error)


def test_template_subset_matching_the_quotas_is_accepted():
    chosen = [_first_of_level(3)]
    spec = ReleaseSpec(samples=4, quotas=(0, 0, 100, 0), templates=chosen)
    assert spec.templates == chosen


@pytest.mark.parametrize("templates", [[""], ["x" * 65]])
def test_template_names_are_bounded(templates):
    assert _locations(_error(samples=1, templates=templates)) == {"templates.0"}


def test_extra_fields_are_refused():
    assert _locations(_error(samples=1, samplez=2)) == {"samplez"}


def test_spec_is_frozen():
    spec = ReleaseSpec(samples=3)
    with pytest.raises(ValidationError):
        spec.samples = 4  # type: ignore[misc]


def test_canonical_json_is_stable_and_round_trips():
    a = ReleaseSpec(samples=7, seed=3, name="r")
    b = ReleaseSpec(name="r", seed=3, samples=7)
    assert a.canonical_json() == b.canonical_json()
    text = a.canonical_json()
    # the optional publication fields (url, date_published, version) are left out while unset: old specs keep their identity
    dumped = {k: v for k, v in a.model_dump(mode="json").items() if not (k in PUBLISHING_FIELDS and v is None)}
    assert json.loads(text) == dumped and " " not in text
    assert list(json.loads(text)) == sorted(json.loads(text))
    assert ReleaseSpec.model_validate_json(text) == a
    assert ReleaseSpec(samples=7, seed=4, name="r").canonical_json() != text
