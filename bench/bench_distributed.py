"""Benchmark: the same N samples generated embedded (``cadforge generate``'s pool) and distributed
(scheduler + Celery workers over Redis, state in PostgreSQL) at the same worker count.

Usage: python bench/bench_distributed.py [--samples 60] [--workers 1,2] [--seed 0] [--repeat 1]
           [--pg postgresql+psycopg://postgres@127.0.0.1:5432/postgres] [--redis redis://127.0.0.1:6379/15]

Prints, per worker count K:
  * embedded: wall time of generate_release (no packaging) and samples/s;
  * distributed: release creation -> quotas met (K already-running workers of concurrency 1, one
    scheduler), samples/s, and the throughput ratio distributed / embedded;
  * orchestration overhead per task: worker-side (median time from one task's start to the same
    worker's next start, minus the sandboxed candidate's own wall time: Celery hand-over, locks and
    DB rows, and whatever of the commit is not hidden behind the next candidate) and end to end
    ((T_dist - T_emb) * K / N);
  * queue latency (dispatched -> started), scheduler CPU, host CPU use, and whether the sample
    hashes equal the embedded run's;
and the 1 -> 2 worker speed-up of both. With ``--repeat R`` each K runs R embedded/distributed
pairs back to back and the medians are reported (this VM's throughput varies by +-15% between
runs). The environment of the bench reaches the workers: ``CADFORGE_COMMIT_DELAY_S=0`` measures
them committing inside the task. The last line is the figures as JSON.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import statistics
import subprocess
import sys
import tempfile
import time
import uuid
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from sqlalchemy import create_engine, text  # noqa: E402

from bench.stack import proc_stats, purge_queue  # noqa: E402
from cadforge.release.embedded import generate_release  # noqa: E402
from cadforge.release.spec import ReleaseSpec  # noqa: E402
from cadforge.release.sqlite_store import SqliteReleaseStore  # noqa: E402


def embedded(spec: ReleaseSpec, workers: int, out: Path) -> tuple[float, dict]:
    started = time.perf_counter()
    summary = generate_release(out, spec, workers=workers, progress=False, package=False)
    seconds = time.perf_counter() - started
    assert summary.complete, summary
    state = SqliteReleaseStore(out / ".cadforge" / "state.sqlite")
    try:
        hashes = {r["slot"]: {**r["hashes"], "attempt": r["attempt"], "template": r["template"]} for r in state.samples()}
        attempts = state.attempts()
        failures = [(a["slot"], a["attempt"], a["outcome"], a["message"][:120]) for a in attempts
                    if a["outcome"] != "accepted"]
        walls = [a["wall_s"] for a in attempts if a["outcome"] == "accepted" and a["wall_s"]]
        hashes[-1] = {"candidate_ms": 1000 * statistics.mean(walls)}
        if failures:
            print("  embedded failures:", failures, flush=True)
    finally:
        state.close()
    return seconds, hashes


def _start(argv, env, log: Path) -> subprocess.Popen:
    return subprocess.Popen(argv, cwd=ROOT, env=env, stdout=open(log, "ab"), stderr=subprocess.STDOUT,
                            start_new_session=True)


def _cpu_seconds(pgid: int) -> float:
    """CPU seconds (user + system) used so far by the live processes of one process group."""
    tick = os.sysconf("SC_CLK_TCK")
    return sum((int(f[11]) + int(f[12])) / tick for _pid, f in proc_stats() if int(f[2]) == pgid)  # pgrp


def _host_cpu() -> tuple[int, int]:
    """(busy, total) jiffies of all CPUs so far, from /proc/stat (idle and iowait count as not busy)."""
    fields = [int(x) for x in Path("/proc/stat").read_text().splitlines()[0].split()[1:]]
    return sum(fields) - fields[3] - fields[4], sum(fields)


def _stop(procs) -> None:
    for p in procs:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGTERM)
    for p in procs:
        try:
            p.wait(20)
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait(10)


def distributed(spec: ReleaseSpec, workers: int, url: str, broker: str, tmp: Path) -> tuple[float, dict, dict]:
    from services.common import store
    from services.common.db import engine_for

    queue = f"cadforge-bench-{uuid.uuid4().hex[:8]}"
    env = {**os.environ, "PYTHONPATH": str(ROOT), "CADFORGE_DATABASE_URL": url, "CADFORGE_BROKER_URL": broker,
           "CADFORGE_QUEUE": queue, "CADFORGE_STORAGE": str(tmp / "storage"), "CADFORGE_POLL_S": "0.5",
           "CADFORGE_QUEUE_DEPTH": str(2 * workers), "CADFORGE_LOG_LEVEL": os.environ.get("BENCH_LOG_LEVEL", "WARNING"),
           "CADFORGE_HEARTBEAT_DIR": str(tmp / "heartbeat")}
    logs = tmp / "logs"
    logs.mkdir(parents=True, exist_ok=True)
    procs = [_start([sys.executable, "-m", "celery", "-A", "services.worker.app", "worker", "--pool", "prefork",
                     "--concurrency", "1", "--queues", queue, "--hostname", f"bench{i}-{queue}@%h", "--without-gossip",
                     "--without-mingle", "--without-heartbeat", "--loglevel", "INFO"], env, logs / f"w{i}.log")
             for i in range(workers)]
    try:
        deadline = time.time() + 120
        while not all("ready." in (logs / f"w{i}.log").read_text(errors="replace") for i in range(workers)):
            assert time.time() < deadline, "workers did not start"
            time.sleep(0.2)
        procs.append(_start([sys.executable, "-m", "services.cli", "scheduler"], env, logs / "scheduler.log"))
        while not (tmp / "heartbeat" / "cadforge-scheduler.heartbeat").exists():  # up, as in a running cluster
            assert time.time() < deadline + 60, "the scheduler did not start"
            time.sleep(0.1)
        engine = engine_for(url)
        scheduler_cpu_idle = _cpu_seconds(procs[-1].pid)
        cpu_before = _host_cpu()
        with engine.begin() as conn:
            rid = store.create_release(conn, spec)
        while True:
            with engine.connect() as conn:
                status = conn.execute(text("SELECT status FROM releases WHERE id = :r"), {"r": rid}).scalar_one()
            if status != "running" and status != "pending":
                break
            time.sleep(0.1)
        assert status == "packaging", status
        scheduler_cpu = _cpu_seconds(procs[-1].pid) - scheduler_cpu_idle
        busy, total = (b - a for a, b in zip(cpu_before, _host_cpu()))
        with engine.connect() as conn:
            seconds = conn.execute(text("SELECT extract(epoch FROM quotas_met_at - created_at) FROM releases "
                                        "WHERE id = :r"), {"r": rid}).scalar_one()
            rows = conn.execute(text(
                "SELECT extract(epoch FROM finished_at - started_at) AS task, wall_s, "
                "extract(epoch FROM started_at - dispatched_at) AS wait FROM attempts "
                "WHERE release_id = :r AND status = 'accepted'"), {"r": rid}).all()
            cycles = [float(g) for (g,) in conn.execute(text(
                "SELECT extract(epoch FROM lead(started_at) OVER (PARTITION BY worker ORDER BY started_at) - started_at) "
                "  - wall_s FROM attempts WHERE release_id = :r AND started_at IS NOT NULL AND wall_s IS NOT NULL"),
                {"r": rid}) if g is not None]
            first, tail = conn.execute(text(
                "SELECT extract(epoch FROM min(a.started_at) - r.created_at), "
                "extract(epoch FROM r.quotas_met_at - max(a.finished_at)) FROM attempts a JOIN releases r "
                "ON r.id = a.release_id WHERE r.id = :r GROUP BY r.created_at, r.quotas_met_at"), {"r": rid}).one()
            hashes = {s: {**h, "attempt": a, "template": t} for s, h, a, t in conn.execute(
                text("SELECT slot, hashes, attempt, template FROM samples WHERE release_id = :r"), {"r": rid})}
            failures = conn.execute(text("SELECT slot, attempt, reason, left(message, 120) FROM failures "
                                         "WHERE release_id = :r ORDER BY slot, attempt"), {"r": rid}).all()
            if failures:
                print("  distributed failures:", [tuple(f) for f in failures], flush=True)
        stats = {"cycle_overhead_ms": 1000 * statistics.median(cycles) if cycles else 0.0,
                 "queue_wait_ms": 1000 * statistics.median(float(q) for _, _, q in rows),
                 "task_ms": 1000 * statistics.mean(float(t) for t, _, _ in rows),
                 "candidate_ms": 1000 * statistics.mean(float(w) for _, w, _ in rows),
                 "first_start_s": float(first), "handoff_s": float(tail), "scheduler_cpu_s": scheduler_cpu,
                 "host_busy": busy / total if total else 0.0}
        return float(seconds), hashes, stats
    finally:
        _stop(procs)
        purge_queue(broker, queue)  # the run's list, kombu bindings and unacked entries in the shared Redis


def one_pair(spec: ReleaseSpec, k: int, url: str, broker: str, tmp: Path) -> dict:
    """One embedded run, then one distributed run, of the same spec at K workers; prints and returns the figures."""
    samples = spec.samples
    t_emb, h_emb = embedded(spec, k, tmp / "embedded")
    emb_candidate_ms = h_emb.pop(-1)["candidate_ms"]
    t_dist, h_dist, stats = distributed(spec, k, url, broker, tmp / "distributed")
    same = h_emb == h_dist
    if not same:
        for slot in sorted(set(h_emb) | set(h_dist)):
            a, b = h_emb.get(slot, {}), h_dist.get(slot, {})
            if a != b:
                print(f"  slot {slot}: embedded attempt {a.get('attempt')} {a.get('template')}, distributed "
                      f"attempt {b.get('attempt')} {b.get('template')}; differing: "
                      f"{sorted(k for k in set(a) | set(b) if a.get(k) != b.get(k))}", flush=True)
    run = {"embedded_s": round(t_emb, 2), "embedded_per_s": round(samples / t_emb, 3),
           "distributed_s": round(t_dist, 2), "distributed_per_s": round(samples / t_dist, 3),
           "ratio": round(t_emb / t_dist, 3),
           "cycle_overhead_ms": round(stats["cycle_overhead_ms"], 1),
           "overhead_end_to_end_ms": round((t_dist - t_emb) * k / samples * 1000, 1),
           "candidate_ms_embedded": round(emb_candidate_ms, 1),
           "candidate_ms_distributed": round(stats["candidate_ms"], 1),
           "task_ms": round(stats["task_ms"], 1), "queue_wait_median_ms": round(stats["queue_wait_ms"], 1),
           "first_task_start_s": round(stats["first_start_s"], 2), "handoff_s": round(stats["handoff_s"], 2),
           "scheduler_cpu_s": round(stats["scheduler_cpu_s"], 2), "host_cpu_busy": round(stats["host_busy"], 3),
           "same_sample_hashes": same}
    print(f"K={k}: embedded {run['embedded_s']:.1f} s ({run['embedded_per_s']:.2f}/s), distributed "
          f"{run['distributed_s']:.1f} s ({run['distributed_per_s']:.2f}/s), ratio {run['ratio']:.3f}; overhead "
          f"per task: worker-side {run['cycle_overhead_ms']:.0f} ms, end to end {run['overhead_end_to_end_ms']:.0f} ms; "
          f"sandboxed candidate {run['candidate_ms_embedded']:.0f} ms embedded, {run['candidate_ms_distributed']:.0f} ms "
          f"distributed; first task started after {run['first_task_start_s']:.2f} s; queue wait median "
          f"{run['queue_wait_median_ms']:.0f} ms; scheduler CPU during the run {run['scheduler_cpu_s']:.2f} s; host CPU "
          f"busy {100 * run['host_cpu_busy']:.0f}%; same sample hashes as embedded: {same}", flush=True)
    return run


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=60)
    ap.add_argument("--workers", default="1,2")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--repeat", type=int, default=1, help="embedded/distributed pairs per worker count (medians)")
    ap.add_argument("--pg", default="postgresql+psycopg://postgres@127.0.0.1:5432/postgres")
    ap.add_argument("--redis", default="redis://127.0.0.1:6379/15")
    args = ap.parse_args()
    spec = ReleaseSpec(name="bench", samples=args.samples, seed=args.seed)
    counts = [int(k) for k in args.workers.split(",")]

    admin = create_engine(args.pg, isolation_level="AUTOCOMMIT")
    name = f"cadforge_bench_{uuid.uuid4().hex[:8]}"
    with admin.connect() as conn:
        conn.execute(text(f'CREATE DATABASE "{name}"'))
    url = args.pg.rsplit("/", 1)[0] + "/" + name
    from services.common.db import dispose_all, upgrade

    upgrade(url)
    tmp = Path(tempfile.mkdtemp(prefix="cadforge-bench-dist-"))
    figures: dict = {"samples": args.samples, "cpus": os.cpu_count(), "load_avg_before": os.getloadavg()[0], "runs": {}}
    try:
        for k in counts:
            runs = [one_pair(spec, k, url, args.redis, tmp / f"k{k}-r{r}") for r in range(args.repeat)]
            med = {key: round(statistics.median(r[key] for r in runs), 3) for key in (
                "embedded_s", "distributed_s", "ratio", "embedded_per_s", "distributed_per_s", "cycle_overhead_ms",
                "overhead_end_to_end_ms")}
            figures["runs"][k] = {"median": med, "repeats": runs}
            if args.repeat > 1:
                print(f"K={k}, median of {args.repeat}: embedded {med['embedded_per_s']:.2f}/s, distributed "
                      f"{med['distributed_per_s']:.2f}/s, ratio {med['ratio']:.3f} (runs: "
                      f"{', '.join(str(r['ratio']) for r in runs)}); overhead per task {med['cycle_overhead_ms']:.0f} ms "
                      f"worker-side, {med['overhead_end_to_end_ms']:.0f} ms end to end", flush=True)
        if len(counts) >= 2:
            a, b = (figures["runs"][c]["median"] for c in counts[:2])
            figures["speedup"] = {"embedded": round(a["embedded_s"] / b["embedded_s"], 3),
                                  "distributed": round(a["distributed_s"] / b["distributed_s"], 3)}
            print(f"{counts[0]} -> {counts[1]} workers speed-up: embedded {figures['speedup']['embedded']:.2f}x, "
                  f"distributed {figures['speedup']['distributed']:.2f}x")
        figures["load_avg_after"] = os.getloadavg()[0]
        print(json.dumps(figures))
    finally:
        dispose_all()
        with admin.connect() as conn:
            conn.execute(text(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)'))
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
