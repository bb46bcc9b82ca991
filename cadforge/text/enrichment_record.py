"""What an enriched sample records about its LLM text, and the counts over a release's records.

:class:`EnrichmentRecord` is the ``text_enrichment`` object of a sample's ``metadata.json`` (model, prompt
template and checker versions, where the row came from, how many answers it took and which checks the
rejected ones failed); :func:`llm_row_text` is the one-line JSONL form of the row itself;
:func:`enrichment_counts` tallies the records of a release (the ``text_enrichment`` key of its quality
report). Which files hold them and how a sample folder is rewritten is :mod:`cadforge.release.enrichment_sample`'s.
"""

from __future__ import annotations

import json
from collections import Counter
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

from cadforge.text.faithfulness import CHECKER_VERSION, MISMATCH_TYPES
from cadforge.text.llm_client import PROMPT_TEMPLATE_SHA256, PROMPT_TEMPLATE_VERSION, EnrichResult


def llm_row_text(row: Mapping[str, Any]) -> str:
    """A row of ``llm_descriptions.jsonl``: one JSON object (UTF-8 as is) and a newline."""
    return json.dumps(row, ensure_ascii=False) + "\n"


@dataclass(frozen=True)
class EnrichmentRecord:
    """The ``text_enrichment`` object of an enriched sample's ``metadata.json``."""

    model: Any
    source: str
    attempts: int
    failures: list[list[str]]
    prompt_template_version: str = PROMPT_TEMPLATE_VERSION
    prompt_template_sha256: str = PROMPT_TEMPLATE_SHA256
    checker_version: int = CHECKER_VERSION

    @classmethod
    def of(cls, result: EnrichResult) -> EnrichmentRecord:
        """The record of a row :func:`~cadforge.text.llm_client.enrich_record` just made."""
        return cls(model=result.row.get("model"), source=result.source, attempts=result.attempts,
                   failures=result.failures)

    def as_json(self) -> dict[str, Any]:
        """The object as ``metadata.json`` holds it (this key order)."""
        return {"model": self.model, "prompt_template_version": self.prompt_template_version,
                "prompt_template_sha256": self.prompt_template_sha256, "checker_version": self.checker_version,
                "source": self.source, "attempts": self.attempts, "failures": self.failures}


def is_current(record: object, model: str) -> bool:
    """Whether a stored ``text_enrichment`` object was made by ``model`` with this prompt template version."""
    if not isinstance(record, Mapping):
        return False
    return record.get("model") == model and record.get("prompt_template_version") == PROMPT_TEMPLATE_VERSION


def enrichment_counts(records: Iterable[object]) -> dict[str, Any]:
    """Counts over the ``text_enrichment`` objects of a release's samples (None or junk: not enriched)."""
    rows: Counter[str] = Counter()
    mismatches: Counter[str] = Counter()
    replaced_by: Counter[str] = Counter()
    models: Counter[str] = Counter()
    versions: Counter[str] = Counter()
    answers = rejected = samples = 0
    for te in records:
        samples += 1
        if not isinstance(te, Mapping):
            rows["not_enriched"] += 1
            continue
        rows["enriched"] += 1
        models[str(te.get("model"))] += 1
        versions[str(te.get("prompt_template_version"))] += 1
        failures = te.get("failures") or []
        answers += int(te.get("attempts") or 0)
        rejected += len(failures)
        mismatches.update(mismatch_tally(failures))
        if failures:
            rows["retried"] += 1
        if te.get("source") == "llm":
            rows["accepted"] += 1
            rows["accepted_first_attempt" if not failures else "accepted_after_retry"] += 1
        else:
            rows["replaced"] += 1
            replaced_by.update({t for types in failures for t in types})
    return {
        "checker_version": CHECKER_VERSION, "prompt_template_version": PROMPT_TEMPLATE_VERSION,
        "samples": samples, "enriched": rows["enriched"], "not_enriched": rows["not_enriched"],
        "rows": {k: rows[k] for k in ("accepted", "accepted_first_attempt", "accepted_after_retry", "retried",
                                       "replaced")},
        "answers": answers, "rejected_answers": rejected,
        "mismatches": {t: mismatches[t] for t in MISMATCH_TYPES},
        "replaced_by_type": {t: replaced_by[t] for t in MISMATCH_TYPES},
        "models": dict(sorted(models.items())), "prompt_template_versions": dict(sorted(versions.items())),
    }


def mismatch_tally(failures: Iterable[Iterable[str]]) -> Counter[str]:
    """How many rejected answers failed each check type (a type counts once per answer)."""
    counts: Counter[str] = Counter()
    for types in failures:
        counts.update(set(types))
    return counts
