"""Print the editability table of the template families (not a timed test).

Usage: python bench/editability_table.py [--seeds 20] [--family NAME ...]

For each family: samples, edits counted (clamped no-ops excluded), moved / no-change / broke,
the moved rate, dead parameters, and seconds.
"""

from __future__ import annotations

import argparse
import time

from cadforge.cad.editability import probe_edits
from cadforge.templates import all_templates


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--family", nargs="*")
    args = ap.parse_args()
    families = [t for t in all_templates() if not args.family or t.name in args.family]
    print(f"{'family':<20} {'L':>2} {'samples':>7} {'edits':>6} {'moved':>6} {'nochg':>6} {'broke':>6} "
          f"{'noop':>5} {'moved%':>8} {'dead':>5} {'valid':>6} {'sec':>6}")
    totals = [0, 0, 0, 0, 0, 0, 0]
    for fam in families:
        t0 = time.time()
        edits = moved = nochg = broke = noop = dead = valid = 0
        for seed in range(args.seeds):
            part = fam.generate(seed)
            if not part.validate():
                continue
            valid += 1
            rep = probe_edits(part)
            edits += len(rep.counted)
            moved += rep.count("moved")
            nochg += rep.count("no_change")
            broke += rep.count("broke")
            noop += rep.count("clamped_noop")
            dead += len(rep.dead_parameters)
        for i, v in enumerate((valid, edits, moved, nochg, broke, noop, dead)):
            totals[i] += v
        rate = 100 * moved / edits if edits else 100.0
        print(f"{fam.name:<20} {fam.level:>2} {args.seeds:>7} {edits:>6} {moved:>6} {nochg:>6} {broke:>6} "
              f"{noop:>5} {rate:>7.2f}% {dead:>5} {valid:>6} {time.time() - t0:>6.1f}")
    valid, edits, moved, nochg, broke, noop, dead = totals
    print(f"{'TOTAL':<20} {'':>2} {args.seeds * len(families):>7} {edits:>6} {moved:>6} {nochg:>6} {broke:>6} "
          f"{noop:>5} {100 * moved / max(edits, 1):>7.2f}% {dead:>5} {valid:>6}")


if __name__ == "__main__":
    main()
