"""The menisci mechanism: nothing at its default strength of zero; switched on, the menisci
share the tibiofemoral load as Walker & Erkman 1975 measured (medial: meniscus and exposed
cartilage about equal; lateral: the meniscus most of it) and, in the ACL-deficient knee,
hold the tibia back under an anterior drawer, so that their loss adds millimetres of
anterior translation (Levy et al. 1982; Allen et al. 2000, 134 N; Seon et al. 2009)."""
from __future__ import annotations

import math

import h5py
import numpy as np
import pytest
from conftest import assert_off_by_default

from units.knee import kinematics
from units.knee.dynamics import N_Q
from units.knee.unit import KneeUnit

ON = {"meniscus.medial": 1.0, "meniscus.lateral": 1.0}
#: Allen2000's anterior tibial load
DRAWER = 134.0


def knee(flexion_deg: float, **parameters) -> KneeUnit:
    """Laxity-rig style: flexion prescribed, 10 N of quadriceps tone to seat the patella."""
    unit = KneeUnit({"solver": "quasi_static", **parameters})
    unit.u["quadriceps.applied_force"] = 10.0
    unit.u["prescribed.tf.flexion"] = math.radians(flexion_deg)
    unit.initialize(0.0)
    return unit


def ramp(unit: KneeUnit, port: str, value: float, steps: int = 4) -> None:
    for k in range(1, steps + 1):
        unit.u[port] = value * k / steps
        unit.step(0.05 * (k - 1), 0.05)


def drawer(flexion_deg: float, **parameters) -> float:
    """Anterior tibial translation (m) under the drawer, ACL-deficient."""
    unit = knee(flexion_deg, condition="acl_deficient", **parameters)
    before = unit.y["tf.anterior"]
    ramp(unit, "ankle.tibial_force.x", DRAWER)
    return unit.y["tf.anterior"] - before


def test_at_zero_it_changes_nothing():
    with_ = assert_off_by_default("menisci", {"quadriceps.applied_force": 200.0})
    assert not with_.mechanism("menisci").pairs            # nothing built, nothing evaluated
    assert with_.y["meniscus.medial.force"] == with_.y["meniscus.lateral.area"] == 0.0


def test_the_neutral_pose_just_touches_the_wedges():
    """The wedges follow the femur where they would reach into it: at the neutral pose the
    deepest face is within the field's interpolation error, not millimetres in."""
    unit = knee(0.0, **ON)
    m = unit.mechanism("menisci")
    neutral = np.zeros(N_Q)
    for child, sl, coordinates in (("tibia", slice(0, 6), kinematics.tf_coordinates),
                                   ("patella", slice(6, 12), kinematics.pf_coordinates)):
        T = np.asarray(unit.model.neutral[child])
        neutral[sl] = coordinates(np.eye(3), np.zeros(3), T[:3, :3], T[:3, 3], "right")
    unit.evaluate(neutral, np.zeros(N_Q))
    depths = {side: r.max_depth for side, r in m.results.items()}
    print("neutral depth (mm):", {s: round(d * 1e3, 3) for s, d in depths.items()})
    assert set(depths) == {"medial", "lateral"}
    assert all(d < 0.1e-3 for d in depths.values())


def test_the_menisci_share_the_load_in_extension():
    """1000 N axial at full extension (Walker1975 loaded up to 150 kg). Measured: medial
    meniscus 40 % of its compartment's load, lateral 68 %, both 53 % of the TF load."""
    unit = knee(0.0, **ON)
    ramp(unit, "ankle.tibial_force.y", 1000.0)
    share = {}
    for side in ("medial", "lateral"):
        meniscus = unit.y[f"meniscus.{side}.force"]
        cartilage = unit.y[f"contact.tf_{side}.force"]
        share[side] = meniscus / (meniscus + cartilage)
        print(f"{side}: meniscus {meniscus:.0f} N, cartilage {cartilage:.0f} N, share "
              f"{share[side]:.2f}, area {unit.y[f'meniscus.{side}.area'] * 1e6:.0f} mm2")
    # medial "shared approximately equally", lateral "most of the load" (Walker1975)
    assert 0.3 <= share["medial"] <= 0.7
    assert 0.5 <= share["lateral"] <= 0.9
    assert share["lateral"] > share["medial"]


@pytest.fixture(scope="module")
def meniscectomy() -> dict[float, tuple[float, float]]:
    return {angle: (drawer(angle), drawer(angle, **ON)) for angle in (30.0, 90.0)}


@pytest.mark.parametrize("angle", [30.0, 90.0])
def test_their_loss_adds_anterior_translation_without_the_acl(meniscectomy, angle):
    """Medial meniscectomy in the ACL-deficient knee adds anterior translation under an
    anterior load (Levy1982; Allen2000 at 134 N; Seon2009 at 130 N): a few millimetres,
    ≈ 1-8 mm over the three studies' flexion angles (the band is ours, not a table of
    theirs). Measured: 30 deg 9.65 -> 3.67 mm (+6.0), 90 deg 4.00 -> 1.17 mm (+2.8)."""
    off, on = meniscectomy[angle]
    print(f"{angle:.0f} deg, ACL-deficient, {DRAWER:.0f} N: without menisci "
          f"{off * 1e3:.2f} mm, with {on * 1e3:.2f} mm, added {(off - on) * 1e3:.2f} mm")
    assert on > 0.0
    assert 1e-3 <= off - on <= 8e-3


@pytest.mark.xfail(strict=True, reason="the model's meniscectomy effect is larger at 30 deg "
                   "than at 90 deg: its ACL-deficient knee is stiff at 90 deg (4.0 mm against "
                   "9.7 at 30) and the fixed wedge engages the posterior horn at low flexion "
                   "already, where a real meniscus slides back with the condyle")
def test_their_loss_matters_more_in_flexion(meniscectomy):
    """Seon2009: the added translation is larger at high flexion (≥ 60 deg) than at low."""
    added = {a: off - on for a, (off, on) in meniscectomy.items()}
    assert added[90.0] > added[30.0]


def test_an_explicit_run_with_menisci_stays_finite():
    unit = KneeUnit({"mass_scaling": 10.0, "prescribe": "tf.flexion", **ON})
    unit.u["quadriceps.applied_force"] = 10.0
    unit.initialize(0.0)
    m = unit.mechanism("menisci")
    deepest = 0.0
    for n in range(20):
        unit.u["prescribed.tf.flexion"] = math.radians(10.0) * (n + 1) / 20
        unit.step(0.01 * n, 0.01)
        deepest = max(deepest, *(r.max_depth for r in m.results.values()))
    print(f"explicit 0.2 s: depth ≤ {deepest * 1e3:.2f} mm, medial "
          f"{unit.y['meniscus.medial.force']:.1f} N, lateral "
          f"{unit.y['meniscus.lateral.force']:.1f} N")
    assert np.all(np.isfinite(unit.q)) and np.all(np.isfinite(unit.qd))
    assert deepest < min(cm.through_depth for cm in m.pairs.values())
    assert unit.y["meniscus.medial.force"] + unit.y["meniscus.lateral.force"] > 0.0


def test_a_strong_lateral_meniscus_solves_through_the_laxity_tests_at_15_deg(tmp_path):
    """Measured: at 0.756 the lateral meniscus pressed a face behind the femoral cartilage's
    rim, whose force jumped by 0.42 N in a 2 um slide, and the quasi-static knee stalled on
    the jump at 0.13 N under the valgus hold (t = 16.05 s). The force now fades there
    (``contact``), and the whole test sequence solves."""
    from orchestrator.run import build_execution
    from orchestrator.scenario import find_scenario, load_scenario
    scenario = load_scenario(find_scenario("laxity"), [
        "rig.angles=15", "rig.settle_time=2.0", "rig.hold_time=1.5",
        "knee.solver=quasi_static", "knee.meniscus.lateral=0.756498"])
    scenario.stop_time = 18.0
    scenario.record = [("knee", "meniscus.lateral.force")]
    for spec in scenario.instances.values():
        if spec.unit is not None:
            spec.backend = "inprocess"
    execution, _ = build_execution(scenario, tmp_path / "run.h5")
    execution.run()
    with h5py.File(tmp_path / "run.h5", "r") as f:
        lateral = f["knee/meniscus.lateral.force"][()]
        assert f["time"][-1] == pytest.approx(18.0)
    assert lateral.max() > 10.0             # the meniscus carried load throughout the tests
