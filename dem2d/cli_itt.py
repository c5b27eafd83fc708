"""``asphalt-dem itt SPEC.npz --out DIR``: the indirect tensile test in the bonded 2D DEM."""
from __future__ import annotations

import json
from pathlib import Path


def add_arguments(p):
    from . import params as prm

    p.add_argument("specimen", help="specimen .npz (from 'asphalt-dem specimen')")
    p.add_argument("--out", required=True, help="output folder (curve.csv, summary.json, pictures)")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--preset", choices=sorted(prm.PRESETS),
                   help=f"named parameter set (default {prm.DEFAULT_PRESET}: Sheng et al. 2020 Tables 4-5; "
                        "'asphalt-dem params NAME' prints one)")
    g.add_argument("--params", help="parameter JSON (may start from \"base\": PRESET; "
                                    "'asphalt-dem params NAME --json P.json' writes a full one to edit)")
    p.add_argument("--rate-mm-min", type=float, default=1.0,
                   help="lab plate speed, mm/min (default 1: the seed paper's test, Sheng et al. 2020; the "
                        "IDEAL-CT and 'calibrate'/'diagnose --dem itt' use 50, ASTM D8225)")
    p.add_argument("--measured", help="lab ITT curve CSV (specimen,displacement_mm,load_kN) to compare with")
    p.add_argument("--resume", action="store_true", help="continue from DIR/checkpoint.npz")
    p.add_argument("--steps-to-reference", type=int, default=None,
                   help="steps for a plate travel of 1%% of the diameter (sets the time scale; default "
                        "500 per disk across the diameter, at least 20000)")
    p.add_argument("--stop-fraction", type=float, default=0.7, help="stop when the load falls below this "
                   "fraction of the peak (default 0.7)")
    p.add_argument("--mass-scale", type=float, default=1.0, help="density scaling factor (default 1)")
    p.add_argument("--dt-s", type=float, default=None, help="time step, s (default 0.8 × critical)")
    p.add_argument("--threads", type=int, default=None, help="numba threads (default: 1 below 20000 disks)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def run(args):
    from asphalt_dem.errors import InputError
    from asphalt_dem.specimen_io import load_specimen

    from .itt import run_itt

    spec = load_specimen(args.specimen)
    measured = None
    if args.measured:
        from asphalt_dem.measurements import load

        measured = load([args.measured]).itt
        if not measured:
            raise InputError("no ITT curves (specimen,displacement_mm,load_kN) in the file", path=args.measured,
                             fix="give the lab curve with columns specimen,displacement_mm,load_kN")
    for name, v, lo, hi in (("--stop-fraction", args.stop_fraction, 0.0, 1.0), ("--mass-scale", args.mass_scale, 0, None),
                            ("--steps-to-reference", args.steps_to_reference or 1, 0, None)):
        if not (v > lo and (hi is None or v < hi)):
            raise InputError(f"{name} = {v} is out of range", field=name, fix="see asphalt-dem itt --help")
    summ, _ = run_itt(spec, args.out, preset=args.preset, params_path=args.params, rate_mm_min=args.rate_mm_min,
                      measured=measured, resume=args.resume, progress=not args.no_progress,
                      source=args.specimen, steps_to_reference=args.steps_to_reference,
                      stop_fraction=args.stop_fraction, mass_scale=args.mass_scale, dt=args.dt_s,
                      threads=args.threads)
    print(json.dumps({k: summ[k] for k in ("peak_load_kN", "its_MPa", "displacement_at_peak_mm", "n_disks",
                                           "steps", "wall_s")}))
    print(f"wrote {Path(args.out) / 'summary.json'} and pictures")
    return 0
