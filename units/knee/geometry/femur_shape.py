"""The femoral articular sheet, swept: one open surface over both condyles and the
trochlea (continuous, the intercondylar notch cut out) so that every contact pair targets the
same femoral surface, as in OpenSim-JAM. Used by the natural knee and, with J-curve condyles
and a flange, by the TKA femoral component.

A smooth sagittal reference curve G(s) (the groove floor in front, the mean condylar profile
behind, blended) runs from the top of the trochlea round the distal femur to the top of the
posterior condyles; each component (medial condyle, lateral condyle, trochlea) is expressed as
a height H_c(s, z) along G's normal N(s) (exactly: the height is where the normal line meets
the component's sagittal profile), plus its frontal/axial cross-section as a function of z;
the sheet is X(s, z) = G(s) + N(s)·smooth_max_c H_c(s, z) + z·e_z. So each component keeps its
exact published shape where it is the outermost one, the union is one continuous C1 sheet,
and the frontal (condyles) and axial (trochlea) sections are taken perpendicular to G, which
is where sulcus angles and frontal radii are defined.

Femur frame (``natural.py``): x anterior, y superior, z lateral, origin on the flexion axis;
femoral angles psi are measured from straight down toward posterior.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .meshes import (compact, drop_degenerate, grid_faces, orient, polar_of, polyline_hits,
                     smooth_max)
from .natural_dimensions import DEG, MM, REFERENCE_BLEND, UNION_ROUNDING


def _normal(psi: np.ndarray) -> np.ndarray:
    """Outward sagittal normal at femoral angle psi (from straight down toward posterior)."""
    return np.stack([-np.sin(psi), -np.cos(psi)], axis=-1)


@dataclass(frozen=True)
class CondyleSpec:
    """A condyle: tangent circular arcs in the sagittal plane, listed from posterior to
    anterior, and one frontal arc. ``radii[k]`` holds for femoral angles between
    ``transitions[k]`` (its anterior end) and the previous transition; ``centre`` is the
    centre of the most posterior arc (x, y)."""
    name: str
    z: float
    width: float
    radii: tuple[float, ...]
    transitions: tuple[float, ...]       # len(radii) - 1, decreasing
    centre: tuple[float, float]
    frontal_radius: float
    anterior_end: float
    posterior_end: float
    #: Implants: above the last arc's most anterior point the profile runs straight up to
    #: this height (an anterior flange tangent to the J-curve); None for a natural condyle.
    flange_top: float | None = None

    def arc_centres(self) -> list[np.ndarray]:
        c = [np.asarray(self.centre, dtype=float)]
        for k, psi in enumerate(self.transitions):
            # tangent arcs share the normal at the transition: c_{k+1} = c_k + (R_k - R_{k+1}) n
            c.append(c[-1] + (self.radii[k] - self.radii[k + 1]) * _normal(np.array(psi)))
        return c

    def profile(self, psi: np.ndarray) -> np.ndarray:
        """Sagittal points whose outward normal is at femoral angle psi (tangent arcs are
        parametrised by their normal angle, so the composite is exact and C1)."""
        centres = self.arc_centres()
        k = np.zeros(psi.shape, dtype=int)
        for t in self.transitions:
            k += psi < t
        c = np.stack(centres)[k]
        r = np.asarray(self.radii)[k]
        return c + r[:, None] * _normal(psi)

    def polyline(self, step_deg: float = 0.25) -> np.ndarray:
        """The sagittal profile as a dense polyline over the condyle's range (with margins
        for the smooth union), anterior first, including the flange line if any."""
        lo = self.anterior_end - 15.0 * DEG
        if self.flange_top is not None:
            lo = max(lo, -90.0 * DEG)
        psi = np.linspace(lo, self.posterior_end + 15.0 * DEG,
                          int(round((self.posterior_end + 15 * DEG - lo) / (step_deg * DEG))) + 1)
        pts = self.profile(psi)
        if self.flange_top is not None:
            x0, y0 = self.profile(np.array([-90.0 * DEG]))[0]
            n = max(2, int(math.ceil((self.flange_top - y0) / (0.25 * MM))))
            line = np.stack([np.full(n, x0), np.linspace(self.flange_top, y0, n)], 1)
            pts = np.concatenate([line[:-1], pts])
        return pts

    def frontal(self, dz: np.ndarray) -> np.ndarray:
        """Height of the frontal arc above its apex (<= 0); continued linearly (C1, steep)
        beyond 0.95 R so other components win there in the smooth union."""
        R = self.frontal_radius
        a = 0.95 * R
        u = np.abs(dz)
        inside = -R + np.sqrt(np.clip(R * R - u * u, 0.0, None))
        fa = -R + math.sqrt(R * R - a * a)
        slope = -a / math.sqrt(R * R - a * a)
        return np.where(u <= a, inside, fa + slope * (u - a))


@dataclass(frozen=True)
class TrochleaSpec:
    """The groove floor (sagittal: a vertical line above a circle) and the axial V-shaped
    cross-section with rounded floor and rolled-off facet ridges."""
    z: float
    groove_radius: float
    groove_centre: tuple[float, float]
    top: float
    outlet: float
    sulcus_angle: float
    lateral_width: float
    medial_width: float
    floor_radius: float
    roll_off_radius: float
    distal_fade: float
    medial_extent: float
    lateral_extent: float

    def floor_polyline(self, step: float = 0.25 * MM, beyond_top: float = 0.0) -> np.ndarray:
        """The groove floor from the top (optionally continued ``beyond_top`` higher, so
        normal lines from the sheet's first row still find it) round to past the outlet."""
        cx, cy = self.groove_centre
        R = self.groove_radius
        top = self.top + beyond_top
        n_line = max(2, int(math.ceil((top - cy) / step)))
        line = np.stack([np.full(n_line, cx + R), np.linspace(top, cy, n_line)], 1)
        theta = np.linspace(0.0, -170.0 * DEG, int(math.ceil(R * 170 * DEG / step)))
        arc = np.stack([cx + R * np.cos(theta), cy + R * np.sin(theta)], 1)
        pts = np.concatenate([line, arc[1:]])
        psi, _ = polar_of(pts, np.zeros(2))
        # the floor is only trochlea as far as just past the outlet; further round it would
        # run inside the condyles and could be picked up by the normal-line search
        return pts[psi <= self.outlet + 25.0 * DEG]

    def section(self, u: np.ndarray) -> np.ndarray:
        """Axial height of the trochlear surface above the groove floor at medial-lateral
        offset u (lateral +): a V with half-angle (180° - sulcus)/2 from the axial line,
        a hyperbolic floor of the given radius, and parabolic roll-off past each ridge."""
        t = math.tan(0.5 * (math.pi - self.sulcus_angle))
        b = self.floor_radius * t
        h = t * (np.sqrt(u * u + b * b) - b)
        w = np.where(u >= 0.0, self.lateral_width, self.medial_width)
        over = np.clip(np.abs(u) - w, 0.0, None)
        return h - over * over / (2.0 * self.roll_off_radius)

    def fade(self, psi: np.ndarray) -> np.ndarray:
        f = (psi - (-90.0 * DEG)) / (self.outlet - (-90.0 * DEG))
        return 1.0 - (1.0 - self.distal_fade) * np.clip(f, 0.0, 1.0)

    def extent(self, psi: np.ndarray, medial_edge: float,
               lateral_edge: float) -> tuple[np.ndarray, np.ndarray]:
        f = np.clip((psi - (-90.0 * DEG)) / (self.outlet - (-90.0 * DEG)), 0.0, 1.0)
        lo = (self.z - self.medial_extent) * (1 - f) + medial_edge * f
        hi = (self.z + self.lateral_extent) * (1 - f) + lateral_edge * f
        return lo, hi


@dataclass(frozen=True)
class FemurSpec:
    condyles: tuple[CondyleSpec, CondyleSpec]     # medial, lateral
    trochlea: TrochleaSpec
    union_rounding: float = UNION_ROUNDING
    #: Femoral angles over which the sweep's reference curve passes from the groove floor
    #: (in front, so axial sections of the trochlea are perpendicular to the groove) to the
    #: mean condylar profile (behind).
    reference_blend: tuple[float, float] = REFERENCE_BLEND



def _polar_interp(points: np.ndarray, psi: np.ndarray) -> np.ndarray:
    """Radius about the flexion axis of a star-shaped sagittal curve along rays psi."""
    p, r = polar_of(points, np.zeros(2))
    order = np.argsort(p)
    return np.interp(psi, p[order], r[order], left=-np.inf, right=-np.inf)


def femur_sheet(spec: FemurSpec, resolution: float) -> tuple[np.ndarray, np.ndarray]:
    """Vertices and faces of the femoral cartilage sheet (the module docstring)."""
    medial, lateral = spec.condyles
    tro = spec.trochlea
    floor = tro.floor_polyline()
    floor_search = tro.floor_polyline(beyond_top=5.0 * MM)
    # each condyle exists only over its own sagittal range (plus a margin for the smooth
    # union): beyond it, e.g. a J-curve continued round the front, it must not compete
    prof = [c.polyline() for c in spec.condyles]

    # reference curve G: smooth union (in polar form) of the groove floor and the mean
    # condylar profile; only a reference, components keep their own exact shapes
    psi_top = polar_of(floor[:1], np.zeros(2))[0][0]
    psi_end = max(medial.posterior_end, lateral.posterior_end)
    psi = np.linspace(psi_top, psi_end, 4000)
    r_cond = 0.5 * (_polar_interp(prof[0], psi) + _polar_interp(prof[1], psi))
    r_floor = _polar_interp(floor, psi)
    # the groove floor in front, the mean condyle behind, blended (C1 smoothstep in polar
    # radius) across a wide window so the reference curve has no kink for the normal-line
    # offsets to fold at; components keep their exact shapes regardless
    a, b = spec.reference_blend
    w = np.clip((psi - a) / (b - a), 0.0, 1.0)
    w = w * w * (3.0 - 2.0 * w)
    need_f, need_c = w < 1.0, w > 0.0
    if not (np.all(np.isfinite(r_floor[need_f])) and np.all(np.isfinite(r_cond[need_c]))):
        raise ValueError("femur spec: the condyles and the trochlea leave a sagittal gap")
    r_G = np.where(need_f, (1.0 - w) * np.where(need_f, r_floor, 0.0), 0.0) + np.where(
        need_c, w * np.where(need_c, r_cond, 0.0), 0.0)
    G = r_G[:, None] * _normal(psi)
    seg = np.linalg.norm(np.diff(G, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    n_s = max(3, int(math.ceil(s[-1] / resolution)) + 1)
    s_i = np.linspace(0.0, s[-1], n_s)
    Gx = np.interp(s_i, s, G[:, 0])
    Gy = np.interp(s_i, s, G[:, 1])
    G_i = np.stack([Gx, Gy], 1)
    T = np.gradient(G_i, s_i, axis=0)
    T /= np.linalg.norm(T, axis=1, keepdims=True)
    N = np.stack([-T[:, 1], T[:, 0]], 1)            # outward: +90° from the tangent
    psi_i = polar_of(G_i, np.zeros(2))[0]

    # medial-lateral grid over the union of all components
    z_lo = medial.z - 0.5 * medial.width
    z_hi = lateral.z + 0.5 * lateral.width
    # grid lines on the condyles' edges, so the cartilage widths and the notch are exact
    breaks = [z_lo, medial.z + 0.5 * medial.width, lateral.z - 0.5 * lateral.width, z_hi]
    pieces = [np.linspace(a, b, max(2, int(math.ceil((b - a) / resolution)) + 1))
              for a, b in zip(breaks[:-1], breaks[1:])]
    z_j = np.concatenate([pieces[0]] + [p[1:] for p in pieces[1:]])
    n_z = len(z_j)

    big = 1.0        # m: "absent" height, far below anything real
    heights = []
    for c, p in zip(spec.condyles, prof):
        d = polyline_hits(G_i, N, p, np.zeros(2))
        d = np.where(np.isfinite(d), d, -big)
        heights.append(d[:, None] + c.frontal(z_j[None, :] - c.z))
    d_t = polyline_hits(G_i, N, floor_search, np.zeros(2))
    d_t = np.where(np.isfinite(d_t), d_t, -big)
    heights.append(d_t[:, None] + tro.fade(psi_i)[:, None] * tro.section(z_j[None, :] - tro.z))
    H = heights[0]
    for h in heights[1:]:
        H = smooth_max(H, h, spec.union_rounding)

    xy = G_i[:, None, :] + N[:, None, :] * H[..., None]
    V = np.concatenate([xy, np.broadcast_to(z_j[None, :, None], xy.shape[:2] + (1,))], axis=2)

    present = np.zeros(H.shape, dtype=bool)
    for c in spec.condyles:
        present |= ((np.abs(z_j[None, :] - c.z) <= 0.5 * c.width + 1e-9)
                    & (psi_i[:, None] >= c.anterior_end) & (psi_i[:, None] <= c.posterior_end))
    lo, hi = tro.extent(psi_i, z_lo, z_hi)
    present |= ((psi_i[:, None] <= tro.outlet) & (z_j[None, :] >= lo[:, None] - 1e-9)
                & (z_j[None, :] <= hi[:, None] + 1e-9))
    if np.any(H[present] < -0.5 * big):
        raise ValueError("femur spec: a masked-in region has no component surface")
    vertices = V.reshape(-1, 3)
    faces = grid_faces(n_s, n_z, present)
    faces = drop_degenerate(vertices, faces, 0.05 * 0.5 * resolution ** 2)
    faces = orient(vertices, faces, lambda c: c * np.array([1.0, 1.0, 0.0]))
    return compact(vertices, faces)



def condyle_contact(c: CondyleSpec, slope: float) -> np.ndarray:
    """Femoral sagittal point (x, y) that touches a plateau with this posterior slope at
    full extension: where the condyle's outward normal is (sin s, -cos s), i.e. psi = -s."""
    return c.profile(np.array([-slope]))[0]
