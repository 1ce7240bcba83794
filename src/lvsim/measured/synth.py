"""Synthetic measured records: the model seen through realistic sensors.

A synthetic record is a stationary lateral-force test (seed section 3)
simulated with :func:`lvsim.simulate` and written the way a test rig's logger
would write it: a load cell on the winch wires, four pressure transducers and
four lever displacement sensors, each with its own noise and zero offset,
sampled at a nominal rate with timing jitter, optionally with a few dropped
samples, in engineering units named in the header (``time [s]``,
``force [kN]``, ``p1 [kPa]``, ``lever1 [mm]``). :func:`lvsim.measured.read_record`
reads it back, so users and tests can run ``analyze`` and ``fit`` end to end
against a known truth. :func:`write_record` writes the same numbers as CSV,
TDMS, MDF4, MATLAB v5 or HDF5 (units in the channel metadata, the truth in
the file's metadata; docs/daq.md).

Sensor model (every value a parameter of :class:`SensorModel`):

- samples at ``t_k = k / rate + u_k``, ``u_k`` uniform in
  +-``jitter`` / (2 rate) (irregular sampling; time stamps stay increasing
  for ``jitter`` < 1);
- the model's channels are interpolated linearly from a simulation output
  step of ``1 / (oversample * rate)``;
- pressure: gauge pressure + zero offset (one per sensor, uniform in
  +-``pressure_offset_pa``) + white Gaussian noise ``noise_pa``, rounded to
  ``pressure_resolution_pa``;
- force: lateral force + zero offset ``force_offset_n`` + white noise
  ``noise_n``;
- lever: lever-tip displacement ``lambda * L_lever`` (MODEL.md 4: the
  corner's height change minus the rod offset, H - H_ref - e; > 0 corner
  high; zero = centre of the dead zone; so at rest a lever with rod offset e,
  e > 0 a longer rod that holds its corner higher, reads -e) + offset
  ``lever_offset_mm`` (default 0: a lever zero error would go straight into
  the rod offsets and e_diag that :mod:`lvsim.measured` reads back) + white
  noise ``noise_mm``;
- ``dropouts`` isolated single samples are left empty (the reader
  interpolates them).

Everything random comes from one ``numpy.random.default_rng(seed)``, so a
record is reproducible for a seed.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from lvsim.analysis import rod_angles_deg, rod_indicators
from lvsim.errors import SensorModelError, SynthFormatError
from lvsim.model.params import Vehicle
from lvsim.model.rods import validate_rods
from lvsim.scenarios.lateral_test import ForcePattern, LateralLoadTest, ScenarioError
from lvsim.scenarios.simulation import SolverOptions, simulate

__all__ = [
    "FORMATS",
    "SensorModel",
    "SynthFormatError",
    "SyntheticRecord",
    "check_format",
    "format_for_path",
    "read_truth",
    "require_writer",
    "synthesize_record",
    "write_record",
]

HEADERS: tuple[str, ...] = (
    "time [s]",
    "force [kN]",
    "p1 [kPa]",
    "p2 [kPa]",
    "p3 [kPa]",
    "p4 [kPa]",
    "lever1 [mm]",
    "lever2 [mm]",
    "lever3 [mm]",
    "lever4 [mm]",
)
"""Column headers of a written record (units as :mod:`lvsim.measured.channels` reads them)."""


@dataclass(frozen=True)
class SensorModel:
    """Sampling, noise and offsets of the synthetic test rig.

    Parameters
    ----------
    rate_hz : float, default 100.0
        Nominal sampling rate [Hz].
    jitter : float, default 0.3
        Timing jitter as a share of the sampling interval (peak to peak), in
        [0, 1); 0 gives a regular time axis [-].
    noise_pa : float, default 100.0
        Pressure sensor noise, standard deviation [Pa].
    pressure_offset_pa : float, default 500.0
        Half range of the pressure sensors' zero offsets (uniform) [Pa].
    pressure_resolution_pa : float, default 1.0
        Quantisation of the pressure readings; 0 for none [Pa].
    noise_n : float, default 50.0
        Load cell noise, standard deviation [N].
    force_offset_n : float, default 120.0
        Load cell zero offset [N].
    noise_mm : float, default 0.02
        Lever sensor noise, standard deviation [mm].
    lever_offset_mm : float, default 0.0
        Zero offset of every lever sensor [mm].
    dropouts : int, default 0
        Number of isolated samples left empty (at random rows and channels).
    oversample : int, default 2
        Simulation output steps per nominal sampling interval [-].
    """

    rate_hz: float = 100.0
    jitter: float = 0.3
    noise_pa: float = 100.0
    pressure_offset_pa: float = 500.0
    pressure_resolution_pa: float = 1.0
    noise_n: float = 50.0
    force_offset_n: float = 120.0
    noise_mm: float = 0.02
    lever_offset_mm: float = 0.0
    dropouts: int = 0
    oversample: int = 2

    def __post_init__(self) -> None:
        limits = {
            "rate_hz": (0.1, 10_000.0),
            "noise_pa": (0.0, 1e5),
            "pressure_offset_pa": (0.0, 1e5),
            "pressure_resolution_pa": (0.0, 1e4),
            "noise_n": (0.0, 1e5),
            "force_offset_n": (-1e5, 1e5),
            "noise_mm": (0.0, 10.0),
            "lever_offset_mm": (-10.0, 10.0),
        }
        for name, (lo, hi) in limits.items():
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                raise SensorModelError(f"sensor {name} = {v!r}: must be a finite number")
            if not lo <= v <= hi:
                raise SensorModelError(f"sensor {name} = {v:g}: allowed {lo:g} to {hi:g}")
        if self.rate_hz <= 0.0:
            raise SensorModelError(f"sensor rate_hz = {self.rate_hz:g}: must be > 0")
        if not (isinstance(self.jitter, int | float) and 0.0 <= self.jitter < 1.0):
            raise SensorModelError(f"sensor jitter = {self.jitter!r}: allowed 0 <= jitter < 1")
        if not isinstance(self.dropouts, int) or self.dropouts < 0:
            raise SensorModelError(f"sensor dropouts = {self.dropouts!r}: must be an int >= 0")
        if not isinstance(self.oversample, int) or not 1 <= self.oversample <= 100:
            raise SensorModelError(f"sensor oversample = {self.oversample!r}: allowed 1 to 100")


@dataclass(frozen=True)
class SyntheticRecord:
    """A synthetic record and the truth it was made from.

    Attributes
    ----------
    table : DataFrame
        The record as written: columns :data:`HEADERS` (s, kN, kPa, mm).
    truth : dict
        Rods [mm] (e > 0: longer rod, holds its corner higher), e_LR / e_diag
        [deg] from the rods, the model's variation [Pa] (also as its warp and
        roll parts) and dP start/end [Pa], peak force [N], the loading rate
        [N/s] (None: the default pattern or a given one), the sensor settings,
        the seed, the pressure offsets [Pa], the vehicle's name, its on/off
        switches and the numeric values that differ from the built-in
        ``default``.
    """

    table: pd.DataFrame
    truth: dict[str, Any] = field(default_factory=dict)


def _changed_values(vehicle: Vehicle) -> dict[str, float]:
    default = Vehicle.default()
    out = {}
    for name in Vehicle.numeric_fields():
        v = vehicle.value(name)
        if v != default.value(name):
            out[name] = v
    return out


def _switches(vehicle: Vehicle) -> dict[str, bool]:
    out = {}
    for name in Vehicle.switch_fields():
        section, field_name = name.split(".", 1)
        out[name] = bool(getattr(getattr(vehicle, section), field_name))
    return out


def synthesize_record(
    vehicle: Vehicle | None = None,
    rods_mm: Sequence[float] = (0.0, 0.0, 0.0, 0.0),
    peak_force: float = 20e3,
    pattern: ForcePattern | None = None,
    duration: float | None = None,
    sensors: SensorModel | None = None,
    seed: int = 0,
    end_window: float = 10.0,
    solver_options: SolverOptions | None = None,
    load_rate: float | None = None,
) -> SyntheticRecord:
    """Simulate a stationary test and sample it through the sensor model.

    Parameters
    ----------
    vehicle : Vehicle, optional
        The car; the built-in ``default`` vehicle when omitted.
    rods_mm : 4 floats
        True LV rod offsets e_1..e_4 at the lever tip [mm]; e > 0: longer rod,
        which holds its corner higher (at rest its lever reads -e).
    peak_force : float, default 20e3
        Peak lateral force [N]; scales ``pattern`` when one is given.
    pattern : ForcePattern, optional
        Force pattern [N]; default MODEL.md section 8 (ramps 10-25 s and
        100-115 s). Not with ``load_rate``.
    duration : float, optional
        Record length [s]; must leave at least ``end_window`` of rest after
        the force returns to 0. Default 200 s, or the end of the
        constant-rate pattern with ``load_rate``.
    sensors : SensorModel, optional
    seed : int, default 0
        Seed of every random draw (offsets, noise, jitter, dropouts).
    end_window : float, default 10.0
        Window of the truth's end value of dP [s] (as ``lvsim analyze``).
    solver_options : SolverOptions, optional
        Integrator settings; its ``output_step`` is replaced by the
        oversampled sampling interval.
    load_rate : float, optional
        Load to ``peak_force`` and back at this constant rate [N/s], > 0
        (:func:`lvsim.scenarios.lateral_test.constant_rate_pattern`, as
        ``LateralLoadTest(rate=...)``).

    Returns
    -------
    SyntheticRecord
    """
    veh = vehicle if vehicle is not None else Vehicle.default()
    s = sensors if sensors is not None else SensorModel()
    rods = validate_rods(rods_mm)
    if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
        raise ScenarioError(f"seed = {seed!r}: must be an int >= 0")
    scenario = LateralLoadTest(
        peak_force=peak_force,
        pattern=pattern,
        scale_pattern=pattern is not None,
        duration=duration,
        end_window=end_window,
        rate=load_rate,
    )
    duration = float(scenario.duration)
    dt = 1.0 / s.rate_hz
    base = solver_options if solver_options is not None else SolverOptions()
    opts = SolverOptions(**{**asdict(base), "output_step": dt / s.oversample})
    res = simulate(veh, scenario, rods, opts)

    rng = np.random.default_rng(seed)
    n = int(math.floor(duration * s.rate_hz + 1e-9)) + 1
    t = np.arange(n) * dt
    if s.jitter > 0.0:
        t = t + rng.uniform(-0.5, 0.5, n) * s.jitter * dt
        t[0] = max(t[0], 0.0)
        t[-1] = min(t[-1], duration)
    lever_mm = np.radians(res.lever_angles_deg) * veh.leveling_valve.lever_length * 1e3
    p_offsets = rng.uniform(-1.0, 1.0, 4) * s.pressure_offset_pa
    force = np.interp(t, res.time, res.lateral_force)
    force = force + s.force_offset_n + rng.normal(0.0, 1.0, n) * s.noise_n
    cols: dict[str, np.ndarray] = {HEADERS[0]: t, HEADERS[1]: force * 1e-3}
    for k in range(4):
        p = np.interp(t, res.time, res.spring_pressures[:, k]) + p_offsets[k]
        p = p + rng.normal(0.0, 1.0, n) * s.noise_pa
        if s.pressure_resolution_pa > 0.0:
            p = np.round(p / s.pressure_resolution_pa) * s.pressure_resolution_pa
        cols[HEADERS[2 + k]] = p * 1e-3
    for k in range(4):
        lv = np.interp(t, res.time, lever_mm[:, k]) + s.lever_offset_mm
        cols[HEADERS[6 + k]] = lv + rng.normal(0.0, 1.0, n) * s.noise_mm
    table = pd.DataFrame(cols)
    if s.dropouts:
        # isolated gaps: rows spread over the record, never the first or last two
        rows = rng.choice(np.arange(2, n - 2, 3), size=min(s.dropouts, (n - 4) // 3), replace=False)
        chans = rng.integers(1, len(HEADERS), rows.size)
        for r, c in zip(rows, chans, strict=True):
            table.iat[int(r), int(c)] = np.nan

    e_lr, e_diag = rod_indicators(rod_angles_deg(rods, veh.leveling_valve.lever_length))
    summary = res.summary(end_window)
    variation = [float(v) for v in summary["variation_pa"]]
    truth = {
        "rods_mm": [float(r) for r in rods],
        "e_lr_deg": float(e_lr),
        "e_diag_deg": float(e_diag),
        "variation_pa": summary["variation_pa"],
        "variation_warp_pa": 0.5 * (variation[0] - variation[1]),
        "variation_roll_pa": 0.5 * (variation[0] + variation[1]),
        "dp_start_pa": summary["dp_start_pa"],
        "dp_end_pa": summary["dp_end_pa"],
        "peak_force_n": summary["peak_force_n"],
        "load_rate_n_per_s": None if load_rate is None else float(load_rate),
        "duration_s": float(duration),
        "end_window_s": float(end_window),
        "seed": int(seed),
        "pressure_offsets_pa": [float(x) for x in p_offsets],
        "sensors": asdict(s),
        "vehicle_changes": _changed_values(veh),
        "vehicle_name": veh.name,
        "vehicle_switches": _switches(veh),
    }
    return SyntheticRecord(table=table, truth=truth)


FORMATS: tuple[str, ...] = ("csv", "tdms", "mf4", "mat", "h5")
"""File formats :func:`write_record` writes (as ``lvsim.measured.daq.FORMATS``)."""

SUFFIX_FORMATS: dict[str, str] = {
    ".tdms": "tdms",
    ".mf4": "mf4",
    ".mat": "mat",
    ".h5": "h5",
    ".hdf5": "h5",
}
"""Format chosen from the file suffix when none is given; any other suffix: ``csv``."""

CSV_NUMBER_FORMATS: tuple[str, ...] = ("%.4f", "%.5f") + ("%.4f",) * 4 + ("%.4f",) * 4
"""printf formats of the CSV columns (:data:`HEADERS`): 0.1 ms, 0.01 N, 0.1 Pa, 0.1 um."""

_TRUTH_COMMENT = "lvsim synthetic stationary-test record (model + sensor noise)"


def format_for_path(path: str | Path) -> str:
    """The output format implied by a file suffix.

    Parameters
    ----------
    path : str or Path
        ``.tdms`` -> ``tdms``, ``.mf4`` -> ``mf4``, ``.mat`` -> ``mat``,
        ``.h5`` / ``.hdf5`` -> ``h5``; anything else -> ``csv``.

    Returns
    -------
    str
    """
    return SUFFIX_FORMATS.get(Path(path).suffix.lower(), "csv")


def check_format(fmt: str) -> str:
    """Validate an output format name (case-insensitive) and return it lower case.

    Raises
    ------
    SynthFormatError
        If ``fmt`` is not one of :data:`FORMATS`; the message lists them.
    """
    name = str(fmt).strip().lower()
    if name not in FORMATS:
        raise SynthFormatError(f"format {fmt!r}: allowed {', '.join(FORMATS)}")
    return name


def _require(module: str, fmt: str) -> Any:
    """Import an optional writer library or raise a clear :class:`SynthFormatError`."""
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError:
        raise SynthFormatError(
            f"writing .{fmt} files needs {module} (pip install 'lvsim[daq]')"
        ) from None


_WRITER_MODULES: dict[str, str] = {"tdms": "nptdms", "mf4": "asammdf", "h5": "h5py"}


def require_writer(fmt: str) -> None:
    """Check that the optional library writing ``fmt`` is installed.

    Parameters
    ----------
    fmt : str
        One of :data:`FORMATS`; ``csv`` and ``mat`` need nothing beyond lvsim's
        own dependencies (scipy writes MAT v5).

    Raises
    ------
    SynthFormatError
        Unknown format, or its library is missing (names ``pip install 'lvsim[daq]'``).
    """
    name = check_format(fmt)
    if name in _WRITER_MODULES:
        _require(_WRITER_MODULES[name], name)


def _csv_numbers(table: pd.DataFrame) -> np.ndarray:
    """The record's numbers exactly as the CSV text holds them, as float64 (n, 10).

    Every value is formatted with :data:`CSV_NUMBER_FORMATS` and parsed back,
    so the binary formats carry the same numbers as the CSV; an empty CSV cell
    (a dropout) is NaN.
    """
    data = table.to_numpy(float)
    out = np.empty_like(data)
    for j, f in enumerate(CSV_NUMBER_FORMATS):
        col = data[:, j]
        finite = np.isfinite(col)
        out[:, j] = np.nan
        out[finite, j] = np.char.mod(f, col[finite]).astype(float)
    return out


def _channels(record: SyntheticRecord) -> tuple[np.ndarray, list[tuple[str, str, np.ndarray]]]:
    """Time [s] and the channels (name, unit, values) named as in the CSV header."""
    data = _csv_numbers(record.table)
    chans = []
    for j, header in enumerate(record.table.columns):
        name, _, unit = str(header).partition(" [")
        chans.append((name, unit.rstrip("]"), np.ascontiguousarray(data[:, j])))
    return chans[0][2], chans[1:]


def _regular(t: np.ndarray) -> tuple[float, float] | None:
    """``(t0, increment)`` [s] if ``t0 + k * increment`` reproduces ``t``, else None.

    Reproduces means within 1e-9 s, far below the CSV's 0.1 ms time resolution,
    so a rate-and-start time base gives the same stamps as the CSV column. A
    jittered (or otherwise irregular) time axis returns None: the writers then
    store the time stamps themselves.
    """
    n = t.size
    if n < 2 or not np.all(np.isfinite(t)):
        return None
    t0 = float(t[0])
    inc = float((t[-1] - t[0]) / (n - 1))
    if not inc > 0.0:
        return None
    if np.max(np.abs(t0 + np.arange(n) * inc - t)) > 1e-9:
        return None
    return t0, inc


def _temp_path(p: Path) -> Path:
    return p.with_name(f".{p.name}.{os.getpid()}.tmp")


def _truth_json(record: SyntheticRecord) -> str:
    return json.dumps(record.truth, separators=(",", ":"))


def _write_csv(record: SyntheticRecord, tmp: Path) -> None:
    with open(tmp, "w", encoding="utf-8", newline="") as fh:
        fh.write(f"# {_TRUTH_COMMENT}\n")
        fh.write("# truth: " + _truth_json(record) + "\n")
        table = record.table
        fh.write(",".join(table.columns) + "\n")
        data = table.to_numpy(float)
        for row in data:
            fh.write(
                ",".join(
                    "" if not math.isfinite(v) else f % v
                    for f, v in zip(CSV_NUMBER_FORMATS, row, strict=True)
                )
                + "\n"
            )


def _write_tdms(record: SyntheticRecord, tmp: Path) -> None:
    nptdms = _require("nptdms", "tdms")
    t, chans = _channels(record)
    regular = _regular(t)
    group = "record"
    root = nptdms.RootObject(
        properties={"name": tmp.name, "description": _TRUTH_COMMENT, "truth": _truth_json(record)}
    )
    objects: list[Any] = [root, nptdms.GroupObject(group)]
    if regular is None:
        objects.append(nptdms.ChannelObject(group, "time", t, properties={"unit_string": "s"}))
    for name, unit, values in chans:
        props: dict[str, Any] = {"unit_string": unit}
        if regular is not None:
            props["wf_start_offset"] = regular[0]
            props["wf_increment"] = regular[1]
            props["wf_samples"] = int(values.size)
        objects.append(nptdms.ChannelObject(group, name, values, properties=props))
    with nptdms.TdmsWriter(str(tmp)) as writer:
        writer.write_segment(objects)


def _write_mf4(record: SyntheticRecord, tmp: Path) -> None:
    asammdf = _require("asammdf", "mf4")
    t, chans = _channels(record)
    mdf = asammdf.MDF(version="4.10")
    signals = [
        asammdf.Signal(samples=values, timestamps=t, name=name, unit=unit)
        for name, unit, values in chans
    ]
    mdf.append(signals, comment=_TRUTH_COMMENT)
    mdf.header.comment = _truth_json(record)  # read back as MDF(path).header.description
    # a file object keeps the name: MDF.save on a path forces the suffix to .mf4
    with open(tmp, "wb") as fh:
        mdf.save(fh, overwrite=True)
    mdf.close()


def _write_mat(record: SyntheticRecord, tmp: Path) -> None:
    from scipy.io import savemat

    t, chans = _channels(record)
    regular = _regular(t)
    variables: dict[str, Any] = {"truth": _truth_json(record)}
    for name, unit, values in chans:
        entry: dict[str, Any] = {"values": values, "unit": unit}
        if regular is None:
            entry["time"] = t
        else:
            entry["rate"] = 1.0 / regular[1]
            entry["t0"] = regular[0]
        variables[name] = entry
    with open(tmp, "wb") as fh:
        savemat(fh, variables, format="5", oned_as="column", do_compression=False)


def _write_h5(record: SyntheticRecord, tmp: Path) -> None:
    h5py = _require("h5py", "h5")
    t, chans = _channels(record)
    regular = _regular(t)
    with h5py.File(tmp, "w") as fh:
        fh.attrs["truth"] = _truth_json(record)
        fh.attrs["description"] = _TRUTH_COMMENT
        if regular is None:
            ds = fh.create_dataset("time", data=t, dtype="f8")
            ds.attrs["unit"] = "s"
        for name, unit, values in chans:
            ds = fh.create_dataset(name, data=values, dtype="f8")
            ds.attrs["unit"] = unit
            if regular is not None:
                ds.attrs["rate"] = 1.0 / regular[1]
                ds.attrs["t0"] = regular[0]


_WRITERS = {
    "csv": _write_csv,
    "tdms": _write_tdms,
    "mf4": _write_mf4,
    "mat": _write_mat,
    "h5": _write_h5,
}


def write_record(record: SyntheticRecord, path: str | Path, fmt: str | None = None) -> Path:
    """Write a synthetic record as CSV, TDMS, MDF4, MATLAB v5 or HDF5.

    Every format carries the same numbers: the values as the CSV text holds
    them (0.1 ms, 0.01 N, 0.1 Pa, 0.1 um; see :data:`CSV_NUMBER_FORMATS`),
    stored as float64; a dropout is an empty CSV cell and NaN elsewhere.
    Channel names and units are those of the CSV header (``p1 [kPa]`` ->
    channel ``p1``, unit ``kPa``); the truth is JSON text in file-level
    metadata. The layouts (docs/daq.md):

    - ``csv``: the truth as a ``# truth: {json}`` comment line on top (skipped
      by :func:`lvsim.measured.read_record`); the header carries the units.
    - ``tdms`` (nptdms): group ``record``, one channel per signal, unit in
      ``unit_string``; a regular time axis as waveform properties
      ``wf_start_offset`` / ``wf_increment`` [s], an irregular one (jitter) as
      a channel ``time`` [s]; truth in the file property ``truth``.
    - ``mf4`` (asammdf, MDF 4.10): one signal per channel with the time stamps
      as master [s] and its unit; truth in the header comment.
    - ``mat`` (scipy.io, v5): a struct per channel with fields ``values``,
      ``unit`` and ``rate`` [Hz] + ``t0`` [s] (regular) or ``time`` [s]
      (irregular); truth in the char variable ``truth``.
    - ``h5`` (h5py): a root dataset per channel with attribute ``unit`` and
      ``rate`` [Hz] + ``t0`` [s] (regular), or a root dataset ``time`` [s]
      (irregular); truth in the root attribute ``truth``.

    Parameters
    ----------
    record : SyntheticRecord
    path : str or Path
        Output file; its folder is created. Written to a temporary file first
        and renamed, so a failed write leaves no partial file.
    fmt : str, optional
        One of :data:`FORMATS`; default from the suffix (:func:`format_for_path`).

    Returns
    -------
    Path

    Raises
    ------
    SynthFormatError
        Unknown ``fmt``, or the library for it is not installed (names
        ``pip install 'lvsim[daq]'``).
    """
    p = Path(path)
    name = format_for_path(p) if fmt is None else check_format(fmt)
    writer = _WRITERS[name]
    p.parent.mkdir(parents=True, exist_ok=True)
    tmp = _temp_path(p)
    try:
        writer(record, tmp)
        tmp.replace(p)
    finally:
        if tmp.exists():
            tmp.unlink()
    return p


def _sniff(path: Path) -> str:
    """``csv``, ``tdms``, ``mf4``, ``mat`` or ``h5`` from the first bytes of a file
    (:func:`lvsim.measured.daq.sniff_format`; text and anything else count as CSV)."""
    from lvsim.measured.daq import sniff_format

    fmt = sniff_format(path)
    return fmt if fmt in ("tdms", "mf4", "mat", "h5") else "csv"


def _binary_truth(path: Path, fmt: str) -> str | None:
    if fmt == "tdms":
        nptdms = _require("nptdms", "tdms")
        with nptdms.TdmsFile.open(str(path)) as f:
            return f.properties.get("truth")
    if fmt == "mf4":
        asammdf = _require("asammdf", "mf4")
        mdf = asammdf.MDF(str(path))
        try:
            return mdf.header.description or None
        finally:
            mdf.close()
    if fmt == "mat":
        from scipy.io import loadmat

        v = loadmat(str(path), variable_names=["truth"]).get("truth")
        return None if v is None else str(np.asarray(v).ravel()[0])
    h5py = _require("h5py", "h5")
    with h5py.File(path, "r") as fh:
        v = fh.attrs.get("truth")
        return v.decode() if isinstance(v, bytes) else v


def read_truth(path: str | Path) -> dict[str, Any]:
    """The truth stored in a synthetic record written by :func:`write_record`.

    The format is found from the file's first bytes: the CSV's ``# truth:``
    comment line, the TDMS file property ``truth``, the MDF4 header comment,
    the MAT char variable ``truth`` or the HDF5 root attribute ``truth``.

    Raises
    ------
    ValueError
        If the file holds no truth; not a synthetic lvsim record.
    """
    p = Path(path)
    fmt = _sniff(p)
    if fmt != "csv":
        text = _binary_truth(p, fmt)
        if text:
            return json.loads(text)
        raise ValueError(f"{path}: no 'truth' metadata; not a synthetic lvsim record")
    with open(p, encoding="utf-8") as fh:
        for line in fh:
            if line.startswith("# truth: "):
                return json.loads(line[len("# truth: ") :])
            if not line.startswith("#"):
                break
    raise ValueError(f"{path}: no '# truth:' line; not a synthetic lvsim record")
