"""A bench-only Celery app: the service's worker task with a *null* producer (no kernel work).

``celery -A bench.null_pipeline worker --pool prefork -c 1 -Q <queue>`` runs exactly
:mod:`services.worker.tasks` (slot lock, refusals, deliveries, the fork sandbox, the deferred commit
and the recording transaction through :func:`cadforge.release.engine.record_outcome`), except that the
sandboxed child writes a tiny valid sample folder instead of building a solid: a ``metadata.json``
listing one small file with its hash, and the real construction signature of the candidate (so the
accepting transaction and the unique constraints see what they see in production). It is how
``bench/bench_capacity.py`` measures the control plane alone. Production code has no hook for it:
this module swaps the producer that :func:`services.worker.tasks._run` forks by rebinding
``services.worker.tasks.start_candidate`` in the worker process.
"""

from __future__ import annotations

import json
import os
from functools import partial
from pathlib import Path

os.environ.setdefault("CADFORGE_WORKER_PRELOAD", "0")  # the null child needs no kernel

import services.worker.tasks as tasks  # noqa: E402  (registers the task on the worker's app)
from cadforge.fsio import sha256_file  # noqa: E402
from cadforge.release import execution  # noqa: E402
from cadforge.release.engine import signature_of  # noqa: E402
from cadforge.release.layout import sample_id, sample_relpath  # noqa: E402
from cadforge.release.records import AttemptOutcome, Candidate, SampleSummary  # noqa: E402
from cadforge.templates import all_templates, get_template  # noqa: E402
from services.worker.app import app  # noqa: E402

__all__ = ["app", "null_sample"]

all_templates()  # register the families once, before the pool forks (children inherit them)
for _t in all_templates():  # and warm what a signature needs (imports inside functions)
    try:
        signature_of(Candidate(slot=1, attempt=0, level=_t.level, template=_t.name, seed=0))
    except Exception:  # noqa: BLE001 - a failing seed is the planner's business
        pass


def null_sample(candidate: Candidate, spec_json: str, staging: str) -> AttemptOutcome:
    """The producer of a null candidate: a one-file sample folder with its metadata, in ``staging``."""
    out = Path(staging)
    out.mkdir(parents=True, exist_ok=True)
    signature = signature_of(candidate)
    payload = out / "null.json"
    payload.write_text(json.dumps({"template": candidate.template, "seed": candidate.seed}))
    family = get_template(candidate.template)
    hashes = {"signature": signature, "null": sha256_file(payload)}
    summary = SampleSummary(sample_id=sample_id(candidate.slot), relpath=sample_relpath(candidate.slot),
                            level=candidate.level, template=candidate.template, category=str(family.category),
                            hashes=hashes, timings={"null": 0.0})
    meta = {"sample_id": summary.sample_id, "relpath": summary.relpath, "index": candidate.slot,
            "attempt": candidate.attempt, "seed": candidate.seed, "level": summary.level,
            "template": summary.template, "category": summary.category, "hashes": hashes,
            "timings": summary.timings, "files": [{"path": "null.json", "sha256": hashes["null"]}]}
    (out / "metadata.json").write_text(json.dumps(meta, sort_keys=True))
    return AttemptOutcome(summary)


tasks.start_candidate = partial(execution.start_candidate, producer=null_sample)  # type: ignore[assignment]
