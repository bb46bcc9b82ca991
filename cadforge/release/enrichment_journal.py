"""The journal of an enrichment run: ``.cadforge/enrich.jsonl``, one fsynced line per finished sample.

A re-run skips the samples it lists for the same model and prompt template version; a line torn by a kill is
dropped when the journal is opened.
"""

from __future__ import annotations

import contextlib
import json
import os
from pathlib import Path
from typing import Any

from cadforge.text.enrichment_record import is_current

JOURNAL_FILE = ".cadforge/enrich.jsonl"


class Journal:
    """``.cadforge/enrich.jsonl``: one fsynced line per finished sample (a torn last line is dropped)."""

    def __init__(self, path: Path):
        self.path = path
        path.parent.mkdir(parents=True, exist_ok=True)
        self.entries: dict[str, dict[str, Any]] = {}
        data = path.read_bytes() if path.exists() else b""
        if data and not data.endswith(b"\n"):  # killed while appending: drop the torn line
            data = data[:data.rfind(b"\n") + 1]
            with open(path, "r+b") as fh:
                fh.truncate(len(data))
                os.fsync(fh.fileno())
        for line in data.decode("utf-8", "replace").splitlines():
            with contextlib.suppress(ValueError, TypeError, KeyError):
                entry = json.loads(line)
                self.entries[entry["sample_id"]] = entry
        self._fh = open(path, "a", encoding="utf-8")

    def done(self, sample_id: str, model: str) -> bool:
        return is_current(self.entries.get(sample_id), model)

    def append(self, entry: dict[str, Any]) -> None:
        self._fh.write(json.dumps(entry, ensure_ascii=False, sort_keys=True) + "\n")
        self._fh.flush()
        os.fsync(self._fh.fileno())
        self.entries[entry["sample_id"]] = entry

    def close(self) -> None:
        self._fh.close()
