"""The feature tree of an untrusted program, computed in the evaluation sandbox.

``cadforge ir|tree|to-program|replay PROGRAM.py`` without ``--trust`` never executes the program on
the host: it sends it to one sandboxed evaluation server (bubblewrap, seccomp, rlimits, its own uid:
see the README's evaluation sandbox), which runs it in a confined child and answers only its feature
tree, as JSON. The tree is data; the caller checks it against the schema and replays it itself.
"""

from __future__ import annotations

from typing import Any

from cadforge.errors import FormatError
from cadforge.evaluation.sandbox_os import DEFAULT_CONFIG, SandboxConfig, SandboxServer


class UntrustedProgramFailed(FormatError):
    """The program did not define a part in the sandbox (its failure class and message)."""


def tree_of_untrusted_program(text: str, timeout_s: float = 60.0, config: SandboxConfig = DEFAULT_CONFIG) -> dict[str, Any]:
    """Run ``text`` in the sandbox and return its feature tree (unchecked JSON data).

    Raises:
        SandboxUnavailable: bubblewrap cannot run here.
        UntrustedProgramFailed: the program failed, timed out or crashed in the sandbox.
    """
    with SandboxServer(config) as server:
        reply = server.request("tree", {"text": text}, timeout_s=timeout_s)
    if reply.get("status") != "ok":
        raise UntrustedProgramFailed(f"the sandboxed run ended with {reply.get('status')}: {reply.get('message', '')}")
    value = reply.get("value")
    if not isinstance(value, dict) or not value.get("ok"):
        detail = value if not isinstance(value, dict) else f"{value.get('class')}: {value.get('message')}"
        raise UntrustedProgramFailed(f"the program failed in the sandbox ({detail})")
    tree = value.get("tree")
    if not isinstance(tree, dict):
        raise UntrustedProgramFailed("the sandbox answered no feature tree")
    return tree
