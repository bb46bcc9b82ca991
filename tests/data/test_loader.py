"""``cadforge.data.open_release``: a map-style dataset over a release folder or its Hub-ready export.

One 10-sample release (default image size and point count) is read: item types and shapes per modality,
the split order of ``splits/*.txt``, filters, point normalisation (invertible), picklability and use from
worker processes (``multiprocessing`` with fork and spawn; torch's ``DataLoader`` when torch is installed),
the errors of bad input, and the same items from ``cadforge export --to hf`` once that exporter is present.
"""

from __future__ import annotations

import json
import multiprocessing
import pickle
from pathlib import Path

import numpy as np
import pytest

from cadforge.data import MODALITIES, collate_samples, open_release
from cadforge.geometry.view_set import VIEW_NAMES
from cadforge.release.layout import SPLITS, split_list_path
from cadforge.release.spec import ReleaseSpec


@pytest.fixture(scope="module")
def release(shared_release) -> Path:
    return shared_release(ReleaseSpec(samples=10, seed=7))  # one generation for the loader and webdataset tests


def _listed(release: Path, split: str) -> list[str]:
    return [r.rsplit("/", 1)[-1] for r in (release / split_list_path(split)).read_text().split()]


def _manifest(release: Path) -> dict[str, dict]:
    return {e["sample_id"]: e for e in json.loads((release / "dataset_manifest.json").read_text())["samples"]}


def test_items_per_modality(release):
    entries = _manifest(release)
    for split in SPLITS:
        ds = open_release(release, split, modalities=MODALITIES)
        assert ds.sample_ids == _listed(release, split) and len(ds) == len(ds.sample_ids)
        for i in range(len(ds)):
            item = ds[i]
            entry = entries[item["sample_id"]]
            folder = release / entry["relpath"]
            assert (item["split"], item["level"], item["template"]) == (split, entry["level"], entry["template"])
            assert item["program"] == (folder / "program.py").read_text()
            assert json.loads(item["feature_tree"]) == json.loads((folder / "feature_tree.json").read_text())
            assert item["caption"] and isinstance(item["construction_steps"], list) and item["llm_caption"]
            assert item["points"].shape == item["normals"].shape == (2048, 3) and item["points"].dtype == np.float32
            assert item["face_ids"].shape == (2048,) and item["face_ids"].dtype == np.int32
            assert len(item["images"]) == len(VIEW_NAMES) and {im.size for im in item["images"]} == {(512, 512)}
            assert item["step"] == (folder / "model.step").read_bytes()
            assert item["brep"]["counts"]["faces"] == item["metadata"]["counts"]["faces"]
            assert item["metadata"]["sample_id"] == item["sample_id"]
    assert ds[-1]["sample_id"] == ds.sample_ids[-1]
    with pytest.raises(IndexError):
        ds[len(ds)]


def test_val_alias_and_split_order(release):
    ds = open_release(release, "val", modalities=("code",))
    assert ds.split == "validation" and ds.sample_ids == _listed(release, "validation")
    assert set(ds[0]) == {"sample_id", "split", "level", "template", "category", "program", "training_ir",
                          "feature_tree"}


def test_level_and_template_filters(release):
    everything = open_release(release, "train", modalities=("code",))
    levels = sorted({everything[i]["level"] for i in range(len(everything))})
    one = open_release(release, "train", modalities=("code",), levels=[levels[-1]])
    assert 0 < len(one) < len(everything) or len(levels) == 1
    assert all(one[i]["level"] == levels[-1] for i in range(len(one)))
    assert len(open_release(release, "train", modalities=("code",), levels=f"L{levels[-1]}")) == len(one)
    template = everything[0]["template"]
    by_template = open_release(release, "train", modalities=("code",), templates=[template])
    assert by_template.sample_ids == [s for i, s in enumerate(everything.sample_ids)
                                      if everything[i]["template"] == template]


def test_normalized_points_are_invertible(release):
    raw = open_release(release, "train", modalities=("pointcloud",))
    norm = open_release(release, "train", modalities=("pointcloud",), normalize_points=True)
    for i in range(len(raw)):
        a, b = raw[i], norm[i]
        radii = np.linalg.norm(b["points"], axis=1)
        assert radii.max() == pytest.approx(1.0, abs=1e-5)
        bbox_centre = (b["points"].min(axis=0) + b["points"].max(axis=0)) / 2
        assert np.abs(bbox_centre).max() < 1e-5
        back = b["points"] * b["points_scale"] + b["points_center"]
        assert np.allclose(back, a["points"], atol=1e-4 * b["points_scale"])
        assert np.array_equal(b["normals"], a["normals"]) and np.array_equal(b["face_ids"], a["face_ids"])


def test_image_format_numpy_and_collate(release):
    ds = open_release(release, "train", modalities=("images", "pointcloud"), image_format="numpy",
                      normalize_points=True)
    batch = collate_samples([ds[0], ds[1], ds[2]])
    assert batch["images"].shape == (3, len(VIEW_NAMES), 512, 512) and batch["images"].dtype == np.uint8
    assert batch["points"].shape == (3, 2048, 3) and batch["level"].shape == (3,)
    assert batch["points_scale"].shape == (3,) and batch["points_center"].shape == (3, 3)
    assert batch["sample_id"] == ds.sample_ids[:3]
    assert np.array_equal(batch["images"][1, 0], np.asarray(open_release(release, "train",
                                                                           modalities=("images",))[1]["images"][0]))


def _fingerprint(args: tuple[bytes, int]) -> tuple[str, float, str]:
    ds = pickle.loads(args[0])
    item = ds[args[1]]
    return item["sample_id"], float(item["points"].sum()), item["program"]


@pytest.mark.parametrize("method", ["fork", "spawn"])
def test_picklable_and_usable_from_worker_processes(release, method):
    ds = open_release(release, "train", modalities=("code", "pointcloud"))
    clone = pickle.loads(pickle.dumps(ds))
    assert clone.sample_ids == ds.sample_ids and clone[2]["program"] == ds[2]["program"]
    expected = [(ds[i]["sample_id"], float(ds[i]["points"].sum()), ds[i]["program"]) for i in range(len(ds))]
    blob = pickle.dumps(ds)
    with multiprocessing.get_context(method).Pool(2) as pool:
        assert pool.map(_fingerprint, [(blob, i) for i in range(len(ds))]) == expected


def test_torch_dataloader(release):
    torch = pytest.importorskip("torch")
    from torch.utils.data import DataLoader

    ds = open_release(release, "train", modalities=("code", "pointcloud"))
    batches = list(DataLoader(ds, batch_size=4, num_workers=2))
    assert batches[0]["points"].shape == (4, 2048, 3) and isinstance(batches[0]["points"], torch.Tensor)
    assert [s for b in batches for s in b["sample_id"]] == ds.sample_ids
    pil = open_release(release, "train", modalities=("images",))
    first = next(iter(DataLoader(pil, batch_size=2, collate_fn=collate_samples)))
    assert len(first["images"]) == 2 and first["images"][0][0].size == (512, 512)


def test_bad_input_names_the_problem(release, tmp_path):
    with pytest.raises(FileNotFoundError, match="no such release"):
        open_release(tmp_path / "missing")
    (tmp_path / "empty").mkdir()
    with pytest.raises(ValueError, match="neither a release folder"):
        open_release(tmp_path / "empty")
    with pytest.raises(ValueError, match="unknown split 'dev2'"):
        open_release(release, "dev2")
    with pytest.raises(ValueError, match="unknown modality 'voxels'"):
        open_release(release, modalities=("code", "voxels"))
    with pytest.raises(ValueError, match="unknown level 9"):
        open_release(release, levels=[9])
    with pytest.raises(ValueError, match="no sample of split 'train' matches .*no_such_family"):
        open_release(release, templates=["no_such_family"])
    with pytest.raises(ValueError, match="image_format"):
        open_release(release, image_format="tensor")  # type: ignore[arg-type]


def _hf_export(release: Path, out: Path) -> Path:
    export = pytest.importorskip("cadforge.release.export", reason="cadforge export --to hf not present yet")
    export.export_release(release, "hf", out, max_shard_bytes=64 << 20)
    return out


def test_hf_export_gives_the_same_items(release, tmp_path):
    out = _hf_export(release, tmp_path / "hf")
    mods = ("code", "text", "pointcloud", "images", "step")
    for split in SPLITS:
        folder = open_release(release, split, modalities=mods)
        hub = open_release(out, "val" if split == "validation" else split, modalities=mods)
        assert sorted(hub.sample_ids) == sorted(folder.sample_ids)
        by_id = {s: i for i, s in enumerate(folder.sample_ids)}
        for i in range(len(hub)):
            a, b = hub[i], folder[by_id[hub.sample_ids[i]]]
            assert set(a) == set(b)
            for key in a:
                if key == "images":
                    assert [np.asarray(x).tolist() for x in a[key]] == [np.asarray(x).tolist() for x in b[key]]
                elif isinstance(a[key], np.ndarray):
                    assert np.array_equal(a[key], b[key]) and a[key].dtype == b[key].dtype
                else:
                    assert a[key] == b[key], key
    with pytest.raises(ValueError, match="'metadata' is not in a Hub-ready export"):
        open_release(out, modalities=("metadata",))
