"""Words and pictures of a frequency-sweep calibration or diagnosis (``--dem dsr``: |G*|, ``--dem dynmod``: |E*|;
the names, units and titles are the test's, :class:`diagnose.dem.sweep.SweepTest`).

* :func:`plot_overlay` — measured (markers, every point) and simulated (lines through the simulated points) modulus
  and phase against frequency, one column per condition group;
* :func:`write_report` — ``sweeps_start.png`` / ``sweeps_final.png`` (overlays of the calibrated base and the final
  model), ``residuals.png`` (the mean log-modulus and phase residual of each sweep against every condition column,
  base and final), ``ladder.png`` (the error ladder with the replicate scatter), ``verdict.md`` / ``verdict.txt``;
* :func:`verdict` — the diagnosis in words.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from asphalt_dem.fileio import save_figure
from asphalt_dem.replicates import AT_SCATTER

from . import effects as E
from .report import _group_label, _plt, ladder_ylim, mark_drops
from .verdict import condition_trends, drop_sentences


def _test(ds):
    from .protocol import get_test

    return get_test(ds.test)


def plot_overlay(ds, results, path, title=None):
    t = _test(ds)
    title = title or f"{t.title} (lines) vs measured sweeps (markers)"
    mkey = t.modulus_key
    plt = _plt()
    groups = list(ds.groups().items())
    n = len(groups)
    fig, axes = plt.subplots(2, n, figsize=(4.2 * n + 0.6, 6.4), squeeze=False, sharex="col")
    cmap = plt.get_cmap("tab10")
    for j, (key, idx) in enumerate(groups):
        aG, ad = axes[0, j], axes[1, j]
        for c, k in enumerate(idx):
            ms, r = ds.specimens[k], results[k]
            col = cmap(c % 10)
            aG.loglog(ms.frequency_Hz, ms.modulus, "o", ms=3.5, mfc="none", color=col, label=f"{ms.replicate} measured")
            ad.semilogx(ms.frequency_Hz, ms.phase_deg, "o", ms=3.5, mfc="none", color=col)
            if r is not None and r.get("status", "ok") == "ok":
                aG.loglog(r["frequency_Hz"], r[mkey], "-", color=col, lw=1.4, label=f"{ms.replicate} DEM")
                ad.semilogx(r["frequency_Hz"], r["phase_deg"], "-", color=col, lw=1.4)
        aG.set_title(_group_label(key, "all sweeps"), fontsize=9)
        aG.set_ylabel(f"{t.label} ({t.unit})")
        ad.set_ylabel("phase angle δ (°)")
        ad.set_xlabel("frequency (Hz)")
        for a in (aG, ad):
            a.grid(alpha=0.3, which="both")
        aG.legend(fontsize=6)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    save_figure(fig, path)
    return Path(path)


def _per_sweep(d, step):
    per = step.per_specimen
    c = _test(d.dataset).component
    return (np.array([e[f"{c}_bias_pct"] for e in per]), np.array([e["phase_bias_deg"] for e in per]))


def plot_residuals(d, path):
    """Per sweep, the mean residual (100·ln modulus ratio ≈ %, phase °) against each condition column (temperature
    too when it varies), the calibrated base and the final model, with the replicate scatter as a band."""
    plt = _plt()
    ds = d.dataset
    t = _test(ds)
    cols = [c for c in ds.condition_names if ds.varying(c)]
    T = np.array([ms.temperature_C for ms in ds.specimens])
    xs = [(c, ds.condition_values(c)) for c in cols] + ([("temperature_C", T)] if np.ptp(T) > 0 else [])
    if not xs:
        xs = [("sweep", np.arange(len(ds.specimens), dtype=float))]
    fig, axes = plt.subplots(2, len(xs), figsize=(4.4 * len(xs) + 0.6, 6.2), squeeze=False)
    nz = d.noise
    for j, (name, x) in enumerate(xs):
        for st, mk, lab in ((d.steps[0], "o", f"base {d.steps[0].model}"), (d.steps[-1], "s", f"final {d.final_model}")):
            g, p = _per_sweep(d, st)
            axes[0, j].plot(x, g, mk, mfc="none", label=lab)
            axes[1, j].plot(x, p, mk, mfc="none", label=lab)
        for a, sd, ylab in ((axes[0, j], nz.scales.get(t.component), f"mean {t.label} residual, 100 ln(sim/meas) (≈ %)"),
                            (axes[1, j], nz.scales.get("phase"), "mean phase residual δsim − δmeas (°)")):
            a.axhline(0, color="k", lw=0.8)
            if nz.available and sd:
                a.axhspan(-sd, sd, color="0.85", zorder=0, label="replicate SD per point")
            a.set_xlabel(name)
            a.set_ylabel(ylab, fontsize=8)
            a.grid(alpha=0.3)
            a.legend(fontsize=6)
    fig.suptitle(f"{t.title} residuals per sweep against the conditions", fontsize=10)
    fig.tight_layout()
    save_figure(fig, path)
    return Path(path)


def plot_ladder(d, path):
    t = _test(d.dataset)
    plt = _plt()
    steps = d.steps
    x = np.arange(len(steps))
    fig, ax = plt.subplots(figsize=(max(5.0, 1.6 * len(steps) + 2), 4.2))
    ax2 = ax.twinx()
    for a, key, lab, mk, col in ((ax, "G_star_pct", f"{t.label} error (%)", "o-", "C0"), (ax2, "phase_deg", "phase error (°)", "s-", "C1")):
        ys = [s.error[key] for s in steps]
        a.plot(x, ys, mk, color=col, label=lab)
        v = getattr(d.noise, key)
        if d.noise.available and v == v:
            a.axhline(v, ls="--", lw=0.9, color=col, label=f"replicate scatter: {lab}")
            ys = ys + [v]
        a.set_ylabel(lab, color=col)
        ladder_ylim(a, ys)
    mark_drops(ax, d, lambda i: steps[i].error["G_star_pct"])
    ax.set_xticks(x)
    ax.set_xticklabels([s.model.replace("+", "\n+") for s in steps], fontsize=7)
    ax.set_xlabel("model (calibrated base, then each accepted effect)")
    ax.set_title(f"{t.title} error ladder")
    ax.grid(alpha=0.3)
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = ax2.get_legend_handles_labels()
    ax.legend(h1 + h2, l1 + l2, fontsize=7)
    fig.tight_layout()
    save_figure(fig, path)
    return Path(path)


def write_report(d, out_dir):
    """All pictures and the verdict of a sweep test's diagnosis into ``out_dir`` (the ITT report's layout)."""
    from .report import write_pictures_and_verdict

    return write_pictures_and_verdict(d, out_dir, plot_overlay, plot_residuals, plot_ladder, "sweeps",
                                      _test(d.dataset).title)


def _err(e, label="|G*|"):
    return f"{e['G_star_pct']:.1f} % in {label} and {e['phase_deg']:.2f}° in phase"


def _pattern(d):
    """The base's residual trend against each varying condition: mean |G*| and phase residual at its ends."""
    g, p = _per_sweep(d, d.steps[0])
    lab = _test(d.dataset).label
    unit = {lab: (" %", lambda v: 100.0 * math.expm1(v / 100.0)), "phase": ("°", lambda v: v)}  # 100 ln → %
    out = []
    for c, name, lo, ylo, hi, yhi in condition_trends(d.dataset, ((lab, g), ("phase", p))):
        u, show = unit[name]
        out.append(f"the simulated {name} is {show(ylo):+.1f}{u} off at {c} = {lo:g} and {show(yhi):+.1f}{u} at "
                   f"{c} = {hi:g}")
    return out


def verdict(d):
    s0, sN = d.steps[0], d.steps[-1]
    nz = d.noise
    t = _test(d.dataset)
    lab = t.label
    pub = s0.fit.model.public(s0.fit.theta)
    floor = (f" (replicate scatter: {nz.G_star_pct:.1f} % in {lab}, {nz.phase_deg:.2f}° in phase, {nz.n_groups} "
             "group(s) of replicate sweeps)" if nz.available else
             " (no replicate sweeps, so no scatter to compare with: acceptance by BIC alone)")
    parts = [f"Calibrated on {len(d.dataset.specimens)} measured {t.sweep_name} sweeps, the {t.title}'s base ("
             + ", ".join(f"{k} {v:.3g}" for k, v in pub.items()) + f") misses them by {_err(s0.error, lab)}{floor}."]
    pat = _pattern(d)
    if pat:
        parts.append("In the base's residuals, " + "; ".join(pat) + ".")
    if not d.missing:
        rej = s0.rejected
        why = f" ({rej['effect']}: {rej['reason']})" if rej and rej.get("effect") else ""
        parts.append(f"No effect of the library earns its parameters{why}: {t.explains} explains these "
                     "sweeps as far as they can show.")
    else:
        for i, tok in [(i, s.accepted) for i, s in enumerate(d.steps[:-1]) if s.accepted]:
            st = d.steps[i + 1]
            eff = E.make(tok, d.dataset)
            text = (getattr(eff, "verdict_text", None) or eff.verdict or eff.meaning).replace("COL", eff.column or "")
            vals = {k: v for k, v in st.fit.model.public(st.fit.theta).items() if k in [q.name for q in eff.params]}
            c = next((c for c in d.steps[i].candidates if c.get("effect") == tok), {})
            ft = f"; F test of the refit p = {c['F_p']:.2g}" if "F_p" in c else ""
            parts.append(f"Step {i + 1}: {tok} — {text} (" + ", ".join(f"{k} = {v:.3g}" for k, v in vals.items())
                         + f" per unit {eff.column or ''}); the error falls to {_err(st.error, lab)} (BIC "
                         f"{st.bic - d.steps[i].bic:+.0f}{ft}).")
            parts.extend(drop_sentences(d.steps[i], tok, lambda e: _err(e, lab)))
        rej = sN.rejected
        extra = f" (closest: {rej['effect']} — {rej['reason']})" if rej and rej.get("effect") else ""
        parts.append(f"After that no further effect earns its parameters{extra}; the final model is {sN.model}.")
    skipped = [s["effect"] for s in s0.skipped if f"does not apply to --dem {t.name}" in s.get("reason", "")]
    if skipped:
        parts.append(f"Not tried (they act on bonds or phases a small-strain {t.loaded} sweep does not load): "
                     + ", ".join(skipped) + ".")
    if nz.available:
        rg = sN.error["G_star_pct"] / nz.G_star_pct if nz.G_star_pct > 0 else math.inf
        rp = sN.error["phase_deg"] / nz.phase_deg if nz.phase_deg > 0 else math.inf
        if rg <= AT_SCATTER and rp <= AT_SCATTER:
            parts.append(f"Its error is at the replicate scatter ({rg:.2f}× in {lab}, {rp:.2f}× in phase).")
        else:
            parts.append(f"Its error stays above the replicate scatter ({rg:.1f}× in {lab}, {rp:.1f}× in phase): the "
                         "library holds no effect that explains the rest with fewer parameters than it costs.")
    return " ".join(parts)
