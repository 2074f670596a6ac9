"""``range_scan``: a second valley of the misfit beyond an interval's first crossing, found on
misfits whose valleys are known in closed form."""
from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from orchestrator.range_scan import GRID, scan

LEVEL = float(stats.chi2.ppf(0.95, 1))
LO, HI = np.array([0.0, -1.0]), np.array([1.0, 1.0])


def evaluator(chi2, failing=()):
    calls = []

    def evaluate(points):
        calls.append(len(points))
        return [float("inf") if round(p[0], 9) in failing else chi2(p) for p in points]
    return evaluate, calls


def two_valleys(depth: float):
    """χ² = 10 + 400 min((x − 0.2)², (x − 6/7)² + depth/400) + 30 y²: valleys at x = 0.2
    and at the grid value 6/7, the second ``depth`` above the first."""
    return lambda p: 10.0 + 400.0 * min((p[0] - 0.2) ** 2, (p[0] - 6 / 7) ** 2
                                        + depth / 400.0) + 30.0 * p[1] ** 2


def test_a_second_valley_within_the_level_is_found_beyond_the_rise():
    evaluate, calls = evaluator(two_valleys(1.0))
    rows = scan(np.array([0.2, 0.0]), LO, HI, 10.0, LEVEL, evaluate)
    assert calls == [2 * GRID]                          # one batch, every strength's grid
    x, y = rows
    assert x["values"] == pytest.approx(np.linspace(0.0, 1.0, GRID))
    assert x["second_valley"] == {"value": pytest.approx(6 / 7), "delta_chi2": pytest.approx(1.0)}
    assert x["better"] is None
    # y: one valley at the fit; its range's ends are far outside the level, nothing beyond
    assert y["second_valley"] is None and y["better"] is None
    assert y["delta_chi2"][0] == pytest.approx(30.0)


def test_one_valley_or_a_second_above_the_level_is_no_second_valley():
    for depth in (2 * LEVEL, 100.0):
        rows = scan(np.array([0.2, 0.0]), LO, HI, 10.0, LEVEL, evaluator(two_valleys(depth))[0])
        assert rows[0]["second_valley"] is None and rows[0]["better"] is None
    # a valley as wide as the range: every value within the level, one connected set
    rows = scan(np.array([0.5, 0.0]), LO, HI, 10.0, LEVEL,
                evaluator(lambda p: 10.0 + 10.0 * (p[0] - 0.5) ** 2)[0])
    assert all(d <= LEVEL for d in rows[0]["delta_chi2"])
    assert rows[0]["second_valley"] is None


def test_a_deeper_valley_elsewhere_says_the_fit_stopped_short():
    rows = scan(np.array([0.2, 0.0]), LO, HI, 10.0, LEVEL, evaluator(two_valleys(-20.0))[0])
    assert rows[0]["better"] == pytest.approx(6 / 7)
    assert rows[0]["second_valley"] == {"value": pytest.approx(6 / 7),
                                        "delta_chi2": pytest.approx(-20.0)}


def test_a_failed_run_is_neither_a_rise_nor_a_valley():
    grid = np.linspace(0.0, 1.0, GRID)
    # the only rise between the fit and the second valley failed: nothing separates them
    rise = [round(v, 9) for v in grid if 0.4 < v < 0.8]
    rows = scan(np.array([0.2, 0.0]), LO, HI, 10.0, LEVEL,
                evaluator(two_valleys(1.0), failing=rise)[0])
    assert [d is None for d in rows[0]["delta_chi2"]] == [round(v, 9) in rise for v in grid]
    assert rows[0]["second_valley"] is None


def test_the_report_names_the_second_valley_and_what_it_means():
    from orchestrator.diagnosis_report import _scan_lines
    rows = scan(np.array([0.2, 0.0]), LO, HI, 10.0, LEVEL, evaluator(two_valleys(1.0))[0])
    doc = [{"id": "tone", "parameters": {"x": {"range_scan": rows[0]},
                                         "y": {"range_scan": rows[1]}}}]
    (text,) = _scan_lines(doc)
    assert "**A second valley**" in text and "tone x near 0.857 (Δχ² 1.00)" in text
    assert "tone y" not in text and "not the one interval given" in text
