"""The plain-language verdict: one paragraph a materials engineer can read without the plots."""
from __future__ import annotations

import math

import numpy as np

from asphalt_dem.replicates import AT_SCATTER

from . import library

_BAND_WORDS = {"low": "low reduced frequencies (long times / high temperatures)",
               "middle": "middle reduced frequencies",
               "high": "high reduced frequencies (short times / low temperatures)"}


_MOD = {"label": "|G*|"}


def _fmt_err(e):
    return f"{e['G_star_pct']:.1f} % in {_MOD['label']} and {e['phase_deg']:.2f}° in phase"


def _where(patterns, k=3):
    """The strongest significant residual patterns, as phrases."""
    ps = sorted(patterns, key=lambda p: -abs(p["t"]))[:k]
    out = []
    for p in ps:
        by = p["by"]
        if by == "band":
            place = f"at {_BAND_WORDS.get(p['group'], p['group'])}"
        elif by == "temperature_C":
            place = f"at {p['group']:g} °C"
        elif by == "specimen":
            place = f"on specimen {p['group']}"
        else:
            col = by.split(":", 1)[1]
            place = f"at {col} = {p['group']:g}"
        if p["quantity"] == "modulus":
            what = f"the measured modulus is {abs(p['mean']):.1f} % {'above' if p['mean'] > 0 else 'below'} the model"
        else:
            what = (f"the measured phase angle is {abs(p['mean']):.2f}° {'above' if p['mean'] > 0 else 'below'} "
                    "the model")
        out.append(f"{what} {place}")
    return out


def _effect_sentence(tok, d):
    """The effect's own verdict sentence (rheology/effects/: ``verdict``, else its signature or meaning)."""
    eff = library.instance(tok)
    return eff.verdict_text() if eff is not None else ""


def confounded_with_temperature(sweep, col, threshold=0.8):
    """Share of the variance of condition ``col`` explained by temperature (η²), and whether it exceeds
    ``threshold``: then an effect of ``col`` cannot be told apart from a temperature dependence."""
    v = sweep.conditions.get(col)
    if v is None:
        return 0.0, False
    ok = np.isfinite(v)
    v, T = v[ok], sweep.temperature_C[ok]
    tot = float(np.sum((v - v.mean()) ** 2))
    if tot <= 0:
        return 0.0, False
    within = sum(float(np.sum((v[T == t] - v[T == t].mean()) ** 2)) for t in np.unique(T))
    eta2 = 1.0 - within / tot
    return eta2, eta2 >= threshold


def _confounding_note(tok, d):
    eff = library.instance(tok)
    col = eff.column if eff is not None else None
    if col is None:
        return ""
    eta2, conf = confounded_with_temperature(d.sweep, col)
    if not conf:
        return ""
    sw = d.sweep
    lo = {float(t): float(np.nanmedian(sw.conditions[col][sw.temperature_C == t])) for t in np.unique(sw.temperature_C)}
    runs = []
    for t, v in lo.items():
        if runs and abs(runs[-1][2] - v) <= 0.05 * max(abs(v), 1e-12):
            runs[-1][1] = t
        else:
            runs.append([t, t, v])
    desc = ", ".join(f"{v:.2g} at {a:g}" + (f"–{b:g}" if b != a else "") + " °C" for a, b, v in runs)
    return (f" Caution: in these data {col} changes with temperature ({desc}; temperature explains "
            f"{100 * eta2:.0f} % of its variance), so {tok} may be standing in for a temperature dependence the "
            f"shift law misses (e.g. a phase that does not superpose) rather than an effect of {col} itself; "
            f"measure at two {col} values at one temperature to tell them apart.")


_SUP = str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹")


def _pow10(x):
    return "10" + str(int(round(x))).translate(_SUP)


def _where_it_acts(i, d):
    """Where the effect added at step ``i`` changes the model most: a reduced-frequency range (or None)."""
    from .ranking import predict
    from .residuals import reduced_log_frequency

    before, after = d.steps[i].fit, d.steps[i + 1].fit
    sw = d.sweep
    c0, c1 = predict(before, sw), predict(after, sw)
    dg = np.abs(100 * np.log(np.abs(c1) / np.abs(c0)))
    dp = np.abs(np.degrees(np.angle(c1) - np.angle(c0)))
    nf = d.noise
    sg = nf.G_sd_pct if nf.available else max(float(np.median(dg)), 1e-9)
    sp = nf.phase_sd_deg if nf.available else max(float(np.median(dp)), 1e-9)
    big = (dg > 2 * sg) | (dp > 2 * sp)
    if big.sum() < 3 or big.all():
        return None
    lf = reduced_log_frequency(sw, after)
    lo, hi = float(lf.min()), float(lf.max())
    a, b = float(np.min(lf[big])), float(np.max(lf[big]))
    span = hi - lo
    if span <= 0:
        return None
    if a <= lo + 0.05 * span and b < hi - 0.2 * span:
        return f"below about {_pow10(b)} Hz reduced frequency"
    if b >= hi - 0.05 * span and a > lo + 0.2 * span:
        return f"above about {_pow10(a)} Hz reduced frequency"
    if a > lo + 0.1 * span and b < hi - 0.1 * span:
        return f"between {_pow10(a)} and {_pow10(b)} Hz reduced frequency"
    return None


def _contest_sentence(step):
    """Which of a condition effect and the per-specimen factor the step chose and why (or refused)."""
    c = getattr(step, "contest", None)
    if c:
        return f" Condition or specimen: {c['chosen']} rather than {c['over']}, because {c['reason']}."
    from .ranking import BIC_MARGIN

    # only the refusals that mattered: refits that would have earned their parameters point by point
    ref = [r for r in getattr(step, "refused", []) or [] if r.get("delta_bic", 0.0) < -BIC_MARGIN]
    if ref:
        return " " + "; ".join(f"{r['effect']} was refused: {r['reason']}" for r in ref) + "."
    return ""


def verdict(d):
    """One paragraph: what was wrong, what was added and why, what remains, MSCR."""
    s0, sN = d.steps[0], d.steps[-1]
    nf = d.noise
    _MOD["label"] = "|E*|" if d.sweep.test == "dynmod" else "|G*|"
    parts = []
    floor = (f" (replicate scatter: {nf.G_star_pct:.1f} % and {nf.phase_deg:.2f}°)" if nf.available
             else " (no replicates, so no noise floor: acceptance by BIC alone)")
    parts.append(f"{d.start_model} misses the {d.sweep.n} measured points by {_fmt_err(s0.error)}{floor}.")
    where = _where(d.patterns.get("start", []))
    if where:
        parts.append("Beyond the scatter, " + "; ".join(where) + ".")
    missing = d.missing
    if not missing:
        best = min((c for c in s0.candidates if c.get("refit") and c.get("bic") is not None),
                   key=lambda c: c["bic"], default=None)
        why = ""
        if s0.rejected and "F test" in s0.rejected["reason"]:
            why = f" (the strongest candidate, {s0.rejected['effect']}: {s0.rejected['reason']})"
        elif best is not None and best.get("delta_bic") is not None:
            why = (f" (the strongest candidate, {best['effect']}, would change BIC by {best['delta_bic']:+.1f}"
                   + (f", F-test p = {best['F_p']:.2g}" if "F_p" in best else "") + ")")
        parts.append(f"No candidate effect earns its parameters{why}: nothing is missing that these data can show."
                     + _contest_sentence(s0))
    else:
        for i, tok in enumerate(missing):
            st = d.steps[i + 1]
            tie = d.steps[i].tie
            t = f" (tied with {', '.join(tie)}: they explain the data equally well; the simpler is taken)" if tie else ""
            where = None
            if library.meta(library.instance(tok), "acts_in_frequency", False):
                try:
                    where = _where_it_acts(i, d)
                except Exception:  # noqa: BLE001 - a phrase, never a failure
                    where = None
            wtxt = f" (it changes the model mostly {where})" if where else ""
            parts.append(f"Step {i + 1}: {tok} — {_effect_sentence(tok, d)}{wtxt}; adding it lowers the error to "
                         f"{_fmt_err(st.error)} (BIC {st.bic - d.steps[i].bic:+.0f}){t}."
                         + _contest_sentence(d.steps[i]) + _confounding_note(tok, d))
        rej = sN.rejected
        extra = f" (closest: {rej['effect']} — {rej['reason']})" if rej else ""
        parts.append(f"After that no further effect earns its parameters{extra}; the final model is {sN.model}."
                     + _contest_sentence(sN))
    if nf.available:
        rg = sN.error["G_star_pct"] / nf.G_star_pct if nf.G_star_pct > 0 else math.inf
        rp = sN.error["phase_deg"] / nf.phase_deg if nf.phase_deg > 0 else math.inf
        if rg <= AT_SCATTER and rp <= AT_SCATTER:
            parts.append(f"Its error is within the replicate scatter ({rg:.2f}× in {_MOD['label']}, {rp:.2f}× in phase).")
        else:
            rest = _where(d.patterns.get("final", []), k=2)
            over = [f"{q} ({r:.1f}× the scatter)" for q, r in ((_MOD["label"], rg), ("phase", rp)) if r > AT_SCATTER]
            within = [f"{q} ({r:.2f}×)" for q, r in ((_MOD["label"], rg), ("phase", rp)) if r <= AT_SCATTER]
            parts.append("Its error is " + (f"within the replicate scatter in {', '.join(within)} but " if within else "")
                         + f"above it in {' and '.join(over)}" + (": " + "; ".join(rest) if rest else "")
                         + " — the library holds no effect that explains this rest with fewer parameters than "
                           "it costs.")
    if d.mscr and d.mscr.get("text"):
        parts.append(d.mscr["text"])
    return " ".join(parts)

