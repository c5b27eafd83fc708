"""Sinusoid estimates of amplitude ratio and phase lag from sampled signals (what both virtual tests read
their modulus and phase with).

Three estimates, as the DSR literature uses them: a least-squares fit of offset + linear + quadratic
drift + sine + cosine over whole steady cycles (the reported one; the drift terms absorb the slowly
decaying start-up transient of a viscoelastic specimen), the peak ratio (half peak-to-peak of the
last cycle) and the time lag between the peaks of the last cycle.
"""
from __future__ import annotations

import numpy as np


def fit_sinusoid(t, y, omega, drift=2):
    """y ≈ poly(t, drift) + a·sin ωt + b·cos ωt; returns (amplitude, phase rad) of a·sin + b·cos
    written as amp·sin(ωt + phase)."""
    t = np.asarray(t, float)
    y = np.asarray(y, float)
    tc = (t - t.mean()) / max(np.ptp(t), 1e-300)
    cols = [tc ** k for k in range(drift + 1)] + [np.sin(omega * t), np.cos(omega * t)]
    A = np.stack(cols, axis=1)
    scale = np.abs(A).max(axis=0)
    coef, *_ = np.linalg.lstsq(A / scale, y, rcond=None)
    coef = coef / scale
    a, b = coef[-2], coef[-1]
    return float(np.hypot(a, b)), float(np.arctan2(b, a))


def peak_ratio(t, y, x, omega):
    """Half peak-to-peak of y over that of x in the last full cycle."""
    sel = _last_cycle(t, omega)
    return float(np.ptp(y[sel]) / np.ptp(x[sel]))


def time_lag_phase(t, y, x, omega):
    """Phase (rad) by which y leads x, from the time between their maxima in the last cycle (each
    maximum placed between samples by a parabola through the largest sample and its neighbours;
    the bare argmax had a resolution of one sample, 2.25° at 160 samples per cycle)."""
    t = np.asarray(t, float)
    idx = np.flatnonzero(_last_cycle(t, omega))
    lag = _peak_time(t, np.asarray(x, float), idx) - _peak_time(t, np.asarray(y, float), idx)
    return float(np.mod(omega * lag + np.pi, 2 * np.pi) - np.pi)


def _peak_time(t, y, idx):
    """Time of the maximum of y over the samples idx, refined by a parabola through the largest
    sample and its two neighbours (taken outside idx where the maximum sits on its edge)."""
    k = int(idx[np.argmax(y[idx])])
    if 0 < k < len(y) - 1:
        den = y[k - 1] - 2.0 * y[k] + y[k + 1]
        if den < 0:
            off = 0.5 * (y[k - 1] - y[k + 1]) / den
            return float(t[k] + off * 0.5 * (t[k + 1] - t[k - 1]))
    return float(t[k])


def _last_cycle(t, omega):
    T = 2 * np.pi / omega
    return t >= t[-1] - T
