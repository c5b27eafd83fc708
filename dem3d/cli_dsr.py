"""``asphalt-dem dsr``: virtual DSR frequency sweep on a 3D DEM mastic specimen."""
from __future__ import annotations

from pathlib import Path

from asphalt_dem.errors import InputError
from asphalt_dem.fileio import write_json

from ._cli_common import measured_sweep, parse_frequencies, read_params

def add_arguments(p):
    p.add_argument("--params", required=True, help="P.json: Km_Pa, Cm_Pa_s, Kk_Pa, Ck_Pa_s "
                   "[, filler_volume_fraction, rubber_volume_fraction, limestone_G_Pa, rubber_G_Pa], or a preset "
                   "name (vignali-massma, vignali-mas0.7, vignali-mas1.2, …-mastic, lin-dsr; asphalt-dem params NAME) "
                   "or a P.json naming one ({\"preset\": NAME, ...overrides})")
    p.add_argument("--json", required=True, help="output JSON")
    p.add_argument("--frequencies-hz", default="0.01,0.1,1,10",
                   help="comma-separated (default %(default)s), or 'measured': the frequencies of --measured")
    p.add_argument("--diameter-mm", type=float, default=None, help="plate diameter (default 8, or the preset's)")
    p.add_argument("--gap-mm", type=float, default=None, help="gap (default 2, or the preset's)")
    p.add_argument("--specimen", default=None,
                   help="sc (simple-cubic lattice, default), random (radius-expansion packing, "
                        "calibrated), or a dem3d specimen .npz")
    p.add_argument("--save-specimen", default=None, help="write the specimen used to this .npz")
    p.add_argument("--particle-mm", type=float, default=None, help="sphere diameter (default 0.2, or the preset's)")
    from .contacts import binder_law_names

    p.add_argument("--law", default="burgers", choices=binder_law_names(),
                   help="bitumen contact law (default burgers; a binder network, burgers+network, "
                        "comes from Ge_Pa in P.json)")
    p.add_argument("--strain", type=float, default=1e-3, help="rim shear strain amplitude (default 1e-3)")
    p.add_argument("--omega-ratio", type=float, default=None,
                   help="loading / first torsional frequency set by mass scaling (default 0.2; 0.1 for a random packing)")
    p.add_argument("--cycles", type=int, default=3, help="cycles per frequency (default 3, fit on the last 2)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--no-calibrate", action="store_true", help="use the analytic lattice factor (β = 1)")
    p.add_argument("--measured", default=None,
                   help="measurement CSV (contract schema): overlaid, and the DEM's error against it reported")
    p.add_argument("--measured-temperature-c", type=float, default=None,
                   help="temperature of the measured rows to compare (default: P.json's Tref_C, or the file's "
                        "only temperature; with --temperatures-c each point its own)")
    p.add_argument("--plot", default=None, help="sweep picture PNG (also _specimen, _forces, _loops PNGs)")
    p.add_argument("--vtk", default=None, help="folder for VTK files of the last frequency")
    p.add_argument("--temperatures-c", default=None,
                   help="temperature sweep through the macroscopic WLF shift (P.json: C1, C2_K, Tref_C)")
    p.add_argument("--mscr", default=None, metavar="MSCR.json",
                   help="also run the virtual MSCR (1 s creep / 9 s recovery, 0.1 and 3.2 kPa) on the specimen")
    p.add_argument("--mscr-cycles", type=int, default=1, help="MSCR cycles per stress level (ASTM: 10; default 1)")
    p.add_argument("--resume", action="store_true",
                   help="reuse the points finished by an interrupted run (checkpoint OUT.json.partial.json)")
    p.add_argument("--threads", type=int, default=None)


def run(args):
    """Load, call the library (:mod:`dem3d.dsr`, :mod:`dem3d.measured`), write."""
    from asphalt_dem.jit import set_threads

    from . import dsr, measured as meas, plots

    if args.threads:
        set_threads(args.threads)
    params = read_params(args.params)
    args.diameter_mm, args.gap_mm, args.particle_mm = dsr.geometry(params, args.diameter_mm, args.gap_mm,
                                                                   args.particle_mm, where=args.params)
    measured = measured_sweep(args.measured, "dsr") if args.measured else None
    temps = parse_frequencies(args.temperatures_c, "--temperatures-c") if args.temperatures_c else None
    freqs_arg = args.frequencies_hz if str(args.frequencies_hz).strip() == "measured" else parse_frequencies(args.frequencies_hz)
    freqs, T_cmp = meas.settle(measured, freqs_arg, params, args.measured_temperature_c, temps)
    out = dsr.sweep(params, freqs, diameter=args.diameter_mm * 1e-3, gap=args.gap_mm * 1e-3,
                    particle=args.particle_mm * 1e-3, law=args.law, strain=args.strain,
                    omega_ratio=args.omega_ratio, n_cycles=args.cycles, seed=args.seed,
                    specimen=args.specimen, calibrate=not args.no_calibrate, keep_series=True,
                    temperatures=temps, checkpoint=f"{args.json}.partial.json", resume=args.resume,
                    threads=args.threads)
    runs, test = out.pop("_series"), out.pop("_test")
    if args.save_specimen:
        test.spec.save(args.save_specimen)
    if measured is not None:
        out["error_vs_measured"] = meas.compare_with_measured(out, measured, T_cmp)
        out["measured"] = meas.overlay(measured, T_cmp, temps)
        if temps is None:  # the picture overlays the rows compared with, not every temperature of the file
            measured = meas.subset(measured, meas.measured_rows(measured, T_cmp))
    out["error_vs_analytic"] = dsr.error_vs_analytic(out)
    if args.plot:
        out["analytic_curve"] = dsr.analytic_curve(test.mastic, freqs)
        plots.dsr_pictures(out, test, runs, args.plot, measured, T_cmp)
    if args.vtk:
        from .vtk import export_vtk

        out["vtk"] = [str(p) for p in export_vtk(test.model, test.spec, args.vtk, "dsr")]
    write_json(args.json, out)
    Path(f"{args.json}.partial.json").unlink(missing_ok=True)
    if args.mscr:
        from . import mscr

        if args.mscr_cycles < 1:
            raise InputError("--mscr-cycles must be ≥ 1", field="--mscr-cycles", fix="use 1 (fast) or 10 (ASTM)")
        res = mscr.run(params, n_cycles=args.mscr_cycles, diameter=args.diameter_mm * 1e-3,
                       gap=args.gap_mm * 1e-3, particle=max(args.particle_mm, 0.4) * 1e-3)
        t, g, gref = res.pop("_curve")
        if args.plot:
            plots.plot_mscr(t, g, gref, f"{Path(args.plot).with_suffix('')}_mscr.png")
        write_json(args.mscr, res)
        for lv in res["levels"]:
            print(f"MSCR {lv['stress_kPa']:g} kPa: R {lv['recovery_pct']:.2f} % (model {lv['reference_recovery_pct']:.2f}), "
                  f"Jnr {lv['Jnr_1_kPa']:.4g} 1/kPa (model {lv['reference_Jnr_1_kPa']:.4g})")
    for p, a in zip(out["points"], out["analytic"]):
        print(f"{p['frequency_Hz']:8g} Hz  |G*| {p['G_star_Pa']:.4g} Pa (model {a['G_star_Pa']:.4g})  "
              f"δ {p['phase_deg']:.2f}° (model {a['phase_deg']:.2f}°)")
    if "error_vs_measured" in out:
        e = out["error_vs_measured"]
        print(f"against the measurements ({e['n_points']} points): DEM |G*| {e['G_star_pct']:.2f} %, "
              f"δ {e['phase_deg']:.2f}°; the model itself |G*| {e['model_G_star_pct']:.2f} %, δ {e['model_phase_deg']:.2f}°")
    print(f"{out['n_particles']} particles, {out['steps']} steps, {out['wall_s']:.1f} s -> {args.json}")
    return 0
