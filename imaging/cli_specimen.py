"""``asphalt-dem specimen``: cross-section image → disk specimen (.npz) for the 2D DEM.

Everything is computed first; files are written only once all stages succeeded (each atomically),
so a bad input leaves no partial output.
"""
from __future__ import annotations

from pathlib import Path

from asphalt_dem.errors import InputError


def add_arguments(p):
    p.add_argument("image", metavar="IMAGE", help="photo (PNG/JPEG/TIFF, 8/16-bit, grey or colour) or, "
                   "with --labels, a phase label image (0 outside, 1 mortar, 2 aggregate, 3 RAP, 4 void)")
    scale = p.add_mutually_exclusive_group(required=True)
    scale.add_argument("--pixel-mm", type=float, metavar="P", help="pixel size in mm")
    scale.add_argument("--diameter-mm", type=float, metavar="D",
                       help="specimen diameter in mm; the pixel size is D / the detected outline diameter")
    p.add_argument("--disk-mm", type=float, required=True, metavar="R", help="disk radius in mm")
    p.add_argument("-o", "--output", required=True, metavar="SPEC.npz", help="specimen file to write")
    p.add_argument("--labels", action="store_true", help="IMAGE is a phase label image: skip segmentation")
    p.add_argument("--aggregate-tone", choices=("auto", "light", "dark"), default="auto",
                   help="aggregates are the light phase (photos) or the dark one (processed/inverted images); "
                        "auto decides (default)")
    p.add_argument("--rap-mask", metavar="MASK", help="image of the same size, non-zero on RAP aggregates")
    p.add_argument("--labels-out", metavar="LABELS.png", help="write the phase label image (input size)")
    p.add_argument("--grains-out", metavar="GRAINS.png",
                   help="write the grain-id image (16-bit PNG/TIFF, 0 = no grain, ids = the grain table's labels)")
    p.add_argument("--grains", metavar="GRAINS.png",
                   help="with --labels: the grains as an id image (e.g. a corrected --grains-out) instead of "
                        "separating the aggregate anew")
    p.add_argument("--outline", default="auto", metavar="auto|circle|rect|none|MASK.png",
                   help="specimen outline: auto (default: a circle, also one cut by the image frame, else a "
                        "rectangle on a background, else with --pixel-mm the full frame), circle, rect, none "
                        "(the whole image is the specimen) or a mask image of the same size, non-zero inside")
    p.add_argument("--rap", choices=("auto", "none"), default=None,
                   help="without --rap-mask: auto = classify RAP by the dark binder-film rim of every grain; "
                        "none = no RAP. Default: RAP only when the film evidence is strong (a colour image and a "
                        "bimodal rim contrast; the JSON 'rap' says why), so a virgin mix, a grey or processed "
                        "scan never gains RAP")
    p.add_argument("--plot", metavar="PNG", help="write a 4-panel picture here and the panels beside it")
    p.add_argument("--json", metavar="OUT", help="write the summary JSON here")
    p.add_argument("--lattice", choices=("hex", "square"), default="hex",
                   help="disk lattice (default hex: densest, isotropic)")
    p.add_argument("--assign", choices=("center", "majority"), default="center",
                   help="disk phase from the pixel at its centre (default, unbiased) or the majority inside it")
    p.add_argument("--thickness-mm", type=float, default=50.0, metavar="T",
                   help="specimen thickness in mm (default 50)")
    p.add_argument("--gradation-measure", choices=("eq_diameter", "feret_min", "feret_max"),
                   default="eq_diameter", help="grain size measure for the 2D gradation (default eq_diameter)")


def _check_out(path, what, suffixes):
    path = Path(path)
    if path.suffix.lower() not in suffixes:
        raise InputError(f"{what} must end in {' or '.join(suffixes)}", path=path, field=what,
                         fix=f"name it e.g. out{suffixes[0]}")
    if path.exists() and path.is_dir():
        raise InputError("is a folder", path=path, field=what, fix="give a file name")
    return path


def run(args):
    from asphalt_dem.fileio import write_json

    from ._io import write_grains, write_labels
    from .pipeline import image_to_specimen
    from .specimen_io import save_specimen

    out = _check_out(args.output, "-o", (".npz",))
    if args.labels_out:
        _check_out(args.labels_out, "--labels-out", (".png", ".tif", ".tiff"))
    if args.grains_out:
        _check_out(args.grains_out, "--grains-out", (".png", ".tif", ".tiff"))
    if args.grains and not args.labels:
        raise InputError("--grains needs --labels (a grain-id image goes with a phase label image)",
                         path=args.grains, field="--grains", fix="add --labels LABELS.png, or drop --grains")
    if args.plot:
        _check_out(args.plot, "--plot", (".png",))
    if args.json:
        _check_out(args.json, "--json", (".json",))
    res = image_to_specimen(args.image, labels=args.labels, rap_mask=args.rap_mask, pixel_mm=args.pixel_mm,
                            diameter_mm=args.diameter_mm, disk_mm=args.disk_mm,
                            aggregate_tone=args.aggregate_tone, lattice=args.lattice, assign=args.assign,
                            thickness_mm=args.thickness_mm, measure=args.gradation_measure,
                            outline=args.outline, rap=args.rap, grains=args.grains)
    # all stages done: now write, each file atomically
    save_specimen(out, res.specimen)
    if args.labels_out:
        write_labels(args.labels_out, res.labels)
    if args.grains_out:
        write_grains(args.grains_out, res.grains)
    if args.plot:
        from ._plots import plot_result

        plot_result(res, args.plot)
    s = res.summary()
    if args.json:
        write_json(args.json, s)
    n = s["n_disks"]
    print(f"{args.image}: pixel {s['pixel_mm']:.4g} mm ({s['pixel_size_from']}); {s['n_grains']} grains; "
          f"{s['n_disks_total']} disks (mortar {n['mortar']}, aggregate {n['aggregate']}, rap {n['rap']}, "
          f"void {n['void']}) -> {out}")
    o, sep, rap = s["outline"], s["separation"], s["rap"]
    print(f"  outline: {o['kind']} ({o['method']}; visible {100 * o['visible_fraction']:.0f} %, fit residual "
          f"{o['fit_residual_px']:.2f} px); RAP: {res.segmentation.get('rap_from', rap.get('mode', ''))}"
          + (f"; grains {sep['n_grains_range'][0]}-{sep['n_grains_range'][1]} by the separation scores"
             if sep.get("scored") else ""))
    for w in res.warnings:
        print(f"warning: {w}")
    return 0
