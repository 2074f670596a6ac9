"""kneecosim: specimen-specific knee mechanics as an FMI 2.0 co-simulation.

Exit codes scripts can rely on: 0 success; 1 the simulation failed (the results file keeps
every completed step and says where and why it stopped) or kneecosim itself failed (an
internal error: --debug shows its traceback); 2 bad input (scenario, FMU, file, arguments)
found before anything ran, reported in one line naming the file, line and key; 130
interrupted (Ctrl-C; the results file is valid).
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import traceback
from pathlib import Path
from typing import Any

from units.errors import InputError

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT, EXIT_INTERRUPTED = 0, 1, 2, 130


def _progress(quiet: bool, total_hint: str):
    if quiet:
        return None, lambda: None
    from tqdm import tqdm
    bar = None

    def update(n: int, total: int) -> None:
        nonlocal bar
        if bar is None:
            bar = tqdm(total=total, desc=total_hint, unit="step", mininterval=0.5,
                       file=sys.stderr, leave=False)
        if n % max(1, total // 200) == 0 or n == total:
            bar.update(n - bar.n)

    return update, lambda: bar.close() if bar is not None else None


def cmd_run(args: argparse.Namespace) -> int:
    from .execution import RunFailed
    from .plot import plot_results
    from .run import run_scenario
    from .scenario import find_scenario

    path = find_scenario(args.scenario)
    output = Path(args.output or Path("results") / f"{path.stem}.h5")
    update, close = _progress(args.quiet, path.stem)
    try:
        result = run_scenario(path, output, args.set, progress=update)
    except RunFailed as exc:
        close()
        if args.debug and exc.cause is not None and not isinstance(exc.cause, InputError):
            traceback.print_exception(exc.cause)
        print(f"kneecosim: {path}: {exc}", file=sys.stderr)
        if _steps_written(output):
            print(f"kneecosim: partial results (every completed step) in {output}",
                  file=sys.stderr)
        else:
            print(f"kneecosim: it stopped before the first step; {output} holds the scenario "
                  "and the error", file=sys.stderr)
        return EXIT_FAILED
    except KeyboardInterrupt:
        close()
        print(f"\nkneecosim: interrupted; partial results in {output}", file=sys.stderr)
        return EXIT_INTERRUPTED
    close()
    png = output.with_suffix(".png")
    plot_results(output, None, png)
    if not args.quiet:
        s = result.statistics
        print(f"{path.stem}: {s.steps} macro steps"
              + (f", {s.iterations} corrector passes" if s.iterations else ""))
        print(f"results: {output}")
        print(f"plot:    {png}")
    return EXIT_OK


def _steps_written(results: Path) -> int:
    import h5py
    try:
        with h5py.File(results, "r") as f:
            return len(f["time"]) if "time" in f else 0
    except OSError:
        return 0


def cmd_validate(args: argparse.Namespace) -> int:
    from .scenario import find_scenario, load_scenario
    path = find_scenario(args.scenario)
    scenario = load_scenario(path, args.set)
    print(f"{path}: valid ({len(scenario.instances)} instances, "
          f"{len(scenario.connections)} connections, "
          f"{round((scenario.stop_time - scenario.start_time) / scenario.step_size)} steps)")
    return EXIT_OK


def cmd_build_fmus(args: argparse.Namespace) -> int:
    from fmus.build import build_fmu
    from units import registry
    names = args.units or registry.names()
    for name in names:
        path = build_fmu(name, directory=args.output, force=args.force)
        print(path)
    return EXIT_OK


def cmd_inspect(args: argparse.Namespace) -> int:
    target = Path(args.target)
    if target.suffix == ".fmu":
        from .fmu import variables_of_file
        rows = variables_of_file(target).values()
        print(f"{target}:")
        for v in rows:
            rng = "" if v.min is None and v.max is None else f" [{v.min}, {v.max}]"
            print(f"  {v.causality:<10} {v.type:<8} {v.name:<36} {v.unit or '':<8}{rng}  "
                  f"{v.description}")
        return EXIT_OK
    from .scenario import find_scenario, load_scenario
    scenario = load_scenario(find_scenario(args.target), args.set)
    print(f"{scenario.path}: {scenario.description.strip()}")
    for name, spec in scenario.instances.items():
        what = f"unit {spec.unit}" if spec.unit else f"fmu {spec.fmu}"
        print(f"  instance {name}: {what}, decimation {spec.decimation}")
        for var, info in scenario.variables[name].items():
            if info.causality in ("input", "output"):
                print(f"    {info.causality:<7} {var:<32} {info.unit or ''}")
    for name in scenario.tables:
        print(f"  table {name}: {scenario.tables[name].get('file', 'inline data')}")
    for c in scenario.connections:
        extra = f"  (x{c.factor} + {c.offset})" if (c.factor, c.offset) != (1.0, 0.0) else ""
        print(f"  {c.source} -> {c.target}{extra}")
    print(f"  algorithm: {json.dumps(scenario.algorithm)}, step {scenario.step_size} s, "
          f"{scenario.start_time} -> {scenario.stop_time} s")
    return EXIT_OK


def cmd_plot(args: argparse.Namespace) -> int:
    from .plot import plot_results
    out = plot_results(args.results, args.variables, args.output, x=args.x)
    print(out)
    return EXIT_OK


def cmd_report(args: argparse.Namespace) -> int:
    from .report import write_report
    output = Path(args.output)
    summary = write_report([Path(r) for r in args.results], output,
                           Path(args.measured) if args.measured else None, x=args.x)
    for name in [*summary["figures"], "summary.md", "summary.json"]:
        print(output / name)
    for skipped in summary["skipped"]:
        print(f"skipped {skipped['figure']}: {skipped['reason']}")
    return EXIT_OK


def cmd_calibrate(args: argparse.Namespace) -> int:
    from .calibrate import CalibrationFailed, calibrate
    from .scenario import find_scenario
    if args.scheduler and args.workers is not None:
        raise InputError("--scheduler and --workers: give one (the cluster at ADDRESS has "
                         "its own workers)")
    update, close = _progress(args.quiet, "evaluations")
    try:
        result = calibrate(find_scenario(args.scenario), args.targets, args.params,
                           args.output, workers=2 if args.workers is None else args.workers,
                           scheduler=args.scheduler, log=args.log, name=args.name,
                           progress=update)
    except CalibrationFailed as exc:
        close()
        print(f"kneecosim: {exc}", file=sys.stderr)
        return EXIT_FAILED
    except KeyboardInterrupt:
        close()
        print("\nkneecosim: interrupted; the finished evaluations are in the log: the same "
              "command resumes from them", file=sys.stderr)
        return EXIT_INTERRUPTED
    close()
    for parameter, value in result.parameters.items():
        print(f"{parameter} = {value:.6g}")
    print(f"cost {result.cost:.4g} after {result.evaluations} evaluations ({result.computed} "
          f"run, {result.reused} reused, {result.failed} failed)")
    for key in ("set", "fit_md", "fit_json", "log"):
        print(result.files[key])
    return EXIT_OK


def cmd_static_optimization(args: argparse.Namespace) -> int:
    import numpy as np

    from .static_optimization import run_static_optimization
    output = Path(args.output or Path("results") / f"{Path(args.motion).stem}_so.h5")
    result = run_static_optimization(
        args.model, Path(args.motion), Path(args.loads) if args.loads else None, output,
        lowpass=args.lowpass, time_range=(args.t0, args.t1), exponent=args.exponent,
        reserves=Path(args.reserves) if args.reserves else None, side=args.side,
        sto=args.sto)
    trial = result.trial
    print(f"{output}: {trial.time.size} frames, {trial.time[0]:.4g} to {trial.time[-1]:.4g} s, "
          f"{1e3 * result.wall_time / max(1, trial.time.size):.2f} ms per frame")
    for k, r in enumerate(trial.reserves):
        peak = float(np.max(np.abs(trial.so.reserve_forces[:, k])))
        print(f"  reserve {r.coordinate}: peak {peak:.4g} {result.units[r.coordinate]}")
    if result.problems:
        for line in result.problems:
            print(f"kneecosim: {line}", file=sys.stderr)
        print(f"kneecosim: {len(result.problems)} frames the muscles and reserves cannot "
              f"balance (status in {output})", file=sys.stderr)
        return EXIT_FAILED
    return EXIT_OK


def cmd_export_ssp(args: argparse.Namespace) -> int:
    from .scenario import find_scenario, load_scenario
    from .ssp import export_ssp
    scenario = load_scenario(find_scenario(args.scenario), args.set)
    print(export_ssp(scenario, args.output, skip_tables=args.skip_tables))
    return EXIT_OK


def cmd_citations(args: argparse.Namespace) -> int:
    """What to cite for a scenario: its own references, then every unit's (as PyBaMM's
    citation list), each once."""
    from .citations import bibtex, numbered, scenario_keys
    from .scenario import find_scenario, load_scenario
    keys = scenario_keys(load_scenario(find_scenario(args.scenario), args.set))
    print(bibtex(keys) if args.bibtex else numbered(keys), end="")
    return EXIT_OK


def cmd_mechanisms(args: argparse.Namespace) -> int:
    """The candidate causes a diagnosis can switch on, for each knee of a scenario (default:
    the embedded natural knee)."""
    from units import registry

    from .candidates import knee_candidates, table
    knees: list[tuple[str, dict]] = [("knee (embedded natural knee)", {})]
    if args.scenario:
        from .scenario import find_scenario, load_scenario
        scenario = load_scenario(find_scenario(args.scenario), args.set)
        knees = [(f"{name} ({scenario.path.name})", spec.unit_structure)
                 for name, spec in scenario.instances.items() if spec.unit == "knee"]
        if not knees:
            raise InputError(f"{scenario.path}: no instance of unit 'knee'")
    for title, structure in knees:
        candidates = knee_candidates(registry.get("knee").declare(**structure))
        print(f"# {title}: {len(candidates)} candidates")
        print(table(candidates), end="")
    return EXIT_OK


def cmd_synthesize(args: argparse.Namespace) -> int:
    """Measured data with a known cause hidden in it (orchestrator.synthesize)."""
    from .study import load_study
    from .synthesize import synthesize
    truth = synthesize(load_study(args.study), args.hidden, args.noise, args.seed, args.output)
    if not args.quiet:
        for trial in truth["trials"]:
            print(f"{trial['name']}: {Path(args.output) / trial['measured']}")
        print(f"truth:  {Path(args.output) / 'truth.json'}")
    return EXIT_OK


def cmd_diagnose(args: argparse.Namespace) -> int:
    """What the simulation gets wrong and why (orchestrator.diagnose)."""
    from .diagnose import diagnose
    from .scenario import find_scenario
    from .study import Study, Trial, load_study
    if args.scheduler and args.workers is not None:
        raise InputError("--scheduler and --workers: give one (the cluster at ADDRESS has "
                         "its own workers)")
    target = Path(args.study)
    if args.measured is not None:       # the short form: one scenario, one measured file
        scenario = find_scenario(args.study)
        study = Study(scenario, [Trial("trial", scenario, Path(args.measured), list(args.set))])
    elif target.suffix in (".yaml", ".yml") and target.is_file():
        study = load_study(target)
    else:
        raise InputError(f"{args.study}: give a study file (kneecosim_study: 1), or a "
                         "scenario with --measured FILE")
    update, close = _progress(args.quiet, "evaluations")
    try:
        result = diagnose(study, args.output, workers=2 if args.workers is None
                          else args.workers, scheduler=args.scheduler, budget=args.budget,
                          time_limit=args.evaluation_limit,
                          explicit_check=args.explicit_check, progress=update)
    except KeyboardInterrupt:
        close()
        print("\nkneecosim: interrupted; the finished evaluations are in "
              f"{Path(args.output) / 'evaluations.h5'}: the same command resumes from them",
              file=sys.stderr)
        return EXIT_INTERRUPTED
    close()
    causes = ", ".join(c.candidate.id for c in result.causes) or "none"
    print(f"verdict: {result.verdict} (cause: {causes}"
          + (f"; as well: {', '.join(result.ambiguous_with)}" if result.ambiguous_with else "")
          + ")")
    for name in ("diagnosis.json", "diagnosis.md"):
        print(Path(args.output) / name)
    return EXIT_OK


def cmd_list(args: argparse.Namespace) -> int:
    from units import registry

    from .scenario import SCENARIOS_DIR
    print("units:")
    for name in registry.names():
        decl = registry.get(name).declare()
        print(f"  {name:<16} {decl.description}")
    print("scenarios:")
    for path in sorted(SCENARIOS_DIR.glob("*.yaml")):
        print(f"  {path.stem}")
    from units.knee import parameter_sets
    from units.knee.unit import MODELS
    print("parameter sets (knee structure option ligament_set):")
    from units.citations import get as reference
    for name in parameter_sets.names():
        first = reference(parameter_sets.get(name).CITATIONS[0]).text()
        print(f"  {name:<16} {first[:90]}")
    print(f"knee models (knee structure option model): {', '.join(MODELS)}")
    return EXIT_OK


def parser() -> argparse.ArgumentParser:
    from .results import package_version
    from .scenario import DEFAULT_SCENARIO
    # "not installed": run from a source tree that was never installed
    own_version = package_version("kneecosim")
    summary, _, exit_codes = (__doc__ or "").partition("\n\n")
    p = argparse.ArgumentParser(prog="kneecosim", description=summary,
                                epilog=" ".join(exit_codes.split()))
    p.add_argument("--version", action="version", version=f"kneecosim {own_version}")
    p.add_argument("--debug", action="store_true",
                   help="show the traceback of an internal error")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")

    def with_set(q: argparse.ArgumentParser) -> None:
        q.add_argument("--set", action="append", default=[], metavar="INSTANCE.PARAM=VALUE",
                       help="override a parameter (repeatable)")

    q = sub.add_parser(
        "run", help=f"run a scenario (default: {DEFAULT_SCENARIO})",
        description=f"Run a scenario (default: {DEFAULT_SCENARIO}, the embedded natural "
                    "knee in the muscle loading rig) and write its HDF5 results as it goes, "
                    "then a PNG plot of them beside the results file (same name, .png).",
        epilog=" ".join(exit_codes.split()))
    q.add_argument("scenario", nargs="?",
                   help=f"scenario file or name (default: {DEFAULT_SCENARIO}; "
                        "'kneecosim list' names the shipped ones)")
    q.add_argument("-o", "--output", help="results file (HDF5); default results/NAME.h5, "
                                          "the plot beside it as results/NAME.png")
    q.add_argument("--quiet", action="store_true",
                   help="print nothing on success (errors still go to stderr)")
    with_set(q)
    q.set_defaults(func=cmd_run)

    q = sub.add_parser("validate", help="check a scenario without running it")
    q.add_argument("scenario")
    with_set(q)
    q.set_defaults(func=cmd_validate)

    q = sub.add_parser("build-fmus", help="build the FMUs of kneecosim units")
    q.add_argument("units", nargs="*", help="unit names (default: all)")
    q.add_argument("-o", "--output", default="fmus-built", help="output folder")
    q.add_argument("--force", action="store_true", help="rebuild even if cached")
    q.set_defaults(func=cmd_build_fmus)

    q = sub.add_parser("inspect", help="variables of an FMU, or instances and connections "
                                       "of a scenario")
    q.add_argument("target", help="FMU file or scenario")
    with_set(q)
    q.set_defaults(func=cmd_inspect)

    q = sub.add_parser("plot", help="plot recorded variables")
    q.add_argument("results")
    q.add_argument("variables", nargs="*", help="INSTANCE/VARIABLE as stored (default: first 8)")
    q.add_argument("-o", "--output", required=True, help="PNG file")
    q.add_argument("--x", default="time", help="variable on the x axis (default time)")
    q.set_defaults(func=cmd_plot)

    q = sub.add_parser("report", help="the knee's standard figures and a summary table of "
                                      "results files, optionally against measured data")
    q.add_argument("results", nargs="+", help="results files (HDF5), overlaid")
    q.add_argument("-o", "--output", required=True, help="output folder")
    q.add_argument("--measured", help="HDF5 file of measured signals, same layout as results: "
                                      "RMS difference of every variable in both")
    q.add_argument("--x", choices=("flexion", "time"), default="flexion",
                   help="x axis: TF flexion (default) or time")
    q.set_defaults(func=cmd_report)

    q = sub.add_parser("calibrate", help="fit knee parameters of a laxity scenario to "
                                         "measured load-displacement points")
    q.add_argument("scenario", help="laxity scenario file or name")
    q.add_argument("--targets", required=True,
                   help="CSV angle,test,load,displacement (deg, name, N or N.m, mm or deg)")
    q.add_argument("--params", required=True,
                   help="YAML: parameters {INSTANCE.PARAMETER: {min, max}}, optional optimizer")
    q.add_argument("-o", "--output", help="output folder (default results/NAME)")
    q.add_argument("--scheduler", metavar="ADDRESS", help="evaluate on this Dask cluster")
    q.add_argument("--workers", type=int, help="local worker processes (default 2; 0: "
                                               "in-process, no Dask)")
    q.add_argument("--log", help="HDF5 log of every evaluation, resumed when it exists "
                                 "(default OUTPUT/evaluations.h5)")
    q.add_argument("--name", help="name of the calibrated set (default Calibrated<YYYYMMDD>)")
    q.add_argument("--quiet", action="store_true", help="no progress bar")
    q.set_defaults(func=cmd_calibrate)

    q = sub.add_parser("static-optimization", help="inverse dynamics and static "
                                                   "optimization of a motion (OpenSim's "
                                                   "batch workflow)")
    q.add_argument("model", help="OpenSim model (.osim), or 'default' for the embedded one")
    q.add_argument("--motion", required=True, help="coordinates (.mot/.sto, e.g. an IK result)")
    q.add_argument("--loads", help="ExternalLoads (.xml with its .mot), e.g. ground reactions")
    q.add_argument("-o", "--output", help="results file (HDF5; default results/MOTION_so.h5)")
    q.add_argument("--lowpass", type=float, default=6.0,
                   help="low-pass cut-off for the coordinates, Hz (negative: none; default 6)")
    q.add_argument("--t0", type=float, default=-math.inf, help="first time to solve")
    q.add_argument("--t1", type=float, default=math.inf, help="last time to solve")
    q.add_argument("--exponent", type=float, default=2.0, help="activation exponent (>= 2)")
    q.add_argument("--reserves", help="YAML {coordinate: optimal_force or {optimal_force, "
                                      "min_control, max_control}} (default: residuals on the "
                                      "pelvis and lumbar joint, weak reserves elsewhere)")
    q.add_argument("--side", choices=("right", "left"), default="right",
                   help="the leg whose muscles give the knee.* outputs")
    q.add_argument("--sto", action="store_true",
                   help="also write OpenSim-style _force.sto and _activation.sto")
    q.set_defaults(func=cmd_static_optimization)

    q = sub.add_parser("export-ssp", help="write an SSP 1.0 package of a scenario")
    q.add_argument("scenario")
    q.add_argument("-o", "--output", required=True, help=".ssp file")
    q.add_argument("--skip-tables", action="store_true",
                   help="leave inputs fed by tables unconnected (SSP has no tables)")
    with_set(q)
    q.set_defaults(func=cmd_export_ssp)

    q = sub.add_parser("citations", help="what to cite for a scenario (its units and data)")
    q.add_argument("scenario", nargs="?", help="scenario file or name (default: the default)")
    q.add_argument("--bibtex", action="store_true", help="BibTeX entries instead of a list")
    with_set(q)
    q.set_defaults(func=cmd_citations)

    q = sub.add_parser("mechanisms", help="the candidate causes of a misfit a diagnosis can "
                       "switch on: id, strengths with unit, range and source")
    q.add_argument("scenario", nargs="?", help="scenario file or name (its knees' ligament "
                   "sets and models); default: the embedded natural knee")
    with_set(q)
    q.set_defaults(func=cmd_mechanisms)

    q = sub.add_parser("synthesize", help="measured files of a study's trials with a known "
                       "cause hidden in them, and truth.json")
    q.add_argument("study", help="study file (kneecosim_study: 1)")
    q.add_argument("--hidden", required=True, metavar="ID[:NAME=VALUE,...]",
                   help="the candidate switched on and its strengths, e.g. "
                   "loss:ACL:fraction=1 ('kneecosim mechanisms' lists them)")
    q.add_argument("--noise", action="append", default=[], metavar="CHANNEL=SIGMA",
                   help="noise of one channel, e.g. knee.tf.anterior=0.1mm or "
                   "knee.quadriceps.force=2%% (repeatable; defaults by unit)")
    q.add_argument("--seed", type=int, default=0, help="noise seed (default 0)")
    q.add_argument("-o", "--output", required=True, type=Path, help="folder for the "
                   "measured files and truth.json")
    q.add_argument("--quiet", action="store_true", help="print nothing on success")
    q.set_defaults(func=cmd_synthesize)

    q = sub.add_parser("diagnose", help="what the simulation gets wrong against measured "
                       "data, the cause among the candidates, the extended model and its "
                       "gain on held-out trials")
    q.add_argument("study", help="study file (kneecosim_study: 1), or a scenario with "
                   "--measured")
    q.add_argument("--measured", help="the short form: one fit trial of SCENARIO against "
                   "this measured file")
    q.add_argument("-o", "--output", required=True, type=Path, help="folder for "
                   "diagnosis.json, diagnosis.md, figures, extended/ and the evaluation log")
    q.add_argument("--workers", type=int, help="local Dask worker processes (default 2; 0: "
                   "in-process)")
    q.add_argument("--scheduler", metavar="ADDRESS", help="an existing Dask cluster")
    q.add_argument("--budget", type=int, help="most model evaluations per fit trial the "
                   "signatures may take (refused before running if exceeded)")
    q.add_argument("--evaluation-limit", type=float, metavar="SECONDS", help="wall-clock "
                   "seconds one model evaluation may take before it counts as a failed run "
                   "(default: 20 x its trial's baseline run, at least 60 s)")
    q.add_argument("--explicit-check", choices=("auto", "always", "never"), default="auto",
                   help="run the fit trials under the explicit knee at the fitted strengths "
                   "and correct the fit for what the quasi-static one leaves out: auto "
                   "(default) where the fit is left beyond noise or an interval is not borne "
                   "out by the misfit, always, or never; the same for the held-out trials' "
                   "gain: auto judges under the explicit knee a held-out trial the cause "
                   "leaves beyond noise, always every one")
    q.add_argument("--quiet", action="store_true", help="no progress bar")
    with_set(q)
    q.set_defaults(func=cmd_diagnose)

    q = sub.add_parser("list", help="units, scenarios and parameter sets")
    q.set_defaults(func=cmd_list)
    for q in sub.choices.values():  # --debug after the command name too
        q.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                       help=argparse.SUPPRESS)
    return p


def main(argv: list[str] | None = None) -> int:
    from .simulator import SimulatorError
    args = parser().parse_args(argv)
    try:
        return args.func(args)
    except (InputError, FileNotFoundError, IsADirectoryError, PermissionError) as exc:
        # a file the user named that cannot be read is input too: the message names it
        print(f"kneecosim: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except SimulatorError as exc:
        print(f"kneecosim: {exc}", file=sys.stderr)
        return EXIT_FAILED
    except KeyboardInterrupt:
        print("\nkneecosim: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except BrokenPipeError:  # the reader went away (kneecosim list | head): not a failure
        import os
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_OK
    except Exception as exc:
        if args.debug:
            traceback.print_exc()
        where = "" if args.debug else "; --debug shows the traceback"
        print(f"kneecosim: internal error in '{args.command}' (a fault of kneecosim, not of "
              f"the input; please report it{where}): {type(exc).__name__}: {exc}",
              file=sys.stderr)
        return EXIT_FAILED


def entry() -> Any:  # pragma: no cover - console script shim
    """The ``kneecosim`` command. pythonfmu 0.7's export library finalizes its interpreter
    state from a C++ static destructor at process exit, and with several of our FMUs loaded
    (a knee, a rig and the static-optimization unit) that teardown corrupted the heap in 4
    of 6 runs after all work was done ("corrupted double-linked list", exit 134). Once an
    FMU has been loaded the command therefore leaves by os._exit with its own status, after
    every file is closed and the output flushed (the test suite does the same)."""
    import os
    code = main()
    from . import fmu
    if fmu.loaded_any():
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)
    sys.exit(code)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
