"""``asphalt-dem dynmod``: virtual tension–compression dynamic-modulus test on a 3D mixture prism."""
from __future__ import annotations

from pathlib import Path

from asphalt_dem.fileio import write_json

from ._cli_common import measured_sweep, parse_frequencies, read_params

def add_arguments(p):
    p.add_argument("--params", required=True, help="P.json: mastic Km_Pa, Cm_Pa_s, Kk_Pa, Ck_Pa_s "
                   "(tensile, or K_Pa/C_Pa_s lists for gk:N) [, modified {...} | modified_factor], or a "
                   "preset name / {\"preset\": NAME, ...} (asphalt-dem params NAME)")
    p.add_argument("--json", required=True, help="output JSON")
    p.add_argument("--frequencies-hz", default="1,2,5,10", help="comma-separated (default %(default)s)")
    p.add_argument("--modified-fraction", default="0",
                   help="rejuvenator-modified mastic as a MASS fraction of the mixture, as the capsule study "
                        "counts it (Case 2: 0.003 = 0.30 wt %%), or 'all' (Case 1: every mastic element; 1 "
                        "means the same); local effect; the JSON says how many elements and contacts")
    p.add_argument("--modified-wt-pct", type=float, default=None,
                   help="the same in mass per cent of the mixture (capsule Case 2: 0.30)")
    p.add_argument("--modified-elements", type=int, default=None,
                   help="modify exactly this many mastic elements (the paper's Case 2: 235 of 24,907)")
    p.add_argument("--size-mm", default=None, help="prism x,y,z (loaded along z; default 50,50,80 or the preset's)")
    p.add_argument("--element-mm", type=float, default=None,
                   help="lattice element size (default 4, or the preset's: capsule-prism 1.95 = 28,392 elements)")
    p.add_argument("--aggregate-fraction", type=float, default=None,
                   help="coarse aggregate (> 2 mm) volume fraction (default 0.45)")
    p.add_argument("--aggregate-E-gpa", type=float, default=None,
                   help="aggregate modulus (default 120 GPa = the capsule study's 1.20e8 kPa)")
    p.add_argument("--strain", type=float, default=None, help="axial strain amplitude (default 1e-4)")
    p.add_argument("--omega-ratio", type=float, default=0.2)
    p.add_argument("--cycles", type=int, default=3)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--measured", default=None, help="measurement CSV (test = dynmod) to overlay")
    p.add_argument("--plot", default=None, help="|E*|, φ picture PNG (also _specimen, _forces, _loops PNGs)")
    p.add_argument("--vtk", default=None, help="folder for VTK files after the last frequency")
    p.add_argument("--resume", action="store_true",
                   help="reuse the frequencies finished by an interrupted run (checkpoint OUT.json.partial.json)")
    p.add_argument("--threads", type=int, default=None)


def run(args):
    """Load, call the library (:func:`dem3d.dynmod.run`), write."""
    from . import dynmod, plots

    params = read_params(args.params)
    freqs = parse_frequencies(args.frequencies_hz)
    size, element = dynmod.geometry(params, args.size_mm, args.element_mm, where=args.params)
    measured = measured_sweep(args.measured, "dynmod") if args.measured else None
    out = dynmod.run(params, freqs, size=size, element=element,
                     aggregate_fraction=args.aggregate_fraction, modified_fraction=args.modified_fraction,
                     modified_wt_pct=args.modified_wt_pct, strain=args.strain, omega_ratio=args.omega_ratio,
                     n_cycles=args.cycles, seed=args.seed,
                     E_agg=None if args.aggregate_E_gpa is None else args.aggregate_E_gpa * 1e9,
                     keep_series=True, threads=args.threads, modified_elements=args.modified_elements,
                     checkpoint=f"{args.json}.partial.json", resume=args.resume)
    runs, test = out.pop("_series"), out.pop("_test")
    if measured is not None:
        out["measured"] = [{"frequency_Hz": float(f), "E_star_MPa": float(e), "phase_deg": float(d)}
                           for f, e, d in zip(measured["frequency_Hz"], measured["E_star_MPa"], measured["phase_deg"])]
    if args.plot:
        plots.dynmod_pictures(out, test, runs, args.plot, measured)
    if args.vtk:
        from .vtk import export_vtk

        out["vtk"] = [str(p) for p in export_vtk(test.model, test.spec, args.vtk, "dynmod")]
    write_json(args.json, out)
    Path(f"{args.json}.partial.json").unlink(missing_ok=True)
    for p in out["points"]:
        print(f"{p['frequency_Hz']:8g} Hz  |E*| {p['E_star_MPa']:.0f} MPa  φ {p['phase_deg']:.2f}°")
    print(f"{out['n_particles']} elements ({out['n_aggregates']} aggregates, {out['n_modified_elements']} "
          f"modified = {100 * out['modified_mass_fraction_of_mixture']:.3g} wt % of the mixture, "
          f"{out['n_modified_contacts']} contacts), {out['steps']} steps, {out['wall_s']:.1f} s -> {args.json}")
    return 0
