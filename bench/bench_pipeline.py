"""Benchmark of the embedded release pipeline (prints figures; not a timed test).

Usage: python bench/bench_pipeline.py [--samples 200] [--seed 0] [--skip-release] [--isolation-runs 100]
       [--ahead-runs 40] [--ahead-work 100] [--cold 20] [--release-samples N] [--release-repeats 1] [--json [FILE]]

Prints, for the same planned candidates:
  * the warm parent a worker forks from: RSS, anonymous memory, how much of it is huge pages, the CPU
    time of a bare fork (what prepare_fork_image lowers);
  * isolation overhead per candidate: median of run_isolated(_noop) x100 after preload_pipeline()
    (fork sandbox: a direct fork per call), and a fresh interpreter for comparison;
  * isolation overhead on a candidate's critical path, as the pipeline starts candidates
    (fork_ahead.start_ahead: the child was forked during the previous candidate) and with a direct
    fork, interleaved: a child that computes --ahead-work ms, wall from start to outcome minus the
    child's own time (its fork of the next spare overlaps that work), and the parent's CPU per call;
  * whole pipeline per candidate, sequential in one worker (fork sandbox + every export),
    samples/s per worker and each stage's share of the time (the stage table);
  * the kernel floor: build + validate + STEP write/reload only, in-process, same candidates;
    the ratio whole / floor;
  * the cold-child penalty: the same candidates' pipeline time in-process (warm) vs in a fresh child,
    interleaved, with the minor page faults of each;
  * end-to-end `generate_release` throughput with 1 and 2 workers (fresh folders, each run in a fresh
    process that forks its pool the way `cadforge generate` does) and the speed-up.
``--json`` writes every figure as JSON (to FILE, or stdout without one).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from cadforge.cad.validity import check_solid
from cadforge.geometry.step import read_step, write_step
from cadforge.release.execution import execute_candidate, limits_for, preload_pipeline
from cadforge.release.fork_ahead import dismiss_spare, start_ahead
from cadforge.release.planner import Planner
from cadforge.release.sample import produce_sample
from cadforge.release.sandbox import reap_all, run_isolated, start_isolated
from cadforge.release.spec import ReleaseSpec
from cadforge.templates import get_template


def _noop():
    return 1


def _ms(seconds: float) -> float:
    return round(seconds * 1000, 2)


def parent_image() -> dict[str, Any]:
    """The forking process: memory, mappings and the CPU time of a bare fork + exit (median of 30)."""
    mem = {}
    with open("/proc/self/smaps_rollup") as fh:
        for key, kib, *_ in (line.split() for line in fh):
            if key in ("Rss:", "Anonymous:", "AnonHugePages:"):
                mem[key[:-1]] = int(kib) >> 10
    with open("/proc/self/maps") as fh:
        vmas = sum(1 for _ in fh)
    forks, exits = [], []
    for _ in range(30):
        t0 = time.thread_time()
        pid = os.fork()
        if pid == 0:
            os._exit(0)
        forks.append(time.thread_time() - t0)
        ru = os.wait4(pid, 0)[2]
        exits.append(ru.ru_utime + ru.ru_stime)
    return {"rss_mb": mem["Rss"], "anonymous_mb": mem["Anonymous"], "huge_mb": mem["AnonHugePages"], "vmas": vmas,
            "fork_cpu_ms": _ms(statistics.median(forks)), "child_exit_cpu_ms": _ms(statistics.median(exits))}


def isolation(runs: int) -> dict[str, Any]:
    walls = sorted(run_isolated(_noop).wall_s for _ in range(runs))
    reap_all()
    fresh = []
    for _ in range(3):
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-c", "import cadquery"], check=True)
        fresh.append(time.perf_counter() - t0)
    return {"runs": runs, "median_ms": _ms(statistics.median(walls)), "mean_ms": _ms(statistics.mean(walls)),
            "p95_ms": _ms(walls[int(0.95 * (len(walls) - 1))]), "fresh_interpreter_ms": _ms(statistics.median(fresh))}


def _busy(ms: float) -> tuple[float, float]:
    """Compute for ``ms`` milliseconds (a stand-in candidate); its own start and end (CLOCK_MONOTONIC)."""
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < ms / 1000:
        pass
    return t0, time.perf_counter()


def critical_path(runs: int, work_ms: float) -> dict[str, Any]:
    """Overhead a candidate's wall time carries, started ahead (the pipeline's way) and by a direct fork."""
    over: dict[str, list[float]] = {"ahead": [], "direct": []}
    cpu: dict[str, list[float]] = {"ahead": [], "direct": []}
    for i in range(runs):
        for mode in ("ahead", "direct") if i % 2 else ("direct", "ahead"):
            start = start_ahead if mode == "ahead" else start_isolated
            t0, c0 = time.perf_counter(), time.thread_time()
            outcome = start(_busy, work_ms).wait()
            t1, c1 = time.perf_counter(), time.thread_time()
            if outcome.status == "ok":
                over[mode].append((t1 - t0) - (outcome.value[1] - outcome.value[0]))
                cpu[mode].append(c1 - c0)
    reap_all()
    dismiss_spare()
    out: dict[str, Any] = {"runs": runs, "work_ms": work_ms}
    for mode, walls in over.items():
        walls.sort()
        out[mode] = {"median_ms": _ms(statistics.median(walls)), "p95_ms": _ms(walls[int(0.95 * (len(walls) - 1))]),
                     "parent_cpu_ms": _ms(statistics.median(cpu[mode]))}
    return out


def whole_pipeline(candidates, spec: ReleaseSpec, tmp: Path) -> dict[str, Any]:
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
    total_stage = sum(stage_totals.values()) or 1e-9
    stages = {stage: {"ms": _ms(secs / max(ok, 1)), "share": round(secs / total_stage, 4)}
              for stage, secs in sorted(stage_totals.items(), key=lambda kv: -kv[1])}
    return {"seconds": whole, "accepted": ok, "stages": stages, "in_child_ms": _ms(total_stage / max(ok, 1))}


def kernel_floor(candidates, tmp: Path) -> float:
    start = time.perf_counter()
    for c in candidates:
        part = get_template(c.template).generate(c.seed)
        shape = part.build()
        check_solid(shape)
        path = write_step(shape, tmp / "floor.step")
        check_solid(read_step(path))
    return time.perf_counter() - start


def _timed_sample(c, spec_json: str, staging: str) -> tuple[float, int, float]:
    """(pipeline seconds, minor faults, build seconds) of one candidate, where this runs."""
    f0 = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
    t0 = time.perf_counter()
    outcome = produce_sample(c, spec_json, staging)
    secs = time.perf_counter() - t0
    shutil.rmtree(staging, ignore_errors=True)
    build = outcome.summary.timings.get("build", 0.0) if outcome.summary else 0.0
    return secs, resource.getrusage(resource.RUSAGE_SELF).ru_minflt - f0, build


def cold_child(candidates, spec: ReleaseSpec, tmp: Path) -> dict[str, Any]:
    """The same candidates in-process (after one warm-up run each) and in a fresh child, interleaved."""
    spec_json, limits = spec.canonical_json(), limits_for(spec)
    for c in candidates:
        _timed_sample(c, spec_json, str(tmp / "cold"))
    warm, cold = [], []
    for c in candidates:
        warm.append(_timed_sample(c, spec_json, str(tmp / "cold")))
        outcome = run_isolated(_timed_sample, c, spec_json, str(tmp / "cold"), limits=limits)
        if outcome.status != "ok":
            warm.pop()
            continue
        cold.append(outcome.value)
    reap_all()
    if not warm:
        return {}
    return {"candidates": len(warm), "in_process_ms": _ms(sum(w[0] for w in warm) / len(warm)),
            "in_child_ms": _ms(sum(c[0] for c in cold) / len(cold)),
            "penalty": round(sum(c[0] for c in cold) / sum(w[0] for w in warm), 4),
            "build_penalty": round(sum(c[2] for c in cold) / max(sum(w[2] for w in warm), 1e-9), 4),
            "faults_in_process": statistics.median(w[1] for w in warm),
            "faults_in_child": statistics.median(c[1] for c in cold)}


def release_run(workers: int, samples: int, seed: int, out: Path) -> dict[str, Any]:
    """One `generate_release` in a fresh process (as `cadforge generate` runs it): seconds and rate."""
    code = ("import json, sys, time; from pathlib import Path; from cadforge.release.embedded import generate_release;"
            "from cadforge.release.execution import preload_pipeline; from cadforge.release.spec import ReleaseSpec;"
            f"preload_pipeline(); t0 = time.perf_counter(); s = generate_release(Path({str(out)!r}), "
            f"ReleaseSpec(samples={samples}, seed={seed}), workers={workers}, progress=False, package=False);"
            "print(json.dumps({'seconds': time.perf_counter() - t0, 'complete': s.complete}))")
    done = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True)
    result = json.loads(done.stdout.strip().splitlines()[-1])
    shutil.rmtree(out, ignore_errors=True)
    return {"seconds": round(result["seconds"], 2), "samples_per_s": round(samples / result["seconds"], 3),
            "complete": result["complete"]}


def releases(samples: int, seed: int, repeats: int, tmp: Path) -> dict[str, Any]:
    runs: dict[int, list[dict[str, Any]]] = {1: [], 2: []}
    for r in range(repeats):  # interleaved, so machine noise hits both alike
        for workers in (1, 2):
            runs[workers].append(release_run(workers, samples, seed, tmp / f"release_w{workers}_{r}"))
    rate = {w: statistics.median(x["samples_per_s"] for x in runs[w]) for w in runs}
    return {"samples": samples, "repeats": repeats, "workers_1": runs[1], "workers_2": runs[2],
            "samples_per_s_1": rate[1], "samples_per_s_2": rate[2], "speedup": round(rate[2] / rate[1], 3)}


def report(fig: dict[str, Any]) -> None:
    p, iso = fig["parent"], fig["isolation"]
    print(f"parent: RSS {p['rss_mb']} MB, anonymous {p['anonymous_mb']} MB ({p['huge_mb']} MB huge pages), "
          f"{p['vmas']} mappings; bare fork {p['fork_cpu_ms']} ms CPU, its exit {p['child_exit_cpu_ms']} ms CPU")
    n, w = fig["candidates"], fig["whole"]
    print(f"candidates: {n} (accepted {w['accepted']}), templates: {fig['templates']}")
    print(f"whole pipeline: {fig['whole_ms']:.1f} ms/sample = {fig['samples_per_s_per_worker']:.2f} samples/s per worker")
    print(f"kernel floor (build+validate+STEP, in-process): {fig['floor_ms']:.1f} ms/sample")
    print(f"ratio whole/floor: {fig['whole_over_floor']:.2f}")
    print("stage shares of the in-child time:")
    for stage, row in w["stages"].items():
        print(f"  {stage:<11} {row['ms']:7.1f} ms  {100 * row['share']:5.1f}%")
    print(f"  (in-child total {w['in_child_ms']:.1f} ms; rest is fork, IPC and cleanup)")
    print(f"isolation overhead, fork sandbox (run_isolated(_noop) x{iso['runs']}): median {iso['median_ms']:.1f} ms, "
          f"mean {iso['mean_ms']:.1f} ms, p95 {iso['p95_ms']:.1f} ms per candidate")
    print(f"isolation overhead, fresh interpreter: median {iso['fresh_interpreter_ms']:.0f} ms per candidate")
    if crit := fig.get("critical_path"):
        for mode in ("ahead", "direct"):
            row = crit[mode]
            print(f"isolation overhead on the critical path, {mode:6} ({crit['runs']} x {crit['work_ms']:g} ms candidates): "
                  f"median {row['median_ms']:.1f} ms, p95 {row['p95_ms']:.1f} ms; parent CPU {row['parent_cpu_ms']:.1f} ms")
    if cold := fig.get("cold_child"):
        print(f"cold child ({cold['candidates']} candidates): in-process {cold['in_process_ms']:.1f} ms, in a fresh "
              f"child {cold['in_child_ms']:.1f} ms: x{cold['penalty']:.3f} (build x{cold['build_penalty']:.3f}); "
              f"minor faults {cold['faults_in_process']:.0f} vs {cold['faults_in_child']:.0f}")
    if rel := fig.get("release"):
        for workers in (1, 2):
            for run in rel[f"workers_{workers}"]:
                print(f"generate_release workers={workers}: {run['seconds']:.1f} s, {run['samples_per_s']:.2f} samples/s "
                      f"(complete={run['complete']})")
        print(f"speed-up 2 workers / 1 worker: {rel['speedup']:.2f}x")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--samples", type=int, default=200)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--skip-release", action="store_true")
    ap.add_argument("--isolation-runs", type=int, default=100)
    ap.add_argument("--ahead-runs", type=int, default=40, help="candidates of the critical-path comparison (0: skip)")
    ap.add_argument("--ahead-work", type=float, default=100.0, help="ms each of those computes")
    ap.add_argument("--cold", type=int, default=20, help="candidates of the cold-child comparison (0: skip)")
    ap.add_argument("--release-samples", type=int, default=None, help="samples of each release run (default --samples)")
    ap.add_argument("--release-repeats", type=int, default=1)
    ap.add_argument("--json", nargs="?", const="-", default=None, metavar="FILE", help="the figures as JSON")
    args = ap.parse_args()
    spec = ReleaseSpec(samples=args.samples, seed=args.seed)
    preload_pipeline()  # as every worker does before it forks candidates
    # the forking state first, before any in-process kernel work changes the parent
    fig: dict[str, Any] = {"parent": parent_image(), "isolation": isolation(args.isolation_runs)}
    if args.ahead_runs:
        fig["critical_path"] = critical_path(args.ahead_runs, args.ahead_work)
    planner = Planner(spec)
    candidates = [planner.candidate(slot, 0) for slot in planner.slots]
    tmp = Path(tempfile.mkdtemp(prefix="cadforge-bench-"))
    try:
        n = len(candidates)
        whole = whole_pipeline(candidates, spec, tmp)
        floor = kernel_floor(candidates, tmp)
        fig |= {"candidates": n, "templates": len({c.template for c in candidates}), "whole": whole,
                "whole_ms": whole["seconds"] / n * 1000, "samples_per_s_per_worker": n / whole["seconds"],
                "floor_ms": floor / n * 1000, "whole_over_floor": whole["seconds"] / floor}
        if args.cold:
            fig["cold_child"] = cold_child(candidates[: args.cold], spec, tmp)
        if not args.skip_release:
            fig["release"] = releases(args.release_samples or args.samples, args.seed, args.release_repeats, tmp)
        report(fig)
        if args.json:
            text = json.dumps(fig, indent=2)
            if args.json == "-":
                print(text)
            else:
                Path(args.json).write_text(text + "\n")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
