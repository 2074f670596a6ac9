"""The fit checked and corrected under a second, "explicit" model (``solver_gap``), on
analytic models whose explicit twin differs by a known gap."""
from types import SimpleNamespace as NS

import numpy as np
import pytest

from orchestrator.diagnosis_report import _gap_lines
from orchestrator.diagnosis_statistics import Score
from orchestrator.fitting import Problem, fit
from orchestrator.solver_gap import SHIFT, as_json, correct, explicit_twin, needed

T = np.linspace(0.0, 1.0, 50)
SIGMA = 0.01
TRUTH = {"amplitude": 0.8, "rate": 2.0}
DECAY = NS(id="decay", target="decay",
           strengths=[NS(name="amplitude", range=(0.0, 2.0)), NS(name="rate", range=(0.0, 5.0))])


def quasi_static(values):
    return values["amplitude"] * np.exp(-values["rate"] * T)


def _case(gap, noise_seed=None):
    """Data from the explicit model (the quasi-static one plus ``gap(values)``) at the
    truth; the quasi-static fit to them; the runs of both models, counted."""
    def explicit_model(values):
        return quasi_static(values) + gap(values)
    y = explicit_model(TRUTH)
    if noise_seed is not None:
        y = y + np.random.default_rng(noise_seed).normal(0.0, SIGMA, T.size)
    model = NS(name="fit", channels=[NS(name="y")],
               compare=NS(y={"y": y}, s={"y": np.full(T.size, SIGMA)}), reduce=lambda run: run)
    problem = Problem([model])
    calls = {"quasi_static": 0, "explicit": 0}

    def runner(kind, f):
        def run(settings):
            calls[kind] += len(settings)
            return [[{"y": f({k: v for _, vals in s for k, v in vals.items()})}]
                    for s in settings]
        return run
    run, explicit = runner("quasi_static", quasi_static), runner("explicit", explicit_model)
    J0 = np.column_stack([np.exp(-T), -T * np.exp(-T)]) / SIGMA
    score = Score(DECAY, J0)
    first, = fit([[score]], y / SIGMA, problem, run)
    return NS(problem=problem, run=run, explicit=explicit, fit=first, by_id={"decay": score},
              calls=calls, y=y, explicit_model=explicit_model)


def _chi2(case, values):
    r = (case.y - case.explicit_model(values)) / SIGMA
    return float(r @ r)


def test_a_gap_the_quasi_static_fit_takes_up_is_corrected_to_the_explicit_models_fit():
    # the explicit model sits a smooth 0.05·(1 − t) above the quasi-static one: fitted alone,
    # the quasi-static decay takes the gap up with biased strengths
    c = _case(lambda v: 0.05 * (1.0 - T))
    biased = c.fit.values
    assert abs(biased["amplitude"] - TRUTH["amplitude"]) > 0.02
    gap = correct([c.fit], 1.0, c.problem, c.run, c.explicit, c.by_id)
    assert gap.corrected and gap.settled is not None and gap.ended == "within"
    # a gap that does not depend on the strengths: one correction reaches the truth, and
    # the next round's gap calls for no step
    assert gap.causes[0].values == pytest.approx(TRUTH, rel=1e-3)
    first, kept = gap.rounds[0], gap.rounds[gap.kept]
    assert max(abs(s) for s in first.shift) > SHIFT
    assert max(abs(s) for s in kept.shift) < 1e-3
    assert first.chi2_explicit == pytest.approx(_chi2(c, biased))
    # (to the fit's own tolerance; noise would give 50)
    assert kept.chi2_explicit < 0.01 < 100 < first.chi2_explicit
    # the gap's RMS, × noise: 0.05·RMS(1 − t) / σ
    assert first.gap["fit:y"] == pytest.approx(5.0 * np.sqrt(np.mean((1 - T) ** 2)), rel=1e-6)
    # one explicit run a round; the corrected fit's intervals settled on the corrected misfit
    assert c.calls["explicit"] == len(gap.rounds)
    assert gap.settled.checked["decay"]["amplitude"]["holds"]
    doc = as_json(gap)
    assert doc["corrected"] and doc["strengths"] == ["decay:amplitude", "decay:rate"]
    text = "\n".join(_gap_lines(doc))
    assert "Bandler et al. 2004" in text and "corrected fit's" in text


def test_a_gap_within_the_intervals_leaves_the_fit_as_it_is():
    c = _case(lambda v: 1e-4 * (1.0 - T), noise_seed=3)
    before = dict(c.fit.values)
    gap = correct([c.fit], 1.0, c.problem, c.run, c.explicit, c.by_id)
    assert not gap.corrected and len(gap.rounds) == 1 and gap.causes[0].values == before
    assert gap.ended == "within"
    assert max(abs(s) for s in gap.rounds[0].shift) < SHIFT
    assert c.calls["explicit"] == 1
    assert "quasi-static fit stands" in _gap_lines(as_json(gap))[0]


def test_a_correction_the_explicit_model_does_not_bear_out_is_not_taken():
    # the explicit model matches the quasi-static one only near the quasi-static fit's
    # amplitude and falls away from it: the step the gap calls for makes it worse
    c0 = _case(lambda v: 0.05 * (1.0 - T))
    near = c0.fit.values["amplitude"]
    c = _case(lambda v: 0.05 * (1.0 - T) + 50.0 * (v["amplitude"] - near) ** 2)
    c.fit = c0.fit
    gap = correct([c.fit], 1.0, c.problem, c.run, c.explicit, c.by_id)
    assert not gap.corrected and gap.kept == 0 and gap.causes[0] is c.fit
    assert gap.ended == "not_borne_out"
    assert len(gap.rounds) == 2
    assert gap.rounds[1].chi2_explicit > gap.rounds[0].chi2_explicit
    assert "quasi-static fit stands" in _gap_lines(as_json(gap))[0]


def test_no_correction_where_the_explicit_model_fits_the_data_worse():
    # data from the quasi-static model itself, the explicit one off by a gap the decay
    # takes up only in part (a ringing): the data prefer the quasi-static fit
    c = _case(lambda v: 0.05 * (1.0 - T) + 0.03 * np.sin(6 * np.pi * T), noise_seed=5)
    c.problem.y = quasi_static(TRUTH) + np.random.default_rng(5).normal(0.0, SIGMA, T.size)
    c.fit, = fit([[c.by_id["decay"]]], c.problem.y / SIGMA, c.problem, c.run)
    gap = correct([c.fit], 1.0, c.problem, c.run, c.explicit, c.by_id)
    assert gap.ended == "quasi_static_better" and not gap.corrected and len(gap.rounds) == 2
    first, second = gap.rounds
    assert max(abs(s) for s in first.shift) > SHIFT           # it would have moved them
    assert first.chi2_quasi_static + 3.84 < second.chi2_explicit < first.chi2_explicit
    assert gap.causes[0] is c.fit
    assert "not the data's" in _gap_lines(as_json(gap))[0]


def test_a_correction_within_noise_of_the_quasi_static_fit_goes_to_the_explicit_model():
    # the explicit model is the model of record: data from the quasi-static one, with noise
    # ten times as large, which the explicit one (its gap taken up by the decay) fits a
    # little worse, within noise: the correction is taken
    c = _case(lambda v: 0.05 * (1.0 - T))
    sigma = 10 * SIGMA
    c.problem.y = quasi_static(TRUTH) + np.random.default_rng(2).normal(0.0, sigma, T.size)
    c.problem.s = np.full(T.size, sigma)
    c.fit, = fit([[c.by_id["decay"]]], c.problem.y / sigma, c.problem, c.run)
    gap = correct([c.fit], 1.0, c.problem, c.run, c.explicit, c.by_id)
    assert gap.corrected
    first, kept = gap.rounds[0], gap.rounds[gap.kept]
    assert first.chi2_quasi_static < kept.chi2_explicit < first.chi2_quasi_static + 3.84


def test_a_gap_that_opens_away_from_the_fit_is_found_by_the_explicit_design():
    # one strength a in [0, 2]; the explicit model parts from the quasi-static one only past
    # a = 1.1 (another equilibrium), by a gap the quasi-static fit takes up with a < 1:
    # at the fit the two agree, and the misfit left (the gap's ringing) is beyond noise
    f, w = np.exp(-2.0 * T), np.sin(6 * np.pi * T)
    level = NS(id="level", target="level", strengths=[NS(name="a", range=(0.0, 2.0))])

    def switch(a):
        return 1.0 / (1.0 + np.exp(-(a - 1.1) / 0.02))

    def qs(v):
        return v["a"] * f

    def ex(v):
        return qs(v) + 0.2 * switch(v["a"]) * (-3.0 * f + w)
    y = ex({"a": 1.5})
    model = NS(name="fit", channels=[NS(name="y")],
               compare=NS(y={"y": y}, s={"y": np.full(T.size, SIGMA)}), reduce=lambda run: run)
    problem = Problem([model])

    def runner(g):
        return lambda settings: [[{"y": g({k: v for _, vals in s for k, v in vals.items()})}]
                                 for s in settings]
    score = Score(level, (f / SIGMA)[:, None])
    first, = fit([[score]], y / SIGMA, problem, runner(qs))
    assert 0.9 < first.values["a"] < 0.95          # where switch() is nil: the solvers agree
    local = correct([first], 1.0, problem, runner(qs), runner(ex), {"level": score})
    assert local.ended == "within" and not local.corrected and local.design is None
    beyond = lambda chi2: chi2 > 2.0 * T.size                # noqa: E731
    gap = correct([first], 1.0, problem, runner(qs), runner(ex), {"level": score},
                  left=beyond)
    assert len(gap.design["points"]) == 8 and gap.corrected
    assert [r.start for r in gap.rounds][:3] == ["fit", "design", "correction"]
    assert gap.causes[0].values["a"] == pytest.approx(1.5, abs=2e-3)
    assert gap.rounds[gap.kept].chi2_explicit < 1.0 < gap.rounds[0].chi2_quasi_static
    text = _gap_lines(as_json(gap))[0]
    assert "design" in text and "corrected fit's" in text


def test_an_explicit_run_that_fails_is_reported_and_the_fit_kept():
    c = _case(lambda v: 0.05 * (1.0 - T))
    failing = lambda settings: ["PF contact 6.1 mm deep"] * len(settings)   # noqa: E731
    gap = correct([c.fit], 1.0, c.problem, c.run, failing, c.by_id)
    assert not gap.corrected and gap.rounds[0].error == "PF contact 6.1 mm deep"
    assert gap.ended == "error"
    assert "could not be checked" in _gap_lines(as_json(gap))[0]


def test_the_check_runs_where_the_fit_shows_the_models_own_error():
    from orchestrator.cause_intervals import Settled
    c = _case(lambda v: 0.0 * T)
    held = Settled([c.fit], {"decay": {"amplitude": {"holds": True}}}, {})
    flagged = Settled([c.fit], {"decay": {"amplitude": {"holds": False}}}, {})
    assert not needed([c.fit], held, within_noise=True)
    assert needed([c.fit], held, within_noise=False)
    assert needed([c.fit], flagged, within_noise=True)
    assert not needed([], flagged, within_noise=False)


def test_the_explicit_twin_of_a_trial_runs_its_knee_explicitly_settled_at_rest(tmp_path):
    from orchestrator.scenario import find_scenario
    from orchestrator.study import Trial
    from orchestrator.trial_model import TrialModel
    laxity = find_scenario("laxity")        # solves its knee quasi-statically itself

    def model(trial_sets, diagnosis_sets, limit=None):
        trial = Trial("fit", laxity, tmp_path / "fit.h5", overrides=trial_sets)
        return TrialModel(trial, None, [], "time", None, overrides=diagnosis_sets,
                          time_limit=limit, time_limit_why="20 x its baseline")
    twin = explicit_twin(model([], ["knee.solver=quasi_static"], 60.0))
    # explicit by name, and damped for rest unless the trial says otherwise
    assert twin.overrides == ["knee.solver=explicit", "knee.numerical_damping=5"]
    assert twin.time_limit == 600.0 and "20 x its baseline" in twin.time_limit_why
    own = explicit_twin(model(["knee.numerical_damping=8"], ["knee.solver=quasi_static"]))
    assert own.overrides == ["knee.solver=explicit"] and own.time_limit is None
    # a diagnosis that does not solve the knee quasi-statically has no twin to run
    assert explicit_twin(model([], [])) is None
