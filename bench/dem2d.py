"""Benchmark of the 2D DEM (contract: ARCHITECTURE.md "Benchmarks").

    python bench/dem2d.py --json OUT.json [--quick] [--repeats R] [--no-itt]
    python bench/dem2d.py --json OUT.json --threads 1,2 [--quick]    (only the thread cases, new and reference)
    python bench/dem2d.py --json OUT.json --one-thread --repeats 21  (only the old/new pairs on 1 thread)
    python bench/dem2d.py --json OUT.json --rows-cost                (run_steps vs run_steps_rows, one slab)
    python bench/dem2d.py --json OUT.json --wait-policies [--quick]  (the thread cases per OpenMP wait policy)
    python bench/dem2d.py --json OUT.json --softening-itt

Cases: full time steps (contacts with every law, plates, integration, neighbour upkeep) on square-lattice
slabs of bonded Burgers disks, 10,000 and 50,000 disks, 1 and 2 threads, against the engine of commit
REF_COMMIT (dem2d before the shared rheology.discrete rows, extracted from git into the temp folder) in
the same invocation: old/new calls interleaved (alternating which goes first), the median call rate and
new/old = the median of the per-repeat ratios, with the largest relative difference of the contact forces
after the same steps; 1 and 2 threads back to back (interleaved), with the CPU-time efficiency of the second
thread and the load average before and after (the machine is shared: a load above the core count makes the
2-thread numbers a statement about the neighbours, not the kernel); a plain-numpy implementation of the same
step; the wall time of an ITT of an ~11,000-disk specimen (100 mm disc, 0.45 mm disks, sheng2020) to the
post-peak stop; and the cost of the softening branch (every bond of the slab softening but intact, so each
step pays the onset test) against the brittle slab and the reference engine, interleaved. Timings on a shared
machine are noisy: compare rows of one run.
"""
from __future__ import annotations

import argparse
import importlib
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from dem2d import params as prm  # noqa: E402
from dem2d.engine import System  # noqa: E402
from dem2d.fixture import make_disc_specimen  # noqa: E402
from asphalt_dem.specimen_io import Specimen  # noqa: E402
from _gitref import reference_package  # noqa: E402  (bench/ is on the path: the script's folder)

#: the commit whose dem2d engine is the reference: main before the shared rheology.discrete rows were merged
#: (five numbers per law, the hard core and softening included; 1604565, before the hard core, ran at 0.99x it)
REF_COMMIT = "40fd67257b4e23c8846cdaffa0f93e476d2f77a9"


def slab(n_side, disk_mm=0.5):
    g = np.arange(n_side) * 2 * disk_mm
    X, Y = np.meshgrid(g - g.mean(), g - g.mean())
    n = X.size
    return Specimen(x_mm=X.ravel(), y_mm=Y.ravel(), r_mm=np.full(n, disk_mm), phase=np.ones(n, np.int8),
                    grain=np.full(n, -1), pixel_mm=disk_mm, diameter_mm=float(np.ptp(g) + 2 * disk_mm),
                    thickness_mm=50.0, center_px=np.zeros(2))


def burgers_params():
    p = prm.load_params("sheng2020")
    for c in p["classes"].values():
        c["tensile_strength_Pa"] = c["shear_strength_Pa"] = 1e12  # time the contact law, not fracture
    return p


def load_reference(commit=REF_COMMIT):
    """The dem2d engine of ``commit`` as the package ``_ref_dem2d_<commit>`` (engine, kernels, params,
    contacts; bench/_gitref.py); None where git or the commit is missing."""
    pkg = reference_package(commit, "dem2d", ("engine.py", "kernels.py", "params.py", "contacts/"),
                            f"_ref_dem2d_{commit[:12]}")
    return None if pkg is None else importlib.import_module(f"{pkg.__name__}.engine")


def _timed(fn):
    w, c = time.perf_counter(), time.process_time()
    fn()
    return time.perf_counter() - w, time.process_time() - c


def _load():
    return [round(x, 2) for x in os.getloadavg()]


def _row(name, s, steps, threads, walls, cpus=None, **extra):
    w = float(np.median(walls))
    m = int(np.count_nonzero(s.cflag >= 0))
    r = {"name": name, "n_particles": s.N, "n_contacts": m, "steps": steps, "wall_s": w,
         "contact_updates_per_s": m * steps / w, "particle_steps_per_s": s.N * steps / w, "threads": threads,
         "repeats": len(walls), "spread_pct": float(100 * (max(walls) - min(walls)) / w),
         "contact_updates_per_s_each": [m * steps / x for x in walls]}
    if cpus is not None:
        r["contact_updates_per_cpu_s"] = m * steps / float(np.median(cpus))
    r.update(extra)
    return r


def _slab_system(engine_System, n_side, threads, params=None):
    s = engine_System(slab(n_side), params or burgers_params(), threads=threads, time_scale=1e4,
                      require_phases=False)
    s.set_plates(-0.05, 0.05)
    return s


def _step(s, n):
    """``s.step(n)`` on the system's own thread count (numba's count is global to the process: the
    reference System does not set it per call)."""
    import numba

    numba.set_num_threads(s.threads)
    s.step(n)


def case_old_new(n_side, threads, steps, repeats, reference):
    """The engine against the reference engine on the same slab, same laws and time step, interleaved call
    by call (alternating which goes first); both advance the same steps from the same start, so their
    contact forces agree to round-off (reported)."""
    new = _slab_system(System, n_side, threads)
    old = _slab_system(reference.System, n_side, threads)
    assert old.dt == new.dt
    for s in (new, old):
        _step(s, 20)  # compile / warm caches
    tw = {"new": [], "old": []}
    tc = {"new": [], "old": []}
    load0 = _load()
    for rep in range(repeats):
        for which in (("new", "old") if rep % 2 == 0 else ("old", "new")):
            s = new if which == "new" else old
            w, c = _timed(lambda: _step(s, steps))
            tw[which].append(w)
            tc[which].append(c)
    ratio = np.array(tw["old"]) / np.array(tw["new"])
    rcpu = np.array(tc["old"]) / np.array(tc["new"])  # CPU-time rates: on a loaded machine the wall is the scheduler's
    scale = np.abs(old.fn).max()
    agree = float(max(np.abs(new.fn - old.fn).max(), np.abs(new.fs - old.fs).max()) / scale)
    tag = f"bonded_burgers_{new.N // 1000}k_{threads}t"
    return [_row(tag, new, steps, threads, tw["new"], tc["new"], new_over_old=float(np.median(ratio)),
                 new_over_old_range=[float(ratio.min()), float(ratio.max())],
                 new_over_old_cpu=float(np.median(rcpu)), new_over_old_cpu_range=[float(rcpu.min()), float(rcpu.max())],
                 force_max_rel_diff=agree,
                 reference_commit=REF_COMMIT, load_average=[load0, _load()]),
            _row(tag + "_reference", old, steps, threads, tw["old"], tc["old"], reference_commit=REF_COMMIT)]


def case_threads(n_side, steps, repeats, threads=(1, 2), reference=None):
    """The engine (and the reference engine, when given) on 1 and 2 threads back to back, interleaved call
    by call, with the CPU-time efficiency of the second thread (CPU seconds of one thread / CPU seconds of
    both for the same steps: 1 = the second thread added no work) and the load average around the case."""
    engines = {"": System} if reference is None else {"": System, "_reference": reference.System}
    ss = {}
    for tag, E in engines.items():
        for t in threads:
            import numba

            numba.set_num_threads(t)  # (the reference engine cuts its chunks by numba's current count)
            ss[tag, t] = _slab_system(E, n_side, t)
    for s in ss.values():
        _step(s, 20)
    keys = list(ss)
    tw = {k: [] for k in keys}
    tc = {k: [] for k in keys}
    load0 = _load()
    for rep in range(repeats):
        for k in (keys if rep % 2 == 0 else keys[::-1]):
            w, c = _timed(lambda: _step(ss[k], steps))
            tw[k].append(w)
            tc[k].append(c)
    load1 = _load()
    out = []
    t1 = threads[0]
    for tag, t in keys:
        extra = {"load_average": [load0, load1], "omp_wait_policy": os.environ.get("OMP_WAIT_POLICY"),
                 "gomp_spincount": os.environ.get("GOMP_SPINCOUNT")}
        if tag:
            extra["reference_commit"] = REF_COMMIT
        if t != t1:
            sp = np.array(tw[tag, t1]) / np.array(tw[tag, t])
            extra.update(speedup_over_1=float(np.median(sp)), speedup_range=[float(sp.min()), float(sp.max())],
                         cpu_efficiency=float(np.median(np.array(tc[tag, t1]) / np.array(tc[tag, t]))))
        out.append(_row(f"threads_{ss[tag, t].N // 1000}k_{t}t{tag}", ss[tag, t], steps, t, tw[tag, t], tc[tag, t],
                        **extra))
    return out


def case_rows_cost(n_side, steps, repeats):
    """What the general step loop costs one-state classes: the same Burgers slab stepped by
    ``kernels.run_steps`` and by ``kernels.run_steps_rows`` (an unused class flagged not one-state, so the
    table takes the general loop and the contacts keep NSTATE_MAX states), interleaved call by call, 1 thread;
    their forces must be bitwise equal."""
    a = _slab_system(System, n_side, 1)
    b = _slab_system(System, n_side, 1)
    unused = next(i for i, c in enumerate(prm.CLASSES) if c != "mortar")
    b.P[unused, prm.C_ONE] = 0.0
    M = len(b.ci)
    b.ukn = np.zeros((prm.contacts.NSTATE_MAX, M))
    b.uks = np.zeros((prm.contacts.NSTATE_MAX, M))
    ss = {"one_state": a, "rows": b}
    for s in ss.values():
        _step(s, 20)
    tw = {k: [] for k in ss}
    tc = {k: [] for k in ss}
    load0 = _load()
    for rep in range(repeats):
        for k in (list(ss) if rep % 2 == 0 else list(ss)[::-1]):
            w, c = _timed(lambda: _step(ss[k], steps))
            tw[k].append(w)
            tc[k].append(c)
    rc = np.array(tc["one_state"]) / np.array(tc["rows"])
    extra = dict(rows_over_one_state_cpu=float(np.median(rc)), rows_over_one_state_cpu_range=[float(rc.min()), float(rc.max())],
                 forces_bitwise_equal=bool(np.array_equal(a.fn, b.fn) and np.array_equal(a.fs, b.fs)),
                 load_average=[load0, _load()])
    return [_row(f"run_steps_{k}_{s.N // 1000}k_1t", s, steps, 1, tw[k], tc[k], **(extra if k == "rows" else {}))
            for k, s in ss.items()]


def numpy_reference(n_side, steps):
    """The same bonded-Burgers step (normal and shear, plates left out) in vectorised numpy, reading the
    one-state rows of the class table."""
    s = System(slab(n_side), burgers_params(), threads=1, time_scale=1e4, require_phases=False)
    Pn = s.P[s.ccls, prm.C_ROW_N:prm.C_ROW_N + 7]
    Ps = s.P[s.ccls, prm.C_ROW_S:prm.C_ROW_S + 7]
    ci, cj = s.ci, s.cj
    pos, vel, om = s.pos.copy(), s.vel.copy(), s.angv.copy()
    vel[:, 1] = -1e-3 * pos[:, 1] / np.abs(pos[:, 1]).max()
    fn, fs, ukn, uks = (np.zeros(len(ci)) for _ in range(4))
    dt = s.dt
    t = time.perf_counter()
    for _ in range(steps):
        d = pos[cj] - pos[ci]
        L = np.hypot(d[:, 0], d[:, 1])
        n = d / L[:, None]
        tt = np.stack([-n[:, 1], n[:, 0]], 1)
        vr = vel[cj] - vel[ci]
        w = om[ci] * s.rad[ci] + om[cj] * s.rad[cj]
        dun = -(vr * n).sum(1) * dt
        dus = ((vr * tt).sum(1) - w) * dt
        fn1 = Pn[:, 1] * dun + Pn[:, 3] * ukn + Pn[:, 2] * fn
        ukn = Pn[:, 4] * ukn + Pn[:, 5] * (fn1 + fn) + Pn[:, 6] * dun
        fs1 = Ps[:, 1] * dus + Ps[:, 3] * uks + Ps[:, 2] * fs
        uks = Ps[:, 4] * uks + Ps[:, 5] * (fs1 + fs) + Ps[:, 6] * dus
        fn, fs = fn1, fs1
        f = -fn[:, None] * n + fs[:, None] * tt
        F = np.zeros_like(pos)
        T = np.zeros(len(pos))
        np.add.at(F, ci, f)
        np.add.at(F, cj, -f)
        np.add.at(T, ci, s.rad[ci] * fs)
        np.add.at(T, cj, s.rad[cj] * fs)
        vel += F * s.minv[:, None] * dt
        om += T * s.iinv * dt
        pos += vel * dt
    wt = time.perf_counter() - t
    m = len(ci)
    return {"name": f"reference_numpy_{s.N // 1000}k_1t", "n_particles": s.N, "n_contacts": m, "steps": steps,
            "wall_s": wt, "contact_updates_per_s": m * steps / wt, "particle_steps_per_s": s.N * steps / wt,
            "threads": 1}


def case_softening_cost(n_side, steps, repeats, reference):
    """What the softening branch costs: the engine on the brittle slab, on the slab with every bond
    softening (intact, so each step pays the onset test), and the reference engine on the brittle slab,
    interleaved call by call (median of ``repeats``)."""
    brittle = burgers_params()
    soft = burgers_params()
    c = soft["classes"]["mortar"]
    r_bond = 0.5e-3
    c.update(softening="bilinear", tensile_strength_Pa=1e9, shear_strength_Pa=2e9)
    gI, _ = prm.min_fracture_energy_J_m2(soft, "mortar", r_bond, 0.05)
    c["fracture_energy_J_m2"] = 2 * gI
    systems = {"brittle": _slab_system(System, n_side, 1, brittle),
               "softening": _slab_system(System, n_side, 1, soft)}
    if reference is not None:
        systems["reference"] = _slab_system(reference.System, n_side, 1, brittle)
    for s in systems.values():
        _step(s, 20)
    walls = {name: [] for name in systems}
    names = list(systems)
    for rep in range(repeats):
        for name in (names if rep % 2 == 0 else names[::-1]):
            w, _ = _timed(lambda: _step(systems[name], steps))
            walls[name].append(w)
    intact = int(np.count_nonzero((systems["softening"].kap == 0) & (systems["softening"].cflag == 1)))
    return [_row(f"kernel_{name}_{s.N // 1000}k_1t", s, steps, 1, walls[name], softening_bonds_intact=intact,
                 reference_commit=REF_COMMIT if name == "reference" else None) for name, s in systems.items()]


ITT_RATE_MM_MIN = 50.0


def case_itt(diameter_mm, disk_mm, threads, steps_per_disk=None):
    from dem2d.itt import run_itt

    sp = make_disc_specimen(diameter_mm, disk_mm, rap_pct=20, seed=0, grain_mm=(1.5, 8.0))
    kw = {}
    n_across = diameter_mm / (2 * disk_mm)
    if steps_per_disk:
        kw["steps_to_reference"] = int(steps_per_disk * n_across)
    t = time.perf_counter()
    # at the IDEAL-CT's 50 mm/min: at run_itt's default 1 mm/min the default preset's mortar relaxes faster than
    # its bonds load and this 100 mm disc flows to an overlap blow-up at 3.3 % travel without cracking
    summ, run = run_itt(sp, None, progress=False, threads=threads, rate_mm_min=ITT_RATE_MM_MIN, **kw)
    w = time.perf_counter() - t
    m = int(np.count_nonzero(run.sys.cflag >= 0))
    tag = f"_{steps_per_disk}spd" if steps_per_disk else "_default"
    return {"name": f"itt_{summ['n_disks']}disks{tag}_{threads}t", "n_particles": summ["n_disks"],
            "n_contacts": m, "steps": summ["steps"], "wall_s": w, "contact_updates_per_s": m * summ["steps"] / w,
            "particle_steps_per_s": summ["n_disks"] * summ["steps"] / w, "threads": threads,
            "peak_load_kN": summ["peak_load_kN"], "its_MPa": summ["its_MPa"],
            "displacement_at_peak_mm": summ["displacement_at_peak_mm"],
            "steps_to_reference": summ["scaling"]["steps_per_1pct_diameter_travel"], "rate_mm_min": ITT_RATE_MM_MIN,
            "stop_reason": summ.get("stop_reason")}


def softening_itt(ratios=(None, 1.0, 10.0, 100.0, 1000.0), diameter_mm=30.0, disk_mm=0.5, seed=3):
    """The same small ITT (sheng2020, 20 % RAP) with brittle bonds and with bilinear softening bonds of
    G = ratio × G_min in every class (mode II by the default rule): peak, post-peak travel to 85/75/65 % of
    the peak, dissipated energies."""
    from dem2d.itt import post_peak_displacements, run_itt

    sp = make_disc_specimen(diameter_mm, disk_mm, rap_pct=20, seed=seed, grain_mm=(1.5, 4.0))
    rows = []
    for ratio in ratios:
        p = prm.load_params("sheng2020")
        if ratio is not None:
            for name, c in p["classes"].items():
                c["softening"] = "bilinear"
                c["fracture_energy_J_m2"] = ratio * prm.min_fracture_energy_J_m2(p, name, disk_mm * 1e-3,
                                                                                  rap_pct=20)[0]
        t = time.perf_counter()
        summ, run = run_itt(sp, None, params=p, progress=False, stop_fraction=0.6)
        w = time.perf_counter() - t
        d, f = run.curve()
        pp = post_peak_displacements(d, f)
        e = summ["energy"]
        lig = summ["diameter_mm"] * summ["thickness_mm"] * 1e-6
        row = {"G_over_Gmin": ratio, "mortar_G_J_m2": p["classes"]["mortar"].get("fracture_energy_J_m2"),
               "peak_load_kN": summ["peak_load_kN"], "displacement_at_peak_mm": summ["displacement_at_peak_mm"],
               "post_peak_mm_85_75_65": pp, "fracture_J": e["fracture_J"],
               "dissipated_per_ligament_J_m2": (e["contact_dissipation_J"] + e["damping_J"]) / lig,
               "closure_pct": e["closure_pct"], "broken": summ["broken_bonds"]["total"], "steps": summ["steps"],
               "wall_s": w, "stop_reason": summ["stop_reason"]}
        rows.append(row)
        print(f"G/Gmin={str(ratio):>6}  peak {row['peak_load_kN']:.3f} kN at {row['displacement_at_peak_mm']:.3f} mm"
              f"  post-peak to 85/75/65 %: " + " / ".join("—" if x is None else f"+{x:.3f}" for x in pp)
              + f" mm  fracture {row['fracture_J']:.4f} J  dissipated/ligament {row['dissipated_per_ligament_J_m2']:.0f} J/m²"
              f"  closure {row['closure_pct']:.3f} %  broken {row['broken']}  {w:.1f} s", flush=True)
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", required=True, help="output JSON")
    ap.add_argument("--quick", action="store_true", help="small cases only (a fast check of the bench)")
    ap.add_argument("--repeats", type=int, default=None, help="interleaved repeats per old/new or thread case")
    ap.add_argument("--threads", default=None, help="only the thread cases, e.g. 1,2 (back to back)")
    ap.add_argument("--wait-policies", action="store_true",
                    help="the thread cases once per OpenMP wait policy (a subprocess each, rounds interleaved)")
    ap.add_argument("--softening-itt", action="store_true",
                    help="only the brittle vs softening ITT study (post-peak travel against G/G_min)")
    ap.add_argument("--no-itt", action="store_true", help="leave out the ITT wall-time cases")
    ap.add_argument("--rows-cost", action="store_true",
                    help="only run_steps vs run_steps_rows on the Burgers slab (what the general loop costs)")
    ap.add_argument("--one-thread", action="store_true",
                    help="only the old/new pairs on 1 thread (10k and 50k disks; with --repeats for a tighter median)")
    a = ap.parse_args(argv)
    if a.softening_itt:
        rows = softening_itt()
        Path(a.json).parent.mkdir(parents=True, exist_ok=True)
        Path(a.json).write_text(json.dumps({"softening_itt": rows}, indent=2) + "\n")
        return 0
    print(f"load average (1, 5, 15 min) at start: {_load()} on {os.cpu_count()} cores", flush=True)
    if a.wait_policies:
        return _wait_policies(a)
    rep = a.repeats or (5 if a.quick else 9)
    cases = []
    if a.rows_cost:
        cases = case_rows_cost(100, 300 if a.quick else 600, a.repeats or 21)
        for c in cases:
            _print(c)
        print(f"run_steps_rows / run_steps (CPU time, median of the per-repeat ratios): "
              f"{cases[1]['rows_over_one_state_cpu']:.3f}, forces bitwise equal: {cases[1]['forces_bitwise_equal']}")
        return _finish(cases, a)
    if a.threads:
        ts = tuple(int(x) for x in a.threads.split(","))
        reference = load_reference()
        for n_side, steps in ([(100, 300)] if a.quick else [(100, 1500), (224, 300)]):
            cs = case_threads(n_side, steps, rep, ts, reference)
            cases += cs
            for c in cs:
                _print(c)
        return _finish(cases, a)
    reference = load_reference()
    if reference is None:
        print(f"old/new pairs skipped: git cannot show the reference commit {REF_COMMIT[:12]} here")
    if a.quick:
        plan = [("oldnew", 50, 1, 400), ("oldnew", 50, 2, 400), ("threads", 50, 400), ("ref", 50, 60),
                ("soft", 50, 200), ("itt", 30.0, 0.5, 1, None)]
    else:
        plan = [("oldnew", 100, 1, 1500), ("oldnew", 100, 2, 1500), ("oldnew", 224, 1, 300),
                ("oldnew", 224, 2, 300), ("threads", 100, 1500), ("threads", 224, 300), ("ref", 100, 40),
                ("itt", 100.0, 0.45, 1, None), ("itt", 100.0, 0.45, 2, None), ("soft", 100, 500)]
    if a.no_itt:
        plan = [p for p in plan if p[0] != "itt"]
    if a.one_thread:
        plan = [p for p in plan if p[0] == "oldnew" and p[2] == 1]
    for p in plan:
        if p[0] == "oldnew":
            if reference is None:
                continue
            cs = case_old_new(p[1], p[2], p[3], rep, reference)
        elif p[0] == "threads":
            cs = case_threads(p[1], p[2], rep, reference=reference)
        elif p[0] == "ref":
            cs = [numpy_reference(p[1], p[2])]
        elif p[0] == "soft":
            cs = case_softening_cost(p[1], p[2], max(rep, 9), reference)
        else:
            cs = [case_itt(p[1], p[2], p[3], p[4])]
        for c in cs:
            cases.append(c)
            _print(c)
        if p[0] == "soft":
            b = {x["name"].split("_")[1]: x["contact_updates_per_s"] for x in cs}
            print(f"softening branch cost, {cs[0]['n_particles']} disks (median call): softening (intact bonds)"
                  f" / brittle = {b['softening'] / b['brittle']:.3f}"
                  + (f", brittle / reference = {b['brittle'] / b['reference']:.3f}" if "reference" in b else ""),
                  flush=True)
    return _finish(cases, a)


def _wait_policies(a):
    """The thread cases in a subprocess per wait policy (the policy must be set before OpenMP starts),
    rounds interleaved: libgomp's default spin, a short spin then sleep, and passive waiting."""
    import tempfile

    policies = {"passive": {"OMP_WAIT_POLICY": "PASSIVE"}, "spin10k": {"GOMP_SPINCOUNT": "10000"},
                "active": {"OMP_WAIT_POLICY": "ACTIVE"}}
    rounds = 2 if a.quick else 3
    cases = []
    for r in range(rounds):
        for name, env in (policies.items() if r % 2 == 0 else reversed(policies.items())):
            e = {k: v for k, v in os.environ.items() if k not in ("OMP_WAIT_POLICY", "GOMP_SPINCOUNT")}
            e.update(env)
            with tempfile.NamedTemporaryFile(suffix=".json") as tf:
                cmd = [sys.executable, __file__, "--json", tf.name, "--threads", "1,2"] + (["--quick"] if a.quick else []) \
                    + (["--repeats", str(a.repeats)] if a.repeats else [])
                subprocess.run(cmd, env=e, check=True, stdout=subprocess.DEVNULL)
                cs = json.loads(Path(tf.name).read_text())["cases"]
            for c in cs:
                c["name"] = f"{c['name']}_{name}"
                c["wait_policy"] = name
                c["round"] = r
                cases.append(c)
                _print(c)
    for name in policies:
        for n in sorted({c["n_particles"] for c in cases}):
            sp = [c["speedup_over_1"] for c in cases if c["wait_policy"] == name and c["n_particles"] == n
                  and "speedup_over_1" in c]
            r1 = [c["contact_updates_per_s"] for c in cases if c["wait_policy"] == name and c["n_particles"] == n
                  and c["threads"] == 1]
            print(f"wait policy {name:>8}, {n} disks: 2-thread speed-up per round {' '.join(f'{x:.2f}' for x in sp)}"
                  f", 1-thread {' '.join(f'{x / 1e6:.0f}' for x in r1)} M contact-upd/s", flush=True)
    return _finish(cases, a)


def _print(c):
    extra = ""
    if "new_over_old" in c:
        extra += f"  new/old {c['new_over_old']:.3f} ({c['new_over_old_range'][0]:.2f}-{c['new_over_old_range'][1]:.2f})" \
                 f"  cpu {c['new_over_old_cpu']:.3f} ({c['new_over_old_cpu_range'][0]:.2f}-{c['new_over_old_cpu_range'][1]:.2f})" \
                 f"  forces agree {c['force_max_rel_diff']:.1e}"
    if "speedup_over_1" in c:
        extra += f"  speed-up {c['speedup_over_1']:.2f} ({c['speedup_range'][0]:.2f}-{c['speedup_range'][1]:.2f})" \
                 f"  cpu-eff {c['cpu_efficiency']:.2f}"
    if "load_average" in c:
        extra += f"  load {c['load_average'][0][0]:.1f}->{c['load_average'][1][0]:.1f}"
    print(f"{c['name']:<38} N={c['n_particles']:>6} M={c['n_contacts']:>6} steps={c['steps']:>6} "
          f"wall={c['wall_s']:7.3f}s {c['contact_updates_per_s'] / 1e6:7.2f} M contact-upd/s "
          f"{c['particle_steps_per_s'] / 1e6:6.2f} M p-steps/s t={c['threads']}"
          + (f" spread {c['spread_pct']:.0f}%" if "spread_pct" in c else "") + extra, flush=True)


def _finish(cases, a):
    ref = [c for c in cases if c["name"].startswith("reference_numpy")]
    eng = [c for c in cases if c["name"].startswith("bonded") and c["threads"] == 1
           and c["n_particles"] == (ref[0]["n_particles"] if ref else -1)]
    if ref and eng:
        print(f"numba / numpy reference (1 thread): {eng[0]['contact_updates_per_s'] / ref[0]['contact_updates_per_s']:.1f}x")
    print(f"load average (1, 5, 15 min) at the end: {_load()} on {os.cpu_count()} cores")
    Path(a.json).parent.mkdir(parents=True, exist_ok=True)
    Path(a.json).write_text(json.dumps({"cases": cases, "load_average_end": _load()}, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
