"""The specimen outline: a circle (core section, possibly cut by the image frame), a rectangle, a mask
given by the user, or the full frame.

Photo (``find_outline_photo``)
------------------------------
1. **Background.** A quadratic colour surface is fitted to a thin band along the image border by
   trimmed least squares (refitted on the pixels within 3 robust standard deviations, four times), so a
   lighting gradient on the table, a black or white background, and a disc that runs into the frame
   (its pixels on the border are outliers of the fit) all leave the background model intact. If less
   than 60 % of the border fits one smooth colour, or it scatters by more than 0.06, there is no background (the specimen fills the frame).
2. **Specimen mask.** Pixels whose colour differs from the background surface by more than
   ``max(6 σ, 0.04)`` (σ the border's robust noise; the Otsu split of the distance is the second
   try; third and fourth, for a dark specimen on a textured cloth, the distance averaged over a few
   pixels and the section's own local texture), 5×5 median, closed and opened with a disk of 1 % of
   the image, the largest blob, holes filled.
3. **Circle from the visible arc.** The blob's contour points that do not lie on the image frame are
   the visible arc (where the frame cuts the disc, the contour follows the frame: those points are
   dropped). A RANSAC circle (3-point samples, inliers within ``max(1.5 px, 1.5 % r)``) is refined by
   a geometric least-squares fit (Gauss–Newton on the distances) of its inliers; a notch, a label
   sticker, a shadow or a dark stone on the rim are outliers. Accepted when at least 80 % of the arc
   points are inliers, at least 30 % of the circumference lies in the frame, and the blob covers the
   circle's part inside the frame to 0.93–1.07. The outline then reports the **visible fraction** (share
   of the disc's area inside the frame), the **arc fraction** (share of the circumference), the rms
   **fit residual** in pixels and the inlier share.
4. Not a circle: a blob that fills its minimum-area rectangle to ≥ 93 % is a rectangular section.

A label image (``outline_from_labels``) or a mask image (``outline_from_mask``): the specimen is the
mask; a circle is fitted to its visible arc the same way (for the centre and the pixel size), else it
stays a free-form mask; a label image without 0 pixels is the full frame (prism, beam, slab).
"""
from __future__ import annotations

from dataclasses import dataclass
from statistics import NormalDist

import cv2
import numpy as np

from ._segment import _otsu  # the one Otsu threshold of the package

KINDS = ("circle", "rect", "frame", "mask")


@dataclass
class Outline:
    """Where the specimen is in the image.

    kind : 'circle', 'rect', 'frame' (the whole image) or 'mask' (free form);
    center_px : (column, row); radius_px : circle radius (0 otherwise);
    method : how it was found; mask : bool (rows, cols), True inside the specimen;
    visible_fraction : share of the circle's area inside the image frame (1 for other kinds);
    arc_fraction : share of the circumference inside the frame; residual_px : rms distance of the
    edge points from the fitted circle; inlier_fraction : share of the edge points within tolerance;
    width_px, height_px : size of a rect / frame outline.
    """

    kind: str
    center_px: tuple
    radius_px: float
    method: str
    mask: np.ndarray
    circularity: float = 1.0
    visible_fraction: float = 1.0
    arc_fraction: float = 1.0
    residual_px: float = 0.0
    inlier_fraction: float = 1.0
    width_px: float = 0.0
    height_px: float = 0.0

    @property
    def diameter_px(self):
        return 2.0 * self.radius_px

    def report(self):
        """The JSON ``outline`` record: kind, method, centre, size, visible fraction, fit residual."""
        d = {"kind": self.kind, "method": self.method, "center_px": [float(c) for c in self.center_px],
             "diameter_px": float(self.diameter_px), "visible_fraction": round(float(self.visible_fraction), 4),
             "arc_fraction": round(float(self.arc_fraction), 4), "fit_residual_px": round(float(self.residual_px), 3),
             "fit_residual_rel": round(float(self.residual_px / self.radius_px), 5) if self.radius_px > 0 else 0.0,
             "inlier_fraction": round(float(self.inlier_fraction), 4), "area_px": int(self.mask.sum())}
        if self.kind in ("rect", "frame"):
            d["width_px"], d["height_px"] = float(self.width_px), float(self.height_px)
        return d


def full_frame(shape, method="full-frame"):
    rows, cols = shape[:2]
    return Outline("frame", ((cols - 1) / 2.0, (rows - 1) / 2.0), 0.0, method, np.ones((rows, cols), bool),
                   width_px=float(cols), height_px=float(rows))


def circle_mask(shape, center_px, radius_px):
    rows, cols = shape[:2]
    yy = (np.arange(rows, dtype=np.float32) - np.float32(center_px[1]))[:, None]
    xx = (np.arange(cols, dtype=np.float32) - np.float32(center_px[0]))[None, :]
    return (xx * xx + yy * yy) <= np.float32(radius_px) ** 2


def fit_circle(points):
    """Algebraic least-squares (Kåsa) circle through points (N, 2) as (x, y): returns (cx, cy, r)."""
    p = np.asarray(points, dtype=np.float64)
    x, y = p[:, 0], p[:, 1]
    mx, my = x.mean(), y.mean()
    u, v = x - mx, y - my
    A = np.column_stack([u, v, np.ones_like(u)])
    b = u * u + v * v
    sol, *_ = np.linalg.lstsq(A, b, rcond=None)
    cx, cy = sol[0] / 2.0, sol[1] / 2.0
    r = np.sqrt(max(sol[2] + cx * cx + cy * cy, 0.0))
    return cx + mx, cy + my, r


def fit_circle_geometric(points, init=None, iters=12):
    """Geometric least-squares circle (minimises the sum of squared distances |p - c| - r; Gauss–Newton
    from the Kåsa fit). Unbiased on a short arc, where the algebraic fit shrinks the circle."""
    p = np.asarray(points, dtype=np.float64)
    cx, cy, r = fit_circle(p) if init is None else init
    for _ in range(iters):
        dx, dy = p[:, 0] - cx, p[:, 1] - cy
        d = np.maximum(np.hypot(dx, dy), 1e-12)
        res = d - r
        J = np.column_stack([-dx / d, -dy / d, -np.ones_like(d)])
        step, *_ = np.linalg.lstsq(J, -res, rcond=None)
        cx, cy, r = cx + step[0], cy + step[1], r + step[2]
        if np.abs(step).max() < 1e-6:
            break
    return float(cx), float(cy), float(abs(r))


def _circles_through(p1, p2, p3):
    """Circles through point triples (arrays (K, 2) each): centres (K, 2) and radii (K,), NaN if collinear."""
    ax, ay = p1[:, 0], p1[:, 1]
    bx, by = p2[:, 0], p2[:, 1]
    cx, cy = p3[:, 0], p3[:, 1]
    d = 2.0 * (ax * (by - cy) + bx * (cy - ay) + cx * (ay - by))
    with np.errstate(divide="ignore", invalid="ignore"):
        a2, b2, c2 = ax * ax + ay * ay, bx * bx + by * by, cx * cx + cy * cy
        ux = (a2 * (by - cy) + b2 * (cy - ay) + c2 * (ay - by)) / d
        uy = (a2 * (cx - bx) + b2 * (ax - cx) + c2 * (bx - ax)) / d
    r = np.hypot(ax - ux, ay - uy)
    bad = np.abs(d) < 1e-9
    ux[bad] = uy[bad] = r[bad] = np.nan
    return np.column_stack([ux, uy]), r


def ransac_circle(points, *, rel_tol=0.015, abs_tol=1.5, n_iter=400, seed=0, r_max=None):
    """Robust circle through ``points`` (N, 2): RANSAC on 3-point samples, then a geometric fit of the
    inliers (twice). Returns (cx, cy, r, inlier mask) or None."""
    pts = np.asarray(points, np.float64)
    n = len(pts)
    if n < 10:
        return None
    rng = np.random.default_rng(seed)
    sub = pts if n <= 3000 else pts[rng.choice(n, 3000, replace=False)]
    idx = rng.integers(0, n, (n_iter, 3))
    c, r = _circles_through(pts[idx[:, 0]], pts[idx[:, 1]], pts[idx[:, 2]])
    ok = np.isfinite(r) & (r > 4)
    if r_max is not None:
        ok &= r < r_max
    if not ok.any():
        return None
    c, r = c[ok], r[ok]
    d = np.abs(np.hypot(sub[None, :, 0] - c[:, 0:1], sub[None, :, 1] - c[:, 1:2]) - r[:, None])
    tol = np.maximum(abs_tol, rel_tol * r)[:, None]
    score = (d < tol).sum(axis=1)
    k = int(np.argmax(score))
    cx, cy, rr = float(c[k, 0]), float(c[k, 1]), float(r[k])
    inl = None
    for _ in range(3):
        dd = np.abs(np.hypot(pts[:, 0] - cx, pts[:, 1] - cy) - rr)
        inl = dd < max(abs_tol, rel_tol * rr)
        if inl.sum() < 10:
            return None
        cx, cy, rr = fit_circle_geometric(pts[inl], (cx, cy, rr))
    dd = np.abs(np.hypot(pts[:, 0] - cx, pts[:, 1] - cy) - rr)
    inl = dd < max(abs_tol, rel_tol * rr)
    return cx, cy, rr, inl


def _fill_holes(blob):
    pad = cv2.copyMakeBorder(blob.astype(np.uint8), 1, 1, 1, 1, cv2.BORDER_CONSTANT, value=0)
    flood = pad.copy()
    cv2.floodFill(flood, None, (0, 0), 1)
    pad[flood == 0] = 1
    return pad[1:-1, 1:-1].astype(bool)


def _largest_blob(fg):
    n, lab, stats, _ = cv2.connectedComponentsWithStats(fg.astype(np.uint8), connectivity=8)
    if n <= 1:
        return None
    k = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    return _fill_holes(lab == k)


def arc_points(blob):
    """Contour points (x, y) of the largest blob that do not lie on the image frame (the visible arc)."""
    cnts, _ = cv2.findContours(blob.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    if not cnts:
        return np.zeros((0, 2))
    c = max(cnts, key=cv2.contourArea)[:, 0, :].astype(np.float64)
    rows, cols = blob.shape
    on_frame = (c[:, 0] <= 1) | (c[:, 1] <= 1) | (c[:, 0] >= cols - 2) | (c[:, 1] >= rows - 2)
    return c[~on_frame]


def _arc_fraction(shape, cx, cy, r, n=720):
    rows, cols = shape[:2]
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    x, y = cx + r * np.cos(t), cy + r * np.sin(t)
    return float(np.mean((x >= -0.5) & (x <= cols - 0.5) & (y >= -0.5) & (y <= rows - 0.5)))


def circle_from_blob(blob, *, min_inliers=0.8, min_arc=0.3, area_tol=0.07):
    """Fit a circle to a specimen blob whose outline may run out of the frame.

    Returns (fit dict or None, what was seen as text). The fit dict holds cx, cy, r (r includes the
    half pixel between the contour's pixel centres and the edge), visible, arc, residual_px, inliers,
    cover (blob area / circle area inside the frame) and ok (the acceptance tests passed).
    """
    rows, cols = blob.shape
    pts = arc_points(blob)
    area = float(blob.sum())
    if len(pts) < 20:
        return None, "the specimen blob has almost no edge inside the frame (it fills the image)"
    fit = ransac_circle(pts, r_max=4.0 * max(rows, cols))
    if fit is None:
        return None, "no circle fits the specimen's edge"
    cx, cy, r, inl = fit
    res = np.hypot(pts[inl, 0] - cx, pts[inl, 1] - cy) - r
    # to 1/64 px (far below the fit's own error): two fits of the same disc (a photo and the label image
    # written from it) then give the same centre, so the disk lattice samples the same pixels
    cx, cy, r = (round(v * 64.0) / 64.0 for v in (cx, cy, r))
    residual = float(np.sqrt(np.mean(res ** 2)))
    r += 0.5  # contour points are the outermost pixel centres: the edge lies half a pixel further out
    cm = circle_mask(blob.shape, (cx, cy), r)
    inside_area = float(cm.sum())
    visible = inside_area / (np.pi * r * r)
    arc = _arc_fraction(blob.shape, cx, cy, r)
    cover = area / max(inside_area, 1.0)
    inter = float(np.count_nonzero(cm & blob)) / max(inside_area, 1.0)
    inliers = float(inl.mean())
    # a notched outline (stones on the rim as light as the background, a chipped edge): the blob's
    # convex hull fills the circle, nothing of the blob lies outside it, and the inliers are spread
    # round the visible arc
    cnts, _ = cv2.findContours(blob.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    hull = cv2.convexHull(np.concatenate(cnts))
    hm = np.zeros(blob.shape, np.uint8)
    cv2.fillPoly(hm, [hull], 1)
    hull_cover = float(np.count_nonzero(cm & (hm > 0))) / max(inside_area, 1.0)
    grown = circle_mask(blob.shape, (cx, cy), r + max(2.0, 0.005 * r))
    excess = float(np.count_nonzero(blob & ~grown)) / max(inside_area, 1.0)
    ang = np.arctan2(pts[inl, 1] - cy, pts[inl, 0] - cx)
    bins = np.zeros(72, bool)
    bins[((ang + np.pi) / (2 * np.pi) * 72).astype(int) % 72] = True
    t = -np.pi + (np.arange(72) + 0.5) * 2 * np.pi / 72
    xb, yb = cx + r * np.cos(t), cy + r * np.sin(t)
    vis_bins = (xb >= 1) & (xb <= cols - 2) & (yb >= 1) & (yb <= rows - 2)
    spread = float(bins[vis_bins].mean()) if vis_bins.any() else 0.0
    strict = inliers >= min_inliers and abs(cover - 1.0) <= area_tol and inter >= 1 - area_tol
    notched = inliers >= 0.3 and spread >= 0.5 and hull_cover >= 0.95 and excess <= 0.03
    ok = arc >= min_arc and (strict or notched)
    d = dict(cx=cx, cy=cy, r=r, visible=visible, arc=arc, residual_px=residual, inliers=inliers, cover=cover,
             ok=ok, notched=bool(ok and not strict), hull_cover=hull_cover, spread=spread)
    seen = (f"the best circle (r {r:.0f} px) fits {100 * inliers:.0f} % of the edge within "
            f"{max(1.5, 0.015 * r):.1f} px, {100 * arc:.0f} % of its circumference is in the frame, the blob "
            f"fills it to {cover:.2f}, its convex hull to {hull_cover:.2f}")
    return d, seen


def _rect_from_blob(blob):
    cnts, _ = cv2.findContours(blob.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    c = max(cnts, key=cv2.contourArea)
    (x, y), (w, h), ang = cv2.minAreaRect(c)
    box = cv2.boxPoints(((x, y), (w + 1, h + 1), ang))
    m = np.zeros(blob.shape, np.uint8)
    cv2.fillPoly(m, [np.round(box * 16).astype(np.int32)], 1, shift=4)
    fill = float(blob.sum()) / max(float(m.sum()), 1.0)
    if abs(ang) > 45:
        w, h = h, w
    return m.astype(bool), (float(x), float(y)), float(w + 1), float(h + 1), fill


def _border_band(rows, cols, b, limit=20000):
    border = np.zeros((rows, cols), bool)
    border[:b] = border[-b:] = True
    border[:, :b] = border[:, -b:] = True
    rr, cc = np.nonzero(border)
    if rr.size > limit:
        k = np.linspace(0, rr.size - 1, limit).astype(np.int64)
        rr, cc = rr[k], cc[k]
    return rr, cc


def background_distance(image):
    """Colour distance of every pixel from a robust quadratic background fitted to the image border.

    Returns (dist float32 (rows, cols), sigma (the border's robust noise), share of the border that fits
    the background).
    """
    rows, cols = image.shape[:2]
    img = image if image.ndim == 3 else image[:, :, None]
    b = max(2, int(0.01 * min(rows, cols)))
    rr, cc = _border_band(rows, cols, b)
    s = 2.0 / max(rows, cols)
    x, y = cc * s - 1, rr * s - 1
    A = np.column_stack([np.ones(rr.size), x, y, x * x, x * y, y * y])
    V = img[rr, cc, :].astype(np.float64)
    # robust start: the border's median colour; pixels far from it (a disc running into the frame)
    # are left out of the first quadratic fit
    res0 = np.sqrt(((V - np.median(V, axis=0)) ** 2).sum(axis=1))
    sig0 = 1.4826 * float(np.median(res0)) + 1e-4
    keep = res0 < max(3.0 * sig0, 0.05)
    if keep.sum() < 50:
        keep = np.ones(rr.size, bool)

    def trimmed(keep):
        coef = None
        for _ in range(6):
            coef, *_ = np.linalg.lstsq(A[keep], V[keep], rcond=None)
            res = np.sqrt(((V - A @ coef) ** 2).sum(axis=1))
            sig = 1.4826 * float(np.median(res[keep])) + 1e-4
            new = res < max(3.0 * sig, 0.02)
            if new.sum() < 50 or np.array_equal(new, keep):
                keep = new if new.sum() >= 50 else keep
                break
            keep = new
        return coef, sig

    coef, sig = trimmed(keep)
    if sig > 0.06:
        # a strong gradient and shadow on the table, a dark disc on a fifth of the border: the border's
        # median colour is no background colour and the first fit takes everything in (measured: a
        # noise of 0.17 on realistic.py's photo-table-cut-left seed 4 at 0.25 mm/px). Second start: the
        # 60 % of the border closest to its median colour
        coef2, sig2 = trimmed(res0 <= np.percentile(res0, 60))
        if sig2 < sig:
            coef, sig = coef2, sig2
    res = np.sqrt(((V - A @ coef) ** 2).sum(axis=1))
    share = float(np.mean(res < max(3.0 * sig, 0.02)))
    ys = (np.arange(rows) * s - 1.0)[:, None].astype(np.float32)
    xs = (np.arange(cols) * s - 1.0)[None, :].astype(np.float32)
    dist2 = np.zeros((rows, cols), np.float32)
    for ch in range(img.shape[2]):
        c = coef[:, ch].astype(np.float32)
        bgc = c[0] + c[1] * xs + c[2] * ys + c[3] * xs * xs + c[4] * xs * ys + c[5] * ys * ys
        dist2 += (img[:, :, ch] - bgc) ** 2
    return np.sqrt(dist2), sig, share


#: photos larger than this (pixels along the longer side) are searched at a reduced size
SEARCH_PX = 1200


#: share of the image border that must fit one smooth background colour for the outline search
BORDER_SHARE = 0.6
#: below BORDER_SHARE, down to this share, only a circle whose edge lies on its arc for WEAK_INLIERS is taken
BORDER_SHARE_WEAK = 0.45
WEAK_INLIERS = 0.9

def find_outline_photo(image, mode="auto"):
    """Find the specimen outline in a photo.

    ``mode``: 'auto' (a circle, else a rectangle on a background), 'circle' (a circle or nothing),
    'rect' (the rectangle around the specimen, the full frame without background).

    Returns (:class:`Outline` or None, why): ``why`` says what was seen when nothing was found. A large
    photo is searched at about :data:`SEARCH_PX` pixels (area averaging) and the outline scaled back:
    a 1-pixel error there is 0.1 % of a 1000-pixel diameter.
    """
    rows, cols = image.shape[:2]
    f = int(np.ceil(max(rows, cols) / SEARCH_PX))
    small = cv2.resize(image, (cols // f, rows // f), interpolation=cv2.INTER_AREA) if f > 1 else image
    o, why = _find_outline(small, mode)
    if o is None or f == 1:
        return o, why
    tag = f" (searched at 1/{f} size)"
    if o.kind == "circle":
        cx, cy = (o.center_px[0] + 0.5) * f - 0.5, (o.center_px[1] + 0.5) * f - 0.5
        r = o.radius_px * f
        m = circle_mask(image.shape, (cx, cy), r)
        vis = float(m.sum()) / (np.pi * r * r)
        return Outline("circle", (cx, cy), r, o.method + tag, m, o.circularity, min(vis, 1.0), o.arc_fraction,
                       o.residual_px * f, o.inlier_fraction), None
    if o.kind == "frame":
        return full_frame(image.shape, o.method), None
    m = cv2.resize(o.mask.astype(np.uint8), (cols, rows), interpolation=cv2.INTER_NEAREST).astype(bool)
    c = ((o.center_px[0] + 0.5) * f - 0.5, (o.center_px[1] + 0.5) * f - 0.5)
    return Outline(o.kind, c, 0.0, o.method + tag, m, o.circularity, width_px=o.width_px * f,
                   height_px=o.height_px * f), None


def _find_outline(image, mode="auto"):
    rows, cols = image.shape[:2]
    dist, sig, share = background_distance(image)
    # a disc cut by the frame on two sides leaves less of the border to the background (51-59 % on the
    # realistic table photos): from BORDER_SHARE_WEAK to BORDER_SHARE the search goes on, but only a circle
    # that fits its arc closely is taken (a specimen filling the frame must not become a blob on a "background")
    weak = BORDER_SHARE_WEAK <= share < BORDER_SHARE and sig <= 0.06 and mode != "rect"
    if (share < BORDER_SHARE and not weak) or sig > 0.06:
        saw = (f"only {100 * share:.0f} % of it fits one smooth colour" if share < 0.6 else
               f"its colour scatters by {sig:.3f} about the best smooth surface, more than 0.06")
        why = f"the image border is not a uniform background ({saw}: the specimen may fill the frame)"
        if mode == "rect":
            return full_frame(image.shape, "full-frame (no background around the specimen)"), None
        return None, why
    dist0 = dist.astype(np.float32)
    dist = cv2.medianBlur(dist0, 5)
    k = max(3, int(0.01 * min(rows, cols)) | 1)
    ker = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (k, k))
    why = "no object stands out from the background"
    best = None
    thr1 = max(6.0 * sig, 0.04)
    thrs = [(thr1, dist)]
    t_otsu = _otsu(dist[::2, ::2].ravel())
    if t_otsu > 0.5 * thr1 and abs(t_otsu - thr1) > 0.01:
        thrs.append((t_otsu, dist))
    # a dark specimen on a dark, textured background (dark mastic on black cloth): the pixel noise of
    # the background hides a contrast that the local mean shows; third try on the distance averaged
    # over a few pixels, split 6 robust deviations above the level (on that averaged map) of the border
    # pixels that fit the background
    # (computed only when the first tries found no circle)
    thrs.append((None, None))
    # fourth try, the same case when even the averaged distance drowns in the background's texture (a
    # cloth whose weave and folds are as far from a smooth colour as the mortar): the section's own
    # texture — light stones in dark mortar — makes its local contrast (the standard deviation in a
    # Gaussian window of max(1.5 px, 0.4 % of the image)) far higher than the cloth's; split 6 robust
    # deviations above the level of the border pixels that fit the background, the stones and the
    # mortar between them closed into one blob, the circle shrunk by the window's reach (below)
    thrs.append(("texture", None))
    tex_bias = None  # set by the texture try: the shrink of its circle (px)
    for thr, dmap in thrs:
        if isinstance(thr, str):
            sw = max(1.5, 0.004 * min(rows, cols))
            img3 = image if image.ndim == 3 else image[:, :, None]
            tex = np.zeros((rows, cols), np.float32)
            for ch in range(img3.shape[2]):
                x = np.ascontiguousarray(img3[:, :, ch], np.float32)
                mu = cv2.GaussianBlur(x, (0, 0), sw)
                tex += np.maximum(cv2.GaussianBlur(x * x, (0, 0), sw) - mu * mu, 0.0)
            tex = np.sqrt(tex)
            rr_b, cc_b = _border_band(rows, cols, max(2, int(0.01 * min(rows, cols))))
            fit_bg = dist0[rr_b, cc_b] < max(3.0 * sig, 0.02)
            bv = tex[rr_b, cc_b][fit_bg] if np.count_nonzero(fit_bg) >= 50 else tex[rr_b, cc_b]
            bmed = float(np.median(bv))
            thr, dmap = max(bmed + 6.0 * 1.4826 * float(np.median(np.abs(bv - bmed))), 0.02), tex
            # the window carries the section's contrast beyond its rim: a textured half-plane of local
            # deviation s_in seen through a Gaussian window of sw reads s_in sqrt(Phi(-d / sw)) at a
            # distance d outside, so the split at thr lies d = -sw Phi^-1((thr / s_in)^2) out; the
            # circle is shrunk by that (measured: -1.6 % in the pixel size without it)
            s_in = float(np.median(tex[tex > thr])) if np.count_nonzero(tex > thr) else thr
            tex_bias = sw * max(0.0, -NormalDist().inv_cdf(min(max((thr / max(s_in, 1e-6)) ** 2, 1e-6), 0.5)))
        elif thr is None:
            sm = cv2.GaussianBlur(dist0, (0, 0), max(1.5, 0.004 * min(rows, cols)))
            rr_b, cc_b = _border_band(rows, cols, max(2, int(0.01 * min(rows, cols))))
            fit_bg = dist0[rr_b, cc_b] < max(3.0 * sig, 0.02)  # the border pixels that fit the background
            bv = sm[rr_b, cc_b][fit_bg] if np.count_nonzero(fit_bg) >= 50 else sm[rr_b, cc_b]
            bmed = float(np.median(bv))
            thr, dmap = max(bmed + 6.0 * 1.4826 * float(np.median(np.abs(bv - bmed))), 0.02), sm
            if thr >= 0.8 * thr1:
                continue
        fg = (dmap > thr).astype(np.uint8)
        fg = cv2.morphologyEx(fg, cv2.MORPH_CLOSE, ker)
        fg = cv2.morphologyEx(fg, cv2.MORPH_OPEN, ker)
        blob = _largest_blob(fg)
        if blob is None or blob.sum() < 0.15 * rows * cols:
            # nothing large stands out: the "background" is the specimen's own matrix (a slab filling
            # the frame) or the specimen is too small to work on
            frac = 0.0 if blob is None else float(blob.sum()) / (rows * cols)
            why = (f"nothing large stands out from the border's background (the largest object differing from it by "
                   f"more than {thr:.3f} covers {100 * frac:.0f} % of the image, less than 15 %): the specimen fills "
                   f"the frame, or it is about as dark or light as what it lies on")
            if mode == "rect":
                return full_frame(image.shape, "full-frame (no background around the specimen)"), None
            continue
        if mode != "rect":
            fit, seen = circle_from_blob(blob)
            if weak and fit is not None and fit["ok"] and fit["inliers"] < WEAK_INLIERS:
                seen = (f"on a border only {100 * share:.0f} % background, a circle needs {100 * WEAK_INLIERS:.0f} % "
                        f"of its edge on the arc, this one {100 * fit['inliers']:.0f} %")
                fit = None
            if fit is not None and fit["ok"]:
                m = circle_mask(image.shape, (fit["cx"], fit["cy"]), fit["r"])
                if tex_bias is not None:
                    fit["r"] -= tex_bias
                    m = circle_mask(image.shape, (fit["cx"], fit["cy"]), fit["r"])
                    fit["visible"] = float(m.sum()) / (np.pi * fit["r"] ** 2)
                method = "arc-fit (RANSAC + geometric least squares" + \
                         (", disc cut by the frame" if fit["arc"] < 0.999 else "") + \
                         (", notched outline: convex hull" if fit["notched"] else "") + \
                         (f", from the local texture, shrunk {tex_bias:.1f} px" if tex_bias is not None else "") + ")"
                return Outline("circle", (fit["cx"], fit["cy"]), fit["r"], method, m,
                               float(min(fit["inliers"], 1 - abs(1 - fit["cover"]))), min(fit["visible"], 1.0),
                               fit["arc"], fit["residual_px"], fit["inliers"]), None
            why = "the largest object is not a circle (" + seen + ")" if fit is not None else seen
            best = blob if best is None else best
        else:
            best = blob
            break
    if best is None:
        return None, why
    if mode == "circle" or weak:
        if weak:
            why = (f"the image border is not a uniform background (only {100 * share:.0f} % of it fits one smooth "
                   f"colour) and no circle fits closely ({why}): the specimen may fill the frame")
        return None, why
    m, c, w, h, fill = _rect_from_blob(best)
    if mode == "rect" or fill >= 0.93:
        return Outline("rect", c, 0.0, f"min-area rectangle of the specimen blob (fills it to {fill:.2f})",
                       m, fill, width_px=w, height_px=h), None
    return None, why + f"; nor a rectangle (fills its rectangle to {fill:.2f})"


def _outline_of_mask(mask, method):
    """Circle (if the mask's visible edge is a circle) or free-form outline of a specimen mask."""
    mask = np.asarray(mask, bool)
    if mask.all():
        return full_frame(mask.shape, method + " (no 0 pixels: the full frame)")
    blob = _largest_blob(mask)
    if blob is None:
        return None
    fit, _ = circle_from_blob(blob)
    if fit is not None and fit["ok"]:
        return Outline("circle", (fit["cx"], fit["cy"]), fit["r"], method + " circle fit", mask,
                       float(min(fit["inliers"], 1 - abs(1 - fit["cover"]))), min(fit["visible"], 1.0), fit["arc"],
                       fit["residual_px"], fit["inliers"])
    rr, cc = np.nonzero(mask)
    circ = float(fit["inliers"]) if fit else 0.0
    return Outline("mask", (float(cc.mean()), float(rr.mean())), 0.0, method + " (not a circle)", mask, circ,
                   width_px=float(np.ptp(cc) + 1), height_px=float(np.ptp(rr) + 1))


def outline_from_labels(labels):
    """Outline of a label image: full frame without 0 pixels, else the mask ``labels > 0`` with a circle fit."""
    mask = np.asarray(labels) > 0
    if not mask.any():
        return None
    if mask.all():
        return full_frame(labels.shape, "full-frame (label image without 0 pixels)")
    return _outline_of_mask(mask, "label-mask")


def outline_from_mask(mask):
    """Outline from a user's specimen mask (bool, True inside); None if the mask is empty."""
    mask = np.asarray(mask, bool)
    if not mask.any():
        return None
    return _outline_of_mask(mask, "--outline mask")
