"""The held-out trials' report, and those trials judged again under the explicit knee where
the quasi-static knee, with the cause switched on, still predicts one beyond its noise.

The gain is the extended model's, and the model of record is the explicit knee: the
quasi-static knee is its fast approximation (``solver_gap``), whose gap the fit trials are
checked for but the held-out trials are not, and there the two solvers can part. Measured,
seed 1's LCL a third softer (laxity, held out at 15 and 45 deg; the data from the explicit
knee under drawn damping, mass scaling and friction): with the fitted LCL the quasi-static
knee left the 15/45 deg trial at 60 × noise (its internal rotation 102 × noise: at a 45 deg
hold it rests in the tibia's other equilibrium, 16.6 deg against the data's 9.0) and the
held-out gain at 0.04; the explicit knee at the same strength, 34.6 → 21.1 × noise on that
trial, and the gain 0.43 (95 % 0.37 to 0.80). The 21 × noise it leaves is the nuisance
settings' (under the data's own, the explicit knee predicts the trial to 0.39 × noise):
which equilibrium a hold rests in depends on how the knee moves into it.

So where a held-out trial's quasi-static "after" is beyond noise (χ² over its compared
values past the χ²(n) upper ``ALPHA`` quantile; or every held-out trial, asked to), it runs
again under the explicit knee (``solver_gap.explicit_twin``), baseline and extended, and
both its "before" and its "after" are the explicit knee's, never one solver's before against
the other's after. Which trials are judged so depends only on the quasi-static "after", not
on which solver fits better; the quasi-static figures stay in the report. Two explicit runs
a trial judged; a trial the explicit knee cannot run keeps its quasi-static figures and
says why.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable, Sequence

from .diagnosis_statistics import beyond_noise, channel_report, gain
from .fitting import Problem
from .solver_gap import explicit_twin
from .trial_model import TrialModel

Batch = Callable[[list[tuple[TrialModel, list[str]]]], list]


@dataclass
class Judged:
    #: per held-out trial, the runs its "before" and "after" are read from
    before: list
    after: list
    #: per trial name judged under the explicit knee: the overrides that solve it so (in
    #: place of the diagnosis's quasi-static ones; ``extended/`` is written with them)
    overrides: dict[str, list[str]] = field(default_factory=dict)
    #: per held-out trial: the solver its figures are from, and both solvers' figures
    trials: dict[str, Any] = field(default_factory=dict)


def beyond(model: TrialModel, run: dict) -> bool:
    """Whether ``run`` predicts ``model``'s trial beyond its noise."""
    problem = Problem([model])
    return beyond_noise(problem.chi2([run]), problem.n)


def judge(models: Sequence[TrialModel], before: Sequence[dict], after: Sequence[dict],
          cause_sets: Sequence[list[str]], batch: Batch, every: bool = False) -> Judged:
    """The held-out trials whose quasi-static ``after`` is beyond noise (``every``: all of
    them) run under the explicit knee at the baseline and with the cause (``cause_sets``:
    per trial, its overrides); ``batch`` evaluates (trial, overrides) jobs, a failed one
    giving its error text."""
    out = Judged(list(before), list(after))
    picked = [k for k, (m, a) in enumerate(zip(models, after)) if every or beyond(m, a)]
    twins = {k: explicit_twin(models[k]) for k in picked}
    picked = [k for k in picked if twins[k] is not None]
    flat = batch([(twins[k], []) for k in picked]
                 + [(twins[k], list(cause_sets[k])) for k in picked]) if picked else []
    ran = dict(zip(picked, zip(flat[:len(picked)], flat[len(picked):])))
    for k, m in enumerate(models):
        entry: dict[str, Any] = {"solver": "quasi_static",
                                 "quasi_static": _figures(m, before[k], after[k]),
                                 "explicit": None, "error": None}
        if k in ran:
            b, a = ran[k]
            if isinstance(b, str) or isinstance(a, str):
                entry["error"] = b if isinstance(b, str) else a
            else:
                entry.update(solver="explicit", explicit=_figures(m, b, a))
                out.before[k], out.after[k] = b, a
                out.overrides[m.name] = list(twins[k].overrides)
        out.trials[m.name] = entry
    return out


def _figures(model: TrialModel, before: dict, after: dict) -> dict[str, Any]:
    rep = channel_report([model], [before], [after])
    return {"rms_normalized_before": rep["rms_normalized_before"],
            "rms_normalized_after": rep["rms_normalized_after"],
            "beyond_noise_after": beyond(model, after)}


def report(models: Sequence[TrialModel], before: Sequence[dict],
           after: Sequence[dict] | str) -> dict[str, Any]:
    """The held-out trials' residuals before and after, and the gain; where the extended
    model could not run them (``after`` its error: the quasi-static knee can fail where a
    fitted strength is strong), the "before" kept, no "after", no gain, and why."""
    if isinstance(after, str):
        return {**channel_report(models, before, None), "gain": None, "gain_ci95": None,
                "informative": None, "error": after}
    return {**channel_report(models, before, after), **gain(models, before, after)}
