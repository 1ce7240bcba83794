"""The car as built (vehicle ``default``) against the paper's model (``seed``): docs/model.md
section 13.

Frames on their primary springs, a laminar resistance in each sub-tank connection,
lateral dampers and the physical rod sign, each checked against something that does not
come from the code under test: analytic statics, a linearisation, the paper's findings.
"""

import math

import numpy as np
import pytest

import lvsim
from lvsim import ForcePattern, LateralLoadTest, SolverOptions
from lvsim.analysis import pearson_r, rod_angles_deg, rod_indicators, window_mean
from lvsim.model.car import layout
from lvsim.model.car import parameters as car_parameters
from lvsim.model.car import rhs as car
from lvsim.model.car import wheel_loads as wl
from lvsim.scenarios.curve_passage import CurvePassage
from lvsim.scenarios.lateral_test import DEFAULT_RATE, constant_rate_pattern, default_pattern
from lvsim.scenarios.track import Track
from lvsim.scenarios.twist_test import TwistTest

from .conftest import TABLE3


# ------------------------------------------------------------------ the two vehicles
def test_seed_is_default_without_frames_pipe_resistance_dampers_and_links():
    seed, default = lvsim.Vehicle.seed(), lvsim.Vehicle.default()
    a, b = seed.model_dump(), default.model_dump()
    differ = {
        f"{section}.{key}"
        for section, values in a.items()
        if isinstance(values, dict)
        for key in values
        if values[key] != b[section][key]
    }
    assert differ == {
        "bogie.frames_on_primary",
        "sub_tank.laminar_resistance",
        "lateral_damper.damping",
        "traction_link.stiffness",
        "traction_link.damping",
    }
    assert lvsim.Vehicle.builtin("SEED") == seed and lvsim.Vehicle.load(None) == default
    par = car_parameters.pack_parameters(seed)
    assert par[car_parameters.P_FRAMES] == 0.0 and par[car_parameters.P_RLAM] == 0.0
    assert par[car_parameters.P_OPTIONS] == 0.0  # the seed's model: every optional part off


def test_vehicle_files_round_trip_and_take_a_base(tmp_path):
    for name in ("seed", "default"):
        veh = lvsim.Vehicle.builtin(name)
        path = tmp_path / f"{name}.toml"
        veh.to_toml(path)
        assert lvsim.Vehicle.load(path) == veh
    path = tmp_path / "mine.toml"
    path.write_text('base = "seed"\n[car_body]\nmass = 30000.0\n', encoding="utf-8")
    mine = lvsim.Vehicle.load(path)
    assert mine.car_body.mass == 30000.0 and not mine.bogie.frames_on_primary
    path.write_text('base = "tram"\n', encoding="utf-8")
    with pytest.raises(lvsim.VehicleError, match="base = 'tram'.*default, seed"):
        lvsim.Vehicle.load(path)
    with pytest.raises(lvsim.VehicleError, match="neither a built-in vehicle"):
        lvsim.Vehicle.load("tram")


# ------------------------------------------------------------------ the rod sign
@pytest.mark.parametrize("name", ["seed", "default"])
def test_longer_rods_raise_the_car(name):
    """docs/model.md section 4: a longer rod reads as a sunk corner, so the valve fills it higher.

    From the start with rods +8 mm the levers stand 8 mm low, 3 mm past the 5 mm dead
    zone; the valves fill until the levers re-enter it, so the car ends about
    8 - 5 = 3 mm higher (and 3 mm lower for rods -8 mm).
    """
    veh = lvsim.Vehicle.builtin(name)
    scenario = LateralLoadTest(peak_force=0.0, duration=60.0)
    for rods, sign in (((8.0,) * 4, 1.0), ((-8.0,) * 4, -1.0)):
        res = lvsim.simulate(veh, scenario, rods)
        z_end = res.states[-1, layout.IZ] * 1e3
        # 2-4 mm: the dead-zone edge at 3 mm, overshoot by the closing valves' last flow
        assert 2.0 <= sign * z_end <= 4.0
        assert np.all(res.valve_openings() >= 1)


def test_seed_case_8_has_the_papers_signs(seed_vehicle, seed_case8):
    """Seed section 4: cases 2 and 8, dP of the 1st bogie positive, of the 2nd negative."""
    case2 = lvsim.simulate(seed_vehicle, LateralLoadTest(), (4.9, 0.0, 0.0, 0.0))
    for res in (case2, seed_case8):
        var = res.variation()
        assert var[0] > 5e3 and var[1] < -5e3  # Pa; 15-37 kPa in the seed model


# ------------------------------------------------------------------ damping
def _jacobian_at_rest(veh):
    """The Jacobian of the model's right-hand side at the static equilibrium (valves
    closed), by central differences, (N_DYN, N_DYN)."""
    par = car_parameters.pack_parameters(veh)
    y = car_parameters.static_state(veh)
    drive = np.zeros(layout.N_DRIVE)
    valve = np.zeros(4, dtype=np.int64)
    work = np.empty(layout.N_WORK)
    n = layout.N_DYN
    scale = car_parameters.tolerance_scales(veh)
    jac = np.zeros((n, n))
    fp, fm = np.empty(layout.N_STATE), np.empty(layout.N_STATE)
    for j in range(n):
        d = 1e-7 * scale[j]
        yy = y.copy()
        yy[j] += d
        car.rhs(0.0, yy, par, valve, drive, fp, work)
        yy[j] -= 2 * d
        car.rhs(0.0, yy, par, valve, drive, fm, work)
        jac[:, j] = (fp[:n] - fm[:n]) / (2 * d)
    return jac


def _lower_roll_mode(veh):
    """Frequency [Hz] and damping ratio of the lower sway-roll mode, linearised at rest.

    The oscillatory eigenvalue of :func:`_jacobian_at_rest` below 0.8 Hz whose
    eigenvector moves the body's roll the most.
    """
    lam, vec = np.linalg.eig(_jacobian_at_rest(veh))
    n = layout.N_DYN
    best, best_roll = None, 0.0
    for k in range(n):
        f = lam[k].imag / (2 * math.pi)
        if 0.2 < f < 0.8 and abs(vec[layout.IROLL, k]) > best_roll:
            best, best_roll = k, abs(vec[layout.IROLL, k])
    return lam[best].imag / (2 * math.pi), -lam[best].real / abs(lam[best])


def test_frame_mode_omegas_match_the_linearised_car():
    """The frame alone on its primary (the frames' rate tolerance scales) against the
    frame modes of the whole car linearised at rest (6.7 and 8.3 Hz undamped, 8 % and 6 %
    above): the air springs above a frame stiffen it a little, more than the frame's own
    P-delta softens its roll."""
    veh = lvsim.Vehicle.default()
    omega_bounce, omega_roll = car_parameters.frame_mode_omegas(veh)
    lam, vec = np.linalg.eig(_jacobian_at_rest(veh))
    found = {}
    for label, row in (("bounce", layout.IFRAME), ("roll", layout.IFRAME + 1)):
        k = int(np.argmax(np.abs(vec[row]) * (np.abs(lam.imag) > 1.0)))
        found[label] = abs(lam[k])  # undamped angular frequency of that mode
    assert 1.0 <= found["bounce"] / omega_bounce < 1.15
    assert 0.9 < found["roll"] / omega_roll < 1.1
    assert omega_bounce / (2 * math.pi) == pytest.approx(6.24, abs=0.01)  # docs/model.md
    scale = car_parameters.tolerance_scales(veh)
    assert scale[layout.IFRAME_RATE] == pytest.approx(1e-2 * omega_bounce, rel=1e-15)
    assert scale[layout.IFRAME_RATE + 3] == pytest.approx(1e-2 * omega_roll, rel=1e-15)
    # a soft primary never makes a frame's rate scale looser than the body's
    # (a copy past the plausibility checks, which refuse a primary this soft)
    soft_bogie = veh.bogie.model_copy(update={"primary_stiffness": 1e3})  # 0.1 Hz
    soft = veh.model_copy(update={"bogie": soft_bogie})
    soft_scale = car_parameters.tolerance_scales(soft)
    assert soft_scale[layout.IFRAME_RATE] == pytest.approx(
        1e-2 * car_parameters.RATE_SCALE_OMEGA, rel=1e-15
    )


def test_the_car_as_built_damps_its_roll_and_the_seed_does_not():
    f_seed, zeta_seed = _lower_roll_mode(lvsim.Vehicle.seed())
    f_car, zeta_car = _lower_roll_mode(lvsim.Vehicle.default())
    assert 0.4 < f_seed < 0.6 and 0.4 < f_car < 0.6  # the "about 0.5 Hz"
    assert zeta_seed < 0.01  # the square-root orifice: no damping at small amplitude
    assert zeta_car >= 0.05  # the bound; 0.155 with the defaults


def test_free_roll_decay_matches_the_linearised_damping():
    """A small pulse, valves closed: the roll decays at the eigenvalue's rate."""
    veh = lvsim.Vehicle.default()
    pulse = ForcePattern((0.0, 1.0, 1.2, 1.4, 40.0), (0.0, 0.0, 2000.0, 0.0, 0.0))
    res = lvsim.simulate(
        veh,
        LateralLoadTest(pattern=pulse, duration=30.0, end_window=5.0),
        options=SolverOptions(valves_enabled=False, output_step=0.01),
    )
    t = res.time
    roll = res.states[:, layout.IROLL]
    after = t > 3.0  # the faster modes (1 Hz and up, zeta >= 0.13) have died out
    tt, rr = t[after], roll[after]
    peaks = [k for k in range(1, rr.size - 1) if rr[k - 1] < rr[k] >= rr[k + 1] and rr[k] > 0]
    assert len(peaks) >= 3
    period = tt[peaks[1]] - tt[peaks[0]]
    decrement = math.log(rr[peaks[0]] / rr[peaks[1]])
    zeta = decrement / math.sqrt(4 * math.pi**2 + decrement**2)
    f_lin, zeta_lin = _lower_roll_mode(veh)
    # 2 %: the 10 ms sampling of the peaks (0.5 % of the period) and the remains of the
    # other modes in the first periods
    assert 1.0 / period == pytest.approx(f_lin, rel=2e-2)
    # 10 %: the same, in the ratio of two peak amplitudes
    assert zeta == pytest.approx(zeta_lin, rel=0.1)


def test_few_lever_crossings_and_converged_table3():
    """The issue's bounds: <= 80 crossings a run; every case < 0.5 % from rtol 1e-6 to 1e-5."""
    veh = lvsim.Vehicle.default()
    worst = 0.0
    for rods in TABLE3:
        fine = lvsim.simulate(veh, LateralLoadTest(), rods)
        coarse = lvsim.simulate(veh, LateralLoadTest(), rods, SolverOptions(rtol=1e-5))
        assert fine.stats["lever_crossings"] <= 80
        a, b = fine.variation(), coarse.variation()
        # relative to the case's largest |variation|; the equal-rod cases' ~1.8 kPa
        # included (measured: at most 0.11 %, case 5)
        worst = max(worst, np.max(np.abs(a - b)) / np.max(np.abs(a)))
    assert worst < 5e-3


# ------------------------------------------------------------------ the frames
def test_frame_roll_matches_the_primary_roll_stiffness():
    """Valves closed, a small held force: each frame rolls by its share of the moment.

    By the car body's equilibrium, the loads it puts on the two frames have, about the
    axle-box axis, the moment of its own loads: -(F (h_c - h_a) + m g y). Each frame
    takes half, against its primary roll stiffness 4 k_p b_p^2 less its own weight's
    softening m_f g (h_f - h_a).
    """
    veh = lvsim.Vehicle.default()
    force = 2000.0
    res = lvsim.simulate(
        veh,
        LateralLoadTest(peak_force=force, duration=100.0),
        options=SolverOptions(valves_enabled=False),
    )
    bg, cb, g = veh.bogie, veh.car_body, veh.gravity
    h_c = wl.body_cg_height_above_rail(veh)
    y_body = window_mean(res.time, res.states[:, layout.IY], 60.0, 100.0)
    moment = -(force * (h_c - bg.axle_height) + cb.mass * g * y_body) / 2
    stiffness = 4 * bg.primary_stiffness * bg.primary_half_spacing**2
    softening = bg.frame_mass * g * (bg.frame_cg_height - bg.axle_height)
    for b in range(2):
        roll = window_mean(res.time, res.frame_motion[:, b, 1], 60.0, 100.0)
        # 0.5 %: the held state is settled (the roll mode is damped); what is left is the
        # first-order geometry
        assert roll == pytest.approx(moment / (stiffness - softening), rel=5e-3)
        # no bounce: the frame carries the same load as at rest; 1e-9 m is the
        # solver's absolute tolerance on the frame states (rtol 1e-6 x 10 mm) / 10
        assert abs(res.states[-1, layout.IFRAME + 2 * b]) < 1e-9


def test_frames_make_the_levers_see_the_warp():
    """docs/model.md section 13: with fixed frames z1 - z2 - z3 + z4 = 0; with frames it is not."""

    def warp(veh):
        res = lvsim.simulate(veh, LateralLoadTest(), (0.0, 4.9, 4.9, 0.0))
        h = res.spring_heights
        return np.max(np.abs(h[:, 0] - h[:, 1] - h[:, 2] + h[:, 3]))

    assert warp(lvsim.Vehicle.seed()) < 1e-12  # rigid body on fixed frames: exactly 0
    assert warp(lvsim.Vehicle.default()) > 0.5e-3  # the frames' roll under the warp load


# ------------------------------------------------------------------ loading at a rate
def test_constant_rate_pattern():
    # the default 20 kN pattern is the 1333 N/s one (to round-off in the breakpoints)
    assert np.allclose(constant_rate_pattern().times, default_pattern().times, rtol=1e-12)
    sc = LateralLoadTest(peak_force=-30e3, rate=500.0)
    t, f = sc.force_pattern.arrays()
    assert t[2] - t[1] == pytest.approx(60.0) and f[2] == -30e3  # 30 kN at 0.5 kN/s
    assert sc.duration == t[-1] == 10 + 60 + 75 + 60 + 85
    assert LateralLoadTest(rate=DEFAULT_RATE).duration == 200.0
    for bad in (0.0, -1.0, math.inf):
        with pytest.raises(lvsim.ScenarioError, match="rate"):
            LateralLoadTest(rate=bad)
    with pytest.raises(lvsim.ScenarioError, match="rate and pattern"):
        LateralLoadTest(rate=500.0, pattern=default_pattern())


def test_peak_force_study_saturates_at_a_constant_rate():
    """The paper's Fig. 8 with the car as built, rods 2 and 3 +4.9 mm, 0.5 kN/s.

    Linear below 15 kN (r >= 0.98) and within +-10 % of its largest value from 20 to 30
    kN: the frames bound the warp the LVs can pump (docs/model.md section 13.1).
    """
    veh = lvsim.Vehicle.default()
    forces = np.arange(2500.0, 30001.0, 2500.0)
    mag = []
    for force in forces:
        res = lvsim.simulate(
            veh, LateralLoadTest(peak_force=force, rate=500.0), (0.0, 4.9, 4.9, 0.0)
        )
        var = res.variation()
        assert var[0] < 0 < var[1]  # e_diag < 0: the mirror of case 8
        mag.append(np.mean(np.abs(var)))
    mag = np.array(mag)
    below = forces <= 15e3
    assert pearson_r(forces[below], mag[below]) >= 0.98
    top = forces >= 20e3
    assert np.all(mag[top] >= 0.9 * mag.max())


@pytest.mark.slow
def test_correlations_of_the_car_as_built():
    """Table 3 and random rods: strong with e_diag, weak with e_LR, opposite signs."""
    from lvsim.studies.sweep import random_cases, run_sweep, table3_cases

    veh = lvsim.Vehicle.default()
    for cases in (table3_cases(), random_cases(150, seed=3)):
        res = run_sweep(cases, None, vehicle=veh, workers=2)
        corr = res.correlation
        r1, r2 = corr["bogie_1"]["r_e_diag"], corr["bogie_2"]["r_e_diag"]
        # the bounds (1000 cases: see the paper study)
        assert abs(r1) >= 0.99 and abs(r2) >= 0.99 and r1 * r2 < 0
        assert abs(corr["bogie_1"]["r_e_lr"]) <= 0.3 and abs(corr["bogie_2"]["r_e_lr"]) <= 0.3


# ------------------------------------------------------------------ curves and twist
def test_inflated_twist_test_settles_below_a_lifted_wheel():
    veh = lvsim.Vehicle.default()
    res = lvsim.simulate(veh, TwistTest(), (0.0, 0.0, 0.0, 0.0))
    unl = res.wheel_unloading
    assert np.max(unl) < 1.0  # no wheel lifts (the seed's reaches 1.08 and grows)
    late = np.searchsorted(res.time, res.time[-1] - 20.0)
    # settled: dQ/Q0 flat for 20 s; 1e-3 is 0.1 % of a lifted wheel (measured: 3e-6),
    # while the seed's still grows by about 0.07 over the same 20 s
    assert np.max(np.abs(unl[-1] - unl[late])) < 1e-3


def test_creep_through_a_curve_leaves_a_diagonal_support():
    """5 km/h through R 400 m, 105 mm, 80 m transitions: the LVs act on the twist."""
    track = Track(400.0, 0.105, transition=80.0, curve_length=100.0, straight=50.0)
    sc = CurvePassage(track, 5 / 3.6)
    seed = lvsim.simulate(lvsim.Vehicle.seed(), sc, (4.9, 0.0, 0.0, 4.9)).summary()
    car = lvsim.simulate(lvsim.Vehicle.default(), sc, (4.9, 0.0, 0.0, 4.9)).summary()
    imb_seed = np.array(seed["wheel_imbalance_end"])
    imb_car = np.array(car["wheel_imbalance_end"])
    # a diagonal support: bogie 1 loads its left wheels, bogie 2 its right ones ...
    assert np.all(imb_car[:2] > 0) and np.all(imb_car[2:] < 0)
    # ... less than with the seed's fixed frames, which do not let the levers see the
    # warp (measured: 17 % against 22 %)
    assert np.max(np.abs(imb_car)) < 0.9 * np.max(np.abs(imb_seed))


def test_indicators_follow_the_rods():
    # Seed Eq. 5, 6 from the rod offsets: e_diag > 0 for rods 1 and 4 longer
    e_lr, e_diag = rod_indicators(rod_angles_deg((4.9, 0.0, 0.0, 4.9), 0.15))
    assert e_lr == 0.0 and e_diag == pytest.approx(math.degrees(4.9e-3 / 0.15))
