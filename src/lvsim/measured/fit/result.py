"""The outcome of a fit (:class:`FitResult`) and its JSON summary."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from lvsim.measured.fit.identifiability import Identifiability
from lvsim.measured.fit.options import ALIAS_OF, FitOptions
from lvsim.measured.fit.parameters import ParameterSpace
from lvsim.measured.fit.targets import FitTarget
from lvsim.measured.fit.uncertainty import Intervals
from lvsim.model.vehicle.params import Vehicle

INTERVAL_METHODS = {
    "sandwich": (
        "sandwich: prewhitened HAC (VAR(1), Bartlett, Andrews bandwidth) covariance of "
        "the per-bin scores for correlated residuals, plus the uncertainty of each "
        "record's inputs: the force pattern knots, load cell zero and rod offsets by "
        "refits of the last stage on drawn inputs (input_propagation says which), the "
        "pressure zeros and the model's sampling error linearised at the optimum; 90 % "
        "interval in the fit's scaled parameters (Student t with the Satterthwaite degrees "
        "of freedom when refits count, else normal)"
    ),
    "records": (
        "record-level bootstrap of the per-record scores (one-step linearised update, "
        "2000 replicates); normal 90 % interval in the fit's scaled parameters"
    ),
}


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
    intervals : Intervals or None
        90 % intervals of the parameters (:func:`parameter_intervals`).
    identifiability : Identifiability or None
        What the records determine, from the Jacobian at the optimum
        (:mod:`lvsim.measured.fit.identifiability`).
    u, residuals, jacobian : arrays or None
        The optimum in scaled units, the residuals there and their Jacobian.
    space : ParameterSpace or None
        The scaled parameter space of the fit.

    The standard errors ``std_error`` are those of ``s^2 (J^T J)^-1``: lower
    bounds of the uncertainty (independent residuals, exact inputs assumed);
    the intervals are the honest ones.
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
    intervals: Intervals | None = field(default=None, repr=False)
    identifiability: Identifiability | None = field(default=None, repr=False)
    u: np.ndarray | None = field(default=None, repr=False)
    residuals: np.ndarray | None = field(default=None, repr=False)
    jacobian: np.ndarray | None = field(default=None, repr=False)
    space: ParameterSpace | None = field(default=None, repr=False)
    prediction: dict[str, Any] | None = field(default=None, repr=False)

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
                    "std_error_kind": "lower bound (s^2 (J^T J)^-1: independent residuals, "
                    "exact record inputs)",
                    **self._interval_keys(n),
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
            "intervals": self._interval_summary(),
            "identifiability": None
            if self.identifiability is None
            else self.identifiability.summary(),
            "prediction": self.prediction,
            "lvsim_version": __version__,
        }

    def _interval_keys(self, n: str) -> dict[str, Any]:
        iv = self.intervals
        if iv is None:
            return {"ci90_low": None, "ci90_high": None, "ci90_method": None}
        lo, hi = iv.low.get(n), iv.high.get(n)
        x = self.fitted[n]
        return {
            "ci90_low": lo,
            "ci90_high": hi,
            "ci90_method": iv.method,
            "ci90_low_pct": None if lo is None or not x else 100.0 * (lo / x - 1.0),
            "ci90_high_pct": None if hi is None or not x else 100.0 * (hi / x - 1.0),
            "ci90_note": iv.notes.get(n),
        }

    def _interval_summary(self) -> dict[str, Any] | None:
        iv = self.intervals
        if iv is None:
            return None
        return {
            "method": iv.method,
            "level": 0.9,
            "description": INTERVAL_METHODS[iv.method],
            "covariance_u": [[_finite_or_none(float(c)) for c in row] for row in iv.cov_u],
            **iv.detail,
        }


def _finite_or_none(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None
