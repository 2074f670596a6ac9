"""The embedded default lower-limb model: gait10dof18musc's names, built from published data.

``default_model()`` returns a 10-DOF sagittal-plane model with exactly the coordinates,
bodies, joints and muscles (names and order) of OpenSim's gait10dof18musc, so a scenario can
use it in place of an imported ``subject01.osim`` unchanged. Nothing is taken from that
file: every number below is a named constant with its source in ``SOURCES``; "≈" there marks
a value quoted from memory of the paper (not checked against the original) or a placement
that is kneecosim's, within the anatomy cited.

Frames and signs (OpenSim's gait models)
----------------------------------------
x anterior, y superior, z to the right in every body at the neutral pose, both legs alike;
hip_flexion > 0 flexes, knee_angle < 0 flexes, ankle_angle > 0 dorsiflexes,
lumbar_extension > 0 extends (all rotations about +z). Body origins: pelvis at the midpoint
of the anterior superior iliac spines (ASIS), femur at the hip joint centre (HJC), tibia at
the knee joint centre (KJC: the femoral flexion axis at full extension), talus at the ankle
joint centre, calcn at the heel on the sole, toes at the metatarsophalangeal joint (MTP),
torso at the lumbar joint. At the default pose the soles are on the ground (y = 0).

Segments: de Leva (1996), males
-------------------------------
Masses, lengths, centres of mass and radii of gyration (``DE_LEVA_MALE``); lengths scale
with ``height / REFERENCE_HEIGHT``, masses with ``body_mass``. The pelvis is his lower trunk
(OMPH–MIDH), the torso his head, upper and middle trunk and both arms hanging at the sides
(parallel-axis theorem), and his foot is split over talus, calcn and toes so that the three,
welded together, are exactly his foot. Radii about the sagittal, transverse and
longitudinal axes go to x, z and y (to y, z and x for the foot, whose long axis is x).

Joints: Delp et al. (1990), Yamaguchi & Zajac (1989)
----------------------------------------------------
ground_pelvis is planar (tilt, tx, ty); hip, ankle and back are pins about z (Delp's hip
and ankle in the sagittal plane); subtalar and mtp are welded. The knee is a CustomJoint as
in Delp's model: flexion about z and tibial translations that are SimmSplines of the knee
angle, after Yamaguchi & Zajac's planar knee: the femoral condyle rolls and glides on a flat
tibial plateau, so the flexion axis stays ``FLEXION_FACET_RADIUS`` above the plateau and
moves back on the tibia by ``ROLLBACK`` over ``ROLLBACK_SPAN`` (``knee_translation``).

Muscle paths
------------
Straight lines between points placed on the segments (``ATTACHMENTS``: metres at the
reference stature, scaled with height, left side mirrored). The quadriceps (rect_fem, vasti)
insert at a MovingPathPoint on the tibia: Yamaguchi & Zajac's patella, a point that slides
on the trochlea and is held to the tibial tuberosity by the inextensible patellar tendon
(``patella_location``, sampled every 10°). With a frictionless patella, −∂L/∂θ is then
the quadriceps' true knee moment arm (virtual work). In deep flexion a ConditionalPathPoint
lays their tendon over the trochlea; it switches on at the knee angle where it lies on the
line to the patella (``wrap_onset``; rect_fem: at the neutral hip), so the length does not
jump. Other paths have no wrapping: in the deepest flexion the hamstrings' and the
gastrocnemius' lines pass close to the knee axis (their moment arms fall to ≈ 0 at ≈ 135°
and 120°), as gait10dof18musc's do.

Muscle parameters
-----------------
Maximum isometric force σ·PCSA (σ: Arnold et al. 2010), optimal fibre length and pennation
from Ward et al. (2009), lumped as gait10dof18musc lumps its muscles (``LUMPED``: areas
summed, fibre length and pennation PCSA-weighted), fibre lengths scaled by
``height / WARD_HEIGHT``. Tendon slack length is kneecosim's rule: the rigid-tendon fibre
(fixed-width pennation, as OpenSim's static optimization takes it) is at its optimal length
in the middle of the muscle-tendon length range the muscle covers in ``DESIGN_ACTIVITIES``
(walking; a lunge or squat to 130° knee flexion), so it works on its force-length plateau
there. Forces are not scaled with body mass (as OpenSim's scale tool does not); curves and
activation dynamics keep OpenSim 4.6's Millard2012EquilibriumMuscle defaults.
"""
from __future__ import annotations

import math
from typing import Callable

import numpy as np
from scipy.optimize import brentq

from .default_model_data import (ANKLE_HEIGHT, ARNOLD, ATTACHMENTS, BELL, CITATIONS, COORDINATES,
                                 DEG, DELP, DESIGN_ACTIVITIES, DE_LEVA, DE_LEVA_MALE,
                                 FLEXION_FACET_RADIUS, FOOT_AXIS_HEIGHT, FREEMAN, HEEL_BEHIND_ANKLE,
                                 HIP_CENTRE_FRACTIONS, INTER_ASIS_DISTANCE, LUMPED, MTP_FROM_HEEL,
                                 MTP_HEIGHT, PATELLA_TO_TUBEROSITY, PATELLA_TRACK_RADIUS,
                                 QUADRICEPS_TENDON_HALF_THICKNESS, REFERENCE_HEIGHT, ROLLBACK,
                                 ROLLBACK_SPAN, SHOULDER_BELOW_CERVICALE, SHOULDER_HALF_WIDTH,
                                 SOURCES, SPECIFIC_TENSION, TALUS_RADIUS, TALUS_SHARE, TOES_HEIGHT,
                                 TOES_SHARE, TROCHLEAR_GROOVE_CENTRE, TROCHLEAR_GROOVE_RADIUS,
                                 TROCHLEAR_WRAP_ANGLE, TUBEROSITY_ANTERIOR,
                                 TUBEROSITY_BELOW_PLATEAU, WARD, WARD_ARCHITECTURE, WARD_HEIGHT,
                                 WINTER, YAMAGUCHI_ZAJAC)
from .functions import Constant, LinearFunction, SimmSpline
from .model import (AnyPathPoint, Body, ConditionalPathPoint, Coordinate, Frame, Joint,
                    MovingPathPoint, Muscle, MusculoskeletalModel, PathPoint, TransformAxis)
from .muscles import MillardParameters
from .paths import MusclePaths

__all__ = ["default_model", "design_poses", "knee_translation", "patella_location",
           "wrap_onset", "CITATIONS", "SOURCES"]


def default_model(body_mass: float = 72.6, height: float = REFERENCE_HEIGHT
                  ) -> MusculoskeletalModel:
    """The embedded lower-limb model of a man of ``body_mass`` (kg) and ``height`` (m):
    de Leva's segments scaled to both, muscle paths and fibre lengths to the height."""
    if not (body_mass > 0.0 and height > 0.0):
        raise ValueError(f"body_mass and height must be positive, got {body_mass}, {height}")
    s = height / REFERENCE_HEIGHT
    bodies, joints = _bodies(body_mass, s), _joints(s)
    # the paths do not depend on the tendons, whose slack lengths come from the paths
    unset = {name: _parameters(name, s, 0.0) for name in LUMPED}
    geometry = MusculoskeletalModel("geometry", bodies, joints,
                                    _muscles(s, lambda name, side: unset[name]))
    slack = _tendon_slack_lengths(geometry)
    muscles = _muscles(s, lambda name, side: _parameters(name, s, slack[f"{name}_{side}"]))
    return MusculoskeletalModel(
        "kneecosim_lower_limb", bodies, joints, muscles,
        source=f"units.musculoskeletal.default_model(body_mass={body_mass:g}, "
               f"height={height:g})",
        credits="; ".join((DE_LEVA, DELP, YAMAGUCHI_ZAJAC, FREEMAN, BELL, WINTER, WARD,
                           ARNOLD)))


def design_poses(model: MusculoskeletalModel,
                 keyframes: tuple[tuple[float, float, float], ...], n: int = 10) -> np.ndarray:
    """Both legs through (hip flexion, knee angle, ankle angle) keyframes in degrees, ``n``
    poses per stretch between two, the other coordinates at their defaults: (frames,
    coordinates) in model order."""
    names = model.coordinate_names
    frames = np.asarray(keyframes, dtype=float)
    u = np.linspace(0.0, 1.0, n, endpoint=False)[:, None]
    angles = np.vstack([a + u * (b - a) for a, b in zip(frames[:-1], frames[1:])]
                       + [frames[-1:]])
    q = np.tile([c.default_value for c in model.coordinates], (len(angles), 1))
    for side in "rl":
        for k, joint in enumerate(("hip_flexion", "knee_angle", "ankle_angle")):
            q[:, names.index(f"{joint}_{side}")] = angles[:, k] * DEG
    return q


# =============================================================================================
# Segments
# =============================================================================================

Mass = tuple[float, np.ndarray, np.ndarray]       # mass, centre of mass, inertia about it


def _principal(mass: float, length: float, gyration: tuple[float, float, float],
               foot: bool = False) -> np.ndarray:
    """Inertia about the centre of mass from de Leva's radii about the sagittal, transverse
    and longitudinal axes: x, z, y (the foot: y, z, x)."""
    sagittal, transverse, longitudinal = (mass * (g * length) ** 2 for g in gyration)
    if foot:
        return np.diag([longitudinal, sagittal, transverse])
    return np.diag([sagittal, longitudinal, transverse])


def _shift(inertia: np.ndarray, mass: float, offset: np.ndarray) -> np.ndarray:
    """Parallel-axis theorem: the inertia about a point ``offset`` from the mass centre."""
    d = np.asarray(offset, dtype=float)
    return inertia + mass * (d @ d * np.eye(3) - np.outer(d, d))


def _composite(parts: list[Mass]) -> Mass:
    mass = sum(m for m, _, _ in parts)
    com = sum(m * c for m, c, _ in parts) / mass
    return mass, com, sum(_shift(i, m, c - com) for m, c, i in parts)


def _segment(name: str, body_mass: float, s: float, top: np.ndarray) -> Mass:
    """A de Leva segment hanging straight down from its first endpoint ``top``."""
    seg = DE_LEVA_MALE[name]
    mass, length = body_mass * seg.mass, s * seg.length
    return (mass, top - np.array([0.0, seg.com * length, 0.0]),
            _principal(mass, length, seg.gyration))


def _body(name: str, mass: float, com: np.ndarray, inertia: np.ndarray) -> Body:
    return Body(name, mass, tuple(com), (inertia[0, 0], inertia[1, 1], inertia[2, 2],
                                         inertia[0, 1], inertia[0, 2], inertia[1, 2]))


def _hip_centre(s: float) -> np.ndarray:
    """Right HJC in the pelvis frame (Bell et al. 1990)."""
    return s * INTER_ASIS_DISTANCE * np.asarray(HIP_CENTRE_FRACTIONS)


def _lumbar_joint(s: float) -> np.ndarray:
    # de Leva's lower trunk runs from the hips' midpoint (MIDH) up to OMPH: the lumbar
    # joint is put at OMPH, straight above MIDH
    return _hip_centre(s) * [1.0, 1.0, 0.0] + [0.0, s * DE_LEVA_MALE["lower_trunk"].length,
                                               0.0]


def _bodies(body_mass: float, s: float) -> tuple[Body, ...]:
    """gait10dof18musc's bodies in its order: pelvis, right leg, left leg, torso."""
    leg = (("femur", _segment("thigh", body_mass, s, np.zeros(3))),
           ("tibia", _segment("shank", body_mass, s, np.zeros(3))),
           *zip(("talus", "calcn", "toes"), _foot(body_mass, s)))
    out = [_body("pelvis", *_segment("lower_trunk", body_mass, s, _lumbar_joint(s)))]
    for side, sign in (("r", 1.0), ("l", -1.0)):
        mirror = np.array([1.0, 1.0, sign])
        for name, (m, c, i) in leg:
            # mirroring z turns the xz and yz products of inertia over
            out.append(_body(f"{name}_{side}", m, c * mirror, i * np.outer(mirror, mirror)))
    return (*out, _body("torso", *_torso(body_mass, s)))


def _torso(body_mass: float, s: float) -> Mass:
    """Head, upper and middle trunk stacked on the lumbar joint (OMPH, the frame's origin),
    the arms hanging at the sides from the glenohumeral centres."""
    middle_top = s * DE_LEVA_MALE["middle_trunk"].length
    cervicale = middle_top + s * DE_LEVA_MALE["upper_trunk"].length
    vertex = cervicale + s * DE_LEVA_MALE["head"].length
    parts = [_segment(name, body_mass, s, np.array([0.0, top, 0.0])) for name, top in
             (("head", vertex), ("upper_trunk", cervicale), ("middle_trunk", middle_top))]
    shoulder = cervicale - SHOULDER_BELOW_CERVICALE * s * DE_LEVA_MALE["upper_trunk"].length
    for sign in (1.0, -1.0):
        top = np.array([0.0, shoulder, sign * s * SHOULDER_HALF_WIDTH])
        for name in ("upper_arm", "forearm", "hand"):
            parts.append(_segment(name, body_mass, s, top))
            top = top - [0.0, s * DE_LEVA_MALE[name].length, 0.0]
    return _composite(parts)


def _ankle_in_calcn(s: float) -> np.ndarray:
    return s * np.array([HEEL_BEHIND_ANKLE, ANKLE_HEIGHT, 0.0])


def _mtp_in_calcn(s: float) -> np.ndarray:
    return s * np.array([MTP_FROM_HEEL, MTP_HEIGHT, 0.0])


def _foot(body_mass: float, s: float) -> tuple[Mass, Mass, Mass]:
    """de Leva's foot as talus (sphere at the ankle centre), toes (slab in front of the MTP)
    and calcn (the rest, so that the three make exactly his foot), each in its own frame."""
    seg = DE_LEVA_MALE["foot"]
    mass, length = body_mass * seg.mass, s * seg.length
    # in the calcn frame (heel on the sole)
    foot_com = np.array([seg.com * length, s * FOOT_AXIS_HEIGHT, 0.0])
    foot_inertia = _principal(mass, length, seg.gyration, foot=True)
    ankle, mtp = _ankle_in_calcn(s), _mtp_in_calcn(s)
    m_talus, m_toes = TALUS_SHARE * mass, TOES_SHARE * mass
    talus_inertia = 0.4 * m_talus * (s * TALUS_RADIUS) ** 2 * np.eye(3)
    toe_length, toe_height = length - mtp[0], s * TOES_HEIGHT
    toes_com = np.array([0.5 * toe_length, 0.5 * toe_height - mtp[1], 0.0])   # toes frame
    toes_inertia = m_toes / 12.0 * np.diag([toe_height ** 2, toe_length ** 2,
                                            toe_length ** 2 + toe_height ** 2])
    m_calcn = mass - m_talus - m_toes
    calcn_com = (mass * foot_com - m_talus * ankle - m_toes * (mtp + toes_com)) / m_calcn
    calcn_about_foot_com = (foot_inertia - _shift(talus_inertia, m_talus, ankle - foot_com)
                            - _shift(toes_inertia, m_toes, mtp + toes_com - foot_com))
    calcn_inertia = _shift(calcn_about_foot_com, -m_calcn, calcn_com - foot_com)
    return ((m_talus, np.zeros(3), talus_inertia), (m_calcn, calcn_com, calcn_inertia),
            (m_toes, toes_com, toes_inertia))


# =============================================================================================
# Joints
# =============================================================================================

_X, _Y, _Z = (1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)
#: the knee's spline knots: every 10° over its range
_KNOTS = tuple(float(a) for a in np.arange(-140.0, 10.5, 10.0) * DEG)


def knee_translation(knee_angle: np.ndarray | float, s: float = 1.0) -> np.ndarray:
    """The tibia origin in the femur's knee frame (..., 2): −Rz(θ)·(c(θ), 0) with the
    flexion axis at c(θ) = ROLLBACK·θ/ROLLBACK_SPAN on the tibia (θ < 0 flexes, c < 0 is
    posterior: the femur rolls back)."""
    theta = np.asarray(knee_angle, dtype=float)
    c = s * ROLLBACK * theta / ROLLBACK_SPAN
    return np.stack([-c * np.cos(theta), -c * np.sin(theta)], axis=-1)


def _to_knee_frame(theta: float, tibia_point: np.ndarray, s: float) -> np.ndarray:
    """A tibia-frame point (x, y) in the femur's knee frame at knee angle θ."""
    c, n = math.cos(theta), math.sin(theta)
    x, y = tibia_point
    return knee_translation(theta, s) + np.array([c * x - n * y, n * x + c * y])


def _to_tibia(theta: float, knee_point: np.ndarray, s: float) -> np.ndarray:
    c, n = math.cos(theta), math.sin(theta)
    x, y = knee_point - knee_translation(theta, s)
    return np.array([c * x + n * y, -n * x + c * y])


def _coordinate(name: str, generic: str, default: float | None = None) -> Coordinate:
    (lo, hi), value = COORDINATES[generic]
    kind = "translational" if generic in ("pelvis_tx", "pelvis_ty") else "rotational"
    return Coordinate(name, kind, value if default is None else default, range=(lo, hi))


def _planar(name: str, parent: Frame, child: Frame, coordinates: tuple[Coordinate, ...],
            x: tuple, y: tuple) -> Joint:
    """A CustomJoint as OpenSim's gait models write their planar joints: rotation about z
    by the first coordinate, translations along x and y by (function, coordinate)."""
    identity, zero = LinearFunction(1.0, 0.0), Constant(0.0)
    return Joint(name, "CustomJoint", parent, child, coordinates, (
        TransformAxis("rotation1", _Z, identity, coordinates[0].name),
        TransformAxis("rotation2", _X, zero),
        TransformAxis("rotation3", _Y, zero),
        TransformAxis("translation1", _X, *x),
        TransformAxis("translation2", _Y, *y),
        TransformAxis("translation3", _Z, zero)))


def _joints(s: float) -> tuple[Joint, ...]:
    identity = LinearFunction(1.0, 0.0)
    shift = knee_translation(np.asarray(_KNOTS), s)
    knee_x = SimmSpline(_KNOTS, tuple(float(v) for v in shift[:, 0]))
    knee_y = SimmSpline(_KNOTS, tuple(float(v) for v in shift[:, 1]))
    thigh, shank = s * DE_LEVA_MALE["thigh"].length, s * DE_LEVA_MALE["shank"].length
    standing = thigh + shank + s * ANKLE_HEIGHT - _hip_centre(s)[1]
    tilt, tx, ty = (_coordinate("pelvis_tilt", "pelvis_tilt"),
                    _coordinate("pelvis_tx", "pelvis_tx"),
                    _coordinate("pelvis_ty", "pelvis_ty", standing))
    joints = [_planar("ground_pelvis", Frame("ground_offset", "ground"),
                      Frame("pelvis_offset", "pelvis"), (tilt, tx, ty),
                      (identity, tx.name), (identity, ty.name))]
    for side, sign in (("r", 1.0), ("l", -1.0)):
        knee = _coordinate(f"knee_angle_{side}", "knee_angle")
        femur, tibia, talus, calcn = (f"{b}_{side}" for b in ("femur", "tibia", "talus",
                                                              "calcn"))
        joints += [
            Joint(f"hip_{side}", "PinJoint",
                  Frame("pelvis_offset", "pelvis", tuple(_hip_centre(s) * [1.0, 1.0, sign])),
                  Frame(f"{femur}_offset", femur),
                  (_coordinate(f"hip_flexion_{side}", "hip_flexion"),)),
            _planar(f"knee_{side}", Frame(f"{femur}_offset", femur, (0.0, -thigh, 0.0)),
                    Frame(f"{tibia}_offset", tibia), (knee,), (knee_x, knee.name),
                    (knee_y, knee.name)),
            Joint(f"ankle_{side}", "PinJoint",
                  Frame(f"{tibia}_offset", tibia, (0.0, -shank, 0.0)),
                  Frame(f"{talus}_offset", talus),
                  (_coordinate(f"ankle_angle_{side}", "ankle_angle"),)),
            Joint(f"subtalar_{side}", "WeldJoint",
                  Frame(f"{talus}_offset", talus, tuple(-_ankle_in_calcn(s))),
                  Frame(f"{calcn}_offset", calcn)),
            Joint(f"mtp_{side}", "WeldJoint",
                  Frame(f"{calcn}_offset", calcn, tuple(_mtp_in_calcn(s))),
                  Frame(f"toes_{side}_offset", f"toes_{side}")),
        ]
    joints.append(Joint("back", "PinJoint",
                        Frame("pelvis_offset", "pelvis", tuple(_lumbar_joint(s))),
                        Frame("torso_offset", "torso"),
                        (_coordinate("lumbar_extension", "lumbar_extension"),)))
    return tuple(joints)


# =============================================================================================
# The patella and the tendon's wrapping point
# =============================================================================================

def _tuberosity(s: float) -> np.ndarray:
    return s * np.array([TUBEROSITY_ANTERIOR,
                         -FLEXION_FACET_RADIUS - TUBEROSITY_BELOW_PLATEAU])


def _track(u: float, s: float) -> np.ndarray:
    """The patella centre's track in the knee frame by arc length ``u`` from the front of
    the groove's (grown) circle: u < 0 straight up, u > 0 round the circle, down and back."""
    cx, cy = s * np.asarray(TROCHLEAR_GROOVE_CENTRE)
    r = s * PATELLA_TRACK_RADIUS
    if u <= 0.0:
        return np.array([cx + r, cy - u])
    return np.array([cx + r * math.cos(u / r), cy - r * math.sin(u / r)])


def patella_location(knee_angle: float, s: float = 1.0) -> np.ndarray:
    """The patella's centre in the femur's knee frame (x, y): on its trochlear track,
    PATELLA_TO_TUBEROSITY from the tibial tuberosity (the planar patellofemoral joint of
    Yamaguchi & Zajac 1989, with an inextensible patellar tendon)."""
    tuberosity = _to_knee_frame(knee_angle, _tuberosity(s), s)

    def gap(u: float) -> float:
        return float(np.linalg.norm(_track(u, s) - tuberosity) - s * PATELLA_TO_TUBEROSITY)

    # the distance falls steadily from high up the groove to past the circle's bottom
    return _track(brentq(gap, -0.2 * s, 0.7 * math.pi * s * PATELLA_TRACK_RADIUS,
                         xtol=1e-14), s)


def wrap_onset(via: np.ndarray, proximal: np.ndarray, distal: Callable[[float], np.ndarray],
               bracket: tuple[float, float]) -> float:
    """The knee angle in ``bracket`` at which ``via`` lies on the line from ``proximal`` to
    ``distal(knee angle)`` (all in the knee frame): where a conditional point at ``via``
    can join the path without a jump in its length."""
    def side(theta: float) -> float:
        d = distal(theta) - proximal
        return float(d[0] * (via[1] - proximal[1]) - d[1] * (via[0] - proximal[0]))

    return brentq(side, *bracket, xtol=1e-12)


# =============================================================================================
# Muscles
# =============================================================================================

def _architecture(name: str) -> tuple[float, float, float]:
    """A lumped muscle's maximum isometric force (N), optimal fibre length at WARD_HEIGHT
    (m) and pennation at optimal length (rad)."""
    parts = [WARD_ARCHITECTURE[p] for p in LUMPED[name]]
    area = sum(p.pcsa for p in parts)
    length = sum(p.pcsa * p.fiber_length for p in parts) / area
    pennation = sum(p.pcsa * p.pennation for p in parts) / area
    return SPECIFIC_TENSION * area, length * 1e-2, pennation * DEG


def _parameters(name: str, s: float, slack: float) -> MillardParameters:
    force, length, pennation = _architecture(name)
    return MillardParameters(max_isometric_force=force,
                             optimal_fiber_length=length * s * REFERENCE_HEIGHT / WARD_HEIGHT,
                             tendon_slack_length=slack, pennation_angle_at_optimal=pennation)


def _muscles(s: float, mechanics: Callable[[str, str], MillardParameters]
             ) -> tuple[Muscle, ...]:
    return tuple(Muscle(f"{name}_{side}", "Millard2012EquilibriumMuscle",
                        _path(name, side, s), mechanics(name, side))
                 for side in "rl" for name in LUMPED)


def _path(name: str, side: str, s: float) -> tuple[AnyPathPoint, ...]:
    sign = 1.0 if side == "r" else -1.0
    knee_frame = np.array([0.0, -DE_LEVA_MALE["thigh"].length, 0.0])
    points: list[AnyPathPoint] = []
    for k, (_, frame, location) in enumerate(ATTACHMENTS[name], start=1):
        label = f"{name}_{side}-P{k}"
        if frame == "patella":
            points.append(_patella_point(label, side, s, sign * s * location))
        elif frame == "trochlea":
            points.append(_trochlear_wrap(label, name, side, s))
        else:
            body = "femur" if frame == "knee" else frame
            offset = knee_frame if frame == "knee" else np.zeros(3)
            xyz = s * (np.asarray(location) + offset) * [1.0, 1.0, sign]
            points.append(PathPoint(label, body if body == "pelvis" else f"{body}_{side}",
                                    tuple(xyz)))
    return tuple(points)


def _patella_point(label: str, side: str, s: float, z: float) -> MovingPathPoint:
    """The patella in the tibia frame as SimmSplines of the knee angle."""
    xy = np.array([_to_tibia(t, patella_location(t, s), s) for t in _KNOTS])
    knee = f"knee_angle_{side}"
    return MovingPathPoint(label, Frame(f"tibia_{side}", f"tibia_{side}"),
                           SimmSpline(_KNOTS, tuple(float(v) for v in xy[:, 0])),
                           SimmSpline(_KNOTS, tuple(float(v) for v in xy[:, 1])),
                           Constant(z), knee, knee, None)


def _trochlear_wrap(label: str, muscle: str, side: str, s: float) -> ConditionalPathPoint:
    """The quadriceps tendon's point over the groove: in the path from the knee angle at
    which it lies on the straight line from the muscle's last point above the knee to the
    patella (rect_fem: at the neutral hip) into full flexion."""
    cx, cy = s * np.asarray(TROCHLEAR_GROOVE_CENTRE)
    r = s * (TROCHLEAR_GROOVE_RADIUS + QUADRICEPS_TENDON_HALF_THICKNESS)
    via = np.array([cx + r * math.cos(TROCHLEAR_WRAP_ANGLE),
                    cy + r * math.sin(TROCHLEAR_WRAP_ANGLE)])
    _, frame, location = ATTACHMENTS[muscle][-3]     # the last fixed point above the knee
    above = np.asarray(location[:2]) - (_hip_centre(1.0)[:2] if frame == "pelvis" else 0.0)
    above = s * (above + [0.0, DE_LEVA_MALE["thigh"].length])        # in the knee frame
    onset = wrap_onset(via, above, lambda t: patella_location(t, s), (-120.0 * DEG, 0.0))
    xyz = (via[0], via[1] - s * DE_LEVA_MALE["thigh"].length, 0.0)
    return ConditionalPathPoint(label, f"femur_{side}", xyz, f"knee_angle_{side}",
                                (-math.pi, onset))


def _tendon_slack_lengths(model: MusculoskeletalModel) -> dict[str, float]:
    """Each muscle's tendon slack length: its rigid-tendon fibre at optimal length
    (l_MT − l_TS = l_opt·cos φ_opt) in the middle of the muscle-tendon lengths it covers
    over DESIGN_ACTIVITIES."""
    q = np.vstack([design_poses(model, frames) for frames in DESIGN_ACTIVITIES.values()])
    lengths = MusclePaths(model).evaluate(q).length
    middle = 0.5 * (lengths.min(axis=0) + lengths.max(axis=0))
    return {m.name: float(mid - m.mechanics.optimal_fiber_length
                          * math.cos(m.mechanics.pennation_angle_at_optimal))
            for m, mid in zip(model.muscles, middle)}
