"""Wheel loads: a quasi-static bogie model under the forces of the car body (MODEL.md §11).

Each bogie is a rigid frame on four equal primary (axle-box) springs, carrying
two wheelsets. The car body loads it through the air springs (vertical forces
at the spring seats, shear forces at the spring tops), the lateral stopper,
the lateral damper and the anti-roll bar; these forces are the reactions of the
model's right-hand side (:func:`lvsim.solver.bogie_forces`). The bogie's own
weight and the lateral field of a curve (gravity component and centrifugal
acceleration) act on its masses. Everything is written in the track-plane frame
of the car body (y to the left, z up, small angles).

Equations, per bogie (x_j = +-w/2, y_j = +-b_p for the axle boxes FL, FR, RL,
RR; s the wheel contact spacing; heights above the rails):

- frame vertical load V = F_L + F_R + m_f g;
- frame roll moment about the axle-height axis of everything but the primary
  springs, M = -b (F_L - F_R) - sum_k (h_k - h_a) Y_k + M_arb
  - (h_f - h_a) m_f a_y - (I_f + m_f h_f (h_f - h_a)) alpha;
- frame pitch moment of the longitudinal shear forces at the spring tops,
  N = (h_top - h_a) X;
- primary forces of the rigid frame, P_j = V/4 - y_j M / (4 b_p^2)
  + x_j N / (4 (w/2)^2) + k_p d t_j, with the track twist under the bogie
  d = b_p (delta_front - delta_rear) / 2 and t = (+1, -1, -1, +1);
- a bogie rolled by delta against the body's frame (cant difference, twist)
  sees the seat loads with the lateral component -(F_L + F_R) delta, added to
  Y at the seat height;
- each wheelset takes half the frame's lateral force, Y_w = (Y + m_f a_y +
  m_f h_f alpha) / 2, at axle height, and
  Q_L + Q_R = P_L + P_R + m_w g,
  (Q_L - Q_R) s / 2 = b_p (P_L - P_R) + h_a (Y_w + m_w a_y).

The eight wheel loads therefore sum to the air spring forces plus the bogie
weights, i.e. to the total weight plus the car body's vertical inertia force.
The bogie is quasi-static: its frame deflection on the primary springs does
not feed back into the air springs.

Wheel order: axle 1 (bogie 1 front) left, right; axle 2 (bogie 1 rear) left,
right; axle 3 (bogie 2 front) left, right; axle 4 (bogie 2 rear) left, right.
"""

from __future__ import annotations

import numpy as np

from lvsim import solver
from lvsim.params import Vehicle

__all__ = [
    "WHEEL_LABELS",
    "axle_imbalance",
    "body_cg_height_above_rail",
    "max_unloading",
    "static_wheel_loads",
    "total_weight",
    "unloading",
    "wheel_loads",
]

WHEEL_LABELS = tuple(f"axle{a}_{side}" for a in range(1, 5) for side in ("left", "right"))

# forces[..., b, :] columns (see lvsim.solver.bogie_forces)
_FZ_LEFT, _FZ_RIGHT, _FY, _DEPTH_FY, _M_ARB, _FX = range(6)


def body_cg_height_above_rail(vehicle: Vehicle) -> float:
    """Car body CG above the rails at the reference pose [m].

    h_c = air spring seat height + total air spring height H_ref + h_g.
    """
    return (
        vehicle.bogie.spring_seat_height
        + solver.reference_height(vehicle)
        + vehicle.car_body.cg_height
    )


def total_weight(vehicle: Vehicle) -> float:
    """Weight of car body, both bogie frames and four wheelsets [N]."""
    bg = vehicle.bogie
    return (vehicle.car_body.mass + 2 * bg.frame_mass + 4 * bg.wheelset_mass) * vehicle.gravity


def wheel_loads(
    vehicle: Vehicle,
    forces: np.ndarray,
    lateral_acceleration: np.ndarray | None = None,
    bogie_roll: np.ndarray | None = None,
    wheelset_roll: np.ndarray | None = None,
    roll_acceleration: np.ndarray | None = None,
) -> np.ndarray:
    """The eight wheel loads Q from the forces the car body puts on its bogies [N].

    Parameters
    ----------
    vehicle : Vehicle
        Uses ``vehicle.bogie`` and the car body geometry.
    forces : ndarray (..., 2, 6)
        Per bogie, the columns of :func:`lvsim.solver.bogie_forces`: vertical
        loads at the left and right spring seats [N], lateral force [N], sum of
        depth below the body CG times lateral force [N m], anti-roll bar moment
        [N m], longitudinal force at the spring tops [N].
    lateral_acceleration : ndarray (..., 2), optional
        Lateral field on the bogie masses in the bogie's own track plane, +y
        [m/s^2]: in a curve -(V^2 kappa + g phi_track) at the bogie. Default 0.
    bogie_roll : ndarray (..., 2), optional
        Roll of each bogie frame relative to the car body's track-plane frame
        [rad] (cant difference, twist). The body's vertical seat loads then have
        the component -(F_L + F_R) delta along the bogie's lateral axis, at the
        seat height. Default 0.
    wheelset_roll : ndarray (..., 4), optional
        Roll of each wheelset (its track cant) relative to the car body's
        track-plane frame [rad], axles 1-4. Only the difference within a bogie
        (wheelbase twist) acts here. Default 0.
    roll_acceleration : ndarray (..., 2), optional
        Absolute roll acceleration of each bogie frame about the rail level
        [rad/s^2]. Default 0.

    Returns
    -------
    ndarray (..., 8)
        Wheel loads normal to the track plane [N], order :data:`WHEEL_LABELS`.
    """
    f = np.asarray(forces, dtype=float)
    shape = f.shape[:-2]
    acc = _broadcast(lateral_acceleration, shape, 2)
    delta = _broadcast(bogie_roll, shape, 2)
    roll = _broadcast(wheelset_roll, shape, 4)
    alpha = _broadcast(roll_acceleration, shape, 2)
    bg, cb = vehicle.bogie, vehicle.car_body
    g = vehicle.gravity
    h_c = body_cg_height_above_rail(vehicle)
    h_a = bg.axle_height
    h_f = bg.frame_cg_height
    h_seat = bg.spring_seat_height
    b = cb.spring_half_spacing
    bp = bg.primary_half_spacing
    half_w = 0.5 * bg.wheelbase
    s = bg.wheel_contact_spacing
    out = np.empty(shape + (8,))
    for k in range(2):
        fb = f[..., k, :]
        a_y = acc[..., k]
        al = alpha[..., k]
        vertical = fb[..., _FZ_LEFT] + fb[..., _FZ_RIGHT] + bg.frame_mass * g
        # body loads in the bogie's own frame, rolled by delta against the body's frame
        seat_lateral = -(fb[..., _FZ_LEFT] + fb[..., _FZ_RIGHT]) * delta[..., k]
        body_lateral = fb[..., _FY] + seat_lateral
        lateral_moment = (
            (h_c - h_a) * fb[..., _FY] - fb[..., _DEPTH_FY] + (h_seat - h_a) * seat_lateral
        )
        moment = (
            -b * (fb[..., _FZ_LEFT] - fb[..., _FZ_RIGHT])
            - lateral_moment
            + fb[..., _M_ARB]
            - (h_f - h_a) * bg.frame_mass * a_y
            - (bg.frame_roll_inertia + bg.frame_mass * h_f * (h_f - h_a)) * al
        )
        pitch = (h_c - cb.cg_height - h_a) * fb[..., _FX]
        twist = bg.primary_stiffness * bp * 0.5 * (roll[..., 2 * k] - roll[..., 2 * k + 1])
        lateral = 0.5 * (body_lateral + bg.frame_mass * a_y + bg.frame_mass * h_f * al)
        for axle, x_sign, t_left in ((0, 1.0, 1.0), (1, -1.0, -1.0)):
            p_common = 0.25 * vertical + x_sign * half_w * pitch / (4.0 * half_w**2)
            p_roll = -bp * moment / (4.0 * bp**2)
            p_left = p_common + p_roll + t_left * twist
            p_right = p_common - p_roll - t_left * twist
            total = p_left + p_right + bg.wheelset_mass * g
            diff = (
                2.0 * bp * (p_left - p_right) + 2.0 * h_a * (lateral + bg.wheelset_mass * a_y)
            ) / s
            j = 4 * k + 2 * axle
            out[..., j] = 0.5 * (total + diff)
            out[..., j + 1] = 0.5 * (total - diff)
    return out


def static_wheel_loads(vehicle: Vehicle) -> np.ndarray:
    """Wheel loads of the car at rest on level track, each spring carrying m g / 4 [N] (8,)."""
    w = solver.static_corner_load(vehicle)
    forces = np.zeros((2, 6))
    forces[:, _FZ_LEFT] = w
    forces[:, _FZ_RIGHT] = w
    return wheel_loads(vehicle, forces)


def axle_imbalance(q: np.ndarray) -> np.ndarray:
    """Wheel load imbalance per axle, (Q_L - Q_R) / (Q_L + Q_R) [-] (..., 4)."""
    q = np.asarray(q, dtype=float)
    left = q[..., 0::2]
    right = q[..., 1::2]
    return (left - right) / (left + right)


def unloading(q: np.ndarray, q0: np.ndarray) -> np.ndarray:
    """Wheel unloading dQ/Q0 = (Q0 - Q)/Q0 of each wheel [-] (..., 8); > 0 unloads."""
    q0 = np.asarray(q0, dtype=float)
    return (q0 - np.asarray(q, dtype=float)) / q0


def max_unloading(q: np.ndarray, q0: np.ndarray) -> np.ndarray:
    """Largest unloading dQ/Q0 of the four wheels of each bogie at each sample [-] (..., 2)."""
    du = unloading(q, q0)
    return np.stack([du[..., 0:4].max(axis=-1), du[..., 4:8].max(axis=-1)], axis=-1)


def _broadcast(value, shape: tuple[int, ...], width: int) -> np.ndarray:
    if value is None:
        return np.zeros(shape + (width,))
    return np.broadcast_to(np.asarray(value, dtype=float), shape + (width,))
