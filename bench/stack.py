"""Launching the distributed stack for the service tests and the benchmarks: service processes
(Celery workers, scheduler, packager, API) as subprocesses, a private ``redis-server`` and a
private PostgreSQL cluster (initdb + pg_ctl in a temporary folder, on free ports), both restartable
without disturbing anyone else's, and readings of processes from ``/proc``.

``tests/services/conftest.py`` builds its fixtures on this module; ``bench/chaos.py`` and
``bench/soak.py`` run whole releases on it.
"""

from __future__ import annotations

import glob
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def http_ok(url: str) -> bool:
    import httpx

    try:
        return httpx.get(url, timeout=2).status_code == 200
    except httpx.HTTPError:
        return False


def wait_for(predicate: Callable[[], object], timeout: float, what: str, stack: Stack | None = None,
             interval: float = 0.2):
    deadline = time.time() + timeout
    while time.time() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(interval)
    raise AssertionError(f"timed out after {timeout:g} s waiting for {what}\n" + (stack.tails() if stack else ""))


class PrivateRedis:
    """A redis-server process of our own (restartable without disturbing anyone else's)."""

    def __init__(self, folder: Path):
        self.folder, self.port, self.proc = folder, free_port(), None
        folder.mkdir(parents=True, exist_ok=True)

    @property
    def url(self) -> str:
        return f"redis://127.0.0.1:{self.port}/0"

    def start(self) -> None:
        import redis

        self.proc = subprocess.Popen(["redis-server", "--port", str(self.port), "--bind", "127.0.0.1", "--save", "",
                                      "--appendonly", "no", "--dir", str(self.folder)],
                                     stdout=open(self.folder / "redis.log", "ab"), stderr=subprocess.STDOUT)
        deadline = time.time() + 20
        while time.time() < deadline:
            try:
                if redis.Redis(port=self.port, socket_connect_timeout=1).ping():
                    return
            except Exception:  # noqa: BLE001
                time.sleep(0.1)
        raise AssertionError("redis-server did not start")

    def stop(self) -> None:
        if self.proc and self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(10)

    def restart(self) -> None:
        self.stop()
        self.start()


class PrivatePostgres:
    """A PostgreSQL cluster of our own: ``initdb`` into ``folder``, served on a free port by the
    ``postgres`` user (the server refuses root); ``restart`` is ``pg_ctl restart`` of this server only."""

    def __init__(self, folder: Path, user: str = "postgres", extra_conf: str = ""):
        self.folder, self.user, self.port = Path(folder), user, free_port()
        self.extra_conf = extra_conf  # more postgresql.conf lines (e.g. shared_preload_libraries)
        self.data = self.folder / "data"
        found = sorted(glob.glob("/usr/lib/postgresql/*/bin/initdb"))
        if not found:
            raise RuntimeError("no PostgreSQL server binaries under /usr/lib/postgresql/*/bin")
        self.bin = Path(found[-1]).parent

    def url(self, database: str = "postgres") -> str:
        return f"postgresql+psycopg://postgres@127.0.0.1:{self.port}/{database}"

    def _run(self, *argv: str, timeout: float = 120) -> None:
        done = subprocess.run(["runuser", "-u", self.user, "--", *argv], capture_output=True, text=True,
                              timeout=timeout)
        if done.returncode != 0:
            raise RuntimeError(f"{argv[0]} failed ({done.returncode}): {done.stdout[-2000:]} {done.stderr[-2000:]}")

    def _pg_ctl(self, action: str, *extra: str) -> None:
        self._run(str(self.bin / "pg_ctl"), "-D", str(self.data), "-l", str(self.folder / "postgres.log"), "-w",
                  "-t", "60", *extra, action)

    def start(self) -> None:
        """initdb (first time) and start; returns once the server accepts connections."""
        self.folder.mkdir(parents=True, exist_ok=True)
        shutil.chown(self.folder, self.user, self.user)
        for parent in self.folder.parents:  # the server's user must reach its folder (mkdtemp makes 0700)
            st = parent.stat()
            if st.st_uid == os.getuid() and not st.st_mode & 0o001:
                parent.chmod(st.st_mode | 0o711)
        if not (self.data / "PG_VERSION").exists():
            self._run(str(self.bin / "initdb"), "-D", str(self.data), "-U", "postgres", "-A", "trust", "--no-sync",
                      "-E", "UTF8")
            with open(self.data / "postgresql.conf", "a") as conf:
                conf.write(f"\nport = {self.port}\nlisten_addresses = '127.0.0.1'\n"
                           f"unix_socket_directories = '{self.folder}'\nmax_connections = 300\n"
                           "fsync = off\nfull_page_writes = off\n" + self.extra_conf + "\n")
        self._pg_ctl("start")

    def restart(self, mode: str = "fast") -> None:
        self._pg_ctl("restart", "-m", mode)

    def stop(self) -> None:
        if (self.data / "postmaster.pid").exists():
            try:
                self._pg_ctl("stop", "-m", "immediate")
            except RuntimeError:
                pass

    def create_database(self, name: str) -> str:
        """CREATE DATABASE ``name`` migrated to Alembic head; returns its URL."""
        from sqlalchemy import create_engine, text

        from services.common.db import upgrade

        admin = create_engine(self.url(), isolation_level="AUTOCOMMIT")
        with admin.connect() as conn:
            conn.execute(text(f'CREATE DATABASE "{name}"'))
        admin.dispose()
        upgrade(self.url(name))
        return self.url(name)


_PROFILED = """import cProfile, runpy, sys, time
out, sys.argv = sys.argv[1], sys.argv[2:]
profile = cProfile.Profile(time.process_time)
profile.enable()
try:
    runpy.run_module(sys.argv[0], run_name="__main__")
except SystemExit:
    pass
finally:
    profile.disable()
    profile.dump_stats(out)
"""
"""Runs a module (argv[2:]) under cProfile counting CPU time, not wall time; the statistics go to argv[1]."""


class Stack:
    """Service processes against one database, broker and storage (``overrides``: ``CADFORGE_*`` values)."""

    def __init__(self, tmp: Path, database: str, broker: str, queue: str, api_key: str = "", **overrides):
        self.tmp, self.logs = tmp, tmp / "logs"
        self.logs.mkdir(parents=True, exist_ok=True)
        self.storage = tmp / "storage"
        self.storage.mkdir(parents=True, exist_ok=True)
        self.procs: dict[str, subprocess.Popen] = {}
        self.env = {**os.environ, "PYTHONPATH": str(ROOT), "CADFORGE_DATABASE_URL": database,
                    "CADFORGE_BROKER_URL": broker, "CADFORGE_QUEUE": queue, "CADFORGE_STORAGE": str(self.storage),
                    "CADFORGE_API_KEYS": api_key, "CADFORGE_POLL_S": "0.2", "CADFORGE_QUEUE_DEPTH": "4",
                    "CADFORGE_LOST_GRACE_S": "4", "CADFORGE_RECONCILE_S": "5", "CADFORGE_PACKAGER_POLL_S": "0.5",
                    "CADFORGE_PACKAGER_THREADS": "2", "CADFORGE_SOFT_TIME_LIMIT_S": "90", "CADFORGE_TIME_LIMIT_S": "100",
                    "CADFORGE_VISIBILITY_TIMEOUT_S": "120", "CADFORGE_RESTART_GRACE_S": "100",
                    "CADFORGE_LOG_LEVEL": "INFO", "PYTHONUNBUFFERED": "1",
                    "CADFORGE_HEARTBEAT_DIR": str(tmp / "heartbeat")}
        self.env.update({k: str(v) for k, v in overrides.items()})
        self.queue = queue
        self.api_url: str | None = None
        self._argv: dict[str, list[str]] = {}

    def _start(self, name: str, argv: list[str]) -> subprocess.Popen:
        log = open(self.logs / f"{name}.log", "ab")
        proc = subprocess.Popen(argv, cwd=ROOT, env=self.env, stdout=log, stderr=subprocess.STDOUT,
                                start_new_session=True)
        self.procs[name], self._argv[name] = proc, argv
        return proc

    def worker(self, name: str, app: str = "services.worker.app") -> subprocess.Popen:
        """A Celery worker of concurrency 1 (``app``: the Celery app module; the benchmarks' null pipeline)."""
        return self._start(name, [sys.executable, "-m", "celery", "-A", app, "worker", "--pool",
                                  "prefork", "--concurrency", "1", "--queues", self.queue, "--hostname",
                                  f"{name}-{self.queue}@%h", "--without-gossip", "--without-mingle",
                                  "--without-heartbeat", "--loglevel", "INFO"])

    def scheduler(self, name: str = "scheduler", profile: Path | None = None) -> subprocess.Popen:
        """The scheduler; with ``profile``, under cProfile (CPU time) writing its statistics there when it stops."""
        if profile is None:
            return self._start(name, [sys.executable, "-m", "services.cli", "scheduler"])
        return self._start(name, [sys.executable, "-c", _PROFILED, str(profile), "services.cli", "scheduler"])

    def packager(self, name: str = "packager") -> subprocess.Popen:
        return self._start(name, [sys.executable, "-m", "services.cli", "packager"])

    def api(self, name: str = "api", port: int | None = None, wait: bool = True) -> str:
        port = port or free_port()
        self._start(name, [sys.executable, "-m", "services.cli", "api", "--host", "127.0.0.1", "--port", str(port)])
        self.api_url = f"http://127.0.0.1:{port}"
        if wait:
            wait_for(lambda: http_ok(self.api_url + "/healthz"), 300, "the API to answer /healthz", self)
        return self.api_url

    def restart(self, name: str) -> subprocess.Popen:
        """Start ``name`` again with the command line it was started with (a supervisor's restart)."""
        return self._start(name, self._argv[name])

    def kill(self, name: str, sig: int = signal.SIGKILL) -> None:
        """Signal the process group (a worker with its pool child and sandbox children)."""
        proc = self.procs[name]
        try:
            os.killpg(proc.pid, sig)
        except ProcessLookupError:
            pass
        proc.wait(30)

    def stop(self) -> None:
        for proc in list(self.procs.values()):
            if proc.poll() is None:
                try:
                    os.killpg(proc.pid, signal.SIGTERM)
                except ProcessLookupError:
                    continue
        deadline = time.time() + 10
        for proc in self.procs.values():
            try:
                proc.wait(max(0.1, deadline - time.time()))
            except subprocess.TimeoutExpired:
                try:
                    os.killpg(proc.pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
                proc.wait(10)

    def tails(self, lines: int = 40) -> str:
        out = []
        for path in sorted(self.logs.glob("*.log")):
            text_ = path.read_text(errors="replace").splitlines()[-lines:]
            out.append(f"--- {path.name} ---\n" + "\n".join(text_))
        return "\n".join(out)


def purge_queue(broker: str, queue: str) -> None:
    """Remove what a run's queue left in a shared Redis: the list, kombu's bindings, unacked entries."""
    import redis

    try:
        client = redis.Redis.from_url(broker, socket_connect_timeout=3)
        client.delete(queue, f"_kombu.binding.{queue}", f"_kombu.binding_permanent.{queue}")
        client.zrem("_kombu.binding_deadlines", queue)
        for tag, raw in client.hscan_iter("unacked"):
            try:
                if json.loads(raw)[2] == queue:
                    client.hdel("unacked", tag)
                    client.zrem("unacked_index", tag)
            except (ValueError, IndexError, TypeError):
                continue
    except redis.RedisError:
        pass


# /proc readings ---------------------------------------------------------------------------------------
def proc_stats() -> Iterator[tuple[int, list[str]]]:
    """``(pid, fields)`` of every live process; ``fields`` is /proc/<pid>/stat after the command
    name: ``[0]`` state, ``[1]`` ppid, ``[2]`` pgrp, ``[3]`` session, ``[11]``/``[12]`` utime/stime."""
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                yield int(entry), Path(f"/proc/{entry}/stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue


def children(pid: int) -> list[int]:
    """Direct children of ``pid`` (from /proc/<pid>/task/*/children)."""
    out: list[int] = []
    for path in glob.glob(f"/proc/{pid}/task/*/children"):
        try:
            out += [int(c) for c in Path(path).read_text().split()]
        except OSError:
            continue
    return out


def rss_kb(pid: int) -> int:
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    except OSError:
        pass
    return 0


def fd_count(pid: int) -> int:
    try:
        return len(os.listdir(f"/proc/{pid}/fd"))
    except OSError:
        return 0


@dataclass
class Footprint:
    """Resident memory and open descriptors summed over some processes."""

    processes: int
    rss_mb: float
    fds: int


def footprint(pids: list[int]) -> Footprint:
    live = [p for p in pids if Path(f"/proc/{p}").exists()]
    return Footprint(len(live), sum(rss_kb(p) for p in live) / 1024, sum(fd_count(p) for p in live))
