"""``asphalt-dem synth``: a synthetic asphalt cross-section photo and its exact truth label image.

Example::

    asphalt-dem synth -o out/synth.png --truth out/synth_labels.png --rap-pct 30 --seed 1 \\
        --grains-out out/synth_grains.png --json out/synth.json
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from asphalt_dem.errors import InputError


_IMAGE_EXT = (".png", ".jpg", ".jpeg", ".tif", ".tiff", ".bmp")


def add_arguments(p):
    p.add_argument("-o", "--output", required=True, metavar="IMG.png", help="photo-like RGB image to write")
    p.add_argument("--truth", required=True, metavar="LABELS.png",
                   help="truth label image (8-bit, phase ids 0 outside, 1 mortar, 2 aggregate, 3 RAP, 4 void)")
    p.add_argument("--rap-pct", type=float, default=20.0, help="RAP share of the coarse aggregate area, %% (default 20)")
    p.add_argument("--diameter-mm", type=float, default=100.0,
                   help="specimen diameter in mm (rect: width) (default 100)")
    p.add_argument("--pixel-mm", type=float, default=0.1, help="pixel size in mm (default 0.1)")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--void-pct", type=float, default=3.0, help="air-void area, %% of the specimen (default 3)")
    p.add_argument("--min-grain-mm", type=float, default=2.36,
                   help="finer aggregate stays in the mortar (default 2.36)")
    p.add_argument("--aggregate-pct", type=float, default=None,
                   help="coarse aggregate, %% of the section area (default from the gradation, ~55)")
    p.add_argument("--gradation", default=None, metavar="JSON|SIEVE:PASS,...",
                   help="gradation as a JSON file {sieve_mm: percent passing} or '19:100,9.5:70,4.75:48,2.36:34' "
                        "(default: dense AC-16)")
    p.add_argument("--shape", choices=("circle", "rect"), default="circle",
                   help="circle: core section on a background; rect: prism/slab filling the frame")
    p.add_argument("--height-mm", type=float, default=None, help="rect: section height in mm (default: diameter)")
    p.add_argument("--background", choices=("light", "dark"), default="light", help="table outside the disc")
    p.add_argument("--no-lighting", action="store_true", help="no uneven lighting")
    p.add_argument("--no-noise", action="store_true", help="no sensor noise")
    p.add_argument("--contact-pct", type=float, default=10.0,
                   help="%% of the grains drawn filling their packing shell: such neighbours touch (default 10)")
    p.add_argument("--no-shake", action="store_true", help="let the grains settle under gravity only (no shaking)")
    p.add_argument("--grains-out", metavar="GRAINS.png", default=None,
                   help="also write the grain-id image (16-bit PNG, 0 = no grain)")
    p.add_argument("--json", metavar="OUT.json", default=None,
                   help="also write a summary: area fractions, n_grains, truth gradation, pixel_mm, center_px")


def _parse_gradation(text):
    if text is None:
        return None
    path = Path(text)
    if path.suffix.lower() == ".json":
        try:
            data = json.loads(path.read_text())
        except FileNotFoundError:
            raise InputError("file not found", path=path, field="--gradation", fix="give an existing JSON file") from None
        except (OSError, json.JSONDecodeError) as e:
            raise InputError(f"cannot read gradation JSON ({e})", path=path, field="--gradation",
                             fix='write {"19": 100, "9.5": 70, ...}') from None
        if isinstance(data, dict) and "gradation" in data:
            data = data["gradation"]
        return data
    try:
        pairs = [item.split(":") for item in text.split(",") if item.strip()]
        return {float(a): float(b) for a, b in pairs}
    except ValueError:
        raise InputError(f"cannot parse gradation {text!r}", field="--gradation",
                         fix="write SIEVE_MM:PERCENT pairs separated by commas, e.g. 19:100,9.5:70,4.75:48,2.36:34") from None


def _check_out(path, option, exts):
    path = Path(path)
    if path.suffix.lower() not in exts:
        raise InputError(f"unsupported image type {path.suffix or '(none)'}", path=path, field=option,
                         fix=f"use one of {', '.join(exts)} (lossless: the truth must stay exact)")
    return path


def write_section(sec, output, truth, grains_out=None, json_out=None):
    """Write a Section: photo (RGB), truth labels (8-bit), grain ids (16-bit) and a JSON summary, atomically."""
    import cv2

    from asphalt_dem.fileio import atomic_path, write_json

    from .synth import grain_gradation

    if sec.n_grains > 65535 and grains_out:
        raise InputError(f"{sec.n_grains} grains do not fit a 16-bit image", path=grains_out, field="--grains-out",
                         fix="use a smaller section or larger pixel")
    items = [(output, sec.image[..., ::-1].copy()), (truth, sec.labels)]
    if grains_out:
        items.append((grains_out, sec.grains.astype(np.uint16)))
    summary = None
    if json_out:
        summary = {
            "image": str(output), "truth": str(truth), "grains": str(grains_out) if grains_out else None,
            "pixel_mm": sec.pixel_mm, "diameter_mm": sec.diameter_mm, "shape": sec.shape,
            "center_px": list(sec.center_px), "n_grains": sec.n_grains,
            "area_fraction": sec.area_fractions(),
            "rap_share_of_aggregate_pct": _rap_share(sec),
            "gradation_input": {str(k): v for k, v in sorted(sec.gradation.items())},
            "gradation": {str(k): (None if v != v else v)  # no grains: null, not NaN
                          for k, v in grain_gradation(sec.grains, sec.pixel_mm, min_grain_mm=0.0).items()},
            "min_grain_mm": sec.min_grain_mm,
            "info": {k: v for k, v in sec.info.items() if np.isscalar(v)},
        }
    # every file goes to a temporary beside its target; all are renamed only when all are written
    import contextlib

    with contextlib.ExitStack() as stack:
        for path, arr in items:
            path = Path(path)
            tmp = stack.enter_context(atomic_path(path, suffix=path.suffix))
            if not cv2.imwrite(str(tmp), arr):
                raise InputError("could not write the image", path=path, fix="check the folder and the file type")
        if summary is not None:
            tmp = stack.enter_context(atomic_path(json_out))
            write_json(tmp, summary)


def _rap_share(sec):
    fr = sec.area_fractions()
    agg = fr["rap"] + fr["aggregate"]
    return 100.0 * fr["rap"] / agg if agg > 0 else 0.0


def run(args):
    from .synth import make_section

    out = _check_out(args.output, "-o", _IMAGE_EXT)
    truth = _check_out(args.truth, "--truth", (".png", ".tif", ".tiff", ".bmp"))
    grains_out = _check_out(args.grains_out, "--grains-out", (".png", ".tif", ".tiff")) if args.grains_out else None
    if len({out.resolve(), truth.resolve()} | ({grains_out.resolve()} if grains_out else set())) < 2 + bool(grains_out):
        raise InputError("output paths must differ", field="-o/--truth/--grains-out", fix="give distinct file names")
    sec = make_section(diameter_mm=args.diameter_mm, pixel_mm=args.pixel_mm, rap_pct=args.rap_pct, seed=args.seed,
                       gradation=_parse_gradation(args.gradation), void_pct=args.void_pct,
                       lighting=not args.no_lighting, noise=not args.no_noise, min_grain_mm=args.min_grain_mm,
                       shape=args.shape, height_mm=args.height_mm, aggregate_pct=args.aggregate_pct,
                       background=args.background, shake=not args.no_shake, contact_pct=args.contact_pct)
    write_section(sec, out, truth, grains_out, args.json)
    fr = sec.area_fractions()
    print(f"synth: {sec.image.shape[1]}x{sec.image.shape[0]} px, pixel {sec.pixel_mm} mm, {sec.n_grains} grains, "
          f"aggregate {100 * fr['aggregate']:.1f} %, RAP {100 * fr['rap']:.1f} % "
          f"({_rap_share(sec):.1f} % of the aggregate), mortar {100 * fr['mortar']:.1f} %, "
          f"void {100 * fr['void']:.1f} %  -> {out}, {truth}" + (f", {grains_out}" if grains_out else ""))
    return 0
