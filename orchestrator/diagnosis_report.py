"""What ``kneecosim diagnose`` writes: ``diagnosis.json`` (for programs), ``diagnosis.md`` and
its figures (for a person), and ``extended/`` (the model with the cause switched on: a
parameter file and, per trial, a scenario that ``kneecosim run`` reproduces the "after"
numbers with)."""
from __future__ import annotations

import json
import math
from pathlib import Path
from typing import TYPE_CHECKING, Any, Sequence

import numpy as np
import yaml

from . import solver_gap
from .diagnosis_statistics import beyond_noise
from .interval_check import FACTOR as FACTOR_CHECK
from .labels import display_unit
from .solver_resolution import FACTOR, limiting
from .switched import candidate_sets
from .trial_model import TrialModel

if TYPE_CHECKING:
    from .diagnose import Diagnosis
    from .fitting import Fit
    from .profile_likelihood import Profile
    from .study import Study


#: a fitted strength this close to its range's end (a fraction of the range) is at its bound
AT_BOUND = 1e-3


def _separation(entry: dict[str, Any]) -> str:
    """What would tell one ambiguous candidate from the cause, in a sentence."""
    held, menu = entry.get("holdout"), entry.get("proposed")
    parts = []
    if held is not None:
        verb = "separates it" if held["separates"] else "does not separate it"
        parts.append(f"the held-out trial {held['trial']} {verb} (their predictions of "
                     f"{held['channel']} differ by {held['rms_difference_in_noise']:.1f} × "
                     "noise RMS)")
    if menu is not None and menu["separates"]:
        parts.append(f"{_addition(menu)} would: there {menu['channel']} differs by "
                     f"{menu['rms_difference_in_noise']:.1f} × noise (Δχ² "
                     f"{menu['delta_chi2']:.0f})")
    elif menu is not None:
        parts.append(f"{'nor does any' if parts else 'no'} trial or channel the study could "
                     f"add{'' if parts else ' separates it'} (best: {menu['trial']}, "
                     f"{menu['rms_difference_in_noise']:.2f} × noise RMS): on every trial of "
                     "the menu the two fitted causes make the same knee")
    else:
        parts.append("the study's rigs offer no menu of extra trials; add one that loads "
                     "the structures the two differ in")
    return "; ".join(parts) + "."


def _parameters(fit: "Fit", phi: float, checked: dict[str, Any] | None = None,
                profiled: dict[str, "Profile"] | None = None,
                scanned: dict[str, Any] | None = None) -> dict[str, Any]:
    """Each strength's value and 95 % interval: its profile's where the check did not bear
    the Jacobian's out and the profile closed it (``ci95_method``), the Jacobian's else."""
    out = {}
    cov = fit.covariance(phi)
    for j, s in enumerate(fit.candidate.strengths):
        value = fit.values.get(s.name, 0.0)
        half = 1.96 * float(np.sqrt(max(cov[j, j], 0.0))) if cov is not None else float("nan")
        lo, hi = s.range
        jacobian = [max(lo, value - half), min(hi, value + half)]
        prof = (profiled or {}).get(s.name)
        out[s.name] = {"value": value, "unit": s.unit,
                       "ci95": jacobian, "ci95_method": "jacobian",
                       "range": [lo, hi],
                       "at_bound": bool(min(value - lo, hi - value) <= AT_BOUND * (hi - lo)),
                       "ci95_check": (checked or {}).get(s.name),
                       "range_scan": (scanned or {}).get(s.name)}
        if prof is not None:
            out[s.name]["profile"] = {"ci95": None if prof.ci95 is None else list(prof.ci95),
                                      "open": list(prof.open), "level": prof.level,
                                      "least": prof.least,
                                      "points": [list(p) for p in prof.points]}
            if prof.ci95 is not None:
                out[s.name].update(ci95=[max(lo, prof.ci95[0]), min(hi, prof.ci95[1])],
                                   ci95_method="profile", ci95_jacobian=jacobian)
    return out


def _interval_lines(causes: Sequence[dict[str, Any]],
                    moved: tuple[float, float] | None = None) -> list[str]:
    """What the check of the intervals on the misfit (``interval_check``) found, and the
    profiles taken where it did not bear them out (``profile_likelihood``)."""
    rows = [(c["id"], k, v["ci95_check"]) for c in causes
            for k, v in c["parameters"].items() if v.get("ci95_check")]
    if not rows:
        return []

    def ends(chk: dict[str, Any]) -> str:
        return " and ".join("failed" if d is None else f"{d:.1f}" for d in chk["delta_chi2"])
    off = [r for r in rows if not r[2]["holds"]]
    if not off:
        return [f"\nChecked on the misfit: at every interval's ends χ² rises by about the "
                f"{rows[0][2]['expected']:.2f} expected (within × {FACTOR_CHECK:g}), so the "
                "misfit is quadratic there and the intervals stand."]
    text = "; ".join(f"{cid} {k}: Δχ² {ends(chk)}" for cid, k, chk in off)
    lines = [f"\n**Intervals the misfit does not bear out**: {text} at the two ends, where "
             f"{off[0][2]['expected']:.2f} is expected. The response is not smooth there "
             "(the knee jumping between two equilibria of a hold, or a run that failed), "
             "so the Jacobian's slopes are not the misfit's."]
    better = [f"{cid} {k}" for cid, k, chk in off if chk["better"]]
    if better:
        lines.append(f"An end of {', '.join(better)} fits better than the fit itself: the "
                     "fit stopped short of the misfit's least.")
    if moved is not None:
        lines.append(f"Profiling them found a better point than the fit (χ² {moved[0]:.1f} → "
                     f"{moved[1]:.1f}); the values above are that point's.")
    profiled = [(c["id"], k, v) for c in causes for k, v in c["parameters"].items()
                if v.get("profile")]
    if profiled:
        lines.append("Their intervals are the profile's (each strength stepped away from the "
                     "fit, the others fitted again at every step; Raue et al. 2009): "
                     + "; ".join(_profiled(cid, k, v) for cid, k, v in profiled) + ".")
    return lines


def _scan_lines(causes: Sequence[dict[str, Any]],
                moved: tuple[float, float] | None = None) -> list[str]:
    """What scanning each strength's range (``range_scan``) found."""
    rows = [(c["id"], k, v["range_scan"]) for c in causes
            for k, v in c["parameters"].items() if v.get("range_scan")]
    if not rows:
        return []
    lines = []
    if moved is not None:
        lines.append(f"\nScanning the strengths' ranges found a point better than the fit "
                     f"by more than the level; fitted again from it (χ² {moved[0]:.1f} → "
                     f"{moved[1]:.1f}), the values above are that fit's.")
    second = [(cid, k, scan) for cid, k, scan in rows if scan["second_valley"] is not None]
    if second:
        text = "; ".join(f"{cid} {k} near {scan['second_valley']['value']:.3g} (Δχ² "
                         f"{scan['second_valley']['delta_chi2']:.2f})"
                         for cid, k, scan in second)
        lines.append(f"\n**A second valley**: across the range (the other strengths at the "
                     f"fit) the misfit comes within the level ({second[0][2]['level']:.2f}) "
                     f"of the fit again at {text}, beyond a rise past it: the 95 % set is not "
                     "the one interval given, and these data do not tell the two apart.")
    else:
        lines.append(f"\nScanned over each strength's range ({len(rows[0][2]['values'])} "
                     "values, the other strengths at the fit): no second region fits within "
                     "the level.")
    return lines


def _profiled(cid: str, name: str, v: dict[str, Any]) -> str:
    prof = v["profile"]
    if prof["ci95"] is None:
        return (f"{cid} {name}: its profile never came within the level of the better "
                "point, the Jacobian's interval is kept")
    why = {"bound": "the range's bound", "steps": "the steps' end", "failed": "a failed run"}
    opened = [f"{side} end open at {why[o]}" for side, o in zip(("lower", "upper"),
                                                                prof["open"]) if o]
    jac = v.get("ci95_jacobian", v["ci95"])
    unit = "" if v["unit"] == "1" else f" {v['unit']}"
    return (f"{cid} {name} {v['ci95'][0]:.4g} to {v['ci95'][1]:.4g}{unit} (the "
            f"Jacobian's {jac[0]:.4g} to {jac[1]:.4g}{'; ' if opened else ''}"
            f"{', '.join(opened)})")


def _addition(p: dict[str, Any]) -> str:
    """What a proposal of the menu adds to the study, for a person."""
    if p.get("measure"):
        return (f"measuring {', '.join(p['measure'])} in the runs of trial {p['source']} "
                f"(a holdout trial on its scenario and measured file, `channels: "
                f"[{', '.join(p['measure'])}]`, `role: holdout`)")
    return f"adding the trial {p['trial']} (`set: {', '.join(p['set'])}`)"


def _proposed_holdout(p: dict[str, Any], none_held: bool) -> str:
    """The held-out trial that would show the gain, for a person."""
    first = ("No trial is held out, so the gain is not measured. " if none_held
             else "")
    verdict = ("its baseline would be beyond noise, so it would show the gain" if p["shows"]
               else "even there it is within noise: nothing the menu holds would show the "
               "gain")
    return (f"{first}Of the trials the rig could add and the channels the study's trials "
            f"could measure, the extended model moves the prediction most by "
            f"{_addition(p)}: Δχ² {p['delta_chi2']:.1f} over {p['compared_values']} compared "
            f"values, most on {p['channel']}; {verdict}.")


def _gap_lines(gap: dict[str, Any] | None) -> list[str]:
    """What the check of the fit under the explicit knee found (``solver_gap``)."""
    if gap is None:
        return []
    rounds = gap["rounds"]
    first = rounds[0]
    if first["error"]:
        return [f"\nThe fit could not be checked under the explicit knee: {first['error']}."]
    name, rms = max(first["gap_rms_in_noise"].items(), key=lambda kv: kv[1])
    moves = ", ".join(("an unbounded number of" if v is None else f"{abs(v):.2f}") + f" ({n})"
                      for n, v in zip(gap["strengths"], first["shift_in_half_widths"]))
    text = (f"\nChecked under the explicit knee at the fitted strengths: the two solvers "
            f"differ by up to {rms:.2f} × noise RMS on {name}, a gap that would move the "
            f"strengths by {moves} half-widths of their 95 % intervals")
    corrections = [r for r in rounds if r["start"] == "correction"]
    if not corrections:
        text += ": within the intervals" if gap["ended"] == "within" else ""
    elif not gap["corrected"] or rounds[gap["kept_round"]]["start"] == "fit":
        last = corrections[-1]
        text += (f"; fitted again to the data less the gap, the explicit knee fits them with "
                 f"χ² {_number(last['chi2_explicit'])}, against the quasi-static fit's "
                 f"{first['chi2_quasi_static']:.1f}")
        text += (", worse by more than noise: the gap is not the data's"
                 if gap["ended"] == "quasi_static_better" else ": not borne out")
    design = gap.get("design")
    if design is not None:
        chi2 = [c for c in design["chi2_explicit"] if c is not None]
        text += (f". The fit is left beyond noise, so the explicit knee ran over a design of "
                 f"{len(design['points'])} points of the strengths' ranges (the gap can open "
                 "away from the fit, where a hold has another equilibrium): least χ² "
                 f"{_number(min(chi2) if chi2 else None)}")
    if not gap["corrected"]:
        return [text + ". The quasi-static fit stands."]
    kept = rounds[gap["kept_round"]]
    source = ("from the design's best point" if any(r["start"] == "design"
                                                   for r in rounds[:gap["kept_round"]])
              else "from the fit")
    return [text + f". Fitted again {source} to the data less the gap (the quasi-static "
            "model plus the explicit knee's difference, output space mapping: Bandler et "
            f"al. 2004): the explicit knee's χ² on the fit trials {first['chi2_explicit']:.1f}"
            f" → {kept['chi2_explicit']:.1f}{_later(gap)}. The values and intervals above "
            "are the corrected fit's; the tables' \"after\" and the holdout are the "
            "quasi-static knee's at them."]


def _later(gap: dict[str, Any]) -> str:
    """The rounds after the kept one, whose correction the explicit knee did not bear out."""
    later = [_number(r["chi2_explicit"]) for r in gap["rounds"][gap["kept_round"] + 1:]
             if r["start"] == "correction"]
    return f" (at the next round's strengths {', '.join(later)}: not taken)" if later else ""


def _number(v: float | None) -> str:
    return "failed" if v is None else f"{v:.1f}"


def _misfit_left(d: "Diagnosis") -> bool | None:
    """The fit with its causes still beyond noise (None without causes): what is left is
    not theirs (the model's own error, or a mechanism the catalog lacks), and what of it they
    take up can bias their values past their intervals (Brynjarsdóttir & O'Hagan 2014)."""
    if not d.causes:
        return None
    n = d.fit_residuals["compared_values"]
    chi2 = n * d.fit_residuals["rms_normalized_after"] ** 2
    return beyond_noise(chi2, n - sum(len(c.candidate.strengths) for c in d.causes))


def _clean(report: dict[str, Any] | None) -> dict[str, Any] | None:
    if report is None:
        return None
    return {k: v for k, v in report.items() if not k.startswith("_")}


def as_json(d: "Diagnosis", solver_overrides: Sequence[str]) -> dict[str, Any]:
    fits = {f.candidate.id: f for f in d.fits}
    ranking = []
    for s in d.scores:
        f = fits.get(s.candidate.id)
        entry = {"id": s.candidate.id, "family": s.candidate.family,
                 "statistic": None if s.G is None else float(s.statistic),
                 "p_value": None if s.G is None else float(s.p),
                 "p_adjusted": None if s.G is None else float(s.p_adjusted),
                 "delta_aic": None if f is None else float(f.aic - d.baseline_chi2),
                 "collinearity_with_cause": None if not np.isfinite(s.collinearity)
                 else float(s.collinearity)}
        if s.error:
            entry["error"] = s.error
        ranking.append(entry)
    return {
        "verdict": d.verdict,
        "causes": [{"id": c.candidate.id, "family": c.candidate.family,
                    "target": c.candidate.target,
                    "parameters": _parameters(c, d.phi, d.interval_check.get(c.candidate.id),
                                              d.profiles.get(c.candidate.id),
                                              d.range_scan.get(c.candidate.id))}
                   for c in d.causes],
        "ambiguous_with": d.ambiguous_with,
        "separating_trials": d.separating,
        "ranking": ranking,
        "baseline": {"chi2": d.baseline_chi2, "compared_values": d.n},
        "fit": {**_clean(d.fit_residuals), "variance_factor": d.phi,
                "misfit_left": _misfit_left(d)},
        "holdout": _clean(d.holdout),
        "holdout_proposal": d.holdout_proposal,
        "evaluations": d.evaluations,
        "evaluations_computed": d.computed,
        "evaluations_failed": d.failed,
        "evaluations_timed_out": d.timed_out,
        "evaluation_limit_s": d.time_limits,
        "wall_time_s": d.wall_time_s,
        "batches": [{"wall_s": w, "evaluation_walls_s": [v if math.isfinite(v) else None
                                                          for v in e]}
                    for w, e in d.batches],
        "solver_overrides": list(solver_overrides),
        "solver_resolution": d.solver_resolution,
        "solver_gap": solver_gap.as_json(d.solver_gap),
    }


def _markdown(d: "Diagnosis", doc: dict[str, Any], study: "Study", figures: list[str]) -> str:
    lines = [f"# Diagnosis of {study.path.name}", "",
             f"**Verdict: {d.verdict.replace('_', ' ')}.**", ""]
    fit = d.fit_residuals
    lines.append(f"Baseline: {fit['compared_values']} compared values, normalized RMS "
                 f"{fit['rms_normalized_before']:.2f} (1 is noise; χ² {d.baseline_chi2:.1f}).")
    worst = sorted(fit["channels"].items(), key=lambda kv: -kv[1]["rms_normalized_before"])
    lines += ["", "| trial:channel | unit | noise | RMS before | RMS after | × noise before "
              "| × noise after |", "| --- | --- | ---: | ---: | ---: | ---: | ---: |"]
    for name, c in worst:
        unit, k = display_unit(c["unit"])
        lines.append(f"| {name} | {unit} | {c['noise'] * k:.3g} ({c['noise_source']}) | "
                     f"{c['rms_before'] * k:.3g} | {c['rms_after'] * k:.3g} | "
                     f"{c['rms_normalized_before']:.2f} | {c['rms_normalized_after']:.2f} |")
    coarse = limiting(d.solver_resolution)
    if coarse:
        where = "; ".join(f"{t}:{c} {rms:.2f} × noise RMS (at most {top:.1f})"
                          for t, c, rms, top in coarse[:3])
        lines += ["", f"The quasi-static solver's own resolution is a sizeable part of the "
                  f"noise here: its baseline at {FACTOR:g} × the equilibrium tolerance moves "
                  f"{where}. A fit can stop at such a jump, and intervals from finite "
                  "differences across them are too narrow; lower the knee's "
                  "`equilibrium_tolerance` where it still solves."]
    if d.causes:
        lines += ["", "## The cause"]
        for c in doc["causes"]:
            params = ", ".join(f"{k} = {v['value']:.4g} {v['unit']} (95 % {v['ci95'][0]:.3g}"
                               f" to {v['ci95'][1]:.3g})" for k, v in c["parameters"].items())
            lines.append(f"- **{c['id']}**: {params}")
        lines.append(f"\nIntervals from the fit's Jacobian, × √{d.phi:.2f} (the residual "
                     "variance factor, at least 1); they do not hold the model's own error "
                     "(its solver's, its geometry's), which can move a value by more.")
        lines += _interval_lines(doc["causes"], d.profile_moved)
        lines += _scan_lines(doc["causes"], d.scan_moved)
        lines += _gap_lines(doc["solver_gap"])
        if doc["fit"]["misfit_left"]:
            lines.append(f"\nWith the cause, the fit still leaves "
                         f"{d.fit_residuals['rms_normalized_after']:.2f} × noise, beyond "
                         "noise: that part of the misfit is not the cause's (the model's own "
                         "error, or a mechanism the catalog lacks), and a model error the "
                         "cause takes up can bias its values by more than their intervals "
                         "(Brynjarsdóttir & O'Hagan 2014); see where it is left in the table "
                         "above.")
        bound = [f"{c['id']} {k}" for c in doc["causes"] for k, v in c["parameters"].items()
                 if v["at_bound"]]
        if bound:
            lines.append(f"\nAt its range's bound: {', '.join(bound)}. The fit would go "
                         "further than the candidate allows; it may be taking up a misfit "
                         "that no candidate of the catalog describes (the model's own error) "
                         "rather than naming a mechanism, and its interval is cut at the "
                         "bound.")
        rivals = sorted((f for f in d.fits if f.candidate.id not in
                         {c.candidate.id for c in d.causes}), key=lambda f: f.aic)
        best = min(d.causes, key=lambda f: f.aic)
        if d.solver_gap is not None and d.solver_gap.corrected:
            # ranked before the correction: its quasi-static fit against theirs
            best = next((f for f in d.fits if f.candidate.id == d.causes[0].candidate.id),
                        best)
        if rivals:
            why = ", ".join(f"{f.candidate.id} (ΔAIC +{f.aic - best.aic:.1f})"
                            for f in rivals[:3])
            lines.append(f"\nWhy this one: fitted, it leaves χ² = {best.chi2:.1f} on "
                         f"{d.n} values; the next best fits: {why}.")
    lines += ["", "## Candidates, by score test (Holm-corrected p)", "",
              "| candidate | F | p | p (corrected) | ΔAIC |", "| --- | ---: | ---: | ---: | ---: |"]
    for r in doc["ranking"][:15]:
        if r["statistic"] is None:
            continue
        aic = "" if r["delta_aic"] is None else f"{r['delta_aic']:.1f}"
        lines.append(f"| {r['id']} | {r['statistic']:.3g} | {r['p_value']:.2g} | "
                     f"{r['p_adjusted']:.2g} | {aic} |")
    if d.ambiguous_with:
        verb = "explains" if len(d.ambiguous_with) == 1 else "explain"
        lines += ["", "## Ambiguous", "", f"Fitted, {', '.join(d.ambiguous_with)} {verb} the "
                  f"data as well as {d.causes[0].candidate.id} (Δχ² below the 95 % level); no "
                  "guess is made between them."]
        for ident, entry in d.separating.items():
            lines.append(f"- {ident}: {_separation(entry)}")
    if d.holdout is not None and d.holdout.get("error"):
        lines += ["", "## Held-out trials", "",
                  f"Normalized RMS before {d.holdout['rms_normalized_before']:.2f}. The "
                  f"extended model could not run them, so no gain is measured: "
                  f"{d.holdout['error']}"]
    elif d.holdout is not None:
        h = d.holdout
        lines += ["", "## Held-out trials", "",
                  f"Normalized RMS {h['rms_normalized_before']:.2f} → "
                  f"{h['rms_normalized_after']:.2f}: gain {h['gain']:.1%} (95 % "
                  f"{h['gain_ci95'][0]:.1%} to {h['gain_ci95'][1]:.1%})."]
        lines += _judged_lines(h)
        if not h["informative"]:
            lines += ["", "The held-out trials are within noise before the change: they do "
                      "not show the misfit, so their gain cannot confirm the cause; hold out "
                      "a trial that loads what the cause changes."]
    if d.holdout_proposal is not None:
        lines += ["", _proposed_holdout(d.holdout_proposal, d.holdout is None)]
    lines += ["", f"{d.evaluations} model evaluations ({d.computed} run, the rest from the "
              f"log), {d.wall_time_s:.0f} s."
              + (f" {d.failed} of them failed (a rejected step or candidate)"
                 + (f", {d.timed_out} stopped at their wall-clock limit" if d.timed_out
                    else "") + "." if d.failed else ""), ""]
    lines += [f"![{f}]({f})" for f in figures]
    return "\n".join(lines) + "\n"


def _judged_lines(holdout: dict[str, Any]) -> list[str]:
    """Which held-out trials were judged under the explicit knee (``holdout_check``), with
    both solvers' figures; those it could not run."""
    trials = holdout.get("trials") or {}
    judged = [(t, e) for t, e in trials.items() if e["solver"] == "explicit"]
    lines = []
    if judged:
        def fig(f: dict[str, Any]) -> str:
            return f"{f['rms_normalized_before']:.2f} → {f['rms_normalized_after']:.2f}"
        where = "; ".join(f"{t}: {fig(e['quasi_static'])} × noise quasi-statically, "
                          f"{fig(e['explicit'])} explicitly" for t, e in judged)
        q = holdout["quasi_static"]
        lines += ["", "With the cause, the quasi-static knee still predicted "
                  f"{'this trial' if len(judged) == 1 else 'these trials'} beyond noise, so "
                  "before and after alike are the explicit knee's (the model of record; "
                  f"`extended/` solves {'it' if len(judged) == 1 else 'them'} so): {where}. "
                  f"Quasi-static, the held-out trials went {fig(q)}, gain {q['gain']:.1%}."]
        left = [t for t, e in judged if e["explicit"]["beyond_noise_after"]]
        if left:
            lines.append(f"\nUnder the explicit knee too, {', '.join(left)} "
                         f"{'is' if len(left) == 1 else 'are'} left beyond noise: that part "
                         "is neither the cause's nor the quasi-static approximation's (where a "
                         "hold has two equilibria, which one the knee rests in depends on how it "
                         "moves into it: its damping, mass scaling and friction).")
    failed = [(t, e["error"]) for t, e in trials.items() if e["error"]]
    if failed:
        lines += ["", "The explicit knee could not run " + "; ".join(
            f"{t} ({why})" for t, why in failed) + ": its quasi-static figures are kept."]
    return lines


def _figures(d: "Diagnosis", models: Sequence[TrialModel], output: Path,
             before: dict[str, Any], after: dict[str, Any]) -> list[str]:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    names = []
    for m in models:
        if m.name not in before:
            continue
        fig, axes = plt.subplots(len(m.channels), 1, figsize=(7, 2.0 * len(m.channels)),
                                 squeeze=False, sharex=True)
        for ax, c in zip(axes[:, 0], m.channels):
            s = m.compare.s[c.name]
            for label, runs, style in (("before", before, "o-"), ("after", after, "s-")):
                if m.name in runs:
                    y = m.reduce(runs[m.name])[c.name]
                    ax.plot(m.compare.x, (m.compare.y[c.name] - y) / s, style, ms=3,
                            label=label)
            ax.axhspan(-2, 2, color="0.9")
            ax.set_ylabel(f"{c.name}\n(meas − model)/noise", fontsize=8)
        axes[-1, 0].set_xlabel("time [s]" if m.align == "time" else m.align)
        axes[0, 0].legend(fontsize=8)
        axes[0, 0].set_title(f"{m.name} ({m.trial.role})")
        fig.tight_layout()
        name = f"residual_{m.name}.png"
        fig.savefig(output / name, dpi=90)
        plt.close(fig)
        names.append(name)
    return names


def _absolute(value: Any, base: Path) -> Any:
    """Strings that name files next to the scenario, made absolute (the extended scenario
    lives elsewhere)."""
    if isinstance(value, dict):
        return {k: _absolute(v, base) for k, v in value.items()}
    if isinstance(value, list):
        return [_absolute(v, base) for v in value]
    if isinstance(value, str) and 0 < len(value) < 256 and not any(c.isspace() for c in value) \
            and ("/" in value or "." in value) and not Path(value).is_absolute():
        try:
            candidate = base / value
            if candidate.is_file():
                return str(candidate.resolve())
        except OSError:
            pass
    return value


def write_extended(d: "Diagnosis", models: Sequence[TrialModel], output: Path,
                   solver_overrides: Sequence[str]) -> list[Path]:
    folder = output / "extended"
    folder.mkdir(parents=True, exist_ok=True)
    written = []
    cause_sets = [[] for _ in models]
    for c in d.causes:
        for k, sets in enumerate(candidate_sets(models, c.candidate, c.values)):
            cause_sets[k] += sets
    params: dict[str, Any] = {}
    for sets in cause_sets[:1]:
        for item in sets:
            key, _, value = item.partition("=")
            params[key.split(".", 1)[1]] = yaml.safe_load(value)
    (folder / "parameters.yaml").write_text(yaml.safe_dump(
        {"name": "diagnosis", "causes": [c.candidate.id for c in d.causes],
         "parameters": params}, sort_keys=False))
    written.append(folder / "parameters.yaml")
    for m, sets in zip(models, cause_sets):
        doc = yaml.safe_load(m.trial.scenario.read_text())
        doc = _absolute(doc, m.trial.scenario.parent)
        solved = d.trial_overrides.get(m.name, solver_overrides)
        for item in [*m.trial.overrides, *solved, *sets]:
            key, _, value = item.partition("=")
            instance, _, name = key.partition(".")
            doc["units"][instance].setdefault("parameters", {})[name] = yaml.safe_load(value)
        doc["stop_time"] = m.stop_time
        doc["description"] = (f"{m.name} with {', '.join(c.candidate.id for c in d.causes)} "
                              f"(kneecosim diagnose). " + str(doc.get("description", "")))
        path = folder / f"{m.name}.yaml"
        path.write_text(yaml.safe_dump(doc, sort_keys=False, allow_unicode=True))
        written.append(path)
    return written


def _profile_figure(doc: dict[str, Any], output: Path) -> list[str]:
    """The profiles taken (``profile_likelihood``): χ²_p above the least against each
    strength, the level that ends the interval, the profile's interval and the Jacobian's."""
    rows = [(c["id"], k, v) for c in doc["causes"] for k, v in c["parameters"].items()
            if v.get("profile")]
    if not rows:
        return []
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, len(rows), figsize=(3.6 * len(rows), 3.0), squeeze=False)
    for ax, (cid, name, v) in zip(axes[0], rows):
        prof = v["profile"]
        t = [p[0] for p in prof["points"]]
        ax.plot(t, [p[1] - prof["least"] for p in prof["points"]], "o-", ms=3,
                label="profile")
        ax.axhline(prof["level"], color="0.5", lw=0.8, label="level")
        for i, edge in enumerate(v.get("ci95_jacobian", [])):
            ax.axvline(edge, color="C1", ls="--", lw=0.8, label="Jacobian's 95 %" * (i == 0))
        for i, edge in enumerate(prof["ci95"] or []):
            ax.axvline(edge, color="C0", lw=0.8, label="profile's 95 %" * (i == 0))
        ax.axvline(v["value"], color="k", lw=0.6, ls=":", label="value")
        ax.set_xlabel(f"{name} [{v['unit']}]", fontsize=8)
        ax.set_title(cid, fontsize=8)
    axes[0, 0].set_ylabel("χ² − least", fontsize=8)
    axes[0, 0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(output / "profiles.png", dpi=90)
    plt.close(fig)
    return ["profiles.png"]


def write(d: "Diagnosis", study: "Study", models: Sequence[TrialModel], output: Path,
          solver_overrides: Sequence[str], before: dict[str, Any] | None = None,
          after: dict[str, Any] | None = None) -> dict[str, Any]:
    output.mkdir(parents=True, exist_ok=True)
    doc = as_json(d, solver_overrides)
    figures = _figures(d, models, output, before or {}, after or {})
    figures += _profile_figure(doc, output)
    if d.causes:
        write_extended(d, models, output, solver_overrides)
    (output / "diagnosis.json").write_text(json.dumps(doc, indent=2) + "\n")
    (output / "diagnosis.md").write_text(_markdown(d, doc, study, figures))
    return doc
