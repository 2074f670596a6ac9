"""How a diagnosis would scale with more Dask workers, projected from the one it ran.

    .venv/bin/python benchmarks/diagnose_scaling.py DIR/diagnosis.json --workers 2

A diagnosis runs its evaluations in batches (the baselines, the signatures, each
Gauss-Newton iteration's finite-difference columns, the final runs); a batch waits for its
slowest worker before the next starts, and the work between batches (the fits' algebra,
the report) is serial. ``diagnosis.json`` keeps each batch's wall time and the wall time of
every evaluation in it (``batches``). With P workers, a batch takes the makespan of its
evaluations handed in submission order to whichever worker is free first (the way the
scheduler's queue hands them out), and the diagnosis the serial part plus those:

    T(P) = (wall − Σ batch walls) + Σ_batches makespan_P(evaluation walls)

The projection assumes an evaluation takes as long on a larger machine as it did here
(with ``--workers`` of them sharing this one) and that dispatch costs nothing; the row for
the workers the diagnosis ran with checks both against the batches' measured walls.
Printed, never asserted.
"""
from __future__ import annotations

import argparse
import heapq
import json
from pathlib import Path


def makespan(walls: list[float], workers: int) -> float:
    """Wall time of ``walls`` handed in order to the first free of ``workers``."""
    free = [0.0] * workers
    for w in walls:
        heapq.heappush(free, heapq.heappop(free) + w)
    return max(free)


def project(doc: dict, workers: int) -> float:
    batches = doc["batches"]
    serial = doc["wall_time_s"] - sum(b["wall_s"] for b in batches)
    return serial + sum(makespan([w or 0.0 for w in b["evaluation_walls_s"]], workers)
                        for b in batches)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("diagnosis", type=Path)
    ap.add_argument("--workers", type=int, required=True,
                    help="the workers the diagnosis ran with")
    ap.add_argument("--upto", type=int, default=64)
    args = ap.parse_args()
    doc = json.loads(args.diagnosis.read_text())
    batches = doc["batches"]
    walls = [w or 0.0 for b in batches for w in b["evaluation_walls_s"]]
    measured = sum(b["wall_s"] for b in batches)
    modelled = sum(makespan([w or 0.0 for w in b["evaluation_walls_s"]], args.workers)
                   for b in batches)
    serial = doc["wall_time_s"] - measured
    print(f"{len(walls)} evaluations in {len(batches)} batches (largest "
          f"{max(len(b['evaluation_walls_s']) for b in batches)}); evaluation walls: "
          f"median {sorted(walls)[len(walls) // 2]:.1f} s, total {sum(walls):.0f} s; "
          f"diagnosis {doc['wall_time_s']:.0f} s, of it serial {serial:.0f} s")
    print(f"check at {args.workers} workers: batches measured {measured:.0f} s, modelled "
          f"{modelled:.0f} s ({modelled / measured - 1:+.1%})")
    base = project(doc, args.workers)
    print(f"{'workers':>8} {'projected s':>12} {'speed-up':>9} {'efficiency':>10}")
    p = 1
    while p <= args.upto:
        t = project(doc, p)
        print(f"{p:8d} {t:12.0f} {base / t:8.2f}x {base / t * args.workers / p:9.0%}")
        p *= 2


if __name__ == "__main__":
    main()
