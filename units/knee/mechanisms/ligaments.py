"""The ligament set: tension-only Blankevoort fibres (OpenSim-JAM's
``Blankevoort1991Ligament``) from the geometry, with a parameter set's properties, the
attachment offsets of a calibration and a resection condition; the patellar tendon is one
of its bundles, so the tendon's outputs are published here."""
from __future__ import annotations

from typing import Any, Mapping

import numpy as np

from ...contract import Parameter, Port
from .. import kinematics, ligament_kernel, ligaments, parameter_sets
from ..model import KneeModel
from .base import Context, Evaluation, Mechanism
from .ligament_properties import NOT_SPRUNG, offset_parameters, sprung_bundles, \
    with_offsets, with_properties

_BODIES = ("femur", "tibia", "patella")       # fibre-end body index: 0 femur (fixed)
_DEFAULT_SET = "Lenhart2015"


class Blankevoort1991Ligaments(Mechanism):
    name = "ligaments"
    citations = ("Blankevoort1991", "Spoor1980")
    state = ("moment_arm",)

    @classmethod
    def parameters(cls, model: KneeModel, structure: Mapping[str, Any]
                   ) -> tuple[Parameter, ...]:
        bundles = sprung_bundles(model)
        set_name = structure.get("ligament_set", _DEFAULT_SET)
        return (Parameter("condition", "intact", "1", "ligament condition: which cruciate "
                          "bundles are resected", "Ali2017, Ch3 (ACL, ACL+PCL resection)",
                          choices=ligaments.CONDITIONS),
                ) + tuple(p for p in parameter_sets.parameters(set_name)
                          if p.name.split(".")[1] in bundles) + offset_parameters(bundles)

    @classmethod
    def references(cls, structure: Mapping[str, Any]) -> tuple[str, ...]:
        return cls.citations + tuple(parameter_sets.get(
            structure.get("ligament_set", _DEFAULT_SET)).CITATIONS)

    @classmethod
    def outputs(cls, model: KneeModel) -> tuple[Port, ...]:
        return (
            Port("patellar_tendon.force", "N", "total patellar tendon tension"),
            Port("patellar_tendon.angle", "rad", "sagittal angle of the patellar tendon to the "
                 "tibial axis, + inclined anteriorly (Ali2017 Ch3.4.4, Ch5.3.3)"),
            Port("patellar_tendon.moment_arm", "m", "patellar tendon moment arm about the TF "
                 "helical axis (Spoor1980) of the last macro step, + extending"),
            Port("patellar_force_ratio", "1", "patellar tendon force / quadriceps force"),
        ) + tuple(Port(f"ligament.{b}.force", "N", f"{b} tension")
                  for b in sprung_bundles(model)) + (
            Port("ligament.total_tension", "N", "sum of the TF ligament tensions"),
            Port("ligament.ap_shear", "N", "anterior component, in tibial axes, of the TF "
                 "ligament force on the tibia"))

    def __init__(self, context: Context) -> None:
        super().__init__(context)
        km, p = context.model, context.p
        self.side = km.side
        self.bundle_names = sprung_bundles(km)
        sprung = with_offsets([f for f in km.fibers if f.bundle not in NOT_SPRUNG], p,
                              km.neutral)
        fibers = ligaments.apply_condition(with_properties(
            sprung, context.structure.get("ligament_set", _DEFAULT_SET), p), p["condition"])
        self.fibers = ligaments.FiberSet(fibers) if fibers else None
        self.moment_arm = float("nan")
        self.f_org = np.array([f.origin for f in fibers]).reshape(-1, 3)
        self.f_ins = np.array([f.insertion for f in fibers]).reshape(-1, 3)
        self.f_org_body = np.array([_BODIES.index(f.origin_body) for f in fibers], int)
        self.f_ins_body = np.array([_BODIES.index(f.insertion_body) for f in fibers], int)
        self.f_tf = np.array([f.bundle in ligaments.TF_BUNDLES for f in fibers], bool)
        self.f_pt = np.array([f.bundle == "patellar_tendon" for f in fibers], bool)
        self.f_tib_tf = (self.f_ins_body == 1) & self.f_tf
        # what the compiled loop reads and writes (ligament_kernel), allocated once
        self._R = np.stack([np.eye(3)] * 3)
        self._o, self._w, self._v = np.zeros((3, 3)), np.zeros((3, 3)), np.zeros((3, 3))
        self._wrench, self._totals = np.zeros((3, 2, 3)), np.zeros(ligament_kernel.N_TOTALS)
        self._constants = self.fibers.law_constants() if self.fibers is not None else ()

    def apply(self, ev: Evaluation) -> None:
        if self.fibers is None:
            return
        qd = ev.qd
        tp, pp = ev.poses["tibia"], ev.poses["patella"]
        R, o, w, v = self._R, self._o, self._w, self._v
        R[1], R[2], o[1], o[2] = tp.R, pp.R, tp.o, pp.o
        w[1], w[2], v[1], v[2] = tp.Jw @ qd, pp.Jw @ qd, tp.Jv @ qd, pp.Jv @ qd
        fs = self.fibers
        n = len(fs)
        ro, ri, u = np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3))
        length, force, k_fib = np.empty(n), np.empty(n), np.empty(n)
        wrench, totals = self._wrench, self._totals
        ligament_kernel.fiber_loads(
            R, o, w, v, self.f_org, self.f_ins, self.f_org_body, self.f_ins_body,
            *self._constants, ro, ri, u, length, force, k_fib, wrench, totals)
        ev.fiber_force, ev.fiber_u = force, u
        ev.internal += float(totals[ligament_kernel.ENERGY])
        for b, name in ((1, "tibia"), (2, "patella")):
            body = ev.wrench[name]
            body[0] += wrench[b, 0]
            body[1] += wrench[b, 1]
            ev.stiffness[name] += float(totals[ligament_kernel.STIFFNESS + b])
        if ev.K is not None:
            ev.K += self._stiffness(ev, ro, ri, u, force, length, k_fib)
        F_tib = -(force[self.f_tib_tf] @ u[self.f_tib_tf])
        ev.ap_shear = float(F_tib @ tp.R[:, 0])
        ev.ligament_total = float(np.sum(force[self.f_tf]))

    def _stiffness(self, ev: Evaluation, ro: np.ndarray, ri: np.ndarray, u: np.ndarray,
                   force: np.ndarray, length: np.ndarray, k_fib: np.ndarray) -> np.ndarray:
        """−∂Q/∂q of the fibres as straight springs between body points: Dᵀ K_f D with
        D = ∂(insertion − origin)/∂q and K_f = k u uᵀ + (F/L)(I − u uᵀ) (axial stiffness
        plus the string's lateral one); the change of the lever arms with the bodies'
        rotation is left out (the quasi-static solver's secant updates carry it)."""
        tp, pp = ev.poses["tibia"], ev.poses["patella"]
        zero = np.zeros((3, tp.Jv.shape[1]))
        Jv = np.stack([zero, tp.Jv, pp.Jv])
        Jw = np.stack([zero, tp.Jw, pp.Jw])
        ob, ib = self.f_org_body, self.f_ins_body

        def point(body: np.ndarray, r: np.ndarray) -> np.ndarray:
            """(n, 3, 12) ground velocity of each attachment per coordinate rate."""
            w0, w1, w2 = Jw[body, 0], Jw[body, 1], Jw[body, 2]
            r0, r1, r2 = r[:, 0, None], r[:, 1, None], r[:, 2, None]
            return Jv[body] - np.stack([r1 * w2 - r2 * w1, r2 * w0 - r0 * w2,
                                        r0 * w1 - r1 * w0], axis=1)

        D = point(ib, ri) - point(ob, ro)
        uu = u[:, :, None] * u[:, None, :]
        lateral = force / length
        Kf = (k_fib - lateral)[:, None, None] * uu + lateral[:, None, None] * np.eye(3)
        n = D.shape[0]
        return D.reshape(3 * n, -1).T @ (Kf @ D).reshape(3 * n, -1)

    def end_step(self, before: Mapping[str, Any], ev: Evaluation) -> None:
        """The tendon's moment arm about the helical axis of the tibia's motion in the step
        (Spoor1980): kept from the last step when the tibia did not rotate."""
        after = ev.poses["tibia"]
        R, v = kinematics.displacement(before["tibia"].R, before["tibia"].o, after.R, after.o)
        try:
            n, theta, s = kinematics.helical_axis(R, v, min_angle=1e-5)
        except ValueError:
            return
        if self.fibers is None or not np.any(self.f_pt):
            return
        xi = after.point(self.f_ins[self.f_pt].mean(axis=0))
        pat = ev.poses["patella"]
        xo = pat.point(self.f_org[self.f_pt].mean(axis=0)) if np.all(
            self.f_org_body[self.f_pt] == 2) else xi
        # Orient the axis along flexion (about −z of the femur for either direction of
        # motion in the step); a pull that extends the knee then has a negative moment about
        # it, reported positive (the literature's convention).
        flexion_axis = n if n[2] <= 0.0 else -n
        self.moment_arm = -kinematics.patellar_tendon_moment_arm(xi, xo - xi, flexion_axis, s)

    def publish(self, ev: Evaluation, y: dict[str, Any]) -> None:
        pt = 0.0
        if self.fibers is not None:
            forces = self.fibers.bundle_forces(ev.fiber_force)
            for b in self.bundle_names:
                y[f"ligament.{b}.force"] = float(forces.get(b, 0.0))
            pt = float(forces.get("patellar_tendon", 0.0))
            y["ligament.total_tension"] = ev.ligament_total
            y["ligament.ap_shear"] = ev.ap_shear
        y["patellar_tendon.force"] = pt
        y["patellar_tendon.moment_arm"] = float(self.moment_arm)
        if self.fibers is not None and np.any(self.f_pt):
            tib, pat = ev.poses["tibia"], ev.poses["patella"]
            ins = tib.point(self.f_ins[self.f_pt].mean(axis=0))
            org = pat.point(self.f_org[self.f_pt].mean(axis=0))
            y["patellar_tendon.angle"] = float(kinematics.patellar_tendon_angle(
                org, ins, tib.R, self.side))
        q_force = ev.quadriceps
        y["patellar_force_ratio"] = pt / q_force if q_force > 1e-9 else 0.0
