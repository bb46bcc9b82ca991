"""Throughput of the evaluation toolkit: predictions per second per worker.

Compares, on the same predictions (a release's own reference programs):

* ``in_process``: the gates run directly in this process, no isolation (what the real
  harness does, ~4.3 programs/s through its five gates on its machine); reported through
  ``step_valid`` (the five gates) and through ``point_cloud`` (all seven);
* ``server_none`` / ``server_bwrap``: one evaluation server without / inside bubblewrap,
  steady state (server start-up, i.e. importing cadquery, timed separately);
* ``evaluate_bwrap``: the whole ``evaluate()`` run (start-up, metrics and fsynced rows included).

``interleaved_cpu`` (first) alternates, prediction by prediction, the seven gates in this process and the same
prediction through a server (so both see the same load on a shared machine), and reports the median CPU of
each, the sandbox's overhead and the ratios: the figure to compare before/after a change.
CPU time is also reported beside the wall rates (the 2-core machine is shared, so wall rates move with its
load): ``in_process`` by ``thread_time``; a server run by the evaluator's own CPU (``thread_time``) plus the
CPU of the server and of every child and grandchild it ran for the timed predictions (the server's ping,
which reaps its children first, before and after them; bubblewrap's own processes are not counted).
``--rounds R`` interleaves R in-process and sandboxed passes (a fresh server each) and reports each
round and the medians; ``--rows-out FILE`` writes the last sandboxed pass's rows (metrics, no
timings) by sample id, for checking that a change leaves every metric as it was.

Usage: ``python bench/bench_evaluation.py [--release DIR] [--samples 20] [--split all] [--workers 1]
[--rounds 1] [--rows-out FILE]`` (without ``--release`` a release of ``--samples`` samples, seed 1, is
generated in a temporary folder).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path


def _gates_in_process(ref, point_count: int, scratch: Path) -> tuple[float, float, float, float]:
    """The seven gates of ``ref``'s own program in this process: wall and CPU seconds to the fifth and the seventh."""
    from cadforge.cad.feature_tree import tree_to_part
    from cadforge.cad.program import load_program
    from cadforge.cad.validity import check_solid
    from cadforge.geometry.pointcloud import sample_surface
    from cadforge.geometry.step import read_step, write_step

    t0, c0 = time.perf_counter(), time.thread_time()
    compile(ref.text("program"), "p.py", "exec")
    part = tree_to_part(load_program(ref.text("program")).to_tree())
    shape = part.build()
    assert check_solid(shape)["ok"]
    reread = read_step(write_step(shape, scratch / "bench.step", product=part.name))
    assert check_solid(reread)["ok"]
    t1, c1 = time.perf_counter(), time.thread_time()
    sample_surface(reread, point_count=point_count, seed=ref.seed)
    t2, c2 = time.perf_counter(), time.thread_time()
    return t1 - t0, t2 - t0, c1 - c0, c2 - c0


def in_process(refs, point_count: int, scratch: Path) -> dict:
    _gates_in_process(refs[0], point_count, scratch)  # untimed: first-use costs, as the servers' warm-up
    five, seven, five_cpu, seven_cpu = (sum(t) for t in zip(*(_gates_in_process(r, point_count, scratch) for r in refs)))
    n = len(refs)
    return {"n": n, "five_gates_per_s": n / five, "seven_gates_per_s": n / seven,
            "five_gates_cpu_ms": round(1000 * five_cpu / n, 1), "seven_gates_cpu_ms": round(1000 * seven_cpu / n, 1)}


def interleaved_cpu(refs, point_count: int, scratch: Path, isolation: str) -> dict:
    """CPU per prediction, in-process and sandboxed alternately, prediction by prediction (so that both see the
    same load): the seven gates in this process, then the same prediction through the server (evaluate_row; the
    evaluator's ``thread_time`` plus the server tree's CPU from a ping before and after it)."""
    from cadforge.evaluation import SandboxConfig, SandboxServer
    from cadforge.evaluation.runner import evaluate_row

    inproc, sandboxed, evaluator = [], [], []
    with SandboxServer(SandboxConfig(isolation=isolation)) as server:
        _gates_in_process(refs[0], point_count, scratch)
        evaluate_row(refs[0], refs[0].text("program"), "program", "bench", server, point_count)  # warm, untimed
        for ref in refs:
            inproc.append(_gates_in_process(ref, point_count, scratch)[3])
            cpu0, own0 = server.request("ping", {})["value"]["cpu_s"], time.thread_time()
            evaluate_row(ref, ref.text("program"), "program", "bench", server, point_count)
            own = time.thread_time() - own0
            sandboxed.append(server.request("ping", {})["value"]["cpu_s"] - cpu0 + own)
            evaluator.append(own)
    ratios = [a / b for a, b in zip(inproc, sandboxed)]
    return {"n": len(refs), "in_process_seven_gates_cpu_ms": round(1000 * statistics.median(inproc), 1),
            "sandboxed_cpu_ms": round(1000 * statistics.median(sandboxed), 1),
            "evaluator_cpu_ms": round(1000 * statistics.median(evaluator), 1),
            "sandboxed_overhead_cpu_ms": round(1000 * statistics.median(b - a for a, b in zip(inproc, sandboxed)), 1),
            "ratio_of_totals": round(sum(inproc) / sum(sandboxed), 3), "median_ratio": round(statistics.median(ratios), 3),
            "sandboxed_per_cpu_s": round(len(refs) / sum(sandboxed), 3), "in_process_per_cpu_s": round(len(refs) / sum(inproc), 3)}


def _rows(refs, server, point_count: int) -> list:
    """The rows of ``refs``' own programs on ``server``: pipelined where the runner can (evaluate_rows)."""
    from cadforge.evaluation import runner

    if hasattr(runner, "evaluate_rows"):
        return runner.evaluate_rows([(ref, ref.text("program"), "bench") for ref in refs], "program", server, point_count)
    return [runner.evaluate_row(ref, ref.text("program"), "program", "bench", server, point_count) for ref in refs]


def server_rate(refs, point_count: int, isolation: str, rows_out: list | None = None) -> dict:
    from cadforge.evaluation import SandboxConfig, SandboxServer
    t0 = time.perf_counter()
    with SandboxServer(SandboxConfig(isolation=isolation)) as server:
        start = time.perf_counter() - t0
        _rows(refs[:1], server, point_count)  # warm, untimed
        cpu0, own0 = server.request("ping", {})["value"]["cpu_s"], time.thread_time()
        t1 = time.perf_counter()
        rows = _rows(refs, server, point_count)
        steady = time.perf_counter() - t1
        own = time.thread_time() - own0
        tree_cpu = server.request("ping", {})["value"]["cpu_s"] - cpu0  # the ping reaps every child first
        info = dict(server.info)
    ok = sum(all(r["gates"].values()) and r["chamfer"] == 0.0 for r in rows)
    if rows_out is not None:
        rows_out[:] = rows
    n = len(rows)
    cpu_ms = 1000 * (own + tree_cpu) / n
    return {"n": n, "all_gates_and_zero_chamfer": ok, "start_s": round(start, 3),
            "per_s_per_worker": n / steady, "mean_s": steady / n,
            "evaluator_cpu_ms_per_prediction": round(1000 * own / n, 1),
            "sandbox_cpu_ms_per_prediction": round(1000 * tree_cpu / n, 1),
            "cpu_ms_per_prediction": round(cpu_ms, 1), "per_cpu_s": round(1000 / cpu_ms, 3), "server": info}


def evaluate_rate(release: Path, refs, split: str, workers: int, out: Path) -> dict:
    from cadforge.evaluation import SandboxConfig, evaluate

    preds = out / "pred.jsonl"
    preds.write_text("".join(json.dumps({"sample_id": r.sample_id, "prediction": r.text("program")}) + "\n"
                             for r in refs))
    for stale in out.glob("report.json*"):  # a fresh run, not a resumed one
        stale.unlink()
    result = evaluate(release, preds, out / "report.json", split=split, workers=workers,
                      config=SandboxConfig(isolation="bwrap"))
    s = result.report["summary"]
    return {"n": result.evaluated, "workers": workers, "seconds": round(result.seconds, 3),
            "per_s_per_worker": result.per_worker_rate, "steady_per_s_per_worker": result.steady_per_worker_rate,
            "steady_per_s_total": (result.steady_per_worker_rate or 0.0) * result.workers,
            "build_rate": s["gate_rates"]["build"],
            "max_chamfer": s["chamfer"]["max"]}


def _median(rounds: list[dict], *keys: str) -> float:
    values = []
    for r in rounds:
        v = r
        for k in keys:
            v = v[k]
        values.append(v)
    return round(statistics.median(values), 3)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--release", type=Path)
    ap.add_argument("--samples", type=int, default=20)
    ap.add_argument("--split", default="all")
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--rounds", type=int, default=1, help="interleaved in-process / sandboxed passes")
    ap.add_argument("--rows-out", type=Path, help="write the last sandboxed pass's rows (no timings) here")
    ap.add_argument("--skip-bwrap", action="store_true")
    ap.add_argument("--skip-evaluate", action="store_true", help="leave out the whole evaluate() run")
    args = ap.parse_args()
    from cadforge.evaluation import load_references, probe_sandbox
    from cadforge.evaluation.references import release_point_count

    tmp = Path(tempfile.mkdtemp(prefix="bench-eval-"))
    release = args.release
    if release is None:
        from cadforge.release.embedded import generate_release
        from cadforge.release.spec import ReleaseSpec

        release = tmp / "release"
        generate_release(release, ReleaseSpec(samples=args.samples, seed=1), workers=2, progress=False)
    refs = load_references(release, args.split)
    point_count = release_point_count(release)
    machine: dict[str, object] = {"python": platform.python_version(), "cpus": os.cpu_count(),
                                  "loadavg_before": os.getloadavg()}
    out: dict[str, object] = {"machine": machine, "samples": len(refs)}
    bwrap = not args.skip_bwrap and probe_sandbox()["ok"]
    out["interleaved_cpu"] = interleaved_cpu(refs, point_count, tmp, "bwrap" if bwrap else "none")
    print(json.dumps(out["interleaved_cpu"]), file=sys.stderr, flush=True)
    rows: list = []
    rounds = []
    for _ in range(max(1, args.rounds)):
        one: dict = {"in_process": in_process(refs, point_count, tmp)}
        one["server_bwrap" if bwrap else "server_none"] = server_rate(refs, point_count, "bwrap" if bwrap else "none", rows)
        sandboxed = one["server_bwrap" if bwrap else "server_none"]
        one["wall_ratio"] = round(sandboxed["per_s_per_worker"] / one["in_process"]["seven_gates_per_s"], 3)
        one["cpu_ratio"] = round(one["in_process"]["seven_gates_cpu_ms"] / sandboxed["cpu_ms_per_prediction"], 3)
        one["loadavg"] = os.getloadavg()[0]
        rounds.append(one)
        print(json.dumps({k: one[k] for k in ("wall_ratio", "cpu_ratio", "loadavg")}), file=sys.stderr, flush=True)
    key = "server_bwrap" if bwrap else "server_none"
    out["rounds"] = rounds
    out["median"] = {"in_process_seven_gates_cpu_ms": _median(rounds, "in_process", "seven_gates_cpu_ms"),
                     "in_process_five_gates_cpu_ms": _median(rounds, "in_process", "five_gates_cpu_ms"),
                     f"{key}_cpu_ms_per_prediction": _median(rounds, key, "cpu_ms_per_prediction"),
                     f"{key}_evaluator_cpu_ms": _median(rounds, key, "evaluator_cpu_ms_per_prediction"),
                     f"{key}_sandbox_cpu_ms": _median(rounds, key, "sandbox_cpu_ms_per_prediction"),
                     f"{key}_per_cpu_s": _median(rounds, key, "per_cpu_s"),
                     f"{key}_per_s_per_worker": _median(rounds, key, "per_s_per_worker"),
                     "in_process_seven_gates_per_s": _median(rounds, "in_process", "seven_gates_per_s"),
                     "cpu_ratio": _median(rounds, "cpu_ratio"), "wall_ratio": _median(rounds, "wall_ratio")}
    if bwrap and not args.skip_evaluate:
        out["evaluate_bwrap"] = evaluate_rate(release, refs, args.split, args.workers, tmp)
    if args.rows_out:
        skip = {"wall_s", "sandbox_wall_s", "timings", "key"}
        args.rows_out.write_text(json.dumps({r["sample_id"]: {k: v for k, v in r.items() if k not in skip} for r in rows},
                                            indent=1, sort_keys=True))
    machine["loadavg_after"] = os.getloadavg()
    out["real_harness_reference_per_s"] = 4.3
    print(json.dumps(out, indent=2, default=str))
    shutil.rmtree(tmp, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
