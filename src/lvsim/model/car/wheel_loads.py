"""Wheel loads from the bogie frames' primary forces (docs/model.md sections 9 and 13.1).

Each bogie is a rigid frame on four equal primary (axle-box) springs, carrying
two wheelsets. The loads the car body puts on the frame are the reactions of
the model's right-hand side, each at its point (:func:`lvsim.model.car.rhs.frame_loads`):
the air spring loads where the spring tops stand (a spring top displaced
sideways by q carries its load at q off the seat: the P-delta moment of the
displaced load paths), the shear forces at the spring tops, the stopper, the
lateral damper and the anti-roll bar. With the frames on their primary
(vehicle ``default``) the primary forces come from the frame states; with the
frames fixed (``seed``) from the frame's quasi-static equilibrium. Everything
is written in the track-plane frame of the car body (y to the left, z up,
small angles).

Equations, per bogie (x_j = +-w/2, y_j = +-b_p for the axle boxes; s the wheel
contact spacing; heights above the rails; columns of ``frame_loads``: V, M, Y,
X, P, M_p):

- frame pitch moment of the body's loads on the frame about the axle line,
  each longitudinal force at its own height above the axles and each spring
  load where its top stands, N = (h_top - h_a) X_shear + (h_c - h_t - h_a)
  X_link + sum F_i q_x,i (shear springs at the spring tops, the traction link
  at its line, the P-delta in pitch; column N of ``frame_loads``), shared out
  quasi-statically between the axles; given only the six columns V..M_p, all
  of X is taken at the spring tops, N = (h_top - h_a) X;
- primary force of each axle box, P_j = P/4 + x_j N / (4 (w/2)^2)
  + y_j M_p' / (4 b_p^2) + k_p d t_j, with the track twist under the bogie
  d = b_p (delta_front - delta_rear) / 2, t = (+1, -1, -1, +1), and M_p' the
  primary roll moment (with the frames fixed it also carries the frame's
  inertia in the track's roll acceleration, (I_f + m_f h_f (h_f - h_a)) alpha);
- a bogie rolled by delta against the body's frame (cant difference, twist)
  sees the body's vertical load with the lateral component -V delta;
- each wheelset takes half the frame's lateral force, Y_w = (Y - V delta +
  m_f a_y [+ m_f h_f alpha, frames fixed]) / 2, at axle height, and
  Q_L + Q_R = P_L + P_R + m_w g,
  (Q_L - Q_R) s / 2 = b_p (P_L - P_R) + h_a (Y_w + m_w a_y).

Summed over the car, s/2 sum (Q_L - Q_R) is the lateral force times its
height plus sum m g y over the body and the frames (the global moment
balance, tested), and the eight wheel loads sum to the total weight plus the
inertia forces.

Wheel order: axle 1 (bogie 1 front) left, right; axle 2 (bogie 1 rear) left,
right; axle 3 (bogie 2 front) left, right; axle 4 (bogie 2 rear) left, right.
"""

from __future__ import annotations

import numpy as np

from lvsim.model.car import parameters as car_parameters
from lvsim.model.jit import njit, python_function
from lvsim.model.vehicle.params import Vehicle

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

# forces[..., b, :] columns (see lvsim.model.car.rhs.frame_loads)
_V, _M, _Y, _X, _P, _MP, _N = range(7)


def body_cg_height_above_rail(vehicle: Vehicle) -> float:
    """Car body CG above the rails at the reference pose [m].

    h_c = air spring seat height + total air spring height H_ref + h_g.
    """
    return (
        vehicle.bogie.spring_seat_height
        + car_parameters.reference_height(vehicle)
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
    """The eight wheel loads Q from the loads on the bogie frames [N].

    Parameters
    ----------
    vehicle : Vehicle
        Uses ``vehicle.bogie`` and the car body geometry.
    forces : ndarray (..., 2, 7) or (..., 2, 6)
        Per bogie, the columns of :func:`lvsim.model.car.rhs.frame_loads`: vertical
        load of the body on the frame V [N], roll moment about the axle-box
        axis of everything but the primary M [N m], lateral force Y [N],
        longitudinal force X [N], primary vertical force P [N], primary roll
        moment M_p [N m] and the pitch moment of the longitudinal forces about
        the axles N [N m] (without it, all of X at the spring tops).
    lateral_acceleration : ndarray (..., 2), optional
        Lateral field on the bogie masses in the bogie's own track plane, +y
        [m/s^2]: in a curve -(V^2 kappa + g phi_track) at the bogie. Default 0.
    bogie_roll : ndarray (..., 2), optional
        Roll of each bogie's track relative to the car body's track-plane frame
        [rad] (cant difference, twist). Default 0.
    wheelset_roll : ndarray (..., 4), optional
        Roll of each wheelset (its track cant) relative to the car body's
        track-plane frame [rad], axles 1-4. Only the difference within a bogie
        (wheelbase twist) acts here. Default 0.
    roll_acceleration : ndarray (..., 2), optional
        Absolute roll acceleration of each bogie's track [rad/s^2]; its inertia
        term acts with the frames fixed (frames on their primary move by their
        own states). Default 0.

    Returns
    -------
    ndarray (..., 8)
        Wheel loads normal to the track plane [N], order :data:`WHEEL_LABELS`.
    """
    f = np.asarray(forces, dtype=float)
    shape = f.shape[:-2]
    bg, cb = vehicle.bogie, vehicle.car_body
    h_c = body_cg_height_above_rail(vehicle)
    rows = int(np.prod(shape, dtype=np.int64))
    out = np.empty((rows, 8))
    _wheel_loads_rows(
        np.ascontiguousarray(f.reshape((rows,) + f.shape[-2:])),
        _rows(lateral_acceleration, shape, 2, rows),
        _rows(bogie_roll, shape, 2, rows),
        _rows(wheelset_roll, shape, 4, rows),
        _rows(roll_acceleration, shape, 2, rows),
        vehicle.gravity,
        bg.axle_height,
        bg.frame_cg_height,
        bg.primary_half_spacing,
        0.5 * bg.wheelbase,
        bg.wheel_contact_spacing,
        bg.frame_mass,
        bg.frame_roll_inertia,
        bg.wheelset_mass,
        bg.primary_stiffness,
        h_c - cb.cg_height - bg.axle_height,  # spring tops above the axles
        not bg.frames_on_primary,
        out,
    )
    return out.reshape(shape + (8,))


def _rows(value, shape: tuple[int, ...], width: int, rows: int) -> np.ndarray:
    """An optional input of :func:`wheel_loads` as (rows, width) (0 where not given)."""
    if value is None:
        return np.zeros((rows, width))
    full = np.broadcast_to(np.asarray(value, dtype=float), shape + (width,))
    return np.ascontiguousarray(full.reshape(rows, width))


@njit(cache=True)
def _wheel_loads_rows(
    f, acc, delta, roll, alpha, g, h_a, h_f, bp, half_w, s, m_f, i_f, m_w, k_p, top, fixed, out
):
    """The equations of :func:`wheel_loads` (module docstring) row by row into ``out``
    (rows, 8): g, the axle and frame CG heights, b_p, w/2, the contact spacing, the
    frame's mass and roll inertia, the wheelset mass, k_p, the spring tops above the
    axles [SI]; ``fixed`` for frames without a primary."""
    with_pitch = f.shape[2] > _N
    for r in range(f.shape[0]):
        for k in range(2):
            a_y = acc[r, k]
            al = alpha[r, k]
            primary_moment = f[r, k, _MP]
            frame_lateral = f[r, k, _Y] - f[r, k, _V] * delta[r, k] + m_f * a_y
            if fixed:
                primary_moment = primary_moment + (i_f + m_f * h_f * (h_f - h_a)) * al
                frame_lateral = frame_lateral + m_f * h_f * al
            pitch = f[r, k, _N] if with_pitch else top * f[r, k, _X]
            twist = k_p * bp * 0.5 * (roll[r, 2 * k] - roll[r, 2 * k + 1])
            lateral = 0.5 * frame_lateral
            for axle in range(2):
                x_sign = 1.0 if axle == 0 else -1.0
                t_left = x_sign
                p_common = 0.25 * f[r, k, _P] + x_sign * half_w * pitch / (4.0 * half_w**2)
                p_roll = bp * primary_moment / (4.0 * bp**2)
                p_left = p_common + p_roll + t_left * twist
                p_right = p_common - p_roll - t_left * twist
                total = p_left + p_right + m_w * g
                diff = (2.0 * bp * (p_left - p_right) + 2.0 * h_a * (lateral + m_w * a_y)) / s
                j = 4 * k + 2 * axle
                out[r, j] = 0.5 * (total + diff)
                out[r, j + 1] = 0.5 * (total - diff)


def static_wheel_loads(vehicle: Vehicle) -> np.ndarray:
    """Wheel loads of the car at rest on level track, each spring carrying m g / 4 [N] (8,)."""
    w = car_parameters.static_corner_load(vehicle)
    forces = np.zeros((2, 7))
    forces[:, _V] = 2.0 * w
    forces[:, _P] = 2.0 * w + vehicle.bogie.frame_mass * vehicle.gravity
    return wheel_loads(vehicle, forces)


def axle_imbalance(q: np.ndarray) -> np.ndarray:
    """Wheel load imbalance per axle, (Q_L - Q_R) / (Q_L + Q_R) [-] (..., 4)."""
    q = np.asarray(q, dtype=float)
    left = q[..., 0::2]
    right = q[..., 1::2]
    return (left - right) / (left + right)


@njit(cache=True, inline="always", error_model="numpy")  # Q0 = 0: inf as in numpy
def _unloading(q, q0):
    """dQ/Q0 = (Q0 - Q)/Q0 [-] of one wheel (or, in numpy, of arrays): the law of
    :func:`unloading` and of :func:`max_unloading`'s rows."""
    return (q0 - q) / q0


def unloading(q: np.ndarray, q0: np.ndarray) -> np.ndarray:
    """Wheel unloading dQ/Q0 = (Q0 - Q)/Q0 of each wheel [-] (..., 8); > 0 unloads."""
    return python_function(_unloading)(np.asarray(q, dtype=float), np.asarray(q0, dtype=float))


def max_unloading(q: np.ndarray, q0: np.ndarray) -> np.ndarray:
    """Largest unloading dQ/Q0 of the four wheels of each bogie at each sample [-] (..., 2).

    max(max(du_1, du_2), max(du_3, du_4)) per bogie, du of :func:`unloading`, with
    ``np.maximum``'s NaN propagation; row by row in compiled code (no (..., 8)
    temporaries), Q0 broadcast against Q.
    """
    q = np.asarray(q, dtype=float)
    q0 = np.asarray(q0, dtype=float)
    shape = np.broadcast_shapes(q.shape, q0.shape)[:-1]
    rows = int(np.prod(shape, dtype=np.int64))
    q_rows = np.ascontiguousarray(np.broadcast_to(q, shape + (8,)).reshape(rows, 8))
    if q0.shape == (8,):  # one Q0 for every row (the usual case): not copied per row
        q0_rows = q0.reshape(1, 8)
    else:
        q0_rows = np.ascontiguousarray(np.broadcast_to(q0, shape + (8,)).reshape(rows, 8))
    out = np.empty((rows, 2))
    _max_unloading_rows(q_rows, np.ascontiguousarray(q0_rows), out)
    return out.reshape(shape + (2,))


@njit(cache=True, inline="always")
def _nan_maximum(a: float, b: float) -> float:
    """``np.maximum`` of two floats: NaN if either is NaN."""
    if a != a or b != b:
        return np.nan
    return a if a >= b else b


@njit(cache=True, error_model="numpy")
def _max_unloading_rows(q, q0, out) -> None:
    """:func:`max_unloading` of q (n, 8) with Q0 (n, 8) or (1, 8) into ``out`` (n, 2)."""
    for r in range(q.shape[0]):
        r0 = r if q0.shape[0] > 1 else 0
        for k in range(2):
            w = 4 * k
            d0 = _unloading(q[r, w], q0[r0, w])
            d1 = _unloading(q[r, w + 1], q0[r0, w + 1])
            d2 = _unloading(q[r, w + 2], q0[r0, w + 2])
            d3 = _unloading(q[r, w + 3], q0[r0, w + 3])
            out[r, k] = _nan_maximum(_nan_maximum(d0, d1), _nan_maximum(d2, d3))
