"""Rasterizing, RAP and void placement, and the photo-like rendering (imaging.synth, steps 3-4)."""
from __future__ import annotations

import math

import numpy as np

from asphalt_dem.errors import InputError

from .shapes import AGGREGATE, MORTAR, OUTSIDE, RAP, VOID


# -------------------------------------------------------------------------------------- rasterizing

_SHIFT = 4  # cv2.fillPoly sub-pixel bits


def _fill(img, poly_px, value):
    import cv2

    pts = np.round(poly_px * (1 << _SHIFT)).astype(np.int32).reshape(-1, 1, 2)
    cv2.fillPoly(img, [pts], value, lineType=cv2.LINE_8, shift=_SHIFT)


def rasterize(polys_mm, origin_mm, pixel_mm, rows, cols, inside):
    """Grain-id image (int32) of the polygons (mm, y up) in a rows×cols frame.

    ``origin_mm`` = world (x, y) of the top-left image corner; pixel (r, c) has centre
    (x0 + (c + .5) p, y0 - (r + .5) p). Pixels outside ``inside`` (bool mask) are 0. Also returns the
    number of pixels covered by more than one polygon (overlap check). Grains with no pixel inside
    are dropped; ids are renumbered 1..n in order of the input.
    """
    import cv2

    x0, y0 = origin_mm
    grains = np.zeros((rows, cols), np.int32)
    count = np.zeros((rows, cols), np.uint8)
    tmp = np.zeros((rows, cols), np.uint8)
    overlap = 0
    for k, p in enumerate(polys_mm, start=1):
        px = np.stack([(p[:, 0] - x0) / pixel_mm - 0.5, (y0 - p[:, 1]) / pixel_mm - 0.5], 1)
        c0, r0 = np.floor(px.min(0)).astype(int)
        c1, r1 = np.ceil(px.max(0)).astype(int) + 1
        if c1 < 0 or r1 < 0 or c0 >= cols or r0 >= rows:
            continue
        c0, r0 = max(c0, 0), max(r0, 0)
        c1, r1 = min(c1, cols), min(r1, rows)
        sub = tmp[r0:r1, c0:c1]
        sub[:] = 0
        _fill(sub, px - [c0, r0], 1)
        m = sub.astype(bool)
        overlap += int((count[r0:r1, c0:c1][m] > 0).sum())
        count[r0:r1, c0:c1][m] += 1
        grains[r0:r1, c0:c1][m] = k
    grains[~inside] = 0
    # renumber consecutive in input order
    present = np.unique(grains)
    present = present[present > 0]
    lut = np.zeros(len(polys_mm) + 1, np.int32)
    lut[present] = np.arange(1, len(present) + 1)
    return lut[grains], int(overlap), present


def _assign_rap(rng, areas, rap_pct):
    """Pick grains as RAP so their area share is as close to rap_pct as the grain sizes allow."""
    n = len(areas)
    is_rap = np.zeros(n, bool)
    total = areas.sum()
    if total <= 0 or rap_pct <= 0:
        return is_rap
    target = rap_pct / 100.0 * total
    acc = 0.0
    order = rng.permutation(n)
    for i in order:
        if abs(acc + areas[i] - target) < abs(acc - target):
            is_rap[i] = True
            acc += areas[i]
    # then swap a RAP grain for a virgin one wherever that brings the share closer (a few passes)
    for _ in range(3):
        improved = False
        rap_idx, vir_idx = np.nonzero(is_rap)[0], np.nonzero(~is_rap)[0]
        if len(rap_idx) == 0 or len(vir_idx) == 0:
            break
        for i in rng.permutation(rap_idx):
            delta = areas[vir_idx] - areas[i]  # swap i (RAP -> virgin) with j (virgin -> RAP)
            j = int(np.argmin(np.abs(acc + delta - target)))
            if abs(acc + delta[j] - target) < abs(acc - target) - 1e-9:
                jj = vir_idx[j]
                is_rap[i], is_rap[jj] = False, True
                acc += delta[j]
                vir_idx[j] = i
                improved = True
        if not improved:
            break
    return is_rap


def paint_phases(rng, grains, inside, rap_pct, pixel_mm, void_pct):
    """The phase image of a section from its grain-id image (ids 1..n): grains drawn as RAP by area share
    (:func:`_assign_rap`), the rest virgin aggregate, mortar elsewhere inside, then the air voids in the
    mortar (:func:`_place_voids`). Returns (labels uint8, grain_phase uint8 of length n + 1)."""
    n = int(grains.max())
    areas = np.bincount(grains.ravel(), minlength=n + 1)[1:].astype(float)
    is_rap = _assign_rap(rng, areas, rap_pct)
    grain_phase = np.zeros(n + 1, np.uint8)
    grain_phase[1:] = np.where(is_rap, RAP, AGGREGATE)
    labels = np.where(inside, MORTAR, OUTSIDE).astype(np.uint8)
    labels[grains > 0] = grain_phase[grains[grains > 0]]
    return _place_voids(rng, labels, pixel_mm, void_pct), grain_phase


def _smooth_noise(rng, shape, sigma_px, dtype=np.float32):
    """Unit-variance Gaussian-filtered white noise (correlation length ~sigma_px), fast for big sigma."""
    import cv2

    rows, cols = shape
    sigma_px = max(float(sigma_px), 0.3)
    f = max(1, int(sigma_px // 3))  # draw on a coarser grid and upsample
    r, c = rows // f + 3, cols // f + 3
    z = rng.standard_normal((r, c), dtype=np.float32)
    s = sigma_px / f
    if s > 0.3:
        z = cv2.GaussianBlur(z, (0, 0), s, borderType=cv2.BORDER_REFLECT)
    if f > 1:
        z = cv2.resize(z, (c * f, r * f), interpolation=cv2.INTER_CUBIC)
    z = z[:rows, :cols]
    sub = z[::3, ::3]
    mu, sd = float(sub.mean()), float(sub.std())
    z -= np.float32(mu)
    z *= np.float32(1.0 / (sd if sd > 0 else 1.0))
    return z


def _place_voids(rng, labels, pixel_mm, void_pct):
    """Mark air voids (phase 4) in mortar pixels until they make void_pct of the specimen area."""
    import cv2

    inside = int((labels > 0).sum())
    target = int(round(void_pct / 100.0 * inside))
    if target <= 0:
        return labels
    mortar = labels == MORTAR
    if mortar.sum() < target:
        raise InputError(f"void_pct {void_pct} is more than the mortar area allows", field="void_pct",
                         fix="lower --void-pct or the aggregate fraction")
    rows, cols = labels.shape
    mr, mc = np.nonzero(mortar)
    n_void = 0
    tries = 0
    voids = np.zeros_like(labels, dtype=np.uint8)
    min_in = 0.7  # a void is a hole in the mortar: keep blobs that lie mostly in mortar
    while n_void < target and tries < 50000:
        tries += 1
        if tries % 5000 == 0:
            min_in *= 0.6  # crowded mortar: accept blobs touching the grains more
        # void size: log-normal equivalent diameter, median 0.8 mm, 0.25-3 mm, and no larger than
        # the area still to place (so the total lands on the target)
        d = float(np.clip(rng.lognormal(math.log(0.8), 0.5), 0.25, 3.0))
        d_rem = math.sqrt(4.0 * (target - n_void) / math.pi) * pixel_mm
        d = max(min(d, 1.15 * d_rem), 2.0 * pixel_mm)
        j = int(rng.integers(len(mr)))
        r, c = mr[j], mc[j]
        a = 1.0 + rng.gamma(2.0, 0.2)
        ax = (0.5 * d * math.sqrt(a) / pixel_mm, 0.5 * d / math.sqrt(a) / pixel_mm)
        # rounded irregular bubble: an ellipse with a smooth random radius (two low harmonics)
        k = 18
        ang = np.arange(k) * 2 * np.pi / k
        h = rng.normal(0, 0.12, 4)
        rad = 1.0 + h[0] * np.cos(2 * ang + h[1] * 10) + h[2] * np.cos(3 * ang + h[3] * 10)
        th = rng.uniform(0, np.pi)
        ex, ey = ax[0] * rad * np.cos(ang), ax[1] * rad * np.sin(ang)
        pts = np.stack([c + ex * math.cos(th) - ey * math.sin(th), r + ex * math.sin(th) + ey * math.cos(th)], 1)
        h = d / pixel_mm + 3
        rr0, rr1 = int(max(r - h, 0)), int(min(r + h + 1, rows))
        cc0, cc1 = int(max(c - h, 0)), int(min(c + h + 1, cols))
        sub = np.zeros((rr1 - rr0, cc1 - cc0), np.uint8)
        _fill(sub, pts - [cc0, rr0], 1)
        blob = sub > 0
        m = blob & mortar[rr0:rr1, cc0:cc1] & (voids[rr0:rr1, cc0:cc1] == 0)
        nm = int(m.sum())
        if nm == 0 or nm < min_in * int(blob.sum()):
            continue
        if n_void + nm - target > target - n_void:  # overshoots more than it helps
            continue
        voids[rr0:rr1, cc0:cc1][m] = 1
        n_void += nm
    del cv2
    out = labels.copy()
    out[voids > 0] = VOID
    return out


# ----------------------------------------------------------------------------------------- render

def _boundary_distance_mm(grains, pixel_mm):
    """Distance (mm) of each grain pixel to the nearest pixel not of the same grain."""
    import cv2

    g = grains
    edge = np.zeros(g.shape, bool)
    edge[:-1, :] |= g[:-1, :] != g[1:, :]
    edge[1:, :] |= g[1:, :] != g[:-1, :]
    edge[:, :-1] |= g[:, :-1] != g[:, 1:]
    edge[:, 1:] |= g[:, 1:] != g[:, :-1]
    src = np.where(edge | (g == 0), 0, 255).astype(np.uint8)
    dist = cv2.distanceTransform(src, cv2.DIST_L2, 3)
    return (dist + 0.5) * pixel_mm


def render(rng, labels, grains, grain_phase, pixel_mm, *, lighting=True, noise=True, background="light",
           rap_film_mm=(0.2, 0.5)):
    """Photo-like RGB uint8 image of a section given its truth (labels, grains)."""
    import cv2

    rows, cols = labels.shape
    n = len(grain_phase) - 1
    px_per_mm = 1.0 / pixel_mm
    img = np.empty((rows, cols, 3), np.float32)

    # --- mortar: dark grey mastic with sand grains (the fine aggregate below min_grain_mm)
    mortar_base = np.array([60.0, 59.0, 57.0], np.float32) + np.float32(rng.uniform(-6, 6))
    n_fine = _smooth_noise(rng, (rows, cols), 0.08 * px_per_mm)
    n_mid = _smooth_noise(rng, (rows, cols), 0.6 * px_per_mm)
    n_big = _smooth_noise(rng, (rows, cols), 4.0 * px_per_mm)
    sand_a = _smooth_noise(rng, (rows, cols), 0.12 * px_per_mm)
    sand_b = _smooth_noise(rng, (rows, cols), 0.3 * px_per_mm)
    # sand grains: small light specks (~0.2-1 mm), a few percent of the mortar, moderate contrast
    sand = np.clip(sand_a - 1.5, 0, 0.6) * 50.0 + np.clip(sand_b - 1.8, 0, 0.5) * 70.0
    m = n_fine * 4.0 + n_mid * 3.0 + n_big * 4.0 + sand
    img[:] = mortar_base
    img += m[..., None]

    # --- aggregates: per grain a rock type, tone, texture, crystals and a little shading
    if n > 0:
        gid = grains
        has = gid > 0
        # rock types: limestone (light, fine), granite (grey, dark and white crystals),
        # sandstone / porphyry (warm, mottled), diabase (darker grey, fine)
        tones = np.array([[186, 182, 172], [166, 164, 160], [176, 160, 146], [128, 128, 126]], np.float32)
        kind = rng.choice(4, n + 1, p=[0.4, 0.3, 0.18, 0.12])
        base = tones[kind] * rng.uniform(0.9, 1.1, (n + 1, 1)).astype(np.float32) \
            + rng.normal(0, 2.0, (n + 1, 3)).astype(np.float32)
        rap = grain_phase == RAP
        # RAP stone: duller and slightly darker (binder stained), tone a little warmer
        base[rap] = base[rap] * np.array([0.84, 0.82, 0.79], np.float32)
        amp_fine = np.array([4, 7, 6, 5], np.float32)[kind] * rng.uniform(0.7, 1.3, n + 1).astype(np.float32)
        amp_mott = np.array([5, 4, 12, 3], np.float32)[kind] * rng.uniform(0.6, 1.4, n + 1).astype(np.float32)
        amp_dark = np.array([8, 70, 15, 10], np.float32)[kind] * rng.uniform(0.5, 1.2, n + 1).astype(np.float32)
        amp_light = np.array([20, 40, 10, 25], np.float32)[kind] * rng.uniform(0.3, 1.2, n + 1).astype(np.float32)
        # full-frame arithmetic with per-grain parameters gathered through the id image (faster than
        # fancy-indexing the grain pixels once the section has millions of pixels)
        xt_a = _smooth_noise(rng, (rows, cols), 0.16 * px_per_mm)
        xt_b = _smooth_noise(rng, (rows, cols), 0.18 * px_per_mm)
        mott = _smooth_noise(rng, (rows, cols), 1.2 * px_per_mm)
        rr, cc = np.nonzero(has)
        g = gid[rr, cc]
        cnt = np.bincount(g, minlength=n + 1).astype(np.float64)
        cnt[cnt == 0] = 1
        cy = (np.bincount(g, weights=rr, minlength=n + 1) / cnt).astype(np.float32)
        cx = (np.bincount(g, weights=cc, minlength=n + 1) / cnt).astype(np.float32)
        del rr, cc, g
        slope = rng.normal(0, 1.2, (n + 1, 2)).astype(np.float32) * np.float32(pixel_mm)  # grey levels per mm
        # shading slope . (x - cx) = slope_x x + slope_y y - (slope . c): per-grain offset in a lut
        off = slope[:, 0] * cx + slope[:, 1] * cy
        colv = np.arange(cols, dtype=np.float32)[None, :]
        rowv = np.arange(rows, dtype=np.float32)[:, None]
        val = slope[gid, 0] * colv
        val += slope[gid, 1] * rowv
        val -= off[gid]
        val += amp_fine[gid] * n_fine
        val += amp_mott[gid] * mott
        val -= amp_dark[gid] * np.clip(xt_a - 1.2, 0, 0.8)
        val += amp_light[gid] * np.clip(xt_b - 1.5, 0, 0.8)
        agg_img = base[gid] + val[..., None]
        np.copyto(img, agg_img, where=has[..., None])
        del agg_img, val, xt_a, xt_b, mott
        # RAP film: dark aged binder, thickness varying around the rim
        if rap.any():
            dist = _boundary_distance_mm(grains, pixel_mm)
            t0 = rng.uniform(rap_film_mm[0], rap_film_mm[1], n + 1).astype(np.float32)
            var = _smooth_noise(rng, (rows, cols), 0.8 * px_per_mm)
            thick = t0[gid] * np.clip(1.0 + 0.35 * var, 0.45, 1.6)
            film = has & rap[gid] & (dist <= thick)
            film_col = np.array([30.0, 29.0, 28.0], np.float32)
            img[film] = film_col + (n_fine[film] * 4.0)[:, None]

    # --- voids: very dark holes with a soft dark-grey rim
    vmask = labels == VOID
    img[vmask] = np.array([14.0, 13.0, 13.0], np.float32) + (n_fine[vmask] * 2.0)[:, None]

    # --- background (outside)
    out = labels == OUTSIDE
    if out.any():
        bg = np.array([228, 226, 220] if background == "light" else [12, 12, 14], np.float32)
        img[out] = bg + (n_mid[out] * 2.0)[:, None]

    # --- saw marks on the cut face: faint parallel striations (period ~1 mm, 1-2 grey levels)
    if noise and not out.all():
        th = rng.uniform(0, np.pi)
        period_px = rng.uniform(0.8, 1.5) * px_per_mm
        yy = np.arange(rows, dtype=np.float32)[:, None]
        xx = np.arange(cols, dtype=np.float32)[None, :]
        u = np.float32(math.cos(th)) * xx + np.float32(math.sin(th)) * yy
        marks = np.sin(u * np.float32(2 * np.pi / period_px)) * (1.0 + 0.5 * n_big)
        marks *= np.float32(rng.uniform(1.0, 2.0))
        marks[out] = 0.0
        img += marks[..., None]
        del marks, u
    # --- optics: slight blur, lighting gradient, vignetting, white balance, sensor noise
    img = cv2.GaussianBlur(img, (0, 0), 0.7)
    if lighting:
        img *= (1.0 + rng.normal(0, 0.02, 3)).astype(np.float32)  # the camera's white balance
        yy = (np.arange(rows, dtype=np.float32) / max(rows - 1, 1) - 0.5)[:, None]
        xx = (np.arange(cols, dtype=np.float32) / max(cols - 1, 1) - 0.5)[None, :]
        th = rng.uniform(0, 2 * np.pi)
        amp = rng.uniform(0.12, 0.2)
        light = 1.0 + amp * (np.cos(th) * xx + np.sin(th) * yy) * 2 - 0.12 * (xx ** 2 + yy ** 2) * 2
        img *= light[..., None]
    if noise:
        img += rng.standard_normal(img.shape, dtype=np.float32) * np.float32(3.0)
    return np.clip(img + 0.5, 0, 255).astype(np.uint8)


def _count_touching(grains):
    """Number of grains that share a 4-connected pixel edge with another grain."""
    g = grains
    pairs = []
    for a, b in ((g[:-1, :], g[1:, :]), (g[:, :-1], g[:, 1:])):
        m = (a > 0) & (b > 0) & (a != b)
        pairs.append(a[m])
        pairs.append(b[m])
    return int(len(np.unique(np.concatenate(pairs)))) if pairs else 0


def _keep_largest_piece(grains):
    """In place: pixels of a grain outside its largest 8-connected piece become 0 (mortar)."""
    from scipy import ndimage

    eight = np.ones((3, 3), bool)
    for k, sl in enumerate(ndimage.find_objects(grains), start=1):
        if sl is None:
            continue
        sub = grains[sl]
        m = sub == k
        lab, npieces = ndimage.label(m, structure=eight)
        if npieces > 1:
            big = np.argmax(np.bincount(lab.ravel())[1:]) + 1
            sub[m & (lab != big)] = 0
