"""``asphalt-dem mscr DATA.csv --model MODEL [--measured MSCR.csv] --json OUT [--plot PNG]`` —
fit MODEL to the frequency sweep(s), predict MSCR (ASTM D7405) at ``--temperature-C`` (64 °C) from it
and compare with measured MSCR results when given.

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
    from . import fit
    from .mscr import measured_summary, predict

    try:
        levels = tuple(float(s) for s in args.stress_kPa.split(",") if s.strip())
    except ValueError:
        raise InputError(f"'{args.stress_kPa}' is not a list of numbers", field="--stress-kPa",
                         fix="write e.g. 0.1,3.2") from None
    if not levels or min(levels) <= 0:
        raise InputError("stress levels must be positive", field="--stress-kPa", fix="write e.g. 0.1,3.2")
    if args.cycles < 1:
        raise InputError("--cycles must be ≥ 1", field="--cycles", fix="ASTM D7405 uses 10")
    meas = load(list(args.data) + ([args.measured] if args.measured else []))
    sweep = meas.sweep
    T = sweep.temperature_C
    if not (T.min() - 15 <= args.temperature_C <= T.max() + 15):
        raise InputError(f"{args.temperature_C:g} °C is far outside the sweep's {T.min():g}–{T.max():g} °C",
                         field="--temperature-C", fix="give sweep data that bracket the MSCR temperature")
    res = fit(sweep, args.model, objective=args.objective, tref_C=args.tref_C)
    pred = predict(res, stress_kPa=levels, temperature_C=args.temperature_C, n_cycles=args.cycles,
                   curve=bool(args.plot))
    out = {"model": res.model, "fit": res.to_json(), "temperature_C": args.temperature_C,
           "method": pred["method"], "predicted": pred["levels"]}
    meas_sum = None
    if meas.mscr is not None:
        meas_sum = measured_summary(meas.mscr)
        out["measured"] = meas_sum
        cmp = []
        for lv in pred["levels"]:
            mm = [m for m in meas_sum if abs(m["stress_kPa"] - lv["stress_kPa"]) < 1e-9]
            if mm:
                m = mm[0]
                cmp.append({"stress_kPa": lv["stress_kPa"],
                            "recovery_pct_predicted": lv["recovery_pct"], "recovery_pct_measured": m["recovery_pct"],
                            "Jnr_1_kPa_predicted": lv["Jnr_1_kPa"], "Jnr_1_kPa_measured": m["Jnr_1_kPa"],
                            "Jnr_ratio": lv["Jnr_1_kPa"] / m["Jnr_1_kPa"]})
        out["comparison"] = cmp
    write_json(args.json, {k: v for k, v in out.items()})
    if args.plot:
        from .plots import mscr_figure

        mscr_figure(pred, args.plot, meas_sum)
    for lv in pred["levels"]:
        line = f"{lv['stress_kPa']:g} kPa: R {lv['recovery_pct']:.2f} %, Jnr {lv['Jnr_1_kPa']:.4g} 1/kPa"
        if meas_sum:
            mm = [m for m in meas_sum if abs(m["stress_kPa"] - lv["stress_kPa"]) < 1e-9]
            if mm:
                line += f"  (measured R {mm[0]['recovery_pct']:.2f} %, Jnr {mm[0]['Jnr_1_kPa']:.4g})"
        print(line, file=sys.stderr)
    return 0
