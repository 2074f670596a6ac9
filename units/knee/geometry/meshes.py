"""Mesh-making helpers shared by the parametric natural and TKA knees.

Every articular surface here is an *open sheet* sampled on a structured (u, v) grid and
triangulated with the winding chosen so that the right-hand normal points out of the bone,
toward the opposing articular surface. Grids are either

- a height field over an ellipse (tibial plateaus, patellar cartilage, implant buttons): the
  unit square is mapped onto the disc with the FG-squircular map, so the sheet's boundary is
  the ellipse itself rather than a staircase, or
- a profile swept along a sagittal reference curve (the femur): see ``femur_shape.py``.

Nothing here knows anatomy; the functions take arrays and return arrays (metres).
"""
from __future__ import annotations

from collections.abc import Callable

import numpy as np
import trimesh

from ..model import Surface


def smooth_max(a: np.ndarray, b: np.ndarray, k: float) -> np.ndarray:
    """C1 polynomial smooth maximum (Quilez): equals max(a, b) wherever |a - b| >= k, and
    rounds the crease where two surfaces meet by at most k/4. Used where a condyle meets the
    trochlea so the union is one sheet without a kink the contact search would snag on."""
    h = np.clip(k - np.abs(a - b), 0.0, None) / k
    return np.maximum(a, b) + h * h * k * 0.25


def grid_faces(nu: int, nv: int, keep: np.ndarray | None = None) -> np.ndarray:
    """Triangles of an (nu, nv) vertex grid, vertex (i, j) at index i*nv + j.

    Winding: (v00, v01, v10) and (v10, v01, v11), so the face normal is t_v x t_u (t_u, t_v
    the grid tangents along increasing i and j). Callers order their axes so that this is
    the outward normal. ``keep`` (nu, nv) bool drops every triangle with a vertex outside."""
    i, j = np.meshgrid(np.arange(nu - 1), np.arange(nv - 1), indexing="ij")
    v00 = (i * nv + j).ravel()
    v01 = v00 + 1
    v10 = v00 + nv
    v11 = v10 + 1
    faces = np.concatenate([np.stack([v00, v01, v10], 1), np.stack([v10, v01, v11], 1)])
    if keep is not None:
        k = keep.ravel()
        faces = faces[k[faces].all(axis=1)]
    return faces.astype(np.int64)


def compact(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Drop vertices no face uses and renumber the faces."""
    used = np.unique(faces)
    remap = np.full(len(vertices), -1, dtype=np.int64)
    remap[used] = np.arange(len(used))
    return vertices[used], remap[faces]


def drop_degenerate(vertices: np.ndarray, faces: np.ndarray,
                    min_area: float) -> np.ndarray:
    """Faces whose area is at least ``min_area`` (m^2): squircular corners and masked
    boundaries can pinch a triangle, and a zero-area face has no normal for the contact
    law."""
    a = vertices[faces[:, 1]] - vertices[faces[:, 0]]
    b = vertices[faces[:, 2]] - vertices[faces[:, 0]]
    area = 0.5 * np.linalg.norm(np.cross(a, b), axis=1)
    return faces[area >= min_area]


def face_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    a = vertices[faces[:, 1]] - vertices[faces[:, 0]]
    b = vertices[faces[:, 2]] - vertices[faces[:, 0]]
    n = np.cross(a, b)
    return n / np.linalg.norm(n, axis=1, keepdims=True)


def orient(vertices: np.ndarray, faces: np.ndarray,
           outward: np.ndarray | Callable[[np.ndarray], np.ndarray]) -> np.ndarray:
    """Flip the whole sheet if its normals disagree on the whole with ``outward``: a (3,)
    direction, or a callable of the face centroids (m, 3) returning (m, 3) directions. A
    guard on the grid conventions, never a per-face repair (per-face flips would hide a
    folded mesh)."""
    n = face_normals(vertices, faces)
    if callable(outward):
        ref = outward(vertices[faces].mean(axis=1))
    else:
        ref = np.broadcast_to(np.asarray(outward, dtype=float), n.shape)
    return faces[:, ::-1].copy() if float(np.sum(n * ref)) < 0.0 else faces


def squircle_grid(a: float, b: float, resolution: float) -> tuple[np.ndarray, np.ndarray]:
    """Points (nu, nv) of an ellipse with semi-axes a (first axis) and b (second), from the
    unit square by the FG-squircular map (Fong 2014, "Analytical methods for squaring the
    disc"): (u, v) -> (u sqrt(1 - v^2/2), v sqrt(1 - u^2/2)). The boundary of the square
    lands exactly on the ellipse, so plateau and button outlines are smooth."""
    nu = max(3, int(np.ceil(2.0 * a / resolution)) + 1)
    nv = max(3, int(np.ceil(2.0 * b / resolution)) + 1)
    u, v = np.meshgrid(np.linspace(-1.0, 1.0, nu), np.linspace(-1.0, 1.0, nv), indexing="ij")
    p = a * u * np.sqrt(1.0 - 0.5 * v * v)
    q = b * v * np.sqrt(1.0 - 0.5 * u * u)
    return p, q


def heightfield_sheet(a: float, b: float, resolution: float,
                      height: Callable[[np.ndarray, np.ndarray], np.ndarray],
                      axes: tuple[int, int, int], outward: np.ndarray,
                      min_area_fraction: float = 0.05) -> tuple[np.ndarray, np.ndarray]:
    """An open sheet over an ellipse: the in-plane coordinates (p, q) of the squircle grid go
    to body axes ``axes[0]`` and ``axes[1]``, ``height(p, q)`` to ``axes[2]``. The winding is
    checked against ``outward``."""
    p, q = squircle_grid(a, b, resolution)
    h = height(p, q)
    v = np.zeros(p.shape + (3,))
    v[..., axes[0]] = p
    v[..., axes[1]] = q
    v[..., axes[2]] = h
    vertices = v.reshape(-1, 3)
    faces = grid_faces(*p.shape)
    faces = drop_degenerate(vertices, faces, min_area_fraction * 0.5 * resolution ** 2)
    faces = orient(vertices, faces, outward)
    return compact(vertices, faces)


def polyline_hits(origins: np.ndarray, directions: np.ndarray, polyline: np.ndarray,
                  centre: np.ndarray | None = None, window: float = 0.5) -> np.ndarray:
    """Signed distance t along each line origin + t·direction (2-D, unit directions) to the
    nearest crossing of an open 2-D polyline; -inf where the line misses it.

    Used to express a component's sagittal profile as a height above the femoral reference
    curve along that curve's normals, so every component is sampled on one common grid.
    With ``centre``, both the origins and the polyline are star-shaped about it and only
    segments within ``window`` (rad) of each origin's polar angle are tested: the crossing
    is a few millimetres away, so this is exact and turns an (n x m) search into (n x k)."""
    q0 = polyline[:-1]
    e = polyline[1:] - q0                                       # (m, 2)
    if centre is None:
        cand = np.broadcast_to(np.arange(len(q0)), (len(origins), len(q0)))
    else:
        a_seg, _ = polar_of(0.5 * (polyline[:-1] + polyline[1:]), centre)
        a_org, _ = polar_of(origins, centre)
        order = np.argsort(a_seg)
        a_sorted = a_seg[order]
        lo = np.searchsorted(a_sorted, a_org - window)
        hi = np.searchsorted(a_sorted, a_org + window)
        k = max(1, int((hi - lo).max()))
        idx = lo[:, None] + np.arange(k)[None, :]
        valid = idx < hi[:, None]
        cand = order[np.clip(idx, 0, len(order) - 1)]
        cand = np.where(valid, cand, -1)
    safe = np.clip(cand, 0, None)
    qc = q0[safe]                                               # (n, k, 2)
    ec = e[safe]
    d = directions[:, None, :]
    denom = d[..., 0] * ec[..., 1] - d[..., 1] * ec[..., 0]     # cross(d, e)
    w = qc - origins[:, None, :]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (w[..., 0] * ec[..., 1] - w[..., 1] * ec[..., 0]) / denom
        u = (w[..., 0] * d[..., 1] - w[..., 1] * d[..., 0]) / denom
    ok = (cand >= 0) & (np.abs(denom) > 1e-15) & (u >= 0.0) & (u <= 1.0)
    t = np.where(ok, t, np.inf)
    best = np.argmin(np.abs(t), axis=1)
    out = t[np.arange(len(origins)), best]
    return np.where(np.isfinite(out), out, -np.inf)


def polar_of(points: np.ndarray, centre: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(psi, r) of 2-D sagittal points (x anterior, y superior) about ``centre``, with psi
    the angle from straight down (-y) toward posterior (-x), unwrapped so it increases along
    a curve traced from anterior-superior round the bottom to posterior-superior."""
    d = points - centre
    psi = np.unwrap(np.arctan2(-d[:, 0], -d[:, 1]))
    return psi, np.hypot(d[:, 0], d[:, 1])


def fit_circle(points: np.ndarray) -> tuple[np.ndarray, float, float]:
    """Algebraic (Kasa) least-squares circle through 2-D points: centre, radius, RMS
    residual. For measuring the generated geometry against published radii."""
    A = np.c_[2.0 * points, np.ones(len(points))]
    rhs = (points ** 2).sum(axis=1)
    c, *_ = np.linalg.lstsq(A, rhs, rcond=None)
    r = float(np.sqrt(c[2] + c[0] ** 2 + c[1] ** 2))
    res = np.linalg.norm(points - c[:2], axis=1) - r
    return c[:2], r, float(np.sqrt(np.mean(res ** 2)))


def to_trimesh(surface: Surface, transform: np.ndarray | None = None) -> trimesh.Trimesh:
    """The surface as a trimesh (optionally moved by a 4x4 body -> other transform), for
    measurement, proximity queries and export. ``process=False`` keeps our vertex order."""
    v = surface.vertices
    if transform is not None:
        v = v @ transform[:3, :3].T + transform[:3, 3]
    return trimesh.Trimesh(vertices=v, faces=surface.faces, process=False)


def hull_mass_properties(points: np.ndarray, mass: float
                         ) -> tuple[trimesh.Trimesh, np.ndarray, np.ndarray]:
    """A closed convex proxy of a bone from sample points, and the centre of mass and inertia
    (about the COM, body axes) of a uniform solid of that shape scaled to ``mass``."""
    hull = trimesh.convex.convex_hull(points)
    density = mass / hull.volume
    hull.density = density
    return hull, np.asarray(hull.center_mass, dtype=float), np.asarray(hull.moment_inertia,
                                                                          dtype=float)


def transform(R: np.ndarray, p: np.ndarray) -> np.ndarray:
    """4x4 homogeneous transform from a rotation and a translation."""
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = p
    return T


def sagitta(d: np.ndarray, R: float) -> np.ndarray:
    """Rise of a circle of radius R at offset d from its apex (exact, not parabolic)."""
    return R - np.sqrt(np.clip(R * R - d * d, 0.0, None))


def seat_heightfield(points: np.ndarray, height, centre_uv: tuple[float, float],
                      semi: tuple[float, float], axes: tuple[int, int, int],
                      sign: float) -> float:
    """Offset along ``axes[2]`` to add to ``height`` so that a height-field sheet over the
    ellipse ``centre_uv`` ± ``semi`` just touches a point cloud (the densely sampled opposing
    surface). ``sign`` -1: the sheet lies on the -axis side of the points (a tibial plateau
    below the femur); +1: on the +axis side (the patella in front of the trochlea)."""
    u = points[:, axes[0]] - centre_uv[0]
    v = points[:, axes[1]] - centre_uv[1]
    inside = (u / semi[0]) ** 2 + (v / semi[1]) ** 2 <= 1.0
    if not np.any(inside):
        raise ValueError("the opposing surface does not cover the footprint")
    w = points[inside, axes[2]] - height(u[inside], v[inside])
    return float(np.min(w)) if sign < 0 else float(np.max(w))
