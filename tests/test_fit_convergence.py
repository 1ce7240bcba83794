"""Convergence of the fit and its interval Jacobian (issue 28: why the ``seed``
intervals under-covered), and the ``--fitted`` options of advise and tolerance.

The optimizer pieces run on residual functions whose optimum is known in
closed form (a linear least-squares problem, a double well), through a fake
evaluator, so each check is independent of the vehicle model; the sampling
of the model's bin means is checked against a run with many more samples.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from typer.testing import CliRunner

import lvsim
from lvsim.cli import app
from lvsim.errors import FitError
from lvsim.measured.fit import FitOptions, prepare_target
from lvsim.measured.fit.driver import _StagedFit
from lvsim.measured.fit.parameters import ParameterSpace
from lvsim.measured.fit.residuals import simulate_target
from lvsim.measured.synth import SensorModel, synthesize_record, write_record
from lvsim.scenarios.lateral_test import ForcePattern

runner = CliRunner()
AREAS = ["leveling_valve.inlet_area", "leveling_valve.exhaust_area"]


class _FakeEvaluator:
    """Residuals ``fn(u, stage)`` of the scaled parameters, as the fit's Evaluator."""

    def __init__(self, space: ParameterSpace, fn):
        self.space, self.fn = space, fn
        self.failed_runs, self.first_failure, self.runs = 0, "", 0

    def evaluate(self, points, stage="all", subset=None):  # one target: subset ignored
        out = []
        for v in points:
            u = np.log(np.array([v[n] for n in self.space.names]) / self.space.x0)
            out.append(np.asarray(self.fn(u, stage), dtype=float))
            self.runs += 1
        return out


def _space() -> ParameterSpace:
    return ParameterSpace.build(AREAS, lvsim.Vehicle.default(), 10.0)


def test_central_jacobian_matches_the_analytic_derivative_also_at_a_bound():
    space = _space()

    def fn(u, stage):
        return np.array([np.sin(u[0]) * u[1], u[0] ** 2 + 3.0 * u[1], np.exp(u[1])])

    fit = _StagedFit(space, _FakeEvaluator(space, fn), FitOptions(), None)
    for u in (np.array([0.3, -0.2]), np.array([0.1, space.u_hi[1]])):  # the second on a bound
        j = fit.central_jacobian(u, "all", 0.01)
        exact = np.array(
            [[math.cos(u[0]) * u[1], math.sin(u[0])], [2.0 * u[0], 3.0], [0.0, math.exp(u[1])]]
        )
        h = math.log1p(0.01)
        # inside: central differences err by at most h^2 / 6 max|f'''| (|f'''| <= 2.3 for
        # sin(u0) u1 with u1 up to 2.3, < 1 for exp(-0.2)); on the bound the column is
        # one-sided, h / 2 f'' (0.05 for exp(2.3) = 10; h f'' as the bound)
        tol = np.full((3, 2), h**2 / 6.0 * 2.5)
        if u[1] == space.u_hi[1]:
            tol[:, 1] = h * math.exp(u[1])
        assert np.all(np.abs(j - exact) <= tol), (j, exact)


def test_polish_reaches_the_least_squares_solution_of_a_linear_problem():
    rng = np.random.default_rng(4)
    m = rng.standard_normal((30, 2))
    u_true = np.array([0.12, -0.07])
    b = m @ u_true + 0.01 * rng.standard_normal(30)
    space = _space()
    opts = FitOptions(loss="linear", stages=("all",), scan_factors=(), max_evaluations=40)
    fit = _StagedFit(space, _FakeEvaluator(space, lambda u, st: m @ u - b), opts, None)
    u = fit.polish(np.array([0.5, 0.4]))
    exact = np.linalg.lstsq(m, b, rcond=None)[0]
    # linear residuals: a Gauss-Newton step is exact, so only the finite differences
    # (exact for a linear map, up to round-off ~1e-12 / 1e-2) and the stop leave a gap
    assert np.allclose(u, exact, atol=1e-6), (u, exact)
    assert any(s["stage"].startswith("polish") for s in fit.stages_log)
    # switched off it is the identity
    off = _StagedFit(
        space,
        _FakeEvaluator(space, lambda u, st: m @ u - b),
        FitOptions(loss="linear", stages=("all",), polish_rounds=0),
        None,
    )
    assert np.array_equal(off.polish(np.array([0.5, 0.4])), [0.5, 0.4])


def _double_well(u, stage):
    """The "ramp" window pulls u0 to -0.7; the whole record has its global minimum
    (cost 0) at u0 = 0.3 and a local one near u0 = -0.6, the barrier near -0.15."""
    if stage == "ramp":
        return np.array([5.0 * (u[0] + 0.7), u[1] - 0.1])
    return np.array([(u[0] - 0.3) * (u[0] + 0.6), 0.2 * (u[0] - 0.3), u[1] - 0.1])


@pytest.mark.parametrize("restart", [True, False])
def test_restart_from_the_start_values_leaves_the_wrong_basin(restart):
    space = _space()
    opts = FitOptions(loss="linear", stages=("ramp", "all"), scan_factors=(), restart=restart)
    fit = _StagedFit(space, _FakeEvaluator(space, _double_well), opts, None)
    u, *_ = fit.run()
    # the staged path ends in the local well (u0 about -0.6); the restart from u = 0
    # (inside the global basin) ends at 0.3; both to the optimizer's xtol (1e-3)
    if restart:
        assert abs(u[0] - 0.3) < 1e-3
        assert any(s["stage"] == "restart (all)" for s in fit.stages_log)
    else:
        assert u[0] < -0.5
    assert abs(u[1] - 0.1) < 1e-3


def test_fit_options_of_the_convergence_are_validated():
    for kw, text in [
        ({"polish_rounds": -1}, "polish_rounds"),
        ({"polish_rounds": 1.5}, "polish_rounds"),
        ({"ci_diff_step": 0.6}, "ci_diff_step"),
        ({"ci_diff_step": 0.0}, "ci_diff_step"),
        ({"polish_diff_step": math.nan}, "polish_diff_step"),
        ({"restart": "yes"}, "restart"),
        ({"polish_factors": (0.0,)}, "scan_factors"),
    ]:
        with pytest.raises(FitError, match=text):
            FitOptions(**kw)


def test_twenty_samples_per_bin_bring_the_bin_means_close_to_a_fine_run(tmp_path):
    # the seed's pure orifice: fast pressure changes at every valve event
    veh = lvsim.Vehicle.builtin("seed")
    shape = ForcePattern.from_points([(0, 0), (5, 0), (12, 1), (22, 1), (29, 0), (40, 0)])
    rec = synthesize_record(veh, (1.0, -1.0, 0.5, 0.0), 20e3, shape, 40.0, SensorModel(), seed=3)
    tgt = prepare_target(write_record(rec, tmp_path / "s.csv"), veh, FitOptions(workers=1))
    fine, _ = simulate_target(veh, tgt, samples_per_bin=160)
    err = {}
    for k in (5, 20):
        p, _ = simulate_target(veh, tgt, samples_per_bin=k)
        err[k] = float(np.sqrt(np.mean((p - fine) ** 2)))
    # the bin mean takes the model as linear between samples: the error falls with the
    # sample spacing, at least as 1/k (kinks at valve events) from 5 to 20 samples: 4x
    # (measured 10 Pa against 0.6 Pa RMS: the 1/k^2 of a smooth signal)
    assert err[20] < err[5] / 4.0, err


# ------------------------------------------------------------------ --fitted (CLI)


@pytest.fixture(scope="module")
def fit_folder(tmp_path_factory):
    folder = tmp_path_factory.mktemp("fitted")
    shape = ForcePattern.from_points([(0, 0), (8, 0), (18, 1), (38, 1), (48, 0), (80, 0)])
    rec = synthesize_record(None, (1.5, -0.5, 0.7, 2.0), 20e3, shape, 80.0, SensorModel(), seed=5)
    path = write_record(rec, folder / "rec.csv")
    out = folder / "fit"
    res = runner.invoke(
        app,
        ["fit", str(path), "--params", "alpha_in", "--out", str(out), "--workers", "1",
         "--stages", "ramp,all", "--max-evaluations", "8", "--quiet"],
    )  # fmt: skip
    assert res.exit_code == 0, res.output
    return out


def test_fitted_option_refuses_bad_input(tmp_path, fit_folder):
    cases = [
        (["advise", "--rods", "1,0,0,1", "--fitted", str(tmp_path)], "missing"),
        (["advise", "--rods", "1,0,0,1", "--fitted", str(fit_folder / "fit.html")], "--fitted"),
        (
            ["advise", "--rods", "1,0,0,1", "--fitted", str(fit_folder), "--vehicle", "seed"],
            "exclude each other",
        ),
        (["tolerance", "--rod-tolerance", "1", "--fitted", str(tmp_path)], "missing"),
    ]
    for args, text in cases:
        res = runner.invoke(app, [*args, "--out", str(tmp_path / "o")])
        assert res.exit_code == 2, res.output
        assert text in res.stderr and "Traceback" not in res.output


@pytest.mark.slow  # 3 advice runs, 4 tolerance studies (20 cases) of the default car
def test_advise_and_tolerance_take_a_fitted_car_with_its_bands(tmp_path, fit_folder):
    out = tmp_path / "adv"
    res = runner.invoke(
        app,
        ["advise", "--rods", "1.5,-0.5,0.7,2.0", "--fitted", str(fit_folder / "fit_summary.json"),
         "--samples", "2", "--duration", "125", "--out", str(out)],
    )  # fmt: skip
    assert res.exit_code == 0, res.output
    bands = json.loads((out / "fitted_bands.json").read_text())
    assert bands["parameters"] == ["leveling_valve.inlet_area"]
    summary = json.loads((fit_folder / "fit_summary.json").read_text())
    assert bands["vehicle"] == lvsim.Vehicle.from_toml(fit_folder / "fitted_vehicle.toml").name
    assert summary["parameters"][0]["ci90_low"] is not None
    for b in bands["bands"].values():
        assert b["band90_low"] <= b["value"] <= b["band90_high"]
        assert math.isfinite(b["sd"])
    adv = json.loads((out / "advice.json").read_text())
    assert adv  # the usual advice files are written too
    out = tmp_path / "tol"
    res = runner.invoke(
        app,
        ["tolerance", "--rod-tolerance", "2", "--cases", "20", "--duration", "40", "--workers",
         "1", "--fitted", str(fit_folder), "--out", str(out), "--quiet"],
    )  # fmt: skip
    assert res.exit_code == 0, res.output
    tb = json.loads((out / "fitted_bands.json").read_text())
    tol = json.loads((out / "tolerance.json").read_text())
    # the study's files are the fitted vehicle's, and the band's centre is its number
    assert tol["vehicle"] == tb["vehicle"]
    q95 = tb["bands"]["worst_imbalance_q95"]
    assert q95["value"] == pytest.approx(tol["worst_imbalance"]["q95"], rel=1e-12)
    assert q95["band90_low"] <= q95["value"] <= q95["band90_high"]
    manifest = json.loads((out / "lvsim-manifest.json").read_text())
    assert "fitted_bands.json" in json.dumps(manifest)
