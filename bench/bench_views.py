"""Benchmark of the eight canonical views (prints figures; not a timed test).

Usage: python bench/bench_views.py [--parts 12] [--seed 0] [--repeats 3] [--baseline REV]

For N planned candidates of the release planner (the pipeline's template mix), re-reads each
part's STEP file and meshes it as the pipeline does, then times ``render_views`` on both routes
(``polyalgo``, the default, and the experimental ``mesh``; CPU time, ``time.process_time``, median
of the repeats per part, interleaved) and splits the mesh route into: framing (tight box), line
mesh (triangles, edges, adjacency), hidden-line removal of the eight views, drawing and PNG
encoding. With ``--baseline REV`` (a git revision, e.g. 67bbc5d) the views module of that revision
is loaded from ``git show`` and timed interleaved on the same shapes, for a before/after figure.
"""

from __future__ import annotations

import argparse
import importlib.util
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from types import ModuleType

import numpy as np
from PIL import Image, ImageDraw

from cadforge.geometry import views
from cadforge.geometry.step_cloud import reread_step
from cadforge.geometry.tessellation import triangulated_copy
from cadforge.release.planner import Planner
from cadforge.release.spec import ReleaseSpec
from cadforge.templates import get_template


def _baseline(rev: str) -> ModuleType:
    source = subprocess.run(["git", "show", f"{rev}:cadforge/geometry/views.py"], check=True,
                            capture_output=True, text=True).stdout
    spec = importlib.util.spec_from_loader("views_baseline", loader=None)
    module = importlib.util.module_from_spec(spec)
    exec(compile(source, f"{rev}:views.py", "exec"), module.__dict__)
    return module


def _parts(count: int, seed: int, tmp: Path) -> list[tuple[str, object, object]]:
    planner = Planner(ReleaseSpec(samples=count, seed=seed))
    out = []
    for c in (planner.candidate(slot, 0) for slot in list(planner.slots)[:count]):
        try:
            shape = get_template(c.template).generate(c.seed).build()
            solid = reread_step(shape, tmp / "part.step", product=c.template, fsync=False)
        except Exception:  # noqa: BLE001 - a candidate the pipeline would reject
            continue
        out.append((f"{c.template}:{c.seed}", solid, triangulated_copy(solid)))
    return out


def _split(solid: object, meshed: object) -> dict[str, float]:
    """CPU seconds of each stage of today's render_views (same steps, timed one by one)."""
    clock = time.process_time
    t0 = clock()
    work, centre, radius = views._prepare(solid, meshed)
    t1 = clock()
    mesh = views.line_mesh(work, centre, radius)
    t2 = clock()
    scale = 512 * (1 - 2 * 0.06) / (2 * radius)
    frames = [views._view_frame(d, up) for d, up in views.view_directions().values()]
    polys = views.visible_polylines_of_views(mesh, frames, scale)
    t3 = clock()
    images = []
    for lines in polys:
        image = Image.new("L", (512, 512), 255)
        draw = ImageDraw.Draw(image)
        for poly in lines:
            pix = np.column_stack([255.5 + poly[:, 0] * scale, 255.5 - poly[:, 1] * scale])
            draw.line(pix.ravel().tolist(), fill=0, width=2)
        images.append(image)
    t4 = clock()
    for image in images:
        views._png_bytes(image)
    t5 = clock()
    return {"framing": t1 - t0, "line mesh": t2 - t1, "hidden lines": t3 - t2, "drawing": t4 - t3,
            "png": t5 - t4}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--parts", type=int, default=12)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--baseline", default=None, help="git revision whose views.py to time interleaved")
    args = ap.parse_args()
    tmp = Path(tempfile.mkdtemp())
    parts = _parts(args.parts, args.seed, tmp)
    old = _baseline(args.baseline) if args.baseline else None
    ms: dict[str, list[float]] = {"polyalgo": [], "mesh": [], "baseline": []}
    stages: dict[str, list[float]] = {}
    for name, solid, meshed in parts:
        runs: dict[str, list[float]] = {key: [] for key in ms}
        for _ in range(args.repeats):  # interleaved: baseline, polyalgo, mesh, baseline, ...
            if old is not None:
                t = time.process_time()
                old.render_views(solid, tmp / "old", meshed=meshed, atomic=False)
                runs["baseline"].append(time.process_time() - t)
            for route in ("polyalgo", "mesh"):
                t = time.process_time()
                views.render_views(solid, tmp / route, meshed=meshed, atomic=False, route=route)
                runs[route].append(time.process_time() - t)
        split = _split(solid, meshed)
        for key, value in split.items():
            stages.setdefault(key, []).append(value)
        line = f"{name:40s}"
        for key, values in runs.items():
            if values:
                ms[key].append(1e3 * statistics.median(values))
                line += f"  {key} {ms[key][-1]:7.1f}"
        print(line + "  ms", flush=True)
    print(f"\n{len(parts)} parts, CPU ms per part (median over parts of the per-part median):")
    for key, values in ms.items():
        if values:
            label = f"{key} ({args.baseline})" if key == "baseline" else key
            print(f"  render_views {label:20s} {statistics.median(values):7.1f}  (mean {statistics.mean(values):.1f})")
    print("  mesh route split:")
    for key, values in stages.items():
        print(f"  - {key:18s} {1e3 * statistics.median(values):7.2f}  (mean {1e3 * statistics.mean(values):.2f})")


if __name__ == "__main__":
    sys.exit(main())
