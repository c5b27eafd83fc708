"""Benchmark of the image → specimen pipeline: speed on a 2400 × 2400 photo, accuracy on five sections,
the hard photos of issue #13 and dense packings.

    python bench/imaging.py [--json OUT.json] [--repeat 3] [--seeds 5] [--dense-seeds 8] [--dense-seed-start 1] [--reference-tree DIR]
                            [--realistic-seeds 3] [--realistic-pixel-mm P] [--realistic-variants NAMES]
                            [--realistic-gamma G]
                            [--speed-only | --dense-only [--dense-generators NAMES] | --realistic-only | --synthetic-only]

Speed: a synthetic 100 mm core photographed at 2400 × 2400 px (pixel 0.045 mm) goes to a specimen
(disk radius 0.25 mm); each stage's wall time is the best of ``--repeat`` runs, with the process CPU
time beside it (less sensitive to other jobs on a shared machine). The reference is the same photo at
half resolution (1200 × 1200, area-averaged) in the same invocation: a pipeline linear in the pixel
count takes a quarter of the time there. The first call (numba compilation, cached to disk after) is
not counted.

Accuracy: ``--seeds`` synthetic sections (100 mm, 0.1 mm/px, RAP 0-40 %, lighting gradient and noise)
and one denser packing (30 % of the grains touching a neighbour) scored against their truth (imaging.validate.score) with the pixel size found from the outline; the
issue's targets are printed beside each column.

Hard photos (issue #13): discs cut by the frame, black / dark / uneven backgrounds, processed grey and
inverted scans (``imaging.synth.cut_by_frame``, ``with_background``, ``scan_like``), scored inside the
true disc, with plain Otsu beside the scans. Realistic images: an independent generator
(tests/imaging/realistic.py) of cut-core photos and processed scans, the reference tree's result on
the same images beside (before/after). Dense packings: the grain count from the aggregate mask
on ``imaging.synth.make_mosaic`` and on two independent generators (tests/imaging/indep.py: ellipses;
crushed-stone polygons, clean and with mask noise), coverage × seed × generator, with the same
separation without its size prior beside it, and with ``--reference-tree`` the other checkout's count on the same masks (before/after). The
speed section also times the earlier rule on the same
photo (a reference in the same invocation: the machine is shared).
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from imaging import process_image  # noqa: E402
from imaging.synth import make_section  # noqa: E402
from imaging.validate import score  # noqa: E402

TARGETS = {"iou_aggregate": 0.90, "iou_mortar": 0.90, "iou_rap": 0.80, "iou_void": 0.60, "fraction_pts": 2.0,
           "grains_pct": 10.0, "gradation_pts": 5.0, "disk_pts": 1.0, "pixel_pct": 1.0}


def timed(img, repeat, **kw):
    best, cpu = None, None
    for _ in range(repeat):  # the cases of speed() are run one after the other, each best of repeat
        t0, c0 = time.perf_counter(), time.process_time()
        res = process_image(img, **kw)
        w, c = time.perf_counter() - t0, time.process_time() - c0
        if best is None or w < best[0]:
            best, cpu = (w, res), c
    return best[1], best[0], cpu


_REF_CODE = r"""
import json, sys, time
sys.path.insert(0, sys.argv[1])
import numpy as np
from imaging import process_image
img = np.load(sys.argv[2])
process_image(img[::4, ::4].copy(), diameter_mm=100.0, disk_mm=0.5)  # warm-up (numba, imports)
out = []
for _ in range(int(sys.argv[3])):
    t0, c0 = time.perf_counter(), time.process_time()
    res = process_image(img, diameter_mm=100.0, disk_mm=0.25)
    out.append([time.perf_counter() - t0, time.process_time() - c0, len(res.table["label"])])
print(json.dumps(out))
"""


def reference_tree(tree, img, repeat):
    """Time another checkout's pipeline (e.g. main) on the same photo in a subprocess: best wall, its CPU."""
    import subprocess
    import tempfile

    with tempfile.TemporaryDirectory() as d:
        f = Path(d) / "img.npy"
        np.save(f, img)
        r = subprocess.run([sys.executable, "-c", _REF_CODE, str(tree), str(f), str(repeat)], capture_output=True,
                           text=True, cwd=str(tree))
    if r.returncode:
        return None, r.stderr.strip().splitlines()[-1:] or ["failed"]
    runs = json.loads(r.stdout.strip().splitlines()[-1])
    w, c, n = min(runs)
    return {"wall_s": w, "cpu_s": c, "n_grains": n}, None


def speed(repeat, ref_tree=None):
    t0 = time.perf_counter()
    sec = make_section(diameter_mm=100.0, pixel_mm=100.0 / 2222.0, rap_pct=20.0, seed=0)
    t_synth = time.perf_counter() - t0
    full = sec.image
    half = np.ascontiguousarray(full[::2, ::2])  # simple decimation keeps noise; area averaging below
    import cv2

    half = cv2.resize(full, (full.shape[1] // 2, full.shape[0] // 2), interpolation=cv2.INTER_AREA)
    process_image(half[::2, ::2].copy(), diameter_mm=100.0, disk_mm=0.5)  # warm-up: numba, imports
    from imaging import SegmentParams

    rows = []
    cases = (("2400x2400", full, None), ("2400x2400, separation forced 'concavity'", full, SegmentParams(separation="concavity")),
             ("1200x1200 (reference)", half, None))
    ref = None
    ab = []  # with a reference tree: this tree and the reference alternately, one run each per round
    if ref_tree:
        for _ in range(repeat):
            res_ab, w, c = timed(full, 1, diameter_mm=100.0, disk_mm=0.25)
            r_ab, why = reference_tree(ref_tree, full, 1)
            if r_ab is None:
                print(f"reference tree {ref_tree}: {why}")
                break
            ab.append(((w, c), (r_ab["wall_s"], r_ab["cpu_s"]), res_ab))
            ref = r_ab if ref is None or r_ab["wall_s"] < ref["wall_s"] else ref
        if ab:
            print("interleaved A/B rounds on the 2400² photo (this tree | reference), wall / CPU s: "
                  + "; ".join(f"{a[0]:.2f}/{a[1]:.2f} | {b[0]:.2f}/{b[1]:.2f}" for a, b, _ in ab))
    for name, img, params in cases:
        res, wall, cpu = timed(img, repeat, diameter_mm=100.0, disk_mm=0.25, params=params)
        if name == "2400x2400" and ab:  # the interleaved rounds count too
            a, _, r_best = min(ab, key=lambda x: x[0][0])
            if a[0] < wall:
                wall, cpu, res = a[0], a[1], r_best
        rows.append({"case": name, "pixels": int(img.shape[0] * img.shape[1]), "wall_s": wall, "cpu_s": cpu,
                     "stages_s": res.timings_s, "n_disks": int(res.specimen.n), "n_grains": len(res.table["label"]),
                     "pixel_mm": res.pixel_mm})
    if ab:
        rows[0]["ab_rounds"] = [{"this": {"wall_s": a[0], "cpu_s": a[1]}, "reference": {"wall_s": b[0], "cpu_s": b[1]}}
                                for a, b, _ in ab]
    if ref is not None:
        rows.append({"case": f"2400x2400, reference tree {ref_tree}", "pixels": int(full.shape[0] * full.shape[1]),
                     "wall_s": ref["wall_s"], "cpu_s": ref["cpu_s"], "stages_s": {}, "n_disks": 0,
                     "n_grains": ref["n_grains"], "pixel_mm": float("nan")})
    return rows, t_synth


def accuracy(n_seeds):
    out = []
    raps = np.linspace(0.0, 40.0, n_seeds)
    # the n_seeds default sections, then one denser packing (30 % of the grains touching a neighbour)
    cases = [(100 + k, float(raps[k]), 10.0) for k in range(n_seeds)] + [(100 + n_seeds, 20.0, 30.0)]
    for seed, rap, contact in cases:
        sec = make_section(diameter_mm=100.0, pixel_mm=0.1, rap_pct=rap, seed=seed, void_pct=3.0,
                           contact_pct=contact)
        t0 = time.perf_counter()
        res = process_image(sec.image, diameter_mm=100.0, disk_mm=0.2)
        wall = time.perf_counter() - t0
        s = score(res, sec.labels, sec.grains, sec.pixel_mm, sec.n_grains)
        has_rap = s["area_fraction_truth"]["rap"] > 0.01
        out.append({"seed": seed, "rap_pct": rap, "contact_pct": contact, "iou": s["iou"], "iou_rap_applies": has_rap,
                    "fraction_pts": max(s["area_fraction_err_pts"].values()),
                    "n_grains": s["n_grains"], "n_grains_truth": s["n_grains_truth"], "grains_pct": s["n_grains_err_pct"],
                    "gradation_pts": s["gradation_err_pts"], "disk_pts": s["disk_fraction_err_pts"],
                    "pixel_pct": s["pixel_err_pct"], "wall_s": wall,
                    "gradation": {f"{a:g}": b for a, b in s["gradation"].items()},
                    "gradation_truth": {f"{a:g}": b for a, b in s["gradation_truth"].items()}})
    return out


def _agg_iou(res, sec):
    from imaging.validate import iou

    return iou(np.isin(res.labels, (2, 3)) & (sec.labels > 0), np.isin(sec.labels, (2, 3)))


def _otsu_iou(img, truth, tone):
    import cv2

    g = img if img.ndim == 2 else cv2.cvtColor(img, cv2.COLOR_RGB2GRAY)
    inside = truth > 0
    t, _ = cv2.threshold(g[inside].reshape(-1, 1), 0, 255, cv2.THRESH_BINARY + cv2.THRESH_OTSU)
    agg = ((g > t) if tone == "light" else (g <= t)) & inside
    tru = np.isin(truth, (2, 3))
    return float((agg & tru).sum() / (agg | tru).sum())


def hard():
    """Issue #13's hard photos: outline found (pixel within 2 %), aggregate IoU >= 0.90 inside the disc,
    RAP <= 1 % of the disc in a virgin mix; the scans also against plain Otsu (>= 0.80 and better)."""
    from imaging.synth import cut_by_frame, scan_like, with_background

    cases = [("colour, cut top 80 %, black", 0.80, "top", "black", None), ("colour, cut left 90 %, uneven", 0.90, "left", "uneven", None),
             ("colour, cut right 85 %, dark", 0.85, "right", "dark", None), ("colour, whole, uneven", 1.0, "top", "uneven", None),
             ("inverted grey scan, cut top 75 %", 0.75, "top", "black", "inverted"),
             ("grey scan, cut bottom 85 %", 0.85, "bottom", "black", "grey")]
    out, ok = [], True
    print("\nhard photos (100 mm core, 0.1 mm/px; seeds 41 virgin and 42 with 30 % RAP; targets: pixel <= 2 %, "
          "IoU >= 0.90, RAP <= 1 % of the disc when none; scans: IoU >= 0.80 and > Otsu, no RAP)")
    print(f"{'case':36s} {'RAP':>4s} {'outline':>8s} {'visible':>7s} {'resid px':>8s} {'pixel %':>7s} {'IoU agg':>7s} "
          f"{'Otsu':>6s} {'RAP %':>6s}  ok")
    for seed, rap in ((41, 0.0), (42, 30.0)):
        base = make_section(diameter_mm=100.0, pixel_mm=0.1, rap_pct=rap, seed=seed)
        for name, vis, side, bg, scan in cases:
            if rap and not scan:
                continue
            sec = cut_by_frame(base, vis, side) if vis < 1 else base
            sec = with_background(sec, bg)
            if scan:
                sec = scan_like(sec, invert=(scan == "inverted"))
            try:
                res = process_image(sec.image, diameter_mm=100.0, disk_mm=0.2)
            except Exception as e:  # noqa: BLE001 - a failed case is a row of the table
                print(f"{name:36s} {rap:4.0f} FAILED: {e}")
                ok = False
                continue
            o = res.outline
            pix = 100 * abs(res.pixel_mm - 0.1) / 0.1
            a = _agg_iou(res, sec)
            tone = "dark" if scan == "inverted" else "light"
            ot = _otsu_iou(sec.image, sec.labels, tone)
            rap_pct = 100.0 * np.count_nonzero(res.labels == 3) / np.count_nonzero(sec.labels > 0)
            good = (o.kind == "circle" and pix <= 2 and (a >= 0.90 if not rap else True) and a >= 0.80
                    and (rap_pct <= 1.0 if (not rap or scan) else True) and (a > ot if scan else True))
            ok &= good
            out.append({"case": name, "rap_pct_truth": rap, "kind": o.kind, "visible": o.visible_fraction,
                        "residual_px": o.residual_px, "pixel_err_pct": pix, "iou_aggregate": a, "iou_otsu": ot,
                        "rap_pct_found": rap_pct, "ok": bool(good)})
            print(f"{name:36s} {rap:4.0f} {o.kind:>8s} {o.visible_fraction:7.3f} {o.residual_px:8.2f} {pix:7.3f} "
                  f"{a:7.3f} {ot:6.3f} {rap_pct:6.2f}  {'yes' if good else 'NO'}")
    return out, ok


_REAL_REF_CODE = r"""
import json, sys
sys.path.insert(0, sys.argv[1])
import numpy as np
from imaging import process_image
z = np.load(sys.argv[2])
out, labs = {}, {}
for k in sorted(z.files, key=int):
    try:
        r = process_image(z[k], diameter_mm=100.0, disk_mm=0.3)
        out[k] = {"pixel_mm": r.pixel_mm}
        labs[k] = r.labels
    except Exception as e:  # noqa: BLE001
        out[k] = {"error": str(e)[:200]}
np.savez_compressed(sys.argv[3], **labs)
print(json.dumps(out))
"""


def _realistic_scores(core, labels, pixel_mm):
    from imaging.validate import iou

    inside = core.labels > 0
    return {"iou_aggregate": iou(np.isin(labels, (2, 3)) & inside, core.labels == 2),
            "iou_void": iou((labels == 4) & inside, core.labels == 4),
            "rap_pct": 100.0 * np.count_nonzero((labels == 3) & inside) / np.count_nonzero(inside),
            "pixel_err_pct": 100.0 * (pixel_mm - core.pixel_mm) / core.pixel_mm}


def realistic(seeds=(1, 2, 3), ref_tree=None, pixel_mm=0.125, variants=None, gamma=None):
    """Issue #13's class of real images, drawn by an independent generator (tests/imaging/realistic.py,
    nothing from imaging.synth): processed grey scans (dark stones on bright mortar, black holes,
    black outside, the disc touching or cut by the frame on two sides), colour photos on an uneven
    table and on black cloth (cut on one and two sides), a camera-grey photo on white paper; stones of
    varied tone (dull ones, a few on the other side of the mortar), granite speckle, veins, sand
    speckle in the mortar, soft voids, saw marks, vignetting, blur, JPEG. Scored inside the true disc:
    aggregate IoU, against plain Otsu (the issue's baseline), void IoU, RAP share (there is none),
    pixel size from --diameter-mm 100; with ``ref_tree`` the other checkout on the same images (before).
    ``gamma``: every image's grey levels raised to this power first (1.8: a scan whose darkest stones
    become as black as its holes)."""
    import subprocess
    import tempfile

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "imaging"))
    from realistic import VARIANTS, otsu_iou_inside, realistic_core  # noqa: E402

    names = [v for v in VARIANTS if variants is None or any(v.startswith(x) for x in variants)]
    cores = [(v, s, realistic_core(v, s, pixel_mm=pixel_mm)) for v in names for s in seeds]
    if gamma:
        for _, _, c in cores:
            c.image = np.clip(255.0 * (c.image / 255.0) ** float(gamma) + 0.5, 0, 255).astype(np.uint8)
    ref = None
    if ref_tree:
        with tempfile.TemporaryDirectory() as d:
            f = Path(d) / "real.npz"
            np.savez_compressed(f, **{str(i): c[2].image for i, c in enumerate(cores)})
            fl = Path(d) / "labels.npz"
            r = subprocess.run([sys.executable, "-c", _REAL_REF_CODE, str(ref_tree), str(f), str(fl)],
                               capture_output=True, text=True, cwd=str(ref_tree))
            if r.returncode == 0:
                ref = json.loads(r.stdout.strip().splitlines()[-1])
                with np.load(fl) as z:
                    for k in ref:
                        if k in z.files:
                            ref[k]["labels"] = z[k]
        if r.returncode == 0:
            pass
        else:
            print(f"reference tree {ref_tree}: {(r.stderr.strip().splitlines() or ['failed'])[-1]}")
    rows = []
    print(f"\nrealistic images (tests/imaging/realistic.py, independent of imaging.synth; 100 mm, {pixel_mm:g} mm/px, "
          f"--diameter-mm 100; seeds {list(seeds)}; scored inside the true disc; no RAP in the truth"
          + (f"; grey levels ** {gamma:g}" if gamma else "") + ")")
    hdr = (f"{'variant':22s} {'seed':>4s} {'visible':>7s} {'pixel %':>8s} {'IoU agg':>7s} {'Otsu':>6s} {'void':>6s} "
           f"{'RAP %':>6s}")
    print(hdr + ("   before: IoU agg / pixel % / RAP %" if ref else ""))
    for i, (v, s, c) in enumerate(cores):
        row = {"variant": v, "seed": s, "visible_truth": c.visible_fraction, "iou_otsu": otsu_iou_inside(c)}
        try:
            res = process_image(c.image, diameter_mm=100.0, disk_mm=0.3)
            row.update(_realistic_scores(c, res.labels, res.pixel_mm), visible=res.outline.visible_fraction, pixel_mm=pixel_mm,
                       outline=res.outline.kind)
        except Exception as e:  # noqa: BLE001 - a failed case is a row of the table
            row["error"] = str(e)[:200]
        if ref:
            rr = ref[str(i)]
            row["before"] = ({"error": rr["error"]} if "error" in rr else
                             _realistic_scores(c, np.asarray(rr["labels"], np.uint8), rr["pixel_mm"]))
        rows.append(row)
        b = row.get("before")
        btxt = ("" if b is None else ("   FAILED (outline)" if "error" in b else
                f"   {b['iou_aggregate']:.3f} / {b['pixel_err_pct']:+.3f} / {b['rap_pct']:.2f}"))
        if "error" in row:
            print(f"{v:22s} {s:4d} FAILED: {row['error'][:90]}" + btxt)
        else:
            print(f"{v:22s} {s:4d} {row['visible']:7.3f} {row['pixel_err_pct']:+8.3f} {row['iou_aggregate']:7.3f} "
                  f"{row['iou_otsu']:6.3f} {row['iou_void']:6.3f} {row['rap_pct']:6.2f}" + btxt)
    print(f"{'variant (mean over seeds)':22s} {'':4s} {'':7s} {'|pix| max':>8s} {'IoU agg':>7s} {'Otsu':>6s} {'void':>6s} "
          f"{'RAP %':>6s}"
          + ("   before: IoU agg (failed)" if ref else ""))
    for v in names:
        rs = [r for r in rows if r["variant"] == v and "error" not in r]
        bs = [r["before"] for r in rows if r["variant"] == v and "before" in r]
        if not rs:
            continue
        btxt = ""
        if bs:
            ok_b = [b for b in bs if "error" not in b]
            btxt = (f"   {np.mean([b['iou_aggregate'] for b in ok_b]):.3f}" if ok_b else "   -") + \
                f" ({len(bs) - len(ok_b)} failed)"
        print(f"{v:22s} {'':4s} {'':7s} {max(abs(r['pixel_err_pct']) for r in rs):8.3f} "
              f"{np.mean([r['iou_aggregate'] for r in rs]):7.3f} {np.mean([r['iou_otsu'] for r in rs]):6.3f} "
              f"{np.mean([r['iou_void'] for r in rs]):6.3f} {max(r['rap_pct'] for r in rs):6.2f}" + btxt
              + f"  ({len(rs)}/{len([r for r in rows if r['variant'] == v])} ran)")
    return rows


_DENSE_REF_CODE = r"""
import json, sys
sys.path.insert(0, sys.argv[1])
import numpy as np
from imaging import separate_grains
z = np.load(sys.argv[2])
print(json.dumps([int(separate_grains(z[k], 0.1)[0].max()) for k in sorted(z.files, key=int)]))
"""


#: the crushed-stone polygon packings (tests/imaging/indep.polygon_mosaic): clean masks, and masks with
#: hand-labelling / thresholding noise (jittered edges, pin holes, specks)
POLY = "indep polygons"
POLY_NOISY = "indep polygons+noise"


def dense_cases(seeds):
    """The dense packings: (generator, asked coverage, seed, phase labels, true count, coverage)."""
    from imaging.synth import make_mosaic

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "imaging"))
    from indep import ellipse_mosaic, polygon_mosaic  # noqa: E402

    covs = (0.75, 0.85, 0.88, 0.90, 0.93, 0.96)
    gens = [("indep ellipses", c) for c in covs] + \
        [("synth.make_mosaic", c) for c in (0.75, 0.85, 0.88, 0.90, 0.93, 0.95)] + \
        [(POLY, c) for c in covs] + [(POLY_NOISY, c) for c in covs]
    for name, cov in gens:
        for seed in seeds:
            if name.startswith("synth"):
                m = make_mosaic(60.0, 0.1, cov, seed=seed)
                yield name, cov, seed, np.where(m.labels >= 2, 2, m.labels).astype(np.uint8), m.n_grains, m.info["coverage"]
            elif name in (POLY, POLY_NOISY):
                g, mask, c = polygon_mosaic(400, 400, cov, seed=seed, noise=(name == POLY_NOISY))
                yield name, cov, seed, np.where(mask > 0, 2, 1).astype(np.uint8), int(g.max()), c
            else:
                g, c = ellipse_mosaic(400, 400, 34, cov, seed=seed)
                yield name, cov, seed, np.where(g > 0, 2, 1).astype(np.uint8), int(g.max()), c


def dense(seeds=(1, 2, 3, 4, 5, 6, 7, 8), ref_tree=None, generators=None):
    """Grain counts in dense packings from the aggregate mask alone (the hard case of separation):
    synth.make_mosaic (Voronoi mosaic with gaps and contacts) and two independent generators
    (tests/imaging/indep.py: ellipses grown until they meet; crushed-stone polygons of a wide size
    range grown until they meet, with clean masks and with hand-labelling noise), ``seeds`` per
    coverage, ``generators`` name prefixes (None: all); the default separation beside the same
    without the size prior, and, with ``ref_tree``, another checkout's default (the 'before' of a
    change: same masks, its code, in a subprocess). Per case also whether the count range the
    uncertainty scores give (separation_summary's n_grains_range) holds the true count. Targets
    +-10 % up to 85 %, +-20 % at 85-90 %; 93 and 96 % are shown, not judged."""
    import subprocess
    import tempfile

    from imaging import separate_grains

    cases = [c for c in dense_cases(seeds) if generators is None or any(c[0].startswith(g) for g in generators)]
    ref = None
    if ref_tree:
        with tempfile.TemporaryDirectory() as d:
            f = Path(d) / "dense.npz"
            np.savez_compressed(f, **{str(i): c[3] for i, c in enumerate(cases)})
            r = subprocess.run([sys.executable, "-c", _DENSE_REF_CODE, str(ref_tree), str(f)], capture_output=True,
                               text=True, cwd=str(ref_tree))
        if r.returncode == 0:
            ref = json.loads(r.stdout.strip().splitlines()[-1])
        else:
            print(f"reference tree {ref_tree}: {(r.stderr.strip().splitlines() or ['failed'])[-1]}")
    per = {}
    for i, (name, cov, seed, lab, n_true, c) in enumerate(cases):
        gg, _, sc = separate_grains(lab, 0.1, return_scores=True)
        n = int(gg.max())
        n_off = int(separate_grains(lab, 0.1, size_prior=False)[0].max())
        o, u = sc["over_seg"][1:], sc["under_seg"][1:]
        n_o, n_u = int(np.count_nonzero(o > 0.5)), int(np.count_nonzero(u > 0.5))
        lo, hi = n - (n_o + 1) // 2, n + n_u  # as ProcessResult.separation_summary
        e = lambda k: 100.0 * (k - n_true) / n_true  # noqa: E731
        row = per.setdefault((name, cov), {"generator": name, "coverage_asked": cov, "seeds": [], "coverage": [],
                                           "n_true": [], "n": [], "err_pct": [],
                                           "err_pct_no_size_prior": [], "err_pct_reference": [],
                                           "unsure_share": [], "range": [], "truth_in_range": []})
        row["seeds"].append(seed)
        row["coverage"].append(c)
        row["n_true"].append(n_true)
        row["n"].append(n)
        row["err_pct"].append(e(n))
        row["err_pct_no_size_prior"].append(e(n_off))
        row["err_pct_reference"].append(e(ref[i]) if ref else None)
        row["unsure_share"].append(int(np.count_nonzero((o > 0.5) | (u > 0.5))) / max(n, 1))
        row["range"].append([lo, hi])
        row["truth_in_range"].append(bool(lo <= n_true <= hi))
    out, ok = [], True
    refs = "reference tree's default | " if ref else ""
    print(f"\ndense packings: grain count error % from the mask, seeds {list(seeds)}; per seed the default, then "
          f"mean / max|e| of: the default | {refs}no size prior; 'in range': seeds whose true count "
          f"lies in the range the uncertainty scores give")
    print(f"{'generator':20s} {'cov':>5s} {'default: error % per seed':{7 * len(seeds)}s} {'mean':>6s} {'max|e|':>6s} "
          + (f"{'ref mean':>8s} {'ref max':>7s} " if ref else "")
          + f"{'no prior':>8s} {'unsure':>6s} {'in range':>8s} {'target':>6s}")
    for (name, cov), row in per.items():
        errs = row["err_pct"]
        tol = 10.0 if cov <= 0.85 + 1e-9 else (20.0 if cov <= 0.90 + 1e-9 else None)
        good = tol is None or max(abs(x) for x in errs) <= tol
        ok &= good
        row.update(target_pct=tol, ok=bool(good), coverage_mean=float(np.mean(row["coverage"])))
        out.append(row)
        rtxt = ""
        if ref:
            re_ = row["err_pct_reference"]
            rtxt = f"{np.mean(re_):+8.1f} {max(abs(x) for x in re_):7.1f} "
        print(f"{name:20s} {np.mean(row['coverage']):5.3f} {' '.join(f'{x:+6.1f}' for x in errs):{7 * len(seeds)}s} "
              f"{np.mean(errs):+6.1f} {max(abs(x) for x in errs):6.1f} {rtxt}"
              f"{np.mean(row['err_pct_no_size_prior']):+8.1f} "
              f"{np.mean(row['unsure_share']):6.2f} {sum(row['truth_in_range']):4d}/{len(errs):<3d} "
              f"{('' if tol is None else f'{tol:5.0f}%'):>6s}  {'' if good else 'MISSED'}")
    return out, ok


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", help="write the results here")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--reference-tree", default=None, metavar="DIR",
                    help="another checkout (e.g. /work/main): its pipeline timed on the same photo, interleaved, "
                         "and its grain counts on the same dense masks (before/after)")
    ap.add_argument("--speed-only", action="store_true", help="only the speed section")
    ap.add_argument("--dense-only", action="store_true", help="only the dense-packing section")
    ap.add_argument("--dense-seeds", type=int, default=8, help="seeds 1..N per dense packing (default 8)")
    ap.add_argument("--dense-seed-start", type=int, default=1, metavar="S",
                    help="first dense seed (default 1): seeds S..S+N-1, e.g. 15 for held-out seeds 15-22")
    ap.add_argument("--realistic-only", action="store_true",
                    help="only the realistic-image section (tests/imaging/realistic.py)")
    ap.add_argument("--realistic-seeds", type=int, default=3, help="seeds 1..N per realistic variant (default 3)")
    ap.add_argument("--realistic-seed-start", type=int, default=1, metavar="S",
                    help="first realistic seed (default 1): seeds S..S+N-1, e.g. 11 for held-out seeds 11-20")
    ap.add_argument("--realistic-pixel-mm", type=float, default=0.125,
                    help="pixel size of the realistic images (default 0.125 mm; e.g. 0.25 for a low-resolution scan)")
    ap.add_argument("--realistic-variants", default=None, metavar="NAMES",
                    help="comma-separated name prefixes of the realistic variants (default all)")
    ap.add_argument("--realistic-gamma", type=float, default=None, metavar="G",
                    help="raise the realistic images' grey levels to this power first (e.g. 1.8)")
    ap.add_argument("--synthetic-only", action="store_true",
                    help="only the synthetic sections and the hard photos (accuracy and hard)")
    ap.add_argument("--dense-generators", default=None, metavar="NAMES",
                    help="comma-separated name prefixes of the dense generators to run (e.g. 'indep polygons'); "
                         "default all: indep ellipses, synth.make_mosaic, indep polygons, indep polygons+noise")
    a = ap.parse_args(argv)
    if a.realistic_only:
        rows = realistic(tuple(range(a.realistic_seed_start, a.realistic_seed_start + a.realistic_seeds)),
                         a.reference_tree, a.realistic_pixel_mm,
                         a.realistic_variants.split(",") if a.realistic_variants else None, a.realistic_gamma)
        if a.json:
            Path(a.json).write_text(json.dumps({"realistic": rows}, indent=2, default=float) + "\n")
        return 0
    if a.dense_only:
        gens = a.dense_generators.split(",") if a.dense_generators else None
        rows, ok = dense(tuple(range(a.dense_seed_start, a.dense_seed_start + a.dense_seeds)), a.reference_tree, gens)
        if a.json:
            Path(a.json).write_text(json.dumps({"dense": rows, "all_met": ok}, indent=2, default=float) + "\n")
        return 0 if ok else 1
    if a.synthetic_only:
        return _synthetic(a)
    rows, t_synth = speed(a.repeat, a.reference_tree)
    print(f"speed (best of {a.repeat}; synthetic photo made in {t_synth:.1f} s, not counted)")
    stages = [k for k in rows[0]["stages_s"] if k != "total"]
    print(f"{'case':24s} {'wall s':>7s} {'cpu s':>6s} " + " ".join(f"{s:>8s}" for s in stages) + f" {'disks':>7s} {'grains':>6s}")
    for r in rows:
        print(f"{r['case']:24s} {r['wall_s']:7.2f} {r['cpu_s']:6.2f} "
              + " ".join(f"{r['stages_s'].get(s, 0):8.3f}" for s in stages) + f" {r['n_disks']:7d} {r['n_grains']:6d}")
    print(f"default ('auto': neck at this coverage) vs forced concavity separation on the same 2400² photo: wall "
          f"{rows[0]['wall_s']:.2f} / {rows[1]['wall_s']:.2f} s, CPU {rows[0]['cpu_s']:.2f} / {rows[1]['cpu_s']:.2f} s")
    rows = [rows[0], rows[2]] + [rows[1]] + rows[3:]
    if len(rows) > 3:
        print(f"this tree vs the reference tree on the same 2400² photo: wall {rows[0]['wall_s']:.2f} / "
              f"{rows[3]['wall_s']:.2f} s, CPU {rows[0]['cpu_s']:.2f} / {rows[3]['cpu_s']:.2f} s")
    ratio = rows[0]["wall_s"] / rows[1]["wall_s"]
    print(f"2400² / 1200² wall-time ratio {ratio:.2f}, CPU-time ratio {rows[0]['cpu_s'] / rows[1]['cpu_s']:.2f} "
          f"(pixel ratio 4); target < 5 s at 2400²: wall {'met' if rows[0]['wall_s'] < 5 else 'NOT met'}, "
          f"CPU {'met' if rows[0]['cpu_s'] < 5 else 'NOT met'} (wall > CPU means other jobs shared the cores)")
    if a.speed_only:
        return 0 if rows[0]["cpu_s"] < 5 else 1
    ok, acc, hard_rows, hard_ok = _synthetic(a, table_only=True)
    real_rows = realistic(tuple(range(a.realistic_seed_start, a.realistic_seed_start + a.realistic_seeds)), a.reference_tree)
    dense_rows, dense_ok = dense(tuple(range(a.dense_seed_start, a.dense_seed_start + a.dense_seeds)), a.reference_tree)
    print(f"\nhard photos: {'all targets met' if hard_ok else 'SOME TARGETS MISSED'}; dense packings: "
          f"{'all targets met' if dense_ok else 'SOME TARGETS MISSED'}")
    ok = ok and hard_ok and dense_ok
    if a.json:
        Path(a.json).write_text(json.dumps({"speed": rows, "accuracy": acc, "hard": hard_rows, "realistic": real_rows,
                                            "dense": dense_rows,
                                            "targets": TARGETS, "all_met": ok},
                                           indent=2, default=float) + "\n")
    return 0 if ok else 1


def _synthetic(a, table_only=False):
    """The synthetic sections (accuracy) and the hard photos, printed; with ``table_only`` returned to
    the full run, else written (--json) and the exit status returned."""
    acc = accuracy(a.seeds)
    print(f"\naccuracy on {a.seeds} + 1 synthetic 100 mm sections at 0.1 mm/px (targets in brackets; "
          f"touch% = grains packed touching a neighbour, synth default 10)")
    print(f"{'seed':>4s} {'RAP%':>5s} {'touch%':>6s} {'IoU agg':>8s} {'mortar':>7s} {'RAP':>6s} {'void':>6s} {'frac pts':>8s} "
          f"{'grains':>11s} {'grain %':>7s} {'grad pts':>8s} {'disk pts':>8s} {'pixel %':>7s}")
    ok = True
    for r in acc:
        i = r["iou"]
        rap_s = f"{i['rap']:6.3f}" if r["iou_rap_applies"] else "   n/a"
        print(f"{r['seed']:4d} {r['rap_pct']:5.0f} {r['contact_pct']:6.0f} {i['aggregate']:8.3f} {i['mortar']:7.3f} {rap_s} {i['void']:6.3f} "
              f"{r['fraction_pts']:8.2f} {r['n_grains']:5d}/{r['n_grains_truth']:<5d} {r['grains_pct']:7.1f} "
              f"{r['gradation_pts']:8.2f} {r['disk_pts']:8.2f} {r['pixel_pct']:7.3f}")
        if r["contact_pct"] != 10.0:
            continue  # the denser packing is a stress case beyond the sections: shown, not judged
        ok &= (i["aggregate"] >= TARGETS["iou_aggregate"] and i["mortar"] >= TARGETS["iou_mortar"]
               and (not r["iou_rap_applies"] or i["rap"] >= TARGETS["iou_rap"]) and i["void"] >= TARGETS["iou_void"]
               and r["fraction_pts"] <= TARGETS["fraction_pts"] and r["grains_pct"] <= TARGETS["grains_pct"]
               and r["gradation_pts"] <= TARGETS["gradation_pts"] and r["disk_pts"] <= TARGETS["disk_pts"]
               and r["pixel_pct"] <= TARGETS["pixel_pct"])
    print(f"{'':17s}[>=0.90] [>=0.90] [>=0.80] [>=0.60] [<=2.0]  {'':11s} [<=10]  [<=5.0]  [<=1.0]  [<=1.0]")
    print(("all targets met" if ok else "SOME TARGETS MISSED") + f" on the {a.seeds} default sections "
          "(the touch 30 % row is a stress case, not judged)")
    hard_rows, hard_ok = hard()
    if table_only:
        return ok, acc, hard_rows, hard_ok
    if a.json:
        Path(a.json).write_text(json.dumps({"accuracy": acc, "hard": hard_rows, "targets": TARGETS,
                                            "all_met": ok and hard_ok}, indent=2, default=float) + "\n")
    return 0 if ok and hard_ok else 1


if __name__ == "__main__":
    sys.exit(main())
