"""The isotherms of a sweep and their model-free shifting onto one master curve (no model, no shift law).

:func:`model_free_shifts` shifts each isotherm onto its neighbour where their |G*| ranges overlap
(log ω at equal log|G*|, replicates averaged; across a gap the end slopes extrapolate) and chains the
pairwise shifts to the reference temperature.  It gives the initial shift factors of every fit (the
``tts`` effect, :mod:`rheology.effects.tts`, fits its WLF/Arrhenius constants to them) and the shifts of
the superposition check (:mod:`rheology.kk`); the final shifts are always fitted jointly with the model.
"""
from __future__ import annotations

import numpy as np


def isotherms(sweep):
    """{T: (log10 ω sorted, log10 |G*|, phase_deg)} with replicates averaged at equal frequency."""
    out = {}
    for T in np.unique(sweep.temperature_C):
        m = sweep.temperature_C == T
        lw = np.round(np.log10(sweep.omega[m]), 6)
        lg = np.log10(sweep.modulus_Pa[m])
        ph = sweep.phase_deg[m]
        u, inv = np.unique(lw, return_inverse=True)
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


__all__ = ["isotherms", "model_free_shifts"]
