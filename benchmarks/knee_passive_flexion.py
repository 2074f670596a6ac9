"""Cost of the knee unit on scenarios/passive_flexion.yaml: the whole run through run_scenario (FMU and in-process), the split of one sub-step, contact cost against mesh resolution, memory and a profile.

    .venv/bin/python benchmarks/knee_passive_flexion.py            # ~2 min
    .venv/bin/python benchmarks/knee_passive_flexion.py --repeats 2  # ~3.5 min, the README's
    .venv/bin/python benchmarks/knee_passive_flexion.py --quick    # ~20 s (0.5 s simulated)

What it measures (all wall times with time.perf_counter, never asserted):

1. ``run_scenario`` on the shipped scenario (0 -> 120 deg in 8 s of simulated time), once
   with the knee as an FMU (the user's path) and once with ``backend: inprocess``, each run
   in a fresh Python process (so peak RSS is that run's). The FMU is built beforehand into a
   private cache, so the runs only look it up. An observer splits each run into load +
   instantiate, initialize (geometry, signed distance field), stepping and terminate. The
   scenario copy records one more variable, ``knee.time_step``, which gives the sub-steps.
2. One in-process KneeUnit stepped 0 -> 60 deg with timing wrappers monkeypatched onto the
   pieces ``KneeUnit.evaluate`` calls (contact per pair, ligaments, muscles, kinematics,
   dynamics) and onto ``step``: self time per piece, per sub-step. Then ``evaluate`` at fixed
   states with one mechanism switched off at a time (what each costs, inline code included).
3. ``ContactModel.evaluate`` at the same states for several ``resolution`` values of the
   natural knee, with a straight-line fit of time against casting faces.
4. Peak memory: ru_maxrss of each run's process, and tracemalloc's peak over an in-process
   initialization and a short run.
5. cProfile of the in-process unit stepping 1 s of simulated time.

Nothing in the repository is modified: the wrappers are installed and removed here.
"""
from __future__ import annotations

import argparse
import cProfile
import importlib.metadata
import json
import math
import os
import pstats
import resource
import shutil
import subprocess
import sys
import tempfile
import time
import tracemalloc
from collections import defaultdict
from pathlib import Path
from typing import Any, Callable

import numpy as np
import yaml

from _common import REPO, load, machine, median, spread, table
from knee_breakdown import Timers, breakdown_table, install_breakdown, wrapper_cost

SCENARIO = REPO / "scenarios" / "passive_flexion.yaml"
RESOLUTIONS = (3e-3, 2e-3, 1.5e-3, 1e-3, 0.75e-3)
QUICK_RESOLUTIONS = (3e-3, 1.5e-3)


def versions() -> str:
    names = ("numpy", "fmpy", "pythonfmu", "h5py")
    out = []
    for n in names:
        try:
            out.append(f"{n} {importlib.metadata.version(n)}")
        except importlib.metadata.PackageNotFoundError:
            out.append(f"{n} -")
    return ", ".join(out)


def scenario_doc(stop_time: float | None = None, backend: str | None = None) -> dict:
    """The shipped scenario, recording ``knee.time_step`` as well; optionally shortened
    (the flexion table is kept, so the rate is the same) or run in-process."""
    doc = yaml.safe_load(SCENARIO.read_text())
    if stop_time is not None:
        doc["stop_time"] = stop_time
    if backend is not None:
        doc["units"]["knee"]["backend"] = backend
    variables = doc["record"]["variables"]
    if "knee.time_step" not in variables:
        variables.append("knee.time_step")
    return doc


# -- timing the pieces from outside ------------------------------------------------------------

# -- the knee driven like the scenario, in-process -------------------------------------------

class fresh_fields:
    """Empty the knee unit's in-process distance-field cache (if it has one) for the block,
    so what is timed is a first initialization in a process; restored afterwards."""

    def __enter__(self):
        from units.knee.mechanisms import articular_contact
        self.cache = articular_contact.__dict__.get("_FIELDS")
        self.saved = dict(self.cache) if isinstance(self.cache, dict) else None
        if self.saved is not None:
            self.cache.clear()
        return self

    def __exit__(self, *exc):
        if self.saved is not None:
            self.cache.clear()
            self.cache.update(self.saved)


def knee_from_scenario(structure: dict | None = None):
    from units.knee.unit import KneeUnit
    doc = yaml.safe_load(SCENARIO.read_text())
    spec = doc["units"]["knee"]
    structure = {**spec.get("structure", {}), **(structure or {})}
    declaration = KneeUnit.declare(**structure)
    inputs = {p.name for p in declaration.inputs}
    values = spec.get("parameters", {})
    unit = KneeUnit({k: v for k, v in values.items() if k not in inputs}, structure)
    for k, v in values.items():
        if k in inputs:
            unit.u[k] = float(v)
    return unit


def flexion_at(t: float) -> float:
    """The scenario's table: 0 -> 120 deg over 0 -> 8 s (linear), in rad."""
    return math.radians(120.0 * min(t, 8.0) / 8.0)


def drive(unit, t0: float, t1: float, H: float, on_step: Callable | None = None) -> tuple[int, float]:
    """Step ``unit`` from t0 to t1 in macro steps H with the prescribed flexion of the
    table at each step's end; returns (sub-steps, wall seconds)."""
    n = int(round((t1 - t0) / H))
    substeps = 0
    start = time.perf_counter()
    t = t0
    for k in range(n):
        unit.u["prescribed.tf.flexion"] = flexion_at(t + H)
        unit.step(t, H)
        t = t0 + (k + 1) * H
        substeps += int(round(H / unit.dt))
        if on_step is not None:
            on_step(unit, t)
    return substeps, time.perf_counter() - start


# -- one run_scenario in a fresh process -----------------------------------------------------

class PhaseClock:
    """Observer: marks the phases of ``Execution.run``, and times the geometry and distance
    field builds of initialization wherever the knee's modules were imported from (the
    repository, or an FMU's private copy)."""

    def __init__(self) -> None:
        self.marks: dict[str, float] = {}
        self.init: dict[str, float] = defaultdict(float)
        self.counts: dict[str, int] = defaultdict(int)
        self.timers = Timers()

    def _patch(self) -> None:
        for name, module in list(sys.modules.items()):
            if name.endswith("units.knee.unit") and hasattr(module, "build_model"):
                self._time(module, "build_model", "geometry (build_model)")
                self._time(module.KneeUnit, "initialize", "initialize (total)")
            elif name.endswith("units.knee.distance_field"):
                cls = module.DistanceField
                original = cls.__dict__["build"].__func__
                clock = self

                def build(klass, *args, **kwargs):
                    start = time.perf_counter()
                    out = original(klass, *args, **kwargs)
                    clock.init["signed distance field build"] += time.perf_counter() - start
                    clock.counts["signed distance field build"] += 1
                    return out
                self.timers._undo.append((cls, "build", cls.__dict__["build"]))
                cls.build = classmethod(build)

    def _time(self, owner: Any, attr: str, label: str) -> None:
        original = owner.__dict__[attr] if isinstance(owner, type) else getattr(owner, attr)
        clock = self

        def timed(*args, **kwargs):
            start = time.perf_counter()
            try:
                return original(*args, **kwargs)
            finally:
                clock.init[label] += time.perf_counter() - start
                clock.counts[label] += 1
        self.timers._undo.append((owner, attr, original))
        setattr(owner, attr, timed)

    def start(self, execution: Any) -> None:
        self._patch()
        self.marks["start"] = time.perf_counter()

    def observe(self, execution: Any, n: int) -> None:
        now = time.perf_counter()
        if n == 0:
            self.marks["initialized"] = now
        self.marks["last"] = now

    def finish(self, execution: Any, status: str, error: BaseException | None) -> None:
        self.marks["finish"] = time.perf_counter()
        self.status = status
        self.timers.restore()


def child(variant: str, stop_time: float | None, folder: Path) -> None:
    """One run_scenario in this (fresh) process; prints a JSON summary."""
    rss_imports0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    t_import = time.perf_counter()
    from orchestrator import fmu  # noqa: F401  (the installed pythonfmu before any FMU)
    from orchestrator.results import read_results
    from orchestrator.run import run_scenario
    t_import = time.perf_counter() - t_import
    rss_imports = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    doc = scenario_doc(stop_time, None if variant == "fmu" else "inprocess")
    path = folder / f"passive_flexion_{variant}.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    results = folder / f"{variant}.h5"
    clock = PhaseClock()
    start = time.perf_counter()
    run = run_scenario(path, results, observers=[clock])
    end = time.perf_counter()
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    m = clock.marks
    data = read_results(results)
    dts = np.asarray(data["knee/time_step"])[1:]
    H = float(doc["step_size"])
    np.savez(folder / f"{variant}.npz", **{k: np.asarray(v) for k, v in data.items()
                                          if isinstance(v, np.ndarray)})
    print(json.dumps({
        "variant": variant, "wall": end - start, "imports": t_import,
        "load_instantiate": m["start"] - start, "initialize": m["initialized"] - m["start"],
        "stepping": m["last"] - m["initialized"], "finish": end - m["last"],
        "steps": run.statistics.steps, "substeps": int(np.rint(H / dts).sum()),
        "dt_min": float(dts.min()), "dt_median": float(np.median(dts)),
        "dt_max": float(dts.max()), "n_min": int(np.rint(H / dts.max())),
        "n_max": int(np.rint(H / dts.min())), "init": dict(clock.init),
        "init_counts": dict(clock.counts), "rss_start_kib": rss_imports0,
        "rss_imports_kib": rss_imports, "rss_peak_kib": rss, "simulated": doc["stop_time"],
        "final_flexion_deg": float(np.degrees(data["knee/tf.flexion"][-1])),
    }))


def run_child(variant: str, stop_time: float | None, folder: Path) -> dict:
    cmd = [sys.executable, str(Path(__file__).resolve()), "--child", variant,
           "--folder", str(folder)]
    if stop_time is not None:
        cmd += ["--stop-time", repr(stop_time)]
    out = subprocess.run(cmd, capture_output=True, text=True, cwd=REPO)
    lines = out.stdout.strip().splitlines()
    if not lines or not lines[-1].startswith("{"):
        raise RuntimeError(f"{variant} run failed (rc {out.returncode}):\n{out.stderr[-4000:]}")
    if out.returncode != 0:  # pythonfmu's exit-time teardown can abort after the report
        print(f"  ({variant}: the process exited with rc {out.returncode} after reporting: "
              f"{out.stderr.strip()[-200:]})")
    return json.loads(lines[-1])


# -- the sections ---------------------------------------------------------------------------

def section_runs(args, folder: Path) -> dict:
    from fmus.build import build_fmu
    doc = yaml.safe_load(SCENARIO.read_text())
    structure = doc["units"]["knee"].get("structure", {})
    start = time.perf_counter()
    build_fmu("knee", structure)
    cold = time.perf_counter() - start
    hits = []
    for _ in range(5):
        start = time.perf_counter()
        build_fmu("knee", structure)
        hits.append(time.perf_counter() - start)
    print(f"knee FMU: cold build_fmu {cold * 1e3:.0f} ms, cached lookup "
          f"{median(hits) * 1e3:.1f} ms (median of 5); neither is in the run times below\n")

    stop = 0.5 if args.quick else None
    runs: dict[str, list[dict]] = {"fmu": [], "inprocess": []}
    for _ in range(args.repeats):                   # round robin
        for variant in runs:
            runs[variant].append(run_child(variant, stop, folder))
            r = runs[variant][-1]
            print(f"  {variant}: {r['wall']:.1f} s", flush=True)
    sim = runs["fmu"][0]["simulated"]
    rows = []
    for variant, rs in runs.items():
        med = lambda key: median(r[key] for r in rs)  # noqa: E731
        walls = [r["wall"] for r in rs]
        r0 = rs[0]
        rows.append([
            "FMU (pythonfmu, the user path)" if variant == "fmu" else "in-process (backend: inprocess)",
            len(rs), f"{med('wall'):.2f}", f"{spread(walls):.0f}%" if len(rs) > 1 else "-",
            f"{med('load_instantiate'):.2f}", f"{med('initialize'):.2f}",
            f"{med('stepping'):.2f}", f"{med('finish'):.3f}",
            f"{med('wall') / sim:.2f}", f"{med('stepping') / sim:.2f}",
            f"{med('stepping') / r0['steps'] * 1e3:.1f}",
            f"{med('stepping') / r0['substeps'] * 1e6:.0f}",
            f"{med('rss_peak_kib') / 1024:.0f}", f"{med('rss_imports_kib') / 1024:.0f}"])
    print(table(["variant", "runs", "wall s", "spread", "load+instantiate s", "initialize s",
                 "stepping s", "terminate s", "wall ÷ simulated", "stepping ÷ simulated",
                 "ms/macro step",
                 "µs/sub-step", "peak RSS MiB", "RSS after imports MiB"], rows))
    r0 = runs["fmu"][0]
    print(f"(simulated {sim:g} s to {r0['final_flexion_deg']:.1f}° flexion in {r0['steps']} "
          f"macro steps of {doc['step_size']} s; {r0['substeps']} sub-steps, "
          f"{r0['n_min']}–{r0['n_max']} per macro step; knee.time_step "
          f"{r0['dt_min'] * 1e3:.3f} / {r0['dt_median'] * 1e3:.3f} / {r0['dt_max'] * 1e3:.3f} ms "
          f"min / median / max)")
    ip = runs["inprocess"][0]
    for variant, rs in runs.items():
        init = {k: median(r["init"].get(k, 0.0) for r in rs) for k in rs[0]["init"]}
        counts = rs[0]["init_counts"]
        parts = ", ".join(f"{k} {v:.2f} s" + (f" ({counts[k]}×)" if counts.get(k, 1) > 1 else "")
                          for k, v in sorted(init.items()))
        print(f"initialize, {variant}: {parts}")
    a = np.load(folder / "fmu.npz")
    b = np.load(folder / "inprocess.npz")
    diff = max(float(np.max(np.abs(a[k] - b[k]))) for k in a.files if k in b.files)
    print(f"FMU vs in-process results: max |Δ| over all recorded variables = {diff:.3g}")
    fmi = median(r["stepping"] for r in runs["fmu"]) - median(r["stepping"] for r in runs["inprocess"])
    print(f"FMI cost while stepping: {fmi:+.2f} s = {fmi / r0['steps'] * 1e6:+.0f} µs per macro "
          f"step ({100 * fmi / median(r['stepping'] for r in runs['inprocess']):+.1f} %)\n")
    return {"runs": runs, "substeps": ip["substeps"]}


def section_breakdown(args) -> tuple[Any, list]:
    from units.knee.distance_field import DistanceField
    unit = knee_from_scenario()
    with fresh_fields():
        start = time.perf_counter()
        unit.initialize(0.0)
        init = time.perf_counter() - start
    initial = unit.get_state()
    end_deg = 7.5 if args.quick else 60.0
    t_end = end_deg / 120.0 * 8.0
    wanted = [end_deg / 3, 2 * end_deg / 3, end_deg]
    snapshots: list = []
    in_contact = defaultdict(list)

    def on_step(u, t):
        for name, r in u._ev.contacts.items():
            in_contact[name].append(r.contact_faces.size)
        if wanted and math.degrees(u.q[0]) >= wanted[0] - 1e-9:
            snapshots.append((wanted.pop(0), u.q.copy(), u.qd.copy()))

    timers = Timers()
    per_call = wrapper_cost()
    install_breakdown(timers)
    try:
        substeps, wall = drive(unit, 0.0, t_end, 0.01, on_step)
    finally:
        timers.restore()
    steps = int(round(t_end / 0.01))
    print(f"in-process KneeUnit, 0 -> {end_deg:g}° in {t_end:g} s simulated: {steps} macro "
          f"steps, {substeps} sub-steps ({substeps / steps:.1f} per macro step); "
          f"initialize {init:.2f} s")
    rows = []
    pairs = unit.mechanism("articular_contact").pairs
    for cm, body in pairs:
        f = cm.field
        rows.append([cm.pair.name, body, cm.n_faces, len(cm.face_index),
                     f"{np.mean(in_contact[cm.pair.name]):.0f}",
                     f"{min(in_contact[cm.pair.name])}–{max(in_contact[cm.pair.name])}",
                     len(cm.pair.target.faces),
                     f"{'×'.join(map(str, f.shape))} @ {f.spacing * 1e3:.2f} mm, "
                     f"{f.nbytes / 2**20:.0f} MiB"])
    print(table(["pair", "casting body", "casting faces", "non-degenerate", "in contact (mean)",
                 "in contact (range)", "femoral target faces", "distance field (shared)"], rows))
    print(f"ligament fibres {len(unit.mechanism('ligaments').fibers)}, muscle paths "
          f"{len(unit.mechanism('muscles').set)}")
    cm = pairs[0][0]
    f = cm.field
    with tempfile.TemporaryDirectory() as cache:
        target = cm.pair.target
        start = time.perf_counter()
        DistanceField.build(target.vertices, target.faces, spacing=f.spacing,
                            padding=f.padding, cache_dir=cache)
        cold = time.perf_counter() - start
        loads = []
        for _ in range(3):
            start = time.perf_counter()
            again = DistanceField.build(target.vertices, target.faces, spacing=f.spacing,
                                        padding=f.padding, cache_dir=cache)
            loads.append(time.perf_counter() - start)
    print(f"femoral distance field: build {cold:.2f} s (written to a cache folder); loaded "
          f"from it {median(loads) * 1e3:.0f} ms (from_cache={again.from_cache})\n")
    print("time per sub-step (self time of each wrapped piece; calls per sub-step include the "
          "end-of-macro-step evaluation)")
    print(breakdown_table(timers, substeps, wall, per_call))
    if timers.missing:
        print(f"(not found, so not timed apart: {', '.join(timers.missing)})")
    print()
    unit.set_state(initial)
    return unit, snapshots


def timed(fn: Callable, number: int, batches: int = 5) -> float:
    fn()
    runs = []
    for _ in range(batches):
        start = time.perf_counter()
        for _ in range(number):
            fn()
        runs.append((time.perf_counter() - start) / number)
    return median(runs)


def section_ablation(unit, snapshots, number: int) -> None:
    """``evaluate`` per call at fixed states, with one mechanism off at a time."""
    keep = list(unit.mechanisms)
    off = ("articular_contact", "ligaments", "muscles")
    variants = [("all mechanisms", ()), ("without contact", ("articular_contact",)),
                ("without ligaments", ("ligaments",)), ("without muscles", ("muscles",)),
                ("none (poses, dynamics, ankle, damping)", off)]
    times = {}
    try:
        for label, removed in variants:
            unit.mechanisms = [m for m in keep if m.name not in removed]
            times[label] = sum(timed(lambda: unit.evaluate(q, qd), number)
                               for _, q, qd in snapshots) / len(snapshots)
    finally:
        unit.mechanisms = keep
    full = times["all mechanisms"]
    rows = [[label, f"{t * 1e6:.0f}", f"{(full - t) * 1e6:.0f}" if label != "all mechanisms"
             else "-"] for label, t in times.items()]
    print(f"KneeUnit.evaluate per call at the states of {', '.join(f'{d:g}°' for d, _, _ in snapshots)} "
          f"(mean of the three; median of 5 × {number} calls each)")
    print(table(["evaluate with", "µs per call", "cost of what was removed µs"], rows), "\n")


def section_scaling(unit, snapshots, resolutions, number: int) -> None:
    from units.knee.unit import build_model
    rows, xs, ys = [], [], []
    mb = unit.mb
    for res in resolutions:
        start = time.perf_counter()
        build_model("natural", res)          # the geometry alone, timed
        t_geom = time.perf_counter() - start
        other = knee_from_scenario({"resolution": res})
        with fresh_fields():            # the contact pairs' fields are built at initialize
            start = time.perf_counter()
            other.initialize(0.0)
            t_sdf = time.perf_counter() - start
        contacts = other.mechanism("articular_contact").pairs
        for cm, body in contacts:
            calls = []
            faces_in = []
            for _, q, qd in snapshots:
                pose = mb.poses(q)[body]
                w, v = pose.Jw @ qd, pose.Jv @ qd
                args = (pose.R, pose.o, np.eye(3), np.zeros(3))
                faces_in.append(cm.evaluate(*args, v_c=v, w_c=w).contact_faces.size)
                calls.append(timed(lambda: cm.evaluate(*args, v_c=v, w_c=w), number))
            t = float(np.mean(calls))
            xs.append(cm.n_faces)
            ys.append(t * 1e6)
            rows.append([f"{res * 1e3:.2f}", cm.pair.name, cm.n_faces, f"{np.mean(faces_in):.0f}",
                         len(cm.pair.target.faces), f"{t * 1e6:.0f}", f"{t / cm.n_faces * 1e9:.0f}",
                         f"{t_geom:.2f}", f"{t_sdf:.2f}"])
    print(f"ContactModel.evaluate (with velocities, as the unit calls it) at the same states, "
          f"per resolution (median of 5 × {number} calls per state, mean over the states)")
    print(table(["resolution mm", "pair", "casting faces", "in contact", "target faces",
                 "µs/evaluate", "ns/face", "geometry s", "initialize s (SDF build)"], rows))
    x, y = np.array(xs, float), np.array(ys, float)
    if len(x) >= 3:
        slope, intercept = np.polyfit(x, y, 1)
        fit = slope * x + intercept
        r2 = 1.0 - float(np.sum((y - fit) ** 2) / np.sum((y - y.mean()) ** 2))
        worst = float(np.max(np.abs(y - fit) / y)) * 100
        print(f"least-squares line over the {len(x)} points: {slope:.4f} µs/face × faces + "
              f"{intercept:.1f} µs (R² = {r2:.4f}, worst residual {worst:.0f} %)\n")


def section_profile(unit, seconds: float, top: int = 18) -> None:
    initial = unit.get_state()
    prof = cProfile.Profile()
    prof.enable()
    substeps, _ = drive(unit, 0.0, seconds, 0.01)
    prof.disable()
    unit.set_state(initial)
    stats = pstats.Stats(prof)
    total = stats.total_tt
    rows = []
    entries = sorted(stats.stats.items(), key=lambda kv: -kv[1][2])[:top]
    for (filename, line, func), (cc, nc, tt, ct, _) in entries:
        where = Path(filename).name if filename != "~" else ""
        rows.append([f"{func} ({where}:{line})" if where else func, nc,
                     f"{tt:.2f}", f"{100 * tt / total:.1f}", f"{tt / nc * 1e6:.1f}", f"{ct:.2f}"])
    print(f"cProfile, in-process, 0 -> {seconds:g} s simulated ({substeps} sub-steps, "
          f"{total:.1f} s under the profiler), top {top} by self time")
    print(table(["function", "calls", "self s", "self %", "µs/call", "cumulative s"], rows), "\n")


def section_tracemalloc(seconds: float) -> None:
    with fresh_fields():
        tracemalloc.start()
        unit = knee_from_scenario()
        unit.initialize(0.0)
        after_init, peak_init = tracemalloc.get_traced_memory()
    tracemalloc.reset_peak()
    drive(unit, 0.0, seconds, 0.01)
    current, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    del unit
    print(f"tracemalloc (Python + numpy allocations): initialization peak "
          f"{peak_init / 2**20:.0f} MiB, held after it {after_init / 2**20:.0f} MiB; "
          f"stepping {seconds:g} s: peak {peak / 2**20:.0f} MiB, held {current / 2**20:.0f} MiB")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true",
                    help="~20 s: 0.5 s simulated runs, 0 -> 7.5° breakdown, 2 resolutions")
    ap.add_argument("--repeats", type=int, default=None,
                    help="full runs per variant, round robin (default 1; ~40 s each)")
    ap.add_argument("--resolutions", type=float, nargs="+", default=None)
    ap.add_argument("--child", choices=("fmu", "inprocess"), help=argparse.SUPPRESS)
    ap.add_argument("--folder", type=Path, help=argparse.SUPPRESS)
    ap.add_argument("--stop-time", type=float, default=None, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        child(args.child, args.stop_time, args.folder)
        return
    args.repeats = args.repeats or 1
    folder = Path(tempfile.mkdtemp(prefix="kneecosim_bench_knee_"))
    # a private FMU cache: the build below is a real cold build; the user's is left alone
    os.environ["KNEECOSIM_CACHE"] = str(folder / "cache")
    wall = time.perf_counter()
    print(f"machine: {machine()}\n{versions()}\nload before: {load()}\n")
    try:
        section_runs(args, folder)
        unit, snapshots = section_breakdown(args)
        number = 10 if args.quick else 40
        section_ablation(unit, snapshots, number)
        section_scaling(unit, snapshots, args.resolutions or
                        (QUICK_RESOLUTIONS if args.quick else RESOLUTIONS), number)
        section_profile(unit, 0.25 if args.quick else 1.0)
        if not args.quick:
            section_tracemalloc(0.25)
        print(f"this process: peak RSS "
              f"{resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MiB")
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    print(f"load after: {load()}   (benchmark wall {time.perf_counter() - wall:.0f} s)")


if __name__ == "__main__":
    main()
