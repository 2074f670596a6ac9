"""Rig units: what a test rig applies to the knee unit.

The stiff mechanics (bones, contact, ligaments) stay inside the knee unit; a rig computes the
loads at the knee's ankle point (ground = femur axes, or tibial axes for follower loads),
the muscle forces it hangs on tendons, and the coordinates it prescribes, from its
parameters and its time schedule. Every rig speaks the knee unit's input names, so one rig
replaces another in a scenario by changing ``unit:`` and its connections.
"""


def quadriceps_feedforward(ankle: tuple[float, ...] | list[float],
                           force: tuple[float, ...] | list[float], lever: float) -> float:
    """Quadriceps force (N) that balances the flexion moment of ``force`` (N, femur axes)
    at the ankle point ``ankle`` (m, femur axes) about the femoral flexion axis, with an
    effective quadriceps moment arm ``lever`` (m). Flexion turns the tibia about −z, so a
    negative z moment flexes; an extending load needs no quadriceps."""
    moment_z = ankle[0] * force[1] - ankle[1] * force[0]
    return max(0.0, -moment_z) / lever
