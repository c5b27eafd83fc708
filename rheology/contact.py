"""Macroscopic viscoelastic parameters → contact parameters (2D disks, 3D spheres) and back.

Used by both DEMs (dem3d/dsr.py, dem3d/dynmod.py, dem2d/mortar.py). Everything is SI: moduli Pa,
viscosities Pa·s, contact stiffnesses N/m, contact viscosities N·s/m, lengths m.

The conversion is a length: a bar of modulus E, cross-section A and length L is a spring
k = α·E·A/L (the capsule–asphalt study's contact calibration, with its scaling coefficient α) and a
dashpot of viscosity η is c = α·η·A/L. For a regular lattice the coefficient is exact:

* 3D simple cubic, spacing d: normal k_n = E·d (uniaxial: E = k_n/d, no lateral coupling);
  shear with free sphere rotation: G = k_s/(2d) → k_s = 2·G·d (each sphere spins by half the shear,
  sharing it between the vertical and horizontal contacts);
* 2D square lattice of disks of thickness t: k_n = E·t, k_s = 2·G·t.

Shear stiffness from a stiffness ratio or from a Poisson ratio of a random packing (Bathurst &
Rothenburg; 3D: ν = (1 − κ)/(4 + κ), 2D: ν = (1 − κ)/(3 + κ), κ = k_s/k_n).

PFC's Burgers contact conversion (Liu, Dai & You 2009, used by Vignali et al. and Lin et al.): every
element of the macroscopic (tensile) Burgers model times the length L gives the normal contact
element; the shear contact elements are the normal ones divided by 2(1 + ν).
"""
from __future__ import annotations

import math
import re

import numpy as np

from asphalt_dem.errors import InputError

BURGERS_KEYS = ("Km_Pa", "Cm_Pa_s", "Kk_Pa", "Ck_Pa_s")
_CONTACT_KEYS = ("Km", "Cm", "Kk", "Ck")

#: lattice factors: modulus = factor · k / d  (3D) or k / t (2D)
LATTICE_FACTORS = {
    ("sc", "normal"): 1.0,
    ("sc", "shear"): 0.5,
    ("square", "normal"): 1.0,
    ("square", "shear"): 0.5,
}


def _positive(name, v, where="parameters"):
    try:
        v = float(v)
    except (TypeError, ValueError):
        raise InputError(f"{name}={v!r} is not a number", field=name, path=where,
                         fix="give a positive number in SI units") from None
    if not (v > 0) or math.isnan(v):
        raise InputError(f"{name}={v} must be positive", field=name, path=where,
                         fix="give a positive number in SI units (inf allowed for a dashpot)")
    return v


def spring_from_modulus(E_Pa, area_m2, length_m, alpha=1.0):
    """k = α·E·A/L (N/m): a bar of the material between two particle centres."""
    return alpha * _positive("E_Pa", E_Pa) * _positive("area_m2", area_m2) / _positive("length_m", length_m)


def sphere_length_factor(d_m, lattice="sc", mode="normal", alpha=1.0):
    """The length c (m) with contact coefficient = c · macroscopic coefficient, 3D spheres of
    diameter (= lattice spacing) d: c = α·d / factor (factor 1 normal, 1/2 shear for SC)."""
    try:
        f = LATTICE_FACTORS[(lattice, mode)]
    except KeyError:
        raise InputError(f"unknown lattice/mode {lattice}/{mode}", field="lattice",
                         fix=f"use one of {sorted(LATTICE_FACTORS)}") from None
    return alpha * _positive("d_m", d_m) / f


def disk_length_factor(thickness_m, lattice="square", mode="normal", alpha=1.0):
    """2D disks of thickness t: contact coefficient = (α·t / factor) · macroscopic coefficient."""
    f = LATTICE_FACTORS[(lattice, mode)]
    return alpha * _positive("thickness_m", thickness_m) / f


def shear_from_normal(kn, *, ratio=None, poisson=None, dim=3):
    """k_s from k_n by a stiffness ratio k_n/k_s or by a Poisson ratio (random packing)."""
    kn = _positive("kn", kn)
    if (ratio is None) == (poisson is None):
        raise InputError("give exactly one of ratio (k_n/k_s) or poisson", field="shear stiffness",
                         fix="e.g. ratio=1.0 or poisson=0.2")
    if ratio is not None:
        return kn / _positive("ratio", ratio)
    nu = float(poisson)
    top = 0.25 if dim == 3 else 1.0 / 3.0
    if not 0.0 <= nu < top:
        raise InputError(f"poisson={nu} outside [0, {top:.3g}) that a {dim}D sphere packing with "
                         "positive shear stiffness can reach", field="poisson",
                         fix="use a stiffness ratio, or a lattice factor for a regular lattice")
    kappa = (1.0 - 4.0 * nu) / (1.0 + nu) if dim == 3 else (1.0 - 3.0 * nu) / (1.0 + nu)
    return kn * kappa


def burgers_macro(params, where="parameters"):
    """Read and check the four macroscopic Burgers parameters (Km_Pa, Cm_Pa_s, Kk_Pa, Ck_Pa_s)."""
    out = {}
    for k in BURGERS_KEYS:
        if k not in params:
            raise InputError(f"Burgers parameter {k} missing", path=where, field=k,
                             fix=f"give all of {', '.join(BURGERS_KEYS)}")
        out[k] = _positive(k, params[k], where)
    return out


def gk_macro(params, where="parameters", nmax=None):
    """A macroscopic generalized Kelvin binder {Km, Cm, K: [...], C: [...]} (Pa, Pa·s) from any of the
    three ways a parameter set names it: Burgers (Km_Pa, Cm_Pa_s, Kk_Pa, Ck_Pa_s), ``kelvin:N`` as
    ``fit`` writes it (Kk1_Pa, Ck1_Pa_s … KkN_Pa, CkN_Pa_s) or lists (K_Pa, C_Pa_s, which override
    Kk_Pa/Ck_Pa_s when both are there). ``nmax`` bounds N."""
    numbered = sorted({int(m.group(2)) for k in params for m in [re.fullmatch(r"(Kk|Ck)(\d+)_Pa(_s)?", k)] if m})
    forms = [name for name, there in (("Burgers Kk_Pa/Ck_Pa_s", "Kk_Pa" in params or "Ck_Pa_s" in params),
                                      ("kelvin:N Kk1_Pa…", bool(numbered)),
                                      ("lists K_Pa/C_Pa_s", "K_Pa" in params or "C_Pa_s" in params)) if there]
    if numbered and len(forms) > 1:  # (lists over Burgers names: the lists win, as dynmod always read them)
        raise InputError(f"the Kelvin elements are given twice ({' and '.join(forms)})", path=where,
                         field="Kk1_Pa", fix="give one form only, not both")
    Km, Cm = (_required(params, k, where) for k in ("Km_Pa", "Cm_Pa_s"))
    if numbered:
        n = len(numbered)
        if numbered != list(range(1, n + 1)):
            gap = next(i for i in range(1, n + 2) if i not in numbered)
            raise InputError(f"Kelvin element {gap} is missing but {max(numbered)} is given", path=where,
                             field=f"Kk{gap}_Pa", fix="number the elements 1…N without a gap")
        for i in numbered:
            for k in (f"Kk{i}_Pa", f"Ck{i}_Pa_s"):
                if k not in params:
                    raise InputError(f"{k} missing", path=where, field=k,
                                     fix="give every Kelvin element's spring and dashpot")
        K = [_positive(f"Kk{i}_Pa", params[f"Kk{i}_Pa"], where) for i in numbered]
        C = [_positive(f"Ck{i}_Pa_s", params[f"Ck{i}_Pa_s"], where) for i in numbered]
    elif "K_Pa" in params or "C_Pa_s" in params:
        K = [_positive("K_Pa", x, where) for x in np.atleast_1d(params.get("K_Pa", []))]
        C = [_positive("C_Pa_s", x, where) for x in np.atleast_1d(params.get("C_Pa_s", []))]
        if len(K) != len(C) or not K:
            raise InputError("K_Pa and C_Pa_s must be lists of equal length", path=where, field="K_Pa",
                             fix="one stiffness and one viscosity per Kelvin element")
    else:
        b = burgers_macro(params, where)
        K, C = [b["Kk_Pa"]], [b["Ck_Pa_s"]]
    if nmax is not None and len(K) > nmax:
        raise InputError(f"{len(K)} Kelvin elements, more than a contact holds ({nmax})", path=where,
                         field=f"Kk{len(K)}_Pa" if numbered else "K_Pa", fix=f"fit kelvin:{nmax} or fewer")
    return {"Km": Km, "Cm": Cm, "K": K, "C": C}


def _required(params, name, where):
    if name not in params:
        raise InputError(f"{name} missing", path=where, field=name, fix=f"give {name} (the Maxwell element)")
    return _positive(name, params[name], where)


def scale_gk(gk, c):
    """Every coefficient of a generalized Kelvin set × c (macroscopic → contact: c = length)."""
    return {"Km": gk["Km"] * c, "Cm": gk["Cm"] * c, "K": [k * c for k in gk["K"]], "C": [x * c for x in gk["C"]]}


def burgers_to_contact(params, length_m):
    """Macroscopic Burgers (Pa, Pa·s) × length (m) → contact Burgers (N/m, N·s/m)."""
    p = burgers_macro(params)
    L = _positive("length_m", length_m)
    return {c: p[m] * L for c, m in zip(_CONTACT_KEYS, BURGERS_KEYS)}


def contact_to_burgers(contact, length_m):
    """The inverse of :func:`burgers_to_contact`."""
    L = _positive("length_m", length_m)
    return {m: float(contact[c]) / L for c, m in zip(_CONTACT_KEYS, BURGERS_KEYS)}


def pfc_burgers_contact(params_E, length_m, poisson=0.35):
    """PFC's conversion: normal contact = macroscopic tensile Burgers × L; shear = normal/(2(1+ν)).

    Returns ``(normal, shear)`` contact Burgers dicts.
    """
    normal = burgers_to_contact(params_E, length_m)
    f = 2.0 * (1.0 + float(poisson))
    return normal, {k: v / f for k, v in normal.items()}


def shear_to_tensile(params_G, poisson=0.5):
    """Macroscopic shear Burgers → tensile Burgers, E = 2(1+ν)G element by element (ν constant)."""
    p = burgers_macro(params_G)
    return {k: 2.0 * (1.0 + poisson) * v for k, v in p.items()}


def bitumen_filler_contact(burgers_contact, k_filler):  # (also a gk dict: lists K, C are doubled alike)
    """Bitumen–filler contact of two HALF-contacts in series (dem3d's ``bitumen_filler_rule:
    "series"``, a named extension; Lin et al.'s Eq. 6.3 as written is
    :func:`lin_bitumen_filler_contact`, the default). Against Eq. 6.3 every coefficient is doubled
    (the bitumen half is 2·Cm, 2·Kk, 2·Ck and its Maxwell spring 1/(1/2Km + 1/2k_f) = 2× Lin's K′m
    for the same k_f), so it is STIFFER than a bitumen–bitumen contact where Lin's is softer.

    Each sphere carries half the contact length: the bitumen half is the bitumen–bitumen Burgers
    contact with every coefficient doubled, the filler half a spring 2·k_f; in series they are again
    a Burgers contact whose Maxwell spring is 1/(1/(2Km) + 1/(2k_f)) (a bitumen–bitumen pair gives
    back the original contact exactly).
    """
    b = {k: [2.0 * float(x) for x in v] if np.ndim(v) else 2.0 * float(v) for k, v in burgers_contact.items()}
    kf = 2.0 * _positive("k_filler", k_filler)
    b["Km"] = 1.0 / (1.0 / b["Km"] + 1.0 / kf)
    return b


def capsule_length_factor(r1_m, r2_m, delta):
    """The capsule study's Eq. 6 as a length: κ = E·A·δ/L, η = C·A·δ/L with A = π·r² the cross-section
    of the contacting spheres (the smaller one's where they differ) and L = r1 + r2, so the contact
    coefficient is c·(macroscopic coefficient) with c = π·min(r1, r2)²·δ/(r1 + r2) (m). On a simple-
    cubic lattice (r = d/2) c = δ·π·d/4, which is the exact lattice conversion E·d at δ = 4/π."""
    r1, r2 = _positive("r1_m", r1_m), _positive("r2_m", r2_m)
    return math.pi * min(r1, r2) ** 2 * _positive("delta", delta) / (r1 + r2)


def lin_bitumen_filler_contact(burgers_contact, k_filler):  # (a gk dict too: lists K, C unchanged)
    """Bitumen–filler contact as Lin et al.'s Eq. 6.3 is written: the Maxwell spring of the
    bitumen–bitumen contact in series with the filler contact's spring, 1/K′m = 1/K + 1/Km
    (normal with Kn, shear with Ks of Eq. 6.2); C′m = Cm, K′k = Kk, C′k = Ck unchanged. It is never
    stiffer than the bitumen–bitumen contact (K′m < Km) and tends to it as the filler gets rigid.
    (The text calls it a "parallel combination": the resistor form of the formula; mechanically the
    springs are in series.)"""
    b = {k: [float(x) for x in v] if np.ndim(v) else float(v) for k, v in burgers_contact.items()}
    b["Km"] = 1.0 / (1.0 / b["Km"] + 1.0 / _positive("k_filler", k_filler))
    return b


def lin_filler_contact(E_Pa, poisson, area_m2, length_m):
    """Filler–filler elastic contact, Lin et al. Eq. 6.2: Kn = A·E_r/(2R), Ks = Kn/(2(1+ν)) (2R = L,
    the distance between the centres). Returns (Kn, Ks) in N/m."""
    nu = float(poisson)
    if not -1.0 < nu < 0.5:
        raise InputError(f"poisson={poisson!r} outside (−1, 0.5)", field="limestone_poisson",
                         fix="a Poisson ratio of the filler, e.g. 0.25")
    kn = _positive("E_Pa", E_Pa) * _positive("area_m2", area_m2) / _positive("length_m", length_m)
    return kn, kn / (2.0 * (1.0 + nu))


def series_springs(k1, k2):
    """Two half-contact springs in series (PFC's rule for unlike balls)."""
    return 1.0 / (1.0 / k1 + 1.0 / k2)
