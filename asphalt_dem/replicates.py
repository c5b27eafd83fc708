"""The one replicate-grouping rule and the noise floor it gives (fit, diagnose, dsr and the samples use it).

**Replicates** are measurements of the same thing: points at the same temperature, frequency and
conditions. "The same" is decided step by step, each step inside the groups of the one before, by
splitting sorted values where two neighbours are further apart than a tolerance:

1. temperature within ``T_TOL_C`` (0.1 °C),
2. frequency within ``F_TOL`` (0.5 %, relative) inside each temperature,
3. each condition column within ``COND_TOL`` (5 %, relative to the larger magnitude; 0 only equals
   0) inside each (temperature, frequency) group.

Step 3 inside the groups (not over the whole column) is what keeps a *measured* strain (replicates at
0.0701 and 0.0712 %) together while a strain *series* (0.1, 0.2, 0.5 %) or a RAP series (0, 10, 20 %)
stays apart. No rounding to bins, so no group is cut at a bin edge.

A group is a **replicate group** when it holds at least two different specimens. The **noise floor**
is the scatter of the points of replicate groups about their group mean: ``G_star_pct`` and
``phase_deg`` the mean absolute deviation (the contract's error measures), ``G_sd_pct`` and
``phase_sd_deg`` the standard deviation (for t and F tests). Modulus deviations are 100·ln(|G*|/mean of
ln) (≈ %); each deviation is multiplied by √(n/(n−1)) so a group of n estimates the scatter of one
measurement, not of one measurement about a mean that contains it.
"""
from __future__ import annotations

import math

import numpy as np

T_TOL_C = 0.1
F_TOL = 0.005
COND_TOL = 0.05
#: an error within this factor of the noise floor is "at the replicate scatter" (the verdicts of ``diagnose``
#: and ``diagnose --dem``, and the DEM ladder's stop)
AT_SCATTER = 1.3


def _split(values, within, close):
    """Labels (0…) such that points of one ``within`` group whose sorted values chain with ``close``
    (a function of the two neighbouring values) share a label; labels ascend with (within, value)."""
    v = np.asarray(values, float)
    w = np.asarray(within, np.int64)
    n = v.size
    if n == 0:
        return np.zeros(0, np.int64)
    o = np.lexsort((v, w))
    vs, ws = v[o], w[o]
    new = np.ones(n, bool)
    new[1:] = (ws[1:] != ws[:-1]) | ~close(vs[:-1], vs[1:])
    lab = np.empty(n, np.int64)
    lab[o] = np.cumsum(new) - 1
    return lab


def _abs_close(tol):
    return lambda a, b: np.abs(b - a) <= tol


def _rel_close(tol):
    def close(a, b):
        with np.errstate(invalid="ignore"):
            return (np.abs(b - a) <= tol * np.maximum(np.abs(a), np.abs(b))) | (a == b) | (np.isnan(a) & np.isnan(b))
    return close


def frequency_groups(frequency_Hz, within=None):
    """Group ids of frequencies within ``F_TOL`` of each other (inside ``within`` groups when given);
    ids ascend with frequency."""
    f = np.asarray(frequency_Hz, float)
    w = np.zeros(f.size, np.int64) if within is None else within
    return _split(np.log(f), w, _abs_close(math.log1p(F_TOL)))


def groups(temperature_C, frequency_Hz, conditions=None):
    """Group id per point by the rule above (``conditions``: {name: values per point})."""
    T = np.asarray(temperature_C, float)
    g = _split(T, np.zeros(T.size, np.int64), _abs_close(T_TOL_C))
    g = frequency_groups(frequency_Hz, g)
    for name in sorted(conditions or {}):
        g = _split(np.asarray(conditions[name], float), g, _rel_close(COND_TOL))
    return g


def sweep_groups(sweep, exclude=()):
    """:func:`groups` of an :class:`asphalt_dem.measurements.Sweep` (condition columns in ``exclude`` left out)."""
    return groups(sweep.temperature_C, sweep.frequency_Hz,
                  {c: v for c, v in sweep.conditions.items() if c not in exclude})


def deviations(temperature_C, frequency_Hz, modulus, phase_deg, specimen, conditions=None):
    """Per point: (modulus deviation in 100·ln units, phase deviation in °, group id), each deviation from
    its replicate-group mean × √(n/(n−1)); NaN for points outside a replicate group."""
    gid = groups(temperature_C, frequency_Hz, conditions)
    lg = 100.0 * np.log(np.asarray(modulus, float))
    ph = np.asarray(phase_deg, float)
    spec = np.asarray(specimen).astype(str)
    dg = np.full(lg.size, np.nan)
    dp = np.full(lg.size, np.nan)
    o = np.argsort(gid, kind="stable")
    cut = np.flatnonzero(np.diff(gid[o])) + 1
    for idx in np.split(o, cut):
        if idx.size < 2 or len(set(spec[idx])) < 2:
            continue
        c = math.sqrt(idx.size / (idx.size - 1.0))
        dg[idx] = (lg[idx] - lg[idx].mean()) * c
        dp[idx] = (ph[idx] - ph[idx].mean()) * c
    return dg, dp, gid


def stats(dg, dp):
    """The four floor numbers of deviations (NaN-free arrays); ``None`` for none."""
    if dg.size == 0:
        return None
    return {"G_star_pct": float(np.mean(np.abs(dg))), "phase_deg": float(np.mean(np.abs(dp))),
            "G_sd_pct": float(np.sqrt(np.mean(dg ** 2))), "phase_sd_deg": float(np.sqrt(np.mean(dp ** 2))),
            "n_points": int(dg.size)}


def noise(temperature_C, frequency_Hz, modulus, phase_deg, specimen, conditions=None):
    """The noise floor: ``stats`` plus ``n_groups`` (replicate groups); ``None`` without replicates."""
    dg, dp, gid = deviations(temperature_C, frequency_Hz, modulus, phase_deg, specimen, conditions)
    ok = np.isfinite(dg)
    s = stats(dg[ok], dp[ok])
    if s is not None:
        s["n_groups"] = int(np.unique(gid[ok]).size)
    return s


def sweep_noise(sweep):
    """:func:`noise` of a Sweep (every condition column a grouping key)."""
    return noise(sweep.temperature_C, sweep.frequency_Hz, sweep.modulus_Pa, sweep.phase_deg, sweep.specimen,
                 sweep.conditions)


def average_by_frequency(frequency_Hz, modulus, phase_deg):
    """Replicates averaged per frequency group (one isotherm): (f geometric mean, |G*| geometric mean,
    δ mean), ascending in frequency."""
    f = np.asarray(frequency_Hz, float)
    grp = frequency_groups(f)
    n = int(grp.max()) + 1 if grp.size else 0
    cnt = np.bincount(grp, minlength=n)
    fm = np.exp(np.bincount(grp, np.log(f), n) / cnt)
    Gm = np.exp(np.bincount(grp, np.log(np.asarray(modulus, float)), n) / cnt)
    dm = np.bincount(grp, np.asarray(phase_deg, float), n) / cnt
    return fm, Gm, dm
