"""``asphalt-dem diagnose DATA.csv [DATA2.csv …] --model MODEL --json OUT.json [--report DIR]``, and the DEM's
``asphalt-dem diagnose CURVES.csv --dem itt --specimens DIR --params START.json --json OUT.json [--report DIR]``
(or ``--dem dsr`` on measured DSR sweeps, ``--dem dynmod`` on measured |E*| sweeps; dispatched to :mod:`diagnose.dem`). The command checks its options, calls :func:`diagnose.diagnose` and writes
(:func:`diagnose.write_report`, the JSON); the work is in the library."""
from __future__ import annotations

import sys

def add_arguments(p):
    p.add_argument("data", nargs="+", metavar="DATA.csv",
                   help="measurement CSVs of one material (a frequency sweep, optionally with MSCR rows/files)")
    p.add_argument("--model", help="start model, e.g. burgers+tts (rheology; required without --dem)")
    p.add_argument("--json", required=True, metavar="OUT.json", help="write the diagnosis (ladder, missing, final)")
    p.add_argument("--report", metavar="DIR", help="also write plots and verdict.md/verdict.txt here")
    p.add_argument("--seed", type=int, default=None, help="seed of the fits (default 0; rheology only)")
    p.add_argument("--tref-c", type=float, default=None, help="reference temperature of the master curve (°C; "
                   "rheology only)")
    p.add_argument("--refit-top", type=int, default=None,
                   help="how many of the best-scored candidates are refitted at each step (default 3, --dem too)")
    p.add_argument("--max-steps", type=int, default=None, help="at most this many effects are added (default 6; --dem: 3, counted in the final model: "
                        "an effect the backward check dropped again does not count)")
    p.add_argument("--exclude", default="", help="comma-separated effect names never to try (e.g. specimen)")
    p.add_argument("--no-kk", action="store_true", help="skip the Kramers-Kronig check of the data (rheology only)")
    p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    g = p.add_argument_group("DEM diagnosis (--dem): the DEM's virtual test against measured curves")
    from .dem.protocol import TESTS

    g.add_argument("--dem", choices=sorted(TESTS),
                   help="diagnose the DEM on this virtual test instead of a rheology model: itt (measured ITT curves, "
                        "dem2d), dsr (measured DSR sweeps of the mastic/binder, the dem3d virtual DSR) or dynmod "
                        "(measured |E*| sweeps of a mixture, the dem3d tension-compression prism)")
    g.add_argument("--specimens", metavar="DIR", help="--dem: folder with DIR/SPECIMEN.npz of every measured specimen, "
                   "or DIR/SPECIMEN/*.npz: a stack of sections through its thickness (--dem dsr/dynmod: dem3d "
                   "specimens, optional)")
    start = g.add_mutually_exclusive_group()  # as calibrate's: both given, one would be dropped silently
    start.add_argument("--params", metavar="START.json", help="--dem: start parameter set (dem2d JSON; --dem "
                       "dsr/dynmod: a dem3d mastic P.json or an asphalt-dem fit JSON)")
    start.add_argument("--preset", help="--dem: start from a named preset instead (default sheng2020; --dem "
                       "dsr/dynmod: a dem3d preset, default dsr-example / dynmod-example)")
    g.add_argument("--scheduler", metavar="ADDRESS", help="--dem: Dask scheduler address (default: a LocalCluster)")
    g.add_argument("--workers", type=int, default=None, help="--dem: LocalCluster workers (default: the cores)")
    g.add_argument("--cache", metavar="DIR", help="--dem: run cache (default: .dem-cache beside the output JSON)")
    g.add_argument("--include", default=None, metavar="EFFECT,…",
                   help="--dem: opt-in effects to offer too (bridging: crack bridging, the softening's tail)")
    g.add_argument("--no-backward-check", dest="backward_check", action="store_false", default=None,
                   help="--dem: keep every accepted effect (default: once a later effect is accepted, each earlier one "
                        "is refitted out and dropped where the model no longer needs it; docs/diagnose_dem.md)")
    g.add_argument("--polish", choices=("auto", "always", "never"), default=None,
                   help="--dem: take each accepted model to its own optimum before the next step: auto (default: "
                        "where its end point came from a carried-over Jacobian), always, never")
    from .dem.cli_calibrate import add_dem_inputs

    add_dem_inputs(g, prefix="--dem: ")


def run(args):
    from asphalt_dem.errors import InputError
    from asphalt_dem.fileio import write_json

    if args.dem:
        from .dem.cli_diagnose import run_dem

        return run_dem(args)
    args.refit_top = 3 if args.refit_top is None else args.refit_top
    args.max_steps = 6 if args.max_steps is None else args.max_steps
    for opt in ("specimens", "params", "preset", "scheduler", "cache", "workers", "synth_gradation", "synth_n",
                "synth_slices", "synth_size_mm", "synth_seed", "synth_disk_mm", "synth_dir", "rate_mm_min",
                "dsr_frequencies", "dsr_temperature_c", "dsr_diameter_mm", "dsr_gap_mm", "dsr_particle_mm", "dynmod_frequencies",
                "dynmod_temperature_c", "dynmod_size_mm", "dynmod_element_mm", "dynmod_seed", "backward_check",
                "polish", "include"):
        if getattr(args, opt) is not None:
            opt = opt.replace("_", "-")
            raise InputError(f"--{opt} belongs to a DEM diagnosis", field=f"--{opt}",
                             fix="add --dem itt (measured ITT curves), --dem dsr (DSR sweeps) or --dem dynmod (|E*| "
                                 "sweeps), or leave it out")
    if not args.model:
        raise InputError("no start model", field="--model", fix="give --model MODEL (e.g. burgers+tts), or --dem itt "
                         "for ITT curves against the DEM")
    from .core import diagnose

    log = None if args.quiet else (lambda s: print(f"diagnose: {s}", file=sys.stderr))
    exclude = tuple(x.strip() for x in args.exclude.split(",") if x.strip())
    d = diagnose(args.data, args.model, refit_top=args.refit_top, max_steps=args.max_steps,
                 seed=0 if args.seed is None else args.seed,
                 tref_C=args.tref_c, exclude=exclude, log=log, check_kk=not args.no_kk)
    if args.report:
        from .report import write_report

        d.files = write_report(d, args.report)
    write_json(args.json, d.to_json())
    print(d.summary())
    return 0
