"""``lvsim analyze``, ``lvsim synth`` and ``lvsim fit``: measured records.

Analyse records, write synthetic ones, fit vehicle parameters to them.
Registered into :data:`lvsim.cli.main.app` when :mod:`lvsim.cli` is imported.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated

import typer

from lvsim import limits
from lvsim.cli.main import EXIT_INVALID, app, handle_errors, warn
from lvsim.cli.options import (
    LoadRateHelp,
    OverwriteFileOpt,
    OverwriteOpt,
    PdfOpt,
    RodsOpt,
    SvgOpt,
    VehicleOpt,
    check_finite,
    check_load_rate,
    check_pdf,
    check_peak_force,
    check_physical_range,
    check_positive,
    check_rate_run,
    load_vehicle,
    parse_rods,
    write_page_pdf,
)
from lvsim.errors import InputError
from lvsim.limits import plain
from lvsim.output.files import OutputFile, OutputFolder, output_path
from lvsim.scenarios.lateral_test import ForcePattern

MapOpt = Annotated[
    Path | None, typer.Option("--map", help="column mapping TOML (names, units, offsets)")
]
GroupOpt = Annotated[
    str | None,
    typer.Option(
        "--group",
        help="DAQ files: the TDMS/HDF5 group, MATLAB struct or MDF channel group to read "
        "(overrides [record] group of --map)",
        show_default=False,
    ),
]
AcceptSuspectOpt = Annotated[
    bool,
    typer.Option(
        "--accept-suspect",
        help="use records whose sensor checks find a stuck, saturated, implausibly scaled or "
        "noisy channel (refused otherwise); the findings become warnings and notes",
    ),
]


def records_mapping(map_file: Path | None, group: str | None):
    """The mapping the record readers use: --map with --group applied (None: --map as is)."""
    if group is None:
        return map_file
    from lvsim.measured.mapping import with_group

    return with_group(map_file, group)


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
    group: GroupOpt = None,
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
    accept_suspect: AcceptSuspectOpt = False,
) -> None:
    """Analyse measured stationary-test records: dP before/after, variation, e_LR, e_diag.

    The rod offsets are read from the levers at rest, e_i = -L * lambda_i (a
    lever reading > 0: corner high; e > 0: longer rod, holds its corner
    higher), and e_LR, e_diag come from them. Writes DIR/records.parquet,
    DIR/correlation.json, figures and DIR/analysis.html (--pdf: also
    DIR/analysis.pdf; --svg: the figures as SVG too). A record that cannot
    be analysed is kept in the table (status failed, with its message) and
    named on stderr; the exit code is then 2, after the good records are
    written. So is a record whose sensor checks find a stuck, saturated,
    implausibly scaled or noisy channel, unless --accept-suspect (then the
    findings are warnings and in the notes).
    """
    from lvsim import measured
    from lvsim.measured.report import check_some_readable

    check_positive("--end-window", end_window)
    check_physical_range(
        "--lever-length",
        lever_length,
        "m",
        limits.LEVER_LENGTH_RANGE_M,
        limits.LEVER_LENGTH_REASON,
    )
    check_pdf(pdf)
    mapping = records_mapping(map_file, group)
    output_path(out)  # an empty name first
    check_some_readable(records)  # nothing could be read: nothing written
    folder = OutputFolder(out, "analyze", overwrite=overwrite)
    out = folder.path
    table, analyses = measured.analyze_records(
        records, mapping, end_window, lever_length, accept_suspect=accept_suspect
    )
    failed = table[table["status"] != "ok"]
    with folder.staging() as stage:
        measured.write_analysis_files(table, analyses, stage, end_window, lever_length, svg=svg)
        if pdf:
            write_page_pdf(stage, "analysis.html")
    for res in analyses:
        for finding in res.sensor_findings:
            warn(f"{res.source}: {finding.note()}")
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
    check_finite("--peak-force", peak_force)
    check_load_rate("--load-rate", load_rate, pattern)
    if duration is None:  # the run lasts the whole constant-rate test
        check_rate_run("--load-rate", load_rate, peak_force)
    check_positive("--duration", duration)
    if duration is not None and duration < SYNTH_END_WINDOW_S:
        raise InputError(
            f"--duration {plain(duration)} s: at least {SYNTH_END_WINDOW_S:g} s (the record's "
            f"truth is the dP mean over its last {SYNTH_END_WINDOW_S:g} s)"
        )
    check_physical_range(
        "--rate", rate, "Hz", limits.SAMPLE_RATE_RANGE_HZ, limits.SAMPLE_RATE_REASON
    )
    if duration is not None and duration > limits.MAX_DURATION_S:
        raise InputError(
            f"--duration {plain(duration)} s: at most {plain(limits.MAX_DURATION_S)} s of "
            "simulated time"
        )
    length = duration if duration is not None else 200.0
    message = synth.record_size_message(length, rate)
    if message is not None:
        raise InputError(message)
    if seed < 0:
        raise InputError(f"--seed = {seed}: must be >= 0")
    veh = load_vehicle(vehicle)
    changes = _parse_assignments(set_values)
    if changes:
        veh = veh.with_values(changes)
    check_peak_force("--peak-force", peak_force, veh)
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
    group: GroupOpt = None,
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
    check: Annotated[
        bool,
        typer.Option(
            "--check",
            help="no fit: which parameters the records determine, from the model alone "
            "(writes DIR/fit_check.json)",
        ),
    ] = False,
    ci_method: Annotated[
        str,
        typer.Option(
            "--ci-method",
            help="90 % intervals: sandwich (correlated residuals and the records' inputs) "
            "or records (record-level bootstrap, >= 2 records)",
        ),
    ] = "sandwich",
    ci_refits: Annotated[
        int,
        typer.Option(
            "--ci-refits",
            help="sandwich intervals: refits on drawn record inputs (force pattern, load "
            "cell zero, rods), about 30 model runs each; 0 propagates them linearly",
        ),
    ] = 12,
    predict_rods: Annotated[
        list[str] | None,
        typer.Option(
            "--rods",
            help="also predict the variation per bogie, with its 90 % band, for these rod "
            "offsets E1,E2,E3,E4 [mm] (repeatable; the records' rods always)",
        ),
    ] = None,
    accept_suspect: AcceptSuspectOpt = False,
) -> None:
    """Fit vehicle parameters to measured records by robust least squares.

    Each record is simulated with its own measured force and the rod offsets
    read from its levers at rest (e_i = -L * lambda_i: a longer rod, e > 0,
    reads as a low corner); the residuals are the pressure changes and
    lever displacements on a fixed grid. Writes DIR/fit_summary.json,
    DIR/fitted_vehicle.toml, DIR/fit_channels.parquet, DIR/fit_overlay.png and
    DIR/fit.html (--pdf: also DIR/fit.pdf; --svg: DIR/fit_overlay.svg).
    fit_summary.json gives each parameter a 90 % interval (ci90_low,
    ci90_high, ci90_method; the Jacobian standard errors are lower bounds),
    what the records determine, and the predicted variation per bogie with
    its 90 % band for the records' rods and each --rods.

    --check fits nothing: it runs the model at the start values and at
    +-diff-step per parameter and reports, in seconds, which parameters the
    records determine, which only in combination and which not at all
    (DIR/fit_check.json).

    A record whose sensor checks find a stuck, saturated, implausibly scaled
    or noisy channel is refused (exit 2) unless --accept-suspect (then the
    findings are warnings, also in fit_summary.json).
    """
    from lvsim.measured import fit

    if workers is not None and workers < 1:
        raise InputError(f"--workers = {workers}: must be >= 1")
    _check_fit_ranges(pressure_scale, lever_scale, diff_step, grid_step, max_evaluations)
    check_pdf(pdf)
    names = fit.resolve_parameters(params)
    veh = load_vehicle(vehicle)
    fit.check_start_values(names, veh)
    map_file = records_mapping(map_file, group)
    fit.check_ci_method(ci_method, len(records))
    extra_rods = [parse_rods(r) for r in predict_rods or []]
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
        ci_method=ci_method,
        ci_refits=ci_refits,
    )
    if check:
        _fit_check(fit, records, names, veh, options, map_file, folder, quiet, accept_suspect)
        return
    if quiet:
        result = fit.fit_records(
            records, names, veh, options, map_file, accept_suspect=accept_suspect
        )
    else:
        result = _fit_with_progress(fit, records, names, veh, options, map_file, accept_suspect)
    fit.add_prediction(result, extra_rods)
    with folder.staging() as stage:
        fit.write_fit(result, stage, svg=svg)
        if pdf:
            write_page_pdf(stage, "fit.html")
    for w in result.warnings:
        warn(w)
    if not quiet:
        _print_fit(result, out)
        if pdf:
            from rich.console import Console

            Console().print(f"written: {out / 'fit.pdf'}", highlight=False)


def _check_fit_ranges(
    pressure_scale: float,
    lever_scale: float,
    diff_step: float,
    grid_step: float,
    max_evaluations: int,
) -> None:
    """The plausible ranges of ``lvsim fit``'s numbers (:mod:`lvsim.limits`), with the reason;
    what they leave to :class:`lvsim.measured.fit.FitOptions` (NaN, > 0) it checks itself."""
    check_physical_range(
        "--pressure-scale",
        pressure_scale,
        "Pa",
        limits.FIT_PRESSURE_SCALE_RANGE_PA,
        limits.FIT_PRESSURE_SCALE_REASON,
    )
    if not (math.isinf(lever_scale) and lever_scale > 0):
        check_physical_range(
            "--lever-scale",
            lever_scale,
            "mm",
            limits.FIT_LEVER_SCALE_RANGE_MM,
            limits.FIT_LEVER_SCALE_REASON,
        )
    check_physical_range(
        "--diff-step", diff_step, "", limits.FIT_DIFF_STEP_RANGE, limits.FIT_DIFF_STEP_REASON
    )
    if math.isfinite(grid_step) and grid_step > limits.FIT_GRID_STEP_MAX_S:
        raise InputError(
            f"--grid-step {plain(grid_step)} s: at most {plain(limits.FIT_GRID_STEP_MAX_S)} s "
            "(the residual bins must resolve the valves, which act over seconds)"
        )
    if max_evaluations > limits.FIT_MAX_EVALUATIONS:
        raise InputError(
            f"--max-evaluations {max_evaluations}: at most {limits.FIT_MAX_EVALUATIONS} per "
            "stage (each evaluation is a model run of every record)"
        )


def _fit_check(
    fit, records, names, veh, options, map_file, folder, quiet: bool, accept_suspect: bool = False
) -> None:
    """``lvsim fit --check``: what the records determine, without a fit."""
    import json

    chk = fit.check_identifiability(
        records, names, veh, options, map_file, accept_suspect=accept_suspect
    )
    with folder.staging() as stage:
        (stage / "fit_check.json").write_text(
            json.dumps(chk.summary(), indent=2) + "\n", encoding="utf-8"
        )
    for w in chk.warnings:
        warn(w)
    for p in chk.parameters:
        if p["status"] != "determined":
            label = p["alias"] or p["name"]
            extra = f" (with {p['combination']})" if p["combination"] else ""
            warn(f"parameter {label} is {p['status']}{extra} by these records")
    if quiet:
        return
    from rich.console import Console
    from rich.table import Table

    table = Table(title="lvsim fit --check", show_header=True)
    for col in ("parameter", "status", "90 % half-width", "alone", "dp per 1 %", "lever per 1 %"):
        table.add_column(col, justify="right")
    for p in chk.parameters:
        hw, alone = p["half_width90_pct"], p["sd_alone_pct"]
        table.add_row(
            p["alias"] or p["name"],
            p["status"] + (f" ({p['combination']})" if p["combination"] else ""),
            "inf" if hw is None else f"{hw:.2g} %",
            "inf" if alone is None else f"{1.6448536 * alone:.2g} %",
            f"{p['pressure_rms_pa_per_pct']:.3g} Pa",
            f"{p['lever_rms_mm_per_pct']:.3g} mm",
        )
    console = Console()
    console.print(table)
    console.print(
        f"from the model alone: {chk.model_runs} model runs in {chk.wall_s:.1f} s; "
        "half-widths for independent residuals (lower bounds); determined: <= "
        f"{fit.DETERMINED_PCT:g} %"
    )
    console.print(f"written: {folder.path / 'fit_check.json'}", highlight=False)


def _fit_with_progress(fit, records, names, veh, options, map_file, accept_suspect=False):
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

        return fit.fit_records(
            records,
            names,
            veh,
            options,
            map_file,
            progress=report,
            accept_suspect=accept_suspect,
        )


def _interval_text(p: dict) -> str:
    """``[low, high] (-a %, +b %)`` of a parameter's 90 % interval, or why there is none."""
    lo, hi = p.get("ci90_low"), p.get("ci90_high")
    if lo is None or hi is None:
        return "none"
    return f"{p['ci90_low_pct']:+.2g} % .. {p['ci90_high_pct']:+.2g} %"


def _print_fit(result, out: Path) -> None:
    from rich.console import Console
    from rich.table import Table

    table = Table(title="lvsim fit", show_header=True)
    for col in (
        "parameter",
        "start",
        "fitted",
        "90 % interval",
        "std error (lower bound)",
        "change",
    ):
        table.add_column(col, justify="right")
    summary = result.summary()
    for p in summary["parameters"]:
        rel = p["rel_std_error_pct"]
        table.add_row(
            p["alias"] or p["name"],
            f"{p['start']:.5g}",
            f"{p['fitted']:.5g}",
            _interval_text(p),
            "n/a" if rel is None else f"{rel:.2g} %",
            "n/a" if p["change_pct"] is None else f"{p['change_pct']:+.2f} %",
        )
    console = Console()
    console.print(table)
    for row in summary.get("prediction") or []:
        v, lo, hi = row["variation_pa"], row["band90_low_pa"], row["band90_high_pa"]
        console.print(
            f"{row['label']}: variation "
            + ", ".join(
                f"bogie {b + 1} {v[b] / 1e3:+.3f} kPa [{lo[b] / 1e3:+.3f}, {hi[b] / 1e3:+.3f}]"
                for b in range(2)
            ),
            highlight=False,
        )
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
