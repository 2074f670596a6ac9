"""``kneecosim synthesize``: measured data with a known cause hidden in it. Every trial of a
study runs with one candidate of the catalog (``orchestrator.candidates``) switched on, its
recorded channels get seeded measurement noise, and each trial's measured file holds only
``/time`` and ``/<instance>/<variable>`` datasets with a ``unit`` attribute, nothing that
names the cause; ``truth.json`` beside them says what was hidden. The project's tests hide
effects this way; a user planning an experiment asks with it whether an effect would show.

Noise defaults, per channel by its unit (``--noise CHANNEL=SIGMA`` sets one, e.g.
``knee.tf.anterior=0.1mm`` or ``knee.quadriceps.force=2%``):
* angles and translations of a cadaver rig: 0.04 deg and 0.03 mm (optoelectronic tracking
  of bone-fixed markers, Optotrak class);
* of an in-vivo trial (a ``hip_ankle`` rig): 1 deg and 1 mm (stereo radiography);
* forces and moments: 1 % of the reading (load cell);
* anything else: none.
"""
from __future__ import annotations

import json
import math
import re
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Sequence

import h5py
import numpy as np

from units.errors import InputError
from units.quantities import conversion, lookup

from .candidates import Candidate, instance_todays, study_catalog, switch_on
from .run import build_execution
from .scenario import Scenario, load_scenario
from .study import Study

#: (sigma, unit) or (fraction, "%") by the channel's unit, for cadaver rigs and in vivo
OPTICAL = {"rad": (math.radians(0.04), "rad"), "m": (3e-5, "m")}
RADIOGRAPHY = {"rad": (math.radians(1.0), "rad"), "m": (1e-3, "m")}
LOAD_CELL = {"N": (1.0, "%"), "N.m": (1.0, "%")}
IN_VIVO_RIGS = ("hip_ankle",)


@dataclass(frozen=True)
class Noise:
    """Gaussian noise of one channel: ``sigma`` in the channel's unit, or ``relative`` (a
    fraction of each reading)."""
    sigma: float = 0.0
    relative: float = 0.0

    def sample(self, values: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        scale = self.sigma + self.relative * np.abs(values)
        return values + rng.normal(0.0, 1.0, values.shape) * scale

    def describe(self, unit: str) -> dict[str, Any]:
        if self.relative:
            return {"relative": self.relative}
        return {"sigma": self.sigma, "unit": unit}


def parse_hidden(text: str, candidates: Sequence[Candidate]) -> tuple[Candidate, dict]:
    """``ID[:name=value,...]`` -> (candidate, {strength: value}); the id is the longest
    prefix that names a candidate (ids hold a colon themselves)."""
    ids = {c.id: c for c in candidates}
    parts = text.split(":")
    for k in range(len(parts), 0, -1):
        ident = ":".join(parts[:k])
        if ident in ids:
            rest = ":".join(parts[k:])
            break
    else:
        families = sorted({c.family for c in candidates})
        raise InputError(f"--hidden {text}: no such candidate (families: "
                         f"{', '.join(families)}; kneecosim mechanisms lists the ids)")
    candidate = ids[ident]
    values: dict[str, float] = {}
    for item in filter(None, (s.strip() for s in rest.split(","))):
        name, _, value = item.partition("=")
        try:
            values[name.strip()] = float(value)
        except ValueError:
            raise InputError(f"--hidden {text}: '{item}' is not NAME=NUMBER") from None
    if not values:
        names = ", ".join(f"{s.name}=... [{s.unit}] in [{s.range[0]:g}, {s.range[1]:g}]"
                          for s in candidate.strengths)
        raise InputError(f"--hidden {text}: give the strength of what is hidden: {ident}:"
                         f"{names}")
    return candidate, values


_SIGMA = re.compile(r"^\s*([-+0-9.eE]+)\s*(%|[A-Za-z.]+)?\s*$")


def parse_noise(items: Sequence[str]) -> dict[str, tuple[float, str | None]]:
    """``CHANNEL=SIGMA[UNIT|%]`` items -> {channel: (value, unit or '%' or None)}."""
    out = {}
    for item in items:
        channel, _, sigma = item.partition("=")
        m = _SIGMA.match(sigma)
        if not channel.strip() or m is None or float(m.group(1)) < 0:
            raise InputError(f"--noise {item}: expected CHANNEL=SIGMA with an optional unit "
                             "or %, e.g. knee.tf.anterior=0.1mm")
        out[channel.strip()] = (float(m.group(1)), m.group(2))
    return out


def _noise(channel: str, unit: str, given: Mapping[str, tuple[float, str | None]],
           in_vivo: bool) -> Noise:
    if channel in given:
        value, text = given[channel]
        if text == "%":
            return Noise(relative=value / 100.0)
        if text is None or text == unit:
            return Noise(sigma=value)
        factor = conversion(lookup(text), lookup(unit))
        if factor is None:
            raise InputError(f"--noise {channel}: '{text}' is not convertible to the "
                             f"channel's unit '{unit}'")
        return Noise(sigma=value * factor[0])     # a spread: the scale, not the offset
    table = {**(RADIOGRAPHY if in_vivo else OPTICAL), **LOAD_CELL}
    if unit in table:
        value, kind = table[unit]
        return Noise(relative=value / 100.0) if kind == "%" else Noise(sigma=value)
    return Noise()


def _switched_on(scenario: Scenario, candidate: Candidate, values: Mapping[str, float]
                 ) -> list[str]:
    """--set overrides that switch ``candidate`` on in every instance of its unit."""
    out = switch_on(instance_todays(scenario, candidate.unit), candidate, values)
    if not out:
        raise InputError(f"{scenario.path}: no instance of unit '{candidate.unit}' for "
                         f"candidate {candidate.id}")
    return out


def study_candidates(study: Study) -> list[Candidate]:
    """The catalog of the first trial's knee (its model and ligament set)."""
    return study_catalog(study)[1]


def synthesize(study: Study, hidden: str, noise: Sequence[str], seed: int, out: Path
               ) -> dict[str, Any]:
    """Run every trial with ``hidden`` switched on, write the measured files and
    ``truth.json`` into ``out``; return the truth."""
    candidate, values = parse_hidden(hidden, study_candidates(study))
    given = parse_noise(noise)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    truth: dict[str, Any] = {
        "hidden": {"id": candidate.id, "family": candidate.family, "target": candidate.target,
                   "strengths": {s.name: {"value": values.get(s.name, 0.0), "unit": s.unit}
                                 for s in candidate.strengths}},
        "seed": seed, "trials": []}
    for k, trial in enumerate(study.trials):
        base = load_scenario(trial.scenario, trial.overrides)
        sets = [*trial.overrides, *_switched_on(base, candidate, values)]
        scenario = load_scenario(trial.scenario, sets)
        if trial.stop_time is not None:
            scenario.stop_time = float(trial.stop_time)
        in_vivo = any(s.unit in IN_VIVO_RIGS for s in scenario.instances.values())
        with tempfile.TemporaryDirectory(prefix="kneecosim-synthesize-") as tmp:
            raw = Path(tmp) / "run.h5"
            execution, _ = build_execution(scenario, raw)
            execution.run()
            rng = np.random.default_rng([seed, k])
            target = out / (trial.measured.relative_to(study.path.parent)
                            if trial.measured.is_relative_to(study.path.parent)
                            else trial.measured.name)
            target.parent.mkdir(parents=True, exist_ok=True)
            channels = _write_measured(raw, target, trial.channels, given, in_vivo, rng)
        truth["trials"].append({
            "name": trial.name, "measured": str(target.relative_to(out)),
            "overrides": sets, "noise": channels})
    (out / "truth.json").write_text(json.dumps(truth, indent=2) + "\n")
    return truth


def _write_measured(raw: Path, target: Path, channels: Sequence[str] | None,
                    given: Mapping[str, tuple[float, str | None]], in_vivo: bool,
                    rng: np.random.Generator) -> dict[str, Any]:
    """The measured file: /time and each channel with its unit and noise, nothing else."""
    noise_used = {}
    with h5py.File(raw, "r") as f, h5py.File(target, "w") as g:
        recorded = []
        f.visititems(lambda name, obj: recorded.append(name)
                     if isinstance(obj, h5py.Dataset) and "/" in name
                     and obj.ndim == 1 and not name.endswith(".centroids") else None)
        wanted = ([c.replace(".", "/", 1) for c in channels] if channels is not None
                  else recorded)
        missing = [w for w in wanted if w not in f]
        if missing:
            raise InputError(f"channels {', '.join(m.replace('/', '.', 1) for m in missing)} "
                             "are not recorded by the trial's scenario")
        g.create_dataset("time", data=f["time"][()]).attrs["unit"] = "s"
        for name in wanted:
            unit = str(f[name].attrs.get("unit", "1"))
            channel = name.replace("/", ".", 1)
            model = _noise(channel, unit, given, in_vivo)
            g.create_dataset(name, data=model.sample(f[name][()].astype(float), rng)
                             ).attrs["unit"] = unit
            noise_used[channel] = model.describe(unit)
    return noise_used
