"""The thigh-calf contact mechanism: nothing at its default scale of zero; switched on, a
force on the calf past 130° of flexion that follows Zelle et al. 2009's fit of Zelle et al.
2007's measurements, perpendicular to the shank at their lever arm, which extends the knee:
the quadriceps force that balances a flexion load falls and the TF contact force with it
(Zelle 2009: 4.89 to 2.90 body weights at 155°)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from units.knee import mechanisms
from units.knee.mechanisms import Evaluation, thigh_calf
from units.knee.unit import KneeUnit

DEFAULTS = {p.name: p.default for p in KneeUnit.declare().parameters}
WEIGHT = DEFAULTS["thigh_calf.body_weight"]


def zelle_force(flexion_deg: float) -> float:
    """Zelle 2009 eq. 1: the thigh-calf force (fraction of body weight) in squatting."""
    return (4.7133e-2 * flexion_deg**2 - 12.256 * flexion_deg + 798.68) / 100.0


def zelle_lever_arm(flexion_deg: float) -> float:
    """Zelle 2009 eq. 2: the lever arm (m) of the thigh-calf force about the knee."""
    return (6.9596e-6 * flexion_deg**3 - 2.8729e-3 * flexion_deg**2 + 0.39584 * flexion_deg
            - 18.088)


def flexed(flexion_deg: float, mechanism_names=None, **parameters) -> KneeUnit:
    """A quasi-static knee under 400 N of quadriceps, flexed from 30° in 10° steps (it
    cannot start in deep flexion: from the neutral pose the condyles pass through)."""
    structure = {} if mechanism_names is None else {"mechanisms": mechanism_names}
    unit = KneeUnit({"solver": "quasi_static", **parameters}, structure)
    unit.u["quadriceps.applied_force"] = 400.0
    unit.u["prescribed.tf.flexion"] = math.radians(30.0)
    unit.initialize(0.0)
    for deg in [*range(40, int(flexion_deg), 10), flexion_deg]:
        solve(unit, prescribed_tf_flexion=math.radians(deg))
    return unit


def solve(unit: KneeUnit, **inputs: float) -> float:
    """One quasi-static step under ``inputs`` (dots as underscores); the flexion reaction
    (N·m, + flexing) that holds the prescribed flexion."""
    for name, value in inputs.items():
        unit.u[{"quadriceps_applied_force": "quadriceps.applied_force",
                "ankle_tibial_moment_z": "ankle.tibial_moment.z",
                "prescribed_tf_flexion": "prescribed.tf.flexion"}[name]] = value
    unit.step(unit.t, 0.1)
    return float(unit._ev.Q[0])


def balanced(unit: KneeUnit, flexion_moment: float) -> tuple[float, float]:
    """The quadriceps force that holds ``flexion_moment`` (N·m at the ankle, tibial axes)
    with no reaction left at the prescribed flexion, the load raised in steps; and the
    extensor lever arm dQ/dF it found (m)."""
    force, reaction = 400.0, float(unit._ev.Q[0])
    arm = (reaction - solve(unit, quadriceps_applied_force=800.0)) / 400.0
    force, reaction = 800.0, float(unit._ev.Q[0])
    for k in range(1, 7):
        moment = flexion_moment * k / 6
        force = 800.0 + (reaction + moment) / arm
        r = solve(unit, quadriceps_applied_force=force, ankle_tibial_moment_z=-moment)
    for _ in range(3):
        force += r / arm
        r = solve(unit, quadriceps_applied_force=force)
    assert abs(r) < 0.05
    return force, arm


def tf_force(unit: KneeUnit) -> float:
    return unit.y["contact.tf_medial.force"] + unit.y["contact.tf_lateral.force"]


def test_at_zero_it_changes_nothing(monkeypatch):
    def evaluated(*args, **kwargs):
        raise AssertionError("the thigh-calf law was evaluated at scale 0")
    monkeypatch.setattr(thigh_calf, "contact_force", evaluated)
    monkeypatch.setattr(thigh_calf.ThighCalfContact, "load", evaluated)
    without = flexed(140.0, [m for m in mechanisms.DEFAULT if m != "thigh_calf_contact"])
    with_ = flexed(140.0)
    assert np.array_equal(without.q, with_.q)
    q = with_.q.copy()
    q[4] += 1e-3
    assert np.array_equal(without.generalized_forces(q)[1], with_.generalized_forces(q)[1])
    assert with_.y["thigh_calf.force"] == 0.0 and with_.y["thigh_calf.moment"] == 0.0


def test_force_law_follows_zelle():
    law = [DEFAULTS[f"thigh_calf.{k}"] for k in ("onset", "force_150", "exponent")]
    force = {deg: thigh_calf.contact_force(math.radians(deg), 1.0, WEIGHT, *law) / WEIGHT
             for deg in (120, 129.9, 130, 135, 140, 145, 150, 155)}
    print("force (BW): " + ", ".join(f"{d}°: {f:.3f} (Zelle {zelle_force(d):.3f})"
                                     for d, f in force.items()))
    # Zelle 2007: no contact below 130°; eq. 1's minimum, 1.9 % BW, lies at 130.0°
    assert force[120] == force[129.9] == force[130] == 0.0
    for deg in (135, 140, 145, 150, 155):
        assert force[deg] == pytest.approx(zelle_force(deg), abs=0.02)
    # Zelle 2007: the subjects' maxima averaged 34.2 % BW at 151.8° in squatting, above
    # the mean curve there (each subject peaks at their own maximum flexion)
    assert 0.15 < force[150] < 0.342


def test_force_acts_on_the_calf_perpendicular_to_the_shank_at_zelles_lever_arm():
    unit = flexed(150.0, **{"thigh_calf.scale": 1.0})
    mechanism = unit.mechanism("thigh_calf_contact")
    poses = unit.mb.poses(unit.q)
    ev = Evaluation(poses, unit.q, np.zeros(12), unit.mb.mass_matrix(poses), unit.u)
    mechanism.apply(ev)
    F, M = ev.external["tibia"]
    R, o = poses["tibia"].R, poses["tibia"].o
    force = unit.y["thigh_calf.force"]
    local = R.T @ F
    moment = R.T @ (M + np.cross(o - unit.mb.fo, F))     # about the flexion axis' centre
    Q = unit.contributions(unit.q)["thigh_calf_contact"]
    print(f"150°: force {force:.1f} N = {force / WEIGHT:.3f} BW, tibial frame {local}; "
          f"moment about the flexion axis {moment} N·m (lever arm "
          f"{moment[2] / force * 1e3:.1f} mm, Zelle {zelle_lever_arm(150) * 1e3:.1f} mm); "
          f"centre of force {unit.y['thigh_calf.distance'] * 1e3:.1f} mm below the tibial "
          f"origin; flexion generalized force {Q[0]:.2f} N·m")
    assert force == pytest.approx(0.208 * WEIGHT)
    # perpendicular to the shank, pushing the calf away from the thigh (tibial +x)
    assert np.allclose(local, [force, 0.0, 0.0], atol=1e-9 * force)
    # an extension moment (+z, right knee) at Zelle's lever arm at 150°
    assert moment[2] / force == pytest.approx(zelle_lever_arm(150.0), abs=2e-3)
    assert abs(Q[0] + moment[2]) < 0.05 * moment[2]
    # below the joint line on the calf: the flexion axis lies ~2 cm above the plateau
    assert 0.09 < unit.y["thigh_calf.distance"] < zelle_lever_arm(150.0)


def test_it_unloads_the_extensors_and_the_tf_joint():
    load = 20.0                                  # N·m, flexing, at the ankle
    alone = flexed(145.0)
    on = flexed(145.0, **{"thigh_calf.scale": 1.0})
    (f_alone, arm), (f_on, _) = balanced(alone, load), balanced(on, load)
    tf = [tf_force(u) for u in (alone, on)]
    moment = on.y["thigh_calf.moment"]
    per_moment = (tf[0] - tf[1]) / moment
    # Zelle 2009 at 155°: 4.89 -> 2.90 BW under 31.4 % BW at 0.163 m (eq. 1 and 2)
    zelle = (4.89 - 2.90) / (zelle_force(155) * zelle_lever_arm(155))
    print(f"145°, {load} N·m flexion load: quadriceps {f_alone:.0f} -> {f_on:.0f} N "
          f"(thigh-calf {on.y['thigh_calf.force']:.1f} N, {moment:.2f} N·m; expected drop "
          f"{moment / arm:.0f} N at the extensors' {arm * 1e3:.1f} mm); TF {tf[0]:.0f} -> "
          f"{tf[1]:.0f} N ({(tf[1] / tf[0] - 1) * 100:.0f} %), {per_moment:.1f} N per N·m of "
          f"thigh-calf moment (Zelle 2009: {zelle:.1f})")
    assert f_alone - f_on == pytest.approx(moment / arm, rel=0.05)
    assert tf[1] < tf[0]
    assert zelle / 2 < per_moment < 2 * zelle


def test_below_the_onset_it_does_nothing():
    units = [flexed(120.0, **{"thigh_calf.scale": s}) for s in (0.0, 1.0)]
    for unit in units:
        solve(unit, quadriceps_applied_force=600.0, ankle_tibial_moment_z=-8.0)
    assert np.array_equal(units[0].q, units[1].q)
    assert units[1].y["thigh_calf.force"] == 0.0


def test_an_explicit_run_with_it_on_stays_finite():
    parameters = {"thigh_calf.scale": 1.0}
    settled = flexed(140.0, **parameters)
    unit = KneeUnit({"solver": "explicit", **parameters})
    unit.u["quadriceps.applied_force"] = 400.0
    unit.u["prescribed.tf.flexion"] = math.radians(30.0)
    unit.initialize(0.0)
    # explicit dynamics from the quasi-static equilibrium at 140° (a master's rollback)
    unit.set_state(settled.get_state())
    forces = []
    for k in range(1, 6):
        unit.u["prescribed.tf.flexion"] = math.radians(140.0 + 0.2 * k)
        unit.step(unit.t, 1e-3)
        forces.append(unit.y["thigh_calf.force"])
    print(f"explicit 140 -> 141°: thigh-calf force {forces[0]:.1f} -> {forces[-1]:.1f} N, "
          f"kinetic energy {unit.y['energy.kinetic']:.3f} J")
    assert np.all(np.isfinite(unit.q)) and np.all(np.isfinite(unit.qd))
    assert 0.0 < forces[0] < forces[-1]
