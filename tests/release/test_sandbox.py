"""Tests for cadforge.release.sandbox: real forked processes, no mocks."""

from __future__ import annotations

import ctypes
import os
import pickle
import signal
import sys
import threading
import time

import pytest

from cadforge.release.sandbox import (
    OUTPUT_TAIL_BYTES,
    ForkImage,
    IsolatedRunner,
    Limits,
    Outcome,
    prepare_fork_image,
    reap_all,
    run_isolated,
)

cq = pytest.importorskip("cadquery")  # the parent is pre-imported, like a real worker

FAST = Limits(wall_seconds=10.0)


def _children(state: str | None = None) -> list[int]:
    """PIDs of this process's sandbox children (own process group), optionally by state."""
    me, found = os.getpid(), []
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/stat") as fh:
                st, ppid, pgrp = fh.read().rsplit(")", 1)[1].split()[:3]
        except OSError:
            continue
        if int(ppid) == me and int(pgrp) == int(entry) and state in (None, st):
            found.append(int(entry))
    return found


def _proc_state(pid: int) -> str | None:
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0]
    except OSError:
        return None


def _add(a, b, *, scale=1):
    return (a + b) * scale


def _raise_value_error():
    raise ValueError("bad thing happened")


def _ignore_signals():
    for sig in (signal.SIGALRM, signal.SIGTERM, signal.SIGINT, signal.SIGHUP):
        signal.signal(sig, signal.SIG_IGN)


def _spin_forever():
    _ignore_signals()
    signal.alarm(1)  # would kill a naive child; ignored here
    while True:
        pass


def _hang_in_c():
    _ignore_signals()
    ctypes.CDLL(None).sleep(30)  # blocks inside libc, no Python bytecode runs


def _box_volume(dims):
    return cq.Workplane("XY").box(*dims).val().Volume()


def test_ok_value_args_and_kwargs():
    out = run_isolated(_add, 2, 3, scale=10, limits=FAST)
    assert out.status == "ok", out
    assert out.value == 50
    assert out.error_type is None and out.signal is None
    assert 0 < out.wall_s < 5
    assert out.max_rss_mb and out.max_rss_mb > 0


def test_lambda_and_large_payload():
    out = run_isolated(lambda: b"x" * (8 << 20), limits=FAST)  # bigger than a pipe buffer
    assert out.status == "ok"
    assert len(out.value) == 8 << 20


def test_exception_is_error_with_type_message_traceback():
    out = run_isolated(_raise_value_error, limits=FAST)
    assert out.status == "error"
    assert out.error_type == "ValueError"
    assert out.message == "bad thing happened"
    assert "_raise_value_error" in out.traceback


def test_system_exit_and_unpicklable_result_are_errors():
    assert run_isolated(sys.exit, 3, limits=FAST).error_type == "SystemExit"
    out = run_isolated(threading.Lock, limits=FAST)
    assert out.status == "error" and "pickle" in out.message


def test_exit_without_result_is_crash():
    out = run_isolated(os._exit, 3, limits=FAST)
    assert out.status == "crash"
    assert "code 3" in out.message


@pytest.mark.parametrize("how", ["null_deref", "kill_self"])
def test_segfault_is_crash_and_parent_carries_on(how):
    if how == "null_deref":
        out = run_isolated(ctypes.string_at, 0, limits=FAST)
    else:
        out = run_isolated(lambda: os.kill(os.getpid(), signal.SIGSEGV), limits=FAST)
    assert out.status == "crash"
    assert out.signal == signal.SIGSEGV
    assert "SIGSEGV" in out.message
    assert run_isolated(_add, 1, 1, limits=FAST).value == 2  # parent still fine


def test_abort_is_crash():
    out = run_isolated(os.abort, limits=FAST)
    assert out.status == "crash" and out.signal == signal.SIGABRT


@pytest.mark.parametrize("target", [_spin_forever, _hang_in_c])
def test_hang_is_timeout_within_wall_plus_one(target):
    t0 = time.perf_counter()
    out = run_isolated(target, limits=Limits(wall_seconds=1.0))
    elapsed = time.perf_counter() - t0
    assert out.status == "timeout", out
    assert "wall clock" in out.message
    assert elapsed < 2.0
    assert not _children("Z")


def test_cpu_limit_is_timeout():
    out = run_isolated(_spin_forever, limits=Limits(cpu_seconds=1, wall_seconds=10))
    assert out.status == "timeout"
    assert "CPU" in out.message
    assert out.signal == signal.SIGXCPU
    assert out.wall_s < 5


@pytest.mark.parametrize("address_space_mb", [1024, 2048])
def test_huge_allocation_is_oom(address_space_mb):
    limits = Limits(address_space_mb=address_space_mb, wall_seconds=10)
    out = run_isolated(lambda: len(bytearray(10 * 1024**3)), limits=limits)
    assert out.status == "oom", out
    assert out.error_type == "MemoryError"


def test_numpy_allocation_is_oom():
    np = pytest.importorskip("numpy")
    limits = Limits(address_space_mb=2048, wall_seconds=10)
    out = run_isolated(lambda: np.ones(10 * 1024**3 // 8).sum(), limits=limits)
    assert out.status == "oom"


def _mesh(tolerance, angular):
    vertices, _ = cq.Workplane("XY").sphere(10).val().tessellate(tolerance, angular)
    return len(vertices)


def test_occt_runaway_memory_is_oom():
    with open("/proc/self/statm") as fh:
        vsz_mb = int(fh.read().split()[0]) * os.sysconf("SC_PAGE_SIZE") // 2**20
    # ~64 MB of headroom; the mesh needs ~500 MB. BRepMesh then segfaults on a failed
    # malloc instead of raising, so this exercises the near-limit crash -> "oom" rule.
    out = run_isolated(_mesh, 0.002, 0.01, limits=Limits(address_space_mb=vsz_mb + 64,
                                                         wall_seconds=20))
    assert out.status == "oom", out
    assert run_isolated(_mesh, 0.1, 0.5, limits=FAST).status == "ok"  # a coarse mesh fits


def test_result_size_is_capped():
    out = run_isolated(lambda: b"x" * (4 << 20), limits=Limits(max_result_mb=1, wall_seconds=10))
    assert out.status == "error" and out.error_type == "ResultTooLarge"


def _chatty(mb):
    chunk = "y" * (1 << 20)
    for _ in range(mb):
        print(chunk)
        os.write(2, chunk.encode())
    sys.stdout.write("END")
    return mb


@pytest.mark.parametrize("capture", [False, True])
def test_huge_output_does_not_hang(capture):
    t0 = time.perf_counter()
    out = run_isolated(_chatty, 100, limits=FAST, capture_output=capture)
    assert out.status == "ok" and out.value == 100
    assert time.perf_counter() - t0 < 8
    if capture:
        assert len(out.output) <= OUTPUT_TAIL_BYTES
        assert out.output.endswith("END")
    else:
        assert out.output == ""


def test_capture_output_short():
    out = run_isolated(lambda: print("hello from child"), limits=FAST, capture_output=True)
    assert out.status == "ok" and "hello from child" in out.output


def _spawn_grandchild():
    pid = os.fork()
    if pid == 0:
        time.sleep(30)
        os._exit(0)
    return pid


def test_grandchildren_do_not_block_and_are_killed():
    t0 = time.perf_counter()
    out = run_isolated(_spawn_grandchild, limits=FAST)
    assert out.status == "ok"
    assert time.perf_counter() - t0 < 2  # did not wait for the sleeping grandchild
    for _ in range(100):
        if _proc_state(out.value) in (None, "Z"):
            break
        time.sleep(0.02)
    assert _proc_state(out.value) in (None, "Z")


def _write_pid_and_sleep(path):
    with open(path, "w") as fh:
        fh.write(str(os.getpid()))
    time.sleep(30)


def test_keyboard_interrupt_kills_and_reaps_child(tmp_path):
    pid_file = tmp_path / "pid"

    def interrupt(signum, frame):
        raise KeyboardInterrupt

    old = signal.signal(signal.SIGALRM, interrupt)
    try:
        signal.setitimer(signal.ITIMER_REAL, 0.5)
        with pytest.raises(KeyboardInterrupt):
            run_isolated(_write_pid_and_sleep, str(pid_file), limits=FAST)
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)
    child = int(pid_file.read_text())
    with pytest.raises(ProcessLookupError):  # killed *and* reaped (a zombie would answer)
        os.kill(child, 0)


def test_cadquery_box_in_child():
    out = run_isolated(_box_volume, (10, 20, 30), limits=Limits(wall_seconds=30))
    assert out.status == "ok", out
    assert out.value == pytest.approx(6000.0)


def test_limits_applied_in_child():
    import resource

    def read_limits():
        return {name: resource.getrlimit(getattr(resource, name))
                for name in ("RLIMIT_AS", "RLIMIT_CPU", "RLIMIT_NOFILE", "RLIMIT_CORE")} | {
                    "omp": os.environ.get("OMP_NUM_THREADS"), "pgid": os.getpgid(0) == os.getpid()}

    out = run_isolated(read_limits, limits=Limits(address_space_mb=3000, cpu_seconds=7,
                                                  open_files=100, wall_seconds=10))
    assert out.value["RLIMIT_AS"] == (3000 << 20, 3000 << 20)
    assert out.value["RLIMIT_CPU"][0] == 7
    assert out.value["RLIMIT_NOFILE"][0] == 100
    assert out.value["RLIMIT_CORE"] == (0, 0)
    assert out.value["omp"] == "1" and out.value["pgid"]
    assert resource.getrlimit(resource.RLIMIT_AS)[0] != 3000 << 20  # parent untouched


def test_no_zombies_or_stray_children_left():
    # only what these calls leave counts (children that earlier tests of this xdist worker left are not
    # this test's business)
    before = set(_children())
    for _ in range(5):
        run_isolated(_add, 1, 2, limits=FAST)
    run_isolated(ctypes.string_at, 0, limits=FAST)
    run_isolated(_spin_forever, limits=Limits(wall_seconds=0.2))
    # a child that delivered its result is reaped lazily, at the next call, so under load the last ones may
    # still be exiting here (two CI replicas saw one as a zombie): reap_all waits for them, then none is left
    assert reap_all() == []
    assert set(_children("Z")) - before == set()
    assert set(_children()) - before == set()  # nothing left running in its own group either


@pytest.fixture(scope="module")
def runner():
    with IsolatedRunner(preload=["cadquery"], limits=Limits(wall_seconds=20)) as r:
        yield r


def test_runner_round_trip(runner):
    assert runner.preload_errors == {}
    out = runner.run("math:sqrt", 16.0)
    assert isinstance(out, Outcome) and out.status == "ok" and out.value == 4.0


def test_runner_cadquery_function_from_module(runner):
    out = runner.run(f"{__name__}:_box_volume", (1, 2, 3))
    assert out.status == "ok", out
    assert out.value == pytest.approx(6.0)


def test_runner_failures(runner):
    assert runner.run("ctypes:string_at", 0).status == "crash"
    bad = runner.run("no_such_module_xyz:fn", None)
    assert bad.status == "error" and bad.error_type == "ModuleNotFoundError"
    slow = runner.run("time:sleep", 30, Limits(wall_seconds=0.5))
    assert slow.status == "timeout"
    with pytest.raises((TypeError, pickle.PicklingError)):
        runner.run("math:sqrt", threading.Lock())  # unpicklable request raises up front
    assert runner.run("math:sqrt", 9.0).value == 3.0


def test_runner_from_many_threads(runner):
    results = [None] * 6

    def work(i):
        results[i] = runner.run("math:sqrt", float(i * i)).value

    threads = [threading.Thread(target=work, args=(i,)) for i in range(6)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert results == [float(i) for i in range(6)]


def test_runner_restarts_dead_server(runner):
    old_pid = runner._proc.pid
    os.kill(old_pid, signal.SIGKILL)
    runner._proc.join(5)
    out = runner.run("math:sqrt", 4.0)
    assert out.status == "ok" and out.value == 2.0
    assert runner._proc.pid != old_pid


def test_fork_after_in_process_booleans_does_not_hang():
    """A parent that ran booleans itself (a test process, a Celery worker) forks children that must not
    hang in their own booleans: OCCT's parallel boolean mode leaves a thread pool whose locks fork copies
    without its threads, so cadforge runs every boolean sequentially (kernel_support), CadQuery's own
    booleans (inside sweep, for one) included."""
    from cadforge.templates import generate

    names = ("circular_flange", "drilled_plate", "pipe_bracket")  # holes, bolt circles, a swept tube
    for name in names:
        generate(name, 1).build()

    def build_all():
        for name in names:
            generate(name, 2).build()
        return "built"

    for _ in range(3):
        outcome = run_isolated(build_all, limits=Limits(wall_seconds=30))
        assert outcome.status == "ok" and outcome.value == "built", (outcome.status, outcome.message)


def _prepared_then_forks():
    """In a child (the test process keeps its collector and pages): prepare, then fork candidates from it."""
    big = bytearray(16 << 20)  # 16 MiB of resident anonymous memory, touched page by page
    for i in range(0, len(big), 4096):
        big[i] = 1
    image = prepare_fork_image()
    outcomes = [run_isolated(_add, i, 1, limits=FAST) for i in range(3)]
    crash = run_isolated(ctypes.string_at, 0, limits=FAST)
    reap_all()
    return image, [o.value for o in outcomes], crash.status, len(big)


def _thp_collapse_available() -> bool:
    try:
        with open("/sys/kernel/mm/transparent_hugepage/enabled") as fh:
            enabled = "[never]" not in fh.read()
    except OSError:
        return False
    release = tuple(int(x) for x in os.uname().release.split(".")[:2] if x.isdigit())
    return enabled and release >= (6, 1)


def test_prepared_fork_image_keeps_children_working():
    out = run_isolated(_prepared_then_forks, limits=Limits(wall_seconds=60))
    assert out.status == "ok", out
    image, values, crash, _ = out.value
    assert isinstance(image, ForkImage)
    assert values == [1, 2, 3] and crash == "crash"  # forks, results and crash classification unchanged
    assert image.frozen_objects > 10_000  # the imported modules' objects left the collector's generations
    assert 16 <= image.anonymous_mb and 0 <= image.huge_mb <= image.anonymous_mb
    if _thp_collapse_available():
        assert image.huge_mb >= 8, image  # the 16 MiB buffer (and the heap) are huge pages now


_VTK_PROBE = """
import json, sys
import cadforge, cadquery
from OCP.IVtkOCC import IVtkOCC_Shape  # what cadquery imports: its `import vtk` got the stand-in
loaded_early = sum(m.startswith("vtkmodules.vtk") for m in sys.modules)
with open("/proc/self/maps") as fh:
    maps_deferred = sum(1 for _ in fh)
points = cadquery.Workplane().box(1, 2, 3).val().toVtkPolyData().GetNumberOfPoints()  # cadquery's own VTK use
import vtk
sphere = vtk.vtkSphereSource  # first use: the real package
print(json.dumps({"early": loaded_early, "maps": maps_deferred, "points": points, "sphere": sphere.__name__,
                  "real": sys.modules["vtk"].__name__, "stub_filled": "vtkSphereSource" in vars(vtk)}))
"""


@pytest.mark.parametrize("eager", ["0", "1"])
def test_vtk_is_imported_on_first_use_only(eager):
    """A pipeline process does not map all of VTK (every fork copies its mappings), yet `vtk` still works."""
    import json
    import subprocess

    env = {**os.environ, "CADFORGE_EAGER_VTK": eager}
    done = subprocess.run([sys.executable, "-c", _VTK_PROBE], capture_output=True, text=True, env=env, check=True)
    probe = json.loads(done.stdout.strip().splitlines()[-1])
    assert probe["points"] > 0 and probe["sphere"] == "vtkSphereSource" and probe["stub_filled"]
    if eager == "0":
        assert probe["early"] < 60, probe  # cadquery's own ~20 VTK modules, not all ~150
    else:
        assert probe["early"] > 100, probe  # CADFORGE_EAGER_VTK=1 imports VTK in full, as before
