"""A diagnosis's batches replayed on a real Dask LocalCluster of P worker processes, each
evaluation a sleep of its measured wall × ``--scale``: what ``diagnose_scaling.py`` assumes
(dispatch costs nothing; the pool keeps P workers busy through a batch), measured.

    .venv/bin/python benchmarks/diagnose_replay.py DIR/diagnosis.json --workers 1 2 4 8 16

The batches go through ``orchestrator.pool.DaskPool``, the pool a diagnosis runs on, in
their order, each waiting for its last result as a diagnosis does; the serial part between
them (the diagnosis's wall less its batches') is slept here, scaled alike. A sleep needs no
core, so P may exceed this machine's cores: what is measured is the scheduler's dispatch,
the workers' round trips and the batches' shape, not the knee's arithmetic (an evaluation is
single-threaded and independent of the others: on P real cores each takes what it took
where it was measured). Workers' start-up is timed apart. Printed, never asserted.
"""
from __future__ import annotations

import argparse
import json
import logging
import time
from pathlib import Path

from _common import machine, median, table
from diagnose_scaling import makespan

from orchestrator.pool import DaskPool


def _raise(exc: BaseException):
    raise exc


def replay(pool: DaskPool, batches: list[list[float]], serial: float, scale: float) -> float:
    start = time.perf_counter()
    time.sleep(serial * scale)
    for walls in batches:
        pool.run([(w * scale,) for w in walls], lambda i, r: None, _raise)
    return time.perf_counter() - start


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("diagnosis", type=Path)
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2, 4, 8, 16])
    ap.add_argument("--scale", type=float, default=0.01,
                    help="an evaluation sleeps its measured wall times this")
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    # a closing cluster's heartbeats log closed streams; a failed task raises in pool.run
    logging.getLogger("distributed").setLevel(logging.CRITICAL)
    doc = json.loads(args.diagnosis.read_text())
    batches = [[w or 0.0 for w in b["evaluation_walls_s"]] for b in doc["batches"]]
    batches = [b for b in batches if b]
    serial = max(0.0, doc["wall_time_s"] - sum(b["wall_s"] for b in doc["batches"]))
    n = sum(len(b) for b in batches)
    print(machine())
    print(f"{args.diagnosis}: {n} evaluations in {len(batches)} batches, evaluation walls "
          f"× {args.scale:g} (total {sum(map(sum, batches)) * args.scale:.1f} s), serial part "
          f"{serial * args.scale:.2f} s; median of {args.repeats} replays per pool\n")
    rows, one = [], None
    for p in args.workers:
        start = time.perf_counter()
        pool = DaskPool(time.sleep, None, p)
        started = time.perf_counter() - start
        try:
            replay(pool, batches[:1], 0.0, args.scale)        # warm: imports, connections
            walls = [replay(pool, batches, serial, args.scale) for _ in range(args.repeats)]
        finally:
            pool.close()
        wall = median(walls)
        model = serial * args.scale + sum(makespan([w * args.scale for w in b], p)
                                          for b in batches)
        one = one or (wall * p if p == 1 else None)
        rows.append([p, f"{started:.1f}", f"{model:.2f}", f"{wall:.2f}",
                     f"{min(walls):.2f}–{max(walls):.2f}",
                     f"{(wall - model) / n * 1e3:.1f}", f"{100 * model / wall:.0f}",
                     f"{100 * one / (wall * p):.0f}" if one else ""])
    print(table(["workers", "start-up s", "modelled s", "measured s", "range s",
                 "overhead ms/evaluation", "modelled/measured %",
                 "efficiency vs 1 worker %"], rows))


if __name__ == "__main__":
    main()
