"""Running a scenario: the integrator settings (:class:`SolverOptions`) and
:func:`integrate_scenario`, which checks a vehicle, scenario and rod offsets and
integrates the car through the scenario (:class:`ScenarioRun`: the raw outputs
and how the run ended).

:func:`lvsim.simulate` (:mod:`lvsim.output.simulation`) makes a
:class:`lvsim.Result` of the run, or raises :class:`SimulationError` with the
partial one; this module knows nothing of the Result, so scenarios stay below
output.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from lvsim import checks, limits
from lvsim.errors import SimulationError, SolverOptionsError, VehicleError
from lvsim.model import status as status_codes
from lvsim.model.car import drive_table, layout
from lvsim.model.car import parameters as car_parameters
from lvsim.model.integrator import solve as integrator
from lvsim.model.vehicle.params import Vehicle
from lvsim.model.vehicle.rods import validate_rods
from lvsim.scenarios.lateral_test import LateralLoadTest, Scenario, ScenarioError

__all__ = [
    "ScenarioRun",
    "SimulationError",
    "SolverOptions",
    "integrate_scenario",
    "validate_rods",
]


#: Largest ``SolverOptions.max_steps`` (a run of 1e9 steps takes hours; the kernel's counter
#: is a 64-bit integer, a Python int beyond it cannot even be passed).
MAX_STEPS = 1_000_000_000


@dataclass(frozen=True)
class SolverOptions:
    """Integrator settings.

    Parameters
    ----------
    rtol : float, default 3e-6
        Relative tolerance of the step control; absolute tolerances are
        ``rtol`` times each state's typical magnitude (10 mm for body motion,
        63 mm/s for its rates, h1_ref for the air mass, P0 for the sub tank
        pressure; :func:`lvsim.model.car.parameters.tolerance_scales`). At 3e-6
        every Table 3 variation lies within 0.5 % of the largest one of a run at
        rtol 1e-8, on both built-in vehicles (``benchmarks/run.py`` measures it).
    output_step : float, default 0.05
        Sampling interval of the time series [s].
    max_step : float, default 2.0
        Largest integration step [s].
    event_tol : float, default 1e-6
        Resolution to which the dead-zone crossings of the levers are located [s].
    first_step : float, default 1e-3
        Initial step [s].
    max_steps : int, default 1_000_000
        Most integration steps of one run, 10 to 1e9 (the compiled kernel counts
        them in a 64-bit integer).
    valves_enabled : bool, default True
        False freezes every LV closed (the passive suspension).
    jacobian_age : int, default 16
        The finite-difference Jacobian is reused for up to this many accepted
        steps, and renewed at once after a rejected step or a valve switch
        (1 renews it at every step).
    structured_solve : bool, default True
        Solve the linear stage equations through the corner blocks and a 6 x 6
        Schur complement (same solution as the dense LU, fewer operations);
        False forces the dense LU (a cross-check).
    """

    rtol: float = 3e-6
    output_step: float = 0.05
    max_step: float = 2.0
    event_tol: float = 1e-6
    first_step: float = 1e-3
    max_steps: int = 1_000_000
    valves_enabled: bool = True
    jacobian_age: int = 16
    structured_solve: bool = True

    def __post_init__(self) -> None:
        bounds = {
            "rtol": (1e-12, 1e-1),
            "output_step": (1e-4, 1e3),
            "max_step": (1e-6, 1e3),
            "event_tol": (1e-12, 1e-1),
            "first_step": (1e-9, 1e2),
        }
        for name, (lo, hi) in bounds.items():
            v = getattr(self, name)
            if not checks.is_number(v) or not math.isfinite(v) or not lo <= v <= hi:
                raise SolverOptionsError(
                    f"solver option {name} = {checks.shown(v)}: allowed {lo:g} to {hi:g}"
                )
            object.__setattr__(self, name, float(v))
        age = checks.integer(
            self.jacobian_age, "solver option jacobian_age", SolverOptionsError, lo=1, hi=1000
        )
        steps = checks.integer(
            self.max_steps, "solver option max_steps", SolverOptionsError, lo=10, hi=MAX_STEPS
        )
        object.__setattr__(self, "jacobian_age", age)
        object.__setattr__(self, "max_steps", steps)
        for name in ("valves_enabled", "structured_solve"):
            value = checks.flag(getattr(self, name), f"solver option {name}", SolverOptionsError)
            object.__setattr__(self, name, value)


@dataclass(frozen=True)
class ScenarioRun:
    """A scenario integrated: the outputs of the run and how it ended.

    Attributes
    ----------
    fields : dict
        The keyword arguments of :class:`lvsim.output.results.Result`: the time
        series, events, integrator counters and the solver's own points, up to
        the end of the scenario or up to the last accepted step before a failure.
    status : int
        :data:`lvsim.model.status.OK`, or the code of the failure
        (:data:`lvsim.model.status.STATUS_MESSAGES`).
    end_time : float
        Time the integration reached [s]: the duration, or where it failed.
    """

    fields: dict[str, Any]
    status: int
    end_time: float

    @property
    def failed(self) -> bool:
        """True when the integrator gave up before the end of the scenario."""
        return self.status != status_codes.OK

    @property
    def failure_message(self) -> str:
        """The reason and time of a failure (the message of :class:`SimulationError`)."""
        return (
            f"simulation failed at t = {self.end_time:.3f} s: "
            f"{status_codes.STATUS_MESSAGES[int(self.status)]}"
        )


def integrate_scenario(
    vehicle: Vehicle | None = None,
    scenario: Scenario | None = None,
    rods_mm: Sequence[float] = (0.0, 0.0, 0.0, 0.0),
    options: SolverOptions | None = None,
) -> ScenarioRun:
    """Integrate a vehicle through a scenario: the arguments of :func:`lvsim.simulate`.

    The arguments are checked and the defaults filled in as :func:`lvsim.simulate`
    documents; a failure of the integrator is not raised but returned
    (``ScenarioRun.failed``) with what was computed up to it.

    Returns
    -------
    ScenarioRun
    """
    vehicle, scenario, options = _checked_arguments(vehicle, scenario, options)
    rods = validate_rods(rods_mm)
    # a scenario of the user's own: its switch and height of the documented types too
    deflated = checks.flag(getattr(scenario, "deflated", False), "deflated", ScenarioError)
    force_height = checks.number(scenario.force_height, "force_height", ScenarioError, unit="m")
    par = car_parameters.pack_parameters(
        vehicle, np.asarray(rods) * 1e-3, force_height, deflated=deflated
    )
    y0 = car_parameters.static_state(vehicle)
    pt, pd = scenario.drive_table(vehicle)
    out_times = _output_times(scenario, options)
    y = y0.copy()
    y_out = np.full((out_times.shape[0], layout.N_STATE), np.nan)
    valve_out = np.zeros((out_times.shape[0], 4), dtype=np.int8)
    stats = np.zeros(status_codes.N_STATS, dtype=np.int64)
    # deflated springs take no air
    kernel_options = car_kernel_options(options, vehicle, valves_enabled=not deflated)
    status, t_stop, n_filled, events, n_events, sol, n_sol = integrator.integrate_car(
        y,
        par,
        pt,
        pd,
        0.0,
        float(scenario.duration),
        out_times,
        y_out,
        valve_out,
        np.array([float(options.first_step)]),
        np.zeros((4, 3), dtype=np.int64),
        np.full(4, np.inf),
        np.zeros((256, 3)),
        stats,
        np.empty((4096, 1 + layout.N_STATE + 4)),
        kernel_options,
    )
    events = events[:n_events]
    sol = sol[:n_sol]
    fields = _result_fields(
        vehicle,
        scenario,
        rods,
        options,
        out_times,
        n_filled,
        y_out,
        valve_out,
        events,
        stats,
        par,
        pt,
        pd,
        sol,
    )
    return ScenarioRun(fields, int(status), float(t_stop))


def car_kernel_options(
    options: SolverOptions,
    vehicle: Vehicle,
    *,
    valves_enabled: bool = True,
    record: bool = True,
) -> integrator.KernelOptions:
    """The car kernel's settings for a run with ``options``: absolute tolerances
    ``rtol`` times each state's typical size (:func:`~lvsim.model.car.parameters.tolerance_scales`),
    the valves on unless ``options`` or ``valves_enabled`` switch them off, the solution
    recorded on the solver's own steps when ``record``."""
    return integrator.KernelOptions(
        rtol=float(options.rtol),
        atol=options.rtol * car_parameters.tolerance_scales(vehicle),
        h_max=float(options.max_step),
        event_tol=float(options.event_tol),
        max_steps=int(options.max_steps),
        valves_enabled=bool(options.valves_enabled) and valves_enabled,
        jac_every=int(options.jacobian_age),
        use_structure=bool(options.structured_solve),
        record=record,
    )


def _checked_arguments(vehicle, scenario, options) -> tuple[Vehicle, Scenario, SolverOptions]:
    """The arguments of :func:`lvsim.simulate` of their documented types, the defaults filled in."""
    if vehicle is None:
        vehicle = Vehicle.default()
    checks.instance(
        vehicle,
        "vehicle",
        VehicleError,
        Vehicle,
        "a Vehicle (Vehicle.default(), Vehicle.load(...))",
    )
    if scenario is None:
        scenario = LateralLoadTest()
    if isinstance(scenario, type):
        raise ScenarioError(
            f"scenario = {scenario.__name__}: a class; give an instance, e.g. {scenario.__name__}()"
        )
    checks.instance(
        scenario,
        "scenario",
        ScenarioError,
        Scenario,
        "a scenario (LateralLoadTest, CurvePassage, TwistTest or an object with duration, "
        "end_window, force_height, force_pattern and drive_table)",
    )
    if options is None:
        options = SolverOptions()
    checks.instance(options, "options", SolverOptionsError, SolverOptions, "a SolverOptions")
    return vehicle, scenario, options


def _output_times(scenario, options) -> np.ndarray:
    """Sample times of a run [s]: every ``options.output_step`` and the end; checks the duration."""
    duration = checks.number(scenario.duration, "duration", ScenarioError, unit="s")
    if not 0.0 < duration <= limits.MAX_DURATION_S:
        raise ScenarioError(
            f"duration {limits.plain(duration)} s: must be > 0 and at most "
            f"{limits.MAX_DURATION_S:g} s"
        )
    rows = limits.output_rows(duration, options.output_step)
    if rows > limits.MAX_OUTPUT_ROWS:
        raise ScenarioError(
            f"duration {duration:g} s at output step {options.output_step:g} s gives {rows} "
            f"time-series rows: at most {limits.MAX_OUTPUT_ROWS} (raise the output step)"
        )
    n_out = int(math.floor(duration / options.output_step + 1e-9)) + 1
    out_times = np.arange(n_out) * options.output_step
    if out_times[-1] < duration - 1e-9:
        out_times = np.append(out_times, duration)
    return out_times


def _result_fields(
    vehicle,
    scenario,
    rods,
    options,
    out_times,
    n_filled,
    y_out,
    valve_out,
    events,
    stats,
    par,
    pt,
    pd,
    sol,
) -> dict[str, Any]:
    """The fields of the run's :class:`~lvsim.output.results.Result` from the integrator's
    outputs (``sol``: its solution record); up to ``n_filled`` samples.

    The inputs at the output rows and the recorded points are those the model
    saw (:func:`lvsim.model.car.drive_table.drive_series`).
    """
    sol_time = sol[:, 0].copy()
    return dict(
        vehicle=vehicle,
        scenario=scenario,
        rods_mm=rods,
        options=options,
        time=out_times[:n_filled],
        states=y_out[:n_filled],
        valve_states=valve_out[:n_filled].astype(np.int64),
        events=np.asarray(events),
        drive=drive_table.drive_series(pt, pd, np.ascontiguousarray(out_times[:n_filled])),
        stats={status_codes.STAT_NAMES[i]: int(stats[i]) for i in status_codes.CAR_STATS},
        parameters=par,
        solution_time=sol_time,
        solution_states=sol[:, 1 : 1 + layout.N_STATE].copy(),
        solution_valves=sol[:, 1 + layout.N_STATE :].astype(np.int64),
        solution_drive=drive_table.drive_series(pt, pd, sol_time),
    )
