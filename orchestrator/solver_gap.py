"""What the quasi-static knee the diagnosis fits with leaves out of the explicit knee, and
the fit corrected for it.

The diagnosis solves the knee quasi-statically (about 9x faster on laxity); the data come
from a knee that moves (a specimen, or in the tests the explicit solver). At rest the two
solvers agree to 0.02 mm / 0.02 deg on the laxity points, but where a hold has two
equilibria the explicit knee can settle in the other one (measured: a strong lateral
meniscus's 30 deg valgus hold, 18 x noise at the true strength), or a contact's onset is
crossed on the way in; then the fit takes up the solvers' difference with a biased strength,
and no interval from the quasi-static misfit holds the truth (a thigh-calf contact's onset
0.36 deg past its interval, its profile's no better).

The check: the fit trials run once more at the fitted strengths under the explicit knee;
the gap d = explicit − quasi-static at every compared value, and the step it calls for,
−(JᵀJ)⁻¹Jᵀ(d − d')/s (d' the gap corrected for so far), in half-widths of the strengths'
intervals. Past ``SHIFT`` the fit is corrected: fitted again, from where it is, to the data
less the gap (the quasi-static model plus a constant correction: output space mapping,
Bandler et al. 2004, whose fixed point is the explicit model's fit where the two solvers'
slopes agree), its intervals settled again, and the explicit knee run at the new strengths
for the next gap; ``ROUNDS`` at most. The explicit knee's own χ² at each round's strengths
decides: the values kept are those of the round where it is least, so a correction the
explicit knee does not bear out is not taken, nor one where the data prefer the quasi-static
fit by more than a 95 % interval's level (the gap is then not the data's); their intervals are
settled on that round's corrected misfit (``cause_intervals``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Callable, Sequence

import numpy as np
from scipy import stats

from .cause_intervals import Settled, settle
from .fitting import Fit, Problem, fit, setting, strengths

#: a gap that moves no strength by more than this × its 95 % half-width leaves the fit be
SHIFT = 0.25
#: corrections, at most: each costs an explicit run of every fit trial
ROUNDS = 3
#: χ²(1)'s 95 % quantile: by how much, × the variance factor, the data must prefer the
#: quasi-static fit to the corrected one for the correction to be declined
LEVEL = float(stats.chi2.ppf(0.95, 1))

Run = Callable[[list], list]


@dataclass
class Round:
    #: the strengths checked, in the causes' column order
    values: list[float]
    #: χ² of the fit trials under the quasi-static and the explicit knee at them
    chi2_quasi_static: float
    chi2_explicit: float | None
    #: per trial:channel, RMS of the gap over its compared values, × noise
    gap: dict[str, float] = field(default_factory=dict)
    #: the step the gap calls for, × each strength's 95 % half-width
    shift: list[float] = field(default_factory=list)
    error: str | None = None


@dataclass
class Gap:
    rounds: list[Round]
    #: the causes after the check (corrected, or as they were)
    causes: list[Fit]
    #: the round whose strengths were kept (0: the quasi-static fit's)
    kept: int = 0
    settled: Settled | None = None
    #: the names of the strengths, "<cause id>:<strength>"
    names: list[str] = field(default_factory=list)
    #: why the rounds ended: ``within`` (the gap left moves no strength past ``SHIFT``),
    #: ``quasi_static_better`` (at the corrected strengths the explicit knee fits the data
    #: worse than the quasi-static fit did, by more than ``LEVEL`` × φ: the gap is not the
    #: data's), ``not_borne_out``
    #: (the explicit knee's χ² rose at the last round's strengths), ``rounds`` (``ROUNDS``
    #: spent), ``error`` (a run failed), ``no_jacobian`` or ``refit_failed``
    ended: str = ""

    @property
    def corrected(self) -> bool:
        return self.kept > 0


def correct(causes: list[Fit], phi: float, problem: Problem, run: Run, explicit: Run,
            by_id: dict[str, Any]) -> Gap:
    """The causes checked under the explicit knee and, where the gap moves a strength by
    more than ``SHIFT`` of its interval, fitted again to the data less the gap. ``run``
    evaluates settings on the fit trials under the quasi-static knee, ``explicit`` under the
    explicit one; ``by_id`` the candidates' scores (a refit's signatures)."""
    names, lo, hi = strengths(causes)
    labels = [f"{c.id}:{st.name}" for c, st in names]
    dof = problem.n - len(names)
    out = Gap([], causes, names=labels)
    current, current_phi, fitted_to = causes, phi, problem
    applied = np.zeros(problem.n)
    kept_problem = problem
    for rnd in range(ROUNDS + 1):
        x = _values(current)
        [qs], [ex] = run([setting(names, x)]), explicit([setting(names, x)])
        row = Round([float(v) for v in x], problem.chi2(qs), None)
        out.rounds.append(row)
        if isinstance(ex, str) or isinstance(qs, str):
            row.error = ex if isinstance(ex, str) else qs
            out.ended = "error"
            break
        row.chi2_explicit = problem.chi2(ex)
        d = problem.vector(ex) - problem.vector(qs)
        row.gap = _gap(problem, d)
        scores = [_score(i, r, LEVEL * phi) for i, r in enumerate(out.rounds)]
        best = int(np.argmin(scores))
        if best != rnd:                 # the last step is not borne out
            quasi_static = out.rounds[0].chi2_quasi_static + LEVEL * phi
            out.ended = ("quasi_static_better" if best == 0 and scores[0] == quasi_static
                         else "not_borne_out")
            break
        out.kept, out.causes, kept_problem = rnd, current, fitted_to
        cov = current[0].covariance(current_phi, whole=True)
        J = current[-1].jacobian
        if cov is None or J is None or J.shape[1] != x.size:
            out.ended = "no_jacobian"
            break
        # the step of the gap not yet corrected for, alone: the fit's own (it stops within
        # a tolerance of its least) is not the explicit knee's to claim
        step = np.linalg.lstsq(J, -(d - applied) / problem.s, rcond=None)[0]
        shifted, applied = problem.shifted(d), d
        half = 1.96 * np.sqrt(np.maximum(np.diag(cov), 0.0))
        row.shift = [float(s / h) if h > 0 else math.inf for s, h in zip(step, half)]
        if np.all(np.abs(row.shift) <= SHIFT):
            out.ended = "within"
            break
        if rnd == ROUNDS:
            out.ended = "rounds"
            break
        again = _refit(current, x, shifted, run, by_id)
        if again is None:
            out.ended = "refit_failed"
            break
        current, fitted_to = again, shifted
        current_phi = max(1.0, current[-1].chi2 / max(1, dof))
    if out.kept > 0:
        # the kept round's intervals checked and, where not borne out, profiled on its
        # corrected misfit (only there: a profile costs some tens of runs a strength)
        out.settled = settle(out.causes, np.zeros(problem.n), kept_problem, run, by_id)
        out.causes = out.settled.causes
    return out


def _refit(causes: Sequence[Fit], x: np.ndarray, problem: Problem, run: Run,
           by_id: dict[str, Any]) -> list[Fit] | None:
    """The causes (jointly, if two) fitted again from ``x`` to ``problem``'s data."""
    group = [by_id[c.candidate.id] for c in causes]
    again = fit([group], np.zeros(problem.n), problem, run, starts=[[x]])
    if not again:
        return None
    new = again[0]
    new.evaluations += causes[-1].evaluations
    if len(causes) == 1:
        return [new]
    first = Fit(causes[0].candidate, dict(causes[0].values), new.chi2,
                evaluations=causes[0].evaluations, values_by_id=dict(new.values_by_id))
    first.take_joint(new)
    return [first, new]


def _gap(problem: Problem, d: np.ndarray) -> dict[str, float]:
    """Per trial:channel, the RMS of the gap over its compared values, × their noise."""
    out, pos = {}, 0
    for m in problem.models:
        for c in m.channels:
            n = m.compare.y[c.name].size
            part = d[pos:pos + n] / problem.s[pos:pos + n]
            out[f"{m.name}:{c.name}"] = float(np.sqrt(np.mean(part ** 2))) if n else 0.0
            pos += n
    return out


def _values(causes: Sequence[Fit]) -> np.ndarray:
    return np.array([f.values.get(st.name, 0.0) for f in causes
                     for st in f.candidate.strengths])


def _score(i: int, r: Round, handicap: float) -> float:
    """What a round's strengths claim: the explicit knee's χ² there; the first round's, the
    quasi-static fit's own χ² plus ``handicap`` where that is lower. The explicit knee is
    the model of record (the quasi-static one its fast approximation), so a tie within
    noise goes to it (measured, seed 0's thigh-calf contact: corrected, χ² 20.0 under the
    explicit knee against the quasi-static fit's 18.9, both within noise on 60 values, and
    the strengths moved towards the truth); a correction is declined where the data prefer
    the quasi-static fit by more than the level of a 95 % interval (at the explicit knee's
    default damping of 20 /s, not at rest by the end of a hold: 121 against 20.6)."""
    e = math.inf if r.chi2_explicit is None else r.chi2_explicit
    return min(e, r.chi2_quasi_static + handicap) if i == 0 else e


def needed(causes: Sequence[Fit], settled: Settled, within_noise: bool) -> bool:
    """Whether the quasi-static fit shows a sign of the model's own error: left beyond
    noise, or an interval the misfit does not bear out (it is not quadratic about the fit:
    the knee's response jumps or bends where the strengths are)."""
    if not causes:
        return False
    flagged = any(not row.get("holds", True) for per in settled.checked.values()
                  for row in per.values())
    return flagged or not within_noise


def as_json(gap: Gap | None) -> dict[str, Any] | None:
    if gap is None:
        return None
    return {"strengths": gap.names, "corrected": gap.corrected, "kept_round": gap.kept,
            "ended": gap.ended,
            "rounds": [{"values": r.values, "chi2_quasi_static": r.chi2_quasi_static,
                        "chi2_explicit": r.chi2_explicit, "gap_rms_in_noise": r.gap,
                        "shift_in_half_widths": r.shift, "error": r.error}
                       for r in gap.rounds]}
