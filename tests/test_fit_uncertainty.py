"""Intervals, identifiability and prediction bands of the fit (issue 28).

The interval machinery is checked against problems whose answer is known
independently: a linear least-squares problem with AR(1) noise (the true
sampling distribution of the estimate is known, so coverage can be counted),
the long-run variance of an AR(1) series in closed form, finite differences of
the robust loss, and Monte Carlo refits of the force pattern.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

import lvsim
from lvsim.cli import app
from lvsim.errors import FitError
from lvsim.measured.fit import FitOptions, FittedCar, force_pattern_from_record
from lvsim.measured.fit.identifiability import identifiability_from_jacobian
from lvsim.measured.fit.inputs import pattern_covariance, perturbed_pattern, shifted_pattern
from lvsim.measured.fit.parameters import ParameterSpace
from lvsim.measured.fit.residuals import robust_cost
from lvsim.measured.fit.targets import FitTarget
from lvsim.measured.fit.uncertainty import (
    Z90,
    andrews_bandwidth,
    check_ci_method,
    hac_covariance,
    loss_weights,
    parameter_intervals,
)
from lvsim.measured.synth import SensorModel, synthesize_record, write_record
from lvsim.scenarios.lateral_test import ForcePattern

runner = CliRunner()

SHORT = ForcePattern.from_points([(0, 0), (10, 0), (25, 1), (55, 1), (70, 0), (120, 0)])  # [-]
AREAS = ["leveling_valve.inlet_area", "leveling_valve.exhaust_area"]


def _ar1(rng: np.random.Generator, n: int, rho: float, size: tuple = ()) -> np.ndarray:
    """AR(1) noise of unit innovation variance along the first axis."""
    e = rng.standard_normal((n, *size))
    x = np.empty_like(e)
    x[0] = e[0] / math.sqrt(1.0 - rho**2)
    for i in range(1, n):
        x[i] = rho * x[i - 1] + e[i]
    return x


def _fake_targets(n_bins: int) -> list[FitTarget]:
    """A target shell with ``n_bins`` bins (pressures only: levers left out) and no inputs."""
    pat = ForcePattern.from_points([(0.0, 0.0), (n_bins * 0.5, 0.0)])
    z = np.zeros((n_bins, 4))
    return [
        FitTarget(
            name="linear",
            source="linear",
            duration_s=n_bins * 0.5,
            rods_mm=(0.0, 0.0, 0.0, 0.0),
            pattern=pat,
            grid_s=(np.arange(n_bins) + 0.5) * 0.5,
            pressure_change_pa=z,
            lever_mm=z,
            variation_pa=np.zeros(2),
            e_diag_deg=0.0,
        )
    ]


# ------------------------------------------------------------------ pieces


@pytest.mark.parametrize("loss", ["linear", "soft_l1", "huber", "cauchy", "arctan"])
def test_loss_weights_are_the_derivatives_of_the_robust_cost(loss):
    # psi r = d cost / d r and h = d(psi r) / d r, by central differences of the cost
    # the fit minimises (an independent implementation of rho)
    f = 0.1
    r = np.array([0.003, 0.05, 0.09, 0.11, 0.4, -0.7])
    psi, h = loss_weights(r, loss, f)
    eps = 1e-6

    def grad(x):
        return np.array(
            [
                (
                    robust_cost(np.array([xi + eps]), loss, f)
                    - robust_cost(np.array([xi - eps]), loss, f)
                )
                / (2 * eps)
                for xi in x
            ]
        )

    # central differences of a smooth function at a 1e-6 step: ~1e-9 relative
    np.testing.assert_allclose(psi * r, grad(r), rtol=1e-5, atol=1e-12)
    dpsi_r = (grad(r + 1e-5) - grad(r - 1e-5)) / 2e-5
    np.testing.assert_allclose(h, np.clip(dpsi_r, 0.0, None), rtol=1e-3, atol=1e-6)


def test_hac_covariance_recovers_the_long_run_variance_of_ar1():
    # the variance of the sum of n AR(1) samples is n sigma^2 / (1 - rho)^2 for large n
    rng = np.random.default_rng(4)
    rho, n = 0.6, 4000
    x = _ar1(rng, n, rho, (1,))
    bw = andrews_bandwidth(x)
    s = hac_covariance(x, bw)[0, 0]
    expected = n / (1.0 - rho) ** 2
    # Bartlett HAC with the Andrews bandwidth (~20 here): its relative sd at n = 4000
    # is about sqrt(4 bw / 3n) = 8 %, plus a small downward bias; 25 % is 3 sd
    assert s == pytest.approx(expected, rel=0.25)
    assert bw > 3  # correlated: more than a few lags
    white = rng.standard_normal((n, 1))
    assert andrews_bandwidth(white) <= 3  # white noise needs (almost) no lags
    # L = 1 is the plain sum of squares (centred)
    w = white - white.mean()
    assert hac_covariance(white, 1)[0, 0] == pytest.approx(float(w[:, 0] @ w[:, 0]), rel=1e-12)


def test_sandwich_intervals_hold_their_coverage_on_a_linear_problem_with_correlated_noise():
    # y = J u + e, e AR(1) with rho 0.8 along the bins (4 channels per bin): the least
    # squares estimate's true spread is known from the replications, so coverage counts.
    rng = np.random.default_rng(11)
    n_bins, reps, rho = 300, 300, 0.8
    t = np.linspace(0.0, 1.0, n_bins)
    base = np.column_stack([np.sin(3 * t) + 0.2, np.cos(5 * t), t**2])  # (n_bins, 3)
    jac = np.repeat(base, 4, axis=0) * np.tile([1.0, 0.7, 1.3, 0.9], n_bins)[:, None]
    targets = _fake_targets(n_bins)
    veh = lvsim.Vehicle.default()
    names = [*AREAS, "sub_tank.orifice_area"]
    space = ParameterSpace.build(names, veh, 10.0)
    opts = FitOptions(loss="linear", lever_scale_mm=math.inf)
    cover = np.zeros(3)
    cover_jac = np.zeros(3)
    for _ in range(reps):
        e = 0.01 * _ar1(rng, n_bins, rho, (4,)).ravel()
        u_hat, *_ = np.linalg.lstsq(jac, e, rcond=None)  # the truth is u = 0
        r = jac @ u_hat - e
        iv = parameter_intervals(space, u_hat, r, jac, targets, veh, opts)
        sd = np.sqrt(np.diag(iv.cov_u))
        cover += np.abs(u_hat) <= Z90 * sd
        s2 = r @ r / (r.size - 3)
        sd_jac = np.sqrt(np.diag(s2 * np.linalg.inv(jac.T @ jac)))
        cover_jac += np.abs(u_hat) <= Z90 * sd_jac
        # the interval in parameter units is u_hat +- 1.645 sd mapped through x0 exp(u)
        x0 = space.x0[0]
        assert iv.low[names[0]] == pytest.approx(x0 * math.exp(u_hat[0] - Z90 * sd[0]), rel=1e-9)
    share = cover / reps
    # 300 replications: binomial sd 1.7 %; HAC with an estimated bandwidth undercovers a
    # little at n = 300 and rho = 0.8 (its known small-sample bias), so 0.80 ... 0.97
    assert np.all(share >= 0.80) and np.all(share <= 0.97), share
    # the white-noise (Jacobian) interval misses badly with rho = 0.8: (1 + rho)/(1 - rho) = 9
    # times the variance, a coverage near 2 Phi(1.645 / 3) - 1 = 42 %
    assert np.all(cover_jac / reps < 0.6), cover_jac / reps


def test_intervals_refuse_bad_input_with_clear_messages():
    with pytest.raises(FitError, match="record-level bootstrap needs at least 2 records, got 1"):
        check_ci_method("records", 1)
    with pytest.raises(FitError, match="--ci-method 'jack'"):
        check_ci_method("jack", 3)
    with pytest.raises(FitError, match="ci_method"):
        FitOptions(ci_method="bootstrap")
    # a parameter that does not move the residuals gets no interval and says why (no NaN)
    rng = np.random.default_rng(2)
    n_bins = 50
    targets = _fake_targets(n_bins)
    jac = np.column_stack([rng.standard_normal(4 * n_bins), np.zeros(4 * n_bins)])
    r = 0.01 * rng.standard_normal(4 * n_bins)
    space = ParameterSpace.build(AREAS, lvsim.Vehicle.default(), 10.0)
    opts = FitOptions(lever_scale_mm=math.inf)
    iv = parameter_intervals(space, np.zeros(2), r, jac, targets, lvsim.Vehicle.default(), opts)
    assert iv.low[AREAS[1]] is None and iv.high[AREAS[1]] is None
    assert "zero sensitivity" in iv.notes[AREAS[1]]
    assert iv.low[AREAS[0]] < space.x0[0] < iv.high[AREAS[0]]


@pytest.mark.slow  # 50 free-knot pattern fits: about 30 s of CPU
def test_force_pattern_covariance_matches_monte_carlo_refits():
    # refit the pattern to 50 noise draws of the same trapezoid: the spread of the knot
    # times and values is what pattern_covariance predicts from one draw
    true = ForcePattern.from_points([(0, 0), (5, 0), (15, 20e3), (30, 20e3), (40, 0), (50, 0)])
    t = np.arange(0.0, 50.0 + 1e-9, 0.01)
    rng = np.random.default_rng(7)
    fits, predicted = [], None
    for _ in range(50):
        f = true.force_at(t) + rng.normal(0.0, 50.0, t.size)
        pat = force_pattern_from_record(t, f)
        if len(pat.times) != 6:
            continue  # a spare knot: not comparable knot by knot
        fits.append(np.concatenate([pat.times[1:5], pat.forces]))
        if predicted is None:
            predicted, _ = pattern_covariance(t, f, pat)
    fits = np.array(fits)
    assert len(fits) >= 20  # about half the draws keep exactly the six knots
    spread = fits.std(axis=0, ddof=1)
    # 20+ draws: a sample sd is good to ~16 %; the linearised covariance of the
    # free-knot fit is first order, so a factor 1.6 either way
    ratio = spread / predicted
    print("knot sd ratio (Monte Carlo / predicted):", np.round(ratio, 2), len(fits))
    assert np.all(ratio > 1 / 1.6) and np.all(ratio < 1.6), ratio


def test_perturbed_and_shifted_patterns():
    pat = ForcePattern.from_points([(0, 0), (5, 0), (15, 100), (30, 100), (40, 0)])
    moved = perturbed_pattern(pat, 1, 0.5)  # the second inner knot time
    assert moved.times[2] == 15.5 and moved.forces == pat.forces
    capped = perturbed_pattern(pat, 0, 100.0)  # a time stays between its neighbours
    assert pat.times[0] < capped.times[1] < pat.times[2]
    val = perturbed_pattern(pat, 3 + 2, 7.0)  # values after the 3 inner times
    assert val.forces[2] == 107.0
    shifted = shifted_pattern(pat, -3.0, pat.times[1])
    assert shifted.forces[:2] == pat.forces[:2]
    assert shifted.forces[2:] == tuple(f - 3.0 for f in pat.forces[2:])


def test_identifiability_from_a_known_jacobian():
    # column 0 strong and alone, columns 1 and 2 nearly collinear (only their sum is
    # seen), column 3 zero: determined, only in combination (x2), no effect
    rng = np.random.default_rng(3)
    n_bins = 200
    targets = _fake_targets(n_bins)
    targets[0].pressure_change_pa[:] = 10.0 * rng.standard_normal((n_bins, 4))  # 10 Pa noise
    a = rng.standard_normal(4 * n_bins)
    b = rng.standard_normal(4 * n_bins)
    jac = np.column_stack([a, b, b + 1e-4 * rng.standard_normal(4 * n_bins), np.zeros(4 * n_bins)])
    names = [*AREAS, "sub_tank.orifice_area", "sub_tank.volume"]
    opts = FitOptions(lever_scale_mm=math.inf)
    out = identifiability_from_jacobian(names, jac, None, targets, opts, np.ones(4, dtype=bool))
    status = [p["status"] for p in out.parameters]
    assert status == ["determined", "only in combination", "only in combination", "no effect"]
    assert "alpha_sub" in out.parameters[1]["combination"]
    assert abs(out.correlation[1, 2]) > 0.99
    # the noise is read back from the bin means: 10 Pa (second differences, MAD): 10 %
    assert out.noise[0]["pressure_pa"][0] == pytest.approx(10.0, rel=0.1)
    # the weakest direction is b - c, with a singular value far below the largest
    assert out.singular_values[-1] < 1e-3 * out.singular_values[0]


# ------------------------------------------------------------------ records, CLI


@pytest.fixture(scope="module")
def default_record(tmp_path_factory) -> Path:
    """A 120 s stationary-test record of the default car (the test of test_synth_fit)."""
    folder = tmp_path_factory.mktemp("unc")
    rec = synthesize_record(None, (1.5, -0.5, 0.7, 2.0), 20e3, SHORT, 120.0, SensorModel(), seed=10)
    return write_record(rec, folder / "rec.csv")


def test_check_flags_alpha_sub_on_default_and_determines_the_valve_areas(tmp_path, default_record):
    out = tmp_path / "chk"
    res = runner.invoke(
        app,
        ["fit", str(default_record), "--params", "alpha_in,alpha_ex,alpha_sub", "--check",
         "--out", str(out), "--quiet"],
    )  # fmt: skip
    assert res.exit_code == 0, res.output
    chk = json.loads((out / "fit_check.json").read_text())
    status = {p["alias"]: p["status"] for p in chk["parameters"]}
    assert status["alpha_in"] == "determined" and status["alpha_ex"] == "determined"
    assert status["alpha_sub"] == "not determined"
    assert "alpha_sub is not determined" in res.stderr
    # issue 28: +-15 % of alpha_sub moves the residual by < 0.1 Pa against 15 Pa of
    # noise; a 1 % change of an area by tens of Pa (RMS over the record)
    by = {p["alias"]: p for p in chk["parameters"]}
    assert (
        by["alpha_sub"]["pressure_rms_pa_per_pct"] < 0.1 * by["alpha_ex"]["pressure_rms_pa_per_pct"]
    )
    assert chk["model_runs"] == 7  # 2n + 1 runs of one record: nothing is fitted


def test_cli_ci_method_records_with_one_record_is_refused(tmp_path, default_record):
    res = runner.invoke(
        app,
        ["fit", str(default_record), "--params", "alpha_in", "--ci-method", "records",
         "--out", str(tmp_path / "f")],
    )  # fmt: skip
    assert res.exit_code == 2, res.output
    assert "needs at least 2 records, got 1" in res.stderr
    assert "Traceback" not in res.output
    res = runner.invoke(
        app, ["fit", str(default_record), "--params", "alpha_in", "--rods", "1,2",
              "--out", str(tmp_path / "g")],
    )  # fmt: skip
    assert res.exit_code == 2 and "--rods" in res.stderr


def test_fitted_car_from_a_folder_refuses_missing_files(tmp_path):
    with pytest.raises(FitError, match="missing"):
        FittedCar.from_folder(tmp_path)
    (tmp_path / "fit_summary.json").write_text(json.dumps({"parameters": []}))
    lvsim.Vehicle.default().to_toml(tmp_path / "fitted_vehicle.toml")
    with pytest.raises(FitError, match="no parameter intervals"):
        FittedCar.from_folder(tmp_path)


def test_fit_gives_intervals_wider_than_the_jacobian_and_prediction_bands(tmp_path, default_record):
    out = tmp_path / "fit"
    res = runner.invoke(
        app,
        ["fit", str(default_record), "--params", "alpha_in", "--out", str(out), "--workers", "1",
         "--stages", "ramp,all", "--max-evaluations", "10", "--rods", "4.9,0,0,4.9", "--quiet"],
    )  # fmt: skip
    assert res.exit_code == 0, res.output
    s = json.loads((out / "fit_summary.json").read_text())
    (p,) = s["parameters"]
    assert p["ci90_method"] == "sandwich" and p["ci90_note"] is None
    assert p["ci90_low"] < p["fitted"] < p["ci90_high"]
    # the Jacobian standard error is a lower bound: the interval is wider than its 1.645 se
    assert p["ci90_high"] - p["fitted"] > Z90 * p["std_error"]
    assert "lower bound" in p["std_error_kind"]
    # the record's inputs propagated by refits on drawn inputs (12 by default), the
    # interval with Student's t on at least as many degrees of freedom as refits counted
    iv = s["intervals"]
    assert iv["input_propagation"].startswith("refits on")
    assert len(iv["input_refit_costs"]) == 12 and len(iv["input_refit_deviations_u"]) == 12
    assert 2 <= iv["input_refits"] == iv["input_refits_accepted"] <= 12
    assert iv["degrees_of_freedom"][AREAS[0]] >= iv["input_refits"]
    assert iv["variance_u_without_refits"][AREAS[0]] < iv["covariance_u"][0][0]
    assert s["identifiability"]["parameters"][0]["status"] == "determined"
    pred = s["prediction"]
    assert [r["label"] for r in pred] == ["record rec", "--rods"]
    for r in pred:
        for b in range(2):
            assert r["band90_low_pa"][b] <= r["variation_pa"][b] <= r["band90_high_pa"][b]
    # rods 1 and 4 longer: var_1 > 0 > var_2 (docs/model.md 7, seed Table 3)
    assert pred[1]["variation_pa"][0] > 0.0 > pred[1]["variation_pa"][1]
    html = (out / "fit.html").read_text()
    assert "90 % interval" in html and "What the records determine" in html
    # a fitted car with its uncertainty, for studies that draw cars
    car = FittedCar.from_folder(out)
    draws = car.draws(20, seed=1)
    vals = np.array([v.leveling_valve.inlet_area for v in draws])
    sd = car.sd_u[0] * p["fitted"]
    # 20 draws of a normal law: the sample mean is within 1 sd / sqrt(20) * 3 of the fit
    assert abs(vals.mean() - p["fitted"]) < 3 * sd / math.sqrt(20)
    assert draws[0].name == car.vehicle.name


def _hand_car(sd_u: float) -> FittedCar:
    veh = lvsim.Vehicle.default()
    x = np.array([veh.leveling_valve.inlet_area])
    return FittedCar(
        vehicle=veh,
        names=[AREAS[0]],
        x=x,
        cov_u=np.array([[sd_u**2]]),
        log_scaled=np.array([True]),
        unit=np.array([math.nan]),
    )


def test_propagate_matches_the_delta_method_of_a_known_function():
    # x = x_fit exp(u): dx/du = x at u = 0, so the band of x itself is x +- 1.645 x sd_u
    # to first order; the central difference over +-1 sd has the relative error
    # (exp(s) - exp(-s)) / (2 s) - 1 = s^2 / 6 (3e-5 at s = 0.013)
    from lvsim.measured.fit import propagate

    car = _hand_car(0.013)
    out = propagate(car, lambda v: {"area": v.leveling_valve.inlet_area, "const": 1.0})
    x = car.x[0]
    assert out["area"]["value"] == x
    assert out["area"]["sd"] == pytest.approx(x * 0.013, rel=1e-4)
    assert out["area"]["band90_high"] - x == pytest.approx(Z90 * x * 0.013, rel=1e-4)
    assert out["const"]["sd"] == 0.0  # an output the parameters do not move has no band


def test_tolerance_fitted_car_refuses_what_the_car_sets():
    from lvsim.errors import ToleranceError
    from lvsim.studies.tolerance import tolerance_fitted_car

    with pytest.raises(ToleranceError, match="vehicle is set by the fitted car"):
        tolerance_fitted_car(_hand_car(0.01), 1.0, 4, vehicle=lvsim.Vehicle.seed())


@pytest.mark.slow
def test_tolerance_fitted_car_runs_the_fitted_vehicle_and_bands_its_outputs():
    from lvsim.studies.tolerance import run_tolerance, tolerance_fitted_car

    car = _hand_car(0.02)
    res, bands = tolerance_fitted_car(car, 2.0, 20, workers=1, seed=3)
    direct = run_tolerance(2.0, 20, vehicle=car.vehicle, workers=1, seed=3)
    # the same draws and vehicle: the same numbers (deterministic runs)
    assert res.summary["worst_imbalance"] == direct.summary["worst_imbalance"]
    b = bands["worst_imbalance_q95"]
    assert b["value"] == direct.summary["worst_imbalance"]["q95"]
    assert b["band90_low"] <= b["value"] <= b["band90_high"]


def test_record_bootstrap_holds_its_coverage_with_independent_records():
    # 12 records of a linear problem with independent white noise and a record-level
    # offset (the part a residual bootstrap cannot see): the record bootstrap's interval
    # covers the truth about 90 % of the time; the Jacobian one far less
    rng = np.random.default_rng(5)
    k, n_bins, reps = 12, 40, 300
    targets = _fake_targets(n_bins) * k
    base = rng.standard_normal((4 * n_bins, 2))
    jac = np.vstack([base * rng.uniform(0.5, 1.5) for _ in range(k)])
    veh = lvsim.Vehicle.default()
    space = ParameterSpace.build(AREAS, veh, 10.0)
    opts = FitOptions(loss="linear", lever_scale_mm=math.inf, ci_method="records")
    cover = np.zeros(2)
    for _ in range(reps):
        e = np.concatenate(
            [
                0.01 * rng.standard_normal(4 * n_bins) + 0.02 * rng.standard_normal()
                for _ in range(k)
            ]
        )
        u_hat, *_ = np.linalg.lstsq(jac, e, rcond=None)
        iv = parameter_intervals(space, u_hat, jac @ u_hat - e, jac, targets, veh, opts, "records")
        cover += np.abs(u_hat) <= Z90 * np.sqrt(np.diag(iv.cov_u))
    share = cover / reps
    # 300 replications: binomial sd 1.7 %; with 12 records the bootstrap's variance
    # estimate is itself noisy (11 degrees of freedom: a t quantile would be 1.80, not
    # 1.645), so it undercovers a little: 0.80 ... 0.97
    assert np.all(share >= 0.80) and np.all(share <= 0.97), share


def test_coverage_study_tables_and_resumes(tmp_path):
    # the study's bookkeeping without its fits: a torn last line is skipped, the table
    # counts what covers (the study itself runs in examples/, not here: CPU-heavy)
    import importlib.util

    spec = importlib.util.spec_from_file_location(
        "coverage_study", Path(__file__).parents[1] / "examples" / "coverage_study.py"
    )
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    a = mod.draw_case("default", 3)
    assert a == mod.draw_case("default", 3)  # reproducible from its own seed
    assert a["truth"] != mod.draw_case("default", 4)["truth"]
    rows = []
    for i, covers in enumerate([(True, False), (True, True), (False, False)]):
        par = {
            n: {
                "ci_covers": covers[0],
                "jacobian_covers": covers[1],
                "ci_half_width_pct": 1.0,
                "jacobian_half_width_pct": 0.1,
                "error_pct": 0.5,
            }
            for n in mod.CARS["default"]
        }
        rows.append({"car": "default", "index": i, "parameters": par})
    log = tmp_path / "cases.jsonl"
    log.write_text("".join(json.dumps(r) + "\n" for r in rows) + '{"car": "def')
    loaded = mod.load_cases(log)
    assert len(loaded) == 3
    table = mod.coverage_table(loaded)
    assert "| default | leveling_valve.inlet_area | 3 | 2/3 = 67 % |" in table
    assert "1/3 = 33 %" in table


@pytest.mark.slow
def test_coverage_study_reduced_case_runs_one_fit(tmp_path):
    # one case of the study end to end (about 10 s of CPU): its row is complete
    import importlib.util

    spec = importlib.util.spec_from_file_location(
        "coverage_study", Path(__file__).parents[1] / "examples" / "coverage_study.py"
    )
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    row = mod.run_case(mod.draw_case("default", 0), tmp_path, workers=1)
    for n, p in row["parameters"].items():
        assert p["ci90"][0] < p["fitted"] < p["ci90"][1], n
        # the fit's interval is wider than the Jacobian lower bound
        assert p["ci_half_width_pct"] > p["jacobian_half_width_pct"], n
        # issue 4 accuracy on an 80 s record: within 2 % of the truth
        assert abs(p["error_pct"]) < 2.0, n


def test_fitted_car_draws_from_a_singular_covariance():
    # two parameters seen only through their sum (rank 1): draws keep u1 + u2 = 0
    veh = lvsim.Vehicle.default()
    x = np.array([veh.value(n) for n in AREAS])
    cov = 1e-4 * np.array([[1.0, -1.0], [-1.0, 1.0]])
    car = FittedCar(veh, list(AREAS), x, cov, np.array([True, True]), np.full(2, math.nan))
    for v in car.draws(5, seed=2):
        u = [math.log(v.value(n) / xi) for n, xi in zip(AREAS, x, strict=True)]
        assert abs(u[0] + u[1]) < 1e-12  # exp/log round trip of numbers ~1e-2
        assert 0.0 < abs(u[0]) < 0.05  # 1 % sd: within 5 sd
