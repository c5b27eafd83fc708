"""Pictures of every stage: phase overlay on the photo, labelled grains, disk specimen, gradation curve.

:func:`plot_result` writes one 2×2 panel PNG at ``path`` and the four panels as separate PNGs beside it
(``<stem>_overlay.png``, ``_grains.png``, ``_disks.png``, ``_gradation.png``).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from asphalt_dem import phases

#: phase colours (RGB 0..1) used in every picture: outside, mortar, aggregate, RAP, void
PHASE_COLORS, PHASE_LABELS = phases.rgb_table(), tuple(phases.label(p) for p in phases.CONTRACT)


def _extent(shape, pixel_mm, center_px):
    rows, cols = shape[:2]
    cx, cy = center_px
    return [(-0.5 - cx) * pixel_mm, (cols - 0.5 - cx) * pixel_mm, -(rows - 0.5 - cy) * pixel_mm, (0.5 + cy) * pixel_mm]


def _legend(ax, phases=(1, 2, 3, 4)):
    from matplotlib.patches import Patch

    ax.legend(handles=[Patch(color=PHASE_COLORS[p], label=PHASE_LABELS[p]) for p in phases],
              loc="upper right", fontsize=7, framealpha=0.85)


def draw_overlay(ax, res):
    ext = _extent(res.labels.shape, res.pixel_mm, res.outline.center_px)
    if res.image is not None:
        img = res.image if res.image.ndim == 3 else np.repeat(res.image[..., None], 3, axis=2)
        col = PHASE_COLORS[res.labels]
        a = np.where(res.labels[..., None] > 0, 0.45, 0.0)
        ax.imshow(np.clip(img * (1 - a) + col * a, 0, 1), extent=ext, interpolation="nearest")
        o = res.outline
        rap = res.segmentation.get("rap", {})
        ax.set_title(f"phases over the photo\noutline {o.kind}: {100 * o.visible_fraction:.0f} % visible, fit "
                     f"residual {o.residual_px:.2f} px; RAP: "
                     + ("classified" if rap.get("classified") else "none") + f" ({rap.get('mode', '')})", fontsize=8)
        if o.kind == "circle":  # the fitted outline, also where it runs out of the frame
            t = np.linspace(0, 2 * np.pi, 361)
            R = o.radius_px * res.pixel_mm
            ax.plot(R * np.cos(t), R * np.sin(t), "c--", lw=0.8, label="fitted outline")
            ax.set_xlim(ext[0], ext[1])
            ax.set_ylim(ext[2], ext[3])
    else:
        ax.imshow(PHASE_COLORS[res.labels], extent=ext, interpolation="nearest")
        ax.set_title("phase label image")
    _legend(ax)
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")


def draw_grains(ax, res):
    ext = _extent(res.labels.shape, res.pixel_mm, res.outline.center_px)
    n = int(res.grains.max())
    rng = np.random.default_rng(0)
    pal = np.vstack([[0.15, 0.15, 0.15], 0.25 + 0.75 * rng.random((n, 3))])
    rgb = pal[res.grains]
    rgb[res.labels == 0] = 1.0
    rgb[res.labels == 4] = [0.0, 0.0, 0.0]
    ax.imshow(rgb, extent=ext, interpolation="nearest")
    ax.set_title(f"{n} separated grains (random colours)")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")


def draw_disks(ax, res):
    from matplotlib.collections import EllipseCollection

    d = res.disks
    n = len(d["x_mm"])
    w = 2 * d["r_mm"]
    coll = EllipseCollection(w, w, np.zeros(n), units="xy", offsets=np.column_stack([d["x_mm"], d["y_mm"]]),
                             offset_transform=ax.transData, facecolors=PHASE_COLORS[d["phase"]],
                             edgecolors="none")
    ax.add_collection(coll)
    ext = _extent(res.labels.shape, res.pixel_mm, res.outline.center_px)
    ax.set_xlim(ext[0], ext[1])
    ax.set_ylim(ext[2], ext[3])
    ax.set_aspect("equal")
    r = float(d["r_mm"][0]) if n else 0.0
    lat = str(res.specimen.extra.get("lattice", ""))
    ax.set_title(f"disk specimen: {n} disks, r = {r:g} mm, {lat} lattice")
    _legend(ax)
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")


def draw_gradation(ax, res, truth=None):
    g = res.gradation
    if g:
        s = np.array(sorted(g))
        ax.semilogx(s, [g[k] for k in s], "o-", color="C0", label=f"image ({res.measure.replace('_', ' ')})")
    if truth:
        s = np.array(sorted(truth))
        ax.semilogx(s, [truth[k] for k in s], "s--", color="C3", mfc="none", label="truth")
    ax.set_xlabel("sieve size (mm)")
    ax.set_ylabel("passing (% of grain area)")
    ax.set_ylim(-2, 102)
    ax.grid(True, which="both", alpha=0.3)
    ax.set_title(f"2D gradation of {len(res.table['label'])} grains (resolved sieves)")
    ax.legend(fontsize=8, loc="lower right")


def plot_result(res, path, truth_gradation=None):
    """Write the 2×2 panel picture at ``path`` and the four panels beside it; returns the paths."""
    from asphalt_dem.plotting import pyplot

    plt = pyplot()

    from asphalt_dem.fileio import save_figure

    path = Path(path)
    fig, axs = plt.subplots(2, 2, figsize=(12, 11))
    draw_overlay(axs[0, 0], res)
    draw_grains(axs[0, 1], res)
    draw_disks(axs[1, 0], res)
    draw_gradation(axs[1, 1], res, truth_gradation)
    fig.suptitle(f"{Path(res.source).name}: image → disk specimen (pixel {res.pixel_mm:.4g} mm, "
                 f"{res.pixel_size_from.split(' (')[0]})", fontsize=11)
    fig.tight_layout()
    save_figure(fig, path)
    out = [path]
    for name, fn in (("overlay", draw_overlay), ("grains", draw_grains), ("disks", draw_disks)):
        f, ax = plt.subplots(figsize=(7, 7))
        fn(ax, res)
        p = path.with_name(f"{path.stem}_{name}{path.suffix or '.png'}")
        save_figure(f, p)
        out.append(p)
    f, ax = plt.subplots(figsize=(7, 5))
    draw_gradation(ax, res, truth_gradation)
    p = path.with_name(f"{path.stem}_gradation{path.suffix or '.png'}")
    save_figure(f, p)
    out.append(p)
    return out
