"""Vehicle plausibility (issue 26): physical ranges, derived checks, strict vehicle files,
provenance and escaped names; the property "refused, or exit 0 with plausible numbers".
"""

from __future__ import annotations

import json
import math
import os
import stat
import sys
import threading
import tracemalloc
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import tomli_w
from hypothesis import given
from hypothesis import strategies as st
from typer.testing import CliRunner

from lvsim.cli import app
from lvsim.errors import VehicleError
from lvsim.limits import MAX_VEHICLE_FILE_BYTES
from lvsim.model.vehicle import parts as vehicle_parts
from lvsim.model.vehicle import plausibility
from lvsim.model.vehicle.params import Vehicle
from lvsim.text import printable
from tests.fuzz_support import fuzz_settings, invoke_checked, work_dir

runner = CliRunner()


def _write(path: Path, data: dict) -> Path:
    path.write_text(tomli_w.dumps(data), encoding="utf-8")
    return path


# ----------------------------------------------------------------------------- ranges
def test_every_numeric_field_has_a_range_with_a_reason_and_the_fields_use_it():
    fields = Vehicle.numeric_fields()
    assert set(plausibility.RANGES) == set(fields)
    included = Vehicle.bounds_included()
    for name, (lo, hi, _doc) in fields.items():
        r = plausibility.RANGES[name]
        assert (lo, hi) == (r.low, r.high), name  # the field's constraint is the range
        assert included[name] == (not r.low_open, not r.high_open), name
        assert r.reason and r.low < r.high, name


@pytest.mark.parametrize("builtin", ["default", "seed"])
def test_builtin_values_lie_inside_their_ranges(builtin):
    veh = Vehicle.builtin(builtin)
    for name, r in plausibility.RANGES.items():
        assert r.contains(veh.value(name)), (name, veh.value(name), r.text())
    assert plausibility.derived_problems(veh) == []


def test_standard_values_are_inside_and_typos_outside():
    """Reference values (standard gravity, dry air, -50..+70 C) are plausible; the
    typos of the issue (a length of 1e-9 m, Celsius for kelvin) are not."""
    r = plausibility.RANGES
    assert r["gravity"].contains(9.80665) and r["gravity"].contains(9.78)
    assert r["gravity"].contains(9.832) and not r["gravity"].contains(1e-9)
    assert r["pneumatics.gas_constant"].contains(287.05)
    assert r["pneumatics.temperature"].contains(273.15 - 50.0)
    assert r["pneumatics.temperature"].contains(273.15 + 70.0)
    assert not r["pneumatics.temperature"].contains(20.0)  # 20 C typed as kelvin
    for gauge_m in (0.597, 1.0, 1.067, 1.435, 1.668):  # narrowest to broadest gauges
        assert r["bogie.wheel_contact_spacing"].contains(gauge_m + 0.07)
    assert not r["pneumatics.kappa"].contains(1.0) and r["pneumatics.kappa"].contains(5 / 3)
    assert not r["car_body.mass"].contains(math.nan)


WHY = [  # the "Why" examples: absurd values that ran with exit 0
    ("bogie", "wheel_contact_spacing", 1e-9),
    (None, "gravity", 1e-9),
    ("pneumatics", "temperature", 1e-6),
    ("pneumatics", "gas_constant", 1e-9),
    ("air_spring", "rubber_free_height", 5.0),
]


@pytest.mark.parametrize("section,field,value", WHY)
def test_why_absurd_values_are_refused_by_the_cli_naming_field_range_and_reason(
    tmp_path, section, field, value
):
    data = {field: value} if section is None else {section: {field: value}}
    path = _write(tmp_path / "car.toml", data)
    dotted = field if section is None else f"{section}.{field}"
    res = runner.invoke(
        app,
        ["run", "--vehicle", str(path), "--duration", "3", "--end-window", "1",
         "--out", str(tmp_path / "o")],
    )  # fmt: skip
    assert res.exit_code == 2, res.output
    r = plausibility.RANGES[dotted]
    assert f"{dotted} = {value!r}" in res.output and r.text() in res.output
    assert r.reason[:20] in res.output
    assert not (tmp_path / "o").exists()
    with pytest.raises(VehicleError, match="outside the plausible range"):
        Vehicle.default().with_values({dotted: value})


def test_params_json_gives_each_range_its_reason():
    res = runner.invoke(app, ["params", "--json"])
    assert res.exit_code == 0
    data = json.loads(res.output)
    for name, r in plausibility.RANGES.items():
        assert data[name]["range_reason"] == r.reason
        assert (data[name]["lower"], data[name]["upper"]) == (r.low, r.high)


# ----------------------------------------------------------------------------- derived
def test_derived_checks_name_the_fields_involved():
    cases = [
        ({"pneumatics.main_tank_pressure": 2e5}, ["main_tank_pressure", "effective_area"]),
        ({"air_spring.rubber_stiffness": 1e5}, ["rubber_stiffness", "rubber_free_height"]),
        (
            {"car_body.mass": 4000.0},
            ["static air spring pressure", "car_body.mass", "effective_area"],
        ),
        ({"bogie.primary_stiffness": 4e4}, ["primary_stiffness", "spring_seat_height"]),
        (
            {"leveling_valve.lever_length": 1.0, "leveling_valve.dead_zone_deg": 15.0},
            ["dead_zone_deg", "lever_length", "air_column_height"],
        ),
    ]
    for values, names in cases:
        with pytest.raises(VehicleError) as err:
            Vehicle.default().with_values(values)
        for name in names:
            assert name in str(err.value), (values, str(err.value))


def test_derived_checks_against_hand_numbers():
    """The static pressure limit is m g / (4 A0) = main tank: just below it loads, just
    above it is refused (1 % either side, well clear of rounding)."""
    veh = Vehicle.default()
    limit_mass = (
        4.0 * veh.pneumatics.main_tank_pressure * veh.air_spring.effective_area / veh.gravity
    )
    # keep the rubber and the primary springs out of it: stiff enough for the load
    stiff = {"air_spring.rubber_stiffness": 1e8, "bogie.primary_stiffness": 1e8}
    veh.with_values({**stiff, "car_body.mass": 0.99 * limit_mass})
    with pytest.raises(VehicleError, match="main_tank_pressure"):
        veh.with_values({**stiff, "car_body.mass": 1.01 * limit_mass})
    # the dead-zone edge at L lambda_dz = h1_ref: refused at 1 % beyond
    lever = 0.8
    edge_deg = math.degrees(veh.air_spring.air_column_height / lever)
    veh.with_values(
        {"leveling_valve.lever_length": lever, "leveling_valve.dead_zone_deg": 0.99 * edge_deg}
    )
    with pytest.raises(VehicleError, match="could never open"):
        veh.with_values(
            {"leveling_valve.lever_length": lever, "leveling_valve.dead_zone_deg": 1.01 * edge_deg}
        )


def test_primary_check_only_with_frames_on_primary():
    # the seed's frames are fixed: the primary springs only share out the wheel loads
    # 4e4 N/m: the static 33 kN per axle-box spring would deflect it 0.83 m > 0.62 m
    Vehicle.seed().with_values({"bogie.primary_stiffness": 4e4})
    with pytest.raises(VehicleError, match="primary_stiffness"):
        Vehicle.default().with_values({"bogie.primary_stiffness": 4e4})


# ----------------------------------------------------------------------------- TOML files
def test_bom_toml_is_accepted(tmp_path):
    path = tmp_path / "bom.toml"
    path.write_bytes(b"\xef\xbb\xbf" + b'name = "with bom"\n[sub_tank]\nvolume = 0.05\n')
    veh = Vehicle.from_toml(path)
    assert veh.name == "with bom" and veh.sub_tank.volume == 0.05
    res = runner.invoke(app, ["params", "--vehicle", str(path)])
    assert res.exit_code == 0, res.output


@pytest.mark.parametrize(
    "text,needle",
    [
        ("[bogie]\nframes_on_primary = 1\n", "bogie.frames_on_primary = 1: must be true or false"),
        ("[bogie]\nframes_on_primary = 0.0\n", "bogie.frames_on_primary = 0.0: must be true"),
        ('[bogie]\nframes_on_primary = "yes"\n', "not text"),
        ('[sub_tank]\nvolume = "0.04"\n', "must be a number, not text"),
        ("[sub_tank]\nvolume = true\n", "must be a number, not a boolean"),
        ("gravity = [9.8]\n", "gravity"),
        ("name = 5\n", "name"),
        ("car_body = 5\n", "car_body"),
    ],
)
def test_toml_types_are_strict(tmp_path, text, needle):
    path = tmp_path / "car.toml"
    path.write_text(text)
    with pytest.raises(VehicleError) as err:
        Vehicle.from_toml(path)
    assert needle in str(err.value)
    res = runner.invoke(app, ["params", "--vehicle", str(path)])
    assert res.exit_code == 2 and "Traceback" not in res.output


def test_api_switch_needs_a_bool():
    with pytest.raises(VehicleError, match="must be true or false"):
        Vehicle.default().with_values({"bogie.frames_on_primary": 1})
    off = Vehicle.default().with_values({"bogie.frames_on_primary": False})
    assert off.bogie.frames_on_primary is False
    # a numpy boolean (a case table's column) is a true/false; a numpy float is not
    off = Vehicle.default().with_values({"bogie.frames_on_primary": np.bool_(False)})
    assert off.bogie.frames_on_primary is False
    with pytest.raises(VehicleError, match="must be true or false"):
        Vehicle.default().with_values({"bogie.frames_on_primary": np.float64(1.0)})


def test_huge_toml_of_unknown_sections_is_refused_before_parsing(tmp_path):
    """20 MB of unknown sections: refused from its size, without reading it (memory
    bounded), with the bound in a short message."""
    path = tmp_path / "big.toml"
    line = b"[unknown_section_%08d]\nkey = 1\n"
    with path.open("wb") as f:
        for i in range(20 * 2**20 // len(line % 0) + 1):
            f.write(line % i)
    assert path.stat().st_size > 20 * 2**20
    tracemalloc.start()
    try:
        with pytest.raises(VehicleError) as err:
            Vehicle.from_toml(path)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    message = str(err.value)
    assert f"at most {MAX_VEHICLE_FILE_BYTES / 2**20:.0f} MB" in message
    assert len(message) < 400  # one line a user can read (the file name plus the bound)
    assert peak < 2 * 2**20  # nothing of the 20 MB held: far below the file's size
    res = runner.invoke(app, ["params", "--vehicle", str(path)])
    assert res.exit_code == 2 and len(res.output) < 600


def test_many_unknown_keys_give_a_short_message(tmp_path):
    """Below the size bound, 20 000 unknown sections are parsed and named in one short
    line: the first one with what is allowed, three more and a count."""
    path = tmp_path / "many.toml"
    path.write_text("".join(f"[nope_{i}]\nkey = 1\n" for i in range(20_000)))
    assert path.stat().st_size < MAX_VEHICLE_FILE_BYTES
    with pytest.raises(VehicleError) as err:
        Vehicle.from_toml(path)
    message = str(err.value)
    assert "unknown key 'nope_0'" in message and "19996 more" in message
    assert len(message) < 1000  # the allowed sections are listed once (~300 characters)
    assert "\n" not in message


def test_long_values_and_keys_are_cut_in_messages(tmp_path):
    path = tmp_path / "car.toml"
    path.write_text(f'[sub_tank]\nvolume = "{"x" * 100_000}"\n[{"k" * 100_000}]\na = 1\n')
    with pytest.raises(VehicleError) as err:
        Vehicle.from_toml(path)
    assert len(str(err.value)) < 1000


@pytest.mark.parametrize(
    "text", ["a = " + "[" * 100_000 + "]" * 100_000, "a = " + "{b=" * 50_000 + "1" + "}" * 50_000]
)
def test_deeply_nested_toml_is_refused(tmp_path, text):
    path = tmp_path / "deep.toml"
    path.write_text(text + "\n")
    with pytest.raises(VehicleError, match="nested too deeply"):
        Vehicle.from_toml(path)


def _run_with_timeout(fn, timeout_s: float):
    """Run ``fn`` in a thread; fail (not hang) if it has not returned in ``timeout_s``."""
    box: dict[str, object] = {}

    def target():
        try:
            box["value"] = fn()
        except BaseException as exc:  # noqa: BLE001 -- handed back to the test
            box["error"] = exc

    thread = threading.Thread(target=target, daemon=True)
    thread.start()
    thread.join(timeout_s)
    assert not thread.is_alive(), "reading the vehicle file hangs"
    return box


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs on this platform")
@pytest.mark.parametrize("name", ["car.toml", "car"])
def test_fifo_vehicle_is_refused_without_hanging(tmp_path, name):
    fifo = tmp_path / name
    os.mkfifo(fifo)
    assert stat.S_ISFIFO(os.stat(fifo).st_mode)
    # 30 s: a refusal takes milliseconds; a blocking open would wait forever
    box = _run_with_timeout(lambda: Vehicle.load(str(fifo)), 30.0)
    assert isinstance(box.get("error"), VehicleError), box
    assert "FIFO" in str(box["error"]) and "regular file" in str(box["error"])
    box = _run_with_timeout(lambda: runner.invoke(app, ["params", "--vehicle", str(fifo)]), 30.0)
    assert box["value"].exit_code == 2 and "FIFO" in box["value"].output


def test_directory_and_device_are_refused(tmp_path):
    (tmp_path / "d.toml").mkdir()
    with pytest.raises(VehicleError, match="is a folder"):
        Vehicle.from_toml(tmp_path / "d.toml")
    if sys.platform != "win32" and Path("/dev/zero").exists():
        with pytest.raises(VehicleError, match="is a character device"):
            Vehicle.from_toml("/dev/zero")  # endless: read, it would never end
    with pytest.raises(VehicleError, match="not found"):
        Vehicle.from_toml(tmp_path / "missing.toml")


# ----------------------------------------------------------------------------- provenance
def test_builtin_labels_and_sources():
    assert Vehicle.seed().label == Vehicle.seed().name
    assert Vehicle.seed().source == "built-in seed (the paper's model)"
    assert Vehicle.default().source == "built-in default (the car as built)"
    assert Vehicle.seed().changed_fields() == () and Vehicle.default().changed_fields() == ()
    # the two built-ins differ in exactly the fields Vehicle.seed() sets
    seed_on_default = Vehicle.from_dict({**Vehicle.seed().to_dict(), "base": "default"})
    assert set(seed_on_default.changed_fields()) == {
        "bogie.frames_on_primary", "sub_tank.laminar_resistance", "lateral_damper.damping",
        "traction_link.stiffness", "traction_link.damping",
    }  # fmt: skip


def test_provenance_follows_the_values_of_a_copy():
    """The flat values behind the provenance are cached on the vehicle; a pydantic copy
    with other fields carries that cache along and must not reuse it."""
    veh = Vehicle.seed()
    assert veh.changed_fields() == ()  # fills the cache
    sub_tank = veh.sub_tank.model_copy(update={"volume": 0.05})
    copy = veh.model_copy(update={"sub_tank": sub_tank})
    assert copy.changed_fields() == ("sub_tank.volume",)
    assert veh.changed_fields() == () and veh.source == "built-in seed (the paper's model)"


def test_seed_with_changes_is_not_labelled_as_the_seed():
    veh = Vehicle.seed().with_values({"bogie.primary_damping": 1e4, "sub_tank.volume": 0.05})
    assert veh.changed_fields() == ("sub_tank.volume", "bogie.primary_damping")
    assert veh.label.startswith(Vehicle.seed().name + " with 2 changed values: ")
    assert "bogie.primary_damping" in veh.label and "sub_tank.volume" in veh.label
    assert "with 2 changed values" in veh.source and veh.source.startswith("built-in seed")
    # changing a value back to the seed's leaves an unchanged seed
    back = veh.with_values({"bogie.primary_damping": 1.5e4, "sub_tank.volume": 0.04})
    assert back.label == Vehicle.seed().name and back == Vehicle.seed()
    # provenance is not part of the values: equal values are equal vehicles
    assert Vehicle.from_dict(Vehicle.seed().to_dict()) == Vehicle.seed()
    assert Vehicle.from_dict(Vehicle.seed().to_dict()).base == "seed"


def test_file_provenance_in_summary_and_cli(tmp_path):
    path = _write(tmp_path / "car.toml", {"base": "seed", "bogie": {"primary_damping": 1e4}})
    veh = Vehicle.from_toml(path)
    assert veh.source_file == str(path) and veh.base == "seed"
    assert veh.source == (
        f"file {path}: built-in seed (the paper's model) with 1 changed value: "
        "bogie.primary_damping"
    )
    res = runner.invoke(
        app,
        ["run", "--vehicle", str(path), "--duration", "3", "--end-window", "1",
         "--out", str(tmp_path / "o")],
    )  # fmt: skip
    assert res.exit_code == 0, res.output
    shown = " ".join(res.output.split())  # the console wraps long lines
    assert "with 1 changed value: bogie.primary_damping" in shown
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert summary["vehicle_source"] == veh.source
    assert summary["vehicle_name"] == Vehicle.seed().name
    # a file of the seed's own values is the seed, from a file
    Vehicle.seed().to_toml(tmp_path / "seed.toml")
    same = Vehicle.from_toml(tmp_path / "seed.toml")
    assert same == Vehicle.seed() and same.source.endswith(
        "built-in seed (the paper's model), unchanged"
    )


def test_user_named_vehicle_label_carries_its_source(tmp_path):
    path = _write(tmp_path / "mine.toml", {"name": "line 3 car", "sub_tank": {"volume": 0.05}})
    veh = Vehicle.from_toml(path)
    assert veh.label == (
        f"line 3 car (file {path}: built-in default (the car as built) with 1 changed "
        "value: sub_tank.volume)"
    )


# ----------------------------------------------------------------------------- control characters
def test_printable_escapes_controls_and_cuts():
    assert (
        printable("a\x1b[31mred\nline\r\t\x7f\u202eb") == "a\\x1b[31mred\\nline\\r\\t\\x7f\\u202eb"
    )
    assert printable("Zürich 東京") == "Zürich 東京"
    assert printable("x" * 300) == "x" * 200 + "... (100 more characters)"
    assert printable("x" * 300, None) == "x" * 300
    assert printable(5) == "5"


def test_escape_codes_in_a_vehicle_name_never_reach_the_terminal_or_report(tmp_path):
    name = "evil\x1b[2J\x1b]0;title\x07\nsecond line"
    path = _write(tmp_path / "car.toml", {"name": name})
    res = runner.invoke(app, ["params", "--vehicle", str(path)])
    assert res.exit_code == 0 and "\x1b" not in res.output and "\x07" not in res.output
    first = res.output.splitlines()[0]
    assert first.startswith("# vehicle: evil\\x1b[2J") and "second line" in first
    res = runner.invoke(
        app,
        ["run", "--vehicle", str(path), "--duration", "3", "--end-window", "1",
         "--out", str(tmp_path / "o")],
    )  # fmt: skip
    assert res.exit_code == 0 and "\x1b" not in res.output, res.output
    # the name is kept as given in the JSON (escaped by JSON itself)
    raw = (tmp_path / "o" / "summary.json").read_text()
    assert "\x1b" not in raw and json.loads(raw)["vehicle_name"] == name
    from lvsim.output.report import render_report

    page = render_report("t", what="run", vehicle=Vehicle.from_toml(path).label)
    assert "\x1b" not in page and "evil\\x1b[2J" in page


# ----------------------------------------------------------------------------- property
def _numeric() -> list[str]:
    return sorted(plausibility.RANGES)


@st.composite
def plausibility_vehicle(draw) -> dict[str, float]:
    """One to four fields changed from ``default`` or ``seed``: inside their ranges
    (log-uniform where the range is positive), on a bound, or beyond it."""
    values: dict[str, float] = {}
    for _ in range(draw(st.integers(1, 4))):
        name = draw(st.sampled_from(_numeric()))
        r = plausibility.RANGES[name]
        kind = draw(st.sampled_from(["inside", "inside", "inside", "bound", "beyond"]))
        if kind == "inside":
            if r.low > 0.0:
                x = math.exp(draw(st.floats(math.log(r.low), math.log(r.high))))
            else:
                x = draw(st.floats(r.low, r.high))
            x = min(max(x, r.low), r.high)
        elif kind == "bound":
            x = draw(st.sampled_from([r.low, r.high]))
        else:
            span = r.high - r.low
            x = draw(
                st.sampled_from(
                    [r.low - 0.01 * span, r.high + 0.01 * span, r.high * 10.0, -r.high, 1e-9, 1e9]
                )
            )
        values[name] = float(x)
    return values


def _expected_refusal(base: Vehicle, values: dict[str, float]) -> bool:
    if not all(plausibility.RANGES[k].contains(v) for k, v in values.items()):
        return True
    data = base.model_dump()
    for k, v in values.items():
        if "." in k:
            sec, f = k.split(".", 1)
            data[sec][f] = v
        else:
            data[k] = v
    probe = Vehicle.model_construct(
        **{
            k: (getattr(base, k).model_construct(**v) if isinstance(v, dict) else v)
            for k, v in data.items()
        }
    )
    return bool(plausibility.derived_problems(probe))


def _static_wheel_load(veh: Vehicle) -> float:
    """(m g / 2 + m_f g + 2 m_w g) / 4: a quarter of one bogie's weight share [N]."""
    g = veh.gravity
    return (
        veh.car_body.mass * g / 2 + veh.bogie.frame_mass * g + 2 * veh.bogie.wheelset_mass * g
    ) / 4


def check_plausible_outputs(veh: Vehicle, out: Path) -> None:
    """Every written number is physically plausible: wheel loads within 0..3 Q0,
    gauge pressures within 0..main tank, air masses within 0..10 x their start."""
    ts = pd.read_csv(out / "timeseries.csv")
    summary = json.loads((out / "summary.json").read_text())
    q0 = _static_wheel_load(veh)
    wheels = ts[[c for c in ts.columns if c.startswith("wheel_load_axle")]].to_numpy()
    assert wheels.shape[1] == 8
    assert wheels.min() >= 0.0 and wheels.max() <= 3.0 * q0, (wheels.min(), wheels.max(), q0)
    p_main = veh.pneumatics.main_tank_pressure
    for n in range(1, 5):
        for col in (f"p{n}_pa", f"psub{n}_pa"):
            p = ts[col].to_numpy()
            assert p.min() >= 0.0 and p.max() <= p_main, (col, p.min(), p.max(), p_main)
        mass = ts[f"air_mass{n}_kg"].to_numpy()
        assert mass.min() >= 0.0 and mass.max() <= 10.0 * mass[0], (n, mass.min(), mass.max())
    assert (
        0.0
        <= summary["air_from_main_tank_kg"]
        <= 10.0 * ts[[f"air_mass{n}_kg" for n in range(1, 5)]].iloc[0].sum()
    )
    for key in ("dp_start_pa", "dp_peak_pa", "dp_end_pa"):
        assert all(abs(x) <= p_main for x in summary[key]), key


def _property_case(base_name: str, values: dict[str, float], scaled_force: bool) -> None:
    base = Vehicle.builtin(base_name)
    refuse = _expected_refusal(base, values)
    try:
        veh = base.with_values(values)
    except VehicleError:
        assert refuse, values
        return
    assert not refuse, values
    with work_dir() as root:
        path = root / "car.toml"
        veh.to_toml(path)
        # the default 20 kN, or the seed's test force for this car: m g 105/1120 (the
        # lateral force of a 105 mm cant on 1120 mm; 20 kN for the seed's car)
        force = veh.car_body.mass * veh.gravity * 105.0 / 1120.0 if scaled_force else 20e3
        args = ["run", "--vehicle", "car.toml", "--duration", "40", "--end-window", "5"]
        args += ["--peak-force", repr(force)]
        res = invoke_checked(root, [*args, "--out", "out", "--csv", "--quiet"], ["out"])
        if res.exit_code == 1:  # a clean run failure: said so, and no numbers written
            assert "simulation failed" in res.output, (values, res.output)
            assert not (root / "out" / "summary.json").exists()
            return
        assert res.exit_code == 0, (values, res.output)
        check_plausible_outputs(veh, root / "out")


@fuzz_settings(8)
@given(st.sampled_from(["default", "seed"]), plausibility_vehicle(), st.booleans())
def test_property_refused_or_plausible(base_name, values, scaled_force):
    """Refused (VehicleError, exactly when a value is out of range or a derived check
    fails), or a 40 s lateral test that exits 0 writes physically plausible numbers
    (or fails cleanly with exit 1 and writes none)."""
    _property_case(base_name, values, scaled_force)


@pytest.mark.slow
@fuzz_settings(150)
@given(st.sampled_from(["default", "seed"]), plausibility_vehicle(), st.booleans())
def test_property_refused_or_plausible_many(base_name, values, scaled_force):
    _property_case(base_name, values, scaled_force)


def test_default_vehicle_outputs_are_plausible():
    # the checker itself on the built-in car: it must pass there (and it can fail:
    # see test_plausibility_checker_can_fail)
    _property_case("default", {}, False)


def test_plausibility_checker_can_fail(tmp_path):
    veh = Vehicle.default()
    res = runner.invoke(
        app, ["run", "--duration", "3", "--end-window", "1", "--out", str(tmp_path / "o"), "--csv"]
    )
    assert res.exit_code == 0
    ts = pd.read_csv(tmp_path / "o" / "timeseries.csv")
    ts.loc[1, "p1_pa"] = veh.pneumatics.main_tank_pressure * 1.01
    ts.to_csv(tmp_path / "o" / "timeseries.csv", index=False)
    with pytest.raises(AssertionError):
        check_plausible_outputs(veh, tmp_path / "o")


def test_sweep_manifest_records_the_vehicle_source(tmp_path):
    path = _write(tmp_path / "car.toml", {"base": "seed", "sub_tank": {"volume": 0.05}})
    csv = tmp_path / "cases.csv"
    csv.write_text("case,e1_mm,e2_mm,e3_mm,e4_mm\n1,0,0,0,0\n", encoding="utf-8")
    out = tmp_path / "out"
    r = runner.invoke(
        app, ["sweep", "--cases", str(csv), "--rate", "4000", "--duration", "110",
              "--vehicle", str(path), "--workers", "1", "--out", str(out), "--quiet"],
    )  # fmt: skip
    assert r.exit_code == 0, r.output
    manifest = json.loads((out / "sweep.json").read_text())
    assert manifest["vehicle_name"] == Vehicle.seed().name  # the key as before
    assert manifest["vehicle_source"] == Vehicle.from_toml(path).source
    assert "with 1 changed value: sub_tank.volume" in manifest["vehicle_source"]


@pytest.mark.parametrize(
    ("build", "words"),
    [
        (lambda: Vehicle(name=3), "name = 3"),
        (lambda: Vehicle(car_body={"mass": -1}), "car_body.mass = -1"),
        (lambda: Vehicle(gravity="9.81"), "gravity"),
        (lambda: vehicle_parts.CarBody(mass=-1.0), "car_body.mass = -1"),
        (lambda: vehicle_parts.Bogie(frames_on_primary=1), "bogie.frames_on_primary"),
        (lambda: vehicle_parts.SubTank(volum=0.1), "unknown key 'sub_tank.volum'"),
    ],
)
def test_python_constructors_raise_vehicle_errors_naming_the_field(build, words):
    """Built from Python, a vehicle or a section with a wrong type or value raises
    lvsim's VehicleError (never pydantic's ValidationError) with the file's wording."""
    with pytest.raises(VehicleError) as err:
        build()
    assert type(err.value) is VehicleError
    assert words in str(err.value) and "\n" not in str(err.value)
