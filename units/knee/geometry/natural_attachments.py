"""Where the natural knee's ligaments and muscles attach, and the fibres and muscle paths
built from that.

Attachments from published anatomy (the ``*_LANDMARKS`` tables, mm in each body's frame, each
entry with its source), spread over each footprint; a fibre's ``slack_length`` is its length
at the neutral pose (so a reference strain can be applied later: l0 = l_ref/(1 + ε_ref)), its
``stiffness`` 0.0 as a placeholder: the ligament parameter sets
(``units/knee/parameter_sets``) own stiffness and reference strain.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..model import Fiber, MusclePath, WrapCylinder, at_neutral
from .femur_shape import CondyleSpec, FemurSpec
from .natural_dimensions import (AMIS_MPFL, CLAES, DE_LEVA, EDWARDS, FARAHMAND, INSALL, KAPUR,
                                 LAPRADE_LATERAL, LAPRADE_MEDIAL, LENHART, MM, PETERSEN,
                                 QUADRICEPS_ANCHOR_DISTANCE, QUADRICEPS_DIRECTIONS,
                                 SHANK_LENGTH, TERZIDIS, THIGH_LENGTH, WRAP_ALLOWANCE)

#: femur-frame landmarks (mm) and their sources; "≈" = position judged from the description
FEMUR_LANDMARKS: dict[str, tuple[tuple[float, float, float], str]] = {
    "lateral_epicondyle": ((0.0, 3.0, 41.0), f"≈ on the flexion axis; epicondylar width 85 mm "
                           f"≈ between {KAPUR} (82.65 mm) and {TERZIDIS} (88.6 mm)"),
    "medial_epicondyle": ((0.0, 4.0, -44.0), "≈ as lateral_epicondyle"),
    "adductor_tubercle": ((-8.3, 16.6, -42.0), f"{LAPRADE_MEDIAL}: 12.6 mm proximal, 8.3 mm "
                          "posterior to the medial epicondyle (≈ as recalled)"),
    "LCL_femur": ((-3.1, 4.4, 40.0), f"{LAPRADE_LATERAL}: 1.4 mm proximal, 3.1 mm posterior to "
                  "the lateral epicondyle (≈ as recalled)"),
    "popliteus_femur": ((1.4, -4.5, 36.0), f"{LENHART}, lenhart2015.osim: mean of PFL1-5 "
                        f"relative to the flexion axis (x, y); {LAPRADE_LATERAL}: popliteus "
                        "attachment anterior-distal to the FCL, in the popliteal sulcus"),
    "ALS_femur": ((1.0, 3.0, 40.0), f"{CLAES}: lateral epicondyle prominence, slightly anterior "
                  "to the LCL origin (≈)"),
    "sMCL_femur": ((2.1, 12.2, -43.0), f"{LENHART}, lenhart2015.osim: mean of MCLs1-6 relative "
                   f"to the flexion axis (x, y); {LAPRADE_MEDIAL}: proximal to the medial "
                   "epicondyle"),
    "dMCL_femur": ((1.0, 1.7, -41.0), f"{LENHART}, lenhart2015.osim: mean of MCLd1-5 relative "
                   f"to the flexion axis (x, y); {LAPRADE_MEDIAL}: distal and deep to the sMCL"),
    "POL_femur": ((-14.7, 8.9, -41.0), f"{LAPRADE_MEDIAL}: 7.7 mm distal, 6.4 mm posterior to "
                  "the adductor tubercle (≈ as recalled); tight in extension, slack in flexion "
                  "(Lenhart's MCLp straight-line points lengthen 27% by 90°: they rely on a wrap "
                  "surface we do not model)"),
    "MPFL_femur": ((-8.8, 14.6, -43.0), f"{LAPRADE_MEDIAL}: 10.6 mm proximal, 8.8 mm "
                   f"posterior to the medial epicondyle (≈); {AMIS_MPFL}"),
    "LPFL_femur": ((4.0, 6.0, 41.0), "≈ lateral epicondyle, anterior-proximal (as the lPFL of "
                   "OpenSim-JAM's knee models)"),
    "ACLam_femur": ((0.0, 2.2, 12.0), f"{LENHART}, OpenSim-JAM lenhart2015.osim: mean of ACLam1-6 "
                    "relative to the flexion axis (x, y; z from this notch); near the axis, so "
                    f"the AM bundle is nearly isometric in flexion; {PETERSEN}: AM proximal in "
                    "extension"),
    "ACLpl_femur": ((-2.3, -2.3, 13.0), f"{LENHART}, lenhart2015.osim: mean of ACLpl1-6 "
                    f"relative to the flexion axis (x, y); {PETERSEN}: PL distal of AM"),
    "PCLal_femur": ((6.0, -5.0, -12.0), f"{EDWARDS}: lateral wall of the medial condyle, AL "
                    "bundle anterior-proximal (≈)"),
    "PCLpm_femur": ((4.0, -7.1, -14.0), f"{LENHART}, lenhart2015.osim: mean of PCLpm1-5 "
                    f"relative to the flexion axis (x, y); {EDWARDS}: PM distal of AL"),
    "PCAPm_femur": ((-16.0, 24.0, -22.0), "≈ posterior femur above the medial condylar "
                    "cartilage (capsular attachment)"),
    "PCAPl_femur": ((-16.0, 24.0, 22.0), "≈ as PCAPm, lateral"),
    "Gmed_origin": ((-20.0, 25.0, -28.0), f"≈ {LAPRADE_MEDIAL}: medial gastrocnemius tendon at "
                    "the gastrocnemius tubercle, posterior-proximal medial condyle"),
    "Glat_origin": ((-17.0, 15.0, 33.0), f"≈ {LAPRADE_LATERAL}: lateral gastrocnemius tendon "
                    "on the supracondylar process, posterior to the FCL attachment"),
    "hip_centre": ((0.0, THIGH_LENGTH / MM, 0.0), f"on the mechanical (y) axis, thigh length "
                   f"from {DE_LEVA} (≈)"),
    "ischial_tuberosity": ((-50.0, 370.0, -30.0), "≈ hamstring origin relative to the hip "
                           "centre (posterior, inferior, medial)"),
}

#: tibia-frame landmarks (mm)
TIBIA_LANDMARKS: dict[str, tuple[tuple[float, float, float], str]] = {
    "medial_eminence": ((1.0, 8.0, -5.0), "≈ medial intercondylar tubercle"),
    "lateral_eminence": ((-1.0, 7.0, 5.0), "≈ lateral intercondylar tubercle"),
    "ACLam_tibia": ((10.0, -1.0, -3.0), f"{PETERSEN}: AM anteromedial in the tibial footprint, "
                    "footprint centre ≈ 40% of the AP depth from anterior (≈)"),
    "ACLpl_tibia": ((4.0, -1.0, 2.0), f"{PETERSEN}: PL posterolateral in the footprint (≈)"),
    "PCLal_tibia": ((-19.0, -8.0, 1.0), f"{EDWARDS}: posterior intercondylar fossa, AL "
                    "proximal-lateral (≈)"),
    "PCLpm_tibia": ((-22.0, -14.0, -2.0), f"{EDWARDS}: PM distal-medial (≈)"),
    "sMCL_tibia": ((5.0, -61.2, -26.0), f"{LAPRADE_MEDIAL}: distal attachment 61.2 mm distal "
                   "to the joint line (≈ as recalled), anteromedial tibia"),
    "sMCL_tibia_proximal": ((-2.0, -12.2, -36.0), f"{LAPRADE_MEDIAL}: proximal tibial "
                            "attachment 12.2 mm distal to the joint line (≈)"),
    "dMCL_tibia": ((0.0, -4.0, -38.0), f"{LAPRADE_MEDIAL}: meniscotibial part 3.2 mm distal to "
                   "the medial articular margin (≈)"),
    "POL_tibia": ((-18.0, -6.0, -33.0), f"≈ {LAPRADE_MEDIAL}: central arm, posteromedial tibia"),
    "fibular_styloid": ((-24.0, -10.0, 38.0), "≈ tip ≈ 10 mm below the lateral joint line, "
                        "posterolateral"),
    "LCL_fibula": ((-17.0, -38.4, 42.0), f"{LAPRADE_LATERAL}: 28.4 mm distal to the styloid "
                   "tip, 8.2 mm posterior to the fibular head's anterior margin (≈ as recalled)"),
    "PFL_fibula": ((-25.0, -12.8, 37.0), f"{LAPRADE_LATERAL}: posteromedial styloid, 2.8 mm "
                   "distal to its tip (≈ as recalled)"),
    "gerdy_tubercle": ((14.0, -14.0, 30.0), "≈ anterolateral tibia"),
    "ALS_tibia": ((-2.0, -6.0, 38.0), f"{CLAES}: midway between Gerdy's tubercle and the "
                  "fibular head, 4-7 mm below the lateral plateau (≈)"),
    "PCAPm_tibia": ((-24.0, -10.0, -20.0), "≈ posterior tibial margin below the medial plateau"),
    "PCAPl_tibia": ((-24.0, -10.0, 20.0), "≈ as PCAPm, lateral"),
    "SM_insertion": ((-18.0, -12.0, -28.0), f"≈ {LAPRADE_MEDIAL}: semimembranosus direct arm, "
                     "posteromedial tibia"),
    "BF_insertion": ((-20.0, -20.0, 42.0), f"≈ {LAPRADE_LATERAL}: biceps femoris on the "
                     "lateral fibular head"),
    "calcaneus": ((-45.0, -SHANK_LENGTH / MM, 0.0), "≈ Achilles insertion with the ankle at "
                  f"neutral: shank length from {DE_LEVA}, 45 mm posterior (≈)"),
}

#: patella-frame landmarks (mm)
PATELLA_LANDMARKS: dict[str, tuple[tuple[float, float, float], str]] = {
    "superior_pole": ((2.0, 25.0, 0.0), "bone proxy superior border (PATELLA_HEIGHT)"),
    "inferior_pole": ((0.0, -25.0, 0.0), "bone proxy apex (PATELLA_HEIGHT)"),
    "PT_patella": ((-1.0, -23.0, 0.0), "≈ patellar tendon origin on the apex and its posterior "
                   "surface"),
    "RF_insertion": ((6.0, 24.0, 0.0), "≈ superficial layer, superior border"),
    "VI_insertion": ((-2.0, 24.0, 0.0), "≈ deep layer, superior border"),
    "VL_insertion": ((2.0, 21.0, 14.0), f"≈ superolateral border ({FARAHMAND})"),
    "VM_insertion": ((2.0, 19.0, -15.0), f"≈ superomedial border ({FARAHMAND})"),
    "MPFL_patella": ((1.0, 8.0, -22.0), f"{AMIS_MPFL}: upper two-thirds of the medial border "
                     "(≈)"),
    "LPFL_patella": ((1.0, 5.0, 22.0), "≈ lateral border"),
}


@dataclass(frozen=True)
class BundleSpec:
    """One bundle: fibre ends spread along a footprint axis at each end (fibre k joins the
    k-th point of each spread, so fibres run parallel)."""
    bundle: str
    origin_body: str
    origin: str
    insertion_body: str
    insertion: str
    n: int
    origin_spread: tuple[float, float, float]       # half-extent vector (mm)
    insertion_spread: tuple[float, float, float]
    source: str


#: Bundle names are those of the ligament model (``units/knee/ligaments.BUNDLES``).
BUNDLES: tuple[BundleSpec, ...] = (
    BundleSpec("ACLam", "femur", "ACLam_femur", "tibia", "ACLam_tibia", 3,
               (-2.5, 2.5, 0.0), (3.0, 0.0, -1.0), PETERSEN),
    BundleSpec("ACLpl", "femur", "ACLpl_femur", "tibia", "ACLpl_tibia", 3,
               (-2.0, 2.0, 0.0), (2.5, 0.0, 1.0), PETERSEN),
    BundleSpec("PCLal", "femur", "PCLal_femur", "tibia", "PCLal_tibia", 3,
               (3.0, 2.0, 0.0), (0.0, -2.0, 3.0), EDWARDS),
    BundleSpec("PCLpm", "femur", "PCLpm_femur", "tibia", "PCLpm_tibia", 3,
               (2.5, 2.5, 0.0), (0.0, -2.0, 3.0), EDWARDS),
    BundleSpec("MCL", "femur", "sMCL_femur", "tibia", "sMCL_tibia", 4,
               (5.0, 0.0, 0.0), (6.0, 0.0, 0.0), LAPRADE_MEDIAL),
    BundleSpec("dMCL", "femur", "dMCL_femur", "tibia", "dMCL_tibia", 3,
               (5.0, 0.0, 0.0), (6.0, 0.0, 0.0), LAPRADE_MEDIAL),
    BundleSpec("POL", "femur", "POL_femur", "tibia", "POL_tibia", 3,
               (2.0, 2.0, 0.0), (4.0, 0.0, 2.0), LAPRADE_MEDIAL),
    BundleSpec("LCL", "femur", "LCL_femur", "tibia", "LCL_fibula", 2,
               (2.0, 2.0, 0.0), (2.0, 0.0, 0.0), LAPRADE_LATERAL),
    BundleSpec("PFL", "femur", "popliteus_femur", "tibia", "PFL_fibula", 2,
               (2.0, 0.0, 0.0), (1.5, 0.0, 1.5), LAPRADE_LATERAL),
    BundleSpec("ALS", "femur", "ALS_femur", "tibia", "ALS_tibia", 2,
               (2.0, 0.0, 0.0), (3.0, 0.0, 0.0), CLAES),
    BundleSpec("PCAPm", "femur", "PCAPm_femur", "tibia", "PCAPm_tibia", 3,
               (0.0, 0.0, 6.0), (0.0, 0.0, 6.0), "≈ posterior capsule, medial half"),
    BundleSpec("PCAPl", "femur", "PCAPl_femur", "tibia", "PCAPl_tibia", 3,
               (0.0, 0.0, 6.0), (0.0, 0.0, 6.0), "≈ posterior capsule, lateral half"),
    BundleSpec("MPFL", "femur", "MPFL_femur", "patella", "MPFL_patella", 3,
               (2.0, 3.0, 0.0), (0.0, 6.0, 0.0), AMIS_MPFL),
    BundleSpec("LPFL", "femur", "LPFL_femur", "patella", "LPFL_patella", 3,
               (2.0, 3.0, 0.0), (0.0, 5.0, 0.0), "≈ lateral patellofemoral ligament"),
    BundleSpec("patellar_tendon", "patella", "PT_patella", "tibia", "tibial_tuberosity", 4,
               (0.0, 0.0, 11.0), (0.0, 0.0, 8.0), INSALL),
    BundleSpec("quadriceps_tendon", "femur", "quadriceps_anchor", "patella", "QT_patella", 3,
               (0.0, 0.0, 10.0), (0.0, 0.0, 10.0),
               "≈ nominal: femoral end 50 mm proximal along the quadriceps resultant"),
)


def direction(frontal: float, sagittal: float) -> np.ndarray:
    d = np.array([math.tan(sagittal), 1.0, math.tan(frontal)])
    return d / np.linalg.norm(d)


def landmark_points(table: dict[str, tuple[tuple[float, float, float], str]]
                    ) -> dict[str, np.ndarray]:
    return {k: np.asarray(v[0], dtype=float) * MM for k, v in table.items()}




def _perpendicular(v: np.ndarray, d: np.ndarray, neutral: dict[str, np.ndarray],
                  body: str) -> np.ndarray:
    """Body-frame vector v with its component along the femur-frame direction d removed."""
    R = np.eye(3) if body == "femur" else neutral[body][:3, :3]
    vf = R @ v
    return R.T @ (vf - (vf @ d) * d)


def build_fibers(landmarks: dict[str, dict[str, np.ndarray]],
                 neutral: dict[str, np.ndarray],
                 exclude: tuple[str, ...] = ()) -> list[Fiber]:
    """Fibres of every bundle, spread over the footprints; slack length = neutral length."""
    fibers = []
    for b in BUNDLES:
        if b.bundle in exclude:
            continue
        o0 = landmarks[b.origin_body][b.origin]
        i0 = landmarks[b.insertion_body][b.insertion]
        # spread each footprint perpendicular to the bundle's central line (at neutral), so
        # the fibres of a bundle have nearly equal neutral lengths, as parallel fibres do
        d = at_neutral(b.insertion_body, i0, neutral) - at_neutral(b.origin_body, o0, neutral)
        d /= np.linalg.norm(d)
        so, si = (_perpendicular(np.asarray(v) * MM, d, neutral, body)
                  for v, body in ((b.origin_spread, b.origin_body),
                                  (b.insertion_spread, b.insertion_body)))
        ks = np.linspace(-1.0, 1.0, b.n) if b.n > 1 else np.zeros(1)
        for idx, k in enumerate(ks, start=1):
            o = o0 + k * so
            i = i0 + k * si
            length = float(np.linalg.norm(at_neutral(b.insertion_body, i, neutral)
                                          - at_neutral(b.origin_body, o, neutral)))
            fibers.append(Fiber(
                bundle=b.bundle, name=f"{b.bundle}{idx}", origin_body=b.origin_body,
                origin=o, insertion_body=b.insertion_body, insertion=i,
                # stiffness is a placeholder: units/knee/parameter_sets sets it (and the
                # reference strain, from which l0 = l_ref/(1 + eps_ref) with l_ref = this)
                stiffness=0.0, slack_length=length,
                source=f"{b.source}; slack_length = length at the neutral pose"))
    return fibers


# WrapCylinder.side as units/knee/muscles.py reads it: +1 = the wrapped path turns
# right-handedly about the cylinder axis when followed from origin to insertion. With the
# axes along +z (lateral): paths going down behind the condyles (hamstrings, gastrocnemius)
# turn anterior -> superior -> posterior -> inferior, i.e. +1; the quadriceps, from its
# proximal anchor down over the front of the trochlea to the patella, -1.
def build_muscles(landmarks: dict[str, dict[str, np.ndarray]],
                  neutral: dict[str, np.ndarray], femur: FemurSpec) -> list[MusclePath]:
    lm_f, lm_t, lm_p = landmarks["femur"], landmarks["tibia"], landmarks["patella"]
    cx, cy = femur.trochlea.groove_centre
    trochlear_wrap = WrapCylinder(
        "femur", np.array([cx, cy, femur.trochlea.z]), np.array([0.0, 0.0, 1.0]),
        femur.trochlea.groove_radius + WRAP_ALLOWANCE, side=-1)
    muscles = []
    for name in ("RF", "VI", "VL", "VM"):
        ins = lm_p[f"{name}_insertion"]
        anchor = at_neutral("patella", ins, neutral) + QUADRICEPS_ANCHOR_DISTANCE * direction(
            *QUADRICEPS_DIRECTIONS[name])
        muscles.append(MusclePath(
            name, (("femur", anchor), ("patella", ins)), (trochlear_wrap,),
            source=f"line of action ≈ ({FARAHMAND}; angles unverified); wraps the trochlea in "
                   "deep flexion"))

    def condyle_wrap(c: CondyleSpec) -> WrapCylinder:
        return WrapCylinder("femur", np.array([c.centre[0], c.centre[1], c.z]),
                            np.array([0.0, 0.0, 1.0]), c.radii[0] + WRAP_ALLOWANCE, side=+1)

    medial, lateral = femur.condyles
    muscles += [
        MusclePath("SM", (("femur", lm_f["ischial_tuberosity"]), ("tibia", lm_t["SM_insertion"])),
                   (condyle_wrap(medial),), source=f"≈ {LAPRADE_MEDIAL}; posterior wrap"),
        MusclePath("BF", (("femur", lm_f["ischial_tuberosity"]), ("tibia", lm_t["BF_insertion"])),
                   (condyle_wrap(lateral),), source=f"≈ {LAPRADE_LATERAL}; posterior wrap"),
        MusclePath("Gmed", (("femur", lm_f["Gmed_origin"]), ("tibia", lm_t["calcaneus"])),
                   (condyle_wrap(medial),), source="≈ medial head over the posterior condyle"),
        MusclePath("Glat", (("femur", lm_f["Glat_origin"]), ("tibia", lm_t["calcaneus"])),
                   (condyle_wrap(lateral),), source="≈ lateral head over the posterior condyle"),
    ]
    return muscles
