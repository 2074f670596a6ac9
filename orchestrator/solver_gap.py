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

The gap can open away from the fit: where the quasi-static knee lands in one equilibrium of
a hold and the explicit knee, past some strength, in another, the two agree at the fit and
the check there sees nothing. So where what the rounds kept still leaves more than noise,
the explicit knee runs over a space-filling design of the strengths (``fitting.design``'s
points), and the rounds start again from its best point if that fits better than they did.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any, Callable, Sequence

import numpy as np
from scipy import stats

from .cause_intervals import Settled, refit_from, settle
from .fitting import Fit, Problem, design_points, setting, strengths
from .scenario import load_scenario
from .trial_model import TrialModel

#: a gap that moves no strength by more than this × its 95 % half-width leaves the fit be
SHIFT = 0.25
#: corrections, at most: each costs an explicit run of every fit trial
ROUNDS = 3
#: χ²(1)'s 95 % quantile: by how much, × the variance factor, the data must prefer the
#: quasi-static fit to the corrected one for the correction to be declined
LEVEL = float(stats.chi2.ppf(0.95, 1))

#: an explicit run may take this many times a quasi-static one's limit:
#: measured, a laxity trial 9.2x as long under the explicit knee
EXPLICIT_LIMIT_FACTOR = 10.0
#: the explicit knee's settings for values at rest, where a trial sets none of its own: at
#: the default 20 /s the mass-proportional damping is so heavy that the tibia's soft
#: internal-external rotation is still creeping at the end of a laxity hold (the laxity
#: scenario's note; measured here, a torn ACL's fit trial: 13 x noise RMS between the
#: solvers at 20 /s)
EXPLICIT_AT_REST = {"numerical_damping": "5"}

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
    #: ``fit`` (the quasi-static fit's strengths), ``correction`` (a refit to the data less
    #: a gap) or ``design`` (the best point of the explicit knee's design: a start)
    start: str = "fit"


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
    #: data's), ``not_borne_out`` (the explicit knee's χ² rose at the last round's
    #: strengths), ``rounds`` (``ROUNDS`` spent), ``error`` (a run failed),
    #: ``no_jacobian`` or ``refit_failed``
    ended: str = ""
    #: the explicit knee's design stage, where it ran: its points and their χ²
    design: dict[str, Any] | None = None

    @property
    def corrected(self) -> bool:
        return self.kept > 0


def correct(causes: list[Fit], phi: float, problem: Problem, run: Run, explicit: Run,
            by_id: dict[str, Any], left: Callable[[float], bool] | None = None) -> Gap:
    """The causes checked under the explicit knee and, where the gap moves a strength by
    more than ``SHIFT`` of its interval, fitted again to the data less the gap. ``run``
    evaluates settings on the fit trials under the quasi-static knee, ``explicit`` under the
    explicit one; ``by_id`` the candidates' scores (a refit's signatures); ``left(χ²)``:
    whether a misfit is beyond noise, which starts the explicit knee's design stage."""
    c = _Correction(causes, phi, problem, run, explicit, by_id)
    c.rounds_from(causes, problem, np.zeros(problem.n), phi)
    if left is not None and c.out.ended != "error" and left(c.best()):
        c.from_design()
    if c.out.kept > 0:
        # the kept round's intervals checked and, where not borne out, profiled on its
        # corrected misfit (only there: a profile costs some tens of runs a strength)
        c.out.settled = settle(c.out.causes, c.kept_problem, run, by_id)
        c.out.causes = c.out.settled.causes
    return c.out


class _Correction:
    """The rounds of one check: each round's strengths under both knees, the gap, and the
    refit to the data less it."""

    def __init__(self, causes: list[Fit], phi: float, problem: Problem, run: Run,
                 explicit: Run, by_id: dict[str, Any]) -> None:
        self.causes, self.phi, self.problem = causes, phi, problem
        self.run, self.explicit, self.by_id = run, explicit, by_id
        self.names, self.lo, self.hi = strengths(causes)
        self.dof = problem.n - len(self.names)
        self.out = Gap([], causes, names=[f"{c.id}:{st.name}" for c, st in self.names])
        self.kept_problem = problem

    def scores(self) -> list[float]:
        return [_score(r, LEVEL * self.phi) for r in self.out.rounds]

    def best(self) -> float:
        """The least misfit a kept round claims (``_score``)."""
        return min(self.scores())

    def point(self, x: np.ndarray, start: str) -> tuple[Round, np.ndarray | None]:
        """A round at ``x``: both knees' χ² and the gap (None where a run failed)."""
        P = self.problem
        [qs], [ex] = self.run([setting(self.names, x)]), self.explicit([setting(self.names, x)])
        row = Round([float(v) for v in x], P.chi2(qs), None, start=start)
        self.out.rounds.append(row)
        if isinstance(ex, str) or isinstance(qs, str):
            row.error = ex if isinstance(ex, str) else qs
            return row, None
        row.chi2_explicit = P.chi2(ex)
        d = P.vector(ex) - P.vector(qs)
        row.gap = _gap(P, d)
        return row, d

    def rounds_from(self, current: list[Fit], fitted_to: Problem, applied: np.ndarray,
                    phi: float) -> None:
        """Rounds from ``current`` (fitted to ``fitted_to``, whose data are less the gap
        ``applied``): each checked, kept while the explicit knee bears it out, and fitted
        again to the data less its gap; ``ROUNDS`` corrections at most."""
        P, out = self.problem, self.out
        for k in range(ROUNDS + 1):
            x = _values(current)
            row, d = self.point(x, "fit" if not out.rounds else "correction")
            if d is None:
                out.ended = "error"
                return
            scores = self.scores()
            best = int(np.argmin(scores))
            if best != len(out.rounds) - 1:          # the last step is not borne out
                quasi_static = out.rounds[0].chi2_quasi_static + LEVEL * self.phi
                out.ended = ("quasi_static_better" if best == 0 and scores[0] == quasi_static
                             else "not_borne_out")
                return
            out.kept, out.causes, self.kept_problem = len(out.rounds) - 1, current, fitted_to
            cov = current[0].covariance(phi, whole=True)
            J = current[-1].jacobian
            if cov is None or J is None or J.shape[1] != x.size:
                out.ended = "no_jacobian"
                return
            # the step of the gap not yet corrected for, alone: the fit's own (it stops
            # within a tolerance of its least) is not the explicit knee's to claim
            step = np.linalg.lstsq(J, -(d - applied) / P.s, rcond=None)[0]
            shifted, applied = P.shifted(d), d
            half = 1.96 * np.sqrt(np.maximum(np.diag(cov), 0.0))
            row.shift = [float(s / h) if h > 0 else math.inf for s, h in zip(step, half)]
            if np.all(np.abs(row.shift) <= SHIFT):
                out.ended = "within"
                return
            if k == ROUNDS:
                out.ended = "rounds"
                return
            again = refit_from(self.causes, x, shifted, self.run, self.by_id)
            if again is None:
                out.ended = "refit_failed"
                return
            current, fitted_to = again, shifted
            phi = max(1.0, current[-1].chi2 / max(1, self.dof))

    def from_design(self) -> None:
        """The explicit knee over a space-filling design of the strengths (as
        ``fitting.design``), where what the rounds kept is still beyond noise: the gap can
        depend on the strengths (measured, seed 1's lateral meniscus: the solvers agree to
        0.96 x noise at the quasi-static fit's 0.652, the explicit knee at the true 0.895 fits
        to χ² 262 on 84 values where the quasi-static one can do no better than 17 846),
        so the check at the fit sees nothing; the rounds start again from the design's best
        point, if it beats what they kept."""
        P, out = self.problem, self.out
        X = design_points(self.lo, self.hi)
        chi2 = [P.chi2(r) for r in self.explicit([setting(self.names, x) for x in X])]
        out.design = {"points": [[float(v) for v in x] for x in X],
                      "chi2_explicit": [c if math.isfinite(c) else None for c in chi2]}
        j = int(np.argmin(chi2))
        if not chi2[j] < self.best():
            return
        ended, kept = out.ended, out.kept
        row, d = self.point(X[j], "design")
        if d is None:
            return
        again = refit_from(self.causes, X[j], P.shifted(d), self.run, self.by_id)
        if again is None:
            return
        self.rounds_from(again, P.shifted(d), d,
                         max(1.0, again[-1].chi2 / max(1, self.dof)))
        if out.kept == kept:
            out.ended = ended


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


def _score(r: Round, handicap: float) -> float:
    """What a round's strengths claim: the explicit knee's χ² there; the quasi-static fit's
    (the first round), its own χ² plus ``handicap`` where that is lower. The explicit knee is
    the model of record (the quasi-static one its fast approximation), so a tie within
    noise goes to it (measured, seed 0's thigh-calf contact: corrected, χ² 20.0 under the
    explicit knee against the quasi-static fit's 18.9, both within noise on 60 values, and
    the strengths moved towards the truth); a correction is declined where the data prefer
    the quasi-static fit by more than the level of a 95 % interval (at the explicit knee's
    default damping of 20 /s, not at rest by the end of a hold: 121 against 20.6)."""
    if r.start == "design":              # a start, not a fit: never kept
        return math.inf
    e = math.inf if r.chi2_explicit is None else r.chi2_explicit
    return min(e, r.chi2_quasi_static + handicap) if r.start == "fit" else e


def explicit_twin(model: TrialModel) -> TrialModel | None:
    """``model`` with its knees under the explicit solver (``EXPLICIT_AT_REST`` where the
    trial's scenario and overrides do not set them) and a wall-clock limit
    ``EXPLICIT_LIMIT_FACTOR`` x its own; None where it solves no knee quasi-statically."""
    knees = [o.split(".", 1)[0] for o in model.overrides
             if o.endswith(".solver=quasi_static")]
    if not knees:
        return None
    # explicit by name: a shipped scenario may itself solve its knee quasi-statically
    kept = [o for o in model.overrides if not o.endswith(".solver=quasi_static")]
    kept += [f"{k}.solver=explicit" for k in knees]
    scenario = load_scenario(model.trial.scenario, model.trial.overrides)
    kept += [f"{k}.{name}={value}" for k in knees for name, value in EXPLICIT_AT_REST.items()
             if k in scenario.instances and name not in scenario.instances[k].parameters]
    limit = None if model.time_limit is None else EXPLICIT_LIMIT_FACTOR * model.time_limit
    why = (f"{EXPLICIT_LIMIT_FACTOR:g} x the quasi-static limit ({model.time_limit_why})"
           if limit is not None else "")
    return dataclasses.replace(model, overrides=kept, time_limit=limit, time_limit_why=why)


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
            "ended": gap.ended, "design": gap.design,
            "rounds": [{"start": r.start, "values": r.values,
                        "chi2_quasi_static": r.chi2_quasi_static,
                        "chi2_explicit": r.chi2_explicit, "gap_rms_in_noise": r.gap,
                        "shift_in_half_widths": [v if math.isfinite(v) else None
                                                 for v in r.shift],
                        "error": r.error}
                       for r in gap.rounds]}
