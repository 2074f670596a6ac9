"""The articular contact set: one elastic-foundation pair per ``ContactPair`` of the
geometry (TF medial, TF lateral, PF), OpenSim-JAM's ``Smith2018ArticularContactForce``."""
from __future__ import annotations

import hashlib
from dataclasses import replace
from typing import Any, Mapping

import numpy as np

from ...cache import user_cache
from ...contract import Parameter, Port, UnitFailure
from ..contact import ContactModel
from ..dynamics import COORDINATES
from ..model import KneeModel
from .base import Context, Evaluation, Mechanism

_DISS = "Ali2017"
#: The depth a neutral pose may keep when the unit backs it off an initial overlap: 50 µm,
#: a tenth of a typical settled depth, so the release neither catapults the bodies out of an
#: overlap nor drops them from a gap onto the cartilage.
OVERLAP_KEPT = 5e-5
#: Per casting body, the coordinate that backs it off its target and the sign that opens the
#: contact: the tibia down its axis off the condyles, the patella anteriorly off the trochlea.
BACK_OFF = {"tibia": (COORDINATES.index("tf.superior"), -1.0),
            "patella": (COORDINATES.index("pf.anterior"), +1.0)}

#: one signed distance field per target surface, spacing and layer thickness, kept for the
#: life of the process (repeated runs of a study pay for it once)
_FIELDS: dict = {}


class ArticularContact(Mechanism):
    name = "articular_contact"
    citations = ("Bei2004",)

    @classmethod
    def parameters(cls, model: KneeModel, structure: Mapping[str, Any]
                   ) -> tuple[Parameter, ...]:
        pair = model.contacts[0]
        return (
            Parameter("friction", float(pair.friction), "1", "cartilage friction "
                      "coefficient", _DISS + ", Ch4.3.3 and Ch6.2.3 (0.01)", min=0.0, max=1.0),
            Parameter("contact_damping", 0.0, "s/m", "Hunt-Crossley damping of the contact "
                      "pressure, P(1 + c dd/dt)", "Hunt & Crossley 1975 J Appl Mech 42:440",
                      min=0.0, max=1e3),
            Parameter("youngs_modulus", float(pair.youngs_modulus), "Pa", "elastic "
                      "modulus of the contact layers", pair.source or "model geometry",
                      min=1e5, max=1e10),
            Parameter("poissons_ratio", float(pair.poissons_ratio), "1", "Poisson ratio "
                      "of the contact layers", pair.source or "model geometry",
                      min=0.0, max=0.499),
            Parameter("distance_field_cache", "user", "1", "folder where signed distance "
                      "fields are kept between processes: 'user' the user cache "
                      "($KNEECOSIM_CACHE or ~/.cache/kneecosim, folder 'fields'), a path, or "
                      "'' to rebuild once per process (~1.7 s for the embedded femur)",
                      "kneecosim"),
            Parameter("distance_field_spacing", 7.5e-4, "m", "grid spacing of the femoral "
                      "signed distance field", "kneecosim contact tests (interpolation error "
                      "< 20 µm at 0.75 mm)", min=1e-4, max=5e-3))

    @classmethod
    def outputs(cls, model: KneeModel) -> tuple[Port, ...]:
        return (Port("contact_force_ratio", "1", "PF contact force / quadriceps force"),
                ) + tuple(
            Port(f"contact.{c.name}.{q}", u, d) for c in model.contacts for q, u, d in (
                ("force", "N", f"{c.name} normal contact force"),
                ("area", "m2", f"{c.name} contact area"),
                ("cop_x", "m", f"{c.name} centre of pressure, casting body x"),
                ("cop_y", "m", f"{c.name} centre of pressure, casting body y"),
                ("cop_z", "m", f"{c.name} centre of pressure, casting body z"),
                ("max_pressure", "Pa", f"{c.name} peak pressure")))

    def __init__(self, context: Context) -> None:
        super().__init__(context)
        p = context.p
        cache = p["distance_field_cache"] or None
        if cache == "user":
            cache = user_cache("fields")
        self.pairs: list[tuple[ContactModel, str]] = []
        for pair in context.model.contacts:
            pair = replace(pair, youngs_modulus=p["youngs_modulus"],
                           poissons_ratio=p["poissons_ratio"], friction=p["friction"])
            h = pair.casting.thickness + pair.target.thickness
            key = (hashlib.sha256(np.ascontiguousarray(pair.target.vertices).tobytes()
                                  + np.ascontiguousarray(pair.target.faces).tobytes()
                                  ).hexdigest(), p["distance_field_spacing"], round(h, 9))
            cm = ContactModel(pair, spacing=p["distance_field_spacing"],
                              field=_FIELDS.get(key), cache_dir=cache,
                              damping=p["contact_damping"])
            _FIELDS[key] = cm.field
            self.pairs.append((cm, pair.casting.body))
        self._eye, self._zero = np.eye(3), np.zeros(3)

    def apply(self, ev: Evaluation) -> None:
        qd = ev.qd
        for cm, body in self.pairs:
            pose = ev.poses[body]
            w, v = pose.Jw @ qd, pose.Jv @ qd
            r = cm.evaluate(pose.R, pose.o, self._eye, self._zero, v_c=v, w_c=w,
                            want_stiffness=ev.K is not None)
            if r.through:
                raise UnitFailure(f"contact '{cm.pair.name}': the bodies pass through each "
                                  f"other (depth {r.max_depth * 1e3:.2f} mm ≥ layer "
                                  f"{cm.h * 1e3:.1f} mm)")
            F, M = ev.wrench[body]
            F += r.force
            M += r.moment
            ev.stiffness[body] += r.stiffness
            ev.contacts[cm.pair.name] = r
            ev.internal += r.energy
            if ev.K is not None:            # the target, the femur, does not move
                Jb = np.vstack([pose.Jv, pose.Jw])
                ev.K += Jb.T @ r.stiffness_matrix @ Jb

    def back_off(self, ev: Evaluation) -> list[tuple[int, float]]:
        """(coordinate, displacement) that bring each body's deepest overlap in ``ev`` back
        to ``OVERLAP_KEPT``: a neutral pose may overlap the layers (DM.osim's does by
        1.3 mm), and released at once that is a catapult."""
        worst: dict[str, float] = {}
        for cm, body in self.pairs:
            worst[body] = max(worst.get(body, 0.0), ev.contacts[cm.pair.name].max_depth)
        return [(BACK_OFF[body][0], BACK_OFF[body][1] * (depth - OVERLAP_KEPT))
                for body, depth in worst.items() if depth > OVERLAP_KEPT]

    def pressure_map(self, ev: Evaluation, pair: str) -> tuple[np.ndarray, np.ndarray]:
        for cm, _ in self.pairs:
            if cm.pair.name == pair:
                pressure = ev.contacts[pair].pressure   # per casting face
                return cm.centroids.copy(), pressure[cm.face_index].copy()
        raise KeyError(f"no contact pair '{pair}'; pairs: "
                       f"{', '.join(cm.pair.name for cm, _ in self.pairs)}")

    def publish(self, ev: Evaluation, y: dict[str, Any]) -> None:
        pf = ev.contacts.get("pf")
        q_force = ev.quadriceps
        y["contact_force_ratio"] = (pf.normal_force / q_force
                                    if pf is not None and q_force > 1e-9 else 0.0)
        for name, r in ev.contacts.items():
            y[f"contact.{name}.force"] = float(r.normal_force)
            y[f"contact.{name}.area"] = float(r.area)
            cop = r.cop_casting if r.area > 0 else np.zeros(3)
            for a, value in zip("xyz", cop):
                y[f"contact.{name}.cop_{a}"] = float(value)
            y[f"contact.{name}.max_pressure"] = float(r.max_pressure)
