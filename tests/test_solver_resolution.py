"""The quasi-static solver's resolution against the data's noise
(orchestrator/solver_resolution.py): the check's overrides, and that a looser tolerance
shows as a coarser resolution on the knee's soft rotation."""
from __future__ import annotations

import hidden_effects as H
import numpy as np
import pytest
import yaml

from orchestrator.solver_resolution import LIMITING, limiting, resolution, tighter
from orchestrator.study import load_study
from orchestrator.trial_model import trial_model

TRIAL = {"name": "fit", "scenario": "laxity", "stop_time": 8.0, "channels": H.CHANNELS,
         "set": {"rig.angles": "30", "rig.tests": "anterior,internal", **H.RIG}}


def _model(tmp_path, trial, overrides=("knee.solver=quasi_static",)):
    import h5py
    n = int(round(trial["stop_time"] / 0.01)) + 1
    with h5py.File(tmp_path / "fit.h5", "w") as f:
        f["time"] = np.linspace(0.0, trial["stop_time"], n)
        f["time"].attrs["unit"] = "s"
        rng = np.random.default_rng(3)
        for c in H.CHANNELS:
            f[c.replace(".", "/", 1)] = 3e-5 * rng.standard_normal(n)
            f[c.replace(".", "/", 1)].attrs["unit"] = "m" if "anterior" in c else "rad"
    (tmp_path / "study.yaml").write_text(yaml.safe_dump(
        {"kneecosim_study": 1, "trials": [{**trial, "measured": "fit.h5"}]}))
    return trial_model(load_study(tmp_path / "study.yaml").trials[0], list(overrides))


def test_the_check_reruns_the_quasi_static_knee_at_a_tighter_tolerance(tmp_path):
    assert tighter(_model(tmp_path, TRIAL)) == ["knee.equilibrium_tolerance=0.009"]
    loose = {**TRIAL, "set": {**TRIAL["set"], "knee.equilibrium_tolerance": 0.3}}
    assert tighter(_model(tmp_path, loose)) == ["knee.equilibrium_tolerance=0.27"]
    # a diagnosis on the explicit knee has no such tolerance to check
    assert tighter(_model(tmp_path, TRIAL, ("knee.solver=explicit",))) is None


def test_a_loose_tolerance_shows_as_a_coarse_resolution(tmp_path):
    fine, coarse = {}, {}
    for tolerance, out in ((None, fine), (3.0, coarse)):
        trial = TRIAL if tolerance is None else {
            **TRIAL, "set": {**TRIAL["set"], "knee.equilibrium_tolerance": tolerance}}
        m = _model(tmp_path, trial)
        base, check = m.simulate([]), m.simulate(tighter(m))
        out.update(resolution([m], [base], [check])["fit"]["channels"])
        # by hand: the RMS of the two runs' difference over the compared values, × noise
        a, b = m.reduce(base), m.reduce(check)
        z = (b["knee.tf.internal"] - a["knee.tf.internal"]) / m.compare.s["knee.tf.internal"]
        assert out["knee.tf.internal"]["rms_in_noise"] == pytest.approx(
            float(np.sqrt(np.mean(z ** 2))))
    # at the default 0.01 N the knee is resolved far below the noise; at 3 N its soft
    # internal rotation is not
    assert max(v["rms_in_noise"] for v in fine.values()) < 0.1 * LIMITING
    assert coarse["knee.tf.internal"]["rms_in_noise"] > 10.0 * fine["knee.tf.internal"][
        "rms_in_noise"]
    report = {"fine": {"channels": fine}, "coarse": {"channels": coarse},
              "failed": {"error": "RunFailed: line search stalled"}}
    assert all(t == "coarse" for t, *_ in limiting(report))
