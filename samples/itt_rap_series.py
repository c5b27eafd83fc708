"""ITT of synthetic specimens at 0/10/20/40 % RAP with Sheng et al.'s (2020) parameters: what the paper's
numbers do, against what the paper reports.

    python samples/itt_rap_series.py [--out out/rap_series] [--preset sheng2020] [--diameter-mm 50]
                                     [--disk-mm 0.5] [--void-pct 4] [--seeds 1,2,3] [--quick | --full]

Each specimen: imaging.synth.make_section (a section with its exact label image, same seed for every RAP
content) → imaging.process_image on the labels (disk grid) → dem2d ITT at 1 mm/min. The specimen is given
its nominal RAP content (``extra["rap_pct"]``), which sets the friction (0.5/0.3/0.1/0.1) and the bond
stiffness (4/1/0.5/1) of Sheng's Sect. 3.2 in the preset. ``--full``: a Marshall specimen of 101.6 mm with
0.45 mm disks (~11,000 disks, the size of Sheng's 11,277-disk section); the default 50 mm / 0.5 mm runs in
a few minutes.

For each RAP content it measures what Sheng et al. describe:
- peak load, ITS = 2P/(πDt), plate travel at the peak, work to the peak;
- the failure mode: tensile / shear bond breaks, and where they lie — along the loaded diameter
  (|x| < 0.1 R: a splitting crack), on inclined rays (20°–70° from the loading axis at 0.2–0.9 R: the
  "shear failure along roughly four inclined surfaces, far away from the loading plates" of their Fig. 10),
  under the plates (|y| > 0.85 R);
- tensile force chains along the edge at initial loading (their Fig. 11): the share of force-carrying
  contacts in tension beyond 0.8 R, and overall;
- void compression at initial loading (their Fig. 9): the disks bordering an air void move into it faster
  than the specimen's affine (mean) deformation carries them: the mean inward non-affine speed at void
  borders, against the same measure at as many solid mortar points (control), both in units of the plate
  closing speed.
Writes rap_series.json, panels_rap.png (force chains and velocities at initial loading, non-affine velocity,
cracks; one column per RAP content), its_vs_rap.png, curves_rap.png and each run's own folder (itt outputs).
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from asphalt_dem.fileio import save_figure, write_json  # noqa: E402
from dem2d import plots  # noqa: E402
from dem2d.itt import run_itt  # noqa: E402

RAP = (0, 10, 20, 40)


def specimen(rap_pct, diameter_mm, disk_mm, seed, void_pct):
    from imaging.pipeline import process_image
    from imaging.synth import make_section

    sec = make_section(diameter_mm=diameter_mm, pixel_mm=0.1, rap_pct=float(rap_pct), seed=seed,
                       void_pct=void_pct, lighting=False, noise=False)
    sp = process_image(sec.labels, labels=True, pixel_mm=0.1, disk_mm=disk_mm).specimen
    ph = np.asarray(sp.phase)
    area_share = 100.0 * np.count_nonzero(ph == 3) / max(1, np.count_nonzero((ph == 2) | (ph == 3)))
    sp.extra["rap_pct"] = np.asarray(float(rap_pct))  # the paper's nominal content sets μ and bond stiffness
    return sp, area_share


def crack_geometry(br, R):
    """Where the broken bonds lie (shares of all breaks) and their modes."""
    x, y = br["x_m"], br["y_m"]
    n = len(x)
    if n == 0:
        return {"n": 0}
    rho = np.hypot(x, y) / R
    ang = np.degrees(np.arctan2(np.abs(x), np.abs(y)))  # 0° = along the loading axis
    diam = np.abs(x) < 0.1 * R
    incl = (ang >= 20) & (ang <= 70) & (rho >= 0.2) & (rho <= 0.9)
    plates = np.abs(y) > 0.85 * R
    shear = br["mode"] == 2
    quad = [int(np.count_nonzero(incl & (np.sign(x) == sx) & (np.sign(y) == sy))) for sx in (1, -1) for sy in (1, -1)]
    return {"n": int(n), "shear_share": float(shear.mean()), "along_loaded_diameter_share": float(diam.mean()),
            "inclined_rays_share": float(incl.mean()), "under_plates_share": float(plates.mean()),
            "inclined_breaks_per_quadrant": quad,
            "shear_share_on_inclined_rays": float(shear[incl].mean()) if incl.any() else None}


def void_compression(snap, spec, v_plate):
    """Mean inward non-affine speed of the disks bordering air voids, and at solid control points (/v_plate)."""
    from scipy.spatial import cKDTree

    pos, vel = snap["pos"], snap["vel"]
    X = np.column_stack([pos, np.ones(len(pos))])
    A, *_ = np.linalg.lstsq(X, vel, rcond=None)
    vna = vel - X @ A  # non-affine part
    r = float(np.median(spec.r_mm)) * 1e-3
    ph = np.asarray(spec.phase)
    xy = np.column_stack([spec.x_mm, spec.y_mm]) * 1e-3
    voids = xy[ph == 4]
    tree = cKDTree(pos)

    def inward(centres):
        s, n = 0.0, 0
        for c in centres:
            for i in tree.query_ball_point(c, 2.2 * r):
                d = c - pos[i]
                L = np.hypot(*d)
                if L > 1e-12:
                    s += float(vna[i] @ d) / L
                    n += 1
        return s / max(n, 1) / v_plate, n

    w_void, n_void = inward(voids)
    # control: mortar disk centres at least 4 r from any void, as many as the void sites
    mort = pos[snap["phase"] == 1]
    far = mort[cKDTree(voids).query(mort)[0] > 4 * r] if len(voids) else mort
    rng = np.random.default_rng(0)
    ctrl = far[rng.choice(len(far), size=min(len(far), max(len(voids), 1)), replace=False)]
    w_ctrl, n_ctrl = inward(ctrl)
    return {"void_sites": int(len(voids)), "inward_nonaffine_speed_at_voids": w_void,
            "inward_nonaffine_speed_at_control": w_ctrl, "pairs_void": n_void, "pairs_control": n_ctrl}, vna


def stiffness_and_toe(run, snap, nu=0.35):
    """Indirect tensile stiffness modulus at a snapshot, S_m = P (ν + 0.27) / (Δd_h t) (EN 12697-26 Annex C;
    = the plane-stress closed form P (4 − π + πν)/(π t Δd_h) within 0.5 %), ν assumed 0.35, MPa; and the
    curve's toe ratio: secant slope between 30 and 50 % of the peak over that between 10 and 30 % (> 1: the
    rising branch stiffens, as a compacting specimen's does)."""
    s = run.sys
    r = float(np.median(s.rad))
    band = np.abs(s.pos0[:, 1]) < 1.01 * np.sqrt(3) * r
    x0 = s.pos0[:, 0]
    right = band & (x0 > x0[band].max() - 0.1 * r)
    left = band & (x0 < x0[band].min() + 0.1 * r)
    u = snap["pos"] - s.pos0
    dh = u[right, 0].mean() - u[left, 0].mean()
    Sm = snap["load_kN"] * 1e3 * (nu + 0.27) / (dh * s.thickness) / 1e6 if dh > 0 else float("nan")
    d, f = run.curve()
    i = run.peak_i
    pk = f[i]

    def at(frac):
        k = int(np.argmax(f[:i + 1] >= frac * pk))
        return d[k], f[k]

    (d1, f1), (d3, f3), (d5, f5) = at(0.1), at(0.3), at(0.5)
    toe = ((f5 - f3) / (d5 - d3)) / ((f3 - f1) / (d3 - d1)) if d5 > d3 > d1 else float("nan")
    return float(Sm), float(toe)


def edge_tension(snap, R):
    """Share of the force-carrying contacts in tension (normal force < 0), in the outer ring (contact
    midpoint beyond 0.8 R) and everywhere: Sheng et al.'s Fig. 11 has tensile chains along the edge."""
    pos, ci, cj, fn = snap["pos"], snap["ci"], snap["cj"], snap["fn"]
    act = (snap["cflag"] >= 0) & (fn != 0)
    mid = 0.5 * (pos[ci] + pos[cj])
    ring = act & (np.hypot(mid[:, 0], mid[:, 1]) > 0.8 * R)
    return {"edge_tension_share": float(np.count_nonzero(ring & (fn < 0)) / max(1, np.count_nonzero(ring))),
            "tension_share": float(np.count_nonzero(act & (fn < 0)) / max(1, np.count_nonzero(act)))}


def one_run(rap, seed, a, out_dir):
    t = time.perf_counter()
    sp, share = specimen(rap, a.diameter_mm, a.disk_mm, seed, a.void_pct)
    summ, run = run_itt(sp, out_dir, preset=a.preset, progress=False, pictures=True)
    s = run.sys
    d, f = run.curve()
    ip = run.peak_i
    ph = np.asarray(sp.phase)
    ini = {**run.initial_snapshot(), "phase": s.phase, "void_xy": np.column_stack([sp.x_mm, sp.y_mm])[ph == 4]}
    vc, vna = void_compression(ini, sp, run.v_sim)
    # the same near the peak: is void compression an initial-loading feature?
    near = [sn for sn in run.snaps if sn["load_kN"] >= 0.8 * summ["peak_load_kN"]]
    vc_peak = void_compression({**(near[0] if near else run.snapshot()), "phase": s.phase}, sp, run.v_sim)[0]
    Sm, toe = stiffness_and_toe(run, ini)
    row = {
        "rap_pct": rap, "seed": seed, "rap_area_share_pct": share, "its_MPa": summ["its_MPa"],
        "peak_load_kN": summ["peak_load_kN"], "displacement_at_peak_mm": summ["displacement_at_peak_mm"],
        "work_to_peak_J": float(np.trapezoid(f[:ip + 1] * 1e3, d[:ip + 1] * 1e-3)),
        "stiffness_modulus_initial_MPa": Sm, "toe_ratio": toe,
        "n_disks": summ["n_disks"], "friction": summ["scaling"]["rap_friction"],
        "bond_stiffness_factor": summ["scaling"]["rap_stiffness_factor"],
        "broken_bonds": summ["broken_bonds"], "cracks": crack_geometry(s.breaks(), s.diameter / 2),
        "void_compression_initial": {**vc, "at_load_kN": float(ini["load_kN"]), "at_travel_mm": float(ini["disp_mm"])},
        "void_compression_near_peak": vc_peak,
        "force_chains_initial": edge_tension(ini, s.diameter / 2),
        "stop_reason": summ["stop_reason"], "steps": summ["steps"], "time_scale": summ["scaling"]["time_scale"],
        "wall_s": time.perf_counter() - t}
    c = row["cracks"]
    print(f"seed {seed} RAP {rap:>2} % ({share:.1f} % by area): ITS {summ['its_MPa']:.3f} MPa, peak "
          f"{summ['peak_load_kN']:.3f} kN at {summ['displacement_at_peak_mm']:.3f} mm, S_m {Sm:.0f} MPa, toe {toe:.2f}; "
          f"breaks {c.get('n', 0)} (shear {c.get('shear_share', 0):.0%}, diameter "
          f"{c.get('along_loaded_diameter_share', 0):.0%}, inclined {c.get('inclined_rays_share', 0):.0%}, plates "
          f"{c.get('under_plates_share', 0):.0%}); void inflow {vc['inward_nonaffine_speed_at_voids']:.4f} vs control "
          f"{vc['inward_nonaffine_speed_at_control']:.4f} (near peak {vc_peak['inward_nonaffine_speed_at_voids']:.4f}); "
          f"tension at the edge {row['force_chains_initial']['edge_tension_share']:.0%} of contacts "
          f"({row['force_chains_initial']['tension_share']:.0%} overall); "
          f"{summ['n_disks']} disks, {row['wall_s']:.0f} s", flush=True)
    return row, run, (ini, vna)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out/rap_series")
    ap.add_argument("--preset", default="sheng2020", help="dem2d preset (default sheng2020; project2026 compares)")
    ap.add_argument("--diameter-mm", type=float, default=50.0)
    ap.add_argument("--disk-mm", type=float, default=0.5, help="disk radius, mm")
    ap.add_argument("--void-pct", type=float, default=4.0, help="air voids, %% of the section (Marshall: 3-5)")
    ap.add_argument("--seeds", default="1", help="section seeds, comma-separated (default 1); pictures: the first")
    g = ap.add_mutually_exclusive_group()
    g.add_argument("--quick", action="store_true", help="30 mm specimens (a fast look)")
    g.add_argument("--full", action="store_true", help="101.6 mm Marshall specimen, 0.45 mm disks (~11k disks)")
    a = ap.parse_args(argv)
    if a.quick:
        a.diameter_mm = 30.0
    if a.full:
        a.diameter_mm, a.disk_mm = 101.6, 0.45
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    rows, runs, specs = [], [], []
    from asphalt_dem.plotting import pyplot
    plt = pyplot()

    seeds = [int(x) for x in str(a.seeds).split(",")]
    for seed in seeds:
        for rap in RAP:
            row, run, snap = one_run(rap, seed, a, out / (f"rap{rap}" if seed == seeds[0] else f"rap{rap}_seed{seed}"))
            rows.append(row)
            if seed == seeds[0]:
                runs.append(run)
                specs.append(snap)
    by_rap = {}
    for rap in RAP:
        rr = [r for r in rows if r["rap_pct"] == rap]
        by_rap[str(rap)] = {k: {"mean": float(np.mean([r[k] for r in rr])), "sd": float(np.std([r[k] for r in rr], ddof=1)) if len(rr) > 1 else None}
                            for k in ("its_MPa", "peak_load_kN", "displacement_at_peak_mm", "work_to_peak_J",
                                      "stiffness_modulus_initial_MPa", "toe_ratio")}
        by_rap[str(rap)]["n_seeds"] = len(rr)
    label = f"DEM, {a.preset}"
    fig, ax = plt.subplots(figsize=(5.5, 4))
    m = [by_rap[str(r)]["its_MPa"]["mean"] for r in RAP]
    sd = [by_rap[str(r)]["its_MPa"]["sd"] or 0.0 for r in RAP]
    ax.errorbar(RAP, m, yerr=sd, fmt="o-", color="k", capsize=3,
                label=f"{label}, mean ± sd of {len(seeds)} section(s)")
    ax.set_xlabel("RAP content (%, nominal: sets friction and bond stiffness)")
    ax.set_ylabel("indirect tensile strength (MPa)")
    ax.set_title(f"Simulated ITS against RAP content ({a.diameter_mm:g} mm synthetic specimens)")
    ax.grid(alpha=0.3)
    ax.legend()
    save_figure(fig, out / "its_vs_rap.png")
    fig, axs = plt.subplots(4, 4, figsize=(20, 21))
    for k, (rap, run, (ini, vna)) in enumerate(zip(RAP, runs, specs)):  # the first seed's sections
        s = run.sys
        plots.force_chain_axes(axs[0, k], ini["pos"], ini["ci"], ini["cj"], ini["fn"], ini["cflag"],
                               f"RAP {rap} %: force chains, initial loading\n({ini['load_kN']:.2f} kN at "
                               f"{ini['disp_mm']:.3f} mm)", phase=s.phase, rad_m=s.rad)
        p = ini["pos"] * 1e3
        step = max(1, len(p) // 2500)
        for row, v, what in ((1, ini["vel"], "disk velocity"), (2, vna, "non-affine velocity")):
            ax = axs[row, k]
            vv = v * 1e3
            sp_ = np.hypot(vv[:, 0], vv[:, 1])
            q = ax.quiver(p[::step, 0], p[::step, 1], vv[::step, 0], vv[::step, 1], sp_[::step], cmap="viridis",
                          angles="xy", pivot="mid")
            fig.colorbar(q, ax=ax, label="speed (mm/s, simulated time)", shrink=0.7)
            if row == 2:
                vx = ini["void_xy"]
                if vx.size:
                    ax.plot(vx[:, 0], vx[:, 1], "s", ms=2, color="C3", label="air-void sites")
                    ax.legend(loc="upper right", fontsize=7)
            ax.set_aspect("equal")
            ax.set_xlabel("x (mm)")
            ax.set_ylabel("y (mm)")
            ax.set_title(f"RAP {rap} %: {what}, initial loading", fontsize=9)
        ax = axs[3, k]
        br = s.breaks()
        ax.scatter(s.pos[:, 0] * 1e3, s.pos[:, 1] * 1e3, s=0.2, color="0.85", label="disks")
        for mode, name, col in ((1, "tensile", plots.TENS), (2, "shear", "#2ca02c")):
            m = br["mode"] == mode
            ax.scatter(br["x_m"][m] * 1e3, br["y_m"][m] * 1e3, s=3, color=col, label=f"{name} ({np.count_nonzero(m)})")
        ax.set_aspect("equal")
        ax.set_xlabel("x (mm)")
        ax.set_ylabel("y (mm)")
        ax.set_title(f"RAP {rap} %: broken bonds at the stop", fontsize=9)
        ax.legend(loc="upper right", fontsize=7, markerscale=3)
    fig.suptitle(f"ITT with {a.preset}, {a.diameter_mm:g} mm synthetic sections: force chains, velocity and "
                 f"non-affine velocity at initial loading, cracks at the stop", fontsize=13)
    save_figure(fig, out / "panels_rap.png", dpi=90)
    fig, ax = plt.subplots(figsize=(6, 4.2))
    for rap, run in zip(RAP, runs):
        d, f = run.curve()
        ax.plot(d, f, label=f"RAP {rap} %")
    ax.set_xlabel("plate travel (mm)")
    ax.set_ylabel("load (kN)")
    ax.set_title(f"Simulated ITT curves by RAP content ({a.preset})")
    ax.grid(alpha=0.3)
    ax.legend()
    save_figure(fig, out / "curves_rap.png")
    write_json(out / "rap_series.json", {"preset": a.preset, "diameter_mm": a.diameter_mm, "disk_mm": a.disk_mm,
                                         "void_pct": a.void_pct, "seeds": seeds, "by_rap": by_rap, "rows": rows})
    for rap in RAP:
        b = by_rap[str(rap)]
        print(f"RAP {rap:>2} %: ITS {b['its_MPa']['mean']:.3f}" + (f" ± {b['its_MPa']['sd']:.3f}" if b['its_MPa']['sd'] else "")
              + f" MPa, peak at {b['displacement_at_peak_mm']['mean']:.3f} mm, work to peak {b['work_to_peak_J']['mean']:.3f} J, "
              f"S_m {b['stiffness_modulus_initial_MPa']['mean']:.0f} MPa, toe ratio {b['toe_ratio']['mean']:.2f} "
              f"({b['n_seeds']} section(s))")
    return 0


if __name__ == "__main__":
    sys.exit(main())
