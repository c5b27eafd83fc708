"""Benchmark of the 3D DEM: contact updates per second of the kernel against the previous kernel
(the engine of commit REF_COMMIT, extracted from git) in the same invocation; 1 against 2 threads
back to back (wall time, and the CPU-time efficiency of the second thread); LAMMPS
``gran/hooke/history`` on a 22³ simple-cubic lattice when the ``lammps`` module works here (``pip
install lammps mpich``; not a dependency); a numpy reference of the same step; the wall time of a
virtual DSR sweep.

    python bench/dem3d.py --json OUT.json [--quick] [--repeats R] [--no-lammps]

Old/new pairs are interleaved (alternating which goes first) and repeated; the table gives the median
rate, the spread (min–max over the repeats, % of the median) and new/old = the median of the
per-repeat ratios. Rates per wall second and per CPU second (``time.process_time``; on one thread the
CPU time leaves out the time the process waited for a busy core). Timings on a shared machine are
noisy: compare cases of one run only. Writes {"cases": [{name, n_particles, n_contacts, steps,
wall_s, contact_updates_per_s, particle_steps_per_s, threads, ...}], ...}.
"""
from __future__ import annotations

import argparse
import importlib
import ctypes
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from asphalt_dem.fileio import write_json  # noqa: E402
from dem3d.contacts import get_law  # noqa: E402
from dem3d.engine import Model3D, find_pairs  # noqa: E402
from dem3d.specimen import sc_prism  # noqa: E402
from _gitref import reference_package  # noqa: E402  (bench/ is on the path: the script's folder)

P = {"Km": 2.0e4, "Cm": 4.0e4, "Kk": 1.0e3, "Ck": 5.0e3}
LAW_PARAMS = {
    "burgers": P,
    "linear": {"k": 2.0e4},
    "gk": {"Km": 2.0e4, "Cm": 4.0e4, "K": [1.0e3, 5.0e3, 2.0e4, 4.0e3], "C": [5.0e3, 2.0e3, 1.0e3, 3.0e3]},
    "burgers+network": {**P, "Ke": 4.0e2},
}


def lattice_model(n_target, threads, law="burgers", plates=True):
    side = int(round(n_target ** (1 / 3)))
    d = 1e-3
    s = sc_prism(side * d, side * d, (side - 1) * d, d)
    group = s.group if plates else np.zeros(s.n, np.int64)
    L, p = get_law(law), LAW_PARAMS[law]
    m = Model3D(s.pos, s.rad, 1000.0, group, s.ci, s.cj, np.zeros(len(s.ci), np.int64), [(L, p, p)],
                threads=threads)
    m.set_dt(0.5 * m.critical_dt())
    return m


#: the commit whose kernel is the reference (dem3d/engine.py before the shared recurrence and the split)
REF_COMMIT = "12b76cbf696a9d6ddefaadee41d7b3c7b58b3b0e"
#: the kernel before the blocked, vectorised contact pass (state rows per component; main at 1604565)
PREV_COMMIT = "16045657d56760d5ad2bb2c7a66a6953ebd6da54"
#: the engine's files a reference needs (those that exist at its commit), besides dem3d/contacts/
ENGINE_FILES = ("engine.py", "kernels.py", "drivers.py", "walls.py", "clumps.py")


def load_reference(commit=REF_COMMIT):
    """The engine of ``commit`` as the package ``_ref_dem3d_<commit>`` (engine, the modules it imports,
    contacts; bench/_gitref.py); None where git or the commit is missing."""
    pkg = reference_package(commit, "dem3d", ENGINE_FILES + ("contacts/",), f"_ref_dem3d_{commit[:12]}")
    if pkg is None:
        return None
    return importlib.import_module(f"{pkg.__name__}.engine"), importlib.import_module(f"{pkg.__name__}.contacts")


class RefModel:
    """The previous engine's Model3D on the same lattice, laws and time step as a Model3D."""

    def __init__(self, m, law, reference):
        engine, contacts = reference
        L = contacts.get_law(law)
        self.m = engine.Model3D(m.pos_ref, m.rad, 1000.0, m.group, m.ci, m.cj, m.ctype,
                                [(L, pn, ps) for _, pn, ps in m.laws], threads=m.nchunk)
        self.m.set_density(m.mass / (4.0 / 3.0 * np.pi * m.rad ** 3))
        self.m.set_dt(m.dt)

    def reset(self):
        self.m.reset_state()

    def run(self, wave, mode):
        return self.m.run(wave, mode)


def _timed(fn):
    w, c = time.perf_counter(), time.process_time()
    out = fn()
    return time.perf_counter() - w, time.process_time() - c, out


def _stats(x):
    x = np.asarray(x, float)
    med = float(np.median(x))
    return med, float(100 * (x.max() - x.min()) / med)


def _row(name, m, steps, threads, wall, cpu, **extra):
    wall_med, wall_spread = _stats(wall)
    cpu_med, _ = _stats(cpu)
    return dict(name=name, n_particles=m.n_particles, n_contacts=m.n_contacts, steps=steps, wall_s=wall_med,
                contact_updates_per_s=m.n_contacts * steps / wall_med,
                particle_steps_per_s=m.n_particles * steps / wall_med, threads=threads,
                contact_updates_per_cpu_s=m.n_contacts * steps / cpu_med, spread_pct=wall_spread,
                repeats=len(wall), **extra)


def case_old_new(n, steps, law, repeats, reference, threads=1):
    """The kernel against the previous one on the same lattice, interleaved; also the loads' agreement."""
    m = lattice_model(n, threads, law)
    r = RefModel(m, law, reference)
    wave = 1e-6 * np.sin(np.linspace(0, 2 * np.pi, steps + 1))
    m.run(wave[:11], 1)  # compile
    r.run(wave[:11], 1)
    tw = {"new": [], "old": []}
    tc = {"new": [], "old": []}
    out = {}
    for rep in range(repeats):
        order = ("new", "old") if rep % 2 == 0 else ("old", "new")
        for which in order:
            if which == "new":
                m.reset_state()
                w, c, out["new"] = _timed(lambda: m.run(wave, 1))
            else:
                r.reset()
                w, c, out["old"] = _timed(lambda: r.run(wave, 1))
            tw[which].append(w)
            tc[which].append(c)
    ratio = np.array(tw["old"]) / np.array(tw["new"])
    ratio_cpu = np.array(tc["old"]) / np.array(tc["new"])
    scale = np.abs(out["old"][1]).max()
    agree = float(np.abs(out["new"][1] - out["old"][1]).max() / scale)
    tag = f"{law}_lattice_{n // 1000}k_t{threads}"
    return [_row(f"{tag}_new", m, steps, threads, tw["new"], tc["new"], new_over_old=float(np.median(ratio)),
                 new_over_old_cpu=float(np.median(ratio_cpu)), new_over_old_range=[float(ratio.min()), float(ratio.max())],
                 bottom_load_max_rel_diff=agree),
            _row(f"{tag}_old", m, steps, threads, tw["old"], tc["old"])]


def case_threads(n, steps, repeats, law="burgers"):
    """The kernel on 1 and 2 threads back to back (interleaved)."""
    ms = {t: lattice_model(n, t, law) for t in (1, 2)}
    wave = 1e-6 * np.sin(np.linspace(0, 2 * np.pi, steps + 1))
    for m in ms.values():
        m.run(wave[:11], 1)
    tw = {1: [], 2: []}
    tc = {1: [], 2: []}
    for rep in range(repeats):
        for t in ((1, 2) if rep % 2 == 0 else (2, 1)):
            ms[t].reset_state()
            w, c, _ = _timed(lambda: ms[t].run(wave, 1))
            tw[t].append(w)
            tc[t].append(c)
    sp = np.array(tw[1]) / np.array(tw[2])
    eff = np.array(tc[1]) / np.array(tc[2])
    tag = f"{law}_lattice_{n // 1000}k"
    return [_row(f"{tag}_t1", ms[1], steps, 1, tw[1], tc[1]),
            _row(f"{tag}_t2", ms[2], steps, 2, tw[2], tc[2], speedup_2_over_1=float(np.median(sp)),
                 speedup_range=[float(sp.min()), float(sp.max())],
                 # CPU seconds of one thread / CPU seconds of both threads for the same steps: 1 means
                 # the second thread added no work (no spinning, no duplicated or slower work)
                 cpu_efficiency_2_threads=float(np.median(eff)))]


def _open_lammps():
    """A LAMMPS instance if the ``lammps`` module works here, else None. The PyPI wheel links MPICH's
    libmpi.so.12; the ``mpich`` wheel puts it in the venv's lib/, which is not on the loader's path,
    so it is loaded first when present."""
    try:
        import lammps
    except ImportError:
        return None, None
    lib = os.path.join(sys.prefix, "lib", "libmpi.so.12")
    if os.path.exists(lib):
        ctypes.CDLL(lib, mode=ctypes.RTLD_GLOBAL)
    try:
        return lammps, lammps.lammps(cmdargs=["-log", "none", "-screen", "none", "-nocite"])
    except OSError:
        return None, None


def case_lammps(side, steps, repeats, references=()):
    """LAMMPS gran/hooke/history (periodic 22³ simple-cubic lattice of just-touching spheres, nve/sphere,
    one process, one thread) against dem3d's linear and Burgers contacts on the same lattice (free
    spheres, not periodic: 3·22²·21 bonds), per CPU second, interleaved; ``references`` = [(label,
    engine)]: the same two dem3d runs on earlier engines (:func:`load_reference`), in the same rounds.
    None without lammps."""
    lm, L = _open_lammps()
    if L is None:
        return None
    d, rho, kn = 1e-3, 1000.0, 2.0e4
    mass = rho * np.pi / 6 * d ** 3
    dt = 0.1 * np.sqrt(mass / kn)
    for c in ("units si", "atom_style sphere", "boundary p p p", "comm_modify vel yes",
              f"lattice sc {d}", f"region box block 0 {side} 0 {side} 0 {side}", "create_box 1 box",
              "create_atoms 1 box", f"set type 1 diameter {d * 1.0001}", f"set type 1 density {rho}",
              f"velocity all create 1.0 4928459 dist gaussian loop geom",  # temperature → rescaled below
              f"pair_style gran/hooke/history {kn} {kn * 2 / 7} 0.0 0.0 0.5 0",
              "pair_coeff * *", "neighbor 1e-5 bin", "neigh_modify delay 0 every 1 check yes",
              "fix 1 all nve/sphere", f"timestep {dt}", "compute cn all contact/atom",
              "compute nc all reduce sum c_cn", "thermo_style custom step c_nc", "thermo 0"):
        L.command(c)
    v = L.numpy.extract_atom("v")
    v *= 1e-4 / max(np.abs(v).max(), 1e-300)  # small velocities: the lattice vibrates, no contact opens
    L.command("run 10")
    version = L.version()
    ncon = int(round(L.numpy.extract_compute("cn", lm.LMP_STYLE_ATOM, lm.LMP_TYPE_VECTOR).sum() / 2))
    nat = L.get_natoms()
    # dem3d on the same lattice
    s = sc_prism(side * d, side * d, (side - 1) * d, d)
    ci, cj = find_pairs(s.pos, s.rad, 1e-6)  # every touching pair (no plates)
    ms = {}
    rng = np.random.default_rng(1)
    for law, p in (("linear", {"k": kn}), ("burgers", P)):
        Lw = get_law(law)
        m = Model3D(s.pos, s.rad, rho, np.zeros(s.n, np.int64), ci, cj, np.zeros(len(ci), np.int64),
                    [(Lw, p, p)], threads=1)
        m.set_dt(dt)
        m.vel[:] = rng.normal(size=m.vel.shape) * 1e-4
        v0 = m.vel.copy()
        m.run_free(10)
        ms[law] = m
        for label, ref in references:
            r = RefModel(m, law, ref)
            r.m.vel[:] = v0
            r.run(np.zeros(11), 1)
            ms[f"{law}_{label}"] = r.m
    wave = np.zeros(steps + 1)
    names = ["lammps"] + list(ms)
    tc = {k: [] for k in names}
    tw = {k: [] for k in names}
    for rep in range(repeats):
        for which in (names if rep % 2 == 0 else names[::-1]):
            if which == "lammps":
                w, c, _ = _timed(lambda: L.command(f"run {steps} pre no post no"))
            else:
                w, c, _ = _timed(lambda: ms[which].run(wave, 1))
            tc[which].append(c)
            tw[which].append(w)
    L.close()
    rates = {k: ((ncon if k == "lammps" else ms[k].n_contacts) * steps / np.median(tc[k])) for k in tc}
    spread = {k: _stats(tc[k])[1] for k in tc}
    # per repeat, dem3d's CPU time against the reference's of the same round (median of the ratios)
    vs_ref = {k: float(np.median(np.array(tc[k]) / np.array(tc[k.split("_")[0]]))) for k in ms if "_" in k}
    out = dict(lammps_version=str(version), lattice=f"{side}^3 sc",
               steps=steps, repeats=repeats, lammps_atoms=int(nat), lammps_contacts=ncon,
               dem3d_contacts=ms["linear"].n_contacts,
               contact_updates_per_cpu_s={k: float(v) for k, v in rates.items()},
               spread_pct=spread,
               dem3d_over_lammps={k: float(rates[k] / rates["lammps"]) for k in ms},
               new_over_reference_cpu=vs_ref, references={lab: c for lab, c in references_commits(references)})
    return out


def references_commits(references):
    """(label, commit) of each reference engine (from its package name)."""
    for label, (engine, _) in references:
        yield label, engine.__name__.split(".")[0].replace("_ref_dem3d_", "")


def case_numpy_reference(n, steps):
    """The same physics (linear springs, translation only) as a plain vectorised numpy step."""
    m = lattice_model(n, 1)
    pos, vel = m.pos.copy(), np.zeros_like(m.pos)
    ci, cj = m.ci, m.cj
    fn = np.zeros(len(ci))
    k, dt, invm = 1e4, m.dt, m.invm[:, None]
    t = time.perf_counter()
    for _ in range(steps):
        d = pos[cj] - pos[ci]
        dist = np.linalg.norm(d, axis=1)
        nrm = d / dist[:, None]
        vn = ((vel[cj] - vel[ci]) * nrm).sum(axis=1)
        fn += k * vn * dt
        f = fn[:, None] * nrm
        F = np.zeros_like(pos)
        np.add.at(F, ci, f)
        np.add.at(F, cj, -f)
        vel += dt * F * invm
        pos += dt * vel
    w = time.perf_counter() - t
    return dict(name=f"numpy_reference_{n // 1000}k", n_particles=m.n_particles, n_contacts=m.n_contacts,
                steps=steps, wall_s=w, contact_updates_per_s=m.n_contacts * steps / w,
                particle_steps_per_s=m.n_particles * steps / w, threads=1)


def case_dsr(particle_mm, freqs, threads):
    from dem3d import dsr

    p = {"Km_Pa": 2.0e7, "Cm_Pa_s": 4.0e7, "Kk_Pa": 1.0e6, "Ck_Pa_s": 5.0e6}
    out = dsr.sweep(p, freqs, particle=particle_mm * 1e-3, threads=threads)
    err = max(abs(a["G_star_Pa"] / b["G_star_Pa"] - 1) for a, b in zip(out["points"], out["analytic"]))
    derr = max(abs(a["phase_deg"] - b["phase_deg"]) for a, b in zip(out["points"], out["analytic"]))
    return dict(name=f"dsr_sweep_{len(freqs)}freq", n_particles=out["n_particles"], n_contacts=out["n_contacts"],
                steps=out["steps"], wall_s=out["wall_s"],
                contact_updates_per_s=out["n_contacts"] * out["steps"] / out["wall_s"],
                particle_steps_per_s=out["n_particles"] * out["steps"] / out["wall_s"], threads=threads or 1,
                max_G_star_error_pct=100 * err, max_phase_error_deg=derr,
                frequencies_Hz=list(map(float, freqs)))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", required=True)
    ap.add_argument("--quick", action="store_true", help="small sizes and few steps (a smoke run)")
    ap.add_argument("--repeats", type=int, default=None, help="interleaved repeats per pair (default 5, quick 2)")
    ap.add_argument("--no-lammps", action="store_true", help="skip the LAMMPS reference even when importable")
    ap.add_argument("--no-dsr", action="store_true", help="skip the DSR sweep case")
    ap.add_argument("--lammps-only", action="store_true",
                    help="only the LAMMPS case (with the reference and previous engines in its rounds)")
    ap.add_argument("--convergence", action="store_true",
                    help="also: DSR error at three particle sizes, Burgers vs compliance-linear, scaling check")
    ap.add_argument("--trends", default=None, metavar="PNG",
                    help="also: limestone / crumb-rubber trend sweeps, picture to PNG")
    a = ap.parse_args(argv)
    R = a.repeats or (2 if a.quick else 5)
    load0 = os.getloadavg()
    reference = load_reference()
    if reference is None:
        print(f"old/new pairs skipped: git cannot show the reference commit {REF_COMMIT[:12]} here")
    prev = load_reference(PREV_COMMIT)
    refs = [(lab, r) for lab, r in (("ref", reference), ("prev", prev)) if r is not None]
    cases = []
    lam = None
    if a.lammps_only:
        lam = case_lammps(22, 100 if a.quick else 500, R, refs)
    elif a.quick:
        if reference:
            cases += case_old_new(10000, 100, "burgers", R, reference)
        cases += case_threads(10000, 100, R)
        cases.append(case_numpy_reference(10000, 10))
        if not a.no_lammps:
            lam = case_lammps(22, 100, R, refs)
        if not a.no_dsr:
            cases.append(case_dsr(0.5, [1.0, 10.0], None))
    else:
        if reference:
            for law in ("burgers", "linear", "gk", "burgers+network"):
                cases += case_old_new(10000, 500, law, R, reference)
            cases += case_old_new(50000, 100, "burgers", R, reference)
        cases += case_threads(10000, 500, R)
        cases += case_threads(50000, 100, R)
        cases.append(case_numpy_reference(10000, 50))
        if not a.no_lammps:
            lam = case_lammps(22, 500, R, refs)
        if not a.no_dsr:
            cases.append(case_dsr(0.222, [0.01, 0.1, 1.0, 10.0], None))
    hdr = (f"{'case':34s} {'particles':>9s} {'contacts':>9s} {'steps':>6s} {'wall s':>7s} {'upd/s':>9s} "
           f"{'upd/cpu-s':>9s} {'spread%':>7s} {'thr':>3s}  note")
    print(hdr)
    for c in cases:
        note = ""
        if "new_over_old" in c:
            note = (f"new/old {c['new_over_old']:.3f} (range {c['new_over_old_range'][0]:.3f}–"
                    f"{c['new_over_old_range'][1]:.3f}, cpu {c['new_over_old_cpu']:.3f}); loads agree to "
                    f"{c['bottom_load_max_rel_diff']:.1e}")
        if "speedup_2_over_1" in c:
            note = (f"2 vs 1 thread {c['speedup_2_over_1']:.2f}x wall (range {c['speedup_range'][0]:.2f}–"
                    f"{c['speedup_range'][1]:.2f}); CPU efficiency {c['cpu_efficiency_2_threads']:.2f}")
        print(f"{c['name']:34s} {c['n_particles']:9d} {c['n_contacts']:9d} {c['steps']:6d} {c['wall_s']:7.2f} "
              f"{c['contact_updates_per_s']:9.3g} {c.get('contact_updates_per_cpu_s', float('nan')):9.3g} "
              f"{c.get('spread_pct', float('nan')):7.1f} {c['threads']:3d}  {note}")
    for c in cases:
        if "max_G_star_error_pct" in c:
            print(f"{c['name']}: max |G*| error {c['max_G_star_error_pct']:.2f} %, max δ error "
                  f"{c['max_phase_error_deg']:.2f}° vs the macroscopic Burgers model")
    load1 = os.getloadavg()
    result = {"cases": cases, "load_average_1_5_15min": {"start": list(load0), "end": list(load1)}}
    if lam is not None:
        r = lam["contact_updates_per_cpu_s"]
        print(f"LAMMPS {lam['lattice']} gran/hooke/history ({lam['repeats']} interleaved repeats of "
              f"{lam['steps']} steps, medians): {r['lammps']:.3g} contact updates per CPU-s "
              f"({lam['lammps_contacts']} contacts, spread {lam['spread_pct']['lammps']:.0f} %)")
        for k in r:
            if k == "lammps":
                continue
            law, _, lab = k.partition("_")
            eng = f"{lab} engine {lam['references'][lab][:7]}" if lab else "this engine"
            extra = (f", this engine / it {lam['new_over_reference_cpu'][k]:.2f}x (per-round CPU)"
                     if lab else "")
            print(f"  dem3d {law:8s} {eng:22s} {r[k]:.3g} ({lam['dem3d_over_lammps'][k]:.2f}x LAMMPS, spread "
                  f"{lam['spread_pct'][k]:.0f} %){extra}")
        result["lammps"] = lam
    elif not a.no_lammps:
        print("LAMMPS reference skipped: the lammps module is not importable (pip install lammps mpich)")
    print(f"load average (1, 5, 15 min) at start {load0[0]:.1f} {load0[1]:.1f} {load0[2]:.1f}, end "
          f"{load1[0]:.1f} {load1[1]:.1f} {load1[2]:.1f} ({os.cpu_count()} cores, shared)")
    if a.convergence:
        from dem3d import studies

        result["convergence"] = studies.convergence()
        result["law_comparison"] = studies.law_comparison()
        result["scaling_check"] = studies.scaling_check()
    if a.trends:
        from dem3d import studies

        result["filler_trends"] = studies.filler_trends(plot=a.trends)
    write_json(a.json, result)
    return 0


if __name__ == "__main__":
    sys.exit(main())
