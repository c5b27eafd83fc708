"""Virtual dynamic-modulus test: strain-controlled sinusoidal tension–compression of a mixture prism.

Specimen: a simple-cubic lattice of elements filling the prism (80 × 50 × 50 mm in the capsule–
asphalt study, loaded along its 80 mm length); aggregates above 2 mm are drawn from a gradation
and placed as non-overlapping spheres (random sequential addition, largest first); the lattice
elements whose centre falls inside an aggregate are that aggregate's elements (its ``grain``),
all others are mastic elements (mastic with the fines). Contacts:

* mastic–mastic: generalized Kelvin (``gk:N``) from the macroscopic mastic model by the capsule
  study's Eq. 6: κ = E·A·δ/L and η = C·A·δ/L (A = π r² the cross-section of the contacting spheres,
  L = the sum of their radii, δ the packing's coefficient: 1.88 in the paper; the default 4/π makes
  the simple-cubic lattice exact, κ = E·d); shear = α·normal with α = κs/κn = 0.10 (the paper's
  value for every contact involving mastic);
* aggregate–aggregate: elastic, κ = E_agg·A·δ/L (E_agg = 1.20×10⁸ kPa, the paper's), shear α = 0.05,
  within and between grains;
* aggregate–mastic: the two half-contacts in series (a gk contact with a stiffer Maxwell spring),
  α = 0.10 (the paper: viscoelastic, "the contacts of the interface phase");
* with modified mastic: a contact touching a modified element takes the modified half-contact; an
  unmodified + modified pair is a gk:2 contact (each half's Kelvin element in series), i.e. the
  rejuvenator acts locally, on the modified element's own contacts only.

|E*| = σ0/ε0 and φ from the sinusoid fit of the axial force (combined top/bottom estimator, as in
:mod:`dem3d.dsr`), with density scaling per frequency at ω/ω1 = r of the first axial mode.
"""
from __future__ import annotations

import time

import numpy as np

from asphalt_dem.errors import InputError
from asphalt_dem.jit import njit
from rheology import contact as rc

from . import specimen as sp
from .contacts.gk import GeneralizedKelvin
from .contacts.linear import Linear
from .engine import Model3D
from .checkpoint import Checkpoint, point_key
from .oscillation import check_frequencies, oscillate
from .sinusoid import peak_ratio, time_lag_phase

#: default coarse-aggregate gradation (sieve mm → % passing), an AC 14-like curve
GRADATION = {2.0: 30.0, 4.0: 42.0, 8.0: 62.0, 11.2: 80.0, 14.0: 95.0, 16.0: 100.0}
#: aggregate phase: elastic, 1.20×10⁸ kPa with κs/κn = 0.05 (capsule study §4.1)
AGG_E_PA = 1.2e11
ALPHA_AGGREGATE = 0.05
#: κs/κn of every contact involving mastic (capsule study §3.2, from its ref. [18])
ALPHA_MASTIC = 0.10
#: Eq. 6's δ that makes the simple-cubic lattice exact: A·δ/L = (π d²/4)·δ/d = d
DELTA_LATTICE = 4.0 / np.pi
#: the capsule study's δ (calibrated on its own packing)
DELTA_CAPSULE = 1.88
MIXTURE_DENSITY = 2400.0
#: element densities for "by mass of mixture" (not printed in the capsule study: project's choice,
#: aggregate as Sheng et al. Table 4; a mastic of bitumen and fines below 2 mm)
AGGREGATE_DENSITY = 2650.0
MASTIC_DENSITY = 2200.0


def E_star(gk, omega):
    return GeneralizedKelvin.complex_stiffness(gk, omega)


def _series_halves(a, b):
    """Two gk half-contacts (each already doubled) in series → one gk contact."""
    return {"Km": 1.0 / (1.0 / a["Km"] + 1.0 / b["Km"]), "Cm": 1.0 / (1.0 / a["Cm"] + 1.0 / b["Cm"]),
            "K": list(a["K"]) + list(b["K"]), "C": list(a["C"]) + list(b["C"])}


def _with_spring(a, k):
    """A gk half-contact in series with an elastic half-spring k."""
    return {**a, "Km": 1.0 / (1.0 / a["Km"] + 1.0 / k)}


def _merge_identical(g):
    """gk whose Kelvin elements are two identical halves in series (K = K' + K', C = C' + C') → the half's
    elements with halved K and C: the same law with half the elements (a mastic–mastic contact of a ``kelvin:N``
    mastic keeps N elements, so N up to the contact's 4 runs)."""
    K, C = g["K"], g["C"]
    n = len(K) // 2
    if len(K) == 2 * n and n > 0 and np.allclose(K[:n], K[n:]) and np.allclose(C[:n], C[n:]):
        return {**g, "K": [k / 2 for k in K[:n]], "C": [c / 2 for c in C[:n]]}
    return g


def place_aggregates(lx, ly, lz, gradation=None, volume_fraction=0.45, dmin=2.0e-3, seed=0, tries=2000):
    """Aggregate spheres (centres, radii, m) from the part of a gradation above ``dmin``.

    The mass in each sieve interval gives the number of spheres of the interval's mean size needed
    for ``volume_fraction`` of the prism; spheres go in largest first by random sequential addition
    without overlap (and inside the prism), each given up after ``tries`` random positions. Returns
    (centres, radii, achieved fraction)."""
    grad = dict(sorted((gradation or GRADATION).items()))
    sizes = np.array(list(grad)) * 1e-3
    passing = np.array(list(grad.values()))
    if np.any(np.diff(passing) < 0) or passing[-1] != 100.0:
        raise InputError("gradation must be non-decreasing in percent passing and end at 100",
                         field="gradation", fix="give sieve mm → percent passing")
    rng = np.random.default_rng(seed)
    coarse = sizes >= dmin
    s, p = sizes[coarse], passing[coarse]
    frac = np.diff(p) / (p[-1] - p[0]) if len(p) > 1 else np.array([1.0])
    dmean = 0.5 * (s[1:] + s[:-1]) if len(s) > 1 else s
    V = lx * ly * lz * volume_fraction
    radii = []
    for d, f in zip(dmean[::-1], frac[::-1]):
        n = int(round(f * V / (np.pi / 6 * d ** 3)))
        radii += [d / 2] * n
    seeds = rng.integers(0, 2 ** 31 - 1)
    cen, rad = _rsa(np.asarray(radii, float), lx, ly, lz, int(seeds), int(tries))
    cen = np.asarray(cen).reshape(-1, 3)
    rad = np.asarray(rad)
    return cen, rad, float((4 / 3 * np.pi * rad ** 3).sum() / (lx * ly * lz))


@njit()
def _rsa(radii, lx, ly, lz, seed, tries):
    """Random sequential addition of spheres (given order) in the box, no overlap; cell grid."""
    np.random.seed(seed)
    n = radii.shape[0]
    cen = np.zeros((n, 3))
    rad = np.zeros(n)
    if n == 0:
        return cen, rad
    h = 2.0 * radii.max()
    nx = max(1, int(lx / h) + 1)
    ny = max(1, int(ly / h) + 1)
    nz = max(1, int(lz / h) + 1)
    cap = 64
    grid = -np.ones((nx, ny, nz, cap), np.int64)
    cnt = np.zeros((nx, ny, nz), np.int64)
    k = 0
    for q in range(n):
        r = radii[q]
        for _ in range(tries):
            x = -lx / 2 + r + (lx - 2 * r) * np.random.random()
            y = -ly / 2 + r + (ly - 2 * r) * np.random.random()
            z = r + (lz - 2 * r) * np.random.random()
            ix = min(int((x + lx / 2) / h), nx - 1)
            iy = min(int((y + ly / 2) / h), ny - 1)
            iz = min(int(z / h), nz - 1)
            ok = True
            for a in range(max(ix - 1, 0), min(ix + 2, nx)):
                for b in range(max(iy - 1, 0), min(iy + 2, ny)):
                    for c in range(max(iz - 1, 0), min(iz + 2, nz)):
                        for m in range(cnt[a, b, c]):
                            j = grid[a, b, c, m]
                            d2 = (cen[j, 0] - x) ** 2 + (cen[j, 1] - y) ** 2 + (cen[j, 2] - z) ** 2
                            if d2 < (rad[j] + r) ** 2:
                                ok = False
                                break
                        if not ok:
                            break
                    if not ok:
                        break
                if not ok:
                    break
            if ok and cnt[ix, iy, iz] < cap:
                cen[k, 0] = x
                cen[k, 1] = y
                cen[k, 2] = z
                rad[k] = r
                grid[ix, iy, iz, cnt[ix, iy, iz]] = k
                cnt[ix, iy, iz] += 1
                k += 1
                break
    return cen[:k], rad[:k]


def build_prism(size=(50e-3, 50e-3, 80e-3), element=2.5e-3, aggregate_fraction=0.45, gradation=None,
                seed=0):
    spec = sp.sc_prism(size[0], size[1], size[2], element)
    grain = -np.ones(spec.n, np.int64)
    if aggregate_fraction > 0:
        cen, rad, _ = place_aggregates(spec.size["lx"], spec.size["ly"], spec.size["lz"], gradation,
                                       aggregate_fraction, seed=seed)
        for g, (c, r) in enumerate(zip(cen, rad)):
            inside = np.linalg.norm(spec.pos - c, axis=1) <= r
            inside &= spec.group == 0
            grain[inside & (grain < 0)] = g
    spec.grain = grain
    spec.phase = np.where(grain >= 0, sp.AGGREGATE, sp.BITUMEN)
    return spec


def mastic_mass_share(spec, rho_mastic=MASTIC_DENSITY, rho_agg=AGGREGATE_DENSITY):
    """Mass fraction of the mixture (the free elements: the plates' glued layers are the machine)
    that is mastic; elements of one volume, so the share is by count × density."""
    free = spec.group == 0
    nm = int(((spec.phase == sp.BITUMEN) & free).sum())
    na = int(((spec.phase == sp.AGGREGATE) & free).sum())
    return nm * rho_mastic / (nm * rho_mastic + na * rho_agg)


def pick_modified(spec, fraction=0.0, wt_pct=None, seed=0, rho_mastic=MASTIC_DENSITY, rho_agg=AGGREGATE_DENSITY,
                  n_elements=None):
    """Boolean mask of modified mastic elements, as the capsule study counts them: ``fraction`` of the
    MIXTURE's mass (Case 2: 0.0030 = "0.30 wt % (by weight of asphalt mixture)"), or ``wt_pct`` the
    same in per cent, or ``n_elements`` elements; ``fraction`` ``"all"`` (or 1) is Case 1, every mastic
    element (a number may come as text, as the command line gives it). Elements drawn at random among the
    free mastic elements (deterministic for a seed)."""
    if isinstance(fraction, str):
        try:
            fraction = float(fraction)
        except ValueError:
            pass  # 'all', or the clear error below
    mastic = np.flatnonzero((spec.phase == sp.BITUMEN) & (spec.group == 0))
    share = mastic_mass_share(spec, rho_mastic, rho_agg)
    m_el = rho_mastic / (rho_mastic * len(mastic) + rho_agg * int(((spec.phase == sp.AGGREGATE)
                                                                     & (spec.group == 0)).sum()))
    everything = False
    if n_elements is not None:
        if not 0 <= int(n_elements) <= len(mastic):
            raise InputError(f"{n_elements} modified elements, the prism has {len(mastic)} mastic elements",
                             field="--modified-elements", fix=f"give 0…{len(mastic)}")
        n = int(n_elements)
    else:
        if wt_pct is not None:
            if fraction not in (0, 0.0, None):
                raise InputError("give --modified-fraction or --modified-wt-pct, not both",
                                 field="--modified-wt-pct", fix="--modified-fraction 0.003 = --modified-wt-pct 0.30")
            fraction, field = float(wt_pct) / 100.0, "--modified-wt-pct"
        else:
            field = "--modified-fraction"
        if isinstance(fraction, str):
            if fraction.strip().lower() != "all":
                raise InputError(f"modified fraction {fraction!r} is neither a number nor 'all'", field=field,
                                 fix="a mass fraction of the mixture (0.003 = 0.30 wt %) or 'all' (every mastic element)")
            everything = True
        elif float(fraction) == 1.0 and field == "--modified-fraction":
            everything = True  # (1 kept for "all": a mixture mass fraction of 1 would include the aggregates)
        else:
            fraction = float(fraction)
            if not (0.0 <= fraction <= share + 1e-12):
                raise InputError(f"modified mass fraction {fraction:g} of the mixture outside [0, {share:.4g}] "
                                 f"(the mastic is {share:.4g} of this prism's mass)", field=field,
                                 fix="a mass fraction of the mixture, e.g. 0.003 (Case 2), or 'all' (Case 1)")
            n = int(round(fraction / m_el))
    rng = np.random.default_rng(seed + 7)
    mask = np.zeros(spec.n, bool)
    if everything:
        mask[spec.phase == sp.BITUMEN] = True
        return mask
    n = min(n, len(mastic))
    mask[rng.choice(mastic, n, replace=False)] = True
    return mask


def mixture_laws(spec, gk, gk_mod, modified, E_agg=AGG_E_PA, delta=DELTA_LATTICE, alpha=ALPHA_MASTIC,
                 alpha_agg=ALPHA_AGGREGATE):
    """Contact types and laws of the prism from Eq. 6 (κ = E·A·δ/L, shear α·κ; see the module doc)."""
    d = spec.spacing
    fs = alpha
    c = rc.capsule_length_factor(d / 2, d / 2, delta)  # A·δ/L of two lattice neighbours
    half = {False: rc.scale_gk(gk, 2 * c), True: rc.scale_gk(gk_mod, 2 * c)}
    ka = E_agg * c
    is_agg = spec.phase == sp.AGGREGATE
    kind = np.where(is_agg, 2, np.where(modified, 1, 0))  # 0 mastic, 1 modified mastic, 2 aggregate
    a, b = kind[spec.ci], kind[spec.cj]
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    names, laws = [], []
    ctype = np.zeros(len(a), np.int64)
    label = {0: "mastic", 1: "modified", 2: "aggregate"}
    for t, key in enumerate(sorted(set(zip(lo.tolist(), hi.tolist())))):
        if key == (2, 2):
            entry = (Linear, {"k": ka}, {"k": ka * alpha_agg})
        elif key[1] == 2:
            g = _with_spring(half[key[0] == 1], 2 * ka)
            entry = (GeneralizedKelvin, g, rc.scale_gk(g, fs))
        else:
            g = _merge_identical(_series_halves(half[key[0] == 1], half[key[1] == 1]))
            entry = (GeneralizedKelvin, g, rc.scale_gk(g, fs))
        names.append(f"{label[key[0]]}-{label[key[1]]}")
        laws.append(entry)
        ctype[(lo == key[0]) & (hi == key[1])] = t
    return ctype, laws, names


class VirtualDynMod:
    def __init__(self, spec, gk, gk_mod=None, modified=None, strain=1e-4, omega_ratio=0.2, n_cycles=3,
                 safety=0.9, E_agg=AGG_E_PA, threads=None, delta=DELTA_LATTICE, alpha=ALPHA_MASTIC,
                 alpha_agg=ALPHA_AGGREGATE):
        self.spec, self.gk, self.strain = spec, gk, strain
        self.gk_mod = gk_mod or gk
        self.modified = np.zeros(spec.n, bool) if modified is None else modified
        self.omega_ratio, self.n_cycles, self.safety = omega_ratio, n_cycles, safety
        self.delta = delta
        ctype, laws, self.type_names = mixture_laws(spec, gk, self.gk_mod, self.modified, E_agg, delta, alpha,
                                                    alpha_agg)
        self.model = Model3D(spec.pos, spec.rad, MIXTURE_DENSITY, spec.group, spec.ci, spec.cj, ctype,
                             laws, threads=threads)
        self.L = spec.size["lz"]
        self.A = spec.size["area"]
        self.steps_total = 0

    def frequency(self, f):
        """One frequency (the shared oscillation of :mod:`dem3d.oscillation`, axial): |E*| = σ0/ε0 from the
        combined axial force."""
        m, L = self.model, self.L
        omega = 2 * np.pi * f
        E_est = abs(E_star(self.gk_mod if self.modified.all() else self.gk, omega))
        # local density scaling (as in the DSR) against a mastic element's contact stiffness
        ksum = m.stiffness_sum()
        free = m.group == 0
        mastic_free = free & (self.spec.phase == sp.BITUMEN)
        kb = np.median(ksum[mastic_free]) if mastic_free.any() else np.median(ksum[free])
        o = oscillate(m, omega, self.strain * L, modulus=E_est, length=L, omega_ratio=self.omega_ratio,
                      n_cycles=self.n_cycles, safety=self.safety, axis=1, start=self._start_stretching, kb=kb)
        self.steps_total += o["steps"]
        tt, F, wave = o["t"], o["load"], o["drive"]
        Ea = E_star(self.gk, omega)
        return dict(frequency_Hz=f, E=o["amplitude"] / self.A / self.strain, phi=float(np.degrees(o["phase"])),
                    density=o["density"], dt=o["dt"], steps=o["steps"],
                    density_weight_mean=float(o["weights"][free].mean()),
                    E_peak=peak_ratio(tt, F, wave, omega) * L / self.A,
                    phi_lag=float(np.degrees(time_lag_phase(tt, F, wave, omega))),
                    mastic_E=abs(Ea), mastic_phi=float(np.degrees(np.angle(Ea))),
                    strain=wave / L, stress=F / self.A, n_cycles=self.n_cycles)

    def _start_stretching(self, m, rate):
        """The drive's quasi-static start field: axial velocity growing linearly to ``rate`` at the top."""
        m.vel[:, 2] = rate * m.pos[:, 2] / self.L
        m.vel[m.group == 1] = 0.0


def geometry(params, size_mm=None, element_mm=None, where="--params"):
    """The prism (x, y, z in m; loaded along z) and the element size (m): the command line's (``size_mm`` as
    "x,y,z" text or numbers), else P.json's (a preset's) ``size_mm`` / ``element_mm``, else 50,50,80 and 4 mm;
    the element at most a third of the smallest side."""
    if size_mm is None:
        size_mm = params.get("size_mm", (50, 50, 80))
    parts = str(size_mm).split(",") if isinstance(size_mm, str) else size_mm
    try:
        size = tuple(float(x) * 1e-3 for x in parts)
        assert len(size) == 3 and min(size) > 0
    except (TypeError, ValueError, AssertionError):
        raise InputError(f"cannot read prism size {size_mm!r}", field="--size-mm",
                         fix="give x,y,z in mm, e.g. 50,50,80") from None
    if element_mm is None:
        try:
            element_mm = float(params.get("element_mm", 4.0))
        except (TypeError, ValueError):
            raise InputError(f"element_mm={params.get('element_mm')!r} is not a number", path=where,
                             field="element_mm", fix="e.g. 4") from None
    if element_mm <= 0 or element_mm * 1e-3 > min(size) / 3:
        raise InputError(f"element {element_mm} mm must be positive and at most a third of the "
                         "smallest prism side", field="--element-mm", fix="e.g. 4 (default) or 2.5")
    return size, element_mm * 1e-3


#: the conversion settings a dynmod P.json may hold (key: default, lower bound, upper bound, lower bound included)
CONVERSION = {"element_mm": (2.5, 0.0, np.inf, False), "aggregate_fraction": (0.45, 0.0, np.inf, True),
              "strain": (1e-4, 0.0, np.inf, False), "aggregate_E_Pa": (AGG_E_PA, 0.0, np.inf, False),
              "contact_delta": (DELTA_LATTICE, 0.0, np.inf, False),
              "shear_ratio_mastic": (ALPHA_MASTIC, 0.0, 1.0, False),
              "shear_ratio_aggregate": (ALPHA_AGGREGATE, 0.0, 1.0, False),
              "mastic_density_kg_m3": (MASTIC_DENSITY, 0.0, np.inf, False),
              "aggregate_density_kg_m3": (AGGREGATE_DENSITY, 0.0, np.inf, False)}


def conversion(params, where="--params"):
    """The prism's conversion settings from a (preset-expanded) P.json, each checked against its range, else its
    default (:data:`CONVERSION`): what :func:`run` and ``diagnose --dem dynmod`` read alike."""
    out = {}
    for key, (default, lo, hi, incl_lo) in CONVERSION.items():
        v = params.get(key, default)
        try:
            v = float(v)
        except (TypeError, ValueError):
            v = float("nan")
        if not (np.isfinite(v) and (v >= lo if incl_lo else v > lo) and v <= hi):
            raise InputError(f"{key}={params.get(key)!r} outside its range ({lo:g}, {hi:g}]", path=where,
                             field=key, fix="see docs/dem3d.md (dynmod parameters)")
        out[key] = v
    return out



def params_gradation(params, where="--params"):
    """P.json's ``gradation_mm`` (sieve mm → % passing) as numbers, or None (then :data:`GRADATION`)."""
    if not isinstance(params.get("gradation_mm"), dict):
        return None
    try:
        return {float(k): float(v) for k, v in params["gradation_mm"].items()}
    except (TypeError, ValueError):
        raise InputError("gradation_mm must map sieve mm to % passing", path=where, field="gradation_mm",
                         fix='e.g. {"2": 0, "4": 35, "8": 100}') from None


def run(params, frequencies=(1.0, 2.0, 5.0, 10.0), size=None, element=None,
        aggregate_fraction=None, modified_fraction=0.0, modified_wt_pct=None, modified_factor=0.4,
        strain=None, omega_ratio=0.2, n_cycles=3, seed=0, E_agg=None, gradation=None,
        keep_series=False, threads=None, modified_elements=None, checkpoint=None, resume=False):
    """The contract's dynmod JSON from macroscopic mastic parameters (E-domain, SI).

    Geometry and conversion not given here come from ``params`` (a preset's ``size_mm``,
    ``element_mm``, ``aggregate_fraction``, ``gradation_mm``, ``contact_delta``, ``shear_ratio_mastic``,
    ``aggregate_E_Pa``, ``shear_ratio_aggregate``, ``mastic_density_kg_m3``, ``aggregate_density_kg_m3``,
    ``strain``), else the defaults. ``modified_fraction``: mass fraction of the MIXTURE, or "all".
    ``checkpoint``: a file (:mod:`dem3d.checkpoint`) each finished frequency is written to; ``resume`` reuses
    the frequencies of one made with the same settings."""
    from .presets import expand

    t0 = time.perf_counter()
    params = expand(params)

    if size is None:
        sz = params.get("size_mm", [50.0, 50.0, 80.0])
        try:
            size = tuple(float(x) * 1e-3 for x in sz)
            assert len(size) == 3 and min(size) > 0
        except (TypeError, ValueError, AssertionError):
            raise InputError(f"size_mm={sz!r} is not three positive lengths", path="--params", field="size_mm",
                             fix="e.g. [50, 50, 80] (x, y, z mm; loaded along z)") from None
    conv = conversion(params)
    element = conv["element_mm"] * 1e-3 if element is None else element
    aggregate_fraction = conv["aggregate_fraction"] if aggregate_fraction is None else aggregate_fraction
    strain = conv["strain"] if strain is None else strain
    E_agg = conv["aggregate_E_Pa"] if E_agg is None else E_agg
    delta, alpha, alpha_agg = conv["contact_delta"], conv["shear_ratio_mastic"], conv["shear_ratio_aggregate"]
    rho_m, rho_a = conv["mastic_density_kg_m3"], conv["aggregate_density_kg_m3"]
    if gradation is None:
        gradation = params_gradation(params)
    freqs = check_frequencies(frequencies)
    if not (0 < strain <= 5e-4):
        raise InputError(f"strain amplitude {strain:g} outside the linear range (0, 5e-4] of asphalt "
                         "mixtures in tension–compression", field="--strain", fix="use 1e-4 (the study's value)")
    gk = rc.gk_macro(params, "--params")
    if isinstance(params.get("modified"), dict):
        gk_mod = rc.gk_macro(params["modified"], "--params [modified]")
    else:
        fac = float(params.get("modified_factor", modified_factor))
        if not 0 < fac <= 1:
            raise InputError(f"modified_factor {fac} outside (0, 1]", field="modified_factor",
                             fix="the rejuvenator softens: a factor on every coefficient, e.g. 0.4")
        gk_mod = rc.scale_gk(gk, fac)
    if not 0 <= aggregate_fraction < 0.6:
        raise InputError(f"aggregate fraction {aggregate_fraction} outside [0, 0.6)", field="aggregate_fraction",
                         fix="random sphere addition reaches about 0.5")
    spec = build_prism(size, element, aggregate_fraction, gradation, seed)
    modified = pick_modified(spec, modified_fraction, modified_wt_pct, seed, rho_m, rho_a, modified_elements)
    test = VirtualDynMod(spec, gk, gk_mod, modified, strain, omega_ratio, n_cycles, E_agg=E_agg, threads=threads,
                         delta=delta, alpha=alpha, alpha_agg=alpha_agg)
    free = spec.group == 0
    n_mast_free = int(((spec.phase == sp.BITUMEN) & free).sum())
    share = mastic_mass_share(spec, rho_m, rho_a)
    n_mod_free = int((modified & free).sum())
    touched = modified[spec.ci] | modified[spec.cj]
    config = dict(params=params, size=size, element=element, aggregate_fraction=aggregate_fraction,
                  modified_fraction=modified_fraction, modified_wt_pct=modified_wt_pct, modified_factor=modified_factor,
                  strain=strain, omega_ratio=omega_ratio, n_cycles=n_cycles, seed=seed, E_agg=E_agg,
                  gradation=gradation, modified_elements=modified_elements)
    cp = Checkpoint(checkpoint, config, resume=resume, light=("strain", "stress"))
    runs = []
    for f in freqs:
        key = point_key(f)
        if key in cp:  # a resumed frequency (no time series)
            runs.append(cp.get(key))
            continue
        r = test.frequency(float(f))
        runs.append(r)
        cp.add(key, r)
    out = {
        "points": [{"frequency_Hz": r["frequency_Hz"], "E_star_MPa": r["E"] / 1e6, "phase_deg": r["phi"],
                    "E_star_peak_ratio_MPa": r["E_peak"] / 1e6, "phase_time_lag_deg": r["phi_lag"]}
                   for r in runs],
        "mastic_analytic": [{"frequency_Hz": r["frequency_Hz"], "E_star_MPa": r["mastic_E"] / 1e6,
                             "phase_deg": r["mastic_phi"]} for r in runs],
        "n_particles": int(spec.n), "n_contacts": int(len(spec.ci)),
        "n_aggregate_elements": int((spec.phase == sp.AGGREGATE).sum()),
        "n_aggregates": int(len(np.unique(spec.grain[spec.grain >= 0]))),
        "n_mastic_elements": int((spec.phase == sp.BITUMEN).sum()),
        "n_modified_elements": int(modified.sum()),
        "n_modified_contacts": int(touched.sum()),
        "modified_mass_fraction_of_mixture": float(n_mod_free / n_mast_free * share) if n_mast_free else 0.0,
        "modified_share_of_mastic_elements": float(n_mod_free / n_mast_free) if n_mast_free else 0.0,
        "mastic_mass_fraction_of_mixture": float(share),
        "modified_how": ("every mastic element (Case 1)" if modified.any() and modified[spec.phase == sp.BITUMEN].all()
                         else "mastic elements drawn at random to the asked mass fraction of the mixture (free "
                              "elements; element masses from mastic_density_kg_m3 / aggregate_density_kg_m3); a "
                              "contact touching one takes the modified half-contact (local effect)"),
        "aggregate_volume_fraction": float((spec.phase == sp.AGGREGATE).mean()),
        "element_mm": spec.spacing * 1e3,
        "prism_mm": [spec.size["lx"] * 1e3, spec.size["ly"] * 1e3, spec.size["lz"] * 1e3],
        "contact_types": test.type_names,
        "scaling": {
            "method": "density (mass) scaling per frequency: loading at omega/omega1 = r of the first axial mode",
            "omega_ratio": omega_ratio, "force_estimator": "(F_top + 2 F_bottom)/3",
            "inertia_error_combined_estimator": (np.pi * omega_ratio) ** 4 / 180,
            "density_kg_m3": {f"{r['frequency_Hz']:g}": r["density"] for r in runs},
            "mass_scale": {f"{r['frequency_Hz']:g}": r["density"] / MIXTURE_DENSITY for r in runs},
            "dt_s": {f"{r['frequency_Hz']:g}": r["dt"] for r in runs},
            "steps": {f"{r['frequency_Hz']:g}": r["steps"] for r in runs},
            "local_density_weight_mean": {f"{r['frequency_Hz']:g}": r["density_weight_mean"] for r in runs},
            "strain_amplitude": strain, "n_cycles": n_cycles, "aggregate_E_Pa": E_agg,
            "aggregate_stiffness_cap": None, "contact_delta": delta, "shear_ratio_mastic": alpha,
            "shear_ratio_aggregate": alpha_agg, "contact_length_factor_m": rc.capsule_length_factor(
                spec.spacing / 2, spec.spacing / 2, delta),
            "densities_kg_m3": {"mastic": rho_m, "aggregate": rho_a},
            "conversion": "capsule study Eq. 6: kappa = E*A*delta/L, eta = C*A*delta/L, A = pi r^2, L = r1 + r2; "
                          "shear = alpha * normal",
            "modified_factor": None if isinstance(params.get("modified"), dict) else float(params.get("modified_factor", modified_factor)),
        },
        "steps": test.steps_total,
        "wall_s": time.perf_counter() - t0,
    }
    if keep_series:
        out["_series"], out["_test"] = runs, test
    return out
