"""The virtual dynamic-modulus test (``--dem dynmod``): dem3d's tension–compression test of a mixture prism
(:mod:`dem3d.dynmod`) held against measured |E*| sweeps, on the same protocol as the ITT and the virtual DSR
(:mod:`diagnose.dem.protocol`, the sweep tests' shared pieces in :mod:`diagnose.dem.sweep`).

* **Measured unit**: one *sweep* — the rows of one specimen (replicate id) at one temperature of the contract's
  measurement CSV (``test`` = dynmod, ``specimen``, ``temperature_C``, ``frequency_Hz``, ``E_star_MPa``,
  ``phase_deg``, condition columns). ``strain_pct`` is a per-point test column, not a condition (the DEM mixture is
  linear viscoelastic; every run at P.json's ``strain``, default 1e-4, the AASHTO T 342 / capsule-study range).
* **DEM specimen**: one lattice prism with aggregates drawn from P.json's gradation (:func:`dem3d.dynmod.build_prism`)
  shared by every sweep: ``--dynmod-size-mm X,Y,Z`` and ``--dynmod-element-mm`` (else P.json's ``size_mm`` /
  ``element_mm``, else 20 × 20 × 32 mm of 2.5 mm elements, 896 elements: ~0.5 s per frequency), ``--dynmod-seed``
  (the aggregates' placement); or ``--specimens DIR`` with ``DIR/SPECIMEN.npz`` (a saved dem3d prism,
  ``Specimen3D.save``) per replicate id.
* **Simulated points**: ``--dynmod-frequencies N`` (default 5) of each sweep's measured frequencies, spread evenly in
  log frequency (all of them when it has N or fewer).
* **Parameters**: the start is a dem3d dynmod P.json (the macroscopic tensile Burgers or ``kelvin:N`` mastic,
  ``Km_Pa`` …, and the conversion keys of :data:`dem3d.dynmod.CONVERSION`; or a dem3d preset name, default
  ``dynmod-example``), optionally WLF (``C1``, ``C2_K``, ``Tref_C``: each sweep then runs at its own temperature,
  every dashpot × aT). Effects edit its mastic (:func:`diagnose.dem.effects.scale_macro`); the base is ``stiffness``
  (every mastic spring and dashpot × s: the mastic's |E*| × s, its phase kept; the mixture's |E*| rises by a little
  less, its elastic aggregates unchanged) and ``viscosity`` (every mastic dashpot × v: the mixture's whole response
  at ω becomes its response at v·ω — the aggregates are elastic, so every relaxation time of the mixture is a
  mastic's).
* **Residuals, errors, noise**: the sweep tests' (``E_star``: 100·ln(|E*|sim/|E*|meas), ``phase``: δsim − δmeas;
  ``G_star_pct`` = the contract's mean |sim − meas|/meas × 100 on |E*|, also written ``E_star_pct``, and
  ``phase_deg``).
* **Bad input**: an |E*| above the start's aggregate modulus (a mixture cannot be stiffer than its stone: the
  column is in kPa or Pa), or a file whose largest |E*| is below 50 MPa (in GPa), is refused before any run.

A dynmod run is deterministic and smooth in its parameters (linear viscoelastic contacts, no bond breaks): no jitter
probe, Levenberg–Marquardt calibration from a matched start (secant steps on the mean log |E*|: |E*| ∝ s^k, k ≈ 0.9).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from asphalt_dem.errors import InputError

from .dsr import specimen3d_hash
from .protocol import TESTS
from .sweep import (MeasuredSweep, SweepDataset, SweepTest, check_temperatures, make_sweep_set,
                    placeholder_sweeps, read_sweeps)

#: columns of a dynmod row that are test settings per point, not conditions
DYNMOD_TEST_COLUMNS = ("strain_pct",)
#: the DEM prism by default (x, y, z mm; loaded along z) and its lattice element (mm)
DEFAULT_SIZE_MM = (20.0, 20.0, 32.0)
DEFAULT_ELEMENT_MM = 2.5
#: simulated frequencies per sweep by default
DEFAULT_N_FREQUENCIES = 5
#: residual scales without replicates (100·ln units ≈ %, degrees), and their floors
DEFAULT_SCALES = {"E_star": 3.0, "phase": 1.0}
MIN_SCALE = {"E_star": 0.3, "phase": 0.05}
#: the drive (dem3d.dynmod.run's defaults): loading at ω/ω1 = 0.2 of the first axial mode, 3 cycles
OMEGA_RATIO = 0.2
N_CYCLES = 3
#: a file whose largest |E*| is below this (MPa) is in GPa: a mixture's stiffest point (its highest frequency, lowest
#: temperature) is hundreds of MPa even at 54 °C, while in GPa no mixture reaches 50 (40 GPa is a cold, fast extreme)
MIN_PLAUSIBLE_MPA = 50.0


@dataclass
class DynModSweep(MeasuredSweep):
    """One measured dynamic-modulus sweep (:class:`diagnose.dem.sweep.MeasuredSweep`): ``modulus`` is |E*| in MPa."""

    @property
    def E_star_MPa(self):
        return self.modulus


class DynModDataset(SweepDataset):
    """The measured |E*| sweeps of one diagnosis."""


def read_dynmod_sweeps(paths, specimens_dir=None, *, n_frequencies=DEFAULT_N_FREQUENCIES, temperature_C=None,
                       size_mm=None, element_mm=None, seed=0, params=None, attach=True, specimens=None):
    """Read measured |E*| sweeps (the contract's measurement CSV, rows ``test`` = dynmod) into a
    :class:`DynModDataset` of :class:`DynModSweep` (one per replicate id and temperature). ``temperature_C`` keeps
    the rows at that temperature only (±0.5 °C); without it, several temperatures need a WLF shift in the start
    ``params``. The DEM specimen: ``specimens_dir`` (DIR/REPLICATE.npz, saved dem3d prisms), ``specimens``
    {replicate id: Specimen3D}, else one prism of ``size_mm`` (x, y, z) and ``element_mm`` with aggregates placed
    by ``seed`` (:func:`build_prism`). Every refusal is one :class:`InputError` naming file, field and fix."""
    ds = read_sweeps(paths, "dynmod", n_frequencies=n_frequencies, temperature_C=temperature_C,
                     test_columns=DYNMOD_TEST_COLUMNS, frequencies_option="--dynmod-frequencies",
                     temperature_option="--dynmod-temperature-c", modulus_scale=1e-6, sweep_cls=DynModSweep,
                     dataset_cls=DynModDataset)
    check_units(ds, params)
    check_temperatures(ds, params, "--dynmod-temperature-c", "a WLF shift of the mastic: C1, C2_K, Tref_C")
    if attach:
        attach_specimens(ds, specimens_dir, specimens, size_mm, element_mm, seed, params)
    return ds


def _aggregate_E_MPa(params):
    from dem3d import dynmod as dm

    return (dm.conversion(params)["aggregate_E_Pa"] if params is not None else dm.AGG_E_PA) / 1e6


def check_units(ds, params=None):
    """|E*| evidently not in MPa: above the aggregate's modulus (a mixture is never stiffer than its stone: the
    column holds kPa or Pa), or every value below :data:`MIN_PLAUSIBLE_MPA` (GPa)."""
    E_agg = _aggregate_E_MPa(params)
    top = max(ds.specimens, key=lambda ms: float(np.max(ms.modulus)))
    k = int(np.argmax(top.modulus))
    vmax = float(top.modulus[k])
    if vmax > E_agg:
        unit, div = ("Pa", "1e6") if vmax > 1e3 * E_agg else ("kPa", "1000")
        raise InputError(f"specimen {top.replicate}: |E*| = {vmax:.4g} MPa is stiffer than the aggregate itself "
                         f"({E_agg:.4g} MPa, the start's aggregate_E_Pa) — the column is evidently in {unit}",
                         path=top.source, field=f"row {top.rows[k]}, column E_star_MPa",
                         fix=f"divide the column by {div} (E_star_MPa is in MPa: asphalt mixtures 10–40,000 MPa)")
    if vmax < MIN_PLAUSIBLE_MPA:
        raise InputError(f"the largest |E*| of the file is {vmax:.4g} MPa, below any asphalt mixture's stiffest "
                         f"point in a dynamic-modulus test ({MIN_PLAUSIBLE_MPA:g} MPa) — the column is evidently in GPa", path=top.source,
                         field=f"row {top.rows[k]}, column E_star_MPa",
                         fix="multiply the column by 1000 (E_star_MPa is in MPa: asphalt mixtures 10–40,000 MPa)")


def prism_geometry(params=None, size_mm=None, element_mm=None):
    """The prism (x, y, z mm) and element (mm): the options', else P.json's ``size_mm`` / ``element_mm``, else
    :data:`DEFAULT_SIZE_MM` / :data:`DEFAULT_ELEMENT_MM`; at least 3 elements across its smallest side."""
    params = params or {}
    src_size = "--dynmod-size-mm" if size_mm is not None else "size_mm"
    src_el = "--dynmod-element-mm" if element_mm is not None else "element_mm"
    size = size_mm if size_mm is not None else params.get("size_mm", DEFAULT_SIZE_MM)
    parts = str(size).split(",") if isinstance(size, str) else size
    try:
        size = tuple(float(x) for x in parts)
        assert len(size) == 3 and all(math.isfinite(v) and v > 0 for v in size)
    except (TypeError, ValueError, AssertionError):
        raise InputError(f"cannot read the prism size {size_mm if size_mm is not None else size!r}", field=src_size,
                         fix="give x,y,z in mm (loaded along z), e.g. 20,20,32") from None
    el = element_mm if element_mm is not None else params.get("element_mm", DEFAULT_ELEMENT_MM)
    try:
        el = float(el)
    except (TypeError, ValueError):
        el = math.nan
    if not (math.isfinite(el) and 0 < el <= min(size) / 3):
        raise InputError(f"element {el:g} mm must be positive and at most a third of the prism's smallest side "
                         f"({min(size):g} mm)", field=src_el, fix=f"e.g. {min(min(size) / 3, DEFAULT_ELEMENT_MM):g}")
    return size, el


def build_prism(params, size_mm=None, element_mm=None, seed=0):
    """The DEM prism of a diagnosis: :func:`dem3d.dynmod.build_prism` with P.json's aggregate fraction and gradation
    (:func:`dem3d.dynmod.conversion`, :func:`dem3d.dynmod.params_gradation`)."""
    from dem3d import dynmod as dm

    params = params or {}
    size, el = prism_geometry(params, size_mm, element_mm)
    conv = dm.conversion(params)
    return dm.build_prism(tuple(x * 1e-3 for x in size), el * 1e-3, conv["aggregate_fraction"],
                          dm.params_gradation(params), int(seed))


def attach_specimens(ds, specimens_dir=None, specimens=None, size_mm=None, element_mm=None, seed=0, params=None):
    """Each sweep's DEM prism: DIR/REPLICATE.npz, ``specimens`` {replicate: Specimen3D}, else one prism
    (:func:`build_prism`) shared by all."""
    from dem3d.specimen import Specimen3D

    shared = None
    for ms in ds.specimens:
        if specimens is not None and ms.replicate in specimens:
            ms.spec, ms.spec_path = specimens[ms.replicate], f"<{ms.replicate}>"
        elif specimens_dir is not None:
            p = Path(specimens_dir) / f"{ms.replicate}.npz"
            if not p.exists():
                raise InputError(f"specimen {ms.replicate} has no DEM specimen {p}", path=ms.source,
                                 field=f"row {ms.rows[0]}, column specimen",
                                 fix=f"write {p} (a dem3d prism, Specimen3D.save) named by the specimen id, or leave "
                                     "--specimens out to run every sweep on one prism of --dynmod-size-mm")
            ms.spec, ms.spec_path = Specimen3D.load(p), str(p)
            if not {"lz", "area"} <= set(ms.spec.size):
                raise InputError(f"{p} is not a dynamic-modulus prism (no loaded length and area)", path=p,
                                 field="size_lz", fix="save the prism of dem3d.dynmod.build_prism")
        else:
            if shared is None:
                size, el = prism_geometry(params, size_mm, element_mm)
                shared = build_prism(params, size, el, seed)
                shared_path = (f"<prism {size[0]:g} x {size[1]:g} x {size[2]:g} mm, {el:g} mm elements, "
                               f"aggregates seed {int(seed)}>")
            ms.spec, ms.spec_path = shared, shared_path
        ms.spec_hash = specimen3d_hash(ms.spec)


def _at_temperature(params, temperature_C):
    """The mastic at ``temperature_C``: every dashpot × aT of P.json's WLF shift (none: unchanged)."""
    if temperature_C is None or "C1" not in params:
        return params
    from rheology.isotherms import wlf

    from .effects import copy_params, scale_macro

    try:
        C1, C2, Tr = float(params["C1"]), float(params["C2_K"]), float(params.get("Tref_C", params.get("tref_C")))
    except (KeyError, TypeError, ValueError):
        raise InputError("a WLF shift needs C1, C2_K and Tref_C", field="C2_K",
                         fix="give all three (asphalt-dem fit --model burgers+tts writes them)") from None
    if not C2 + float(temperature_C) - Tr > 0:
        raise InputError(f"temperature {temperature_C:g} °C is below the WLF singularity", field="temperature_C",
                         fix="give sweeps above Tref − C2")
    p = copy_params(params)
    scale_macro(p, 1.0, 10.0 ** float(wlf(float(temperature_C), Tr, C1, C2)))
    return p


def _simulate_dynmod(spec, params, settings):
    """One virtual dynamic-modulus sweep (a Dask task): |E*| (MPa) and φ at the settings' frequencies."""
    from dem3d import dynmod as dm
    from rheology import contact as rc

    t0 = time.perf_counter()
    p = _at_temperature(params, settings.get("temperature_C"))
    conv = dm.conversion(p)
    gk = rc.gk_macro(p, "--params")
    test = dm.VirtualDynMod(spec, gk, strain=conv["strain"], omega_ratio=settings["omega_ratio"],
                            n_cycles=settings["n_cycles"], E_agg=conv["aggregate_E_Pa"], threads=1,
                            delta=conv["contact_delta"], alpha=conv["shear_ratio_mastic"],
                            alpha_agg=conv["shear_ratio_aggregate"])
    E, d, Em, dm_ = [], [], [], []
    for f in settings["frequencies_Hz"]:
        r = test.frequency(float(f))
        E.append(float(r["E"]) / 1e6)
        d.append(float(r["phi"]))
        Em.append(float(r["mastic_E"]) / 1e6)
        dm_.append(float(r["mastic_phi"]))
    return {"frequency_Hz": [float(f) for f in settings["frequencies_Hz"]], "E_star_MPa": E, "phase_deg": d,
            "mastic_E_star_MPa": Em, "mastic_phase_deg": dm_, "steps": int(test.steps_total),
            "n_particles": int(spec.n), "stop_reason": "sweep done", "wall_s": time.perf_counter() - t0}


class DynMod(SweepTest):
    """The virtual dynamic-modulus test against measured |E*| sweeps of a mixture (module docstring); residuals,
    errors, noise, the matched start and the report are the sweep tests' (:class:`diagnose.dem.sweep.SweepTest`)."""

    name = "dynmod"
    component = "E_star"
    modulus_key = "E_star_MPa"
    label = "|E*|"
    unit = "MPa"
    title = "virtual dynamic-modulus test"
    sweep_name = "dynamic-modulus"
    explains = "the calibrated mixture"
    loaded = "mixture"
    alias = "E_star_pct"
    default_scales = DEFAULT_SCALES
    min_scale = MIN_SCALE
    # |E*| ∝ s^k with k < 1 (elastic aggregates): secant steps on the mean log |E*|
    start_steps = 3

    def read(self, paths, specimens_dir=None, **kw):
        if kw.pop("sections", None) is not None:
            raise InputError("--synth-gradation synthesises ITT sections", field="--synth-gradation",
                             fix="leave it out with --dem dynmod (the sweeps run on one prism or --specimens)")
        kw.pop("rate_mm_min", None)
        return read_dynmod_sweeps(paths, specimens_dir, **kw)

    def load_start(self, params=None, preset=None):
        """The start: a dem3d dynmod P.json (a file, an ``asphalt-dem fit`` JSON, a dem3d preset name) or dict; its
        mastic, conversion keys and gradation are checked now, before any run."""
        from dem3d import dynmod as dm
        from dem3d.presets import expand, read_params, resolve
        from rheology import contact as rc

        if isinstance(params, dict):
            p = expand(dict(params))
        elif params is not None:
            p = read_params(params)
        else:
            p = resolve(preset or "dynmod-example")
        where = params if isinstance(params, (str, Path)) else "--params"
        rc.gk_macro(p, where)
        conv = dm.conversion(p, where)
        dm.params_gradation(p, where)
        if not 0 < conv["strain"] <= 5e-4:
            raise InputError(f"strain {conv['strain']:g} outside the linear range (0, 5e-4] of asphalt mixtures in "
                             "tension–compression", path=where, field="strain", fix="use 1e-4 (the default)")
        if not conv["aggregate_fraction"] < 0.6:
            raise InputError(f"aggregate fraction {conv['aggregate_fraction']:g} outside [0, 0.6)", path=where,
                             field="aggregate_fraction", fix="random sphere addition reaches about 0.5")
        return p

    def settings(self, ms):
        return {"test": "dynmod", "frequencies_Hz": [float(f) for f in ms.sim_frequencies],
                "temperature_C": float(ms.temperature_C), "omega_ratio": OMEGA_RATIO, "n_cycles": N_CYCLES,
                "source": ms.spec_path}

    def simulate(self, spec, params, settings):
        return _simulate_dynmod(spec, params, settings)

    def inputs_json(self, ds):
        """What the output JSON says about the inputs: sweeps, simulated frequencies, the DEM prism(s)."""
        from dem3d import specimen as sp

        out = self.inputs_sweeps(ds)
        for ms in ds.specimens:
            s = ms.spec
            free = np.asarray(s.group) == 0
            out["specimens"][ms.specimen].update({
                "prism_mm": [s.size["lx"] * 1e3, s.size["ly"] * 1e3, s.size["lz"] * 1e3],
                "element_mm": float(s.spacing) * 1e3,
                "n_aggregates": int(np.unique(s.grain[s.grain >= 0]).size) if s.grain is not None else 0,
                "aggregate_volume_fraction": float(np.mean(np.asarray(s.phase)[free] == sp.AGGREGATE))})
        out["strain_rule"] = ("the DEM mixture is linear viscoelastic: every run at P.json's strain (default 1e-4), "
                              "whatever the measured strain_pct")
        out["frequency_rule"] = ("per sweep, N of its measured frequencies spread evenly in log frequency "
                                 "(--dynmod-frequencies, default 5)")
        out["temperature_rule"] = ("each sweep at its own temperature: every mastic dashpot x aT of P.json's WLF "
                                   "shift (C1, C2_K, Tref_C); one temperature needs none")
        return out


TESTS["dynmod"] = DynMod


# ------------------------------------------------------------------------------------- engine-made sweep sets
def make_dynmod_set(items, start_params, runner, *, tokens=(), values=None, frequencies_Hz=(0.5, 2.0, 10.0),
                    temperature_C=20.0, size_mm=DEFAULT_SIZE_MM, element_mm=DEFAULT_ELEMENT_MM, prism_seed=0,
                    scatter=0.02, point_scatter=0.005, phase_scatter_deg=0.2, seed=0, path=None):
    """Engine-made "measured" |E*| sweeps with a planted model: ``items`` = [(replicate id, {condition: value})];
    each runs the virtual dynamic-modulus test on one prism (``size_mm``, ``element_mm``, ``prism_seed``) with the
    start parameters changed by the planted model (``tokens``/``values``, fitted units), with the scatter of
    :func:`diagnose.dem.sweep.make_sweep_set` (``scatter``: each specimen's own |E*| factor, as air voids and
    aggregate arrangement give it). Writes the contract's measurement CSV to ``path``; returns (rows, truth)."""
    ds = placeholder_sweeps(items, frequencies_Hz, temperature_C, DynModSweep, DynModDataset, "dynmod")
    attach_specimens(ds, None, None, size_mm, element_mm, prism_seed, start_params)
    return make_sweep_set(DynMod(), ds, start_params, runner, tokens=tokens, values=values, scatter=scatter,
                          point_scatter=point_scatter, phase_scatter_deg=phase_scatter_deg, seed=seed, path=path)
