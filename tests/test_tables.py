"""Tables as users write them (issue 26, items 2, 6 and 7).

- NaN and missing values in case tables, force patterns, records, routes and
  speed profiles are errors naming the file, the line (1-based, header counted)
  and the column, never a default; the record reader's documented dropout
  policy (short gaps interpolated) is stated in the notes with the lines.
- A European Excel export (semicolon, decimal comma, units line, ``sep=;``) is
  read by sniffing and through the mapping's ``delimiter``/``decimal``.
- Size bounds of records (rows, bytes) before parsing; FIFOs, devices and
  folders refused without blocking.
- A step load's "dP at peak" is taken over its hold, not at t = 0.
"""

from __future__ import annotations

import contextlib
import os
import signal
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

import lvsim
from lvsim.cli import app
from lvsim.errors import RecordError, ScenarioError, SweepError
from lvsim.limits import (
    MAX_RECORD_BYTES,
    MAX_RECORD_ROWS,
    read_regular_text,
)
from lvsim.measured import analyze_record, read_mapping, read_record
from lvsim.scenarios import ForcePattern, Route, read_speed_profile
from lvsim.scenarios.lateral_test import default_pattern
from lvsim.studies.sweep import read_cases_csv, validate_cases

runner = CliRunner()

HEADER = "case,e1_mm,e2_mm,e3_mm,e4_mm,peak_force_n"


def one_line(text: str) -> str:
    return " ".join(text.split())


def invoke(args: list[str]):
    res = runner.invoke(app, args)
    assert res.exception is None or isinstance(res.exception, SystemExit), res.exception
    return res.exit_code, one_line(res.output)


# ----------------------------------------------------------------------------- records
def record_frame(n: int = 1200, dt: float = 0.1, seed: int = 0) -> pd.DataFrame:
    """A noise-free stationary test in engineering units (rest, ramp, hold, unload, rest)."""
    rng = np.random.default_rng(seed)
    t = np.round(np.arange(n) * dt, 6)
    load = np.interp(t, [0, 20, 35, 70, 85, t[-1]], [0, 0, 1, 1, 0, 0])
    cols = {"time [s]": t, "force [kN]": np.round(20.0 * load, 4)}
    for k in range(1, 5):
        sign = 1.0 if k in (1, 3) else -1.0
        cols[f"p{k} [kPa]"] = np.round(400.0 + 3 * k + sign * 10.0 * load, 4)
    for k in range(1, 5):
        cols[f"lever{k} [mm]"] = np.round(0.2 * k + 6.0 * load + rng.uniform(-0.01, 0.01, n), 4)
    return pd.DataFrame(cols)


def european_text(df: pd.DataFrame, units_line: bool, sep_line: bool = False) -> str:
    """The frame as a German Excel export: ';', decimal comma, optional units line."""
    names = [c.split(" [")[0] for c in df.columns]
    units = [c.split(" [")[1].rstrip("]") for c in df.columns]
    lines = ["sep=;"] if sep_line else []
    lines.append(";".join(names if units_line else list(df.columns)))
    if units_line:
        lines.append(";".join(units))
    body = df.to_csv(index=False, header=False, sep=";", float_format="%.10g")
    lines += [row.replace(".", ",") for row in body.splitlines()]
    return "\r\n".join(lines) + "\r\n"


@pytest.mark.parametrize("units_line", [True, False])
@pytest.mark.parametrize("sep_line", [False, True])
def test_european_excel_export_is_read_by_sniffing_and_by_the_mapping(
    tmp_path, units_line, sep_line
):
    df = record_frame()
    reference = read_record(
        _write(tmp_path / "ref.csv", df.to_csv(index=False, float_format="%.10g"))
    )
    path = _write(tmp_path / "messung.csv", european_text(df, units_line, sep_line), "cp1252")
    sniffed = read_record(path)
    mapping = tmp_path / "map.toml"
    mapping.write_text('[record]\ndelimiter = ";"\ndecimal = ","\n', encoding="utf-8")
    mapped = read_record(path, mapping)
    for rec in (sniffed, mapped):
        # the same decimal texts with another mark: the same floats, bit for bit
        pd.testing.assert_frame_equal(rec.data, reference.data, check_exact=True)
    assert "decimal comma detected (delimiter ';')" in sniffed.notes
    if units_line:
        assert any(n.startswith("units taken from line") for n in sniffed.notes)


def test_european_export_through_the_cli(tmp_path):
    df = record_frame()
    path = _write(tmp_path / "messung.csv", european_text(df, units_line=True))
    code, out = invoke(["analyze", str(path), "--out", str(tmp_path / "out")])
    assert code == 0, out


def test_decimal_comma_with_a_comma_delimiter_is_refused(tmp_path):
    mapping = tmp_path / "map.toml"
    mapping.write_text('[record]\ndelimiter = ","\ndecimal = ","\n', encoding="utf-8")
    with pytest.raises(RecordError, match=r"delimiter and decimal are both ','"):
        read_mapping(mapping)
    mapping.write_text('[record]\ndecimal = "·"\n', encoding="utf-8")
    with pytest.raises(RecordError, match=r"decimal must be '\.' or ','"):
        read_mapping(mapping)


def test_a_first_data_row_is_not_taken_for_a_units_line(tmp_path):
    """The old message blamed the units line for the first row of decimal-comma numbers."""
    df = record_frame()
    text = european_text(df, units_line=False)
    path = _write(tmp_path / "m.csv", text)
    rec = read_record(path)
    assert not any("units taken" in n for n in rec.notes)


def _write(path: Path, text: str, encoding: str = "utf-8") -> Path:
    path.write_bytes(text.encode(encoding))
    return path


def test_dropouts_within_the_policy_are_filled_and_named_in_the_notes(tmp_path):
    df = record_frame()
    df.loc[[100, 101], "p2 [kPa]"] = np.nan  # data rows 100, 101 -> file lines 102, 103
    df.loc[[500], "p2 [kPa]"] = np.nan  # -> line 502
    path = _write(tmp_path / "r.csv", df.to_csv(index=False, float_format="%.10g"))
    rec = read_record(path)
    note = next(n for n in rec.notes if n.startswith("p2_pa: interpolated"))
    assert "3 missing sample(s) in 2 gap(s)" in note and "lines 102-103, 502" in note
    assert "max_gap_samples = 0 refuses them" in note
    # the gap values are the linear interpolation in time of their neighbours
    p2 = rec.data["p2_pa"].to_numpy()
    t = rec.data["time_s"].to_numpy()
    expected = np.interp(t[100:102], t[[99, 102]], p2[[99, 102]])
    # 1e-9 relative: np.interp of two numbers, rounding only
    assert np.allclose(p2[100:102], expected, rtol=1e-9, atol=0.0)


def test_dropouts_beyond_the_policy_name_column_and_lines(tmp_path):
    df = record_frame()
    df.loc[300:309, "lever3 [mm]"] = np.nan  # 10 samples: lines 302-311
    path = _write(tmp_path / "r.csv", df.to_csv(index=False, float_format="%.10g"))
    with pytest.raises(RecordError) as info:
        read_record(path)
    msg = str(info.value)
    assert str(path) in msg and "column 'lever3 [mm]'" in msg and "lines 302-311" in msg
    code, out = invoke(["analyze", str(path), "--out", str(tmp_path / "o")])
    assert code == 2 and "lines 302-311" in out and "lever3 [mm]" in out
    # max_gap_samples = 0: no dropout is filled
    df = record_frame()
    df.loc[[40], "p1 [kPa]"] = np.nan
    path = _write(tmp_path / "one.csv", df.to_csv(index=False, float_format="%.10g"))
    strict = tmp_path / "strict.toml"
    strict.write_text("[record]\nmax_gap_samples = 0\n", encoding="utf-8")
    with pytest.raises(RecordError, match=r"column 'p1 \[kPa\]'\) misses 1 of .* \(line 42;"):
        read_record(path, strict)


def test_dropout_lines_follow_the_file_with_comments_and_unsorted_rows(tmp_path):
    df = record_frame()
    df.loc[50:59, "force [kN]"] = np.nan
    body = df.iloc[::-1].to_csv(index=False, float_format="%.10g").splitlines()
    # comment lines and a blank line above the header: the header is line 4
    text = "# logger export\n\n# car 3\n" + "\n".join(body) + "\n"
    path = _write(tmp_path / "r.csv", text)
    with pytest.raises(RecordError) as info:
        read_record(path)
    # reversed: data row k (0-based) sits on line 4 + (n - k); rows 50..59 -> lines
    n = len(df)
    assert f"lines {4 + n - 59}-{4 + n - 50}" in str(info.value)


def write_h5(path: Path, df: pd.DataFrame, holes: dict[str, slice]) -> Path:
    """The frame as an HDF5 record (group ``record``, units as attributes), with NaN at
    ``holes`` (channel name -> samples)."""
    h5py = pytest.importorskip("h5py")
    with h5py.File(path, "w") as f:
        g = f.create_group("record")
        for col in df.columns:
            name, unit = col.split(" [")
            v = df[col].to_numpy(float).copy()
            if name in holes:
                v[holes[name]] = np.nan
            d = g.create_dataset(name, data=v)
            d.attrs["unit"] = unit.rstrip("]")
    return path


def test_daq_dropouts_name_the_samples(tmp_path):
    path = write_h5(tmp_path / "rec.h5", record_frame(), {"p4": slice(200, 210)})
    with pytest.raises(RecordError, match=r"p4 .*samples 201-210"):
        read_record(path)
    path = write_h5(tmp_path / "t.h5", record_frame(), {"time": slice(100, 101)})
    with pytest.raises(
        RecordError, match=r"1 time stamp\(s\) that are not finite \(first at sample 101"
    ):
        read_record(path)


def test_record_row_bound_before_parsing(tmp_path, monkeypatch):
    import lvsim.measured.reading as reading

    df = record_frame(n=400)
    path = _write(tmp_path / "r.csv", df.to_csv(index=False, float_format="%.10g"))
    monkeypatch.setattr(reading, "MAX_RECORD_ROWS", 399)
    with pytest.raises(RecordError, match=r"400 rows; a record has at most 399 samples"):
        read_record(path)
    monkeypatch.setattr(reading, "MAX_RECORD_ROWS", 400)
    assert len(read_record(path).data) == 400


def test_record_of_more_rows_than_the_bound_is_refused(tmp_path):
    """The real bound: a record of MAX_RECORD_ROWS + 1 short rows (about 24 MB)."""
    path = tmp_path / "long.csv"
    row = b"0,0,0,0,0,0,0,0,0,0\n"
    with open(path, "wb") as fh:
        fh.write(b"time_s,lateral_force_n,p1_pa,p2_pa,p3_pa,p4_pa,")
        fh.write(b"lever1_mm,lever2_mm,lever3_mm,lever4_mm\n")
        block = row * 100_000
        for _ in range((MAX_RECORD_ROWS + 200_000) // 100_000):
            fh.write(block)
    code, out = invoke(["analyze", str(path), "--out", str(tmp_path / "o")])
    assert code == 2 and f"at most {MAX_RECORD_ROWS} samples" in out


def test_record_byte_bound_before_reading(tmp_path):
    path = tmp_path / "huge.csv"
    with open(path, "wb") as fh:  # sparse: no disk used
        fh.write(b"time_s,p1_pa\n")
        fh.truncate(MAX_RECORD_BYTES + 1)
    with pytest.raises(RecordError, match=rf"at most {MAX_RECORD_BYTES // 2**20} MB"):
        read_record(path)


# ----------------------------------------------------------------------------- FIFOs
@contextlib.contextmanager
def no_blocking(seconds: int = 20):
    """Fail (instead of hanging) if the body blocks, e.g. on opening a FIFO."""

    def expired(signum, frame):
        raise TimeoutError("the reader blocked on a non-regular file")

    old = signal.signal(signal.SIGALRM, expired)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)


READERS = {
    "pattern": (lambda p: ForcePattern.from_csv(p), ScenarioError),
    "cases": (read_cases_csv, SweepError),
    "record": (read_record, RecordError),
    "mapping": (read_mapping, RecordError),
    "route csv": (lambda p: Route.from_csv(p), ScenarioError),
    "route toml": (lambda p: Route.from_toml(p), ScenarioError),
    "speed profile": (read_speed_profile, ScenarioError),
}


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs on this platform")
@pytest.mark.parametrize("kind", list(READERS))
def test_non_regular_inputs_are_refused_without_blocking(tmp_path, kind):
    reader, error = READERS[kind]
    fifo = tmp_path / "input.csv"
    os.mkfifo(fifo)
    folder = tmp_path / "folder.csv"
    folder.mkdir()
    for path, what in ((fifo, "named pipe"), (folder, "folder"), (Path("/dev/null"), "device")):
        with no_blocking(), pytest.raises(error, match=what):
            reader(path)


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs on this platform")
def test_fifo_through_the_cli_exits_2(tmp_path):
    fifo = tmp_path / "in.csv"
    os.mkfifo(fifo)
    for args in (
        ["run", "--pattern", str(fifo)],
        ["sweep", "--cases", str(fifo)],
        ["analyze", str(fifo)],
    ):
        with no_blocking():
            code, out = invoke([*args, "--out", str(tmp_path / "o")])
        assert code == 2, out


def test_read_regular_text_bound_and_encoding(tmp_path):
    p = tmp_path / "x.txt"
    p.write_bytes(b"\xef\xbb\xbfabc")  # a BOM is dropped
    assert read_regular_text(p, "file", ValueError) == "abc"
    with pytest.raises(ValueError, match="at most 0 MB"):
        read_regular_text(p, "file", ValueError, max_bytes=2)
    p.write_bytes(b"ab\xff")
    with pytest.raises(ValueError, match="is not UTF-8 text"):
        read_regular_text(p, "file", ValueError)
    with pytest.raises(ValueError, match="file not found"):
        read_regular_text(tmp_path / "none", "file", ValueError)


# ----------------------------------------------------------------------------- case tables
@pytest.mark.parametrize(
    ("cell", "reason"),
    [("nan", "nan"), ("NaN", "NaN"), ("", "empty"), ("inf", "inf"), ("x", "'x'")],
)
def test_case_table_peak_force_cell_is_an_error_naming_line_and_column(tmp_path, cell, reason):
    path = tmp_path / "cases.csv"
    # a comment and a blank line: the second case is on line 5
    path.write_text(f"{HEADER}\n# two cases\n1,0,0,0,0,20000\n\n2,4.9,0,0,0,{cell}\n")
    with pytest.raises(SweepError) as info:
        read_cases_csv(path)
    msg = str(info.value)
    assert str(path) in msg and "case 2 (line 5, column peak_force_n)" in msg and reason in msg
    code, out = invoke(["sweep", "--cases", str(path), "--out", str(tmp_path / "o")])
    assert code == 2 and "line 5, column peak_force_n" in out
    assert not (tmp_path / "o" / "cases.parquet").exists()


def test_case_table_rod_and_id_cells(tmp_path):
    path = tmp_path / "cases.csv"
    path.write_text("case,e1_mm,e2_mm,e3_mm,e4_mm\n1,0,0,0,0\n2,0,,0,0\n")
    with pytest.raises(SweepError, match=r"case 2 \(line 3, column e2_mm\): empty"):
        read_cases_csv(path)
    path.write_text("case,e1_mm,e2_mm,e3_mm,e4_mm\n1,0,0,0,0\n,0,0,0,0\n")
    with pytest.raises(SweepError, match=r"line 3, column case: the case id is missing"):
        read_cases_csv(path)


def test_case_table_override_cells(tmp_path):
    """An empty override cell keeps the vehicle's value (documented); 'nan' is refused."""
    path = tmp_path / "cases.csv"
    path.write_text("case,e1_mm,e2_mm,e3_mm,e4_mm,sub_tank.volume\n1,0,0,0,0,\n2,0,0,0,0,0.02\n")
    table = read_cases_csv(path)
    assert np.isnan(table["sub_tank.volume"].iloc[0]) and table["sub_tank.volume"].iloc[1] == 0.02
    path.write_text("case,e1_mm,e2_mm,e3_mm,e4_mm,sub_tank.volume\n1,0,0,0,0,nan\n")
    with pytest.raises(SweepError, match=r"line 2, column sub_tank.volume\): 'nan' is not a"):
        read_cases_csv(path)


def test_case_dataframe_with_nan_peak_force_is_refused():
    """The Python API: a NaN peak force no longer becomes the sweep's 20 kN."""
    cases = pd.DataFrame(
        {"case": [1, 2], "e1_mm": [0.0, 0.0], "e2_mm": [0.0, 0.0], "e3_mm": [0.0, 0.0],
         "e4_mm": [0.0, 0.0], "peak_force_n": [10e3, np.nan]}
    )  # fmt: skip
    with pytest.raises(SweepError, match=r"case 2 \(row 2, column peak_force_n\): empty"):
        validate_cases(cases)


# ----------------------------------------------------------------------------- patterns
@pytest.mark.parametrize(
    ("row", "needle"),
    [
        ("30,", "line 4, column lateral_force_n: empty cell"),
        ("30,nan", "line 4, column lateral_force_n: 'nan'"),
        (",5000", "line 4, column time_s: empty cell"),
        ("inf,5000", "line 4, column time_s: 'inf'"),
        ("30", "line 4, column lateral_force_n: missing"),
    ],
)
def test_pattern_cells(tmp_path, row, needle):
    path = tmp_path / "p.csv"
    path.write_text(f"time_s,lateral_force_n\n0,0\n\n{row}\n100,0\n")
    with pytest.raises(ScenarioError, match=None) as info:
        ForcePattern.from_csv(path)
    assert needle in str(info.value)
    code, out = invoke(["run", "--pattern", str(path), "--out", str(tmp_path / "o")])
    assert code == 2 and needle in out


def test_pattern_order_error_names_the_file_line(tmp_path):
    path = tmp_path / "p.csv"
    path.write_text("time_s,lateral_force_n\n# designed\n0,0\n10,5\n\n5,5\n")
    with pytest.raises(ScenarioError, match=r"line 6 has 5 s after 10 s"):
        ForcePattern.from_csv(path)


# ----------------------------------------------------------------------------- routes, speed
@pytest.mark.parametrize(
    ("cell", "needle"),
    [("", "line 3, column cant_mm: empty cell"), ("nan", "line 3, column cant_mm: 'nan'"),
     ("-inf", "line 3, column cant_mm: '-inf'")],
)  # fmt: skip
def test_route_and_speed_profile_cells(tmp_path, cell, needle):
    route = tmp_path / "route.csv"
    route.write_text(f"distance_m,radius_m,cant_mm\n0,0,0\n20,0,{cell}\n50,0,0\n")
    with pytest.raises(ScenarioError, match=None) as info:
        Route.from_csv(route)
    assert needle in str(info.value)
    speed = tmp_path / "speed.csv"
    speed.write_text(f"time_s,speed_kmh\n0,0\n10,{cell}\n60,40\n")
    with pytest.raises(ScenarioError, match=None) as info:
        read_speed_profile(speed)
    assert needle.replace("cant_mm", "speed_kmh") in str(info.value)


def test_route_infinite_radius_is_still_straight(tmp_path):
    route = tmp_path / "route.csv"
    route.write_text("distance_m,radius_m,cant_mm\n0,inf,0\n20,,0\n50,0,0\n")
    assert all(e.kind == "straight" for e in Route.from_csv(route).elements)


# ----------------------------------------------------------------------------- step loads
def test_peak_hold_whatever_the_shape():
    # the paper's trapezoid: hold 25..100 s, as before
    assert default_pattern().peak_hold(end=200.0) == (25.0, 100.0)
    assert default_pattern().peak_hold() == (25.0, 100.0)
    # a step from t = 0 (one row) and from t = 5 s: held to the end of the run
    assert ForcePattern((0.0,), (20e3,)).peak_hold(end=200.0) == (0.0, 200.0)
    assert ForcePattern((5.0,), (20e3,)).peak_hold(end=200.0) == (0.0, 200.0)
    assert ForcePattern((0.0, 5.0), (0.0, 20e3)).peak_hold(end=200.0) == (5.0, 200.0)
    # two holds: the longest; equal lengths: the last
    two = ForcePattern((0.0, 10, 20, 30, 40, 55, 60), (0, 1, 1, 0, 1, 1, 0))
    assert two.peak_hold(end=100.0) == (40.0, 55.0)
    first_longer = ForcePattern((0.0, 10, 40, 50, 60, 70, 80), (0, 1, 1, 0, 1, 1, 0))
    assert first_longer.peak_hold(end=100.0) == (10.0, 40.0)
    tie = ForcePattern((0.0, 10, 20, 30, 40, 50, 60), (0, 1, 1, 0, 1, 1, 0))
    assert tie.peak_hold(end=100.0) == (40.0, 50.0)
    # a hold cut by the end of the run counts only inside it
    assert first_longer.peak_hold(end=30.0) == (10.0, 30.0)
    # the hold is at the signed peak: the -1 plateau of equal length is not it
    both = ForcePattern((0.0, 10, 20, 30, 40, 50), (0, 2, 2, -2, -2, 0))
    assert both.peak_hold(end=60.0) == (10.0, 20.0)
    # a triangle: a hold of zero length at the apex
    assert ForcePattern((0.0, 10.0, 20.0), (0.0, 1.0, 0.0)).peak_hold(end=30.0) == (10.0, 10.0)


def test_step_load_reports_the_held_dp_at_peak(tmp_path):
    path = tmp_path / "step.csv"
    path.write_text("time_s,lateral_force_n\n0,20000\n")
    scenario = lvsim.LateralLoadTest(pattern=ForcePattern.from_csv(path), duration=120.0)
    res = lvsim.simulate(lvsim.Vehicle.seed(), scenario, (0.0, 0.0, 0.0, 0.0))
    s = res.summary()
    # the hold lasts the whole run, so its last window is the run's end window: the
    # same mean, bit for bit
    assert s["dp_peak_pa"] == s["dp_end_pa"]
    # and the car did move: 20 kN on the seed car gives dP of tens of kPa, not 0
    assert min(abs(x) for x in s["dp_peak_pa"]) > 5e3
    # the held value: the mean of dP over the last 10 s of the hold (110..120 s), by an
    # independent quadrature of the solution; tolerance as in the trapezoid test below
    t = np.linspace(110.0, 120.0, 200_001)
    for b in range(2):
        dp = np.interp(t, res.time, res.pressure_differences[:, b])
        assert s["dp_peak_pa"][b] == pytest.approx(np.trapezoid(dp, t) / 10.0, rel=1e-5)


def test_trapezoid_dp_at_peak_is_the_mean_over_the_end_of_its_hold(seed_case8):
    """Independent quadrature of dP over 90..100 s on a fine grid of the solution: the
    summary (taken from the solver's own points) against the trapezoid rule on 2 ms
    samples of the dense output."""
    fine = lvsim.simulate(
        seed_case8.vehicle,
        seed_case8.scenario,
        seed_case8.rods_mm,
        lvsim.SolverOptions(output_step=0.002),
    )
    # the summary does not depend on the sampling
    assert fine.summary()["dp_peak_pa"] == seed_case8.summary()["dp_peak_pa"]
    t = np.linspace(90.0, 100.0, 200_001)
    for b in range(2):
        dp = np.interp(t, fine.time, fine.pressure_differences[:, b])
        # the seed's body rings (~390 Pa of sub tank ripple at 0.5-1 Hz): 50 ms samples
        # miss the mean by 1e-5, 2 ms samples agree with the summary to 5e-7; 3e-6 is
        # 6 x that and a third of what the 50 ms samples miss by
        mean = np.trapezoid(dp, t) / 10.0
        assert seed_case8.summary()["dp_peak_pa"][b] == pytest.approx(mean, rel=3e-6)


def test_step_load_through_the_cli(tmp_path):
    path = tmp_path / "step.csv"
    path.write_text("time_s,lateral_force_n\n0,20000\n")
    code, out = invoke(
        ["run", "--pattern", str(path), "--duration", "60", "--vehicle", "seed",
         "--out", str(tmp_path / "o")]
    )  # fmt: skip
    assert code == 0, out
    import json

    s = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert s["dp_peak_pa"] == s["dp_end_pa"] and abs(s["dp_peak_pa"][0]) > 5e3
    assert "dP at peak (kPa) │ 0.000" not in out


def test_analyze_record_of_a_european_export_gives_the_reference_result(tmp_path):
    df = record_frame()
    ref = analyze_record(
        read_record(_write(tmp_path / "a.csv", df.to_csv(index=False, float_format="%.10g")))
    )
    eu = analyze_record(read_record(_write(tmp_path / "b.csv", european_text(df, True))))
    assert np.array_equal(ref.variation_pa, eu.variation_pa)
    assert np.array_equal(ref.rods_mm, eu.rods_mm)


def test_sep_line_contradicting_the_mapping_is_refused(tmp_path):
    path = _write(tmp_path / "m.csv", european_text(record_frame(), True, sep_line=True))
    mapping = tmp_path / "map.toml"
    mapping.write_text('[record]\ndelimiter = "\\t"\n', encoding="utf-8")
    with pytest.raises(RecordError, match=r"first line says sep=; but the mapping"):
        read_record(path, mapping)


def test_excel_error_cell_first_in_a_row_is_data_not_a_comment(tmp_path):
    """'#N/A' as the time of a row: that row is refused by its line, not skipped."""
    df = record_frame()
    lines = df.to_csv(index=False, float_format="%.10g").splitlines()
    cells = lines[31].split(",")  # data row 30: file line 32
    lines[31] = ",".join(["#N/A", *cells[1:]])
    path = _write(tmp_path / "r.csv", "\n".join(lines) + "\n")
    with pytest.raises(RecordError, match=r"1 row\(s\) without a time stamp \(line\(s\) 32\)"):
        read_record(path)
    lines[31] = ",".join([cells[0], "#NV", *cells[2:]])  # German Excel's #N/A: a dropout
    rec = read_record(_write(tmp_path / "r.csv", "\n".join(lines) + "\n"))
    assert any("(line 32)" in n for n in rec.notes if n.startswith("lateral_force_n"))
