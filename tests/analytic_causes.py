"""Causes whose misfit is known in closed form, for the fit's and the intervals' tests: a
decay with a line beside it, and a tone whose misfit has a minimum in each period."""
from __future__ import annotations

import numpy as np


def analytic(slope: float):
    """y = amplitude·exp(−rate·t) + slope·t at σ = 0.01, two causes of it (the rate has no
    signature at zero amplitude) and a third that is not: the pieces a fit takes."""
    from types import SimpleNamespace as NS

    from orchestrator.diagnosis_statistics import Score
    from orchestrator.fitting import Problem
    t = np.linspace(0.0, 1.0, 40)
    sigma = 0.01
    decay = NS(id="decay", strengths=[NS(name="amplitude", range=(0.0, 2.0), unit="1"),
                                      NS(name="rate", range=(0.0, 5.0), unit="1/s")])
    line = NS(id="line", strengths=[NS(name="slope", range=(-1.0, 1.0))])
    wave = NS(id="wave", strengths=[NS(name="size", range=(-1.0, 1.0))])

    def model(setting):
        v = {c.id: values for c, values in setting}
        return (v.get("decay", {}).get("amplitude", 0.0)
                * np.exp(-v.get("decay", {}).get("rate", 0.0) * t)
                + v.get("line", {}).get("slope", 0.0) * t
                + v.get("wave", {}).get("size", 0.0) * np.sin(6 * np.pi * t))

    truth = {"amplitude": 0.8, "rate": 2.0, "slope": slope}
    y = model([(decay, {"amplitude": 0.8, "rate": 2.0}), (line, {"slope": slope})])
    problem = NS(n=t.size, s=np.full(t.size, sigma), vector=lambda runs: runs[0],
                 residual=lambda runs: (y - runs[0]) / sigma)
    problem.chi2 = lambda runs: Problem.chi2(problem, runs)
    scores = [Score(decay, np.column_stack([np.ones_like(t), 0 * t]) / sigma),
              Score(line, t[:, None] / sigma),
              Score(wave, np.sin(6 * np.pi * t)[:, None] / sigma)]
    calls = []

    def run(settings):
        calls.append(len(settings))
        return [[model(s)] for s in settings]
    return NS(t=t, sigma=sigma, decay=decay, line=line, truth=truth, problem=problem,
              r0=y / sigma, scores=scores, run=run, calls=calls)


def tone(pitch: float):
    """y = sin(2π·pitch·t) at σ = 0.01, pitch in [0, 4]: a misfit with a minimum in each
    period, where Levenberg-Marquardt from the linear start stops in the wrong one."""
    from types import SimpleNamespace as NS

    from orchestrator.diagnosis_statistics import Score
    from orchestrator.fitting import Problem
    t = np.linspace(0.0, 1.0, 60)
    sigma = 0.01
    tone = NS(id="tone", target="tone", strengths=[NS(name="pitch", range=(0.0, 4.0))])

    def model(setting):
        return sum((np.sin(2 * np.pi * v["pitch"] * t) for _, v in setting), 0 * t)

    y = model([(tone, {"pitch": pitch})])
    problem = NS(n=t.size, s=np.full(t.size, sigma), vector=lambda runs: runs[0],
                 residual=lambda runs: (y - runs[0]) / sigma)
    problem.chi2 = lambda runs: Problem.chi2(problem, runs)
    score = Score(tone, (2 * np.pi * t)[:, None] / sigma)
    score.p_adjusted = 0.0
    calls = []

    def run(settings):
        calls.append(len(settings))
        return [[model(s)] for s in settings]
    return NS(n=t.size, problem=problem, score=score, r0=y / sigma, run=run, calls=calls)
