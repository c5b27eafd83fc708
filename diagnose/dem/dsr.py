"""The virtual DSR (``--dem dsr``): dem3d's virtual DSR frequency sweep of a mastic cylinder held against
measured DSR sweeps, on the same protocol as the ITT (:mod:`diagnose.dem.protocol`).

* **Measured unit**: one *sweep* — the rows of one specimen (replicate id) at one temperature of the contract's
  measurement CSV (``test`` = dsr, ``specimen``, ``temperature_C``, ``frequency_Hz``, ``G_star_Pa``,
  ``phase_deg``, condition columns). ``strain_pct`` is the measured strain of each point: a test column, not a
  condition (the DEM mastic is linear viscoelastic and runs at :data:`dem3d.mastic.DEFAULT_STRAIN`). Replicates
  are sweeps at one temperature whose condition values are equal (:meth:`DsrDataset.groups`).
* **DEM specimen**: one simple-cubic lattice cylinder (``--dsr-diameter-mm``, ``--dsr-gap-mm``,
  ``--dsr-particle-mm``; default 8 × 2 mm of 0.5 mm spheres, ~1,000 spheres) shared by every sweep, with the start
  mastic's filler/rubber sites when it has them; or ``--specimens DIR`` with ``DIR/SPECIMEN.npz`` (a saved dem3d
  specimen, ``dem3d.specimen.Specimen3D.save``) per replicate id. Its lattice factor β is calibrated once per
  specimen (one elastic run, :meth:`dem3d.virtual_dsr.VirtualDSR.calibrate_lattice`) and is a test setting.
* **Simulated points**: ``--dsr-frequencies N`` (default 5) of each sweep's measured frequencies, spread evenly in
  log frequency over its range (all of them when it has N or fewer): the run is compared at measured points, not
  interpolated ones.
* **Parameters**: the start is a dem3d mastic P.json (``asphalt-dem fit`` JSON, a P.json or a dem3d preset
  name): macroscopic Burgers (or ``kelvin:N``) of the binder, optionally WLF (``C1``, ``C2_K``, ``Tref_C``: each
  sweep then runs at its own temperature). Effects edit it with
  :func:`diagnose.dem.effects.scale_macro`; the base is ``stiffness`` (every spring and dashpot: |G*| × s) and
  ``viscosity`` (every dashpot: the master curve shifted in frequency).
* **Residuals** (components ``G_star``, ``phase``): 100·ln(|G*|sim/|G*|meas) and δsim − δmeas (°) at each
  simulated point, each over its replicate scale (the SD of :func:`asphalt_dem.replicates.noise`).
* **Errors** (contract, as ``asphalt-dem fit`` reports them): ``G_star_pct`` = mean |sim − meas|/meas × 100 over
  the simulated points, ``phase_deg`` = mean |δsim − δmeas|.
* **Noise**: the replicate scatter of every measured point of the sweeps by the one rule of
  :mod:`asphalt_dem.replicates` (``G_star_pct``, ``phase_deg``: what a perfect model would score).

A DSR run is deterministic and smooth in its parameters (a linear viscoelastic lattice breaks no bond): no
jitter probe (``jittery = False``); the calibration is Levenberg–Marquardt on finite differences.
"""
from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from asphalt_dem.errors import InputError

from .protocol import TESTS
from .sweep import (MeasuredSweep as _Sweep, SweepDataset, SweepNoise, SweepTest, check_temperatures,
                    make_sweep_set, pick_frequencies, placeholder_sweeps, read_sweeps, sweep_noise)  # noqa: F401

#: columns of a DSR row that are test settings per point, not conditions
DSR_TEST_COLUMNS = ("strain_pct",)
#: the DEM specimen by default: plate diameter, gap, sphere size (mm)
DEFAULT_GEOMETRY_MM = (8.0, 2.0, 0.5)
#: simulated frequencies per sweep by default
DEFAULT_N_FREQUENCIES = 5
#: residual scales without replicates (100·ln units ≈ %, degrees), and their floors
DEFAULT_SCALES = {"G_star": 3.0, "phase": 1.0}
MIN_SCALE = {"G_star": 0.3, "phase": 0.05}
#: settings of the virtual DSR's drive (dem3d.dsr.sweep's defaults for a lattice)
OMEGA_RATIO = 0.2
N_CYCLES = 3


def specimen3d_hash(spec):
    """Content hash of a dem3d specimen (sphere arrays, bonds, spacing, kind)."""
    h = hashlib.sha256()
    for a in (spec.pos, spec.rad, spec.phase, spec.group, spec.ci, spec.cj):
        h.update(np.ascontiguousarray(np.asarray(a, float)).tobytes())
    h.update(f"{float(spec.spacing):.9g}|{spec.kind}".encode())
    return h.hexdigest()[:24]


@dataclass
class MeasuredSweep(_Sweep):
    """One measured DSR sweep (:class:`diagnose.dem.sweep.MeasuredSweep`): ``modulus`` is |G*| in Pa."""

    @property
    def G_star_Pa(self):
        return self.modulus


class DsrDataset(SweepDataset):
    """The measured DSR sweeps of one diagnosis (:class:`diagnose.dem.sweep.SweepDataset`)."""


def read_dsr_sweeps(paths, specimens_dir=None, *, n_frequencies=DEFAULT_N_FREQUENCIES, temperature_C=None,
                    geometry_mm=DEFAULT_GEOMETRY_MM, params=None, attach=True, specimens=None):
    """Read measured DSR sweeps (the contract's measurement CSV, rows ``test`` = dsr) into a
    :class:`DsrDataset` of :class:`MeasuredSweep` (one per replicate id and temperature). ``temperature_C``
    keeps the rows at that temperature only (±0.5 °C); without it, several temperatures need a WLF shift in the
    start ``params`` (C1, C2_K, Tref_C). ``geometry_mm`` = (diameter, gap, sphere size) of the lattice cylinder
    every sweep runs on, or ``specimens_dir`` with DIR/REPLICATE.npz (dem3d specimens) or ``specimens``
    {replicate id: Specimen3D}. Every refusal is one :class:`InputError` naming file, field and fix."""
    ds = read_sweeps(paths, "dsr", n_frequencies=n_frequencies, temperature_C=temperature_C,
                     test_columns=DSR_TEST_COLUMNS, frequencies_option="--dsr-frequencies",
                     temperature_option="--dsr-temperature-c", sweep_cls=MeasuredSweep, dataset_cls=DsrDataset)
    check_temperatures(ds, params, "--dsr-temperature-c", "asphalt-dem fit --model burgers+tts")
    if attach:
        attach_specimens(ds, specimens_dir, specimens, geometry_mm, params)
    return ds


def _check_geometry(geometry_mm):
    try:
        d, gap, part = (float(x) for x in geometry_mm)
    except (TypeError, ValueError):
        raise InputError(f"{geometry_mm!r} is not (diameter, gap, sphere) in mm", field="--dsr-diameter-mm",
                         fix="e.g. --dsr-diameter-mm 8 --dsr-gap-mm 2 --dsr-particle-mm 0.5") from None
    for v, opt in ((d, "--dsr-diameter-mm"), (gap, "--dsr-gap-mm"), (part, "--dsr-particle-mm")):
        if not (math.isfinite(v) and v > 0):
            raise InputError(f"{v:g} mm is not a length", field=opt, fix="give a positive length in mm")
    if part > gap / 2:
        raise InputError(f"spheres of {part:g} mm leave fewer than 2 bond layers in a {gap:g} mm gap",
                         field="--dsr-particle-mm", fix=f"use spheres of at most {gap / 2:g} mm")
    return d, gap, part


def attach_specimens(ds, specimens_dir=None, specimens=None, geometry_mm=DEFAULT_GEOMETRY_MM, params=None):
    """Each sweep's DEM specimen: DIR/REPLICATE.npz, ``specimens`` {replicate: Specimen3D}, else one lattice
    cylinder of ``geometry_mm`` (with the start mastic's filler/rubber sites) shared by all."""
    from dem3d.dsr_specimen import build_specimen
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
                                 fix=f"write {p} (a dem3d specimen, Specimen3D.save) named by the specimen id, or "
                                     "leave --specimens out to run every sweep on the lattice cylinder of "
                                     "--dsr-diameter-mm/--dsr-gap-mm/--dsr-particle-mm")
            ms.spec, ms.spec_path = Specimen3D.load(p), str(p)
        else:
            if shared is None:
                d, gap, part = _check_geometry(geometry_mm)
                mastic = _mastic(params) if params is not None else None
                shared = build_specimen(d * 1e-3, gap * 1e-3, part * 1e-3, mastic)
                shared_path = f"<sc lattice {d:g} x {gap:g} mm, {part:g} mm spheres>"
            ms.spec, ms.spec_path = shared, shared_path
        ms.spec_hash = specimen3d_hash(ms.spec)


def _mastic(params):
    from dem3d.mastic import Mastic

    return Mastic.from_params({k: v for k, v in params.items() if k not in ("name", "provenance")})


#: lattice factors β by (specimen hash, start mastic's phases): one elastic run per specimen
_BETA = {}


def lattice_beta(spec, spec_hash, params):
    """The specimen's lattice factor β from one elastic run (dem3d's calibration; independent of the binder)."""
    from dem3d.virtual_dsr import VirtualDSR

    if spec_hash not in _BETA:
        v = VirtualDSR(spec, _mastic(params), omega_ratio=_omega_ratio(spec), n_cycles=N_CYCLES, threads=1)
        _BETA[spec_hash] = float(v.calibrate_lattice())
    return _BETA[spec_hash]


def _omega_ratio(spec):
    # a random packing has weakly bonded spheres with local modes: loaded further from resonance (dem3d.dsr.sweep)
    return 0.1 if spec.kind == "dsr-random" else OMEGA_RATIO


def _simulate_dsr(spec, params, settings):
    """One virtual DSR sweep (a Dask task): |G*| and δ at the settings' frequencies."""
    import time

    from dem3d.virtual_dsr import VirtualDSR

    t0 = time.perf_counter()
    mastic = _mastic(params)
    T = settings.get("temperature_C")
    if T is not None and mastic.wlf is not None:
        mastic = mastic.at_temperature(float(T))
    test = VirtualDSR(spec, mastic, law=settings["law"], omega_ratio=settings["omega_ratio"],
                      n_cycles=settings["n_cycles"], strain=settings["strain"], threads=1)
    if mastic.cylinder_wall_N_m:
        test.add_cylinder_wall(mastic.cylinder_wall_N_m)
    test.beta = float(settings["lattice_beta"])
    G, d, Ga, da = [], [], [], []
    for f in settings["frequencies_Hz"]:
        r = test.frequency(float(f))
        G.append(float(r["G"]))
        d.append(float(r["delta"]))
        Ga.append(float(r["analytic_G"]))
        da.append(float(r["analytic_delta"]))
    return {"frequency_Hz": [float(f) for f in settings["frequencies_Hz"]], "G_star_Pa": G, "phase_deg": d,
            "analytic_G_star_Pa": Ga, "analytic_phase_deg": da, "steps": int(test.steps_total),
            "n_particles": int(spec.n), "stop_reason": "sweep done", "wall_s": time.perf_counter() - t0}


#: the DSR's replicate noise (:class:`diagnose.dem.sweep.SweepNoise`)
DsrNoise = SweepNoise


def dsr_noise(ds):
    """The replicate noise floor of every measured point of the sweeps (one rule: asphalt_dem.replicates)."""
    return sweep_noise(ds, "G_star", DEFAULT_SCALES, MIN_SCALE)


class DSR(SweepTest):
    """The virtual DSR against measured mastic/binder frequency sweeps (module docstring); residuals, errors, noise,
    the matched start and the report are the sweep tests' (:class:`diagnose.dem.sweep.SweepTest`)."""

    name = "dsr"
    component = "G_star"
    modulus_key = "G_star_Pa"
    label = "|G*|"
    unit = "Pa"
    title = "virtual DSR"
    sweep_name = "DSR"
    explains = "the calibrated mastic"
    loaded = "mastic"
    default_scales = DEFAULT_SCALES
    min_scale = MIN_SCALE

    def read(self, paths, specimens_dir=None, **kw):
        if kw.pop("sections", None) is not None:
            raise InputError("--synth-gradation synthesises ITT sections", field="--synth-gradation",
                             fix="leave it out with --dem dsr (the sweeps run on a lattice cylinder or --specimens)")
        kw.pop("rate_mm_min", None)
        return read_dsr_sweeps(paths, specimens_dir, **kw)

    def load_start(self, params=None, preset=None):
        """The start: a dem3d mastic P.json (a file, an ``asphalt-dem fit`` JSON, a dem3d preset name) or dict."""
        from dem3d.presets import read_params, resolve

        if isinstance(params, dict):
            p = dict(params)
        elif params is not None:
            p = read_params(params)
        else:
            p = resolve(preset or "dsr-example")
        _mastic(p)  # every refusal of P.json now, before any run
        return p

    def settings(self, ms):
        return {"test": "dsr", "frequencies_Hz": [float(f) for f in ms.sim_frequencies],
                "temperature_C": float(ms.temperature_C), "strain": _strain(),
                "omega_ratio": _omega_ratio(ms.spec), "n_cycles": N_CYCLES, "law": "burgers",
                "lattice_beta": lattice_beta(ms.spec, ms.spec_hash, _BETA_PARAMS),
                "source": ms.spec_path}

    def simulate(self, spec, params, settings):
        return _simulate_dsr(spec, params, settings)

    def inputs_json(self, ds):
        """What the output JSON says about the inputs: sweeps, simulated frequencies, the DEM specimen(s)."""
        return {**self.inputs_sweeps(ds),
                "strain_rule": f"the DEM mastic is linear viscoelastic: every run at strain {_strain():g} "
                               "(dem3d.mastic.DEFAULT_STRAIN, inside the SHRP linear range), whatever the "
                               "measured strain_pct",
                "frequency_rule": "per sweep, N of its measured frequencies spread evenly in log frequency "
                                  "(--dsr-frequencies, default 5)"}


TESTS["dsr"] = DSR

#: the mastic whose phases build β's elastic run when the test has no start (any binder: β is elastic)
_BETA_PARAMS = {"Km_Pa": 1e7, "Cm_Pa_s": 1e6, "Kk_Pa": 1e6, "Ck_Pa_s": 1e5}


def _strain():
    from dem3d.mastic import DEFAULT_STRAIN

    return float(DEFAULT_STRAIN)


# ------------------------------------------------------------------------------------- engine-made sweep sets
def make_dsr_set(items, start_params, runner, *, tokens=(), values=None, frequencies_Hz=(0.1, 1.0, 10.0),
                 temperature_C=25.0, geometry_mm=DEFAULT_GEOMETRY_MM, scatter=0.02, point_scatter=0.005,
                 phase_scatter_deg=0.2, seed=0, path=None):
    """Engine-made "measured" DSR sweeps with a planted model: ``items`` = [(replicate id, {condition: value})];
    each runs the virtual DSR on one lattice cylinder of ``geometry_mm`` with the start parameters changed by the
    planted model (``tokens``/``values``, fitted units), with the scatter of :func:`diagnose.dem.sweep.make_sweep_set`.
    Writes the contract's measurement CSV to ``path``; returns (rows, truth)."""
    ds = placeholder_sweeps(items, frequencies_Hz, temperature_C, MeasuredSweep, DsrDataset, "dsr")
    attach_specimens(ds, None, None, geometry_mm, start_params)
    return make_sweep_set(DSR(), ds, start_params, runner, tokens=tokens, values=values, scatter=scatter,
                          point_scatter=point_scatter, phase_scatter_deg=phase_scatter_deg, seed=seed, path=path)
