"""The per-face loop of the elastic-foundation contact (``contact.ContactModel.evaluate``)
compiled with numba: one pass over the casting faces that looks each centroid up in the
target's distance field and, for the faces in contact, applies the pressure law, damping
and friction and sums the loads.

Why compiled: the same arithmetic as whole-array numpy took ~0.8 ms per pair and step, two
thirds of a knee evaluation, nearly all of it in the ~40 array temporaries and their calls
for a few thousand faces of which a few hundred touch. One fused loop does no allocation
per face. The physics is documented in ``contact``; what is here follows it line by line
(tests/test_contact_kernel.py holds the whole-array version and compares).

``cache=True``: the machine code is written beside this file (``__pycache__``) and reused
by the next process; a packaged FMU is unpacked once per content into the user's cache
(orchestrator.fmu), so it compiles once, not once per run.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

#: the interpolated gradient's norm over which a face's pressure ramps from none to full
#: (``contact``, Geometry): the stored normals are unit vectors, so |∇φ| ≈ 1 wherever the
#: field is a distance (≥ 0.999 behind a facetted surface of 1 mm edges and 20 mm radius);
#: it falls to 0 only in the cell at an open sheet's rim, where the nodes' normals flip,
#: and in the far field beyond the band
RIM_RAMP = (0.25, 0.75)
#: the facing −n_cast·n_target over which a face's pressure ramps from none to full when
#: back faces are culled: a face seen edge-on (within 6° of it) carries part of its load
FACING_RAMP = 0.1
#: slots of the ``totals`` array the kernel fills
(FORCE, MOMENT, NORMAL, COP, COP_CASTING) = (0, 3, 6, 9, 12)
AREA, LOAD, MAX_PRESSURE, MAX_DEPTH, ENERGY, STIFFNESS, DAMPING = range(15, 22)
N_TOTALS = 22


@njit(cache=True)
def _pressure(law: int, d: float, K: float, h: float, d_cap: float, P_cap: float,
              k_cap: float, W_cap: float) -> tuple[float, float, float]:
    """P, dP/dd, W at depth d (contact.ContactModel.pressure_law, one face)."""
    if law == 0:
        k = K / h
        return k * d, k, 0.5 * k * d * d
    if d > d_cap:
        e = d - d_cap
        return P_cap + k_cap * e, k_cap, W_cap + P_cap * e + 0.5 * k_cap * e * e
    r = math.log1p(-d / h)
    return -K * r, K / (h - d), K * ((h - d) * r + d)


@njit(cache=True)
def smoothstep(x: float) -> float:
    """0 for x ≤ 0, 1 for x ≥ 1, 3x² − 2x³ between: a ramp with a continuous slope, so a
    solver's Newton steps see no kink."""
    if x <= 0.0:
        return 0.0
    if x >= 1.0:
        return 1.0
    return x * x * (3.0 - 2.0 * x)


@njit(cache=True)
def contact_loads(centroids: np.ndarray, normals: np.ndarray, areas: np.ndarray,
                  R_c: np.ndarray, p_c: np.ndarray, R_t: np.ndarray, p_t: np.ndarray,
                  velocity: np.ndarray, moving: bool,
                  field: np.ndarray, origin: np.ndarray, inv_spacing: float,
                  stride: np.ndarray, upper: np.ndarray, cull: bool,
                  law: int, K: float, h: float, d_cap: float, P_cap: float, k_cap: float,
                  W_cap: float, c: float, mu: float, v_ref: float,
                  faces: np.ndarray, pressure: np.ndarray, depth: np.ndarray,
                  totals: np.ndarray, stiffness: np.ndarray, want_stiffness: bool) -> int:
    """Loads of the casting faces on the target. ``velocity``: rows v_c, w_c, v_t, w_t
    (ground), used when ``moving``. ``field``: the target's (n_nodes, 4) float32 nodes
    (distance, gradient). Writes the k faces in contact (ascending) to ``faces[:k]``, their
    pressure and depth, and the sums to ``totals`` (slots above); returns k.

    With ``want_stiffness``, ``stiffness`` (6, 6) receives the normal material stiffness of
    the casting body against a fixed target, Σ (dP/dd)·A·g gᵀ with g = [n; r × n] (r: the
    face centroid from the casting origin, ground): −∂(force, moment about the origin)/∂
    (translation, rotation) for faces that keep their normal and area, the stiff part of
    the contact's Jacobian that a quasi-static solver needs (the geometric part, of order
    load × lever arm against stiffness × lever arm², it leaves to its secant updates)."""
    # the casting frame in the target's: R_rel = R_tᵀ R_c, p_rel = R_tᵀ (p_c − p_t)
    R_rel = np.empty((3, 3))
    p_rel = np.empty(3)
    for a in range(3):
        p_rel[a] = (R_t[0, a] * (p_c[0] - p_t[0]) + R_t[1, a] * (p_c[1] - p_t[1])
                    + R_t[2, a] * (p_c[2] - p_t[2]))
        for b in range(3):
            R_rel[a, b] = R_t[0, a] * R_c[0, b] + R_t[1, a] * R_c[1, b] + R_t[2, a] * R_c[2, b]
    totals[:] = 0.0
    if want_stiffness:
        stiffness[:, :] = 0.0
    g = np.empty(6)
    corner = np.empty(8, np.int64)
    weight = np.empty(8)
    k = 0
    for i in range(centroids.shape[0]):
        cx, cy, cz = centroids[i, 0], centroids[i, 1], centroids[i, 2]
        # the centroid in the target frame, then its cell and trilinear weights
        inside = True
        cell = 0
        frac = np.empty(3)
        for a in range(3):
            x = R_rel[a, 0] * cx + R_rel[a, 1] * cy + R_rel[a, 2] * cz + p_rel[a]
            u = (x - origin[a]) * inv_spacing
            fl = math.floor(u)
            if not (fl >= 0.0 and fl <= upper[a]):       # False for NaN too
                inside = False
                break
            cell += int(fl) * stride[a]
            frac[a] = u - fl
        if not inside:
            continue
        fx, fy, fz = frac[0], frac[1], frac[2]
        gx, gy, gz = 1.0 - fx, 1.0 - fy, 1.0 - fz
        a_, b_, c_, d_ = gx * gy, gx * fy, fx * gy, fx * fy
        weight[0], weight[1], weight[2], weight[3] = a_ * gz, a_ * fz, b_ * gz, b_ * fz
        weight[4], weight[5], weight[6], weight[7] = c_ * gz, c_ * fz, d_ * gz, d_ * fz
        sx, sy = stride[0], stride[1]
        corner[0], corner[1], corner[2], corner[3] = cell, cell + 1, cell + sy, cell + sy + 1
        corner[4], corner[5] = cell + sx, cell + sx + 1
        corner[6], corner[7] = cell + sx + sy, cell + sx + sy + 1
        phi = 0.0
        for j in range(8):
            phi += weight[j] * np.float64(field[corner[j], 0])
        if not phi < 0.0:
            continue
        g0 = g1 = g2 = 0.0
        for j in range(8):
            w = weight[j]
            g0 += w * np.float64(field[corner[j], 1])
            g1 += w * np.float64(field[corner[j], 2])
            g2 += w * np.float64(field[corner[j], 3])
        nx, ny, nz = normals[i, 0], normals[i, 1], normals[i, 2]
        m0 = R_rel[0, 0] * nx + R_rel[0, 1] * ny + R_rel[0, 2] * nz
        m1 = R_rel[1, 0] * nx + R_rel[1, 1] * ny + R_rel[1, 2] * nz
        m2 = R_rel[2, 0] * nx + R_rel[2, 1] * ny + R_rel[2, 2] * nz
        d = -phi
        norm = math.sqrt(g0 * g0 + g1 * g1 + g2 * g2)
        share = smoothstep((norm - RIM_RAMP[0]) / (RIM_RAMP[1] - RIM_RAMP[0]))
        if share == 0.0:
            # no direction: an open sheet's rim or the far field, whose depth still tells
            # a body passing through
            totals[MAX_DEPTH] = max(totals[MAX_DEPTH], d)
            continue
        t0, t1, t2 = g0 / norm, g1 / norm, g2 / norm
        if cull:
            share *= smoothstep(-(m0 * t0 + m1 * t1 + m2 * t2) / FACING_RAMP)
            if share == 0.0:
                continue

        P_el, dP, W = _pressure(law, d, K, h, d_cap, P_cap, k_cap, W_cap)
        P_el, dP, W = share * P_el, share * dP, share * W
        A = areas[i]
        n0 = R_t[0, 0] * t0 + R_t[0, 1] * t1 + R_t[0, 2] * t2
        n1 = R_t[1, 0] * t0 + R_t[1, 1] * t1 + R_t[1, 2] * t2
        n2 = R_t[2, 0] * t0 + R_t[2, 1] * t1 + R_t[2, 2] * t2
        x0 = R_c[0, 0] * cx + R_c[0, 1] * cy + R_c[0, 2] * cz + p_c[0]
        x1 = R_c[1, 0] * cx + R_c[1, 1] * cy + R_c[1, 2] * cz + p_c[1]
        x2 = R_c[2, 0] * cx + R_c[2, 1] * cy + R_c[2, 2] * cz + p_c[2]

        P, slope = P_el, dP
        f0 = f1 = f2 = 0.0                              # friction
        if moving:
            # velocity of the casting material point relative to the target's
            r0, r1, r2 = x0 - p_c[0], x1 - p_c[1], x2 - p_c[2]
            s0, s1, s2 = x0 - p_t[0], x1 - p_t[1], x2 - p_t[2]
            vc, wc, vt, wt = velocity[0], velocity[1], velocity[2], velocity[3]
            v0 = vc[0] + wc[1] * r2 - wc[2] * r1 - vt[0] - (wt[1] * s2 - wt[2] * s1)
            v1 = vc[1] + wc[2] * r0 - wc[0] * r2 - vt[1] - (wt[2] * s0 - wt[0] * s2)
            v2 = vc[2] + wc[0] * r1 - wc[1] * r0 - vt[2] - (wt[0] * s1 - wt[1] * s0)
            vn = v0 * n0 + v1 * n1 + v2 * n2
            if c != 0.0:
                # d(depth)/dt = −v_rel·n: approaching the target deepens the overlap
                factor = max(0.0, 1.0 - c * vn)
                P, slope = P_el * factor, dP * factor
            if mu != 0.0:
                u0, u1, u2 = v0 - vn * n0, v1 - vn * n1, v2 - vn * n2
                speed = math.sqrt(u0 * u0 + u1 * u1 + u2 * u2)
                scale = mu * P * A * math.tanh(speed / v_ref) / max(speed, 1e-300)
                f0, f1, f2 = -scale * u0, -scale * u1, -scale * u2
        load = P * A
        e0, e1, e2 = load * n0, load * n1, load * n2    # normal force of the face
        a0, a1, a2 = e0 + f0, e1 + f1, e2 + f2
        totals[FORCE] += a0
        totals[FORCE + 1] += a1
        totals[FORCE + 2] += a2
        totals[MOMENT] += x1 * a2 - x2 * a1             # about the ground origin
        totals[MOMENT + 1] += x2 * a0 - x0 * a2
        totals[MOMENT + 2] += x0 * a1 - x1 * a0
        totals[NORMAL] += e0
        totals[NORMAL + 1] += e1
        totals[NORMAL + 2] += e2
        totals[COP] += load * x0
        totals[COP + 1] += load * x1
        totals[COP + 2] += load * x2
        totals[COP_CASTING] += load * cx
        totals[COP_CASTING + 1] += load * cy
        totals[COP_CASTING + 2] += load * cz
        totals[AREA] += A
        totals[LOAD] += load
        totals[MAX_PRESSURE] = max(totals[MAX_PRESSURE], P)
        totals[MAX_DEPTH] = max(totals[MAX_DEPTH], d)
        totals[ENERGY] += W * A
        totals[STIFFNESS] += slope * A
        # the viscous slopes an explicit integrator must resolve, moving now or not
        totals[DAMPING] += (c * P_el + mu * P / v_ref) * A
        if want_stiffness:
            r0, r1, r2 = x0 - p_c[0], x1 - p_c[1], x2 - p_c[2]
            g[0], g[1], g[2] = n0, n1, n2
            g[3], g[4], g[5] = r1 * n2 - r2 * n1, r2 * n0 - r0 * n2, r0 * n1 - r1 * n0
            kA = slope * A
            for a in range(6):
                ka = kA * g[a]
                for b in range(6):
                    stiffness[a, b] += ka * g[b]
        faces[k] = i
        pressure[k] = P
        depth[k] = d
        k += 1
    return k
