"""Per-call cost of each layer of one FMU macro step (PID controller FMU of pid_step.yaml): raw ctypes, fmpy API, FMUSimulator, Execution."""
from __future__ import annotations

import argparse
import shutil
import tempfile
import timeit
from pathlib import Path

import orchestrator.fmu  # noqa: F401  (installs pythonfmu before any FMU)
from orchestrator.run import build_execution
from orchestrator.scenario import load_scenario

from fmpy.fmi2 import fmi2Real, fmi2ValueReference

from _common import PID_STEP, load, machine, median, scenario_copy, table


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--number", type=int, default=20_000, help="calls per repeat")
    ap.add_argument("--repeats", type=int, default=7, help="repeats (median reported)")
    args = ap.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="kneecosim_bench_"))
    scenario = load_scenario(scenario_copy(PID_STEP, tmp, "hot", stop_time=1e9))
    ex, _ = build_execution(scenario)
    ex.initialize()
    for instance in ex.order:  # a second sample in every history: linear reads interpolate
        ex.publish(instance, 1)
    name = "controller"
    sim = ex.simulators[name]
    c, f = sim._c, sim._fmu
    vr_in, vr_out = sim._vr["loop.measurement"], sim._vr["loop.output"]
    vin, vout = (fmi2ValueReference * 1)(vr_in), (fmi2ValueReference * 1)(vr_out)
    buf = (fmi2Real * 1)()
    setter, getter = ex.feeds[name].setter, ex.history[name].get
    u = ex.inputs_at(name, 0.0, False)
    h = scenario.step_size
    clock = [0.0]

    def step_time() -> float:  # a fresh time each call, as a run has
        clock[0] += h
        return clock[0]

    cases = [
        ("raw ctypes fmi2SetReal (1 value)", "FMI floor", lambda: sim._set_real(c, vin, 1, buf)),
        ("raw ctypes fmi2DoStep", "FMI floor", lambda: sim._do_step(c, step_time(), h, 1)),
        ("raw ctypes fmi2GetReal (1 value)", "FMI floor", lambda: sim._get_real(c, vout, 1, buf)),
        ("fmpy FMU2Slave.setReal([vr], [v])", "fmpy API", lambda: f.setReal([vr_in], [0.0])),
        ("fmpy FMU2Slave.doStep(t, h)", "fmpy API", lambda: f.doStep(step_time(), h)),
        ("fmpy FMU2Slave.getReal([vr])", "fmpy API", lambda: f.getReal([vr_out])),
        ("FMUSimulator input setter", "fmu.py", lambda: setter(u)),
        ("FMUSimulator.step", "fmu.py", lambda: sim.step(step_time(), h)),
        ("FMUSimulator output getter (3 outputs)" if len(ex.history[name].names) > 1
         else "FMUSimulator output getter (1 output)", "fmu.py", lambda: getter()),
        ("Execution.inputs_at (ZOH)", "execution.py", lambda: ex.inputs_at(name, 0.0, False)),
        ("Execution.inputs_at (linear)", "execution.py", lambda: ex.inputs_at(name, 0.0, True)),
        ("Execution.set_inputs", "execution.py", lambda: ex.set_inputs(name, u)),
        ("Execution.advance (inputs + set + doStep)", "execution.py",
         lambda: ex.advance(name, 1)),
        ("Execution.publish (getReal + history)", "execution.py", lambda: ex.publish(name, 1)),
        ("Jacobi.step, both FMUs", "algorithms.py", lambda: ex.algorithm.step(ex, 1)),
    ]
    print(f"machine: {machine()}")
    print(f"load before: {load()}")
    print(f"{args.number} calls x {args.repeats} repeats each, median µs per call\n")
    runs: list[list[float]] = [[] for _ in cases]
    for _ in range(args.repeats):  # round robin: a burst of other load hits every case alike
        for k, (_, _, fn) in enumerate(cases):
            runs[k].append(timeit.timeit(fn, number=args.number))
    rows = [[label, layer, f"{median(r) / args.number * 1e6:.2f}"]
            for (label, layer, _), r in zip(cases, runs)]
    print(table(["call", "layer", "µs/call"], rows))
    print(f"load after: {load()}")
    for s in ex.simulators.values():
        s.terminate()
        s.close()
    shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
