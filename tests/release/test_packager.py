"""Packaging and verifying a release: files, determinism, splits, Parquet, Croissant, and what verify catches."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from collections import Counter
from pathlib import Path

import jsonschema
import pytest

from cadforge.release import layout, parquet_tables
from cadforge.release import packager as packager_mod
from cadforge.release.croissant import check_croissant_structure
from cadforge.release.layout import SPLITS
from cadforge.release.packager import assign_splits, package_release, split_counts, update_quality_report
from cadforge.release.parquet_tables import parquet_schema
from cadforge.release.planner import Planner
from cadforge.release.spec import ReleaseSpec
from cadforge.release.verify import verify_release

N = 10
PACKAGED = ("dataset_manifest.json", "quality_report.json", "scheduler_report.json", "README.md", "croissant.json",
            "splits", "parquet", "schema", "vocab")


def _schema(name: str) -> dict:
    from cadforge.cad.feature_tree import load_schema

    return load_schema(name)


@pytest.fixture(scope="module")
def fixture_release(tmp_path_factory):
    """~10 real sample folders (small images and clouds) plus their state rows; not yet packaged."""
    from cadforge.release.sample import produce_sample

    root = tmp_path_factory.mktemp("samples") / "release"
    spec = ReleaseSpec(samples=N, seed=1, image_size=64, point_count=128)
    planner = Planner(spec)
    samples, attempts = [], []
    for slot in planner.slots:
        for attempt in range(spec.max_attempts):
            c = planner.candidate(slot, attempt)
            dest = root / layout.sample_relpath(slot)
            out = produce_sample(c, spec.canonical_json(), str(dest))
            if out.summary is not None:
                break
            shutil.rmtree(dest, ignore_errors=True)
            attempts.append({"slot": slot, "attempt": attempt, "template": c.template, "seed": c.seed,
                             "outcome": out.reason, "message": out.message, "wall_s": 0.1, "worker": "w1"})
        else:
            pytest.fail(f"slot {slot}: no attempt succeeded: {out}")
        s = out.summary
        samples.append({"slot": slot, "sample_id": s.sample_id, "relpath": s.relpath, "level": c.level,
                        "template": c.template, "category": s.category, "attempt": attempt, "seed": c.seed,
                        "signature": s.signature, "hashes": s.hashes, "timings": s.timings})
        attempts.append({"slot": slot, "attempt": attempt, "template": c.template, "seed": c.seed,
                         "outcome": "accepted", "message": "", "wall_s": 0.2, "worker": "w1"})
    return {"root": root, "spec": spec, "samples": samples, "attempts": attempts, "targets": planner.targets}


def _copy(fx, dest: Path) -> Path:
    shutil.copytree(fx["root"], dest)
    return dest


def _package(fx, root: Path, spec: ReleaseSpec | None = None, **kwargs) -> dict:
    return package_release(root, spec or fx["spec"], fx["samples"], fx["attempts"], fx["targets"], **kwargs)


@pytest.fixture(scope="module")
def packaged(fixture_release, tmp_path_factory):
    root = _copy(fixture_release, tmp_path_factory.mktemp("packaged") / "release")
    summary = _package(fixture_release, root)
    return root, summary


@pytest.fixture
def broken(fixture_release, packaged, tmp_path):
    """A fresh copy of the packaged release to damage."""
    return _copy({"root": packaged[0]}, tmp_path / "release")


def _packaged_bytes(root: Path) -> dict[str, bytes]:
    out = {}
    for name in PACKAGED:
        path = root / name
        for f in sorted([path] if path.is_file() else path.rglob("*")):
            if f.is_file():
                out[str(f.relative_to(root))] = f.read_bytes()
    return out


# packaging ---------------------------------------------------------------------------------------
def test_package_then_verify_ok(packaged, fixture_release):
    root, summary = packaged
    assert summary["samples"] == N and summary["problems"] == 0
    assert sum(summary["splits"].values()) == N
    report = verify_release(root)
    assert report["ok"], report["problems"]
    assert report["samples"] == N
    assert report["checks"]["samples"] == N and report["checks"]["sample_folders"] == N
    assert report["checks"]["files_hashed"] == N * len(layout.SAMPLE_FILES)
    assert json.loads(json.dumps(report)) == report  # the CLI prints it as JSON


def test_files_validate_against_their_schemas(packaged, fixture_release):
    root, _ = packaged
    manifest = json.loads((root / "dataset_manifest.json").read_text())
    jsonschema.Draft202012Validator(_schema("dataset_manifest")).validate(manifest)
    jsonschema.Draft202012Validator(_schema("quality_report")).validate(json.loads((root / "quality_report.json").read_text()))
    jsonschema.Draft202012Validator(_schema("scheduler_report")).validate(
        json.loads((root / "scheduler_report.json").read_text()))
    meta_validator = jsonschema.Draft202012Validator(_schema("metadata"))
    for entry in manifest["samples"]:
        meta_validator.validate(json.loads((root / entry["relpath"] / "metadata.json").read_text()))
    for name in packager_mod.RELEASE_SCHEMAS:
        shipped = (root / "schema" / f"{name}.schema.json").read_text()
        jsonschema.Draft202012Validator.check_schema(json.loads(shipped))
        assert json.loads(shipped) == _schema(name)


def test_manifest_content(packaged, fixture_release):
    root, _ = packaged
    manifest = json.loads((root / "dataset_manifest.json").read_text())
    spec = fixture_release["spec"]
    assert manifest["spec"] == spec.model_dump(mode="json")
    assert set(manifest["versions"]) >= {"cadforge", "cadquery", "ocp"}
    from cadforge.templates import all_templates

    assert [(t["name"], t["category"], t["level"]) for t in manifest["template_catalog"]] == [
        (t.name, t.category, t.level) for t in all_templates()]
    assert [e["slot"] for e in manifest["samples"]] == list(range(1, N + 1))
    rows = {r["sample_id"]: r for r in fixture_release["samples"]}
    for e in manifest["samples"]:
        assert e["hashes"] == {k: rows[e["sample_id"]]["hashes"][k] for k in packager_mod.MANIFEST_HASHES}
    assert manifest["counts"]["per_level"] == {f"L{k}": v for k, v in fixture_release["targets"].items()}
    assert manifest["counts"]["per_split"] == dict(zip(SPLITS, split_counts(N, spec.splits)))


def test_quality_and_scheduler_reports(packaged):
    root, _ = packaged
    q = json.loads((root / "quality_report.json").read_text())
    assert set(q["completeness"]) == {"code", "step", "mesh", "pointcloud", "images", "brep", "text", "metadata"}
    assert all(c["complete"] == N and c["share"] == 1.0 for c in q["completeness"].values())
    assert all(d["duplicates"] == 0 and d["distinct"] == N for k, d in q["duplicates"].items() if k != "solid")
    from cadforge.cad.vocabulary import OPERATIONS, feature_labels

    cov = q["operation_coverage"]
    assert set(cov["tokens"]) == set(OPERATIONS)
    assert set(cov["never_used"]) == {t for t, v in cov["tokens"].items() if v["samples"] == 0}
    assert cov["used"] > 0 and not cov["unknown"]
    assert set(q["feature_label_coverage"]["labels"]) == set(feature_labels())
    s = json.loads((root / "scheduler_report.json").read_text())
    assert s["samples"]["accepted"] == N
    assert all(v["target"] == v["accepted"] for v in s["targets"].values())
    assert s["attempts"]["per_accepted_sample"] >= 1.0


def test_scheduler_report_failures_and_exhaustion(fixture_release, tmp_path):
    spec, rows = fixture_release["spec"], fixture_release["samples"]
    dropped = rows[-1]
    attempts = [a for a in fixture_release["attempts"] if a["slot"] != dropped["slot"]]
    attempts += [{"slot": dropped["slot"], "attempt": i, "template": dropped["template"], "seed": i,
                  "outcome": ("export_error", "step_error", "duplicate_signature", "timeout")[i % 4],
                  "message": f"failure {i}", "wall_s": 0.1, "worker": "w2"} for i in range(spec.max_attempts)]
    attempts += [{"slot": 1, "attempt": 100 + i, "template": "x", "seed": i, "outcome": "build_error",
                  "message": "boom", "wall_s": None, "worker": None} for i in range(7)]
    root = _copy(fixture_release, tmp_path / "release")
    shutil.rmtree(root / dropped["relpath"])
    package_release(root, spec, rows[:-1], attempts, fixture_release["targets"])
    s = json.loads((root / "scheduler_report.json").read_text())
    assert s["exhausted_slots"] == {"count": 1, "slots": [dropped["slot"]]}
    assert s["duplicate_signature_retries"] == 2
    assert s["failures"]["build_error"]["count"] == 7 and len(s["failures"]["build_error"]["examples"]) == 5
    assert s["failures"]["export_error"]["examples"][0]["sample_id"] == dropped["sample_id"]
    q = json.loads((root / "quality_report.json").read_text())
    assert q["failed_exports"]["count"] == 4
    assert any(w.startswith(f"L{dropped['level']}:") for w in q["warnings"])
    report = verify_release(root)
    assert not report["ok"]
    assert any("target" in p for p in report["problems"])


def test_packaging_is_deterministic(fixture_release, packaged, tmp_path):
    a = _copy(fixture_release, tmp_path / "a")
    b = _copy(fixture_release, tmp_path / "b")
    _package(fixture_release, a)
    _package(fixture_release, b, workers=1)
    first = _packaged_bytes(a)
    assert first == _packaged_bytes(b)
    assert first == _packaged_bytes(packaged[0])
    _package(fixture_release, a)  # re-running on the same folder changes nothing
    assert _packaged_bytes(a) == first
    assert not [p for p in a.rglob("*.tmp-*")]


def test_packaged_data_does_not_depend_on_run_timings(fixture_release, packaged, tmp_path):
    """A regeneration differs only in timings (metadata.json, state rows): only the scheduler report may change."""
    root = _copy(fixture_release, tmp_path / "release")
    for row in fixture_release["samples"]:
        path = root / row["relpath"] / "metadata.json"
        meta = json.loads(path.read_text())
        meta["timings"] = {k: v + 1.5 for k, v in meta["timings"].items()}
        path.write_text(json.dumps(meta, indent=2) + "\n")
    rerun = dict(fixture_release,
                 samples=[{**r, "timings": {k: v * 3 for k, v in r["timings"].items()}} for r in fixture_release["samples"]],
                 attempts=[{**a, "wall_s": 9.0, "worker": "other"} for a in fixture_release["attempts"]])
    _package(rerun, root)
    first, again = _packaged_bytes(packaged[0]), _packaged_bytes(root)
    assert [k for k in first if first[k] != again[k]] == ["scheduler_report.json"]
    assert verify_release(root)["ok"]


def test_update_quality_report_merges_and_survives_repackaging(fixture_release, tmp_path):
    root = _copy(fixture_release, tmp_path / "release")
    _package(fixture_release, root)
    before = json.loads((root / "quality_report.json").read_text())
    after = update_quality_report(root, "llm_counters", {"calls": 3, "tokens": 120})
    assert after == {**before, "llm_counters": {"calls": 3, "tokens": 120}}
    update_quality_report(root, "statistics", {"mean_faces": 12.5})
    _package(fixture_release, root)
    again = json.loads((root / "quality_report.json").read_text())
    assert again["llm_counters"] == {"calls": 3, "tokens": 120} and again["statistics"] == {"mean_faces": 12.5}
    assert {k: again[k] for k in before} == before
    with pytest.raises(ValueError):
        update_quality_report(root, "bad", float("nan"))
    assert verify_release(root)["ok"]


# splits ----------------------------------------------------------------------------------------
def test_splits_are_disjoint_sorted_and_cover_the_manifest(packaged):
    root, _ = packaged
    manifest = json.loads((root / "dataset_manifest.json").read_text())
    lists = {s: (root / layout.split_list_path(s)).read_text().splitlines() for s in SPLITS}
    assert all(lines == sorted(lines) for lines in lists.values())
    every = [p for lines in lists.values() for p in lines]
    assert sorted(every) == sorted(e["relpath"] for e in manifest["samples"])
    assert all(p.startswith("shard_0000/cf_") for p in every)
    for e in manifest["samples"]:
        assert e["relpath"] in lists[e["split"]]


def _synthetic_rows(sizes: dict[str, int]) -> list[dict]:
    rows, slot = [], 0
    for family, n in sizes.items():
        for _ in range(n):
            slot += 1
            rows.append({"slot": slot, "relpath": layout.sample_relpath(slot), "template": family})
    return rows


def test_split_assignment_counts_and_seed():
    rows = _synthetic_rows({"a": 100})
    spec = ReleaseSpec(samples=100, seed=3)
    out = assign_splits(spec, rows)
    assert [len(out[s]) for s in SPLITS] == [80, 10, 10]
    assert out == assign_splits(spec, list(reversed(rows)))
    assert out != assign_splits(ReleaseSpec(samples=100, seed=4), rows)
    assert split_counts(7, (80, 10, 10)) == [5, 1, 1]
    assert split_counts(10, (33.3, 33.3, 33.4)) == [3, 3, 4]


def test_template_disjoint_assignment():
    sizes = {"a": 40, "b": 25, "c": 12, "d": 9, "e": 6, "f": 4, "g": 3, "h": 1}
    rows = _synthetic_rows(sizes)
    for seed in range(6):
        spec = ReleaseSpec(samples=100, seed=seed, template_disjoint_splits=True)
        out = assign_splits(spec, rows)
        family_of = {r["relpath"]: r["template"] for r in rows}
        homes = {f: {s for s in SPLITS for p in out[s] if family_of[p] == f} for f in sizes}
        assert all(len(h) == 1 for h in homes.values()), homes
        assert sum(len(v) for v in out.values()) == 100
        for split, target in zip(SPLITS, split_counts(100, spec.splits)):
            assert len(out[split]) < target + max(sizes.values())  # never more than one family over
    zero = assign_splits(ReleaseSpec(samples=100, seed=1, splits=(90, 10, 0), template_disjoint_splits=True), rows)
    assert zero["test"] == []


def test_template_disjoint_release(fixture_release, tmp_path):
    spec = fixture_release["spec"].model_copy(update={"template_disjoint_splits": True})
    root = _copy(fixture_release, tmp_path / "release")
    package_release(root, spec, fixture_release["samples"], fixture_release["attempts"], fixture_release["targets"])
    report = verify_release(root)
    assert report["ok"], report["problems"]
    manifest = json.loads((root / "dataset_manifest.json").read_text())
    homes: dict[str, set] = {}
    for e in manifest["samples"]:
        homes.setdefault(e["template"], set()).add(e["split"])
    assert all(len(v) == 1 for v in homes.values()), homes
    import pyarrow.parquet as pq

    for split in SPLITS:
        templates = set(pq.read_table(root / layout.split_table_path(split), columns=["template"])
                        .column("template").to_pylist())
        assert all(homes[t] == {split} for t in templates)


# parquet ---------------------------------------------------------------------------------------
def test_parquet_columns_rows_and_row_groups(fixture_release, tmp_path, monkeypatch):
    import pyarrow.parquet as pq

    monkeypatch.setattr(parquet_tables, "ROW_GROUP_SIZE", 3)
    root = _copy(fixture_release, tmp_path / "release")
    summary = _package(fixture_release, root)
    manifest = json.loads((root / "dataset_manifest.json").read_text())
    by_id = {e["sample_id"]: e for e in manifest["samples"]}
    required = {"sample_id", "relpath", "split", "level", "template", "category", "num_features", "num_operations",
                "op_counts", "faces", "edges", "vertices", "volume", "area", "program", "feature_tree", "training_ir",
                "caption", "description", "llm_caption"}
    total = 0
    for split in SPLITS:
        pf = pq.ParquetFile(root / layout.split_table_path(split))
        assert required <= set(pf.schema_arrow.names)
        assert pf.schema_arrow.names == parquet_schema().names
        lines = (root / layout.split_list_path(split)).read_text().splitlines()
        assert pf.metadata.num_rows == len(lines)
        assert all(pf.metadata.row_group(i).num_rows <= 3 for i in range(pf.metadata.num_row_groups))
        assert pf.metadata.num_row_groups == summary["row_groups"][split] == -(-len(lines) // 3)
        for row in pf.read().to_pylist():
            total += 1
            entry = by_id[row["sample_id"]]
            assert row["split"] == split == entry["split"] and row["relpath"] in lines
            folder = root / row["relpath"]
            meta = json.loads((folder / "metadata.json").read_text())
            assert row["num_features"] == meta["num_features"]
            assert {e["op"]: e["count"] for e in row["op_counts"]} == meta["op_counts"]
            assert row["operations"] == meta["operations"]
            tree = json.loads((folder / "feature_tree.json").read_text())
            assert [p["name"] for p in row["parameters"]] == [p["name"] for p in tree["parameters"]]
            assert row["num_operations"] == sum(meta["op_counts"].values())
            assert row["faces"] == meta["counts"]["faces"] and row["volume"] == meta["volume"]
            assert row["program"] == (folder / "program.py").read_text()
            assert json.loads(row["feature_tree"]) == json.loads((folder / "feature_tree.json").read_text())
            assert row["training_ir"] == (folder / "training_ir.txt").read_text()
            texts = json.loads((folder / "text" / "descriptions.json").read_text())
            assert row["caption"] == texts["caption"] and row["description"] == texts["description"]
            assert isinstance(row["llm_caption"], str) and row["llm_caption"]
    assert total == N
    assert verify_release(root)["ok"]


def test_empty_split_is_a_readable_parquet(fixture_release, tmp_path):
    import pyarrow.parquet as pq

    spec = fixture_release["spec"].model_copy(update={"splits": (90.0, 10.0, 0.0)})
    root = _copy(fixture_release, tmp_path / "release")
    package_release(root, spec, fixture_release["samples"], fixture_release["attempts"], fixture_release["targets"])
    table = pq.read_table(root / "parquet" / "test.parquet")
    assert table.num_rows == 0 and table.schema.names == parquet_schema().names
    assert (root / "splits" / "test.txt").read_text() == ""
    assert verify_release(root)["ok"]


# croissant and the card ------------------------------------------------------------------------
def test_croissant_is_valid(packaged):
    root, _ = packaged
    doc = json.loads((root / "croissant.json").read_text())
    assert check_croissant_structure(doc) == []
    assert doc["conformsTo"] == "http://mlcommons.org/croissant/1.0"
    scalar = [f.name for f in parquet_schema() if not str(f.type).startswith(("list", "struct", "map"))]
    assert [f["name"] for f in doc["recordSet"][0]["field"]] == scalar
    try:
        import mlcroissant as mlc
    except ImportError:  # pragma: no cover - the structural check above stands in
        pytest.skip("mlcroissant is not installed")
    cli = Path(sys.executable).parent / "mlcroissant"
    if cli.exists():
        run = subprocess.run([str(cli), "validate", "--jsonld", "croissant.json"], cwd=root, capture_output=True,
                             text=True, timeout=120)
        assert run.returncode == 0, run.stderr[-2000:]
    dataset = mlc.Dataset(jsonld=str(root / "croissant.json"))  # raises on validation errors
    records = [r for split in SPLITS if doc_has(doc, split) for r in dataset.records(split)]
    assert len(records) == N
    ids = sorted(next(v for k, v in r.items() if k.endswith("/sample_id")).decode() for r in records)
    assert ids == [layout.sample_id(i) for i in range(1, N + 1)]


def doc_has(doc, record_set: str) -> bool:
    return any(rs["@id"] == record_set for rs in doc["recordSet"])


def test_dataset_card(packaged, fixture_release):
    root, _ = packaged
    card = (root / "README.md").read_text()
    assert card.startswith("---\nlicense:")
    for needle in ("## Counts", "## Layout", "## Splits", "## License", "cadforge verify", "parquet/train.parquet",
                   "model.step", "04_pos_z_top.png"):
        assert needle in card
    for lvl, n in fixture_release["targets"].items():
        assert f"| L{lvl} | {n:,} | {n:,} |" in card


# what verify catches -----------------------------------------------------------------------------
def _problems(root: Path) -> list[str]:
    report = verify_release(root)
    assert not report["ok"] and report["problem_count"] >= len(report["problems"]) > 0
    return report["problems"]


def test_verify_catches_a_changed_byte(broken):
    step = broken / "shard_0000" / "cf_0000003" / "model.step"
    data = bytearray(step.read_bytes())
    data[len(data) // 2] ^= 0x01
    step.write_bytes(bytes(data))
    assert any("cf_0000003: model.step sha256 mismatch" in p for p in _problems(broken))


def test_verify_catches_a_removed_file(broken):
    (broken / "shard_0000" / "cf_0000002" / "images" / "canonical" / "00_pos_x.png").unlink()
    assert any("cf_0000002: images/canonical/00_pos_x.png is missing" in p for p in _problems(broken))


def test_verify_catches_a_removed_sample_folder(broken, fixture_release):
    shutil.rmtree(broken / "shard_0000" / "cf_0000004")
    assert any("cf_0000004: sample folder" in p for p in _problems(broken))
    summary = _package(fixture_release, broken)  # packaging a damaged release reports it, does not crash
    assert summary["problems"] > 0
    q = json.loads((broken / "quality_report.json").read_text())
    assert all(c["complete"] == N - 1 for c in q["completeness"].values())
    assert q["incomplete_samples"]["count"] == 1
    assert q["incomplete_samples"]["examples"][0]["sample_id"] == "cf_0000004"
    assert any(w.startswith("modality code:") for w in q["warnings"])


def test_verify_catches_partial_folders_and_staging_leftovers(broken):
    partial = broken / "shard_0000" / "cf_0000099"
    partial.mkdir()
    (partial / "program.py").write_text("part = None\n")
    problems = _problems(broken)
    assert any("shard_0000/cf_0000099: folder not in the manifest" in p for p in problems)
    shutil.rmtree(partial)
    (broken / layout.STAGING_DIR / "cf_0000005.x").mkdir(parents=True)
    assert any(layout.STAGING_DIR in p for p in _problems(broken))
    shutil.rmtree(broken / layout.STAGING_DIR / "cf_0000005.x")
    (broken / "shard_0000" / "cf_0000001" / "model.step.tmp").write_text("x")
    assert any("unlisted file model.step.tmp" in p for p in _problems(broken))


def test_verify_catches_overlapping_splits(broken):
    val = (broken / "splits" / "val.txt").read_text().splitlines()
    with open(broken / "splits" / "train.txt", "a") as fh:
        fh.write(val[0] + "\n")
    problems = _problems(broken)
    assert any("splits train and validation overlap" in p for p in problems)
    assert any("parquet/train.parquet has" in p for p in problems)


def test_verify_catches_a_split_missing_a_sample(broken):
    lines = (broken / "splits" / "train.txt").read_text().splitlines()
    (broken / "splits" / "train.txt").write_text("".join(f"{p}\n" for p in lines[1:]))
    assert any("in no split" in p for p in _problems(broken))


def test_verify_catches_a_duplicate_signature(broken):
    path = broken / "dataset_manifest.json"
    manifest = json.loads(path.read_text())
    manifest["samples"][1]["hashes"]["signature"] = manifest["samples"][0]["hashes"]["signature"]
    path.write_text(json.dumps(manifest))
    assert any("duplicate construction signature" in p for p in _problems(broken))


def test_verify_catches_schema_violations(broken):
    path = broken / "shard_0000" / "cf_0000006" / "feature_tree.json"
    tree = json.loads(path.read_text())
    tree["features"][0]["op"] = "extrude"  # not an OP_ token
    path.write_text(json.dumps(tree))
    problems = _problems(broken)
    assert any("cf_0000006: feature_tree.json violates its schema" in p for p in problems)
    assert any("cf_0000006: feature_tree.json sha256 mismatch" in p for p in problems)


def test_verify_catches_a_tampered_parquet_and_level_counts(broken, fixture_release):
    (broken / "parquet" / "val.parquet").write_bytes(b"not parquet")
    manifest = json.loads((broken / "dataset_manifest.json").read_text())
    level = manifest["samples"][0]["level"]
    manifest["counts"]["targets"][f"L{level}"] += 1
    (broken / "dataset_manifest.json").write_text(json.dumps(manifest))
    problems = _problems(broken)
    assert any("parquet/val.parquet cannot be read" in p for p in problems)
    assert any(p.startswith(f"L{level}:") and "target" in p for p in problems)
    assert any("croissant.json: sha256 of parquet/val.parquet differs" in p for p in problems)


def test_verify_in_parallel_matches(packaged, monkeypatch):
    from cadforge.release import verify as verify_mod

    monkeypatch.setattr(verify_mod, "PARALLEL_MIN_SAMPLES", 1)
    serial = verify_release(packaged[0], workers=1)
    parallel = verify_release(packaged[0], workers=2)
    assert serial == parallel and parallel["ok"]


def test_verify_problem_list_is_capped(broken):
    for folder in sorted((broken / "shard_0000").iterdir()):
        for png in (folder / "images" / "canonical").glob("*.png"):
            png.write_bytes(b"x")
    report = verify_release(broken)
    assert not report["ok"] and len(report["problems"]) == 50 and report["problem_count"] > 50
    assert Counter(p.split(":")[0] for p in report["problems"]).keys() <= {layout.sample_id(i) for i in range(1, N + 1)}
    assert all(".png" in p for p in report["problems"])
