"""Seeded hidden-effect cases for ``kneecosim diagnose``, shared by the slow suite
(tests/test_diagnose_hidden.py) and its runner (benchmarks/diagnose_suite.py).

A case: a candidate drawn from one family of the catalog by the seed, its strengths drawn
uniformly in [0.3, 1] of their range's side (the sign, where the range has two, by the
seed), hidden in data that the *explicit* knee synthesizes (its own noise seed, and
nuisance settings the seed draws: ``NUISANCE``) for the laxity study of issue 13: fit at 0,
30 and 60 deg, holdout at 15 and 45 deg, at 0, 30 and 60 deg under half the loads, where
causes at extension show, and the patella's pose in the fit's runs, where causes of the
patellofemoral ligaments show, six tests each, 2 s settle and 1.5 s holds; for the families that
need the quadriceps loaded, the loaded laxity study (200 N, drawers at 30/60/90 deg,
holdout 45 deg, the patella's pose among the channels); for thigh-calf contact, which acts
past ~130 deg, a deep-flexion drawer study (30/90/130/140 deg, holdout 135/150 deg), the laxity
of a subject whose calf can touch the thigh. The
diagnosis sees the study without the explicit settings: the shipped quasi-static laxity
scenario, all candidates.

What counts as right (``judge``): the hidden id is the cause, or is among the causes of an
``ambiguous`` verdict; a case whose effect the quasi-static model itself puts within noise
on the fit trials (Δχ² < ``DETECTABLE`` at the true strengths) may instead come back
``explained_by_noise``. ``clean`` cases hide nothing (co-contraction at zero) and must be
``explained_by_noise``.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from orchestrator.separating import LOAD_FACTOR, LOADS
from units.rig.laxity import LaxityRig

#: families laxity data show, those that need the quadriceps loaded (co-contraction
#: follows its force, the extensor geometry shows in the patella's pose under it) and the
#: one that needs deep flexion (appended last: a family's place seeds its draws)
FAMILIES = ("reference_strain", "stiffness", "attachment", "loss", "meniscus",
            "cocontraction", "extensor", "thigh_calf_contact")
LOADED = ("cocontraction", "extensor")
DEEP = ("thigh_calf_contact",)
RIG = {"rig.settle_time": 2.0, "rig.hold_time": 1.5}
EXPLICIT = {"knee.solver": "explicit", "knee.numerical_damping": 5}
#: the seeded cases' data are made with these drawn (uniform, by the case's seed, a stream
#: apart from its cause's) instead of fixed, so that no two cases' twins part from the
#: diagnosis's model alike: the explicit scheme's damping and mass scaling, ±20 % about
#: EXPLICIT's 5 /s and the scenario's 10 (how near rest a hold ends), and the cartilage's
#: friction, Ali2017's 0.01 halved to doubled; none is a candidate of the catalog
NUISANCE = {"knee.numerical_damping": (4.0, 6.0), "knee.mass_scaling": (8.0, 12.0),
            "knee.friction": (0.005, 0.02)}
CHANNELS = ["knee.tf.anterior", "knee.tf.internal", "knee.tf.varus"]
PATELLA = ["knee.pf.flexion", "knee.pf.tilt", "knee.pf.lateral"]
#: the issue's laxity study (its speed figure is measured on it)
ISSUE_TRIALS = [
    {"name": "fit", "scenario": "laxity", "stop_time": 54.0, "channels": CHANNELS,
     "set": {"rig.angles": "0,30,60", **RIG}},
    {"name": "holdout", "scenario": "laxity", "stop_time": 36.0, "role": "holdout",
     "channels": CHANNELS, "set": {"rig.angles": "15,45", **RIG}}]
#: the suite's: the issue's, and a second holdout at the fit's angles under half the loads
#: (the menu's load trial, ``separating.LOAD_FACTOR``), because a cause that acts only near
#: extension (the posterior capsule: taut at 0, slack by 10 deg) shows nothing at 15 and
#: 45 deg, so its gain there is 0 ± noise whether the cause is right or not (measured,
#: seed 1: a posterior capsule 40 % lost, Δχ² 27 at 5, 15 and 45 deg, 321 at 0, 30 and
#: 60 deg under half the loads)
HALF_LOADS = {f"rig.{q.name}": LOAD_FACTOR * q.default for q in LaxityRig.parameters
              if q.name in LOADS}
#: and a third, the patella's pose in the fit trial's runs (a marker on it, its data apart
#: from the fit's TF channels and never fitted), because a cause of the patellofemoral
#: ligaments shows in no TF channel of any laxity trial (measured, seed 3: the MPFL's
#: reference strain +0.043, holdout RMS 0.94 x noise at 15/45 deg and at half the loads;
#: in the patella's pose of the fit's runs 31.9 x noise, and 2.9 after the cause fitted on
#: the TF channels alone)
TRIALS = [*ISSUE_TRIALS, {**ISSUE_TRIALS[0], "name": "holdout_loads", "role": "holdout",
                          "set": {**ISSUE_TRIALS[0]["set"], **HALF_LOADS}},
          {**ISSUE_TRIALS[0], "name": "holdout_patella", "role": "holdout",
           "channels": PATELLA}]
#: the loaded laxity study: 200 N of quadriceps, drawers at 30/60/90 deg (holdout 45 deg)
QUADRICEPS = {"knee.quadriceps.applied_force": 200.0}
LOADED_TRIALS = [
    {"name": "fit", "scenario": "laxity", "stop_time": 24.0, "channels": CHANNELS + PATELLA,
     "set": {"rig.angles": "30,60,90", "rig.tests": "anterior,posterior", **RIG,
             **QUADRICEPS}},
    {"name": "holdout", "scenario": "laxity", "stop_time": 8.0, "role": "holdout",
     "channels": CHANNELS + PATELLA,
     "set": {"rig.angles": "45", "rig.tests": "anterior,posterior", **RIG, **QUADRICEPS}}]
#: the deep-flexion drawer study, at the knee's default equilibrium tolerance: the 0.3 N it
#: once needed (the line search stalled at 0.1-0.15 N at 140 deg on a contact force that
#: jumped at the femoral cartilage's rim, smoothed since) let the fit stop on jumps of its
#: chi2 (seed 3: 890 where the truth gave 254). The holdout goes past the fit, to 150 deg
#: (the force law's reference angle), because an onset the candidate's range allows as late
#: as 145 deg shows nothing at 135 (seed 4: onset 136.7 deg, holdout 0.71 -> 0.71 x noise)
DEEP_SET = {"rig.tests": "anterior,posterior", **RIG}
DEEP_TRIALS = [
    {"name": "fit", "scenario": "laxity", "stop_time": 33.4, "channels": CHANNELS,
     "set": {"rig.angles": "30,90,130,140", **DEEP_SET}},
    {"name": "holdout", "scenario": "laxity", "stop_time": 19.5, "role": "holdout",
     "channels": CHANNELS, "set": {"rig.angles": "135,150", **DEEP_SET}}]
DETECTABLE = 30.0
CLEAN = "cocontraction:hamstrings:ratio=0"


@dataclass(frozen=True)
class Case:
    seed: int
    family: str                 # "clean" for none
    hidden: str                 # as --hidden
    id: str
    #: the data's nuisance settings (``NUISANCE``), as (--set name, value)
    nuisance: tuple[tuple[str, float], ...] = ()


def draw(seed: int, family: str) -> Case:
    """The case of ``family`` (or "clean") for ``seed``."""
    place = len(FAMILIES) if family == "clean" else FAMILIES.index(family)
    nuisance_rng = np.random.default_rng([seed, place, 1])
    nuisance = tuple((k, float(f"{nuisance_rng.uniform(lo, hi):.4g}"))
                     for k, (lo, hi) in NUISANCE.items())
    if family == "clean":
        return Case(seed, "clean", CLEAN, "", nuisance)
    from orchestrator.candidates import knee_candidates
    from units import registry
    rng = np.random.default_rng([seed, place])
    pool = [c for c in knee_candidates(registry.get("knee").declare()) if c.family == family]
    c = pool[int(rng.integers(len(pool)))]
    values = []
    for s in c.strengths:
        lo, hi = s.range
        side = hi if (lo == 0.0 or (hi > 0.0 and rng.random() < 0.5)) else lo
        values.append(f"{s.name}={side * rng.uniform(0.3, 1.0):.6g}")
    return Case(seed, family, f"{c.id}:{','.join(values)}", c.id, nuisance)


def trials_of(family: str) -> list[dict]:
    """The study a family's cases are diagnosed on."""
    return (LOADED_TRIALS if family in LOADED else DEEP_TRIALS if family in DEEP
            else TRIALS)


def write_study(folder: Path, name: str, trials: list[dict], explicit: bool,
                candidates: Any = "all", nuisance: dict[str, float] | None = None) -> Path:
    """A study of ``trials``: for the data (``explicit``, the explicit knee under
    ``nuisance`` settings, measured files beside it) or for the diagnosis (the trials as
    given, measured files in data/)."""
    docs = []
    for t in trials:
        doc = {**t, "measured": f"{t['name']}.h5" if explicit else f"data/{t['name']}.h5"}
        if explicit:
            doc["set"] = {**t["set"], **EXPLICIT, **(nuisance or {})}
        docs.append(doc)
    path = folder / name
    path.write_text(yaml.safe_dump({"kneecosim_study": 1, "trials": docs,
                                    "candidates": candidates}, sort_keys=False))
    return path


class SynthesisFailed(RuntimeError):
    """The explicit knee could not run the case's hidden effect: no data, no case."""


def make_data(case: Case, folder: Path, trials: list[dict] | None = None) -> list[dict]:
    """Synthesize the case's data (on ``trials``, default the family's study) into
    ``folder``/data unless they are there; the trials. SynthesisFailed when the explicit
    knee cannot make them (a drawn magnitude past what it simulates: that is no verdict on
    the diagnosis)."""
    from orchestrator.study import load_study
    from orchestrator.synthesize import synthesize
    folder.mkdir(parents=True, exist_ok=True)
    trials = trials or trials_of(case.family)
    if not (folder / "data" / "truth.json").is_file():
        try:
            synthesize(load_study(write_study(folder, "synth.yaml", trials, True,
                                              nuisance=dict(case.nuisance))),
                       case.hidden, [], 1000 + case.seed, folder / "data")
        except Exception as exc:
            raise SynthesisFailed(f"{case.hidden}: {type(exc).__name__}: {exc}") from None
    write_study(folder, "study.yaml", trials, False)
    return trials


def run(case: Case, folder: Path, workers: int = 0) -> dict[str, Any]:
    """Synthesize the case's data (``make_data``) and diagnose them; the diagnosis with the
    case added."""
    from orchestrator.diagnose import diagnose
    from orchestrator.study import load_study
    make_data(case, folder)
    diagnose(load_study(folder / "study.yaml"), folder / "out", workers=workers)
    doc = json.loads((folder / "out" / "diagnosis.json").read_text())
    doc["case"] = {"seed": case.seed, "family": case.family, "hidden": case.hidden,
                   "nuisance": dict(case.nuisance)}
    return doc


def judge(case: Case, doc: dict[str, Any], detectable: bool = True) -> bool:
    verdict = doc["verdict"]
    if case.family == "clean":
        return verdict == "explained_by_noise"
    named = [c["id"] for c in doc["causes"]]
    if verdict == "cause_found" and named and named[0] == case.id:
        return True
    if verdict == "ambiguous" and case.id in {*named, *doc["ambiguous_with"]}:
        return True
    return verdict == "explained_by_noise" and not detectable


def signal(case: Case, folder: Path) -> float:
    """Σ((model with the hidden effect − model without)/s)² over the fit trials' compared
    values, the quasi-static model's own: how far beyond noise the effect is."""
    from orchestrator.candidates import knee_candidates
    from orchestrator.switched import candidate_sets
    from orchestrator.execution import RunFailed
    from orchestrator.fitting import Problem
    from orchestrator.study import load_study
    from orchestrator.synthesize import parse_hidden
    from orchestrator.trial_model import trial_model
    from units import registry
    if case.family == "clean":
        return 0.0
    study = load_study(folder / "study.yaml")
    models = [trial_model(t, ["knee.solver=quasi_static"]) for t in study.trials
              if t.role == "fit"]
    candidate, values = parse_hidden(case.hidden,
                                     knee_candidates(registry.get("knee").declare()))
    sets = candidate_sets(models, candidate, values)
    problem = Problem(models)
    base = problem.vector([m.simulate([]) for m in models])
    try:
        hidden = problem.vector([m.simulate(s) for m, s in zip(models, sets)])
    except RunFailed:      # the quasi-static knee cannot hold the true strength: count it seen
        return math.inf
    return float(np.sum(((hidden - base) / problem.s) ** 2))
