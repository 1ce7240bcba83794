"""The fitted parameters: names and aliases, start values, search bounds and
whether the residuals see them."""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence

import numpy as np

from lvsim.errors import FitError
from lvsim.measured.fit.options import ALIAS_OF, ALIASES
from lvsim.model.params import Vehicle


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
