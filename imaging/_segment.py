"""Segmentation of a section photo into mortar (1), virgin aggregate (2), RAP aggregate (3), voids (4).

Steps (each a function below; sizes in millimetres, converted with the pixel size):

1. **Grey level and tone.** Luminance in [0, 1]. ``aggregate_tone='dark'`` (processed or inverted
   images) inverts it so that stones are always the bright phase; ``'auto'`` decides by which side of
   an Otsu split is the *matrix*: the mortar is one connected phase that holds nearly all its pixels
   in one component, while the aggregates are many separate pieces.
2. **Flatten the lighting.** Uneven lighting multiplies the image by a smooth field, so the log grey
   level is fitted with a quadratic surface over the specimen (least squares on a sample of pixels),
   first over all pixels, then over the mortar pixels only (the mortar is everywhere and one tone), and
   subtracted. The result is scaled so the mortar mode is 1.
3. **Denoise** with a 3×3 median.
4. **Classify** by thresholds relative to the mortar level ``m`` (= 1). Stone seeds lie above
   ``1 + seed_frac (t - 1)`` with ``t`` the Otsu split of mortar and stone; each seed region then
   grows (breadth-first, at most ``grow_mm``) into the connected pixels above its *own* edge level,
   ``edge_frac`` of the way from the mortar to its median tone, and drops its pixels below it: bright
   and dull stones both get unbiased areas. Where two grown stones meet, a one-pixel cut keeps them
   apart. Voids: cores below ``void_ratio``, grown two pixels into the blurred edge (below the
   void/mortar midpoint).
5. **Clean up** with morphology in mm: an opening of ``open_mm`` removes sand specks from the stone
   mask, holes in stones smaller than ``hole_mm2`` are filled, stone pieces under ``min_stone_mm2``
   are dropped unless cut by the outline. Stones darker than the mortar (off-tone) are large compact
   dark regions clearly darker than the mortar just around them (:func:`_off_tone_stones`), dull stones a little
   lighter than it that the seeds missed the same way on ``1 / g`` (:func:`_dull_stones`); every stone edge is put at the
   half-way level of its local ramp (:func:`_local_edges`); sand grains stuck to a stone's outline,
   of their own tone, go back to the mortar (:func:`_drop_sand_bumps`).
6. **Split** touching stones (:func:`imaging._grains.split_by_tone`: distance-transform saddles, and a
   colour jump across the contact).
7. **RAP.** A grain is RAP if at least ``ring_dark_fraction`` of the ring ``ring_mm`` wide just outside
   it (void rims excluded) is darker than ``dip_ratio`` × the local mortar level (the median of a ring
   further out): the dark aged-binder rim. With ``rap_mask`` a grain is RAP when half of it lies in
   the mask. A RAP grain then takes in its film (pixels below ``film_ratio`` × the local mortar and the
   blurred edge, within ``film_max_mm``), because the RAP aggregate includes its film.
8. The outline's last ``edge_band_px`` pixels (a mix of specimen and background) take the phase of
   their inner neighbours.
"""
from __future__ import annotations

import numbers
from dataclasses import dataclass, asdict

import cv2

import numpy as np

from asphalt_dem.errors import InputError
from asphalt_dem.jit import njit

from ._io import to_grey

TONES = ("auto", "light", "dark")


#: the pixel size (mm) at which off_tone_isolated_step was set (the realistic photos' 0.125 mm/px)
ISOLATED_STEP_REF_MM = 0.125

@dataclass
class SegmentParams:
    void_ratio: float = 0.38      # void core: below this fraction of the mortar level
    film_ratio: float = 0.8       # binder film: below this fraction of the local mortar level
    open_mm: float = 0.15         # opening radius for the stone mask
    hole_mm2: float = 4.0         # holes in stones below this area are filled
    min_stone_mm2: float = 1.5    # stone pieces below this area are mortar (sand), unless cut by the outline
    min_void_mm2: float = 0.03    # void pieces below this area are mortar
    ring_mm: float = 0.25         # ring outside a stone tested for binder film
    dip_ratio: float = 0.8        # a ring pixel is dark below this fraction of the local mortar level
    ring_dark_fraction: float = 0.15  # a grain is RAP if this share of its ring is dark
    film_max_mm: float = 1.0      # film farther than this from its stone is not taken in
    edge_px: float = 1.5          # blurred stone/film edge: pixels this close to the stone join the grain
    median_px: int = 3
    edge_band_px: int = 2         # outline band classified from its inner neighbours
    refine_edges: bool = True     # per-stone edge threshold between the stone and mortar tones
    edge_frac: float = 0.45       # ... at this fraction of the way from mortar to stone
    tone_split: bool = True       # touching stones of different tone are separate grains
    neck_ratio: float = 0.75      # saddle / smaller peak above which two same-tone pieces are one stone
    edge_cut: float = 0.33        # colour gradient (mortar units / px) cutting stones for the split; 0 off
    tone_z: float = 5.0           # ... when the colour jumps across their contact by this many standard errors
    seed_frac: float = 0.6        # stone seeds above 1 + seed_frac * (Otsu split - 1)
    grow_mm: float = 1.0          # a stone grows at most this far into pixels above its own threshold
    separation: str = "auto"      # touching stones: 'concavity' (contacts where the mask is notched), 'neck', or
    #                               'auto': concavity when stones cover > 70 % of the specimen, else neck
    concavity: float = 0.6        # ... notch level of a contact (imaging._grains.CONCAVITY for masks: 0.55)
    dark_voids: bool = True       # dark-aggregate images: near-black holes ringed by mortar are voids (a scan's voids
    #                               are dark however the aggregates are shown), not the brightest "stones"
    dark_void_ratio: float = 0.15  # ... below this fraction of the mortar's raw grey level
    dark_void_tone: bool = True   # ... as black as the round holes (a lighter black piece is a stone clipped to black)
    dark_void_shape: float = 0.9   # ... a black piece that does not fill its moment ellipse to this IoU (a hole is
    #                                an ellipse, a stone a polygon) and is larger than 2 x the 75th percentile of
    #                                the hole-shaped pieces is a stone as black as the holes (0: off)
    off_tone: bool = True         # stones on the other side of the mortar tone (a black basalt in a photo,
    #                               a white quartzite in a dark-aggregate scan) are found as large compact regions
    off_tone_ratio: float = 0.8   # ... below this fraction of the mortar level (stones-bright scale)
    off_tone_mm2: float = 3.0     # ... of at least this area after an opening of off_tone_open_mm
    off_tone_open_mm: float = 0.35
    off_tone_median_mm: float = 0.6  # ... found on the grey level after a median of this width (3 or 5 px; 0: none)
    off_tone_halo_px: float = 5.0  # ... at least half of it farther than this from the stones (a sharpening halo
    #                                is a band along them); 0 off
    off_tone_regrow_mm: float = 0.25  # ... the opening's dilation replaced by a regrowth into the dark pixels, at
    #                                  most its radius + this far (corners come back); 0: the plain opening
    off_tone_contrast: float = 0.72  # ... a region whose median is above this share of the mortar's just outside
    #                                  it is a darker patch of the mortar, not a stone (medians compared, no step
    #                                  test: an isolated black stone at 0.74-0.77 of the mortar is lost too); 0 off
    off_tone_isolated_contrast: float = 0.78  # ... but a region ringed by mortar (at most off_tone_isolated_share
    #                                  of its outline within 3 px of a stone) is a stone up to this share
    #                                  (the dark mortar patches lie between stones); <= off_tone_contrast: off
    off_tone_isolated_share: float = 0.15
    off_tone_isolated_step: float = 0.15  # ... and has a step edge (mean gradient at its outline / contrast; 0 off)
    off_tone_local_edge: object = True  # ... their edges re-decided like the others' (local_edge), on the
    #                                  grey level (True) or its 3x3 median ('median'); False: kept as found
    sand_bump_mm: float = 0.6     # sand grains stuck to a stone — bumps that an opening of this radius (the largest
    #                               sand grain's) takes off, still there after an erosion by sand_bump_width_mm
    #                               (at least 1 px), of their own tone — are mortar (_drop_sand_bumps); 0 off
    sand_bump_width_mm: float = 0.25  # (2 px at 0.125 mm/px, 1 px from 0.167 mm/px: both in mm, the step acts at
    #                                  every pixel size where the opening's radius is at least 1.5 px)
    sand_bump_tone: float = 0.3   # ... their median differs from the stone's by this share of its contrast to the mortar
    dull_ratio: float = 1.25      # dull stones (a little lighter than the mortar) whose textured pixels the seeds
    #                               catch only in pieces: regions above this x the mortar level, not within
    #                               dull_gap_px of a stone found, that hold a disc of dull_open_mm (a sand grain's
    #                               radius is at most 0.6 mm), measure dull_mm2 and whose median is at least
    #                               dull_contrast x the mortar's just outside (imaging._segment._dull_stones); 0 off
    dull_open_mm: float = 0.5
    dull_mm2: float = 3.0
    dull_contrast: float = 1.15
    dull_gap_px: float = 2.0
    dull_ref_split: float = 1.65  # ... dull_ratio and dull_contrast hold where the stone/mortar Otsu split t is at most
    #                               this; on an image of more contrast (a gamma, a steeper tone curve) both are
    #                               raised to the power log t / log dull_ref_split (0: never)
    off_tone_min_level: float = 0.3  # ... whose median is above this (darker regions are voids), unless the
    #                                  image's voids are dark on the other side (a scan: dark_voids found)
    local_edge: bool = True       # each stone edge pixel re-decided at the half-way level of its *local* ramp:
    #                               stone and mortar levels averaged near it (imaging._segment._local_edges)
    local_edge_sigma_px: float = 2.0  # ... Gaussian window of the local levels (px: the blur is an optics scale)
    local_edge_band_px: float = 1.5   # ... pixels this close to the stone edge (either side) are re-decided
    local_edge_conf_px: tuple = (2.0, 4.0)  # ... levels from stone / mortar pixels this far (px) from the edge
    void_in_stone: float = 0.5    # a "void" piece at least this share of whose rim is stone, and lighter than the
    #                               image's typical void, is a dark part of that stone (a basalt's texture dips
    #                               below the void level); 0 off. Not where the voids are a scan's black holes
    size_prior: object = "auto"   # dense packings: split merged-looking pieces by the typical stone area
    #                               (imaging._dense); 'auto': where the stones cover >= 83 %, True, False

    def __post_init__(self):
        _validate_params(self)


#: (low, high) bounds of the numeric SegmentParams fields, both inclusive; None: unbounded. Shares and
#: ratios of the mortar level lie in [0, 1] (0 turns the off-able steps off), lengths and areas >= 0
_BOUNDS = {
    "void_ratio": (1e-6, 1.0), "film_ratio": (1e-6, 1.0), "dip_ratio": (1e-6, 1.0), "ring_dark_fraction": (0.0, 1.0),
    "edge_frac": (1e-6, 1.0), "seed_frac": (0.0, 1.0), "neck_ratio": (1e-6, 1.0), "dark_void_ratio": (1e-6, 1.0),
    "dark_void_shape": (0.0, 1.0), "off_tone_ratio": (1e-6, 1.0), "off_tone_contrast": (0.0, 1.0),
    "off_tone_isolated_contrast": (0.0, 1.0), "off_tone_isolated_share": (0.0, 1.0), "off_tone_min_level": (0.0, 1.0),
    "void_in_stone": (0.0, 1.0), "concavity": (0.0, None), "edge_cut": (0.0, None), "tone_z": (0.0, None),
    "sand_bump_tone": (0.0, None), "off_tone_isolated_step": (0.0, None), "off_tone_halo_px": (0.0, None),
    "dull_contrast": (1.0, None), "dull_ref_split": (0.0, None),
}
_NON_NEGATIVE = ("open_mm", "hole_mm2", "min_stone_mm2", "min_void_mm2", "ring_mm", "film_max_mm", "edge_px",
                 "grow_mm", "off_tone_mm2", "off_tone_open_mm", "off_tone_median_mm", "off_tone_regrow_mm",
                 "sand_bump_mm", "sand_bump_width_mm", "local_edge_sigma_px", "local_edge_band_px", "dull_open_mm",
                 "dull_mm2", "dull_gap_px")


def _validate_params(p):
    """InputError naming the SegmentParams field and its allowed values (checked when one is made)."""
    def bad(name, why, fix):
        raise InputError(f"SegmentParams.{name} = {getattr(p, name)!r}: {why}", field=f"SegmentParams.{name}", fix=fix)

    for name, (lo, hi) in _BOUNDS.items():
        v = getattr(p, name)
        if isinstance(v, bool) or not isinstance(v, numbers.Real) or not np.isfinite(v):
            bad(name, "not a finite number", "give a number")
        if (lo is not None and v < lo) or (hi is not None and v > hi):
            bad(name, "out of range", f"give a value in [{lo:g}, {'inf' if hi is None else f'{hi:g}'}]")
    for name in _NON_NEGATIVE:
        v = getattr(p, name)
        if isinstance(v, bool) or not isinstance(v, numbers.Real) or not np.isfinite(v) or v < 0:
            bad(name, "not a length/area >= 0", "give a finite number >= 0 (0 turns the step off where it can be)")
    for name in ("median_px", "edge_band_px"):
        v = getattr(p, name)
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 0:
            bad(name, "not a pixel count", "give an integer >= 0")
    if not (p.dull_ratio == 0 or (np.isfinite(p.dull_ratio) and 1.0 < p.dull_ratio <= 10.0)):
        bad("dull_ratio", "a dull stone is a little lighter than the mortar", "give 0 (off) or a ratio in (1, 10]")
    if not p.local_edge_sigma_px > 0:
        bad("local_edge_sigma_px", "the local edge's smoothing must be positive", "give a value > 0 (e.g. 1.0)")
    if p.separation not in ("auto", "concavity", "neck"):
        bad("separation", "unknown method", "use auto, concavity or neck")
    if not (p.size_prior == "auto" or isinstance(p.size_prior, bool)):
        bad("size_prior", "not auto, True or False", "use 'auto', True or False")
    if not (p.off_tone_local_edge == "median" or isinstance(p.off_tone_local_edge, bool)):
        bad("off_tone_local_edge", "not True, False or 'median'", "use True, False or 'median'")
    for name in ("refine_edges", "tone_split", "dark_voids", "dark_void_tone", "off_tone", "local_edge"):
        if not isinstance(getattr(p, name), (bool, np.bool_)):
            bad(name, "not a bool", "use True or False")
    c = p.local_edge_conf_px
    if (not isinstance(c, (tuple, list)) or len(c) != 2
            or not all(isinstance(x, numbers.Real) and not isinstance(x, bool) and np.isfinite(x) for x in c)
            or not 0 <= c[0] < c[1]):
        bad("local_edge_conf_px", "not a (near, far) pair 0 <= near < far", "give e.g. (2.0, 4.0)")


@njit()
def _label_hist_median(values, labels, n, lo, hi, bins):
    """Median of ``values`` per label 1..n from a histogram of ``bins`` bins over [lo, hi] (NaN if empty)."""
    hist = np.zeros((n + 1, bins), np.int32)
    scale = bins / (hi - lo)
    v = values.ravel()
    lab = labels.ravel()
    for i in range(v.size):
        k = lab[i]
        if k <= 0:
            continue
        b = int((v[i] - lo) * scale)
        b = min(max(b, 0), bins - 1)
        hist[k, b] += 1
    out = np.full(n + 1, np.nan)
    for k in range(1, n + 1):
        tot = 0
        for b in range(bins):
            tot += hist[k, b]
        if tot == 0:
            continue
        half = 0.5 * tot
        acc = 0
        for b in range(bins):
            if acc + hist[k, b] >= half:
                # linear interpolation inside the bin
                frac = (half - acc) / hist[k, b]
                out[k] = lo + (b + frac) / scale
                break
            acc += hist[k, b]
    return out


@njit()
def _flood_thresholds(labels, g, thr, allowed, max_steps):
    """Region growing: every labelled region takes in the connected pixels brighter than its own
    threshold ``thr[label]``, at most ``max_steps`` 8-neighbour steps from where it was; pixels of a
    region below its threshold are dropped. Breadth-first, one pass over the pixels."""
    rows, cols = labels.shape
    out = labels.copy()
    step = np.zeros((rows, cols), np.int32)
    qr = np.empty(rows * cols, np.int32)
    qc = np.empty(rows * cols, np.int32)
    head = 0
    tail = 0
    for r in range(rows):
        for c in range(cols):
            if labels[r, c] > 0:
                qr[tail] = r
                qc[tail] = c
                tail += 1
    while head < tail:
        r = qr[head]
        c = qc[head]
        head += 1
        k = out[r, c]
        s = step[r, c]
        if s >= max_steps:
            continue
        for dr in range(-1, 2):
            rr = r + dr
            if rr < 0 or rr >= rows:
                continue
            for dc in range(-1, 2):
                cc = c + dc
                if cc < 0 or cc >= cols or out[rr, cc] != 0 or allowed[rr, cc] == 0:
                    continue
                if g[rr, cc] > thr[k]:
                    out[rr, cc] = k
                    step[rr, cc] = s + 1
                    qr[tail] = rr
                    qc[tail] = cc
                    tail += 1
    for r in range(rows):
        for c in range(cols):
            k = out[r, c]
            if k > 0 and g[r, c] <= thr[k]:
                out[r, c] = 0
    return out


def label_medians(values, labels, n, lo, hi, bins=512):
    """Per-label medians (index 0 unused) to a resolution of (hi - lo) / bins."""
    return _label_hist_median(np.ascontiguousarray(values, np.float32), np.ascontiguousarray(labels, np.int32),
                              int(n), float(lo), float(hi), int(bins))


def nearest_label(labels):
    """Euclidean distance (px) of every pixel to the nearest labelled pixel, and that pixel's label."""
    src = (labels == 0).astype(np.uint8)
    dist, idx = cv2.distanceTransformWithLabels(src, cv2.DIST_L2, 5, labelType=cv2.DIST_LABEL_PIXEL)
    # DIST_LABEL_PIXEL numbers the zero pixels of src (the labelled pixels) 1..N in scan order
    zr = labels.ravel()[src.ravel() == 0]
    lut = np.zeros(zr.size + 1, np.int32)
    lut[1:] = zr
    return dist, lut[idx]


def _poly_terms(x, y):
    return np.stack([np.ones_like(x), x, y, x * x, x * y, y * y], axis=-1)


def fit_lighting(logg, sel, rng=None, n_sample=40000):
    """Quadratic surface fitted to ``logg`` at the pixels ``sel`` (bool). Returns the surface (rows, cols)."""
    rows, cols = logg.shape
    rr, cc = np.nonzero(sel)
    if rr.size < 50:
        return np.zeros_like(logg)
    if rr.size > n_sample:
        rng = np.random.default_rng(0) if rng is None else rng
        k = rng.choice(rr.size, n_sample, replace=False)
        rr, cc = rr[k], cc[k]
    s = 2.0 / max(rows, cols)
    A = _poly_terms(cc * s - 1.0, rr * s - 1.0)
    coef, *_ = np.linalg.lstsq(A, logg[rr, cc].astype(np.float64), rcond=None)
    c = coef.astype(np.float32)
    # the surface is smooth: evaluate on a grid 4x coarser and interpolate (bilinear error ~1e-6)
    f = 4 if min(rows, cols) >= 64 else 1
    ys = ((np.arange(0, rows + f, f, dtype=np.float32)) * s - 1.0)[:, None]
    xs = ((np.arange(0, cols + f, f, dtype=np.float32)) * s - 1.0)[None, :]
    small = (c[0] + c[1] * xs + c[2] * ys + c[3] * xs * xs + c[4] * xs * ys + c[5] * ys * ys).astype(np.float32)
    if f == 1:
        return small[:rows, :cols]
    # pixel (r, c) lies at small-grid coordinate (r / f, c / f): an affine warp does exactly that
    M = np.array([[1.0 / f, 0, 0], [0, 1.0 / f, 0]], np.float64)
    return cv2.warpAffine(small, M, (cols, rows), flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
                          borderMode=cv2.BORDER_REPLICATE)


def _otsu(values, bins=256):
    lo, hi = float(values.min()), float(values.max())
    if hi <= lo:
        return lo
    h, e = np.histogram(values, bins=bins, range=(lo, hi))
    h = h.astype(np.float64)
    c = 0.5 * (e[1:] + e[:-1])
    w0 = np.cumsum(h)
    w1 = w0[-1] - w0
    m0 = np.cumsum(h * c)
    mu0 = m0 / np.maximum(w0, 1e-12)
    mu1 = (m0[-1] - m0) / np.maximum(w1, 1e-12)
    between = w0 * w1 * (mu0 - mu1) ** 2
    return float(e[1 + int(np.argmax(between[:-1]))])


def _mode(values, bins=200):
    h, e = np.histogram(values, bins=bins)
    h = np.convolve(h, np.ones(5) / 5, mode="same")
    k = int(np.argmax(h))
    return float(0.5 * (e[k] + e[k + 1]))


def _disk(r_px):
    k = max(1, int(round(r_px)))
    return cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * k + 1, 2 * k + 1))


def matrix_share(mask):
    """Share of a binary phase's pixels in its largest 8-connected component."""
    m = mask.astype(np.uint8)
    n, _, stats, _ = cv2.connectedComponentsWithStats(m, connectivity=8)
    if n <= 1:
        return 0.0
    a = stats[1:, cv2.CC_STAT_AREA]
    return float(a.max() / a.sum())


def decide_tone(grey, mask):
    """'light' if the aggregates are the bright phase, 'dark' otherwise (see module docstring)."""
    f = int(np.ceil(max(grey.shape) / 1200))
    if f > 1:  # a decision, not a map: a reduced image is enough
        grey, mask = grey[::f, ::f], mask[::f, ::f]
    t = _otsu(grey[mask])
    bright = (grey > t) & mask
    dark = (grey <= t) & mask
    return "light" if matrix_share(dark) >= matrix_share(bright) else "dark"


def _remove_small(mask, min_px, edge_of=None, min_edge_frac=0.25):
    """Drop 8-connected pieces below ``min_px``; pieces touching the edge of ``edge_of`` (a grain cut by
    a core's outline) need only 5 px, pieces cut by the image frame ``min_edge_frac`` of ``min_px``."""
    n, lab, stats, _ = cv2.connectedComponentsWithStats(mask.astype(np.uint8), connectivity=8)
    area = stats[:, cv2.CC_STAT_AREA]
    keep = area >= min_px
    if edge_of is not None:
        rim = edge_of & ~(cv2.erode(edge_of.astype(np.uint8), np.ones((3, 3), np.uint8),
                                     borderType=cv2.BORDER_CONSTANT, borderValue=0) > 0)
        at_edge = np.zeros(n, bool)
        at_edge[np.unique(lab[rim & mask])] = True
        # cut by the image frame (a slab photo): sand specks are cut there as often as stones, so a piece
        # needs min_edge_frac of the size; cut by a core's outline: 5 px (a sliver of a stone)
        frame = np.zeros(mask.shape, bool)
        frame[0, :] = frame[-1, :] = frame[:, 0] = frame[:, -1] = True
        at_frame = np.zeros(n, bool)
        at_frame[np.unique(lab[frame & mask])] = True
        keep |= at_edge & (area >= np.where(at_frame, max(5.0, min_edge_frac * min_px), 5.0))
    keep[0] = False
    return keep[lab]


def _fill_small_holes(mask, max_px, within):
    """Fill the holes of ``mask`` (regions of ~mask inside ``within``, not touching the outside) below max_px."""
    inv = (~mask & within).astype(np.uint8)
    n, lab, stats, _ = cv2.connectedComponentsWithStats(inv, connectivity=4)
    small = stats[:, cv2.CC_STAT_AREA] < max_px
    small[0] = False
    # a hole must not touch the specimen edge: drop components that meet the outside of `within`
    edge = cv2.dilate((~within).astype(np.uint8), np.ones((3, 3), np.uint8)) > 0
    touching = np.unique(lab[edge & (inv > 0)])
    small[touching] = False
    return mask | small[lab]


def _hysteresis(low, core):
    """Components of ``low`` (8-connected) that hold at least one ``core`` pixel."""
    n, lab = cv2.connectedComponents(low.astype(np.uint8), connectivity=8)
    hit = np.zeros(n, bool)
    hit[np.unique(lab[core & low])] = True
    hit[0] = False
    return hit[lab]


def _grow_labels(seed, allowed, steps):
    """Grow integer labels ``seed`` (0 none) into ``allowed`` pixels by up to ``steps`` 3×3 dilations
    (each new pixel takes the largest label among its 8 neighbours). Dilated in the narrowest type that
    holds the labels (uint8 phases, uint16 grain ids: exact, and 2-4× less memory than float32); only
    the rows and columns of the allowed pixels (plus the steps) are dilated."""
    seed = np.asarray(seed)
    out = seed.astype(np.int32)
    rr = np.flatnonzero(allowed.any(axis=1))
    if rr.size == 0 or steps <= 0:
        return out
    cc = np.flatnonzero(allowed.any(axis=0))
    k = int(steps) + 1
    r0, r1 = max(rr[0] - k, 0), min(rr[-1] + k + 1, seed.shape[0])
    c0, c1 = max(cc[0] - k, 0), min(cc[-1] + k + 1, seed.shape[1])
    top = int(seed[r0:r1, c0:c1].max()) if seed.size else 0
    dt = np.uint8 if top <= 255 else (np.uint16 if top <= 65535 else np.float32)
    g = seed[r0:r1, c0:c1].astype(dt)
    alw = allowed[r0:r1, c0:c1]
    ker = np.ones((3, 3), np.uint8)
    for _ in range(int(steps)):
        d = cv2.dilate(g, ker)
        new = (g == 0) & alw & (d > 0)
        if not new.any():
            break
        g[new] = d[new]
    out[r0:r1, c0:c1] = g
    return out


def _round_pieces(lab, st, ok):
    """Which of the pieces ``ok`` (bool per label of ``lab``; ``st`` its connectedComponentsWithStats)
    are round — solidity >= 0.85 and circularity 4 pi A / P^2 >= 0.5, judged on pieces of 20 px or
    more (smaller ones keep ``ok``) —, the area of the round ones and of all tested ones, and the
    number of round ones. Holes are round (gas bubbles); the black pieces of stones that a contrast
    stretch clipped (an inverted photo's brightest stones) are angular and ragged (measured on
    imaging.synth's inverted scan: median solidity 0.78, circularity 0.29, against 0.96 / 0.81 for
    the holes of tests/imaging/realistic.py)."""
    ok = np.asarray(ok, bool).copy()
    area = st[:, 4].astype(np.float64)
    tested = ok & (area >= 20)
    tested[0] = False
    for k in np.flatnonzero(tested):
        x, y, w, h = st[k, 0], st[k, 1], st[k, 2], st[k, 3]
        cs, _ = cv2.findContours((lab[y:y + h, x:x + w] == k).astype(np.uint8), cv2.RETR_EXTERNAL,
                                 cv2.CHAIN_APPROX_NONE)
        c = max(cs, key=cv2.contourArea)
        a, per, hull = cv2.contourArea(c), cv2.arcLength(c, True), cv2.contourArea(cv2.convexHull(c))
        ok[k] = a >= 0.85 * max(hull, 1.0) and 4.0 * np.pi * a >= 0.5 * max(per * per, 1.0)
    ok[0] = False
    return ok, float(area[ok & tested].sum()), float(area[tested].sum()), int(np.count_nonzero(ok & tested))


def _ellipse_iou(m):
    """IoU of a binary piece with the ellipse of its second moments (1 for an ellipse; a hexagon 0.93,
    the angular stones of tests/imaging/realistic.py 0.58-0.91, its holes 0.89-0.98)."""
    ys, xs = np.nonzero(m)
    if ys.size < 5:
        return 1.0
    cy, cx = ys.mean(), xs.mean()
    C = np.cov(np.vstack([xs - cx, ys - cy])) + np.eye(2) / 12.0  # + the pixel's own spread
    ev, evec = np.linalg.eigh(C)
    yy, xx = np.mgrid[0:m.shape[0], 0:m.shape[1]]
    d = np.stack([xx - cx, yy - cy], -1) @ evec
    e = d[..., 0] ** 2 / (4 * ev[0]) + d[..., 1] ** 2 / (4 * ev[1]) <= 1.0
    return float((e & m).sum()) / float(max((e | m).sum(), 1))


def _hole_shaped(lab, st, cand, min_iou):
    """Which black pieces ``cand`` (per label) may be holes by their shape: a hole (a gas bubble) fills
    the ellipse of its second moments (IoU >= ``min_iou``), a stone is a polygon; two merged holes do
    not fill theirs either, so a piece that is not ellipse-like is still a hole up to 2 x the 75th
    percentile area of the ellipse-like ones (a pair of such holes) — a larger one is a stone (a
    scan's tone curve can make its darkest stones as black as its holes). Pieces under 20 px keep
    ``cand``; without 3 ellipse-like pieces nothing is decided (all keep ``cand``), nor where the
    ellipse-like pieces hold more of the black area than those large non-ellipse ones."""
    out = np.asarray(cand, bool).copy()
    area = st[:, 4]
    big = np.flatnonzero(out & (area >= 20))
    big = big[big > 0]
    if big.size == 0:
        return out
    e_iou = np.zeros(st.shape[0])
    for k in big:
        x, y, w, h = st[k, 0], st[k, 1], st[k, 2], st[k, 3]
        e_iou[k] = _ellipse_iou(np.pad(lab[y:y + h, x:x + w] == k, 1))
    ell = big[e_iou[big] >= min_iou]
    if ell.size < 3:
        return out
    a_max = 2.0 * float(np.percentile(area[ell], 75))
    stones = big[(e_iou[big] < min_iou) & (area[big] > a_max)]
    # only where such pieces hold more of the black area than the hole-shaped ones: a scan whose
    # holes are many and merged (most of its black area hole-shaped) keeps them all
    if area[stones].sum() >= area[ell].sum():
        out[stones] = False
    return out


def _dark_voids(raw, g, mask, stone, t_agg, pixel_mm, p, other_voids=None):
    """Voids of a dark-aggregate image that are near-black holes (a scan, a processed section): pieces
    of pixels below ``dark_void_ratio`` × the mortar's raw grey level, of at least ``min_void_mm2``,
    black through (median below half that level), whose ring 3.5–7.5 px outside (beyond the soft
    edge) is mortar on the stones-bright scale ``g`` (at least 35 % of it below halfway to the stone
    split ``t_agg``) — a stone's own black pixels (clipped by a contrast stretch) are ringed by stone.
    Grown two pixels into the soft edge (below twice ``dark_void_ratio``). None — the voids are then
    on the other side (an inverted photo) — when the round pieces (:func:`_round_pieces`) make less
    than 0.2 % of the specimen or less than half the tested area, or are fewer than the round pieces
    of ``other_voids`` (the voids found on the stones-bright scale)."""
    mort = mask & (g > 0.85) & (g < 1.15) & ~stone
    if np.count_nonzero(mort) < 100:
        return None
    m_raw = float(np.median(raw[mort]))
    cand = mask & (raw < p.dark_void_ratio * m_raw)
    cand = _remove_small(cand, max(2, p.min_void_mm2 / pixel_mm ** 2))
    n, lab, st, _ = cv2.connectedComponentsWithStats(cand.astype(np.uint8), connectivity=8)
    if n <= 1:
        return None
    dist, near = nearest_label(lab)
    ring = mask & (dist >= 3.5) & (dist <= 7.5) & ~cand  # beyond the soft edge (blur, a bevelled rim)
    rl = np.where(ring, near, 0)
    n_ring = np.bincount(rl.ravel(), minlength=n)
    n_mort = np.bincount(rl[g < 1.0 + 0.5 * (t_agg - 1.0)], minlength=n)
    # a hole beside a stone still has mortar round a good part of it; a hole is black through (its
    # median below half the candidate level), the dark minerals of a dark stone only dip below it
    med = label_medians(raw, lab, n - 1, 0.0, 1.0)
    ok = (n_ring >= 4) & (n_mort >= 0.35 * n_ring) & (np.nan_to_num(med, nan=1.0) < 0.5 * p.dark_void_ratio * m_raw)
    ok[0] = False
    # holes are round, the clipped black pieces of stones are not (see _round_pieces)
    is_round, round_area, tested_area, n_round = _round_pieces(lab, st, ok)
    # an image with dark holes: most of the black pieces are round, they make 0.2 % of the specimen, and
    # there are more round ones than round voids on the stones-bright scale (an inverted photo's voids;
    # measured: 55-95 against 17-26 on the realistic scans, 11 against 138 on imaging.synth's inverted scan)
    if round_area < 0.002 * np.count_nonzero(mask):
        return None
    n_round2 = 0
    if other_voids is not None:
        n2, lab2, st2, _ = cv2.connectedComponentsWithStats(other_voids.astype(np.uint8), connectivity=8)
        n_round2 = _round_pieces(lab2, st2, np.ones(n2, bool))[3]
        if n_round2 >= n_round:
            return None
    if round_area < 0.5 * tested_area and n_round < max(10, 2 * n_round2):
        return None
    # the image has dark holes (most of the black area is round, or many more round pieces here than on
    # the flipped scale). Every black piece ringed by mortar is one (also two merged holes, a ragged
    # one) — but for those measurably lighter than the round holes: a hole is the blackest thing in a
    # scan, a stone that the contrast stretch clipped nearly to black keeps some of its texture
    # (tests/imaging/realistic.py's processed scan: holes' median grey 0.000-0.012, such stones'
    # 0.04-0.06; up to half the black area there is stone)
    medv = np.nan_to_num(med, nan=1.0)
    tested = is_round & (st[:, 4] >= 20)
    tested[0] = False
    hole = ok.copy()
    if p.dark_void_tone and tested.any():
        level = float(np.median(medv[tested]))
        lim = level + 0.3 * (0.5 * p.dark_void_ratio * m_raw - level)
        hole &= (medv <= lim) | (st[:, 4] < 20)
    if p.dark_void_shape > 0:
        hole &= _hole_shaped(lab, st, hole, p.dark_void_shape)
    core = hole[lab]
    # the soft edge joins the hole up to twice its level (not the midpoint to the mortar: a dark stone
    # beside a hole lies below that midpoint)
    void = _grow_labels(core.astype(np.int32), mask & (raw < 2.0 * p.dark_void_ratio * m_raw), 2) > 0
    return void


def _drop_sand_bumps(stone, g, r_px, mask, p, keep=None, pixel_mm=None):
    """Sand grains stuck to a stone's outline: what an opening of radius ``r_px`` (the largest sand
    grain's) takes off a stone is its corners (thin wedges: a crushed stone's angles are mostly obtuse)
    and the grains stuck to it (round bumps). A bump — a piece of that residue that still has pixels
    after a further erosion by ``sand_bump_width_mm`` (at least 1 px; ``pixel_mm`` defaults to
    ``sand_bump_mm / r_px``), at most the area of a disc of 1.3 ``r_px``, not
    at the outline's rim, beside the opened stone, whose median differs from that of the opened stone's
    pixels within 4 px of it by more than ``sand_bump_tone`` x that stone's contrast to the mortar (a
    grain has its own tone; where two stones of different tone touch, the other's body lies within the
    4 px too) — is mortar, with the stone pixels beside it (two steps) closer to its tone than to the
    stone's. Pieces that the opening removes whole (a small or narrow stone) stay."""
    if r_px < 1.5:
        return stone
    if pixel_mm is None:
        pixel_mm = p.sand_bump_mm / r_px
    su = stone.astype(np.uint8)
    opened = cv2.morphologyEx(su, cv2.MORPH_OPEN, _disk(r_px)) > 0
    res = stone & ~opened
    if keep is not None:
        res &= ~keep
    n, lab, st, _ = cv2.connectedComponentsWithStats(res.astype(np.uint8), connectivity=8)
    if n <= 1:
        return stone
    ok = st[:, cv2.CC_STAT_AREA] <= 1.3 ** 2 * np.pi * r_px * r_px
    w = max(1, int(round(p.sand_bump_width_mm / pixel_mm))) if p.sand_bump_width_mm > 0 else 0
    if w > 0:
        thick = np.zeros(n, bool)
        thick[np.unique(lab[cv2.erode(res.astype(np.uint8), _disk(w)) > 0])] = True
        ok &= thick
    beside = np.zeros(n, bool)
    beside[np.unique(lab[(cv2.dilate(opened.astype(np.uint8), np.ones((3, 3), np.uint8)) > 0) & res])] = True
    ok &= beside
    rim = mask & ~(cv2.erode(mask.astype(np.uint8), _disk(2), borderType=cv2.BORDER_CONSTANT, borderValue=0) > 0)
    ok[np.unique(lab[rim & res])] = False
    if p.sand_bump_tone > 0 and ok.any():
        # a grain of sand has its own tone: the bump's median against the opened stone's beside it
        r_med = label_medians(g, lab, n - 1, 0.0, 6.0)
        # the stone beside each bump: the opened stone's pixels within 4 px of it (where two stones of
        # different tone touch, the other stone's body lies there too, and its tip is no bump)
        near_b = _grow_labels(np.where(ok[lab], lab, 0), opened, 4)
        sm = np.nan_to_num(label_medians(g, np.where(opened, near_b, 0), n - 1, 0.0, 6.0), nan=1.0)
        diff = np.abs(np.nan_to_num(r_med, nan=1.0) - sm) / np.maximum(np.abs(sm - 1.0), 0.05)
        ok &= diff > p.sand_bump_tone
        ok[0] = False
        # the opening leaves the grain's pixels that a disc inside the stone reaches: a bump takes back
        # the stone pixels beside it (two steps) that are closer to its tone than to the stone's
        bl = np.where(ok[lab], lab, 0).astype(np.int32)
        r_med = np.nan_to_num(r_med, nan=1.0)
        into = stone & (bl == 0) if keep is None else stone & (bl == 0) & ~keep  # an off-tone stone is no bump's
        for _ in range(2):
            grown = _grow_labels(bl, into & (bl == 0), 1)
            new = (grown > 0) & (bl == 0)
            if not new.any():
                break
            k, gv = grown[new], g[new]
            bl[new] = np.where(np.abs(gv - r_med[k]) < np.abs(gv - sm[k]), k, 0)
        return stone & (bl == 0)
    ok[0] = False
    return stone & ~ok[lab]


def _off_tone_stones(g, mask, stone, void, pixel_mm, p, voids_elsewhere=False):
    """Stones on the other side of the mortar tone (stones-bright scale ``g``, mortar 1): a black basalt
    in a photo of light stones, a white quartzite in a scan of dark stones. Regions below
    ``off_tone_ratio`` that survive an opening of ``off_tone_open_mm`` (a binder film, a void's soft
    rim, saw marks are thinner) and measure at least ``off_tone_mm2``; their median must lie above
    ``off_tone_min_level`` (darker regions are voids) unless the image's voids were found elsewhere
    (``voids_elsewhere``: the near-black holes of a scan). Returns (mask, count)."""
    dark = g < p.off_tone_ratio
    k_med = 5 if p.off_tone_median_mm / pixel_mm >= 4.5 else (3 if p.off_tone_median_mm / pixel_mm >= 2.5 else 1)
    if k_med > 1:
        # a black stone's sparkle (light mineral grains of a few px) pierces its region; a median of the
        # grey level sees through it — the same as the median (majority) of the thresholded mask, which
        # is cheaper (measured on the realistic variants at 0.125 mm/px: +0.001 ... +0.010 aggregate IoU)
        dark = cv2.medianBlur(dark.astype(np.uint8), k_med) > 0
    low = mask & ~stone & dark
    if not voids_elsewhere:
        low &= ~void | (g >= p.off_tone_min_level)
    else:
        low &= ~void
    r = p.off_tone_open_mm / pixel_mm
    if r >= 0.75:  # the opening as erosion then dilation: most photos have nothing left after the first
        k = _disk(r)
        cand = low
        low = cv2.erode(low.astype(np.uint8), k)
        if not low.any():
            return np.zeros(mask.shape, bool), 0
        if p.off_tone_regrow_mm > 0 and r >= 1.5:
            # regrown into the dark pixels (not dilated by the disc): a stone's corners and narrow parts,
            # which the erosion took, come back; the steps bound it (a dark mortar patch beside it). Not
            # after a 1-px opening (a coarse image): it took little, and the regrowth would leak into the
            # mortar's noise (measured at 0.25 mm/px: -0.01 aggregate IoU on the photos)
            steps = int(np.ceil(r)) + int(round(p.off_tone_regrow_mm / pixel_mm))
            low = _grow_labels(low.astype(np.int32), cand, steps) > 0
        else:
            low = cv2.dilate(low, k).astype(bool)
    n, lab, stats, _ = cv2.connectedComponentsWithStats(low.astype(np.uint8), connectivity=8)
    if n <= 1:
        return np.zeros(mask.shape, bool), 0
    big = stats[:, cv2.CC_STAT_AREA] >= p.off_tone_mm2 / pixel_mm ** 2
    big[0] = False
    if not big.any():
        return np.zeros(mask.shape, bool), 0
    # the region's own void pixels (the dark mineral grains of a black stone) belong to it
    lab = np.where(big[lab], lab, 0)
    med = label_medians(g, lab, n - 1, 0.0, 3.0)
    keep = big & (np.nan_to_num(med, nan=0.0) >= (0.0 if voids_elsewhere else p.off_tone_min_level))
    keep[0] = False
    if p.off_tone_halo_px > 0 and keep.any():
        # the halo of a sharpened scan (unsharp masking brightens the mortar along every dark stone) is
        # off-tone too, but it is a band along stones: a region of which less than half lies farther
        # than off_tone_halo_px from every stone is the mortar between stones, not a stone of its own
        d_st = cv2.distanceTransform((~stone).astype(np.uint8), cv2.DIST_L2, 3)
        sel = lab > 0
        n_far = np.bincount(lab[sel & (d_st > p.off_tone_halo_px)], minlength=n)
        keep &= n_far >= 0.5 * stats[:, cv2.CC_STAT_AREA]
    if p.off_tone_contrast > 0 and keep.any():
        # a darker patch of the mortar (its tone drifts, the lighting is not quite flat) is only a little
        # darker than the mortar around it, a stone of another rock much darker: the region's median against
        # the median of the mortar 2-5 px outside it (medians, not a step test: an isolated black stone of
        # low contrast goes too; regions ringed by stones keep their decision)
        d_out = cv2.distanceTransform((lab == 0).astype(np.uint8), cv2.DIST_L2, 3)
        _, near = nearest_label(np.where(keep[lab], lab, 0))
        ring = mask & ~stone & ~void & (d_out > 1.5) & (d_out <= 5.0) & (lab == 0)
        ring_med = label_medians(g, np.where(ring, near, 0), n - 1, 0.0, 3.0)
        n_ring = np.bincount(near[ring], minlength=n)
        rm = np.nan_to_num(ring_med, nan=0.0)
        ratio = np.nan_to_num(med, nan=0.0) / np.maximum(rm, 1e-6)
        faint = (n_ring >= 10) & (rm > 0) & (ratio > p.off_tone_contrast)
        if p.off_tone_isolated_contrast > p.off_tone_contrast and not voids_elsewhere and faint.any():
            # the dark mortar patches are necks between stones (a void's rim beside them): their outline
            # runs along the stones; an isolated black stone of low contrast is ringed by mortar. A
            # region at most off_tone_isolated_share of whose outline lies within 3 px of a stone keeps
            # up to off_tone_isolated_contrast
            reg = lab > 0
            bnd = reg & ~(cv2.erode(reg.astype(np.uint8), np.ones((3, 3), np.uint8)) > 0)
            # not mortar beside the outline: a stone or the specimen's own edge (g is set to 1 outside it, a false
            # step): within 3 px of either the outline is not "ringed by mortar"; the step below is read away from
            # voids and the edge
            other = stone | ~mask
            by_stone = bnd & (cv2.dilate(other.astype(np.uint8), np.ones((7, 7), np.uint8)) > 0)
            n_b = np.bincount(lab[bnd], minlength=n)
            n_bs = np.bincount(lab[by_stone], minlength=n)
            lone = faint & (n_bs <= p.off_tone_isolated_share * n_b) & (ratio <= p.off_tone_isolated_contrast)
            if lone.any() and void.any():
                # a void's dark rim is a ring round the void: a region whose holes hold void of a tenth of its own
                # area is mortar (a black stone beside a void has the void outside it; one with dark specks read as
                # void inside it holds far less, and keeps its chance)
                from scipy.ndimage import binary_fill_holes

                reg_l = lone[lab]
                holes = binary_fill_holes(reg_l) & ~reg_l
                _, near_h = nearest_label(np.where(reg_l, lab, 0))
                n_hv = np.bincount(near_h[holes & void], minlength=n)
                lone &= n_hv < 0.1 * stats[:, cv2.CC_STAT_AREA]  # the realistic photos' black stones hold specks
            if p.off_tone_isolated_step > 0 and lone.any():
                # ... with a step edge of its own: the mean gradient within a pixel of its outline at least
                # off_tone_isolated_step x its contrast to the ring (a step blurred by 1 px: 0.18; the
                # realistic photos' rescued black stones 0.26-0.50; a smooth dip of the mortar's tone or a
                # lighting fall-off, 0.11-0.13 for a Gaussian dip of sigma 12 px)
                sel = cv2.dilate((bnd & lone[lab]).astype(np.uint8), np.ones((3, 3), np.uint8)) > 0
                sel &= ~(cv2.dilate((void | ~mask).astype(np.uint8), np.ones((5, 5), np.uint8)) > 0)
                gx = cv2.Sobel(g, cv2.CV_32F, 1, 0, ksize=3)
                gy = cv2.Sobel(g, cv2.CV_32F, 0, 1, ksize=3)
                gm = np.sqrt(gx * gx + gy * gy) / 8.0
                _, near_l = nearest_label(np.where(lone[lab], lab, 0))
                n_e = np.bincount(near_l[sel], minlength=n)
                s_e = np.bincount(near_l[sel], weights=gm[sel], minlength=n)
                step = s_e / np.maximum(n_e, 1) / np.maximum(rm - np.nan_to_num(med, nan=0.0), 1e-3)
                # the step is per pixel: a stone's edge is blurred over about a pixel whatever the pixel size, a
                # dip of the mortar's tone has a size in mm, so its per-pixel step grows with the pixel; above
                # ISOLATED_STEP_REF_MM per pixel the threshold grows with it (the rule rescues fewer stones there)
                lone &= step >= p.off_tone_isolated_step * max(1.0, pixel_mm / ISOLATED_STEP_REF_MM)
            faint &= ~lone
        keep &= ~faint
    out = keep[lab]
    if out.any():
        # close the pinholes the threshold left (a sparkle, a mineral grain) inside each region
        out = _fill_small_holes(out, p.hole_mm2 / pixel_mm ** 2, mask)
    return out, int(np.count_nonzero(keep))


def _dull_stones(g, mask, stone, void, pixel_mm, p, t_agg=None):
    """Stones a little lighter than the mortar (stones-bright scale ``g``, mortar 1) that the seed
    threshold catches only in pieces (their texture dips below it; each piece is then too small to keep):
    the mirror image of :func:`_off_tone_stones`, run on ``1 / g`` — regions above ``dull_ratio`` (after
    the 0.6 mm majority filter), not within ``dull_gap_px`` of a stone already found (its blurred rim),
    that survive an opening of ``dull_open_mm`` (sand grains, whose radius is at most 0.6 mm, and the
    lighter patches of the mortar's texture do not), regrown into those pixels, of at least
    ``dull_mm2``, whose median is at least ``dull_contrast`` x that of the mortar 1.5-5 px outside them;
    where the stone/mortar split ``t_agg`` exceeds ``dull_ref_split`` both levels are raised to the power
    log t_agg / log dull_ref_split (a gamma of 1.8 raises every ratio to the mortar to that power). No halo
    test (a dull stone may touch a bright one), no isolation rescue. Returns (mask, count)."""
    from dataclasses import replace

    k = 1.0
    if t_agg is not None and p.dull_ref_split > 1.0 and t_agg > p.dull_ref_split:
        # the levels are ratios to the mortar: a gamma or a steeper tone curve raises every ratio (the mortar's
        # lighter patches, the sand) to a power, and the stone/mortar split with them
        k = float(np.log(t_agg) / np.log(p.dull_ref_split))
    q = replace(p, off_tone_ratio=p.dull_ratio ** -k, off_tone_open_mm=p.dull_open_mm, off_tone_mm2=p.dull_mm2,
                off_tone_halo_px=0.0, off_tone_contrast=p.dull_contrast ** -k, off_tone_isolated_contrast=0.0,
                off_tone_min_level=0.0)
    excl = stone
    if p.dull_gap_px > 0:
        excl = cv2.dilate(stone.astype(np.uint8), _disk(p.dull_gap_px)) > 0
    inv = (1.0 / np.maximum(g, 1e-3)).astype(np.float32)
    out, n = _off_tone_stones(inv, mask, excl, void, pixel_mm, q, voids_elsewhere=True)
    return out & ~void & ~stone, n


def _local_edges(g, stone, mortar, mask, p, frozen=None):
    """Put every stone edge at the half-way level of its local ramp.

    A blurred stone edge crosses from the mortar level ``M`` to the stone's level ``S``; the true edge
    lies where the blurred grey level is ``(S + M) / 2`` — for the *local* S and M: a stone's tone
    drifts across it (texture, saw marks, a mineral grain near the edge), and so does the mortar's,
    so one level per stone (the median, :data:`SegmentParams.edge_frac`) misplaces long stretches of
    an edge by a pixel or two. Here S and M are normalised-convolution averages (a Gaussian of
    ``local_edge_sigma_px``) of the grey level ``g`` over the confident stone pixels and the confident
    mortar pixels ``local_edge_conf_px`` from the current edge, and every pixel within
    ``local_edge_band_px`` of the edge is stone when ``g > (S + M) / 2`` — where both levels have
    support and the stone is lighter (an off-tone stone, darker than its mortar, keeps its edge).
    Pixels that would join a stone take the label of the stone piece beside them; one that would
    touch two pieces stays out (a mortar neck between close stones is not closed). ``frozen`` (bool):
    pixels left as they are (void rims, off-tone stones). Returns the new stone mask."""
    a, b = p.local_edge_conf_px
    bw, sig = p.local_edge_band_px, p.local_edge_sigma_px
    rr = np.flatnonzero(mask.any(axis=1))
    cc = np.flatnonzero(mask.any(axis=0))
    if rr.size == 0 or not stone.any():
        return stone
    k = int(np.ceil(3 * sig + b + 2))
    r0, r1 = max(rr[0] - k, 0), min(rr[-1] + k + 1, mask.shape[0])
    c0, c1 = max(cc[0] - k, 0), min(cc[-1] + k + 1, mask.shape[1])
    st, gg, mo, ms = stone[r0:r1, c0:c1], g[r0:r1, c0:c1], mortar[r0:r1, c0:c1], mask[r0:r1, c0:c1]
    su = st.astype(np.uint8)
    din = cv2.distanceTransform(su, cv2.DIST_L2, 3)
    dout = cv2.distanceTransform(1 - su, cv2.DIST_L2, 3)
    cs = (st & (din > a) & (din <= b)).astype(np.float32)
    cm = (mo & (dout > a) & (dout <= b)).astype(np.float32)
    if frozen is not None:
        cs[frozen[r0:r1, c0:c1]] = 0
    w_s = cv2.GaussianBlur(cs, (0, 0), sig)
    w_m = cv2.GaussianBlur(cm, (0, 0), sig)
    S = cv2.GaussianBlur(gg * cs, (0, 0), sig) / np.maximum(w_s, 1e-6)
    M = cv2.GaussianBlur(gg * cm, (0, 0), sig) / np.maximum(w_m, 1e-6)
    band = ms & (np.where(st, din, dout) <= bw) & (w_s > 0.02) & (w_m > 0.02) & (S > M)
    if frozen is not None:
        band &= ~frozen[r0:r1, c0:c1]
    want = gg > 0.5 * (S + M)
    new = st.copy()
    new[band & ~want] = False
    add = band & want & ~st
    if add.any():
        # an added pixel joins the stone piece beside it; one beside two pieces stays mortar
        n, comps = cv2.connectedComponents(su, connectivity=8)
        ker = np.ones((3, 3), np.uint8)
        dt = np.uint16 if n <= 65535 else np.float32
        lab = comps.astype(dt)
        hi = cv2.dilate(lab, ker)
        lo = -cv2.dilate(-np.where(st, lab.astype(np.float32), np.float32(1e9)), ker)
        add &= (hi > 0) & (lo == hi.astype(np.float32))
        new |= add
    out = stone.copy()
    out[r0:r1, c0:c1] = new
    return out


def _voids_in_stones(g, void, stone, share):
    """Void pieces that are the dark parts of a stone: at least ``share`` of the pixels one or two
    pixels outside the piece are stone, and its median grey level lies above the median of all void
    pixels (a real void is the darkest thing on a photo; a black basalt whose tone is near the void
    level dips below the void threshold in its texture, and those dips are ringed by the stone's
    lighter pixels). Returns (mask, count)."""
    vu = void.astype(np.uint8)
    n, lab = cv2.connectedComponents(vu, connectivity=8)
    if n <= 1:
        return np.zeros(void.shape, bool), 0
    _, near = nearest_label(lab)
    ring = (cv2.dilate(vu, np.ones((5, 5), np.uint8)) > 0) & ~void
    n_ring = np.bincount(near[ring], minlength=n)
    n_st = np.bincount(near[ring & stone], minlength=n)
    med = np.nan_to_num(label_medians(g, lab, n - 1, 0.0, 3.0), nan=0.0)
    level = float(np.median(g[void]))
    ok = (n_ring > 0) & (n_st >= share * np.maximum(n_ring, 1)) & (med > level)
    ok[0] = False
    return ok[lab], int(np.count_nonzero(ok))


RAP_MODES = ("default", "auto", "none")


def is_grey(image, tol=2.0 / 255.0):
    """True for a one-channel image or a colour image whose channels agree (a grey scan saved as RGB)."""
    img = np.asarray(image)
    if img.ndim == 2:
        return True
    step = max(1, int(np.ceil(max(img.shape[:2]) / 600)))
    sub = img[::step, ::step].astype(np.float32)
    return float(np.percentile(np.abs(sub - sub.mean(axis=2, keepdims=True)).max(axis=2), 99)) <= tol


def rap_evidence(frac, ring_n, threshold, *, grey=False, min_ring=10):
    """Is the binder-film rim evidence for RAP strong?

    ``frac``: per grain (index 0 unused) the share of its ring darker than the film level (the film
    contrast); ``ring_n``: ring pixels per grain. Strong evidence needs a colour image and a *bimodal*
    film contrast: at least 3 grains (and 3 % of those tested) with a rim (``frac >= threshold``) whose
    median contrast is at least twice the threshold, the others' median at most 0.05, and few grains in between
    (contrast 0.5–1.5 × the threshold: fewer than half as many as the rimmed grains). A virgin mix
    (a few grains with a shadow or a void at their edge), a processed or grey scan (no film colour)
    fails. Returns a JSON-ready dict with the histogram of the contrast and the decision.
    """
    ok = np.asarray(ring_n)[1:] >= min_ring
    f = np.asarray(frac, float)[1:][ok]
    n = int(f.size)
    above = f >= threshold
    n_above = int(above.sum())
    hist, edges = np.histogram(f, bins=10, range=(0.0, 1.0))
    med_hi = float(np.median(f[above])) if n_above else 0.0
    med_lo = float(np.median(f[~above])) if n - n_above else 0.0
    between = int(np.count_nonzero((f >= 0.5 * threshold) & (f < 1.5 * threshold)))
    reasons = []
    if grey:
        reasons.append("grey image (no binder-film colour to go by)")
    if n_above < 3 or n_above < 0.03 * max(n, 1):
        reasons.append(f"only {n_above} of {n} grains have a dark rim")
    if n_above and med_hi < 2.0 * threshold:
        reasons.append(f"the rimmed grains' median contrast {med_hi:.2f} is below {2 * threshold:.2f}")
    if med_lo > 0.05:
        reasons.append(f"the other grains' median contrast {med_lo:.2f} is above 0.05")
    if n_above and between >= 0.5 * n_above:
        reasons.append(f"{between} grains lie between the modes (not bimodal)")
    strong = not reasons
    return {"strong": bool(strong), "film_contrast_hist": hist.tolist(), "film_contrast_bins": edges.tolist(),
            "threshold": float(threshold), "n_grains_tested": n, "n_above_threshold": n_above,
            "median_contrast_rimmed": round(med_hi, 4), "median_contrast_others": round(med_lo, 4),
            "n_between_modes": between, "grey_image": bool(grey),
            "why": "strong: bimodal film contrast in a colour image" if strong else "; ".join(reasons)}


def segment(image, pixel_mm, mask, *, aggregate_tone="auto", rap_mask=None, params=None, path=None,
            rap="default"):
    """Phase label image of a section photo.

    Parameters
    ----------
    image : float (rows, cols) or (rows, cols, 3) RGB in [0, 1].
    pixel_mm : pixel size in mm.
    mask : bool (rows, cols), True inside the specimen.
    aggregate_tone : 'auto', 'light' or 'dark'.
    rap_mask : optional bool (rows, cols): True on RAP aggregates.
    rap : without ``rap_mask``: 'default' (RAP from the binder-film rim only when the evidence is
        strong, :func:`rap_evidence`), 'auto' (the film test classifies every grain), 'none' (no RAP).
    params : :class:`SegmentParams`.

    Returns
    -------
    labels : uint8 (rows, cols), phase ids 0..4.
    info : dict (tone used, thresholds, lighting range, RAP decisions).
    """
    from ._grains import separate_grains, split_by_tone

    p = params or SegmentParams()
    rap = "default" if rap is None else rap
    if rap not in RAP_MODES:
        raise InputError(f"unknown --rap {rap!r}", path=path, field="--rap", fix="use auto or none (or leave it out)")
    if aggregate_tone not in TONES:
        raise InputError(f"unknown aggregate tone {aggregate_tone!r}", field="--aggregate-tone",
                         fix="use auto, light or dark")
    full_mask = np.asarray(mask, bool)
    mask = full_mask
    if p.edge_band_px > 0:
        # the outline's last pixels mix specimen and background: classify without them, fill them
        # from their inner neighbours at the end (the image border itself is not an edge)
        mask = cv2.erode(full_mask.astype(np.uint8), _disk(p.edge_band_px)) > 0
    grey = to_grey(np.asarray(image, np.float32))
    raw = grey
    info = {}
    tone = decide_tone(grey, mask) if aggregate_tone == "auto" else aggregate_tone
    info["aggregate_tone"] = tone + (" (auto)" if aggregate_tone == "auto" else "")
    if tone == "dark":
        grey = 1.0 - grey
    # a mortar clipped to black (a contrast-stretched scan) has no level to divide by: then the log is
    # taken of grey + 0.06 (ratios to the mortar stay ordered; the void core test sees the shift)
    for eps in (1.0 / 255.0, 0.06):
        logg = np.log(np.maximum(grey, 0.0) + eps).astype(np.float32)
        vals = logg[mask]
        if vals.size < 100 or float(vals.max() - vals.min()) < 0.05:
            raise InputError("the specimen region is uniform: no phases to tell apart", path=path,
                             fix="check that the image shows the cut face of the specimen in focus")
        # --- lighting: pass 1 over everything, pass 2 over the mortar
        surf = fit_lighting(logg, mask)
        flat = logg - surf
        t_agg = _otsu(flat[mask])
        m_level = _mode(flat[mask & (flat <= t_agg)])
        mort = mask & (flat > m_level + np.log(p.film_ratio)) & (flat < t_agg)
        surf = fit_lighting(logg, mort)
        flat = logg - surf
        m_level = _mode(flat[mask & (flat <= _otsu(flat[mask]))])
        mortar_grey = float(np.median(np.exp(surf[mask] + m_level))) - eps
        if mortar_grey > 0.03:
            break
    info["mortar_grey"] = round(mortar_grey, 4)
    g = np.exp(flat - m_level).astype(np.float32)  # mortar mode = 1
    g[~mask] = 1.0
    g0 = g
    if p.median_px >= 3:
        g = cv2.medianBlur(g, 3 if p.median_px < 5 else 5)
    info["lighting_log_range"] = float(np.ptp(surf[mask]))
    # --- thresholds
    t_agg = float(np.exp(_otsu(np.log(g[mask]))))
    if t_agg <= 1.05:  # Otsu fell inside the dark side: no bright phase to speak of
        t_agg = max(t_agg, 1.5)
    info["thresholds"] = {"void": p.void_ratio, "film": p.film_ratio, "aggregate": t_agg}
    # seeds: above a split a little below Otsu's, so dull stones (RAP, dark rock) are found; sand specks
    # that pass it are removed below by size
    stone = mask & (g > 1.0 + p.seed_frac * (t_agg - 1.0))
    r_open = p.open_mm / pixel_mm
    if r_open >= 0.75:
        stone = cv2.morphologyEx(stone.astype(np.uint8), cv2.MORPH_OPEN, _disk(r_open)).astype(bool)
    stone = _remove_small(stone, max(3, p.min_stone_mm2 / pixel_mm ** 2), edge_of=mask)
    stone = _fill_small_holes(stone, p.hole_mm2 / pixel_mm ** 2, mask)
    # --- voids: hysteresis between the void core and the void/mortar midpoint
    mid_vm = 0.5 * (p.void_ratio * 0.6 + 1.0)  # void tone ~0.6 of its core threshold
    core = mask & (g < p.void_ratio) & ~stone
    core = _remove_small(core, max(2, 0.5 * p.min_void_mm2 / pixel_mm ** 2))
    # the blurred void edge joins the void; grown two pixels at most so it cannot run along a film
    void = _grow_labels(core.astype(np.int32), mask & (g0 < mid_vm) & ~stone, 2) > 0
    void = _remove_small(void, max(2, p.min_void_mm2 / pixel_mm ** 2))
    dark_void = None
    if tone == "dark" and p.dark_voids:
        dark_void = _dark_voids(raw, g, mask, stone, t_agg, pixel_mm, p, other_voids=void)
        if dark_void is not None:
            # the voids are the near-black holes: what is dark on the stones-bright scale is not a void
            # here but mortar or a stone lighter than the mortar (found below); the holes are no stones
            void = dark_void
            stone &= ~cv2.dilate(void.astype(np.uint8), _disk(2)).astype(bool)  # and their soft rims
            stone = _remove_small(stone, max(3, p.min_stone_mm2 / pixel_mm ** 2), edge_of=mask)
    info["void_side"] = ("dark holes in a dark-aggregate image" if dark_void is not None else
                         "darker than the mortar on the stones-bright scale")
    # --- grains of stone; RAP test on the ring just outside each (dark binder-film rim)
    if p.refine_edges:
        # each stone's edge at a fixed fraction (edge_frac) of the way from the mortar (1) to its own
        # median tone: the global Otsu split sits below the midpoint of a bright stone, making it too large
        nc, comps = cv2.connectedComponents(stone.astype(np.uint8), connectivity=8)
        if nc > 1:
            s_med = label_medians(g, comps, nc - 1, 0.0, 6.0)
            s_med[0] = 1.0
            thr = np.maximum(1.0 + p.edge_frac * (s_med - 1.0), 1.0 + 0.5 * (t_agg - 1.0))
            steps = max(2, int(round(p.grow_mm / pixel_mm)))
            grown = _flood_thresholds(comps.astype(np.int32), np.ascontiguousarray(g, np.float32),
                                      thr.astype(np.float32), (mask & ~void).astype(np.uint8), steps)
            # where two grown stones meet, a one-pixel cut keeps them apart (the watershed below only
            # splits necks it can see)
            gf = grown.astype(np.float32)
            ker = np.ones((3, 3), np.uint8)
            hi, lo_ = cv2.dilate(gf, ker), -cv2.dilate(-np.where(grown > 0, gf, np.float32(1e9)), ker)
            meet = (grown > 0) & ((hi != gf) | (lo_ != gf))
            stone = (grown > 0) & ~meet
            if r_open >= 0.75:
                stone = cv2.morphologyEx(stone.astype(np.uint8), cv2.MORPH_OPEN, _disk(r_open)).astype(bool)
            stone = _remove_small(stone, max(3, p.min_stone_mm2 / pixel_mm ** 2), edge_of=mask)
            stone = _fill_small_holes(stone, p.hole_mm2 / pixel_mm ** 2, mask)
            void &= ~stone
    off = None
    if p.off_tone:
        off = _off_tone_stones(g, mask, stone, void, pixel_mm, p, voids_elsewhere=dark_void is not None)
        info["n_off_tone_stones"] = int(off[1])
        if off[1]:
            stone = stone | off[0]
            void &= ~off[0]
    if p.dull_ratio > 0:
        dull = _dull_stones(g, mask, stone, void, pixel_mm, p, t_agg=t_agg)
        info["n_dull_stones"] = int(dull[1])
        if dull[1]:
            stone = stone | dull[0]
    if p.local_edge:
        frozen = cv2.dilate(void.astype(np.uint8), _disk(2)) > 0
        if off is not None and off[1]:
            frozen |= cv2.dilate(off[0].astype(np.uint8), _disk(2)) > 0
        if off is not None and off[1] and p.off_tone_local_edge:
            # the off-tone stones' edges at the half-way level of their own local ramp too (darker than
            # the mortar: the same rule on the negated grey level), the other stones and voids kept
            offm = off[0] & stone
            rest = stone & ~offm
            fz = cv2.dilate((rest | void).astype(np.uint8), _disk(2)) > 0
            new_off = _local_edges(-(g if p.off_tone_local_edge == "median" else g0), offm,
                                   mask & ~stone & ~void, mask, p, frozen=fz)
            stone = rest | new_off
        stone = _local_edges(g0, stone, mask & ~stone & ~void, mask, p, frozen=frozen)
        # an edge pixel dropped may cut a sliver off a stone: pieces below the smallest stone go
        stone = _remove_small(stone, max(3, p.min_stone_mm2 / pixel_mm ** 2), edge_of=mask)
    if p.void_in_stone > 0 and dark_void is None and void.any():
        inner = _voids_in_stones(g0, void, stone, p.void_in_stone)
        info["n_voids_in_stones"] = int(inner[1])
        if inner[1]:
            stone = stone | inner[0]
            void &= ~inner[0]
    if p.sand_bump_mm > 0:
        stone = _drop_sand_bumps(stone, g0, p.sand_bump_mm / pixel_mm, mask, p, keep=None if off is None else off[0],
                                 pixel_mm=pixel_mm)
    # a piece smaller than the smallest stone kept, touching another stone, is a fragment of it
    frag_px = max(30, p.min_stone_mm2 / pixel_mm ** 2)
    scores = {}
    from ._grains import choose_method

    from ._dense import PHOTO_AREA_RULE, PHOTO_PRIOR_COVERAGE

    cover = float(np.count_nonzero(stone)) / max(int(np.count_nonzero(mask)), 1)
    sep = choose_method(p.separation, cover)
    prior = sep == "concavity" and (cover >= PHOTO_PRIOR_COVERAGE if p.size_prior == "auto" else bool(p.size_prior))
    area_rule = prior and PHOTO_AREA_RULE
    info["separation"] = sep
    if p.tone_split and image.ndim == 3:
        # colour flattened by the same lighting field; touching stones of different tone are split
        light = np.exp(surf)[..., None]
        rgb = (np.asarray(image, np.float32) / light) if tone != "dark" else ((1.0 - np.asarray(image, np.float32)) / light)
        rgb = cv2.medianBlur(np.ascontiguousarray(rgb, np.float32), 3)
        mort = mask & ~stone & ~void & (g > 0.85) & (g < 1.15)
        rgb /= np.maximum(np.median(rgb[mort], axis=0), 1e-3)
        cut = stone
        if p.edge_cut > 0:
            # a strong colour edge inside the stone mask may be where two stones touch: cut it for the
            # distance transform; pieces of one stone are merged back by the colour test
            sm = cv2.GaussianBlur(rgb, (0, 0), 1.0)
            gx, gy = cv2.Sobel(sm, cv2.CV_32F, 1, 0, ksize=3), cv2.Sobel(sm, cv2.CV_32F, 0, 1, ksize=3)
            grad = (np.sqrt(gx * gx + gy * gy) / 8.0).max(axis=2)
            interior = cv2.erode(stone.astype(np.uint8), _disk(2)) > 0
            cut = stone & ~(interior & (grad > p.edge_cut))
        grains = split_by_tone(cut, rgb, tone_z=p.tone_z, neck_ratio=p.neck_ratio, frag_px=frag_px,
                               rule=sep, concavity=p.concavity, scores=scores, size_prior=prior,
                               area_rule=area_rule)
        if p.edge_cut > 0:
            grains = _grow_labels(grains, stone & (grains == 0), 4)
    else:
        if p.tone_split:
            grains = split_by_tone(stone, g, tone_z=p.tone_z, neck_ratio=p.neck_ratio, frag_px=frag_px,
                                   rule=sep, concavity=p.concavity, scores=scores, size_prior=prior,
                                   area_rule=area_rule)
        else:
            # the mortar (1) inside the specimen, so that separate_grains reads the stones' true coverage
            # (a stone-only image reads 1: the dense-packing rules would run on every photo) and the
            # size prior follows p.size_prior as on the tone-split path
            grains, _, sc = separate_grains(np.where(stone, 2, np.where(mask, 1, 0)).astype(np.uint8), pixel_mm,
                                            method=sep, concavity=p.concavity, return_scores=True,
                                            size_prior=prior, area_rule=area_rule)
            scores.update(sc)
    n = int(grains.max())
    allowed = mask & ~stone & ~void
    # distance to the nearest stone pixel and that stone's grain id (one Euclidean pass)
    dist, near = nearest_label(grains)
    k_in = max(2.0, p.ring_mm / pixel_mm)
    inner = allowed & (dist <= k_in + 0.5)
    outer = allowed & (dist > k_in + 0.5) & (dist <= 3 * k_in + 2.5)
    # local mortar level around each grain (median of the outer ring), 1 where a grain has none
    local = np.ones(n + 1)
    if n:
        lo = label_medians(g0, np.where(outer, near, 0), n, 0.0, 3.0)
        cnt = np.bincount(near[outer], minlength=n + 1)
        local = np.where((cnt >= 5) & (lo > 0.2), lo, 1.0)
        local[0] = 1.0
    # the blurred rim of an air void is dark too: ring pixels near a void do not count
    near_void = cv2.dilate(void.astype(np.uint8), _disk(2)) > 0
    inner &= ~near_void
    dark = inner & (g0 < p.dip_ratio * local[near])
    ring_n = np.bincount(near[inner], minlength=n + 1)
    ring_d = np.bincount(near[dark], minlength=n + 1)
    frac = ring_d / np.maximum(ring_n, 1)
    is_rap = (frac >= p.ring_dark_fraction) & (ring_n >= 10)
    is_rap[0] = False
    ev = rap_evidence(frac, ring_n, p.ring_dark_fraction, grey=is_grey(image))
    if rap_mask is not None:
        rm = np.asarray(rap_mask, bool)
        a = np.bincount(grains.ravel(), minlength=n + 1)
        ar = np.bincount(grains[rm], minlength=n + 1)
        is_rap = ar >= 0.5 * np.maximum(a, 1)
        is_rap[0] = False
        info["rap_from"] = "--rap-mask"
        info["rap"] = {"mode": "mask", "classified": True}
    elif rap == "none":
        is_rap[:] = False
        info["rap_from"] = "none (--rap none)"
        info["rap"] = {"mode": "none", "classified": False}
    elif rap == "auto" or ev["strong"]:
        info["rap_from"] = "binder-film rim" + (" (--rap auto)" if rap == "auto" else " (strong evidence)")
        info["rap"] = {"mode": rap, "classified": True, "evidence": ev}
    else:
        is_rap[:] = False
        info["rap_from"] = "none (default: the film evidence is not strong; --rap auto classifies anyway)"
        info["rap"] = {"mode": rap, "classified": False, "evidence": ev}
    info["ring_dark_fraction"] = frac[1:]
    # --- RAP grains take in their film and the blurred edge between stone and film
    rap_id = np.where(is_rap[grains], grains, 0)
    film = allowed & (g0 < p.film_ratio * local[near])
    edge = allowed & (dist <= p.edge_px)
    take = (film | edge) & is_rap[near] & (dist <= p.film_max_mm / pixel_mm)
    rap_px = take | (rap_id > 0)
    # smooth the film's outer edge (noise) and fill pinholes
    if p.open_mm / pixel_mm >= 0.75:
        rap_px = cv2.morphologyEx(rap_px.astype(np.uint8), cv2.MORPH_OPEN, _disk(1)).astype(bool) | (rap_id > 0)
    rap_px = _fill_small_holes(rap_px, max(4, 0.05 / pixel_mm ** 2), mask)
    # film pieces cut off from their stone are mortar
    rap_px = _hysteresis(rap_px, rap_id > 0)
    film_px = rap_px & (grains == 0)
    grains = grains.copy()
    grains[film_px] = near[film_px] * is_rap[near[film_px]]
    labels = np.zeros(mask.shape, np.uint8)
    labels[mask] = 1
    labels[stone] = 2
    labels[rap_px & ~void] = 3
    labels[void] = 4
    labels[~mask] = 0
    grains[~((labels == 2) | (labels == 3))] = 0
    if p.edge_band_px > 0:
        band = full_mask & ~mask
        grown = _grow_labels(labels, band, p.edge_band_px + 2)
        labels[band] = np.where(grown[band] > 0, grown[band], 1)
        gg = _grow_labels(grains, band & ((labels == 2) | (labels == 3)), p.edge_band_px + 2)
        grains[band] = gg[band]
    info["grains"] = grains
    info["grain_scores"] = scores
    info["n_stone_grains"] = n
    info["n_rap_grains"] = int(is_rap.sum())
    return labels, info


def params_dict(p=None):
    """The segmentation settings as a plain dict (for a JSON record)."""
    return asdict(p or SegmentParams())
