"""Heavier verification studies (run by ``bench/dem3d.py``; each prints a table and returns rows).

* :func:`convergence` — homogeneous Burgers DSR at several particle sizes: error of the analytic
  lattice factor (no calibration) and of the once-calibrated one, at 0.01–10 Hz;
* :func:`law_comparison` — the embedded Burgers contact and the compliance-linear contact on the
  same specimen: where they differ;
* :func:`scaling_check` — the same frequency at two mass scalings.
"""
from __future__ import annotations

import numpy as np

from . import dsr

P = {"Km_Pa": 2.0e7, "Cm_Pa_s": 4.0e7, "Kk_Pa": 1.0e6, "Ck_Pa_s": 5.0e6}
FREQS = (0.01, 0.1, 1.0, 10.0)


def _errors(out):
    return [(p["frequency_Hz"], 100 * (p["G_star_Pa"] / a["G_star_Pa"] - 1), p["phase_deg"] - a["phase_deg"])
            for p, a in zip(out["points"], out["analytic"])]


def convergence(sizes_mm=(0.5, 0.333, 0.25), freqs=FREQS, params=P):
    rows = []
    print(f"{'particle mm':>11s} {'n':>6s} {'calibrated':>10s} {'f Hz':>6s} {'|G*| err %':>10s} {'δ err °':>8s} {'wall s':>7s}")
    for s in sizes_mm:
        for cal in (False, True):
            out = dsr.sweep(params, freqs, particle=s * 1e-3, calibrate=cal)
            for f, eg, ed in _errors(out):
                rows.append(dict(particle_mm=s, n_particles=out["n_particles"], calibrated=cal, frequency_Hz=f,
                                 G_star_error_pct=eg, phase_error_deg=ed, wall_s=out["wall_s"]))
                print(f"{s:11.3f} {out['n_particles']:6d} {str(cal):>10s} {f:6g} {eg:10.3f} {ed:8.3f} {out['wall_s']:7.1f}")
    return rows


def law_comparison(particle_mm=0.4, freqs=FREQS, params=P):
    rows = []
    outs = {law: dsr.sweep(params, freqs, particle=particle_mm * 1e-3, law=law)
            for law in ("burgers", "compliance-linear")}
    print(f"{'f Hz':>6s} {'model |G*|':>11s} {'burgers':>11s} {'compl-lin':>11s} {'model δ':>8s} {'burgers δ':>9s} {'compl-lin δ':>11s}")
    for i, f in enumerate(freqs):
        a = outs["burgers"]["analytic"][i]
        b = outs["burgers"]["points"][i]
        c = outs["compliance-linear"]["points"][i]
        rows.append(dict(frequency_Hz=f, analytic_G_Pa=a["G_star_Pa"], burgers_G_Pa=b["G_star_Pa"],
                         compliance_linear_G_Pa=c["G_star_Pa"], analytic_phase_deg=a["phase_deg"],
                         burgers_phase_deg=b["phase_deg"], compliance_linear_phase_deg=c["phase_deg"]))
        print(f"{f:6g} {a['G_star_Pa']:11.4g} {b['G_star_Pa']:11.4g} {c['G_star_Pa']:11.4g} "
              f"{a['phase_deg']:8.2f} {b['phase_deg']:9.2f} {c['phase_deg']:11.2f}")
    return rows


def scaling_check(particle_mm=0.5, f=0.01, ratios=(0.2, 0.1), params=P):
    rows = []
    for r in ratios:
        out = dsr.sweep(params, [f], particle=particle_mm * 1e-3, omega_ratio=r)
        p = out["points"][0]
        rows.append(dict(omega_ratio=r, mass_scale=out["scaling"]["mass_scale"][f"{f:g}"],
                         G_star_Pa=p["G_star_Pa"], phase_deg=p["phase_deg"], steps=out["steps"]))
        print(f"omega/omega1 = {r}: mass scale {rows[-1]['mass_scale']:.3g}, |G*| {p['G_star_Pa']:.5g} Pa, "
              f"δ {p['phase_deg']:.3f}°, {out['steps']} steps")
    return rows


def filler_trends(particle_mm=0.4, freqs=FREQS, params=P, plot=None,
                  cases=((0.0, 0.0), (0.15, 0.0), (0.3, 0.0), (0.0, 0.15), (0.0, 0.3))):
    """|G*| and δ against frequency for limestone and crumb-rubber volume fractions (Vignali trends)."""
    rows, outs = [], []
    print(f"{'limestone':>9s} {'rubber':>6s} " + " ".join(f"{f:>8g}Hz |G*|   δ" for f in freqs))
    for lime, rub in cases:
        out = dsr.sweep({**params, "filler_volume_fraction": lime, "rubber_volume_fraction": rub}, freqs,
                        particle=particle_mm * 1e-3)
        outs.append((lime, rub, out))
        for p in out["points"]:
            rows.append(dict(limestone=lime, rubber=rub, frequency_Hz=p["frequency_Hz"], G_star_Pa=p["G_star_Pa"],
                             phase_deg=p["phase_deg"], wall_s=out["wall_s"]))
        print(f"{lime:9.2f} {rub:6.2f} " + " ".join(f"{p['G_star_Pa']:11.4g} {p['phase_deg']:5.1f}" for p in out["points"]))
    if plot:
        from asphalt_dem.plotting import pyplot

        plt = pyplot()

        from asphalt_dem.fileio import save_figure

        fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 4))
        for lime, rub, out in outs:
            f = [p["frequency_Hz"] for p in out["points"]]
            lab = "bitumen only" if not (lime or rub) else (f"limestone {lime:.0%}" if lime else f"rubber {rub:.0%}")
            ls = "-o" if not rub else "--s"
            a1.loglog(f, [p["G_star_Pa"] for p in out["points"]], ls, label=lab)
            a2.semilogx(f, [p["phase_deg"] for p in out["points"]], ls, label=lab)
        a1.set_xlabel("frequency (Hz)")
        a1.set_ylabel("|G*| (Pa)")
        a2.set_xlabel("frequency (Hz)")
        a2.set_ylabel("phase angle δ (°)")
        for a in (a1, a2):
            a.grid(alpha=0.3, which="both")
            a.legend(fontsize=8)
        fig.suptitle("virtual DSR of mastics: limestone filler stiffens, crumb rubber lowers the phase angle")
        save_figure(fig, plot)
    return rows
