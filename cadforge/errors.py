"""Exception types of the cadforge runtime.

Every error names what it is about (a parameter, a feature, an argument or a selector), so a
message read in a log or an evaluation report points at the line of the program to fix.
"""

from __future__ import annotations


class CadforgeError(Exception):
    """Base class of all cadforge errors."""


class ParameterError(CadforgeError, ValueError):
    """A parameter is unknown, duplicated, malformed or outside its [min, max] range."""


class OperationError(CadforgeError, ValueError):
    """An operation is unknown or was called with arguments it does not accept."""


class ArgumentTypeError(CadforgeError, TypeError):
    """An operation argument has the wrong type (e.g. a literal where a parameter is required)."""


class DependencyError(CadforgeError, ValueError):
    """A feature refers to a feature that does not exist or comes later in the history."""


class SelectorError(CadforgeError, ValueError):
    """A topology selector resolved to nothing (or to the wrong kind of entity)."""


class BuildError(CadforgeError, RuntimeError):
    """The kernel failed to build a feature."""


class FormatError(CadforgeError, ValueError):
    """A feature tree, training IR or program text is malformed.

    Attributes:
        line: 1-based line number of the problem, when known.
        field: JSON path or IR field of the problem, when known.
    """

    def __init__(self, message: str, *, line: int | None = None, field: str | None = None):
        where = []
        if line is not None:
            where.append(f"line {line}")
        if field:
            where.append(f"field {field}")
        super().__init__(f"{', '.join(where)}: {message}" if where else message)
        self.line = line
        self.field = field


# release and its inputs --------------------------------------------------------------------------
class ReleaseError(CadforgeError):
    """Base class of the errors of a release: its folder, its state, its spec or its manifest."""


class ReleaseFolderError(ReleaseError, ValueError):
    """The output folder cannot hold this release (it holds something else)."""


class SpecMismatch(ReleaseError, ValueError):
    """The folder (or the store) holds a different release."""


class ManifestError(ReleaseError, ValueError):
    """The folder holds no readable dataset manifest."""


class ReleaseNotFound(ReleaseError, LookupError):
    """No release has this id."""


class SampleFailure(CadforgeError):
    """A candidate that does not become a sample; ``reason`` is its failure reason code."""

    def __init__(self, reason: str, message: str):
        super().__init__(message)
        self.reason = reason


class InputError(CadforgeError, ValueError):
    """A release, split or predictions file that cannot be evaluated (exit code 2)."""


class SandboxUnavailable(CadforgeError, RuntimeError):
    """The OS sandbox cannot run here (no bubblewrap, or the kernel refuses its namespaces)."""


# text enrichment ---------------------------------------------------------------------------------
class EnrichError(CadforgeError, ValueError):
    """Bad enrichment input: not a packaged release, no endpoint or model, bad settings."""


class TransientError(CadforgeError):
    """A request that may succeed if repeated (timeout, 429, 5xx, connection error, unreadable body)."""

    def __init__(self, message: str, kind: str, retry_after: float | None = None):
        super().__init__(message)
        self.kind, self.retry_after = kind, retry_after


class PermanentError(CadforgeError):
    """A request the endpoint refuses for good (wrong model, key or request)."""


class MalformedAnswer(CadforgeError, ValueError):
    """The answer's content is not a JSON object."""


# services ----------------------------------------------------------------------------------------
class BodyTooLarge(CadforgeError, ValueError):
    """A request body over the API's limit."""
