"""``kneecosim synthesize`` and the study file: measured files that hold the channels, their
units and seeded noise and nothing that names the hidden cause; truth.json that does; the
hidden effect visible against a run of today's model; bad studies refused at file:line."""
from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest
import yaml

from orchestrator.results import read_results
from orchestrator.run import run_scenario
from orchestrator.study import StudyError, load_study
from orchestrator.synthesize import parse_hidden, parse_noise, study_candidates, synthesize
from units.errors import InputError

REPO = Path(__file__).resolve().parents[1]
KNEECOSIM = Path(sys.executable).with_name("kneecosim")
CHANNELS = ["knee.tf.anterior", "knee.tf.internal", "knee.ligament.PCLal.force"]


def write_study(folder: Path) -> Path:
    """One short laxity trial (30 deg, anterior and posterior drawer)."""
    doc = {"kneecosim_study": 1,
           "trials": [{"name": "drawer", "scenario": "laxity",
                       "set": {"rig.angles": "30", "rig.tests": "anterior,posterior"},
                       "stop_time": 4.5, "measured": "measured/drawer.h5",
                       "channels": CHANNELS}],
           "candidates": "all"}
    path = folder / "study.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path


@pytest.fixture(scope="module")
def synthesized(tmp_path_factory):
    folder = tmp_path_factory.mktemp("synthesize")
    study = load_study(write_study(folder))
    out = folder / "out"
    truth = synthesize(study, "reference_strain:PCLal:shift=0.03", [], seed=3, out=out)
    # today's model, same trial, no noise: what the hidden effect is measured against
    doc = yaml.safe_load((REPO / "scenarios" / "laxity.yaml").read_text())
    doc["units"]["rig"]["parameters"].update(angles="30", tests="anterior,posterior")
    doc["stop_time"] = 4.5
    (folder / "today.yaml").write_text(yaml.safe_dump(doc, sort_keys=False))
    run_scenario(folder / "today.yaml", folder / "today.h5")
    return {"folder": folder, "out": out, "truth": truth, "study": study,
            "today": read_results(folder / "today.h5")}


def test_measured_file_holds_channels_units_and_nothing_else(synthesized):
    path = synthesized["out"] / "measured" / "drawer.h5"
    with h5py.File(path, "r") as f:
        assert dict(f.attrs) == {}
        names = []
        f.visititems(lambda n, o: names.append(n) if isinstance(o, h5py.Dataset) else None)
        assert sorted(names) == sorted(["time"] + [c.replace(".", "/", 1) for c in CHANNELS])
        for n in names:
            assert set(f[n].attrs) == {"unit"}
        assert f["knee/tf.anterior"].attrs["unit"] == "m"
        assert f["knee/ligament.PCLal.force"].attrs["unit"] == "N"
        text = open(path, "rb").read()
    assert b"PCLal.reference_strain" not in text and b"reference_strain" not in text


def test_truth_names_the_cause_and_the_noise(synthesized):
    truth = json.loads((synthesized["out"] / "truth.json").read_text())
    assert truth == synthesized["truth"]
    assert truth["hidden"]["id"] == "reference_strain:PCLal"
    assert truth["hidden"]["strengths"] == {"shift": {"value": 0.03, "unit": "1"}}
    trial = truth["trials"][0]
    assert trial["measured"] == "measured/drawer.h5"
    assert any("ligament.PCLal.reference_strain=" in s for s in trial["overrides"])
    assert trial["noise"]["knee.tf.anterior"] == {"sigma": pytest.approx(3e-5), "unit": "m"}
    assert trial["noise"]["knee.tf.internal"] == {"sigma": pytest.approx(math.radians(0.04)),
                                                  "unit": "rad"}
    assert trial["noise"]["knee.ligament.PCLal.force"] == {"relative": 0.01}


def test_the_hidden_effect_stands_out_of_the_noise(synthesized):
    """A tighter PCLal (+0.03 reference strain) holds the posterior drawer by far more than
    the 0.03 mm noise."""
    with h5py.File(synthesized["out"] / "measured" / "drawer.h5", "r") as f:
        measured = f["knee/tf.anterior"][()]
        t = f["time"][()]
    today = synthesized["today"]["knee/tf.anterior"]
    assert np.array_equal(t, synthesized["today"]["time"])
    posterior = int(np.argmin(today))            # the posterior drawer's hold
    print(f"posterior drawer: today {today[posterior] * 1e3:.3f} mm, measured "
          f"{measured[posterior] * 1e3:.3f} mm")
    assert measured[posterior] - today[posterior] > 10 * 3e-5


def test_the_noise_has_the_spread_it_says(synthesized, tmp_path):
    """Two seeds, the same hidden cause: their difference is noise alone, √2 σ."""
    synthesize(synthesized["study"], "reference_strain:PCLal:shift=0.03", [], seed=4,
               out=tmp_path)
    with h5py.File(synthesized["out"] / "measured" / "drawer.h5") as a, \
            h5py.File(tmp_path / "measured" / "drawer.h5") as b:
        d = a["knee/tf.anterior"][()] - b["knee/tf.anterior"][()]
        force = a["knee/ligament.PCLal.force"][()]
        df = force - b["knee/ligament.PCLal.force"][()]
    assert np.std(d) == pytest.approx(math.sqrt(2) * 3e-5, rel=0.25)
    loaded = np.abs(force) > 10.0
    assert np.std(df[loaded] / force[loaded]) == pytest.approx(math.sqrt(2) * 0.01, rel=0.3)


def test_seeded_noise_is_reproducible(synthesized, tmp_path):
    again = synthesize(synthesized["study"], "reference_strain:PCLal:shift=0.03", [],
                       seed=3, out=tmp_path)
    with h5py.File(synthesized["out"] / "measured" / "drawer.h5") as a, \
            h5py.File(tmp_path / "measured" / "drawer.h5") as b:
        assert np.array_equal(a["knee/tf.anterior"][()], b["knee/tf.anterior"][()])
    assert again["trials"][0]["noise"] == synthesized["truth"]["trials"][0]["noise"]


def test_hidden_and_noise_are_parsed_or_refused(synthesized):
    candidates = study_candidates(synthesized["study"])
    c, values = parse_hidden("attachment:MCL.origin:x=0.002,z=-0.001", candidates)
    assert c.id == "attachment:MCL.origin" and values == {"x": 0.002, "z": -0.001}
    with pytest.raises(InputError, match="give the strength"):
        parse_hidden("loss:ACL", candidates)
    with pytest.raises(InputError, match="no such candidate"):
        parse_hidden("loss:banana:fraction=1", candidates)
    assert parse_noise(["knee.tf.anterior=0.1mm", "knee.quadriceps.force=2%"]) == {
        "knee.tf.anterior": (0.1, "mm"), "knee.quadriceps.force": (2.0, "%")}
    with pytest.raises(InputError, match="CHANNEL=SIGMA"):
        parse_noise(["knee.tf.anterior=lots"])


def test_a_bad_study_is_refused_at_its_lines(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text("kneecosim_study: 1\ntrials:\n  - name: a\n    scenario: nowhere.yaml\n"
                    "    measured: a.h5\n    rol: fit\n")
    with pytest.raises(StudyError) as info:
        load_study(path)
    text = str(info.value)
    assert f"{path}:6: trials.0.rol: unknown key; did you mean 'role'?" in text
    path.write_text("kneecosim_study: 1\ntrials:\n  - name: a\n    scenario: nowhere.yaml\n"
                    "    measured: a.h5\n")
    with pytest.raises(StudyError, match=r"bad.yaml:4: trials.0.scenario: no scenario file"):
        load_study(path)


def test_the_command_line_writes_the_files(tmp_path):
    study = write_study(tmp_path)
    r = subprocess.run([str(KNEECOSIM), "synthesize", str(study), "--hidden",
                        "loss:ACL:fraction=1", "--noise", "knee.tf.anterior=0.1mm",
                        "--seed", "1", "-o", str(tmp_path / "out")],
                       capture_output=True, text=True, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    truth = json.loads((tmp_path / "out" / "truth.json").read_text())
    assert truth["trials"][0]["noise"]["knee.tf.anterior"] == {"sigma": pytest.approx(1e-4),
                                                               "unit": "m"}
    r = subprocess.run([str(KNEECOSIM), "synthesize", str(study), "--hidden", "loss:ACL",
                        "-o", str(tmp_path / "out2")], capture_output=True, text=True,
                       cwd=tmp_path)
    assert r.returncode == 2 and "give the strength" in r.stderr


def test_the_shipped_laxity_study_is_the_one_the_benchmarks_measure(tmp_path):
    """scenarios/studies/laxity, the README's end-to-end diagnosis: study.yaml is the issue's
    laxity study that benchmarks/diagnose_suite.py times (tests/hidden_effects.py), and
    synth.yaml its explicit twin, measured files written where study.yaml reads them."""
    import hidden_effects as H
    shipped = REPO / "scenarios" / "studies" / "laxity"
    for name, explicit in (("study.yaml", False), ("synth.yaml", True)):
        ours = yaml.safe_load((shipped / name).read_text())
        made = yaml.safe_load(H.write_study(tmp_path, name, H.ISSUE_TRIALS, explicit).read_text())
        assert ours == made, name
    study, synth = (load_study(shipped / n) for n in ("study.yaml", "synth.yaml"))
    for a, b in zip(study.trials, synth.trials):
        assert a.measured == shipped / "data" / b.measured.name
        assert a.scenario == b.scenario and a.channels == b.channels and a.role == b.role
