"""The inputs of a laxity calibration (``calibrate``), read and checked before any run:
the targets (a CSV file ``angle,test,load,displacement``, every point one the scenario's rig
simulates) and the spec (a YAML file of bounds, each a real parameter of one instance,
inside its declared range, and the optimizer's options). Every problem is reported at once,
each naming its file and line or key (``CalibrationError``).
"""
from __future__ import annotations

import csv
import difflib
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

from units.errors import InputError
from units.rig.laxity import TESTS, LaxityRig

from .laxity import MEASURE
from .scenario import Scenario
from .yamlfile import YamlError, load

METHODS = ("differential_evolution", "dual_annealing")
DEFAULTS = {"method": "differential_evolution", "maxiter": 30, "popsize": 10, "seed": 0,
            "tol": 0.01}
#: the options each method takes
OPTIONS = {"differential_evolution": ("method", "maxiter", "popsize", "seed", "tol"),
           "dual_annealing": ("method", "maxiter", "seed")}
_COLUMNS = ("angle", "test", "load", "displacement")
_LOAD_TOLERANCE = 0.01
ANGLE_TOLERANCE = 1e-6


class CalibrationError(InputError):
    """Bad calibration input (targets, spec, log), one problem per line, each naming its
    file and line or key."""

    def __init__(self, problems: list[str]) -> None:
        super().__init__("\n".join(problems))
        self.problems = problems


@dataclass(frozen=True)
class Target:
    angle: float            # deg
    test: str
    load: float             # N or N·m, as applied
    displacement: float     # in ``unit``
    unit: str
    line: int               # in the targets file


@dataclass(frozen=True)
class Bound:
    name: str               # INSTANCE.PARAMETER
    min: float
    max: float
    unit: str


@dataclass(frozen=True)
class Spec:
    bounds: tuple[Bound, ...]
    optimizer: dict[str, Any]

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(b.name for b in self.bounds)


def read_targets(path: Path | str) -> list[Target]:
    """The measured points of a targets CSV; CalibrationError lists every bad row."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise CalibrationError([f"{path}: cannot read: {exc.strerror}"]) from None
    reader = csv.reader(text.splitlines())
    header = [h.strip() for h in next(reader, [])]
    missing = [c for c in _COLUMNS if c not in header]
    if missing:
        raise CalibrationError([f"{path}:1: missing column{'s' if len(missing) > 1 else ''} "
                                f"{', '.join(missing)}; the header must name "
                                f"{','.join(_COLUMNS)}"])
    column = {c: header.index(c) for c in _COLUMNS}
    targets, problems = [], []
    for row in reader:
        line = reader.line_num
        if not any(cell.strip() for cell in row):
            continue
        if len(row) != len(header):
            problems.append(f"{path}:{line}: {len(row)} values for {len(header)} columns")
            continue
        cells = {c: row[i].strip() for c, i in column.items()}
        test = cells["test"]
        if test not in TESTS:
            problems.append(f"{path}:{line}: test: unknown '{test}'; known: "
                            f"{', '.join(TESTS)}")
        numbers = {}
        for c in ("angle", "load", "displacement"):
            try:
                numbers[c] = float(cells[c])
            except ValueError:
                problems.append(f"{path}:{line}: {c}: '{cells[c]}' is not a number")
                continue
            if not math.isfinite(numbers[c]):
                problems.append(f"{path}:{line}: {c}: {cells[c]} is not a finite number")
        if test in TESTS and len(numbers) == 3 and all(map(math.isfinite, numbers.values())):
            targets.append(Target(numbers["angle"], test, numbers["load"],
                                  numbers["displacement"], MEASURE[test][1], line))
    if not targets and not problems:
        problems.append(f"{path}: no target points (only the header)")
    if problems:
        raise CalibrationError(problems)
    return targets


def instance_of(scenario: Scenario, unit: str) -> str:
    names = [n for n, s in scenario.instances.items() if s.unit == unit]
    if len(names) != 1:
        raise CalibrationError([f"{scenario.path}: a laxity calibration needs exactly one "
                                f"'unit: {unit}' instance; found {len(names) or 'none'}"
                                f"{': ' + ', '.join(names) if names else ''}"])
    return names[0]


def check_targets(targets: Sequence[Target], scenario: Scenario, path: Path | str) -> None:
    """Every target is a point the scenario's laxity rig simulates, under the same load."""
    rig = instance_of(scenario, "laxity")
    p = {**{q.name: q.default for q in LaxityRig.parameters},
         **scenario.instances[rig].parameters}
    angles = [float(a) for a in str(p["angles"]).split(",") if a.strip()]
    tests = [t.strip() for t in str(p["tests"]).split(",") if t.strip()]
    problems = []
    for t in targets:
        where = f"{path}:{t.line}"
        if not any(abs(t.angle - a) <= ANGLE_TOLERANCE for a in angles):
            problems.append(f"{where}: angle {t.angle:g}° is not one the scenario's rig "
                            f"('{rig}') holds: {', '.join(f'{a:g}' for a in angles)}")
        if t.test not in tests:
            problems.append(f"{where}: the scenario's rig ('{rig}') does not run the "
                            f"'{t.test}' test; it runs: {', '.join(tests)}")
            continue
        load = float(p[TESTS[t.test][2]])
        if abs(abs(t.load) - load) > _LOAD_TOLERANCE * load:
            problems.append(f"{where}: load {t.load:g} but the scenario's rig applies "
                            f"{load:g} for '{t.test}' ({rig}.{TESTS[t.test][2]})")
    if problems:
        raise CalibrationError(problems)


def read_spec(path: Path | str, scenario: Scenario) -> Spec:
    """The parameters to fit with their bounds, and the optimizer's settings; every name
    must be a real parameter of the scenario's instance and every bound inside its range."""
    path = Path(path)
    try:
        doc = load(path)
    except YamlError as exc:
        raise CalibrationError([str(exc)]) from None
    data = doc.data if isinstance(doc.data, dict) else {}
    problems = [f"{doc.where((key,))}: unknown key '{key}'; expected parameters, optimizer"
                for key in data if key not in ("parameters", "optimizer")]
    parameters = data.get("parameters")
    if not isinstance(parameters, dict) or not parameters:
        problems.append(f"{doc.where(('parameters',))}: 'parameters' must map one or more "
                        "INSTANCE.PARAMETER names to {min: .., max: ..}")
        parameters = {}
    bounds = []
    for name, bound in parameters.items():
        where = doc.where(("parameters", name))
        problem, found = _bound(str(name), bound, scenario)
        if problem:
            problems.append(f"{where}: {problem}")
        else:
            bounds.append(found)
    if len({b.name.partition(".")[0] for b in bounds}) > 1:
        problems.append(f"{doc.where(('parameters',))}: parameters of one instance only "
                        "(the calibrated set is that instance's parameter_file)")
    optimizer = data.get("optimizer") or {}
    if not isinstance(optimizer, dict):
        problems.append(f"{doc.where(('optimizer',))}: expected a mapping")
        optimizer = {}
    settings = {**DEFAULTS, **optimizer}
    if settings["method"] not in METHODS:
        problems.append(f"{doc.where(('optimizer', 'method'))}: '{settings['method']}' is "
                        f"not one of: {', '.join(METHODS)}")
    else:
        allowed = OPTIONS[settings["method"]]
        # dual annealing needs an iteration; differential evolution may stop at its first
        # population (maxiter 0)
        least = {"maxiter": int(settings["method"] == "dual_annealing"), "popsize": 1,
                 "seed": 0}
        for key, value in optimizer.items():
            where = doc.where(("optimizer", key))
            number = isinstance(value, (int, float)) and not isinstance(value, bool)
            whole = number and float(value).is_integer()
            if key not in allowed:
                problems.append(f"{where}: '{key}' is not an option of {settings['method']}; "
                                f"its options: {', '.join(allowed)}")
            elif key in least and not (whole and value >= least[key]):
                problems.append(f"{where}: expected a whole number ≥ {least[key]}, got "
                                f"{value!r}")
            elif key == "tol" and not (number and value >= 0):
                problems.append(f"{where}: expected a number ≥ 0, got {value!r}")
        settings = {k: int(v) if k in least else v for k, v in settings.items() if k in allowed}
    if problems:
        raise CalibrationError(problems)
    return Spec(tuple(bounds), settings)


def _bound(name: str, bound: Any, scenario: Scenario) -> tuple[str, Bound | None]:
    """(problem, None) or ("", the bound) for one spec entry."""
    instance, _, parameter = name.partition(".")
    if instance not in scenario.instances or not parameter:
        return (f"expected INSTANCE.PARAMETER with an instance of {scenario.path}: "
                f"{', '.join(scenario.instances)}"), None
    table = scenario.variables[instance]
    info = table.get(parameter)
    spec = scenario.instances[instance]
    what = f"instance '{instance}' ({'unit ' + spec.unit if spec.unit else spec.fmu})"
    if info is None or info.causality != "parameter":
        close = difflib.get_close_matches(parameter, [v for v, i in table.items()
                                                      if i.causality == "parameter"], 3)
        hint = f"; did you mean: {', '.join(close)}" if close else ""
        if spec.unit == "knee":
            hint += ("; the knee declares no ligament attachment offsets: its ligament "
                     "parameters are ligament.<bundle>.stiffness, reference_strain, "
                     "transition_strain and damping")
        return f"{what} has no parameter '{parameter}'{hint}", None
    if info.type != "Real":
        return f"{what}: '{parameter}' is a {info.type} parameter; only real ones are fitted", None
    if not isinstance(bound, dict) or set(bound) != {"min", "max"} or any(
            isinstance(v, bool) or not isinstance(v, (int, float)) for v in bound.values()):
        return "expected {min: NUMBER, max: NUMBER}", None
    lo, hi = float(bound["min"]), float(bound["max"])
    if not lo < hi:
        return f"min {lo:g} must be below max {hi:g}", None
    if (info.min is not None and lo < info.min) or (info.max is not None and hi > info.max):
        return (f"bounds [{lo:g}, {hi:g}] leave the range [{info.min}, {info.max}] "
                f"{what} declares for '{parameter}'"), None
    return "", Bound(name, lo, hi, info.unit or "1")
