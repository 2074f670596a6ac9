"""The kneecosim command as a user runs it: exit codes, files written, messages."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import h5py
import numpy as np

from conftest import REPO

KNEECOSIM = Path(sys.executable).with_name("kneecosim")


def kneecosim(*args: str, cwd: Path, **kwargs) -> subprocess.CompletedProcess:
    command = [str(KNEECOSIM)] if KNEECOSIM.exists() else [sys.executable, "-m", "orchestrator.cli"]
    return subprocess.run([*command, *args], cwd=cwd, capture_output=True, text=True,
                          timeout=300, **kwargs)


def test_plain_run_writes_results_and_a_plot(tmp_path):
    r = kneecosim("run", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    h5 = tmp_path / "results" / "mlr_deep_knee_bend.h5"
    png = tmp_path / "results" / "mlr_deep_knee_bend.png"
    assert f"results: {Path('results') / 'mlr_deep_knee_bend.h5'}" in r.stdout
    assert f"plot:    {Path('results') / 'mlr_deep_knee_bend.png'}" in r.stdout
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with h5py.File(h5) as f:
        assert f.attrs["status"] == "completed"
        assert np.rad2deg(f["knee/tf.flexion"][-1]) > 110.0     # a deep knee bend


def test_bad_input_exits_2_with_file_and_line(tmp_path):
    (tmp_path / "bad.yaml").write_text("units:\n  a: {unit: nonsense}\nstep_size: 0.1\nstop_time: 1\n")
    r = kneecosim("validate", "bad.yaml", cwd=tmp_path)
    assert r.returncode == 2
    assert "bad.yaml:2: units.a.unit: unknown unit 'nonsense'" in r.stderr
    r = kneecosim("run", "bad.yaml", cwd=tmp_path)
    assert r.returncode == 2 and not (tmp_path / "results").exists()


def test_failed_run_exits_1_and_says_where(tmp_path):
    (tmp_path / "f.yaml").write_text(textwrap.dedent("""\
        units:
          faulty: {unit: fault_injector, parameters: {fail_time: 0.37}}
        step_size: 0.01
        stop_time: 1.0
    """))
    r = kneecosim("run", "f.yaml", "-o", "f.h5", "--quiet", cwd=tmp_path)
    assert r.returncode == 1
    assert "t = 0.37 s" in r.stderr and "'faulty'" in r.stderr and "partial results" in r.stderr


def test_ctrl_c_leaves_a_valid_partial_file(tmp_path):
    scenario = (REPO / "scenarios" / "pid_step.yaml").read_text().replace(
        "stop_time: 2.0", "stop_time: 100000.0")
    (tmp_path / "long.yaml").write_text(scenario)
    command = [str(KNEECOSIM)] if KNEECOSIM.exists() else [sys.executable, "-m", "orchestrator.cli"]
    proc = subprocess.Popen([*command, "run", "long.yaml", "-o", "long.h5", "--quiet"],
                            cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not (tmp_path / "long.h5").exists():
        time.sleep(0.1)
    time.sleep(2.0)  # a couple of flushes
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "interrupted" in err
    with h5py.File(tmp_path / "long.h5") as f:
        assert f.attrs["status"] == "interrupted"
        t = f["time"][()]
        assert len(t) > 100 and f["plant/y"].shape == t.shape
        assert f.attrs["stopped_at"] == t[-1]
        assert np.all(np.diff(t) > 0)


def test_inspect_list_build_plot_export(tmp_path):
    r = kneecosim("list", cwd=tmp_path)
    assert r.returncode == 0 and "pid" in r.stdout and "pid_step" in r.stdout
    r = kneecosim("build-fmus", "pid", "first_order", "-o", "built", cwd=tmp_path)
    assert r.returncode == 0 and (tmp_path / "built" / "pid.fmu").exists()
    r = kneecosim("inspect", "built/first_order.fmu", cwd=tmp_path)
    assert r.returncode == 0 and "tau" in r.stdout and " s " in r.stdout
    r = kneecosim("inspect", str(REPO / "scenarios" / "pid_step.yaml"), cwd=tmp_path)
    assert r.returncode == 0 and "plant.y -> controller.loop.measurement" in r.stdout
    assert kneecosim("run", "pid_step", "-o", "r.h5", "--quiet", cwd=tmp_path).returncode == 0
    r = kneecosim("plot", "r.h5", "plant/y", "-o", "y.png", cwd=tmp_path)
    assert r.returncode == 0 and (tmp_path / "y.png").exists()
    r = kneecosim("plot", "r.h5", "plant/nothing", "-o", "n.png", cwd=tmp_path)
    assert r.returncode == 2 and "no recorded variable plant/nothing" in r.stderr


def test_citations_list_the_scenario_and_its_units(capsys):
    from orchestrator.cli import main
    assert main(["citations", "passive_flexion"]) == 0
    out = capsys.readouterr().out
    assert "Grood E.S., Suntay W.J. (1983)" in out and "Lenhart" in out
    assert out.count("Blankevoort L., Huiskes R. (1991)") == 1   # each reference once
