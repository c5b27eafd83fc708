"""Image → disk specimen: the whole pipeline as one function, each stage timed.

:func:`process_image` works on arrays (a photo or a label image already in memory);
:func:`image_to_specimen` reads the file(s) first. Both return a :class:`Result` that holds every
stage's output (outline, phase labels, grains, grain table, gradation, disks, the
:class:`~asphalt_dem.specimen_io.Specimen`) and a JSON-ready :meth:`Result.summary`.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from asphalt_dem import PHASES
from asphalt_dem.errors import InputError

from ._disks import check_disk_size, disk_grid
from ._gradation import DEFAULT_MEASURE, SIZE_COLUMN, gradation as _gradation
from ._grains import measure_grains, separate_grains
from ._io import file_sha256, read_image, read_labels
from ._outline import full_frame, outline_from_labels
from ._segment import segment
from .specimen_io import Specimen

#: default specimen thickness (mm): the ITT disc of EN 12697-23 / a 100 mm core cut to 50 mm
THICKNESS_MM = 50.0
PHASE_NAMES = tuple(PHASES[p] for p in (1, 2, 3, 4))
#: a specimen must measure between these sizes (mm) across: anything else is a wrong pixel size
MIN_EXTENT_MM, MAX_EXTENT_MM = 5.0, 2000.0


@dataclass
class Result:
    """Every stage of one image → specimen run."""

    image: np.ndarray | None
    labels: np.ndarray
    outline: object
    pixel_mm: float
    pixel_size_from: str
    grains: np.ndarray
    grain_phase: np.ndarray
    table: dict
    gradation: dict
    disks: dict
    specimen: Specimen
    segmentation: dict = field(default_factory=dict)
    timings_s: dict = field(default_factory=dict)
    warnings: list = field(default_factory=list)
    source: str = ""
    measure: str = DEFAULT_MEASURE

    def area_fractions(self):
        """Phase area fractions of the specimen region of the label image."""
        inside = self.labels > 0
        n = max(int(inside.sum()), 1)
        return {PHASES[p]: float(np.count_nonzero(self.labels == p)) / n for p in (1, 2, 3, 4)}

    def disk_fractions(self):
        ph = self.disks["phase"]
        n = max(len(ph), 1)
        return {PHASES[p]: float(np.count_nonzero(ph == p)) / n for p in (1, 2, 3, 4)}

    def smallest_grain_mm(self):
        """Size (the gradation measure) of the smallest grain not cut by the outline (None without grains)."""
        size = np.asarray(self.table[SIZE_COLUMN[self.measure]])
        keep = ~np.asarray(self.table.get("cut_by_outline", np.zeros(size.size, bool)))
        return float(size[keep].min()) if keep.any() else (float(size.min()) if size.size else None)

    def separation_summary(self):
        """How sure the grain separation is: per-grain over-/under-segmentation scores (0..1) summarised,
        and the count range they imply (two grains flagged as over-split may be one; a grain flagged as
        under-split may be two)."""
        n = int(len(self.table["label"]))
        o = np.asarray(self.table.get("over_seg_score", np.full(n, np.nan)), float)
        u = np.asarray(self.table.get("under_seg_score", np.full(n, np.nan)), float)
        if n == 0 or not np.isfinite(o).any():
            return {"scored": False, "n_grains": n}
        n_o, n_u = int(np.count_nonzero(o > 0.5)), int(np.count_nonzero(u > 0.5))
        prior = np.asarray(self.table.get("size_prior_split", np.zeros(n, bool)), bool)
        sp = self.segmentation.get("size_prior", {})
        return {"scored": True, "n_grains": n, "method": str(self.segmentation.get("separation", "")),
                "n_size_prior_split": int(prior.sum()), "n_added_by_size_prior": int(sp.get("n_added", 0)),
                "typical_grain_mm2": sp.get("typical_grain_mm2", {}),
                "n_split_by_area": int(sp.get("n_split_by_area", 0)),
                "area_split_ratio": sp.get("area_split_ratio", {}),
                **({"size_prior_not_used": sp["why_not"]} if "why_not" in sp else {}),
                **({"size_prior_no_area_split": sp["why_not_by_notch"]} if "why_not_by_notch" in sp else {}),
                **({"flush": self.segmentation["flush"]} if "flush" in self.segmentation else {}),
                "n_unsure_over": n_o, "n_unsure_under": n_u,
                "mean_over_seg": round(float(np.nanmean(o)), 4), "mean_under_seg": round(float(np.nanmean(u)), 4),
                "n_grains_range": [n - (n_o + 1) // 2, n + n_u],
                "scores": "per grain in the grain table and in per_grain: over_seg_score, under_seg_score "
                          "(0 sure .. 1 unsure); label = the id in --grains-out",
                "per_grain": {"label": np.asarray(self.table["label"]).astype(int).tolist(),
                              "over_seg_score": [round(float(x), 3) for x in o],
                              "under_seg_score": [round(float(x), 3) for x in u],
                              "size_prior_split": prior.astype(bool).tolist()}}

    def summary(self):
        """The JSON of ``asphalt-dem specimen --json`` (contract keys first, then extensions)."""
        sp = self.specimen
        o = self.outline
        counts = sp.counts_by_phase()
        gphase = self.table["phase"]
        return {
            "n_disks": counts,
            "area_fraction": self.area_fractions(),
            "gradation": {f"{s:g}": v for s, v in self.gradation.items()},
            "n_grains": int(len(gphase)),
            "n_grains_by_phase": {"aggregate": int(np.count_nonzero(gphase == 2)),
                                  "rap": int(np.count_nonzero(gphase == 3))},
            "n_disks_total": int(sp.n),
            "disk_fraction": self.disk_fractions(),
            "pixel_mm": float(self.pixel_mm),
            "pixel_size_from": self.pixel_size_from,
            "outline": o.report(),
            "rap": self.segmentation.get("rap", {}),
            "diameter_mm": float(sp.diameter_mm),
            "thickness_mm": float(sp.thickness_mm),
            "disk_mm": float(sp.r_mm[0]) if sp.n else None,
            "lattice": str(sp.extra.get("lattice", "")),
            "phase_assignment": str(sp.extra.get("assign", "")),
            "gradation_measure": f"{self.measure} ({SIZE_COLUMN[self.measure]}); percent of grain area passing",
            "smallest_grain_mm": self.smallest_grain_mm(),
            "separation": self.separation_summary(),
            "segmentation": {k: v for k, v in self.segmentation.items() if not isinstance(v, np.ndarray)},
            "image": self.source,
            "image_sha256": sp.image_sha256,
            "timings_s": self.timings_s,
            "warnings": self.warnings,
        }


def _positive(v, name, path):
    try:
        v = float(v)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a number, got {v!r}", path=path, field=name,
                         fix=f"give {name} in millimetres") from None
    if not (np.isfinite(v) and v > 0):
        raise InputError(f"{name} must be a positive number, got {v}", path=path, field=name,
                         fix=f"give {name} in millimetres")
    return v


OUTLINE_MODES = ("auto", "circle", "rect", "none")
OUTLINE_FIX = ("--outline circle|rect|none (none: the whole image is the specimen) or --outline MASK.png "
               "(non-zero inside the specimen); or crop the image to the specimen")


def _read_mask(path, shape, field, what):
    """A mask image (non-zero inside) of the image's size, as bool; ``what`` names it in the message."""
    from ._io import _imread

    m = _imread(path)
    if m.ndim == 3:
        m = m.max(axis=2)
    if m.shape != tuple(shape[:2]):
        raise InputError(f"the {what} is {m.shape[1]}x{m.shape[0]} px, the image {shape[1]}x{shape[0]} px",
                         path=path, field=field, fix="give a mask of the same size as the image")
    return m > 0


def read_outline_mask(path, shape):
    """A specimen mask image (non-zero inside) of the image's size, as bool."""
    m = _read_mask(path, shape, "--outline", "outline mask")
    if not m.any():
        raise InputError("the outline mask is all 0 (no specimen pixels)", path=path, field="--outline",
                         fix="paint the specimen non-zero (white) and the rest 0 (black)")
    return m


def _resolve_outline(image, labels_given, pixel_mm, diameter_mm, path, outline="auto"):
    """Outline and pixel size; says which source the pixel size came from."""
    from ._outline import find_outline_photo, outline_from_mask

    if (pixel_mm is None) == (diameter_mm is None):
        raise InputError("give exactly one of --pixel-mm and --diameter-mm", path=path, field="--pixel-mm/--diameter-mm",
                         fix="--pixel-mm P (known scale) or --diameter-mm D (core diameter, found from the outline)")
    mode = outline if isinstance(outline, str) else "mask"
    if isinstance(outline, str) and outline not in OUTLINE_MODES:
        raise InputError(f"unknown --outline {outline!r}", path=path, field="--outline",
                         fix="use auto, circle, rect, none or the path of a mask image")
    why = ""
    if mode == "mask":
        m = np.asarray(outline, bool)
        if m.shape != image.shape[:2]:
            raise InputError(f"the outline mask is {m.shape[1]}x{m.shape[0]} px, the image {image.shape[1]}x"
                             f"{image.shape[0]} px", path=path, field="--outline",
                             fix="give a mask of the same size as the image")
        o = outline_from_mask(m)
        if o is None:
            raise InputError("the outline mask has no specimen pixels", path=path, field="--outline",
                             fix="paint the specimen non-zero, the rest 0")
        if labels_given:
            o.mask &= image > 0
        why = "the outline mask's specimen is not a circle"
    elif mode == "none":
        o = full_frame(image.shape, "full-frame (--outline none)")
        if labels_given:
            o.mask = image > 0
        why = "--outline none takes the whole image"
    elif labels_given:
        o = outline_from_labels(image)
        if o is None:
            raise InputError("the label image has no specimen pixels (all 0)", path=path, field="--labels",
                             fix="phase ids 1..4 inside the specimen, 0 outside")
        why = "the label image's specimen is " + ("the full frame" if o.kind == "frame" else "not a circle")
        if mode == "circle" and o.kind != "circle":
            raise InputError(f"--outline circle: {why}", path=path, field="--outline",
                             fix="--outline auto or none, or give --pixel-mm")
    else:
        o, why = find_outline_photo(image, "auto" if mode == "auto" else mode)
        no_bg = why is not None and why.startswith(("the image border is not", "nothing large stands out"))
        if o is None and mode == "auto" and pixel_mm is not None and no_bg:
            o = full_frame(image.shape, "full-frame (no background around the specimen)")
        if o is None:
            fix = OUTLINE_FIX if mode == "auto" else "--outline auto, none or MASK.png"
            raise InputError(f"no {'circular ' if diameter_mm is not None or mode == 'circle' else ''}specimen "
                             f"outline found ({why})", path=path, field="--outline",
                             fix=fix + ("; or give --pixel-mm instead of --diameter-mm" if diameter_mm is not None else ""))
    outline = o
    if diameter_mm is not None:
        D = _positive(diameter_mm, "--diameter-mm", path)
        if outline.kind == "circle":
            p = D / outline.diameter_px
            return outline, p, f"--diameter-mm {D:g} / outline diameter {outline.diameter_px:.1f} px ({outline.method})"
        if outline.kind == "rect" and mode == "rect":  # only when asked: a "diameter" of a rectangle is its width
            p = D / outline.width_px
            return outline, p, f"--diameter-mm {D:g} / rectangle width {outline.width_px:.1f} px ({outline.method})"
        raise InputError(f"no circular specimen outline found ({why}): --diameter-mm needs a circle", path=path,
                         field="--diameter-mm",
                         fix="give --pixel-mm instead, or --outline MASK.png with the disc, or photograph the "
                             "core on a plain background")
    p = _positive(pixel_mm, "--pixel-mm", path)
    return outline, p, "--pixel-mm"


def _renumber(grains, labels, scores=None):
    """Compact grain ids 1..n and the phase of each (the majority phase of its pixels); with ``scores``
    (per old id arrays) also the scores per new id."""
    m = int(grains.max()) if grains.size else 0
    sel = grains > 0
    area = np.bincount(grains[sel], minlength=m + 1)
    rap = np.bincount(grains[sel & (labels == 3)], minlength=m + 1)
    present = area > 0
    present[0] = False
    newid = np.zeros(m + 1, np.int32)
    newid[present] = np.arange(1, int(present.sum()) + 1, dtype=np.int32)
    phase = np.zeros(int(present.sum()) + 1, np.int8)
    phase[1:] = np.where(rap[present] * 2 > area[present], 3, 2)
    if scores is not None:
        out = {}
        for k, v in scores.items():
            if isinstance(v, np.ndarray) and v.size == m + 1:
                w = np.zeros(int(present.sum()) + 1)
                w[1:] = v[present]
                out[k] = w
        return newid[grains], phase, out
    return newid[grains], phase


def _check_phases(labels, path):
    inside = labels > 0
    n = max(int(inside.sum()), 1)
    present = [PHASES[p] for p in (1, 2, 3, 4) if np.count_nonzero(labels == p) > 0.001 * n]
    if len(present) < 2:
        raise InputError(f"the specimen shows one phase only ({', '.join(present) or 'none'})", path=path,
                         fix="check the image (a cut, lit face of the specimen), --aggregate-tone, or the label image")
    if not any(np.count_nonzero(labels == p) for p in (2, 3)):
        raise InputError("no aggregate found in the specimen", path=path,
                         fix="try --aggregate-tone light or dark, or give a corrected label image with --labels")


def process_image(image, *, pixel_mm=None, diameter_mm=None, disk_mm, labels=False, aggregate_tone="auto",
                  rap_mask=None, lattice="hex", assign="center", thickness_mm=THICKNESS_MM,
                  measure=DEFAULT_MEASURE, params=None, path="<array>", sha256="", min_grain_mm=None,
                  outline="auto", rap=None, grains=None):
    """Run the pipeline on an array.

    Parameters
    ----------
    image : photo (float (rows, cols[, 3]) in [0, 1], or uint8/uint16) or, with ``labels=True``, a
        phase label image (uint8 phase ids 0..4).
    pixel_mm, diameter_mm : exactly one: the pixel size, or the specimen diameter (pixel size from
        the detected circular outline).
    disk_mm : disk radius (mm). lattice : 'hex' | 'square'. assign : 'center' | 'majority'.
    aggregate_tone : 'auto' | 'light' | 'dark'. rap_mask : bool array marking RAP aggregates.
    thickness_mm : specimen thickness (out of plane). measure : gradation size measure.
    min_grain_mm : grains below this size (the gradation's measure) are left out of the gradation and
        of the disk-size check (default: none left out).
    outline : 'auto' | 'circle' | 'rect' | 'none' (the whole image) or a bool mask of the image's size.
    rap : None (default: RAP from the binder-film rim only on strong evidence), 'auto' (the film test
        classifies every grain) or 'none'; ignored with ``rap_mask``.
    grains : with ``labels=True``: an int grain-id array (0 = no grain) to use instead of separating.

    Returns
    -------
    :class:`Result`
    """
    t = {}
    t0 = time.perf_counter()
    img = np.asarray(image)
    if img.dtype == np.uint8 and not labels:
        img = img.astype(np.float32) / 255.0
    elif img.dtype == np.uint16 and not labels:
        img = img.astype(np.float32) / 65535.0
    thickness_mm = _positive(thickness_mm, "--thickness-mm", path)
    disk_mm = _positive(disk_mm, "--disk-mm", path)
    outline, p, how = _resolve_outline(img, labels, pixel_mm, diameter_mm, path, outline)
    step = (max(1, outline.mask.shape[0] // 512), max(1, outline.mask.shape[1] // 512))
    rr, cc = np.nonzero(outline.mask[::step[0], ::step[1]])
    extent_mm = max((np.ptp(rr) + 1) * step[0], (np.ptp(cc) + 1) * step[1]) * p if rr.size else 0.0
    if not (MIN_EXTENT_MM <= extent_mm <= MAX_EXTENT_MM):
        raise InputError(f"the pixel size {p:.4g} mm makes the specimen {extent_mm:.4g} mm across, outside "
                         f"{MIN_EXTENT_MM:g}-{MAX_EXTENT_MM:g} mm", path=path, field="--pixel-mm/--diameter-mm",
                         fix="check the pixel size (mm per pixel, e.g. 0.05-0.2 for a 100-150 mm core photo)")
    check_disk_size(float(outline.mask.sum()) * p * p, p, disk_mm, lattice, path)  # fail before the work
    t["outline"] = time.perf_counter() - t0
    seg = {}
    if labels:
        lab = np.asarray(img, np.uint8).copy()
        lab[~outline.mask] = 0
        seg = {"source": "label image (--labels)", "rap": {"mode": "label image", "classified": bool((lab == 3).any())}}
        if rap_mask is not None:
            seg["rap_from"] = "label image; --rap-mask applied to its aggregates"
            seg["rap"] = {"mode": "mask", "classified": True}
    else:
        t1 = time.perf_counter()
        lab, seg = segment(img, p, outline.mask, aggregate_tone=aggregate_tone, rap_mask=rap_mask,
                           params=params, path=path, rap=rap)
        t["segment"] = time.perf_counter() - t1
    _check_phases(lab, path)
    t1 = time.perf_counter()
    seg_grains = seg.pop("grains", None)
    raw_scores = seg.pop("grain_scores", None) or {}
    if seg_grains is not None:  # the segmentation already split the stones (and gave RAP grains their film)
        if int(seg_grains.max()) + 1 != len(raw_scores.get("over_seg", [])):
            raw_scores = {}
        prior_info = raw_scores.get("size_prior")
        grains, gphase, gscores = _renumber(seg_grains, lab, raw_scores)
        if isinstance(prior_info, dict):  # from a photo: one stone mask, its typical area
            gscores["size_prior"] = {"n_added_by_size_prior": prior_info.get("n_added_by_size_prior", 0),
                                     "typical_grain_px": {"2": prior_info.get("typical_grain_px")},
                                     "n_split_by_area": prior_info.get("n_split_by_area", 0),
                                     "area_split_ratio": {"2": prior_info.get("area_split_ratio")},
                                     "n_singles": {"2": prior_info.get("n_singles", 0)}}
            if "why_not" in prior_info:
                gscores["size_prior"]["why_not"] = {"2": prior_info["why_not"]}
    elif grains is not None:  # the user's grains (a corrected --grains-out): used as they are
        g_in = np.where(np.isin(lab, (2, 3)), np.asarray(grains, np.int32), 0)
        grains, gphase = _renumber(g_in, lab)
        gscores = {}
        seg["separation"] = "grain-id image (--grains)"
    else:
        grains, gphase, gscores = separate_grains(lab, p, return_scores=True)
        seg["separation"] = gscores.pop("method", "")
    if labels and rap_mask is not None:  # a RAP mask re-labels whole grains of a label image
        rm = np.asarray(rap_mask, bool)
        n = len(gphase) - 1
        a = np.bincount(grains.ravel(), minlength=n + 1)
        ar = np.bincount(grains[rm], minlength=n + 1)
        to_rap = (ar >= 0.5 * np.maximum(a, 1)) & (np.arange(n + 1) > 0)
        gphase = np.where(to_rap, 3, np.where(np.arange(n + 1) > 0, 2, 0)).astype(np.int8)
        sel = grains > 0
        lab[sel] = gphase[grains[sel]]
    t["grains"] = time.perf_counter() - t1
    t1 = time.perf_counter()
    table = measure_grains(grains, p, gphase, outline.center_px)
    nG = len(gphase) - 1
    for k in ("over_seg", "under_seg"):
        v = gscores.get(k) if gscores else None
        table[k + "_score"] = (np.round(np.asarray(v, float)[1:nG + 1], 3) if v is not None and len(v) == nG + 1
                               else np.full(nG, np.nan))
    v = gscores.get("size_prior_split") if gscores else None
    table["size_prior_split"] = (np.asarray(v, bool)[1:nG + 1] if v is not None and len(v) == nG + 1
                                 else np.zeros(nG, bool))
    if gscores and isinstance(gscores.get("size_prior"), dict):
        sp = gscores["size_prior"]
        seg["size_prior"] = {"n_added": int(sp.get("n_added_by_size_prior", 0)),
                             "typical_grain_mm2": {PHASES[int(k)]: (None if a is None else round(a * p * p, 4))
                                                   for k, a in sp.get("typical_grain_px", {}).items()},
                             "n_split_by_area": int(sp.get("n_split_by_area", 0)),
                             "area_split_ratio": {PHASES[int(k)]: v for k, v in sp.get("area_split_ratio", {}).items()},
                             "n_single_pieces": {PHASES[int(k)]: v for k, v in sp.get("n_singles", {}).items()}}
        if "why_not" in sp:
            seg["size_prior"]["why_not"] = {PHASES[int(k)]: v for k, v in sp["why_not"].items()}
        if "why_not_by_notch" in sp:
            seg["size_prior"]["why_not_by_notch"] = {PHASES[int(k)]: v for k, v in sp["why_not_by_notch"].items()}
    if gscores and isinstance(gscores.get("flush"), dict):  # imaging._flush: chord cuts and convex merges
        seg["flush"] = {k: gscores["flush"][k] for k in ("used", "mode", "n_chord_cuts", "n_convex_merges")}
    if gscores and isinstance(gscores.get("mask_clean"), dict):  # imaging._clean, and the noisy-mask markers
        mc = gscores["mask_clean"]
        seg["mask_clean"] = {"n_holes_filled": int(mc.get("n_holes_filled", 0)), "n_specks": int(mc.get("n_specks", 0))}
        for k in ("holes_per_stone", "noisy", "h_marker_px"):
            if isinstance(mc.get(k), dict):
                seg["mask_clean"][k] = {PHASES[int(ph)]: v for ph, v in mc[k].items()}
    # grains cut by the outline (slivers at the edge of a core): not "retained" grains for the disk check
    rim = outline.mask & ~(cv2.erode(outline.mask.astype(np.uint8), np.ones((3, 3), np.uint8),
                                     borderType=cv2.BORDER_CONSTANT, borderValue=0) > 0)
    cut = np.zeros(len(gphase), bool)
    cut[np.unique(grains[rim])] = True
    table["cut_by_outline"] = cut[1:]
    grad = _gradation(table, p, measure=measure, min_size_mm=min_grain_mm or 0.0)
    t["measure"] = time.perf_counter() - t1
    warnings = []
    size = table[SIZE_COLUMN[measure]]
    area = table["area_mm2"]
    if len(size):
        order = np.argsort(size)
        cum = np.cumsum(area[order]) / area.sum()
        d50 = float(size[order][np.searchsorted(cum, 0.5)])
        if 2.0 * disk_mm > d50:
            raise InputError(f"disk diameter {2 * disk_mm:g} mm is larger than the median grain ({d50:.3g} mm, "
                             f"{measure}): the grains cannot be resolved by the disks", path=path, field="--disk-mm",
                             fix=f"use --disk-mm of at most {d50 / 10:.2g} (a tenth of the median grain)")
        kept = size[(size >= (min_grain_mm or 0.0)) & ~table["cut_by_outline"]]
        smallest = float(kept.min()) if kept.size else float(size.min())
        if 2.0 * disk_mm > smallest / 5.0:
            warnings.append(f"disk diameter {2 * disk_mm:g} mm is more than a fifth of the smallest grain "
                            f"({smallest:.3g} mm): small grains are coarsely represented")
    t1 = time.perf_counter()
    disks = disk_grid(lab, grains, p, disk_mm, outline, lattice=lattice, assign=assign, path=path)
    t["disks"] = time.perf_counter() - t1
    if len(disks["x_mm"]) == 0:
        raise InputError("no disk fits inside the specimen", path=path, field="--disk-mm",
                         fix="use a smaller --disk-mm")
    if outline.kind == "circle":
        diam = float(diameter_mm) if diameter_mm is not None else outline.diameter_px * p
    else:  # full frame or a non-circular mask: its width
        cols_in = np.flatnonzero(outline.mask.any(axis=0))
        diam = (cols_in[-1] - cols_in[0] + 1) * p if cols_in.size else lab.shape[1] * p
    extra = {"lattice": np.asarray(lattice), "disk_mm": np.asarray(float(disk_mm)), "assign": np.asarray(assign),
             "outline": np.asarray(outline.kind), "pixel_size_from": np.asarray(how),
             "image_shape": np.asarray(lab.shape, np.int64)}
    spec = Specimen(disks["x_mm"], disks["y_mm"], disks["r_mm"], disks["phase"].astype(np.int8),
                    disks["grain"].astype(np.int32), float(p), float(diam), float(thickness_mm),
                    np.asarray(outline.center_px, np.float64), sha256, str(path), extra)
    t["total"] = time.perf_counter() - t0
    return Result(image=None if labels else img, labels=lab, outline=outline, pixel_mm=float(p), pixel_size_from=how,
                  grains=grains, grain_phase=gphase, table=table, gradation=grad, disks=disks, specimen=spec,
                  segmentation=seg, timings_s={k: round(v, 4) for k, v in t.items()}, warnings=warnings,
                  source=str(path), measure=measure)


def read_rap_mask(path, shape):
    """A RAP mask image (non-zero = RAP) of the same size as the photo."""
    return _read_mask(path, shape, "--rap-mask", "RAP mask")


def image_to_specimen(path, *, labels=False, rap_mask=None, **kw):
    """Read ``path`` (a photo, or a label image with ``labels=True``) and run :func:`process_image`.

    ``rap_mask`` may be a path to a mask image or a bool array. Other keywords as :func:`process_image`.
    """
    t0 = time.perf_counter()
    path = Path(path)
    img = read_labels(path) if labels else read_image(path)
    if rap_mask is not None and not isinstance(rap_mask, np.ndarray):
        rap_mask = read_rap_mask(rap_mask, img.shape)
    g_path = kw.pop("grains", None)
    if g_path is not None and not isinstance(g_path, np.ndarray):
        from ._io import read_grains

        if not labels:
            raise InputError("--grains needs --labels", path=g_path, field="--grains",
                             fix="add --labels with the phase label image")
        kw["grains"] = read_grains(g_path, img)
    elif g_path is not None:
        kw["grains"] = g_path
    outline = kw.pop("outline", "auto")
    if outline is not None and not isinstance(outline, np.ndarray) and str(outline) not in OUTLINE_MODES:
        outline = read_outline_mask(outline, img.shape)
    kw["outline"] = "auto" if outline is None else outline
    t_read = time.perf_counter() - t0
    res = process_image(img, labels=labels, rap_mask=rap_mask, path=path, sha256=file_sha256(path), **kw)
    res.timings_s = {"read": round(t_read, 4), **res.timings_s}
    res.timings_s["total"] = round(res.timings_s["total"] + t_read, 4)
    return res
