"""Command line of lvsim.

Exit codes: 0 success, 2 invalid input (one line on stderr naming the field or
option, no traceback), 1 the simulation failed (with the reason).
"""

from __future__ import annotations

import functools
import json
import math
import sys
from pathlib import Path
from typing import Annotated

import typer

from lvsim.params import Vehicle, VehicleError
from lvsim.scenarios import ForcePattern, LateralLoadTest, ScenarioError
from lvsim.simulation import SimulationError, SolverOptions, simulate, validate_rods

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,
    help="lvsim: railway air suspensions with leveling valves (dead zone, on-delay, rods).",
)

EXIT_INVALID = 2
EXIT_FAILED = 1


class InputError(ValueError):
    """A command-line input is invalid (exit code 2)."""


def _fail(message: str, code: int) -> None:
    typer.echo(f"lvsim: error: {message}", err=True)
    raise typer.Exit(code)


_LAZY_INPUT_ERRORS = (("lvsim.measured", "RecordError"), ("lvsim.fit", "FitError"))
"""Input error classes of modules the commands import lazily (exit code 2)."""


def _lazy_input_errors() -> tuple[type[BaseException], ...]:
    # a module that is not loaded cannot have raised its error: no import needed
    found = []
    for module, name in _LAZY_INPUT_ERRORS:
        mod = sys.modules.get(module)
        if mod is not None:
            found.append(getattr(mod, name))
    return tuple(found)


def handle_errors(func):
    """Turn user mistakes into exit code 2 and failed simulations into exit code 1."""

    @functools.wraps(func)
    def wrapper(*args, **kwargs):
        try:
            return func(*args, **kwargs)
        except (VehicleError, ScenarioError, InputError) as exc:
            _fail(str(exc), EXIT_INVALID)
        except SimulationError as exc:
            _fail(str(exc), EXIT_FAILED)
        except OSError as exc:
            _fail(f"{exc.strerror or exc}: {exc.filename or ''}".strip(), EXIT_INVALID)
        except Exception as exc:
            if isinstance(exc, _lazy_input_errors()):  # RecordError, FitError
                _fail(str(exc), EXIT_INVALID)
            raise

    return wrapper


def parse_rods(text: str) -> tuple[float, float, float, float]:
    """Parse ``E1,E2,E3,E4`` [mm]."""
    parts = [p.strip() for p in text.split(",")]
    if len(parts) != 4:
        raise InputError(
            f"--rods {text!r}: give four comma-separated offsets E1,E2,E3,E4 in mm, "
            "e.g. 4.9,0,0,4.9"
        )
    values = []
    for i, p in enumerate(parts, start=1):
        try:
            values.append(float(p))
        except ValueError:
            raise InputError(f"--rods: E{i} = {p!r} is not a number (mm)") from None
    try:
        return validate_rods(values)
    except ScenarioError as exc:
        raise InputError(f"--rods: {exc}") from None


def load_vehicle(path: Path | None) -> Vehicle:
    return Vehicle.default() if path is None else Vehicle.from_toml(path)


def _check_finite(name: str, value: float | None) -> None:
    if value is not None and not math.isfinite(value):
        raise InputError(f"{name} = {value}: must be a finite number")


def _positive(name: str, value: float | None) -> None:
    _check_finite(name, value)
    if value is not None and value <= 0.0:
        raise InputError(f"{name} = {value:g}: must be > 0")


VehicleOpt = Annotated[
    Path | None, typer.Option("--vehicle", help="vehicle TOML file (default: built-in vehicle)")
]
RodsOpt = Annotated[
    str, typer.Option("--rods", help="LV rod offsets E1,E2,E3,E4 at the lever tip [mm]")
]


@app.command()
@handle_errors
def run(
    vehicle: VehicleOpt = None,
    rods: RodsOpt = "0,0,0,0",
    peak_force: Annotated[
        float | None,
        typer.Option("--peak-force", help="peak lateral force [N], negative to the right"),
    ] = None,
    pattern: Annotated[
        Path | None,
        typer.Option("--pattern", help="force series CSV with columns time_s,lateral_force_n"),
    ] = None,
    duration: Annotated[float, typer.Option("--duration", help="simulated time [s]")] = 200.0,
    end_window: Annotated[
        float, typer.Option("--end-window", help="window of the end mean of dP [s]")
    ] = 10.0,
    out: Annotated[Path, typer.Option("--out", help="output folder")] = Path("lvsim-out"),
    csv: Annotated[bool, typer.Option("--csv", help="also write timeseries.csv")] = False,
    rtol: Annotated[float, typer.Option("--rtol", help="relative tolerance")] = 1e-6,
    output_step: Annotated[
        float, typer.Option("--output-step", help="time series sampling [s]")
    ] = 0.05,
    no_valves: Annotated[
        bool, typer.Option("--no-valves", help="keep every leveling valve closed")
    ] = False,
    quiet: Annotated[bool, typer.Option("--quiet", help="print nothing on success")] = False,
) -> None:
    """Simulate the stationary lateral-force test and write time series and summary."""
    rods_mm = parse_rods(rods)
    _check_finite("--peak-force", peak_force)
    _positive("--duration", duration)
    _positive("--end-window", end_window)
    veh = load_vehicle(vehicle)
    if pattern is not None:
        force_pattern = ForcePattern.from_csv(pattern)
        scenario = LateralLoadTest(
            peak_force=peak_force if peak_force is not None else force_pattern.peak_force,
            pattern=force_pattern,
            scale_pattern=peak_force is not None,
            duration=duration,
            end_window=end_window,
        )
    else:
        scenario = LateralLoadTest(
            peak_force=20e3 if peak_force is None else peak_force,
            duration=duration,
            end_window=end_window,
        )
    options = SolverOptions(rtol=rtol, output_step=output_step, valves_enabled=not no_valves)
    result = simulate(veh, scenario, rods_mm, options)
    summary = result.write(out, csv=csv)
    if not quiet:
        _print_summary(summary, out)


def _print_summary(summary: dict, out: Path) -> None:
    from rich.console import Console
    from rich.table import Table

    table = Table(title="lvsim run", show_header=True)
    table.add_column("quantity")
    table.add_column("bogie 1", justify="right")
    table.add_column("bogie 2", justify="right")
    for key, label in (
        ("dp_start_pa", "dP start (kPa)"),
        ("dp_peak_pa", "dP at peak (kPa)"),
        ("dp_end_pa", "dP end (kPa)"),
        ("variation_pa", "variation (kPa)"),
    ):
        v = summary[key]
        table.add_row(label, f"{v[0] / 1e3:.3f}", f"{v[1] / 1e3:.3f}")
    console = Console()
    console.print(table)
    console.print(
        f"rods {summary['rods_mm']} mm, e_LR = {summary['e_lr_deg']:.3f} deg, "
        f"e_diag = {summary['e_diag_deg']:.3f} deg; max roll {summary['max_roll_deg']:.3f} deg, "
        f"max lateral {summary['max_lateral_mm']:.1f} mm; valve openings "
        f"{summary['valve_openings']}; air from main tank "
        f"{summary['air_from_main_tank_kg'] * 1e3:.1f} g"
    )
    console.print(f"written: {out / 'timeseries.parquet'}, {out / 'summary.json'}")


@app.command("vehicle")
@handle_errors
def vehicle_cmd(
    write: Annotated[
        Path | None, typer.Option("--write", help="write the vehicle as TOML to this file")
    ] = None,
    vehicle: VehicleOpt = None,
    show: Annotated[bool, typer.Option("--show", help="print the vehicle as TOML")] = False,
) -> None:
    """Write the default (or a given) vehicle as an editable TOML file, or check one."""
    veh = load_vehicle(vehicle)
    if write is not None:
        veh.to_toml(write)
        typer.echo(f"written: {write}")
    if show or write is None:
        typer.echo(veh.to_toml(), nl=False)


@app.command("params")
def params_cmd(
    as_json: Annotated[bool, typer.Option("--json", help="machine-readable output")] = False,
) -> None:
    """List every vehicle parameter with its allowed range and unit."""
    fields = Vehicle.numeric_fields()
    default = Vehicle.default()
    if as_json:
        typer.echo(
            json.dumps(
                {
                    k: {"default": default.value(k), "lower": lo, "upper": hi, "doc": doc}
                    for k, (lo, hi, doc) in fields.items()
                },
                indent=2,
            )
        )
        return
    for name, (lo, hi, doc) in fields.items():
        typer.echo(f"{name:40s} {default.value(name):<12g} [{lo:g}, {hi:g}]  {doc}")


@app.command("sweep")
@handle_errors
def sweep_cmd(
    out: Annotated[Path, typer.Option("--out", help="output folder")],
    table3: Annotated[
        bool, typer.Option("--table3", help="the 11 rod conditions of seed Table 3")
    ] = False,
    random: Annotated[
        int | None, typer.Option("--random", help="N random rod settings within +-4.9 mm")
    ] = None,
    seed: Annotated[int, typer.Option("--seed", help="seed of the random draws")] = 0,
    cases: Annotated[
        Path | None,
        typer.Option(
            "--cases",
            help="case list CSV: case,e1_mm,e2_mm,e3_mm,e4_mm [,peak_force_n] "
            "[,vehicle parameters by dotted name]",
        ),
    ] = None,
    vehicle: VehicleOpt = None,
    peak_force: Annotated[
        float,
        typer.Option("--peak-force", help="peak lateral force of cases without their own [N]"),
    ] = 20000.0,
    workers: Annotated[
        int | None, typer.Option("--workers", help="local worker processes (default: all cores)")
    ] = None,
    scheduler: Annotated[
        str | None,
        typer.Option("--scheduler", help="run on a Dask cluster: scheduler tcp://host:port"),
    ] = None,
    resume: Annotated[
        bool, typer.Option("--resume", help="continue a sweep in --out: compute missing cases")
    ] = False,
    overwrite: Annotated[
        bool, typer.Option("--overwrite", help="discard an earlier sweep in --out")
    ] = False,
    duration: Annotated[float, typer.Option("--duration", help="simulated time [s]")] = 200.0,
    end_window: Annotated[
        float, typer.Option("--end-window", help="window of the end mean of dP [s]")
    ] = 10.0,
    chunk_size: Annotated[
        int | None, typer.Option("--chunk-size", help="cases per task (default: automatic)")
    ] = None,
    quiet: Annotated[bool, typer.Option("--quiet", help="no progress bar, no summary")] = False,
) -> None:
    """Simulate many rod settings; write DIR/cases.parquet and DIR/correlation.json.

    A failed case is recorded (status failed, with its message) and the sweep
    goes on; the exit code stays 0 and the summary counts the failures.
    """
    from lvsim import sweep

    if sum([table3, random is not None, cases is not None]) != 1:
        raise InputError("give exactly one of --table3, --random N or --cases FILE.csv")
    if workers is not None and scheduler is not None:
        raise InputError("--workers and --scheduler exclude each other: local or Dask, not both")
    if workers is not None and workers < 1:
        raise InputError(f"--workers = {workers}: must be >= 1")
    if chunk_size is not None and chunk_size < 1:
        raise InputError(f"--chunk-size = {chunk_size}: must be >= 1")
    _check_finite("--peak-force", peak_force)
    _positive("--duration", duration)
    _positive("--end-window", end_window)
    veh = load_vehicle(vehicle)
    try:
        if table3:
            table = sweep.table3_cases()
        elif random is not None:
            table = sweep.random_cases(random, seed=seed)
        else:
            table = sweep.read_cases_csv(cases)
        settings = sweep.SweepSettings(
            peak_force=peak_force, duration=duration, end_window=end_window
        )
        result = sweep.run_sweep(
            table,
            out,
            vehicle=veh,
            settings=settings,
            workers=workers,
            scheduler=scheduler,
            resume=resume,
            overwrite=overwrite,
            chunk_size=chunk_size,
            progress=not quiet,
        )
    except sweep.SweepError as exc:
        raise InputError(str(exc)) from None
    except sweep.SweepRunError as exc:
        _fail(str(exc), EXIT_FAILED)
    if not quiet:
        _print_sweep(result)


def _print_sweep(result) -> None:
    from rich.console import Console
    from rich.table import Table

    table = Table(title="lvsim sweep: variation of dP against the rod indicators")
    for col in ("bogie", "r(e_diag)", "r(e_LR)", "slope (kPa/deg)", "cases"):
        table.add_column(col, justify="right")

    def fmt(x, scale=1.0, spec="+.3f"):
        return "n/a" if x is None else format(x * scale, spec)

    for b in (1, 2):
        c = result.correlation[f"bogie_{b}"]
        table.add_row(
            str(b),
            fmt(c["r_e_diag"]),
            fmt(c["r_e_lr"]),
            fmt(c["slope_pa_per_deg"], 1e-3, "+.2f"),
            str(c["n_cases"]),
        )
    console = Console()
    console.print(table)
    n = len(result.table)
    console.print(
        f"{n} cases, {n - result.n_failed} ok, {result.n_failed} failed; "
        f"{result.n_computed} computed now in {result.wall_time_s:.1f} s"
    )
    if result.n_failed:
        first = result.table[result.table["status"] != "ok"].iloc[0]
        console.print(f"first failure: case {first['case']}: {first['message']}")
    console.print(
        f"written: {result.out_dir / 'cases.parquet'}, {result.out_dir / 'correlation.json'}"
    )


@app.command("paper")
@handle_errors
def paper_cmd(
    out: Annotated[Path, typer.Option("--out", help="output folder")],
    quick: Annotated[
        bool, typer.Option("--quick", help="reduced study for smoke tests (under a minute)")
    ] = False,
    vehicle: VehicleOpt = None,
    mc_cases: Annotated[
        int | None,
        typer.Option("--mc-cases", help="Monte Carlo cases (default 1000, quick 40)"),
    ] = None,
    seed: Annotated[int, typer.Option("--seed", help="seed of the Monte Carlo draws")] = 0,
    workers: Annotated[
        int | None, typer.Option("--workers", help="local worker processes (default: all cores)")
    ] = None,
    quiet: Annotated[bool, typer.Option("--quiet", help="no progress bars, no summary")] = False,
) -> None:
    """Run the seed paper's study: Fig. 4, 5, 8, a Monte Carlo, and DIR/report.html."""
    import dataclasses

    from lvsim import paper, sweep

    if mc_cases is not None and mc_cases < 2:
        raise InputError(f"--mc-cases = {mc_cases}: must be >= 2")
    if seed < 0:
        raise InputError(f"--seed = {seed}: must be >= 0")
    if workers is not None and workers < 1:
        raise InputError(f"--workers = {workers}: must be >= 1")
    veh = load_vehicle(vehicle)
    plan = paper.PaperPlan.quick(seed) if quick else paper.PaperPlan(seed=seed)
    if mc_cases is not None:
        plan = dataclasses.replace(plan, montecarlo_cases=mc_cases)
    try:
        study = paper.run_paper_study(
            out, vehicle=veh, plan=plan, workers=workers, progress=not quiet
        )
    except sweep.SweepError as exc:
        raise InputError(str(exc)) from None
    if quiet:
        return
    from rich.console import Console

    console = Console()
    for f in study.findings:
        console.print(f"[bold]{f.key}[/bold]: {f.verdict}. {f.lvsim}", highlight=False)
    console.print(
        f"written: {out / 'report.html'} and {len(study.files) - 1} more files; "
        f"{study.timings_s.get('total', 0.0):.1f} s"
    )


@app.command("fmu")
@handle_errors
def fmu_cmd(
    out: Annotated[Path, typer.Option("--out", help="FMU file to write (.fmu)")] = Path(
        "lvsim_suspension.fmu"
    ),
    vehicle: VehicleOpt = None,
    rods: RodsOpt = "0,0,0,0",
    quiet: Annotated[bool, typer.Option("--quiet", help="print nothing on success")] = False,
) -> None:
    """Build an FMI 2.0 co-simulation FMU of the four air-spring corners (docs/fmu.md)."""
    rods_mm = parse_rods(rods)
    if out.suffix.lower() != ".fmu":
        raise InputError(f"--out {out}: the FMU file name must end in .fmu")
    veh = load_vehicle(vehicle)
    from lvsim.fmu import FmuBuildError, build_fmu

    try:
        path = build_fmu(out, veh, rods_mm)
    except FmuBuildError as exc:
        _fail(str(exc), EXIT_FAILED)
    if not quiet:
        typer.echo(
            f"written: {path} (FMI 2.0 co-simulation; vehicle {veh.name!r}, rods {list(rods_mm)} "
            "mm; the host needs Python with lvsim installed)"
        )


def main() -> None:
    """Console-script entry point."""
    try:
        app()
    except KeyboardInterrupt:
        typer.echo("lvsim: interrupted", err=True)
        sys.exit(130)


if __name__ == "__main__":
    main()
