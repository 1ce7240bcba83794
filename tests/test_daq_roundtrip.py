"""DAQ file formats (issue 16): `lvsim synth --format` and the round trip through analyze.

The same synthetic record written as CSV, TDMS, MDF4, MATLAB v5 and HDF5 must
give the same ``records.parquet`` row through ``lvsim analyze``, with no
mapping file (the units come from the channels' metadata). The writer-side
tests open the files with the libraries themselves (nptdms, asammdf, scipy.io,
h5py) and check the layout of docs/daq.md; the round trip needs the readers
(lvsim.measured.daq, lvsim.measured.records.read_record).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from lvsim.cli import app
from lvsim.measured import synth
from lvsim.measured.synth import (
    FORMATS,
    HEADERS,
    SensorModel,
    SynthFormatError,
    read_truth,
    synthesize_record,
    write_record,
)

runner = CliRunner()

SUFFIX = {"csv": ".csv", "tdms": ".tdms", "mf4": ".mf4", "mat": ".mat", "h5": ".h5"}
BINARY = ("tdms", "mf4", "mat", "h5")
UNITS = {h.partition(" [")[0]: h.partition(" [")[2].rstrip("]") for h in HEADERS}
CHANNELS = [name for name in UNITS if name != "time"]

# Two short records (constant-rate loading at 8 kN/s: 20 kN ramps of 2.5 s; 50 Hz):
# "jitter" has the default irregular time axis and isolated dropouts (the binary
# formats then store the time stamps themselves), "regular" a regular axis (stored
# as rate + start time: TDMS waveform properties, MAT rate/t0, HDF5 attributes).
CASES = {
    "jitter": dict(sensors=SensorModel(rate_hz=50.0, jitter=0.3, dropouts=3), seed=4),
    "regular": dict(sensors=SensorModel(rate_hz=50.0, jitter=0.0), seed=5),
}


def invoke(*args):
    return runner.invoke(app, [str(a) for a in args])


def assert_input_error(res, *fragments: str) -> None:
    """Exit code 2, one clear line on stderr naming the problem, no traceback."""
    assert res.exit_code == 2, (res.exit_code, res.output)
    err = res.stderr
    assert err.startswith("lvsim: error: ") and err.count("\n") == 1, err
    assert "Traceback" not in res.output and "Traceback" not in err
    for frag in fragments:
        assert frag.lower() in err.lower(), (frag, err)


def csv_numbers(path: Path) -> pd.DataFrame:
    """The CSV as exact floats (Python's correctly rounded parsing), columns without units."""
    lines = [ln for ln in path.read_text(encoding="utf-8").splitlines() if not ln.startswith("#")]
    assert lines[0] == ",".join(HEADERS)
    rows = [[float(x) if x else np.nan for x in ln.split(",")] for ln in lines[1:]]
    return pd.DataFrame(rows, columns=[h.partition(" [")[0] for h in HEADERS])


@pytest.fixture(scope="module")
def written(tmp_path_factory) -> dict[str, dict]:
    """Per case: the record and its file in every format (distinct stems: one analyze run)."""
    folder = tmp_path_factory.mktemp("daq")
    out = {}
    for case, kw in CASES.items():
        rec = synthesize_record(rods_mm=(1.5, -0.5, 0.7, 2.0), load_rate=8000.0, **kw)
        files = {f: write_record(rec, folder / f"{case}_{f}{SUFFIX[f]}") for f in FORMATS}
        out[case] = {"record": rec, "files": files, "csv": csv_numbers(files["csv"])}
    return out


# ------------------------------------------------------------------ writers


def test_format_names_and_suffixes():
    assert FORMATS == ("csv", "tdms", "mf4", "mat", "h5")
    for name, fmt in [
        ("a.tdms", "tdms"),
        ("a.MF4", "mf4"),
        ("a.mat", "mat"),
        ("a.h5", "h5"),
        ("a.hdf5", "h5"),
        ("a.csv", "csv"),
        ("a.txt", "csv"),
        ("a", "csv"),
    ]:
        assert synth.format_for_path(name) == fmt, name
    assert synth.check_format(" TDMS ") == "tdms"
    with pytest.raises(SynthFormatError, match=r"allowed csv, tdms, mf4, mat, h5"):
        synth.check_format("xlsx")


def test_regular_and_irregular_time_axes_are_told_apart(written):
    assert synth.files._regular(written["regular"]["csv"]["time"].to_numpy()) == (0.0, 0.02)
    assert synth.files._regular(written["jitter"]["csv"]["time"].to_numpy()) is None


def test_csv_output_is_unchanged_by_the_format_option(written, tmp_path):
    rec = written["jitter"]["record"]
    a = write_record(rec, tmp_path / "a.csv")
    b = write_record(rec, tmp_path / "b.dat", fmt="csv")
    text = a.read_text(encoding="utf-8")
    assert text == b.read_text(encoding="utf-8")
    lines = text.splitlines()
    assert lines[0].startswith("# lvsim synthetic") and lines[1].startswith("# truth: ")
    assert lines[2] == ",".join(HEADERS)
    assert ",," in text  # a dropout is an empty cell


@pytest.mark.parametrize("case", CASES)
@pytest.mark.parametrize("fmt", FORMATS)
def test_truth_is_in_the_file_metadata(written, case, fmt):
    w = written[case]
    assert read_truth(w["files"][fmt]) == w["record"].truth  # the same JSON text: exact


def test_files_start_with_their_format_signature(written):
    files = written["jitter"]["files"]
    heads = {f: files[f].read_bytes()[:520] for f in BINARY}
    assert heads["tdms"].startswith(b"TDSm")
    assert heads["mf4"].startswith(b"MDF     4.10")
    assert heads["mat"].startswith(b"MATLAB 5.0 MAT-file")
    assert heads["h5"].startswith(b"\x89HDF\r\n\x1a\n")
    assert not any(p.name.endswith(".tmp") for p in files["csv"].parent.iterdir())


def _tdms_channels(path: Path) -> tuple[dict, dict]:
    nptdms = pytest.importorskip("nptdms")
    f = nptdms.TdmsFile.read(str(path))
    assert [g.name for g in f.groups()] == ["record"]
    chans = {c.name: c for c in f["record"].channels()}
    return chans, dict(f.properties)


@pytest.mark.parametrize("case", CASES)
def test_tdms_layout(written, case):
    w = written[case]
    chans, _ = _tdms_channels(w["files"]["tdms"])
    csv = w["csv"]
    for name in CHANNELS:
        ch = chans[name]
        assert ch.properties["unit_string"] == UNITS[name]
        assert ch.data.dtype == np.float64
        # the same float64 numbers as the CSV text (NaN where the CSV cell is empty)
        np.testing.assert_array_equal(ch.data, csv[name].to_numpy())
    if case == "regular":
        assert "time" not in chans
        for name in CHANNELS:
            props = chans[name].properties
            t = props["wf_start_offset"] + np.arange(len(csv)) * props["wf_increment"]
            # rate form: t0 + k dt reproduces the CSV stamps to float rounding (~1e-14 s)
            np.testing.assert_allclose(t, csv["time"], rtol=0, atol=1e-9)
    else:
        assert chans["time"].properties["unit_string"] == "s"
        np.testing.assert_array_equal(chans["time"].data, csv["time"].to_numpy())
        assert not any("wf_increment" in chans[n].properties for n in CHANNELS)


@pytest.mark.parametrize("case", CASES)
def test_mf4_layout(written, case):
    asammdf = pytest.importorskip("asammdf")
    w = written[case]
    csv = w["csv"]
    mdf = asammdf.MDF(str(w["files"]["mf4"]))
    try:
        names = {ch.name for group in mdf.groups for ch in group.channels}
        # the signals plus the implicit master (time) channel; no separate time signal
        assert set(CHANNELS) <= names and len(names - set(CHANNELS)) <= 1
        assert len(mdf.groups) == 1
        for name in CHANNELS:
            sig = mdf.get(name)
            assert sig.unit == UNITS[name]
            np.testing.assert_array_equal(sig.samples, csv[name].to_numpy())
            np.testing.assert_array_equal(sig.timestamps, csv["time"].to_numpy())
    finally:
        mdf.close()


@pytest.mark.parametrize("case", CASES)
def test_mat_layout(written, case):
    from scipy.io import loadmat

    w = written[case]
    csv = w["csv"]
    m = loadmat(str(w["files"]["mat"]), squeeze_me=True, struct_as_record=False)
    assert {k for k in m if not k.startswith("__")} == {"truth", *CHANNELS}
    for name in CHANNELS:
        s = m[name]
        assert s.unit == UNITS[name]
        np.testing.assert_array_equal(s.values, csv[name].to_numpy())
        if case == "regular":
            assert not hasattr(s, "time")
            t = s.t0 + np.arange(len(csv)) / s.rate
            # rate form: t0 + k / rate reproduces the CSV stamps to float rounding
            np.testing.assert_allclose(t, csv["time"], rtol=0, atol=1e-9)
        else:
            assert not hasattr(s, "rate")
            np.testing.assert_array_equal(s.time, csv["time"].to_numpy())


@pytest.mark.parametrize("case", CASES)
def test_h5_layout(written, case):
    h5py = pytest.importorskip("h5py")
    w = written[case]
    csv = w["csv"]
    with h5py.File(w["files"]["h5"], "r") as f:
        expected = set(CHANNELS) | ({"time"} if case == "jitter" else set())
        assert set(f.keys()) == expected
        for name in CHANNELS:
            ds = f[name]
            assert ds.dtype == np.float64 and ds.attrs["unit"] == UNITS[name]
            np.testing.assert_array_equal(ds[()], csv[name].to_numpy())
            if case == "regular":
                t = ds.attrs["t0"] + np.arange(len(csv)) / ds.attrs["rate"]
                # rate form: t0 + k / rate reproduces the CSV stamps to float rounding
                np.testing.assert_allclose(t, csv["time"], rtol=0, atol=1e-9)
            else:
                assert "rate" not in ds.attrs
        if case == "jitter":
            assert f["time"].attrs["unit"] == "s"
            np.testing.assert_array_equal(f["time"][()], csv["time"].to_numpy())


def test_missing_library_names_the_extra(written, tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "nptdms", None)  # import nptdms -> ImportError
    with pytest.raises(SynthFormatError, match=r"nptdms \(pip install 'lvsim\[daq\]'\)"):
        write_record(written["jitter"]["record"], tmp_path / "r.tdms")
    assert not list(tmp_path.iterdir())  # nothing left behind
    res = invoke("synth", "--out", tmp_path / "r.tdms", "--quiet")
    assert_input_error(res, "nptdms", "pip install 'lvsim[daq]'")


# ------------------------------------------------------------------ CLI


@pytest.mark.parametrize("bad", ["xlsx", "tdm", ""])
def test_cli_bad_format_lists_the_allowed_ones(tmp_path, bad):
    res = invoke("synth", "--out", tmp_path / "r.csv", "--format", bad, "--quiet")
    assert_input_error(res, "--format", "allowed csv, tdms, mf4, mat, h5")
    assert not list(tmp_path.iterdir())


@pytest.mark.parametrize(
    "name, fmt, signature",
    [
        ("r.tdms", None, b"TDSm"),
        ("r.hdf5", None, b"\x89HDF\r\n\x1a\n"),
        ("r.txt", None, b"# lvsim synthetic"),
        ("r.dat", "MF4", b"MDF     "),  # --format wins over the suffix; the name is kept
        ("r.h5", "mat", b"MATLAB 5.0 MAT-file"),
    ],
)
def test_cli_format_default_from_suffix(tmp_path, name, fmt, signature):
    args = ["synth", "--out", tmp_path / name, "--load-rate", 8000, "--rate", 20]
    if fmt is not None:
        args += ["--format", fmt]
    res = invoke(*args)
    assert res.exit_code == 0, res.output
    assert [p.name for p in tmp_path.iterdir()] == [name]
    assert (tmp_path / name).read_bytes().startswith(signature)
    assert read_truth(tmp_path / name)["load_rate_n_per_s"] == 8000.0


# ------------------------------------------------------------------ round trip (readers)


@pytest.fixture(scope="module")
def analysed(written, tmp_path_factory) -> dict[str, pd.DataFrame]:
    """``lvsim analyze`` of every file of a case (no mapping file): records.parquet."""
    out = {}
    for case, w in written.items():
        folder = tmp_path_factory.mktemp(f"analyze_{case}")
        files = [w["files"][f] for f in FORMATS]
        res = invoke("analyze", *files, "--out", folder, "--quiet")
        assert res.exit_code == 0, res.output
        table = pd.read_parquet(folder / "records.parquet")
        table["format"] = [Path(s).stem.rpartition("_")[2] for s in table["source"]]
        out[case] = table.set_index("format")
    return out


@pytest.mark.parametrize("case", CASES)
@pytest.mark.parametrize("fmt", BINARY)
def test_every_format_gives_the_csv_row(analysed, case, fmt):
    table = analysed[case]
    csv, row = table.loc["csv"], table.loc[fmt]
    assert row["status"] == "ok", row["message"]
    # Issue 16 done-means: variation within 1 Pa, e_diag within 1e-6 deg. The files
    # hold the same float64 numbers; only the time base of the rate form (t0 + k dt)
    # may differ from the CSV stamps, by float rounding (~1e-14 s).
    for col in ("variation_pa_1", "variation_pa_2"):
        assert row[col] == pytest.approx(csv[col], abs=1.0), col
    assert row["e_diag_deg"] == pytest.approx(csv["e_diag_deg"], abs=1e-6)
    assert row["e_lr_deg"] == pytest.approx(csv["e_lr_deg"], abs=1e-6)  # as e_diag
    # the force offset, peak force and phase times come from the same numbers too:
    # within 1e-6 of their scale (N, s), far below the CSV's 0.01 N / 0.1 ms steps
    for col in ("peak_force_n", "force_offset_n", "peak_time_s"):
        if col in table.columns:
            assert row[col] == pytest.approx(csv[col], abs=1e-6), col


@pytest.mark.parametrize("case", CASES)
@pytest.mark.parametrize("fmt", BINARY)
def test_every_format_reads_like_the_csv(written, case, fmt):
    from lvsim.measured import read_record

    w = written[case]
    a = read_record(w["files"]["csv"])
    b = read_record(w["files"][fmt])  # no mapping file: units from the metadata
    assert list(b.data.columns) == list(a.data.columns)
    assert len(b.data) == len(a.data)
    # same numbers in the files; the rate form's stamps differ by float rounding only
    np.testing.assert_allclose(b.time_s, a.time_s, rtol=0, atol=1e-9)
    # converted channels (Pa, N, ...): the same float64 numbers through the same unit
    # factors; 1e-9 of the value absorbs a different (but exact-to-rounding) conversion
    np.testing.assert_allclose(b.data.to_numpy(), a.data.to_numpy(), rtol=1e-9, atol=1e-9)
    if case == "jitter":
        assert any("interpolated" in n for n in b.notes), b.notes  # dropouts filled
