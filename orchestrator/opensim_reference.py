"""OpenSim's own inverse dynamics, static optimization and muscle analysis, as a reference.

    python -m orchestrator.opensim_reference MODEL.osim --motion IK.mot --loads GRF.xml -o DIR
        [--reserves SPEC] [--lowpass 6] [--t0 T0] [--t1 T1] [--convergence 1e-4]

runs, with OpenSim 4.x's Python API (``import opensim``; never import casadi in the same
process: their bundled libraries clash):

1. the model with the reserve actuators added as CoordinateActuators ``reserve_<coordinate>``
   (optimal_force, min_control, max_control from the spec; default
   ``units.musculoskeletal.static_optimization.DEFAULT_RESERVES``), saved as
   ``DIR/model_with_reserves.osim``;
2. InverseDynamicsTool (muscles and reserves excluded, coordinates low-pass filtered at
   ``--lowpass`` Hz, as ``walk_Setup_ID.xml`` does) -> ``inverse_dynamics.sto``;
3. AnalyzeTool with StaticOptimization only (use_model_force_set, use_muscle_physiology true,
   activation_exponent 2, optimizer_convergence_criterion ``--convergence``, OpenSim's 1e-4
   by default), its wall time measured -> ``so_StaticOptimization_activation.sto``,
   ``so_StaticOptimization_force.sto``;
4. AnalyzeTool with MuscleAnalysis (compute_moments, all coordinates) -> muscle lengths
   ``ma_MuscleAnalysis_Length.sto``, moment arms ``ma_MuscleAnalysis_MomentArm_<c>.sto`` and
   the rest of MuscleAnalysis' files; then, at every state of that run, each muscle's
   lengthening speed and ``calcInextensibleTendonActiveFiberForce(s, 1.0)`` (the force per
   unit activation StaticOptimization uses) -> ``muscle_speed.sto``,
   ``force_per_activation.sto``;
5. ``index.json``: the settings, the files, the coordinates and muscles, the reserves, each
   muscle's Millard properties as OpenSim holds them (XML names, only those present), and
   ``so_wall_time_s``.

Files are written with 16 significant digits. ``SPEC`` is a JSON file or inline JSON in the
form ``reserves_from_spec`` reads, or ``none``. ``load_reference(DIR)`` reads a finished run
back as arrays without importing opensim, so tests can call it from a process that imports
casadi.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from orchestrator.table_files import read_sto
from units.musculoskeletal.muscles import MillardParameters
from units.musculoskeletal.static_optimization import (DEFAULT_RESERVES, Reserve,
                                                       reserves_from_spec, reserves_to_spec)

PRECISION = 16


# ------------------------------------------------------------------------ running OpenSim

def millard_property_kinds(cls: type = MillardParameters) -> dict:
    """The XML property names of a Millard muscle, nested for its curves, each with its kind
    ("float" or "bool"): what to read from OpenSim to fill ``MillardParameters``."""
    kinds: dict = {}
    for f in dataclasses.fields(cls):
        if f.name in MillardParameters.CURVES:
            curve = type(f.default_factory())
            kinds[MillardParameters.CURVES[f.name]] = millard_property_kinds(curve)
        else:
            kinds[f.name] = "bool" if f.type in ("bool", bool) else "float"
    return kinds


def millard_parameters(properties: dict) -> MillardParameters:
    """``MillardParameters`` from XML-named properties (curves as nested dicts), those
    absent taking OpenSim's defaults."""
    fields = {f.name: f for f in dataclasses.fields(MillardParameters)}
    curves = {xml: name for name, xml in MillardParameters.CURVES.items()}
    values = {}
    for key, value in properties.items():
        if key in curves:
            curve = type(fields[curves[key]].default_factory())
            values[curves[key]] = curve(**value)
        else:
            values[key] = value
    return MillardParameters(**values)


def _read_properties(osim, obj, names: dict) -> dict:
    values: dict = {}
    for name, kind in names.items():
        if isinstance(kind, dict):
            values[name] = _read_properties(osim, getattr(obj, "get_" + name)(), kind)
            continue
        prop = obj.getPropertyByName(name)
        if prop.size() == 0:            # an optional property left empty: OpenSim computes it
            continue
        values[name] = (osim.PropertyHelper.getValueBool(prop) if kind == "bool"
                        else osim.PropertyHelper.getValueDouble(prop))
    return values


def _write_sto(path: Path, name: str, times: Sequence[float], labels: Sequence[str],
               rows: np.ndarray) -> None:
    lines = [name, "version=1", f"nRows={len(times)}", f"nColumns={len(labels) + 1}",
             "inDegrees=no", "endheader", "\t".join(["time", *labels])]
    lines += ["\t".join(f"{v:.{PRECISION}g}" for v in (t, *row)) for t, row in zip(times, rows)]
    path.write_text("\n".join(lines) + "\n")


def _analyze_tool(osim, name: str, model_file: Path, motion: Path, loads: Path,
                  lowpass: float, t0: float, t1: float, out: Path, analysis) -> object:
    tool = osim.AnalyzeTool()
    tool.setName(name)
    tool.setModelFilename(str(model_file))
    tool.setCoordinatesFileName(str(motion))
    tool.setExternalLoadsFileName(str(loads))
    tool.setLowpassCutoffFrequency(lowpass)
    tool.setInitialTime(t0)
    tool.setFinalTime(t1)
    tool.setResultsDir(str(out))
    tool.setOutputPrecision(PRECISION)
    analysis.setStartTime(t0)
    analysis.setEndTime(t1)
    tool.getAnalysisSet().cloneAndAppend(analysis)
    setup = out / f"{name}_setup.xml"
    tool.printToXML(str(setup))
    # Constructed from its setup file, the tool loads the model and the motion itself.
    return osim.AnalyzeTool(str(setup))


def run_reference(model_path: Path, motion: Path, loads: Path, out: Path,
                  reserves: Sequence[Reserve] = DEFAULT_RESERVES, lowpass: float = 6.0,
                  t0: float | None = None, t1: float | None = None,
                  convergence: float = 1e-4) -> dict:
    """Run steps 1–5 of the module docstring; return the index also written to
    ``out/index.json``."""
    import opensim as osim

    osim.Logger.removeFileSink()          # no opensim.log in the working folder
    osim.Logger.setLevelString("warn")
    osim.IO.SetPrecision(PRECISION)
    out.mkdir(parents=True, exist_ok=True)
    model_path, motion, loads = model_path.resolve(), motion.resolve(), loads.resolve()
    table = osim.TimeSeriesTable(str(motion))
    times = table.getIndependentColumn()
    t0 = times[0] if t0 is None else t0
    t1 = times[len(times) - 1] if t1 is None else t1

    model = osim.Model(str(model_path))
    coordinate_set = model.getCoordinateSet()
    for r in reserves:
        if not coordinate_set.contains(r.coordinate):
            raise SystemExit(f"reserve on '{r.coordinate}': the model has no such coordinate")
        actuator = osim.CoordinateActuator(r.coordinate)
        actuator.setName(r.name)
        actuator.setOptimalForce(r.optimal_force)
        actuator.setMinControl(r.min_control)
        actuator.setMaxControl(r.max_control)
        model.addForce(actuator)
    model.finalizeConnections()
    model_file = out / "model_with_reserves.osim"
    model.printToXML(str(model_file))
    model.initSystem()
    muscles = [osim.Millard2012EquilibriumMuscle.safeDownCast(model.getMuscles().get(i))
               for i in range(model.getMuscles().getSize())]
    if any(m is None for m in muscles):
        raise SystemExit("every muscle must be a Millard2012EquilibriumMuscle")
    names = millard_property_kinds()

    inverse_dynamics = osim.InverseDynamicsTool()
    inverse_dynamics.setModel(model)
    inverse_dynamics.setCoordinatesFileName(str(motion))
    inverse_dynamics.setExternalLoadsFileName(str(loads))
    inverse_dynamics.setLowpassCutoffFrequency(lowpass)
    inverse_dynamics.setStartTime(t0)
    inverse_dynamics.setEndTime(t1)
    excluded = osim.ArrayStr()
    excluded.append("Muscles")
    excluded.append("Actuators")
    inverse_dynamics.setExcludedForces(excluded)
    inverse_dynamics.setResultsDir(str(out))
    inverse_dynamics.setOutputGenForceFileName("inverse_dynamics.sto")
    inverse_dynamics.run()

    so = osim.StaticOptimization()
    so.setUseModelForceSet(True)
    so.setActivationExponent(2.0)
    so.setUseMusclePhysiology(True)
    so.setConvergenceCriterion(convergence)
    tool = _analyze_tool(osim, "so", model_file, motion, loads, lowpass, t0, t1, out, so)
    start = time.perf_counter()
    tool.run()
    so_wall_time = time.perf_counter() - start

    analysis = osim.MuscleAnalysis()
    analysis.setComputeMoments(True)
    tool = _analyze_tool(osim, "ma", model_file, motion, loads, lowpass, t0, t1, out, analysis)
    tool.run()

    # Speeds and forces per unit activation at exactly the states the analyses saw: the
    # tool's states (low-passed coordinates, GCV-spline speeds), at the analysed times.
    so_times = read_sto(out / "so_StaticOptimization_activation.sto").time
    states = tool.getStatesStorage()
    labels = states.getColumnLabels()
    column = {labels.get(i): i - 1 for i in range(1, labels.getSize())}   # after "time"
    state_model = osim.Model(str(model_file))
    state = state_model.initSystem()
    state_coordinates = state_model.getCoordinateSet()
    qu = [(state_coordinates.get(i), column[state_coordinates.get(i).getAbsolutePathString()
                                            + "/value"],
           column[state_coordinates.get(i).getAbsolutePathString() + "/speed"])
          for i in range(state_coordinates.getSize())]
    state_muscles = [state_model.getMuscles().get(m.getName()) for m in muscles]
    speed = np.empty((len(so_times), len(muscles)))
    force = np.empty_like(speed)
    state_times = osim.ArrayDouble()
    states.getTimeColumn(state_times)
    state_times = np.array([state_times.get(i) for i in range(state_times.getSize())])
    for k, t in enumerate(so_times):
        nearest = int(np.argmin(np.abs(state_times - t)))
        if abs(state_times[nearest] - t) > 1e-9:
            raise RuntimeError(f"no analysed state at t = {t}")
        row = states.getStateVector(nearest).getData()
        for coordinate, q, u in qu:
            coordinate.setValue(state, row.get(q), False)
            coordinate.setSpeedValue(state, row.get(u))
        state.setTime(float(t))
        state_model.realizeVelocity(state)
        for i, muscle in enumerate(state_muscles):
            speed[k, i] = muscle.getLengtheningSpeed(state)
            force[k, i] = muscle.calcInextensibleTendonActiveFiberForce(state, 1.0)
    muscle_names = [m.getName() for m in muscles]
    _write_sto(out / "muscle_speed.sto", "MuscleTendonLengtheningSpeed", so_times,
               muscle_names, speed)
    _write_sto(out / "force_per_activation.sto", "InextensibleTendonActiveFiberForce",
               so_times, muscle_names, force)

    coordinates = [coordinate_set.get(i).getName() for i in range(coordinate_set.getSize())]
    index = {
        "opensim_version": osim.__version__,
        "model": str(model_path), "motion": str(motion), "loads": str(loads),
        "lowpass_hz": lowpass, "time_range": [t0, t1], "n_frames": len(so_times),
        "so_convergence_criterion": convergence,
        "coordinates": coordinates, "muscles": muscle_names,
        "reserves": {c: {k: (v if math.isfinite(v) else str(v)) for k, v in spec.items()}
                     for c, spec in reserves_to_spec(reserves).items()},
        "muscle_properties": {m.getName(): _read_properties(osim, m, names) for m in muscles},
        "so_wall_time_s": so_wall_time,
        "files": {"inverse_dynamics": "inverse_dynamics.sto",
                  "so_activation": "so_StaticOptimization_activation.sto",
                  "so_force": "so_StaticOptimization_force.sto",
                  "muscle_length": "ma_MuscleAnalysis_Length.sto",
                  "moment_arms": {c: f"ma_MuscleAnalysis_MomentArm_{c}.sto"
                                  for c in coordinates},
                  "muscle_speed": "muscle_speed.sto",
                  "force_per_activation": "force_per_activation.sto"},
    }
    (out / "index.json").write_text(json.dumps(index, indent=1))
    return index


def _reserves_argument(text: str) -> tuple[Reserve, ...]:
    if text.lower() == "none":
        return ()
    path = Path(text)
    spec = json.loads(path.read_text() if path.is_file() else text)
    return reserves_from_spec(spec)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m orchestrator.opensim_reference",
                                     description=__doc__.split("\n\n")[0])
    parser.add_argument("model", type=Path)
    parser.add_argument("--motion", type=Path, required=True, help="IK result (.mot)")
    parser.add_argument("--loads", type=Path, required=True, help="ExternalLoads (.xml)")
    parser.add_argument("-o", "--out", type=Path, required=True, help="results folder")
    parser.add_argument("--reserves", type=_reserves_argument, default=DEFAULT_RESERVES,
                        help="JSON file or inline JSON {coordinate: optimal_force | {...}}, "
                             "or 'none' (default: DEFAULT_RESERVES)")
    parser.add_argument("--lowpass", type=float, default=6.0,
                        help="low-pass cut-off for the coordinates, Hz (-1: none)")
    parser.add_argument("--t0", type=float, default=None, help="first time (s)")
    parser.add_argument("--t1", type=float, default=None, help="last time (s)")
    parser.add_argument("--convergence", type=float, default=1e-4,
                        help="StaticOptimization's optimizer_convergence_criterion (IPOPT "
                             "tolerance; OpenSim's default 1e-4)")
    args = parser.parse_args(argv)
    index = run_reference(args.model, args.motion, args.loads, args.out, args.reserves,
                          args.lowpass, args.t0, args.t1, args.convergence)
    print(f"{index['n_frames']} frames; OpenSim static optimization took "
          f"{index['so_wall_time_s']:.2f} s; results in {args.out}")
    return 0


# ------------------------------------------------------------------------ reading a run back

@dataclass(frozen=True)
class ReferenceRun:
    """A finished reference run as arrays: frame-major, muscles and coordinates in the
    order of ``muscles`` and ``coordinates`` (the model's)."""
    index: dict
    time: np.ndarray                   # (n_frames,) s
    coordinates: tuple[str, ...]
    muscles: tuple[str, ...]
    reserves: tuple[Reserve, ...]
    parameters: tuple[MillardParameters, ...]
    generalized_forces: np.ndarray     # (n_frames, n_coords) inverse dynamics, N·m or N
    length: np.ndarray                 # (n_frames, n_muscles) m
    speed: np.ndarray                  # (n_frames, n_muscles) m/s
    moment_arms: np.ndarray            # (n_frames, n_coords, n_muscles) m (or 1)
    force_per_activation: np.ndarray   # (n_frames, n_muscles) N, OpenSim's
    activations: np.ndarray            # (n_frames, n_muscles) OpenSim's SO
    forces: np.ndarray                 # (n_frames, n_muscles) N, OpenSim's SO
    reserve_controls: np.ndarray       # (n_frames, n_reserves)
    reserve_forces: np.ndarray         # (n_frames, n_reserves) N·m or N


def load_reference(out: Path) -> ReferenceRun:
    """Read ``out/index.json`` and the files it lists."""
    out = Path(out)
    index = json.loads((out / "index.json").read_text())
    files = index["files"]
    coordinates, muscles = tuple(index["coordinates"]), tuple(index["muscles"])
    reserves = reserves_from_spec(index["reserves"])

    def columns(name: str, labels: Sequence[str]) -> tuple[np.ndarray, np.ndarray]:
        table = read_sto(out / name)
        return table.time, np.stack([table.columns[label] for label in labels], axis=-1)

    time_, activations = columns(files["so_activation"], muscles)
    _, reserve_controls = columns(files["so_activation"], [r.name for r in reserves])
    _, forces = columns(files["so_force"], muscles)
    _, reserve_forces = columns(files["so_force"], [r.name for r in reserves])
    id_table = read_sto(out / files["inverse_dynamics"])
    tau = np.stack([id_table.columns.get(f"{c}_moment", id_table.columns.get(f"{c}_force"))
                    for c in coordinates], axis=-1)
    _, length = columns(files["muscle_length"], muscles)
    _, speed = columns(files["muscle_speed"], muscles)
    _, fpa = columns(files["force_per_activation"], muscles)
    arms = np.stack([columns(files["moment_arms"][c], muscles)[1] for c in coordinates], axis=1)
    if id_table.time.shape != time_.shape or np.max(np.abs(id_table.time - time_)) > 1e-9:
        raise ValueError(f"{out}: inverse dynamics and static optimization times differ")
    return ReferenceRun(index, time_, coordinates, muscles, reserves,
                        tuple(millard_parameters(index["muscle_properties"][m]) for m in muscles),
                        tau, length, speed, arms, fpa, activations, forces, reserve_controls,
                        reserve_forces)


if __name__ == "__main__":
    sys.exit(main())
