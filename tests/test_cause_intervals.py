"""A cause's 95 % intervals as the diagnosis settles them (``cause_intervals``): checked on
the misfit at their ends, profiled where the check does not bear them out, and each range
scanned for a better point — on causes whose misfit is known in closed form."""
from __future__ import annotations

import numpy as np
import pytest
from analytic_causes import analytic, tone


def test_an_interval_is_checked_on_the_misfit_at_its_ends():
    from orchestrator.interval_check import check, ends
    # a quadratic misfit of two correlated strengths: its covariance's intervals, ends on
    # the linearized profile path, are exactly χ²(1)'s 95 % above the least
    A = np.array([[4.0, 3.0], [3.0, 9.0]])
    x0, lo, hi = np.array([0.3, -0.2]), np.array([-5.0, -5.0]), np.array([5.0, 5.0])

    def evaluate(points, curvature=1.0):
        return [7.0 + curvature * float((p - x0) @ A @ (p - x0)) for p in points]
    cov = np.linalg.inv(A)
    rows = check(x0, cov, lo, hi, 7.0, 1.0, evaluate)
    for row in rows:
        assert row["delta_chi2"] == pytest.approx([3.8415, 3.8415], rel=1e-4)
        assert row["holds"] and not row["better"]
    # the residual variance factor widens the expected rise with the interval
    rows = check(x0, 2.0 * cov, lo, hi, 7.0, 2.0, evaluate)
    assert [r["delta_chi2"][0] / r["expected"] for r in rows] == pytest.approx([1, 1], rel=1e-4)
    # a misfit five times steeper than the Jacobian says (a jump within the interval), or
    # one that falls off from the fit, is not borne out
    steep = check(x0, cov, lo, hi, 7.0, 1.0, lambda pts: evaluate(pts, 5.0))
    assert not any(r["holds"] for r in steep)
    falls = check(x0, cov, lo, hi, 7.0, 1.0, lambda pts: evaluate(pts, -2.0))
    assert all(r["better"] and not r["holds"] for r in falls)
    # an interval cut at its range's bound: that end is where the range ends, not judged
    (_, _, low, cut), *_ = ends(x0, cov, np.array([0.0, -5.0]), hi)
    assert cut and low[0] == 0.0
    one = check(x0, cov, np.array([0.0, -5.0]), hi, 7.0, 1.0, evaluate)[0]
    assert one["cut"] == [True, False] and one["holds"]


def test_an_interval_the_misfit_does_not_bear_out_is_profiled_and_a_better_point_taken(
        monkeypatch, tmp_path):
    from orchestrator import cause_intervals as I
    from orchestrator.diagnosis_report import _interval_lines, _parameters, _profile_figure
    from orchestrator.fitting import Fit
    a = analytic(slope=0.0)
    # a fit stopped short of the least (as at a jump of the knee), its amplitude flagged
    x = {"amplitude": 0.7, "rate": 2.4}
    runs = a.run([[(a.decay, x)]])[0]
    r = a.problem.residual(runs)
    h = 1e-6
    J = np.column_stack([(r - a.problem.residual(a.run([[(a.decay, {**x, k: x[k] + h})]])[0]))
                         / h for k in ("amplitude", "rate")])
    stuck = Fit(a.decay, dict(x), float(r @ r), J, r, column=0, values_by_id={"decay": x})
    flagged = {"amplitude": {"holds": False}, "rate": {"holds": True}}
    checks = iter([{"decay": flagged}, {"decay": {**flagged, "rate": {"holds": False}}}])
    monkeypatch.setattr(I, "check_intervals", lambda causes, phi, problem, run: next(checks))
    settled = I.settle([stuck], a.problem, a.run, {s.candidate.id: s for s in a.scores})
    (cause,), checked, profiled = settled.causes, settled.checked, settled.profiled
    # the profile found the fit short; fitted again from its best point, to the least (the
    # data are noise-free: χ² there is 0, noise's would be 40); both intervals flagged there
    # and profiled
    assert settled.moved[0] == stuck.chi2 > 1e3 > 0.1 > settled.moved[1]
    assert cause is not stuck and cause.chi2 == settled.moved[1]
    assert cause.values == pytest.approx({"amplitude": 0.8, "rate": 2.0}, rel=1e-3)
    assert set(profiled["decay"]) == {"amplitude", "rate"}
    # one valley over either strength's range: nothing better, no second valley
    assert all(row["second_valley"] is None and row["better"] is None
               for row in settled.scanned["decay"].values())
    assert settled.scan_moved is None
    # the linearized model's intervals at the truth, which a profile of this smooth
    # misfit reproduces
    t = a.t
    Jt = np.column_stack([np.exp(-2.0 * t), -0.8 * t * np.exp(-2.0 * t)]) / a.sigma
    C = np.linalg.inv(Jt.T @ Jt)
    params = _parameters(cause, 1.0, checked["decay"], profiled["decay"])
    for j, name in enumerate(("amplitude", "rate")):
        p = params[name]
        half = 1.96 * np.sqrt(C[j, j])
        assert p["ci95_method"] == "profile" and p["profile"]["open"] == [None, None]
        assert p["ci95"] == pytest.approx([p["value"] - half, p["value"] + half], rel=0.01)
    doc = [{"id": "decay", "parameters": {k: {**v, "ci95_check": {
        "holds": k == "rate", "delta_chi2": [1.0, 30.0], "expected": 3.84, "better": False}}
        for k, v in params.items()}}]
    text = "\n".join(_interval_lines(doc, settled.moved))
    assert "better point than the fit" in text and "Raue et al. 2009" in text
    assert _profile_figure({"causes": doc}, tmp_path) == ["profiles.png"]
    assert (tmp_path / "profiles.png").stat().st_size > 0


def test_a_joint_fit_of_two_causes_is_profiled_over_both_causes_strengths(monkeypatch):
    from orchestrator import cause_intervals as I
    from orchestrator.fitting import fit
    a = analytic(slope=-0.3)
    best, = fit([a.scores[:1]], a.r0, a.problem, a.run)
    joint, = fit([a.scores[:2]], a.r0, a.problem, a.run)
    best.values, best.jacobian, best.column = joint.values_by_id["decay"], joint.jacobian, 0
    # the slope flagged: its profile is taken with the decay's two strengths refitted
    flagged = {"decay": {"amplitude": {"holds": True}, "rate": {"holds": True}},
               "line": {"slope": {"holds": False}}}
    monkeypatch.setattr(I, "check_intervals", lambda causes, phi, problem, run: flagged)
    settled = I.settle([best, joint], a.problem, a.run,
                       {s.candidate.id: s for s in a.scores})
    assert settled.moved is None and settled.causes == [best, joint]
    assert set(settled.profiled) == {"line"}
    prof = settled.profiled["line"]["slope"]
    # the linearized model's interval of the slope, the decay's strengths free
    t, A, k = a.t, a.truth["amplitude"], a.truth["rate"]
    J = np.column_stack([np.exp(-k * t), -A * t * np.exp(-k * t), t]) / a.sigma
    half = 1.96 * np.sqrt(np.linalg.inv(J.T @ J)[2, 2])
    slope = joint.values["slope"]
    assert prof.ci95 == pytest.approx((slope - half, slope + half), rel=0.02)
    assert prof.open == (None, None)


def test_a_fit_in_the_wrong_valley_is_fitted_again_from_the_better_point_its_scan_finds(
        monkeypatch):
    from orchestrator import cause_intervals as I
    from orchestrator.diagnosis_report import _scan_lines
    from orchestrator.fitting import fit
    from orchestrator.range_scan import GRID
    a = tone(3.1)
    stuck = fit([[a.score]], a.r0, a.problem, a.run)[0]        # the wrong minimum
    # its interval borne out at its ends (a valley of its own): no profile would move it
    monkeypatch.setattr(I, "check_intervals", lambda causes, phi, problem, run:
                        {"tone": {"pitch": {"holds": True}}})
    a.calls.clear()
    settled = I.settle([stuck], a.problem, a.run, {"tone": a.score})
    (cause,) = settled.causes
    assert a.calls[0] == GRID                                   # the scan, one batch
    assert cause.values["pitch"] == pytest.approx(3.1, abs=4e-3)
    assert settled.scan_moved == (stuck.chi2, cause.chi2) and cause.chi2 < 0.5 * a.n
    row = settled.scanned["tone"]["pitch"]                      # scanned again about it
    assert row["better"] is None and row["second_valley"] is None
    doc = [{"id": "tone", "parameters": {"pitch": {"range_scan": row}}}]
    text = "\n".join(_scan_lines(doc, settled.scan_moved))
    assert "fitted again from it" in text and "no second region fits" in text
