"""Test and development specimens: a lattice disc with circular "grains" as phases.

This is a real specimen generator (used by tests, benchmarks and the RAP series when the imaging
pipeline is not at hand), not a stub: disks on a hexagonal or square lattice inside a circle, aggregate
grains as non-overlapping circles with sizes from a simple gradation, a share of the grains RAP by area,
and randomly placed voids in the mortar.
"""
from __future__ import annotations

import hashlib

import numpy as np

from asphalt_dem.specimen_io import Specimen


def lattice_disc(diameter_mm, disk_mm, lattice="hex"):
    """Centres (mm) of equal disks of radius ``disk_mm`` on a lattice, inside a circle of ``diameter_mm``."""
    R = 0.5 * diameter_mm
    a = 2.0 * disk_mm
    if lattice == "hex":
        dy = a * np.sqrt(3) / 2
        nrow = int(R / dy) + 1
        pts = []
        for k in range(-nrow, nrow + 1):
            off = 0.5 * a if k % 2 else 0.0
            m = int(np.ceil(R / a)) + 1
            xs = np.arange(-m, m + 1) * a + off
            pts.append(np.stack([xs, np.full_like(xs, k * dy)], 1))
        p = np.concatenate(pts)
    elif lattice == "square":
        g = np.arange(-R, R + a, a)
        g = g - g[np.argmin(np.abs(g))]
        X, Y = np.meshgrid(g, g)
        p = np.stack([X.ravel(), Y.ravel()], 1)
    else:
        raise ValueError(f"lattice must be 'hex' or 'square', not {lattice!r}")
    keep = np.hypot(p[:, 0], p[:, 1]) <= R - disk_mm + 1e-9
    return p[keep]


def make_disc_specimen(diameter_mm=50.0, disk_mm=0.5, *, lattice="hex", agg_fraction=0.45, rap_pct=0.0,
                       void_fraction=0.0, grain_mm=(2.0, 6.0), thickness_mm=50.0, seed=0,
                       homogeneous=None):
    """A disc specimen (asphalt_dem.specimen_io.Specimen) with circular aggregate grains.

    ``agg_fraction``: target area share of grains; ``rap_pct``: share of the grain area that is RAP (phase 3);
    ``grain_mm``: grain radius range (uniform in log); ``homogeneous``: 'mortar' or 'aggregate' for a
    one-phase disc (then every disk gets that phase; aggregate disks share one grain).
    """
    rng = np.random.default_rng(seed)
    p = lattice_disc(diameter_mm, disk_mm, lattice)
    n = len(p)
    phase = np.ones(n, np.int8)
    grain = np.full(n, -1, np.int32)
    R = 0.5 * diameter_mm
    if homogeneous == "aggregate":
        phase[:] = 2
        grain[:] = 0
    elif homogeneous is None:
        target = agg_fraction * np.pi * R ** 2
        cs, rs = [], []
        area = 0.0
        tries = 0
        while area < target and tries < 20000:
            tries += 1
            rg = float(np.exp(rng.uniform(np.log(grain_mm[0]), np.log(grain_mm[1]))))
            rr = np.sqrt(rng.uniform(0, 1)) * (R - rg - disk_mm)
            if rr < 0:
                continue
            th = rng.uniform(0, 2 * np.pi)
            c = np.array([rr * np.cos(th), rr * np.sin(th)])
            if cs and np.any(np.hypot(*(np.array(cs) - c).T) < np.array(rs) + rg + 2 * disk_mm):
                continue
            cs.append(c)
            rs.append(rg)
            area += np.pi * rg ** 2
        # largest grains first become RAP until the RAP share of grain area is reached
        order = rng.permutation(len(cs))
        rap_area, is_rap = 0.0, np.zeros(len(cs), bool)
        tot = sum(np.pi * r ** 2 for r in rs)
        for g in order:
            if rap_area >= rap_pct / 100.0 * tot - 0.5 * np.pi * rs[g] ** 2:
                break
            is_rap[g] = True
            rap_area += np.pi * rs[g] ** 2
        for g, (c, rg) in enumerate(zip(cs, rs)):
            inside = np.hypot(*(p - c).T) <= rg
            phase[inside] = 3 if is_rap[g] else 2
            grain[inside] = g
        if void_fraction > 0:
            m = np.flatnonzero(phase == 1)
            nv = int(void_fraction * n)
            phase[rng.choice(m, size=min(nv, len(m)), replace=False)] = 4
    elif homogeneous != "mortar":
        raise ValueError("homogeneous must be None, 'mortar' or 'aggregate'")
    tag = f"fixture:{diameter_mm}:{disk_mm}:{lattice}:{agg_fraction}:{rap_pct}:{void_fraction}:{seed}:{homogeneous}"
    return Specimen(x_mm=p[:, 0].copy(), y_mm=p[:, 1].copy(), r_mm=np.full(n, float(disk_mm)), phase=phase,
                    grain=grain, pixel_mm=float(disk_mm), diameter_mm=float(diameter_mm),
                    thickness_mm=float(thickness_mm), center_px=np.array([0.0, 0.0]),
                    image_sha256=hashlib.sha256(tag.encode()).hexdigest(), image_path=tag,
                    extra={"rap_pct": np.asarray(float(rap_pct))})
