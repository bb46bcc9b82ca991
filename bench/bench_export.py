"""Export a packaged release for ML and check the exports with their real consumers; prints figures.

    python bench/bench_export.py RELEASE [--out DIR] [--max-shard-size 500MB]

For the HF and WebDataset exports: wall time, peak RSS of the exporting process (``cadforge export``
run as a child, read from ``getrusage``), shard count and sizes, file count. Then:

- duckdb ``GROUP BY level`` over the HF shards against the manifest's per-level counts;
- every row's STEP sha256 against the manifest;
- ``datasets.load_dataset(OUT, "L<k>", split="validation", streaming=True)``: first row's image and points;
- ``webdataset`` iterates every sample of the tar shards;
- trimesh loads every ``model.glb`` of the release: watertight after merging vertices, volume against
  ``metadata.json``'s (STEP) volume.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def _export(release: Path, to: str, out: Path, max_shard: str) -> dict[str, float]:
    # each export in its own grandchild, so its peak RSS is its own (RUSAGE_CHILDREN keeps the max of all)
    probe = ("import resource, subprocess, sys; subprocess.run(sys.argv[1:], check=True, stdout=subprocess.DEVNULL); "
             "print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)")
    start = time.perf_counter()
    done = subprocess.run([sys.executable, "-c", probe, sys.executable, "-m", "cadforge.cli", "export", str(release),
                           str(out), "--to", to, "--max-shard-size", max_shard], check=True, capture_output=True,
                          text=True)
    seconds = time.perf_counter() - start
    peak = int(done.stdout.split()[-1])
    files = [p for p in out.rglob("*") if p.is_file()]
    shards = sorted(p for p in files if p.suffix in (".parquet", ".tar"))
    sizes = [p.stat().st_size for p in shards]
    print(f"{to}: {seconds:.1f} s, peak RSS {peak / 1024:.0f} MiB, {len(files)} files, "
          f"{len(shards)} shards, {sum(sizes) / 1e6:.1f} MB (shard min {min(sizes) / 1e6:.2f} MB, "
          f"max {max(sizes) / 1e6:.2f} MB)")
    return {"seconds": seconds, "files": len(files), "shards": len(shards)}


def _check_hf(release: Path, out: Path, manifest: dict) -> None:
    import duckdb
    import numpy as np
    from datasets import load_dataset

    by_level = dict(duckdb.sql(f"SELECT level, count(*) FROM read_parquet('{out}/data/*/*.parquet') "
                               "GROUP BY level ORDER BY level").fetchall())
    expected: dict[int, int] = {}
    for s in manifest["samples"]:
        expected[s["level"]] = expected.get(s["level"], 0) + 1
    print(f"duckdb GROUP BY level {by_level} == manifest {expected}: {by_level == expected}")
    step_hash = {s["sample_id"]: s["hashes"]["step"] for s in manifest["samples"]}
    rows = duckdb.sql(f"SELECT sample_id, step FROM read_parquet('{out}/data/*/*.parquet')").fetchall()
    traced = sum(hashlib.sha256(step).hexdigest() == step_hash[sid] for sid, step in rows)
    print(f"STEP sha256 of exported rows equal to the manifest: {traced}/{len(rows)}")
    level = max(expected, key=lambda k: expected[k])
    start = time.perf_counter()
    row = next(iter(load_dataset(str(out), f"L{level}", split="validation", streaming=True)))
    image, points = row["view_pos_x"], np.asarray(row["points"])
    print(f"streaming L{level}/validation first row in {time.perf_counter() - start:.1f} s: image {image.size}, "
          f"points {points.shape}")


def _check_wds(out: Path, manifest: dict) -> None:
    import webdataset as wds

    urls = sorted(str(p) for p in out.glob("*.tar"))
    keys = [s["__key__"] for s in wds.WebDataset(urls, shardshuffle=False)]
    print(f"webdataset iterated {len(keys)} samples, {len(set(keys))} distinct (manifest {len(manifest['samples'])})")


def _check_meshes(release: Path, manifest: dict) -> None:
    import trimesh

    worst, bad = 0.0, []
    for s in manifest["samples"]:
        folder = release / s["relpath"]
        volume = json.loads((folder / "metadata.json").read_text())["volume"]
        mesh = trimesh.load(folder / "model.glb", force="mesh")
        mesh.merge_vertices()
        error = abs(mesh.volume - volume) / volume
        worst = max(worst, error)
        if not mesh.is_watertight or error > 0.01 or mesh.units != "mm":
            bad.append(s["sample_id"])
    print(f"trimesh: {len(manifest['samples']) - len(bad)}/{len(manifest['samples'])} GLBs watertight, in mm, "
          f"volume within 1% of STEP (worst {worst * 100:.3f}%); failing: {bad[:10]}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("release", type=Path)
    parser.add_argument("--out", type=Path, default=None, help="folder for the exports (default: a temporary one)")
    parser.add_argument("--max-shard-size", default="500MB")
    args = parser.parse_args()
    manifest = json.loads((args.release / "dataset_manifest.json").read_text())
    base = args.out or Path(tempfile.mkdtemp(prefix="cadforge-export-"))
    print(f"release {args.release}: {len(manifest['samples'])} samples; exports under {base}")
    _export(args.release, "hf", base / "hf", args.max_shard_size)
    _export(args.release, "webdataset", base / "wds", args.max_shard_size)
    _check_hf(args.release, base / "hf", manifest)
    _check_wds(base / "wds", manifest)
    _check_meshes(args.release, manifest)


if __name__ == "__main__":
    main()
