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
from lvsim.measured.fit.options import ALIAS_OF, FitOptions
from lvsim.measured.fit.parameters import (
    _search_bounds,
    check_start_values,
    insensitive_parameters,
    resolve_parameters,
)
from lvsim.measured.fit.residuals import _rms, _robust_cost, simulate_target
from lvsim.measured.fit.result import FitResult
from lvsim.measured.fit.targets import prepare_target
from lvsim.model.params import Vehicle

ProgressCallback = Callable[[str, int, float], None]
"""Called after each evaluation with (stage, evaluations so far, robust cost of it)."""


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
