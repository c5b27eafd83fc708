"""diagnose: hold a model against every test of a material, find the missing effect, add it, repeat.

:func:`diagnose` is the one-shot function (the CLI and the demo call it); it returns a
:class:`Diagnosis` whose :meth:`Diagnosis.to_json` is the contract's JSON.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from asphalt_dem.fileio import finite_json
from asphalt_dem.errors import InputError

from . import library, ranking
from .ranking import predict
from .residuals import bands, noise_floor, reduced_log_frequency, residual_table, significant_patterns

#: the data must hold at least this many values (|G*| and phase of each point) per model parameter
VALUES_PER_PARAM = 2
#: … and this many degrees of freedom left over, to judge a fit at all
MIN_DOF = 4


def _rheology():
    import rheology

    return rheology


def _kk_groups(sweep):
    """Index arrays of the sub-sweeps that are each one material: one specimen at one set of conditions.

    rheology's kk_check fits one spectrum per isotherm; specimens or condition levels that differ
    genuinely (a RAP series, a strain series, a stiffer replicate) must not be pooled into it.
    """
    keys = {}
    for k in range(sweep.n):
        key = (str(sweep.specimen[k]), *(round(float(v[k]), 6) if np.isfinite(v[k]) else None
                                         for v in sweep.conditions.values()))
        keys.setdefault(key, []).append(k)
    return [(key, np.asarray(idx)) for key, idx in keys.items()]


def _kk_check(sweep, where):
    """Rheology's Kramers–Kronig check on each specimen × condition sub-sweep; InputError when one fails."""
    try:
        from rheology import kk_check
    except ImportError:
        return {"checked": False, "reason": "rheology has no kk_check"}
    groups = _kk_groups(sweep)
    bad, checked = [], 0
    for key, idx in groups:
        res = kk_check(sweep.subset(idx))
        ok = getattr(res, "ok", None)
        if ok is None:
            ok = bool(res)
        checked += 1
        if not ok:
            label = f"specimen {key[0]}" + "".join(f", {c} = {v:g}" for c, v in zip(sweep.conditions, key[1:])
                                                   if v is not None)
            bad.append(f"{label}: {getattr(res, 'message', res)}")
    if bad:
        raise InputError(f"the data fail the Kramers–Kronig check ({'; '.join(bad[:3])}"
                         f"{f'; and {len(bad) - 3} more' if len(bad) > 3 else ''}): no linear-viscoelastic model "
                         "can follow them, so diagnose cannot say which effect is missing",
                         path=where, field="G_star_pct/phase_deg".replace("pct", "Pa"),
                         fix="check the phase sign/units and the modulus units, and remove points measured "
                             "outside the linear range or with instrument compliance problems")
    return {"checked": True, "ok": True, "n_subsets": checked,
            "message": "consistent: a non-negative relaxation spectrum follows every isotherm of every "
                       "specimen and condition level"}


def check_size(sweep, model, where, model_string):
    k = len(model.param_names)
    need = VALUES_PER_PARAM * k + MIN_DOF
    have = 2 * sweep.n
    if have < need:
        raise InputError(f"the dataset is too small for model '{model_string}': {sweep.n} points "
                         f"({have} values, |G*| and phase) for {k} parameters; the data cannot support "
                         f"a fit, let alone tell which effect is missing (need at least "
                         f"{math.ceil(need / 2)} points)", path=where, field="rows",
                         fix=f"measure more frequencies/temperatures, or start from a simpler model "
                             f"than '{model_string}'")


@dataclass
class Diagnosis:
    start_model: str
    noise: object
    steps: list
    final_fit: object
    start_fit: object
    sweep: object
    band: np.ndarray
    log_fr: np.ndarray
    tables: dict = field(default_factory=dict)
    patterns: dict = field(default_factory=dict)
    mscr: dict | None = None
    kk: dict = field(default_factory=dict)
    verdict: str = ""
    wall_s: float = 0.0
    files: list = field(default_factory=list)

    @property
    def missing(self):
        return [s.accepted for s in self.steps if s.accepted]

    @property
    def final_model(self):
        return self.steps[-1].model

    @property
    def final_error(self):
        return self.steps[-1].error

    def summary(self):
        """One line: start → final model, what is missing, the error fall against the replicate scatter."""
        e = self.final_error
        return (f"{self.start_model} -> {self.final_model}: missing {self.missing or 'nothing'}; "
                f"|G*| error {self.steps[0].error['G_star_pct']:.2f} -> {e['G_star_pct']:.2f} %, "
                f"phase {self.steps[0].error['phase_deg']:.2f} -> {e['phase_deg']:.2f}°"
                + (f" (replicate scatter {self.noise.G_star_pct:.2f} %, {self.noise.phase_deg:.2f}°)"
                   if self.noise.available else ""))

    def to_json(self):
        """The contract's diagnose JSON (extended); non-finite numbers become null."""
        return _finite(self._json())

    def _json(self):
        nf = self.noise.to_json()
        return {"start_model": self.start_model,
                "noise": nf,
                "steps": [s.to_json() for s in self.steps],
                "missing": self.missing,
                "final_model": self.final_model,
                "final_error": self.final_error,
                "final_params": dict(self.final_fit.params),
                "n_points": int(self.sweep.n),
                "test": self.sweep.test,
                "residuals": {"start": self.tables.get("start"), "final": self.tables.get("final")},
                "significant": self.patterns,
                "kramers_kronig": self.kk,
                "mscr": self.mscr,
                "verdict": self.verdict,
                "files": [str(f) for f in self.files],
                "wall_s": round(self.wall_s, 3)}


_finite = finite_json  # (one sanitiser for every result JSON: asphalt_dem.fileio)


def _fit(sweep, model_string, init, seed, tref_C, n_starts=None):
    """rheology.fit, with floating-point warnings of runaway trial parameters silenced (a trial viscosity
    of 1e300 Pa·s overflows harmlessly; under ``-W error`` it would otherwise abort a refit)."""
    import warnings

    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore", RuntimeWarning)
        return _fit_raw(sweep, model_string, init, seed, tref_C, n_starts)


def _fit_raw(sweep, model_string, init, seed, tref_C, n_starts=None):
    rh = _rheology()
    m = rh.parse_model(model_string, sweep, tref_C=tref_C)
    if n_starts is not None:
        return rh.fit(sweep, m, tref_C=tref_C, seed=seed, init=init, n_starts=n_starts)
    return rh.fit(sweep, m, tref_C=tref_C, seed=seed, init=init)


def check_options(refit_top, max_steps, exclude=()):
    """InputError for a ladder option out of range or an excluded effect the library does not know."""
    if refit_top < 1:
        raise InputError("must be at least 1", field="--refit-top", fix="use --refit-top 3")
    if max_steps < 0:
        raise InputError("must be 0 or more", field="--max-steps", fix="use --max-steps 6")
    known = library.effects()
    for x in exclude:
        if x.split(":", 1)[0] not in known:
            raise InputError(f"unknown effect '{x}'", field="--exclude", fix=f"known effects: {', '.join(sorted(known))}")


def diagnose(data, model, *, refit_top=3, max_steps=6, seed=0, tref_C=None, exclude=(), log=None,
             check_kk=True):
    """Diagnose ``model`` (a model string such as ``burgers+tts``) against ``data``.

    ``data``: paths of measurement CSVs (several tests of one material: a sweep plus MSCR …), a
    :class:`asphalt_dem.measurements.Measurements`, or a single Sweep. Small dense algebra runs on one
    BLAS thread meanwhile (:mod:`asphalt_dem.blas`). ``refit_top`` < 1, ``max_steps`` < 0 or an unknown
    name in ``exclude``: :class:`InputError` naming the option.
    """
    from asphalt_dem.blas import single_thread

    check_options(refit_top, max_steps, exclude)
    with single_thread():
        return _diagnose(data, model, refit_top=refit_top, max_steps=max_steps, seed=seed, tref_C=tref_C,
                         exclude=exclude, log=log, check_kk=check_kk)


def _diagnose(data, model, *, refit_top, max_steps, seed, tref_C, exclude, log, check_kk):
    from asphalt_dem import measurements as M

    t0 = time.perf_counter()
    if isinstance(data, M.Measurements):
        meas = data
    elif isinstance(data, M.Sweep):
        meas = M.Measurements(sweeps={data.test: data})
    else:
        paths = [data] if isinstance(data, (str, Path)) else list(data)
        meas = M.load(paths)
    where = ", ".join(map(str, meas.files)) or None
    sweep = meas.sweep
    rh = _rheology()
    library.check_effect_columns(model, sweep, path=where)
    m0 = rh.parse_model(model, sweep)
    check_size(sweep, m0, where, model)
    kk = _kk_check(sweep, where) if check_kk else {"checked": False, "reason": "switched off"}

    def fit_fn(sw, mstr, init, n_starts=None):
        return _fit(sw, mstr, init, seed, tref_C, n_starts)

    fit0 = _fit(sweep, model, None, seed, tref_C)
    log_fr = reduced_log_frequency(sweep, fit0)
    band = bands(log_fr)
    floor = noise_floor(sweep, band)
    w = ranking.weights_for(floor, sweep, predict(fit0, sweep))
    steps = ranking.run_ladder(sweep, fit0, model, fit_fn, rh.parse_model, w, refit_top=refit_top,
                               max_steps=max_steps, exclude=exclude, log=log)
    final = steps[-1].fit
    tables = {"start": residual_table(sweep, predict(fit0, sweep), floor, log_fr),
              "final": residual_table(sweep, predict(final, sweep), floor, log_fr)}
    patterns = {"start": significant_patterns(tables["start"]), "final": significant_patterns(tables["final"])}
    d = Diagnosis(model, floor, steps, final, fit0, sweep, band, log_fr, tables, patterns, kk=kk)
    if meas.mscr is not None:
        from .mscr_check import compare_mscr

        d.mscr = compare_mscr(meas.mscr, {"start": fit0, "final": final})
    from .verdict import verdict

    d.verdict = verdict(d)
    d.wall_s = time.perf_counter() - t0
    return d
