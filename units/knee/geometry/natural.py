"""The embedded default natural right knee, generated in code from published dimensions.

Frames (``model.py``): right knee in full extension, x anterior, y superior, z lateral, SI.

- Femur: origin on the flexion axis midway between the centres of the two posterior
  condylar circles (the "geometric centre axis": the posterior condyles are nearly spheres
  whose centres define the flexion axis, Monk et al. 2014), z lateral along that axis.
- Tibia: origin at the centre of the two plateaus (between the intercondylar eminences, on
  the plateau level), y along the long axis, identity orientation to the femur at neutral.
- Patella: origin at the centre of the bone's bounding box (width x height x thickness).

The femoral cartilage is one open sheet over both condyles and the trochlea, swept along a
sagittal reference curve (``femur_shape.py``); the tibial plateaus are height fields seated
on the condyles; the patella (``patella_shape.py``) is seated on the trochlea at the height
its tendon sets.

Every dimension is a named constant in ``natural_dimensions.py``, with its source in its
``SOURCES``; the ligament and muscle attachments, and the fibres and muscle paths built from
them, are in ``natural_attachments.py``.

Bodies carry whole-segment masses from Lenhart et al. (2015) (femur 8.275 kg, tibia 2.652 kg,
patella 0.398 kg) with de Leva (1996) centre-of-mass positions and radii of gyration. The
dissertation's rig specimens are cut ~20 cm from the joint line (Ali 2017, Ch3.3.1): a unit
modelling the rig should override ``Body.mass``, ``com`` and ``inertia`` (see
``segment_inertia`` for the formula); the geometry does not depend on them.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..model import Body, ContactPair, Frame, KneeModel, Surface
from .femur_shape import CondyleSpec, FemurSpec, TrochleaSpec, condyle_contact, femur_sheet
from .meshes import heightfield_sheet, hull_mass_properties, sagitta, seat_heightfield, transform
from .natural_attachments import (FEMUR_LANDMARKS, PATELLA_LANDMARKS, TIBIA_LANDMARKS,
                                  build_fibers, build_muscles, direction, landmark_points)
from .natural_dimensions import (ALI, AMIS_MPFL, BALDWIN_HOUSE, BISCEVIC, CARTILAGE_POISSONS_RATIO,
                                 CARTILAGE_THICKNESS, CARTILAGE_YOUNGS_MODULUS, CLAES,
                                 CONDYLE_ANTERIOR_END, CONDYLE_POSTERIOR_END, DE_LEVA, EDWARDS,
                                 FACET_ROLL_OFF_RADIUS, FARAHMAND, FEMUR_MASS, FLEXION_FACET_RADIUS,
                                 FRONTAL_RADIUS, GROOVE_FLOOR_RADIUS, HADDAD, HASHEMI, INSALL,
                                 IRANPOUR_GROOVE, IRANPOUR_PATELLA, JBME_2024, KAPUR, KOREAN_CT,
                                 LAPRADE_LATERAL, LAPRADE_MEDIAL, LATERAL_CONDYLE_WIDTH,
                                 LATERAL_CONTACT_ANTERIOR_OFFSET, LATERAL_EXTENSION_FACET_RADIUS,
                                 LATERAL_FACET_TRANSITION, LATERAL_FACET_WIDTH, LATERAL_PLATEAU_AP,
                                 LATERAL_PLATEAU_CORONAL_RADIUS, LATERAL_PLATEAU_ML,
                                 LATERAL_PLATEAU_SAGITTAL_RADIUS, LATERAL_TIBIAL_SLOPE, LENHART,
                                 MALGHEM, MEDIAL_CONDYLE_WIDTH, MEDIAL_CONTACT_ANTERIOR_OFFSET,
                                 MEDIAL_EXTENSION_FACET_RADIUS, MEDIAL_FACET_TRANSITION,
                                 MEDIAL_FACET_WIDTH, MEDIAL_PLATEAU_AP,
                                 MEDIAL_PLATEAU_CORONAL_RADIUS, MEDIAL_PLATEAU_ML,
                                 MEDIAL_PLATEAU_SAGITTAL_RADIUS, MEDIAL_TIBIAL_SLOPE, MENSCH,
                                 MERCHANT, MM, MONK, MURLIMANJU, NOTCH_WIDTH, NUNO,
                                 PATELLAR_TENDON_LENGTH, PATELLA_MASS, PATELLA_THICKNESS_ABSTRACT,
                                 PETERSEN, QUADRICEPS_DIRECTIONS, QUADRICEPS_PCSA_SHARES,
                                 QUADRICEPS_TENDON_FREE_LENGTH, SHANK_COM_FROM_KNEE, SHANK_GYRATION,
                                 SHANK_LENGTH, SHIH, SULCUS_ANGLE, TERZIDIS, THIGH_COM_FROM_HIP,
                                 THIGH_GYRATION, THIGH_LENGTH, TIBIA_MASS, TROCHLEAR_GROOVE_CENTRE,
                                 TROCHLEAR_GROOVE_RADIUS, TROCHLEAR_OUTLET, TROCHLEA_DISTAL_FADE,
                                 TROCHLEA_LATERAL_EXTENT, TROCHLEA_MEDIAL_EXTENT, TROCHLEA_TOP,
                                 TT_TG_DISTANCE, TUBEROSITY_ANTERIOR, TUBEROSITY_BELOW_PLATEAU)
from .patella_shape import PatellaSpec, patella_bone_points, patella_sheet


def natural_femur_spec() -> FemurSpec:
    half_notch = 0.5 * NOTCH_WIDTH
    z_med = -(half_notch + 0.5 * MEDIAL_CONDYLE_WIDTH)
    z_lat = half_notch + 0.5 * LATERAL_CONDYLE_WIDTH
    # origin midway between the posterior sphere centres (the flexion axis midpoint)
    shift = 0.5 * (z_med + z_lat)
    z_med, z_lat, z_notch = z_med - shift, z_lat - shift, -shift
    medial = CondyleSpec("medial", z_med, MEDIAL_CONDYLE_WIDTH,
                         (FLEXION_FACET_RADIUS, MEDIAL_EXTENSION_FACET_RADIUS),
                         (MEDIAL_FACET_TRANSITION,), (0.0, 0.0), FRONTAL_RADIUS,
                         CONDYLE_ANTERIOR_END, CONDYLE_POSTERIOR_END)
    lateral = CondyleSpec("lateral", z_lat, LATERAL_CONDYLE_WIDTH,
                          (FLEXION_FACET_RADIUS, LATERAL_EXTENSION_FACET_RADIUS),
                          (LATERAL_FACET_TRANSITION,), (0.0, 0.0), FRONTAL_RADIUS,
                          CONDYLE_ANTERIOR_END, CONDYLE_POSTERIOR_END)
    # groove midway between the epicondyles (GROOVE_Z_FRACTION): their midpoint is the notch
    # centre to within the ≈ 0.5 mm asymmetry of the condyle widths
    trochlea = TrochleaSpec(z_notch, TROCHLEAR_GROOVE_RADIUS, TROCHLEAR_GROOVE_CENTRE,
                            TROCHLEA_TOP, TROCHLEAR_OUTLET, SULCUS_ANGLE, LATERAL_FACET_WIDTH,
                            MEDIAL_FACET_WIDTH, GROOVE_FLOOR_RADIUS, FACET_ROLL_OFF_RADIUS,
                            TROCHLEA_DISTAL_FADE, TROCHLEA_MEDIAL_EXTENT,
                            TROCHLEA_LATERAL_EXTENT)
    return FemurSpec((medial, lateral), trochlea)


@dataclass(frozen=True)
class PlateauSpec:
    name: str
    ap: float
    ml: float
    slope: float                 # posterior slope: the surface rises anteriorly
    sagittal_radius: float
    sagittal_sign: float         # +1 concave (medial), -1 convex (lateral)
    coronal_radius: float
    contact_offset: float        # femoral contact lies this far anterior of the centre

    def height(self, dx: np.ndarray, dz: np.ndarray) -> np.ndarray:
        return (math.tan(self.slope) * dx
                + self.sagittal_sign * sagitta(dx, self.sagittal_radius)
                + sagitta(dz, self.coronal_radius))


MEDIAL_PLATEAU = PlateauSpec("medial", MEDIAL_PLATEAU_AP, MEDIAL_PLATEAU_ML, MEDIAL_TIBIAL_SLOPE,
                             MEDIAL_PLATEAU_SAGITTAL_RADIUS, +1.0, MEDIAL_PLATEAU_CORONAL_RADIUS,
                             MEDIAL_CONTACT_ANTERIOR_OFFSET)
LATERAL_PLATEAU = PlateauSpec("lateral", LATERAL_PLATEAU_AP, LATERAL_PLATEAU_ML,
                              LATERAL_TIBIAL_SLOPE, LATERAL_PLATEAU_SAGITTAL_RADIUS, -1.0,
                              LATERAL_PLATEAU_CORONAL_RADIUS, LATERAL_CONTACT_ANTERIOR_OFFSET)


@dataclass
class NaturalParts:
    """Everything both the natural and the TKA knee share, plus the natural surfaces."""
    femur_spec: FemurSpec
    patella_spec: PatellaSpec
    femur_fine: np.ndarray                 # dense femoral cartilage vertices (placement)
    surfaces: dict[str, Surface]
    T_tibia: np.ndarray                    # neutral tibia pose in the femur frame (4x4)
    T_patella: np.ndarray
    landmarks: dict[str, dict[str, np.ndarray]]
    patella_bone: np.ndarray               # sample points of the patella proxy


def build_natural_parts(resolution: float) -> NaturalParts:
    fspec = natural_femur_spec()
    Vf, Ff = femur_sheet(fspec, resolution)
    # placement uses a denser sampling of the same sheet so the seat is exact to ~µm
    fine = femur_sheet(fspec, min(resolution, 0.4 * MM))[0]
    femur = Surface("femur_cartilage", "femur", Vf, Ff, CARTILAGE_THICKNESS,
                    source=f"parametric: condyles {MONK}; {JBME_2024}; {BISCEVIC}; {NUNO}; "
                           f"trochlea {IRANPOUR_GROOVE}; {MERCHANT}")

    # -- tibia: plateaus seated on the condyles at identity orientation ------------------
    centres = []
    for c, ps in zip(fspec.condyles, (MEDIAL_PLATEAU, LATERAL_PLATEAU)):
        x_contact = condyle_contact(c, ps.slope)[0]
        x0, z0 = x_contact - ps.contact_offset, c.z
        y0 = seat_heightfield(fine, ps.height, (x0, z0), (0.5 * ps.ap, 0.5 * ps.ml),
                               (0, 2, 1), -1.0)
        centres.append(np.array([x0, y0, z0]))
    p_tibia = 0.5 * (centres[0] + centres[1])
    T_tibia = transform(np.eye(3), p_tibia)
    surfaces = {"femur_cartilage": femur}
    for ps, c0 in zip((MEDIAL_PLATEAU, LATERAL_PLATEAU), centres):
        local = c0 - p_tibia

        def h(dx, dz, ps=ps, local=local):
            return local[1] + ps.height(dx, dz)

        V, F = heightfield_sheet(0.5 * ps.ap, 0.5 * ps.ml, resolution, h, (0, 2, 1),
                                 np.array([0.0, 1.0, 0.0]))
        V[:, 0] += local[0]
        V[:, 2] += local[2]
        name = f"tibia_{ps.name}_cartilage"
        surfaces[name] = Surface(name, "tibia", V, F, CARTILAGE_THICKNESS,
                                 source=f"parametric plateau: {HADDAD}; {HASHEMI}; "
                                        f"{MURLIMANJU}; {MENSCH}")

    # -- landmarks --------------------------------------------------------------------------
    pspec = PatellaSpec()
    lm_f = landmark_points(FEMUR_LANDMARKS)
    lm_t = landmark_points(TIBIA_LANDMARKS)
    lm_p = landmark_points(PATELLA_LANDMARKS)
    z_groove = fspec.trochlea.z
    # derived landmarks: tibial_tuberosity (TT-TG from the groove), QT_patella and
    # quadriceps_anchor (below), all from named constants
    lm_t["tibial_tuberosity"] = np.array([TUBEROSITY_ANTERIOR, -TUBEROSITY_BELOW_PLATEAU,
                                          z_groove + TT_TG_DISTANCE - p_tibia[2]])

    # -- patella: ridge over the groove, seated on the trochlea, height from the tendon ------
    Vp, Fp = patella_sheet(pspec, resolution)
    z_p = z_groove - pspec.ridge_z
    tub = p_tibia + lm_t["tibial_tuberosity"]
    pt = lm_p["PT_patella"]
    x_p, y_p = 0.0, 0.0
    for _ in range(4):
        dx = (x_p + pt[0]) - tub[0]
        dz = (z_p + pt[2]) - tub[2]
        y_p = tub[1] + math.sqrt(PATELLAR_TENDON_LENGTH ** 2 - dx * dx - dz * dz) - pt[1]
        rel = fine - np.array([0.0, y_p, z_p])
        yc = pspec.articular_centre_y
        # patella surface must lie anterior of the femur: x_p = max(x_femur - x_patella)
        x_p = seat_heightfield(rel, lambda u, v: pspec.surface_x(u + yc, v), (yc, 0.0),
                                (0.5 * pspec.articular_height, 0.5 * pspec.articular_width),
                                (1, 2, 0), +1.0)
    T_patella = transform(np.eye(3), np.array([x_p, y_p, z_p]))
    surfaces["patella_cartilage"] = Surface(
        "patella_cartilage", "patella", Vp, Fp, CARTILAGE_THICKNESS,
        source=f"parametric: {IRANPOUR_PATELLA}; {PATELLA_THICKNESS_ABSTRACT}")

    # quadriceps anchor: along the head-weighted resultant from the superior pole
    w = QUADRICEPS_PCSA_SHARES
    u = sum(w[k] * direction(*QUADRICEPS_DIRECTIONS[k]) for k in w)
    u /= np.linalg.norm(u)
    qt_patella = lm_p["superior_pole"].copy()
    lm_p["QT_patella"] = qt_patella
    lm_f["quadriceps_anchor"] = (T_patella[:3, 3] + qt_patella
                                 + QUADRICEPS_TENDON_FREE_LENGTH * u)
    return NaturalParts(fspec, pspec, fine, surfaces, T_tibia, T_patella,
                        {"femur": lm_f, "tibia": lm_t, "patella": lm_p},
                        patella_bone_points(pspec, Vp))


def segment_inertia(mass: float, length: float, gyration: tuple[float, float, float]
                    ) -> np.ndarray:
    """Principal inertia (about the COM, body axes x, y, z) from radii of gyration given as
    fractions of the segment length (de Leva 1996): I = m (r L)^2."""
    return np.diag([mass * (g * length) ** 2 for g in gyration])


def build_bodies(parts: NaturalParts) -> dict[str, Body]:
    lm = parts.landmarks
    hull, com_p, inertia_p = hull_mass_properties(parts.patella_bone, PATELLA_MASS)
    identity = Frame(np.eye(3), np.zeros(3))
    return {
        "femur": Body("femur", FEMUR_MASS, np.array([0.0, (1.0 - THIGH_COM_FROM_HIP)
                                                     * THIGH_LENGTH, 0.0]),
                      segment_inertia(FEMUR_MASS, THIGH_LENGTH, THIGH_GYRATION),
                      identity, dict(lm["femur"]),
                      source=f"mass {LENHART}; COM and inertia {DE_LEVA}"),
        "tibia": Body("tibia", TIBIA_MASS, np.array([0.0, -SHANK_COM_FROM_KNEE * SHANK_LENGTH,
                                                     0.0]),
                      segment_inertia(TIBIA_MASS, SHANK_LENGTH, SHANK_GYRATION),
                      Frame(np.eye(3), np.zeros(3)), dict(lm["tibia"]),
                      source=f"mass {LENHART}; COM and inertia {DE_LEVA}"),
        "patella": Body("patella", PATELLA_MASS, com_p, inertia_p,
                        Frame(np.eye(3), np.zeros(3)), dict(lm["patella"]),
                        meshes={"patella_bone": Surface("patella_bone", "patella",
                                                        np.asarray(hull.vertices),
                                                        np.asarray(hull.faces), 0.0,
                                                        source="convex bone proxy")},
                        source=f"mass {LENHART}; uniform solid of the bone proxy "
                               f"({IRANPOUR_PATELLA})"),
    }


def natural_knee(resolution: float = 1.5e-3) -> KneeModel:
    """The embedded default natural right knee (see the module docstring).

    ``resolution`` is the target triangle edge length (m) of every articular sheet. Returns a
    ``KneeModel`` with bodies femur/tibia/patella (masses, COM, inertia, identity anatomical
    frames, landmarks, the articular sheets and a patella bone proxy in ``meshes``); contact
    pairs tf_medial, tf_lateral (tibial plateau cartilage casting on the femoral cartilage)
    and pf (patellar cartilage casting on it), Lenhart 2015 cartilage (E 10 MPa, nu 0.45,
    3 mm per side, nonlinear law); 47 fibres in the 16 bundles of ``ligaments.BUNDLES``
    (stiffness 0, slack length = neutral length); muscle paths RF, VI, VL, VM, SM, BF, Gmed,
    Glat with wrap cylinders; ``neutral["tibia"]``, ``neutral["patella"]``: 4x4 poses in the
    femur frame (child -> femur) at full extension with the sheets just touching."""
    if not 0.2 * MM <= resolution <= 5.0 * MM:
        raise ValueError(f"resolution {resolution} m outside [0.2, 5] mm")
    parts = build_natural_parts(resolution)
    neutral = {"tibia": parts.T_tibia, "patella": parts.T_patella}
    s = parts.surfaces
    contact = dict(youngs_modulus=CARTILAGE_YOUNGS_MODULUS,
                   poissons_ratio=CARTILAGE_POISSONS_RATIO, law="nonlinear",
                   source=f"{LENHART}: E 10 MPa, nu 0.45, 3 mm per side")
    contacts = [
        ContactPair("tf_medial", s["tibia_medial_cartilage"], s["femur_cartilage"], **contact),
        ContactPair("tf_lateral", s["tibia_lateral_cartilage"], s["femur_cartilage"], **contact),
        ContactPair("pf", s["patella_cartilage"], s["femur_cartilage"], **contact),
    ]
    bodies = build_bodies(parts)
    bodies["femur"].meshes["femur_cartilage"] = s["femur_cartilage"]
    bodies["tibia"].meshes["tibia_medial_cartilage"] = s["tibia_medial_cartilage"]
    bodies["tibia"].meshes["tibia_lateral_cartilage"] = s["tibia_lateral_cartilage"]
    bodies["patella"].meshes["patella_cartilage"] = s["patella_cartilage"]
    return KneeModel(
        name="natural_default", bodies=bodies, contacts=contacts,
        fibers=build_fibers(parts.landmarks, neutral),
        muscles=build_muscles(parts.landmarks, neutral, parts.femur_spec),
        side="right", neutral=neutral, citations=CITATIONS)


CITATIONS: tuple[str, ...] = (
    ALI, LENHART, MONK, JBME_2024, BISCEVIC, NUNO, KAPUR, TERZIDIS, IRANPOUR_GROOVE, MERCHANT,
    SHIH, KOREAN_CT, MALGHEM, HADDAD, HASHEMI, MENSCH, MURLIMANJU, IRANPOUR_PATELLA,
    BALDWIN_HOUSE, PATELLA_THICKNESS_ABSTRACT, INSALL, DE_LEVA, FARAHMAND, LAPRADE_MEDIAL,
    LAPRADE_LATERAL, CLAES, PETERSEN, EDWARDS, AMIS_MPFL)
