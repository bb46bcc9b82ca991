"""Throughput of the evaluation toolkit: predictions per second per worker.

Compares, on the same predictions (a release's own reference programs):

* ``in_process``: the gates run directly in this process, no isolation (what the real
  harness does, ~4.3 programs/s through its five gates on its machine); reported through
  ``step_valid`` (the five gates) and through ``point_cloud`` (all seven);
* ``server_none`` / ``server_bwrap``: one evaluation server without / inside bubblewrap,
  steady state (server start-up, i.e. importing cadquery, timed separately);
* ``evaluate_bwrap``: the whole ``evaluate()`` run (start-up, metrics and fsynced rows included).

Usage: ``python bench/bench_evaluation.py [--release DIR] [--samples 20] [--split all] [--workers 1]``
(without ``--release`` a release of ``--samples`` samples, seed 1, is generated in a temporary folder).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import sys
import tempfile
import time
from pathlib import Path


def in_process(refs, point_count: int, scratch: Path) -> dict:
    from cadforge.cad.feature_tree import tree_to_part
    from cadforge.cad.program import load_program
    from cadforge.cad.validity import check_solid
    from cadforge.geometry.pointcloud import sample_surface
    from cadforge.geometry.step import read_step, write_step

    five = seven = 0.0
    for i, ref in enumerate(refs[:1] + refs):  # the first one untimed: first-use costs, as the servers' warm-up
        if i == 1:
            five = seven = 0.0
        t0 = time.perf_counter()
        compile(ref.text("program"), "p.py", "exec")
        part = tree_to_part(load_program(ref.text("program")).to_tree())
        shape = part.build()
        assert check_solid(shape)["ok"]
        reread = read_step(write_step(shape, scratch / "bench.step", product=part.name))
        assert check_solid(reread)["ok"]
        t1 = time.perf_counter()
        sample_surface(reread, point_count=point_count, seed=ref.seed)
        t2 = time.perf_counter()
        five += t1 - t0
        seven += t2 - t0
    n = len(refs)
    return {"n": n, "five_gates_per_s": n / five, "seven_gates_per_s": n / seven}


def server_rate(refs, point_count: int, isolation: str) -> dict:
    from cadforge.evaluation import SandboxConfig, SandboxServer
    from cadforge.evaluation.runner import evaluate_row

    t0 = time.perf_counter()
    with SandboxServer(SandboxConfig(isolation=isolation)) as server:
        start = time.perf_counter() - t0
        evaluate_row(refs[0], refs[0].text("program"), "program", "bench", server, point_count)  # warm, untimed
        cpu0, own0 = server.request("ping", {})["value"]["cpu_s"], time.thread_time()
        t1 = time.perf_counter()
        rows = [evaluate_row(ref, ref.text("program"), "program", "bench", server, point_count) for ref in refs]
        steady = time.perf_counter() - t1
        own = time.thread_time() - own0
        server_cpu = server.request("ping", {})["value"]["cpu_s"] - cpu0  # children reaped so far
        info = dict(server.info)
    ok = sum(all(r["gates"].values()) and r["chamfer"] == 0.0 for r in rows)
    return {"n": len(rows), "all_gates_and_zero_chamfer": ok, "start_s": round(start, 3),
            "per_s_per_worker": len(rows) / steady, "mean_s": steady / len(rows),
            "evaluator_cpu_ms_per_prediction": round(1000 * own / len(rows), 1),
            "server_cpu_ms_per_prediction_reaped": round(1000 * server_cpu / len(rows), 1), "server": info}


def evaluate_rate(release: Path, refs, split: str, workers: int, out: Path) -> dict:
    from cadforge.evaluation import SandboxConfig, evaluate

    preds = out / "pred.jsonl"
    preds.write_text("".join(json.dumps({"sample_id": r.sample_id, "prediction": r.text("program")}) + "\n"
                             for r in refs))
    result = evaluate(release, preds, out / "report.json", split=split, workers=workers,
                      config=SandboxConfig(isolation="bwrap"))
    s = result.report["summary"]
    return {"n": result.evaluated, "workers": workers, "seconds": round(result.seconds, 3),
            "per_s_per_worker": result.per_worker_rate, "steady_per_s_per_worker": result.steady_per_worker_rate,
            "steady_per_s_total": (result.steady_per_worker_rate or 0.0) * result.workers,
            "build_rate": s["gate_rates"]["build"],
            "max_chamfer": s["chamfer"]["max"]}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--release", type=Path)
    ap.add_argument("--samples", type=int, default=20)
    ap.add_argument("--split", default="all")
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--skip-bwrap", action="store_true")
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
    out["in_process"] = in_process(refs, point_count, tmp)
    out["server_none"] = server_rate(refs, point_count, "none")
    if not args.skip_bwrap and probe_sandbox()["ok"]:
        out["server_bwrap"] = server_rate(refs, point_count, "bwrap")
        out["evaluate_bwrap"] = evaluate_rate(release, refs, args.split, args.workers, tmp)
    if "server_bwrap" in out:
        out["bwrap_per_worker_over_in_process_seven"] = round(
            out["server_bwrap"]["per_s_per_worker"] / out["in_process"]["seven_gates_per_s"], 3)
    machine["loadavg_after"] = os.getloadavg()
    out["real_harness_reference_per_s"] = 4.3
    print(json.dumps(out, indent=2, default=str))
    shutil.rmtree(tmp, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
