"""Rheology benchmarks and validation tables (prints tables; ``--json OUT`` writes them).

1. Planted-parameter recovery: 50 noisy draws (3 % modulus, 0.4° phase) from every model; per
   parameter the fraction of draws within 2 standard errors of the truth and the ratio of the mean
   reported standard error to the scatter of the estimates.
2. Speed: a 400-point 2s2p1d+tts fit (synthetic) and the 403-point FHWA sweeps.
3. Real data: 2s2p1d+tts on the six FHWA PTF binders against their replicate scatter.
4. MSCR at 64 °C predicted from those fits against the measured MSCR.

Run: ``.venv/bin/python bench/rheology.py [--draws 50] [--json out/bench_rheology.json]``.
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

# this file is named like the package it benchmarks: keep its own folder off the import path
_HERE = os.path.dirname(os.path.abspath(__file__))
sys.path[:] = [p for p in sys.path if os.path.abspath(p or ".") != _HERE]
sys.path.insert(0, os.path.dirname(_HERE))

import numpy as np

import rheology
from asphalt_dem.fileio import write_json
from asphalt_dem.measurements import load
from rheology.mscr import measured_summary, predict
from rheology.synthetic import make_sweep

W = np.logspace(-3, 5, 33)
CASES = {
    "burgers": (dict(Km_Pa=5e6, Cm_Pa_s=1e5, Kk_Pa=3e5, Ck_Pa_s=3e4), dict(omega=W), None),
    "kelvin:2": (dict(Km_Pa=5e6, Cm_Pa_s=2e5, Kk1_Pa=2e6, Ck1_Pa_s=2e3, Kk2_Pa=2e5, Ck2_Pa_s=2e5),
                 dict(omega=W), None),
    "maxwell:3": ({"G1_Pa": 3e6, "tau1_s": 1e-3, "G2_Pa": 1e6, "tau2_s": 1e-1, "G3_Pa": 2e5, "tau3_s": 10.0},
                  dict(omega=W), None),
    "huet-sayegh": (dict(G0_Pa=1e4, Gg_Pa=1e9, delta=3.0, h=0.6, k=0.2, tau_s=1e-3),
                    dict(omega=np.logspace(-4, 8, 41)), None),
    "2s2p1d+tts": (dict(G0_Pa=1e2, Gg_Pa=1e9, delta=3.0, h=0.6, k=0.2, beta=300.0, tau_s=1e-3, C1=19.0, C2_K=92.0),
                   dict(omega=np.logspace(-1, 2, 10), temperatures_C=(-10, 0, 10, 20, 30, 40, 50, 60, 70)), 20.0),
    "cam": (dict(Gg_Pa=1e9, wc_rad_s=10.0, v=0.2, w=0.9), dict(omega=np.logspace(-4, 6, 31)), None),
}
try:
    from asphalt_dem.paths import fhwa_dir

    DATA = fhwa_dir()
except (ImportError, FileNotFoundError):
    DATA = Path("/nonexistent")


def recovery(n_draws, only=None):
    rows = []
    print(f"\n## Planted-parameter recovery ({n_draws} draws, noise 3 % on |G*|, 0.4° on phase)")
    print(f"{'model':12s} {'parameter':10s} {'truth':>10s} {'mean est':>10s} {'within 2 SE':>11s} "
          f"{'SE/scatter':>10s} {'rel SE':>7s}")
    for name, (truth, grid, tref) in CASES.items():
        if only and name not in only:
            continue
        est, se = [], []
        t0 = time.perf_counter()
        for d in range(n_draws):
            sw, m, th = make_sweep(name, truth, seed=1000 + d, tref_C=tref, **grid)
            r = rheology.fit(sw, name, tref_C=tref, seed=d)
            est.append(r.theta)
            se.append(r.stderr_arr)
        wall = (time.perf_counter() - t0) / n_draws
        est, se = np.array(est), np.array(se)
        cover = np.mean(np.abs(est - th) <= 2 * se, axis=0)
        ratio = np.nanmean(se, axis=0) / est.std(axis=0, ddof=1)
        for k, pn in enumerate(m.param_names):
            rows.append({"model": name, "param": pn, "truth": float(th[k]), "mean": float(est[:, k].mean()),
                         "within_2se": float(cover[k]), "se_over_scatter": float(ratio[k]),
                         "rel_se": float(np.nanmean(se[:, k]) / abs(th[k])), "n_points": sw.n,
                         "fit_s": wall})
            print(f"{name:12s} {pn:10s} {th[k]:10.4g} {est[:, k].mean():10.4g} {cover[k]:11.2f} {ratio[k]:10.2f} "
                  f"{rows[-1]['rel_se']:7.3f}")
        print(f"{'':12s} ({sw.n} points, {wall:.3f} s per fit)")
    from scipy.stats import binom

    p95 = 0.9545  # nominal coverage of ±2 SE
    for r in rows:
        k = int(round(r["within_2se"] * n_draws))
        r["binom_p"] = float(binom.cdf(k, n_draws, p95))  # chance of ≤ k covered draws if the SE are exact
    n_low = sum(r["within_2se"] < 0.9 for r in rows)
    pooled = float(np.mean([r["within_2se"] for r in rows]))
    ratio_ok = all(1 / 1.5 <= r["se_over_scatter"] <= 1.5 for r in rows)
    worst = min(rows, key=lambda r: r["binom_p"])
    print(f"pooled coverage of ±2 SE over {len(rows)} parameters × {n_draws} draws: {pooled:.3f} (nominal {p95:.3f})")
    print(f"parameters below 90 %: {n_low} of {len(rows)} (with exact SEs each has a "
          f"{binom.cdf(int(0.9 * n_draws) - 1, n_draws, p95):.0%} chance of that); lowest binomial p: "
          f"{worst['binom_p']:.3f} ({worst['model']} {worst['param']})")
    print(f"SE/scatter within [1/1.5, 1.5] for every parameter: {ratio_ok}")
    ok = ratio_ok and worst["binom_p"] > 0.01
    return rows, ok


def speed(repeat=5):
    print("\n## Speed (wall time per fit; noisy where the machine is shared)")
    truth, _, _ = CASES["2s2p1d+tts"]
    sw, _, _ = make_sweep("2s2p1d+tts", truth, seed=1, tref_C=20.0, omega=np.logspace(-1, 2, 40),
                          temperatures_C=(-10, 0, 10, 20, 30, 40, 50, 60, 70, 80))
    rows = []
    cases = [("synthetic 2s2p1d+tts", sw)]
    if DATA.exists():
        cases.append(("FHWA lane01 2s2p1d+tts", load(DATA / "lane01.csv").sweep))
    print(f"{'case':26s} {'points':>6s} {'starts':>6s} {'median s':>9s} {'min s':>7s} {'nfev':>6s}")
    for label, s in cases:
        for starts in (1, 4):
            ts = []
            for _ in range(repeat):
                t0 = time.perf_counter()
                r = rheology.fit(s, "2s2p1d+tts", tref_C=20.0 if label.startswith("syn") else None, n_starts=starts)
                ts.append(time.perf_counter() - t0)
            nfev = sum(x.get("nfev", 0) for x in r.starts)
            rows.append({"case": label, "n_points": s.n, "n_starts": starts, "median_s": float(np.median(ts)),
                         "min_s": float(np.min(ts)), "nfev": nfev})
            print(f"{label:26s} {s.n:6d} {starts:6d} {np.median(ts):9.3f} {np.min(ts):7.3f} {nfev:6d}")
    return rows


def fhwa():
    rows, mrows = [], []
    if not DATA.exists():
        print("FHWA data not found; skipped")
        return rows, mrows
    print("\n## FHWA PTF binders, 2s2p1d+tts (criterion: |G*| error ≤ 1.5·scatter + 1, phase ≤ 1.5°)")
    print(f"{'binder':7s} {'pts':>4s} {'|G*| err %':>10s} {'scatter %':>9s} {'limit %':>8s} {'phase °':>8s} "
          f"{'C1':>6s} {'C2 K':>6s} {'KK ok':>5s} {'pass':>5s}")
    for lane in range(1, 7):
        if not (DATA / f"lane{lane:02d}.csv").exists():
            continue
        sw = load(DATA / f"lane{lane:02d}.csv").sweep
        r = rheology.fit(sw, "2s2p1d+tts")
        sc = rheology.replicate_scatter(sw)
        lim = 1.5 * sc["G_star_pct"] + 1.0
        kk = rheology.kk_check(sw).ok
        ok = r.error["G_star_pct"] <= lim and r.error["phase_deg"] <= 1.5
        rows.append({"binder": f"lane{lane:02d}", "n_points": sw.n, "G_star_pct": r.error["G_star_pct"],
                     "phase_deg": r.error["phase_deg"], "scatter_pct": sc["G_star_pct"],
                     "scatter_phase_deg": sc["phase_deg"], "limit_pct": lim, "pass": ok, "kk_ok": kk,
                     "params": r.params, "tref_C": r.tref_C})
        print(f"lane{lane:02d} {sw.n:4d} {r.error['G_star_pct']:10.2f} {sc['G_star_pct']:9.2f} {lim:8.2f} "
              f"{r.error['phase_deg']:8.2f} {r.params['C1']:6.2f} {r.params['C2_K']:6.1f} {str(kk):>5s} {str(ok):>5s}")
        p = predict(r)
        meas = measured_summary(load(DATA / f"mscr_lane{lane:02d}.csv").mscr)
        for lv, mm in zip(p["levels"], meas):
            mrows.append({"binder": f"lane{lane:02d}", "stress_kPa": lv["stress_kPa"],
                          "R_pred": lv["recovery_pct"], "R_meas": mm["recovery_pct"],
                          "Jnr_pred": lv["Jnr_1_kPa"], "Jnr_meas": mm["Jnr_1_kPa"]})
    print("\n## MSCR at 64 °C predicted from the 2s2p1d+tts fits (linear viscoelastic) vs measured")
    print(f"{'binder':7s} {'kPa':>4s} {'R pred %':>8s} {'R meas %':>8s} {'Jnr pred':>9s} {'Jnr meas':>9s} {'ratio':>6s}")
    for m in mrows:
        print(f"{m['binder']:7s} {m['stress_kPa']:4g} {m['R_pred']:8.2f} {m['R_meas']:8.2f} {m['Jnr_pred']:9.4f} "
              f"{m['Jnr_meas']:9.4f} {m['Jnr_pred'] / m['Jnr_meas']:6.2f}")
    return rows, mrows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--draws", type=int, default=50)
    ap.add_argument("--json", help="write the tables as JSON")
    ap.add_argument("--skip-recovery", action="store_true")
    ap.add_argument("--models", nargs="*", help="only these recovery cases")
    ap.add_argument("--recovery-only", action="store_true")
    a = ap.parse_args(argv)
    out = {}
    if not a.skip_recovery:
        out["recovery"], out["recovery_ok"] = recovery(a.draws, a.models)
    if a.recovery_only:
        return
    out["speed"] = speed()
    out["fhwa"], out["mscr"] = fhwa()
    if a.json:
        write_json(a.json, out)


if __name__ == "__main__":
    main()
