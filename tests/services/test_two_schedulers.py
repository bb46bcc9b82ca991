"""Two scheduler processes at once on one release: no slot dispatched or accepted twice, no quota overshoot."""

from __future__ import annotations

from sqlalchemy import text

from .conftest import check_release_invariants, create_release, wait_complete

SAMPLES = 20


def test_two_schedulers_never_dispatch_a_slot_twice(stack_factory, engine, redis_url):
    stack = stack_factory(redis_url, CADFORGE_POLL_S="0.05", CADFORGE_QUEUE_DEPTH="3")
    stack.scheduler("s1")
    stack.scheduler("s2")
    stack.worker("w1")
    stack.worker("w2")
    stack.packager()
    rid = create_release(engine, name="two-schedulers", samples=SAMPLES, seed=8, quotas=(10, 20, 40, 30))
    wait_complete(engine, rid, stack)
    check_release_invariants(engine, rid, stack.storage)
    with engine.connect() as conn:
        per_slot = conn.execute(text(
            "SELECT slot, count(*) FILTER (WHERE status = 'accepted'), count(*) FILTER (WHERE worker = 'scheduler'), "
            "count(*), max(dispatches), sum(deliveries) FROM attempts WHERE release_id = :r GROUP BY slot ORDER BY slot"),
            {"r": rid}).all()
        by = conn.execute(text("SELECT DISTINCT dispatched_by FROM attempts WHERE release_id = :r "
                               "AND dispatched_by IS NOT NULL"), {"r": rid}).scalars().all()
        overshoot = conn.execute(text("SELECT count(*) FROM quotas WHERE release_id = :r AND accepted > target"),
                                 {"r": rid}).scalar_one()
    assert len(per_slot) == SAMPLES and overshoot == 0
    assert len(by) == 2, by  # both schedulers dispatched
    for slot, accepted, planned_failures, total, dispatches, deliveries in per_slot:
        assert accepted == 1, slot
        # every attempt that reached the broker was published once and started once
        assert dispatches == 1 and deliveries == total - planned_failures, (slot, dispatches, deliveries, total)
