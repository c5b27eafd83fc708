"""Virtual DSR: frequency sweep of a mastic cylinder between parallel plates.

The lower plate is fixed, the upper one rotates θ(t) = θ0·sin ωt about the axis; θ0 = γ0·h/R gives
the rim strain γ0 (constant over the sweep, checked against the linear range). The torque on both
plates is recorded at every step; |G*| = 2h/(πR⁴)·|T*|/θ0 and δ from a least-squares sinusoid fit
over the steady cycles (plus the peak-ratio and time-lag estimates).

Quasi-static honesty. Explicit DEM cannot run a 0.01 Hz test in real time, so the density is
scaled per frequency: ρ = |G*|·(π·r/(h·ω))², which places the loading frequency at r = ω/ω1 of the
specimen's first torsional mode ω1 = (π/h)·√(|G*|/ρ) (r = 0.2 by default). The inertia of a
specimen under this drive raises the top torque by (kh)²/3 and lowers the bottom one by (kh)²/6
(kh = π·r): the combination (T_top + 2·T_bottom)/3 cancels the first-order term, leaving
(π·r)⁴/180 ≈ 0.009 % at r = 0.2. Both the factor and the residual estimate are reported, and
``tests/dem3d`` shows the answer unchanged when r is halved.

Micro → macro. Contact coefficients = c·(macroscopic coefficient) with c = 2·d·β (shear) and
3·d·β (normal, ν = 0.5) on the simple-cubic lattice of spacing d (:mod:`rheology.contact`). β, the
lattice factor, is 1 in the bulk lattice of a square cross-section; the circular rim is a staircase
of lattice columns and the plates' glued layers add a boundary layer, so β is calibrated ONCE per specimen on one elastic run (:func:`calibrate_lattice`), then
every viscoelastic frequency is predicted with it, never fitted. Without calibration the analytic
factor β = (πR⁴/2)/J_d (J_d = d²·Σr² of the lattice columns) is used; its error (about 1 %, from
the plates' glued layers) shrinks as the particle count grows (``bench/dem3d.py --convergence``).

This module owns the test on one specimen (:class:`VirtualDSR`: calibrate the lattice factor once, run one
frequency, the scaling report); the shared oscillation is :func:`dem3d.oscillation.oscillate`.
"""
from __future__ import annotations

import numpy as np

from asphalt_dem.errors import InputError

from . import specimen as sp
from .contacts.linear import Linear
from .engine import Model3D
from .mastic import BITUMEN_DENSITY, DEFAULT_STRAIN, linear_range_strain
from .mastic_laws import mastic_laws
from .oscillation import oscillate
from .sinusoid import fit_sinusoid, peak_ratio, time_lag_phase


class VirtualDSR:
    """A DSR test on one specimen: calibrate once, then run frequencies."""

    def __init__(self, spec, mastic, law="burgers", omega_ratio=0.2, n_cycles=3, strain=DEFAULT_STRAIN,
                 safety=0.9, threads=None, local_density=True):
        self.spec, self.mastic, self.law = spec, mastic, law
        self.local_density = local_density
        self.density_weights = None
        self.omega_ratio, self.n_cycles, self.strain, self.safety = omega_ratio, n_cycles, strain, safety
        self.R = spec.size["diameter"] / 2.0
        self.h = spec.size["gap"]
        ctype, laws, self.type_names = mastic_laws(spec, mastic, 1.0, "burgers" if law == "compliance-linear" else law)
        self.model = Model3D(spec.pos, spec.rad, BITUMEN_DENSITY, spec.group, spec.ci, spec.cj, ctype,
                             laws, threads=threads)
        self.ctype = ctype
        self.n_rigid_clumps = 0
        if mastic.rigid_clumps and spec.grain is not None:
            # limestone grains of ≥ 2 sites move as rigid bodies; their internal bonds stay in the
            # contact list (the rigid motion leaves them unstrained and their forces cancel in
            # the clump's force and torque) so the contact arrays keep matching the specimen's
            cid = np.where(spec.phase == sp.LIMESTONE, spec.grain, -1)
            ids, cnt = np.unique(cid[cid >= 0], return_counts=True)
            cid[~np.isin(cid, ids[cnt > 1])] = -1
            self.model.set_clumps(cid)
            self.n_rigid_clumps = self.model.n_clumps
        # analytic lattice factor: the lattice's columns carry the torque with their discrete polar
        # moment J_d = d²·Σ r² instead of πR⁴/2 (exact for the bulk lattice; the plates' glued
        # layers leave a ~1 % residual that shrinks with the particle count)
        xy = spec.pos[spec.group == 1][:, :2]
        self.J_ratio = float(np.pi * self.R ** 4 / 2 / ((xy ** 2).sum() * spec.spacing ** 2))
        # (a random packing has no analytic factor: it must be calibrated)
        self.beta = self.beta_analytic = self.J_ratio if spec.kind == "dsr-sc" else 1.0
        self.calibration = None
        self.steps_total = 0

    def add_cylinder_wall(self, k_N_m):
        """Vignali et al.'s confining cylinder (§3.2.2: contact stiffness 10² N/m): a fixed frictionless
        wall just touching the outermost spheres (no preload), normal = tangential stiffness k. A bonded
        specimen under torsion barely presses it (reported: ``wall_max_force_N``)."""
        xy = np.hypot(self.spec.pos[:, 0], self.spec.pos[:, 1]) + self.spec.rad
        self.wall_radius = float(xy.max())
        self.wall = self.model.add_cylinder_wall(self.wall_radius, (0.0, 0.0, 0.0), (0.0, 0.0, 1.0), inside=True,
                                                 kn=float(k_N_m), ks=float(k_N_m), mu=0.0)
        self.wall_k = float(k_N_m)

    # ------------------------------------------------------------------ one frequency
    def _run(self, omega, G_est, laws):
        """One frequency with the contact laws ``laws`` (the shared oscillation of :mod:`dem3d.oscillation`):
        |G*| = 2h/(πR⁴)·|T*|/θ0 from the combined torque, plus the top-only, peak-ratio and time-lag readings."""
        m, h = self.model, self.h
        m.set_laws(laws)
        # local density scaling against a bitumen sphere (six contacts of the first law)
        kb = max(lw.instantaneous_stiffness(pn) for lw, pn, _ in laws[:1]) * 6.0
        theta0 = self.strain * h / self.R
        o = oscillate(m, omega, theta0, modulus=G_est, length=h, omega_ratio=self.omega_ratio,
                      n_cycles=self.n_cycles, safety=self.safety, axis=0,
                      start=lambda mm, rate: _start_twisting(mm, rate, h), kb=kb if self.local_density else None)
        w, free = o["weights"], m.group == 0
        self.density_weights = dict(mean=float(w[free].mean()), max=float(w.max()))
        self.steps_total += o["steps"]
        if getattr(self, "wall", None) is not None:
            self.wall_max_force = max(getattr(self, "wall_max_force", 0.0),
                                      float(np.abs(m.wall_load[:, self.wall, :3]).max()))
        tt, th, T, sel = o["t"], o["drive"], o["load"], o["sel"]
        ampt, pht = fit_sinusoid(tt[sel], -o["top"][sel], omega)
        k = 2.0 * h / (np.pi * self.R ** 4)
        return dict(G=k * o["amplitude"] / theta0, delta=np.degrees(o["phase"]), G_top=k * ampt / theta0,
                    delta_top=np.degrees(pht), G_peak=k * peak_ratio(tt, T, th, omega),
                    delta_lag=np.degrees(time_lag_phase(tt, T, th, omega)),
                    dt=o["dt"], steps=o["steps"], density=o["density"], t=tt, theta=th, torque=T)

    def calibrate_lattice(self, G_ref=1.0e6, omega=2 * np.pi):
        """β from ONE elastic run: contacts of an elastic bitumen G_ref; β = G_ref / G_measured."""
        d = self.spec.spacing
        kn = 3.0 * G_ref * d
        ks = 2.0 * G_ref * d
        laws = [(Linear, {"k": kn}, {"k": ks})] * len(self.model.laws)
        # an elastic specimen has no damping: if a local mode rings (a loosely bonded sphere of a
        # random packing), the fitted phase is not ~0; then the run is repeated further from
        # resonance (half the frequency ratio), at most three times, and the ratio used reported
        saved = self.omega_ratio
        tries = []
        try:
            while True:
                r = self._run(omega, G_ref, laws)
                tries.append((self.omega_ratio, float(r["delta"])))
                if abs(r["delta"]) < 0.05 or len(tries) > 3:
                    break
                self.omega_ratio /= 2
            used = self.omega_ratio
        finally:
            self.omega_ratio = saved
        self.beta = G_ref / r["G"]
        self.calibration = dict(G_ref_Pa=G_ref, G_measured_Pa=r["G"], lattice_factor_beta=self.beta,
                                phase_deg=r["delta"], steps=r["steps"], omega_ratio=used,
                                tries=[{"omega_ratio": a, "phase_deg": b} for a, b in tries])
        return self.beta

    def check_strain(self, f):
        omega = 2 * np.pi * f
        Ga = self.mastic.G_star(omega)
        limit = float(linear_range_strain(abs(Ga)))
        if not (0 < self.strain <= limit):
            raise InputError(f"strain amplitude {self.strain:g} outside the linear range (0, {limit:.3g}] "
                             f"at {f:g} Hz (SHRP: γ_L = 12 %·(|G*|/kPa)^−0.24)", field="--strain",
                             fix=f"use a strain amplitude ≤ {limit:.3g}, e.g. {DEFAULT_STRAIN}")
        return Ga

    def frequency(self, f):
        omega = 2 * np.pi * f
        Ga = self.check_strain(f)
        G_est = abs(Ga) * (1.0 - self.mastic.rubber_volume_fraction)
        ctype, laws, _ = mastic_laws(self.spec, self.mastic, self.beta, self.law, omega)
        r = self._run(omega, G_est, laws)
        r.update(frequency_Hz=f, analytic_G=abs(Ga), analytic_delta=float(np.degrees(np.angle(Ga))))
        return r

    def scaling(self, runs):
        r = self.omega_ratio
        return dict(
            method="density (mass) scaling per frequency: loading at omega/omega1 = r of the first torsional mode",
            omega_ratio=r, inertia_error_top_torque=(np.pi * r) ** 2 / 3,
            inertia_error_combined_estimator=(np.pi * r) ** 4 / 180,
            torque_estimator="(T_top + 2 T_bottom)/3",
            density_kg_m3={_key(x): x["density"] for x in runs},
            mass_scale={_key(x): x["density"] / BITUMEN_DENSITY for x in runs},
            dt_s={_key(x): x["dt"] for x in runs},
            steps={_key(x): x["steps"] for x in runs},
            n_cycles=self.n_cycles, strain_amplitude=self.strain,
            lattice_factor_beta=self.beta, lattice_factor_analytic=self.beta_analytic,
            calibration=self.calibration,
            contact_law=(f"gk:{self.mastic.n_kelvin} (the binder's kelvin:{self.mastic.n_kelvin})"
                         if self.mastic.extra_kelvin else self.law),
            filler_stiffness_cap=self.mastic.filler_cap,
            bitumen_filler_rule=self.mastic.bitumen_filler_rule,
            normal_equals_shear=self.mastic.normal_equals_shear,
            cylinder_wall=(None if getattr(self, "wall", None) is None else
                           {"k_N_m": self.wall_k, "radius_m": self.wall_radius, "friction": 0.0,
                            "wall_max_force_N": getattr(self, "wall_max_force", 0.0)}),
            local_density_scaling=self.local_density, density_weights_last=self.density_weights,
        )

def _key(x):
    return f"{x['frequency_Hz']:g}" + (f"@{x['temperature_C']:g}C" if "temperature_C" in x else "")

def _start_twisting(m, rate, h):
    """The drive's quasi-static velocity field at twist rate ``rate`` (rad/s at the top, gap ``h``): the
    sweep starts in steady motion, with no start-up shock wave; fixed plates (group 1) at rest."""
    z = m.pos[:, 2] / h
    m.vel[:, 0] = -rate * z * m.pos[:, 1]
    m.vel[:, 1] = rate * z * m.pos[:, 0]
    m.vel[m.group == 1] = 0.0
    m.omg[:, 2] = rate * z
    m.omg[m.group == 1] = 0.0
    if m.n_clumps:
        m.sync_clumps()
