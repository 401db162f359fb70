"""``agvtwin experiment``: a what-if study (scenarios x planners x fleet sizes x parameters x
seeds) run on a process pool or a Dask cluster, with a report."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

from agvtwin.bench.machine import describe_machine
from agvtwin.cli.output import console as make_console
from agvtwin.errors import ParameterError
from agvtwin.study.execute import Progress as StudyProgress
from agvtwin.study.execute import execute, read_results, write_tables
from agvtwin.study.report import write_report
from agvtwin.study.spec import expand, load_study


def experiment_command(
    study_file: Annotated[Path, typer.Argument(metavar="STUDY", help="The study file (YAML).")],
    out: Annotated[
        Path, typer.Option("--out", "-o", help="Folder for the runs, tables and report.")
    ],
    workers: Annotated[
        int | None,
        typer.Option(
            help="Processes running at once (default: the machine's cores).", show_default=False
        ),
    ] = None,
    dask: Annotated[
        str | None,
        typer.Option(
            help="Run on Dask: 'local' (a LocalCluster of --workers processes) or a scheduler "
            "address (tcp://HOST:8786); needs agvtwin\\[dask].",
            show_default=False,
        ),
    ] = None,
    retry_failed: Annotated[
        bool, typer.Option(help="Run again the runs that failed before (resumed study).")
    ] = False,
) -> None:
    """Run a what-if study: every combination of its scenarios, planners, fleet sizes,
    parameter values and seeds, written as it comes (started again, it resumes), then the
    tables and a report with plots."""  # fmt: skip
    if workers is not None and workers < 1:
        raise ParameterError(f"--workers must be at least 1, got {workers}")
    if out.exists() and not out.is_dir():
        raise ParameterError(f"--out {out}: a file is there; name a folder")
    study = load_study(study_file)
    runs = expand(study, study_file.parent)
    console = make_console()
    where = f"Dask ({dask})" if dask else f"{workers or 'all'} local processes"
    console.print(f"{study.name}: {len(runs)} runs on {where}; results in {out}/")
    t0 = time.perf_counter()
    columns = (TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
               TextColumn("{task.fields[failed]} failed"), TimeRemainingColumn())  # fmt: skip
    with Progress(*columns, console=console, disable=not console.is_terminal) as bar:
        task = bar.add_task(study.name, total=len(runs), failed=0)

        def show(state: StudyProgress, row: dict[str, Any] | None) -> None:
            bar.update(task, completed=state.skipped + state.done, failed=state.failed)
            if row is None and state.skipped:
                console.print(f"resuming: {state.skipped} runs done before are kept")
            elif row is not None and row["error"] is not None:
                console.print(f"[red]failed[/red] {row['key']}: {row['error']}")
            elif row is not None and not console.is_terminal:
                console.print(f"{state.skipped + state.done}/{state.total} {row['key']}: "
                              f"{row['throughput_per_hour']:.1f} missions/h")  # fmt: skip

        state = execute(runs, out, workers, dask, retry_failed, show)
    wall = time.perf_counter() - t0
    keys = {r.key for r in runs}
    rows = [r for r in read_results(out) if r["key"] in keys]
    table = write_tables(out, rows)
    report = write_report(study, rows, out, describe_machine(), wall)
    console.print(f"{state.done} runs this time ({state.failed} failed), {state.skipped} kept; "
                  f"{wall:.0f} s. Table: {table}; report: {report}")  # fmt: skip
