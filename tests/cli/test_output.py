"""Progress output when stdout is not a terminal."""

from __future__ import annotations

import io

from rich.console import Console

from agvtwin.cli.output import step_progress


def test_progress_to_a_file_prints_plain_lines_with_the_time_left() -> None:
    buffer = io.StringIO()
    out = Console(file=buffer, width=200)
    assert not out.is_terminal
    with step_progress(out, "RANDOM-01 epibt", 10) as update:
        for s in range(1, 11):
            update(s, f"{s} tasks")
    lines = buffer.getvalue().splitlines()
    assert lines[-1].startswith("RANDOM-01 epibt: 10/10 steps, 10 tasks,")
    assert "min left" in lines[-1]
    assert len(lines) == 1  # within 30 s only the last step prints
