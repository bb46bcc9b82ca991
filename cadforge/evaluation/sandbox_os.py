"""The OS-level sandbox for untrusted predictions: bubblewrap around a pre-imported server.

:class:`SandboxServer` starts :mod:`cadforge.evaluation.server` inside ``bwrap``:

* its own network (a loopback of its own), pid namespace (it sees only itself), IPC and UTS;
* **never root**: started by root (as CI and most containers run), the sandbox gets no user
  namespace (one would map its root to the host's root, to which ``/proc/sys`` is writable) and
  the server drops, first thing, to a uid and gid of its own that no host file or process has
  (:func:`sandbox_uid`), so file permissions and ``RLIMIT_NPROC`` (which caps threads too)
  bind; started by anyone else, it runs in a user namespace of its own as that user, nested
  ones disabled;
* a read-only view of only what Python needs: ``/usr`` (and its ``/lib``/``/bin`` links), the
  Python installation, the virtual environment and the cadforge package. Nothing else of the
  host exists inside (no ``/home``, ``/root``, ``/tmp``, ``/run``, ``/var``, repository or
  release); the root, ``/dev``, ``/proc/sys`` and the other global entries of ``/proc``
  (:data:`PROC_READONLY`) are read-only; the rest of ``/proc`` is the sandbox's own;
* one writable folder, ``/scratch``: a private tmpfs capped at ``scratch_mb``, emptied after
  every request (a server that cannot empty it is replaced), so no prediction sees another's;
* a cleared environment (``PATH``, ``HOME``, ``TMPDIR`` and thread counts only), every
  capability dropped (root's start keeps only ``CAP_SETUID``/``CAP_SETGID`` until the server's
  drop, which clears them), a new session (no terminal injection), killed with its parent.

Inside, every prediction runs in a forked child with rlimits (address space, CPU, file size,
open files) and a wall-clock kill; the program text itself in a grandchild that also has a
process limit and the seccomp filter of :mod:`cadforge.evaluation.seccomp`. Requests and
replies are JSON lines on pipes; the evaluator validates every reply, replaces lone surrogates
in its strings (:func:`clean_reply`) and never unpickles.
``isolation="none"`` (``--unsafe-no-sandbox``) runs the same server without bubblewrap.
"""

from __future__ import annotations

import itertools
import json
import os
import select
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any, cast

from cadforge.errors import SandboxUnavailable
from cadforge.fsio import clean_text

__all__ = ["PROC_READONLY", "Pending", "SandboxConfig", "SandboxServer", "SandboxUnavailable", "bwrap_argv", "clean_reply",
           "probe_sandbox", "readonly_paths", "sandbox_uid"]

REPLY_STATUSES = ("ok", "error", "timeout", "crash", "oom")
MAX_REPLY_BYTES = 64 << 20
SCRATCH = "/scratch"
_SERVER_CODE = "import sys; from cadforge.evaluation.server import main; sys.exit(main())"




@dataclass(frozen=True)
class SandboxConfig:
    """How predictions are confined.

    Attributes:
        isolation: ``"bwrap"`` (bubblewrap) or ``"none"`` (process isolation only: unsafe).
        timeout_s: wall-clock limit per prediction (the program's own run gets at most half).
        memory_mb: address-space limit per prediction (cadquery alone maps about 1 GB).
        scratch_mb: size of the sandbox's only writable folder.
        seccomp: install the seccomp filter around the program's execution where supported.
        extra_ro_binds: further host paths visible read-only inside (tests).
        start_timeout_s: seconds to wait for a server to import cadquery and report ready.
        grace_s: seconds past ``timeout_s`` after which a silent server counts as hung.
        bwrap: the bubblewrap executable (found on ``PATH`` when None).
    """

    isolation: str = "bwrap"
    timeout_s: float = 60.0
    memory_mb: int = 4096
    scratch_mb: int = 256
    seccomp: bool = True
    extra_ro_binds: tuple[str, ...] = ()
    start_timeout_s: float = 180.0
    grace_s: float = 20.0
    bwrap: str | None = None


def _python_paths() -> list[str]:
    import cadforge

    paths = {sys.prefix, sys.base_prefix, sys.exec_prefix, sys.base_exec_prefix,
             str(Path(cadforge.__file__).resolve().parent), str(Path(sys.executable).resolve().parent.parent)}
    return [str(Path(p).resolve()) for p in paths if os.path.exists(p)]


def readonly_paths(extra: tuple[str, ...] = ()) -> list[str]:
    """Host paths bound read-only into the sandbox (outermost only, sorted)."""
    wanted = ["/usr"] + [p for p in ("/lib", "/lib64", "/bin", "/sbin", "/lib32", "/libx32")
                         if os.path.exists(p) and not os.path.islink(p)]
    wanted += ["/etc/ld.so.cache"] if os.path.exists("/etc/ld.so.cache") else []
    wanted += _python_paths() + [str(Path(p).resolve()) for p in extra]
    out: list[str] = []
    for path in sorted(set(wanted), key=lambda p: (p.count("/"), p)):
        if not any(path == o or path.startswith(o.rstrip("/") + "/") for o in out):
            out.append(path)
    return sorted(out)


PROC_READONLY = ("/proc/sys", "/proc/sysrq-trigger", "/proc/irq", "/proc/bus", "/proc/fs", "/proc/acpi",
                 "/proc/scsi", "/proc/driver")
"""Global (not per-process) entries of ``/proc`` bound read-only over the sandbox's own ``/proc``."""
_NAMESPACES = ("--unshare-ipc", "--unshare-pid", "--unshare-net", "--unshare-uts", "--unshare-cgroup-try")
_UID_BASE = 0x6CF00000  # sandbox uids: far above any uid a system or directory service hands out
_UID_NEXT = itertools.count(1)


def sandbox_uid() -> int:
    """A fresh uid (used as the gid too) for one sandbox server started by root.

    Unique to this evaluator process and server start, so that no host file, process or other
    server shares it: ``RLIMIT_NPROC`` then counts exactly the server's own tasks.
    """
    return _UID_BASE + ((os.getpid() & 0xFFFFF) << 8) + (next(_UID_NEXT) & 0xFF)


def bwrap_argv(config: SandboxConfig, userns: bool = True) -> list[str]:
    """The bubblewrap command line (without the command to run inside).

    ``userns=False`` is root's form: no user namespace, only ``CAP_SETUID``/``CAP_SETGID`` kept
    so that the server can drop to :func:`sandbox_uid` (``--drop-uid``); ``/scratch`` is then
    world-writable (everything inside runs as that one uid).
    """
    exe = config.bwrap or shutil.which("bwrap") or "bwrap"
    argv = [exe, *_NAMESPACES]
    if userns:
        argv += ["--unshare-user", "--disable-userns", "--cap-drop", "ALL"]
    else:
        argv += ["--cap-drop", "ALL", "--cap-add", "CAP_SETUID", "--cap-add", "CAP_SETGID"]
    argv += ["--die-with-parent", "--new-session", "--clearenv", "--hostname", "cadforge-sandbox"]
    for link in ("/lib", "/lib64", "/bin", "/sbin"):
        if os.path.islink(link):
            argv += ["--symlink", os.readlink(link), link]
    binds = readonly_paths(config.extra_ro_binds)
    for folder in _ancestors(binds):  # readable by the sandbox uid (bwrap would make them 0700)
        argv += ["--perms", "0755", "--dir", folder]
    for path in binds:
        argv += ["--ro-bind", path, path]
    argv += ["--proc", "/proc"]
    for path in PROC_READONLY:
        if os.path.exists(path):
            argv += ["--ro-bind", path, path]
    argv += ["--dev", "/dev", "--perms", "0700" if userns else "0777", "--size", str(int(config.scratch_mb) << 20),
             "--tmpfs", SCRATCH, "--remount-ro", "/dev", "--remount-ro", "/", "--chdir", SCRATCH]
    for key, value in _env(SCRATCH).items():
        argv += ["--setenv", key, value]
    return argv + ["--"]


def _ancestors(paths: list[str]) -> list[str]:
    """The folders above ``paths`` that bubblewrap would create, outermost first."""
    out: set[str] = set()
    for path in paths:
        parent = Path(path).parent
        while str(parent) != "/" and not os.path.islink(f"/{parent.parts[1]}"):
            out.add(str(parent))
            parent = parent.parent
    return sorted(out, key=lambda p: (p.count("/"), p))


def clean_reply(value: object, depth: int = 0) -> object:
    """A reply with every string's lone surrogates replaced (U+FFFD); nesting past 64 is cut."""
    if isinstance(value, str):
        return clean_text(value)
    if depth > 64:
        return None
    if isinstance(value, dict):
        return {clean_text(str(k)): clean_reply(v, depth + 1) for k, v in value.items()}
    if isinstance(value, list):
        return [clean_reply(v, depth + 1) for v in value]
    return value


def _env(scratch: str) -> dict[str, str]:
    return {"PATH": "/usr/bin:/bin", "HOME": scratch, "TMPDIR": scratch, "LANG": "C.UTF-8",
            "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1",
            "PYTHONDONTWRITEBYTECODE": "1", "PYTHONHASHSEED": "0"}


_PROBES: dict[tuple[Any, ...], dict[str, Any]] = {}
_PROBE_LOCK = threading.Lock()


def _as_root() -> bool:
    return os.geteuid() == 0


DEFAULT_CONFIG = SandboxConfig()
"""The default confinement (bubblewrap, 60 s, 4 GB)."""


def require_sandbox(config: SandboxConfig) -> None:
    """Raise :class:`SandboxUnavailable` when ``config`` asks for bubblewrap and it cannot run here."""
    if config.isolation == "bwrap":
        probe = probe_sandbox(config)
        if not probe["ok"]:
            raise SandboxUnavailable(f"the OS sandbox is unavailable: {probe['reason']}")


def probe_sandbox(config: SandboxConfig = DEFAULT_CONFIG) -> dict[str, Any]:
    """Check that bubblewrap runs Python here, unprivileged inside:
    ``{"ok", "reason", "userns", "bwrap", "version"}``.

    Started by root, the check also drops to a sandbox uid inside, as the server will.
    """
    exe = config.bwrap or shutil.which("bwrap")
    key = (exe, config.extra_ro_binds, config.scratch_mb, _as_root())
    with _PROBE_LOCK:
        if key in _PROBES:
            return _PROBES[key]
        result = {"ok": False, "reason": "bubblewrap (bwrap) not found on PATH", "userns": None, "bwrap": exe,
                  "version": None}
        if exe:
            result.update(_probe_run(exe, config))
        _PROBES[key] = result
        return result


def _probe_run(exe: str, config: SandboxConfig) -> dict[str, Any]:
    result: dict[str, Any] = {}
    try:
        version = subprocess.run([exe, "--version"], capture_output=True, text=True, timeout=30)
        result["version"] = version.stdout.strip() or None
    except (OSError, subprocess.SubprocessError):
        pass
    userns = not _as_root()
    code = ("import os, cadforge; from cadforge.evaluation.server import drop_privileges; "
            f"drop_privileges({sandbox_uid()}) if os.getuid() == 0 else None; print('sandbox-ok', os.getuid())")
    argv = bwrap_argv(SandboxConfig(bwrap=exe, extra_ro_binds=config.extra_ro_binds), userns)
    try:
        run = subprocess.run(argv + [sys.executable, "-I", "-B", "-c", code], capture_output=True, text=True,
                             timeout=120, stdin=subprocess.DEVNULL, env=_env(SCRATCH))
    except (OSError, subprocess.SubprocessError) as exc:
        return {**result, "reason": f"bwrap failed to start: {exc}"}
    if run.returncode == 0 and "sandbox-ok" in run.stdout and " 0\n" not in run.stdout:
        return {**result, "ok": True, "reason": None, "userns": userns}
    return {**result, "reason": f"bwrap exited {run.returncode}: {run.stderr.strip()[-300:]}"}


@dataclass
class _Proc:
    popen: subprocess.Popen[bytes]
    log: IO[bytes]
    buf: bytearray = field(default_factory=bytearray)

    @property
    def stdin(self) -> IO[bytes]:
        assert self.popen.stdin is not None  # started with stdin=PIPE
        return self.popen.stdin

    @property
    def stdout(self) -> IO[bytes]:
        assert self.popen.stdout is not None  # started with stdout=PIPE
        return self.popen.stdout


class SandboxServer:
    """One sandboxed evaluation server (one worker); requests are served one at a time.

    A server that dies or stops answering is killed, its request is answered with a
    ``"crash"``/``"timeout"`` reply, and the next request starts a fresh one.

    Raises:
        SandboxUnavailable: at start, when bubblewrap cannot run (``isolation="bwrap"``).
    """

    def __init__(self, config: SandboxConfig = SandboxConfig()) -> None:
        if config.isolation not in ("bwrap", "none"):
            raise ValueError(f"isolation must be 'bwrap' or 'none', got {config.isolation!r}")
        self.config = config
        self.info: dict[str, Any] = {}
        self.starts = 0
        self._proc: _Proc | None = None
        self._next_id = 0
        self._host_scratch: str | None = None
        self._lock = threading.Lock()

    # lifecycle -----------------------------------------------------------------------------
    def _argv(self) -> tuple[list[str], str | None, dict[str, Any] | None]:
        py = [sys.executable, "-I", "-B", "-c", _SERVER_CODE]
        if self.config.isolation == "none":
            self._host_scratch = self._host_scratch or tempfile.mkdtemp(prefix="cadforge-eval-")
            return py + ["--scratch", self._host_scratch], self._host_scratch, _env(self._host_scratch)
        probe = probe_sandbox(self.config)
        if not probe["ok"]:
            raise SandboxUnavailable(f"the OS sandbox is unavailable: {probe['reason']}")
        # bwrap's own environment must hold nothing either: the sandbox's pid 1 is a copy of bwrap,
        # and its /proc/1/environ is readable inside.
        argv = bwrap_argv(self.config, probe["userns"]) + py + ["--scratch", SCRATCH, "--own-pid-namespace"]
        if not probe["userns"]:
            argv += ["--drop-uid", str(sandbox_uid())]
        return argv, None, _env(SCRATCH)

    def start(self) -> dict[str, Any]:
        """Start the server (if not running) and return its ready report."""
        with self._lock:
            self._ensure()
            return self.info

    def _ensure(self) -> None:
        if self._proc is not None and self._proc.popen.poll() is None:
            return
        self._kill()
        argv, cwd, env = self._argv()
        log = tempfile.TemporaryFile(prefix="cadforge-eval-server-")
        popen = subprocess.Popen(argv, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=log, cwd=cwd, env=env,
                                 start_new_session=True, close_fds=True)
        self._proc = _Proc(popen, log)
        self.starts += 1
        ready = self._read_line(time.monotonic() + self.config.start_timeout_s)
        if not isinstance(ready, dict) or ready.get("ready") is not True:
            tail = self._log_tail()
            self._kill()
            raise SandboxUnavailable(f"evaluation server did not start: {ready!r}; log: {tail}")
        if ready.get("preload_errors"):
            self._kill()
            raise SandboxUnavailable(f"evaluation server could not import: {ready['preload_errors']}")
        self.info = {"isolation": self.config.isolation, "seccomp": bool(ready.get("seccomp")) and self.config.seccomp,
                     "seccomp_problem": ready.get("seccomp_problem"), "uid": ready.get("uid"),
                     "own_pid_namespace": ready.get("own_pid_namespace"), "import_s": ready.get("import_s"),
                     "python": ready.get("python"), "threads": ready.get("threads"),
                     "warm_up_problem": ready.get("warm_up"), "huge_pages": ready.get("huge_pages")}

    def _log_tail(self) -> str:
        if self._proc is None:
            return ""
        try:
            self._proc.log.seek(0, os.SEEK_END)
            size = self._proc.log.tell()
            self._proc.log.seek(max(0, size - 2000))
            return self._proc.log.read().decode(errors="replace")
        except (OSError, ValueError):
            return ""

    def _kill(self) -> None:
        proc, self._proc = self._proc, None
        if proc is None:
            return
        try:
            os.killpg(proc.popen.pid, signal.SIGKILL)
        except OSError:
            pass
        try:
            proc.popen.kill()
        except OSError:
            pass
        for stream in (proc.stdin, proc.stdout):
            try:
                stream.close()
            except OSError:
                pass
        proc.popen.wait()
        proc.log.close()

    def close(self) -> None:
        """Stop the server (politely, then by SIGKILL) and remove its scratch folder."""
        with self._lock:
            if self._proc is not None and self._proc.popen.poll() is None:
                try:
                    self._proc.stdin.write(b'{"kind": "stop"}\n')
                    self._proc.stdin.flush()
                    self._proc.popen.wait(5)
                except (OSError, subprocess.TimeoutExpired, ValueError):
                    pass
            self._kill()
            if self._host_scratch:
                shutil.rmtree(self._host_scratch, ignore_errors=True)
                self._host_scratch = None

    def __enter__(self) -> SandboxServer:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # protocol ------------------------------------------------------------------------------
    def _running(self) -> _Proc:
        assert self._proc is not None, "the server is started (_ensure)"
        return self._proc

    def _read_line(self, deadline: float) -> object:
        """One JSON value from the server's stdout, or a string saying why there is none."""
        proc = self._running()
        fd = proc.stdout.fileno()
        while b"\n" not in proc.buf:
            left = deadline - time.monotonic()
            if left <= 0:
                return "timeout"
            ready, _, _ = select.select([fd], [], [], min(left, 1.0))
            if not ready:
                continue
            chunk = os.read(fd, 1 << 20)
            if not chunk:
                return "eof"
            proc.buf += chunk
            if len(proc.buf) > MAX_REPLY_BYTES:
                return "oversized reply"
        line, _, rest = bytes(proc.buf).partition(b"\n")
        proc.buf = bytearray(rest)
        try:
            return json.loads(line)
        except (ValueError, RecursionError, MemoryError):
            return "malformed reply"

    def request(self, kind: str, payload: dict[str, Any], timeout_s: float | None = None) -> dict[str, Any]:
        """Run one request; returns ``{"status", "value", "error_type", "message", "stage", ...}``.

        Never raises for what the prediction does; raises :class:`SandboxUnavailable` only when
        a server cannot be started at all.
        """
        return self.receive(self.send(kind, payload, timeout_s))

    def send(self, kind: str, payload: dict[str, Any], timeout_s: float | None = None) -> Pending:
        """Send one request and return at once; :meth:`receive` gives its reply (the caller may work meanwhile).

        One request at a time: the server is held (other threads' requests wait) until :meth:`receive`,
        which must follow exactly once.
        """
        timeout = float(timeout_s if timeout_s is not None else self.config.timeout_s)
        self._lock.acquire()
        try:
            self._ensure()
            self._next_id += 1
            pending = Pending(self._next_id, time.monotonic(), timeout)
            req = {"id": pending.rid, "kind": kind, "payload": payload, "timeout_s": timeout,
                   "memory_mb": self.config.memory_mb}
            try:
                stdin = self._running().stdin
                stdin.write(json.dumps(req).encode() + b"\n")
                stdin.flush()
            except (OSError, ValueError) as exc:
                pending.error = f"pipe error {exc!r}"
        except BaseException:
            self._lock.release()
            raise
        return pending

    def receive(self, pending: Pending) -> dict[str, Any]:
        """The reply to a request :meth:`send` sent (a ``"crash"``/``"timeout"`` one when the server is lost)."""
        try:
            reply: object = pending.error
            if reply is None:
                try:
                    reply = self._read_line(pending.t0 + pending.timeout + self.config.grace_s + min(20.0, pending.timeout / 2))
                except (OSError, ValueError) as exc:
                    reply = f"pipe error {exc!r}"
            if isinstance(reply, dict) and reply.get("id") == pending.rid and reply.get("status") in REPLY_STATUSES:
                if reply.get("restart"):  # it could not empty its scratch: the next request gets a new one
                    self._kill()
                return cast("dict[str, Any]", clean_reply(reply))  # a dict stays a dict
            status = "timeout" if reply == "timeout" else "crash"
            self._kill()
            return {"id": pending.rid, "status": status, "value": None, "error_type": "SandboxServer",
                    "message": f"sandbox server lost ({reply if isinstance(reply, str) else 'bad reply'})",
                    "stage": None, "wall_s": round(time.monotonic() - pending.t0, 4)}
        finally:
            self._lock.release()


@dataclass
class Pending:
    """A request :meth:`SandboxServer.send` sent, awaiting :meth:`SandboxServer.receive`."""

    rid: int
    t0: float
    timeout: float
    error: str | None = None
