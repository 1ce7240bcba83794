"""Independent SciPy reference implementation of the lvsim model.

This module re-implements the car body / air spring / leveling valve model of
lvsim's model specification (``MODEL.md``) with :func:`scipy.integrate.solve_ivp` and a plain
NumPy right-hand side. It deliberately imports nothing from :mod:`lvsim`: it is
a second, independent code path, used

* as a speed peer for lvsim's compiled core (what a careful researcher would
  write with the standard SciPy tools), and
* as an independent check: both codes must agree on the amounts of pressure
  difference variation.

Model summary (SI units throughout)
-----------------------------------
State vector (24 entries, optionally 32):

====  ==========================================  ======
idx   meaning                                     unit
====  ==========================================  ======
0-5   body x, y, z, roll phi, pitch theta, yaw psi  m, rad
6-11  their rates                                 m/s, rad/s
12-15 laminated rubber height h2 of springs 1-4   m
16-19 no-load air column height h01 of springs    m
20-23 sub tank absolute pressure Psub             Pa
24-27 (optional) air drawn from the main tank     kg
28-31 (optional) air exhausted to atmosphere      kg
====  ==========================================  ======

Springs 1-4 sit at ``(x, y) = (+a, +b), (+a, -b), (-a, +b), (-a, -b)``, a height
``h_g`` below the centre of gravity (CG). Forces act at displaced body points
``r = r0 + w x r0`` (``w = (phi, theta, psi)``) and their moments about the CG
are ``r x F``. The nozzle flow is the Saint-Venant-Wantzel law (the seed's
printed Eq. 2 has a typesetting slip), linearised to zero in a tiny band
``1 - P_down/P_up < linear_band``.

Leveling valves: the lever region (below, inside or above the dead zone) is
located exactly with terminal :func:`solve_ivp` events and the integration is
restarted with the new discrete state. A valve closes at once when its request
changes and opens after the dead time if the new non-zero request persists; the
integration stops exactly at those opening instants and at the breakpoints of
the piecewise-linear force pattern.

Command line::

    python benchmarks/scipy_reference.py --rods 4.9,0,0,4.9 [--peak-force N]
        [--method Radau] [--rtol R]
"""

from __future__ import annotations

import argparse
import copy
import json
import math
import time
from collections.abc import Sequence
from typing import Any

import numpy as np
from scipy.integrate import solve_ivp

__all__ = [
    "DEFAULT_VEHICLE",
    "ModelLimitError",
    "ReferenceModel",
    "force_pattern",
    "main",
    "nozzle_mass_flow",
    "run_reference",
]

#: Default (assumed) vehicle of MODEL.md section 8, in lvsim's TOML layout.
DEFAULT_VEHICLE: dict[str, Any] = {
    "gravity": 9.80665,
    "car_body": {
        "mass": 21750.0,
        "roll_inertia": 30000.0,
        "pitch_inertia": 650000.0,
        "yaw_inertia": 620000.0,
        "bogie_half_spacing": 6.9,
        "spring_half_spacing": 0.975,
        "cg_height": 0.70,
    },
    "air_spring": {
        "effective_area": 0.20,
        "air_column_height": 0.20,
        "rubber_stiffness": 2.0e6,
        "rubber_damping": 2.0e4,
        "rubber_free_height": 0.05,
    },
    "sub_tank": {"volume": 0.040, "orifice_area": 1.0e-4},
    "pneumatics": {
        "main_tank_pressure": 780e3,
        "atmospheric_pressure": 101325.0,
        "temperature": 293.15,
        "gas_constant": 287.05,
        "kappa": 1.4,
        "linear_band": 1e-5,
    },
    "leveling_valve": {
        "lever_length": 0.150,
        "dead_zone_deg": 1.91,
        "dead_time": 3.0,
        "inlet_area": 2.0e-6,
        "exhaust_area": 2.0e-6,
    },
    "shear_spring": {"stiffness": 1.5e5, "nonlinearity": 1000.0},
    "lateral_stopper": {
        "force_scale": 4000.0,
        "displacement_scale": 0.0137,
        "gap": 0.010,
        "depth_below_cg": 1.00,
    },
}

N_DYN = 24
N_AIR = 8


class ModelLimitError(RuntimeError):
    """The state left the model's domain (stopper tan limit, air column collapsed)."""


# --------------------------------------------------------------------------- parameters
def _merge_vehicle(vehicle: dict | None) -> dict[str, Any]:
    """Return the default vehicle updated with the (nested) overrides ``vehicle``.

    Parameters
    ----------
    vehicle : dict or None
        Overrides in lvsim's TOML layout, e.g. ``{"car_body": {"mass": 2e4}}``.
        A top-level ``name`` is accepted and ignored.

    Returns
    -------
    dict
        A complete nested parameter dictionary.

    Raises
    ------
    KeyError
        For an unknown section or field.
    """
    merged = copy.deepcopy(DEFAULT_VEHICLE)
    if not vehicle:
        return merged
    for key, value in vehicle.items():
        if key == "name":
            continue
        if key not in merged:
            raise KeyError(f"unknown vehicle section {key!r}")
        if isinstance(merged[key], dict):
            if not isinstance(value, dict):
                raise KeyError(f"vehicle section {key!r} must be a table")
            for field, fval in value.items():
                if field not in merged[key]:
                    raise KeyError(f"unknown vehicle field {key}.{field}")
                merged[key][field] = float(fval)
        else:
            merged[key] = float(value)
    return merged


def force_pattern(peak_force: float = 20e3) -> tuple[np.ndarray, np.ndarray]:
    """Default lateral force pattern (MODEL.md section 8).

    Parameters
    ----------
    peak_force : float
        Plateau force [N].

    Returns
    -------
    times, forces : numpy.ndarray
        Breakpoints [s] and forces [N] of the piecewise-linear pattern; the
        force is held at its last value after the last breakpoint.
    """
    times = np.array([0.0, 10.0, 25.0, 100.0, 115.0, 200.0])
    forces = np.array([0.0, 0.0, 1.0, 1.0, 0.0, 0.0]) * float(peak_force)
    return times, forces


def _flow_function(r: np.ndarray | float, kappa: float) -> np.ndarray | float:
    """Saint-Venant-Wantzel flow function ``r^(2/k) - r^((k+1)/k)``, clipped at 0."""
    return np.maximum(r ** (2.0 / kappa) - r ** ((kappa + 1.0) / kappa), 0.0)


def nozzle_mass_flow(
    p_from, p_to, alpha, *, kappa=1.4, gas_constant=287.05, temperature=293.15, linear_band=1e-5
):
    """Signed nozzle mass flow from ``p_from`` to ``p_to`` (seed Eq. 2, corrected).

    The flow goes from the higher to the lower absolute pressure; it is positive
    when ``p_from > p_to``. With ``P_up``/``P_down`` the higher/lower pressure and
    ``r = P_down/P_up``:

    * ``r > 1 - linear_band``: linear to zero, ``mdot(1 - band) * (1 - r)/band``;
    * otherwise ``r_eff = max(r, p_cr)`` and
      ``mdot = alpha * P_up * sqrt(2 k/((k - 1) R T0) * (r_eff^(2/k) - r_eff^((k+1)/k)))``.

    Parameters
    ----------
    p_from, p_to : float or numpy.ndarray
        Absolute pressures [Pa] (broadcast together).
    alpha : float or numpy.ndarray
        Effective area [m^2].
    kappa, gas_constant, temperature, linear_band : float
        Ratio of specific heats [-], R [J/(kg K)], T0 [K] and band width [-].

    Returns
    -------
    numpy.ndarray
        Mass flow [kg/s], positive from ``p_from`` to ``p_to``.
    """
    p_from = np.asarray(p_from, dtype=float)
    p_to = np.asarray(p_to, dtype=float)
    p_up = np.maximum(p_from, p_to)
    p_down = np.minimum(p_from, p_to)
    p_cr = (2.0 / (kappa + 1.0)) ** (kappa / (kappa - 1.0))
    coef = 2.0 * kappa / ((kappa - 1.0) * gas_constant * temperature)
    r = p_down / p_up
    r_edge = 1.0 - linear_band
    psi_edge = math.sqrt(coef * float(_flow_function(r_edge, kappa)))
    psi = np.where(
        r > r_edge,
        psi_edge * (1.0 - r) / linear_band,
        np.sqrt(coef * _flow_function(np.maximum(r, p_cr), kappa)),
    )
    mag = alpha * p_up * psi
    return np.where(p_from >= p_to, mag, -mag)


# --------------------------------------------------------------------------- the model
class ReferenceModel:
    """Right-hand side, initial state and valve logic helpers for one run.

    Parameters
    ----------
    vehicle : dict or None
        Nested overrides of :data:`DEFAULT_VEHICLE`.
    rods_m : sequence of 4 float
        LV rod offsets ``e_1..e_4`` as lever-tip displacement [m].
    pattern : (times, forces)
        Piecewise-linear lateral force at the CG [s], [N].
    track_air : bool
        Integrate the cumulative air drawn/exhausted per valve (8 more states).
    """

    def __init__(
        self,
        vehicle: dict | None,
        rods_m: Sequence[float],
        pattern: tuple[np.ndarray, np.ndarray],
        track_air: bool = False,
    ):
        v = _merge_vehicle(vehicle)
        cb, asp, st = v["car_body"], v["air_spring"], v["sub_tank"]
        pn, lv = v["pneumatics"], v["leveling_valve"]
        sh, sp = v["shear_spring"], v["lateral_stopper"]
        self.vehicle = v
        self.g = v["gravity"]
        self.m = cb["mass"]
        self.inertia = np.array([cb["roll_inertia"], cb["pitch_inertia"], cb["yaw_inertia"]])
        a, b = cb["bogie_half_spacing"], cb["spring_half_spacing"]
        self.a = a
        self.hg = cb["cg_height"]
        self.xs = np.array([a, a, -a, -a])[:, None]
        self.ys = np.array([b, -b, b, -b])[:, None]
        self.xb = np.array([a, -a])[:, None]
        self.area = asp["effective_area"]
        self.h1_ref = asp["air_column_height"]
        self.k = asp["rubber_stiffness"]
        self.c = asp["rubber_damping"]
        self.h02 = asp["rubber_free_height"]
        self.v_sub = st["volume"]
        self.alpha_sub = st["orifice_area"]
        self.p0 = pn["atmospheric_pressure"]
        self.p_mt = pn["main_tank_pressure"] + self.p0
        self.t0 = pn["temperature"]
        self.r_gas = pn["gas_constant"]
        self.kappa = pn["kappa"]
        self.band = pn["linear_band"]
        self.rt = self.r_gas * self.t0
        self.lever = lv["lever_length"]
        self.dead_zone = math.radians(lv["dead_zone_deg"])
        self.dead_time = lv["dead_time"]
        self.alpha_in = lv["inlet_area"]
        self.alpha_ex = lv["exhaust_area"]
        self.k0 = sh["stiffness"]
        self.a_shear = sh["nonlinearity"]
        self.a1 = sp["force_scale"]
        self.a2 = sp["displacement_scale"]
        self.gap = sp["gap"]
        self.hst = sp["depth_below_cg"]
        self.q_limit = self.a2 * math.pi / 2.0
        self.rods = np.asarray(rods_m, dtype=float).reshape(4)
        self.track_air = bool(track_air)
        self.n_state = N_DYN + (N_AIR if track_air else 0)
        self.pattern_t = np.asarray(pattern[0], dtype=float)
        self.pattern_f = np.asarray(pattern[1], dtype=float)
        # static equilibrium (MODEL.md section 6)
        self.weight = self.m * self.g / 4.0
        self.h2_static = self.h02 - self.weight / self.k
        if self.h2_static <= 0.0:
            raise ValueError("laminated rubber compressed below zero by the static load")
        self.p_static = self.p0 + self.weight / self.area
        self.h_ref = self.h1_ref + self.h2_static
        # discrete valve state s_i (+1 inlet, -1 exhaust, 0 closed), set by the driver
        self.valve = np.zeros((4, 1))
        self.n_calls = 0
        self.n_columns = 0
        self._flow_kw = dict(
            kappa=self.kappa, gas_constant=self.r_gas, temperature=self.t0, linear_band=self.band
        )

    # ------------------------------------------------------------------ helpers
    def initial_state(self) -> np.ndarray:
        """Static equilibrium at the reference pose, body at rest, valves closed.

        Returns
        -------
        numpy.ndarray
            State vector of length :attr:`n_state`.
        """
        y0 = np.zeros(self.n_state)
        y0[12:16] = self.h2_static
        y0[16:20] = self.p_static * self.h1_ref / self.p0
        y0[20:24] = self.p_static
        return y0

    def lateral_force(self, t: float) -> float:
        """External lateral force at the CG [N] at time ``t`` [s]."""
        return float(np.interp(t, self.pattern_t, self.pattern_f))

    def lever_angles(self, y: np.ndarray) -> np.ndarray:
        """Lever angles lambda_i [rad] of LVs 1-4 (rows) for states ``y`` (columns)."""
        y2 = y.reshape(y.shape[0], -1)
        zi = y2[2] + self.ys * y2[3] - self.xs * y2[4]
        return (zi + self.rods[:, None]) / self.lever

    def pressures(self, y: np.ndarray) -> np.ndarray:
        """Absolute air spring pressures [Pa] (rows 1-4) for states ``y`` (columns)."""
        y2 = y.reshape(y.shape[0], -1)
        zi = y2[2] + self.ys * y2[3] - self.xs * y2[4]
        h1 = self.h_ref + zi - y2[12:16]
        return self.p0 * y2[16:20] / h1

    def region(self, angle: float) -> int:
        """Lever region: -1 below the dead zone, +1 above it, 0 inside."""
        if angle < -self.dead_zone:
            return -1
        if angle > self.dead_zone:
            return 1
        return 0

    # ------------------------------------------------------------------ right-hand side
    def rhs(self, t: float, y: np.ndarray) -> np.ndarray:
        """Time derivative of the state (vectorised over columns of ``y``).

        Parameters
        ----------
        t : float
            Time [s].
        y : numpy.ndarray
            State, shape ``(n,)`` or ``(n, k)``.

        Returns
        -------
        numpy.ndarray
            Derivative with the shape of ``y``.

        Raises
        ------
        ModelLimitError
            If a stopper reaches its tan singularity or an air column collapses.
        """
        shape = y.shape
        y2 = y.reshape(shape[0], -1)
        self.n_calls += 1
        self.n_columns += y2.shape[1]
        xs, ys, hg = self.xs, self.ys, self.hg
        x, yy, z, phi, th, psi = y2[0], y2[1], y2[2], y2[3], y2[4], y2[5]
        h2, h01, psub = y2[12:16], y2[16:20], y2[20:24]

        # vertical: air spring in series with the laminated rubber
        zi = z + ys * phi - xs * th
        h1 = self.h_ref + zi - h2
        if np.any(h1 <= 0.0):
            raise ModelLimitError(f"air column height <= 0 at t = {t:.6f} s")
        p = self.p0 * h01 / h1
        fz = self.area * (p - self.p0)
        dh2 = (self.k * (self.h02 - h2) - fz) / self.c

        # horizontal shear at the spring tops; lever arms r = r0 + w x r0
        rx = xs - th * hg - psi * ys
        ry = ys + psi * xs + phi * hg
        rz = -hg + phi * ys - th * xs
        qx = x + (rx - xs)
        qy = yy + (ry - ys)
        ks = self.k0 / np.sqrt(1.0 + self.a_shear * (qx * qx + qy * qy))
        fx = -ks * qx
        fy = -ks * qy

        # lateral stoppers at (x_b, 0, -h_st)
        xb, hst = self.xb, self.hst
        d = yy + psi * xb + phi * hst
        q = np.abs(d) - self.gap
        if np.any(q >= self.q_limit):
            raise ModelLimitError(
                f"lateral stopper deformation reached a2*pi/2 = {self.q_limit:.6g} m "
                f"at t = {t:.6f} s (tan singularity)"
            )
        fst = np.where(q > 0.0, -np.sign(d) * self.a1 * np.tan(np.maximum(q, 0.0) / self.a2), 0.0)
        srx = xb - th * hst
        srz = -hst - th * xb

        f_lat = self.lateral_force(t)
        force_x = fx.sum(axis=0)
        force_y = fy.sum(axis=0) + fst.sum(axis=0) + f_lat
        force_z = fz.sum(axis=0) - self.m * self.g
        mom_x = (ry * fz - rz * fy).sum(axis=0) - (srz * fst).sum(axis=0)
        mom_y = (rz * fx - rx * fz).sum(axis=0)
        mom_z = (rx * fy - ry * fx).sum(axis=0) + (srx * fst).sum(axis=0)

        # pneumatics
        m_sub = nozzle_mass_flow(psub, p, self.alpha_sub, **self._flow_kw)
        s = self.valve
        m_lv = np.zeros_like(p)
        if np.any(s > 0):
            inflow = np.maximum(nozzle_mass_flow(self.p_mt, p, self.alpha_in, **self._flow_kw), 0.0)
            m_lv = np.where(s > 0, inflow, m_lv)
        if np.any(s < 0):
            outflow = np.maximum(nozzle_mass_flow(p, self.p0, self.alpha_ex, **self._flow_kw), 0.0)
            m_lv = np.where(s < 0, -outflow, m_lv)

        dy = np.empty_like(y2)
        dy[0:6] = y2[6:12]
        dy[6] = force_x / self.m
        dy[7] = force_y / self.m
        dy[8] = force_z / self.m
        dy[9] = mom_x / self.inertia[0]
        dy[10] = mom_y / self.inertia[1]
        dy[11] = mom_z / self.inertia[2]
        dy[12:16] = dh2
        dy[16:20] = self.rt / (self.area * self.p0) * (m_lv + m_sub)
        dy[20:24] = -self.rt / self.v_sub * m_sub
        if self.track_air:
            dy[24:28] = np.maximum(m_lv, 0.0)
            dy[28:32] = np.maximum(-m_lv, 0.0)
        return dy.reshape(shape)

    # ------------------------------------------------------------------ events
    def make_event(self, i: int, level: float, direction: int):
        """Terminal event: lever angle of LV ``i`` (0-based) crossing ``level`` [rad].

        Parameters
        ----------
        i : int
            Valve index 0-3.
        level : float
            Boundary angle (+dead zone or -dead zone) [rad].
        direction : int
            Crossing direction watched (+1 upward, -1 downward).

        Returns
        -------
        callable
            Event function for :func:`solve_ivp`.
        """
        xi, yi, ei, lever = (
            float(self.xs[i, 0]),
            float(self.ys[i, 0]),
            float(self.rods[i]),
            self.lever,
        )

        def event(t, y):
            return (y[2] + yi * y[3] - xi * y[4] + ei) / lever - level

        event.terminal = True
        event.direction = direction
        return event


# --------------------------------------------------------------------------- driver
def _default_atol(model: ReferenceModel, rtol: float) -> np.ndarray:
    """Absolute tolerances: ``rtol`` times a typical magnitude of each state."""
    scale = np.empty(model.n_state)
    scale[0:12] = 1e-2  # m, rad, m/s, rad/s
    scale[12:16] = 1e-2  # h2 [m]
    scale[16:20] = 1e-1  # h01 [m]
    scale[20:24] = 1e5  # Psub [Pa]
    if model.track_air:
        scale[24:32] = 1e-3  # kg
    return rtol * scale


def _window_mean(t: np.ndarray, v: np.ndarray, t0: float, t1: float) -> float:
    """Trapezoid mean of samples ``v(t)`` over ``[t0, t1]`` (nan if not covered)."""
    sel = (t >= t0 - 1e-9) & (t <= t1 + 1e-9)
    if t0 < -1e-9 or t1 > t[-1] + 1e-9 or np.count_nonzero(sel) < 2:
        return float("nan")
    ts, vs = t[sel], v[sel]
    return float(np.trapezoid(vs, ts) / (ts[-1] - ts[0]))


def run_reference(
    rods_mm=(0.0, 0.0, 0.0, 0.0),
    peak_force=20e3,
    duration=200.0,
    vehicle: dict | None = None,
    rtol=1e-6,
    atol=None,
    method="Radau",
    *,
    pattern: tuple[Sequence[float], Sequence[float]] | None = None,
    sample_dt: float = 0.05,
    peak_window=(90.0, 100.0),
    end_window: float = 10.0,
    max_step: float = np.inf,
    vectorized: bool = True,
    track_air: bool = False,
    return_series: bool = False,
) -> dict:
    """Run the lateral force loading test with :func:`scipy.integrate.solve_ivp`.

    Parameters
    ----------
    rods_mm : sequence of 4 float
        LV rod offsets e_1..e_4 at the lever tip [mm] (positive: rod longer, the
        LV holds its corner lower).
    peak_force : float
        Plateau of the default force pattern [N] (ignored if ``pattern`` given).
    duration : float
        Simulated time [s].
    vehicle : dict or None
        Nested overrides of :data:`DEFAULT_VEHICLE` (lvsim's TOML layout).
    rtol : float
        Relative tolerance of :func:`solve_ivp`.
    atol : float, array or None
        Absolute tolerance; default ``rtol`` times a typical magnitude per state.
    method : str
        :func:`solve_ivp` method (an implicit one: ``"Radau"``, ``"BDF"``, ``"LSODA"``).
    pattern : (times, forces) or None
        Custom piecewise-linear force pattern [s], [N].
    sample_dt : float
        Spacing of the dense-output samples used for the window means [s].
    peak_window : (float, float)
        Window of the plateau mean [s].
    end_window : float
        Length of the final window whose mean is the end value [s].
    max_step : float
        Maximum step of :func:`solve_ivp` [s].
    vectorized : bool
        Let the finite-difference Jacobian evaluate all columns in one call.
    track_air : bool
        Integrate the air drawn from the main tank / exhausted per valve.
    return_series : bool
        Also return the sampled time series (``t``, ``dp_pa``, ``f_lat``).

    Returns
    -------
    dict
        ``variation_pa``, ``dp_start_pa``, ``dp_peak_pa``, ``dp_end_pa`` (per
        bogie), ``valve_events`` (time [s], valve 1-4, new state), ``n_rhs``
        (solve_ivp's ``nfev`` summed), ``n_jac``, ``n_lu``, ``n_steps``,
        ``n_rhs_columns`` (all right-hand side columns incl. Jacobians),
        ``n_segments``, ``wall_time_s`` and, if asked, the air amounts and series.
    """
    wall0 = time.perf_counter()
    if pattern is None:
        pattern = force_pattern(peak_force)
    pattern = (np.asarray(pattern[0], dtype=float), np.asarray(pattern[1], dtype=float))
    model = ReferenceModel(
        vehicle, np.asarray(rods_mm, dtype=float) * 1e-3, pattern, track_air=track_air
    )
    if atol is None:
        atol = _default_atol(model, rtol)

    n_samples = int(round(duration / sample_dt))
    grid = np.linspace(0.0, duration, n_samples + 1)
    samples = np.empty((model.n_state, grid.size))
    i_grid = 0

    stops = [float(tb) for tb in pattern[0] if 0.0 < tb < duration] + [float(duration)]
    y = model.initial_state()
    t = 0.0
    angles = model.lever_angles(y)[:, 0]
    region = [model.region(float(ang)) for ang in angles]
    state = [0, 0, 0, 0]
    pending: list[float | None] = [None] * 4
    events_log: list[tuple[float, int, int]] = []

    def set_request(i: int, new_region: int, now: float) -> None:
        region[i] = new_region
        pending[i] = None
        if state[i] != 0:
            state[i] = 0
            events_log.append((now, i + 1, 0))
        if new_region != 0:
            if model.dead_time > 0.0:
                pending[i] = now + model.dead_time
            else:
                state[i] = -new_region
                events_log.append((now, i + 1, state[i]))

    for i in range(4):  # a lever starting outside the dead zone
        if region[i] != 0:
            set_request(i, region[i], 0.0)

    n_rhs = n_jac = n_lu = n_steps = n_seg = 0
    dz = model.dead_zone
    while t < duration:
        t_end = min(s for s in stops if s > t)
        opening = [p for p in pending if p is not None]
        if opening:
            t_end = min(t_end, min(opening))
        model.valve = np.array(state, dtype=float)[:, None]

        ev_funcs, ev_meta = [], []
        for i in range(4):
            if region[i] == 0:
                ev_funcs.append(model.make_event(i, dz, +1))
                ev_meta.append((i, 1))
                ev_funcs.append(model.make_event(i, -dz, -1))
                ev_meta.append((i, -1))
            elif region[i] > 0:
                ev_funcs.append(model.make_event(i, dz, -1))
                ev_meta.append((i, 0))
            else:
                ev_funcs.append(model.make_event(i, -dz, +1))
                ev_meta.append((i, 0))

        j_end = int(np.searchsorted(grid, t_end, side="right"))
        t_eval = grid[i_grid:j_end]
        sol = solve_ivp(
            model.rhs,
            (t, t_end),
            y,
            method=method,
            t_eval=t_eval,
            events=ev_funcs,
            rtol=rtol,
            atol=atol,
            max_step=max_step,
            vectorized=vectorized,
            dense_output=True,
        )
        if sol.status < 0:
            raise RuntimeError(f"solve_ivp failed at t = {t:.6f} s: {sol.message}")
        n_seg += 1
        n_rhs += sol.nfev
        n_jac += sol.njev
        n_lu += sol.nlu
        n_steps += sol.sol.n_segments if sol.sol is not None else 0
        n_new = np.size(sol.t)
        if n_new:
            samples[:, i_grid : i_grid + n_new] = sol.y
        i_grid += n_new

        if sol.status == 1:
            fired = [k for k, te in enumerate(sol.t_events) if te.size]
            k = min(fired, key=lambda kk: sol.t_events[kk][0])
            t = float(sol.t_events[k][0])
            y = np.array(sol.y_events[k][0])
            i, new_region = ev_meta[k]
            set_request(i, new_region, t)
        else:
            t = float(t_end)
            y = np.array(sol.y[:, -1]) if n_new and sol.t[-1] == t_end else np.array(sol.sol(t_end))
            for i in range(4):
                if pending[i] is not None and pending[i] <= t:
                    pending[i] = None
                    state[i] = -region[i]
                    events_log.append((t, i + 1, state[i]))

    if i_grid != grid.size:
        raise RuntimeError("internal error: not every sample time was evaluated")
    p = model.pressures(samples)
    dp = np.vstack([p[0] - p[1], p[2] - p[3]])
    dp_start = dp[:, 0]
    dp_peak = [_window_mean(grid, dp[b], *peak_window) for b in range(2)]
    dp_end = [_window_mean(grid, dp[b], duration - end_window, duration) for b in range(2)]
    out: dict[str, Any] = {
        "rods_mm": [float(e) for e in rods_mm],
        "peak_force_n": float(np.max(np.abs(pattern[1]))),
        "method": method,
        "rtol": rtol,
        "variation_pa": [float(dp_end[b] - dp_start[b]) for b in range(2)],
        "dp_start_pa": [float(v) for v in dp_start],
        "dp_peak_pa": dp_peak,
        "dp_end_pa": dp_end,
        "valve_events": events_log,
        "n_rhs": int(n_rhs),
        "n_jac": int(n_jac),
        "n_lu": int(n_lu),
        "n_steps": int(n_steps),
        "n_rhs_columns": int(model.n_columns),
        "n_segments": int(n_seg),
    }
    if track_air:
        out["air_in_kg"] = [float(v) for v in y[24:28]]
        out["air_out_kg"] = [float(v) for v in y[28:32]]
    if return_series:
        out["t"] = grid
        out["dp_pa"] = dp
        out["f_lat"] = np.interp(grid, pattern[0], pattern[1])
        out["states"] = samples
    out["wall_time_s"] = time.perf_counter() - wall0
    return out


def main(argv: Sequence[str] | None = None) -> None:
    """Command line entry: run one case and print the result as JSON."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rods", default="0,0,0,0", help="e1,e2,e3,e4 at the lever tip [mm]")
    ap.add_argument("--peak-force", type=float, default=20e3, help="plateau force [N]")
    ap.add_argument("--duration", type=float, default=200.0, help="simulated time [s]")
    ap.add_argument("--method", default="Radau", help="solve_ivp method")
    ap.add_argument("--rtol", type=float, default=1e-6, help="relative tolerance")
    ap.add_argument("--max-step", type=float, default=np.inf, help="maximum step [s]")
    args = ap.parse_args(argv)
    rods = [float(v) for v in args.rods.split(",")]
    if len(rods) != 4:
        ap.error("--rods needs four comma-separated values")
    res = run_reference(
        rods,
        peak_force=args.peak_force,
        duration=args.duration,
        method=args.method,
        rtol=args.rtol,
        max_step=args.max_step,
    )
    for key in ("dp_peak_pa", "dp_end_pa", "variation_pa"):
        res[key] = [None if math.isnan(v) else v for v in res[key]]
    print(json.dumps(res, indent=2))


if __name__ == "__main__":
    main()
