"""Self time per piece of one KneeUnit sub-step, for ``knee_passive_flexion.py``: timing
wrappers monkeypatched onto what ``KneeUnit.evaluate`` and ``step`` call, and the table they
add up to. Nothing in the repository is modified: ``Timers.restore`` removes the wrappers."""
from __future__ import annotations

import functools
import time
from collections import defaultdict
from typing import Any, Callable

from _common import median, table


class Timers:
    """Self time per label of wrapped functions (time in wrapped callees is theirs), so
    the labels add up to the time of the outermost wrapped calls."""

    def __init__(self) -> None:
        self.self_time: dict[str, float] = defaultdict(float)
        self.calls: dict[str, int] = defaultdict(int)
        self._stack: list[list] = []          # [label, start, time in wrapped children]
        self._undo: list[tuple[Any, str, Any]] = []
        self.missing: list[str] = []

    def wrap(self, owner: Any, attr: str, label: str | Callable[[tuple, str | None], str]
             ) -> None:
        original = (owner.__dict__.get(attr) if isinstance(owner, type)
                    else getattr(owner, attr, None))
        if original is None:          # the unit changed shape: say so rather than fail
            self.missing.append(f"{getattr(owner, '__name__', owner)}.{attr}")
            return
        stack, self_time, calls = self._stack, self.self_time, self.calls
        clock = time.perf_counter

        @functools.wraps(original)
        def timed(*args, **kwargs):
            parent = stack[-1][0] if stack else None
            name = label if isinstance(label, str) else label(args, parent)
            frame = [name, clock(), 0.0]
            stack.append(frame)
            try:
                return original(*args, **kwargs)
            finally:
                elapsed = clock() - frame[1]
                stack.pop()
                self_time[name] += elapsed - frame[2]
                calls[name] += 1
                if stack:
                    stack[-1][2] += elapsed

        self._undo.append((owner, attr, original))
        setattr(owner, attr, timed)

    def restore(self) -> None:
        for owner, attr, original in reversed(self._undo):
            setattr(owner, attr, original)
        self._undo.clear()

    def reset(self) -> None:
        self.self_time.clear()
        self.calls.clear()


def wrapper_cost() -> float:
    """Seconds one wrapper adds to a call (measured on a no-op)."""
    class Box:
        @staticmethod
        def f():
            return None
    plain = Box.f
    t = Timers()
    t.wrap(Box, "f", "noop")
    wrapped = Box.f
    n = 100_000
    best = []
    for fn in (plain, wrapped):
        runs = []
        for _ in range(5):
            start = time.perf_counter()
            for _ in range(n):
                fn()
            runs.append((time.perf_counter() - start) / n)
        best.append(median(runs))
    t.restore()
    return max(0.0, best[1] - best[0])


def install_breakdown(timers: Timers) -> None:
    from units.knee import dynamics, ligaments, muscles
    from units.knee import unit as ku
    from units.knee.contact import ContactModel
    from units.knee.distance_field import DistanceField
    from units.knee.mechanisms import muscles as muscle_set
    from units.knee.mechanisms.ligaments import Blankevoort1991Ligaments

    def macro(default: str) -> Callable[[tuple, str | None], str]:
        """Inside a per-macro-step call, a callee counts as that call."""
        return lambda args, parent: (parent if parent and parent.startswith("macro:")
                                     else default)

    def in_contact(default: str) -> Callable[[tuple, str | None], str]:
        return lambda args, parent: (f"{parent} | {default}" if parent
                                     and parent.startswith("contact:") else default)

    timers.wrap(ContactModel, "evaluate", lambda a, p: f"contact: {a[0].pair.name}")
    timers.wrap(DistanceField, "distance", in_contact("SDF distance, all faces"))
    timers.wrap(DistanceField, "gradient", in_contact("SDF gradient, faces inside"))
    timers.wrap(ContactModel, "pressure_law", in_contact("pressure law"))
    timers.wrap(ku.KneeUnit, "_attachments", "ligaments: attachment points")
    for name in ("forces", "energy", "stiffness"):
        timers.wrap(ligaments.FiberSet, name, f"ligaments: FiberSet.{name}")
    timers.wrap(muscles.MuscleSet, "evaluate", "muscles: MuscleSet.evaluate (paths, wrapping)")
    timers.wrap(muscles.MuscleSet, "wrenches", "muscles: MuscleSet.wrenches")
    timers.wrap(muscles, "twists_from_poses", "muscles: twists, tensions, quadriceps length")
    timers.wrap(muscles, "quadriceps_length", "muscles: twists, tensions, quadriceps length")
    timers.wrap(muscle_set.MuscleSet, "apply", "muscles: twists, tensions, quadriceps length")
    timers.wrap(dynamics.Multibody, "poses", lambda a, p: (
        p if p and (p.startswith("macro:") or p.startswith("dynamics: generalized"))
        else "kinematics: Multibody.poses (pose + Jacobians)"))
    timers.wrap(dynamics.Multibody, "mass_matrix", macro("dynamics: mass matrix"))
    timers.wrap(dynamics.Multibody, "generalized_forces",
                macro("dynamics: generalized forces (incl. J̇q̇ by finite difference)"))
    timers.wrap(dynamics.Multibody, "kinetic_energy", macro("macro: kinetic energy check"))
    timers.wrap(ku, "project", "dynamics: projections Q_external, Q_internal")
    timers.wrap(ku, "_gravity_q", "dynamics: projections Q_external, Q_internal")
    timers.wrap(ku, "accelerations", "integration: solve M q̈ = Q (free coordinates)")
    timers.wrap(ku.KneeUnit, "evaluate", "evaluate inline: wrench sums")
    timers.wrap(ku.KneeUnit, "step", "integration: symplectic Euler, work, bookkeeping")
    timers.wrap(ku.KneeUnit, "_stable_step", "macro: stable step estimate")
    timers.wrap(Blankevoort1991Ligaments, "end_step", "macro: moment arm, helical axis")
    timers.wrap(ku.KneeUnit, "_publish", "macro: publish outputs")


GROUPS = (("contact", ("contact:",)), ("ligaments", ("ligaments:",)),
          ("muscles", ("muscles:",)), ("kinematics + dynamics", ("kinematics:", "dynamics:")),
          ("evaluate inline", ("evaluate inline",)), ("integration", ("integration:",)),
          ("once per macro step", ("macro:",)))


def breakdown_table(timers: Timers, substeps: int, wall: float, per_call: float) -> str:
    st = timers.self_time
    total = sum(st.values())
    rows = []
    for group, prefixes in GROUPS:
        labels = sorted(k for k in st if k.startswith(prefixes))
        g = sum(st[k] for k in labels)
        rows.append([f"**{group}**", f"{g / substeps * 1e6:.0f}", f"{100 * g / total:.1f}", ""])
        if group == "contact":
            pairs = sorted({k.split(" | ")[0] for k in labels})
            for pair in pairs:
                t = sum(st[k] for k in labels if k.split(" | ")[0] == pair)
                rows.append([f"  {pair} (inclusive)", f"{t / substeps * 1e6:.0f}",
                             f"{100 * t / total:.1f}", ""])
            parts = defaultdict(float)
            for k in labels:
                parts[k.split(" | ")[1] if " | " in k else "evaluate, numpy per-face work"] += st[k]
            for part, t in sorted(parts.items(), key=lambda kv: -kv[1]):
                rows.append([f"    all pairs: {part}", f"{t / substeps * 1e6:.0f}",
                             f"{100 * t / total:.1f}", ""])
            continue
        for k in labels:
            if len(labels) > 1 or k != group:
                rows.append([f"  {k.split(': ', 1)[-1]}", f"{st[k] / substeps * 1e6:.1f}",
                             f"{100 * st[k] / total:.1f}", f"{timers.calls[k] / substeps:.2f}"])
    calls = sum(timers.calls.values())
    rows.append(["**total (wrapped)**", f"{total / substeps * 1e6:.0f}", "100.0",
                 f"{calls / substeps:.1f}"])
    rows.append(["wall of the stepping loop", f"{wall / substeps * 1e6:.0f}", "", ""])
    rows.append([f"of which wrapper overhead (est. {per_call * 1e9:.0f} ns/call)",
                 f"{calls * per_call / substeps * 1e6:.1f}", "", ""])
    return table(["piece", "µs per sub-step", "% of total", "calls per sub-step"], rows)
