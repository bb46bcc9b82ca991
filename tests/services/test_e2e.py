"""End to end: POST /releases for 60 samples with 2 Celery worker processes reaches complete; the
release passes ``cadforge verify``; the manifest matches the database row for row; re-packaging
gives the same files."""

from __future__ import annotations

import hashlib
import json
import subprocess
import sys

import httpx
from sqlalchemy import text

from .conftest import API_KEY, ROOT, check_release_invariants, wait_complete

SAMPLES = 60


def _digests(root, files):
    return {f: hashlib.sha256((root / f).read_bytes()).hexdigest() for f in files}


def test_post_release_two_workers_complete_verify_manifest(stack_factory, engine, redis_url, database):
    stack = stack_factory(redis_url)
    stack.worker("w1")
    stack.worker("w2")
    stack.scheduler()
    stack.packager()
    api = stack.api()

    response = httpx.post(f"{api}/releases", headers={"X-API-Key": API_KEY}, timeout=10,
                          json={"name": "e2e", "samples": SAMPLES, "seed": 5, "quotas": [10, 20, 40, 30],
                                "splits": [80, 10, 10]})
    assert response.status_code == 201, response.text
    rid = response.json()["id"]
    assert response.headers["location"] == f"/releases/{rid}"
    wait_complete(engine, rid, stack)

    result = check_release_invariants(engine, rid, stack.storage)
    root = result["root"]
    verify = subprocess.run([sys.executable, "-m", "cadforge.cli", "verify", str(root)], cwd=ROOT,
                            capture_output=True, text=True, timeout=300)
    assert verify.returncode == 0, verify.stdout[-3000:] + verify.stderr[-3000:]

    manifest = json.loads((root / "dataset_manifest.json").read_text())
    with engine.connect() as conn:
        rows = conn.execute(text("SELECT sample_id, slot, relpath, split, level, template, category, hashes, worker, "
                                 "storage_path FROM samples WHERE release_id = :r ORDER BY slot"), {"r": rid}).mappings().all()
    assert len(rows) == len(manifest["samples"]) == SAMPLES
    for entry, row in zip(manifest["samples"], rows):
        assert (entry["sample_id"], entry["slot"], entry["relpath"], entry["split"], entry["level"], entry["template"],
                entry["category"]) == (row["sample_id"], row["slot"], row["relpath"], row["split"], row["level"],
                                       row["template"], row["category"])
        assert entry["hashes"] == {k: row["hashes"].get(k) for k in entry["hashes"]}
        assert row["storage_path"] == f"{result['release']['root']}/{row['relpath']}"
    nodes = {row["worker"].split("@")[0] for row in rows}
    assert len(nodes) == 2, nodes  # both worker processes took tasks

    detail = httpx.get(f"{api}/releases/{rid}", timeout=10).json()
    assert detail["status"] == "complete" and detail["accepted"] == SAMPLES
    assert [lvl["accepted"] for lvl in detail["levels"]] == [lvl["target"] for lvl in detail["levels"]]
    assert detail["eta_s"] == 0.0 and detail["rate"] > 0 and "dataset_manifest.json" in detail["files"]
    served = httpx.get(f"{api}/releases/{rid}/files/dataset_manifest.json", timeout=10)
    assert served.status_code == 200 and served.content == (root / "dataset_manifest.json").read_bytes()
    image = httpx.get(api + detail["recent"][0]["image"], timeout=10)
    assert image.status_code == 200 and image.headers["content-type"] == "image/png"

    # the packager re-run (as after a crash) gives the same files
    from services.common.settings import PackagerSettings
    from services.packager.service import Packager

    files = result["release"]["packaged"]["files"]
    before = _digests(root, files)
    again = Packager(PackagerSettings(database_url=database, storage=stack.storage)).package(rid, force=True)
    assert again is not None and _digests(root, files) == before
