"""Model evaluations of a diagnosis: each (trial, overrides) read from the evaluation log
or run on the pool, in batches, with the counts, wall times and progress a report needs."""
from __future__ import annotations

import math
import time
from typing import Any, Callable, Sequence

import numpy as np

from .trial_model import EvaluationCache, TrialModel
from .wall_limit import WallTimeExceeded


class Evaluator:
    """Model evaluations of a study's trials through the log and the pool, in batches."""

    def __init__(self, log: EvaluationCache, pool: Any,
                 progress: Callable[[int, int], None] | None) -> None:
        self.log, self.pool, self.progress = log, pool, progress
        self.done = self.computed = 0
        self.total = 0
        self.walls: dict[str, float] = {}       # per log key, the evaluation's wall s
        self.failed = self.timed_out = 0
        #: per batch that ran anything: its wall s and the wall s of each evaluation run
        #: (what a larger pool would shorten: ``benchmarks/diagnose_scaling.py``)
        self.batches: list[tuple[float, list[float]]] = []

    def expect(self, n: int) -> None:
        self.total += n

    def batch(self, jobs: Sequence[tuple[TrialModel, Sequence[str]]]
              ) -> list[dict[str, np.ndarray] | str]:
        """Each (trial, overrides) evaluated: the trial's channels, or the error text."""
        out: list[Any] = [None] * len(jobs)
        todo, keys = [], []
        for i, (model, sets) in enumerate(jobs):
            key = model.key(sets)
            hit = self.log.get(key)
            if hit is not None:
                out[i] = hit[0] if hit[0] is not None else hit[1]
                self.walls[key] = hit[2]
                self._count(hit[1])
                self._tick()
            else:
                todo.append(i)
                keys.append(key)

        def done(j: int, outcome: tuple) -> None:
            i = todo[j]
            values, error, wall = outcome
            model, sets = jobs[i]
            self.log.put(keys[j], model.name, sets, values, error, wall)
            self.walls[keys[j]] = wall
            out[i] = values if values is not None else error
            self.computed += 1
            self._count(error)
            self._tick()

        def lost(exc: BaseException) -> tuple:
            return None, f"{type(exc).__name__}: {exc}", math.nan

        start = time.perf_counter()
        self.pool.run([(jobs[i][0], list(jobs[i][1])) for i in todo], done, lost)
        if todo:
            self.batches.append((time.perf_counter() - start,
                                 [self.walls[k] for k in keys]))
        return out

    def _count(self, error: str) -> None:
        if error:
            self.failed += 1
            self.timed_out += WallTimeExceeded.__name__ in error

    def _tick(self) -> None:
        self.done += 1
        if self.progress is not None:
            self.progress(self.done, max(self.total, self.done))
