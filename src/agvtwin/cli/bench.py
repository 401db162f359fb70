"""``agvtwin bench ...``: benchmark commands that print a table and write JSON or CSV."""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Annotated

import typer
from rich.progress import Progress, TextColumn
from rich.table import Table

from agvtwin.bench import lorr as bench_lorr
from agvtwin.bench import mapf
from agvtwin.bench import sim as bench_sim
from agvtwin.bench.data import shared_dir
from agvtwin.bench.floor import GOAL_RATIO, as_rows, run_floor_bench
from agvtwin.bench.machine import describe_machine, machine_info
from agvtwin.cli.output import console as make_console
from agvtwin.cli.output import step_progress
from agvtwin.errors import ExportError, ParameterError
from agvtwin.planning import PLANNERS
from agvtwin.planning.assign import ASSIGNERS
from agvtwin.planning.lifelong import STEP_PLANNERS
from agvtwin.planning.lorr import read_lorr
from agvtwin.strict_json import dumps

app = typer.Typer(
    help="Measure speed and quality on public maps and benchmarks (../shared by default, or "
    "$AGVTWIN_SHARED).",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)

AWS_MAP = "maps/aws_small_warehouse/002/map.yaml"


def _fleet_sizes(agvs: str) -> list[int]:
    """The fleet sizes of an ``--agvs 10,100,1000`` option."""
    try:
        return [int(a) for a in agvs.split(",") if a.strip()]
    except ValueError as exc:
        raise ParameterError(
            f"--agvs takes whole numbers separated by commas, got {agvs!r}"
        ) from exc


def write_rows(path: Path, rows: list[dict[str, object]], meta: dict[str, object]) -> None:
    """Results as JSON (with the machine) or CSV, by the file's suffix."""
    if path.suffix.lower() == ".csv":
        with open(path, "w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=list(rows[0]))
            writer.writeheader()
            writer.writerows(rows)
    elif path.suffix.lower() == ".json":
        path.write_text(dumps({"machine": meta, "results": rows}, indent=2) + "\n")
    else:
        raise ExportError(f"{path}: benchmark results are written as .json or .csv")


@app.command("floor")
def floor_bench(
    aws_map: Annotated[
        Path | None,
        typer.Option(
            help=f"The AWS warehouse map YAML (default: SHARED/{AWS_MAP}; skipped when missing).",
            show_default=False,
        ),
    ] = None,
    size: Annotated[int, typer.Option(help="Side in pixels of the generated map.")] = 8000,
    repeat: Annotated[int, typer.Option(help="Runs per map; the best is reported.")] = 5,
    out: Annotated[
        Path | None,
        typer.Option(
            help="Also write the figures: .json (with the machine) or .csv.", show_default=False
        ),
    ] = None,
) -> None:
    """Time reading, zoning and graph building against a raw numpy.fromfile of the same file."""
    if size < 100 or repeat < 1:
        raise ParameterError("--size must be at least 100 pixels and --repeat at least 1")
    console = make_console()
    console.print(f"machine: {describe_machine()}")
    aws_map = aws_map if aws_map is not None else shared_dir() / AWS_MAP
    found = aws_map if aws_map.is_file() else None
    if found is None:
        console.print(f"[yellow]{aws_map} not found: benchmarking the generated map only[/]")
    with console.status("benchmarking ..."):
        results = run_floor_bench(found, size, repeat)
    table = Table(title=f"agvtwin bench floor (best of {repeat}, milliseconds)")
    for col in (
        "map",
        "pixels",
        "zones",
        "raw read",
        "read",
        "zone",
        "components",
        "graph",
        "total",
        f"total / raw (goal <= {GOAL_RATIO:g})",
    ):
        table.add_column(col, justify="left" if col in ("map", "pixels") else "right")
    for r in results:
        table.add_row(
            r.name,
            r.pixels,
            f"{r.zones} ({r.zone_size:g} m)",
            f"{r.raw_read_ms:.1f}",
            f"{r.read_ms:.1f}",
            f"{r.zone_ms:.1f}",
            f"{r.components_ms:.1f}",
            f"{r.graph_ms:.1f}",
            f"{r.total_ms:.1f}",
            f"{r.ratio:.2f}",
        )
    console.print(table)
    if out is not None:
        write_rows(out, as_rows(results), dict(machine_info()))
        console.print(f"written {out}")


@app.command("mapf")
def mapf_bench(
    suite: Annotated[
        str, typer.Option(help="Suite: default (89 instances), light (52), quick (6), smoke (1).")
    ] = "default",
    planners: Annotated[
        str, typer.Option(help=f"Comma-separated planners ({', '.join(PLANNERS)}).")
    ] = "lacam,paper",
    time_limit: Annotated[float, typer.Option(help="Seconds per instance.")] = 10.0,
    seed: Annotated[int, typer.Option(help="Planner seed.")] = 0,
    out: Annotated[
        Path | None,
        typer.Option(
            help="Also write every run: .json (with the machine) or .csv.", show_default=False
        ),
    ] = None,
) -> None:
    """Run planners over MovingAI maps and scenarios from SHARED/benchmarks/movingai."""
    if suite not in mapf.SUITES:
        raise ParameterError(f"unknown suite {suite!r}; choose one of {', '.join(mapf.SUITES)}")
    chosen = [p.strip() for p in planners.split(",") if p.strip()]
    unknown = [p for p in chosen if p not in PLANNERS]
    if unknown or not chosen:
        raise ParameterError(f"unknown planner(s) {unknown}; choose from {', '.join(PLANNERS)}")
    if not time_limit > 0:
        raise ParameterError(f"--time-limit must be > 0 seconds, got {time_limit}")
    shared = shared_dir()
    if not (shared / "benchmarks" / "movingai").is_dir():
        raise ParameterError(f"{shared}/benchmarks/movingai not found; set $AGVTWIN_SHARED")
    cases = mapf.SUITES[suite]()
    console = make_console()
    console.print(f"machine: {describe_machine()}")
    runs: list[mapf.Run] = []
    with Progress(
        *Progress.get_default_columns(), TextColumn("{task.fields[now]}"), console=console
    ) as progress:
        task = progress.add_task("mapf", total=len(cases) * len(chosen), now="")
        for run in mapf.run_suite(shared, cases, chosen, time_limit, seed):
            runs.append(run)
            progress.update(task, advance=1, now=f"{run.planner} {run.scen_name} N={run.agents}")
    table = Table(title=f"agvtwin bench mapf ({suite}, {time_limit:g} s per instance)")
    for col in (
        "planner",
        "map",
        "N",
        "instances",
        "success",
        "deadlocks",
        "first (mean)",
        "first (max)",
        "SoC / LB",
        "makespan / LB",
    ):
        table.add_column(col, justify="left" if col in ("planner", "map") else "right")
    for row in mapf.summarise(runs):
        table.add_row(
            row.planner,
            row.map_name,
            str(row.agents),
            str(row.instances),
            f"{100 * row.success:.0f} %",
            f"{100 * row.deadlock_share:.0f} %",
            f"{row.first_mean_s:.3f} s",
            f"{row.first_max_s:.3f} s",
            f"{row.soc_ratio:.3f}",
            f"{row.makespan_ratio:.3f}",
        )
    console.print(table)
    if out is not None:
        write_rows(out, mapf.as_dicts(runs), dict(machine_info()))
        console.print(f"written {out}")


@app.command("cli")
def cli_bench(
    suite: Annotated[
        str, typer.Option(help="MAPF suite for agvtwin plan: default (89), quick (6), smoke (1).")
    ] = "default",
    time_limit: Annotated[float, typer.Option(help="agvtwin plan --time-limit.")] = 10.0,
    planner: Annotated[str, typer.Option(help="agvtwin plan --planner.")] = "lacam",
    out: Annotated[
        Path | None,
        typer.Option(
            help="Also write the figures: .json (with the machine) or .csv.", show_default=False
        ),
    ] = None,
) -> None:
    """The command as a user runs it, process start included: agvtwin --help (best of 5),
    agvtwin floor on a 64-megapixel map against reading its bytes, and agvtwin plan on every
    instance of a MAPF suite against its time limit (goals: under 0.5 s, within 3x, within
    the limit + 0.2 s)."""
    import tempfile

    from agvtwin.bench import startup

    if suite not in mapf.SUITES:
        raise ParameterError(f"unknown suite {suite!r}; choose one of {', '.join(mapf.SUITES)}")
    if planner not in PLANNERS:
        raise ParameterError(f"unknown planner {planner!r}; choose from {', '.join(PLANNERS)}")
    if not time_limit > 0:
        raise ParameterError(f"--time-limit must be > 0 seconds, got {time_limit}")
    shared = shared_dir()
    console = make_console()
    console.print(f"machine: {describe_machine()}")
    rows: list[dict[str, object]] = []  # what, seconds, goal, met, note

    def row(what: str, seconds: float, goal: str, met: bool, note: str = "") -> None:
        rows.append({"what": what, "seconds": round(seconds, 3), "goal": goal, "met": met,
                     "note": note})  # fmt: skip

    for args in (("--help",), ("floor", "--help")):
        seconds = startup.best_of(5, startup.agvtwin(*args))
        row(f"agvtwin {' '.join(args)}", seconds, "< 0.5 s (best of 5)", seconds < 0.5)
        console.print(f"agvtwin {' '.join(args)}: {seconds:.3f} s (best of 5)")
    with tempfile.TemporaryDirectory(prefix="agvtwin-bench-") as tmp:
        f = startup.floor_figures(Path(tmp))
    row(
        f"agvtwin floor ({f.pixels} px)",
        f.floor_s,
        "<= 3x reading its bytes",
        f.ratio <= 3.0,
        f"reading its bytes {f.read_bytes_s:.3f} s: {f.ratio:.2f}x",
    )
    console.print(f"agvtwin floor on {f.pixels} px: {f.floor_s:.3f} s, reading its bytes "
                  f"{f.read_bytes_s:.3f} s: {f.ratio:.2f}x")  # fmt: skip
    cases = mapf.SUITES[suite]()
    with Progress(
        *Progress.get_default_columns(), TextColumn("{task.fields[now]}"), console=console
    ) as progress:
        task = progress.add_task("agvtwin plan", total=len(cases), now="")

        def done(run: startup.PlanFigures) -> None:
            progress.update(task, advance=1,
                            now=f"{run.scen_name} N={run.agents}: {run.wall_s:.2f} s")  # fmt: skip

        runs = startup.plan_figures(shared, cases, time_limit, planner, done)
    worst = max(runs, key=lambda r: r.wall_s)
    over = [r for r in runs if not r.within]
    limit = f"<= {time_limit + startup.SLACK:g} s"
    row(
        f"agvtwin plan --time-limit {time_limit:g}, slowest of {len(runs)} ({suite})",
        worst.wall_s,
        limit,
        not over,
        f"{worst.scen_name} N={worst.agents}; {len(over)} over",
    )
    table = Table(title="agvtwin bench cli (whole processes)")
    for col in ("what", "seconds", "goal", "met"):
        table.add_column(col, justify="left" if col == "what" else "right")
    for shown in rows:
        table.add_row(
            str(shown["what"]),
            f"{shown['seconds']}",
            str(shown["goal"]),
            "yes" if shown["met"] else "no",
        )
    console.print(table)
    if over:
        console.print("over the limit: " + ", ".join(
            f"{r.scen_name} N={r.agents} {r.wall_s:.2f} s" for r in over))  # fmt: skip
    if out is not None:
        for r in runs:
            row(f"agvtwin plan {r.scen_name} N={r.agents}", r.wall_s, limit, r.within)
        write_rows(out, rows, dict(machine_info()))
        console.print(f"written {out}")


@app.command("lorr")
def lorr_bench(
    large: Annotated[
        bool, typer.Option("--large", help="Also WAREHOUSE and SORTATION (10,000 AGVs each).")
    ] = False,
    planners: Annotated[
        str, typer.Option(help=f"Comma-separated step planners ({', '.join(STEP_PLANNERS)}).")
    ] = "epibt,paper",
    assign: Annotated[str, typer.Option(help="Task assignment: matching or greedy.")] = (
        "matching"
    ),
    steps: Annotated[
        int | None,
        typer.Option(
            help="Steps per instance (default: simulation_time.json).", show_default=False
        ),
    ] = None,
    step_time: Annotated[float, typer.Option(help="Planning budget per step, seconds.")] = 1.0,
    only: Annotated[
        str | None,
        typer.Option(
            help="Only instances whose name contains this (e.g. RANDOM-03).", show_default=False
        ),
    ] = None,
    seed: Annotated[int, typer.Option(help="Planner seed.")] = 0,
    out: Annotated[
        Path | None,
        typer.Option(
            help="Also write the figures: .json (with the machine) or .csv.", show_default=False
        ),
    ] = None,
) -> None:
    """Run lifelong planning on the LoRR 2024 instances in SHARED/benchmarks/lorr2024."""
    chosen = [p.strip() for p in planners.split(",") if p.strip()]
    unknown = [p for p in chosen if p not in STEP_PLANNERS]
    if unknown or not chosen:
        raise ParameterError(
            f"unknown planner(s) {unknown}; choose from {', '.join(STEP_PLANNERS)}"
        )
    if assign not in ASSIGNERS:
        raise ParameterError(f"unknown --assign {assign!r}; choose {', '.join(ASSIGNERS)}")
    if steps is not None and steps < 1:
        raise ParameterError(f"--steps must be at least 1, got {steps}")
    if not step_time > 0:
        raise ParameterError(f"--step-time must be > 0 seconds, got {step_time}")
    shared = shared_dir()
    paths = [p for p in bench_lorr.instances(shared, large) if only is None or only in p.stem]
    missing = [p for p in paths if not p.is_file()]
    if missing or not paths:
        raise ParameterError(
            f"{missing[0] if missing else 'no instance matches --only'}: not found; "
            "set $AGVTWIN_SHARED to the folder with benchmarks/lorr2024"
        )
    console = make_console()
    console.print(f"machine: {describe_machine()}")
    runs: list[bench_lorr.LorrRun] = []
    for path in paths:
        inst = read_lorr(path, steps=steps)
        for name in chosen:
            description = f"{inst.name} {name}, {inst.team_size} AGVs"
            with step_progress(console, description, inst.steps) as update:
                runs.append(
                    bench_lorr.run_instance(
                        inst, name, assign, step_time, seed, lambda s, f: update(s, f"{f} tasks")
                    )
                )
    table = Table(
        title=f"agvtwin bench lorr ({step_time:g} s per step, {assign} assignment; busy: AGVs "
        "that may hold a task at once; late: timeout steps, in which every AGV waited, one per "
        "full step time a plan ran over; held: tasks in the last fifth of the steps over those "
        "in the second, near 0 when the floor jammed)",
    )
    for col in ("instance", "planner", "AGVs (busy)", "steps", "tasks", "tasks/step", "best",
                "ratio", "ms/step med/p99/max", "late", "escapes", "deadlocks",
                "held"):  # fmt: skip
        table.add_column(col, justify="left" if col in ("instance", "planner") else "right")
    for r in runs:
        table.add_row(
            r.instance, r.planner, f"{r.agents} ({r.active})", str(r.steps), str(r.tasks),
            f"{r.throughput:.3f}", f"{r.best_known:.2f}", f"{100 * r.ratio:.0f} %",
            f"{r.median_ms:.0f} / {r.p99_ms:.0f} / {r.max_ms:.0f}",
            str(r.timeouts), str(r.escapes), str(r.deadlocks), f"{r.held:.2f}",
        )  # fmt: skip
    console.print(table)
    if out is not None:
        write_rows(out, bench_lorr.as_dicts(runs), dict(machine_info()))
        console.print(f"written {out}")


@app.command("sim")
def sim_bench(
    agvs: Annotated[
        str, typer.Option(help="Comma-separated fleet sizes on the generated floor.")
    ] = "10,100,1000",
    duration: Annotated[float, typer.Option(help="Simulated seconds per run.")] = 300.0,
    seed: Annotated[int, typer.Option(help="Seed of floor stations, fleet and missions.")] = 0,
    out: Annotated[
        Path | None,
        typer.Option(
            help="Also write the figures: .json (with the machine) or .csv.", show_default=False
        ),
    ] = None,
) -> None:
    """Real-time factor of the physical layer and of the whole stack (200 x 200 zones)."""
    sizes = _fleet_sizes(agvs)
    if not sizes or min(sizes) < 1:
        raise ParameterError(f"--agvs needs fleet sizes of at least 1, got {agvs!r}")
    if not duration > 0:
        raise ParameterError(f"--duration must be > 0 seconds, got {duration}")
    console = make_console()
    console.print(f"machine: {describe_machine()}")
    runs: list[bench_sim.SimRun] = []
    bench_sim.warm_up()
    for n in sizes:
        runs.append(bench_sim.physical_only(n, duration, seed=seed))
        description = f"whole stack, {n} AGVs"
        with step_progress(console, description, int(duration), unit="simulated seconds") as up:
            runs.append(bench_sim.whole_stack(n, duration, seed, lambda t: up(int(t), "")))
    table = Table(
        title=f"agvtwin bench sim ({bench_sim.SIZE} x {bench_sim.SIZE} zones of 1 m, dt 0.1 s, "
        f"{duration:g} s simulated; goal: whole stack with 1,000 AGVs >= 100x real time)"
    )
    for col in ("part", "AGVs", "wall s", "x real time", "missions", "collisions", "deadlocks"):
        table.add_column(col, justify="left" if col == "part" else "right")
    for r in runs:
        table.add_row(
            r.part, str(r.agvs), f"{r.wall_seconds:.2f}", f"{r.real_time_factor:.0f}",
            *("-" if x is None else str(x) for x in (r.missions_completed, r.collisions,
                                                      r.deadlocks)),
        )  # fmt: skip
    console.print(table)
    if out is not None:
        write_rows(out, bench_sim.as_dicts(runs), dict(machine_info()))
        console.print(f"written {out}")


@app.command("gui")
def gui_bench(
    agvs: Annotated[str, typer.Option(help="Comma-separated fleet sizes.")] = "50,500",
    seconds: Annotated[float, typer.Option(help="Seconds to watch the page per fleet.")] = 10.0,
    out: Annotated[
        Path | None,
        typer.Option(
            help="Also write the figures: .json (with the machine) or .csv.", show_default=False
        ),
    ] = None,
) -> None:
    """Frames per second of the page in headless Chromium with a live fleet (goal: 60 with
    500 AGVs), the time each drawing takes, and the stream's rate and size."""
    from agvtwin.bench import gui as bench_gui

    sizes = _fleet_sizes(agvs)
    if not sizes or min(sizes) < 1 or not seconds > 0:
        raise ParameterError("--agvs needs fleet sizes of at least 1 and --seconds > 0")
    console = make_console()
    console.print(f"machine: {describe_machine()}")
    rows = []
    for n in sizes:
        console.print(f"{n} AGVs: serving, opening the page, watching for {seconds:g} s ...")
        rows.append(bench_gui.measure(n, seconds))
    table = Table(title="agvtwin bench gui (headless Chromium, software rendering; goal: 60 fps "
                        "with 500 AGVs)")  # fmt: skip
    heads = ("AGVs", "fps", "frame p95 ms", "draw mean ms", "draw p95 ms", "stream Hz",
             "kB per frame", "twin x real time")  # fmt: skip
    for col in heads:
        table.add_column(col, justify="right")
    for r in rows:
        table.add_row(*(str(r[k]) for k in ("agvs", "fps", "frame_ms_p95", "draw_ms_mean",
                                            "draw_ms_p95", "stream_hz", "stream_kb_per_frame",
                                            "twin_speed")))  # fmt: skip
    console.print(table)
    if out is not None:
        write_rows(out, rows, dict(machine_info()))
        console.print(f"written {out}")


@app.command("vda5050")
def vda5050_bench(
    agvs: Annotated[int, typer.Option(help="Simulated AGVs (agvtwin agv-sim).")] = 200,
    seconds: Annotated[float, typer.Option(help="Seconds to measure (a soak: 1800).")] = 20.0,
    processes: Annotated[
        int | None,
        typer.Option(
            help="agv-sim processes the AGVs are spread over (default: one per 250).",
            show_default=False,
        ),
    ] = None,
    scenario: Annotated[
        str | None,
        typer.Option(
            help="The floor (scenario name or file; default: the example factory up to 200 "
            "AGVs, a generated warehouse large enough for more).",
            show_default=False,
        ),
    ] = None,
    out: Annotated[
        Path | None,
        typer.Option(
            help="Also write the figures: .json (with the machine) or .csv.", show_default=False
        ),
    ] = None,
) -> None:
    """States per second the live twin (serve --vda5050's master) takes in over a local
    Mosquitto from AGVs driving its orders, the delay from each AGV's state to the twin, the
    states lost and the master's memory (goals: 200 AGVs, p99 under 50 ms; 1,000 AGVs in a
    30-minute soak, p99 under 100 ms, nothing lost, memory flat)."""
    from agvtwin.bench import vda5050 as bench_vda

    if agvs < 1 or not seconds > 0 or (processes is not None and processes < 1):
        raise ParameterError("--agvs and --processes must be at least 1 and --seconds > 0")
    console = make_console()
    console.print(f"machine: {describe_machine()}")
    console.print(f"{agvs} AGVs over a local Mosquitto: bringing them up, then {seconds:g} s ...")
    last = [0.0]

    def report(done: float, sample: dict[str, object]) -> None:
        if done - last[0] >= 60.0 or done >= seconds - 1e-6:  # a line a minute on a soak
            last[0] = done
            console.print(f"  {done:6.0f} s: {sample['states']} states, p99 of the last "
                          f"{bench_vda.SAMPLE_EVERY:g} s {sample['delay_ms_p99']} ms, "
                          f"memory {sample['rss_mib']} MiB")  # fmt: skip

    row = bench_vda.measure(agvs, seconds, scenario=scenario, processes=processes,
                            progress=report)  # fmt: skip
    table = Table(title="agvtwin bench vda5050 (state 1 Hz + visualization 10 Hz per AGV; "
                        "goals: 200 AGVs p99 < 50 ms, 1,000 AGVs p99 < 100 ms)")  # fmt: skip
    columns = {"agvs": "AGVs", "processes": "agv-sim processes", "states_per_second": "states/s",
               "states_lost": "states lost", "delay_ms_median": "delay median ms",
               "delay_ms_p99": "delay p99 ms", "delay_ms_max": "delay max ms",
               "orders_per_second": "orders/s", "delivered": "delivered",
               "agvs_in_twin": "AGVs in twin", "refused": "refused",
               "contradicting": "contradicting", "rss_mib_first": "memory first MiB",
               "rss_mib_last": "memory last MiB"}  # fmt: skip
    for title in columns.values():
        table.add_column(title, justify="right")
    table.add_row(*(str(row[k]) for k in columns))
    console.print(table)
    if out is not None and out.suffix.lower() == ".csv":
        row.pop("samples")  # one row of figures; JSON keeps the readings every 10 s too
    if out is not None:
        write_rows(out, [row], dict(machine_info()))
        console.print(f"written {out}")
