"""Tests of orchestrator.importers.opensim_jam.

Most tests read the Grand Challenge subject DM (``<shared>/data/grand_challenge_dm``: DM.osim,
its three implant contact meshes and Fluoroscopic_Gait_Data.sto; ``<shared>`` is
$KNEECOSIM_SHARED or the ``shared`` folder next to the repository) and skip when it is absent.
Nothing from there is copied anywhere. A small synthetic model written to tmp_path checks
frame resolution and mesh lookup without the shared data.

Values "checked by hand" were read from DM.osim with a text editor; they are repeated here
on purpose so that a parsing mistake cannot agree with itself.
"""
from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections import Counter
from pathlib import Path

import numpy as np
import pytest

from conftest import shared_data
from orchestrator.importers.grand_challenge import (grand_challenge_gait_mapping,
                                                    grand_challenge_gait_pose)
from orchestrator.importers.opensim_jam import (JamError, read_jam_frames, read_jam_joints,
                                                read_jam_model)
from units.errors import InputError
from units.knee.kinematics import tf_coordinates
from units.knee.model import BODIES, KneeModel

DM_DIR = shared_data() / "grand_challenge_dm"
DM = DM_DIR / "DM.osim"
GAIT = DM_DIR / "Fluoroscopic_Gait_Data.sto"
MM = 1e-3


def _require(path: Path) -> None:
    if not path.is_file():
        pytest.skip(f"shared data absent: {path}")


@pytest.fixture(scope="module")
def dm() -> KneeModel:
    _require(DM)
    pytest.importorskip("trimesh", reason="trimesh is needed to read the contact meshes")
    return read_jam_model(DM)


def _signed_distance(points: np.ndarray, vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    # The knee unit's own exact distance: positive on the side the mesh normals point to.
    from units.knee.mesh_distance import mesh_signed_distance
    return mesh_signed_distance(vertices, faces, points)[0]


def _apply(X: np.ndarray, points: np.ndarray) -> np.ndarray:
    return points @ X[:3, :3].T + X[:3, 3]


def _face_data(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    tri = vertices[faces]
    cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    return tri.mean(axis=1), cross          # centres, normals scaled by twice the area


# ----------------------------------------------------------------------------------------
# Ligaments
# ----------------------------------------------------------------------------------------

def test_149_fibres_in_the_expected_bundles(dm: KneeModel) -> None:
    assert len(dm.fibers) == 149
    assert Counter(f.bundle for f in dm.fibers) == {
        "patellar_tendon": 30, "MCL": 20, "LPFL": 15, "MPFL": 15, "dMCL": 10, "PCLal": 10,
        "PCLpm": 10, "LCL": 10, "pMC": 10, "PFL": 10, "pCAP": 8, "ITB_r": 1}
    for f in dm.fibers:
        assert f.stiffness > 0 and f.slack_length > 0, f.name
        # DM.osim sets neither, so OpenSim's defaults apply
        assert f.transition_strain == 0.06 and f.damping == 0.003
        assert f.origin_body in BODIES and f.insertion_body in BODIES
        assert f.origin.shape == (3,) and f.insertion.shape == (3,)


@pytest.mark.parametrize("name, k, l0, origin, insertion", [
    ("pCAP1", 500.0, 0.066653950161332548,
     ("femur", (-0.01307, -0.399848, -0.028055)), ("tibia", (-0.02134, -0.04693, -0.01936))),
    ("MCLs1", 110.0, 0.10904620657636754,
     ("femur", (0.00844, -0.40937, -0.04608)), ("tibia", (0.00868, -0.09586, -0.02514))),
    ("PT1", 490.0, 0.075585206385516246,
     ("patella", (0.01033, -0.01708, -0.00539)), ("tibia", (0.04095, -0.0919, 0.00796))),
])
def test_fibres_checked_by_hand(dm: KneeModel, name, k, l0, origin, insertion) -> None:
    f = next(f for f in dm.fibers if f.name == name)
    assert f.stiffness == k and f.slack_length == l0
    assert f.origin_body == origin[0] and f.insertion_body == insertion[0]
    np.testing.assert_allclose(f.origin, origin[1], atol=1e-12)
    np.testing.assert_allclose(f.insertion, insertion[1], atol=1e-12)
    assert f.via == ()
    assert "wraps over" in f.source      # every DM knee fibre wraps; Fiber cannot hold it


def test_every_fibre_equals_the_file() -> None:
    _require(DM)
    pytest.importorskip("trimesh")
    model = read_jam_model(DM)
    xml = {el.get("name"): (float(el.findtext("linear_stiffness")),
                            float(el.findtext("slack_length")))
           for el in ET.parse(DM).getroot().iter("Blankevoort1991Ligament")}
    assert {f.name: (f.stiffness, f.slack_length) for f in model.fibers} == xml


def test_itb_pelvis_origin_goes_to_the_femur_at_the_default_hip(dm: KneeModel) -> None:
    itb = next(f for f in dm.fibers if f.name == "ITB_r")
    # By hand: pelvis point (-0.06491, 0.04636, 0.09273) minus hip_r's pelvis offset
    # (-0.054191, -0.075582, 0.074398); hip angles default to 0, femur offset is the origin.
    np.testing.assert_allclose(itb.origin, (-0.010719, 0.121942, 0.018332), atol=1e-12)
    assert itb.origin_body == "femur" and itb.insertion_body == "tibia"
    assert [b for b, _ in itb.via] == ["femur", "tibia"]
    assert "pelvis" in itb.source


# ----------------------------------------------------------------------------------------
# Contact
# ----------------------------------------------------------------------------------------

def test_contact_meshes_and_properties(dm: KneeModel) -> None:
    pairs = {c.name: c for c in dm.contacts}
    assert set(pairs) == {"tf", "pf"}
    tf, pf = pairs["tf"], pairs["pf"]
    assert (tf.casting.name, tf.casting.body) == ("tibia_implant", "tibia")
    assert (tf.target.name, tf.target.body) == ("femur_implant", "femur")
    assert (pf.casting.name, pf.casting.body) == ("patella_implant", "patella")
    assert pf.target is tf.target
    for pair in (tf, pf):
        assert pair.youngs_modulus == 46.3e6 and pair.poissons_ratio == 0.46
        assert pair.law == "linear" and pair.friction == 0.0
        assert "use_lumped_contact_model=true" in pair.source
        for s in (pair.casting, pair.target):
            assert s.thickness == 0.005
            # metres: implant surfaces are a few centimetres across
            extent = np.ptp(s.vertices, axis=0)
            assert 0.015 < extent.max() < 0.1, (s.name, extent)
            assert s.faces.dtype.kind == "i" and s.faces.max() < len(s.vertices)
    # face counts of the three STL files (the importer keeps every triangle)
    assert (len(tf.target.faces), len(tf.casting.faces), len(pf.casting.faces)) == (
        24960, 15042, 16791)


def _in_femur(surface, X_femur_body: np.ndarray) -> np.ndarray:
    return _apply(X_femur_body, surface.vertices)


def test_femoral_component_sits_on_the_insert_at_neutral(dm: KneeModel) -> None:
    tf = next(c for c in dm.contacts if c.name == "tf")
    femur, insert = tf.target, tf.casting
    centres_t, normals_t = _face_data(insert.vertices, insert.faces)
    # the articular face of the insert looks up, toward the femur
    up = normals_t.sum(axis=0) / np.linalg.norm(normals_t.sum(axis=0))
    assert up[1] > 0.9

    centres = _apply(dm.neutral["tibia"], centres_t)
    d = _signed_distance(centres, femur.vertices, femur.faces)
    assert abs(d).min() < 2 * MM            # in contact
    assert d.min() > -2 * MM                # no gross interpenetration
    # both compartments carry: split the insert by the side of its implant frame origin
    # (the insert is centred on it), not of the tibial origin 4 mm away
    z0 = dm.bodies["tibia"].landmarks["tibia_implant"][2]
    for side in (centres_t[:, 2] > z0, centres_t[:, 2] < z0):
        assert abs(d[side]).min() < 2 * MM


def test_patellar_button_faces_the_flange(dm: KneeModel) -> None:
    pf = next(c for c in dm.contacts if c.name == "pf")
    femur, button = pf.target, pf.casting
    centres_p, normals_p = _face_data(button.vertices, button.faces)
    X = dm.neutral["patella"]
    centres = _apply(X, centres_p)
    facing = X[:3, :3] @ normals_p.sum(axis=0)
    facing /= np.linalg.norm(facing)
    assert facing[0] < -0.9                 # looks posteriorly, at the femur
    d = _signed_distance(centres, femur.vertices, femur.faces)
    assert 0 <= d.min() < 5 * MM            # close to the flange, not inside it
    # the femoral faces nearest the button look anteriorly, back at it
    centres_f, normals_f = _face_data(femur.vertices, femur.faces)
    near = np.argsort(np.linalg.norm(centres_f - centres.mean(axis=0), axis=1))[:200]
    n = normals_f[near].sum(axis=0)
    assert n[0] / np.linalg.norm(n) > 0.8
    # and the button sits above the distal condyles and in front of the component's centre
    assert centres.mean(axis=0)[1] > femur.vertices[:, 1].min() + 0.02
    assert centres.mean(axis=0)[0] > femur.vertices[:, 0].mean()


# ----------------------------------------------------------------------------------------
# Bodies, frames, joints
# ----------------------------------------------------------------------------------------

def test_bodies_mass_and_inertia(dm: KneeModel) -> None:
    assert set(dm.bodies) == set(BODIES) and dm.side == "right"
    by_hand = {   # mass, mass_center, (Ixx, Iyy, Izz) from DM.osim; products are 0 there
        "femur": (9.34239977, (0, -0.17108091, 0), (0.1765, 0.0362015, 0.1765)),
        "tibia": (2.99427025, (0, -0.17343013, 0), (0.0282157, 0.00485045, 0.0293745)),
        "patella": (0.4494863, (0.001899, 0.027852, 0),
                    (1.64198e-05, 7.59414e-05, 7.59414e-05)),
    }
    for role, (mass, com, diag) in by_hand.items():
        b = dm.bodies[role]
        assert b.name == role and b.mass == mass
        np.testing.assert_allclose(b.com, com, atol=1e-15)
        np.testing.assert_allclose(b.inertia, np.diag(diag), atol=1e-15)
    # anatomical frames: the knee joint frames (femur's at the knee centre, 0.427 m below
    # the femur_r origin at the hip), with the body axes
    np.testing.assert_allclose(dm.bodies["femur"].frame.origin, (-0.00633, -0.426668, -0.001335))
    for b in dm.bodies.values():
        np.testing.assert_allclose(b.frame.R, np.eye(3))
    np.testing.assert_allclose(dm.bodies["tibia"].frame.origin, 0)


def test_implant_frames_resolved() -> None:
    _require(DM)
    frames = read_jam_frames(DM)
    body, X = frames["/bodyset/femur_r/femur_implant"]
    assert body == "femur_r"
    np.testing.assert_allclose(X[:3, 3], (0.00800132, -0.418005, -0.0039984))
    # orientation (-3.12413977, -9.88e-06, -3.05956442) body-fixed XYZ: ≈ 180° about y,
    # i.e. the implant frame's x points posteriorly and z medially
    np.testing.assert_allclose(np.diag(X[:3, :3]), (-0.997, 0.996, -1.0), atol=2e-3)
    assert frames["/bodyset/patella_r/patella_implant"][0] == "patella_r"
    assert frames["/jointset/knee_r/tibia_r_offset"][0] == "tibia_r"


def test_knee_joint_axes_and_coordinates() -> None:
    _require(DM)
    joints = read_jam_joints(DM)
    knee, pf = joints["knee_r"], joints["pf_r"]
    assert (knee.parent_body, knee.child_body) == ("femur_r", "tibia_r")
    assert (pf.parent_body, pf.child_body) == ("femur_r", "patella_r")
    expected = {
        "knee_r": [("knee_flex_r", (0, 0, 1), -1.0), ("knee_add_r", (1, 0, 0), 1.0),
                   ("knee_rot_r", (0, 1, 0), 1.0), ("knee_tx_r", (1, 0, 0), 1.0),
                   ("knee_ty_r", (0, 1, 0), 1.0), ("knee_tz_r", (0, 0, 1), 1.0)],
        "pf_r": [("pf_flex_r", (0, 0, 1), -1.0), ("pf_rot_r", (1, 0, 0), 1.0),
                 ("pf_tilt_r", (0, 1, 0), 1.0), ("pf_tx_r", (1, 0, 0), 1.0),
                 ("pf_ty_r", (0, 1, 0), 1.0), ("pf_tz_r", (0, 0, 1), 1.0)],
    }
    for jname, rows in expected.items():
        axes = joints[jname].axes
        assert [a.name for a in axes] == ["rotation1", "rotation2", "rotation3",
                                          "translation1", "translation2", "translation3"]
        for ax, (coord, axis, slope) in zip(axes, rows):
            assert ax.coordinates == (coord,) and ax.function == "LinearFunction"
            np.testing.assert_array_equal(ax.axis, axis)
            assert ax.coefficients == (slope, 0.0)
    assert knee.coordinates["knee_add_r"].default == -0.071510118804999995
    assert pf.coordinates["pf_tx_r"].default == 0.055509999999999997


def test_neutral_pose_reproduces_the_default_coordinates(dm: KneeModel) -> None:
    # knee_r's rotation sequence Rz(-flex) Rx(add) Ry(rot) is units.knee.kinematics' JCS, so
    # the importer's neutral pose must give back DM's default angles exactly.
    f, t = dm.bodies["femur"].frame, dm.bodies["tibia"].frame
    X = dm.neutral["tibia"]
    q = tf_coordinates(f.R, f.origin, X[:3, :3] @ t.R, _apply(X, t.origin[None])[0])
    default = read_jam_joints(DM)["knee_r"].defaults()
    np.testing.assert_allclose(q[:3], [default["knee_flex_r"], default["knee_add_r"],
                                       default["knee_rot_r"]], atol=1e-12)
    for X in dm.neutral.values():
        assert X.shape == (4, 4)
        np.testing.assert_allclose(X[:3, :3] @ X[:3, :3].T, np.eye(3), atol=1e-12)


def test_knee_crossing_muscles(dm: KneeModel) -> None:
    names = {m.name for m in dm.muscles}
    assert {"RF", "VI", "VL", "VM", "SM", "BF", "Gmed", "Glat"} <= names
    assert names - {"RF", "VI", "VL", "VM", "SM", "BF", "Gmed", "Glat"} == {
        "bfsh_r", "semiten_r", "grac_r", "sart_r", "tfl_r"}
    for m in dm.muscles:
        assert all(b in BODIES for b, _ in m.points), m.name
    rf = next(m for m in dm.muscles if m.name == "RF")
    assert [b for b, _ in rf.points] == ["femur", "patella", "patella"]
    (cyl,) = rf.wrap
    assert cyl.body == "femur" and cyl.radius == 0.0295
    np.testing.assert_allclose(cyl.centre, (0.0106, -0.4188, 0))
    np.testing.assert_allclose(cyl.axis, (0, 0, 1))


# ----------------------------------------------------------------------------------------
# Fluoroscopic gait data
# ----------------------------------------------------------------------------------------

def _gait():
    _require(GAIT)
    from orchestrator.table_files import read_sto
    return read_sto(GAIT)


def test_fluoroscopic_mapping_gives_gait_like_angles() -> None:
    table = _gait()
    mapping = grand_challenge_gait_mapping()
    assert set(mapping) == {"tf.flexion", "tf.varus", "tf.internal"}
    q = {ours: sign * np.degrees(table.columns[col]) for ours, (col, sign) in mapping.items()}
    pct = table.time                       # the time column is percent of the gait cycle
    flex = q["tf.flexion"]
    swing = pct >= 62
    assert 45 < flex[swing].max() < 65     # ~53° peak swing flexion
    assert -5 < flex.min() < 10            # near extension at heel strike / terminal stance
    assert flex[~swing].max() < 25         # stance flexion wave stays small
    assert 60 < pct[np.argmax(flex)] < 90
    assert np.abs(q["tf.varus"]).max() < 5
    assert np.abs(q["tf.internal"]).max() < 15


def test_fluoroscopic_poses_keep_the_components_in_contact(dm: KneeModel) -> None:
    table = _gait()
    frames = read_jam_frames(DM)
    X_fi = frames["/bodyset/femur_r/femur_implant"][1]
    X_ti = frames["/bodyset/tibia_r/tibia_implant"][1]
    tf = next(c for c in dm.contacts if c.name == "tf")
    centres_t, _ = _face_data(tf.casting.vertices, tf.casting.faces)
    f_frame, t_frame = dm.bodies["femur"].frame, dm.bodies["tibia"].frame
    mapping = grand_challenge_gait_mapping()
    for i in np.searchsorted(table.time, [0, 20, 40, 60, 80, 100]):
        row = {name: float(col[i]) for name, col in table.columns.items()}
        M = grand_challenge_gait_pose(row)            # femur_implant in tibia_implant
        X = X_fi @ np.linalg.inv(M) @ np.linalg.inv(X_ti)   # tibia body in femur body
        d = _signed_distance(_apply(X, centres_t), tf.target.vertices, tf.target.faces)
        assert -2 * MM < d.min() < 1 * MM, (table.time[i], d.min())
        # the mapped angles are the Grood & Suntay angles of the body frames, up to the
        # 3-5° tilt of the implant frames
        q = tf_coordinates(f_frame.R, f_frame.origin, X[:3, :3] @ t_frame.R,
                           _apply(X, t_frame.origin[None])[0])
        mapped = [sign * row[col] for col, sign in (mapping["tf.flexion"], mapping["tf.varus"],
                                                     mapping["tf.internal"])]
        np.testing.assert_allclose(np.degrees(q[:3]), np.degrees(mapped), atol=3.5)


# ----------------------------------------------------------------------------------------
# A synthetic model: frame chains and mesh lookup without the shared data
# ----------------------------------------------------------------------------------------

def _offset(name: str, parent: str, t: str, o: str, inner: str = "") -> str:
    return (f'<PhysicalOffsetFrame name="{name}"><components>{inner}</components>'
            f"<socket_parent>{parent}</socket_parent><translation>{t}</translation>"
            f"<orientation>{o}</orientation></PhysicalOffsetFrame>")


def _body(name: str, inner: str = "") -> str:
    return (f'<Body name="{name}"><components>{inner}</components><mass>1</mass>'
            f"<mass_center>0 0 0</mass_center><inertia>1 2 3 0.1 0.2 0.3</inertia></Body>")


def _axis(name: str, coord: str, axis: str) -> str:
    return (f'<TransformAxis name="{name}"><coordinates>{coord}</coordinates><axis>{axis}</axis>'
            f'<LinearFunction name="function"><coefficients>1 0</coefficients></LinearFunction>'
            f"</TransformAxis>")


def _custom(name: str, parent: str, child: str, q: str) -> str:
    return (f'<CustomJoint name="{name}"><socket_parent_frame>{parent}_offset'
            f"</socket_parent_frame><socket_child_frame>{child}_offset</socket_child_frame>"
            f'<coordinates><Coordinate name="{q}"><default_value>0.3</default_value>'
            f"</Coordinate></coordinates><frames>"
            + _offset(f"{parent}_offset", f"/bodyset/{parent}", "0 -0.4 0", "0 0 0")
            + _offset(f"{child}_offset", f"/bodyset/{child}", "0 0 0", "0 0 0")
            + "</frames><SpatialTransform>"
            + _axis("rotation1", q, "0 0 1") + _axis("rotation2", "", "1 0 0")
            + _axis("rotation3", "", "0 1 0") + _axis("translation1", "", "1 0 0")
            + _axis("translation2", "", "0 1 0") + _axis("translation3", "", "0 0 1")
            + "</SpatialTransform></CustomJoint>")


def _synthetic(tmp_path: Path, mesh_name: str) -> Path:
    # femur_r carries frame a (translated) which carries frame b (rotated 90° about z): the
    # mesh sits on b, so a vertex (1, 0, 0) mm must land at a + Rz(90°)(1, 0, 0) mm.
    frames = _offset("a", "..", "0.01 0.02 0.03", "0 0 0",
                     _offset("b", "..", "0 0 0", f"0 0 {math.pi / 2}"))
    bodies = _body("femur_r", frames) + _body("tibia_r") + _body("patella_r")
    joints = (_custom("knee_r", "femur_r", "tibia_r", "knee_flex_r")
              + _custom("pf_r", "femur_r", "patella_r", "pf_flex_r"))
    # the ground joint: femur welded to ground through a CustomJoint with no coordinates
    ground = ('<CustomJoint name="ground_femur"><socket_parent_frame>/ground'
              "</socket_parent_frame><socket_child_frame>/bodyset/femur_r"
              "</socket_child_frame><coordinates /></CustomJoint>")
    ligament = ('<Blankevoort1991Ligament name="LIG1"><GeometryPath name="geometrypath">'
                "<PathPointSet><objects>"
                '<PathPoint name="p0"><socket_parent_frame>/bodyset/femur_r/a'
                "</socket_parent_frame><location>0 0 0</location></PathPoint>"
                '<PathPoint name="p1"><socket_parent_frame>/bodyset/tibia_r'
                "</socket_parent_frame><location>0 -0.1 0</location></PathPoint>"
                "</objects></PathPointSet></GeometryPath><linear_stiffness>100"
                "</linear_stiffness><slack_length>0.05</slack_length>"
                "</Blankevoort1991Ligament>")
    mesh = ('<Smith2018ContactMesh name="femur_cartilage"><socket_frame>/bodyset/femur_r/a/b'
            f"</socket_frame><mesh_file>{mesh_name}</mesh_file><elastic_modulus>1e7"
            "</elastic_modulus><poissons_ratio>0.45</poissons_ratio><thickness>0.003"
            "</thickness></Smith2018ContactMesh>")
    doc = (f'<?xml version="1.0"?><OpenSimDocument Version="40000"><Model name="synth">'
           f'<Ground name="ground" /><length_units>meters</length_units>'
           f'<BodySet name="bodyset"><objects>{bodies}</objects></BodySet>'
           f'<JointSet name="jointset"><objects>{ground}{joints}</objects></JointSet>'
           f'<ForceSet name="forceset"><objects>{ligament}</objects></ForceSet>'
           f'<ContactGeometrySet name="contactgeometryset"><objects>{mesh}</objects>'
           f"</ContactGeometrySet></Model></OpenSimDocument>")
    path = tmp_path / "synth.osim"
    path.write_text(doc)
    return path


def _write_stl(path: Path) -> None:
    path.write_text("solid t\nfacet normal 0 0 1\nouter loop\nvertex 0.001 0 0\n"
                    "vertex 0 0.001 0\nvertex 0 0 0\nendloop\nendfacet\nendsolid t\n")


def test_synthetic_frames_mesh_lookup_and_fibre(tmp_path: Path) -> None:
    pytest.importorskip("trimesh")
    osim = _synthetic(tmp_path, "My Mesh.stl")
    geometry = tmp_path / "geometry"
    geometry.mkdir()
    _write_stl(geometry / "My_Mesh.stl")       # spaces become underscores, as in DM's folder
    with pytest.raises(InputError, match="My Mesh.stl"):
        read_jam_model(osim)                    # not next to the .osim
    model = read_jam_model(osim, geometry_dir=geometry)
    assert model.contacts == []                 # a mesh without a contact force is no pair
    (fib,) = model.fibers
    np.testing.assert_allclose(fib.origin, (0.01, 0.02, 0.03), atol=1e-15)
    assert (fib.bundle, fib.stiffness, fib.slack_length) == ("LIG", 100.0, 0.05)
    np.testing.assert_allclose(model.bodies["femur"].inertia,
                               [[1, 0.1, 0.2], [0.1, 2, 0.3], [0.2, 0.3, 3]])
    # knee_r default flexion 0.3 rad about +z at (0, -0.4, 0) of the femur
    c, s = math.cos(0.3), math.sin(0.3)
    np.testing.assert_allclose(model.neutral["tibia"],
                               [[c, -s, 0, 0], [s, c, 0, -0.4], [0, 0, 1, 0], [0, 0, 0, 1]],
                               atol=1e-15)
    frames = read_jam_frames(osim)
    body, X = frames["/bodyset/femur_r/a/b"]
    assert body == "femur_r"
    np.testing.assert_allclose(X[:3, 3], (0.01, 0.02, 0.03))
    np.testing.assert_allclose(X[:3, :3] @ [1, 0, 0], (0, 1, 0), atol=1e-15)


def test_synthetic_mesh_transformed_into_the_body_frame(tmp_path: Path) -> None:
    pytest.importorskip("trimesh")
    from orchestrator.importers import opensim_jam
    from orchestrator.importers.jam_document import JamDocument
    osim = _synthetic(tmp_path, "m.stl")
    _write_stl(tmp_path / "m.stl")
    doc = JamDocument(osim)
    meshes = opensim_jam._surfaces(doc, {"femur_r": "femur"}, None)
    v = meshes["femur_cartilage"].surface.vertices
    # (1, 0, 0) mm on frame b → a + Rz(90°)(1, 0, 0) mm = (0.01, 0.021, 0.03)
    assert any(np.allclose(p, (0.01, 0.021, 0.03)) for p in v)
    assert meshes["femur_cartilage"].surface.thickness == 0.003


def test_not_an_opensim4_file(tmp_path: Path) -> None:
    path = tmp_path / "old.osim"
    path.write_text('<OpenSimDocument Version="30000"><Model name="x" /></OpenSimDocument>')
    with pytest.raises(JamError, match="Version >= 40000"):
        read_jam_model(path)


def test_a_refusal_names_the_file_line_and_element(tmp_path: Path) -> None:
    """The importer reads through osim_xml.XmlDocument, as the musculoskeletal one does: a
    missing or malformed property is refused with the line its element starts on."""
    pytest.importorskip("trimesh")
    osim = _synthetic(tmp_path, "m.stl")
    _write_stl(tmp_path / "m.stl")
    text = osim.read_text().replace("<BodySet", "\n<BodySet")     # the ligament on line 2
    osim.write_text(text.replace("<linear_stiffness>100</linear_stiffness>", ""))
    with pytest.raises(JamError, match=r'synth\.osim line 2: <Blankevoort1991Ligament '
                                       r'name="LIG1">: no <linear_stiffness>'):
        read_jam_model(osim, geometry_dir=tmp_path)
    osim.write_text(text.replace("<slack_length>0.05<", "<slack_length>0.05 m<"))
    with pytest.raises(JamError, match=r"synth\.osim line 2: <slack_length>: not numbers"):
        read_jam_model(osim, geometry_dir=tmp_path)
