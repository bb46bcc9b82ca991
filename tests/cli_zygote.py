"""A warm ``cadforge`` CLI for the tests: ``python -m cadforge.cli ...`` without a fresh interpreter each time.

Each ``cadforge`` subprocess of the tests spent most of its time before its first line of work: a fresh
interpreter importing cadquery/OCP (~2.5-5 s CPU on the 2-core CI machine) and, for ``generate``, the
pipeline's warm-up and fork-image preparation (~1 s). The tests start ~100 of them. Here one server
process per pytest process (``python -m tests.cli_zygote SOCKET``) imports all that once, then forks a
child per request; the child takes the caller's stdin/stdout/stderr (passed as file descriptors), cwd,
environment and umask, optionally a new session, re-arms :mod:`cadforge.crashpoint` (so
``CADFORGE_CRASH_AT`` targets the child, as it would a fresh process) and runs ``cadforge.cli`` as
``__main__``, exiting as the interpreter would (SystemExit code, traceback and 1, or a signal). The
server reaps it and sends its exit code. :func:`popen` returns a :class:`Child` with the part of
:class:`subprocess.Popen` the tests use (``pid``, ``poll``, ``wait``, ``communicate``, ``returncode``).

What differs from a fresh process, by design: the hash seed is the server's (the same for all its
children: a determinism check that compares two of them cannot see a set-order dependence, so such
checks compare against a fresh subprocess or an in-process run too), and modules are imported with
the server's environment (cadforge reads its variables when used, not at import). A real
``python -m cadforge.cli`` subprocess is still used where the start itself is under test.
"""

from __future__ import annotations

import atexit
import io
import json
import locale
import os
import selectors
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
import warnings
from collections.abc import Callable, Mapping, Sequence
from contextlib import suppress
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
PIPE, DEVNULL = subprocess.PIPE, subprocess.DEVNULL


# the server ------------------------------------------------------------------------------------
def _preload() -> None:
    import cadquery  # noqa: F401

    import cadforge.cli  # noqa: F401
    from cadforge.release.execution import preload_pipeline

    preload_pipeline()  # imports, families, one warm-up candidate, the fork image (as each generate does)


def serve(path: str) -> Callable[[], None]:
    """Serve requests on the Unix socket ``path``; returns (in a forked child only) the job to run."""
    _preload()
    listener = socket.socket(socket.AF_UNIX, socket.SOCK_SEQPACKET)
    listener.bind(path)
    listener.listen(64)
    wake_r, wake_w = os.pipe()
    os.set_blocking(wake_r, False)
    os.set_blocking(wake_w, False)
    signal.signal(signal.SIGCHLD, lambda *_: None)
    signal.set_wakeup_fd(wake_w)
    children: dict[int, socket.socket] = {}
    sel = selectors.DefaultSelector()
    sel.register(listener, selectors.EVENT_READ)
    sel.register(wake_r, selectors.EVENT_READ)
    sys.stdout.write("ready\n")
    sys.stdout.flush()
    while True:
        for key, _ in sel.select(timeout=1.0):
            if key.fileobj is listener:
                conn, _ = listener.accept()
                try:
                    data, fds, _, _ = socket.recv_fds(conn, 1 << 20, 3)
                    request = json.loads(data)
                except (OSError, ValueError):
                    conn.close()
                    continue
                sys.stdout.flush()
                sys.stderr.flush()
                pid = os.fork()
                if pid == 0:
                    signal.set_wakeup_fd(-1)
                    signal.signal(signal.SIGCHLD, signal.SIG_DFL)
                    for sock in (listener, conn, *children.values()):
                        sock.close()
                    for fd in (wake_r, wake_w):
                        os.close(fd)
                    sel.close()
                    return lambda: _child(request, fds)
                for fd in fds:
                    os.close(fd)
                children[pid] = conn
                with suppress(OSError):
                    conn.send(f"pid {pid}".encode())
        with suppress(OSError):
            os.read(wake_r, 4096)
        _reap(children)


def _reap(children: dict[int, socket.socket]) -> None:
    while children:
        try:
            pid, status = os.waitpid(-1, os.WNOHANG)
        except ChildProcessError:
            return
        if pid == 0:
            return
        conn = children.pop(pid, None)
        if conn is not None:
            with suppress(OSError):
                conn.send(f"exit {os.waitstatus_to_exitcode(status)}".encode())
            conn.close()


def _child(request: dict[str, Any], fds: list[int]) -> None:
    """In the forked child: become the requested ``python -m cadforge.cli ...`` process."""
    import runpy

    if request["new_session"]:
        os.setsid()
    os.umask(request["umask"])
    os.chdir(request["cwd"])
    os.environ.clear()
    os.environ.update(request["env"])
    for target, fd in enumerate(fds):
        os.dup2(fd, target)
    for fd in set(fds):
        if fd > 2:
            os.close(fd)
    from cadforge import crashpoint

    crashpoint.rearm()  # this process, not the server, is the one CADFORGE_CRASH_AT names
    sys.argv = [str(ROOT / "cadforge" / "cli.py"), *request["args"]]
    sys.path[0] = os.getcwd()
    warnings.filterwarnings("ignore", "'cadforge.cli' found in sys.modules", RuntimeWarning)  # imported by the server
    runpy.run_module("cadforge.cli", run_name="__main__", alter_sys=True)  # SystemExit ends the interpreter


# the client ------------------------------------------------------------------------------------
class Child:
    """A ``cadforge`` process forked by the server: the part of :class:`subprocess.Popen` the tests use."""

    def __init__(self, conn: socket.socket, args: list[str], stdout: io.BufferedReader | None,
                 stderr: io.BufferedReader | None, text: bool) -> None:
        self.conn, self.args, self.stdout, self.stderr, self.text = conn, args, stdout, stderr, text
        self.returncode: int | None = None
        self.pid = int(self._message(timeout=120).removeprefix("pid "))

    def _message(self, timeout: float | None) -> str:
        self.conn.settimeout(timeout)
        data = self.conn.recv(256)
        if not data:
            raise RuntimeError("the cadforge test server closed the connection (did it die?)")
        return data.decode()

    def poll(self) -> int | None:
        if self.returncode is None:
            with suppress(TimeoutError, BlockingIOError):
                self._exited(self._message(timeout=0))
        return self.returncode

    def wait(self, timeout: float | None = None) -> int:
        if self.returncode is None:
            try:
                self._exited(self._message(timeout=timeout))
            except TimeoutError:
                raise subprocess.TimeoutExpired(self.args, timeout) from None
        assert self.returncode is not None
        return self.returncode

    def _exited(self, message: str) -> None:
        self.returncode = int(message.removeprefix("exit "))
        self.conn.close()

    def communicate(self, timeout: float | None = None) -> tuple[Any, Any]:
        deadline = None if timeout is None else time.monotonic() + timeout
        chunks: dict[int, list[bytes]] = {}
        with selectors.DefaultSelector() as sel:
            for stream in (self.stdout, self.stderr):
                if stream is not None:
                    sel.register(stream.fileno(), selectors.EVENT_READ)
                    chunks[stream.fileno()] = []
            while sel.get_map():
                left = None if deadline is None else deadline - time.monotonic()
                if left is not None and left <= 0:
                    raise subprocess.TimeoutExpired(self.args, timeout)
                for key, _ in sel.select(left):
                    data = os.read(key.fd, 1 << 16)
                    if data:
                        chunks[key.fd].append(data)
                    else:
                        sel.unregister(key.fd)
        self.wait(None if deadline is None else max(0.0, deadline - time.monotonic()))
        out = [self._decode(b"".join(chunks[s.fileno()])) if s is not None else None for s in (self.stdout, self.stderr)]
        for s in (self.stdout, self.stderr):
            if s is not None:
                s.close()
        return out[0], out[1]

    def _decode(self, data: bytes) -> Any:
        if not self.text:
            return data
        return io.TextIOWrapper(io.BytesIO(data), encoding=locale.getpreferredencoding(False)).read()


class Server:
    """The server process (started on first use, one per pytest process, ended with it)."""

    def __init__(self) -> None:
        self.folder = tempfile.mkdtemp(prefix="cadforge-zygote-")
        self.path = os.path.join(self.folder, "socket")
        self.log = open(os.path.join(self.folder, "server.log"), "wb")  # noqa: SIM115
        self.proc = subprocess.Popen([sys.executable, "-m", "tests.cli_zygote", self.path], cwd=ROOT,
                                     stdin=DEVNULL, stdout=PIPE, stderr=self.log, preexec_fn=_die_with_parent)
        assert self.proc.stdout is not None
        ready = self.proc.stdout.readline()
        if ready != b"ready\n":
            raise RuntimeError(f"the cadforge test server did not start: {Path(self.log.name).read_text()[-3000:]}")
        atexit.register(self.stop)

    def stop(self) -> None:
        self.proc.terminate()
        with suppress(subprocess.TimeoutExpired):
            self.proc.wait(10)
        self.log.close()
        shutil.rmtree(self.folder, ignore_errors=True)

    def popen(self, args: Sequence[Any], cwd: str | os.PathLike[str] | None = None,
              env: Mapping[str, str] | None = None, stdout: int | None = None, stderr: int | None = None,
              text: bool = False, start_new_session: bool = False) -> Child:
        if self.proc.poll() is not None:
            raise RuntimeError(f"the cadforge test server died: {Path(self.log.name).read_text()[-3000:]}")
        args = [os.fspath(a) if isinstance(a, os.PathLike) else str(a) for a in args]
        ends: list[int] = []  # the child's 0, 1, 2
        mine: list[io.BufferedReader | None] = []
        to_close: list[int] = []
        null = os.open(os.devnull, os.O_RDWR)
        to_close.append(null)
        ends.append(null)
        for choice, inherit in ((stdout, 1), (stderr, 2)):
            if choice == PIPE:
                r, w = os.pipe()
                ends.append(w)
                to_close.append(w)
                mine.append(open(r, "rb", buffering=0))  # noqa: SIM115
            else:
                ends.append(null if choice == DEVNULL else inherit)
                mine.append(None)
        request = {"args": args, "cwd": os.fspath(cwd) if cwd is not None else os.getcwd(),
                   "env": dict(os.environ if env is None else env), "umask": _umask(),
                   "new_session": start_new_session}
        conn = socket.socket(socket.AF_UNIX, socket.SOCK_SEQPACKET)
        try:
            conn.connect(self.path)
            socket.send_fds(conn, [json.dumps(request).encode()], ends)
        finally:
            for fd in to_close:
                os.close(fd)
        return Child(conn, args, mine[0], mine[1], text)


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _die_with_parent() -> None:
    import ctypes

    ctypes.CDLL(None).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG: a killed pytest leaves no server


_SERVER: Server | None = None


def server() -> Server:
    global _SERVER
    if _SERVER is None or _SERVER.proc.poll() is not None:
        _SERVER = Server()
    return _SERVER


def popen(args: Sequence[Any], **kwargs: Any) -> Child:
    """Like ``subprocess.Popen([sys.executable, "-m", "cadforge.cli", *args], **kwargs)``, from the warm server."""
    return server().popen(args, **kwargs)


def run(args: Sequence[Any], cwd: str | os.PathLike[str] | None = None, env: Mapping[str, str] | None = None,
        timeout: float | None = None, text: bool = True) -> subprocess.CompletedProcess[Any]:
    """Like ``subprocess.run([sys.executable, "-m", "cadforge.cli", *args], capture_output=True, ...)``."""
    child = popen(args, cwd=cwd, env=env, stdout=PIPE, stderr=PIPE, text=text)
    try:
        out, err = child.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        with suppress(ProcessLookupError):
            os.kill(child.pid, signal.SIGKILL)
        child.communicate()
        raise
    return subprocess.CompletedProcess(["cadforge", *child.args], child.returncode, out, err)


if __name__ == "__main__":
    serve(sys.argv[1])()
