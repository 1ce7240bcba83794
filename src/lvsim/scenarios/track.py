"""Track geometry, curve passage and the stationary twist test (MODEL.md section 11).

Track
-----
A :class:`Track` is straight, transition, circular curve, transition, straight
(straight track continues before and after). In the transitions the curvature
and the cant grow linearly with the distance s along the track (a clothoid with
a straight cant ramp), so at the cant equilibrium speed the unbalanced lateral
acceleration is zero everywhere. The cant C is the height of the outer rail
above the inner one; it turns the track about its centreline at rail level by
phi_track = -sign(R) C / 2s (2s the wheel contact spacing; about +x, y to the
left: a left-hand curve, R > 0, raises the right rail, phi < 0).

Curve passage
-------------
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

Twist test
----------
:class:`TwistTest` stands the car on a twisted track in the spirit of EN 14363:
a cant difference between the bogie centres (car twist, per mille of the bogie
spacing) and between the axles of each bogie (wheelbase twist, per mille of the
wheelbase), ramped in and held, with the air springs inflated (the LVs act
over time) or deflated (the emergency springs carry the body). The mean track
plane stays level.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from lvsim.limits import MAX_DURATION_S, plain
from lvsim.model import layout
from lvsim.model.params import Vehicle
from lvsim.model.wheel_loads import body_cg_height_above_rail
from lvsim.scenarios.lateral_test import ForcePattern, ScenarioError

__all__ = [
    "MAX_SPEED",
    "MIN_RADIUS",
    "CurvePassage",
    "SpeedProfile",
    "Track",
    "TwistTest",
    "equilibrium_speed",
    "stopping_profile",
]


#: Smallest magnitude of a curve radius [m].
MIN_RADIUS = 10.0
#: Largest running speed [m/s] (540 km/h).
MAX_SPEED = 150.0


def _finite(name: str, value: float, lo: float | None = None, hi: float | None = None) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise ScenarioError(f"{name} = {plain(value)}: must be a finite number")
    if lo is not None and value < lo:
        raise ScenarioError(f"{name} = {value:g}: must be >= {lo:g}")
    if hi is not None and value > hi:
        raise ScenarioError(f"{name} = {value:g}: must be <= {hi:g}")
    return float(value)


# ------------------------------------------------------------------ track geometry
@dataclass(frozen=True)
class Track:
    """Straight, transition, circular curve, transition, straight.

    Parameters
    ----------
    radius : float
        Radius of the circular curve [m]; > 0 turns left (+y), < 0 right.
        At least 10 m in magnitude.
    cant : float
        Cant of the circular curve, outer rail above inner rail [m], 0 to 0.3.
    transition : float, default 80.0
        Length of each transition curve [m]; 0 gives a step in curvature and cant.
    straight : float, default 50.0
        Length of the straight before and after the curve [m] (the track is
        straight beyond it too).
    curve_length : float, default 200.0
        Length of the circular curve [m].
    """

    radius: float
    cant: float
    transition: float = 80.0
    straight: float = 50.0
    curve_length: float = 200.0

    def __post_init__(self) -> None:
        _finite("radius", self.radius)
        if abs(self.radius) < MIN_RADIUS:
            raise ScenarioError(
                f"radius = {self.radius:g} m: its magnitude must be >= {MIN_RADIUS:g} m"
            )
        _finite("cant", self.cant, 0.0, 0.3)
        _finite("transition", self.transition, 0.0, 1e4)
        _finite("straight", self.straight, 0.0, 1e5)
        _finite("curve_length", self.curve_length, 0.0, 1e5)

    @property
    def kinks(self) -> np.ndarray:
        """Track positions where the transitions start and end [m] (4,)."""
        s0 = self.straight
        s1 = s0 + self.transition
        s2 = s1 + self.curve_length
        return np.array([s0, s1, s2, s2 + self.transition])

    @property
    def length(self) -> float:
        """From the start of the first straight to the end of the last [m]."""
        return float(self.kinks[3] + self.straight)

    def _ramp(self, s: np.ndarray) -> np.ndarray:
        """0 on the straights, 1 on the circular curve, linear in the transitions [-]."""
        s = np.asarray(s, dtype=float)
        k = self.kinks
        if self.transition > 0.0:
            return np.interp(s, k, [0.0, 1.0, 1.0, 0.0])
        return ((s >= k[1]) & (s < k[2])).astype(float)

    def curvature(self, s: np.ndarray) -> np.ndarray:
        """Signed curvature kappa(s) = 1/R on the circular curve [1/m] (> 0 turning left)."""
        return self._ramp(s) / self.radius

    def cant_at(self, s: np.ndarray) -> np.ndarray:
        """Cant, outer rail above inner rail [m]."""
        return self._ramp(s) * self.cant

    def roll(self, s: np.ndarray, contact_spacing: float) -> np.ndarray:
        """Track roll angle about +x, phi_track = -sign(R) C(s) / 2s [rad]."""
        return -math.copysign(1.0, self.radius) * self.cant_at(s) / contact_spacing

    def heading_and_offset(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Heading theta(s) [rad] and lateral position Y(s) [m] of the centreline.

        Small angles: theta = integral of kappa, Y = integral of theta, both 0 at
        s = 0. Integrated on a 0.05 m grid holding the kinks (exact for theta).
        """
        s = np.asarray(s, dtype=float)
        lo = min(0.0, float(np.min(s)) if s.size else 0.0) - 1.0
        hi = max(self.length, float(np.max(s)) if s.size else 0.0) + 1.0
        grid = np.union1d(np.arange(lo, hi + 0.05, 0.05), self.kinks)
        kappa = self.curvature(grid)
        theta = np.concatenate([[0.0], np.cumsum(0.5 * (kappa[1:] + kappa[:-1]) * np.diff(grid))])
        offset = np.concatenate([[0.0], np.cumsum(0.5 * (theta[1:] + theta[:-1]) * np.diff(grid))])
        theta0 = np.interp(0.0, grid, theta)
        offset0 = np.interp(0.0, grid, offset)
        theta -= theta0
        offset -= offset0 + theta0 * grid  # so that theta(0) = 0 and Y(0) = 0
        return np.interp(s, grid, theta), np.interp(s, grid, offset)


def equilibrium_speed(radius: float, cant: float, contact_spacing: float, gravity: float) -> float:
    """Cant equilibrium speed V = sqrt(g |R| C / 2s), where V^2/R = g C / 2s [m/s]."""
    return math.sqrt(gravity * abs(radius) * cant / contact_spacing)


# ------------------------------------------------------------------ speed
@dataclass(frozen=True)
class SpeedProfile:
    """Speed of the car against time, piecewise linear, held after the last point.

    Parameters
    ----------
    times : sequence of float
        Breakpoints [s], strictly increasing, the first at 0.
    speeds : sequence of float
        Speed at each breakpoint [m/s], >= 0 (the car never backs up).
    """

    times: tuple[float, ...]
    speeds: tuple[float, ...]

    def __post_init__(self) -> None:
        t = np.asarray(self.times, dtype=float)
        v = np.asarray(self.speeds, dtype=float)
        if t.ndim != 1 or t.size < 1 or v.shape != t.shape:
            raise ScenarioError("speed profile: give one speed per time, at least one point")
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(v))):
            raise ScenarioError("speed profile: times and speeds must be finite numbers")
        if t[0] != 0.0:
            raise ScenarioError(f"speed profile: the first time is {t[0]:g} s, must be 0")
        if np.any(np.diff(t) <= 0.0):
            raise ScenarioError("speed profile: times must increase strictly")
        if np.any(v < 0.0) or np.any(v > MAX_SPEED):
            raise ScenarioError(f"speed profile: speeds must be within 0..{MAX_SPEED:g} m/s")
        object.__setattr__(self, "times", tuple(float(x) for x in t))
        object.__setattr__(self, "speeds", tuple(float(x) for x in v))

    @classmethod
    def constant(cls, speed: float) -> SpeedProfile:
        """Constant speed [m/s]."""
        return cls((0.0,), (_finite("speed", speed, 0.0, MAX_SPEED),))

    @classmethod
    def from_points(cls, points: Sequence[tuple[float, float]]) -> SpeedProfile:
        """Profile from ``[(time_s, speed_mps), ...]``."""
        pts = list(points)
        return cls(tuple(p[0] for p in pts), tuple(p[1] for p in pts))

    def speed(self, t: np.ndarray) -> np.ndarray:
        """Speed at time(s) t [m/s]."""
        return np.interp(t, self.times, self.speeds)

    def distance(self, t: np.ndarray) -> np.ndarray:
        """Distance travelled from t = 0 [m] (exact for the piecewise-linear speed)."""
        t = np.asarray(t, dtype=float)
        tk = np.asarray(self.times)
        vk = np.asarray(self.speeds)
        seg = np.concatenate([[0.0], np.cumsum(0.5 * (vk[1:] + vk[:-1]) * np.diff(tk))])
        k = np.clip(np.searchsorted(tk, t, side="right") - 1, 0, tk.size - 1)
        dt = t - tk[k]
        v0 = vk[k]
        slope = np.zeros_like(dt)
        inner = k < tk.size - 1
        slope[inner] = (vk[k[inner] + 1] - v0[inner]) / (tk[k[inner] + 1] - tk[k[inner]])
        return seg[k] + v0 * dt + 0.5 * slope * dt * dt

    def time_at(self, distance: np.ndarray) -> np.ndarray:
        """First time at which the car has travelled ``distance`` [s] (inf if never)."""
        d = np.asarray(distance, dtype=float)
        flat = np.atleast_1d(d).ravel()
        t_last = self.times[-1]
        v_end = self.speeds[-1]
        d_last = float(self.distance(np.array([t_last]))[0])
        out = np.empty_like(flat)
        beyond = flat > d_last
        with np.errstate(divide="ignore"):
            out[beyond] = t_last + (flat[beyond] - d_last) / v_end if v_end > 0.0 else math.inf
        inner = ~beyond
        lo = np.zeros(int(inner.sum()))
        hi = np.full_like(lo, t_last)
        target = flat[inner]
        for _ in range(60):  # bisection on the monotone distance, 2^-60 of the span
            mid = 0.5 * (lo + hi)
            below = self.distance(mid) < target
            lo = np.where(below, mid, lo)
            hi = np.where(below, hi, mid)
        out[inner] = np.where(target <= 0.0, 0.0, hi)
        return out.reshape(d.shape)


def stopping_profile(
    track: Track,
    speed: float,
    deceleration: float = 0.5,
    dwell: float = 60.0,
) -> SpeedProfile:
    """Run in at ``speed``, stop with the CG at the middle of the circular curve, stand
    for ``dwell``, then accelerate back to ``speed`` (both at ``deceleration``).

    Parameters
    ----------
    track : Track
    speed : float
        Running speed [m/s], > 0.
    deceleration : float, default 0.5
        Braking and starting acceleration [m/s^2].
    dwell : float, default 60.0
        Standing time in the curve [s].
    """
    v = _finite("speed", speed, 1e-3, MAX_SPEED)
    a = _finite("deceleration", deceleration, 1e-3, 5.0)
    dwell = _finite("dwell", dwell, 0.0, 1e5)
    s_stop = 0.5 * (track.kinks[1] + track.kinks[2])
    s_brake = s_stop - v * v / (2.0 * a)
    if s_brake < 0.0:
        raise ScenarioError(
            f"speed = {v:g} m/s ({v * 3.6:g} km/h): the car cannot stop at the curve middle "
            f"({s_stop:g} m along the track) with {a:g} m/s^2 from the start of the track; "
            f"at most {math.sqrt(2.0 * a * s_stop) * 3.6:.3g} km/h, or a longer straight"
        )
    t1 = s_brake / v
    t2 = t1 + v / a
    t3 = t2 + dwell
    t4 = t3 + v / a
    pts = [(0.0, v), (t1, v), (t2, 0.0)]
    if dwell > 0.0:
        pts.append((t3, 0.0))
    pts.append((t4, v))
    if t1 == 0.0:
        pts = pts[1:]
    return SpeedProfile.from_points(pts)


# ------------------------------------------------------------------ helpers
def _second_derivative(t: np.ndarray, f: np.ndarray) -> np.ndarray:
    """Second derivative of the piecewise-linear interpolant of f, as nodal values of a
    hat-function series with the exact integral (the slope change at each node)."""
    out = np.zeros_like(f)
    if t.size < 3:
        return out
    slope = np.diff(f, axis=0) / np.diff(t)[:, None] if f.ndim == 2 else np.diff(f) / np.diff(t)
    span = (t[2:] - t[:-2])[:, None] if f.ndim == 2 else t[2:] - t[:-2]
    out[1:-1] = 2.0 * (slope[1:] - slope[:-1]) / span
    return out


def _merge_times(times: np.ndarray, duration: float) -> np.ndarray:
    t = np.unique(np.clip(times[np.isfinite(times)], 0.0, duration))
    t = np.union1d(t, [0.0, duration])
    keep = np.concatenate([[True], np.diff(t) > 1e-6])
    t = t[keep]
    if t[-1] < duration:
        t[-1] = duration
    return t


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


def _bogie_drive(vehicle: Vehicle, t: np.ndarray, kin: dict[str, np.ndarray]) -> np.ndarray:
    """The solver's drive table from the track kinematics (see the module docstring)."""
    cb, bg, ls = vehicle.car_body, vehicle.bogie, vehicle.lateral_stopper
    b = cb.spring_half_spacing
    h_c = body_cg_height_above_rail(vehicle)
    h_stop = h_c - ls.depth_below_cg
    table = np.zeros((t.size, layout.N_DRIVE))
    alpha = kin["frame_roll_acc"]
    table[:, layout.D_FORCE_Y] = cb.mass * (kin["unbalanced"] + h_c * alpha)
    table[:, layout.D_MOMENT_X] = -cb.roll_inertia * alpha
    table[:, layout.D_MOMENT_Z] = -cb.yaw_inertia * kin["chord_yaw_acc"]
    for i in range(4):
        bogie = i // 2
        y_i = b if i % 2 == 0 else -b
        delta = kin["bogie_roll"][:, bogie]
        table[:, layout.D_SEAT_Z + i] = y_i * delta
        table[:, layout.D_SEAT_Y + i] = -bg.spring_seat_height * delta
        table[:, layout.D_SEAT_X + i] = -y_i * kin["bogie_yaw"][:, bogie]
    for bogie in range(2):
        table[:, layout.D_STOPPER_Y + bogie] = -h_stop * kin["bogie_roll"][:, bogie]
        # the lateral field on the bogie's masses in its own plane (frame roll equation)
        table[:, layout.D_FRAME_ACC_Y + bogie] = kin["bogie_lateral"][:, bogie]
    return table


# ------------------------------------------------------------------ twist test
@dataclass(frozen=True)
class TwistTest:
    """Stationary twisted-track test: ramp the twist in, hold, read dQ/Q0.

    Parameters
    ----------
    car_twist : float, default 3e-3
        Cant difference between the two bogie centres divided by their distance
        2a [-] (3e-3 = 3 per mille); positive raises the left rail toward bogie 1.
    wheelbase_twist : float, default 7e-3
        Cant difference between the two axles of each bogie divided by the
        wheelbase [-], same sense as ``car_twist`` on both bogies.
    deflated : bool, default False
        Air springs deflated: the emergency springs carry the body, no air flows.
    start : float, default 5.0
        Time at rest before the ramp [s].
    ramp : float, default 10.0
        Ramp time of the twist [s].
    hold : float, default 150.0
        Time held at full twist [s] (the LVs act meanwhile).
    end_window : float, default 10.0
        Window at the end whose mean gives the end values [s].
    """

    car_twist: float = 3e-3
    wheelbase_twist: float = 7e-3
    deflated: bool = False
    start: float = 5.0
    ramp: float = 10.0
    hold: float = 150.0
    end_window: float = 10.0
    force_height: float = 0.0

    def __post_init__(self) -> None:
        _finite("car_twist", self.car_twist, -0.05, 0.05)
        _finite("wheelbase_twist", self.wheelbase_twist, -0.05, 0.05)
        _finite("start", self.start, 0.0, 1e4)
        _finite("ramp", self.ramp, 1e-3, 1e4)
        _finite("hold", self.hold, 0.0, 1e5)
        _finite("end_window", self.end_window, 1e-3)
        if self.duration > MAX_DURATION_S:
            raise ScenarioError(
                f"twist test: {self.duration:g} s of simulated time; at most {MAX_DURATION_S:g} s"
            )
        if self.end_window > self.duration:
            raise ScenarioError(
                f"end_window = {self.end_window:g} s: longer than the run ({self.duration:g} s)"
            )

    @property
    def duration(self) -> float:
        """start + ramp + hold [s]."""
        return self.start + self.ramp + self.hold

    @property
    def twisted_time(self) -> float:
        """End of the ramp [s]."""
        return self.start + self.ramp

    def peak_interval(self) -> tuple[float, float]:
        """The hold at full twist [s]."""
        return self.twisted_time, self.duration

    def _fraction(self, t: np.ndarray) -> np.ndarray:
        return np.interp(t, [0.0, self.start, self.twisted_time], [0.0, 0.0, 1.0])

    def rolls(self, vehicle: Vehicle) -> tuple[np.ndarray, np.ndarray]:
        """Full-twist roll of the bogies (2,) and of the wheelsets (4,) [rad]."""
        a = vehicle.car_body.bogie_half_spacing
        half_w = 0.5 * vehicle.bogie.wheelbase
        spacing = vehicle.bogie.wheel_contact_spacing
        cant_b = np.array([self.car_twist * a, -self.car_twist * a])
        wb = self.wheelbase_twist * half_w
        cant_w = np.array([cant_b[0] + wb, cant_b[0] - wb, cant_b[1] + wb, cant_b[1] - wb])
        return cant_b / spacing, cant_w / spacing

    def drive_table(self, vehicle: Vehicle | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Breakpoints [s] and the solver's input table (m, N_DRIVE) for ``vehicle``."""
        if vehicle is None:
            raise ScenarioError("a twist test needs the vehicle to build its drive table")
        t = _merge_times(np.array([0.0, self.start, self.twisted_time]), self.duration)
        kin = self._kinematics(vehicle, t)
        return t, _bogie_drive(vehicle, t, kin)

    def _kinematics(self, vehicle: Vehicle, t: np.ndarray) -> dict[str, np.ndarray]:
        f = self._fraction(t)
        bogie, wheelset = self.rolls(vehicle)
        g = vehicle.gravity
        zeros = np.zeros(t.size)
        return {
            "bogie_roll": f[:, None] * bogie,
            "wheelset_roll": f[:, None] * wheelset,
            "bogie_yaw": np.zeros((t.size, 2)),
            "unbalanced": zeros,
            "bogie_lateral": -g * f[:, None] * bogie,
            "frame_roll_acc": zeros,
            "bogie_roll_acc": np.zeros((t.size, 2)),
            "chord_yaw_acc": zeros,
        }

    def bogie_kinematics(self, vehicle: Vehicle, times: np.ndarray) -> dict[str, np.ndarray]:
        """Track inputs of the wheel load model at ``times``."""
        kin = self._kinematics(vehicle, np.asarray(times, dtype=float))
        return {
            "lateral_acceleration": kin["bogie_lateral"],
            "bogie_roll": kin["bogie_roll"],
            "wheelset_roll": kin["wheelset_roll"],
            "roll_acceleration": kin["bogie_roll_acc"],
        }

    @property
    def force_pattern(self) -> ForcePattern:
        """No external lateral force (the mean track plane stays level) [N]."""
        return ForcePattern((0.0, self.duration), (0.0, 0.0))

    def summary_extra(self, result: Any, window: float) -> dict:
        """Twist keys of ``summary.json``: dQ/Q0 at the end of the ramp and at the end."""
        t = result.time
        unl = result.wheel_unloading
        after = [float(np.interp(self.twisted_time, t, unl[:, b])) for b in range(2)]
        mask = t >= t[-1] - window - 1e-9
        end = [float(unl[mask, b].mean()) for b in range(2)]
        limit = result.vehicle.wheel_load_limits.unloading
        return {
            "unloading_after_ramp": after,
            "unloading_end": end,
            "scenario": {
                "kind": "twist",
                "car_twist_per_mille": self.car_twist * 1e3,
                "wheelbase_twist_per_mille": self.wheelbase_twist * 1e3,
                "deflated": bool(self.deflated),
                "ramp_s": self.ramp,
                "hold_s": self.hold,
                "unloading_ok": bool(max(after + end) <= limit),
            },
        }
