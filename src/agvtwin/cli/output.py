"""Terminal output shared by the commands."""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager

from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

PIPE_WIDTH = 140
StepUpdate = Callable[[int, str], None]
"""``update(completed_steps, what_is_done)``."""


def console() -> Console:
    """A rich console; when stdout is not a terminal, wide enough that tables do not fold."""
    if sys.stdout.isatty() or "COLUMNS" in os.environ:
        return Console()
    return Console(width=PIPE_WIDTH)


class StepLog:
    """Progress of a long run as plain lines, for output that is not a terminal.

    A rich progress bar prints nothing to a file until it stops, so a benchmark run with
    ``nohup`` or in CI would look dead for an hour; this prints one line every ``every``
    seconds instead: where the run is, what it has done and how fast it goes.
    """

    def __init__(
        self, out: Console, description: str, total: int, every: float = 30.0, unit: str = "steps"
    ) -> None:
        self.out = out
        self.unit = unit
        self.description = description
        self.total = total
        self.every = every
        self.start = time.monotonic()
        self.last = self.start

    def update(self, completed: int, done: str) -> None:
        """Record progress; print a line when ``every`` seconds passed or the run is over."""
        now = time.monotonic()
        if now - self.last < self.every and completed < self.total:
            return
        self.last = now
        rate = (now - self.start) / max(completed, 1)
        left = rate * (self.total - completed)
        self.out.print(
            f"{self.description}: {completed}/{self.total} {self.unit}, {done}, "
            f"{rate:.2f} s per {self.unit.rstrip('s')}, about {left / 60:.0f} min left",
            highlight=False,
        )


@contextmanager
def step_progress(
    out: Console, description: str, total: int, unit: str = "steps"
) -> Iterator[StepUpdate]:
    """A progress display of a run of ``total`` steps: ``update(completed, done_text)``.

    A bar with the time left on a terminal, a line every 30 s otherwise (see :class:`StepLog`).
    """
    if not out.is_terminal:
        yield StepLog(out, description, total, unit=unit).update
        return
    columns = (TextColumn("{task.description}"), BarColumn(), TextColumn("{task.fields[done]}"),
               TimeRemainingColumn())  # fmt: skip
    with Progress(*columns, console=out, transient=True) as bar:
        task = bar.add_task(description, total=total, done="")
        yield lambda completed, done: bar.update(task, completed=completed, done=done)
