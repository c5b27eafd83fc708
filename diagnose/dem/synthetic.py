"""Engine-made ITT curve sets with planted factors and effects (the tests' and the benchmark's data).

:func:`make_itt_set` runs each specimen with the start parameters changed by a planted model (effect tokens
and their values), multiplies each specimen's loads by a random factor (1 + ε), ε ~ N(0, ``scatter``) —
the specimen-to-specimen scatter of a laboratory series that no DEM specimen explains — and writes the curves
in the contract's ITT CSV (dense: ``n_points`` per curve; sparse: origin, peak and 85/75/65 % post-peak).
"""
from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

from asphalt_dem.fileio import atomic_path

from .protocol import DEFAULT_RATE_MM_MIN, Dataset, MeasuredSpecimen, specimen_hash
from .runner import Job


def _sparse(d, f):
    i = int(np.argmax(f))
    pk = f[i]
    out = [(0.0, 0.0), (float(d[i]), float(pk))]
    for frac in (0.85, 0.75, 0.65):
        after = np.flatnonzero((np.arange(len(f)) > i) & (f <= frac * pk))
        if after.size:
            j = int(after[0])
            # linear interpolation between the last point above and the first below
            a, b = j - 1, j
            t = (frac * pk - f[a]) / (f[b] - f[a]) if f[b] != f[a] else 0.0
            out.append((float(d[a] + t * (d[b] - d[a])), float(frac * pk)))
    return out


def _dense(d, f, n):
    i = int(np.argmax(f))
    end = len(f) - 1
    grid = np.linspace(0, d[end], n)
    out = [(float(x), float(np.interp(x, d, f))) for x in grid]
    # keep the peak itself
    out.append((float(d[i]), float(f[i])))
    out.sort()
    return out


def make_itt_set(items, start_params, runner, *, tokens=(), values=None, scatter=0.02, seed=0, dense=True,
                 n_points=24, rate_mm_min=DEFAULT_RATE_MM_MIN, path=None, stop_fraction=0.55,
                 max_travel_fraction=0.05):
    """``items``: [(specimen id, Specimen, {condition: value})]. Returns (rows, truth) and writes ``path``. A list of
    Specimens in place of one is a stack of sections through the specimen's thickness: one run per section (to
    ``stop_fraction`` / N of its own peak, :func:`~diagnose.dem.protocol.stack_stop_fraction`), the curve their
    combination (:func:`~diagnose.dem.protocol.stack_results`), as the diagnosis runs a stacked specimen.

    ``tokens``/``values``: the planted model (e.g. ``["stiffness", "strength", "interface:rap"]`` with
    ``{"stiffness": ln 0.5, …}``, fitted units); ``truth`` holds the planted values and each specimen's ε.
    """
    from .fitting import Model, bond_info
    from .protocol import combine_sections, set_sections, stack_stop_fraction

    values = dict(values or {})
    conds = sorted({c for _, _, cd in items for c in cd})
    sms = []
    for s, sp, cd in items:
        ms = MeasuredSpecimen(s, np.zeros(2), np.ones(2), dict(cd), {}, "", [])
        stack = list(sp) if isinstance(sp, (list, tuple)) else [sp]
        sms.append(set_sections(ms, stack, [f"<{s}:{k + 1}>" for k in range(len(stack))]))
    ds = Dataset("itt", sms, conds)
    model = Model(list(tokens), ds) if tokens else None
    theta = np.array([values.get(n, p.null) for n, p in zip(model.names, model.params)]) if model else None
    jobs, counts = [], []
    for ms in ds.specimens:
        secs = ms.sections()
        counts.append(len(secs))
        for k, (spec, _, h) in enumerate(secs):
            st = {"test": "itt", "scale": 1.0, "diameter_lab_mm": float(spec.diameter_mm),
                  "thickness_mm": float(spec.thickness_mm), "rate_lab_mm_min": rate_mm_min,
                  "rate_dem_mm_min": rate_mm_min, "stop_fraction": stack_stop_fraction(stop_fraction, len(secs)),
                  "max_travel_fraction": max_travel_fraction, "itt_options": {}}
            cond = ms.conditions
            if model is not None and model.needs_bond:
                # a late effect (softening: G_f relative to the snap-back minimum) needs the run's bond radii, as
                # Problem.jobs gives them to the diagnosis' own runs
                cond = {**cond, "_bond": bond_info(ms, start_params, st, section=k)}
            p = model.resolved(start_params, theta, cond) if model else start_params
            jobs.append(Job(spec, h, p, st))
    res = combine_sections(runner.run(jobs, desc="planted curves"), counts)
    rng = np.random.default_rng(seed)
    rows, eps = [], {}
    for ms, r in zip(ds.specimens, res):
        if r.get("status") != "ok":
            raise RuntimeError(f"planted run of {ms.specimen} refused: {r.get('reason')}")
        e = float(rng.normal(0.0, scatter)) if scatter > 0 else 0.0
        eps[ms.specimen] = e
        d = np.asarray(r["displacement_mm"])
        f = np.asarray(r["load_kN"]) * (1.0 + e)
        pts = _dense(d, f, n_points) if dense else _sparse(d, f)
        for x, y in pts:
            rows.append({"test": "itt", "specimen": ms.specimen, **{c: ms.conditions.get(c, math.nan) for c in conds},
                         "diameter_mm": float(ms.spec.diameter_mm), "thickness_mm": float(ms.spec.thickness_mm),
                         "rate_mm_min": rate_mm_min, "displacement_mm": x, "load_kN": max(y, 0.0)})
    if path is not None:
        write_itt_csv(path, rows)
    return rows, {"tokens": list(tokens), "values": values, "scatter": scatter, "epsilon": eps, "seed": seed}


def write_itt_csv(path, rows):
    cols = list(rows[0].keys())
    with atomic_path(path) as tmp, open(tmp, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(cols)
        for r in rows:
            w.writerow([r[c] if isinstance(r[c], str) else ("" if not math.isfinite(r[c]) else f"{r[c]:.7g}")
                        for c in cols])


# ------------------------------------------------------------------------------ specimens from a gradation
#: how a lab specimen larger than the section is represented (written into every output JSON that uses them)
REPRESENTATION = (
    "Each measured specimen runs on a synthetic section of the gradation (imaging.synth.make_section, truth "
    "labels -> disks; imaging.sections.synth_specimen) of diameter D_section (--synth-size-mm), at the lab's "
    "thickness and the lab's strain rate (plate speed x D_section / D_lab, so every Deborah number is the lab's); "
    "its curve is brought to the lab's size by geometric similarity: displacement x L and load x L with "
    "L = D_lab / D_section (2D plane stress: force per thickness ~ stress x diameter). A 152.4 mm x 62 mm "
    "IDEAL-CT specimen is thus a 100 mm (default) section, 62 mm thick, with L = 1.524. No size effect is "
    "modelled: at the same disks and grains the full 152.4 mm section carries 30 % less peak load and peaks "
    "9 % earlier than the 100 mm one scaled (measured once, lane 1 of the FHWA PTF data, docs/itt_vs_lab.md "
    "'Size effect'); a calibration on scaled sections absorbs that into its strength factor.")


class GradationSections:
    """DEM specimens for measured curves that have no section image (``--synth-gradation FILE[:COLUMN]``).

    ``n`` sections per condition (replicate group of the curve file), seeds ``seed + n·g + k`` for the g-th
    condition (conditions in sorted order of their values) and k = 0 … n−1, written to ``out_dir`` as
    ``sec-cG-sSEED.npz`` by :func:`imaging.sections.synth_specimens` (reused when the same gradation, seed and
    options ask again). The measured specimens of a condition, in file order, get its sections round-robin
    (the k-th specimen the section k mod n): deterministic for a given file and seed. ``slices`` m > 1
    (``--synth-slices``): each of the n is a stack of m sections through the specimen's thickness (their runs' loads combined under one
    plate travel, :func:`~diagnose.dem.protocol.stack_results`), seeds ``seed + n·m·g + m·k + j``, j = 0 … m−1
    (m = 1: the rule above). A condition column
    ``rap_pct`` sets the sections' RAP share (make_section's ``rap_pct``, % of the coarse aggregate); a section
    is otherwise virgin. The gradation is read (and refused: no such file, no such column) when this object is
    made, before any curve is read or any file written.
    """

    def __init__(self, arg, out_dir, *, n=3, size_mm=None, seed=1, disk_mm=None, min_grain_mm=None, slices=1):
        from asphalt_dem.errors import InputError
        from imaging.sections import DEFAULTS, read_gradation

        if int(n) < 1:
            raise InputError(f"{n} sections per condition", field="--synth-n", fix="use --synth-n 3 (at least 1)")
        if int(slices) < 1:
            raise InputError(f"{slices} sections per specimen", field="--synth-slices",
                             fix="use --synth-slices 1 (one section) or more (a stack through the thickness)")
        self.slices = int(slices)
        self.size_mm = float(DEFAULTS["diameter_mm"] if size_mm is None else size_mm)
        self.disk_mm = float(DEFAULTS["disk_mm"] if disk_mm is None else disk_mm)
        self.min_grain_mm = float(DEFAULTS["min_grain_mm"] if min_grain_mm is None else min_grain_mm)
        for name, v in (("--synth-size-mm", self.size_mm), ("--synth-disk-mm", self.disk_mm)):
            if not (math.isfinite(v) and v > 0):
                raise InputError(f"{v:g} mm is not a size", field=name, fix="give a positive size in mm")
        if self.size_mm < 8 * self.disk_mm:
            raise InputError(f"a {self.size_mm:g} mm section of {self.disk_mm:g} mm disks has too few disks",
                             field="--synth-size-mm", fix=f"use at least {8 * self.disk_mm:g} mm (default 100)")
        self.n, self.seed = int(n), int(seed)
        self.out_dir = Path(out_dir)
        self.gradation, self.source = read_gradation(arg)
        self.arg = str(arg)
        self.files = []
        self.assignment = {}

    def plan(self, ds):
        """[(condition key, seeds, names, rap_pct, thickness_mm)] and {specimen: name}, without writing."""
        groups = ds.groups()
        keys = sorted(groups, key=lambda k: tuple((c, -math.inf if not np.isfinite(v) else v) for c, v in k))
        plan, assign = [], {}
        m = self.slices
        for g, key in enumerate(keys):
            seeds = [self.seed + self.n * m * g + k for k in range(self.n * m)]
            names = [f"sec-c{g + 1}-s{s}" for s in seeds]
            rap = dict(key).get("rap_pct", 0.0)
            rap = float(rap) if np.isfinite(rap) else 0.0
            th = [ds.specimens[i].test.get("thickness_mm") for i in groups[key]]
            th = [t for t in th if t]
            plan.append((key, seeds, names, rap, float(np.mean(th)) if th else None))
            for j, i in enumerate(groups[key]):
                k = j % self.n
                assign[ds.specimens[i].specimen] = names[k] if m == 1 else names[m * k:m * (k + 1)]
        return plan, assign

    def attach(self, ds):
        """Write (or reuse) the sections and give every measured specimen its own."""
        from asphalt_dem.errors import InputError
        from imaging.sections import DEFAULTS, synth_specimens
        from imaging._io import file_sha256
        from asphalt_dem.specimen_io import load_specimen

        plan, assign = self.plan(ds)
        for key, _, _, rap, _ in plan:
            if not 0.0 <= rap <= 100.0:
                raise InputError(f"rap_pct = {rap:g} is not a share in %", path=ds.where, field="column rap_pct",
                                 fix="give the RAP share of the aggregate in percent, 0-100")
        made = {}
        for key, seeds, names, rap, th in plan:
            paths = synth_specimens(self.gradation, seeds, self.out_dir, names=names, source=self.source,
                                    diameter_mm=self.size_mm, disk_mm=self.disk_mm, min_grain_mm=self.min_grain_mm,
                                    rap_pct=rap, thickness_mm=th or DEFAULTS["thickness_mm"])
            for name, seed, p in zip(names, seeds, paths):
                sp = load_specimen(p)
                made[name] = sp
                self.files.append({"name": name, "path": str(p), "seed": seed, "sha256": file_sha256(p),
                                   "condition": {c: v for c, v in key}, "rap_pct": rap, "n_disks": int(sp.n),
                                   "by_phase": sp.counts_by_phase()})
        from .protocol import set_sections

        for ms in ds.specimens:
            names = assign[ms.specimen]
            names = [names] if isinstance(names, str) else names
            set_sections(ms, [made[n] for n in names], [str(self.out_dir / f"{n}.npz") for n in names],
                         where=str(self.out_dir))
        self.assignment = assign
        return ds

    def to_json(self):
        return {"gradation": self.source, "n_per_condition": self.n, "size_mm": self.size_mm,
                "disk_mm": self.disk_mm, "min_grain_mm": self.min_grain_mm, "seed": self.seed,
                "slices_per_specimen": self.slices,
                "seed_rule": ("seed + n x (condition index, conditions in sorted order) + k, k = 0 .. n-1"
                              if self.slices == 1 else
                              "seed + n x m x (condition index, conditions in sorted order) + m x k + j: stack k = "
                              "0 .. n-1 of m sections j = 0 .. m-1 (m = slices_per_specimen)"),
                "assignment_rule": "round-robin within each condition, specimens in file order",
                "directory": str(self.out_dir), "sections": self.files, "assignment": self.assignment,
                "representation": REPRESENTATION}
