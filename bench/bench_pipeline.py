"""Benchmark of the embedded release pipeline (prints figures; not a timed test).

Usage: python bench/bench_pipeline.py [--samples 200] [--seed 0] [--skip-release]

Prints, for the same planned candidates:
  * whole pipeline per candidate, sequential in one worker (fork sandbox + every export),
    samples/s per worker and each stage's share of the time;
  * the kernel floor: build + validate + STEP write/reload only, in-process, same candidates;
  * the ratio whole / floor;
  * isolation overhead per candidate: fork sandbox vs a fresh interpreter;
  * end-to-end `generate_release` throughput with 1 and 2 workers (fresh folders).
"""

from __future__ import annotations

import argparse
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from cadforge.cad.validity import check_solid
from cadforge.geometry.step import read_step, write_step
from cadforge.release.embedded import generate_release
from cadforge.release.execution import execute_candidate, preload_pipeline
from cadforge.release.planner import Planner
from cadforge.release.sandbox import run_isolated
from cadforge.release.spec import ReleaseSpec
from cadforge.templates import get_template


def _noop():
    return 1


def kernel_floor(candidates, tmp: Path) -> float:
    start = time.perf_counter()
    for c in candidates:
        part = get_template(c.template).generate(c.seed)
        shape = part.build()
        check_solid(shape)
        path = write_step(shape, tmp / "floor.step")
        check_solid(read_step(path))
    return time.perf_counter() - start


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--samples", type=int, default=200)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--skip-release", action="store_true")
    args = ap.parse_args()
    spec = ReleaseSpec(samples=args.samples, seed=args.seed)
    preload_pipeline()  # as every worker does before it forks candidates
    # isolation overhead first, in the state a worker forks from (no in-process kernel work yet)
    isolation = [run_isolated(_noop).wall_s for _ in range(100)]
    planner = Planner(spec)
    candidates = [planner.candidate(slot, 0) for slot in planner.slots]
    tmp = Path(tempfile.mkdtemp(prefix="cadforge-bench-"))
    try:
        # whole pipeline, one worker, sequential
        stage_totals: dict[str, float] = {}
        start = time.perf_counter()
        ok = 0
        for c in candidates:
            result = execute_candidate(c, spec.canonical_json(), str(tmp / "whole"))
            if result.summary is not None:
                ok += 1
                for stage, secs in result.summary.timings.items():
                    stage_totals[stage] = stage_totals.get(stage, 0.0) + secs
                shutil.rmtree(result.staging or "", ignore_errors=True)
        whole = time.perf_counter() - start
        floor = kernel_floor(candidates, tmp)
        n = len(candidates)
        print(f"candidates: {n} (accepted {ok}), templates: {len({c.template for c in candidates})}")
        print(f"whole pipeline: {whole / n * 1000:.1f} ms/sample = {n / whole:.2f} samples/s per worker")
        print(f"kernel floor (build+validate+STEP, in-process): {floor / n * 1000:.1f} ms/sample")
        print(f"ratio whole/floor: {whole / floor:.2f}")
        total_stage = sum(stage_totals.values())
        print("stage shares of the in-child time:")
        for stage, secs in sorted(stage_totals.items(), key=lambda kv: -kv[1]):
            print(f"  {stage:<11} {secs / max(ok, 1) * 1000:7.1f} ms  {100 * secs / total_stage:5.1f}%")
        print(f"  (in-child total {total_stage / max(ok, 1) * 1000:.1f} ms; rest is fork, IPC and cleanup)")
        # isolation overhead
        runs = isolation
        print(f"isolation overhead, fork sandbox: median {statistics.median(runs) * 1000:.1f} ms, "
              f"mean {statistics.mean(runs) * 1000:.1f} ms per candidate")
        fresh = []
        for _ in range(3):
            t0 = time.perf_counter()
            subprocess.run([sys.executable, "-c", "import cadquery"], check=True)
            fresh.append(time.perf_counter() - t0)
        print(f"isolation overhead, fresh interpreter: median {statistics.median(fresh) * 1000:.0f} ms per candidate")
        if not args.skip_release:
            rates = {}
            for workers in (1, 2):
                out = tmp / f"release_w{workers}"
                t0 = time.perf_counter()
                summary = generate_release(out, spec, workers=workers, progress=False, package=False)
                secs = time.perf_counter() - t0
                rates[workers] = args.samples / secs
                print(f"generate_release workers={workers}: {secs:.1f} s, {rates[workers]:.2f} samples/s "
                      f"(complete={summary.complete})")
            print(f"speed-up 2 workers / 1 worker: {rates[2] / rates[1]:.2f}x")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
