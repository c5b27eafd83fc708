"""``--dem dsr`` on real sweeps: the FHWA PTF polymer lanes' recovered binders, unaged and after 20 h / 40 h PAV.

    python bench/diagnose_dem_dsr_real.py [--lane 1] [--temperature-c 22] [--model kelvin:3] [--frequencies 5]
                                          [--particle-mm 0.5] [--out out/dsr_real] [--workers 2]

1. The lane's rows at one temperature are taken from ``../shared/data/fhwa-ptf-polymer/binder_sweeps.csv`` (GPL-3.0:
   read from there, written only under ``--out``; its columns are the contract's, conditions ``pav_h`` and the
   per-point ``strain_pct``);
2. ``asphalt-dem fit`` of ``--model`` to the unaged sweeps (3 replicates): the start P.json;
3. ``asphalt-dem calibrate --dem dsr`` on the unaged sweeps (stiffness, viscosity: what the lattice and the
   macro → contact mapping change);
4. ``asphalt-dem diagnose --dem dsr`` on unaged + PAV 20 h + PAV 40 h from the calibrated set, ``pav_h`` the
   condition column: is the ageing named (``mortar:pav_h``)?

Writes ``OUT/summary.json`` (the fit, the calibration, the diagnosis' ladder and verdict) and the report under
``OUT/report``. A benchmark, not a test: about 3 minutes on 2 loaded cores.
"""
from __future__ import annotations

import argparse
import csv
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

DATA = ROOT / ".." / "shared" / "data" / "fhwa-ptf-polymer" / "binder_sweeps.csv"
COLS = ["test", "specimen", "pav_h", "temperature_C", "frequency_Hz", "strain_pct", "G_star_Pa", "phase_deg"]


def _subset(src, dst, lane, T, unaged_only=False):
    rows = [r for r in csv.DictReader(open(src, newline=""))
            if r["lane"] == str(lane) and abs(float(r["temperature_C"]) - T) <= 0.5
            and (not unaged_only or float(r["pav_h"]) == 0.0)]
    if not rows:
        raise SystemExit(f"no rows of lane {lane} at {T:g} °C in {src}")
    with open(dst, "w", newline="") as fh:
        w = csv.DictWriter(fh, COLS, extrasaction="ignore")
        w.writeheader()
        w.writerows(rows)
    return len(rows)


def main(argv=None):
    from asphalt_dem import cli

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--lane", type=int, default=1)
    ap.add_argument("--temperature-c", type=float, default=22.0)
    ap.add_argument("--model", default="kelvin:3", help="rheology model of the start fit (default kelvin:3)")
    ap.add_argument("--frequencies", type=int, default=5)
    ap.add_argument("--particle-mm", type=float, default=0.5)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--data", default=str(DATA))
    ap.add_argument("--out", default="out/dsr_real")
    a = ap.parse_args(argv)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    allc, unaged = out / "sweeps.csv", out / "sweeps_unaged.csv"
    n_all = _subset(a.data, allc, a.lane, a.temperature_c)
    n_un = _subset(a.data, unaged, a.lane, a.temperature_c, unaged_only=True)
    common = ["--dem", "dsr", "--workers", str(a.workers), "--quiet", "--dsr-frequencies", str(a.frequencies),
              "--dsr-particle-mm", str(a.particle_mm), "--cache", str(out / ".dem-cache")]
    t = {}
    t0 = time.perf_counter()
    if cli.main(["fit", str(unaged), "--model", a.model, "--json", str(out / "fit.json")]) != 0:
        return 1
    t["fit_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    if cli.main(["calibrate", str(unaged), "--params", str(out / "fit.json"), "--json", str(out / "calibrate.json"),
                 "--plot", str(out / "calibrate.png"), *common]) != 0:
        return 1
    t["calibrate_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    if cli.main(["diagnose", str(allc), "--params", str(out / "calibrate.json"), "--json", str(out / "diagnose.json"),
                 "--report", str(out / "report"), *common]) != 0:
        return 1
    t["diagnose_s"] = time.perf_counter() - t0
    fit, cal, dg = (json.loads((out / f).read_text()) for f in ("fit.json", "calibrate.json", "diagnose.json"))
    summary = {
        "data": f"{a.data} lane {a.lane} at {a.temperature_c:g} °C ({n_all} rows, {n_un} unaged)",
        "start_fit": {"model": fit.get("model"), "error": fit.get("error"), "params": fit.get("params")},
        "calibration": {"factors": cal["factors"], "stderr": cal["stderr"], "error": cal["error"],
                        "noise": {k: cal["noise"].get(k) for k in ("G_star_pct", "phase_deg", "n_groups")},
                        "runs": cal["runs"]},
        "diagnosis": {"missing": dg["missing"], "final_model": dg["final_model"], "noise": {
            k: dg["noise"].get(k) for k in ("G_star_pct", "phase_deg", "n_groups")},
            "ladder": [{"model": s["model"], "error": s["error"], "factors": s["factors"]} for s in dg["steps"]],
            "verdict": dg["verdict"], "runs": dg["runs"]},
        "wall_s": t, "machine": "shared 2-core machine (other developers' jobs beside it)"}
    (out / "summary.json").write_text(json.dumps(summary, indent=1))
    print(json.dumps({k: summary[k] for k in ("calibration", "wall_s")}, indent=1))
    print("missing:", dg["missing"], "|", " -> ".join(
        f"{s['model']}: |G*| {s['error']['G_star_pct']:.1f} %, phase {s['error']['phase_deg']:.2f}°" for s in dg["steps"]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
