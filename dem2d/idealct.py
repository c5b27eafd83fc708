"""IDEAL-CT (ASTM D8225) points and summaries held against dem2d ITT curves.

The measured side: :func:`load_points` reads the ITT curve CSV of sparse points per specimen (origin,
peak, post-peak displacements at 85/75/65 % of the peak; the text column ``point`` names them) with the
test per specimen (``diameter_mm``, ``thickness_mm``, ``rate_mm_min``, ``temperature_C``) and condition
columns; :func:`load_summary` reads the per-specimen summary (fracture energy J/m², total work J);
:func:`condition_stats` groups replicates by condition (scatter = mean |P / geometric mean − 1| × 100).

The section stand-in (docs/itt_vs_lab.md): :func:`to_section` brings a lab specimen to a DEM section of
another diameter and thickness by geometric similarity, s = D_section / D_lab: displacements × s, loads ×
s × t_section / t_lab, the plate rate × s (so the loading time, and with it every Deborah number, is the
lab's); stresses, strains and times are unchanged. :func:`write_curves` writes the scaled (or raw) points
in the ITT curve schema for calibrate/diagnose.

The simulated side: :func:`curve_points` reads the peak, the displacement at peak and the travel beyond
the peak to the first drop below 85/75/65 % of the peak (linear interpolation between curve points) and
the work under the curve; :func:`parallel_slices` stacks the curves of N sections under one plate travel
(a specimen's thickness as side-by-side slices); :func:`compare` gives the per-specimen and per-condition errors of the
``itt_vs_lab`` rows.
"""
from __future__ import annotations

import csv
import math
from collections import defaultdict
from pathlib import Path

import numpy as np

from asphalt_dem.errors import InputError
from asphalt_dem.fileio import atomic_path

POST = (85, 75, 65)
TEST_COLUMNS = ("diameter_mm", "thickness_mm", "rate_mm_min", "temperature_C")


def _f(row, col, path, i):
    try:
        v = float(row[col])
    except (KeyError, TypeError, ValueError):
        raise InputError(f"'{row.get(col)}' is not a number", path=path, field=f"row {i}, column {col}",
                         fix="write a plain decimal number") from None
    if not math.isfinite(v):
        raise InputError("not a finite number", path=path, field=f"row {i}, column {col}", fix="write a number")
    return v


def load_points(path, conditions=("lane", "ltoa")):
    """Per specimen: {specimen, conditions, test settings, peak_mm, peak_kN, post_mm {85, 75, 65}}."""
    path = Path(path)
    try:
        with open(path, newline="") as fh:
            rows = list(csv.DictReader(fh))
    except FileNotFoundError:
        raise InputError("no such file", path=path, fix="give the IDEAL-CT points CSV") from None
    need = ("specimen", "displacement_mm", "load_kN", "point", *TEST_COLUMNS, *conditions)
    if not rows:
        raise InputError("no rows", path=path, fix="give the IDEAL-CT points CSV")
    miss = [c for c in need if c not in rows[0]]
    if miss:
        raise InputError(f"columns {miss} missing", path=path, field=miss[0],
                         fix="the points CSV needs specimen, displacement_mm, load_kN, point and the test columns")
    out = {}
    for i, r in enumerate(rows, start=2):
        sp = r["specimen"]
        e = out.setdefault(sp, {"specimen": sp, "post_mm": {}, "post_kN": {},
                                **{c: _f(r, c, path, i) for c in (*TEST_COLUMNS, *conditions)}})
        pt = r["point"].strip()
        d, f = _f(r, "displacement_mm", path, i), _f(r, "load_kN", path, i)
        if pt == "peak":
            e["peak_mm"], e["peak_kN"] = d, f
        elif pt.startswith("post"):
            q = int(pt[4:])
            e["post_mm"][q], e["post_kN"][q] = d, f
        elif pt != "origin":
            raise InputError(f"unknown point '{pt}'", path=path, field=f"row {i}, column point",
                             fix="use origin, peak, post85, post75, post65")
    for e in out.values():
        if "peak_mm" not in e:
            raise InputError("no peak point", path=path, field=f"specimen {e['specimen']}",
                             fix="every specimen needs a 'peak' row")
        ds = [e["peak_mm"]] + [e["post_mm"][q] for q in sorted(e["post_mm"], reverse=True)]
        if any(b < a for a, b in zip(ds, ds[1:])):
            raise InputError("post-peak displacements go backwards", path=path, field=f"specimen {e['specimen']}",
                             fix="post85 <= post75 <= post65 must follow the peak")
    return list(out.values())


def load_summary(path):
    """specimen → the summary row's numbers (fracture_energy_J_m2, total_work_J, CT_index, …)."""
    path = Path(path)
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    out = {}
    for i, r in enumerate(rows, start=2):
        out[r["specimen"]] = {k: _f(r, k, path, i) for k in r if k != "specimen"}
    return out


def condition_key(e, conditions=("lane", "ltoa")):
    return tuple(int(round(e[c])) for c in conditions)


def scatter_pct(values):
    """mean |x / geometric mean − 1| × 100 (the data README's replicate scatter)."""
    v = np.asarray(values, float)
    if len(v) < 2:
        return float("nan")
    gm = float(np.exp(np.mean(np.log(v))))
    return float(np.mean(np.abs(v / gm - 1.0)) * 100.0)


def condition_stats(points, summary=None, conditions=("lane", "ltoa")):
    """Condition → n, mean peak load / displacement, post-peak travel, scatter, fracture energy."""
    groups = defaultdict(list)
    for e in points:
        groups[condition_key(e, conditions)].append(e)
    out = {}
    for key, es in sorted(groups.items()):
        st = {"n": len(es), "specimens": [e["specimen"] for e in es],
              "peak_load_kN": float(np.mean([e["peak_kN"] for e in es])),
              "displacement_at_peak_mm": float(np.mean([e["peak_mm"] for e in es])),
              "scatter_peak_load_pct": scatter_pct([e["peak_kN"] for e in es]),
              "scatter_displacement_at_peak_pct": scatter_pct([e["peak_mm"] for e in es]),
              "scatter_post_peak_travel_pct": float(np.mean([scatter_pct([e["post_mm"][q] - e["peak_mm"] for e in es])
                                                              for q in POST])),
              "post_peak_travel_mm": {q: float(np.mean([e["post_mm"][q] - e["peak_mm"] for e in es])) for q in POST},
              "its_MPa": float(np.mean([2e3 * e["peak_kN"] / (math.pi * e["diameter_mm"] * e["thickness_mm"])
                                        for e in es]))}
        if summary:
            ge = [summary[e["specimen"]]["fracture_energy_J_m2"] for e in es if e["specimen"] in summary]
            if ge:
                st["fracture_energy_J_m2"] = float(np.mean(ge))
        st["work_to_post65_J_m2"] = float(np.mean([measured_work_J_m2(e) for e in es]))
        out[key] = st
    return out


def measured_work_J_m2(e):
    """Trapezoid work over origin → peak → 85/75/65 % points per D·t (J/m²): the straight chord from the
    origin to the peak is below the real (concave) pre-peak curve, so this is a lower bound."""
    d = [0.0, e["peak_mm"]] + [e["post_mm"][q] for q in POST]
    f = [0.0, e["peak_kN"]] + [e["post_kN"].get(q, q / 100 * e["peak_kN"]) for q in POST]
    W = float(np.trapezoid(f, d))  # kN·mm = J
    return W / (e["diameter_mm"] * e["thickness_mm"] * 1e-6)


def to_section(e, diameter_mm, thickness_mm):
    """A lab specimen's points brought to a section of ``diameter_mm`` × ``thickness_mm`` by similarity."""
    s = float(diameter_mm) / e["diameter_mm"]
    ft = s * float(thickness_mm) / e["thickness_mm"]
    out = dict(e)
    out.update(diameter_mm=float(diameter_mm), thickness_mm=float(thickness_mm), rate_mm_min=e["rate_mm_min"] * s,
               peak_mm=e["peak_mm"] * s, peak_kN=e["peak_kN"] * ft,
               post_mm={q: v * s for q, v in e["post_mm"].items()},
               post_kN={q: v * ft for q, v in e["post_kN"].items()},
               similarity={"length_factor": s, "load_factor": ft, "lab_diameter_mm": e["diameter_mm"],
                           "lab_thickness_mm": e["thickness_mm"]})
    return out


def write_curves(path, points, conditions=("lane", "ltoa"), post=True):
    """The points as an ITT curve CSV (``test``, ``specimen``, conditions, test columns, displacement, load)."""
    cols = ["test", "specimen", *conditions, *TEST_COLUMNS, "displacement_mm", "load_kN"]
    with atomic_path(path) as tmp:
        with open(tmp, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(cols)
            for e in points:
                head = ["itt", e["specimen"], *[f"{e[c]:g}" for c in conditions], *[f"{e[c]:.6g}" for c in TEST_COLUMNS]]
                pts = [(0.0, 0.0), (e["peak_mm"], e["peak_kN"])]
                if post:
                    pts += [(e["post_mm"][q], e["post_kN"][q]) for q in POST if q in e["post_mm"]]
                for d, f in pts:
                    w.writerow(head + [f"{d:.6g}", f"{f:.6g}"])
    return Path(path)


def curve_points(d_mm, f_kN):
    """Peak, displacement at peak, travel beyond the peak to the first drop below 85/75/65 % of it (None
    where the curve never drops so far: ``reached`` then says the run's last travel beyond the peak, a
    lower bound), and the work under the curve (J for kN × mm) up to each point and to the end."""
    d = np.asarray(d_mm, float)
    f = np.asarray(f_kN, float)
    i = int(np.argmax(f))
    pk, dp = float(f[i]), float(d[i])
    post, work = {}, {}
    for q in POST:
        lim = q / 100.0 * pk
        below = np.flatnonzero(f[i:] < lim)
        if below.size:
            j = i + int(below[0])
            # linear interpolation between j-1 (above) and j (below)
            t = (f[j - 1] - lim) / max(f[j - 1] - f[j], 1e-300)
            dq = float(d[j - 1] + t * (d[j] - d[j - 1]))
            post[q] = dq - dp
            m = d <= dq
            work[q] = float(np.trapezoid(np.append(f[m], lim), np.append(d[m], dq)))
        else:
            post[q] = None
    return {"peak_kN": pk, "displacement_at_peak_mm": dp, "post_peak_travel_mm": post,
            "travel_beyond_peak_at_end_mm": float(d[-1] - dp), "work_J": work,
            "work_to_end_J": float(np.trapezoid(f, d))}


def parallel_slices(curves, fill="hold"):
    """The load–displacement curve of N sections side by side under the same plates: ``curves`` is a list
    of (d_mm, f_kN) from runs of N sections (one frame); the plates impose one travel, so the loads add and the
    stack's load per section is the mean of the sections' loads at each travel (a 2D section is one slice of
    the specimen's thickness; slices that do not interact through the thickness: the upper bound of how far
    their cracks run out of step). Returns (d_mm, f_kN) on the union of the inputs' displacements (exact for
    piecewise-linear curves) up to the longest run's end. Beyond a shorter run's end its load is unknown:
    ``fill`` = ``"hold"`` keeps its last load (an upper bound of the stack's), ``"zero"`` drops it to 0 (a
    lower bound); runs stopped well below the fractions read keep the two close."""
    if fill not in ("hold", "zero"):
        raise ValueError(f"parallel_slices: fill must be 'hold' or 'zero', not {fill!r}")
    cs = [(np.asarray(d, float), np.asarray(f, float)) for d, f in curves]
    if not cs or any(d.size < 2 or d.size != f.size for d, f in cs):
        raise ValueError("parallel_slices: every curve needs matching displacement and load arrays of >= 2 points")
    if any(np.any(np.diff(d) < 0) for d, _ in cs):
        raise ValueError("parallel_slices: displacements must not go backwards")
    grid = np.unique(np.concatenate([d for d, _ in cs]))
    loads = [np.interp(grid, d, f, left=0.0, right=(f[-1] if fill == "hold" else 0.0)) for d, f in cs]
    return grid, np.mean(loads, axis=0)


def compare(sim, e):
    """Errors of one simulated curve (:func:`curve_points` of it, in the same frame as ``e``) against one
    measured specimen: signed % of the peak load and of the displacement at peak, and per post-peak point
    the travel beyond the peak (sim − lab) / lab × 100; a point the run never reached counts with the run's
    last travel beyond the peak (a lower bound of the model's travel; flagged)."""
    out = {"specimen": e["specimen"],
           "peak_load_error_pct": 100.0 * (sim["peak_kN"] - e["peak_kN"]) / e["peak_kN"],
           "displacement_at_peak_error_pct": 100.0 * (sim["displacement_at_peak_mm"] - e["peak_mm"]) / e["peak_mm"],
           "post_peak": {}}
    for q in POST:
        lab = e["post_mm"][q] - e["peak_mm"]
        got = sim["post_peak_travel_mm"][q]
        reached = got is not None
        if not reached:
            got = sim["travel_beyond_peak_at_end_mm"]
        out["post_peak"][q] = {"model_mm": got, "lab_mm": lab, "error_pct": 100.0 * (got - lab) / lab,
                               "reached": reached}
    out["post_peak_displacement_error_pct"] = float(np.mean([abs(v["error_pct"]) for v in out["post_peak"].values()]))
    return out
