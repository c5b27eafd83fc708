"""Synthetic asphalt cross-sections with exact truth: the image pipeline's test bench.

A section is built in four steps:

1. :func:`sample_grains` draws random convex polygons (5-10 vertices, elongation like crushed stone)
   from a gradation, so that the *area* share of each sieve class equals its share of the coarse
   aggregate (Delesse: area fraction in a section = volume fraction in the body).
2. :func:`deposit` packs them by gravity deposition in a 2D rigid-body simulation (pymunk): the grains
   are laid, well mixed, on a skyline in a box wider than the specimen, fall and settle, are shaken,
   settle again and relax. During packing each grain is inflated by a factor (its mortar shell); the
   drawn grain is the polygon shrunk back about its centroid (with a rough, chipped outline inside its
   convex shape), so drawn grains stay apart where the shells touch, and the aggregate area fraction
   comes out like that of a dense mix (about 45-60 %) instead of the ~88 % of a bare packing. A share
   ``contact_pct`` of the grains is packed slightly *under* size instead: two such neighbours share a
   contact face when drawn (stone-on-stone contacts for the grain separation to resolve).
3. The section window (a circle of ``diameter_mm`` or a full-frame rectangle; by default the most
   representative of a grid of windows) cuts the packing; :func:`rasterize` draws the grains into an
   id image, then RAP grains and air voids are chosen so their area shares match ``rap_pct`` and
   ``void_pct``.
4. :func:`render` paints a photo-like RGB image: dark-grey sandy mortar, light stone aggregates with
   texture and grain-to-grain variation, RAP aggregates with a dark aged-binder rim and a duller stone,
   very dark voids, a distinct background, a smooth lighting gradient, blur and sensor noise.

The label images are the truth; the photo is only derived from them.

Truth gradation (:func:`grain_gradation`): each grain's size is its equivalent-circle diameter
``d = sqrt(4 A / pi)`` (A = its pixel area × pixel_mm²); the percent passing a sieve is the area of the
grains with ``d`` below the sieve over the area of all visible grains. The input gradation restricted to
the visible sizes (:func:`visible_gradation`) is the same curve rescaled to 0-100 % between
``min_grain_mm`` and the top size; the generator draws equivalent diameters from that curve, so the two
agree up to sampling, the cut at the outline, and the final area-fraction correction.

Examples
--------
>>> sec = make_section(diameter_mm=60.0, pixel_mm=0.2, rap_pct=30.0, seed=1)
>>> sec.image.shape[2], int(sec.labels.max()) <= 4
(3, True)
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from asphalt_dem.errors import InputError
from asphalt_dem.phases import AGGREGATE, MORTAR, NAMES as _PHASE_NAMES, OUTSIDE, RAP, VOID  # noqa: F401

from ._gradation import SIEVES_MM  # noqa: F401  (standard sieves, mm, coarse to fine)

#: dense AC-16 grading (percent passing by mass; mid-band of a dense asphalt concrete 0/16)
AC16_DENSE = {
    26.5: 100.0, 19.0: 100.0, 16.0: 95.0, 13.2: 84.0, 9.5: 70.0, 4.75: 48.0, 2.36: 34.0,
    1.18: 24.5, 0.6: 17.5, 0.3: 12.5, 0.15: 9.5, 0.075: 6.0,
}


@dataclasses.dataclass
class Section:
    """A synthetic section and its truth.

    Attributes
    ----------
    image : (rows, cols, 3) uint8 RGB photo-like image
    labels : (rows, cols) uint8 phase ids (0 outside, 1 mortar, 2 virgin aggregate, 3 RAP, 4 void)
    grains : (rows, cols) int32 grain id, 0 = no grain; ids 1..n_grains, touching grains distinct
    grain_phase : (n_grains + 1,) uint8 phase of each grain id (index 0 unused, 0)
    pixel_mm, diameter_mm : pixel size and specimen diameter (for ``shape="rect"``: the width)
    center_px : (column, row) of the specimen centre in the image
    gradation : the input gradation used, sieve mm -> percent passing
    shape : "circle" or "rect"
    info : dict of diagnostics (packing overlap, inflation, timings, counts)
    """

    image: np.ndarray
    labels: np.ndarray
    grains: np.ndarray
    grain_phase: np.ndarray
    pixel_mm: float
    diameter_mm: float
    center_px: tuple
    gradation: dict
    shape: str = "circle"
    min_grain_mm: float = 2.36
    info: dict = dataclasses.field(default_factory=dict)

    @property
    def n_grains(self):
        return len(self.grain_phase) - 1

    def area_fractions(self):
        """Phase area fractions of the specimen (phase name -> fraction of the non-0 pixels)."""
        inside = self.labels > 0
        n = max(int(inside.sum()), 1)
        names = {k: _PHASE_NAMES[k] for k in (MORTAR, AGGREGATE, RAP, VOID)}
        return {name: float((self.labels == k).sum()) / n for k, name in names.items()}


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


# ----------------------------------------------------------------------------------------- packing

def deposit(rng, d_eq, shapes, box_w_mm, inflate=1.25, shake=True, friction=0.4, max_steps=4000,
            dt=1.0 / 1000.0, iterations=15, relax_steps=60, mixed=True):
    """Gravity deposition of the inflated grains in a box of width ``box_w_mm`` (pymunk).

    Grains start on a skyline (random sequential deposition without rolling, well-mixed order when
    ``mixed``), fall under gravity (9.81 m/s², friction ``friction``, no restitution), settle, are
    shaken sideways (box walls oscillating at 20 Hz, amplitude 5 % of the box width, decaying), settle
    again, and relax without gravity. ``inflate`` is one factor or one per grain. Returns
    (centres (n, 2) mm, angles (n,) rad, info dict). y is up, the floor at y = 0.
    """
    import pymunk

    n = len(d_eq)
    infl = np.broadcast_to(np.asarray(inflate, float), (n,))  # one factor or one per grain
    space = pymunk.Space()
    space.gravity = (0.0, -9810.0)  # mm/s²
    space.iterations = int(iterations)
    space.damping = 0.6
    space.collision_slop = 0.002 * float(np.min(d_eq)) if n else 0.01
    box = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
    wall_h = 50.0 * box_w_mm
    t = 0.05 * float(np.max(d_eq)) if n else 1.0
    walls = [pymunk.Segment(box, (-t, -t), (box_w_mm + t, -t), t),
             pymunk.Segment(box, (-t, -t), (-t, wall_h), t),
             pymunk.Segment(box, (box_w_mm + t, -t), (box_w_mm + t, wall_h), t)]
    for w in walls:
        w.friction = friction
    space.add(box, *walls)

    # initial state: random sequential deposition without rolling on a skyline (each grain, in random
    # order and at a random x, rests where its lower outline first meets the heap below); the physics
    # then only has to close the gaps under overhangs, which is much faster than a free fall
    bin_w = 0.25 * float(np.min(d_eq)) if n else 1.0
    nb = int(math.ceil(box_w_mm / bin_w))
    sky = np.zeros(nb)
    order, xfrac = _mixed_order(rng, d_eq) if mixed else (rng.permutation(n), rng.uniform(0, 1, n))
    bodies = [None] * n
    for i in order:
        verts = shapes[i] * (d_eq[i] * math.sqrt(math.pi) / 2.0) * infl[i]  # unit area -> area pi d²/4
        low, up, x0 = _column_profile(verts, bin_w)
        w = len(low)
        b0 = min(int(xfrac[i] * (max(nb - w, 0) + 1)), max(nb - w, 0))
        w = min(w, nb - b0)
        gap = 0.02 * d_eq[i] * infl[i]
        yb = float(np.max(sky[b0:b0 + w] - low[:w])) + gap
        sky[b0:b0 + w] = np.maximum(sky[b0:b0 + w], yb + up[:w])
        cx = (b0 + 0.5) * bin_w - x0
        area = math.pi * (d_eq[i] * infl[i]) ** 2 / 4.0
        vl = [tuple(v) for v in verts]
        body = pymunk.Body(area, pymunk.moment_for_poly(area, vl))
        body.position = (cx, yb)
        poly = pymunk.Poly(body, vl)
        poly.friction = friction
        poly.elasticity = 0.0
        space.add(body, poly)
        bodies[i] = body

    vscale = float(np.min(d_eq)) if n else 1.0
    steps = 0

    def settle(limit):
        nonlocal steps
        for k in range(limit):
            space.step(dt)
            steps += 1
            if k % 50 == 49:
                sp = np.sort([b.velocity.length for b in bodies])
                vq = sp[int(0.98 * (len(sp) - 1))] if len(sp) else 0.0
                if vq < 2.0 * vscale:  # 98 % slower than 2 smallest diameters per second: at rest
                    return k + 1
        return limit

    s1 = settle(max_steps)
    s2 = 0
    if shake:
        amp_v = 0.05 * box_w_mm * 2 * np.pi * 20.0
        n_shake = 300
        for k in range(n_shake):
            ph = 2 * np.pi * 20.0 * k * dt
            box.velocity = (amp_v * math.cos(ph) * (1 - k / n_shake), 0.0)
            space.step(dt)
            steps += 1
        box.velocity = (0.0, 0.0)
        s2 = settle(max_steps)
    # relax: without gravity the solver's position correction removes the penetrations that the
    # weight of a deep pile leaves (the iterative solver does not converge through 40 layers)
    space.gravity = (0.0, 0.0)
    space.collision_bias = 1e-6  # correct ~1.4 % of an overlap per 1/1000 s step
    for b in bodies:
        b.velocity = (0.0, 0.0)
        b.angular_velocity = 0.0
    for _ in range(relax_steps):
        space.step(dt)
        steps += 1
        for b in bodies:
            b.velocity = (0.0, 0.0)
            b.angular_velocity = 0.0
    # undo the box's net horizontal drift (walls moved)
    dx = box.position.x
    centres = np.array([[b.position.x - dx, b.position.y - box.position.y] for b in bodies]).reshape(-1, 2)
    angles = np.array([b.angle for b in bodies])
    info = {"steps": steps, "settle_steps": [s1, s2], "inflate": float(np.mean(infl))}
    return centres, angles, info


def _mixed_order(rng, d_eq):
    """Drop order and horizontal positions (0-1) of a well-mixed batch.

    Grains of each size class (half-octave bins) are spread evenly through the drop sequence (one per
    stratum, jittered) and across the box (a golden-ratio sequence with a random start), so every layer
    of the pile carries each class's share: a well-mixed mix, without the Poisson clusters of big
    stones that a fully random order leaves (and that make small sections scatter in gradation).
    """
    n = len(d_eq)
    cls = np.floor(2.0 * np.log2(d_eq / d_eq.min())).astype(int) if n else np.zeros(0, int)
    key = np.empty(n)
    xfrac = np.empty(n)
    phi = (math.sqrt(5.0) - 1.0) / 2.0
    for c in np.unique(cls):
        idx = np.nonzero(cls == c)[0]
        idx = idx[rng.permutation(len(idx))]
        m = len(idx)
        key[idx] = (np.arange(m) + rng.uniform(0, 1, m)) / m
        xfrac[idx] = (rng.uniform() + phi * np.arange(m) + rng.uniform(-0.15, 0.15, m)) % 1.0
    return np.argsort(key, kind="stable"), xfrac


def _column_profile(verts, bin_w):
    """Lower and upper outline of a convex polygon per x-column of width bin_w.

    Returns (low, up, x0): the lowest and highest y of the polygon in column j, whose centre is at
    local x = x0 + j * bin_w.
    """
    xmin, xmax = float(verts[:, 0].min()), float(verts[:, 0].max())
    nb = max(1, int(math.ceil((xmax - xmin) / bin_w)))
    xs = xmin + (np.arange(nb) + 0.5) * bin_w
    xs = np.clip(xs, xmin + 1e-9, xmax - 1e-9)
    # intersect vertical lines with every edge; convex -> min/max of crossings
    a, b = verts, np.roll(verts, -1, axis=0)
    lo = np.full(nb, np.inf)
    hi = np.full(nb, -np.inf)
    for (x1, y1), (x2, y2) in zip(a, b):
        if x1 == x2:
            continue
        t = (xs - x1) / (x2 - x1)
        m = (t >= 0) & (t <= 1)
        y = y1 + t[m] * (y2 - y1)
        lo[m] = np.minimum(lo[m], y)
        hi[m] = np.maximum(hi[m], y)
    bad = ~np.isfinite(lo)
    lo[bad] = float(verts[:, 1].min())
    hi[bad] = float(verts[:, 1].max())
    return lo, hi, xmin + 0.5 * bin_w


def overlap_fraction(polys):
    """Exact pairwise overlap of convex polygons: sum of intersection areas / sum of areas."""
    import cv2
    from scipy.spatial import cKDTree

    if len(polys) < 2:
        return 0.0
    cen = np.array([p.mean(0) for p in polys])
    ext = np.array([np.max(np.hypot(*(p - c).T)) for p, c in zip(polys, cen)])
    tree = cKDTree(cen)
    pairs = tree.query_pairs(2.0 * float(ext.max()), output_type="ndarray")
    inter = 0.0
    for i, j in pairs:
        if np.hypot(*(cen[i] - cen[j])) < ext[i] + ext[j]:
            a, _ = cv2.intersectConvexConvex(polys[i].astype(np.float32), polys[j].astype(np.float32))
            inter += max(float(a), 0.0)
    total = sum(abs(_poly_area_centroid(p)[0]) for p in polys)
    return inter / total if total > 0 else 0.0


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


# ------------------------------------------------------------------------------------- make_section

def _check_positive(name, v):
    try:
        v = float(v)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a number, got {v!r}", field=name, fix=f"give a number for {name}") from None
    if not (v > 0 and math.isfinite(v)):
        raise InputError(f"{name} must be > 0, got {v}", field=name, fix=f"give a positive {name}")
    return v


def make_section(diameter_mm=100.0, pixel_mm=0.1, rap_pct=20.0, seed=0, gradation=None, void_pct=3.0,
                 lighting=True, noise=True, min_grain_mm=2.36, *, shape="circle", height_mm=None,
                 aggregate_pct=None, background="light", shake=True, margin_px=None, rough_edges=True,
                 representative=True, contact_pct=10.0):
    """A synthetic asphalt cross-section with its exact truth.

    Parameters
    ----------
    diameter_mm : specimen diameter (``shape="rect"``: the width of the full-frame slab)
    pixel_mm : pixel size in mm
    rap_pct : RAP share of the coarse (visible) aggregate area, 0-100
    seed : random seed; the same seed gives the identical section
    gradation : sieve mm -> percent passing by mass (default :data:`AC16_DENSE`)
    void_pct : air-void area, percent of the specimen area
    lighting, noise : add the uneven lighting / sensor noise
    min_grain_mm : grains finer than this stay in the mortar; coarser ones are drawn as grains
    shape : "circle" (a core section cut from the packing, outside = background) or "rect"
        (a prism / slab filling the whole frame, no 0 pixels)
    height_mm : height of the rect section (default: diameter_mm)
    aggregate_pct : coarse aggregate, percent of section area (default: 84 % aggregate volume times the
        coarse share of the gradation, ~55 % for AC-16 above 2.36 mm)
    background : "light" (white table) or "dark" (black cloth) outside the disc
    margin_px : background border around the disc (default 4 % of the diameter)
    rough_edges : chipped, rough grain outlines (inside the convex packing shape) instead of straight edges
    contact_pct : percent of the grains drawn filling their packing shell; two such neighbours touch
        (a shared contact face, as stone-on-stone contacts in a dense mix); 0 = all grains apart
    representative : cut the section where its gradation is closest to the input, among a grid of
        windows in the packing (like choosing a representative slice); False: the central window

    Returns
    -------
    Section
    """
    import time

    t_start = time.perf_counter()
    D = _check_positive("diameter_mm", diameter_mm)
    p = _check_positive("pixel_mm", pixel_mm)
    dmin = _check_positive("min_grain_mm", min_grain_mm)
    try:
        rap_pct, void_pct = float(rap_pct), float(void_pct)
    except (TypeError, ValueError):
        raise InputError("rap_pct and void_pct must be numbers", field="rap_pct/void_pct",
                         fix="give percentages 0-100") from None
    if not 0.0 <= rap_pct <= 100.0:
        raise InputError(f"rap_pct must be within 0-100, got {rap_pct}", field="rap_pct",
                         fix="give the RAP share of the coarse aggregate in percent, 0-100")
    if not 0.0 <= void_pct < 30.0:
        raise InputError(f"void_pct must be within 0-30, got {void_pct}", field="void_pct",
                         fix="give the air-void area in percent (typ. 2-8)")
    try:
        contact_pct = float(contact_pct)
    except (TypeError, ValueError):
        contact_pct = float("nan")
    if not 0.0 <= contact_pct <= 80.0:
        raise InputError(f"contact_pct must be within 0-80, got {contact_pct}", field="contact_pct",
                         fix="give the percent of grains drawn touching their neighbours, 0-80")
    if shape not in ("circle", "rect"):
        raise InputError(f"shape must be 'circle' or 'rect', got {shape!r}", field="shape",
                         fix="use circle (core) or rect (prism, slab)")
    if background not in ("light", "dark"):
        raise InputError(f"background must be 'light' or 'dark', got {background!r}", field="background",
                         fix="use light or dark")
    if dmin / p < 3.0:
        raise InputError(f"pixel_mm {p} is too coarse for grains of {dmin} mm (need >= 3 pixels across)",
                         field="pixel_mm", fix=f"use pixel_mm <= {dmin / 3:.3g} or a larger min_grain_mm")
    g = _check_gradation(gradation)
    top = min(s for s in g if g[s] >= 100.0)  # top size: the smallest sieve passing 100 %
    if dmin >= top:
        raise InputError(f"min_grain_mm {dmin} leaves no visible grains (top size {top} mm)",
                         field="min_grain_mm", fix="lower min_grain_mm")
    H = D if height_mm is None else _check_positive("height_mm", height_mm)
    if D / p > 20000 or H / p > 20000:
        raise InputError(f"image would be {D / p:.0f} px wide: too large", field="pixel_mm",
                         fix="use a larger pixel_mm (at most 20000 px across)")
    p_coarse = 100.0 - _passing_at(g, dmin)
    phi = min(0.84 * p_coarse / 100.0, 0.65) if aggregate_pct is None else float(aggregate_pct) / 100.0
    if not 0.05 <= phi <= 0.7:
        raise InputError(f"aggregate fraction {phi * 100:.0f} % is outside 5-70 %", field="aggregate_pct",
                         fix="give aggregate_pct within 5-70")
    if void_pct / 100.0 > 0.8 * (1.0 - phi):
        raise InputError(f"void_pct {void_pct} does not fit in the mortar ({(1 - phi) * 100:.0f} %)",
                         field="void_pct", fix="lower void_pct")
    rng = np.random.default_rng(seed)

    # --- grains and packing: a box wider and taller than the section
    dmax = top
    sec_w, sec_h = (D, D) if shape == "circle" else (D, H)
    box_w = sec_w + 2.0 * dmax + 0.1 * sec_w
    fill_h = sec_h + 3.0 * dmax + 0.08 * sec_h
    packed_phi = 0.88  # area fraction of the packed (inflated) polygons in the section, measured: 0.87-0.90
    # contact grains are packed 4 % smaller than drawn (s_t = 1/1.04), so two such neighbours overlap
    # a little and share a contact face when drawn at their true size; the others get the shell s_o
    # that brings the mean to the target area fraction: p s_t² + (1 - p) s_o² = packed_phi / phi,
    # so all grains are drawn at about their sampled size (the gradation is kept)
    p_t, s_t = contact_pct / 100.0, 1.0 / 1.04
    s_mean2 = max(packed_phi / phi, 1.06 ** 2)
    s_o = math.sqrt(max((s_mean2 - p_t * s_t ** 2) / (1.0 - p_t), 1.06 ** 2)) if p_t < 1.0 else s_t
    n_est = expected_grain_count(g, dmin, phi * box_w * fill_h)
    if n_est > MAX_GRAINS:
        raise InputError(f"about {n_est:.0f} grains would have to be packed (limit {MAX_GRAINS})",
                         field="min_grain_mm", fix="raise min_grain_mm or make the section smaller")
    d_eq, shapes = sample_grains(rng, g, dmin, phi * box_w * fill_h)
    t0 = time.perf_counter()
    touch = rng.uniform(0, 100, len(d_eq)) < contact_pct
    inflate = np.where(touch, s_t, s_o)
    centres, angles, pinfo = deposit(rng, d_eq, shapes, box_w, inflate=inflate, shake=shake)
    t_pack = time.perf_counter() - t0

    # --- section window: inside the packing, a grain size away from the walls, the floor and the
    # loose top surface; with representative=True the most representative of a grid of windows
    top_y = _surface_height(centres, d_eq * inflate, box_w)
    y_lo, y_hi = dmax + 0.5 * sec_h, top_y - 0.5 * sec_h - dmax
    if y_hi < y_lo:
        y_lo = y_hi = max(dmax + 0.5 * sec_h, 0.5 * top_y)
    x_lo, x_hi = 0.5 * sec_w + 1.2 * dmax, box_w - 0.5 * sec_w - 1.2 * dmax
    if x_hi < x_lo:
        x_lo = x_hi = 0.5 * box_w
    if representative:
        xc, yc, window_err = _choose_window(world_polygons(d_eq, shapes, centres, angles), g, dmin, shape, sec_w,
                                            sec_h, (x_lo, x_hi), (y_lo, y_hi))
    else:
        xc, yc, window_err = 0.5 * (x_lo + x_hi), 0.5 * (y_lo + y_hi), None
    if shape == "circle":
        mpx = int(round(0.04 * D / p)) if margin_px is None else int(margin_px)
        cols = rows = int(math.ceil(D / p)) + 2 * mpx
    else:
        mpx = 0
        cols, rows = int(round(D / p)), int(round(H / p))
    ccol, crow = cols / 2.0, rows / 2.0
    origin = (xc - ccol * p, yc + crow * p)
    if shape == "circle":
        cgrid = (np.arange(cols) + 0.5 - ccol)
        rgrid = (np.arange(rows) + 0.5 - crow)
        inside = (cgrid[None, :] ** 2 + rgrid[:, None] ** 2) <= (0.5 * D / p) ** 2
    else:
        inside = np.ones((rows, cols), bool)
    n_inside = int(inside.sum())

    # --- grain contacts and the area-fraction correction. A share contact_pct of the grains fills
    # its packing shell (scale t, a little beyond the shell, so two such neighbours share a contact
    # face; the contested pixels go to one of them); the others are shrunk by a common k <= s/1.03,
    # set so the aggregate area fraction comes out at the target.
    rough = [rough_outline(rng, sh, d) for sh, d in zip(shapes, d_eq)] if rough_edges else shapes
    t_scale = 1.04 * s_t
    scale = np.where(touch, t_scale, 1.0)
    polys1 = world_polygons(d_eq, rough, centres, angles, scale)
    grains, overlap, present = rasterize(polys1, origin, p, rows, cols, inside)
    cnt1 = np.bincount(grains.ravel(), minlength=len(present) + 1)[1:].astype(float)
    is_t = touch[present - 1]
    a_t, a_o = cnt1[is_t].sum(), cnt1[~is_t].sum()
    need = phi * n_inside - a_t
    k = float(np.clip(math.sqrt(need / a_o), 0.8, s_o / 1.03)) if a_o > 0 and need > 0 else 0.8
    if abs(k - 1.0) > 1e-3:
        scale = np.where(touch, t_scale, k)
        polys = world_polygons(d_eq, rough, centres, angles, scale)
        grains, overlap, present = rasterize(polys, origin, p, rows, cols, inside)
    render_convex = world_polygons(d_eq, shapes, centres, angles, scale)
    # the digital outline can cut a grain's pixels into pieces: keep each grain's largest piece
    _keep_largest_piece(grains)
    # grain slivers cut by the outline, below 5 pixels, go to the mortar
    cnt = np.bincount(grains.ravel())
    small = np.nonzero(cnt[1:] < 5)[0] + 1
    if len(small):
        keep = np.ones(len(cnt), bool)
        keep[small] = False
        keep[0] = False
        lut = np.zeros(len(cnt), np.int32)
        lut[keep] = np.arange(1, keep.sum() + 1)
        grains = lut[grains]
        present = present[keep[1:]]
    n = int(grains.max())
    areas = np.bincount(grains.ravel(), minlength=n + 1)[1:].astype(float)
    is_rap = _assign_rap(rng, areas, rap_pct)
    grain_phase = np.zeros(n + 1, np.uint8)
    grain_phase[1:] = np.where(is_rap, RAP, AGGREGATE)
    labels = np.where(inside, MORTAR, OUTSIDE).astype(np.uint8)
    labels[grains > 0] = grain_phase[grains[grains > 0]]
    labels = _place_voids(rng, labels, p, void_pct)

    # packing honesty: overlap of the inflated (packed) shapes, rasterized at the same pixel size
    shells = world_polygons(d_eq, shapes, centres, angles, inflate)
    shell_overlap = overlap_fraction([shells[i - 1] for i in present])
    t1 = time.perf_counter()
    image = render(rng, labels, grains, grain_phase, p, lighting=lighting, noise=noise, background=background)
    t_render = time.perf_counter() - t1
    # the packed shells of the grains in the section, mm from the specimen centre, y up
    shells_c = [sh - [xc, yc] for sh in (shells[i - 1] for i in present)]
    n_touching = _count_touching(grains)
    info = dict(pinfo, shells_mm=shells_c, grains_convex_mm=[render_convex[i - 1] - [xc, yc] for i in present],
                n_touching=n_touching, window_mm=(xc, yc), window_gradation_rms=window_err, n_dropped=len(d_eq), n_grains=n, shrink=k, target_aggregate_fraction=phi,
                grain_overlap_px=overlap, shell_overlap_fraction=shell_overlap,
                t_pack_s=t_pack, t_render_s=t_render, t_total_s=time.perf_counter() - t_start)
    return Section(image=image, labels=labels, grains=grains.astype(np.int32), grain_phase=grain_phase,
                   pixel_mm=p, diameter_mm=D, center_px=(ccol - 0.5, crow - 0.5), gradation=g, shape=shape,
                   min_grain_mm=dmin, info=info)


def _choose_window(polys, gradation, dmin, shape, sec_w, sec_h, xr, yr, nx=5, ny=7):
    """Centre (x, y) of the window whose grains best follow the input gradation, and its rms error.

    Each candidate window is scored on its grains as the section will show them: polygons clipped to
    the window (the circle as a 96-gon), sized by the equivalent diameter of the clipped area; the
    score is the rms of (percent passing - visible input gradation) over the visible sieves.
    """
    import cv2

    vis = visible_gradation(gradation, dmin)
    sieves = np.array([k for k in sorted(vis) if dmin < k and vis[k] < 100.0])
    want = np.array([vis[k] for k in sieves])
    cen = np.array([q.mean(0) for q in polys])
    ext = np.array([np.max(np.hypot(*(q - c).T)) for q, c in zip(polys, cen)])
    area0 = np.array([abs(_poly_area_centroid(q)[0]) for q in polys])
    t = np.linspace(0, 2 * np.pi, 96, endpoint=False)
    # a 96-gon of the same area as the circle
    r_eq = 0.5 * sec_w * math.sqrt(2 * np.pi / (96 * math.sin(2 * np.pi / 96)))
    unit = np.stack([np.cos(t), np.sin(t)], 1) * r_eq if shape == "circle" else \
        np.array([[-0.5 * sec_w, -0.5 * sec_h], [0.5 * sec_w, -0.5 * sec_h], [0.5 * sec_w, 0.5 * sec_h],
                  [-0.5 * sec_w, 0.5 * sec_h]])
    best = (np.inf, 0.5 * sum(xr), 0.5 * sum(yr))
    for x in np.linspace(xr[0], xr[1], nx if xr[1] > xr[0] else 1):
        for y in np.linspace(yr[0], yr[1], ny if yr[1] > yr[0] else 1):
            dx, dy = cen[:, 0] - x, cen[:, 1] - y
            if shape == "circle":
                dist = np.hypot(dx, dy) - 0.5 * sec_w
            else:
                dist = np.maximum(np.abs(dx) - 0.5 * sec_w, np.abs(dy) - 0.5 * sec_h)
            inner = dist < -ext
            edge = np.nonzero(np.abs(dist) <= ext)[0]
            a = np.where(inner, area0, 0.0)
            win = (unit + [x, y]).astype(np.float32)
            for i in edge:
                ai, _ = cv2.intersectConvexConvex(polys[i].astype(np.float32), win)
                a[i] = max(float(ai), 0.0)
            m = a > 0
            tot = a[m].sum()
            if tot <= 0 or len(sieves) == 0:
                continue
            d = np.sqrt(4.0 * a[m] / np.pi)
            got = 100.0 * (a[m, None] * (d[:, None] < sieves[None, :])).sum(0) / tot
            err = float(np.sqrt(np.mean((got - want) ** 2)))
            if err < best[0]:
                best = (err, float(x), float(y))
    return best[1], best[2], (best[0] if np.isfinite(best[0]) else None)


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


def _surface_height(centres, ext, box_w):
    """Height of the packed top surface: the lowest of the column-wise highest grain tops."""
    if len(centres) == 0:
        return 0.0
    nb = 12
    edges = np.linspace(0, box_w, nb + 1)
    tops = []
    for a, b in zip(edges, edges[1:]):
        m = (centres[:, 0] >= a) & (centres[:, 0] < b)
        if m.any():
            tops.append(float(np.max(centres[m, 1])))
    return min(tops) if tops else 0.0


# ------------------------------------------------------------------------------------ hard cases
# Photos as users bring them: the disc run out of the frame, black or uneven backgrounds, processed
# grey (inverted) scans, and dense packings. Each returns a new Section whose truth is exact.

def _compact(sec, image, labels, grains, center_px, **info):
    """A Section with grain ids renumbered 1..n over the grains still in the frame."""
    present = np.unique(grains)
    present = present[present > 0]
    lut = np.zeros(int(grains.max(initial=0)) + 1, np.int32)
    lut[present] = np.arange(1, present.size + 1, dtype=np.int32)
    gp = np.zeros(present.size + 1, np.uint8)
    gp[1:] = sec.grain_phase[present]
    return dataclasses.replace(sec, image=image, labels=labels, grains=lut[grains], grain_phase=gp,
                               center_px=center_px, info=dict(sec.info, **info, n_grains=int(present.size),
                                                              n_touching=_count_touching(lut[grains])))


def cut_by_frame(sec, visible=0.8, side="top"):
    """The section with its disc run out of the image frame on one side (``top``, ``bottom``, ``left``,
    ``right``) so that the share ``visible`` of the disc's area stays in the image."""
    if not 0.3 <= visible <= 1.0:
        raise InputError(f"visible must be within 0.3-1, got {visible}", field="visible", fix="give 0.3-1")
    k = {"top": 0, "right": 1, "bottom": 2, "left": 3}.get(side)  # np.rot90(a, k) brings that side to the top
    if k is None:
        raise InputError(f"unknown side {side!r}", field="side", fix="use top, bottom, left or right")
    # rotate so the side to cut is the top, cut rows, rotate back
    rot = lambda a, t: np.ascontiguousarray(np.rot90(a, t))  # noqa: E731
    img, lab, g = rot(sec.image, k), rot(sec.labels, k), rot(sec.grains, k)
    area = np.cumsum((lab > 0).sum(axis=1))
    n = int(np.searchsorted(area, (1.0 - visible) * area[-1]))
    img, lab, g = img[n:], lab[n:], g[n:]
    cx, cy = sec.center_px
    c = (cx, cy - n) if k == 0 else ((cx - n, cy) if k == 3 else (cx, cy))  # rows/columns cut before the centre
    out = [rot(a, -k) for a in (img, lab, g)]
    return _compact(sec, out[0], out[1], out[2], c, cut_side=side, visible_fraction=float((out[1] > 0).sum())
                    / float((sec.labels > 0).sum()))


def with_background(sec, kind="black", seed=0):
    """The section photo with another background outside the specimen: ``black`` (0, as a processed
    scan), ``dark`` (black cloth, a little texture) or ``uneven`` (a light table under a strong
    lighting gradient and a soft shadow falling across it)."""
    import cv2

    rng = np.random.default_rng(seed + 77)
    img = sec.image.astype(np.float32).copy()
    out = sec.labels == OUTSIDE
    rows, cols = out.shape
    if kind == "black":
        val = np.zeros((rows, cols), np.float32)
    elif kind == "dark":
        val = 14.0 + 3.0 * _smooth_noise(rng, (rows, cols), 3.0)
    elif kind == "uneven":
        yy = (np.arange(rows, dtype=np.float32) / rows)[:, None]
        xx = (np.arange(cols, dtype=np.float32) / cols)[None, :]
        th = rng.uniform(0, 2 * np.pi)
        grad = 0.55 + 0.45 * (0.5 + 0.5 * (np.cos(th) * (xx - 0.5) + np.sin(th) * (yy - 0.5)) * 2)
        sx, sy = rng.uniform(0.1, 0.9, 2)
        shadow = 1.0 - 0.35 * np.exp(-(((xx - sx) / 0.25) ** 2 + ((yy - sy) / 0.12) ** 2))
        val = 235.0 * grad * shadow + 2.0 * _smooth_noise(rng, (rows, cols), 2.0)
    else:
        raise InputError(f"unknown background {kind!r}", field="kind", fix="use black, dark or uneven")
    val = cv2.GaussianBlur(val.astype(np.float32), (0, 0), 0.7)
    if img.ndim == 3:
        img[out] = np.clip(val[out], 0, 255)[:, None]
    else:
        img[out] = np.clip(val[out], 0, 255)
    return dataclasses.replace(sec, image=np.clip(img + 0.5, 0, 255).astype(np.uint8),
                               info=dict(sec.info, background=kind))


def scan_like(sec, invert=True, seed=0, black_outside=True, gamma=0.8, noise=4.0):
    """A processed grey scan of the section: luminance, inverted (``invert``: dark aggregates on bright
    mortar, voids bright), contrast stretched between the 1st and 99th percentile inside the specimen
    with a gamma, a little extra noise, and the outside set to black. Returns a Section with a
    (rows, cols) uint8 image."""
    rng = np.random.default_rng(seed + 99)
    img = sec.image.astype(np.float32)
    g = 0.299 * img[..., 0] + 0.587 * img[..., 1] + 0.114 * img[..., 2] if img.ndim == 3 else img
    if invert:
        g = 255.0 - g
    inside = sec.labels > 0
    lo, hi = np.percentile(g[inside], [1, 99])
    g = np.clip((g - lo) / max(hi - lo, 1.0), 0, 1) ** gamma * 255.0
    g += rng.standard_normal(g.shape).astype(np.float32) * noise
    if black_outside:
        g[~inside] = 0.0
    return dataclasses.replace(sec, image=np.clip(g + 0.5, 0, 255).astype(np.uint8),
                               info=dict(sec.info, scan=("inverted " if invert else "") + "grey scan"))


def make_mosaic(diameter_mm=60.0, pixel_mm=0.1, coverage=0.87, seed=0, grain_mm=4.0, contact=0.25,
                rap_pct=0.0, void_pct=0.0, shape="circle", lighting=True, noise=True, background="light"):
    """A dense packing (``coverage`` of the section is aggregate, up to 0.95): a Voronoi mosaic of
    random seeds (spacing ``grain_mm``), each cell a grain, with a mortar gap of one common width
    (set by bisection to reach the coverage, varied ±40 % by smooth noise) along the cell edges except
    on a share ``contact`` of the neighbour pairs, which touch along their shared edge. Rendered by
    :func:`render`. ``shape`` 'circle' (a core on a background) or 'rect' (filling the frame)."""
    import cv2

    D = _check_positive("diameter_mm", diameter_mm)
    p = _check_positive("pixel_mm", pixel_mm)
    if not 0.3 <= coverage <= 0.95:
        raise InputError(f"coverage must be within 0.3-0.95, got {coverage}", field="coverage",
                         fix="give the aggregate area fraction, 0.3-0.95")
    rng = np.random.default_rng(seed)
    mpx = int(round(0.04 * D / p)) if shape == "circle" else 0
    rows = cols = int(math.ceil(D / p)) + 2 * mpx
    if shape == "circle":
        cgrid = np.arange(cols) + 0.5 - cols / 2.0
        inside = (cgrid[None, :] ** 2 + cgrid[:, None] ** 2) <= (0.5 * D / p) ** 2
    else:
        inside = np.ones((rows, cols), bool)
    # seeds: dart throwing with a spacing drawn per seed (0.6-1.4 x grain_mm)
    s_px = grain_mm / p
    n_try = int(4 * rows * cols / s_px ** 2) + 50
    pts = rng.uniform(0, [cols, rows], (n_try, 2))
    rad = s_px * rng.uniform(0.3, 0.7, n_try)
    keep = []
    for i in range(n_try):
        if all(np.hypot(*(pts[i] - pts[j])) >= rad[i] + rad[j] for j in keep[-400:]):
            keep.append(i)
    pts = pts[keep]
    src = np.full((rows, cols), 255, np.uint8)
    xy = np.clip(np.rint(pts).astype(int), 0, [cols - 1, rows - 1])
    src[xy[:, 1], xy[:, 0]] = 0
    _, cell = cv2.distanceTransformWithLabels(src, cv2.DIST_L2, 5, labelType=cv2.DIST_LABEL_CCOMP)
    cell = cell.astype(np.int32)
    cell[~inside] = 0
    # cell edges: pixels with a 4-neighbour of another cell; their pair id; touching pairs
    a = np.concatenate([cell[:, :-1].ravel(), cell[:-1, :].ravel()])
    b = np.concatenate([cell[:, 1:].ravel(), cell[1:, :].ravel()])
    m = (a != b) & (a > 0) & (b > 0)
    ncell = int(cell.max())
    pair = np.unique(np.minimum(a[m], b[m]).astype(np.int64) * (ncell + 1) + np.maximum(a[m], b[m]))
    touch = set(pair[rng.random(pair.size) < contact].tolist())
    edge = np.zeros((rows, cols), bool)
    touch_px = np.zeros((rows, cols), bool)
    for sl_a, sl_b in ((np.s_[:, :-1], np.s_[:, 1:]), (np.s_[:-1, :], np.s_[1:, :])):
        A, B = cell[sl_a], cell[sl_b]
        mm = (A != B) & (A > 0) & (B > 0)
        key = np.minimum(A, B).astype(np.int64) * (ncell + 1) + np.maximum(A, B)
        t = mm & np.isin(key, list(touch)) if touch else np.zeros_like(mm)
        for sl in (sl_a, sl_b):
            edge[sl] |= mm & ~t
            touch_px[sl] |= t
    dist = cv2.distanceTransform(np.where(edge, 0, 255).astype(np.uint8), cv2.DIST_L2, 5)
    var = 1.0 + 0.4 * np.clip(_smooth_noise(rng, (rows, cols), 0.8 / p), -1.5, 1.5)
    # pixels nearer a touching contact than a gap edge stay grain (the contact runs through)
    dt = cv2.distanceTransform(np.where(touch_px, 0, 255).astype(np.uint8), cv2.DIST_L2, 5)
    n_in = int(inside.sum())
    lo, hi = 0.0, 0.5 * s_px
    for _ in range(30):
        w = 0.5 * (lo + hi)
        gap = (dist < w * var) & (dist <= dt + 0.5)
        cov = float(np.count_nonzero(inside & ~gap)) / n_in
        if abs(cov - coverage) < 0.002:
            break
        lo, hi = (w, hi) if cov > coverage else (lo, w)
    grains = np.where(inside & ~gap, cell, 0).astype(np.int32)
    _keep_largest_piece(grains)
    cnt = np.bincount(grains.ravel())
    small = cnt < max(5, int(0.5 / p ** 2))
    small[0] = False
    grains[small[grains]] = 0
    present = np.flatnonzero(np.bincount(grains.ravel()) > 0)
    present = present[present > 0]
    lut = np.zeros(int(grains.max()) + 1, np.int32)
    lut[present] = np.arange(1, present.size + 1)
    grains = lut[grains]
    n = int(present.size)
    areas = np.bincount(grains.ravel(), minlength=n + 1)[1:].astype(float)
    is_rap = _assign_rap(rng, areas, rap_pct)
    gp = np.zeros(n + 1, np.uint8)
    gp[1:] = np.where(is_rap, RAP, AGGREGATE)
    labels = np.where(inside, MORTAR, OUTSIDE).astype(np.uint8)
    labels[grains > 0] = gp[grains[grains > 0]]
    if void_pct > 0:
        labels = _place_voids(rng, labels, p, void_pct)
    image = render(rng, labels, grains, gp, p, lighting=lighting, noise=noise, background=background)
    c = ((cols - 1) / 2.0, (rows - 1) / 2.0)
    info = dict(n_grains=n, n_touching=_count_touching(grains), coverage=float(np.count_nonzero(grains) / n_in),
                gap_px=float(2 * w), contact=contact)
    return Section(image=image, labels=labels, grains=grains, grain_phase=gp, pixel_mm=p, diameter_mm=D,
                   center_px=c, gradation=AC16_DENSE, shape=shape, min_grain_mm=0.0, info=info)
