"""Fitting candidates to a study's fit trials: the stacked residual (``Problem``), a fitted
cause (``Fit``), the bounded Levenberg-Marquardt that finds it (``fit``), its finite
differences run as batches through the diagnosis's evaluator, and the space-filling design
a fit left beyond noise starts again from (``design``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Callable, Sequence

import numpy as np
from scipy.stats import qmc

from .candidates import Candidate
from .diagnosis_statistics import Score
from .trial_model import TrialModel

#: Levenberg-Marquardt iterations of a fit, at most
ITERATIONS = 16
#: finite-difference step of a fit, × the strength's range: small against the curvature of
#: the misfit along a correlated pair (a thigh-calf scale and onset), large against the
#: quasi-static solver's own noise (its tolerance moves a value by micrometres)
FD_STEP = 0.005
#: points of the global stage per strength fitted, rounded up to a power of two (where a
#: scrambled Sobol sequence is balanced): one in each eighth of a one-strength range
DESIGN_PER_STRENGTH = 8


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
    #: every candidate's values in the fit that gave this one, by id (a joint fit: both)
    values_by_id: dict[str, dict[str, float]] = field(default_factory=dict)

    @property
    def k(self) -> int:
        return len(self.candidate.strengths)

    @property
    def aic(self) -> float:
        return self.chi2 + 2.0 * self.k

    def take_joint(self, joint: "Fit") -> None:
        """This cause's values and the Jacobian from the joint fit of it with a second."""
        self.values = joint.values_by_id[self.candidate.id]
        self.jacobian, self.column = joint.jacobian, 0

    def covariance(self, phi: float = 1.0, whole: bool = False) -> np.ndarray | None:
        """The strengths' covariance from the Gauss-Newton Jacobian (of the joint fit, if
        any), scaled by the residual variance factor ``phi`` (≥ 1: a fit left beyond noise
        widens its intervals, as the score test's F form does); ``whole``: over every
        column of the Jacobian (a joint fit: both causes'), not this cause's block; None if
        singular."""
        J = self.jacobian
        if J is None or J.shape[1] < self.column + self.k:
            return None
        try:
            full = phi * np.linalg.inv(J.T @ J)
        except np.linalg.LinAlgError:
            return None
        if whole:
            return full
        return full[self.column:self.column + self.k, self.column:self.column + self.k]


class Problem:
    """The fit trials' compared values stacked into one residual vector."""

    def __init__(self, models: Sequence[TrialModel]) -> None:
        self.models = list(models)
        self.y = np.concatenate([m.compare.y[c.name] for m in self.models for c in m.channels])
        self.s = np.concatenate([m.compare.s[c.name] for m in self.models for c in m.channels])
        self.n = self.y.size

    def shifted(self, offset: np.ndarray) -> "Problem":
        """The same trials with ``offset`` (model units, stacked like ``y``) taken off the
        data: a model plus a constant correction fitted as the model alone."""
        out = object.__new__(Problem)
        out.models, out.s, out.n = self.models, self.s, self.n
        out.y = self.y - offset
        return out

    def vector(self, runs: Sequence[dict[str, np.ndarray]]) -> np.ndarray:
        """The model's compared values (stacked like ``y``) from one run per trial."""
        parts = []
        for m, run in zip(self.models, runs):
            reduced = m.reduce(run)
            parts += [reduced[c.name] for c in m.channels]
        return np.concatenate(parts)

    def residual(self, runs: Sequence[dict[str, np.ndarray]]) -> np.ndarray:
        return (self.y - self.vector(runs)) / self.s

    def chi2(self, runs: Sequence[dict[str, np.ndarray]] | str) -> float:
        """Σr² of one setting's runs; infinite for a setting whose run failed (its error)."""
        if isinstance(runs, str):
            return math.inf
        r = self.residual(runs)
        return float(r @ r)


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


def design(groups: Sequence[Sequence[Score]], problem: Problem, run: Callable[[list], list]
           ) -> tuple[list[list[np.ndarray]], list[int]]:
    """The global stage: each group's strengths at the points of a scrambled Sobol design
    over their ranges (``DESIGN_PER_STRENGTH`` per strength, all groups in one batch); per
    group, the point of least χ² as a start for ``fit`` (none if every point failed), and
    the evaluations spent. Levenberg-Marquardt follows a valley only while the misfit is
    smooth; where the knee jumps between two equilibria of a hold as a strength moves, its
    finite differences see the jump and the fit stops short of the valley (measured: a
    thigh-calf contact's onset 0.1 deg apart flips a 140 deg posterior drawer)."""
    P = problem
    points, settings = [], []
    for group in groups:
        names, lo, hi = strengths(group)
        X = design_points(lo, hi)
        points.append(X)
        settings += [setting(names, x) for x in X]
    runs = run(settings)
    starts, spent, pos = [], [], 0
    for X in points:
        chunk, pos = runs[pos:pos + len(X)], pos + len(X)
        chi2 = [P.chi2(r) for r in chunk]
        best = int(np.argmin(chi2))
        starts.append([X[best].copy()] if math.isfinite(chi2[best]) else [])
        spent.append(len(X))
    return starts, spent


def design_points(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """The points of a scrambled Sobol design over the box [lo, hi], ``DESIGN_PER_STRENGTH``
    per strength rounded up to a power of two; seeded, so a resumed diagnosis asks for the
    same points and reads them from its log."""
    m = math.ceil(math.log2(DESIGN_PER_STRENGTH * lo.size))
    return qmc.scale(qmc.Sobol(lo.size, scramble=True, seed=0).random_base2(m), lo, hi)


def strengths(group: Sequence[Any]) -> tuple[list, np.ndarray, np.ndarray]:
    """The (candidate, strength) pairs of a group's candidates (scores or fits: anything
    with a ``candidate``), in the order of a fit's columns, and their ranges' bounds."""
    names = [(s.candidate, st) for s in group for st in s.candidate.strengths]
    lo = np.array([st.range[0] for _, st in names])
    hi = np.array([st.range[1] for _, st in names])
    return names, lo, hi


def fit(groups: Sequence[Sequence[Score]], r0: np.ndarray, problem: Problem,
        run: Callable[[list], list], starts: Sequence[Sequence[np.ndarray]] | None = None
        ) -> list[Fit]:
    """Bounded Levenberg-Marquardt on each group of candidates (one or two; their score
    tests give the signatures ``G``), the groups in lockstep so each iteration's
    finite-difference columns run as one batch: ``run(settings)`` evaluates a list of
    settings (each a list of (candidate, values)) on the fit trials, one run list per
    setting or the error text. Each group starts from ``_starts``, or from its list in
    ``starts``; its best end is its fit (a group whose every start failed has none)."""
    P = problem
    states = []
    for gi, group in enumerate(groups):
        names, lo, hi = strengths(group)
        if starts is None:
            x0s = _starts(np.column_stack([s.G for s in group]), r0, lo, hi)
        else:
            x0s = starts[gi]
        states += [{"group": gi, "names": names, "lo": lo, "hi": hi, "x": np.array(x0, float),
                    "lam": 1e-3, "chi2": math.inf, "J": None, "res": None, "evals": 0,
                    "done": False} for x0 in x0s]
    for _ in range(ITERATIONS):
        live = [s for s in states if not s["done"]]
        if not live:
            break
        # the point and its finite-difference columns, for every live state at once
        settings = []
        for s in live:
            pts = [s["x"]] + [s["x"] + np.eye(len(s["x"]))[j] * _h(s, j)
                              for j in range(len(s["x"]))]
            settings += [setting(s["names"], pt) for pt in pts]
        runs = run(settings)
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
                s["x"] = _step(s)
                continue
            if failed:                       # the start itself: nothing to go back to
                s["done"] = True
                continue
            J = np.column_stack([(P.vector(c) - P.vector(chunk[0])) / _h(s, j)
                                 / P.s for j, c in enumerate(chunk[1:])])
            improvement = s["chi2"] - chi2
            s.update(chi2=chi2, J=J, res=res, prev=s["x"].copy())
            s["lam"] = max(1e-6, s["lam"] / 3.0)
            s["x"] = _step(s)
            small = np.all(np.abs(s["x"] - s["prev"]) <= 1e-3 * (s["hi"] - s["lo"]))
            if small or improvement < 1e-3 * max(1.0, chi2):
                s["done"] = True
    fits = []
    for gi, group in enumerate(groups):
        mine = [s for s in states if s["group"] == gi]
        ended = [s for s in mine if s["J"] is not None]
        if not ended:
            continue
        s = min(ended, key=lambda s: s["chi2"])
        x = s["prev"]
        values: dict[str, dict[str, float]] = {}
        for (c, st), v in zip(s["names"], x):
            values.setdefault(c.id, {})[st.name] = float(v)
        cand = group[-1].candidate       # a joint fit: the cause it adds to the first
        k = len(cand.strengths)
        fits.append(Fit(cand, values[cand.id], s["chi2"], s["J"], s["res"],
                        sum(p["evals"] for p in mine), column=len(x) - k,
                        values_by_id=values))
    return fits


def _step(s: dict) -> np.ndarray:
    """The next point: a Levenberg-Marquardt step from the last accepted one, within
    the strengths' ranges."""
    return lm_step(s["J"], s["res"], s["lam"], s["prev"], s["lo"], s["hi"])


def lm_step(J: np.ndarray, r: np.ndarray, lam: float, x: np.ndarray, lo: np.ndarray,
            hi: np.ndarray) -> np.ndarray:
    """A Levenberg-Marquardt step from x, where the residual is r and its slopes −J (J the
    normalized model's), damped by lam (Marquardt's scaling), clipped to [lo, hi]."""
    A = J.T @ J
    step = np.linalg.solve(A + lam * np.diag(np.diag(A) + 1e-12), J.T @ r)
    return np.clip(x + step, lo, hi)


def _h(s: dict, j: int) -> float:
    width = s["hi"][j] - s["lo"][j]
    h = FD_STEP * width
    return -h if s["x"][j] + h > s["hi"][j] else h


def setting(names: Sequence[tuple[Candidate, Any]], x: np.ndarray
            ) -> list[tuple[Candidate, dict]]:
    """The (candidate, values) list that switches ``names`` on at the strengths ``x``."""
    out: dict[str, tuple[Candidate, dict]] = {}
    for (c, st), v in zip(names, x):
        out.setdefault(c.id, (c, {}))[1][st.name] = float(v)
    return list(out.values())
