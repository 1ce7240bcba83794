"""The integrator's kernel: the one step loop, for the car and the corners.

:func:`integrate_kernel` runs Rodas5P steps (:mod:`lvsim.model.integrator.rodas5p`) on a model
of :mod:`lvsim.model.integrator.models`, with the error control, the dense
output, the lever-crossing search and the valve logic
(:mod:`lvsim.model.integrator.valve_logic`), under the settings of one
:class:`KernelOptions` record; :mod:`lvsim.model.integrator.solve` describes the
method and holds the compiled entry points. Status codes and counters are
those of :mod:`lvsim.model.status`.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from lvsim.model.car import drive_table, layout
from lvsim.model.integrator import linalg
from lvsim.model.integrator.models import (
    CAR,
    lever_angle_at,
    lever_angle_bounds,
    lever_angles_now,
    lever_coefficients,
    model_dead_zone,
    model_drive,
    model_jacobian,
    model_rhs,
    model_sizes,
    model_time_derivative,
)
from lvsim.model.integrator.rodas5p import (
    GAMMA,
    METHOD_ORDER,
    N_STAGES,
    STAGE_TIME,
    dense_coefficients,
    dense_output,
    solve_stage,
    stage_rhs,
    stage_state,
)
from lvsim.model.integrator.valve_logic import update_valves
from lvsim.model.jit import borrowed, keep_alive, njit
from lvsim.model.physics.leveling_valve import lever_region
from lvsim.model.status import (
    FAIL_MAXSTEPS,
    FAIL_NONFINITE,
    FAIL_STEP,
    OK,
    RHS_OK,
    STAT_JACOBIANS,
    STAT_LU,
    STAT_REJECTED,
    STAT_RHS,
    STAT_STEPS,
)

N_PROBE = 8  # sub-intervals of a step probed for a lever crossing
MAX_DYN = layout.N_DYN  # the largest model (scratch sizes)
MAX_DRIVE = layout.N_DRIVE
# After a rejected step the car's Jacobian is renewed at every step for this many
# accepted steps (then kept for up to jac_every again): rejections come in runs where
# the Jacobian changes fast (a sub tank flow reversing, a valve acting), and there an
# old one costs more steps than new ones cost rhs. Measured on the default case
# (CPU time, same run): 3 -> -5 % / -6 %, 4 -> -7 % / -10 %, 8 -> +9 % / -12 %
# (default / seed vehicle) against renewing only at the rejected step itself.
FRESH_AFTER_REJECT = 4
# The first step after a valve switch is no longer than the last switch's first accepted
# step, times the growth its error allowed: a switch excites the same fast transient
# (the frames, the rubber, the sub tank flow) each time, which the step proposed before
# it, sized for the quiet motion, overshoots. On the default case the proposal was
# 2-9 x the step accepted (0.035-0.05 s); learning it takes the rejections from 103 to
# 36 (`default`; 88 -> 33 and 11.7 % fewer rhs a Table 3 case; `seed` 956 -> 878). The
# car's only: the corners' step control stays that of the native FMU's C port.


class KernelOptions(NamedTuple):
    """The kernel's settings for one call, one record (a named tuple numba compiles as a struct).

    Built once per call by the callers of the entry points (:func:`lvsim.simulate`,
    :func:`lvsim.model.corners.advance.advance_corners`); give every field its
    type (float, int, bool, a float64 array) so that each model compiles once.

    Attributes
    ----------
    rtol : float
        Relative tolerance of the step control.
    atol : ndarray
        Absolute tolerance per dynamic state (state units).
    h_max : float
        Largest step [s].
    event_tol : float
        Resolution of the lever crossings [s].
    max_steps : int
        Limit on accepted plus rejected steps in this call.
    valves_enabled : bool
        False keeps every valve closed.
    jac_every : int
        The car's finite-difference Jacobian is kept for up to this many
        accepted steps (renewed after a rejected step or a valve switch, and
        at every step for the ``FRESH_AFTER_REJECT`` accepted steps after a
        rejected one).
    use_structure : bool
        Car: solve the stages through the bogie blocks and the Schur
        complement of the positions where the Jacobian has that structure.
    record : bool
        Car: record the solution on the solver's own steps into ``sol``: the
        start and, for every accepted step, the dense output at a quarter,
        half, three quarters and the end of it (a summary taken from these
        points does not depend on the sampling ``out_times``). The corners
        record nothing.
    """

    rtol: float
    atol: np.ndarray
    h_max: float
    event_tol: float
    max_steps: int
    valves_enabled: bool
    jac_every: int
    use_structure: bool
    record: bool


@njit(cache=True)
def _record(sol, n_sol, t, y, valve, ns):
    """Append (t, y, valve states) to the solution record; the buffer doubles when full."""
    if n_sol >= sol.shape[0]:
        grown = np.empty((2 * sol.shape[0] + 64, sol.shape[1]))
        grown[: sol.shape[0]] = sol
        sol = grown
    sol[n_sol, 0] = t
    for r in range(ns):
        sol[n_sol, 1 + r] = y[r]
    for i in range(4):
        sol[n_sol, 1 + ns + i] = valve[i]
    return sol, n_sol + 1


# ------------------------------------------------------------------ the kernel
# Long on purpose (about 290 lines): it is the one compiled step loop of both
# models, and its phases (Jacobian and stage matrix, stages, solution and error,
# lever crossings, dense output, valve update, step control) share some twenty
# loop variables (t, h, h_prop, jac_age, h_lu, structured, last_fail, the event
# and solution buffers and their counts) that each phase reads and changes.
# As inline helpers they would pass and return those as tuples; the phases
# that are self-contained arithmetic are helpers already (stage_state,
# stage_rhs, solve_stage, dense_output, update_valves, the model_* dispatch).
@njit(cache=True, inline="always")
def integrate_kernel(
    kind: int,
    y: np.ndarray,
    par: np.ndarray,
    pt: np.ndarray,
    pd: np.ndarray,
    t0: float,
    t_end: float,
    out_times: np.ndarray,
    y_out: np.ndarray,
    valve_out: np.ndarray,
    h_prop_io: np.ndarray,
    logic: np.ndarray,
    pending: np.ndarray,
    events: np.ndarray,
    stats: np.ndarray,
    sol: np.ndarray,
    options: KernelOptions,
):
    """Integrate model ``kind`` from t0 to ``t_end`` with event-exact valve logic.

    Parameters
    ----------
    kind : int
        ``CAR`` or ``CORNERS``.
    y : ndarray
        State at t0 (model layout), overwritten with the state at the end.
    par : ndarray
        Flat parameters of the model (:func:`lvsim.model.car.parameters.pack_parameters`, or
        the corners' (4, N_CPAR) table flattened).
    pt, pd : ndarray
        Inputs: breakpoints [s] and values (piecewise linear, car) or the
        advance's [t0, t1] and height curve (corners, :func:`lvsim.model.corners.rhs.path_at`).
    t0, t_end : float
        Start and end time [s].
    out_times, y_out, valve_out : ndarray
        Sorted sample times [s] and the arrays their states and valve states
        are written to (dense output); may be empty.
    h_prop_io : ndarray (1,)
        Proposed first step [s], overwritten with the proposal for the next call.
    logic, pending : ndarray
        (4, 3) int64 lever region, request and valve per corner, and (4,) time
        of each pending opening [s]; updated in place (a call continues the
        previous one's valve logic).
    events : ndarray (m, 3)
        Buffer for the valve events (t, spring, new state); grown when full.
    stats : ndarray (N_STATS,) of int64
        Counters (indices ``STAT_*`` of :mod:`lvsim.model.status`), incremented.
    sol : ndarray (m, 1 + ns + 4)
        Buffer for the recorded points (time, state, valve states) when
        ``options.record``; grown when full.
    options : KernelOptions
        Tolerances, step limits and switches of this call.

    Returns
    -------
    status, t_reached, n_out, events, n_events, sol, n_sol
        ``status`` is a code of :mod:`lvsim.model.status` (``OK`` on success).
    """
    # every array the step loop passes on is a borrowed view (lvsim.model.jit.borrowed: no
    # reference counts at the ~60 calls of a step): the arguments are held by the caller,
    # the scratch arrays by their owners (*_own), which the tuple ``owners`` keeps alive
    # to the end of the loop (3-5 % of a default case, 5-7 % of a seed case)
    y = borrowed(y)
    par = borrowed(par)
    pt = borrowed(pt)
    pd = borrowed(pd)
    stats = borrowed(stats)
    logic = borrowed(logic)
    pending = borrowed(pending)
    rtol = options.rtol
    atol = borrowed(options.atol)
    h_max = options.h_max
    event_tol = options.event_tol
    max_steps = options.max_steps
    valves_enabled = options.valves_enabled
    jac_every = options.jac_every
    use_structure = options.use_structure
    # the corners' advances record nothing (their host samples the outputs): a constant
    # there lets the compiler drop the recording from their step loop
    record = options.record if kind == CAR else False
    n, ns = model_sizes(kind)
    n_out_total = out_times.shape[0]
    n_events = 0
    y1_own = np.empty(ns)
    y1 = borrowed(y1_own)
    ytmp_own = np.empty(ns)
    ytmp = borrowed(ytmp_own)
    ycut_own = np.empty(ns)
    ycut = borrowed(ycut_own)
    f0_own = np.empty(ns)
    f0 = borrowed(f0_own)
    f1_own = np.empty(ns)
    f1 = borrowed(f1_own)
    fst_own = np.empty(ns)
    fst = borrowed(fst_own)
    rv_own = np.empty(ns)
    rv = borrowed(rv_own)
    u_own = np.zeros((N_STAGES, ns))
    u = borrowed(u_own)
    kd_own = np.zeros((3, ns))
    kd = borrowed(kd_own)
    lc_own = np.zeros((4, 7))
    lc = borrowed(lc_own)
    work_own = np.empty(layout.N_WORK)
    work = borrowed(work_own)
    ft_own = np.zeros(ns)
    ft = borrowed(ft_own)
    angles_own = np.empty(4)
    angles = borrowed(angles_own)
    jac_own = np.zeros((ns, n))
    jac = borrowed(jac_own)
    mat_own = np.empty((n, n))
    mat = borrowed(mat_own)
    piv_own = np.zeros(n, dtype=np.int64)
    piv = borrowed(piv_own)
    red_own = np.zeros(MAX_DYN, dtype=np.int64)
    red = borrowed(red_own)
    vpos_own = np.zeros(MAX_DYN, dtype=np.int64)
    vpos = borrowed(vpos_own)
    pos_own = np.zeros(linalg.N_POS, dtype=np.int64)
    pos = borrowed(pos_own)
    jrp_own = np.empty((MAX_DYN, linalg.N_POS))
    jrp = borrowed(jrp_own)
    wred_own = np.empty(2 * MAX_DYN)
    wred = borrowed(wred_own)
    tmp_own = np.empty((MAX_DYN, MAX_DYN))
    tmp = borrowed(tmp_own)
    cblk_own = np.zeros(5, dtype=np.int64)
    cblk = borrowed(cblk_own)
    qrows_own = np.zeros(ns, dtype=np.int64)
    qrows = borrowed(qrows_own)
    n_q = ns - n
    structured = False
    m_red = 0
    n_pos = 0
    m_mech = 0
    inv_mode = linalg.INVERSE_FAILED
    if kind == CAR:
        frozen_own = linalg.frozen_states(par)
        analytic_jacobian = False
        m_red, n_pos = linalg.reduced_layout(frozen_own, red, vpos, pos)
        m_mech = linalg.corner_blocks(red, m_red, cblk)
    else:
        frozen_own = np.zeros(n, dtype=np.bool_)
        analytic_jacobian = True
    frozen = borrowed(frozen_own)
    expo = 1.0 / METHOD_ORDER
    jac_age = -1
    h_lu = -1.0
    valve_own = logic[:, 2].copy()
    valve = borrowed(valve_own)

    t = t0
    drv_own = np.empty(MAX_DRIVE)
    drv = borrowed(drv_own)
    drv_slope_own = np.empty(MAX_DRIVE)
    drv_slope = borrowed(drv_slope_own)
    drv_probe_own = np.empty(MAX_DRIVE)
    drv_probe = borrowed(drv_probe_own)
    i_out = 0
    while i_out < n_out_total and out_times[i_out] <= t0:
        for j in range(ns):
            y_out[i_out, j] = y[j]
        for i in range(4):
            valve_out[i_out, i] = valve[i]
        i_out += 1
    model_drive(kind, pt, pd, t, drv)
    if valves_enabled:
        lever_angles_now(kind, y, par, drv, angles)
        _, events, n_events = update_valves(
            kind, t, angles, par, logic, pending, stats, events, n_events, kind == CAR
        )
        for i in range(4):
            valve[i] = logic[i, 2]

    n_sol = 0
    if record:
        sol, n_sol = _record(sol, n_sol, t, y, valve, ns)
    flag = model_rhs(kind, t, y, par, valve, drv, f0, work)
    stats[STAT_RHS] += 1
    if flag != RHS_OK:
        return flag, t, i_out, events, n_events, sol, n_sol
    owners = (
        y1_own,
        ytmp_own,
        ycut_own,
        f0_own,
        f1_own,
        fst_own,
        rv_own,
        u_own,
        kd_own,
        lc_own,
        work_own,
        ft_own,
        angles_own,
        jac_own,
        mat_own,
        piv_own,
        red_own,
        vpos_own,
        pos_own,
        jrp_own,
        wred_own,
        tmp_own,
        cblk_own,
        qrows_own,
        drv_own,
        drv_slope_own,
        drv_probe_own,
        valve_own,
        frozen_own,
    )
    h_prop = h_prop_io[0]
    h_min = 1e-12 * max(1.0, abs(t_end))
    last_fail = OK
    n_attempts = 0
    just_rejected = False
    since_reject = 1 << 30
    h_restart = -1.0  # first step accepted after the last valve switch, grown [s]
    after_switch = False
    while t < t_end - 1e-12 * max(1.0, abs(t_end)):
        if n_attempts >= max_steps:
            h_prop_io[0] = h_prop
            return FAIL_MAXSTEPS, t, i_out, events, n_events, sol, n_sol
        # the step ends on the next input breakpoint, pending opening or t_end
        t_target = t_end
        tb = drive_table.next_breakpoint(pt, t, 1e-12)
        if tb < t_target:
            t_target = tb
        for i in range(4):
            if t + 1e-12 < pending[i] < t_target:
                t_target = pending[i]
        h_prop = min(h_prop, h_max)
        if after_switch and 0.0 < h_restart < h_prop:
            h_prop = h_restart
        h = h_prop
        if t + h >= t_target - 1e-12:
            h = t_target - t
        if h < h_min:
            h_prop_io[0] = h_prop
            if last_fail != OK:
                return last_fail, t, i_out, events, n_events, sol, n_sol
            return FAIL_STEP, t, i_out, events, n_events, sol, n_sol
        n_attempts += 1
        hg = GAMMA * h

        # ---- Jacobian and the stage matrix
        ok = True
        age_limit = 1 if since_reject < FRESH_AFTER_REJECT else jac_every
        if analytic_jacobian or jac_age >= age_limit or jac_age < 0:
            model_drive(kind, pt, pd, t, drv)
            flag = model_jacobian(
                kind, t, y, par, valve, drv, f0, fst, ft, work, jac, atol, rtol, frozen, stats
            )
            if flag != RHS_OK:
                ok = False
                last_fail = flag
            stats[STAT_JACOBIANS] += 1
            n_q = linalg.quadrature_rows(jac, n, ns, qrows)
            jac_age = 0
            h_lu = -1.0
            structured = (
                ok and kind == CAR and use_structure and linalg.has_structure(jac, pos, n_pos)
            )
        if ok and h != h_lu:
            if structured:
                inv_mode = linalg.factor_reduced(
                    jac, hg, red, vpos, m_red, pos, n_pos, mat, piv, jrp, m_mech, cblk, tmp
                )
                ok = inv_mode != linalg.INVERSE_FAILED
            else:
                for r in range(n):
                    for c in range(n):
                        mat[r, c] = -jac[r, c]
                    mat[r, r] += 1.0 / hg
                ok = linalg.lu_factor(mat, piv, n)
            stats[STAT_LU] += 1
            h_lu = h
        if not ok:
            h_prop = 0.25 * h
            stats[STAT_REJECTED] += 1
            if jac_age > 0:  # one taken at this very point would come out the same
                jac_age = -1
            continue
        model_time_derivative(
            kind, t, h, y, par, valve, pt, pd, f0, ft, drv, drv_slope, drv_probe, work, stats
        )

        # ---- stages
        for st in range(N_STAGES):
            if st == 0:
                for r in range(ns):
                    fst[r] = f0[r]
            else:
                stage_state(y, u, st, ytmp, ns)
                ts = t + STAGE_TIME[st] * h
                model_drive(kind, pt, pd, ts, drv)
                flag = model_rhs(kind, ts, ytmp, par, valve, drv, fst, work)
                stats[STAT_RHS] += 1
                if flag != RHS_OK:
                    ok = False
                    last_fail = flag
                    break
            stage_rhs(fst, ft, u, st, h, rv, ns)
            if structured:
                linalg.solve_reduced(
                    jac,
                    hg,
                    red,
                    vpos,
                    m_red,
                    pos,
                    n_pos,
                    mat,
                    piv,
                    jrp,
                    rv,
                    u[st],
                    wred,
                    n,
                    ns,
                    qrows,
                    n_q,
                    inv_mode,
                    m_mech,
                    cblk,
                )
            else:
                solve_stage(mat, piv, jac, hg, rv, u[st], n, ns, qrows, n_q)
        if not ok:
            h_prop = 0.25 * h
            stats[STAT_REJECTED] += 1
            continue
        # ---- solution and error estimate
        # stiffly accurate: the solution is the last stage's point plus its increment
        # (SOLUTION_M is the last row of STAGE_A and 1), and the embedded one's
        # difference is that increment alone (ERROR_E = e_8); ytmp holds that point
        finite = True
        last = N_STAGES - 1
        for r in range(ns):
            acc = ytmp[r] + u[last, r]
            y1[r] = acc
            if not math.isfinite(acc):
                finite = False
        if not finite:
            last_fail = FAIL_NONFINITE
            h_prop = 0.25 * h
            stats[STAT_REJECTED] += 1
            if jac_age > 0:  # one taken at this very point would come out the same
                jac_age = -1
            continue
        err = 0.0
        for r in range(n):
            e = u[last, r] / (atol[r] + rtol * max(abs(y[r]), abs(y1[r])))
            err += e * e
        err = math.sqrt(err / n)
        if err > 1.0:
            h_prop = h * max(0.2, 0.9 * err ** (-expo))
            just_rejected = True
            since_reject = 0
            stats[STAT_REJECTED] += 1
            if jac_age > 0:  # one taken at this very point would come out the same
                jac_age = -1
            continue
        model_drive(kind, pt, pd, t + h, drv)
        flag = model_rhs(kind, t + h, y1, par, valve, drv, f1, work)
        stats[STAT_RHS] += 1
        if flag != RHS_OK:
            last_fail = flag
            h_prop = 0.25 * h
            stats[STAT_REJECTED] += 1
            continue
        last_fail = OK
        # the controller's factor from this step's error (adjusted below)
        fac = 5.0 if err < 1e-12 else min(5.0, max(0.2, 0.9 * err ** (-expo)))
        if after_switch and h == h_prop:  # not shortened by a breakpoint or an opening
            h_restart = h * max(1.0, fac)
        after_switch = False
        stats[STAT_STEPS] += 1
        jac_age += 1
        since_reject += 1
        # ---- dense output coefficients: the car's lever search, the record and the
        # samples need them; the corners' search does not (their cut takes them below)
        have_kd = (
            record
            or (valves_enabled and kind == CAR)
            or (i_out < n_out_total and out_times[i_out] <= t + h + 1e-12)
        )
        if have_kd:
            dense_coefficients(u, kd, ns)
        # ---- lever crossings inside the accepted step
        s_cut = 2.0
        if valves_enabled:
            lever_coefficients(kind, t, h, y, y1, kd, par, pt, pd, drv_probe, lc)
            for i in range(4):
                region = logic[i, 0]
                dz = model_dead_zone(kind, par, i)
                a_low, a_high = lever_angle_bounds(kind, i, lc, par)
                if lever_region(a_low, dz) == region and lever_region(a_high, dz) == region:
                    continue  # the whole step on the side it started: no crossing to find
                s_lo = 0.0
                s_hi = -1.0
                for m in range(1, N_PROBE + 1):
                    s = m / N_PROBE
                    a = lever_angle_at(kind, i, s, t, h, lc, par, pt, pd, drv_probe)
                    if lever_region(a, dz) != region:
                        s_hi = s
                        break
                    s_lo = s
                if s_hi < 0.0 or s_lo >= s_cut:
                    continue
                # bisection: s_lo keeps the old region, s_hi is past the boundary
                while (s_hi - s_lo) * h > event_tol:
                    s_mid = 0.5 * (s_lo + s_hi)
                    a = lever_angle_at(kind, i, s_mid, t, h, lc, par, pt, pd, drv_probe)
                    if lever_region(a, dz) == region:
                        s_lo = s_mid
                    else:
                        s_hi = s_mid
                if s_hi < s_cut:
                    s_cut = s_hi
        cut = s_cut < 1.0
        if cut:
            if not have_kd:
                dense_coefficients(u, kd, ns)
            for r in range(ns):
                ycut[r] = dense_output(y, y1, kd, s_cut, r)
            t_new = t + s_cut * h
        else:
            for r in range(ns):
                ycut[r] = y1[r]
            t_new = t + h
        while i_out < n_out_total and out_times[i_out] <= t_new + 1e-12:
            s = (out_times[i_out] - t) / h
            if s > 1.0:
                s = 1.0
            for r in range(ns):
                y_out[i_out, r] = dense_output(y, y1, kd, s, r)
            for i in range(4):
                valve_out[i_out, i] = valve[i]
            i_out += 1
        if record:
            s_end = s_cut if cut else 1.0
            for q in range(1, 4):
                for r in range(ns):
                    ytmp[r] = dense_output(y, y1, kd, 0.25 * q * s_end, r)
                sol, n_sol = _record(sol, n_sol, t + 0.25 * q * s_end * h, ytmp, valve, ns)
            sol, n_sol = _record(sol, n_sol, t_new, ycut, valve, ns)
        t = t_new
        for r in range(ns):
            y[r] = ycut[r]
        changed = False
        if valves_enabled:
            model_drive(kind, pt, pd, t, drv)
            lever_angles_now(kind, y, par, drv, angles)
            changed, events, n_events = update_valves(
                kind, t, angles, par, logic, pending, stats, events, n_events, kind == CAR
            )
            for i in range(4):
                valve[i] = logic[i, 2]
        if changed:
            jac_age = -1
            # the car only: the corners' step control is the native FMU's too (its C port)
            after_switch = kind == CAR
        if changed or cut:
            model_drive(kind, pt, pd, t, drv)
            flag = model_rhs(kind, t, y, par, valve, drv, f0, work)
            stats[STAT_RHS] += 1
            if flag != RHS_OK:
                h_prop_io[0] = h_prop
                return flag, t, i_out, events, n_events, sol, n_sol
        else:
            for r in range(ns):
                f0[r] = f1[r]
        if just_rejected and fac > 1.0:
            fac = 1.0  # no growth right after a rejected step (Hairer and Wanner IV.8)
        just_rejected = False
        if 1.0 <= fac < 1.2:
            fac = 1.0  # keep the step (and the factorised stage matrix)
        # a step shortened by a breakpoint or an event does not shrink the next one
        h_prop = max(h_prop, h * fac) if fac >= 1.0 else h * fac
    h_prop_io[0] = h_prop
    keep_alive(owners)  # the scratch arrays' owners, alive through the loop
    return last_fail, t, i_out, events, n_events, sol, n_sol
