"""The rich console that long-running commands print to."""

from __future__ import annotations

import sys
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from rich.console import Console


def stdout_console(log_width: int = 160) -> Console:
    """A rich console on stdout: the terminal's width on a terminal, ``log_width`` columns otherwise.

    In a log file or a pipe rich falls back to 80 columns, which wraps a progress bar or a table
    into cramped cells; ``log_width`` keeps each on one full line.
    """
    from rich.console import Console

    return Console() if sys.stdout.isatty() else Console(width=log_width)
