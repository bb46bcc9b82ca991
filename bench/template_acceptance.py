"""Acceptance table of the template library (a slow script, not a test).

Usage: python bench/template_acceptance.py [--seeds 200] [--edit-seeds 20] [--processes 2]
                                           [--family NAME ...] [--json PATH]

For every family, over seeds ``0 .. --seeds-1``:

* accepted %: the share of seeds whose part passes ``part.validate()`` (one valid, closed solid);
* duplicate signatures: seeds whose construction signature equals an earlier seed's of the same
  family (and, in the totals, signatures shared between families);
* mean faces of the accepted solids;

and over seeds ``0 .. --edit-seeds-1`` (accepted ones only), the editability probe
(:func:`cadforge.cad.editability.probe_edits`, -25/-10/+10/+25 %):

* moved %: edits that rebuilt into a valid solid whose geometry changed, over counted edits
  (clamped no-ops excluded);
* dead parameters: (seed, parameter) pairs none of whose edits moved the geometry.

Prints one row per family and a totals row. Exits 1 if any family is accepted under 98 %, has a
dead parameter, has a duplicate signature, or moves under 99 % of its edits (the failing
families are listed); 0 otherwise. Families run in a pool of ``--processes`` worker processes
(one family per task).
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import sys
import time
from collections import Counter

MIN_ACCEPTED_PCT = 98.0
MIN_MOVED_PCT = 99.0


def run_family(task: tuple[str, int, int]) -> dict:
    """Acceptance, signatures, faces and editability of one family (runs in a worker)."""
    name, seeds, edit_seeds = task
    from cadforge.cad.editability import probe_edits
    from cadforge.errors import CadforgeError
    from cadforge.templates import get_template

    fam = get_template(name)
    started = time.perf_counter()
    accepted = 0
    faces: list[int] = []
    signatures: dict[str, int] = {}
    duplicates: list[tuple[int, int]] = []
    failures: Counter = Counter()
    examples: list[str] = []
    valid_seeds: set[int] = set()
    for seed in range(seeds):
        try:
            part = fam.generate(seed)
            sig = part.signature()
        except Exception as exc:  # a family that cannot even record its construction
            failures["exec_error"] += 1
            if len(examples) < 3:
                examples.append(f"seed {seed}: exec_error {type(exc).__name__}: {exc}"[:300])
            continue
        if sig in signatures:
            duplicates.append((signatures[sig], seed))
        else:
            signatures[sig] = seed
        ok = part.validate()
        if ok:
            accepted += 1
            valid_seeds.add(seed)
            faces.append(len(part.build().Faces()))
        else:
            reason = part.last_validation.get("reason", "invalid_solid")
            failures[reason] += 1
            if len(examples) < 3:
                examples.append(f"seed {seed}: {reason} {part.last_validation.get('message', '')}"[:300])
    edits = moved = no_change = broke = noop = 0
    dead: list[str] = []
    probe_errors = 0
    for seed in range(edit_seeds):
        if seed not in valid_seeds and (seed < seeds or not fam.generate(seed).validate()):
            continue  # the probe is run on accepted parts only
        try:
            report = probe_edits(fam.generate(seed))
        except CadforgeError as exc:
            probe_errors += 1
            if len(examples) < 3:
                examples.append(f"seed {seed}: probe failed: {exc}"[:300])
            continue
        edits += len(report.counted)
        moved += report.count("moved")
        no_change += report.count("no_change")
        broke += report.count("broke")
        noop += report.count("clamped_noop")
        dead += [f"{seed}:{p}" for p in report.dead_parameters]
    return {"family": name, "level": fam.level, "category": fam.category, "seeds": seeds, "accepted": accepted,
            "accepted_pct": 100.0 * accepted / seeds if seeds else 100.0,
            "duplicates": len(duplicates), "duplicate_pairs": duplicates[:5],
            "signatures": sorted(signatures), "failures": dict(failures), "examples": examples,
            "mean_faces": sum(faces) / len(faces) if faces else None,
            "edits": edits, "moved": moved, "no_change": no_change, "broke": broke, "clamped_noop": noop,
            "moved_pct": 100.0 * moved / edits if edits else 100.0, "dead_parameters": dead,
            "probe_errors": probe_errors, "seconds": round(time.perf_counter() - started, 2)}


def problems_of(row: dict) -> list[str]:
    out = []
    if row["accepted_pct"] < MIN_ACCEPTED_PCT:
        out.append(f"accepted {row['accepted_pct']:.1f}% < {MIN_ACCEPTED_PCT}%")
    if row["dead_parameters"]:
        out.append(f"dead parameters {', '.join(row['dead_parameters'][:6])}")
    if row["duplicates"]:
        out.append(f"{row['duplicates']} duplicate signature(s), e.g. seeds {row['duplicate_pairs'][:3]}")
    if row["moved_pct"] < MIN_MOVED_PCT:
        out.append(f"moved {row['moved_pct']:.2f}% < {MIN_MOVED_PCT}%")
    if row["probe_errors"]:
        out.append(f"{row['probe_errors']} probe error(s)")
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, default=200, help="seeds per family for acceptance (default 200)")
    ap.add_argument("--edit-seeds", type=int, default=20, help="seeds per family for the edit probe (default 20)")
    ap.add_argument("--processes", type=int, default=2, help="worker processes (default 2)")
    ap.add_argument("--family", nargs="*", help="only these families")
    ap.add_argument("--json", help="also write every row as JSON to this path")
    args = ap.parse_args(argv)

    from cadforge.templates import all_templates

    families = [t for t in all_templates() if not args.family or t.name in args.family]
    if args.family:
        unknown = sorted(set(args.family) - {t.name for t in families})
        if unknown:
            print(f"unknown families: {', '.join(unknown)}", file=sys.stderr)
            return 2
    tasks = [(t.name, args.seeds, args.edit_seeds) for t in families]
    # the slowest (highest-level) families first, so the pool's tail is short
    order = sorted(range(len(tasks)), key=lambda i: (-families[i].level, i))
    started = time.perf_counter()
    header = (f"{'family':<24} {'L':>1} {'seeds':>5} {'acc%':>7} {'dups':>4} {'faces':>7} "
              f"{'edits':>6} {'moved%':>7} {'nochg':>5} {'broke':>5} {'dead':>4} {'sec':>6}")
    rows: dict[str, dict] = {}
    ctx = multiprocessing.get_context("fork")
    with ctx.Pool(processes=max(1, args.processes), maxtasksperchild=4) as pool:
        for row in pool.imap_unordered(run_family, [tasks[i] for i in order]):
            rows[row["family"]] = row
            print(f"  done {row['family']} ({len(rows)}/{len(tasks)}, {row['seconds']:.1f}s)", file=sys.stderr,
                  flush=True)
    print(header)
    failing: dict[str, list[str]] = {}
    totals = Counter()
    owners: dict[str, str] = {}
    cross = 0
    for fam in families:
        row = rows[fam.name]
        faces = f"{row['mean_faces']:.1f}" if row["mean_faces"] is not None else "-"
        print(f"{row['family']:<24} {row['level']:>1} {row['seeds']:>5} {row['accepted_pct']:>6.1f}% "
              f"{row['duplicates']:>4} {faces:>7} {row['edits']:>6} {row['moved_pct']:>6.2f}% "
              f"{row['no_change']:>5} {row['broke']:>5} {len(row['dead_parameters']):>4} {row['seconds']:>6.1f}")
        for key in ("seeds", "accepted", "duplicates", "edits", "moved", "no_change", "broke", "clamped_noop"):
            totals[key] += row[key]
        totals["dead"] += len(row["dead_parameters"])
        totals["faces_sum"] += (row["mean_faces"] or 0) * row["accepted"]
        for sig in row["signatures"]:
            if sig in owners and owners[sig] != fam.name:
                cross += 1
            owners.setdefault(sig, fam.name)
        problems = problems_of(row)
        if problems:
            failing[fam.name] = problems + row["examples"]
    acc = 100.0 * totals["accepted"] / totals["seeds"] if totals["seeds"] else 100.0
    moved = 100.0 * totals["moved"] / totals["edits"] if totals["edits"] else 100.0
    faces = totals["faces_sum"] / totals["accepted"] if totals["accepted"] else 0.0
    print(f"{'TOTAL':<24} {'':>1} {totals['seeds']:>5} {acc:>6.1f}% {totals['duplicates']:>4} {faces:>7.1f} "
          f"{totals['edits']:>6} {moved:>6.2f}% {totals['no_change']:>5} {totals['broke']:>5} {totals['dead']:>4} "
          f"{time.perf_counter() - started:>6.1f}")
    levels = Counter(t.level for t in families)
    print(f"{len(families)} families (" + ", ".join(f"L{lvl}: {levels[lvl]}" for lvl in sorted(levels)) + "); "
          f"{cross} signature(s) shared between families")
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump({"rows": [{k: v for k, v in rows[t.name].items() if k != "signatures"} for t in families],
                       "cross_family_duplicates": cross, "failing": failing}, fh, indent=2)
    if failing:
        print(f"\nFAIL: {len(failing)} famil{'y' if len(failing) == 1 else 'ies'} below the bar "
              f"(accepted >= {MIN_ACCEPTED_PCT}%, moved >= {MIN_MOVED_PCT}%, no dead parameters, "
              "no duplicate signatures):")
        for name, problems in failing.items():
            print(f"  {name}: " + "; ".join(problems))
        return 1
    print("\nOK: every family meets the bar")
    return 0


if __name__ == "__main__":
    sys.exit(main())
