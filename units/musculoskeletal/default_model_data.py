"""The published numbers of the embedded default lower-limb model (``default_model``): de
Leva's segments, the joints' and the patella's dimensions, Ward's muscle architecture and
kneecosim's attachment placements, each a named constant in SI units with its source in
``SOURCES`` ("≈": quoted from memory of the source, or kneecosim's placement within the
anatomy cited)."""
from __future__ import annotations

import math
from typing import NamedTuple

MM = 1e-3
DEG = math.pi / 180.0

# -- segments ---------------------------------------------------------------------------------
#: de Leva's reference: the mean stature of Zatsiorsky's 100 male subjects (mass 73.0 kg).
REFERENCE_HEIGHT = 1.741


class Segment(NamedTuple):
    """One row of de Leva (1996) Table 4: mass (fraction of body mass), length (m, at
    ``REFERENCE_HEIGHT``), centre of mass (fraction of the length from the first endpoint),
    radii of gyration (fractions of the length) about the sagittal, transverse and
    longitudinal axes, and the endpoints."""
    mass: float
    length: float
    com: float
    gyration: tuple[float, float, float]
    ends: str


DE_LEVA_MALE = {
    "head": Segment(0.0694, 0.2429, 0.5002, (0.303, 0.315, 0.261), "VERTEX-CERV"),
    "upper_trunk": Segment(0.1596, 0.2421, 0.5066, (0.505, 0.320, 0.465), "CERV-XYPH"),
    "middle_trunk": Segment(0.1633, 0.2155, 0.4502, (0.482, 0.383, 0.468), "XYPH-OMPH"),
    "lower_trunk": Segment(0.1117, 0.1457, 0.6115, (0.615, 0.551, 0.587), "OMPH-MIDH"),
    "upper_arm": Segment(0.0271, 0.2817, 0.5772, (0.285, 0.269, 0.158), "SJC-EJC"),
    "forearm": Segment(0.0162, 0.2689, 0.4574, (0.276, 0.265, 0.121), "EJC-WJC"),
    "hand": Segment(0.0061, 0.0862, 0.7900, (0.628, 0.513, 0.401), "WJC-MET3"),
    "thigh": Segment(0.1416, 0.4222, 0.4095, (0.329, 0.329, 0.149), "HJC-KJC"),
    "shank": Segment(0.0433, 0.4340, 0.4459, (0.255, 0.249, 0.103), "KJC-LMAL"),
    "foot": Segment(0.0137, 0.2581, 0.4415, (0.257, 0.245, 0.124), "HEEL-TTIP"),
}

#: Glenohumeral centres: this fraction of the upper trunk below CERV, and this far (m) to
#: either side of the midline.
SHOULDER_BELOW_CERVICALE = 0.5
SHOULDER_HALF_WIDTH = 0.18
#: Foot (m): ankle joint centre above the sole and in front of the heel; de Leva's
#: HEEL-TTIP axis above the sole; MTP joint from the heel and above the sole.
ANKLE_HEIGHT = 0.039 * REFERENCE_HEIGHT
HEEL_BEHIND_ANKLE = 0.23 * DE_LEVA_MALE["foot"].length
FOOT_AXIS_HEIGHT = 0.02
MTP_FROM_HEEL = 0.73 * DE_LEVA_MALE["foot"].length
MTP_HEIGHT = 0.015
#: Shares of the foot's mass on the talus and the toes (the calcaneus takes the rest), and
#: the shapes that give those two their own small inertias: a solid sphere (radius, m) and a
#: slab of the toes' length (height, m).
TALUS_SHARE = 0.06
TOES_SHARE = 0.14
TALUS_RADIUS = 0.025
TOES_HEIGHT = 0.02

# -- pelvis and hip ---------------------------------------------------------------------------
INTER_ASIS_DISTANCE = 0.235
#: HJC from the ASIS midpoint in fractions of the inter-ASIS distance (x, y, z).
HIP_CENTRE_FRACTIONS = (-0.19, -0.30, 0.36)

# -- knee -------------------------------------------------------------------------------------
#: Sagittal radius of the posterior condyles about the flexion axis: the axis's height above
#: the tibial plateau.
FLEXION_FACET_RADIUS = 20.0 * MM
#: Posterior travel of the flexion axis on the tibia (mid-condyle) over the first 120°.
ROLLBACK = 8.0 * MM
ROLLBACK_SPAN = 120.0 * DEG
#: Trochlear groove: radius and centre (from the flexion axis) of its sagittal circle.
TROCHLEAR_GROOVE_RADIUS = 23.0 * MM
TROCHLEAR_GROOVE_CENTRE = (13.8 * MM, 9.0 * MM)
PATELLA_THICKNESS = 22.4 * MM
PATELLA_HEIGHT = 50.0 * MM
#: Patellar tendon length / patella height.
INSALL_SALVATI_RATIO = 0.96
#: Tibial tuberosity (the patellar tendon's insertion): in front of the KJC, below the plateau.
TUBEROSITY_ANTERIOR = 40.0 * MM
TUBEROSITY_BELOW_PLATEAU = 27.0 * MM
#: The patella's centre slides at half its thickness above the groove floor: on the groove's
#: circle grown by that much, and above it on the vertical through the circle's front.
PATELLA_TRACK_RADIUS = TROCHLEAR_GROOVE_RADIUS + 0.5 * PATELLA_THICKNESS
#: Patella centre to tuberosity: the tendon plus half the patella, taken in line.
PATELLA_TO_TUBEROSITY = INSALL_SALVATI_RATIO * PATELLA_HEIGHT + 0.5 * PATELLA_HEIGHT
#: The quadriceps tendon lies over the groove at its half thickness; its wrapping point sits
#: this far round the groove's circle from the circle's most anterior point.
QUADRICEPS_TENDON_HALF_THICKNESS = 4.0 * MM
TROCHLEAR_WRAP_ANGLE = -20.0 * DEG

# -- coordinates ------------------------------------------------------------------------------
#: Generic name -> (range, default), rad or m; None: the standing height (soles on y = 0).
COORDINATES = {
    "pelvis_tilt": ((-90.0 * DEG, 90.0 * DEG), 0.0),
    "pelvis_tx": ((-5.0, 5.0), 0.0),
    "pelvis_ty": ((-1.0, 2.0), None),
    "hip_flexion": ((-30.0 * DEG, 120.0 * DEG), 0.0),
    "knee_angle": ((-140.0 * DEG, 10.0 * DEG), 0.0),
    "ankle_angle": ((-50.0 * DEG, 30.0 * DEG), 0.0),
    "lumbar_extension": ((-90.0 * DEG, 90.0 * DEG), 0.0),
}

# -- muscles ----------------------------------------------------------------------------------
#: Muscle stress at maximum isometric force, N/cm².
SPECIFIC_TENSION = 61.0
#: Mean height of Ward's specimens (m), the stature their fibre lengths belong to.
WARD_HEIGHT = 1.684


class Architecture(NamedTuple):
    """Ward et al. (2009): physiological cross-sectional area (cm²), fibre length
    normalised to 2.7 µm sarcomeres (cm), pennation angle (deg)."""
    pcsa: float
    fiber_length: float
    pennation: float


WARD_ARCHITECTURE = {
    "semimembranosus": Architecture(18.4, 6.9, 15.1),
    "semitendinosus": Architecture(4.9, 19.3, 12.9),
    "biceps_femoris_long": Architecture(11.3, 9.8, 11.6),
    "biceps_femoris_short": Architecture(5.1, 11.0, 12.3),
    "gluteus_maximus": Architecture(33.4, 15.7, 21.9),
    "psoas": Architecture(7.7, 11.7, 10.7),
    "iliacus": Architecture(9.9, 10.7, 14.3),
    "rectus_femoris": Architecture(13.5, 7.6, 13.9),
    "vastus_lateralis": Architecture(35.1, 9.9, 18.4),
    "vastus_medialis": Architecture(20.6, 9.7, 29.6),
    "vastus_intermedius": Architecture(16.7, 9.9, 4.5),
    "medial_gastrocnemius": Architecture(21.1, 5.1, 9.9),
    "lateral_gastrocnemius": Architecture(9.7, 5.9, 12.0),
    "soleus": Architecture(51.8, 4.4, 28.3),
    "tibialis_anterior": Architecture(10.9, 6.8, 9.6),
}

#: gait10dof18musc's muscles (in its order) and the anatomical muscles each stands for.
LUMPED = {
    "hamstrings": ("semimembranosus", "semitendinosus", "biceps_femoris_long"),
    "bifemsh": ("biceps_femoris_short",),
    "glut_max": ("gluteus_maximus",),
    "iliopsoas": ("psoas", "iliacus"),
    "rect_fem": ("rectus_femoris",),
    "vasti": ("vastus_lateralis", "vastus_medialis", "vastus_intermedius"),
    "gastroc": ("medial_gastrocnemius", "lateral_gastrocnemius"),
    "soleus": ("soleus",),
    "tib_ant": ("tibialis_anterior",),
}

#: Right-side path points, proximal to distal: (landmark, frame, location in m at the
#: reference stature). Frames are bodies (origins in the module docstring) or ``knee`` (the
#: femur's frame moved to the flexion axis); ``trochlea`` is the conditional point of the
#: quadriceps tendon over the groove, ``patella`` the moving insertion (location: its z).
ATTACHMENTS = {
    "hamstrings": (
        ("ischial_tuberosity", "pelvis", (-0.097, -0.112, 0.068)),
        ("posterior_tibial_condyle", "tibia", (-0.030, -0.034, 0.0)),
        ("pes_anserinus_fibular_head", "tibia", (-0.022, -0.056, 0.0)),
    ),
    "bifemsh": (
        ("linea_aspera_lateral_lip", "femur", (0.004, -0.255, 0.024)),
        ("posterolateral_tibial_condyle", "tibia", (-0.028, -0.034, 0.030)),
        ("fibular_head", "tibia", (-0.020, -0.050, 0.035)),
    ),
    "glut_max": (
        ("posterior_ilium_sacrum", "pelvis", (-0.135, 0.010, 0.055)),
        ("over_ischial_tuberosity", "pelvis", (-0.138, -0.060, 0.090)),
        ("behind_greater_trochanter", "femur", (-0.045, -0.058, 0.035)),
        ("gluteal_tuberosity", "femur", (-0.015, -0.110, 0.045)),
    ),
    "iliopsoas": (
        ("iliac_fossa_lumbar_spine", "pelvis", (-0.065, 0.085, 0.035)),
        ("iliopubic_eminence", "pelvis", (-0.010, -0.055, 0.078)),
        ("front_of_femoral_neck", "femur", (0.012, -0.060, 0.006)),
        ("lesser_trochanter", "femur", (-0.010, -0.066, 0.010)),
    ),
    "rect_fem": (
        ("anterior_inferior_iliac_spine", "pelvis", (-0.017, -0.036, 0.096)),
        ("over_trochlea", "trochlea", None),
        ("patella", "patella", 0.002),
    ),
    "vasti": (
        ("anterior_femoral_shaft", "femur", (0.030, -0.200, 0.030)),
        ("distal_anterior_femur", "femur", (0.034, -0.240, 0.028)),
        ("over_trochlea", "trochlea", None),
        ("patella", "patella", 0.002),
    ),
    "gastroc": (
        ("above_posterior_condyles", "knee", (-0.024, 0.016, 0.0)),
        ("calcaneal_tuberosity", "calcn", (0.006, 0.035, 0.0)),
    ),
    "soleus": (
        ("soleal_line", "tibia", (-0.012, -0.150, 0.006)),
        ("calcaneal_tuberosity", "calcn", (0.006, 0.035, 0.0)),
    ),
    "tib_ant": (
        ("lateral_tibial_condyle_shaft", "tibia", (0.018, -0.160, 0.012)),
        ("extensor_retinaculum", "tibia", (0.030, -0.392, -0.010)),
        ("medial_cuneiform", "calcn", (0.118, 0.035, -0.025)),
    ),
}

#: The activities whose muscle-tendon lengths set the tendon slack lengths: keyframes of
#: (hip flexion, knee angle, ankle angle) in degrees, both legs alike, joined by straight
#: lines.
DESIGN_ACTIVITIES = {
    # normal walking at the gait events: initial contact, loading response, mid and
    # terminal stance, pre-, initial, mid and terminal swing
    "gait": ((20.0, -5.0, 0.0), (20.0, -18.0, -5.0), (0.0, -5.0, 5.0), (-10.0, -5.0, 10.0),
             (0.0, -40.0, -15.0), (15.0, -60.0, -5.0), (25.0, -25.0, 0.0), (20.0, -3.0, 0.0)),
    # lunge or squat to 130° knee flexion, hip at 0.75 and ankle at 0.25 of the knee flexion
    "lunge": ((0.0, 0.0, 0.0), (97.5, -130.0, 32.5)),
}

# -- sources ----------------------------------------------------------------------------------
DE_LEVA = ("de Leva P. Adjustments to Zatsiorsky-Seluyanov's segment inertia parameters. "
           "J Biomech 1996;29:1223-1230, Table 4 (males)")
DELP = ("Delp SL, Loan JP, Hoy MG, Zajac FE, Topp EL, Rosen JM. An interactive graphics-based "
        "model of the lower extremity to study orthopaedic surgical procedures. IEEE Trans "
        "Biomed Eng 1990;37:757-767")
YAMAGUCHI_ZAJAC = ("Yamaguchi GT, Zajac FE. A planar model of the knee joint to characterize "
                   "the knee extensor mechanism. J Biomech 1989;22:1-10")
FREEMAN = ("Freeman MAR, Pinskerova V. The movement of the normal tibio-femoral joint. "
           "J Biomech 2005;38:197-208; Iwaki H, Pinskerova V, Freeman MAR. J Bone Joint Surg "
           "Br 2000;82:1189-1195")
BELL = ("Bell AL, Pedersen DR, Brand RA. A comparison of the accuracy of several hip center "
        "location prediction methods. J Biomech 1990;23:617-621")
WINTER = ("Winter DA. Biomechanics and Motor Control of Human Movement, 4th ed., Wiley 2009, "
          "Fig. 4.1 (dimensions as fractions of height H, after Drillis & Contini 1966)")
WARD = ("Ward SR, Eng CM, Smallwood LH, Lieber RL. Are current measurements of lower "
        "extremity muscle architecture accurate? Clin Orthop Relat Res 2009;467:1074-1082")
ARNOLD = ("Arnold EM, Ward SR, Lieber RL, Delp SL. A model of the lower limb for analysis of "
          "human movement. Ann Biomed Eng 2010;38:269-279")
GRAY = "Standring S (ed.). Gray's Anatomy, 41st ed. Elsevier, 2016"
IRANPOUR_GROOVE = ("Iranpour F, Merican AM, Dandachli W, Amis AA, Cobb JP. The geometry of "
                   "the trochlear groove. Clin Orthop Relat Res 2010;468:782-788")
IRANPOUR_PATELLA = ("Iranpour F, Merican AM, Amis AA, Cobb JP. The width:thickness ratio of "
                    "the patella. Clin Orthop Relat Res 2008;466:1198-1203")
INSALL = ("Insall J, Salvati E. Patella position in the normal knee joint. Radiology "
          "1971;101:101-104")
PERRY = ("Perry J, Burnfield JM. Gait Analysis: Normal and Pathological Function, 2nd ed. "
         "SLACK, 2010")
KNEE_UNIT = ("as the knee unit's embedded natural knee "
             "(units/knee/geometry/natural_dimensions.py)")

#: what a run on the default model should cite: keys of units/references.bib for DE_LEVA,
#: DELP, YAMAGUCHI_ZAJAC, WARD and ARNOLD
CITATIONS = ("deLeva1996", "Delp1990", "Yamaguchi1989", "Ward2009", "Arnold2010")

#: Constant -> source. "≈": quoted from memory of the source, or kneecosim's placement.
SOURCES = {
    "REFERENCE_HEIGHT": f"{DE_LEVA}: 174.1 cm, 73.0 kg",
    "DE_LEVA_MALE": f"{DE_LEVA}: masses, centres of mass and radii of head, arms, thigh, "
                    "shank and foot checked against an independent transcription of the "
                    "table; the trunk's three parts and the lengths ≈ as recalled (they sum "
                    "to the whole trunk's 43.46 % and 603.3 mm, and all masses to 100 %)",
    "SHOULDER_BELOW_CERVICALE": f"≈ kneecosim: {WINTER} has the shoulder at 0.818 H, about "
                                "halfway down CERV-XYPH once the acromion-to-centre offset "
                                "is taken off",
    "SHOULDER_HALF_WIDTH": f"≈ kneecosim: {WINTER}'s shoulder width 0.259 H, less the "
                           "deltoids",
    "ANKLE_HEIGHT": f"{WINTER}: ankle height 0.039 H",
    "HEEL_BEHIND_ANKLE": f"≈ kneecosim: the calcaneal tuberosity 5-6 cm behind the "
                         f"tibiotalar axis ({GRAY})",
    "FOOT_AXIS_HEIGHT": "≈ kneecosim: de Leva's HEEL-TTIP axis taken parallel to the sole",
    "MTP_FROM_HEEL": f"≈ kneecosim: metatarsal heads at about 3/4 of the foot's length "
                     f"({GRAY})",
    "MTP_HEIGHT": "≈ kneecosim",
    "TALUS_SHARE": f"≈ the proportions of the foot segments of {DELP}",
    "TOES_SHARE": f"≈ the proportions of the foot segments of {DELP}",
    "TALUS_RADIUS": "≈ kneecosim (only the talus's own small inertia)",
    "TOES_HEIGHT": "≈ kneecosim (only the toes' own small inertia)",
    "INTER_ASIS_DISTANCE": f"≈ kneecosim: an adult male inter-ASIS distance (≈ 22-26 cm "
                           f"in the samples of {BELL} and later regressions)",
    "HIP_CENTRE_FRACTIONS": f"{BELL}: 19 % posterior, 30 % inferior, 36 % lateral (≈)",
    "FLEXION_FACET_RADIUS": f"≈ 20 mm, {KNEE_UNIT}",
    "ROLLBACK": f"≈ {FREEMAN}: over 0-120° the medial condyle moves back ≈ 1.5-2 mm, the "
                "lateral ≈ 15 mm; their mean, taken linear in the angle",
    "ROLLBACK_SPAN": f"{FREEMAN}: the 0-120° flexion ROLLBACK is quoted over",
    "PATELLA_TRACK_RADIUS": "derived: TROCHLEAR_GROOVE_RADIUS + PATELLA_THICKNESS / 2",
    "PATELLA_TO_TUBEROSITY": "derived: INSALL_SALVATI_RATIO x PATELLA_HEIGHT + PATELLA_HEIGHT / 2",
    "TROCHLEAR_GROOVE_RADIUS": f"{IRANPOUR_GROOVE}: 23 ± 4 mm; {KNEE_UNIT}",
    "TROCHLEAR_GROOVE_CENTRE": f"≈ design, {KNEE_UNIT}",
    "PATELLA_THICKNESS": f"{IRANPOUR_PATELLA}: 22.4 mm; {KNEE_UNIT}",
    "PATELLA_HEIGHT": f"≈ 50 mm, {KNEE_UNIT}",
    "INSALL_SALVATI_RATIO": f"{INSALL}: 1.02 ± 0.13; 0.96 {KNEE_UNIT}",
    "TUBEROSITY_ANTERIOR": "≈ kneecosim: the flexion axis about a third of the plateau's "
                           "≈ 48 mm depth from its back, the tuberosity ≈ 10 mm proud of "
                           "its front (the knee unit's 32 mm is from the plateau centre)",
    "TUBEROSITY_BELOW_PLATEAU": f"≈ design, {KNEE_UNIT}",
    "QUADRICEPS_TENDON_HALF_THICKNESS": "≈ kneecosim (the tendon ≈ 8 mm thick)",
    "TROCHLEAR_WRAP_ANGLE": "≈ kneecosim: where the tendon leaves the groove in deep "
                            "flexion",
    "COORDINATES": "pelvis and lumbar ranges as OpenSim's gait models; hip and ankle ≈ "
                   "normal ranges of motion; knee to 140° flexion (gait models stop at "
                   "120°; the rig and lunge scenarios flex to 130-135°, and the patella's "
                   "splines hold only within the range)",
    "SPECIFIC_TENSION": f"{ARNOLD}: 61 N/cm² (≈)",
    "WARD_HEIGHT": f"≈ {WARD}: the specimens' mean height, 168.4 cm",
    "WARD_ARCHITECTURE": f"{WARD}, Table 2 (≈ as recalled)",
    "LUMPED": "gait10dof18musc's muscles: hamstrings = semimembranosus + semitendinosus + "
              "biceps femoris long head, vasti = lateralis + medialis + intermedius, "
              "iliopsoas = psoas + iliacus, gastroc = both heads",
    "ATTACHMENTS": f"≈ kneecosim's placement, on these segments, of the attachments {GRAY} "
                   "describes; checked against published moment arms in "
                   "tests/test_default_musculoskeletal_model.py",
    "DESIGN_ACTIVITIES": f"gait: ≈ the sagittal angles at the gait events of {PERRY}; "
                         "lunge: the motion of scenarios/invivo_lunge_so.yaml, to 130°",
}
