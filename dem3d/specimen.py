"""3D specimens as arrays: bonded simple-cubic lattices (DSR cylinder, mixture prism), phases.

Phase ids are those of :mod:`asphalt_dem.phases` (0 outside, 1 mortar — the binder matrix, "bitumen"
in a DSR mastic —, 2 virgin aggregate, 3 RAP, 4 air void, 5 limestone filler, 6 crumb rubber).

Why a lattice: a regular lattice of bonded spheres makes the micro→macro conversion exact
(:mod:`rheology.contact`), puts particles without any overlap, and lets the homogeneous-Burgers
verification test the contact law, integration and torque measurement rather than packing noise.
Filler and rubber take lattice sites (randomly, to the requested volume fractions, deterministic
for a seed); irregular filler grains are clumps of neighbouring sites (``clump_size``), which the
DSR moves as rigid bodies (:meth:`dem3d.engine.Model3D.set_clumps`) unless asked for bonded ones.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from asphalt_dem import phases
from asphalt_dem.errors import InputError

from asphalt_dem.jit import njit

from .engine import find_pairs

#: id -> name of every phase (asphalt_dem.phases: one table; phase 1, the matrix, is named "mortar", and
#: "bitumen" is its alias: a DSR mastic's matrix is the bitumen itself)
PHASES = phases.NAMES
BITUMEN, AGGREGATE, LIMESTONE, RUBBER = phases.MORTAR, phases.AGGREGATE, phases.LIMESTONE, phases.RUBBER
#: densities (kg/m³) for phase volumes from masses (Vignali et al. Eqs. 1–7)
DENSITY = {BITUMEN: 1030.0, AGGREGATE: 2650.0, LIMESTONE: 2700.0, RUBBER: 1150.0}


@dataclass
class Specimen3D:
    """Spheres (SoA, metres) with phases, plate groups and bonds (ci < cj)."""

    pos: np.ndarray
    rad: np.ndarray
    phase: np.ndarray
    group: np.ndarray
    ci: np.ndarray
    cj: np.ndarray
    spacing: float
    kind: str
    size: dict = field(default_factory=dict)
    grain: np.ndarray | None = None

    @property
    def n(self):
        return len(self.rad)

    def save(self, path):
        from asphalt_dem.fileio import atomic_path

        with atomic_path(path, suffix=".npz") as tmp:
            with open(tmp, "wb") as fh:
                np.savez(fh, x_mm=self.pos[:, 0] * 1e3, y_mm=self.pos[:, 1] * 1e3,
                         z_mm=self.pos[:, 2] * 1e3, r_mm=self.rad * 1e3, phase=self.phase,
                         group=self.group, ci=self.ci, cj=self.cj, spacing_mm=self.spacing * 1e3,
                         kind=self.kind, grain=self.grain if self.grain is not None else -np.ones(self.n, int),
                         **{f"size_{k}": v for k, v in self.size.items()})

    @classmethod
    def load(cls, path):
        try:
            z = np.load(path, allow_pickle=False)
        except (OSError, ValueError) as e:
            raise InputError(f"cannot read specimen: {e}", path=path,
                             fix="give a .npz written by dem3d (Specimen3D.save)") from None
        need = ("x_mm", "y_mm", "z_mm", "r_mm", "phase", "group", "ci", "cj", "spacing_mm", "kind")
        for k in need:
            if k not in z:
                raise InputError(f"array {k!r} missing", path=path, field=k,
                                 fix="give a .npz written by dem3d (Specimen3D.save)")
        pos = np.stack([z["x_mm"], z["y_mm"], z["z_mm"]], axis=1) * 1e-3
        size = {k[5:]: float(z[k]) for k in z.files if k.startswith("size_")}
        return cls(pos, z["r_mm"] * 1e-3, z["phase"], z["group"], z["ci"], z["cj"],
                   float(z["spacing_mm"]) * 1e-3, str(z["kind"]), size, z["grain"])


def phase_volume_fractions(masses, densities=None):
    """Volume fractions of phases from their masses (Vignali et al. Eqs. 1–7: Vi = mi/ρi, φi = Vi/ΣV).

    ``masses``: {phase id or name: mass (any unit)}; ``densities``: {same key: kg/m³} (defaults for
    the known phases). Returns {key: volume fraction}.
    """
    densities = densities or {}
    vol = {}
    for key, m in masses.items():
        pid = phases.phase_id(key)
        rho = densities.get(key, DENSITY.get(pid))
        if rho is None or rho <= 0:
            raise InputError(f"no density for phase {key!r}", field="densities",
                             fix="give its density in kg/m³")
        if m < 0:
            raise InputError(f"mass of {key!r} is negative ({m})", field="masses", fix="use masses ≥ 0")
        vol[key] = m / rho
    tot = sum(vol.values())
    if tot <= 0:
        raise InputError("all masses are zero", field="masses", fix="give at least one positive mass")
    return {k: v / tot for k, v in vol.items()}


def check_fractions(filler, rubber, where="--params"):
    """Filler and rubber volume fractions must be in [0, 1) and leave bitumen (< 0.9 in all)."""
    for name, v in (("filler_volume_fraction", filler), ("rubber_volume_fraction", rubber)):
        if not (0.0 <= v < 1.0):
            raise InputError(f"{name}={v} outside [0, 1)", path=where, field=name,
                             fix="give a volume fraction of the whole specimen, e.g. 0.2")
    if filler + rubber > 0.9:
        raise InputError(f"filler_volume_fraction + rubber_volume_fraction = {filler + rubber:.3g} "
                         "leaves under 10 % bitumen: the fractions do not add up to a mastic",
                         path=where, field="filler_volume_fraction",
                         fix="the fractions are of the whole mastic and must sum to at most 0.9")


def sc_cylinder(diameter, gap, spacing):
    """Simple-cubic lattice in a cylinder of ``diameter`` × ``gap`` (m), plate layers at z=0 and
    z=gap (their spheres are glued to the plates: group 1 bottom, 2 top). The spacing is adjusted
    so an integer number of bond layers fills the gap exactly. Columns whose centre lies inside the
    radius are kept (area ≈ πR²)."""
    if gap >= diameter:
        raise InputError(f"gap {gap * 1e3:g} mm is not smaller than the diameter {diameter * 1e3:g} mm",
                         field="--gap-mm", fix="a DSR specimen is a thin disc: gap < diameter (8 mm × 2 mm)")
    if spacing <= 0 or spacing > gap / 2:
        raise InputError(f"particle size {spacing * 1e3:g} mm must be positive and at most half the gap",
                         field="--particle-mm", fix="use e.g. 0.2 mm for an 8 × 2 mm specimen")
    nz = max(2, int(round(gap / spacing)))
    d = gap / nz
    R = diameter / 2.0
    m = int(np.floor(R / d))
    g = np.arange(-m, m + 1) * d
    X, Y = np.meshgrid(g, g, indexing="ij")
    keep = X ** 2 + Y ** 2 <= R ** 2 + 1e-15
    xy = np.stack([X[keep], Y[keep]], axis=1)
    layers = []
    for k in range(nz + 1):
        layers.append(np.column_stack([xy, np.full(len(xy), k * d)]))
    pos = np.concatenate(layers)
    group = np.zeros(len(pos), np.int64)
    group[: len(xy)] = 1
    group[-len(xy):] = 2
    rad = np.full(len(pos), d / 2.0)
    ci, cj = _bonds(pos, rad, group)
    return Specimen3D(pos, rad, np.full(len(pos), BITUMEN, np.int64), group, ci, cj, d, "dsr-sc",
                      {"diameter": diameter, "gap": gap, "n_columns": len(xy), "n_layers": nz + 1})


def sc_prism(lx, ly, lz, spacing):
    """Simple-cubic lattice prism lx × ly × lz (m), loaded along z; plate layers z=0 and z=lz."""
    nz = max(2, int(round(lz / spacing)))
    d = lz / nz
    nx = max(1, int(round(lx / d)))
    ny = max(1, int(round(ly / d)))
    gx = (np.arange(nx) - (nx - 1) / 2) * d
    gy = (np.arange(ny) - (ny - 1) / 2) * d
    gz = np.arange(nz + 1) * d
    X, Y, Z = np.meshgrid(gx, gy, gz, indexing="ij")
    pos = np.stack([X.ravel(), Y.ravel(), Z.ravel()], axis=1)
    order = np.lexsort((pos[:, 0], pos[:, 1], pos[:, 2]))  # z-major: cache-friendly sweep
    pos = pos[order]
    group = np.zeros(len(pos), np.int64)
    group[np.isclose(pos[:, 2], 0.0)] = 1
    group[np.isclose(pos[:, 2], nz * d)] = 2
    rad = np.full(len(pos), d / 2.0)
    ci, cj = _bonds(pos, rad, group)
    return Specimen3D(pos, rad, np.full(len(pos), BITUMEN, np.int64), group, ci, cj, d, "prism-sc",
                      {"lx": nx * d, "ly": ny * d, "lz": nz * d, "area": nx * ny * d * d})


def _bonds(pos, rad, group):
    ci, cj = find_pairs(pos, rad, 1e-6)
    # two spheres glued to the same plate move together: no bond between them
    keep = ~((group[ci] == group[cj]) & (group[ci] > 0))
    return ci[keep], cj[keep]


def clump_sizes_from_gradation(gradation_um, spacing, n_sites, rng):
    """Clump sizes (lattice sites per grain) drawn from a cumulative filler size curve.

    ``gradation_um``: {size µm: % passing} (e.g. a laser-diffraction curve, Lin et al.). Grain
    diameters are drawn by inverse-transform sampling of the volume-weighted curve; a grain of
    diameter D takes round((D/d)³·π/6) ≥ 1 sites. Returns an array long enough for ``n_sites``.
    """
    g = dict(sorted(gradation_um.items()))
    D = np.array(list(g), float) * 1e-6
    P = np.array(list(g.values()), float)
    if len(D) < 2 or np.any(np.diff(P) < 0) or P[-1] != 100.0:
        raise InputError("filler gradation must have ≥ 2 sizes, non-decreasing % passing ending at 100",
                         field="filler_gradation_um", fix='e.g. {"2": 10, "20": 50, "75": 100}')
    out, tot = [], 0
    while tot < n_sites:
        # volume-weighted draw, then number-weight it by keeping the grain with prob ∝ 1/V
        d = np.interp(rng.uniform(P[0], 100.0), P, D)
        k = max(1, int(round((d / spacing) ** 3 * np.pi / 6)))
        out.append(k)
        tot += k
    return np.array(out)


def assign_phases(spec, fractions, seed=0, clump_size=1, gradation_um=None):
    """Give lattice sites the phases in ``fractions`` ({phase id: volume fraction}); the rest
    stays bitumen. ``clump_size`` > 1 grows each grain as a clump of that many face-neighbouring
    sites (irregular filler grains: bonded inside; the DSR makes limestone grains rigid clumps); ``gradation_um`` draws the clump sizes
    from a cumulative size curve instead. Plate sites stay bitumen (they are the plates' glue).
    ``spec.grain`` gets the grain id of every filler site."""
    rng = np.random.default_rng(seed)
    phase = spec.phase.copy()
    grain = -np.ones(spec.n, np.int64) if spec.grain is None else spec.grain.copy()
    free = np.flatnonzero(spec.group == 0)
    n_total = spec.n
    clumps = clump_size > 1 or gradation_um is not None
    neigh = None
    if clumps:
        neigh = [[] for _ in range(spec.n)]
        for a, b in zip(spec.ci, spec.cj):
            neigh[a].append(b)
            neigh[b].append(a)
    gid = grain.max() + 1
    for pid, frac in fractions.items():
        want = int(round(frac * n_total))
        avail = free[phase[free] == BITUMEN]
        if want > len(avail):
            raise InputError(f"phase {phases.name(pid)} volume fraction {frac} needs {want} "
                             f"sites, only {len(avail)} free", field="volume fraction",
                             fix="lower the filler/rubber fractions")
        if not clumps:
            pick = rng.choice(avail, want, replace=False)
            phase[pick] = pid
            grain[pick] = gid + np.arange(len(pick))
            gid += len(pick)
            continue
        sizes = (clump_sizes_from_gradation(gradation_um, spec.spacing, want, rng)
                 if gradation_um is not None else None)
        got = 0
        gi = 0
        for s in rng.permutation(avail):
            if got >= want:
                break
            if phase[s] != BITUMEN:
                continue
            size = int(sizes[gi % len(sizes)]) if sizes is not None else clump_size
            gi += 1
            members = [s]
            phase[s] = pid
            got += 1
            q = 0
            while len(members) < size and q < len(members) and got < want:
                for nb in neigh[members[q]]:
                    if len(members) >= size or got >= want:
                        break
                    if phase[nb] == BITUMEN and spec.group[nb] == 0:
                        phase[nb] = pid
                        members.append(nb)
                        got += 1
                q += 1
            grain[members] = gid
            gid += 1
    spec.phase = phase
    spec.grain = grain
    return spec


@njit()
def _relax(pos, rad, R, h, iters, tol, zfix):
    """Push overlapping spheres apart (half the overlap each) and keep centres inside the cylinder
    (moving-boundary method); brute force over a cell list rebuilt each sweep. Returns max overlap
    relative to the radius after the last sweep."""
    n = pos.shape[0]
    worst = 0.0
    for it in range(iters):
        ci, cj = find_pairs(pos, rad, 0.0)
        worst = 0.0
        for k in range(ci.shape[0]):
            i = ci[k]
            j = cj[k]
            dx = pos[j, 0] - pos[i, 0]
            dy = pos[j, 1] - pos[i, 1]
            dz = pos[j, 2] - pos[i, 2]
            d = np.sqrt(dx * dx + dy * dy + dz * dz) + 1e-30
            ov = rad[i] + rad[j] - d
            if ov > 0:
                worst = max(worst, ov / min(rad[i], rad[j]))
                s = 0.5 * ov / d
                # a plate sphere stays on its plane: its partner takes the normal-to-plate share
                si = 0.0 if zfix[i] else (s if not zfix[j] else 2 * s)
                sj = 0.0 if zfix[j] else (s if not zfix[i] else 2 * s)
                pos[i, 0] -= s * dx
                pos[i, 1] -= s * dy
                pos[i, 2] -= si * dz
                pos[j, 0] += s * dx
                pos[j, 1] += s * dy
                pos[j, 2] += sj * dz
        for i in range(n):
            r = np.sqrt(pos[i, 0] ** 2 + pos[i, 1] ** 2)
            lim = R - rad[i]
            if r > lim:
                pos[i, 0] *= lim / r
                pos[i, 1] *= lim / r
            pos[i, 2] = min(max(pos[i, 2], 0.0), h)
        if worst < tol:
            break
    return worst


def random_cylinder(diameter, gap, d_mean, spread=0.2, solid_fraction=0.58, seed=0, bond_gap=0.05):
    """A random polydisperse sphere packing in the DSR cylinder, by radius expansion.

    Centres are drawn uniformly (plate spheres: one layer of centres on each plate, z = 0 and
    z = gap); the radii (uniform in d_mean·(1 ± spread)/2) grow in steps to the target solid
    fraction while overlaps are pushed apart and centres held inside the wall (moving boundary),
    until the largest overlap is under 1 % of a radius. Neighbours closer than ``bond_gap``·(ri+rj)
    are bonded. Spheres on the plates are glued to them (groups 1, 2).
    """
    if gap >= diameter:
        raise InputError(f"gap {gap * 1e3:g} mm is not smaller than the diameter {diameter * 1e3:g} mm",
                         field="--gap-mm", fix="a DSR specimen is a thin disc: gap < diameter (8 mm × 2 mm)")
    if not 0 <= spread < 1:
        raise InputError(f"size spread {spread} outside [0, 1)", field="spread", fix="e.g. 0.2")
    rng = np.random.default_rng(seed)
    R = diameter / 2
    vol = np.pi * R ** 2 * gap
    n = int(solid_fraction * vol / (np.pi / 6 * d_mean ** 3 * (1 + spread ** 2)))
    r_final = d_mean / 2 * (1 + spread * rng.uniform(-1, 1, n))
    rr = np.sqrt(rng.uniform(0, 1, n)) * (R - r_final)
    ph = rng.uniform(0, 2 * np.pi, n)
    z = rng.uniform(0, gap, n)
    # plate layers: spheres whose centres sit on the plates
    n_plate = int(0.9 * np.pi * R ** 2 / (d_mean ** 2))
    z[:n_plate] = 0.0
    z[n_plate:2 * n_plate] = gap
    pos = np.stack([rr * np.cos(ph), rr * np.sin(ph), z], axis=1)
    zfix = np.zeros(n, np.bool_)
    zfix[:2 * n_plate] = True
    for f in np.linspace(0.5, 1.0, 6):
        _relax(pos, r_final * f, R, gap, 200, 0.01, zfix)
    _relax(pos, r_final, R, gap, 1000, 0.005, zfix)
    group = np.zeros(n, np.int64)
    group[:n_plate] = 1
    group[n_plate:2 * n_plate] = 2
    # the largest overlap of the final configuration (plate spheres back on their planes)
    oi, oj = find_pairs(pos, r_final, 0.0)
    if len(oi):
        dist = np.linalg.norm(pos[oj] - pos[oi], axis=1)
        worst = float(np.max((r_final[oi] + r_final[oj] - dist) / np.minimum(r_final[oi], r_final[oj])))
    else:
        worst = 0.0
    ci, cj = find_pairs(pos, r_final, bond_gap)
    keep = ~((group[ci] == group[cj]) & (group[ci] > 0))
    ci, cj = ci[keep], cj[keep]
    # spheres without any bond (rattlers) carry nothing: drop them
    deg = np.bincount(np.concatenate([ci, cj]), minlength=n)
    alive = deg > 0
    idx = -np.ones(n, np.int64)
    idx[alive] = np.arange(alive.sum())
    ok = alive[ci] & alive[cj]
    ci, cj = idx[ci[ok]], idx[cj[ok]]
    order = np.argsort(np.round(pos[alive, 2] / d_mean) * 1e6 + np.round(pos[alive, 1] / d_mean) * 1e3, kind="stable")
    inv = np.empty_like(order)
    inv[order] = np.arange(len(order))
    P = pos[alive][order]
    spec = Specimen3D(P, r_final[alive][order], np.full(len(P), BITUMEN, np.int64), group[alive][order],
                      np.minimum(inv[ci], inv[cj]), np.maximum(inv[ci], inv[cj]), float(d_mean), "dsr-random",
                      {"diameter": diameter, "gap": gap, "max_overlap": float(worst),
                       "solid_fraction": float((4 / 3 * np.pi * r_final[alive] ** 3).sum() / vol),
                       "coordination": float(2 * len(ci) / alive.sum())})
    return spec
