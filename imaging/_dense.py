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

**Convex clusters** (coverage ≥ 93 %): two or more stones meeting along straight contacts with no
mortar pocket where the contact ends leave a piece with no notch at all, so its outline says
"single" although it holds several stones (on the ellipse packings at 96 % such pieces held up to
ten stones). Its *area* still says it: a piece of at least ``T`` typical areas is split into
``k = round(area / a)`` whatever its outline, with ``T = max(AREA_SPLIT, exp(AREA_SIGMAS · s))``,
``s`` the robust spread (1.4826 × MAD) of the log areas of the single-looking pieces — a stone that
large is beyond the size range the single stones show (a broad gradation has a large ``s`` and keeps
its large stones whole). The same pieces are not samples of one stone: the typical area is the
median of the single-looking pieces below ``AREA_SPLIT`` × their plain median (one step; iterated,
the trim collapses onto the small stones of a bimodal sample, measured on the 96 % packings).

**Broad gradations**: the rule "k = area / typical" assumes stones of about one size. Where the
single-looking pieces' log areas spread by more than ``SIGMA_WIDE`` (robust sd 0.6: the middle half
of the single stones spans more than a factor 2.2 in area), a large single stone that looks merged
(a notch where a neighbour's corner was cut off, a fragment left on it) holds many typical areas and
was cut into as many pieces: on the crushed-stone polygon packings (tests/imaging/indep.py, spread
0.6-1.0) +44 % at 85 % coverage, 8 seeds. There, pieces that look merged are not split by area (the
area rule for convex clusters still applies), and the JSON says so (``why_not_by_notch``); on the
ellipse and mosaic packings (spread 0.25-0.55 below 93 %) nothing changes. The singles alone can miss
the broad gradation: a large stone nearly always looks merged (a neighbour's fragment on it), so the
single-looking pieces are the small stones and spread narrowly (0.33-0.51 on the polygons at 88-90 %
where the stones spread by 0.7-1.0; the size prior then cut large stones into many: +50 ... +63 %).
With ``dominant_spread`` (separate_grains below DOMINANT_SPREAD_COVERAGE) each merged-looking piece
adds the area of the largest stone it can hold (:func:`dominant_areas`: from its distance-transform
peak) to the sample; a spread above SIGMA_WIDE_LARGEST also makes the gradation broad, and then a
piece the area rule splits is cut into its largest stone plus typical ones.

The cuts inside a cluster are a guess about where its contacts are; the count is what it gets right
on the test packings (tests/imaging/test_dense.py). The pieces of such a split carry an
over-segmentation score of at least ``PRIOR_OVER_SCORE`` (unsure), every piece an
under-segmentation score that also grows with its area (:func:`area_under_score`: 0 at 1.5 typical
areas, 1 at ``T``), and the JSON reports how many grains came from the prior, by notch and by area.
Limits (bench/imaging.py, docs/imaging.md): from a mask alone at 96 % coverage the count rests on the
typical area of the 10–20 single pieces a 100-stone image shows; its sampling error is the count's
(±30 % per seed on 400² ellipse packings).
"""
from __future__ import annotations

import cv2
import numpy as np
from scipy import ndimage as ndi
from scipy.spatial import cKDTree

#: a piece that looks merged is split when it holds at least this many typical stone areas
MIN_RATIO = 2.0
#: a piece of at least this many typical stone areas is split whatever its outline (a convex cluster)
#: unless the single stones' spread says a stone that large is plausible (AREA_SIGMAS)
AREA_SPLIT = 2.5
#: ... the area threshold is at least exp(AREA_SIGMAS x robust sd of the single stones' log area)
AREA_SIGMAS = 3.0
#: ... and at most this: at 96 % the single-looking pieces include clusters, which widen their spread
#: (exp(3 s) was 6.4, 7.5, 7.7 and 19 on seeds 8, 5, 12 and 9 of the ellipse packings at 96 %: on seeds
#: 9 and 12 nothing was split)
AREA_SPLIT_MAX = 4.0
#: compactness of the watershed that splits a convex cluster (skimage.segmentation.watershed): 1 per
#: pixel of distance to the marker against 1 per pixel of distance-transform depth
AREA_COMPACTNESS = 1.0
#: pieces that look merged are split by area only where the single-looking pieces' log areas spread by
#: at most this (robust sd): a broader gradation has large single stones that look merged beside small
#: ones, and area / typical splits them (the polygon packings of tests/imaging/indep.py: spread 0.6-1.0)
SIGMA_WIDE = 0.6
#: ... or where the log areas of the single-looking pieces together with the largest stone of each
#: merged-looking piece (dominant_areas) spread by more than this. A large stone of a broad gradation
#: nearly always looks merged (a neighbour's fragment on it), so the singles alone miss it and their
#: spread can be narrow (0.33-0.51 on the polygons at 88-90 % where the stones spread by 0.7-1.0);
#: the largest-stone estimate has its own scatter (its shape factor is the singles' median), which
#: widens the spread of narrow packings too: ellipses 0.30-0.64 at 85-90 % (seeds 1-14), polygons
#: 0.46-1.08, two thirds of them above 0.66
SIGMA_WIDE_LARGEST = 0.66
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
#: the area rule (split convex clusters on area alone) applies where the stones cover at least this
#: share: below it a contact nearly always ends in a mortar pocket that notches the outline, the
#: single-looking pieces include the small stones seen alone (their median 10-15 % below the mean
#: stone on the ellipse packings at 85 %) and the rule split single large stones (+13 % against +9 %
#: at 85 %, seed 1 of 10); above it pockets are rare and convex clusters common (bench/imaging.py)
AREA_RULE_COVERAGE = 0.90
#: separate_grains judges the gradation's spread with the largest stone of each merged-looking piece
#: (size_prior_split(dominant_spread=True)) below this coverage; above it convex clusters sit among the
#: single-looking pieces and widen that spread on the narrow ellipse packings too (0.41-0.85 at 93 %,
#: 0.45-1.18 at 96 %, 8 seeds; at 85-90 % 0.30-0.56 against 0.46-1.08 on the polygons)
DOMINANT_SPREAD_COVERAGE = 0.925
#: photos (segment(), split_by_tone) do not use the area rule: their count already overshoots at
#: 90-93 % (the tone split and PHOTO_K_OFFSET), and the rule added to it (ellipse photos, seeds 1, 3, 4,
#: 9, 10, 11: mean +6.8 against +2.5 % at 90 %, +11.5 against +8.8 % at 93 %)
PHOTO_AREA_RULE = False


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


def typical_area(area, under, on_frame=None, min_singles=MIN_SINGLES, weighted=False, exclude_ratio=AREA_SPLIT):
    """Typical stone area (px) from the pieces (index 0 unused) that look single (under-segmentation
    score below 0.5), are not cut by the image frame and are below ``exclude_ratio`` × the plain
    median of those (a convex cluster is not a sample of one stone; None: no exclusion): their
    median, or with ``weighted`` their area-weighted median (the size with half the single pieces'
    area in smaller ones: it protects large single stones, but undercounts the ellipse packings at
    88-93 % by 8-20 %, so it is not the default). None with fewer than ``min_singles`` such pieces."""
    r = single_sizes(area, under, on_frame, min_singles, exclude_ratio)
    if r is None:
        return None
    a = np.sort(r[0])
    if not weighted:
        return float(np.median(a))
    c = np.cumsum(a)
    return float(a[np.searchsorted(c, 0.5 * c[-1])])


def log_spread(a):
    """The robust spread of log areas: 1.4826 × their median absolute deviation (σ for a log-normal sample)."""
    la = np.log(a)
    return float(1.4826 * np.median(np.abs(la - np.median(la))))


def single_sizes(area, under, on_frame=None, min_singles=MIN_SINGLES, exclude_ratio=AREA_SPLIT):
    """Areas of the single-looking pieces :func:`typical_area` uses, and the robust spread of their
    log (1.4826 × median absolute deviation). None with fewer than ``min_singles``."""
    a = np.asarray(area, float)[1:]
    single = np.asarray(under, float)[1:] < 0.5
    if on_frame is not None:
        single &= ~np.asarray(on_frame, bool)[1:]
    single &= a > 0
    if int(single.sum()) < min_singles:
        return None
    a = a[single]
    if exclude_ratio:
        keep = a < exclude_ratio * np.median(a)
        if int(keep.sum()) >= min_singles:
            a = a[keep]
    return a, log_spread(a)


def area_split_ratio(sigma_log):
    """Area (in typical stone areas) from which a piece is split whatever its outline:
    exp(AREA_SIGMAS × sigma_log) within [AREA_SPLIT, AREA_SPLIT_MAX]."""
    return float(np.clip(np.exp(AREA_SIGMAS * sigma_log), AREA_SPLIT, AREA_SPLIT_MAX))


def area_under_score(area, a_typ, ratio_split):
    """Under-segmentation score from a piece's area alone: 0 up to 1.5 typical areas (rounds to one
    stone), 1 from ``ratio_split`` (split whatever the outline), linear between."""
    r = np.asarray(area, float) / a_typ
    return np.clip((r - 1.5) / max(ratio_split - 1.5, 1e-6), 0.0, 1.0)


def dominant_areas(g, n, area, under, on_frame, dist):
    """Per piece (index 0 unused): the area of the largest stone it can hold, ``min(area, c π peak²)``,
    ``peak`` = the mask's distance-transform maximum inside the piece (the half-width of its widest
    stone: a merged piece's peak is that of the stone it sits in), ``c`` = the median of
    area / (π peak²) over the single-looking pieces inside the frame (the stones' own shape factor:
    1 for disks, about 1.3-2.5 for the elongated polygons). None without single-looking pieces."""
    pk = np.r_[0.0, np.asarray(ndi.maximum(dist, g, np.arange(1, n + 1)), float)]
    single = (np.asarray(under, float)[:n + 1] < 0.5) & ~np.asarray(on_frame, bool)[:n + 1] & (area > 0) & (pk > 0)
    single[0] = False
    if not single.any():
        return None
    c = float(np.median(area[single] / (np.pi * pk[single] ** 2)))
    return np.minimum(c * np.pi * pk ** 2, area.astype(float))


def size_prior_split(g, n, mask, under, *, min_ratio=MIN_RATIO, dist=None, k_offset=0.0, area_rule=True,
                     dominant_spread=False):
    """Split the pieces of ``g`` (labels 1..n) that look merged (``under`` ≥ 0.5) and hold at least
    ``min_ratio`` typical stone areas, or (``area_rule``) hold at least :func:`area_split_ratio`
    typical areas whatever their outline, into round(area / typical - k_offset) pieces (module docstring; photos
    use :data:`PHOTO_K_OFFSET`). ``dominant_spread``: judge the gradation's spread on the single-looking
    pieces *and* the largest stone of each merged-looking one (:func:`dominant_areas`); where it is broad,
    a piece split by area is cut into its largest stone plus typical ones (module docstring).

    Returns (labels 1..m, m, bool per new label: came from a size-prior split, info dict).
    """
    from skimage.segmentation import watershed

    area = np.bincount(g.ravel(), minlength=n + 1)[:n + 1]
    on_frame = np.zeros(n + 1, bool)
    on_frame[np.unique(np.r_[g[0], g[-1], g[:, 0], g[:, -1]])] = True
    info = {"typical_grain_px": None, "n_split_pieces": 0, "n_added_by_size_prior": 0, "n_singles": 0,
            "sigma_log_area": None, "area_split_ratio": None, "n_split_by_area": 0}
    flag = np.zeros(n + 1, bool)
    # the pieces the area rule would split are not samples of one stone; without the rule (photos, masks
    # below AREA_RULE_COVERAGE) the typical area is the plain median, as before the rule
    ss = single_sizes(area, under, on_frame, exclude_ratio=AREA_SPLIT if area_rule else None) if n else None
    if ss is None:
        info["why_not"] = f"fewer than {MIN_SINGLES} single-looking pieces inside the frame: no typical size"
        return g, n, flag, info
    a_typ = float(np.median(ss[0]))
    t_area = area_split_ratio(ss[1])
    info.update(typical_grain_px=a_typ, n_singles=int(ss[0].size), sigma_log_area=round(ss[1], 4),
                area_split_ratio=round(t_area, 4))
    und = np.asarray(under, float)[:n + 1]
    ratio = area / a_typ
    k_all = np.floor(ratio + 0.5 - k_offset).astype(np.int64)
    by_notch = (und >= 0.5) & (ratio >= min_ratio)
    spread, a_dom = ss[1], None
    if dominant_spread:
        if dist is None:
            dist = cv2.distanceTransform(np.ascontiguousarray(mask, np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
        a_dom = dominant_areas(g, n, area, und, on_frame, dist)
        merged = by_notch & ~on_frame
        merged[0] = False
        if a_dom is not None:
            spread = log_spread(np.r_[ss[0], a_dom[merged]])
            info["sigma_log_area_with_largest"] = round(spread, 4)
    # a broad gradation: area / typical does not say how many stones a piece holds (the largest stones'
    # spread only switches it on: it is the wider sample, SIGMA_WIDE_LARGEST)
    broad = ss[1] > SIGMA_WIDE or spread > SIGMA_WIDE_LARGEST
    if broad:
        by_notch[:] = False
        why = (f"the single-looking pieces' log areas spread by {ss[1]:.2f} > {SIGMA_WIDE}" if ss[1] > SIGMA_WIDE else
               f"the single-looking pieces' and the merged-looking pieces' largest stones' log areas spread by "
               f"{spread:.2f} > {SIGMA_WIDE_LARGEST}")
        info["why_not_by_notch"] = why + ": a broad gradation, large stones are not split by area"
    by_area = (ratio >= t_area) if area_rule else np.zeros(n + 1, bool)
    # on area alone (no notch) the piece holds k stones only if it has k typical areas: floor, not round
    k_all = np.where(by_notch, k_all, np.floor(ratio - k_offset).astype(np.int64))
    if broad and ss[1] <= SIGMA_WIDE and a_dom is not None:
        # the singles missed the large stones (only their largest stones' spread is broad): their typical
        # area is a small stone's, and area / typical counts a large stone as several. A piece the area
        # rule splits holds its largest stone (from its peak) and typical stones in the rest
        k_dom = 1 + np.floor((area - a_dom) / a_typ - k_offset).astype(np.int64)
        k_all = np.where(by_notch, k_all, np.minimum(k_all, k_dom))
    cand = np.flatnonzero((by_notch | by_area) & (k_all >= 2))
    cand = cand[cand > 0]
    info["n_split_by_area"] = int(np.count_nonzero(by_area[cand] & ~by_notch[cand]))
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
        k = int(k_all[i])
        yy, xx = np.nonzero(reg)
        pts = np.column_stack([xx, yy]).astype(np.float64)
        cen = kmeans_points(pts, k)
        near = cKDTree(pts).query(cen)[1]  # the piece's pixel nearest each centre is its marker
        markers = np.zeros(reg.shape, np.int32)
        markers[yy[near], xx[near]] = np.arange(1, k + 1)
        # a notched cluster is cut along the distance-transform valleys (through its notches); a convex
        # one (area rule) has no valleys to follow: a compact watershed (Neubert & Protzel 2014) gives
        # its centroidal cells (plain flooding let the marker on the ridge take 5/6 of a 2 x 3 block)
        w = watershed(-dist[sl], markers, mask=reg, compactness=0.0 if by_notch[i] else AREA_COMPACTNESS)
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
