"""Benchmark: does the calibration's reported uncertainty cover the truth? (``asphalt-dem calibrate``, #12)

Engine-made ITT sets (small lattice discs as in tests/diagnose/_dem_sets.py: 22 mm of 0.5 mm disks, ~380 disks,
RAP 0 % and 40 %, two replicates each) with planted ``stiffness`` and ``strength`` factors and 2 % of
specimen-to-specimen load scatter (one seed per set) are calibrated from sheng2020 by each method:

* ``lm``: the matched start, the jitter probe, Levenberg–Marquardt on finite-difference Jacobians and the
  covariance of :meth:`Fit.covariance` (classical / clustered sandwich + jitter term) — the method before;
* ``surface``: the matched start, the jitter probe and :func:`diagnose.dem.fitting.surrogate_fit` (a local
  linear response surface through every run, its own covariance) — what ``calibrate`` does now.

For each fit and factor: z = (ln f̂ − ln f*) / SE (SE in ln units, what the fit reports); a reported uncertainty
that is honest gives RMS z ≈ 1, |z| ≤ 1 in ~68 % and |z| ≤ 2 in ~95 % of the fits. Printed: one row per fit
(factors ± SE, z, correlation, runs asked per specimen) and the coverage per method. ``runs asked`` counts
cache hits too (the methods share one run cache, so the later method finds the planted runs and the matched
start already made; the count is what a cold calibration would run).

    python bench/calibration_coverage.py [--cases 1.5:0.75,0.6:1.4,...] [--seeds 1,2] [--methods lm,surface]
                                         [--workers 2] [--cache DIR] [--json OUT.json]
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from pathlib import Path

_HERE = str(Path(__file__).resolve().parent)
sys.path[:] = [p for p in sys.path if os.path.abspath(p or ".") != _HERE]
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

CASES = ("1.5:0.75,0.6:1.4,0.8:1.2,1.25:0.85,0.7:0.9,1.3:1.25,1.6:1.0,1.4:1.3,1.15:0.7,0.9:0.75,0.65:1.1,0.75:1.5,"
         "1.1:1.45,0.95:1.3,1.45:1.1,0.85:0.95,1.2:1.15,1.05:0.8")
SUBSET = (("r0-0", 0.0, 100), ("r0-1", 0.0, 101), ("r40-0", 40.0, 140), ("r40-1", 40.0, 141))


def _items():
    from dem2d.fixture import make_disc_specimen

    return [(sid, make_disc_specimen(22.0, 0.5, rap_pct=rap, seed=seed, grain_mm=(1.5, 3.5), thickness_mm=50),
             {"rap_pct": rap}) for sid, rap, seed in SUBSET]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cases", default=CASES, help="planted stiffness:strength factors, comma-separated")
    ap.add_argument("--seeds", default="1", help="scatter seeds (the jitter of the planted runs, the larger part "
                    "of the error, is drawn once per planted case: more cases, not more seeds, make independent draws)")
    ap.add_argument("--methods", default="lm,surface")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--cache", default=None, help="run cache folder (default: bench/results/coverage-cache)")
    ap.add_argument("--json", default=None)
    a = ap.parse_args(argv)

    import numpy as np

    from dem2d.params import load_params
    from diagnose.dem import Runner, calibrate, make_itt_set
    from diagnose.dem.protocol import read_itt_curves
    from imaging.specimen_io import save_specimen

    root = Path(__file__).resolve().parents[1] / "bench" / "results"
    cache = Path(a.cache) if a.cache else root / "coverage-cache"
    work = root / "coverage"
    (work / "spec").mkdir(parents=True, exist_ok=True)
    items = _items()
    for sid, spec, _ in items:
        save_specimen(work / "spec" / f"{sid}.npz", spec)
    start = load_params()
    cases = [tuple(float(v) for v in c.split(":")) for c in a.cases.split(",")]
    seeds = [int(s) for s in a.seeds.split(",")]
    methods = a.methods.split(",")
    load0 = os.getloadavg()
    rows = []
    names = ("stiffness", "strength")
    t_all = time.perf_counter()
    with Runner(cache=str(cache), n_workers=a.workers, progress=False) as runner:
        for ks, kt in cases:
            for seed in seeds:
                path = work / f"curves_{ks:g}_{kt:g}_s{seed}.csv"
                make_itt_set(items, start, runner, tokens=list(names), values={"stiffness": math.log(ks),
                             "strength": math.log(kt)}, scatter=0.02, seed=seed, path=path)
                for meth in methods:
                    before = dict(runner.stats)
                    t0 = time.perf_counter()
                    ds = read_itt_curves(path, work / "spec")
                    cal = calibrate(None, dataset=ds, params=start, runner=runner, method=meth, progress=False)
                    wall = time.perf_counter() - t0
                    j = cal.to_json()
                    asked = (runner.stats["runs"] + runner.stats["cache_hits"] - before["runs"] - before["cache_hits"])
                    sd = j["stderr_fitted_units"]
                    row = {"planted": {"stiffness": ks, "strength": kt}, "seed": seed, "method": meth,
                           "factors": j["factors"], "stderr": j["stderr"], "stderr_fitted_units": sd,
                           "z": {n: (math.log(j["factors"][n]) - math.log(v)) / sd[n]
                                 for n, v in (("stiffness", ks), ("strength", kt))},
                           "correlation": j["correlation"]["matrix"][0][1],
                           "runs_per_specimen": asked / len(items), "new_runs": runner.stats["runs"] - before["runs"],
                           "wall_s": round(wall, 1), "message": j["message"],
                           "uncertainty": {k: v for k, v in j.get("uncertainty", {}).items()
                                           if k in ("method", "data_term", "runs_in_surface", "dof", "info_kept")}}
                    rows.append(row)
                    print(f"{ks:5.2f} {kt:5.2f} s{seed} {meth:8s} "
                          + "  ".join(f"{n[:5]} {j['factors'][n]:.3f}±{j['stderr'][n]:.3f} z {row['z'][n]:+5.2f}"
                                      for n in names)
                          + f"  corr {row['correlation']:+.2f}  runs/specimen {row['runs_per_specimen']:.1f}"
                          + f"  {row['uncertainty'].get('data_term', '')} {row['uncertainty'].get('info_kept', '')}", flush=True)
    summary = {}
    print("\ncoverage of the truth by the reported uncertainty (Gaussian: |z|<=1 68 %, |z|<=2 95 %)")
    print(f"{'method':8s} {'factor':9s} {'fits':>4s} {'RMS z':>6s} {'|z|<=1':>7s} {'|z|<=2':>7s} {'max|z|':>7s} "
          f"{'runs/spec':>9s}")
    for meth in methods:
        rr = [r for r in rows if r["method"] == meth]
        for n in names + ("both",):
            z = np.array([r["z"][m] for r in rr for m in (names if n == "both" else (n,))])
            s = {"fits": len(rr), "rms_z": float(np.sqrt(np.mean(z ** 2))), "within_1": float(np.mean(np.abs(z) <= 1)),
                 "within_2": float(np.mean(np.abs(z) <= 2)), "max_abs_z": float(np.max(np.abs(z))),
                 "runs_per_specimen": float(np.mean([r["runs_per_specimen"] for r in rr]))}
            summary[f"{meth}:{n}"] = s
            print(f"{meth:8s} {n:9s} {s['fits']:4d} {s['rms_z']:6.2f} {100 * s['within_1']:6.0f}% "
                  f"{100 * s['within_2']:6.0f}% {s['max_abs_z']:7.2f} {s['runs_per_specimen']:9.1f}")
    load1 = os.getloadavg()
    print(f"\nwall {time.perf_counter() - t_all:.0f} s; load average before {load0[0]:.1f}, after {load1[0]:.1f} "
          f"(a shared machine)")
    if a.json:
        Path(a.json).write_text(json.dumps({"rows": rows, "summary": summary, "cases": a.cases, "seeds": seeds,
                                            "load_before": load0, "load_after": load1}, indent=1))


if __name__ == "__main__":
    main()
