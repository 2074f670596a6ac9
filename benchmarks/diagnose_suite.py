"""The seeded hidden-effect suite of ``kneecosim diagnose`` (tests/hidden_effects.py), run
case by case with its rates, and the issue's speed figure: how long one diagnosis of the
laxity study (fit 0/30/60 deg, holdout 15/45 deg, six tests, every candidate) takes.

    .venv/bin/python benchmarks/diagnose_suite.py --seeds 0 1 --parallel 2 -o /tmp/suite
    .venv/bin/python benchmarks/diagnose_suite.py --speed --workers 2 -o /tmp/speed
    .venv/bin/python benchmarks/diagnose_suite.py --speed --scheduler tcp://HOST:8786 -o DIR

Suite: each case (synthesis by the explicit knee, then the diagnosis, in-process) runs in its
own process, ``--parallel`` at a time; a case's folder keeps its data, diagnosis and
evaluation log, so a rerun skips what is done. Writes ``suite.json`` and prints a table:
verdict, cause, whether it is right, the effect's signal (Δχ² of the quasi-static model),
the holdout gain interval, wall times.
Speed: one case (``SPEED_CASE``: a PCLal reference strain +0.03) diagnosed with
``--workers`` Dask workers from an empty log (its synthesis not counted). Timings are never
asserted anywhere.
"""
from __future__ import annotations

import argparse
import json
import shutil
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
import hidden_effects as H  # noqa: E402

#: the speed figure's hidden cause: fixed, and strong enough to be found and fitted (a seed's
#: draw may lie within noise, and a diagnosis that fits nothing is not the cost measured)
SPEED_CASE = "reference_strain:PCLal:shift=0.03"


def one(seed: int, family: str, root: str) -> dict:
    case = H.draw(seed, family)
    folder = Path(root) / f"{family}-{seed}"
    start = time.perf_counter()
    try:
        doc = H.run(case, folder, workers=0)
    except H.SynthesisFailed as exc:      # the explicit knee cannot make these data
        return {"case": f"{family}-{seed}", "hidden": case.hidden,
                "nuisance": dict(case.nuisance), "verdict": "no data",
                "causes": [], "ambiguous_with": [], "right": None, "signal": float("nan"),
                "gain_ci95": None, "informative": None, "error": str(exc),
                "wall_s": time.perf_counter() - start, "diagnosis_s": 0.0, "evaluations": 0}
    signal = H.signal(case, folder)
    return {"case": f"{family}-{seed}", "hidden": case.hidden,
            "nuisance": dict(case.nuisance), "verdict": doc["verdict"],
            "causes": [c["id"] for c in doc["causes"]], "ambiguous_with": doc["ambiguous_with"],
            "right": H.judge(case, doc, signal >= H.DETECTABLE), "signal": signal,
            "gain_ci95": doc["holdout"] and doc["holdout"]["gain_ci95"],
            "informative": doc["holdout"] and doc["holdout"]["informative"],
            "wall_s": time.perf_counter() - start, "diagnosis_s": doc["wall_time_s"],
            "evaluations": doc["evaluations"]}


def _right(right: bool | None) -> str:
    return "-" if right is None else "right" if right else "WRONG"


def suite(args: argparse.Namespace) -> None:
    extra = () if args.no_clean else ("clean",)
    jobs = [(s, f) for s in args.seeds for f in (*args.families, *extra)]
    rows = []
    with ProcessPoolExecutor(args.parallel) as pool:
        for row in pool.map(one, *zip(*jobs), [str(args.output)] * len(jobs)):
            rows.append(row)
            print(f"{row['case']:22s} {row['verdict']:18s} {','.join(row['causes']) or '-':32s}"
                  f" {_right(row['right']):5s} signal {row['signal']:10.1f}"
                  f" gain {row['gain_ci95']} {row['diagnosis_s']:6.0f} s", flush=True)
    judged = [r for r in rows if r["right"] is not None]
    hidden = [r for r in judged if not r["case"].startswith("clean")]
    clean = [r for r in judged if r["case"].startswith("clean")]
    summary = {"hidden_right": sum(r["right"] for r in hidden), "hidden": len(hidden),
               "clean_right": sum(r["right"] for r in clean), "clean": len(clean),
               "rows": rows}
    (args.output / "suite.json").write_text(json.dumps(summary, indent=2) + "\n")
    print(f"cause named {summary['hidden_right']}/{summary['hidden']}; explained by noise "
          f"{summary['clean_right']}/{summary['clean']}; no data (the explicit knee failed) "
          f"{len(rows) - len(judged)}")


def speed(args: argparse.Namespace) -> None:
    from orchestrator.diagnose import diagnose
    from orchestrator.study import load_study
    case = H.Case(0, "reference_strain", SPEED_CASE, SPEED_CASE.rsplit(":", 1)[0])
    folder = args.output / "speed"
    H.make_data(case, folder, H.ISSUE_TRIALS)
    shutil.rmtree(folder / "out", ignore_errors=True)
    start = time.perf_counter()
    result = diagnose(load_study(folder / "study.yaml"), folder / "out", workers=args.workers,
                      scheduler=args.scheduler)
    wall = time.perf_counter() - start
    where = f"the scheduler at {args.scheduler}" if args.scheduler else \
        f"{args.workers} local workers"
    print(f"{case.hidden}: {result.verdict}, {result.evaluations} evaluations, "
          f"{wall:.0f} s with {where}; projected to more workers: "
          f"benchmarks/diagnose_scaling.py {folder / 'out' / 'diagnosis.json'}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("-o", "--output", type=Path, required=True)
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    ap.add_argument("--families", nargs="+", default=list(H.FAMILIES))
    ap.add_argument("--parallel", type=int, default=2)
    ap.add_argument("--no-clean", action="store_true", help="no case without a cause")
    ap.add_argument("--speed", action="store_true")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--scheduler", help="a Dask scheduler's address (speed only)")
    args = ap.parse_args()
    args.output.mkdir(parents=True, exist_ok=True)
    speed(args) if args.speed else suite(args)


if __name__ == "__main__":
    main()
