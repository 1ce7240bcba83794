"""Calibration: fit vehicle parameters to measured stationary-test records.

Pipeline: records -> targets (model inputs and measured channels on a grid)
-> staged robust least squares over chosen parameters -> fitted vehicle,
uncertainty, residuals, overlay plot (:func:`fit_records`, :func:`write_fit`).

Model inputs from the record
----------------------------
Each record is simulated with its own inputs: the measured lateral force
(re-zeroed on the rest before loading, then *fitted* by a piecewise-linear
pattern, :func:`force_pattern_from_record`) and the rod offsets e_i from the
lever readings at rest before loading. The lever angle is
lambda_i = (H_i - H_ref - e_i) / L_lever (MODEL.md 4; a reading > 0: corner
high), so at rest, the corner at its reference height, a lever reads
lambda_i = -e_i / L_lever, and the rod offset is minus the lever-tip reading,
e_i = -L_lever * lambda_i (e_i > 0: longer rod, which holds its corner
higher; :attr:`lvsim.measured.RecordAnalysis.rods_mm`). The model starts in
static equilibrium, as the car does before the test.

Why the force is fitted and not copied: the lightly damped lateral/roll mode
of the car body keeps the levers swinging across the dead-zone boundary
during the hold, and whether a valve opens (the request must last the dead
time without interruption) then hangs on a few newtons of input. The raw
samples (load cell noise) or a smoothed copy (rounded ramp corners) change the
valve events and the whole later trajectory; a fitted spline with few knots
does not.

Residuals
---------
The valve logic (dead zone, on-delay) makes the model a hybrid system: a
parameter change moves the instants at which the valves open and close, and
now and then adds or removes an opening; after that the trajectories part
for the rest of the record. The residuals are therefore continuous in the
parameters only piecewise, with jumps, and near the optimum the cost is a
narrow valley (a few percent wide in the valve areas over a 200 s record)
between plateaus. Three choices keep the fit in it:

- residuals on a fixed time grid: both the measured and the simulated
  channels are averaged over bins of ``grid_step_s`` (default 0.5 s;
  trapezoid means on the actual samples, so irregular sampling is fine and
  noise averages out); a valve event shifted by a fraction of a bin changes a
  residual by a fraction of its step, instead of moving a sample across a
  switching edge;
- pressures enter as changes from their mean over the rest before loading,
  ``p_i(t) - p_i(rest)`` (this removes the transducers' zero offsets and the
  static load distribution, which the model does not know), divided by
  ``pressure_scale_pa`` (default 1 kPa); levers as lever-tip displacement
  [mm] (zero = centre of the dead zone), divided by ``lever_scale_mm``
  (default 1 mm): with these scales a 1 % change of a valve area moves both
  groups by similar amounts; the loss is robust (``soft_l1``, quadratic up to
  ``f_scale`` = 0.1 scaled units = 100 Pa or 0.1 mm, a few times the noise of
  a bin mean, linear beyond), so the stretches where a valve event is
  mismatched, or where the trajectories have parted (below), count by their
  size and not by its square;
- growing time windows (``stages``, :data:`STAGES`): first up to two thirds
  of the loading ramp, where only the first valve openings have happened and
  the cost is smooth over +-20 % of the valve areas; then to the end of the
  ramp, the end of the hold and the whole record, each stage starting from
  the previous optimum, which lies in the next stage's valley. Early windows
  are also cheap: the model is run only up to the window's end. In every
  stage but the last a weak pull (``stage_prior``, about 20 %) holds the
  parameters near the stage's start, so that one that a window hardly sees
  (the sub tank orifice during the first openings) does not drift away;
  before every stage a coarse search (``scan_factors``: each parameter alone
  times 0.8, 0.9, 1.1 and 1.25, evaluated in parallel) picks the stage's
  start, which steps over the plateaus of the cost where its gradient is 0.

What to expect: even at the true parameters the model follows a record
event by event only for a while. The levers of this model swing across the
dead-zone boundary for the whole hold (a lightly damped lateral/roll mode),
so a few newtons of force error or a micrometre of rod offset can change a
valve decision, after which the two trajectories part. The robust loss keeps
such stretches from dominating. On synthetic records (12 fits of two
random 120 s records each, pressure noise 100 or 300 Pa, the three areas
started 3-16 % off) the valve areas came back within 0.5 % and the sub tank
orifice within 4.3 % (10 of 12 within 1.6 %), at 100-280 evaluations (figures
for a car with the seed's pure orifice). Fit several records: their valve
events part at different times.

Which parameters a record determines depends on the car. In the built-in
``default`` car (MODEL.md 12) the sub tank connection has a laminar resistance
in series with the orifice, and at the flows of a stationary test the laminar
term dominates: on two 120 s synthetic records, changing ``alpha_sub`` by
+-15 % moved the residual RMS by less than 0.1 Pa (15 Pa of noise), so the fit
returns it with a large standard error and it can sit 10 % off;
``sub_tank.laminar_resistance`` (2 % moves the RMS by 1 Pa or more) and the
two valve areas came back within 0.6 %. Fit ``alpha_sub`` on a car whose
connection is the orifice (``seed``, or ``sub_tank.laminar_resistance = 0``).

Parameters and derivatives
--------------------------
Parameters are fitted in log space, ``u = ln(x / x_start)``, when their
allowed range is positive (areas, volumes, stiffnesses), else linearly in
units of ``|x_start|`` (or 1). The search bounds are the parameter's allowed
range (``Vehicle.numeric_fields()``) intersected with
``[x_start / search_factor, x_start * search_factor]`` (default 10). The
Jacobian is a forward difference with a *relative* step of ``diff_step`` = 3 %
(not the square root of machine epsilon that scipy would use): the step must
span the small jumps so that the difference measures the trend, not a jump.
Its columns (times the records) are evaluated in parallel in worker processes
(:class:`Evaluator`, ``spawn`` start method: a script that calls
:func:`fit_records` needs the usual ``if __name__ == "__main__":`` guard),
each of which loads the compiled model once.

Optimizer: ``scipy.optimize.least_squares``, trust-region reflective (``trf``)
with bounds and the robust loss. Uncertainty: the standard error of ``u``
from ``s^2 (J^T J)^-1``, ``J`` the finite-difference Jacobian at the optimum
(whole record), ``s^2 = |r|^2 / (m - n)`` the residual variance; as a
relative error of ``x`` for log-scaled parameters. Residuals of neighbouring
bins are correlated (model error is smooth in time), so these are lower
bounds of the real uncertainty.
"""

from __future__ import annotations

import json
import math
import os
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass, field
from multiprocessing import get_context
from pathlib import Path
from typing import Any

import numpy as np

from lvsim import limits
from lvsim.errors import FitError
from lvsim.limits import plain
from lvsim.measured import ColumnMapping, RecordError, analyze_record, read_record
from lvsim.model.params import Vehicle, VehicleError
from lvsim.scenarios.lateral_test import ForcePattern, LateralLoadTest, ScenarioError
from lvsim.scenarios.simulation import SimulationError, SolverOptions, simulate

__all__ = [
    "ALIASES",
    "STAGES",
    "Evaluator",
    "FitError",
    "FitOptions",
    "FitResult",
    "FitTarget",
    "bin_means",
    "check_start_values",
    "fit_records",
    "force_pattern_from_record",
    "insensitive_parameters",
    "plot_fit_overlay",
    "prepare_target",
    "resolve_parameters",
    "simulate_target",
    "write_fit",
]

ALIASES: dict[str, str] = {
    "alpha_in": "leveling_valve.inlet_area",
    "alpha_ex": "leveling_valve.exhaust_area",
    "alpha_sub": "sub_tank.orifice_area",
}
"""Short parameter names accepted by :func:`resolve_parameters` (seed symbols)."""

ALIAS_OF: dict[str, str] = {v: k for k, v in ALIASES.items()}

_LOSSES = ("linear", "soft_l1", "huber", "cauchy", "arctan")
#: Largest values of fit options (CLI option in brackets) beyond which the cost
#: overflows or the residuals vanish: a robust-loss scale of 1e6 scaled units is
#: a plain quadratic loss already; a pressure or lever scale beyond these makes
#: every residual zero to double precision (dP is at most ~1e6 Pa, levers ~1e3 mm).
_OPTION_UPPER: dict[str, float] = {"f_scale": 1e6, "pressure_scale_pa": 1e12}
#: The ``lvsim fit`` option of each fit option, named in its error messages.
_CLI_OPTION = {
    "grid_step_s": "--grid-step",
    "pressure_scale_pa": "--pressure-scale",
    "lever_scale_mm": "--lever-scale",
    "diff_step": "--diff-step",
    "f_scale": "--f-scale",
    "end_window": "--end-window",
    "loss": "--loss",
    "max_evaluations": "--max-evaluations",
    "workers": "--workers",
    "stages": "--stages",
}


def _option(name: str) -> str:
    """``fit option NAME (--cli-option)``: the field and what the user typed."""
    cli = _CLI_OPTION.get(name)
    return f"fit option {name} ({cli})" if cli else f"fit option {name}"


STAGES: dict[str, str] = {
    "ramp": "up to two thirds of the loading ramp (the first valve openings)",
    "loading": "up to the end of the loading ramp plus settle_s",
    "hold": "up to the end of the hold at peak force",
    "unloading": "up to the end of the unloading ramp plus settle_s",
    "all": "the whole record",
}
"""Fitting stages: each fits the residuals on a growing time window of every
record, starting from the previous stage's optimum."""


# --------------------------------------------------------------------------- options


@dataclass(frozen=True)
class FitOptions:
    """Settings of the calibration (see the module docstring for the method).

    Parameters
    ----------
    grid_step_s : float, default 0.5
        Bin width of the residual grid [s].
    pressure_scale_pa : float, default 1000.0
        Pressure residuals are divided by this [Pa].
    lever_scale_mm : float, default 1.0
        Lever residuals are divided by this [mm]; ``inf`` leaves the levers out.
    diff_step : float, default 0.03
        Relative finite-difference step of the Jacobian [-].
    loss : str, default "soft_l1"
        ``least_squares`` loss: linear, soft_l1, huber, cauchy, arctan.
    f_scale : float, default 0.1
        Residual size where the robust loss turns from quadratic to linear
        [scaled units: 0.1 is 100 Pa or 0.1 mm with the default scales].
    max_evaluations : int, default 40
        Most residual evaluations by the optimizer (Jacobians not counted).
    search_factor : float, default 10.0
        Search bounds ``[x_start / f, x_start * f]`` within the allowed range [-].
    x_tol : float, default 1e-3
        Stop when the step in the scaled parameters is below this (0.1 %) [-].
    f_tol : float, default 1e-4
        Stop when the cost falls by less than this share [-].
    force_tolerance_n : float, default 100.0
        Breakpoint tolerance of the force pattern fitted to the measured force
        (:func:`force_pattern_from_record`) [N].
    end_window : float, default 10.0
        End window of the record analysis [s] (reported, not fitted).
    rtol : float, default 1e-6
        Integrator tolerance of the model runs.
    workers : int or None, default None
        Worker processes; None uses one per CPU (at most the number of
        parallel runs); 1 evaluates in this process.
    stages : tuple of str, default ("ramp", "loading", "hold", "all")
        Time windows fitted one after the other (:data:`STAGES`), each from the
        previous optimum; ``max_evaluations`` applies to each.
    settle_s : float, default 5.0
        Time after the end of a ramp added to the ``loading`` and
        ``unloading`` windows [s].
    stage_prior : float or None, default 0.2
        Width of a weak pull of the parameters back to each stage's start
        values, in every stage but the last (one residual ``(u - u_start) /
        stage_prior`` per parameter; ``u`` is ``ln x`` for log-scaled
        parameters, so 0.2 is about 20 %). It keeps a parameter that a short
        window hardly sees (the sub tank orifice during the first valve
        openings) from drifting far; None switches it off [scaled units].
    scan_factors : tuple of float, default (0.8, 0.9, 1.1, 1.25)
        Before each stage, the stage's cost is also evaluated with each
        parameter alone multiplied by these factors (for linearly scaled
        parameters: moved by ``(f - 1) |x_start|``), all in parallel, and the
        stage starts from the best point: a coarse search that steps over a
        plateau of the cost, where the gradient says nothing. () switches it
        off [-].
    """

    grid_step_s: float = 0.5
    pressure_scale_pa: float = 1000.0
    lever_scale_mm: float = 1.0
    diff_step: float = 0.03
    loss: str = "soft_l1"
    f_scale: float = 0.1
    max_evaluations: int = 40
    search_factor: float = 10.0
    x_tol: float = 1e-3
    f_tol: float = 1e-4
    force_tolerance_n: float = 100.0
    end_window: float = 10.0
    rtol: float = 1e-6
    workers: int | None = None
    stages: tuple[str, ...] = ("ramp", "loading", "hold", "all")
    settle_s: float = 5.0
    stage_prior: float | None = 0.2
    scan_factors: tuple[float, ...] = (0.8, 0.9, 1.1, 1.25)

    def __post_init__(self) -> None:
        positive = (
            "grid_step_s",
            "pressure_scale_pa",
            "lever_scale_mm",
            "diff_step",
            "f_scale",
            "x_tol",
            "f_tol",
            "force_tolerance_n",
            "end_window",
            "rtol",
        )
        for name in positive:
            v = getattr(self, name)
            ok = isinstance(v, int | float) and not isinstance(v, bool) and v > 0
            if not ok or (math.isinf(v) and name != "lever_scale_mm") or math.isnan(v):
                raise FitError(f"{_option(name)} = {plain(v)}: must be a finite number > 0")
        for name, upper in _OPTION_UPPER.items():
            v = getattr(self, name)
            if v > upper:
                raise FitError(f"{_option(name)} = {plain(v)}: at most {plain(upper)}")
        if not self.diff_step <= 0.5:
            raise FitError(f"{_option('diff_step')} = {plain(self.diff_step)}: at most 0.5")
        if not (isinstance(self.search_factor, int | float) and self.search_factor > 1.0):
            raise FitError(f"fit option search_factor = {self.search_factor!r}: must be > 1")
        if self.loss not in _LOSSES:
            raise FitError(f"{_option('loss')} = {self.loss!r}: allowed {', '.join(_LOSSES)}")
        if not isinstance(self.max_evaluations, int) or self.max_evaluations < 1:
            raise FitError(
                f"{_option('max_evaluations')} = {plain(self.max_evaluations)}: must be an int >= 1"
            )
        if self.workers is not None and (not isinstance(self.workers, int) or self.workers < 1):
            raise FitError(f"{_option('workers')} = {plain(self.workers)}: must be an int >= 1")
        stages = tuple(self.stages)
        object.__setattr__(self, "stages", stages)
        if not stages or any(st not in STAGES for st in stages):
            raise FitError(
                f"{_option('stages')} = {','.join(map(str, self.stages))!r}: give one or more "
                f"of {', '.join(STAGES)}"
            )
        if not (isinstance(self.settle_s, int | float) and 0.0 <= self.settle_s < 1e4):
            raise FitError(f"fit option settle_s = {self.settle_s!r}: must be >= 0 [s]")
        object.__setattr__(self, "scan_factors", tuple(self.scan_factors))
        for f in self.scan_factors:
            if isinstance(f, bool) or not isinstance(f, int | float) or not 0.0 < f < 100.0:
                raise FitError(f"fit option scan_factors: {f!r} is not a factor in (0, 100)")
        p = self.stage_prior
        if p is not None and not (isinstance(p, int | float) and math.isfinite(p) and p > 0):
            raise FitError(f"fit option stage_prior = {p!r}: must be a number > 0 or None")
        try:
            SolverOptions(rtol=self.rtol, output_step=self.grid_step_s / 5.0)
        except ScenarioError as exc:
            raise FitError(
                f"{_option('rtol')} = {plain(self.rtol)} or {_option('grid_step_s')} = "
                f"{plain(self.grid_step_s)} s (5 model samples per bin): {exc}"
            ) from None


def resolve_parameters(names: str | Iterable[str]) -> list[str]:
    """Dotted vehicle parameter names from names or aliases (:data:`ALIASES`).

    Parameters
    ----------
    names : str or iterable of str
        Comma-separated text or a sequence, e.g. ``"alpha_in,alpha_ex"`` or
        ``["sub_tank.orifice_area"]``.

    Raises
    ------
    FitError
        Unknown, repeated or empty names.
    """
    items = names.split(",") if isinstance(names, str) else list(names)
    items = [str(n).strip() for n in items]
    if not items or any(not n for n in items):
        raise FitError(
            f"parameters {names!r}: give comma-separated names such as alpha_in,alpha_ex,"
            "alpha_sub or dotted vehicle fields (see `lvsim params`)"
        )
    known = Vehicle.numeric_fields()
    out = []
    for n in items:
        dotted = ALIASES.get(n, n)
        if dotted not in known:
            raise FitError(
                f"unknown parameter {n!r}; use an alias ({', '.join(ALIASES)}) or a dotted "
                "vehicle field (`lvsim params` lists them), e.g. leveling_valve.inlet_area"
            )
        if dotted in out:
            raise FitError(f"parameter {n!r} ({dotted}) is given twice")
        out.append(dotted)
    return out


# --------------------------------------------------------------------------- targets


@dataclass(frozen=True)
class FitTarget:
    """One record prepared for the fit: model inputs and measured channels on a grid.

    Attributes
    ----------
    name, source : str
    duration_s : float
        Simulated time, the record's span [s]; model time 0 is the record's
        first sample.
    rods_mm : 4 floats
        Rod offsets e_1..e_4 at the lever tip from the lever readings at rest
        before loading, e_i = -L_lever * lambda_rest_i [mm]; e > 0: longer rod,
        holds its corner higher.
    pattern : ForcePattern
        Lateral force, re-zeroed and simplified, on model time [N].
    grid_s : array (g,)
        Bin centres on model time [s].
    pressure_change_pa : array (g, 4)
        Measured p_i minus its mean over the rest before loading, bin means [Pa].
    lever_mm : array (g, 4)
        Measured lever-tip displacement, bin means [mm]; > 0: corner high.
    variation_pa : array (2,)
        Measured variation per bogie (``analyze_record``) [Pa].
    e_diag_deg : float
        Diagonal rod indicator of the record, from ``rods_mm`` [deg].
    stage_ends_s : dict
        End of each fitting stage (:data:`STAGES`) on model time [s].
    """

    name: str
    source: str
    duration_s: float
    rods_mm: tuple[float, float, float, float]
    pattern: ForcePattern
    grid_s: np.ndarray
    pressure_change_pa: np.ndarray
    lever_mm: np.ndarray
    variation_pa: np.ndarray
    e_diag_deg: float
    stage_ends_s: dict[str, float] = field(default_factory=dict)

    def n_bins(self, stage: str = "all") -> int:
        """Number of grid bins inside a stage's window."""
        end = self.stage_ends_s.get(stage, self.duration_s)
        return int(np.searchsorted(self.grid_s, end, side="right"))


def bin_means(t: np.ndarray, y: np.ndarray, centres: np.ndarray, width: float) -> np.ndarray:
    """Means of ``y`` over the bins ``[c - width/2, c + width/2]`` (irregular samples).

    ``y`` is taken as linear between its samples, and its integral over each
    bin is exact for that interpolant (bins may cut through sample intervals).

    Parameters
    ----------
    t : array (n,)
        Strictly increasing sample times [s].
    y : array (n,) or (n, k)
    centres : array (g,)
        Bin centres [s]; bins are clipped to ``[t[0], t[-1]]``.
    width : float
        Bin width [s].
    """
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    y2 = y.reshape(t.size, -1)
    dt = np.diff(t)
    slope = np.diff(y2, axis=0) / dt[:, None]
    seg = 0.5 * (y2[1:] + y2[:-1]) * dt[:, None]
    integral = np.vstack([np.zeros((1, y2.shape[1])), np.cumsum(seg, axis=0)])

    def integral_at(x: np.ndarray) -> np.ndarray:
        k = np.clip(np.searchsorted(t, x, side="right") - 1, 0, t.size - 2)
        tau = (x - t[k])[:, None]
        return integral[k] + y2[k] * tau + 0.5 * slope[k] * tau**2

    c = np.asarray(centres, dtype=float)
    lo = np.clip(c - 0.5 * width, t[0], t[-1])
    hi = np.clip(c + 0.5 * width, t[0], t[-1])
    span = np.where(hi > lo, hi - lo, 1.0)[:, None]
    out = (integral_at(hi) - integral_at(lo)) / span
    return out.reshape((c.size,) + y.shape[1:])


def _simplify(t: np.ndarray, y: np.ndarray, tol: float) -> np.ndarray:
    """Indices of a piecewise-linear reduction of (t, y) within ``tol`` (Douglas-Peucker)."""
    keep = np.zeros(t.size, dtype=bool)
    keep[0] = keep[-1] = True
    stack = [(0, t.size - 1)]
    while stack:
        a, b = stack.pop()
        if b - a < 2:
            continue
        ts, ys = t[a + 1 : b], y[a + 1 : b]
        line = y[a] + (y[b] - y[a]) * (ts - t[a]) / (t[b] - t[a])
        dev = np.abs(ys - line)
        k = int(np.argmax(dev))
        if dev[k] > tol:
            m = a + 1 + k
            keep[m] = True
            stack.append((a, m))
            stack.append((m, b))
    return np.flatnonzero(keep)


def _hat_matrix(t: np.ndarray, knots: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Segment index and weights of linear interpolation between ``knots`` at ``t``."""
    k = np.clip(np.searchsorted(knots, t, side="right") - 1, 0, knots.size - 2)
    w = (t - knots[k]) / (knots[k + 1] - knots[k])
    return k, 1.0 - w, w


def _spline_values(t: np.ndarray, knots: np.ndarray, values: np.ndarray) -> np.ndarray:
    k, w0, w1 = _hat_matrix(t, knots)
    return w0 * values[k] + w1 * values[k + 1]


def _fit_knot_values(t: np.ndarray, y: np.ndarray, knots: np.ndarray) -> np.ndarray:
    """Least-squares values at fixed knots of a linear spline through (t, y)."""
    from scipy.sparse import csr_matrix
    from scipy.sparse.linalg import lsqr

    k, w0, w1 = _hat_matrix(t, knots)
    rows = np.concatenate([np.arange(t.size), np.arange(t.size)])
    a = csr_matrix(
        (np.concatenate([w0, w1]), (rows, np.concatenate([k, k + 1]))), shape=(t.size, knots.size)
    )
    return lsqr(a, y, atol=1e-12, btol=1e-12)[0]


def _noise_std(y: np.ndarray) -> float:
    """Robust noise estimate of a sampled signal: MAD of its second differences.

    Second differences cancel a linear trend (the ramps); for white noise of
    standard deviation s their standard deviation is ``sqrt(6) s``.
    """
    d2 = np.diff(y, 2)
    if d2.size == 0:
        return 0.0
    return float(1.4826 * np.median(np.abs(d2 - np.median(d2))) / math.sqrt(6.0))


def _prune_knots(
    t: np.ndarray, y: np.ndarray, knots: np.ndarray, values: np.ndarray, sigma: float
) -> tuple[np.ndarray, np.ndarray]:
    """Drop the knots that noise put there.

    A knot (a time and a value) stays if removing it raises the sum of squared
    errors by more than ``4 ln(n) sigma^2``: twice the BIC price of two
    parameters, because a noise knot sits where the noise happens to be
    largest (the largest of n squared Gaussian samples is about
    ``2 ln(n) sigma^2``). The cheapest knot is removed first, its neighbours'
    values kept for the test, and the values refitted after each removal.
    """
    n = t.size
    penalty = 4.0 * math.log(max(n, 2)) * sigma**2
    while knots.size > 2:
        costs = np.empty(knots.size - 2)
        for j in range(1, knots.size - 1):
            m = (t >= knots[j - 1]) & (t <= knots[j + 1])
            tt, yy = t[m], y[m]
            old = _spline_values(tt, knots[j - 1 : j + 2], values[j - 1 : j + 2]) - yy
            line = values[j - 1] + (values[j + 1] - values[j - 1]) * (tt - knots[j - 1]) / (
                knots[j + 1] - knots[j - 1]
            )
            costs[j - 1] = float((line - yy) @ (line - yy) - old @ old)
        j = int(np.argmin(costs))
        if costs[j] > penalty:
            break
        knots = np.delete(knots, j + 1)
        values = _fit_knot_values(t, y, knots)
    return knots, values


def _refine_knots(
    t: np.ndarray,
    y: np.ndarray,
    knots: np.ndarray,
    values: np.ndarray,
    time_scale: float,
    value_scale: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Knot times and values of a linear spline fitted together (nonlinear least squares).

    Each inner knot stays between the midpoints to its neighbours, so the order
    is kept; the end knots stay where they are.
    """
    from scipy.optimize import least_squares
    from scipy.sparse import lil_matrix

    n_in = knots.size - 2
    if n_in < 1:
        return knots, values
    mids = 0.5 * (knots[1:] + knots[:-1])
    lo_t, hi_t = mids[:-1], mids[1:]
    x0 = np.concatenate([knots[1:-1], values])
    scale = np.concatenate([np.full(n_in, time_scale), np.full(values.size, value_scale)])

    def unpack(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return np.concatenate([[knots[0]], x[:n_in], [knots[-1]]]), x[n_in:]

    def residual(x: np.ndarray) -> np.ndarray:
        kn, vals = unpack(x)
        return _spline_values(t, kn, vals) - y

    # a sample depends on the knots of its segment and their neighbours (a knot
    # moves by at most half a segment)
    seg = np.clip(np.searchsorted(knots, t, side="right") - 1, 0, knots.size - 2)
    sparsity = lil_matrix((t.size, x0.size), dtype=int)
    rows = np.arange(t.size)
    for j in range(-1, 3):
        kk = np.clip(seg + j, 0, knots.size - 1)
        sparsity[rows, n_in + kk] = 1
        inner = (kk >= 1) & (kk <= knots.size - 2)
        sparsity[rows[inner], kk[inner] - 1] = 1
    eps = 1e-6 * time_scale
    sol = least_squares(
        residual,
        x0,
        bounds=(
            np.concatenate([lo_t + eps, np.full(values.size, -np.inf)]),
            np.concatenate([hi_t - eps, np.full(values.size, np.inf)]),
        ),
        x_scale=scale,
        jac_sparsity=sparsity,
        method="trf",
        xtol=1e-8,
        max_nfev=200,
    )
    return unpack(sol.x)


def force_pattern_from_record(
    time_s: np.ndarray,
    force_n: np.ndarray,
    tolerance_n: float = 100.0,
    bin_s: float = 0.05,
    refine: bool = True,
) -> ForcePattern:
    """A piecewise-linear force pattern fitted to a measured (re-zeroed) force series.

    The model is very sensitive to its force input: a lever that drifts slowly
    across the dead-zone boundary during the hold turns a few newtons of
    input error into a different valve opening time, or an opening more or
    less. Neither the raw noisy samples nor a smoothed copy (which rounds the
    corners of the ramps) is good enough; the pattern is fitted instead:

    1. bin means of the force over ``bin_s`` (noise averaged, irregular
       sampling handled);
    2. breakpoints (knots) by the Douglas-Peucker rule, the fewest that keep a
       linear interpolation of the bin means within ``tolerance_n`` (or five
       times the noise of the bin means, if larger);
    3. the knot values by linear least squares on the bin means; knots that
       only follow the noise are dropped (:func:`_prune_knots`, a BIC rule),
       so that a hold is one straight segment averaged over all its samples;
    4. with ``refine``, knot times and values together by nonlinear least
       squares (a free-knot linear spline: corners land on the ramps' real
       corners).

    Few breakpoints also keep the model fast: the integrator ends a step on
    every breakpoint.

    Parameters
    ----------
    time_s : array (n,)
        Increasing time on model time (0 at the record's start) [s].
    force_n : array (n,)
        Lateral force [N].
    tolerance_n : float, default 100.0
        Knot placement tolerance [N]; raised to five times the noise of the
        bin means.
    bin_s : float, default 0.05
        Bin width [s].
    refine : bool, default True
        Also fit the knot times.
    """
    t = np.asarray(time_s, dtype=float)
    f = np.asarray(force_n, dtype=float)
    span = t[-1] - t[0]
    n_bins = max(int(math.floor(span / bin_s)), 2)
    width = span / n_bins
    centres = t[0] + (np.arange(n_bins) + 0.5) * width
    fb = bin_means(t, f, centres, width)
    tb = np.concatenate([[t[0]], centres, [t[-1]]])
    fb = np.concatenate([[fb[0]], fb, [fb[-1]]])
    sigma = _noise_std(fb)
    tol = max(tolerance_n, 5.0 * sigma)
    knots = tb[_simplify(tb, fb, tol)]
    values = _fit_knot_values(tb, fb, knots)
    knots, values = _prune_knots(tb, fb, knots, values, sigma)
    if refine:
        # a misplaced corner needs helper knots; once it sits right they go
        for _ in range(2):
            knots, values = _refine_knots(tb, fb, knots, values, 4.0 * width, tol)
            knots, values = _prune_knots(tb, fb, knots, values, sigma)
    return ForcePattern(tuple(float(x) for x in knots), tuple(float(x) for x in values))


def prepare_target(
    path: str | Path,
    vehicle: Vehicle,
    options: FitOptions | None = None,
    mapping: ColumnMapping | str | Path | Mapping | None = None,
) -> FitTarget:
    """Read and analyse a record and put its channels on the residual grid.

    Parameters
    ----------
    path : str or Path
        Record file (see :func:`lvsim.measured.read_record`).
    vehicle : Vehicle
        Its lever length converts lever angles to tip displacement.
    options : FitOptions, optional
    mapping : mapping file, ColumnMapping or dict, optional

    Raises
    ------
    RecordError
        The record cannot be read or analysed.
    """
    o = options or FitOptions()
    mp = mapping
    if isinstance(mapping, str | Path):
        from lvsim.measured import read_mapping

        mp = read_mapping(mapping)
    rec = read_record(path, mp)
    lever = vehicle.leveling_valve.lever_length
    phases_opts = mp.phases if isinstance(mp, ColumnMapping) else None
    an = analyze_record(rec, o.end_window, lever, phases_opts)
    t = rec.time_s
    t0 = float(t[0])
    tm = t - t0
    duration = float(tm[-1])
    if duration < 4 * o.grid_step_s:
        raise RecordError(f"{rec.source}: the record lasts {duration:g} s, too short to fit")
    rows = limits.output_rows(duration, o.grid_step_s / 5.0)
    if rows > limits.MAX_OUTPUT_ROWS:  # the model runs sample 5 points per bin
        raise FitError(
            f"{_option('grid_step_s')} = {plain(o.grid_step_s)} s: the {duration:g} s of "
            f"{rec.source} give {rows} model output rows; at most {limits.MAX_OUTPUT_ROWS} "
            f"(use --grid-step >= {5.0 * duration / (limits.MAX_OUTPUT_ROWS - 2):.3g} s)"
        )
    n_bins = int(math.floor(duration / o.grid_step_s))
    grid = (np.arange(n_bins) + 0.5) * o.grid_step_s
    p = rec.pressures_pa
    t_load = an.phases.t_load_start_s
    from lvsim.analysis import window_mean

    p_rest = window_mean(t, p, t[0], t_load)
    p_grid = bin_means(tm, p - p_rest, grid, o.grid_step_s)
    lever_mm = np.radians(rec.lever_angles_deg(lever)) * lever * 1e3
    l_grid = bin_means(tm, lever_mm, grid, o.grid_step_s)
    rods = tuple(float(x) for x in an.rods_mm)  # e_i = -L * lambda_rest_i (MODEL.md 4)
    pattern = force_pattern_from_record(tm, an.force_n, o.force_tolerance_n)
    ph = an.phases
    ends = {
        "ramp": ph.t_load_start_s - t0 + 2.0 / 3.0 * (ph.t_hold_start_s - ph.t_load_start_s),
        "loading": ph.t_hold_start_s - t0 + o.settle_s,
        "hold": ph.t_hold_end_s - t0,
        "unloading": ph.t_unload_end_s - t0 + o.settle_s,
        "all": duration,
    }
    ends = {k: float(min(max(v, 4 * o.grid_step_s), duration)) for k, v in ends.items()}
    return FitTarget(
        name=rec.name,
        source=rec.source,
        duration_s=duration,
        rods_mm=rods,  # type: ignore[arg-type]
        pattern=pattern,
        grid_s=grid,
        pressure_change_pa=p_grid,
        lever_mm=l_grid,
        variation_pa=an.variation_pa,
        e_diag_deg=an.e_diag_deg,
        stage_ends_s=ends,
    )


def simulate_target(
    vehicle: Vehicle, target: FitTarget, options: FitOptions | None = None, stage: str = "all"
) -> tuple[np.ndarray, np.ndarray]:
    """The model's channels for a target, on its grid, up to the end of a stage.

    Parameters
    ----------
    vehicle : Vehicle
    target : FitTarget
    options : FitOptions, optional
    stage : str, default "all"
        Simulate only up to this stage's end (:data:`STAGES`).

    Returns
    -------
    pressure_change_pa : array (g, 4)
        p_i(t) - p_i(0) (static equilibrium), bin means [Pa].
    lever_mm : array (g, 4)
        Lever-tip displacement, bin means [mm].

    Raises
    ------
    SimulationError
    """
    o = options or FitOptions()
    n = target.n_bins(stage)
    grid = target.grid_s[:n]
    duration = min(target.duration_s, float(grid[-1]) + o.grid_step_s)
    scenario = LateralLoadTest(
        pattern=target.pattern, duration=duration, end_window=min(10.0, duration)
    )
    solver_opts = SolverOptions(rtol=o.rtol, output_step=o.grid_step_s / 5.0)
    res = simulate(vehicle, scenario, target.rods_mm, solver_opts)
    p = res.spring_pressures
    lever = vehicle.leveling_valve.lever_length
    lever_mm = np.radians(res.lever_angles_deg) * lever * 1e3
    return (
        bin_means(res.time, p - p[0], grid, o.grid_step_s),
        bin_means(res.time, lever_mm, grid, o.grid_step_s),
    )


def _block_size(target: FitTarget, options: FitOptions, stage: str) -> int:
    return target.n_bins(stage) * (8 if math.isfinite(options.lever_scale_mm) else 4)


def _residual_block(
    vehicle: Vehicle, target: FitTarget, options: FitOptions, stage: str = "all"
) -> tuple[np.ndarray, str]:
    """Scaled residuals of one target in a stage (pressures then levers) and, if the
    run failed, why (else "")."""
    try:
        p, lv = simulate_target(vehicle, target, options, stage)
    except (SimulationError, ScenarioError) as exc:
        failed = np.full(_block_size(target, options, stage), _FAILED_RESIDUAL)
        return failed, f"{target.name}: {exc}"
    n = p.shape[0]
    parts = [((p - target.pressure_change_pa[:n]) / options.pressure_scale_pa).ravel()]
    if math.isfinite(options.lever_scale_mm):
        parts.append(((lv - target.lever_mm[:n]) / options.lever_scale_mm).ravel())
    return np.concatenate(parts), ""


_FAILED_RESIDUAL = 30.0
"""Residual [scaled units] put on every bin of a run that failed (a stopper
singularity at extreme parameters): large, finite, so the trust region shrinks."""


# --------------------------------------------------------------------------- evaluator

_WORKER: dict[str, Any] = {}


def _worker_init(vehicle_data: dict, targets: list[FitTarget], options: FitOptions) -> None:
    _WORKER["vehicle"] = Vehicle.from_dict(vehicle_data)
    _WORKER["targets"] = targets
    _WORKER["options"] = options
    # load the compiled model now (numba cache), not during the first evaluation
    simulate(_WORKER["vehicle"], LateralLoadTest(duration=1.0, end_window=1.0))


def _worker_eval(task: tuple[dict[str, float], int, str]) -> tuple[np.ndarray, str]:
    values, k, stage = task
    target, options = _WORKER["targets"][k], _WORKER["options"]
    try:
        veh = _WORKER["vehicle"].with_values(values)
    except VehicleError as exc:
        return np.full(_block_size(target, options, stage), _FAILED_RESIDUAL), str(exc)
    return _residual_block(veh, target, options, stage)


class Evaluator:
    """Residuals of parameter sets over all targets, in worker processes.

    Parameters
    ----------
    vehicle : Vehicle
        Base vehicle; the fitted values replace its fields.
    targets : list of FitTarget
    options : FitOptions
    workers : int
        Worker processes; 1 evaluates in this process.

    Use as a context manager; :meth:`evaluate` takes a list of parameter
    dicts (dotted name -> value) and returns one residual vector each.
    """

    def __init__(
        self, vehicle: Vehicle, targets: list[FitTarget], options: FitOptions, workers: int
    ) -> None:
        self.vehicle = vehicle
        self.targets = targets
        self.options = options
        self.workers = workers
        self.runs = 0
        self.failed_runs = 0
        self.first_failure = ""
        self._pool: ProcessPoolExecutor | None = None

    def __enter__(self) -> Evaluator:
        if self.workers > 1:
            self._pool = ProcessPoolExecutor(
                max_workers=self.workers,
                mp_context=get_context("spawn"),
                initializer=_worker_init,
                initargs=(self.vehicle.to_dict(), self.targets, self.options),
            )
        else:
            _worker_init(self.vehicle.to_dict(), self.targets, self.options)
        return self

    def __exit__(self, *exc: object) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None

    def evaluate(self, points: Sequence[dict[str, float]], stage: str = "all") -> list[np.ndarray]:
        tasks = [(dict(v), k, stage) for v in points for k in range(len(self.targets))]
        if self._pool is not None:
            results = list(self._pool.map(_worker_eval, tasks))
        else:
            results = [_worker_eval(t) for t in tasks]
        self.runs += len(results)
        failures = [msg for _, msg in results if msg]
        self.failed_runs += len(failures)
        if failures and not self.first_failure:
            self.first_failure = failures[0]
        nt = len(self.targets)
        return [
            np.concatenate([r for r, _ in results[i * nt : (i + 1) * nt]])
            for i in range(len(points))
        ]


# --------------------------------------------------------------------------- fit


@dataclass
class FitResult:
    """Outcome of :func:`fit_records`.

    Attributes
    ----------
    parameters : list of str
        Dotted names of the fitted parameters.
    start, fitted, std_error : dict
        Values and standard errors by dotted name [SI units of each field].
    lower, upper : dict
        Search bounds [SI].
    log_scaled : dict
        Whether each parameter was fitted in log space.
    vehicle : Vehicle
        The fitted vehicle.
    cost_start, cost : float
        Robust cost at the start and at the optimum [scaled units^2].
    rms : list of dict
        Per record: RMS of pressure (Pa) and lever (mm) residuals per spring,
        at the start and at the optimum.
    evaluations, model_runs, failed_runs : int
        Residual evaluations (parameter sets, Jacobian columns included),
        model runs (sets x records) and failed runs.
    wall_s : float
        Wall time of the fit [s].
    success : bool
    message : str
    correlation : ndarray (n, n)
        Correlation matrix of the fitted parameters.
    stages : list of dict
        Per stage: its name, the values and robust cost at its end, its
        evaluations and the optimizer's message.
    targets : list of FitTarget
    simulated : list of (pressure_change_pa, lever_mm)
        The fitted model's channels per target, on its grid.
    simulated_start : list of (pressure_change_pa, lever_mm)
        The start vehicle's channels.
    options : FitOptions
    warnings : list of str
        Parameters that do not affect the model (zero sensitivity), and the like;
        also in ``fit_summary.json`` (``warnings``).
    """

    parameters: list[str]
    start: dict[str, float]
    fitted: dict[str, float]
    std_error: dict[str, float]
    lower: dict[str, float]
    upper: dict[str, float]
    log_scaled: dict[str, bool]
    vehicle: Vehicle
    cost_start: float
    cost: float
    rms: list[dict[str, Any]]
    evaluations: int
    model_runs: int
    failed_runs: int
    wall_s: float
    success: bool
    message: str
    correlation: np.ndarray
    stages: list[dict[str, Any]]
    targets: list[FitTarget] = field(repr=False)
    simulated: list[tuple[np.ndarray, np.ndarray]] = field(repr=False)
    simulated_start: list[tuple[np.ndarray, np.ndarray]] = field(repr=False)
    options: FitOptions = field(default_factory=FitOptions)
    warnings: list[str] = field(default_factory=list)

    def summary(self) -> dict[str, Any]:
        """JSON-ready summary (the content of ``fit_summary.json``)."""
        params = []
        for n in self.parameters:
            x, se = self.fitted[n], self.std_error[n]
            params.append(
                {
                    "name": n,
                    "alias": ALIAS_OF.get(n),
                    "start": self.start[n],
                    "fitted": x,
                    "std_error": _finite_or_none(se),
                    "rel_std_error_pct": _finite_or_none(100.0 * se / abs(x) if x else math.nan),
                    "change_pct": 100.0 * (x / self.start[n] - 1.0) if self.start[n] else None,
                    "lower": self.lower[n],
                    "upper": self.upper[n],
                    "log_scaled": self.log_scaled[n],
                }
            )
        from lvsim._version import __version__

        return {
            "parameters": params,
            "correlation": [[_finite_or_none(float(c)) for c in row] for row in self.correlation],
            "cost_start": self.cost_start,
            "cost": self.cost,
            "residual_rms": self.rms,
            "evaluations": self.evaluations,
            "model_runs": self.model_runs,
            "failed_runs": self.failed_runs,
            "wall_s": self.wall_s,
            "success": self.success,
            "message": self.message,
            "stages": self.stages,
            "records": [
                {
                    "name": t.name,
                    "source": t.source,
                    "rods_mm": list(t.rods_mm),
                    "e_diag_deg": t.e_diag_deg,
                    "variation_pa": [float(v) for v in t.variation_pa],
                    "duration_s": t.duration_s,
                    "pattern_breakpoints": len(t.pattern.times),
                }
                for t in self.targets
            ],
            "options": asdict(self.options),
            "warnings": list(self.warnings),
            "lvsim_version": __version__,
        }


def _finite_or_none(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def check_start_values(names: Sequence[str], vehicle: Vehicle) -> None:
    """Refuse a parameter whose start value is 0: its search bounds and its
    finite-difference step are relative to the start value, so they would collapse.

    Raises
    ------
    FitError
        Names the parameter and how to give it a start value.
    """
    for n in names:
        x0 = vehicle.value(n)
        if x0 == 0.0:
            label = ALIAS_OF.get(n) or n
            raise FitError(
                f"--params {label}: its start value {n} = 0 cannot be fitted (the search "
                "bounds and the step are relative to the start value); give a nonzero start "
                f"value in a vehicle file (--vehicle FILE.toml, [{n.split('.')[0]}])"
            )


#: A parameter whose Jacobian column is below this share of the largest column's
#: norm moves the residuals by round-off only: it is reported as not affecting the model.
ZERO_SENSITIVITY = 1e-12


def insensitive_parameters(names: Sequence[str], jacobian: np.ndarray) -> list[str]:
    """Parameters whose residual sensitivity (Jacobian column) is zero [-]."""
    norms = np.sqrt(np.sum(np.asarray(jacobian, dtype=float) ** 2, axis=0))
    scale = float(np.max(norms)) if norms.size and np.all(np.isfinite(norms)) else 0.0
    return [
        n
        for n, c in zip(names, norms, strict=True)
        if not np.isfinite(c) or c <= ZERO_SENSITIVITY * scale or c == 0.0
    ]


def _search_bounds(name: str, x0: float, factor: float) -> tuple[float, float, bool]:
    lo, hi, _ = Vehicle.numeric_fields()[name]
    lo = -math.inf if lo is None else lo
    hi = math.inf if hi is None else hi
    log = bool(lo >= 0.0 and x0 > 0.0)
    if log:
        a, b = max(lo, x0 / factor), min(hi, x0 * factor)
    else:
        span = abs(x0) if x0 != 0.0 else 1.0
        a, b = max(lo, x0 - factor * span), min(hi, x0 + factor * span)
    if a <= lo:  # a strict lower bound (gt) must not be reached
        a = lo + 1e-9 * max(abs(lo), abs(x0), 1e-300)
    return a, b, log


def _rms(p: np.ndarray, lv: np.ndarray, target: FitTarget) -> dict[str, Any]:
    dp = p - target.pressure_change_pa
    dl = lv - target.lever_mm
    return {
        "pressure_pa": [float(x) for x in np.sqrt(np.mean(dp**2, axis=0))],
        "pressure_all_pa": float(np.sqrt(np.mean(dp**2))),
        "lever_mm": [float(x) for x in np.sqrt(np.mean(dl**2, axis=0))],
        "lever_all_mm": float(np.sqrt(np.mean(dl**2))),
    }


ProgressCallback = Callable[[str, int, float], None]
"""Called after each evaluation with (stage, evaluations so far, robust cost of it)."""


def _robust_cost(r: np.ndarray, loss: str, f_scale: float) -> float:
    z = (r / f_scale) ** 2
    if loss == "linear":
        rho = z
    elif loss == "soft_l1":
        rho = 2.0 * (np.sqrt(1.0 + z) - 1.0)
    elif loss == "huber":
        rho = np.where(z <= 1.0, z, 2.0 * np.sqrt(z) - 1.0)
    elif loss == "cauchy":
        rho = np.log1p(z)
    else:
        rho = np.arctan(z)
    return float(0.5 * f_scale**2 * np.sum(rho))


def fit_records(
    paths: Sequence[str | Path],
    parameters: str | Iterable[str],
    vehicle: Vehicle | None = None,
    options: FitOptions | None = None,
    mapping: ColumnMapping | str | Path | Mapping | None = None,
    progress: ProgressCallback | None = None,
) -> FitResult:
    """Fit vehicle parameters to measured records by robust least squares.

    Parameters
    ----------
    paths : sequence of str or Path
        Record files; each is simulated with its own force and rods.
    parameters : str or iterable of str
        Dotted names or aliases (``alpha_in``, ``alpha_ex``, ``alpha_sub``).
    vehicle : Vehicle, optional
        Start values and every other parameter; default vehicle if omitted.
    options : FitOptions, optional
    mapping : optional
        Column mapping shared by the records.
    progress : callable, optional
        ``progress(stage, evaluations, cost)`` after each evaluation.

    Returns
    -------
    FitResult

    Raises
    ------
    FitError
        Bad parameter names or options, no record, or the start vehicle fails.
    RecordError
        A record cannot be read or analysed.
    """
    from scipy.optimize import least_squares

    t_wall = time.perf_counter()
    o = options or FitOptions()
    veh = vehicle if vehicle is not None else Vehicle.default()
    names = resolve_parameters(parameters)
    plist = [Path(p) for p in paths]
    if not plist:
        raise FitError("no record to fit; give one or more record files")
    check_start_values(names, veh)
    targets = [prepare_target(p, veh, o, mapping) for p in plist]
    x0 = np.array([veh.value(n) for n in names])
    lower, upper, log_scaled, unit = {}, {}, {}, np.empty(len(names))
    u_lo, u_hi = np.empty(len(names)), np.empty(len(names))
    for j, n in enumerate(names):
        a, b, log = _search_bounds(n, x0[j], o.search_factor)
        lower[n], upper[n], log_scaled[n] = a, b, log
        if log:
            unit[j] = math.nan
            u_lo[j], u_hi[j] = math.log(a / x0[j]), math.log(b / x0[j])
        else:
            unit[j] = abs(x0[j]) if x0[j] != 0.0 else 1.0
            u_lo[j], u_hi[j] = (a - x0[j]) / unit[j], (b - x0[j]) / unit[j]
    is_log = np.array([log_scaled[n] for n in names])

    def to_x(u: np.ndarray) -> np.ndarray:
        return np.where(is_log, x0 * np.exp(np.where(is_log, u, 0.0)), x0 + u * unit)

    def values(u: np.ndarray) -> dict[str, float]:
        return {n: float(v) for n, v in zip(names, to_x(u), strict=True)}

    workers = o.workers
    if workers is None:
        workers = max(1, min(os.cpu_count() or 1, len(names) * len(targets)))
    cache: dict[tuple[str, bytes], np.ndarray] = {}
    counter = {"evaluations": 0}
    stages_log: list[dict[str, Any]] = []

    with Evaluator(veh, targets, o, workers) as ev:

        def evaluate(us: list[np.ndarray], stage: str) -> list[np.ndarray]:
            todo, seen = [], set()
            for u in us:
                key = (stage, u.tobytes())
                if key not in cache and key not in seen:
                    todo.append(u)
                    seen.add(key)
            if todo:
                for u, r in zip(todo, ev.evaluate([values(u) for u in todo], stage), strict=True):
                    cache[(stage, u.tobytes())] = r
                    counter["evaluations"] += 1
                    if progress is not None:
                        progress(stage, counter["evaluations"], _robust_cost(r, o.loss, o.f_scale))
            return [cache[(stage, u.tobytes())] for u in us]

        def steps(u: np.ndarray) -> np.ndarray:
            h = np.where(is_log, math.log1p(o.diff_step), o.diff_step)
            return np.where(u + h > u_hi, -h, h)  # step away from a bound that is too close

        def jacobian(u: np.ndarray, stage: str) -> np.ndarray:
            u = np.asarray(u, dtype=float)
            h = steps(u)
            pts = [u.copy() for _ in names]
            for j in range(len(names)):
                pts[j][j] += h[j]
            f0, *fs = evaluate([u, *pts], stage)
            return np.column_stack([(f - f0) / h[j] for j, f in enumerate(fs)])

        u = np.clip(np.zeros(len(names)), u_lo, u_hi)  # x_start on a closed bound
        r0 = evaluate([u], "all")[0]
        if ev.failed_runs:
            raise FitError(f"the model fails with the start vehicle: {ev.first_failure}")

        def scan(u: np.ndarray, stage: str) -> np.ndarray:
            """Best of u and its moves along each parameter by ``scan_factors``."""
            cands = [u]
            for j in range(len(names)):
                for f in o.scan_factors:
                    v = u.copy()
                    v[j] += math.log(f) if is_log[j] else f - 1.0
                    if u_lo[j] <= v[j] <= u_hi[j]:
                        cands.append(v)
            costs = [_robust_cost(r, o.loss, o.f_scale) for r in evaluate(cands, stage)]
            return cands[int(np.argmin(costs))]

        sol = None
        for i_stage, stage in enumerate(o.stages):
            n_before = counter["evaluations"]
            if o.scan_factors:
                u = scan(u, stage)
            # a weak pull back to the stage's start values, in every stage but the last
            last = i_stage == len(o.stages) - 1
            w = 0.0 if last or o.stage_prior is None else 1.0 / o.stage_prior
            u_ref = u.copy()

            def fun(v: np.ndarray, st: str = stage, w: float = w, u_ref=u_ref) -> np.ndarray:
                r = evaluate([np.asarray(v, dtype=float)], st)[0]
                return r if w == 0.0 else np.concatenate([r, w * (v - u_ref)])

            def jac(v: np.ndarray, st: str = stage, w: float = w) -> np.ndarray:
                j = jacobian(v, st)
                return j if w == 0.0 else np.vstack([j, w * np.eye(len(names))])

            sol = least_squares(
                fun,
                u,
                jac=jac,
                bounds=(u_lo, u_hi),
                method="trf",
                loss=o.loss,
                f_scale=o.f_scale,
                x_scale=1.0,
                xtol=o.x_tol,
                ftol=o.f_tol,
                gtol=1e-10,
                max_nfev=o.max_evaluations,
            )
            u = np.asarray(sol.x, dtype=float)
            stages_log.append(
                {
                    "stage": stage,
                    "values": values(u),
                    "cost": float(sol.cost),
                    "evaluations": counter["evaluations"] - n_before,
                    "message": str(sol.message),
                }
            )
        r_opt = evaluate([u], "all")[0]
        j_opt = jacobian(u, "all")
    warnings = [
        f"parameter {ALIAS_OF.get(n) or n} does not affect the model (zero sensitivity of "
        "the residuals): it is not identified, its fitted value is its start value"
        for n in insensitive_parameters(names, j_opt)
    ]
    n_par = len(names)
    dof = max(r_opt.size - n_par, 1)
    s2 = float(r_opt @ r_opt) / dof
    jtj = j_opt.T @ j_opt
    cov_u = s2 * np.linalg.pinv(jtj)
    se_u = np.sqrt(np.clip(np.diag(cov_u), 0.0, None))
    # a parameter the residuals do not move at all is not identified: no error bar
    se_u[np.diag(jtj) <= 1e-300] = math.inf
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov_u / np.outer(se_u, se_u)
    x_opt = to_x(u)
    fitted = {n: float(v) for n, v in zip(names, x_opt, strict=True)}
    std_error = {
        n: float(x_opt[j] * se_u[j] if is_log[j] else unit[j] * se_u[j])
        for j, n in enumerate(names)
    }
    label = ", ".join(ALIAS_OF.get(n, n) for n in names)
    fitted_vehicle = Vehicle.from_dict(
        {
            **veh.with_values(fitted).to_dict(),
            "name": f"{veh.name}; {label} fitted to {', '.join(t.name for t in targets)}",
        }
    )
    sim = [simulate_target(fitted_vehicle, t, o) for t in targets]
    sim0 = [simulate_target(veh, t, o) for t in targets]
    rms = []
    for t, (p, lv), (p0, lv0) in zip(targets, sim, sim0, strict=True):
        rms.append({"record": t.name, "start": _rms(p0, lv0, t), "fitted": _rms(p, lv, t)})
    assert sol is not None
    return FitResult(
        parameters=names,
        start={n: float(v) for n, v in zip(names, x0, strict=True)},
        fitted=fitted,
        std_error=std_error,
        lower=lower,
        upper=upper,
        log_scaled=log_scaled,
        vehicle=fitted_vehicle,
        cost_start=_robust_cost(r0, o.loss, o.f_scale),
        cost=_robust_cost(r_opt, o.loss, o.f_scale),
        rms=rms,
        evaluations=counter["evaluations"],
        model_runs=ev.runs,
        failed_runs=ev.failed_runs,
        wall_s=time.perf_counter() - t_wall,
        success=bool(sol.success),
        message=str(sol.message),
        correlation=corr,
        stages=stages_log,
        targets=targets,
        simulated=sim,
        simulated_start=sim0,
        options=o,
        warnings=warnings,
    )


def write_fit(result: FitResult, out_dir: str | Path, *, svg: bool = False) -> dict[str, Any]:
    """Write the calibration report to a folder.

    Files: ``fit_summary.json`` (:meth:`FitResult.summary`),
    ``fitted_vehicle.toml`` (``Vehicle.to_toml``), ``fit_channels.parquet``
    (measured, start and fitted channels on the grid, per record),
    ``fit_overlay.png`` (measured and simulated channels, at
    :data:`lvsim.output.report.PRINT_DPI`; with ``svg`` also ``fit_overlay.svg``) and
    ``fit.html``.

    Parameters
    ----------
    result : FitResult
    out_dir : str or Path
        Created if missing.
    svg : bool, default False
        Also write the figure as SVG.

    Returns
    -------
    dict
        The summary.
    """
    import dataclasses

    import pandas as pd

    from lvsim.output.report import ReportFigure, render_report, save_figure, summary_table
    from lvsim.output.report import vehicle_parameter_table as vehicle_table

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    summary = result.summary()
    (out / "fit_summary.json").write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")
    result.vehicle.to_toml(out / "fitted_vehicle.toml")
    frames = []
    for t, (p, lv), (p0, lv0) in zip(
        result.targets, result.simulated, result.simulated_start, strict=True
    ):
        cols: dict[str, Any] = {"record": t.name, "time_s": t.grid_s}
        for k in range(4):
            cols[f"p{k + 1}_change_measured_pa"] = t.pressure_change_pa[:, k]
            cols[f"p{k + 1}_change_fitted_pa"] = p[:, k]
            cols[f"p{k + 1}_change_start_pa"] = p0[:, k]
        for k in range(4):
            cols[f"lever{k + 1}_measured_mm"] = t.lever_mm[:, k]
            cols[f"lever{k + 1}_fitted_mm"] = lv[:, k]
            cols[f"lever{k + 1}_start_mm"] = lv0[:, k]
        frames.append(pd.DataFrame(cols))
    pd.concat(frames, ignore_index=True).to_parquet(out / "fit_channels.parquet", index=False)
    fig = plot_fit_overlay(result)
    png = save_figure(fig, out / "fit_overlay.png", svg=svg)
    params = pd.DataFrame(summary["parameters"]).drop(columns=["log_scaled"])
    rms_rows = []
    for r in result.rms:
        for stage in ("start", "fitted"):
            rms_rows.append(
                {
                    "record": r["record"],
                    "vehicle": stage,
                    **{f"p{k + 1} [Pa]": v for k, v in enumerate(r[stage]["pressure_pa"])},
                    **{f"lever{k + 1} [mm]": v for k, v in enumerate(r[stage]["lever_mm"])},
                }
            )
    text = [
        f"{len(result.targets)} record(s), {len(result.parameters)} parameter(s); "
        f"{result.evaluations} evaluations ({result.model_runs} model runs, "
        f"{result.failed_runs} failed) in {result.wall_s:.1f} s; cost "
        f"{result.cost_start:.4g} -> {result.cost:.4g}; optimizer: {result.message}",
        "Residuals: pressure changes from the rest before loading and lever-tip "
        "displacements, bin means on a fixed grid; standard errors from the "
        "finite-difference Jacobian at the optimum (lower bounds: the residuals of "
        "neighbouring bins are correlated).",
    ]
    key_rows = []
    for p in summary["parameters"]:
        rel = p["rel_std_error_pct"]
        key_rows.append(
            {
                "parameter": p["alias"] or p["name"],
                "start": p["start"],
                "fitted": p["fitted"],
                "std error": "n/a" if rel is None else f"{rel:.2g} %",
                "change": "n/a" if p["change_pct"] is None else f"{p['change_pct']:+.2f} %",
            }
        )
    rms_summary = [
        {
            "record": r["record"],
            "pressure RMS [Pa]": f"{r['start']['pressure_all_pa']:.0f} -> "
            f"{r['fitted']['pressure_all_pa']:.0f}",
            "lever RMS [mm]": f"{r['start']['lever_all_mm']:.3f} -> "
            f"{r['fitted']['lever_all_mm']:.3f}",
        }
        for r in result.rms
    ]
    options = dataclasses.asdict(result.options) if dataclasses.is_dataclass(result.options) else {}
    names = ", ".join(t.name for t in result.targets)
    page = render_report(
        "lvsim: calibration",
        what=f"lvsim fit of {', '.join(key['parameter'] for key in key_rows)} to "
        f"{len(result.targets)} record(s) ({names})",
        vehicle=result.vehicle.name,
        summary=key_rows,
        summary_notes=[text[0], summary_table(rms_summary)],
        figures=[
            ReportFigure(
                png,
                "Every record's channels: measured (dots), simulated with the fitted values "
                "(lines) and with the start values (dotted)",
                alt="overlay",
                id="fit_overlay",
            )
        ],
        sections=[
            ("Method", text[1:]),
            ("Fitted parameters", [params]),
            ("Residual RMS per channel", [pd.DataFrame(rms_rows)]),
        ],
        parameters=[
            pd.DataFrame(
                [{"option": k, "value": str(v)} for k, v in options.items()],
                columns=["option", "value"],
            ),
            "The fitted vehicle (SI units):",
            vehicle_table(result.vehicle),
        ],
        parameters_heading="Fit options and the fitted vehicle",
    )
    (out / "fit.html").write_text(page, encoding="utf-8")
    return summary


def plot_fit_overlay(result: FitResult):
    """Measured, start and fitted channels of every record (one row per record).

    Left: pressure changes from the rest before loading [kPa]; right: lever-tip
    displacement [mm] (:func:`lvsim.output.plots.plot_channel_overlay`). Returns a
    matplotlib Figure.
    """
    from matplotlib.figure import Figure

    from lvsim.output.plots import plot_channel_overlay

    n = len(result.targets)
    fig = Figure(figsize=(15.0, 3.8 * n), layout="constrained")
    axes = fig.subplots(n, 2, squeeze=False)
    for i, (t, (p, lv), (p0, lv0)) in enumerate(
        zip(result.targets, result.simulated, result.simulated_start, strict=True)
    ):
        plot_channel_overlay(
            t.grid_s,
            t.pressure_change_pa,
            p,
            start=p0,
            scale=1e-3,
            ylabel="p - p(rest) [kPa]",
            labels=[f"p{k} (spring {k})" for k in range(1, 5)],
            title=f"{t.name}: air spring pressures",
            ax=axes[i, 0],
        )
        plot_channel_overlay(
            t.grid_s,
            t.lever_mm,
            lv,
            start=lv0,
            ylabel="lever tip [mm]",
            labels=[f"LV {k} lever" for k in range(1, 5)],
            title=f"{t.name}: LV levers",
            ax=axes[i, 1],
        )
    return fig
