"""The isotherms of a sweep, their model-free shifting onto one master curve, and the shift laws.

:func:`model_free_shifts` shifts each isotherm onto its neighbour where their |G*| ranges overlap
(log ω at equal log|G*|, replicates averaged; across a gap the end slopes extrapolate) and chains the
pairwise shifts to the reference temperature.  It gives the initial shift factors of every fit (the
``tts`` effect, :mod:`rheology.effects.tts`, fits its WLF/Arrhenius constants to them with
:func:`fit_law`) and the shifts of the superposition check (:mod:`rheology.kk`); the final shifts are
always fitted jointly with the model. :func:`wlf` is the project's one WLF law.
"""
from __future__ import annotations

import numpy as np
from scipy.optimize import least_squares

from asphalt_dem.replicates import frequency_groups

#: gas constant (J/(mol·K))
R = 8.314462618


def wlf(T, Tref, C1, C2):
    """log10 a_T of the WLF law (Williams, Landel & Ferry 1955): −C1 (T − Tref)/(C2 + T − Tref); the one
    WLF of the project (the ``tts`` effect, dsr's temperature sweep and diagnose's reduced frequency use it)."""
    dT = np.asarray(T, float) - Tref
    return -C1 * dT / (C2 + dT)


def arrhenius(T, Tref, Ea):
    """log10 a_T of the Arrhenius law: Ea/(R ln 10)·(1/T − 1/Tref), T in °C here, kelvin inside."""
    return Ea / (R * np.log(10.0)) * (1.0 / (np.asarray(T, float) + 273.15) - 1.0 / (Tref + 273.15))


def isotherms(sweep):
    """{T: (log10 ω sorted, log10 |G*|, phase_deg)} with replicates averaged at equal frequency."""
    out = {}
    for T in np.unique(sweep.temperature_C):
        m = sweep.temperature_C == T
        inv = frequency_groups(sweep.omega[m])  # replicates: asphalt_dem.replicates' frequency rule
        lg = np.log10(sweep.modulus_Pa[m])
        ph = sweep.phase_deg[m]
        u = np.bincount(inv, np.log10(sweep.omega[m])) / np.bincount(inv)
        g = np.bincount(inv, lg) / np.bincount(inv)
        p = np.bincount(inv, ph) / np.bincount(inv)
        out[float(T)] = (u, g, p)
    return out


def _pair_shift(c1, c2):
    """log10 a(T2) − log10 a(T1) for isotherms c1 (colder) and c2 (warmer)."""
    w1, g1, _ = c1
    w2, g2, _ = c2
    # log ω as a function of log|G*| needs increasing |G*|: sort by modulus
    o1, o2 = np.argsort(g1), np.argsort(g2)
    lo, hi = max(g1.min(), g2.min()), min(g1.max(), g2.max())
    if hi > lo:
        gg = np.linspace(lo, hi, 20)
        return float(np.mean(np.interp(gg, g1[o1], w1[o1]) - np.interp(gg, g2[o2], w2[o2])))
    # no overlap: extrapolate the colder curve's low end with its end slope
    k = min(3, len(w1) - 1)
    m = (g1[k] - g1[0]) / (w1[k] - w1[0]) if k > 0 and w1[k] != w1[0] else 0.5
    m = min(max(m, 0.05), 1.0)
    j = int(np.argmax(g2))
    w1_at = w1[0] + (g2[j] - g1[0]) / m
    return float(w1_at - w2[j])


def model_free_shifts(sweep, tref_C):
    """{T: log10 a_T} for every data temperature, 0 at ``tref_C`` (interpolated if not a data T)."""
    iso = isotherms(sweep)
    T = sorted(iso)
    la = [0.0]
    for a, b in zip(T[:-1], T[1:]):
        la.append(la[-1] + _pair_shift(iso[a], iso[b]))
    la = np.array(la)
    la -= np.interp(tref_C, T, la)
    return dict(zip(T, la.tolist()))


def fit_law(law, T, la, tref, params):
    """Initial constants of a shift law fitted to model-free shifts (dict of natural values)."""
    T, la = np.asarray(T, float), np.asarray(la, float)
    if law == "arrhenius":
        x = 1.0 / (T + 273.15) - 1.0 / (tref + 273.15)
        ea = float(np.sum(x * la) / max(np.sum(x * x), 1e-30)) * R * np.log(10.0)
        p = params[0]
        return {p.name: float(np.clip(ea, p.lo * 1.01, p.hi * 0.99))}
    p1, p2 = params
    best = None
    for c2 in (50.0, 92.0, 150.0, 300.0):
        c2 = max(c2, p2.lo + 5.0)
        x0 = np.log([19.0, c2 - p2.lo + 1.0])

        def res(x):
            return wlf(T, tref, np.exp(x[0]), p2.lo + np.exp(x[1])) - la

        r = least_squares(res, x0, method="lm")
        if best is None or r.cost < best.cost:
            best = r
    c1, c2 = float(np.exp(best.x[0])), float(p2.lo + np.exp(best.x[1]))
    c1 = float(np.clip(c1, p1.lo * 1.01, p1.hi * 0.99))
    c2 = float(np.clip(c2, p2.lo + 0.5, p2.hi * 0.99))  # initial value only (the fit is not clipped)
    return {p1.name: c1, p2.name: c2}


__all__ = ["isotherms", "model_free_shifts", "fit_law", "wlf", "arrhenius"]
