"""The Rodas5P method of the integrator: its tableau, dense output and stage arithmetic.

Steinebach (2023, BIT Numer. Math. 63:27), a stiffly accurate, L-stable
Rosenbrock method of order 5 with an embedded order-4 solution and a dense
output of order 4, in the transformed form of Hairer and Wanner (1996, IV.7);
the method and the step loop are described in :mod:`lvsim.model.integrator.solve`.
"""

from __future__ import annotations

import numpy as np

from lvsim.model.integrator import linalg
from lvsim.model.jit import njit

# ------------------------------------------------------------------ Rodas5P tableau
# Steinebach, G. (2023). Construction of Rosenbrock-Wanner method Rodas5P and
# numerical benchmarks within the Julia Differential Equations package. BIT
# Numerical Mathematics 63, 27. Coefficients as published there (transformed
# form: a_ij, c_ij, c_i, d_i = gamma_i, and the dense-output matrix H).
N_STAGES = 8
METHOD_ORDER = 5  # of the solution; the embedded one has order 4
GAMMA = 0.21193756319429014
STAGE_A = np.zeros((N_STAGES, N_STAGES))
STAGE_A[1, :1] = [3.0]
STAGE_A[2, :2] = [2.849394379747939, 0.45842242204463923]
STAGE_A[3, :3] = [-6.954028509809101, 2.489845061869568, -10.358996098473584]
STAGE_A[4, :4] = [2.8029986275628964, 0.5072464736228206, -0.3988312541770524, -0.04721187230404641]
STAGE_A[5, :5] = [
    -7.502846399306121,
    2.561846144803919,
    -11.627539656261098,
    -0.18268767659942256,
    0.030198172008377946,
]
STAGE_A[6, :6] = STAGE_A[5, :6]
STAGE_A[6, 5] = 1.0
STAGE_A[7, :7] = STAGE_A[6, :7]
STAGE_A[7, 6] = 1.0
STAGE_C = np.zeros((N_STAGES, N_STAGES))
STAGE_C[1, :1] = [-14.155112264123755]
STAGE_C[2, :2] = [-17.97296035885952, -2.859693295451294]
STAGE_C[3, :3] = [147.12150275711716, -1.41221402718213, 71.68940251302358]
STAGE_C[4, :4] = [165.43517024871676, -0.4592823456491126, 42.90938336958603, -5.961986721573306]
STAGE_C[5, :5] = [
    24.854864614690072,
    -3.0009227002832186,
    47.4931110020768,
    5.5814197821558125,
    -0.6610691825249471,
]
STAGE_C[6, :6] = [
    30.91273214028599,
    -3.1208243349937974,
    77.79954646070892,
    34.28646028294783,
    -19.097331116725623,
    -28.087943162872662,
]
STAGE_C[7, :7] = [
    37.80277123390563,
    -3.2571969029072276,
    112.26918849496327,
    66.9347231244047,
    -40.06618937091002,
    -54.66780262877968,
    -9.48861652309627,
]
STAGE_TIME = np.array(
    [
        0.0,
        0.6358126895828704,
        0.4095798393397535,
        0.9769306725060716,
        0.4288403609558664,
        1.0,
        1.0,
        1.0,
    ]
)
STAGE_GSUM = np.array(
    [
        0.21193756319429014,
        -0.42387512638858027,
        -0.3384627126235924,
        1.8046452872882734,
        2.325825639765069,
        0.0,
        0.0,
        0.0,
    ]
)
SOLUTION_M = np.zeros(N_STAGES)
SOLUTION_M[:7] = STAGE_A[7, :7]
SOLUTION_M[7] = 1.0
ERROR_E = np.zeros(N_STAGES)
ERROR_E[7] = 1.0
DENSE_H = np.array(
    [
        [
            25.948786856663858,
            -2.5579724845846235,
            10.433815404888879,
            -2.3679251022685204,
            0.524948541321073,
            1.1241088310450404,
            0.4272876194431874,
            -0.17202221070155493,
        ],
        [
            -9.91568850695171,
            -0.9689944594115154,
            3.0438037242978453,
            -24.495224566215796,
            20.176138334709044,
            15.98066361424651,
            -6.789040303419874,
            -6.710236069923372,
        ],
        [
            11.419903575922262,
            2.8879645146136994,
            72.92137995996029,
            80.12511834622643,
            -52.072871366152654,
            -59.78993625266729,
            -0.15582684282751913,
            4.883087185713722,
        ],
    ]
)


@njit(cache=True)
def dense_coefficients(u, kd, ns):
    """Dense output coefficients K_q = sum_j H_qj u_j (q = 1..3) of an accepted step into ``kd``."""
    for q in range(3):
        for r in range(ns):
            acc = 0.0
            for j in range(N_STAGES):
                acc += DENSE_H[q, j] * u[j, r]
            kd[q, r] = acc


@njit(cache=True)
def dense_output(y0, y1, kd, theta, r):
    """Rodas5P dense output of component r at fraction theta of the step."""
    t1 = 1.0 - theta
    return t1 * y0[r] + theta * (y1[r] + t1 * (kd[0, r] + theta * (kd[1, r] + theta * kd[2, r])))


@njit(cache=True, fastmath=linalg.LINALG_MATH)
def stage_state(y, u, st, out, ns):
    """Stage point y + sum_j a_ij u_j (j < st) into ``out``."""
    for r in range(ns):
        out[r] = y[r]
    for j in range(st):
        a = STAGE_A[st, j]
        for r in range(ns):
            out[r] += a * u[j, r]


@njit(cache=True, fastmath=linalg.LINALG_MATH)
def stage_rhs(fst, ft, u, st, h, out, ns):
    """Stage right side f(Y_i) + d_i h f_t + sum_j (c_ij/h) u_j into ``out``."""
    gs = STAGE_GSUM[st] * h
    for r in range(ns):
        out[r] = fst[r] + gs * ft[r]
    for j in range(st):
        c = STAGE_C[st, j] / h
        for r in range(ns):
            out[r] += c * u[j, r]


@njit(cache=True, fastmath=linalg.LINALG_MATH)
def solve_stage(mat, piv, jac, hg, rhs_v, u, n, ns, qrows, n_q):
    """u = (I/hg - J)^-1 rhs for the n dynamic rows (LU), the quadratures by substitution.

    ``qrows[:n_q]`` lists the quadrature rows of J that are not zero
    (:func:`linalg.quadrature_rows`); the others take u = hg rhs.
    """
    for r in range(ns):
        u[r] = rhs_v[r]
    linalg.lu_solve(mat, piv, u, n)
    linalg.quadrature_increments(jac, hg, rhs_v, u, n, ns, qrows, n_q)
