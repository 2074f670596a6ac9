"""The static-optimization unit: muscle forces from the current frame of a motion.

At every macro step the unit takes the model's coordinates from its inputs (a scenario
connects them to a motion table: an OpenSim .mot, a profile) and the external loads on the
bodies its ``loads`` structure option names, and solves that frame: inverse dynamics
(``dynamics``), muscle paths, rigid-tendon Millard forces per unit activation, and the
static optimization (``static_optimization.solve``, warm-started from the previous frame).
It outputs every model muscle's force and activation, the generalized forces, the reserves'
use and the frame's status, and the forces of the knee unit's eight muscles (``knee.RF.force``
... ``knee.Glat.force``: lumped model muscles split as ``knee_muscles`` documents), so a
scenario connects ``muscles.knee.<M>.force`` to ``knee.muscle.<M>.force``.

Speeds and accelerations are backward differences of the coordinate inputs over the macro
steps (second order once three frames are known), so the forces lag the motion by about one
macro step; that suits the quasi-static activities of the rigs. A measured trial is better
processed as a whole (``trial.static_optimization_trial``, ``kneecosim static-optimization``),
which filters and differentiates it as OpenSim's tools do.

A frame the muscles and reserves cannot balance stops the run (``on_infeasible: fail``) with
the time and the unbalanced coordinates, or is reported through ``status`` and
``violation`` and the run goes on (``report``); the reserves' use is always an output.
"""
from __future__ import annotations

import hashlib
import json
from typing import Any, Mapping, Sequence

import numpy as np

from ..contract import Declaration, Parameter, ParameterError, Port, Unit, UnitFailure
from .dynamics import ExternalLoad
from .knee_muscles import (FARAHMAND1998, GASTROCNEMIUS_MEDIAL_SHARE, HAMSTRINGS_MEDIAL_SHARE,
                           KNEE_MUSCLES, VASTI_SPLIT, WARD2009, knee_muscle_weights)
from .model import MusculoskeletalModel
from .static_optimization import SOResult, Status, reserves_from_spec
from .trial import FrameSolver, reserves_for

OPENSIM_SO = ("OpenSim 4.6 StaticOptimization (StaticOptimization.cpp, "
              "StaticOptimizationTarget.cpp)")


def build_model(model: str | Mapping[str, Any]) -> MusculoskeletalModel:
    """``"default"``: the embedded lower-limb model; a mapping: a model's plain data (what
    ``structure: {model: {osim_model: FILE}}`` resolves to)."""
    if model == "default":
        from .default_model import default_model
        return default_model()
    if isinstance(model, Mapping):
        return MusculoskeletalModel.from_dict(dict(model))
    raise ParameterError(f"unit 'static_optimization': model must be 'default' or an "
                         f"imported model ({{osim_model: FILE}}), got {model!r}")


def _load_frames(loads: Sequence[str] | Mapping[str, str]) -> dict[str, str]:
    """{body: frame of its point input}: a list names bodies whose load points are given in
    ground (as OpenSim's ground reaction files give them); a mapping may say ``body`` for a
    point fixed in the loaded body."""
    if isinstance(loads, Mapping):
        bad = {b: f for b, f in loads.items() if f not in ("ground", "body")}
        if bad:
            raise ParameterError(f"unit 'static_optimization': loads {bad}: the point's frame "
                                 "is 'ground' or 'body'")
        return {b: (b if f == "body" else "ground") for b, f in loads.items()}
    return {b: "ground" for b in loads}


_MODELS: dict[str, MusculoskeletalModel] = {}


def _declared_model(model: str | Mapping[str, Any]) -> MusculoskeletalModel:
    """Coordinate and muscle names are variables, so the model is built at declaration;
    equal content gives the same (cached) model."""
    key = model if isinstance(model, str) else hashlib.sha256(
        json.dumps(model, sort_keys=True, default=str).encode()).hexdigest()
    if key not in _MODELS:
        _MODELS[key] = build_model(model)
    return _MODELS[key]


class StaticOptimizationUnit(Unit):
    name = "static_optimization"
    description = ("Musculoskeletal static optimization: inverse dynamics and muscle "
                   "activations minimising the sum of activations^p for the current frame "
                   "of a motion; forces of every model muscle and of the knee unit's eight.")
    # static optimization; Millard2012EquilibriumMuscle; OpenSim
    citations = ("Anderson2001", "Millard2013", "Delp2007")

    @classmethod
    def declare(cls, model: str | Mapping[str, Any] = "default",
                loads: Sequence[str] | Mapping[str, str] = (),
                reserves: Mapping[str, Any] | None = None, **unknown: Any) -> Declaration:
        if unknown:
            raise ParameterError(f"unit 'static_optimization' takes structural options "
                                 f"model, loads, reserves; got {sorted(unknown)}")
        m = _declared_model(model)
        frames = _load_frames(loads)
        missing = [b for b in frames if b not in m.body_names]
        if missing:
            raise ParameterError(f"unit 'static_optimization': loads on {missing}: no such "
                                 f"body in the model (bodies: {', '.join(m.body_names)})")
        if reserves is not None:
            unknown_coords = [c for c in reserves if c not in m.coordinate_names]
            if unknown_coords:
                raise ParameterError(f"unit 'static_optimization': reserves on "
                                     f"{unknown_coords}: not coordinates of the model")
        units = {c.name: ("m" if c.kind == "translational" else "rad") for c in m.coordinates}
        force_unit = {c.name: ("N" if c.kind == "translational" else "N.m")
                      for c in m.coordinates}
        chosen = reserves_for(m, None if reserves is None else reserves_from_spec(reserves))
        parameters = (
            Parameter("exponent", 2.0, "1", "activation exponent p of the cost sum(a^p) "
                      "(reserve controls included)", f"{OPENSIM_SO}: activation_exponent",
                      min=2.0, max=10.0),
            Parameter("side", "right", "1", "the leg whose muscles drive the knee outputs",
                      "kneecosim", choices=("right", "left")),
            Parameter("on_infeasible", "fail", "1", "a frame that muscles and reserves cannot "
                      "balance: stop the run (fail) or report it and go on (report)",
                      "kneecosim (issue 5: no silent garbage)", choices=("fail", "report")),
            Parameter("vasti.VI_share", VASTI_SPLIT["VI"], "1", "share of a lumped vasti force on "
                      "VI", FARAHMAND1998, min=0.0, max=1.0),
            Parameter("vasti.VL_share", VASTI_SPLIT["VL"], "1", "share of a lumped vasti force on "
                      "VL", FARAHMAND1998, min=0.0, max=1.0),
            Parameter("hamstrings.SM_share", HAMSTRINGS_MEDIAL_SHARE, "1",
                      "share of a lumped hamstrings force on the knee's SM (medial "
                      "hamstrings); the rest on BF", WARD2009, min=0.0, max=1.0),
            Parameter("gastroc.Gmed_share", GASTROCNEMIUS_MEDIAL_SHARE, "1",
                      "share of a lumped gastrocnemius force on its medial head", WARD2009,
                      min=0.0, max=1.0),
        )
        inputs = tuple(Port(f"coordinate.{c.name}", units[c.name], f"{c.name} ({c.kind})",
                            float(c.default_value)) for c in m.coordinates)
        for body, frame in frames.items():
            inputs += tuple(Port(f"load.{body}.{what}.{a}", unit, f"external {what} on "
                                 f"{body}, {where} {a}{note}")
                            for what, unit, note, where in (
                                ("force", "N", "", "ground"),
                                ("point", "m", " (point of application)", frame),
                                ("torque", "N.m", "", "ground"))
                            for a in "xyz")
        outputs = tuple(Port(f"muscle.{n}.force", "N", f"{n} tendon force")
                        for n in m.muscle_names)
        outputs += tuple(Port(f"muscle.{n}.activation", "1", f"{n} activation")
                         for n in m.muscle_names)
        outputs += tuple(Port(f"moment.{c}", force_unit[c], f"inverse-dynamics generalized "
                              f"force of {c}") for c in m.coordinate_names)
        outputs += tuple(Port(f"reserve.{r.coordinate}", force_unit[r.coordinate],
                              f"reserve actuator on {r.coordinate} (optimal force "
                              f"{r.optimal_force:g})") for r in chosen)
        outputs += tuple(Port(f"knee.{k}.force", "N", f"knee unit's {k}: from the chosen "
                              "leg's muscles (knee_muscles)") for k in KNEE_MUSCLES)
        outputs += (
            Port("quadriceps.force", "N", "RF + VI + VL + VM of the chosen leg"),
            Port("status", "1", "0 optimal, 1 infeasible (bounded least squares), 2 not "
                 "converged"),
            Port("violation", "N.m", "largest |generalized force - muscles - reserves|"),
        )
        citations = cls.citations
        if model == "default":
            from .default_model import CITATIONS
            citations += CITATIONS
        return Declaration(cls.name, cls.description, parameters, inputs, outputs, {},
                           citations)

    def initialize(self, t0: float) -> None:
        s = self.structure
        self.model = _declared_model(s.get("model", "default"))
        self.loads = _load_frames(s.get("loads", ()))
        spec = s.get("reserves")
        self.frames = FrameSolver(self.model, None if spec is None else reserves_from_spec(spec))
        self.reserves = self.frames.reserves
        self.knee_weights = self._knee_weights()
        self.history: list[np.ndarray] = []
        self.times: list[float] = []
        self.previous: SOResult | None = None
        self._solve(t0)

    def _knee_weights(self) -> np.ndarray:
        p = self.p
        vasti = {"VI": p["vasti.VI_share"], "VL": p["vasti.VL_share"],
                 "VM": 1.0 - p["vasti.VI_share"] - p["vasti.VL_share"]}
        if vasti["VM"] < -1e-12:
            raise ParameterError("unit 'static_optimization': vasti.VI_share + "
                                 "vasti.VL_share exceed 1")
        return knee_muscle_weights(self.model.muscle_names, p["side"][0], vasti,
                                   p["hamstrings.SM_share"], p["gastroc.Gmed_share"])

    def step(self, t: float, dt: float) -> None:
        self._solve(t)

    def _frame(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        q = np.array([self.u[f"coordinate.{c}"] for c in self.model.coordinate_names])
        if self.times and t <= self.times[-1]:      # the same instant again (a re-solve)
            self.history.pop()
            self.times.pop()
        self.history = (self.history + [q])[-3:]
        self.times = (self.times + [t])[-3:]
        qd, qdd = np.zeros_like(q), np.zeros_like(q)
        if len(self.times) >= 2:
            h1 = self.times[-1] - self.times[-2]
            v1 = (self.history[-1] - self.history[-2]) / h1
            qd = v1
            if len(self.times) == 3:
                h0 = self.times[-2] - self.times[-3]
                v0 = (self.history[-2] - self.history[-3]) / h0
                qdd = 2.0 * (v1 - v0) / (h0 + h1)
                qd = v1 + 0.5 * h1 * qdd                  # second-order backward difference
        return q, qd, qdd

    def _solve(self, t: float) -> None:
        q, qd, qdd = self._frame(t)
        motion = self.frames.skeleton.motion(q[None], qd[None], qdd[None])
        loads = []
        for body, frame in self.loads.items():
            point = np.array([self.u[f"load.{body}.point.{a}"] for a in "xyz"])
            if frame != "ground":          # a point fixed in the body, e.g. under the heel
                b = self.frames.skeleton.index[body]
                point = motion.R[0, b] @ point + motion.p[0, b]
            loads.append(ExternalLoad(
                f"load on {body}", body, np.array([t]),
                np.array([[self.u[f"load.{body}.force.{a}"] for a in "xyz"]]), point[None],
                np.array([[self.u[f"load.{body}.torque.{a}"] for a in "xyz"]])))
        try:
            tau, _, _, _, result = self.frames.solve(
                q[None], qd[None], qdd[None], loads, motion=motion,
                exponent=self.p["exponent"], initial=self.previous)
        except ValueError as exc:          # non-finite moments or muscle forces
            raise UnitFailure(f"unit 'static_optimization' at t = {t:g} s (coordinates "
                              f"{q.round(4).tolist()}): {exc}") from None
        if result.status[0] != Status.OPTIMAL and self.p["on_infeasible"] == "fail":
            raise UnitFailure("unit 'static_optimization': "
                              + result.problems([t], self.model.coordinate_names)[0]
                              + f" (reserves: {', '.join(r.coordinate for r in self.reserves)}"
                              "; on_infeasible: report goes on)")
        self.previous = result
        self._publish(tau[0], result)

    def _publish(self, tau: np.ndarray, result: SOResult) -> None:
        y = self.y
        forces = result.forces[0]
        for name, f, a in zip(self.model.muscle_names, forces, result.activations[0]):
            y[f"muscle.{name}.force"] = float(f)
            y[f"muscle.{name}.activation"] = float(a)
        for c, value in zip(self.model.coordinate_names, tau):
            y[f"moment.{c}"] = float(value)
        for r, value in zip(self.reserves, result.reserve_forces[0]):
            y[f"reserve.{r.coordinate}"] = float(value)
        knee = self.knee_weights @ forces
        for k, f in zip(KNEE_MUSCLES, knee):
            y[f"knee.{k}.force"] = float(f)
        y["quadriceps.force"] = float(sum(knee[:4]))
        y["status"] = float(result.status[0])
        y["violation"] = float(np.abs(result.violation[0]).max())

    # -- rollback: the model and its compiled paths never change --------------------------
    def get_state(self) -> dict[str, Any]:
        return {"history": [h.copy() for h in self.history], "times": list(self.times),
                "previous": self.previous, "y": dict(self.y), "u": dict(self.u)}

    def set_state(self, state: Mapping[str, Any]) -> None:
        self.history = [h.copy() for h in state["history"]]
        self.times = list(state["times"])
        self.previous = state["previous"]
        self.y = dict(state["y"])
        self.u = dict(state["u"])
