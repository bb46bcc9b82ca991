"""Soak: one long embedded release and one long distributed release; is the workers' footprint flat?

Usage: python bench/soak.py [--embedded 2000] [--distributed 1000] [--workers 2] [--seed 0]
           [--interval 2] [--warmup 0.1] [--keep]

The embedded route is ``cadforge generate`` (its main process and pool processes are the
workers); the distributed route runs Celery workers, a scheduler and a packager against a
private PostgreSQL and a private redis-server (``bench/stack.py``; the system servers are not
touched), the workers' footprint being their Celery main processes and pool children. Every
``--interval`` seconds the bench reads from /proc the resident memory (VmRSS) and the open file
descriptors summed over those processes (the per-candidate sandbox children, which live for one
candidate, are left out), and the release's accepted count. It prints the readings at start
(0%), 10%, 25%, 50% (middle), 75%, 90% and at the end (100%), and whether each figure is flat:
the readings after the warm-up (the first ``--warmup`` of the samples) stay within 10% of each
other (max / min <= 1.10). ``--embedded 0`` or ``--distributed 0`` skips a route. The last line
is the figures as JSON.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sqlite3
import subprocess
import sys
import tempfile
import time
import uuid
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bench.stack import ROOT as _ROOT  # noqa: E402
from bench.stack import PrivatePostgres, PrivateRedis, Stack, children, footprint, purge_queue, wait_for

FRACTIONS = (0.0, 0.1, 0.25, 0.5, 0.75, 0.9, 1.0)
FLAT = 1.10


@dataclass
class Reading:
    t_s: float
    done: int
    processes: int
    rss_mb: float
    fds: int


@dataclass
class RouteFigures:
    route: str
    samples: int
    seconds: float
    readings: list[Reading]
    rss_flat: bool
    fds_flat: bool
    rss_spread: float
    fds_spread: float


def _spread(values: list[float]) -> float:
    return max(values) / min(values) - 1 if values and min(values) > 0 else 0.0


def summarise(route: str, samples: int, seconds: float, readings: list[Reading], warmup: float) -> RouteFigures:
    """The readings nearest each fraction of the samples; flat when those after the warm-up are within 10%."""
    picked: list[Reading] = []
    for f in FRACTIONS:
        target = f * samples
        if f == 1.0:
            best = readings[-1]
        else:
            best = min(readings, key=lambda r: (abs(r.done - target), r.t_s))
        if best not in picked:
            picked.append(best)
    after = [r for r in picked if r.done >= warmup * samples]
    rss, fds = _spread([r.rss_mb for r in after]), _spread([float(r.fds) for r in after])
    return RouteFigures(route, samples, seconds, picked, rss <= FLAT - 1, fds <= FLAT - 1, rss, fds)


def watch(pids_of: Callable[[], list[int]], done_of: Callable[[], int], finished: Callable[[], bool],
          interval: float, samples: int, route: str) -> tuple[float, list[Reading]]:
    """Read the footprint every ``interval`` s until ``finished()``; (seconds, readings).

    Prints a reading each time another 5% of the samples is accepted (a cut-short soak still says something).
    """
    started, readings, step = time.perf_counter(), [], -1
    while True:
        end = finished()
        pids = pids_of()
        if pids:
            fp = footprint(pids)
            if fp.processes:
                r = Reading(round(time.perf_counter() - started, 1), done_of(), fp.processes, round(fp.rss_mb, 1),
                            fp.fds)
                readings.append(r)
                if 20 * r.done // samples > step:
                    step = 20 * r.done // samples
                    print(f"  [{route}] t {r.t_s:7.0f} s  {r.done:5d}/{samples}  {r.processes} processes  "
                          f"RSS {r.rss_mb:8.1f} MB  fds {r.fds}", flush=True)
        if end:
            return time.perf_counter() - started, readings
        time.sleep(interval)


def _sqlite_count(path: Path) -> int:
    try:
        conn = sqlite3.connect(f"file:{path}?mode=ro", uri=True, timeout=1)
        try:
            return int(conn.execute("SELECT count(*) FROM samples").fetchone()[0])
        finally:
            conn.close()
    except sqlite3.Error:
        return 0


def soak_embedded(samples: int, workers: int, seed: int, tmp: Path, interval: float, warmup: float) -> RouteFigures:
    out = tmp / "embedded"
    log = open(tmp / "embedded.log", "ab")
    proc = subprocess.Popen([sys.executable, "-m", "cadforge.cli", "generate", "--out", str(out), "--samples",
                             str(samples), "--workers", str(workers), "--seed", str(seed), "--no-progress"],
                            cwd=_ROOT, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
    # the main process and its pool processes (not the per-candidate sandbox children)
    seconds, readings = watch(lambda: [proc.pid, *children(proc.pid)], lambda: _sqlite_count(out / ".cadforge" / "state.sqlite"),
                              lambda: proc.poll() is not None, interval, samples,
                              "embedded")
    if proc.returncode != 0:
        raise SystemExit(f"cadforge generate exited {proc.returncode}; see {tmp / 'embedded.log'}")
    readings = [r for r in readings if r.processes > 1] or readings  # from the pool's start
    return summarise("embedded", samples, seconds, readings, warmup)


def soak_distributed(samples: int, workers: int, seed: int, tmp: Path, interval: float, warmup: float) -> RouteFigures:
    from sqlalchemy import text

    from cadforge.release.spec import ReleaseSpec
    from services.common import store
    from services.common.db import dispose_all, engine_for

    pg, redis = PrivatePostgres(tmp / "pg"), PrivateRedis(tmp / "redis")
    pg.start()
    redis.start()
    stack = None
    try:
        url = pg.create_database("cadforge")
        stack = Stack(tmp / "stack", url, redis.url, f"cadforge-soak-{uuid.uuid4().hex[:8]}",
                      CADFORGE_LOG_LEVEL="WARNING", CADFORGE_RECONCILE_S=60, CADFORGE_QUEUE_DEPTH=2 * workers)
        names = [f"w{i}" for i in range(workers)]
        for name in names:
            stack.worker(name)
        wait_for(lambda: all("ready." in (stack.logs / f"{n}.log").read_text(errors="replace") for n in names), 180,
                 "the workers to start", stack)
        stack.scheduler()
        stack.packager()
        engine = engine_for(url)
        with engine.begin() as conn:
            rid = store.create_release(conn, ReleaseSpec(name="soak", samples=samples, seed=seed))

        def status() -> str:
            with engine.connect() as conn:
                return conn.execute(text("SELECT status FROM releases WHERE id = :r"), {"r": rid}).scalar_one()

        def done() -> int:
            with engine.connect() as conn:
                return int(conn.execute(text("SELECT coalesce(sum(accepted), 0) FROM quotas WHERE release_id = :r"),
                                        {"r": rid}).scalar_one())

        def pids() -> list[int]:
            mains = [stack.procs[n].pid for n in names]
            return mains + [c for m in mains for c in children(m)]

        seconds, readings = watch(pids, done, lambda: status() not in ("pending", "running"), interval, samples,
                                  "distributed")
        final = status()
        if final not in ("packaging", "complete"):
            raise SystemExit(f"the distributed release ended {final}\n{stack.tails()}")
        return summarise("distributed", samples, seconds, readings, warmup)
    finally:
        if stack is not None:
            stack.stop()
            purge_queue(redis.url, stack.queue)
        dispose_all()
        redis.stop()
        pg.stop()


def report(fig: RouteFigures) -> None:
    print(f"{fig.route}: {fig.samples} samples in {fig.seconds:.0f} s ({fig.samples / fig.seconds:.2f}/s)", flush=True)
    print(f"  {'when':>6} {'t (s)':>7} {'samples':>8} {'procs':>6} {'RSS (MB)':>9} {'fds':>5}")
    for r in fig.readings:
        print(f"  {100 * r.done / fig.samples:5.0f}% {r.t_s:7.0f} {r.done:8d} {r.processes:6d} {r.rss_mb:9.1f} {r.fds:5d}")
    print(f"  RSS after warm-up: spread {100 * fig.rss_spread:.1f}% -> {'flat' if fig.rss_flat else 'NOT flat'}; "
          f"fds: spread {100 * fig.fds_spread:.1f}% -> {'flat' if fig.fds_flat else 'NOT flat'}", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--embedded", type=int, default=2000, help="samples of the embedded release (0: skip)")
    ap.add_argument("--distributed", type=int, default=1000, help="samples of the distributed release (0: skip)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--interval", type=float, default=2.0, help="seconds between readings")
    ap.add_argument("--warmup", type=float, default=0.1, help="fraction of the samples before flatness is judged")
    ap.add_argument("--keep", action="store_true", help="keep the temporary folder")
    args = ap.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="cadforge-soak-"))
    print(f"soak: folder {tmp}", flush=True)
    figures: list[RouteFigures] = []
    try:
        if args.embedded:
            figures.append(soak_embedded(args.embedded, args.workers, args.seed, tmp, args.interval, args.warmup))
            report(figures[-1])
        if args.distributed:
            figures.append(soak_distributed(args.distributed, args.workers, args.seed, tmp, args.interval,
                                            args.warmup))
            report(figures[-1])
        print(json.dumps([asdict(f) for f in figures]))
    finally:
        if not args.keep:
            shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
