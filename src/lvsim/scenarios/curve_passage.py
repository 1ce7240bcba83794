"""Curve passage: the car runs through a track (MODEL.md section 11).

The car body is described in a frame that follows the car: x along the chord
through the two bogie centres, rolled by the track's roll at the car body's CG,
phi_f(t) = phi_track(s_cg). In that frame (small angles):

- the body feels the unbalanced lateral acceleration at its CG,
  a_u = -(V^2 kappa(s_cg) + g phi_f); the force m a_u is the scenario's lateral
  force (for a left curve, -m (V^2/R - g C/2s));
- each bogie rolls relative to the frame by delta_b = phi_track(s_b) - phi_f
  about the rail level: its air spring seats move by z = y_i delta_b,
  y = -h_seat delta_b, its stopper base by y = -h_stop delta_b (the two bogies
  roll differently in the transitions: the car twist);
- each bogie is yawed against the chord by psi_b = theta(s_b) - theta_chord
  (theta the track heading): its spring seats move longitudinally by
  x = -y_i psi_b, which deforms the air springs in shear;
- the frame's own roll and yaw accelerations give the fictitious loads
  -Ixx phi_f'' (roll moment), m h_c phi_f'' (lateral force, h_c the CG height
  above the rails) and -Izz theta_chord'' (yaw moment). The cant ramps have
  kinks, where phi_f'' is an impulse; the drive table spreads it over the
  neighbouring breakpoints (about ``table_spacing`` of travel).

With the frames on their primary (vehicle ``default``) each bogie frame also
bounces and rolls on its axle-box springs relative to that track input, under
the body's loads and the lateral field on its own mass, -(V^2 kappa + g
phi_track) at the bogie.

Left out: the longitudinal dynamics (braking and traction forces), the rise of
the track centreline when only the outer rail is raised, the vertical
component (cos phi) of gravity and centrifugal force, the frames' inertia in
the track's own roll acceleration, wheel-rail lateral dynamics. The body is a quasi-static passenger
of the track; the LVs act as in the stationary test.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from lvsim.limits import MAX_DURATION_S
from lvsim.model.params import Vehicle
from lvsim.scenarios.lateral_test import ForcePattern, ScenarioError
from lvsim.scenarios.track import SpeedProfile, Track, _finite, equilibrium_speed
from lvsim.scenarios.track_drive import _bogie_drive, _merge_times, _second_derivative

__all__ = [
    "CurvePassage",
]


# ------------------------------------------------------------------ curve passage
@dataclass(frozen=True)
class CurvePassage:
    """The car runs through a :class:`Track` at a speed or along a speed profile.

    Parameters
    ----------
    track : Track
    speed : float or SpeedProfile
        Constant speed [m/s] or a :class:`SpeedProfile`. The CG starts at the
        beginning of the first straight at t = 0.
    settle : float, default 60.0
        Time after the CG has passed the end of the last straight [s]; the run
        ends then (the track stays straight).
    end_window : float, default 10.0
        Window at the end of the run whose mean gives the end values [s].
    table_spacing : float, default 1.0
        Travel between the breakpoints of the drive table [m] (plus the kink
        passages of the bogies and the CG, and at least one point every 2 s).
    """

    track: Track
    speed: float | SpeedProfile
    settle: float = 60.0
    end_window: float = 10.0
    table_spacing: float = 1.0
    force_height: float = 0.0

    def __post_init__(self) -> None:
        if not isinstance(self.track, Track):
            raise ScenarioError("track: must be an lvsim.scenarios.track.Track")
        if not isinstance(self.speed, SpeedProfile):
            object.__setattr__(self, "speed", SpeedProfile.constant(self.speed))
        _finite("settle", self.settle, 0.0, 1e5)
        _finite("table_spacing", self.table_spacing, 0.01, 100.0)
        _finite("end_window", self.end_window, 1e-3)
        if self.duration > MAX_DURATION_S:
            raise ScenarioError(
                f"curve passage: {self.duration:.4g} s of simulated time (the car leaves the "
                f"track at {self.exit_time:.4g} s); at most {MAX_DURATION_S:g} s"
            )
        if self.end_window > self.duration:
            raise ScenarioError(
                f"end_window = {self.end_window:g} s: longer than the run ({self.duration:g} s)"
            )

    # -- timing ----------------------------------------------------------------
    @property
    def profile(self) -> SpeedProfile:
        """The speed profile [m/s]."""
        return self.speed  # type: ignore[return-value]

    @property
    def exit_time(self) -> float:
        """Time at which the CG passes the end of the last straight [s]."""
        t = float(self.profile.time_at(np.array([self.track.length]))[0])
        if not math.isfinite(t):
            raise ScenarioError(
                "speed profile: the car stops before the end of the track and never leaves it"
            )
        return t

    @property
    def duration(self) -> float:
        """Simulated time: until the CG leaves the track, plus ``settle`` [s]."""
        return self.exit_time + self.settle

    def peak_interval(self) -> tuple[float, float]:
        """While the CG is on the circular curve [s] (dP at peak is the end of it)."""
        k = self.track.kinks
        t = self.profile.time_at(np.array([k[1], k[2]]))
        return float(t[0]), float(t[1])

    # -- kinematics ------------------------------------------------------------
    def _grid(self, vehicle: Vehicle) -> np.ndarray:
        a = vehicle.car_body.bogie_half_spacing
        duration = self.duration
        prof = self.profile
        s_end = float(prof.distance(np.array([duration]))[0])
        distances = np.arange(0.0, s_end + self.table_spacing, self.table_spacing)
        # kink passages of bogie 1 (CG at s_k - a), the CG and bogie 2 (CG at s_k + a)
        kinks = self.track.kinks
        distances = np.concatenate([distances, kinks - a, kinks, kinks + a])
        times = prof.time_at(distances[(distances > 0.0) & (distances <= s_end)])
        every = np.arange(0.0, duration, 2.0)
        return _merge_times(np.concatenate([times, every, prof.times]), duration)

    def _kinematics(self, vehicle: Vehicle, t: np.ndarray) -> dict[str, np.ndarray]:
        """Every track input at times t (the second derivatives on the same points)."""
        tr = self.track
        cb, bg = vehicle.car_body, vehicle.bogie
        a = cb.bogie_half_spacing
        half_w = 0.5 * bg.wheelbase
        spacing = bg.wheel_contact_spacing
        g = vehicle.gravity
        s_cg = self.profile.distance(t)
        v = self.profile.speed(t)
        s_bogie = np.stack([s_cg + a, s_cg - a], axis=1)
        s_axle = np.stack(
            [s_cg + a + half_w, s_cg + a - half_w, s_cg - a + half_w, s_cg - a - half_w], 1
        )
        phi_f = tr.roll(s_cg, spacing)
        phi_bogie = tr.roll(s_bogie, spacing)
        heading, offset = tr.heading_and_offset(np.concatenate([s_bogie[:, 0], s_bogie[:, 1]]))
        n = t.size
        theta_b = np.stack([heading[:n], heading[n:]], axis=1)
        theta_chord = (offset[:n] - offset[n:]) / (2.0 * a)
        return {
            "s_cg": s_cg,
            "speed": v,
            "phi_frame": phi_f,
            "bogie_roll": phi_bogie - phi_f[:, None],
            "wheelset_roll": tr.roll(s_axle, spacing) - phi_f[:, None],
            "bogie_yaw": theta_b - theta_chord[:, None],
            "unbalanced": -(v * v * tr.curvature(s_cg) + g * phi_f),
            "bogie_lateral": -(v[:, None] ** 2 * tr.curvature(s_bogie) + g * phi_bogie),
            "frame_roll_acc": _second_derivative(t, phi_f),
            "bogie_roll_acc": _second_derivative(t, phi_bogie),
            "chord_yaw_acc": _second_derivative(t, theta_chord),
        }

    def drive_table(self, vehicle: Vehicle | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Breakpoints [s] and the solver's input table (m, N_DRIVE) for ``vehicle``."""
        if vehicle is None:
            raise ScenarioError("a curve passage needs the vehicle to build its drive table")
        t = self._grid(vehicle)
        kin = self._kinematics(vehicle, t)
        return t, _bogie_drive(vehicle, t, kin)

    def bogie_kinematics(self, vehicle: Vehicle, times: np.ndarray) -> dict[str, np.ndarray]:
        """Track inputs of the wheel load model at ``times`` (see
        :func:`lvsim.model.wheel_loads.wheel_loads`)."""
        grid = self._grid(vehicle)
        kin = self._kinematics(vehicle, grid)
        times = np.asarray(times, dtype=float)
        direct = self._kinematics(vehicle, times)
        acc = np.stack([np.interp(times, grid, kin["bogie_roll_acc"][:, b]) for b in range(2)], 1)
        return {
            "lateral_acceleration": direct["bogie_lateral"],
            "bogie_roll": direct["bogie_roll"],
            "wheelset_roll": direct["wheelset_roll"],
            "roll_acceleration": acc,
        }

    @property
    def force_pattern(self) -> ForcePattern:
        """Quasi-static lateral force at the CG, m a_u (default vehicle mass) [N].

        For the vehicle of a run use :meth:`lateral_force_pattern`.
        """
        return self.lateral_force_pattern(Vehicle.default())

    def lateral_force_pattern(self, vehicle: Vehicle) -> ForcePattern:
        """Quasi-static lateral force at the CG, m a_u, without the fictitious pulses [N]."""
        t = self._grid(vehicle)
        kin = self._kinematics(vehicle, t)
        return ForcePattern(tuple(t), tuple(vehicle.car_body.mass * kin["unbalanced"]))

    def summary_extra(self, result: Any, window: float) -> dict:
        """Scenario keys of ``summary.json``: the track, the speeds, the curve phase."""
        veh = result.vehicle
        tr = self.track
        spacing = veh.bogie.wheel_contact_spacing
        v_eq = equilibrium_speed(tr.radius, tr.cant, spacing, veh.gravity)
        t_in, t_out = self.peak_interval()
        v = np.asarray(self.profile.speeds)
        a_u = v**2 / abs(tr.radius) - veh.gravity * tr.cant / spacing
        return {
            "peak_force_n": float(self.lateral_force_pattern(veh).peak_force),
            "scenario": {
                "kind": "curve",
                "radius_m": tr.radius,
                "cant_mm": tr.cant * 1e3,
                "transition_m": tr.transition,
                "straight_m": tr.straight,
                "curve_length_m": tr.curve_length,
                "speed_kmh": [float(x * 3.6) for x in v],
                "speed_times_s": list(self.profile.times),
                "equilibrium_speed_kmh": v_eq * 3.6,
                "unbalanced_acceleration_mps2": [float(x) for x in a_u],
                "curve_entry_s": t_in,
                "curve_exit_s": t_out,
                "exit_time_s": self.exit_time,
            },
        }
