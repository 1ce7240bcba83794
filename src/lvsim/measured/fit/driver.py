"""The optimisation driver: staged robust least squares over the chosen parameters
(:func:`fit_records`)."""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from lvsim.errors import FitError
from lvsim.measured import ColumnMapping
from lvsim.measured.fit.evaluator import Evaluator
from lvsim.measured.fit.identifiability import identifiability_from_jacobian
from lvsim.measured.fit.options import ALIAS_OF, FitOptions
from lvsim.measured.fit.parameters import (
    ParameterSpace,
    insensitive_parameters,
    start_problem,
)
from lvsim.measured.fit.refits import accepted_refits, chord_refit, drawn_records
from lvsim.measured.fit.residuals import rms_errors, robust_cost, simulate_target
from lvsim.measured.fit.result import FitResult
from lvsim.measured.fit.targets import FitTarget, prepare_target
from lvsim.measured.fit.uncertainty import check_ci_method, parameter_intervals
from lvsim.model.vehicle.params import Vehicle

ProgressCallback = Callable[[str, int, float], None]
"""Called after each evaluation with (stage, evaluations so far, robust cost of it)."""


def fit_records(
    paths: Sequence[str | Path],
    parameters: str | Iterable[str],
    vehicle: Vehicle | None = None,
    options: FitOptions | None = None,
    mapping: ColumnMapping | str | Path | Mapping | None = None,
    progress: ProgressCallback | None = None,
    *,
    accept_suspect: bool = False,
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
    accept_suspect : bool, default False
        Fit records with suspect sensor channels (:mod:`lvsim.measured.sensors`);
        their findings go to the result's ``warnings``. Otherwise such a record
        is refused.

    Returns
    -------
    FitResult

    Raises
    ------
    FitError
        Bad parameter names or options, no record, or the start vehicle fails.
    RecordError
        A record cannot be read or analysed, or has a suspect sensor channel.
    """
    t_wall = time.perf_counter()
    o, veh, names, plist = start_problem(paths, parameters, vehicle, options, "fit")
    check_ci_method(o.ci_method, len(plist))  # before the fit, not after it
    targets = [prepare_target(p, veh, o, mapping, accept_suspect=accept_suspect) for p in plist]
    space = ParameterSpace.build(names, veh, o.search_factor)
    workers = o.workers
    if workers is None:
        workers = max(1, min(os.cpu_count() or 1, len(names) * len(targets)))
    with Evaluator(veh, targets, o, workers) as ev:
        fit = _StagedFit(space, ev, o, progress)
        u, r0, r_opt, j_opt = fit.run()
        j_ci = fit.central_jacobian(u, "all", o.ci_diff_step)
    warnings = [f"{t.name}: {note}" for t in targets for note in t.notes]
    refits, refit_detail = None, {}
    if o.ci_method == "sandwich" and o.ci_refits:
        deviations, refit_detail = _input_refits(space, veh, targets, o, u, j_ci, workers, progress)
        cost_fit = robust_cost(r_opt, o.loss, o.f_scale)
        ok = accepted_refits(
            deviations,
            np.array([c[1] for c in refit_detail["input_refit_costs"]]),
            cost_fit,
            o.ci_refit_max_cost_ratio,
        )
        refit_detail["input_refit_deviations_u"] = deviations.tolist()
        refit_detail["input_refits_accepted"] = int(ok.sum())
        refit_detail["input_refit_max_cost_ratio"] = o.ci_refit_max_cost_ratio
        if ok.sum() >= 2:
            refits = deviations[ok]
        else:
            limit = (
                "were finite"
                if o.ci_refit_max_cost_ratio is None
                else f"ended within {o.ci_refit_max_cost_ratio:g} times the fit's cost"
            )
            warnings.append(
                f"only {int(ok.sum())} of {len(ok)} refits on drawn record inputs {limit}; the "
                "intervals propagate the inputs linearly instead (too narrow where the model "
                "responds nonlinearly)"
            )
    warnings += [
        f"parameter {ALIAS_OF.get(n) or n} does not affect the model (zero sensitivity of "
        "the residuals): it is not identified, its fitted value is its start value and it "
        "has no interval"
        for n in insensitive_parameters(names, j_opt)
    ]
    se_u, corr = _uncertainty(r_opt, j_opt, len(names))
    x_opt = space.to_x(u)
    fitted = {n: float(v) for n, v in zip(names, x_opt, strict=True)}
    std_error = space.std_errors(x_opt, se_u)
    fitted_vehicle = _fitted_vehicle(veh, names, fitted, targets)
    intervals = parameter_intervals(
        space, u, r_opt, j_ci, targets, fitted_vehicle, o, method=o.ci_method, input_refits=refits
    )
    intervals.detail["jacobian"] = f"central differences, relative step {o.ci_diff_step:g}"
    intervals.detail.update(refit_detail)
    if refit_detail.get("input_refit_failed_runs"):
        warnings.append(
            f"{refit_detail['input_refit_failed_runs']} model runs failed in the refits on drawn "
            f"record inputs ({refit_detail['input_refit_first_failure']}); the intervals count "
            "those refits as they ended"
        )
    identifiability = identifiability_from_jacobian(names, j_opt, r_opt, targets, o, space.is_log)
    sim = [simulate_target(fitted_vehicle, t, o) for t in targets]
    sim0 = [simulate_target(veh, t, o) for t in targets]
    rms = []
    for t, (p, lv), (p0, lv0) in zip(targets, sim, sim0, strict=True):
        rms.append(
            {"record": t.name, "start": rms_errors(p0, lv0, t), "fitted": rms_errors(p, lv, t)}
        )
    sol = fit.sol
    assert sol is not None
    return FitResult(
        parameters=names,
        start={n: float(v) for n, v in zip(names, space.x0, strict=True)},
        fitted=fitted,
        std_error=std_error,
        lower=space.lower,
        upper=space.upper,
        log_scaled=space.log_scaled,
        vehicle=fitted_vehicle,
        cost_start=robust_cost(r0, o.loss, o.f_scale),
        cost=robust_cost(r_opt, o.loss, o.f_scale),
        rms=rms,
        evaluations=fit.evaluations,
        model_runs=ev.runs,
        failed_runs=ev.failed_runs,
        wall_s=time.perf_counter() - t_wall,
        success=bool(sol.success),
        message=str(sol.message),
        correlation=corr,
        stages=fit.stages_log,
        targets=targets,
        simulated=sim,
        simulated_start=sim0,
        options=o,
        warnings=warnings,
        intervals=intervals,
        identifiability=identifiability,
        u=u,
        residuals=r_opt,
        jacobian=j_opt,
        space=space,
    )


class _StagedFit:
    """The state of one staged fit (module docstring of :mod:`lvsim.measured.fit`).

    Holds the parameter space, the evaluator, the residual vectors evaluated so
    far (by stage and point, so that no point is run twice), the count of
    evaluations, the log of the stages and the optimizer's last solution.
    """

    def __init__(
        self,
        space: ParameterSpace,
        evaluator: Evaluator,
        options: FitOptions,
        progress: ProgressCallback | None,
        subset: Sequence[int] | None = None,
    ) -> None:
        self.space = space
        self.ev = evaluator
        self.subset = subset
        self.o = options
        self.progress = progress
        self.cache: dict[tuple[str, bytes], np.ndarray] = {}
        self.evaluations = 0
        self.stages_log: list[dict[str, Any]] = []
        self.sol: Any = None
        self.diff_step = options.diff_step

    def evaluate(self, us: list[np.ndarray], stage: str) -> list[np.ndarray]:
        """Residual vectors at the points ``us`` in a stage; new points run in parallel."""
        o, cache = self.o, self.cache
        todo, seen = [], set()
        for u in us:
            key = (stage, u.tobytes())
            if key not in cache and key not in seen:
                todo.append(u)
                seen.add(key)
        if todo:
            points = [self.space.values(u) for u in todo]
            found = self.ev.evaluate(points, stage, self.subset)
            for u, r in zip(todo, found, strict=True):
                cache[(stage, u.tobytes())] = r
                self.evaluations += 1
                if self.progress is not None:
                    self.progress(stage, self.evaluations, robust_cost(r, o.loss, o.f_scale))
        return [cache[(stage, u.tobytes())] for u in us]

    def jacobian(self, u: np.ndarray, stage: str) -> np.ndarray:
        """Forward-difference Jacobian of the residuals at ``u`` (relative step
        ``self.diff_step``: the option's, or the polish's finer one)."""
        u = np.asarray(u, dtype=float)
        h = self.space.steps(u, self.diff_step)
        n = len(self.space.names)
        pts = [u.copy() for _ in range(n)]
        for j in range(n):
            pts[j][j] += h[j]
        f0, *fs = self.evaluate([u, *pts], stage)
        return np.column_stack([(f - f0) / h[j] for j, f in enumerate(fs)])

    def central_jacobian(self, u: np.ndarray, stage: str, diff_step: float) -> np.ndarray:
        """Central-difference Jacobian of the residuals at ``u`` (relative step
        ``diff_step``; one-sided where a search bound is closer than the step).

        The intervals take this one, not the stages' 3 % forward difference: over
        3 % the valve events make the residuals' change far larger than near the
        optimum (on a ``seed`` record the Gauss-Newton curvature of the inlet area
        came out 30 times the cost's own curvature over +-0.1 %, against 1.1-1.4
        times with 1 %, 0.3 % and 0.1 % steps), and the intervals are that many
        times too narrow.
        """
        u = np.asarray(u, dtype=float)
        h = np.where(self.space.is_log, math.log1p(diff_step), diff_step)
        n = len(self.space.names)
        hp = np.minimum(h, self.space.u_hi - u)
        hm = np.minimum(h, u - self.space.u_lo)
        pts = [u]
        for j in range(n):
            for step in (hp[j], -hm[j]):
                v = u.copy()
                v[j] += step
                pts.append(v)
        f0, *fs = self.evaluate(pts, stage)
        cols = []
        for j in range(n):
            fp, fm = fs[2 * j], fs[2 * j + 1]
            width = hp[j] + hm[j]
            cols.append((fp - fm) / width if width > 0.0 else np.zeros_like(f0))
        return np.column_stack(cols)

    def scan(self, u: np.ndarray, stage: str, factors: tuple[float, ...]) -> np.ndarray:
        """Best of u and its moves along each parameter by ``factors``."""
        o = self.o
        cands = self.space.scan_points(u, factors)
        costs = [robust_cost(r, o.loss, o.f_scale) for r in self.evaluate(cands, stage)]
        return cands[int(np.argmin(costs))]

    def stage_residuals(self, v: np.ndarray, stage: str, w: float, u_ref: np.ndarray) -> np.ndarray:
        """A stage's residuals, with the pull ``w (v - u_ref)`` to its start unless w is 0."""
        r = self.evaluate([np.asarray(v, dtype=float)], stage)[0]
        return r if w == 0.0 else np.concatenate([r, w * (v - u_ref)])

    def stage_jacobian(self, v: np.ndarray, stage: str, w: float, u_ref: np.ndarray) -> np.ndarray:
        """Jacobian of :meth:`stage_residuals` (``u_ref`` only for the same signature)."""
        j = self.jacobian(v, stage)
        return j if w == 0.0 else np.vstack([j, w * np.eye(len(self.space.names))])

    def run_stage(
        self, u: np.ndarray, i_stage: int, stage: str, factors: tuple[float, ...] | None = None
    ) -> np.ndarray:
        """Scan (by ``factors``, default the option's), then robust least squares on one
        stage's window from ``u``; its optimum."""
        from scipy.optimize import least_squares

        o = self.o
        n_before = self.evaluations
        factors = o.scan_factors if factors is None else factors
        if factors:
            u = self.scan(u, stage, factors)
        # a weak pull back to the stage's start values, in every stage but the last
        last = i_stage >= len(o.stages) - 1
        w = 0.0 if last or o.stage_prior is None else 1.0 / o.stage_prior
        u_ref = u.copy()
        sol = least_squares(
            self.stage_residuals,
            u,
            jac=self.stage_jacobian,
            bounds=(self.space.u_lo, self.space.u_hi),
            method="trf",
            loss=o.loss,
            f_scale=o.f_scale,
            x_scale=1.0,
            xtol=o.x_tol,
            ftol=o.f_tol,
            gtol=1e-10,
            max_nfev=o.max_evaluations,
            args=(stage, w, u_ref),
        )
        u = np.asarray(sol.x, dtype=float)
        self.stages_log.append(
            {
                "stage": stage if self.diff_step == o.diff_step else f"polish ({stage})",
                "values": self.space.values(u),
                "cost": float(sol.cost),
                "evaluations": self.evaluations - n_before,
                "message": str(sol.message),
            }
        )
        self.sol = sol
        return u

    def restart(self, u: np.ndarray, u_start: np.ndarray) -> np.ndarray:
        """The last stage once more, straight from the start values; the point of the
        lower cost (this one or ``u``, the staged optimum).

        Why: a short window can lead into a wrong basin of the piecewise smooth
        cost that the later windows cannot leave (a ``default`` record: the
        loading window took the laminar resistance to -22 %, and the staged fit
        ended at 29 times the truth's cost; the last stage from the start values
        reached 3 times).
        """
        o = self.o
        stage = o.stages[-1]
        cost = robust_cost(self.evaluate([u], stage)[0], o.loss, o.f_scale)
        v = self.run_stage(u_start, len(o.stages), stage)
        self.stages_log[-1]["stage"] = f"restart ({stage})"
        c = robust_cost(self.evaluate([v], stage)[0], o.loss, o.f_scale)
        return v if c < cost else u

    def polish(self, u: np.ndarray) -> np.ndarray:
        """Continue the last stage from ``u`` with the finer Jacobian step
        ``polish_diff_step``, a fresh trust region and a scan by ``polish_factors``
        before each round, until a round lowers the cost by less than ``f_tol``
        (at most ``polish_rounds`` rounds); the best point.

        Why: the stages' 3 % forward difference is a secant over many valve events,
        wide enough to step over the piecewise smooth cost far from the optimum, but
        30-40 times wider than the areas' 90 % intervals (about 0.08 %); near the
        optimum its Gauss-Newton steps stop predicting the cost, the trust region
        shrinks and the optimizer stops (``xtol``) with the cost 2-5 times the
        truth's on synthetic records (docs/measured.md, coverage study).
        """
        o = self.o
        if o.polish_rounds == 0:
            return u
        stage = o.stages[-1]
        cost = robust_cost(self.evaluate([u], stage)[0], o.loss, o.f_scale)
        self.diff_step = o.polish_diff_step
        try:
            for _ in range(o.polish_rounds):
                v = self.run_stage(u, len(o.stages), stage, o.polish_factors)
                c = robust_cost(self.evaluate([v], stage)[0], o.loss, o.f_scale)
                if c < cost:
                    u, gain, cost = v, cost - c, c
                else:
                    gain = 0.0
                if gain <= o.f_tol * cost:
                    break
        finally:
            self.diff_step = o.diff_step
        return u

    def run(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """All stages from the start values: the optimum ``u``, the residuals at the start
        and at the optimum and the Jacobian there (whole record)."""
        space = self.space
        u = np.clip(np.zeros(len(space.names)), space.u_lo, space.u_hi)  # x_start on a bound
        r0 = self.evaluate([u], "all")[0]
        if self.ev.failed_runs:
            raise FitError(f"the model fails with the start vehicle: {self.ev.first_failure}")
        u_start = u.copy()
        for i_stage, stage in enumerate(self.o.stages):
            u = self.run_stage(u, i_stage, stage)
        if self.o.restart and len(self.o.stages) > 1:
            u = self.restart(u, u_start)
        u = self.polish(u)
        r_opt = self.evaluate([u], "all")[0]
        j_opt = self.jacobian(u, "all")
        return u, r0, r_opt, j_opt


def _input_refits(
    space: ParameterSpace,
    veh: Vehicle,
    targets: list[FitTarget],
    o: FitOptions,
    u_hat: np.ndarray,
    jac: np.ndarray,
    workers: int,
    progress: ProgressCallback | None,
) -> tuple[np.ndarray, dict[str, Any]]:
    """The deviations ``u_k - u_hat`` (K, n) of the whole-record cost refitted from the
    optimum on ``o.ci_refits`` drawn sets of the records' inputs
    (:mod:`lvsim.measured.fit.refits`), each by chord Gauss-Newton steps with the fit's
    central-difference Jacobian ``jac`` (:func:`~lvsim.measured.fit.refits.chord_refit`),
    and what they cost.
    """
    draws = drawn_records(targets, o.ci_refits)
    flat = [t for d in draws for t in d]
    nt = len(targets)
    out = np.empty((len(draws), u_hat.size))
    evaluations = 0
    costs: list[list[float]] = []
    with Evaluator(veh, flat, o, max(1, min(workers, nt))) as ev:
        for k in range(len(draws)):
            report = None
            if progress is not None:
                label, base = f"refit {k + 1}/{len(draws)}", evaluations

                def report(stage: str, n: int, cost: float, label=label, base=base) -> None:
                    progress(label, base + n, cost)

            sub = _StagedFit(space, ev, o, report, subset=range(k * nt, (k + 1) * nt))
            r_start = sub.evaluate([u_hat], "all")[0]
            v, cost, _ = chord_refit(
                lambda w, sub=sub: sub.evaluate([w], "all")[0],
                u_hat,
                jac,
                o.loss,
                o.f_scale,
                (space.u_lo, space.u_hi),
            )
            costs.append([robust_cost(r_start, o.loss, o.f_scale), cost])
            evaluations += sub.evaluations
            out[k] = v - u_hat
    detail: dict[str, Any] = {
        "input_refit_evaluations": evaluations,
        "input_refit_failed_runs": ev.failed_runs,
        "input_refit_costs": costs,
    }
    if ev.failed_runs:
        detail["input_refit_first_failure"] = ev.first_failure
    return out, detail


def _uncertainty(r_opt: np.ndarray, j_opt: np.ndarray, n_par: int) -> tuple[np.ndarray, np.ndarray]:
    """Standard errors of ``u`` from ``s^2 (J^T J)^-1`` and the correlation matrix."""
    dof = max(r_opt.size - n_par, 1)
    s2 = float(r_opt @ r_opt) / dof
    jtj = j_opt.T @ j_opt
    cov_u = s2 * np.linalg.pinv(jtj)
    se_u = np.sqrt(np.clip(np.diag(cov_u), 0.0, None))
    # a parameter the residuals do not move at all is not identified: no error bar
    se_u[np.diag(jtj) <= 1e-300] = math.inf
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov_u / np.outer(se_u, se_u)
    return se_u, corr


def _fitted_vehicle(
    veh: Vehicle, names: list[str], fitted: dict[str, float], targets: list[FitTarget]
) -> Vehicle:
    """``veh`` with the fitted values, named after them and the records."""
    label = ", ".join(ALIAS_OF.get(n, n) for n in names)
    return Vehicle.from_dict(
        {
            **veh.with_values(fitted).to_dict(),
            "name": f"{veh.name}; {label} fitted to {', '.join(t.name for t in targets)}",
        }
    )
