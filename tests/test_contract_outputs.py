"""Issue 15, output policy: never lose a user's file, never leave half-written results.

Each test is one example of the issue: an existing output file or folder is
refused (exit 2, naming it) unless --overwrite; a run replaces the previous
run's files as a whole and keeps the user's own files; a failed write is exit 1
naming the file and leaves the old results and no temporary files behind.
"""

from __future__ import annotations

import errno
import json
from pathlib import Path

import pandas as pd
import pytest
from typer.testing import CliRunner

from lvsim.cli import app
from lvsim.output.files import MANIFEST, OutputFolder

runner = CliRunner()
# short runs: 30 s of the default pattern (the force is on: a warning, which is fine here)
SHORT = ("--duration", "30", "--end-window", "5", "--quiet")


def invoke(*args):
    return runner.invoke(app, [str(a) for a in args])


def one_line_error(res, code: int, *fragments: str) -> str:
    """The exit code, one line on stderr starting 'lvsim: error:', no traceback."""
    assert res.exit_code == code, (res.exit_code, res.output)
    err = res.stderr.strip()
    assert err.startswith("lvsim: error: "), err
    assert err.count("\n") == 0, err
    assert "Traceback" not in res.output
    for frag in fragments:
        assert frag in err, (frag, err)
    return err


def stray_files(folder: Path) -> list[str]:
    """Temporary files or staging folders left anywhere below ``folder``."""
    return [
        str(p)
        for p in folder.rglob("*")
        if ".lvsim-staging-" in p.name or ".lvsim-tmp" in p.name or p.name.endswith(".tmp")
    ]


# ----------------------------------------------------------------------------- files
def test_vehicle_write_keeps_an_edited_file_unless_overwrite(tmp_path):
    path = tmp_path / "mycar.toml"
    assert invoke("vehicle", "--write", path).exit_code == 0
    edited = path.read_text() + "# my edit\n"
    path.write_text(edited)
    one_line_error(invoke("vehicle", "--write", path), 2, "--write", str(path), "--overwrite")
    assert path.read_text() == edited  # the user's edit survives
    res = invoke("vehicle", "--write", path, "--overwrite")
    assert res.exit_code == 0, res.output
    assert "# my edit" not in path.read_text()
    assert stray_files(tmp_path) == []


def test_synth_refuses_an_existing_record_and_an_empty_name(tmp_path):
    path = tmp_path / "rec.csv"
    path.write_text("precious\n")
    one_line_error(invoke("synth", "--out", path, "--duration", 30), 2, str(path), "--overwrite")
    assert path.read_text() == "precious\n"
    one_line_error(invoke("synth", "--out", ""), 2, "--out ''")
    assert stray_files(tmp_path) == []


def test_fmu_refuses_an_existing_file(tmp_path):
    path = tmp_path / "car.fmu"
    path.write_bytes(b"not mine to lose")
    one_line_error(invoke("fmu", "--out", path), 2, str(path), "--overwrite")
    assert path.read_bytes() == b"not mine to lose"


@pytest.mark.parametrize(
    "command",
    [
        ["run"],
        ["curve", "--radius", "400", "--cant", "105", "--speed", "60"],
        ["twist"],
        ["sweep", "--table3"],
        ["paper", "--quick"],
        ["fit", "none.csv", "--params", "alpha_in"],
        ["analyze", "none.csv"],
    ],
    ids=lambda c: c[0],
)
def test_empty_out_is_an_input_error(command, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    one_line_error(invoke(*command, "--out", ""), 2, "--out ''")
    assert list(tmp_path.iterdir()) == []  # nothing written into the current directory


# ----------------------------------------------------------------------------- folders
def test_run_refuses_a_folder_with_results_and_replaces_them_as_a_whole(tmp_path):
    out = tmp_path / "o"
    res = invoke("run", "--out", out, "--csv", *SHORT)
    assert res.exit_code == 0, res.output
    assert {"timeseries.csv", "timeseries.parquet", "summary.json", MANIFEST} <= {
        p.name for p in out.iterdir()
    }
    (out / "notes.txt").write_text("mine")
    before = (out / "summary.json").read_bytes()
    one_line_error(invoke("run", "--out", out, *SHORT), 2, str(out), "lvsim run", "--overwrite")
    assert (out / "summary.json").read_bytes() == before
    # --overwrite without --csv: the old timeseries.csv goes, the user's file stays
    res = invoke("run", "--out", out, "--overwrite", *SHORT)
    assert res.exit_code == 0, res.output
    names = {p.name for p in out.iterdir()}
    assert names == {"timeseries.parquet", "summary.json", "notes.txt", MANIFEST}
    manifest = json.loads((out / MANIFEST).read_text())
    assert manifest["command"] == "run"
    assert manifest["files"] == ["summary.json", "timeseries.parquet"]
    assert stray_files(tmp_path) == []


def test_a_folder_from_before_the_manifest_is_recognised(tmp_path):
    out = tmp_path / "old"
    out.mkdir()
    (out / "summary.json").write_text("{}")
    (out / "timeseries.csv").write_text("time_s\n0\n")
    one_line_error(invoke("run", "--out", out, *SHORT), 2, "summary.json")
    res = invoke("run", "--out", out, "--overwrite", *SHORT)
    assert res.exit_code == 0, res.output
    assert not (out / "timeseries.csv").exists()  # the old run's file, by its name


def test_paper_refuses_a_folder_with_another_runs_results(tmp_path):
    out = tmp_path / "o"
    assert invoke("run", "--out", out, *SHORT).exit_code == 0
    # refused before any work (the quick study would take about a minute)
    one_line_error(invoke("paper", "--quick", "--out", out), 2, "lvsim run", "--overwrite")


def test_sweep_and_analyze_never_replace_each_others_files(tmp_path):
    cases = tmp_path / "cases.csv"
    cases.write_text("case,e1_mm,e2_mm,e3_mm,e4_mm\n1,4.9,0,0,4.9\n")
    shared = tmp_path / "shared"
    sweep = ("sweep", "--cases", cases, "--out", shared, "--workers", 1, "--quiet")
    res = invoke(*sweep, "--duration", 130)
    assert res.exit_code == 0, res.output
    corr = (shared / "correlation.json").read_bytes()
    record = tmp_path / "rec.csv"
    res = invoke("synth", "--out", record, "--rods", "4.9,0,0,4.9", "--quiet")
    assert res.exit_code == 0, res.output
    analyze = ("analyze", record, "--out", shared, "--quiet")
    one_line_error(invoke(*analyze), 2, "lvsim sweep", "--overwrite")
    assert (shared / "correlation.json").read_bytes() == corr
    # the other way round: a sweep into an analysis folder
    folder = tmp_path / "an"
    assert invoke("analyze", record, "--out", folder, "--quiet").exit_code == 0
    corr = (folder / "correlation.json").read_bytes()
    res = invoke("sweep", "--cases", cases, "--out", folder, "--workers", 1, "--quiet")
    one_line_error(res, 2, "lvsim analyze", "--overwrite")
    assert (folder / "correlation.json").read_bytes() == corr
    # with --overwrite the analysis replaces the sweep as a whole (parts/ and sweep.json go)
    res = invoke(*analyze, "--overwrite")
    assert res.exit_code == 0, res.output
    assert not (shared / "parts").exists() and not (shared / "sweep.json").exists()
    assert json.loads((shared / MANIFEST).read_text())["command"] == "analyze"


def test_sweep_resume_still_works_with_the_manifest(tmp_path):
    cases = tmp_path / "cases.csv"
    cases.write_text("case,e1_mm,e2_mm,e3_mm,e4_mm\n1,4.9,0,0,4.9\n2,0,0,0,0\n")
    out = tmp_path / "sw"
    args = ("sweep", "--cases", cases, "--out", out, "--workers", 1, "--quiet")
    assert invoke(*args, "--duration", 130).exit_code == 0
    res = invoke(*args, "--duration", 130)
    one_line_error(res, 2, "--resume")  # the sweep's own message
    res = invoke(*args, "--duration", 130, "--resume")
    assert res.exit_code == 0, res.output
    assert json.loads((out / MANIFEST).read_text())["command"] == "sweep"


# ----------------------------------------------------------------------------- failed writes
def test_disk_full_is_exit_1_naming_the_file_and_keeps_the_old_results(tmp_path, monkeypatch):
    out = tmp_path / "o"
    assert invoke("run", "--out", out, "--csv", *SHORT).exit_code == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}

    def full(self, path, *args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device", str(path))

    monkeypatch.setattr(pd.DataFrame, "to_parquet", full)
    res = invoke("run", "--out", out, "--overwrite", *SHORT)
    err = one_line_error(res, 1, "No space left on device")
    assert str(out / "timeseries.parquet") in err  # the final name, not a temporary one
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert stray_files(tmp_path) == []


def test_interrupt_while_writing_leaves_old_results_and_no_temp_files(tmp_path, monkeypatch):
    out = tmp_path / "o"
    assert invoke("run", "--out", out, *SHORT).exit_code == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}

    def interrupted(self, path, *args, **kwargs):
        Path(path).write_bytes(b"half")  # a partial file in the staging folder
        raise KeyboardInterrupt

    monkeypatch.setattr(pd.DataFrame, "to_parquet", interrupted)
    res = invoke("run", "--out", out, "--overwrite", *SHORT)
    assert res.exit_code != 0
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert stray_files(tmp_path) == []
    # a new folder that never got its results is not left behind either
    fresh = tmp_path / "new"
    assert invoke("run", "--out", fresh, *SHORT).exit_code != 0
    assert not fresh.exists()


def test_permission_denied_on_the_final_move_is_exit_1(tmp_path, monkeypatch):
    import lvsim.output.files as of

    real = of.os.replace

    def denied(src, dst):
        if Path(dst).name == "summary.json":
            raise PermissionError(errno.EACCES, "Permission denied", str(dst))
        return real(src, dst)

    monkeypatch.setattr(of.os, "replace", denied)
    out = tmp_path / "o"
    err = one_line_error(invoke("run", "--out", out, *SHORT), 1, "Permission denied")
    assert str(out / "summary.json") in err
    assert stray_files(tmp_path) == []


def test_failed_record_write_keeps_the_old_file(tmp_path, monkeypatch):
    import lvsim.measured.synth as synth

    path = tmp_path / "rec.csv"
    path.write_text("old record\n")

    def full(record, p, fmt=None):
        Path(p).write_text("partial")
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(synth, "write_record", full)
    res = invoke("synth", "--out", path, "--overwrite", "--duration", 30, "--quiet")
    err = one_line_error(res, 1, "No space left on device")
    assert str(path) in err
    assert path.read_text() == "old record\n"
    assert stray_files(tmp_path) == []


def test_output_folder_api_refuses_a_file_and_names_the_option(tmp_path):
    f = tmp_path / "f"
    f.write_text("x")
    with pytest.raises(ValueError, match="--out .*is a file"):
        OutputFolder(f, "run")


def test_sweep_disk_full_is_exit_1_naming_the_file(tmp_path, monkeypatch):
    import lvsim.studies.sweep.store as sweep

    def full(fd):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(sweep.os, "fsync", full)
    cases = tmp_path / "cases.csv"
    cases.write_text("case,e1_mm,e2_mm,e3_mm,e4_mm\n1,4.9,0,0,4.9\n")
    out = tmp_path / "sw"
    res = invoke("sweep", "--cases", cases, "--out", out, "--workers", 1, "--quiet")
    err = one_line_error(res, 1, "No space left on device")
    assert str(out / "sweep.json") in err
    assert stray_files(tmp_path) == []
