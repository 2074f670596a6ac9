"""``kneecosim diagnose``: what the simulation gets wrong, the cause, the extended model and
its gain on held-out trials.

The method, in the order it runs (every model evaluation through the log and the pool):

1. **Baseline.** Each trial run as the study gives it (knee solved quasi-statically),
   compared with the data (``trial_model``): the residual r = (measured − model)/s, s the
   noise of each compared value with the model's resolution in quadrature. Consistent with
   noise when χ² = Σr² over the fit trials is not beyond the χ²(N) upper ``ALPHA``
   quantile. Every later evaluation of a trial may take ``LIMIT_FACTOR`` × its baseline's
   wall time (at least ``LIMIT_FLOOR`` s) or the limit given; one that takes longer is a
   failed run (``wall_limit``).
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
   ranges, by a bounded Gauss-Newton (Levenberg-Marquardt, ``fitting``) whose
   finite-difference columns run in parallel, from the linear estimate and from half of it
   (a strength with no signature at zero, which only modulates another, from midway into
   each side of its range); a run the knee cannot solve is a rejected step. Ranked by
   AIC = χ² + 2k. While the best fit still leaves more than noise (χ² beyond the χ²(N − k)
   upper ``ALPHA`` quantile), the next ``FITTED`` of the ranking are fitted too, ``WIDEN``
   rounds at most: the linear screen at strength zero ranks a cause that acts only past a
   threshold below its first-order mimics (measured, seed 2: a thigh-calf contact ninth,
   behind the PFL's and MPFL's variants, whose best fit left 15 × noise).
   If the best still leaves more than noise, the ``GLOBAL`` best by AIC are fitted again
   from the best point of a scrambled Sobol design over their ranges (``fitting.design``,
   8 points per strength): where the knee jumps between two equilibria of a hold as a
   strength moves, the finite differences see the jump and the fit stops short of the
   valley (measured, seed 2: a thigh-calf contact stopped at 8.2 × noise on a 140° posterior
   drawer; from the design, 0.62 × noise, 58 evaluations more).
   A second cause is added only when, on what the first leaves, its score test passes the
   same corrected level and the joint fit lowers the AIC. The causes' 95 % intervals come
   from the fit's Jacobian and are checked on the misfit at their ends (``interval_check``,
   two runs a strength): where χ² there is not about the 3.84 φ expected, the interval is
   the strength's profile (``cause_intervals``). Where the fit is left beyond noise or an
   interval is not borne out (``explicit_check`` ``auto``; or ``always``, ``never``), the
   fit trials run once more at the fitted strengths under the explicit knee, and where the
   gap between the two solvers moves a strength by more than a quarter of its interval the
   fit is corrected for it (``solver_gap``), if the explicit knee bears the correction out;
   a fit still left beyond noise runs the explicit knee over a design of its strengths, the
   gap being free to open away from the fit, and is corrected from the design's best point.
4. **Ambiguity.** A candidate whose fit explains the data as well as the best (Δχ², over the
   residual variance factor, below the χ²(1) 95 % quantile) makes the verdict ``ambiguous``:
   no guess between them; the report names the held-out trial whose predictions of the two
   differ most, and the trial of a menu the study's rig could run, or the channel its trials
   could measure, that would separate them (``separating``). Each candidate's collinearity
   index with the first cause (Brun et al. 2001, of their signatures at zero) is in the
   ranking: a high index with a clearly worse fit means the data separate them only through
   the model's nonlinearity.
5. **Gain** on the holdout trials only: 1 − RMS_after/RMS_before of their normalized residual,
   with a bootstrap 95 % interval over their compared values. A held-out trial that the
   quasi-static knee, with the cause, still predicts beyond noise is run again under the
   explicit knee, the model of record, before and after alike, and judged by it
   (``holdout_check``; ``explicit_check`` ``never`` leaves it be). A cause found that no holdout
   trial shows (none held out, or their baseline within noise, so a gain could not confirm
   it): the trial or channels of the menu where the extended model moves the prediction
   most are named (``separating.gain_trial``): measured, seed 1, a posterior capsule 40 %
   lost shows Δχ² 27 at 5, 15 and 45 deg and 321 at the fit's 0, 30 and 60 deg under half
   the loads; seed 3's MPFL strain shows in no TF channel of any laxity trial, and in the
   patella's pose of the fit trial itself.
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

from units.errors import InputError

from .candidates import Candidate, select, study_catalog
from .cause_intervals import Settled, settle
from .diagnosis_statistics import (
    ALPHA,
    Score,
    beyond_noise,
    channel_report,
    collinearity,
    score_test,
)
from .evaluator import Evaluator
from . import holdout_check
from .fitting import Fit, Problem, design, fit
from .pool import make_pool
from .profile_likelihood import Profile
from .separating import difference, gain_trial, menu, telling
from .solver_gap import Gap, correct, explicit_twin, needed
from .solver_resolution import resolution, tighter
from .study import Study
from .switched import setting_jobs
from .trial_model import EvaluationCache, TrialModel, evaluate, trial_model

STEP = 0.1
FITTED = 4
#: rounds of FITTED more candidates while the best fit is beyond noise
WIDEN = 1
#: the best fits (by AIC) started again from a space-filling design while the best of
#: them leaves more than noise (``fitting.design``)
GLOBAL = 2
#: of the fitted candidates, at most this many on one structure (``_diverse``)
PER_STRUCTURE = 2
EXPLAINED = 0.5
#: an evaluation may take this many times its trial's baseline, and at least LIMIT_FLOOR s:
#: measured evaluations of one trial vary by 2x over the candidates (6-10 s at laxity), the
#: one that would not finish took 24 min
LIMIT_FACTOR = 20.0
LIMIT_FLOOR = 60.0
#: when the fit is checked under the explicit knee (``solver_gap``)
EXPLICIT_CHECKS = ("auto", "always", "never")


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
    #: evaluations that failed, and those of them stopped at their wall-clock limit
    failed: int = 0
    timed_out: int = 0
    #: per trial, the wall-clock seconds an evaluation after its baseline could take
    time_limits: dict[str, float | None] = field(default_factory=dict)
    #: a cause found that no holdout trial shows: the trial that would (``gain_trial``)
    holdout_proposal: dict[str, Any] | None = None
    #: ``Evaluator.batches``
    batches: list[tuple[float, list[float]]] = field(default_factory=list)
    #: per fit trial, the quasi-static solver's resolution (``solver_resolution``)
    solver_resolution: dict[str, Any] = field(default_factory=dict)
    #: per cause, per strength: its interval checked on the misfit (``interval_check``)
    interval_check: dict[str, dict[str, Any]] = field(default_factory=dict)
    #: per cause, per strength the check did not bear out: its profile
    #: (``profile_likelihood``), whose interval replaces the Jacobian's
    profiles: dict[str, dict[str, Profile]] = field(default_factory=dict)
    #: (χ² of the fit, χ² of the better point its profiles found) where they found one
    profile_moved: tuple[float, float] | None = None
    #: per cause, per strength: its range scanned for a second valley (``range_scan``)
    range_scan: dict[str, dict[str, Any]] = field(default_factory=dict)
    #: (χ² of the fit, χ² of the fit again from a better point the scan found)
    scan_moved: tuple[float, float] | None = None
    #: the fit checked, and perhaps corrected, under the explicit knee (``solver_gap``)
    solver_gap: Gap | None = None
    #: per held-out trial judged under the explicit knee, the overrides that solve it so
    #: in place of the diagnosis's (``holdout_check``)
    trial_overrides: dict[str, list[str]] = field(default_factory=dict)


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


def _steps(candidate: Candidate) -> dict[str, float]:
    steps = {}
    for s in candidate.strengths:
        lo, hi = s.range
        steps[s.name] = STEP * (hi if hi > 0.0 else lo)
    return steps


class Diagnoser:
    def __init__(self, study: Study, candidates: Sequence[Candidate], fit: Sequence[TrialModel],
                 holdout: Sequence[TrialModel], evaluator: Evaluator,
                 time_limit: float | None = None, explicit_check: str = "auto") -> None:
        self.study, self.candidates = study, list(candidates)
        self.fit_models, self.holdout_models = list(fit), list(holdout)
        self.ev = evaluator
        self.problem = Problem(self.fit_models)
        self.time_limit = time_limit
        self.explicit_check = explicit_check

    # -- evaluations ------------------------------------------------------------------------
    def runs(self, models: Sequence[TrialModel], settings: Sequence[tuple[Candidate, dict]]
             ) -> list[list[dict[str, np.ndarray]] | str]:
        """For each setting (a list of (candidate, values) switched on together), one run per
        trial; a setting whose run failed gives the error text."""
        jobs = [job for setting in settings for job in setting_jobs(models, setting)]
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
        base, hb = self.baselines()
        resolution = self.resolution(base)
        r0 = P.residual(base)
        chi0 = float(r0 @ r0)
        consistent = self._within_noise(chi0, 0)
        scores = self.scores(r0, base)
        significant = [s for s in scores if s.p_adjusted < ALPHA]
        fits: list[Fit] = []
        causes: list[Fit] = []
        phi = 1.0
        ambiguous: list[str] = []
        separating: dict[str, Any] = {}
        settled = Settled([], {}, {})
        gap = None
        if significant:
            fits = self.fit_ranked(significant, r0)
        if not fits:
            verdict = "explained_by_noise" if consistent and not significant else "unexplained"
        else:
            best = fits[0]
            causes = [best]
            second = self.second_cause(best, scores, r0)
            if second is not None:
                causes = [best, second]
            settled = settle(causes, P, self._fit_runs, self._by_id)
            causes = settled.causes
            if len(causes) == 1:
                fits[0] = best = causes[0]
            final = causes[-1]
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
            if verdict == "cause_found":
                gap = self.explicit(causes, settled, phi)
                if gap is not None and gap.corrected and gap.settled is not None:
                    causes, settled = gap.causes, gap.settled
                    phi = max(1.0, causes[-1].chi2 / max(1, P.n - sum(c.k for c in causes)))
        holdout = None
        after = self._final_runs(self.fit_models, causes) if causes else base
        if isinstance(after, str):
            raise InputError(f"the extended model's run failed: {after}")
        fit_report = channel_report(self.fit_models, base, after)
        before_runs = {m.name: r for m, r in zip(self.fit_models, base)}
        after_runs = {m.name: r for m, r in zip(self.fit_models, after)}
        judged = None
        if self.holdout_models:
            ha = self._final_runs(self.holdout_models, causes) if causes else hb
            holdout = holdout_check.report(self.holdout_models, hb, ha)
            if causes and not isinstance(ha, str) and self.explicit_check != "never":
                judged = self.judge_holdout(causes, hb, ha)
                if judged.overrides:
                    quasi_static = {k: holdout[k] for k in
                                    ("rms_normalized_before", "rms_normalized_after", "gain")}
                    hb, ha = judged.before, judged.after
                    holdout = {**holdout_check.report(self.holdout_models, hb, ha),
                               "quasi_static": quasi_static}
                holdout["trials"] = judged.trials
            before_runs.update({m.name: r for m, r in zip(self.holdout_models, hb)})
            if not isinstance(ha, str):
                after_runs.update({m.name: r for m, r in zip(self.holdout_models, ha)})
        if ambiguous:
            separating = self.separate(causes[0], [f for f in fits
                                                   if f.candidate.id in ambiguous])
        proposal = None
        if verdict == "cause_found" and not (holdout and holdout["informative"]):
            proposal = self.propose_holdout(causes)
        return Diagnosis(
            verdict=verdict, causes=causes, ambiguous_with=ambiguous, scores=scores, fits=fits,
            baseline_chi2=chi0, n=P.n, fit_residuals=fit_report, holdout=holdout,
            separating=separating, evaluations=self.ev.done, computed=self.ev.computed,
            wall_time_s=time.perf_counter() - start, phi=phi, before=before_runs,
            after=after_runs, failed=self.ev.failed, timed_out=self.ev.timed_out,
            time_limits={m.name: m.time_limit for m in [*self.fit_models,
                                                         *self.holdout_models]},
            holdout_proposal=proposal, batches=self.ev.batches,
            solver_resolution=resolution, interval_check=settled.checked,
            profiles=settled.profiled, profile_moved=settled.moved, solver_gap=gap,
            range_scan=settled.scanned, scan_moved=settled.scan_moved,
            trial_overrides=judged.overrides if judged is not None else {})

    def judge_holdout(self, causes: Sequence[Fit], before: list, after: list
                      ) -> holdout_check.Judged:
        """The held-out trials the quasi-static knee leaves beyond noise with the cause (or,
        ``explicit_check`` ``always``, every one) judged under the explicit knee
        (``holdout_check``)."""
        sets = [s for _, s in setting_jobs(self.holdout_models,
                                    [(c.candidate, c.values) for c in causes])]

        def batch(jobs: list) -> list:
            self.ev.expect(len(jobs))
            return self.ev.batch(jobs)
        return holdout_check.judge(self.holdout_models, before, after, sets, batch,
                                   every=self.explicit_check == "always")

    def explicit(self, causes: list[Fit], settled: Settled, phi: float) -> Gap | None:
        """The fit checked under the explicit knee and corrected for the gap
        (``solver_gap``): always, never, or (``auto``) where the quasi-static fit shows a
        sign of the model's own error; None where not checked or no knee is solved
        quasi-statically."""
        models = [explicit_twin(m) for m in self.fit_models]
        if self.explicit_check == "never" or any(m is None for m in models):
            return None
        within = self._within_noise(causes[-1].chi2, sum(c.k for c in causes))
        if self.explicit_check == "auto" and not needed(causes, settled, within):
            return None
        k = sum(c.k for c in causes)
        return correct(causes, phi, self.problem, self._fit_runs,
                       lambda settings: self.runs(models, settings), self._by_id,
                       left=lambda chi2: not self._within_noise(chi2, k))

    def resolution(self, base: Sequence[dict[str, np.ndarray]]) -> dict[str, Any]:
        """The quasi-static solver's resolution on each fit trial against its noise
        (``solver_resolution``): its baseline again at a tighter equilibrium tolerance."""
        sets = [tighter(m) for m in self.fit_models]
        jobs = [(m, s) for m, s in zip(self.fit_models, sets) if s is not None]
        if not jobs:
            return {}
        self.ev.expect(len(jobs))
        ran = iter(self.ev.batch(jobs))
        checks = [next(ran) if s is not None else None for s in sets]
        return resolution(self.fit_models, base, checks)

    def baselines(self) -> tuple[list[dict[str, np.ndarray]], list[dict[str, np.ndarray]]]:
        """The fit and the holdout trials as the study gives them, in one batch; each
        trial's wall-clock limit for the evaluations after it set from its run."""
        models = [*self.fit_models, *self.holdout_models]
        self.ev.expect(len(models))
        runs = self.ev.batch([(m, []) for m in models])
        for m, run in zip(models, runs):
            if isinstance(run, str):
                role = "holdout " if m.trial.role == "holdout" else ""
                raise InputError(f"trial {m.name}: the {role}baseline run failed: {run}")
            wall = self.ev.walls.get(m.key([]), math.nan)
            if self.time_limit is not None:
                m.time_limit = self.time_limit
                m.time_limit_why = "the evaluation limit given"
            elif math.isfinite(wall):
                m.time_limit = max(LIMIT_FLOOR, LIMIT_FACTOR * wall)
                m.time_limit_why = (f"{LIMIT_FACTOR:g} x the {wall:.1f} s of trial {m.name}'s "
                                    f"baseline, at least {LIMIT_FLOOR:g} s")
        n = len(self.fit_models)
        return runs[:n], runs[n:]

    def fit_ranked(self, significant: Sequence[Score], r0: np.ndarray) -> list[Fit]:
        """The fits of the first ``FITTED`` of the ranking (``_diverse``), and of the next
        ``FITTED`` while the best is beyond noise (``WIDEN`` rounds), best AIC first."""
        order = _diverse(significant, len(significant))
        fits = fit([[s] for s in order[:FITTED]], r0, self.problem, self._fit_runs)
        for k in range(1, WIDEN + 1):
            best = min(fits, key=lambda f: f.aic, default=None)
            if (best is None or len(order) <= k * FITTED
                    or self._within_noise(best.chi2, best.k)):
                break
            fits += fit([[s] for s in order[k * FITTED:(k + 1) * FITTED]], r0,
                        self.problem, self._fit_runs)
        fits = sorted(fits, key=lambda f: f.aic)
        if fits and not self._within_noise(fits[0].chi2, fits[0].k):
            fits = self.fit_global(fits, r0)
        return fits

    def fit_global(self, fits: Sequence[Fit], r0: np.ndarray) -> list[Fit]:
        """The ``GLOBAL`` best fits again, each from the best point of a space-filling design
        over its strengths (``fitting.design``); a refit replaces its fit where its χ² is
        lower. Best AIC first."""
        top = list(fits[:GLOBAL])
        groups = [[self._by_id[f.candidate.id]] for f in top]
        starts, spent = design(groups, self.problem, self._fit_runs)
        again = {f.candidate.id: f for f in fit(groups, r0, self.problem, self._fit_runs,
                                                 starts=starts)}
        out = list(fits)
        for i, (old, cost) in enumerate(zip(top, spent)):
            new = again.get(old.candidate.id)
            if new is not None and new.chi2 < old.chi2:
                new.evaluations += old.evaluations + cost
                out[i] = new
            else:
                old.evaluations += cost + (new.evaluations if new is not None else 0)
        return sorted(out, key=lambda f: f.aic)

    def _within_noise(self, chi2: float, k: int) -> bool:
        """χ² of the fit trials with k strengths fitted is not beyond the χ²(N − k) upper
        ``ALPHA`` quantile."""
        return not beyond_noise(chi2, self.problem.n - k)

    def _fit_runs(self, settings: list) -> list:
        return self.runs(self.fit_models, settings)

    def _final_runs(self, models: Sequence[TrialModel], causes: Sequence[Fit]
                    ) -> list[dict[str, np.ndarray]] | str:
        return self.runs(models, [[(c.candidate, c.values) for c in causes]])[0]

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
        pair = fit([[self._by_id[best.candidate.id], s]], r0, P, self._fit_runs)
        if not pair:
            return None
        joint = pair[0]
        lr = (best.chi2 - joint.chi2) / max(1.0, joint.chi2 / max(1, P.n - best.k - s.G.shape[1]))
        if joint.chi2 + 2.0 * (best.k + s.G.shape[1]) >= best.aic or \
                lr < stats.chi2.ppf(1.0 - ALPHA, s.G.shape[1]):
            return None
        # the joint fit's values and Jacobian: both candidates'
        best.take_joint(joint)
        return joint

    def propose_holdout(self, causes: Sequence[Fit]) -> dict[str, Any] | None:
        """The trial of the menu (``separating.menu``) that would show the gain of a
        cause that the study's holdout trials cannot (none, or their baseline within
        noise), run under the baseline and the extended model; trials either cannot run
        are left out."""
        trials = menu([*self.fit_models, *self.holdout_models])
        jobs = [*((m, []) for m in trials),
                *setting_jobs(trials, [(c.candidate, c.values) for c in causes])]
        self.ev.expect(len(jobs))
        flat = self.ev.batch(jobs)
        ran = [(m, b, a) for m, b, a in zip(trials, flat[:len(trials)], flat[len(trials):])
               if not isinstance(b, str) and not isinstance(a, str)]
        return gain_trial(*map(list, zip(*ran))) if ran else None

    def separate(self, best: Fit, others: Sequence[Fit]) -> dict[str, Any]:
        """Per ambiguous candidate: the holdout trial and channel where its fitted prediction
        and the best's differ most (in noise units), and the same over the menu of trials
        the study could add (``separating.menu``), with the best of them."""
        trials = menu([*self.fit_models, *self.holdout_models])
        out: dict[str, Any] = {}
        settings = [[(f.candidate, f.values)] for f in (best, *others)]
        for key, models in (("holdout", self.holdout_models), ("proposed", trials)):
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
                    entry[key] = {**top, "set": model.adds,
                                  "measure": telling(top) if model.measure else [],
                                  "source": model.source,
                                  "menu": {n: w["rms_difference_in_noise"]
                                           for n, w in where.items()}}
        return out


def diagnose(study: Study, output: Path, *, workers: int = 2, scheduler: str | None = None,
             budget: int | None = None, solver: str = "quasi_static",
             time_limit: float | None = None, explicit_check: str = "auto",
             progress: Callable[[int, int], None] | None = None) -> Diagnosis:
    """Diagnose ``study`` (see the module docstring); write diagnosis.json, diagnosis.md,
    figures and extended/ into ``output``; the evaluation log ``output/evaluations.h5``
    makes an interrupted diagnosis resume. ``time_limit``: wall-clock seconds any
    evaluation after the baselines may take (default: ``LIMIT_FACTOR`` x its trial's
    baseline, at least ``LIMIT_FLOOR``)."""
    if explicit_check not in EXPLICIT_CHECKS:
        raise InputError(f"--explicit-check {explicit_check!r}: one of "
                         f"{', '.join(EXPLICIT_CHECKS)}")
    if time_limit is not None and not time_limit > 0.0:
        raise InputError(f"the evaluation limit must be a positive number of seconds, not "
                         f"{time_limit!r}")
    knees, catalog = study_catalog(study)
    extra = [f"{k}.solver=quasi_static" for k in knees] if solver == "quasi_static" else []
    models = [trial_model(t, extra) for t in study.trials]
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
        result = Diagnoser(study, candidates, fit, holdout, Evaluator(log, pool, progress),
                           time_limit, explicit_check).run()
    finally:
        if pool is not None:
            pool.close()
        log.close()
    from .diagnosis_report import write
    write(result, study, models, output, extra, result.before,
          result.after if result.causes else {})
    return result
