"""The candidate causes of a misfit: what the knee model may have wrong, each a named
change of today's model that a diagnosis can switch on and fit (``kneecosim mechanisms``
prints them).

A candidate has an id ``<family>:<target>`` (``reference_strain:PCLal``, ``loss:ACL``,
``attachment:MCL.origin``), the unit it changes, and its *strengths*: a few numbers, each
with a unit, a range and a source, whose zero is exactly today's model. A strength moves
unit parameters that already exist, as a shift (``add``: value = today + s), a relative
change (``scale``: value = today · (1 + s)) or a loss (``lose``: value = today · (1 − s)),
so switching a candidate on is a list of ``--set`` overrides (:meth:`Candidate.overrides`)
and a candidate at zero overrides every parameter with the value it already has.

The catalog is built from a unit's declaration (which ligament bundles a knee has), so it
follows the ligament set and the model. It is data: a diagnosis reads ids, strengths,
ranges and overrides from it and needs no change when a candidate is added. A family whose
mechanism a knee lacks (an imported model without it) is left out of that knee's catalog.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Mapping, Sequence

from units import registry
from units.contract import Declaration
from units.errors import InputError

if TYPE_CHECKING:
    from .study import Study

#: the knee's ligaments as a clinician names them (a loss removes all their bundles)
LIGAMENTS = {
    "ACL": ("ACLam", "ACLpl"), "PCL": ("PCLal", "PCLpm"), "MCL": ("MCL", "dMCL"),
    "LCL": ("LCL",), "posterior_capsule": ("PCAPl", "PCAPm"), "POL": ("POL",),
    "ALS": ("ALS",), "PFL": ("PFL",), "MPFL": ("MPFL",), "LPFL": ("LPFL",)}
#: bundles whose properties are candidates (the patellar tendon is a tendon: its
#: properties set the extensor mechanism, a family of its own)
_NOT_CANDIDATES = ("patellar_tendon",)
_KINDS = ("add", "scale", "lose")


@dataclass(frozen=True)
class Strength:
    """One number of a candidate: ``name`` (unit), allowed ``range`` (0 inside it), where the
    range comes from, and the unit parameters it moves and how (``add``, ``scale``,
    ``lose``: see the module doc)."""
    name: str
    unit: str
    range: tuple[float, float]
    source: str
    moves: tuple[str, ...]
    kind: str

    def __post_init__(self) -> None:
        lo, hi = self.range
        if not lo <= 0.0 <= hi or self.kind not in _KINDS:
            raise ValueError(f"strength {self.name}: range {self.range} must hold 0 and kind "
                             f"be one of {_KINDS}")


@dataclass(frozen=True)
class Candidate:
    id: str
    family: str
    target: str
    unit: str                     # the unit (kind) whose parameters it moves
    description: str
    strengths: tuple[Strength, ...]
    citations: tuple[str, ...] = ()

    def overrides(self, instance: str, values: Mapping[str, float],
                  today: Mapping[str, Any]) -> dict[str, Any]:
        """``{instance.parameter: value}`` that switch the candidate on at ``values`` (by
        strength name; a strength left out is 0), from the unit's parameter values
        ``today`` (``todays``)."""
        unknown = set(values) - {s.name for s in self.strengths}
        if unknown:
            raise InputError(f"candidate {self.id}: no strength {sorted(unknown)}; it has "
                             f"{', '.join(s.name for s in self.strengths)}")
        out: dict[str, Any] = {}
        for s in self.strengths:
            x = float(values.get(s.name, 0.0))
            lo, hi = s.range
            if not lo <= x <= hi:
                raise InputError(f"candidate {self.id}: {s.name} = {x:g} {s.unit} outside "
                                 f"its range [{lo:g}, {hi:g}]")
            for name in s.moves:
                now = float(today[name])
                value = (now + x if s.kind == "add" else now * (1.0 + x)
                         if s.kind == "scale" else now * (1.0 - x))
                out[f"{instance}.{name}"] = value
        return out


def todays(declaration: Declaration, parameters: Mapping[str, Any] | None = None
           ) -> dict[str, Any]:
    """Every parameter of a unit as an instance has it: the declared default unless
    ``parameters`` (the scenario's values) set it."""
    given = parameters or {}
    return {p.name: given.get(p.name, p.default) for p in declaration.parameters}


def instance_todays(scenario: Any, unit: str) -> list[tuple[str, dict[str, Any]]]:
    """(instance, its parameters as it has them) for each instance of ``unit`` in a
    loaded scenario."""
    return [(name, todays(registry.get(spec.unit).declare(**spec.unit_structure),
                          spec.parameters))
            for name, spec in scenario.instances.items() if spec.unit == unit]


def switch_on(instances: Sequence[tuple[str, Mapping[str, Any]]], candidate: Candidate,
              values: Mapping[str, float]) -> list[str]:
    """--set overrides that switch ``candidate`` on at ``values`` in each of ``instances``
    (``instance_todays``)."""
    return [f"{k}={v!r}" for name, today in instances
            for k, v in candidate.overrides(name, values, today).items()]


def _bundles(declaration: Declaration) -> list[str]:
    names = [p.name.split(".")[1] for p in declaration.parameters
             if p.name.startswith("ligament.") and p.name.endswith(".stiffness")]
    return [b for b in dict.fromkeys(names) if b not in _NOT_CANDIDATES]


def knee_candidates(declaration: Declaration) -> list[Candidate]:
    """The candidates of a knee unit with this declaration: its ligament bundles' reference
    strains, stiffnesses and attachments, the loss of each ligament it has, and the
    contact layers' modulus and friction."""
    out: list[Candidate] = []
    bundles = _bundles(declaration)
    for b in bundles:
        out.append(Candidate(
            f"reference_strain:{b}", "reference_strain", b, "knee",
            f"{b}'s reference strain differs from the set's (its slack length)",
            (Strength("shift", "1", (-0.05, 0.05), "Ali2017 Ch6: the cruciates' reference "
                      "strains recalibrated to in-vivo AP laxity moved by up to ~0.05",
                      (f"ligament.{b}.reference_strain",), "add"),),
            ("Ali2017", "Blankevoort1991")))
        out.append(Candidate(
            f"stiffness:{b}", "stiffness", b, "knee",
            f"{b}'s stiffness differs from the set's",
            (Strength("change", "1", (-0.5, 1.0), "Harris2016 against Lenhart2015: bundle "
                      "stiffnesses of the two sets differ up to twofold",
                      (f"ligament.{b}.stiffness",), "scale"),),
            ("Harris2016", "Lenhart2015")))
        for end in ("origin", "insertion"):
            out.append(Candidate(
                f"attachment:{b}.{end}", "attachment", f"{b}.{end}", "knee",
                f"{b}'s {end} lies elsewhere on its bone",
                tuple(Strength(axis, "m", (-0.005, 0.005), "Ali2017 Ch4: attachments "
                               "recalibrated to laxity within a few mm of the atlas "
                               "footprints", (f"ligament.{b}.{end}_offset.{axis}",), "add")
                      for axis in "xyz"),
                ("Ali2017",)))
    for ligament, parts in LIGAMENTS.items():
        present = tuple(p for p in parts if p in bundles)
        if present:
            out.append(Candidate(
                f"loss:{ligament}", "loss", ligament, "knee",
                f"the {ligament} is torn or resected (1: all of its stiffness lost)",
                (Strength("fraction", "1", (0.0, 1.0), "Ali2017 Ch3: ACL and ACL+PCL "
                          "resections of the MLR specimens",
                          tuple(f"ligament.{p}.stiffness" for p in present), "lose"),),
                ("Ali2017",)))
    names = {p.name for p in declaration.parameters}
    for group in ("hamstrings", "gastrocnemius"):
        if f"cocontraction.{group}" in names:
            out.append(Candidate(
                f"cocontraction:{group}", "cocontraction", group, "knee",
                f"the {group} pull with the quadriceps (a subject's or operator's guarding)",
                (Strength("ratio", "1", (0.0, 0.5), "Li1999: 80 N of hamstrings against "
                          "200 N of quadriceps; co-activation of 10-40 % is reported",
                          (f"cocontraction.{group}",), "add"),), ("Li1999",)))
    if "extensor.rf_attachment.x" in names:
        out.append(Candidate(
            "extensor:rectus_femoris_attachment", "extensor", "rectus_femoris_attachment",
            "knee", "the rectus femoris (quadriceps tendon) attaches elsewhere on the patella",
            tuple(Strength(axis, "m", (-0.005, 0.005), "Ali2017 Ch3: RF, patellar tendon and "
                           "hamstring attachments calibrated within digitisation error; 1 mm "
                           "anterior raised maximum PF flexion by ~3 deg",
                           (f"extensor.rf_attachment.{axis}",), "add") for axis in "xyz"),
            ("Ali2017",)))
        out.append(Candidate(
            "extensor:patellar_tendon_insertion", "extensor", "patellar_tendon_insertion",
            "knee", "the tibial tubercle (patellar tendon insertion) lies elsewhere",
            tuple(Strength(axis, "m", (-0.01, 0.01), "≈, unverified: tubercle transfers move "
                           "it by about 10 mm; Ali2017 calibrated the tendon's attachments",
                           (f"extensor.tendon_insertion.{axis}",), "add") for axis in "xyz"),
            ("Ali2017",)))
        out.append(Candidate(
            "extensor:patellar_tendon_length", "extensor", "patellar_tendon_length", "knee",
            "the patellar tendon is longer (patella alta) or shorter (baja) than the model's",
            (Strength("change", "1", (-0.3, 0.5), "Insall1971: tendon/patella length ≈ 1, "
                      "normal within about ±20 %", ("extensor.tendon_length",), "add"),),
            ("Insall1971",)))
        out.append(Candidate(
            "extensor:q_angle", "extensor", "q_angle", "knee",
            "the quadriceps pulls more laterally (a larger Q angle) or medially",
            (Strength("angle", "rad", (math.radians(-10.0), math.radians(15.0)),
                      "Mizuno2001: a larger Q angle "
                      "shifted the patella laterally, tilted and rotated it medially; "
                      "-10..+15 deg kneecosim bound", ("extensor.q_angle",), "add"),),
            ("Mizuno2001",)))
    if "tibial_slope" in names:
        out.append(Candidate(
            "tibial_slope", "tibial_slope", "plateau", "knee",
            "the tibial plateaus slope more (or less) posteriorly than the model's",
            (Strength("angle", "rad", (math.radians(-10.0), math.radians(10.0)),
                      "Dejour1994: 6 mm anterior "
                      "translation per 10 deg of slope; Giffin2004: +4.4 deg in an osteotomy",
                      ("tibial_slope",), "add"),),
            ("Giffin2004", "Dejour1994")))
    if "rig_friction.coulomb" in names:
        out.append(Candidate(
            "rig_friction:tf.flexion", "rig_friction", "tf.flexion", "knee",
            "the test frame resists the flexion it drives through loads (bearings, sliding "
            "fixtures, sled): a hysteresis the model lacks (explicit solver)",
            (Strength("coulomb", "N.m", (0.0, 2.0), "≈, unverified: no measured MLR/KKS "
                      "bearing resistance found (Halloran2010: a KKS model is sensitive to "
                      "the simulator's joint friction); ≤ 2 N·m ≈ 20 % of the ≈ 10 N·m the "
                      "MLR's quadriceps holds at its peak", ("rig_friction.coulomb",), "add"),
             Strength("viscous", "N.m.s/rad", (0.0, 1.0), "≈, unverified: ≤ 0.3 N·m at the "
                      "MLR's 0.3 rad/s bend", ("rig_friction.viscous",), "add")),
            ("Halloran2010",)))
    for side in ("medial", "lateral"):
        if f"meniscus.{side}" in names:
            out.append(Candidate(
                f"meniscus:{side}", "meniscus", side, "knee",
                f"the knee has its {side} meniscus (today's model has none): a wedge that "
                "shares the compartment's load and, without the ACL, restrains the drawer",
                (Strength("strength", "1", (0.0, 1.0), "Walker1975 (load share); Levy1982, "
                          "Allen2000 (a meniscectomy adds mm of drawer to the ACL-deficient "
                          "knee); 1: the meniscus of tests/test_knee_menisci.py",
                          (f"meniscus.{side}",), "add"),),
                ("Guess2010", "Walker1975", "Levy1982", "Allen2000")))
    if "thigh_calf.scale" in names:
        out.append(Candidate(
            "thigh_calf_contact", "thigh_calf_contact", "calf", "knee",
            "the posterior thigh presses on the calf past ~130 deg of flexion, unloading the "
            "extensors and the TF joint",
            (Strength("scale", "1", (0.0, 2.0), "Zelle2007, Zelle2009: 20.8 % BW at 150 deg, "
                      "31.4 % at 155 deg for their mean subject (scale 1); the force grows "
                      "with thigh and calf circumference", ("thigh_calf.scale",), "add"),
             Strength("onset", "rad", (math.radians(-10.0), math.radians(15.0)),
                      "Zelle2007: in general no contact "
                      "below 130 deg; 120-145 deg: kneecosim bound", ("thigh_calf.onset",),
                      "add")),
            ("Zelle2007", "Zelle2009", "Pollard2011")))
    out.append(Candidate(
        "contact_modulus:cartilage", "contact_modulus", "cartilage", "knee",
        "the contact layers are stiffer or softer than the model's",
        (Strength("change", "1", (-0.5, 1.0), "Lenhart2015 (E = 10 MPa); cartilage "
                  "aggregate and instantaneous moduli span ~5-20 MPa",
                  ("youngs_modulus",), "scale"),), ("Lenhart2015",)))
    out.append(Candidate(
        "friction:cartilage", "friction", "cartilage", "knee",
        "the articular surfaces slide with more friction than the model's",
        (Strength("increase", "1", (0.0, 0.05), "Ali2017 Ch4.3.3 and Ch6.2.3 (0.01); "
                  "cartilage friction coefficients of 0.002-0.06 are reported",
                  ("friction",), "add"),), ("Ali2017",)))
    return out


def by_id(candidates: Sequence[Candidate], ident: str) -> Candidate:
    for c in candidates:
        if c.id == ident:
            return c
    families = sorted({c.family for c in candidates})
    raise InputError(f"no candidate '{ident}'; families: {', '.join(families)} "
                     "(kneecosim mechanisms lists every id)")


def table(candidates: Sequence[Candidate]) -> str:
    """The catalog as ``kneecosim mechanisms`` prints it."""
    lines = []
    for c in candidates:
        lines.append(f"{c.id}  ({c.unit}) {c.description}")
        for s in c.strengths:
            lo, hi = s.range
            moves = ", ".join(s.moves)
            lines.append(f"    {s.name} [{s.unit}] in [{lo:g}, {hi:g}], 0 = today; "
                         f"{s.kind}s {moves}; range: {s.source}")
    return "\n".join(lines) + "\n"


def select(candidates: Sequence[Candidate], wanted: str | Sequence[str]) -> list[Candidate]:
    """The study's ``candidates``: all, or ids and families."""
    if wanted == "all":
        return list(candidates)
    ids = {c.id for c in candidates}
    families = {c.family for c in candidates}
    unknown = [w for w in wanted if w not in ids and w not in families]
    if unknown:
        raise InputError(f"candidates {', '.join(unknown)}: neither an id nor a family of "
                         f"the catalog (families: {', '.join(sorted(families))})")
    return [c for c in candidates if c.id in wanted or c.family in wanted]


def study_catalog(study: Study) -> tuple[list[str], list[Candidate]]:
    """The knee instances of a study's first trial and the catalog of the first (its model
    and ligament set): what a study's candidates are drawn from."""
    from .scenario import load_scenario
    first = load_scenario(study.trials[0].scenario, study.trials[0].overrides)
    knees = [n for n, s in first.instances.items() if s.unit == "knee"]
    if not knees:
        raise InputError(f"{study.trials[0].scenario}: no instance of unit 'knee'")
    return knees, knee_candidates(registry.get("knee").declare(
        **first.instances[knees[0]].unit_structure))
