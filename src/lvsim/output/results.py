"""Result of a simulation: time series with units, summary indicators, export.

Compute first, plot later: a :class:`Result` holds the raw states at the output
times; every derived quantity (pressures, forces, lever angles, dP) is computed
from them on request by plain numpy functions.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from lvsim import checks
from lvsim.analysis import (
    pressure_differences,
    rod_angles_deg,
    rod_indicators,
    window_mean,
    window_rows,
)
from lvsim.errors import OutputError, ScenarioError
from lvsim.model.car import layout
from lvsim.model.car import parameters as car_parameters
from lvsim.model.car import rhs as car
from lvsim.model.car import wheel_loads as wl
from lvsim.model.jit import python_function
from lvsim.model.physics.air_spring import air_mass, air_spring_pressure
from lvsim.model.physics.leveling_valve import lever_angle
from lvsim.text import printable

__all__ = ["Result", "warp_and_roll"]


def warp_and_roll(variation) -> tuple[float, float]:
    """Warp and roll parts of the variation of the two bogies [Pa].

    warp = (var_1 - var_2)/2, the diagonal part (opposite on the bogies: an
    internal force that unloads wheels); roll = (var_1 + var_2)/2, the part
    with the same sign on both bogies (a roll moment the car body carries).
    """
    v = np.asarray(variation, dtype=float)
    return 0.5 * (v[..., 0] - v[..., 1]), 0.5 * (v[..., 0] + v[..., 1])


def _version() -> str:
    from lvsim._version import __version__

    return __version__


@dataclass(frozen=True, eq=False)
class Result:
    """Outcome of :func:`lvsim.simulate`.

    Attributes
    ----------
    time : ndarray (n,)
        Output times [s].
    states : ndarray (n, N_STATE)
        Model states (layout: :mod:`lvsim.model.car.layout`).
    valve_states : ndarray (n, 4)
        Valve state during the step holding each sample: +1 inlet, 0, -1 exhaust.
    events : ndarray (k, 3)
        Valve state changes: time [s], valve index 0-3, new state.
    drive : ndarray (n, N_DRIVE)
        Inputs at the output times (layout: ``lvsim.model.car.layout.D_*``): lateral
        force [N], roll moment [N m], bogie seat displacements [m].
    parameters : ndarray (N_PAR,)
        The car model's parameter vector of the run (layout:
        ``lvsim.model.car.parameters.CAR_PARAMETERS``); :attr:`parameter_labels`
        names its entries and :attr:`labelled_parameters` gives them by label.
    stats : dict
        Integrator counters (steps, rejected_steps, rhs_evaluations, jacobians,
        lever_crossings).
    solution_time, solution_states, solution_valves, solution_drive : ndarray, optional
        The solution on the solver's own steps (the start, and a quarter, half,
        three quarters and the end of every accepted step, from the dense
        output), with the valve states and inputs there. The summary values
        (:meth:`summary`, :meth:`variation`, :meth:`dp_end`, ...) are computed
        from these points, so they do not depend on ``SolverOptions.output_step``;
        without them, from the samples.
    """

    vehicle: Any
    scenario: Any
    rods_mm: tuple[float, float, float, float]
    options: Any
    time: np.ndarray
    states: np.ndarray
    valve_states: np.ndarray
    events: np.ndarray
    stats: dict
    drive: np.ndarray = field(repr=False)
    parameters: np.ndarray = field(repr=False)
    solution_time: np.ndarray | None = field(default=None, repr=False)
    solution_states: np.ndarray | None = field(default=None, repr=False)
    solution_valves: np.ndarray | None = field(default=None, repr=False)
    solution_drive: np.ndarray | None = field(default=None, repr=False)

    @property
    def on_solution(self) -> Result:
        """This run on the solver's own points (see ``solution_time``); itself without them.

        Every summary value is taken from it, so a summary is the same for any
        output step. The view is made once and kept (not a reference to itself:
        a result without a solution returns itself uncached, so no reference
        cycle holds its arrays after use).
        """
        if self.solution_time is None:
            return self
        view = self.__dict__.get("_solution_view")
        if view is None:
            view = dataclasses.replace(
                self,
                time=self.solution_time,
                states=self.solution_states,
                valve_states=self.solution_valves,
                drive=self.solution_drive,
                solution_time=None,
                solution_states=None,
                solution_valves=None,
                solution_drive=None,
            )
            self.__dict__["_solution_view"] = view
        return view

    # ------------------------------------------------------------------ channels
    @cached_property
    def lateral_force(self) -> np.ndarray:
        """External lateral force at the CG [N]."""
        return self.drive[:, layout.D_FORCE_Y]

    @cached_property
    def _corners(self) -> np.ndarray:
        """(n, 4, 4): body displacement, H, h1, force per spring, from the solver's own code."""
        return car.corner_series(self.states, self.parameters, self.drive)

    @property
    def deflated(self) -> bool:
        """True if the air springs were deflated (emergency springs carry the body)."""
        p = self.parameters
        return bool(p[car_parameters.P_OPTIONS] != 0.0 and p[car_parameters.P_DEFLATED] != 0.0)

    @cached_property
    def corner_heights(self) -> np.ndarray:
        """Body vertical displacement at each air spring, z + y_i (phi +- tau/2) - x_i theta
        [m] (n, 4)."""
        return self._corners[:, :, 0]

    @cached_property
    def seat_heights(self) -> np.ndarray:
        """Vertical displacement of each spring's bogie seat [m] (n, 4): the track's
        input plus the frame's bounce and roll on its primary."""
        return self.corner_heights - (self.spring_heights - self.parameters[car_parameters.P_HREF])

    @cached_property
    def spring_heights(self) -> np.ndarray:
        """Total air spring height H_i (air spring + laminated rubber) [m] (n, 4)."""
        return self._corners[:, :, 1]

    @cached_property
    def air_column_heights(self) -> np.ndarray:
        """Air column height h1_i = H_i - h2_i [m] (n, 4)."""
        return self._corners[:, :, 2]

    @cached_property
    def spring_pressures_abs(self) -> np.ndarray:
        """Absolute air spring pressure P0 h01/h1 [Pa] (n, 4); P0 when deflated."""
        return self._pressures_abs(self.states, self.air_column_heights)

    def _pressures_abs(self, states: np.ndarray, h1: np.ndarray) -> np.ndarray:
        """Absolute air spring pressure P0 h01/h1 [Pa] (m, 4) of the rows ``states`` (m,
        N_STATE) with air column heights ``h1`` [m] (m, 4); P0 when deflated."""
        p0 = self.vehicle.pneumatics.atmospheric_pressure
        if self.deflated:
            return np.full(h1.shape, p0)
        return python_function(air_spring_pressure)(
            states[:, layout.IH01 : layout.IH01 + 4], h1, p0
        )

    @cached_property
    def spring_pressures(self) -> np.ndarray:
        """Gauge air spring pressure p_i [Pa] (n, 4)."""
        return self.spring_pressures_abs - self.vehicle.pneumatics.atmospheric_pressure

    @cached_property
    def spring_forces(self) -> np.ndarray:
        """Vertical spring force on the body [N] (n, 4): A0 (p - P0), or the emergency
        spring's force when deflated."""
        return self._corners[:, :, 3]

    @cached_property
    def sub_tank_pressures(self) -> np.ndarray:
        """Gauge sub tank pressure [Pa] (n, 4)."""
        return (
            self.states[:, layout.IPSUB : layout.IPSUB + 4]
            - self.vehicle.pneumatics.atmospheric_pressure
        )

    @cached_property
    def lever_angles_deg(self) -> np.ndarray:
        """LV lever angle (H - H_ref - e)/L [deg] (n, 4); > 0: corner high (exhaust side)."""
        lever = self.vehicle.leveling_valve.lever_length
        angle = python_function(lever_angle)(
            self.spring_heights - self.parameters[car_parameters.P_HREF],
            np.asarray(self.rods_mm) * 1e-3,
            lever,
        )
        return np.degrees(angle)

    @cached_property
    def frame_motion(self) -> np.ndarray:
        """Bounce [m] and roll [rad] of each bogie frame on its primary (n, 2, 2);
        zero with the frames fixed."""
        s = self.states[:, layout.IFRAME : layout.IFRAME + 4]
        return s.reshape(-1, 2, 2)

    @cached_property
    def air_masses(self) -> np.ndarray:
        """Air mass in each air spring plus its sub tank [kg] (n, 4)."""
        pn = self.vehicle.pneumatics
        rt = pn.gas_constant * pn.temperature
        spring = python_function(air_mass)(
            self.states[:, layout.IH01 : layout.IH01 + 4],
            self.vehicle.air_spring.effective_area,
            pn.atmospheric_pressure,
            pn.temperature,
            pn.gas_constant,
        )
        sub = self.states[:, layout.IPSUB : layout.IPSUB + 4] * self.vehicle.sub_tank.volume / rt
        return spring + sub

    @cached_property
    def body_on_bogie_forces(self) -> np.ndarray:
        """Loads on each bogie frame (n, 2, 7), :func:`lvsim.model.car.rhs.frame_loads`."""
        return car.frame_loads_series(
            np.ascontiguousarray(self.states),
            self.parameters,
            np.ascontiguousarray(self.drive),
        )

    @cached_property
    def bogie_kinematics(self) -> dict[str, np.ndarray]:
        """Track inputs of the bogies at the output times (zeros for bogies fixed level).

        Keys ``lateral_acceleration`` (n, 2) [m/s^2], ``bogie_roll`` (n, 2) [rad],
        ``wheelset_roll`` (n, 4) [rad], ``roll_acceleration`` (n, 2) [rad/s^2];
        see :func:`lvsim.model.car.wheel_loads.wheel_loads`.
        """
        provider = getattr(self.scenario, "bogie_kinematics", None)
        given = provider(self.vehicle, self.time) if provider is not None else {}
        n = self.time.size
        return {
            "lateral_acceleration": given.get("lateral_acceleration", np.zeros((n, 2))),
            "bogie_roll": given.get("bogie_roll", np.zeros((n, 2))),
            "wheelset_roll": given.get("wheelset_roll", np.zeros((n, 4))),
            "roll_acceleration": given.get("roll_acceleration", np.zeros((n, 2))),
        }

    @cached_property
    def wheel_loads(self) -> np.ndarray:
        """The eight wheel loads Q [N] (n, 8).

        Order :data:`~lvsim.model.car.wheel_loads.WHEEL_LABELS`.
        """
        return wl.wheel_loads(self.vehicle, self.body_on_bogie_forces, **self.bogie_kinematics)

    @cached_property
    def wheel_imbalance(self) -> np.ndarray:
        """Wheel load imbalance per axle (Q_L - Q_R)/(Q_L + Q_R) [-] (n, 4)."""
        return wl.axle_imbalance(self.wheel_loads)

    @cached_property
    def wheel_unloading(self) -> np.ndarray:
        """Largest dQ/Q0 of each bogie's wheels, Q0 the wheel loads at t = 0 [-] (n, 2)."""
        return wl.max_unloading(self.wheel_loads, self.wheel_loads[0])

    def _window(self, end_window: float | None) -> float:
        """The end window [s]: the scenario's, or ``end_window`` checked (a number in (0,
        duration], :mod:`lvsim.checks`)."""
        if end_window is None:
            return float(self.scenario.end_window)
        duration = float(self.time[-1])
        return checks.number(
            end_window, "end_window", ScenarioError, lo=0.0, lo_open=True, hi=duration, unit="s"
        )

    def wheel_loads_end(self, end_window: float | None = None) -> np.ndarray:
        """Mean wheel loads over the last ``end_window`` seconds of the run [N] (8,)."""
        if self.on_solution is not self:
            return self.on_solution.wheel_loads_end(end_window)
        window = self._window(end_window)
        t_end = float(self.time[-1])
        return window_mean(self.time, self.wheel_loads, t_end - window, t_end)

    @cached_property
    def pressure_differences(self) -> np.ndarray:
        """dP_1 = p_1 - p_2 and dP_2 = p_3 - p_4 [Pa] (n, 2)."""
        return pressure_differences(self.spring_pressures)

    def _pressure_differences_at(self, rows: slice) -> np.ndarray:
        """``pressure_differences[rows]`` [Pa] (m, 2), from those rows alone unless the
        series is at hand.

        Every step of the series (the corners, P0 h01/h1, the gauge pressure, the
        differences) is taken row by row, so the rows alone give the same numbers;
        the summary needs a few windows of a run, not its whole series.
        """
        if "pressure_differences" in self.__dict__:
            return self.pressure_differences[rows]
        states = self.states[rows]
        if "_corners" in self.__dict__:
            h1 = self.air_column_heights[rows]
        else:
            h1 = car.corner_series(states, self.parameters, self.drive[rows])[:, :, 2]
        gauge = self._pressures_abs(states, h1) - self.vehicle.pneumatics.atmospheric_pressure
        return pressure_differences(gauge)

    def _window_mean_dp(self, t_start: float, t_stop: float) -> np.ndarray:
        """Mean dP per bogie over [t_start, t_stop] [Pa] (:func:`lvsim.analysis.window_mean`),
        from the window's rows (:func:`lvsim.analysis.window_rows`)."""
        rows = window_rows(self.time, t_start, t_stop)
        return window_mean(self.time[rows], self._pressure_differences_at(rows), t_start, t_stop)

    # ------------------------------------------------------------------ labels
    #: Name of each column of ``states``, units in it (``lvsim.model.car.layout.STATE_LABELS``).
    state_labels = layout.STATE_LABELS
    #: Name of each column of ``drive``, units in it (``lvsim.model.car.layout.DRIVE_LABELS``).
    drive_labels = layout.DRIVE_LABELS
    #: Label of each entry of ``parameters``, ``"label [unit]"``
    #: (``lvsim.model.car.parameters.CAR_PARAMETERS``).
    parameter_labels = car_parameters.CAR_PARAMETERS.labels

    @property
    def labelled_parameters(self) -> dict[str, float]:
        """The run's car parameters by label, ``{"car body mass m [kg]": 21750.0, ...}``."""
        return dict(zip(self.parameter_labels, map(float, self.parameters), strict=True))

    def state(self, name: str) -> np.ndarray:
        """State ``name`` at the output times; ``state("roll_rad")`` is ``states[:, IROLL]``."""
        if name not in layout.STATE_LABELS:
            raise KeyError(f"unknown state {name!r}; states: " + ", ".join(layout.STATE_LABELS))
        return self.states[:, layout.STATE_LABELS.index(name)]

    def drive_input(self, name: str) -> np.ndarray:
        """Input ``name`` at the output times, e.g. ``drive_input("lateral_force_n")``."""
        if name not in layout.DRIVE_LABELS:
            raise KeyError(f"unknown input {name!r}; inputs: " + ", ".join(layout.DRIVE_LABELS))
        return self.drive[:, layout.DRIVE_LABELS.index(name)]

    @property
    def channel_labels(self) -> tuple[str, ...]:
        """Names of the channels (columns) of :meth:`timeseries`, units in the names."""
        return tuple(str(c) for c in self.timeseries().columns)

    # ------------------------------------------------------------------ tables
    def timeseries(self):
        """All channels as a pandas DataFrame, units in the column names."""
        import pandas as pd

        s = self.states
        cols: dict[str, np.ndarray] = {
            "time_s": self.time,
            "lateral_force_n": self.lateral_force,
            "x_mm": s[:, layout.IX] * 1e3,
            "y_mm": s[:, layout.IY] * 1e3,
            "z_mm": s[:, layout.IZ] * 1e3,
            "roll_deg": np.degrees(s[:, layout.IROLL]),
            "pitch_deg": np.degrees(s[:, layout.IPITCH]),
            "yaw_deg": np.degrees(s[:, layout.IYAW]),
        }
        for i in range(4):
            n = i + 1
            cols[f"height{n}_m"] = self.spring_heights[:, i]
            cols[f"p{n}_pa"] = self.spring_pressures[:, i]
            cols[f"force{n}_n"] = self.spring_forces[:, i]
            cols[f"psub{n}_pa"] = self.sub_tank_pressures[:, i]
            cols[f"lever{n}_deg"] = self.lever_angles_deg[:, i]
            cols[f"valve{n}_state"] = self.valve_states[:, i]
            cols[f"air_mass{n}_kg"] = self.air_masses[:, i]
            cols[f"air_in{n}_kg"] = s[:, layout.IAIRIN + i]
            cols[f"air_out{n}_kg"] = s[:, layout.IAIROUT + i]
        cols["dp1_pa"] = self.pressure_differences[:, 0]
        cols["dp2_pa"] = self.pressure_differences[:, 1]
        cols["twist_deg"] = np.degrees(s[:, layout.ITWIST])
        for k, label in enumerate(wl.WHEEL_LABELS):
            cols[f"wheel_load_{label}_n"] = self.wheel_loads[:, k]
        for a in range(4):
            cols[f"wheel_imbalance_axle{a + 1}"] = self.wheel_imbalance[:, a]
        for b in range(2):
            cols[f"unloading_bogie{b + 1}"] = self.wheel_unloading[:, b]
        q0 = self.wheel_loads[0]
        for k, label in enumerate(wl.WHEEL_LABELS):
            cols[f"q_over_q0_{label}"] = self.wheel_loads[:, k] / q0[k]
        for k, label in enumerate(wl.WHEEL_LABELS):
            cols[f"dq_over_q0_{label}"] = wl.unloading(self.wheel_loads[:, k], q0[k])
        extra = getattr(self.scenario, "timeseries_extra", None)
        if extra is not None:  # e.g. the along-track columns of a curve passage
            cols.update(extra(self))
        return pd.DataFrame(cols)

    # ------------------------------------------------------------------ summary
    def valve_openings(self) -> np.ndarray:
        """Number of openings (inlet or exhaust) of each valve (4,)."""
        counts = [0, 0, 0, 0]
        for _, i, state in np.asarray(self.events, dtype=float).tolist():  # floats: fast loop
            if state != 0:
                counts[int(i)] += 1
        return np.array(counts, dtype=int)

    def valve_open_time(self) -> np.ndarray:
        """Total time each valve was open [s] (4,): from each opening (the first event with
        a state other than 0 while closed) to the next closing (state 0), the last
        opening of a valve still open to the end of the run."""
        total = [0.0, 0.0, 0.0, 0.0]
        opened = [math.nan, math.nan, math.nan, math.nan]
        for t, i, state in np.asarray(self.events, dtype=float).tolist():  # floats: fast loop
            i = int(i)
            if state != 0 and math.isnan(opened[i]):
                opened[i] = t
            elif state == 0 and not math.isnan(opened[i]):
                total[i] += t - opened[i]
                opened[i] = math.nan
        t_end = float(self.time[-1])
        for i in range(4):
            if not math.isnan(opened[i]):
                total[i] += t_end - opened[i]
        return np.array(total)

    def dp_start(self) -> np.ndarray:
        """dP per bogie before the force is applied (t = 0) [Pa]."""
        if self.on_solution is not self:
            return self.on_solution.dp_start()
        return self._pressure_differences_at(slice(0, 1))[0].copy()

    def dp_end(self, end_window: float | None = None) -> np.ndarray:
        """Mean dP per bogie over the last ``end_window`` seconds of the run [Pa]."""
        if self.on_solution is not self:
            return self.on_solution.dp_end(end_window)
        window = self._window(end_window)
        t_end = float(self.time[-1])
        return self._window_mean_dp(t_end - window, t_end)

    def dp_peak(self, end_window: float | None = None) -> np.ndarray:
        """Mean dP per bogie over the last ``end_window`` seconds of the hold at peak force [Pa].

        The hold is the longest one at the peak force within the run (ties: the
        last; :meth:`lvsim.scenarios.ForcePattern.peak_hold`): a step load held to
        the end of the run gives the mean over the run's last window. A hold
        shorter than the window is averaged over its whole length; a pattern
        with a single peak point gives the value at that instant.
        """
        if self.on_solution is not self:
            return self.on_solution.dp_peak(end_window)
        window = self._window(end_window)
        interval = getattr(self.scenario, "peak_interval", None)
        if interval is not None:
            start, stop = interval()
        else:
            start, stop = self.scenario.force_pattern.peak_hold(end=float(self.time[-1]))
        stop = min(stop, float(self.time[-1]))
        t0 = max(start, stop - window)
        if stop - t0 < 1e-9:
            rows = window_rows(self.time, stop, stop)
            dp = self._pressure_differences_at(rows)
            return np.array([np.interp(stop, self.time[rows], dp[:, b]) for b in range(2)])
        return self._window_mean_dp(t0, stop)

    def variation(self, end_window: float | None = None) -> np.ndarray:
        """Amount of pressure difference variation per bogie, dP(end) - dP(start) [Pa]."""
        if self.on_solution is not self:
            return self.on_solution.variation(end_window)
        return self.dp_end(end_window) - self.dp_start()

    def summary(self, end_window: float | None = None) -> dict:
        """Summary with the keys of ``summary.json`` (SI; pressures Pa, angles deg)."""
        if self.on_solution is not self:
            return self.on_solution.summary(end_window)
        lever = self.vehicle.leveling_valve.lever_length
        e_lr, e_diag = rod_indicators(rod_angles_deg(self.rods_mm, lever))
        window = self._window(end_window)
        s = self.states
        last = s[-1]
        dp_start = self.dp_start()
        dp_end = self.dp_end(window)
        variation = dp_end - dp_start  # :meth:`variation`, from the values at hand
        warp, roll = warp_and_roll(variation)
        return {
            "rods_mm": [float(r) for r in self.rods_mm],
            "e_lr_deg": float(e_lr),
            "e_diag_deg": float(e_diag),
            "dp_start_pa": _floats(dp_start),
            "dp_peak_pa": _floats(self.dp_peak(window)),
            "dp_end_pa": _floats(dp_end),
            "variation_pa": _floats(variation),
            "variation_warp_pa": float(warp),
            "variation_roll_pa": float(roll),
            "max_roll_deg": float(np.degrees(np.max(np.abs(s[:, layout.IROLL])))),
            "max_lateral_mm": float(np.max(np.abs(s[:, layout.IY])) * 1e3),
            "valve_openings": [int(c) for c in self.valve_openings()],
            "valve_open_time_s": _floats(self.valve_open_time()),
            "air_from_main_tank_kg": float(np.sum(last[layout.IAIRIN : layout.IAIRIN + 4])),
            "air_to_atmosphere_kg": float(np.sum(last[layout.IAIROUT : layout.IAIROUT + 4])),
            "peak_force_n": float(self.scenario.force_pattern.peak_force),
            "duration_s": float(self.time[-1]),
            "end_window_s": float(window),
            "solver": dict(self.stats),
            **self._wheel_summary(window),
            **self._load_check(),
            "lvsim_version": _version(),
            "vehicle_name": getattr(self.vehicle, "name", None),
            "vehicle_source": getattr(self.vehicle, "source", None),
        }

    def _load_check(self) -> dict:
        """``load_applied_at_end`` and ``warnings``: is the force still on in the end window?"""
        from lvsim.scenarios.lateral_test import load_at_end

        try:
            applied, released = load_at_end(self.scenario, self.vehicle)
        except (AttributeError, TypeError):  # a scenario without a drive table
            return {"load_applied_at_end": False, "warnings": []}
        if applied is None:
            return {"load_applied_at_end": False, "warnings": []}
        need = (
            f"; a duration of at least {released + self.scenario.end_window:g} s is needed"
            if released is not None
            else ""
        )
        return {
            "load_applied_at_end": True,
            "warnings": [
                f"the run ends while the lateral force is still applied (up to "
                f"{abs(applied) / 1e3:.3g} kN in the last {self.scenario.end_window:g} s): "
                f"dp_end_pa and variation_pa are not after-unloading values{need}"
            ],
        }

    def _wheel_summary(self, window: float) -> dict:
        """Wheel load keys of the summary (docs/model.md section 9)."""
        limits = self.vehicle.wheel_load_limits
        q_start = self.wheel_loads[0]
        q_end = self.wheel_loads_end(window)
        imbalance_end = wl.axle_imbalance(q_end)
        # the largest over the run, bogie by bogie: a column's 1-D maximum is 13 x faster
        # than the maximum along axis 0 of the (n, 2) series; a maximum does not depend
        # on the order it is taken in (but for the sign of a zero: +0 here, dQ = 0 at t = 0)
        unloading = np.array([np.max(self.wheel_unloading[:, b]) for b in range(2)])
        out = {
            "wheel_load_n": {"start": _floats(q_start), "end": _floats(q_end)},
            "wheel_imbalance_start": _floats(wl.axle_imbalance(q_start)),
            "wheel_imbalance_end": _floats(imbalance_end),
            "max_unloading": _floats(unloading),
            "wheel_load_checks": {
                "imbalance_limit": float(limits.imbalance),
                "imbalance_end_ok": bool(np.all(np.abs(imbalance_end) <= limits.imbalance)),
                "unloading_limit": float(limits.unloading),
                "unloading_ok": bool(np.all(unloading <= limits.unloading)),
            },
        }
        extra = getattr(self.scenario, "summary_extra", None)
        if extra is not None:
            out.update(extra(self, window))
        return out

    # ------------------------------------------------------------------ notebooks
    def plot(self, axes=None):
        """The four standard panels: force, dP per bogie, levers with the dead zone, wheel loads.

        Draws the stored samples (:func:`lvsim.output.plots.plot_result`); nothing is
        simulated again.

        Parameters
        ----------
        axes : four matplotlib Axes, optional
            Where to draw; a new figure if omitted.

        Returns
        -------
        matplotlib.figure.Figure
        """
        from lvsim.output.plots import plot_result

        return plot_result(self, axes)

    def _repr_html_(self) -> str:
        """Summary table for a notebook, from the stored solution (no new simulation)."""
        from lvsim.output.report import repr_html

        try:
            rows = _summary_rows(self.summary(), self)
        except Exception as exc:  # a notebook repr must never raise
            return repr_html("lvsim Result", [{"quantity": "summary", "value": f"n/a ({exc})"}])
        return repr_html(
            f"lvsim Result: {type(self.scenario).__name__}, {printable(self.vehicle.label)}",
            rows,
            note="result.plot(): force, dP, levers, wheel loads; result.timeseries(): every "
            "channel; result.summary(): these numbers and more.",
        )

    # ------------------------------------------------------------------ export
    def write(
        self,
        out_dir: str | Path,
        csv: bool = False,
        end_window: float | None = None,
        *,
        overwrite: bool = False,
    ) -> dict:
        """Write ``timeseries.parquet`` (and ``.csv``) and ``summary.json`` to ``out_dir``.

        Through lvsim's output policy (:class:`lvsim.output.files.OutputFolder`,
        the same as ``lvsim run --out``): a folder holding earlier results is
        refused unless ``overwrite``; the files are written in a private staging
        folder and moved into place together with ``lvsim-manifest.json``, so an
        interrupted write leaves the earlier results; nothing is written through
        a link. Returns the summary.

        Raises
        ------
        lvsim.errors.OutputError
            The folder holds earlier results (without ``overwrite``), is a link,
            or another lvsim is writing into it.
        lvsim.errors.OutputWriteError
            Writing failed (disk full, no permission); names the file.
        """
        from lvsim.output.files import OutputFolder

        checks.instance(
            out_dir, "out_dir", OutputError, (str, os.PathLike), "a folder path (str or Path)"
        )
        csv = checks.flag(csv, "csv", OutputError)
        overwrite = checks.flag(overwrite, "overwrite", OutputError)
        if end_window is not None:
            self._window(end_window)
        folder = OutputFolder(out_dir, "run", overwrite=overwrite, option="out_dir")
        with folder.staging() as stage:
            summary = self._write_files(stage, csv=csv, end_window=end_window)
        return summary

    def _write_files(
        self, out_dir: str | Path, csv: bool = False, end_window: float | None = None
    ) -> dict:
        """Write the run's files into ``out_dir``, a private staging folder (no checks)."""
        out = Path(out_dir)
        table = self.timeseries()
        table.to_parquet(out / "timeseries.parquet", index=False)
        if csv:
            table.to_csv(out / "timeseries.csv", index=False)
        summary = self.summary(end_window)
        (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")
        return summary


def _summary_rows(summary: dict, result: Result) -> list[dict[str, str]]:
    """The rows of :meth:`Result._repr_html_`: quantity, value, limit, verdict."""

    def pair(values, scale: float = 1e-3, spec: str = "+.3f") -> str:
        return " / ".join(format(v * scale, spec) for v in values)

    checks = summary["wheel_load_checks"]
    imb = summary["wheel_imbalance_end"]
    axle = int(np.argmax(np.abs(imb)))
    imb_limit = f"{checks['imbalance_limit'] * 100:g} %"
    unl_limit = f"{checks['unloading_limit']:g}"
    rows = [
        {"quantity": "rods e1..e4 [mm]", "value": ", ".join(f"{r:g}" for r in result.rods_mm)},
        {
            "quantity": "e_LR / e_diag [deg]",
            "value": f"{summary['e_lr_deg']:+.3f} / {summary['e_diag_deg']:+.3f}",
        },
        {"quantity": "peak lateral force [kN]", "value": f"{summary['peak_force_n'] / 1e3:g}"},
        {"quantity": "dP start, bogie 1 / 2 [kPa]", "value": pair(summary["dp_start_pa"])},
        {"quantity": "dP at peak, bogie 1 / 2 [kPa]", "value": pair(summary["dp_peak_pa"])},
        {"quantity": "dP end, bogie 1 / 2 [kPa]", "value": pair(summary["dp_end_pa"])},
        {"quantity": "variation, bogie 1 / 2 [kPa]", "value": pair(summary["variation_pa"])},
        {
            "quantity": f"worst axle imbalance at the end (axle {axle + 1})",
            "value": f"{imb[axle] * 100:+.2f} %",
            "limit": imb_limit,
            "verdict": "OK" if checks["imbalance_end_ok"] else f"EXCEEDS limit {imb_limit}",
        },
        {
            "quantity": "max dQ/Q0, bogie 1 / 2",
            "value": pair(summary["max_unloading"], 1.0, ".3f"),
            "limit": unl_limit,
            "verdict": "OK" if checks["unloading_ok"] else f"EXCEEDS limit {unl_limit}",
        },
        {"quantity": "max roll [deg]", "value": f"{summary['max_roll_deg']:.3f}"},
        {
            "quantity": "valve openings (LV 1..4)",
            "value": ", ".join(str(c) for c in summary["valve_openings"]),
        },
        {
            "quantity": "air from the main tank [g]",
            "value": f"{summary['air_from_main_tank_kg'] * 1e3:.1f}",
        },
        {"quantity": "duration [s]", "value": f"{summary['duration_s']:g}"},
    ]
    for w in summary.get("warnings", []):
        rows.append({"quantity": "warning", "value": w, "verdict": "warning"})
    for row in rows:
        row.setdefault("limit", "")
        row.setdefault("verdict", "")
    return rows


def _floats(a) -> list[float]:
    return [float(x) for x in np.asarray(a).ravel()]
