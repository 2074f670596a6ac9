"""Physics checks of the embedded default lower-limb model (default_model.py).

What can fail: the names and order against gait10dof18musc; masses and inertias against
de Leva (1996) and the parallel-axis theorem; the knee's rolling and the patella's tendon
against their construction; moment arms (signs over the range of motion, peaks against
published ranges); rigid-tendon fibre lengths on the force-length curve; inverse dynamics of
quasi-static poses against gravity moments summed by hand; the plain-data round trip; and,
when ``<shared>/data/gait10dof18musc`` is there (skipped otherwise, nothing is copied from
it), the knee moment arms against subject01.osim's and the fibre lengths over its walk.

Published moment-arm ranges (peak |r| over the stated range; "≈": ranges quoted from
memory of the papers, wide enough to hold their spread):

    knee extensors   3.5-5 cm    Herzog W, Read LJ (1993) J Anat 182:213-230; Buford WL et al.
                                 (1997) IEEE Trans Rehabil Eng 5:367-379 (patellar tendon)
    hamstrings knee  2-4.5 cm    Herzog & Read 1993; Buford et al. 1997
    biceps short     1.5-4.5 cm  Herzog & Read 1993 (≈)
    gastroc knee     1-3.5 cm    Buford et al. 1997; Spoor CW et al. (1990) J Biomech
                                 23:1247-1259 (≈)
    Achilles         4-6.5 cm    Maganaris CN et al. (1998) J Physiol 510:977-985 (≈ 4.5-5.5
                                 cm at rest, 1-1.5 cm more in maximal contraction); Spoor 1990
    tib. anterior    3-5 cm      Maganaris CN et al. (1999) Clin Biomech 14:661-666 (≈)
    hip extensors    4-8 cm      Németh G, Ohlsén H (1985) J Biomech 18:129-140 (≈)
    hip flexors      1.5-5.5 cm  Dostal WF et al. (1986) Phys Ther 66:351-361 (≈)

Measured on the default model (72.6 kg, 1.741 m), peak |r|: knee, 0-90° flexion: rect_fem
4.47, vasti 4.40 (both at full extension), hamstrings 4.05, bifemsh 3.83, gastroc 2.90 cm;
ankle, -20..15°: gastroc 6.02, soleus 5.85, tib_ant 4.62 cm; hip, -15..60°: glut_max 6.70,
hamstrings 6.68, iliopsoas 3.68, rect_fem 4.42 cm. Against subject01.osim over 0-90° knee
flexion the RMS difference is, of subject01's peak, rect_fem 20 %, vasti 17 %, hamstrings
29 %, bifemsh 23 %, gastroc 16 %.
"""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from conftest import require_files, shared_data
from units.musculoskeletal import default_model as dm
from units.musculoskeletal import default_model_data as data
from units.musculoskeletal.dynamics import ExternalLoad, inverse_dynamics
from units.musculoskeletal.kinematics import Skeleton
from units.musculoskeletal.model import (ConditionalPathPoint, MovingPathPoint,
                                         MusculoskeletalModel)
from units.musculoskeletal.muscles import MillardMuscles
from units.musculoskeletal.paths import MusclePaths

GAIT = shared_data() / "gait10dof18musc"
SUBJECT = GAIT / "subject01.osim"
IK = GAIT / "subject01_walk_IK.mot"
G = 9.80665
DEG = math.pi / 180.0

COORDINATES = ("pelvis_tilt", "pelvis_tx", "pelvis_ty", "hip_flexion_r", "knee_angle_r",
               "ankle_angle_r", "hip_flexion_l", "knee_angle_l", "ankle_angle_l",
               "lumbar_extension")
BODIES = ("pelvis", "femur_r", "tibia_r", "talus_r", "calcn_r", "toes_r", "femur_l",
          "tibia_l", "talus_l", "calcn_l", "toes_l", "torso")
JOINTS = ("ground_pelvis", "hip_r", "knee_r", "ankle_r", "subtalar_r", "mtp_r", "hip_l",
          "knee_l", "ankle_l", "subtalar_l", "mtp_l", "back")
MUSCLES = tuple(f"{m}_{s}" for s in "rl" for m in ("hamstrings", "bifemsh", "glut_max",
                                                    "iliopsoas", "rect_fem", "vasti",
                                                    "gastroc", "soleus", "tib_ant"))
SPANS = {"hamstrings": {"hip_flexion", "knee_angle"}, "bifemsh": {"knee_angle"},
         "glut_max": {"hip_flexion"}, "iliopsoas": {"hip_flexion"},
         "rect_fem": {"hip_flexion", "knee_angle"}, "vasti": {"knee_angle"},
         "gastroc": {"knee_angle", "ankle_angle"}, "soleus": {"ankle_angle"},
         "tib_ant": {"ankle_angle"}}


@pytest.fixture(scope="module")
def model() -> MusculoskeletalModel:
    return dm.default_model()


@pytest.fixture(scope="module")
def subject() -> MusculoskeletalModel:
    require_files(SUBJECT)
    from orchestrator.importers.osim_model import read_osim_model
    return read_osim_model(SUBJECT)


def _pose(model: MusculoskeletalModel, n: int = 1, **angles_deg: float) -> np.ndarray:
    q = np.tile([c.default_value for c in model.coordinates], (n, 1))
    for name, value in angles_deg.items():
        q[:, model.coordinate_names.index(name)] = np.asarray(value) * DEG
    return q


def _sweep(model: MusculoskeletalModel, coordinate: str, lo: float, hi: float, n: int = 53):
    """Moment arms (n, muscles) about ``coordinate`` over [lo, hi] degrees, the rest at
    their defaults."""
    angles = np.linspace(lo, hi, n)
    q = _pose(model, n, **{coordinate: angles})
    state = MusclePaths(model).evaluate(q)
    return angles, state.moment_arm[:, :, model.coordinate_names.index(coordinate)]


def _fibre_lengths(model: MusculoskeletalModel, q: np.ndarray) -> tuple[np.ndarray, ...]:
    """Muscle-tendon lengths and rigid-tendon normalised fibre lengths (OpenSim's
    calcInextensibleTendonActiveFiberForce geometry)."""
    length = MusclePaths(model).evaluate(q).length
    muscles = MillardMuscles([m.mechanics for m in model.muscles])
    fibre, _, _ = muscles.rigid_tendon_fiber_kinematics(length, np.zeros_like(length))
    return length, fibre / muscles.optimal_fiber_length


# ----------------------------------------------------------------------------------------
# Names, masses, inertias
# ----------------------------------------------------------------------------------------

def test_every_number_names_its_source():
    """Each constant the default model is built from (not the unit conversions, citation
    strings or the tables of citations and sources themselves) has a SOURCES entry, and no
    entry names a constant that is gone."""
    kept = {"MM", "DEG", "CITATIONS", "SOURCES"}
    numbers = {n for n, v in vars(data).items()
               if n.isupper() and n not in kept and not isinstance(v, str)}
    assert numbers - set(data.SOURCES) == set()
    assert set(data.SOURCES) - numbers == set()
    assert all(isinstance(text, str) and text.strip() for text in data.SOURCES.values())


def test_names_and_order_are_gait10dof18musc(model):
    assert model.coordinate_names == COORDINATES
    assert model.body_names == BODIES
    assert tuple(j.name for j in model.joints) == JOINTS
    assert model.muscle_names == MUSCLES
    kinds = {c.name: c.kind for c in model.coordinates}
    assert {n for n, k in kinds.items() if k == "translational"} == {"pelvis_tx", "pelvis_ty"}
    assert {m.type for m in model.muscles} == {"Millard2012EquilibriumMuscle"}
    knee = model.coordinate("knee_angle_r")
    assert knee.range == pytest.approx((-140 * DEG, 10 * DEG))


def test_names_match_subject01(model, subject):
    assert model.coordinate_names == subject.coordinate_names
    assert model.body_names == subject.body_names
    assert model.muscle_names == subject.muscle_names
    assert [j.name for j in model.joints] == [j.name for j in subject.joints]
    assert [c.kind for c in model.coordinates] == [c.kind for c in subject.coordinates]


@pytest.mark.parametrize("mass, height", [(72.6, data.REFERENCE_HEIGHT), (55.0, 1.60),
                                          (96.0, 1.95)])
def test_total_mass_is_body_mass_and_inertias_are_physical(mass, height):
    model = dm.default_model(body_mass=mass, height=height)
    assert math.isclose(model.total_mass, mass, rel_tol=1e-12)
    for body in model.bodies:
        principal = np.linalg.eigvalsh(body.inertia_matrix())
        assert body.mass > 0 and principal.min() > 0, body.name
        # a rigid body's principal moments obey the triangle inequality
        assert principal[0] + principal[1] >= principal[2] * (1 - 1e-12), body.name


def test_segments_are_de_levas(model):
    """Thigh and shank as de Leva's Table 4; the welded talus, calcn and toes together are
    exactly his foot (mass, centre of mass, inertia about it); the pelvis and torso carry
    the trunk, head and arms."""
    mass = model.total_mass
    bodies = {b.name: b for b in model.bodies}
    joints = {j.name: j for j in model.joints}
    thigh, shank, foot = (data.DE_LEVA_MALE[k] for k in ("thigh", "shank", "foot"))
    assert bodies["femur_r"].mass == pytest.approx(thigh.mass * mass)
    assert bodies["femur_r"].mass_center[1] == pytest.approx(-thigh.com * thigh.length)
    assert joints["knee_r"].parent.translation[1] == pytest.approx(-thigh.length)
    assert bodies["tibia_r"].mass_center[1] == pytest.approx(-shank.com * shank.length)
    assert joints["ankle_r"].parent.translation[1] == pytest.approx(-shank.length)
    izz = bodies["femur_r"].inertia_matrix()[2, 2]
    assert izz == pytest.approx(thigh.mass * mass * (thigh.gyration[1] * thigh.length) ** 2)

    # the foot, in the calcn frame
    to_calcn = {"calcn_r": np.zeros(3),
                "talus_r": -np.asarray(joints["subtalar_r"].parent.translation),
                "toes_r": np.asarray(joints["mtp_r"].parent.translation)}
    parts = [(bodies[n].mass, offset + bodies[n].mass_center, bodies[n].inertia_matrix())
             for n, offset in to_calcn.items()]
    m = sum(p[0] for p in parts)
    com = sum(p[0] * p[1] for p in parts) / m
    inertia = sum(i + mi * ((c - com) @ (c - com) * np.eye(3) - np.outer(c - com, c - com))
                  for mi, c, i in parts)
    assert m == pytest.approx(foot.mass * mass)
    assert com[0] == pytest.approx(foot.com * foot.length)
    sagittal, transverse, longitudinal = (m * (g * foot.length) ** 2 for g in foot.gyration)
    np.testing.assert_allclose(inertia, np.diag([longitudinal, sagittal, transverse]),
                               atol=1e-12)

    trunk = sum(data.DE_LEVA_MALE[k].mass for k in ("head", "upper_trunk", "middle_trunk"))
    arms = 2 * sum(data.DE_LEVA_MALE[k].mass for k in ("upper_arm", "forearm", "hand"))
    assert bodies["torso"].mass == pytest.approx((trunk + arms) * mass)
    assert bodies["pelvis"].mass == pytest.approx(data.DE_LEVA_MALE["lower_trunk"].mass * mass)


def test_the_soles_are_on_the_ground_at_the_default_pose(model):
    motion = Skeleton(model).motion(_pose(model))
    for side in "rl":
        heel = motion.p[0, model.body_names.index(f"calcn_{side}")]
        assert abs(heel[1]) < 1e-12
        np.testing.assert_allclose(motion.R[0, model.body_names.index(f"calcn_{side}")],
                                   np.eye(3), atol=1e-15)


# ----------------------------------------------------------------------------------------
# Knee: rolling condyle and patella
# ----------------------------------------------------------------------------------------

def _knee_splines(model: MusculoskeletalModel):
    knee = next(j for j in model.joints if j.name == "knee_r")
    return knee.spatial_transform[3].function, knee.spatial_transform[4].function


def test_the_flexion_axis_rolls_back_at_constant_height(model):
    """Yamaguchi & Zajac's rolling-gliding condyle on a flat plateau: in the tibia frame
    the femoral flexion axis stays at the KJC's height and moves back linearly, ROLLBACK
    over 120° (to 1 µm between the SimmSplines' 10° knots, over the knee's range)."""
    fx, fy = _knee_splines(model)
    theta = np.linspace(-140, 10, 301) * DEG
    p = np.stack([fx.value(theta), fy.value(theta)], axis=1)
    # the femoral knee-frame origin in the tibia frame: −Rz(θ)ᵀ p
    c, s = np.cos(theta), np.sin(theta)
    axis = -np.stack([c * p[:, 0] + s * p[:, 1], -s * p[:, 0] + c * p[:, 1]], axis=1)
    np.testing.assert_allclose(axis[:, 1], 0.0, atol=1e-6)
    np.testing.assert_allclose(axis[:, 0], data.ROLLBACK * theta / data.ROLLBACK_SPAN, atol=1e-6)


def test_the_patella_keeps_its_tendon_length_and_rides_the_trochlea(model):
    """The quadriceps' moving insertion, taken through the model's own splines into the
    femur's knee frame, stays PATELLA_TO_TUBEROSITY from the tuberosity and on its track
    round the groove (to 0.1 mm between the 10° knots, 1e-9 m at them)."""
    vasti = next(m for m in model.muscles if m.name == "vasti_r")
    patella = vasti.points[-1]
    assert isinstance(patella, MovingPathPoint) and patella.body == "tibia_r"
    fx, fy = _knee_splines(model)
    tuberosity = np.array([data.TUBEROSITY_ANTERIOR,
                           -data.FLEXION_FACET_RADIUS - data.TUBEROSITY_BELOW_PLATEAU])
    centre = np.asarray(data.TROCHLEAR_GROOVE_CENTRE)
    for theta, tol in ((np.linspace(-140, 10, 151) * DEG, 1e-4),
                       (np.arange(-140, 10.5, 10) * DEG, 1e-9)):
        local = np.stack([patella.x_location.value(theta), patella.y_location.value(theta)], 1)
        c, s = np.cos(theta)[:, None], np.sin(theta)[:, None]
        shift = np.stack([fx.value(theta), fy.value(theta)], 1)

        def to_knee(v):
            return shift + np.hstack([c * v[:, :1] - s * v[:, 1:],
                                      s * v[:, :1] + c * v[:, 1:]])

        gap = np.linalg.norm(local - tuberosity, axis=1) - data.PATELLA_TO_TUBEROSITY
        np.testing.assert_allclose(gap, 0.0, atol=tol)
        in_knee = to_knee(local)
        on_circle = in_knee[:, 1] < centre[1]
        radius = np.linalg.norm(in_knee[on_circle] - centre, axis=1)
        np.testing.assert_allclose(radius, data.PATELLA_TRACK_RADIUS, atol=tol)
        np.testing.assert_allclose(in_knee[~on_circle, 0], centre[0] + data.PATELLA_TRACK_RADIUS,
                                   atol=tol)


@pytest.mark.parametrize("muscle", ["vasti_r", "rect_fem_l"])
def test_the_tendon_joins_the_trochlea_without_a_jump_in_length(model, muscle):
    m = next(x for x in model.muscles if x.name == muscle)
    wrap = next(p for p in m.points if isinstance(p, ConditionalPathPoint))
    lo, onset = wrap.range
    assert lo < -120 * DEG and -90 * DEG < onset < -30 * DEG
    q = _pose(model, 2, **{wrap.coordinate: np.array([onset + 1e-7, onset - 1e-7]) / DEG})
    length = MusclePaths(model).evaluate(q).length[:, model.muscle_names.index(muscle)]
    assert abs(length[1] - length[0]) < 1e-7


# ----------------------------------------------------------------------------------------
# Moment arms
# ----------------------------------------------------------------------------------------

def test_each_muscle_moves_only_the_joints_it_spans(model):
    q = _pose(model, 1, hip_flexion_r=20, knee_angle_r=-40, ankle_angle_r=5,
              hip_flexion_l=-10, knee_angle_l=-70, ankle_angle_l=-10)
    arms = MusclePaths(model).evaluate(q).moment_arm[0]
    for i, name in enumerate(model.muscle_names):
        muscle, side = name.rsplit("_", 1)
        spanned = {f"{c}_{side}" for c in SPANS[muscle]}
        for j, coordinate in enumerate(model.coordinate_names):
            if coordinate in spanned:
                assert abs(arms[i, j]) > 5e-3, (name, coordinate)
            elif not coordinate.startswith("pelvis") and coordinate != "lumbar_extension":
                assert abs(arms[i, j]) < 1e-12, (name, coordinate)


# muscle, coordinate, sign (+: extends the knee, flexes the hip, dorsiflexes), range over
# which the sign holds (deg), range and published band of the peak |r| (cm). Straight lines
# with no wrap surface cross the knee axis in the deepest flexion: the hamstrings beyond
# ≈ 135°, the gastrocnemius beyond ≈ 120° (gait10dof18musc's do so too).
MOMENT_ARMS = [
    ("rect_fem", "knee_angle", +1, (-140, 10), (-90, 0), (3.5, 5.0)),
    ("vasti", "knee_angle", +1, (-140, 10), (-90, 0), (3.5, 5.0)),
    ("hamstrings", "knee_angle", -1, (-130, 10), (-90, 0), (2.0, 4.5)),
    ("bifemsh", "knee_angle", -1, (-140, 10), (-90, 0), (1.5, 4.5)),
    ("gastroc", "knee_angle", -1, (-110, 10), (-90, 0), (1.0, 3.5)),
    ("gastroc", "ankle_angle", -1, (-50, 30), (-20, 15), (4.0, 6.5)),
    ("soleus", "ankle_angle", -1, (-50, 30), (-20, 15), (4.0, 6.5)),
    ("tib_ant", "ankle_angle", +1, (-50, 30), (-20, 15), (3.0, 5.0)),
    ("glut_max", "hip_flexion", -1, (-30, 90), (-15, 60), (4.0, 8.0)),
    ("hamstrings", "hip_flexion", -1, (-30, 90), (-15, 60), (4.0, 8.0)),
    ("iliopsoas", "hip_flexion", +1, (-30, 90), (-15, 60), (1.5, 5.5)),
    ("rect_fem", "hip_flexion", +1, (-30, 90), (-15, 60), (1.5, 5.5)),
]


@pytest.mark.parametrize("muscle, coordinate, sign, whole, near, band", MOMENT_ARMS,
                         ids=[f"{m}-{c}" for m, c, *_ in MOMENT_ARMS])
def test_moment_arms_have_their_sign_and_published_size(model, muscle, coordinate, sign,
                                                        whole, near, band):
    for side in "rl":
        i = model.muscle_names.index(f"{muscle}_{side}")
        _, arms = _sweep(model, f"{coordinate}_{side}", *whole)
        assert np.all(sign * arms[:, i] > 0), (side, arms[:, i])
        _, arms = _sweep(model, f"{coordinate}_{side}", *near)
        peak = 100 * np.abs(arms[:, i]).max()
        assert band[0] <= peak <= band[1], (side, peak)


def test_moment_arms_are_minus_the_length_derivative(model):
    q = _pose(model, 3, hip_flexion_r=[10, 60, -20], knee_angle_r=[-15, -75, -110],
              ankle_angle_r=[5, 20, -30])
    paths = MusclePaths(model)
    arms = paths.evaluate(q).moment_arm
    h = 1e-6
    for j in range(q.shape[1]):
        step = np.zeros(q.shape[1])
        step[j] = h
        numeric = -(paths.evaluate(q + step).length
                    - paths.evaluate(q - step).length) / (2 * h)
        np.testing.assert_allclose(arms[:, :, j], numeric, atol=1e-7)


# ----------------------------------------------------------------------------------------
# Fibre lengths
# ----------------------------------------------------------------------------------------

@pytest.mark.parametrize("height", [data.REFERENCE_HEIGHT, 1.9])
def test_fibres_work_on_the_force_length_curve_in_the_design_activities(height):
    """Rigid-tendon fibres (l_M = √(h² + (l_MT − l_TS)²), OpenSim's static optimization)
    stay within 0.5-1.6 optimal lengths in walking and the lunge, at any height; in seated
    knee extension (hips at 90°) the vasti, which hold the leg, do too."""
    model = dm.default_model(height=height)
    for name, frames in data.DESIGN_ACTIVITIES.items():
        length, fibre = _fibre_lengths(model, dm.design_poses(model, frames))
        assert length.min() > 0
        assert 0.5 < fibre.min() and fibre.max() < 1.6, (name, fibre.min(0), fibre.max(0))
    seated = dm.design_poses(model, ((90.0, -90.0, 0.0), (90.0, 0.0, 0.0)))
    _, fibre = _fibre_lengths(model, seated)
    vasti = [model.muscle_names.index(f"vasti_{s}") for s in "rl"]
    assert 0.5 < fibre[:, vasti].min() and fibre[:, vasti].max() < 1.6


def test_fibres_work_on_the_force_length_curve_in_subject01_walk(model):
    require_files(IK)
    from orchestrator.importers.osim_motion import read_osim_motion
    _, q = read_osim_motion(IK, model)
    length, fibre = _fibre_lengths(model, q)
    assert length.min() > 0
    assert 0.5 < fibre.min() and fibre.max() < 1.6, (fibre.min(0), fibre.max(0))


def test_height_scales_the_geometry_and_not_the_masses(model):
    tall = dm.default_model(height=1.9)
    s = 1.9 / data.REFERENCE_HEIGHT
    q = _pose(model, 3, hip_flexion_r=[0, 30, 70], knee_angle_r=[0, -45, -100],
              ankle_angle_r=[0, 10, -20])
    a, b = MusclePaths(model).evaluate(q), MusclePaths(tall).evaluate(q)
    np.testing.assert_allclose(b.length, s * a.length, rtol=1e-12)
    np.testing.assert_allclose(b.moment_arm[:, :, 3:], s * a.moment_arm[:, :, 3:], rtol=1e-9,
                               atol=1e-15)
    assert [x.mass for x in tall.bodies] == pytest.approx([x.mass for x in model.bodies])
    for m, n in zip(model.muscles, tall.muscles):
        assert n.mechanics.optimal_fiber_length == pytest.approx(
            s * m.mechanics.optimal_fiber_length)
        assert n.mechanics.max_isometric_force == m.mechanics.max_isometric_force


# ----------------------------------------------------------------------------------------
# Inverse dynamics of quasi-static poses
# ----------------------------------------------------------------------------------------

def _rz(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def test_standing_on_both_feet_needs_no_residuals_and_the_lever_moments(model):
    """Standing still at the default pose on ground reactions of half the weight each,
    under the whole-body centre of mass: the pelvis needs no residual force or moment, and
    each joint's moment is the gravity and reaction moment of what lies below it, summed
    by hand from the joint offsets (all rotations are the identity at this pose)."""
    bodies = {b.name: b for b in model.bodies}
    origin = {"ground": np.zeros(3)}
    for joint in model.joints:                      # parents come first in this model
        offset = np.asarray(joint.parent.translation)
        if joint.name == "ground_pelvis":
            offset = offset + [0.0, model.coordinate("pelvis_ty").default_value, 0.0]
        origin[joint.child.body] = origin[joint.parent.body] + offset
    com = {n: origin[n] + np.asarray(b.mass_center) for n, b in bodies.items()}
    mass = model.total_mass
    centre = sum(bodies[n].mass * com[n] for n in bodies) / mass
    loads = [ExternalLoad(f"grf_{s}", f"calcn_{s}", np.array([0.0]),
                          np.array([[0.0, 0.5 * mass * G, 0.0]]),
                          np.array([[centre[0], 0.0, origin[f"calcn_{s}"][2]]]),
                          np.zeros((1, 3))) for s in "rl"]
    q = _pose(model)
    zero = np.zeros_like(q)
    tau = dict(zip(model.coordinate_names, inverse_dynamics(model, q, zero, zero, loads)[0]))
    for residual in ("pelvis_tilt", "pelvis_tx", "pelvis_ty"):
        assert abs(tau[residual]) < 1e-9 * mass * G
    fx, fy = _knee_splines(model)
    slide = float(fy.derivative(np.array([0.0]))[0])     # ∂y of the tibia per radian
    for side in "rl":
        leg = [f"{b}_{side}" for b in ("femur", "tibia", "talus", "calcn", "toes")]

        def lever(below, about, extra=0.0):
            weight = sum(bodies[b].mass * G * (com[b][0] - about + extra) for b in below)
            return weight - 0.5 * mass * G * (centre[0] - about + extra)

        assert tau[f"hip_flexion_{side}"] == pytest.approx(
            lever(leg, origin[leg[0]][0]), abs=1e-9)
        assert tau[f"knee_angle_{side}"] == pytest.approx(
            lever(leg[1:], origin[leg[1]][0], slide), abs=1e-9)
        assert tau[f"ankle_angle_{side}"] == pytest.approx(
            lever(leg[2:], origin[leg[2]][0]), abs=1e-9)
    assert tau["lumbar_extension"] == pytest.approx(
        bodies["torso"].mass * G * (com["torso"][0] - origin["torso"][0]), abs=1e-9)


@pytest.mark.parametrize("knee", [0.0, -30.0, -60.0, -90.0])
def test_seated_knee_extension_holds_the_shank_against_gravity(model, knee):
    """Sitting (right hip at 90°) with the shank at ``knee``: the knee moment is the
    weight of shank and foot times their lever about the moving knee, by hand."""
    bodies = {b.name: b for b in model.bodies}
    joints = {j.name: j for j in model.joints}
    theta = knee * DEG
    femur = _rz(90 * DEG)
    tibia = femur @ _rz(theta)
    fx, fy = _knee_splines(model)
    shift = np.array([float(fx.value(np.array([theta]))[0]),
                      float(fy.value(np.array([theta]))[0]), 0.0])
    tibia_origin = femur @ (np.asarray(joints["knee_r"].parent.translation) + shift)
    # body origins in the tibia frame
    talus = np.asarray(joints["ankle_r"].parent.translation)
    calcn = talus + joints["subtalar_r"].parent.translation
    toes = calcn + joints["mtp_r"].parent.translation
    below = {"tibia_r": np.zeros(3), "talus_r": talus, "calcn_r": calcn, "toes_r": toes}
    x_slide = float(fx.derivative(np.array([theta]))[0])   # femoral x is vertical here
    expected = sum(bodies[b].mass * G * ((tibia @ (o + bodies[b].mass_center))[0] + x_slide)
                   for b, o in below.items())
    expected_hip = sum(bodies[b].mass * G
                       * (tibia_origin + tibia @ (o + bodies[b].mass_center))[0]
                       for b, o in below.items())
    expected_hip += bodies["femur_r"].mass * G * (femur @ bodies["femur_r"].mass_center)[0]
    q = _pose(model, hip_flexion_r=90.0, knee_angle_r=knee)
    zero = np.zeros_like(q)
    tau = dict(zip(model.coordinate_names, inverse_dynamics(model, q, zero, zero)[0]))
    assert tau["knee_angle_r"] == pytest.approx(expected, rel=1e-12, abs=1e-9)
    assert tau["hip_flexion_r"] == pytest.approx(expected_hip, rel=1e-12, abs=1e-9)


# ----------------------------------------------------------------------------------------
# Plain data and subject01
# ----------------------------------------------------------------------------------------

def test_model_round_trips_through_json(model):
    again = MusculoskeletalModel.from_dict(json.loads(json.dumps(model.to_dict())))
    assert again == model
    q = _pose(model, 2, knee_angle_r=[-20, -100], hip_flexion_l=[40, -10])
    a, b = MusclePaths(model).evaluate(q), MusclePaths(again).evaluate(q)
    assert np.array_equal(a.length, b.length) and np.array_equal(a.moment_arm, b.moment_arm)


KNEE_MUSCLES = ("rect_fem", "vasti", "hamstrings", "bifemsh", "gastroc")


def test_knee_moment_arms_are_near_subject01s(model, subject):
    """A sanity comparison, not a copy: over 0-90° knee flexion each knee muscle's moment
    arm curve is within 35 % (RMS, of subject01's peak |r|) of gait10dof18musc's
    subject01.osim, same sign everywhere."""
    for side in "rl":
        _, ours = _sweep(model, f"knee_angle_{side}", -90, 0, 46)
        _, theirs = _sweep(subject, f"knee_angle_{side}", -90, 0, 46)
        for muscle in KNEE_MUSCLES:
            i = model.muscle_names.index(f"{muscle}_{side}")
            peak = np.abs(theirs[:, i]).max()
            rms = np.sqrt(np.mean((ours[:, i] - theirs[:, i]) ** 2))
            assert np.all(np.sign(ours[:, i]) == np.sign(theirs[:, i])), muscle
            assert rms <= 0.35 * peak, (muscle, rms / peak)
