"""The oscillation test both virtual tests are: drive one boundary sinusoidally, read the load, fit a sinusoid.

The DSR (:mod:`dem3d.virtual_dsr`, torsion of a cylinder: axis 0 of the plate loads, the twist) and the
dynamic-modulus test (:mod:`dem3d.dynmod`, tension–compression of a prism: axis 1, the axial force) differ
only in the drive's amplitude and start field and in how a load becomes a modulus; what they share is here:

* density (mass) scaling per frequency: ρ = M·(π·r/(L·ω))² puts the loading frequency at r = ω/ω1 of the
  specimen's first mode (ω1 = (π/L)·√(M/ρ), M the expected modulus, L the loaded length);
* local density scaling: a particle whose contacts are stiffer than the reference ``kb`` gets
  proportionally more mass (weights max(1, Σk/kb)) so it does not shrink the step; the mean over the free
  particles stays ρ;
* the step from the stiffest contacts (``safety``), ``n_cycles`` whole cycles, the run from a given
  start field (no start-up shock);
* the combined estimator (load_top + 2·load_bottom)/3, which cancels the first-order inertia term
  ((π r)²/3 on the top load alone), and the least-squares sinusoid over the last two cycles.
"""
from __future__ import annotations

import numpy as np

from asphalt_dem.errors import InputError

from .sinusoid import fit_sinusoid


def check_frequencies(freqs, field="--frequencies-hz"):
    """Frequencies (Hz) as a float array; positive and finite, or an InputError naming ``field``."""
    f = np.atleast_1d(np.asarray(freqs, float))
    if f.size == 0 or np.any(~np.isfinite(f)) or np.any(f <= 0):
        bad = [x for x in f if not (np.isfinite(x) and x > 0)]
        raise InputError(f"frequencies must be positive, got {bad[0] if bad else 'none'}",
                         field=field, fix="give positive frequencies in Hz, e.g. 0.01,0.1,1,10")
    return f


def scaled_density(modulus, omega, length, omega_ratio):
    """ρ placing ω at ``omega_ratio`` of the first mode of a specimen of ``length`` and ``modulus``."""
    return modulus * (np.pi * omega_ratio / (length * omega)) ** 2


def set_scaled_density(model, rho, kb=None):
    """Particle densities with mean ρ over the free particles, weighted max(1, Σk/kb) (``kb`` None: all 1);
    returns the weights."""
    w = np.maximum(1.0, model.stiffness_sum() / kb) if kb is not None else np.ones(model.n_particles)
    free = model.group == 0
    model.set_density(rho / w[free].mean() * w)
    return w


def oscillate(model, omega, amplitude, *, modulus, length, omega_ratio, n_cycles, safety, axis, start, kb=None):
    """One frequency: density scaling, step, ``n_cycles`` cycles of drive ``amplitude``·sin ωt on load
    ``axis`` from the start field ``start(model, peak_rate)``. Returns dict: t, drive, top, bottom (the
    plate loads per step), load (combined), sel (the fitted cycles), amplitude and phase (rad) of the
    combined load, dt, steps, density ρ, weights."""
    rho = scaled_density(modulus, omega, length, omega_ratio)
    w = set_scaled_density(model, rho, kb)
    period = 2 * np.pi / omega
    per_cycle = model.set_dt_per_period(period, safety)
    dt = model.dt
    model.reset_state()
    nsteps = per_cycle * n_cycles
    t = np.arange(nsteps + 1) * dt
    wave = amplitude * np.sin(omega * t)
    start(model, amplitude * omega)
    top, bot = model.run(wave, axis)
    tt = t[:-1]
    load = (-top + 2.0 * bot) / 3.0  # drive load = −(load on the driven plate); the fixed one transmits +
    sel = tt >= period * max(n_cycles - 2, 0)
    amp, ph = fit_sinusoid(tt[sel], load[sel], omega)
    return dict(t=tt, drive=wave[:-1], top=top, bottom=bot, load=load, sel=sel, amplitude=amp, phase=ph,
                dt=dt, steps=nsteps, density=rho, weights=w)
