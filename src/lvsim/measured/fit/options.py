"""Options of the calibration (:class:`FitOptions`), the fitting stages
(:data:`STAGES`) and the parameter aliases (:data:`ALIASES`)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from lvsim.errors import FitError, SolverOptionsError
from lvsim.limits import plain
from lvsim.scenarios.simulation import SolverOptions

ALIASES: dict[str, str] = {
    "alpha_in": "leveling_valve.inlet_area",
    "alpha_ex": "leveling_valve.exhaust_area",
    "alpha_sub": "sub_tank.orifice_area",
}
"""Short parameter names accepted by :func:`resolve_parameters` (seed symbols)."""

ALIAS_OF: dict[str, str] = {v: k for k, v in ALIASES.items()}

SAMPLES_PER_BIN = 20
"""Model output samples per residual bin in the fit (``grid_step_s / 20``). With 5
the bin means of the fast pressure changes at valve events were biased enough to
move the fitted sub tank orifice of ``seed`` by +0.76 % on a noise-free record
(+0.19 % with 20, the same run time: docs/measured.md, coverage study)."""

CI_METHODS = ("sandwich", "records")
"""Interval methods of the fit (``FitOptions.ci_method``, ``lvsim fit --ci-method``)."""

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
    "ci_method": "--ci-method",
    "ci_refits": "--ci-refits",
}


def option_label(name: str) -> str:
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
    restart : bool, default True
        After the stages, run the last stage once more straight from the start
        values and go on from the point of the lower cost (with one stage there
        is nothing to restart) [-].
    polish_rounds : int, default 3
        After the last stage, at most this many rounds of the last stage again
        from its optimum, each after a scan by ``polish_factors`` and with the
        Jacobian step ``polish_diff_step`` (:meth:`_StagedFit.polish`), until a
        round lowers the cost by less than ``f_tol``; 0 switches it off [-].
    polish_diff_step : float, default 0.01
        Relative finite-difference step of the polish rounds [-].
    polish_factors : tuple of float, default (0.97, 0.99, 1.01, 1.03)
        Scan factors before each polish round [-].
    ci_diff_step : float, default 0.01
        Relative step of the central-difference Jacobian at the optimum that the
        90 % intervals linearise with (the stages' ``diff_step`` of 3 % spans
        many valve events and overstates the local sensitivity) [-].
    ci_method : str, default "sandwich"
        How the 90 % parameter intervals are computed: ``sandwich`` (correlated
        residuals and the record's inputs propagated) or ``records`` (a
        record-level bootstrap, two records or more); see
        :mod:`lvsim.measured.fit.uncertainty`.
    ci_refits : int, default 12
        ``sandwich`` intervals: the record inputs (force pattern, load cell zero,
        rods) are propagated by this many refits of the last stage on inputs drawn
        from their distribution (:mod:`lvsim.measured.fit.refits`; about 30 model
        evaluations each); 0 propagates them linearly, one standard deviation
        each way (cheaper, and too narrow on ``seed``: docs/measured.md) [-].
    ci_refit_max_cost_ratio : float or None, default None
        If given, a refit on drawn inputs whose robust cost ends above this many
        times the fit's own is not counted (the record is taken to contradict those
        inputs, :func:`lvsim.measured.fit.refits.accepted_refits`); None counts every
        refit, the plain propagation. On the coverage study's records a limit
        lowered the coverage (docs/measured.md) [-].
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
    ci_method: str = "sandwich"
    restart: bool = True
    polish_rounds: int = 3
    ci_diff_step: float = 0.01
    polish_diff_step: float = 0.01
    polish_factors: tuple[float, ...] = (0.97, 0.99, 1.01, 1.03)
    ci_refits: int = 12
    ci_refit_max_cost_ratio: float | None = None

    def __post_init__(self) -> None:
        positive = (
            "grid_step_s",
            "pressure_scale_pa",
            "lever_scale_mm",
            "diff_step",
            "polish_diff_step",
            "ci_diff_step",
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
                raise FitError(f"{option_label(name)} = {plain(v)}: must be a finite number > 0")
        for name, upper in _OPTION_UPPER.items():
            v = getattr(self, name)
            if v > upper:
                raise FitError(f"{option_label(name)} = {plain(v)}: at most {plain(upper)}")
        if not self.diff_step <= 0.5:
            raise FitError(f"{option_label('diff_step')} = {plain(self.diff_step)}: at most 0.5")
        if not (isinstance(self.search_factor, int | float) and self.search_factor > 1.0):
            raise FitError(f"fit option search_factor = {self.search_factor!r}: must be > 1")
        if self.loss not in _LOSSES:
            raise FitError(f"{option_label('loss')} = {self.loss!r}: allowed {', '.join(_LOSSES)}")
        if not isinstance(self.max_evaluations, int) or self.max_evaluations < 1:
            raise FitError(
                f"{option_label('max_evaluations')} = {plain(self.max_evaluations)}: "
                "must be an int >= 1"
            )
        if self.workers is not None and (not isinstance(self.workers, int) or self.workers < 1):
            raise FitError(
                f"{option_label('workers')} = {plain(self.workers)}: must be an int >= 1"
            )
        stages = tuple(self.stages)
        object.__setattr__(self, "stages", stages)
        if not stages or any(st not in STAGES for st in stages):
            raise FitError(
                f"{option_label('stages')} = {','.join(map(str, self.stages))!r}: give one or more "
                f"of {', '.join(STAGES)}"
            )
        if not (isinstance(self.settle_s, int | float) and 0.0 <= self.settle_s < 1e4):
            raise FitError(f"fit option settle_s = {self.settle_s!r}: must be >= 0 [s]")
        object.__setattr__(self, "scan_factors", tuple(self.scan_factors))
        object.__setattr__(self, "polish_factors", tuple(self.polish_factors))
        for name in ("polish_diff_step", "ci_diff_step"):
            if not getattr(self, name) <= 0.5:
                raise FitError(f"fit option {name} = {plain(getattr(self, name))}: at most 0.5")
        if not isinstance(self.restart, bool):
            raise FitError(f"fit option restart = {self.restart!r}: must be True or False")
        pr = self.polish_rounds
        if isinstance(pr, bool) or not isinstance(pr, int) or not 0 <= pr <= 100:
            raise FitError(f"fit option polish_rounds = {pr!r}: must be an int in 0 ... 100")
        for f in self.scan_factors + self.polish_factors:
            if isinstance(f, bool) or not isinstance(f, int | float) or not 0.0 < f < 100.0:
                raise FitError(f"fit option scan_factors: {f!r} is not a factor in (0, 100)")
        p = self.stage_prior
        if p is not None and not (isinstance(p, int | float) and math.isfinite(p) and p > 0):
            raise FitError(f"fit option stage_prior = {p!r}: must be a number > 0 or None")
        k = self.ci_refits
        if isinstance(k, bool) or not isinstance(k, int) or not (k == 0 or 2 <= k <= 1000):
            raise FitError(
                f"{option_label('ci_refits')} = {k!r}: must be 0 (linear propagation) or an "
                "int in 2 ... 1000"
            )
        ratio = self.ci_refit_max_cost_ratio
        if ratio is not None and (
            isinstance(ratio, bool) or not isinstance(ratio, int | float) or not ratio >= 1.0
        ):
            raise FitError(
                f"fit option ci_refit_max_cost_ratio = {ratio!r}: must be a number >= 1, or "
                "None (every refit counts)"
            )
        if self.ci_method not in CI_METHODS:
            raise FitError(
                f"{option_label('ci_method')} = {self.ci_method!r}: allowed {', '.join(CI_METHODS)}"
            )
        try:
            SolverOptions(rtol=self.rtol, output_step=self.grid_step_s / SAMPLES_PER_BIN)
        except SolverOptionsError as exc:
            raise FitError(
                f"{option_label('rtol')} = {plain(self.rtol)} or {option_label('grid_step_s')} = "
                f"{plain(self.grid_step_s)} s ({SAMPLES_PER_BIN} model samples per bin): {exc}"
            ) from None
