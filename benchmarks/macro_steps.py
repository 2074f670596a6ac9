"""Macro steps per second through run_scenario (FMUs, HDF5 recording): PID + plant loop, and the two-mass oscillator under jacobi, gauss_seidel, iterative."""
from __future__ import annotations

import argparse
import gc
import os
import re
import shutil
import tempfile
import time
from pathlib import Path

# scenario copies, results and (unless --cache) a private FMU cache live here, so the
# build below is a real cold build and the user's cache is left alone
_TMP = Path(tempfile.mkdtemp(prefix="kneecosim_bench_"))

import orchestrator.fmu  # noqa: E402,F401  (installs pythonfmu before any FMU)
from orchestrator.run import run_scenario  # noqa: E402
from fmus.build import build_fmu  # noqa: E402

from _common import (PID_STEP, load, machine, median, oscillator_doc,  # noqa: E402
                     scenario_copy, spread, table)

STEP = 1e-3
UNITS = [("pid", {"channels": ["loop"]}), ("first_order", {}), ("oscillator_mass", {})]
OSCILLATOR = [
    ("oscillator, jacobi (zoh)", {"type": "jacobi", "extrapolation": "zoh"}),
    ("oscillator, gauss_seidel (zoh)", {"type": "gauss_seidel", "extrapolation": "zoh"}),
    ("oscillator, iterative (linear, substeps=10)",
     {"type": "iterative", "extrapolation": "linear", "substeps": 10}),
]


def _two_digits(x: float) -> int:
    """``x`` rounded to two significant digits (a tidy step count)."""
    scale = 10 ** max(0, len(str(int(x))) - 2)
    return int(round(x / scale)) * scale


def scenario_file(label: str, steps: int) -> Path:
    """The benchmark's scenario ``label`` with ``steps`` macro steps of ``STEP``."""
    stop = round(steps * STEP, 9)
    name = re.sub(r"\W+", "_", label) + f"_{steps}"
    if label == "pid":
        return scenario_copy(PID_STEP, _TMP, name, step_size=STEP, stop_time=stop)
    algorithm = dict(OSCILLATOR)[label]
    return scenario_copy(oscillator_doc(algorithm, STEP, stop), _TMP, name)


def timed_run(label: str, steps: int) -> tuple[float, object]:
    path = scenario_file(label, steps)
    gc.collect()
    start = time.perf_counter()
    result = run_scenario(path, _TMP / "run.h5")
    return time.perf_counter() - start, result.statistics


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--seconds", type=float, default=1.0,
                    help="wall time each timed run should take (sets stop_time)")
    ap.add_argument("--repeats", type=int, default=5, help="timed repeats (>= 5)")
    ap.add_argument("--cache", type=Path, default=None,
                    help="use this FMU cache instead of a fresh one (build time = lookup)")
    args = ap.parse_args()
    os.environ["KNEECOSIM_CACHE"] = str(args.cache or _TMP / "cache")

    print(f"machine: {machine()}")
    print(f"load before: {load()}")
    print(f"FMU cache: {os.environ['KNEECOSIM_CACHE']}"
          f" ({'given' if args.cache else 'fresh: cold builds'})\n")
    rows = []
    for unit, structure in UNITS:
        start = time.perf_counter()
        build_fmu(unit, structure)
        first = time.perf_counter() - start
        hits = []
        for _ in range(args.repeats):
            start = time.perf_counter()
            build_fmu(unit, structure)
            hits.append(time.perf_counter() - start)
        rows.append([f"{unit} {structure or ''}".strip(), f"{first * 1e3:.0f}",
                     f"{median(hits) * 1e3:.1f}"])
    print(table(["FMU", "first build_fmu ms", "cached build_fmu ms (median)"], rows))
    print("(build time is not part of any number below: every run finds its FMUs cached)\n")

    rows = []
    for label in ["pid", *dict(OSCILLATOR)]:
        timed_run(label, 100)                     # warm-up: imports, extraction, caches
        fixed = [timed_run(label, 1)[0] for _ in range(args.repeats)]
        probe_steps = 500
        while True:  # grow the probe until its stepping part dwarfs the fixed cost
            probe, _ = timed_run(label, probe_steps)
            if probe - median(fixed) > 0.2 * args.seconds or probe_steps >= 10**6:
                break
            probe_steps *= 4
        per_step = max((probe - median(fixed)) / probe_steps, 1e-7)
        steps = _two_digits(max(args.seconds / per_step, 100))
        walls, stats = [], None
        for _ in range(args.repeats):
            wall, stats = timed_run(label, steps)
            walls.append(wall)
        w, f = median(walls), median(fixed)
        iterations = (f"{stats.iterations / stats.steps:.2f}" if stats.iterations else "-")
        rows.append([
            "PID + first-order plant, jacobi (zoh)" if label == "pid" else label,
            steps, f"{w:.3f}", f"{spread(walls):.0f}%", f"{steps / w:,.0f}",
            f"{f * 1e3:.1f}", f"{(steps - 1) / max(w - f, 1e-9):,.0f}",
            f"{w / steps * 1e6:.1f}", iterations])
    print(table(["loop", "steps", "median wall s", "spread", "steps/s",
                 "1-step run ms", "steps/s excl. fixed", "µs/step", "corrector passes/step"],
                rows))
    print("(steps/s = steps / median wall time of the whole run_scenario call: load, "
          "instantiate, record to HDF5, terminate;\n 1-step run = the same call for one "
          "macro step, i.e. the fixed cost per run; 'excl. fixed' = (steps - 1) / "
          "(wall - fixed))")
    print(f"load after: {load()}")
    shutil.rmtree(_TMP, ignore_errors=True)


if __name__ == "__main__":
    main()
