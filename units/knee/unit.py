"""The knee unit: tibiofemoral and patellofemoral contact-ligament explicit dynamics.

The class of model of the Abaqus/Explicit knees of Ali2017 (dissertation Ch3–Ch6): femur,
tibia and patella rigid; elastic-foundation cartilage (or implant) contact; tension-only
Blankevoort ligaments and tendons; muscles as forces along wrapped lines of action; explicit
time integration. The femur is fixed in ground; the tibia and patella move in their twelve
joint coordinates (``dynamics``), any of which can be prescribed from an input while the
rest stay free.

What acts on the bones is a list of mechanisms (``mechanisms``, the structure option of the
same name): contact, ligaments and tendons, muscles, the external load at the ankle, gravity
and numerical damping. Each declares its own variables and adds its loads to an
``Evaluation``; this unit composes them into M(q) q̈ = Q(q, q̇) and integrates, each macro
step in sub-steps of symplectic Euler whose size follows the current contact and ligament
stiffness (``_stable_step``).
"""
from __future__ import annotations

import copy
import math
from fnmatch import fnmatch
from typing import Any, Iterable, Mapping, Sequence

import numpy as np

from ..contract import Declaration, Parameter, ParameterError, Port, Unit, UnitFailure
from . import kinematics, mechanisms, parameter_sets
from .anatomical import MODELS, build_model, declared_model, to_anatomical
from .dynamics import COORDINATES, N_Q, MovingBody, Multibody, accelerations
from .equilibrium import CHARACTERISTIC_LENGTH, failure, solve_equilibrium
from .mechanisms import Context, Evaluation, Mechanism, project
from .mechanisms.coordinates import COORDINATE_WORDS, coordinate_mask

__all__ = ["KneeUnit", "MODELS", "build_model", "to_anatomical"]

_STD = "convention of explicit dynamic analysis (e.g. Abaqus/Explicit, mass scaling)"
#: The sub-step reported before the first macro step, which sizes its own from the stiffness.
INITIAL_STEP = 1e-4
#: The lever arm that turns a body's stiffness into a rotational one in ``_stable_step``:
#: 5 cm, generous for knee contacts and attachments (contact patches and ligament insertions
#: lie within ~3 cm of the tibial and patellar origins), so the estimate errs on the small side.
LEVER_ARM = 0.05

_ZERO = np.zeros(N_Q)
#: the quasi-static solver's default residual force tolerance, N (parameter
#: equilibrium_tolerance)
EQUILIBRIUM_TOLERANCE = 0.01
#: the farthest the quasi-static solver's secant predictor extrapolates, in last steps
SECANT_REACH = 2.0
SOLVERS = ("explicit", "quasi_static")

#: Declaration order of the names the variables had before the mechanisms owned them (FMU
#: value references and saved results follow it); a name no pattern matches comes after the
#: matched ones, in mechanism order.
_PARAMETER_ORDER = (
    "condition", "prescribe", "solver", "equilibrium_tolerance", "gravity.x", "gravity.y",
    "gravity.z", "mass_scaling", "numerical_damping", "undamped", "time_step_safety",
    "max_substeps", "friction",
    "contact_damping", "youngs_modulus", "poissons_ratio", "distance_field_cache",
    "distance_field_spacing", "quadriceps_mode", "quadriceps_stiffness",
    "quadriceps_servo_damping", "ankle_distance", "kinetic_energy_limit")
_OUTPUT_ORDER = (
    *COORDINATES, "quadriceps.force", "quadriceps.excursion", "patellar_tendon.force",
    "patellar_tendon.angle", "patellar_tendon.moment_arm", "patellar_force_ratio",
    "contact_force_ratio", "contact.*", "ligament.*", "energy.kinetic", "energy.internal",
    "energy.external_work", "energy.dissipated", "ankle.position.*",
    "energy.kinetic_fraction", "time_step")


def _ordered(items: Iterable[Any], order: Sequence[str]) -> tuple[Any, ...]:
    def rank(item: Any) -> int:
        return next((k for k, pattern in enumerate(order) if fnmatch(item.name, pattern)),
                    len(order))
    return tuple(sorted(items, key=rank))


def _mechanism_classes(names: Sequence[str]) -> list[type[Mechanism]]:
    if isinstance(names, str):
        names = [n.strip() for n in names.split(",") if n.strip()]
    return [mechanisms.get(n) for n in names]


class KneeUnit(Unit):
    name = "knee"
    description = ("Tibiofemoral + patellofemoral contact-ligament explicit knee: rigid "
                   "femur (fixed), tibia and patella; elastic-foundation contact; "
                   "Blankevoort ligaments; muscles along wrapped paths.")
    # the model and the joint coordinates; each mechanism, the geometry and the ligament
    # set bring their own references in declare
    citations = ("Ali2017", "Grood1983")

    @classmethod
    def declare(cls, model: str | Any = "natural", ligament_set: str = "Lenhart2015",
                resolution: float = 1.5e-3,
                mechanisms: Sequence[str] = mechanisms.DEFAULT, **unknown: Any) -> Declaration:
        if unknown:
            raise ParameterError(f"unit 'knee' takes structural options model, "
                                 f"ligament_set, resolution, mechanisms; got {sorted(unknown)}")
        if ligament_set not in parameter_sets.names():
            raise ParameterError(f"unit 'knee': unknown ligament_set '{ligament_set}'; "
                                 f"known: {', '.join(parameter_sets.names())}")
        km = declared_model(model, resolution)
        structure = {"ligament_set": ligament_set}
        kinds = _mechanism_classes(mechanisms)
        params = (
            Parameter("prescribe", "tf.flexion", "1", "comma-separated coordinates driven by "
                      "their 'prescribed.<coordinate>' input ('none': all free; 'tf': all "
                      "six TF coordinates)", "kneecosim choice: each rig prescribes its own "
                      "coordinates (Ali2017 Ch3–Ch6 boundary conditions)",
                      items=COORDINATE_WORDS),
            Parameter("solver", "explicit", "1", "'explicit': symplectic Euler sub-steps, "
                      "inertia and all (the dissertation's Abaqus/Explicit scheme); "
                      "'quasi_static': each macro step solves static equilibrium of the free "
                      "coordinates under that step's inputs, prescribed ones held, inertia "
                      "ignored (equilibrium.solve_equilibrium), warm-started from the last",
                      "Ali2017 (explicit); Smith2016 (COMAK: quasi-static knee equilibrium)",
                      choices=SOLVERS),
            Parameter("equilibrium_tolerance", EQUILIBRIUM_TOLERANCE, "N", "quasi-static "
                      "solver: a step is in equilibrium when no free translation carries more "
                      "than this residual force and no free rotation more than this × 0.05 m "
                      "of residual moment", "kneecosim choice: two orders below what a laxity "
                      "rig resolves (~1 N, ~0.1 N·m; Harris2016); a residual r moves a "
                      "coordinate by r/k, < 1 µm and < 0.001° at the knee's softest stiffness",
                      min=1e-6, max=10.0),
            Parameter("mass_scaling", 1.0, "1", "factor on the tibia's and patella's mass and "
                      "inertia, to raise the stable time step of a quasi-static run", _STD,
                      min=1.0, max=1e6),
            Parameter("time_step_safety", 0.5, "1", "fraction of the estimated critical "
                      "time step used", _STD, min=1e-3, max=1.0),
            Parameter("max_substeps", 100000, "1", "most sub-steps in one macro step", _STD,
                      min=1, max=10**8),
            Parameter("kinetic_energy_limit", 50.0, "J", "a run whose kinetic energy exceeds "
                      "this has diverged", _STD, min=1e-6, max=1e9),
        )
        inputs = tuple(Port(f"prescribed.{c}", "rad" if i % 6 < 3 else "m",
                            f"target of {c} when it is prescribed")
                       for i, c in enumerate(COORDINATES))
        outputs = tuple(Port(c, "rad" if i % 6 < 3 else "m", _COORD_DOC[i])
                        for i, c in enumerate(COORDINATES)) + (
            Port("energy.kinetic", "J", "kinetic energy of tibia and patella"),
            Port("energy.internal", "J", "elastic energy in contact layers and ligaments"),
            Port("energy.external_work", "J", "work of muscles, external loads, gravity and "
                 "prescribed motion since the start"),
            Port("energy.dissipated", "J", "energy dissipated by damping and friction since "
                 "the start"),
            Port("energy.kinetic_fraction", "1", "kinetic energy of the free coordinates / "
                 "internal energy (quasi-static check: ≤ 0.05)"),
            Port("time_step", "s", "sub-step used in the last macro step"))
        cites = cls.citations
        for kind in kinds:
            params += kind.parameters(km, structure)
            inputs += kind.inputs(km)
            outputs += kind.outputs(km)
            cites += kind.references(structure)
        return Declaration(cls.name, cls.description, _ordered(params, _PARAMETER_ORDER),
                           inputs, _ordered(outputs, _OUTPUT_ORDER), {},
                           cites + km.citations)

    # -- set-up -------------------------------------------------------------------------------
    def initialize(self, t0: float) -> None:
        s, p = self.structure, self.p
        km = build_model(s.get("model", "natural"), s.get("resolution", 1.5e-3))
        kinds = _mechanism_classes(s.get("mechanisms", mechanisms.DEFAULT))
        # geometry first: a mechanism such as tibial_slope reshapes what all are built from
        for kind in kinds:
            km = kind.adjust(km, p)
        self.model = km
        tib, pat = km.bodies["tibia"], km.bodies["patella"]
        scale = p["mass_scaling"]
        self.mb = Multibody(np.eye(3), np.zeros(3),
                            MovingBody("tibia", tib.mass * scale, tib.com, tib.inertia * scale),
                            MovingBody("patella", pat.mass * scale, pat.com,
                                       pat.inertia * scale), km.side)
        self.free = coordinate_mask(p["prescribe"])
        context = Context(km, p, self.mb, self.free,
                          {"ligament_set": s.get("ligament_set", "Lenhart2015")})
        self.mechanisms = [kind(context) for kind in kinds]
        self._i_min = {name: float(np.min(np.linalg.eigvalsh(body.inertia)))
                       for name, body in self.mb.bodies.items()}
        q = np.zeros(N_Q)
        for child, sl in (("tibia", slice(0, 6)), ("patella", slice(6, 12))):
            T = np.asarray(km.neutral[child])
            coords = kinematics.tf_coordinates if child == "tibia" else kinematics.pf_coordinates
            q[sl] = coords(np.eye(3), np.zeros(3), T[:3, :3], T[:3, 3], km.side)
        targets = self._targets()
        q[~self.free] = targets[~self.free]
        self.q, self.qd = q, np.zeros(N_Q)
        self.target = targets
        self.t = t0
        self.dt = INITIAL_STEP
        self.work_external = self.dissipated = 0.0
        self._remove_initial_overlap()
        self._jacobian, self._solved_inputs = None, None
        self._input_names = sorted(self.u)
        self._input_vector, self._secant = None, None
        if p["solver"] == "quasi_static":
            self._equilibrium(t0)                   # sets self._ev
        else:
            self._ev = self.evaluate(self.q, self.qd)
        for m in self.mechanisms:
            m.start(self._ev)
        self._publish(self._ev)

    def mechanism(self, name: str) -> Mechanism:
        """The mechanism called ``name`` in this unit's list."""
        for m in self.mechanisms:
            if m.name == name:
                return m
        raise KeyError(f"no mechanism '{name}'; this knee has "
                       f"{', '.join(m.name for m in self.mechanisms)}")

    def _remove_initial_overlap(self) -> None:
        """Back each body off an overlap of its neutral pose along the coordinate the
        contact names (``articular_contact.BACK_OFF``), where that coordinate is free."""
        contact = next((m for m in self.mechanisms if hasattr(m, "back_off")), None)
        if contact is None:
            return
        for _ in range(8):
            moved = False
            for i, dq in contact.back_off(self.evaluate(self.q, self.qd)):
                if self.free[i]:
                    self.q[i] += dq
                    moved = True
            if not moved:
                return

    def _targets(self) -> np.ndarray:
        return np.array([self.u[f"prescribed.{c}"] for c in COORDINATES])

    # -- the composed generalized forces -------------------------------------------------------
    def evaluate(self, q: np.ndarray, qd: np.ndarray, stiffness: bool = False) -> Evaluation:
        """Every mechanism at (q, qd), composed: ``M``, ``Q`` (applied forces, gravity and
        velocity-product terms, less damping), and their internal and external parts;
        with ``stiffness``, also ``K``, the part of −∂Q/∂q the mechanisms know."""
        mb = self.mb
        poses = mb.poses(q)
        ev = Evaluation(poses, q, qd, mb.mass_matrix(poses), self.u)
        if stiffness:
            ev.K = np.zeros((N_Q, N_Q))
        for m in self.mechanisms:
            m.apply(ev)
        w, x = ev.wrench, ev.external
        total = {b: (w[b][0] + x[b][0], w[b][1] + x[b][1]) for b in w}
        ev.Q = mb.generalized_forces(poses, q, qd, total, ev.gravity) - ev.damping
        ev.Q_external = project(poses, x) + mb.gravity_forces(poses, ev.gravity)
        ev.Q_internal = project(poses, w)
        return ev

    def generalized_forces(self, q: np.ndarray, qd: np.ndarray | None = None
                           ) -> tuple[np.ndarray, np.ndarray]:
        """(M, Q) at (q, qd), qd = 0 unless given: M q̈ = Q. At qd = 0, Q restricted to the
        free coordinates is the residual a static-equilibrium solver drives to zero."""
        ev = self.evaluate(np.asarray(q, float), np.zeros(N_Q) if qd is None
                           else np.asarray(qd, float))
        return ev.M, ev.Q

    def contributions(self, q: np.ndarray, qd: np.ndarray | None = None
                      ) -> dict[str, np.ndarray]:
        """Each mechanism's generalized force at (q, qd) alone; with the velocity-product
        terms (zero at qd = 0) they sum to ``generalized_forces``' Q."""
        q = np.asarray(q, float)
        qd = np.zeros(N_Q) if qd is None else np.asarray(qd, float)
        poses = self.mb.poses(q)
        M = self.mb.mass_matrix(poses)
        out = {}
        for m in self.mechanisms:
            ev = Evaluation(poses, q, qd, M, self.u)
            m.apply(ev)
            out[m.name] = (project(poses, ev.wrench) + project(poses, ev.external)
                           + self.mb.gravity_forces(poses, ev.gravity) - ev.damping)
        return out

    def _stable_step(self, ev: Evaluation) -> float:
        """Sub-step from the stiffest body now: ω² ≈ k/m in translation and k r²/I in
        rotation (r = ``LEVER_ARM``), k the body's contact and ligament stiffness at ``ev``.
        ``_step_explicit`` checks it again at every sub-step, so a contact that closes
        inside a macro step shortens the sub-steps from there on."""
        omega2 = 1.0
        for name, body in self.mb.bodies.items():
            k = ev.stiffness[name] + 1.0
            omega2 = max(omega2, k / body.mass, k * LEVER_ARM**2 / self._i_min[name])
        return self.p["time_step_safety"] * 2.0 / math.sqrt(omega2)

    # -- stepping ----------------------------------------------------------------------------
    def step(self, t: float, dt: float) -> None:
        if self.p["solver"] == "quasi_static":
            self._step_quasi_static(t, dt)
        else:
            self._step_explicit(t, dt)

    def _equilibrium(self, t: float) -> None:
        """The free coordinates at static equilibrium under the current inputs, from the
        current q (the prescribed ones set to their targets) moved by the secant predictor
        (``_predicted``); a failure names the time, the worst coordinate and its residual."""
        inputs = np.array([self.u[k] for k in self._input_names], float)
        targets = self._targets()
        start = self.q.copy()
        start[~self.free] = targets[~self.free]
        guess = self._predicted(start, inputs)
        last: list[Evaluation] = []

        def residual(q: np.ndarray) -> np.ndarray:
            last[:] = [self.evaluate(q, _ZERO, stiffness=True)]
            return last[0].Q

        def analytic(q: np.ndarray) -> np.ndarray:
            ev = last[0] if last[0].q is q else self.evaluate(q, _ZERO, stiffness=True)
            return -ev.K

        tolerance = self.p["equilibrium_tolerance"] * CHARACTERISTIC_LENGTH
        result = solve_equilibrium(residual, guess, self.free, analytic=analytic,
                                   initial_jacobian=self._jacobian, tolerance=tolerance)
        if not result.converged and guess is not start:     # a poor guess: from q itself
            result = solve_equilibrium(residual, start, self.free, analytic=analytic,
                                       initial_jacobian=result.jacobian, tolerance=tolerance)
        if not result.converged:
            raise failure(result, t)
        if self._solved_inputs is not None:
            self._secant = (inputs - self._input_vector, result.q - self.q)
        self.q, self.qd, self._jacobian = result.q, np.zeros(N_Q), result.jacobian
        self._solved_inputs, self._input_vector = dict(self.u), inputs
        # the solver's last evaluation is at its answer: the step's record, for free
        self._ev = last[0] if np.array_equal(last[0].q, self.q) else self.evaluate(
            self.q, self.qd)

    def _predicted(self, start: np.ndarray, inputs: np.ndarray) -> np.ndarray:
        """Where the last solved step points: when the inputs change along the last change
        (du = α du_last, 0 < α ≤ ``SECANT_REACH``, as on a ramp of load or flexion), the
        free coordinates are started at q + α Δq_last instead of at q. Continuation's
        secant predictor: on a ramp it takes the solve's first residual from the whole
        step's to its curvature's (passive flexion: one Newton iteration fewer)."""
        if self._secant is None:
            return start
        du_last, dq_last = self._secant
        du = inputs - self._input_vector
        norm = float(du_last @ du_last)
        if norm == 0.0:
            return start
        alpha = float(du @ du_last) / norm
        off_line = np.linalg.norm(du - alpha * du_last)
        if not (0.0 < alpha <= SECANT_REACH) or off_line > 1e-6 * np.linalg.norm(du):
            return start
        guess = start.copy()
        guess[self.free] += alpha * dq_last[self.free]
        return guess

    def _step_quasi_static(self, t: float, dt: float) -> None:
        if self._solved_inputs != self.u:       # unchanged inputs: the same equilibrium
            before, q_before = self._ev.poses, self.q
            Q_ext = self._ev.Q_external
            self._equilibrium(t + dt)
            # trapezoid over the step of the external loads' work (inertia is ignored)
            self.work_external += 0.5 * float((Q_ext + self._ev.Q_external)
                                              @ (self.q - q_before))
            for m in self.mechanisms:
                m.end_step(before, self._ev)
            self.target = self._targets()
        self.t, self.dt = t + dt, dt
        self._publish(self._ev)

    def _step_explicit(self, t: float, dt: float) -> None:
        start, end = self.target, self._targets()
        rate = (end - start) / dt
        q, qd, free = self.q, self.qd, self.free
        before = self.mb.poses(q)
        elapsed, substeps, h = 0.0, 0, dt
        qd_p = np.where(free, 0.0, rate)
        while dt - elapsed > 1e-12 * dt:
            qd = np.where(free, qd, qd_p)
            ev = self.evaluate(q, qd)
            # as many equal sub-steps in the rest of the macro step as its stiffness needs now
            n = max(1, math.ceil((dt - elapsed) / self._stable_step(ev) - 1e-9))
            if substeps + n > self.p["max_substeps"]:
                raise UnitFailure(f"the stable time step {(dt - elapsed) / n:.3g} s needs "
                                  f"{substeps + n} sub-steps in a {dt:g} s macro step "
                                  f"(max_substeps {self.p['max_substeps']}): raise "
                                  "mass_scaling or shorten the macro step")
            h = (dt - elapsed) / n
            qdd = accelerations(ev.M, ev.Q, free, np.zeros(N_Q))
            reaction = ev.M @ qdd - ev.Q                      # what holds the prescribed ones
            self.work_external += h * float((ev.Q_external + np.where(free, 0.0, reaction)) @ qd)
            self.dissipated += h * float(ev.damping @ qd)
            qd = np.where(free, qd + h * qdd, qd_p)
            q = q + h * qd
            elapsed += h
            substeps += 1
            q[~free] = start[~free] + (end - start)[~free] * min(1.0, elapsed / dt)
        q[~free] = end[~free]
        if not np.all(np.isfinite(q)) or not np.all(np.isfinite(qd)):
            raise UnitFailure(f"the knee state became NaN at t = {t + dt:.6g} s")
        self.q, self.qd, self.target, self.t, self.dt = q, qd, end, t + dt, h
        self._ev = self.evaluate(q, qd)
        for m in self.mechanisms:
            m.end_step(before, self._ev)
        ke = self.mb.kinetic_energy(self._ev.poses, np.where(free, qd, 0.0))
        if ke > self.p["kinetic_energy_limit"]:
            raise UnitFailure(f"kinetic energy {ke:.3g} J of the free coordinates exceeds "
                              f"kinetic_energy_limit "
                              f"({self.p['kinetic_energy_limit']} J) at t = {t + dt:.6g} s: "
                              "the explicit integration diverged (lower time_step_safety or "
                              "raise numerical_damping)")
        self._publish(self._ev)

    # -- outputs -----------------------------------------------------------------------------
    def _publish(self, ev: Evaluation) -> None:
        y = self.y
        for i, c in enumerate(COORDINATES):
            y[c] = float(self.q[i])
        for m in self.mechanisms:
            m.publish(ev, y)
        ke = self.mb.kinetic_energy(ev.poses, self.qd)
        # the quasi-static check looks at the free response: the kinetic energy of the
        # prescribed motion itself is imposed, not an error of the explicit scheme
        ke_free = self.mb.kinetic_energy(ev.poses, np.where(self.free, self.qd, 0.0))
        y["energy.kinetic"] = ke
        y["energy.internal"] = ev.internal
        y["energy.external_work"] = self.work_external
        y["energy.dissipated"] = self.dissipated
        y["energy.kinetic_fraction"] = ke_free / ev.internal if ev.internal > 1e-12 else 0.0
        y["time_step"] = self.dt

    def pressure_map(self, pair: str) -> tuple[np.ndarray, np.ndarray]:
        """Per-face pressure (Pa) of contact ``pair`` at the current state, with the face
        centroids in the casting body's frame (m): the pressure maps of the dissertation's
        Figures 3.6, 4.5 and 5.5c. In-process only: FMI 2.0 variables are scalars."""
        return self.mechanism("articular_contact").pressure_map(self._ev, pair)

    # -- rollback: the caches (distance fields, geometry) never change; only the state does --
    _STATE = ("q", "qd", "target", "t", "dt", "work_external", "dissipated",
              "u", "y", "_jacobian", "_solved_inputs", "_input_vector",
              "_secant")

    def get_state(self) -> dict[str, Any]:
        return copy.deepcopy({**{k: getattr(self, k) for k in self._STATE}, "mechanisms": [
            {a: getattr(m, a) for a in m.state} for m in self.mechanisms]})

    def set_state(self, state: Mapping[str, Any]) -> None:
        state = copy.deepcopy(dict(state))
        for m, saved in zip(self.mechanisms, state.pop("mechanisms")):
            for a, v in saved.items():
                setattr(m, a, v)
        for k, v in state.items():
            setattr(self, k, v)
        self._ev = self.evaluate(self.q, self.qd)


_COORD_DOC = (
    "TF flexion (+) / extension, Grood & Suntay e1 = femoral medial-lateral axis",
    "TF varus (+) / valgus, about the floating axis",
    "TF internal (+) / external tibial rotation, about the tibial long axis",
    "TF lateral (+) / medial tibial translation along e1 (non-orthogonal JCS component)",
    "TF anterior (+) / posterior tibial translation along the floating axis",
    "TF superior (+) / inferior tibial translation along the tibial axis",
    "PF flexion (+), about the femoral medial-lateral axis",
    "PF rotation, + lateral (inferior pole lateral), about the floating axis",
    "PF tilt, + lateral, about the patellar long axis",
    "PF lateral (+) / medial patellar translation",
    "PF anterior (+) / posterior patellar translation",
    "PF superior (+) / inferior patellar translation",
)
