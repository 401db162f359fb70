"""Running a study's runs: on a local process pool, or on a Dask distributed cluster, with the
results written as they come, so that an interrupted study resumes where it stopped.

``DIR/runs.jsonl`` holds one JSON line per finished run (its figures, or its ``error``); a
study started again with the same ``DIR`` skips the runs found there (failed ones too, unless
``retry_failed``). :func:`write_tables` turns the lines into ``runs.csv`` (one row per run,
the scalar columns) for spreadsheets and pandas.
"""

from __future__ import annotations

import csv
import json
import os
from collections.abc import Callable, Iterator
from concurrent.futures import ProcessPoolExecutor, as_completed
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from agvtwin.errors import ParameterError
from agvtwin.strict_json import dumps
from agvtwin.study.run import run_safely
from agvtwin.study.spec import Run

RESULTS = "runs.jsonl"
TABLE = "runs.csv"
SERIES = ("soc", "occupancy", "trace")
"""Row fields that are not table columns (series, arrays, tracebacks)."""


@dataclass
class Progress:
    """How far a study is: runs done (this time and before), failed, to do."""

    total: int
    done: int = 0
    failed: int = 0
    skipped: int = 0


def read_results(folder: Path) -> list[dict[str, Any]]:
    """The rows written so far (a line cut off by an interruption is ignored)."""
    path = folder / RESULTS
    if not path.is_file():
        return []
    rows = []
    for line in path.read_text().splitlines():
        try:
            rows.append(json.loads(line))
        except json.JSONDecodeError:
            continue  # the last line of a study killed while writing it
    return rows


def to_do(runs: list[Run], folder: Path, retry_failed: bool = False) -> list[Run]:
    """The runs with no row in ``folder`` yet (and, with ``retry_failed``, the failed)."""
    rows = read_results(folder)
    finished = {r["key"] for r in rows if not (retry_failed and r["error"])}
    return [r for r in runs if r.key not in finished]


def execute(
    runs: list[Run],
    folder: Path,
    workers: int | None = None,
    dask: str | None = None,
    retry_failed: bool = False,
    progress: Callable[[Progress, dict[str, Any] | None], None] | None = None,
) -> Progress:
    """Run what is left of ``runs``, appending each row to ``folder/runs.jsonl`` as it comes.

    Args:
        workers: processes of the local pool (default: the machine's cores); with ``dask``
            the workers of a local cluster.
        dask: ``None`` (a local process pool), ``"local"`` (a Dask ``LocalCluster`` on
            127.0.0.1) or a scheduler's address (``tcp://host:8786``).
        progress: told after each run (with its row) and once at the start (with None).
    """
    folder.mkdir(parents=True, exist_ok=True)
    left = to_do(runs, folder, retry_failed)
    state = Progress(total=len(runs), skipped=len(runs) - len(left))
    if progress is not None:
        progress(state, None)
    if not left:
        return state
    path = folder / RESULTS
    cut = path.is_file() and path.stat().st_size > 0 and _last_byte(path) != b"\n"
    with path.open("a") as out:
        if cut:  # the last line was cut short by an interruption: begin on a line of our own
            out.write("\n")
        rows = _on_dask(left, dask, workers) if dask is not None else _on_pool(left, workers)
        for row in rows:
            out.write(dumps(row, separators=(",", ":")) + "\n")
            out.flush()
            state.done += 1
            state.failed += row["error"] is not None
            if progress is not None:
                progress(state, row)
    return state


def _last_byte(path: Path) -> bytes:
    with path.open("rb") as f:
        f.seek(-1, os.SEEK_END)
        return f.read(1)


def _on_pool(runs: list[Run], workers: int | None) -> Iterator[dict[str, Any]]:
    workers = workers or os.cpu_count() or 1
    with ProcessPoolExecutor(max_workers=min(workers, len(runs))) as pool:
        futures = [pool.submit(run_safely, r) for r in runs]
        try:
            for future in as_completed(futures):
                yield future.result()
        finally:
            for future in futures:  # interrupted: the runs not started are not started
                future.cancel()


def _on_dask(runs: list[Run], address: str, workers: int | None) -> Iterator[dict[str, Any]]:
    try:
        from distributed import as_completed as dask_completed
    except ImportError as exc:
        raise ParameterError(
            "--dask needs Dask's distributed scheduler: pip install 'agvtwin[dask]'"
        ) from exc
    with _dask_client(address, workers) as client:
        futures = [client.submit(run_safely, r, pure=False) for r in runs]
        try:
            for future in dask_completed(futures):  # type: ignore[no-untyped-call]
                yield future.result()
        finally:
            client.cancel(futures)


@contextmanager
def _dask_client(address: str, workers: int | None) -> Iterator[Any]:
    from distributed import Client, LocalCluster

    if address == "local":
        cluster = LocalCluster(  # type: ignore[no-untyped-call]
            n_workers=workers or os.cpu_count() or 1, threads_per_worker=1, processes=True,
            host="127.0.0.1", dashboard_address=None,
        )  # fmt: skip
        try:
            with Client(cluster) as client:  # type: ignore[no-untyped-call]
                yield client
        finally:
            cluster.close()
        return
    try:
        client = Client(address, timeout=20)  # type: ignore[no-untyped-call]
    except OSError as exc:
        raise ParameterError(f"--dask {address}: no Dask scheduler answers there ({exc})") from exc
    try:
        yield client
    finally:
        client.close()  # type: ignore[no-untyped-call]


def write_tables(folder: Path, rows: list[dict[str, Any]]) -> Path:
    """``runs.csv``: one row per run, the scalar columns, in the order they first appear."""
    columns: list[str] = []
    for row in rows:
        columns += [c for c in row if c not in SERIES and c not in columns]
    path = folder / TABLE
    with path.open("w", newline="") as f:
        writer = csv.DictWriter(f, columns, extrasaction="ignore")
        writer.writeheader()
        for row in rows:
            writer.writerow(row)
    return path
