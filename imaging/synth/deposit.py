"""Gravity deposition of the grains with pymunk (imaging.synth, step 2): packing, shaking, the packed surface."""
from __future__ import annotations

import math

import numpy as np

from .shapes import _poly_area_centroid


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
