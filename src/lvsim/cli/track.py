"""``lvsim curve`` and ``lvsim twist``: a curve passage and the twisted-track test.

Registered into :data:`lvsim.cli.main.app` when :mod:`lvsim.cli` is imported.
"""

from __future__ import annotations

import math
from typing import Annotated

import typer

from lvsim import limits
from lvsim.cli.main import app, handle_errors
from lvsim.cli.options import (
    OverwriteOpt,
    RodsOpt,
    VehicleOpt,
    _check_finite,
    _check_run_size,
    _in_range,
    load_vehicle,
    parse_rods,
)
from lvsim.cli.results import (
    _load_warnings,
    _print_summary,
    _print_wheel_loads,
    _wheel_verdict_lines,
    _write_run,
)
from lvsim.errors import InputError
from lvsim.limits import plain
from lvsim.output.files import OutputFolder
from lvsim.scenarios.simulation import SolverOptions, simulate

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
