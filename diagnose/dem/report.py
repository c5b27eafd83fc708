"""Pictures and verdict of a DEM calibration or diagnosis.

* :func:`plot_overlay` — simulated (lines) and measured (markers) ITT curves, one panel per condition group;
* :func:`write_report` (diagnose) — ``curves_start.png`` / ``curves_final.png`` (overlay by condition,
  calibrated base and final model), ``residuals.png`` (peak-load and displacement-at-peak residuals against
  every condition column and the specimens' phase content, base and final), ``ladder.png`` (the error
  ladder with the replicate scatter), ``verdict.md`` / ``verdict.txt``.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from asphalt_dem.fileio import atomic_path, save_figure


def _plt():
    from asphalt_dem.plotting import pyplot

    return pyplot()


def _group_label(key, every="all specimens"):
    """A condition group's title: its conditions, or ``every`` when the data have none."""
    return ", ".join(f"{c} = {v:g}" for c, v in key if v == v) or every


def plot_overlay(ds, results, path, title="simulated (lines) vs measured (markers) ITT curves"):
    """One panel per condition group; each specimen its colour: simulated curve line, measured points."""
    plt = _plt()
    groups = list(ds.groups().items())
    n = len(groups)
    nc = min(n, 3)
    nr = math.ceil(n / nc)
    fig, axes = plt.subplots(nr, nc, figsize=(4.6 * nc, 3.8 * nr), squeeze=False)
    cmap = plt.get_cmap("tab10")
    for a, (key, idx) in zip(axes.flat, groups):
        for j, k in enumerate(idx):
            ms, r = ds.specimens[k], results[k]
            col = cmap(j % 10)
            if r is not None and r.get("status", "ok") == "ok":
                a.plot(r["displacement_mm"], r["load_kN"], "-", color=col, lw=1.3, label=f"{ms.specimen} DEM")
            else:
                a.plot([], [], "-", color=col, label=f"{ms.specimen} DEM refused")
            a.plot(ms.displacement_mm, ms.load_kN, "o", color=col, ms=4, mfc="none", label=f"{ms.specimen} measured")
        a.set_title(_group_label(key), fontsize=9)
        a.set_xlabel("plate displacement (mm, lab scale)")
        a.set_ylabel("load (kN)")
        a.grid(alpha=0.3)
        a.legend(fontsize=6, ncol=2)
    for a in list(axes.flat)[n:]:
        a.axis("off")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    save_figure(fig, path)
    return Path(path)


def plot_residuals(d, path):
    """Peak-load and displacement-at-peak residuals (%) against each condition and phase content."""
    plt = _plt()
    ds = d.dataset
    xs = [(c, ds.condition_values(c)) for c in ds.condition_names if ds.varying(c)]
    pc = [ms.phase_content() for ms in ds.specimens]
    for name in ("aggregate_fraction", "rap_fraction", "void_fraction"):
        v = np.array([p.get(name, 0.0) for p in pc])
        if np.ptp(v) > 1e-6:
            xs.append((name, v))
    if not xs:
        xs = [("specimen", np.arange(len(ds.specimens), dtype=float))]
    fig, axes = plt.subplots(2, len(xs), figsize=(4.2 * len(xs), 6.4), squeeze=False)
    for which, step, mk in (("calibrated base", d.steps[0], "o"), ("final", d.steps[-1], "s")):
        per = step.per_specimen
        pk = np.array([e["peak_load_error_pct"] for e in per])
        dp = np.array([e["displacement_at_peak_error_pct"] for e in per])
        for j, (name, v) in enumerate(xs):
            axes[0, j].plot(v, pk, mk, mfc="none", label=f"{which} ({step.model})")
            axes[1, j].plot(v, dp, mk, mfc="none", label=f"{which} ({step.model})")
    nz = d.noise
    for j, (name, _) in enumerate(xs):
        for i, (lab, s) in enumerate((("peak load error (%)", nz.scales.get("peak_load")),
                                      ("displacement at peak error (%)", nz.scales.get("displacement_at_peak")))):
            a = axes[i, j]
            a.axhline(0, color="k", lw=0.8)
            if nz.available and s:
                a.axhspan(-s, s, color="0.85", zorder=0, label="replicate scatter (±1 sd)")
            a.set_xlabel(f"{name} (area fraction of the section)" if name.endswith("_fraction") else name)
            if j == 0:  # one label per row: the columns share the measure
                a.set_ylabel(f"{lab}\n(simulated − measured)")
            a.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=7)
    fig.suptitle("residuals of the calibrated base and the final model against conditions and phase content",
                 fontsize=10)
    fig.tight_layout(rect=(0, 0, 1, 0.96))
    save_figure(fig, path)
    return Path(path)


def ladder_ylim(ax, values):
    """From 0 to 15 % above the largest finite value plotted (points and scatter lines): a scatter line at the
    top of the data stays inside the frame."""
    v = [float(x) for x in values if x is not None and math.isfinite(float(x))]
    ax.set_ylim(0.0, 1.15 * max(v) if v and max(v) > 0 else 1.0)


def mark_drops(ax, d, y_of):
    """Where a step's backward check dropped an earlier effect (ladder.after_acceptance), the next point's model
    is the one left: the point says so (``−EFFECT``), so a ladder whose model loses a name reads as it ran."""
    for i, s in enumerate(d.steps[:-1]):
        gone = [r["effect"] for r in getattr(s, "drop_tests", []) or [] if r.get("dropped")]
        if gone:
            ax.annotate("dropped by the backward check:\n" + ", ".join(f"−{g}" for g in gone), (i + 1, y_of(i + 1)),
                        xytext=(-8, 14), textcoords="offset points", ha="right", fontsize=7, color="0.3",
                        arrowprops=dict(arrowstyle="-", color="0.5", lw=0.7))


def plot_ladder(d, path):
    plt = _plt()
    steps = d.steps
    x = np.arange(len(steps))
    fig, ax = plt.subplots(figsize=(max(5.0, 1.6 * len(steps) + 2), 4.2))
    shown = []
    for key, lab, mk in (("peak_load_pct", "peak load error (%)", "o-"), ("curve_pct", "curve RMS error (% of peak)", "s-")):
        ys = [s.error[key] for s in steps]
        ax.plot(x, ys, mk, label=lab)
        shown += ys
        v = getattr(d.noise, key)
        if d.noise.available and v == v:
            ax.axhline(v, ls="--", lw=0.9, color=ax.lines[-1].get_color(), label=f"replicate scatter: {lab}")
            shown.append(v)
    ax.set_xticks(x)
    ax.set_xticklabels([s.model.replace("+", "\n+") for s in steps], fontsize=7)
    ax.set_ylabel("error (%)")
    ax.set_xlabel("model (calibrated base, then each accepted effect)")
    ax.set_title("DEM error ladder")
    ladder_ylim(ax, shown)
    mark_drops(ax, d, lambda i: steps[i].error["peak_load_pct"])
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    save_figure(fig, path)
    return Path(path)


def write_report(d, out_dir):
    """All pictures and the verdict of a :class:`~diagnose.dem.ladder.DemDiagnosis` into ``out_dir``."""
    return write_pictures_and_verdict(d, out_dir, plot_overlay, plot_residuals, plot_ladder, "curves", "simulated")


def write_pictures_and_verdict(d, out_dir, overlay, residuals, ladder, stem, what):
    """A virtual test's report: ``STEM_start.png`` / ``STEM_final.png`` (``overlay`` of the base's and the final
    model's runs against the measurements), ``residuals.png``, ``ladder.png``, ``verdict.txt`` / ``.md``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    files = [overlay(d.dataset, d.steps[0].results, out / f"{stem}_start.png",
                     f"calibrated base {d.steps[0].model}: {what} (lines) vs measured (markers)"),
             overlay(d.dataset, d.steps[-1].results, out / f"{stem}_final.png",
                     f"final model {d.final_model}: {what} (lines) vs measured (markers)"),
             residuals(d, out / "residuals.png"), ladder(d, out / "ladder.png")]
    for name, text in (("verdict.txt", d.verdict + "\n"), ("verdict.md", f"# DEM diagnosis ({d.test})\n\n{d.verdict}\n")):
        with atomic_path(out / name) as tmp:
            tmp.write_text(text)
        files.append(out / name)
    return files
