"""Passive laxity of the embedded knee (dissertation Ch4 protocol: ±80 N anterior-posterior
≈300 mm below the joint line at a fixed flexion), against cadaver ranges.

Published reference for the intact knee: anterior displacement under an 89 N drawer at
20–30° flexion, 5.7 ± 1.9 mm in normal knees (Daniel D.M. et al. 1985, J Bone Joint Surg Am
67:720–726, KT-1000 arthrometer); ACL section: several millimetres more (the same study:
side-to-side differences ≥ 3 mm in ACL-disrupted knees). PCL section increases posterior
translation at 90° (Gollehon D.L. et al. 1987, J Bone Joint Surg Am 69:233–242).
"""
from __future__ import annotations

import numpy as np
import pytest

from test_knee_unit import knee, run


def drawer(condition: str, angle: float, force: float) -> tuple[float, dict]:
    """Anterior tibial translation (m) caused by ``force`` (N, + anterior, perpendicular to
    the tibial axis at the ankle point), flexion held at ``angle`` degrees, 10 N quadriceps
    tone to keep the patella seated."""
    unit = knee(prescribe="tf.flexion", condition=condition)
    unit.u["quadriceps.applied_force"] = 10.0
    run(unit, 1.0, lambda t: np.deg2rad(angle) * min(1.0, t / 0.6))
    base = unit.y["tf.anterior"]
    anterior_axis = unit._ev.poses["tibia"].R[:, 0]
    for axis, value in zip("xyz", force * anterior_axis):
        unit.u[f"ankle.force.{axis}"] = value
    rows = run(unit, 1.5, t0=1.0)
    return rows[-1]["tf.anterior"] - base, rows[-1]


@pytest.fixture(scope="module")
def at_30() -> dict[str, tuple[float, dict]]:
    return {c: drawer(c, 30.0, 80.0) for c in ("intact", "acl_deficient")}


def test_intact_anterior_translation_in_cadaver_range(at_30):
    translation, row = at_30["intact"]
    assert 1.9e-3 <= translation <= 9.5e-3        # 5.7 ± 2 SD mm (Daniel et al. 1985)
    assert row["ligament.ACLam.force"] + row["ligament.ACLpl.force"] > 20.0  # ACL engaged


def test_acl_deficiency_adds_several_millimetres(at_30):
    """Measured: intact 3.1 mm, ACL-deficient 7.3 mm (+4.1 mm; the dMCL, MCL and ALS take
    over). Side-to-side differences ≥ 3 mm mark ACL disruption (Daniel et al. 1985)."""
    assert at_30["acl_deficient"][0] - at_30["intact"][0] >= 3e-3


def test_pcl_deficiency_increases_posterior_translation_at_90():
    intact, _ = drawer("intact", 90.0, -80.0)
    pcl, row = drawer("pcl_deficient", 90.0, -80.0)
    assert intact < 0.0 and pcl < intact - 5e-4   # measured −2.6 → −3.4 mm
    assert row["ligament.PCLal.force"] == 0.0
