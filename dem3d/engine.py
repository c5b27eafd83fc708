"""The 3D DEM's front end: :class:`Model3D` owns a model's arrays (spheres, bonded contacts and their
state, the contact-law table, plates, walls, body force, rigid clumps), sets its time step and runs
it through the one driver. The numerics live beside it:

* :mod:`dem3d.kernels` — the contact update (every linear law through :mod:`rheology.discrete`'s
  recurrence), particle integration, the cell list (:func:`find_pairs`);
* :mod:`dem3d.drivers` — the time loop (wave-driven or torque-driven top plate) and plate kernels;
* :mod:`dem3d.walls` — cylindrical walls and the body force; :mod:`dem3d.clumps` — rigid clumps;
* :mod:`dem3d.contacts` — the contact laws (coefficients, rows, closed forms), registered by name.

The array layout is documented in :mod:`dem3d.kernels`; ``fn``, ``fs``, ``ukn`` and ``uks`` are views
of the one contact-state array ``st`` (one row per state component, one column per contact).
:class:`Model3D` keeps its contacts sorted by type (stably; ``contact_order`` maps them back to the
order they were given in), so the kernel's blocks of one type are full.
"""
from __future__ import annotations

import math

import numba
import numpy as np

from rheology import discrete

from . import clumps as _clumps
from .drivers import AXIAL, ROTATE, TORQUE, run_steps
from .kernels import STATE_COLS, contact_forces, find_pairs, integrate  # noqa: F401 (re-exported)
from .walls import WALL_NPAR, wall_row

__all__ = ["Model3D", "find_pairs", "contact_forces", "integrate", "WALL_NPAR", "ROTATE", "AXIAL", "TORQUE"]


class Model3D:
    """Particles, contacts and their state; :meth:`run` advances it under a plate drive.

    Parameters
    ----------
    pos, rad : (N, 3), (N,) arrays, m
    density : (N,) kg/m³ (already mass-scaled by the caller, which reports the factor)
    group : (N,) int, 0 free, 1 bottom plate (fixed), 2 top plate (driven)
    ci, cj, ctype : (M,) contact particle indices and type rows; the model keeps them sorted by type
        (``contact_order``: model contact k is the given contact ``contact_order[k]``)
    laws : list of (law_class, params_normal, params_shear), one per contact type
    threads : thread chunks of the kernels (default 1)
    """

    def __init__(self, pos, rad, density, group, ci, cj, ctype, laws, threads=None):
        self.pos = np.ascontiguousarray(pos, dtype=np.float64).copy()
        self.pos_ref = self.pos.copy()
        self.rad = np.ascontiguousarray(rad, dtype=np.float64)
        self.group = np.asarray(group, dtype=np.int64)
        n = len(self.rad)
        self.mass = np.asarray(density, float) * 4.0 / 3.0 * np.pi * self.rad ** 3
        self.inertia = 0.4 * self.mass * self.rad ** 2
        free = self.group == 0
        self.invm = np.where(free, 1.0 / self.mass, 0.0)
        self.invI = np.where(free, 1.0 / self.inertia, 0.0)
        self.vel = np.zeros((n, 3))
        self.omg = np.zeros((n, 3))
        ctype = np.asarray(ctype, dtype=np.int64)
        #: model contact k is given contact contact_order[k] (a stable sort by type)
        self.contact_order = np.argsort(ctype, kind="stable")
        self.ci = np.ascontiguousarray(np.asarray(ci, dtype=np.int64)[self.contact_order])
        self.cj = np.ascontiguousarray(np.asarray(cj, dtype=np.int64)[self.contact_order])
        self.ctype = np.ascontiguousarray(ctype[self.contact_order])
        #: the contact point's share of the centre distance on i's side, r_i/(r_i + r_j)
        self.lever = np.ascontiguousarray(self.rad[self.ci] / (self.rad[self.ci] + self.rad[self.cj]))
        self._alloc_state(0)
        self.set_laws(laws)
        # one thread unless asked: a parallel region per step costs more than it saves on small
        # models, and a busy second core makes two threads slower (bench/dem3d.py measures both)
        if threads is None:
            threads = 1
        self.nchunk = max(1, min(int(threads), numba.config.NUMBA_NUM_THREADS))
        self.buf = np.zeros((self.nchunk, n, 6))
        self.top_idx = np.flatnonzero(self.group == 2).astype(np.int64)
        self.bot_idx = np.flatnonzero(self.group == 1).astype(np.int64)
        self.t = 0.0
        self.dt = None
        self.coef = None
        #: cylindrical walls (rows of WALL_NPAR), their tangential contact state, a body force
        self.wpar = np.zeros((0, WALL_NPAR))
        self.wpar_ref = self.wpar.copy()
        self.wfs = np.zeros((0, n, 3))
        self.gravity = np.zeros(3)
        #: per-step force (3) and torque about the axis point (3) on each wall, last run
        self.wall_load = np.zeros((0, 0, 6))
        self.set_clumps(None)

    # ------------------------------------------------------------ contact state and laws
    def _alloc_state(self, n_states):
        """The contact state ``st`` (4·(1 + n_states), M), keeping what fits of the old one."""
        old = getattr(self, "st", None)
        self.st = np.zeros((STATE_COLS * (1 + n_states), len(self.ci)))
        if old is not None:
            w = min(old.shape[0], self.st.shape[0])
            self.st[:w] = old[:w]
        self.n_states = n_states
        #: views, one row per contact: normal force (tension +, N), shear force (M, 3), internal
        #: states (normal (M, S); shear, one (M, S) view per component)
        self.fn = self.st[0]
        self.fs = self.st[1:4].T
        self.ukn = self.st[4::4].T
        self.uks = [self.st[5::4].T, self.st[6::4].T, self.st[7::4].T]

    @property
    def fbuf(self):
        return self.buf[..., :3]

    @property
    def mbuf(self):
        return self.buf[..., 3:]

    @staticmethod
    def _check_laws(laws):
        """Coefficient ranges checked once at setup, naming the law, direction and coefficient."""
        for t, (lw, pn, ps) in enumerate(laws):
            lw.check(pn, where=f"contact type {t} ({lw.name}) normal")
            lw.check(ps, where=f"contact type {t} ({lw.name}) shear")

    def set_laws(self, laws):
        """Replace the law table; call :meth:`set_dt` after. The contact state grows if a law
        needs more internal states than it holds."""
        self._check_laws(laws)
        self.laws = laws
        #: registry id of each type's law (dem3d.contacts.LAWS order)
        self.law = np.array([lw.law_id for lw, _, _ in laws], dtype=np.int64)
        need = max([max(lw.n_states(pn), lw.n_states(ps)) for lw, pn, ps in laws] + [0])
        if need > self.n_states:
            self._alloc_state(need)
        self.coef = None

    def set_dt(self, dt):
        self.dt = float(dt)
        self.coef = np.zeros((len(self.laws), 2, discrete.ROW))
        for t, (lw, pn, ps) in enumerate(self.laws):
            self.coef[t, 0] = lw.kernel_row(pn, self.dt)
            self.coef[t, 1] = lw.kernel_row(ps, self.dt)
            # the kernel takes the state count from the normal row; unused states have zero rows
            self.coef[t, :, 0] = max(self.coef[t, 0, 0], self.coef[t, 1, 0])

    # ------------------------------------------------------------ rigid clumps
    def set_clumps(self, clump_id):
        """Make groups of free spheres rigid bodies: ``clump_id`` (N) int, −1 for a lone sphere
        (None: no clumps). A clump's mass, centre and principal inertia tensor come from its
        members' (current) masses and reference positions; its members move with it only
        (their own ``invm``/``invI`` are set to zero). Bonds between members of one clump should
        be left out (they carry nothing). Call :meth:`sync_clumps` after giving velocities."""
        self.clump_id = (-np.ones(self.n_particles, np.int64) if clump_id is None
                         else np.asarray(clump_id, np.int64).copy())
        ids = np.unique(self.clump_id[self.clump_id >= 0])
        if np.any(self.group[self.clump_id >= 0] != 0):
            raise ValueError("clump members must be free particles (group 0)")
        self._clump_ids = ids
        order = np.argsort(self.clump_id, kind="stable")
        order = order[self.clump_id[order] >= 0]
        counts = np.array([np.count_nonzero(self.clump_id == c) for c in ids], np.int64)
        self.cl_mem = np.ascontiguousarray(order.astype(np.int64))
        self.cl_start = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
        self._clump_mass_properties()

    @property
    def n_clumps(self):
        return len(self.cl_invM)

    def _clump_mass_properties(self):
        (self.cl_invM, self.cl_I, self.cl_X, self.cl_Q,
         self.cl_body) = _clumps.mass_properties(self.mass, self.rad, self.pos_ref, self.cl_mem, self.cl_start)
        self.cl_X_ref = self.cl_X.copy()
        self.cl_Q_ref = self.cl_Q.copy()
        self.cl_V = np.zeros((self.n_clumps, 3))
        self.cl_L = np.zeros((self.n_clumps, 3))
        if len(self.cl_mem):
            self.invm[self.cl_mem] = 0.0
            self.invI[self.cl_mem] = 0.0

    def sync_clumps(self):
        """Clump velocity and angular momentum from the members' current ``vel``/``omg``
        (momentum-weighted), and the members' velocities set to the rigid field."""
        _clumps.sync(self.mass, self.rad, self.pos, self.vel, self.omg, self.cl_mem, self.cl_start,
                     self.cl_invM, self.cl_I, self.cl_X, self.cl_Q, self.cl_V, self.cl_L)

    def clump_kinetic_energy(self):
        """Translational + rotational kinetic energy of every clump (J), from V and L."""
        return _clumps.kinetic_energy(self.cl_invM, self.cl_I, self.cl_Q, self.cl_V, self.cl_L)

    # ------------------------------------------------------------ walls
    def add_cylinder_wall(self, radius, axis_point=(0.0, 0.0, 0.0), axis=(0.0, 0.0, 1.0), inside=True,
                          velocity=(0.0, 0.0, 0.0), omega=0.0, kn=0.0, ks=0.0, mu=0.0):
        """A rigid cylindrical wall of ``radius`` (m) about the line through ``axis_point`` along
        ``axis``; ``inside``: the spheres are inside it (a drum / confining ring), else outside a
        core. It translates at ``velocity`` (m/s) and turns at ``omega`` (rad/s) about its axis;
        contacts: normal spring ``kn`` (N/m), tangential spring ``ks`` with Coulomb friction ``mu``.
        Returns the wall's index (``wall_load[:, index]``; ``wpar[index]`` its current state)."""
        row = wall_row(radius, axis_point, axis, inside, velocity, omega, kn, ks, mu)
        self.wpar = np.ascontiguousarray(np.vstack([self.wpar, row]))
        self.wpar_ref = self.wpar.copy()
        self.wfs = np.zeros((len(self.wpar), self.n_particles, 3))
        return len(self.wpar) - 1

    # ------------------------------------------------------------ masses and time step
    def set_density(self, density):
        """Set (mass-scaled) densities, kg/m³, scalar or per particle."""
        rho = np.broadcast_to(np.asarray(density, float), self.rad.shape)
        self.mass = rho * 4.0 / 3.0 * np.pi * self.rad ** 3
        self.inertia = 0.4 * self.mass * self.rad ** 2
        free = self.group == 0
        self.invm = np.where(free, 1.0 / self.mass, 0.0)
        self.invI = np.where(free, 1.0 / self.inertia, 0.0)
        if hasattr(self, "cl_mem") and len(self.cl_mem):
            self._clump_mass_properties()  # (resets the clumps to the reference configuration)

    @property
    def n_particles(self):
        return len(self.rad)

    @property
    def n_contacts(self):
        return len(self.ci)

    def stiffness_sum(self):
        """Σ of the largest instantaneous contact stiffness over each particle's contacts (N/m)."""
        kmax = np.array([max(lw.instantaneous_stiffness(pn), lw.instantaneous_stiffness(ps))
                         for lw, pn, ps in self.laws])
        kc = kmax[self.ctype]
        ksum = np.zeros(self.n_particles)
        np.add.at(ksum, self.ci, kc)
        np.add.at(ksum, self.cj, kc)
        return ksum

    def critical_dt(self):
        """Stable step from a Gershgorin bound on the mass-normalised stiffness of each particle.

        With sphere inertia I = 0.4 m r², each contact adds at most 8.2·k/m to the largest
        eigenvalue of the rows it touches (translation, rotation and their coupling), k the
        contact's largest instantaneous stiffness; Δt_crit = 2/√λmax.
        """
        ksum = self.stiffness_sum()
        for w in range(len(self.wpar)):  # a wall contact: one more spring on every sphere
            ksum = ksum + max(self.wpar[w, 12], self.wpar[w, 13])
        lam = 8.2 * ksum / self.mass
        return 2.0 / math.sqrt(lam[self.group == 0].max())

    def set_dt_per_period(self, period, safety):
        """Δt = period / n with n the fewest whole steps per period at most ``safety``·Δt_crit; returns n."""
        n = int(np.ceil(period / (safety * self.critical_dt())))
        self.set_dt(period / n)
        return n

    def reset_state(self):
        """Back to the reference configuration at rest, contact forces and history zero."""
        self.pos[:] = self.pos_ref
        self.vel[:] = 0.0
        self.omg[:] = 0.0
        self.st[:] = 0.0
        self.wpar[:] = self.wpar_ref
        self.wfs[:] = 0.0
        self.cl_X[:] = self.cl_X_ref
        self.cl_Q[:] = self.cl_Q_ref
        self.cl_V[:] = 0.0
        self.cl_L[:] = 0.0
        self.t = 0.0

    # ------------------------------------------------------------ running
    def _drive(self, mode, nsteps, wave, torque, I_plate, state, rec_a, rec_b):
        if self.coef is None:
            raise RuntimeError("set_dt (or set_dt_per_period) after set_laws, before running")
        self.wall_load = np.zeros((nsteps, len(self.wpar), 6))
        grav = np.asarray(self.gravity, float)
        # the body force's mass per particle is only read when there is a body force
        bodym = np.where(self.group == 0, self.mass, 0.0) if np.any(grav != 0.0) else np.zeros(0)
        parts = (self.pos, self.vel, self.omg, self.rad, self.invm, self.invI, self.buf)
        cont = (self.ci, self.cj, self.lever, self.ctype, self.coef, self.st)
        walls = (self.wpar, self.wfs, self.wall_load)
        clumps = (self.cl_start, self.cl_mem, self.cl_body, self.cl_invM, self.cl_I, self.cl_X, self.cl_V,
                  self.cl_Q, self.cl_L)
        drive = (int(mode), self.top_idx, np.ascontiguousarray(self.pos_ref[self.top_idx]), self.bot_idx,
                 wave, torque, float(I_plate), state)
        before = numba.get_num_threads()
        numba.set_num_threads(self.nchunk)
        try:
            run_steps(parts, cont, walls, (grav, bodym), clumps, drive, self.dt, nsteps, rec_a, rec_b)
        finally:
            numba.set_num_threads(before)
        self.t += nsteps * self.dt

    def run(self, wave, mode):
        """Advance len(wave)−1 steps with the top plate at ``wave[s]`` (angle in rad for mode 0,
        z offset in m for mode 1) at t + s·dt. Returns (load on top, load on bottom) per step."""
        wave = np.ascontiguousarray(wave, dtype=np.float64)
        nsteps = len(wave) - 1
        rec_top = np.zeros(nsteps)
        rec_bot = np.zeros(nsteps)
        self._drive(mode, nsteps, wave, np.zeros(0), 1.0, np.zeros(2), rec_top, rec_bot)
        return rec_top, rec_bot

    def run_free(self, nsteps):
        """Advance ``nsteps`` steps with the plates (if any) held where they are."""
        return self.run(np.zeros(int(nsteps) + 1), AXIAL)

    def run_torque(self, torque, I_plate, state):
        """Advance len(torque) steps with the top plate a rigid body (moment of inertia ``I_plate``)
        turning about z under the applied torque (N·m); ``state`` = [θ, θ̇] in/out. Returns
        (θ, the specimen's torque on the plate) per step."""
        torque = np.ascontiguousarray(torque, dtype=np.float64)
        n = len(torque)
        th = np.zeros(n)
        load = np.zeros(n)
        self._drive(TORQUE, n, np.zeros(1), torque, I_plate, state, th, load)
        return th, load

    def contact_force_magnitude(self):
        return np.sqrt(self.fn ** 2 + (self.fs ** 2).sum(axis=1))

    # ------------------------------------------------------------ checkpoint
    def checkpoint(self):
        """Every array that defines the state (np.savez-able): restart bit for bit. ``st`` is saved
        one row per contact (M, 4·(1 + S)), in the model's (type-sorted) contact order."""
        return dict(pos=self.pos, vel=self.vel, omg=self.omg, st=self.st.T, t=np.array(self.t),
                    wpar=self.wpar, wfs=self.wfs, cl_X=self.cl_X, cl_Q=self.cl_Q, cl_V=self.cl_V,
                    cl_L=self.cl_L)

    def restore(self, ck):
        self.pos[:] = ck["pos"]
        self.vel[:] = ck["vel"]
        self.omg[:] = ck["omg"]
        st = np.asarray(ck["st"]).T
        if st.shape[0] > self.st.shape[0]:
            self._alloc_state(st.shape[0] // STATE_COLS - 1)
        self.st[:] = 0.0
        self.st[:st.shape[0]] = st
        if "wpar" in ck:
            self.wpar[:] = ck["wpar"]
            self.wfs[:] = ck["wfs"]
        if "cl_X" in ck:
            for k in ("cl_X", "cl_Q", "cl_V", "cl_L"):
                getattr(self, k)[:] = ck[k]
        self.t = float(ck["t"])
