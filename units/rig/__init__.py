"""Rig units: what a test rig applies to the knee unit.

The stiff mechanics (bones, contact, ligaments) stay inside the knee unit; a rig computes the
loads at the knee's ankle point (ground = femur axes, or tibial axes for follower loads),
the muscle forces it hangs on tendons, and the coordinates it prescribes, from its
parameters and its time schedule. Every rig speaks the knee unit's input names, so one rig
replaces another in a scenario by changing ``unit:`` and its connections.
"""
