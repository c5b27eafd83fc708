"""Mask noise before the separation: specks in the mortar, pin holes in the stones.

A grain mask from hand labelling or thresholding has specks of a few pixels in the mortar (sand,
noise) and pin holes inside stones (a pore, a glint, a missed pixel). A speck above the minimum
grain area is counted as a grain; a pin hole pulls the distance transform to zero inside a stone, so
its ridge breaks into a ring of maxima around the hole, and the hole's rim is concave as a real
contact's mortar pocket is, so the stone is over-split. Both are judged against the stones' own
scale, the typical half-width ``w`` = the area-weighted median height of the distance transform's
regional maxima (:func:`typical_half_width`), measured again on the mask with its pin holes filled
(they pull it down: 17.7 → 22.0 px on a noisy polygon packing at 75 %), so that a cleaned mask is
not changed by a second cleaning:

- a piece of mask (8-connected) is a speck, not a stone, when its area is at most π (``SPECK_FRAC`` w)²
  (on by default);
- a hole (a background component enclosed by the mask, not touching the frame) is a pin hole, and is
  filled, when it is a small **disk**: its area at most π (``HOLE_FRAC`` w)², its inscribed radius
  ``r_in`` (the largest distance from a hole pixel to the mask) at least ``HOLE_MIN_R`` = 1.4 px, and
  every pixel within ``HOLE_ROUNDNESS`` × ``r_in`` of its centroid. The mortar left where three or
  more stones meet is a (concave) polygon whose corners run out along the contacts (a digital
  triangle reaches about 2 r_in from its centroid), or a gap one or two pixels wide along a contact
  (r_in = 1): it stays, as the only evidence of the contacts that end there. An earlier rule, a round
  hole by area (area ≤ 1.5 π (r_in + 0.5)²) up to π (0.2 w)², filled those pockets too and took the
  independent ellipse packings at 96 % from −9 to −43 % (seeds 1-4); the disk test fills 0-1 pocket
  per image there (8 seeds, every generator; no count changed on the ellipse and mosaic packings) and
  took the noisy polygon packings (tests/imaging/indep.py) at 75-90 % from +54 … +68 % to −2 … +18 %
  (mean of 8 seeds, bench/imaging.py).

The cleaned mask is used for the separation only: the grains are cut back to the given mask, so a
speck stays its phase with grain 0 (as pieces under the minimum area always did) and a filled hole
stays what the label image says.
"""
from __future__ import annotations

import cv2
import numpy as np

#: a hole up to pi (HOLE_FRAC w)^2 px is a pin hole (w = the stones' typical half-width)
HOLE_FRAC = 0.4
#: ... and a disk: every pixel of the hole lies within its inscribed radius r_in (the largest distance
#: from a hole pixel to the mask) of its centroid, to HOLE_ROUNDNESS x r_in (digital disks of radius
#: 1-8 px: 0.7-0.98; a digital triangle about 2, the pocket left where three convex stones meet more:
#: its corners run out along the contacts)
HOLE_ROUNDNESS = 1.0
#: ... at least this inscribed radius: a hole of 1-4 px one or two pixels wide (r_in = 1) is the gap a
#: contact leaves, not a pin hole (a digital disk of radius 1, the 5-px cross, has r_in = sqrt 2)
HOLE_MIN_R = 1.4
#: an isolated piece up to pi (SPECK_FRAC w)^2 px is a speck
SPECK_FRAC = 0.15


def _fill_holes(mask, max_px, round_only=False):
    """Fill the background components of ``mask`` (4-connected) that do not touch the frame and have
    at most ``max_px`` pixels; with ``round_only`` only the disks among them (an inscribed radius
    ``r_in`` of at least :data:`HOLE_MIN_R` and every pixel within :data:`HOLE_ROUNDNESS` × ``r_in``
    of the hole's centroid). Returns (filled mask, number filled)."""
    from scipy import ndimage as ndi

    bg = (mask == 0).astype(np.uint8)
    n, lab, st, cen = cv2.connectedComponentsWithStats(bg, connectivity=4)
    if n <= 1:
        return mask, 0
    x, y, w, h, a = (st[:, k] for k in range(5))
    rows, cols = mask.shape
    inner = (x > 0) & (y > 0) & (x + w < cols) & (y + h < rows) & (a <= max_px)
    inner[0] = False
    if round_only and inner.any():
        idx = np.flatnonzero(inner)
        sel = inner[lab]
        yy, xx = np.nonzero(sel)
        li = lab[yy, xx]
        d = cv2.distanceTransform(bg, cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
        r_in = np.asarray(ndi.maximum(d, lab, idx), float)
        r_out2 = np.zeros(n)
        np.maximum.at(r_out2, li, (xx - cen[li, 0]) ** 2 + (yy - cen[li, 1]) ** 2)
        inner[idx] &= (r_in >= HOLE_MIN_R) & (np.sqrt(r_out2[idx]) <= HOLE_ROUNDNESS * r_in)
    if not inner.any():
        return mask, 0
    out = mask.copy()
    out[inner[lab]] = 1
    return out, int(inner.sum())


def typical_half_width(mask):
    """Typical half-width (px) of the stones of ``mask``: the area-weighted median of the heights of the
    distance transform's regional maxima (dynamic >= 0.5 px), each weighted by its watershed basin's
    area — the half-width of the stones that hold half the mask, which many specks do not pull down."""
    from ._grains import _descending_order, _flood

    mask = np.ascontiguousarray(mask, np.uint8)
    dist = cv2.distanceTransform(mask, cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    lab, peaks = _flood(np.ascontiguousarray(dist, np.float32), _descending_order(dist), np.float32(0.5),
                        np.float32(1e9))
    if peaks.size <= 1:
        return 0.0
    area = np.bincount(lab, minlength=peaks.size)[1:].astype(float)
    h = peaks[1:].astype(float)
    o = np.argsort(h)
    c = np.cumsum(area[o])
    return float(h[o][np.searchsorted(c, 0.5 * c[-1])])


def clean_mask(mask, hole_frac=HOLE_FRAC, speck_frac=SPECK_FRAC):
    """The mask with its pin holes filled and specks removed (module docstring). Returns (mask uint8,
    info dict: half_width_px, n_holes_filled, n_specks, hole_max_px, speck_max_px)."""
    m = np.ascontiguousarray(mask, np.uint8)
    m = (m > 0).astype(np.uint8)
    info = {"half_width_px": 0.0, "n_holes_filled": 0, "n_specks": 0, "hole_max_px": 0.0, "speck_max_px": 0.0}
    if not m.any() or (hole_frac <= 0 and speck_frac <= 0):
        return m, info
    w = typical_half_width(m)
    m0, n1 = m, 0
    for _ in range(3):  # pin holes pull the half-width down: measure it again on the filled mask
        hole_px = np.pi * (hole_frac * w) ** 2
        m, n1 = _fill_holes(m0, hole_px, round_only=True) if hole_px >= 1 else (m0, 0)
        if n1 == 0:
            break
        w1 = typical_half_width(m)
        if w1 <= w + 0.25:
            break
        w = w1
    hole_px = np.pi * (hole_frac * w) ** 2
    speck_px = np.pi * (speck_frac * w) ** 2
    n_specks = 0
    if speck_px >= 1:
        n, lab, st, _ = cv2.connectedComponentsWithStats(m, connectivity=8)
        small = st[:, cv2.CC_STAT_AREA] <= speck_px
        small[0] = False
        if small.any():
            m = m.copy()
            m[small[lab]] = 0
            n_specks = int(small.sum())
    info.update(half_width_px=round(w, 3), n_holes_filled=n1, n_specks=n_specks,
                hole_max_px=round(hole_px, 1), speck_max_px=round(speck_px, 1))
    return m, info
