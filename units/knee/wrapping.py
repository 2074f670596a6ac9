"""Cylinder wrapping of a muscle path's straight segment, after OpenSim's WrapCylinder,
vectorised over (segment, cylinder) pairs.

For a base segment P→S and a cylinder with centre c, unit axis a, radius r, side σ = ±1:

1. Project P − c and S − c on the plane perpendicular to a: p, s (2-D), axial heights z_p,
   z_s.
2. σ fixes the sense in which the path goes around the axis: σ = +1 means the wrapped path
   turns right-handedly about +a when followed from P to S (σ = −1 the opposite). With
   h = σ a·(p × s)/|s − p| the signed distance of the axis from the straight line, positive
   when the line already passes on the σ side, the segment wraps iff
   both ends are outside the cylinder (|p|, |s| > r), 0 ≤ h < r (the line cuts the cylinder
   on the σ side) and the closest point of the line to the axis lies between P and S.
   Otherwise it stays straight: the line is clear of the cylinder (h ≥ r), passes on the
   other side of the axis (h < 0: the cylinder acts on the σ side only), misses it beyond an
   end, or an end is inside the cylinder (OpenSim also gives up there).
3. Planar tangent points: T1 = p̂ r rotated by σ·acos(r/|p|), T2 = ŝ r rotated by
   −σ·acos(r/|s|); wrap angle Δθ = φ − acos(r/|p|) − acos(r/|s|) with φ ∈ [0, π] the σ-sense
   angle from p to s; planar length L2d = √(|p|² − r²) + rΔθ + √(|s|² − r²).
4. Helical rise: the tangent plane at T1, the cylinder surface and the tangent plane at T2
   develop isometrically into one plane in which the shortest path is a straight line, so
   the axial height grows linearly with the developed planar length and
   L = √(L2d² + (z_s − z_p)²); T1 and T2 take the heights z_p + Δz·l1/L2d and
   z_p + Δz·(l1 + rΔθ)/L2d, and the arc between them is a helix.

At the onset of wrapping (h → r) Δθ → 0, T1 = T2 = the touching point and L → |P − S|, so
the length (and its gradient) is continuous when wrapping starts. The switch at h = 0 (the
line crossing the axis) is discontinuous by construction of a one-sided wrap; place
cylinders so that paths do not swing across the axis. Each cylinder may wrap any base
segment of its own muscle; where several cylinders of a muscle would wrap the same base
segment, the first listed in ``MusclePath.wrap`` is used (sequential multi-cylinder wrapping
of one segment is not implemented).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class WrapGeometry:
    """Wrap results per (segment, cylinder) pair; only the ``engaged`` entries are used."""
    engaged: np.ndarray     # (K,) bool
    T1: np.ndarray          # (K, 3) tangent points, ground
    T2: np.ndarray
    arc: np.ndarray         # (K,) helix length between T1 and T2
    t1: np.ndarray          # (K,) complex planar T1 in the σ-mirrored cylinder frame
    dtheta: np.ndarray      # (K,) wrap angle, rad
    z1: np.ndarray          # (K,) axial heights of T1, T2 above the centre
    z2: np.ndarray


_TURN = np.array([1.0, -1.0])
TINY = 1e-300


def wrap_local(L: np.ndarray, c: np.ndarray, B: np.ndarray, r: np.ndarray,
                always: bool = False) -> tuple[np.ndarray, WrapGeometry | None]:
    """The wrap on local coordinates ``L`` (K, 2, 3) of P and S in cylinder frames with
    rows ``B`` (K, 3, 3) = e1, σ·e2, axis (ground) and origins ``c`` (K, 3). Mirroring e2
    by the side σ makes every wrap right-handed, so one set of formulas serves both sides.
    Returns the engaged mask and, if any pair engages (or ``always``), the geometry of all
    pairs (meaningful where engaged)."""
    w = L[..., 0] + 1j * L[..., 1]              # the plane ⟂ axis as complex numbers
    aw = np.abs(w)
    q = w[:, 0].conjugate() * w[:, 1]           # |p||s| e^{i(φs − φp)}: dot + i·cross
    cr, dot = q.imag, q.real
    aw2 = aw * aw
    dd = aw2[:, 0] + aw2[:, 1] - 2.0 * dot      # |s − p|²
    near = np.minimum(aw[:, 0], aw[:, 1])
    # outside at both ends; 0 ≤ h < r with h = cross/|s − p|; closest point between P
    # and S (p·(p − s) > 0 and s·(s − p) > 0, given both ends outside)
    engaged = (near > r) & (dot < near * near) & (cr >= 0.0) & (cr * cr < r * r * dd)
    if not (always or engaged.any()):
        return engaged, None
    ratio = np.minimum(r[:, None] / np.maximum(aw, TINY), 1.0)    # cos α = r/|p|, r/|s|
    sin_a = np.sqrt(1.0 - ratio * ratio)
    legs = aw * sin_a                                              # √(|p|² − r²), √(|s|² − r²)
    alpha = np.arccos(ratio)
    dtheta = np.maximum(np.arctan2(cr, dot) - alpha[:, 0] - alpha[:, 1], 0.0)
    arc2d = r * dtheta
    L2d = np.maximum(legs[:, 0] + legs[:, 1] + arc2d, TINY)
    z0, dz = L[:, 0, 2], L[:, 1, 2] - L[:, 0, 2]
    # developed surface: the axial height grows linearly with the planar length
    z1 = z0 + dz * legs[:, 0] / L2d
    z2 = z1 + dz * arc2d / L2d
    t = (ratio * w) * (ratio + 1j * (sin_a * _TURN))   # T1 = p̂r e^{iα₁}, T2 = ŝr e^{−iα₂}
    loc = np.empty(L.shape)
    loc[..., 0] = t.real
    loc[..., 1] = t.imag
    loc[:, 0, 2] = z1
    loc[:, 1, 2] = z2
    T = c[:, None, :] + loc @ B
    return engaged, WrapGeometry(engaged, T[:, 0], T[:, 1], np.hypot(arc2d, z2 - z1), t[:, 0],
                          dtheta, z1, z2)


def basis(axis: np.ndarray) -> np.ndarray:
    """Rows e1, e2, a: a right-handed orthonormal frame with the (unit) axis a last."""
    a = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    helper = np.eye(3)[int(np.argmin(np.abs(a)))]
    e1 = np.cross(helper, a)
    e1 /= np.linalg.norm(e1)
    return np.array([e1, np.cross(a, e1), a])


def wrap_cylinder(P: np.ndarray, S: np.ndarray, c: np.ndarray, a: np.ndarray,
                  r: np.ndarray | float, side: np.ndarray | float) -> WrapGeometry:
    """Wrap the segments P→S (K, 3) over cylinders (centre c, axis a, radius r, side ±1),
    all in ground; see the module docstring."""
    P, S, c, a = (np.atleast_2d(np.asarray(v, dtype=float)) for v in (P, S, c, a))
    K = P.shape[0]
    c, a = np.broadcast_to(c, (K, 3)), np.broadcast_to(a, (K, 3))
    side = np.broadcast_to(np.asarray(side, dtype=float), (K,))
    B = np.array([basis(ai) for ai in a]) * np.stack(
        (np.ones(K), side, np.ones(K)), axis=1)[:, :, None]
    L = (np.stack((P, S), axis=1) - c[:, None]) @ B.transpose(0, 2, 1)
    r = np.broadcast_to(np.asarray(r, dtype=float), (K,)).copy()
    wrap = wrap_local(L, c, B, r, always=True)[1]
    assert wrap is not None
    return wrap
