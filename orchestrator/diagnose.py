"""``kneecosim diagnose``: what the simulation gets wrong, the cause, the extended model and
its gain on held-out trials.

The method, in the order it runs (every model evaluation through the log and the pool):

1. **Baseline.** Each fit trial run as the study gives it (knee solved quasi-statically),
   compared with the data (``trial_model``): the residual r = (measured − model)/s, s the
   noise of each compared value with the model's resolution in quadrature. Consistent with
   noise when χ² = Σr² is not beyond the χ²(N) upper ``ALPHA`` quantile.
2. **Signatures and score tests.** Each candidate of the catalog (``candidates``), every
   strength moved by a step (``STEP`` of its range, towards the side it has): the change of
   every compared value per unit strength, normalized like r (G, N × k). The score
   (Lagrange-multiplier) test of "strength 0" against the residual, as an F statistic so an
   under-stated noise does not make everything significant:
   F = (rᵀP r / k) / max(1, (rᵀr − rᵀP r)/(N − k)), P the projection on G's columns;
   p-values Holm-corrected for the number of candidates tried. Nothing significant and χ²
   consistent: ``explained_by_noise``, nothing fitted.
3. **Fits.** The ``FITTED`` most significant candidates (at most ``PER_STRUCTURE`` of them on
   one ligament or structure: measured, a strong thigh-calf contact ranked fifth behind four
   variants of the PFL that mimic it to first order) fitted, their strengths inside their
   ranges, by a bounded Gauss-Newton (Levenberg-Marquardt) whose finite-difference columns run
   in parallel, from the linear estimate and from half of it (a strength with no signature
   at zero, which only modulates another, from midway into each side of its range); a run
   the knee cannot solve is a rejected step. Ranked by AIC = χ² + 2k.
   A second cause is added only when, on what the first leaves, its score test passes the
   same corrected level and the joint fit lowers the AIC.
4. **Ambiguity.** A candidate whose fit explains the data as well as the best (Δχ², over the
   residual variance factor, below the χ²(1) 95 % quantile) makes the verdict ``ambiguous``:
   no guess between them; the report names the held-out trial whose predictions of the two
   differ most, and the trial of a menu the study's rig could run that would separate them
   (``separating``). Each candidate's collinearity index with the first cause (Brun et al. 2001,
   of their signatures at zero) is in the ranking: a high index with a clearly worse fit
   means the data separate them only through the model's nonlinearity.
5. **Gain** on the holdout trials only: 1 − RMS_after/RMS_before of their normalized residual,
   with a bootstrap 95 % interval over their compared values.
``unexplained``: the residual is beyond noise and no candidate is significant, or the best
fit removes less than ``EXPLAINED`` of the excess χ².
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np
from scipy import stats

from units import registry
from units.errors import InputError

from .candidates import Candidate, instance_todays, knee_candidates, select, switch_on
from .diagnosis_statistics import ALPHA, Score, channel_report, collinearity, gain, score_test
from .pool import make_pool
from .scenario import load_scenario
from .separating import difference, proposals
from .study import Study
from .trial_model import EvaluationCache, TrialModel, evaluate, trial_model

STEP = 0.1
FITTED = 4
#: of the fitted candidates, at most this many on one structure (``_diverse``)
PER_STRUCTURE = 2
EXPLAINED = 0.5
ITERATIONS = 16
#: finite-difference step of a fit, × the strength's range: small against the curvature of
#: the misfit along a correlated pair (a thigh-calf scale and onset), large against the
#: quasi-static solver's own noise (its tolerance moves a value by micrometres)
FD_STEP = 0.005


@dataclass
class Fit:
    candidate: Candidate
    values: dict[str, float]
    chi2: float
    jacobian: np.ndarray | None = None
    residual: np.ndarray | None = None
    evaluations: int = 0
    #: this candidate's first column in ``jacobian`` (a joint fit holds both causes')
    column: int = 0

    @property
    def k(self) -> int:
        return len(self.candidate.strengths)

    @property
    def aic(self) -> float:
        return self.chi2 + 2.0 * self.k


    def covariance(self, phi: float = 1.0) -> np.ndarray | None:
        """The strengths' covariance from the Gauss-Newton Jacobian (of the joint fit, if
        any), scaled by the residual variance factor ``phi`` (≥ 1: a fit left beyond noise
        widens its intervals, as the score test's F form does); None if singular."""
        J = self.jacobian
        if J is None or J.shape[1] < self.column + self.k:
            return None
        try:
            full = phi * np.linalg.inv(J.T @ J)
        except np.linalg.LinAlgError:
            return None
        return full[self.column:self.column + self.k, self.column:self.column + self.k]


@dataclass
class Diagnosis:
    verdict: str
    causes: list[Fit]
    ambiguous_with: list[str]
    scores: list[Score]
    fits: list[Fit]
    baseline_chi2: float
    n: int
    fit_residuals: dict[str, Any]
    holdout: dict[str, Any] | None
    separating: dict[str, Any] = field(default_factory=dict)
    evaluations: int = 0
    computed: int = 0
    wall_time_s: float = 0.0
    #: the residual variance factor of the final fit, max(1, χ²/(N − k))
    phi: float = 1.0
    #: per trial name, the model's samples before and after (for the figures)
    before: dict[str, Any] = field(default_factory=dict)
    after: dict[str, Any] = field(default_factory=dict)


class Evaluator:
    """Model evaluations of a study's trials through the log and the pool, in batches."""

    def __init__(self, log: EvaluationCache, pool: Any,
                 progress: Callable[[int, int], None] | None) -> None:
        self.log, self.pool, self.progress = log, pool, progress
        self.done = self.computed = 0
        self.total = 0

    def expect(self, n: int) -> None:
        self.total += n

    def batch(self, jobs: Sequence[tuple[TrialModel, Sequence[str]]]
              ) -> list[dict[str, np.ndarray] | str]:
        """Each (trial, overrides) evaluated: the trial's channels, or the error text."""
        out: list[Any] = [None] * len(jobs)
        todo, keys = [], []
        for i, (model, sets) in enumerate(jobs):
            key = model.key(sets)
            hit = self.log.get(key)
            if hit is not None:
                out[i] = hit[0] if hit[0] is not None else hit[1]
                self._tick()
            else:
                todo.append(i)
                keys.append(key)

        def done(j: int, outcome: tuple) -> None:
            i = todo[j]
            values, error, wall = outcome
            model, sets = jobs[i]
            self.log.put(keys[j], model.name, sets, values, error, wall)
            out[i] = values if values is not None else error
            self.computed += 1
            self._tick()

        def lost(exc: BaseException) -> tuple:
            return None, f"{type(exc).__name__}: {exc}", math.nan

        self.pool.run([(jobs[i][0], list(jobs[i][1])) for i in todo], done, lost)
        return out

    def _tick(self) -> None:
        self.done += 1
        if self.progress is not None:
            self.progress(self.done, max(self.total, self.done))


class Problem:
    """The fit trials' compared values stacked into one residual vector."""

    def __init__(self, models: Sequence[TrialModel]) -> None:
        self.models = list(models)
        self.y = np.concatenate([m.compare.y[c.name] for m in self.models for c in m.channels])
        self.s = np.concatenate([m.compare.s[c.name] for m in self.models for c in m.channels])
        self.n = self.y.size

    def vector(self, runs: Sequence[dict[str, np.ndarray]]) -> np.ndarray:
        """The model's compared values (stacked like ``y``) from one run per trial."""
        parts = []
        for m, run in zip(self.models, runs):
            reduced = m.reduce(run)
            parts += [reduced[c.name] for c in m.channels]
        return np.concatenate(parts)

    def residual(self, runs: Sequence[dict[str, np.ndarray]]) -> np.ndarray:
        return (self.y - self.vector(runs)) / self.s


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


def _diverse(ranked: Sequence[Score], n: int, per_structure: int = PER_STRUCTURE
             ) -> list[Score]:
    """The first ``n`` of ``ranked``, at most ``per_structure`` of them on one structure (a
    ligament's stiffness, reference strain and attachments are one structure): the linear
    score test ranks a nonlinear cause below the variants of a structure that mimic it to
    first order, and the fits, not the ranking, are what tell them apart."""
    out: list[Score] = []
    count: dict[str, int] = {}
    for s in ranked:
        key = s.candidate.target.split(".")[0]
        if count.get(key, 0) < per_structure:
            out.append(s)
            count[key] = count.get(key, 0) + 1
        if len(out) == n:
            break
    return out


def _starts(G: np.ndarray, r0: np.ndarray, lo: np.ndarray, hi: np.ndarray
            ) -> list[np.ndarray]:
    """The two starting points of a fit: the linear estimate from the signatures and half
    of it. A strength whose signature is nil (it only modulates another: a thigh-calf
    contact's onset does nothing while its scale is zero) has no estimate; the two starts
    put it midway into each side of its range instead."""
    est = np.clip(np.linalg.lstsq(G, r0, rcond=None)[0], lo, hi)
    starts = [est, 0.5 * est]
    norms = np.linalg.norm(G, axis=0)
    for j in np.flatnonzero(norms <= 1e-9 * max(float(norms.max()), 1e-300)):
        sides = (0.5 * lo[j], 0.5 * hi[j]) if lo[j] < 0.0 < hi[j] else (
            lo[j] + 0.25 * (hi[j] - lo[j]), lo[j] + 0.75 * (hi[j] - lo[j]))
        for x, side in zip(starts, sides):
            x[j] = side
    return starts


def _steps(candidate: Candidate) -> dict[str, float]:
    steps = {}
    for s in candidate.strengths:
        lo, hi = s.range
        steps[s.name] = STEP * (hi if hi > 0.0 else lo)
    return steps


class Diagnoser:
    def __init__(self, study: Study, candidates: Sequence[Candidate], fit: Sequence[TrialModel],
                 holdout: Sequence[TrialModel], evaluator: Evaluator) -> None:
        self.study, self.candidates = study, list(candidates)
        self.fit_models, self.holdout_models = list(fit), list(holdout)
        self.ev = evaluator
        self.problem = Problem(self.fit_models)

    # -- evaluations ------------------------------------------------------------------------
    def runs(self, models: Sequence[TrialModel], settings: Sequence[tuple[Candidate, dict]]
             ) -> list[list[dict[str, np.ndarray]] | str]:
        """For each setting (a list of (candidate, values) switched on together), one run per
        trial; a setting whose run failed gives the error text."""
        jobs = []
        for setting in settings:
            per_trial = [[] for _ in models]
            for candidate, values in setting:
                for k, sets in enumerate(candidate_sets(models, candidate, values)):
                    per_trial[k] += sets
            jobs += [(m, sets) for m, sets in zip(models, per_trial)]
        self.ev.expect(len(jobs))
        flat = self.ev.batch(jobs)
        out = []
        n = len(models)
        for i in range(len(settings)):
            chunk = flat[i * n:(i + 1) * n]
            bad = next((c for c in chunk if isinstance(c, str)), None)
            out.append(bad if bad is not None else chunk)
        return out

    # -- the method ---------------------------------------------------------------------------
    def run(self) -> Diagnosis:
        start = time.perf_counter()
        P = self.problem
        base = self.runs(self.fit_models, [[]])[0]
        if isinstance(base, str):
            raise InputError(f"the baseline run failed: {base}")
        r0 = P.residual(base)
        chi0 = float(r0 @ r0)
        consistent = chi0 <= stats.chi2.ppf(1.0 - ALPHA, P.n)
        scores = self.scores(r0, base)
        significant = [s for s in scores if s.p_adjusted < ALPHA]
        fits: list[Fit] = []
        causes: list[Fit] = []
        phi = 1.0
        ambiguous: list[str] = []
        separating: dict[str, Any] = {}
        if significant:
            fits = self.fit([[s] for s in _diverse(significant, FITTED)], r0)
            fits.sort(key=lambda f: f.aic)
        if not fits:
            verdict = "explained_by_noise" if consistent and not significant else "unexplained"
        else:
            best = fits[0]
            causes = [best]
            second = self.second_cause(best, scores, r0)
            if second is not None:
                causes = [best, second]
            final = causes[-1] if len(causes) == 1 else second
            phi = max(1.0, final.chi2 / max(1, P.n - sum(c.k for c in causes)))
            threshold = stats.chi2.ppf(0.95, 1)
            for other in fits[1:]:
                if other.candidate.id in {c.candidate.id for c in causes}:
                    continue
                if (other.chi2 - best.chi2) / phi < threshold:
                    ambiguous.append(other.candidate.id)
            for sc in scores:
                if sc.candidate.id != best.candidate.id:
                    sc.collinearity = collinearity(self._score(best), sc)
            excess = chi0 - P.n
            explained = (chi0 - final.chi2) / excess if excess > 0 else 1.0
            if explained < EXPLAINED:
                verdict = "unexplained"
            elif ambiguous:
                verdict = "ambiguous"
            else:
                verdict = "cause_found"
        holdout = None
        after = self._final_runs(self.fit_models, causes) if causes else base
        fit_report = channel_report(self.fit_models, base, after)
        before_runs = {m.name: r for m, r in zip(self.fit_models, base)}
        after_runs = {m.name: r for m, r in zip(self.fit_models, after)}
        if self.holdout_models:
            hb = self.runs(self.holdout_models, [[]])[0]
            if isinstance(hb, str):
                raise InputError(f"the holdout baseline run failed: {hb}")
            ha = self._final_runs(self.holdout_models, causes) if causes else hb
            holdout = channel_report(self.holdout_models, hb, ha)
            before_runs.update({m.name: r for m, r in zip(self.holdout_models, hb)})
            after_runs.update({m.name: r for m, r in zip(self.holdout_models, ha)})
            holdout.update(gain(self.holdout_models, hb, ha))
        if ambiguous:
            separating = self.separate(causes[0], [f for f in fits
                                                   if f.candidate.id in ambiguous])
        return Diagnosis(verdict, causes, ambiguous, scores, fits, chi0, P.n, fit_report,
                         holdout, separating, self.ev.done, self.ev.computed,
                         time.perf_counter() - start, phi, before_runs, after_runs)

    def _final_runs(self, models: Sequence[TrialModel], causes: Sequence[Fit]
                    ) -> list[dict[str, np.ndarray]]:
        run = self.runs(models, [[(c.candidate, c.values) for c in causes]])[0]
        if isinstance(run, str):
            raise InputError(f"the extended model's run failed: {run}")
        return run

    def scores(self, r0: np.ndarray, base: Sequence[dict[str, np.ndarray]]) -> list[Score]:
        P = self.problem
        settings, owners = [], []
        for c in self.candidates:
            for name, h in _steps(c).items():
                settings.append([(c, {name: h})])
                owners.append((c, name, h))
        runs = self.runs(self.fit_models, settings)
        y0 = P.vector(base)
        columns: dict[str, list[np.ndarray]] = {}
        errors: dict[str, str] = {}
        for (c, name, h), run in zip(owners, runs):
            if isinstance(run, str):
                errors[c.id] = run
                continue
            columns.setdefault(c.id, []).append((P.vector(run) - y0) / h / P.s)
        out = []
        for c in self.candidates:
            if c.id in errors or len(columns.get(c.id, [])) != len(c.strengths):
                out.append(Score(c, None, error=errors.get(c.id, "no signature")))
                continue
            G = np.column_stack(columns[c.id])
            out.append(score_test(c, G, r0, P.n))
        m = sum(1 for s in out if s.G is not None)
        ranked = sorted((s for s in out if s.G is not None), key=lambda s: s.p)
        running = 0.0
        for i, s in enumerate(ranked):        # Holm's step-down
            running = max(running, min(1.0, (m - i) * s.p))
            s.p_adjusted = running
        self._by_id = {s.candidate.id: s for s in out}
        return ranked + [s for s in out if s.G is None]

    def _score(self, fit: Fit) -> Score:
        return self._by_id[fit.candidate.id]

    def fit(self, groups: Sequence[Sequence[Score]], r0: np.ndarray) -> list[Fit]:
        """Bounded Levenberg-Marquardt on each group of candidates (one or two), the groups
        in lockstep so each iteration's finite-difference columns run as one batch."""
        P = self.problem
        states = []
        for group in groups:
            cands = [s.candidate for s in group]
            names = [(c, st) for c in cands for st in c.strengths]
            lo = np.array([st.range[0] for _, st in names])
            hi = np.array([st.range[1] for _, st in names])
            G = np.column_stack([s.G for s in group])
            states += [{"names": names, "lo": lo, "hi": hi, "x": x0, "lam": 1e-3,
                        "chi2": math.inf, "J": None, "res": None, "evals": 0, "done": False}
                       for x0 in _starts(G, r0, lo, hi)]
        for _ in range(ITERATIONS):
            live = [s for s in states if not s["done"]]
            if not live:
                break
            # the point and its finite-difference columns, for every live state at once
            settings = []
            for s in live:
                pts = [s["x"]] + [s["x"] + np.eye(len(s["x"]))[j] * self._h(s, j)
                                  for j in range(len(s["x"]))]
                settings += [self._setting(s["names"], pt) for pt in pts]
            runs = self.runs(self.fit_models, settings)
            pos = 0
            for s in live:
                k = len(s["x"])
                chunk = runs[pos:pos + k + 1]
                pos += k + 1
                s["evals"] += k + 1
                failed = any(isinstance(c, str) for c in chunk)
                res = None if failed else P.residual(chunk[0])
                chi2 = math.inf if failed else float(res @ res)
                if s["J"] is not None and chi2 > s["chi2"]:
                    # worse, or a run the knee could not solve (near the edge of what it
                    # holds): rejected; a shorter step from the last accepted point
                    s["lam"] *= 10.0
                    s["done"] = s["lam"] > 1e6
                    s["x"] = self._step(s)
                    continue
                if failed:                       # the start itself: nothing to go back to
                    s["done"] = True
                    continue
                J = np.column_stack([(P.vector(c) - P.vector(chunk[0])) / self._h(s, j)
                                     / P.s for j, c in enumerate(chunk[1:])])
                improvement = s["chi2"] - chi2
                s.update(chi2=chi2, J=J, res=res, prev=s["x"].copy())
                s["lam"] = max(1e-6, s["lam"] / 3.0)
                s["x"] = self._step(s)
                small = np.all(np.abs(s["x"] - s["prev"]) <= 1e-3 * (s["hi"] - s["lo"]))
                if small or improvement < 1e-3 * max(1.0, chi2):
                    s["done"] = True
        fits = []
        for gi, group in enumerate(groups):
            pair = [s for s in states[2 * gi:2 * gi + 2] if s["J"] is not None]
            if not pair:
                continue
            s = min(pair, key=lambda s: s["chi2"])
            x = s["prev"]
            values: dict[str, dict[str, float]] = {}
            for (c, st), v in zip(s["names"], x):
                values.setdefault(c.id, {})[st.name] = float(v)
            cand = group[0].candidate if len(group) == 1 else group[1].candidate
            fits.append(Fit(cand, values[cand.id] if len(group) == 1 else values,
                            s["chi2"], s["J"], s["res"], sum(p["evals"] for p in pair)))
        return fits

    @staticmethod
    def _step(s: dict) -> np.ndarray:
        """The next point: a Levenberg-Marquardt step from the last accepted one, within
        the strengths' ranges."""
        J, A = s["J"], s["J"].T @ s["J"]
        step = np.linalg.solve(A + s["lam"] * np.diag(np.diag(A) + 1e-12), J.T @ s["res"])
        return np.clip(s["prev"] + step, s["lo"], s["hi"])

    def _h(self, s: dict, j: int) -> float:
        width = s["hi"][j] - s["lo"][j]
        h = FD_STEP * width
        return -h if s["x"][j] + h > s["hi"][j] else h

    @staticmethod
    def _setting(names: Sequence[tuple[Candidate, Any]], x: np.ndarray
                 ) -> list[tuple[Candidate, dict]]:
        out: dict[str, tuple[Candidate, dict]] = {}
        for (c, st), v in zip(names, x):
            out.setdefault(c.id, (c, {}))[1][st.name] = float(v)
        return list(out.values())

    def second_cause(self, best: Fit, scores: Sequence[Score], r0: np.ndarray) -> Fit | None:
        """A second candidate, tested on what ``best`` leaves (its signature projected off
        the best's), fitted jointly with it; kept only if it passes the corrected level and
        lowers the AIC."""
        P = self.problem
        r1 = best.residual
        Gb = best.jacobian
        Q, _ = np.linalg.qr(Gb)
        tests = []
        for s in scores:
            if s.G is None or s.candidate.id == best.candidate.id:
                continue
            G = s.G - Q @ (Q.T @ s.G)
            if np.linalg.norm(G) < 1e-9:
                continue
            t = score_test(s.candidate, G, r1, P.n - best.k)
            tests.append((t.p, s))
        if not tests:
            return None
        m = len(tests)
        p, s = min(tests, key=lambda t: t[0])
        if min(1.0, m * p) >= ALPHA:
            return None
        pair = self.fit([[self._by_id[best.candidate.id], s]], r0)
        if not pair:
            return None
        joint = pair[0]
        lr = (best.chi2 - joint.chi2) / max(1.0, joint.chi2 / max(1, P.n - best.k - s.G.shape[1]))
        if joint.chi2 + 2.0 * (best.k + s.G.shape[1]) >= best.aic or \
                lr < stats.chi2.ppf(1.0 - ALPHA, s.G.shape[1]):
            return None
        # the joint fit's values and Jacobian: both candidates'
        best.values = joint.values[best.candidate.id]
        best.jacobian, best.column = joint.jacobian, 0
        return Fit(s.candidate, joint.values[s.candidate.id], joint.chi2, joint.jacobian,
                   joint.residual, joint.evaluations, column=best.k)

    def separate(self, best: Fit, others: Sequence[Fit]) -> dict[str, Any]:
        """Per ambiguous candidate: the holdout trial and channel where its fitted prediction
        and the best's differ most (in noise units), and the same over the menu of trials
        the study could add (``separating.proposals``), with the best of them."""
        menu = proposals([*self.fit_models, *self.holdout_models])
        out: dict[str, Any] = {}
        settings = [[(f.candidate, f.values)] for f in (best, *others)]
        for key, models in (("holdout", self.holdout_models), ("proposed", menu)):
            if not models:
                continue
            runs = self.runs(models, settings)
            if isinstance(runs[0], str):
                continue
            for o, run in zip(others, runs[1:]):
                if isinstance(run, str):
                    continue
                where = {m.name: difference([m], [a], [b])
                         for m, a, b in zip(models, runs[0], run)}
                top, model = max(zip(where.values(), models),
                                 key=lambda wm: wm[0]["rms_difference_in_noise"])
                entry = out.setdefault(o.candidate.id, {"holdout": None, "proposed": None})
                entry[key] = top
                if key == "proposed":     # what to add to the study to run it
                    entry[key] = {**top, "set": model.trial.overrides[-2:],
                                  "menu": {n: w["rms_difference_in_noise"]
                                           for n, w in where.items()}}
        return out


def diagnose(study: Study, output: Path, *, workers: int = 2, scheduler: str | None = None,
             budget: int | None = None, solver: str = "quasi_static",
             progress: Callable[[int, int], None] | None = None) -> Diagnosis:
    """Diagnose ``study`` (see the module docstring); write diagnosis.json, diagnosis.md,
    figures and extended/ into ``output``; the evaluation log ``output/evaluations.h5``
    makes an interrupted diagnosis resume."""
    first = load_scenario(study.trials[0].scenario, study.trials[0].overrides)
    knees = [n for n, s in first.instances.items() if s.unit == "knee"]
    if not knees:
        raise InputError(f"{study.trials[0].scenario}: no instance of unit 'knee'")
    extra = [f"{k}.solver=quasi_static" for k in knees] if solver == "quasi_static" else []
    models = [trial_model(t, extra) for t in study.trials]
    catalog = knee_candidates(registry.get("knee").declare(
        **first.instances[knees[0]].unit_structure))
    candidates = select(catalog, study.candidates)
    if budget is not None:
        needed = 1 + sum(len(c.strengths) for c in candidates)
        if needed > budget:
            raise InputError(f"--budget {budget}: the signatures alone take {needed} "
                             "evaluations per fit trial; raise it or list fewer candidates")
    fit = [m for m in models if m.trial.role == "fit"]
    holdout = [m for m in models if m.trial.role == "holdout"]
    if not fit:
        raise InputError(f"{study.path}: no trial with role 'fit'")
    output = Path(output)
    log = EvaluationCache(output / "evaluations.h5")
    pool = None
    try:
        pool = make_pool(evaluate, workers, scheduler)
        result = Diagnoser(study, candidates, fit, holdout, Evaluator(log, pool, progress)
                           ).run()
    finally:
        if pool is not None:
            pool.close()
        log.close()
    from .diagnosis_report import write
    write(result, study, models, output, extra, result.before,
          result.after if result.causes else {})
    return result
