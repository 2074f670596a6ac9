"""The TKA variants (Ali 2017 Ch5): components built and seated on the natural knee's bones,
the femoral component's J-curve, and the dome and anatomic patellar buttons. Every
published value is cited next to it (and in ``tka.SOURCES``)."""
from __future__ import annotations

import math

import numpy as np
import pytest
from knee_geometry_probes import MM, femur, measure_trochlea, psi_of, section, signed_gaps

from units.knee.geometry import natural_knee, tka, tka_knee
from units.knee.geometry.meshes import fit_circle, to_trimesh
from units.knee.model import KneeModel, Surface


@pytest.fixture(scope="module")
def knee() -> KneeModel:
    return natural_knee()


@pytest.fixture(scope="module")
def tka_models() -> dict[str, KneeModel]:
    return {d: tka_knee(d) for d in tka.PATELLA_DESIGNS}


def button(model: KneeModel) -> Surface:
    return {c.name: c for c in model.contacts}["pf"].casting


def test_tka_variants_build_and_seat(tka_models, knee):
    for design, m in tka_models.items():
        assert {c.name for c in m.contacts} == {"tf_medial", "tf_lateral", "pf"}
        bundles = {f.bundle for f in m.fibers}
        assert "ACLam" not in bundles and "ACLpl" not in bundles      # CR: ACL resected
        assert {"PCLal", "PCLpm", "MCL", "LCL", "MPFL", "LPFL", "patellar_tendon"} <= bundles
        for pair in m.contacts:
            assert pair.youngs_modulus == 46.3e6 and pair.poissons_ratio == 0.46
            assert pair.casting.thickness + pair.target.thickness == pytest.approx(5e-3)
            g = signed_gaps(pair.casting, m.neutral[pair.casting.body], pair.target)
            # seated on a denser sampling; the 1.5 mm chords of two conforming dishes leave
            # up to ~0.1 mm
            assert -0.1 * MM < g.min() < 0.25 * MM, (design, pair.name, g.min())
        # same bones, same neutral poses and landmarks as the natural knee
        for body in ("tibia", "patella"):
            assert np.allclose(m.neutral[body], knee.neutral[body])
    with pytest.raises(ValueError):
        tka_knee("flat")


def test_tka_femoral_j_curve(tka_models):
    """Multi-radius J-curve measured from the Grand Challenge DM component (distal 36.5,
    posterior 26.5, posterior-superior 18 mm)."""
    f = femur(tka_models["dome"])
    spec = tka.tka_femur_spec()
    p = section(f, [0, 0, spec.condyles[0].z], [0, 0, 1])[:, :2]
    psi = np.degrees(psi_of(p))
    for (lo, hi), r in (((-25, 12), tka.FEMORAL_RADII[2]), ((25, 75), tka.FEMORAL_RADII[1]),
                        ((85, 130), tka.FEMORAL_RADII[0])):
        _, rr, _ = fit_circle(p[(psi > lo) & (psi < hi)])
        assert abs(rr - r) < 0.5 * MM, (lo, hi, rr)
    sulcus, _ = measure_trochlea(f, 15 * MM, spec.trochlea.z)
    assert abs(sulcus - math.degrees(tka.FEMORAL_SULCUS_ANGLE)) < 2.0


def test_patellar_buttons_dome_vs_anatomic(tka_models):
    """Ali 2017 Ch5: medialized dome (a spherical dome whose apex is medial of centre) vs
    medialized anatomic (a medial ridge with a larger lateral facet)."""
    centre_z = 0.0                                   # button outline centre (patella frame)
    dome = button(tka_models["dome"]).vertices
    # sphere fit: the dome is a sphere, its apex on the sphere's axis along x
    A = np.c_[2 * dome, np.ones(len(dome))]
    sol = np.linalg.lstsq(A, (dome ** 2).sum(axis=1), rcond=None)[0]
    centre = sol[:3]
    radius = math.sqrt(sol[3] + centre @ centre)
    residual = np.abs(np.linalg.norm(dome - centre, axis=1) - radius)
    assert residual.max() < 0.01 * MM                          # rotationally symmetric
    assert radius == pytest.approx(tka.DOME_RADIUS, abs=0.05 * MM)
    apex = centre - np.array([radius, 0.0, 0.0])
    assert apex[2] - centre_z == pytest.approx(-tka.MEDIALIZATION, abs=0.1 * MM)
    assert np.ptp(dome[:, 1]) == pytest.approx(tka.BUTTON_DIAMETER, abs=0.1 * MM)

    anat = button(tka_models["anatomic"])
    v = anat.vertices
    # ridge: vertex of a local quadratic across the rounded ridge (x(y, z) near the peak)
    p0 = v[np.argmin(v[:, 0])]
    near = (np.abs(v[:, 1] - p0[1]) < 4 * MM) & (np.abs(v[:, 2] - p0[2]) < 3 * MM)
    dy, dz = v[near, 1] - p0[1], v[near, 2] - p0[2]
    coef = np.linalg.lstsq(np.c_[np.ones(near.sum()), dy, dz, dy * dy, dz * dz, dy * dz],
                           v[near, 0], rcond=None)[0]
    ridge_z = p0[2] - coef[2] / (2 * coef[4])
    ridge = np.array([0.0, 0.0, ridge_z])
    assert ridge_z - centre_z == pytest.approx(-tka.MEDIALIZATION, abs=0.2 * MM)
    lat = v[:, 2] > ridge_z + 6 * MM
    med = v[:, 2] < ridge_z - 6 * MM
    slope_lat = np.polyfit(v[lat, 2], v[lat, 0], 1)[0]
    slope_med = np.polyfit(v[med, 2], v[med, 0], 1)[0]
    assert 0 < slope_lat < -slope_med                 # lateral facet flatter (and larger)
    # not rotationally symmetric about its peak: equal distance, different height
    rho = np.hypot(v[:, 1] - ridge[1], v[:, 2] - ridge[2])
    ring = np.abs(rho - 12 * MM) < 0.8 * MM
    assert np.ptp(v[ring, 0]) > 1.0 * MM
    m = to_trimesh(anat)
    c = m.triangles_center
    assert m.area_faces[c[:, 2] > ridge[2]].sum() > 1.1 * m.area_faces[c[:, 2] < ridge[2]].sum()
    # along the ridge (superior-inferior) the anatomic surface is convex, across it ridged
    assert np.ptp(dome[:, 0]) > 5 * MM and np.ptp(v[:, 0]) > 5 * MM
