"""A strength's 95 % interval from the misfit itself: its profile (Raue et al. 2009).

Where the check on the misfit (``interval_check``) does not bear a Jacobian interval out,
the strength is stepped away from the fit on each side and, at every step, the causes'
other strengths are fitted again (Levenberg–Marquardt over them, the stepped one fixed,
started on the linearized path from the step before): χ²_p(θ) = min over the others of
χ²(θ, others). The interval is the connected set around the profile's least where
χ²_p ≤ min + χ²(1)'s 95 % quantile × φ, its ends interpolated (in √(χ²_p − min), exact for
a quadratic profile) between the last step inside and the first outside after ``REFINE``
bisections. Steps double while χ²_p rises by less than a quarter of that level a step, so a
Jacobian half-width many times too short (seed 2 of the thigh–calf family: truth 8
half-widths out) is crossed in a few steps.

A profile that finds a point better than the fit by more than the level means the fit
stopped short of the misfit's least (``Profiles.short``): the diagnosis fits again from that
point and profiles there. Each side ends at the first crossing: a second valley beyond it
is not seen here (a profile is local, as the fit is); ``range_scan`` looks across the range.

The steps of every profiled strength and side run in lockstep, each step's runs (the point
and its finite-difference columns) of all of them one batch, so the pool stays full.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Generator, Sequence

import numpy as np
from scipy import stats

from .fitting import FD_STEP, lm_step

#: steps a side takes before it gives up without crossing the level (an open end)
STEPS = 8
#: bisections of the step that crosses the level, and halvings of a step whose run failed
REFINE = 2
#: Levenberg–Marquardt iterations over the other strengths at each step (their
#: finite-difference steps ``fitting.FD_STEP`` × the range, as a fit's)
INNER = 4
#: the first step × the Jacobian half-width, and the least and most step × the range
FIRST, LEAST, MOST = 0.5, 1e-3, 0.25

Residuals = Callable[[list[np.ndarray]], list[np.ndarray | None]]
Request = Generator[list[np.ndarray], list[np.ndarray | None], object]


@dataclass
class Profile:
    """One strength's profile: the steps' (value, χ²_p), its interval and why an end is
    open (``"bound"``: the level not crossed within the range; ``"steps"``: not within
    ``STEPS``; ``"failed"``: a run the knee could not solve), None where it is closed."""
    strength: int
    points: list[tuple[float, float]]
    #: None where no step came within the level of the least found (found on another
    #: strength's profile: this one never passed near it)
    ci95: tuple[float, float] | None
    open: tuple[str | None, str | None]
    level: float
    #: the least χ² the interval is measured from (of every profile taken with this one)
    least: float


@dataclass
class Profiles:
    by_strength: dict[int, Profile]
    #: the point of least χ² the profiles found, the fit's unless they found better
    best: np.ndarray
    chi2: float
    #: the fit's χ², and χ²(1)'s 95 % quantile × φ: the rise that ends an interval
    fit_chi2: float
    level: float
    evaluations: int = 0

    @property
    def short(self) -> bool:
        """The fit stopped short of the misfit's least: a point better by the level."""
        return bool(self.chi2 < self.fit_chi2 - self.level)


def profiles(values: np.ndarray, cov: np.ndarray | None, lo: np.ndarray, hi: np.ndarray,
             chi2: float, dof: int, which: Sequence[int], residuals: Residuals) -> Profiles:
    """The profiles of the strengths ``which`` about the fit ``values`` (χ² ``chi2``;
    ``cov`` its Jacobian covariance, giving the first step and the path the others start
    on). ``residuals(points)`` gives each point's normalized residual, None where its run
    failed. φ = max(1, χ²/dof)."""
    centre, c0 = np.asarray(values, float), float(chi2)
    if cov is None or cov.shape != (centre.size, centre.size):
        cov = np.diag((LEAST * (hi - lo)) ** 2)      # no Jacobian: the least first step
    level = float(stats.chi2.ppf(0.95, 1)) * max(1.0, c0 / max(1, dof))
    sides = {(j, s): _side(j, s, centre, c0, cov, lo, hi, level) for j in which for s in (-1, 1)}
    ends, spent = _drive(sides, residuals)
    found = [(c, x) for steps, _ in ends.values() for _, c, x in steps]
    least, best = min(found, key=lambda t: t[0], default=(c0, centre))
    if least >= c0:
        least, best = c0, centre
    out = {j: _interval(j, centre[j], c0, ends[(j, -1)], ends[(j, 1)], least, level)
           for j in which}
    return Profiles(out, best, least, c0, level, spent)


def _drive(sides: dict, residuals: Residuals) -> tuple[dict, int]:
    """Runs the sides' requests in lockstep: every pending request's points in one call."""
    pending, ends, spent = {}, {}, 0
    for key, gen in sides.items():
        try:
            pending[key] = next(gen)
        except StopIteration as stop:        # a side starting at its range's bound
            ends[key] = stop.value
    while pending:
        keys = list(pending)
        flat = residuals([p for k in keys for p in pending[k]])
        spent += len(flat)
        pos, nxt = 0, {}
        for k in keys:
            n = len(pending[k])
            try:
                nxt[k] = sides[k].send(flat[pos:pos + n])
            except StopIteration as stop:
                ends[k] = stop.value
            pos += n
        pending = nxt
    return ends, spent


def _side(j: int, side: int, centre: np.ndarray, c0: float, cov: np.ndarray,
          lo: np.ndarray, hi: np.ndarray, level: float) -> Request:
    """One side of strength j's profile: (steps [(θ, χ²_p, point)], why open or None)."""
    width = hi[j] - lo[j]
    sd = math.sqrt(cov[j, j]) if cov[j, j] > 0.0 else LEAST * width
    path = cov[:, j] / cov[j, j] if cov[j, j] > 0.0 else np.eye(centre.size)[j]
    step = float(np.clip(FIRST * 1.96 * sd, LEAST * width, MOST * width))
    bound = hi[j] if side > 0 else lo[j]
    free = [i for i in range(centre.size) if i != j]
    steps: list[tuple[float, float, np.ndarray]] = []
    x, c, least, retries = centre, c0, c0, 0
    for _ in range(STEPS):
        if abs(bound - x[j]) <= 1e-12 * width:
            return steps, "bound"
        t = x[j] + side * min(step, abs(bound - x[j]))
        got = yield from _least_at(x, t, j, path, free, lo, hi)
        if got is None:
            # near the edge of what the knee holds: a shorter step, REFINE times
            retries += 1
            if retries > REFINE:
                return steps, "failed"
            step *= 0.5
            continue
        xn, cn = got
        steps.append((t, cn, xn))
        if cn > least + level:
            below, above = x, t
            for _ in range(REFINE):
                mid = 0.5 * (below[j] + above)
                got = yield from _least_at(below, mid, j, path, free, lo, hi)
                if got is None:
                    break
                steps.append((mid, got[1], got[0]))
                if got[1] <= least + level:
                    below = got[0]
                else:
                    above = mid
            return steps, None
        if cn - c < 0.25 * level:
            step = min(2.0 * step, MOST * width)
        x, c, least = xn, cn, min(least, cn)
    return steps, "steps"


def _least_at(x: np.ndarray, t: float, j: int, path: np.ndarray, free: list[int],
              lo: np.ndarray, hi: np.ndarray) -> Request:
    """min over the strengths ``free`` of χ² with strength j at t, from x moved along
    ``path``: (point, χ²), or None where the start's run failed. Levenberg–Marquardt as
    in ``fitting.fit``: a worse or failed step is rejected and a shorter one tried."""
    x = np.clip(x + (t - x[j]) * path, lo, hi)
    x[j] = t
    if not free:
        (r,) = yield [x]
        return None if r is None else (x, float(r @ r))
    h = np.array([FD_STEP * (hi[i] - lo[i]) for i in free])
    best = None
    lam, trial = 1e-3, x
    for _ in range(INNER):
        hs = np.where(trial[free] + h > hi[free], -h, h)
        pts = [trial]
        for i, hi_ in zip(free, hs):
            p = trial.copy()
            p[i] += hi_
            pts.append(p)
        got = yield pts
        r = got[0]
        c = math.inf if r is None else float(r @ r)
        if best is not None and c >= best[1]:
            lam *= 10.0
            trial = _step(best, free, lam, lo, hi)
            continue
        if r is None:
            return None
        if any(g is None for g in got[1:]):
            return trial, c
        J = np.column_stack([(r - g) / hh for g, hh in zip(got[1:], hs)])
        gain = math.inf if best is None else best[1] - c
        best = (trial, c, r, J)
        lam = max(1e-6, lam / 3.0)
        nxt = _step(best, free, lam, lo, hi)
        small = np.all(np.abs(nxt[free] - trial[free]) <= 1e-3 * (hi[free] - lo[free]))
        if small or gain < 1e-3 * max(1.0, c):
            break
        trial = nxt
    return best[0], best[1]


def _step(best: tuple, free: list[int], lam: float, lo: np.ndarray, hi: np.ndarray
          ) -> np.ndarray:
    x, _, r, J = best
    out = x.copy()
    out[free] = lm_step(J, r, lam, x[free], lo[free], hi[free])
    return out


def _interval(j: int, v0: float, c0: float, left: tuple, right: tuple, least: float,
              level: float) -> Profile:
    """The connected set about the profile's least where χ²_p ≤ least + level."""
    pts = sorted([(v0, c0)] + [(t, c) for t, c, _ in left[0]]
                 + [(t, c) for t, c, _ in right[0]])
    ts = np.array([p[0] for p in pts])
    cs = np.array([p[1] for p in pts])
    cut = least + level
    i = int(np.argmin(cs))
    if cs[i] > cut:
        return Profile(j, [(float(t), float(c)) for t, c in pts], None, (None, None), level,
                       least)
    a = i
    while a > 0 and cs[a - 1] <= cut:
        a -= 1
    b = i
    while b < len(ts) - 1 and cs[b + 1] <= cut:
        b += 1
    lo_end = ts[a] if a == 0 else _cross(ts[a - 1], cs[a - 1], ts[a], cs[a], least, level)
    hi_end = ts[b] if b == len(ts) - 1 else _cross(ts[b], cs[b], ts[b + 1], cs[b + 1],
                                                   least, level)
    open_lo = (left[1] or "steps") if a == 0 else None
    open_hi = (right[1] or "steps") if b == len(ts) - 1 else None
    return Profile(j, [(float(t), float(c)) for t, c in pts], (float(lo_end), float(hi_end)),
                   (open_lo, open_hi), level, least)


def _cross(t0: float, c0: float, t1: float, c1: float, least: float, level: float
           ) -> float:
    """Where χ²_p = least + level between two steps, interpolating the root of χ²_p − least
    linearly (exact where the profile is quadratic)."""
    z0, z1 = math.sqrt(max(c0 - least, 0.0)), math.sqrt(max(c1 - least, 0.0))
    z = math.sqrt(level)
    return t0 + (z - z0) * (t1 - t0) / (z1 - z0) if z1 != z0 else 0.5 * (t0 + t1)
