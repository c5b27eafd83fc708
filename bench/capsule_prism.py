"""The capsule–asphalt study's two cases on its 80 × 50 × 50 mm prism (preset ``capsule-prism``).

    python bench/capsule_prism.py --json OUT.json [--element-mm 1.95] [--frequencies-hz 1,2,5,10]
        [--factors 0.58,0.21] [--cycles 3] [--mastic MASTIC.json] [--resume]

Runs the reference mixture (AM-0), Case 1 (every mastic element modified) and Case 2 (0.30 wt % of
the mixture modified, local effect) with the preset's Eq. 6 conversion (δ = 1.88, α = 0.10 mastic,
aggregates elastic at 1.20e8 kPa with α = 0.05), and reports the mean |E*| reduction over the
frequencies and the phase-angle differences against the paper's (Case 1: 42 % AM-2.5, 79 % AM-10;
Case 2: < 0.50 %, φ −0.02…0.20°).

What the paper does not print, said as such in the output: the GK parameters of AM-0, AM-2.5 and
AM-10 (from its ref. [4]). The mastic here is the project's example tensile mastic (docs/dem3d.md)
unless ``--mastic`` gives one, and each modified mastic is that mastic with EVERY coefficient × a
factor (``--factors``, one per rejuvenator ratio; default 0.58 and 0.21 = 1 − the paper's Case 1
mixture reductions, i.e. a mastic softened by exactly the mixture reduction the paper reports). So
Case 1 here answers "how much of a mastic softening reaches the mixture", and Case 2 is the
paper's claim that 0.30 wt % hardly shows, whatever the softening. A benchmark, not a test: the
full size takes tens of minutes (the JSON has wall_s per run, the core count and the load average).
``--resume`` reuses the runs finished by an interrupted invocation with the same settings (the checkpoint
``OUT.json.partial.json``, :mod:`dem3d.checkpoint`).
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from asphalt_dem.fileio import write_json  # noqa: E402
from dem3d import dynmod  # noqa: E402
from dem3d.checkpoint import Checkpoint  # noqa: E402
from dem3d.presets import resolve  # noqa: E402

#: the project's example tensile mastic (docs/dem3d.md `pd.json`): NOT the paper's (not printed)
MASTIC = {"Km_Pa": 3.0e10, "Cm_Pa_s": 4.0e9, "Kk_Pa": 9.0e9, "Ck_Pa_s": 4.5e8}
PAPER = {"case1_mean_reduction_pct": {"AM-2.5": 42.0, "AM-10": 79.0},
         "case2_mean_reduction_pct_below": 0.50, "case2_phase_difference_deg": [-0.02, 0.20],
         "case2_modified_elements": 235, "case2_of_mastic_elements": 24907, "case2_modified_contacts": 2355,
         "particles": 27646, "aggregates": 2739, "contacts": 160252}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--json", required=True)
    ap.add_argument("--element-mm", type=float, default=None, help="default: the preset's 1.95 mm")
    ap.add_argument("--frequencies-hz", default="1,2,5,10")
    ap.add_argument("--factors", default="0.58,0.21", help="coefficient factor of AM-2.5, AM-10")
    ap.add_argument("--cycles", type=int, default=3)
    ap.add_argument("--mastic", default=None, help="mastic JSON (tensile GK/Burgers), default the example")
    ap.add_argument("--only", default=None, help="comma list of run names to do (default all)")
    ap.add_argument("--resume", action="store_true",
                    help="keep the runs finished by an interrupted run with the same settings (OUT.json.partial.json)")
    a = ap.parse_args(argv)
    freqs = [float(x) for x in a.frequencies_hz.split(",")]
    fac = dict(zip(("AM-2.5", "AM-10"), (float(x) for x in a.factors.split(","))))
    mastic = json.loads(Path(a.mastic).read_text()) if a.mastic else dict(MASTIC)
    base = {**resolve("capsule-prism"), **mastic}
    if a.element_mm:
        base["element_mm"] = a.element_mm
    runs = {"AM-0": (base, {})}
    for k, f in fac.items():
        p = {**base, "modified_factor": f}
        runs[f"case1 {k}"] = (p, {"modified_fraction": "all"})
        runs[f"case2 {k}"] = (p, {"modified_fraction": 0.0030})
    only = set(a.only.split(",")) if a.only else None
    config = {"runs": {k: [p, kw] for k, (p, kw) in runs.items()}, "frequencies_Hz": freqs, "cycles": a.cycles}
    cp = Checkpoint(f"{a.json}.partial.json", config, resume=a.resume, light=("strain", "stress"))
    res = dict(cp.done)
    if res:
        print(f"resumed: {', '.join(res)}", flush=True)
    for name, (p, kw) in runs.items():
        if (only and name not in only and name != "AM-0") or name in res:
            continue
        t0 = time.perf_counter()
        out = dynmod.run(p, freqs, n_cycles=a.cycles, **kw)
        out["wall_s"] = time.perf_counter() - t0
        res[name] = out
        pts = " ".join(f"{q['frequency_Hz']:g} Hz {q['E_star_MPa']:.0f} MPa {q['phase_deg']:.3f}°"
                       for q in out["points"])
        print(f"{name:12s} {out['n_particles']} el. {out['n_aggregates']} agg. {out['n_modified_elements']} mod. "
              f"({out['n_modified_contacts']} contacts)  {pts}  [{out['wall_s']:.0f} s]", flush=True)
        cp.add(name, out)
    ref = res["AM-0"]
    E0 = np.array([q["E_star_MPa"] for q in ref["points"]])
    phi0 = np.array([q["phase_deg"] for q in ref["points"]])
    summary = {}
    for name, out in res.items():
        if name == "AM-0":
            continue
        E = np.array([q["E_star_MPa"] for q in out["points"]])
        phi = np.array([q["phase_deg"] for q in out["points"]])
        summary[name] = {"mean_reduction_pct": float(np.mean(1 - E / E0) * 100),
                         "reduction_pct": ((1 - E / E0) * 100).tolist(),
                         "phase_difference_deg": (phi - phi0).tolist(),
                         "n_modified_elements": out["n_modified_elements"],
                         "n_modified_contacts": out["n_modified_contacts"],
                         "modified_mass_fraction_of_mixture": out["modified_mass_fraction_of_mixture"],
                         "modified_share_of_mastic_elements": out["modified_share_of_mastic_elements"]}
        s = summary[name]
        print(f"{name:12s} mean |E*| reduction {s['mean_reduction_pct']:.2f} % "
              f"(per frequency {', '.join(f'{x:.2f}' for x in s['reduction_pct'])}); "
              f"Δφ {', '.join(f'{x:+.3f}' for x in s['phase_difference_deg'])}°")
    doc = {"paper": PAPER, "frequencies_Hz": freqs, "factors": fac, "mastic": mastic,
           "mastic_is": "given" if a.mastic else "the project's example tensile mastic (the paper's are not printed)",
           "summary": summary, "runs": {k: {kk: vv for kk, vv in v.items()} for k, v in res.items()},
           "machine": {"cpu_count": os.cpu_count(), "load_average_1min_at_end": os.getloadavg()[0],
                       "note": "wall times are indicative where other jobs share the cores"}}
    write_json(a.json, doc)
    cp.remove()
    return 0


if __name__ == "__main__":
    sys.exit(main())
