"""``asphalt-dem diagnose CURVES.csv --dem itt --specimens DIR --params START.json --json OUT.json [--report DIR]``
and ``asphalt-dem diagnose SWEEPS.csv --dem dsr --params P.json --json OUT.json [--report DIR]``."""
from __future__ import annotations

import sys


def run_dem(args):
    from asphalt_dem.errors import InputError
    from asphalt_dem.fileio import write_json

    from . import effects as E
    from .cli_calibrate import inputs_json, make_runner, read_dataset
    from .fitting import load_start
    from .ladder import REFIT_TOP, diagnose_dem

    from .protocol import get_test

    test = get_test(args.dem)
    # the rheology diagnose's own options: a DEM diagnosis has no use for them (said, not silently dropped)
    for opt, given in (("--seed", args.seed is not None), ("--tref-c", args.tref_c is not None),
                       ("--no-kk", args.no_kk)):
        if given:
            raise InputError(f"{opt} belongs to the rheology diagnose (--model), not to --dem {args.dem}",
                             field=opt, fix=f"leave {opt} out with --dem")
    if args.model:
        raise InputError(f"--model names a rheology model; the DEM's base is {'+'.join(test.base)} with --dem {args.dem}",
                         field="--model", fix="leave --model out with --dem")
    args.refit_top = REFIT_TOP if args.refit_top is None else args.refit_top
    args.max_steps = 3 if args.max_steps is None else args.max_steps
    if args.refit_top < 1:
        raise InputError("must be at least 1", field="--refit-top", fix=f"use --refit-top {REFIT_TOP}")
    if args.max_steps < 0:
        raise InputError("must be 0 or more", field="--max-steps", fix="use --max-steps 3")
    exclude = tuple(x.strip() for x in args.exclude.split(",") if x.strip())
    include = tuple(x.strip() for x in (args.include or "").split(",") if x.strip())
    for opt, xs in (("--exclude", exclude), ("--include", include)):
        E.check_names(xs, opt)  # the names now; diagnose_dem checks the columns against the data
    start = load_start(args.params, args.preset, test)
    ds, sections = read_dataset(args, args.data, args.json, start=start,
                                names={"--exclude": exclude, "--include": include})
    log = None if args.quiet else (lambda s: print(f"diagnose: {s}", file=sys.stderr))
    with make_runner(args, args.json) as runner:
        d = diagnose_dem(dataset=ds, params=start, runner=runner, exclude=exclude, refit_top=args.refit_top,
                         max_steps=args.max_steps, log=log,
                         backward=args.backward_check is not False, polish=args.polish or "auto", include=include)
    if args.report:
        from .report import write_report

        d.files = (getattr(test, "write_report", None) or write_report)(d, args.report)
    out = d.to_json()
    out["inputs"] = inputs_json(ds, sections)
    write_json(args.json, out)
    e0, e = d.steps[0].error, d.final_error
    nz = d.noise
    dropped = f" (dropped by the backward check: {', '.join(d.dropped)})" if d.dropped else ""
    if hasattr(test, "summary"):
        print(f"{d.start_model} -> {d.final_model}: missing {d.missing or 'nothing'}{dropped}; base {test.summary(e0)} -> "
              f"final {test.summary(e, nz)}; {runner.stats['runs']} runs, {runner.stats['cache_hits']} from the cache")
        return 0
    print(f"{d.start_model} -> {d.final_model}: missing {d.missing or 'nothing'}{dropped}; peak load error "
          f"{e0['peak_load_pct']:.2f} -> {e['peak_load_pct']:.2f} %, curve {e0['curve_pct']:.2f} -> {e['curve_pct']:.2f} %"
          + (f" (replicate scatter {nz.peak_load_pct:.2f} %, {nz.curve_pct:.2f} %)" if nz.available else "")
          + f"; {runner.stats['runs']} runs, {runner.stats['cache_hits']} from the cache")
    return 0
