"""Scenario files: what to couple, with which parameters and inputs, how to step, what to
record. Everything is checked before anything runs, and every problem found is reported
at once with its file, line and key."""
from __future__ import annotations

import copy
import difflib
import fnmatch
import json
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any, Iterable

import jsonschema
import yaml

from units import citations, registry
from units.contract import ParameterError
from units.errors import InputError

from . import inprocess
from .connections import Connection, ConnectionError_, Endpoint, algebraic_loops, resolve
from .simulator import VariableInfo
from .structure import needs_resolving
from .structure import resolve as resolve_structure
from .yamlfile import Document, YamlError, load

SCHEMA = json.loads(resources.files(__package__).joinpath("scenario.schema.json").read_text())
SCENARIOS_DIR = Path(str(resources.files("scenarios")))  # package data, installed or not
DEFAULT_SCENARIO = "mlr_deep_knee_bend"


class ScenarioError(InputError):
    """Everything wrong with a scenario, one problem per line."""

    def __init__(self, problems: list[str]) -> None:
        super().__init__("\n".join(problems))
        self.problems = problems


@dataclass
class InstanceSpec:
    name: str
    unit: str | None
    fmu: Path | None
    structure: dict[str, Any]
    parameters: dict[str, Any]
    decimation: int = 1
    backend: str = "fmu"
    #: ``structure`` with file-naming options read (``orchestrator.structure``)
    resolved_structure: dict[str, Any] | None = None

    @property
    def unit_structure(self) -> dict[str, Any]:
        return self.structure if self.resolved_structure is None else self.resolved_structure


@dataclass
class Scenario:
    path: Path
    document: Document
    instances: dict[str, InstanceSpec]
    tables: dict[str, dict[str, Any]]
    connections: list[Connection]
    algorithm: dict[str, Any]
    start_time: float
    stop_time: float
    step_size: float
    record: list[tuple[str, str]]
    record_every: int
    description: str = ""
    citations: list[str] = field(default_factory=list)
    variables: dict[str, dict[str, VariableInfo]] = field(default_factory=dict)
    #: (instance, contact pair) whose per-face pressure is recorded (in-process units only)
    pressure: list[tuple[str, str]] = field(default_factory=list)

    def resolved(self) -> dict[str, Any]:
        """The scenario as run: defaults filled in, overrides applied, paths absolute."""
        return {
            "kneecosim": 1, "source": str(self.path), "description": self.description,
            "citations": self.citations,
            "units": {n: {k: v for k, v in {
                "unit": s.unit, "fmu": str(s.fmu) if s.fmu else None,
                "structure": s.structure or None, "parameters": s.parameters,
                "decimation": s.decimation, "backend": s.backend if s.unit else None,
            }.items() if v is not None} for n, s in self.instances.items()},
            "tables": self.tables,
            "connections": [{"from": str(c.source), "to": str(c.target),
                             **({"transform": {"factor": c.factor, "offset": c.offset}}
                                if (c.factor, c.offset) != (1.0, 0.0) else {})}
                            for c in self.connections],
            "algorithm": self.algorithm, "start_time": self.start_time,
            "stop_time": self.stop_time, "step_size": self.step_size,
            "record": {"variables": [f"{i}.{v}" for i, v in self.record],
                       "every": self.record_every,
                       "pressure": [f"{i}.{p}" for i, p in self.pressure]},
        }


def find_scenario(name: str | None) -> Path:
    """A scenario by path, or by name among the project's ``scenarios/``."""
    if name is None:
        name = DEFAULT_SCENARIO
    path = Path(name)
    if path.suffix in (".yaml", ".yml") or path.exists():
        return path
    candidate = SCENARIOS_DIR / f"{name}.yaml"
    if candidate.exists():
        return candidate
    known = ", ".join(sorted(p.stem for p in SCENARIOS_DIR.glob("*.yaml")))
    raise ScenarioError([f"no scenario '{name}' (not a file; known scenarios: {known})"])


def split_endpoint(text: str) -> Endpoint:
    instance, _, variable = text.partition(".")
    return Endpoint(instance, variable)


def parse_override(text: str) -> tuple[str, str, Any]:
    """``INSTANCE.PARAMETER=VALUE`` -> (instance, parameter, value parsed as YAML)."""
    target, sep, raw = text.partition("=")
    instance, dot, parameter = target.strip().partition(".")
    if not sep or not dot or not instance or not parameter:
        raise ScenarioError([f"--set {text}: expected INSTANCE.PARAMETER=VALUE"])
    try:
        value = yaml.safe_load(raw) if raw.strip() else ""
    except yaml.YAMLError:
        value = raw
    if not isinstance(value, (int, float, str, bool)):
        value = raw
    return instance, parameter, value


def load_scenario(path: Path | str, overrides: Iterable[str] = ()) -> Scenario:
    """Read, validate and resolve a scenario; raise ScenarioError listing every problem."""
    path = Path(path)
    try:
        doc = load(path)
    except YamlError as exc:
        raise ScenarioError([str(exc)]) from None
    data = doc.data if doc.data is not None else {}
    if isinstance(data, dict) and data.get("record") == "all":  # short for {variables: all}
        data = {**data, "record": {"variables": "all"}}
    problems = schema_problems(doc, data)
    if problems:
        raise ScenarioError(problems)
    data = copy.deepcopy(data)
    for text in overrides:
        instance, parameter, value = parse_override(text)
        if instance not in data["units"]:
            raise ScenarioError([f"--set {text}: the scenario has no instance '{instance}'; "
                                 f"it has: {', '.join(data['units'])}"])
        data["units"][instance].setdefault("parameters", {})[parameter] = value
        doc.overridden[("units", instance, "parameters", parameter)] = f"--set {text.strip()}"
    return _resolve(path, doc, data, list(overrides))


def schema_problems(doc: Document, data: Any, schema: dict = SCHEMA) -> list[str]:
    """Every way ``data`` (read from ``doc``) breaks ``schema``, each at its file:line."""
    validator = jsonschema.Draft202012Validator(schema)
    problems = []
    for error in validator.iter_errors(data):
        path = tuple(error.absolute_path)
        if error.validator == "additionalProperties":  # at each unknown key's own line
            allowed = sorted(error.schema.get("properties", {}))
            for extra in sorted(set(error.instance) - set(allowed), key=str):
                close = difflib.get_close_matches(str(extra), allowed, n=1)
                hint = f"did you mean '{close[0]}'? " if close else ""
                problems.append((doc.line((*path, extra)),
                                 f"{doc.where((*path, extra))}: unknown key; {hint}expected "
                                 f"one of: {', '.join(allowed)}"))
        else:
            problems.append((doc.line(path), f"{doc.where(path)}: {_explain(error)}"))
    return [text for _, text in sorted(problems, key=lambda p: p[0])]


def _explain(error: jsonschema.ValidationError) -> str:
    if error.validator == "oneOf" and isinstance(error.instance, dict):
        options = [s["required"][0] for s in error.validator_value if "required" in s]
        if options:
            return f"give exactly one of: {', '.join(options)}"
    if error.validator == "enum":
        return f"{error.instance!r} is not one of: {', '.join(map(str, error.validator_value))}"
    if error.validator == "type":
        return f"expected {error.validator_value}, got {type(error.instance).__name__} " \
               f"{error.instance!r}"
    if error.validator == "pattern":
        return f"{error.instance!r} is not of the form INSTANCE.VARIABLE"
    if error.validator == "required":
        return error.message.replace("is a required property", "is required here")
    return error.message


def _resolve(path: Path, doc: Document, data: dict, overrides: list[str]) -> Scenario:
    problems: list[str] = []
    base = path.resolve().parent
    instances: dict[str, InstanceSpec] = {}
    variables: dict[str, dict[str, VariableInfo]] = {}
    for name, spec in data["units"].items():
        where = ("units", name)
        try:
            inst, table = _instance(name, spec, base, doc, where)
        except ScenarioError as exc:
            problems += exc.problems
            continue
        instances[name], variables[name] = inst, table
    tables = {}
    table_objects = {}
    for name, spec in (data.get("tables") or {}).items():
        if name in data["units"]:
            problems.append(f"{doc.where(('tables', name))}: the name '{name}' is also an "
                            "instance; tables and instances share one namespace")
            continue
        spec = dict(spec)
        for key in ("file", "model"):
            if key in spec:
                spec[key] = str((base / spec[key]).resolve())
        try:
            table_objects[name] = make_table(name, spec)
            tables[name] = spec
        except (OSError, ValueError) as exc:
            problems.append(f"{doc.where(('tables', name))}: {exc}")
    connections = []
    for i, c in enumerate(data.get("connections") or []):
        transform = c.get("transform") or {}
        connections.append(Connection(split_endpoint(c["from"]), split_endpoint(c["to"]),
                                      float(transform.get("factor", 1.0)),
                                      float(transform.get("offset", 0.0)),
                                      origin=doc.where(("connections", i))))
    if not problems:
        problems += _connection_problems(connections, variables, table_objects)
    start = float(data.get("start_time", 0.0))
    stop, step = float(data["stop_time"]), float(data["step_size"])
    if not problems:
        for c in connections:
            table = table_objects.get(c.source.instance)
            if table is not None:
                hold = tables[c.source.instance].get("extrapolation") == "hold"
                problems += [f"{c.origin}: {m}" for m in
                             table.profile_problems(c.source.variable, start, stop, hold)]
    steps = (stop - start) / step
    if stop <= start or abs(steps - round(steps)) > 1e-9 * max(1.0, steps):
        problems.append(f"{doc.where(('stop_time',))}: stop_time - start_time = "
                        f"{stop - start:g} s must be a positive whole number of step_size "
                        f"({step:g} s)")
    else:
        for name, inst in instances.items():
            if round(steps) % inst.decimation:
                problems.append(f"{doc.where(('units', name, 'decimation'))}: decimation "
                                f"{inst.decimation} does not divide the {round(steps)} steps")
    algorithm = dict(data.get("algorithm") or {})
    algorithm.setdefault("type", "jacobi")
    algorithm.setdefault("extrapolation", "zoh")
    if "order" in algorithm and sorted(algorithm["order"]) != sorted(data["units"]):
        problems.append(f"{doc.where(('algorithm', 'order'))}: must list every instance "
                        f"once: {', '.join(data['units'])}")
    record_spec = data.get("record") or {}
    record = _record(record_spec.get("variables", "all"), variables, doc, problems)
    pressure = []
    for k, text in enumerate(record_spec.get("pressure") or []):
        end = split_endpoint(text)
        inst = instances.get(end.instance)
        if inst is None or inst.unit is None or inst.backend != "inprocess":
            problems.append(f"{doc.where(('record', 'pressure', k))}: '{text}': per-face "
                            "pressure is read from a unit run in-process (FMI 2.0 variables "
                            f"are scalars): give instance '{end.instance}' 'backend: inprocess'")
        else:
            pressure.append((end.instance, end.variable))
    problems += [f"{doc.where(('citations', i))}: {citations.unknown(key)}"
                 for i, key in enumerate(data.get("citations") or [])
                 if key not in citations.REFERENCES]
    if problems:
        raise ScenarioError(problems)
    return Scenario(path, doc, instances, tables, connections, algorithm, start, stop, step,
                    record, int(record_spec.get("every", 1)), data.get("description", ""),
                    list(data.get("citations") or []), variables, pressure)


def _parameter_file(spec: dict, base: Path, doc: Document,
                    where: tuple) -> tuple[dict[str, Any], dict[str, str]]:
    """The ``parameters`` of the instance's ``parameter_file`` (a named set, such as one
    ``kneecosim calibrate`` writes), and where each is written; its other top-level keys
    (name, fit, provenance) describe the set and are not read."""
    if "parameter_file" not in spec:
        return {}, {}
    path = base / spec["parameter_file"]
    try:
        pdoc = load(path)
    except YamlError as exc:
        raise ScenarioError([f"{doc.where((*where, 'parameter_file'))}: {exc}"]) from None
    values = pdoc.data.get("parameters") if isinstance(pdoc.data, dict) else None
    if not isinstance(values, dict):
        raise ScenarioError([f"{pdoc.where(('parameters',))}: a parameter file needs a "
                             "mapping 'parameters:' of parameter names to values (used by "
                             f"{doc.where((*where, 'parameter_file'))})"])
    bad = [f"{pdoc.where(('parameters', key))}: expected a number, string or boolean, got "
           f"{type(value).__name__} {value!r}" for key, value in values.items()
           if not isinstance(value, (int, float, str, bool))]
    if bad:
        raise ScenarioError(bad)
    return values, {key: pdoc.where(("parameters", key)) for key in values}


def _instance(name: str, spec: dict, base: Path, doc: Document,
              where: tuple) -> tuple[InstanceSpec, dict[str, VariableInfo]]:
    own = spec.get("parameters") or {}
    from_file, origin = _parameter_file(spec, base, doc, where)
    params = {**from_file, **own}        # the scenario's own values (and --set) win

    def at(key: str) -> str:
        return doc.where((*where, "parameters", key)) if key in own else origin[key]

    structure = dict(spec.get("structure") or {})
    if "unit" in spec:
        try:
            unit_class = registry.get(spec["unit"])
        except InputError as exc:
            raise ScenarioError([f"{doc.where((*where, 'unit'))}: {exc.args[0]}"]) from None
        resolved_structure = None
        try:
            if needs_resolving(structure):
                resolved_structure = resolve_structure(structure, base)
            declaration = unit_class.declare(**(resolved_structure or structure))
        except (ParameterError, TypeError, ValueError, OSError) as exc:
            raise ScenarioError([f"{doc.where((*where, 'structure'))}: {exc}"]) from None
        problems = []
        resolved = {}
        inputs = {p.name for p in declaration.inputs}
        for key, value in params.items():
            try:
                if key in inputs:  # an unconnected input held at a start value
                    if isinstance(value, bool) or not isinstance(value, (int, float)):
                        raise ParameterError(f"input '{key}' takes a number, got {value!r}")
                    resolved[key] = float(value)
                    continue
                resolved[key] = declaration.parameter(key).check(value)
            except ParameterError as exc:
                problems.append(f"{at(key)}: instance '{name}' (unit {spec['unit']}): {exc}")
        if problems:
            raise ScenarioError(problems)
        inst = InstanceSpec(name, spec["unit"], None, structure, resolved,
                            int(spec.get("decimation", 1)), spec.get("backend", "fmu"),
                            resolved_structure)
        return inst, inprocess.variables_of(declaration)
    from .fmu import variables_of_file
    fmu = (base / spec["fmu"]).resolve()
    if structure:
        raise ScenarioError([f"{doc.where((*where, 'structure'))}: 'structure' applies to "
                             "kneecosim units only, not to an FMU given by path"])
    if spec.get("backend", "fmu") != "fmu":
        raise ScenarioError([f"{doc.where((*where, 'backend'))}: an FMU given by path runs "
                             "as an FMU"])
    try:
        table = variables_of_file(fmu)
    except Exception as exc:  # fmpy raises plain Exceptions for unreadable files
        raise ScenarioError([f"{doc.where((*where, 'fmu'))}: cannot read FMU {fmu}: {exc}"]) \
            from None
    problems = []
    for key, value in params.items():
        info = table.get(key)
        if info is None or info.causality not in ("parameter", "input"):
            problems.append(f"{at(key)}: {fmu.name} has no parameter or input '{key}'")
        elif isinstance(value, (int, float)) and not isinstance(value, bool) and (
                (info.min is not None and value < info.min)
                or (info.max is not None and value > info.max)):
            problems.append(f"{at(key)}: {key} = {value} is outside [{info.min}, "
                            f"{info.max}] declared by {fmu.name}")
    if problems:
        raise ScenarioError(problems)
    return InstanceSpec(name, None, fmu, {}, params, int(spec.get("decimation", 1))), table


def _grand_challenge_gait(spec: dict[str, Any]) -> Any:
    from .importers.grand_challenge import grand_challenge_gait_table
    if "model" not in spec:
        raise InputError("importer grand_challenge_gait needs 'model' (DM.osim: its implant "
                         "frames turn the file's poses into Grood & Suntay coordinates)")
    return grand_challenge_gait_table(Path(spec["file"]), Path(spec["model"]),
                                      float(spec.get("cycle_duration", 1.2)))


#: tables made by reading another tool's data (``importer:`` in a scenario's table)
TABLE_IMPORTERS = {"grand_challenge_gait": _grand_challenge_gait}


def make_table(name: str, spec: dict[str, Any]) -> Any:
    import numpy as np

    from .table_files import RawTable, read_table
    from .tables import Table
    if "importer" in spec:
        raw = TABLE_IMPORTERS[spec["importer"]](spec)
    elif "file" in spec:
        options = {"group": spec["group"]} if "group" in spec else {}
        raw = read_table(spec["file"], spec.get("format"), **options)
    else:
        data = spec["data"]
        lengths = {len(v) for v in data.values()}
        if len(lengths) != 1:
            raise InputError(f"table '{name}': inline columns differ in length "
                             f"({', '.join(f'{k}: {len(v)}' for k, v in data.items())})")
        raw = RawTable(np.asarray(data["time"], float),
                       {k: np.asarray(v, float) for k, v in data.items() if k != "time"},
                       {k: None for k in data if k != "time"}, f"inline table '{name}'", {})
    return Table(raw, units=spec.get("units"), time_unit=spec.get("time_unit", "s"),
                 interpolation=spec.get("interpolation", "linear"),
                 extrapolation=spec.get("extrapolation", "hold"), name=name)


def _connection_problems(connections: list[Connection],
                         variables: dict[str, dict[str, VariableInfo]],
                         tables: dict[str, Any]) -> list[str]:
    problems, seen = [], {}
    for c in connections:
        try:
            resolve(c, variables, tables)
        except ConnectionError_ as exc:
            problems.append(str(exc))
            continue
        if c.target in seen:
            problems.append(f"{c.origin}: input '{c.target}' is already connected at "
                            f"{seen[c.target]}")
        seen.setdefault(c.target, c.origin.split(": ")[0])
    if not problems:
        for loop in algebraic_loops(variables, connections):
            problems.append("algebraic loop: " + " -> ".join(loop) + ": every output on it "
                            "depends directly on an input of the same instant; put a unit "
                            "with state (a filter, a delay) in the loop")
    return problems


def _record(spec: Any, variables: dict[str, dict[str, VariableInfo]], doc: Document,
            problems: list[str]) -> list[tuple[str, str]]:
    if spec == "all":
        return [(i, v) for i, table in variables.items()
                for v, info in table.items() if info.causality == "output"]
    record = []
    for k, text in enumerate(spec):
        end = split_endpoint(text)
        if "*" in end.variable and end.instance in variables:
            # a pattern ("knee.ligament.*.force") stands for every output it matches
            found = [(end.instance, v) for v, info in variables[end.instance].items()
                     if info.causality == "output" and fnmatch.fnmatchcase(v, end.variable)]
            if not found:
                problems.append(f"{doc.where(('record', 'variables', k))}: '{text}' matches "
                                "no output of its instance")
            record += [r for r in found if r not in record]
            continue
        info = variables.get(end.instance, {}).get(end.variable)
        if end.instance not in variables:
            if end.instance in doc.data.get("units", {}):
                continue  # the instance itself is wrong: reported once, where it is declared
            problems.append(f"{doc.where(('record', 'variables', k))}: no instance "
                            f"'{end.instance}'")
        elif info is None or info.causality not in ("output", "input"):
            problems.append(f"{doc.where(('record', 'variables', k))}: '{text}' is not an "
                            "output or input of its instance")
        elif (end.instance, end.variable) not in record:   # a pattern may have named it
            record.append((end.instance, end.variable))
    return record
