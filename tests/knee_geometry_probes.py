"""Measurements the knee-geometry tests take on generated meshes: gaps between surfaces,
plane sections, the femoral angle of sagittal points and the trochlea's sulcus."""
from __future__ import annotations

import math

import numpy as np
import trimesh

from units.knee.geometry.meshes import to_trimesh
from units.knee.model import KneeModel, Surface

MM = 1e-3


def signed_gaps(cast: Surface, T_cast: np.ndarray, target: Surface) -> np.ndarray:
    """Signed distance (m) of casting triangle centres from the target sheet, along the
    target's normal at the closest point: > 0 gap, < 0 overlap. Only centres that project
    onto the target along its normal count: beyond an open sheet's boundary the closest point
    is on the rim and the sign means nothing (such a centre has no opposing surface)."""
    tm = to_trimesh(target)
    cm = to_trimesh(cast, T_cast)
    c = cm.triangles_center
    q, _, tid = trimesh.proximity.closest_point(tm, c)
    v = c - q
    n = tm.face_normals[tid]
    d = np.einsum("ij,ij->i", v, n)
    projected = np.linalg.norm(np.cross(v, n), axis=1) <= 0.1 * np.abs(d) + 1e-7
    return d[projected]


def section(surface: Surface, origin, normal) -> np.ndarray:
    s = to_trimesh(surface).section(plane_origin=origin, plane_normal=normal)
    assert s is not None, f"no section of {surface.name} at {origin}"
    return np.asarray(s.vertices)


def psi_of(p: np.ndarray) -> np.ndarray:
    """Femoral angle of sagittal points about the flexion axis (from -y toward posterior)."""
    return np.arctan2(-p[:, 0], -p[:, 1])


def femur(model: KneeModel) -> Surface:
    return model.contacts[0].target


def measure_trochlea(surface: Surface, y: float, z_groove: float) -> tuple[float, float]:
    p = section(surface, [0, y, 0], [0, 1, 0])
    p = p[p[:, 0] > 20 * MM]
    u, x = p[:, 2] - z_groove, p[:, 0]
    lat = (u > 4 * MM) & (u < 14 * MM)
    med = (u < -4 * MM) & (u > -11 * MM)
    sl = np.polyfit(u[lat], x[lat], 1)[0]
    sm = np.polyfit(u[med], x[med], 1)[0]
    sulcus = 180.0 - math.degrees(math.atan(sl)) - math.degrees(math.atan(-sm))
    floor = x[np.abs(u) < 2 * MM].min()
    depth = 0.5 * (x[u > 0].max() + x[u < 0].max()) - floor
    return sulcus, depth
