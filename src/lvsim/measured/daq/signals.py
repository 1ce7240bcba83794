"""DAQ signals: the :class:`Channel` type, the optional reader packages
(:func:`require`) and the checks and conversions every format reader shares."""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from types import ModuleType
from typing import Any

import numpy as np

from lvsim.errors import RecordError
from lvsim.measured.channels import UNITS, _recognise

_PACKAGE = {"nptdms": "nptdms", "asammdf": "asammdf", "h5py": "h5py"}


def _error(message: str) -> Exception:
    return RecordError(message)


@dataclass
class Channel:
    """One signal of a DAQ file.

    Attributes
    ----------
    name : str
        Channel name as in the file.
    unit : str or None
        Unit from the file's metadata (e.g. ``"kPa"``), None if it has none.
    time_s : ndarray
        Time stamps [s], same length as ``values``.
    values : ndarray
        Samples in ``unit`` (numeric, or as stored when the file holds text).
    """

    name: str
    unit: str | None
    time_s: np.ndarray
    values: np.ndarray


def require(module: str, extra: str = "daq", what: str | None = None) -> ModuleType:
    """Import an optional package or raise a RecordError naming the extra.

    Parameters
    ----------
    module : str
        Module to import (``"nptdms"``, ``"asammdf"``, ``"h5py"``).
    extra : str
        lvsim extra that installs it.
    what : str, optional
        What needs it, e.g. ``".tdms files"``; default derived from the module.

    Returns
    -------
    module
        The imported module.

    Raises
    ------
    RecordError
        ``"reading .tdms files needs nptdms (pip install 'lvsim[daq]')"``.
    """
    try:
        return importlib.import_module(module)
    except ImportError:
        label = what or {
            "nptdms": ".tdms files",
            "asammdf": ".mf4 files",
            "h5py": "HDF5 and MATLAB v7.3 files",
        }.get(module, "these files")
        pkg = _PACKAGE.get(module, module)
        raise _error(f"reading {label} needs {pkg} (pip install 'lvsim[{extra}]')") from None


def _text(value: Any) -> str | None:
    """A unit or name attribute as str (bytes, numpy scalars, 1-element arrays)."""
    if value is None:
        return None
    if isinstance(value, np.ndarray):
        if value.dtype.kind in "US" or value.dtype == object:
            if value.size == 0:
                return None
            value = value.ravel()[0]
        elif value.dtype.kind in "ui" and value.size:  # MATLAB v7.3 char: uint16 codes
            return "".join(chr(int(c)) for c in value.ravel()).strip() or None
        else:
            return None
    if isinstance(value, bytes | np.bytes_):
        value = value.decode("utf-8", "replace")
    s = str(value).strip()
    return s or None


def _waveform_time(n: int, rate_hz: float | None, t0: float, source: str, name: str) -> np.ndarray:
    if rate_hz is None or not np.isfinite(rate_hz) or rate_hz <= 0:
        raise _error(f"{source}: channel '{name}': sampling rate {rate_hz!r} Hz is not positive")
    return t0 + np.arange(n) / rate_hz


def _time_factor(unit: str | None, source: str, name: str) -> float:
    if unit is None:
        return 1.0
    u = unit.strip().lower()
    if u not in UNITS["time"]:
        raise _error(
            f"{source}: time channel '{name}': unit {unit!r} is not a time unit; allowed: "
            f"{', '.join(UNITS['time'])}"
        )
    return UNITS["time"][u]


def _is_time_name(name: str) -> bool:
    hit = _recognise(name)
    return hit is not None and hit[0] == "time"


def _vector(value: Any, source: str, name: str) -> np.ndarray:
    arr = np.asarray(value)
    if arr.ndim > 1:
        if sum(d > 1 for d in arr.shape) > 1:
            raise _error(
                f"{source}: channel '{name}' is a {arr.shape} array; a channel is one vector"
            )
        arr = arr.ravel()
    return np.atleast_1d(arr)


def _check_pair(ch: Channel, source: str) -> Channel:
    """Lengths of time and values must match; a channel must have samples."""
    if ch.values.size == 0:
        raise _error(f"{source}: channel '{ch.name}' has no samples (truncated file?)")
    if ch.time_s.shape != ch.values.shape:
        raise _error(
            f"{source}: channel '{ch.name}' has {ch.values.size} values but {ch.time_s.size} "
            "time stamps; they must have the same length"
        )
    return ch


def _numeric(ch: Channel, source: str) -> np.ndarray:
    """The channel's samples as float64, or a RecordError naming the channel."""
    v = ch.values
    if v.dtype.kind in "biuf":
        return v.astype(float)
    if v.dtype == object:
        try:
            out = np.array([float(x) for x in v], dtype=float)
        except (TypeError, ValueError):
            pass
        else:
            return out
    first = v.ravel()[0] if v.size else None
    if isinstance(first, bytes | np.bytes_):
        first = first.decode("utf-8", "replace")
    kind = "text" if v.dtype.kind in "SUO" else f"{v.dtype} data"
    raise _error(
        f"{source}: channel '{ch.name}' holds {kind} (e.g. {str(first)!r}), not numbers; "
        "a channel must be numeric"
    )
