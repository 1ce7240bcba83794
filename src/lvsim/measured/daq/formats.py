"""The DAQ file formats: :func:`sniff_format` from a file's first bytes and one
reader per format behind :func:`read_channels` (how each format carries a record:
the docstring of :mod:`lvsim.measured.daq`)."""

from __future__ import annotations

import gc
import logging
import sys
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np

from lvsim.errors import RecordError
from lvsim.measured.daq.signals import (
    Channel,
    _check_pair,
    _error,
    _is_time_name,
    _numeric,
    _text,
    _time_factor,
    _vector,
    _waveform_time,
    require,
)

FORMATS: tuple[str, ...] = ("csv", "tdms", "mf4", "mat", "h5")
"""Record formats lvsim writes and reads (``xlsx`` and other text are read too)."""

BINARY_FORMATS: tuple[str, ...] = ("tdms", "mf4", "mat", "h5")
"""Formats read through :func:`read_channels`."""

_HDF5_MAGIC = b"\x89HDF\r\n\x1a\n"
_FORMAT_LABEL = {"tdms": ".tdms", "mf4": ".mf4", "mat": ".mat", "h5": "HDF5"}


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
