"""From a validated scenario to a finished (or honestly failed) run with its results file.

``run_scenario`` is the one entry point the CLI, the tests and parallel studies share; a
perturbed repeat is ``run_scenario(path, overrides=["knee.x=..."])``, and built FMUs and
their extractions are reused across repeats in one process.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterable

from fmus.build import build_fmu
from units import registry

from .algorithms import make_algorithm
from .execution import Execution, Statistics
from .fmu import FMUSimulator, file_hash
from .inprocess import InProcessSimulator
from .results import Recorder
from .scenario import Scenario, load_scenario, make_table


@dataclass
class RunResult:
    scenario: Scenario
    results: Path | None
    statistics: Statistics


def fmu_for(scenario: Scenario, name: str) -> Path:
    spec = scenario.instances[name]
    if spec.fmu is not None:
        return spec.fmu
    return build_fmu(spec.unit, spec.structure, resolved=spec.resolved_structure)


def build_execution(scenario: Scenario, results: Path | str | None = None,
                    observers: Iterable[Any] = ()) -> tuple[Execution, Recorder | None]:
    simulators, hashes = {}, {}
    try:
        for name, spec in scenario.instances.items():
            if spec.unit is not None and spec.backend == "inprocess":
                simulators[name] = InProcessSimulator(registry.get(spec.unit), name,
                                                      spec.unit_structure)
                continue
            path = fmu_for(scenario, name)
            hashes[name] = file_hash(path)
            simulators[name] = FMUSimulator(path, name)
    except BaseException:
        for sim in simulators.values():
            sim.close()
        raise
    tables = {name: make_table(name, spec) for name, spec in scenario.tables.items()}
    algorithm_settings = {k: v for k, v in scenario.algorithm.items() if k != "order"}
    recorder = None
    observers = list(observers)
    if results is not None:
        recorder = Recorder(results, scenario.record, every=scenario.record_every,
                            pressure=scenario.pressure, metadata={
            "scenario": scenario.resolved(), "fmu_hashes": hashes,
            "algorithm": scenario.algorithm})
        observers.insert(0, recorder)
    execution = Execution(
        simulators, scenario.connections, algorithm=make_algorithm(algorithm_settings),
        step_size=scenario.step_size, stop_time=scenario.stop_time,
        start_time=scenario.start_time, tables=tables,
        start_values={n: s.parameters for n, s in scenario.instances.items()},
        decimation={n: s.decimation for n, s in scenario.instances.items()},
        observers=observers, order=scenario.algorithm.get("order"))
    return execution, recorder


def run_scenario(path: Path | str, results: Path | str | None = None,
                 overrides: Iterable[str] = (),
                 progress: Callable[[int, int], None] | None = None,
                 observers: Iterable[Any] = ()) -> RunResult:
    scenario = load_scenario(path, overrides)
    execution, _ = build_execution(scenario, results, observers)
    stats = execution.run(progress)
    return RunResult(scenario, Path(results) if results else None, stats)
