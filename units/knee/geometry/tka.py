"""Total knee replacement geometry generated in code: a cruciate-retaining-style femoral
component (multi-radius J-curve condyles and a trochlear flange), a dished tibial insert, and
the two patellar buttons compared in the dissertation (Ali 2017, Ch5): a *medialized dome*
and a *medialized anatomic* button ("in both the dome and anatomic designs ... the
articulating surface includes a medialized peak that mimics the native patellar ridge").

The implant sits on the natural knee's bones: same body frames, landmarks, neutral poses,
masses and soft tissues (the ACL is resected, the PCL kept: cruciate-retaining). The
components are placed as a surgeon balances a knee: the femoral component restores the
posterior condylar offset and the trochlear groove position; the insert height and the button
thickness are chosen so that each implant pair just touches at the natural neutral pose.

The femoral J-curve radii and transition angles, the insert's sagittal dish radius, and the
button diameter and height were measured from the implant contact meshes of the Grand
Challenge subject DM (Fregly et al. 2012, as packaged in OpenSim-JAM's jam-resources,
Apache-2.0) — a published, real implant geometry. Contact: UHMWPE E = 46.3 MPa, nu = 0.46,
a 5 mm layer and the linear elastic-foundation law (Bei & Fregly 2004), as DM.osim sets
them. DM.osim gives every implant mesh 5 mm; here the metal femoral component has thickness 0
(rigid) and the insert and button 5 mm, so ``ContactPair``'s in-series sum h_cast + h_target
is the polyethylene's 5 mm.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..model import ContactPair, KneeModel, Surface
from . import natural as nat
from .femur_shape import CondyleSpec, FemurSpec, TrochleaSpec, condyle_contact, femur_sheet
from .meshes import heightfield_sheet, sagitta, seat_heightfield
from .natural_attachments import build_fibers, build_muscles
from .natural_dimensions import ALI, CONDYLE_POSTERIOR_END, DEG, MM, PATELLA_THICKNESS_ABSTRACT

# -- femoral component ----------------------------------------------------------------------
#: Component size relative to the measured DM component: sized to the natural femur's AP
#: depth (63.6 mm generated here, DM component 67.4 mm), as a surgeon picks the size.
FEMORAL_SIZE_SCALE = 0.944
#: Sagittal J-curve, posterior to anterior: posterior-superior, posterior, distal radii.
FEMORAL_RADII = tuple(FEMORAL_SIZE_SCALE * r for r in (18.0 * MM, 26.5 * MM, 36.5 * MM))
#: Femoral angles where the arcs meet (posterior-superior/posterior, posterior/distal).
FEMORAL_TRANSITIONS = (80.0 * DEG, 17.0 * DEG)
#: Centre of the posterior-superior arc: its posterior-most point restores the natural
#: posterior condylar offset (x = -20 mm).
FEMORAL_POSTERIOR_CENTRE = (-20.0 * MM + FEMORAL_RADII[0], 0.0)
#: Depth of the flange's groove below the condylar J-curve: the groove floor is a circle
#: concentric with the distal arc (constant-radius patellar track) this much smaller.
FEMORAL_GROOVE_DEPTH = 4.0 * MM
FEMORAL_FRONTAL_RADIUS = 25.0 * MM
FEMORAL_CONDYLE_WIDTH = 27.0 * MM
FEMORAL_NOTCH_WIDTH = 20.0 * MM
FEMORAL_SULCUS_ANGLE = 150.0 * DEG
#: The condyles run on up the front as the anterior flange (a component's condyles and
#: flange are one surface): straight up from the distal arc's most anterior point to the
#: top of the trochlea.
FEMORAL_CONDYLE_ANTERIOR_END = -135.0 * DEG
FEMORAL_LATERAL_FLANGE_WIDTH = 16.0 * MM
FEMORAL_MEDIAL_FLANGE_WIDTH = 14.0 * MM

# -- tibial insert --------------------------------------------------------------------------
INSERT_DISH_AP = 44.0 * MM
INSERT_DISH_ML = 30.0 * MM
INSERT_SAGITTAL_RADIUS = 54.0 * MM
INSERT_CORONAL_RADIUS = 28.0 * MM
INSERT_SLOPE = 3.0 * DEG

# -- patellar buttons -----------------------------------------------------------------------
BUTTON_DIAMETER = 38.0 * MM
DOME_RADIUS = 28.0 * MM
#: Both buttons' peaks sit this far medial of the button centre.
MEDIALIZATION = 2.0 * MM
ANATOMIC_WIDTH = 40.0 * MM
ANATOMIC_HEIGHT = 34.0 * MM
ANATOMIC_LATERAL_FACET_INCLINATION = 20.0 * DEG
ANATOMIC_MEDIAL_FACET_INCLINATION = 30.0 * DEG
ANATOMIC_RIDGE_ROUNDING = 6.0 * MM
ANATOMIC_SAGITTAL_RADIUS = 40.0 * MM

# -- contact (Grand Challenge DM model as packaged in OpenSim-JAM) -------------------------
UHMWPE_YOUNGS_MODULUS = 46.3e6
UHMWPE_POISSONS_RATIO = 0.46
UHMWPE_THICKNESS = 5.0 * MM

# keys of units/references.bib: subject DM's implant meshes, measured here from the files
FREGLY = "Fregly2012"
JAM_RESOURCES = "JamResources"

SOURCES: dict[str, str] = {
    "FEMORAL_SIZE_SCALE": f"design: natural AP / {FREGLY} component AP (67.4 mm, measured)",
    "FEMORAL_RADII": f"{FREGLY}: sagittal arcs 17.9, 26.4-26.8 and 36.3-36.8 mm, x size scale",
    "FEMORAL_GROOVE_DEPTH": f"{FREGLY}: flange facets 3.8-4.6 mm above the groove",
    "FEMORAL_TRANSITIONS": f"{FREGLY}: arcs meet near 80° and 17° (from the fitted centres)",
    "FEMORAL_POSTERIOR_CENTRE": "design: restore the natural posterior condylar offset",
    "FEMORAL_FRONTAL_RADIUS": "≈, unverified design (coronal condyle radius)",
    "FEMORAL_CONDYLE_WIDTH": f"≈ design; {FREGLY}: component ML 75.4 mm overall",
    "FEMORAL_NOTCH_WIDTH": "≈, unverified design (CR notch)",
    "FEMORAL_SULCUS_ANGLE": f"{FREGLY}: flange facets rise 3.8-4.6 mm over 15 mm (≈ 149°)",
    "FEMORAL_CONDYLE_ANTERIOR_END": "design: condyles continue into the anterior flange",
    "FEMORAL_LATERAL_FLANGE_WIDTH": "≈, unverified design (higher lateral flange)",
    "FEMORAL_MEDIAL_FLANGE_WIDTH": "≈, unverified design",
    "INSERT_DISH_AP": f"≈ {FREGLY}: insert AP 46.9 mm",
    "INSERT_DISH_ML": f"≈ {FREGLY}: insert ML 79.2 mm overall",
    "INSERT_SAGITTAL_RADIUS": f"{FREGLY}: sagittal dish radius 53.5-54.6 mm",
    "INSERT_CORONAL_RADIUS": "≈, unverified design (conforming to the 25 mm condyle)",
    "INSERT_SLOPE": "≈, unverified design (typical 3° posterior slope of a CR tibial cut)",
    "BUTTON_DIAMETER": f"{FREGLY}: button diameter 38.1 mm",
    "DOME_RADIUS": f"≈ {FREGLY}: button height 9.5 mm over its 19 mm radius (sphere fit 29.5 "
                   "mm, RMS 1.6 mm: not exactly spherical)",
    "MEDIALIZATION": f"≈, unverified: peak offset of the medialized designs ({ALI}, Ch5); "
                     "the native ridge is 1.8 mm medial of centre "
                     f"({PATELLA_THICKNESS_ABSTRACT})",
    "ANATOMIC_WIDTH": "≈, unverified design",
    "ANATOMIC_HEIGHT": "≈, unverified design",
    "ANATOMIC_LATERAL_FACET_INCLINATION": "≈, unverified design (larger, flatter lateral facet)",
    "ANATOMIC_MEDIAL_FACET_INCLINATION": "≈, unverified design",
    "ANATOMIC_RIDGE_ROUNDING": "≈, unverified design",
    "ANATOMIC_SAGITTAL_RADIUS": "≈, unverified design",
    "UHMWPE_YOUNGS_MODULUS": f"{FREGLY}: DM.osim Smith2018ContactMesh 46.3 MPa",
    "UHMWPE_POISSONS_RATIO": f"{FREGLY}: DM.osim 0.46",
    "UHMWPE_THICKNESS": f"{FREGLY}: DM.osim 5 mm on all three implant meshes",
}

PATELLA_DESIGNS = ("dome", "anatomic")


def tka_femur_spec() -> FemurSpec:
    half = 0.5 * (FEMORAL_NOTCH_WIDTH + FEMORAL_CONDYLE_WIDTH)
    natural = nat.natural_femur_spec()
    condyles = tuple(
        CondyleSpec(name, z, FEMORAL_CONDYLE_WIDTH, FEMORAL_RADII, FEMORAL_TRANSITIONS,
                        FEMORAL_POSTERIOR_CENTRE, FEMORAL_FRONTAL_RADIUS,
                        FEMORAL_CONDYLE_ANTERIOR_END, CONDYLE_POSTERIOR_END,
                        flange_top=natural.trochlea.top + 5.0 * MM)
        for name, z in (("medial", -half), ("lateral", half)))
    t = natural.trochlea
    # the flange's groove is concentric with the distal condylar arc, FEMORAL_GROOVE_DEPTH
    # inside it, then runs straight up the anterior flange (the natural trochlea's top and
    # outlet, the implant's flatter V)
    distal_centre = condyles[0].arc_centres()[-1]
    trochlea = TrochleaSpec(t.z, FEMORAL_RADII[-1] - FEMORAL_GROOVE_DEPTH,
                                (float(distal_centre[0]), float(distal_centre[1])), t.top,
                                t.outlet, FEMORAL_SULCUS_ANGLE, FEMORAL_LATERAL_FLANGE_WIDTH,
                                FEMORAL_MEDIAL_FLANGE_WIDTH, t.floor_radius, t.roll_off_radius,
                                t.distal_fade, t.medial_extent, t.lateral_extent)
    return FemurSpec(condyles, trochlea)


@dataclass(frozen=True)
class ButtonSpec:
    """A patellar button on the resected patella, articular face toward -x (patella frame).
    ``centre`` is the outline centre (y, z); the peak is ``MEDIALIZATION`` medial of it."""
    design: str
    centre: tuple[float, float]

    @property
    def peak(self) -> tuple[float, float]:
        return (self.centre[0], self.centre[1] - MEDIALIZATION)

    @property
    def semi_axes(self) -> tuple[float, float]:
        if self.design == "dome":
            return (0.5 * BUTTON_DIAMETER, 0.5 * BUTTON_DIAMETER)
        return (0.5 * ANATOMIC_HEIGHT, 0.5 * ANATOMIC_WIDTH)

    def relief(self, y: np.ndarray, z: np.ndarray) -> np.ndarray:
        """Rise of the articular face above its peak (>= 0, toward +x)."""
        yp, zp = self.peak
        if self.design == "dome":
            return sagitta(np.hypot(y - yp, z - zp), DOME_RADIUS)
        u = z - zp
        t = np.where(u >= 0.0, math.tan(ANATOMIC_LATERAL_FACET_INCLINATION),
                     math.tan(ANATOMIC_MEDIAL_FACET_INCLINATION))
        b = ANATOMIC_RIDGE_ROUNDING * t
        return t * (np.sqrt(u * u + b * b) - b) + sagitta(y - yp, ANATOMIC_SAGITTAL_RADIUS)


def _button_surface(spec: ButtonSpec, fine_femur_in_patella: np.ndarray,
                    resolution: float) -> Surface:
    yc, zc = spec.centre
    a, b = spec.semi_axes

    def rel(u, v):
        return spec.relief(u + yc, v + zc)

    x_peak = seat_heightfield(fine_femur_in_patella, rel, (yc, zc), (a, b), (1, 2, 0), +1.0)
    V, F = heightfield_sheet(a, b, resolution, lambda u, v: x_peak + rel(u, v), (1, 2, 0),
                             np.array([-1.0, 0.0, 0.0]))
    V[:, 1] += yc
    V[:, 2] += zc
    return Surface(f"patella_button_{spec.design}", "patella", V, F, UHMWPE_THICKNESS,
                   source=f"parametric medialized {spec.design} button ({ALI}, Ch5); "
                          f"diameter/height from {FREGLY}")


def tka_knee(patella: str = "dome", resolution: float = 1.5e-3) -> KneeModel:
    """A cruciate-retaining TKA on the natural knee's bones, with the medialized ``"dome"``
    or medialized ``"anatomic"`` patellar button (Ali 2017, Ch5).

    Same bodies, landmarks, muscles and neutral poses as ``natural_knee``; contact pairs
    tf_medial / tf_lateral (insert dishes casting on the femoral component) and pf (button
    casting on it), UHMWPE E 46.3 MPa, nu 0.46, 5 mm, linear law; fibres without ACLam and
    ACLpl."""
    if patella not in PATELLA_DESIGNS:
        raise ValueError(f"patella must be one of {PATELLA_DESIGNS}, not {patella!r}")
    if not 0.2 * MM <= resolution <= 5.0 * MM:
        raise ValueError(f"resolution {resolution} m outside [0.2, 5] mm")
    parts = nat.build_natural_parts(resolution)
    neutral = {"tibia": parts.T_tibia, "patella": parts.T_patella}
    fspec = tka_femur_spec()
    Vf, Ff = femur_sheet(fspec, resolution)
    fine = femur_sheet(fspec, min(resolution, 0.4 * MM))[0]
    # the CoCr component is rigid: with ContactPair's in-series rule (h = h_cast + h_target)
    # the elastic layer of every implant pair is then the 5 mm of polyethylene alone
    femur = Surface("femoral_component", "femur", Vf, Ff, 0.0,
                    source=f"parametric J-curve + flange; radii from {FREGLY}; rigid metal")

    # insert dishes: low points under the femoral extension contacts, heights seated
    T = parts.T_tibia
    fine_t = (fine - T[:3, 3]) @ T[:3, :3]
    surfaces = {}
    for c in fspec.condyles:
        x0 = condyle_contact(c, INSERT_SLOPE)[0] - T[0, 3]
        z0 = c.z - T[2, 3]

        def h(dx, dz):
            return (math.tan(INSERT_SLOPE) * dx + sagitta(dx, INSERT_SAGITTAL_RADIUS)
                    + sagitta(dz, INSERT_CORONAL_RADIUS))

        y0 = seat_heightfield(fine_t, h, (x0, z0), (0.5 * INSERT_DISH_AP,
                                                         0.5 * INSERT_DISH_ML), (0, 2, 1), -1.0)
        V, F = heightfield_sheet(0.5 * INSERT_DISH_AP, 0.5 * INSERT_DISH_ML, resolution,
                                 lambda dx, dz: y0 + h(dx, dz), (0, 2, 1),
                                 np.array([0.0, 1.0, 0.0]))
        V[:, 0] += x0
        V[:, 2] += z0
        name = f"insert_{c.name}"
        surfaces[name] = Surface(name, "tibia", V, F, UHMWPE_THICKNESS,
                                 source=f"parametric dished insert; dish radius from {FREGLY}")

    Tp = parts.T_patella
    fine_p = (fine - Tp[:3, 3]) @ Tp[:3, :3]
    button = _button_surface(ButtonSpec(patella, (parts.patella_spec.articular_centre_y, 0.0)),
                             fine_p, resolution)

    contact = dict(youngs_modulus=UHMWPE_YOUNGS_MODULUS, poissons_ratio=UHMWPE_POISSONS_RATIO,
                   law="linear", source=f"{FREGLY}: DM.osim Smith2018 contact, linear law")
    contacts = [
        ContactPair("tf_medial", surfaces["insert_medial"], femur, **contact),
        ContactPair("tf_lateral", surfaces["insert_lateral"], femur, **contact),
        ContactPair("pf", button, femur, **contact),
    ]
    bodies = nat.build_bodies(parts)
    bodies["femur"].meshes["femoral_component"] = femur
    bodies["tibia"].meshes.update(surfaces)
    bodies["patella"].meshes[button.name] = button
    return KneeModel(
        name=f"tka_cr_{patella}", bodies=bodies, contacts=contacts,
        fibers=build_fibers(parts.landmarks, neutral, exclude=("ACLam", "ACLpl")),
        muscles=build_muscles(parts.landmarks, neutral, parts.femur_spec),
        side="right", neutral=neutral, citations=nat.CITATIONS + (FREGLY, JAM_RESOURCES))
