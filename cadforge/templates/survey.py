"""Survey template families: parametric coverage, validity and feature counts over seeds.

``python -m cadforge.templates.survey [NAME ...] --seeds 20`` prints one row per family (all
families when none is named): mean parametric coverage (:mod:`cadforge.cad.coverage`), valid
builds, mean features and parameters.
"""

from __future__ import annotations

import argparse
import statistics
import sys

from cadforge.cad.coverage import parametric_coverage
from cadforge.errors import CadforgeError
from cadforge.templates import all_templates, get_template


def survey(name: str, seeds: range) -> dict[str, float]:
    """Figures of one family over ``seeds``."""
    template = get_template(name)
    ratios, features, params, valid = [], [], [], 0
    for seed in seeds:
        try:
            part = template.generate(seed)
            ratios.append(parametric_coverage(part.to_program()).ratio)
            features.append(len(part.nodes))
            params.append(len(part.params))
            valid += part.validate()
        except CadforgeError as exc:
            print(f"{name} seed {seed}: {exc}", file=sys.stderr)
    n = len(seeds)
    return {"coverage": statistics.fmean(ratios) if ratios else 0.0, "valid": valid / n,
            "features": statistics.fmean(features) if features else 0.0, "parameters": statistics.fmean(params) if params else 0.0}


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="python -m cadforge.templates.survey", description=__doc__.split("\n")[0])
    parser.add_argument("names", nargs="*")
    parser.add_argument("--seeds", type=int, default=20)
    args = parser.parse_args(argv)
    names = args.names or [t.name for t in all_templates()]
    print(f"{'family':32} {'coverage':>8} {'valid':>6} {'features':>8} {'params':>6}")
    for name in names:
        row = survey(name, range(args.seeds))
        print(f"{name:32} {row['coverage']:8.3f} {row['valid']:6.2f} {row['features']:8.2f} {row['parameters']:6.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
