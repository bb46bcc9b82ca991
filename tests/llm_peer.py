"""A scripted OpenAI-protocol peer for the enrichment tests.

This is a protocol peer with scripted answers, NOT a language model: it implements ``POST /v1/chat/completions``
of the OpenAI chat-completions protocol on localhost and answers each request with the next scripted behaviour.
Its "good" answer is assembled mechanically from the record the client sends (the deterministic caption, summary
and construction steps), so it is faithful by construction; the other behaviours break the protocol or the facts
on purpose. Nothing here understands language.

Behaviours (names in a script):

``good``                    a faithful JSON answer
``fenced``                  the good answer in a Markdown ```json fence with chatter around it
``malformed``               truncated JSON in the message content
``bad_body``                HTTP 200 whose body is not JSON at all
``empty``                   a good answer with an empty caption
``two_prompts``             a good answer with two prompts only
``sleep``                   sleep ``sleep_s`` (past the client's timeout), then a good answer
``429`` / ``500`` / ``503``  that status (429 with ``Retry-After: 0``)
``404``                     that status (a permanent error: unknown model)
``changed_number``          the good answer with the first dimension of the caption changed
``invented_holes``          the good answer claiming three more holes than the record has
``wrong_unit``              the good answer with its first "mm" turned into "cm"
``no_response_format``      400 when the request carries ``response_format``, else a good answer

The script is a global queue (``script``) and/or per-sample queues (``per_sample``: the record's ``sample_id``
-> behaviours); when both are empty the ``default`` behaviour answers. Every request body is kept in
``requests`` and every behaviour used in ``log`` as ``(sample_id, behaviour)``. With ``hold_after=N`` every
request after the N-th waits until :meth:`ScriptedPeer.open_gate` (to kill a client with a request in flight).

Run ``python tests/llm_peer.py [--port P] [--delay S]`` to serve good answers until interrupted.
"""

from __future__ import annotations

import json
import re
import threading
import time
from collections import deque
from collections.abc import Iterable
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

_RECORD_RE = re.compile(r"```json\n(.*?)\n```", re.DOTALL)


def record_of(body: dict) -> dict:
    """The record JSON embedded in the first user message of a request ({} when there is none)."""
    for message in body.get("messages", []):
        if message.get("role") == "user":
            m = _RECORD_RE.search(message.get("content") or "")
            if m:
                try:
                    return json.loads(m.group(1))
                except ValueError:
                    return {}
    return {}


def good_answer(record: dict) -> dict:
    """A faithful answer built mechanically from the record's deterministic text."""
    caption, summary = record.get("caption", "A part."), record.get("summary", "A part.")
    steps = [re.sub(r"^\d+\.\s*", "", s) for s in record.get("construction_steps", [])]
    lower = caption[:1].lower() + caption[1:]
    return {"caption": caption,
            "description": " ".join([summary, *(f"Step {i + 1}: {s}" for i, s in enumerate(steps))]),
            "prompts": [f"Please model {lower}", f"I need this part for my assembly: {summary}",
                        "Build it like this: " + " ".join(steps)]}


def changed_number(answer: dict) -> dict:
    def bump(m: re.Match) -> str:
        return f"{float(m.group(0)) * 1.5 + 7.3:.1f}"

    return {**answer, "caption": re.sub(r"(?<![\w.])\d+(?:\.\d+)?(?![\w.])", bump, answer["caption"], count=1)}


def invented_holes(answer: dict, record: dict) -> dict:
    holes = int(record.get("facts", {}).get("holes", 0)) + 3
    return {**answer, "description": answer["description"] + f" It also carries {holes} mounting holes."}


class ScriptedPeer:
    """A localhost HTTP server speaking the chat-completions protocol with scripted behaviours (no model)."""

    def __init__(self, script: Iterable[str] = (), per_sample: dict[str, Iterable[str]] | None = None,
                 default: str = "good", sleep_s: float = 2.0, delay: float = 0.0, hold_after: int | None = None,
                 port: int = 0):
        self.script = deque(script)
        self.per_sample = {k: deque(v) for k, v in (per_sample or {}).items()}
        self.default, self.sleep_s, self.delay = default, sleep_s, delay
        self.hold_after = hold_after  # requests after this many wait until open_gate()
        self.gate = threading.Event()
        self.requests: list[dict] = []
        self.log: list[tuple[str, str]] = []
        self._lock = threading.Lock()
        self._server = ThreadingHTTPServer(("127.0.0.1", port), self._handler())
        self._server.daemon_threads = True
        self._thread: threading.Thread | None = None

    @property
    def url(self) -> str:
        host, port = self._server.server_address[:2]
        return f"http://{host}:{port}"

    def start(self) -> ScriptedPeer:
        self._thread = threading.Thread(target=self._server.serve_forever, name="llm-peer", daemon=True)
        self._thread.start()
        return self

    def open_gate(self) -> None:
        self.gate.set()

    def stop(self) -> None:
        self.gate.set()
        self._server.shutdown()
        self._server.server_close()

    def __enter__(self) -> ScriptedPeer:
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()

    def next_behaviour(self, sample_id: str) -> str:
        with self._lock:
            queue = self.per_sample.get(sample_id)
            if queue:
                behaviour = queue.popleft()
            elif self.script:
                behaviour = self.script.popleft()
            else:
                behaviour = self.default
            self.log.append((sample_id, behaviour))
            return behaviour

    def behaviours(self, sample_id: str | None = None) -> list[str]:
        return [b for s, b in self.log if sample_id is None or s == sample_id]

    def _handler(self):
        peer = self

        class Handler(BaseHTTPRequestHandler):
            protocol_version = "HTTP/1.1"

            def log_message(self, *args) -> None:  # quiet
                pass

            def _send(self, status: int, payload: bytes, headers: dict | None = None) -> None:
                try:
                    self.send_response(status)
                    self.send_header("Content-Type", "application/json")
                    self.send_header("Content-Length", str(len(payload)))
                    for k, v in (headers or {}).items():
                        self.send_header(k, v)
                    self.end_headers()
                    self.wfile.write(payload)
                except (BrokenPipeError, ConnectionResetError):
                    pass  # the client gave up (a timeout behaviour)

            def _error(self, status: int, message: str, headers: dict | None = None) -> None:
                self._send(status, json.dumps({"error": {"message": message, "code": status}}).encode(), headers)

            def do_POST(self) -> None:  # noqa: N802 - http.server's naming
                length = int(self.headers.get("Content-Length") or 0)
                raw = self.rfile.read(length)
                if self.path.rstrip("/") != "/v1/chat/completions":
                    return self._error(404, f"no route {self.path}")
                try:
                    body = json.loads(raw)
                except ValueError:
                    return self._error(400, "the request body is not JSON")
                with peer._lock:
                    peer.requests.append(body)
                    held = peer.hold_after is not None and len(peer.requests) > peer.hold_after
                if held:
                    peer.gate.wait(timeout=120)
                record = record_of(body)
                behaviour = peer.next_behaviour(record.get("sample_id", ""))
                if peer.delay:
                    time.sleep(peer.delay)
                if behaviour in ("429", "500", "503", "404"):
                    headers = {"Retry-After": "0"} if behaviour == "429" else None
                    return self._error(int(behaviour), f"scripted {behaviour}", headers)
                if behaviour == "no_response_format" and "response_format" in body:
                    return self._error(400, "response_format is not supported by this server")
                if behaviour == "bad_body":
                    return self._send(200, b"<html>upstream proxy error</html>")
                if behaviour == "sleep":
                    time.sleep(peer.sleep_s)
                answer = good_answer(record)
                if behaviour == "changed_number":
                    answer = changed_number(answer)
                elif behaviour == "invented_holes":
                    answer = invented_holes(answer, record)
                elif behaviour == "wrong_unit":
                    answer = {**answer, "caption": answer["caption"].replace(" mm", " cm", 1)}
                elif behaviour == "empty":
                    answer = {**answer, "caption": ""}
                elif behaviour == "two_prompts":
                    answer = {**answer, "prompts": answer["prompts"][:2]}
                content = json.dumps(answer, ensure_ascii=False)
                if behaviour == "malformed":
                    content = content[: len(content) // 2]
                elif behaviour == "fenced":
                    content = f"Sure! Here is the JSON you asked for:\n```json\n{content}\n```\nLet me know."
                reply = {"id": f"chatcmpl-peer-{len(peer.requests)}", "object": "chat.completion", "created": 0,
                         "model": body.get("model", ""),
                         "choices": [{"index": 0, "message": {"role": "assistant", "content": content},
                                      "finish_reason": "stop"}],
                         "usage": {"prompt_tokens": 0, "completion_tokens": 0, "total_tokens": 0}}
                self._send(200, json.dumps(reply, ensure_ascii=False).encode("utf-8"))

        return Handler


def main() -> None:  # pragma: no cover - manual use
    import argparse

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--port", type=int, default=0)
    parser.add_argument("--delay", type=float, default=0.0, help="seconds to wait before each answer")
    args = parser.parse_args()
    peer = ScriptedPeer(delay=args.delay, port=args.port).start()
    print(peer.url, flush=True)
    try:
        while True:
            time.sleep(3600)
    except KeyboardInterrupt:
        peer.stop()


if __name__ == "__main__":  # pragma: no cover
    main()
