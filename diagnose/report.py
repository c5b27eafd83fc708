"""The diagnose report: plots (PNG) and the plain-language verdict (verdict.md, verdict.txt).

* ``master_curves.png`` — measured |G*| and phase against reduced frequency, start and final model;
* ``black_space.png`` — |G*| against phase (Black diagram), measured, start and final model;
* ``residuals.png`` — mean signed residuals by band / temperature / specimen / condition, before and after,
  with the replicate noise floor drawn as a band;
* ``ladder.png`` — the error ladder: |G*| and phase error at each step, noise floor as a line;
* ``mscr.png`` — (with MSCR rows) measured %R and Jnr per stress level against the models.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from asphalt_dem.fileio import atomic_path, save_figure

from .ranking import predict
from .residuals import BANDS, reduced_log_frequency


def _plt():
    from asphalt_dem.plotting import pyplot

    return pyplot()


def _groups(sweep):
    """Index arrays of the curves to draw as lines: one per (temperature, specimen, conditions)."""
    keys = {}
    for k in range(sweep.n):
        key = (float(sweep.temperature_C[k]), str(sweep.specimen[k]),
               *(float(v[k]) for v in sweep.conditions.values()))
        keys.setdefault(key, []).append(k)
    out = []
    for key, idx in keys.items():
        idx = np.array(idx)
        out.append((key, idx[np.argsort(sweep.frequency_Hz[idx])]))
    return out


def _mod_label(sweep):
    return "|G*| (Pa)" if sweep.test == "dsr" else "|E*| (Pa)"


def plot_master(d, path):
    plt = _plt()
    sw = d.sweep
    lf = reduced_log_frequency(sw, d.final_fit)
    c0 = predict(d.start_fit, sw)
    c1 = predict(d.final_fit, sw)
    temps = np.unique(sw.temperature_C)
    cmap = plt.get_cmap("coolwarm")
    fig, ax = plt.subplots(1, 2, figsize=(12, 4.8))
    for i, T in enumerate(temps):
        m = sw.temperature_C == T
        col = cmap(i / max(len(temps) - 1, 1))
        ax[0].scatter(10 ** lf[m], sw.modulus_Pa[m], s=9, color=col, label=f"measured {T:g} °C", zorder=3)
        ax[1].scatter(10 ** lf[m], sw.phase_deg[m], s=9, color=col, zorder=3)
    lf0 = reduced_log_frequency(sw, d.start_fit)
    first = True
    for _, idx in _groups(sw):
        # each model on its own reduced-frequency axis (its own shift factors): its master curve
        o0 = idx[np.argsort(lf0[idx])]
        o1 = idx[np.argsort(lf[idx])]
        ax[0].plot(10 ** lf0[o0], np.abs(c0[o0]), color="0.55", lw=1, ls="--", label="start model" if first else None)
        ax[0].plot(10 ** lf[o1], np.abs(c1[o1]), color="k", lw=1, label="final model" if first else None)
        ax[1].plot(10 ** lf0[o0], np.degrees(np.angle(c0[o0])), color="0.55", lw=1, ls="--")
        ax[1].plot(10 ** lf[o1], np.degrees(np.angle(c1[o1])), color="k", lw=1)
        first = False
    for a in ax:
        a.set_xscale("log")
        a.set_xlabel(f"reduced frequency (Hz) at {_tref(d.final_fit)}")
        a.grid(alpha=0.3, which="both")
    ax[0].set_yscale("log")
    ax[0].set_ylabel(_mod_label(sw))
    ax[1].set_ylabel("phase angle (°)")
    ax[0].legend(fontsize=7, ncol=2)
    fig.suptitle(f"Master curves — measured (shifted by the final fit) vs start model {d.start_model} (dashed) and "
                 f"final model {d.final_model} (solid)", fontsize=10)
    save_figure(fig, path)


def _tref(fit):
    t = getattr(fit, "tref_C", None)
    if t is None:
        t = (getattr(fit, "params", {}) or {}).get("tref_C")
    return f"{t:g} °C" if t is not None else "the reference temperature"


def plot_black(d, path):
    plt = _plt()
    sw = d.sweep
    c0 = predict(d.start_fit, sw)
    c1 = predict(d.final_fit, sw)
    fig, ax = plt.subplots(figsize=(6.5, 5))
    ax.scatter(sw.phase_deg, sw.modulus_Pa, s=9, c=sw.temperature_C, cmap="coolwarm", label="measured", zorder=3)
    first = True
    for _, idx in _groups(sw):
        ax.plot(np.degrees(np.angle(c0[idx])), np.abs(c0[idx]), color="0.55", ls="--", lw=1,
                label="start model" if first else None)
        ax.plot(np.degrees(np.angle(c1[idx])), np.abs(c1[idx]), color="k", lw=1,
                label="final model" if first else None)
        first = False
    ax.set_yscale("log")
    ax.set_xlabel("phase angle (°)")
    ax.set_ylabel(_mod_label(sw))
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    ax.set_title(f"Black space — {d.start_model} → {d.final_model}\n(colour: temperature)")
    save_figure(fig, path)


def plot_residuals(d, path):
    plt = _plt()
    t0, t1 = d.tables["start"], d.tables["final"]
    bys = [b for b in t0 if t0[b]]
    nf = d.noise
    fig, axes = plt.subplots(2, len(bys), figsize=(3.6 * len(bys), 6.4), squeeze=False)
    for j, by in enumerate(bys):
        rows0, rows1 = t0[by], {str(r["group"]): r for r in t1[by]}
        labels = [str(r["group"]) for r in rows0]
        x = np.arange(len(labels))
        for i, (q, unit, fl) in enumerate((("G_mean_pct", "%", "G_star_pct"), ("phase_mean_deg", "°", "phase_deg"))):
            a = axes[i, j]
            v0 = [r[q] for r in rows0]
            v1 = [rows1[lab][q] if lab in rows1 else np.nan for lab in labels]
            a.bar(x - 0.2, v0, 0.4, color="0.7", label="start model")
            a.bar(x + 0.2, v1, 0.4, color="tab:blue", label="final model")
            if nf.available:
                f = getattr(nf, fl)
                a.axhspan(-f, f, color="tab:green", alpha=0.15, label="replicate noise floor")
            a.axhline(0, color="k", lw=0.6)
            a.set_xticks(x)
            a.set_xticklabels(labels, rotation=45 if len(labels) > 4 else 0, ha="right" if len(labels) > 4 else "center",
                              fontsize=7)
            a.set_ylabel(f"mean measured − model ({'|G*|' if i == 0 else 'phase'}, {unit})")
            if i == 0:
                a.set_title(f"by {by.replace('condition:', '')}")
            if i == 1:
                a.set_xlabel(by.replace("condition:", "") + (" (reduced frequency)" if by == "band" else ""))
            if j == 0 and i == 0:
                a.legend(fontsize=7)
            a.grid(alpha=0.3, axis="y")
    fig.suptitle("Residuals by group, before and after the missing effects were added (green: replicate scatter)")
    fig.tight_layout()
    save_figure(fig, path)


def plot_ladder(d, path):
    plt = _plt()
    steps = d.steps
    names = [s.model if i == 0 else "+" + s.model.split("+")[-1] for i, s in enumerate(steps)]
    x = np.arange(len(steps))
    fig, ax = plt.subplots(1, 2, figsize=(max(7, 1.8 * len(steps) + 4), 4.2))
    for a, key, unit, fl in ((ax[0], "G_star_pct", "%", "G_star_pct"), (ax[1], "phase_deg", "°", "phase_deg")):
        v = [s.error[key] for s in steps]
        a.bar(x, v, color=["0.6"] + ["tab:blue"] * (len(steps) - 1))
        for xi, vi in zip(x, v):
            a.text(xi, vi, f"{vi:.2f}", ha="center", va="bottom", fontsize=8)
        if d.noise.available:
            a.axhline(getattr(d.noise, fl), color="tab:green", ls="--", label="replicate noise floor")
            a.legend(fontsize=8)
        a.set_xticks(x)
        a.set_xticklabels(names, rotation=20, ha="right", fontsize=8)
        a.set_ylabel(f"mean |error| ({'|G*|' if key == 'G_star_pct' else 'phase'}, {unit})")
        a.grid(alpha=0.3, axis="y")
    ax[0].set_title("Error ladder: |G*|")
    ax[1].set_title("Error ladder: phase angle")
    fig.suptitle(f"Each step adds the effect that earns its parameters (BIC: "
                 + ", ".join(f"{s.bic:.0f}" for s in steps) + ")")
    fig.tight_layout()
    save_figure(fig, path)


def plot_mscr(d, path):
    plt = _plt()
    r = d.mscr
    st = r["stress_kPa"]
    fig, ax = plt.subplots(1, 2, figsize=(10, 4))
    x = np.arange(len(st))
    labs = ["measured"] + list(r["models"])
    wd = 0.8 / len(labs)
    for k, lab in enumerate(labs):
        if lab == "measured":
            R = [r["measured"][str(s)]["recovery_pct"] for s in st]
            J = [r["measured"][str(s)]["Jnr_1_kPa"] for s in st]
            eR = [r["measured"][str(s)]["recovery_sd"] or 0 for s in st]
            eJ = [r["measured"][str(s)]["Jnr_sd"] or 0 for s in st]
        else:
            lv = r["models"][lab].get("levels")
            if not lv:
                continue
            R = [lv[str(s)]["recovery_pct"] for s in st]
            J = [lv[str(s)]["Jnr_1_kPa"] for s in st]
            eR = eJ = None
        name = lab if lab == "measured" else f"{lab}: {r['models'][lab]['model']}"
        ax[0].bar(x + (k - (len(labs) - 1) / 2) * wd, R, wd, yerr=eR, label=name)
        ax[1].bar(x + (k - (len(labs) - 1) / 2) * wd, J, wd, yerr=eJ, label=name)
    for a, yl in ((ax[0], "percent recovery R (%)"), (ax[1], "Jnr (1/kPa)")):
        a.set_xticks(x)
        a.set_xticklabels([f"{s:g} kPa" for s in st])
        a.set_xlabel("creep stress")
        a.set_ylabel(yl)
        a.grid(alpha=0.3, axis="y")
    h, lab = ax[0].get_legend_handles_labels()
    fig.legend(h, lab, loc="lower center", ncol=1, fontsize=8, bbox_to_anchor=(0.5, -0.02 - 0.05 * len(lab)))
    fig.suptitle(f"MSCR at {r['temperature_C']:g} °C: measured vs the frequency-sweep models (linear: equal at both stresses)")
    fig.tight_layout()
    save_figure(fig, path)


def write_report(d, out_dir):
    """Write every plot and the verdict to ``out_dir``; returns the list of files written."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    files = []
    for name, fn in (("master_curves.png", plot_master), ("black_space.png", plot_black),
                     ("residuals.png", plot_residuals), ("ladder.png", plot_ladder)):
        fn(d, out / name)
        files.append(out / name)
    if d.mscr and any("levels" in m for m in d.mscr["models"].values()):
        plot_mscr(d, out / "mscr.png")
        files.append(out / "mscr.png")
    md = ["# diagnose verdict", "", f"start model: `{d.start_model}` → final model: `{d.final_model}`", "",
          d.verdict, "", "| step | model | |G*| error (%) | phase error (°) | BIC |", "|---|---|---|---|---|"]
    for i, s in enumerate(d.steps):
        md.append(f"| {i} | `{s.model}` | {s.error['G_star_pct']:.2f} | {s.error['phase_deg']:.2f} | {s.bic:.1f} |")
    if d.noise.available:
        md.append(f"| floor | replicate scatter | {d.noise.G_star_pct:.2f} | {d.noise.phase_deg:.2f} | |")
    srcs = sorted({str(x).rsplit(":", 1)[0] for x in d.sweep.source}) if d.sweep.source else []
    if srcs and not srcs[0].startswith("synthetic"):
        md += ["", "To see the same error measures fall by hand:", "",
               f"    asphalt-dem fit {' '.join(srcs)} --model {d.start_model} --json start.json",
               f"    asphalt-dem fit {' '.join(srcs)} --model {d.final_model} --json final.json"]
    with atomic_path(out / "verdict.md") as tmp:
        tmp.write_text("\n".join(md) + "\n", encoding="utf-8")
    with atomic_path(out / "verdict.txt") as tmp:
        tmp.write_text(d.verdict + "\n", encoding="utf-8")
    files += [out / "verdict.md", out / "verdict.txt"]
    return files


_ = BANDS
