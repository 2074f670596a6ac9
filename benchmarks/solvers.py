"""The knee's two solvers side by side, whole ``kneecosim run`` processes: laxity and passive
flexion explicit against quasi-static, and the explicit MLR deep knee bend against real time
— each optionally against a baseline tree (e.g. the previous commit) run the same way.

    .venv/bin/python benchmarks/solvers.py --quick                 # ~6 min
    .venv/bin/python benchmarks/solvers.py --repeats 3             # ~45 min, full scenarios
    git worktree add /tmp/base HEAD~1
    .venv/bin/python benchmarks/solvers.py --quick --baseline /tmp/base

Every run is a fresh process (``python -c 'from orchestrator.cli import entry'`` with
``PYTHONPATH`` set to the tree it measures) writing its results file, so the time includes
what a user waits for: start-up, FMU loading, geometry, every step, the results file. Each
tree gets its own FMU cache, warmed by one untimed short run (FMU build, numba compilation,
extraction), so the timed runs measure the steady state a second run sees. Variants run
round robin (repeat 1 of every variant, then repeat 2, ...) so drift hits all alike. Quoted:
median wall time, the spread of the repeats, the time of the same run stopped after one
macro step (what a run costs besides stepping: start-up, FMU loading, geometry, the results
file and its plot), and the ratios the issue asks for (laxity and passive flexion explicit
/ quasi-static, whole runs and less their one-step times; MLR wall / simulated time). With a baseline, each variant's results are also compared with the baseline's:
the largest difference of the TF and PF coordinates (deg, mm) and of the quadriceps force
(% of its peak) over the run. The quasi-static solver's cost is per macro step and the
explicit one's per simulated second (its sub-steps), so the quasi-static variants run both
at the explicit scenarios' 10 ms step and at 50 ms (10 load increments per laxity ramp,
0.75 deg of passive flexion per step). ``--quick`` shortens the runs (laxity: the 0 deg block,
10.5 s; passive flexion 0-60 deg, 4 s; MLR the first 5 s).

Timings are never asserted anywhere; see benchmarks/README.md for what was measured.
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import h5py
import numpy as np
import yaml
from _common import REPO, load, machine, median, scenario_copy, spread, table

#: name, shipped scenario, --set overrides, stop time (full, quick), macro step (None: the
#: scenario's)
VARIANTS = (
    ("laxity explicit", "laxity", ("knee.solver=explicit",), (52.5, 10.5), 0.01),
    ("laxity quasi-static", "laxity", ("knee.solver=quasi_static",), (52.5, 10.5), 0.01),
    ("laxity quasi-static 50 ms", "laxity", ("knee.solver=quasi_static",), (52.5, 10.5),
     0.05),
    ("passive flexion explicit", "passive_flexion", ("knee.solver=explicit",), (8.0, 4.0),
     0.01),
    ("passive flexion quasi-static", "passive_flexion", ("knee.solver=quasi_static",),
     (8.0, 4.0), 0.01),
    ("passive flexion quasi-static 50 ms", "passive_flexion", ("knee.solver=quasi_static",),
     (8.0, 4.0), 0.05),
    ("MLR explicit", "mlr_deep_knee_bend", ("knee.solver=explicit",), (10.0, 5.0), None),
)
#: where a scenario's settle phase ends (s): the MLR's 2 s at the 3.5 mm preload, whose
#: start-up transient the report's peaks leave out too
SETTLED = {"MLR explicit": 2.0}
COMPARED = ("tf.flexion", "tf.varus", "tf.internal", "tf.lateral", "tf.anterior",
            "tf.superior", "pf.flexion", "pf.rotation", "pf.tilt", "pf.lateral",
            "pf.anterior", "pf.superior")


def run(tree: Path, cache: Path, scenario: Path, sets: tuple[str, ...], out: Path) -> float:
    env = {**os.environ, "PYTHONPATH": str(tree), "KNEECOSIM_CACHE": str(cache)}
    command = [sys.executable, "-c", "from orchestrator.cli import entry; entry()", "run",
               str(scenario), "-o", str(out), "--quiet"]
    for s in sets:
        command += ["--set", s]
    t0 = time.perf_counter()
    done = subprocess.run(command, env=env, cwd=tree, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if done.returncode != 0:
        raise SystemExit(f"{scenario.name} {' '.join(sets)} in {tree} failed "
                         f"(rc {done.returncode}):\n{done.stderr[-3000:]}")
    return wall


def differences(a: Path, b: Path, start: float = 0.0) -> tuple[float, float, float]:
    """Largest |a − b| over the common times from ``start`` on: rotations (deg),
    translations (mm), and the quadriceps force in % of its peak (nan when either file
    lacks it)."""
    with h5py.File(a, "r") as fa, h5py.File(b, "r") as fb:
        ta, tb = fa["time"][:], fb["time"][:]
        n = min(ta.size, tb.size)
        keep = ta[:n] >= start - 1e-9
        rot = tra = 0.0
        for name in COMPARED:
            key = f"knee/{name}"
            if key not in fa or key not in fb:
                continue
            d = np.max(np.abs(fa[key][:n] - fb[key][:n])[keep])
            if name.split(".")[1] in ("flexion", "varus", "internal", "rotation", "tilt"):
                rot = max(rot, float(np.degrees(d)))
            else:
                tra = max(tra, float(d * 1e3))
        quad = float("nan")
        key = "knee/quadriceps.force"
        if key in fa and key in fb:
            peak = float(np.max(np.abs(fb[key][:n])))
            if peak > 0:
                quad = 100.0 * float(np.max(np.abs(fa[key][:n] - fb[key][:n])[keep])) / peak
    return rot, tra, quad


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--quick", action="store_true", help="shortened runs (see the doc)")
    ap.add_argument("--baseline", type=Path, help="another tree (e.g. a worktree of the "
                    "previous commit) run the same way, for ratios and result differences")
    ap.add_argument("--only", nargs="*", help="variants whose name contains any of these")
    args = ap.parse_args()
    variants = [v for v in VARIANTS if not args.only or any(o in v[0] for o in args.only)]
    trees = [("this", REPO)] + ([("baseline", args.baseline.resolve())] if args.baseline
                                else [])
    work = Path(tempfile.mkdtemp(prefix="kneecosim-solvers-"))
    print(f"machine: {machine()}\nload before: {load()}\nruns: {'quick' if args.quick else 'full'},"
          f" {args.repeats} repeat(s); files in {work}")
    scenarios, fixed_scenarios = {}, {}
    for name, shipped, sets, stops, step in variants:
        stop = stops[1] if args.quick else stops[0]
        source = REPO / "scenarios" / f"{shipped}.yaml"
        step = step or yaml.safe_load(source.read_text())["step_size"]
        scenarios[name] = scenario_copy(source, work, name.replace(" ", "_"),
                                        stop_time=stop, step_size=step)
        # one macro step: what the run costs before and after stepping (start-up, FMU
        # loading, geometry, the results file and its plot)
        fixed_scenarios[name] = scenario_copy(source, work, "fixed_" + name.replace(" ", "_"),
                                              stop_time=step, step_size=step)
    for label, tree in trees:                    # warm each tree's cache: build, compile
        warm = scenario_copy(REPO / "scenarios" / "passive_flexion.yaml", work,
                             f"warm_{label}", stop_time=0.05)
        for solver in ("explicit", "quasi_static"):
            run(tree, work / f"cache_{label}", warm, (f"knee.solver={solver}",),
                work / f"warm_{label}.h5")
    walls: dict[tuple[str, str], list[float]] = {}
    fixed: dict[tuple[str, str], list[float]] = {}
    for k in range(args.repeats):
        for name, _, sets, _, _ in variants:
            for label, tree in trees:
                out = work / f"{label}_{name.replace(' ', '_')}.h5"
                wall = run(tree, work / f"cache_{label}", scenarios[name], sets, out)
                walls.setdefault((label, name), []).append(wall)
                once = run(tree, work / f"cache_{label}", fixed_scenarios[name], sets,
                           work / f"fixed_{label}.h5")
                fixed.setdefault((label, name), []).append(once)
                print(f"  repeat {k + 1}: {label:8s} {name:36s} {wall:7.1f} s "
                      f"(one step: {once:.1f} s)", flush=True)
    rows = []
    for name, _, _, stops, _ in variants:
        stop = stops[1] if args.quick else stops[0]
        row = [name, f"{stop:g}"]
        for label, _ in trees:
            w = walls[(label, name)]
            row += [f"{median(w):.1f}", f"{spread(w):.0f}%", f"{median(w) / stop:.2f}",
                    f"{median(fixed[(label, name)]):.1f}"]
        if args.baseline:
            row.append(f"{median(walls[('baseline', name)]) / median(walls[('this', name)]):.2f}")
            files = (work / f"this_{name.replace(' ', '_')}.h5",
                     work / f"baseline_{name.replace(' ', '_')}.h5")
            for start in (0.0, SETTLED.get(name, 0.0)):
                rot, tra, quad = differences(*files, start)
                row.append(f"{rot:.3f} deg / {tra:.3f} mm / {quad:.2f}%")
        rows.append(row)
    header = ["variant", "simulated s"]
    for label, _ in trees:
        header += [f"{label} wall s", "spread", "x real time", "one step s"]
    if args.baseline:
        header += ["baseline / this", "max |this - baseline|", "after the settle phase"]
    print()
    print(table(header, rows))
    print()
    for label, _ in trees:
        for model in ("laxity", "passive flexion"):
            ex = walls.get((label, f"{model} explicit"))
            for suffix in ("", " 50 ms"):
                qs = walls.get((label, f"{model} quasi-static{suffix}"))
                if ex and qs:
                    f_ex = median(fixed[(label, f"{model} explicit")])
                    f_qs = median(fixed[(label, f"{model} quasi-static{suffix}")])
                    print(f"{label}: {model} explicit / quasi-static{suffix} = "
                          f"{median(ex) / median(qs):.1f}x whole runs, "
                          f"{(median(ex) - f_ex) / (median(qs) - f_qs):.1f}x less one step")
    print(f"load after: {load()}")


if __name__ == "__main__":
    main()
