"""Intervals of the fitted parameters that hold their coverage
(:func:`parameter_intervals`).

Why not ``s^2 (J^T J)^-1``
--------------------------
The textbook covariance assumes independent residuals and fixed, exactly
known model inputs. Neither holds for a stationary-test record:

- the residuals of neighbouring bins are correlated (a valve event matched a
  little early, a lever swing slightly out of phase: model error is smooth in
  time), so the residual vector holds fewer independent pieces of
  information than it has entries;
- the model is driven by inputs *estimated from the same record* (the force
  pattern fitted to the noisy load cell, the rod offsets and pressure zeros
  from means at rest). A ramp corner 2 ms late moves the fitted valve areas
  by a few 1e-4; the sensor noise of the residuals moves them by less.

On 80 s synthetic records of ``default`` the Jacobian standard errors were 5-10
times smaller than the actual errors (docs/measured.md, coverage study).

The sandwich interval (``method = "sandwich"``, the default)
-------------------------------------------------------------
The fit solves the estimating equation of the robust least squares,
``U(u) = sum_i psi_i r_i J_i = 0`` (``psi_i = rho'(z_i)``, ``z_i = (r_i /
f_scale)^2``, J the finite-difference Jacobian at the optimum). To first
order the error of ``u`` is ``du = -A^-1 dU`` with ``A = J^T diag(h) J``,
``h_i = rho'(z_i) + 2 z_i rho''(z_i)`` (the Gauss-Newton Hessian of the
robust cost, as ``scipy.optimize.least_squares`` builds it), so

    Cov(u) = A^-1 (S_res + S_in) A^-1.

``S_res``, the residual part, is the heteroskedasticity-and-autocorrelation
consistent (HAC) covariance of the per-bin scores ``g_t = sum_{i in bin t}
psi_i r_i J_i`` (all channels of a bin together), record by record:
prewhitened by a VAR(1) (Andrews and Monahan 1992), the Bartlett kernel with
Andrews' (1991) AR(1) plug-in bandwidth ``L = 1.1447 (alpha n)^(1/3)`` bins on
the innovations, recoloured (:func:`long_run_covariance`): an
effective-sample-size correction for correlated residuals (for white
residuals it reduces to ``s^2 J^T J``).

``S_in``, the input part, propagates the uncertainty of each record's inputs
(:class:`~lvsim.measured.fit.inputs.InputUncertainty`). By default
(``FitOptions.ci_refits`` > 0) the force pattern, the load cell zero and the
rods are propagated by refits on drawn inputs (:mod:`lvsim.measured.fit.refits`:
their second moment ``C_refit`` joins as ``Cov(u) = A^-1 (S_res + S_in) A^-1 +
C_refit``, and the interval takes a Student t quantile), and only the pressure
zeros and the model's sampling error linearly as below. With ``ci_refits = 0``
all of them are linear: every inner knot time
and knot value of the force pattern and every rod offset is moved by one
standard deviation either way, the model rerun at the optimum, and the
central difference ``dr_q`` of the residuals gives the score change ``d_q =
J^T diag(h) dr_q``; ``S_in = D R D^T`` with ``R`` the correlation of the
knots (rods independent). The load cell's zero (the force mean over the
rest before loading) shifts every knot after the rest. A pressure zero moves
its channel's residuals by a constant, done in closed form. The score
changes are robust scores, ``J^T (psi(r + dr) (r + dr) - psi(r) r)``, so a
valve event that one input change adds or removes counts as the robust fit
would weigh it. The model's own sampling error joins as one more term: the
score change when the model's bin means are taken from 80 samples per bin
instead of the fit's 20 (a systematic error, counted as one standard
deviation). The cost: two model runs per input parameter and record (about
31 for a record with six knots), once after the fit.

The 90 % interval is ``u +- 1.645 sqrt(Cov_jj)`` (normal; with refits ``u +-
t_0.95(nu_j) sqrt(Cov_jj)``, ``nu_j`` the Welch-Satterthwaite degrees of freedom), back in
parameter units (``x = x_start exp(u)`` for log-scaled parameters, so the
interval is asymmetric), clipped to the search bounds.

The record-level bootstrap (``method = "records"``)
---------------------------------------------------
With several records, each record's total score ``T_k = sum_t g_t`` is one
independent draw that carries all of that record's errors (noise, inputs,
model error). Resampling records with replacement and taking the one-step
(linearised) update ``du* = -A^-1 sum_k m_k (T_k - mean T)`` (``m`` the
multinomial counts) gives 2000 replicates; their covariance takes the
place of the sandwich's in the same normal interval. It needs at least two
records (better five or more: with K records it can only see K - 1
directions); no model runs.

References
----------
D. W. K. Andrews, "Heteroskedasticity and autocorrelation consistent
covariance matrix estimation", Econometrica 59 (1991) 817-858.
D. W. K. Andrews, J. C. Monahan, "An improved heteroskedasticity and
autocorrelation consistent covariance matrix estimator", Econometrica 60
(1992) 953-966.
W. K. Newey, K. D. West, "A simple, positive semi-definite, heteroskedasticity
and autocorrelation consistent covariance matrix", Econometrica 55 (1987)
703-708.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from lvsim.errors import FitError
from lvsim.measured.fit.inputs import perturbed_pattern, shifted_pattern
from lvsim.measured.fit.options import ALIAS_OF, CI_METHODS, SAMPLES_PER_BIN, FitOptions
from lvsim.measured.fit.parameters import ParameterSpace, insensitive_parameters
from lvsim.measured.fit.residuals import residual_block
from lvsim.measured.fit.targets import FitTarget
from lvsim.model.vehicle.params import Vehicle

#: Model samples per bin of the reference run that measures the fit's sampling error.
FINE_SAMPLES_PER_BIN = 4 * SAMPLES_PER_BIN
#: The two-sided 90 % normal quantile, Phi^-1(0.95) [-].
Z90 = 1.6448536269514722
#: Replicates of the record-level bootstrap.
BOOTSTRAP_REPLICATES = 2000


class _InputRunFailed(Exception):
    """A model run with a moved record input failed (its message)."""


@dataclass
class Intervals:
    """90 % intervals of the fitted parameters.

    Attributes
    ----------
    method : str
        ``sandwich`` or ``records`` (module docstring).
    low, high : dict
        Interval ends by dotted name [SI]; None where there is no interval.
    cov_u : ndarray (n, n)
        Covariance of the scaled parameters ``u`` (NaN rows for a parameter
        without interval).
    notes : dict
        Why a parameter has no interval, or that its interval reaches a search bound.
    detail : dict
        Method settings: the HAC bandwidth per record [bins], the share of the
        variance from the inputs per parameter, the number of model runs.
    """

    method: str
    low: dict[str, float | None]
    high: dict[str, float | None]
    cov_u: np.ndarray
    notes: dict[str, str] = field(default_factory=dict)
    detail: dict[str, Any] = field(default_factory=dict)


def loss_weights(r: np.ndarray, loss: str, f_scale: float) -> tuple[np.ndarray, np.ndarray]:
    """Score and Hessian weights of the robust loss at the residuals ``r``.

    With ``z = (r / f_scale)^2`` and the cost ``0.5 f_scale^2 sum rho(z)``, the
    gradient is ``sum rho'(z) r J`` and the Gauss-Newton Hessian ``J^T
    diag(rho'(z) + 2 z rho''(z)) J``. ``rho`` as in ``scipy.optimize.least_squares``:
    linear ``z``; soft_l1 ``2 (sqrt(1 + z) - 1)``; huber ``z`` (z <= 1) or
    ``2 sqrt(z) - 1``; cauchy ``ln(1 + z)``; arctan ``arctan(z)``.

    Returns
    -------
    psi, h : arrays
        ``rho'(z)`` and ``max(rho'(z) + 2 z rho''(z), 0)`` [-].
    """
    z = (np.asarray(r, dtype=float) / f_scale) ** 2
    if loss == "linear":
        d1, d2 = np.ones_like(z), np.zeros_like(z)
    elif loss == "soft_l1":
        d1, d2 = (1.0 + z) ** -0.5, -0.5 * (1.0 + z) ** -1.5
    elif loss == "huber":
        big = z > 1.0
        zs = np.where(big, z, 1.0)
        d1, d2 = np.where(big, zs**-0.5, 1.0), np.where(big, -0.5 * zs**-1.5, 0.0)
    elif loss == "cauchy":
        d1, d2 = 1.0 / (1.0 + z), -1.0 / (1.0 + z) ** 2
    elif loss == "arctan":
        d1, d2 = 1.0 / (1.0 + z**2), -2.0 * z / (1.0 + z**2) ** 2
    else:
        raise FitError(f"fit option loss = {loss!r}: unknown")
    return d1, np.clip(d1 + 2.0 * z * d2, 0.0, None)


def row_bins(targets: list[FitTarget], options: FitOptions) -> list[np.ndarray]:
    """For each target, the time bin of each of its rows in the residual vector
    ("all" stage: pressures (bin, spring) then levers (bin, spring)), offset to
    the whole vector: a list of (rows, bins) index arrays."""
    out, start = [], 0
    groups = 2 if math.isfinite(options.lever_scale_mm) else 1
    for t in targets:
        n = t.n_bins("all")
        bins = np.tile(np.repeat(np.arange(n), 4), groups)
        out.append(np.column_stack([start + np.arange(bins.size), bins]))
        start += bins.size
    return out


def bin_scores(rows: np.ndarray, n_bins: int, contrib: np.ndarray) -> np.ndarray:
    """Per-bin sums (n_bins, p) of the row contributions ``contrib`` (m, p)."""
    g = np.zeros((n_bins, contrib.shape[1]))
    np.add.at(g, rows[:, 1], contrib[rows[:, 0]])
    return g


def andrews_bandwidth(g: np.ndarray) -> int:
    """Bartlett-kernel bandwidth [bins] by Andrews' (1991) AR(1) plug-in rule.

    For each score column ``a``, ``rho_a`` is its lag-1 autocorrelation and
    ``s_a^2`` its innovation variance; ``alpha = sum 4 rho^2 s^4 / ((1 - rho)^6
    (1 + rho)^2) / sum s^4 / (1 - rho)^4`` and ``L = ceil(1.1447 (alpha
    n)^(1/3))`` (at least 1, at most n / 2).
    """
    n = g.shape[0]
    if n < 4:
        return 1
    num = den = 0.0
    for a in range(g.shape[1]):
        x = g[:, a] - g[:, a].mean()
        xx = float(x[:-1] @ x[:-1])
        if xx <= 0.0:
            continue
        rho = min(max(float(x[1:] @ x[:-1]) / xx, -0.97), 0.97)
        s2 = float(np.mean((x[1:] - rho * x[:-1]) ** 2))
        num += 4.0 * rho**2 * s2**2 / ((1.0 - rho) ** 6 * (1.0 + rho) ** 2)
        den += s2**2 / (1.0 - rho) ** 4
    alpha = num / den if den > 0.0 else 0.0
    return int(min(max(math.ceil(1.1447 * (alpha * n) ** (1.0 / 3.0)), 1), max(n // 2, 1)))


def hac_covariance(g: np.ndarray, bandwidth: int) -> np.ndarray:
    """Bartlett (Newey-West) long-run covariance of the centred score series ``g`` (n, p):
    ``sum_{|l| < L} (1 - |l| / L) Gamma_l`` times n (the covariance of the sum)."""
    x = g - g.mean(axis=0)
    s = x.T @ x
    for lag in range(1, bandwidth):
        c = x[lag:].T @ x[:-lag]
        s += (1.0 - lag / bandwidth) * (c + c.T)
    return s


def long_run_covariance(g: np.ndarray) -> tuple[np.ndarray, int]:
    """Long-run covariance of the score series ``g`` (n, p), prewhitened (Andrews and
    Monahan 1992): the covariance of its sum.

    A VAR(1) ``x_t = Phi x_{t-1} + e_t`` is fitted to the centred scores by least
    squares (eigenvalues of ``Phi`` shrunk to at most 0.97 in magnitude), the
    innovations get the Bartlett HAC (:func:`hac_covariance`) with Andrews'
    bandwidth, and the result is recoloured: ``(I - Phi)^-1 S_e (I - Phi)^-T``.
    Prewhitening removes most of the downward bias that the Bartlett kernel
    alone has for strongly autocorrelated scores.

    Returns
    -------
    covariance : array (p, p)
    bandwidth : int
        Of the innovations [bins].
    """
    x = g - g.mean(axis=0)
    n, p = x.shape
    if n < 8:
        return x.T @ x, 1
    a, b = x[1:], x[:-1]
    phi = np.linalg.lstsq(b, a, rcond=None)[0].T
    w, v = np.linalg.eig(phi)
    big = np.abs(w) > 0.97
    if big.any():
        w = np.where(big, 0.97 * w / np.abs(w), w)
        phi = np.real(v @ np.diag(w) @ np.linalg.inv(v))
    e = a - b @ phi.T
    bw = andrews_bandwidth(e)
    s_e = hac_covariance(e, bw) * n / (n - 1)
    m = np.linalg.inv(np.eye(p) - phi)
    return m @ s_e @ m.T, bw


def _input_score_changes(
    vehicle: Vehicle,
    target: FitTarget,
    options: FitOptions,
    r_target: np.ndarray,
    j_target: np.ndarray,
    jw_target: np.ndarray,
    linear_pattern_and_rods: bool = True,
) -> tuple[list[np.ndarray], list[np.ndarray], int]:
    """Score changes ``d_q`` of the target's input parameters (one sd each).

    Returns the knot group (inner times then values; correlated) and the
    independent group (rods, pressure zeros, the model's sampling), and the model
    runs made. With ``linear_pattern_and_rods`` False the force pattern, the load
    cell zero and the rods are left out (the refits propagate them,
    :mod:`lvsim.measured.fit.refits`).
    """
    inp = target.inputs
    if inp is None:
        return [], [], 0
    runs = 0

    def response(tgt_plus: FitTarget, tgt_minus: FitTarget) -> np.ndarray:
        nonlocal runs
        rp, msg_p = residual_block(vehicle, tgt_plus, options)
        rm, msg_m = residual_block(vehicle, tgt_minus, options)
        runs += 2
        if msg_p or msg_m:
            raise _InputRunFailed(msg_p or msg_m)
        # the robust score at the moved inputs: a valve event that one input
        # change adds or removes counts as the robust fit would weigh it
        psi_p, _ = loss_weights(rp, options.loss, options.f_scale)
        psi_m, _ = loss_weights(rm, options.loss, options.f_scale)
        return j_target.T @ (0.5 * (psi_p * rp - psi_m * rm))

    knots: list[np.ndarray] = []
    indep: list[np.ndarray] = []
    if linear_pattern_and_rods:
        sds = np.concatenate([inp.knot_times_sd_s, inp.knot_values_sd_n])
        for q, sd in enumerate(sds):
            if not sd > 0.0:
                knots.append(np.zeros(j_target.shape[1]))
                continue
            plus = dataclasses.replace(target, pattern=perturbed_pattern(target.pattern, q, sd))
            minus = dataclasses.replace(target, pattern=perturbed_pattern(target.pattern, q, -sd))
            knots.append(response(plus, minus))
        if inp.force_zero_sd_n > 0.0:
            # the knots after the rest (the first two bound it) carry the zero's error
            after = float(target.pattern.times[1])
            sd = inp.force_zero_sd_n
            plus = dataclasses.replace(target, pattern=shifted_pattern(target.pattern, sd, after))
            minus = dataclasses.replace(target, pattern=shifted_pattern(target.pattern, -sd, after))
            indep.append(response(plus, minus))
        for k, sd in enumerate(inp.rods_sd_mm):
            if not sd > 0.0:
                continue
            rods_p, rods_m = list(target.rods_mm), list(target.rods_mm)
            rods_p[k] += sd
            rods_m[k] -= sd
            plus = dataclasses.replace(target, rods_mm=tuple(rods_p))
            minus = dataclasses.replace(target, rods_mm=tuple(rods_m))
            indep.append(response(plus, minus))
    # the model's own sampling error: its bin means from SAMPLES_PER_BIN samples per
    # bin, against four times as many (a systematic error, counted as one sd)
    r_fine, msg = residual_block(vehicle, target, options, samples_per_bin=FINE_SAMPLES_PER_BIN)
    runs += 1
    if not msg:
        psi_f, _ = loss_weights(r_fine, options.loss, options.f_scale)
        psi_0, _ = loss_weights(r_target, options.loss, options.f_scale)
        indep.append(j_target.T @ (psi_f * r_fine - psi_0 * r_target))
    n = target.n_bins("all")
    for k, sd in enumerate(inp.pressure_zero_sd_pa):
        dr = np.zeros(r_target.size)
        dr[k : 4 * n : 4] = sd / options.pressure_scale_pa  # data p - p_rest moves by -sd
        indep.append(jw_target.T @ dr)
    return knots, indep, runs


def parameter_intervals(
    space: ParameterSpace,
    u: np.ndarray,
    r: np.ndarray,
    jac: np.ndarray,
    targets: list[FitTarget],
    vehicle: Vehicle,
    options: FitOptions,
    method: str = "sandwich",
    input_refits: np.ndarray | None = None,
) -> Intervals:
    """90 % intervals of the fitted parameters (module docstring).

    Parameters
    ----------
    space : ParameterSpace
    u : array (n,)
        The optimum in scaled units.
    r : array (m,)
        Residuals at the optimum (whole records, scaled).
    jac : array (m, n)
        Their finite-difference Jacobian.
    targets : list of FitTarget
    vehicle : Vehicle
        The fitted vehicle (the input propagation reruns the model with it).
    options : FitOptions
    method : {"sandwich", "records"}
    input_refits : array (K, n), optional
        ``sandwich`` only: the deviations of K refits on drawn inputs
        (:mod:`lvsim.measured.fit.refits`). Given, they propagate
        the force pattern, the load cell zero and the rods in place of the linear
        propagation, and the interval takes the Student t quantile of the
        Welch-Satterthwaite degrees of freedom.

    Raises
    ------
    FitError
        An unknown method, or ``records`` with a single record.
    """
    check_ci_method(method, len(targets))
    names = space.names
    n = len(names)
    dead = set(insensitive_parameters(names, jac))
    live = [j for j, nm in enumerate(names) if nm not in dead]
    notes = {
        nm: "no interval: the residuals do not depend on it (zero sensitivity); it is not "
        "determined by these records"
        for nm in names
        if nm in dead
    }
    psi, h = loss_weights(r, options.loss, options.f_scale)
    cov = np.full((n, n), math.nan)
    detail: dict[str, Any] = {}
    quantile = np.full(n, Z90)
    refits = None if method != "sandwich" or input_refits is None else np.asarray(input_refits)
    if live:
        j_live = jac[:, live]
        a = (j_live * h[:, None]).T @ j_live
        a_inv = np.linalg.pinv(a)
        score_rows = (psi * r)[:, None] * j_live
        per_target = row_bins(targets, options)
        if method == "sandwich":
            try:
                c, detail = _sandwich(
                    a_inv,
                    score_rows,
                    h,
                    j_live,
                    r,
                    per_target,
                    targets,
                    vehicle,
                    options,
                    None if refits is None else refits[:, live],
                )
            except _InputRunFailed as exc:
                c = np.full((len(live), len(live)), math.nan)
                detail = {}
                for nm in names:
                    notes.setdefault(
                        nm,
                        "no interval: the model fails when a record input is moved by one "
                        f"standard deviation ({exc})",
                    )
        else:
            c, detail = _records_bootstrap(a_inv, score_rows, per_target, targets)
        for a_i, j in enumerate(live):
            for b_i, k in enumerate(live):
                cov[j, k] = c[a_i, b_i]
        share = detail.pop("_input_share", None)
        if share is not None:
            detail["input_share"] = {names[j]: share[a_i] for a_i, j in enumerate(live)}
        lin = detail.pop("_variance_without_refits", None)
        if lin is not None:
            detail["variance_u_without_refits"] = {
                names[j]: float(lin[a_i]) for a_i, j in enumerate(live)
            }
        dof = detail.pop("_dof", None)
        if dof is not None:
            detail["degrees_of_freedom"] = {}
            for a_i, j in enumerate(live):
                nu = float(dof[a_i])
                quantile[j] = interval_quantile(nu)
                detail["degrees_of_freedom"][names[j]] = nu if math.isfinite(nu) else None
    low: dict[str, float | None] = {}
    high: dict[str, float | None] = {}
    for j, nm in enumerate(names):
        sd = math.sqrt(cov[j, j]) if math.isfinite(cov[j, j]) and cov[j, j] >= 0.0 else math.nan
        if not math.isfinite(sd):
            low[nm] = high[nm] = None
            notes.setdefault(nm, "no interval: the covariance is not finite")
            continue
        lo_u = max(u[j] - quantile[j] * sd, space.u_lo[j])
        hi_u = min(u[j] + quantile[j] * sd, space.u_hi[j])
        if lo_u == space.u_lo[j] or hi_u == space.u_hi[j]:
            notes[nm] = (
                "the interval reaches the search bound (the records hardly determine "
                f"{ALIAS_OF.get(nm) or nm}; widen FitOptions.search_factor (Python) or give it a "
                "better start in the --vehicle file)"
            )
        pair = (
            space.to_x(np.where(np.arange(n) == j, lo_u, u)),
            space.to_x(np.where(np.arange(n) == j, hi_u, u)),
        )
        low[nm], high[nm] = float(pair[0][j]), float(pair[1][j])
    return Intervals(method, low, high, cov, notes, detail)


def _sandwich(
    a_inv: np.ndarray,
    score_rows: np.ndarray,
    h: np.ndarray,
    j_live: np.ndarray,
    r: np.ndarray,
    per_target: list[np.ndarray],
    targets: list[FitTarget],
    vehicle: Vehicle,
    options: FitOptions,
    refits: np.ndarray | None = None,
) -> tuple[np.ndarray, dict[str, Any]]:
    p = j_live.shape[1]
    s_res = np.zeros((p, p))
    s_in = np.zeros((p, p))
    bandwidths, runs = [], 0
    jw = j_live * h[:, None]
    for rows, t in zip(per_target, targets, strict=True):
        g = bin_scores(rows, t.n_bins("all"), score_rows)
        s_g, bw = long_run_covariance(g)
        bandwidths.append(bw)
        s_res += s_g
        idx = rows[:, 0]
        knots, indep, k_runs = _input_score_changes(
            vehicle, t, options, r[idx], j_live[idx], jw[idx], refits is None
        )
        runs += k_runs
        if knots and t.inputs is not None:
            d = np.column_stack(knots)
            s_in += d @ t.inputs.knot_correlation @ d.T
        for d_q in indep:
            s_in += np.outer(d_q, d_q)
    c_res = a_inv @ s_res @ a_inv
    c_in = a_inv @ s_in @ a_inv
    c_refit = np.zeros((p, p)) if refits is None else refit_covariance(refits)
    linear_var = np.diag(c_res + c_in).copy()
    c_in = c_in + c_refit
    c = c_res + c_in
    total = np.diag(c)
    share = np.where(total > 0.0, np.diag(c_in) / np.where(total > 0.0, total, 1.0), 0.0)
    detail: dict[str, Any] = {
        "hac_bandwidth_bins": bandwidths,
        "input_model_runs": runs,
        "_input_share": [float(x) for x in share],
        "input_propagation": "linear (one standard deviation each way)",
    }
    if refits is not None:
        k = refits.shape[0]
        detail["input_propagation"] = (
            f"refits on {k} drawn inputs (force pattern, load cell zero, rods); pressure "
            "zeros and the model's sampling linear"
        )
        detail["input_refits"] = k
        detail["_variance_without_refits"] = linear_var
        detail["_dof"] = satterthwaite_dof(total, np.diag(c_refit), k)
    return c, detail


def _records_bootstrap(
    a_inv: np.ndarray,
    score_rows: np.ndarray,
    per_target: list[np.ndarray],
    targets: list[FitTarget],
) -> tuple[np.ndarray, dict[str, Any]]:
    totals = np.array(
        [
            bin_scores(rows, t.n_bins("all"), score_rows).sum(axis=0)
            for rows, t in zip(per_target, targets, strict=True)
        ]
    )
    k = totals.shape[0]
    centred = totals - totals.mean(axis=0)
    rng = np.random.default_rng(0)
    counts = rng.multinomial(k, np.full(k, 1.0 / k), size=BOOTSTRAP_REPLICATES)
    du = -(counts @ centred) @ a_inv.T
    cov = np.cov(du, rowvar=False).reshape(a_inv.shape)
    return cov, {"bootstrap_replicates": BOOTSTRAP_REPLICATES, "records": k}


def interval_quantile(dof: float) -> float:
    """Half-width of the two-sided 90 % interval in standard deviations: Student's t
    quantile t_0.95(dof), the normal :data:`Z90` for infinite ``dof``."""
    if not math.isfinite(dof):
        return Z90
    from scipy.stats import t as student_t

    return float(student_t.ppf(0.95, dof))


def refit_covariance(deviations: np.ndarray) -> np.ndarray:
    """Second moment about the optimum, ``(1/K) sum_k du_k du_k^T`` (n, n)."""
    d = np.asarray(deviations, dtype=float)
    return d.T @ d / d.shape[0]


def satterthwaite_dof(total_var: np.ndarray, refit_var: np.ndarray, draws: int) -> np.ndarray:
    """Degrees of freedom of a variance whose refit part is estimated from ``draws``
    refits and the rest known: ``nu = V^2 / (V_in^2 / K)`` (Welch-Satterthwaite), inf
    where the refit part is zero."""
    total = np.asarray(total_var, dtype=float)
    part = np.asarray(refit_var, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        nu = np.where(part > 0.0, total**2 / (part**2 / draws), np.inf)
    return np.maximum(nu, float(draws))


def check_ci_method(method: str, n_records: int) -> None:
    """Refuse an unknown interval method, or ``records`` with fewer than two records.

    Raises
    ------
    FitError
    """
    if method not in CI_METHODS:
        raise FitError(f"--ci-method {method!r}: allowed {', '.join(CI_METHODS)}")
    if method == "records" and n_records < 2:
        raise FitError(
            f"--ci-method records: a record-level bootstrap needs at least 2 records, got "
            f"{n_records}; give more records or use --ci-method sandwich"
        )
