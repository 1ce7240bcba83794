"""Measured stationary-test records: reading, phase detection and analysis.

A record is one lateral-force test on a real car (seed section 3): a load cell
on the winch wires, pressure transducers on the four air springs and
displacement sensors on the four LV levers, sampled against time. This module
reads such records onto the canonical channel names, finds the test phases
from the force channel and computes the same quantities as the model
(MODEL.md section 7): dP per bogie before loading and after unloading, the
variation amount, the peak lateral force, the lever angles at rest, the rod
offsets they reveal and e_LR / e_diag (seed Eq. 5, 6); over many records the
correlations (seed Fig. 7, 8).

Canonical channels (SI inside, lever channels in mm or deg)
-----------------------------------------------------------
``time_s`` [s], ``lateral_force_n`` [N], ``p1_pa`` .. ``p4_pa`` (gauge) [Pa],
``lever1_mm`` .. ``lever4_mm`` (lever-tip displacement) [mm] or
``lever1_deg`` .. ``lever4_deg`` [deg]. Positions 1..4 as in MODEL.md 1
(1 bogie 1 left, 2 bogie 1 right, 3 bogie 2 left, 4 bogie 2 right). Sign: a
positive lever reading is the lever turned as if its corner were higher
(MODEL.md 4); a sensor mounted the other way round needs ``scale = -1`` in a
mapping file.

Rod offsets from the levers (MODEL.md 4): the lever angle is
lambda_i = (H_i - H_ref - e_i) / L_lever, so at rest, with the corners at
their reference height, a lever reads lambda_i = -e_i / L_lever: a longer rod
(e_i > 0, which holds its corner higher) reads as a low corner. The analysis
therefore takes the rod offsets as e_i = -L_lever * lambda_rest_i (as lever-tip
displacement: e_i = minus the tip reading at rest), and e_LR, e_diag from
those rod offsets, theta_i = e_i / L_lever; so a record of a car with rods 1
and 4 longer has e_diag > 0, as the model's rod indicators do.

Column names and units
----------------------
A column is recognised by its header, ``name [unit]`` or ``name (unit)`` or
``name_unit`` (``p1 [kPa]``, ``force (kN)``, ``time_ms``, ``p1_pa``), where the
name is one of the default aliases (:data:`VARIABLE_MAP`; case, spaces, ``-``
and ``.`` do not matter) and the unit one of :data:`UNITS` for that channel's
quantity. A line of units right under the header (``s, kN, kPa, ...``, as many
loggers write it; a line whose filled cells are all non-numeric) supplies the
units of the columns that have none in the header. A column without a unit is
rejected: a number without its unit is not a measurement. Columns that match no
alias are ignored (listed in the record's notes). A mapping file (below) names
columns and units explicitly.

Mapping file (TOML)
-------------------
::

    [columns]                      # source column -> canonical channel
    "Zeit"   = { name = "time", unit = "ms" }
    "Kraft"  = { name = "lateral_force", unit = "kN", offset = 0.12 }
    "LF1"    = { name = "p1", unit = "bar", absolute = true }
    "Weg 1"  = { name = "lever1", unit = "mm", scale = -1 }

    [record]                       # optional: how to read the file
    delimiter = ";"                # default: detected from the header line
    decimal = ","                  # default "."
    encoding = "latin-1"           # default utf-8 (BOM allowed), utf-16 (BOM), else latin-1
    sheet = "Messung"              # .xlsx sheet name or 0-based index; default 0
    skip_rows = 2                  # lines above the header; default 0
    aliases = true                 # also match unmapped columns by alias
    max_gap_samples = 3            # see ReadOptions
    max_missing_fraction = 0.01
    duplicate_tolerance = 0.05
    max_back_step_fraction = 0.1

    [phases]                       # optional: see PhaseOptions
    rest_fraction = 0.05

A ``[columns]`` key matches a header exactly or its name without the unit
bracket (``"Kraft"`` matches ``Kraft [kN]``); its value is a table or just the
channel name (``"Weg 3" = "lever3_mm"``). ``name`` is a canonical base name
(``time``, ``lateral_force``, ``p1``..``p4``, ``lever1``..``lever4``) or a full
canonical name (``p1_pa``; its suffix is then the default unit). ``unit``
overrides a unit in the header; without it the header's unit is used.
``offset`` (in the source unit) is subtracted and ``scale`` multiplies before
the unit conversion: ``value = (raw - offset) * scale * unit_factor``.
``absolute = true`` (pressures only) subtracts the standard atmosphere
101 325 Pa; the day's atmospheric pressure is not known, and a common error of
the four springs cancels in dP and in the variation. A key naming a column the
file does not have, an unknown key or an unknown channel name is an error.

What is assumed about the data
------------------------------
- Irregular sampling is fine: every mean is a trapezoid time average on the
  actual time stamps (``analysis.window_mean``).
- Missing samples (empty cells, ``NaN``, ``inf``) are interpolated linearly
  in time if every gap is short (``max_gap_samples``, default 3 consecutive
  samples; at the ends the nearest value is repeated) and the channel misses at
  most ``max_missing_fraction`` (1 %) of its samples; otherwise the record is
  rejected, naming the channel, the count and the longest gap. A row without
  a time stamp is rejected (a sample cannot be placed without its time); rows
  that are entirely empty are dropped.
- Time order: rows a little out of order are sorted. A step back in time by
  more than ``max_back_step_fraction`` (10 %) of the record's time span is a
  clock reset or two joined records and is rejected. Rows with the same time
  stamp are averaged if every channel agrees within ``duplicate_tolerance``
  (5 %) of that channel's range over the record; otherwise they conflict and
  the record is rejected, naming the time, channel and values.
- Zero offsets: a pressure sensor's zero offset cannot be known from the
  record; it enters dP before/after but cancels in the variation (after -
  before). Lever channels are taken as given: their zero is taken to be the
  nominal lever position (the centre of the dead zone), so a lever sensor's
  zero error goes straight into the rod offsets, e_LR and e_diag; correct it
  with a mapping ``offset``. The force channel is re-zeroed on the rest before loading (its
  mean there is subtracted and reported as ``force_offset_n``); this needs the
  record to start at rest, i.e. the raw force there below ``rest_fraction`` of
  the peak, otherwise the record is rejected (give an ``offset`` then).
- Plausibility: converted values outside :data:`PLAUSIBLE_RANGES` (e.g. a gauge
  pressure below vacuum or above 2 MPa) are rejected as a probable unit error.

Phase detection
---------------
See :func:`detect_phases`.
"""

from __future__ import annotations

import csv
import io
import json
import math
import re
import tomllib
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from lvsim.analysis import (
    correlation_summary,
    pressure_differences,
    rod_angles_deg,
    rod_indicators,
    rods_from_lever_rest,
    window_mean,
)
from lvsim.errors import RecordError
from lvsim.measured import daq

__all__ = [
    "CANONICAL_CHANNELS",
    "PLAUSIBLE_RANGES",
    "TABLE_COLUMNS",
    "UNITS",
    "VARIABLE_MAP",
    "ColumnMapping",
    "ColumnSpec",
    "Phases",
    "PhaseOptions",
    "ReadOptions",
    "Record",
    "RecordAnalysis",
    "RecordError",
    "analyze_record",
    "analyze_records",
    "correlation_from_table",
    "detect_phases",
    "read_mapping",
    "read_record",
    "plot_record",
    "write_analysis",
    "write_analysis_files",
]

P_ATM_STANDARD = 101_325.0
"""Standard atmosphere subtracted from pressures marked ``absolute`` [Pa]."""


# --------------------------------------------------------------------------
# channels, units, aliases

# base name -> quantity kind
_BASE_KIND: dict[str, str] = {
    "time": "time",
    "lateral_force": "force",
    **{f"p{k}": "pressure" for k in range(1, 5)},
    **{f"lever{k}": "lever" for k in range(1, 5)},
}

CANONICAL_CHANNELS: tuple[str, ...] = (
    "time_s",
    "lateral_force_n",
    "p1_pa",
    "p2_pa",
    "p3_pa",
    "p4_pa",
    "lever1_mm",
    "lever2_mm",
    "lever3_mm",
    "lever4_mm",
)
"""Required channels; each ``leverK_mm`` may be given as ``leverK_deg`` instead."""

# kind -> {unit (lower case): (factor to canonical, display name)}
_TIME = {"s": 1.0, "sec": 1.0, "ms": 1e-3, "msec": 1e-3, "us": 1e-6, "min": 60.0, "h": 3600.0}
_FORCE = {"n": 1.0, "kn": 1e3, "dan": 10.0, "kgf": 9.80665}
_PRESSURE = {
    "pa": 1.0,
    "hpa": 1e2,
    "kpa": 1e3,
    "mpa": 1e6,
    "mbar": 1e2,
    "bar": 1e5,
    "psi": 6894.757293168,
    "kgf/cm2": 98066.5,
    "kgf/cm^2": 98066.5,
    "kgf/cm²": 98066.5,
}
_LENGTH_MM = {"mm": 1.0, "m": 1e3, "cm": 10.0, "um": 1e-3, "µm": 1e-3}
_ANGLE_DEG = {
    "deg": 1.0,
    "°": 1.0,
    "degree": 1.0,
    "degrees": 1.0,
    "rad": 180.0 / math.pi,
    "mrad": 0.18 / math.pi,
}
_DISPLAY = {
    "s": "s",
    "sec": "sec",
    "ms": "ms",
    "msec": "msec",
    "us": "us",
    "min": "min",
    "h": "h",
    "n": "N",
    "kn": "kN",
    "dan": "daN",
    "kgf": "kgf",
    "pa": "Pa",
    "hpa": "hPa",
    "kpa": "kPa",
    "mpa": "MPa",
    "mbar": "mbar",
    "bar": "bar",
    "psi": "psi",
    "kgf/cm2": "kgf/cm2",
    "kgf/cm^2": "kgf/cm^2",
    "kgf/cm²": "kgf/cm²",
    "mm": "mm",
    "m": "m",
    "cm": "cm",
    "um": "um",
    "µm": "µm",
    "deg": "deg",
    "°": "°",
    "degree": "degree",
    "degrees": "degrees",
    "rad": "rad",
    "mrad": "mrad",
}

UNITS: dict[str, dict[str, float]] = {
    "time": _TIME,
    "force": _FORCE,
    "pressure": _PRESSURE,
    "lever_length": _LENGTH_MM,
    "lever_angle": _ANGLE_DEG,
}
"""Accepted units per quantity (lower-case keys) and their factors to the
canonical unit: s, N, Pa, mm (lever displacement), deg (lever angle)."""

_KIND_LABEL = {
    "time": "time",
    "force": "force",
    "pressure": "pressure",
    "lever": "lever displacement or angle",
}


def _unit_table(kind: str) -> dict[str, float]:
    if kind == "lever":
        return {**_LENGTH_MM, **_ANGLE_DEG}
    return UNITS[kind]


def _allowed_units(kind: str) -> str:
    return ", ".join(dict.fromkeys(_DISPLAY[u] for u in _unit_table(kind)))


def _build_variable_map() -> dict[str, str]:
    m: dict[str, str] = {}
    for a in ("time", "t", "zeit", "elapsed", "elapsed_time", "time_stamp", "timestamp"):
        m[a] = "time"
    for a in (
        "lateral_force",
        "force",
        "f",
        "f_lat",
        "flat",
        "fy",
        "f_y",
        "load",
        "lateral_load",
        "load_cell",
        "loadcell",
        "kraft",
        "querkraft",
    ):
        m[a] = "lateral_force"
    for k in range(1, 5):
        for a in (
            "p{k}",
            "p_{k}",
            "pressure{k}",
            "pressure_{k}",
            "as{k}",
            "as_{k}",
            "air_spring{k}",
            "air_spring_{k}",
            "bellows{k}",
            "bellows_{k}",
            "druck{k}",
            "druck_{k}",
        ):
            m[a.format(k=k)] = f"p{k}"
        for a in (
            "lever{k}",
            "lever_{k}",
            "lv{k}",
            "lv_{k}",
            "lv_lever{k}",
            "lv_lever_{k}",
            "lever_disp{k}",
            "lever_angle{k}",
            "lever_angle_{k}",
            "theta{k}",
            "theta_{k}",
        ):
            m[a.format(k=k)] = f"lever{k}"
    return m


VARIABLE_MAP: dict[str, str] = _build_variable_map()
"""Default aliases: normalised column name -> canonical base name.

Names are normalised by lower-casing and turning spaces, ``-`` and ``.`` into
``_`` (``"Air spring 1"`` -> ``air_spring_1``)."""

PLAUSIBLE_RANGES: dict[str, tuple[float, float]] = {
    "time": (-1e7, 1e7),  # [s]
    "force": (-1e6, 1e6),  # [N]: a car body is pulled by kN, never by MN
    "pressure": (-P_ATM_STANDARD, 2.0e6),  # [Pa] gauge: vacuum to 2 MPa (main tank ~0.8 MPa)
    "lever_length": (-200.0, 200.0),  # [mm] at the lever tip
    "lever_angle": (-60.0, 60.0),  # [deg]
}
"""Converted values outside these bounds are rejected as a probable unit error."""

_CANONICAL_UNIT = {
    "s": ("time", "s"),
    "n": ("force", "n"),
    "pa": ("pressure", "pa"),
    "mm": ("lever", "mm"),
    "deg": ("lever", "deg"),
}


def _normalise(name: str) -> str:
    s = re.sub(r"[\s.\-]+", "_", name.strip().lower())
    return re.sub(r"_+", "_", s).strip("_")


_UNIT_RE = re.compile(r"^(?P<name>.*?)\s*[\[(]\s*(?P<unit>[^\])]*?)\s*[\])]\s*$")


def _split_header(header: str) -> tuple[str, str | None]:
    """``'p1 [kPa]'`` -> (``'p1'``, ``'kPa'``); no bracket -> (header, None)."""
    m = _UNIT_RE.match(header)
    if m and m.group("name"):
        return m.group("name").strip(), m.group("unit")
    return header.strip(), None


def _canonical_from_base(base_name: str) -> tuple[str, str | None] | None:
    """Base name or full canonical name -> (base, default unit or None)."""
    n = base_name.strip().lower()
    if n in _BASE_KIND:
        return n, None
    for suffix, (kind, unit) in _CANONICAL_UNIT.items():
        if n.endswith("_" + suffix) and _BASE_KIND.get(n[: -len(suffix) - 1]) == kind:
            return n[: -len(suffix) - 1], unit
    return None


def _recognise(header: str) -> tuple[str, str | None] | None:
    """Header -> (canonical base, unit or None) by the default aliases, or None."""
    name, unit = _split_header(header)
    norm = _normalise(name)
    canon = _canonical_from_base(norm)
    if canon is not None:
        return canon[0], unit if unit is not None else canon[1]
    if norm in VARIABLE_MAP:
        return VARIABLE_MAP[norm], unit
    if unit is None and "_" in norm:
        stem, suffix = norm.rsplit("_", 1)
        base = VARIABLE_MAP.get(stem)
        if base is not None and suffix in _unit_table(_BASE_KIND[base]):
            return base, suffix
    return None


# --------------------------------------------------------------------------
# options and mapping


@dataclass(frozen=True)
class ReadOptions:
    """Tolerances of the record reader.

    Parameters
    ----------
    max_gap_samples : int, default 3
        Longest run of consecutive missing samples of a channel that is
        interpolated [samples].
    max_missing_fraction : float, default 0.01
        Largest share of missing samples of a channel [-].
    duplicate_tolerance : float, default 0.05
        Rows with the same time stamp are averaged when each channel's values
        agree within this share of the channel's range over the record [-].
    max_back_step_fraction : float, default 0.1
        Largest step back in time (rows out of order) as a share of the
        record's time span [-].
    """

    max_gap_samples: int = 3
    max_missing_fraction: float = 0.01
    duplicate_tolerance: float = 0.05
    max_back_step_fraction: float = 0.1

    def __post_init__(self) -> None:
        if not (isinstance(self.max_gap_samples, int) and self.max_gap_samples >= 0):
            raise ValueError(f"max_gap_samples must be an int >= 0, got {self.max_gap_samples!r}")
        for name in ("max_missing_fraction", "duplicate_tolerance", "max_back_step_fraction"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and 0.0 <= v <= 1.0):
                raise ValueError(f"{name} must be a number in [0, 1], got {v!r}")


@dataclass(frozen=True)
class PhaseOptions:
    """Settings of the phase detection (:func:`detect_phases`).

    Parameters
    ----------
    rest_fraction : float, default 0.05
        The force is at rest while its magnitude is below this share of the
        peak magnitude [-].
    ramp_fraction : float, default 0.25
        Second level on the ramps; the ramp through ``rest_fraction`` and
        ``ramp_fraction`` is extrapolated to zero force to date the start of
        loading and the end of unloading [-].
    hold_fraction : float, default 0.9
        The hold at peak is where the force magnitude is at least this share
        of the peak [-].
    smooth_s : float, default 0.5
        Width of the centred moving average applied to the force before the
        detection and the peak [s]; 0 uses the raw samples.
    min_peak_n : float, default 500.0
        Smallest peak force magnitude of a loading [N].
    min_rest_s : float, default 1.0
        Shortest rest before loading; a return to rest between two loadings
        lasting this long makes the record hold two cycles (rejected) [s].
    rezero_force : bool, default True
        Subtract the mean force over the rest before loading.
    """

    rest_fraction: float = 0.05
    ramp_fraction: float = 0.25
    hold_fraction: float = 0.9
    smooth_s: float = 0.5
    min_peak_n: float = 500.0
    min_rest_s: float = 1.0
    rezero_force: bool = True

    def __post_init__(self) -> None:
        if not 0.0 < self.rest_fraction < self.ramp_fraction < self.hold_fraction <= 1.0:
            raise ValueError(
                "phase levels must satisfy 0 < rest_fraction < ramp_fraction < hold_fraction"
                f" <= 1, got {self.rest_fraction}, {self.ramp_fraction}, {self.hold_fraction}"
            )
        for name in ("smooth_s", "min_peak_n", "min_rest_s"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and v >= 0.0):
                raise ValueError(f"{name} must be a finite number >= 0, got {v!r}")
        if not isinstance(self.rezero_force, bool):
            raise ValueError(f"rezero_force must be true or false, got {self.rezero_force!r}")


@dataclass(frozen=True)
class ColumnSpec:
    """How one source column maps onto a canonical channel.

    Parameters
    ----------
    name : str
        Canonical base name (``time``, ``lateral_force``, ``p1``.., ``lever1``..).
    unit : str or None
        Source unit; None takes the unit from the header.
    offset : float, default 0
        Subtracted from the raw value [source unit].
    scale : float, default 1
        Multiplies the raw value after the offset [-].
    absolute : bool, default False
        Pressure given as absolute; the standard atmosphere is subtracted.
    """

    name: str
    unit: str | None = None
    offset: float = 0.0
    scale: float = 1.0
    absolute: bool = False


_READER_KEYS = {"delimiter", "decimal", "encoding", "sheet", "skip_rows", "aliases"}


@dataclass(frozen=True)
class ColumnMapping:
    """A parsed mapping file (see the module docstring for the TOML format)."""

    columns: Mapping[str, ColumnSpec] = field(default_factory=dict)
    delimiter: str | None = None
    decimal: str = "."
    encoding: str | None = None
    sheet: str | int = 0
    skip_rows: int = 0
    aliases: bool = True
    read: ReadOptions = field(default_factory=ReadOptions)
    phases: PhaseOptions = field(default_factory=PhaseOptions)
    source: str = "<mapping>"

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], source: str = "<mapping>") -> ColumnMapping:
        """Build from the TOML structure; unknown keys and bad values raise RecordError."""

        def bad(msg: str) -> RecordError:
            return RecordError(f"{source}: {msg}")

        unknown = set(data) - {"columns", "record", "phases"}
        if unknown:
            raise bad(f"unknown table(s) {sorted(unknown)}; allowed: columns, record, phases")
        cols: dict[str, ColumnSpec] = {}
        raw_cols = data.get("columns", {})
        if not isinstance(raw_cols, Mapping):
            raise bad("[columns] must be a table of source column = { name = ..., unit = ... }")
        spec_keys = {f.name for f in fields(ColumnSpec)}
        for src, entry in raw_cols.items():
            if isinstance(entry, str):
                entry = {"name": entry}
            if not isinstance(entry, Mapping):
                raise bad(
                    f"[columns] '{src}': expected a table like {{ name = \"p1\", "
                    f'unit = "kPa" }}, got {entry!r}'
                )
            extra = set(entry) - spec_keys
            if extra:
                raise bad(
                    f"[columns] '{src}': unknown key(s) {sorted(extra)}; "
                    f"allowed: {', '.join(sorted(spec_keys))}"
                )
            if "name" not in entry:
                raise bad(f"[columns] '{src}': missing 'name' (a canonical channel)")
            canon = _canonical_from_base(str(entry["name"]))
            if canon is None:
                raise bad(
                    f"[columns] '{src}': unknown channel name {entry['name']!r}; "
                    f"allowed: {', '.join(_BASE_KIND)} or a full canonical name such "
                    "as p1_pa, lever1_mm, lever1_deg"
                )
            base, default_unit = canon
            kind = _BASE_KIND[base]
            unit = entry.get("unit", default_unit)
            if unit is not None:
                if not isinstance(unit, str) or unit.strip().lower() not in _unit_table(kind):
                    raise bad(
                        f"[columns] '{src}': unit {unit!r} is not a {_KIND_LABEL[kind]} "
                        f"unit; allowed: {_allowed_units(kind)}"
                    )
                u = unit.strip().lower()
                if (default_unit == "mm" and u in _ANGLE_DEG) or (
                    default_unit == "deg" and u in _LENGTH_MM
                ):
                    raise bad(
                        f"[columns] '{src}': unit {unit!r} contradicts the channel "
                        f"name {entry['name']!r}"
                    )
            for key in ("offset", "scale"):
                v = entry.get(key, 0.0 if key == "offset" else 1.0)
                if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                    raise bad(f"[columns] '{src}': {key} must be a finite number, got {v!r}")
            if entry.get("scale", 1.0) == 0:
                raise bad(f"[columns] '{src}': scale must not be 0")
            absolute = entry.get("absolute", False)
            if not isinstance(absolute, bool):
                raise bad(f"[columns] '{src}': absolute must be true or false, got {absolute!r}")
            if absolute and kind != "pressure":
                raise bad(f"[columns] '{src}': absolute applies to pressures only, not {base}")
            cols[str(src)] = ColumnSpec(
                name=base,
                unit=None if unit is None else unit.strip(),
                offset=float(entry.get("offset", 0.0)),
                scale=float(entry.get("scale", 1.0)),
                absolute=absolute,
            )
        targets: dict[str, str] = {}
        for src, spec in cols.items():
            if spec.name in targets:
                raise bad(f"[columns] '{targets[spec.name]}' and '{src}' both map to {spec.name}")
            targets[spec.name] = src

        for table in ("record", "phases"):
            if not isinstance(data.get(table, {}), Mapping):
                raise bad(f"[{table}] must be a table of settings, got {data[table]!r}")
        rec = dict(data.get("record", {}))
        read_keys = {f.name for f in fields(ReadOptions)}
        extra = set(rec) - _READER_KEYS - read_keys
        if extra:
            raise bad(
                f"[record]: unknown key(s) {sorted(extra)}; allowed: "
                f"{', '.join(sorted(_READER_KEYS | read_keys))}"
            )
        kw: dict[str, Any] = {}
        for key in ("delimiter", "decimal", "encoding"):
            if key in rec:
                if not isinstance(rec[key], str) or not rec[key]:
                    raise bad(f"[record]: {key} must be a non-empty string, got {rec[key]!r}")
                kw[key] = rec[key]
        if "sheet" in rec:
            if not isinstance(rec["sheet"], str | int) or isinstance(rec["sheet"], bool):
                raise bad(f"[record]: sheet must be a name or an index, got {rec['sheet']!r}")
            kw["sheet"] = rec["sheet"]
        if "skip_rows" in rec:
            if not isinstance(rec["skip_rows"], int) or rec["skip_rows"] < 0:
                raise bad(f"[record]: skip_rows must be an int >= 0, got {rec['skip_rows']!r}")
            kw["skip_rows"] = rec["skip_rows"]
        if "aliases" in rec:
            if not isinstance(rec["aliases"], bool):
                raise bad(f"[record]: aliases must be true or false, got {rec['aliases']!r}")
            kw["aliases"] = rec["aliases"]
        try:
            read = ReadOptions(**{k: rec[k] for k in read_keys if k in rec})
            ph = dict(data.get("phases", {}))
            ph_keys = {f.name for f in fields(PhaseOptions)}
            if set(ph) - ph_keys:
                raise ValueError(
                    f"[phases]: unknown key(s) {sorted(set(ph) - ph_keys)}; "
                    f"allowed: {', '.join(sorted(ph_keys))}"
                )
            phases = PhaseOptions(**ph)
        except (TypeError, ValueError) as exc:
            raise bad(str(exc)) from None
        return cls(columns=cols, read=read, phases=phases, source=source, **kw)


def read_mapping(path: str | Path) -> ColumnMapping:
    """Read a TOML mapping file (format in the module docstring).

    Raises
    ------
    RecordError
        If the file cannot be read or parsed, or holds an unknown key, channel
        or unit.
    """
    p = Path(path)
    try:
        data = tomllib.loads(p.read_text(encoding="utf-8"))
    except UnicodeDecodeError:
        raise RecordError(f"mapping file {p} is not UTF-8 text") from None
    except OSError as exc:
        raise RecordError(f"{p}: cannot read the mapping file: {exc.strerror or exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise RecordError(f"{p}: not valid TOML: {exc}") from None
    return ColumnMapping.from_dict(data, source=str(p))


def _as_mapping(mapping: ColumnMapping | str | Path | Mapping | None) -> ColumnMapping:
    if mapping is None:
        return ColumnMapping()
    if isinstance(mapping, ColumnMapping):
        return mapping
    if isinstance(mapping, str | Path):
        return read_mapping(mapping)
    return ColumnMapping.from_dict(mapping)


# --------------------------------------------------------------------------
# reading


@dataclass
class Record:
    """A measured record on canonical channels, sorted by time, gaps filled.

    Attributes
    ----------
    name : str
        Record name (the file stem).
    source : str
        Where it came from (the path).
    data : DataFrame
        Canonical columns: ``time_s`` [s], ``lateral_force_n`` [N],
        ``p1_pa``..``p4_pa`` [Pa gauge] and per lever ``leverK_mm`` [mm] or
        ``leverK_deg`` [deg].
    columns : dict
        Canonical column -> source column.
    notes : list of str
        What the reader did (sorted, merged, interpolated, ignored columns).
    """

    name: str
    source: str
    data: pd.DataFrame
    columns: dict[str, str]
    notes: list[str] = field(default_factory=list)

    @property
    def time_s(self) -> np.ndarray:
        """Time [s]."""
        return self.data["time_s"].to_numpy(float)

    @property
    def force_n(self) -> np.ndarray:
        """Lateral force as read (before re-zeroing) [N]."""
        return self.data["lateral_force_n"].to_numpy(float)

    @property
    def pressures_pa(self) -> np.ndarray:
        """Gauge pressures p_1..p_4, shape (n, 4) [Pa]."""
        return self.data[[f"p{k}_pa" for k in range(1, 5)]].to_numpy(float)

    def lever_channel(self, k: int) -> str:
        """Canonical column of lever ``k`` (1..4): ``leverK_mm`` or ``leverK_deg``."""
        mm = f"lever{k}_mm"
        return mm if mm in self.data else f"lever{k}_deg"

    def lever_angles_deg(self, lever_length: float) -> np.ndarray:
        """Lever angles, shape (n, 4) [deg]; mm channels are divided by the lever length.

        Parameters
        ----------
        lever_length : float
            LV lever length [m].
        """
        out = np.empty((len(self.data), 4))
        for k in range(1, 5):
            col = self.lever_channel(k)
            v = self.data[col].to_numpy(float)
            out[:, k - 1] = np.degrees(v * 1e-3 / lever_length) if col.endswith("_mm") else v
        return out


_NA_STRINGS = {"", "nan", "na", "n/a", "null", "none", "-", "--", "#n/a", "inf", "-inf", "+inf"}


def _decode(path: Path, encoding: str | None) -> str:
    raw = path.read_bytes()
    if encoding:
        try:
            return raw.decode(encoding)
        except (UnicodeDecodeError, LookupError) as exc:
            raise RecordError(f"{path}: cannot decode as {encoding}: {exc}") from None
    if raw[:2] in (b"\xff\xfe", b"\xfe\xff"):  # UTF-16 with its byte order mark
        try:
            return raw.decode("utf-16")
        except UnicodeDecodeError:
            raise RecordError(
                f"{path}: starts with a UTF-16 byte order mark but is not UTF-16 text; save it "
                "as UTF-8 or give [record] encoding in a mapping file"
            ) from None
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        return raw.decode("latin-1")


def _detect_delimiter(header_line: str) -> str:
    counts = {d: header_line.count(d) for d in (",", ";", "\t", "|")}
    best = max(counts, key=counts.get)
    return best if counts[best] > 0 else r"\s+"


def _read_table(path: Path, m: ColumnMapping) -> tuple[pd.DataFrame, list[int]]:
    """Raw table as strings/objects and the file line (row) number of each row."""
    suffix = path.suffix.lower()
    if suffix in (".xlsx", ".xlsm"):
        try:
            import openpyxl  # noqa: F401
        except ImportError:
            raise RecordError(
                f"{path}: reading .xlsx needs openpyxl (pip install 'lvsim[xlsx]'); "
                "or save the sheet as CSV"
            ) from None
        try:
            df = pd.read_excel(
                path, sheet_name=m.sheet, header=m.skip_rows, dtype=object, engine="openpyxl"
            )
        except (ValueError, KeyError, OSError) as exc:
            raise RecordError(f"{path}: cannot read sheet {m.sheet!r}: {exc}") from None
        df = df.dropna(how="all")
        rows = [int(i) + m.skip_rows + 2 for i in df.index]
        return df.reset_index(drop=True), rows
    if suffix == ".xls":
        raise RecordError(f"{path}: old Excel .xls files are not read; save as .xlsx or CSV")
    text = _decode(path, m.encoding)
    lines = text.splitlines()
    kept: list[str] = []
    numbers: list[int] = []
    for i, line in enumerate(lines[m.skip_rows :], start=m.skip_rows + 1):
        s = line.strip()
        if not s or s.startswith("#"):
            continue
        kept.append(line)
        numbers.append(i)
    if len(kept) < 2:
        raise RecordError(f"{path}: no data rows (need a header line and samples)")
    sep = m.delimiter or _detect_delimiter(kept[0])
    try:
        df = pd.read_csv(
            io.StringIO("\n".join(kept)),
            sep=sep,
            dtype=str,
            keep_default_na=False,
            skipinitialspace=True,
            quoting=csv.QUOTE_MINIMAL,
            engine="c" if len(sep) == 1 else "python",
        )
    except (pd.errors.ParserError, pd.errors.EmptyDataError) as exc:
        raise RecordError(f"{path}: not a readable table (delimiter {sep!r}): {exc}") from None
    return df, numbers[1 : 1 + len(df)]


def _to_float(
    series: pd.Series, decimal: str, source: str, column: str, rows: list[int]
) -> np.ndarray:
    s = series.astype(str).str.strip()  # xlsx numbers: repr round-trips exactly
    if decimal != ".":
        s = s.str.replace(decimal, ".", regex=False)
    is_na = s.str.lower().isin(_NA_STRINGS)
    num = pd.to_numeric(s.where(~is_na, "nan"), errors="coerce").astype(float)
    bad = num.isna() & ~is_na
    if bad.any():
        i = int(np.flatnonzero(bad.to_numpy())[0])
        raise RecordError(
            f"{source}: column '{column}', line {rows[i]}: value {series.iloc[i]!r} is not a "
            f"number ({int(bad.sum())} such value(s)); allowed: numbers with decimal mark "
            f"{decimal!r}, or an empty cell / NaN for a missing sample"
        )
    out = num.to_numpy(float, copy=True)
    out[~np.isfinite(out)] = np.nan
    return out


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _apply_unit_row(
    df: pd.DataFrame, rows: list[int], headers: list[str], source: str, notes: list[str]
) -> tuple[pd.DataFrame, list[int], list[str]]:
    """Move a units line under the header (``s, kN, kPa, ...``) into the headers."""
    if df.empty:
        return df, rows, headers
    cells = [str(v).strip() for v in df.iloc[0]]
    filled = [c for c in cells if c and c.lower() not in _NA_STRINGS]
    if not filled or any(_is_number(c) for c in filled):
        return df, rows, headers
    new = []
    for h, c in zip(headers, cells, strict=True):
        unit = c.strip("[]() ")
        name, own = _split_header(h)
        if not unit or unit.lower() in _NA_STRINGS:
            new.append(h)
        elif own is None:
            new.append(f"{h} [{unit}]")
        elif own.strip().lower() != unit.lower():
            raise RecordError(
                f"{source}: column '{h}' says unit {own!r} but the units line {rows[0]} says "
                f"{unit!r}; remove one of them"
            )
        else:
            new.append(h)
    notes.append(f"units taken from line {rows[0]}")
    out = df.iloc[1:].reset_index(drop=True)
    out.columns = new
    return out, rows[1:], new


def _resolve_columns(
    headers: list[str], m: ColumnMapping, source: str
) -> tuple[dict[str, tuple[str, ColumnSpec]], list[str]]:
    """Canonical base -> (source header, spec); plus the ignored headers."""
    chosen: dict[str, tuple[str, ColumnSpec]] = {}
    used: set[str] = set()
    for key, spec in m.columns.items():
        hits = [h for h in headers if h.strip() == key.strip()]
        if not hits:
            hits = [h for h in headers if _split_header(h)[0] == key.strip()]
        if not hits:
            raise RecordError(
                f"{source}: the mapping {m.source} names column '{key}', which the file does "
                f"not have; its columns: {', '.join(repr(h) for h in headers)}"
            )
        if len(hits) > 1:
            raise RecordError(f"{source}: mapping key '{key}' matches several columns: {hits}")
        h = hits[0]
        unit = spec.unit if spec.unit is not None else _split_header(h)[1]
        chosen[spec.name] = (h, replace(spec, unit=unit))
        used.add(h)
    mapped = set(chosen)
    ignored = []
    for h in headers:
        if h in used:
            continue
        hit = _recognise(h) if m.aliases else None
        if hit is None:
            ignored.append(h)
            continue
        base, unit = hit
        if base in chosen:
            if base in mapped:
                ignored.append(h)  # the mapping decided; an alias does not compete with it
                continue
            raise RecordError(
                f"{source}: columns '{chosen[base][0]}' and '{h}' both look like {base}; "
                "rename one or map them in a mapping file"
            )
        chosen[base] = (h, ColumnSpec(name=base, unit=unit))
    return chosen, ignored


def _missing_message(chosen: Mapping[str, Any], headers: list[str], source: str) -> str | None:
    missing = []
    for base in _BASE_KIND:
        if base in chosen:
            continue
        if base.startswith("lever"):
            missing.append(f"{base}_mm (or {base}_deg)")
        elif base == "time":
            missing.append("time_s")
        elif base == "lateral_force":
            missing.append("lateral_force_n")
        else:
            missing.append(f"{base}_pa")
    if not missing:
        return None
    return (
        f"{source}: missing channel(s): {', '.join(missing)}; the file's columns: "
        f"{', '.join(repr(h) for h in headers)}. Name them by the default aliases with a unit "
        "(e.g. 'p3 [kPa]', 'lever2 [mm]', 'force [kN]', 'time [s]') or map them in a "
        "mapping file [columns] table"
    )


def _convert(raw: np.ndarray, header: str, spec: ColumnSpec, source: str) -> tuple[str, np.ndarray]:
    kind = _BASE_KIND[spec.name]
    if spec.unit is None:
        raise RecordError(
            f"{source}: column '{header}' ({spec.name}) has no unit; write it in the header, "
            f"e.g. '{spec.name} [{_DISPLAY[next(iter(_unit_table(kind)))]}]', or give it in a "
            f"mapping file; allowed: {_allowed_units(kind)}"
        )
    u = spec.unit.strip().lower()
    table = _unit_table(kind)
    if u not in table:
        hint = (
            "; for absolute pressures use absolute = true in a mapping file"
            if kind == "pressure"
            else ""
        )
        raise RecordError(
            f"{source}: column '{header}': unit {spec.unit!r} is not a {_KIND_LABEL[kind]} "
            f"unit; allowed: {_allowed_units(kind)}{hint}"
        )
    values = (raw - spec.offset) * spec.scale * table[u]
    if spec.absolute:
        values = values - P_ATM_STANDARD
    if spec.name == "time":
        canon, rng_kind = "time_s", "time"
    elif spec.name == "lateral_force":
        canon, rng_kind = "lateral_force_n", "force"
    elif kind == "pressure":
        canon, rng_kind = f"{spec.name}_pa", "pressure"
    elif u in _LENGTH_MM:
        canon, rng_kind = f"{spec.name}_mm", "lever_length"
    else:
        canon, rng_kind = f"{spec.name}_deg", "lever_angle"
    lo, hi = PLAUSIBLE_RANGES[rng_kind]
    finite = values[np.isfinite(values)]
    if finite.size and (finite.min() < lo or finite.max() > hi):
        worst = finite.min() if finite.min() < lo else finite.max()
        unit_c = {
            "time": "s",
            "force": "N",
            "pressure": "Pa",
            "lever_length": "mm",
            "lever_angle": "deg",
        }[rng_kind]
        raise RecordError(
            f"{source}: column '{header}': value {worst:.6g} {unit_c} (after conversion from "
            f"{spec.unit}) is outside the plausible range [{lo:g}, {hi:g}] {unit_c}; "
            "is the unit right?"
        )
    return canon, values


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """(start, stop) index pairs (stop exclusive) of the True runs of ``mask``."""
    d = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    return list(zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1), strict=True))


def _order_and_merge(
    t: np.ndarray, values: dict[str, np.ndarray], opts: ReadOptions, source: str, notes: list[str]
) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    span = float(np.max(t) - np.min(t))
    if span <= 0.0:
        raise RecordError(f"{source}: time stamps do not advance (all {t[0]:g} s)")
    steps = np.diff(t)
    if (steps < 0).any():
        i = int(np.argmin(steps))
        if -steps[i] > opts.max_back_step_fraction * span:
            raise RecordError(
                f"{source}: time goes back by {-steps[i]:.6g} s at sample {i + 2} (from "
                f"{t[i]:.6g} s to {t[i + 1]:.6g} s), more than "
                f"{100 * opts.max_back_step_fraction:g} % of the record's span {span:.6g} s: a "
                "clock reset or two joined records; split the file"
            )
        notes.append(f"sorted {int((steps < 0).sum())} step(s) back in time")
    order = np.argsort(t, kind="stable")
    t = t[order]
    values = {k: v[order] for k, v in values.items()}
    starts = np.flatnonzero(np.concatenate([[True], np.diff(t) > 0]))
    if starts.size == t.size:
        return t, values
    counts = np.diff(np.concatenate([starts, [t.size]]))
    dup_groups = np.flatnonzero(counts > 1)
    merged: dict[str, np.ndarray] = {}
    for k, v in values.items():
        with np.errstate(invalid="ignore"):
            vmax = np.fmax.reduceat(v, starts)
            vmin = np.fmin.reduceat(v, starts)
        finite = v[np.isfinite(v)]
        rng = float(np.ptp(finite)) if finite.size else 0.0
        tol = opts.duplicate_tolerance * rng
        spread = vmax - vmin
        conflict = np.flatnonzero(np.isfinite(spread) & (spread > tol))
        if conflict.size:
            g = conflict[0]
            vals = v[starts[g] : starts[g] + counts[g]]
            raise RecordError(
                f"{source}: {counts[g]} samples at the same time {t[starts[g]]:.6g} s disagree "
                f"on {k}: {', '.join(f'{x:.6g}' for x in vals)} (spread {spread[g]:.6g}, allowed "
                f"{100 * opts.duplicate_tolerance:g} % of the channel's range = {tol:.6g}); "
                f"{conflict.size} such time stamp(s)"
            )
        ok = np.isfinite(v)
        sums = np.add.reduceat(np.where(ok, v, 0.0), starts)
        n = np.add.reduceat(ok.astype(float), starts)
        with np.errstate(invalid="ignore", divide="ignore"):
            merged[k] = np.where(n > 0, sums / np.maximum(n, 1.0), np.nan)
    notes.append(f"averaged the samples of {dup_groups.size} duplicated time stamp(s)")
    return t[starts], merged


def _fill_gaps(
    t: np.ndarray,
    v: np.ndarray,
    channel: str,
    header: str,
    opts: ReadOptions,
    source: str,
    notes: list[str],
) -> np.ndarray:
    bad = ~np.isfinite(v)
    n_bad = int(bad.sum())
    if n_bad == 0:
        return v
    if n_bad == v.size:
        raise RecordError(f"{source}: channel {channel} (column '{header}') has no values")
    runs = _runs(bad)
    lengths = [b - a for a, b in runs]
    j = int(np.argmax(lengths))
    a, b = runs[j]
    too_many = n_bad > opts.max_missing_fraction * v.size
    if lengths[j] > opts.max_gap_samples or too_many:
        raise RecordError(
            f"{source}: channel {channel} (column '{header}') misses {n_bad} of {v.size} "
            f"samples ({100 * n_bad / v.size:.3g} %), the longest gap {lengths[j]} samples "
            f"from t = {t[a]:.6g} s to {t[b - 1]:.6g} s; allowed: gaps of at most "
            f"{opts.max_gap_samples} samples and {100 * opts.max_missing_fraction:g} % in all"
        )
    out = v.copy()
    out[bad] = np.interp(t[bad], t[~bad], v[~bad])
    notes.append(f"{channel}: interpolated {n_bad} missing sample(s) in {len(runs)} gap(s)")
    return out


def _without_time_mapping(m: ColumnMapping) -> ColumnMapping:
    """For DAQ files the time is the file's own time stamps [s]: drop time mappings."""
    cols = {k: v for k, v in m.columns.items() if v.name != "time"}
    return m if len(cols) == len(m.columns) else replace(m, columns=cols)


_DAQ_TIME_HEADER = "time [s]"


def _read_binary_table(
    path: Path, fmt: str, m: ColumnMapping, opts: ReadOptions, source: str
) -> tuple[pd.DataFrame, list[int], list[str]]:
    """Raw table of a DAQ file on one time base: headers ``name [unit]`` or ``name``.

    Only the channels that map onto canonical channels are put on the time base
    (the slowest of them sets it); the others are kept as empty-valued columns
    so that the usual column resolution lists them as ignored. Missing samples
    of a channel that is resampled are checked and filled on its own time
    stamps first (same limits as for a CSV column).
    """
    channels = daq.read_channels(path, fmt)
    notes = [f"format {fmt}"]
    timeish = [c for c in channels if (_recognise(c.name) or ("",))[0] == "time"]
    if timeish and not any(c.name in m.columns for c in timeish):
        channels = [c for c in channels if c not in timeish]
        notes.append(
            f"time from the file's time stamps; channel(s) {', '.join(c.name for c in timeish)} "
            "not used"
        )
    header_of = {c.name: c.name if c.unit is None else f"{c.name} [{c.unit}]" for c in channels}
    headers = [header_of[c.name] for c in channels]
    if len(set(headers)) != len(headers):
        dup = sorted({h for h in headers if headers.count(h) > 1})
        raise RecordError(f"{source}: repeated channel name(s) {dup}")
    chosen, _ = _resolve_columns([_DAQ_TIME_HEADER, *headers], m, source)
    used = {h for h, _ in chosen.values()}
    picked = [c for c in channels if header_of[c.name] in used]
    prepared = []
    for c in picked:
        t = np.asarray(c.time_s, dtype=float)
        v = daq._numeric(c, source)
        if t.size > 1 and np.isfinite(t).all() and (np.diff(t) > 0).all():
            base = (_recognise(header_of[c.name]) or (c.name,))[0]
            v = _fill_gaps(t, v, base, header_of[c.name], opts, source, notes)
        prepared.append(daq.Channel(c.name, c.unit, t, v))
    if not prepared:
        t = np.zeros(0)
        values: dict[str, np.ndarray] = {}
    else:
        t, values, note = daq.to_common_time_base(prepared, source=source)
        if note:
            notes.append(note)
    table = {_DAQ_TIME_HEADER: t}
    for c in channels:
        table[header_of[c.name]] = values.get(c.name, np.full(t.size, np.nan))
    df = pd.DataFrame(table)
    return df, list(range(1, t.size + 1)), notes


def read_record(
    path: str | Path,
    mapping: ColumnMapping | str | Path | Mapping | None = None,
    options: ReadOptions | None = None,
) -> Record:
    """Read a measured record (CSV, .xlsx, TDMS, MDF4, .mat, HDF5) onto the canonical channels.

    Parameters
    ----------
    path : str or Path
        ``.csv`` / ``.txt`` / ``.tsv`` / ``.dat`` (delimited text), ``.xlsx``, or a
        TDMS, MDF4, MATLAB (v5, v7.3) or HDF5 file; the format is found from the
        content (:func:`lvsim.measured.daq.sniff_format`). For the DAQ formats the units
        come from the channels' metadata and channels at different sampling
        rates are put on one time base (:mod:`lvsim.measured.daq`); then the same checks
        apply as for a CSV file.
    mapping : ColumnMapping, path of a TOML mapping file, dict or None
        Column names, units and reader settings (module docstring); None uses
        the default aliases and units in the header.
    options : ReadOptions, optional
        Reader tolerances; default those of the mapping (or the defaults).

    Returns
    -------
    Record

    Raises
    ------
    RecordError
        The message names the file, the column or channel, the value and what
        is allowed: unreadable file, missing channels, unknown or missing units,
        non-numeric values, implausible values, too many missing samples,
        conflicting duplicated time stamps, a clock reset.
    """
    p = Path(path)
    m = _as_mapping(mapping)
    opts = options if options is not None else m.read
    source = str(p)
    try:
        fmt = daq.sniff_format(p)
    except OSError as exc:
        raise RecordError(f"{source}: cannot read the file: {exc.strerror or exc}") from None
    binary = fmt in daq.BINARY_FORMATS
    if binary:
        m = _without_time_mapping(m)
        df, rows, notes = _read_binary_table(p, fmt, m, opts, source)
        headers = list(df.columns)
    else:
        try:
            df, rows = _read_table(p, m)
        except OSError as exc:
            raise RecordError(f"{source}: cannot read the file: {exc.strerror or exc}") from None
        headers = [str(c).strip() for c in df.columns]
        df.columns = headers
        notes = []
        df, rows, headers = _apply_unit_row(df, rows, headers, source, notes)
    if len(set(headers)) != len(headers):
        dup = sorted({h for h in headers if headers.count(h) > 1})
        raise RecordError(f"{source}: repeated column name(s) {dup}")
    chosen, ignored = _resolve_columns(headers, m, source)
    msg = _missing_message(chosen, headers, source)
    if msg:
        raise RecordError(msg)
    if ignored:
        notes.append(f"ignored column(s): {', '.join(ignored)}")
    converted: dict[str, np.ndarray] = {}
    origin: dict[str, str] = {}
    for base in _BASE_KIND:
        header, spec = chosen[base]
        if binary:
            raw = df[header].to_numpy(float)
        else:
            raw = _to_float(df[header], m.decimal, source, header, rows)
        canon, vals = _convert(raw, header, spec, source)
        converted[canon] = vals
        origin[canon] = header
    t = converted.pop("time_s")
    no_time = ~np.isfinite(t)
    if no_time.any():
        lines = [rows[i] for i in np.flatnonzero(no_time)[:5]]
        raise RecordError(
            f"{source}: column '{origin['time_s']}' has {int(no_time.sum())} row(s) without a "
            f"time stamp (line(s) {', '.join(map(str, lines))}); a sample cannot be placed "
            "without its time: fill or delete those rows"
        )
    if t.size < 10:
        raise RecordError(f"{source}: only {t.size} samples; a test record needs many more")
    t, converted = _order_and_merge(t, converted, opts, source, notes)
    for canon in list(converted):
        converted[canon] = _fill_gaps(
            t, converted[canon], canon, origin[canon], opts, source, notes
        )
    dts = np.diff(t)
    med = float(np.median(dts))
    if dts.max() > 10.0 * med:
        i = int(np.argmax(dts))
        notes.append(
            f"longest sampling interval {dts[i]:.3g} s at t = {t[i]:.6g} s (median {med:.3g} s)"
        )
    data = pd.DataFrame({"time_s": t, **converted})
    columns = {c: origin[c] for c in data.columns}
    return Record(name=p.stem, source=source, data=data, columns=columns, notes=notes)


# --------------------------------------------------------------------------
# phases


@dataclass(frozen=True)
class Phases:
    """Test phases found in the force channel; times [s], forces [N].

    ``before`` = [t_start_s, t_load_start_s], ``loading`` = [t_load_start_s,
    t_hold_start_s], ``hold`` = [t_hold_start_s, t_hold_end_s], ``unloading``
    = [t_hold_end_s, t_unload_end_s], ``after`` = [t_unload_end_s, t_end_s].
    """

    t_start_s: float
    t_load_start_s: float
    t_hold_start_s: float
    t_hold_end_s: float
    t_unload_end_s: float
    t_end_s: float
    peak_force_n: float
    peak_time_s: float

    def intervals(self) -> dict[str, tuple[float, float]]:
        """Phase name -> (t_start, t_stop) [s]."""
        return {
            "before": (self.t_start_s, self.t_load_start_s),
            "loading": (self.t_load_start_s, self.t_hold_start_s),
            "hold": (self.t_hold_start_s, self.t_hold_end_s),
            "unloading": (self.t_hold_end_s, self.t_unload_end_s),
            "after": (self.t_unload_end_s, self.t_end_s),
        }


def _moving_average(t: np.ndarray, y: np.ndarray, width: float) -> np.ndarray:
    """Centred moving average over ``width`` seconds on irregular samples."""
    if width <= 0.0:
        return y.copy()
    integral = np.concatenate([[0.0], np.cumsum(0.5 * (y[1:] + y[:-1]) * np.diff(t))])
    lo = np.clip(t - 0.5 * width, t[0], t[-1])
    hi = np.clip(t + 0.5 * width, t[0], t[-1])
    span = hi - lo
    avg = (np.interp(hi, t, integral) - np.interp(lo, t, integral)) / np.where(span > 0, span, 1)
    return np.where(span > 0, avg, y)


def _crossing(t: np.ndarray, y: np.ndarray, level: float, i: int) -> float:
    """Time where ``y`` passes ``level`` between samples i and i + 1 (linear)."""
    y0, y1 = y[i], y[i + 1]
    return float(t[i] + (level - y0) / (y1 - y0) * (t[i + 1] - t[i]))


def detect_phases(
    time_s: np.ndarray,
    force_n: np.ndarray,
    options: PhaseOptions | None = None,
    source: str = "record",
) -> Phases:
    """Find the test phases from the lateral force.

    Rule: the force is smoothed (centred moving average over ``smooth_s``);
    the peak is its sample of largest magnitude F_pk (signed); ``y = F *
    sign(F_pk)`` is the excursion towards the peak. With the levels
    ``rest = rest_fraction*|F_pk|``, ``ramp = ramp_fraction*|F_pk|`` and
    ``hold = hold_fraction*|F_pk|``:

    - loading starts where the line through the first up-crossing of
      ``ramp`` and the last up-crossing of ``rest`` before it reaches zero
      force (the ramp's onset, extrapolated; never before the first sample
      nor after the ``rest`` crossing), so that the rest window holds no
      loaded samples; a brief excursion above ``rest`` but below ``ramp``
      during the rest is ignored (it stays in the rest window);
    - the hold at peak runs from the first to the last sample with
      ``y >= hold``;
    - unloading ends where the line through the last down-crossing of
      ``ramp`` and the first down-crossing of ``rest`` after it reaches zero
      force; the final rest runs from there to the end of the record;
    - the record must start and end below ``rest`` and, between the loading
      and the unloading, must not stay below ``rest`` for ``min_rest_s`` (a
      second cycle).

    Parameters
    ----------
    time_s : array (n,)
        Time, increasing [s].
    force_n : array (n,)
        Lateral force, zero at rest [N].
    options : PhaseOptions, optional
    source : str
        Record name for the error messages.

    Raises
    ------
    RecordError
        No loading (peak below ``min_peak_n``); the force not at rest at the
        start or at the end; a rest before loading shorter than
        ``min_rest_s``; more than one loading cycle (a return to rest lasting
        ``min_rest_s`` between the first loading and the last unloading).
    """
    o = options or PhaseOptions()
    t = np.asarray(time_s, dtype=float)
    f_in = np.asarray(force_n, dtype=float)
    if t.ndim != 1 or t.shape != f_in.shape or t.size < 3:
        raise RecordError(
            f"{source}: time and force must be 1-D arrays of the same length >= 3, got shapes "
            f"{t.shape} and {f_in.shape}"
        )
    if not (np.isfinite(t).all() and np.isfinite(f_in).all()):
        raise RecordError(f"{source}: time and force must be finite (fill gaps first)")
    if not (np.diff(t) > 0).all():
        raise RecordError(f"{source}: time must increase strictly (sort and merge first)")
    f = _moving_average(t, f_in, o.smooth_s)
    ip = int(np.argmax(np.abs(f)))
    f_pk = float(f[ip])
    mag = abs(f_pk)
    if mag < o.min_peak_n:
        raise RecordError(
            f"{source}: no loading found: the largest lateral force is {f_pk:.6g} N, below the "
            f"minimum peak {o.min_peak_n:g} N (PhaseOptions.min_peak_n); is the force unit right?"
        )
    y = f * math.copysign(1.0, f_pk)
    lo, mid, hold = o.rest_fraction * mag, o.ramp_fraction * mag, o.hold_fraction * mag
    if y[0] > lo:
        raise RecordError(
            f"{source}: the record does not start at rest: lateral force {f[0]:.6g} N at t = "
            f"{t[0]:.6g} s is more than {100 * o.rest_fraction:g} % of the peak {f_pk:.6g} N; "
            "record a rest before loading, or if the load cell has a zero offset give it as "
            "'offset' in a mapping file"
        )
    if y[-1] > lo:
        raise RecordError(
            f"{source}: the force does not return to rest: {f[-1]:.6g} N at the end "
            f"(t = {t[-1]:.6g} s) is more than {100 * o.rest_fraction:g} % of the peak "
            f"{f_pk:.6g} N; record a rest after unloading"
        )
    # Ramps: the rise through `ramp` first and its fall through `ramp` last; the
    # `rest` crossings next to them (not the first/last `rest` crossing, so a
    # brief touch of the wire during a rest, below `ramp`, does not move them).
    above_mid = np.flatnonzero(y > mid)
    i_mid_up, i_mid_dn = int(above_mid[0]), int(above_mid[-1])
    j_up = int(np.flatnonzero(y[:i_mid_up] <= lo)[-1])
    j_dn = i_mid_dn + int(np.flatnonzero(y[i_mid_dn:] <= lo)[0])
    t_lo_up = _crossing(t, y, lo, j_up)
    t_mid_up = _crossing(t, y, mid, i_mid_up - 1)
    t_lo_dn = _crossing(t, y, lo, j_dn - 1)
    t_mid_dn = _crossing(t, y, mid, i_mid_dn)
    k = lo / (mid - lo)
    t_on = min(max(t_lo_up - (t_mid_up - t_lo_up) * k, float(t[0])), t_lo_up)
    t_off = max(min(t_lo_dn + (t_lo_dn - t_mid_dn) * k, float(t[-1])), t_lo_dn)
    at_hold = np.flatnonzero(y >= hold)
    t_h0, t_h1 = float(t[at_hold[0]]), float(t[at_hold[-1]])
    if t_on - t[0] < o.min_rest_s:
        raise RecordError(
            f"{source}: the rest before loading lasts {t_on - t[0]:.3g} s (t = {t[0]:.6g} to "
            f"{t_on:.6g} s), shorter than {o.min_rest_s:g} s (PhaseOptions.min_rest_s); the "
            "record must start at rest"
        )
    inside = (t > t_lo_up) & (t < t_lo_dn) & (y <= lo)
    for a, b in _runs(inside):
        if t[b - 1] - t[a] >= o.min_rest_s:
            raise RecordError(
                f"{source}: the force is back at rest from t = {t[a]:.6g} to {t[b - 1]:.6g} s "
                "between two loadings: the record holds more than one loading cycle; split it"
            )
    return Phases(
        t_start_s=float(t[0]),
        t_load_start_s=t_on,
        t_hold_start_s=t_h0,
        t_hold_end_s=t_h1,
        t_unload_end_s=t_off,
        t_end_s=float(t[-1]),
        peak_force_n=f_pk,
        peak_time_s=float(t[ip]),
    )


# --------------------------------------------------------------------------
# analysis of one record


@dataclass(frozen=True)
class RecordAnalysis:
    """Quantities of one record (MODEL.md 7 on measured data).

    Attributes
    ----------
    name, source : str
    phases : Phases
    force_offset_n : float
        Mean raw force over the rest before loading, subtracted [N].
    dp_before_pa, dp_after_pa, variation_pa : array (2,)
        dP per bogie, mean over the rest before loading, mean over the last
        ``end_window_s`` of the final rest, and after - before [Pa].
    lever_rest_deg : array (4,)
        Lever angles, mean over the rest before loading [deg]; > 0: corner
        high (MODEL.md 4).
    rods_mm : array (4,)
        Rod offsets e_1..e_4 as lever-tip displacement read from the levers at
        rest, e_i = -L_lever * lambda_rest_i [mm]; e > 0: longer rod, which
        holds its corner higher.
    e_lr_deg, e_diag_deg : float
        Seed Eq. 5, 6 from the rod offsets ``rods_mm`` as angles e_i / L_lever
        [deg] (the opposite sign of the lever readings at rest).
    end_window_s, lever_length_m : float
        Settings used [s], [m].
    time_s, force_n, dp_pa : arrays
        Time [s], re-zeroed force [N], dP per bogie (n, 2) [Pa].
    notes : tuple of str
    """

    name: str
    source: str
    phases: Phases
    force_offset_n: float
    dp_before_pa: np.ndarray
    dp_after_pa: np.ndarray
    variation_pa: np.ndarray
    lever_rest_deg: np.ndarray
    rods_mm: np.ndarray
    e_lr_deg: float
    e_diag_deg: float
    end_window_s: float
    lever_length_m: float
    time_s: np.ndarray
    force_n: np.ndarray
    dp_pa: np.ndarray
    notes: tuple[str, ...] = ()

    def to_row(self) -> dict[str, Any]:
        """One row of the records table (:data:`TABLE_COLUMNS`)."""
        ph = self.phases
        row: dict[str, Any] = {
            "record": self.name,
            "source": self.source,
            "status": "ok",
            "message": "",
            "peak_force_n": ph.peak_force_n,
            "peak_force_abs_n": abs(ph.peak_force_n),
            "peak_time_s": ph.peak_time_s,
            "e_lr_deg": self.e_lr_deg,
            "e_diag_deg": self.e_diag_deg,
        }
        for k in range(4):
            row[f"lever_rest_deg_{k + 1}"] = float(self.lever_rest_deg[k])
        for k in range(4):
            row[f"e{k + 1}_mm"] = float(self.rods_mm[k])
        for b in range(2):
            row[f"dp_before_pa_{b + 1}"] = float(self.dp_before_pa[b])
        for b in range(2):
            row[f"dp_after_pa_{b + 1}"] = float(self.dp_after_pa[b])
        for b in range(2):
            row[f"variation_pa_{b + 1}"] = float(self.variation_pa[b])
        for b in range(2):
            e = self.e_diag_deg
            row[f"variation_per_e_diag_pa_per_deg_{b + 1}"] = (
                float(self.variation_pa[b]) / e if e != 0.0 and math.isfinite(e) else math.nan
            )
        row.update(
            force_offset_n=self.force_offset_n,
            t_load_start_s=ph.t_load_start_s,
            t_hold_start_s=ph.t_hold_start_s,
            t_hold_end_s=ph.t_hold_end_s,
            t_unload_end_s=ph.t_unload_end_s,
            t_end_s=ph.t_end_s,
            end_window_s=self.end_window_s,
            lever_length_m=self.lever_length_m,
            n_samples=int(self.time_s.size),
            notes="; ".join(self.notes),
        )
        return row


TABLE_COLUMNS: tuple[str, ...] = tuple(
    [
        "record",
        "source",
        "status",
        "message",
        "peak_force_n",
        "peak_force_abs_n",
        "peak_time_s",
        "e_lr_deg",
        "e_diag_deg",
    ]
    + [f"lever_rest_deg_{k}" for k in range(1, 5)]
    + [f"e{k}_mm" for k in range(1, 5)]
    + [
        "dp_before_pa_1",
        "dp_before_pa_2",
        "dp_after_pa_1",
        "dp_after_pa_2",
        "variation_pa_1",
        "variation_pa_2",
        "variation_per_e_diag_pa_per_deg_1",
        "variation_per_e_diag_pa_per_deg_2",
        "force_offset_n",
        "t_load_start_s",
        "t_hold_start_s",
        "t_hold_end_s",
        "t_unload_end_s",
        "t_end_s",
        "end_window_s",
        "lever_length_m",
        "n_samples",
        "notes",
    ]
)
"""Columns of the records table, in order. Units in the names; the
``variation_per_e_diag`` columns are NaN where e_diag is 0. ``lever_rest_deg_k``
are the lever readings at rest (> 0: corner high), ``ek_mm`` the rod offsets
they reveal, e_k = -L_lever * lambda_rest_k (> 0: longer rod, holds its corner
higher; the names of the rod columns of a sweep's case table); e_LR and e_diag
come from the rod offsets."""


def _check_settings(end_window: float, lever_length: float) -> None:
    if not (isinstance(end_window, int | float) and math.isfinite(end_window) and end_window > 0):
        raise ValueError(f"end_window must be a finite number > 0 [s], got {end_window!r}")
    if not (
        isinstance(lever_length, int | float) and math.isfinite(lever_length) and lever_length > 0
    ):
        raise ValueError(f"lever_length must be a finite number > 0 [m], got {lever_length!r}")


def analyze_record(
    record: Record,
    end_window: float = 10.0,
    lever_length: float = 0.150,
    phases: PhaseOptions | None = None,
) -> RecordAnalysis:
    """Phases, dP before/after, variation, peak force and rod indicators of a record.

    Parameters
    ----------
    record : Record
    end_window : float, default 10.0
        The "after" dP is the mean over the last ``end_window`` of the final
        rest [s]; the final rest must last at least this long.
    lever_length : float, default 0.150
        LV lever length converting lever-tip displacement to angle and lever
        angles to rod offsets [m].
    phases : PhaseOptions, optional

    Returns
    -------
    RecordAnalysis

    Raises
    ------
    RecordError
        From :func:`detect_phases`, or a final rest shorter than ``end_window``.
    """
    _check_settings(end_window, lever_length)
    o = phases or PhaseOptions()
    t = record.time_s
    f_raw = record.force_n
    notes = list(record.notes)
    ph = detect_phases(t, f_raw, o, record.source)
    offset = 0.0
    f = f_raw
    if o.rezero_force:
        offset = float(window_mean(t, f_raw, ph.t_start_s, ph.t_load_start_s))
        f = f_raw - offset
        ph = detect_phases(t, f, o, record.source)
        if offset != 0.0:
            notes.append(f"force re-zeroed by {offset:.4g} N (mean over the rest before loading)")
    rest_after = ph.t_end_s - ph.t_unload_end_s
    if rest_after < end_window:
        raise RecordError(
            f"{record.source}: the rest after unloading lasts {rest_after:.3g} s (t = "
            f"{ph.t_unload_end_s:.6g} to {ph.t_end_s:.6g} s), shorter than the end window "
            f"{end_window:g} s; record a longer rest or use a shorter end window"
        )
    dp = pressure_differences(record.pressures_pa)
    dp_before = window_mean(t, dp, ph.t_start_s, ph.t_load_start_s)
    dp_after = window_mean(t, dp, ph.t_end_s - end_window, ph.t_end_s)
    # Lever means in the channels' own units, then to angles (mm via analysis.rod_angles_deg)
    # and to rod offsets: at rest a lever reads minus its rod offset (MODEL.md 4).
    lever_rest = np.empty(4)
    rods = np.empty(4)
    for k in range(1, 5):
        col = record.lever_channel(k)
        mean = float(
            window_mean(t, record.data[col].to_numpy(float), ph.t_start_s, ph.t_load_start_s)
        )
        if col.endswith("_mm"):
            lever_rest[k - 1] = rod_angles_deg([mean], lever_length)[0]
            rods[k - 1] = -mean
        else:
            lever_rest[k - 1] = mean
            rods[k - 1] = rods_from_lever_rest([mean], lever_length)[0]
    e_lr, e_diag = rod_indicators(rod_angles_deg(rods, lever_length))
    return RecordAnalysis(
        name=record.name,
        source=record.source,
        phases=ph,
        force_offset_n=offset,
        dp_before_pa=np.asarray(dp_before, dtype=float),
        dp_after_pa=np.asarray(dp_after, dtype=float),
        variation_pa=np.asarray(dp_after - dp_before, dtype=float),
        lever_rest_deg=lever_rest,
        rods_mm=rods,
        e_lr_deg=float(e_lr),
        e_diag_deg=float(e_diag),
        end_window_s=float(end_window),
        lever_length_m=float(lever_length),
        time_s=t,
        force_n=f,
        dp_pa=dp,
        notes=tuple(notes),
    )


# --------------------------------------------------------------------------
# many records


def _record_names(paths: Sequence[Path]) -> list[str]:
    stems = [p.stem for p in paths]
    return [str(p) if stems.count(p.stem) > 1 else p.stem for p in paths]


def _failed_row(name: str, source: str, message: str) -> dict[str, Any]:
    row: dict[str, Any] = dict.fromkeys(TABLE_COLUMNS, math.nan)
    row.update(record=name, source=source, status="failed", message=message, notes="")
    return row


def analyze_records(
    paths: Iterable[str | Path],
    mapping: ColumnMapping | str | Path | Mapping | None = None,
    end_window: float = 10.0,
    lever_length: float = 0.150,
) -> tuple[pd.DataFrame, list[RecordAnalysis]]:
    """Analyse many records; a failed record is kept with its message.

    Parameters
    ----------
    paths : iterable of str or Path
    mapping : ColumnMapping, mapping file path, dict or None
        Shared by all records; its ``[phases]`` settings are used. An invalid
        mapping raises RecordError before any record is read.
    end_window : float, default 10.0
        [s], see :func:`analyze_record`.
    lever_length : float, default 0.150
        [m].

    Returns
    -------
    table : DataFrame
        One row per path, columns :data:`TABLE_COLUMNS`; ``status`` is ``ok`` or
        ``failed`` (then ``message`` says why and the numbers are NaN).
    analyses : list of RecordAnalysis
        The successful records, in order.
    """
    _check_settings(end_window, lever_length)
    m = _as_mapping(mapping)
    plist = [Path(p) for p in paths]
    rows: list[dict[str, Any]] = []
    done: list[RecordAnalysis] = []
    for p, name in zip(plist, _record_names(plist), strict=True):
        try:
            rec = read_record(p, m)
            rec.name = name
            res = analyze_record(rec, end_window, lever_length, m.phases)
        except RecordError as exc:
            rows.append(_failed_row(name, str(p), str(exc)))
            continue
        except Exception as exc:  # a sweep never loses the other records
            rows.append(_failed_row(name, str(p), f"{p}: unexpected {type(exc).__name__}: {exc}"))
            continue
        done.append(res)
        rows.append(res.to_row())
    table = pd.DataFrame(rows, columns=list(TABLE_COLUMNS))
    for col in TABLE_COLUMNS:
        if col not in ("record", "source", "status", "message", "notes"):
            table[col] = pd.to_numeric(table[col], errors="coerce").astype(float)
    return table, done


def correlation_from_table(table: pd.DataFrame) -> dict:
    """``analysis.correlation_summary`` over the ``ok`` rows of a records table."""
    ok = table[table["status"] == "ok"]
    return correlation_summary(
        ok["e_lr_deg"], ok["e_diag_deg"], ok["variation_pa_1"], ok["variation_pa_2"]
    )


def _safe_filename(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name).strip("._") or "record"


def write_analysis(
    paths: Iterable[str | Path],
    out_dir: str | Path,
    mapping: ColumnMapping | str | Path | Mapping | None = None,
    end_window: float = 10.0,
    lever_length: float = 0.150,
) -> tuple[pd.DataFrame, dict]:
    """Analyse records and write the results to a directory.

    Writes ``records.parquet`` (the table), ``correlation.json``
    (``analysis.correlation_summary`` schema, ok records only), the figures
    ``variation_vs_indicators.png`` (seed Fig. 7), ``variation_vs_peak_force.png``
    (Fig. 8), ``loops/<record>.png`` (force with phases, dP vs force loop per
    record) and ``analysis.html`` embedding all of them and the table.

    Parameters
    ----------
    paths : iterable of str or Path
        Record files.
    out_dir : str or Path
        Output directory (created).
    mapping : ColumnMapping, mapping file path, dict or None
    end_window : float, default 10.0
        [s]
    lever_length : float, default 0.150
        [m]

    Returns
    -------
    table : DataFrame
    correlation : dict
    """
    table, analyses = analyze_records(paths, mapping, end_window, lever_length)
    return table, write_analysis_files(table, analyses, out_dir, end_window, lever_length)


def write_analysis_files(
    table: pd.DataFrame,
    analyses: Sequence[Any],
    out_dir: str | Path,
    end_window: float = 10.0,
    lever_length: float = 0.150,
    *,
    svg: bool = False,
) -> dict:
    """Write the files of :func:`write_analysis` from an :func:`analyze_records` result.

    ``end_window`` [s] and ``lever_length`` [m] are the analysis settings the
    report states. The figures are PNG at :data:`lvsim.output.report.PRINT_DPI`;
    with ``svg`` each is also written as SVG beside its PNG. Returns the
    correlation summary (``correlation.json``).
    """
    from lvsim.output import plots
    from lvsim.output.report import ReportFigure, render_report, save_figure

    out = Path(out_dir)
    corr = correlation_from_table(table)
    out.mkdir(parents=True, exist_ok=True)
    (out / "loops").mkdir(exist_ok=True)
    table.to_parquet(out / "records.parquet", index=False)
    (out / "correlation.json").write_text(json.dumps(corr, indent=2) + "\n", encoding="utf-8")

    def save(fig: Any, rel: str) -> bytes:
        return save_figure(fig, out / rel, svg=svg)

    fig7 = save(plots.plot_variation_vs_indicators(table, corr), "variation_vs_indicators.png")
    fig8 = save(plots.plot_variation_vs_peak_force(table), "variation_vs_peak_force.png")
    loops = []
    for res in analyses:
        fig = plot_record(res)
        loops.append((res.name, save(fig, f"loops/{_safe_filename(res.name)}.png")))

    n_ok = int((table["status"] == "ok").sum())
    failed = table[table["status"] != "ok"]
    corr_rows = pd.DataFrame(
        [{"bogie": b, **{k: v for k, v in corr[f"bogie_{b}"].items()}} for b in (1, 2)]
    )
    summary = [
        f"{len(table)} record(s): {n_ok} analysed, {len(failed)} failed. End window "
        f"{end_window:g} s, lever length {lever_length:g} m.",
        "Variation = dP after unloading (mean over the last end window of the final rest) "
        "minus dP before loading (mean over the rest before loading), dP_1 = p1 - p2, "
        "dP_2 = p3 - p4; rod offsets e_i = -L_lever * lambda_i from the lever angles "
        "lambda_i at rest before loading (e > 0: longer rod, holds its corner higher; a "
        "lever reading > 0: corner high), and e_LR, e_diag from the rod offsets (seed "
        "Eq. 5, 6).",
    ]
    sections: list[tuple[str, list[Any]]] = [
        ("Method", summary),
        ("Correlation of the variation with the rod indicators", [corr_rows]),
        ("Records", [table.drop(columns=["notes"])]),
    ]
    if len(failed):
        sections.append(("Failed records", [failed[["record", "message"]]]))
    notes = table.loc[table["notes"].fillna("") != "", ["record", "notes"]]
    if len(notes):
        sections.append(("Reader notes", [notes]))
    sections.append(
        (
            "dP vs lateral force per record",
            [
                ReportFigure(
                    png, caption=f"{n}: lateral force with the test phases; dP against the "
                    "lateral force", alt=n,
                )
                for n, png in loops
            ],
        )
    )  # fmt: skip
    names = ", ".join(str(r) for r in table["record"])
    page = render_report(
        "lvsim: measured records",
        what=f"lvsim analyze: {len(table)} record(s) ({_shorten(names)})",
        meta=[("settings", f"end window {end_window:g} s, lever length {lever_length:g} m")],
        summary=_analysis_summary_rows(table, corr),
        summary_notes=[summary[0]],
        figures=[
            ReportFigure(
                fig7, "Variation vs e_LR and e_diag (Fig. 7)", id="variation_vs_indicators"
            ),
            ReportFigure(
                fig8, "Variation vs peak lateral force (Fig. 8)", id="variation_vs_peak_force"
            ),
        ],
        sections=sections,
        parameters=[
            pd.DataFrame(
                [
                    {
                        "setting": "end_window",
                        "value": end_window,
                        "unit": "s",
                        "description": "'after' dP: mean over the last ... of the final rest",
                    },
                    {
                        "setting": "lever_length",
                        "value": lever_length,
                        "unit": "m",
                        "description": "LV lever length: lever-tip mm to lever angle",
                    },
                ]
            )
        ],
        parameters_heading="Analysis settings",
    )
    (out / "analysis.html").write_text(page, encoding="utf-8")
    return corr


def plot_record(res: RecordAnalysis):
    """The figure of one analysed record: force with the test phases, and the dP-force loop.

    Parameters
    ----------
    res : RecordAnalysis

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.figure import Figure

    from lvsim.output import plots

    fig = Figure(figsize=(13.0, 4.0), layout="constrained")
    ax_t, ax_l = fig.subplots(1, 2)
    plots.plot_force_phases(
        res.time_s, res.force_n, res.phases.intervals(), ax=ax_t, title=res.name
    )
    plots.plot_dp_force_loop(
        res.force_n,
        res.dp_pa,
        dp_before_pa=res.dp_before_pa,
        dp_after_pa=res.dp_after_pa,
        ax=ax_l,
        title=res.name,
    )
    return fig


def _shorten(text: str, limit: int = 120) -> str:
    return text if len(text) <= limit else text[: limit - 3].rstrip(", ") + "..."


def _analysis_summary_rows(table: pd.DataFrame, corr: Mapping) -> list[dict[str, str]]:
    """Key numbers of an analysis: records, correlations, slopes, ranges (bogie 1 / 2)."""

    def pair(key: str, scale: float = 1.0, spec: str = "+.3f") -> str:
        vals = [corr[f"bogie_{b}"].get(key) for b in (1, 2)]
        return " / ".join("n/a" if v is None else format(v * scale, spec) for v in vals)

    ok = table[table["status"] == "ok"]
    n_failed = len(table) - len(ok)
    rows = [
        {
            "quantity": "records analysed",
            "value": f"{len(ok)} of {len(table)}",
            "verdict": "OK" if n_failed == 0 else f"{n_failed} failed",
        },
        {"quantity": "r(variation, e_diag), bogie 1 / 2", "value": pair("r_e_diag"), "verdict": ""},
        {"quantity": "r(variation, e_LR), bogie 1 / 2", "value": pair("r_e_lr"), "verdict": ""},
        {
            "quantity": "slope against e_diag, bogie 1 / 2 [kPa/deg]",
            "value": pair("slope_pa_per_deg", 1e-3, "+.2f"),
            "verdict": "",
        },
    ]
    if len(ok):
        for b in (1, 2):
            v = ok[f"variation_pa_{b}"].to_numpy(float) * 1e-3
            rows.append(
                {
                    "quantity": f"variation, bogie {b} [kPa]",
                    "value": f"{np.nanmin(v):+.2f} .. {np.nanmax(v):+.2f}",
                    "verdict": "",
                }
            )
        f_kn = ok["peak_force_abs_n"].to_numpy(float) * 1e-3
        rows.append(
            {
                "quantity": "peak lateral force [kN]",
                "value": f"{np.nanmin(f_kn):.2f} .. {np.nanmax(f_kn):.2f}",
                "verdict": "",
            }
        )
    return rows
