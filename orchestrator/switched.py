"""The --set overrides that switch the catalog's candidates on in each trial of a study,
and the evaluations (trial, overrides) of a setting: what every stage of the diagnosis
runs and what ``extended/`` writes."""
from __future__ import annotations

from typing import Any, Sequence

from .candidates import Candidate, instance_todays, switch_on
from .scenario import load_scenario
from .trial_model import TrialModel

#: per (trial, unit): the instance's parameter values as the trial sets them, read once
_TODAY: dict[tuple[str, str], list[tuple[str, dict[str, Any]]]] = {}


def candidate_sets(models: Sequence[TrialModel], candidate: Candidate,
                   values: dict[str, float]) -> list[list[str]]:
    """Per trial, the --set overrides that switch ``candidate`` on at ``values``."""
    out = []
    for m in models:
        key = (m.key(()), candidate.unit)
        if key not in _TODAY:
            _TODAY[key] = instance_todays(load_scenario(
                m.trial.scenario, [*m.trial.overrides, *m.overrides]), candidate.unit)
        out.append(switch_on(_TODAY[key], candidate, values))
    return out


def setting_jobs(models: Sequence[TrialModel], setting: Sequence[tuple[Candidate, dict]]
                 ) -> list[tuple[TrialModel, list[str]]]:
    """One evaluation per trial with every (candidate, values) of ``setting`` switched on."""
    per_trial: list[list[str]] = [[] for _ in models]
    for candidate, values in setting:
        for k, sets in enumerate(candidate_sets(models, candidate, values)):
            per_trial[k] += sets
    return list(zip(models, per_trial))
