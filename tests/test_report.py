"""kneecosim report on short real knee runs: the numbers in the summary are those of the
datasets, measured signals are interpolated and compared in display units, figures overlay
the runs, missing variables are skipped, bad files are named."""
from __future__ import annotations

import json
import re
import shutil
from pathlib import Path
from typing import Callable

import h5py
import matplotlib.image
import numpy as np
import pytest
from matplotlib.colors import to_rgb

from conftest import REPO
from orchestrator.cli import main
from orchestrator.report import write_report
from orchestrator.run import run_scenario
from units.errors import InputError

COORDINATES = ("tf.flexion", "tf.varus", "tf.internal", "tf.lateral", "tf.anterior",
               "tf.superior", "pf.flexion", "pf.rotation", "pf.tilt", "pf.lateral",
               "pf.anterior", "pf.superior")


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """1 s of the default passive flexion (0 -> 15 deg), every output recorded, intact and
    ACL-deficient."""
    where = tmp_path_factory.mktemp("report-runs")
    text = (REPO / "scenarios" / "passive_flexion.yaml").read_text()
    text = text.replace("stop_time: 8.0", "stop_time: 1.0").replace(
        "unit: knee", "unit: knee\n    backend: inprocess")
    # explicit at 10 ms steps, the dynamics these tests were written on (101 samples)
    text = re.sub(r"^step_size: .*$", "step_size: 0.01", text, flags=re.MULTILINE)
    text = text[:text.index("record:")] + "record: {variables: all}\n"
    (where / "short.yaml").write_text(text)
    explicit = ["knee.solver=explicit"]
    run_scenario(where / "short.yaml", where / "intact.h5", explicit)
    run_scenario(where / "short.yaml", where / "acl.h5",
                 [*explicit, "knee.condition=acl_deficient"])
    return {"intact": where / "intact.h5", "acl": where / "acl.h5"}


def edited(source: Path, target: Path, changes: dict[str, Callable[[np.ndarray], np.ndarray]],
           keep: list[str] | None = None) -> Path:
    """A copy of a results file with datasets changed in place (SI units) and, given
    ``keep``, every other variable dropped."""
    shutil.copy(source, target)
    with h5py.File(target, "r+") as f:
        for name, change in changes.items():
            f[name][...] = change(f[name][()])
        if keep is not None:
            for name in [n for n in f["knee"] if f"knee/{n}" not in keep]:
                del f["knee"][name]
    return target


def dataset(path: Path, name: str) -> np.ndarray:
    with h5py.File(path) as f:
        return f[name][()]


def pixels(png: Path, colour: str) -> int:
    image = matplotlib.image.imread(png)[..., :3]
    return int(np.all(np.abs(image - to_rgb(colour)) < 0.02, axis=-1).sum())


def test_summary_numbers_are_those_of_the_datasets(runs, tmp_path):
    summary = write_report([runs["intact"]], tmp_path)
    assert json.loads((tmp_path / "summary.json").read_text()) == summary
    r = summary["results"][0]
    assert (r["status"], r["stopped_at"], r["samples"]) == ("completed", 1.0, 101)
    flexion = np.rad2deg(dataset(runs["intact"], "knee/tf.flexion"))
    quadriceps = dataset(runs["intact"], "knee/quadriceps.force")
    peak = r["peak_quadriceps_force"]
    assert peak["value"] == pytest.approx(quadriceps.max(), abs=1e-12)
    assert peak["flexion"] == pytest.approx(flexion[np.argmax(quadriceps)], abs=1e-9)
    for pair in ("tf_medial", "tf_lateral", "pf"):
        force = dataset(runs["intact"], f"knee/contact.{pair}.force")
        assert force.max() > 1.0
        got = r["peak_contact_force"][pair]
        assert got["value"] == pytest.approx(force.max(), abs=1e-12)
        assert got["flexion"] == pytest.approx(flexion[np.argmax(force)], abs=1e-9)
    assert set(r["range_of_motion"]) == set(COORDINATES)
    for name in COORDINATES:
        values = dataset(runs["intact"], f"knee/{name}")
        angle = name.split(".")[1] in ("flexion", "varus", "internal", "rotation", "tilt")
        shown = np.rad2deg(values) if angle else values * 1000.0
        rom = r["range_of_motion"][name]
        assert rom["unit"] == ("deg" if angle else "mm")
        assert (rom["min"], rom["max"]) == pytest.approx((shown.min(), shown.max()), abs=1e-9)
    assert r["range_of_motion"]["tf.flexion"]["max"] == pytest.approx(14.925, abs=1e-6)
    # prescribed from rest: no settle phase, no start-up transient, every sample counts
    assert r["peak_window"] == {"start": 0.0, "excluded": None}
    assert r["scenario"] == "short"
    markdown = (tmp_path / "summary.md").read_text()
    tf_anterior = r["range_of_motion"]["tf.anterior"]
    assert (f"| tf.anterior range (mm) | {tf_anterior['min']:.2f} to {tf_anterior['max']:.2f} |"
            in markdown)
    assert f"| peak quadriceps force (N) | {quadriceps.max():.1f} at " in markdown


def test_two_conditions_are_overlaid_and_labelled_by_condition(runs, tmp_path):
    summary = write_report([runs["intact"], runs["acl"]], tmp_path)
    assert [r["label"] for r in summary["results"]] == ["intact", "acl_deficient"]
    assert summary["x"] == "tf.flexion"
    expected = ["tf_kinematics.png", "pf_kinematics.png", "quadriceps_force.png",
                "patellar_tendon.png", "force_ratios.png", "contact_forces.png",
                "pf_contact_path.png", "ligament_recruitment.png"]
    assert summary["figures"] == expected
    assert summary["skipped"] == [{"figure": "pressure_map.png", "reason":
                                   "per-vertex pressure not recorded in any results file "
                                   "(no */pressure.pf dataset: 'record: {pressure: "
                                   "[knee.pf]}' writes it)"}]
    for name in expected:
        png = tmp_path / name
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 20_000
    # the ACL-deficient tibia translates anteriorly: both runs' lines stay visible
    for colour in ("C0", "C1"):
        assert pixels(tmp_path / "tf_kinematics.png", colour) > 500, colour
    # both runs leave the anteromedial ACL bundle slack (and the deficient knee has none)
    assert "ACLam" in summary["figure_notes"]["ligament_recruitment.png"]
    acl = summary["results"][1]["range_of_motion"]["tf.anterior"]["max"]
    assert acl > summary["results"][0]["range_of_motion"]["tf.anterior"]["max"] + 1.0


def test_rms_of_a_constant_offset_is_the_offset(runs, tmp_path):
    measured = edited(runs["intact"], tmp_path / "measured.h5", {
        "knee/tf.flexion": lambda v: v + np.deg2rad(2.0),
        "knee/tf.anterior": lambda v: v + 0.001})
    m = write_report([runs["intact"]], tmp_path / "t", measured, x="time")["results"][0][
        "measured"]
    assert m["x"] == "time" and m["note"] is None
    assert m["rms"]["tf.flexion"] == pytest.approx({"value": 2.0, "unit": "deg", "samples": 101},
                                                   abs=1e-6)
    assert m["rms"]["tf.anterior"] == pytest.approx({"value": 1.0, "unit": "mm", "samples": 101},
                                                    abs=1e-6)
    assert m["rms"]["tf.internal"]["value"] == 0.0
    assert m["rms"]["contact.pf.area"]["unit"] == "mm²"
    assert not m["not_compared"]

    measured = edited(runs["intact"], tmp_path / "shifted.h5",
                      {"knee/tf.anterior": lambda v: v + 0.001})
    summary = write_report([runs["intact"]], tmp_path / "f", measured)
    m = summary["results"][0]["measured"]
    assert m["x"] == "tf.flexion" and m["note"] is None
    assert m["rms"]["tf.anterior"]["value"] == pytest.approx(1.0, abs=1e-6)
    assert m["rms"]["tf.anterior"]["samples"] == 101
    assert m["not_compared"] == {"tf.flexion": "the x axis of the comparison"}
    assert "| tf.anterior (mm) | 1.000 (n = 101) |" in (tmp_path / "f" / "summary.md").read_text()


def test_measured_on_another_grid_is_interpolated(runs, tmp_path):
    """Measured signals linear in their x, on a coarser grid covering part of the run, under
    another instance name and partly in degrees: the interpolation is exact, so the RMS is
    known from the simulated samples alone."""
    time = np.linspace(0.0, 0.8, 23)
    flexion_deg = np.linspace(0.0, 12.0, 23)
    measured = tmp_path / "specimen.h5"
    with h5py.File(measured, "w") as f:
        for name, values, unit in (("time", time, "s"),
                                   ("specimen/tf.anterior", 0.005 + 0.002 * time, "m"),
                                   ("specimen/tf.flexion", flexion_deg, "deg"),
                                   ("specimen/tf.internal", 0.5 * flexion_deg, "deg"),
                                   ("specimen/emg.vastus", np.ones_like(time), "1")):
            f[name] = values
            f[name].attrs["unit"] = unit
    t = dataset(runs["intact"], "time")
    anterior = dataset(runs["intact"], "knee/tf.anterior") * 1000.0
    flexion = np.rad2deg(dataset(runs["intact"], "knee/tf.flexion"))
    internal = np.rad2deg(dataset(runs["intact"], "knee/tf.internal"))

    m = write_report([runs["intact"]], tmp_path / "t", measured, x="time")["results"][0][
        "measured"]
    inside = t <= 0.8 + 1e-12
    assert m["rms"]["tf.anterior"]["samples"] == inside.sum() == 81
    assert m["rms"]["tf.anterior"]["value"] == pytest.approx(
        np.sqrt(np.mean((anterior[inside] - (5.0 + 2.0 * t[inside])) ** 2)), abs=1e-9)
    assert m["not_compared"] == {"emg.vastus": "not in the results"}

    m = write_report([runs["intact"]], tmp_path / "f", measured)["results"][0]["measured"]
    assert m["x"] == "tf.flexion"
    inside = flexion <= 12.0
    assert m["rms"]["tf.internal"]["samples"] == inside.sum()
    assert m["rms"]["tf.internal"]["value"] == pytest.approx(
        np.sqrt(np.mean((internal[inside] - 0.5 * flexion[inside]) ** 2)), abs=1e-9)


def test_non_monotonic_flexion_is_compared_in_time(runs, tmp_path):
    def flex_and_extend(v: np.ndarray) -> np.ndarray:
        return np.concatenate([v[:60], v[60] - (v[60:] - v[60])])
    measured = edited(runs["intact"], tmp_path / "cycle.h5", {
        "knee/tf.flexion": flex_and_extend, "knee/tf.anterior": lambda v: v + 0.001})
    summary = write_report([runs["intact"]], tmp_path / "out", measured)
    m = summary["results"][0]["measured"]
    assert m["x"] == "time"
    assert m["note"] == "tf.flexion not monotonic in cycle.h5: interpolated in time"
    assert m["rms"]["tf.anterior"]["value"] == pytest.approx(1.0, abs=1e-6)
    assert "cycle.h5: interpolated in time" in (tmp_path / "out" / "summary.md").read_text()


def test_missing_variables_are_skipped_not_fatal(runs, tmp_path):
    sparse = edited(runs["intact"], tmp_path / "sparse.h5", {},
                    keep=["knee/tf.flexion", "knee/tf.varus", "knee/contact.pf.force"])
    summary = write_report([sparse], tmp_path / "out")
    assert summary["figures"] == ["tf_kinematics.png", "contact_forces.png"]
    assert summary["figure_notes"] == {
        "tf_kinematics.png": "not recorded: tf.internal, tf.lateral, tf.anterior, tf.superior",
        "contact_forces.png": "not recorded: contact.tf_medial.force, contact.tf_lateral.force"}
    skipped = {s["figure"]: s["reason"] for s in summary["skipped"]}
    assert skipped["quadriceps_force.png"] == "no */quadriceps.force in any results file"
    assert skipped["pf_contact_path.png"] == ("no */contact.pf.cop_z, */contact.pf.cop_y in "
                                              "any results file")
    assert set(skipped) == {"pf_kinematics.png", "quadriceps_force.png", "patellar_tendon.png",
                            "force_ratios.png", "pf_contact_path.png",
                            "ligament_recruitment.png", "pressure_map.png"}
    r = summary["results"][0]
    assert r["peak_quadriceps_force"] is None and r["peak_contact_force"]["tf_medial"] is None
    assert set(r["range_of_motion"]) == {"tf.flexion", "tf.varus"}
    markdown = (tmp_path / "out" / "summary.md").read_text()
    assert "- quadriceps_force.png: no */quadriceps.force in any results file" in markdown
    assert "| peak quadriceps force (N) | — |" in markdown

    # beside a complete run, the sparse one just has no lines where it has no data; without
    # its flexion the figures fall back to time
    no_flexion = edited(runs["intact"], tmp_path / "no_flexion.h5", {},
                        keep=["knee/tf.anterior"])
    summary = write_report([runs["intact"], no_flexion], tmp_path / "both")
    assert summary["x"] == "time"
    assert summary["x_note"] == "no tf.flexion in no_flexion.h5: figures drawn against time"
    assert "pf_contact_path.png" in summary["figures"]
    assert summary["figure_notes"]["pf_contact_path.png"] == \
        "no PF centre of pressure in no_flexion.h5"


def test_pressure_map_is_drawn_from_per_vertex_datasets(runs, tmp_path):
    with_pressure = tmp_path / "pressure.h5"
    shutil.copy(runs["intact"], with_pressure)
    rng = np.random.default_rng(1)
    with h5py.File(with_pressure, "r+") as f:
        f["knee/pressure.pf"] = rng.uniform(0.0, 2e6, (len(f["time"]), 200))
        f["knee/pressure.pf"].attrs["unit"] = "Pa"
        f["knee/pressure.pf.centroids"] = rng.uniform(-0.02, 0.02, (200, 3))
        f["knee/pressure.pf.centroids"].attrs["unit"] = "m"
    summary = write_report([with_pressure, runs["acl"]], tmp_path / "out")
    assert "pressure_map.png" in summary["figures"] and not summary["skipped"]
    assert summary["figure_notes"]["pressure_map.png"] == "no per-vertex pressure in acl.h5"
    assert (tmp_path / "out" / "pressure_map.png").stat().st_size > 20_000


def test_bad_files_are_named_and_the_cli_exits_2(runs, tmp_path, capsys):
    missing = tmp_path / "nowhere.h5"
    with pytest.raises(FileNotFoundError, match="nowhere.h5: no such results file"):
        write_report([missing], tmp_path / "out")
    text = tmp_path / "notes.h5"
    text.write_text("not HDF5\n")
    with pytest.raises(InputError, match="notes.h5: not a kneecosim results file"):
        write_report([runs["intact"], text], tmp_path / "out")
    timeless = tmp_path / "timeless.h5"
    with h5py.File(timeless, "w") as f:
        f["knee/tf.flexion"] = np.zeros(3)
    with pytest.raises(InputError, match=r"timeless.h5: not a kneecosim measured file "
                                         r"\(HDF5 without a 'time' dataset\)"):
        write_report([runs["intact"]], tmp_path / "out", measured=timeless)

    for argv in (["report", str(text), "-o", str(tmp_path / "cli")],
                 ["report", str(missing), "-o", str(tmp_path / "cli")],
                 ["report", str(runs["intact"]), "-o", str(tmp_path / "cli"),
                  "--measured", str(timeless)]):
        assert main(argv) == 2
        assert argv[-1 if "--measured" in argv else 1] in capsys.readouterr().err

    assert main(["report", str(runs["intact"]), "-o", str(tmp_path / "cli"), "--x", "time"]) == 0
    out = capsys.readouterr().out
    assert str(tmp_path / "cli" / "summary.md") in out
    assert "skipped pressure_map.png: per-vertex pressure not recorded" in out
    assert json.loads((tmp_path / "cli" / "summary.json").read_text())["x"] == "time"


def test_recorded_pressure_maps_are_drawn(tmp_path: Path) -> None:
    """``record: {pressure: [knee.pf]}`` on an in-process knee writes one row of face
    pressures per sample and the face centroids; the report draws them. On an FMU the
    scenario is refused: FMI 2.0 variables are scalars."""
    text = (REPO / "scenarios" / "passive_flexion.yaml").read_text()
    text = text.replace("stop_time: 8.0", "stop_time: 0.5")
    text = text[:text.index("record:")] + "record:\n  variables: [knee.tf.flexion]\n" \
        "  pressure: [knee.pf]\n"
    (tmp_path / "fmu.yaml").write_text(text)
    from orchestrator.scenario import ScenarioError, load_scenario
    with pytest.raises(ScenarioError, match="backend: inprocess"):
        load_scenario(tmp_path / "fmu.yaml")
    (tmp_path / "p.yaml").write_text(text.replace("unit: knee", "unit: knee\n    backend: inprocess"))
    run_scenario(tmp_path / "p.yaml", tmp_path / "p.h5")
    with h5py.File(tmp_path / "p.h5") as f:
        maps, centroids = f["knee/pressure.pf"][()], f["knee/pressure.pf.centroids"][()]
        assert maps.shape == (f["time"].shape[0], centroids.shape[0]) and centroids.shape[1] == 3
        assert f["knee/pressure.pf"].attrs["unit"] == "Pa"
    assert np.all(maps >= 0.0) and maps[-1].max() > 0.0     # the patella is in contact
    summary = write_report([tmp_path / "p.h5"], tmp_path / "report")
    assert "pressure_map.png" in summary["figures"]


# -- peaks: after the scenario's settle phase ------------------------------------------------
def spiked(at: int) -> Callable[[np.ndarray], np.ndarray]:
    """A force with one sample ten times its largest: a transient's peak."""
    def change(v: np.ndarray) -> np.ndarray:
        v = v.copy()
        v[at] = 10.0 * v.max()
        return v
    return change


FORCES = ("knee/quadriceps.force", "knee/contact.tf_medial.force",
          "knee/contact.tf_lateral.force", "knee/contact.pf.force")


def test_peaks_leave_out_the_settle_phase_of_the_scenario(runs, tmp_path):
    """A scenario that settles the knee under its loads before it moves holds its inputs
    (here the prescribed flexion table, held at 0 deg for 0.3 s; the default MLR deep knee
    bend holds its excursion for 2 s): the peaks come from after the hold, whatever the knee
    did in it ("peak tf_lateral contact force 378 N at 0.34°" came from such a start), and
    the summary says what it left out."""
    held = edited(runs["intact"], tmp_path / "held.h5", {name: spiked(10) for name in FORCES})
    with h5py.File(held, "r+") as f:
        scenario = json.loads(f.attrs["scenario"])
        scenario["tables"]["flexion"]["data"] = {"time": [0.0, 0.3, 8.3],
                                                 "angle": [0.0, 0.0, 120.0]}
        f.attrs["scenario"] = json.dumps(scenario)
    summary = write_report([held], tmp_path / "out")
    r = summary["results"][0]
    for name, got in (("quadriceps.force", r["peak_quadriceps_force"]),
                      *((f"contact.{pair}.force", r["peak_contact_force"][pair])
                        for pair in ("tf_medial", "tf_lateral", "pf"))):
        force = dataset(held, f"knee/{name}")
        assert got["value"] == pytest.approx(force[30:].max(), abs=1e-12)
        assert got["value"] < force[10] and got["time"] >= 0.3
    assert r["peak_window"] == {"start": pytest.approx(0.3), "excluded":
                                "the hold of the scenario's inputs (to 0.3 s)"}
    markdown = (tmp_path / "out" / "summary.md").read_text()
    assert "| peaks from (s) | 0.300 |" in markdown
    assert "- held: the samples before 0.300 s: the hold of the scenario's inputs" in markdown
    assert "contact_forces.png" in summary["figures"]     # the figures show every sample


def test_without_a_hold_every_sample_counts(runs, tmp_path):
    """Motion from the first sample on (two flex-extend cycles) has no settle phase to
    leave out: the peak is wherever it is, here early in the first cycle."""
    def two_cycles(v: np.ndarray) -> np.ndarray:
        t = np.linspace(0.0, 1.0, v.size)
        return np.deg2rad(60.0 * (1.0 - np.cos(4 * np.pi * t)) * (0.5 + 0.5 * t))

    run = edited(runs["intact"], tmp_path / "cycles.h5",
                 {"knee/tf.flexion": two_cycles, "knee/contact.pf.force": spiked(5)})
    r = write_report([run], tmp_path / "cycles")["results"][0]
    assert r["peak_window"] == {"start": 0.0, "excluded": None}
    assert r["peak_contact_force"]["pf"]["time"] == pytest.approx(0.05)


# -- labels, legends, messages ----------------------------------------------------------------
def from_scenario(source: Path, target: Path, scenario: str) -> Path:
    """A copy of a results file that says it ran ``scenario`` (the name is its file's)."""
    shutil.copy(source, target)
    with h5py.File(target, "r+") as f:
        resolved = json.loads(f.attrs["scenario"])
        resolved["source"] = str(REPO / "scenarios" / f"{scenario}.yaml")
        f.attrs["scenario"] = json.dumps(resolved)
    return target


def test_runs_of_two_scenarios_are_labelled_by_scenario_and_condition(runs, tmp_path):
    """Two scenarios differing in condition too are labelled by both: by condition alone
    the difference of the scenarios would read as the condition's."""
    other = from_scenario(runs["acl"], tmp_path / "acl_mlr.h5", "mlr_deep_knee_bend")
    summary = write_report([runs["intact"], other], tmp_path / "both")
    assert [r["label"] for r in summary["results"]] == ["short (intact)",
                                                        "mlr_deep_knee_bend (acl_deficient)"]
    markdown = (tmp_path / "both" / "summary.md").read_text()
    assert "|  | short (intact) | mlr_deep_knee_bend (acl_deficient) |" in markdown
    assert "| scenario | short | mlr_deep_knee_bend |" in markdown
    # the same condition in both: the scenario tells them apart
    same = from_scenario(runs["intact"], tmp_path / "intact_mlr.h5", "mlr_deep_knee_bend")
    summary = write_report([runs["intact"], same], tmp_path / "scenarios")
    assert [r["label"] for r in summary["results"]] == ["short", "mlr_deep_knee_bend"]
    # neither differs: the files' names; runs still told apart where a label repeats
    again = tmp_path / "again.h5"
    shutil.copy(runs["intact"], again)
    assert [r["label"] for r in write_report([runs["intact"], again], tmp_path / "same")[
        "results"]] == ["intact", "again"]
    summary = write_report([runs["intact"], again, runs["acl"]], tmp_path / "three")
    assert [r["label"] for r in summary["results"]] == ["intact", "again: intact",
                                                        "acl_deficient"]
    (tmp_path / "elsewhere").mkdir()
    twin = tmp_path / "elsewhere" / "intact.h5"
    shutil.copy(runs["intact"], twin)
    summary = write_report([runs["intact"], twin], tmp_path / "twins")
    assert [r["label"] for r in summary["results"]] == [str(runs["intact"]), str(twin)]


def test_legends_name_only_runs_drawn(runs, tmp_path, monkeypatch):
    """A run that recorded no ligament force has no entry in the ligament figure's legend;
    a run drawn in any panel of a figure has one, whichever panel it is in."""
    from orchestrator import report
    figures = {}
    original = report._figures

    def keep(*args):
        for name, drawn, note in original(*args):
            figures[name] = drawn
            yield name, drawn, note
    monkeypatch.setattr(report, "_figures", keep)
    sparse = edited(runs["intact"], tmp_path / "sparse.h5", {},
                    keep=["knee/tf.flexion", "knee/contact.pf.force"])
    summary = write_report([runs["intact"], sparse], tmp_path / "out")

    def legend(name: str) -> list[list[str]]:
        fig = figures[name]
        legends = [*fig.legends, *(ax.get_legend() for ax in fig.axes if ax.get_legend())]
        return [[t.get_text() for t in lg.get_texts()] for lg in legends]

    assert legend("ligament_recruitment.png")[-1] == ["intact"]     # the runs' line styles
    assert "no ligament forces in sparse.h5" in \
        summary["figure_notes"]["ligament_recruitment.png"]
    assert legend("contact_forces.png") == [["intact", "sparse"]]   # sparse: pf force only
    assert legend("quadriceps_force.png") == [["intact"]]
    assert legend("pf_contact_path.png") == [["intact"]]


def test_no_message_carries_a_placeholder(runs, tmp_path, capsys):
    assert main(["report", str(runs["intact"]), "-o", str(tmp_path / "cli")]) == 0
    out = capsys.readouterr().out
    assert "skipped pressure_map.png: per-vertex pressure not recorded in any results file" \
        in out
    for text in (out, (tmp_path / "cli" / "summary.md").read_text()):
        assert "RESULTS" not in text
