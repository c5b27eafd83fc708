"""Bounds on the shear modulus of a two-phase composite from its phase moduli and volume fraction.

Independent of any model of the microstructure, so trend checks (filler stiffens a mastic, rubber
softens it) can be held against physics rather than against a number an earlier run gave:

* :func:`voigt` and :func:`reuss` — uniform strain / uniform stress (Hill 1952): every arrangement of
  the two phases lies between them;
* :func:`hs_shear_lower` / :func:`hs_shear_upper` — Hashin & Shtrikman (1963) for a statistically
  isotropic composite of perfectly bonded phases; for a stiff inclusion in a soft matrix the lower
  bound is the stiffness of inclusions each coated by matrix (and its dilute limit for rigid spheres
  in an incompressible matrix is Einstein's 1 + 2.5 φ);
* :func:`hs_shear_bounds` — the HS interval widened over every Poisson ratio ν ∈ [0, 0.5) of both
  phases, for a lattice whose own ν is not known exactly.

Moduli in Pa (any consistent unit), ``phi`` the volume fraction of the inclusion phase ``i``;
``m`` is the matrix. Voigt and Reuss take arrays; the HS functions take scalars.
"""
from __future__ import annotations

import numpy as np


def voigt(Gm, Gi, phi):
    """Uniform-strain (arithmetic) mean: an upper bound."""
    return (1.0 - phi) * Gm + phi * Gi


def reuss(Gm, Gi, phi):
    """Uniform-stress (harmonic) mean: a lower bound."""
    return 1.0 / ((1.0 - phi) / Gm + phi / Gi)


def bulk(G, nu):
    """Bulk modulus of an isotropic phase from its shear modulus and Poisson ratio."""
    return 2.0 * G * (1.0 + nu) / (3.0 * (1.0 - 2.0 * nu))


def _hs(Gm, Km, Gi, phi):
    """HS shear bound with phase m (modulus Gm, bulk Km) as the reference medium and a fraction ``phi``
    of phase i: the lower bound when m is the softer phase, the upper when it is the stiffer."""
    return Gm + phi / (1.0 / (Gi - Gm) + 6.0 * (Km + 2.0 * Gm) * (1.0 - phi) / (5.0 * Gm * (3.0 * Km + 4.0 * Gm)))


def hs_shear_lower(Gm, Km, Gi, Ki, phi):
    """HS lower bound on the shear modulus (scalars): the softer phase is the reference."""
    if Gi == Gm:
        return float(Gm)
    return _hs(Gm, Km, Gi, phi) if Gi > Gm else _hs(Gi, Ki, Gm, 1.0 - phi)


def hs_shear_upper(Gm, Km, Gi, Ki, phi):
    """HS upper bound on the shear modulus (scalars): the stiffer phase is the reference."""
    if Gi == Gm:
        return float(Gm)
    return _hs(Gi, Ki, Gm, 1.0 - phi) if Gi > Gm else _hs(Gm, Km, Gi, phi)


def hs_shear_bounds(Gm, Gi, phi, nu=(0.0, 0.499)):
    """(lower, upper) HS bounds on the shear modulus, widened over Poisson ratios of both phases in
    ``nu``: the HS bound is monotone in the reference phase's bulk modulus, so the end points suffice."""
    lo = min(hs_shear_lower(Gm, bulk(Gm, n), Gi, bulk(Gi, n), phi) for n in nu)
    hi = max(hs_shear_upper(Gm, bulk(Gm, n), Gi, bulk(Gi, n), phi) for n in nu)
    return lo, hi


# --------------------------------------------------------------------------- complex (viscoelastic) bounds
# A linear network of springs whose stiffnesses are complex (a frequency-domain DEM lattice, masses
# neglected) has, by Tellegen's theorem, K*·|U|² = Σ kⱼ·|uⱼ|² for the driven generalized displacement U
# and the element elongations uⱼ of its steady solution: K* is a non-negative combination of the kⱼ.
#
# When every element is either α_j·x ("bitumen": x complex) or β_j·y ("rubber", "filler": y real),
# with αⱼ, βⱼ ≥ 0 fixed by geometry (an element of two kinds in series is two elements), the network
# is a driving-point admittance of an RC-type network in z = x/x0 (Foster's canonical form):
#
#     h(z) = K(z·x0)/K(x0) = a·z + b + Σₙ cₙ·z/(z + tₙ),   a, b, cₙ ≥ 0, tₙ > 0,  h(1) = 1
#
# at any real reference x0 > 0. Writing sₙ = 1/(1 + tₙ) ∈ [0, 1] (s = 1 for the a·z term, s = 0 for b),
# each term is a series (Reuss) combination and the weights form a probability measure p on [0, 1]:
#
#     h(z) = ∫ dp(s) / (s/z + 1 − s),        ∫ s·dp(s) = f = d ln K / d ln x  at x0
#
# (the mean is the first derivative at z = 1: f is the share of the energy stored in the x-elements at
# the reference point). So h(z) lies in the set of such mixtures, a convex region whose extreme points
# are mixtures of at most two series combinations (one linear constraint): this is Bergman's and
# Milton's lens bounded by two circular arcs from the Voigt point f·z + 1 − f to the Reuss point
# 1/(f/z + 1 − f) — the representation written both ways round (normalised by the x- or the y-part)
# gives the same two arcs. Its phase interval bounds arg K*.


def phase_cone(stiffnesses):
    """(min, max) phase in degrees of complex element stiffnesses: Tellegen's bound on the network's
    phase angle, with no information on how the elements are arranged."""
    ph = np.degrees(np.angle(np.asarray(stiffnesses, complex)))
    return float(ph.min()), float(ph.max())


def _series_mix(z, s):
    return 1.0 / (s / z + (1.0 - s))


def stieltjes_region_points(z, f, n=801):
    """Points of the region of h(z) over every probability measure on s ∈ [0, 1] with mean ``f``: every
    two-point mixture on an ``n``-point grid of s (the region's extreme points are two-point mixtures),
    plus the two boundary arcs (one support point at s = 0 or 1) on a 40× finer grid."""
    f = float(f)
    if not 0.0 <= f <= 1.0:
        raise ValueError(f"energy share f = {f} outside [0, 1]")
    z = complex(z)
    s = np.union1d(np.linspace(0.0, 1.0, n), [f])
    lo, hi = s[s <= f], s[s >= f]
    A, B = np.meshgrid(lo, hi, indexing="ij")
    d = B - A
    p = np.where(d > 0, (B - f) / np.where(d > 0, d, 1.0), 1.0)  # weight on the lower point
    pts = [(p * _series_mix(z, A) + (1 - p) * _series_mix(z, B)).ravel()]
    fine = np.linspace(0.0, 1.0, 40 * n)
    b = fine[fine > f]  # mixtures of s = 0 (the y-part alone) and s = b
    pts.append((1 - f / b) * 1.0 + (f / b) * _series_mix(z, b))
    a = fine[fine < f]  # mixtures of s = 1 (the x-part alone) and s = a
    q = (f - a) / (1 - a)
    pts.append(q * z + (1 - q) * _series_mix(z, a))
    return np.concatenate(pts)


def stieltjes_phase_bounds(z, f, n=801, pad_deg=0.01):
    """(lo, hi) phase in degrees that a two-kind linear network can have at z = x/x0 when its energy
    share of x-elements at the real reference x0 is ``f`` (or any f in the pair ``(f_lo, f_hi)``),
    widened by ``pad_deg`` for the grid."""
    fs = np.linspace(f[0], f[1], 9) if np.ndim(f) else [f]
    ph = np.concatenate([np.degrees(np.angle(stieltjes_region_points(z, fi, n))) for fi in fs])
    return float(ph.min()) - pad_deg, float(ph.max()) + pad_deg
