"""Pictures of the 3D tests (matplotlib, Agg): specimen by phase, contact-force network,
stress–strain loops, |G*| and δ against frequency with the analytic curve and measurements."""
from __future__ import annotations

import numpy as np

from asphalt_dem import phases
from asphalt_dem.plotting import pyplot, save_figure

from .specimen import PHASES

plt = pyplot()
PHASE_COLORS = {p.id: p.colour for p in phases.TABLE if p.id}


def plot_specimen(spec, path, title=None):
    """The spheres coloured by phase (3D scatter) and a mid-height slice."""
    fig = plt.figure(figsize=(10, 4.5))
    ax = fig.add_subplot(1, 2, 1, projection="3d")
    p = spec.pos * 1e3
    for ph in np.unique(spec.phase):
        s = spec.phase == ph
        ax.scatter(p[s, 0], p[s, 1], p[s, 2], s=2, color=PHASE_COLORS.get(int(ph), "k"),
                   label=f"{PHASES.get(int(ph), ph)} ({s.sum()})", depthshade=False)
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.set_zlabel("z (mm)")
    ax.legend(loc="upper left", fontsize=7, markerscale=4)
    ax.set_title("spheres by phase")
    ax2 = fig.add_subplot(1, 2, 2)
    zmid = np.median(np.unique(spec.pos[:, 2]))
    s = np.isclose(spec.pos[:, 2], zmid, atol=spec.spacing * 0.4)
    for ph in np.unique(spec.phase[s]):
        q = s & (spec.phase == ph)
        ax2.scatter(p[q, 0], p[q, 1], s=8, color=PHASE_COLORS.get(int(ph), "k"), label=PHASES.get(int(ph)))
    ax2.set_aspect("equal")
    ax2.set_xlabel("x (mm)")
    ax2.set_ylabel("y (mm)")
    ax2.set_title(f"slice z = {zmid * 1e3:.2f} mm")
    fig.suptitle(title or f"{spec.kind} specimen: {spec.n} spheres of {spec.spacing * 1e3:.3g} mm")
    save_figure(fig, path)


def plot_force_network(model, spec, path, title=None, axis=2):
    """Contact forces in the mid slice normal to ``axis`` (line width ∝ |F|), coloured by sign of
    the normal force (tension red, compression blue) for axial tests, by |F| for torsion."""
    from matplotlib.collections import LineCollection

    ax_keep = [a for a in range(3) if a != axis]
    pos = model.pos
    # contacts with both ends in the middle lattice plane normal to ``axis``
    lay = np.round(spec.pos[:, axis] / spec.spacing).astype(np.int64)
    levels = np.unique(lay)
    mid = levels[len(levels) // 2]
    sel = (lay[spec.ci] == mid) & (lay[spec.cj] == mid)
    f = model.contact_force_magnitude()[sel]
    seg = np.stack([pos[spec.ci[sel]][:, ax_keep], pos[spec.cj[sel]][:, ax_keep]], axis=1) * 1e3
    ext = np.ptp(spec.pos[:, ax_keep], axis=0) + spec.spacing
    ratio = float(np.clip(ext[1] / ext[0], 0.15, 2.5))
    fig, ax = plt.subplots(figsize=(8, max(2.8, 6.5 * ratio) + 1.2))
    if len(f):
        w = 0.3 + 3.0 * f / max(f.max(), 1e-300)
        lc = LineCollection(seg, linewidths=w, cmap="viridis", array=f)
        ax.add_collection(lc)
        fig.colorbar(lc, ax=ax, label="contact force |F| (N)",
                     orientation="horizontal" if ratio < 0.6 else "vertical", shrink=0.8, pad=0.25 if ratio < 0.6 else 0.05)
        ax.autoscale()
    ax.set_aspect("equal")
    names = "xyz"
    ax.set_xlabel(f"{names[ax_keep[0]]} (mm)")
    ax.set_ylabel(f"{names[ax_keep[1]]} (mm)")
    ax.set_title(title or "contact-force network, mid slice")
    save_figure(fig, path)


def plot_loops(runs, path, xlabel="rim shear strain γ (–)", ylabel="rim shear stress τ (Pa)",
               title="stress–strain loops (last cycle)", strain_key="strain", stress_key="stress"):
    fig, ax = plt.subplots(figsize=(6, 4.5))
    for r in runs:
        x, y = r[strain_key], r[stress_key]
        n = len(x)
        per = int(round(n / max(r.get("n_cycles", 3), 1)))
        ax.plot(x[-per:], y[-per:], label=f"{r['frequency_Hz']:g} Hz")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.ticklabel_format(style="sci", scilimits=(-2, 3))
    ax.set_title(title)
    ax.legend()
    ax.grid(alpha=0.3)
    save_figure(fig, path)


def plot_sweep(out, path, measured=None, title=None, modulus="G_star_Pa", label="|G*| (Pa)"):
    """|G*| (or |E*|) and δ against frequency: DEM points, the analytic curve, measurements."""
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 4))
    f = np.array([p["frequency_Hz"] for p in out["points"]])
    G = np.array([p[modulus] for p in out["points"]])
    d = np.array([p["phase_deg"] for p in out["points"]])
    if out.get("analytic_curve"):
        c = out["analytic_curve"]
        a1.loglog(c["frequency_Hz"], c[modulus], "-", color="0.4", label="macroscopic model")
        a2.semilogx(c["frequency_Hz"], c["phase_deg"], "-", color="0.4", label="macroscopic model")
    a1.loglog(f, G, "o", label="DEM")
    a2.semilogx(f, d, "o", label="DEM")
    if measured is not None:
        a1.loglog(measured["frequency_Hz"], measured[modulus], "s", mfc="none", label="measured")
        a2.semilogx(measured["frequency_Hz"], measured["phase_deg"], "s", mfc="none", label="measured")
    a1.set_xlabel("frequency (Hz)")
    a1.set_ylabel(label)
    a2.set_xlabel("frequency (Hz)")
    a2.set_ylabel("phase angle δ (°)")
    for a in (a1, a2):
        a.legend()
        a.grid(alpha=0.3, which="both")
    fig.suptitle(title or f"virtual frequency sweep, {out['n_particles']} particles")
    save_figure(fig, path)


def plot_mscr(t, gamma, gamma_ref, path):
    fig, ax = plt.subplots(figsize=(7, 4))
    step = max(1, len(t) // 4000)
    ax.plot(t[::step], gamma[::step], label="DEM (plate torque control)")
    ax.plot(t[::step], gamma_ref[::step], "--", label="Burgers creep compliance, same history")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("rim shear strain γ (–)")
    ax.set_title("virtual MSCR: 1 s creep / 9 s recovery at 0.1 then 3.2 kPa")
    ax.legend()
    ax.grid(alpha=0.3)
    save_figure(fig, path)


def dsr_pictures(out, test, runs, path, measured=None, T_cmp=None):
    """The dsr picture set: the sweep at ``path`` (needs ``out["analytic_curve"]``), ``_specimen``,
    ``_forces`` and ``_loops`` PNGs beside it. ``runs``: the sweep's series (``keep_series``)."""
    from pathlib import Path

    from .dsr import loops

    base = Path(path)
    law = out["scaling"]["contact_law"].split(" ")[0]
    model = f"kelvin:{test.mastic.n_kelvin}" if test.mastic.extra_kelvin else (
        "Burgers + network" if test.mastic.network_G_Pa else "Burgers")
    what = f" and measured at {T_cmp:g} °C" if measured is not None and T_cmp is not None else (
        " and measured" if measured is not None else "")
    plot_sweep(out, base, measured, title=f"virtual DSR ({out['n_particles']} spheres, {law} contacts) "
               f"vs macroscopic {model}{what}")
    stem = base.with_suffix("")
    plot_specimen(test.spec, f"{stem}_specimen.png")
    plot_force_network(test.model, test.spec, f"{stem}_forces.png", axis=1,
                       title="contact forces, vertical mid slice (y = 0), end of the last frequency")
    plot_loops(loops(runs, test), f"{stem}_loops.png")


def dynmod_pictures(out, test, runs, path, measured=None):
    """The dynmod picture set: |E*|, φ at ``path``, ``_specimen``, ``_forces`` and ``_loops`` PNGs beside it."""
    from pathlib import Path

    base = Path(path)
    stem = base.with_suffix("")
    plot_sweep(out, base, measured, modulus="E_star_MPa", label="|E*| (MPa)",
               title=f"virtual dynamic modulus, prism of {out['n_particles']} elements")
    plot_specimen(test.spec, f"{stem}_specimen.png",
                  title=f"mixture prism: {out['n_aggregates']} aggregates, {out['n_mastic_elements']} mastic elements")
    plot_force_network(test.model, test.spec, f"{stem}_forces.png", axis=1,
                       title="contact-force network, mid xz slice, end of the last frequency")
    plot_loops([r for r in runs if "strain" in r], f"{stem}_loops.png", xlabel="axial strain ε (–)",
               ylabel="axial stress σ (Pa)")
