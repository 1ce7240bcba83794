"""Command line of lvsim.

Exit codes: 0 success, 2 invalid input (one line on stderr naming the field or
option, no traceback), 1 the simulation failed or the results could not be
written (with the reason, naming the file).

Every command that takes a vehicle takes ``--vehicle NAME|FILE.toml``: a
built-in vehicle (``lvsim vehicle --list``: ``default``, the car as built, and
``seed``, the paper's model) or a vehicle TOML file; without it, ``default``.
Rod offsets ``--rods E1,E2,E3,E4`` are at the lever tip [mm]; e > 0 is a longer
rod, which holds its corner higher (MODEL.md 4); a lever reading > 0 means
its corner is high.

Every command that writes follows one output policy (:mod:`lvsim.output.files`):
an existing output file, or an output folder holding an earlier run's results,
is refused unless ``--overwrite`` is given; results are written to a temporary
name and moved into place; a run replaces the previous run's files as a whole.
Sizes, counts and durations are bounded before any work (:mod:`lvsim.limits`).
"""

from __future__ import annotations

import contextlib
import functools
import json
import math
import sys
from pathlib import Path
from typing import Annotated

import typer
from typer.core import TyperGroup

try:  # typer >= 0.2x carries its own copy of click
    from typer._click import exceptions as _click_exc
except ImportError:  # pragma: no cover - typer on the click package
    import click.exceptions as _click_exc

from lvsim import limits
from lvsim.errors import InputError, LvsimError
from lvsim.limits import plain
from lvsim.model.params import BUILTIN_VEHICLES, Vehicle, VehicleError
from lvsim.model.rods import validate_rods
from lvsim.output.files import (
    OutputFile,
    OutputFolder,
    output_path,
    write_error_message,
)
from lvsim.scenarios.lateral_test import ForcePattern, LateralLoadTest, ScenarioError, load_at_end
from lvsim.scenarios.simulation import SolverOptions, simulate


class _OneLineUsageError(_click_exc.UsageError):
    """A malformed option value or a missing option: one line on stderr, exit code 2."""

    def show(self, file=None) -> None:  # click's hook
        hint = f" (see `{self.ctx.command_path} --help`)" if self.ctx is not None else ""
        typer.echo(f"lvsim: error: {self.format_message()}{hint}", err=True)


def _one_line(exc: Exception) -> Exception:
    """click's usage error as one readable line naming the option and the value."""
    no_args = getattr(_click_exc, "NoArgsIsHelpError", _OneLineUsageError)  # click >= 8.2
    if isinstance(exc, _OneLineUsageError | no_args):
        return exc  # `lvsim` alone still prints the help
    message = str(getattr(exc, "message", "") or exc).strip()
    param = getattr(exc, "param", None)
    if param is not None and getattr(exc, "param_hint", None) is None:
        opts = getattr(param, "opts", None) or [getattr(param, "name", None) or "value"]
        given = ""
        errors = getattr(exc.__cause__, "errors", None)
        if callable(errors):  # typer's pydantic coercion: the value the user typed
            with contextlib.suppress(Exception):
                given = f" {plain(str(errors()[0]['input']))}"
        if message:
            message = message[0].lower() + message[1:]
        if type(exc).__name__ == "MissingParameter":
            message = f"missing option {opts[0]}"
        else:
            message = f"{opts[0]}{given}: {message}"
    else:
        message = exc.format_message()
    out = _OneLineUsageError(message.rstrip("."), getattr(exc, "ctx", None))
    out.exit_code = EXIT_INVALID
    return out


class _Group(TyperGroup):
    """The command group: click's usage errors become one line (no usage text)."""

    def make_context(self, *args, **kwargs):
        try:
            return super().make_context(*args, **kwargs)
        except _click_exc.UsageError as exc:
            raise _one_line(exc) from None

    def invoke(self, ctx):
        try:
            return super().invoke(ctx)
        except _click_exc.UsageError as exc:
            raise _one_line(exc) from None


app = typer.Typer(
    cls=_Group,
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,
    help="lvsim: railway air suspensions with leveling valves (dead zone, on-delay, rods).",
)

EXIT_INVALID = 2
EXIT_FAILED = 1


def _fail(message: str, code: int) -> None:
    first = " ".join(str(message).split())  # one line, whatever the message held
    typer.echo(f"lvsim: error: {first}", err=True)
    raise typer.Exit(code)


def _warn(message: str) -> None:
    typer.echo(f"lvsim: warning: {' '.join(str(message).split())}", err=True)


def handle_errors(func):
    """Turn user mistakes into exit code 2, failed simulations and writes into exit code 1."""

    @functools.wraps(func)
    def wrapper(*args, **kwargs):
        try:
            return func(*args, **kwargs)
        except InputError as exc:  # every user mistake (lvsim.errors)
            _fail(str(exc), EXIT_INVALID)
        except LvsimError as exc:  # a failed simulation, write or build
            _fail(str(exc), EXIT_FAILED)
        except UnicodeDecodeError as exc:  # a reader that did not name its file
            _fail(f"an input file is not UTF-8 text ({exc.reason})", EXIT_INVALID)
        except OSError as exc:  # reading an input (writes raise OutputWriteError)
            _fail(f"{exc.strerror or exc}: {exc.filename or ''}".strip(), EXIT_INVALID)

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


def load_vehicle(value: str | Path | None) -> Vehicle:
    """The vehicle of a ``--vehicle`` option: a built-in name or a TOML file; None: default.

    Raises
    ------
    InputError
        The value is neither a built-in name nor an existing file, or the file
        is not a valid vehicle; the message names the value and what is allowed.
    """
    if value is None:
        return Vehicle.default()
    return _load_named_vehicle("--vehicle", value)


def _load_named_vehicle(option: str, value: str | Path | None) -> Vehicle | None:
    """A vehicle option's vehicle (built-in name or TOML file); None stays None."""
    if value is None:
        return None
    text = str(value).strip()
    names = ", ".join(BUILTIN_VEHICLES)
    if text.lower() not in BUILTIN_VEHICLES and not Path(text).exists():
        what = "no such vehicle file" if text.lower().endswith(".toml") else "unknown vehicle"
        raise InputError(
            f"{option} {text!r}: {what}; give a built-in vehicle ({names}) or a vehicle "
            ".toml file (`lvsim vehicle --list`, `lvsim vehicle --write FILE.toml`)"
        )
    try:
        return Vehicle.load(text)
    except VehicleError as exc:
        raise InputError(f"{option} {text!r}: {exc}") from None


def _check_finite(name: str, value: float | None) -> None:
    if value is not None and not math.isfinite(value):
        raise InputError(f"{name} = {value}: must be a finite number")


def _positive(name: str, value: float | None) -> None:
    _check_finite(name, value)
    if value is not None and value <= 0.0:
        raise InputError(f"{name} = {value:g}: must be > 0")


def _check_load_rate(name: str, rate: float | None, pattern: Path | None) -> None:
    """A loading rate [N/s]: finite, > 0, and not together with a force pattern file."""
    if rate is None:
        return
    if not math.isfinite(rate) or rate <= 0.0:
        raise InputError(f"{name} = {rate:g}: the loading rate must be a finite number > 0 N/s")
    if pattern is not None:
        raise InputError(
            f"{name} and --pattern exclude each other: a constant-rate test builds its own "
            "force pattern (ramp to the peak and back at that rate)"
        )


VehicleOpt = Annotated[
    str | None,
    typer.Option(
        "--vehicle",
        metavar="NAME|FILE.toml",
        help="built-in vehicle (" + ", ".join(BUILTIN_VEHICLES) + "; `lvsim vehicle --list`) "
        "or a vehicle TOML file; default: default",
    ),
]
RodsOpt = Annotated[
    str,
    typer.Option(
        "--rods",
        help="LV rod offsets E1,E2,E3,E4 at the lever tip [mm]; > 0: longer rod, holds its "
        "corner higher",
    ),
]
LoadRateHelp = (
    "load to the peak force and back at this constant rate [N/s] (10 s rest, ramp, 75 s "
    "hold, ramp, 85 s rest; the 20 kN default pattern is 1333.33 N/s); not with --pattern"
)


OverwriteOpt = Annotated[
    bool,
    typer.Option(
        "--overwrite",
        help="replace the results of an earlier run in --out (its files that this run does "
        "not write are removed, other files are kept)",
    ),
]
OverwriteFileOpt = Annotated[
    bool, typer.Option("--overwrite", help="replace the output file if it exists")
]
PdfOpt = Annotated[
    bool,
    typer.Option(
        "--pdf",
        help="also print the report to PDF beside it (A4, page numbers; needs Chromium)",
    ),
]
SvgOpt = Annotated[bool, typer.Option("--svg", help="also write each figure as SVG")]


def _check_pdf(pdf: bool) -> None:
    """Refuse --pdf before any work when no Chromium is installed (exit code 2)."""
    if pdf:
        from lvsim.output.report import CHROMIUM_MISSING, find_chromium

        if find_chromium() is None:
            raise InputError(CHROMIUM_MISSING)


def _write_pdf(stage: Path, page: str) -> None:
    """Print ``stage/page`` (a report page) to the PDF beside it."""
    from lvsim.output.report import CHROMIUM_MISSING, PdfUnavailableError, write_pdf

    try:
        write_pdf(stage / page)
    except PdfUnavailableError:
        raise InputError(CHROMIUM_MISSING) from None


def _in_range(
    option: str,
    value: float | None,
    unit: str,
    lower: float | None = None,
    upper: float | None = None,
    *,
    lower_open: bool = False,
) -> None:
    """Check an option's value in the user's unit: ``--cant 1000 mm: at most 300 mm``."""
    if value is None:
        return
    u = f" {unit}" if unit else ""
    if not math.isfinite(value):
        raise InputError(f"{option} {plain(value)}{u}: must be a finite number")
    if lower is not None and (value <= lower if lower_open else value < lower):
        bound = "more than" if lower_open else "at least"
        raise InputError(f"{option} {plain(value)}{u}: {bound} {plain(lower)}{u}")
    if upper is not None and value > upper:
        raise InputError(f"{option} {plain(value)}{u}: at most {plain(upper)}{u}")


def _check_run_size(duration: float, output_step: float, label: str | None = None) -> None:
    """Bound the simulated time and the number of output rows before the run.

    ``label`` is how the message names the duration (default ``--duration X s``).
    """
    label = label or f"--duration {plain(duration)} s"
    if duration > limits.MAX_DURATION_S:
        raise InputError(f"{label}: at most {plain(limits.MAX_DURATION_S)} s of simulated time")
    rows = limits.output_rows(duration, output_step)
    if rows > limits.MAX_OUTPUT_ROWS:
        step = duration / (limits.MAX_OUTPUT_ROWS - 2)
        raise InputError(
            f"{label} at --output-step {plain(output_step)} s gives {rows} output rows; at "
            f"most {limits.MAX_OUTPUT_ROWS} (use --output-step >= {step:.3g} s or a shorter run)"
        )


def _load_warnings(scenario, vehicle: Vehicle) -> list[str]:
    """Warnings about a run that ends while the lateral force is still applied."""
    applied, t_off = load_at_end(scenario, vehicle)
    if applied is None:
        return []
    window = scenario.end_window
    need = f"; give --duration >= {t_off + window:g} s" if t_off is not None else ""
    return [
        f"the run ends while the lateral force is still applied (up to "
        f"{abs(applied) / 1e3:.3g} kN in the last {window:g} s end window): dp_end_pa and "
        f"variation_pa are not after-unloading values{need}"
    ]


def _write_run(result, folder: OutputFolder, csv: bool, warnings: list[str]) -> dict:
    """Write a run's files through the folder's staging; the summary carries the warnings."""
    with folder.staging() as stage:
        summary = result.write(stage, csv=csv)
        summary["warnings"] = list(warnings)
        summary["load_applied_at_end"] = any("still applied" in w for w in warnings)
        (stage / "summary.json").write_text(json.dumps(summary, indent=2) + "\n", "utf-8")
    for w in warnings:
        _warn(w)
    return summary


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
    rate: Annotated[float | None, typer.Option("--rate", "--load-rate", help=LoadRateHelp)] = None,
    duration: Annotated[
        float | None,
        typer.Option("--duration", help="simulated time [s] (default 200, or the --rate pattern)"),
    ] = None,
    end_window: Annotated[
        float, typer.Option("--end-window", help="window of the end mean of dP [s]")
    ] = 10.0,
    out: Annotated[str, typer.Option("--out", help="output folder")] = "lvsim-out",
    csv: Annotated[bool, typer.Option("--csv", help="also write timeseries.csv")] = False,
    rtol: Annotated[
        float, typer.Option("--rtol", help="relative tolerance")
    ] = SolverOptions().rtol,
    output_step: Annotated[
        float, typer.Option("--output-step", help="time series sampling [s]")
    ] = 0.05,
    no_valves: Annotated[
        bool, typer.Option("--no-valves", help="keep every leveling valve closed")
    ] = False,
    overwrite: OverwriteOpt = False,
    quiet: Annotated[bool, typer.Option("--quiet", help="print nothing on success")] = False,
) -> None:
    """Simulate the stationary lateral-force test and write time series and summary.

    A run that ends while the force is still applied (a --duration shorter than
    the pattern's unloading plus the end window) is written with a warning on
    stderr and in summary.json ("warnings", "load_applied_at_end": true).
    """
    rods_mm = parse_rods(rods)
    _check_finite("--peak-force", peak_force)
    _check_load_rate("--rate", rate, pattern)
    _positive("--duration", duration)
    _positive("--end-window", end_window)
    _in_range("--rtol", rtol, "", 1e-12, 1e-1)
    _in_range("--output-step", output_step, "s", 1e-4, 1e3)
    if duration is not None:
        _check_run_size(duration, output_step)
    planned = duration if duration is not None else (200.0 if rate is None else None)
    if planned is not None and end_window > planned:
        raise InputError(
            f"--end-window {plain(end_window)} s: at most the run's duration "
            f"({plain(planned)} s, --duration)"
        )
    veh = load_vehicle(vehicle)
    folder = OutputFolder(out, "run", overwrite=overwrite)
    if rate is not None:
        scenario = LateralLoadTest(
            peak_force=20e3 if peak_force is None else peak_force,
            rate=rate,
            duration=duration,
            end_window=end_window,
        )
    elif pattern is not None:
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
    _check_run_size(scenario.duration, output_step)
    options = SolverOptions(rtol=rtol, output_step=output_step, valves_enabled=not no_valves)
    warnings = _load_warnings(scenario, veh)
    result = simulate(veh, scenario, rods_mm, options)
    summary = _write_run(result, folder, csv, warnings)
    if not quiet:
        _print_summary(summary, folder.path, veh)


def _print_summary(summary: dict, out: Path, vehicle: Vehicle | None = None) -> None:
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
    worst = _worst_imbalance_per_bogie(summary)
    unl = summary["max_unloading"]
    table.add_row(
        "worst axle imbalance end (%)", f"{worst[0] * 100:+.2f}", f"{worst[1] * 100:+.2f}"
    )
    table.add_row("max dQ/Q0", f"{unl[0]:.3f}", f"{unl[1]:.3f}")
    console = Console()
    console.print(table)
    for line in _wheel_verdict_lines(summary):
        console.print(line, highlight=False)
    if vehicle is not None:
        console.print(f"vehicle: {vehicle.name}", highlight=False)
    console.print(
        f"rods {summary['rods_mm']} mm, e_LR = {summary['e_lr_deg']:.3f} deg, "
        f"e_diag = {summary['e_diag_deg']:.3f} deg; max roll {summary['max_roll_deg']:.3f} deg, "
        f"max lateral {summary['max_lateral_mm']:.1f} mm; valve openings "
        f"{summary['valve_openings']}; air from main tank "
        f"{summary['air_from_main_tank_kg'] * 1e3:.1f} g"
    )
    console.print(f"written: {out / 'timeseries.parquet'}, {out / 'summary.json'}")


def _worst_imbalance_per_bogie(summary: dict) -> list[float]:
    """The larger-magnitude end imbalance of each bogie's two axles (sign kept) [-]."""
    imb = summary["wheel_imbalance_end"]
    return [max(imb[2 * b : 2 * b + 2], key=abs) for b in (0, 1)]


def _wheel_verdict_lines(summary: dict) -> list[str]:
    """Two lines: the worst axle imbalance at the end and the largest dQ/Q0, against the
    vehicle's limits (``wheel_load_checks``): ``OK (limit ...)`` or ``EXCEEDS limit ...``."""
    checks = summary["wheel_load_checks"]
    imb = summary["wheel_imbalance_end"]
    axle = max(range(len(imb)), key=lambda a: abs(imb[a]))
    unl = summary["max_unloading"]
    bogie = max(range(len(unl)), key=lambda b: unl[b])
    imb_limit = f"{checks['imbalance_limit'] * 100:g} %"
    unl_limit = f"{checks['unloading_limit']:g}"
    return [
        f"worst axle imbalance at the end {imb[axle] * 100:+.2f} % (axle {axle + 1}): "
        + (
            f"OK (limit {imb_limit})"
            if checks["imbalance_end_ok"]
            else f"EXCEEDS limit {imb_limit}"
        ),
        f"max dQ/Q0 {unl[bogie]:.3f} (bogie {bogie + 1}): "
        + (f"OK (limit {unl_limit})" if checks["unloading_ok"] else f"EXCEEDS limit {unl_limit}"),
    ]


@app.command("vehicle")
@handle_errors
def vehicle_cmd(
    write: Annotated[
        str | None, typer.Option("--write", help="write the vehicle as TOML to this file")
    ] = None,
    vehicle: VehicleOpt = None,
    show: Annotated[bool, typer.Option("--show", help="print the vehicle as TOML")] = False,
    list_: Annotated[
        bool, typer.Option("--list", help="list the built-in vehicles with their descriptions")
    ] = False,
    overwrite: OverwriteFileOpt = False,
) -> None:
    """Write the default (or a given) vehicle as an editable TOML file, or check one.

    --list prints the built-in vehicles; --vehicle seed --write f.toml writes
    the built-in seed vehicle's file. An existing file is kept unless
    --overwrite is given.
    """
    if list_:
        width = max(len(n) for n in BUILTIN_VEHICLES)
        for name, description in BUILTIN_VEHICLES.items():
            typer.echo(f"{name:<{width}}  {description}")
        if write is None and not show and vehicle is None:
            return
    veh = load_vehicle(vehicle)
    target = OutputFile(write, overwrite=overwrite, option="--write") if write is not None else None
    if target is not None:
        target.write_text(veh.to_toml())
        typer.echo(f"written: {target.path}")
    if show or write is None:
        typer.echo(veh.to_toml(), nl=False)


def _switch_value(vehicle: Vehicle, dotted: str) -> bool:
    section, field_name = dotted.split(".", 1)
    return bool(getattr(getattr(vehicle, section), field_name))


@app.command("params")
@handle_errors
def params_cmd(
    as_json: Annotated[bool, typer.Option("--json", help="machine-readable output")] = False,
    vehicle: VehicleOpt = None,
) -> None:
    """List every vehicle parameter with its allowed range and unit, then the on/off switches.

    The value column is the chosen vehicle's (--vehicle; default: the built-in
    default). In --json, "default" is the built-in default vehicle's value and
    "value" the chosen vehicle's; switches have "lower" and "upper" null and
    "kind" "switch".
    """
    fields = Vehicle.numeric_fields()
    switches = Vehicle.switch_fields()
    default = Vehicle.default()
    veh = load_vehicle(vehicle)
    if as_json:
        data: dict[str, dict] = {
            k: {
                "default": default.value(k),
                "lower": lo,
                "upper": hi,
                "doc": doc,
                "value": veh.value(k),
                "kind": "number",
            }
            for k, (lo, hi, doc) in fields.items()
        }
        for k, doc in switches.items():
            data[k] = {
                "default": _switch_value(default, k),
                "lower": None,
                "upper": None,
                "doc": doc,
                "value": _switch_value(veh, k),
                "kind": "switch",
            }
        typer.echo(json.dumps(data, indent=2))
        return
    if vehicle is not None:
        typer.echo(f"# vehicle: {veh.name}")
    for name, (lo, hi, doc) in fields.items():
        typer.echo(f"{name:40s} {veh.value(name):<12g} [{lo:g}, {hi:g}]  {doc}")
    for name, doc in switches.items():
        value = "true" if _switch_value(veh, name) else "false"
        typer.echo(f"{name:40s} {value:<12s} [true, false]  {doc}")


@app.command("sweep")
@handle_errors
def sweep_cmd(
    out: Annotated[str, typer.Option("--out", help="output folder")],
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
    rate: Annotated[
        float | None,
        typer.Option(
            "--rate",
            "--load-rate",
            help="load every case to its peak force and back at this constant rate [N/s] "
            "(10 s rest, ramp, 75 s hold, ramp, 85 s rest)",
        ),
    ] = None,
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
        bool,
        typer.Option(
            "--overwrite", help="discard an earlier sweep (or another command's results) in --out"
        ),
    ] = False,
    duration: Annotated[
        float | None,
        typer.Option(
            "--duration", help="simulated time [s] (default 200, or each case's --rate pattern)"
        ),
    ] = None,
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
    goes on; the exit code stays 0 and the summary counts the failures. The
    vehicle's name and the settings (peak force, loading rate, duration, end
    window, solver) are recorded in DIR/sweep.json.
    """
    from lvsim.studies import sweep

    if sum([table3, random is not None, cases is not None]) != 1:
        raise InputError("give exactly one of --table3, --random N or --cases FILE.csv")
    if workers is not None and scheduler is not None:
        raise InputError("--workers and --scheduler exclude each other: local or Dask, not both")
    if workers is not None and workers < 1:
        raise InputError(f"--workers = {workers}: must be >= 1")
    if chunk_size is not None and chunk_size < 1:
        raise InputError(f"--chunk-size = {chunk_size}: must be >= 1")
    if random is not None and not 1 <= random <= limits.MAX_CASES:
        raise InputError(
            f"--random {random}: the number of random cases must be 1 to {limits.MAX_CASES}"
        )
    if seed < 0:
        raise InputError(f"--seed {seed}: must be >= 0")
    _check_finite("--peak-force", peak_force)
    _check_load_rate("--rate", rate, None)
    _positive("--duration", duration)
    _positive("--end-window", end_window)
    if duration is not None:
        _check_run_size(duration, SolverOptions().output_step)
    # the sweep checks its own earlier results (--resume); another command's are refused
    veh = load_vehicle(vehicle)
    folder = OutputFolder(out, "sweep", overwrite=overwrite, own_results_ok=True)
    try:
        if table3:
            table = sweep.table3_cases()
        elif random is not None:
            table = sweep.random_cases(random, seed=seed)
        else:
            table = sweep.read_cases_csv(cases)
        settings = sweep.SweepSettings(
            peak_force=peak_force, duration=duration, end_window=end_window, rate=rate
        )
        if rate is None:
            for w in _load_warnings(settings.scenario(peak_force), veh):
                _warn(f"every case: {w}")
        result = sweep.run_sweep(
            table,
            folder.path,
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
    except OSError as exc:  # the sweep writes its parts in place
        _fail(write_error_message(exc, folder.path), EXIT_FAILED)
    folder.record(sweep.SWEEP_OUTPUTS)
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
    out: Annotated[str, typer.Option("--out", help="output folder")],
    quick: Annotated[
        bool, typer.Option("--quick", help="reduced study for smoke tests (under a minute)")
    ] = False,
    vehicle: Annotated[
        str | None,
        typer.Option(
            "--vehicle",
            metavar="NAME|FILE.toml",
            help="built-in vehicle (" + ", ".join(BUILTIN_VEHICLES) + ") or a vehicle TOML "
            "file of the experiment-like parts (Monte Carlo, peak force), and of Table 3 too "
            "unless --simulation-vehicle is given; default: default (Table 3 then on seed)",
        ),
    ] = None,
    simulation_vehicle: Annotated[
        str | None,
        typer.Option(
            "--simulation-vehicle",
            metavar="NAME|FILE.toml",
            help="vehicle of Table 3 and Fig. 4, 5 (default: seed, or --vehicle when given)",
        ),
    ] = None,
    mc_cases: Annotated[
        int | None,
        typer.Option(
            "--mc-cases",
            help="Monte Carlo cases (default 1000, quick 40; at least 10: a correlation "
            "from fewer cases gets no verdict)",
        ),
    ] = None,
    seed: Annotated[int, typer.Option("--seed", help="seed of the Monte Carlo draws")] = 0,
    workers: Annotated[
        int | None, typer.Option("--workers", help="local worker processes (default: all cores)")
    ] = None,
    overwrite: OverwriteOpt = False,
    pdf: PdfOpt = False,
    svg: SvgOpt = False,
    quiet: Annotated[bool, typer.Option("--quiet", help="no progress bars, no summary")] = False,
) -> None:
    """Run the seed paper's study: Fig. 4, 5, 8, a Monte Carlo, and DIR/report.html.

    --pdf also writes DIR/report.pdf (the same page printed by headless
    Chromium: A4, page numbers); --svg each figure as SVG beside its PNG.

    Without --vehicle the simulation figures (Table 3, Fig. 4, 5) run on the
    paper's model (seed) and the experiment-like parts on the car as built
    (default); --vehicle runs everything on that vehicle, --simulation-vehicle
    sets the vehicle of the simulation figures.
    """
    import dataclasses

    from lvsim.studies import paper, sweep

    if mc_cases is not None and not limits.MIN_CORRELATION_CASES <= mc_cases <= limits.MAX_CASES:
        raise InputError(
            f"--mc-cases {mc_cases}: give {limits.MIN_CORRELATION_CASES} to {limits.MAX_CASES} "
            f"cases (a correlation verdict needs at least {limits.MIN_CORRELATION_CASES})"
        )
    if seed < 0:
        raise InputError(f"--seed = {seed}: must be >= 0")
    if workers is not None and workers < 1:
        raise InputError(f"--workers = {workers}: must be >= 1")
    _check_pdf(pdf)
    # None lets the study choose: seed for the simulation figures, default for the rest
    veh = load_vehicle(vehicle) if vehicle is not None else None
    sim_veh = _load_named_vehicle("--simulation-vehicle", simulation_vehicle)
    folder = OutputFolder(out, "paper", overwrite=overwrite)
    plan = paper.PaperPlan.quick(seed) if quick else paper.PaperPlan(seed=seed)
    if mc_cases is not None:
        plan = dataclasses.replace(plan, montecarlo_cases=mc_cases)
    try:
        with folder.staging() as stage:
            study = paper.run_paper_study(
                stage,
                vehicle=veh,
                simulation_vehicle=sim_veh,
                plan=plan,
                workers=workers,
                progress=not quiet,
                svg=svg,
            )
            if pdf:
                _write_pdf(stage, "report.html")
    except sweep.SweepError as exc:
        raise InputError(str(exc)) from None
    out = folder.path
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
    if pdf:
        console.print(f"written: {out / 'report.pdf'}", highlight=False)


@app.command("fmu")
@handle_errors
def fmu_cmd(
    out: Annotated[
        str, typer.Option("--out", help="FMU file to write (.fmu)")
    ] = "lvsim_suspension.fmu",
    vehicle: VehicleOpt = None,
    rods: RodsOpt = "0,0,0,0",
    overwrite: OverwriteFileOpt = False,
    quiet: Annotated[bool, typer.Option("--quiet", help="print nothing on success")] = False,
) -> None:
    """Build an FMI 2.0 co-simulation FMU of the four air-spring corners (docs/fmu.md).

    An existing --out file is kept unless --overwrite is given.
    """
    rods_mm = parse_rods(rods)
    if output_path(out).suffix.lower() != ".fmu":
        raise InputError(f"--out {out}: the FMU file name must end in .fmu")
    veh = load_vehicle(vehicle)
    target = OutputFile(out, overwrite=overwrite)
    from lvsim.fmu import FmuBuildError, build_fmu

    try:
        with target.staging() as tmp:
            build_fmu(tmp, veh, rods_mm)
        path = target.path
    except FmuBuildError as exc:
        _fail(str(exc), EXIT_FAILED)
    if not quiet:
        typer.echo(
            f"written: {path} (FMI 2.0 co-simulation; vehicle {veh.name!r}, rods {list(rods_mm)} "
            "mm; the host needs Python with lvsim installed)"
        )


MapOpt = Annotated[
    Path | None, typer.Option("--map", help="column mapping TOML (names, units, offsets)")
]


def _parse_assignments(items: list[str] | None) -> dict[str, float]:
    """``NAME=VALUE`` pairs (dotted vehicle fields or fit aliases) -> dict."""
    from lvsim.measured.fit import resolve_parameters

    out: dict[str, float] = {}
    for item in items or []:
        name, sep, text = item.partition("=")
        if not sep or not name.strip():
            raise InputError(f"--set {item!r}: write NAME=VALUE, e.g. alpha_in=2.2e-6")
        try:
            value = float(text)
        except ValueError:
            raise InputError(f"--set {item!r}: {text!r} is not a number") from None
        out[resolve_parameters([name.strip()])[0]] = value
    return out


@app.command("analyze")
@handle_errors
def analyze_cmd(
    records: Annotated[
        list[Path],
        typer.Argument(
            help="measured records (.csv, .txt, .xlsx; .tdms, .mf4, .mat, .h5: lvsim[daq])",
            show_default=False,
        ),
    ],
    out: Annotated[str, typer.Option("--out", help="output folder")],
    map_file: MapOpt = None,
    end_window: Annotated[
        float,
        typer.Option("--end-window", help="'after' dP: mean over the last ... of the rest [s]"),
    ] = 10.0,
    lever_length: Annotated[
        float, typer.Option("--lever-length", help="LV lever length, mm -> angle [m]")
    ] = 0.150,
    overwrite: OverwriteOpt = False,
    pdf: PdfOpt = False,
    svg: SvgOpt = False,
    quiet: Annotated[bool, typer.Option("--quiet", help="print nothing on success")] = False,
) -> None:
    """Analyse measured stationary-test records: dP before/after, variation, e_LR, e_diag.

    The rod offsets are read from the levers at rest, e_i = -L * lambda_i (a
    lever reading > 0: corner high; e > 0: longer rod, holds its corner
    higher), and e_LR, e_diag come from them. Writes DIR/records.parquet,
    DIR/correlation.json, figures and DIR/analysis.html (--pdf: also
    DIR/analysis.pdf; --svg: the figures as SVG too). A record that cannot
    be analysed is kept in the table (status failed, with its message) and
    named on stderr; the exit code is then 2, after the good records are
    written.
    """
    from lvsim.measured import records as measured

    _positive("--end-window", end_window)
    _positive("--lever-length", lever_length)
    _check_pdf(pdf)
    folder = OutputFolder(out, "analyze", overwrite=overwrite)
    out = folder.path
    table, analyses = measured.analyze_records(records, map_file, end_window, lever_length)
    failed = table[table["status"] != "ok"]
    with folder.staging() as stage:
        measured.write_analysis_files(table, analyses, stage, end_window, lever_length, svg=svg)
        if pdf:
            _write_pdf(stage, "analysis.html")
    for _, row in failed.iterrows():
        typer.echo(f"lvsim: error: {' '.join(str(row['message']).split())}", err=True)
    if not quiet:
        ok = table[table["status"] == "ok"]
        from rich.console import Console
        from rich.table import Table

        view = Table(title="lvsim analyze", show_header=True)
        for col in (
            "record",
            "peak (kN)",
            "e_LR (deg)",
            "e_diag (deg)",
            "var 1 (kPa)",
            "var 2 (kPa)",
        ):
            view.add_column(col, justify="right")
        for _, r in ok.iterrows():
            view.add_row(
                str(r["record"]),
                f"{r['peak_force_n'] / 1e3:.2f}",
                f"{r['e_lr_deg']:+.3f}",
                f"{r['e_diag_deg']:+.3f}",
                f"{r['variation_pa_1'] / 1e3:+.3f}",
                f"{r['variation_pa_2'] / 1e3:+.3f}",
            )
        console = Console()
        console.print(view)
        console.print(
            f"{len(table)} record(s), {len(ok)} analysed, {len(failed)} failed; written: "
            f"{out / 'records.parquet'}, {out / 'correlation.json'}, {out / 'analysis.html'}"
        )
        if pdf:
            console.print(f"written: {out / 'analysis.pdf'}", highlight=False)
    if len(failed):
        raise typer.Exit(EXIT_INVALID)


SYNTH_END_WINDOW_S = 10.0
"""End window of a synthetic record's truth (``synthesize_record``'s default) [s]."""


@app.command("synth")
@handle_errors
def synth_cmd(
    out: Annotated[
        str,
        typer.Option(
            "--out", help="record file to write (.csv; .tdms, .mf4, .mat, .h5/.hdf5 set --format)"
        ),
    ],
    rods: RodsOpt = "0,0,0,0",
    vehicle: VehicleOpt = None,
    set_values: Annotated[
        list[str] | None,
        typer.Option("--set", help="change a vehicle value: NAME=VALUE (dotted or alpha_in ...)"),
    ] = None,
    peak_force: Annotated[
        float, typer.Option("--peak-force", help="peak lateral force [N], negative to the right")
    ] = 20e3,
    pattern: Annotated[
        Path | None,
        typer.Option("--pattern", help="force shape CSV time_s,lateral_force_n (scaled to peak)"),
    ] = None,
    load_rate: Annotated[
        float | None,
        typer.Option(
            "--load-rate",
            help=LoadRateHelp + " (--rate is the sampling rate here)",
        ),
    ] = None,
    duration: Annotated[
        float | None,
        typer.Option(
            "--duration", help="record length [s] (default 200, or the --load-rate pattern)"
        ),
    ] = None,
    seed: Annotated[int, typer.Option("--seed", help="seed of every random draw")] = 0,
    rate: Annotated[
        float, typer.Option("--rate", "--sample-rate", help="sampling rate [Hz]")
    ] = 100.0,
    jitter: Annotated[
        float, typer.Option("--jitter", help="timing jitter, share of the interval [0, 1)")
    ] = 0.3,
    noise_pa: Annotated[
        float, typer.Option("--noise-pa", help="pressure sensor noise, std [Pa]")
    ] = 100.0,
    noise_n: Annotated[float, typer.Option("--noise-n", help="load cell noise, std [N]")] = 50.0,
    noise_mm: Annotated[
        float, typer.Option("--noise-mm", help="lever sensor noise, std [mm]")
    ] = 0.02,
    pressure_offset: Annotated[
        float, typer.Option("--pressure-offset", help="pressure zero offsets, +- range [Pa]")
    ] = 500.0,
    force_offset: Annotated[
        float, typer.Option("--force-offset", help="load cell zero offset [N]")
    ] = 120.0,
    dropouts: Annotated[
        int, typer.Option("--dropouts", help="isolated empty samples (the reader fills them)")
    ] = 0,
    fmt: Annotated[
        str | None,
        typer.Option(
            "--format",
            help="file format: csv, tdms, mf4, mat or h5 (default: from the --out suffix, "
            "else csv); tdms/mf4/h5 need pip install 'lvsim[daq]'",
            show_default=False,
        ),
    ] = None,
    overwrite: OverwriteFileOpt = False,
    quiet: Annotated[bool, typer.Option("--quiet", help="print nothing on success")] = False,
) -> None:
    """Write a synthetic measured record: the model seen through noisy sensors.

    Columns time [s], force [kN], p1..p4 [kPa] (gauge), lever1..4 [mm] (lever-tip
    displacement, > 0 corner high; at rest a lever reads minus its rod offset);
    the truth (rods, e_diag, the model's variation, sensor settings) is in a
    '# truth:' comment line on top. `lvsim analyze` and `lvsim fit` read it
    and recover the rods as e_i = -(lever reading at rest). Here --rate is the
    sampling rate [Hz]; the loading rate is --load-rate [N/s].

    --format tdms|mf4|mat|h5 writes the same numbers as a TDMS, MDF4, MATLAB v5
    or HDF5 file with the units in the channel metadata and the truth in the
    file's metadata (docs/daq.md); `lvsim analyze` reads them without a
    mapping file.
    """
    from lvsim.measured import synth

    out = output_path(out)
    if fmt is None:
        fmt = synth.format_for_path(out)
    elif fmt.strip().lower() not in synth.FORMATS:
        raise InputError(f"--format {fmt!r}: allowed {', '.join(synth.FORMATS)}")
    fmt = synth.check_format(fmt)
    synth.require_writer(fmt)  # a missing optional library fails before the simulation
    rods_mm = parse_rods(rods)
    _check_finite("--peak-force", peak_force)
    _check_load_rate("--load-rate", load_rate, pattern)
    _positive("--duration", duration)
    if duration is not None and duration < SYNTH_END_WINDOW_S:
        raise InputError(
            f"--duration {plain(duration)} s: at least {SYNTH_END_WINDOW_S:g} s (the record's "
            f"truth is the dP mean over its last {SYNTH_END_WINDOW_S:g} s)"
        )
    _in_range("--rate", rate, "Hz", 0.0, 1e5, lower_open=True)
    if duration is not None:
        _check_run_size(duration, 0.05)
    length = duration if duration is not None else 200.0
    if length * rate > limits.MAX_OUTPUT_ROWS:
        raise InputError(
            f"--rate {plain(rate)} Hz over {plain(length)} s gives {length * rate:.0f} "
            f"samples; at most {limits.MAX_OUTPUT_ROWS} (lower --rate or --duration)"
        )
    if seed < 0:
        raise InputError(f"--seed = {seed}: must be >= 0")
    veh = load_vehicle(vehicle)
    changes = _parse_assignments(set_values)
    if changes:
        veh = veh.with_values(changes)
    target = OutputFile(out, overwrite=overwrite)
    force_pattern = ForcePattern.from_csv(pattern) if pattern is not None else None
    sensors = synth.SensorModel(
        rate_hz=rate,
        jitter=jitter,
        noise_pa=noise_pa,
        pressure_offset_pa=pressure_offset,
        noise_n=noise_n,
        force_offset_n=force_offset,
        noise_mm=noise_mm,
        dropouts=dropouts,
    )
    record = synth.synthesize_record(
        veh, rods_mm, peak_force, force_pattern, duration, sensors, seed=seed, load_rate=load_rate
    )
    with target.staging() as tmp:
        synth.write_record(record, tmp, fmt)
    if not quiet:
        tr = record.truth
        typer.echo(
            f"written: {out} ({fmt}, {len(record.table)} samples at {rate:g} Hz); "
            f"rods {list(rods_mm)} "
            f"mm, e_diag {tr['e_diag_deg']:+.3f} deg, model variation "
            f"{tr['variation_pa'][0] / 1e3:+.3f} / {tr['variation_pa'][1] / 1e3:+.3f} kPa"
        )


@app.command("fit")
@handle_errors
def fit_cmd(
    records: Annotated[
        list[Path],
        typer.Argument(
            help="measured records (.csv, .txt, .xlsx; .tdms, .mf4, .mat, .h5: lvsim[daq])",
            show_default=False,
        ),
    ],
    params: Annotated[
        str,
        typer.Option(
            "--params",
            help="parameters to fit: alpha_in, alpha_ex, alpha_sub or dotted vehicle fields",
        ),
    ],
    out: Annotated[str, typer.Option("--out", help="output folder")],
    vehicle: VehicleOpt = None,
    map_file: MapOpt = None,
    workers: Annotated[
        int | None, typer.Option("--workers", help="worker processes (default: all cores)")
    ] = None,
    max_evaluations: Annotated[
        int, typer.Option("--max-evaluations", help="optimizer evaluations per stage")
    ] = 40,
    stages: Annotated[
        str, typer.Option("--stages", help="time windows fitted in turn: ramp,loading,hold,all")
    ] = "ramp,loading,hold,all",
    diff_step: Annotated[
        float, typer.Option("--diff-step", help="relative finite-difference step")
    ] = 0.03,
    loss: Annotated[
        str, typer.Option("--loss", help="linear, soft_l1, huber, cauchy or arctan")
    ] = "soft_l1",
    f_scale: Annotated[
        float, typer.Option("--f-scale", help="robust loss: quadratic up to this (scaled units)")
    ] = 0.1,
    grid_step: Annotated[float, typer.Option("--grid-step", help="residual bin width [s]")] = 0.5,
    pressure_scale: Annotated[
        float, typer.Option("--pressure-scale", help="pressure residual scale [Pa]")
    ] = 1000.0,
    lever_scale: Annotated[
        float, typer.Option("--lever-scale", help="lever residual scale [mm]; inf: no levers")
    ] = 1.0,
    end_window: Annotated[
        float, typer.Option("--end-window", help="end window of the record analysis [s]")
    ] = 10.0,
    overwrite: OverwriteOpt = False,
    pdf: PdfOpt = False,
    svg: SvgOpt = False,
    quiet: Annotated[bool, typer.Option("--quiet", help="no progress, no summary")] = False,
) -> None:
    """Fit vehicle parameters to measured records by robust least squares.

    Each record is simulated with its own measured force and the rod offsets
    read from its levers at rest (e_i = -L * lambda_i: a longer rod, e > 0,
    reads as a low corner); the residuals are the pressure changes and
    lever displacements on a fixed grid. Writes DIR/fit_summary.json,
    DIR/fitted_vehicle.toml, DIR/fit_channels.parquet, DIR/fit_overlay.png and
    DIR/fit.html (--pdf: also DIR/fit.pdf; --svg: DIR/fit_overlay.svg).
    """
    from lvsim.measured import fit

    if workers is not None and workers < 1:
        raise InputError(f"--workers = {workers}: must be >= 1")
    _check_pdf(pdf)
    names = fit.resolve_parameters(params)
    veh = load_vehicle(vehicle)
    fit.check_start_values(names, veh)
    folder = OutputFolder(out, "fit", overwrite=overwrite)
    out = folder.path
    options = fit.FitOptions(
        grid_step_s=grid_step,
        pressure_scale_pa=pressure_scale,
        lever_scale_mm=lever_scale,
        diff_step=diff_step,
        loss=loss,
        f_scale=f_scale,
        max_evaluations=max_evaluations,
        end_window=end_window,
        workers=workers,
        stages=tuple(st.strip() for st in stages.split(",") if st.strip()),
    )
    if quiet:
        result = fit.fit_records(records, names, veh, options, map_file)
    else:
        result = _fit_with_progress(fit, records, names, veh, options, map_file)
    with folder.staging() as stage:
        fit.write_fit(result, stage, svg=svg)
        if pdf:
            _write_pdf(stage, "fit.html")
    for w in result.warnings:
        _warn(w)
    if not quiet:
        _print_fit(result, out)
        if pdf:
            from rich.console import Console

            Console().print(f"written: {out / 'fit.pdf'}", highlight=False)


def _fit_with_progress(fit, records, names, veh, options, map_file):
    from rich.console import Console
    from rich.progress import Progress, SpinnerColumn, TextColumn, TimeElapsedColumn

    best = {"cost": math.inf, "stage": ""}
    console = Console(stderr=True)
    with Progress(
        SpinnerColumn(),
        TextColumn("fit {task.fields[stage]:>9}: {task.completed:>4.0f} evaluations"),
        TextColumn("cost {task.fields[cost]:>10}, best {task.fields[best]:>10}"),
        TimeElapsedColumn(),
        console=console,
        transient=True,
        disable=not console.is_terminal,  # no stray progress lines in logs and pipes
    ) as progress:
        task = progress.add_task("fit", total=None, stage="setup", cost="-", best="-")

        def report(stage: str, evaluations: int, cost: float) -> None:
            if stage != best["stage"]:  # costs of different windows do not compare
                best.update(cost=math.inf, stage=stage)
            best["cost"] = min(best["cost"], cost)
            progress.update(
                task,
                completed=evaluations,
                stage=stage,
                cost=f"{cost:.4g}",
                best=f"{best['cost']:.4g}",
            )

        return fit.fit_records(records, names, veh, options, map_file, progress=report)


def _print_fit(result, out: Path) -> None:
    from rich.console import Console
    from rich.table import Table

    table = Table(title="lvsim fit", show_header=True)
    for col in ("parameter", "start", "fitted", "std error", "change"):
        table.add_column(col, justify="right")
    for p in result.summary()["parameters"]:
        rel = p["rel_std_error_pct"]
        table.add_row(
            p["alias"] or p["name"],
            f"{p['start']:.5g}",
            f"{p['fitted']:.5g}",
            "n/a" if rel is None else f"{rel:.2g} %",
            "n/a" if p["change_pct"] is None else f"{p['change_pct']:+.2f} %",
        )
    console = Console()
    console.print(table)
    for r in result.rms:
        console.print(
            f"{r['record']}: residual RMS pressure {r['start']['pressure_all_pa']:.0f} -> "
            f"{r['fitted']['pressure_all_pa']:.0f} Pa, lever {r['start']['lever_all_mm']:.3f} "
            f"-> {r['fitted']['lever_all_mm']:.3f} mm"
        )
    console.print(
        f"{result.evaluations} evaluations ({result.model_runs} model runs) in "
        f"{result.wall_s:.1f} s; {result.message}"
    )
    console.print(f"written: {out / 'fit_summary.json'}, {out / 'fitted_vehicle.toml'}, ...")


# ------------------------------------------------------------ curve passage, twist test
MIN_END_WINDOW_S = 1e-3
"""Shortest end window of a curve passage or twist test (``lvsim.scenarios.track``) [s]."""


@app.command("curve")
@handle_errors
def curve_cmd(
    radius: Annotated[
        float, typer.Option("--radius", help="circular curve radius [m], negative turns right")
    ],
    cant: Annotated[float, typer.Option("--cant", help="cant of the circular curve [mm]")],
    speed: Annotated[float, typer.Option("--speed", help="running speed [km/h]")],
    vehicle: VehicleOpt = None,
    rods: RodsOpt = "0,0,0,0",
    transition: Annotated[
        float, typer.Option("--transition", help="length of each transition curve [m]")
    ] = 80.0,
    straight: Annotated[
        float, typer.Option("--straight", help="straight before and after the curve [m]")
    ] = 50.0,
    curve_length: Annotated[
        float, typer.Option("--curve-length", help="length of the circular curve [m]")
    ] = 200.0,
    stop: Annotated[
        float | None,
        typer.Option("--stop", help="stop with the CG mid-curve for this long [s] (0.5 m/s^2)"),
    ] = None,
    settle: Annotated[
        float, typer.Option("--settle", help="time on straight track after the curve [s]")
    ] = 60.0,
    end_window: Annotated[
        float, typer.Option("--end-window", help="window of the end means [s]")
    ] = 10.0,
    out: Annotated[str, typer.Option("--out", help="output folder")] = "lvsim-out",
    csv: Annotated[bool, typer.Option("--csv", help="also write timeseries.csv")] = False,
    overwrite: OverwriteOpt = False,
    quiet: Annotated[bool, typer.Option("--quiet", help="print nothing on success")] = False,
) -> None:
    """Run the car through a curve (straight, transition, curve, transition, straight)."""
    import numpy as np

    from lvsim.scenarios.curve_passage import CurvePassage
    from lvsim.scenarios.track import (
        MAX_SPEED,
        MIN_RADIUS,
        SpeedProfile,
        Track,
        stopping_profile,
    )

    rods_mm = parse_rods(rods)
    for name, value in (("--radius", radius), ("--cant", cant), ("--speed", speed)):
        _check_finite(name, value)
    if abs(radius) < MIN_RADIUS:
        raise InputError(
            f"--radius {plain(radius)} m: its magnitude must be at least {plain(MIN_RADIUS)} m"
        )
    _in_range("--cant", cant, "mm", 0.0, 300.0)
    _in_range("--speed", speed, "km/h", 0.0, MAX_SPEED * 3.6)
    _in_range("--transition", transition, "m", 0.0, 1e4)
    _in_range("--straight", straight, "m", 0.0, 1e5)
    _in_range("--curve-length", curve_length, "m", 0.0, 1e5)
    _in_range("--settle", settle, "s", 0.0, 1e5)
    _in_range("--end-window", end_window, "s", MIN_END_WINDOW_S)
    if stop is not None and (not math.isfinite(stop) or stop < 0.0):
        raise InputError(f"--stop {plain(stop)} s: must be a time >= 0 s")
    _in_range("--stop", stop, "s", 0.0, 1e5)
    veh = load_vehicle(vehicle)
    folder = OutputFolder(out, "curve", overwrite=overwrite)
    length = straight + transition + curve_length + transition + straight
    if speed > 0.0:
        passage = length / (speed / 3.6) + settle + (stop or 0.0)
        if passage > limits.MAX_DURATION_S:
            slowest = length / (limits.MAX_DURATION_S - settle - (stop or 0.0)) * 3.6
            raise InputError(
                f"--speed {plain(speed)} km/h: the {length:g} m of track take "
                f"{passage:.3g} s of simulated time; at most {plain(limits.MAX_DURATION_S)} s "
                f"(at least {slowest:.2g} km/h on this track)"
            )
        _check_run_size(passage, SolverOptions().output_step, f"the passage ({passage:.4g} s)")
    track = Track(
        radius=radius,
        cant=cant * 1e-3,
        transition=transition,
        straight=straight,
        curve_length=curve_length,
    )
    if stop is not None:
        if speed <= 0.0:
            raise InputError("--stop needs a running speed --speed > 0")
        profile = stopping_profile(track, speed / 3.6, dwell=stop)
    else:
        if speed <= 0.0:
            raise InputError("--speed = 0: the car would never reach the curve")
        profile = speed / 3.6
    timing = profile if isinstance(profile, SpeedProfile) else SpeedProfile.constant(profile)
    run_s = float(timing.time_at(np.array([track.length]))[0]) + settle
    if math.isfinite(run_s) and end_window > run_s:
        raise InputError(
            f"--end-window {plain(end_window)} s: at most the run ({run_s:.4g} s: the passage "
            "of the track and --settle)"
        )
    scenario = CurvePassage(track, profile, settle=settle, end_window=end_window)
    warnings = _load_warnings(scenario, veh)
    result = simulate(veh, scenario, rods_mm)
    summary = _write_run(result, folder, csv, warnings)
    if not quiet:
        _print_summary(summary, folder.path)
        _print_wheel_loads(summary)


@app.command("twist")
@handle_errors
def twist_cmd(
    vehicle: VehicleOpt = None,
    rods: RodsOpt = "0,0,0,0",
    car_twist: Annotated[
        float,
        typer.Option("--car-twist", help="cant difference between the bogie centres [per mille]"),
    ] = 3.0,
    wheelbase_twist: Annotated[
        float,
        typer.Option("--wheelbase-twist", help="cant difference over the wheelbase [per mille]"),
    ] = 7.0,
    deflated: Annotated[
        bool, typer.Option("--deflated", help="air springs deflated (emergency springs)")
    ] = False,
    ramp: Annotated[float, typer.Option("--ramp", help="ramp time of the twist [s]")] = 10.0,
    hold: Annotated[float, typer.Option("--hold", help="time held at full twist [s]")] = 150.0,
    end_window: Annotated[
        float, typer.Option("--end-window", help="window of the end means [s]")
    ] = 10.0,
    out: Annotated[str, typer.Option("--out", help="output folder")] = "lvsim-out",
    csv: Annotated[bool, typer.Option("--csv", help="also write timeseries.csv")] = False,
    overwrite: OverwriteOpt = False,
    quiet: Annotated[bool, typer.Option("--quiet", help="print nothing on success")] = False,
) -> None:
    """Stationary twisted-track test (EN 14363 spirit): wheel unloading dQ/Q0."""
    from lvsim.scenarios.twist_test import TwistTest

    rods_mm = parse_rods(rods)
    for name, value in (("--car-twist", car_twist), ("--wheelbase-twist", wheelbase_twist)):
        _in_range(name, value, "per mille", -50.0, 50.0)
    _in_range("--ramp", ramp, "s", 1e-3, 1e4)
    _in_range("--hold", hold, "s", 0.0, 1e5)
    _in_range("--end-window", end_window, "s", MIN_END_WINDOW_S)
    _check_run_size(
        5.0 + ramp + hold,
        SolverOptions().output_step,
        f"the run (5 s + --ramp {plain(ramp)} s + --hold {plain(hold)} s)",
    )
    if end_window > 5.0 + ramp + hold:
        raise InputError(
            f"--end-window {plain(end_window)} s: at most the run ({plain(5.0 + ramp + hold)} s: "
            "5 s at rest, --ramp, --hold)"
        )
    veh = load_vehicle(vehicle)
    folder = OutputFolder(out, "twist", overwrite=overwrite)
    scenario = TwistTest(
        car_twist=car_twist * 1e-3,
        wheelbase_twist=wheelbase_twist * 1e-3,
        deflated=deflated,
        ramp=ramp,
        hold=hold,
        end_window=end_window,
    )
    result = simulate(veh, scenario, rods_mm)
    summary = _write_run(result, folder, csv, [])
    out = folder.path
    if not quiet:
        _print_wheel_loads(summary)
        from rich.console import Console

        limit = summary["wheel_load_checks"]["unloading_limit"]
        after = summary["unloading_after_ramp"]
        end = summary["unloading_end"]
        console = Console()
        console.print(
            f"dQ/Q0 after the ramp {after[0]:.3f} / {after[1]:.3f}, at the end "
            f"{end[0]:.3f} / {end[1]:.3f} (bogie 1 / 2; limit {limit:g}); "
            f"{'deflated' if deflated else 'inflated, LVs acting'}; "
            f"written: {out / 'timeseries.parquet'}, {out / 'summary.json'}"
        )
        dp = summary["dp_end_pa"]
        console.print(
            f"dP end {dp[0] / 1e3:.3f} / {dp[1] / 1e3:.3f} kPa (bogie 1 / 2)", highlight=False
        )
        for line in _wheel_verdict_lines(summary):
            console.print(line, highlight=False)


def _print_wheel_loads(summary: dict) -> None:
    from rich.console import Console
    from rich.table import Table

    table = Table(title="wheel loads", show_header=True)
    for col in ("axle", "Q left start", "Q right start", "Q left end", "Q right end"):
        table.add_column(col, justify="right")
    table.add_column("imbalance start", justify="right")
    table.add_column("imbalance end", justify="right")
    q0 = summary["wheel_load_n"]["start"]
    q1 = summary["wheel_load_n"]["end"]
    for a in range(4):
        table.add_row(
            str(a + 1),
            f"{q0[2 * a] / 1e3:.2f} kN",
            f"{q0[2 * a + 1] / 1e3:.2f} kN",
            f"{q1[2 * a] / 1e3:.2f} kN",
            f"{q1[2 * a + 1] / 1e3:.2f} kN",
            f"{summary['wheel_imbalance_start'][a] * 100:+.2f} %",
            f"{summary['wheel_imbalance_end'][a] * 100:+.2f} %",
        )
    console = Console()
    console.print(table)
    checks = summary["wheel_load_checks"]
    unl = summary["max_unloading"]
    console.print(
        f"largest unloading dQ/Q0: bogie 1 {unl[0]:.3f}, bogie 2 {unl[1]:.3f} "
        f"(limit {checks['unloading_limit']:g}: {'ok' if checks['unloading_ok'] else 'EXCEEDED'}); "
        f"imbalance at the end within {checks['imbalance_limit'] * 100:g} %: "
        f"{'ok' if checks['imbalance_end_ok'] else 'EXCEEDED'}"
    )


def main() -> None:
    """Console-script entry point."""
    try:
        app()
    except KeyboardInterrupt:
        typer.echo("lvsim: interrupted", err=True)
        sys.exit(130)
