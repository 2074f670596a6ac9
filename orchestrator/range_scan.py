"""A second valley of the misfit that a cause's interval does not see: each strength's range
scanned.

The interval, checked at its ends (``interval_check``) or profiled (``profile_likelihood``),
is local: it is the connected set about the fit, and a second region of the range that fits
within the same level is beyond its first crossing. So each strength is set, one at a time,
to ``GRID`` values evenly over its range (its ends included), the causes' other strengths at
the fit, all in one batch. Walking out from the fit on each side, a grid point within the
level (χ²(1)'s 95 % quantile × φ) *after* one beyond it is a second valley: the 95 % set is
not one interval. A grid point better than the fit by more than the level means the fit
stopped short of the misfit's least, and the diagnosis fits again from there.

With the others held at the fit, χ² along the scan is at least the profile's, so a second
valley found is one; one that needs the others to move, or narrower than the grid's spacing,
can be missed (a scan is a coarse look, not a proof).
"""
from __future__ import annotations

from typing import Any, Callable

import numpy as np

#: grid values per strength over its range, the ends included
GRID = 8


def grid(values: np.ndarray, lo: np.ndarray, hi: np.ndarray, j: int) -> list[np.ndarray]:
    """``values`` with strength ``j`` set to each of ``GRID`` values over [lo_j, hi_j]."""
    out = []
    for v in np.linspace(lo[j], hi[j], GRID):
        p = np.array(values, float)
        p[j] = v
        out.append(p)
    return out


def scan(values: np.ndarray, lo: np.ndarray, hi: np.ndarray, chi2: float, level: float,
         evaluate: Callable[[list[np.ndarray]], list[float]]) -> list[dict[str, Any]]:
    """Per strength: the grid's values and Δχ² from the fit (None for a failed run), the
    grid point of least Δχ² in a second valley (``{value, delta_chi2}``, None if none), and
    the grid value better than the fit by more than ``level`` (None if none)."""
    points = [p for j in range(values.size) for p in grid(values, lo, hi, j)]
    chi2s = evaluate(points)
    out = []
    for j in range(values.size):
        at = [float(p[j]) for p in points[j * GRID:(j + 1) * GRID]]
        delta = [None if c is None or not np.isfinite(c) else float(c - chi2)
                 for c in chi2s[j * GRID:(j + 1) * GRID]]
        second = _second_valley(float(values[j]), at, delta, level)
        known = [(d, v) for v, d in zip(at, delta) if d is not None]
        least = min(known, default=None)
        out.append({"values": at, "delta_chi2": delta, "level": level,
                    "second_valley": second,
                    "better": least[1] if least is not None and least[0] < -level else None})
    return out


def _second_valley(centre: float, at: list[float], delta: list[float | None], level: float
                   ) -> dict[str, float] | None:
    """The grid point of least Δχ² within ``level`` beyond a grid point past it, walking
    out from ``centre`` on each side; None where every side stays in its first valley."""
    found: list[tuple[float, float]] = []
    for side in (-1, 1):
        walk = sorted(((v, d) for v, d in zip(at, delta) if d is not None
                       and side * (v - centre) > 0), key=lambda t: side * (t[0] - centre))
        walled = False
        for v, d in walk:
            walled = walled or d > level
            if walled and d <= level:
                found.append((d, v))
    if not found:
        return None
    d, v = min(found)
    return {"value": v, "delta_chi2": d}
