"""The section and its truth: make_section (the four steps in order), the section window, and the hard
variants of issue #13 (cut by the frame, other backgrounds, scans) and dense mosaics."""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from asphalt_dem.errors import InputError
from asphalt_dem.phases import NAMES as _PHASE_NAMES

from .deposit import _surface_height, deposit, overlap_fraction
from .render import (
    _count_touching, _keep_largest_piece, _smooth_noise, paint_phases, rasterize, render
)
from .shapes import (
    AC16_DENSE, AGGREGATE, MAX_GRAINS, MORTAR, OUTSIDE, RAP, VOID, _check_gradation, _passing_at,
    _poly_area_centroid, expected_grain_count, rough_outline, sample_grains, visible_gradation,
    world_polygons
)


@dataclasses.dataclass
class Section:
    """A synthetic section and its truth.

    Attributes
    ----------
    image : (rows, cols, 3) uint8 RGB photo-like image
    labels : (rows, cols) uint8 phase ids (0 outside, 1 mortar, 2 virgin aggregate, 3 RAP, 4 void)
    grains : (rows, cols) int32 grain id, 0 = no grain; ids 1..n_grains, touching grains distinct
    grain_phase : (n_grains + 1,) uint8 phase of each grain id (index 0 unused, 0)
    pixel_mm, diameter_mm : pixel size and specimen diameter (for ``shape="rect"``: the width)
    center_px : (column, row) of the specimen centre in the image
    gradation : the input gradation used, sieve mm -> percent passing
    shape : "circle" or "rect"
    info : dict of diagnostics (packing overlap, inflation, timings, counts)
    """

    image: np.ndarray
    labels: np.ndarray
    grains: np.ndarray
    grain_phase: np.ndarray
    pixel_mm: float
    diameter_mm: float
    center_px: tuple
    gradation: dict
    shape: str = "circle"
    min_grain_mm: float = 2.36
    info: dict = dataclasses.field(default_factory=dict)

    @property
    def n_grains(self):
        return len(self.grain_phase) - 1

    def area_fractions(self):
        """Phase area fractions of the specimen (phase name -> fraction of the non-0 pixels)."""
        inside = self.labels > 0
        n = max(int(inside.sum()), 1)
        names = {k: _PHASE_NAMES[k] for k in (MORTAR, AGGREGATE, RAP, VOID)}
        return {name: float((self.labels == k).sum()) / n for k, name in names.items()}


# ------------------------------------------------------------------------------------- make_section

def _check_positive(name, v):
    try:
        v = float(v)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a number, got {v!r}", field=name, fix=f"give a number for {name}") from None
    if not (v > 0 and math.isfinite(v)):
        raise InputError(f"{name} must be > 0, got {v}", field=name, fix=f"give a positive {name}")
    return v


def _check_args(diameter_mm, pixel_mm, min_grain_mm, rap_pct, void_pct, contact_pct, shape, background, gradation,
                height_mm, aggregate_pct):
    """make_section's arguments checked (InputError naming the field and the fix) and the derived sizes:
    (D, p, dmin, rap_pct, void_pct, contact_pct, gradation, top size, H, aggregate area fraction)."""
    D = _check_positive("diameter_mm", diameter_mm)
    p = _check_positive("pixel_mm", pixel_mm)
    dmin = _check_positive("min_grain_mm", min_grain_mm)
    try:
        rap_pct, void_pct = float(rap_pct), float(void_pct)
    except (TypeError, ValueError):
        raise InputError("rap_pct and void_pct must be numbers", field="rap_pct/void_pct",
                         fix="give percentages 0-100") from None
    if not 0.0 <= rap_pct <= 100.0:
        raise InputError(f"rap_pct must be within 0-100, got {rap_pct}", field="rap_pct",
                         fix="give the RAP share of the coarse aggregate in percent, 0-100")
    if not 0.0 <= void_pct < 30.0:
        raise InputError(f"void_pct must be within 0-30, got {void_pct}", field="void_pct",
                         fix="give the air-void area in percent (typ. 2-8)")
    try:
        contact_pct = float(contact_pct)
    except (TypeError, ValueError):
        contact_pct = float("nan")
    if not 0.0 <= contact_pct <= 80.0:
        raise InputError(f"contact_pct must be within 0-80, got {contact_pct}", field="contact_pct",
                         fix="give the percent of grains drawn touching their neighbours, 0-80")
    if shape not in ("circle", "rect"):
        raise InputError(f"shape must be 'circle' or 'rect', got {shape!r}", field="shape",
                         fix="use circle (core) or rect (prism, slab)")
    if background not in ("light", "dark"):
        raise InputError(f"background must be 'light' or 'dark', got {background!r}", field="background",
                         fix="use light or dark")
    if dmin / p < 3.0:
        raise InputError(f"pixel_mm {p} is too coarse for grains of {dmin} mm (need >= 3 pixels across)",
                         field="pixel_mm", fix=f"use pixel_mm <= {dmin / 3:.3g} or a larger min_grain_mm")
    g = _check_gradation(gradation)
    top = min(s for s in g if g[s] >= 100.0)  # top size: the smallest sieve passing 100 %
    if dmin >= top:
        raise InputError(f"min_grain_mm {dmin} leaves no visible grains (top size {top} mm)",
                         field="min_grain_mm", fix="lower min_grain_mm")
    H = D if height_mm is None else _check_positive("height_mm", height_mm)
    if D / p > 20000 or H / p > 20000:
        raise InputError(f"image would be {D / p:.0f} px wide: too large", field="pixel_mm",
                         fix="use a larger pixel_mm (at most 20000 px across)")
    p_coarse = 100.0 - _passing_at(g, dmin)
    phi = min(0.84 * p_coarse / 100.0, 0.65) if aggregate_pct is None else float(aggregate_pct) / 100.0
    if not 0.05 <= phi <= 0.7:
        raise InputError(f"aggregate fraction {phi * 100:.0f} % is outside 5-70 %", field="aggregate_pct",
                         fix="give aggregate_pct within 5-70")
    if void_pct / 100.0 > 0.8 * (1.0 - phi):
        raise InputError(f"void_pct {void_pct} does not fit in the mortar ({(1 - phi) * 100:.0f} %)",
                         field="void_pct", fix="lower void_pct")
    return D, p, dmin, rap_pct, void_pct, contact_pct, g, top, H, phi


def _window(centres, d_eq, inflate, shapes, angles, g, dmin, shape, D, H, p, dmax, margin_px, representative):
    """The section window in the packing and the image frame: centre (mm), its gradation error, the image
    size, the centre in pixels, the mm origin of pixel (0, 0) and the inside mask."""
    sec_w, sec_h = (D, D) if shape == "circle" else (D, H)
    box_w = sec_w + 2.0 * dmax + 0.1 * sec_w
    # --- section window: inside the packing, a grain size away from the walls, the floor and the
    # loose top surface; with representative=True the most representative of a grid of windows
    top_y = _surface_height(centres, d_eq * inflate, box_w)
    y_lo, y_hi = dmax + 0.5 * sec_h, top_y - 0.5 * sec_h - dmax
    if y_hi < y_lo:
        y_lo = y_hi = max(dmax + 0.5 * sec_h, 0.5 * top_y)
    x_lo, x_hi = 0.5 * sec_w + 1.2 * dmax, box_w - 0.5 * sec_w - 1.2 * dmax
    if x_hi < x_lo:
        x_lo = x_hi = 0.5 * box_w
    if representative:
        xc, yc, window_err = _choose_window(world_polygons(d_eq, shapes, centres, angles), g, dmin, shape, sec_w,
                                            sec_h, (x_lo, x_hi), (y_lo, y_hi))
    else:
        xc, yc, window_err = 0.5 * (x_lo + x_hi), 0.5 * (y_lo + y_hi), None
    if shape == "circle":
        mpx = int(round(0.04 * D / p)) if margin_px is None else int(margin_px)
        cols = rows = int(math.ceil(D / p)) + 2 * mpx
    else:
        mpx = 0
        cols, rows = int(round(D / p)), int(round(H / p))
    ccol, crow = cols / 2.0, rows / 2.0
    origin = (xc - ccol * p, yc + crow * p)
    if shape == "circle":
        cgrid = (np.arange(cols) + 0.5 - ccol)
        rgrid = (np.arange(rows) + 0.5 - crow)
        inside = (cgrid[None, :] ** 2 + rgrid[:, None] ** 2) <= (0.5 * D / p) ** 2
    else:
        inside = np.ones((rows, cols), bool)
    return xc, yc, window_err, rows, cols, ccol, crow, origin, inside


def make_section(diameter_mm=100.0, pixel_mm=0.1, rap_pct=20.0, seed=0, gradation=None, void_pct=3.0,
                 lighting=True, noise=True, min_grain_mm=2.36, *, shape="circle", height_mm=None,
                 aggregate_pct=None, background="light", shake=True, margin_px=None, rough_edges=True,
                 representative=True, contact_pct=10.0):
    """A synthetic asphalt cross-section with its exact truth.

    Parameters
    ----------
    diameter_mm : specimen diameter (``shape="rect"``: the width of the full-frame slab)
    pixel_mm : pixel size in mm
    rap_pct : RAP share of the coarse (visible) aggregate area, 0-100
    seed : random seed; the same seed gives the identical section
    gradation : sieve mm -> percent passing by mass (default :data:`AC16_DENSE`)
    void_pct : air-void area, percent of the specimen area
    lighting, noise : add the uneven lighting / sensor noise
    min_grain_mm : grains finer than this stay in the mortar; coarser ones are drawn as grains
    shape : "circle" (a core section cut from the packing, outside = background) or "rect"
        (a prism / slab filling the whole frame, no 0 pixels)
    height_mm : height of the rect section (default: diameter_mm)
    aggregate_pct : coarse aggregate, percent of section area (default: 84 % aggregate volume times the
        coarse share of the gradation, ~55 % for AC-16 above 2.36 mm)
    background : "light" (white table) or "dark" (black cloth) outside the disc
    margin_px : background border around the disc (default 4 % of the diameter)
    rough_edges : chipped, rough grain outlines (inside the convex packing shape) instead of straight edges
    contact_pct : percent of the grains drawn filling their packing shell; two such neighbours touch
        (a shared contact face, as stone-on-stone contacts in a dense mix); 0 = all grains apart
    representative : cut the section where its gradation is closest to the input, among a grid of
        windows in the packing (like choosing a representative slice); False: the central window

    Returns
    -------
    Section
    """
    import time

    t_start = time.perf_counter()
    D, p, dmin, rap_pct, void_pct, contact_pct, g, top, H, phi = _check_args(
        diameter_mm, pixel_mm, min_grain_mm, rap_pct, void_pct, contact_pct, shape, background, gradation,
        height_mm, aggregate_pct)
    rng = np.random.default_rng(seed)

    # --- grains and packing: a box wider and taller than the section
    dmax = top
    sec_w, sec_h = (D, D) if shape == "circle" else (D, H)
    box_w = sec_w + 2.0 * dmax + 0.1 * sec_w
    fill_h = sec_h + 3.0 * dmax + 0.08 * sec_h
    packed_phi = 0.88  # area fraction of the packed (inflated) polygons in the section, measured: 0.87-0.90
    # contact grains are packed 4 % smaller than drawn (s_t = 1/1.04), so two such neighbours overlap
    # a little and share a contact face when drawn at their true size; the others get the shell s_o
    # that brings the mean to the target area fraction: p s_t² + (1 - p) s_o² = packed_phi / phi,
    # so all grains are drawn at about their sampled size (the gradation is kept)
    p_t, s_t = contact_pct / 100.0, 1.0 / 1.04
    s_mean2 = max(packed_phi / phi, 1.06 ** 2)
    s_o = math.sqrt(max((s_mean2 - p_t * s_t ** 2) / (1.0 - p_t), 1.06 ** 2)) if p_t < 1.0 else s_t
    n_est = expected_grain_count(g, dmin, phi * box_w * fill_h)
    if n_est > MAX_GRAINS:
        raise InputError(f"about {n_est:.0f} grains would have to be packed (limit {MAX_GRAINS})",
                         field="min_grain_mm", fix="raise min_grain_mm or make the section smaller")
    d_eq, shapes = sample_grains(rng, g, dmin, phi * box_w * fill_h)
    t0 = time.perf_counter()
    touch = rng.uniform(0, 100, len(d_eq)) < contact_pct
    inflate = np.where(touch, s_t, s_o)
    centres, angles, pinfo = deposit(rng, d_eq, shapes, box_w, inflate=inflate, shake=shake)
    t_pack = time.perf_counter() - t0

    xc, yc, window_err, rows, cols, ccol, crow, origin, inside = _window(
        centres, d_eq, inflate, shapes, angles, g, dmin, shape, D, H, p, dmax, margin_px, representative)
    n_inside = int(inside.sum())

    # --- grain contacts and the area-fraction correction. A share contact_pct of the grains fills
    # its packing shell (scale t, a little beyond the shell, so two such neighbours share a contact
    # face; the contested pixels go to one of them); the others are shrunk by a common k <= s/1.03,
    # set so the aggregate area fraction comes out at the target.
    rough = [rough_outline(rng, sh, d) for sh, d in zip(shapes, d_eq)] if rough_edges else shapes
    t_scale = 1.04 * s_t
    scale = np.where(touch, t_scale, 1.0)
    polys1 = world_polygons(d_eq, rough, centres, angles, scale)
    grains, overlap, present = rasterize(polys1, origin, p, rows, cols, inside)
    cnt1 = np.bincount(grains.ravel(), minlength=len(present) + 1)[1:].astype(float)
    is_t = touch[present - 1]
    a_t, a_o = cnt1[is_t].sum(), cnt1[~is_t].sum()
    need = phi * n_inside - a_t
    k = float(np.clip(math.sqrt(need / a_o), 0.8, s_o / 1.03)) if a_o > 0 and need > 0 else 0.8
    if abs(k - 1.0) > 1e-3:
        scale = np.where(touch, t_scale, k)
        polys = world_polygons(d_eq, rough, centres, angles, scale)
        grains, overlap, present = rasterize(polys, origin, p, rows, cols, inside)
    render_convex = world_polygons(d_eq, shapes, centres, angles, scale)
    # the digital outline can cut a grain's pixels into pieces: keep each grain's largest piece
    _keep_largest_piece(grains)
    # grain slivers cut by the outline, below 5 pixels, go to the mortar
    cnt = np.bincount(grains.ravel())
    small = np.nonzero(cnt[1:] < 5)[0] + 1
    if len(small):
        keep = np.ones(len(cnt), bool)
        keep[small] = False
        keep[0] = False
        lut = np.zeros(len(cnt), np.int32)
        lut[keep] = np.arange(1, keep.sum() + 1)
        grains = lut[grains]
        present = present[keep[1:]]
    n = int(grains.max())
    labels, grain_phase = paint_phases(rng, grains, inside, rap_pct, p, void_pct)

    # packing honesty: overlap of the inflated (packed) shapes, rasterized at the same pixel size
    shells = world_polygons(d_eq, shapes, centres, angles, inflate)
    shell_overlap = overlap_fraction([shells[i - 1] for i in present])
    t1 = time.perf_counter()
    image = render(rng, labels, grains, grain_phase, p, lighting=lighting, noise=noise, background=background)
    t_render = time.perf_counter() - t1
    # the packed shells of the grains in the section, mm from the specimen centre, y up
    shells_c = [sh - [xc, yc] for sh in (shells[i - 1] for i in present)]
    n_touching = _count_touching(grains)
    info = dict(pinfo, shells_mm=shells_c, grains_convex_mm=[render_convex[i - 1] - [xc, yc] for i in present],
                n_touching=n_touching, window_mm=(xc, yc), window_gradation_rms=window_err, n_dropped=len(d_eq), n_grains=n, shrink=k, target_aggregate_fraction=phi,
                grain_overlap_px=overlap, shell_overlap_fraction=shell_overlap,
                t_pack_s=t_pack, t_render_s=t_render, t_total_s=time.perf_counter() - t_start)
    return Section(image=image, labels=labels, grains=grains.astype(np.int32), grain_phase=grain_phase,
                   pixel_mm=p, diameter_mm=D, center_px=(ccol - 0.5, crow - 0.5), gradation=g, shape=shape,
                   min_grain_mm=dmin, info=info)


def _choose_window(polys, gradation, dmin, shape, sec_w, sec_h, xr, yr, nx=5, ny=7):
    """Centre (x, y) of the window whose grains best follow the input gradation, and its rms error.

    Each candidate window is scored on its grains as the section will show them: polygons clipped to
    the window (the circle as a 96-gon), sized by the equivalent diameter of the clipped area; the
    score is the rms of (percent passing - visible input gradation) over the visible sieves.
    """
    import cv2

    vis = visible_gradation(gradation, dmin)
    sieves = np.array([k for k in sorted(vis) if dmin < k and vis[k] < 100.0])
    want = np.array([vis[k] for k in sieves])
    cen = np.array([q.mean(0) for q in polys])
    ext = np.array([np.max(np.hypot(*(q - c).T)) for q, c in zip(polys, cen)])
    area0 = np.array([abs(_poly_area_centroid(q)[0]) for q in polys])
    t = np.linspace(0, 2 * np.pi, 96, endpoint=False)
    # a 96-gon of the same area as the circle
    r_eq = 0.5 * sec_w * math.sqrt(2 * np.pi / (96 * math.sin(2 * np.pi / 96)))
    unit = np.stack([np.cos(t), np.sin(t)], 1) * r_eq if shape == "circle" else \
        np.array([[-0.5 * sec_w, -0.5 * sec_h], [0.5 * sec_w, -0.5 * sec_h], [0.5 * sec_w, 0.5 * sec_h],
                  [-0.5 * sec_w, 0.5 * sec_h]])
    best = (np.inf, 0.5 * sum(xr), 0.5 * sum(yr))
    for x in np.linspace(xr[0], xr[1], nx if xr[1] > xr[0] else 1):
        for y in np.linspace(yr[0], yr[1], ny if yr[1] > yr[0] else 1):
            dx, dy = cen[:, 0] - x, cen[:, 1] - y
            if shape == "circle":
                dist = np.hypot(dx, dy) - 0.5 * sec_w
            else:
                dist = np.maximum(np.abs(dx) - 0.5 * sec_w, np.abs(dy) - 0.5 * sec_h)
            inner = dist < -ext
            edge = np.nonzero(np.abs(dist) <= ext)[0]
            a = np.where(inner, area0, 0.0)
            win = (unit + [x, y]).astype(np.float32)
            for i in edge:
                ai, _ = cv2.intersectConvexConvex(polys[i].astype(np.float32), win)
                a[i] = max(float(ai), 0.0)
            m = a > 0
            tot = a[m].sum()
            if tot <= 0 or len(sieves) == 0:
                continue
            d = np.sqrt(4.0 * a[m] / np.pi)
            got = 100.0 * (a[m, None] * (d[:, None] < sieves[None, :])).sum(0) / tot
            err = float(np.sqrt(np.mean((got - want) ** 2)))
            if err < best[0]:
                best = (err, float(x), float(y))
    return best[1], best[2], (best[0] if np.isfinite(best[0]) else None)


# ------------------------------------------------------------------------------------ hard cases
# Photos as users bring them: the disc run out of the frame, black or uneven backgrounds, processed
# grey (inverted) scans, and dense packings. Each returns a new Section whose truth is exact.

def _compact(sec, image, labels, grains, center_px, **info):
    """A Section with grain ids renumbered 1..n over the grains still in the frame."""
    present = np.unique(grains)
    present = present[present > 0]
    lut = np.zeros(int(grains.max(initial=0)) + 1, np.int32)
    lut[present] = np.arange(1, present.size + 1, dtype=np.int32)
    gp = np.zeros(present.size + 1, np.uint8)
    gp[1:] = sec.grain_phase[present]
    return dataclasses.replace(sec, image=image, labels=labels, grains=lut[grains], grain_phase=gp,
                               center_px=center_px, info=dict(sec.info, **info, n_grains=int(present.size),
                                                              n_touching=_count_touching(lut[grains])))


def cut_by_frame(sec, visible=0.8, side="top"):
    """The section with its disc run out of the image frame on one side (``top``, ``bottom``, ``left``,
    ``right``) so that the share ``visible`` of the disc's area stays in the image."""
    if not 0.3 <= visible <= 1.0:
        raise InputError(f"visible must be within 0.3-1, got {visible}", field="visible", fix="give 0.3-1")
    k = {"top": 0, "right": 1, "bottom": 2, "left": 3}.get(side)  # np.rot90(a, k) brings that side to the top
    if k is None:
        raise InputError(f"unknown side {side!r}", field="side", fix="use top, bottom, left or right")
    # rotate so the side to cut is the top, cut rows, rotate back
    rot = lambda a, t: np.ascontiguousarray(np.rot90(a, t))  # noqa: E731
    img, lab, g = rot(sec.image, k), rot(sec.labels, k), rot(sec.grains, k)
    area = np.cumsum((lab > 0).sum(axis=1))
    n = int(np.searchsorted(area, (1.0 - visible) * area[-1]))
    img, lab, g = img[n:], lab[n:], g[n:]
    cx, cy = sec.center_px
    c = (cx, cy - n) if k == 0 else ((cx - n, cy) if k == 3 else (cx, cy))  # rows/columns cut before the centre
    out = [rot(a, -k) for a in (img, lab, g)]
    return _compact(sec, out[0], out[1], out[2], c, cut_side=side, visible_fraction=float((out[1] > 0).sum())
                    / float((sec.labels > 0).sum()))


def with_background(sec, kind="black", seed=0):
    """The section photo with another background outside the specimen: ``black`` (0, as a processed
    scan), ``dark`` (black cloth, a little texture) or ``uneven`` (a light table under a strong
    lighting gradient and a soft shadow falling across it)."""
    import cv2

    rng = np.random.default_rng(seed + 77)
    img = sec.image.astype(np.float32).copy()
    out = sec.labels == OUTSIDE
    rows, cols = out.shape
    if kind == "black":
        val = np.zeros((rows, cols), np.float32)
    elif kind == "dark":
        val = 14.0 + 3.0 * _smooth_noise(rng, (rows, cols), 3.0)
    elif kind == "uneven":
        yy = (np.arange(rows, dtype=np.float32) / rows)[:, None]
        xx = (np.arange(cols, dtype=np.float32) / cols)[None, :]
        th = rng.uniform(0, 2 * np.pi)
        grad = 0.55 + 0.45 * (0.5 + 0.5 * (np.cos(th) * (xx - 0.5) + np.sin(th) * (yy - 0.5)) * 2)
        sx, sy = rng.uniform(0.1, 0.9, 2)
        shadow = 1.0 - 0.35 * np.exp(-(((xx - sx) / 0.25) ** 2 + ((yy - sy) / 0.12) ** 2))
        val = 235.0 * grad * shadow + 2.0 * _smooth_noise(rng, (rows, cols), 2.0)
    else:
        raise InputError(f"unknown background {kind!r}", field="kind", fix="use black, dark or uneven")
    val = cv2.GaussianBlur(val.astype(np.float32), (0, 0), 0.7)
    if img.ndim == 3:
        img[out] = np.clip(val[out], 0, 255)[:, None]
    else:
        img[out] = np.clip(val[out], 0, 255)
    return dataclasses.replace(sec, image=np.clip(img + 0.5, 0, 255).astype(np.uint8),
                               info=dict(sec.info, background=kind))


def scan_like(sec, invert=True, seed=0, black_outside=True, gamma=0.8, noise=4.0):
    """A processed grey scan of the section: luminance, inverted (``invert``: dark aggregates on bright
    mortar, voids bright), contrast stretched between the 1st and 99th percentile inside the specimen
    with a gamma, a little extra noise, and the outside set to black. Returns a Section with a
    (rows, cols) uint8 image."""
    rng = np.random.default_rng(seed + 99)
    img = sec.image.astype(np.float32)
    g = 0.299 * img[..., 0] + 0.587 * img[..., 1] + 0.114 * img[..., 2] if img.ndim == 3 else img
    if invert:
        g = 255.0 - g
    inside = sec.labels > 0
    lo, hi = np.percentile(g[inside], [1, 99])
    g = np.clip((g - lo) / max(hi - lo, 1.0), 0, 1) ** gamma * 255.0
    g += rng.standard_normal(g.shape).astype(np.float32) * noise
    if black_outside:
        g[~inside] = 0.0
    return dataclasses.replace(sec, image=np.clip(g + 0.5, 0, 255).astype(np.uint8),
                               info=dict(sec.info, scan=("inverted " if invert else "") + "grey scan"))


def make_mosaic(diameter_mm=60.0, pixel_mm=0.1, coverage=0.87, seed=0, grain_mm=4.0, contact=0.25,
                rap_pct=0.0, void_pct=0.0, shape="circle", lighting=True, noise=True, background="light"):
    """A dense packing (``coverage`` of the section is aggregate, up to 0.95): a Voronoi mosaic of
    random seeds (spacing ``grain_mm``), each cell a grain, with a mortar gap of one common width
    (set by bisection to reach the coverage, varied ±40 % by smooth noise) along the cell edges except
    on a share ``contact`` of the neighbour pairs, which touch along their shared edge. Rendered by
    :func:`render`. ``shape`` 'circle' (a core on a background) or 'rect' (filling the frame)."""
    import cv2

    D = _check_positive("diameter_mm", diameter_mm)
    p = _check_positive("pixel_mm", pixel_mm)
    if not 0.3 <= coverage <= 0.95:
        raise InputError(f"coverage must be within 0.3-0.95, got {coverage}", field="coverage",
                         fix="give the aggregate area fraction, 0.3-0.95")
    rng = np.random.default_rng(seed)
    mpx = int(round(0.04 * D / p)) if shape == "circle" else 0
    rows = cols = int(math.ceil(D / p)) + 2 * mpx
    if shape == "circle":
        cgrid = np.arange(cols) + 0.5 - cols / 2.0
        inside = (cgrid[None, :] ** 2 + cgrid[:, None] ** 2) <= (0.5 * D / p) ** 2
    else:
        inside = np.ones((rows, cols), bool)
    # seeds: dart throwing with a spacing drawn per seed (0.6-1.4 x grain_mm)
    s_px = grain_mm / p
    n_try = int(4 * rows * cols / s_px ** 2) + 50
    pts = rng.uniform(0, [cols, rows], (n_try, 2))
    rad = s_px * rng.uniform(0.3, 0.7, n_try)
    keep = []
    for i in range(n_try):
        if all(np.hypot(*(pts[i] - pts[j])) >= rad[i] + rad[j] for j in keep[-400:]):
            keep.append(i)
    pts = pts[keep]
    src = np.full((rows, cols), 255, np.uint8)
    xy = np.clip(np.rint(pts).astype(int), 0, [cols - 1, rows - 1])
    src[xy[:, 1], xy[:, 0]] = 0
    _, cell = cv2.distanceTransformWithLabels(src, cv2.DIST_L2, 5, labelType=cv2.DIST_LABEL_CCOMP)
    cell = cell.astype(np.int32)
    cell[~inside] = 0
    # cell edges: pixels with a 4-neighbour of another cell; their pair id; touching pairs
    a = np.concatenate([cell[:, :-1].ravel(), cell[:-1, :].ravel()])
    b = np.concatenate([cell[:, 1:].ravel(), cell[1:, :].ravel()])
    m = (a != b) & (a > 0) & (b > 0)
    ncell = int(cell.max())
    pair = np.unique(np.minimum(a[m], b[m]).astype(np.int64) * (ncell + 1) + np.maximum(a[m], b[m]))
    touch = set(pair[rng.random(pair.size) < contact].tolist())
    edge = np.zeros((rows, cols), bool)
    touch_px = np.zeros((rows, cols), bool)
    for sl_a, sl_b in ((np.s_[:, :-1], np.s_[:, 1:]), (np.s_[:-1, :], np.s_[1:, :])):
        A, B = cell[sl_a], cell[sl_b]
        mm = (A != B) & (A > 0) & (B > 0)
        key = np.minimum(A, B).astype(np.int64) * (ncell + 1) + np.maximum(A, B)
        t = mm & np.isin(key, list(touch)) if touch else np.zeros_like(mm)
        for sl in (sl_a, sl_b):
            edge[sl] |= mm & ~t
            touch_px[sl] |= t
    dist = cv2.distanceTransform(np.where(edge, 0, 255).astype(np.uint8), cv2.DIST_L2, 5)
    var = 1.0 + 0.4 * np.clip(_smooth_noise(rng, (rows, cols), 0.8 / p), -1.5, 1.5)
    # pixels nearer a touching contact than a gap edge stay grain (the contact runs through)
    dt = cv2.distanceTransform(np.where(touch_px, 0, 255).astype(np.uint8), cv2.DIST_L2, 5)
    n_in = int(inside.sum())
    lo, hi = 0.0, 0.5 * s_px
    for _ in range(30):
        w = 0.5 * (lo + hi)
        gap = (dist < w * var) & (dist <= dt + 0.5)
        cov = float(np.count_nonzero(inside & ~gap)) / n_in
        if abs(cov - coverage) < 0.002:
            break
        lo, hi = (w, hi) if cov > coverage else (lo, w)
    grains = np.where(inside & ~gap, cell, 0).astype(np.int32)
    _keep_largest_piece(grains)
    cnt = np.bincount(grains.ravel())
    small = cnt < max(5, int(0.5 / p ** 2))
    small[0] = False
    grains[small[grains]] = 0
    present = np.flatnonzero(np.bincount(grains.ravel()) > 0)
    present = present[present > 0]
    lut = np.zeros(int(grains.max()) + 1, np.int32)
    lut[present] = np.arange(1, present.size + 1)
    grains = lut[grains]
    n = int(present.size)
    labels, gp = paint_phases(rng, grains, inside, rap_pct, p, void_pct)  # (no voids: no random draw)
    image = render(rng, labels, grains, gp, p, lighting=lighting, noise=noise, background=background)
    c = ((cols - 1) / 2.0, (rows - 1) / 2.0)
    info = dict(n_grains=n, n_touching=_count_touching(grains), coverage=float(np.count_nonzero(grains) / n_in),
                gap_px=float(2 * w), contact=contact)
    return Section(image=image, labels=labels, grains=grains, grain_phase=gp, pixel_mm=p, diameter_mm=D,
                   center_px=c, gradation=AC16_DENSE, shape=shape, min_grain_mm=0.0, info=info)
