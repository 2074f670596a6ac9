"""Wall time of every shipped scenario, full length, through FMUs (the user's path).

    .venv/bin/python benchmarks/scenario_walls.py                 # all, once each (~15 min)
    .venv/bin/python benchmarks/scenario_walls.py mlr_deep_knee_bend invivo_lunge --repeats 3

Each run is a fresh ``kneecosim run`` process with a private FMU cache: the first run of a
unit builds its FMU (a few seconds, included in that run's time).
Reported: median wall time, spread, simulated time, the ratio to real time, macro steps and
the run's status. Times are never asserted anywhere.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import h5py
import yaml

from _common import REPO, machine

KNEECOSIM = Path(sys.executable).with_name("kneecosim")


def run_once(scenario: Path, out: Path, env: dict) -> tuple[float, str, int]:
    start = time.perf_counter()
    proc = subprocess.run([str(KNEECOSIM), "run", str(scenario), "-o", str(out), "--quiet"],
                          capture_output=True, text=True, env=env)
    wall = time.perf_counter() - start
    if proc.returncode not in (0, 1):
        raise RuntimeError(f"{scenario.name}: exit {proc.returncode}: {proc.stderr[-500:]}")
    with h5py.File(out) as f:
        return wall, str(f.attrs["status"]), int(f["time"].shape[0])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("names", nargs="*", help="scenario names (default: all shipped)")
    parser.add_argument("--repeats", type=int, default=1)
    args = parser.parse_args()
    names = args.names or sorted(p.stem for p in (REPO / "scenarios").glob("*.yaml"))
    print(f"machine: {machine()}; load average {os.getloadavg()}")
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        env = dict(os.environ, KNEECOSIM_CACHE=str(Path(tmp) / "cache"))
        for name in names:
            scenario = REPO / "scenarios" / f"{name}.yaml"
            stop = float(yaml.safe_load(scenario.read_text())["stop_time"])
            walls, status, steps = [], "", 0
            for k in range(args.repeats):
                wall, status, steps = run_once(scenario, Path(tmp) / f"{name}{k}.h5", env)
                walls.append(wall)
            median = statistics.median(walls)
            spread = (max(walls) - min(walls)) / median if len(walls) > 1 else 0.0
            rows.append({"scenario": name, "wall_s": round(median, 1), "spread": round(spread, 3),
                         "simulated_s": stop, "x_real_time": round(median / stop, 1),
                         "samples": steps, "status": status})
            print(json.dumps(rows[-1]), flush=True)
    print("\n| scenario | wall (s) | simulated (s) | × real time | status |\n|---|---|---|---|---|")
    for r in rows:
        print(f"| `{r['scenario']}` | {r['wall_s']} | {r['simulated_s']} | {r['x_real_time']} | "
              f"{r['status']} |")


if __name__ == "__main__":
    main()
