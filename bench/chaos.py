"""Chaos: one distributed release under a seeded schedule of injected faults, checked against a
fault-free embedded run of the same spec.

Usage: python bench/chaos.py [--samples 400] [--workers 2] [--faults 20] [--seed 0] [--fault-seed S] [--keep]
           [--reference DIR] [--no-baseline] [--timeout 5400]

Everything runs against a private PostgreSQL cluster and a private redis-server (``bench/stack.py``;
the system servers are never touched). The release is created through the API (``POST
/releases``). Faults of every kind, each at least once and the cheap kinds more often:

* ``pool_child``  kill -9 of a worker's pool child (Celery forks a new one; the task is redelivered)
* ``worker``      kill -9 of a worker's Celery main process (restarted, as a supervisor would)
* ``scheduler``   kill -9 of the scheduler (restarted)
* ``redis``       redis-server killed and started again, empty (the queue and unacked hash are lost)
* ``postgres``    ``pg_ctl restart -m fast`` of the private cluster (every connection and advisory lock dropped)
* ``api``         kill -9 of the API (restarted; it must answer /healthz again)
* ``packager``    kill -9 of the packager while it packages (holds the release's lock; restarted)

All but the packager's hit at seeded fractions of the accepted samples (5%..90%); the packager's
after the quotas are met, a seeded fraction of a second to a few seconds into packaging. Each fault
is printed as it hits (seconds since the release was created, kind, target, pid). Then, PASS/FAIL:
exact quota per level, 0 duplicate signatures (and one accepted attempt per slot), 0 partial folders
(no staging entry nor temporary file left in the release), 0 orphans (no folder without a row, no
row without a folder), ``cadforge verify`` clean, sample hashes identical to the embedded run's,
and the release complete; and the wall time against a fault-free distributed run (``--no-baseline``
skips it). Exits 1 when an invariant fails. ``--reference DIR`` keeps the embedded reference in DIR
and resumes it there (a complete one is only re-read). The last line is the figures as JSON.
"""

from __future__ import annotations

import argparse
import json
import os
import random
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
import uuid
from dataclasses import asdict, dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

from sqlalchemy import Engine, text  # noqa: E402

from bench.stack import PrivatePostgres, PrivateRedis, Stack, children, http_ok, purge_queue, wait_for  # noqa: E402
from cadforge.release.spec import ReleaseSpec  # noqa: E402

KINDS = ("pool_child", "worker", "scheduler", "redis", "postgres", "api", "packager")
WEIGHTS = {"pool_child": 4, "worker": 2, "scheduler": 2, "redis": 1, "postgres": 1, "api": 1, "packager": 2}
API_KEY = "chaos-" + uuid.uuid4().hex[:8]
_TEMP = re.compile(r"(\.tmp(-|$)|^\.staging$|\.partial$)")


@dataclass
class Fault:
    kind: str
    at: float                 # fraction of the samples accepted (packager: seconds into packaging)
    hit_s: float | None = None
    target: str = ""
    pid: int | None = None
    note: str = ""


@dataclass
class Check:
    name: str
    ok: bool
    detail: str


@dataclass
class Run:
    seconds: float
    release_id: int
    hashes: dict
    faults: list[Fault] = field(default_factory=list)


def fault_counts(total: int) -> dict[str, int]:
    """Each kind once, the rest by :data:`WEIGHTS` (largest remainder)."""
    total = max(total, len(KINDS))
    counts = {k: 1 for k in KINDS}
    extra, weight = total - len(KINDS), sum(WEIGHTS.values())
    shares = {k: extra * w / weight for k, w in WEIGHTS.items()}
    for k in KINDS:
        counts[k] += int(shares[k])
    left = total - sum(counts.values())
    for k in sorted(KINDS, key=lambda k: shares[k] - int(shares[k]), reverse=True)[:left]:
        counts[k] += 1
    return counts


def plan_faults(total: int, seed: int) -> list[Fault]:
    rng = random.Random(seed)
    counts = fault_counts(total)
    running = [k for k in KINDS if k != "packager" for _ in range(counts[k])]
    rng.shuffle(running)
    fractions = sorted(rng.uniform(0.05, 0.9) for _ in running)
    faults = [Fault(k, f) for k, f in zip(running, fractions)]
    delays = sorted(rng.uniform(0.2, 3.0) for _ in range(counts["packager"]))
    return faults + [Fault("packager", d) for d in delays]


# the services ---------------------------------------------------------------------------------------
class Cluster:
    """The private servers and one stack of services for one release."""

    def __init__(self, tmp: Path, workers: int):
        self.tmp, self.workers = tmp, workers
        self.pg, self.redis = PrivatePostgres(tmp / "pg"), PrivateRedis(tmp / "redis")
        self.stack: Stack | None = None
        self.names = [f"w{i + 1}" for i in range(workers)]
        self.old_groups: list[int] = []  # process groups of killed components (their orphans die at the end)

    def start_servers(self) -> None:
        self.pg.start()
        self.redis.start()

    def start_stack(self, name: str) -> Engine:
        from services.common.db import engine_for

        url = self.pg.create_database(name)
        self.stack = Stack(self.tmp / name, url, self.redis.url, f"cadforge-{name}-{uuid.uuid4().hex[:6]}",
                           api_key=API_KEY, CADFORGE_LOG_LEVEL="INFO")
        for n in self.names:
            self.stack.worker(n)
        self.stack.scheduler()
        self.stack.packager()
        self.stack.api()
        self.wait_workers()
        return engine_for(url)

    def wait_workers(self) -> None:
        stack = self.stack
        wait_for(lambda: all(_ready(stack, n) for n in self.names), 300, "the workers to start", stack)

    def restart(self, name: str) -> None:
        self.old_groups.append(self.stack.procs[name].pid)
        if name == "api":
            port = int(self.stack.api_url.rsplit(":", 1)[1])
            self.stack.api(port=port, wait=False)  # the next API fault and the end check wait for it
        else:
            self.stack.restart(name)

    def stop_stack(self) -> None:
        if self.stack is None:
            return
        self.stack.stop()
        for pgid in self.old_groups:
            try:
                os.killpg(pgid, signal.SIGKILL)
            except (ProcessLookupError, PermissionError):
                pass
        purge_queue(self.redis.url, self.stack.queue)
        self.stack, self.old_groups = None, []

    def stop(self) -> None:
        from services.common.db import dispose_all

        self.stop_stack()
        dispose_all()
        self.redis.stop()
        self.pg.stop()


def _ready(stack: Stack, name: str) -> bool:
    log = stack.logs / f"{name}.log"
    return log.exists() and log.read_text(errors="replace").count("ready.") >= 1


def _scalar(engine: Engine, sql: str, **params):
    for _ in range(100):  # the database may be restarting
        try:
            with engine.connect() as conn:
                return conn.execute(text(sql), params).scalar()
        except Exception:  # noqa: BLE001
            time.sleep(0.3)
    raise RuntimeError(f"the database did not answer: {sql}")


def progress(engine: Engine, rid: int) -> tuple[str, int]:
    status = _scalar(engine, "SELECT status FROM releases WHERE id = :r", r=rid)
    done = _scalar(engine, "SELECT coalesce(sum(accepted), 0) FROM quotas WHERE release_id = :r", r=rid)
    return status, int(done)


def post_release(api_url: str, spec: ReleaseSpec) -> int:
    import httpx

    body = json.loads(spec.canonical_json())
    response = httpx.post(f"{api_url}/releases", headers={"X-API-Key": API_KEY}, json=body, timeout=30)
    if response.status_code != 201:
        raise RuntimeError(f"POST /releases: {response.status_code} {response.text[:500]}")
    return int(response.json()["id"])


# the faults ------------------------------------------------------------------------------------------
def inject(cluster: Cluster, engine: Engine, rid: int, fault: Fault, rng: random.Random) -> None:
    """Inject one fault (and restart what it killed); fills in its target, pid and note."""
    stack = cluster.stack
    if fault.kind in ("pool_child", "worker"):
        name = rng.choice(cluster.names)
        main = stack.procs[name].pid
        # a restarted worker forks its pool child once it is up
        pool = wait_for(lambda: children(main), 300, f"{name}'s pool child", stack) if fault.kind == "pool_child" else []
        running = _wait_running(engine, rid, name)
        fault.target = f"{name} {'pool child' if fault.kind == 'pool_child' else 'Celery main'}"
        fault.pid = pool[0] if pool else main
        fault.note = f"while running attempt {running}" if running else "while idle"
        os.kill(fault.pid, signal.SIGKILL)
        if fault.pid == main:
            stack.procs[name].wait(30)
            time.sleep(rng.uniform(0.2, 2.0))
            cluster.restart(name)
    elif fault.kind in ("scheduler", "api"):
        if fault.kind == "api":
            wait_for(lambda: http_ok(stack.api_url + "/healthz"), 120, "the API to answer /healthz", stack)
        fault.target, fault.pid = fault.kind, stack.procs[fault.kind].pid
        os.kill(fault.pid, signal.SIGKILL)
        stack.procs[fault.kind].wait(30)
        time.sleep(rng.uniform(0.2, 2.0))
        cluster.restart(fault.kind)
    elif fault.kind == "redis":
        fault.target, fault.pid = "redis-server", cluster.redis.proc.pid
        depth = _queue_depth(cluster)
        cluster.redis.restart()
        fault.note = f"{depth} message(s) in the list lost"
    elif fault.kind == "postgres":
        fault.target = "postgres (pg_ctl restart -m fast)"
        fault.pid = int((cluster.pg.data / "postmaster.pid").read_text().split()[0])
        cluster.pg.restart()
    else:
        raise ValueError(fault.kind)


def _wait_running(engine: Engine, rid: int, name: str, timeout: float = 5.0) -> int | None:
    deadline = time.time() + timeout
    while time.time() < deadline:
        aid = _scalar(engine, "SELECT id FROM attempts WHERE release_id = :r AND status = 'running' "
                              "AND worker LIKE :w ORDER BY id LIMIT 1", r=rid, w=f"{name}-%")
        if aid:
            return int(aid)
        time.sleep(0.1)
    return None


def _queue_depth(cluster: Cluster) -> int:
    import redis

    try:
        return int(redis.Redis.from_url(cluster.redis.url, socket_timeout=2).llen(cluster.stack.queue))
    except redis.RedisError:
        return -1


def kill_packager_mid_way(cluster: Cluster, engine: Engine, rid: int, fault: Fault) -> bool:
    """Wait until the packager holds the release's lock, let it work ``fault.at`` s, kill -9 it, restart it.

    Returns False when the release completed before the kill could hit (nothing was killed).
    """
    stack = cluster.stack
    held = wait_for(lambda: _packaging_lock_held(engine, rid) or _scalar(
        engine, "SELECT status = 'complete' FROM releases WHERE id = :r", r=rid) and "complete", 120,
        "the packager to take the release", stack, interval=0.05)
    if held == "complete":
        return False
    time.sleep(fault.at)
    status = _scalar(engine, "SELECT status FROM releases WHERE id = :r", r=rid)
    if status != "packaging":
        return False
    fault.target, fault.pid = "packager", stack.procs["packager"].pid
    fault.note = f"{fault.at:.2f} s into packaging"
    os.kill(fault.pid, signal.SIGKILL)  # the caller takes the time after this returns (a restart is not waited for)
    stack.procs["packager"].wait(30)
    cluster.restart("packager")
    return True


def _packaging_lock_held(engine: Engine, rid: int) -> bool:
    return bool(_scalar(engine, "SELECT count(*) FROM pg_locks WHERE locktype = 'advisory' AND classid = :r "
                                "AND objid = 0 AND objsubid = 2 AND granted", r=rid))


# one release ----------------------------------------------------------------------------------------------
def run_release(cluster: Cluster, name: str, spec: ReleaseSpec, faults: list[Fault], seed: int,
                timeout: float) -> tuple[Run, Engine]:
    """POST the release, inject ``faults`` on schedule, wait for it to complete (or end otherwise)."""
    engine = cluster.start_stack(name)
    rng = random.Random(seed + 1)
    started = time.perf_counter()
    rid = post_release(cluster.stack.api_url, spec)
    pending = [f for f in faults if f.kind != "packager"]
    packager = [f for f in faults if f.kind == "packager"]
    while True:
        status, done = progress(engine, rid)
        if time.perf_counter() - started > timeout:
            raise RuntimeError(f"release {rid} not complete after {timeout:g} s ({status}, {done} accepted)\n"
                               + cluster.stack.tails())
        if status in ("complete", "failed", "incomplete", "cancelled"):
            break
        if pending and done >= pending[0].at * spec.samples:
            fault = pending.pop(0)
            fault.hit_s = time.perf_counter() - started
            inject(cluster, engine, rid, fault, rng)
            _print_fault(fault, done, spec.samples)
            continue
        if status == "packaging" and packager:
            fault = packager.pop(0)
            if kill_packager_mid_way(cluster, engine, rid, fault):
                fault.hit_s = time.perf_counter() - started
                _print_fault(fault, done, spec.samples)
            else:
                print(f"  packager fault {fault.at:.2f} s into packaging did not hit: the release completed first",
                      flush=True)
            continue
        time.sleep(0.2)
    seconds = time.perf_counter() - started
    for fault in pending + packager:
        print(f"  not injected: {fault.kind} at {fault.at:.2f}", flush=True)
    return Run(seconds, rid, release_hashes(engine, rid), [f for f in faults if f.hit_s is not None]), engine


def _print_fault(fault: Fault, done: int, samples: int) -> None:
    print(f"  fault at {fault.hit_s:7.1f} s ({done}/{samples} accepted): {fault.kind:<10} {fault.target} "
          f"pid {fault.pid} {fault.note}", flush=True)


def release_hashes(engine: Engine, rid: int) -> dict:
    with engine.connect() as conn:
        return {int(s): {**h, "attempt": a, "template": t} for s, h, a, t in conn.execute(
            text("SELECT slot, hashes, attempt, template FROM samples WHERE release_id = :r"), {"r": rid})}


def embedded_reference(spec: ReleaseSpec, workers: int, out: Path) -> tuple[float, dict, bool]:
    """The fault-free embedded run's (seconds, hashes by slot, reused); ``out`` kept across runs (resumed)."""
    from bench_distributed import embedded

    marker = out.parent / f"{out.name}.seconds"
    reused = marker.exists() and (out / ".cadforge").is_dir()
    seconds, hashes = embedded(spec, workers, out)
    hashes.pop(-1, None)
    if reused:
        seconds = float(marker.read_text())
    else:
        marker.write_text(str(seconds))
    return seconds, hashes, reused


class Baseline(threading.Thread):
    """The fault-free distributed run on a cluster of its own, in a thread (``--concurrent-baseline``)."""

    def __init__(self, tmp: Path, workers: int, spec: ReleaseSpec, seed: int, timeout: float):
        super().__init__(name="baseline", daemon=True)
        self.cluster, self.spec, self.seed, self.timeout = Cluster(tmp, workers), spec, seed, timeout
        self.seconds: float | None = None
        self.error: str | None = None

    def run(self) -> None:
        try:
            self.cluster.start_servers()
            base, _ = run_release(self.cluster, "baseline", self.spec, [], self.seed, self.timeout)
            self.seconds = base.seconds
        except Exception as exc:  # noqa: BLE001 - reported with the figures
            self.error = f"{type(exc).__name__}: {str(exc)[:2000]}"
        finally:
            self.cluster.stop()


# the checks ---------------------------------------------------------------------------------------------
def check_release(engine: Engine, rid: int, storage: Path, reference: dict, hashes: dict) -> list[Check]:
    from services.common import store
    from services.common.reconcile import orphans

    with engine.connect() as conn:
        release = store.get_release(conn, rid)
        quotas = conn.execute(text(
            "SELECT q.level, q.target, q.accepted, (SELECT count(*) FROM samples s WHERE s.release_id = q.release_id "
            "AND s.level = q.level) FROM quotas q WHERE q.release_id = :r ORDER BY q.level"), {"r": rid}).all()
        dup = conn.execute(text("SELECT count(*) - count(DISTINCT signature) FROM samples WHERE release_id = :r"),
                           {"r": rid}).scalar_one()
        multi = conn.execute(text("SELECT count(*) FROM (SELECT slot FROM attempts WHERE release_id = :r AND "
                                  "status = 'accepted' GROUP BY slot HAVING count(*) > 1) x"), {"r": rid}).scalar_one()
    root = store.release_dir(storage, release["root"])
    checks = [Check("release complete", release["status"] == "complete", f"status {release['status']}"),
              Check("exact quota per level", all(t == a == n for _, t, a, n in quotas),
                    ", ".join(f"L{lvl} {n}/{a}/{t}" for lvl, t, a, n in quotas) + " (rows/accepted/target)"),
              Check("0 duplicate signatures", dup == 0 and multi == 0,
                    f"{dup} duplicate signature(s), {multi} slot(s) with several accepted attempts")]
    left = orphans(engine, release, storage)
    temps = sorted(str(p.relative_to(root)) for p in root.rglob("*") if _TEMP.search(p.name)
                   and not (p.name == ".staging" and p.is_dir() and not any(p.iterdir())))
    checks.append(Check("0 partial folders", not left["partial"] and not temps,
                        f"{len(left['partial'])} staging entr(ies), {len(temps)} temporary file(s) {temps[:5]}"))
    checks.append(Check("0 orphans", not left["unrecorded"] and not left["missing"],
                        f"{len(left['unrecorded'])} folder(s) without a row {left['unrecorded'][:5]}, "
                        f"{len(left['missing'])} row(s) without a folder {left['missing'][:5]}"))
    verify = subprocess.run([sys.executable, "-m", "cadforge.cli", "verify", str(root)], cwd=ROOT,
                            capture_output=True, text=True, timeout=1800)
    checks.append(Check("cadforge verify clean", verify.returncode == 0,
                        f"exit {verify.returncode}" + ("" if verify.returncode == 0 else
                                                       f": {(verify.stdout + verify.stderr)[-600:]}")))
    differ = sorted(s for s in set(reference) | set(hashes) if reference.get(s) != hashes.get(s))
    checks.append(Check("sample hashes = embedded run", not differ and len(hashes) == len(reference),
                        f"{len(hashes)} samples, {len(differ)} differ {differ[:10]}"))
    return checks


def api_reports(stack: Stack, rid: int) -> Check:
    """After its restarts the API answers /healthz and reports the release complete."""
    import httpx

    try:
        wait_for(lambda: http_ok(stack.api_url + "/healthz"), 120, "the API to answer /healthz", stack)
        status = httpx.get(f"{stack.api_url}/releases/{rid}", timeout=10).json().get("status")
    except (AssertionError, httpx.HTTPError, ValueError) as exc:
        return Check("API up, reports complete", False, f"{type(exc).__name__}: {str(exc)[:200]}")
    return Check("API up, reports complete", status == "complete", f"GET /releases/{rid}: status {status}")


def service_errors(stack_logs: Path) -> dict[str, int]:
    """Tracebacks per log (printed: a recovered fault logs some; an unexpected one is worth reading)."""
    return {p.name: p.read_text(errors="replace").count("Traceback") for p in sorted(stack_logs.glob("*.log"))}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=400)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--faults", type=int, default=20, help="faults in all (each kind at least once)")
    ap.add_argument("--seed", type=int, default=0, help="release seed (and fault schedule)")
    ap.add_argument("--fault-seed", type=int, help="seed of the fault schedule (default: --seed)")
    ap.add_argument("--keep", action="store_true", help="keep the temporary folder (logs, releases, clusters)")
    ap.add_argument("--reference", type=Path, help="folder of the embedded reference (kept and resumed)")
    ap.add_argument("--no-baseline", action="store_true", help="skip the fault-free distributed run")
    ap.add_argument("--concurrent-baseline", action="store_true",
                    help="run the fault-free distributed run at the same time, on servers of its own (both runs then "
                         "share the machine alike: a fair comparison on a busy host, in half the time)")
    ap.add_argument("--timeout", type=float, default=5400, help="seconds a release may take")
    args = ap.parse_args()
    spec = ReleaseSpec(name="chaos", samples=args.samples, seed=args.seed)
    tmp = Path(tempfile.mkdtemp(prefix="cadforge-chaos-"))
    print(f"chaos: {args.samples} samples, {args.workers} workers, seed {args.seed}; folder {tmp}", flush=True)
    fault_seed = args.seed if args.fault_seed is None else args.fault_seed
    faults = plan_faults(args.faults, fault_seed)
    print("fault plan: " + ", ".join(f"{k} x{n}" for k, n in fault_counts(args.faults).items()), flush=True)
    cluster = Cluster(tmp, args.workers)
    figures: dict = {"samples": args.samples, "workers": args.workers, "seed": args.seed}
    baseline: Baseline | None = None
    try:
        cluster.start_servers()
        t_emb, reference, reused = embedded_reference(spec, args.workers, args.reference or tmp / "embedded")
        print(f"embedded reference: {t_emb:.1f} s{' (reused)' if reused else ''}, {len(reference)} samples", flush=True)
        figures["embedded_s"] = round(t_emb, 1)
        if args.concurrent_baseline:
            baseline = Baseline(tmp / "baseline-cluster", args.workers, spec, args.seed, args.timeout)
            baseline.start()
        elif not args.no_baseline:
            base, _ = run_release(cluster, "baseline", spec, [], args.seed, args.timeout)
            cluster.stop_stack()
            figures["fault_free_s"] = round(base.seconds, 1)
            print(f"fault-free distributed run: {base.seconds:.1f} s (POST -> complete)", flush=True)
        print("chaos run:", flush=True)
        run, engine = run_release(cluster, "chaos", spec, faults, fault_seed, args.timeout)
        if baseline is not None:
            baseline.join()
            if baseline.seconds is not None:
                figures["fault_free_s"] = round(baseline.seconds, 1)
            print(f"fault-free distributed run (concurrent, own servers): {baseline.seconds} s; {baseline.error or ''}",
                  flush=True)
        figures["chaos_s"] = round(run.seconds, 1)
        storage, logs = cluster.stack.storage, cluster.stack.logs
        api = api_reports(cluster.stack, run.release_id)
        cluster.stop_stack()
        checks = check_release(engine, run.release_id, storage, reference, run.hashes) + [api]
        by_kind = {k: sum(f.kind == k for f in run.faults) for k in KINDS}
        checks.append(Check("every fault kind injected", all(by_kind.values()) and len(run.faults) >= args.faults,
                            f"{len(run.faults)} faults: " + ", ".join(f"{k} {n}" for k, n in by_kind.items())))
        for c in checks:
            print(f"{'PASS' if c.ok else 'FAIL'}  {c.name}: {c.detail}", flush=True)
        base_s = figures.get("fault_free_s")
        print(f"wall time: {run.seconds:.1f} s with {len(run.faults)} faults"
              + (f" vs {base_s:.1f} s fault-free ({run.seconds / base_s:.2f}x)" if base_s else "")
              + f"; embedded reference {t_emb:.1f} s", flush=True)
        print(f"tracebacks in the service logs: {service_errors(logs)}", flush=True)
        figures.update(faults=[asdict(f) for f in run.faults], by_kind=by_kind,
                       checks=[asdict(c) for c in checks])
        print(json.dumps(figures))
        return 0 if all(c.ok for c in checks) else 1
    finally:
        cluster.stop()
        if baseline is not None and baseline.is_alive():  # this run failed: stop the baseline's servers too
            baseline.cluster.stop()
        if not args.keep:
            shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
