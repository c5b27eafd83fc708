"""``--dem dynmod`` on engine-made hidden sets: one planted ``mortar:COL`` trend, and null sets, each made on a prism
the diagnosis never sees.

    python bench/diagnose_dem_dynmod.py [--planted-seeds 2] [--null-seeds 4] [--size-mm 16,16,24] [--element-mm 2]
                                        [--scatter 0.03] [--workers 2] [--json OUT.json]

Every set: rejuvenator_pct 0/5/10 % × 2 replicate specimens (6 sweeps), 5 frequencies 0.1–25 Hz at 20 °C, a
kelvin:3 mastic in a prism with 35 % of 2–4 mm aggregates; the "lab" sweeps are the engine's on a prism whose
aggregates are placed by seed 100 + s (the diagnosis runs on seed 0: the specimen it fits is not the one that made
the data), each sweep's |E*| × exp(N(0, --scatter)) (the specimen's own factor, air voids and the aggregates'
arrangement), 0.5 % per point and 0.2° of phase noise, and the hidden base factors drawn per set (stiffness
e^N(0, 0.3), viscosity e^N(0, 0.5)). Planted: ``mortar:rejuvenator_pct`` with a = −0.015, b = −0.04 per % (the mastic's
springs × 0.93 … 1.08 and dashpots × 0.82 … 1.22 over 0–10 %, |E*| about ±8 % at the ends). Prints one row per set:
what was named, the fitted against the planted a, b (± SE), the |E*| and phase errors of the calibrated base and the
final model against the replicate scatter, the runs made and the wall time; ``--json`` writes the rows.

No measured dynamic-modulus data exist in ../shared (papers/TABLES.md has the capsule study's |E*| *reductions*, not a
sweep; the FHWA PTF folders hold IDEAL-CT curves and binder DSR sweeps): this bench is engine-made only.
A benchmark, not a test (a few minutes on 2 shared cores).
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

START = {"Km_Pa": 3.0e10, "Cm_Pa_s": 3e10, "Kk1_Pa": 4e10, "Ck1_Pa_s": 4e8, "Kk2_Pa": 2e10, "Ck2_Pa_s": 2e9,
         "Kk3_Pa": 8e9, "Ck3_Pa_s": 8e9, "aggregate_fraction": 0.35, "gradation_mm": {"2": 0, "4": 100}}
FREQS = (0.1, 0.5, 2.0, 8.0, 25.0)
ITEMS = [(f"r{a}-{k}", {"rejuvenator_pct": float(a)}) for a in (0, 5, 10) for k in range(2)]
PLANT = {"mortar_rejuvenator_pct_a": -0.015, "mortar_rejuvenator_pct_b": -0.04}


def one(kind, seed, a, runner, tmp):
    import numpy as np

    from diagnose.dem.dynmod import make_dynmod_set, read_dynmod_sweeps
    from diagnose.dem.ladder import diagnose_dem

    rng = np.random.default_rng(1000 + seed)
    base = {"stiffness": float(rng.normal(0, 0.3)), "viscosity": float(rng.normal(0, 0.5))}
    tokens = ["stiffness", "viscosity"] + (["mortar:rejuvenator_pct"] if kind == "planted" else [])
    values = dict(base, **(PLANT if kind == "planted" else {}))
    path = Path(tmp) / f"{kind}-{seed}.csv"
    r0 = dict(runner.stats)
    t0 = time.perf_counter()
    make_dynmod_set(ITEMS, START, runner, tokens=tokens, values=values, frequencies_Hz=FREQS, size_mm=a.size,
                    element_mm=a.element_mm, prism_seed=100 + seed, scatter=a.scatter, seed=seed, path=path)
    ds = read_dynmod_sweeps(path, n_frequencies=len(FREQS), size_mm=a.size, element_mm=a.element_mm, seed=0,
                            params=START)
    d = diagnose_dem(dataset=ds, params=START, runner=runner)
    out = d.to_json()
    wall = time.perf_counter() - t0
    f = out.get("final_factors", {})
    sd = out["steps"][-1].get("stderr", {})
    e0, e1, nz = out["steps"][0]["error"], out["final_error"], out["noise"]
    row = {"set": f"{kind} {seed}", "planted": tokens[2:] or [], "named": out["missing"],
           "hidden_base": {k: math.exp(v) for k, v in base.items()},
           "fitted_base": {k: f.get(k) for k in ("stiffness", "viscosity")},
           "fitted": {k: (f.get(k), sd.get(k)) for k in PLANT if k in f}, "planted_values": PLANT if kind == "planted" else {},
           "base_error": e0, "final_error": e1, "scatter": {"G_star_pct": nz["G_star_pct"], "phase_deg": nz["phase_deg"]},
           "runs": runner.stats["runs"] - r0["runs"], "cache_hits": runner.stats["cache_hits"] - r0["cache_hits"],
           "wall_s": round(wall, 1), "ok": out["missing"] == tokens[2:]}
    return row


def main(argv=None):
    from diagnose.dem import Runner

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--planted-seeds", type=int, default=2)
    ap.add_argument("--null-seeds", type=int, default=4)
    ap.add_argument("--size-mm", default="16,16,24")
    ap.add_argument("--element-mm", type=float, default=2.0)
    ap.add_argument("--scatter", type=float, default=0.03, help="specimen-to-specimen |E*| scatter (SD of ln)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--json", default=None)
    a = ap.parse_args(argv)
    a.size = tuple(float(x) for x in a.size_mm.split(","))
    rows = []
    t0 = time.perf_counter()
    print(f"prism {a.size_mm} mm, {a.element_mm:g} mm elements; 6 sweeps x {len(FREQS)} frequencies; scatter "
          f"{100 * a.scatter:g} %; planted mortar:rejuvenator_pct a={PLANT['mortar_rejuvenator_pct_a']}, "
          f"b={PLANT['mortar_rejuvenator_pct_b']} per %", flush=True)
    hdr = (f"{'set':<10} {'named':<26} {'a fitted (planted)':<24} {'b fitted (planted)':<24} "
           f"{'|E*| % base->final (scatter)':<30} {'phase ° base->final (scatter)':<30} {'runs':>5} {'wall s':>7}")
    print(hdr)
    with tempfile.TemporaryDirectory() as tmp, Runner(cache=None, n_workers=a.workers, progress=False) as runner:
        sets = [("planted", s) for s in range(a.planted_seeds)] + [("null", s) for s in range(a.null_seeds)]
        for kind, seed in sets:
            r = one(kind, seed, a, runner, tmp)
            rows.append(r)

            def ab(k):
                v = r["fitted"].get(k)
                if not v or v[0] is None:
                    return "-"
                return f"{v[0]:+.4f} ± {v[1]:.4f} ({PLANT[k]:+.3f})"

            e0, e1, nz = r["base_error"], r["final_error"], r["scatter"]
            print(f"{r['set']:<10} {','.join(r['named']) or '[]':<26} {ab('mortar_rejuvenator_pct_a'):<24} "
                  f"{ab('mortar_rejuvenator_pct_b'):<24} "
                  f"{e0['G_star_pct']:6.2f} -> {e1['G_star_pct']:5.2f} ({nz['G_star_pct']:.2f})".ljust(31)
                  + f"{e0['phase_deg']:6.2f} -> {e1['phase_deg']:5.2f} ({nz['phase_deg']:.2f})".ljust(31)
                  + f"{r['runs']:>5} {r['wall_s']:>7.1f}", flush=True)
    n_pl = sum(1 for r in rows if r["planted"])
    ok_pl = sum(1 for r in rows if r["planted"] and r["ok"])
    n_nu = sum(1 for r in rows if not r["planted"])
    fa_nu = sum(1 for r in rows if not r["planted"] and r["named"])
    total = time.perf_counter() - t0
    print(f"planted named exactly: {ok_pl} of {n_pl}; null sets with a false name: {fa_nu} of {n_nu}; "
          f"{sum(r['runs'] for r in rows)} runs, {total:.0f} s wall (shared machine)")
    if a.json:
        from asphalt_dem.fileio import write_json

        write_json(a.json, {"rows": rows, "planted_named": ok_pl, "n_planted": n_pl, "null_false_names": fa_nu,
                            "n_null": n_nu, "wall_s": total, "prism_mm": a.size, "element_mm": a.element_mm,
                            "scatter": a.scatter})
    return 0


if __name__ == "__main__":
    sys.exit(main())
