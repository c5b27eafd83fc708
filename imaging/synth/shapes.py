"""Gradations, grain shapes and grain sampling for the synthetic sections (imaging.synth, step 1)."""
from __future__ import annotations

import math

import numpy as np

from asphalt_dem.errors import InputError


#: dense AC-16 grading (percent passing by mass; mid-band of a dense asphalt concrete 0/16)
AC16_DENSE = {
    26.5: 100.0, 19.0: 100.0, 16.0: 95.0, 13.2: 84.0, 9.5: 70.0, 4.75: 48.0, 2.36: 34.0,
    1.18: 24.5, 0.6: 17.5, 0.3: 12.5, 0.15: 9.5, 0.075: 6.0,
}

from asphalt_dem.phases import AGGREGATE, MORTAR, OUTSIDE, RAP, VOID  # noqa: F401  (the one phase table)

from .._gradation import SIEVES_MM  # noqa: F401  (standard sieves, mm, coarse to fine)


# ----------------------------------------------------------------------------------------- gradation

def _check_gradation(gradation, field="gradation"):
    if gradation is None:
        gradation = AC16_DENSE
    try:
        g = {float(k): float(v) for k, v in dict(gradation).items()}
    except (TypeError, ValueError):
        raise InputError("gradation must map sieve size in mm to percent passing", field=field,
                         fix="give e.g. {19: 100, 9.5: 70, 4.75: 48, 2.36: 34}") from None
    if len(g) < 2:
        raise InputError("a gradation needs at least two sieves", field=field,
                         fix="give percent passing at two or more sieve sizes")
    sizes = sorted(g)
    passing = [g[s] for s in sizes]
    if sizes[0] <= 0 or any(p < 0 or p > 100 for p in passing):
        raise InputError("sieve sizes must be > 0 and percent passing within 0-100", field=field,
                         fix="check the gradation table")
    if any(b < a for a, b in zip(passing, passing[1:])):
        raise InputError("percent passing must not fall as the sieve grows", field=field,
                         fix="check the gradation table (cumulative percent passing)")
    if passing[-1] < 100.0:
        raise InputError("the largest sieve must pass 100 %", field=field,
                         fix="add the next larger sieve with 100")
    return dict(zip(sizes, passing))


def _passing_at(gradation, d):
    """Percent passing at size d, interpolated linearly in log(size)."""
    sizes = np.array(sorted(gradation))
    p = np.array([gradation[s] for s in sizes])
    return float(np.interp(np.log(d), np.log(sizes), p, left=0.0 if d < sizes[0] else p[0], right=100.0))


def visible_gradation(gradation, min_grain_mm):
    """The input gradation restricted to visible sizes: percent passing among grains > min_grain_mm.

    ``P_vis(d) = 100 (P(d) - P(dmin)) / (100 - P(dmin))`` for the sieves >= ``min_grain_mm``.
    """
    g = _check_gradation(gradation)
    p0 = _passing_at(g, min_grain_mm)
    if p0 >= 100.0:
        return {}
    out = {}
    for s in sorted(set(list(g) + [min_grain_mm])):
        if s >= min_grain_mm:
            out[s] = 100.0 * (_passing_at(g, s) - p0) / (100.0 - p0)
    return out


def grain_sizes_mm(grains, pixel_mm):
    """Equivalent-circle diameter (mm) and area (mm²) of each grain id 1..n (index 0 dropped)."""
    counts = np.bincount(grains.ravel())[1:].astype(float)
    area = counts * pixel_mm ** 2
    return np.sqrt(4.0 * area / np.pi), area


def grain_gradation(grains, pixel_mm, sieves=None, min_grain_mm=0.0):
    """2D gradation of a grain-id image: sieve mm -> percent of the grain area with d_eq below it.

    Only grains with equivalent diameter >= ``min_grain_mm`` are counted (the resolved ones).
    """
    d, a = grain_sizes_mm(grains, pixel_mm)
    keep = (a > 0) & (d >= min_grain_mm)
    d, a = d[keep], a[keep]
    sieves = SIEVES_MM if sieves is None else sieves
    tot = a.sum()
    return {float(s): (100.0 * a[d < s].sum() / tot if tot > 0 else float("nan")) for s in sieves}


# ------------------------------------------------------------------------------------------- grains

def random_convex_polygon(rng, n_vertices=None, aspect=None):
    """A random convex polygon of unit area centred at its centroid: (n, 2) float array, CCW.

    Vertices at jittered angles around an ellipse of axis ratio ``aspect`` (1.1-2.0, like crushed
    stone), radii perturbed, then the convex hull; retried until it has 5-10 vertices.
    """
    import cv2

    for _ in range(50):
        n = int(rng.integers(5, 11)) if n_vertices is None else int(n_vertices)
        a = aspect if aspect is not None else 1.0 + rng.gamma(2.0, 0.17)
        a = min(a, 2.2)
        ang = (np.arange(n) + rng.uniform(-0.35, 0.35, n)) * 2 * np.pi / n + rng.uniform(0, 2 * np.pi)
        r = 1.0 + rng.uniform(-0.18, 0.18, n)
        pts = np.stack([a * r * np.cos(ang), r * np.sin(ang)], axis=1)
        hull = cv2.convexHull(pts.astype(np.float32)).reshape(-1, 2).astype(float)
        if 5 <= len(hull) <= 10:
            break
    th = rng.uniform(0, 2 * np.pi)
    c, s = np.cos(th), np.sin(th)
    hull = hull @ np.array([[c, s], [-s, c]])
    area, cx, cy = _poly_area_centroid(hull)
    if area < 0:
        hull = hull[::-1]
        area = -area
    hull = (hull - [cx, cy]) / math.sqrt(area)
    return hull


def _poly_area_centroid(p):
    x, y = p[:, 0], p[:, 1]
    xn, yn = np.roll(x, -1), np.roll(y, -1)
    cr = x * yn - xn * y
    a = cr.sum() / 2.0
    if a == 0:
        return 0.0, float(x.mean()), float(y.mean())
    return a, float(((x + xn) * cr).sum() / (6 * a)), float(((y + yn) * cr).sum() / (6 * a))


#: most grains one packing may hold (pymunk time grows with the count: ~2 ms per step at 1000 grains,
#: ~1000 steps; a 150 mm AC-16 section above 2.36 mm packs ~1100, above 1.18 mm ~2700)
MAX_GRAINS = 6000


def expected_grain_count(gradation, min_grain_mm, total_area_mm2):
    """Expected number of grains :func:`sample_grains` draws (mean area of a log-uniform d per class)."""
    vis = visible_gradation(gradation, min_grain_mm)
    sizes = sorted(vis)
    n = 0.0
    for lo, hi in zip(sizes, sizes[1:]):
        share = (vis[hi] - vis[lo]) / 100.0
        if share <= 0:
            continue
        mean_a = math.pi / 4.0 * (hi * hi - lo * lo) / (2.0 * math.log(hi / lo))
        n += share * total_area_mm2 / mean_a
    return n


def sample_grains(rng, gradation, min_grain_mm, total_area_mm2):
    """Grain equivalent diameters (mm) and unit-area shapes whose areas sum to ``total_area_mm2``.

    Each visible sieve class (d_lo, d_hi] gets the area share of the visible gradation; within a
    class, equivalent diameters are uniform in log(d). Returns (d_eq array, list of unit polygons),
    largest first.
    """
    vis = visible_gradation(gradation, min_grain_mm)
    sizes = sorted(vis)
    d_all, shapes = [], []
    for lo, hi in zip(sizes, sizes[1:]):
        share = (vis[hi] - vis[lo]) / 100.0
        target = share * total_area_mm2
        acc = 0.0
        while acc < target:
            d = math.exp(rng.uniform(math.log(lo), math.log(hi)))
            a = math.pi * d * d / 4.0
            # the last grain of a class is kept if it brings the class closer to its target
            if acc + a > target and (acc + a - target) > (target - acc):
                break
            d_all.append(d)
            shapes.append(random_convex_polygon(rng))
            acc += a
    order = np.argsort(d_all)[::-1]
    return np.asarray(d_all)[order], [shapes[i] for i in order]


def rough_outline(rng, shape, d_mm, step_mm=0.35, amp=0.035):
    """A chipped, rough version of a convex unit-area polygon, lying inside it (for rendering).

    Each edge is subdivided every ~``step_mm`` (at the grain's size ``d_mm``) and every point is
    pulled towards the centroid by a smooth random fraction in [0, 2 amp] of its radius, more at
    the corners (chipped edges). Pulling inward only keeps the rough grain inside its convex
    packing shape, so rough grains can never overlap.
    """
    scale = d_mm * math.sqrt(math.pi) / 2.0
    pts = []
    for a, b in zip(shape, np.roll(shape, -1, axis=0)):
        m = max(2, min(40, int(np.hypot(*(b - a)) * scale / step_mm)))
        t = np.arange(m) / m
        pts.append(a + t[:, None] * (b - a))
        pts[-1] = np.column_stack([pts[-1], np.r_[1.0, np.zeros(m - 1)]])  # flag corners
    p = np.vstack(pts)
    corner, p = p[:, 2], p[:, :2]
    k = len(p)
    w = rng.standard_normal(k)
    # smooth along the perimeter (circular), correlation over a few points
    ker = np.exp(-0.5 * (np.arange(-4, 5) / 2.0) ** 2)
    w = np.convolve(np.r_[w[-4:], w, w[:4]], ker / ker.sum(), "valid")
    w = (w - w.min()) / max(np.ptp(w), 1e-12)
    pull = amp * (2.0 * w) + 0.7 * amp * np.convolve(np.r_[corner[-1:], corner, corner[:1]], [0.5, 1, 0.5], "valid")
    return p * (1.0 - np.clip(pull, 0.0, 0.3))[:, None]


def world_polygons(d_eq, shapes, centres, angles, scale=1.0):
    """Vertices in mm (list of (k, 2) arrays) of the grains at their packed poses, scaled by ``scale``
    (one number or one per grain)."""
    out = []
    scale = np.broadcast_to(np.asarray(scale, float), (len(d_eq),))
    for d, sh, c, a, f in zip(d_eq, shapes, centres, angles, scale):
        v = sh * (d * math.sqrt(math.pi) / 2.0) * f
        ca, sa = math.cos(a), math.sin(a)
        out.append(np.stack([c[0] + ca * v[:, 0] - sa * v[:, 1], c[1] + sa * v[:, 0] + ca * v[:, 1]], 1))
    return out
