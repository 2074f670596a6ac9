"""``kneecosim diagnose``: the method on data with a cause hidden in them, and a study whose
channel its scenario lacks refused before any run (the measured files: ``test_measured``;
the causes' intervals: ``test_cause_intervals``).

Honest twins, as issue 13 asks: the data are synthesized by the *explicit* knee (numerical
damping 5 /s instead of the diagnosis's quasi-static solution, Optotrak-level noise, its own
seed), the diagnosis solves the knee quasi-statically and estimates the noise from the
data. The default suite runs three small cases (one laxity angle); the seeded suite over
the families is ``tests/test_diagnose_hidden.py`` (slow).
"""
from __future__ import annotations

import json
import shutil
from pathlib import Path

import h5py
import hidden_effects as H
import numpy as np
import pytest
import yaml
from analytic_causes import analytic, tone

from orchestrator.diagnose import diagnose
from orchestrator.run import run_scenario
from orchestrator.study import load_study
from orchestrator.synthesize import synthesize
from orchestrator.trial_model import EvaluationCache, trial_model
from units.errors import InputError

RIG, CHANNELS = H.RIG, H.CHANNELS
FIT = {"name": "fit30", "scenario": "laxity", "stop_time": 8.0, "channels": CHANNELS,
       "set": {"rig.angles": "30", "rig.tests": "anterior,varus", **RIG}}
HOLDOUT = {"name": "holdout15", "scenario": "laxity", "stop_time": 5.5, "role": "holdout",
           "channels": CHANNELS, "set": {"rig.angles": "15", "rig.tests": "anterior", **RIG}}
CANDIDATES = ["reference_strain:LCL", "stiffness:LCL", "loss:LCL", "reference_strain:ACLam",
              "stiffness:ACLam", "loss:ACL", "reference_strain:PCLal",
              "cocontraction:hamstrings"]


def _case(folder: Path, hidden: str, seed: int, trials: list[dict]) -> dict:
    synthesize(load_study(H.write_study(folder, "synth.yaml", trials, True, CANDIDATES)),
               hidden, [], seed, folder / "data")
    diagnose(load_study(H.write_study(folder, "study.yaml", trials, False, CANDIDATES)),
             folder / "out", workers=0)
    doc = json.loads((folder / "out" / "diagnosis.json").read_text())
    print(hidden, doc["verdict"], [(c["id"], c["parameters"]) for c in doc["causes"]],
          doc["ambiguous_with"], doc["fit"]["rms_normalized_before"],
          doc["fit"]["rms_normalized_after"], doc["holdout"] and doc["holdout"]["gain_ci95"])
    return doc


def test_a_torn_acl_is_named_sized_and_gains_on_the_holdout(tmp_path, monkeypatch):
    doc = _case(tmp_path, "loss:ACL:fraction=0.6", 21, [FIT, HOLDOUT])
    assert doc["verdict"] == "cause_found"
    cause = doc["causes"][0]
    assert cause["id"] == "loss:ACL"
    lo, hi = cause["parameters"]["fraction"]["ci95"]
    assert abs(cause["parameters"]["fraction"]["value"] - 0.6) < 0.05
    # laxity is smooth in a ligament's loss: the misfit bears its interval out
    checked = cause["parameters"]["fraction"]["ci95_check"]
    assert checked["holds"] and not checked["better"]
    assert all(0.5 * checked["expected"] < d < 2 * checked["expected"]
               for d in checked["delta_chi2"])
    assert doc["fit"]["rms_normalized_after"] < 0.2 * doc["fit"]["rms_normalized_before"]
    assert doc["holdout"]["informative"]
    assert doc["holdout"]["gain"] > 0.5 and doc["holdout"]["gain_ci95"][0] > 0.0
    extended = yaml.safe_load((tmp_path / "out" / "extended" / "fit30.yaml").read_text())
    stiffness = extended["units"]["knee"]["parameters"]["ligament.ACLam.stiffness"]
    assert stiffness == pytest.approx((1.0 - cause["parameters"]["fraction"]["value"])
                                      * _today("ligament.ACLam.stiffness"))
    # the extended scenario, run as a user would (through the FMUs), gives the "after"
    run_scenario(tmp_path / "out" / "extended" / "fit30.yaml", tmp_path / "after.h5")
    study = load_study(tmp_path / "study.yaml")
    model = trial_model(study.trials[0], ["knee.solver=quasi_static"])
    after = model.reduce(model.read(tmp_path / "after.h5"))
    for c in model.channels:
        rms = float(np.sqrt(np.mean((model.compare.y[c.name] - after[c.name]) ** 2)))
        assert rms == pytest.approx(doc["fit"]["channels"][f"fit30:{c.name}"]["rms_after"],
                                    rel=1e-6, abs=1e-12)
    # every evaluation is in the log: a second diagnosis runs nothing
    again = diagnose(load_study(tmp_path / "study.yaml"), tmp_path / "out", workers=0)
    assert again.computed == 0 and again.verdict == doc["verdict"]
    # a fit within noise, its interval borne out: not checked under the explicit knee
    # unless asked; asked, the explicit knee runs the fit trial at the fitted strengths
    assert not doc["fit"]["misfit_left"] and doc["solver_gap"] is None
    checked = diagnose(load_study(tmp_path / "study.yaml"), tmp_path / "out", workers=0,
                       explicit_check="always")
    gap = checked.solver_gap
    assert gap is not None and gap.rounds[0].error is None
    assert gap.rounds[0].values == [cause["parameters"]["fraction"]["value"]]
    # at rest the solvers agree (the data were made by the explicit knee): the gap is a
    # fraction of the noise and moves the fraction by less than its interval
    assert 0.0 < max(gap.rounds[0].gap.values()) < 1.0
    assert gap.ended == "within" and not gap.corrected
    assert checked.causes[0].values == {"fraction": cause["parameters"]["fraction"]["value"]}
    # the held-out trial, within noise with the cause, judged quasi-statically; asked, under
    # the explicit knee before and after alike, and extended/ solves it so and gives its
    # "after" (the FMUs' explicit knee is the one the diagnosis ran)
    assert doc["holdout"]["trials"]["holdout15"]["solver"] == "quasi_static"
    judged = checked.holdout["trials"]["holdout15"]
    assert judged["solver"] == "explicit" and not judged["explicit"]["beyond_noise_after"]
    assert judged["quasi_static"]["rms_normalized_after"] == pytest.approx(
        doc["holdout"]["rms_normalized_after"])
    assert checked.holdout["gain"] > 0.5 and checked.holdout["gain_ci95"][0] > 0.0
    held = yaml.safe_load((tmp_path / "out" / "extended" / "holdout15.yaml").read_text())
    assert held["units"]["knee"]["parameters"]["solver"] == "explicit"
    run_scenario(tmp_path / "out" / "extended" / "holdout15.yaml", tmp_path / "held.h5")
    model = trial_model(study.trials[1], ["knee.solver=quasi_static"])
    after = model.reduce(model.read(tmp_path / "held.h5"))
    for c in model.channels:
        rms = float(np.sqrt(np.mean((model.compare.y[c.name] - after[c.name]) ** 2)))
        assert rms == pytest.approx(
            checked.holdout["channels"][f"holdout15:{c.name}"]["rms_after"], rel=1e-6,
            abs=1e-12)
    # without its holdout, the diagnosis names the trial that would show the gain
    alone = tmp_path / "alone"
    alone.mkdir()
    shutil.copy(tmp_path / "out" / "evaluations.h5", alone)
    (alone / "data").symlink_to(tmp_path / "data")
    diagnose(load_study(H.write_study(alone, "study.yaml", [FIT], False, CANDIDATES)),
             alone, workers=0)
    solo = json.loads((alone / "diagnosis.json").read_text())
    assert solo["causes"] == doc["causes"] and solo["holdout"] is None
    proposal = solo["holdout_proposal"]
    assert proposal["shows"] and proposal["trial"] in proposal["menu"]
    assert proposal["delta_chi2"] == max(proposal["menu"].values()) > 100.0
    assert "No trial is held out" in (alone / "diagnosis.md").read_text()
    assert doc["holdout_proposal"] is None          # its holdout shows the gain
    # the batches a larger pool would shorten (benchmarks/diagnose_scaling.py): every
    # evaluation run is in one; in-process, a batch takes its evaluations' sum
    assert sum(len(b["evaluation_walls_s"]) for b in doc["batches"]) == \
        doc["evaluations_computed"]
    assert all(sum(b["evaluation_walls_s"]) <= b["wall_s"] for b in doc["batches"])
    assert sum(b["wall_s"] for b in doc["batches"]) <= doc["wall_time_s"]
    # a holdout the extended model cannot run: the rest is kept, the holdout says why
    from orchestrator import diagnose as D
    (tmp_path / "out2").mkdir()
    shutil.copy(alone / "evaluations.h5", tmp_path / "out2")   # with the proposal's menu
    real = D.Diagnoser._final_runs
    monkeypatch.setattr(D.Diagnoser, "_final_runs", lambda self, models, causes: (
        "RunFailed: run stopped at t = 3 s" if models is self.holdout_models
        else real(self, models, causes)))
    diagnose(load_study(tmp_path / "study.yaml"), tmp_path / "out2", workers=0)
    unrun = json.loads((tmp_path / "out2" / "diagnosis.json").read_text())
    assert unrun["verdict"] == doc["verdict"] and unrun["causes"] == doc["causes"]
    assert unrun["holdout"]["gain"] is None and "t = 3 s" in unrun["holdout"]["error"]
    assert unrun["holdout"]["rms_normalized_before"] == doc["holdout"]["rms_normalized_before"]
    assert "could not run them" in (tmp_path / "out2" / "diagnosis.md").read_text()
    # an evaluation past its wall-clock limit is a failed run, logged with why; one that
    # would not finish cannot hold the diagnosis
    monkeypatch.undo()
    hurried = diagnose(load_study(tmp_path / "study.yaml"), tmp_path / "out3", workers=0,
                       time_limit=1e-3)
    assert hurried.computed == hurried.failed + 2 == hurried.timed_out + 2   # + baselines
    assert hurried.verdict == "unexplained" and not hurried.causes
    log = EvaluationCache(tmp_path / "out3" / "evaluations.h5")
    errors = [str(g.attrs["error"]) for g in log.file.values() if g.attrs["error"]]
    log.close()
    assert len(errors) == hurried.failed
    assert all("past the limit of 0.001 s (the evaluation limit given)" in e for e in errors)
    assert f"{hurried.timed_out} stopped at their wall-clock limit" in (
        tmp_path / "out3" / "diagnosis.md").read_text()
    assert doc["evaluations_timed_out"] == 0       # the default limit stopped nothing


def test_a_weaker_lcl_is_ambiguous_with_its_partial_loss(tmp_path):
    # the LCL is one bundle: 40 % less stiffness and 40 % of it lost are the same knee
    doc = _case(tmp_path, "stiffness:LCL:change=-0.4", 22, [FIT])
    assert doc["verdict"] == "ambiguous"
    assert {doc["causes"][0]["id"], *doc["ambiguous_with"]} == {"stiffness:LCL", "loss:LCL"}
    # the same knee on every trial the rig could add and in every coordinate the fit's runs
    # could measure: none of the menu separates them
    rival = doc["ambiguous_with"][0]
    menu = doc["separating_trials"][rival]["proposed"]
    assert len(menu["menu"]) == 11 and "fit30+knee.tf+knee.pf" in menu["menu"]
    assert max(menu["menu"].values()) < 0.5 and not menu["separates"]
    assert "no trial or channel the study could add separates it" in (
        tmp_path / "out" / "diagnosis.md").read_text()


def test_data_without_a_cause_are_explained_by_noise(tmp_path):
    doc = _case(tmp_path, "cocontraction:hamstrings:ratio=0", 23, [FIT])
    assert doc["verdict"] == "explained_by_noise"
    assert doc["causes"] == []


def _today(name: str) -> float:
    from units.knee.unit import KneeUnit
    return next(p.default for p in KneeUnit.declare().parameters if p.name == name)


def test_a_channel_the_scenario_lacks_is_refused_before_any_run(tmp_path):
    measured = tmp_path / "fit30.h5"
    with h5py.File(measured, "w") as f:
        f["time"] = np.linspace(0.0, 8.0, 161)
        f["time"].attrs["unit"] = "s"
        f["knee/tf.anterior"] = np.zeros(161)
        f["knee/tf.anterior"].attrs["unit"] = "m"
    path = tmp_path / "study.yaml"
    path.write_text(yaml.safe_dump({"kneecosim_study": 1, "trials": [
        {**FIT, "measured": str(measured), "channels": ["knee.tf.nonsense"]}]}))
    with pytest.raises(InputError, match=r"fit30.h5: no channel knee.tf.nonsense"):
        diagnose(load_study(path), tmp_path / "out", workers=0)
    assert not (tmp_path / "out" / "evaluations.h5").exists()


def test_a_strength_without_signature_starts_inside_its_range():
    from orchestrator.fitting import _starts
    # a thigh-calf contact: its onset does nothing while its scale is zero
    G = np.array([[1.0, 0.0], [2.0, 0.0], [0.5, 0.0]])
    r0 = 0.3 * G[:, 0]
    lo, hi = np.array([0.0, -0.2]), np.array([2.0, 0.3])
    first, second = _starts(G, r0, lo, hi)
    assert first[0] == pytest.approx(0.3) and second[0] == pytest.approx(0.15)
    assert (first[1], second[1]) == (pytest.approx(-0.1), pytest.approx(0.15))
    # one-sided: a quarter and three quarters into the range
    _, one_sided = _starts(G, r0, np.array([0.0, 0.0]), np.array([2.0, 0.4]))
    assert one_sided[1] == pytest.approx(0.3)


def test_the_fitted_candidates_spread_over_structures():
    from orchestrator.candidates import knee_candidates
    from orchestrator.diagnose import _diverse
    from orchestrator.diagnosis_statistics import Score
    from units import registry
    catalog = {c.id: c for c in knee_candidates(registry.get("knee").declare())}
    ranked = [Score(catalog[i], None) for i in (
        "attachment:PFL.insertion", "attachment:PFL.origin", "reference_strain:PFL",
        "stiffness:PFL", "thigh_calf_contact", "loss:PFL", "loss:ACL")]
    chosen = [s.candidate.id for s in _diverse(ranked, 4)]
    assert chosen == ["attachment:PFL.insertion", "attachment:PFL.origin",
                      "thigh_calf_contact", "loss:ACL"]


@pytest.mark.parametrize("left, fitted", [(1.0, 4), (3.0, 8)])
def test_the_next_of_the_ranking_are_fitted_while_the_best_leaves_more_than_noise(
        monkeypatch, left, fitted):
    from types import SimpleNamespace

    from orchestrator import diagnose as D
    from orchestrator.candidates import knee_candidates
    from orchestrator.diagnosis_statistics import Score
    from orchestrator.fitting import Fit
    from units import registry
    ranked = [Score(c, None) for c in knee_candidates(registry.get("knee").declare())
              if c.family in ("reference_strain", "loss")][:12]
    n = 100

    def fake_fit(groups, r0, problem, run, starts=None):   # every fit leaves `left` x noise
        return [Fit(g[0].candidate, {}, left ** 2 * n, None, None, 0) for g in groups]

    started_again = []
    monkeypatch.setattr(D, "fit", fake_fit)
    monkeypatch.setattr(D.Diagnoser, "fit_global",
                        lambda self, fits, r0: started_again.append(len(fits)) or fits)
    diagnoser = D.Diagnoser.__new__(D.Diagnoser)
    diagnoser.problem = SimpleNamespace(n=n)
    fits = diagnoser.fit_ranked(ranked, np.zeros(n))
    assert len(fits) == fitted
    assert [f.candidate.id for f in fits] == [
        s.candidate.id for s in D._diverse(ranked, len(ranked))][:fitted]
    assert started_again == ([fitted] if left > 1.5 else [])


def test_a_strength_at_its_range_bound_is_flagged():
    from orchestrator.candidates import knee_candidates
    from orchestrator.diagnosis_report import _parameters
    from orchestrator.fitting import Fit
    from units import registry
    stiffness = next(c for c in knee_candidates(registry.get("knee").declare())
                     if c.id == "stiffness:PFL")
    lo, hi = stiffness.strengths[0].range
    J = np.array([[2.0], [1.0]])
    for value, bound in ((hi, True), (hi - 0.01 * (hi - lo), False), (lo, True)):
        p = _parameters(Fit(stiffness, {"change": value}, 1.0, J), 1.0)["change"]
        assert p["at_bound"] == bound and p["range"] == [lo, hi]
        # the interval is cut at the bound, never past it
        assert lo <= p["ci95"][0] <= value <= p["ci95"][1] <= hi


def test_an_evaluation_key_follows_the_scenario_content_not_its_path(tmp_path):
    from orchestrator.scenario import SCENARIOS_DIR
    shipped = SCENARIOS_DIR / "laxity.yaml"
    keys = []
    for where, extra in (("a", ""), ("b", ""), ("c", "\n# changed\n")):
        folder = tmp_path / where
        folder.mkdir()
        (folder / "laxity.yaml").write_text(shipped.read_text() + extra)
        with h5py.File(folder / "m.h5", "w") as f:
            f["time"] = np.linspace(0.0, 8.0, 801)
            f["time"].attrs["unit"] = "s"
            f["knee/tf.anterior"] = np.zeros(801)
            f["knee/tf.anterior"].attrs["unit"] = "m"
        (folder / "study.yaml").write_text(yaml.safe_dump({"kneecosim_study": 1, "trials": [
            {**FIT, "scenario": "laxity.yaml", "measured": "m.h5",
             "channels": ["knee.tf.anterior"]}]}))
        model = trial_model(load_study(folder / "study.yaml").trials[0],
                            ["knee.solver=quasi_static"])
        keys.append(model.key(["knee.condition=acl_deficient"]))
    # a log moved with its study (another checkout, a cluster's worker) still answers;
    # a changed scenario does not
    assert keys[0] == keys[1] != keys[2]


def test_beyond_noise_flags_the_alpha_share_of_pure_noise_and_is_json_plain():
    import json

    from orchestrator.diagnosis_statistics import ALPHA, beyond_noise
    rng = np.random.default_rng(7)
    n = 40
    chi2 = (rng.standard_normal((4000, n)) ** 2).sum(axis=1)
    share = np.mean([beyond_noise(c, n) for c in chi2])
    assert share == pytest.approx(ALPHA, abs=4 * np.sqrt(ALPHA * (1 - ALPHA) / chi2.size))
    assert beyond_noise(np.float64(4.0 * n), n) is True     # what diagnosis.json gets
    json.dumps({"shows": beyond_noise(np.float64(n), n)})


def test_a_fit_that_leaves_more_than_noise_says_so():
    from types import SimpleNamespace as NS

    from orchestrator.diagnosis_report import _misfit_left
    cause = NS(candidate=NS(strengths=[NS(), NS()]))
    for rms, left in ((1.0, False), (1.2, True), (3.76, True)):
        d = NS(causes=[cause], fit_residuals={"compared_values": 400,
                                              "rms_normalized_after": rms})
        assert _misfit_left(d) is left          # χ²(398) 99 %: 466, RMS 1.08
    assert _misfit_left(NS(causes=[], fit_residuals={})) is None


def test_the_seeded_cases_data_are_made_under_drawn_nuisance_settings(tmp_path, monkeypatch):
    cases = [H.draw(seed, f) for seed in range(3) for f in (*H.FAMILIES, "clean")]
    for case in cases:
        assert [k for k, _ in case.nuisance] == list(H.NUISANCE)
        assert all(H.NUISANCE[k][0] <= v <= H.NUISANCE[k][1] for k, v in case.nuisance)
    assert len({c.nuisance for c in cases}) == len(cases)
    monkeypatch.setattr(H, "NUISANCE", {})       # a stream apart: the causes drawn alike
    assert [H.draw(c.seed, c.family).hidden for c in cases] == [c.hidden for c in cases]
    study = yaml.safe_load(H.write_study(tmp_path, "synth.yaml", H.TRIALS, True,
                                         nuisance=dict(cases[0].nuisance)).read_text())
    for trial in study["trials"]:
        assert trial["set"].items() >= {**H.EXPLICIT, **dict(cases[0].nuisance)}.items()
    diagnosed = yaml.safe_load(H.write_study(tmp_path, "study.yaml", H.TRIALS, False)
                               .read_text())
    assert not any(k in t["set"] for t in diagnosed["trials"] for k in H.NUISANCE)


def test_the_fit_recovers_an_analytic_model_alone_and_jointly_with_a_second_cause():
    from orchestrator.fitting import fit
    a = analytic(slope=-0.3)
    alone, joint = fit([a.scores[:1], a.scores[:2]], a.r0, a.problem, a.run)
    # both groups' points and columns ran in one batch an iteration: (3 + 4) × 2 starts
    assert a.calls[0] == 14
    assert alone.candidate is a.decay and alone.column == 0
    assert alone.values_by_id == {"decay": alone.values}
    assert joint.candidate is a.line and joint.column == 2
    assert joint.values_by_id["line"] == joint.values
    assert {**joint.values_by_id["decay"], **joint.values} == pytest.approx(a.truth, rel=1e-3)
    assert joint.chi2 < 1e-3 * a.t.size < alone.chi2
    # the slope's interval from the joint Jacobian: that of the linearized model at truth
    t, A, k = a.t, a.truth["amplitude"], a.truth["rate"]
    J = np.column_stack([np.exp(-k * t), -A * t * np.exp(-k * t), t]) / a.sigma
    assert np.sqrt(joint.covariance()[0, 0]) == pytest.approx(
        np.sqrt(np.linalg.inv(J.T @ J)[2, 2]), rel=0.02)


@pytest.mark.parametrize("slope", [-0.3, 0.0])
def test_a_second_cause_is_added_only_when_what_the_first_leaves_holds_it(monkeypatch, slope):
    from orchestrator import diagnose as D
    from orchestrator.fitting import fit
    a = analytic(slope)
    best = fit([a.scores[:1]], a.r0, a.problem, a.run)[0]
    diagnoser = D.Diagnoser.__new__(D.Diagnoser)
    diagnoser.problem = a.problem
    diagnoser._by_id = {s.candidate.id: s for s in a.scores}
    monkeypatch.setattr(D.Diagnoser, "_fit_runs", lambda self, settings: a.run(settings))
    alone = dict(best.values)
    second = diagnoser.second_cause(best, a.scores, a.r0)
    if slope == 0.0:       # the decay alone fits: nothing to add, the first left as it was
        assert second is None and best.values == alone
        return
    assert second.candidate is a.line                      # not the wave
    assert second.values["slope"] == pytest.approx(slope, rel=1e-3)
    assert best.values == pytest.approx({"amplitude": 0.8, "rate": 2.0}, rel=1e-3)
    assert best.jacobian is second.jacobian and best.column == 0


def test_a_fit_left_beyond_noise_starts_again_from_a_space_filling_design(monkeypatch):
    from orchestrator import diagnose as D
    from orchestrator.fitting import DESIGN_PER_STRENGTH, fit
    a = tone(3.1)
    stuck = fit([[a.score]], a.r0, a.problem, a.run)[0]
    assert stuck.chi2 > 100 * a.n                     # the premise: a wrong minimum
    diagnoser = D.Diagnoser.__new__(D.Diagnoser)
    diagnoser.problem, diagnoser._by_id = a.problem, {"tone": a.score}
    monkeypatch.setattr(D.Diagnoser, "_fit_runs", lambda self, settings: a.run(settings))
    a.calls.clear()
    best, = diagnoser.fit_ranked([a.score], a.r0)
    # to the fit's own tolerance: a step under 1e-3 of the range ends it
    assert best.values["pitch"] == pytest.approx(3.1, abs=4e-3)
    assert best.chi2 < 0.5 * a.n < stuck.chi2              # within noise
    # the two starts, then the design's points in one batch, then one start from its best
    design_batch = a.calls.index(DESIGN_PER_STRENGTH)
    assert a.calls[:design_batch] == [4] * design_batch and set(a.calls[design_batch + 1:]) == {2}
    assert best.evaluations == sum(a.calls)
    # a fit within noise is not started again
    b = tone(0.3)
    diagnoser.problem, diagnoser._by_id = b.problem, {"tone": b.score}
    monkeypatch.setattr(D.Diagnoser, "_fit_runs", lambda self, settings: b.run(settings))
    near, = diagnoser.fit_ranked([b.score], b.r0)
    assert near.values["pitch"] == pytest.approx(0.3, abs=4e-3)
    assert DESIGN_PER_STRENGTH not in b.calls
