"""The quasi-static solver against the explicit one on the shipped laxity and passive flexion
scenarios: the same load-displacement points and the same passive kinematics.

The quasi-static runs are the shipped scenarios as they are (50 ms steps). The explicit
reference is the scenario run with ``knee.solver=explicit``, 10 ms steps and the numerical
damping lowered from 20 to 5 /s, and for laxity longer settle and hold phases. At 20 /s the
tibia's soft internal-external rotation is overdamped (it relaxes at ~0.5 /s, measured),
and the explicit laxity run of the previous scenario had not come to rest at 15-45 deg (the
rest pose 1 deg off; an 80 N posterior drawer at 45 deg still turning the tibia at 2.4
deg/s at the end of its 0.5 s hold, 1.6 mm short of where it settles). Settled, the explicit knee comes to rest where
the quasi-static solver puts it. The default suite checks one angle and two tests (laxity)
and 0-60 deg (passive flexion); the ``slow`` ones the whole protocols.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from orchestrator.laxity import laxity_points
from orchestrator.results import read_results
from orchestrator.run import run_scenario
from units.rig.laxity import LaxityRig, schedule

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"
SETTLED = ["knee.solver=explicit", "knee.numerical_damping=5"]
QUASI_STATIC = ["knee.solver=quasi_static"]
#: the explicit reference's macro step, the loads' increments (its sub-steps are its own);
#: the quasi-static runs keep the scenarios' 50 ms
EXPLICIT_STEP = 0.01


def _laxity(tmp: Path, rig: dict, sets: list[str], name: str) -> list:
    doc = yaml.safe_load((SCENARIOS / "laxity.yaml").read_text())
    doc["units"]["rig"]["parameters"].update(rig)
    if sets == SETTLED:
        doc["step_size"] = EXPLICIT_STEP
    params = {**{p.name: p.default for p in LaxityRig.declare().parameters},
              **doc["units"]["rig"]["parameters"]}
    doc["stop_time"] = round(schedule(params)[-1].end + 0.05, 6)
    path = tmp / f"{name}.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    out = tmp / f"{name}.h5"
    run_scenario(path, out, sets)
    return laxity_points(out)


def _compare_laxity(tmp: Path, rig: dict) -> None:
    rig = {"settle_time": 2.0, "hold_time": 1.5, **rig}
    explicit = _laxity(tmp, rig, SETTLED, "explicit")
    quasi_static = _laxity(tmp, rig, QUASI_STATIC, "quasi_static")
    assert len(explicit) == len(quasi_static) > 0
    for ex, qs in zip(explicit, quasi_static):
        assert (ex.angle, ex.test) == (qs.angle, qs.test)
        tolerance = max(0.3, 0.05 * abs(ex.displacement))      # mm or deg
        print(f"{ex.angle:4.0f} deg {ex.test:9s} explicit {ex.displacement:8.3f} "
              f"quasi-static {qs.displacement:8.3f} {ex.unit}")
        assert abs(qs.displacement - ex.displacement) <= tolerance, (ex, qs)


def test_laxity_quasi_static_matches_settled_explicit_at_45_degrees(tmp_path):
    # 45 deg posterior drawer: the tibia turns 5.7 deg internally in the last 20 % of the
    # load (quasi-static), the case the shipped explicit run did not follow
    _compare_laxity(tmp_path, {"angles": "45", "tests": "posterior,internal"})


@pytest.mark.slow
def test_laxity_quasi_static_matches_settled_explicit_everywhere(tmp_path):
    _compare_laxity(tmp_path, {})


def _passive_flexion(tmp: Path, stop: float, sets: list[str], name: str) -> dict:
    doc = yaml.safe_load((SCENARIOS / "passive_flexion.yaml").read_text())
    doc["stop_time"] = stop
    if sets == SETTLED:
        doc["step_size"] = EXPLICIT_STEP
    path = tmp / f"{name}.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    out = tmp / f"{name}.h5"
    run_scenario(path, out, sets)
    return read_results(out)


def _compare_passive_flexion(tmp: Path, stop: float, angles: tuple[float, ...]) -> None:
    explicit = _passive_flexion(tmp, stop, SETTLED, "explicit")
    quasi_static = _passive_flexion(tmp, stop, QUASI_STATIC, "quasi_static")
    for angle in angles:
        row = []
        for r in (explicit, quasi_static):
            # at the flexion angle, not the time: a step's prescribed flexion is the input
            # held over it (mid-step), so the runs reach an angle half their steps apart
            flexion = r["knee/tf.flexion"]
            assert np.all(np.diff(flexion) >= 0) and flexion[-1] >= math.radians(angle)
            at = [float(np.interp(math.radians(angle), flexion, r[f"knee/{c}"]))
                  for c in ("tf.internal", "pf.flexion", "tf.anterior")]
            row.append((math.degrees(at[0]), math.degrees(at[1]), 1e3 * at[2]))
        (ie_x, pf_x, ap_x), (ie_q, pf_q, ap_q) = row
        print(f"{angle:4.0f} deg: TF internal {ie_x:.2f} / {ie_q:.2f} deg, PF flexion "
              f"{pf_x:.2f} / {pf_q:.2f} deg, TF anterior {ap_x:.2f} / {ap_q:.2f} mm")
        assert abs(ie_q - ie_x) <= 1.0 and abs(pf_q - pf_x) <= 1.0 and abs(ap_q - ap_x) <= 1.0


def test_passive_flexion_quasi_static_matches_explicit_to_60_degrees(tmp_path):
    _compare_passive_flexion(tmp_path, 4.1, (30.0, 60.0))


@pytest.mark.slow
def test_passive_flexion_quasi_static_matches_explicit_to_120_degrees(tmp_path):
    _compare_passive_flexion(tmp_path, 8.0, (30.0, 60.0, 90.0, 119.0))
