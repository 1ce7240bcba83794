"""Records from data acquisition files: TDMS, ASAM MDF4, MATLAB .mat and HDF5.

The format of a file is found from its content (:func:`sniff_format`, magic
bytes), not from its suffix. :func:`read_channels` reads the signals of a file
as :class:`Channel` objects (name, unit from the file's own metadata, time
stamps [s] and samples); :func:`lvsim.measured.read_record` then maps them onto
the canonical channels with the same mapping file, aliases, unit handling and
checks as a CSV record.

How each format carries a record
--------------------------------
- **TDMS** (``nptdms``): group ``record`` (or the file's only group), one
  channel per signal, unit in the channel property ``unit_string``; time from
  the waveform properties ``wf_start_offset`` [s] and ``wf_increment`` [s], or
  from a time channel (a time alias such as ``time``) of the same length.
- **MDF4** (``asammdf``, also MDF 3): one signal per channel with its own
  time stamps [s] (the master channel) and unit.
- **MATLAB** (v5 by ``scipy.io.loadmat``, v7.3 by ``h5py``): top-level
  variables, each a struct with fields ``values``, ``unit`` and ``time`` [s]
  or ``rate`` [Hz] with optional ``t0`` [s] (default 0); or plain vectors
  with a vector ``time`` [s] and an optional struct ``units`` whose fields give
  the units. Character variables (e.g. ``truth``) are metadata and skipped.
- **HDF5** (``h5py``): datasets at the root or in group ``/record``, unit in
  the attribute ``unit`` (or ``units``, ``Unit``); time from a dataset
  ``time`` [s] of the same length, or the attributes ``rate`` [Hz] (or
  ``sampling_rate``) and ``t0`` [s] (or ``start_time``, default 0).

An explicit time channel is taken in seconds unless its metadata gives another
time unit (``ms``, ``us``, ``min``, ``h``).

Channels at different sampling rates: one time base
---------------------------------------------------
:func:`to_common_time_base` puts every channel onto the time stamps of the
slowest channel (the one with the largest median sampling interval
``T_b`` [s]):

- a channel sampled on exactly those stamps is taken as it is (no filtering);
- a faster channel is averaged over a box of width ``T_b`` centred on each base
  stamp (the exact mean of its piecewise-linear interpolant, from its
  cumulative trapezoid integral), then taken at the base stamps. This boxcar
  low-pass has the amplitude response ``|sin(pi f T_b) / (pi f T_b)|``: 0.996 at
  ``f = 0.05 / T_b``, 0.64 at the base Nyquist frequency ``0.5 / T_b`` and zero
  at the base rate ``1 / T_b``, so content above the base Nyquist frequency
  (which plain decimation would fold back at full amplitude) is attenuated
  instead of aliased. Near the ends the box is clipped to the channel's span;
- a channel as slow as the base but on other stamps is interpolated linearly.

The pressure and lever signals of a stationary test change over seconds, far
below any logger's rate, so the averaging leaves them unchanged to well under
1 % while sensor noise and vibration above the base Nyquist frequency are
suppressed. The reader notes which channels were resampled.

The readers need the optional packages of the ``daq`` extra
(``pip install 'lvsim[daq]'``); :func:`require` names the one that is missing.
"""

from __future__ import annotations

import gc
import importlib
import logging
import sys
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np

__all__ = [
    "FORMATS",
    "Channel",
    "read_channels",
    "require",
    "sniff_format",
    "to_common_time_base",
]

FORMATS: tuple[str, ...] = ("csv", "tdms", "mf4", "mat", "h5")
"""Record formats lvsim writes and reads (``xlsx`` and other text are read too)."""

BINARY_FORMATS: tuple[str, ...] = ("tdms", "mf4", "mat", "h5")
"""Formats read through :func:`read_channels`."""

_HDF5_MAGIC = b"\x89HDF\r\n\x1a\n"
_FORMAT_LABEL = {"tdms": ".tdms", "mf4": ".mf4", "mat": ".mat", "h5": "HDF5"}
_PACKAGE = {"nptdms": "nptdms", "asammdf": "asammdf", "h5py": "h5py"}


def _error(message: str) -> Exception:
    from lvsim.errors import RecordError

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


def sniff_format(path: str | Path) -> str:
    """Format of a record file from its first bytes.

    Parameters
    ----------
    path : str or Path
        The file.

    Returns
    -------
    str
        ``"tdms"``, ``"mf4"`` (MDF 3 or 4), ``"mat"`` (v5 or v7.3), ``"h5"``,
        ``"xlsx"`` (zip) or ``"text"`` (anything else, read as delimited text).

    Raises
    ------
    OSError
        The file cannot be opened.
    """
    with open(path, "rb") as fh:
        head = fh.read(2056)
    if head.startswith(b"TDSm"):
        return "tdms"
    if head.startswith(b"MDF     "):
        return "mf4"
    if head.startswith(b"MATLAB 5.0 MAT-file") or head.startswith(b"MATLAB 7.3 MAT-file"):
        return "mat"
    for off in (0, 512, 1024, 2048):
        if head[off : off + 8] == _HDF5_MAGIC:
            return "h5"
    if head.startswith(b"PK\x03\x04"):
        return "xlsx"
    return "text"


# --------------------------------------------------------------------------
# helpers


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
    from lvsim.measured.channels import UNITS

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
    from lvsim.measured.channels import _recognise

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


# --------------------------------------------------------------------------
# readers


class _LogCapture(logging.Handler):
    def __init__(self) -> None:
        super().__init__(logging.WARNING)
        self.messages: list[str] = []

    def emit(self, record: logging.LogRecord) -> None:
        self.messages.append(record.getMessage())


def _read_tdms(path: Path, source: str) -> list[Channel]:
    nptdms = require("nptdms")
    log = logging.getLogger("nptdms")
    cap = _LogCapture()
    log.addHandler(cap)
    # nptdms's own loggers print their warnings to stderr; lvsim reports them
    # in its one-line error instead, so their handlers are set aside meanwhile
    muted = {
        name: logger.handlers[:]
        for name, logger in logging.Logger.manager.loggerDict.items()
        if name.startswith("nptdms.") and isinstance(logger, logging.Logger)
    }
    for name in muted:
        logging.getLogger(name).handlers = []
    try:
        f = nptdms.TdmsFile.read(str(path))
        groups = f.groups()
    finally:
        log.removeHandler(cap)
        for name, handlers in muted.items():
            logging.getLogger(name).handlers = handlers
    bad = [m for m in cap.messages if "less data" in m or "not a multiple" in m or "size" in m]
    if not groups:
        raise _error(f"{source}: the TDMS file has no groups")
    names = [g.name for g in groups]
    group = f["record"] if "record" in names else groups[0] if len(groups) == 1 else None
    if group is None:
        raise _error(f"{source}: TDMS groups {names} and none is called 'record'")
    chans = list(group.channels())
    if bad:
        which = ", ".join(f"'{c.name}'" for c in chans) or "(none)"
        raise _error(
            f"{source}: the TDMS file is truncated or damaged ({bad[0]}); channel(s) {which} "
            "are incomplete"
        )
    time_ch = [c for c in chans if _is_time_name(c.name) and "wf_increment" not in c.properties]
    t_explicit = None
    if time_ch:
        tc = time_ch[0]
        unit = _text(tc.properties.get("unit_string"))
        t_ch = Channel(tc.name, unit, np.asarray(tc[:]), np.asarray(tc[:]))
        t_explicit = _numeric(t_ch, source) * _time_factor(unit, source, tc.name)
    out = []
    for c in chans:
        if time_ch and c is time_ch[0]:
            continue
        props = c.properties
        data = np.asarray(c[:])
        unit = _text(props.get("unit_string"))
        if "wf_increment" in props:
            inc = float(props["wf_increment"])
            t0 = float(props.get("wf_start_offset", 0.0))
            rate = 1.0 / inc if inc > 0 else None
            t = _waveform_time(data.size, rate, t0, source, c.name)
        elif t_explicit is not None:
            t = t_explicit
        else:
            raise _error(
                f"{source}: channel '{c.name}' has no time: give it the waveform properties "
                "wf_increment / wf_start_offset or add a time channel to the group"
            )
        out.append(_check_pair(Channel(c.name, unit, t, data), source))
    return out


def _read_mdf(path: Path, source: str) -> list[Channel]:
    asammdf = require("asammdf")
    mdf = None
    failure = None
    hook = sys.unraisablehook
    # asammdf's MDF.__del__ raises on a half-built object (truncated file): keep that
    # "Exception ignored" noise off the user's terminal, and report the open error.
    sys.unraisablehook = lambda _unraisable: None
    try:
        try:
            mdf = asammdf.MDF(str(path))
        except Exception as exc:  # noqa: BLE001 - many kinds on a damaged file
            failure = f"{type(exc).__name__}: {exc}"
        gc.collect()
    finally:
        sys.unraisablehook = hook
    if mdf is None:
        raise _error(f"{source}: cannot read the .mf4 file (truncated or damaged?): {failure}")
    out = []
    with mdf:
        for sig in mdf.iter_channels(skip_master=True):
            samples = np.asarray(sig.samples)
            if samples.dtype.names:  # structure / composed channels: not a signal
                continue
            unit = _text(sig.unit)
            t = np.asarray(sig.timestamps, dtype=float)
            out.append(_check_pair(Channel(str(sig.name), unit, t, samples), source))
    if not out:
        raise _error(f"{source}: the MDF file has no signals (truncated file?)")
    return out


def _channels_from_fields(
    items: Iterable[tuple[str, dict[str, Any]]],
    plain: dict[str, Any],
    units: dict[str, Any],
    source: str,
) -> list[Channel]:
    """Struct-form channels (fields values/unit/time|rate/t0) and plain vectors + time."""
    out = []
    for name, fields in items:
        if "values" not in fields:
            raise _error(f"{source}: struct '{name}' has no field 'values'")
        values = _vector(fields["values"], source, name)
        unit = _text(fields.get("unit"))
        if "time" in fields:
            t = _numeric(Channel(name, None, values, _vector(fields["time"], source, name)), source)
        elif "rate" in fields:
            rate = float(np.asarray(fields["rate"], dtype=float).ravel()[0])
            t0 = float(np.asarray(fields.get("t0", 0.0), dtype=float).ravel()[0])
            t = _waveform_time(values.size, rate, t0, source, name)
        else:
            raise _error(f"{source}: channel '{name}' has neither a 'time' nor a 'rate' field")
        out.append(_check_pair(Channel(name, unit, t, values), source))
    if plain:
        tkey = next((k for k in plain if _is_time_name(k)), None)
        if tkey is None:
            raise _error(
                f"{source}: vector(s) {', '.join(map(repr, plain))} without a 'time' vector"
            )
        tvec = _vector(plain.pop(tkey), source, tkey)
        t = _numeric(Channel(tkey, None, tvec, tvec), source)
        t = t * _time_factor(_text(units.get(tkey)), source, tkey)
        for name, val in plain.items():
            values = _vector(val, source, name)
            out.append(_check_pair(Channel(name, _text(units.get(name)), t, values), source))
    return out


def _read_mat5(path: Path, source: str) -> list[Channel]:
    import scipy.io

    d = scipy.io.loadmat(str(path), simplify_cells=True)
    items, plain = [], {}
    units: dict[str, Any] = {}
    for k, v in d.items():
        if k.startswith("__"):
            continue
        if k == "units" and isinstance(v, dict):
            units = v
        elif isinstance(v, dict):
            items.append((k, v))
        elif isinstance(v, str):
            continue  # metadata such as 'truth'
        else:
            plain[k] = v
    return _channels_from_fields(items, plain, units, source)


def _h5_value(ds: Any) -> Any:
    val = ds[()]
    if ds.attrs.get("MATLAB_class", b"") in (b"char", "char"):
        return _text(np.asarray(val))
    if isinstance(val, bytes):
        return val.decode("utf-8", "replace")
    return val


def _read_mat73(path: Path, source: str) -> list[Channel]:
    h5py = require("h5py", what="MATLAB v7.3 files")
    items, plain = [], {}
    units: dict[str, Any] = {}
    with h5py.File(str(path), "r") as f:
        for k in f:
            if k.startswith("#"):
                continue
            obj = f[k]
            if isinstance(obj, h5py.Group):
                fields = {n: _h5_value(obj[n]) for n in obj if isinstance(obj[n], h5py.Dataset)}
                if k == "units":
                    units = fields
                else:
                    items.append((k, fields))
            else:
                val = _h5_value(obj)
                if not isinstance(val, str):
                    plain[k] = val
    return _channels_from_fields(items, plain, units, source)


def _attr(attrs: Any, *names: str) -> Any:
    for n in names:
        if n in attrs:
            return attrs[n]
    return None


def _read_h5(path: Path, source: str) -> list[Channel]:
    h5py = require("h5py")
    out = []
    with h5py.File(str(path), "r") as f:
        group = f["record"] if "record" in f and isinstance(f["record"], h5py.Group) else f
        dsets = {k: group[k] for k in group if isinstance(group[k], h5py.Dataset)}
        tkey = next((k for k in dsets if _is_time_name(k)), None)
        t_explicit = None
        if tkey is not None:
            tv = _vector(dsets[tkey][()], source, tkey)
            unit = _text(_attr(dsets[tkey].attrs, "unit", "units", "Unit"))
            t_explicit = _numeric(Channel(tkey, unit, tv, tv), source)
            t_explicit = t_explicit * _time_factor(unit, source, tkey)
        for k, ds in dsets.items():
            if k == tkey:
                continue
            values = _vector(ds[()], source, k)
            unit = _text(_attr(ds.attrs, "unit", "units", "Unit"))
            rate = _attr(ds.attrs, "rate", "sampling_rate")
            if rate is not None:
                t0 = _attr(ds.attrs, "t0", "start_time")
                t0 = 0.0 if t0 is None else float(np.asarray(t0).ravel()[0])
                r = float(np.asarray(rate).ravel()[0])
                t = _waveform_time(values.size, r, t0, source, k)
            elif t_explicit is not None:
                t = t_explicit
            else:
                raise _error(
                    f"{source}: dataset '{k}' has no time: give it a 'rate' attribute [Hz] or "
                    "add a dataset 'time' [s]"
                )
            out.append(_check_pair(Channel(k, unit, t, values), source))
    if not out:
        raise _error(f"{source}: the HDF5 file has no channel datasets")
    return out


def read_channels(path: str | Path, fmt: str | None = None) -> list[Channel]:
    """Read the signals of a TDMS, MDF, MATLAB or HDF5 file.

    Parameters
    ----------
    path : str or Path
        The file.
    fmt : str, optional
        ``"tdms"``, ``"mf4"``, ``"mat"`` or ``"h5"``; default from the content
        (:func:`sniff_format`).

    Returns
    -------
    list of Channel
        One per signal, time stamps [s]; values as stored (numeric checks are
        made where a channel is used, see :func:`to_common_time_base`).

    Raises
    ------
    RecordError
        The optional package is missing, or the file is truncated or malformed;
        the message names the file and, where it can, the channel.
    """
    p = Path(path)
    source = str(p)
    fmt = fmt or sniff_format(p)
    readers = {"tdms": _read_tdms, "mf4": _read_mdf, "h5": _read_h5}
    if fmt not in (*readers, "mat"):
        raise _error(f"{source}: format {fmt!r} is not a DAQ format; one of {BINARY_FORMATS}")
    if fmt == "mat":
        with open(p, "rb") as fh:
            head = fh.read(20)
        reader = _read_mat73 if head.startswith(b"MATLAB 7.3") else _read_mat5
    else:
        reader = readers[fmt]
    from lvsim.errors import RecordError

    try:
        return reader(p, source)
    except RecordError:
        raise
    except MemoryError:
        raise _error(f"{source}: the {_FORMAT_LABEL[fmt]} file is damaged (absurd sizes)") from None
    except Exception as exc:  # noqa: BLE001 - the libraries raise many kinds on bad files
        raise _error(
            f"{source}: cannot read the {_FORMAT_LABEL[fmt]} file (truncated or damaged?): "
            f"{type(exc).__name__}: {exc}"
        ) from None


# --------------------------------------------------------------------------
# common time base


def _median_dt(t: np.ndarray) -> float:
    return float(np.median(np.diff(t))) if t.size > 1 else np.inf


def _box_mean(t: np.ndarray, v: np.ndarray, tb: np.ndarray, width: float) -> np.ndarray:
    """Mean of the piecewise-linear interpolant of (t, v) over [tb - w/2, tb + w/2]."""
    ok = np.isfinite(v)
    if not ok.all():  # missing samples: average the rest (the gaps were checked upstream)
        t, v = t[ok], v[ok]
    integral = np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(t))])

    def cum(x: np.ndarray) -> np.ndarray:
        return np.interp(x, t, integral)

    lo = np.clip(tb - 0.5 * width, t[0], t[-1])
    hi = np.clip(tb + 0.5 * width, t[0], t[-1])
    w = hi - lo
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = (cum(hi) - cum(lo)) / w
    return np.where(w > 0, mean, np.interp(tb, t, v))


def to_common_time_base(
    channels: Sequence[Channel],
    base_from: Iterable[str] | None = None,
    source: str = "record",
) -> tuple[np.ndarray, dict[str, np.ndarray], str]:
    """Bring channels of different sampling rates onto one time base.

    Method in the module docstring: the base is the stamps of the slowest
    channel; faster channels are boxcar-averaged over one base interval,
    slower or equally fast ones on other stamps are interpolated linearly,
    channels on the base stamps are taken as they are.

    Parameters
    ----------
    channels : sequence of Channel
        Numeric channels, time stamps [s].
    base_from : iterable of str, optional
        Names of the channels that may define the base (default: all).
    source : str
        File name for error messages.

    Returns
    -------
    t : ndarray
        Common time stamps [s].
    values : dict
        Channel name -> samples on ``t`` (in the channel's unit).
    note : str
        Which channels were resampled and how (empty if none).

    Raises
    ------
    RecordError
        A channel is not numeric, its time stamps are not finite, not increasing
        (where it must be resampled) or do not cover the base's span.
    """
    if not channels:
        raise _error(f"{source}: no channels")
    names = set(base_from) if base_from is not None else {c.name for c in channels}
    data = {}
    for ch in channels:
        _check_pair(ch, source)
        t = np.asarray(ch.time_s, dtype=float)
        if not np.isfinite(t).all():
            raise _error(f"{source}: channel '{ch.name}' has time stamps that are not finite")
        data[ch.name] = (t, _numeric(ch, source))
    candidates = [c for c in channels if c.name in names] or list(channels)
    base = max(candidates, key=lambda c: _median_dt(data[c.name][0]))
    tb = data[base.name][0]
    dtb = _median_dt(tb)
    out: dict[str, np.ndarray] = {}
    averaged, interpolated = [], []
    for ch in channels:
        t, v = data[ch.name]
        if t.shape == tb.shape and np.array_equal(t, tb):
            out[ch.name] = v
            continue
        steps = np.diff(t)
        if t.size < 2 or (steps <= 0).any():
            i = int(np.argmin(steps)) if t.size > 1 else 0
            raise _error(
                f"{source}: channel '{ch.name}': time stamps are not increasing (at sample "
                f"{i + 2}); a channel on its own time base must be, to be resampled"
            )
        if not np.isfinite(dtb) or tb.size < 2:
            raise _error(f"{source}: channel '{base.name}' has a single sample")
        tol = dtb
        if tb[0] < t[0] - tol or tb[-1] > t[-1] + tol:
            raise _error(
                f"{source}: channel '{ch.name}' covers t = {t[0]:.6g} .. {t[-1]:.6g} s only, "
                f"the record's time base ({base.name}) {tb[0]:.6g} .. {tb[-1]:.6g} s"
            )
        if _median_dt(t) < dtb * (1.0 - 1e-9):
            out[ch.name] = _box_mean(t, v, tb, dtb)
            averaged.append(ch.name)
        else:
            ok = np.isfinite(v)
            out[ch.name] = np.interp(tb, t[ok], v[ok]) if ok.any() else v[:0]
            interpolated.append(ch.name)
    parts = []
    if averaged or interpolated:
        parts.append(f"time base: stamps of {base.name} ({1.0 / dtb:.6g} Hz)")
    if averaged:
        parts.append(f"boxcar-averaged over {dtb:.6g} s: {', '.join(averaged)}")
    if interpolated:
        parts.append(f"interpolated linearly: {', '.join(interpolated)}")
    return tb, out, "; ".join(parts)
