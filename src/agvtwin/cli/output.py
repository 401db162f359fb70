"""Terminal output shared by the commands."""

from __future__ import annotations

import os
import sys

from rich.console import Console

PIPE_WIDTH = 140


def console() -> Console:
    """A rich console; when stdout is not a terminal, wide enough that tables do not fold."""
    if sys.stdout.isatty() or "COLUMNS" in os.environ:
        return Console()
    return Console(width=PIPE_WIDTH)
