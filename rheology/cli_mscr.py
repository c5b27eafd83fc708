"""``asphalt-dem mscr DATA.csv --model MODEL [--measured MSCR.csv] --json OUT [--plot PNG]`` —
fit MODEL to the frequency sweep(s), predict MSCR (ASTM D7405) at ``--temperature-C`` (64 °C) from it
and compare with measured MSCR results when given.

The command loads, calls :func:`rheology.mscr.from_sweep` and writes; the work is in the library.
"""
from __future__ import annotations

import sys

from asphalt_dem.errors import InputError
from asphalt_dem.fileio import write_json
from asphalt_dem.measurements import load

def add_arguments(p):
    p.add_argument("data", nargs="+", help="frequency-sweep CSV file(s) (a file with test=mscr rows is used as measured)")
    p.add_argument("--model", default="2s2p1d+tts", help="model string (default 2s2p1d+tts)")
    p.add_argument("--measured", help="measured MSCR CSV (test=mscr rows)")
    p.add_argument("--json", required=True, help="output JSON path")
    p.add_argument("--plot", help="PNG of the predicted strain history")
    p.add_argument("--temperature-C", type=float, default=64.0, help="test temperature (°C), default 64")
    p.add_argument("--stress-kPa", default="0.1,3.2", help="stress levels, comma-separated (default 0.1,3.2)")
    p.add_argument("--cycles", type=int, default=10, help="cycles per stress level (default 10)")
    p.add_argument("--objective", default="default", help="fit objective (see asphalt-dem fit)")
    p.add_argument("--tref-C", type=float, default=None, help="reference temperature of the fit")


def run(args):
    from .mscr import from_sweep, matching_level

    try:
        levels = tuple(float(s) for s in args.stress_kPa.split(",") if s.strip())
    except ValueError:
        raise InputError(f"'{args.stress_kPa}' is not a list of numbers", field="--stress-kPa",
                         fix="write e.g. 0.1,3.2") from None
    meas = load(list(args.data) + ([args.measured] if args.measured else []))
    out, pred, meas_sum = from_sweep(meas.sweep, args.model, meas.mscr, temperature_C=args.temperature_C,
                                     stress_kPa=levels, n_cycles=args.cycles, objective=args.objective,
                                     tref_C=args.tref_C, curve=bool(args.plot))
    write_json(args.json, out)
    if args.plot:
        from .plots import mscr_figure

        mscr_figure(pred, args.plot, meas_sum)
    for lv in pred["levels"]:
        line = f"{lv['stress_kPa']:g} kPa: R {lv['recovery_pct']:.2f} %, Jnr {lv['Jnr_1_kPa']:.4g} 1/kPa"
        m = matching_level(meas_sum, lv["stress_kPa"])
        if m is not None:
            line += f"  (measured R {m['recovery_pct']:.2f} %, Jnr {m['Jnr_1_kPa']:.4g})"
        print(line, file=sys.stderr)
    return 0
