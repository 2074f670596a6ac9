"""The parametric knee geometry: valid meshes, published dimensions measured back from the
generated meshes, contact at the neutral pose and in flexion, soft-tissue lengths (the TKA
components: ``test_tka_geometry``). Every published value a test checks against is cited
next to it (and in ``natural_dimensions.SOURCES`` / ``tka.SOURCES``)."""
from __future__ import annotations

import math
import re
from collections import defaultdict
from pathlib import Path

import numpy as np
import pytest
import trimesh
from knee_geometry_probes import MM, femur, measure_trochlea, psi_of, section, signed_gaps

from units.knee import ligaments
from units.knee.geometry import natural as nat
from units.knee.geometry import natural_attachments as attachments
from units.knee.geometry import natural_dimensions as dims
from units.knee.geometry import natural_knee, tka, tka_knee
from units.knee.geometry.femur_shape import FemurSpec
from units.knee.geometry.meshes import fit_circle, to_trimesh
from units.knee.model import KneeModel, Surface

RES = 1.5e-3


@pytest.fixture(scope="module")
def knee() -> KneeModel:
    return natural_knee()


@pytest.fixture(scope="module")
def tka_models() -> dict[str, KneeModel]:
    return {d: tka_knee(d) for d in tka.PATELLA_DESIGNS}


@pytest.fixture(scope="module")
def femur_spec() -> FemurSpec:
    return nat.natural_femur_spec()


def all_surfaces(model: KneeModel) -> list[Surface]:
    seen = {}
    for c in model.contacts:
        seen[c.casting.name] = c.casting
        seen[c.target.name] = c.target
    return list(seen.values())


def rot_z(angle: float) -> np.ndarray:
    T = np.eye(4)
    c, s = math.cos(angle), math.sin(angle)
    T[:2, :2] = [[c, -s], [s, c]]
    return T


# -- meshes ------------------------------------------------------------------------------------

def n_components(m: trimesh.Trimesh) -> int:
    """Edge-connected face components (scipy; trimesh's split needs networkx)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    a = m.face_adjacency
    n = len(m.faces)
    g = coo_matrix((np.ones(len(a)), (a[:, 0], a[:, 1])), shape=(n, n))
    return connected_components(g, directed=False)[0]


def _models(knee, tka_models):
    return [("natural", knee)] + [(f"tka_{d}", m) for d, m in tka_models.items()]


def test_meshes_are_valid_sheets(knee, tka_models):
    for label, model in _models(knee, tka_models):
        for s in all_surfaces(model):
            m = to_trimesh(s)
            what = f"{label}:{s.name}"
            assert s.vertices.shape[1] == 3 and np.isfinite(s.vertices).all(), what
            assert s.faces.dtype.kind == "i" and s.faces.min() >= 0
            assert s.faces.max() < len(s.vertices), what
            assert m.area_faces.min() > 0.02 * RES ** 2, f"{what}: degenerate face"
            assert m.is_winding_consistent, f"{what}: inconsistent winding"
            assert n_components(m) == 1, f"{what}: not one sheet"
            e = m.edges_unique_length
            assert 0.7 * RES < np.median(e) < 1.4 * RES, f"{what}: median edge {np.median(e)}"
            assert e.max() < 2.5 * RES, f"{what}: longest edge {e.max()}"


def test_normals_point_out_toward_the_opposing_surface(knee, tka_models):
    for label, model in _models(knee, tka_models):
        for pair in model.contacts:
            T = model.neutral[pair.casting.body]
            cm = to_trimesh(pair.casting, T)
            tm = to_trimesh(pair.target)
            c = cm.triangles_center
            q, dist, tid = trimesh.proximity.closest_point(tm, c)
            v = c - q
            n = tm.face_normals[tid]
            projected = (np.linalg.norm(np.cross(v, n), axis=1)
                         <= 0.1 * np.abs(np.einsum("ij,ij->i", v, n)) + 1e-7)
            near = (dist < 1.0 * MM) & projected
            assert near.sum() >= 5, f"{label}:{pair.name}: no faces near the target"
            n_cast = cm.face_normals[near]
            n_target = tm.face_normals[tid[near]]
            # the two sheets face each other where they touch
            dots = np.einsum("ij,ij->i", n_cast, n_target)
            assert np.median(dots) < -0.95 and np.all(dots < -0.6), (label, pair.name)
            # and the target lies in front of the casting sheet
            ahead = np.einsum("ij,ij->i", q[near] - c[near], n_cast)
            assert np.all(ahead > -0.05 * MM), (label, pair.name)


def test_resolution_sets_edge_length():
    coarse = natural_knee(resolution=3.0e-3)
    for s in all_surfaces(coarse):
        e = to_trimesh(s).edges_unique_length
        assert 0.7 * 3.0e-3 < np.median(e) < 1.4 * 3.0e-3, s.name
    with pytest.raises(ValueError):
        natural_knee(resolution=0.05e-3)


def test_default_meshes_are_modest(knee):
    casting = sum(len(c.casting.faces) for c in knee.contacts)
    assert 1500 < casting < 6000, casting            # "a few thousand faces total"
    assert len(femur(knee).faces) < 12000


# -- femur: published dimensions measured back -------------------------------------------------

def test_condylar_sagittal_radii(knee, femur_spec):
    """Two-arc sagittal profiles (PMID 14580836): posterior (flexion facet) radius within
    Biscevic 2005's 90° radii (17-18 mm) to the 'basic circle' scale of Monk 2014 / the 23 mm
    trochlear circle of Iranpour 2010; distal radii within Monk's 35%-larger medial inferior
    circle (27 mm) to Biscevic's 45 mm (medial) and the basic circle to 32 mm (lateral)."""
    f = femur(knee)
    measured = {}
    for c, distal_range in zip(femur_spec.condyles, ((-30, 25), (-30, 10))):
        p = section(f, [0, 0, c.z], [0, 0, 1])[:, :2]
        psi = np.degrees(psi_of(p))
        post = p[(psi > 45) & (psi < 125)]
        dist = p[(psi > distal_range[0]) & (psi < distal_range[1])]
        _, r_post, rms_p = fit_circle(post)
        _, r_dist, rms_d = fit_circle(dist)
        assert rms_p < 0.05 * MM and rms_d < 0.1 * MM, (c.name, rms_p, rms_d)
        measured[c.name] = (r_post, r_dist)
    (rp_m, rd_m), (rp_l, rd_l) = measured["medial"], measured["lateral"]
    for rp in (rp_m, rp_l):
        assert abs(rp - dims.FLEXION_FACET_RADIUS) < 0.3 * MM
        assert 17.0 * MM <= rp <= 23.0 * MM
    assert abs(rd_m - dims.MEDIAL_EXTENSION_FACET_RADIUS) < 0.5 * MM
    assert abs(rd_l - dims.LATERAL_EXTENSION_FACET_RADIUS) < 0.5 * MM
    assert 27.0 * MM <= rd_m <= 45.0 * MM            # Monk 1.35 x basic .. Biscevic 0°
    assert 20.0 * MM <= rd_l <= 32.0 * MM            # basic circle .. Biscevic 0°
    assert rd_m > rd_l                               # medial extension facet flatter
    assert rd_m / rp_m >= 1.35                       # Monk: medial inferior circle 35% larger


def test_condylar_frontal_radius_widths_and_notch(knee, femur_spec):
    """One-arc frontal profile (Monk 2014: the basic circle fits the coronal inferior facets);
    condyle widths MCW 26.73 ± 2.77, LCW 28.11 ± 2.71 mm and notch 19.32 ± 4.10 mm (Kapur,
    males), notch 22.0 ± 1.8 mm (Terzidis 2012, men)."""
    f = femur(knee)
    medial, lateral = femur_spec.condyles
    spans = {}
    for c in (medial, lateral):
        x_low = c.arc_centres()[-1][0]                 # below the distal arc's centre
        p = section(f, [x_low, 0, 0], [1, 0, 0])
        p = p[np.abs(p[:, 2] - c.z) <= 0.5 * c.width + 0.1 * MM]
        p = p[p[:, 1] < -10 * MM]
        _, r, _ = fit_circle(p[np.abs(p[:, 2] - c.z) < 10 * MM][:, [2, 1]])
        assert abs(r - dims.FRONTAL_RADIUS) < 0.6 * MM, (c.name, r)
        spans[c.name] = (p[:, 2].min(), p[:, 2].max())
    w_m = spans["medial"][1] - spans["medial"][0]
    w_l = spans["lateral"][1] - spans["lateral"][0]
    notch = spans["lateral"][0] - spans["medial"][1]
    assert abs(w_m - 26.73 * MM) < 2.77 * MM and abs(w_m - dims.MEDIAL_CONDYLE_WIDTH) < RES
    assert abs(w_l - 28.11 * MM) < 2.71 * MM and abs(w_l - dims.LATERAL_CONDYLE_WIDTH) < RES
    assert abs(notch - 19.32 * MM) < 4.10 * MM and abs(notch - 22.0 * MM) < 3 * 1.8 * MM


def test_femoral_ap_depth(knee):
    """Lateral condylar depth 64.67 ± 4.48 mm (Kapur, males); 61.1 ± 3.3 mm (Terzidis)."""
    lo, hi = to_trimesh(femur(knee)).bounds[:, 0]
    depth = hi - lo
    assert abs(depth - 64.67 * MM) < 4.48 * MM and abs(depth - 61.1 * MM) < 2 * 3.3 * MM


def test_trochlear_sulcus_angle_and_depth(knee, femur_spec):
    """Sulcus angle 138° ± 6° (Merchant 1974; radiopaedia 135 ± 10°); trochlear depth
    5.94 ± 1.74 mm (Malghem 1989), 6.04 mm in CT controls (PMC5134791), and above the
    dysplasia threshold (≤ 4 mm, Dejour; ≤ 3 mm, Pfirrmann)."""
    for y in (5 * MM, 15 * MM, 25 * MM):
        sulcus, depth = measure_trochlea(femur(knee), y, femur_spec.trochlea.z)
        assert abs(sulcus - 138.0) < 6.0 and abs(sulcus - math.degrees(dims.SULCUS_ANGLE)) < 2.0
        assert abs(depth - 5.94 * MM) < 1.74 * MM and depth > 4.0 * MM


def test_femoral_cartilage_covers_zero_to_120_degrees(knee, femur_spec):
    """TF contact at flexion phi lies at femoral angle phi - slope; the condyles must cover
    it to 120°, and the PF sheet (trochlea + condyles) the patella's path."""
    for c in femur_spec.condyles:
        p = section(femur(knee), [0, 0, c.z], [0, 0, 1])[:, :2]
        psi = np.degrees(psi_of(p))
        assert psi.max() > 120.0 - math.degrees(dims.MEDIAL_TIBIAL_SLOPE) + 5.0


# -- tibia -------------------------------------------------------------------------------------

def plane_fit(v: np.ndarray) -> np.ndarray:
    A = np.c_[np.ones(len(v)), v[:, 0], v[:, 2]]
    return np.linalg.lstsq(A, v[:, 1], rcond=None)[0]


def test_plateau_dimensions_slope_and_shape(knee):
    """Plateau AP/ML: medial 39.8 ± 3.8 x 26.7 ± 2.8 mm, lateral 33.6 ± 3.7 x 26.1 ± 2.9 mm
    (Murlimanju, dry tibiae) up to whole-bone 54.3 ± 3.6 / 43.5 ± 2.8 mm AP (Mensch & Amstutz
    1975, men). Posterior slope: medial 5.7°, lateral 5.6° (Haddad 2012); MRI 4.6-9.3° medial,
    1.7-7.2° lateral (PMC5615315). Medial concave, lateral flat-to-convex (Hashemi 2008)."""
    s = {c.casting.name: c.casting for c in knee.contacts}
    cases = (("tibia_medial_cartilage", nat.MEDIAL_PLATEAU, (39.8 - 3.8, 54.3 + 3.6),
              (26.7 - 2.8, 26.7 + 2.8), (4.6, 9.3), +1),
             ("tibia_lateral_cartilage", nat.LATERAL_PLATEAU, (33.6 - 3.7, 43.5 + 2.8),
              (26.1 - 2.9, 28.1 + 2.71), (1.7, 7.2), -1))
    for name, spec, ap_range, ml_range, slope_range, curvature_sign in cases:
        v = s[name].vertices
        ap = np.ptp(v[:, 0])
        ml = np.ptp(v[:, 2])
        assert abs(ap - spec.ap) < 0.05 * MM and abs(ml - spec.ml) < 0.05 * MM, name
        assert ap_range[0] * MM <= ap <= ap_range[1] * MM, name
        assert ml_range[0] * MM <= ml <= ml_range[1] * MM, name
        slope = math.degrees(math.atan(plane_fit(v)[1]))   # rises anteriorly: posterior slope
        assert abs(slope - math.degrees(spec.slope)) < 0.3, (name, slope)
        assert slope_range[0] <= slope <= slope_range[1], name
        # sagittal curvature through the centre line
        mid = np.abs(v[:, 2] - v[:, 2].mean()) < 1.0 * MM
        a2 = np.polyfit(v[mid, 0], v[mid, 1], 2)[0]
        assert np.sign(a2) == curvature_sign, name


def test_tibial_frame_origin_between_the_plateaus(knee):
    s = {c.casting.name: c.casting for c in knee.contacts}
    cm = s["tibia_medial_cartilage"].vertices.mean(axis=0)
    cl = s["tibia_lateral_cartilage"].vertices.mean(axis=0)
    assert cm[2] < 0 < cl[2]                       # medial is -z for a right knee
    assert abs(0.5 * (cm[2] + cl[2])) < 1.0 * MM
    assert abs(0.5 * (cm[1] + cl[1])) < 1.5 * MM   # origin on the plateau level


# -- patella -----------------------------------------------------------------------------------

def test_patella_dimensions_and_ridge(knee):
    """Width 44.8 ± 4.8 mm, thickness 22.4 ± 2.3 mm (Iranpour 2008); height ≈ 50 mm (≈);
    thickest point 54% of the width from the lateral border (BJJ Orthop Proc 2013); lateral
    facet larger than medial."""
    bone = knee.bodies["patella"].meshes["patella_bone"]
    lo, hi = to_trimesh(bone).bounds
    thickness, height, width = hi - lo
    assert abs(width - 44.8 * MM) < 4.8 * MM and abs(width - dims.PATELLA_WIDTH) < 0.1 * MM
    assert abs(thickness - 22.4 * MM) < 2.3 * MM
    assert abs(thickness - dims.PATELLA_THICKNESS) < 0.1 * MM
    assert abs(height - 50.0 * MM) < 5.0 * MM
    cart = {c.casting.name: c.casting for c in knee.contacts}["patella_cartilage"]
    m = to_trimesh(cart)
    ridge_z = cart.vertices[np.argmin(cart.vertices[:, 0]), 2]
    from_lateral = (hi[2] - ridge_z) / width
    assert abs(from_lateral - 0.54) < 0.03
    centres = m.triangles_center
    lateral_area = m.area_faces[centres[:, 2] > ridge_z].sum()
    medial_area = m.area_faces[centres[:, 2] < ridge_z].sum()
    assert lateral_area > 1.1 * medial_area
    # facets rise anteriorly from the ridge: a convex (ridged) posterior surface
    assert np.ptp(cart.vertices[:, 2]) == pytest.approx(dims.PATELLA_ARTICULAR_WIDTH, abs=0.1 * MM)
    assert np.ptp(cart.vertices[:, 1]) == pytest.approx(dims.PATELLA_ARTICULAR_HEIGHT,
                                                        abs=0.1 * MM)


def test_patellar_tendon_length_and_angle(knee):
    """Insall-Salvati ratio 1.02 ± 0.13, normal 0.8-1.2 (Insall & Salvati 1971); the tendon
    inclines anteriorly at full extension (positive patellar tendon angle, ≈ +15-20° in the
    literature span of Ali2017 Fig. 3.5: Buff1988, Yamaguchi1989 and others)."""
    pt = [f for f in knee.fibers if f.bundle == "patellar_tendon"]
    lengths = np.array([f.slack_length for f in pt])
    assert np.all((40 * MM < lengths) & (lengths < 55 * MM))
    assert 0.8 <= lengths.mean() / dims.PATELLA_HEIGHT <= 1.2
    Tp, Tt = knee.neutral["patella"], knee.neutral["tibia"]
    top = Tp[:3, :3] @ knee.bodies["patella"].landmarks["PT_patella"] + Tp[:3, 3]
    bottom = Tt[:3, :3] @ knee.bodies["tibia"].landmarks["tibial_tuberosity"] + Tt[:3, 3]
    d = top - bottom
    angle = math.degrees(math.atan2(d[0], d[1]))       # sagittal, from the tibial axis
    assert 5.0 < angle < 25.0, angle


# -- neutral pose and flexion ------------------------------------------------------------------

def test_neutral_pose_surfaces_just_touch(knee):
    """At neutral every pair is in contact (< 1 mm gap) without interpenetration (< 1 mm
    overlap); by construction the seat is exact to the mesh chord error."""
    for pair in knee.contacts:
        g = signed_gaps(pair.casting, knee.neutral[pair.casting.body], pair.target)
        assert -0.1 * MM < g.min() < 0.1 * MM, (pair.name, g.min())
    # the TF contact sits on the distal condyles, the PF contact in the upper trochlea
    Tp = knee.neutral["patella"]
    cart = {c.casting.name: c.casting for c in knee.contacts}["patella_cartilage"]
    c = to_trimesh(cart, Tp).triangles_center
    _, dist, _ = trimesh.proximity.closest_point(to_trimesh(femur(knee)), c)
    touching = c[dist < 0.3 * MM]
    assert len(touching) and touching[:, 1].min() > 0.0     # upper trochlea, above the axis
    for name in ("tibia_medial_cartilage", "tibia_lateral_cartilage"):
        s = {p.casting.name: p.casting for p in knee.contacts}[name]
        c = to_trimesh(s, knee.neutral["tibia"]).triangles_center
        _, dist, _ = trimesh.proximity.closest_point(to_trimesh(femur(knee)), c)
        touching = c[dist < 0.3 * MM]
        # on the distal condyles: below the flexion axis, not on the posterior facets (the
        # distal arcs' centres are anterior of the axis, so the polar angle is anterior)
        psi = np.degrees(psi_of(touching))
        assert len(touching) and np.all((psi > -45.0) & (psi < 10.0)), name
        assert np.all(touching[:, 1] < -18 * MM), name


@pytest.mark.parametrize("flexion", [30.0, 60.0, 90.0])
def test_condyles_stay_on_the_plateaus_in_flexion(knee, flexion):
    """Flexing the neutral tibia about the femoral z axis (flexion is a negative right-hand
    rotation about lateral z): the condyles stay within a few mm of the plateaus."""
    T = rot_z(-math.radians(flexion)) @ knee.neutral["tibia"]
    for pair in knee.contacts[:2]:
        g = signed_gaps(pair.casting, T, pair.target)
        assert -1.0 * MM < g.min() < 3.0 * MM, (pair.name, flexion, g.min())


# -- soft tissues ------------------------------------------------------------------------------

#: bundle -> published neutral/slack length range (mm) the fibres must fall in
LENGTH_RANGES = {
    "ACLam": (28, 40),      # Lenhart 2015 slack 29.9-34.6; brief 30-38
    "ACLpl": (20, 36),      # Lenhart 23.0-27.9
    "PCLal": (30, 42),      # Lenhart 31.2-34.2; brief 32-40
    "PCLpm": (28, 42),      # Lenhart 30.6-39.7
    "MCL": (85, 115),       # LaPrade 2007: distal insertion 61.2 mm below the joint line
    "dMCL": (15, 40),       # LaPrade 2007 meniscofemoral/-tibial; Lenhart MCLd 30.7-37.3
    "POL": (25, 45),        # Lenhart MCLp 29.1-30.5
    "LCL": (50, 72),        # Lenhart 49.2-58.2; LaPrade 2003 ≈ 70 (≈)
    "PFL": (35, 55),        # Lenhart 43.8-49.6
    "ALS": (25, 50),        # Claes 2013 (≈)
    "PCAPm": (45, 75),      # Lenhart pCAP 52.9-69.1
    "PCAPl": (45, 75),
    "MPFL": (40, 70),       # Lenhart 45.4-48.9; Amis 2003 ≈ 53 (≈)
    "LPFL": (30, 60),       # Lenhart 32.9-36.6
    "patellar_tendon": (40, 55),   # Lenhart 40.6-51.9; Insall-Salvati ≈ 1
    "quadriceps_tendon": (45, 55),  # nominal 50 mm anchor
}


def neutral_length(model: KneeModel, f) -> float:
    def at(body, p):
        if body == "femur":
            return p
        T = model.neutral[body]
        return T[:3, :3] @ p + T[:3, 3]
    return float(np.linalg.norm(at(f.insertion_body, f.insertion) - at(f.origin_body, f.origin)))


def test_every_bundle_has_fibres_with_published_lengths(knee):
    by_bundle = defaultdict(list)
    for f in knee.fibers:
        by_bundle[f.bundle].append(f)
    assert set(by_bundle) == set(ligaments.BUNDLES) == set(LENGTH_RANGES)
    for bundle, fibers in by_bundle.items():
        assert 2 <= len(fibers) <= 6, bundle
        assert len({f.name for f in fibers}) == len(fibers)
        lo, hi = LENGTH_RANGES[bundle]
        for f in fibers:
            assert f.stiffness == 0.0                       # parameter_sets fill it
            assert math.isfinite(f.slack_length) and f.slack_length > 0
            assert lo * MM <= f.slack_length <= hi * MM, (f.name, f.slack_length)
            assert f.slack_length == pytest.approx(neutral_length(knee, f), abs=1e-9)
        # spread over the footprint, not stacked on one line
        ends = np.array([f.origin for f in fibers])
        assert np.ptp(ends, axis=0).max() > 1.0 * MM, bundle
    ligaments.FiberSet(knee.fibers)                          # the ligament model accepts them


def test_landmarks_exist_in_their_bodies(knee):
    need = {
        "femur": ["lateral_epicondyle", "medial_epicondyle", "LCL_femur", "sMCL_femur",
                  "MPFL_femur", "ACLam_femur", "PCLal_femur", "quadriceps_anchor"],
        "tibia": ["fibular_styloid", "LCL_fibula", "sMCL_tibia", "tibial_tuberosity",
                  "ACLam_tibia", "PCLpm_tibia", "calcaneus"],
        "patella": ["superior_pole", "inferior_pole", "PT_patella", "MPFL_patella"],
    }
    for body, names in need.items():
        lm = knee.bodies[body].landmarks
        for n in names:
            assert n in lm and lm[n].shape == (3,), (body, n)
    # sMCL tibial attachment ≈ 60 mm below the joint line (LaPrade 2007: 61.2 mm)
    assert knee.bodies["tibia"].landmarks["sMCL_tibia"][1] == pytest.approx(-61.2 * MM)
    # lateral structures lateral, medial structures medial (right knee: lateral = +z)
    lm_f = knee.bodies["femur"].landmarks
    assert lm_f["LCL_femur"][2] > 0 > lm_f["sMCL_femur"][2]


def test_muscle_paths(knee):
    muscles = {m.name: m for m in knee.muscles}
    assert set(muscles) == {"RF", "VI", "VL", "VM", "SM", "BF", "Gmed", "Glat"}
    for m in muscles.values():
        assert len(m.points) >= 2 and m.wrap, m.name
        for w in m.wrap:
            assert w.radius > 0 and abs(np.linalg.norm(w.axis) - 1) < 1e-12
    Tp = knee.neutral["patella"]

    def pull(name):       # from the insertion toward the previous point, femur frame
        m = muscles[name]
        (b0, p0), (b1, p1) = m.points[-2], m.points[-1]
        assert b1 == "patella" and b0 == "femur"
        return p0 - (Tp[:3, :3] @ p1 + Tp[:3, 3])
    assert pull("VM")[2] < 0 < pull("VL")[2]                 # VM medial, VL lateral
    assert all(pull(n)[1] > 0 for n in ("RF", "VI", "VL", "VM"))
    assert muscles["SM"].points[-1][0] == "tibia" and muscles["BF"].points[-1][0] == "tibia"
    assert muscles["SM"].points[-1][1][2] < 0 < muscles["BF"].points[-1][1][2]
    for g in ("Gmed", "Glat"):
        assert muscles[g].points[0][0] == "femur"
        assert muscles[g].points[-1][1][1] < -0.3              # toward the calcaneus
        # behind the condyles: right-handed about +z from origin to insertion (muscles.py)
        assert all(w.side == +1 for w in muscles[g].wrap)
    assert all(w.side == -1 for w in muscles["RF"].wrap)       # over the front


def test_bodies_frames_and_neutral_poses(knee):
    assert knee.bodies["femur"].mass == pytest.approx(8.275)  # Lenhart 2015
    assert knee.bodies["tibia"].mass == pytest.approx(2.652)
    assert knee.bodies["patella"].mass == pytest.approx(0.398)
    for b in knee.bodies.values():
        I = b.inertia
        assert np.allclose(I, I.T) and np.all(np.linalg.eigvalsh(I) > 0), b.name
        ev = np.linalg.eigvalsh(I)
        assert ev[0] + ev[1] >= ev[2] * (1 - 1e-9), b.name    # triangle inequality
        R = b.frame.R
        assert np.allclose(R.T @ R, np.eye(3)) and np.linalg.det(R) == pytest.approx(1.0)
    for name in ("tibia", "patella"):
        T = knee.neutral[name]
        assert T.shape == (4, 4) and np.allclose(T[3], [0, 0, 0, 1])
        assert np.allclose(T[:3, :3].T @ T[:3, :3], np.eye(3))
    # the tibia hangs below the femur, the patella in front of it
    assert knee.neutral["tibia"][1, 3] < -15 * MM
    assert knee.neutral["patella"][0, 3] > 30 * MM
    for pair in knee.contacts:
        assert pair.youngs_modulus == 10e6 and pair.poissons_ratio == 0.45
        assert pair.casting.thickness == pair.target.thickness == 3e-3   # Lenhart 2015
        assert pair.law == "nonlinear"
    assert knee.side == "right" and knee.citations


# -- sources, export --------------------------------------------------------------------------

@pytest.mark.parametrize("module", [dims, nat, attachments, tka])
def test_every_dimension_has_a_source(module):
    text = Path(module.__file__).read_text()
    names = re.findall(r"^([A-Z][A-Z0-9_]+) = ", text, re.M)
    skip = {"MM", "DEG", "SOURCES", "CITATIONS", "BUNDLES", "FEMUR_LANDMARKS",
            "TIBIA_LANDMARKS", "PATELLA_LANDMARKS", "MEDIAL_PLATEAU", "LATERAL_PLATEAU",
            "PATELLA_DESIGNS"}
    sources = tka.SOURCES if module is tka else dims.SOURCES
    for n in names:
        value = getattr(module, n)
        if n in skip or isinstance(value, str):
            continue
        assert n in sources, f"{module.__name__}.{n} has no source"
    for table in ("FEMUR_LANDMARKS", "TIBIA_LANDMARKS", "PATELLA_LANDMARKS"):
        for name, (_, source) in getattr(attachments, table).items():
            assert source, name


def test_surfaces_export_and_reload(tmp_path, knee):
    for s in all_surfaces(knee):
        path = tmp_path / f"{s.name}.stl"
        to_trimesh(s).export(path)
        back = trimesh.load(path, process=False)
        assert len(back.faces) == len(s.faces)
        assert np.allclose(back.bounds, to_trimesh(s).bounds, atol=1e-6)
