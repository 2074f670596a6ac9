"""How finely the quasi-static knee resolves a trial, against the data's noise.

The quasi-static knee stops its Newton iterations when every residual force is below its
equilibrium tolerance, so a result is the equilibrium only to within that tolerance: where
the knee is stiff, micrometres; where a coordinate is soft (internal rotation in deep
flexion) and the tolerance is loose (0.3 N, which the suite's deep-flexion study carried
from before the contact's force was smoothed at the cartilage's rim), a fraction of a
degree. Then a change of a strength by 10⁻⁶ of its range can move a compared value by
several noise σ (measured, seed 3's thigh-calf case: χ² 404, 510 or 562 on 63 values for
changes of the scale below 2·10⁻⁶ of its range, 678 within 10⁻⁴), a fit stops where such a
jump looks like a minimum (there: at χ² 890, where the true strengths give 254 and a point
between the two 48), and the finite-difference Jacobian, taken across jumps, makes its
intervals far too narrow. At the default 0.01 N the same study resolves every channel to
0.002 × noise and the same fit holds the truth in its intervals (seed 4).

The check: each fit trial's baseline again at ``FACTOR`` × its knee's tolerance. Both runs
are equilibria within tolerance, so what parts them is the solver's resolution, not
mechanics; per channel, their RMS difference over the compared values in noise units. Past
``LIMITING`` the report says so.
"""
from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from units import registry

from .scenario import load_scenario
from .trial_model import TrialModel

#: the check's tolerance, × the trial's: tighter, so it tests the trial's own setting
FACTOR = 0.9
#: a resolution this large (RMS, × noise) limits the fit and its intervals
LIMITING = 0.25


def tighter(model: TrialModel) -> list[str] | None:
    """The overrides that rerun ``model`` at ``FACTOR`` × the equilibrium tolerance of every
    knee the diagnosis solves quasi-statically; None where it solves none so."""
    knees = [o.split(".", 1)[0] for o in model.overrides
             if o.endswith(".solver=quasi_static")]
    if not knees:
        return None
    scenario = load_scenario(model.trial.scenario, [*model.trial.overrides, *model.overrides])
    default = registry.get("knee").declare().parameter("equilibrium_tolerance").default
    out = []
    for k in knees:
        spec = scenario.instances.get(k)
        if spec is None or spec.unit != "knee":
            continue
        tolerance = float(spec.parameters.get("equilibrium_tolerance", default))
        out.append(f"{k}.equilibrium_tolerance={FACTOR * tolerance:.6g}")
    return out or None


def resolution(models: Sequence[TrialModel], base: Sequence[dict[str, np.ndarray]],
               checks: Sequence[dict[str, np.ndarray] | str | None]) -> dict[str, Any]:
    """Per trial, per channel, the RMS and largest difference (× noise) between its baseline
    and its check run; the error text where the check failed; trials without one left
    out."""
    out: dict[str, Any] = {}
    for m, b, c in zip(models, base, checks):
        if c is None:
            continue
        if isinstance(c, str):
            out[m.name] = {"error": c}
            continue
        out[m.name] = {"channels": {
            ch: {"rms_in_noise": float(np.sqrt(np.mean(z ** 2))),
                 "max_in_noise": float(np.max(np.abs(z))) if z.size else 0.0}
            for ch, z in m.in_noise(c, b).items()}}
    return out


def limiting(report: dict[str, Any]) -> list[tuple[str, str, float, float]]:
    """(trial, channel, RMS, max) of every channel whose resolution is ``LIMITING`` or
    coarser, coarsest first."""
    rows = [(t, c, v["rms_in_noise"], v["max_in_noise"]) for t, r in report.items()
            for c, v in r.get("channels", {}).items() if v["rms_in_noise"] >= LIMITING]
    return sorted(rows, key=lambda r: -r[2])
