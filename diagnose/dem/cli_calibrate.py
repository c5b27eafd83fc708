"""``asphalt-dem calibrate CURVES.csv --specimens DIR --params START.json --fit stiffness,strength --json OUT.json``."""
from __future__ import annotations

import sys
from pathlib import Path


def add_common(p):
    """Options shared with ``diagnose --dem``: specimens, start parameters, cluster, cache, progress."""
    p.add_argument("--specimens", metavar="DIR", help="folder with DIR/SPECIMEN.npz for every measured specimen")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--params", metavar="START.json", help="start parameter set (dem2d JSON, may say \"base\": PRESET)")
    g.add_argument("--preset", help="start from a named dem2d preset (default sheng2020)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="Dask scheduler address (default: a LocalCluster of "
                   "single-threaded workers, one per core)")
    p.add_argument("--workers", type=int, default=None, help="LocalCluster workers (default: the cores)")
    p.add_argument("--cache", metavar="DIR", help="run cache (default: .dem-cache beside the output JSON)")


def add_arguments(p):
    p.add_argument("curves", nargs="+", metavar="CURVES.csv", help="measured ITT curves (contract schema)")
    add_common(p)
    p.add_argument("--fit", default="stiffness,strength", help="comma-separated factors/effects to fit "
                   "(default stiffness,strength; e.g. stiffness,strength,interface:rap)")
    p.add_argument("--json", required=True, metavar="OUT.json", help="write the calibration here")
    p.add_argument("--plot", metavar="PNG", help="overlay of simulated and measured curves")
    p.add_argument("--max-iter", type=int, default=8, help="Levenberg–Marquardt iterations (default 8)")
    p.add_argument("--quiet", action="store_true", help="no progress bar or log lines on stderr")


def default_cache(out_json, given):
    return Path(given) if given else Path(out_json).resolve().parent / ".dem-cache"


def make_runner(args, out_json):
    from asphalt_dem.errors import InputError

    from .runner import Runner

    if args.workers is not None and args.workers < 1:
        raise InputError("must be at least 1", field="--workers", fix="use --workers 2")
    return Runner(cache=default_cache(out_json, args.cache), scheduler=args.scheduler, n_workers=args.workers,
                  progress=not args.quiet)


def run(args):
    from asphalt_dem.errors import InputError
    from asphalt_dem.fileio import write_json

    from . import effects as E
    from .fitting import calibrate, load_start
    from .protocol import read_itt_curves

    if not args.specimens:
        raise InputError("the measured curves need their DEM specimens", field="--specimens",
                         fix="give --specimens DIR holding DIR/SPECIMEN.npz for every measured specimen")
    if args.max_iter < 1:
        raise InputError("must be at least 1", field="--max-iter", fix="use --max-iter 8")
    fit = [t.strip() for t in args.fit.split(",") if t.strip()]
    if not fit:
        raise InputError("no factor to fit", field="--fit", fix="e.g. --fit stiffness,strength")
    ds = read_itt_curves(args.curves, args.specimens)
    for t in fit:
        E.make(t, ds)  # unknown names are refused before any run
    start = load_start(args.params, args.preset)
    log = None if args.quiet else (lambda s: print(s, file=sys.stderr))
    with make_runner(args, args.json) as runner:
        cal = calibrate(None, dataset=ds, params=start, fit=fit, runner=runner, max_iter=args.max_iter, log=log)
    out = cal.to_json()
    if args.plot:
        from .report import plot_overlay

        plot_overlay(ds, cal.fit.point.results, args.plot,
                     title=f"calibrated {cal.fit.model.string}: simulated (lines) vs measured (markers)")
        out["files"] = [str(args.plot)]
    write_json(args.json, out)
    e = out["error"]
    print(f"calibrate {cal.fit.model.string}: " + ", ".join(
        f"{k} = {v:.4g} ± {out['stderr'][k]:.2g}" for k, v in out["factors"].items())
        + f"; peak load error {e['peak_load_pct']:.2f} %, curve {e['curve_pct']:.2f} % "
        f"({out['runs']['runs']} runs, {out['runs']['cache_hits']} from the cache)")
    return 0
