"""One distributed release of N real samples on a private stack: wall time, samples/s, packager peak memory.

Usage: python bench/bench_release.py [--samples 10000] [--workers 2] [--seed 0] [--folder DIR]

Starts a private PostgreSQL and redis-server (``bench/stack.py``; the system servers are not touched), the
Celery workers, one scheduler and the packager, submits one release and polls it every 2 s until it is
complete; prints progress every minute, then one JSON line: seconds until the quotas were met and until the
release was complete, samples/s, the packager's peak resident memory (VmHWM) and the release folder (kept
under ``--folder``; check it with ``cadforge verify``).
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
import uuid
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench.stack import PrivatePostgres, PrivateRedis, Stack  # noqa: E402


def _peak_kb(pid: int) -> int:
    try:
        with open(f"/proc/{pid}/status") as fh:
            return next((int(line.split()[1]) for line in fh if line.startswith("VmHWM")), 0)
    except OSError:
        return 0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=10000)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--folder", type=Path, default=None, help="where the stack and the release go (default: a new temporary folder)")
    args = ap.parse_args()
    from sqlalchemy import text

    from cadforge.release.spec import ReleaseSpec
    from services.common import store
    from services.common.db import dispose_all, engine_for

    tmp = args.folder or Path(tempfile.mkdtemp(prefix="cadforge-release-"))
    pg, redis = PrivatePostgres(tmp / "pg"), PrivateRedis(tmp / "redis")
    pg.start()
    redis.start()
    url = pg.create_database("cadforge")
    stack = Stack(tmp / "stack", url, redis.url, f"cadforge-release-{uuid.uuid4().hex[:6]}", CADFORGE_LOG_LEVEL="WARNING",
                  CADFORGE_QUEUE_DEPTH=2 * args.workers)
    try:
        names = [f"w{i}" for i in range(args.workers)]
        for name in names:
            stack.worker(name)
        while not all("ready." in (stack.logs / f"{n}.log").read_text(errors="replace") for n in names):
            time.sleep(1)
        stack.scheduler()
        packager = stack.packager()
        engine = engine_for(url)
        with engine.begin() as conn:
            rid = store.create_release(conn, ReleaseSpec(name="bench", samples=args.samples, seed=args.seed))

        def scalar(sql: str) -> object:
            with engine.connect() as conn:
                return conn.execute(text(sql), {"r": rid}).scalar_one()

        start, met, peak, shown, status = time.time(), None, 0, 0.0, "pending"
        while status not in ("complete", "failed", "cancelled"):
            time.sleep(2)
            status = str(scalar("SELECT status FROM releases WHERE id = :r"))
            peak = max(peak, _peak_kb(packager.pid))
            if met is None and status not in ("pending", "running"):
                met = time.time() - start
            if time.time() - shown >= 60:
                accepted = scalar("SELECT coalesce(sum(accepted), 0) FROM quotas WHERE release_id = :r")
                print(f"{time.time() - start:.0f} s: {status}, {accepted} accepted", flush=True)
                shown = time.time()
        total = time.time() - start
        root = stack.storage / str(scalar("SELECT root FROM releases WHERE id = :r"))
        print(json.dumps({"samples": args.samples, "workers": args.workers, "status": status, "quotas_met_s": met,
                          "complete_s": total, "samples_per_s_to_quotas": args.samples / met if met else None,
                          "samples_per_s_complete": args.samples / total, "packager_peak_rss_mb": peak / 1024,
                          "release": str(root)}), flush=True)
    finally:
        stack.stop()
        dispose_all()
        redis.stop()
        pg.stop()


if __name__ == "__main__":
    main()
