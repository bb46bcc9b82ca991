"""The embedded release store in SQLite (:class:`~cadforge.release.store.ReleaseStore` of ``cadforge generate``).

Slots, attempts, the signature table and accepted samples.

The database lives at ``<release>/.cadforge/state.sqlite``. One process (the embedded
scheduler) writes it; every change is one transaction, so a kill -9 at any moment leaves a
consistent state to resume from.
"""

from __future__ import annotations

import json
import sqlite3
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from cadforge.errors import SpecMismatch
from cadforge.release.records import Candidate, SampleSummary
from cadforge.release.store import Recorded

SCHEMA = """
CREATE TABLE IF NOT EXISTS release (
    id INTEGER PRIMARY KEY CHECK (id = 1),
    spec TEXT NOT NULL,
    status TEXT NOT NULL,
    created REAL NOT NULL,
    updated REAL NOT NULL
);
CREATE TABLE IF NOT EXISTS slots (
    slot INTEGER PRIMARY KEY,
    level INTEGER NOT NULL,
    status TEXT NOT NULL DEFAULT 'pending',      -- pending | done | exhausted
    next_attempt INTEGER NOT NULL DEFAULT 0
);
CREATE TABLE IF NOT EXISTS attempts (
    slot INTEGER NOT NULL,
    attempt INTEGER NOT NULL,
    template TEXT NOT NULL,
    seed INTEGER NOT NULL,
    outcome TEXT NOT NULL,                       -- accepted | a failure reason
    message TEXT NOT NULL DEFAULT '',
    wall_s REAL,
    worker TEXT,
    PRIMARY KEY (slot, attempt)
);
CREATE TABLE IF NOT EXISTS signatures (
    signature TEXT PRIMARY KEY,
    slot INTEGER NOT NULL
);
CREATE TABLE IF NOT EXISTS samples (
    slot INTEGER PRIMARY KEY,
    sample_id TEXT NOT NULL UNIQUE,
    relpath TEXT NOT NULL UNIQUE,
    level INTEGER NOT NULL,
    template TEXT NOT NULL,
    category TEXT NOT NULL,
    attempt INTEGER NOT NULL,
    seed INTEGER NOT NULL,
    signature TEXT NOT NULL UNIQUE,
    hashes TEXT NOT NULL,
    timings TEXT NOT NULL
);
"""


class SqliteReleaseStore:
    """SQLite-backed state of one embedded release (one writer: the embedded scheduler)."""

    duplicate_message = "signature {short} already accepted"

    def __init__(self, path: Path):
        path.parent.mkdir(parents=True, exist_ok=True)
        self.path = path
        self.db = sqlite3.connect(path, isolation_level=None, timeout=30)
        self.db.execute("PRAGMA journal_mode=WAL")
        self.db.execute("PRAGMA synchronous=FULL")
        self.db.executescript(SCHEMA)

    def close(self) -> None:
        self.db.close()

    @contextmanager
    def transaction(self) -> Iterator[sqlite3.Connection]:
        self.db.execute("BEGIN IMMEDIATE")
        try:
            yield self.db
        except BaseException:
            self.db.execute("ROLLBACK")
            raise
        self.db.execute("COMMIT")

    # release ------------------------------------------------------------------------------------
    def stored_spec(self) -> str | None:
        row = self.db.execute("SELECT spec FROM release WHERE id = 1").fetchone()
        return str(row[0]) if row else None

    def initialise(self, spec_json: str, slot_levels: list[int]) -> None:
        """Create the release rows, or check that the stored release is this one."""
        stored = self.stored_spec()
        if stored is not None:
            if json.loads(stored) != json.loads(spec_json):
                raise SpecMismatch("the output folder holds a different release (its spec differs); "
                                   "choose another --out or repeat the original options")
            return
        now = time.time()
        with self.transaction() as db:
            db.execute("INSERT INTO release VALUES (1, ?, 'running', ?, ?)", (spec_json, now, now))
            db.executemany("INSERT INTO slots (slot, level) VALUES (?, ?)",
                           [(i + 1, lvl) for i, lvl in enumerate(slot_levels)])

    def set_status(self, status: str) -> None:
        self.db.execute("UPDATE release SET status = ?, updated = ? WHERE id = 1", (status, time.time()))

    # planning -------------------------------------------------------------------------------------
    def pending_slots(self) -> list[tuple[int, int]]:
        """(slot, next_attempt) of every slot still to fill, in slot order."""
        rows = self.db.execute("SELECT slot, next_attempt FROM slots WHERE status = 'pending' ORDER BY slot")
        return [(int(s), int(n)) for s, n in rows]

    def claim_signature(self, slot: int, signature: str) -> int:
        with self.transaction() as db:
            row = db.execute("SELECT slot FROM signatures WHERE signature = ?", (signature,)).fetchone()
            if row is None:
                db.execute("INSERT INTO signatures VALUES (?, ?)", (signature, slot))
                return slot
            return int(row[0])

    def record_unplanned(self, candidate: Candidate, signature: str | None, reason: str, message: str) -> None:
        self._fail(candidate, signature, reason, message, None, "scheduler", exhausted=False)  # the engine exhausts

    def exhaust(self, slot: int, next_attempt: int) -> None:
        self.db.execute("UPDATE slots SET next_attempt = ?, status = 'exhausted' WHERE slot = ?", (next_attempt, slot))

    # recording ------------------------------------------------------------------------------------
    def record_failure(self, candidate: Candidate, signature: str | None, reason: str, message: str,
                       wall_s: float | None, worker: str | None, max_attempts: int) -> bool:
        self._fail(candidate, signature, reason, message, wall_s, worker, exhausted=candidate.attempt + 1 >= max_attempts)
        return True

    def _fail(self, c: Candidate, signature: str | None, reason: str, message: str, wall_s: float | None,
              worker: str | None, exhausted: bool) -> None:
        with self.transaction() as db:
            db.execute("INSERT OR REPLACE INTO attempts VALUES (?, ?, ?, ?, ?, ?, ?, ?)",
                       (c.slot, c.attempt, c.template, c.seed, reason, message[:2000], wall_s, worker))
            if signature is not None and reason != "duplicate_signature":
                db.execute("DELETE FROM signatures WHERE signature = ? AND slot = ?", (signature, c.slot))
            db.execute("UPDATE slots SET next_attempt = ?, status = ? WHERE slot = ?",
                       (c.attempt + 1, "exhausted" if exhausted else "pending", c.slot))

    def record_sample(self, candidate: Candidate, summary: SampleSummary, wall_s: float | None,
                      worker: str | None) -> Recorded:
        c = candidate
        with self.transaction() as db:
            if db.execute("SELECT 1 FROM samples WHERE slot = ?", (c.slot,)).fetchone() is not None:
                return "duplicate"
            db.execute("INSERT OR REPLACE INTO attempts VALUES (?, ?, ?, ?, 'accepted', '', ?, ?)",
                       (c.slot, c.attempt, c.template, c.seed, wall_s, worker))
            db.execute("INSERT INTO samples VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                       (c.slot, summary.sample_id, summary.relpath, summary.level, summary.template,
                        summary.category, c.attempt, c.seed, summary.signature,
                        json.dumps(summary.hashes, sort_keys=True), json.dumps(summary.timings)))
            db.execute("UPDATE slots SET status = 'done', next_attempt = ? WHERE slot = ?", (c.attempt + 1, c.slot))
        return "accepted"

    # reading --------------------------------------------------------------------------------------
    def recorded_relpaths(self) -> set[str]:
        return {str(r[0]) for r in self.db.execute("SELECT relpath FROM samples")}

    def samples(self) -> list[dict[str, Any]]:
        """Accepted samples in slot order (the rows :func:`~cadforge.release.packager.package_release` takes)."""
        cols = ("slot", "sample_id", "relpath", "level", "template", "category", "attempt", "seed", "signature",
                "hashes", "timings")
        rows = self.db.execute(f"SELECT {', '.join(cols)} FROM samples ORDER BY slot").fetchall()
        out = []
        for row in rows:
            rec = dict(zip(cols, row, strict=True))
            rec["hashes"] = json.loads(rec["hashes"])
            rec["timings"] = json.loads(rec["timings"])
            out.append(rec)
        return out

    def attempts(self) -> list[dict[str, Any]]:
        cols = ("slot", "attempt", "template", "seed", "outcome", "message", "wall_s", "worker")
        rows = self.db.execute(f"SELECT {', '.join(cols)} FROM attempts ORDER BY slot, attempt").fetchall()
        return [dict(zip(cols, r, strict=True)) for r in rows]

    def failure_count(self) -> int:
        return int(self.db.execute("SELECT COUNT(*) FROM attempts WHERE outcome != 'accepted'").fetchone()[0])

    def accepted_per_level(self) -> dict[int, int]:
        rows = self.db.execute("SELECT level, COUNT(*) FROM samples GROUP BY level").fetchall()
        return {int(lvl): int(n) for lvl, n in rows}

    def exhausted_slots(self) -> list[int]:
        return [int(r[0]) for r in self.db.execute("SELECT slot FROM slots WHERE status = 'exhausted' ORDER BY slot")]
