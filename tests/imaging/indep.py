"""An independent truth for the imaging tests: sections drawn here, not by imaging.synth.

``ellipse_mosaic`` scatters random seeds (a minimum spacing), gives each an ellipse (random axes and
orientation, sized by the spacing), scales every ellipse by one common factor and assigns each pixel
to the ellipse in whose normalised metric it is nearest (among those that cover it). Grains therefore
never overlap; at a large factor they meet along curved contact lines, the way stones pressed
together do, and the factor is set by bisection to reach the asked coverage. Each grain keeps its
largest 4-connected piece; pieces under ``min_px`` pixels are dropped.

``texture`` paints a grain map with its own rule (grain tone uniform in a range, a linear shading per
grain, Gaussian noise, mortar with sand specks) — nothing shared with imaging.synth.render.
"""
from __future__ import annotations

import cv2
import numpy as np


def _seeds(rng, rows, cols, spacing, n_max=20000):
    pts = []
    grid = {}
    cell = spacing / np.sqrt(2)
    tries = 0
    while tries < 30 * n_max and len(pts) < n_max:
        tries += 1
        x, y = rng.uniform(0, cols), rng.uniform(0, rows)
        gx, gy = int(x / cell), int(y / cell)
        ok = True
        for i in range(gx - 2, gx + 3):
            for j in range(gy - 2, gy + 3):
                q = grid.get((i, j))
                if q is not None and (q[0] - x) ** 2 + (q[1] - y) ** 2 < spacing ** 2:
                    ok = False
                    break
            if not ok:
                break
        if ok:
            grid[(gx, gy)] = (x, y)
            pts.append((x, y))
        if tries > 2000 and len(pts) < tries / 200:
            break
    return np.array(pts)


def _assign(shape, seeds, axes, angles, scale):
    rows, cols = shape
    best = np.full(shape, np.inf, np.float32)
    owner = np.zeros(shape, np.int32)
    for i, ((x, y), (a, b), t) in enumerate(zip(seeds, axes, angles), start=1):
        A, B = a * scale, b * scale
        R = max(A, B)
        r0, r1 = max(int(y - R) - 1, 0), min(int(y + R) + 2, rows)
        c0, c1 = max(int(x - R) - 1, 0), min(int(x + R) + 2, cols)
        if r0 >= r1 or c0 >= c1:
            continue
        yy, xx = np.mgrid[r0:r1, c0:c1].astype(np.float32)
        dx, dy = xx - x, yy - y
        u = (dx * np.cos(t) + dy * np.sin(t)) / A
        v = (-dx * np.sin(t) + dy * np.cos(t)) / B
        d = np.sqrt(u * u + v * v)
        sub_b = best[r0:r1, c0:c1]
        take = (d <= 1.0) & (d < sub_b)
        sub_b[take] = d[take]
        owner[r0:r1, c0:c1][take] = i
    return owner


def _clean(owner, min_px):
    n = int(owner.max())
    out = np.zeros_like(owner)
    k = 0
    for i in range(1, n + 1):
        m = (owner == i)
        if m.sum() < min_px:
            continue
        nc, lab, st, _ = cv2.connectedComponentsWithStats(m.astype(np.uint8), connectivity=4)
        j = 1 + int(np.argmax(st[1:, cv2.CC_STAT_AREA]))
        if st[j, cv2.CC_STAT_AREA] < min_px:
            continue
        k += 1
        out[lab == j] = k
    return out


def ellipse_mosaic(rows, cols, spacing_px, coverage, seed=0, aspect=(1.0, 2.2), min_px=30):
    """Grain id map (int32, 0 = mortar) of non-overlapping, touching ellipse-like grains covering
    ``coverage`` (0-0.97) of the frame. Returns (grains, coverage reached)."""
    rng = np.random.default_rng(seed)
    seeds = _seeds(rng, rows, cols, spacing_px)
    n = len(seeds)
    asp = rng.uniform(*aspect, n)
    size = spacing_px * rng.uniform(0.45, 0.75, n)
    axes = np.column_stack([size * np.sqrt(asp), size / np.sqrt(asp)])
    angles = rng.uniform(0, np.pi, n)
    lo, hi = 0.3, 3.0
    owner = None
    for _ in range(18):
        mid = 0.5 * (lo + hi)
        owner = _assign((rows, cols), seeds, axes, angles, mid)
        cov = float(np.mean(owner > 0))
        if abs(cov - coverage) < 0.003:
            break
        lo, hi = (mid, hi) if cov < coverage else (lo, mid)
    g = _clean(owner, min_px)
    return g, float(np.mean(g > 0))


def texture(grains, seed=0, tone=(0.55, 0.95), mortar=0.28, colour=True):
    """Photo-like float image in [0, 1] of a grain map by this module's own rule."""
    rng = np.random.default_rng(seed + 1000)
    rows, cols = grains.shape
    n = int(grains.max())
    base = rng.uniform(*tone, n + 1)
    base[0] = mortar
    gx, gy = rng.normal(0, 0.0015, n + 1), rng.normal(0, 0.0015, n + 1)
    gx[0] = gy[0] = 0.0
    yy, xx = np.mgrid[0:rows, 0:cols].astype(np.float32)
    cnt = np.maximum(np.bincount(grains.ravel(), minlength=n + 1), 1)
    cy = np.bincount(grains.ravel(), weights=yy.ravel(), minlength=n + 1) / cnt
    cx = np.bincount(grains.ravel(), weights=xx.ravel(), minlength=n + 1) / cnt
    # a shading slope across each grain, about its own centre
    img = base[grains] + gx[grains] * (xx - cx[grains]) + gy[grains] * (yy - cy[grains])
    img += rng.normal(0, 0.03, grains.shape)
    specks = (rng.random(grains.shape) < 0.01) & (grains == 0)
    img[cv2.dilate(specks.astype(np.uint8), np.ones((2, 2), np.uint8)) > 0] += 0.2
    img = cv2.GaussianBlur(img.astype(np.float32), (0, 0), 0.6)
    if colour:
        tint = np.array([1.0, 0.97, 0.92], np.float32)
        img = img[..., None] * tint
    return np.clip(img, 0, 1).astype(np.float32)


# ------------------------------------------------------------------ crushed-stone polygons, grown until they meet

def _stone(rng, d_px, aspect):
    """A crushed-stone outline: a convex polygon of 5-9 corners at random angles on a jittered circle,
    stretched by ``aspect`` along a random direction, area pi d^2 / 4. Returns (K, 2) vertices
    (counter-clockwise about the origin)."""
    k = int(rng.integers(5, 10))
    ang = np.sort(rng.uniform(0, 2 * np.pi, k))
    rad = rng.uniform(0.65, 1.0, k)
    pts = np.column_stack([rad * np.cos(ang), rad * np.sin(ang)]).astype(np.float32)
    hull = cv2.convexHull(pts)[:, 0, :].astype(np.float64)
    t = rng.uniform(0, np.pi)
    R = np.array([[np.cos(t), -np.sin(t)], [np.sin(t), np.cos(t)]])
    hull = hull @ np.diag([np.sqrt(aspect), 1 / np.sqrt(aspect)]) @ R.T
    hull -= hull.mean(0)
    a = 0.5 * abs(np.dot(hull[:, 0], np.roll(hull[:, 1], -1)) - np.dot(hull[:, 1], np.roll(hull[:, 0], -1)))
    hull *= (np.pi * d_px ** 2 / 4 / a) ** 0.5
    e1, e2 = hull[1] - hull[0], hull[2] - hull[1]
    if e1[0] * e2[1] - e1[1] * e2[0] < 0:
        hull = hull[::-1]
    return hull


def _faces(poly):
    """Outward unit normals (K, 2) and offsets (K,) of a convex polygon about its vertex mean (origin)."""
    e = np.roll(poly, -1, axis=0) - poly
    nrm = np.column_stack([e[:, 1], -e[:, 0]])
    nrm /= np.hypot(nrm[:, 0], nrm[:, 1])[:, None]
    off = (nrm * poly).sum(1)
    return nrm, off


def polygon_mosaic(rows, cols, coverage, seed=0, d_px=(12.0, 64.0), size_exp=2.2, aspect=(1.0, 2.6), fill=0.55,
                   min_px=30, noise=True):
    """Grain id map (int32, 0 = mortar) of angular, elongated stones of a wide size range packed to
    ``coverage`` (up to ~0.97) of the frame, and the coverage reached.

    Stones (:func:`_stone`: convex polygons, aspect ``aspect`` uniform, equivalent diameters from a
    power law p(d) ~ d^-``size_exp`` on ``d_px``) are dropped largest first at random places where they
    do not overlap (random sequential addition, to a packing of about ``fill``); then every stone is
    grown about its centre by one common factor and each pixel goes to the stone with the smallest
    gauge (the polygon's own norm: max over its faces of n·(x − c) / offset) among those that cover
    it. Two stones meet along straight faces (the equal-gauge line of two polygons is piecewise
    straight), long where their faces are near parallel, with the mortar left in pockets where
    several meet. The factor is bisected to the coverage.

    ``noise``: the mask as hand labelling or thresholding leaves it — edges jittered by a smooth random
    field (1 px), pin holes inside stones, specks of a few pixels in the mortar — drawn on the grain
    map (a speck is mortar in the truth: it is not a stone; a hole is the stone's). Returns (grains,
    mask, coverage): ``grains`` the truth ids, ``mask`` the noisy 0/1 grain mask (uint8).
    """
    rng = np.random.default_rng(seed)
    lo_d, hi_d = d_px
    target = fill * rows * cols
    polys, cen = [], []
    occ = np.zeros((rows, cols), np.uint8)
    placed = 0.0
    ds = []
    while placed < target * 1.6 and len(ds) < 5000:  # draw sizes until their area covers the packing
        u = rng.random()
        a1, a2 = lo_d ** (1 - size_exp), hi_d ** (1 - size_exp)
        d = (a1 + u * (a2 - a1)) ** (1 / (1 - size_exp))
        ds.append(d)
        placed += np.pi * d * d / 4
    ds = np.sort(ds)[::-1]
    placed = 0.0
    for d in ds:
        if placed >= target:
            break
        poly = _stone(rng, d, rng.uniform(*aspect))
        for _ in range(60):
            x, y = rng.uniform(0, cols), rng.uniform(0, rows)
            pts = np.rint(poly + [x, y]).astype(np.int32)
            tmp = np.zeros((rows, cols), np.uint8)
            cv2.fillPoly(tmp, [pts], 1)
            grown = cv2.dilate(tmp, np.ones((3, 3), np.uint8))
            if tmp.sum() < 0.5 * np.pi * d * d / 4 or np.any(grown & occ):  # mostly off the frame, or overlaps
                continue
            occ |= tmp
            polys.append(poly)
            cen.append((x, y))
            placed += float(tmp.sum())
            break
    faces = [_faces(p) for p in polys]
    rmax = [float(np.hypot(p[:, 0], p[:, 1]).max()) for p in polys]

    def assign(scale):
        best = np.full((rows, cols), np.inf, np.float32)
        owner = np.zeros((rows, cols), np.int32)
        for i, ((x, y), (nrm, off), R) in enumerate(zip(cen, faces, rmax), start=1):
            Rs = R * scale
            r0, r1 = max(int(y - Rs) - 1, 0), min(int(y + Rs) + 2, rows)
            c0, c1 = max(int(x - Rs) - 1, 0), min(int(x + Rs) + 2, cols)
            if r0 >= r1 or c0 >= c1:
                continue
            yy, xx = np.mgrid[r0:r1, c0:c1].astype(np.float32)
            gauge = np.max((nrm[:, 0, None, None] * (xx - x) + nrm[:, 1, None, None] * (yy - y))
                           / off[:, None, None], axis=0)
            sub = best[r0:r1, c0:c1]
            take = (gauge <= scale) & (gauge < sub)
            sub[take] = gauge[take]
            owner[r0:r1, c0:c1][take] = i
        return owner

    lo, hi = 0.8, 3.0
    for _ in range(20):
        mid = 0.5 * (lo + hi)
        owner = assign(mid)
        cov = float(np.mean(owner > 0))
        if abs(cov - coverage) < 0.003:
            break
        lo, hi = (mid, hi) if cov < coverage else (lo, mid)
    g = _clean(owner, min_px)
    mask = (g > 0).astype(np.uint8)
    if noise:
        mask = _mask_noise(rng, g)
    return g, mask, float(np.mean(g > 0))


def _mask_noise(rng, g):
    """The grain mask of ``g`` with hand-labelling / thresholding noise: the edge moved by a smooth
    random field of about 1 px (a blurred mask thresholded at a jittered level), pin holes of radius
    1-2.5 px inside the stones (one per ~1500 px of stone), specks of radius 1-1.5 px in the mortar
    (one per ~6000 px of frame)."""
    rows, cols = g.shape
    m = (g > 0).astype(np.float32)
    soft = cv2.GaussianBlur(m, (0, 0), 1.2)
    field = cv2.GaussianBlur(rng.normal(0, 1, (rows, cols)).astype(np.float32), (0, 0), 4.0)
    field *= 0.12 / max(float(field.std()), 1e-6)
    mask = (soft > 0.5 + field).astype(np.uint8)
    stone = np.flatnonzero(g.ravel() > 0)
    for p in rng.choice(stone, size=max(1, stone.size // 1500), replace=False):
        cv2.circle(mask, (int(p % cols), int(p // cols)), int(round(rng.uniform(1.0, 2.5))), 0, -1)
    for _ in range(rows * cols // 6000):
        x, y = int(rng.integers(0, cols)), int(rng.integers(0, rows))
        if g[y, x] == 0:
            cv2.circle(mask, (x, y), int(round(rng.uniform(1.0, 1.5))), 1, -1)
    return mask
