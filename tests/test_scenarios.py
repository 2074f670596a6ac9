"""Scenario files end to end: results layout, overrides, swapping a unit for any FMU, and
every kind of bad input named by file, line and key (or unit and time)."""
from __future__ import annotations

import json
import math
import shutil
import textwrap
from pathlib import Path

import h5py
import numpy as np
import pytest

from orchestrator.execution import RunFailed
from orchestrator.results import read_results
from orchestrator.run import run_scenario
from orchestrator.scenario import ScenarioError, load_scenario

from conftest import REPO

PID_STEP = REPO / "scenarios" / "pid_step.yaml"


def write(tmp_path: Path, text: str, name: str = "s.yaml") -> Path:
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


PLANT_LOOP = """\
    kneecosim: 1
    units:
      controller:
        unit: pid
        structure: {channels: [loop]}
        parameters: {loop.kp: 2.0, loop.ki: 4.0, loop.output_min: -10.0,
                     loop.output_max: 10.0, loop.initial_output: 2.0, loop.setpoint: 1.0}
      plant:
        unit: first_order
        parameters: {tau: 0.5}
    connections:
      - {from: plant.y, to: controller.loop.measurement}
      - {from: controller.loop.output, to: plant.u}
    step_size: 0.001
    stop_time: 1.0
    record: {variables: [plant.y, controller.loop.output]}
"""


def test_pid_step_matches_the_analytic_closed_loop(tmp_path):
    """PI with ki = kp/tau cancels the plant pole: y = 1 - exp(-t kp/tau), and one macro
    step of co-simulation delay adds an O(H) error (measured 1.6e-3 at H = 1 ms)."""
    out = tmp_path / "r.h5"
    run_scenario(PID_STEP, out)
    r = read_results(out)
    t, y = r["time"], r["plant/y"]
    assert math.isclose(t[-1], 2.0) and len(t) == 2001
    assert np.max(np.abs(y - (1 - np.exp(-4.0 * t)))) < 3e-3


def test_results_file_layout_and_provenance(tmp_path):
    out = tmp_path / "r.h5"
    run_scenario(PID_STEP, out, ["controller.loop.kp=2.0"])
    with h5py.File(out) as f:
        assert f["time"].attrs["unit"] == "s"
        assert f["plant/y"].attrs["description"] == "plant output"
        assert f["controller/loop.output"].shape == f["time"].shape
        assert f.attrs["status"] == "completed" and f.attrs["error"] == ""
        scenario = json.loads(f.attrs["scenario"])
        assert scenario["units"]["controller"]["parameters"]["loop.kp"] == 2.0
        assert set(json.loads(f.attrs["fmu_hashes"])) == {"controller", "plant"}
        assert "fmpy" in json.loads(f.attrs["versions"])
        assert f.attrs["git_revision"]


def test_a_variable_named_by_a_pattern_and_by_name_is_recorded_once(tmp_path):
    text = PLANT_LOOP.replace("record: {variables: [plant.y, controller.loop.output]}",
                              "record: {variables: [controller.loop.*, plant.y, "
                              "controller.loop.output]}")
    scenario = load_scenario(write(tmp_path, text))
    assert scenario.record.count(("controller", "loop.output")) == 1
    run_scenario(tmp_path / "s.yaml", tmp_path / "r.h5")
    assert "controller/loop.output" in read_results(tmp_path / "r.h5")


def test_set_overrides_any_parameter(tmp_path):
    base, fast = tmp_path / "a.h5", tmp_path / "b.h5"
    run_scenario(PID_STEP, base)
    run_scenario(PID_STEP, fast, ["controller.loop.kp=4", "controller.loop.ki=8",
                                  "controller.loop.initial_output=4"])
    t = read_results(fast)["time"]
    y = read_results(fast)["plant/y"]
    assert np.max(np.abs(y - (1 - np.exp(-8.0 * t)))) < 6e-3
    assert not np.allclose(y, read_results(base)["plant/y"])


def test_inprocess_backend_gives_the_fmu_result(tmp_path):
    text = PLANT_LOOP.replace("unit: first_order", "unit: first_order\n        backend: inprocess")
    a, b = tmp_path / "a.h5", tmp_path / "b.h5"
    run_scenario(write(tmp_path, PLANT_LOOP, "fmu.yaml"), a)
    run_scenario(write(tmp_path, text, "inproc.yaml"), b)
    assert np.array_equal(read_results(a)["plant/y"], read_results(b)["plant/y"])


P_CONTROLLER = '''\
from pythonfmu import Fmi2Slave, Fmi2Causality, Fmi2Variability, Real


class p_only_controller(Fmi2Slave):
    """A proportional controller built directly with pythonfmu, not from kneecosim."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.kp, self.r, self.y, self.u = 1.0, 0.0, 0.0, 0.0
        self.register_variable(Real("kp", causality=Fmi2Causality.parameter,
                                    variability=Fmi2Variability.tunable), nested=False)
        for name, attr, causality in (("loop.setpoint", "r", Fmi2Causality.input),
                                      ("loop.measurement", "y", Fmi2Causality.input),
                                      ("loop.output", "u", Fmi2Causality.output)):
            self.register_variable(Real(name, causality=causality,
                                        getter=lambda a=attr: getattr(self, a),
                                        setter=lambda v, a=attr: setattr(self, a, v)),
                                   nested=False)

    def do_step(self, t, dt):
        self.u = self.kp * (self.r - self.y)
        return True
'''


def test_a_unit_can_be_swapped_for_any_fmu(tmp_path):
    """Replace our PI controller by a P controller FMU built with plain pythonfmu: the loop
    now settles at kp*K/(1 + kp*K) = 0.8 (P control leaves an offset), not at 1."""
    from pythonfmu.builder import FmuBuilder
    script = tmp_path / "p_only_controller.py"
    script.write_text(P_CONTROLLER)
    fmu = FmuBuilder.build_FMU(script, dest=tmp_path)
    text = PLANT_LOOP.replace(
        """        unit: pid
        structure: {channels: [loop]}
        parameters: {loop.kp: 2.0, loop.ki: 4.0, loop.output_min: -10.0,
                     loop.output_max: 10.0, loop.initial_output: 2.0, loop.setpoint: 1.0}""",
        f"""        fmu: {fmu.name}
        parameters: {{kp: 4.0, loop.setpoint: 1.0}}""").replace("stop_time: 1.0", "stop_time: 2.0")
    out = tmp_path / "swap.h5"
    run_scenario(write(tmp_path, text), out)
    r = read_results(out)
    # closed loop: tau*y' = -y + kp*(1 - y) -> y = 0.8*(1 - exp(-(1 + kp) t / tau))
    exact = 0.8 * (1 - np.exp(-10.0 * r["time"]))
    assert abs(r["plant/y"][-1] - 0.8) < 1e-4
    assert np.max(np.abs(r["plant/y"] - exact)) < 0.02


# -- bad input --------------------------------------------------------------------------------

def problems(tmp_path, text) -> str:
    with pytest.raises(ScenarioError) as info:
        load_scenario(write(tmp_path, text))
    return str(info.value)


def test_unknown_unit(tmp_path):
    text = PLANT_LOOP.replace("unit: first_order", "unit: first_ordre")
    msg = problems(tmp_path, text)
    assert "s.yaml:9: units.plant.unit" in msg and "unknown unit 'first_ordre'" in msg
    assert "first_order" in msg  # the known units are listed


def test_unknown_variable(tmp_path):
    text = PLANT_LOOP.replace("to: plant.u}", "to: plant.input}")
    msg = problems(tmp_path, text)
    assert "s.yaml:13: connections.1" in msg and "no variable 'input'" in msg


def test_unit_mismatch_in_a_connection(tmp_path):
    text = """\
        units:
          a: {unit: oscillator_mass}
          b: {unit: oscillator_mass}
        connections:
          - {from: a.v, to: b.x_other}
        step_size: 0.01
        stop_time: 1.0
    """
    msg = problems(tmp_path, text)
    assert "s.yaml:5: connections.0" in msg and "'m/s'" in msg and "'m'" in msg
    assert "transform" in msg


def test_convertible_units_are_converted(tmp_path):
    text = """\
        units:
          b: {unit: oscillator_mass, parameters: {k_coupling: 1.0, k: 0.0}}
        tables:
          pull: {data: {time: [0, 10], x: [1000.0, 1000.0]}, units: {x: mm}}
        connections:
          - {from: pull.x, to: b.x_other}
        step_size: 0.01
        stop_time: 1.0
        record: {variables: [b.x, b.x_other]}
    """
    out = tmp_path / "r.h5"
    run_scenario(write(tmp_path, text), out)
    r = read_results(out)
    assert np.allclose(r["b/x_other"][1:], 1.0)  # 1000 mm arrive as 1 m
    # mass on a unit spring pulled to 1 m from rest: x = 1 - cos t
    assert np.allclose(r["b/x"], 1 - np.cos(r["time"]), atol=1e-12)


def test_missing_table_column(tmp_path):
    csv = tmp_path / "profile.csv"
    csv.write_text("time,flexion\n0,0\n1,1\n")
    text = PLANT_LOOP + """\
    tables:
      profile: {file: profile.csv}
    """
    text = text.replace("loop.setpoint: 1.0}", "}").replace(
        "connections:\n", "connections:\n      - {from: profile.extension, to: controller.loop.setpoint}\n")
    msg = problems(tmp_path, text)
    assert "connections.0" in msg and "has no column 'extension'" in msg and "flexion" in msg


def test_malformed_yaml(tmp_path):
    msg = problems(tmp_path, "units:\n  a: {unit: gain\n  b: [\n")
    assert "s.yaml:" in msg and "malformed YAML" in msg


def test_repeated_key(tmp_path):
    msg = problems(tmp_path, "units:\n  a: {unit: gain}\n  a: {unit: gain}\nstep_size: 1\nstop_time: 1\n")
    assert "s.yaml:3:" in msg and "'a' repeats the one on line 2" in msg


def test_schema_errors_name_line_and_key(tmp_path):
    text = PLANT_LOOP.replace("step_size: 0.001", "step_size: fast").replace(
        "stop_time: 1.0", "stop_time: 1.0\n    algorithm: {type: newton}")
    msg = problems(tmp_path, text)
    assert "s.yaml:14: step_size: expected number, got str 'fast'" in msg
    assert "algorithm.type" in msg and "'newton' is not one of: jacobi, gauss_seidel, iterative" in msg


def test_parameter_out_of_range(tmp_path):
    text = PLANT_LOOP.replace("parameters: {tau: 0.5}", "parameters: {tau: -0.5}")
    msg = problems(tmp_path, text)
    assert "s.yaml:10: units.plant.parameters.tau" in msg
    assert "outside its valid range" in msg and "-0.5" in msg


def test_override_out_of_range_is_refused(tmp_path):
    with pytest.raises(ScenarioError, match=r"^--set plant.tau=-1: .*tau.*outside its valid range"):
        load_scenario(write(tmp_path, PLANT_LOOP), ["plant.tau=-1"])
    with pytest.raises(ScenarioError, match="no instance 'knee'"):
        load_scenario(write(tmp_path, PLANT_LOOP), ["knee.condition=intact"])


def test_algebraic_loop_in_a_scenario(tmp_path):
    text = """\
        units:
          g1: {unit: gain}
          g2: {unit: gain}
        connections:
          - {from: g1.y, to: g2.u}
          - {from: g2.y, to: g1.u}
        step_size: 0.1
        stop_time: 1.0
    """
    assert "algebraic loop: g1.u -> g1.y -> g2.u -> g2.y -> g1.u" in problems(tmp_path, text)


FAULTY = """\
    kneecosim: 1
    units:
      source: {unit: first_order, parameters: {y0: 1.0, tau: 1.0}}
      faulty: {unit: fault_injector, parameters: {fail_time: 0.37, message: ligament tore}}
    connections:
      - {from: source.y, to: faulty.u}
    step_size: 0.01
    stop_time: 1.0
    record: {variables: [source.y, faulty.y]}
"""


def test_an_fmu_that_raises_at_0_37_s(tmp_path):
    out = tmp_path / "r.h5"
    with pytest.raises(RunFailed) as info:
        run_scenario(write(tmp_path, FAULTY), out)
    text = str(info.value)
    assert "'faulty'" in text and "fault_injector" in text and "ligament tore" in text
    assert "t = 0.37 s" in text
    assert info.value.time == pytest.approx(0.37)
    with h5py.File(out) as f:
        assert f.attrs["status"] == "failed"
        assert "ligament tore" in f.attrs["error"]
        assert f.attrs["stopped_at"] == pytest.approx(0.37)
        t = f["time"][()]
        assert len(t) == 38 and t[-1] == pytest.approx(0.37)  # every step before the fault
        assert np.allclose(f["source/y"][()], np.exp(-t))


def test_missing_fmu_file(tmp_path):
    text = PLANT_LOOP.replace("unit: first_order", "fmu: nowhere/plant.fmu")
    msg = problems(tmp_path, text)
    assert "units.plant.fmu" in msg and "plant.fmu" in msg


def test_connection_to_an_output_is_refused(tmp_path):
    text = PLANT_LOOP.replace("to: plant.u}", "to: plant.y}")
    msg = problems(tmp_path, text)
    assert "'plant.y' is a output; expected input" in msg.replace("an output", "a output")


def test_every_shipped_scenario_validates():
    shared = (REPO.parent / "shared" / "data").is_dir()
    for path in sorted((REPO / "scenarios").glob("*.yaml")):
        if "shared/data" in path.read_text() and not shared:
            continue          # tka_gait_grand_challenge reads ../shared/data when present
        load_scenario(path)


def test_scenario_copied_elsewhere_resolves_relative_paths(tmp_path):
    (tmp_path / "sub").mkdir()
    shutil.copy(PID_STEP, tmp_path / "sub" / "pid.yaml")
    assert load_scenario(tmp_path / "sub" / "pid.yaml").instances["plant"].unit == "first_order"


def test_opensim_motion_file_drives_an_input_in_si(tmp_path):
    """subject01_walk_IK.mot (inDegrees=yes) as a scenario table: the knee angle arrives at
    a rad input converted from degrees, at the file's own values at its sample times."""
    from conftest import shared_data
    from orchestrator.table_files import read_table
    mot = shared_data() / "gait10dof18musc" / "subject01_walk_IK.mot"
    if not mot.exists():
        pytest.skip(f"shared data absent: {mot}")
    text = f"""\
        units:
          controller:
            unit: pid
            structure: {{channels: {{knee: {{measurement_unit: rad, output_unit: N}}}}}}
        tables:
          ik: {{file: {mot}, units: {{knee_angle_r: deg}}}}
        connections:
          - {{from: ik.knee_angle_r, to: controller.knee.setpoint}}
        step_size: 0.01
        stop_time: 2.5
        record: {{variables: [controller.knee.setpoint]}}
    """
    out = tmp_path / "r.h5"
    run_scenario(write(tmp_path, text), out)
    r = read_results(out)
    raw = read_table(mot)
    expected = np.deg2rad(np.interp(r["time"], raw.time, raw.columns["knee_angle_r"]))
    assert np.allclose(r["controller/knee.setpoint"], expected, rtol=0, atol=1e-12)
    assert np.ptp(r["controller/knee.setpoint"]) > np.deg2rad(40)  # a real gait swing
