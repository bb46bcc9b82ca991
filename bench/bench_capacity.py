"""Capacity benchmark of the control plane: the whole distributed stack with null candidates.

Usage: python bench/bench_capacity.py [--samples 600] [--workers 4,8,16] [--schedulers 1,2] [--depth 64]
           [--real-cpu-s S | --real-samples 6] [--pg-cores 8] [--statements] [--profile] [--json FILE]

Each configuration (K worker processes x M schedulers) runs one release of ``--samples`` samples,
created through ``POST /releases`` of a running API, on a private PostgreSQL cluster and a private
redis-server (``bench/stack.py``: nobody else's load is counted), with the bench-only null pipeline
(``bench/null_pipeline.py``: the real worker task, slot locks, deferred commit and recording
transaction, but a candidate that writes a one-file sample instead of building a solid). It prints:

* sustained samples/s (between the 10th and 90th percentile of accepted samples) and the whole
  release's wall time (creation -> quotas met);
* CPU per accepted sample of each component, read from /proc (user + system, children reaped by a
  process included): scheduler(s), PostgreSQL (postmaster and every backend but this bench's own, whose
  watching queries are reported as ``bench`` by client), Redis, the API,
  Celery main processes, pool children (the task, its bookkeeping and commit) and the null
  candidates' sandbox children; ``cp`` = scheduler + PostgreSQL + Redis, the control plane;
* the queue over time: the Redis list length, queued and running attempts at tenths of the run;
* with ``--statements``: PostgreSQL statements per sample (pg_stat_statements), the most frequent;
* with ``--profile``: the scheduler's cProfile (top functions by own time; slows it down).

Then a projection: from the control plane's CPU per sample at the largest measured worker count with
one scheduler, the worker-side CPU per sample of the null run, and the real pipeline's CPU per sample
(``--real-cpu-s``, or measured by ``cadforge generate``'s engine on ``--real-samples`` samples),
the cluster size at which each control-plane component saturates (scheduler: one core; Redis: one
core; PostgreSQL: ``--pg-cores``) and the wall time of a 100,000-sample release on 64 and 256 cores.
On a 2-core machine 16 worker processes measure contention; CPU per sample stays meaningful.
"""

from __future__ import annotations

import argparse
import json
import os
import pstats
import resource
import shutil
import statistics
import sys
import tempfile
import time
import uuid
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bench.stack import PrivatePostgres, PrivateRedis, Stack, proc_stats, wait_for  # noqa: E402

API_KEY = "bench-" + uuid.uuid4().hex[:8]
TICK = os.sysconf("SC_CLK_TCK")
COMPONENTS = ("scheduler", "postgres", "redis", "api", "celery_main", "pool_child", "candidate")


@dataclass
class Run:
    workers: int
    schedulers: int
    samples: int
    wall_s: float = 0.0
    sustained_per_s: float = 0.0
    cpu_ms: dict[str, float] = field(default_factory=dict)  # per accepted sample
    host_busy: float = 0.0
    failures: dict[str, int] = field(default_factory=dict)
    queue: list[tuple[float, int, int, int]] = field(default_factory=list)  # (t, redis list, queued, running)
    pg_by_client_ms: dict[str, float] = field(default_factory=dict)
    statements_per_sample: float | None = None
    top_statements: list[tuple[float, float, str]] = field(default_factory=list)  # (calls/sample, mean ms, query)

    @property
    def control_plane_ms(self) -> float:
        return sum(self.cpu_ms.get(k, 0.0) for k in ("scheduler", "postgres", "redis"))


# /proc accounting ---------------------------------------------------------------------------------
def _table() -> dict[int, tuple[int, int, float, float]]:
    """pid -> (ppid, pgrp, own CPU s, reaped children's CPU s)."""
    out = {}
    for pid, f in proc_stats():
        out[pid] = (int(f[1]), int(f[2]), (int(f[11]) + int(f[12])) / TICK, (int(f[13]) + int(f[14])) / TICK)
    return out


def cpu_by_component(roles: dict[str, list[int]], t: dict[int, tuple[int, int, float, float]]) -> dict[str, float]:
    """CPU seconds so far of each component in the process table ``t``; ``roles``: scheduler/api
    (process-group leaders), redis, postgres (the postmaster) and celery_main (worker main processes)."""
    kids: dict[int, list[int]] = {}
    for pid, (ppid, *_rest) in t.items():
        kids.setdefault(ppid, []).append(pid)
    cpu = dict.fromkeys(COMPONENTS, 0.0)
    for role in ("scheduler", "api"):
        for leader in roles.get(role, []):
            cpu[role] += sum(own + reaped for own, reaped in
                             ((v[2], v[3]) for v in t.values() if v[1] == leader))
    for pid in roles.get("redis", []):
        cpu["redis"] += t.get(pid, (0, 0, 0.0, 0.0))[2]
    for pm in roles.get("postgres", []):
        if pm in t:
            cpu["postgres"] += t[pm][2] + t[pm][3] + sum(t[c][2] for c in kids.get(pm, []))
    for main in roles.get("celery_main", []):
        if main not in t:
            continue
        cpu["celery_main"] += t[main][2]
        cpu["pool_child"] += t[main][3]  # recycled pool children (with their candidates): none with the bench's settings
        for child in kids.get(main, []):
            cpu["pool_child"] += t[child][2]
            cpu["candidate"] += t[child][3] + sum(t[g][2] for g in kids.get(child, []))
    return cpu


def postgres_by_client(engine, roles: dict[str, list[int]], t0: dict, t1: dict) -> dict[str, float]:
    """PostgreSQL CPU seconds between two process tables by whose connection it served: the backends of
    the scheduler, the pool children, the Celery main processes, the API, this bench; and background
    processes by type (a backend that disconnected in between is not counted here)."""
    from sqlalchemy import text

    with engine.connect() as conn:
        rows = conn.execute(text("SELECT pid, application_name, backend_type FROM pg_stat_activity")).all()
    owner: dict[int, str] = {}
    groups = {leader: role for role in ("scheduler", "api") for leader in roles.get(role, [])}
    for pid, (ppid, pgrp, *_r) in t1.items():
        if pgrp in groups:
            owner[pid] = groups[pgrp]
        elif ppid in roles.get("celery_main", []):
            owner[pid] = "pool_child"
        elif pid in roles.get("celery_main", []):
            owner[pid] = "celery_main"
    owner[os.getpid()] = "bench"
    out: dict[str, float] = {}
    for pid, app, kind in rows:
        if pid not in t1:
            continue
        client = int(app.split("-", 1)[1]) if app and app.startswith("cadforge-") and app[9:].isdigit() else None
        key = (owner.get(client, "other client") if client is not None else "other client") \
            if kind == "client backend" else str(kind)
        out[key] = out.get(key, 0.0) + t1[pid][2] - t0.get(pid, (0, 0, 0.0, 0.0))[2]
    return out


def host_cpu() -> tuple[int, int]:
    fields = [int(x) for x in Path("/proc/stat").read_text().splitlines()[0].split()[1:]]
    return sum(fields) - fields[3] - fields[4], sum(fields)


# one configuration --------------------------------------------------------------------------------
def _admin(url: str, sql: str) -> None:
    from sqlalchemy import create_engine, text

    engine = create_engine(url, isolation_level="AUTOCOMMIT")
    with engine.connect() as conn:
        conn.execute(text(sql))
    engine.dispose()


def _statements(engine, samples: int) -> tuple[float | None, list[tuple[float, float, str]]]:
    from sqlalchemy import text

    try:
        with engine.connect() as conn:
            rows = conn.execute(text(
                "SELECT calls, mean_exec_time, query FROM pg_stat_statements s JOIN pg_database d ON d.oid = s.dbid "
                "WHERE d.datname = current_database() ORDER BY calls DESC")).all()
    except Exception as exc:  # noqa: BLE001 - the extension is optional
        print(f"  (no pg_stat_statements: {exc})")
        return None, []
    total = sum(int(c) for c, _m, _q in rows) / samples
    top = [(int(c) / samples, float(m), " ".join(str(q).split())[:150]) for c, m, q in rows[:14]]
    return total, top


def run_config(pg: PrivatePostgres, redis: PrivateRedis, tmp: Path, workers: int, schedulers: int,
               args: argparse.Namespace) -> Run:
    import httpx
    import redis as redis_lib
    from sqlalchemy import text

    from services.common.db import engine_for

    name = f"cap_{workers}_{schedulers}_{uuid.uuid4().hex[:6]}"
    url = pg.create_database(name)
    if args.statements:
        _admin(url, "CREATE EXTENSION IF NOT EXISTS pg_stat_statements")
    queue = f"cap-{uuid.uuid4().hex[:8]}"
    folder = tmp / name
    stack = Stack(folder, url, redis.url, queue, api_key=API_KEY, CADFORGE_WORKER_PRELOAD="0",
                  CADFORGE_MAX_TASKS_PER_CHILD="100000", CADFORGE_POLL_S="0.5", CADFORGE_QUEUE_DEPTH=str(args.depth),
                  CADFORGE_LOST_GRACE_S="10", CADFORGE_RECONCILE_S="60", CADFORGE_LOG_LEVEL="WARNING",
                  CADFORGE_API_RATE_PER_S="0")
    run = Run(workers, schedulers, args.samples)
    engine = engine_for(url)
    try:
        for i in range(workers):
            stack.worker(f"w{i}", app="bench.null_pipeline")
        api = stack.api()
        profile = folder / "scheduler.prof" if args.profile else None
        for i in range(schedulers):
            stack.scheduler(f"s{i}", profile=profile.with_suffix(f".{i}.prof") if profile else None)
        wait_for(lambda: all("ready." in (stack.logs / f"w{i}.log").read_text(errors="replace")
                             for i in range(workers)), 300, "the workers to start", stack)
        wait_for(lambda: (Path(stack.env["CADFORGE_HEARTBEAT_DIR"]) / "cadforge-scheduler.heartbeat").exists(), 120,
                 "the scheduler to start", stack)
        time.sleep(1.0)
        roles = {"scheduler": [stack.procs[f"s{i}"].pid for i in range(schedulers)], "api": [stack.procs["api"].pid],
                 "redis": [redis.proc.pid] if redis.proc else [], "postgres": [int((pg.data / "postmaster.pid").read_text().split()[0])],
                 "celery_main": [stack.procs[f"w{i}"].pid for i in range(workers)]}
        if args.statements:
            with engine.begin() as conn:
                conn.execute(text("SELECT pg_stat_statements_reset()"))
        t0, host0 = _table(), host_cpu()
        cpu0 = cpu_by_component(roles, t0)
        started = time.time()
        answer = httpx.post(f"{api}/releases", headers={"X-API-Key": API_KEY}, timeout=30,
                            json={"name": "capacity", "samples": args.samples, "seed": args.seed})
        assert answer.status_code == 201, answer.text
        rid = int(answer.json()["id"])
        status = _watch(engine, redis_lib.Redis.from_url(redis.url), queue, rid, started, run, stack)
        t1, host1 = _table(), host_cpu()
        cpu1 = cpu_by_component(roles, t1)
        assert status == "packaging", (status, stack.tails())
        with engine.connect() as conn:
            run.wall_s = float(conn.execute(text("SELECT extract(epoch FROM quotas_met_at - created_at) FROM releases "
                                                 "WHERE id = :r"), {"r": rid}).scalar_one())
            times = [float(t) for (t,) in conn.execute(text(
                "SELECT extract(epoch FROM created_at) FROM samples WHERE release_id = :r ORDER BY created_at"),
                {"r": rid})]
            run.failures = dict(conn.execute(text("SELECT reason, count(*) FROM failures WHERE release_id = :r "
                                                  "GROUP BY reason"), {"r": rid}).all())
        lo, hi = int(0.1 * len(times)), int(0.9 * len(times)) - 1
        run.sustained_per_s = (hi - lo) / (times[hi] - times[lo]) if hi > lo and times[hi] > times[lo] else 0.0
        n = len(times)
        run.cpu_ms = {k: 1000 * (cpu1[k] - cpu0[k]) / n for k in COMPONENTS}
        by_client = postgres_by_client(engine, roles, t0, t1)
        run.pg_by_client_ms = {k: round(1000 * v / n, 2) for k, v in by_client.items() if v > 0}
        run.cpu_ms["postgres"] -= 1000 * by_client.get("bench", 0.0) / n  # this bench's own watching is no control plane
        busy, total = (b - a for a, b in zip(host0, host1))
        run.host_busy = busy / total if total else 0.0
        if args.statements:
            run.statements_per_sample, run.top_statements = _statements(engine, n)
    finally:
        stack.stop()
        engine.dispose()
    if args.profile:
        for prof in sorted(folder.glob("scheduler.*.prof")):
            kept = Path(tempfile.gettempdir()) / f"capacity-{name}-{prof.name}"
            shutil.copy(prof, kept)
            print(f"  scheduler profile (CPU time; {kept}): the loop's pieces, then the top functions by own time")
            stats = pstats.Stats(str(prof)).sort_stats("cumulative")
            stats.print_stats(r"scheduler/|send_task|signature_of|reconcile_release|beat")
            stats.sort_stats("tottime").print_stats(15)
    return run


def _watch(engine, client, queue: str, rid: int, started: float, run: Run, stack: Stack) -> str:
    """Wait until the release leaves running, sampling the queue every second; returns its status."""
    from sqlalchemy import text

    deadline, looked = time.time() + 1800, 0.0
    while True:
        with engine.connect() as conn:  # the status every 0.25 s, the queue once a second (not counted as PostgreSQL)
            status = conn.execute(text("SELECT status FROM releases WHERE id = :r"), {"r": rid}).scalar_one()
            if time.time() - looked >= 1.0:
                looked = time.time()
                queued, running = conn.execute(text(
                    "SELECT count(*) FILTER (WHERE status = 'queued'), count(*) FILTER (WHERE status = 'running') "
                    "FROM attempts WHERE status IN ('queued', 'running')")).one()
                run.queue.append((round(looked - started, 2), int(client.llen(queue)), int(queued), int(running)))
        if status not in ("pending", "running"):
            return str(status)
        if time.time() > deadline:
            raise AssertionError(f"release {rid} still {status} after 30 min\n{stack.tails()}")
        time.sleep(0.25)


# the real pipeline's CPU per sample -------------------------------------------------------------------
def real_cpu_per_sample(samples: int, tmp: Path) -> float:
    """CPU seconds per accepted sample of ``cadforge generate``'s engine (1 worker, no packaging)."""
    from cadforge.release.embedded import generate_release
    from cadforge.release.spec import ReleaseSpec

    def used() -> float:
        return sum(getattr(resource.getrusage(who), f) for who in (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN)
                   for f in ("ru_utime", "ru_stime"))

    before = used()
    summary = generate_release(tmp / "real", ReleaseSpec(name="real", samples=samples, seed=0), workers=1,
                               progress=False, package=False)
    assert summary.complete, summary
    return (used() - before) / samples


# printing -----------------------------------------------------------------------------------------
def print_table(runs: list[Run]) -> None:
    head = (f"{'workers':>7} {'sched':>5} {'samples':>7} {'wall_s':>7} {'sust/s':>7} | CPU ms per sample: "
            f"{'sched':>6} {'pg':>6} {'redis':>6} {'cp':>6} | {'api':>5} {'main':>6} {'pool':>6} {'cand':>6} | busy")
    print(head)
    for r in runs:
        c = r.cpu_ms
        print(f"{r.workers:>7} {r.schedulers:>5} {r.samples:>7} {r.wall_s:>7.1f} {r.sustained_per_s:>7.1f} | "
              f"{'':>19}{c['scheduler']:>6.2f} {c['postgres']:>6.2f} {c['redis']:>6.2f} {r.control_plane_ms:>6.2f} | "
              f"{c['api']:>5.2f} {c['celery_main']:>6.2f} {c['pool_child']:>6.2f} {c['candidate']:>6.2f} | "
              f"{100 * r.host_busy:.0f}%")


def print_details(r: Run) -> None:
    if r.failures:
        print(f"  failures: {r.failures}")
    if r.queue:
        end = r.queue[-1][0] or 1.0
        picks = [min(r.queue, key=lambda q: abs(q[0] - end * k / 10)) for k in range(11)]
        print("  queue (t s: redis list / queued / running): " +
              ", ".join(f"{t:.1f}: {lst}/{qd}/{rn}" for t, lst, qd, rn in picks))
    if r.pg_by_client_ms:
        print("  PostgreSQL CPU ms per sample by client: " +
              ", ".join(f"{k} {v:.2f}" for k, v in sorted(r.pg_by_client_ms.items(), key=lambda kv: -kv[1])))
    if r.statements_per_sample is not None:
        print(f"  PostgreSQL statements per sample: {r.statements_per_sample:.1f}; most frequent (calls/sample, mean ms):")
        for calls, mean, query in r.top_statements:
            print(f"    {calls:6.2f} {mean:7.3f}  {query}")


def project(runs: list[Run], real_cpu_s: float, pg_cores: float) -> dict:
    """Saturation cluster sizes and 100K-sample wall times from the measured per-sample costs."""
    ones = [r for r in runs if r.schedulers == 1] or runs
    ref = max(ones, key=lambda r: (r.workers <= 8, r.workers))  # 8 workers where measured (16 is contention here)
    c = ref.cpu_ms
    per_sample = real_cpu_s + (c["celery_main"] + c["pool_child"]) / 1000  # worker core-seconds per real sample
    caps = {"scheduler": 1000 / c["scheduler"] if c["scheduler"] else float("inf"),
            "postgres": 1000 * pg_cores / c["postgres"] if c["postgres"] else float("inf"),
            "redis": 1000 / c["redis"] if c["redis"] else float("inf")}
    limit = min(caps.values())
    out: dict[str, Any] = {"reference": f"{ref.workers} workers, 1 scheduler", "real_cpu_s": real_cpu_s,
           "worker_core_s_per_sample": per_sample, "caps_per_s": caps,
           "saturation_cores": {k: v * per_sample for k, v in caps.items()}, "wall_100k_h": {}}
    print(f"\nprojection (from {out['reference']}; real pipeline {real_cpu_s:.3f} CPU s per sample + worker-side "
          f"{(per_sample - real_cpu_s) * 1000:.1f} ms; PostgreSQL on {pg_cores:g} cores):")
    for k, v in caps.items():
        print(f"  {k:9} saturates at {v:8.0f} samples/s = {v * per_sample:8.0f} worker cores")
    for cores in (64, 256):
        rate = min(cores / per_sample, limit)
        hours = 100_000 / rate / 3600
        out["wall_100k_h"][cores] = hours
        print(f"  100,000 samples on {cores:3d} cores: {rate:7.1f} samples/s, {hours:5.2f} h "
              f"({'control-plane bound' if rate == limit else 'worker bound'})")
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=600)
    ap.add_argument("--workers", default="4,8,16")
    ap.add_argument("--schedulers", default="1,2")
    ap.add_argument("--depth", type=int, default=64, help="CADFORGE_QUEUE_DEPTH (the production default)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--real-cpu-s", type=float, default=None, help="real pipeline CPU s per sample (else measured)")
    ap.add_argument("--real-samples", type=int, default=6)
    ap.add_argument("--pg-cores", type=float, default=8.0)
    ap.add_argument("--statements", action="store_true", help="PostgreSQL statements per sample (pg_stat_statements)")
    ap.add_argument("--profile", action="store_true", help="cProfile the scheduler (slows it)")
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args()

    tmp = Path(tempfile.mkdtemp(prefix="cadforge-capacity-"))
    # pg_stat_statements only when asked for: its bookkeeping of every statement is no control plane either
    pg = PrivatePostgres(tmp / "pg", extra_conf=("shared_preload_libraries = 'pg_stat_statements'\n"
                         "pg_stat_statements.track = top\n" if args.statements else "") + "max_connections = 400")
    redis = PrivateRedis(tmp / "redis")
    runs: list[Run] = []
    try:
        pg.start()
        redis.start()
        for workers in [int(w) for w in args.workers.split(",")]:
            for schedulers in [int(s) for s in args.schedulers.split(",")]:
                run = run_config(pg, redis, tmp, workers, schedulers, args)
                runs.append(run)
                print_table([run])
                print_details(run)
                sys.stdout.flush()
        print("\ncapacity table (null candidates; CPU ms per accepted sample; cp = scheduler + PostgreSQL + Redis):")
        print_table(runs)
        real = args.real_cpu_s if args.real_cpu_s is not None else real_cpu_per_sample(args.real_samples, tmp)
        projection = project(runs, real, args.pg_cores)
        figures = {"cpus": os.cpu_count(), "load_avg": os.getloadavg()[0], "runs": [asdict(r) for r in runs],
                   "projection": projection}
        if args.json:
            args.json.write_text(json.dumps(figures, indent=1))
        print(json.dumps({"table": [{"workers": r.workers, "schedulers": r.schedulers,
                                     "sustained_per_s": round(r.sustained_per_s, 1),
                                     "cp_ms": round(r.control_plane_ms, 2),
                                     **{k: round(v, 2) for k, v in r.cpu_ms.items()}} for r in runs],
                          "median_cp_ms": round(statistics.median(r.control_plane_ms for r in runs), 2)}))
    finally:
        redis.stop()
        pg.stop()
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
