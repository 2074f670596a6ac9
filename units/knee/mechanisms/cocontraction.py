"""Co-contraction: hamstrings and gastrocnemius pulling in proportion to the quadriceps, as
they do when a subject or a rig's operator holds the knee (a candidate cause of a misfit;
off at its default of zero, where it costs and changes nothing).

The forces act along the same wrapped paths as the muscle set's inputs (semimembranosus
and biceps femoris for the hamstrings, the two gastrocnemius heads), split evenly between
the heads of each group, and add to whatever those inputs carry. Reported: with 80 N of
hamstrings under 200 N of quadriceps, anterior tibial translation and the in-situ ACL force
fall at 15-60° of flexion (Li1999); tests/test_knee_cocontraction.py checks the direction
and that each group carries its ratio of the quadriceps force.
"""
from __future__ import annotations

from typing import Any, Mapping

from ...contract import Parameter, Port
from .. import muscles
from ..model import KneeModel
from .base import Context, Evaluation, Mechanism

GROUPS = {"hamstrings": ("SM", "BF"), "gastrocnemius": ("Gmed", "Glat")}
_RANGE = ("kneecosim bound; hamstring co-activation during loaded knee extension is "
          "reported at 10-40 % of the quadriceps' (Li1999 applied 80 N against 200 N)")


class Cocontraction(Mechanism):
    name = "cocontraction"
    citations = ("Li1999",)

    @classmethod
    def parameters(cls, model: KneeModel, structure: Mapping[str, Any]
                   ) -> tuple[Parameter, ...]:
        return tuple(
            Parameter(f"cocontraction.{group}", 0.0, "1", f"{group} force as a fraction of "
                      f"the quadriceps force, split evenly between {' and '.join(heads)} "
                      "and added to their inputs (0: none)", _RANGE, min=0.0, max=1.0)
            for group, heads in GROUPS.items())

    @classmethod
    def outputs(cls, model: KneeModel) -> tuple[Port, ...]:
        return tuple(Port(f"cocontraction.{group}.force", "N", f"{group} force added by "
                          "co-contraction") for group in GROUPS)

    def __init__(self, context: Context) -> None:
        super().__init__(context)
        p = context.p
        paths = {m.name: m for m in context.model.muscles}
        self.ratios = {g: p[f"cocontraction.{g}"] for g in GROUPS}
        self.heads = {g: [h for h in heads if h in paths] for g, heads in GROUPS.items()}
        used = [paths[h] for g in GROUPS for h in self.heads[g] if self.ratios[g] > 0.0]
        self.set = muscles.MuscleSet(used, {"ground": "femur"}) if used else None
        self.force = dict.fromkeys(GROUPS, 0.0)

    def apply(self, ev: Evaluation) -> None:
        if self.set is None:
            return
        poses = ev.poses
        state = self.set.evaluate({"tibia": poses["tibia"], "patella": poses["patella"]},
                                  fixed={"femur": muscles.GROUND},
                                  twists=muscles.twists_from_poses(poses, ev.qd))
        tensions = []
        for group in GROUPS:
            heads = self.heads[group]
            force = self.ratios[group] * ev.quadriceps if heads else 0.0
            self.force[group] = force
            if self.ratios[group] > 0.0:
                tensions += [force / len(heads)] * len(heads)
        for name, (F, M) in self.set.wrenches(state, tensions).items():
            wrench = ev.external[name]
            wrench[0] += F
            wrench[1] += M

    def publish(self, ev: Evaluation, y: dict[str, Any]) -> None:
        for group in GROUPS:
            y[f"cocontraction.{group}.force"] = float(self.force[group])
