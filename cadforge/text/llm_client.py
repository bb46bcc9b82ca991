"""The LLM half of text enrichment: prompts, the chat-completions client and one record's answer.

A local LLM behind any OpenAI-compatible chat-completions endpoint (vLLM, llama.cpp server, Ollama) rewrites the
deterministic text of a sample into a compact retrieval caption, a detailed technical description and three
user-prompt variants. The LLM never touches geometry; it is conditioned on the deterministic caption, summary,
construction steps, key facts and the training IR (parameter ranges stripped), and every answer is checked by
:func:`cadforge.text.faithfulness.check_answer`. A rejected answer is retried with the problems fed back; after
``max_attempts`` answers the row is the deterministic paraphrase
(:func:`cadforge.text.descriptions.template_paraphrases`) with ``source: "template"`` and the failure types
(:func:`enrich_record`).

Transport problems (timeouts, 429, 5xx, connection errors, an unreadable response body) are retried with
exponential backoff (tenacity; ``Retry-After`` is honoured) and raise :class:`TransientError` when they last; a
4xx other than 408/409/425/429 raises :class:`PermanentError` (:class:`ChatClient`).

Writing the rows into a release, resuming and re-packaging are :mod:`cadforge.release.enrichment`'s.
"""

from __future__ import annotations

import hashlib
import json
import re
import threading
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import httpx
from pydantic import Field, SecretStr, ValidationError
from pydantic_settings import BaseSettings, SettingsConfigDict
from tenacity import Retrying, retry_if_exception_type, stop_after_attempt, wait_exponential, wait_random

from cadforge.errors import EnrichError, MalformedAnswer, PermanentError, TransientError
from cadforge.text.faithfulness import (
    MISMATCH_TYPES,
    Mismatch,
    RecordIndex,
    check_answer,
    clean_answer,
    mismatch_types,
    parse_answer,
)

PROMPT_TEMPLATE_VERSION = "cadforge-enrich-2"
"""Version of the prompt template below; recorded in every row and ``metadata.json``. Bump it on any change."""

SYSTEM_PROMPT = (
    "You write text for a CAD dataset. You are given the verified record of one mechanical part: its "
    "deterministic caption, summary and construction steps, key facts and its construction program in a "
    "line-based IR. Rewrite it as natural English. Never invent or change anything: every number you write must "
    "appear in the record exactly as given, and you must not compute new numbers (no sums, no unit conversions, "
    "no diameters from radii). Write lengths in mm, areas in mm², volumes in mm³ and angles in degrees, and no "
    "other units. Mention only features the record has: if it has no holes, fillets, chamfers, slots, pockets, "
    "bosses, ribs, threads, grooves or patterns, do not mention them. Describe the part only, not how it was generated "
    "(never the words 'template' or 'level'). Answer with one JSON object only.")
USER_PROMPT = """Write three texts for this part and return them as a JSON object with exactly these keys:
- "caption": one compact sentence for retrieval (at most 30 words) naming the part, its overall size and its main \
features.
- "description": a detailed technical description (3 to 6 sentences): the base shape, each feature in construction \
order with its dimensions, and the hole, face and feature counts.
- "prompts": a list of exactly 3 different requests that a user might type to ask a CAD assistant for this part \
(vary the wording and the amount of detail; each states the overall size).

Record:
```json
{record}
```"""
RETRY_PROMPT = ("Your answer was rejected because it does not match the record:\n{problems}\n"
                "Answer again with the corrected JSON object only, using only facts and numbers from the record.")
PROMPT_TEMPLATE_SHA256 = hashlib.sha256("\0".join((SYSTEM_PROMPT, USER_PROMPT, RETRY_PROMPT)).encode()).hexdigest()

IR_CHARS = 6000


# settings ---------------------------------------------------------------------------------------
class EnrichSettings(BaseSettings):
    """Endpoint and limits, from ``CADFORGE_LLM_*`` environment variables, overridable by arguments."""

    model_config = SettingsConfigDict(env_prefix="CADFORGE_LLM_", extra="ignore")

    url: str | None = Field(None, description="base URL of an OpenAI-compatible server (CADFORGE_LLM_URL)")
    model: str | None = Field(None, description="model name as the server knows it (CADFORGE_LLM_MODEL)")
    api_key: SecretStr | None = Field(None, description="bearer token, if the server wants one (CADFORGE_LLM_API_KEY)")
    timeout: float = Field(120.0, gt=0, description="seconds per request (CADFORGE_LLM_TIMEOUT)")
    max_retries: int = Field(4, ge=0, le=50, description="transport retries per request (CADFORGE_LLM_MAX_RETRIES)")
    max_attempts: int = Field(3, ge=1, le=20, description="answers per sample before the template fallback")
    concurrency: int = Field(4, ge=1, le=512, description="requests in flight (CADFORGE_LLM_CONCURRENCY)")
    temperature: float = Field(0.3, ge=0, le=2)
    max_tokens: int = Field(1024, ge=64)
    response_format: Literal["auto", "json_object", "none"] = Field(
        "auto", description="ask for a JSON object; 'auto' drops it when the server refuses it")
    backoff_initial: float = Field(0.5, ge=0, description="first retry wait, seconds (doubles, with jitter)")
    backoff_max: float = Field(30.0, ge=0, description="longest retry wait, seconds (also caps Retry-After)")


def enrich_settings(**overrides: Any) -> EnrichSettings:
    """Settings from the environment, with every override that is not None on top."""
    try:
        return EnrichSettings(**{k: v for k, v in overrides.items() if v is not None})
    except ValidationError as exc:
        first = exc.errors()[0]
        raise EnrichError(f"invalid setting {'.'.join(map(str, first['loc']))}: {first['msg']}") from None


def chat_endpoint(url: str) -> str:
    """``{url}/v1/chat/completions``; a URL that already ends in ``/v1`` or ``/chat/completions`` is kept."""
    base = url.rstrip("/")
    if base.endswith("/chat/completions"):
        return base
    return base + ("/chat/completions" if base.endswith("/v1") else "/v1/chat/completions")


# the client -------------------------------------------------------------------------------------
def _retry_after(response: httpx.Response) -> float | None:
    try:
        return max(0.0, float(response.headers.get("retry-after", "")))
    except ValueError:
        return None


class ChatClient:
    """A thread-safe chat-completions client with bounded retries (use one per run, from many threads)."""

    def __init__(self, settings: EnrichSettings, transport: httpx.BaseTransport | None = None):
        if not settings.url or not settings.model:
            raise EnrichError("no LLM endpoint: give --llm-url and --model (or CADFORGE_LLM_URL, CADFORGE_LLM_MODEL)")
        self.settings = settings
        self.endpoint = chat_endpoint(settings.url)
        headers = {"Authorization": f"Bearer {settings.api_key.get_secret_value()}"} if settings.api_key else {}
        self.http = httpx.Client(timeout=httpx.Timeout(settings.timeout, connect=min(settings.timeout, 10.0)),
                                 headers=headers, transport=transport,
                                 limits=httpx.Limits(max_connections=settings.concurrency + 2,
                                                     max_keepalive_connections=settings.concurrency + 2))
        self.use_response_format = settings.response_format != "none"
        self.stats: Counter[str] = Counter()
        self._lock = threading.Lock()

    def __enter__(self) -> ChatClient:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        self.http.close()

    def _count(self, key: str, n: int = 1) -> None:
        with self._lock:
            self.stats[key] += n

    def _wait(self, retry_state: Any) -> float:
        s = self.settings
        base = wait_exponential(multiplier=s.backoff_initial, max=s.backoff_max) + wait_random(0, s.backoff_initial)
        exc = retry_state.outcome.exception() if retry_state.outcome else None
        if isinstance(exc, TransientError) and exc.retry_after is not None:
            return min(exc.retry_after, s.backoff_max)
        return base(retry_state)

    def complete(self, messages: list[dict[str, Any]], seed: int | None = None) -> str:
        """The content of the first choice, retrying transient failures; raises TransientError when they last."""
        retrying = Retrying(stop=stop_after_attempt(self.settings.max_retries + 1), wait=self._wait,
                            retry=retry_if_exception_type(TransientError), reraise=True,
                            before_sleep=lambda state: self._count("transport_retries"))
        for attempt in retrying:
            with attempt:
                return self._once(messages, seed)
        raise AssertionError("unreachable")  # pragma: no cover

    def _once(self, messages: list[dict[str, Any]], seed: int | None) -> str:
        s = self.settings
        body: dict[str, Any] = {"model": s.model, "messages": messages, "temperature": s.temperature,
                                "max_tokens": s.max_tokens, "stream": False}
        if seed is not None:
            body["seed"] = seed
        with_format = self.use_response_format
        if with_format:
            body["response_format"] = {"type": "json_object"}
        self._count("requests")
        try:
            r = self.http.post(self.endpoint, json=body)
        except httpx.TimeoutException as exc:
            self._count("timeout")
            raise TransientError(f"timeout ({type(exc).__name__}) after {s.timeout:g} s", "timeout") from None
        except httpx.TransportError as exc:
            self._count("connection_error")
            raise TransientError(f"connection error: {exc}", "connection_error") from None
        status = r.status_code
        if status in (400, 422) and with_format and s.response_format == "auto":
            self.use_response_format = False  # a server without JSON mode; the prompt still asks for JSON
            self._count("response_format_dropped")
            return self._once(messages, seed)
        if status == 429 or status >= 500 or status in (408, 409, 425):
            kind = "http_429" if status == 429 else f"http_{status // 100}xx" if status >= 500 else f"http_{status}"
            self._count(kind)
            raise TransientError(f"HTTP {status}: {r.text[:200]}", kind, _retry_after(r))
        if status >= 400:
            raise PermanentError(f"HTTP {status} from {self.endpoint}: {r.text[:300]}")
        try:
            choice = r.json()["choices"][0]
            content = choice["message"]["content"]
        except (ValueError, KeyError, IndexError, TypeError):
            self._count("bad_body")
            raise TransientError(f"unreadable response body: {r.text[:120]!r}", "bad_body") from None
        return content if isinstance(content, str) else ""


# one record -------------------------------------------------------------------------------------
JsonObject = dict[str, Any]
"""A parsed JSON object (``descriptions.json``, ``feature_tree.json``, ``metadata.json``)."""


@dataclass
class SampleRecord:
    """What enrichment reads of a sample: ids, seed, facts, deterministic text, feature tree, training IR."""

    sample_id: str
    seed: int
    descriptions: JsonObject
    tree: JsonObject
    ir: str
    metadata: JsonObject = field(default_factory=dict)

    @property
    def facts(self) -> dict[str, Any]:
        facts: dict[str, Any] = self.descriptions["facts"]
        return facts

    @classmethod
    def load(cls, folder: Path) -> SampleRecord:
        meta = json.loads((folder / "metadata.json").read_text(encoding="utf-8"))
        desc = json.loads((folder / "text" / "descriptions.json").read_text(encoding="utf-8"))
        tree = json.loads((folder / "feature_tree.json").read_text(encoding="utf-8"))
        ir = (folder / "training_ir.txt").read_text(encoding="utf-8")
        return cls(meta["sample_id"], int(meta["seed"]), desc, tree, ir, meta)


def strip_ir_ranges(ir: str) -> str:
    """The training IR without parameter ranges and the seed (numbers that are no facts of the part)."""
    text = re.sub(r" (?:MIN|MAX) \S+", "", ir)
    return re.sub(r"^(PART .*?) SEED \S+", r"\1", text, flags=re.MULTILINE)[:IR_CHARS]


def record_payload(rec: SampleRecord) -> dict[str, Any]:
    """The record the LLM sees: deterministic text, key facts and the IR (no family description, no complexity)."""
    f, d = rec.facts, rec.descriptions
    return {
        "sample_id": rec.sample_id,
        "part": {"category": f["category"], "family": f.get("family", f.get("template")), "units": f["units"]},
        "caption": d["caption"], "summary": d["summary"], "construction_steps": d["construction_steps"],
        "facts": {"size_mm": f["size"], "volume_mm3": f["volume"], "surface_area_mm2": f["surface_area"],
                  "faces": f["faces"], "edges": f["edges"], "vertices": f["vertices"],
                  "features": f["feature_count"], "holes": f["hole_count"], "hole_diameters_mm": f["hole_diameters"],
                  "patterns": f["pattern_count"], "fillets": f["fillet_count"], "chamfers": f["chamfer_count"]},
        "training_ir": strip_ir_ranges(rec.ir),
    }


def build_messages(rec: SampleRecord) -> list[dict[str, Any]]:
    """The chat messages of a record's first request."""
    record = json.dumps(record_payload(rec), indent=1, ensure_ascii=False)
    return [{"role": "system", "content": SYSTEM_PROMPT},
            {"role": "user", "content": USER_PROMPT.format(record=record)}]


@dataclass
class EnrichResult:
    """The row of one record and how it was made."""

    row: dict[str, Any]
    source: str
    attempts: int
    failures: list[list[str]]
    mismatches: list[Mismatch]


def enrich_record(client: ChatClient, rec: SampleRecord) -> EnrichResult:
    """Ask for an answer, check it, retry with the problems fed back; fall back to the template paraphrase.

    Raises:
        TransientError: the endpoint kept failing (the record is left for a later run).
        PermanentError: the endpoint refuses the request.
    """
    from cadforge.text.descriptions import template_paraphrases

    settings, index = client.settings, RecordIndex(rec.facts)
    first = build_messages(rec)
    messages, last = first, []
    failures: list[list[str]] = []
    for attempt in range(1, settings.max_attempts + 1):
        content = client.complete(messages, seed=(rec.seed + attempt) % 2**31)
        try:
            answer = parse_answer(content)
            mismatches = check_answer(answer, index)
        except MalformedAnswer as exc:
            answer, mismatches = None, [Mismatch("malformed", "answer", "", str(exc))]
        if not mismatches and answer is not None:  # a malformed answer has a mismatch
            row = {**clean_answer(answer), "source": "llm", "model": settings.model,
                   "prompt_template_version": PROMPT_TEMPLATE_VERSION, "attempts": attempt}
            return EnrichResult(row, "llm", attempt, failures, [])
        failures.append(mismatch_types(mismatches))
        last = mismatches
        problems = "\n".join(f"- {m}" for m in mismatches[:10])
        messages = first + [{"role": "assistant", "content": content[:6000]},
                            {"role": "user", "content": RETRY_PROMPT.format(problems=problems)}]
    row = template_paraphrases(rec.facts, rec.tree, rec.seed)
    row.update({"model": settings.model, "attempts": settings.max_attempts,
                "failures": [t for t in MISMATCH_TYPES if any(t in f for f in failures)]})
    return EnrichResult(row, "template", settings.max_attempts, failures, last)
