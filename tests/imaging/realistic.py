"""Realistic cut-core photos and processed scans, drawn here — independent of imaging.synth's renderer.

What real images of asphalt sections show, and this generator draws (none of it is what the
classifier looks for by construction):

- **aggregates** as angular polygons (crushed stone, 6–10 vertices, elongation up to 1.8), sizes
  2.5–19 mm (number ∝ d^-2.2), packed by random sequential addition (a share touching), cut by the
  core's edge; tones vary per stone — most contrast with the mortar, some are dull (close to it), a
  few lie on the *other* side of the mortar (darker in a photo, lighter in a scan); textures per
  stone: smooth limestone, speckled granite (mineral grains 0.3–0.6 mm, dark and light), a few with
  internal cracks or veins;
- **mortar** with fine sand speckle (0.2–1.2 mm grains in the aggregate tones, ~15 % of it);
- **voids** as dark holes with soft edges (0.5–3 mm);
- **saw marks** (parallel streaks) and a few scratches; an **illumination gradient** and **vignetting**;
  optical **blur**, sensor noise, **JPEG** compression;
- photos in colour (tinted stones, brown-black mastic) or camera grey; **processed scans** in scanner
  grey levels (dark aggregates on bright mortar, contrast-stretched with clipping, gamma, 8-bit);
- a **background**: black (scans, with JPEG ringing), black cloth, an uneven light table with a shadow,
  white paper;
- the disc **cut by the frame** on one side or two (a corner), or touching an edge.

The truth is the drawn geometry: 0 outside the disc, 1 mortar (sand speckle included), 2 aggregate
(stones ≥ 2.5 mm), 4 void; there is no RAP.

``realistic_core(variant, seed)`` returns a :class:`Core` (its ``info`` also holds the stone id map
``stone_ids`` and per stone its photo-scale tone and type, for error break-downs); :data:`VARIANTS`
lists the variants, ``scan-processed`` the issue's real case as described (a processed scan: black
mask, unsharp masking, stretch clipping the darkest stones, the disc touching the top of a tight crop).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

#: name: dict of the variant's settings (see realistic_core)
VARIANTS = {
    # the real case: processed grey scan, dark aggregates on bright mortar, black outside, the
    # disc touching (just cut by) the top edge of the frame
    "scan-touch-top": dict(kind="scan", background="black", cut={"top": 0.03}, jpeg=90),
    # the same scan cut on two sides (a corner), stronger JPEG
    "scan-cut-corner": dict(kind="scan", background="black", cut={"top": 0.12, "left": 0.10}, jpeg=75),
    # colour photo on an uneven light table, cut on the left, vignetting, JPEG
    "photo-table-cut-left": dict(kind="photo", background="table", cut={"left": 0.15}, jpeg=85),
    # colour photo on black cloth, cut at the bottom and the right, strong saw marks
    "photo-black-cut-2": dict(kind="photo", background="cloth", cut={"bottom": 0.10, "right": 0.08}, jpeg=80,
                              saw=0.06),
    # camera grey photo on white paper, whole disc
    "grey-photo-white": dict(kind="grey", background="white", cut={}, jpeg=85),
    # issue #13's real case as closely as it is described: a *processed* grey scan of a core section —
    # dark aggregates on bright mortar, the background masked to black (a hard edge), the disc touching
    # the top edge of a tightly cropped frame; a scanner's tone curve (blur, unsharp masking, contrast
    # stretch with clipping, gamma), few voids, most stones well apart from the mortar tone but some
    # dull ones and light minerals overlapping it (plain Otsu ~0.8 here, as on the real image)
    "scan-processed": dict(kind="scan", background="black", cut={"top": 0.0}, jpeg=92, processed=True),
}


@dataclass
class Core:
    image: np.ndarray          # uint8 (rows, cols) grey or (rows, cols, 3) RGB
    labels: np.ndarray         # uint8 truth: 0 outside, 1 mortar, 2 aggregate, 4 void
    pixel_mm: float
    diameter_mm: float
    center_px: tuple           # (column, row) of the disc centre in the image
    radius_px: float
    variant: str
    info: dict = field(default_factory=dict)

    @property
    def visible_fraction(self):
        return float((self.labels > 0).sum()) / (np.pi * self.radius_px ** 2)


def _smooth(rng, shape, sigma):
    n = rng.standard_normal(shape).astype(np.float32)
    n = cv2.GaussianBlur(n, (0, 0), sigma)
    return n / max(float(n.std()), 1e-6)


def _polygon(rng, cx, cy, r):
    k = int(rng.integers(6, 11))
    ang = np.sort(rng.uniform(0, 2 * np.pi, k))
    rad = r * (1.0 + 0.22 * rng.uniform(-1, 1, k))
    asp = rng.uniform(1.0, 1.8)
    th = rng.uniform(0, np.pi)
    x, y = rad * np.cos(ang) * np.sqrt(asp), rad * np.sin(ang) / np.sqrt(asp)
    xr, yr = x * np.cos(th) - y * np.sin(th), x * np.sin(th) + y * np.cos(th)
    return np.round(np.column_stack([cx + xr, cy + yr]) * 16).astype(np.int32)


def _place_stones(rng, n_px, R, c, px, coverage=0.50, touch=0.15):
    """Stone id map (int32) inside the disc: random sequential addition, largest first."""
    ids = np.zeros((n_px, n_px), np.int32)
    occ = np.zeros((n_px, n_px), np.uint8)   # occupied, grown by the gap
    disc = np.zeros((n_px, n_px), np.uint8)
    cv2.circle(disc, (int(round(c * 16)), int(round(c * 16))), int(round(R * 16)), 1, -1, shift=4)
    area_disc = float(disc.sum())
    # sizes: d in [2.5, 19] mm with n(d) ~ d^-2.2 (inverse transform), until the area is reached
    a, b, e = 2.5, 16.0, -3.2
    u = rng.random(6000)
    d = (a ** (e + 1) + u * (b ** (e + 1) - a ** (e + 1))) ** (1 / (e + 1))
    # draw until the sizes' area makes the coverage (plus what random addition fails to place), then
    # place the largest first
    cum = np.cumsum(np.pi / 4 * (d / px) ** 2)
    d = np.sort(d[:int(np.searchsorted(cum, 1.5 * coverage * area_disc)) + 1])[::-1]
    placed_area, k = 0.0, 0
    for dm in d:
        if placed_area >= coverage * area_disc:
            break
        r = 0.5 * dm / px
        gap = 0 if rng.random() < touch else int(rng.integers(2, 5))
        for _ in range(60):
            ang, rad = rng.uniform(0, 2 * np.pi), R * np.sqrt(rng.random()) * 1.02
            x, y = c + rad * np.cos(ang), c + rad * np.sin(ang)
            poly = _polygon(rng, x, y, r)
            x0, y0 = np.maximum(poly.min(axis=0) // 16 - 6, 0)
            x1, y1 = np.minimum(poly.max(axis=0) // 16 + 7, n_px)
            if x1 <= x0 or y1 <= y0:
                continue
            m = np.zeros((y1 - y0, x1 - x0), np.uint8)
            cv2.fillPoly(m, [poly - np.array([x0 * 16, y0 * 16])], 1, shift=4)
            m &= disc[y0:y1, x0:x1]
            if m.sum() < 0.3 * np.pi * r * r:   # mostly outside the core
                continue
            if np.any(occ[y0:y1, x0:x1] & m):
                continue
            k += 1
            ids[y0:y1, x0:x1][m > 0] = k
            grown = cv2.dilate(m, np.ones((2 * gap + 1, 2 * gap + 1), np.uint8)) if gap else m
            occ[y0:y1, x0:x1] |= grown
            placed_area += float(m.sum())
            break
    return ids, disc.astype(bool)


def realistic_core(variant="scan-touch-top", seed=0, pixel_mm=0.125, diameter_mm=100.0):
    """Draw one realistic section (see the module docstring). Returns a :class:`Core`."""
    v = VARIANTS[variant]
    rng = np.random.default_rng(seed * 7919 + sum(map(ord, variant)))
    px = float(pixel_mm)
    R = 0.5 * diameter_mm / px
    margin = int(0.06 * 2 * R)
    n_px = int(np.ceil(2 * R)) + 2 * margin
    c = n_px / 2.0 - 0.5
    ids, disc = _place_stones(rng, n_px, R, c, px)
    n = int(ids.max())
    yy, xx = np.mgrid[0:n_px, 0:n_px].astype(np.float32)
    stone = ids > 0

    # --- voids: 2-4 % of the disc, in the mortar, soft-edged dark holes
    void = np.zeros((n_px, n_px), bool)
    soft = np.zeros((n_px, n_px), np.float32)   # 1 in the hole, falling off over ~1.5 px
    target = rng.uniform(0.02, 0.04) * disc.sum() * (0.4 if v.get("processed") else 1.0)
    mortar_free = disc & ~cv2.dilate(stone.astype(np.uint8), np.ones((3, 3), np.uint8)).astype(bool)
    tries = 0
    while void.sum() < target and tries < 5000:
        tries += 1
        r = 0.5 * rng.uniform(0.5, 3.0) / px
        x, y = rng.uniform(0, n_px), rng.uniform(0, n_px)
        x0, x1 = int(max(x - r - 3, 0)), int(min(x + r + 4, n_px))
        y0, y1 = int(max(y - r - 3, 0)), int(min(y + r + 4, n_px))
        if x1 <= x0 or y1 <= y0:
            continue
        asp = rng.uniform(1.0, 1.6)
        dd = np.sqrt(((xx[y0:y1, x0:x1] - x) / np.sqrt(asp)) ** 2 + ((yy[y0:y1, x0:x1] - y) * np.sqrt(asp)) ** 2)
        m = dd <= r
        if not m.any() or not np.all(mortar_free[y0:y1, x0:x1][m]):
            continue
        void[y0:y1, x0:x1] |= m
        soft[y0:y1, x0:x1] = np.maximum(soft[y0:y1, x0:x1], np.clip((r + 1.5 - dd) / 3.0, 0, 1))

    labels = np.zeros((n_px, n_px), np.uint8)
    labels[disc] = 1
    labels[stone] = 2
    labels[void] = 4

    kind = v["kind"]
    # --- tones (in "photo" luminance: mortar dark, stones light; a scan is drawn inverted-like below)
    mortar = rng.uniform(0.14, 0.20)
    typ = rng.choice(4, n + 1, p=[0.45, 0.30, 0.12, 0.13])  # 0 limestone, 1 granite, 2 veined, 3 off-tone
    tone = rng.uniform(0.42, 0.82, n + 1)
    dull = rng.random(n + 1) < 0.12
    tone[dull] = rng.uniform(0.28, 0.36, dull.sum())      # dull stones, close to the mortar
    tone[typ == 3] = rng.uniform(0.07, 0.11, (typ == 3).sum())  # darker than the mortar (black basalt)
    tone[0] = mortar
    processed = bool(v.get("processed"))
    if processed:
        # scan tones (the scan maps a stone's photo tone t to 0.95 - 0.85 t, the mortar to 0.80): most
        # stones 0.15-0.55, a sixth dull (0.55-0.68, the mortar's dark tail), a few lighter than it
        s_tone = rng.uniform(0.15, 0.55, n + 1)
        dull2 = rng.random(n + 1) < 0.17
        s_tone[dull2] = rng.uniform(0.55, 0.68, dull2.sum())
        typ[(typ == 3) & (rng.random(n + 1) < 0.7)] = 0   # fewer off-tone stones than in the photos
        tone = (0.95 - s_tone) / 0.85
        tone[typ == 3] = rng.uniform(0.07, 0.11, (typ == 3).sum())
        tone[0] = mortar
    fine = _smooth(rng, (n_px, n_px), 1.2)     # mineral grains ~0.3 mm
    med = _smooth(rng, (n_px, n_px), 5.0)
    low = _smooth(rng, (n_px, n_px), 25.0)
    g = tone[ids].astype(np.float32)
    t = typ[ids]
    g += np.where(stone & (t == 0), 0.04 * med + 0.02 * fine, 0)
    # granite: dark and light mineral grains (thresholded fine noise)
    gr = stone & (t == 1)
    g += np.where(gr & (fine > 1.0), -0.28, 0) + np.where(gr & (fine < -1.1), 0.12, 0) + np.where(gr, 0.03 * med, 0)
    # off-tone (black) stones: a crystalline sparkle
    g += np.where(stone & (t == 3), 0.03 * fine + np.where(fine > 1.8, 0.12, 0), 0)
    # veins / internal cracks: a few dark (or light) lines across some stones
    veins = np.zeros((n_px, n_px), np.float32)
    for k in np.flatnonzero(typ == 2):
        if k == 0:
            continue
        rr, cc = np.nonzero(ids == k)
        if rr.size < 30:
            continue
        for _ in range(int(rng.integers(1, 3))):
            i, _ = rng.integers(0, rr.size, 2)
            th = rng.uniform(0, np.pi)
            L = 2.0 * np.sqrt(rr.size / np.pi)
            p0 = (int(cc[i] - L * np.cos(th)), int(rr[i] - L * np.sin(th)))
            p1 = (int(cc[i] + L * np.cos(th)), int(rr[i] + L * np.sin(th)))
            cv2.line(veins, p0, p1, float(rng.choice([-0.3, 0.2])), int(rng.integers(1, 3)))
    g += np.where(stone & (t == 2), veins, 0)
    # mortar: smooth tone variation and sand speckle in the aggregate tones (~15 % of the mortar)
    mort = disc & ~stone
    g += np.where(mort, 0.015 * med + 0.01 * low, 0)
    sand = np.zeros((n_px, n_px), np.float32)
    n_sand = int(0.15 * mort.sum() / (np.pi * (0.35 / px) ** 2))
    sx, sy = rng.uniform(0, n_px, n_sand), rng.uniform(0, n_px, n_sand)
    sr = 0.5 * rng.uniform(0.2, 1.2, n_sand) / px
    st = rng.choice(tone[1:], n_sand) if n else np.full(n_sand, 0.6)
    for x, y, r, tt in zip(sx, sy, sr, st):
        cv2.circle(sand, (int(x * 4), int(y * 4)), max(1, int(r * 4)), float(tt), -1, shift=2)
    sand_m = mort & (sand > 0)
    g = np.where(sand_m, sand + 0.03 * fine, g)
    # voids: dark holes with soft edges
    void_tone = 0.03
    g = g * (1 - soft) + void_tone * soft
    g = np.where(void, void_tone + 0.01 * fine, g)

    # --- the scan: dark aggregates on bright mortar (processed/inverted tones), voids stay dark
    if kind == "scan":
        # stones: photo tone t -> scan tone 0.95 - 0.85 t (light stone -> dark); mortar -> bright
        gs = np.where(stone, 0.95 - 0.85 * g, 0.0)
        gs = np.where(mort, 0.80 + 0.6 * (g - mortar), gs)
        gs = np.where(sand_m, 0.95 - 0.85 * sand + 0.03 * fine, gs)
        gs = gs * (1 - soft) + void_tone * soft
        gs = np.where(void, void_tone, gs)
        g = gs
    # --- saw marks (parallel streaks) and a few scratches, on the cut face only
    th = rng.uniform(0, np.pi)
    u = xx * np.cos(th) + yy * np.sin(th)
    saw = v.get("saw", 0.025)
    streak = saw * (np.sin(2 * np.pi * u / (1.8 / px)) * 0.6 + 0.4 * _smooth(rng, (n_px, n_px), 0.8))
    g = np.where(disc, g * (1 + streak), g)
    for _ in range(3):
        p0 = tuple(int(q) for q in rng.uniform(0, n_px, 2))
        p1 = tuple(int(q) for q in rng.uniform(0, n_px, 2))
        sc = np.zeros((n_px, n_px), np.float32)
        cv2.line(sc, p0, p1, 0.08, 1)
        g = np.where(disc, g + sc * (1 if kind == "scan" else 0.8), g)

    # --- background
    bg = v["background"]
    if bg == "black":
        back = 0.01 + 0.004 * _smooth(rng, (n_px, n_px), 3.0)
    elif bg == "cloth":
        back = 0.06 + 0.012 * _smooth(rng, (n_px, n_px), 1.5) + 0.01 * _smooth(rng, (n_px, n_px), 20.0)
    elif bg == "table":
        gx, gy = rng.uniform(-1, 1, 2)
        ramp = 1 + 0.25 * (gx * (xx / n_px - 0.5) + gy * (yy / n_px - 0.5)) * 2
        sh = 1 - 0.3 * np.exp(-(((xx / n_px - rng.uniform(0.2, 0.8)) / 0.3) ** 2
                                + ((yy / n_px - rng.uniform(0.6, 1.0)) / 0.1) ** 2))
        back = 0.78 * ramp * sh + 0.01 * _smooth(rng, (n_px, n_px), 2.0)
    else:  # white paper
        back = 0.92 + 0.01 * _smooth(rng, (n_px, n_px), 2.0)
    img = np.where(disc, g, back).astype(np.float32)
    if bg != "black":
        # a soft shadow of the core on the background
        sh = cv2.GaussianBlur(disc.astype(np.float32), (0, 0), 6.0)
        img = np.where(disc, img, img * (1 - 0.25 * sh))

    # --- lighting: gradient and vignetting (photos; a scanner is flatter)
    if kind != "scan":
        gx, gy = rng.uniform(-1, 1, 2)
        light = 1 + 0.18 * (gx * (xx / n_px - 0.5) + gy * (yy / n_px - 0.5)) * 2
        rr2 = ((xx - c) ** 2 + (yy - c) ** 2) / (0.5 * n_px) ** 2
        light *= 1 - 0.22 * rr2
        img *= light
    else:
        img *= 1 + 0.03 * (yy / n_px - 0.5)
    # --- colour
    if kind == "photo":
        tints = np.array([[1.00, 0.96, 0.88], [0.98, 0.95, 0.95], [1.05, 0.95, 0.90], [0.95, 0.97, 1.02]], np.float32)
        st_tint = tints[rng.integers(0, 4, n + 1)]
        st_tint[0] = (1.08, 1.0, 0.90)     # brownish mastic
        tint = st_tint[ids]
        tint = np.where(sand_m[..., None], np.float32([1.02, 0.98, 0.92]), tint)
        tint = np.where(void[..., None], np.float32([1, 1, 1]), tint)
        bgt = {"table": (0.98, 0.98, 1.0), "cloth": (1.0, 1.0, 1.05), "white": (1, 1, 1), "black": (1, 1, 1)}[bg]
        tint = np.where(disc[..., None], tint, np.float32(bgt))
        img = img[..., None] * tint
    # --- optics, sensor
    img = cv2.GaussianBlur(img, (0, 0), rng.uniform(0.7, 1.1))
    img = img + rng.normal(0, 0.012, img.shape).astype(np.float32)
    if kind == "scan" and v.get("processed"):
        # a processed scan: unsharp masking (a halo at every edge), contrast stretch with clipping, gamma;
        # then the background masked to pure black (a hard, aliased disc edge)
        us_sigma, us_amount = rng.uniform(1.5, 3.0), rng.uniform(0.3, 1.0)
        img = img + us_amount * (img - cv2.GaussianBlur(img, (0, 0), us_sigma))
        lo, hi = np.percentile(img[disc], [rng.uniform(0.2, 2.0), rng.uniform(99.0, 99.9)])
        img = np.clip((img - lo) / (hi - lo), 0, 1) ** rng.uniform(0.8, 1.2)
        img = np.where(disc, img, 0.0)
    elif kind == "scan":
        # scanner grey levels: contrast stretch between percentiles with clipping, gamma, 8 bit
        lo, hi = np.percentile(img[disc], [2.0, 99.5])
        img = np.clip((img - lo) / (hi - lo), 0, 1) ** 0.9
        img = np.where(disc, img, np.clip(0.01 + 0.004 * rng.standard_normal(img.shape), 0, 1))
    out = np.clip(img * 255 + 0.5, 0, 255).astype(np.uint8)
    # --- the frame cuts the disc: crop
    r0, r1, c0, c1 = 0, n_px, 0, n_px
    top0 = int(round(c - R))          # first row of the disc
    for side, f in v["cut"].items():  # f: share of the diameter cut away (0: just touching)
        k = int(round(f * 2 * R))
        if side == "top":
            r0 = max(top0 + k, 0)
        elif side == "bottom":
            r1 = min(n_px - top0 - k, n_px)
        elif side == "left":
            c0 = max(top0 + k, 0)
        elif side == "right":
            c1 = min(n_px - top0 - k, n_px)
    if v.get("processed"):
        # a tight crop: a few pixels of black on the other sides (0.5-3 % of the diameter)
        k = [int(round(rng.uniform(0.005, 0.03) * 2 * R)) for _ in range(3)]
        r1 = min(r1, n_px - top0 + k[0])
        c0, c1 = max(c0, top0 - k[1]), min(c1, n_px - top0 + k[2])
    out, labels, ids = out[r0:r1, c0:c1], labels[r0:r1, c0:c1], ids[r0:r1, c0:c1]
    sand_m = sand_m[r0:r1, c0:c1]
    # --- JPEG
    q = v.get("jpeg")
    if q:
        enc = out if out.ndim == 2 else out[..., ::-1]
        ok, buf = cv2.imencode(".jpg", np.ascontiguousarray(enc), [cv2.IMWRITE_JPEG_QUALITY, int(q)])
        dec = cv2.imdecode(buf, cv2.IMREAD_UNCHANGED)
        out = dec if out.ndim == 2 else dec[..., ::-1].copy()
    if kind == "grey" and out.ndim == 3:
        out = cv2.cvtColor(out, cv2.COLOR_RGB2GRAY)
    return Core(out, labels, px, float(diameter_mm), (c - c0, c - r0), R, variant,
                info={"stone_ids": ids, "sand": sand_m, "stone_tone": tone, "stone_type": typ, "n_stones": n, "kind": kind, "background": bg, "cut": dict(v["cut"]),
                      "coverage": float(stone.sum() / disc.sum()), "void_share": float(void.sum() / disc.sum())})


def otsu_iou_inside(core):
    """The issue's baseline: plain Otsu of the grey image inside the true disc, the aggregate on the side
    a user would pick (dark for a scan, light for a photo); IoU with the true aggregate."""
    img = core.image
    g = img if img.ndim == 2 else cv2.cvtColor(img, cv2.COLOR_RGB2GRAY)
    inside = core.labels > 0
    t, _ = cv2.threshold(g[inside].reshape(-1, 1), 0, 255, cv2.THRESH_BINARY + cv2.THRESH_OTSU)
    agg = ((g <= t) if core.info["kind"] == "scan" else (g > t)) & inside
    tru = core.labels == 2
    return float((agg & tru).sum() / (agg | tru).sum())
