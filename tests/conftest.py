"""Shared test helpers."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
STARTER_SEEDS = range(int(os.environ.get("CADFORGE_TEST_SEEDS", "20")))
# the eight starter families (two per level) that the runtime tests sweep over many seeds; the whole
# library is swept with fewer seeds by test_template_library.py and bench/template_acceptance.py
STARTERS = ("rect_stock", "round_stock", "drilled_plate", "spacer_bushing", "circular_flange", "l_bracket",
            "pipe_bracket", "shelled_enclosure")
EDIT_SEEDS = range(int(os.environ.get("CADFORGE_EDIT_SEEDS", "6")))


@pytest.fixture
def cli():
    """Run the cadforge CLI in a child process (forked by the warm server of :mod:`tests.cli_zygote`: the
    same ``python -m cadforge.cli`` run without a fresh interpreter's ~4 s of imports); returns CompletedProcess."""
    from tests import cli_zygote

    def run(*args, cwd=None):
        return cli_zygote.run(args, cwd=cwd, timeout=300)

    return run


@pytest.fixture
def fresh_cli():
    """Run the cadforge CLI as a fresh ``python -m cadforge.cli`` subprocess; returns CompletedProcess."""
    import subprocess

    def run(*args, cwd=None):
        return subprocess.run([sys.executable, "-m", "cadforge.cli", *map(str, args)], capture_output=True,
                              text=True, cwd=cwd, timeout=300)

    return run


@pytest.fixture(scope="session")
def shared_release(tmp_path_factory):
    """``shared_release(spec)``: a packaged release of ``spec`` generated once per test run and shared by
    every module (and every xdist worker) that asks for the same spec; read-only (copy it to alter it)."""
    import hashlib

    from filelock import FileLock

    from cadforge.release.embedded import generate_release

    shared = tmp_path_factory.getbasetemp().parent  # one folder for every xdist worker of this run

    def make(spec) -> Path:
        key = hashlib.sha256(spec.canonical_json().encode()).hexdigest()[:16]
        out = shared / f"shared-release-{key}"
        with FileLock(str(out) + ".lock"):
            if not (out / "dataset_manifest.json").is_file():
                assert generate_release(out, spec, workers=1, progress=False).complete
        return out

    return make
