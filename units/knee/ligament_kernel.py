"""The per-fibre loop of the knee's ligament set (``mechanisms.ligaments``) compiled with
numba: each fibre a straight Blankevoort1991 spring-damper between two body points
(``ligaments``: the law; this file: the same arithmetic, one fibre at a time), its force
summed into per-body wrenches.

Why compiled: with ~50 fibres the whole-array version spent ~0.5 ms per knee evaluation in
some 60 numpy calls on (n, 3) arrays, a third of an explicit sub-step. The loop has no
temporaries. tests/test_ligament_kernel.py compares it with the whole-array law.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from .ligaments import DAMPING_STEP_STRAIN

#: slots of ``totals``: elastic energy, then per body (femur, tibia, patella) the stiffness
ENERGY, STIFFNESS = 0, 1
N_TOTALS = 4


@njit(cache=True)
def fiber_loads(R: np.ndarray, o: np.ndarray, w: np.ndarray, v: np.ndarray,
                origin: np.ndarray, insertion: np.ndarray, origin_body: np.ndarray,
                insertion_body: np.ndarray, k: np.ndarray, inv_l0: np.ndarray,
                eps_t: np.ndarray, k_over_2et: np.ndarray, k_half_et: np.ndarray,
                kl0: np.ndarray, c: np.ndarray,
                ro: np.ndarray, ri: np.ndarray, u: np.ndarray, length: np.ndarray,
                force: np.ndarray, k_fiber: np.ndarray, wrench: np.ndarray,
                totals: np.ndarray) -> None:
    """Bodies b = 0 (femur), 1 (tibia), 2 (patella): R[b] body -> ground, o[b] origin, w[b]
    and v[b] angular and origin velocity (ground). Per fibre: attachments in their bodies'
    frames and the constants of ``ligaments.FiberSet``. Writes per fibre the attachment
    arms ro, ri (ground, from each body's origin), the unit vector u origin -> insertion,
    length, tension and dF/dl; per body ``wrench[b]`` = (force, moment about its origin)
    and the totals (slots above)."""
    wrench[:, :] = 0.0
    totals[:] = 0.0
    for i in range(origin.shape[0]):
        a, b = origin_body[i], insertion_body[i]
        d = np.empty(3)
        rate = 0.0
        for x in range(3):
            ro[i, x] = (R[a, x, 0] * origin[i, 0] + R[a, x, 1] * origin[i, 1]
                        + R[a, x, 2] * origin[i, 2])
            ri[i, x] = (R[b, x, 0] * insertion[i, 0] + R[b, x, 1] * insertion[i, 1]
                        + R[b, x, 2] * insertion[i, 2])
            d[x] = ri[i, x] + o[b, x] - ro[i, x] - o[a, x]
        L = math.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
        length[i] = L
        for x in range(3):
            u[i, x] = d[x] / L
        # lengthening speed: insertion point's velocity minus the origin point's, along u
        for x in range(3):
            y, z = (x + 1) % 3, (x + 2) % 3
            vi = v[b, x] + w[b, y] * ri[i, z] - w[b, z] * ri[i, y]
            vo = v[a, x] + w[a, y] * ro[i, z] - w[a, z] * ro[i, y]
            rate += u[i, x] * (vi - vo)
        e = L * inv_l0[i] - 1.0
        e_rate = rate * inv_l0[i]
        if e <= 0.0:
            f, W, kf = 0.0, 0.0, 0.0
        elif e < eps_t[i]:
            f = k_over_2et[i] * e * e
            W = kl0[i] * e * e * e / (6.0 * eps_t[i])
            kf = k[i] * inv_l0[i] * e / eps_t[i]
        else:
            f = k[i] * e - k_half_et[i]
            W = kl0[i] * (eps_t[i] * eps_t[i] / 6.0 + 0.5 * e * (e - eps_t[i]))
            kf = k[i] * inv_l0[i]
        if e > 0.0 and e_rate > 0.0:           # damping while taut and lengthening
            s = min(1.0, e / DAMPING_STEP_STRAIN)
            f += c[i] * e_rate * s * s * s * (10.0 + s * (6.0 * s - 15.0))
        f = max(f, 0.0)
        force[i] = f
        k_fiber[i] = kf
        totals[ENERGY] += W
        totals[STIFFNESS + a] += kf
        totals[STIFFNESS + b] += kf
        # F u on the origin body, −F u on the insertion body, moments about their origins
        for x in range(3):
            y, z = (x + 1) % 3, (x + 2) % 3
            fx = f * u[i, x]
            wrench[a, 0, x] += fx
            wrench[b, 0, x] -= fx
            wrench[a, 1, x] += f * (ro[i, y] * u[i, z] - ro[i, z] * u[i, y])
            wrench[b, 1, x] -= f * (ri[i, y] * u[i, z] - ri[i, z] * u[i, y])
