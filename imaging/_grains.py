"""Grain separation (distance transform + marker-controlled watershed) and grain measures.

Separation
----------
Touching aggregates are split where the distance transform of the aggregate mask has a saddle. The
watershed is done by flooding: pixels are visited from the highest distance down and joined to their
neighbours' regions with a union-find; when two regions meet at a saddle of level ``s``, the one with
the lower peak ``p`` survives as a separate grain only if its *dynamic* ``p - s`` is at least
``h`` **and** the neck is narrow, ``s < neck_ratio * p``. The first test is the h-maxima marker
suppression (Vincent & Soille 1991; Soille, *Morphological Image Analysis*, 2003, §6.3.4); the
second stops a broad contact between two grains from counting as one grain and a blunt corner of one
grain from counting as two. Virgin and RAP aggregate are separated each in its own mask, so the phase
boundary between them is always a grain boundary.

Measures (a dict of columns, like scikit-image's ``regionprops_table``)
----------------------------------------------------------------------
``label``, ``phase``, ``area_mm2``, ``eq_diameter_mm`` = sqrt(4 A / π), ``feret_max_mm`` and
``feret_min_mm`` (largest and smallest caliper width of the convex hull of the grain's pixel squares,
by rotating calipers: the minimum over hull-edge directions, the maximum over hull-vertex pairs),
``aspect_ratio`` = feret_max / feret_min (≥ 1), ``orientation_deg`` (major axis of the second moments,
counter-clockwise from +x, in (-90, 90]), ``centroid_x_mm``/``centroid_y_mm`` (from the specimen
centre, y up), ``perimeter_mm`` and ``touches_edge``.
"""
from __future__ import annotations

import cv2
import numpy as np
from scipy import ndimage as ndi

from asphalt_dem.jit import njit

from ._clean import clean_mask
from ._dense import PHOTO_K_OFFSET

#: default marker suppression: dynamic in pixels and in millimetres (the larger applies), neck ratio
H_PX = 1.5
H_MM = 0.0
NECK_RATIO = 0.75
#: markers: every regional maximum of the distance transform with a dynamic of at least this (px)
H_MARKER_PX = 0.5
#: markers on a mask with labelling noise (at least NOISY_HOLES_PER_STONE pin holes per typical stone
#: area, :func:`holes_per_stone`), where the size prior does not run: a regional maximum needs this
#: dynamic. An edge moved by a smooth noise of a few tenths of a pixel moves the distance transform's
#: ridge by as much, and along the long flat ridge of an elongated or rectangular stone that makes
#: maxima of dynamic 0.5-1.5 px, each a piece; the concavity rule keeps their lines (they end on straight
#: edges, 0.56-0.61 > CONCAVITY). Noisy polygon masks at 75 % (tests/imaging/indep.py, seeds 1-8): h 0.5
#: +15.4 %, 0.75 +3.2 %, 1.0 -2.7 %, 1.5 -12.5 % mean; held-out seeds 15-22: +10.4 % -> -1.1 % at 0.75
#: (bench/imaging.py, docs/imaging.md "Noisy masks: the markers' dynamic")
H_MARKER_NOISY_PX = 0.75
#: a mask is taken as carrying labelling noise when clean_mask filled at least this many pin holes per
#: typical stone area (pi w^2): noisy polygon masks 0.56-0.89 at 75 %, 0.92-1.37 at 85 %; the clean
#: ellipse, polygon and make_mosaic packings 0-0.04 (seeds 1-8 and 15-22, 75-96 %)
NOISY_HOLES_PER_STONE = 0.2


def holes_per_stone(cinfo, area_px):
    """Pin holes filled by clean_mask per typical stone area (pi w^2, w = the stones' half-width)."""
    w = float(cinfo.get("half_width_px") or 0.0)
    if w <= 0 or area_px <= 0:
        return 0.0
    return float(cinfo.get("n_holes_filled", 0)) / (area_px / (np.pi * w * w))


#: method 'auto' uses the concavity rule when the aggregate covers more than this share of the
#: specimen (a dense packing, where broad contacts are the rule) and the neck rule below it (a mix,
#: where a broad neck is more often a rough stone than two stones)
DENSE_COVERAGE = 0.70


def choose_method(method, coverage):
    """'neck' or 'concavity' for ``method`` ('auto' decides by ``coverage``)."""
    if method == "auto":
        return "concavity" if coverage > DENSE_COVERAGE else "neck"
    if method not in ("concavity", "neck"):
        raise ValueError(f"unknown separation method {method!r}")
    return method


#: a watershed line between two pieces is a real contact when the mask is concave where the line
#: meets the background: the share of mask pixels in a disk there is at least this (0.5 = a straight
#: edge, 2/3 = a 240° notch, the wedge of mortar left where two stones meet)
CONCAVITY = 0.55


@njit()
def _find(parent, i):
    # root with path halving
    while parent[i] != i:
        parent[i] = parent[parent[i]]
        i = parent[i]
    return i


@njit()
def _flood(dist, order, h, neck_ratio):
    """Union-find flooding watershed on ``dist`` (float32, 0 outside) visiting ``order`` (flat indices,
    decreasing distance). Returns an int32 flat label array (1..m, 0 outside) and each label's peak."""
    rows, cols = dist.shape
    n = rows * cols
    flat = dist.ravel()
    parent = np.full(n, -1, np.int64)
    peak = np.zeros(n, np.float32)
    roots = np.empty(8, np.int64)
    for k in range(order.size):
        p = order[k]
        level = flat[p]
        r, c = p // cols, p % cols
        nr = 0
        best = -1
        bestd = -1.0
        for dr in range(-1, 2):
            rr = r + dr
            if rr < 0 or rr >= rows:
                continue
            for dc in range(-1, 2):
                cc = c + dc
                if (dr == 0 and dc == 0) or cc < 0 or cc >= cols:
                    continue
                q = rr * cols + cc
                if parent[q] < 0:
                    continue
                if flat[q] > bestd:  # steepest-ascent neighbour decides where p goes
                    bestd = flat[q]
                    best = q
                rq = _find(parent, q)
                dup = False
                for t in range(nr):
                    if roots[t] == rq:
                        dup = True
                        break
                if not dup:
                    roots[nr] = rq
                    nr += 1
        if nr == 0:  # a new regional maximum
            parent[p] = p
            peak[p] = level
            continue
        # merge insignificant regions into the highest one they meet (h-maxima + neck test)
        main = roots[0]
        for t in range(1, nr):
            if peak[roots[t]] > peak[main]:
                main = roots[t]
        for t in range(nr):
            q = roots[t]
            if q == main:
                continue
            if peak[q] - level < h or level >= neck_ratio * peak[q]:
                parent[q] = main
        parent[p] = _find(parent, best)
    out = np.zeros(n, np.int32)
    # compact labels 1..m; the first pixel of a label in the (decreasing) order is its peak
    remap = np.zeros(n, np.int32)
    peaks = np.zeros(order.size + 1, np.float32)
    m = 0
    for k in range(order.size):
        p = order[k]
        rt = _find(parent, p)
        if remap[rt] == 0:
            m += 1
            remap[rt] = m
            peaks[m] = flat[p]
        out[p] = remap[rt]
    return out, peaks[:m + 1]


def _descending_order(dist):
    """Flat indices of the pixels with dist > 0, highest first (radix sort of dist quantized to 1/16 px)."""
    flat = dist.ravel()
    idx = np.flatnonzero(flat > 0)
    q = np.minimum(flat[idx] * 16.0, 65535.0).astype(np.uint16)
    return idx[np.argsort(np.uint16(65535) - q, kind="stable")].astype(np.int64)


def watershed_split(mask, h_px=H_PX, neck_ratio=NECK_RATIO, smooth_px=0.0):
    """Split a binary mask into grains. Returns int32 labels (rows, cols), 0 outside the mask."""
    mask = np.ascontiguousarray(mask, dtype=np.uint8)
    if not mask.any():
        return np.zeros(mask.shape, np.int32)
    dist = cv2.distanceTransform(mask, cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    if smooth_px > 0:
        dist = cv2.GaussianBlur(dist, (0, 0), smooth_px) * (mask > 0)
    order = _descending_order(dist)
    return _flood(np.ascontiguousarray(dist, np.float32), order, np.float32(h_px),
                  np.float32(neck_ratio))[0].reshape(mask.shape)


def separate_grains(labels, pixel_mm=None, *, h_px=H_PX, h_mm=H_MM, neck_ratio=NECK_RATIO,
                    min_area_px=4, frag_px=30, method="auto", concavity=CONCAVITY, return_scores=False,
                    size_prior="auto", area_rule="auto", clean=True, dominant_spread="auto", flush="auto",
                    noisy_markers=True):
    """Separate touching aggregates of a phase label image into grains.

    Parameters
    ----------
    labels : uint8 (rows, cols), phase ids (2 virgin aggregate, 3 RAP aggregate are split).
    pixel_mm : pixel size, used with ``h_mm``.
    method : 'concavity' (:func:`split_mask`: h-maxima markers, contacts kept where the mask is
        notched; holds the count in dense packings), 'neck' (a saddle above ``neck_ratio`` × the
        smaller peak, or a dynamic below ``h_px``, merges two pieces) or 'auto' (default: concavity
        when the aggregate covers more than :data:`DENSE_COVERAGE` of the specimen, else neck).
    h_px, h_mm : minimum dynamic (peak minus saddle of the distance transform) of a separate grain
        ('neck'), or of a grain inside a packed cluster ('concavity').
    neck_ratio : ('neck') a saddle higher than this fraction of the smaller grain's peak merges the two.
    concavity : ('concavity') the notch level that makes a watershed line a contact.
    min_area_px : grains smaller than this many pixels are dropped (left as their phase, grain 0).
    frag_px : a watershed piece smaller than this many pixels that touches another grain of the same
        phase is merged into it (a fragment, not a grain); an isolated one stays a grain.
    return_scores : also return the per-grain uncertainty (``over_seg``, ``under_seg``, 0..1), the
        ``size_prior_split`` flag per grain and the ``size_prior`` summary.
    size_prior : ('concavity') split pieces that look merged by size-adaptive markers
        (:func:`imaging._dense.size_prior_split`): True, False, or 'auto' (default: where the stones
        cover at least :data:`imaging._dense.PRIOR_COVERAGE` of the specimen).
    area_rule : with the size prior, also split pieces of at least
        :func:`imaging._dense.area_split_ratio` typical areas whatever their outline (convex clusters):
        True, False or 'auto' (default: where the stones cover at least
        :data:`imaging._dense.AREA_RULE_COVERAGE`).
    dominant_spread : with the size prior, judge whether the gradation is broad on the single-looking
        pieces and the largest stone of each merged-looking piece
        (:func:`imaging._dense.size_prior_split`): True, False or 'auto' (default: below
        :data:`imaging._dense.DOMINANT_SPREAD_COVERAGE`).
    flush : ('concavity') move the lines onto flush contacts (:mod:`imaging._flush`): cut pieces along
        the chord between two notches of their own outline, then merge pieces whose union is one convex
        stone cut across. 'split_merge' (both, in this order), 'split', 'merge', False, or 'auto'
        (default: both where the stones cover less than :data:`imaging._flush.FLUSH_COVERAGE`).
    clean : drop specks (and, if asked there, fill pin holes) of each phase's mask before splitting it
        (:func:`imaging._clean.clean_mask`; the grains are cut back to the given mask).
    noisy_markers : ('concavity', where the size prior does not run) on a mask that carries labelling
        noise — ``clean`` filled at least :data:`NOISY_HOLES_PER_STONE` pin holes per typical stone
        area — the markers need a dynamic of :data:`H_MARKER_NOISY_PX` instead of
        :data:`H_MARKER_PX` (the scores' ``mask_clean`` gives ``holes_per_stone``, ``noisy`` and
        ``h_marker_px`` per phase). False: always :data:`H_MARKER_PX`.

    Returns
    -------
    grains : int32 (rows, cols), grain ids 1..n (0 for mortar, void, outside).
    grain_phase : int8 (n + 1,), the phase of each grain id (index 0 unused, = 0).
    scores : (with ``return_scores``) dict of arrays (n + 1,).
    """
    from ._dense import AREA_RULE_COVERAGE, DOMINANT_SPREAD_COVERAGE, PRIOR_COVERAGE

    agg = (labels == 2) | (labels == 3)
    coverage = float(agg.sum()) / max(int((labels > 0).sum()), 1)
    method = choose_method(method, coverage)
    if size_prior == "auto":
        size_prior = coverage >= PRIOR_COVERAGE
    if area_rule == "auto":
        area_rule = coverage >= AREA_RULE_COVERAGE
    if dominant_spread == "auto":
        dominant_spread = coverage < DOMINANT_SPREAD_COVERAGE
    if flush is True:  # as size_prior=True: on, in the default order
        flush = "split_merge"
    if flush not in ("auto", False, None, "split", "merge", "split_merge", "merge_split"):
        raise ValueError(f"separate_grains: flush must be 'auto', False, True, 'split', 'merge', 'split_merge' or "
                         f"'merge_split', not {flush!r}")
    if flush == "auto":
        from ._flush import FLUSH_COVERAGE

        flush = "split_merge" if coverage < FLUSH_COVERAGE else False
    h = max(h_px, (h_mm / pixel_mm) if (pixel_mm and h_mm) else 0.0)
    grains = np.zeros(labels.shape, np.int32)
    phases = [0]
    over, under, prior = [0.0], [0.0], [False]
    prior_info = {"used": bool(size_prior and method == "concavity"), "n_added_by_size_prior": 0,
                  "typical_grain_px": {}, "area_rule": bool(area_rule and size_prior and method == "concavity"),
                  "n_split_by_area": 0, "area_split_ratio": {}, "n_singles": {}}
    clean_info = {"n_holes_filled": 0, "n_specks": 0, "half_width_px": {}}
    flush_used = bool(flush and method == "concavity")
    flush_info = {"used": flush_used, "mode": flush if flush_used else "off", "n_chord_cuts": 0,
                  "n_convex_merges": 0}
    nxt = 0
    for ph in (2, 3):
        m = labels == ph
        if not m.any():
            continue
        m_given = m
        if clean:
            mc, cinfo = clean_mask(m)
            m = mc > 0
            for k in ("n_holes_filled", "n_specks"):
                clean_info[k] += cinfo[k]
            clean_info["half_width_px"][str(ph)] = cinfo["half_width_px"]
        h_marker = H_MARKER_PX
        if clean:  # labelling noise: pin holes; where the size prior is off, markers above the ridge noise
            hps = holes_per_stone(cinfo, int(m.sum()))
            noisy = hps >= NOISY_HOLES_PER_STONE
            clean_info.setdefault("holes_per_stone", {})[str(ph)] = round(hps, 3)
            clean_info.setdefault("noisy", {})[str(ph)] = bool(noisy)
            if noisy and noisy_markers and not size_prior and method == "concavity":
                h_marker = H_MARKER_NOISY_PX
        # the markers' dynamic, where markers are used (the neck watershed below 70 % coverage has none)
        clean_info.setdefault("h_marker_px", {})[str(ph)] = h_marker if method == "concavity" else None
        if method == "concavity":
            g, sc = split_mask(m, h_px=h_marker, concavity=concavity, h_interior_px=h, frag_px=frag_px,
                               size_prior=size_prior, area_rule=area_rule, dominant_spread=dominant_spread, flush=flush)
        else:
            g = watershed_split(m, h, neck_ratio)
            sc = None
        n = int(g.max())
        if n == 0:
            continue
        o = sc["over_seg"] if sc else np.zeros(n + 1)
        u = sc["under_seg"] if sc else np.zeros(n + 1)
        f = sc.get("size_prior_split", np.zeros(n + 1, bool)) if sc else np.zeros(n + 1, bool)
        if sc and "flush" in sc:
            for k in ("n_chord_cuts", "n_convex_merges"):
                flush_info[k] += sc["flush"][k]
        if sc and "size_prior" in sc:
            prior_info["n_added_by_size_prior"] += sc["size_prior"]["n_added_by_size_prior"]
            prior_info["typical_grain_px"][str(ph)] = sc["size_prior"]["typical_grain_px"]
            prior_info["n_split_by_area"] += sc["size_prior"].get("n_split_by_area", 0)
            prior_info["area_split_ratio"][str(ph)] = sc["size_prior"].get("area_split_ratio")
            prior_info["n_singles"][str(ph)] = sc["size_prior"].get("n_singles", 0)
            prior_info.setdefault("sigma_log_area", {})[str(ph)] = sc["size_prior"].get("sigma_log_area")
            if "why_not_by_notch" in sc["size_prior"]:
                prior_info.setdefault("why_not_by_notch", {})[str(ph)] = sc["size_prior"]["why_not_by_notch"]
            if "sigma_log_area_with_largest" in sc["size_prior"]:
                prior_info.setdefault("sigma_log_area_with_largest", {})[str(ph)] = \
                    sc["size_prior"]["sigma_log_area_with_largest"]
            if "why_not" in sc["size_prior"]:
                prior_info.setdefault("why_not", {})[str(ph)] = sc["size_prior"]["why_not"]
        if min_area_px > 1:
            area = np.bincount(g.ravel(), minlength=n + 1)
            keep = area >= min_area_px
            keep[0] = False
            newid = np.zeros(n + 1, np.int32)
            newid[keep] = np.arange(1, int(keep.sum()) + 1, dtype=np.int32)
            g = newid[g]
            o, u, f = np.r_[0.0, o[keep]], np.r_[0.0, u[keep]], np.r_[False, f[keep]]
            n = int(keep.sum())
        if method == "neck":
            g, n = _merge_fragments(g, n, frag_px)
            o = np.zeros(n + 1)
            f = np.zeros(n + 1, bool)
            if return_scores:  # the notch disk scaled to the grains, as split_mask does
                d = cv2.distanceTransform(m.astype(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
                pk = ndi.maximum(d, g, np.arange(1, n + 1)) if n else np.zeros(0)
                rho = float(np.clip(0.3 * np.median(pk), 3.0, 10.0)) if n else 3.0
                u = under_seg_scores(g, n, m, rho)
            else:
                u = np.zeros(n + 1)
        if clean:  # filled pin holes go back to their phase: the grains lie on the given mask
            g = np.where(m_given, g, 0)
        sel = g > 0
        grains[sel] = g[sel] + nxt
        phases.extend([ph] * n)
        over.extend(o[1:n + 1].tolist())
        under.extend(u[1:n + 1].tolist())
        prior.extend(np.asarray(f, bool)[1:n + 1].tolist())
        nxt += n
    if return_scores:
        return grains, np.asarray(phases, np.int8), {"over_seg": np.asarray(over), "under_seg": np.asarray(under),
                                                     "size_prior_split": np.asarray(prior, bool),
                                                     "size_prior": prior_info, "method": method,
                                                     "mask_clean": clean_info, "flush": flush_info}
    return grains, np.asarray(phases, np.int8)


def _merge_fragments(g, n, frag_px):
    """Merge pieces below ``frag_px`` pixels into the neighbour they touch most; renumber 1..m."""
    if n == 0 or frag_px <= 0:
        return g, n
    area = np.bincount(g.ravel(), minlength=n + 1)
    small = np.flatnonzero((area < frag_px) & (np.arange(n + 1) > 0))
    if small.size == 0:
        return g, n
    target = np.arange(n + 1, dtype=np.int32)
    objs = ndi.find_objects(g)
    ker = np.ones((3, 3), np.uint8)
    rows, cols = g.shape
    for k in small:
        sl = objs[k - 1]
        if sl is None:
            continue
        r0, r1 = max(sl[0].start - 1, 0), min(sl[0].stop + 1, rows)
        c0, c1 = max(sl[1].start - 1, 0), min(sl[1].stop + 1, cols)
        sub = g[r0:r1, c0:c1]
        m = (sub == k).astype(np.uint8)
        ring = (cv2.dilate(m, ker) > 0) & (m == 0)
        nb = sub[ring]
        nb = nb[(nb > 0) & (nb != k)]
        if nb.size:
            target[k] = np.bincount(nb).argmax()
    # resolve chains (a fragment merged into another fragment)
    for _ in range(4):
        target = target[target]
    g = target[g]
    present = np.zeros(n + 1, bool)
    present[np.unique(g)] = True
    present[0] = False
    newid = np.zeros(n + 1, np.int32)
    newid[present] = np.arange(1, int(present.sum()) + 1, dtype=np.int32)
    return newid[g], int(present.sum())


def _calipers(hull):
    """Max and min caliper width of a convex polygon (hull vertices (N, 2), counter- or clockwise)."""
    if len(hull) == 1:
        return 0.0, 0.0
    d = hull[:, None, :] - hull[None, :, :]
    fmax = float(np.sqrt((d ** 2).sum(-1)).max())
    if len(hull) == 2:
        return fmax, 0.0
    e = np.roll(hull, -1, axis=0) - hull
    L = np.hypot(e[:, 0], e[:, 1])
    ok = L > 0
    e, L, base = e[ok], L[ok], hull[ok]
    nrm = np.column_stack([-e[:, 1], e[:, 0]]) / L[:, None]
    # distance of every vertex from each edge line; the width for that edge is the largest
    w = np.abs(((hull[None, :, :] - base[:, None, :]) * nrm[:, None, :]).sum(-1)).max(axis=1)
    return fmax, float(w.min())


_CORNERS = np.array([[-0.5, -0.5], [0.5, -0.5], [0.5, 0.5], [-0.5, 0.5]])


def measure_grains(grains, pixel_mm, grain_phase=None, center_px=None):
    """Per-grain measures as a dict of columns (numpy arrays, one entry per grain id 1..n).

    ``grains`` int (rows, cols), ids 1..n (0 none); ``pixel_mm`` the pixel size; ``grain_phase`` the
    phase of each id (from :func:`separate_grains`); ``center_px`` (column, row) for centroids in mm.
    """
    n = int(grains.max()) if grains.size else 0
    cols = {k: np.zeros(n) for k in ("area_mm2", "eq_diameter_mm", "feret_max_mm", "feret_min_mm",
                                      "aspect_ratio", "orientation_deg", "centroid_x_mm", "centroid_y_mm",
                                      "perimeter_mm")}
    cols["label"] = np.arange(1, n + 1, dtype=np.int32)
    cols["phase"] = (np.asarray(grain_phase[1:n + 1], np.int8) if grain_phase is not None
                     else np.zeros(n, np.int8))
    cols["touches_edge"] = np.zeros(n, bool)
    if n == 0:
        return cols
    if center_px is None:
        center_px = ((grains.shape[1] - 1) / 2.0, (grains.shape[0] - 1) / 2.0)
    area = np.bincount(grains.ravel(), minlength=n + 1)[1:].astype(np.float64)
    objs = ndi.find_objects(grains)
    for i, sl in enumerate(objs):
        if sl is None:
            continue
        sub = (grains[sl] == i + 1)
        r0, c0 = sl[0].start, sl[1].start
        if sl[0].start == 0 or sl[1].start == 0 or sl[0].stop == grains.shape[0] or sl[1].stop == grains.shape[1]:
            cols["touches_edge"][i] = True
        u8 = sub.astype(np.uint8)
        cnts, _ = cv2.findContours(u8, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
        pts = np.concatenate([c[:, 0, :] for c in cnts]).astype(np.float64)
        hull = cv2.convexHull(pts.astype(np.float32))[:, 0, :].astype(np.float64)
        corners = (hull[:, None, :] + _CORNERS[None]).reshape(-1, 2)
        hull = cv2.convexHull(corners.astype(np.float32))[:, 0, :].astype(np.float64)
        fmax, fmin = _calipers(hull)
        cols["feret_max_mm"][i] = fmax * pixel_mm
        cols["feret_min_mm"][i] = fmin * pixel_mm
        cols["perimeter_mm"][i] = sum(cv2.arcLength(c, True) for c in cnts) * pixel_mm
        # second moments (x right, y up)
        yy, xx = np.nonzero(sub)
        xx = xx + c0
        yy = yy + r0
        mx, my = xx.mean(), yy.mean()
        dx, dy = xx - mx, -(yy - my)
        sxx, syy, sxy = (dx * dx).mean(), (dy * dy).mean(), (dx * dy).mean()
        cols["orientation_deg"][i] = np.degrees(0.5 * np.arctan2(2 * sxy, sxx - syy))
        cols["centroid_x_mm"][i] = (mx - center_px[0]) * pixel_mm
        cols["centroid_y_mm"][i] = -(my - center_px[1]) * pixel_mm
    cols["area_mm2"] = area * pixel_mm ** 2
    cols["eq_diameter_mm"] = np.sqrt(4.0 * cols["area_mm2"] / np.pi)
    with np.errstate(divide="ignore", invalid="ignore"):
        cols["aspect_ratio"] = np.where(cols["feret_min_mm"] > 0, cols["feret_max_mm"] / cols["feret_min_mm"], 1.0)
    o = cols["orientation_deg"]
    cols["orientation_deg"] = np.where(o <= -90.0, o + 180.0, o)
    return cols


def _pairs(g):
    """Adjacent label pairs (4-neighbours, both > 0, different): arrays a < b and the two flat pixel indices."""
    rows, cols = g.shape
    out_a, out_b, out_p, out_q = [], [], [], []
    for a, b, dr, dc in ((g[:, :-1], g[:, 1:], 0, 1), (g[:-1, :], g[1:, :], 1, 0)):
        r, c = np.nonzero((a != b) & (a > 0) & (b > 0))
        va, vb = a[r, c], b[r, c]
        out_a.append(np.minimum(va, vb))
        out_b.append(np.maximum(va, vb))
        out_p.append(r * cols + c)
        out_q.append((r + dr) * cols + c + dc)
    return np.concatenate(out_a), np.concatenate(out_b), np.concatenate(out_p), np.concatenate(out_q)


def split_by_tone(mask, image, *, h_px=H_PX, neck_ratio=NECK_RATIO, tone_z=5.0, frag_px=30, h_min_px=0.5,
                  rule="concavity", concavity=CONCAVITY, scores=None, size_prior=False,
                  area_rule=False):
    """Split touching stones with the distance transform *and* their tones.

    The mask is first split at every saddle of the distance transform with a dynamic of at least
    ``h_min_px`` (no neck test). Two adjacent pieces are then merged back when the tests of
    :func:`watershed_split` say they are one grain (dynamic below ``h_px`` or saddle >= ``neck_ratio``
    × the smaller peak) **and** the colour does not jump across their shared boundary: the mean
    difference of the colours 2 px inside each piece, across the boundary, is below ``tone_z`` standard
    errors (the same stone seen in two pieces; smooth shading across one stone does not jump). A broad
    contact between two stones of different tone — common in a dense packing — stays a grain boundary. ``image`` is (rows, cols) or (rows, cols, C) float.

    Returns int32 labels 1..n (0 outside the mask).
    """
    mask = np.ascontiguousarray(mask, dtype=np.uint8)
    if not mask.any():
        if scores is not None:
            scores["over_seg"] = scores["under_seg"] = np.zeros(1)
        return np.zeros(mask.shape, np.int32)
    dist = cv2.distanceTransform(mask, cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    flat = dist.ravel()
    order = _descending_order(dist)
    g, peak = _flood(np.ascontiguousarray(dist, np.float32), order, np.float32(h_min_px), np.float32(1e9))
    g = g.reshape(mask.shape)
    n = int(peak.size - 1)
    a, b, p, q = _pairs(g)
    if n <= 1 or a.size == 0:
        g, n = _merge_fragments(g, n, frag_px) if n > 1 else (g, n)
        if scores is not None:
            scores["over_seg"] = np.zeros(n + 1)
            scores["under_seg"] = under_seg_scores(g, n, mask, 3.0)
        return g
    key = a.astype(np.int64) * (n + 1) + b
    ukey, inv = np.unique(key, return_inverse=True)
    pa, pb = ukey // (n + 1), ukey % (n + 1)
    saddle = np.zeros(ukey.size)
    np.maximum.at(saddle, inv, np.minimum(flat[p], flat[q]))
    peak = peak.astype(float)
    low = np.minimum(peak[pa], peak[pb])
    if rule == "concavity":
        # one stone seen in two pieces unless the mask is notched where their line meets the background
        _, _, conc, _, dyn, rho = contact_scores(g, n, mask, dist, peak)
        interior = np.isnan(conc)
        broad = np.where(interior, dyn < h_px, np.nan_to_num(conc) < concavity)
    else:
        broad = (saddle >= neck_ratio * low) | (low - saddle < h_px)
        rho = float(np.clip(0.3 * np.median(peak[1:]), 3.0, 10.0))
    img = image if image.ndim == 3 else image[..., None]
    rows, cols = g.shape
    gl = g.ravel()
    # tone jump across each shared boundary: colours 2 px inside each piece, across the boundary
    # (so blur at the contact does not hide it, and a smooth shading across one stone does not count)
    step = np.where(q - p == 1, 1, cols)
    p2, q2 = p - 2 * step + step, q + step  # one more pixel away on each side: p-1*step, q+1*step
    ok = (p2 >= 0) & (q2 < rows * cols)
    p2, q2 = np.where(ok, p2, p), np.where(ok, q2, q)
    same = (gl[p2] == gl[p]) & (gl[q2] == gl[q])
    same &= (step == cols) | ((p2 % cols) < (p % cols)) & ((q2 % cols) > (q % cols))
    sign = np.where(gl[p] == pa[inv], 1.0, -1.0)
    npair = np.bincount(inv[same], minlength=ukey.size).astype(float)
    diff = np.zeros(ukey.size)
    for c in range(img.shape[2]):
        v = img[..., c].ravel()
        d = (v[p2[same]].astype(np.float64) - v[q2[same]]) * sign[same]
        s1 = np.bincount(inv[same], weights=d, minlength=ukey.size)
        s2 = np.bincount(inv[same], weights=d * d, minlength=ukey.size)
        m = s1 / np.maximum(npair, 1)
        sd = np.sqrt(np.maximum(s2 / np.maximum(npair, 1) - m * m, 1e-12))
        diff = np.maximum(diff, np.abs(m) / (sd / np.sqrt(np.maximum(npair, 1))))
    diff[npair < 3] = 0.0  # too short a boundary to judge: the distance-transform tests decide
    merge = broad & (diff < tone_z)
    lut0, m2 = _union_labels(g, n, pa, pb, merge)
    g2 = lut0[g]
    g3, m3 = _merge_fragments(g2, m2, frag_px)
    if scores is not None:  # per-grain uncertainty, as split_mask gives it
        over = np.zeros(m3 + 1)
        lut = np.zeros(m2 + 1, np.int64)
        lut[g2.ravel()] = g3.ravel()  # grain before -> after the fragment merge (one value per grain)
        lut = lut[lut0]
        kept = ~merge & (lut[pa] != lut[pb])
        if rule == "neck":  # closeness of a kept saddle to the merge line
            close = np.clip(1.0 - (neck_ratio - saddle / np.maximum(low, 1e-6)) / 0.1, 0, 1)
            close = np.where(diff >= tone_z, 0.0, close)
            for arr in (lut[pa][kept], lut[pb][kept]):
                np.maximum.at(over, arr, close[kept])
        if rule == "concavity":
            close = np.where(interior, np.clip(1.0 - (dyn - h_px) / h_px, 0, 1),
                             np.clip(1.0 - (np.nan_to_num(conc) - concavity) / 0.1, 0, 1))
            close = np.where(diff >= tone_z, 0.0, close)  # a colour jump is a sure boundary
            for arr in (lut[pa][kept], lut[pb][kept]):
                np.maximum.at(over, arr, close[kept])
        scores["over_seg"] = over
        scores["under_seg"] = under_seg_scores(g3, m3, mask, rho)
        if rule == "concavity" and size_prior:
            g3, m3, sc = _apply_size_prior(g3, m3, mask, scores, rho, dist, PHOTO_K_OFFSET, area_rule)
            scores.update(sc)
    elif rule == "concavity" and size_prior:
        sc = {"over_seg": np.zeros(m3 + 1), "under_seg": under_seg_scores(g3, m3, mask, rho)}
        g3, m3, sc = _apply_size_prior(g3, m3, mask, sc, rho, dist, PHOTO_K_OFFSET, area_rule)
    return g3


# ------------------------------------------------------------------ dense packings: convexity merging

def _hull_of(points):
    """Convex hull vertices (K, 2) float32 of points (N, 2); area and perimeter of the digital shape it
    bounds (hull of the pixel centres grown by half a pixel: A + P/2 + π/4)."""
    h = cv2.convexHull(np.ascontiguousarray(points, np.float32))[:, 0, :]
    if len(h) < 3:
        L = float(np.hypot(*(h[-1] - h[0]))) if len(h) == 2 else 0.0
        return h, L + 1.0
    return h, float(cv2.contourArea(h)) + 0.5 * float(cv2.arcLength(h, True)) + np.pi / 4


def piece_hulls(g, n):
    """Per label 1..n: convex-hull vertices of its pixel centres (global x, y) and its pixel area."""
    objs = ndi.find_objects(g, max_label=n)
    hulls = [None] * (n + 1)
    area = np.bincount(g.ravel(), minlength=n + 1)[:n + 1].astype(np.float64)
    for i, sl in enumerate(objs, start=1):
        if sl is None:
            continue
        sub = (g[sl] == i).astype(np.uint8)
        cnts, _ = cv2.findContours(sub, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
        pts = np.concatenate([c[:, 0, :] for c in cnts]).astype(np.float32)
        pts[:, 0] += sl[1].start
        pts[:, 1] += sl[0].start
        hulls[i] = _hull_of(pts)[0]
    return hulls, area


def adjacency(g, n, dist):
    """Adjacent label pairs (pa < pb), the saddle (highest distance-transform level along their shared
    boundary) and the boundary length in pixel pairs."""
    a, b, p, q = _pairs(g)
    if a.size == 0:
        z = np.zeros(0, np.int64)
        return z, z, np.zeros(0), np.zeros(0)
    flat = dist.ravel()
    key = a.astype(np.int64) * (n + 1) + b
    ukey, inv = np.unique(key, return_inverse=True)
    saddle = np.zeros(ukey.size)
    np.maximum.at(saddle, inv, np.minimum(flat[p], flat[q]))
    return ukey // (n + 1), ukey % (n + 1), saddle, np.bincount(inv).astype(float)


#: two pieces are one grain when their union is at least this convex (area / convex-hull area)
SOLIDITY_MERGE = 0.90


def convex_merge(g, n, dist, *, solidity=SOLIDITY_MERGE, allowed=None):
    """Merge adjacent pieces of an over-segmented grain map while their union stays convex.

    Agglomerative: the adjacent pair whose union is the most convex is merged first (hull of the union
    = hull of the two hulls), its neighbours re-scored, until no union reaches ``solidity``. A stone
    split at a spurious saddle merges back (its pieces make a convex whole); two stones pressed together
    stay apart even along a broad contact, because their union is notched where they meet.
    ``allowed`` (bool per pair, from :func:`adjacency`) can forbid merges (e.g. across a colour jump).

    Returns (labels 1..m, per grain: solidity, best refused union solidity with a neighbour).
    """
    import heapq

    hulls, area = piece_hulls(g, n)
    pa, pb, saddle, length = adjacency(g, n, dist)
    if allowed is None:
        allowed = np.ones(pa.size, bool)
    parent = np.arange(n + 1)
    nbrs = [set() for _ in range(n + 1)]
    forbid = set()
    for i, j, ok in zip(pa.tolist(), pb.tolist(), allowed.tolist()):
        nbrs[i].add(j)
        nbrs[j].add(i)
        if not ok:
            forbid.add((i, j))
    hull_area = np.zeros(n + 1)
    for i in range(1, n + 1):
        if hulls[i] is not None:
            hull_area[i] = _hull_of(hulls[i])[1]
    version = np.zeros(n + 1, np.int64)
    heap = []

    def union_sol(i, j):
        h, ha = _hull_of(np.vstack([hulls[i], hulls[j]]))
        return (area[i] + area[j]) / max(ha, 1.0), h, ha

    def push(i, j):
        if (min(i, j), max(i, j)) in forbid:
            return
        s, _, _ = union_sol(i, j)
        heapq.heappush(heap, (-s, i, j, version[i], version[j]))

    for i in range(1, n + 1):
        for j in nbrs[i]:
            if j > i and hulls[i] is not None and hulls[j] is not None:
                push(i, j)
    while heap:
        s, i, j, vi, vj = heapq.heappop(heap)
        if -s < solidity:
            break
        if version[i] != vi or version[j] != vj or parent[i] != i or parent[j] != j:
            continue
        _, h, ha = union_sol(i, j)
        parent[j] = i
        hulls[i], hull_area[i] = h, ha
        area[i] += area[j]
        version[i] += 1
        nb = (nbrs[i] | nbrs[j]) - {i, j}
        for k in nbrs[j]:
            nbrs[k].discard(j)
            nbrs[k].add(i)
        nbrs[i] = nb
        # a forbidden pair stays forbidden for the merged group
        for k in list(nb):
            if (min(j, k), max(j, k)) in forbid:
                forbid.add((min(i, k), max(i, k)))
        for k in nb:
            if parent[k] == k:
                push(i, k)
    root = np.arange(n + 1)
    for i in range(n + 1):
        r = i
        while parent[r] != r:
            r = parent[r]
        root[i] = r
    keep = (root == np.arange(n + 1))
    keep[0] = False
    newid = np.zeros(n + 1, np.int32)
    newid[keep] = np.arange(1, int(keep.sum()) + 1, dtype=np.int32)
    m = int(keep.sum())
    sol = np.ones(m + 1)
    near = np.zeros(m + 1)
    for i in np.flatnonzero(keep):
        k = newid[i]
        sol[k] = area[i] / max(hull_area[i], 1.0)
        for j in nbrs[i]:
            if parent[j] == j and j != i:
                near[k] = max(near[k], union_sol(i, j)[0])
    return newid[root][g], sol, near


# ------------------------------------------------------ dense packings: concavity-controlled watershed



def disk_kernel(rho):
    """(kernel, k): the disk of radius ``rho`` px (k = its rounded radius, at least 1) as float32 weights that sum
    to 1: its filter gives the share of a mask's pixels in the disk around every pixel."""
    k = max(1, int(round(rho)))
    ker = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * k + 1, 2 * k + 1)).astype(np.float32)
    return ker / ker.sum(), k


def concavity_field(mask, rho):
    """Share of mask pixels within a disk of radius ``rho`` px around every pixel."""
    ker, _ = disk_kernel(rho)
    return cv2.filter2D(np.asarray(mask, np.float32), -1, ker, borderType=cv2.BORDER_REPLICATE)


def contact_scores(g, n, mask, dist, peaks, rho=None):
    """Per adjacent pair of watershed pieces: (pa, pb, concavity at the line's ends (NaN where the line
    does not reach the background), saddle, dynamic of the lower piece), and rho used."""
    if rho is None:
        rho = float(np.clip(0.3 * np.median(peaks[1:]), 3.0, 10.0)) if n else 3.0
    M = concavity_field(mask, rho)
    a, b, p, q = _pairs(g)
    if a.size == 0:
        z = np.zeros(0)
        return z.astype(np.int64), z.astype(np.int64), z, z, z, rho
    key = a.astype(np.int64) * (n + 1) + b
    uk, inv = np.unique(key, return_inverse=True)
    flat = dist.ravel()
    saddle = np.zeros(uk.size)
    np.maximum.at(saddle, inv, np.minimum(flat[p], flat[q]))
    pa, pb = uk // (n + 1), uk % (n + 1)
    bg = (cv2.dilate((np.asarray(mask) == 0).astype(np.uint8), np.ones((3, 3), np.uint8)) > 0).ravel()
    end = bg[p] | bg[q]
    ne = np.bincount(inv[end], minlength=uk.size)
    sm = np.bincount(inv[end], weights=M.ravel()[p[end]], minlength=uk.size)
    with np.errstate(invalid="ignore", divide="ignore"):
        conc = np.where(ne > 0, sm / np.maximum(ne, 1), np.nan)
    dyn = np.minimum(peaks[pa], peaks[pb]) - saddle
    return pa, pb, conc, saddle, dyn, rho


def _union_labels(g, n, pa, pb, merge):
    parent = np.arange(n + 1)

    def find(i):
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    for i, j in zip(pa[merge].tolist(), pb[merge].tolist()):
        ri, rj = find(i), find(j)
        if ri != rj:
            parent[max(ri, rj)] = min(ri, rj)
    root = np.array([find(i) for i in range(n + 1)])
    keep = root == np.arange(n + 1)
    keep[0] = False
    newid = np.zeros(n + 1, np.int32)
    newid[keep] = np.arange(1, int(keep.sum()) + 1, dtype=np.int32)
    return newid[root], int(keep.sum())


def split_mask(mask, *, h_px=H_MARKER_PX, concavity=CONCAVITY, h_interior_px=H_PX, frag_px=30, rho=None,
               size_prior=True, area_rule=False, dominant_spread=False, flush=False):
    """Split a binary aggregate mask into grains, also where they are packed densely.

    1. **Markers**: the regional maxima of the distance transform with a dynamic of at least ``h_px``
       (h-maxima); the watershed by flooding gives one piece per marker (over-segmented on purpose).
    2. **Contacts**: the line between two pieces is kept as a grain boundary when the mask is concave
       where it meets the background (:func:`concavity_field` at the line's end pixels ≥
       ``concavity``; the disk radius adapts to the grains: 0.3 × the median marker height, 3–10 px):
       two stones pressed together leave a notch of mortar there, a stone split at a spurious saddle
       does not (its line ends on a straight or convex edge). A line that never reaches the
       background (pieces inside a packed cluster) is kept when the lower piece's dynamic is at least
       ``h_interior_px``.
    3. Pieces under ``frag_px`` pixels join the neighbour they touch most.
    4. ``size_prior``: pieces that still look merged and hold at least two typical stone areas are
       split by size-adaptive markers (:func:`imaging._dense.size_prior_split`); with ``area_rule``
       also pieces of at least :func:`imaging._dense.area_split_ratio` typical areas that look single.

    Returns (labels int32 1..m, scores dict of per-grain arrays ``over_seg`` and ``under_seg`` in 0..1
    (index 0 unused): ``over_seg`` is high when a kept boundary of the grain was nearly merged (its
    concavity within 0.1 of the threshold), ``under_seg`` when the grain's own outline has a notch as
    deep as a contact (a merged pair is likely) or is far from convex.
    """
    mask = np.ascontiguousarray(mask, dtype=np.uint8)
    if not mask.any():
        return np.zeros(mask.shape, np.int32), {"over_seg": np.zeros(1), "under_seg": np.zeros(1)}
    dist = cv2.distanceTransform(mask, cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    g, peaks = _flood(np.ascontiguousarray(dist, np.float32), _descending_order(dist), np.float32(h_px),
                      np.float32(1e9))
    g = g.reshape(mask.shape)
    n = int(peaks.size - 1)
    pa, pb, conc, saddle, dyn, rho = contact_scores(g, n, mask, dist, peaks.astype(float), rho)
    interior = np.isnan(conc)
    merge = np.where(interior, dyn < h_interior_px, np.nan_to_num(conc) < concavity)
    lut, m = _union_labels(g, n, pa, pb, merge)
    g2 = lut[g]
    # per grain uncertainty from the boundaries it kept
    over = np.zeros(m + 1)
    kept = ~merge & (lut[pa] != lut[pb])
    closeness = np.where(interior, np.clip(1.0 - (dyn - h_interior_px) / h_interior_px, 0, 1),
                         np.clip(1.0 - (np.nan_to_num(conc) - concavity) / 0.1, 0, 1))
    for arr in (lut[pa][kept], lut[pb][kept]):
        np.maximum.at(over, arr, closeness[kept])
    g3, m3 = _merge_fragments(g2, m, frag_px)
    if m3 != m:  # fragments merged: carry the scores to the surviving ids
        o2 = np.zeros(m3 + 1)
        lut3 = np.zeros(m + 1, np.int64)
        lut3[g2.ravel()] = g3.ravel()
        np.maximum.at(o2, lut3, over)
        over = o2
    if flush:
        g3, m3, over, finfo = _apply_flush(g3, m3, mask, dist, rho, over, flush)
    under = under_seg_scores(g3, m3, mask, rho)
    sc = {"over_seg": over, "under_seg": under, "rho_px": rho}
    if flush:
        sc["flush"] = finfo
    if size_prior:
        g3, m3, sc = _apply_size_prior(g3, m3, mask, sc, rho, dist, 0.0, area_rule, dominant_spread)
    sc["over_seg"] = np.maximum(sc["over_seg"], fragment_scores(g3, m3, dist))
    return g3, sc


def _carry(g_old, g_new, m_new, score):
    """Per new label: the largest score of the old labels its pixels had."""
    out = np.zeros(m_new + 1)
    sel = g_new > 0
    np.maximum.at(out, g_new[sel], np.asarray(score)[g_old[sel]])
    return out


def _apply_flush(g, m, mask, dist, rho, over, flush):
    """:mod:`imaging._flush` on a concavity split: cut pieces along chords between their own notches,
    then merge pieces whose union is one convex stone cut across (``flush``: 'split_merge' both in
    this order, 'merge_split' the other way, 'split' or 'merge' one). The scores go with the pixels."""
    from ._flush import chord_split, convex_merge_pairs

    from ._flush import CHORD_PART_PEAK, CHORD_PART_RATIO

    info = {"n_chord_cuts": 0, "n_convex_merges": 0}
    med_peak = float(np.median(ndi.maximum(dist, g, np.arange(1, m + 1)))) if m else 0.0
    if flush in ("split", "split_merge"):
        g2, m2, info["n_chord_cuts"] = chord_split(g, m, rho, min_part_peak=CHORD_PART_PEAK * med_peak, dist=dist,
                                                   part_ratio=CHORD_PART_RATIO)
        over, g, m = _carry(g, g2, m2, over), g2, m2
    if flush in ("merge", "split_merge", "merge_split"):
        g2, m2, info["n_convex_merges"] = convex_merge_pairs(g, m, mask, dist, rho)
        over, g, m = _carry(g, g2, m2, over), g2, m2
    if flush == "merge_split":
        g2, m2, info["n_chord_cuts"] = chord_split(g, m, rho, min_part_peak=CHORD_PART_PEAK * med_peak, dist=dist,
                                                   part_ratio=CHORD_PART_RATIO)
        over, g, m = _carry(g, g2, m2, over), g2, m2
    return g, m, over, info


#: fragment_scores: a grain with area / (pi peak^2) at FRAGMENT_RATIO scores 0, at FRAGMENT_RATIO - 0.4 scores 1
FRAGMENT_RATIO = 0.8


def fragment_scores(g, m, dist):
    """Over-segmentation score per grain (index 0 unused) from its compactness against the mask's
    distance transform: r = area / (π peak²), peak = the highest distance-to-background of the *whole
    mask* inside the grain. A whole convex stone has r ≥ 1 (a disk of radius R: π R², peak R; an
    elongated or angular stone more); a piece cut from a larger stone — by a pin hole's ring of
    maxima, a spurious saddle line — keeps the stone's peak and loses area (half a disk: 0.5). 0 at
    r ≥ :data:`FRAGMENT_RATIO`, 1 at r ≤ FRAGMENT_RATIO − 0.4."""
    out = np.zeros(m + 1)
    if m == 0:
        return out
    area = np.bincount(g.ravel(), minlength=m + 1)[1:m + 1].astype(float)
    peak = np.asarray(ndi.maximum(dist, g, np.arange(1, m + 1)), float)
    r = area / np.maximum(np.pi * peak ** 2, 1e-9)
    out[1:] = np.clip((FRAGMENT_RATIO - r) / 0.4, 0.0, 1.0)
    return out


def _apply_size_prior(g, m, mask, sc, rho, dist, k_offset=0.0, area_rule=False, dominant_spread=False):
    """:func:`imaging._dense.size_prior_split` on a concavity split, with its scores carried over."""
    from ._dense import PRIOR_OVER_SCORE, area_under_score, size_prior_split

    g2, m2, flag, info = size_prior_split(g, m, mask, sc["under_seg"], dist=dist, k_offset=k_offset,
                                          area_rule=area_rule, dominant_spread=dominant_spread)
    sc = dict(sc, size_prior=info)
    if m2 == m:
        sc["size_prior_split"] = np.zeros(m + 1, bool)
        g2 = g
    else:
        over = np.zeros(m2 + 1)
        over[:m + 1] = sc["over_seg"]
        over[flag] = np.maximum(over[flag], PRIOR_OVER_SCORE)
        sc["over_seg"] = over
        sc["under_seg"] = under_seg_scores(g2, m2, mask, rho)
        sc["size_prior_split"] = flag
    if info.get("typical_grain_px"):  # a piece much larger than a typical stone may hold several
        area = np.bincount(g2.ravel(), minlength=m2 + 1)[:m2 + 1]
        au = area_under_score(area, info["typical_grain_px"], info["area_split_ratio"])
        au[0] = 0.0
        sc["under_seg"] = np.maximum(sc["under_seg"], au)
    return g2, m2, sc


def under_seg_scores(g, m, mask, rho):
    """Per grain (index 0 unused): 0..1, high when the grain looks like two merged stones: a notch in
    its own outline (the share of the grain's own pixels in a disk of radius ``rho`` on its edge
    reaching 0.70 → 0, 0.80 → 1; a convex edge stays near 0.5-0.6, a 240° notch is 0.67 and more) or a solidity below 0.93 (0.83 → 1).
    Edges on the image frame do not count."""
    out = np.zeros(m + 1)
    if m == 0:
        return out
    ker, k = disk_kernel(rho)
    rows, cols = g.shape
    objs = ndi.find_objects(g, max_label=m)
    small = np.ones((3, 3), np.uint8)
    for i, sl in enumerate(objs, start=1):
        if sl is None:
            continue
        r0, r1 = max(sl[0].start - k - 1, 0), min(sl[0].stop + k + 1, rows)
        c0, c1 = max(sl[1].start - k - 1, 0), min(sl[1].stop + k + 1, cols)
        own = (g[r0:r1, c0:c1] == i).astype(np.float32)
        Mo = cv2.filter2D(own, -1, ker, borderType=cv2.BORDER_CONSTANT)
        edge = (own > 0) & (cv2.erode(own, small, borderType=cv2.BORDER_REPLICATE) == 0)
        rr, cc = np.nonzero(edge)
        on_frame = (rr + r0 <= 1) | (cc + c0 <= 1) | (rr + r0 >= rows - 2) | (cc + c0 >= cols - 2)
        notch = float(Mo[rr[~on_frame], cc[~on_frame]].max()) if (~on_frame).any() else 0.0
        area = float(own.sum())
        pts = np.column_stack([cc, rr]).astype(np.float32)
        sol = min(1.0, area / max(_hull_of(pts)[1], 1.0)) if len(pts) >= 3 else 1.0
        out[i] = max(np.clip((notch - 0.70) / 0.10, 0, 1), np.clip((0.93 - sol) / 0.1, 0, 1))
    return out
