"""Tests of units.musculoskeletal.static_optimization against OpenSim's own StaticOptimization.

The reference is ``python -m orchestrator.opensim_reference`` (a subprocess: opensim must not
share a process with casadi) on subject01_walk, 0.5–2.5 s (121 frames), with DEFAULT_RESERVES:
OpenSim's InverseDynamicsTool, its StaticOptimization and MuscleAnalysis, about 3 s; run once
as OpenSim sets StaticOptimization up and once with IPOPT's tolerance at 1e-10. Our solver gets OpenSim's muscle-tendon lengths, lengthening speeds and moment arms
and its inverse-dynamics moments, and none of kneecosim's own model code. Those tests skip
when opensim or the shared data is absent; the analytic ones always run.

Measured (OpenSim 4.6, optimizer_convergence_criterion 1e-4 as OpenSim sets it): our forces
differ from OpenSim's by at most 0.50 % of a muscle's peak force RMS (rect_fem_r; the knee
muscles 0.05–0.50 %), and our objective is lower than OpenSim's in every frame (by 4e-5 to
3e-4): the difference is IPOPT's convergence tolerance. With that tolerance at 1e-10 (a second
run, ``--convergence 1e-10``) 120 of the 121 frames agree within 0.054 N (RMS ≤ 0.0025 % of
peak); in the last (t = 2.217 s) IPOPT stops 5 N away, at a higher objective than ours.
"""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import minimize

from conftest import REPO, require_files, shared_data
from orchestrator.opensim_reference import ReferenceRun, load_reference
from units.musculoskeletal.muscles import MillardMuscles
from units.musculoskeletal.static_optimization import (DEFAULT_RESERVES, Reserve, Status,
                                                       reserves_from_spec, reserves_to_spec,
                                                       solve)

GAIT = shared_data() / "gait10dof18musc"
KNEE_MUSCLES = ("rect_fem", "vasti", "hamstrings", "bifemsh", "gastroc")


def _gait_files() -> list[Path]:
    """The model, IK motion, ground-reaction loads and their data, or a skip."""
    files = [GAIT / n for n in ("subject01.osim", "subject01_walk_IK.mot",
                                "subject01_walk_grf.xml", "subject01_walk_grf.mot")]
    require_files(*files)
    return files


def _run_reference(tmp_path_factory: pytest.TempPathFactory, *options: str) -> ReferenceRun:
    files = _gait_files()
    found = subprocess.run([sys.executable, "-c", "import opensim"], capture_output=True)
    if found.returncode != 0:
        pytest.skip("opensim cannot be imported: " + found.stderr.decode()[-200:])
    out = tmp_path_factory.mktemp("opensim-reference")
    done = subprocess.run([sys.executable, "-m", "orchestrator.opensim_reference", str(files[0]),
                           "--motion", str(files[1]), "--loads", str(files[2]), "-o", str(out),
                           "--t0", "0.5", "--t1", "2.5", *options], cwd=REPO,
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    return load_reference(out)


@pytest.fixture(scope="module")
def reference(tmp_path_factory: pytest.TempPathFactory) -> ReferenceRun:
    """OpenSim's static optimization as OpenSim sets it up (IPOPT tolerance 1e-4)."""
    return _run_reference(tmp_path_factory)


@pytest.fixture(scope="module")
def tight_reference(tmp_path_factory: pytest.TempPathFactory) -> ReferenceRun:
    """The same with IPOPT's tolerance at 1e-10."""
    return _run_reference(tmp_path_factory, "--convergence", "1e-10")


def _ours(reference: ReferenceRun, tau: np.ndarray | None = None, **options: object):
    """Our static optimization on OpenSim's lengths, speeds, moment arms and (unless ``tau``
    is given) inverse dynamics, with OpenSim's activation bounds and the run's reserves."""
    muscles = MillardMuscles(reference.parameters)
    per_activation = muscles.force_per_activation(reference.length, reference.speed)
    options = {"reserves": reference.reserves,
               "activation_bounds": muscles.activation_bounds, **options}
    tau = reference.generalized_forces if tau is None else tau
    return solve(reference.moment_arms, per_activation, tau, reference.coordinates, **options)


# ------------------------------------------------------------------ against OpenSim

def test_reference_run(reference: ReferenceRun) -> None:
    assert reference.time.shape == (121,)
    assert reference.reserves == DEFAULT_RESERVES
    assert len(reference.muscles) == 18 and len(reference.coordinates) == 10
    assert reference.index["so_wall_time_s"] > 0
    # What OpenSim's SO applied per unit activation is the muscle's
    # calcInextensibleTendonActiveFiberForce(s, 1), and ours is the same number.
    active = reference.activations > 0.02
    ratio = reference.forces[active] / reference.activations[active]
    np.testing.assert_allclose(ratio, reference.force_per_activation[active], rtol=1e-6)
    ours = MillardMuscles(reference.parameters).force_per_activation(reference.length,
                                                                     reference.speed)
    fiso = np.array([p.max_isometric_force for p in reference.parameters])
    assert np.max(np.abs(ours - reference.force_per_activation) / fiso) < 1e-9


def test_reproduces_opensim_static_optimization(reference: ReferenceRun) -> None:
    result = _ours(reference)
    peak = np.max(np.abs(reference.forces), axis=0)
    rms = np.sqrt(np.mean((result.forces - reference.forces) ** 2, axis=0)) / peak * 100
    table = "\n".join(f"  {name:14s} RMS {v:6.3f} % of peak {p:7.1f} N"
                      for name, v, p in zip(reference.muscles, rms, peak))
    print("\nforces vs OpenSim StaticOptimization:\n" + table)
    knee = [i for i, name in enumerate(reference.muscles) if name.rsplit("_", 1)[0]
            in KNEE_MUSCLES]
    assert len(knee) == 10
    assert np.all(rms[knee] <= 10.0), table        # the acceptance
    assert np.all(rms <= 1.0), table               # what we achieve: IPOPT's tolerance
    # Residuals carry exactly the pelvis and lumbar moments, whoever solves.
    strong = [k for k, r in enumerate(reference.reserves) if r.optimal_force == 1000.0]
    np.testing.assert_allclose(result.reserve_forces[:, strong],
                               reference.reserve_forces[:, strong], atol=0.02)
    # And our optimum is at least as good as OpenSim's in every frame.
    ours = np.sum(result.activations ** 2, 1) + np.sum(result.reserve_controls ** 2, 1)
    theirs = (np.sum(reference.activations ** 2, 1)
              + np.sum(reference.reserve_controls ** 2, 1))
    assert np.all(ours <= theirs + 1e-9)


def test_agrees_frame_by_frame_with_a_converged_opensim(tight_reference: ReferenceRun) -> None:
    """With IPOPT converged, what is left is the 0.01 N difference between OpenSim's implicit
    moments and its inverse dynamics tool's, and one frame (t = 2.217 s) where IPOPT stops at a
    higher objective than our optimum."""
    result = _ours(tight_reference)
    worst = np.max(np.abs(result.forces - tight_reference.forces), axis=1)
    assert np.count_nonzero(worst > 0.1) <= 1, worst
    close = worst <= 0.1
    peak = np.max(np.abs(tight_reference.forces), axis=0)
    rms = np.sqrt(np.mean((result.forces[close] - tight_reference.forces[close]) ** 2,
                          axis=0)) / peak * 100
    assert np.all(rms < 0.01)


def test_moment_balance_and_bounds(reference: ReferenceRun) -> None:
    result = _ours(reference)
    assert np.all(result.status == Status.OPTIMAL) and result.problems() == []
    scale = 1 + np.abs(reference.generalized_forces)
    assert np.max(np.abs(result.violation) / scale) < 1e-10
    assert np.all(result.activations >= 0.01 - 1e-12) and np.all(result.activations <= 1 + 1e-12)
    bounds = np.array([[r.min_control, r.max_control] for r in reference.reserves])
    assert np.all((result.reserve_controls >= bounds[:, 0]) &
                  (result.reserve_controls <= bounds[:, 1]))
    # Recomputed from the outputs, not taken from the solver.
    achieved = (np.einsum("fcm,fm->fc", reference.moment_arms, result.forces)
                + result.reserve_forces @ np.array(
                    [[r.coordinate == c for r in reference.reserves]
                     for c in reference.coordinates], dtype=float).T)
    np.testing.assert_allclose(achieved, reference.generalized_forces, atol=1e-8)


def test_an_infeasible_frame_is_reported(reference: ReferenceRun) -> None:
    frame, knee = 40, reference.coordinates.index("knee_angle_r")
    tau = reference.generalized_forces.copy()
    tau[frame, knee] += 1e4                    # far beyond the muscles and the ±100 N·m reserve
    result = _ours(reference, tau=tau)
    baseline = _ours(reference)
    assert np.flatnonzero(result.status != Status.OPTIMAL).tolist() == [frame]
    assert result.status[frame] == Status.INFEASIBLE
    problems = result.problems(reference.time, reference.coordinates)
    assert len(problems) == 1
    assert problems[0].startswith(f"frame {frame} (t = {reference.time[frame]:.6g} s): "
                                  "infeasible; unbalanced knee_angle_r +")
    # The frame's answer is the closest the actuators get, within their bounds, not garbage.
    assert 9000 < result.violation[frame, knee] < 1e4
    assert np.all((result.activations[frame] >= 0.01 - 1e-12)
                  & (result.activations[frame] <= 1 + 1e-12))
    knee_reserve = [r.coordinate for r in reference.reserves].index("knee_angle_r")
    assert result.reserve_controls[frame, knee_reserve] == pytest.approx(100.0)
    others = np.arange(len(tau)) != frame
    np.testing.assert_allclose(result.activations[others], baseline.activations[others],
                               atol=1e-10)


def test_without_residuals_every_frame_is_infeasible(reference: ReferenceRun) -> None:
    result = _ours(reference, reserves=())
    assert np.all(result.status == Status.INFEASIBLE)
    # No muscle moves the pelvis or crosses the lumbar joint: all of it stays unbalanced.
    unreachable = [reference.coordinates.index(c)
                   for c in ("pelvis_tilt", "pelvis_tx", "pelvis_ty", "lumbar_extension")]
    np.testing.assert_allclose(result.violation[:, unreachable],
                               reference.generalized_forces[:, unreachable], atol=1e-6)


def test_warm_start_matches_cold_start(reference: ReferenceRun) -> None:
    warm = _ours(reference)
    cold = _ours(reference, warm_start=False)
    np.testing.assert_allclose(warm.activations, cold.activations, atol=1e-10)
    np.testing.assert_allclose(warm.reserve_controls, cold.reserve_controls, atol=1e-10)
    assert warm.iterations.sum() < 0.5 * cold.iterations.sum()
    # A trial solved in two calls, the second warm-started from the first, is the same.
    muscles = MillardMuscles(reference.parameters)
    fpa = muscles.force_per_activation(reference.length, reference.speed)
    half = 60
    first = solve(reference.moment_arms[:half], fpa[:half],
                  reference.generalized_forces[:half], reference.coordinates,
                  reference.reserves, activation_bounds=muscles.activation_bounds)
    second = solve(reference.moment_arms[half:], fpa[half:],
                   reference.generalized_forces[half:], reference.coordinates,
                   reference.reserves, activation_bounds=muscles.activation_bounds,
                   initial=first)
    np.testing.assert_allclose(second.activations, warm.activations[half:], atol=1e-10)
    assert second.iterations[0] <= 5


def test_the_whole_pipeline_reproduces_opensim(reference: ReferenceRun) -> None:
    """The issue's acceptance: kneecosim end to end on the files (its .osim and ExternalLoads
    import, OpenSim's coordinate filtering, its own inverse dynamics, muscle paths, Millard
    muscles and solver: ``trial.static_optimization_trial``) against OpenSim's
    StaticOptimization on the same trial. RMS difference as % of OpenSim's peak force, ≤ 10 %
    for the knee-spanning muscles; moments balanced by muscles and reserves at every frame.
    Measured: at most 0.50 % (rect_fem_r), all 18 muscles as with OpenSim's own geometry."""
    from orchestrator.importers.osim_model import read_osim_model
    from orchestrator.importers.osim_motion import read_external_loads, read_osim_motion
    from units.musculoskeletal.trial import static_optimization_trial
    model = read_osim_model(GAIT / "subject01.osim")
    t, q = read_osim_motion(GAIT / "subject01_walk_IK.mot", model)
    loads = read_external_loads(GAIT / "subject01_walk_grf.xml", model)
    trial = static_optimization_trial(model, t, q, loads, time_range=(0.5, 2.5),
                                      reserves=reference.reserves)
    np.testing.assert_allclose(trial.time, reference.time, atol=1e-9)
    assert trial.so.feasible.all()
    order = [trial.muscles.index(m) for m in reference.muscles]
    ours = trial.so.forces[:, order]
    rms = np.sqrt(np.mean((ours - reference.forces) ** 2, axis=0))
    percent = dict(zip(reference.muscles, 100 * rms / np.abs(reference.forces).max(axis=0)))
    print("\nRMS % of OpenSim's peak:", {m: round(v, 3) for m, v in percent.items()})
    knee = {m: v for m, v in percent.items() if m.rsplit("_", 1)[0] in KNEE_MUSCLES}
    assert len(knee) == 10 and max(knee.values()) <= 10.0, knee
    assert max(percent.values()) < 1.0              # what it measures: ≈ OpenSim's tolerance
    balance = (np.einsum("ncm,nm->nc", trial.moment_arms, trial.so.forces)
               + trial.so.reserve_forces @ _reserve_matrix(trial))
    np.testing.assert_allclose(balance, trial.generalized_forces, atol=1e-6)
    lo, hi = MillardMuscles([m.mechanics for m in model.muscles]).activation_bounds
    assert np.all(trial.so.activations >= lo - 1e-9) and np.all(trial.so.activations <= hi + 1e-9)


def _reserve_matrix(trial) -> np.ndarray:
    """(n_reserves, n_coords): which coordinate each reserve's force acts on."""
    M = np.zeros((len(trial.reserves), len(trial.coordinates)))
    for k, r in enumerate(trial.reserves):
        M[k, trial.coordinates.index(r.coordinate)] = 1.0
    return M


# ------------------------------------------------------------------ analytic and synthetic

@pytest.mark.parametrize("p", [2.0, 3.0])
def test_closed_form_single_coordinate(p: float) -> None:
    """One coordinate, three muscles of strengths s_i = F_i r_i, no bound active: the
    stationarity of Σ a^p under Σ s_i a_i = τ gives a_i = c s_i^(1/(p−1))."""
    s = np.array([100.0, 200.0, 300.0])
    tau = 60.0
    c = tau / np.sum(s ** (p / (p - 1)))
    result = solve(np.array([[[0.05, 0.1, 0.15]]]), np.array([[2000.0, 2000.0, 2000.0]]),
                   np.array([[tau]]), ["q"], (), exponent=p)
    assert result.status[0] == Status.OPTIMAL
    np.testing.assert_allclose(result.activations[0], c * s ** (1 / (p - 1)), rtol=1e-9)
    np.testing.assert_allclose(result.forces[0], result.activations[0] * 2000.0)


def test_closed_form_infeasible() -> None:
    arms = np.array([[[0.05, 0.1, 0.15]]])
    result = solve(arms, np.full((1, 3), 2000.0), np.array([[1000.0]]), ["q"], ())
    assert result.status[0] == Status.INFEASIBLE
    np.testing.assert_allclose(result.activations[0], 1.0)      # all out: 600 N·m
    assert result.violation[0, 0] == pytest.approx(400.0, rel=1e-6)
    assert result.problems([0.25], ["q"]) == [
        "frame 0 (t = 0.25 s): infeasible; unbalanced q +400"]
    # A reserve on q absorbs what the muscles cannot.
    helped = solve(arms, np.full((1, 3), 2000.0), np.array([[1000.0]]), ["q"],
                   (Reserve("q", 1.0, -500.0, 500.0),))
    assert helped.status[0] == Status.OPTIMAL
    assert helped.reserve_forces[0, 0] + helped.forces[0] @ arms[0, 0] == pytest.approx(1000.0)


@pytest.mark.parametrize("seed", range(4))
def test_exponent_three_is_optimal(seed: int) -> None:
    """p = 3 on random feasible problems (4 coordinates, 12 muscles, two weak reserves, lower
    bounds 0.01): the Karush-Kuhn-Tucker conditions hold, and scipy's SLSQP finds nothing
    better."""
    rng = np.random.default_rng(seed)
    arms = rng.normal(0.0, 0.04, (1, 4, 12))
    fpa = rng.uniform(200.0, 2000.0, (1, 12))
    truth = rng.uniform(0.05, 0.5, 12)
    tau = np.einsum("fcm,fm->fc", arms, fpa * truth)
    reserves = (Reserve("q0", 1.0, -50.0, 50.0), Reserve("q2", 1.0, -50.0, 50.0))
    result = solve(arms, fpa, tau, ["q0", "q1", "q2", "q3"], reserves,
                   activation_bounds=(0.01, 1.0), exponent=3)
    assert result.status[0] == Status.OPTIMAL
    assert np.max(np.abs(result.violation)) < 1e-9
    x = np.concatenate([result.activations[0], result.reserve_controls[0]])
    b = np.concatenate([arms[0] * fpa[0], np.array([[1, 0], [0, 0], [0, 1], [0, 0]])], axis=1)
    lower = np.r_[np.full(12, 0.01), -50.0, -50.0]
    gradient = 3 * np.sign(x) * x ** 2
    # Stationary on the free variables, gradient pointing outward at the active bounds.
    free = x > lower + 1e-9
    nu = np.linalg.lstsq(b[:, free].T, gradient[free], rcond=None)[0]
    np.testing.assert_allclose(b[:, free].T @ nu, gradient[free], atol=1e-10)
    assert np.all(gradient[~free] - b[:, ~free].T @ nu >= -1e-10)
    assert np.any(~free)                               # some lower bound is active
    bounds = [(lo, 1.0) for lo in lower[:12]] + [(-50.0, 50.0)] * 2
    other = minimize(lambda z: np.sum(np.abs(z) ** 3), np.r_[truth, 0, 0],
                     jac=lambda z: 3 * np.sign(z) * z ** 2, method="SLSQP", bounds=bounds,
                     constraints=[{"type": "eq", "fun": lambda z: b @ z - tau[0],
                                   "jac": lambda z: b}], options={"ftol": 1e-12})
    if np.max(np.abs(b @ other.x - tau[0])) < 1e-8:
        assert np.sum(np.abs(x) ** 3) <= np.sum(np.abs(other.x) ** 3) + 1e-12


def test_argument_checks() -> None:
    arms, fpa, tau = np.zeros((1, 1, 2)), np.ones((1, 2)), np.zeros((1, 1))
    with pytest.raises(ValueError, match="below 2"):
        solve(arms, fpa, tau, ["q"], (), exponent=1.5)
    with pytest.raises(ValueError, match="not one of the coordinates"):
        solve(arms, fpa, tau, ["q"], (Reserve("other", 1.0),))
    with pytest.raises(ValueError, match="shapes disagree"):
        solve(arms, np.ones((2, 2)), tau, ["q"], ())
    with pytest.raises(ValueError, match="optimal_force"):
        Reserve("q", 0.0)


def test_reserve_spec_round_trip() -> None:
    assert reserves_from_spec(reserves_to_spec(DEFAULT_RESERVES)) == DEFAULT_RESERVES
    assert reserves_from_spec({"q": 2.0}) == (Reserve("q", 2.0),)
    assert reserves_from_spec({"q": {"optimal_force": 1, "min_control": "-inf",
                                     "max_control": 3}})[0].min_control == -np.inf
    assert {r.coordinate for r in DEFAULT_RESERVES} >= {"pelvis_tx", "knee_angle_r",
                                                        "lumbar_extension"}


# ------------------------------------------------------------------ the command line

def test_cli_writes_results_a_scenario_reader_takes_and_opensim_sto(tmp_path, capsys):
    from orchestrator.cli import main
    from orchestrator.results import read_results
    from orchestrator.table_files import read_sto
    model, motion, loads, _ = _gait_files()
    out = tmp_path / "walk.h5"
    code = main(["static-optimization", str(model), "--motion", str(motion), "--loads",
                 str(loads), "-o", str(out), "--t0", "0.5", "--t1", "1.0", "--sto"])
    assert code == 0, capsys.readouterr().err
    printed = capsys.readouterr().out
    assert "31 frames" in printed and "reserve pelvis_ty: peak" in printed
    results = read_results(out)
    assert results["attrs"]["status"] == "completed"
    assert results["time"].size == 31
    knee = results["muscles/knee.RF.force"] + results["muscles/knee.VI.force"] + \
        results["muscles/knee.VL.force"] + results["muscles/knee.VM.force"]
    np.testing.assert_allclose(knee, results["muscles/muscle.rect_fem_r.force"]
                               + results["muscles/muscle.vasti_r.force"], rtol=1e-12)
    np.testing.assert_allclose(results["muscles/knee.SM.force"] + results["muscles/knee.BF.force"],
                               results["muscles/muscle.hamstrings_r.force"]
                               + results["muscles/muscle.bifemsh_r.force"], rtol=1e-12)
    forces = read_sto(tmp_path / "walk_force.sto")
    np.testing.assert_allclose(forces.columns["vasti_r"], results["muscles/muscle.vasti_r.force"],
                               rtol=1e-9)
    assert "reserve_knee_angle_r" in forces.columns


def test_cli_reports_frames_no_actuator_can_balance(tmp_path, capsys):
    """Reserves too weak for the pelvis (no muscle can hold it up): every frame is
    reported with its time and the unbalanced coordinates, the exit code is 1 and the file
    says so; the forces are the closest bounded answer, flagged, not a silent optimum."""
    from orchestrator.cli import main
    from orchestrator.results import read_results
    model, motion, loads, _ = _gait_files()
    spec = tmp_path / "weak.yaml"
    spec.write_text("pelvis_ty: {optimal_force: 1.0, min_control: -1, max_control: 1}\n")
    out = tmp_path / "weak.h5"
    code = main(["static-optimization", str(model), "--motion", str(motion), "--loads",
                 str(loads), "-o", str(out), "--t0", "0.5", "--t1", "0.6",
                 "--reserves", str(spec)])
    err = capsys.readouterr().err
    assert code == 1
    assert "frame 0 (t = 0.499999 s): infeasible; unbalanced" in err and "pelvis_ty" in err
    results = read_results(out)
    assert results["attrs"]["status"] == "infeasible_frames"
    assert np.all(results["muscles/status"] == 1)


def test_cli_names_the_file_of_a_motion_that_does_not_fit_the_model(tmp_path, capsys):
    from orchestrator.cli import main
    model, motion, loads, _ = _gait_files()
    bad = tmp_path / "bad.mot"
    bad.write_text(motion.read_text().replace("knee_angle_r", "knee_flexion_r"))
    code = main(["static-optimization", str(model), "--motion", str(bad)])
    err = capsys.readouterr().err
    assert code == 2
    assert "bad.mot" in err and "knee_flexion_r" in err


# ------------------------------------------------------------------ the frames solved

def _seated_extension_mot(path: Path, start: float = 0.0, stop: float = 1.0,
                          rate: float = 60.0) -> Path:
    """The default model seated (hips at 90°, left knee at 90°), the right knee extending
    from 90° to 10° and back, time stamps rounded as a .mot writes them (so the filter
    resamples, as on a real IK file)."""
    from units.musculoskeletal.default_model import default_model
    names = default_model().coordinate_names
    time = np.round(np.linspace(start, stop, int(round((stop - start) * rate)) + 1), 8)
    phase = (time - start) / (stop - start)
    columns = {c: np.zeros_like(time) for c in names}
    columns["pelvis_ty"] += 0.9946
    columns["hip_flexion_r"] += 90.0
    columns["hip_flexion_l"] += 90.0
    columns["knee_angle_l"] -= 90.0
    columns["knee_angle_r"] = -(50.0 + 40.0 * np.cos(2 * np.pi * phase))
    lines = ["Coordinates", "version=1", f"nRows={time.size}", f"nColumns={len(names) + 1}",
             "inDegrees=yes", "endheader", "\t".join(["time", *names])]
    lines += ["\t".join(f"{v:.8f}" for v in (t, *(columns[c][k] for c in names)))
              for k, t in enumerate(time)]
    path.write_text("\n".join(lines) + "\n")
    return path


def test_by_default_only_the_motions_own_frames_are_solved(tmp_path, capsys):
    """Without --t0/--t1 the frames are the motion's, 0–1 s here: none of the filter's
    padding (its reflected half-motion before and after, where the reflected coordinates
    give absurd moments) is solved or written. Needs no shared data: the embedded model."""
    from orchestrator.cli import main
    from orchestrator.results import read_results
    motion = _seated_extension_mot(tmp_path / "seated.mot")
    out = tmp_path / "seated.h5"
    code = main(["static-optimization", "default", "--motion", str(motion), "-o", str(out)])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    time = read_results(out)["time"]
    # the processed sample of t = 0 lands within rounding of it (the resampled grid)
    assert time.size == 61 and "61 frames" in captured.out
    assert time[0] == pytest.approx(0.0, abs=1e-5) and time[-1] == pytest.approx(1.0, abs=1e-5)
    assert np.all((time > -1e-5) & (time <= 1.0))
    # the same frames as naming the motion's range explicitly
    code = main(["static-optimization", "default", "--motion", str(motion), "-o",
                 str(tmp_path / "explicit.h5"), "--t0", "0", "--t1", "1"])
    assert code == 0, capsys.readouterr().err
    np.testing.assert_array_equal(read_results(tmp_path / "explicit.h5")["time"], time)


def test_a_time_range_outside_the_motion_is_bad_input(tmp_path, capsys):
    from orchestrator.cli import main
    from orchestrator.static_optimization import run_static_optimization
    from units.errors import InputError
    motion = _seated_extension_mot(tmp_path / "seated.mot")
    for t0, t1, wrong in ((1.5, 2.0, "start 1.5 s and end 2 s are"),
                          (-0.5, 0.5, "start -0.5 s is"), (0.0, 1.2, "end 1.2 s is")):
        with pytest.raises(InputError, match=f"seated.mot: time range {t0:g} to {t1:g} s: "
                                             f"{wrong} outside 0 to 1 s, the times the "
                                             "motion covers"):
            run_static_optimization("default", motion, None, tmp_path / "x.h5",
                                    time_range=(t0, t1))
        assert not (tmp_path / "x.h5").exists()
    with pytest.raises(InputError, match="time range 0.8 to 0.2 s: the start is after the end"):
        run_static_optimization("default", motion, None, tmp_path / "x.h5",
                                time_range=(0.8, 0.2))
    code = main(["static-optimization", "default", "--motion", str(motion), "-o",
                 str(tmp_path / "x.h5"), "--t0", "2"])
    err = capsys.readouterr().err
    assert code == 2 and "time range 2 to inf s: start 2 s is outside 0 to 1 s" in err
    assert "seated.mot" in err


def test_the_window_is_where_the_motion_and_every_load_overlap():
    """Loads are interpolated, not extrapolated: by default the frames are those both the
    motion and the loads cover; a bound past either is refused by name."""
    from units.errors import InputError
    from units.musculoskeletal.dynamics import ExternalLoad
    from units.musculoskeletal.trial import solvable_window
    time = np.linspace(0.0, 2.5, 151)

    def load(first: float, last: float) -> ExternalLoad:
        t = np.linspace(first, last, 50)
        return ExternalLoad("grf", "calcn_r", t, np.zeros((50, 3)), np.zeros((50, 3)),
                            np.zeros((50, 3)))

    assert solvable_window(time) == (0.0, 2.5)
    assert solvable_window(time, [load(-1.0, 3.0)]) == (0.0, 2.5)
    assert solvable_window(time, [load(0.2, 3.0), load(-1.0, 2.0)]) == (0.2, 2.0)
    assert solvable_window(time, [load(0.2, 3.0)], (-np.inf, 1.0)) == (0.2, 1.0)
    # time stamps rounded to 1e-8 s still name the end
    assert solvable_window(time, (), (-1e-8, 2.5 + 1e-8)) == (0.0, 2.5)
    with pytest.raises(InputError, match="start 0.1 s is outside 0.2 to 2.5 s, the times "
                                         "both the motion and the external loads cover$"):
        solvable_window(time, [load(0.2, 3.0)], (0.1, 1.0))
    with pytest.raises(InputError, match="share no time"):
        solvable_window(time, [load(3.0, 4.0)])


def test_the_filters_padding_is_never_returned():
    """coordinate_trajectories pads the data by half its length at each end to condition
    the filter; without a time range it returns the data's own samples, not the pads."""
    from units.musculoskeletal.filtering import coordinate_trajectories
    time = np.round(np.linspace(0.0, 2.5, 151), 8)
    q = np.column_stack([np.sin(time), time ** 2])
    for cutoff in (6.0, -1.0):
        t, qs, qd, qdd = coordinate_trajectories(time, q, cutoff)
        assert t.size == 151 and qs.shape == (151, 2)
        # the resampled grid (step: the smallest rounded one) drifts from the time stamps
        # by their rounding, 1e-8 s a step: here 1.5e-6 s at the end, a thousandth of a step
        assert t[0] == pytest.approx(0.0, abs=1e-5) and t[-1] == pytest.approx(2.5, abs=1e-5)
        assert t[0] > -1e-5 and t[-1] <= 2.5
    t, *_ = coordinate_trajectories(time, q, 6.0, (3.0, 4.0))
    assert t.size == 0
