"""Attempt rows and their outcomes (``attempts``, ``samples``, ``failures``, ``signatures``).

The accepting transaction inserts the sample row and increments the level's quota with
``WHERE accepted < target``; the CHECK constraint ``accepted <= target`` and the unique constraints
on (release, slot) and (release, signature) back it up. Every update is conditioned on the
attempt's current status, so a duplicate or late caller changes nothing.
"""

from __future__ import annotations

import json
from typing import Any

from sqlalchemy import Connection, Engine, text

from cadforge.release.records import Candidate, Planned, SampleSummary
from services.common.models import FINAL_ATTEMPT_STATUSES

Row = dict[str, Any]

_JOINED = ("SELECT a.*, s.status AS slot_status, s.attempt_id AS live_attempt_id, r.status AS release_status, "
           "       r.spec_json, r.root{extra} "
           "FROM attempts a JOIN slots s ON s.release_id = a.release_id AND s.slot = a.slot "
           "JOIN releases r ON r.id = a.release_id WHERE {where}")
_LOCKED = _JOINED.replace("{extra}", "") + " FOR UPDATE OF a, s"


def lock_attempt(conn: Connection, attempt_id: int) -> Row | None:
    """The attempt row joined with its release and slot, locked (FOR UPDATE of the attempt and slot)."""
    row = conn.execute(text(_LOCKED.format(where="a.id = :id")), {"id": attempt_id}).mappings().first()
    return dict(row) if row else None


_IN_DOUBT = ("a.status = 'running' AND a.started_at < pg_postmaster_start_time() "
             "AND now() < pg_postmaster_start_time() + make_interval(secs => :grace)")
"""True when the attempt is running since before the database server's restart, within ``:grace`` seconds
of it: its free slot lock does not mean that its worker is gone (see :func:`running_attempts`)."""


DELIVERY = _JOINED.format(where="a.id = :id", extra=f", ({_IN_DOUBT}) AS in_doubt").replace(
    "SELECT a.*", "SELECT pg_try_advisory_lock(CAST(a.release_id AS integer), a.slot) AS locked, a.*", 1)
"""A delivery's first statement (:func:`~services.common.store.locks.delivery_lock`): the attempt's slot lock
taken, and the row it decides on: the attempt joined with its slot and release as :func:`lock_attempt` reads
it, plus ``in_doubt`` (:data:`_IN_DOUBT`); parameters ``id`` and ``grace``.

The row is as of the statement's start, which may precede the release of the lock by a delivery that
finished meanwhile: only the refusals are decided on it. :func:`start` locks the attempt and its slot and
starts it only while it is still live (a cancel or a finished delivery leaves nothing to start).
"""


_START = (
    # One statement starts a delivery: the attempt and slot rows locked while the attempt is still live
    # (a cancel or another delivery's outcome committed meanwhile leaves nothing to start), the signature claimed for the slot unless held
    # (by this slot already: a re-delivery, or planned by the scheduler), and the attempt marked running
    # only when the slot holds the signature. ``holder`` is 0 when a concurrent claim by another slot
    # committed after this statement's snapshot (never this slot's: the caller holds the slot's lock).
    "WITH live AS (SELECT a.id FROM attempts a JOIN slots s ON s.release_id = a.release_id AND s.slot = a.slot "
    "  JOIN releases r ON r.id = a.release_id WHERE a.id = :id AND a.status IN ('queued', 'running') "
    "  AND s.status = 'active' AND s.attempt_id = a.id AND r.status = 'running' FOR UPDATE OF a, s), "
    "claimed AS (INSERT INTO signatures (release_id, signature, slot) SELECT :r, :sig, :s FROM live "
    "  ON CONFLICT ON CONSTRAINT uq_signatures_release_signature DO NOTHING RETURNING slot), "
    "holder AS (SELECT coalesce((SELECT slot FROM claimed), "
    "  (SELECT slot FROM signatures WHERE release_id = :r AND signature = :sig), 0) AS slot), "
    "started AS (UPDATE attempts SET status = 'running', deliveries = deliveries + 1, started_at = now(), "
    "  worker = :w, signature = :sig WHERE id IN (SELECT id FROM live) AND (SELECT slot FROM holder) = :s "
    "  RETURNING id) "
    "SELECT EXISTS (SELECT 1 FROM live), (SELECT slot FROM holder)")


def start(conn: Connection, attempt: Row, signature: str, worker: str) -> int | None:
    """Claim ``signature`` for the attempt's slot and mark the attempt running, in one statement (the caller
    holds the slot's lock). Returns the slot holding the signature (the attempt's own: it started; another,
    or 0: it did not, the caller records the duplicate), or None when the attempt is no longer startable."""
    live, holder = conn.execute(text(_START), {"id": attempt["id"], "r": attempt["release_id"], "s": attempt["slot"],
                                               "sig": signature, "w": worker}).one()
    return int(holder) if live else None


def accept(conn: Connection, release_id: int, candidate: Candidate, summary: SampleSummary, worker: str | None,
           wall_s: float | None) -> str:
    """Record a committed sample in one statement (the caller holds the slot's lock): the accepting statement
    of the attempt (release, slot, attempt number) locked by the statement itself while it is live and its
    slot is not done. ``"accepted"``, ``"duplicate"`` (final already, or the slot holds a sample; nothing
    changed) or ``"quota_full"``; raises IntegrityError when another sample holds the signature."""
    live, has, bumped = conn.execute(text(_ACCEPT_LIVE), {
        "r": release_id, "s": candidate.slot, "a": candidate.attempt, "sid": summary.sample_id,
        "rel": summary.relpath, "lvl": summary.level, "tpl": summary.template, "cat": summary.category,
        "sig": summary.signature, "hashes": json.dumps(summary.hashes, sort_keys=True),
        "timings": json.dumps(summary.timings), "worker": worker, "wall": wall_s}).one()
    if not live or has:
        return "duplicate"
    return "accepted" if bumped else "quota_full"


def lock_attempt_at(conn: Connection, release_id: int, slot: int, attempt: int) -> Row | None:
    """:func:`lock_attempt` of the attempt (release, slot, attempt number)."""
    row = conn.execute(text(_LOCKED.format(where="a.release_id = :r AND a.slot = :s AND a.attempt = :a")),
                       {"r": release_id, "s": slot, "a": attempt}).mappings().first()
    return dict(row) if row else None


def is_final(attempt: Row) -> bool:
    return attempt["status"] in FINAL_ATTEMPT_STATUSES


def candidate_of(attempt: Row) -> Candidate:
    """The planner candidate an attempt row carries."""
    return Candidate(slot=int(attempt["slot"]), attempt=int(attempt["attempt"]), level=int(attempt["level"]),
                     template=str(attempt["template"]), seed=int(attempt["seed"]))


def planned_of(attempt: Row) -> Planned:
    """The candidate and claimed signature of an attempt row."""
    return Planned(candidate_of(attempt), attempt.get("signature"))


_ACCEPT_LIVE = (
    # One statement (one round trip) does what the accepting transaction does: every part sees the state
    # before the statement, and each write is conditioned on the quota's increment. It finds the attempt
    # (release, slot, attempt number) itself and locks it with its slot while it is live (not final, the slot
    # not done); that gates the increment, and the sample's attempt id, seed and storage path come from it.
    "WITH live AS (SELECT a.id, a.seed, r.root FROM attempts a JOIN slots s ON s.release_id = a.release_id "
    "  AND s.slot = a.slot JOIN releases r ON r.id = a.release_id WHERE a.release_id = :r AND a.slot = :s "
    "  AND a.attempt = :a AND a.status NOT IN ('accepted', 'failed', 'cancelled') AND s.status <> 'done' "
    "  FOR UPDATE OF a, s), "
    "has AS (SELECT EXISTS (SELECT 1 FROM samples WHERE release_id = :r AND slot = :s) AS v), "
    "bumped AS (UPDATE quotas SET accepted = accepted + 1 WHERE release_id = :r AND level = :lvl "
    "  AND accepted < target AND EXISTS (SELECT 1 FROM live) AND NOT (SELECT v FROM has) RETURNING accepted), "
    "ins AS (INSERT INTO samples (release_id, slot, sample_id, relpath, level, template, category, attempt, "
    "  attempt_id, seed, signature, hashes, timings, storage_path, worker, wall_s) "
    "  SELECT CAST(:r AS bigint), CAST(:s AS integer), CAST(:sid AS text), CAST(:rel AS text), "
    "  CAST(:lvl AS smallint), CAST(:tpl AS text), CAST(:cat AS text), CAST(:a AS integer), live.id, live.seed, "
    "  CAST(:sig AS text), CAST(:hashes AS jsonb), CAST(:timings AS jsonb), live.root || '/' || CAST(:rel AS text), "
    "  CAST(:worker AS text), CAST(:wall AS double precision) FROM bumped, live RETURNING slot), "
    "att AS (UPDATE attempts SET status = 'accepted', outcome = 'accepted', message = '', worker = :worker, "
    "  wall_s = :wall, finished_at = now() WHERE id = (SELECT id FROM live) AND EXISTS (SELECT 1 FROM bumped) "
    "  RETURNING id), "
    "sl AS (UPDATE slots SET status = 'done', updated_at = now() WHERE release_id = :r AND slot = :s "
    "  AND EXISTS (SELECT 1 FROM bumped) RETURNING slot), "
    # The sample that meets the last quota hands the release to the packager at once: the quotas as
    # they were plus this increment. A concurrent increment this snapshot misses only makes the sum
    # smaller (never an early hand-off); the scheduler's hand-off catches that case on its next pass.
    "handed AS (UPDATE releases SET status = 'packaging', quotas_met_at = now(), updated_at = now() "
    "  WHERE id = :r AND status = 'running' AND EXISTS (SELECT 1 FROM bumped) "
    "  AND (SELECT sum(accepted) + 1 = sum(target) FROM quotas WHERE release_id = :r) RETURNING id) "
    "SELECT EXISTS (SELECT 1 FROM live), (SELECT v FROM has), EXISTS (SELECT 1 FROM bumped)")


def record_failure(conn: Connection, attempt: Row, reason: str, message: str, worker: str | None,
                   wall_s: float | None, max_attempts: int) -> bool:
    """Record a failed attempt and move its slot on (re-planned by the scheduler with the next attempt).

    Releases the attempt's signature claim (unless the failure is that claim), marks the slot
    exhausted at the attempt cap. Returns False when the attempt was final already (nothing changed).
    """
    done = conn.execute(text("UPDATE attempts SET status = 'failed', outcome = :reason, message = :msg, worker = :w, "
                             "wall_s = :wall, finished_at = now() "
                             "WHERE id = :id AND status NOT IN ('accepted', 'failed', 'cancelled') RETURNING id"),
                        {"id": attempt["id"], "reason": reason, "msg": (message or "")[:2000], "w": worker,
                         "wall": wall_s}).first()
    if done is None:
        return False
    _failure_row(conn, attempt, reason, message, worker, final=True)
    if attempt.get("signature") and reason != "duplicate_signature":
        conn.execute(text("DELETE FROM signatures WHERE release_id = :r AND signature = :sig AND slot = :s"),
                     {"r": attempt["release_id"], "sig": attempt["signature"], "s": attempt["slot"]})
    exhausted = attempt["attempt"] + 1 >= max_attempts
    conn.execute(text("UPDATE slots SET status = :st, next_attempt = GREATEST(next_attempt, :n), updated_at = now() "
                      "WHERE release_id = :r AND slot = :s AND status = 'active' AND attempt_id = :aid"),
                 {"st": "exhausted" if exhausted else "pending", "n": attempt["attempt"] + 1,
                  "r": attempt["release_id"], "s": attempt["slot"], "aid": attempt["id"]})
    return True


def running_attempts(conn: Connection, restart_grace_s: float) -> list[tuple[int, int, int]]:
    """(attempt id, release id, slot) of the running attempts of running releases whose slot lock can
    tell whether their worker is alive.

    A session advisory lock dies with its connection, so a free lock means a dead worker, except
    after the database server restarted: the restart dropped every lock, live workers' too. An
    attempt started before the server's start is therefore left alone until ``restart_grace_s``
    after it (at most the worker's hard time limit: by then a live worker has finished it or been
    killed); its committed folder, if any, is adopted by the reconciler meanwhile.
    """
    return [tuple(r) for r in conn.execute(text(
        "SELECT a.id, a.release_id, a.slot FROM attempts a JOIN releases r ON r.id = a.release_id "
        "WHERE a.status = 'running' AND r.status = 'running' AND (a.started_at >= pg_postmaster_start_time() "
        "  OR now() >= pg_postmaster_start_time() + make_interval(secs => :grace)) ORDER BY a.id"),
        {"grace": float(restart_grace_s)}).all()]


def lock_lost_running(conn: Connection, restart_grace_s: float) -> list[int]:
    """Ids of the :func:`running_attempts` whose slot lock is free (their worker is gone), in one statement;
    each of their slot locks is taken for the rest of the caller's transaction (the others are not touched)."""
    return [int(aid) for (aid,) in conn.execute(text(
        "SELECT t.id FROM (SELECT a.id, a.release_id, a.slot FROM attempts a JOIN releases r ON r.id = a.release_id "
        "  WHERE a.status = 'running' AND r.status = 'running' AND (a.started_at >= pg_postmaster_start_time() "
        "    OR now() >= pg_postmaster_start_time() + make_interval(secs => :grace)) ORDER BY a.id OFFSET 0) t "
        "WHERE pg_try_advisory_xact_lock(CAST(t.release_id AS integer), t.slot)"),
        {"grace": float(restart_grace_s)})]


def slots_in_doubt(conn: Connection, release_id: int, restart_grace_s: float) -> set[int]:
    """Slots of ``release_id`` whose running attempt started before the database server's restart, within
    ``restart_grace_s`` of it: their free lock says nothing (see :func:`running_attempts`)."""
    return {int(s) for (s,) in conn.execute(text(
        "SELECT slot FROM attempts WHERE release_id = :r AND status = 'running' "
        "AND started_at < pg_postmaster_start_time() "
        "AND now() < pg_postmaster_start_time() + make_interval(secs => :grace)"),
        {"r": release_id, "grace": float(restart_grace_s)})}


def record_lost_delivery(conn: Connection, attempt: Row, message: str, worker: str | None) -> None:
    """A delivery of the attempt died with its worker: log it (the attempt itself is retried)."""
    _failure_row(conn, attempt, "worker_lost", message, worker, final=False)


def _failure_row(conn: Connection, attempt: Row, reason: str, message: str, worker: str | None, final: bool) -> None:
    conn.execute(text("INSERT INTO failures (release_id, slot, attempt, attempt_id, template, seed, reason, message, "
                      "worker, final) VALUES (:r, :s, :a, :aid, :tpl, :seed, :reason, :msg, :w, :final)"),
                 {"r": attempt["release_id"], "s": attempt["slot"], "a": attempt["attempt"], "aid": attempt["id"],
                  "tpl": attempt["template"], "seed": int(attempt["seed"]), "reason": reason,
                  "msg": (message or "")[:2000], "w": worker, "final": final})


def mark_running(conn: Connection, attempt_id: int, worker: str, signature: str | None = None) -> None:
    """A delivery starts the attempt (the caller holds the slot's lock), with the signature it claimed if any."""
    conn.execute(text("UPDATE attempts SET status = 'running', deliveries = deliveries + 1, started_at = now(), "
                      "worker = :w, signature = coalesce(CAST(:sig AS text), signature) WHERE id = :id"),
                 {"id": attempt_id, "w": worker, "sig": signature})


def requeue(conn: Connection, attempt_id: int) -> None:
    """A running attempt whose worker is gone goes back to the queue (to be published again)."""
    conn.execute(text("UPDATE attempts SET status = 'queued', dispatched_at = NULL WHERE id = :id"), {"id": attempt_id})


def queue_planned(conn: Connection, release_id: int, planned: list[Planned], dispatched_by: str) -> dict[int, int]:
    """The attempt rows of planned candidates (one per pending slot), queued and counted as published once,
    and their slots activated with them as live attempts (a slot no longer pending is left alone), in one
    statement; returns slot -> attempt id."""
    if not planned:
        return {}
    cs = [p.candidate for p in planned]
    rows = conn.execute(text(
        "WITH ins AS (INSERT INTO attempts (release_id, slot, attempt, level, template, seed, signature, status, "
        "  dispatched_at, dispatches, dispatched_by) "
        "SELECT :r, t.slot, t.attempt, t.level, t.template, t.seed, t.sig, 'queued', now(), 1, :me "
        "FROM unnest(CAST(:slots AS integer[]), CAST(:attempts AS integer[]), CAST(:levels AS smallint[]), "
        "  CAST(:templates AS text[]), CAST(:seeds AS bigint[]), CAST(:sigs AS text[])) WITH ORDINALITY "
        "  AS t(slot, attempt, level, template, seed, sig, n) ORDER BY t.n RETURNING slot, attempt, id), "
        "act AS (UPDATE slots s SET status = 'active', attempt_id = ins.id, next_attempt = ins.attempt + 1, "
        "  updated_at = now() FROM ins WHERE s.release_id = :r AND s.slot = ins.slot AND s.status = 'pending' "
        "  RETURNING s.slot) "
        "SELECT slot, id FROM ins"),
        {"r": release_id, "slots": [c.slot for c in cs], "attempts": [c.attempt for c in cs],
         "levels": [c.level for c in cs], "templates": [c.template for c in cs], "seeds": [c.seed for c in cs],
         "sigs": [p.signature for p in planned], "me": dispatched_by}).all()
    return {int(slot): int(aid) for slot, aid in rows}


def insert_unplanned_failure(conn: Connection, release_id: int, candidate: Candidate, signature: str | None,
                             reason: str, message: str) -> None:
    """An attempt that failed in the scheduler (never dispatched): its row and its failure row."""
    row = {"release_id": release_id, "slot": candidate.slot, "attempt": candidate.attempt, "level": candidate.level,
           "template": candidate.template, "seed": candidate.seed}
    aid = conn.execute(text(
        "INSERT INTO attempts (release_id, slot, attempt, level, template, seed, signature, status, outcome, "
        "  message, worker, finished_at) "
        "VALUES (:release_id, :slot, :attempt, :level, :template, :seed, :sig, 'failed', :reason, :msg, :w, now()) "
        "RETURNING id"), {**row, "sig": signature, "reason": reason, "msg": message[:2000], "w": "scheduler"}
    ).scalar_one()
    conn.execute(text("INSERT INTO failures (release_id, slot, attempt, attempt_id, template, seed, reason, message, "
                      "worker, final) VALUES (:release_id, :slot, :attempt, :aid, :template, :seed, :reason, :msg, "
                      "'scheduler', true)"), {**row, "aid": aid, "reason": reason, "msg": message[:2000]})


def live_attempt(conn: Connection, release_id: int, slot: int) -> tuple[bool, Row | None]:
    """(whether the slot holds a sample, its live attempt unless that attempt is final)."""
    row = conn.execute(text(
        "SELECT s.status AS slot_status, s.attempt_id, "
        "  EXISTS (SELECT 1 FROM samples x WHERE x.release_id = s.release_id AND x.slot = s.slot) AS has "
        "FROM slots s WHERE s.release_id = :r AND s.slot = :s"), {"r": release_id, "s": slot}).mappings().first()
    if row is None:
        return False, None
    if row["has"]:
        return True, None
    if row["attempt_id"] is None:
        return False, None
    live = conn.execute(text("SELECT a.*, r.root FROM attempts a JOIN releases r ON r.id = a.release_id "
                             "WHERE a.id = :id"), {"id": row["attempt_id"]}).mappings().first()
    return False, (dict(live) if live is not None and not is_final(dict(live)) else None)


def recorded_relpaths(conn: Connection, release_id: int) -> set[str]:
    return {str(r[0]) for r in conn.execute(text("SELECT relpath FROM samples WHERE release_id = :r"),
                                            {"r": release_id})}


# reading in the embedded state's shapes (what package_release takes) ----------------------------------
def sample_rows(engine: Engine, release_id: int, batch: int = 2000) -> list[dict[str, Any]]:
    """``ReleaseState.samples()`` rows of a release, streamed from a server-side cursor in slot order."""
    cols = ("slot", "sample_id", "relpath", "level", "template", "category", "attempt", "seed", "signature",
            "hashes", "timings")
    out: list[dict[str, Any]] = []
    with engine.connect() as conn:
        result = conn.execution_options(stream_results=True, yield_per=batch).execute(
            text(f"SELECT {', '.join(cols)} FROM samples WHERE release_id = :r ORDER BY slot"), {"r": release_id})
        for row in result:
            rec = dict(zip(cols, row, strict=True))
            rec["seed"] = int(rec["seed"])
            out.append(rec)
    return out


def attempt_rows(engine: Engine, release_id: int, batch: int = 2000) -> list[dict[str, Any]]:
    """``ReleaseState.attempts()`` rows: every final (accepted or failed) attempt, in (slot, attempt) order."""
    cols = ("slot", "attempt", "template", "seed", "outcome", "message", "wall_s", "worker")
    out: list[dict[str, Any]] = []
    with engine.connect() as conn:
        result = conn.execution_options(stream_results=True, yield_per=batch).execute(
            text(f"SELECT {', '.join(cols)} FROM attempts WHERE release_id = :r AND status IN ('accepted', 'failed') "
                 "ORDER BY slot, attempt"), {"r": release_id})
        for row in result:
            rec = dict(zip(cols, row, strict=True))
            rec["seed"] = int(rec["seed"])
            out.append(rec)
    return out
