"""A pool child that retires after each task (``worker_max_tasks_per_child`` = 1) still records its
deferred sample as it exits: the release completes, and no attempt needed the scheduler's recovery
of a lost worker, although the deferred commit's timer (10 s) never fires."""

from __future__ import annotations

from sqlalchemy import text

from .conftest import check_release_invariants, create_release, wait_complete

SAMPLES = 6


def test_a_retiring_pool_child_records_its_deferred_sample(stack_factory, engine, redis_url):
    stack = stack_factory(redis_url, CADFORGE_MAX_TASKS_PER_CHILD=1, CADFORGE_COMMIT_DELAY_S=10)
    stack.worker("w1")
    stack.scheduler()
    stack.packager()
    rid = create_release(engine, name="recycle", samples=SAMPLES, seed=21, quotas=(0, 50, 50, 0), splits=(50, 25, 25),
                         templates=["drilled_plate", "spacer_bushing", "l_bracket", "circular_flange"])
    wait_complete(engine, rid, stack, timeout=120)  # a timer wait per sample would take 60 s
    check_release_invariants(engine, rid, stack.storage)
    with engine.connect() as conn:
        lost = conn.execute(text("SELECT count(*) FROM failures WHERE release_id = :r AND reason = 'worker_lost'"),
                            {"r": rid}).scalar_one()
        pids = conn.execute(text("SELECT count(DISTINCT worker) FROM samples WHERE release_id = :r"),
                            {"r": rid}).scalar_one()
    assert lost == 0
    assert pids == SAMPLES  # one pool child per sample: each retired after its task
