"""LLM enrichment of a release's text, checked against the record.

The endpoint in these tests is ``tests/llm_peer.py``: a protocol peer with scripted answers on localhost, NOT a
language model. It speaks the OpenAI chat-completions protocol and answers each request with a scripted behaviour
(a faithful answer assembled from the record it is sent, malformed JSON, a sleep past the timeout, 429, 500, a
changed number, an invented hole count, ...), so every path of the client and the checker runs deterministically.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from cadforge.release.enrichment import JOURNAL_FILE, LLM_FILE, REPORT_KEY, enrich_command, enrich_release
from cadforge.text.descriptions import template_paraphrases, text_numbers
from cadforge.text.facts import GENERATOR_WORDS
from cadforge.text.faithfulness import (
    MalformedAnswer,
    RecordIndex,
    check_answer,
    check_text,
    mismatch_types,
    normalize_text,
    parse_answer,
    scan_numbers,
)
from cadforge.text.llm_client import (
    PROMPT_TEMPLATE_VERSION,
    ChatClient,
    EnrichError,
    PermanentError,
    SampleRecord,
    TransientError,
    chat_endpoint,
    enrich_record,
    enrich_settings,
    strip_ir_ranges,
)
from tests.llm_peer import ScriptedPeer, good_answer, record_of

ROOT = Path(__file__).resolve().parents[2]
FAST = {"backoff_initial": 0.01, "backoff_max": 0.05, "timeout": 5.0}


@pytest.fixture(scope="module")
def release(tmp_path_factory) -> Path:
    """A small packaged release (6 samples of 6 templates, small images and clouds), made once.

    One in six samples is level 1 (primitive stock, never a hole), so a hole-free record is always there."""
    from cadforge.release.embedded import generate_release
    from cadforge.release.spec import ReleaseSpec

    out = tmp_path_factory.mktemp("enrich") / "release"
    summary = generate_release(out, ReleaseSpec(samples=6, seed=3, image_size=64, point_count=128,
                                                       quotas=(17, 17, 49, 17), splits=(50, 25, 25)), workers=2,
                               progress=False)
    assert summary.complete
    return out


@pytest.fixture
def copy(release, tmp_path) -> Path:
    return Path(shutil.copytree(release, tmp_path / "release", symlinks=True))


def _folders(root: Path) -> list[Path]:
    return sorted(root.glob("shard_*/cf_*"))


def _records(root: Path) -> list[SampleRecord]:
    return [SampleRecord.load(f) for f in _folders(root)]


def _with_holes(root: Path, holes: bool) -> SampleRecord:
    """A record with holes, or one without any hole (not even a cut its record names a hole)."""
    found = [r for r in _records(root) if (r.facts["hole_count"] > 0) == holes
             and ("hole" in RecordIndex(r.facts).present) == holes]
    assert found, f"the fixture release has no sample {'with' if holes else 'without'} holes"
    return found[0]


def _settings(peer: ScriptedPeer, **kw):
    return enrich_settings(url=peer.url, model="scripted-peer", **{**FAST, **kw})


def _verify(root: Path) -> dict:
    from cadforge.release.verify import verify_release

    return verify_release(root, workers=1)


# the checker -------------------------------------------------------------------------------------
def test_deterministic_text_passes_the_checker(release):
    """The record's own texts (every template of the release, several paraphrase seeds) are faithful."""
    for rec in _records(release):
        index = RecordIndex(rec.facts)
        for key in ("caption", "short_caption", "summary"):
            assert check_text(rec.descriptions[key], index, key) == [], (rec.sample_id, key)
        for step in rec.descriptions["construction_steps"]:
            assert check_text(step, index) == [], (rec.sample_id, step)
        for seed in range(6):
            assert check_answer(template_paraphrases(rec.facts, rec.tree, seed), index) == [], (rec.sample_id, seed)
        assert check_answer(good_answer(record_of({"messages": _messages(rec)})), index) == []
        assert not GENERATOR_WORDS.search(json.dumps(rec.descriptions)), rec.sample_id  # issue 14
        for text in (rec.descriptions["summary"], rec.descriptions["description"]):  # the same numbers as text_numbers
            norm = normalize_text(text)
            assert [n.value for n in scan_numbers(norm)] == text_numbers(norm)


def _messages(rec):
    from cadforge.text.llm_client import build_messages

    return build_messages(rec)


def test_checker_catches_unfaithful_text(release):
    holed, plain = _with_holes(release, True), _with_holes(release, False)
    hi, pi = RecordIndex(holed.facts), RecordIndex(plain.facts)
    n, length = holed.facts["hole_count"], holed.facts["size"]["length"]
    vol, area = plain.facts["volume"], plain.facts["surface_area"]

    def types(text, index):
        return mismatch_types(check_text(text, index))

    assert types(f"A part {length:g} mm long with {n} holes.", hi) == []
    assert types(f"A part {length + 13.7:g} mm long.", hi) == ["number"]  # a changed number
    assert types(f"It carries {n + 3} mounting holes.", hi) == ["count"]  # an invented hole count
    assert types("It has no holes.", hi) == ["count"]
    assert types("It has four tapped holes.", pi) == ["count", "invented_feature"]  # holes on a part without
    chamfers = "chamfer" in pi.present
    assert types("It has no holes and no chamfers.", pi) == (["count"] if chamfers else [])  # negations are read
    assert types("Edges are chamfered.", pi) == ([] if chamfers else ["invented_feature"])
    assert types(f"The part is {length / 10:g} cm long.", hi) == ["unit"]
    assert types("Sizes are given in inches.", hi) == ["unit"]
    assert types(f"Its volume is about {vol} mm².", pi) == ["unit"]  # the volume with an area's unit
    assert types(f"Volume about {vol:,} mm³, area {area} mm².", pi) == []
    assert types("A 987.6mm long part.", hi) == ["number"]  # digits glued to the unit are read too
    assert types("It has thirty-seven faces.", hi) == ["count"]
    assert types(f"It has {holed.facts['faces']} faces.", hi) == []
    assert types("Use an M97 screw.", hi) == ["number"]
    assert types("A plate made from a template at a higher level.", hi) == ["generator_word"]  # issue 14


def test_parse_answer_and_shapes():
    answer = {"caption": "c", "description": "d", "prompts": ["a", "b", "c"]}
    text = json.dumps(answer)
    assert parse_answer(text) == answer
    assert parse_answer(f"Sure:\n```json\n{text}\n```\nanything else?") == answer
    assert parse_answer(f"<think>hmm {{</think>{text}") == answer
    assert parse_answer(f"Here it is: {text} -- done") == answer
    for bad in ("", "no json here", text[:20], "[1, 2]", None):
        with pytest.raises(MalformedAnswer):
            parse_answer(bad)
    facts = {"features": [], "size": {"length": 1}}
    assert mismatch_types(check_answer([answer], facts)) == ["malformed"]
    assert mismatch_types(check_answer({**answer, "caption": " "}, facts)) == ["empty_field"]
    assert mismatch_types(check_answer({**answer, "prompts": ["a", "b"]}, facts)) == ["malformed"]
    assert mismatch_types(check_answer({**answer, "prompts": ["a", "A", "b"]}, facts)) == ["malformed"]
    assert mismatch_types(check_answer({"caption": "c", "prompts": "p"}, facts)) == ["malformed"]


def test_settings_and_endpoint(monkeypatch):
    monkeypatch.setenv("CADFORGE_LLM_URL", "http://env:1")
    monkeypatch.setenv("CADFORGE_LLM_MODEL", "env-model")
    monkeypatch.setenv("CADFORGE_LLM_TIMEOUT", "7.5")
    monkeypatch.setenv("CADFORGE_LLM_MAX_RETRIES", "2")
    monkeypatch.setenv("CADFORGE_LLM_CONCURRENCY", "3")
    s = enrich_settings()
    assert (s.url, s.model, s.timeout, s.max_retries, s.concurrency) == ("http://env:1", "env-model", 7.5, 2, 3)
    s = enrich_settings(url="http://cli:2", model=None, concurrency=5)  # arguments win, None keeps the env
    assert (s.url, s.model, s.concurrency) == ("http://cli:2", "env-model", 5)
    with pytest.raises(EnrichError):
        enrich_settings(concurrency=0)
    assert chat_endpoint("http://h:8000") == "http://h:8000/v1/chat/completions"
    assert chat_endpoint("http://h:8000/v1/") == "http://h:8000/v1/chat/completions"
    assert chat_endpoint("http://h/api/chat/completions") == "http://h/api/chat/completions"
    assert strip_ir_ranges("PART p CAT c UNITS mm SEED 7\nPARAM w 40.0 MIN 20.0 MAX 80.0 SEM width\n") == \
        "PART p CAT c UNITS mm\nPARAM w 40.0 SEM width\n"


# the client against the scripted peer ------------------------------------------------------------
def test_success_and_request_shape(release):
    rec = _with_holes(release, True)
    with ScriptedPeer() as peer, ChatClient(_settings(peer)) as client:
        result = enrich_record(client, rec)
    assert result.source == "llm" and result.attempts == 1 and result.failures == []
    assert result.row["source"] == "llm" and result.row["model"] == "scripted-peer"
    assert result.row["prompt_template_version"] == PROMPT_TEMPLATE_VERSION and len(result.row["prompts"]) == 3
    body = peer.requests[0]
    assert body["model"] == "scripted-peer" and body["response_format"] == {"type": "json_object"}
    assert [m["role"] for m in body["messages"]] == ["system", "user"] and body["stream"] is False
    sent = record_of(body)
    assert sent["sample_id"] == rec.sample_id and sent["caption"] == rec.descriptions["caption"]
    assert "MIN" not in sent["training_ir"] and "template_description" not in json.dumps(sent)
    assert not GENERATOR_WORDS.search(json.dumps(sent))  # the record the LLM sees names the part, not the generator


def test_transport_failures_are_retried(release):
    """429 (Retry-After), 500, an unreadable body and a timeout are each retried with backoff."""
    rec = _with_holes(release, False)
    with ScriptedPeer(script=["429", "500", "bad_body", "sleep", "fenced"], sleep_s=1.0) as peer, \
            ChatClient(_settings(peer, timeout=0.3, max_retries=4)) as client:
        result = enrich_record(client, rec)
        stats = dict(client.stats)
    assert result.source == "llm" and result.attempts == 1  # one answer, after four transport retries
    assert stats["requests"] == 5 and stats["transport_retries"] == 4
    assert stats["http_429"] == stats["http_5xx"] == stats["bad_body"] == stats["timeout"] == 1


def test_transport_exhaustion_and_permanent_errors(release):
    rec = _with_holes(release, False)
    with ScriptedPeer(default="503") as peer, ChatClient(_settings(peer, max_retries=2)) as client:
        with pytest.raises(TransientError):
            enrich_record(client, rec)
        assert client.stats["requests"] == 3
    with ScriptedPeer(default="404") as peer, ChatClient(_settings(peer)) as client:
        with pytest.raises(PermanentError):
            enrich_record(client, rec)
        assert client.stats["requests"] == 1


def test_server_without_json_mode(release):
    rec = _with_holes(release, False)
    with ScriptedPeer(default="no_response_format") as peer, ChatClient(_settings(peer)) as client:
        assert enrich_record(client, rec).source == "llm"
        assert enrich_record(client, rec).source == "llm"
    assert ["response_format" in b for b in peer.requests] == [True, False, False]


def test_unfaithful_answers_are_caught_and_retried(release):
    """Malformed JSON, a changed number and an invented hole count are rejected, fed back and retried."""
    rec = _with_holes(release, True)
    script = ["malformed", "changed_number", "invented_holes", "good"]
    with ScriptedPeer(script=script) as peer, ChatClient(_settings(peer, max_attempts=4)) as client:
        result = enrich_record(client, rec)
    assert result.source == "llm" and result.attempts == 4 and result.row["attempts"] == 4
    assert result.failures == [["malformed"], ["number"], ["count"]]
    retry = peer.requests[3]["messages"]
    assert [m["role"] for m in retry] == ["system", "user", "assistant", "user"]
    assert "holes" in retry[-1]["content"] and "rejected" in retry[-1]["content"]


def test_fallback_to_the_template_paraphrase(release):
    rec = _with_holes(release, False)
    with ScriptedPeer(script=["invented_holes", "wrong_unit", "empty"]) as peer, \
            ChatClient(_settings(peer, max_attempts=3)) as client:
        result = enrich_record(client, rec)
    expected = template_paraphrases(rec.facts, rec.tree, rec.seed)
    assert result.source == "template" and result.row["source"] == "template"
    assert {k: result.row[k] for k in expected} == expected
    assert result.failures == [["count", "invented_feature"], ["unit"], ["empty_field"]]
    assert result.row["failures"] == ["count", "unit", "invented_feature", "empty_field"]
    assert result.row["attempts"] == 3 and len(peer.requests) == 3


# a release, in place -----------------------------------------------------------------------------
def test_enrich_release_then_verify(copy):
    recs = _records(copy)
    a, b, c = recs[0].sample_id, recs[1].sample_id, recs[2].sample_id
    per_sample = {a: ["malformed", "good"], b: ["changed_number"] * 3, c: ["500", "invented_holes", "good"]}
    before = {f.name: (f / "model.step").read_bytes() for f in _folders(copy)}
    with ScriptedPeer(per_sample=per_sample) as peer:
        summary = enrich_release(copy, _settings(peer, concurrency=3))
        assert summary["complete"] and summary["outcomes"]["accepted"] == 5 and summary["outcomes"]["replaced"] == 1
        check = _verify(copy)
        assert check["ok"], check["problems"]
        report = json.loads((copy / "quality_report.json").read_text())[REPORT_KEY]
        assert report["rows"] == {"accepted": 5, "accepted_first_attempt": 3, "accepted_after_retry": 2,
                                  "retried": 3, "replaced": 1}
        assert report["mismatches"]["number"] == 3 and report["mismatches"]["malformed"] == 1
        assert report["replaced_by_type"]["number"] == 1 and report["enriched"] == 6
        assert report["answers"] == 2 + 3 + 2 + 1 + 1 + 1 and report["rejected_answers"] == 1 + 3 + 1
        meta = json.loads((copy / "shard_0000" / b / "metadata.json").read_text())
        assert meta["text_enrichment"]["source"] == "template" and meta["text_enrichment"]["model"] == "scripted-peer"
        assert meta["text_enrichment"]["failures"] == [["number"]] * 3
        row = json.loads((copy / "shard_0000" / b / LLM_FILE).read_text())
        assert row["source"] == "template" and row["failures"] == ["number"]
        row = json.loads((copy / "shard_0000" / a / LLM_FILE).read_text())
        assert row["source"] == "llm" and row["attempts"] == 2
        assert {f.name: (f / "model.step").read_bytes() for f in _folders(copy)} == before  # geometry untouched
        import pyarrow.parquet as pq

        sources = [s for split in ("train", "val", "test")
                   for s in pq.read_table(copy / "parquet" / f"{split}.parquet").column("llm_source").to_pylist()]
        assert sorted(sources) == ["llm"] * 5 + ["template"]
        requests = len(peer.requests)
        again = enrich_release(copy, _settings(peer))  # done samples are skipped, nothing is asked again
        assert again["outcomes"]["skipped"] == 6 and again["complete"] and len(peer.requests) == requests
    assert _verify(copy)["ok"]
    assert len((copy / JOURNAL_FILE).read_text().splitlines()) == 6


def test_enrich_command_exit_codes(copy, tmp_path, monkeypatch, capsys):
    for var in ("CADFORGE_LLM_URL", "CADFORGE_LLM_MODEL"):
        monkeypatch.delenv(var, raising=False)
    assert enrich_command(tmp_path / "nothing", "http://127.0.0.1:9", "m", 1) == 2
    assert enrich_command(copy, None, None, 1, progress=False) == 2
    assert "no LLM endpoint" in capsys.readouterr().err
    import socket

    with socket.socket() as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        dead = f"http://127.0.0.1:{s.getsockname()[1]}"
    monkeypatch.setenv("CADFORGE_LLM_BACKOFF_INITIAL", "0.01")
    assert enrich_command(copy, dead, "m", 2, max_retries=1, progress=False) == 1
    out = json.loads(capsys.readouterr().out)
    assert out["outcomes"]["unavailable"] >= 3 and out["done"] == 0 and not out["complete"]
    assert _verify(copy)["ok"]  # nothing was changed
    with ScriptedPeer() as peer:
        monkeypatch.setenv("CADFORGE_LLM_URL", peer.url)
        monkeypatch.setenv("CADFORGE_LLM_MODEL", "scripted-peer")
        assert enrich_command(copy, None, None, None, progress=False) == 0
    assert json.loads(capsys.readouterr().out)["outcomes"]["accepted"] == 6
    assert _verify(copy)["ok"]


def test_release_without_state(copy):
    (copy / ".cadforge" / "state.sqlite").unlink()
    scheduler = (copy / "scheduler_report.json").read_bytes()
    with ScriptedPeer() as peer:
        assert enrich_release(copy, _settings(peer))["complete"]
    assert _verify(copy)["ok"] and (copy / "scheduler_report.json").read_bytes() == scheduler


_CHILD = """
import os, signal, sys
from pathlib import Path
import cadforge.fsio as fsio
import cadforge.release.enrichment as te
mode, root, url = sys.argv[1], Path(sys.argv[2]), sys.argv[3]
calls = []
def die():
    os.kill(os.getpid(), signal.SIGKILL)
if mode in ("before_exchange", "after_exchange"):
    real = fsio.exchange_paths
    def exchange(a, b):
        if "shard_" not in str(b):
            return real(a, b)
        calls.append(b)
        if len(calls) == 2 and mode == "before_exchange":
            die()
        done = real(a, b)
        if len(calls) == 2:
            die()
        return done
    fsio.exchange_paths = exchange  # the sample commit swaps folders through cadforge.fsio.replace_folder
elif mode == "torn":
    te.exchange_supported = lambda root: False
    real_replace = os.replace
    def replace(src, dst):
        if str(dst).endswith("metadata.json"):
            calls.append(dst)
            if len(calls) == 2:
                die()
        return real_replace(src, dst)
    os.replace = replace
sys.exit(te.enrich_command(root, url, "scripted-peer", 1, progress=False))
"""


def _child(mode: str, root: Path, url: str) -> subprocess.Popen:
    env = {**os.environ, "CADFORGE_LLM_BACKOFF_INITIAL": "0.01", "PYTHONPATH": str(ROOT)}
    return subprocess.Popen([sys.executable, "-c", textwrap.dedent(_CHILD), mode, str(root), url], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)


def _consistent(folder: Path) -> bool:
    import hashlib

    meta = json.loads((folder / "metadata.json").read_text())
    return all(hashlib.sha256((folder / f["path"]).read_bytes()).hexdigest() == f["sha256"] for f in meta["files"])


def test_resume_after_kill9(copy):
    """kill -9 while requests are in flight; a re-run asks only for what was not finished and verifies."""
    with ScriptedPeer(hold_after=3) as peer:  # the third sample's request hangs until the gate opens
        child = _child("run", copy, peer.url)
        journal = copy / JOURNAL_FILE
        deadline = time.time() + 120
        while time.time() < deadline and child.poll() is None:
            if len(peer.requests) >= 3 and journal.exists() and len(journal.read_text().splitlines()) >= 2:
                break
            time.sleep(0.02)
        child.send_signal(signal.SIGKILL)
        child.wait(timeout=30)
        assert child.returncode == -signal.SIGKILL
        peer.open_gate()
        finished = {json.loads(line)["sample_id"] for line in journal.read_text().splitlines()}
        assert len(finished) == 2
        assert all(_consistent(f) for f in _folders(copy))  # each sample is whole: old or new
        assert _verify(copy)["ok"]  # so the killed release still verifies (its Parquet llm columns lag)
        asked = len(peer.requests)
        summary = enrich_release(copy, _settings(peer))
        assert summary["complete"] and summary["outcomes"]["skipped"] == len(finished)
        assert not finished & {sid for sid, _ in peer.log[asked:]}  # finished samples were not asked again
    check = _verify(copy)
    assert check["ok"], check["problems"]
    assert json.loads((copy / "quality_report.json").read_text())[REPORT_KEY]["rows"]["accepted"] == 6


@pytest.mark.parametrize("mode", ["before_exchange", "after_exchange", "torn"])
def test_kill9_at_the_worst_moment(copy, mode):
    """Killed inside the second sample's commit: before or after the folder swap, or between the two files
    where the filesystem cannot swap folders (a torn sample); the re-run repairs it and verify passes."""
    with ScriptedPeer() as peer:
        child = _child(mode, copy, peer.url)
        child.wait(timeout=120)
        assert child.returncode == -signal.SIGKILL, child.stderr.read().decode()[-2000:]
        torn = [f.name for f in _folders(copy) if not _consistent(f)]
        assert torn == ([] if mode != "torn" else [_folders(copy)[1].name])
        summary = enrich_release(copy, _settings(peer))
        assert summary["complete"]
        if mode == "after_exchange":  # the swapped sample is adopted, not asked again
            assert summary["outcomes"]["adopted"] == 1
    check = _verify(copy)
    assert check["ok"], check["problems"]
    assert not any((copy / ".cadforge" / "enrich-staging").glob("cf_*"))
