"""The Grand Challenge subject DM's fluoroscopic gait kinematics (``Fluoroscopic_Gait_Data.sto``,
Fregly et al., J Orthop Res 2012, as packaged by opensim-jam-org/jam-resources): what its
columns mean (their labels do not match their values) and the table of tibiofemoral
coordinates a scenario prescribes to the imported DM knee (``opensim_jam``)."""
from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np

from units.errors import InputError
from units.knee.kinematics import rotation_x, rotation_y, rotation_z, tf_coordinates

from ..table_files import RawTable, read_sto
from .frames import apply, inverse, pose
from .opensim_jam import read_jam_frames, read_jam_model

__all__ = ["grand_challenge_gait_mapping", "grand_challenge_gait_pose",
           "grand_challenge_gait_table"]

def grand_challenge_gait_mapping() -> dict[str, tuple[str, float]]:
    """Our tibiofemoral rotations → (column of ``Fluoroscopic_Gait_Data.sto``, sign), so that
    ``tf.flexion ≈ sign · file[column]`` (rad), likewise ``tf.varus`` (adduction) and
    ``tf.internal``, with ``units.knee.kinematics``' conventions for a right knee.

    The labels in the file are wrong; the values are the femoral component's pose in the
    tibial component's frame (``femur_implant`` in ``tibia_implant`` of DM.osim), whose axes
    are x posterior, y superior, z *medial* (DM.osim orients both implant frames ≈180° about
    y from the bone frames: orientations (-3.124, 0, -3.060) and (-3.089, 0.004, -3.072)
    rad; the femoral flange lies at x ≈ -30 mm in the STL). The rotation columns, in file
    order, are rotations about that frame's x, y, z axes:

    * ``knee_rot_r`` (-53°…-5°) is about z (the medial-lateral, flexion axis): the file's
      column *order* follows the axis order x, y, z, while its *names* follow DM's knee_r
      coordinate order flex, add, rot, whose first rotation is about z. A negative rotation
      of the femur about the medial axis is flexion, so flexion = -knee_rot_r: 5° at heel
      strike, 53° at 80 % of the cycle (swing), as gait demands. With the opposite sign the
      components separate (0.5-4 mm gaps, the largest in swing).
    * ``knee_flex_r`` (±1.7°) is about x (antero-posterior, varus-valgus) and ``knee_add_r``
      (-10°…+7°) about y (the tibial long axis, internal-external rotation). Magnitudes fit a
      conforming TKA (small varus-valgus, ±10° axial rotation); swapping the two doubles the
      femoral component's misfit on the insert over stance (mean |condylar gap| 1.1 mm vs
      0.45 mm) because ±10° of varus would lift a condyle.
    * Signs of those two: posing the meshes with θx = -knee_flex_r, θy = -knee_add_r,
      θz = +knee_rot_r fits best in unloaded swing, where both condyles should just touch
      (mean overlap 20 mm³ vs 27-77 mm³ for the other three sign pairs; medial-lateral gap
      imbalance 0.42 mm vs 0.5-1.2 mm). The femur rotating by θx about the posterior axis
      is varus, and by θy about the superior axis is external tibial rotation, hence
      varus = -knee_flex_r and internal = +knee_add_r. These two signs are the least
      certain part of the mapping; the packager's visualisation script
      (jam-resources exampleVisualizeFluoroscopy.m) uses the opposite sign for y.
    * The translations (knee_ant_r, knee_sup_r, knee_lat_r) are the femoral component
      origin along the tibial component's x (posterior), y, z (medial) axes: DM.osim's own
      default pose gives (-5.9, 40.8, -0.5) mm there, the file (-7.4, 41.7, -1.0) mm at heel
      strike. They are not Grood & Suntay translations; use ``grand_challenge_gait_pose``.

    The implant frames are tilted 3-5° from the bone frames, so these angles differ from
    Grood & Suntay angles of DM's anatomical (body) frames by up to ~1° in flexion and
    rotation and ~3° in varus; for exact values pose the bodies with
    ``grand_challenge_gait_pose`` and DM.osim's implant frames and use ``tf_coordinates``.
    """
    return {
        "tf.flexion": ("knee_rot_r", -1.0),
        "tf.varus": ("knee_flex_r", -1.0),
        "tf.internal": ("knee_add_r", 1.0),
    }


def grand_challenge_gait_pose(row: Mapping[str, float]) -> np.ndarray:
    """4x4 pose of DM's femoral component frame (``femur_implant``) in its tibial component
    frame (``tibia_implant``) from one row of ``Fluoroscopic_Gait_Data.sto`` (m, rad):
    ``R = Rx(-knee_flex_r) Ry(-knee_add_r) Rz(knee_rot_r)`` about the tibial component's
    axes, ``p = (knee_ant_r, knee_sup_r, knee_lat_r)`` along them. Evidence and conventions:
    ``grand_challenge_gait_mapping``. Tibia in femur (body frames):
    ``X_femur_implant @ inv(pose) @ inv(X_tibia_implant)`` with the frames of
    ``read_jam_frames``."""
    R = (rotation_x(-row["knee_flex_r"]) @ rotation_y(-row["knee_add_r"])
         @ rotation_z(row["knee_rot_r"]))
    return pose(R, np.array([row["knee_ant_r"], row["knee_sup_r"], row["knee_lat_r"]]))


def grand_challenge_gait_table(gait: Path, osim: Path, cycle_duration: float,
                               side: str = "right"):
    """``Fluoroscopic_Gait_Data.sto`` as a table of our Grood & Suntay tibiofemoral
    coordinates of DM's anatomical (body) frames, columns ``tf.flexion`` … ``tf.superior``
    (rad, m), over time in seconds (its percent of cycle × ``cycle_duration`` / 100): what a
    scenario prescribes to the imported DM knee. Each row is posed with
    ``grand_challenge_gait_pose`` and DM.osim's implant frames (evidence there)."""
    if not cycle_duration > 0.0:
        raise InputError(f"{gait.name}: cycle_duration must be positive, got {cycle_duration}")
    raw = read_sto(gait)
    frames = read_jam_frames(osim)
    X_fi = frames["/bodyset/femur_r/femur_implant"][1]
    X_ti = frames["/bodyset/tibia_r/tibia_implant"][1]
    bodies = read_jam_model(osim).bodies
    f_frame, t_frame = bodies["femur"].frame, bodies["tibia"].frame
    f_R, f_o = np.asarray(f_frame.R, float), np.asarray(f_frame.origin, float)
    t_R, t_o = np.asarray(t_frame.R, float), np.asarray(t_frame.origin, float)
    rows = []
    for i in range(raw.time.size):
        row = {name: float(col[i]) for name, col in raw.columns.items()}
        X = X_fi @ inverse(grand_challenge_gait_pose(row)) @ inverse(X_ti)   # tibia in femur
        rows.append(tf_coordinates(f_R, f_o, X[:3, :3] @ t_R, apply(X, t_o[None])[0], side))
    q = np.array(rows)
    names = ("tf.flexion", "tf.varus", "tf.internal", "tf.lateral", "tf.anterior", "tf.superior")
    return RawTable(raw.time * cycle_duration / 100.0,
                    {n: q[:, k] for k, n in enumerate(names)},
                    {n: ("rad" if k < 3 else "m") for k, n in enumerate(names)},
                    str(gait), {})
