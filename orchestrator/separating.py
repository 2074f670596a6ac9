"""Which extra trial would tell apart causes that a study's data cannot: a menu of trials a
lab could add, each predicted under every rival fit, ranked by how far the predictions part.

A diagnosis that ends ``ambiguous`` has two (or more) fitted causes that explain the data
equally well. The question a person then asks is what to measure next. The menu holds the
trials that the study's own rigs can run and the study has not: for a laxity rig, its six
tests at each flexion angle of ``MENU_ANGLES`` that no trial of the study holds, and at the
first fit trial's own angles under ``LOAD_FACTOR`` of its loads (a ligament's stiffness and
its slack length part with the load, and a cause that acts only at the angles fitted shows
there again), under the trial's other settings (the quadriceps load, the condition). The
same menu names the holdout a diagnosis lacks (``gain_trial``): where the extended model's
prediction moves most from the baseline's. Each proposal is a trial
model without data: its "measured" grid is the fit trial's sampling interval over the
proposal's schedule, its compared values are the rest segments of the schedule (the end of
each settle and hold, as the data's rest segments are), and their noise the fit trial's per
channel (σ/√n with the model's resolution in quadrature), so a difference between two fits'
predictions reads in the same units as the residuals of the study.

The cheapest addition is often no new trial at all but a channel: the knee's pose
coordinates that a trial of the study does not compare (the patella's, where a laxity study
measured the tibia's), read from the same runs (``channel_proposals``). A patellofemoral
cause (the MPFL's reference strain, measured: seed 3, 0.04 of strain) moves the
patella's tilt by up to 3.4 deg and its lateral shift by up to 1.9 mm in the trial whose TF
channels it moves by at most 0.09 mm and 0.25 deg. The added channels' noise is the trial's
own for a channel of the same unit: the instrument that measured the tibia measures the
patella.

A proposal separates two fits when, on one of its channels, their predictions differ by
``SEPARATES`` × noise RMS over its compared values — the criterion the holdout trials are
judged by. Rigs without a menu of trials (the muscle loading rig, gait) propose channels
only.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from units import registry
from units.knee.dynamics import COORDINATES
from units.knee.mechanisms.coordinates import coordinate_mask
from units.rig.laxity import TESTS, LaxityRig, schedule

from .diagnosis_statistics import beyond_noise
from .measured import Measured
from .scenario import load_scenario
from .trial_model import Comparison, TrialModel, compared_noise

#: two fitted causes whose predictions on a trial differ by this RMS (× noise) are told apart
SEPARATES = 2.0
#: the flexion angles a laxity rig can hold, deg: the dissertation's 0-60 and Harris2016's
#: range, extended to the deep flexion the knee reaches (the quasi-static knee holds 140)
MENU_ANGLES = (0.0, 15.0, 30.0, 45.0, 60.0, 75.0, 90.0, 105.0, 120.0, 135.0)
#: of each settle and hold phase, the trailing part compared (s): at rest in the data
REST_PART = 0.5
#: the loads of the menu's trial at the fit trial's own angles, a fraction of the trial's:
#: half, the middle of the load-displacement curve whose end the fit trial holds
LOAD_FACTOR = 0.5
LOADS = ("ap_force", "ie_torque", "vv_torque")


@dataclass
class Proposal(TrialModel):
    #: what a study adds to the trial it comes from to run it, as --set items
    adds: list[str] = field(default_factory=list)
    #: the channels it would measure that the trial it comes from does not compare
    measure: list[str] = field(default_factory=list)
    #: the study's trial it comes from
    source: str = ""


def _rig(model: TrialModel) -> tuple[str, dict[str, Any]] | None:
    scenario = load_scenario(model.trial.scenario, model.trial.overrides)
    rigs = [n for n, s in scenario.instances.items() if s.unit == LaxityRig.name]
    if len(rigs) != 1:
        return None
    return rigs[0], LaxityRig.declare().resolve(scenario.instances[rigs[0]].parameters)


def _angles(p: dict[str, Any]) -> set[float]:
    return {round(math.degrees(ph.angle), 6) for ph in schedule(p)}


def proposals(models: Sequence[TrialModel]) -> list[TrialModel]:
    """The menu: the six tests of the first fit trial with a laxity rig (under its other
    settings) at each angle of ``MENU_ANGLES`` that no trial of ``models`` holds, and at
    its own angles under ``LOAD_FACTOR`` of its loads unless a trial holds those."""
    rigs = {m.name: _rig(m) for m in models}
    held = set().union(*(_angles(r[1]) for r in rigs.values() if r is not None))
    first = next((m for m in models if m.trial.role == "fit" and rigs[m.name] is not None),
                 None)
    if first is None:
        return []
    rig, p = rigs[first.name]
    tests = ",".join(TESTS)
    menu = [_proposal(first, rig, p, f"{angle:g}deg", {"angles": f"{angle:g}", "tests": tests})
            for angle in MENU_ANGLES if angle not in held]
    loads = {k: f"{LOAD_FACTOR * float(p[k]):g}" for k in LOADS}
    lighter = {**p, **loads}
    if not any(_holds(r[1], lighter) for r in rigs.values() if r is not None):
        menu.append(_proposal(first, rig, p, f"{LOAD_FACTOR:g}load",
                              {"angles": p["angles"], "tests": tests, **loads}))
    return menu


def menu(models: Sequence[TrialModel]) -> list[TrialModel]:
    """Everything a study could add: the rig's trials (``proposals``) and the channels its
    trials could measure (``channel_proposals``)."""
    return [*proposals(models), *channel_proposals(models)]


def channel_proposals(models: Sequence[TrialModel]) -> list[TrialModel]:
    """Per trial of ``models``: the same run comparing the pose coordinates (``COORDINATES``)
    its compared channels' instance puts out and it does not compare, in a unit it measures
    (their noise that of its channels in the unit), less the coordinates the instance
    prescribes; none where there are none."""
    out: list[TrialModel] = []
    for m in models:
        scenario = load_scenario(m.trial.scenario, m.trial.overrides)
        compared = {c.name for c in m.channels}
        added: list[tuple[str, str]] = []
        for instance in dict.fromkeys(c.name.partition(".")[0] for c in m.channels):
            variables = scenario.variables.get(instance, {})
            spec = scenario.instances.get(instance)
            free = np.ones(len(COORDINATES), bool)
            if spec is not None and spec.unit == "knee":
                prescribe = registry.get("knee").declare().parameter("prescribe").default
                free = coordinate_mask(str(spec.parameters.get("prescribe", prescribe)))
            for k, name in enumerate(COORDINATES):
                info = variables.get(name)
                full = f"{instance}.{name}"
                if (info is not None and info.causality == "output" and free[k]
                        and full not in compared):
                    added.append((full, info.unit or "1"))
        kept = [(n, u) for n, u in added if any(c.unit == u for c in m.channels)]
        if kept:
            out.append(_measuring(m, kept))
    return out


def _measuring(m: TrialModel, added: Sequence[tuple[str, str]]) -> Proposal:
    channels = []
    for name, unit in added:
        same = [c for c in m.channels if c.unit == unit]
        channels.append(replace(same[0], name=name,
                                sigma=float(np.median([c.sigma for c in same])),
                                noise_source=f"as {', '.join(c.name for c in same)}",
                                resolution=float(np.median([c.resolution for c in same]))))
    names = [c.name for c in channels]
    # a trial that compares changes (its frames differ from the model's) would those too
    trial = replace(m.trial, name=f"{m.name}+{'+'.join(_groups(names))}",
                    measured=Path("(proposed)"), role="proposed", channels=names,
                    relative=names if m.trial.relative else [])
    t = m.measured.time
    values = {n: np.zeros(t.size) for n in names}
    if m.align != "time":
        values[m.align] = m.measured.values[m.align]
    measured = Measured(trial.measured, t, values,
                        {c.name: c.unit for c in channels})
    seg, size = m.compare.segments, m.compare.x.size
    compare = Comparison({c.name: np.zeros(size) for c in channels},
                         compared_noise(channels, seg, size), m.compare.x, seg)
    record = sorted({tuple(n.split(".", 1)) for n in names}
                    | ({tuple(m.align.split(".", 1))} if m.align != "time" else set()))
    return Proposal(trial, measured, [replace(c, trial=trial.name) for c in channels],
                    m.align, compare, list(m.overrides),
                    m.stop_time, record, m.time_limit, m.time_limit_why,
                    measure=names, source=m.name)


def _groups(names: Sequence[str]) -> list[str]:
    """'knee.pf.tilt', 'knee.pf.lateral', 'knee.tf.lateral' -> 'knee.pf', 'knee.tf'."""
    return list(dict.fromkeys(n.rsplit(".", 1)[0] for n in names))


def _holds(p: dict[str, Any], wanted: dict[str, Any]) -> bool:
    """A trial's rig settings ``p`` hold every angle of ``wanted`` under its loads."""
    return _angles(p) >= _angles(wanted) and all(
        math.isclose(float(p[k]), float(wanted[k]), rel_tol=1e-9) for k in LOADS)


def _proposal(m: TrialModel, rig: str, p: dict[str, Any], label: str, changes: dict[str, str]
              ) -> Proposal:
    p = {**p, **changes}
    adds = [f"{rig}.{k}={v}" for k, v in changes.items()]
    phases = schedule(p)
    stop = phases[-1].end
    dt = float(np.median(np.diff(m.measured.time)))
    t = np.arange(0.0, stop + 0.5 * dt, dt)
    segments = []
    for ph in phases:
        if ph.kind in ("settle", "hold"):
            a = int(np.searchsorted(t, ph.end - min(REST_PART, 0.5 * (ph.end - ph.start))))
            b = int(np.searchsorted(t, ph.end - 1e-9))
            if b > a:
                segments.append((a, b))
    trial = replace(m.trial, name=f"{m.name}@{label}", measured=Path("(proposed)"),
                    overrides=[*m.trial.overrides, *adds], stop_time=stop, role="proposed",
                    compare="rest")
    measured = Measured(trial.measured, t, {c.name: np.zeros(t.size) for c in m.channels},
                        {c.name: c.unit for c in m.channels})
    compare = Comparison({c.name: np.zeros(len(segments)) for c in m.channels},
                         compared_noise(m.channels, segments, len(segments)),
                         np.array([t[b - 1] for _, b in segments]), segments)
    return Proposal(trial, measured, [replace(c, trial=trial.name) for c in m.channels],
                    "time", compare, list(m.overrides), stop, list(m.record),
                    m.time_limit, m.time_limit_why, adds=adds, source=m.name)


def difference(models: Sequence[TrialModel], a: Sequence[dict[str, np.ndarray]],
               b: Sequence[dict[str, np.ndarray]]) -> dict[str, Any]:
    """Where the predictions ``a`` and ``b`` (one run per model) differ most: the trial and
    channel of the largest RMS difference over its compared values, in noise units, whether
    that separates them, and the Δχ² that trial would put between them."""
    where, most, chi2, rms = None, 0.0, {}, {}
    for m, ra, rb in zip(models, a, b):
        total, rms[m.name] = 0.0, {}
        for c, z in m.in_noise(ra, rb).items():
            total += float(z @ z)
            d = rms[m.name][c] = float(np.sqrt(np.mean(z ** 2)))
            if d > most:
                where, most = (m.name, c), d
        chi2[m.name] = total
    return {"trial": where and where[0], "channel": where and where[1],
            "rms_difference_in_noise": most, "separates": most >= SEPARATES,
            "delta_chi2": chi2[where[0]] if where is not None else 0.0,
            "by_channel": rms[where[0]] if where is not None else {}}


def telling(d: dict[str, Any], most: int = 3) -> list[str]:
    """Of ``difference``'s trial, the channels (at most ``most``, largest first) where the
    predictions part by ``SEPARATES`` × noise, else the one where they part most."""
    ranked = sorted(d["by_channel"], key=d["by_channel"].get, reverse=True)
    return [c for c in ranked if d["by_channel"][c] >= SEPARATES][:most] or ranked[:1]


def gain_trial(models: Sequence[Proposal], before: Sequence[dict[str, np.ndarray]],
               after: Sequence[dict[str, np.ndarray]]) -> dict[str, Any] | None:
    """Of the menu, the trial whose prediction the extended model (``after``) moves most
    from the baseline's (``before``), by Δχ² over its compared values: the holdout that
    would show the gain. ``shows``: the baseline's expected χ² there (compared values +
    Δχ², were the extended model right) is beyond the χ² upper ``ALPHA`` quantile, the
    test a holdout's gain is called informative by."""
    if not models:
        return None
    found = [(difference([m], [b], [a]), m) for m, b, a in zip(models, before, after)]
    (d, m) = max(found, key=lambda dm: dm[0]["delta_chi2"])
    n = sum(len(m.compare.s[c.name]) for c in m.channels)
    return {"trial": m.name, "set": m.adds, "measure": telling(d) if m.measure else [],
            "source": m.source,
            "delta_chi2": d["delta_chi2"],
            "compared_values": n, "channel": d["channel"],
            "rms_difference_in_noise": d["rms_difference_in_noise"],
            "shows": beyond_noise(n + d["delta_chi2"], n),
            "menu": {mm.name: dd["delta_chi2"] for dd, mm in found}}
