"""Command line: outputs of `lvsim run`, and exit code 2 with a clear message on bad input."""

import json
import subprocess
import sys

import pandas as pd
import pytest
from typer.testing import CliRunner

from lvsim.cli import app

runner = CliRunner()


def invoke(*args):
    return runner.invoke(app, [str(a) for a in args])


def test_run_writes_timeseries_and_summary(tmp_path):
    out = tmp_path / "out"
    res = invoke("run", "--rods", "4.9,0,0,4.9", "--out", out, "--csv", "--quiet")
    assert res.exit_code == 0, res.output
    summary = json.loads((out / "summary.json").read_text())
    for key, n in (
        ("rods_mm", 4),
        ("dp_start_pa", 2),
        ("dp_peak_pa", 2),
        ("dp_end_pa", 2),
        ("variation_pa", 2),
        ("valve_openings", 4),
    ):
        assert len(summary[key]) == n, key
    for key in (
        "e_lr_deg",
        "e_diag_deg",
        "max_roll_deg",
        "max_lateral_mm",
        "air_from_main_tank_kg",
        "lvsim_version",
    ):
        assert key in summary
    table = pd.read_parquet(out / "timeseries.parquet")
    for col in ("time_s", "lateral_force_n", "p1_pa", "lever1_deg", "valve1_state", "dp2_pa"):
        assert col in table.columns
    assert table["time_s"].iloc[-1] == pytest.approx(200.0)
    csv = pd.read_csv(out / "timeseries.csv")
    assert len(csv) == len(table)
    assert summary["variation_pa"][0] < 0 < summary["variation_pa"][1]


def test_run_with_pattern_file_and_negative_force(tmp_path):
    pattern = tmp_path / "f.csv"
    pattern.write_text("time_s,lateral_force_n\n0,0\n5,0\n20,1\n60,1\n75,0\n120,0\n")
    out = tmp_path / "o"
    res = invoke(
        "run",
        "--pattern",
        pattern,
        "--peak-force",
        "-15000",
        "--duration",
        "120",
        "--out",
        out,
        "--quiet",
    )
    assert res.exit_code == 0, res.output
    table = pd.read_parquet(out / "timeseries.parquet")
    assert table["lateral_force_n"].min() == pytest.approx(-15000.0)
    assert json.loads((out / "summary.json").read_text())["peak_force_n"] == -15000.0


def test_vehicle_write_and_read_back(tmp_path):
    path = tmp_path / "car.toml"
    assert invoke("vehicle", "--write", path).exit_code == 0
    text = path.read_text()
    assert "[leveling_valve]" in text and "inlet_area" in text
    res = invoke(
        "run",
        "--vehicle",
        path,
        "--duration",
        "20",
        "--end-window",
        "5",
        "--out",
        tmp_path / "o",
        "--quiet",
    )
    assert res.exit_code == 0, res.output


BAD_RUNS = [
    (["--rods", "1,2"], "--rods"),
    (["--rods", "1,2,x,4"], "E3"),
    (["--rods", "1,2,3,400"], "e4"),
    (["--rods", "nan,0,0,0"], "e1"),
    (["--peak-force", "abc"], "--peak-force"),
    (["--peak-force", "inf"], "--peak-force"),
    (["--duration", "0"], "--duration"),
    (["--duration", "-5"], "--duration"),
    (["--end-window", "0"], "--end-window"),
    (["--end-window", "300"], "end_window"),
    (["--rtol", "0.5"], "rtol"),
    (["--vehicle", "missing.toml"], "missing.toml"),
    (["--pattern", "missing.csv"], "missing.csv"),
]


@pytest.mark.parametrize("args,needle", BAD_RUNS)
def test_bad_cli_arguments_exit_2_with_a_message(args, needle, tmp_path):
    res = invoke("run", *args, "--out", tmp_path / "o")
    assert res.exit_code == 2
    assert needle in res.output
    assert "Traceback" not in res.output


@pytest.mark.parametrize(
    "toml,needle",
    [
        ("[air_spring]\neffective_area = -0.2\n", "air_spring.effective_area = -0.2"),
        ("[sub_tank]\nvolume = 0.0\n", "sub_tank.volume = 0.0"),
        ("[leveling_valve]\ndead_zone_deg = 0.0\n", "leveling_valve.dead_zone_deg"),
        ("[car_body]\nmass = nan\n", "car_body.mass"),
        ("[car_body]\nmasss = 1.0\n", "unknown key 'car_body.masss'"),
        ("[car_body\n", "not valid TOML"),
    ],
)
def test_bad_vehicle_files_exit_2(toml, needle, tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text(toml)
    res = invoke("run", "--vehicle", path, "--out", tmp_path / "o")
    assert res.exit_code == 2
    assert needle in res.output


@pytest.mark.parametrize(
    "text,needle",
    [
        ("t,f\n0,0\n", "time_s,lateral_force_n"),
        ("time_s,lateral_force_n\n0,0\n5,x\n", "line 3"),
        ("time_s,lateral_force_n\n0,0\n5,1\n5,2\n", "increase strictly"),
        ("time_s,lateral_force_n\n", "no data rows"),
    ],
)
def test_bad_pattern_files_exit_2(text, needle, tmp_path):
    path = tmp_path / "p.csv"
    path.write_text(text)
    res = invoke("run", "--pattern", path, "--out", tmp_path / "o")
    assert res.exit_code == 2
    assert needle in res.output


def test_failed_simulation_exits_1(tmp_path):
    pattern = tmp_path / "p.csv"
    pattern.write_text("time_s,lateral_force_n\n0,0\n1,0\n1.01,1000000\n5,1000000\n")
    res = invoke(
        "run", "--pattern", pattern, "--duration", "5", "--end-window", "1", "--out", tmp_path / "o"
    )
    assert res.exit_code == 1
    assert "stopper" in res.output


def test_console_script_gives_one_line_on_stderr(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "lvsim.cli", "run", "--rods", "1,2", "--out", str(tmp_path)],
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 2
    assert proc.stderr.strip().count("\n") == 0
    assert proc.stderr.startswith("lvsim: error: --rods")


def test_params_lists_every_field():
    res = invoke("params", "--json")
    assert res.exit_code == 0
    data = json.loads(res.output)
    assert data["leveling_valve.dead_time"]["default"] == 3.0
