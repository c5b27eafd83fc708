"""Disk specimens from a gradation: synthetic sections (imaging.synth) turned into the DEM's disk specimens.

(In imaging, not dem2d: it draws sections and runs the image pipeline, and the DEMs do not import
imaging; the dem2d ITT reads the ``.npz`` it writes through :mod:`asphalt_dem.specimen_io`.)

Where a measured ITT curve has no section image, its DEM specimen is synthesised from the mixture's
gradation (``--synth-gradation FILE[:COLUMN]``): :func:`read_gradation` reads one percent-passing column
of a gradation CSV (``sieve_mm`` + one column per mixture), :func:`synth_specimen` draws a section with
``imaging.synth.make_section`` (grains packed by gravity deposition, the exact truth labels) and puts the
disk grid on its truth labels with ``imaging.process_image`` (no segmentation error enters), and
:func:`synth_specimens` writes N of them (one seed each) as ``DIR/NAME.npz`` with the seed, the gradation
and its source recorded in the file and in ``DIR/sections.json``.

Representation of a 152.4 mm × 62 mm IDEAL-CT specimen (docs/itt_vs_lab.md): a 100 mm section of the
same gradation and thickness, disks of 0.8 mm radius (≈ 3,300 disks), grains from 2.36 mm up (the finer
fraction is the mortar: the fine-aggregate-matrix cut), the lab's curve brought to 100 mm by geometric
similarity (:func:`dem2d.idealct.to_section`); the size effect of that choice is measured once.

The coarse fraction a specimen reproduces (:func:`coarse_fraction`): the aggregate-disk share of
all disks (voids included) over ``AGGREGATE_VOLUME_SHARE`` (make_section's aggregate share of the mix volume,
its default ``aggregate_pct`` rule) estimates the gradation's mass share retained on ``min_grain_mm``; the
grains' own 2D gradation (equivalent diameter of each grain's disk area) gives the share retained on the
next sieves.
"""
from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np

from asphalt_dem.errors import InputError
from asphalt_dem.fileio import write_json

#: make_section's default: the coarse aggregate's area share is 0.84 × its mass share of the aggregate
AGGREGATE_VOLUME_SHARE = 0.84

#: make_section's default rule caps the coarse area share here; it packs up to AGGREGATE_MAX_PCT when asked
MAKE_SECTION_CAP_PCT = 65.0
AGGREGATE_MAX_PCT = 70.0

#: the IDEAL-CT stand-in (docs/itt_vs_lab.md)
DEFAULTS = dict(diameter_mm=100.0, thickness_mm=62.0, disk_mm=0.8, min_grain_mm=2.36, pixel_mm=0.2,
                void_pct=7.0, rap_pct=0.0)


def parse_gradation_arg(arg):
    """``FILE[:COLUMN]`` → (path, column or None). A Windows drive letter is not taken for a column."""
    s = str(arg)
    if ":" in s and not (len(s) > 1 and s[1] == ":" and s.count(":") == 1):
        path, col = s.rsplit(":", 1)
        return Path(path), (col or None)
    return Path(s), None


def read_gradation(arg, column=None):
    """Percent passing by sieve (mm → %) from a gradation CSV: column ``sieve_mm`` and one percent-passing
    column per mixture. ``arg`` is ``FILE[:COLUMN]`` (or a path with ``column=``); without a column the
    file must have exactly one besides ``sieve_mm``. Returns (gradation dict, "FILE:COLUMN")."""
    path, col = parse_gradation_arg(arg)
    col = column or col
    try:
        with open(path, newline="") as fh:
            rows = list(csv.DictReader(fh))
    except FileNotFoundError:
        raise InputError("no such file", path=path, field="--synth-gradation",
                         fix="give the gradation CSV as FILE[:COLUMN]") from None
    if not rows or "sieve_mm" not in rows[0]:
        raise InputError("no 'sieve_mm' column", path=path, field="sieve_mm",
                         fix="the gradation CSV needs sieve_mm and one percent-passing column per mixture")
    cols = [c for c in rows[0] if c != "sieve_mm"]
    if col is None:
        if len(cols) != 1:
            raise InputError(f"{len(cols)} gradation columns ({', '.join(cols)}); which one?", path=path,
                             field="--synth-gradation", fix=f"write FILE:COLUMN, e.g. {path}:{cols[0] if cols else 'pct_passing'}")
        col = cols[0]
    if col not in cols:
        raise InputError(f"no column '{col}'", path=path, field=col, fix=f"use one of {', '.join(cols)}")
    g = {}
    for i, r in enumerate(rows, start=2):
        try:
            s, p = float(r["sieve_mm"]), float(r[col])
        except (TypeError, ValueError):
            raise InputError(f"row {i} is not numeric", path=path, field=f"row {i}, column {col}",
                             fix="write plain numbers (sieve in mm, percent passing)") from None
        if not (math.isfinite(s) and math.isfinite(p)):
            raise InputError(f"row {i} holds a non-finite number", path=path, field=f"row {i}, column {col}",
                             fix="write plain numbers")
        g[s] = p
    from .synth import _check_gradation

    try:
        g = _check_gradation(g, field=col)
    except InputError as e:
        raise InputError(str(e), path=path) from None
    return g, f"{path}:{col}"


def synth_specimen(gradation, seed, *, diameter_mm=DEFAULTS["diameter_mm"], thickness_mm=DEFAULTS["thickness_mm"],
                   disk_mm=DEFAULTS["disk_mm"], min_grain_mm=DEFAULTS["min_grain_mm"],
                   pixel_mm=DEFAULTS["pixel_mm"], void_pct=DEFAULTS["void_pct"], rap_pct=DEFAULTS["rap_pct"],
                   source=""):
    """One disk specimen of a synthetic section of ``gradation`` (seed ``seed``); the seed, gradation and
    its source are kept in the specimen's extra arrays (``synth_seed``, ``synth_gradation_json``,
    ``synth_source``)."""
    from .pipeline import process_image
    from .synth import make_section

    agg = aggregate_area_pct(gradation, min_grain_mm)
    sec = make_section(diameter_mm=float(diameter_mm), pixel_mm=float(pixel_mm), rap_pct=float(rap_pct),
                       seed=int(seed), gradation=gradation, void_pct=float(void_pct), lighting=False,
                       noise=False, min_grain_mm=float(min_grain_mm),
                       # make_section's own rule caps the coarse area at 65 %; above it (an SMA's stone
                       # skeleton) the gradation's share is asked for explicitly, up to make_section's 70 %
                       aggregate_pct=agg if agg > MAKE_SECTION_CAP_PCT else None)
    res = process_image(sec.labels, labels=True, pixel_mm=float(pixel_mm), disk_mm=float(disk_mm),
                        thickness_mm=float(thickness_mm))
    sp = res.specimen
    sp.diameter_mm = float(diameter_mm)
    sp.image_path = f"imaging.synth.make_section(seed={int(seed)})"
    sp.image_sha256 = ""
    sp.extra.update({
        "synth_seed": np.asarray(int(seed)),
        "synth_gradation_json": np.asarray(json.dumps({f"{k:g}": v for k, v in sorted(gradation.items())})),
        "synth_source": np.asarray(str(source)),
        "synth_min_grain_mm": np.asarray(float(min_grain_mm)),
        "synth_void_pct": np.asarray(float(void_pct)),
        "synth_area_fractions_json": np.asarray(json.dumps(sec.area_fractions())),
    })
    return sp


def aggregate_area_pct(gradation, min_grain_mm=DEFAULTS["min_grain_mm"]):
    """The coarse aggregate's area share (%) a section of ``gradation`` is drawn with: AGGREGATE_VOLUME_SHARE ×
    the mass percent retained on ``min_grain_mm``, capped at AGGREGATE_MAX_PCT (make_section's packing limit)."""
    from .synth import _passing_at

    return min(AGGREGATE_VOLUME_SHARE * (100.0 - _passing_at(gradation, float(min_grain_mm))), AGGREGATE_MAX_PCT)


def synth_specimens(gradation, seeds, out_dir, *, prefix="section", names=None, source="", **kw):
    """Write one specimen per seed as ``out_dir/NAME.npz`` (NAME = ``names[i]`` or ``PREFIX-sSEED``) and
    ``out_dir/sections.json`` (name → seed, gradation, source, disk counts, coarse fraction). An existing
    file made from the same gradation, seed and options is kept (sections take seconds each)."""
    from asphalt_dem.specimen_io import load_specimen, save_specimen

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    seeds = [int(s) for s in seeds]
    names = list(names) if names is not None else [f"{prefix}-s{s}" for s in seeds]
    if len(names) != len(seeds):
        raise InputError(f"{len(names)} names for {len(seeds)} seeds", field="names", fix="one name per seed")
    opts = {**DEFAULTS, **kw}
    key = json.dumps({"gradation": {f"{k:g}": v for k, v in sorted(gradation.items())}, "opts": opts},
                     sort_keys=True)
    man_path = out / "sections.json"
    manifest = json.loads(man_path.read_text()) if man_path.exists() else {}
    paths = []
    for name, seed in zip(names, seeds):
        p = out / f"{name}.npz"
        entry = manifest.get(name)
        if p.exists() and entry and entry.get("key") == key and entry.get("seed") == seed:
            sp = load_specimen(p)
        else:
            sp = synth_specimen(gradation, seed, source=source, **opts)
            save_specimen(p, sp)
        cf = coarse_fraction(sp, gradation)
        manifest[name] = {"seed": seed, "source": source, "key": key, "n_disks": int(sp.n),
                          "by_phase": sp.counts_by_phase(), "coarse_fraction": cf, **opts}
        paths.append(p)
    write_json(man_path, manifest)
    return paths


def grain_sizes(spec):
    """Equivalent diameter (mm) and area (mm², disk count × the hex-lattice cell) of each grain."""
    g = np.asarray(spec.grain)
    ph = np.asarray(spec.phase)
    r = float(np.median(spec.r_mm))
    cell = 2.0 * math.sqrt(3.0) * r * r
    sel = (g >= 0) & ((ph == 2) | (ph == 3))
    _, cnt = np.unique(g[sel], return_counts=True)
    area = cnt * cell
    return np.sqrt(4.0 * area / np.pi), area


def coarse_fraction(spec, gradation, sieves=(4.75, 9.5)):
    """What a specimen reproduces of its gradation, and what the gradation asks for.

    ``retained_pct``: the mass percent of the aggregate retained on the specimen's ``min_grain_mm`` (from the
    aggregate-disk share of all disks / AGGREGATE_VOLUME_SHARE) against the gradation's 100 − P(dmin);
    ``coarse_retained_pct``: per sieve in ``sieves``, the percent of the coarse (grain) area in grains of
    equivalent diameter above the sieve against the gradation's (100 − P(s)) / (100 − P(dmin))."""
    from .synth import _passing_at

    dmin = float(np.asarray(spec.extra.get("synth_min_grain_mm", DEFAULTS["min_grain_mm"])))
    ph = np.asarray(spec.phase)
    allp = np.count_nonzero((ph >= 1) & (ph <= 4))  # make_section's area fractions include the voids
    agg = np.count_nonzero((ph == 2) | (ph == 3))
    p0 = _passing_at(gradation, dmin)
    d, a = grain_sizes(spec)
    out = {"min_grain_mm": dmin,
           "retained_pct": {"specimen": 100.0 * agg / max(allp, 1) / AGGREGATE_VOLUME_SHARE,
                            "gradation": 100.0 - p0},
           "coarse_retained_pct": {}}
    for s in sieves:
        want = 100.0 * (100.0 - _passing_at(gradation, s)) / max(100.0 - p0, 1e-9)
        got = 100.0 * a[d > s].sum() / max(a.sum(), 1e-300)
        out["coarse_retained_pct"][f"{s:g}"] = {"specimen": float(got), "gradation": float(want)}
    return out
