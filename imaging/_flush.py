"""Flush contacts: moving the watershed's lines onto the straight contacts between convex stones.

Two stones pressed flush along a face leave no valley in the distance transform at the face, so the
flooding's lines do not follow it: a stone is cut by a line that runs from one mortar pocket to
another across it (a piece too many), while a smaller stone flush against a larger one has no
regional maximum of its own and goes into its neighbour's piece (a piece too few). Two steps after
the concavity rule (:func:`imaging._grains.split_mask`) correct both where the geometry says so:

1. :func:`chord_split` — a piece whose own outline has two notches (the ends of a contact) is cut
   along the straight chord between them when the chord lies inside it and both parts are convex:
   a flush contact between two convex stones is such a chord.
2. :func:`convex_merge_pairs` — two adjacent pieces are merged when their line crosses the
   distance-transform ridge (saddle near the lower peak), the union of the two has no notch of its
   own where the line meets the mortar (the notch the whole mask shows there belongs to a third
   stone) and the union is convex: a stone cut across, not two stones.
"""
from __future__ import annotations

import cv2
import numpy as np
from scipy import ndimage as ndi

from ._grains import disk_kernel

#: separate_grains(flush='auto') runs both steps where the stones cover less than this share of the
#: specimen (and more than 70 %, where the concavity rule runs): below the size prior
#: (imaging._dense.PRIOR_COVERAGE), where the watershed's pieces are the count. Where the size prior
#: runs, its statistics (the typical area and the log-area spreads of the single-looking pieces, and
#: the thresholds set on them) are those of the pieces without the steps, and the steps move them
#: across those thresholds: with the steps up to 86.5 % coverage a noisy polygon mask at 85 % (seed 22)
#: went from +2.3 to +37.5 % (its spread with the largest stones from 0.92 to 0.64, under 0.66, so the
#: size prior cut large stones again), the ellipses at 85 % from +3.8 to -5.2 % mean (seeds 15-22; the
#: merges raise the typical area), and the polygons at 85 % did not gain (mean |e| 9.5 -> 9.9 %,
#: seeds 15-22; 10.2 -> 6.0 % on the development seeds 1-8)
FLUSH_COVERAGE = 0.80
#: a point of a piece's outline is a notch when the share of the piece's own pixels in the disk there
#: is at least this (a straight edge scores 0.56-0.61, a 240° notch 0.67). Of the chords between
#: notches of 0.70 (seeds 1-8 at 75 / 85 %, clean polygons, ellipses, make_mosaic, matched to the
#: truth) only a third were true contacts: the others ended on a notch of 0.70-0.73, where a
#: neighbour's fragment meets the stone; the true contacts' weaker end 0.71-0.87 (median 0.73-0.76)
NOTCH = 0.72
#: ... on the piece closed by a disk of this radius (px) first: the bite of a pin hole into the outline
#: (radius 1-2.5 px in the noisy polygon masks) is no contact's end (without it a 300² noisy polygon
#: mask at 75 %, seed 5, went from +17.8 to +22.2 %: three chords between bites; radius 1 kept two)
NOTCH_CLOSE = 2
#: chord_split keeps a cut when both parts have at least this solidity (and more than the piece + 0.02)
PART_SOLIDITY = 0.90
#: a part smaller than this many pixels is not a stone (as frag_px)
PART_MIN_PX = 30
#: ... each part's own inscribed radius at least this many median piece peaks: a stone, not a sliver
#: (the stones a cut recovered had 0.45-0.95, median 0.57-0.77; the slivers and cuts across one stone
#: median 0.29-0.51)
CHORD_PART_PEAK = 0.4
#: ... and each part's own inscribed radius at least this share of the whole mask's distance-transform
#: maximum inside it: a stone flush against another keeps its own width, a sliver of a neighbour cut
#: off by a watershed line lies where the whole mask is wide (recovered stones 0.69-0.74 median,
#: slivers 0.52-0.57, cuts across one stone 0.56-0.68)
CHORD_PART_RATIO = 0.6
#: convex_merge_pairs: saddle / lower peak at least this (the line crosses the ridge, not a valley).
#: Lines between two pieces of one stone (seeds 1-8, 75 / 85 %): saddle / peak 0.76-0.97 (5-95 %),
#: against a median of 0.43-0.74 for true contacts
MERGE_SADDLE = 0.80
#: ... the union's own concavity where the line meets the mortar at most this (no notch of its own):
#: one stone's pieces 0.49-0.74 (5-95 %, median 0.59-0.63), true contacts 0.59-0.91 (median 0.67-0.80)
MERGE_UNION_NOTCH = 0.64
#: ... and the union's solidity at least this (one stone's pieces median 0.89-0.95, true contacts
#: 0.79-0.82). With the three tests, 8 seeds at 75 / 85 %: 36 / 37 of 110 / 152 one-stone lines merged on
#: the polygons against 1 / 3 true contacts; ellipses 27 / 23 against 8 / 18; make_mosaic 8 / 6
#: against 0 / 2. Looser (0.66, 0.90) merges more contacts than pieces on the ellipses at 85 %
MERGE_SOLIDITY = 0.94


def _solidity(own):
    """Pixel area / convex-hull area of the pixel squares (hull of the centres grown by half a pixel)."""
    from ._grains import _hull_of

    cnts, _ = cv2.findContours(own.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    if not cnts:
        return 0.0
    pts = np.concatenate([c[:, 0, :] for c in cnts]).astype(np.float32)
    if len(pts) < 3:
        return 1.0
    return min(1.0, float(own.sum()) / max(_hull_of(pts)[1], 1.0))


def _peak(part):
    """The part's own inscribed radius (px): the maximum of its distance transform."""
    return float(cv2.distanceTransform(part.astype(np.uint8), cv2.DIST_L2, 3).max())


def _notch_apexes(own, ker, rows, cols, r0, c0, max_n=8):
    """The notches of a piece's outline (not on the image frame): per notch, its apex (row, col) in
    the window, the pixel of the largest own share."""
    Mo = cv2.filter2D(own.astype(np.float32), -1, ker, borderType=cv2.BORDER_CONSTANT)
    edge = (own > 0) & (cv2.erode(own.astype(np.uint8), np.ones((3, 3), np.uint8),
                                  borderType=cv2.BORDER_CONSTANT, borderValue=0) == 0)
    rr, cc = np.nonzero(edge)
    frame = (rr + r0 <= 1) | (cc + c0 <= 1) | (rr + r0 >= rows - 2) | (cc + c0 >= cols - 2)
    edge[rr[frame], cc[frame]] = False
    hot = edge & (Mo >= NOTCH)
    if not hot.any():
        return []
    lab, n = ndi.label(cv2.dilate(hot.astype(np.uint8), np.ones((3, 3), np.uint8)) & own.astype(np.uint8) & edge,
                       structure=np.ones((3, 3)))
    if n < 2:
        return []
    best = ndi.maximum_position(Mo * hot, lab, np.arange(1, n + 1))
    val = np.asarray(ndi.maximum(Mo * hot, lab, np.arange(1, n + 1)))
    order = np.argsort(-val)[:max_n]
    return [best[t] for t in order]


def _cut(own, a, b, inside=None):
    """The piece cut along the segment a-b (row, col): (labels of its 4-connected parts, count), or
    None where the segment leaves the piece."""
    n_s = int(np.ceil(2 * np.hypot(b[0] - a[0], b[1] - a[1]))) + 1
    t = np.linspace(0.0, 1.0, n_s)
    r = np.rint(a[0] + t * (b[0] - a[0])).astype(int)
    c = np.rint(a[1] + t * (b[1] - a[1])).astype(int)
    if not (own if inside is None else inside)[r, c].all():
        return None
    cut = own.astype(np.uint8).copy()
    cv2.line(cut, (int(a[1]), int(a[0])), (int(b[1]), int(b[0])), 0, 1, lineType=cv2.LINE_8)
    n, lab = cv2.connectedComponents(cut, connectivity=4)
    return lab, n - 1


def _best_chord(own, ker, rows, cols, r0, c0, dw, *, part_solidity, part_min_px, min_part_peak, part_ratio):
    """The best straight cut of the piece ``own`` (a window at r0, c0 of the image; ``dw`` the whole
    mask's distance transform there or None) between two notches of its own outline: (the smaller
    part's solidity, the labels of the window, the two parts' labels), or None where no chord gives
    two convex parts of stone size."""
    area = int(own.sum())
    if area < 2 * part_min_px:
        return None
    # notches judged on the piece closed by a disk of NOTCH_CLOSE px: a pin hole bitten into the outline
    # (radius 1-2.5 px) is no contact's end, a contact's wedge runs far into the mortar
    closed = own
    if NOTCH_CLOSE > 0:
        kc = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * NOTCH_CLOSE + 1, 2 * NOTCH_CLOSE + 1))
        closed = cv2.morphologyEx(own.astype(np.uint8), cv2.MORPH_CLOSE, kc, borderType=cv2.BORDER_CONSTANT,
                                  borderValue=0) > 0
    apex = _notch_apexes(closed, ker, rows, cols, r0, c0)
    if len(apex) < 2:
        return None
    best = None
    for x in range(len(apex)):
        for y in range(x + 1, len(apex)):
            res = _cut(own, apex[x], apex[y], closed)
            if res is None:
                continue
            lab, n = res
            if n < 2:
                continue
            sizes = np.bincount(lab.ravel(), minlength=n + 1)[1:]
            big = np.argsort(-sizes)[:2] + 1
            if sizes[big[1] - 1] < part_min_px or sizes[big - 1].sum() < 0.97 * area:
                continue
            parts = [lab == t for t in big]
            pk = [_peak(q) for q in parts]
            if min(pk) < min_part_peak:
                continue
            if dw is not None and part_ratio > 0 and \
                    min(pk[t] / max(float(dw[parts[t]].max()), 1e-9) for t in (0, 1)) < part_ratio:
                continue
            s0, s1 = _solidity(parts[0]), _solidity(parts[1])
            sol = min(s0, s1)
            # rank by the more convex part first: a cut that frees one whole stone (a flush contact) beats a
            # diagonal through the middle stone of three, whose two L-shaped parts are each more convex than a
            # two-stone remainder (review: three flush rectangles, the middle one taller, were halved that way)
            key = (max(s0, s1), sol)
            if sol >= part_solidity and (best is None or key > best[3]):
                best = (sol, lab, big, key)
    return best


def _assign_cut(win, own, lab, big, id_a, id_b):
    """Every pixel of ``own`` to the nearer of the two parts (the cut's own pixels included)."""
    part = np.where(lab == big[0], 1, np.where(lab == big[1], 2, 0))
    _, (ir, ic) = ndi.distance_transform_edt(part == 0, return_indices=True)
    near = part[ir, ic]
    win[own & (near == 1)] = id_a
    win[own & (near == 2)] = id_b


def chord_split(g, m, rho, *, part_solidity=PART_SOLIDITY, part_min_px=PART_MIN_PX, min_part_peak=0.0, dist=None,
                part_ratio=0.0, rounds=3):
    """Cut pieces of ``g`` (labels 1..m) along the straight chord between two notches of their own
    outline where the chord lies inside the piece and both parts are convex (solidity at least
    ``part_solidity``, at least ``part_min_px`` pixels each, and more convex than the piece), each part
    at least ``min_part_peak`` px of inscribed radius and (with ``dist``, the whole mask's distance
    transform) at least ``part_ratio`` × the whole mask's distance-transform maximum inside it. Up to
    ``rounds`` rounds (each round may cut both parts of the last: at most 2^rounds − 1 cuts per piece). The
    cut's pixels go to the nearer part. Returns (labels 1..m2, m2, number of cuts)."""
    ker, k = disk_kernel(rho)
    rows, cols = g.shape
    out = g.copy()
    nxt = m
    n_cuts = 0
    todo = list(range(1, m + 1))
    for _ in range(rounds):
        if not todo:
            break
        objs = ndi.find_objects(out, max_label=nxt)
        new_todo = []
        for i in todo:
            sl = objs[i - 1] if i - 1 < len(objs) else None
            if sl is None:
                continue
            r0, r1 = max(sl[0].start - k - 1, 0), min(sl[0].stop + k + 1, rows)
            c0, c1 = max(sl[1].start - k - 1, 0), min(sl[1].stop + k + 1, cols)
            win = out[r0:r1, c0:c1]
            own = win == i
            best = _best_chord(own, ker, rows, cols, r0, c0, None if dist is None else dist[r0:r1, c0:c1],
                               part_solidity=part_solidity, part_min_px=part_min_px, min_part_peak=min_part_peak,
                               part_ratio=part_ratio)
            if best is None or best[0] <= _solidity(own) + 0.02:
                continue
            nxt += 1
            _assign_cut(win, own, best[1], best[2], i, nxt)
            n_cuts += 1
            new_todo += [i, nxt]
        todo = new_todo
    return out, nxt, n_cuts


def convex_merge_pairs(g, m, mask, dist, rho, *, saddle=MERGE_SADDLE, union_notch=MERGE_UNION_NOTCH,
                       solidity=MERGE_SOLIDITY):
    """Merge adjacent pieces of ``g`` whose line crosses the distance-transform ridge (saddle at least
    ``saddle`` × the lower peak), whose union has no notch of its own where the line meets the mortar
    (the union's own share in the disk there at most ``union_notch``) and whose union is convex
    (solidity at least ``solidity``). Lines that do not reach the mortar are left. Greedy, the most
    convex union first, each piece merged at most once per pass, two passes.
    Returns (labels 1..m2, m2, number of merges)."""
    from ._grains import _hull_of, _pairs, _union_labels, piece_hulls

    ker, k = disk_kernel(rho)
    rows, cols = g.shape
    bg = (cv2.dilate((np.asarray(mask) == 0).astype(np.uint8), np.ones((3, 3), np.uint8)) > 0).ravel()
    flat = dist.ravel()
    n_merge = 0
    for _ in range(2):
        a, b, p, q = _pairs(g)
        if a.size == 0:
            break
        key = a.astype(np.int64) * (m + 1) + b
        uk, inv = np.unique(key, return_inverse=True)
        pa, pb = uk // (m + 1), uk % (m + 1)
        sad = np.zeros(uk.size)
        np.maximum.at(sad, inv, np.minimum(flat[p], flat[q]))
        pk = np.r_[0.0, np.asarray(ndi.maximum(dist, g, np.arange(1, m + 1)), float)]
        ok = sad >= saddle * np.minimum(pk[pa], pk[pb])
        end = bg[p] | bg[q]
        has_end = np.bincount(inv[end], minlength=uk.size) > 0
        ok &= has_end
        if not ok.any():
            break
        hulls, area = piece_hulls(g, m)
        objs = ndi.find_objects(g, max_label=m)
        cand = []
        for t in np.flatnonzero(ok):
            i, j = int(pa[t]), int(pb[t])
            if hulls[i] is None or hulls[j] is None:
                continue
            su = (area[i] + area[j]) / max(_hull_of(np.vstack([hulls[i], hulls[j]]))[1], 1.0)
            if su < solidity:
                continue
            si, sj = objs[i - 1], objs[j - 1]
            r0 = max(min(si[0].start, sj[0].start) - k - 1, 0)
            r1 = min(max(si[0].stop, sj[0].stop) + k + 1, rows)
            c0 = max(min(si[1].start, sj[1].start) - k - 1, 0)
            c1 = min(max(si[1].stop, sj[1].stop) + k + 1, cols)
            win = g[r0:r1, c0:c1]
            U = ((win == i) | (win == j)).astype(np.float32)
            Mu = cv2.filter2D(U, -1, ker, borderType=cv2.BORDER_CONSTANT)
            sel = (inv == t) & end
            pe = p[sel]
            uc = float(Mu[pe // cols - r0, pe % cols - c0].mean())
            if uc <= union_notch:
                cand.append((su, i, j))
        if not cand:
            break
        cand.sort(reverse=True)
        used = set()
        mi, mj = [], []
        for su, i, j in cand:
            if i in used or j in used:
                continue
            used |= {i, j}
            mi.append(i)
            mj.append(j)
        mi, mj = np.asarray(mi, np.int64), np.asarray(mj, np.int64)
        lut, m = _union_labels(g, m, mi, mj, np.ones(mi.size, bool))
        g = lut[g]
        n_merge += int(mi.size)
    return g, m, n_merge
