"""Plots of data against a fitted model: master curves of |G*| and δ, Black space, Cole–Cole."""
from __future__ import annotations

import numpy as np

from asphalt_dem.fileio import save_figure

from .timedomain import one_state


def _fig():
    from asphalt_dem.plotting import pyplot

    return pyplot()


def master_curve_figure(sweep, fit, path, title=None):
    """2×2 figure: |G*| and δ master curves at Tref, Black diagram, Cole–Cole plot."""
    plt = _fig()
    mod = "G" if sweep.test == "dsr" else "E"
    wr = fit.reduced_omega(sweep)
    Gm = fit.predict(sweep)
    model = fit.model
    state = one_state(model)
    lo, hi = np.log10(wr.min()) - 0.5, np.log10(wr.max()) + 0.5
    ww = np.logspace(lo, hi, 300)
    rep = {"temperature_C": np.repeat(state["temperature_C"], len(ww)),
           "specimen": np.repeat(state["specimen"], len(ww)),
           "conditions": {k: np.repeat(v, len(ww)) for k, v in state["conditions"].items()}}
    # the model line at the reference state: shifts of the time effects removed
    la_ref = model.log_shift(fit.theta, rep)
    Gline = model.evaluate(fit.theta, ww / 10.0 ** la_ref, rep)
    fig, ax = plt.subplots(2, 2, figsize=(11, 8.5))
    temps = np.unique(sweep.temperature_C)
    cmap = plt.get_cmap("coolwarm", max(len(temps), 2))
    for j, T in enumerate(temps):
        m = sweep.temperature_C == T
        c = cmap(j)
        kw = dict(s=10, color=c, label=f"{T:g} °C", alpha=0.8)
        ax[0, 0].scatter(wr[m], sweep.modulus_Pa[m], **kw)
        ax[0, 1].scatter(wr[m], sweep.phase_deg[m], **kw)
        ax[1, 0].scatter(sweep.modulus_Pa[m], sweep.phase_deg[m], **kw)
        G = sweep.complex_modulus[m]
        ax[1, 1].scatter(G.real, G.imag, **kw)
    lab = f"{fit.model} (Tref {fit.tref_C:g} °C)" if fit.tref_C is not None else fit.model
    ax[0, 0].loglog(ww, np.abs(Gline), "k-", lw=1.5, label=lab)
    ax[0, 1].semilogx(ww, np.degrees(np.angle(Gline)), "k-", lw=1.5, label=lab)
    ax[1, 0].semilogx(np.abs(Gline), np.degrees(np.angle(Gline)), "k-", lw=1.5, label=lab)
    ax[1, 1].loglog(Gline.real, Gline.imag, "k-", lw=1.5, label=lab)
    ax[1, 1].plot(Gm.real, Gm.imag, "k.", ms=2, label="model at the data points")
    ax[0, 0].set(xscale="log", yscale="log", xlabel="reduced angular frequency ω·a_T (rad/s)",
                 ylabel=f"|{mod}*| (Pa)", title=f"master curve of |{mod}*|")
    ax[0, 1].set(xscale="log", xlabel="reduced angular frequency ω·a_T (rad/s)", ylabel="phase angle δ (°)",
                 title="master curve of the phase angle")
    ax[1, 0].set(xscale="log", xlabel=f"|{mod}*| (Pa)", ylabel="phase angle δ (°)", title="Black diagram")
    ax[1, 1].set(xscale="log", yscale="log", xlabel=f"{mod}′ storage modulus (Pa)",
                 ylabel=f"{mod}″ loss modulus (Pa)", title="Cole–Cole plot")
    for a in ax.ravel():
        a.grid(True, which="both", alpha=0.3)
    ax[0, 0].legend(fontsize=7, loc="lower right")
    ax[1, 1].legend(fontsize=7, loc="lower right")
    e = fit.error
    fig.suptitle(title or f"{fit.model}: mean |{mod}*| error {e['G_star_pct']:.2f} %, "
                 f"mean phase error {e['phase_deg']:.2f}° ({fit.n_points} points)")
    fig.subplots_adjust(hspace=0.32, wspace=0.25)
    save_figure(fig, path)


def mscr_figure(pred, path, measured=None):
    """Predicted MSCR strain history (needs ``predict(..., curve=True)``) with R and Jnr."""
    from .mscr import matching_level

    plt = _fig()
    fig, (ax, ax2) = plt.subplots(2, 1, figsize=(9, 7.5))
    t = np.asarray(pred["time_s"])
    eps = np.asarray(pred["strain"]) * 100.0
    ax.plot(t, eps, "k-", lw=1, label=f"predicted, {pred['model']}")
    ax.set(xlabel="time (s)", ylabel="shear strain (%)",
           title=f"MSCR (ASTM D7405) predicted at {pred['temperature_C']:g} °C: all cycles")
    n_lo = len(pred["levels"][0]["recovery_pct_cycles"]) * 10.0
    m = t <= n_lo
    ax2.plot(t[m], eps[m], "b-", lw=1, label=f"{pred['levels'][0]['stress_kPa']:g} kPa cycles")
    ax2.set(xlabel="time (s)", ylabel="shear strain (%)", title="first stress level (zoom)")
    ax2.grid(True, alpha=0.3)
    ax2.legend(loc="lower right", fontsize=8)
    txt = []
    for lv in pred["levels"]:
        s = f"{lv['stress_kPa']:g} kPa: R {lv['recovery_pct']:.1f} %, Jnr {lv['Jnr_1_kPa']:.3g} 1/kPa"
        mm = matching_level(measured, lv["stress_kPa"])
        if mm is not None:
            s += f"  (measured R {mm['recovery_pct']:.1f} %, Jnr {mm['Jnr_1_kPa']:.3g})"
        txt.append(s)
    ax.text(0.02, 0.97, "\n".join(txt), transform=ax.transAxes, va="top", fontsize=8)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    save_figure(fig, path)
