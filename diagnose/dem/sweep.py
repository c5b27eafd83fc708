"""What the frequency-sweep virtual tests share (``--dem dsr`` and ``--dem dynmod``): the measured unit, its reader,
the residuals, errors, replicate noise, moment-matched start and engine-made sets, written once for both.

* **Measured unit**: one *sweep* (:class:`MeasuredSweep`) — the rows of one specimen (replicate id) at one
  temperature of the contract's measurement CSV, ascending in frequency; replicates are sweeps at one temperature
  whose condition values are equal (:meth:`SweepDataset.groups`). ``modulus`` is the measured modulus in the test's
  own unit (|G*| in Pa for the DSR, |E*| in MPa for the dynamic modulus: the contract's column).
* **Simulated points**: N of each sweep's measured frequencies spread evenly in log frequency
  (:func:`pick_frequencies`): runs are compared at measured points, never interpolated ones.
* **Residuals** (components ``MOD`` = the test's ``component``, ``G_star`` or ``E_star``, and ``phase``):
  100·ln(|M*|sim/|M*|meas) and δsim − δmeas (°) at each simulated point, each over its replicate scale.
* **Errors** (the contract's, as ``asphalt-dem fit`` reports them): ``G_star_pct`` = mean |sim − meas|/meas × 100 over
  the simulated points (for dynmod the same measure on |E*|, also written ``E_star_pct``), ``phase_deg`` = mean
  |δsim − δmeas|.
* **Noise**: the replicate scatter of every measured point by the one rule of :mod:`asphalt_dem.replicates`.

A test (:class:`SweepTest`) sets its names (``name``, ``component``, ``modulus_key``, ``label``, ``unit``, ``title``)
and implements ``read``, ``settings``, ``simulate`` and ``load_start``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from asphalt_dem import replicates
from asphalt_dem.errors import InputError

from .protocol import Dataset, Noise, VirtualTest, _round


@dataclass
class MeasuredSweep:
    """One measured sweep: a replicate's points at one temperature (ascending frequency), its conditions and its DEM
    specimen. ``specimen`` is the sweep's id (``REPLICATE@TC``), ``replicate`` the file's specimen id, ``modulus``
    the measured modulus in the test's unit (the contract column's)."""

    specimen: str
    replicate: str
    temperature_C: float
    frequency_Hz: np.ndarray
    modulus: np.ndarray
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


class SweepDataset(Dataset):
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


def read_sweeps(paths, test, *, n_frequencies, temperature_C=None, test_columns=("strain_pct",),
                frequencies_option, temperature_option, modulus_scale=1.0, sweep_cls=MeasuredSweep,
                dataset_cls=SweepDataset):
    """The contract's measurement CSV rows of ``test`` (``dsr`` | ``dynmod``) as a dataset of sweeps (one per
    replicate id and temperature), each with ``n_frequencies`` of its frequencies to simulate. ``modulus_scale``:
    the contract column's unit per Pa (1 for G_star_Pa, 1e-6 for E_star_MPa). ``test_columns`` are per-point
    settings, not conditions. Every refusal is one :class:`InputError` naming file, field and fix (the option
    names are the test's)."""
    from asphalt_dem.measurements import _REQUIRED, load

    if isinstance(paths, (str, Path)):
        paths = [paths]
    paths = [Path(p) for p in paths]
    where = ", ".join(map(str, paths))
    if not paths:
        raise InputError("no measurement file given", field="DATA.csv", fix=f"give the measured {test} sweep CSV")
    if not (isinstance(n_frequencies, int) and n_frequencies >= 2):
        raise InputError(f"{n_frequencies!r} frequencies per sweep", field=frequencies_option,
                         fix=f"simulate at least 2 frequencies per sweep, e.g. {frequencies_option} 5")
    m = load(paths)
    if test not in m.sweeps:
        have = sorted(set(m.sweeps) | ({"itt"} if m.itt else set()) | ({"mscr"} if m.mscr is not None else set()))
        raise InputError(f"no {test} rows (the file has {', '.join(have) or 'none'})", path=where, field="column test",
                         fix=f"give rows with test = {test} and columns {','.join(_REQUIRED[test])} (or use --dem "
                             f"{'dsr' if 'dsr' in have else 'dynmod' if 'dynmod' in have else 'itt'} for the rows "
                             "the file has)")
    s = m.sweeps[test]
    if temperature_C is not None:
        keep = np.abs(s.temperature_C - float(temperature_C)) <= 0.5
        if not keep.any():
            ts = np.unique(s.temperature_C)
            raise InputError(f"no {test} rows at {float(temperature_C):g} °C (the file has "
                             f"{', '.join(f'{t:g}' for t in ts)} °C)", path=where, field="column temperature_C",
                             fix=f"name a temperature the file has with {temperature_option}")
        s = s.subset(keep)
    cond_names = [c for c in s.conditions if c not in test_columns]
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
            ms = sweep_cls(f"{rep}@{T:g}C", rep, T, s.frequency_Hz[idx], s.modulus_Pa[idx] * modulus_scale,
                           s.phase_deg[idx], strain, cond, src[0].rsplit(":", 1)[0],
                           [int(x.rsplit(":", 1)[1]) for x in src])
            ms.sim_index = pick_frequencies(ms.frequency_Hz, n_frequencies)
            out.append(ms)
    return dataset_cls(test, out, cond_names, paths)


def check_temperatures(ds, params, temperature_option, fix_model):
    """Sweeps at several temperatures need a WLF shift (C1, C2_K, Tref_C) in the start parameters."""
    temps = ds.temperatures
    if len(temps) > 1 and params is not None and "C1" not in params:
        raise InputError(f"the sweeps are at {len(temps)} temperatures ({', '.join(f'{t:g}' for t in temps)} °C) "
                         "but the start parameters have no WLF shift", path=ds.where, field="column temperature_C",
                         fix=f"pick one with {temperature_option} T, or start from parameters with C1, C2_K, Tref_C "
                             f"({fix_model})")


@dataclass
class SweepNoise(Noise):
    """The replicate scatter of sweeps (:mod:`asphalt_dem.replicates`): ``G_star_pct`` (on the test's modulus) and
    ``phase_deg`` (mean absolute deviations: the contract's measures), the SDs as residual scales; ``alias``: the
    name the measure also goes by (``E_star_pct`` on a dynamic-modulus test)."""

    G_star_pct: float = math.nan
    phase_deg: float = math.nan
    n_points: int = 0
    alias: str = ""
    modulus_label: str = "|G*|"

    def to_json(self):
        out = {"available": self.available, "G_star_pct": self.G_star_pct, "phase_deg": self.phase_deg}
        if self.alias:
            out[self.alias] = self.G_star_pct
        out.update({"residual_sd": self.scales, "replicate_sd": self.replicate_scales or self.scales,
                    "run_jitter_sd": self.jitter, "ladder_sd": self.ladder_scales, "dof": self.dof,
                    "n_groups": self.n_groups, "n_specimens": self.n_specimens, "n_points": self.n_points,
                    "rule": "asphalt_dem.replicates: points at one temperature, frequency (0.5 %) and conditions (5 %) "
                            "of two or more specimens; deviations from the group mean x sqrt(n/(n-1)); "
                            f"{self.modulus_label} in 100 ln units", "note": self.note})
        return out


def sweep_noise(ds, component, default_scales, min_scale, alias="", label="|G*|"):
    """The replicate noise floor of every measured point of the sweeps (one rule: asphalt_dem.replicates)."""
    sp = ds.specimens
    T = np.concatenate([np.full(ms.frequency_Hz.size, ms.temperature_C) for ms in sp])
    f = np.concatenate([ms.frequency_Hz for ms in sp])
    G = np.concatenate([ms.modulus for ms in sp])
    d = np.concatenate([ms.phase_deg for ms in sp])
    rep = np.concatenate([[ms.replicate] * ms.frequency_Hz.size for ms in sp])
    cond = {c: np.concatenate([np.full(ms.frequency_Hz.size, ms.conditions.get(c, math.nan)) for ms in sp])
            for c in ds.condition_names}
    nz = replicates.noise(T, f, G, d, rep, cond)
    groups = [g for g in ds.groups().values() if len(g) >= 2]
    if nz is None:
        return SweepNoise(False, scales=dict(default_scales), alias=alias, modulus_label=label,
                          note="no replicate sweeps (equal temperature and conditions): no noise floor; residuals "
                               "weighted by default scales and acceptance by BIC alone")
    sd = {component: max(nz["G_sd_pct"], min_scale[component]), "phase": max(nz["phase_sd_deg"], min_scale["phase"])}
    return SweepNoise(True, scales=sd, dof=max(int(nz["n_points"]) - int(nz["n_groups"]), 1), n_groups=len(groups),
                      n_specimens=sum(len(g) for g in groups), G_star_pct=float(nz["G_star_pct"]),
                      phase_deg=float(nz["phase_deg"]), n_points=int(nz["n_points"]), alias=alias,
                      modulus_label=label)


class SweepTest(VirtualTest):
    """A virtual frequency-sweep test against measured sweeps (module docstring); subclasses set the names below
    and implement ``read``, ``settings``, ``simulate``, ``load_start``."""

    measures = ("G_star_pct", "phase_deg")
    base = ("stiffness", "viscosity")
    #: a run is deterministic and smooth in its parameters: no jitter probe, Levenberg–Marquardt calibration
    jittery = False
    calibration_method = "lm"
    what = "sweeps"
    #: the modulus residual component, the result's (and measured) modulus key, its label, unit and the test's title
    component = "G_star"
    modulus_key = "G_star_Pa"
    label = "|G*|"
    unit = "Pa"
    title = "virtual sweep"
    #: the verdict's words: the sweeps' name, what the calibrated base is, what a sweep loads
    sweep_name = "frequency"
    explains = "the calibrated model"
    loaded = "linear viscoelastic"
    #: the error measure's other name (``E_star_pct`` on a dynamic-modulus test), or ""
    alias = ""
    default_scales = {"G_star": 3.0, "phase": 1.0}
    min_scale = {"G_star": 0.3, "phase": 0.05}
    #: the matched start's secant steps on the mean log modulus (1 where |M*| ∝ the stiffness factor exactly)
    start_steps = 1
    #: … and the mean |ln ratio| at which it stops
    start_tol = 2e-3

    def __init__(self, itt_options=None, **kw):
        self.options = dict(kw)

    @property
    def components(self):
        return (self.component, "phase")

    def residual_parts(self, ms, result):
        """``MOD``: 100·ln(|M*|sim/|M*|meas) and ``phase``: δsim − δmeas (°), at the simulated points."""
        i = ms.sim_index
        return {self.component: 100.0 * np.log(np.asarray(result[self.modulus_key], float) / ms.modulus[i]),
                "phase": np.asarray(result["phase_deg"], float) - ms.phase_deg[i]}

    def residuals(self, ms, result, scales):
        parts = self.residual_parts(ms, result)
        return np.concatenate([parts[c] / scales[c] for c in self.components])

    def specimen_errors(self, ms, result):
        i = ms.sim_index
        c, key = self.component, self.modulus_key
        Gs = np.asarray(result[key], float)
        ds_ = np.asarray(result["phase_deg"], float)
        rel = 100.0 * (Gs / ms.modulus[i] - 1.0)
        dd = ds_ - ms.phase_deg[i]
        return {"specimen": ms.specimen, "replicate": ms.replicate, "temperature_C": ms.temperature_C,
                f"{c}_pct": float(np.mean(np.abs(rel))), "phase_deg": float(np.mean(np.abs(dd))),
                f"{c}_bias_pct": float(100.0 * np.mean(np.log(Gs / ms.modulus[i]))),
                "phase_bias_deg": float(np.mean(dd)),
                "points": [{"frequency_Hz": float(f), f"measured_{key}": float(gm), f"simulated_{key}": float(g),
                            "measured_phase_deg": float(pm), "simulated_phase_deg": float(p)}
                           for f, gm, g, pm, p in zip(ms.frequency_Hz[i], ms.modulus[i], Gs, ms.phase_deg[i], ds_)]}

    def errors(self, ds, results):
        """``G_star_pct`` = mean |sim − meas|/meas × 100 (on the test's modulus) and ``phase_deg`` = mean
        |δsim − δmeas| over every simulated point (the rheology fit's measures; ``alias`` the same number)."""
        per = [self.specimen_errors(ms, r) for ms, r in zip(ds.specimens, results)]
        rel, dd = [], []
        for ms, r in zip(ds.specimens, results):
            i = ms.sim_index
            rel.extend(np.abs(100.0 * (np.asarray(r[self.modulus_key], float) / ms.modulus[i] - 1.0)).tolist())
            dd.extend(np.abs(np.asarray(r["phase_deg"], float) - ms.phase_deg[i]).tolist())
        out = {"G_star_pct": float(np.mean(rel)), "phase_deg": float(np.mean(dd))}
        if self.alias:
            out[self.alias] = out["G_star_pct"]
        return out, per

    def noise(self, ds):
        return sweep_noise(ds, self.component, self.default_scales, self.min_scale, self.alias, self.label)

    def n_units(self, ds):
        """The ladder's independent units: every simulated point's modulus and phase. The ITT counts specimens ×
        components, because a bonded specimen's points share its crack path; a sweep's points share only the
        specimen's vertical modulus factor (gap, trimming, a prism's air voids), which no condition effect fits
        sweep by sweep, and the Wald and F gates on the sweep-clustered covariance carry it. Counted per sweep ×
        component (12 units on 6 sweeps), a ±6 % |G*| trend with ageing at ~1.5 % replicate scatter was never
        named on 8 seeds (ΔBIC −1.4 to −2.7 against the margin −6: the phase component, at its scatter, holds half
        the units whatever the effect explains)."""
        return int(sum(ms.sim_index.size for ms in ds.specimens) * len(self.components))

    def matched_start(self, problem, model, theta0, log=None, desc="calibrate"):
        """The start's moment match on the mean log modulus: ln s −= mean ln(|M*|sim/|M*|meas) / k, k the response's
        log slope in the ``stiffness`` factor — 1 at the first step (exact where |M*| ∝ s: the DSR's mastic), then
        the secant through the runs so far (a mixture's elastic aggregates make k < 1), for ``start_steps`` steps or
        until the mean log ratio is below ``start_tol``; one run per sweep per step. Returns (θ, Point at θ, Point at
        θ0) as :func:`diagnose.dem.fitting.scaling_start` does."""
        th = np.array(theta0, float)
        p0 = problem.evaluate(model, [th], desc=f"{desc}: start")[0]
        problem.start_trail = [{"theta": model.public(th), "rss": p0.rss}]
        if not p0.ok or "stiffness" not in model.names:
            return th, p0, p0
        js = model.names.index("stiffness")
        lo, hi = model.bounds()

        def mean_ln(pt):
            return float(np.mean(np.concatenate([self.residual_parts(ms, r)[self.component]
                                                 for ms, r in zip(problem.ds.specimens, pt.results)]))) / 100.0

        best, cur, m, k = p0, p0, mean_ln(p0), 1.0
        for it in range(self.start_steps):
            if abs(m) < self.start_tol:
                break
            t = cur.theta.copy()
            t[js] -= m / k
            t = np.clip(t, lo, hi)
            if t[js] == cur.theta[js]:
                break
            pt = problem.evaluate(model, [t], desc=f"{desc}: matched start" + (f" {it + 1}" if it else ""))[0]
            if not pt.ok:
                break
            mn = mean_ln(pt)
            problem.start_trail.append({"theta": model.public(t), "rss": pt.rss, "mean_ln_modulus_ratio": -m})
            if log:
                log(f"{desc}: matched start {model.public(t)}: mean ln {self.label} ratio {m:+.3f} -> {mn:+.3f}, "
                    f"RSS {pt.rss:.4g}")
            slope = (mn - m) / (t[js] - cur.theta[js])
            k = slope if 0.05 < slope < 5.0 else k
            if pt.rss < best.rss:
                best = pt
            cur, m = pt, mn
        return best.theta.copy(), best, p0

    def inputs_sweeps(self, ds):
        """The JSON's account of the sweeps and their DEM specimens."""
        return {"sweeps": {ms.specimen: {"replicate": ms.replicate, "temperature_C": ms.temperature_C,
                                         "conditions": ms.conditions, "n_measured": int(ms.frequency_Hz.size),
                                         "simulated_frequencies_Hz": [float(f) for f in ms.sim_frequencies],
                                         "measured_strain_pct": ([float(x) for x in np.unique(np.round(ms.strain * 100, 4))
                                                                  if np.isfinite(x)])}
                           for ms in ds.specimens},
                "specimens": {ms.specimen: {"path": ms.spec_path, "content_hash": ms.spec_hash,
                                            "n_particles": int(ms.spec.n)} for ms in ds.specimens}}

    def summary(self, error, noise=None):
        """One line of the error measures (and the scatter)."""
        s = f"{self.label} error {error['G_star_pct']:.2f} %, phase {error['phase_deg']:.2f}°"
        if noise is not None and noise.available:
            s += f" (replicate scatter {noise.G_star_pct:.2f} %, {noise.phase_deg:.2f}°)"
        return s

    def verdict(self, d):
        from .sweep_report import verdict

        return verdict(d)

    def write_report(self, d, out_dir):
        from .sweep_report import write_report

        return write_report(d, out_dir)

    def plot_overlay(self, ds, results, path, title):
        from .sweep_report import plot_overlay

        return plot_overlay(ds, results, path, title)


def make_sweep_set(test, ds, start_params, runner, *, tokens=(), values=None, scatter=0.02, point_scatter=0.005,
                   phase_scatter_deg=0.2, seed=0, path=None):
    """Engine-made "measured" sweeps with a planted model, on the dataset ``ds`` of placeholder sweeps (their
    replicate ids, temperatures, frequencies, conditions and DEM specimens attached): each runs ``test`` with the
    start parameters changed by the planted model (``tokens``/``values``, fitted units), then its modulus is
    multiplied by exp(ε_s + ε_p) — ε_s ~ N(0, ``scatter``) per sweep (a specimen's own vertical factor, the scatter
    no DEM specimen explains), ε_p ~ N(0, ``point_scatter``) per point — and its phase shifted by
    N(0, ``phase_scatter_deg``) per point. Writes the contract's measurement CSV to ``path``; returns (rows, truth)."""
    from asphalt_dem.fileio import atomic_path

    from .fitting import Model
    from .runner import Job

    values = dict(values or {})
    conds = list(ds.condition_names)
    model = Model(list(tokens), ds)
    theta = np.array([values.get(n, p.null) for n, p in zip(model.names, model.params)], float)
    jobs = [Job(ms.spec, ms.spec_hash, model.resolved(start_params, theta, ms.conditions), test.settings(ms),
                test.name) for ms in ds.specimens]
    res = runner.run(jobs, desc=f"make {test.name} set")
    bad = [(ms.replicate, r.get("reason")) for ms, r in zip(ds.specimens, res) if r.get("status") != "ok"]
    if bad:
        raise RuntimeError(f"planted runs refused: {bad}")
    rng = np.random.default_rng(seed)
    rows, eps = [], {}
    key = test.modulus_key
    for ms, r in zip(ds.specimens, res):
        e = float(rng.normal(0.0, scatter)) if scatter > 0 else 0.0
        eps[ms.replicate] = e
        for f, G, d in zip(r["frequency_Hz"], r[key], r["phase_deg"]):
            ep = float(rng.normal(0.0, point_scatter)) if point_scatter > 0 else 0.0
            dp = float(rng.normal(0.0, phase_scatter_deg)) if phase_scatter_deg > 0 else 0.0
            rows.append({"test": test.name, "specimen": ms.replicate, **{c: ms.conditions[c] for c in conds},
                         "temperature_C": float(ms.temperature_C), "frequency_Hz": float(f),
                         key: float(G) * math.exp(e + ep), "phase_deg": min(max(float(d) + dp, 0.0), 90.0)})
    if path is not None:
        cols = ["test", "specimen", *conds, "temperature_C", "frequency_Hz", key, "phase_deg"]
        with atomic_path(path) as tmp, open(tmp, "w") as fh:
            fh.write(",".join(cols) + "\n")
            for row in rows:
                fh.write(",".join(str(row[c]) if isinstance(row[c], str) else f"{row[c]:.10g}" for c in cols) + "\n")
    return rows, {"tokens": list(tokens), "values": values, "specimen_scatter": eps}


def placeholder_sweeps(items, frequencies_Hz, temperature_C, sweep_cls=MeasuredSweep, dataset_cls=SweepDataset,
                       test="dsr"):
    """A dataset of sweeps with nothing measured yet (``items`` = [(replicate id, {condition: value})]), for
    :func:`make_sweep_set`: every frequency simulated."""
    conds = sorted({c for _, cd in items for c in cd})
    n = len(frequencies_Hz)
    ds = dataset_cls(test, [sweep_cls(r, r, float(temperature_C), np.asarray(frequencies_Hz, float), np.ones(n),
                                      np.zeros(n), np.full(n, np.nan), dict(cd), "", []) for r, cd in items], conds)
    for ms in ds.specimens:
        ms.sim_index = np.arange(n)
    return ds
