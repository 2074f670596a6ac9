"""Master algorithms on the coupled two-mass oscillator (Schuller2022),
split into two FMUs with position coupling, against the exact solution
x1(t) = ½(cos 2πt + cos 6πt)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from fmus.build import build_fmu
from orchestrator.algorithms import make_algorithm
from orchestrator.connections import Connection, ConnectionError_, Endpoint
from orchestrator.execution import Execution
from orchestrator.fmu import FMUSimulator
from orchestrator.inprocess import InProcessSimulator
from units.plants.oscillator import OscillatorMass
from units.signals.gain import Gain

K, KC = 4 * math.pi**2, 16 * math.pi**2


class Samples:
    """Observer that keeps x, v of both masses at every macro step."""

    def start(self, ex: Execution) -> None:
        for m in ("m1", "m2"):
            ex.request_outputs(m, ["x", "v"])
        self.rows = []

    def observe(self, ex: Execution, n: int) -> None:
        self.rows.append([ex.time(n)] + [ex.value(m, v) for m in ("m1", "m2") for v in "xv"])

    def finish(self, ex, status, error) -> None:
        self.array = np.array(self.rows)


def oscillator(algorithm: dict, H: float, backend: str = "fmu", stop: float = 1.0):
    if backend == "fmu":
        path = build_fmu("oscillator_mass")
        sims = {m: FMUSimulator(path, m) for m in ("m1", "m2")}
    else:
        sims = {m: InProcessSimulator(OscillatorMass, m) for m in ("m1", "m2")}
    conns = [Connection(Endpoint("m1", "x"), Endpoint("m2", "x_other")),
             Connection(Endpoint("m2", "x"), Endpoint("m1", "x_other"))]
    rec = Samples()
    ex = Execution(sims, conns, algorithm=make_algorithm(algorithm), step_size=H,
                   stop_time=stop, start_values={"m1": {"x0": 1.0}}, observers=[rec])
    ex.run()
    r = rec.array
    t, x1, v1, x2, v2 = r.T
    exact = 0.5 * (np.cos(2 * np.pi * t) + np.cos(6 * np.pi * t))
    energy = 0.5 * v1**2 + 0.5 * v2**2 + 0.5 * K * (x1**2 + x2**2) + 0.5 * KC * (x1 - x2)**2
    return float(np.max(np.abs(x1 - exact))), energy, ex.stats


def orders(algorithm: dict) -> tuple[list[float], list[float]]:
    errors = [oscillator(algorithm, H)[0] for H in (0.01, 0.005, 0.0025)]
    return errors, [errors[i] / errors[i + 1] for i in range(2)]


def test_zoh_is_first_order():
    for kind in ("jacobi", "gauss_seidel"):
        errors, ratios = orders({"type": kind, "extrapolation": "zoh"})
        assert all(1.8 < r < 2.2 for r in ratios), (kind, errors, ratios)


def test_linear_extrapolation_is_second_order():
    for kind in ("jacobi", "gauss_seidel"):
        errors, ratios = orders({"type": kind, "extrapolation": "linear"})
        assert all(3.6 < r < 4.4 for r in ratios), (kind, errors, ratios)
        zoh_error = oscillator({"type": kind, "extrapolation": "zoh"}, 0.01)[0]
        assert errors[0] < zoh_error / 3


def test_reference_accuracies_at_H_0_01():
    """Reference §7 (H = 0.01): Jacobi ZOH 0.404, Gauss-Seidel ZOH 0.104, linear Jacobi
    0.033, linear Gauss-Seidel 0.015, iteration with rollback and linear interpolation
    0.0066. Our masters must be at least as accurate as each of those."""
    assert oscillator({"type": "jacobi"}, 0.01)[0] <= 0.404
    assert oscillator({"type": "gauss_seidel"}, 0.01)[0] <= 0.104
    assert oscillator({"type": "jacobi", "extrapolation": "linear"}, 0.01)[0] <= 0.033
    assert oscillator({"type": "gauss_seidel", "extrapolation": "linear"}, 0.01)[0] <= 0.015
    error, _, stats = oscillator({"type": "iterative", "extrapolation": "linear",
                                  "substeps": 10}, 0.01)
    assert error <= 0.0066
    assert stats.iterations > 0 and stats.not_converged_steps == 0


def test_iterated_zoh_stays_first_order():
    errors, ratios = orders({"type": "iterative", "extrapolation": "zoh"})
    assert all(1.8 < r < 2.2 for r in ratios), (errors, ratios)


def test_energy_jacobi_blows_up_gauss_seidel_conserves():
    """Over 20 periods of the slow mode: Jacobi/ZOH pumps energy in; Gauss-Seidel with
    exact sub-integration conserves it (measured: to round-off, |ΔE/E| ≈ 2e-13)."""
    _, e_jacobi, _ = oscillator({"type": "jacobi"}, 0.005, "inprocess", stop=20.0)
    _, e_gs, _ = oscillator({"type": "gauss_seidel"}, 0.005, "inprocess", stop=20.0)
    assert e_jacobi[-1] / e_jacobi[0] > 10.0
    drift = np.abs(e_gs / e_gs[0] - 1.0)
    assert drift.max() < 1e-10


def test_fmu_and_inprocess_agree_bit_for_bit():
    for alg in ({"type": "jacobi"}, {"type": "iterative", "extrapolation": "linear"}):
        a = oscillator(alg, 0.01, "fmu")
        b = oscillator(alg, 0.01, "inprocess")
        assert a[0] == b[0]
        assert np.array_equal(a[1], b[1])


def _chain(connections, gains=("g1", "g2")):
    sims = {g: InProcessSimulator(Gain, g) for g in gains}
    return Execution(sims, connections, algorithm=make_algorithm({"type": "jacobi"}),
                     step_size=0.1, stop_time=1.0, start_values={"g1": {"factor": 2.0}})


def test_algebraic_loop_is_reported():
    loop = [Connection(Endpoint("g1", "y"), Endpoint("g2", "u")),
            Connection(Endpoint("g2", "y"), Endpoint("g1", "u"))]
    with pytest.raises(ConnectionError_, match=r"algebraic loop: g1\.u -> g1\.y -> g2\.u"):
        _chain(loop).run()


def test_feedthrough_is_propagated_within_the_step():
    class Last:
        def start(self, ex):
            ex.request_outputs("g2", ["y"])

        def observe(self, ex, n):
            self.y = ex.value("g2", "y")

        def finish(self, *a):
            pass

    obs = Last()
    ex = _chain([Connection(Endpoint("g1", "y"), Endpoint("g2", "u"))])
    ex.observers.append(obs)
    ex.start_values["g1"]["u"] = 3.0
    ex.run()
    assert obs.y == 6.0  # g2 sees g1's output of the same instant: 2*3, then *1


def test_decimation_steps_a_slow_unit_every_n_steps():
    calls = []

    class Counting(OscillatorMass):
        def step(self, t, dt):
            calls.append((t, dt))
            super().step(t, dt)

    sims = {"m1": InProcessSimulator(Counting, "m1"), "m2": InProcessSimulator(OscillatorMass, "m2")}
    conns = [Connection(Endpoint("m1", "x"), Endpoint("m2", "x_other")),
             Connection(Endpoint("m2", "x"), Endpoint("m1", "x_other"))]
    Execution(sims, conns, algorithm=make_algorithm({"type": "jacobi"}), step_size=0.01,
              stop_time=1.0, decimation={"m1": 5}).run()
    assert len(calls) == 20
    assert all(abs(dt - 0.05) < 1e-15 for _, dt in calls)
    assert calls[-1][0] == pytest.approx(0.95, abs=1e-12)


def test_time_has_no_drift():
    ex = Execution({"m": InProcessSimulator(OscillatorMass, "m")}, [],
                   algorithm=make_algorithm({}), step_size=0.1, stop_time=1e5)
    assert ex.time(ex.n_steps) == 1e5  # integer ticks; summing 0.1 a million times drifts


def test_a_wall_clock_limit_stops_the_run_after_the_step_that_passes_it(monkeypatch):
    from orchestrator import wall_limit
    from orchestrator.execution import RunFailed
    clock = iter(range(1000))       # one "second" per reading: start 0, after step n: n + 1
    monkeypatch.setattr(wall_limit.time, "perf_counter", lambda: float(next(clock)))
    rec = Samples()
    ex = Execution({m: InProcessSimulator(OscillatorMass, m) for m in ("m1", "m2")}, [],
                   algorithm=make_algorithm({}), step_size=0.1, stop_time=1.0,
                   observers=[wall_limit.WallClockLimit(3.5, "a test's"), rec])
    with pytest.raises(RunFailed, match=r"t = 0\.3 s .*WallTimeExceeded: 4 s of wall "
                       r"time, past the limit of 3\.5 s \(a test's\)") as info:
        ex.run()
    assert info.value.time == pytest.approx(0.3)
    assert [row[0] for row in rec.rows] == pytest.approx([0.0, 0.1, 0.2])  # limit first
    with pytest.raises(ValueError, match="positive"):
        wall_limit.WallClockLimit(0.0)
