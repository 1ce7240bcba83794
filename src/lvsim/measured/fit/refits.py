"""The records' inputs propagated into the fitted parameters by refits
(:func:`drawn_records`, :func:`chord_refit`; the driver runs them,
:mod:`lvsim.measured.fit.driver`).

The fit drives the model with inputs estimated from the same noisy record: the
force pattern fitted to the load cell (its knot times and values), the load
cell's zero and the rod offsets (:class:`~lvsim.measured.fit.inputs.InputUncertainty`).
The sandwich interval's linear propagation (:mod:`lvsim.measured.fit.uncertainty`)
moves each input by one standard deviation and takes the one-step Gauss-Newton
response of the parameters; on ``seed`` the inlet area's response to the force
pattern is not linear (one case: the one-step prediction +0.007 %, the refit
with the true pattern +0.049 %, its sign changing with the Jacobian step), and
the intervals covered the truth in 58 % of the fits.

Here the inputs are drawn ``K`` times from their distribution (knot times and
values jointly normal with their correlation, the load cell zero and the rods
independent normal), and on each drawn record the fit's optimality condition is
solved again from the optimum (:func:`chord_refit`): ``du_k = u_k - u_hat``. Their
second moment about the optimum, ``C_in = (1/K) sum_k du_k du_k^T``
(:func:`~lvsim.measured.fit.uncertainty.refit_covariance`), replaces the
linearised input part; it keeps
whatever the nonlinearity does to the spread (and a shift of the mean counts as
spread). With ``K`` draws the estimate of a variance has about ``K`` degrees of
freedom, so the interval takes a Student t quantile with the Welch-Satterthwaite
degrees of freedom of the total variance (the residual part counted as known,
:func:`~lvsim.measured.fit.uncertainty.satterthwaite_dof`).

The draws are seeded (``seed``) and depend only on the record's input
uncertainty: the same fit gives the same interval.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np

from lvsim.measured.fit.inputs import perturbed_pattern, shifted_pattern
from lvsim.measured.fit.residuals import robust_cost
from lvsim.measured.fit.targets import FitTarget
from lvsim.measured.fit.uncertainty import loss_weights


def drawn_target(target: FitTarget, rng: np.random.Generator) -> FitTarget:
    """The target with its inputs drawn once from their distribution.

    The force pattern's inner knot times and all knot values are drawn jointly
    (standard deviations and correlation of
    :func:`~lvsim.measured.fit.inputs.pattern_covariance`), a knot time staying
    strictly between its (drawn) neighbours; the load cell's zero shifts every
    knot after the rest; each rod offset moves by its own normal draw. The
    measured channels stay as they are. A target without input uncertainty is
    returned unchanged.
    """
    inp = target.inputs
    if inp is None:
        return target
    sds = np.concatenate([inp.knot_times_sd_s, inp.knot_values_sd_n])
    corr = np.asarray(inp.knot_correlation, dtype=float)
    # a correlation from a pseudo-inverse may be semi-definite: eigen-decomposition
    w, v = np.linalg.eigh(0.5 * (corr + corr.T))
    z = v @ (np.sqrt(np.clip(w, 0.0, None)) * rng.standard_normal(w.size))
    pattern = target.pattern
    for q, sd in enumerate(sds):
        if sd > 0.0:
            pattern = perturbed_pattern(pattern, q, float(sd * z[q]))
    if inp.force_zero_sd_n > 0.0:
        after = float(target.pattern.times[1])
        shift_n = float(inp.force_zero_sd_n * rng.standard_normal())
        pattern = shifted_pattern(pattern, shift_n, after)
    rods = tuple(
        float(e + sd * rng.standard_normal()) if sd > 0.0 else float(e)
        for e, sd in zip(target.rods_mm, inp.rods_sd_mm, strict=True)
    )
    return dataclasses.replace(target, pattern=pattern, rods_mm=rods)


def drawn_records(targets: list[FitTarget], draws: int, seed: int = 0) -> list[list[FitTarget]]:
    """``draws`` sets of the fitted records, each with every record's inputs drawn
    once (:func:`drawn_target`), from the seed ``seed``: reproducible.

    Raises
    ------
    ValueError
        ``draws`` below 2 (a spread needs two draws).
    """
    if isinstance(draws, bool) or not isinstance(draws, int) or draws < 2:
        raise ValueError(f"drawn_records: draws = {draws!r}, need an int >= 2")
    rng = np.random.default_rng([2029, seed])
    return [[drawn_target(t, rng) for t in targets] for _ in range(draws)]


def chord_refit(
    residuals: Callable[[np.ndarray], np.ndarray],
    u0: np.ndarray,
    jac: np.ndarray,
    loss: str,
    f_scale: float,
    bounds: tuple[np.ndarray, np.ndarray],
    max_iterations: int = 8,
    step_tol: float = 1e-2,
) -> tuple[np.ndarray, float, int]:
    """Solve ``J^T (psi(r(u)) r(u)) = 0`` from ``u0`` by chord (fixed-Jacobian)
    Gauss-Newton steps, ``J`` the fit's central-difference Jacobian held.

    Each step is ``du = -(J^T diag(h) J)^+ J^T (psi r)`` (the robust loss's weights
    ``psi = rho'``, ``h = rho' + 2 z rho''``,
    :func:`~lvsim.measured.fit.uncertainty.loss_weights`), clipped to ``bounds``. It
    stops when a step is below ``step_tol`` times each parameter's linearised standard
    deviation ``sqrt(diag((J^T J)^+))`` (in the residuals' units), when a step comes out
    longer than the one before (not contracting: the last point is kept), or after
    ``max_iterations``.

    Why this and not a descent method: the equation is the fit's own optimality
    condition with the 1 % secant slope that the intervals use; at the scale of an
    interval (0.01-0.1 %) the valve timing makes the cost rough, so a step that
    must lower the cost is often refused at once, and the refit ends where it
    started (a trust-region solver: 9 of 12 refits of one ``default`` record; a
    backtracking chord: 6 of 12 of one ``seed`` record), which understates the spread.
    The fixed point differs from the drawn record's exact optimum by a
    second-order term (the change of the slope over the step times the residuals).

    Returns
    -------
    u : array (n,)
    cost : float
        Robust cost at ``u``.
    evaluations : int
        Calls of ``residuals``.
    """
    lo, hi = bounds
    u = np.asarray(u0, dtype=float).copy()
    r = residuals(u)
    evaluations = 1
    sd = np.sqrt(np.clip(np.diag(np.linalg.pinv(jac.T @ jac)), 0.0, None))
    scale = np.where(sd > 0.0, sd, np.inf)
    previous = np.inf
    for _ in range(max_iterations):
        psi, h = loss_weights(r, loss, f_scale)
        a = (jac * h[:, None]).T @ jac
        step = -np.linalg.pinv(a) @ (jac.T @ (psi * r))
        size = float(np.max(np.abs(step) / scale))
        if size > previous:
            break  # not contracting: keep the point reached
        u = np.clip(u + step, lo, hi)
        r = residuals(u)
        evaluations += 1
        previous = size
        if size <= step_tol:
            break
    return u, robust_cost(r, loss, f_scale), evaluations


def accepted_refits(
    deviations: np.ndarray, costs: np.ndarray, fit_cost: float, max_cost_ratio: float | None
) -> np.ndarray:
    """The refits that count (boolean mask): finite ones, and with ``max_cost_ratio``
    given, those whose robust cost ends at most that many times the fit's own.

    The option's idea: the valve events make the model's response to its inputs piecewise. A
    drawn force pattern can move a lever across a dead-zone edge that the record's
    own pattern does not, and the refit on it ends far from the record (one
    ``seed`` record: one refit at 68 times the fit's cost, the others at 1-11
    times). The fit's own low cost says that the record's
    inputs are not of that kind, so those draws are not plausible inputs of this
    record. Against it: the intervals' coverage is over records, and a record whose
    own input error is of that kind is fitted by the same estimator; dropping such
    refits narrowed the intervals below their coverage in the study
    (docs/measured.md), so by default every refit counts
    (``FitOptions.ci_refit_max_cost_ratio`` None).

    Parameters
    ----------
    deviations : array (K, n)
    costs : array (K,)
        Robust cost at the end of each refit (on its drawn record).
    fit_cost : float
        The fit's robust cost.
    max_cost_ratio : float or None
        Largest accepted ``cost / fit_cost``; None accepts every finite refit.
    """
    c = np.asarray(costs, dtype=float)
    ok = np.isfinite(c) & np.all(np.isfinite(np.asarray(deviations, dtype=float)), axis=1)
    if max_cost_ratio is None:
        return ok
    return ok & (c <= max_cost_ratio * fit_cost)
