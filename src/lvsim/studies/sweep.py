"""Case tables and sweeps: seed Table 3, random-rod Monte Carlo, case lists from CSV.

A sweep simulates the stationary lateral-force test (:class:`lvsim.LateralLoadTest`)
for every row of a case table and collects one summary row per case::

    cases (DataFrame) -> chunks -> workers (local processes or Dask) -> parts -> table

Every case has the same loading (:class:`SweepSettings`): the default pattern
(MODEL.md section 8) scaled to the case's peak force, or with ``rate`` a
constant-rate ramp to the peak and back (MODEL.md section 12). Rod offsets are
e_i at the lever tip, e > 0 a longer rod that holds its corner higher.

Case tables
    :func:`table3_cases` (the 11 conditions of MODEL.md section 9),
    :func:`random_cases` (rod offsets drawn uniformly within +-4.9 mm) and
    :func:`read_cases_csv` (``case,e1_mm,e2_mm,e3_mm,e4_mm`` with an optional
    ``peak_force_n``, an optional text ``label`` and any vehicle parameter
    override columns named by their dotted names, e.g. ``sub_tank.volume``).

Execution
    :func:`run_sweep` splits the cases into chunks. Each chunk is one task: a
    local worker process (default: all cores) or a task on an existing Dask
    distributed cluster (``scheduler="tcp://host:port"``). Every case is
    simulated on its own, so the results do not depend on the number of
    workers or on the chunking. When an output folder is given, each finished
    chunk is written at once to its own Parquet part, atomically (a temporary
    file renamed into place), so a killed sweep loses only the chunks in
    flight; ``resume=True`` recomputes only the cases that have no part.

Failures
    A case whose simulation fails is recorded with ``status = "failed"`` and
    the reason in ``message``, and the sweep goes on. A chunk lost as a whole
    (a worker process killed, a Dask task erred) is reported the same way but
    not written to a part, so a later ``resume`` computes it again.

Compile cost
    The compiled core (numba, ``cache=True``) is compiled or loaded from its
    cache once per process. Local workers are forked from the parent after it
    has warmed the core up, so they start compiled; Dask workers compile (or
    load the cache) once on their first chunk and keep it for all later
    chunks. Chunks hold up to 50 cases (about 2 s of work), small enough that
    a killed sweep loses little and large enough that task overhead is
    negligible.
"""

from __future__ import annotations

import dataclasses
import hashlib
import io
import json
import math
import multiprocessing
import os
import signal
import threading
import time
from collections.abc import Iterator, Mapping, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from lvsim.analysis import correlation_summary, rod_angles_deg, rod_indicators
from lvsim.errors import SweepError, SweepRunError
from lvsim.limits import MAX_CASES, check_file_size, plain
from lvsim.model.params import Vehicle, VehicleError
from lvsim.model.rods import validate_rods
from lvsim.scenarios.lateral_test import LateralLoadTest, ScenarioError
from lvsim.scenarios.simulation import SimulationError, SolverOptions, simulate

__all__ = [
    "OUTPUT_COLUMNS",
    "ROD_COLUMNS",
    "ROD_LIMIT_MM",
    "TABLE3",
    "SweepError",
    "SweepResult",
    "SweepRunError",
    "SweepSettings",
    "available_cores",
    "correlation_of",
    "random_cases",
    "read_cases_csv",
    "run_sweep",
    "simulate_case",
    "table3_cases",
    "validate_cases",
]

ROD_COLUMNS = ("e1_mm", "e2_mm", "e3_mm", "e4_mm")
"""Rod offset columns of a case table: e_1..e_4 at the lever tip [mm]."""

ROD_LIMIT_MM = 4.9
"""Half width of the random rod offsets [mm]: the seed's +-4.9 mm, inside the 5 mm dead zone."""

TABLE3: tuple[tuple[int, float, float, float, float, str], ...] = (
    (1, 0.0, 0.0, 0.0, 0.0, "nominal"),
    (2, 4.9, 0.0, 0.0, 0.0, "one rod longer"),
    (3, -4.9, 0.0, 0.0, 0.0, "one rod shorter"),
    (4, 0.0, 4.9, 0.0, 0.0, "one rod longer, right"),
    (5, 4.9, 4.9, 0.0, 0.0, "front/rear difference"),
    (6, 4.9, 4.9, 4.9, 4.9, "all longer"),
    (7, -4.9, -4.9, -4.9, -4.9, "all shorter"),
    (8, 4.9, 0.0, 0.0, 4.9, "diagonal 1-4 longer"),
    (9, 0.0, 4.9, 4.9, 0.0, "diagonal 2-3 longer"),
    (10, 4.9, 0.0, 4.9, 0.0, "left longer"),
    (11, 4.9, -4.9, -4.9, 4.9, "strong diagonal"),
)
"""The 11 rod-length conditions (seed Table 3 as reconstructed in MODEL.md section 9):
``(no., e1, e2, e3, e4 [mm], kind)``."""

OUTPUT_COLUMNS = (
    "e_lr_deg",
    "e_diag_deg",
    "dp_start_pa_1",
    "dp_start_pa_2",
    "dp_peak_pa_1",
    "dp_peak_pa_2",
    "dp_end_pa_1",
    "dp_end_pa_2",
    "variation_pa_1",
    "variation_pa_2",
    "variation_warp_pa",
    "variation_roll_pa",
    "max_roll_deg",
    "max_lateral_mm",
    "valve_openings",
    "air_from_main_tank_kg",
    "imbalance_end_max",
    "max_unloading_1",
    "max_unloading_2",
    "status",
    "message",
)
"""Columns a sweep adds to the inputs of each case (pressures [Pa], angles [deg]).

``variation_warp_pa`` = (var_1 - var_2)/2 is the diagonal part of the variation
(opposite on the two bogies: an internal force that unloads wheels) and
``variation_roll_pa`` = (var_1 + var_2)/2 the part with the same sign on both
(:func:`lvsim.output.results.warp_and_roll`). ``e_lr_deg``, ``e_diag_deg`` come from the
rod offsets (e > 0: longer rod, holds its corner higher). ``imbalance_end_max`` is
the worst axle's wheel load imbalance max |Q_L - Q_R|/(Q_L + Q_R) at the end of
the run and ``max_unloading_1/2`` the largest dQ/Q0 of each bogie's wheels over
the run [-] (the summary's ``wheel_imbalance_end``, ``max_unloading``)."""

_FLOAT_OUTPUTS = tuple(
    c for c in OUTPUT_COLUMNS if c not in ("valve_openings", "status", "message")
)
_MAX_CHUNK = 50
_PARTS = "parts"
_MANIFEST = "sweep.json"
#: What a sweep writes into its output folder (the lvsim output manifest lists these).
SWEEP_OUTPUTS = ("cases.parquet", "correlation.json", _MANIFEST, _PARTS)


# ----------------------------------------------------------------------------- settings
@dataclass(frozen=True)
class SweepSettings:
    """What every case of a sweep shares.

    Parameters
    ----------
    peak_force : float, default 20e3
        Peak lateral force for cases without their own ``peak_force_n`` [N];
        negative pushes right.
    duration : float, optional
        Simulated time of each case [s]. Default 200 s; with ``rate``, the end
        of each case's constant-rate pattern (which depends on its peak force).
    end_window : float, default 10.0
        Window of the end mean of dP [s].
    options : SolverOptions
        Integrator settings (the defaults of ``lvsim run``).
    rate : float, optional
        Load every case to its peak force and back at this constant rate
        [N/s], > 0 (``LateralLoadTest(rate=...)``: 10 s at rest, ramp, 75 s
        hold, ramp, 85 s at rest). Default: the 20 kN pattern of MODEL.md
        section 8 scaled to the peak (fixed 15 s ramps).
    """

    peak_force: float = 20e3
    duration: float | None = None
    end_window: float = 10.0
    options: SolverOptions = field(default_factory=SolverOptions)
    rate: float | None = None

    def __post_init__(self) -> None:
        if self.duration is None and self.rate is None:
            object.__setattr__(self, "duration", 200.0)
        for name in ("peak_force", "duration", "end_window", "rate"):
            value = getattr(self, name)
            if value is None and name in ("duration", "rate"):
                continue
            if (
                isinstance(value, bool)
                or not isinstance(value, int | float)
                or not math.isfinite(value)
            ):
                raise SweepError(f"{name} = {plain(value)}: must be a finite number")
            object.__setattr__(self, name, float(value))
        if self.rate is not None and self.rate <= 0.0:
            raise SweepError(f"rate = {self.rate:g} N/s: the loading rate must be > 0")
        # The scenario checks duration and end_window with named messages.
        try:
            LateralLoadTest(
                peak_force=self.peak_force,
                duration=self.duration,
                end_window=self.end_window,
                rate=self.rate,
            )
        except ScenarioError as exc:
            raise SweepError(str(exc)) from None

    def scenario(self, peak_force: float) -> LateralLoadTest:
        """The stationary test of one case with peak force ``peak_force`` [N]."""
        return LateralLoadTest(
            peak_force=float(peak_force),
            duration=self.duration,
            end_window=self.end_window,
            rate=self.rate,
        )

    def to_dict(self) -> dict[str, Any]:
        """The settings as JSON-able data (``sweep.json``); ``rate_n_per_s`` None: no rate."""
        return {
            "peak_force_n": self.peak_force,
            "duration_s": self.duration,
            "end_window_s": self.end_window,
            "solver": asdict(self.options),
            "rate_n_per_s": self.rate,
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> SweepSettings:
        """Settings from :meth:`to_dict` data (``rate_n_per_s`` may be absent)."""
        return cls(
            peak_force=data["peak_force_n"],
            duration=data["duration_s"],
            end_window=data["end_window_s"],
            options=SolverOptions(**data["solver"]),
            rate=data.get("rate_n_per_s"),
        )


# ----------------------------------------------------------------------------- case tables
def table3_cases() -> pd.DataFrame:
    """The 11 rod-length conditions of MODEL.md section 9 as a case table.

    Returns
    -------
    DataFrame
        Columns ``case`` (1..11), ``label`` (the kind of offset) and
        ``e1_mm``..``e4_mm`` [mm].
    """
    rows = [
        {"case": no, "label": kind, **dict(zip(ROD_COLUMNS, (e1, e2, e3, e4), strict=True))}
        for no, e1, e2, e3, e4, kind in TABLE3
    ]
    return validate_cases(pd.DataFrame(rows))


def random_cases(n: int, seed: int = 0, limit_mm: float = ROD_LIMIT_MM) -> pd.DataFrame:
    """Rod offsets drawn independently and uniformly within +-``limit_mm``.

    The draws come from one ``numpy.random.default_rng(seed)`` stream filled
    row by row, so they depend on the seed only (never on workers or chunks),
    and the first k cases of ``random_cases(n, seed)`` are the cases of
    ``random_cases(k, seed)``.

    Parameters
    ----------
    n : int
        Number of cases (>= 1).
    seed : int, default 0
        Seed of the generator (>= 0).
    limit_mm : float, default 4.9
        Half width of the uniform distribution [mm].

    Returns
    -------
    DataFrame
        Columns ``case`` (1..n) and ``e1_mm``..``e4_mm`` [mm].
    """
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 1:
        raise SweepError(f"number of random cases = {plain(n)}: must be an integer >= 1")
    if n > MAX_CASES:
        raise SweepError(f"number of random cases = {plain(n)}: at most {MAX_CASES}")
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise SweepError(f"seed = {plain(seed)}: must be an integer >= 0")
    if not math.isfinite(limit_mm) or not 0.0 < limit_mm <= 100.0:
        raise SweepError(f"limit_mm = {plain(limit_mm)}: must be within (0, 100] mm")
    rng = np.random.default_rng(int(seed))
    draws = rng.uniform(-limit_mm, limit_mm, size=(int(n), 4))
    table = pd.DataFrame(draws, columns=list(ROD_COLUMNS))
    table.insert(0, "case", np.arange(1, int(n) + 1, dtype=np.int64))
    return validate_cases(table)


def read_cases_csv(path: str | Path) -> pd.DataFrame:
    """Read a case list: ``case,e1_mm,e2_mm,e3_mm,e4_mm`` plus optional columns.

    Optional columns: ``peak_force_n`` [N], ``label`` (free text), and any
    vehicle parameter by its dotted name (``lvsim params`` lists them), whose
    value overrides the sweep's vehicle for that case (SI units). An empty
    cell means "not overridden".
    """
    path = Path(path)
    if not path.is_file():
        raise SweepError(f"case file not found: {path}")
    check_file_size(path, "case file", SweepError)
    try:
        with open(path, encoding="utf-8-sig") as fh:
            n_lines = sum(1 for line in fh if line.strip())
    except UnicodeDecodeError:
        raise SweepError(f"case file {path} is not UTF-8 text") from None
    except OSError as exc:
        raise SweepError(f"case file {path}: cannot read it ({exc.strerror or exc})") from None
    if n_lines - 1 > MAX_CASES:
        raise SweepError(f"{path}: {n_lines - 1} rows; a case list has at most {MAX_CASES} cases")
    try:
        table = pd.read_csv(path, skipinitialspace=True, comment="#", encoding="utf-8-sig")
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
        reason = " ".join(str(exc).split())
        raise SweepError(f"{path}: cannot read the case list: {reason}") from None
    table.columns = [str(c).strip() for c in table.columns]
    try:
        return validate_cases(table)
    except SweepError as exc:
        raise SweepError(f"{path}: {exc}") from None


def _override_columns(columns: Sequence[str]) -> list[str]:
    known = Vehicle.numeric_fields()
    return [c for c in columns if c in known]


def validate_cases(cases: pd.DataFrame, vehicle: Vehicle | None = None) -> pd.DataFrame:
    """Check a case table and return a normalised copy.

    Parameters
    ----------
    cases : DataFrame
        ``case`` (unique ids), ``e1_mm``..``e4_mm`` [mm], and optionally
        ``peak_force_n`` [N], ``label`` and vehicle override columns.
    vehicle : Vehicle, optional
        When given, every distinct set of overrides is applied to it and
        validated, so that an impossible value is reported now, naming the
        case and the field, rather than as a failed case.

    Returns
    -------
    DataFrame
        Columns in the order ``case, [label], e1_mm..e4_mm, [peak_force_n],
        [overrides...]``; rods and numbers as float64; ``case`` as int64 when
        every id is an integer, else as text.
    """
    if not isinstance(cases, pd.DataFrame):
        raise SweepError(f"cases must be a pandas DataFrame, got {type(cases).__name__}")
    if len(cases) == 0:
        raise SweepError("the case table has no rows")
    if len(cases) > MAX_CASES:
        raise SweepError(f"the case table has {len(cases)} rows; at most {MAX_CASES} cases")
    columns = [str(c) for c in cases.columns]
    if len(set(columns)) != len(columns):
        dup = sorted({c for c in columns if columns.count(c) > 1})
        raise SweepError(f"duplicate columns in the case table: {', '.join(dup)}")
    missing = [c for c in ("case", *ROD_COLUMNS) if c not in columns]
    if missing:
        raise SweepError(
            f"the case table lacks the column(s) {', '.join(missing)}; expected "
            "case,e1_mm,e2_mm,e3_mm,e4_mm"
        )
    overrides = _override_columns(columns)
    allowed = {"case", "label", "peak_force_n", *ROD_COLUMNS, *overrides}
    unknown = [c for c in columns if c not in allowed]
    if unknown:
        raise SweepError(
            f"unknown column(s) {', '.join(repr(c) for c in unknown)} in the case table; allowed: "
            "case, e1_mm..e4_mm, peak_force_n, label and vehicle parameters by dotted name "
            "(see `lvsim params`)"
        )
    out = pd.DataFrame(index=pd.RangeIndex(len(cases)))
    ids = cases["case"].reset_index(drop=True)
    if ids.isna().any():
        raise SweepError(f"case id missing in row {int(np.flatnonzero(ids.isna())[0]) + 1}")
    out["case"] = _case_ids(ids)
    if out["case"].duplicated().any():
        dup = out["case"][out["case"].duplicated()].iloc[0]
        raise SweepError(f"case id {plain(dup)} appears more than once; case ids must be unique")
    if "label" in columns:
        out["label"] = cases["label"].reset_index(drop=True).fillna("").astype(str).to_numpy()
    for col in ROD_COLUMNS:
        out[col] = _numbers(cases[col], col, out["case"], allow_missing=False)
    rods = out[list(ROD_COLUMNS)].to_numpy(float)
    bad = np.flatnonzero(~np.all(np.abs(rods) <= 100.0, axis=1))
    if bad.size:
        try:
            validate_rods(rods[bad[0]])
        except ScenarioError as exc:
            raise SweepError(f"case {plain(out['case'].iloc[bad[0]])}: {exc}") from None
    if "peak_force_n" in columns:
        out["peak_force_n"] = _numbers(cases["peak_force_n"], "peak_force_n", out["case"])
    for col in overrides:
        out[col] = _numbers(cases[col], col, out["case"])
    if vehicle is not None and overrides:
        seen: set[tuple] = set()
        matrix = out[overrides].to_numpy(float)
        for row, case in enumerate(out["case"]):
            values = {k: float(v) for k, v in zip(overrides, matrix[row], strict=True) if v == v}
            key = tuple(sorted(values.items()))
            if key in seen:
                continue
            seen.add(key)
            try:
                vehicle.with_values(values)
            except VehicleError as exc:
                raise SweepError(f"case {plain(case)}: {exc}") from None
    return out


def _case_ids(ids: pd.Series) -> pd.Series:
    numeric = pd.to_numeric(ids, errors="coerce")
    if numeric.notna().all():
        values = numeric.to_numpy(float)
        if np.all(np.isfinite(values)) and np.all(values == np.round(values)):
            return pd.Series(values.astype(np.int64))
    return pd.Series(ids.astype(str).str.strip().to_numpy(dtype=object), dtype=object)


def _numbers(
    column: pd.Series, name: str, ids: pd.Series, allow_missing: bool = True
) -> np.ndarray:
    values = pd.to_numeric(column.reset_index(drop=True), errors="coerce").to_numpy(float)
    raw = column.reset_index(drop=True)
    for row in range(values.size):
        v = values[row]
        if math.isnan(v) and (allow_missing and pd.isna(raw.iloc[row])):
            continue
        if not math.isfinite(v):
            what = raw.iloc[row]
            raise SweepError(
                f"case {plain(ids.iloc[row])}: {name} = {plain(what)} is not a finite number"
            )
    return values


# ----------------------------------------------------------------------------- one case
def _outputs(summary: Mapping[str, Any]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key in ("dp_start_pa", "dp_peak_pa", "dp_end_pa", "variation_pa"):
        out[f"{key}_1"] = float(summary[key][0])
        out[f"{key}_2"] = float(summary[key][1])
    var = (out["variation_pa_1"], out["variation_pa_2"])
    out["variation_warp_pa"] = float(summary.get("variation_warp_pa", 0.5 * (var[0] - var[1])))
    out["variation_roll_pa"] = float(summary.get("variation_roll_pa", 0.5 * (var[0] + var[1])))
    out["max_roll_deg"] = float(summary["max_roll_deg"])
    out["max_lateral_mm"] = float(summary["max_lateral_mm"])
    out["valve_openings"] = int(sum(summary["valve_openings"]))
    out["air_from_main_tank_kg"] = float(summary["air_from_main_tank_kg"])
    out["imbalance_end_max"] = float(np.max(np.abs(summary["wheel_imbalance_end"])))
    out["max_unloading_1"] = float(summary["max_unloading"][0])
    out["max_unloading_2"] = float(summary["max_unloading"][1])
    return out


def simulate_case(
    vehicle: Vehicle,
    rods_mm: Sequence[float],
    peak_force: float,
    settings: SweepSettings | None = None,
) -> dict[str, Any]:
    """Simulate one case and return its output columns (:data:`OUTPUT_COLUMNS`).

    Never raises for a failed simulation: the row then has ``status = "failed"``,
    the reason in ``message`` and NaN outputs (the rod indicators are still
    given, they depend on the inputs only).

    Parameters
    ----------
    vehicle : Vehicle
    rods_mm : 4 floats
        Rod offsets e_1..e_4 at the lever tip [mm].
    peak_force : float
        Peak lateral force [N].
    settings : SweepSettings, optional
        Duration, end window, loading rate and solver options.
    """
    settings = settings if settings is not None else SweepSettings()
    rods = tuple(float(r) for r in rods_mm)
    row = _failed_row(rods, vehicle.leveling_valve.lever_length, "")
    try:
        scenario = settings.scenario(peak_force)
        # a case keeps only its summary, which comes from the solver's own steps
        # (Result.on_solution): no time series is sampled
        options = dataclasses.replace(
            settings.options,
            output_step=min(1e3, max(settings.options.output_step, scenario.duration)),
        )
        result = simulate(vehicle, scenario, rods, options)
        row.update(_outputs(result.summary()))
        row["status"], row["message"] = "ok", ""
    except SimulationError as exc:
        row["status"], row["message"] = "failed", str(exc)
    except Exception as exc:  # a sweep records every failure and goes on
        row["status"], row["message"] = "failed", f"{type(exc).__name__}: {exc}"
    return row


def _failed_row(rods_mm: Sequence[float], lever_length: float, message: str) -> dict[str, Any]:
    """Output columns of a case without results: NaN outputs, the rod indicators kept."""
    e_lr, e_diag = rod_indicators(rod_angles_deg(rods_mm, lever_length))
    row: dict[str, Any] = {c: math.nan for c in _FLOAT_OUTPUTS}
    row.update(e_lr_deg=float(e_lr), e_diag_deg=float(e_diag), valve_openings=None)
    row.update(status="failed", message=message)
    return row


def _case_peak(case: Mapping[str, Any], settings: SweepSettings) -> float:
    peak = case.get("peak_force_n", math.nan)
    return settings.peak_force if peak is None or math.isnan(peak) else float(peak)


def _run_chunk(task: Mapping[str, Any]) -> pd.DataFrame:
    """Simulate the cases of one chunk (runs in a worker; must stay importable)."""
    base = Vehicle.from_dict(task["vehicle"])
    settings = SweepSettings.from_dict(task["settings"])
    overrides: list[str] = task["overrides"]
    cache: dict[tuple, Vehicle | str] = {}
    rows = []
    for case in task["cases"]:
        values = {k: case[k] for k in overrides if not math.isnan(case[k])}
        key = tuple(sorted(values.items()))
        if key not in cache:
            try:
                cache[key] = base.with_values(values) if values else base
            except VehicleError as exc:
                cache[key] = str(exc)
        veh = cache[key]
        peak = _case_peak(case, settings)
        rods = [case[c] for c in ROD_COLUMNS]
        if isinstance(veh, str):
            lever = base.leveling_valve.lever_length
            row = _failed_row(rods, lever, f"invalid vehicle: {veh}")
        else:
            row = simulate_case(veh, rods, peak, settings)
        rows.append({**case, "peak_force_n": peak, **row})
    return _frame(rows, task["input_columns"])


def _frame(rows: list[dict[str, Any]], input_columns: Sequence[str]) -> pd.DataFrame:
    """Rows -> a table with fixed column order and dtypes (identical on every path)."""
    table = pd.DataFrame(rows, columns=[*input_columns, *OUTPUT_COLUMNS])
    return _normalise(table, input_columns)


def _normalise(table: pd.DataFrame, input_columns: Sequence[str]) -> pd.DataFrame:
    table = table.loc[:, [*input_columns, *OUTPUT_COLUMNS]].reset_index(drop=True)
    for col in table.columns:
        if col == "case":
            if not pd.api.types.is_integer_dtype(table[col]):
                table[col] = table[col].astype(str).to_numpy(dtype=object)
        elif col in ("label", "status", "message"):
            table[col] = table[col].fillna("").astype(str).to_numpy(dtype=object)
        elif col == "valve_openings":
            table[col] = table[col].astype("Int64")
        else:
            table[col] = table[col].astype(np.float64)
    return table


def _warm_up() -> None:
    """Compile (or load from the cache) the simulation core in this process."""
    simulate(
        Vehicle.default(),
        LateralLoadTest(peak_force=1e3, duration=2.0, end_window=1.0),
        (0.0, 0.0, 0.0, 0.0),
    )


def _worker_init(parent_pid: int) -> None:
    """Local worker set-up: leave Ctrl-C to the parent, exit if the parent dies."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)

    def watch() -> None:
        while True:
            if os.getppid() != parent_pid:
                os._exit(1)
            time.sleep(0.5)

    threading.Thread(target=watch, daemon=True, name="lvsim-parent-watch").start()


# ----------------------------------------------------------------------------- results
@dataclass(frozen=True)
class SweepResult:
    """Outcome of :func:`run_sweep`.

    Attributes
    ----------
    table : DataFrame
        One row per case, in the order of the case table: the inputs, then
        :data:`OUTPUT_COLUMNS` (pressures [Pa], angles [deg]).
    correlation : dict
        The ``correlation.json`` summary over the cases with status ``ok``
        (:func:`lvsim.analysis.correlation_summary`).
    out_dir : Path or None
        Folder holding ``cases.parquet``, ``correlation.json``, ``sweep.json``
        and ``parts/``.
    n_computed : int
        Cases simulated by this call (the others came from existing parts).
    wall_time_s : float
        Wall time of this call [s].
    """

    table: pd.DataFrame
    correlation: dict
    out_dir: Path | None
    n_computed: int
    wall_time_s: float

    @property
    def n_failed(self) -> int:
        """Number of cases with status ``failed``."""
        return int((self.table["status"] != "ok").sum())

    def _repr_html_(self) -> str:
        """Summary table for a notebook, from the stored table (no case is run again)."""
        from lvsim.output.report import repr_html

        t = self.table
        ok = t[t["status"] == "ok"]
        n_failed = len(t) - len(ok)

        def pair(key: str, scale: float = 1.0, spec: str = "+.3f") -> str:
            vals = [self.correlation.get(f"bogie_{b}", {}).get(key) for b in (1, 2)]
            return " / ".join("n/a" if v is None else format(v * scale, spec) for v in vals)

        rows = [
            {
                "quantity": "cases",
                "value": f"{len(ok)} ok of {len(t)}",
                "verdict": "OK" if n_failed == 0 else f"{n_failed} failed",
            },
            {
                "quantity": "computed by this call",
                "value": f"{self.n_computed} in {self.wall_time_s:.1f} s",
            },
            {"quantity": "r(variation, e_diag), bogie 1 / 2", "value": pair("r_e_diag")},
            {"quantity": "r(variation, e_LR), bogie 1 / 2", "value": pair("r_e_lr")},
            {
                "quantity": "slope against e_diag, bogie 1 / 2 [kPa/deg]",
                "value": pair("slope_pa_per_deg", 1e-3, "+.2f"),
            },
        ]
        if len(ok):
            for b in (1, 2):
                v = ok[f"variation_pa_{b}"].to_numpy(float) * 1e-3
                rows.append(
                    {
                        "quantity": f"variation, bogie {b} [kPa]",
                        "value": f"{np.nanmin(v):+.2f} .. {np.nanmax(v):+.2f}",
                    }
                )
            if "imbalance_end_max" in ok:
                worst = float(np.nanmax(ok["imbalance_end_max"].to_numpy(float)))
                rows.append(
                    {"quantity": "worst axle imbalance at the end", "value": f"{worst:.2%}"}
                )
            if "max_unloading_1" in ok:
                unl = ok[["max_unloading_1", "max_unloading_2"]].to_numpy(float)
                rows.append({"quantity": "max dQ/Q0", "value": f"{np.nanmax(unl):.3f}"})
        for row in rows:
            row.setdefault("verdict", "")
        note = "res.table: one row per case; res.correlation: the correlation.json dict."
        if n_failed:
            first = t[t["status"] != "ok"].iloc[0]
            note = f"first failure: case {first['case']}: {first['message']}. " + note
        where = f" in {self.out_dir}" if self.out_dir is not None else ""
        return repr_html(f"lvsim SweepResult: {len(t)} cases{where}", rows, note=note)


def correlation_of(table: pd.DataFrame) -> dict:
    """``correlation.json`` summary of a sweep table (cases with status ``ok`` only)."""
    ok = table[table["status"] == "ok"] if "status" in table else table
    return correlation_summary(
        ok["e_lr_deg"].to_numpy(float),
        ok["e_diag_deg"].to_numpy(float),
        ok["variation_pa_1"].to_numpy(float),
        ok["variation_pa_2"].to_numpy(float),
    )


# ----------------------------------------------------------------------------- files
def _atomic_write_bytes(path: Path, data: bytes) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with open(tmp, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except OSError as exc:  # disk full, no permission: no stray file, the file's name
        tmp.unlink(missing_ok=True)
        if exc.filename is None or Path(os.fsdecode(exc.filename)) == tmp:
            raise OSError(exc.errno, exc.strerror or str(exc), str(path)) from exc
        raise
    except BaseException:  # interrupted: no stray temporary file
        tmp.unlink(missing_ok=True)
        raise


def _atomic_write_parquet(path: Path, table: pd.DataFrame) -> None:
    buf = io.BytesIO()
    table.to_parquet(buf, index=False)
    _atomic_write_bytes(path, buf.getvalue())


def _atomic_write_json(path: Path, data: Any) -> None:
    _atomic_write_bytes(path, (json.dumps(data, indent=2) + "\n").encode("utf-8"))


def _cases_digest(cases: pd.DataFrame) -> str:
    h = hashlib.sha256()
    h.update(json.dumps([str(c) for c in cases.columns]).encode())
    h.update(json.dumps([str(t) for t in cases.dtypes]).encode())
    h.update(pd.util.hash_pandas_object(cases, index=False).to_numpy().tobytes())
    return h.hexdigest()


def _manifest(cases: pd.DataFrame, vehicle: Vehicle, settings: SweepSettings) -> dict[str, Any]:
    from lvsim._version import __version__

    return {
        "lvsim_version": __version__,
        "n_cases": len(cases),
        "cases_sha256": _cases_digest(cases),
        "vehicle_name": vehicle.name,
        "vehicle": vehicle.to_dict(),
        "settings": settings.to_dict(),
    }


def _part_name(first_row: int, n: int) -> str:
    return f"part-{first_row:08d}-{n:05d}.parquet"


def _prepare_out(
    out: Path, manifest: dict[str, Any], resume: bool, overwrite: bool
) -> dict[Any, pd.DataFrame]:
    """Make the folder ready; return the finished parts (``name -> table``) to keep."""
    parts_dir = out / _PARTS
    out.mkdir(parents=True, exist_ok=True)
    old_manifest = out / _MANIFEST
    has_old = old_manifest.exists() or (parts_dir.exists() and any(parts_dir.iterdir()))
    if has_old and not (resume or overwrite):
        raise SweepError(
            f"{out} already holds a sweep; pass --resume to continue it, --overwrite to "
            "start it again, or choose another --out"
        )
    if has_old and overwrite and not resume:
        for p in parts_dir.glob("*") if parts_dir.exists() else []:
            p.unlink()
        for name in ("cases.parquet", "correlation.json", _MANIFEST):
            (out / name).unlink(missing_ok=True)
    parts_dir.mkdir(exist_ok=True)
    kept: dict[Any, pd.DataFrame] = {}
    if resume and has_old and not old_manifest.exists():
        raise SweepError(f"--resume: {out} has sweep parts but no {_MANIFEST}; use --overwrite")
    if resume and old_manifest.exists():
        try:
            previous = json.loads(old_manifest.read_text(encoding="utf-8"))
        except (OSError, json.JSONDecodeError) as exc:
            raise SweepError(f"{old_manifest}: unreadable ({exc}); use --overwrite") from None
        for key, what in (
            ("cases_sha256", "case table"),
            ("vehicle", "vehicle"),
            ("settings", "settings (peak force, loading rate, duration, end window, solver)"),
            ("lvsim_version", "lvsim version"),
        ):
            if previous.get(key) != manifest[key]:
                raise SweepError(
                    f"--resume: the sweep in {out} was made with another {what}; rerun it "
                    "with the same inputs, or use --overwrite"
                )
    for tmp in parts_dir.glob(".*.tmp"):
        tmp.unlink(missing_ok=True)
    if resume:
        for part in sorted(parts_dir.glob("part-*.parquet")):
            try:
                kept[part.name] = pd.read_parquet(part)
            except Exception:  # a damaged part is recomputed
                part.unlink(missing_ok=True)
    _atomic_write_json(out / _MANIFEST, manifest)
    return kept


# ----------------------------------------------------------------------------- execution
def _chunks(rows: Sequence[int], size: int) -> Iterator[list[int]]:
    for i in range(0, len(rows), size):
        yield list(rows[i : i + size])


def available_cores() -> int:
    """Cores this process may run on (its CPU affinity), at least 1."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):  # not on Linux
        return max(1, os.cpu_count() or 1)


def _default_chunk_size(n_todo: int, n_workers: int) -> int:
    return max(1, min(_MAX_CHUNK, math.ceil(n_todo / (4 * max(1, n_workers)))))


class _Progress:
    """A rich progress bar on stderr (cases done, rate, elapsed, time left), or nothing."""

    def __init__(self, enabled: bool, total: int, done: int, description: str) -> None:
        self._bar = None
        if not enabled:
            return
        from rich.console import Console
        from rich.progress import (
            BarColumn,
            MofNCompleteColumn,
            Progress,
            ProgressColumn,
            TextColumn,
            TimeElapsedColumn,
            TimeRemainingColumn,
        )
        from rich.text import Text

        class RateColumn(ProgressColumn):
            def render(self, task) -> Text:
                speed = task.finished_speed or task.speed
                return Text("-- cases/s" if speed is None else f"{speed:.1f} cases/s")

        self._bar = Progress(
            TextColumn("{task.description}"),
            BarColumn(),
            MofNCompleteColumn(),
            TextColumn("cases"),
            RateColumn(),
            TimeElapsedColumn(),
            TextColumn("left"),
            TimeRemainingColumn(),
            console=Console(stderr=True),
        )
        self._bar.start()
        self._task = self._bar.add_task(description, total=total, completed=done)

    def advance(self, n: int) -> None:
        if self._bar is not None:
            self._bar.advance(self._task, n)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.stop()


def _lost_chunk(
    task: Mapping[str, Any], exc: BaseException, settings: SweepSettings, base: Vehicle
) -> pd.DataFrame:
    """Rows for a chunk that could not run at all (not written to a part: resume retries)."""
    reason = f"chunk not computed: {type(exc).__name__}: {exc}; rerun with --resume"
    lever = base.leveling_valve.lever_length
    rows = []
    for case in task["cases"]:
        rods = [case[c] for c in ROD_COLUMNS]
        row = _failed_row(rods, lever, reason)
        rows.append({**case, "peak_force_n": _case_peak(case, settings), **row})
    return _frame(rows, task["input_columns"])


def _fork_context() -> multiprocessing.context.BaseContext:
    methods = multiprocessing.get_all_start_methods()
    return multiprocessing.get_context("fork" if "fork" in methods else "spawn")


def _run_local(tasks, n_workers, on_done, on_lost) -> None:
    if n_workers == 1 or len(tasks) == 1:
        for task in tasks:
            on_done(task, _run_chunk(task))
        return
    executor = ProcessPoolExecutor(
        max_workers=min(n_workers, len(tasks)),
        mp_context=_fork_context(),
        initializer=_worker_init,
        initargs=(os.getpid(),),
    )
    try:
        pending: dict[Future, dict] = {executor.submit(_run_chunk, t): t for t in tasks}
        while pending:
            done, _ = wait(pending, return_when=FIRST_COMPLETED)
            for fut in done:
                task = pending.pop(fut)
                try:
                    table = fut.result()
                except Exception as exc:  # worker died, pool broken, ...
                    on_lost(task, exc)
                else:
                    on_done(task, table)
    except BaseException:
        executor.shutdown(wait=False, cancel_futures=True)
        raise
    executor.shutdown(wait=True)


def _connect(scheduler: Any) -> tuple[Any, bool]:
    """A Dask client for ``scheduler`` (an address or a client) and whether we own it."""
    try:
        from distributed import Client
    except ImportError:  # pragma: no cover - dask[distributed] is a dependency
        raise SweepRunError(
            "a Dask scheduler needs dask.distributed: pip install 'dask[distributed]'"
        ) from None
    if isinstance(scheduler, Client):
        return scheduler, False
    address = str(scheduler)
    if "://" not in address or not address.split("://", 1)[1]:
        raise SweepError(f"--scheduler {address!r}: give the scheduler address as tcp://host:port")
    try:
        return Client(address, timeout="20s", set_as_default=False), True
    except (OSError, TimeoutError, ValueError) as exc:
        raise SweepRunError(f"cannot reach the Dask scheduler at {address}: {exc}") from None


def _run_dask(tasks, client, on_done, on_lost) -> None:
    from distributed import as_completed

    token = hashlib.sha256(f"{time.time_ns()}-{os.getpid()}".encode()).hexdigest()[:10]
    tasks_by_key = {}
    futures = []
    for task in tasks:
        key = f"lvsim-chunk-{token}-{task['first_row']}"
        futures.append(client.submit(_run_chunk, task, key=key, pure=False))
        tasks_by_key[key] = task
    for fut in as_completed(futures, loop=client.loop):
        task = tasks_by_key.pop(fut.key)
        try:
            table = fut.result()
        except Exception as exc:  # the task erred or its worker died too often
            on_lost(task, exc)
        else:
            on_done(task, table)
        fut.release()


def run_sweep(
    cases: pd.DataFrame,
    out_dir: str | Path | None = None,
    *,
    vehicle: Vehicle | None = None,
    settings: SweepSettings | None = None,
    workers: int | None = None,
    scheduler: Any = None,
    resume: bool = False,
    overwrite: bool = False,
    chunk_size: int | None = None,
    progress: bool = False,
    description: str = "sweep",
) -> SweepResult:
    """Simulate every case of a case table, in parallel, resumably.

    Parameters
    ----------
    cases : DataFrame
        Case table (:func:`table3_cases`, :func:`random_cases`,
        :func:`read_cases_csv` or any table that :func:`validate_cases` accepts).
    out_dir : str or Path, optional
        Folder for ``cases.parquet``, ``correlation.json``, ``sweep.json``
        (what was run, checked on resume) and ``parts/`` (one Parquet file per
        finished chunk). Without it nothing is written and nothing can be resumed.
    vehicle : Vehicle, optional
        Base vehicle (default: the built-in ``default``); override columns
        change it per case. Its name is recorded in ``sweep.json``
        (``vehicle_name``, beside the full ``vehicle``).
    settings : SweepSettings, optional
        Default peak force [N], loading rate [N/s] (``rate``: every case loads
        to its peak and back at that rate), duration [s], end window [s],
        solver options; recorded in ``sweep.json`` (``settings``).
    workers : int, optional
        Local worker processes; default all cores this process may use. 1
        runs in this process.
    scheduler : str or distributed.Client, optional
        Address ``tcp://host:port`` of a running Dask scheduler (or a client):
        run the chunks there instead. Its workers need lvsim installed.
    resume : bool, default False
        Keep the parts already in ``out_dir`` (which must come from the same
        cases, vehicle and settings) and compute only the missing cases.
    overwrite : bool, default False
        Discard an earlier sweep in ``out_dir``.
    chunk_size : int, optional
        Cases per task; default ``ceil(cases / (4 workers))``, at most 50.
    progress : bool, default False
        Show a progress bar (cases done, rate, time left) on stderr.
    description : str
        Label of the progress bar.

    Returns
    -------
    SweepResult
        ``.table`` (DataFrame, one row per case) and ``.correlation`` (dict).
    """
    t_start = time.perf_counter()
    vehicle = vehicle if vehicle is not None else Vehicle.default()
    settings = settings if settings is not None else SweepSettings()
    cases = validate_cases(cases, vehicle)
    if workers is not None and scheduler is not None:
        raise SweepError("give either workers (local processes) or scheduler (Dask), not both")
    if workers is not None and (
        isinstance(workers, bool) or int(workers) != workers or workers < 1
    ):
        raise SweepError(f"workers = {workers!r}: must be an integer >= 1")
    if chunk_size is not None and (
        isinstance(chunk_size, bool) or int(chunk_size) != chunk_size or chunk_size < 1
    ):
        raise SweepError(f"chunk_size = {chunk_size!r}: must be an integer >= 1")
    if resume and out_dir is None:
        raise SweepError("resume needs an output folder")
    client, own_client = _connect(scheduler) if scheduler is not None else (None, False)
    try:
        return _sweep(
            cases,
            out_dir,
            vehicle,
            settings,
            workers,
            client,
            resume,
            overwrite,
            chunk_size,
            progress,
            description,
            t_start,
        )
    finally:
        if own_client:
            client.close()


def _sweep(
    cases,
    out_dir,
    vehicle,
    settings,
    workers,
    client,
    resume,
    overwrite,
    chunk_size,
    progress,
    description,
    t_start,
) -> SweepResult:
    if client is not None:
        n_workers = max(1, sum(client.nthreads().values()))
    else:
        n_workers = int(workers or available_cores())
    input_columns = [*cases.columns]
    if "peak_force_n" not in input_columns:
        input_columns.insert(input_columns.index("e4_mm") + 1, "peak_force_n")
    overrides = _override_columns(cases.columns)

    out = Path(out_dir) if out_dir is not None else None
    finished: dict[str, pd.DataFrame] = {}
    if out is not None:
        finished = _prepare_out(out, _manifest(cases, vehicle, settings), resume, overwrite)
    done_ids: set = set()
    for part in finished.values():
        done_ids.update(part["case"].tolist())
    todo_rows = [i for i, c in enumerate(cases["case"]) if c not in done_ids]

    size = int(chunk_size) if chunk_size else _default_chunk_size(len(todo_rows), n_workers)
    vehicle_dict = vehicle.to_dict()
    settings_dict = settings.to_dict()
    records = cases.to_dict(orient="records")
    tasks = [
        {
            "first_row": rows[0],
            "vehicle": vehicle_dict,
            "settings": settings_dict,
            "overrides": overrides,
            "input_columns": input_columns,
            "cases": [_plain(records[r]) for r in rows],
        }
        for rows in _chunks(todo_rows, size)
    ]

    computed: list[pd.DataFrame] = []
    lost: list[pd.DataFrame] = []
    bar = _Progress(progress, len(cases), len(cases) - len(todo_rows), description)

    def on_done(task: Mapping[str, Any], table: pd.DataFrame) -> None:
        if out is not None:
            _atomic_write_parquet(
                out / _PARTS / _part_name(task["first_row"], len(task["cases"])), table
            )
        computed.append(table)
        bar.advance(len(task["cases"]))

    def on_lost(task: Mapping[str, Any], exc: BaseException) -> None:
        lost.append(_lost_chunk(task, exc, settings, vehicle))
        bar.advance(len(task["cases"]))

    try:
        if tasks:
            if client is not None:
                _run_dask(tasks, client, on_done, on_lost)
            else:
                _warm_up()
                _run_local(tasks, n_workers, on_done, on_lost)
    finally:
        bar.close()

    if out is not None:
        # Assemble from the files, so that a resumed and a fresh sweep give the same table.
        pieces = [pd.read_parquet(p) for p in sorted((out / _PARTS).glob("part-*.parquet"))]
    else:
        pieces = computed
    table = _assemble([*pieces, *lost], cases, input_columns)
    correlation = correlation_of(table)
    if out is not None:
        _atomic_write_parquet(out / "cases.parquet", table)
        _atomic_write_json(out / "correlation.json", correlation)
    return SweepResult(
        table=table,
        correlation=correlation,
        out_dir=out,
        n_computed=sum(len(t["cases"]) for t in tasks),
        wall_time_s=time.perf_counter() - t_start,
    )


def _plain(record: Mapping[str, Any]) -> dict[str, Any]:
    """A case record with plain Python scalars (cheap to pickle, JSON-able)."""
    out = {}
    for k, v in record.items():
        if isinstance(v, np.integer):
            v = int(v)
        elif isinstance(v, np.floating):
            v = float(v)
        out[k] = v
    return out


def _assemble(
    pieces: Sequence[pd.DataFrame], cases: pd.DataFrame, input_columns: Sequence[str]
) -> pd.DataFrame:
    if pieces:
        table = pd.concat([_normalise(p, input_columns) for p in pieces], ignore_index=True)
    else:
        table = _frame([], input_columns)
    order = {c: i for i, c in enumerate(cases["case"])}
    table = table[table["case"].isin(order.keys())]
    table = table.drop_duplicates(subset="case", keep="first")
    table = table.iloc[np.argsort([order[c] for c in table["case"]], kind="stable")]
    return _normalise(table, input_columns)
