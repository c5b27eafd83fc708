"""Benchmark: does the ITT answer depend on the quasi-static time scaling? (project rule: explicit DEM of slow tests
uses time/mass scaling, reports it, and shows the answer insensitive to it)

The explicit ITT runs the plates ``time_scale`` × faster than the lab (viscosities ÷ time_scale, so Deborah
numbers are the lab's); the factor is set by ``steps_to_reference``, the steps for a plate travel of 1 % of the
diameter. dem2d's default rule is max(20,000, 500 × disks across); the diagnosis (``diagnose.dem.protocol``
``ITT_STEPS_TO_REFERENCE``) may run fewer. This benchmark runs the 9 specimens of ``bench/diagnose_dem.py``
(3 RAP contents × 3 replicates, planted stiffness × 0.6, strength × 1.4, ``interface:rap`` × 0.4 on sheng2020,
the diagnosis' settings) at several values and prints, per value, each specimen's peak load and displacement at
peak, and their mean paired change against dem2d's default rule, with the spread of those changes.

A bonded lattice breaks bond by bond: any perturbation (even a 0.3 % change of the rate, the ``jitter`` row)
moves a crack path and the peak by a few %; a scaling is harmless where its changes are no larger than that
jitter (mean within ~2 SE of zero, spread like the jitter's).

    python -u bench/itt_scaling.py [--disks 3000 | --disks 0] [--steps 28750,20000,14000,10000,7000] [--json OUT.json]
"""
from __future__ import annotations

import argparse
import math
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

_HERE = str(Path(__file__).resolve().parent)
sys.path[:] = [p for p in sys.path if os.path.abspath(p or ".") != _HERE]
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

PLANT = {"stiffness": math.log(0.6), "strength": math.log(1.4), "rap_mortar_strength": math.log(0.4)}
RAP = (10.0, 25.0, 40.0)
#: plate travels (fraction of the diameter) where the pre-peak load is read
PRE_TRAVEL = (0.0005, 0.001)


def _items(disks, replicates=3):
    """(D, [(id, Specimen, conditions)]): ``disks`` = 0: the DEM diagnose tests' set (tests/diagnose/_dem_sets.py:
    22 mm discs, ~380 disks, RAP 0/10/20/30/40 % × 2); else bench/diagnose_dem.py's 9 specimens of ~``disks``."""
    if disks == 0:
        from dem2d.fixture import make_disc_specimen

        return 22.0, [(f"r{rap:g}-{k}", make_disc_specimen(22.0, 0.5, rap_pct=rap, seed=100 + int(rap) + k,
                                                            grain_mm=(1.5, 3.5), thickness_mm=50), {"rap_pct": rap})
                      for rap in (0.0, 10.0, 20.0, 30.0, 40.0) for k in range(2)]
    sys.path.insert(0, _HERE)
    from diagnose_dem import _specimens  # the benchmark's own specimens

    return _specimens(disks, replicates)


def _one(args):
    disks, idx, steps = args
    import numpy as np

    from dem2d.params import load_params
    from diagnose.dem.fitting import Model
    from diagnose.dem.protocol import Dataset, MeasuredSpecimen, _simulate_itt, specimen_hash

    D, items = _items(disks)
    sid, sp, cd = items[idx]
    mss = [MeasuredSpecimen(i, np.zeros(2), np.ones(2), c, {}, "", [], s, "", specimen_hash(s)) for i, s, c in items]
    m = Model(["stiffness", "strength", "interface:rap"], Dataset("itt", mss, ["rap_pct"]))
    p = m.resolved(load_params(), np.array([PLANT.get(n, q.null) for n, q in zip(m.names, m.params)]), cd)
    st = {"test": "itt", "scale": 1.0, "diameter_lab_mm": D, "thickness_mm": float(sp.thickness_mm),
          "rate_lab_mm_min": 50.0, "rate_dem_mm_min": 50.0, "stop_fraction": 0.55, "max_travel_fraction": 0.05,
          "itt_options": {"steps_to_reference": int(steps)}}
    c0 = time.process_time()
    r = _simulate_itt(sp, p, st)
    d, f = np.asarray(r["displacement_mm"]), np.asarray(r["load_kN"])
    # the pre-peak response (what a stiffness factor is fitted to; smooth, before bonds break): the load at fixed
    # plate travels of 0.05 % and 0.1 % of the diameter
    pre = [float(np.interp(q * D, d, f)) for q in PRE_TRAVEL]
    return {"specimen": sid, "steps_to_reference": int(steps), "peak_load_kN": r["peak_load_kN"], "pre_load_kN": pre,
            "displacement_at_peak_mm": r["displacement_at_peak_mm"], "steps": r["steps"],
            "end_mm": r["displacement_mm"][-1], "cpu_s": time.process_time() - c0, "n_disks": r["n_disks"]}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--disks", type=int, default=3000, help="disks per specimen, about (0: the DEM diagnose tests' "
                                                          "set of ten 22 mm discs)")
    ap.add_argument("--steps", default=None, help="steps per 1 %% travel to compare (default: dem2d's rule, "
                                                  "its +0.3 %% jitter control, 20000, 14000, 10000, 7000)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--json")
    a = ap.parse_args()
    import numpy as np

    D, items = _items(a.disks)
    n_across = D / (2 * 0.5)  # 0.5 mm disks
    default = int(max(20000, 500 * n_across))  # dem2d.itt.IttRun's rule
    steps = [int(s) for s in a.steps.split(",")] if a.steps else [default, int(round(default * 1.003)), 20000,
                                                                  14000, 10000, 7000]
    if default not in steps:
        steps = [default] + steps
    load0 = os.getloadavg()
    t0 = time.perf_counter()
    # interleaved: each specimen at every value in turn, so every value sees the same machine load over time
    jobs = [(a.disks, i, s) for i in range(len(items)) for s in steps]
    with ProcessPoolExecutor(a.workers) as ex:
        res = list(ex.map(_one, jobs))
    wall = time.perf_counter() - t0
    by = {(r["specimen"], r["steps_to_reference"]): r for r in res}
    ids = [sid for sid, _, _ in items]
    print(f"{len(items)} specimens of ~{res[0]['n_disks']} disks (D = {D} mm), dem2d's default rule "
          f"{default} steps per 1 % travel; {len(jobs)} runs, {wall:.1f} s wall on {a.workers} processes; load "
          f"average {'/'.join(f'{x:.1f}' for x in load0)} -> {'/'.join(f'{x:.1f}' for x in os.getloadavg())} "
          "(a shared machine)")
    print(f"{'steps/1%':>9} {'time scale x':>12} {'mean peak kN':>12} {'dPeak % mean±SE (SD)':>23} "
          f"{'mean d_pk mm':>12} {'dD_pk % mean±SE (SD)':>23} "
          + " ".join(f"{f'dF@{100 * q:g}%D % mean±SE':>20}" for q in PRE_TRAVEL) + f" {'CPU s/run':>9}")
    rows = []
    for s in steps:
        pk = np.array([by[(i, s)]["peak_load_kN"] for i in ids])
        dp = np.array([by[(i, s)]["displacement_at_peak_mm"] for i in ids])
        pk0 = np.array([by[(i, default)]["peak_load_kN"] for i in ids])
        dp0 = np.array([by[(i, default)]["displacement_at_peak_mm"] for i in ids])
        e_pk, e_dp = 100 * (pk / pk0 - 1), 100 * (dp / dp0 - 1)
        cpu = float(np.mean([by[(i, s)]["cpu_s"] for i in ids]))
        e_pre = [100 * (np.array([by[(i, s)]["pre_load_kN"][q] for i in ids])
                        / np.array([by[(i, default)]["pre_load_kN"][q] for i in ids]) - 1) for q in range(len(PRE_TRAVEL))]
        n = len(ids)
        row = {"steps_to_reference": s, "time_scale_vs_default": default / s, "mean_peak_load_kN": float(pk.mean()),
               "peak_change_pct_mean": float(e_pk.mean()), "peak_change_pct_sd": float(e_pk.std(ddof=1)),
               "mean_displacement_at_peak_mm": float(dp.mean()), "dpeak_change_pct_mean": float(e_dp.mean()),
               "dpeak_change_pct_sd": float(e_dp.std(ddof=1)), "cpu_s_per_run": cpu,
               "pre_load_change_pct_mean": [float(e.mean()) for e in e_pre],
               "pre_load_change_pct_sd": [float(e.std(ddof=1)) for e in e_pre],
               "pre_travel_fraction_of_diameter": list(PRE_TRAVEL),
               "label": "dem2d default" if s == default else ("jitter control" if s == int(round(default * 1.003))
                                                               else "")}
        rows.append(row)
        se_p, se_d = row["peak_change_pct_sd"] / math.sqrt(n), row["dpeak_change_pct_sd"] / math.sqrt(n)
        print(f"{s:>9d} {default / s:>12.2f} {pk.mean():>12.3f} "
              f"{e_pk.mean():>+8.1f}±{se_p:<4.1f} ({row['peak_change_pct_sd']:4.1f}) {dp.mean():>12.4f} "
              f"{e_dp.mean():>+8.1f}±{se_d:<4.1f} ({row['dpeak_change_pct_sd']:4.1f}) "
              + " ".join(f"{e.mean():>+13.2f}±{e.std(ddof=1) / math.sqrt(n):<6.2f}" for e in e_pre)
              + f" {cpu:>9.2f}  {row['label']}")
    if a.json:
        from asphalt_dem.fileio import write_json

        write_json(a.json, {"diameter_mm": D, "default_steps_to_reference": default, "wall_s": wall,
                            "load_average_start": load0, "load_average_end": os.getloadavg(), "rows": rows,
                            "runs": res})
    return 0


if __name__ == "__main__":
    sys.exit(main())
