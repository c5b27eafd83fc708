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
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from asphalt_dem import replicates
from asphalt_dem.errors import InputError

from .protocol import TESTS, Dataset, Noise, VirtualTest, _round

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
class MeasuredSweep:
    """One measured sweep: a replicate's points at one temperature (ascending frequency), its conditions and
    its DEM specimen. ``specimen`` is the sweep's id (``REPLICATE@T``), ``replicate`` the file's specimen id."""

    specimen: str
    replicate: str
    temperature_C: float
    frequency_Hz: np.ndarray
    G_star_Pa: np.ndarray
    phase_deg: np.ndarray
    strain: np.ndarray  # measured strain amplitude per point (fraction; NaN where not given)
    conditions: dict
    source: str
    rows: list
    sim_index: np.ndarray = None  # the measured points simulated
    spec: object = None  # dem3d.specimen.Specimen3D
    spec_path: str = ""
    spec_hash: str = ""

    @property
    def sim_frequencies(self):
        return self.frequency_Hz[self.sim_index]

    def phase_content(self):
        return {}


class DsrDataset(Dataset):
    """The measured sweeps of one diagnosis; replicates share the temperature and every condition value."""

    def groups(self):
        out = {}
        for k, ms in enumerate(self.specimens):
            key = tuple((c, _round(ms.conditions.get(c, math.nan))) for c in self.condition_names)
            key = key + (("temperature_C", _round(ms.temperature_C)),)
            out.setdefault(key, []).append(k)
        return out

    def has_phase(self, phase):
        return any(ms.spec is not None and np.any(np.asarray(ms.spec.phase) == phase) for ms in self.specimens)

    @property
    def temperatures(self):
        return sorted({_round(ms.temperature_C) for ms in self.specimens})


def pick_frequencies(f, n):
    """Indices of ``n`` of the ascending frequencies ``f`` spread evenly in log frequency (all when ≤ n)."""
    f = np.asarray(f, float)
    if n >= f.size:
        return np.arange(f.size)
    target = np.linspace(math.log(f[0]), math.log(f[-1]), n)
    lf = np.log(f)
    out = []
    for t in target:
        order = np.argsort(np.abs(lf - t))
        out.append(int(next(i for i in order if int(i) not in out)))
    return np.array(sorted(out))


def read_dsr_sweeps(paths, specimens_dir=None, *, n_frequencies=DEFAULT_N_FREQUENCIES, temperature_C=None,
                    geometry_mm=DEFAULT_GEOMETRY_MM, params=None, attach=True, specimens=None):
    """Read measured DSR sweeps (the contract's measurement CSV, rows ``test`` = dsr) into a
    :class:`DsrDataset` of :class:`MeasuredSweep` (one per replicate id and temperature). ``temperature_C``
    keeps the rows at that temperature only (±0.5 °C); without it, several temperatures need a WLF shift in the
    start ``params`` (C1, C2_K, Tref_C). ``geometry_mm`` = (diameter, gap, sphere size) of the lattice cylinder
    every sweep runs on, or ``specimens_dir`` with DIR/REPLICATE.npz (dem3d specimens) or ``specimens``
    {replicate id: Specimen3D}. Every refusal is one :class:`InputError` naming file, field and fix."""
    from asphalt_dem.measurements import load

    if isinstance(paths, (str, Path)):
        paths = [paths]
    paths = [Path(p) for p in paths]
    where = ", ".join(map(str, paths))
    if not paths:
        raise InputError("no measurement file given", field="DATA.csv", fix="give the measured DSR sweep CSV")
    if not (isinstance(n_frequencies, int) and n_frequencies >= 2):
        raise InputError(f"{n_frequencies!r} frequencies per sweep", field="--dsr-frequencies",
                         fix="simulate at least 2 frequencies per sweep, e.g. --dsr-frequencies 5")
    m = load(paths)
    if "dsr" not in m.sweeps:
        have = sorted(set(m.sweeps) | ({"itt"} if m.itt else set()) | ({"mscr"} if m.mscr is not None else set()))
        raise InputError(f"no dsr rows (the file has {', '.join(have) or 'none'})", path=where, field="column test",
                         fix="give rows with test = dsr and columns specimen,temperature_C,frequency_Hz,G_star_Pa,"
                             "phase_deg (or use --dem itt for ITT curves)")
    s = m.sweeps["dsr"]
    keep = np.ones(s.n, bool)
    if temperature_C is not None:
        keep = np.abs(s.temperature_C - float(temperature_C)) <= 0.5
        if not keep.any():
            ts = np.unique(s.temperature_C)
            raise InputError(f"no dsr rows at {float(temperature_C):g} °C (the file has "
                             f"{', '.join(f'{t:g}' for t in ts)} °C)", path=where, field="column temperature_C",
                             fix="name a temperature the file has with --dsr-temperature-c")
        s = s.subset(keep)
    cond_names = [c for c in s.conditions if c not in DSR_TEST_COLUMNS]
    tg = replicates.groups(s.temperature_C, np.ones(s.n))  # temperature groups (0.1 °C)
    out = []
    sid = np.asarray(s.specimen).astype(str)
    for rep in dict.fromkeys(sid.tolist()):
        for g in sorted(set(tg[sid == rep].tolist())):
            idx = np.flatnonzero((sid == rep) & (tg == g))
            idx = idx[np.argsort(s.frequency_Hz[idx], kind="stable")]
            src = [s.source[i] for i in idx]
            T = float(np.mean(s.temperature_C[idx]))
            cond = {}
            for c in cond_names:
                v = s.conditions[c][idx]
                fin = np.unique(v[np.isfinite(v)])
                if fin.size > 1:
                    raise InputError(f"specimen {rep}: condition {c} changes within its sweep at {T:g} °C "
                                     f"({', '.join(f'{x:g}' for x in fin[:4])})", path=src[0].rsplit(":", 1)[0],
                                     field=f"row {src[0].rsplit(':', 1)[1]}, column {c}",
                                     fix="a condition is one value per sweep: give each condition its own specimen "
                                         "id, or name a per-point setting strain_pct")
                cond[c] = float(fin[0]) if fin.size else math.nan
            if idx.size < 2:
                raise InputError(f"specimen {rep} at {T:g} °C has {idx.size} point: a sweep needs two frequencies "
                                 "at least", path=src[0].rsplit(":", 1)[0], field=f"row {src[0].rsplit(':', 1)[1]}, "
                                 "column frequency_Hz", fix="give each specimen's sweep at two or more frequencies")
            strain = (s.conditions["strain_pct"][idx] / 100.0 if "strain_pct" in s.conditions
                      else np.full(idx.size, np.nan))
            ms = MeasuredSweep(f"{rep}@{T:g}C", rep, T, s.frequency_Hz[idx], s.modulus_Pa[idx], s.phase_deg[idx],
                               strain, cond, src[0].rsplit(":", 1)[0], [int(x.rsplit(":", 1)[1]) for x in src])
            ms.sim_index = pick_frequencies(ms.frequency_Hz, n_frequencies)
            out.append(ms)
    ds = DsrDataset("dsr", out, cond_names, paths)
    temps = ds.temperatures
    if len(temps) > 1 and params is not None and "C1" not in params:
        raise InputError(f"the sweeps are at {len(temps)} temperatures ({', '.join(f'{t:g}' for t in temps)} °C) "
                         "but the start parameters have no WLF shift", path=where, field="column temperature_C",
                         fix="pick one with --dsr-temperature-c T, or start from parameters with C1, C2_K, Tref_C "
                             "(asphalt-dem fit --model burgers+tts)")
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


@dataclass
class DsrNoise(Noise):
    """The replicate scatter of DSR sweeps (:mod:`asphalt_dem.replicates`): ``G_star_pct`` and ``phase_deg``
    (mean absolute deviations: the contract's measures), the SDs as residual scales."""

    G_star_pct: float = math.nan
    phase_deg: float = math.nan
    n_points: int = 0

    def to_json(self):
        return {"available": self.available, "G_star_pct": self.G_star_pct, "phase_deg": self.phase_deg,
                "residual_sd": self.scales, "replicate_sd": self.replicate_scales or self.scales,
                "run_jitter_sd": self.jitter, "ladder_sd": self.ladder_scales, "dof": self.dof,
                "n_groups": self.n_groups, "n_specimens": self.n_specimens, "n_points": self.n_points,
                "rule": "asphalt_dem.replicates: points at one temperature, frequency (0.5 %) and conditions (5 %) "
                        "of two or more specimens; deviations from the group mean x sqrt(n/(n-1)); |G*| in 100 ln "
                        "units", "note": self.note}


def dsr_noise(ds):
    """The replicate noise floor of every measured point of the sweeps (one rule: asphalt_dem.replicates)."""
    sp = ds.specimens
    T = np.concatenate([np.full(ms.frequency_Hz.size, ms.temperature_C) for ms in sp])
    f = np.concatenate([ms.frequency_Hz for ms in sp])
    G = np.concatenate([ms.G_star_Pa for ms in sp])
    d = np.concatenate([ms.phase_deg for ms in sp])
    rep = np.concatenate([[ms.replicate] * ms.frequency_Hz.size for ms in sp])
    cond = {c: np.concatenate([np.full(ms.frequency_Hz.size, ms.conditions.get(c, math.nan)) for ms in sp])
            for c in ds.condition_names}
    nz = replicates.noise(T, f, G, d, rep, cond)
    groups = [g for g in ds.groups().values() if len(g) >= 2]
    if nz is None:
        return DsrNoise(False, scales=dict(DEFAULT_SCALES),
                        note="no replicate sweeps (equal temperature and conditions): no noise floor; residuals "
                             "weighted by default scales and acceptance by BIC alone")
    sd = {"G_star": max(nz["G_sd_pct"], MIN_SCALE["G_star"]), "phase": max(nz["phase_sd_deg"], MIN_SCALE["phase"])}
    return DsrNoise(True, scales=sd, dof=max(int(nz["n_points"]) - int(nz["n_groups"]), 1), n_groups=len(groups),
                    n_specimens=sum(len(g) for g in groups), G_star_pct=float(nz["G_star_pct"]),
                    phase_deg=float(nz["phase_deg"]), n_points=int(nz["n_points"]))


class DSR(VirtualTest):
    """The virtual DSR against measured mastic/binder frequency sweeps (module docstring)."""

    name = "dsr"
    measures = ("G_star_pct", "phase_deg")
    components = ("G_star", "phase")
    #: the base factors of its calibration and diagnosis
    base = ("stiffness", "viscosity")
    min_scale = MIN_SCALE
    #: a run is deterministic and smooth in its parameters: no jitter probe, Levenberg–Marquardt calibration
    jittery = False
    calibration_method = "lm"
    what = "sweeps"

    def __init__(self, itt_options=None, **kw):
        self.options = dict(kw)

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

    def residual_parts(self, ms, result):
        """``G_star``: 100·ln(|G*|sim/|G*|meas) and ``phase``: δsim − δmeas (°), at the simulated points."""
        i = ms.sim_index
        return {"G_star": 100.0 * np.log(np.asarray(result["G_star_Pa"], float) / ms.G_star_Pa[i]),
                "phase": np.asarray(result["phase_deg"], float) - ms.phase_deg[i]}

    def residuals(self, ms, result, scales):
        parts = self.residual_parts(ms, result)
        return np.concatenate([parts[c] / scales[c] for c in self.components])

    def specimen_errors(self, ms, result):
        i = ms.sim_index
        Gs = np.asarray(result["G_star_Pa"], float)
        ds_ = np.asarray(result["phase_deg"], float)
        rel = 100.0 * (Gs / ms.G_star_Pa[i] - 1.0)
        dd = ds_ - ms.phase_deg[i]
        return {"specimen": ms.specimen, "replicate": ms.replicate, "temperature_C": ms.temperature_C,
                "G_star_pct": float(np.mean(np.abs(rel))), "phase_deg": float(np.mean(np.abs(dd))),
                "G_star_bias_pct": float(100.0 * np.mean(np.log(Gs / ms.G_star_Pa[i]))),
                "phase_bias_deg": float(np.mean(dd)),
                "points": [{"frequency_Hz": float(f), "measured_G_star_Pa": float(gm), "simulated_G_star_Pa": float(g),
                            "measured_phase_deg": float(pm), "simulated_phase_deg": float(p)}
                           for f, gm, g, pm, p in zip(ms.frequency_Hz[i], ms.G_star_Pa[i], Gs, ms.phase_deg[i], ds_)]}

    def errors(self, ds, results):
        """``G_star_pct`` = mean |sim − meas|/meas × 100 and ``phase_deg`` = mean |δsim − δmeas| over every
        simulated point (the rheology fit's measures)."""
        per = [self.specimen_errors(ms, r) for ms, r in zip(ds.specimens, results)]
        rel, dd = [], []
        for ms, r in zip(ds.specimens, results):
            i = ms.sim_index
            rel.extend(np.abs(100.0 * (np.asarray(r["G_star_Pa"], float) / ms.G_star_Pa[i] - 1.0)).tolist())
            dd.extend(np.abs(np.asarray(r["phase_deg"], float) - ms.phase_deg[i]).tolist())
        return {"G_star_pct": float(np.mean(rel)), "phase_deg": float(np.mean(dd))}, per

    def noise(self, ds):
        return dsr_noise(ds)

    def n_units(self, ds):
        """The ladder's independent units: every simulated point's |G*| and phase. The ITT counts specimens ×
        components, because a bonded specimen's points share its crack path; a sweep's points share only the
        specimen's vertical |G*| factor (gap, trimming), which no condition effect fits sweep by sweep, and the Wald
        and F gates on the sweep-clustered covariance carry it. Counted per sweep × component (12 units on 6
        sweeps), a ±6 % |G*| trend with ageing at ~1.5 % replicate scatter was never named on 8 seeds (ΔBIC −1.4
        to −2.7 against the margin −6: the phase component, at its scatter, holds half the units whatever the
        effect explains)."""
        return int(sum(ms.sim_index.size for ms in ds.specimens) * len(self.components))

    def matched_start(self, problem, model, theta0, log=None, desc="calibrate"):
        """The start's moment match: |G*| ∝ the ``stiffness`` factor exactly (every spring and dashpot × s), so
        one run at θ0 and ln s −= mean ln(|G*|sim/|G*|meas) match the mean log modulus; 2 runs per sweep.
        Returns (θ, Point at θ, Point at θ0) as :func:`diagnose.dem.fitting.scaling_start` does."""
        th = np.array(theta0, float)
        p0 = problem.evaluate(model, [th], desc=f"{desc}: start")[0]
        problem.start_trail = [{"theta": model.public(th), "rss": p0.rss}]
        if not p0.ok or "stiffness" not in model.names:
            return th, p0, p0
        m = float(np.mean(np.concatenate([self.residual_parts(ms, r)["G_star"]
                                          for ms, r in zip(problem.ds.specimens, p0.results)]))) / 100.0
        lo, hi = model.bounds()
        t = th.copy()
        t[model.names.index("stiffness")] -= m
        t = np.clip(t, lo, hi)
        p1 = problem.evaluate(model, [t], desc=f"{desc}: matched start")[0]
        problem.start_trail.append({"theta": model.public(t), "rss": p1.rss, "mean_ln_G_ratio": -m})
        if log:
            log(f"{desc}: matched start {model.public(t)}: mean ln |G*| ratio {m:+.3f} -> RSS {p1.rss:.4g}")
        best = p1 if p1.ok and p1.rss < p0.rss else p0
        return best.theta.copy(), best, p0

    def inputs_json(self, ds):
        """What the output JSON says about the inputs: sweeps, simulated frequencies, the DEM specimen(s)."""
        return {"sweeps": {ms.specimen: {"replicate": ms.replicate, "temperature_C": ms.temperature_C,
                                         "conditions": ms.conditions, "n_measured": int(ms.frequency_Hz.size),
                                         "simulated_frequencies_Hz": [float(f) for f in ms.sim_frequencies],
                                         "measured_strain_pct": ([float(x) for x in np.unique(np.round(ms.strain * 100, 4))
                                                                  if np.isfinite(x)])}
                           for ms in ds.specimens},
                "specimens": {ms.specimen: {"path": ms.spec_path, "content_hash": ms.spec_hash,
                                            "n_particles": int(ms.spec.n)} for ms in ds.specimens},
                "strain_rule": f"the DEM mastic is linear viscoelastic: every run at strain {_strain():g} "
                               "(dem3d.mastic.DEFAULT_STRAIN, inside the SHRP linear range), whatever the "
                               "measured strain_pct",
                "frequency_rule": "per sweep, N of its measured frequencies spread evenly in log frequency "
                                  "(--dsr-frequencies, default 5)"}

    def summary(self, error, noise=None):
        """One line of the error measures (and the scatter)."""
        s = f"|G*| error {error['G_star_pct']:.2f} %, phase {error['phase_deg']:.2f}°"
        if noise is not None and noise.available:
            s += f" (replicate scatter {noise.G_star_pct:.2f} %, {noise.phase_deg:.2f}°)"
        return s

    def verdict(self, d):
        from .dsr_report import verdict

        return verdict(d)

    def write_report(self, d, out_dir):
        from .dsr_report import write_report

        return write_report(d, out_dir)

    def plot_overlay(self, ds, results, path, title):
        from .dsr_report import plot_overlay

        return plot_overlay(ds, results, path, title)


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
    planted model (``tokens``/``values``, fitted units), then its |G*| is multiplied by exp(ε_s + ε_p) — ε_s ~
    N(0, ``scatter``) per sweep (a specimen's gap or trimming error, the scatter no DEM specimen explains),
    ε_p ~ N(0, ``point_scatter``) per point — and its phase shifted by N(0, ``phase_scatter_deg``) per point. Writes
    the contract's measurement CSV to ``path``; returns (rows, truth)."""
    from asphalt_dem.fileio import atomic_path

    from .fitting import Model
    from .runner import Job

    values = dict(values or {})
    conds = sorted({c for _, cd in items for c in cd})
    ds = DsrDataset("dsr", [MeasuredSweep(r, r, float(temperature_C), np.asarray(frequencies_Hz, float),
                                          np.ones(len(frequencies_Hz)), np.zeros(len(frequencies_Hz)),
                                          np.full(len(frequencies_Hz), np.nan), dict(cd), "", [])
                            for r, cd in items], conds)
    for ms in ds.specimens:
        ms.sim_index = np.arange(len(frequencies_Hz))
    attach_specimens(ds, None, None, geometry_mm, start_params)
    model = Model(list(tokens), ds)
    theta = np.array([values.get(n, p.null) for n, p in zip(model.names, model.params)], float)
    test = DSR()
    jobs = [Job(ms.spec, ms.spec_hash, model.resolved(start_params, theta, ms.conditions), test.settings(ms), "dsr")
            for ms in ds.specimens]
    res = runner.run(jobs, desc="make dsr set")
    bad = [(ms.replicate, r.get("reason")) for ms, r in zip(ds.specimens, res) if r.get("status") != "ok"]
    if bad:
        raise RuntimeError(f"planted runs refused: {bad}")
    rng = np.random.default_rng(seed)
    rows, eps = [], {}
    for ms, r in zip(ds.specimens, res):
        e = float(rng.normal(0.0, scatter)) if scatter > 0 else 0.0
        eps[ms.replicate] = e
        for f, G, d in zip(r["frequency_Hz"], r["G_star_Pa"], r["phase_deg"]):
            ep = float(rng.normal(0.0, point_scatter)) if point_scatter > 0 else 0.0
            dp = float(rng.normal(0.0, phase_scatter_deg)) if phase_scatter_deg > 0 else 0.0
            rows.append({"test": "dsr", "specimen": ms.replicate, **{c: ms.conditions[c] for c in conds},
                         "temperature_C": float(temperature_C), "frequency_Hz": float(f),
                         "G_star_Pa": float(G) * math.exp(e + ep), "phase_deg": min(max(float(d) + dp, 0.0), 90.0)})
    if path is not None:
        cols = ["test", "specimen", *conds, "temperature_C", "frequency_Hz", "G_star_Pa", "phase_deg"]
        with atomic_path(path) as tmp, open(tmp, "w") as fh:
            fh.write(",".join(cols) + "\n")
            for row in rows:
                fh.write(",".join(str(row[c]) if isinstance(row[c], str) else f"{row[c]:.10g}" for c in cols) + "\n")
    return rows, {"tokens": list(tokens), "values": values, "specimen_scatter": eps}
