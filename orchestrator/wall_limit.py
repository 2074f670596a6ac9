"""A limit on a run's wall-clock time, as an observer of its execution.

A diagnosis runs hundreds of model evaluations; one that will not finish (measured: a
quasi-static knee whose equilibrium search crawls under a strong lateral meniscus, 24 min
for an evaluation that takes 6–10 s elsewhere) would hold the whole diagnosis. The check
runs after every macro step, so a run ends at most one macro step past its limit; the
step itself is bounded by the unit (the quasi-static knee: two equilibrium solves of at most
50 iterations each).
"""
from __future__ import annotations

import time
from typing import Any


class WallTimeExceeded(RuntimeError):
    """A run took longer, in wall-clock time, than it was allowed."""


class WallClockLimit:
    """Stops an execution once it has run ``seconds`` of wall-clock time."""

    def __init__(self, seconds: float, why: str = "") -> None:
        if not seconds > 0.0:
            raise ValueError(f"a wall-clock limit must be positive, not {seconds!r} s")
        self.seconds, self.why = float(seconds), why
        self._start = 0.0

    def start(self, execution: Any) -> None:
        self._start = time.perf_counter()

    def observe(self, execution: Any, n: int) -> None:
        elapsed = time.perf_counter() - self._start
        if elapsed > self.seconds:
            raise WallTimeExceeded(
                f"{elapsed:.3g} s of wall time, past the limit of {self.seconds:.3g} s"
                + (f" ({self.why})" if self.why else ""))

    def finish(self, execution: Any, status: str, error: BaseException | None) -> None:
        pass
