"""Dense packings: size-adaptive markers for pieces that hold several stones.

In a packing denser than about 85 %, stones share long, straight contacts with no mortar at all
between them; a cluster of such stones is one blob whose distance transform has no saddle at the
contacts (even the over-segmentation by every regional maximum has fewer pieces than there are
stones), so no h-maxima marker and no merge rule can find them. What the mask still gives is the size
of the stones that *are* seen alone, and the notches in a cluster's outline that say it is a cluster.

:func:`size_prior_split` therefore takes, after the watershed, the **typical stone area** ``a`` = the
median area of the pieces that look single (under-segmentation score below 0.5: no notch as deep as a
contact, solidity ≥ 0.93), and splits every piece that looks merged (score ≥ 0.5) and holds at least
``min_ratio`` × ``a`` into ``k = round(area / a)`` pieces: ``k`` markers by k-means on the piece's
pixel positions (a centroidal split, deterministic: farthest-point start, Lloyd iterations), then a
marker-controlled watershed of the distance transform inside the piece (scikit-image), so the cuts
run along the distance-transform valleys, i.e. through the notches where the stones meet.

The cuts inside a cluster are a guess about where its contacts are; the count is what it gets right
on the test packings (tests/imaging/test_dense.py). The pieces of such a split carry an
over-segmentation score of at least ``PRIOR_OVER_SCORE`` (unsure), and the JSON reports how many
grains came from it.
"""
from __future__ import annotations

import cv2
import numpy as np
from scipy import ndimage as ndi
from scipy.spatial import cKDTree

#: a piece that looks merged is split when it holds at least this many typical stone areas
MIN_RATIO = 2.0
#: the typical area needs at least this many single-looking pieces; fewer: no split
MIN_SINGLES = 5
#: over-segmentation score given to every piece of a size-prior split (its cuts are a guess)
PRIOR_OVER_SCORE = 0.6
#: photos: a segmented stone comes out smaller than the stone (its edge at 45 % of the way from the
#: mortar tone, a one-pixel cut where two grown stones meet), a cluster only along its outer edge, so
#: the typical area is biased low against a cluster's: k pieces need (k + 0.4) typical areas there
#: (with 0: +12 ... +21 % on the independent ellipse photos at 85-88 %)
PHOTO_K_OFFSET = 0.4
#: segment() uses the size prior on photos where the segmented stones cover at least this share (the
#: segmented share is the true one + 0.01-0.02 on the ellipse photos; at 0.75-0.80 true coverage the
#: prior would overshoot: +9 ... +15 %)
PHOTO_PRIOR_COVERAGE = 0.83
#: separate_grains(size_prior='auto') uses the size prior only where the stones cover at least this
#: share of the specimen: below it stones are seen alone or in notched pairs and the watershed holds
#: the count (on make_mosaic at 75 % it would split large single stones: +29 % against +4 %)
PRIOR_COVERAGE = 0.80


def kmeans_points(pts, k, iters=20, max_points=20000):
    """Deterministic k-means of points (N, 2): farthest-point start from the point nearest the mean,
    then Lloyd iterations (on every ``ceil(N / max_points)``-th point). Returns the centres (k, 2)."""
    pts = np.asarray(pts, np.float64)
    pts = pts[::max(1, int(np.ceil(len(pts) / max_points)))]
    start = int(np.argmin(((pts - pts.mean(0)) ** 2).sum(1)))
    cen = [pts[start]]
    d = ((pts - cen[0]) ** 2).sum(1)
    for _ in range(1, k):
        cen.append(pts[int(np.argmax(d))])
        d = np.minimum(d, ((pts - cen[-1]) ** 2).sum(1))
    cen = np.array(cen)
    for _ in range(iters):
        lab = cKDTree(cen).query(pts)[1]
        cnt = np.bincount(lab, minlength=k)
        new = np.column_stack([np.bincount(lab, weights=pts[:, c], minlength=k) for c in (0, 1)])
        new = np.where(cnt[:, None] > 0, new / np.maximum(cnt, 1)[:, None], cen)
        if np.allclose(new, cen, atol=0.25):
            cen = new
            break
        cen = new
    return cen


def typical_area(area, under, on_frame=None, min_singles=MIN_SINGLES, weighted=False):
    """Typical stone area (px) from the pieces (index 0 unused) that look single (under-segmentation
    score below 0.5) and are not cut by the image frame: their median, or with ``weighted`` their
    area-weighted median (the size with half the single pieces' area in smaller ones: it protects
    large single stones, but undercounts the ellipse packings at 88-93 % by 8-20 %, so it is not the
    default). None with fewer than ``min_singles`` such pieces."""
    a = np.asarray(area, float)[1:]
    single = np.asarray(under, float)[1:] < 0.5
    if on_frame is not None:
        single &= ~np.asarray(on_frame, bool)[1:]
    if int(single.sum()) < min_singles:
        return None
    a = np.sort(a[single])
    if not weighted:
        return float(np.median(a))
    c = np.cumsum(a)
    return float(a[np.searchsorted(c, 0.5 * c[-1])])


def size_prior_split(g, n, mask, under, *, min_ratio=MIN_RATIO, dist=None, k_offset=0.0):
    """Split the pieces of ``g`` (labels 1..n) that look merged (``under`` ≥ 0.5) and hold at least
    ``min_ratio`` typical stone areas into round(area / typical - k_offset) pieces (module docstring;
    photos use :data:`PHOTO_K_OFFSET`).

    Returns (labels 1..m, m, bool per new label: came from a size-prior split, info dict).
    """
    from skimage.segmentation import watershed

    area = np.bincount(g.ravel(), minlength=n + 1)[:n + 1]
    on_frame = np.zeros(n + 1, bool)
    on_frame[np.unique(np.r_[g[0], g[-1], g[:, 0], g[:, -1]])] = True
    a_typ = typical_area(area, under, on_frame, weighted=False)
    info = {"typical_grain_px": a_typ, "n_split_pieces": 0, "n_added_by_size_prior": 0}
    flag = np.zeros(n + 1, bool)
    if a_typ is None or n == 0:
        return g, n, flag, info
    cand = np.flatnonzero((np.asarray(under)[:n + 1] >= 0.5) & (area >= min_ratio * a_typ))
    cand = cand[cand > 0]
    if cand.size == 0:
        return g, n, flag, info
    if dist is None:
        dist = cv2.distanceTransform(np.ascontiguousarray(mask, np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    out = g.copy()
    objs = ndi.find_objects(g, max_label=n)
    nxt = n
    flags = [flag]
    for i in cand:
        sl = objs[i - 1]
        reg = g[sl] == i
        k = int(np.floor(area[i] / a_typ + 0.5 - k_offset))
        if k < 2:
            continue
        yy, xx = np.nonzero(reg)
        pts = np.column_stack([xx, yy]).astype(np.float64)
        cen = kmeans_points(pts, k)
        near = cKDTree(pts).query(cen)[1]  # the piece's pixel nearest each centre is its marker
        markers = np.zeros(reg.shape, np.int32)
        markers[yy[near], xx[near]] = np.arange(1, k + 1)
        w = watershed(-dist[sl], markers, mask=reg)
        present = np.unique(w[reg])  # two centres may have snapped to one pixel
        lut = np.zeros(k + 1, np.int64)
        lut[present] = np.r_[i, nxt + np.arange(1, present.size)]
        sub = out[sl]
        sub[reg] = lut[w[reg]]
        flag[i] = True
        flags.append(np.ones(present.size - 1, bool))
        nxt += present.size - 1
        info["n_split_pieces"] += 1
    info["n_added_by_size_prior"] = int(nxt - n)
    return out, nxt, np.concatenate(flags), info
