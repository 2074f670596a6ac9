"""Tests of inverse dynamics, OpenSim's coordinate filtering and the trial-data importers
(.mot coordinates, ExternalLoads), against OpenSim's own results and analytic cases.

The gait10dof18musc trial (``<shared>/data/gait10dof18musc``: subject01.osim,
subject01_walk_IK.mot, subject01_walk_grf.xml/.mot, walk_Setup_ID.xml and OpenSim's result
subject01_walk_ID.sto) is read in place and the tests that need it skip without it; OpenSim
itself runs in a subprocess (``opensim_probe``) and those tests skip when it cannot be
imported there.
"""
from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

import opensim_probe
from conftest import require_files, shared_data
from orchestrator.importers.osim_model import OsimError, read_osim_model
from orchestrator.importers.osim_motion import (MotionError, read_external_loads,
                                                read_osim_motion)
from orchestrator.table_files import read_sto
from test_musculoskeletal_model import SYNTHETIC_OSIM
from units.musculoskeletal import filtering
from units.musculoskeletal.dynamics import (ExternalLoad, inverse_dynamics,
                                            inverse_dynamics_trial)
from units.musculoskeletal.kinematics import Skeleton
from units.musculoskeletal.model import Body, Coordinate, Frame, Joint, MusculoskeletalModel

GAIT = shared_data() / "gait10dof18musc"
SUBJECT = GAIT / "subject01.osim"
IK = GAIT / "subject01_walk_IK.mot"
GRF = GAIT / "subject01_walk_grf.xml"
ID = GAIT / "subject01_walk_ID.sto"
SETUP = GAIT / "walk_Setup_ID.xml"
REQUIRED = ("hip_flexion_r", "hip_flexion_l", "knee_angle_r", "knee_angle_l",
            "ankle_angle_r", "ankle_angle_l")


@pytest.fixture(scope="module")
def trial():
    require_files(SUBJECT, IK, GRF, ID, SETUP)
    model = read_osim_model(SUBJECT)
    t, q = read_osim_motion(IK, model)
    return model, t, q, read_external_loads(GRF, model)


def _setup() -> tuple[float, tuple[float, float]]:
    tool = ET.parse(SETUP).getroot().find("InverseDynamicsTool")
    cutoff = float(tool.findtext("lowpass_cutoff_frequency_for_coordinates"))
    start, stop = (float(v) for v in tool.findtext("time_range").split())
    return cutoff, (start, stop)


def _column(coordinate: Coordinate) -> str:
    # InverseDynamicsTool labels: _moment for rotational coordinates, _force otherwise
    return coordinate.name + ("_moment" if coordinate.kind == "rotational" else "_force")


def _rms_percent(model, times, tau) -> dict[str, float]:
    reference = read_sto(ID)
    ours = {}
    for j, c in enumerate(model.coordinates):
        expected = reference.columns[_column(c)]
        mine = np.interp(reference.time, times, tau[:, j])
        ours[c.name] = 100.0 * np.sqrt(np.mean((mine - expected) ** 2)) / np.abs(expected).max()
    return ours


# ----------------------------------------------------------------------------------------
# Inverse dynamics against OpenSim
# ----------------------------------------------------------------------------------------

def test_walking_inverse_dynamics_reproduces_opensims_result(trial):
    """subject01_walk with the shared GRF and walk_Setup_ID.xml's settings (6 Hz low-pass,
    0–2.5 s) against subject01_walk_ID.sto, RMS difference as % of each coordinate's peak
    |τ| over the file's 151 samples (which the processed time grid reproduces, about 5e-7 s
    before each IK frame). Measured: hip_flexion_r 1.4e-5 %, hip_flexion_l 1.7e-5 %,
    knee_angle_r 1.0e-5 %, knee_angle_l 1.1e-5 %, ankle_angle_r 9.0e-6 %, ankle_angle_l
    8.0e-6 %; pelvis_tilt 1.4e-4 %, pelvis_tx 1.2e-5 %, pelvis_ty 1.4e-5 %,
    lumbar_extension 1.3e-5 % (the file's 8 decimals); acceptance ≤ 2 %."""
    model, t, q, loads = trial
    cutoff, time_range = _setup()
    times, tau = inverse_dynamics_trial(model, t, q, loads, cutoff, time_range)
    np.testing.assert_allclose(times, read_sto(ID).time, atol=1e-12)
    percent = _rms_percent(model, times, tau)
    print("ID RMS % of peak:", {k: f"{v:.2g}" for k, v in percent.items()})
    for name in REQUIRED:
        assert percent[name] <= 2.0, (name, percent[name])
    assert max(percent.values()) < 1e-3, percent


def test_without_the_low_pass_the_result_is_far_from_opensims(trial):
    """The comparison above can fail: differentiating the unfiltered IK coordinates moves
    the hip moments by tens of percent."""
    model, t, q, loads = trial
    times, tau = inverse_dynamics_trial(model, t, q, loads, -1.0, _setup()[1])
    percent = _rms_percent(model, times, tau)
    assert percent["hip_flexion_r"] > 10.0 and percent["hip_flexion_l"] > 10.0


def test_generalized_forces_equal_opensims_solver_with_ground_reactions(trial):
    """OpenSim's InverseDynamicsSolver (gravity, the two ExternalForces, muscles off) at IK
    poses with random speeds and accelerations, at times between GRF samples: 1e-9 of the
    largest |τ|."""
    opensim_probe.require_opensim()
    model, t, q, loads = trial
    rng = np.random.default_rng(11)
    frames = [5, 40, 80, 120]
    times = t[frames] + 0.0031
    u = rng.normal(size=(4, q.shape[1]))
    udot = 10.0 * rng.normal(size=(4, q.shape[1]))
    reference = np.asarray(opensim_probe.run({
        "command": "inverse_dynamics", "model": str(SUBJECT), "external_loads": str(GRF),
        "time": times.tolist(), "q": q[frames].tolist(), "u": u.tolist(),
        "udot": udot.tolist()})["tau"])
    ours = inverse_dynamics(model, q[frames], u, udot, [load.at(times) for load in loads])
    assert np.abs(ours - reference).max() < 1e-9 * np.abs(reference).max()


def test_synthetic_model_dynamics_equal_opensims_solver(tmp_path):
    """Every supported joint type, rotated offset frames, full inertia tensors: 1e-11."""
    opensim_probe.require_opensim()
    path = tmp_path / "synthetic.osim"
    path.write_text(SYNTHETIC_OSIM)
    model = read_osim_model(path)
    rng = np.random.default_rng(5)
    shape = (5, len(model.coordinate_names))
    q, u, udot = rng.uniform(-0.9, 0.9, shape), rng.normal(size=shape), rng.normal(size=shape)
    reference = np.asarray(opensim_probe.run({
        "command": "inverse_dynamics", "model": str(path), "time": [0.0] * 5,
        "q": q.tolist(), "u": u.tolist(), "udot": udot.tolist()})["tau"])
    ours = inverse_dynamics(model, q, u, udot)
    assert np.abs(ours - reference).max() < 1e-11 * np.abs(reference).max()


# ----------------------------------------------------------------------------------------
# Inverse dynamics: analytic
# ----------------------------------------------------------------------------------------

def _double_pendulum(m1, m2, l1, lc1, lc2, I1, I2, g) -> MusculoskeletalModel:
    """Two links hanging along −y from pins about z; link 2 hangs from link 1's end."""
    pin = lambda name, parent, at, child: Joint(  # noqa: E731
        name, "PinJoint", Frame(f"{name}_parent", parent, at), Frame(f"{name}_child", child),
        (Coordinate(name, "rotational"),))
    return MusculoskeletalModel(
        "double_pendulum",
        bodies=(Body("upper", m1, (0.0, -lc1, 0.0), (0.01, 0.002, I1, 0.0, 0.0, 0.0)),
                Body("lower", m2, (0.0, -lc2, 0.0), (0.02, 0.003, I2, 0.0, 0.0, 0.0))),
        joints=(pin("q1", "ground", (0.0, 0.0, 0.0), "upper"),
                pin("q2", "upper", (0.0, -l1, 0.0), "lower")),
        gravity=(0.0, -g, 0.0))


def test_double_pendulum_matches_its_equations_of_motion():
    """τ = M(q)q̈ + C(q, q̇) + G(q) − Jᵀ F for the textbook two-link arm (e.g. Spong,
    Hutchinson & Vidyasagar, *Robot Modeling and Control*, 2006, §7.4), with a horizontal
    force F on the tip of link 2."""
    m1, m2, l1, l2, lc1, lc2, I1, I2, g = 2.0, 1.5, 0.45, 0.4, 0.2, 0.18, 0.03, 0.02, 9.81
    model = _double_pendulum(m1, m2, l1, lc1, lc2, I1, I2, g)
    rng = np.random.default_rng(2)
    q, qd, qdd = (rng.uniform(-1.5, 1.5, (6, 2)) for _ in range(3))
    Fx = rng.normal(size=6) * 20.0
    motion = Skeleton(model).motion(q)
    tip = motion.p[:, 1] + np.einsum("nij,j->ni", motion.R[:, 1], [0.0, -l2, 0.0])
    load = ExternalLoad("push", "lower", np.zeros(6), np.column_stack([Fx, 0 * Fx, 0 * Fx]),
                        tip, np.zeros((6, 3)))
    tau = inverse_dynamics(model, q, qd, qdd, [load])

    c2, s2 = np.cos(q[:, 1]), np.sin(q[:, 1])
    M11 = I1 + I2 + m1 * lc1**2 + m2 * (l1**2 + lc2**2 + 2 * l1 * lc2 * c2)
    M12 = I2 + m2 * (lc2**2 + l1 * lc2 * c2)
    M22 = I2 + m2 * lc2**2
    h = m2 * l1 * lc2 * s2
    G1 = (m1 * lc1 + m2 * l1) * g * np.sin(q[:, 0]) + m2 * lc2 * g * np.sin(q[:, 0] + q[:, 1])
    G2 = m2 * lc2 * g * np.sin(q[:, 0] + q[:, 1])
    dx1 = l1 * np.cos(q[:, 0]) + l2 * np.cos(q[:, 0] + q[:, 1])
    dx2 = l2 * np.cos(q[:, 0] + q[:, 1])
    tau1 = (M11 * qdd[:, 0] + M12 * qdd[:, 1] - h * (2 * qd[:, 0] * qd[:, 1] + qd[:, 1]**2)
            + G1 - Fx * dx1)
    tau2 = M12 * qdd[:, 0] + M22 * qdd[:, 1] + h * qd[:, 0]**2 + G2 - Fx * dx2
    np.testing.assert_allclose(tau, np.column_stack([tau1, tau2]), rtol=1e-12, atol=1e-12)


def test_loads_must_be_sampled_at_the_frames():
    model = _double_pendulum(1.0, 1.0, 0.4, 0.2, 0.2, 0.01, 0.01, 9.81)
    load = ExternalLoad("push", "lower", np.arange(3.0), np.zeros((3, 3)), np.zeros((3, 3)),
                        np.zeros((3, 3)))
    with pytest.raises(ValueError, match="3 samples for 2 frames"):
        inverse_dynamics(model, np.zeros((2, 2)), np.zeros((2, 2)), np.zeros((2, 2)), [load])


# ----------------------------------------------------------------------------------------
# Filtering
# ----------------------------------------------------------------------------------------

def test_iir_low_pass_halves_a_sine_at_the_cut_off():
    """Butterworth: |H(f_c)| = 1/√2 per pass, so forward plus backward passes leave half
    the amplitude; well below the cut-off the signal passes unchanged."""
    dt, fc = 0.005, 6.0
    t = np.arange(4000) * dt
    signals = np.column_stack([np.sin(2 * np.pi * fc * t), np.sin(2 * np.pi * 0.5 * t)])
    out = filtering.lowpass_iir(signals, dt, fc)
    middle = slice(1000, 3000)
    assert math.isclose(np.abs(out[middle, 0]).max(), 0.5, rel_tol=2e-3)
    np.testing.assert_allclose(out[middle, 1], signals[middle, 1], atol=2e-3)


def test_padding_keeps_value_and_slope():
    t = np.linspace(0.0, 1.0, 11)
    x = np.column_stack([3.0 * t + 1.0, t**2])
    tp, xp = filtering.pad(t, x, 5)
    np.testing.assert_allclose(np.diff(tp), 0.1, atol=1e-12)
    np.testing.assert_allclose(xp[:, 0], 3.0 * tp + 1.0, atol=1e-12)     # lines continue
    assert xp[0, 1] == 2 * x[0, 1] - x[5, 1] and xp[-1, 1] == 2 * x[-1, 1] - x[-6, 1]


def test_natural_quintic_differentiates_a_quadratic_exactly():
    """A natural quintic's third and fourth derivatives vanish at the ends, so it reproduces
    any quadratic, derivatives included, on an uneven grid."""
    t = np.cumsum(np.random.default_rng(4).uniform(0.01, 0.03, 40))
    spline = filtering.natural_quintic(t, np.column_stack([2 * t**2 - t, 1.0 - 0.5 * t**2]))
    x = np.linspace(t[0], t[-1], 97)
    np.testing.assert_allclose(spline(x), np.column_stack([2 * x**2 - x, 1 - 0.5 * x**2]),
                               atol=1e-12)
    np.testing.assert_allclose(spline(x, 1), np.column_stack([4 * x - 1, -x]), atol=1e-9)
    np.testing.assert_allclose(spline(x, 2), np.column_stack([4 + 0 * x, -1 + 0 * x]),
                               atol=1e-6)


# ----------------------------------------------------------------------------------------
# Importers: coordinates and external loads
# ----------------------------------------------------------------------------------------

@pytest.fixture()
def synthetic(tmp_path) -> MusculoskeletalModel:
    path = tmp_path / "synthetic.osim"
    path.write_text(SYNTHETIC_OSIM)
    return read_osim_model(path)


def _mot(path: Path, columns: list[str], rows: list[list[float]], in_degrees: str | None):
    header = ["Coordinates", "version=1", f"nRows={len(rows)}", f"nColumns={len(columns) + 1}"]
    if in_degrees is not None:
        header.append(f"inDegrees={in_degrees}")
    lines = header + ["endheader", "\t".join(["time", *columns])]
    lines += ["\t".join(f"{v:.8f}" for v in [0.01 * k, *row]) for k, row in enumerate(rows)]
    path.write_text("\n".join(lines) + "\n")
    return path


def test_degrees_are_converted_and_translations_kept(trial):
    model, t, q, _ = trial
    raw = read_sto(IK)
    names = list(model.coordinate_names)
    assert math.isclose(q[0, names.index("hip_flexion_r")], math.radians(-29.10815989))
    assert q[0, names.index("pelvis_tx")] == 0.61213494
    np.testing.assert_array_equal(t, raw.time)


def test_coordinates_come_back_in_model_order(synthetic, tmp_path):
    names = list(synthetic.coordinate_names)
    shuffled = names[::-1]
    rows = [[0.01 * (k + 1) * (1 + i) for i in range(len(names))] for k in range(3)]
    path = _mot(tmp_path / "ok.mot", shuffled, rows, "no")
    _, q = read_osim_motion(path, synthetic)
    np.testing.assert_allclose(q[:, names.index(shuffled[0])], [r[0] for r in rows])


def test_a_column_that_is_not_a_coordinate_is_named(synthetic, tmp_path):
    names = list(synthetic.coordinate_names)
    names[names.index("flex")] = "flexx"
    path = _mot(tmp_path / "typo.mot", names, [[0.0] * len(names)] * 3, "no")
    with pytest.raises(MotionError, match=r"typo\.mot: column 'flexx' is not a coordinate "
                                          r"of model synthetic \(did you mean 'flexx' → "
                                          r"'flex'\?\)"):
        read_osim_motion(path, synthetic)


def test_a_missing_coordinate_is_named(synthetic, tmp_path):
    names = [n for n in synthetic.coordinate_names if n != "slide"]
    path = _mot(tmp_path / "short.mot", names, [[0.0] * len(names)] * 3, "no")
    with pytest.raises(MotionError, match=r"short\.mot: no column for coordinate slide"):
        read_osim_motion(path, synthetic)


def test_degrees_in_a_file_that_says_radians_are_refused(synthetic, tmp_path):
    names = list(synthetic.coordinate_names)
    rows = [[0.0] * len(names) for _ in range(3)]
    for k, row in enumerate(rows):
        row[names.index("flex")] = -40.0 - 5 * k          # degrees; range -2..1 rad
    path = _mot(tmp_path / "deg.mot", names, rows, "no")
    with pytest.raises(MotionError, match=r"deg\.mot: column 'flex' reaches -50, which "
                                          r"cannot be radians .* inDegrees=no on line 5"):
        read_osim_motion(path, synthetic)
    path = _mot(tmp_path / "unsaid.mot", names, rows, None)
    with pytest.raises(MotionError, match="header has no inDegrees line"):
        read_osim_motion(path, synthetic)
    path = _mot(tmp_path / "said.mot", names, rows, "yes")
    _, q = read_osim_motion(path, synthetic)
    assert math.isclose(q[0, names.index("flex")], math.radians(-40.0))


def test_shared_ground_reactions_are_read_per_foot(trial):
    model, _, _, loads = trial
    raw = read_sto(GAIT / "subject01_walk_grf.mot")
    assert [(load.name, load.body) for load in loads] == [("right", "calcn_r"),
                                                          ("left", "calcn_l")]
    right, left = loads
    np.testing.assert_array_equal(right.force[:, 1], raw.columns["ground_force_vy"])
    np.testing.assert_array_equal(left.point[:, 2], raw.columns["1_ground_force_pz"])
    np.testing.assert_array_equal(left.torque[:, 0], raw.columns["1_ground_torque_x"])
    # sampled between data points by the natural cubic spline, exact at the samples
    np.testing.assert_allclose(right.at(raw.time[:50]).force, right.force[:50], atol=1e-9)


def _loads_xml(tmp_path: Path, body: str, force_id: str = "f_v") -> Path:
    data = tmp_path / "loads.mot"
    data.write_text("loads\nversion=1\nnRows=3\nnColumns=10\nendheader\n"
                    "time\tf_vx\tf_vy\tf_vz\tf_px\tf_py\tf_pz\tt_x\tt_y\tt_z\n"
                    + "".join(f"{0.1 * k}\t1\t{2 + k}\t3\t0.1\t0.2\t0.3\t0\t0\t{k}\n"
                              for k in range(3)))
    xml = tmp_path / "loads.xml"
    xml.write_text(f"""<?xml version="1.0" encoding="UTF-8" ?>
<OpenSimDocument Version="40000">
  <ExternalLoads name="loads">
    <objects>
      <ExternalForce name="push">
        <applied_to_body>{body}</applied_to_body>
        <force_expressed_in_body>ground</force_expressed_in_body>
        <point_expressed_in_body>ground</point_expressed_in_body>
        <force_identifier>{force_id}</force_identifier>
        <point_identifier>f_p</point_identifier>
        <torque_identifier>t_</torque_identifier>
      </ExternalForce>
    </objects>
    <datafile>loads.mot</datafile>
  </ExternalLoads>
</OpenSimDocument>
""")
    return xml


def test_external_loads_read_by_identifier_prefix(synthetic, tmp_path):
    (load,) = read_external_loads(_loads_xml(tmp_path, "e"), synthetic)
    assert load.name == "push" and load.body == "e"
    np.testing.assert_array_equal(load.force[:, 1], [2.0, 3.0, 4.0])
    np.testing.assert_array_equal(load.point[0], [0.1, 0.2, 0.3])
    np.testing.assert_array_equal(load.torque[:, 2], [0.0, 1.0, 2.0])


def test_external_load_on_a_missing_body_is_refused(synthetic, tmp_path):
    with pytest.raises(OsimError, match=r'loads\.xml line 5: <ExternalForce name="push">: '
                                        r"applied_to_body 'calcn_r' is not a body of model "
                                        r"synthetic"):
        read_external_loads(_loads_xml(tmp_path, "calcn_r"), synthetic)


def test_an_identifier_that_matches_no_three_columns_is_refused(synthetic, tmp_path):
    with pytest.raises(OsimError, match=r"force_identifier 'f_' matches 6 columns"):
        read_external_loads(_loads_xml(tmp_path, "e", force_id="f_"), synthetic)
