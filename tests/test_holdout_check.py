"""The held-out trials judged under the explicit knee where the quasi-static knee, with the
cause, leaves one beyond noise (``holdout_check``), on trials whose runs are known arrays."""
from types import SimpleNamespace as NS

import numpy as np
import pytest

from orchestrator import holdout_check
from orchestrator.diagnosis_report import _judged_lines

SIGMA = 0.01
N = 40
DATA = np.random.default_rng(3).normal(0.0, SIGMA, N)       # the truth is 0, plus noise


def _trial(name):
    return NS(name=name, channels=[NS(name="y", unit="m", sigma=SIGMA, noise_source="given")],
              compare=NS(y={"y": DATA}, s={"y": np.full(N, SIGMA)}), reduce=lambda run: run,
              overrides=["knee.solver=quasi_static"])


def _run(offset):
    return {"y": np.full(N, offset)}


@pytest.fixture
def twins(monkeypatch):
    """Explicit twins that say which trial they are; the explicit knee's runs, keyed by
    (trial, whether the cause is on), and the jobs asked for."""
    monkeypatch.setattr(holdout_check, "explicit_twin", lambda m: NS(
        name=m.name, overrides=["knee.solver=explicit", "knee.numerical_damping=5"]))
    explicit = {("a", False): _run(0.05), ("a", True): _run(0.0),
                ("b", False): _run(0.04), ("b", True): _run(0.001)}
    asked = []

    def batch(jobs):
        asked.extend((t.name, bool(sets)) for t, sets in jobs)
        return [explicit[(t.name, bool(sets))] for t, sets in jobs]
    return NS(batch=batch, asked=asked, explicit=explicit)


def test_only_a_trial_left_beyond_noise_is_judged_again_and_by_the_explicit_knee_alone(twins):
    a, b = _trial("a"), _trial("b")
    # a: the quasi-static extended model leaves 3 × noise (a solver gap), the explicit
    # knee predicts it to the noise; b: within noise quasi-statically
    before, after = [_run(0.05), _run(0.04)], [_run(0.03), _run(0.0)]
    j = holdout_check.judge([a, b], before, after, [["knee.x=1"], ["knee.x=1"]], twins.batch)
    assert twins.asked == [("a", False), ("a", True)]       # two explicit runs, a's only
    assert j.before[0] is twins.explicit[("a", False)]
    assert j.after[0] is twins.explicit[("a", True)]
    assert j.before[1] is before[1] and j.after[1] is after[1]
    assert j.overrides == {"a": ["knee.solver=explicit", "knee.numerical_damping=5"]}
    ta, tb = j.trials["a"], j.trials["b"]
    assert (ta["solver"], tb["solver"]) == ("explicit", "quasi_static")
    assert ta["quasi_static"]["beyond_noise_after"] and not ta["explicit"]["beyond_noise_after"]
    assert ta["quasi_static"]["rms_normalized_after"] == pytest.approx(
        np.sqrt(np.mean(((DATA - 0.03) / SIGMA) ** 2)))
    assert tb["explicit"] is None and not tb["quasi_static"]["beyond_noise_after"]
    # the gain from the judged runs: the explicit knee's a, the quasi-static b
    judged = holdout_check.report([a, b], j.before, j.after)
    quasi = holdout_check.report([a, b], before, after)
    def rms(*offsets):
        return np.sqrt(np.mean([((DATA - o) / SIGMA) ** 2 for o in offsets]))
    assert judged["gain"] == pytest.approx(1.0 - rms(0.0, 0.0) / rms(0.05, 0.04))
    assert quasi["gain"] == pytest.approx(1.0 - rms(0.03, 0.0) / rms(0.05, 0.04))
    assert judged["gain"] > quasi["gain"] + 0.2
    text = "\n".join(_judged_lines({**judged, "trials": j.trials,
                                    "quasi_static": {k: quasi[k] for k in (
                                        "rms_normalized_before", "rms_normalized_after",
                                        "gain")}}))
    e = ta["explicit"]
    q = ta["quasi_static"]
    assert (f"a: {q['rms_normalized_before']:.2f} → {q['rms_normalized_after']:.2f} × noise "
            f"quasi-statically, {e['rms_normalized_before']:.2f} → "
            f"{e['rms_normalized_after']:.2f} explicitly") in text and "this trial" in text
    assert "Under the explicit knee too" not in text       # a is within noise explicitly
    ta["explicit"]["beyond_noise_after"] = True
    assert "Under the explicit knee too, a is left beyond noise" in "\n".join(_judged_lines(
        {**judged, "trials": j.trials, "quasi_static": quasi}))
    assert "b:" not in text


def test_asked_every_trial_is_judged_and_a_failed_explicit_run_keeps_the_quasi_static(twins):
    a, b = _trial("a"), _trial("b")
    before, after = [_run(0.05), _run(0.04)], [_run(0.0), _run(0.0)]
    j = holdout_check.judge([a, b], before, after, [["s"], ["s"]], twins.batch, every=True)
    assert sorted(twins.asked) == [("a", False), ("a", True), ("b", False), ("b", True)]
    assert set(j.overrides) == {"a", "b"}

    def failing(jobs):
        return ["RunFailed: stopped at t = 2 s" if t.name == "b" and sets else
                twins.explicit[(t.name, bool(sets))] for t, sets in jobs]
    j = holdout_check.judge([a, b], before, after, [["s"], ["s"]], failing, every=True)
    assert set(j.overrides) == {"a"} and j.after[1] is after[1]
    assert j.trials["b"]["solver"] == "quasi_static"
    assert "t = 2 s" in j.trials["b"]["error"]
    assert "could not run b (RunFailed" in "\n".join(_judged_lines(
        {"trials": {"b": j.trials["b"]}}))


def test_a_holdout_the_extended_model_cannot_run_keeps_its_before_and_says_why():
    a = _trial("a")
    rep = holdout_check.report([a], [_run(0.05)], "RunFailed: stopped at t = 3 s")
    assert rep["gain"] is None and "t = 3 s" in rep["error"]
    assert rep["rms_normalized_before"] == pytest.approx(
        np.sqrt(np.mean(((DATA - 0.05) / SIGMA) ** 2)))
