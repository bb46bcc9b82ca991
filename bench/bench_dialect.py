"""Issue 13's figures on a release: the FllumaOne dialect, grammar, coverage and editability.

    python bench/bench_dialect.py RELEASE [--workers 2] [--edit-samples N]

For every sample of a packaged release: its ``training_ir.txt`` checked by the strict grammar
(:mod:`cadforge.cad.ir_grammar`), its ``program.py`` run with no import line, rebuilt, and rendered
back text-identically, its IR read back into the same IR, its parametric coverage
(:mod:`cadforge.cad.coverage`), and the editability probe (each independent parameter moved by
-25/-10/+10/+25 %: dead parameters, edits that left the geometry unchanged or broke it). Prints one
table; exits 1 when a sample breaks a rule.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any


def check_sample(folder: str, probe: bool) -> dict[str, Any]:
    from cadforge.cad.coverage import parametric_coverage
    from cadforge.cad.editability import probe_edits
    from cadforge.cad.ir_grammar import check_ir
    from cadforge.cad.program import load_program
    from cadforge.cad.render import tree_to_ir
    from cadforge.cad.training_ir import ir_to_tree

    path = Path(folder)
    program = (path / "program.py").read_text()
    ir = (path / "training_ir.txt").read_text()
    out: dict[str, Any] = {"sample": path.name, "grammar": [f"{p.line}:{p.rule}" for p in check_ir(ir)],
                           "import_line": "import " in program, "coverage": parametric_coverage(program).ratio}
    part = load_program(program)
    out["program_round_trip"] = part.to_program() == program
    out["ir_matches"] = part.to_ir() == ir
    out["ir_round_trip"] = tree_to_ir(ir_to_tree(ir)) == ir
    out["valid"] = part.validate()
    if probe:
        report = probe_edits(part)
        out.update(dead=report.dead_parameters, edits=len(report.counted), moved=report.count("moved"),
                   no_change=report.count("no_change"), broke=report.count("broke"))
    return out


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("release", type=Path)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--edit-samples", type=int, default=-1, help="samples probed for editability (-1: all)")
    args = parser.parse_args(argv)
    manifest = json.loads((args.release / "dataset_manifest.json").read_text())
    folders = [str(args.release / s["relpath"]) for s in manifest["samples"]]
    limit = len(folders) if args.edit_samples < 0 else args.edit_samples
    t0 = time.perf_counter()
    with ProcessPoolExecutor(args.workers) as pool:
        rows = list(pool.map(check_sample, folders, [i < limit for i in range(len(folders))]))
    probed = [r for r in rows if "dead" in r]
    figures = {
        "samples": len(rows),
        "grammar_clean": sum(not r["grammar"] for r in rows),
        "no_import_line": sum(not r["import_line"] for r in rows),
        "valid": sum(r["valid"] for r in rows),
        "program_round_trip": sum(r["program_round_trip"] for r in rows),
        "ir_written_equals_release": sum(r["ir_matches"] for r in rows),
        "ir_round_trip": sum(r["ir_round_trip"] for r in rows),
        "coverage_mean": statistics.fmean(r["coverage"] for r in rows),
        "coverage_min": min(r["coverage"] for r in rows),
        "probed": len(probed),
        "dead_parameters": sum(len(r["dead"]) for r in probed),
        "edits": sum(r["edits"] for r in probed),
        "edits_moved": sum(r["moved"] for r in probed),
        "edits_no_change": sum(r["no_change"] for r in probed),
        "edits_broke": sum(r["broke"] for r in probed),
        "seconds": round(time.perf_counter() - t0, 1),
    }
    for key, value in figures.items():
        print(f"{key:28} {value:.4f}" if isinstance(value, float) else f"{key:28} {value}")
    bad = [r for r in rows if r["grammar"] or r["import_line"] or not r["valid"] or not r["program_round_trip"]
           or not r["ir_matches"] or not r["ir_round_trip"] or r.get("dead")]
    for r in bad[:20]:
        print("PROBLEM", json.dumps(r), file=sys.stderr)
    return 1 if bad or figures["coverage_mean"] < 0.9 else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
