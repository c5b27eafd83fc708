"""``softening``: a cohesive (softening) element in series with a bonded class's law — bonds with a
fracture energy instead of a brittle break.

A bonded contact of a class with ``"softening": "bilinear" | "exponential" | "bridging"`` is the class's law (linear
spring, Burgers, spring+Burgers) in series with a rigid–softening cohesive element, one per direction
(normal opening δn ≥ 0, slip δs). The element is rigid until the onset criterion; then it opens along a
softening envelope; it unloads to the origin along its damaged secant; damage never decreases; in
compression the normal element is closed (the law carries the force). When damage completes the bond
becomes a frictional contact with continuous force (as a brittle break does) and the break is logged with
the dominant mode. Because the element sits in series with the law, a viscous law keeps creeping while the
process zone opens: the process zone dissipates both in the dashpots and in the cohesive element.

Normalised openings ``xn = δn/δcn``, ``xs = δs/δcs`` and one damage variable, the largest effective
opening reached, ``κ = max over time of λ``, with

    λ = (max(xn, 0)^p + |xs|^p)^(1/p)                (p: ``mixed_mode_exponent``, default ∞: max)
    T = Ft · φ(κ)/κ · xn,   S = Ts · φ(κ)/κ · xs       (secant; on the envelope λ = κ)

``Ft``, ``Ts`` = strength × 2 r t (the bond forces of the brittle law), ``φ`` the shape:

* ``bilinear`` (linear softening): φ(κ) = 1 − κ, complete at κ = 1; δc = 2 G A / F;
* ``exponential``: φ(κ) = e^(−κ), complete at κ_end = ln 1000 (force 0.1 % of the strength);
  δc = G A / (F (1 − e^(−κ_end)));

so that the area under a pure mode's cohesive force–opening curve is G A exactly (A = 2 r t, the bond area;
G = ``fracture_energy_J_m2`` in mode I, ``fracture_energy_shear_J_m2`` in mode II);

* ``bridging`` (two-stage, crack bridging): the bilinear softening of concrete (Petersson 1981; CEB-FIP
  Model Code 1990/2010, §5.1.5.2): the bilinear law's steep first branch φ = 1 − κ from the strength down to a
  knee at force ratio ψ = ``bridging_force_ratio`` (κ_k = 1 − ψ), then a long low tail from ψ to 0 ending at
  κ_end = w_tail/δcn, w_tail = ``bridging_opening_m`` (the normal cohesive opening where the last ligament
  lets go, metres):

      φ(κ) = 1 − κ                              κ ≤ 1 − ψ
      φ(κ) = ψ (κ_end − κ)/(κ_end − 1 + ψ)       1 − ψ < κ < κ_end,    0 beyond.

  ``fracture_energy_J_m2`` keeps its meaning for the first branch: δc = 2 G A / F, the initial fracture
  energy G_f of Bažant's two-energy reading (the area under the initial softening tangent; it sets the onset
  and the peak), and the total (Hillerborg's G_F, the area under the whole curve) is
  G_F = G_f (1 + ψ (κ_end − 1)) (:func:`total_energy`). The tail is the load an *opened* crack still carries
  (mastic ligaments stretching across it, aggregate interlock), so it is given as an opening in metres, a
  material length (in concrete w_c ~ 0.1–0.3 mm against a first-branch opening ~ 0.02 mm, set by the
  aggregate size, not by the strength), not as a multiple of δc: a multiple would make the bridged length
  follow each class's strength and stiffness (δc = ratio × F/k) and move whenever the base factors move.
  Mode II shares the normalised κ: its tail ends at κ_end δcs (interlock against slip) while the crack is open;
  a bond past the knee whose crack closes (its normal element shut under compression) breaks and becomes the
  frictional contact, as the bilinear bond past κ = 1 is (its ligaments crushed: the tail does not come back
  when it opens again), so ψ → 0⁺ is the bilinear bond in every loading. The nulls: ψ = 0 or
  w_tail = δcn (κ_end = 1: the tail lies on the first branch's line) is the bilinear law, and the class table
  then holds the bilinear shape (bitwise today's bond). The tail is never steeper than the first branch
  (κ_end ≥ 1, checked), so the snap-back minimum is the bilinear one.

Mixed mode. Onset (κ = 0): (T/Ft)^p + (|S|/Ts)^p = 1. Propagation: on a path of proportional opening
the energies dissipated in the two modes satisfy

    (W_I / (G_I A))^(p/2) + (W_II / (G_II A))^(p/2) = 1,   W_k / (G_k A) = (x_k / λ)²

— the power-law criterion with exponent α = p/2 (Camanho, Dávila & de Moura 2003, J. Compos. Mater.
37:1415, Eqs. 8 and 17). Default p = ∞: onset max(T/Ft, |S|/Ts) = 1, which is the brittle law's own pair of
independent criteria, and the non-interacting limit α → ∞ of the power law, max(W_I/G_I, W_II/G_II) = 1
(the dominant mode spends its whole G, the other (x_minor/x_major)² of its own). This keeps the contract
"G = G_min is today's brittle bond" in mixed loading too (bitwise, checked on an ITT). p = 2 is the
quadratic stress criterion (Ye 1988) with the linear energy interaction G_I/G_Ic + G_II/G_IIc = 1 (Wu &
Reuter 1965; α = 1 in Camanho et al.).

Default mode II energy (``fracture_energy_shear_J_m2`` absent): the same brittleness in both modes, i.e. the
same ratio to the snap-back minimum, G_II = G_I · G_II,min / G_I,min = G_I (Ts/Ft)² (kn/ks): Hillerborg's
characteristic length k G / F² (Hillerborg, Modéer & Petersson 1976) taken equal in the two modes. Then a
single ratio G/G_min describes the bond, and ratio 1 is the brittle bond in both modes.

Snap-back minimum (``bridging``: the bilinear one, its first branch being the steeper): in series with the instantaneous stiffness k of the law, the element's steepest
softening slope F/δc · max|φ'| must not exceed k, i.e. G ≥ G_min = F²/(2 k A) (bilinear: the elastic
energy at the strength per unit bond area), G_min = F² (1 − e^(−κ_end)) / (k A) (exponential, twice as
much: its initial slope is twice as steep). At G = G_min the bilinear bond of a linear law drops to zero at
constant opening: the brittle break.

The time step: given the law's trial forces (the cohesive openings frozen), the series condition
T = T_trial − c_n (δn' − δn), S = S_trial − c_s (δs' − δs) with the element's secant reduces to one scalar
equation in κ', g(κ') = λ(yn⁺/(κ' + a_n φ(κ')), |ys|/(κ' + a_s φ(κ'))) − 1 = 0, with y = x + trial/(c δc) and
a = F/(c δc), solved by a safeguarded regula falsi (Illinois) only on contacts that are softening and
loading; κ' = κ (no damage growth) when g(κ) ≤ 0. Intact bonds take the onset test only.
"""
from __future__ import annotations

import math

import numba
import numpy as np

from asphalt_dem.jit import INLINE

NAME = "softening"
SHAPES = {"none": 0, "bilinear": 1, "exponential": 2, "bridging": 3}
#: κ_end of the shapes with a fixed end (``bridging``'s is the class's w_tail / δcn)
KAPPA_END = {1: 1.0, 2: math.log(1000.0)}
#: class-table columns (params.build_table fills them; 0 in column C_SHAPE = brittle bond); C_PSI, the
#: bridging knee's force ratio ψ, sits in the table's free column 9 (dem2d/params.py) so no column moves
C_SHAPE, C_DCN, C_DCS, C_P, C_XEND = 15, 16, 17, 18, 19
C_PSI = 9
NCOL_SOFT = 20


def phi(kappa, shape, psi=0.0, kappa_end=1.0):
    """Envelope shape φ(κ) (numpy); ``psi``, ``kappa_end``: the bridging knee's force ratio and the end."""
    k = np.asarray(kappa, float)
    if shape == 1:
        return np.clip(1.0 - k, 0.0, None)
    if shape == 3:
        tail = psi * (kappa_end - k) / (kappa_end - 1.0 + psi) if psi > 0 else np.zeros(k.shape)
        return np.where(k <= 1.0 - psi, 1.0 - k, np.clip(tail, 0.0, None))
    return np.exp(-k)


def total_energy(G_J_m2, psi, kappa_end):
    """G_F (J/m²) of a bridging bond: the area under its whole curve per unit bond area, G_f (1 + ψ (κ_end − 1))
    with G_f the first branch's (``fracture_energy_J_m2``)."""
    return G_J_m2 * (1.0 + psi * (kappa_end - 1.0))


def critical_opening(G_J_m2, F_N, area_m2, shape):
    """δc (m) of a direction: the area under F·φ(δ/δc) up to κ_end is G·A (``bridging``: its first branch's,
    as the bilinear law's; the tail adds :func:`total_energy`)."""
    if shape in (1, 3):
        return 2.0 * G_J_m2 * area_m2 / F_N
    return G_J_m2 * area_m2 / (F_N * (1.0 - math.exp(-KAPPA_END[2])))


def min_energy(F_N, k_N_m, area_m2, shape):
    """Snap-back minimum G (J/m²) of one direction in series with the instantaneous stiffness k."""
    e = F_N * F_N / (2.0 * k_N_m * area_m2)
    return e if shape in (1, 3) else 2.0 * e * (1.0 - math.exp(-KAPPA_END[2]))


def envelope(opening_m, F_N, dc_m, shape, psi=0.0, kappa_end=None):
    """Force (N) of the cohesive element on its envelope in a pure mode, at cohesive opening ``opening_m``."""
    x = np.asarray(opening_m, float) / dc_m
    xe = KAPPA_END[shape] if kappa_end is None else kappa_end
    return np.where(x < xe, F_N * phi(x, shape, psi, xe), 0.0)


def dissipated_energy_split(theta_rad, GI, GII, p=math.inf):
    """Mode I and II energies (per unit area) dissipated on a proportional path at tan θ = xs/xn."""
    c, s = abs(math.cos(theta_rad)), abs(math.sin(theta_rad))
    lam = max(c, s) if math.isinf(p) else (c ** p + s ** p) ** (1.0 / p)
    return GI * (c / lam) ** 2, GII * (s / lam) ** 2


@numba.njit(**INLINE)
def _phi(k, shape, psi, xend):
    if shape == 1.0:
        return 1.0 - k if k < 1.0 else 0.0
    if shape == 3.0:  # bridging: the first branch to the knee at 1 − ψ, then the tail to κ_end
        if k <= 1.0 - psi:
            return 1.0 - k
        return psi * (xend - k) / (xend - 1.0 + psi) if k < xend else 0.0
    return math.exp(-k)


@numba.njit(**INLINE)
def _lam(a, b, p):
    if p > 1e200:  # p = ∞ (the table holds 1e300): the max norm, the brittle law's own criteria
        return a if a > b else b
    if p == 2.0:
        return math.sqrt(a * a + b * b)
    return (a ** p + b ** p) ** (1.0 / p)


@numba.njit(**INLINE)
def _g(k, yn, ys, an, as_, shape, p, psi, xend):
    f = _phi(k, shape, psi, xend)
    return _lam(yn / (k + an * f), ys / (k + as_ * f), p) - 1.0


@numba.njit(**{k: v for k, v in INLINE.items() if k != "inline"})
def soft_step(fn0, fs0, fn_tr, fs_tr, dn0, ds0, kap0, cn, cs, Ft, Ts, dcn, dcs, shape, p, xend, psi):
    """One step of the cohesive element in series with the law (scalars only; a call, not inlined: its
    root-finding loop inside the kernel's prange confused numba's reduction analysis, and only softening
    bonds pay the call).

    fn compression positive, fs shear; ``*_tr``: the law's trial forces with the cohesive openings frozen;
    cn, cs: the law's force per displacement increment (c_du). Returns (fn1, fs1, dn1, ds1, kap1, broken,
    mode, work) with ``work`` the work done on the cohesive elements in the step (trapezoidal). ``psi``: the
    bridging knee's force ratio (shape 3; unused by the others)."""
    yn = dn0 / dcn - fn_tr / (cn * dcn)
    ys = ds0 / dcs + fs_tr / (cs * dcs)
    an = Ft / (cn * dcn)
    as_ = Ts / (cs * dcs)
    ynp = yn if yn > 0.0 else 0.0
    ysa = abs(ys)
    broken = False
    k1 = kap0
    if _g(kap0, ynp, ysa, an, as_, shape, p, psi, xend) > 0.0:  # damage grows
        # (complete within round-off: at G = G_min, a = 1, the onset and the end coincide; without the
        # tolerance a bond at the threshold could soften for one step by 1e-16 instead of breaking)
        if _g(xend, ynp, ysa, an, as_, shape, p, psi, xend) >= -1e-12:
            broken = True
            k1 = xend
        else:  # root of g in (kap0, xend): regula falsi, Illinois variant
            lo = kap0
            hi = xend
            glo = _g(lo, ynp, ysa, an, as_, shape, p, psi, xend)
            ghi = _g(hi, ynp, ysa, an, as_, shape, p, psi, xend)
            side = 0
            for _ in range(100):
                k1 = (lo * ghi - hi * glo) / (ghi - glo)
                if not (k1 > lo and k1 < hi):
                    k1 = 0.5 * (lo + hi)
                gm = _g(k1, ynp, ysa, an, as_, shape, p, psi, xend)
                if gm > 0.0:
                    lo = k1
                    glo = gm
                    if side == 1:
                        ghi *= 0.5
                    side = 1
                else:
                    hi = k1
                    ghi = gm
                    if side == -1:
                        glo *= 0.5
                    side = -1
                if hi - lo <= 1e-15 * xend or gm == 0.0:
                    break
    f1 = _phi(k1, shape, psi, xend)
    xn1 = ynp * k1 / (k1 + an * f1)
    xs1 = ys * k1 / (k1 + as_ * f1)
    dn1 = xn1 * dcn
    ds1 = xs1 * dcs
    fn1 = fn_tr + cn * (dn1 - dn0)
    fs1 = fs_tr - cs * (ds1 - ds0)
    if shape == 3.0 and not broken and k1 > 1.0 - psi and yn < 0.0:
        # bridging: the tail is what an *opened* crack carries; a crack past the knee that closes (its normal
        # element shut under compression) breaks and becomes the frictional contact, as the bilinear bond past
        # κ = 1 is: its ligaments are crushed, and it carries compression and friction from here on. Else a closed
        # tail bond carried the law's viscous compression and only the tail's ψ-scaled shear, weaker than a broken
        # bond, and ψ → 0⁺ was not the bilinear bond (a 20 mm ITT at ψ = 1e-9 was 861 N off a 2,012 N peak)
        broken = True
    if broken and yn > 0.0:
        fn1 = 0.0  # open at the break: no tension (exactly, as the brittle break; not a round-off residue)
    # cohesive tractions before and after (secant of the element; at onset the envelope's start)
    if kap0 > 0.0:
        w0 = _phi(kap0, shape, psi, xend) / kap0
        tn0 = Ft * w0 * dn0 / dcn
        ts0 = Ts * w0 * ds0 / dcs
    elif k1 > 0.0:
        tn0 = Ft * xn1 / k1
        ts0 = Ts * xs1 / k1
    else:
        tn0 = 0.0
        ts0 = 0.0
    if k1 > 0.0:
        w1 = f1 / k1
        tn1 = Ft * w1 * xn1
        ts1 = Ts * w1 * xs1
    else:
        tn1 = 0.0
        ts1 = 0.0
    work = 0.5 * (tn0 + tn1) * (dn1 - dn0) + 0.5 * (ts0 + ts1) * (ds1 - ds0)
    mode = 1 if xn1 >= abs(xs1) else 2
    return fn1, fs1, dn1, ds1, k1, broken, mode, work


def cohesive_stored(dn, ds, kap, Ft, Ts, dcn, dcs, shape, psi=0.0, xend=1.0):
    """Energy (J) held in the cohesive elements' secants, ½ T δn + ½ S δs (numpy, per contact; ``psi``,
    ``xend``: the bridging shape's knee and end, per contact or scalars)."""
    kap = np.asarray(kap, float)
    out = np.zeros(kap.shape)
    m = kap > 0
    if not np.any(m):
        return out
    k = kap[m]
    sh = np.asarray(shape)[m] if np.ndim(shape) else np.full(k.shape, shape)
    Ftm, Tsm, dcnm, dcsm, ps, xe = (np.asarray(a)[m] if np.ndim(a) else a for a in (Ft, Ts, dcn, dcs, psi, xend))
    with np.errstate(divide="ignore", invalid="ignore"):
        tail = np.clip(ps * (xe - k) / (xe - 1.0 + ps), 0, None)
    f = np.where(sh == 1, np.clip(1 - k, 0, None),
                 np.where(sh == 3, np.where(k <= 1 - ps, 1 - k, np.where(k < xe, tail, 0.0)), np.exp(-k)))
    w = f / k
    out[m] = 0.5 * w * (Ftm * dn[m] ** 2 / dcnm + Tsm * ds[m] ** 2 / dcsm)
    return out
