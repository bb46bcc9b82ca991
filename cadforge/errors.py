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
