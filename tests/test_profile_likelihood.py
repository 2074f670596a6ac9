"""The profile of a strength's misfit (``profile_likelihood``) against misfits whose profile
is known in closed form."""
import numpy as np
import pytest
from scipy import stats

from orchestrator.profile_likelihood import Profile, profiles

LEVEL = float(stats.chi2.ppf(0.95, 1))
LO, HI = np.array([-5.0, -5.0]), np.array([5.0, 5.0])


def _counting(residual):
    calls = []

    def residuals(points):
        calls.append(len(points))
        return [residual(p) for p in points]
    return residuals, calls


def test_a_correlated_quadratic_misfit_gives_the_exact_interval_whatever_the_covariance():
    # r = L (x − μ): the profile of x_j is quadratic, its 95 % half-width √(3.84 C_jj)
    L = np.array([[2.0, 0.5], [1.0, 3.0], [0.0, 1.5]])
    mu = np.array([0.3, -0.2])
    C = np.linalg.inv(L.T @ L)
    residuals, calls = _counting(lambda p: L @ (p - mu))
    # a covariance ten times too narrow and uncorrelated (as a Jacobian across a jump)
    got = profiles(mu, np.diag(np.diag(C)) / 100.0, LO, HI, 0.0, 100, [0, 1], residuals)
    assert not got.short and got.chi2 == 0.0 and np.all(got.best == mu)
    for j in (0, 1):
        half = np.sqrt(LEVEL * C[j, j])
        prof = got.by_strength[j]
        assert prof.ci95 == pytest.approx((mu[j] - half, mu[j] + half), abs=1e-3 * half)
        assert prof.open == (None, None)
    # the four sides ran in lockstep: each call holds more than one side's step
    assert got.evaluations == sum(calls) and max(calls) > 3


def test_a_non_quadratic_profile_is_followed_with_the_other_strength_refitted():
    # χ²(x) = ((x0 − 1)/0.2)⁴ + ((x1 − x0)/0.1)²: the profile of x0 (x1 refitted to x0) is
    # the quartic, its interval 1 ± 0.2 · 3.84^¼; the Jacobian at the least says nothing
    def residual(p):
        return np.array([((p[0] - 1.0) / 0.2) ** 2, (p[1] - p[0]) / 0.1])
    residuals, _ = _counting(residual)
    got = profiles(np.array([1.0, 1.0]), np.diag([1e-4, 1e-4]), LO, HI, 0.0, 50, [0],
                   residuals)
    half = 0.2 * LEVEL ** 0.25
    assert got.by_strength[0].ci95 == pytest.approx((1.0 - half, 1.0 + half), rel=0.01)
    # along it, every step's other strength sits on its valley (x1 = x0)
    prof = got.by_strength[0]
    assert max(c for _, c in prof.points) > LEVEL


def test_a_fit_short_of_the_least_is_found_short_and_its_best_point_given():
    L = np.array([[1.0, 0.9], [0.9, 1.0], [0.2, -0.1]]) / 0.05
    mu = np.array([0.5, 0.4])
    start = mu + np.array([0.4, -0.3])                  # where a stuck fit stopped
    residual = lambda p: L @ (p - mu)                   # noqa: E731
    residuals, _ = _counting(residual)
    c0 = float(residual(start) @ residual(start))
    got = profiles(start, np.diag([1e-4, 1e-4]), LO, HI, c0, 100, [0], residuals)
    assert got.short and got.fit_chi2 == c0
    # the profile of x0 passes through the valley, x1 refitted: its least is the misfit's
    # (0, at μ) to the profile's steps, which the diagnosis's fit from there polishes
    assert got.chi2 < LEVEL < c0 - LEVEL
    assert float(residual(got.best) @ residual(got.best)) == pytest.approx(got.chi2)
    lo, hi = got.by_strength[0].ci95
    assert lo < mu[0] < hi


def test_an_interval_reaching_the_range_is_open_there_and_a_failed_run_ends_a_side():
    mu = np.array([4.95, 0.0])
    residuals, _ = _counting(lambda p: np.array([(p[0] - mu[0]) / 0.1, p[1]]))
    got = profiles(mu, np.diag([0.01, 1.0]), LO, HI, 0.0, 100, [0], residuals)
    prof: Profile = got.by_strength[0]
    assert prof.open == (None, "bound") and prof.ci95[1] == 5.0
    assert prof.ci95[0] == pytest.approx(4.95 - 0.1 * np.sqrt(LEVEL), rel=1e-3)
    # a fit at the bound itself: that side has no step to take (and no covariance given)
    at = profiles(np.array([5.0, 0.0]), None, LO, HI, 0.25, 100, [0], residuals)
    assert at.by_strength[0].open == (None, "bound") and at.by_strength[0].ci95[1] == 5.0

    def failing(points):
        return [None if p[0] > 0.15 else np.array([p[0] / 0.1, p[1]]) for p in points]
    got = profiles(np.zeros(2), np.diag([0.01, 1.0]), LO, HI, 0.0, 100, [0], failing)
    prof = got.by_strength[0]
    assert prof.open[1] == "failed" and prof.open[0] is None
    assert prof.ci95[1] <= 0.15  # the last step that ran
