"""Benchmark of the 2D DEM (contract: ARCHITECTURE.md "Benchmarks").

    python bench/dem2d.py --json OUT.json [--quick]
    python bench/dem2d.py --json OUT.json --softening-itt

Cases: full time steps (contacts with every law, plates, integration, neighbour upkeep) on square-lattice
slabs of bonded Burgers disks, 10,000 and 50,000 disks, 1 and 2 threads (median of 5 timed calls, each
call's rate in the JSON); a plain-numpy implementation of
the same step as the reference, in the same invocation; the wall time of an ITT of an ~11,000-disk
specimen (100 mm disc, 0.45 mm disks, sheng2020) to the post-peak stop; and the cost of the softening
branch: the kernel of the commit before softening bonds (12b76cb, loaded from git) against today's on the
same brittle slab, and today's with every bond of the slab softening, interleaved call by call. Timings on a shared machine are
noisy: compare rows of one run.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from dem2d import params as prm  # noqa: E402
from dem2d.engine import System  # noqa: E402
from dem2d.fixture import make_disc_specimen  # noqa: E402
from asphalt_dem.specimen_io import Specimen  # noqa: E402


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


def case_engine(n_side, threads, steps, repeats=5):
    """``repeats`` timed calls of ``steps`` steps each, one after the other on the same system; the median
    call is reported (a two-thread step on a shared VM is stalled now and then by the other vCPU
    being held up, which a single short timing reports as a halved rate), every call's rate is kept."""
    s = System(slab(n_side), burgers_params(), threads=threads, time_scale=1e4, require_phases=False)
    s.set_plates(-0.05, 0.05)
    s.step(20)  # compile / warm caches
    walls = []
    for _ in range(repeats):
        t = time.perf_counter()
        s.step(steps)
        walls.append(time.perf_counter() - t)
    w = float(np.median(walls))
    m = int(np.count_nonzero(s.cflag >= 0))
    return {"name": f"bonded_burgers_{s.N // 1000}k_{threads}t", "n_particles": s.N, "n_contacts": m,
            "steps": steps, "wall_s": w, "contact_updates_per_s": m * steps / w,
            "particle_steps_per_s": s.N * steps / w, "threads": threads, "repeats": repeats,
            "contact_updates_per_s_each": [m * steps / x for x in walls]}


def numpy_reference(n_side, steps):
    """The same bonded-Burgers step (normal and shear, plates left out) in vectorised numpy."""
    s = System(slab(n_side), burgers_params(), threads=1, time_scale=1e4, require_phases=False)
    P = s.P[s.ccls]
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
        fn1 = P[:, 0] * dun + P[:, 1] * ukn + P[:, 2] * fn
        ukn = P[:, 3] * ukn + P[:, 4] * (fn1 + fn)
        fs1 = P[:, 5] * dus + P[:, 6] * uks + P[:, 7] * fs
        uks = P[:, 8] * uks + P[:, 9] * (fs1 + fs)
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


def _reference_kernels(rev):
    """The kernels module of an earlier commit (``git show REV:dem2d/kernels.py``), imported as a sibling of
    dem2d.kernels so it shares the current contact-law helpers; its ``run_steps`` has the old signature."""
    import importlib.util
    import subprocess
    import tempfile

    root = Path(__file__).resolve().parents[1]
    src = subprocess.run(["git", "show", f"{rev}:dem2d/kernels.py"], cwd=root, check=True, capture_output=True,
                         text=True).stdout
    d = Path(tempfile.gettempdir()) / f"dem2d_ref_kernels_{rev}"  # one folder per commit: numba's cache
    d.mkdir(exist_ok=True)                                          # of it is reused by the next run
    f = d / "kernels_ref.py"
    if not f.exists() or f.read_text() != src:
        f.write_text(src)
    spec = importlib.util.spec_from_file_location("dem2d.kernels_ref", f)
    mod = importlib.util.module_from_spec(spec)
    mod.__package__ = "dem2d"
    spec.loader.exec_module(mod)
    return mod


def case_softening_cost(n_side, steps, repeats=15, ref_rev="12b76cb"):
    """What the softening branch costs: the kernel before softening existed (commit ``ref_rev``) against
    today's on the same brittle slab, and today's with the slab's class softening (every bond intact, so
    each step pays the onset test), interleaved call by call (median of ``repeats``)."""
    from dem2d import kernels as K

    old = _reference_kernels(ref_rev)
    brittle = burgers_params()
    soft = burgers_params()
    c = soft["classes"]["mortar"]
    r_bond = 0.5e-3
    gI, _ = prm.min_fracture_energy_J_m2(soft, "mortar", r_bond, 0.05)
    c.update(softening="bilinear", fracture_energy_J_m2=2 * gI, tensile_strength_Pa=1e9, shear_strength_Pa=2e9)
    gI, _ = prm.min_fracture_energy_J_m2(soft, "mortar", r_bond, 0.05)
    c["fracture_energy_J_m2"] = 2 * gI
    systems = {name: System(slab(n_side), p, threads=1, time_scale=1e4, require_phases=False)
               for name, p in (("before", brittle), ("brittle", brittle), ("softening", soft))}

    def call(name, s, n):
        s.W[K.W_HASEXT] = 0.0
        if name == "before":
            old.run_steps(n, s.dt, s.pos, s.vel, s.angv, s.rad, s.minv, s.iinv, s.ci, s.cj, s.ccls, s.cflag, s.fn,
                          s.fs, s.ukn, s.uks, s.P, s.chunk, s.plo, s.phi, s.fbuf, s.W, s.fsw, s.brk_t, s.brk_x,
                          s.brk_y, s.brk_mode, s.A, s.fext)
        else:
            K.run_steps(n, s.dt, s.pos, s.vel, s.angv, s.rad, s.minv, s.iinv, s.ci, s.cj, s.ccls, s.cflag, s.fn,
                        s.fs, s.ukn, s.uks, s.P, s.chunk, s.plo, s.phi, s.fbuf, s.W, s.fsw, s.brk_t, s.brk_x,
                        s.brk_y, s.brk_mode, s.A, s.fext, s.dn, s.ds, s.kap)

    for name, s in systems.items():
        s.set_plates(-0.05, 0.05)
        call(name, s, 20)  # compile / warm caches
    walls = {name: [] for name in systems}
    for _ in range(repeats):
        for name, s in systems.items():
            t = time.perf_counter()
            call(name, s, steps)
            walls[name].append(time.perf_counter() - t)
    out = []
    same = bool(np.array_equal(systems["before"].fn, systems["brittle"].fn))
    intact = int(np.count_nonzero((systems["softening"].kap == 0) & (systems["softening"].cflag == 1)))
    for name, s in systems.items():
        w = float(np.median(walls[name]))
        m = int(np.count_nonzero(s.cflag >= 0))
        out.append({"name": f"kernel_{name}_{s.N // 1000}k_1t", "n_particles": s.N, "n_contacts": m, "steps": steps,
                    "wall_s": w, "contact_updates_per_s": m * steps / w, "particle_steps_per_s": s.N * steps / w,
                    "threads": 1, "repeats": repeats, "reference_commit": ref_rev if name == "before" else None,
                    "contact_updates_per_s_each": [m * steps / x for x in walls[name]],
                    "contact_updates_per_s_best": m * steps / min(walls[name]),
                    "brittle_forces_bitwise_equal_to_before": same, "softening_bonds_intact": intact})
    return out


def case_itt(diameter_mm, disk_mm, threads, steps_per_disk=None):
    from dem2d.itt import run_itt

    sp = make_disc_specimen(diameter_mm, disk_mm, rap_pct=20, seed=0, grain_mm=(1.5, 8.0))
    kw = {}
    n_across = diameter_mm / (2 * disk_mm)
    if steps_per_disk:
        kw["steps_to_reference"] = int(steps_per_disk * n_across)
    t = time.perf_counter()
    summ, run = run_itt(sp, None, progress=False, threads=threads, **kw)
    w = time.perf_counter() - t
    m = int(np.count_nonzero(run.sys.cflag >= 0))
    tag = f"_{steps_per_disk}spd" if steps_per_disk else "_default"
    return {"name": f"itt_{summ['n_disks']}disks{tag}_{threads}t", "n_particles": summ["n_disks"],
            "n_contacts": m, "steps": summ["steps"], "wall_s": w, "contact_updates_per_s": m * summ["steps"] / w,
            "particle_steps_per_s": summ["n_disks"] * summ["steps"] / w, "threads": threads,
            "peak_load_kN": summ["peak_load_kN"], "its_MPa": summ["its_MPa"],
            "displacement_at_peak_mm": summ["displacement_at_peak_mm"],
            "steps_to_reference": summ["scaling"]["steps_per_1pct_diameter_travel"]}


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
    ap.add_argument("--softening-itt", action="store_true",
                    help="only the brittle vs softening ITT study (post-peak travel against G/G_min)")
    a = ap.parse_args(argv)
    if a.softening_itt:
        rows = softening_itt()
        Path(a.json).parent.mkdir(parents=True, exist_ok=True)
        Path(a.json).write_text(json.dumps({"softening_itt": rows}, indent=2) + "\n")
        return 0
    cases = []
    if a.quick:
        plan = [("engine", 50, 1, 400), ("engine", 50, 2, 400), ("ref", 50, 60), ("soft", 50, 200),
                ("itt", 30.0, 0.5, 1, None)]
    else:
        plan = [("engine", 100, 1, 1500), ("engine", 100, 2, 1500), ("engine", 224, 1, 300),
                ("engine", 224, 2, 300), ("ref", 100, 40), ("itt", 100.0, 0.45, 1, None),
                ("itt", 100.0, 0.45, 2, None), ("soft", 100, 500)]
    for p in plan:
        if p[0] == "engine":
            c = case_engine(p[1], p[2], p[3])
        elif p[0] == "ref":
            c = numpy_reference(p[1], p[2])
        elif p[0] == "soft":
            cs = case_softening_cost(p[1], p[2])
            for c in cs:
                cases.append(c)
                _print(c)
            for key in ("contact_updates_per_s", "contact_updates_per_s_best"):
                b = {x["name"].split("_")[1]: x[key] for x in cs}
                print(f"softening branch cost, {cs[0]['n_particles']} disks ({'median' if key[-4:] != 'best' else 'best'}"
                      f" call): brittle now / before = {b['brittle'] / b['before']:.3f}, softening (intact bonds)"
                      f" / brittle = {b['softening'] / b['brittle']:.3f}", flush=True)
            print(f"brittle forces bitwise equal to before: {cs[0]['brittle_forces_bitwise_equal_to_before']}")
            continue
        else:
            c = case_itt(p[1], p[2], p[3], p[4])
        cases.append(c)
        _print(c)
    return _finish(cases, a)


def _print(c):
    print(f"{c['name']:<34} N={c['n_particles']:>6} M={c['n_contacts']:>6} steps={c['steps']:>7} "
          f"wall={c['wall_s']:8.2f}s  {c['contact_updates_per_s'] / 1e6:7.2f} M contact-upd/s  "
          f"{c['particle_steps_per_s'] / 1e6:6.2f} M particle-steps/s  threads={c['threads']}"
          + (f"  (calls: {' '.join(f'{x / 1e6:.0f}' for x in c['contact_updates_per_s_each'])})"
             if "contact_updates_per_s_each" in c else ""), flush=True)


def _finish(cases, a):
    by = {c["name"]: c for c in cases}
    for k in list(by):
        if k.endswith("_1t") and k.replace("_1t", "_2t") in by and k.startswith("bonded"):
            print(f"speed-up on 2 threads, {k[:-3]}: "
                  f"{by[k.replace('_1t', '_2t')]['contact_updates_per_s'] / by[k]['contact_updates_per_s']:.2f}×")
    ref = [c for c in cases if c["name"].startswith("reference")]
    eng = [c for c in cases if c["name"].startswith("bonded") and c["n_particles"] == (ref[0]["n_particles"] if ref else -1)]
    if ref and eng:
        print(f"numba / numpy reference (1 thread): {eng[0]['contact_updates_per_s'] / ref[0]['contact_updates_per_s']:.1f}×")
    print("for reference (measured once on the project's shared 2-core machine, docs/dem2d.md 'Performance'): "
          "LAMMPS gran/hooke/history ~14 M contact updates per CPU-s, bpm/rotational ~3 M bond updates per CPU-s")
    Path(a.json).parent.mkdir(parents=True, exist_ok=True)
    Path(a.json).write_text(json.dumps({"cases": cases}, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
