"""The statistics of a diagnosis (``orchestrator.diagnose``): the score test of a candidate's
signature against a residual, the collinearity of two signatures, the per-channel RMS of
residuals before and after, and the gain on held-out trials with its bootstrap interval."""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np
from scipy import stats

from .candidates import Candidate
from .trial_model import TrialModel

#: the significance level of every test (corrected for the candidates tried)
ALPHA = 0.01
BOOTSTRAP = 2000


@dataclass
class Score:
    candidate: Candidate
    G: np.ndarray | None
    statistic: float = math.nan
    p: float = math.nan
    p_adjusted: float = math.nan
    estimate: np.ndarray | None = None
    error: str = ""
    #: Brun et al. 2001's index of this signature with the first cause's (inf: the same)
    collinearity: float = math.nan


def beyond_noise(chi2: float, n: int) -> bool:
    """χ² over n degrees of freedom beyond the χ²(n) upper ``ALPHA`` quantile (a plain bool:
    it goes into diagnosis.json)."""
    return bool(chi2 > stats.chi2.ppf(1.0 - ALPHA, max(1, n)))


def score_test(c: Candidate, G: np.ndarray, r: np.ndarray, n: int) -> Score:
    coef, *_ = np.linalg.lstsq(G, r, rcond=None)
    fitted = G @ coef
    explained = float(fitted @ fitted)
    k = np.linalg.matrix_rank(G)
    if k == 0:
        return Score(c, G, 0.0, 1.0, estimate=coef)
    rest = max(1.0, (float(r @ r) - explained) / max(1, n - k))
    f = explained / k / rest
    return Score(c, G, f, float(stats.f.sf(f, k, max(1, n - k))), estimate=coef)


def collinearity(a: Score, b: Score) -> float:
    """Brun et al. 2001's collinearity index of the two signatures' columns together."""
    if a.G is None or b.G is None:
        return math.inf
    G = np.column_stack([a.G, b.G])
    norms = np.linalg.norm(G, axis=0)
    if np.any(norms <= 0.0):
        return math.inf
    lam = np.linalg.eigvalsh((G / norms).T @ (G / norms))
    return float(1.0 / math.sqrt(max(lam[0], 1e-300)))


def channel_report(models: Sequence[TrialModel], before: Sequence[dict],
                   after: Sequence[dict] | None) -> dict[str, Any]:
    """Per channel and over all, the RMS of the residual before and after (``after`` None:
    the extended model could not run these trials; the "after" entries are None)."""
    def rms(e: np.ndarray | None, s: float = 1.0) -> float | None:
        return None if e is None else float(np.sqrt(np.mean((e * s) ** 2)))

    channels, rb, ra = {}, [], []
    for k, (m, b) in enumerate(zip(models, before)):
        yb = m.reduce(b)
        ya = None if after is None else m.reduce(after[k])
        for c in m.channels:
            s = m.compare.s[c.name]
            eb = (m.compare.y[c.name] - yb[c.name]) / s
            ea = None if ya is None else (m.compare.y[c.name] - ya[c.name]) / s
            rb.append(eb)
            ra.append(ea)
            channels[f"{m.name}:{c.name}"] = {
                "unit": c.unit, "noise": c.sigma, "noise_source": c.noise_source,
                "rms_before": rms(eb, s), "rms_after": rms(ea, s),
                "rms_normalized_before": rms(eb), "rms_normalized_after": rms(ea)}
    b = np.concatenate(rb)
    a = None if after is None else np.concatenate(ra)
    return {"channels": channels, "rms_normalized_before": rms(b),
            "rms_normalized_after": rms(a), "compared_values": b.size,
            "_before": b, "_after": a}


def gain(models: Sequence[TrialModel], before: Sequence[dict], after: Sequence[dict]
          ) -> dict[str, Any]:
    rep = channel_report(models, before, after)
    b, a = rep["_before"], rep["_after"]
    gain = 1.0 - math.sqrt(np.mean(a ** 2)) / math.sqrt(np.mean(b ** 2))
    rng = np.random.default_rng(0)
    idx = rng.integers(0, b.size, (BOOTSTRAP, b.size))
    boot = 1.0 - np.sqrt(np.mean(a[idx] ** 2, axis=1)) / np.sqrt(np.mean(b[idx] ** 2, axis=1))
    lo, hi = np.percentile(boot, [2.5, 97.5])
    # a holdout whose baseline is already within noise cannot show a gain: said, not hidden
    informative = beyond_noise(float(b @ b), b.size)
    return {"gain": float(gain), "gain_ci95": [float(lo), float(hi)],
            "informative": informative}
