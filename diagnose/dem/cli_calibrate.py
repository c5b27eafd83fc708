"""``asphalt-dem calibrate CURVES.csv --specimens DIR --params START.json --fit stiffness,strength --json OUT.json``."""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np


def add_dem_inputs(p, prefix=""):
    """The DEM specimens' second source and the test's rate, shared by ``calibrate`` and ``diagnose --dem``."""
    p.add_argument("--synth-gradation", metavar="FILE[:COLUMN]", help=prefix + "no section images: synthesise "
                   "--synth-n sections per condition from this gradation CSV (sieve_mm + percent passing columns); "
                   "instead of --specimens")
    p.add_argument("--synth-n", type=int, default=None, help=prefix + "sections per condition (default 3)")
    p.add_argument("--synth-size-mm", type=float, default=None,
                   help=prefix + "section diameter, mm (default 100; curves are scaled by similarity)")
    p.add_argument("--synth-seed", type=int, default=None, help=prefix + "first section seed (default 1)")
    p.add_argument("--synth-disk-mm", type=float, default=None, help=prefix + "section disk radius, mm (default 0.8)")
    p.add_argument("--synth-dir", metavar="DIR", default=None,
                   help=prefix + "where the sections are written (default: sections/ beside the output JSON)")
    p.add_argument("--rate-mm-min", type=float, default=None, help=prefix + "lab plate speed of the specimens whose "
                   "file has no rate_mm_min (default 50, the IDEAL-CT's)")


SYNTH_OPTIONS = ("synth_n", "synth_size_mm", "synth_seed", "synth_disk_mm", "synth_dir")


def add_common(p):
    """Options shared with ``diagnose --dem``: specimens, start parameters, cluster, cache, progress."""
    p.add_argument("--specimens", metavar="DIR", help="folder with DIR/SPECIMEN.npz for every measured specimen")
    add_dem_inputs(p)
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


def _sections(args, out_json):
    """The GradationSections of ``--synth-gradation`` (the gradation read and checked now), or None."""
    from asphalt_dem.errors import InputError

    given = [o for o in SYNTH_OPTIONS if getattr(args, o, None) is not None]
    if not args.synth_gradation:
        if given:
            raise InputError(f"--{given[0].replace('_', '-')} belongs to --synth-gradation", field=f"--{given[0].replace('_', '-')}",
                             fix="add --synth-gradation FILE[:COLUMN], or leave it out")
        return None
    if args.specimens:
        raise InputError("two sources of DEM specimens: --specimens and --synth-gradation", field="--synth-gradation",
                         fix="give --specimens DIR (specimens from section images) or --synth-gradation "
                             "FILE[:COLUMN] (sections synthesised from the gradation), not both")
    from .synthetic import GradationSections

    out_dir = Path(args.synth_dir) if args.synth_dir else Path(out_json).resolve().parent / "sections"
    return GradationSections(args.synth_gradation, out_dir, n=3 if args.synth_n is None else args.synth_n,
                             size_mm=args.synth_size_mm, seed=1 if args.synth_seed is None else args.synth_seed,
                             disk_mm=args.synth_disk_mm)


def check_condition_effects(ds, tokens, option):
    """A condition effect asked for (``mortar:COL``, ``strength:COL``) whose column is missing or constant is
    refused before any section is written or any run made: one line naming the file, the specimens, the column
    and the fix."""
    from asphalt_dem.errors import InputError

    from . import effects as E

    for t in tokens:
        eff = E.make(t, None)  # unknown names are refused here
        if not eff.takes_column:
            continue
        c = eff.column
        if c not in ds.condition_names:
            raise InputError(f"effect {t} needs a condition column {c}; the file has "
                             f"{', '.join(ds.condition_names) or 'none'}", path=ds.where, field=f"header, column {c}",
                             fix=f"add a column {c} with each specimen's value, or drop {t} from {option}")
        if not ds.varying(c):
            v = ds.condition_values(c)
            first, last = ds.specimens[0], ds.specimens[-1]
            shown = "empty" if not np.isfinite(v).any() else f"{np.nanmax(v):g}"
            raise InputError(f"effect {t} needs {c} to vary, but it does not vary: all {len(ds.specimens)} "
                             f"specimens ({first.specimen} … {last.specimen}) have {c} = {shown}",
                             path=ds.where, field=f"column {c}",
                             fix=f"give specimens at two or more values of {c}, or drop {t} from {option}")


def read_dataset(args, curves, out_json, tokens=(), option="--fit"):
    """The measured curves with their DEM specimens (``--specimens`` or ``--synth-gradation``) and the
    ``sections`` object (None without it). Every refusal that needs no DEM specimen comes before any section
    is written."""
    from asphalt_dem.errors import InputError

    from .protocol import get_test

    sections = _sections(args, out_json)
    if sections is None and not args.specimens:
        raise InputError("the measured curves need their DEM specimens", field="--specimens",
                         fix="give --specimens DIR holding DIR/SPECIMEN.npz for every measured specimen, or "
                             "--synth-gradation FILE[:COLUMN] to synthesise sections from the gradation")
    test = get_test(getattr(args, "dem", None) or "itt")
    ds = test.read(curves, None, rate_mm_min=args.rate_mm_min, attach=False)
    check_condition_effects(ds, tokens, option)
    ds = test.read(curves, args.specimens, rate_mm_min=args.rate_mm_min, sections=sections)
    return ds, sections


def inputs_json(ds, sections):
    """What the output JSON says about the inputs: the rate rule and, with --synth-gradation, the sections."""
    from .protocol import rate_rule, scaling_rule

    out = {"rate_mm_min": rate_rule(ds), "quasi_static": scaling_rule(ds),
           "specimens": {ms.specimen: {"path": ms.spec_path, "content_hash": ms.spec_hash} for ms in ds.specimens}}
    if sections is not None:
        out["synth_sections"] = sections.to_json()
    return out


def run(args):
    from asphalt_dem.errors import InputError
    from asphalt_dem.fileio import write_json

    from . import effects as E
    from .fitting import calibrate, load_start

    if args.max_iter < 1:
        raise InputError("must be at least 1", field="--max-iter", fix="use --max-iter 8")
    fit = [t.strip() for t in args.fit.split(",") if t.strip()]
    if not fit:
        raise InputError("no factor to fit", field="--fit", fix="e.g. --fit stiffness,strength")
    for t in fit:
        E.make(t, None)  # unknown names are refused before anything is read
    start = load_start(args.params, args.preset)
    ds, sections = read_dataset(args, args.curves, args.json, fit, "--fit")
    for t in fit:
        E.make(t, ds)
    log = None if args.quiet else (lambda s: print(s, file=sys.stderr))
    with make_runner(args, args.json) as runner:
        cal = calibrate(None, dataset=ds, params=start, fit=fit, runner=runner, max_iter=args.max_iter, log=log)
    out = cal.to_json()
    out["inputs"] = inputs_json(ds, sections)
    if args.plot:
        from .report import plot_overlay

        plot_overlay(ds, cal.fit.point.results, args.plot,
                     title=f"calibrated {cal.fit.model.string}: simulated (lines) vs measured (markers)")
        out["files"] = [str(args.plot)]
    write_json(args.json, out)
    e = out["error"]
    print(f"calibrate {cal.fit.model.string}: " + ", ".join(
        f"{k} = {v:.4g} ± {out['stderr'][k]:.2g}" for k, v in out["factors"].items())
        + "".join(f", correlation {a}/{b} {out['correlation']['matrix'][i][j]:+.2f}"
                  for i, a in enumerate(out["correlation"]["names"])
                  for j, b in enumerate(out["correlation"]["names"])
                  if i < j and isinstance(out["correlation"]["matrix"][i][j], float))
        + f"; peak load error {e['peak_load_pct']:.2f} %, curve {e['curve_pct']:.2f} % "
        f"({out['runs']['runs']} runs, {out['runs']['cache_hits']} from the cache)")
    return 0
