"""Time-dependent contact stiffness: the readings of "t, the loading time" in Lin et al. Eqs. 3.3–3.4 /
Vignali et al. Eqs. 11–12 (the bitumen contacts as springs of stiffness 1/J(t)), their closed forms, and a
DSR sweep under one reading (:func:`loading_time_sweep`), beside the embedded Burgers law of :mod:`dem3d.dsr`."""
from __future__ import annotations

import time

import numpy as np

from asphalt_dem.errors import InputError
from rheology import contact as rc
from rheology.models.burgers import burgers_creep

from .contacts.burgers import Burgers
from .dsr_specimen import build_specimen
from .mastic import DEFAULT_STRAIN, Mastic
from .mastic_laws import mastic_laws
from .oscillation import check_frequencies, scaled_density, set_scaled_density
from .sinusoid import fit_sinusoid
from .virtual_dsr import VirtualDSR, _start_twisting

#: the readings of "t, the loading time" in Lin et al. Eqs. 3.3–3.4 / Vignali et al. Eqs. 11–12 that
#: the papers' text allows, plus the project's earlier one:
#: "1/omega" — t = 1/ω (the project's earlier reading, the usual time–frequency conversion);
#: "period"  — t = 1/f, the cycle period (Vignali's Eqs. 9 and 26 call the period of one cycle the
#:             "loading time t"); a constant stiffness per frequency, so no phase lag;
#: "running" — t = the time since loading began (Lin: the stiffness "converted into a function of
#:             time"), the contact stiffness k(t) = 1/J(t) updated as the test runs and applied to
#:             the force increments (PFC's incremental linear contact: dF = k(t)·du)
LOADING_TIME_READINGS = ("1/omega", "period", "running")


def burgers_J(params, t):
    """Macroscopic Burgers creep compliance J(t) = 1/Km + t/Cm + (1 − e^{−t/τ})/Kk, τ = Ck/Kk
    (Lin Eq. 3.3 with its misprinted "τ/C_mn" read t/C_mn; Vignali Eqs. 11–14), 1/Pa."""
    p = rc.burgers_macro(params)
    return burgers_creep(t, p["Km_Pa"], p["Cm_Pa_s"], p["Kk_Pa"], p["Ck_Pa_s"])


def loading_time(reading, omega):
    """The constant loading time (s) of a reading at ω (rad/s); "running" has none (None)."""
    if reading == "1/omega":
        return 1.0 / omega
    if reading == "period":
        return 2 * np.pi / omega
    if reading == "running":
        return None
    raise InputError(f"unknown loading-time reading {reading!r}", field="loading_time",
                     fix=f"use one of {', '.join(LOADING_TIME_READINGS)}")


def running_stiffness_response(params, omega, t, theta0=1.0, n_sub=64):
    """The 1-D closed form of the "running" reading: a spring whose stiffness is G(s) = 1/J(s) driven
    incrementally by γ(s) = γ0 sin ωs gives τ(t) = ∫₀ᵗ G(s) dγ(s) (quadrature on a fine grid), the
    torque history a lattice of such contacts produces (every contact's stiffness scales alike, so
    the quasi-static displacement field is the drive's at every instant). Returns τ at ``t``."""
    t = np.asarray(t, float)
    s = np.linspace(0.0, t.max(), max(len(t), 2) * n_sub)
    G = 1.0 / burgers_J(params, s)
    dg = theta0 * omega * np.cos(omega * s)
    f = G * dg
    cum = np.concatenate([[0.0], np.cumsum(0.5 * (f[1:] + f[:-1]) * np.diff(s))])
    return np.interp(t, s, cum)


def _compliance_laws(laws, t_load):
    """The law table with every viscoelastic (Burgers) contact as ``compliance-linear`` at t_load."""
    from .contacts.compliance import ComplianceLinear

    out = []
    for lw, pn, ps in laws:
        if lw is Burgers:
            out.append((ComplianceLinear, {**pn, "t_load": t_load}, {**ps, "t_load": t_load}))
        else:
            out.append((lw, pn, ps))
    return out


def run_running(test, omega, base_laws, burgers, chunks_per_cycle=48):
    """One frequency with the "running" loading time: the bitumen contacts' stiffness 1/J(t) follows
    the test's clock, updated every 1/``chunks_per_cycle`` of a cycle (at the chunk's middle time),
    the force increments taken with it. The density places the LAST (softest) state at ω/ω1 = r, so
    the stiff start is further from resonance; Δt from the stiffest (first) state."""
    m, h = test.model, test.h
    period = 2 * np.pi / omega
    t_end = period * test.n_cycles
    G_end = 1.0 / float(burgers_J(burgers, t_end))
    laws0 = _compliance_laws(base_laws, 0.0 + 1e-300)
    m.set_laws(laws0)
    rho = scaled_density(G_end, omega, h, test.omega_ratio)
    kb = max(lw.instantaneous_stiffness(pn) for lw, pn, _ in laws0[:1]) * 6.0
    set_scaled_density(m, rho, kb if test.local_density else None)
    per_cycle = m.set_dt_per_period(period, test.safety)
    per_cycle = int(np.ceil(per_cycle / chunks_per_cycle)) * chunks_per_cycle
    m.set_dt(period / per_cycle)
    dt = m.dt
    m.reset_state()
    theta0 = test.strain * h / test.R
    nsteps = per_cycle * test.n_cycles
    t = np.arange(nsteps + 1) * dt
    wave = theta0 * np.sin(omega * t)
    _start_twisting(m, theta0 * omega, h)
    step = per_cycle // chunks_per_cycle
    tops, bots = [], []
    for a in range(0, nsteps, step):
        m.set_laws(_compliance_laws(base_laws, (a + 0.5 * step) * dt))
        m.set_dt(dt)
        top, bot = m.run(wave[a:a + step + 1], 0)
        tops.append(top)
        bots.append(bot)
    top, bot = np.concatenate(tops), np.concatenate(bots)
    test.steps_total += nsteps
    tt = t[:-1]
    T = (-top + 2.0 * bot) / 3.0
    sel = tt >= period * max(test.n_cycles - 2, 0)
    amp, ph = fit_sinusoid(tt[sel], T[sel], omega)
    k = 2.0 * h / (np.pi * test.R ** 4)
    return dict(G=k * amp / theta0, delta=np.degrees(ph), dt=dt, steps=nsteps, density=rho, t=tt, torque=T)


def loading_time_sweep(params, frequencies, reading, particle=0.5e-3, diameter=6e-3, gap=2e-3, omega_ratio=0.2,
                       n_cycles=3, strain=DEFAULT_STRAIN, chunks_per_cycle=48, calibrate=True, seed=0):
    """A DSR sweep whose bitumen contacts are linear springs of stiffness 1/J(t) (Lin Eqs. 3.3–3.4,
    Vignali Eqs. 11–12) under one reading of t (:data:`LOADING_TIME_READINGS`); a Burgers binder
    only. Returns {points: [{frequency_Hz, G_star_Pa, phase_deg}], analytic (Eq. 23), closed_form
    (what the reading itself predicts: 1/J(t_load) and 0°, or the running-time quadrature fitted like
    the DEM), reading, n_particles, steps, wall_s}."""
    t0 = time.perf_counter()
    freqs = check_frequencies(frequencies)
    loading_time(reading, 1.0)  # the reading's name checked first
    mastic = params if isinstance(params, Mastic) else Mastic.from_params(params)
    if mastic.extra_kelvin or mastic.network_G_Pa or mastic.bitumen_filler_rule == "parallel":
        raise InputError("the loading-time readings need a Burgers binder (no kelvin:N, Ge_Pa or parallel rule)",
                         field="loading_time", fix="give Km_Pa, Cm_Pa_s, Kk_Pa, Ck_Pa_s")
    spec = build_specimen(diameter, gap, particle, mastic, seed=seed)
    test = VirtualDSR(spec, mastic, law="burgers", omega_ratio=omega_ratio, n_cycles=n_cycles, strain=strain)
    if calibrate:
        test.calibrate_lattice()
    points, closed = [], []
    for f in freqs:
        omega = 2 * np.pi * float(f)
        test.check_strain(float(f))
        _, base, _ = mastic_laws(spec, mastic, test.beta, "burgers")
        T = 2 * np.pi / omega
        t_load = loading_time(reading, omega)
        if t_load is not None:
            r = test._run(omega, 1.0 / float(burgers_J(mastic.burgers, t_load)), _compliance_laws(base, t_load))
            cf = (1.0 / float(burgers_J(mastic.burgers, t_load)), 0.0)
        else:
            r = run_running(test, omega, base, mastic.burgers, chunks_per_cycle)
            tt = r["t"]
            tau = running_stiffness_response(mastic.burgers, omega, tt)
            sel = tt >= T * (n_cycles - 2 if n_cycles > 2 else 0)
            amp, ph = fit_sinusoid(tt[sel], tau[sel], omega)
            cf = (amp, float(np.degrees(ph)))
        points.append({"frequency_Hz": float(f), "G_star_Pa": r["G"], "phase_deg": r["delta"],
                       "steps": r["steps"]})
        closed.append({"frequency_Hz": float(f), "G_star_Pa": cf[0], "phase_deg": cf[1]})
    ana = [{"frequency_Hz": float(f), "G_star_Pa": float(abs(mastic.G_star(2 * np.pi * f))),
            "phase_deg": float(np.degrees(np.angle(mastic.G_star(2 * np.pi * f))))} for f in freqs]
    return {"reading": reading, "points": points, "closed_form": closed, "analytic": ana,
            "n_particles": int(spec.n), "steps": test.steps_total, "lattice_factor_beta": test.beta,
            "wall_s": time.perf_counter() - t0}
