"""Laxity calibration throughput: evaluations per second of orchestrator.calibrate.calibrate in-process and on a two-worker Dask LocalCluster, the same evaluations in each.

    .venv/bin/python benchmarks/calibration.py                                # ~6 min
    .venv/bin/python benchmarks/calibration.py --evaluations 5 --repeats 1    # ~2 min

The problem is the tests' shortened laxity scenario (30°, anterior and posterior drawer,
2.25 s simulated, one knee run ≈ 9 s on one core), fitting PCLal's reference strain in
[-0.06, 0] to targets from a run at -0.01. Each timed calibration is differential
evolution's initial population only (maxiter 0, popsize = --evaluations, seed 0), from a
fresh log, so every variant runs the same vectors. Variants, round robin after a warm-up:

  (a) in-process: ``workers=0``, in this process, warm (FMU extracted, distance field built)
  (b) cluster, warm: a LocalCluster of --workers single-threaded processes, started once
      in a process of its own and passed as ``scheduler``, after one untimed round on it
      (in this process, an idle cluster's scheduler and nannies slow an in-process run by
      ≈ 30 %, measured: 8.0 -> 10.8 s, so (a) runs with none here)
  (c) cluster, cold: ``calibrate`` starts and stops its own LocalCluster (what
      ``kneecosim calibrate`` does): worker start-up and each worker's first run included

Reported per variant: median wall per calibration, evaluations/s, speed-up over (a), and the
median wall of one evaluation as its log records it (two knee runs on two cores slow each
other down). The script checks that all variants logged the same costs.
"""
from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

from orchestrator.calibrate import calibrate, read_log
from orchestrator.laxity import laxity_points
from orchestrator.run import run_scenario

from _common import REPO, load, machine, median, spread, table

PARAMETER = "knee.ligament.PCLal.reference_strain"


def problem(folder: Path, evaluations: int) -> tuple[Path, Path, Path]:
    """The shortened laxity scenario, its targets at PCLal = -0.01, and the spec."""
    doc = yaml.safe_load((REPO / "scenarios" / "laxity.yaml").read_text())
    doc["units"]["rig"]["parameters"].update(
        angles="30", tests="anterior,posterior", move_time=0.5, settle_time=0.25,
        ramp_time=0.25, hold_time=0.25)
    doc["stop_time"] = 2.25
    scenario = folder / "laxity30.yaml"
    scenario.write_text(yaml.safe_dump(doc, sort_keys=False))
    run_scenario(scenario, folder / "truth.h5", [f"{PARAMETER}=-0.01"])
    targets = folder / "targets.csv"
    targets.write_text("angle,test,load,displacement\n" + "".join(
        f"{p.angle:g},{p.test},{p.load:g},{p.displacement!r}\n"
        for p in laxity_points(folder / "truth.h5")))
    spec = folder / "spec.yaml"
    spec.write_text(yaml.safe_dump({
        "parameters": {PARAMETER: {"min": -0.06, "max": 0.0}},
        "optimizer": {"maxiter": 0, "popsize": evaluations, "seed": 0}}))
    return scenario, targets, spec


_CLUSTER = """
import sys
from distributed import LocalCluster
with LocalCluster(n_workers=int(sys.argv[1]), threads_per_worker=1, processes=True,
                  dashboard_address=None) as cluster:
    print(cluster.scheduler_address, flush=True)
    sys.stdin.read()                      # until the benchmark closes our stdin
"""


def timed(paths: tuple[Path, Path, Path], label: str, k: int, **options) -> tuple[float, Path]:
    folder = paths[0].parent / f"{label}_{k}"
    start = time.perf_counter()
    calibrate(*paths, folder, log=folder / "log.h5", name="Bench", **options)
    return time.perf_counter() - start, folder / "log.h5"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--evaluations", type=int, default=6,
                    help="evaluations per calibration (>= 5, DE's smallest population)")
    ap.add_argument("--repeats", type=int, default=3, help="timed rounds")
    ap.add_argument("--workers", type=int, default=2, help="cluster worker processes")
    args = ap.parse_args()
    # FMUs, scenario copies and logs live here; the FMU cache is private (the workers
    # inherit it), so the user's cache is left alone
    tmp = Path(tempfile.mkdtemp(prefix="kneecosim_bench_calibration_"))
    os.environ["KNEECOSIM_CACHE"] = str(tmp / "cache")
    print(f"machine: {machine()}")
    print(f"load before: {load()}\n")
    paths = problem(tmp, max(5, args.evaluations))
    cluster = subprocess.Popen([sys.executable, "-c", _CLUSTER, str(args.workers)],
                               stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
                               stderr=subprocess.DEVNULL)
    try:
        address = cluster.stdout.readline().strip()
        variants = {"(a) in-process": {"workers": 0},
                    f"(b) LocalCluster, {args.workers} workers, warm": {"scheduler": address},
                    f"(c) LocalCluster, {args.workers} workers, started by calibrate":
                        {"workers": args.workers}}
        # warm-up: this process ran the truth; (b)'s workers run one round untimed
        timed(paths, "warmup", 0, scheduler=address)
        walls = {label: [] for label in variants}
        logs = {label: [] for label in variants}
        for k in range(args.repeats):
            for label, options in variants.items():
                wall, log = timed(paths, label[:3].strip("()"), k, **options)
                walls[label].append(wall)
                logs[label].append(log)
                print(f"  round {k + 1}: {label}: {wall:.1f} s", flush=True)
    finally:
        cluster.stdin.close()
        cluster.wait(timeout=60)

    costs = {label: [sorted((e.values, e.cost) for e in read_log(log)[1]) for log in found]
             for label, found in logs.items()}
    reference = costs["(a) in-process"][0]
    worst = max(abs(c - r) for runs in costs.values() for run in runs
                for (_, c), (_, r) in zip(run, reference))
    n = len(reference)
    base = median(walls["(a) in-process"])
    rows = []
    for label, w in walls.items():
        per_eval = median(e.wall for log in logs[label] for e in read_log(log)[1])
        rows.append([label, n, f"{median(w):.1f}", f"{spread(w):.0f}%",
                     f"{n / median(w):.3f}", f"{base / median(w):.2f}", f"{per_eval:.1f}"])
    print()
    print(table(["variant", "evaluations", "median wall s", "spread", "evaluations/s",
                 "speed-up over (a)", "one evaluation s (median, from the log)"], rows))
    print(f"(same {n} vectors in every variant and round; largest cost difference from "
          f"(a)'s first round: {worst:.1e})")
    print(f"load after: {load()}")
    shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
