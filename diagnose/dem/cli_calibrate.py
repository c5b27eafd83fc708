"""``asphalt-dem calibrate CURVES.csv --specimens DIR --params START.json --fit stiffness,strength --json OUT.json``,
``asphalt-dem calibrate SWEEPS.csv --dem dsr --params P.json [--fit stiffness,viscosity] --json OUT.json`` and
``asphalt-dem calibrate SWEEPS.csv --dem dynmod --params P.json [--fit stiffness,viscosity] --json OUT.json``."""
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
    p.add_argument("--synth-slices", type=int, default=None, metavar="M",
                   help=prefix + "sections per specimen: each specimen a stack of M sections through its thickness, "
                                 "their loads combined under one plate travel (default 1)")
    p.add_argument("--synth-disk-mm", type=float, default=None, help=prefix + "section disk radius, mm (default 0.8)")
    p.add_argument("--synth-dir", metavar="DIR", default=None,
                   help=prefix + "where the sections are written (default: sections/ beside the output JSON)")
    p.add_argument("--rate-mm-min", type=float, default=None, help=prefix + "lab plate speed of the specimens whose "
                   "file has no rate_mm_min (default 50, the IDEAL-CT's)")
    add_dsr_inputs(p)
    add_dynmod_inputs(p)


#: the virtual dynamic-modulus test's options (``--dem dynmod``), with their defaults in diagnose.dem.dynmod
DYNMOD_OPTIONS = ("dynmod_frequencies", "dynmod_temperature_c", "dynmod_size_mm", "dynmod_element_mm", "dynmod_seed")


def _add_sweep_inputs(p, test):
    """The options every sweep test (``--dem dsr``, ``--dem dynmod``) shares: how many measured frequencies are
    simulated, and one temperature's sweeps; returns the help prefix."""
    h = f"--dem {test}: "
    p.add_argument(f"--{test}-frequencies", type=int, default=None, metavar="N",
                   help=h + "measured frequencies simulated per sweep, spread evenly in log frequency (default 5)")
    p.add_argument(f"--{test}-temperature-c", type=float, default=None, metavar="T",
                   help=h + "use the sweeps at this temperature only (several temperatures need a WLF shift in "
                        "the start parameters)")
    return h


def add_dynmod_inputs(p):
    h = _add_sweep_inputs(p, "dynmod")
    p.add_argument("--dynmod-size-mm", default=None, metavar="X,Y,Z",
                   help=h + "the DEM prism, loaded along Z (default P.json's size_mm, else 20,20,32)")
    p.add_argument("--dynmod-element-mm", type=float, default=None,
                   help=h + "its lattice element (default P.json's element_mm, else 2.5: 896 elements)")
    p.add_argument("--dynmod-seed", type=int, default=None, help=h + "seed of the prism's aggregates (default 0)")


#: the virtual DSR's options (``--dem dsr``), with their defaults in diagnose.dem.dsr
DSR_OPTIONS = ("dsr_frequencies", "dsr_temperature_c", "dsr_diameter_mm", "dsr_gap_mm", "dsr_particle_mm")
#: the ITT's own options (refused with --dem dsr)
ITT_OPTIONS = ("synth_gradation", "synth_n", "synth_size_mm", "synth_seed", "synth_disk_mm", "synth_dir",
               "synth_slices", "rate_mm_min")


def add_dsr_inputs(p):
    h = _add_sweep_inputs(p, "dsr")
    p.add_argument("--dsr-diameter-mm", type=float, default=None,
                   help=h + "plate diameter of the DEM lattice cylinder (default 8)")
    p.add_argument("--dsr-gap-mm", type=float, default=None, help=h + "gap of the DEM lattice cylinder (default 2)")
    p.add_argument("--dsr-particle-mm", type=float, default=None,
                   help=h + "sphere size of the DEM lattice cylinder (default 0.5: ~1,000 spheres)")


SYNTH_OPTIONS = ("synth_n", "synth_size_mm", "synth_seed", "synth_disk_mm", "synth_dir", "synth_slices")


def add_common(p):
    """Options shared with ``diagnose --dem``: specimens, start parameters, cluster, cache, progress."""
    from .protocol import TESTS

    p.add_argument("--dem", choices=sorted(TESTS), default="itt",
                   help="the virtual test: itt (measured ITT curves, dem2d; default), dsr (measured DSR sweeps of "
                        "the mastic/binder, the dem3d virtual DSR) or dynmod (measured |E*| sweeps of a mixture, the "
                        "dem3d tension-compression prism)")
    p.add_argument("--specimens", metavar="DIR", help="folder with DIR/SPECIMEN.npz for every measured specimen, or "
                   "DIR/SPECIMEN/*.npz: a stack of sections through its thickness (--dem dsr/dynmod: dem3d specimens, "
                   "optional)")
    add_dem_inputs(p)
    g = p.add_mutually_exclusive_group()
    g.add_argument("--params", metavar="START.json", help="start parameter set (dem2d JSON, may say \"base\": PRESET; "
                   "--dem dsr/dynmod: a dem3d mastic P.json or an asphalt-dem fit JSON)")
    g.add_argument("--preset", help="start from a named preset (default sheng2020; --dem dsr/dynmod: a dem3d preset, "
                   "default dsr-example / dynmod-example)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="Dask scheduler address (default: a LocalCluster of "
                   "single-threaded workers, one per core)")
    p.add_argument("--workers", type=int, default=None, help="LocalCluster workers (default: the cores)")
    p.add_argument("--cache", metavar="DIR", help="run cache (default: .dem-cache beside the output JSON)")


def add_arguments(p):
    p.add_argument("curves", nargs="+", metavar="CURVES.csv", help="measured ITT curves, (--dem dsr) DSR sweeps or "
                   "(--dem dynmod) |E*| sweeps (contract schema)")
    add_common(p)
    p.add_argument("--fit", default=None, help="comma-separated factors/effects to fit (default the test's base: "
                   "stiffness,strength for itt, stiffness,viscosity for dsr and dynmod; e.g. stiffness,strength,interface:rap)")
    p.add_argument("--json", required=True, metavar="OUT.json", help="write the calibration here")
    p.add_argument("--plot", metavar="PNG", help="overlay of simulated and measured curves")
    p.add_argument("--max-iter", type=int, default=None, help="iterations of the fit: response-surface steps "
                   "(itt, default 5) or Levenberg–Marquardt iterations (dsr, dynmod, default 8)")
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
                             disk_mm=args.synth_disk_mm, slices=1 if args.synth_slices is None else args.synth_slices)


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


def _opt(name):
    return "--" + name.replace("_", "-")


def read_dataset(args, curves, out_json, tokens=(), option="--fit", start=None, names=None):
    """The measured curves with their DEM specimens (``--specimens`` or ``--synth-gradation``) and the
    ``sections`` object (None without it). Every refusal that needs no DEM specimen comes before any section
    is written: ``tokens`` (fitted under ``option``) whose condition must vary, and ``names`` ({option: effect
    names}, diagnose's ``--exclude`` / ``--include``) whose column must be a condition column.
    ``--dem dsr``: the measured sweeps on their lattice cylinder (or ``--specimens``), no sections."""
    from asphalt_dem.errors import InputError

    from . import effects as E
    from .protocol import get_test

    def precheck(ds, tokens, option):
        check_condition_effects(ds, tokens, option)
        for opt, xs in (names or {}).items():
            E.check_names(xs, opt, ds)

    name = getattr(args, "dem", None) or "itt"
    own = {"itt": ITT_OPTIONS, "dsr": DSR_OPTIONS, "dynmod": DYNMOD_OPTIONS}
    whose = {"itt": "the ITT", "dsr": "the virtual DSR", "dynmod": "the virtual dynamic-modulus test"}
    for other, opts in own.items():
        if other == name:
            continue
        for o in opts:
            if getattr(args, o, None) is not None:
                raise InputError(f"{_opt(o)} belongs to {whose[other]}", field=_opt(o),
                                 fix=(f"leave it out with --dem {name}" if other == "itt" else
                                      f"add --dem {other}, or leave it out"))
    if name == "dynmod":
        from .dynmod import DEFAULT_N_FREQUENCIES as NF

        test = get_test("dynmod")
        kw = dict(n_frequencies=NF if args.dynmod_frequencies is None else args.dynmod_frequencies,
                  temperature_C=args.dynmod_temperature_c, size_mm=args.dynmod_size_mm,
                  element_mm=args.dynmod_element_mm, seed=0 if args.dynmod_seed is None else args.dynmod_seed,
                  params=start)
        ds = test.read(curves, None, attach=False, **kw)
        precheck(ds, tokens, option)
        return test.read(curves, args.specimens, **kw), None
    if name == "dsr":
        from .dsr import DEFAULT_GEOMETRY_MM, DEFAULT_N_FREQUENCIES

        test = get_test("dsr")
        geo = tuple(d if v is None else v for v, d in zip((args.dsr_diameter_mm, args.dsr_gap_mm, args.dsr_particle_mm),
                                                          DEFAULT_GEOMETRY_MM))
        kw = dict(n_frequencies=DEFAULT_N_FREQUENCIES if args.dsr_frequencies is None else args.dsr_frequencies,
                  temperature_C=args.dsr_temperature_c, geometry_mm=geo, params=start)
        ds = test.read(curves, None, attach=False, **kw)
        precheck(ds, tokens, option)
        return test.read(curves, args.specimens, **kw), None
    sections = _sections(args, out_json)
    if sections is None and not args.specimens:
        raise InputError("the measured curves need their DEM specimens", field="--specimens",
                         fix="give --specimens DIR holding DIR/SPECIMEN.npz for every measured specimen, or "
                             "--synth-gradation FILE[:COLUMN] to synthesise sections from the gradation")
    test = get_test(getattr(args, "dem", None) or "itt")
    ds = test.read(curves, None, rate_mm_min=args.rate_mm_min, attach=False)
    precheck(ds, tokens, option)
    ds = test.read(curves, args.specimens, rate_mm_min=args.rate_mm_min, sections=sections)
    return ds, sections


def _stack_path(ms):
    """A stack's path in the inputs JSON: its own folder ``DIR/SPECIMEN`` when its section files are that folder's,
    else their paths joined by '; ' (synthetic sections share one folder with the other specimens')."""
    import os

    paths = [p for _, p, _ in ms.sections()]
    dirs = {os.path.dirname(p) for p in paths}
    if len(dirs) == 1 and os.path.basename(next(iter(dirs))) == ms.specimen:
        return next(iter(dirs))
    return "; ".join(paths)


def inputs_json(ds, sections):
    """What the output JSON says about the inputs: the rate rule and, with --synth-gradation, the sections (a test
    with its own ``inputs_json``, the virtual DSR: its sweeps, simulated frequencies and specimens)."""
    from .protocol import get_test, rate_rule, scaling_rule

    t = get_test(ds.test)
    if hasattr(t, "inputs_json"):
        return t.inputs_json(ds)

    out = {"rate_mm_min": rate_rule(ds), "quasi_static": scaling_rule(ds),
           # a stack: its folder (the sections' common parent) with the stack's hash; each file's own in 'sections'
           "specimens": {ms.specimen: {"path": (ms.spec_path if ms.n_sections == 1 else _stack_path(ms)),
                                       "content_hash": ms.spec_hash,
                                       **({"sections": [{"path": pth, "content_hash": h} for _, pth, h in ms.sections()],
                                           "combined": "stack: the sections' loads under one plate travel "
                                                       "(diagnose.dem.protocol.stack_results)"}
                                          if ms.n_sections > 1 else {})} for ms in ds.specimens}}
    if sections is not None:
        out["synth_sections"] = sections.to_json()
    return out


def run(args):
    from asphalt_dem.errors import InputError
    from asphalt_dem.fileio import write_json

    from . import effects as E
    from .fitting import calibrate, load_start

    from .protocol import get_test

    if args.max_iter is not None and args.max_iter < 1:
        raise InputError("must be at least 1", field="--max-iter", fix="use --max-iter 5, or leave it out")
    test = get_test(args.dem or "itt")
    fit = [t.strip() for t in (args.fit if args.fit is not None else ",".join(test.base)).split(",") if t.strip()]
    if not fit:
        raise InputError("no factor to fit", field="--fit", fix="e.g. --fit " + ",".join(test.base))
    for t in fit:
        E.make(t, None)  # unknown names are refused before anything is read
    start = load_start(args.params, args.preset, test)
    ds, sections = read_dataset(args, args.curves, args.json, fit, "--fit", start=start)
    for t in fit:
        E.make(t, ds)
    log = None if args.quiet else (lambda s: print(s, file=sys.stderr))
    with make_runner(args, args.json) as runner:
        cal = calibrate(None, dataset=ds, params=start, fit=fit, runner=runner, max_iter=args.max_iter, log=log)
    out = cal.to_json()
    out["inputs"] = inputs_json(ds, sections)
    if args.plot:
        from .report import plot_overlay

        (getattr(test, "plot_overlay", None) or plot_overlay)(
            ds, cal.fit.point.results, args.plot,
            title=f"calibrated {cal.fit.model.string}: simulated (lines) vs measured (markers)")
        out["files"] = [str(args.plot)]
    write_json(args.json, out)
    e = out["error"]
    if hasattr(test, "summary"):
        err_text = test.summary(e)
    else:
        err_text = f"peak load error {e['peak_load_pct']:.2f} %, curve {e['curve_pct']:.2f} %"
    print(f"calibrate {cal.fit.model.string}: " + ", ".join(
        f"{k} = {v:.4g} ± {out['stderr'][k]:.2g}" for k, v in out["factors"].items())
        + "".join(f", correlation {a}/{b} {out['correlation']['matrix'][i][j]:+.2f}"
                  for i, a in enumerate(out["correlation"]["names"])
                  for j, b in enumerate(out["correlation"]["names"])
                  if i < j and isinstance(out["correlation"]["matrix"][i][j], float))
        + f"; {err_text} ({out['runs']['runs']} runs, {out['runs']['cache_hits']} from the cache)")
    return 0
