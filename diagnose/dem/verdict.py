"""The DEM diagnosis in words: what the calibrated base misses, which effect was added and why, what remains."""
from __future__ import annotations

import numpy as np

from asphalt_dem.replicates import AT_SCATTER

from . import effects as E


def _err(e):
    return (f"{e['peak_load_pct']:.1f} % in peak load and {e['curve_pct']:.1f} % (of the peak) along the curves"
            f", {e.get('displacement_at_peak_pct', float('nan')):.1f} % in displacement at peak")


def _factors(fit):
    pub = fit.model.public(fit.theta)
    return ", ".join(f"{k} {v:.3g}" for k, v in pub.items())


def condition_trends(ds, series, min_r=0.7):
    """The residual trends worth a sentence: for each varying numeric condition (≥ 3 specimens with a value) and
    each named per-specimen series whose correlation with it reaches ``min_r`` in size,
    (condition, name, lowest value, mean there, highest value, mean there)."""
    out = []
    for c in ds.condition_names:
        if not ds.varying(c):
            continue
        x = ds.condition_values(c)
        ok = np.isfinite(x)
        if ok.sum() < 3:
            continue
        lo, hi = float(x[ok].min()), float(x[ok].max())
        for name, y in series:
            r = float(np.corrcoef(x[ok], y[ok])[0, 1]) if np.std(y[ok]) > 0 else 0.0
            if abs(r) >= min_r:
                out.append((c, name, lo, float(np.mean(y[ok][x[ok] == lo])), hi, float(np.mean(y[ok][x[ok] == hi]))))
    return out


def _pattern(d):
    """The strongest residual pattern of the base: peak load / displacement at peak against each varying
    condition (slope and correlation), or a post-peak bias."""
    ds = d.dataset
    per = d.steps[0].per_specimen
    pk = np.array([e["peak_load_error_pct"] for e in per])
    dp = np.array([e["displacement_at_peak_error_pct"] for e in per])
    out = [f"the simulated {name} is {ylo:+.1f} % off at {c} = {lo:g} and {yhi:+.1f} % at {c} = {hi:g}"
           for c, name, lo, ylo, hi, yhi in condition_trends(ds, (("peak load", pk), ("displacement at peak", dp)))]
    post = [e.get("post_peak_displacement_error_pct") for e in per if e.get("post_peak_displacement_error_pct") is not None]
    if post and d.noise.available and np.mean(post) > 2 * d.noise.scales.get("post_peak", np.inf):
        out.append(f"the post-peak displacements are {np.mean(post):.0f} % of the peak's travel off (replicates: "
                   f"{d.noise.scales['post_peak']:.0f} %)")
    return out


def drop_sentences(step, tok, err=None):
    """The backward check after ``tok`` was accepted at ``step`` (ladder.backward_check), one sentence per test;
    ``err``: the test's error words (the ITT's by default)."""
    err = err or _err
    out = []
    tests = getattr(step, "drop_tests", [])
    gone = ", ".join(r["effect"] for r in tests if r["dropped"] and not r.get("retest"))
    for r in tests:
        # the step's own effect tested again once an earlier one was dropped (ladder.after_acceptance)
        head = (f"With {gone} gone, {r['effect']} itself was refitted out" if r.get("retest") else
                f"With {tok} in the model, {r['effect']} was refitted out")
        if r["dropped"]:
            fx = ", ".join(f"{k} = {v:.3g}" for k, v in r.get("factors_without", {}).items())
            out.append(f"{head}: dropped — {r['reason']}; the model "
                       f"is now {r['without']} ({fx}), its error {err(r['error_without'])}."
                       if r.get("error_without") else
                       f"{head}: dropped — {r['reason']}.")
        else:
            out.append(f"{head}: kept — {r['reason']}.")
    return out


def verdict(d):
    s0, sN = d.steps[0], d.steps[-1]
    nz = d.noise
    parts = []
    floor = (f" (replicate scatter: {nz.peak_load_pct:.1f} % in peak load, {nz.curve_pct:.1f} % along the curves, "
             f"{nz.n_groups} condition group(s) of replicates)" if nz.available
             else " (no replicates, so no scatter to compare with: acceptance by BIC alone)")
    parts.append(f"Calibrated on {len(d.dataset.specimens)} measured ITT curves, the base model ({_factors(s0.fit)}) "
                 f"misses them by {_err(s0.error)}{floor}.")
    pat = _pattern(d)
    if pat:
        parts.append("In the base's residuals, " + "; ".join(pat) + ".")
    if not d.missing:
        rej = s0.rejected
        why = f" ({rej['effect']}: {rej['reason']})" if rej and rej.get("effect") else ""
        res = getattr(s0, "resolution", None) or {}
        over = {c: v for c, v in res.items() if v > AT_SCATTER}
        if over:
            # the base misses by more than the runs' resolution, yet no effect explains it with its own runs
            parts.append(f"No effect of the library earns its parameters{why}. The base's residual is above the runs' "
                         "own resolution (" + ", ".join(f"{c.replace('_', ' ')} {v:.1f}× the run jitter"
                                                      for c, v in over.items())
                         + "): that is the lab's own specimen-to-specimen scatter (which the jitter does not hold) "
                         "or an effect that no effect of the library pins against the runs' jitter with these "
                         "specimens and conditions (larger specimens, more replicates or conditions that move the "
                         "effect would tell).")
        else:
            parts.append(f"No effect of the library earns its parameters{why}: the calibrated base explains these "
                         "curves as far as they can show.")
    else:
        for i, tok in [(i, s.accepted) for i, s in enumerate(d.steps[:-1]) if s.accepted]:
            st = d.steps[i + 1]
            eff = E.make(tok, d.dataset)
            col = eff.column or ""
            text = (eff.verdict or eff.meaning).replace("COL", col)
            tie = d.steps[i].tie
            t = f" (tied with {', '.join(tie)}, which explain the curves as well with more parameters)" if tie else ""
            c = next((c for c in d.steps[i].candidates if c.get("effect") == tok), {})
            names = [p.name for p in eff.params]
            if any(r.get("dropped") for r in getattr(d.steps[i], "drop_tests", [])) and c.get("factors"):
                # the next step is the model after the drop: this sentence is the refit's own, as accepted
                pub = {k: v for k, v in c["factors"].items() if k in names}
                err_txt, bic_txt = _err(c["error"]), f"{c['delta_bic']:+.0f}"
            else:
                pub = {k: v for k, v in st.fit.model.public(st.fit.theta).items() if k in names}
                err_txt, bic_txt = _err(st.error), f"{st.bic - d.steps[i].bic:+.0f}"
            cl = c.get("condition_level")
            ft = (f"; F test of the refit p = {c['F_p']:.2g}; condition-level F test of the score on "
                  f"{', '.join(cl['kinds'])}: F = {cl['F']:.3g}, p = {cl['p']:.2g} on ({cl['df'][0]}, {cl['df'][1]}) "
                  "degrees of freedom" if cl else "")
            rivals = [x for x in d.steps[i].candidates if x.get("effect") != tok and x.get("condition_level")
                      and x["condition_level"]["kinds"] == (cl or {}).get("kinds")]
            parts.append(f"Step {i + 1}: {tok} — {text} ({', '.join(f'{k} = {v:.3g}' for k, v in pub.items())}); "
                         f"the error falls to {err_txt} (BIC {bic_txt}{ft}){t}.")
            if c.get("accepted_on"):
                parts.append(f"It was accepted on {c['accepted_on']}.")
            parts.extend(drop_sentences(d.steps[i], tok))
            if d.steps[i].discrimination:
                parts.append(d.steps[i].discrimination + ".")
            elif rivals:
                parts.append(f"On the same residual kind(s) the rivals explain less of the pattern across the "
                             f"conditions: " + ", ".join(f"{x['effect']} p = {x['condition_level']['p']:.2g}"
                                                         for x in rivals)
                             + ((f" ({tok} acts only where its phase is: e.g. a 0 % RAP condition is untouched, where "
                                 "a condition trend exp(c·x) moves every condition)" if tok == "interface:rap" else
                                 f" ({tok} acts only on the bonds of its phase, which the conditions hold in different "
                                 "amounts, where a condition trend exp(c·x) moves every condition)")
                                if tok.startswith("interface:") else "") + ".")
        rej = sN.rejected
        extra = f" (closest: {rej['effect']} — {rej['reason']})" if rej and rej.get("effect") else ""
        parts.append(f"After that no further effect earns its parameters{extra}; the final model is {sN.model}.")
    if nz.available:
        rp = sN.error["peak_load_pct"] / nz.peak_load_pct if nz.peak_load_pct > 0 else np.inf
        rc = sN.error["curve_pct"] / nz.curve_pct if nz.curve_pct > 0 else np.inf
        if rp <= AT_SCATTER and rc <= AT_SCATTER:
            parts.append(f"Its error is at the replicate scatter ({rp:.2f}× in peak load, {rc:.2f}× along the curves).")
        else:
            parts.append(f"Its error stays above the replicate scatter ({rp:.1f}× in peak load, {rc:.1f}× along the "
                         "curves): the library holds no effect that explains the rest with fewer parameters than "
                         "it costs.")
    return " ".join(parts)
