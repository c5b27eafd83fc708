"""ITT pictures: load–displacement curve, force chains, velocity fields, crack map (matplotlib, Agg)."""
from __future__ import annotations

import numpy as np

from asphalt_dem import phases
from asphalt_dem.plotting import pyplot, save_figure

plt = pyplot()
from matplotlib.collections import LineCollection  # noqa: E402

COMP, TENS = "#1f4e9c", "#d62728"


def curve_figure(d_mm, f_kN, measured=None, title="ITT load–displacement"):
    fig, ax = plt.subplots(figsize=(6, 4.2))
    ax.plot(d_mm, f_kN, color="k", lw=1.6, label="DEM (simulated)")
    i = int(np.argmax(f_kN))
    ax.plot(d_mm[i], f_kN[i], "o", color="C3", label=f"peak {f_kN[i]:.3g} kN at {d_mm[i]:.3g} mm")
    for c in measured or []:
        ax.plot(c.displacement_mm, c.load_kN, "--", lw=1.2, label=f"measured: {c.specimen}")
    ax.set_xlabel("plate travel (mm)")
    ax.set_ylabel("load (kN)")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return fig


PHASE_COLOURS = {p: phases.BY_ID[p].tint for p in (1, 2, 3)}  # pale: force chains are drawn over them
PHASE_LABELS = {p: phases.label(p) for p in (1, 2, 3)}


def force_chain_axes(ax, pos_m, ci, cj, fn, cflag, title, fmax=None, phase=None, rad_m=None):
    """Lines between disk centres of force-carrying contacts, width by |normal force|, blue compression,
    red tension; disks shaded by phase underneath when ``phase`` is given."""
    act = (cflag >= 0) & (fn != 0)
    p = pos_m * 1e3
    if phase is not None:
        from matplotlib.collections import EllipseCollection

        r = (rad_m * 1e3) if rad_m is not None else np.full(len(p), 0.5)
        cols = np.array([PHASE_COLOURS.get(int(q), "#ffffff") for q in phase])
        ax.add_collection(EllipseCollection(2 * r, 2 * r, np.zeros(len(p)), units="xy", offsets=p,
                                            offset_transform=ax.transData, facecolors=cols, edgecolors="none",
                                            zorder=0))
        for ph, col in PHASE_COLOURS.items():
            if np.any(phase == ph):
                ax.plot([], [], "s", color=col, label=PHASE_LABELS[ph])
    seg = np.stack([p[ci[act]], p[cj[act]]], 1)
    f = fn[act]
    fmax = fmax or (np.abs(f).max() if f.size else 1.0)
    w = 0.15 + 3.0 * np.abs(f) / fmax
    col = np.where(f > 0, COMP, TENS)
    o = np.argsort(np.abs(f))
    ax.add_collection(LineCollection(seg[o], linewidths=w[o], colors=col[o]))
    ax.set_xlim(p[:, 0].min() - 1, p[:, 0].max() + 1)
    ax.set_ylim(p[:, 1].min() - 1, p[:, 1].max() + 1)
    ax.set_aspect("equal")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.set_title(title, fontsize=9)
    ax.plot([], [], color=COMP, lw=2, label="compression")
    ax.plot([], [], color=TENS, lw=2, label="tension")
    ax.legend(loc="upper right", fontsize=7)


def force_chain_figure(snap, title, phase=None, rad=None):
    fig, ax = plt.subplots(figsize=(6, 6))
    force_chain_axes(ax, snap["pos"], snap["ci"], snap["cj"], snap["fn"], snap["cflag"],
                     f"{title}\n(line width ∝ |contact normal force|, max "
                     f"{np.abs(snap['fn']).max():.3g} N)", phase=phase, rad_m=rad)
    return fig


def velocity_figure(snap, title):
    fig, ax = plt.subplots(figsize=(6, 6))
    p = snap["pos"] * 1e3
    v = snap["vel"] * 1e3
    sp = np.hypot(v[:, 0], v[:, 1])
    step = max(1, len(p) // 3000)
    q = ax.quiver(p[::step, 0], p[::step, 1], v[::step, 0], v[::step, 1], sp[::step], cmap="viridis",
                  angles="xy", pivot="mid")
    fig.colorbar(q, ax=ax, label="disk speed (mm/s, simulated time)", shrink=0.8)
    ax.set_aspect("equal")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.set_title(title, fontsize=9)
    return fig


def crack_figure(pos_m, breaks, title="broken bonds"):
    fig, ax = plt.subplots(figsize=(6, 6))
    p = pos_m * 1e3
    ax.scatter(p[:, 0], p[:, 1], s=0.3, color="0.85", label="disks")
    for mode, name, c in ((1, "tensile", TENS), (2, "shear", "#2ca02c")):
        m = breaks["mode"] == mode
        ax.scatter(breaks["x_m"][m] * 1e3, breaks["y_m"][m] * 1e3, s=4, color=c,
                   label=f"{name} ({np.count_nonzero(m)})")
    ax.set_aspect("equal")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.set_title(title)
    ax.legend(loc="upper right", fontsize=8, markerscale=3)
    return fig


def all_pictures(out, run, measured=None):
    s = run.sys
    d, f = run.curve()
    save_figure(curve_figure(d, f, measured, f"ITT load–displacement ({s.N} disks, "
                                              f"{run.rate_lab * 6e4:g} mm/min lab rate)"), out / "curve.png")
    ini = run.initial_snapshot()
    fin = run.snapshot()
    save_figure(force_chain_figure(ini, f"Force chains, initial loading ({ini['load_kN']:.3g} kN at "
                                        f"{ini['disp_mm']:.3g} mm)", s.phase, s.rad), out / "force_chains_initial.png")
    save_figure(force_chain_figure(fin, f"Force chains, final ({fin['load_kN']:.3g} kN at "
                                        f"{fin['disp_mm']:.3g} mm)", s.phase, s.rad), out / "force_chains_final.png")
    save_figure(velocity_figure(ini, f"Disk velocities, initial loading ({ini['disp_mm']:.3g} mm)"),
                out / "velocity_initial.png")
    save_figure(velocity_figure(fin, f"Disk velocities, final ({fin['disp_mm']:.3g} mm)"),
                out / "velocity_final.png")
    save_figure(crack_figure(s.pos, s.breaks(), f"Broken bonds by mode at the stop ({run.stop_reason})"),
                out / "cracks.png")
