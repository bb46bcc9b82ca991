"""Hostile and malformed inputs to ``cadforge evaluate``, on the evaluator's side of the sandbox.

* a predictions file that is empty, UTF-16, binary or without one parsable row exits 2 through
  the real CLI and writes nothing; bad rows are named with their line numbers, a summary line
  counts them;
* the evaluator's own work on one row is bounded: a 1 MB row of rare characters (difflib's
  worst case), a 100 MB row (read, never held), a 200,000-deep nesting in every format;
* a lone surrogate in a sandbox reply, a message or a row ends neither the row nor the run;
* the report is written with a mode that follows the umask.
"""

from __future__ import annotations

import json
import math
import os
import stat
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip("cadquery")

from cadforge.evaluation import SandboxConfig, SandboxServer, build_report, evaluate, probe_sandbox  # noqa: E402
from cadforge.evaluation.program_metrics import SIMILARITY_MAX_CHARS, bounded_similarity, code_similarity  # noqa: E402
from cadforge.evaluation.references import BAD_ROWS_SHOWN, MAX_LINE_BYTES, load_references, read_predictions  # noqa: E402
from cadforge.evaluation.report import write_json  # noqa: E402
from cadforge.evaluation.runner import _Appender, evaluate_row, interpret_reply  # noqa: E402

from .test_evaluation_sandbox import BASE, make_release  # noqa: E402

ISOLATION = "bwrap" if probe_sandbox(SandboxConfig())["ok"] else "none"
SANDBOX_FLAGS = [] if ISOLATION == "bwrap" else ["--unsafe-no-sandbox"]
IDS = ["cf_0000001", "cf_0000002"]
DEEP = 200_000
SURROGATE = "\udc80"


@pytest.fixture(scope="module")
def release(tmp_path_factory) -> Path:
    """Two samples whose reference is the BASE box."""
    return make_release(tmp_path_factory.mktemp("inputs") / "release", IDS)


@pytest.fixture(scope="module")
def ref(release):
    return load_references(release, "test")[0]


def _row(sid, prediction) -> str:
    return json.dumps({"sample_id": sid, "prediction": prediction}) + "\n"


def _evaluate_cli(cli, release: Path, preds: Path, out: Path, *extra):
    return cli("evaluate", "--release", release, "--predictions", preds, "--out", out, "--timeout", 30,
               *SANDBOX_FLAGS, *extra)


# --- the predictions file ----------------------------------------------------------------------

BAD_FILES = {
    "empty": (b"", "empty"),
    "blank_lines_only": (b"\n  \n\n", "no prediction rows"),
    "utf16_bom": (_row(IDS[0], BASE).encode("utf-16"), "UTF-16"),
    "utf16_no_bom": (_row(IDS[0], BASE).encode("utf-16-le"), "NUL byte"),
    "binary": (bytes(range(256)) * 40, "NUL byte"),
    "binary_without_nul": (bytes(range(128, 256)) * 40 + b"\n" + bytes(range(200, 256)) * 3, "not valid UTF-8"),
    "no_parsable_row": (b"not json\n[1, 2]\n" + json.dumps({"sample_id": 5, "prediction": "x"}).encode() + b"\n",
                        "no parsable prediction row"),
}


@pytest.mark.parametrize("kind", sorted(BAD_FILES))
def test_bad_prediction_file_exits_2_and_writes_nothing(kind, release, tmp_path, cli):
    data, problem = BAD_FILES[kind]
    preds = tmp_path / f"{kind}.jsonl"
    preds.write_bytes(data)
    out = tmp_path / "out" / "report.json"
    proc = _evaluate_cli(cli, release, preds, out)
    assert proc.returncode == 2, proc.stderr
    assert str(preds) in proc.stderr and problem in proc.stderr, proc.stderr
    assert "Traceback" not in proc.stderr
    assert not (tmp_path / "out").exists()  # no report, no rows file, no attempts file


def test_bad_rows_are_named_with_line_numbers_and_counted(release, tmp_path, cli):
    lines = [_row(IDS[0], "part = (\n")]  # parses as a row; fails the syntax gate
    lines += ["{broken json\n"] * 22
    lines += [json.dumps({"sample_id": 12, "prediction": "x"}) + "\n",
              json.dumps({"sample_id": IDS[1], "prediction": ["not", "text"]}) + "\n",
              "\n", _row(IDS[0], "part = 2\n")]  # a blank line (not counted) and a duplicate
    preds = tmp_path / "pred.jsonl"
    preds.write_text("".join(lines))
    out = tmp_path / "report.json"
    proc = _evaluate_cli(cli, release, preds, out)
    assert proc.returncode == 0, proc.stderr
    err = proc.stderr
    assert f"{preds}:2: not JSON" in err and f"{preds}:{1 + BAD_ROWS_SHOWN}: not JSON" in err
    assert f"{preds}:{2 + BAD_ROWS_SHOWN}:" not in err  # the listing is capped ...
    assert "... and 4 more bad rows" in err  # ... and says how many it left out (24 bad in all)
    assert ("predictions: 2 rows parsed, 24 failed to parse, 1 duplicates, 0 with an unknown sample id; "
            "1 of 2 reference samples have no prediction") in err
    report = json.loads(out.read_text())
    stats = report["predictions"]
    assert (stats["rows"], stats["parsed"], stats["bad_rows"], stats["duplicates"], stats["missing"]) == (26, 2, 24, 1, 1)
    reasons = {b["line"]: b["reason"] for b in stats["bad_lines"]}
    assert len(reasons) == BAD_ROWS_SHOWN and min(reasons) == 2
    typed = read_predictions(preds, "program").bad
    assert [b.reason for b in typed[-2:]] == ["sample_id is int '12', not a non-empty string",
                                              "prediction is list, not a string"]
    assert [b.line for b in typed[-2:]] == [24, 25]
    rows = {r["sample_id"]: r for r in report["rows"]}
    assert rows[IDS[0]]["failure_class"] == "syntax" and rows[IDS[1]]["failure_class"] == "missing"
    # the report's mode follows the umask (it was 0600 when written with mkstemp)
    assert stat.S_IMODE(out.stat().st_mode) == 0o666 & ~_umask()


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def test_deep_nesting_and_over_long_rows_are_bad_rows(tmp_path):
    path = tmp_path / "pred.jsonl"
    with open(path, "wb") as fh:
        fh.write(_row(IDS[0], BASE).encode())
        fh.write(b"[" * DEEP + b"\n")
        fh.write(b'{"sample_id": "cf_0000002", "prediction": ' + b'{"a": ' * DEEP + b"1" + b"}" * DEEP + b"}\n")
        fh.write(b'{"sample_id": "cf_0000002", "prediction": "' + b"x" * (MAX_LINE_BYTES + 10) + b'"}\n')
        fh.write(b"\xef\xbb\xbf" + _row(IDS[1], BASE).encode())  # a BOM inside the file: not a row
    for fmt in ("program", "tree"):
        preds = read_predictions(path, fmt)
        assert list(preds.texts) == [IDS[0]]
        assert [(b.line, b.reason) for b in preds.bad[:3]] == [
            (2, "not JSON (nested too deeply)"), (3, "not JSON (nested too deeply)"), (4, "row longer than 16 MiB")]
    first_bom = tmp_path / "bom.jsonl"
    first_bom.write_bytes(b"\xef\xbb\xbf" + _row(IDS[1], BASE).encode())  # a leading UTF-8 BOM is accepted
    assert list(read_predictions(first_bom, "program").texts) == [IDS[1]]


# --- bounded work outside the sandbox ------------------------------------------------------------

def test_similarity_is_exact_when_small_and_bounded_when_hostile():
    import difflib

    a, b = BASE.replace("10.0", "12.0"), BASE
    assert code_similarity(a, b) == difflib.SequenceMatcher(None, a, b).ratio()
    assert bounded_similarity(a, b).note is None
    big = bounded_similarity("x" * (SIMILARITY_MAX_CHARS + 1), b)
    assert big.note == "clipped" and 0.0 <= big.value < 2 * len(b) / (SIMILARITY_MAX_CHARS + len(b))
    t0 = time.process_time()  # CPU time: the evaluator's own work, whatever else shares the machine
    hostile = bounded_similarity((BASE[::-1] * 40)[:SIMILARITY_MAX_CHARS], BASE * 40)
    assert time.process_time() - t0 < 10
    assert hostile.note == "skipped" and hostile.value is None



def test_similarity_budget_is_counted_as_difflib_hands_out_positions(monkeypatch):
    """The budget is charged per ``find_longest_match`` call from prefix sums (and an equal text in one call):
    at every budget the outcome equals counting each ``b2j`` lookup as difflib makes it."""
    import difflib
    import random

    from cadforge.evaluation import program_metrics

    def counted(a: str, b: str, limit: int) -> float | None:
        matcher = difflib.SequenceMatcher(None, a, b)
        index, left = matcher.b2j, [limit]

        class Counting(dict):
            def get(self, key, default=None):
                found = dict.get(self, key, default)
                left[0] -= 1 + len(found or ())
                if left[0] < 0:
                    raise OverflowError
                return found

        matcher.b2j = Counting(index)
        try:
            return 2.0 * sum(m.size for m in matcher.get_matching_blocks()) / (len(a) + len(b))
        except OverflowError:
            return None

    rng = random.Random(5)
    texts = [BASE, BASE.replace("10.0", "12.5"), BASE[::-1], BASE * 3, "", "ab" * 150]
    texts += ["".join(rng.choice("ab c\n()") for _ in range(rng.randint(1, 700))) for _ in range(12)]
    pairs = [(a, b) for a in texts for b in texts if a or b]
    assert bounded_similarity(BASE, BASE) == program_metrics.Similarity(1.0)
    for limit in (5_000_000, 20_000, 3_000, 400):
        monkeypatch.setattr(program_metrics, "SIMILARITY_WORK", limit)
        for a, b in pairs:
            assert bounded_similarity(a, b).value == counted(a, b, limit), (limit, len(a), len(b))

@pytest.mark.parametrize("kind", ["reversed_reference", "one_rare_character"])
def test_a_1mb_row_of_rare_characters_costs_the_evaluator_bounded_time(kind, ref):
    """difflib's worst case: the prediction's characters are in the reference but rare there (the
    reversed reference repeated, or ``x`` repeated; before the bound these cost 11 s and 87 s of
    CPU against a 4.4 KB reference program)."""
    if kind == "reversed_reference":
        text = (ref.text("program")[::-1] * (1_000_000 // len(BASE) + 1))[:999_000]
    else:
        text = "x" * 999_000
    t0 = time.process_time()  # CPU time: the evaluator's own work, whatever else shares the machine
    row = evaluate_row(ref, text, "program", "k", None, 2048)  # fails the syntax gate: no sandbox
    seconds = time.process_time() - t0
    assert seconds < 10, seconds
    assert row["failure_class"] in ("syntax", "no_part") and row["code_similarity_note"] in ("clipped", "skipped")
    report = build_report([row], {})
    assert report["summary"]["code_similarity_clipped"] + report["summary"]["code_similarity_skipped"] == 1


_MEMORY_PROBE = """
import json, resource, sys, time
from pathlib import Path
from cadforge.evaluation import SandboxConfig, evaluate
release, small, preds, out = map(Path, sys.argv[1:5])
config = SandboxConfig(isolation="none", timeout_s=30)
evaluate(release, small, out, config=config)  # every lazy import done: the peak so far is the baseline
before = resource.getrusage(resource.RUSAGE_SELF)
t0 = time.perf_counter()
result = evaluate(release, preds, out, config=config)
after = resource.getrusage(resource.RUSAGE_SELF)
print(json.dumps({"seconds": time.perf_counter() - t0, "peak_before_mb": before.ru_maxrss / 1024,
                  "peak_mb": after.ru_maxrss / 1024,
                  "cpu_s": after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime,
                  "stats": result.report["predictions"]}))
"""


def test_a_100mb_row_is_skipped_while_reading_without_holding_it(release, tmp_path):
    """Before: the row was read whole, parsed and compared (about 50 s and 386 MB more)."""
    preds, small = tmp_path / "pred.jsonl", tmp_path / "small.jsonl"
    small.write_text(_row(IDS[1], "part = (\n"))
    with open(preds, "wb") as fh:
        fh.write(b'{"sample_id": "cf_0000001", "prediction": "')
        for _ in range(100):
            fh.write(b"x" * (1 << 20))
        fh.write(b'"}\n')
        fh.write(_row(IDS[1], "part = (\n").encode())
    proc = subprocess.run([sys.executable, "-c", _MEMORY_PROBE, str(release), str(small), str(preds),
                           str(tmp_path / "r.json")], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    probe = json.loads(proc.stdout.strip().splitlines()[-1])
    # one held 100 MB line would add at least 100 MB (and its decoded copy as much again)
    assert probe["peak_mb"] - probe["peak_before_mb"] < 48, probe
    assert probe["cpu_s"] < 10, probe  # reading 100 MB and one row (the sandbox server is another process)
    assert probe["stats"]["bad_lines"] == [{"line": 1, "reason": "row longer than 16 MiB"}]
    assert probe["stats"]["missing"] == 1


@pytest.fixture(scope="module")
def server():
    with SandboxServer(SandboxConfig(isolation=ISOLATION, timeout_s=30.0)) as srv:
        yield srv


@pytest.mark.parametrize("fmt", ["program", "tree", "ir"])
@pytest.mark.parametrize("shape", ["brackets", "binop"])
def test_deep_nesting_in_every_format_is_a_row_failure(fmt, shape, ref, server):
    text = "[" * DEEP if shape == "brackets" else "x = " + "1 + " * DEEP + "1\n" + BASE
    t0 = time.process_time()
    row = evaluate_row(ref, text, fmt, "k", server, 2048)
    assert row["gates"]["syntax"] is False and row["failure_class"] == "syntax", row
    assert time.process_time() - t0 < 10  # the evaluator's own share (the sandbox is another process)
    json.dumps(row, allow_nan=False)  # the row is writable


# --- lone surrogates -----------------------------------------------------------------------------

class _FakeServer:
    def __init__(self, reply):
        self.reply = reply

    def request(self, kind, payload):
        return self.reply


def test_lone_surrogates_in_a_reply_are_replaced(ref, tmp_path):
    failing = {"status": "ok", "value": {"passed": ["syntax", "part_defined"], "failure_class": "exec_error",
                                         "message": f"ValueError: {SURROGATE}", "program": f"# {SURROGATE}\n"}}
    passed, failure, extra = interpret_reply(failing, "program", 2048)
    assert failure["message"] == "ValueError: \ufffd" and extra["program"] == "# \ufffd\n"
    crashed = {"status": "error", "error_type": f"Bad{SURROGATE}", "message": SURROGATE * 3}
    assert interpret_reply(crashed, "program", 2048)[1]["message"] == "Bad\ufffd: \ufffd\ufffd\ufffd"
    row = evaluate_row(ref, BASE, "program", "k", _FakeServer(failing), 2048)
    assert row["message"] == "ValueError: \ufffd"
    row["extra"] = {"text": SURROGATE, "nan": math.nan}  # whatever a row holds, the appender writes it
    appender = _Appender(tmp_path / "rows.jsonl")
    appender.write(row)
    appender.close()
    stored = json.loads((tmp_path / "rows.jsonl").read_text(encoding="utf-8"))
    assert stored["extra"] == {"text": "\ufffd", "nan": None}
    write_json(tmp_path / "report.json", build_report([row], {"note": SURROGATE}))
    assert json.loads((tmp_path / "report.json").read_text(encoding="utf-8"))["note"] == "\ufffd"


def test_a_lone_surrogate_exception_does_not_end_the_run(release, tmp_path):
    """A real prediction raising ValueError('\\udc80') in the sandbox: its row, the report, and
    the next prediction still runs and passes every gate."""
    preds = tmp_path / "pred.jsonl"
    preds.write_text(_row(IDS[0], BASE + "raise ValueError('\\udc80' * 3)\n") + _row(IDS[1], BASE),
                     encoding="utf-8")
    out = tmp_path / "report.json"
    result = evaluate(release, preds, out, config=SandboxConfig(isolation=ISOLATION, timeout_s=30))
    rows = {r["sample_id"]: r for r in json.loads(out.read_text(encoding="utf-8"))["rows"]}
    assert rows[IDS[0]]["failed_gate"] == "load" and rows[IDS[0]]["failure_class"] == "exec_error"
    assert "\ufffd" in rows[IDS[0]]["message"] or "\\udc80" in rows[IDS[0]]["message"], rows[IDS[0]]
    assert all(rows[IDS[1]]["gates"].values()) and rows[IDS[1]]["chamfer"] == 0.0
    assert result.evaluated == 2


def test_the_validation_split_is_read_from_val_txt(tmp_path):
    """A release lists its validation split in ``splits/val.txt`` (the real layout's name): ``validation`` and
    ``val`` read it, ``all`` includes it, and an unknown split name is a clear input error."""
    from cadforge.errors import InputError

    root = make_release(tmp_path / "release", IDS[:3])
    lines = (root / "splits" / "test.txt").read_text().splitlines()
    (root / "splits" / "test.txt").write_text(lines[0] + "\n")
    (root / "splits" / "val.txt").write_text("\n".join(lines[1:]) + "\n")
    assert [r.sample_id for r in load_references(root, "validation")] == IDS[1:3]
    assert [r.sample_id for r in load_references(root, "val")] == IDS[1:3]
    assert [r.sample_id for r in load_references(root, "all")] == IDS[:3]
    with pytest.raises(InputError, match="unknown split 'dev'"):
        load_references(root, "dev")
    with pytest.raises(InputError, match="no splits/train.txt"):
        load_references(root, "train")
