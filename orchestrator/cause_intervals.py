"""The causes' 95 % intervals as a diagnosis settles them: from the fit's Jacobian, checked
on the misfit at their ends (``interval_check``), and where the check does not bear one out,
from the strength's profile (``profile_likelihood``). A profile that finds the fit short of
the misfit's least (a point better by the level that ends an interval) starts the fit again
from that point, whose intervals are checked and profiled in turn, ``ROUNDS`` times at most
(measured, seed 2 of the thigh-calf family: its fit at χ² 23.4 where the truth gives 19.3,
both intervals missing the truth and flagged; profiled and fitted again, χ² 17.4, both
intervals holding it). Last, each strength's range is scanned (``range_scan``): a second
valley within the level is reported, a point better than the fit by the level starts the
fit again from there, once.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable, Sequence

import numpy as np
from scipy import stats

from .fitting import Fit, Problem, fit, setting, strengths
from .interval_check import check
from .profile_likelihood import Profile, Profiles, profiles
from .range_scan import scan

#: rounds of checking and profiling, each after a profile found the fit short of the least
ROUNDS = 2

Run = Callable[[list], list]


@dataclass
class Settled:
    #: the causes, fitted again where a profile found them short of the least
    causes: list[Fit]
    #: per cause id, per strength: its Jacobian interval checked on the misfit
    checked: dict[str, dict[str, Any]]
    #: per cause id, per strength the check did not bear out: its profile
    profiled: dict[str, dict[str, Profile]]
    #: (χ² of the fit, χ² of the better point its profiles led to), where they found one
    moved: tuple[float, float] | None = None
    #: per cause id, per strength: its range scanned (``range_scan.scan``)
    scanned: dict[str, dict[str, Any]] = field(default_factory=dict)
    #: (χ² of the fit, χ² of the fit again from the better point the scan found)
    scan_moved: tuple[float, float] | None = None


def settle(causes: list[Fit], problem: Problem, run: Run, by_id: dict[str, Any]) -> Settled:
    """The causes' intervals checked and, where not borne out, profiled, then their ranges
    scanned; ``run`` evaluates settings on the fit trials (``Diagnoser._fit_runs``),
    ``by_id`` the candidates' scores (a refit's signatures)."""
    dof = problem.n - sum(c.k for c in causes)
    out = _rounds(causes, dof, problem, run, by_id)
    out.scanned, better = scan_ranges(out.causes, dof, problem, run)
    if better is not None:
        again = refit_from(out.causes, better, problem, run, by_id)
        if again is not None and again[-1].chi2 < out.causes[-1].chi2:
            before = out.causes[-1].chi2
            out = _rounds(again, dof, problem, run, by_id)
            out.scanned, _ = scan_ranges(out.causes, dof, problem, run)
            out.scan_moved = (before, out.causes[-1].chi2)
    return out


def scan_ranges(causes: Sequence[Fit], dof: int, problem: Problem, run: Run
                ) -> tuple[dict[str, dict[str, Any]], np.ndarray | None]:
    """The causes' strengths' ranges scanned, the runs in one batch: per cause id, per
    strength, and the grid point of least χ² where it beats the fit by the level."""
    names, lo, hi = strengths(causes)
    values, chi2 = _values(causes), causes[-1].chi2
    level = float(stats.chi2.ppf(0.95, 1)) * max(1.0, chi2 / max(1, dof))

    def evaluate(points: list[np.ndarray]) -> list[float]:
        return [problem.chi2(r) for r in run([setting(names, p) for p in points])]
    rows = scan(values, lo, hi, chi2, level, evaluate)
    best = None
    for j, row in enumerate(rows):
        if row["better"] is not None:
            d = min(d for d in row["delta_chi2"] if d is not None)
            if best is None or d < best[0]:
                point = values.copy()
                point[j] = row["better"]
                best = (d, point)
    return _by_cause(names, enumerate(rows)), None if best is None else best[1]


def _rounds(causes: list[Fit], dof: int, problem: Problem, run: Run, by_id: dict[str, Any]
            ) -> Settled:
    """Checking and profiling, fitting again where a profile found the fit short."""
    first = causes[-1].chi2
    out = Settled(causes, {}, {})
    for rnd in range(1, ROUNDS + 1):
        out.checked = check_intervals(out.causes, max(1.0, out.causes[-1].chi2 / max(1, dof)),
                                      problem, run)
        got = profile_intervals(out.causes, out.checked, dof, problem, run)
        if got is None:
            out.profiled = {}
            break
        names, out.profiled, last = got
        if last.short and rnd < ROUNDS:
            again = refit(out.causes, last, problem, run, by_id)
            if again is not None:
                out.causes, out.moved = again, (first, again[-1].chi2)
                continue
        if last.short:
            # a better point the fit could not be started from again: the values move there
            _move(out.causes, names, last.best, last.chi2)
            out.moved = (first, last.chi2)
        # a point better by less than the level is as good a fit: the values stay (measured,
        # seed 4 of the thigh-calf family: its profiles found χ² 25.4 against the fit's
        # 25.43 at half the scale, along a valley where the data cannot tell scale from
        # onset; the holdout gain there fell from 0.98 to 0.56)
        break
    return out


def check_intervals(causes: Sequence[Fit], phi: float, problem: Problem, run: Run
                    ) -> dict[str, dict[str, Any]]:
    """The causes' intervals checked on the misfit at their ends (``interval_check``),
    the runs in one batch; per cause id, per strength."""
    # the causes' strengths in their joint Jacobian's column order, first cause first
    names, lo, hi = strengths(causes)
    values = _values(causes)
    cov = causes[0].covariance(phi, whole=True)
    if cov is None or cov.shape[0] != values.size:
        return {}

    def evaluate(points: list[np.ndarray]) -> list[float]:
        return [problem.chi2(r) for r in run([setting(names, p) for p in points])]
    return _by_cause(names, enumerate(check(values, cov, lo, hi, causes[-1].chi2, phi,
                                            evaluate)))


def profile_intervals(causes: Sequence[Fit], checked: dict[str, dict[str, Any]], dof: int,
                      problem: Problem, run: Run
                      ) -> tuple[list, dict[str, dict[str, Profile]], Profiles] | None:
    """The profiles of the strengths whose interval the check did not bear out: the
    strengths' names, the profiles per cause id and strength, and the profiles' result;
    None where every interval held."""
    names, lo, hi = strengths(causes)
    which = [j for j, (c, st) in enumerate(names)
             if not checked.get(c.id, {}).get(st.name, {"holds": True})["holds"]]
    if not which:
        return None

    def residuals(points: list[np.ndarray]) -> list[np.ndarray | None]:
        return [None if isinstance(r, str) else problem.residual(r)
                for r in run([setting(names, p) for p in points])]
    got = profiles(_values(causes), causes[0].covariance(1.0, whole=True), lo, hi,
                   causes[-1].chi2, dof, which, residuals)
    return names, _by_cause(names, got.by_strength.items()), got


def refit(causes: Sequence[Fit], last: Profiles, problem: Problem, run: Run,
          by_id: dict[str, Any]) -> list[Fit] | None:
    """The causes fitted again (jointly, if two) from the profiles' best point; None where
    that fit is not better than the point itself."""
    again = refit_from(causes, last.best, problem, run, by_id)
    return None if again is None or again[-1].chi2 > last.chi2 else again


def refit_from(causes: Sequence[Fit], x: np.ndarray, problem: Problem, run: Run,
               by_id: dict[str, Any]) -> list[Fit] | None:
    """The causes (jointly, if two) fitted again from the strengths ``x`` to ``problem``'s
    data, as new fits (``causes`` left as they are); None where the fit failed."""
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


def _by_cause(names: list, rows: Any) -> dict[str, dict[str, Any]]:
    """(strength index, row) pairs regrouped per cause id, per strength name."""
    out: dict[str, dict[str, Any]] = {}
    for j, row in rows:
        c, st = names[j]
        out.setdefault(c.id, {})[st.name] = row
    return out


def _values(causes: Sequence[Fit]) -> np.ndarray:
    return np.array([f.values.get(st.name, 0.0) for f in causes
                     for st in f.candidate.strengths])


def _move(causes: Sequence[Fit], names: list, x: np.ndarray, chi2: float) -> None:
    moved = {c.id: v for c, v in setting(names, x)}
    for f in causes:
        f.values = dict(moved[f.candidate.id])
        f.values_by_id.update(moved)
    causes[-1].chi2 = chi2
