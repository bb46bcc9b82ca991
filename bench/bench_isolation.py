"""Benchmark the per-candidate cost of cadforge.release.sandbox isolation.

Compares, for a parent that has imported cadquery:

* ``run_isolated`` on a trivial function (fork + pipes + reap),
* a bare ``os.fork()`` + ``os._exit`` + ``waitpid`` (the floor),
* ``run_isolated`` with ``capture_output`` and with a parent-side ``gc.freeze()``,
* a fresh ``python -c "import cadquery"`` subprocess (what fork avoids),
* an ``IsolatedRunner.run`` round trip (multi-threaded-parent path),
* a real cadquery box build in-process versus isolated.

Usage::

    python bench/bench_isolation.py [--runs 200] [--fresh 5] [--runner-runs 50]
"""

from __future__ import annotations

import argparse
import gc
import os
import statistics
import subprocess
import sys
import time


def _noop() -> None:
    return None


def _box() -> float:
    import cadquery as cq

    solid = cq.Workplane("XY").box(10, 20, 30).edges("|Z").fillet(2).val()
    assert isinstance(solid, cq.Shape)
    return float(solid.Volume())


def _stats(label: str, samples: list[float]) -> None:
    ms = sorted(s * 1000 for s in samples)
    p95 = ms[min(len(ms) - 1, int(0.95 * len(ms)))]
    print(f"{label:<44} n={len(ms):<4} mean={statistics.mean(ms):8.2f} ms  "
          f"median={statistics.median(ms):8.2f} ms  p95={p95:8.2f} ms  min={ms[0]:8.2f} ms")


def _time(fn, n: int) -> list[float]:
    out = []
    for _ in range(n):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return out


def _bare_fork() -> None:
    pid = os.fork()
    if pid == 0:
        os._exit(0)
    os.waitpid(pid, 0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=200, help="run_isolated calls")
    parser.add_argument("--fresh", type=int, default=5, help="fresh interpreter runs")
    parser.add_argument("--runner-runs", type=int, default=50, help="IsolatedRunner calls")
    args = parser.parse_args()

    t0 = time.perf_counter()
    import cadquery  # noqa: F401 - the point: a pre-imported parent

    from cadforge.release.sandbox import IsolatedRunner, Limits, run_isolated

    print(f"python {sys.version.split()[0]}, {os.cpu_count()} CPUs, "
          f"import cadquery in parent: {time.perf_counter() - t0:.2f} s")
    with open("/proc/self/status") as fh:
        mem = {k: v.strip() for k, v in (line.split(":", 1) for line in fh) if k.startswith("Vm")}
    print(f"parent VmRSS={mem['VmRSS']} VmSize={mem['VmSize']}, gc objects={len(gc.get_objects())}")
    limits = Limits(wall_seconds=30)

    for _ in range(10):  # warm-up
        run_isolated(_noop, limits=limits)
    bad = [o for o in (run_isolated(_noop, limits=limits) for _ in range(5)) if o.status != "ok"]
    assert not bad, bad

    def frozen() -> None:
        gc.freeze()  # parent-side freeze (gc docs' pre-fork advice); unfreeze is O(1)
        try:
            run_isolated(_noop, limits=limits)
        finally:
            gc.unfreeze()

    variants = {  # interleaved round-robin, so machine noise hits all variants alike
        "bare os.fork + _exit + waitpid (floor)": _bare_fork,
        "run_isolated(noop)": lambda: run_isolated(_noop, limits=limits),
        "run_isolated(noop, capture_output=True)":
            lambda: run_isolated(_noop, limits=limits, capture_output=True),
        "run_isolated(noop) with parent gc.freeze()": frozen,
    }
    samples: dict[str, list[float]] = {k: [] for k in variants}
    for _ in range(args.runs):
        for label, fn in variants.items():
            samples[label] += _time(fn, 1)
    for label, values in samples.items():
        _stats(label, values)

    in_proc = _time(_box, 20)
    iso_box = _time(lambda: run_isolated(_box, limits=limits), 20)
    _stats("cadquery filleted box, in-process", in_proc)
    _stats("cadquery filleted box, run_isolated", iso_box)

    fresh = _time(lambda: subprocess.run([sys.executable, "-c", "import cadquery"], check=True),
                  args.fresh)
    _stats('fresh `python -c "import cadquery"`', fresh)

    t0 = time.perf_counter()
    with IsolatedRunner(preload=["cadquery"], limits=limits) as runner:
        startup = time.perf_counter() - t0
        for _ in range(5):
            runner.run("math:sqrt", 2.0)
        trips = _time(lambda: runner.run("math:sqrt", 2.0), args.runner_runs)
        child = [runner.run("math:sqrt", 2.0).wall_s for _ in range(args.runner_runs)]
    print(f"{'IsolatedRunner start (spawn + preload)':<44} {startup * 1000:8.0f} ms")
    _stats("IsolatedRunner.run('math:sqrt') round trip", trips)
    _stats("  of which child wall_s (in the server)", child)

    median_ms = statistics.median(samples["run_isolated(noop)"]) * 1000
    print(f"\nper-candidate isolation overhead (median): {median_ms:.2f} ms "
          f"(target <= 15 ms); fresh interpreter: {statistics.median(fresh) * 1000:.0f} ms")


if __name__ == "__main__":
    main()
