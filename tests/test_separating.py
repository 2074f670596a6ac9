"""The menu of extra trials and channels that would separate ambiguous causes
(orchestrator/separating.py): what it proposes, and that its predicted difference is what
running the proposal shows.
The diagnosis that uses it end to end: tests/test_diagnose.py (the LCL case)."""
from __future__ import annotations

import math

import h5py
import hidden_effects as H
import numpy as np
import pytest
import yaml

from orchestrator.separating import (
    LOADS,
    MENU_ANGLES,
    SEPARATES,
    channel_proposals,
    difference,
    gain_trial,
    menu,
    proposals,
    telling,
)
from orchestrator.study import load_study
from orchestrator.trial_model import trial_model
from units.knee.dynamics import COORDINATES
from units.rig.laxity import TESTS, LaxityRig, schedule

FIT = {"name": "fit", "scenario": "laxity", "stop_time": 8.0, "channels": H.CHANNELS,
       "set": {"rig.angles": "30", "rig.tests": "anterior,varus", **H.RIG,
               "knee.quadriceps.applied_force": 50.0}}
HOLDOUT = {"name": "holdout", "scenario": "laxity", "stop_time": 5.5, "role": "holdout",
           "channels": H.CHANNELS, "set": {"rig.angles": "15", "rig.tests": "anterior", **H.RIG}}


def _write(path, t):
    n = int(round(t["stop_time"] / 0.01)) + 1
    with h5py.File(path, "w") as f:
        f["time"] = np.linspace(0.0, t["stop_time"], n)
        f["time"].attrs["unit"] = "s"
        rng = np.random.default_rng(len(t["name"]))
        for c in t.get("channels", H.CHANNELS):
            f[c.replace(".", "/", 1)] = 1e-4 * rng.standard_normal(n)
            f[c.replace(".", "/", 1)].attrs["unit"] = "rad" if c.rsplit(".", 1)[1] in (
                "flexion", "varus", "internal", "rotation", "tilt") else "m"


def _models(tmp_path, trials, write=True):
    for t in trials:
        if write:
            _write(tmp_path / f"{t['name']}.h5", t)
    path = tmp_path / "study.yaml"
    path.write_text(yaml.safe_dump({"kneecosim_study": 1, "trials": [
        {**t, "measured": f"{t['name']}.h5"} for t in trials]}))
    return [trial_model(t, ["knee.solver=quasi_static"]) for t in load_study(path).trials]


def test_the_menu_holds_the_angles_the_study_does_not_with_all_six_tests(tmp_path):
    fit, holdout = _models(tmp_path, [FIT, HOLDOUT])
    menu = proposals([fit, holdout])
    assert [m.name for m in menu] == [*(f"fit@{a:g}deg" for a in MENU_ANGLES
                                        if a not in (15.0, 30.0)), "fit@0.5load"]
    defaults = {q.name: q.default for q in LaxityRig.parameters}
    # the last: the fit trial's own angle under half its loads
    assert menu[-1].adds == ["rig.angles=30", f"rig.tests={','.join(TESTS)}",
                             *(f"rig.{k}={0.5 * defaults[k]:g}" for k in LOADS)]
    for m in menu:
        # the fit trial's other settings (here the quadriceps load) come along
        assert "knee.quadriceps.applied_force=50.0" in m.trial.overrides
        assert m.trial.overrides[-len(m.adds):] == m.adds
        assert m.adds[1] == f"rig.tests={','.join(TESTS)}"
        p = {**defaults, "settle_time": 2.0, "hold_time": 1.5,
             **{a.split("=")[0][4:]: a.split("=")[1] for a in m.adds}}
        phases = schedule(p)
        assert m.stop_time == pytest.approx(phases[-1].end)
        rests = [ph for ph in phases if ph.kind in ("settle", "hold")]
        assert len(m.compare.segments) == len(rests) == 7
        # compared: the trailing half second of each settle and hold, at the data's rate
        for (a, b), ph in zip(m.compare.segments, rests):
            t = m.measured.time
            assert t[b - 1] < ph.end <= t[b - 1] + 0.0101
            assert t[a] == pytest.approx(ph.end - 0.5, abs=0.011)
        # its noise: the fit trial's, averaged over the segment like the data's
        for c, cf in zip(m.channels, fit.channels):
            n = m.compare.segments[0][1] - m.compare.segments[0][0]
            assert m.compare.s[c.name][0] == pytest.approx(math.hypot(cf.sigma / math.sqrt(n),
                                                                      cf.resolution))


def test_the_menu_leaves_out_the_lighter_loads_a_trial_of_the_study_holds(tmp_path):
    half = {f"rig.{k}": 0.5 * q.default for q in LaxityRig.parameters for k in LOADS
            if q.name == k}
    lighter = {**HOLDOUT, "name": "lighter",
               "set": {**FIT["set"], "rig.angles": "30,45", **half}}
    other = {**lighter, "name": "other", "set": {**lighter["set"], "rig.angles": "45"}}
    fit, held = _models(tmp_path, [FIT, lighter])
    assert [m.name for m in proposals([fit, held])] == [
        f"fit@{a:g}deg" for a in MENU_ANGLES if a not in (30.0, 45.0)]
    fit, elsewhere = _models(tmp_path, [FIT, other])       # its angles are not the fit's
    assert proposals([fit, elsewhere])[-1].name == "fit@0.5load"


def test_a_menu_needs_a_laxity_rig(tmp_path):
    flexion, = _models(tmp_path, [{**FIT, "scenario": "passive_flexion", "set": {}}])
    assert proposals([flexion]) == []


def test_the_predicted_difference_is_what_the_two_runs_show(tmp_path):
    fit, = _models(tmp_path, [FIT])
    proposal = next(m for m in proposals([fit]) if m.name == "fit@90deg")
    intact = proposal.simulate([])
    deficient = proposal.simulate(["knee.condition=acl_deficient"])
    d = difference([proposal], [intact], [deficient])
    # the anterior drawer (the first hold) is looser without the ACL
    hold = proposal.compare.segments[1]
    assert np.mean(deficient["knee.tf.anterior"][slice(*hold)]
                   - intact["knee.tf.anterior"][slice(*hold)]) > 3e-4
    a, b = proposal.reduce(intact), proposal.reduce(deficient)
    z = {c: (a[c] - b[c]) / proposal.compare.s[c] for c in a}
    rms = {c: float(np.sqrt(np.mean(v ** 2))) for c, v in z.items()}
    assert d["separates"] and d["trial"] == "fit@90deg"
    assert d["channel"] == max(rms, key=rms.get) and d["by_channel"] == pytest.approx(rms)
    assert d["rms_difference_in_noise"] == pytest.approx(max(rms.values()))
    assert d["delta_chi2"] == pytest.approx(sum(float(v @ v) for v in z.values()))
    # as the holdout a diagnosis lacks: the trial, what to add, and that it would show
    g = gain_trial([proposal], [intact], [deficient])
    n = sum(v.size for v in z.values())
    assert g["trial"] == "fit@90deg" and g["set"] == proposal.adds
    assert g["delta_chi2"] == pytest.approx(d["delta_chi2"]) and g["compared_values"] == n
    assert g["shows"]
    assert not gain_trial([proposal], [intact], [intact])["shows"]


def test_the_menu_measures_the_pose_coordinates_a_trial_does_not_compare(tmp_path):
    fit, holdout = _models(tmp_path, [FIT, HOLDOUT])
    extra = channel_proposals([fit, holdout])
    assert [m.name for m in extra] == ["fit+knee.tf+knee.pf", "holdout+knee.tf+knee.pf"]
    assert [m.name for m in menu([fit, holdout])] == [
        *(m.name for m in proposals([fit, holdout])), *(m.name for m in extra)]
    for m, source in zip(extra, (fit, holdout)):
        # the knee's twelve coordinates less the three compared and the prescribed flexion
        wanted = [f"knee.{c}" for c in COORDINATES
                  if f"knee.{c}" not in H.CHANNELS and c != "tf.flexion"]
        assert m.measure == [c.name for c in m.channels] == wanted
        assert m.source == source.name and m.adds == [] and m.record == sorted(
            tuple(c.split(".", 1)) for c in wanted)
        # the same runs' rest segments; a channel's noise that of the trial's in its unit
        assert m.compare.segments == source.compare.segments
        assert m.stop_time == source.stop_time and m.trial.overrides == source.trial.overrides
        for c in m.channels:
            same = [s for s in source.channels if s.unit == c.unit]
            assert c.sigma == pytest.approx(float(np.median([s.sigma for s in same])))
            n = np.array([b - a for a, b in m.compare.segments], float)
            assert m.compare.s[c.name] == pytest.approx(np.sqrt(c.sigma ** 2 / n
                                                                + c.resolution ** 2))
        assert m.trial.relative == []
    # a trial comparing changes (its frames are not the model's) would compare theirs too
    changes = {**FIT, "name": "changes", "relative": ["knee.tf.anterior"]}
    _, rel = _models(tmp_path, [FIT, changes])
    assert channel_proposals([rel])[0].trial.relative == channel_proposals([rel])[0].measure
    # a trial that compares every free coordinate has nothing to add
    every = {**HOLDOUT, "channels": [f"knee.{c}" for c in COORDINATES if c != "tf.flexion"]}
    _write(tmp_path / "holdout.h5", every)
    _, full = _models(tmp_path, [FIT, every], write=False)
    assert [m.source for m in channel_proposals([fit, full])] == ["fit"]


def test_a_patellofemoral_cause_shows_in_the_patella_where_the_tibia_does_not(tmp_path):
    # the MPFL, 0.05 of reference strain tighter, in the fit's own runs: its channels (the
    # tibia's) move by less than the patella's pose, which the menu names
    fit, = _models(tmp_path, [FIT])
    extra, = channel_proposals([fit])
    tight = ["knee.ligament.MPFL.reference_strain=0.025"]
    before, after = extra.simulate([]), extra.simulate(tight)
    d = difference([extra], [before], [after])
    assert d["channel"].startswith("knee.pf.") and d["separates"]
    tibia = difference([fit], [fit.simulate([])], [fit.simulate(tight)])
    assert tibia["rms_difference_in_noise"] < 0.2 * d["rms_difference_in_noise"]
    g = gain_trial([extra], [before], [after])
    # what to measure: the coordinates that part by SEPARATES x noise, largest first
    assert g["trial"] == extra.name and g["shows"]
    assert g["measure"] == telling(d) and g["measure"][0] == d["channel"]
    assert 1 <= len(g["measure"]) <= 3 and all(
        d["by_channel"][c] >= SEPARATES for c in g["measure"])
    assert g["source"] == "fit" and g["set"] == []
