"""Virtual tests: run a specimen with a parameter set under a measured test's conditions, compare.

A *virtual test* (:class:`VirtualTest`) is what the DEM diagnosis needs to know about one kind of
laboratory test:

* ``read(paths, specimens_dir, **options)`` → a :class:`Dataset` of measured specimens, each with its DEM
  specimen (the commands read through it: ``asphalt-dem calibrate`` / ``diagnose --dem NAME``);
* ``settings(ms)`` → the JSON-able test settings of one measured specimen (what a run needs besides the
  specimen and the parameters; part of the cache key);
* ``simulate(spec, params, settings)`` → a result dict (runs on a Dask worker; raises
  :class:`~asphalt_dem.errors.SimulationError` / :class:`~asphalt_dem.errors.InputError` when refused);
* ``residuals(ms, result, scales)`` → the residual vector of one specimen (percent units, each component over
  its residual scale), ``components``;
* ``errors(dataset, results)`` → the contract's error measures, and ``noise(dataset)`` → the replicate
  scatter in the same measures and the residual scale of each component.

Optional attributes a test may set (the ITT's values are the defaults): ``base`` (the base factors of its
calibration and diagnosis, ``("stiffness", "strength")``), ``min_scale`` (floors of the residual scales),
``jittery`` (runs carry a jitter worth probing, True), ``calibration_method`` ("surface"), ``load_start`` (the start
parameter set), ``matched_start`` (the calibration's first moment match), ``inputs_json``, ``summary``, ``verdict``,
``write_report`` and ``plot_overlay`` (the JSON's inputs, the command's line, the words and pictures).

:data:`TESTS` registers them by name (``--dem NAME``); :class:`ITT` is the indirect tensile test. A virtual
DSR or dynamic-modulus test plugs in by implementing the same six methods on a frequency sweep:
:class:`diagnose.dem.dsr.DSR` (``--dem dsr``) and :class:`diagnose.dem.dynmod.DynMod` (``--dem dynmod``) do, on the
sweep tests' shared pieces (:mod:`diagnose.dem.sweep`).

ITT geometry (lab ↔ DEM): the DEM specimen's diameter D_dem may differ from the lab's D_lab. The run is made
on the DEM specimen at the lab's thickness, at the lab's *strain* rate (plate speed × D_dem / D_lab), and
its curve is mapped to the lab's size by geometric similarity: displacement × L, load × L with
L = D_lab / D_dem (2D plane stress: force per thickness ∝ stress × diameter). No size effect is modelled:
a strength size effect, if the user measured one, belongs in the parameters (see docs/diagnose_dem.md).
"""
from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from asphalt_dem.errors import InputError
from asphalt_dem.measurements import DEFAULT_RATE_MM_MIN, ITT_TEST_COLUMNS as GEOMETRY_COLUMNS  # noqa: F401

SCHEMA = ("specimen", "displacement_mm", "load_kN")
#: a run goes on to this factor × the last measured displacement …
TRAVEL_MARGIN = 1.15
#: … or until the load falls this far below the lowest measured post-peak fraction of the peak
FRACTION_MARGIN = 0.05
#: the diagnosis' quasi-static time scaling: a plate travel of 1 % of the diameter takes
#: max(STEPS_MIN, STEPS_PER_DISK_ACROSS × disks across the diameter) steps; dem2d's rule for a single run
#: (``dem2d.itt.IttRun``) is max(20,000, 500 × disks across). Same floor (small discs: the DEM diagnose tests'
#: 22 mm discs run exactly as before), 0.7× the steps above it (2,905-disk discs: 20,125 instead of 28,750; the
#: plates 1.43× faster, every viscosity ÷ 1.43 more, Deborah numbers still the lab's). Measured, interleaved in
#: one invocation (bench/itt_scaling.py, docs/diagnose_dem.md "Speed"): at 1.43× the peak load, displacement at
#: peak and pre-peak load move no more than a 0.3 % rate change moves them; at 2× a calibration of the tests'
#: discs moved the stiffness by 4 standard errors, so the floor stays. A run's ``itt_options`` steps_to_reference
#: wins.
STEPS_PER_DISK_ACROSS = 350
STEPS_MIN = 20000


def specimen_hash(spec):
    """Content hash of a DEM specimen (disk arrays, diameter, thickness)."""
    h = hashlib.sha256()
    for a in (spec.x_mm, spec.y_mm, spec.r_mm, spec.phase, spec.grain):
        h.update(np.ascontiguousarray(np.asarray(a, float)).tobytes())
    h.update(f"{float(spec.diameter_mm):.9g}|{float(spec.thickness_mm):.9g}".encode())
    return h.hexdigest()[:24]


@dataclass
class MeasuredSpecimen:
    """One measured specimen: its points (file order), conditions, test columns and its DEM specimen."""

    specimen: str
    displacement_mm: np.ndarray
    load_kN: np.ndarray
    conditions: dict
    test: dict  # diameter_mm, thickness_mm, rate_mm_min (lab), when given
    source: str  # file
    rows: list  # file row of each point
    spec: object = None  # asphalt_dem.specimen_io.Specimen (a stack's first section)
    spec_path: str = ""
    spec_hash: str = ""
    rate_source: str = "column rate_mm_min"  # where the lab plate speed came from (rate_rule)
    #: a stack (:func:`set_sections`): the N DEM sections through the specimen's thickness, their paths and content
    #: hashes; empty for a single section (``spec`` alone)
    specs: list = field(default_factory=list)
    spec_paths: list = field(default_factory=list)
    spec_hashes: list = field(default_factory=list)

    def sections(self):
        """[(Specimen, path, content hash)] of the DEM sections that stand for this specimen: one for a single
        section, N for a stack through its thickness (:func:`stack_results` combines their runs)."""
        if self.specs:
            return list(zip(self.specs, self.spec_paths, self.spec_hashes))
        return [(self.spec, self.spec_path, self.spec_hash)]

    @property
    def n_sections(self):
        return len(self.specs) if self.specs else 1

    @property
    def peak_index(self):
        return int(np.argmax(self.load_kN))

    @property
    def peak_kN(self):
        return float(self.load_kN[self.peak_index])

    @property
    def displacement_at_peak_mm(self):
        return float(self.displacement_mm[self.peak_index])

    def post_peak_fractions(self):
        i = self.peak_index
        return self.load_kN[i + 1:] / self.peak_kN

    def phase_content(self):
        """Area fractions of mortar, aggregate, RAP, void of the DEM specimen (residual plots)."""
        if self.spec is None:
            return {}
        secs = [sp for sp, _, _ in self.sections()]  # a stack: over all its sections
        a = np.concatenate([np.asarray(sp.r_mm, float) ** 2 for sp in secs])
        ph = np.concatenate([np.asarray(sp.phase) for sp in secs])
        tot = a[(ph >= 1) & (ph <= 4)].sum()
        names = {1: "mortar_fraction", 2: "aggregate_fraction", 3: "rap_fraction", 4: "void_fraction"}
        return {n: float(a[ph == p].sum() / tot) if tot > 0 else 0.0 for p, n in names.items()}


@dataclass
class Dataset:
    """The measured specimens of one diagnosis, with their condition columns."""

    test: str
    specimens: list
    condition_names: list
    files: list = field(default_factory=list)

    @property
    def where(self):
        return ", ".join(map(str, self.files))

    def groups(self):
        """{condition key: [indices]}: replicates are specimens with equal condition values."""
        out = {}
        for k, ms in enumerate(self.specimens):
            key = tuple((c, _round(ms.conditions.get(c, math.nan))) for c in self.condition_names)
            out.setdefault(key, []).append(k)
        return out

    def condition_values(self, col):
        return np.array([ms.conditions.get(col, math.nan) for ms in self.specimens], float)

    def varying(self, col):
        v = self.condition_values(col)
        v = v[np.isfinite(v)]
        return v.size >= 2 and float(v.max() - v.min()) > 1e-12 * max(1.0, abs(float(v.max())))

    def has_phase(self, phase):
        return any(sp is not None and np.any(np.asarray(sp.phase) == phase)
                   for ms in self.specimens for sp, _, _ in ms.sections())


def set_sections(ms, specs, paths, where=""):
    """Give a measured specimen its DEM section(s): one (``ms.spec``) or a stack of N through its thickness
    (``ms.specs`` …; ``ms.spec`` is then the first, ``ms.spec_hash`` the stack's own hash of its sections' hashes).
    A stack's sections must share one diameter (one lab↔DEM similarity); refused otherwise, naming ``where``."""
    specs, paths = list(specs), [str(p) for p in paths]
    if not specs:
        raise InputError(f"specimen {ms.specimen} has no DEM section", path=where or ms.source, field="specimen",
                         fix="give at least one section .npz for it")
    hashes = [specimen_hash(sp) for sp in specs]
    ms.spec, ms.spec_path = specs[0], paths[0]
    if len(specs) == 1:
        ms.specs, ms.spec_paths, ms.spec_hashes = [], [], []
        ms.spec_hash = hashes[0]
        return ms
    dia = [float(sp.diameter_mm) for sp in specs]
    bad = [k for k, d in enumerate(dia) if abs(d - dia[0]) > 1e-6 * max(1.0, dia[0])]
    if bad:
        k = bad[0]
        raise InputError(f"specimen {ms.specimen}: its sections differ in diameter ({paths[0]}: {dia[0]:g} mm, "
                         f"{paths[k]}: {dia[k]:g} mm)", path=where or paths[k], field="diameter_mm",
                         fix="stack only sections of one diameter (one lab-to-section similarity per specimen)")
    thk = [float(getattr(sp, "thickness_mm", math.nan)) for sp in specs]
    bad = [k for k, t in enumerate(thk) if not (abs(t - thk[0]) <= 1e-6 * max(1.0, abs(thk[0])))]
    if bad and "thickness_mm" not in (getattr(ms, "test", None) or {}):  # the curves' column sets every section's
        k = bad[0]
        raise InputError(f"specimen {ms.specimen}: its sections differ in thickness ({paths[0]}: {thk[0]:g} mm, "
                         f"{paths[k]}: {thk[k]:g} mm)", path=where or paths[k], field="thickness_mm",
                         fix="stack sections of one thickness, or give the curves a thickness_mm column (it then sets "
                             "every section's)")
    ms.specs, ms.spec_paths, ms.spec_hashes = specs, paths, hashes
    ms.spec_hash = "stack-" + hashlib.sha256("|".join(hashes).encode()).hexdigest()[:24]
    return ms


#: how a stack's curve treats a section past the end of its run: its last load is held (as :func:`sim_at` holds a
#: single run's), the upper bound; ``"zero"`` would be the lower bound. With :func:`stack_stop_fraction` every
#: section has fallen below (the single run's stop fraction / N) of its own peak when it stops, so the stack is below
#: the single run's stop fraction of its own peak once every section has stopped (the stack's peak is at least the
#: largest section peak / N). That bounds the stack's end, not its readings: a section that stops early is held
#: while another still rises, and the peak or a post-peak crossing can then be read on a held load (the review's
#: toy case: section A peaks at 10 kN at 1 mm and stops at 2.9 kN, B peaks at 12 kN at 3 mm; hold: 7.45 kN at 3 mm,
#: zero: 7.00 kN at 1 mm). Every stacked result therefore carries the bracket (``stack.held_from_mm``, the zero
#: fill's peak and displacement at peak, ``stack.hold_minus_zero_max_pct``), and :func:`stack_hold_flags` says
#: which readings lie where a held load decides them
STACK_FILL = "hold"


def stack_stop_fraction(stop_fraction, n):
    """A stack's section runs go on to ``stop_fraction / n`` of their own peak (see :data:`STACK_FILL`); ``n`` = 1:
    the single run's ``stop_fraction`` unchanged."""
    return stop_fraction if n <= 1 else round(float(stop_fraction) / n, 4)


def stack_results(results, fill=STACK_FILL):
    """One specimen's result from its sections' run results (a stack through its thickness: under one plate travel
    the sections' loads add, :func:`dem2d.idealct.parallel_slices`, the mean load per section): the curve, its peak
    and displacement at peak re-derived from the combined curve; refused when any section's run was refused (the
    reason names it). One section: its own result, unchanged."""
    results = list(results)
    if len(results) == 1:
        return results[0]
    bad = [(k, r) for k, r in enumerate(results) if r.get("status") != "ok"]
    if bad:
        k, r = bad[0]
        return {"status": "refused", "reason": f"section {k + 1} of {len(results)} of the stack: {r.get('reason', '')}",
                "sections_refused": [k + 1 for k, _ in bad]}
    from dem2d.idealct import parallel_slices

    curves = [(r["displacement_mm"], r["load_kN"]) for r in results]
    d, f = parallel_slices(curves, fill=fill)
    other = "zero" if fill == "hold" else "hold"
    d0, f0 = parallel_slices(curves, fill=other)  # the same grid (the union of the inputs' displacements)
    i, i0 = int(np.argmax(f)), int(np.argmax(f0))
    ends = [float(c[0][-1]) for c in curves]
    early = [e for e in ends if e < float(d[-1]) * (1 - 1e-12)]
    out = {"status": "ok", "displacement_mm": d.tolist(), "load_kN": f.tolist(), "peak_load_kN": float(f[i]),
           "displacement_at_peak_mm": float(d[i]),
           "stop_reason": f"stack of {len(results)} sections (fill {fill}): " + "; ".join(
               str(r.get("stop_reason", "")) for r in results),
           "stack": {"n": len(results), "fill": fill,
                     # where a section's run ended while another went on: beyond it the stack's load is bracketed
                     # by the two fills, not known (STACK_FILL)
                     "held_from_mm": float(min(early)) if early else None,
                     f"{other}_fill": {"peak_load_kN": float(f0[i0]), "displacement_at_peak_mm": float(d0[i0])},
                     "hold_minus_zero_max_pct": float(100.0 * np.max(np.abs(f - f0)) / f[i]) if f[i] > 0 else 0.0,
                     "sections": [{k: r.get(k) for k in ("peak_load_kN", "displacement_at_peak_mm", "stop_reason",
                                                         "steps", "n_disks", "broken_bonds", "energy_closure_pct",
                                                         "scaling", "its_MPa")}
                                  for r in results]}}
    for k in ("steps", "n_disks", "broken_bonds", "wall_s", "cpu_s"):
        if all(isinstance(r.get(k), (int, float)) for r in results):
            out[k] = sum(r[k] for r in results)
    if all(isinstance(r.get("energy_closure_pct"), (int, float)) for r in results):
        # the worst section's closure, its sign kept (each section's own in stack.sections)
        out["energy_closure_pct"] = float(max((r["energy_closure_pct"] for r in results), key=abs))
    if "scaling" in results[0]:
        out["scaling"] = results[0]["scaling"]  # the first section's; every section's own in stack.sections
    return out


def combine_sections(results, counts):
    """Section run results, specimen after specimen (``counts``: each specimen's number of sections) → one result
    per specimen (:func:`stack_results`; a single section's own result). Refuses a count that does not add up."""
    results = list(results)
    out, a = [], 0
    for n in counts:
        out.append(stack_results(results[a:a + n]))
        a += n
    if a != len(results):
        raise ValueError(f"combine_sections: {len(results)} results for {a} section runs")
    return out


def stack_hold_flags(result, last_measured_mm=None):
    """Which readings of a stacked result lie where a held section load decides them (beyond
    ``stack.held_from_mm``): ``peak`` (the displacement at peak) and ``last_point`` (the last measured
    displacement, ``last_measured_mm``, in the result's frame). {} for a single run or a stack with no early end."""
    st = (result or {}).get("stack") or {}
    h = st.get("held_from_mm")
    if h is None:
        return {}
    out = {"peak": bool(result["displacement_at_peak_mm"] > h)}
    if last_measured_mm is not None:
        out["last_point"] = bool(float(last_measured_mm) > h)
    return out


def _round(v, sig=4):
    if not np.isfinite(v) or v == 0:
        return v
    return round(float(v), sig - 1 - int(math.floor(math.log10(abs(v)))))


# ---------------------------------------------------------------------------------------------------- reading
def read_itt_curves(paths, specimens_dir=None, *, specimens=None, test="itt", rate_mm_min=None, sections=None,
                    attach=True):
    """Read ITT curve CSVs (the contract's schema: ``specimen``, ``displacement_mm``, ``load_kN`` and condition
    columns; ``test`` = itt when present; dense curves or sparse points, a text ``point`` label allowed) into a
    :class:`Dataset`. The CSV is read by the project's one measurement reader
    (:func:`asphalt_dem.measurements.load`), which refuses displacements that go backwards, negative loads, a
    condition that changes along a curve.

    The DEM specimen of each measured one: ``specimens_dir`` (``DIR/SPECIMEN.npz``), ``specimens`` (a dict
    {specimen id: Specimen}, API use) or ``sections`` (a :class:`diagnose.dem.sections.Sections`: synthetic
    sections from a gradation, assigned per condition). ``rate_mm_min``: the lab plate speed of the
    specimens whose file gives none (:func:`rate_rule`). Every refusal is one :class:`InputError` naming file,
    specimen, field and fix; a specimen without its .npz and a load column evidently in N are refused here.
    ``attach=False``: the measured curves only (no DEM specimens; the checks that need none).
    """
    from asphalt_dem.measurements import load

    if isinstance(paths, (str, Path)):
        paths = [paths]
    paths = [Path(p) for p in paths]
    if not paths:
        raise InputError("no curve file given", field="CURVES.csv", fix="give the measured ITT curve CSV")
    if test != "itt":
        raise InputError(f"no reader for virtual test '{test}'", field="--dem", fix="use --dem itt")
    if rate_mm_min is not None and not (math.isfinite(rate_mm_min) and rate_mm_min > 0):
        raise InputError(f"{rate_mm_min:g} mm/min is not a plate speed", field="--rate-mm-min",
                         fix="give the lab's plate speed in mm/min > 0 (IDEAL-CT: 50)")
    m = load(paths)
    if not m.itt:
        raise InputError(f"no {test} rows", path=", ".join(map(str, paths)), field="test",
                         fix=f"give rows with test = {test} (or no test column) and specimen,displacement_mm,load_kN")
    cond_names = []
    for c in m.itt:
        cond_names.extend(k for k in c.conditions if k not in cond_names)
    out = []
    for c in m.itt:
        geo = dict(c.test)
        rate_src = "column rate_mm_min"
        if "rate_mm_min" not in geo:
            geo["rate_mm_min"], rate_src = ((float(rate_mm_min), "--rate-mm-min") if rate_mm_min is not None
                                            else (DEFAULT_RATE_MM_MIN, "default"))
        out.append(MeasuredSpecimen(c.specimen, c.displacement_mm, c.load_kN,
                                    {k: c.conditions.get(k, math.nan) for k in cond_names}, geo, c.source,
                                    list(c.rows), rate_source=rate_src))
    ds = Dataset(test, out, cond_names, paths)
    if sections is not None:
        if specimens_dir is not None or specimens is not None:
            raise InputError("two sources of DEM specimens", field="--synth-gradation",
                             fix="give either --specimens DIR or --synth-gradation FILE[:COLUMN], not both")
        if attach:
            _check_units(ds, sections.size_mm)  # before any section is written
            sections.attach(ds)
    elif attach:
        _attach_specimens(ds, specimens_dir, specimens)
    if attach:
        _check_units(ds)
    return ds


def rate_rule(ds):
    """The plate speed of every specimen and where it came from (the rule: the file's per-specimen
    ``rate_mm_min`` wins, else the command's ``--rate-mm-min``, else :data:`DEFAULT_RATE_MM_MIN`)."""
    return {"rule": f"per-specimen column rate_mm_min, else --rate-mm-min, else {DEFAULT_RATE_MM_MIN:g} mm/min "
                    "(IDEAL-CT, ASTM D8225)",
            "by_specimen": {ms.specimen: {"rate_mm_min": float(ms.test["rate_mm_min"]),
                                          "from": ms.rate_source}
                            for ms in ds.specimens}}


def scaling_rule(ds):
    """The quasi-static time scaling of the diagnosis' runs, per specimen (the output JSON's
    ``inputs.quasi_static``; each run's own factors are in its result's ``scaling``)."""
    return {"rule": f"steps per 1 % plate travel = max({STEPS_MIN}, {STEPS_PER_DISK_ACROSS} x disks across the "
                    "diameter) (dem2d's single-run rule: max(20000, 500 x disks across)); plates time_scale x faster "
                    "than the lab, every viscosity / time_scale (Deborah numbers kept); each run's factors in its "
                    "result's scaling; bench/itt_scaling.py shows peak load, displacement at peak and pre-peak load "
                    "insensitive to it",
            # a stack: one value per section (each section has its own disks across, so its own steps)
            "steps_per_1pct_diameter_travel": {
                ms.specimen: (steps_to_reference(ms.spec) if getattr(ms, "n_sections", 1) == 1
                              else [steps_to_reference(sp) for sp, _, _ in ms.sections()])
                for ms in ds.specimens if ms.spec is not None}}


def _attach_specimens(ds, specimens_dir, specimens):
    from asphalt_dem.specimen_io import load_specimen

    for ms in ds.specimens:
        if specimens is not None and ms.specimen in specimens:
            given = specimens[ms.specimen]  # a Specimen, or a list of them: a stack through the thickness
            stack = list(given) if isinstance(given, (list, tuple)) else [given]
            set_sections(ms, stack, [f"<{ms.specimen}>"] if len(stack) == 1 else
                         [f"<{ms.specimen}:{k + 1}>" for k in range(len(stack))])
        elif specimens_dir is not None:
            p = Path(specimens_dir) / f"{ms.specimen}.npz"
            folder = Path(specimens_dir) / ms.specimen
            if p.exists() and folder.is_dir():
                raise InputError(f"specimen {ms.specimen} has both {p} and a folder of sections {folder}",
                                 path=str(folder), field=f"row {ms.rows[0]}, column specimen",
                                 fix="keep one: SPECIMEN.npz (one section) or SPECIMEN/*.npz (a stack through "
                                     "its thickness)")
            if folder.is_dir():
                files = sorted(folder.glob("*.npz"))
                if not files:
                    raise InputError(f"specimen {ms.specimen}: the folder {folder} holds no section .npz",
                                     path=str(folder), field=f"row {ms.rows[0]}, column specimen",
                                     fix=f"write its sections into {folder}/ with 'asphalt-dem specimen' (one .npz "
                                         f"per section through the thickness), or give {p} instead")
                set_sections(ms, [load_specimen(f) for f in files], files, where=str(folder))
                continue
            if not p.exists():
                raise InputError(f"specimen {ms.specimen} has no DEM specimen {p}", path=ms.source,
                                 field=f"row {ms.rows[0]}, column specimen",
                                 fix=f"write {p} with 'asphalt-dem specimen' (named by the specimen id), or a "
                                     f"folder {folder}/ of section .npz files (a stack), or point --specimens "
                                     "at the folder that holds it")
            set_sections(ms, [load_specimen(p)], [p])
        else:
            raise InputError(f"specimen {ms.specimen} has no DEM specimen", path=ms.source, field="--specimens",
                             fix="give --specimens DIR with DIR/SPECIMEN.npz (or DIR/SPECIMEN/*.npz, a stack of "
                                 "sections) for every measured specimen")


def steps_to_reference(spec):
    """The diagnosis' steps per 1 % plate travel for a DEM specimen (:data:`STEPS_PER_DISK_ACROSS`)."""
    ph = np.asarray(spec.phase)
    r = np.asarray(spec.r_mm, float)[(ph >= 1) & (ph <= 3)]
    n_across = float(spec.diameter_mm) / (2.0 * float(np.median(r))) if r.size else 0.0
    return int(max(STEPS_MIN, round(STEPS_PER_DISK_ACROSS * n_across)))


def geometry(ms, dem_diameter_mm=None):
    """(L, diameter_lab_mm, thickness_mm, rate_lab_mm_min): the lab ↔ DEM similarity of one specimen (the
    DEM diameter: its specimen's, or ``dem_diameter_mm`` before it has one)."""
    d_dem = float(ms.spec.diameter_mm if ms.spec is not None else dem_diameter_mm)
    d_lab = float(ms.test.get("diameter_mm", d_dem))
    # (no DEM specimen yet: only the N-vs-kN check runs, and a section is 62 mm thick unless the file says)
    t = float(ms.test.get("thickness_mm", ms.spec.thickness_mm if ms.spec is not None else 62.0))
    rate = float(ms.test.get("rate_mm_min", DEFAULT_RATE_MM_MIN))
    return d_lab / d_dem, d_lab, t, rate


def _check_units(ds, dem_diameter_mm=None):
    """A load column evidently in N: the peak is ~1000× what the lab's geometry can carry.

    The ITS = 2P/(π D t) of asphalt at room temperature is 0.1–10 MPa; a peak whose ITS comes out above
    200 MPa is a load in N, not kN (the same figure in kN would be 0.2 MPa, an ordinary value).
    """
    for ms in ds.specimens:
        _, d_lab, t, _ = geometry(ms, dem_diameter_mm)
        its = 2.0 * ms.peak_kN * 1e3 / (math.pi * d_lab * 1e-3 * t * 1e-3) / 1e6
        if its > 200.0:
            k = ms.peak_index
            raise InputError(f"specimen {ms.specimen}: peak load {ms.peak_kN:g} kN on a {d_lab:g} × {t:g} mm "
                             f"specimen is an ITS of {its:.3g} MPa — the load column is evidently in N",
                             path=ms.source, field=f"row {ms.rows[k]}, column load_kN",
                             fix="divide the loads by 1000 (the column is load_kN)")


# ---------------------------------------------------------------------------------------------------- the ITT
class VirtualTest:
    """The interface every virtual test implements (see the module docstring)."""

    name = ""
    #: names of the error measures (contract keys), the first being the headline one
    measures = ()

    def read(self, paths, specimens_dir=None, **kw):  # pragma: no cover - interface
        raise NotImplementedError

    def settings(self, ms):  # pragma: no cover - interface
        raise NotImplementedError

    def simulate(self, spec, params, settings):  # pragma: no cover - interface
        raise NotImplementedError

    def residuals(self, ms, result, scales):  # pragma: no cover - interface
        raise NotImplementedError

    def errors(self, ds, results):  # pragma: no cover - interface
        raise NotImplementedError

    def noise(self, ds):  # pragma: no cover - interface
        raise NotImplementedError


def _simulate_itt(spec, params, settings):
    """One ITT run (a Dask task): the curve mapped to the lab's size, peak, displacement at peak."""
    import copy
    import time

    from dem2d.itt import IttRun

    s = copy.copy(spec)
    s.thickness_mm = float(settings["thickness_mm"])
    t0 = time.perf_counter()
    run = IttRun(s, params, rate_mm_min=settings["rate_dem_mm_min"], stop_fraction=settings["stop_fraction"],
                 max_travel_fraction=settings["max_travel_fraction"], threads=1, source=settings.get("source", "specimen"),
                 **settings.get("itt_options", {}))
    while not run.done:
        run.advance(5)
    d, f = run.curve()
    L = settings["scale"]
    summ = run.summary()
    return {"displacement_mm": (d * L).tolist(), "load_kN": (f * L).tolist(),
            "peak_load_kN": float(summ["peak_load_kN"] * L), "displacement_at_peak_mm":
            float(summ["displacement_at_peak_mm"] * L), "its_MPa": float(summ["its_MPa"]),
            "stop_reason": run.stop_reason, "steps": int(summ["steps"]), "n_disks": int(summ["n_disks"]),
            "broken_bonds": int(summ["broken_bonds"]["total"]), "wall_s": time.perf_counter() - t0,
            "energy_closure_pct": float(summ["energy"]["closure_pct"]),
            # the quasi-static scaling this run used (explicit, reported: docs/diagnose_dem.md "Speed")
            "scaling": {k: summ["scaling"][k] for k in ("steps_per_1pct_diameter_travel", "time_scale",
                                                        "viscosity_factor", "mass_scale", "dt_s")}}


def sim_at(result, d_mm):
    """The simulated load at the measured displacements ``d_mm``; beyond the run's end the last load is held
    (a run stops once its load fell below the lowest measured post-peak fraction, so this is a lower bound
    of the gap at later points)."""
    sd = np.asarray(result["displacement_mm"], float)
    sf = np.asarray(result["load_kN"], float)
    return np.interp(d_mm, sd, sf, left=0.0, right=sf[-1])


def _crossing(d, f, j, lvl):
    """Displacement where the polyline (d, f) crosses the load ``lvl`` between points j − 1 and j (linear)."""
    a = j - 1
    t = (f[a] - lvl) / (f[a] - f[j]) if f[a] != f[j] else 1.0
    return d[a] + t * (d[j] - d[a])


def post_peak_displacements(d_mm, f_kN, fractions):
    """Displacement where a curve, after its peak, first falls to each fraction of its peak (linear between
    points); a curve that never falls that far within its run gives its last displacement (a lower bound)."""
    d = np.asarray(d_mm, float)
    f = np.asarray(f_kN, float)
    i = int(np.argmax(f))
    pk = f[i]
    out = np.empty(len(fractions))
    for k, phi in enumerate(np.asarray(fractions, float)):
        lvl = phi * pk
        below = np.flatnonzero(f[i:] <= lvl)
        if below.size == 0:
            out[k] = d[-1]
            continue
        out[k] = _crossing(d, f, i + int(below[0]), lvl)
    return out


#: the pre-peak rise is read horizontally at these fractions of the measured peak load (see ``rise_levels``)
RISE_FRACTIONS = (0.2, 0.3, 0.4, 0.5, 0.6, 0.7)
#: … when the measured curve has at least this many points between its origin and its peak (a dense curve); a
#: sparse curve (origin, peak, post-peak points) has no pre-peak component
RISE_MIN_POINTS = 3


def rise_levels(ms):
    """The load levels (kN) at which a measured curve's rise is read: ``RISE_FRACTIONS`` × its peak, or none
    when the curve has fewer than ``RISE_MIN_POINTS`` points before its peak."""
    i = ms.peak_index
    d, f = ms.displacement_mm, ms.load_kN
    n_pre = int(np.count_nonzero((d > 0) & (np.arange(len(d)) < i)))
    if n_pre < RISE_MIN_POINTS:
        return np.zeros(0)
    lv = ms.peak_kN * np.asarray(RISE_FRACTIONS, float)
    # a level the curve already holds at zero displacement (a seating load in the file) has no crossing to read
    f0 = float(np.max(f[d <= 0])) if np.any(d <= 0) else 0.0
    return lv[lv > f0]


def rise_displacements(d_mm, f_kN, levels_kN):
    """Displacement where a curve first reaches each load level (linear between points), on its way to its
    peak. A first crossing is unmoved by a drop after it (a first crack before the peak, after which the
    curve climbs again), where a load read at a fixed displacement jumps with it. A curve whose peak stays
    below a level gives its secant extrapolated to the level (d_peak × level / peak): continuous in the
    parameters, and larger than any displacement the curve reaches."""
    d = np.asarray(d_mm, float)
    f = np.asarray(f_kN, float)
    f = np.where(np.isfinite(f), f, -np.inf)
    out = np.empty(len(levels_kN))
    i = int(np.argmax(f)) if f.size else 0
    pk = f[i] if f.size else 0.0
    if not pk > 0 or not np.all(np.isfinite(d)):  # a run that never loads: finite, past any travel it made
        out[:] = 10.0 * max(float(np.nanmax(np.abs(d))) if d.size else 0.0, 1e-9)
        return out
    for k, lvl in enumerate(np.asarray(levels_kN, float)):
        if lvl > pk:
            out[k] = d[i] * lvl / pk
            continue
        j = int(np.flatnonzero(f[: i + 1] >= lvl)[0])
        out[k] = d[0] if j == 0 else _crossing(d, f, j, lvl)
    return out


class ITT(VirtualTest):
    """The indirect tensile test against measured load–displacement curves (dense or sparse points)."""

    name = "itt"
    measures = ("peak_load_pct", "curve_pct")
    components = ("pre_peak", "peak_load", "displacement_at_peak", "post_peak")
    base = ("stiffness", "strength")
    jittery = True
    calibration_method = "surface"
    what = "curves"

    @property
    def min_scale(self):
        return MIN_SCALE

    def __init__(self, itt_options=None):
        self.itt_options = dict(itt_options or {})

    def read(self, paths, specimens_dir=None, **kw):
        """:func:`read_itt_curves` of this test's rows."""
        return read_itt_curves(paths, specimens_dir, test=self.name, **kw)

    def settings(self, ms):
        L, d_lab, t, rate = geometry(ms)
        post = ms.post_peak_fractions()
        stop = max(0.2, float(post.min()) - FRACTION_MARGIN) if post.size else 0.85
        d_last = float(ms.displacement_mm.max())
        # at least twice the measured peak's travel, so a too-soft model still shows its peak
        travel = max(TRAVEL_MARGIN * d_last, 2.0 * ms.displacement_at_peak_mm) / d_lab
        return {"test": "itt", "scale": L, "diameter_lab_mm": d_lab, "thickness_mm": t, "rate_lab_mm_min": rate,
                "rate_dem_mm_min": rate / L, "stop_fraction": round(stop, 4),
                "max_travel_fraction": round(travel, 6),
                "itt_options": {"steps_to_reference": steps_to_reference(ms.spec), **self.itt_options},
                "source": ms.spec_path}

    def section_settings(self, ms):
        """The settings of each of the specimen's section runs: one section, ``settings(ms)``; a stack of N, the
        same with each section's own steps per travel and path, run to :func:`stack_stop_fraction` of its own peak
        (so the combined curve reaches the measured post-peak points; :data:`STACK_FILL`)."""
        base = self.settings(ms)
        secs = ms.sections()
        if len(secs) == 1:
            return [base]
        out = []
        for sp, path, _ in secs:
            s = dict(base)
            s["stop_fraction"] = stack_stop_fraction(base["stop_fraction"], len(secs))
            s["itt_options"] = {**base["itt_options"], "steps_to_reference": steps_to_reference(sp),
                                **self.itt_options}
            if "source" in base and base["source"]:
                s["source"] = str(path)
            out.append(s)
        return out

    def simulate(self, spec, params, settings):
        return _simulate_itt(spec, params, settings)

    def residual_parts(self, ms, result):
        """The residual components of one specimen (percent):

        * ``pre_peak``: the rise, read horizontally: at ``RISE_FRACTIONS`` of the measured peak load, the
          displacement where the simulated curve first reaches that load minus the measured one, % of the
          measured one (a compliance error: −100·ln of a stiffness ratio, to first order); dense curves only
          (``rise_levels``). A load read at fixed displacements, as it was, jumps wherever a first crack drops
          the load before the peak (a 0.1 % parameter change moved it by 17 % of the peak on 380-disk discs);
        * ``peak_load``: peak-load error, %; ``displacement_at_peak``: its displacement's error, %;
        * ``post_peak``: at each measured post-peak point (load fraction φ of the measured peak), the
          displacement where the simulated load first falls to φ × its own peak, minus the measured one,
          % of the measured displacement at peak. Post-peak errors are read horizontally: a brittle drop a
          few bonds earlier or later moves it a little, where a vertical (load) reading jumps.
        """
        d, f = ms.displacement_mm, ms.load_kN
        i = ms.peak_index
        pk, dpk = ms.peak_kN, ms.displacement_at_peak_mm
        lv = rise_levels(ms)
        d_meas = rise_displacements(d, f, lv)
        d_sim = rise_displacements(result["displacement_mm"], result["load_kN"], lv)
        out = {"pre_peak": 100.0 * (d_sim - d_meas) / d_meas,
               "peak_load": np.array([100.0 * (result["peak_load_kN"] - pk) / pk]),
               "displacement_at_peak": np.array([100.0 * (result["displacement_at_peak_mm"] - dpk) / dpk])}
        post = np.arange(len(d)) > i
        fr = f[post] / pk
        out["post_peak"] = 100.0 * (post_peak_displacements(result["displacement_mm"], result["load_kN"], fr)
                                    - d[post]) / dpk
        return out

    def residuals(self, ms, result, scales):
        """The noise-weighted residual vector of one specimen: each component / its replicate scale."""
        parts = self.residual_parts(ms, result)
        return np.concatenate([parts[c] / scales[c] for c in self.components])

    def specimen_errors(self, ms, result):
        parts = self.residual_parts(ms, result)
        p, dp = float(parts["peak_load"][0]), float(parts["displacement_at_peak"][0])
        d = ms.displacement_mm
        m = d > 0
        c = 100.0 * (sim_at(result, d[m]) - ms.load_kN[m]) / ms.peak_kN
        i = ms.peak_index
        post = d > ms.displacement_at_peak_mm
        sim_post = sim_at(result, d[post])
        return {"specimen": ms.specimen, "peak_load_error_pct": float(p),
                "displacement_at_peak_error_pct": float(dp), "curve_pct": float(np.sqrt(np.mean(c ** 2))),
                "post_peak_load_error_pct": (float(np.mean(np.abs(sim_post - ms.load_kN[post])) / ms.peak_kN * 100)
                                             if post.any() else None),
                "post_peak_displacement_error_pct": (float(np.mean(np.abs(parts["post_peak"]))) if post.any()
                                                     else None),
                "measured_peak_load_kN": ms.peak_kN, "simulated_peak_load_kN": float(result["peak_load_kN"]),
                "measured_displacement_at_peak_mm": float(d[i]),
                "simulated_displacement_at_peak_mm": float(result["displacement_at_peak_mm"]),
                "stop_reason": result.get("stop_reason", ""),
                # a stack: where its readings rest on a section's held last load (STACK_FILL)
                **({"stack_hold": {"held_from_mm": result["stack"].get("held_from_mm"),
                                   **stack_hold_flags(result, float(d[-1]))}} if result.get("stack") else {})}

    def errors(self, ds, results):
        """Contract error measures over the specimens: ``peak_load_pct`` = mean |sim − meas| / meas peak × 100,
        ``curve_pct`` = mean over specimens of the RMS load error at the measured displacements / measured peak
        × 100; also the mean |displacement-at-peak error| (%)."""
        per = [self.specimen_errors(ms, r) for ms, r in zip(ds.specimens, results)]
        return {"peak_load_pct": float(np.mean([abs(e["peak_load_error_pct"]) for e in per])),
                "curve_pct": float(np.mean([e["curve_pct"] for e in per])),
                "displacement_at_peak_pct": float(np.mean([abs(e["displacement_at_peak_error_pct"]) for e in per]))}, per

    def noise(self, ds):
        return itt_noise(ds)


@dataclass
class Noise:
    """Replicate scatter in the contract's measures and the residual scale of each component."""

    available: bool
    peak_load_pct: float = math.nan
    curve_pct: float = math.nan
    displacement_at_peak_pct: float = math.nan
    scales: dict = field(default_factory=dict)  # sd of each residual component (percent)
    dof: int = 0
    n_groups: int = 0
    n_specimens: int = 0
    note: str = ""
    jitter: dict = field(default_factory=dict)  # the runs' own jitter per component (percent), once probed
    replicate_scales: dict = field(default_factory=dict)
    ladder_scales: dict = field(default_factory=dict)  # the diagnosis' scales (the base's own residual RMS)
    jitter_fine: dict = field(default_factory=dict)  # the runs' jitter at tiny perturbations (the ladder's probe)

    def to_json(self):
        return {"available": self.available, "peak_load_pct": self.peak_load_pct, "curve_pct": self.curve_pct,
                "displacement_at_peak_pct": self.displacement_at_peak_pct,
                "residual_sd": self.scales, "replicate_sd": self.replicate_scales or self.scales,
                "run_jitter_sd": self.jitter, "run_jitter_fine_sd": self.jitter_fine, "ladder_sd": self.ladder_scales, "dof": self.dof, "n_groups": self.n_groups,
                "n_specimens": self.n_specimens, "note": self.note}


#: residual scales used when there are no replicates (percent): then acceptance is by BIC alone
DEFAULT_SCALES = {"pre_peak": 5.0, "peak_load": 3.0, "displacement_at_peak": 5.0, "post_peak": 10.0}
#: floors of the replicate scales (percent): replicates that agree better than this do not make the fit
#: chase the runs' own resolution (a chunk of plate travel, a single bond)
MIN_SCALE = {"pre_peak": 1.0, "peak_load": 0.5, "displacement_at_peak": 1.0, "post_peak": 1.0}


def itt_noise(ds):
    """Replicate scatter of ITT curves: within each condition group (≥ 2 specimens), every specimen against the
    others' mean — peak load, displacement at peak, the displacement where the others first reach its own rise
    levels (``rise_levels``), the
    displacement where the others fall to its own post-peak load fractions — scaled by sqrt((n−1)/n) to the
    scatter about a mean of n (as a *perfect* model would show it).

    ``peak_load_pct``, ``curve_pct`` (the contract's measures, what a perfect model would score) and the SD
    of each residual component (the weights of the fit) are returned in a :class:`Noise`.
    """
    comp = {"pre_peak": [], "peak_load": [], "displacement_at_peak": [], "post_peak": []}
    e_pk, e_dp, curve_rms = [], [], []
    ng = 0
    for key, idx in ds.groups().items():
        if len(idx) < 2:
            continue
        ng += 1
        n = len(idx)
        c = math.sqrt((n - 1) / n)
        for k in idx:
            ms = ds.specimens[k]
            others = [ds.specimens[o] for o in idx if o != k]
            pk_o = float(np.mean([o.peak_kN for o in others]))
            dp_o = float(np.mean([o.displacement_at_peak_mm for o in others]))
            d, f = ms.displacement_mm, ms.load_kN
            i = ms.peak_index
            e_pk.append(100.0 * (pk_o - ms.peak_kN) / ms.peak_kN * c)
            e_dp.append(100.0 * (dp_o - ms.displacement_at_peak_mm) / ms.displacement_at_peak_mm * c)
            m = d > 0
            loads = np.mean([np.interp(d[m], o.displacement_mm, o.load_kN, right=o.load_kN[-1]) for o in others],
                            axis=0)
            r = 100.0 * (loads - f[m]) / ms.peak_kN * c
            curve_rms.append(float(np.sqrt(np.mean(r ** 2))))
            lv = rise_levels(ms)
            if lv.size:
                d_own = rise_displacements(d, f, lv)
                d_oth = np.mean([rise_displacements(o.displacement_mm, o.load_kN, lv) for o in others], axis=0)
                comp["pre_peak"].extend((100.0 * (d_oth - d_own) / d_own * c).tolist())
            post = np.arange(len(d)) > i
            if post.any():
                fr = f[post] / ms.peak_kN
                dd = np.mean([post_peak_displacements(o.displacement_mm, o.load_kN, fr) for o in others], axis=0)
                comp["post_peak"].extend((100.0 * (dd - d[post]) / ms.displacement_at_peak_mm * c).tolist())
            comp["peak_load"].append(e_pk[-1])
            comp["displacement_at_peak"].append(e_dp[-1])
    if ng == 0:
        return Noise(False, scales=dict(DEFAULT_SCALES), note="no replicate specimens (equal conditions): no noise "
                     "floor; residuals weighted by default scales and acceptance by BIC alone")
    sd = {}
    for k, v in comp.items():
        v = np.asarray(v, float)
        sd[k] = max(float(np.sqrt(np.mean(v ** 2))), MIN_SCALE[k]) if v.size else DEFAULT_SCALES[k]
    n_sp = sum(len(i) for i in ds.groups().values() if len(i) >= 2)
    dof = max(sum(len(v) for v in comp.values()) - 4 * ng, 1)
    return Noise(True, float(np.mean(np.abs(e_pk))), float(np.mean(curve_rms)), float(np.mean(np.abs(e_dp))),
                 sd, dof, ng, n_sp)


TESTS = {"itt": ITT}
# the virtual DSR (diagnose/dem/dsr.py) on the same protocol, registered here so that TESTS names every test
# (when diagnose.dem.dsr is imported first, this module runs inside its import and it registers itself at its end)
try:
    from .dsr import DSR  # noqa: E402
except ImportError:  # pragma: no cover - dsr.py is being imported first
    pass
else:
    TESTS["dsr"] = DSR
# the virtual dynamic-modulus test (diagnose/dem/dynmod.py), the same way
try:
    from .dynmod import DynMod  # noqa: E402
except ImportError:  # pragma: no cover - dynmod.py is being imported first
    pass
else:
    TESTS["dynmod"] = DynMod


def get_test(name, **kw):
    if name not in TESTS:
        raise InputError(f"unknown virtual test '{name}'", field="--dem", fix=f"choose one of {sorted(TESTS)}")
    return TESTS[name](**kw)
