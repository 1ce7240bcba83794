"""Indicators and study statistics (seed Eq. 5, 6; docs/model.md section 7).

Plain functions on arrays, shared by simulated results, sweeps and measured
records.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

__all__ = [
    "correlation_summary",
    "pearson_r",
    "rod_indicators",
    "rod_angles_deg",
    "rods_from_lever_rest",
    "window_mean",
    "window_rows",
    "pressure_differences",
]


def rod_angles_deg(rods_mm: Sequence[float], lever_length: float) -> np.ndarray:
    """Rod offsets as lever angles theta_i = e_i / L_lever [deg].

    Sign (docs/model.md section 4): e_i > 0 is a longer rod, which holds its corner higher.
    theta_i is the rod offset as an angle, the opposite of the lever reading
    that the offset causes at rest (a lever reading > 0 means corner high; at
    rest a lever with rod offset e reads lambda = -e / L, see
    :func:`rods_from_lever_rest`).

    Parameters
    ----------
    rods_mm : sequence of 4 float
        Rod-length offsets e_1..e_4 as lever-tip displacement [mm].
    lever_length : float
        Lever length [m].
    """
    rods = np.asarray(rods_mm, dtype=float) * 1e-3
    return np.degrees(rods / lever_length)


def rods_from_lever_rest(lever_rest_deg: Sequence[float], lever_length: float) -> np.ndarray:
    """Rod offsets from the lever angles read at rest, e_i = -L_lever * lambda_i [mm].

    The lever angle is lambda_i = (H_i - H_ref - e_i) / L_lever (docs/model.md section 4;
    > 0: corner high). At rest, with the corner at its reference height, a
    lever reads lambda_i = -e_i / L_lever: a longer rod (e_i > 0, which holds
    its corner higher) reads as a low corner. In lever-tip displacement the
    rod offset is minus the tip reading, e_i = -(L_lever lambda_i).

    Parameters
    ----------
    lever_rest_deg : sequence of float
        Lever angles at rest (any shape; the levers along the last axis) [deg].
    lever_length : float
        Lever length [m].

    Returns
    -------
    ndarray
        Rod offsets e_i as lever-tip displacement [mm], the shape of the input.
    """
    lam = np.radians(np.asarray(lever_rest_deg, dtype=float))
    return -lam * lever_length * 1e3


def rod_indicators(angles_deg: Sequence[float]) -> tuple[float, float]:
    """Left/right and diagonal difference of the LV rod angles (seed Eq. 5, 6) [deg].

    e_LR   = (theta_1 + theta_3)/2 - (theta_2 + theta_4)/2
    e_diag = (theta_1 + theta_4)/2 - (theta_2 + theta_3)/2

    Positions: 1 bogie 1 left, 2 bogie 1 right, 3 bogie 2 left, 4 bogie 2 right.
    The angles are the rod offsets theta_i = e_i / L_lever (:func:`rod_angles_deg`;
    e_i > 0 longer rod, holds its corner higher), not the lever readings at
    rest, which have the opposite sign; so e_diag > 0 when rods 1 and 4 are
    longer, and then var_1 > 0, var_2 < 0 (docs/model.md section 7).
    """
    th = np.asarray(angles_deg, dtype=float)
    if th.shape[-1] != 4:
        raise ValueError(f"need 4 lever angles, got {th.shape[-1]}")
    e_lr = 0.5 * (th[..., 0] + th[..., 2]) - 0.5 * (th[..., 1] + th[..., 3])
    e_diag = 0.5 * (th[..., 0] + th[..., 3]) - 0.5 * (th[..., 1] + th[..., 2])
    return e_lr, e_diag


def pressure_differences(p_gauge: np.ndarray) -> np.ndarray:
    """Left minus right air spring pressure per bogie, dP_1 = p_1 - p_2, dP_2 = p_3 - p_4 [Pa].

    ``p_gauge`` has the four springs along its last axis.
    """
    p = np.asarray(p_gauge, dtype=float)
    return np.stack([p[..., 0] - p[..., 1], p[..., 2] - p[..., 3]], axis=-1)


def window_mean(t: np.ndarray, values: np.ndarray, t_start: float, t_stop: float) -> np.ndarray:
    """Time average of ``values`` over [t_start, t_stop], the window clipped to the samples.

    The exact mean of the piecewise-linear interpolant of the samples (the
    trapezoid rule with the window's edges interpolated), so it does not
    depend on where the samples fall. Works along axis 0; a window of zero
    length returns the value there. It reads only the rows
    :func:`window_rows` gives, so ``window_mean(t[rows], values[rows], ...)``
    with those rows is the same number.

    Parameters
    ----------
    t : ndarray (n,)
        Sample times, nondecreasing [s].
    values : ndarray (n, ...)
        Samples at ``t`` (any unit; the mean has the same).
    t_start, t_stop : float
        The window [s].

    Returns
    -------
    ndarray (...)
        The mean over the window, in the unit of ``values``.

    Raises
    ------
    ValueError
        The window lies outside the samples.
    """
    t = np.asarray(t, dtype=float)
    v = np.asarray(values, dtype=float)
    a = max(float(t_start), float(t[0]))
    b = min(float(t_stop), float(t[-1]))
    if b < a - 1e-9:
        raise ValueError(f"no samples in the window [{t_start:g}, {t_stop:g}] s")
    k_a = int(np.searchsorted(t, a, side="right"))  # first sample after a
    if b - a <= 1e-12:
        return _interp_rows(a, t, v, k_a)
    k_b = int(np.searchsorted(t, b, side="right"))  # first sample after b
    inner = int(np.searchsorted(t, b, side="left"))  # samples k_a .. inner - 1: a < t < b
    m = inner - k_a
    tw = np.empty(m + 2)
    tw[0] = a
    tw[1:-1] = t[k_a:inner]
    tw[-1] = b
    vw = np.empty((m + 2,) + v.shape[1:])
    vw[0] = _interp_rows(a, t, v, k_a)
    vw[1:-1] = v[k_a:inner]
    vw[-1] = _interp_rows(b, t, v, k_b)
    return np.trapezoid(vw, tw, axis=0) / (b - a)


def window_rows(t: np.ndarray, t_start: float, t_stop: float) -> slice:
    """The rows of ``t`` that :func:`window_mean` and :func:`numpy.interp` read for a window.

    From the last sample at or before ``t_start`` (or the first sample) to the
    first sample after ``t_stop`` (or the last sample; the two swapped if
    ``t_stop < t_start``), so that, for a
    quantity computed row by row, ``window_mean(t[rows], values[rows], t_start,
    t_stop)`` equals ``window_mean(t, values, t_start, t_stop)`` exactly (and
    ``np.interp(x, t[rows], f[rows])`` equals ``np.interp(x, t, f)`` for
    ``x = t_start = t_stop``) without the values of the other rows.

    Parameters
    ----------
    t : ndarray (n,)
        Sample times, nondecreasing [s].
    t_start, t_stop : float
        The window [s].

    Returns
    -------
    slice
        ``slice(lo, hi)`` with 0 <= lo < hi <= n (n >= 1).
    """
    t = np.asarray(t, dtype=float)
    first, last = min(t_start, t_stop), max(t_start, t_stop)
    lo = max(int(np.searchsorted(t, first, side="right")) - 1, 0)
    hi = min(int(np.searchsorted(t, last, side="right")) + 1, t.size)
    return slice(lo, hi)


def _interp_rows(tq: float, t: np.ndarray, v: np.ndarray, k: int) -> np.ndarray:
    """Linear interpolation of the rows of ``v`` (samples at ``t``) at time tq, ``k`` the
    first sample after tq (``np.searchsorted(t, tq, side="right")``)."""
    if k <= 0:
        return v[0].copy()
    if k >= t.size:
        return v[-1].copy()
    t0, t1 = t[k - 1], t[k]
    w = 0.0 if t1 <= t0 else (tq - t0) / (t1 - t0)
    return (1.0 - w) * v[k - 1] + w * v[k]


def pearson_r(x: Sequence[float], y: Sequence[float]) -> float:
    """Pearson correlation coefficient; NaN where either input has no spread."""
    xa = np.asarray(x, dtype=float)
    ya = np.asarray(y, dtype=float)
    ok = np.isfinite(xa) & np.isfinite(ya)
    xa, ya = xa[ok], ya[ok]
    if xa.size < 2:
        return math.nan
    dx = xa - xa.mean()
    dy = ya - ya.mean()
    denom = math.sqrt(float(dx @ dx) * float(dy @ dy))
    if denom == 0.0:
        return math.nan
    return float(dx @ dy) / denom


def _slope(x: np.ndarray, y: np.ndarray) -> float:
    ok = np.isfinite(x) & np.isfinite(y)
    x, y = x[ok], y[ok]
    if x.size < 2 or np.ptp(x) == 0.0:
        return math.nan
    dx = x - x.mean()
    return float(dx @ (y - y.mean())) / float(dx @ dx)


def correlation_summary(
    e_lr_deg: Sequence[float],
    e_diag_deg: Sequence[float],
    variation_pa_1: Sequence[float],
    variation_pa_2: Sequence[float],
) -> dict:
    """Correlation of the variation amount with the rod indicators, per bogie.

    Returns the ``correlation.json`` schema shared by ``lvsim sweep`` and
    ``lvsim analyze``::

        {"bogie_1": {"r_e_diag": .., "r_e_lr": .., "slope_pa_per_deg": .., "n_cases": ..},
         "bogie_2": {...}}

    where ``slope_pa_per_deg`` is the least-squares slope of the variation
    against e_diag [Pa/deg]. Cases with a non-finite value are left out.
    """
    e_lr = np.asarray(e_lr_deg, dtype=float)
    e_diag = np.asarray(e_diag_deg, dtype=float)
    out = {}
    for b, var in ((1, variation_pa_1), (2, variation_pa_2)):
        v = np.asarray(var, dtype=float)
        ok = np.isfinite(v) & np.isfinite(e_lr) & np.isfinite(e_diag)
        out[f"bogie_{b}"] = {
            "r_e_diag": _nan_to_none(pearson_r(e_diag[ok], v[ok])),
            "r_e_lr": _nan_to_none(pearson_r(e_lr[ok], v[ok])),
            "slope_pa_per_deg": _nan_to_none(_slope(e_diag[ok], v[ok])),
            "n_cases": int(ok.sum()),
        }
    return out


def _nan_to_none(x: float) -> float | None:
    return None if not math.isfinite(x) else float(x)
