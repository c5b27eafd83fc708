"""The 2D bonded-disk system: set-up from a specimen, time step, scaling, stepping, neighbour upkeep, energies.

Units: SI inside (m, kg, s, N). A specimen (mm) becomes disks of the specimen's thickness; voids (phase 4)
and the outside (phase 0) carry no disks. Contacts at start: every pair of disks closer than
(r_i + r_j)(1 + bond_tol) is bonded, its class set by the phases (params.class_of).
"""
from __future__ import annotations

import math

import numpy as np

from asphalt_dem.errors import InputError, SimulationError
from asphalt_dem.jit import set_threads
from asphalt_dem.phases import NAMES
import numba

from . import kernels as K
from . import params as prm
from .contacts import core

PHASE_NAMES = {p: NAMES[p] for p in (1, 2, 3)}


class System:
    """Structure-of-arrays state of disks, contacts and the two loading plates."""

    def __init__(self, spec, params, *, mass_scale=1.0, time_scale=1.0, safety=0.8, dt=None,
                 bond_tol=0.05, skin_frac=0.25, damping=None, threads=None, check_dt=True, rap_pct=None,
                 source="specimen", require_phases=True, plates=True):
        self.threads = set_threads(threads)
        phase = np.asarray(spec.phase).astype(np.int32)
        keep = (phase >= 1) & (phase <= 3)
        if require_phases and not np.any(phase == 1):
            raise InputError("the specimen has no mortar disks (phase 1)", path=source, field="phase",
                             fix="an ITT needs a mortar matrix: check the label image / phase ids (1 mortar)")
        if require_phases and not np.any((phase == 2) | (phase == 3)):
            raise InputError("the specimen has no aggregate disks (phase 2 or 3)", path=source, field="phase",
                             fix="check the segmentation: phase 2 virgin aggregate, 3 RAP")
        x = np.asarray(spec.x_mm, float)[keep] * 1e-3
        y = np.asarray(spec.y_mm, float)[keep] * 1e-3
        r = np.asarray(spec.r_mm, float)[keep] * 1e-3
        ph = phase[keep]
        gr = np.asarray(spec.grain).astype(np.int64)[keep]
        self.thickness = float(spec.thickness_mm) * 1e-3
        self.diameter = float(spec.diameter_mm) * 1e-3
        if not (self.thickness > 0 and math.isfinite(self.thickness)):
            raise InputError(f"thickness_mm = {spec.thickness_mm} must be positive", path=source,
                             field="thickness_mm", fix="write the specimen thickness in mm")
        # sort disks by cell (row-major) so contacts and memory are local; ties by x
        h = 2.0 * r.max()
        cx = np.floor((x - x.min()) / h).astype(np.int64)
        cy = np.floor((y - y.min()) / h).astype(np.int64)
        order = np.lexsort((x, cx, cy))
        self.orig_index = np.flatnonzero(keep)[order]
        x, y, r, ph, gr = x[order], y[order], r[order], ph[order], gr[order]
        self.N = len(x)
        self.pos = np.ascontiguousarray(np.stack([x, y], 1))
        self.pos0 = self.pos.copy()
        self.vel = np.zeros((self.N, 2))
        self.angv = np.zeros(self.N)
        self.rad = r
        self.phase = ph
        self.grain = gr
        self.params = params
        rho = params.get("density_kg_m3", {})
        dens = np.array([0.0, rho.get("mortar", 2300.0), rho.get("aggregate", 2650.0), rho.get("rap", 2550.0)])
        self.mass_scale = float(mass_scale)
        self.mass = dens[ph] * np.pi * r ** 2 * self.thickness * self.mass_scale
        self.inertia = 0.5 * self.mass * r ** 2
        self.minv = 1.0 / self.mass
        self.iinv = 1.0 / self.inertia
        self.skin = skin_frac * float(np.median(r))
        self.rap_pct = self._rap_pct(spec) if rap_pct is None else float(rap_pct)
        # contacts from the lattice
        reach = self.skin
        ci, cj = K.find_pairs(self.pos, self.rad, reach)
        d = np.hypot(*(self.pos[cj] - self.pos[ci]).T)
        bonded = d < (self.rad[ci] + self.rad[cj]) * (1.0 + bond_tol)
        self.lookup = prm.class_lookup()
        self.ci, self.cj = ci, cj
        self.ccls = self._classes(ci, cj)
        self.cflag = np.where(bonded, 1, 0).astype(np.int8)
        M = len(ci)
        self.fn = np.zeros(M)
        self.fs = np.zeros(M)
        self.brk_t = np.zeros(M)
        self.brk_x = np.zeros(M)
        self.brk_y = np.zeros(M)
        self.brk_mode = np.zeros(M, np.int8)
        # softening bonds (contacts/softening.py): cohesive opening, slip, damage κ (max effective opening)
        self.dn = np.zeros(M)
        self.ds = np.zeros(M)
        self.kap = np.zeros(M)
        self.n_bonds0 = int(bonded.sum())
        # every class that can arise between the phases present (contacts also form after breakage)
        present = {int(p) for p in np.unique(ph)}
        used = {prm.CLASSES[c] for c in np.unique(self.ccls)}
        for a in present:
            for b in present:
                if a == 1 or b == 1 or a != b:
                    used.add(prm.class_of(a, b, False))
            if a in (2, 3):
                used.add(prm.class_of(a, a, True))
                if len(np.unique(gr[ph == a])) > 1:
                    used.add(prm.class_of(a, a, False))
        self.used = sorted(used)
        # bond-strength radius per class: mean of the smaller radius over its contacts
        self.r_bond = np.full(len(prm.CLASSES), float(np.median(r)))
        rmin = np.minimum(self.rad[ci], self.rad[cj])
        for c in np.unique(self.ccls):
            self.r_bond[c] = float(rmin[self.ccls == c].mean())
        self.time_scale = float(time_scale)
        self.damping = float(params.get("damping", 0.0) if damping is None else damping)
        self._set_dt(dt, safety, check_dt)
        # the law's internal states per direction, as many as the largest row of the used classes needs
        # (state-major [S, M]: state e of all contacts is contiguous; a frictional contact keeps its reference
        # overlap in ukn[0])
        self.ukn = np.zeros((prm.n_states(self.P), M))
        self.uks = np.zeros((prm.n_states(self.P), M))
        # stored-energy forms of the laws (springs only: independent of dt and the time scale)
        self.eform = prm.energy_forms(self.params, self.used, self.thickness, self.rap_pct)
        self.W = np.zeros(K.NW)
        self.W[K.W_YTOP] = float((self.pos[:, 1] + self.rad).max())
        self.W[K.W_YBOT] = float((self.pos[:, 1] - self.rad).min())
        if not plates:  # plates far away (contact-law tests)
            self.W[K.W_YTOP], self.W[K.W_YBOT] = 1e9, -1e9
        self.W[K.W_KW] = self.kw
        self.W[K.W_KSW] = self.kw * 0.4
        self.W[K.W_MUW] = float(params.get("plate", {}).get("friction", 0.5))
        self.W[K.W_DAMP] = self.damping
        self.plate_y0 = (self.W[K.W_YTOP], self.W[K.W_YBOT])
        self.fsw = np.zeros((self.N, 2))
        self.fext = np.zeros((self.N, 2))  # external forces (tests: creep under constant force)
        self.A = np.zeros(K.NA)
        self.steps = 0
        self.pos_at_rebuild = self.pos.copy()
        self.rebuilds = 0
        self._chunks()

    # ---- set-up helpers
    def _rap_pct(self, spec):
        ex = getattr(spec, "extra", {}) or {}
        if "rap_pct" in ex:
            return float(np.asarray(ex["rap_pct"]))
        a = self.rad ** 2
        agg = a[self.phase == 2].sum()
        rap = a[self.phase == 3].sum()
        return float(100.0 * rap / (agg + rap)) if agg + rap > 0 else 0.0

    def _classes(self, ci, cj):
        same = (self.grain[ci] == self.grain[cj]) & (self.grain[ci] >= 0)
        return self.lookup[self.phase[ci], self.phase[cj], same.astype(np.int64)].astype(np.int32)

    def _table(self, dt):
        return prm.build_table(self.params, self.used, dt, self.thickness, self.r_bond, self.time_scale,
                               self.rap_pct)

    def set_time_scale(self, time_scale):
        """Load ``time_scale`` times faster than the lab (every viscosity ÷ ``time_scale``, see
        :func:`dem2d.params.build_table`): the class table is rebuilt at the current time step."""
        ts = float(time_scale)
        if not (np.isfinite(ts) and ts > 0):
            raise InputError(f"time scale {time_scale!r} is not a positive number", field="time_scale",
                             fix="give a time scale > 0 (1 = the lab's own loading rate)")
        self.time_scale = ts
        self.P, self.elems, self.kdt, _ = self._table(self.dt)

    def _set_dt(self, dt, safety, check_dt):
        P, elems, kdt, fac = self._table(1.0e-9)
        self.rap_stiffness_factor = fac
        kn = kdt[self.ccls, 0]
        ks = kdt[self.ccls, 1]
        self.kw = float(self.params.get("plate", {}).get("stiffness_factor", 2.0)) * float(kn.max())
        ksum = np.zeros(self.N)
        krot = np.zeros(self.N)
        kc = np.where(P[self.ccls, prm.C_CORE] < 1e200, P[self.ccls, prm.C_KN], 0.0)  # hard cores (contacts/core.py)
        for a in (self.ci, self.cj):
            np.add.at(ksum, a, kn + ks + kc)
            np.add.at(krot, a, ks * self.rad[a] ** 2)
        ksum += 2 * self.kw * 1.4  # a disk may touch a plate (normal + plate shear)
        krot += 2 * 0.4 * self.kw * self.rad ** 2
        dt_t = np.sqrt(self.mass / ksum)
        dt_r = np.sqrt(self.inertia / np.maximum(krot, 1e-300))
        self.dt_crit = float(min(dt_t.min(), dt_r.min()))
        self.safety = float(safety)
        if dt is None:
            dt = self.safety * self.dt_crit
        elif check_dt and dt > self.dt_crit:
            raise InputError(f"time step {dt:.3e} s is above the critical {self.dt_crit:.3e} s "
                             f"(from the stiffest contacts and the lightest disk)", field="dt_s",
                             fix=f"use dt <= {self.dt_crit:.3e} s, or leave it out (then {safety}×critical)")
        self.dt = float(dt)
        self.P, self.elems, self.kdt, _ = self._table(self.dt)

    def _chunks(self):
        nch = max(1, self.threads)
        M = len(self.ci)
        self.chunk = np.linspace(0, M, nch + 1).round().astype(np.int64)
        # the range of disks each chunk touches (contacts sorted by i: the ranges overlap only at the seams)
        self.plo = np.full(nch, self.N, np.int64)
        self.phi = np.full(nch, -1, np.int64)
        for k in range(nch):
            a, b = self.chunk[k], self.chunk[k + 1]
            if b > a:
                self.plo[k] = min(int(self.ci[a:b].min()), int(self.cj[a:b].min()))
                self.phi[k] = max(int(self.ci[a:b].max()), int(self.cj[a:b].max()))
        self.fbuf = np.zeros((nch, self.N, 3))
        # the disks each thread integrates: from the first disk i of its contact chunk (contacts are sorted
        # by i), so a thread mostly integrates the disks whose forces it summed
        self.pch = np.zeros(nch + 1, np.int64)
        self.pch[nch] = self.N
        for k in range(1, nch):
            a = self.chunk[k]
            self.pch[k] = int(self.ci[a]) if a < M else self.N
        self.pch = np.maximum.accumulate(self.pch)
        self.acc = np.zeros((nch, K.NACC))

    # ---- stepping
    def fix(self, idx):
        """Hold disks ``idx`` (no translation or rotation from forces; velocities may still be prescribed)."""
        self.minv[idx] = 0.0
        self.iinv[idx] = 0.0

    def set_plates(self, v_top, v_bot=0.0):
        self.W[K.W_VTOP] = v_top
        self.W[K.W_VBOT] = v_bot

    def step(self, n):
        self.W[K.W_HASEXT] = 1.0 if self.fext.any() else 0.0
        if numba.get_num_threads() != self.threads:  # numba's count is global: another System may have set it
            numba.set_num_threads(self.threads)
        # one compiled step loop per table kind (kernels._make_run_steps): the one-state rows' straight line, or
        # the loop that also steps the other rows (their contacts keep NSTATE_MAX states)
        ns = prm.n_states(self.P)
        if self.ukn.shape[0] < ns or self.uks.shape[0] < ns:
            raise SimulationError(f"the contact states hold {self.ukn.shape[0]} per direction, the laws need {ns}")
        run = K.run_steps if ns == 1 else K.run_steps_rows
        run(int(n), self.dt, self.pos, self.vel, self.angv, self.rad, self.minv, self.iinv, self.ci, self.cj,
            self.ccls, self.cflag, self.fn, self.fs, self.ukn, self.uks, self.P, self.chunk, self.plo, self.phi,
            self.pch, self.fbuf, self.acc, self.W, self.fsw, self.brk_t, self.brk_x, self.brk_y, self.brk_mode,
            self.A, self.fext, self.dn, self.ds, self.kap)
        self.steps += int(n)
        self.check_blowup()
        self.maybe_rebuild()

    def check_blowup(self):
        vmax = math.sqrt(self.A[K.A_MAXV2])
        self.A[K.A_MAXV2] = 0.0
        rmin = float(self.rad.min())
        bad = not np.isfinite(vmax) or not np.all(np.isfinite(self.W[:K.W_FBOT + 1]))
        if bad or vmax * self.dt > 0.05 * rmin:
            raise SimulationError(
                f"blow-up at step {self.steps}: a disk moved {vmax * self.dt / rmin if np.isfinite(vmax) else float('nan'):.2g} radii in one "
                f"step (bound 0.05); dt = {self.dt:.3g} s vs critical {self.dt_crit:.3g} s",)
        ov = self.max_overlap()
        if not ov <= 0.5:  # (also NaN: a position gone NaN never compares greater)
            raise SimulationError(f"blow-up at step {self.steps}: contact overlap {ov:.2f} radii (bound 0.5); "
                                  "lower the time step or the loading rate")

    def max_overlap(self):
        return float(K.max_overlap(self.pos, self.rad, self.ci, self.cj))

    def maybe_rebuild(self, force=False):
        disp = K.max_displacement(self.pos, self.pos_at_rebuild)
        if not force and disp < 0.5 * self.skin:
            return False
        ni, nj = K.find_pairs(self.pos, self.rad, self.skin)
        src, mi, mj = K.merge_pairs(self.ci, self.cj, self.cflag, ni, nj)
        old = src >= 0
        so = src[old]
        M = len(src)

        def carry(a, fill=0):
            if a.ndim == 2:  # the law's states [S, M]
                out = np.full((a.shape[0], M), fill, dtype=a.dtype)
                out[:, old] = a[:, so]
                return out
            out = np.full(M, fill, dtype=a.dtype)
            out[old] = a[so]
            return out

        self.cflag = carry(self.cflag, 0)
        for name in ("fn", "fs", "ukn", "uks", "brk_t", "brk_x", "brk_y", "brk_mode", "dn", "ds", "kap"):
            setattr(self, name, carry(getattr(self, name)))
        self.ci, self.cj = mi, mj
        self.ccls = self._classes(mi, mj)
        self.pos_at_rebuild = self.pos.copy()
        self.rebuilds += 1
        self._chunks()
        return True

    # ---- measurements
    @property
    def time(self):
        return float(self.W[K.W_TIME])

    def plate_travel(self):
        """Closing of the plates (m), positive when they approach."""
        return (self.plate_y0[0] - self.W[K.W_YTOP]) + (self.W[K.W_YBOT] - self.plate_y0[1])

    def load(self):
        """Mean of the top and bottom plate forces (N)."""
        return 0.5 * (self.W[K.W_FTOP] + self.W[K.W_FBOT])

    def mean_load(self, reset=True):
        """Plate load (N, mean of top and bottom) averaged over the steps since the last reset: a load cell
        that does not sample the high-frequency ringing of single bond breaks."""
        n = self.A[K.A_NSUM]
        f = self.A[K.A_FSUM] / n if n > 0 else self.load()
        if reset:
            self.A[K.A_FSUM] = 0.0
            self.A[K.A_NSUM] = 0.0
        return float(f)

    def energies(self):
        """Energy budget (J): plate work = stored + kinetic + damping + contact dissipation + plate friction."""
        q = self.ccls
        bonded = self.cflag == 1
        act = self.cflag >= 0
        stored = np.zeros(len(q))
        for k, (f, u) in enumerate(((self.fn, self.ukn), (self.fs, self.uks))):
            x = np.concatenate([f[:, None], u.T], 1)  # (F, u₀, …) per contact
            Q = self.eform[q, k, :x.shape[1], :x.shape[1]]
            stored += np.where(bonded, 0.5 * np.einsum("ca,cab,cb->c", x, Q, x), 0.0)
        coh = self.cohesive_stored()
        stored += coh
        h = self.P[q, prm.C_CORE]  # hard cores of bonded contacts (contacts/core.py)
        if np.any(bonded & (h < 1e200)):
            ov = self.rad[self.ci] + self.rad[self.cj] - np.hypot(*(self.pos[self.cj] - self.pos[self.ci]).T)
            rmin = np.minimum(self.rad[self.ci], self.rad[self.cj])
            stored += np.where(bonded & (h < 1e200),
                               core.stored(ov, rmin, np.where(h < 1e200, h, 0.0), self.P[q, prm.C_KN]), 0.0)
        kel = self.P[q, prm.C_KN]
        ksl = self.P[q, prm.C_KS]
        fr = (self.cflag == 0) & act
        stored += np.where(fr & (self.fn > 0), self.fn ** 2 / (2 * kel), 0.0)
        stored += np.where(fr, self.fs ** 2 / (2 * ksl), 0.0)
        # (frictional normal energy: fn^2/(2k) holds with the reference overlap too)
        # plate springs
        top = self.pos[:, 1] + self.rad - self.W[K.W_YTOP]
        bot = self.W[K.W_YBOT] - (self.pos[:, 1] - self.rad)
        wall = 0.5 * self.kw * (np.clip(top, 0, None) ** 2 + np.clip(bot, 0, None) ** 2).sum()
        wall += (self.fsw ** 2).sum() / (2 * self.W[K.W_KSW])
        kin = 0.5 * (self.mass * (self.vel ** 2).sum(1)).sum() + 0.5 * (self.inertia * self.angv ** 2).sum()
        plate = float(self.A[K.A_PLATE])
        contact_work = float(self.A[K.A_CONTACT])
        st = float(stored.sum())
        out = {
            "plate_work_J": plate,
            "strain_energy_J": st + wall,
            "kinetic_J": float(kin),
            "damping_J": float(self.A[K.A_DAMP]),
            "contact_dissipation_J": contact_work - st,
            "plate_friction_J": float(self.A[K.A_WALLFRIC]) - float((self.fsw ** 2).sum() / (2 * self.W[K.W_KSW])),
            # the part of contact_dissipation_J spent in the cohesive elements of softening bonds
            "fracture_J": float(self.A[K.A_FRACT]) - float(coh.sum()),
        }
        ext = float(self.A[K.A_EXT])
        out["external_work_J"] = ext
        out["residual_J"] = plate + ext - (out["strain_energy_J"] + out["kinetic_J"] + out["damping_J"] +
                                      out["contact_dissipation_J"] + out["plate_friction_J"])
        return out

    def cohesive_stored(self):
        """Energy (J) per contact in the secants of the softening bonds' cohesive elements (0 elsewhere)."""
        from .contacts import softening as soft

        P = self.P[self.ccls]
        m = (self.cflag == 1) & (P[:, soft.C_SHAPE] != 0) & (self.kap > 0)
        out = np.zeros(len(self.ccls))
        if np.any(m):
            Q = P[m]
            out[m] = soft.cohesive_stored(self.dn[m], self.ds[m], self.kap[m], Q[:, prm.C_TN], Q[:, prm.C_TS],
                                          Q[:, soft.C_DCN], Q[:, soft.C_DCS], Q[:, soft.C_SHAPE],
                                          Q[:, soft.C_PSI], Q[:, soft.C_XEND])
        return out

    def damage(self):
        """Damage of each contact's cohesive element, κ / κ_end (0 intact or brittle class, 1 complete)."""
        from .contacts import softening as soft

        xe = self.P[self.ccls, soft.C_XEND]
        return np.where(xe > 0, self.kap / np.where(xe > 0, xe, 1.0), 0.0)

    def breaks(self):
        """Broken bonds: dict of arrays time_s, x_m, y_m, mode (1 tensile, 2 shear), class."""
        b = self.brk_mode > 0
        o = np.argsort(self.brk_t[b], kind="stable")
        return {"time_s": self.brk_t[b][o], "x_m": self.brk_x[b][o], "y_m": self.brk_y[b][o],
                "mode": self.brk_mode[b][o], "class": self.ccls[b][o]}

    def n_contacts(self):
        return int(np.count_nonzero(self.cflag == 1) + np.count_nonzero(
            (self.cflag == 0) & (self.fn > 0)))

    def stress_in_circle(self, radius, center=(0.0, 0.0)):
        """Average stress (Pa, tension positive) in a measurement circle: -(1/V) Σ f ⊗ l over contacts
        whose contact point lies inside (Love–Weber), V = π a² t."""
        i, j = self.ci, self.cj
        l = self.pos[j] - self.pos[i]
        d = np.hypot(l[:, 0], l[:, 1])
        n = l / d[:, None]
        t = np.stack([-n[:, 1], n[:, 0]], 1)
        pc = self.pos[i] + n * self.rad[i][:, None]
        inside = np.hypot(pc[:, 0] - center[0], pc[:, 1] - center[1]) < radius
        f = self.fn[:, None] * n - self.fs[:, None] * t  # force on j from i
        s = -np.einsum("ca,cb->ab", f[inside], l[inside]) / (np.pi * radius ** 2 * self.thickness)
        return s

    # ---- checkpoints
    STATE = ("pos", "vel", "angv", "ci", "cj", "ccls", "cflag", "fn", "fs", "ukn", "uks", "brk_t", "brk_x",
             "brk_y", "brk_mode", "W", "fsw", "A", "pos_at_rebuild", "dn", "ds", "kap")

    def state(self):
        d = {k: getattr(self, k).copy() for k in self.STATE}
        d["steps"] = np.asarray(self.steps)
        return d

    def restore(self, d):
        keys = d.files if hasattr(d, "files") else list(d)
        for k in self.STATE:
            if k in keys:
                setattr(self, k, np.array(d[k]))
            elif k in ("dn", "ds", "kap"):  # a checkpoint from before softening bonds: none softened
                setattr(self, k, np.zeros(len(self.ci)))
            else:
                raise InputError(f"the checkpoint lacks '{k}'", field=k, fix="run without --resume")
        ns = prm.n_states(self.P)
        for k in ("ukn", "uks"):  # a one-state checkpoint from before the rows: a 1-D array
            u = getattr(self, k).reshape(-1, len(self.ci))
            if u.shape[0] > ns:
                raise InputError(f"the checkpoint's '{k}' has {u.shape[0]} states, the laws {ns}", field=k,
                                 fix="resume with the parameters of the run, or run without --resume")
            setattr(self, k, np.ascontiguousarray(np.pad(u, ((0, ns - u.shape[0]), (0, 0)))))
        if self.A.size < K.NA:  # older accumulator layout: new entries start at zero
            self.A = np.concatenate([self.A, np.zeros(K.NA - self.A.size)])
        self.steps = int(d["steps"])
        self._chunks()
