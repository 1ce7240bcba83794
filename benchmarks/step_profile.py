"""Where the time of an integrator step goes: ``python benchmarks/step_profile.py [--reps N]``.

For the default case (rods 4.9, 0, 0, 4.9 mm, 200 s) of each built-in vehicle:
the CPU time of a whole run (``lvsim.simulate``, median of ``--reps`` runs after
a warm-up), the solver's counters of that run, and the cost of each part of a
step measured alone in a compiled loop at the run's final state (the right-hand
side, the inverse of the reduced stage matrix, one stage solve). The run's time
is split into rhs evaluations x rhs cost, inverses x inverse cost, stage solves
x solve cost, and the rest of the step loop (stage sums, error norm, dense
output, lever probes, valve logic, the record) with the run's work outside the
integrator. Writes ``step_profile.json`` next to this script (or ``--out``).
CPU time of the thread (``time.thread_time``): less sensitive than the wall
time to the other jobs of a shared machine, not insensitive (caches, clock).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time
from pathlib import Path

import numpy as np
from numba import njit

import lvsim
from lvsim.model.car import drive_table, layout
from lvsim.model.car import parameters as car_parameters
from lvsim.model.car import rhs as car
from lvsim.model.integrator import linalg

HERE = Path(__file__).resolve().parent


@njit
def _loop_rhs(k, y, par, valve, drive, f, work):
    for _ in range(k):
        car.rhs(0.0, y, par, valve, drive, f, work)


@njit
def _loop_jacobian(k, y, par, valve, drive, f0, fst, work, jac, atol, rtol, frozen):
    n_rhs = 0
    for _ in range(k):
        _, n_rhs = car.jacobian(0.0, y, par, valve, drive, f0, fst, work, jac, atol, rtol, frozen)
    return n_rhs


@njit
def _loop_factor(k, jac, hg, red, vpos, m, pos, n_p, mat, piv, jrp, m_a, cblk, tmp):
    mode = 0
    for i in range(k):
        mode = linalg.factor_reduced(
            jac, hg * (1.0 + 1e-12 * i), red, vpos, m, pos, n_p, mat, piv, jrp, m_a, cblk, tmp
        )
    return mode


@njit
def _loop_solve(
    k, jac, hg, red, vpos, m, pos, n_p, mat, piv, jrp, rv, u, w, n, ns, qrows, n_q, mode, m_a, cblk
):
    for _ in range(k):
        linalg.solve_reduced(
            jac, hg, red, vpos, m, pos, n_p, mat, piv, jrp, rv, u, w, n, ns, qrows, n_q, mode, m_a,
            cblk,
        )  # fmt: skip


def _per_call(fn, k, *args) -> float:
    """CPU seconds per call of ``fn`` (a compiled loop of k calls), best of three."""
    fn(2, *args)
    best = np.inf
    for _ in range(3):
        t0 = time.thread_time()
        fn(k, *args)
        best = min(best, (time.thread_time() - t0) / k)
    return best


def profile(name: str, reps: int) -> dict:
    vehicle = lvsim.Vehicle.builtin(name)
    scenario = lvsim.LateralLoadTest()
    rods = (4.9, 0.0, 0.0, 4.9)
    result = lvsim.simulate(vehicle, scenario, rods)
    cpu = []
    for _ in range(reps):
        c0 = time.thread_time()
        result = lvsim.simulate(vehicle, scenario, rods)
        cpu.append(time.thread_time() - c0)
    total = statistics.median(cpu)
    st = result.stats
    attempts = st["steps"] + st["rejected_steps"]

    # the parts alone, at the run's final state
    par = car_parameters.pack_parameters(vehicle, np.asarray(rods) * 1e-3)
    y = np.ascontiguousarray(result.states[-1]).copy()
    valve = np.zeros(4, dtype=np.int64)
    pt, pd = scenario.drive_table(vehicle)
    drive = np.empty(layout.N_DRIVE)
    drive_table.drive_at(pt, pd, float(result.time[-1]), drive)
    work = np.empty(layout.N_WORK)
    f0 = np.empty(layout.N_STATE)
    car.rhs(0.0, y, par, valve, drive, f0, work)
    frozen = linalg.frozen_states(par)
    atol = 3e-6 * car_parameters.tolerance_scales(vehicle)
    n, ns = layout.N_DYN, layout.N_STATE
    jac = np.zeros((ns, n))
    car.jacobian(0.0, y, par, valve, drive, f0, np.empty(ns), work, jac, atol, 3e-6, frozen)
    red = np.zeros(n, dtype=np.int64)
    vpos = np.zeros(n, dtype=np.int64)
    pos = np.zeros(linalg.N_POS, dtype=np.int64)
    m, n_p = linalg.reduced_layout(frozen, red, vpos, pos)
    cblk = np.zeros(5, dtype=np.int64)
    m_a = linalg.corner_blocks(red, m, cblk)
    mat = np.empty((n, n))
    tmp = np.empty((n, n))
    piv = np.zeros(n, dtype=np.int64)
    jrp = np.empty((n, linalg.N_POS))
    qrows = np.zeros(ns, dtype=np.int64)
    n_q = linalg.quadrature_rows(jac, n, ns, qrows)
    hg = 0.2 * 0.21
    k = 20000
    t_rhs = _per_call(_loop_rhs, k, y, par, valve, drive, np.empty(ns), work)
    t_inv = _per_call(
        _loop_factor, k, jac, hg, red, vpos, m, pos, n_p, mat, piv, jrp, m_a, cblk, tmp
    )
    mode = linalg.factor_reduced(jac, hg, red, vpos, m, pos, n_p, mat, piv, jrp, m_a, cblk, tmp)
    rv = np.random.default_rng(0).normal(size=ns)
    t_solve = _per_call(
        _loop_solve, k, jac, hg, red, vpos, m, pos, n_p, mat, piv, jrp, rv, np.empty(ns),
        np.empty(2 * n), n, ns, qrows, n_q, mode, m_a, cblk,
    )  # fmt: skip
    t_jac = _per_call(
        _loop_jacobian, k, y, par, valve, drive, f0, np.empty(ns), work, jac, atol, 3e-6, frozen
    )
    jac_rhs = car.jacobian(
        0.0, y, par, valve, drive, f0, np.empty(ns), work, jac, atol, 3e-6, frozen
    )[1]
    # the Jacobians' own rhs calls are in their cost, not in the rhs share
    rhs_ms = (st["rhs_evaluations"] - st["jacobians"] * jac_rhs) * t_rhs * 1e3
    jac_ms = st["jacobians"] * t_jac * 1e3
    inv_ms = st["lu_factorisations"] * t_inv * 1e3
    solve_ms = attempts * 8 * t_solve * 1e3
    rest_ms = total * 1e3 - rhs_ms - jac_ms - inv_ms - solve_ms
    per = 1e3 / attempts  # ms per run -> us per attempt
    return {
        "vehicle": name,
        "cpu_median_ms": total * 1e3,
        "runs": reps,
        "stats": dict(st),
        "attempts": attempts,
        "us_per_attempt": total * 1e6 / attempts,
        "rhs_us": t_rhs * 1e6,
        "jacobian_us": t_jac * 1e6,
        "jacobian_rhs": int(jac_rhs),
        "inverse_us": t_inv * 1e6,
        "stage_solve_us": t_solve * 1e6,
        "reduced_size": int(m),
        "mechanical_block": int(m_a),
        "split_ms": {
            "rhs": rhs_ms,
            "jacobians": jac_ms,
            "inverse": inv_ms,
            "stage_solves": solve_ms,
            "rest": rest_ms,
        },
        "split_us_per_attempt": {
            "rhs": rhs_ms * per,
            "jacobians": jac_ms * per,
            "inverse": inv_ms * per,
            "stage_solves": solve_ms * per,
            "rest": rest_ms * per,
        },
    }


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--reps", type=int, default=15)
    parser.add_argument("--out", type=Path, default=HERE)
    args = parser.parse_args(argv)
    load = list(os.getloadavg())
    out = {name: profile(name, args.reps) for name in ("default", "seed")}
    out["load_average_before_after"] = [load, list(os.getloadavg())]
    out["date"] = time.strftime("%Y-%m-%d %H:%M:%S")
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "step_profile.json").write_text(json.dumps(out, indent=2) + "\n")
    for name in ("default", "seed"):
        p = out[name]
        s = p["split_us_per_attempt"]
        print(
            f"{name}: {p['cpu_median_ms']:.1f} ms CPU, {p['attempts']} attempts of "
            f"{p['us_per_attempt']:.1f} us: rhs {s['rhs']:.1f}, Jacobians {s['jacobians']:.1f}, "
            f"inverse {s['inverse']:.1f}, "
            f"stage solves {s['stage_solves']:.1f}, rest {s['rest']:.1f} us "
            f"(rhs {p['rhs_us']:.2f} us, Jacobian {p['jacobian_us']:.2f} us, "
            f"inverse {p['inverse_us']:.2f} us, "
            f"solve {p['stage_solve_us']:.3f} us each)"
        )
    print(f"load average {load} -> {out['load_average_before_after'][1]}")


if __name__ == "__main__":
    main()
