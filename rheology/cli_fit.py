"""``asphalt-dem fit DATA.csv [DATA2.csv …] --model MODEL --json OUT.json [--plot PNG]
[--objective NAME] [--tref-C T]`` — fit a linear-viscoelastic model to DSR / dynamic-modulus data.

Writes the contract's fit JSON: {"model", "params" (units in the names), "error": {"G_star_pct",
"phase_deg"}, "bic", "n_points"} plus "stderr", "aic", "tref_C", "shift_factors" (log10 a_T per
temperature), "objective", "kk_check" and the fitting details (:meth:`rheology.FitResult.document`).
The command loads, calls :func:`rheology.fit` and writes; the work is in the library.
"""
from __future__ import annotations

import sys

import numpy as np

from asphalt_dem.errors import InputError
from asphalt_dem.fileio import write_json
from asphalt_dem.measurements import load

def add_arguments(p):
    from . import effects, models
    from .fitting import OBJECTIVES

    p.add_argument("data", nargs="+", help="measurement CSV file(s) (test = dsr or dynmod)")
    p.add_argument("--model", required=True,
                   help=f"base+effect+…; bases: {', '.join(models.known())}; effects: {', '.join(effects.known())} "
                        "(e.g. 2s2p1d+tts, burgers+tts+stiffening:rap_pct+specimen)")
    p.add_argument("--json", required=True, help="output JSON path")
    p.add_argument("--plot", help="PNG with master curves of |G*| and δ, Black space and Cole–Cole")
    p.add_argument("--objective", default="default", choices=OBJECTIVES,
                   help="default: log-modulus and phase, every decade alike; lin2020: Lin et al. Eq. 3.7 "
                        "(relative G′, G″, δ); vignali: Vignali et al. Eq. 24 (relative G′, G″)")
    p.add_argument("--tref-C", type=float, default=None, help="reference temperature of the master curve (°C)")
    p.add_argument("--seed", type=int, default=0, help="seed of the multi-start perturbations")
    p.add_argument("--starts", type=int, default=4, help="number of starts (first: data-driven guess)")
    p.add_argument("--fix", action="append", default=[], metavar="NAME=VALUE",
                   help="hold a parameter fixed, e.g. --fix Gg_Pa=1e9 (repeatable)")


def run(args):
    from . import fit

    meas = load(args.data)
    sweep = meas.sweep
    if args.starts < 1:
        raise InputError("--starts must be ≥ 1", field="--starts", fix="give 1 or more")
    fixed = {}
    for item in args.fix:
        name, eq, val = item.partition("=")
        try:
            fixed[name.strip()] = float(val)
        except ValueError:
            raise InputError(f"'{item}' is not NAME=VALUE", field="--fix", fix="write e.g. --fix Gg_Pa=1e9") from None
        if not eq:
            raise InputError(f"'{item}' is not NAME=VALUE", field="--fix", fix="write e.g. --fix Gg_Pa=1e9")
    res = fit(sweep, args.model, objective=args.objective, tref_C=args.tref_C, seed=args.seed,
              n_starts=args.starts, fixed=fixed)
    out = res.document(sweep, args.data)
    write_json(args.json, out)
    if args.plot:
        from .plots import master_curve_figure

        master_curve_figure(sweep, res, args.plot)
    e = res.error
    print(f"{res.model}: |{'G' if sweep.test == 'dsr' else 'E'}*| error {e['G_star_pct']:.2f} %, phase error "
          f"{e['phase_deg']:.2f}°, BIC {res.bic:.1f}, {res.n_points} points, {res.wall_s:.2f} s"
          + ("" if res else f" (optimiser: {res.message})"), file=sys.stderr)
    for k, v in res.params.items():
        se = res.stderr[k]
        note = "(fixed)" if k in fixed else (f"± {se:.2g}" if np.isfinite(se) else "(at a bound: no standard error)")
        print(f"  {k:>20s} = {v:.6g} {note}", file=sys.stderr)
    return 0
