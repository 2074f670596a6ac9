"""The patella's articular sheet and bone proxy: a median ridge between two inclined facets,
rounded, gently convex superior-inferiorly, and a domed elliptical anterior face (for the
bone's volume and inertia only). Patella frame (``natural.py``): origin at the centre of the
bone's bounding box, x anterior, y superior, z lateral; the defaults are the natural knee's
dimensions."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .meshes import heightfield_sheet, sagitta
from .natural_dimensions import (PATELLA_ANTERIOR_BULGE, PATELLA_ARTICULAR_HEIGHT,
                                 PATELLA_ARTICULAR_SUPERIOR_MARGIN, PATELLA_ARTICULAR_WIDTH,
                                 PATELLA_HEIGHT, PATELLA_LATERAL_FACET_INCLINATION,
                                 PATELLA_MEDIAL_FACET_INCLINATION, PATELLA_RIDGE_FROM_LATERAL,
                                 PATELLA_RIDGE_ROUNDING, PATELLA_SAGITTAL_RADIUS,
                                 PATELLA_THICKEST_FROM_SUPERIOR, PATELLA_THICKNESS, PATELLA_WIDTH)


@dataclass(frozen=True)
class PatellaSpec:
    width: float = PATELLA_WIDTH
    height: float = PATELLA_HEIGHT
    thickness: float = PATELLA_THICKNESS
    articular_height: float = PATELLA_ARTICULAR_HEIGHT
    articular_width: float = PATELLA_ARTICULAR_WIDTH
    superior_margin: float = PATELLA_ARTICULAR_SUPERIOR_MARGIN
    ridge_from_lateral: float = PATELLA_RIDGE_FROM_LATERAL
    thickest_from_superior: float = PATELLA_THICKEST_FROM_SUPERIOR
    lateral_inclination: float = PATELLA_LATERAL_FACET_INCLINATION
    medial_inclination: float = PATELLA_MEDIAL_FACET_INCLINATION
    ridge_rounding: float = PATELLA_RIDGE_ROUNDING
    sagittal_radius: float = PATELLA_SAGITTAL_RADIUS

    @property
    def ridge_z(self) -> float:
        return 0.5 * self.width - self.ridge_from_lateral * self.width

    @property
    def apex_y(self) -> float:
        return 0.5 * self.height - self.thickest_from_superior * self.height

    @property
    def articular_centre_y(self) -> float:
        return 0.5 * self.height - self.superior_margin - 0.5 * self.articular_height

    def surface_x(self, y: np.ndarray, z: np.ndarray) -> np.ndarray:
        """Posterior articular surface (x, in the patella frame) over (y, z): median ridge at
        ridge_z, facets rising anteriorly, rounded ridge, gently convex superior-inferiorly;
        the ridge's most posterior point is the back of the bone (x = -thickness/2)."""
        u = z - self.ridge_z
        t = np.where(u >= 0.0, math.tan(self.lateral_inclination),
                     math.tan(self.medial_inclination))
        b = self.ridge_rounding * t
        facet = t * (np.sqrt(u * u + b * b) - b)
        return -0.5 * self.thickness + facet + sagitta(y - self.apex_y, self.sagittal_radius)


def patella_sheet(spec: PatellaSpec, resolution: float) -> tuple[np.ndarray, np.ndarray]:
    yc = spec.articular_centre_y

    def x_of(p, q):
        return spec.surface_x(p + yc, q)

    V, F = heightfield_sheet(0.5 * spec.articular_height, 0.5 * spec.articular_width,
                             resolution, x_of, (1, 2, 0), np.array([-1.0, 0.0, 0.0]))
    V[:, 1] += yc
    return V, F


def patella_bone_points(spec: PatellaSpec, articular: np.ndarray) -> np.ndarray:
    """Samples of a patella-shaped solid: the articular sheet behind, an elliptical anterior
    face (width x height, slightly domed) in front, and the bare inferior apex."""
    t = np.linspace(0.0, 2.0 * math.pi, 73)[:-1]
    rings = []
    for f in (1.0, 0.75, 0.45, 0.0):
        y = f * 0.5 * spec.height * np.sin(t)
        z = f * 0.5 * spec.width * np.cos(t)
        x = np.full_like(y, 0.5 * spec.thickness - PATELLA_ANTERIOR_BULGE * (f * f))
        rings.append(np.stack([x, y, z], 1))
    # the rim of the bone behind the anterior face: width and height at mid-thickness, and
    # the bare inferior pole below the articular surface
    rim = np.stack([np.zeros_like(t), 0.5 * spec.height * np.sin(t),
                    0.5 * spec.width * np.cos(t)], 1)
    return np.concatenate(rings + [rim, articular])

