"""The virtual DSR held against measured binders: Burgers (the seed studies' contact model) against a
generalized Kelvin kelvin:4 fit, each run through the 3D DEM at the measured frequencies.

For each FHWA PTF binder found (the two bundled ones, or all six from ../shared/data) and each
isotherm asked for: fit ``burgers`` and ``kelvin:4`` to that isotherm, run ``dem3d.dsr.sweep`` with
the fitted parameters at every other measured frequency, and compare DEM and model with the measured
curve (replicates averaged; their own scatter is printed beside it where the isotherm has replicates).

    python samples/dsr_vs_lab.py [--out out/dsr_vs_lab] [--temperatures-c 34,58] [--particle-mm 0.5]

Writes ``OUT/dsr_vs_lab.json`` (every row) and ``OUT/dsr_vs_lab.png`` (|G*| and δ of one binder).
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import rheology  # noqa: E402
from asphalt_dem.errors import InputError  # noqa: E402
from asphalt_dem.fileio import save_figure, write_json  # noqa: E402
from asphalt_dem.measurements import load  # noqa: E402
from asphalt_dem.paths import fhwa_dir  # noqa: E402
from dem3d import dsr  # noqa: E402
from dem3d.measured import measured_rows, measured_sweep  # noqa: E402

MODELS = ("burgers", "kelvin:4")


def replicate_scatter(sw):
    """The replicate noise floor (%, °) of a sweep: :func:`rheology.replicate_scatter`, the floor fit, diagnose
    and dsr report (the one rule of :mod:`asphalt_dem.replicates`); (None, None) without replicates."""
    s = rheology.replicate_scatter(sw)
    return (s["G_star_pct"], s["phase_deg"]) if s else (None, None)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out/dsr_vs_lab")
    ap.add_argument("--temperatures-c", default="34,58")
    ap.add_argument("--particle-mm", type=float, default=0.5)
    ap.add_argument("--every", type=int, default=2, help="use every N-th measured frequency (default 2)")
    a = ap.parse_args(argv)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    temps = [float(x) for x in a.temperatures_c.split(",")]
    folder = fhwa_dir()
    lanes = sorted(folder.glob("lane0[1-6].csv"))
    rows, curves = [], {}
    print(f"{'binder':8s} {'T °C':>5s} {'model':9s} {'model |G*| %':>12s} {'model δ °':>9s} "
          f"{'DEM |G*| %':>10s} {'DEM δ °':>8s} {'replicates %/°':>15s} {'n':>3s} {'wall s':>6s}")
    for lane in lanes:
        meas = measured_sweep(lane, "dsr")
        sweep = load([lane]).sweeps["dsr"]
        for T in temps:
            try:
                iso = sweep.subset(measured_rows(meas, T))  # the rows dsr compares with (the same selection)
            except InputError:  # this binder has no isotherm at T
                continue
            scat = replicate_scatter(iso)
            f_all = dsr.measured_curve(meas, T)[0]
            freqs = f_all[:: a.every]
            for model in MODELS:
                fit = rheology.fit(iso, model, seed=0)
                t0 = time.perf_counter()
                res = dsr.sweep(fit.params, freqs, particle=a.particle_mm * 1e-3)
                e = dsr.compare_with_measured(res, meas, T)
                row = dict(binder=lane.stem, temperature_C=T, model=model, params=fit.params,
                           model_G_star_pct=e["model_G_star_pct"], model_phase_deg=e["model_phase_deg"],
                           dem_G_star_pct=e["G_star_pct"], dem_phase_deg=e["phase_deg"],
                           replicate_G_star_pct=scat[0], replicate_phase_deg=scat[1], n_points=e["n_points"],
                           n_particles=res["n_particles"], wall_s=time.perf_counter() - t0)
                rows.append(row)
                write_json(out / "dsr_vs_lab.json", {"rows": rows, "particle_mm": a.particle_mm,  # after every row
                                                     "source": str(folder), "every_nth_frequency": a.every})
                curves[(lane.stem, T, model)] = (res, dsr.measured_curve(meas, T), dsr.Mastic.from_params(fit.params))
                rep = "—" if scat[0] is None else f"{scat[0]:.2f} / {scat[1]:.2f}"
                print(f"{lane.stem:8s} {T:5g} {model:9s} {row['model_G_star_pct']:12.2f} {row['model_phase_deg']:9.2f} "
                      f"{row['dem_G_star_pct']:10.2f} {row['dem_phase_deg']:8.2f} {rep:>15s} {e['n_points']:3d} "
                      f"{row['wall_s']:6.1f}")
    for model in MODELS:
        sel = [r for r in rows if r["model"] == model]
        print(f"mean over {len(sel)} isotherms, {model}: DEM |G*| {np.mean([r['dem_G_star_pct'] for r in sel]):.2f} %, "
              f"δ {np.mean([r['dem_phase_deg'] for r in sel]):.2f}°")
    _plot(curves, lanes[0].stem, temps, out / "dsr_vs_lab.png")
    print(f"-> {out / 'dsr_vs_lab.json'}, {out / 'dsr_vs_lab.png'}")
    return 0


def _plot(curves, binder, temps, path):
    from asphalt_dem.plotting import pyplot

    plt = pyplot()

    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4.4))
    colours = {"burgers": "tab:red", "kelvin:4": "tab:blue"}
    for T in temps:
        for model in MODELS:
            if (binder, T, model) not in curves:
                continue
            res, (fm, Gm, dm), mastic = curves[(binder, T, model)]
            f = [p["frequency_Hz"] for p in res["points"]]
            first = T == temps[0]
            lab = f"DEM, {model} contacts" if first else None
            c = colours[model]
            a1.loglog(f, [p["G_star_Pa"] for p in res["points"]], "o", ms=4, color=c, label=lab)
            a2.semilogx(f, [p["phase_deg"] for p in res["points"]], "o", ms=4, color=c, label=lab)
            mlab = f"fitted {model} (macroscopic)" if first else None
            fd = np.geomspace(fm[0], fm[-1], 200)
            Gd = mastic.G_star(2 * np.pi * fd)
            a1.loglog(fd, np.abs(Gd), "-", lw=0.8, color=c, alpha=0.6, label=mlab)
            a2.semilogx(fd, np.degrees(np.angle(Gd)), "-", lw=0.8, color=c, alpha=0.6, label=mlab)
        a1.loglog(fm, Gm, "ks", mfc="none", ms=5, label="measured (replicate mean)" if T == temps[0] else None)
        a2.semilogx(fm, dm, "ks", mfc="none", ms=5, label="measured (replicate mean)" if T == temps[0] else None)
        for ax, y in ((a1, Gm[-1]), (a2, dm[-1])):
            ax.annotate(f"{T:g} °C", (fm[-1], y), textcoords="offset points", xytext=(6, -3), fontsize=8)
    a1.set(xlabel="frequency (Hz)", ylabel="|G*| (Pa)")
    a2.set(xlabel="frequency (Hz)", ylabel="phase angle δ (°)")
    for ax in (a1, a2):
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(f"virtual DSR against the lab: FHWA PTF {binder}, Burgers vs kelvin:4 contacts "
                 f"({', '.join(f'{t:g}' for t in temps)} °C)")
    fig.tight_layout()
    save_figure(fig, path)
    plt.close(fig)


if __name__ == "__main__":
    sys.exit(main())
