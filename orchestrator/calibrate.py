"""Laxity calibration (dissertation Ch4, after Harris et al. 2016): the knee parameters that
make a laxity scenario reproduce measured load-displacement points, by a global optimizer
whose evaluations fan out over a Dask cluster.

Inputs. The scenario is a laxity scenario (a ``unit: laxity`` rig and a ``unit: knee``,
as ``scenarios/laxity.yaml``). The targets are a CSV file with the header
``angle,test,load,displacement``: flexion in deg, a rig test name, the load as applied (N or
N·m, signed) and the displacement from the rest position at that angle in the unit of
``orchestrator.laxity.MEASURE`` (mm for anterior/posterior, deg for the rotations). Every
target must be a point the scenario's rig simulates (its angle among the rig's ``angles``,
its test among its ``tests``, its load within 1 % of the rig's; both read and checked before
any run by ``calibration_inputs``). The spec is a YAML file::

    parameters:                      # INSTANCE.PARAMETER, each a real parameter of one
      knee.ligament.PCLal.reference_strain: {min: -0.06, max: 0.0}   # instance, bounds
    optimizer:                       # inside the parameter's declared range
      method: differential_evolution # or dual_annealing
      maxiter: 30                    # generations (DE) or annealing iterations
      popsize: 10                    # DE: population = max(5, popsize × parameters)
      seed: 0                        # fixed by default: a rerun (and a resume) repeats it
      tol: 0.01                      # DE: stop when the population's costs agree this well

Cost. ``sqrt(mean_i(((simulated_i - measured_i) / scale_i)²))`` over the target points,
with scale 1 mm for translations and 1 deg for rotations (``SCALE``): an RMS in which a
millimetre and a degree weigh the same. An evaluation that fails (the run raised, e.g.
RunFailed when the knee diverged, or gave no or a non-finite point) costs ``PENALTY`` and is
logged with its error; it never stops the calibration.

Optimizer. Parameters are normalised to [0, 1] inside the optimizer. Differential evolution
runs with ``updating='deferred'`` and a map-like ``workers``, so each generation's trial
vectors are evaluated at once (in parallel on a cluster), in the same order whatever runs
them: the same seed gives the same answer in-process and on any cluster. Dual annealing is
sequential. Neither polishes with a gradient method (``polish=False``,
``no_local_search=True``): finite differences of a simulated cost are dominated by its
numerical noise.

Evaluations run in-process (``workers=0``, no Dask), on a ``LocalCluster`` of ``workers``
single-threaded processes, or on an existing cluster (``scheduler``; its workers need
kneecosim installed and the scenario's files at the same paths). A worker that dies
costs only the task it was running: the scheduler reruns it elsewhere (up to Dask's
``allowed-failures``; past that the evaluation is logged as failed).

Log. Every finished evaluation is appended to an HDF5 file and flushed as it arrives:
datasets ``parameters`` (evaluations × parameters, physical values), ``cost``,
``residuals`` (evaluations × points, (simulated − measured)/scale, NaN when failed),
``status`` (ok | failed), ``error`` and ``wall`` (s); attributes name the parameters and
identify the problem (scenario, targets, evaluation). Restarted on the same log, a
calibration takes every vector already there (to 1e-12 of its bounds' width) from it instead
of rerunning it: the optimizer, seeded alike, retraces its path and ends with the same answer.

Output (``output``): ``<name>.yaml``, the calibrated set, usable by a scenario instance as
``parameter_file:`` (its ``parameters`` mapping; the rest records bounds, fit and
provenance), and ``fit.md`` / ``fit.json``, measured against simulated per point.
"""
from __future__ import annotations

import datetime
import functools
import hashlib
import json
import math
import re
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

import h5py
import numpy as np
import yaml

from units.errors import InputError

from .calibration_inputs import (
    ANGLE_TOLERANCE,
    CalibrationError,
    Spec,
    Target,
    check_targets,
    instance_of,
    read_spec,
    read_targets,
)
from .laxity import laxity_points
from .pool import make_pool
from .scenario import Scenario, load_scenario

#: divisor of each point's residual, by the point's unit (see the module docstring)
SCALE = {"mm": 1.0, "deg": 1.0}
#: cost of an evaluation that failed: far above any fit, finite for the optimizer
PENALTY = 1e6
#: two parameter vectors are the same evaluation when they agree to this fraction of the
#: bounds' width (what survives the round trip through the log)
SAME = 1e-12
#: evaluate(values by INSTANCE.PARAMETER) -> the simulated displacement at each target
#: point, in target order and the targets' units
Evaluate = Callable[[dict[str, float]], Sequence[float]]


class CalibrationFailed(RuntimeError):
    """Every evaluation of a calibration failed: there is nothing to report as a fit."""


@dataclass(frozen=True)
class Evaluation:
    values: tuple[float, ...]       # physical, in the spec's order
    cost: float
    residuals: tuple[float, ...]    # (simulated - measured) / scale per point; NaN if failed
    status: str                     # ok | failed
    error: str = ""
    wall: float = math.nan          # s


@dataclass(frozen=True)
class PointFit:
    angle: float
    test: str
    load: float
    unit: str
    measured: float
    simulated: float
    residual: float                 # (simulated - measured) / scale


@dataclass
class CalibrationResult:
    name: str
    parameters: dict[str, float]               # the best vector, by INSTANCE.PARAMETER
    bounds: dict[str, tuple[float, float]]
    cost: float
    points: list[PointFit]
    evaluations: int                           # the optimizer's, reused ones included
    computed: int                              # run by this call
    reused: int                                # not run: in the log, or a repeated trial
    failed: int                                # of the optimizer's, reused ones included
    message: str                               # the optimizer's
    files: dict[str, Path] = field(default_factory=dict)   # set, fit_md, fit_json, log


def sha256(path: Path | str) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


@dataclass(frozen=True)
class LaxityModel:
    """The default evaluation: run the scenario with the values set (as ``--set``) and read
    its laxity points at the targets' (angle, test)."""
    scenario: Path
    knee: str
    points: tuple[tuple[float, str], ...]

    def __call__(self, values: dict[str, float]) -> list[float]:
        from .run import run_scenario
        overrides = [f"{name}={value!r}" for name, value in values.items()]
        with tempfile.TemporaryDirectory(prefix="kneecosim_calibrate_") as tmp:
            results = Path(tmp) / "run.h5"
            run_scenario(self.scenario, results, overrides)
            simulated = laxity_points(results, self.knee)
        out = []
        for angle, test in self.points:
            match = [p.displacement for p in simulated
                     if p.test == test and abs(p.angle - angle) <= ANGLE_TOLERANCE]
            if not match:
                raise InputError(f"the run has no {test} point at {angle:g}°")
            out.append(match[0])
        return out


def _identity(scenario: Scenario, targets: Path, names: Sequence[str],
              evaluate: Evaluate | None) -> dict[str, str]:
    """What a log's costs depend on: a log written for another problem is refused."""
    resolved = {k: v for k, v in scenario.resolved().items() if k != "source"}
    label = "laxity scenario" if evaluate is None else (
        getattr(evaluate, "__qualname__", None) or type(evaluate).__qualname__)
    return {"scenario_sha256": hashlib.sha256(json.dumps(resolved, sort_keys=True,
                                                         default=str).encode()).hexdigest(),
            "targets_sha256": sha256(targets), "parameters": json.dumps(list(names)),
            "evaluation": label}


class EvaluationLog:
    """The HDF5 log of one calibration problem's evaluations (see the module docstring)."""

    def __init__(self, path: Path, names: Sequence[str], n_points: int,
                 identity: dict[str, str], widths: Sequence[float]) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        try:
            self.file = h5py.File(path, "a")
        except OSError as exc:
            raise CalibrationError([f"{path}: cannot open the log ({exc}); is another "
                                    "calibration writing it?"]) from None
        f = self.file
        if "kneecosim_calibration_log" not in f.attrs and (len(f) or len(f.attrs)):
            f.close()
            raise CalibrationError([f"{path}: an HDF5 file that is not a calibration log; "
                                    "give a new log file"])
        if "kneecosim_calibration_log" not in f.attrs:
            n = len(names)
            f.create_dataset("parameters", (0, n), "f8", maxshape=(None, n), chunks=True)
            f.create_dataset("residuals", (0, n_points), "f8", maxshape=(None, n_points),
                             chunks=True)
            for name, dtype in (("cost", "f8"), ("wall", "f8"), ("status", h5py.string_dtype()),
                                ("error", h5py.string_dtype())):
                f.create_dataset(name, (0,), dtype, maxshape=(None,), chunks=True)
            f.attrs["kneecosim_calibration_log"] = 1
            f.attrs.update(identity)
            f.flush()
        else:
            differ = [k for k, v in identity.items() if f.attrs.get(k) != v]
            if differ:
                f.close()
                raise CalibrationError([f"{path}: this log belongs to another calibration "
                                        f"({', '.join(differ)} differ); give a new log file"])
        self.widths = np.asarray(widths, float)
        self.entries = _rows(f)
        self._values = np.array([e.values for e in self.entries], float).reshape(-1, len(names))

    def find(self, values: Sequence[float]) -> Evaluation | None:
        if not len(self._values):
            return None
        same = np.all(np.abs(self._values - np.asarray(values)) <= SAME * self.widths, axis=1)
        hits = np.flatnonzero(same)
        return self.entries[hits[0]] if hits.size else None

    def append(self, e: Evaluation) -> None:
        f, k = self.file, len(self.entries)
        for name, value in (("parameters", e.values), ("residuals", e.residuals),
                            ("cost", e.cost), ("wall", e.wall), ("status", e.status),
                            ("error", e.error)):
            f[name].resize(k + 1, axis=0)
            f[name][k] = value
        f.flush()   # an interrupted calibration keeps every evaluation it finished
        self.entries.append(e)
        self._values = np.vstack([self._values, e.values])

    def close(self) -> None:
        self.file.close()


def _rows(f: h5py.File) -> list[Evaluation]:
    status, error = f["status"].asstr()[:], f["error"].asstr()[:]
    return [Evaluation(tuple(map(float, v)), float(c), tuple(map(float, r)), s, e, float(w))
            for v, c, r, s, e, w in zip(f["parameters"][:], f["cost"][:], f["residuals"][:],
                                        status, error, f["wall"][:])]


def read_log(path: Path | str) -> tuple[list[str], list[Evaluation]]:
    """The parameter names and every evaluation of a calibration log, in arrival order."""
    with h5py.File(path, "r") as f:
        return json.loads(f.attrs["parameters"]), _rows(f)


#: what one evaluation gives back: (simulated displacements or None, error, wall s)
Outcome = tuple[list[float] | None, str, float]


def _run_one(evaluate: Evaluate, names: Sequence[str], values: Sequence[float]) -> Outcome:
    """One evaluation where it runs, in-process or on a worker."""
    start = time.perf_counter()
    try:
        simulated = [float(v) for v in evaluate(dict(zip(names, values)))]
        error = ""
    except Exception as exc:   # a failed run costs a penalty, never the calibration
        simulated, error = None, f"{type(exc).__name__}: {exc}"
    return simulated, error, time.perf_counter() - start


class _Objective:
    """The cost of normalised vectors, through the log (already evaluated: reused) and the
    pool (new: run, logged as each finishes)."""

    def __init__(self, spec: Spec, targets: Sequence[Target], log: EvaluationLog, pool: Any,
                 progress: Callable[[int, int], None] | None, total: int) -> None:
        self.lo = np.array([b.min for b in spec.bounds])
        self.hi = np.array([b.max for b in spec.bounds])
        self.measured = np.array([t.displacement for t in targets])
        self.scale = np.array([SCALE[t.unit] for t in targets])
        self.targets, self.log, self.pool = targets, log, pool
        self.progress, self.total = progress, total
        self.done = self.computed = self.reused = self.failed = 0

    def physical(self, unit: Sequence[float]) -> tuple[float, ...]:
        # clipped: lo + 1·(hi - lo) may round past a bound that is the parameter's limit
        x = np.clip(self.lo + np.asarray(unit, float) * (self.hi - self.lo), self.lo, self.hi)
        return tuple(float(v) for v in x)

    def __call__(self, unit: Sequence[float]) -> float:
        return self.map(None, [unit])[0]

    def map(self, func: Any, population: Sequence[Sequence[float]]) -> list[float]:
        """Differential evolution's map-like ``workers``: a generation at once. scipy hands
        over its wrapper of this objective as ``func``; the batch goes through the log and
        the pool instead, so vectors already logged are not rerun."""
        vectors = [self.physical(u) for u in population]
        costs: list[float | None] = [None] * len(vectors)
        batch: list[tuple[float, ...]] = []
        wanted: dict[tuple[float, ...], list[int]] = {}
        for i, x in enumerate(vectors):
            hit = self.log.find(x)
            if hit is not None:
                costs[i] = hit.cost
                self.reused += 1
                self._tick(hit)
            elif x in wanted:           # the same trial twice in one generation
                wanted[x].append(i)
                self.reused += 1
            else:
                wanted[x] = [i]
                batch.append(x)

        def done(k: int, outcome: Outcome) -> None:
            e = self._evaluation(batch[k], outcome)
            self.log.append(e)
            self.computed += 1
            for i in wanted[batch[k]]:
                costs[i] = e.cost
                self._tick(e)

        self.pool.run([(x,) for x in batch], done, _lost)
        return [float(c) for c in costs]

    def _tick(self, e: Evaluation) -> None:
        self.done += 1
        self.failed += e.status != "ok"
        if self.progress is not None:
            self.progress(self.done, max(self.total, self.done))

    def _evaluation(self, values: tuple[float, ...], outcome: Outcome) -> Evaluation:
        simulated, error, wall = outcome
        n = len(self.targets)
        if simulated is not None and len(simulated) != n:
            error = f"the evaluation gave {len(simulated)} values for {n} target points"
        elif simulated is not None and not all(map(math.isfinite, simulated)):
            bad = next(t for t, s in zip(self.targets, simulated) if not math.isfinite(s))
            error = f"non-finite displacement at {bad.test} {bad.angle:g}°"
        if error:
            return Evaluation(values, PENALTY, (math.nan,) * n, "failed", error, wall)
        residuals = (np.asarray(simulated) - self.measured) / self.scale
        return Evaluation(values, float(np.sqrt(np.mean(residuals ** 2))),
                          tuple(float(r) for r in residuals), "ok", "", wall)


def _lost(exc: BaseException) -> Outcome:
    return None, f"{type(exc).__name__}: {exc}", math.nan


def _budget(spec: Spec) -> int:
    """The optimizer's most evaluations (the progress total; it may stop sooner)."""
    n, o = len(spec.bounds), spec.optimizer
    if o["method"] == "differential_evolution":
        return (o["maxiter"] + 1) * max(5, o["popsize"] * n)
    return 1 + 2 * n * o["maxiter"]


def _optimize(spec: Spec, objective: _Objective) -> Any:
    from scipy.optimize import differential_evolution, dual_annealing
    o, unit = spec.optimizer, [(0.0, 1.0)] * len(spec.bounds)
    if o["method"] == "differential_evolution":
        return differential_evolution(objective, unit, maxiter=o["maxiter"],
                                      popsize=o["popsize"], tol=o["tol"], seed=o["seed"],
                                      polish=False, updating="deferred", workers=objective.map)
    return dual_annealing(objective, unit, maxiter=o["maxiter"], seed=o["seed"],
                          no_local_search=True)


def calibrate(scenario: Path | str, targets: Path | str, spec: Path | str,
              output: Path | str | None = None, *, workers: int = 2,
              scheduler: str | None = None, log: Path | str | None = None,
              name: str | None = None, evaluate: Evaluate | None = None,
              progress: Callable[[int, int], None] | None = None) -> CalibrationResult:
    """Fit the spec's parameters of ``scenario`` to the ``targets`` (see the module
    docstring). ``workers=0`` evaluates in-process without Dask; ``scheduler`` (an address)
    uses that cluster instead of a LocalCluster of ``workers`` processes. ``output``
    defaults to ``results/<name>``, ``log`` to ``<output>/evaluations.h5``, ``name`` to
    ``Calibrated<YYYYMMDD>``. ``evaluate`` replaces running the scenario (it must be
    picklable to run on a cluster); ``progress(done, total)`` follows the evaluations."""
    scenario, targets_path, spec_path = Path(scenario), Path(targets), Path(spec)
    name = name or f"Calibrated{datetime.date.today():%Y%m%d}"
    if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_.-]*", name):
        raise CalibrationError([f"name '{name}': letters, digits, '_', '.', '-' only "
                                "(it names the set's file)"])
    if workers < 0:
        raise CalibrationError([f"workers = {workers}: give 0 (in-process) or more"])
    base = load_scenario(scenario)
    points = read_targets(targets_path)
    check_targets(points, base, targets_path)
    problem = read_spec(spec_path, base)
    output = Path(output) if output is not None else Path("results") / name
    log_path = Path(log) if log is not None else output / "evaluations.h5"
    default = evaluate is None
    if default:
        evaluate = LaxityModel(scenario.resolve(), instance_of(base, "knee"),
                               tuple((t.angle, t.test) for t in points))
    widths = [b.max - b.min for b in problem.bounds]
    elog = EvaluationLog(log_path, problem.names, len(points),
                         _identity(base, targets_path, problem.names,
                                   None if default else evaluate), widths)
    pool = None
    try:
        if default and scheduler is None and workers > 0:
            _build_fmus(base)   # once here, not once per worker
        pool = make_pool(functools.partial(_run_one, evaluate, problem.names), workers,
                         scheduler)
        objective = _Objective(problem, points, elog, pool, progress, _budget(problem))
        res = _optimize(problem, objective)
        best = elog.find(objective.physical(res.x))
    finally:
        if pool is not None:
            pool.close()
        elog.close()
    if best.status != "ok":
        first = next((e.error for e in elog.entries if e.status != "ok"), "")
        raise CalibrationFailed(f"every evaluation failed (see {log_path}); the first: {first}")
    fits = [PointFit(t.angle, t.test, t.load, t.unit, t.displacement,
                     t.displacement + r * SCALE[t.unit], r)
            for t, r in zip(points, best.residuals)]
    result = CalibrationResult(
        name, dict(zip(problem.names, best.values)),
        {b.name: (b.min, b.max) for b in problem.bounds}, best.cost, fits, int(res.nfev),
        objective.computed, objective.reused, objective.failed, str(res.message))
    result.files = _write(result, problem, scenario, targets_path, spec_path, output, log_path)
    return result


def _build_fmus(scenario: Scenario) -> None:
    from .run import fmu_for
    for instance, spec in scenario.instances.items():
        if spec.unit is not None and spec.backend == "fmu":
            fmu_for(scenario, instance)


def _write(result: CalibrationResult, spec: Spec, scenario: Path, targets: Path,
           spec_path: Path, output: Path, log: Path) -> dict[str, Path]:
    from .results import git_revision, package_versions
    output.mkdir(parents=True, exist_ok=True)
    instance = spec.names[0].partition(".")[0]
    cost_text = ("RMS over the points of (simulated - measured) / scale; scale 1 mm for "
                 "translations, 1 deg for rotations")
    fit = {"cost": result.cost, "cost_definition": cost_text,
           "evaluations": result.evaluations, "computed": result.computed,
           "reused": result.reused, "failed": result.failed,
           "optimizer": dict(spec.optimizer), "message": result.message,
           "points": [{"angle": p.angle, "test": p.test, "load": p.load, "unit": p.unit,
                       "measured": p.measured, "simulated": p.simulated,
                       "residual": p.residual} for p in result.points]}
    fitted = {b.name: {"value": result.parameters[b.name], "min": b.min, "max": b.max,
                       "unit": b.unit} for b in spec.bounds}
    document = {
        "name": result.name,
        "description": f"laxity calibration of instance '{instance}' of {scenario.name} "
                       "(kneecosim calibrate); a scenario uses it as that instance's "
                       "parameter_file",
        "base_scenario": str(scenario.resolve()),
        "instance": instance,
        # what parameter_file reads: the instance's own parameter names
        "parameters": {n.partition(".")[2]: v["value"] for n, v in fitted.items()},
        "bounds": {n.partition(".")[2]: {k: v[k] for k in ("min", "max", "unit")}
                   for n, v in fitted.items()},
        "fit": fit,
        "provenance": {
            "targets": {"file": str(targets.resolve()), "sha256": sha256(targets)},
            "spec": {"file": str(spec_path.resolve()), "sha256": sha256(spec_path)},
            "scenario": {"file": str(scenario.resolve()), "sha256": sha256(scenario)},
            "log": str(log.resolve()),
            "kneecosim_revision": git_revision(),
            "packages": package_versions(),
            "created": datetime.datetime.now(datetime.timezone.utc).isoformat(
                timespec="seconds"),
        },
    }
    files = {"set": output / f"{result.name}.yaml", "fit_md": output / "fit.md",
             "fit_json": output / "fit.json", "log": log}
    files["set"].write_text(yaml.safe_dump(document, sort_keys=False, allow_unicode=True))
    files["fit_json"].write_text(json.dumps({"name": result.name, "parameters": fitted, **fit},
                                            indent=2))
    files["fit_md"].write_text(_markdown(result, spec, cost_text))
    return files


def _markdown(result: CalibrationResult, spec: Spec, cost_text: str) -> str:
    lines = [f"# {result.name}", "",
             f"Cost {result.cost:.4g} ({cost_text}) after {result.evaluations} evaluations "
             f"({result.computed} run, {result.reused} reused from the log or repeated); "
             f"optimizer: {result.message}", "",
             "| parameter | value | min | max | unit |", "| --- | ---: | ---: | ---: | --- |"]
    for b in spec.bounds:
        lines.append(f"| {b.name} | {result.parameters[b.name]:.6g} | {b.min:g} | {b.max:g} "
                     f"| {b.unit} |")
    lines += ["", "| angle (deg) | test | load | measured | simulated | residual | unit |",
              "| ---: | --- | ---: | ---: | ---: | ---: | --- |"]
    for p in result.points:
        lines.append(f"| {p.angle:g} | {p.test} | {p.load:g} | {p.measured:.3f} | "
                     f"{p.simulated:.3f} | {p.residual:+.3f} | {p.unit} |")
    return "\n".join(lines) + "\n"
