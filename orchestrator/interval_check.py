"""Whether a fitted strength's 95 % interval from the Jacobian holds, checked on the misfit.

The interval ``Fit.covariance`` gives is the quadratic approximation of the misfit about
the fit: at each end the misfit, the other strengths on their linearized profile path
(their conditional best from the same covariance), is χ²(1)'s 95 % quantile × the residual
variance factor above the fit's. Where the knee's response is smooth, that is what the
model gives there; where it jumps (between two equilibria of a hold as a strength moves:
the thigh–calf contact's onset in deep flexion), the finite differences take in the jumps
and the ends can fit better than the fit or far worse (measured, seed 2 of the thigh-calf
family: Δχ² −1.8, 25.7, 23.2 and 9.1 at the four ends where 3.84 is expected, and truth
outside both intervals). The check costs two runs per strength, one batch, and says which
intervals the misfit bears out; those it does not are taken from the misfit itself, by
its profile (``profile_likelihood``, Raue et al. 2009), at some tens of runs a strength.
"""
from __future__ import annotations

from typing import Any, Callable

import numpy as np
from scipy import stats

#: an end holds when its Δχ² is within this factor of the expected either way
FACTOR = 2.0


def ends(values: np.ndarray, cov: np.ndarray, lo: np.ndarray, hi: np.ndarray
         ) -> list[tuple[int, int, np.ndarray, bool]]:
    """(strength, side −1/+1, point, cut) of each end of each 95 % interval, the other
    strengths on the linearized profile path, every strength within its range; cut where
    the interval ends at the strength's range."""
    out = []
    for j in range(values.size):
        half = 1.96 * float(np.sqrt(max(cov[j, j], 0.0)))
        path = cov[:, j] / cov[j, j] if cov[j, j] > 0.0 else np.eye(values.size)[j]
        for side in (-1, 1):
            t = half
            bound = hi[j] if side > 0 else lo[j]
            cut = bool(abs(bound - values[j]) < t)
            if cut:
                t = abs(bound - values[j])
            out.append((j, side, np.clip(values + side * t * path, lo, hi), cut))
    return out


def check(values: np.ndarray, cov: np.ndarray, lo: np.ndarray, hi: np.ndarray,
          chi2: float, phi: float, evaluate: Callable[[list[np.ndarray]], list[float]]
          ) -> list[dict[str, Any]]:
    """Per strength, Δχ² at its interval's two ends (None for a run that failed), the
    expected 3.84 φ, and whether the misfit bears the interval out: every end not cut at
    a bound within ``FACTOR`` of the expected; ``better``: an end fits better than the fit
    by more than the expected (the fit stopped short of its minimum)."""
    points = ends(values, cov, lo, hi)
    chi2s = evaluate([p for _, _, p, _ in points])
    expected = float(stats.chi2.ppf(0.95, 1)) * phi
    out = [{"delta_chi2": [None, None], "expected": expected, "cut": [False, False]}
           for _ in range(values.size)]
    for (j, side, _, cut), c in zip(points, chi2s):
        i = 0 if side < 0 else 1
        out[j]["delta_chi2"][i] = None if not np.isfinite(c) else float(c - chi2)
        out[j]["cut"][i] = cut
    for o in out:
        held = [d is not None and expected / FACTOR <= d <= expected * FACTOR
                for d, cut in zip(o["delta_chi2"], o["cut"]) if not cut]
        o["holds"] = all(held)
        o["better"] = any(d is not None and d < -expected for d in o["delta_chi2"])
    return out
