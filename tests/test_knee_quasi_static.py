"""The knee's quasi-static solver (``solver: quasi_static``): each macro step ends at static
equilibrium of the free coordinates, the prescribed ones exactly at their targets, with no
kinetic energy; a step whose inputs did not change evaluates nothing; a saved state
restores the same next step (FMU rollback)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from units.knee.dynamics import COORDINATES, N_Q
from units.knee.equilibrium import CHARACTERISTIC_LENGTH, default_scale
from units.knee.unit import KneeUnit

FLEXION = COORDINATES.index("tf.flexion")


def knee(solver: str) -> KneeUnit:
    unit = KneeUnit({"mass_scaling": 10.0, "solver": solver, "gravity.y": -9.80665})
    unit.u["quadriceps.applied_force"] = 40.0
    unit.u["ankle.tibial_force.x"] = 30.0       # an anterior drawer, as a laxity rig applies
    unit.initialize(0.0)
    return unit


def counted(unit: KneeUnit) -> list[int]:
    calls = [0]
    evaluate = unit.evaluate

    def counting(q, qd):
        calls[0] += 1
        return evaluate(q, qd)
    unit.evaluate = counting
    return calls


@pytest.fixture(scope="module")
def flexed() -> KneeUnit:
    unit = knee("quasi_static")
    for k in range(1, 6):
        unit.u["prescribed.tf.flexion"] = math.radians(4.0 * k)
        unit.step(0.01 * (k - 1), 0.01)
    return unit


def residual(unit: KneeUnit) -> float:
    """max |Q s| over the free coordinates (J), what the tolerance bounds."""
    _, Q = unit.generalized_forces(unit.q)
    return float(np.abs(Q * default_scale(N_Q))[unit.free].max())


def test_each_step_ends_in_equilibrium_at_its_targets(flexed):
    assert flexed.q[FLEXION] == math.radians(20.0)
    assert residual(flexed) <= flexed.p["equilibrium_tolerance"] * CHARACTERISTIC_LENGTH
    assert flexed.y["energy.kinetic"] == 0.0 and flexed.y["tf.flexion"] == flexed.q[FLEXION]
    # the drawer force is carried: the knee moved anterior of where it started unloaded
    assert flexed.y["ligament.total_tension"] > 0.0


def test_a_tighter_tolerance_is_met_too():
    unit = knee("quasi_static")
    unit.p["equilibrium_tolerance"] = 1e-3          # N: 1 mN, 0.05 mN·m
    for k in range(1, 4):
        unit.u["prescribed.tf.flexion"] = math.radians(4.0 * k)
        unit.step(0.01 * (k - 1), 0.01)
        assert residual(unit) <= 1e-3 * CHARACTERISTIC_LENGTH


def test_unchanged_inputs_cost_nothing(flexed):
    calls = counted(flexed)
    q = flexed.q.copy()
    flexed.step(0.05, 0.01)
    flexed.step(0.06, 0.01)
    assert calls[0] == 0 and np.array_equal(flexed.q, q)
    assert flexed.t == pytest.approx(0.07)
    del flexed.evaluate


def test_a_saved_state_restores_the_same_step():
    unit = knee("quasi_static")
    unit.u["prescribed.tf.flexion"] = math.radians(3.0)
    unit.step(0.0, 0.01)
    saved = unit.get_state()
    unit.u["prescribed.tf.flexion"] = math.radians(6.0)
    unit.step(0.01, 0.01)
    first = unit.q.copy()
    unit.set_state(saved)
    unit.u["prescribed.tf.flexion"] = math.radians(6.0)
    unit.step(0.01, 0.01)
    assert np.array_equal(unit.q, first)


def test_quasi_static_is_where_a_settled_explicit_knee_comes_to_rest():
    """Held at 20° under the same loads, the explicit knee rings down (numerical damping) to
    rest; the quasi-static solver goes there directly. Secondary coordinates agree within
    0.3 mm / 0.3° once the explicit one has settled (1.5 s after a 0.5 s ramp)."""
    explicit, static = knee("explicit"), knee("quasi_static")
    static.u["prescribed.tf.flexion"] = math.radians(20.0)
    static.step(0.0, 0.01)
    for k in range(200):                  # to 20° in 0.5 s, then held
        explicit.u["prescribed.tf.flexion"] = math.radians(20.0 * min(1.0, (k + 1) / 50))
        explicit.step(0.01 * k, 0.01)
    assert explicit.y["energy.kinetic_fraction"] < 1e-3          # it has come to rest
    scale = np.where([c.split(".")[1] in ("flexion", "varus", "internal", "rotation", "tilt")
                      for c in COORDINATES], math.degrees(1.0), 1e3)  # deg and mm
    difference = np.abs(explicit.q - static.q) * scale
    assert difference.max() <= 0.3, dict(zip(COORDINATES, difference.round(3)))
