"""The published dimensions of the embedded natural right knee (``natural.py`` builds it
from them): every number as a named constant, in SI units, with its source in ``SOURCES``.
"≈, unverified" marks a value we could not check against the original paper (or chose as a
design value within a published range); tests measure the generated meshes against the cited
values. Frames as in ``natural.py``."""
from __future__ import annotations

import math

MM = 1e-3
DEG = math.pi / 180.0

# -- femur: condyles -------------------------------------------------------------------------
#: Posterior (flexion-facet) sagittal radius of both condyles, centred on the femoral z axis.
FLEXION_FACET_RADIUS = 20.0 * MM
#: Distal (extension-facet) sagittal radii: posterior radius + 10 mm medially, + 8 mm laterally.
MEDIAL_EXTENSION_FACET_RADIUS = FLEXION_FACET_RADIUS + 10.0 * MM
LATERAL_EXTENSION_FACET_RADIUS = FLEXION_FACET_RADIUS + 8.0 * MM
#: Where the two arcs meet, as the femoral angle from straight down toward posterior.
MEDIAL_FACET_TRANSITION = 30.0 * DEG
LATERAL_FACET_TRANSITION = 15.0 * DEG
#: One-arc frontal profile of each condyle.
FRONTAL_RADIUS = 20.0 * MM
#: Articular medial-lateral widths of the condyles and of the notch between them.
MEDIAL_CONDYLE_WIDTH = 26.7 * MM
LATERAL_CONDYLE_WIDTH = 28.1 * MM
NOTCH_WIDTH = 20.0 * MM
#: Sagittal extent of condylar cartilage (femoral angle): posterior end covers 120° of
#: flexion plus the tibial slope with margin; anterior end lies under the trochlea.
CONDYLE_POSTERIOR_END = 140.0 * DEG
CONDYLE_ANTERIOR_END = -75.0 * DEG

# -- femur: trochlea -------------------------------------------------------------------------
#: Sagittal circle through the deepest points of the groove.
TROCHLEAR_GROOVE_RADIUS = 23.0 * MM
#: Centre of that circle relative to the flexion axis (x anterior, y superior).
TROCHLEAR_GROOVE_CENTRE = (13.8 * MM, 9.0 * MM)
#: Above the circle's most anterior point the groove floor runs straight up (the upper
#: trochlea continues the anterior femoral cortex) to this height above the flexion axis.
TROCHLEA_TOP = 36.0 * MM
#: Distal end of trochlear cartilage in the notch (femoral angle): the notch outlet.
TROCHLEAR_OUTLET = -45.0 * DEG
SULCUS_ANGLE = 138.0 * DEG
#: Groove-to-facet-ridge distances (the lateral facet is the larger one).
LATERAL_FACET_WIDTH = 18.0 * MM
MEDIAL_FACET_WIDTH = 14.0 * MM
#: Rounding of the groove floor and of the facet ridges' roll-off.
GROOVE_FLOOR_RADIUS = 5.0 * MM
FACET_ROLL_OFF_RADIUS = 8.0 * MM
#: Facets fade into the condyles distally: their height is scaled from 1 (at the most
#: anterior point of the groove) to this factor at the notch outlet.
TROCHLEA_DISTAL_FADE = 0.4
#: Medial/lateral extent of trochlear cartilage from the groove, in the upper trochlea (it
#: widens linearly to the condyles' outer edges at the notch outlet).
TROCHLEA_MEDIAL_EXTENT = 20.0 * MM
TROCHLEA_LATERAL_EXTENT = 25.0 * MM
#: Groove medial-lateral position: midway between the epicondyles.
GROOVE_Z_FRACTION = 0.5
#: Component-union rounding and the window over which the sweep's reference curve passes
#: from the groove floor to the condyles (design: wide enough that the sheet cannot fold).
UNION_ROUNDING = 3.0 * MM
REFERENCE_BLEND = (-90.0 * DEG, -30.0 * DEG)

# -- tibia ----------------------------------------------------------------------------------
MEDIAL_TIBIAL_SLOPE = 5.7 * DEG
LATERAL_TIBIAL_SLOPE = 5.6 * DEG
MEDIAL_PLATEAU_AP = 46.0 * MM
MEDIAL_PLATEAU_ML = 27.0 * MM
LATERAL_PLATEAU_AP = 40.0 * MM
LATERAL_PLATEAU_ML = 28.0 * MM
#: Sagittal shape: medial concave, lateral flat-to-convex.
MEDIAL_PLATEAU_SAGITTAL_RADIUS = 100.0 * MM      # concave
LATERAL_PLATEAU_SAGITTAL_RADIUS = 150.0 * MM     # convex
#: Coronal shape: both concave, wider than the femoral frontal radius.
MEDIAL_PLATEAU_CORONAL_RADIUS = 40.0 * MM
LATERAL_PLATEAU_CORONAL_RADIUS = 60.0 * MM
#: Femoral contact point at neutral lies this far anterior of each plateau's centre (room
#: for the lateral femoral roll-back in flexion).
MEDIAL_CONTACT_ANTERIOR_OFFSET = 2.0 * MM
LATERAL_CONTACT_ANTERIOR_OFFSET = 5.0 * MM

# -- patella --------------------------------------------------------------------------------
PATELLA_WIDTH = 44.8 * MM
PATELLA_THICKNESS = 22.4 * MM
PATELLA_HEIGHT = 50.0 * MM
PATELLA_ARTICULAR_HEIGHT = 34.4 * MM
PATELLA_ARTICULAR_WIDTH = 42.0 * MM
#: Articular surface starts this far below the superior pole (the inferior apex is bare).
PATELLA_ARTICULAR_SUPERIOR_MARGIN = 2.6 * MM
#: The median ridge (thickest part) lies 54% of the width from the lateral border and 54%
#: of the height from the superior pole.
PATELLA_RIDGE_FROM_LATERAL = 0.54
PATELLA_THICKEST_FROM_SUPERIOR = 0.54
#: Facet inclinations to the coronal plane (facet angle 180 - 22 - 28 = 130°).
PATELLA_LATERAL_FACET_INCLINATION = 22.0 * DEG
PATELLA_MEDIAL_FACET_INCLINATION = 28.0 * DEG
#: Blunter than the groove floor (GROOVE_FLOOR_RADIUS), so the ridge clears the floor and both
#: facets bear; a sharper ridge (3 mm) bottomed out in the groove and left a ridge line plus the
#: lateral facet edge in contact, with an area that did not grow with flexion.
PATELLA_RIDGE_ROUNDING = 8.0 * MM
PATELLA_SAGITTAL_RADIUS = 80.0 * MM               # convex
#: Anterior face bulge of the bone proxy (for its volume and inertia only).
PATELLA_ANTERIOR_BULGE = 4.0 * MM

# -- patellar tendon and tuberosity ---------------------------------------------------------
INSALL_SALVATI_RATIO = 0.96
PATELLAR_TENDON_LENGTH = INSALL_SALVATI_RATIO * PATELLA_HEIGHT
TT_TG_DISTANCE = 10.9 * MM
#: Tibial tuberosity (patellar tendon insertion centre) in the tibia frame: anterior, below.
TUBEROSITY_ANTERIOR = 32.0 * MM
TUBEROSITY_BELOW_PLATEAU = 27.0 * MM

# -- cartilage contact (Lenhart 2015 as shipped in OpenSim-JAM) ----------------------------
CARTILAGE_THICKNESS = 3.0 * MM
CARTILAGE_YOUNGS_MODULUS = 10.0e6
CARTILAGE_POISSONS_RATIO = 0.45

# -- segments (Lenhart 2015 masses; de Leva 1996 male segment parameters) -------------------
FEMUR_MASS = 8.275
TIBIA_MASS = 2.652
PATELLA_MASS = 0.398
THIGH_LENGTH = 422.2 * MM
SHANK_LENGTH = 434.0 * MM
THIGH_COM_FROM_HIP = 0.4095
SHANK_COM_FROM_KNEE = 0.4395
THIGH_GYRATION = (0.329, 0.149, 0.329)    # about x (AP), y (long), z (flexion), / length
SHANK_GYRATION = (0.246, 0.102, 0.251)

# -- quadriceps lines of action and tendon -----------------------------------------------
QUADRICEPS_TENDON_FREE_LENGTH = 50.0 * MM   # ≈, unverified: nominal anchor distance

#: Quadriceps lines of action (frontal angle, lateral +; sagittal angle, anterior +) relative
#: to the femoral mechanical (y) axis. The femoral shaft runs 6° lateral of it (≈, femoral
#: anatomical-mechanical angle 5-7°, unverified); VL 30° lateral and VM 50° medial of the
#: shaft (Farahmand et al. 1998: the medial heads are more oblique than the lateral ones;
#: the numbers are ≈, unverified); RF along the mechanical axis, VI along the shaft;
#: sagittal angles ≈.
FEMORAL_SHAFT_ANGLE = 6.0 * DEG
QUADRICEPS_DIRECTIONS = {
    "RF": (0.0, 0.0),
    "VI": (FEMORAL_SHAFT_ANGLE, -5.0 * DEG),
    "VL": (FEMORAL_SHAFT_ANGLE + 30.0 * DEG, -5.0 * DEG),
    "VM": (FEMORAL_SHAFT_ANGLE - 50.0 * DEG, -5.0 * DEG),
}
#: Length of the femur-fixed origin segment of each quadriceps head (a line-of-action
#: anchor, not an anatomical origin).
QUADRICEPS_ANCHOR_DISTANCE = 200.0 * MM
#: Soft-tissue allowance of wrap cylinders over cartilage (≈, unverified).
WRAP_ALLOWANCE = 5.0 * MM

#: Physiological cross-section shares of the quadriceps heads (for the tendon's resultant
#: direction only; the force split belongs to the muscle unit).
QUADRICEPS_PCSA_SHARES = {"RF": 0.175, "VI": 0.175, "VL": 0.40, "VM": 0.25}

# Keys of units/references.bib; how each was read here, where it matters, beside it.
LENHART = "Lenhart2015"                 # the model as shipped in OpenSim-JAM
MONK = "Monk2014"
JBME_2024 = "SagittalCurvature2024"     # abstract checked
BISCEVIC = "Biscevic2005"
NUNO = "Nuno2003"
KAPUR = "Kapur"
TERZIDIS = "Terzidis2012"
IRANPOUR_GROOVE = "Iranpour2010"        # as its proceedings abstract gives it
MERCHANT = "Merchant1974"
SHIH = "Shih2004"
KOREAN_CT = "PMC5134791"
MALGHEM = "Malghem1989"
HADDAD = "Haddad2012"
HASHEMI = "Hashemi2008"
MENSCH = "Mensch1975"                   # via the table of PMC9703208
MURLIMANJU = "Murlimanju"
IRANPOUR_PATELLA = "Iranpour2008"       # values via the table of Arthroplasty 2022,
#                                         s42836-022-00117-8
BALDWIN_HOUSE = "Baldwin2005"
PATELLA_THICKNESS_ABSTRACT = "PatellaThickness2013"
INSALL = "Insall1971"
DE_LEVA = "deLeva1996"                  # table as reproduced by C-Motion's Visual3D wiki
FARAHMAND = "Farahmand1998"
LAPRADE_MEDIAL = "LaPrade2007"
LAPRADE_LATERAL = "LaPrade2003"
CLAES = "Claes2013"
PETERSEN = "Petersen2007"
EDWARDS = "Edwards2007"
AMIS_MPFL = "Amis2003"
ALI = "Ali2017"

#: Constant name -> source. "≈, unverified" marks values not checked against the original.
SOURCES: dict[str, str] = {
    "FLEXION_FACET_RADIUS": f"{BISCEVIC}: 17 mm medially, 18 mm laterally at the 90° contact "
                            f"point (abstract checked); {MONK}: one 'basic circle' fits both "
                            "posterior facets (its numeric radius ≈, unverified). 20 mm chosen.",
    "MEDIAL_EXTENSION_FACET_RADIUS": f"{JBME_2024}: medial radius drops by 10 mm at 30° "
                                     f"flexion; {MONK}: medial inferior circle 35% larger than "
                                     f"the basic circle (27 mm); {BISCEVIC}: 45 mm at 0°.",
    "LATERAL_EXTENSION_FACET_RADIUS": f"{JBME_2024}: lateral radius drops by 8 mm at 15° "
                                      f"flexion; {BISCEVIC}: 32 mm at 0°; {MONK}: lateral "
                                      "inferior facet on the basic circle.",
    "MEDIAL_FACET_TRANSITION": f"{JBME_2024} (30°, read as a femoral angle ≈)",
    "LATERAL_FACET_TRANSITION": f"{JBME_2024} (15°, read as a femoral angle ≈)",
    "FRONTAL_RADIUS": f"{MONK}: the basic circle also fits the coronal inferior facets; "
                      f"one-arc frontal profiles as in {NUNO}",
    "MEDIAL_CONDYLE_WIDTH": f"{KAPUR}: MCW 26.73 ± 2.77 mm (males)",
    "LATERAL_CONDYLE_WIDTH": f"{KAPUR}: LCW 28.11 ± 2.71 mm (males)",
    "NOTCH_WIDTH": f"{KAPUR}: 19.32 ± 4.10 mm (males); {TERZIDIS}: 22.0 ± 1.8 mm (men)",
    "CONDYLE_POSTERIOR_END": "design: contact at 120° flexion lies at 120° - slope ≈ 114°",
    "CONDYLE_ANTERIOR_END": "design: anterior of this the trochlea is the outer surface",
    "TROCHLEAR_GROOVE_RADIUS": f"{IRANPOUR_GROOVE}: groove circle radius 23 ± 4 mm",
    "TROCHLEAR_GROOVE_CENTRE": "≈, unverified design: puts the notch outlet near (14, -14) mm "
                               f"and the femoral AP depth at ≈ 63.6 mm ({TERZIDIS}: 61.1 ± 3.3 "
                               f"mm; {KAPUR}: LCD 64.67 ± 4.48 mm)",
    "TROCHLEA_TOP": "≈, unverified design: the patella seats on the upper trochlea at "
                    "neutral (Insall-Salvati ≈ 1)",
    "TROCHLEAR_OUTLET": "≈, unverified design (anterior-inferior notch outlet)",
    "SULCUS_ANGLE": f"{MERCHANT}: 138° ± 6° (number ≈, not in the abstract); radiopaedia "
                    f"'sulcus angle' 135 ± 10°; {KOREAN_CT}: 132.5°; {SHIH}: cartilage 146.1 "
                    "± 5.5°",
    "LATERAL_FACET_WIDTH": "≈, unverified design: lateral facet larger than medial (facet "
                           "asymmetry > 40% is normal on MRI)",
    "MEDIAL_FACET_WIDTH": "≈, unverified design",
    "GROOVE_FLOOR_RADIUS": "≈, unverified design",
    "FACET_ROLL_OFF_RADIUS": "≈, unverified design",
    "TROCHLEA_DISTAL_FADE": "≈, unverified design",
    "TROCHLEA_MEDIAL_EXTENT": "≈, unverified design",
    "TROCHLEA_LATERAL_EXTENT": "≈, unverified design",
    "GROOVE_Z_FRACTION": f"{SHIH}: groove at 49.5 ± 3.9% of the epicondylar width",
    "UNION_ROUNDING": "design (numerical): fillet where components meet (≤ 0.75 mm change)",
    "REFERENCE_BLEND": "design (numerical): where the sweep's reference curve changes over",
    "trochlear depth": f"result, not input: {KOREAN_CT}: 6.04 mm; {MALGHEM}: 5.94 ± 1.74 mm; "
                       "≤ 3-4 mm is dysplastic (Pfirrmann 2000; Dejour)",
    "MEDIAL_TIBIAL_SLOPE": f"{HADDAD}: mean medial slope 5.7° (143 knees); MRI automated "
                           "study PMC5615315: 4.6° (men) / 9.3° (women)",
    "LATERAL_TIBIAL_SLOPE": f"{HADDAD}: mean lateral slope 5.6°; PMC5615315: 1.7° / 7.2°",
    "MEDIAL_PLATEAU_AP": f"between {MURLIMANJU} (39.8 ± 3.8 mm) and {MENSCH} (whole-bone "
                         "medial AP 54.3 ± 3.6 mm, men)",
    "MEDIAL_PLATEAU_ML": f"{MURLIMANJU}: 26.7 ± 2.8 mm",
    "LATERAL_PLATEAU_AP": f"between {MURLIMANJU} (33.6 ± 3.7 mm) and {MENSCH} (43.5 ± 2.8 mm)",
    "LATERAL_PLATEAU_ML": f"{MURLIMANJU}: 26.1 ± 2.9 mm (≈ rounded up to the condyle width)",
    "MEDIAL_PLATEAU_SAGITTAL_RADIUS": f"≈, unverified: {HASHEMI} medial plateau is concave "
                                      "(depth ≈ 2-3 mm, number unverified) -> 2.6 mm over 46 mm",
    "LATERAL_PLATEAU_SAGITTAL_RADIUS": f"≈, unverified: {HASHEMI}: lateral subchondral bone "
                                       "'mostly flat'; convex per Korean MRI (BMRI 2021)",
    "MEDIAL_PLATEAU_CORONAL_RADIUS": "≈, unverified design (convex femur on concave tibia in "
                                     "the coronal plane, PMC5681875)",
    "LATERAL_PLATEAU_CORONAL_RADIUS": "≈, unverified design",
    "MEDIAL_CONTACT_ANTERIOR_OFFSET": "≈, unverified design",
    "LATERAL_CONTACT_ANTERIOR_OFFSET": "≈, unverified design (lateral roll-back room)",
    "PATELLA_WIDTH": f"{IRANPOUR_PATELLA}: 44.8 ± 4.8 mm",
    "PATELLA_THICKNESS": f"{IRANPOUR_PATELLA}: 22.4 ± 2.3 mm",
    "PATELLA_HEIGHT": f"≈, unverified: {BALDWIN_HOUSE} (number not checked); brief ~50 mm",
    "PATELLA_ARTICULAR_HEIGHT": f"≈: {IRANPOUR_PATELLA} tabulated 'height' 34.4 ± 3.8 mm; that "
                                "it is the articular height is unverified",
    "PATELLA_ARTICULAR_WIDTH": "≈, unverified design: bone width less a 1.4 mm rim",
    "PATELLA_ARTICULAR_SUPERIOR_MARGIN": "≈, unverified design",
    "PATELLA_RIDGE_FROM_LATERAL": PATELLA_THICKNESS_ABSTRACT,
    "PATELLA_THICKEST_FROM_SUPERIOR": PATELLA_THICKNESS_ABSTRACT,
    "PATELLA_LATERAL_FACET_INCLINATION": "≈, unverified (facet angle ≈ 130°, Wiberg)",
    "PATELLA_MEDIAL_FACET_INCLINATION": "≈, unverified",
    "PATELLA_RIDGE_ROUNDING": ("design, constrained by Goodfellow J, Hungerford DS, Zindel M. "
                               "Patello-femoral joint mechanics and pathology 1. J Bone Joint "
                               "Surg Br 1976;58:287-290 (the contact band spans both facets "
                               "from 20 to 90°): it must exceed the groove floor's 5 mm"),
    "PATELLA_SAGITTAL_RADIUS": "≈, unverified design",
    "PATELLA_ANTERIOR_BULGE": "≈, unverified design (proxy volume only)",
    "INSALL_SALVATI_RATIO": f"{INSALL}: normal 1.02 ± 0.13 (0.8-1.2); 0.96 chosen ≈",
    "TT_TG_DISTANCE": f"{KOREAN_CT}: 10.91 mm in controls",
    "TUBEROSITY_ANTERIOR": "≈, unverified design",
    "TUBEROSITY_BELOW_PLATEAU": "≈, unverified design",
    "CARTILAGE_THICKNESS": f"{LENHART}: 3 mm per side",
    "CARTILAGE_YOUNGS_MODULUS": f"{LENHART}: 10 MPa",
    "CARTILAGE_POISSONS_RATIO": f"{LENHART}: 0.45",
    "FEMUR_MASS": f"{LENHART}: 8.275 kg (thigh segment)",
    "TIBIA_MASS": f"{LENHART}: 2.652 kg",
    "PATELLA_MASS": f"{LENHART}: 0.398 kg",
    "THIGH_LENGTH": f"≈, unverified: {DE_LEVA} male thigh length",
    "SHANK_LENGTH": f"≈, unverified: {DE_LEVA} male shank length",
    "THIGH_COM_FROM_HIP": f"{DE_LEVA}: 0.4095 (male)",
    "SHANK_COM_FROM_KNEE": f"{DE_LEVA}: 0.4395 (male)",
    "THIGH_GYRATION": f"{DE_LEVA}: 0.329, 0.329, 0.149 (male); axis assignment ≈",
    "SHANK_GYRATION": f"{DE_LEVA}: 0.251, 0.246, 0.102 (male); axis assignment ≈",
    "PATELLAR_TENDON_LENGTH": f"INSALL_SALVATI_RATIO x PATELLA_HEIGHT; {LENHART} slack "
                              "lengths 40.6-51.9 mm",
    "QUADRICEPS_TENDON_FREE_LENGTH": "≈, unverified nominal anchor distance",
    "FEMORAL_SHAFT_ANGLE": "≈, unverified (femoral anatomical-mechanical angle 5-7°)",
    "QUADRICEPS_DIRECTIONS": f"≈, unverified: VL 30° lateral, VM 50° medial of the shaft (the "
                             f"brief's reading of {FARAHMAND}); RF mechanical axis; VI shaft",
    "QUADRICEPS_ANCHOR_DISTANCE": "design: a line-of-action anchor, not an anatomical origin",
    "QUADRICEPS_PCSA_SHARES": f"{FARAHMAND}: RF+VI 35%, VL 40%, VM 25% (abstract checked; the "
                              "RF/VI split 50/50 is ≈)",
    "WRAP_ALLOWANCE": "≈, unverified soft-tissue allowance",
}
