"""The kneecosim command as a user runs it: exit codes, files written, messages."""
from __future__ import annotations

import os
import shutil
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
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and not (tmp_path / "long.h5").exists():
            time.sleep(0.1)
        time.sleep(2.0)  # a couple of flushes
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:            # a run of 10⁵ s must not outlive a test that failed
        if proc.poll() is None:
            proc.kill()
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
    assert "Grood ES, Suntay WJ (1983)" in out and "Lenhart RL" in out
    assert out.count("Blankevoort L, Huiskes R (1991)") == 1   # each reference once


# -- what a new user tripped over (issue 10) ------------------------------------------------
def _pid_step(tmp_path: Path, **replace: str) -> Path:
    text = (REPO / "scenarios" / "pid_step.yaml").read_text()
    for old, new in replace.items():
        assert old in text
        text = text.replace(old, new)
    path = tmp_path / "s.yaml"
    path.write_text(text)
    return path


def test_runs_leave_nothing_in_the_temp_folder_and_reuse_one_extraction(tmp_path):
    temp = tmp_path / "tmp"
    temp.mkdir()
    env = {**os.environ, "TMPDIR": str(temp)}
    extracted = Path(os.environ["KNEECOSIM_CACHE"]) / "fmus" / "extracted"
    (tmp_path / "f.yaml").write_text(textwrap.dedent("""\
        units:
          faulty: {unit: fault_injector, parameters: {fail_time: 0.37}}
        step_size: 0.01
        stop_time: 1.0
    """))
    assert kneecosim("run", "pid_step", "-o", "a.h5", "--quiet", cwd=tmp_path,
                     env=env).returncode == 0
    after_first = set(extracted.iterdir())
    assert kneecosim("run", "pid_step", "-o", "b.h5", "--quiet", cwd=tmp_path,
                     env=env).returncode == 0
    assert set(extracted.iterdir()) == after_first     # the same extractions, reused
    assert kneecosim("run", "f.yaml", "-o", "f.h5", "--quiet", cwd=tmp_path,
                     env=env).returncode == 1
    ours = [p.name for p in temp.iterdir() if "kneecosim" in p.name]
    assert ours == [], ours


def test_files_that_are_not_what_they_claim_are_one_line_and_exit_2(tmp_path):
    (tmp_path / "not_a_zip.fmu").write_text("hello")
    (tmp_path / "some.csv").write_text("time,x\n0,1\n")
    for args, words in ((("inspect", "not_a_zip.fmu"), "not_a_zip.fmu: not an FMU"),
                        (("inspect", "absent.fmu"), "absent.fmu: no such FMU file"),
                        (("plot", "some.csv", "-o", "p.png"), "some.csv: not a kneecosim"),
                        (("plot", "absent.h5", "-o", "p.png"), "absent.h5: no such")):
        r = kneecosim(*args, cwd=tmp_path)
        assert r.returncode == 2, (args, r.stderr)
        assert words in r.stderr and "Traceback" not in r.stderr, (args, r.stderr)
        assert len(r.stderr.strip().splitlines()) == 1, r.stderr


def test_validate_refuses_what_run_would_refuse(tmp_path):
    scenario = str(REPO / "scenarios" / "passive_flexion.yaml")
    for override, word in (("knee.prescribe=tf.flexon", "'tf.flexon'"),
                           ("knee.undamped=banana", "'banana'")):
        r = kneecosim("validate", scenario, "--set", override, cwd=tmp_path)
        assert r.returncode == 2 and word in r.stderr and f"--set {override}" in r.stderr
        r = kneecosim("run", scenario, "--set", override, "-o", "x.h5", cwd=tmp_path)
        assert r.returncode == 2 and not (tmp_path / "x.h5").exists()
    r = kneecosim("validate", scenario, "--set", "knee.undamped=tf.flexion, pf.tilt",
                  cwd=tmp_path)
    assert r.returncode == 0, r.stderr


def test_an_internal_error_is_not_reported_as_bad_input(monkeypatch, capsys):
    from orchestrator import cli, scenario

    def broken(*args, **kwargs):
        return {}["a key kneecosim itself forgot"]

    monkeypatch.setattr(scenario, "load_scenario", broken)
    assert cli.main(["validate", "pid_step"]) == cli.EXIT_FAILED
    err = capsys.readouterr().err
    assert "internal error" in err and "KeyError" in err and "Traceback" not in err
    assert cli.main(["validate", "pid_step", "--debug"]) == cli.EXIT_FAILED
    assert "Traceback" in capsys.readouterr().err
    monkeypatch.undo()
    assert cli.main(["validate", "no_such_scenario"]) == cli.EXIT_BAD_INPUT


def test_a_fault_inside_a_run_keeps_its_traceback_in_the_results(tmp_path, monkeypatch, capsys):
    from orchestrator import cli
    from orchestrator.inprocess import InProcessSimulator
    path = _pid_step(tmp_path, **{"unit: pid\n": "unit: pid\n    backend: inprocess\n"})
    step = InProcessSimulator.step

    def step_with_a_bug(self, t, h):
        if t >= 0.5:
            raise ZeroDivisionError("a bug, not the input")
        return step(self, t, h)

    monkeypatch.setattr(InProcessSimulator, "step", step_with_a_bug)
    assert cli.main(["run", str(path), "-o", str(tmp_path / "r.h5"), "--quiet"]) == 1
    assert "ZeroDivisionError" in capsys.readouterr().err
    with h5py.File(tmp_path / "r.h5") as f:
        assert f.attrs["status"] == "failed"
        assert abs(f.attrs["stopped_at"] - 0.5) < 1e-9
        assert "step_with_a_bug" in f.attrs["traceback"]


def test_a_misspelt_key_is_reported_at_its_line(tmp_path):
    path = _pid_step(tmp_path, **{"step_size:": "step_sise:"})
    line = next(i for i, text in enumerate(path.read_text().splitlines(), 1)
                if text.startswith("step_sise"))
    r = kneecosim("validate", str(path), cwd=tmp_path)
    assert r.returncode == 2
    assert f"s.yaml:{line}: step_sise: unknown key; did you mean 'step_size'?" in r.stderr


def test_record_all_records_every_output(tmp_path):
    text = (REPO / "scenarios" / "pid_step.yaml").read_text()
    path = tmp_path / "all.yaml"
    path.write_text(text[:text.index("record:")] + "record: all  # every output\n")
    r = kneecosim("run", str(path), "-o", "all.h5", "--quiet", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    with h5py.File(tmp_path / "all.h5") as f:
        assert {"plant/y", "controller/loop.output", "controller/loop.error"} <= set(
            f"{g}/{v}" for g in f if g != "time" for v in f[g])


def test_quiet_is_silent_on_success(tmp_path):
    r = kneecosim("run", "pid_step", "-o", "q.h5", "--quiet", cwd=tmp_path)
    assert r.returncode == 0 and r.stdout == "" and r.stderr == ""
    assert (tmp_path / "q.png").exists()


def test_help_and_version_say_what_a_newcomer_needs(capsys):
    r = kneecosim("--help", cwd=REPO)
    assert "``" not in r.stdout and "Exit codes" in r.stdout
    assert "kneecosim: specimen-specific knee mechanics" in r.stdout
    r = kneecosim("--version", cwd=REPO)
    assert r.returncode == 0 and r.stdout.startswith("kneecosim ")
    run_help = kneecosim("run", "--help", cwd=REPO).stdout
    assert "PNG" in run_help and "mlr_deep_knee_bend" in run_help and "Exit codes" in run_help
    assert "2 bad input" in " ".join(run_help.split())


def test_a_regular_install_finds_its_scenarios(tmp_path):
    source = tmp_path / "src"
    for name in ("pyproject.toml", "README.md", "units", "fmus", "orchestrator", "scenarios"):
        copy = shutil.copytree if (REPO / name).is_dir() else shutil.copy
        copy(REPO / name, source / name) if copy is shutil.copytree else (
            source.mkdir(exist_ok=True), copy(REPO / name, source / name))
    site = tmp_path / "site"
    r = subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps",
                        "--target", str(site), str(source)], capture_output=True, text=True,
                       timeout=600)
    assert r.returncode == 0, r.stderr
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    r = subprocess.run([sys.executable, "-c", "from orchestrator.cli import main; "
                        "raise SystemExit(main(['validate', 'mlr_deep_knee_bend']))"],
                       cwd=elsewhere, capture_output=True, text=True, timeout=300,
                       env={**os.environ, "PYTHONPATH": str(site)})
    assert r.returncode == 0, r.stderr
    assert str(site / "scenarios" / "mlr_deep_knee_bend.yaml") in r.stdout
