"""Residuals of a fitted model against measurements, grouped the way the DSR literature reports them.

Error measures (contract): ``G_star_pct`` = mean |model − measured| / measured × 100 (|E*| for dynmod),
``phase_deg`` = mean |model − measured phase|.

* :func:`noise_floor` — the replicate noise floor (the rule: :mod:`asphalt_dem.replicates`): points measured
  at the same temperature, frequency and conditions on different specimens are a replicate group; the scatter of each point about its group mean,
  corrected by sqrt(n/(n−1)) for the mean estimated from the same n points, estimates the error that a
  *perfect* model would show. It is given overall and per frequency band.
* :func:`reduced_log_frequency` and :func:`bands` — low / middle / high band by reduced frequency
  (thirds of the log10 reduced-frequency range covered by the data).
* :func:`residual_table` — per group (band, temperature, specimen, every condition column): mean signed
  and mean absolute residuals of modulus (%) and phase (°), and whether the mean signed residual is
  significant against the noise floor.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from asphalt_dem import replicates

BANDS = ("low", "middle", "high")
#: a group's mean signed residual is "significant" when its t value against the floor exceeds this …
T_SIGNIFICANT = 3.0
#: … and it is larger than this fraction of the noise floor (a practical, not only statistical, size)
SIZE_SIGNIFICANT = 0.5


def errors(measured, model, measured_phase_deg):
    """Contract error measures of a complex-modulus prediction ``model`` (Pa) against measurements."""
    g = np.abs(model)
    ph = np.degrees(np.angle(model))
    return {"G_star_pct": float(np.mean(np.abs(g - measured) / measured) * 100.0),
            "phase_deg": float(np.mean(np.abs(ph - measured_phase_deg)))}


def signed_residuals(sweep, model):
    """Signed residuals measured − model: modulus in percent of the model (100·ln ratio), phase in degrees."""
    g = np.abs(model)
    ph = np.degrees(np.angle(model))
    return 100.0 * np.log(sweep.modulus_Pa / g), sweep.phase_deg - ph


def _round_sig(x, sig=2):
    """A condition value to 2 significant figures: the row label of the residual table (not a grouping)."""
    if not np.isfinite(x) or x == 0:
        return x
    return round(x, sig - 1 - int(math.floor(math.log10(abs(x)))))


def replicate_groups(sweep, exclude=()):
    """Group id per point: the project's one replicate-grouping rule (:mod:`asphalt_dem.replicates`).
    Only groups holding at least two different specimens are replicate groups."""
    return replicates.sweep_groups(sweep, exclude)


@dataclass
class NoiseFloor:
    """Replicate scatter: ``G_star_pct``/``phase_deg`` are mean-absolute (contract measures), ``*_sd`` are
    standard deviations (for t and F tests); ``by_band`` has the same four per band. ``None`` where the
    data hold no replicates."""

    G_star_pct: float | None
    phase_deg: float | None
    G_sd_pct: float | None = None
    phase_sd_deg: float | None = None
    n_groups: int = 0
    n_points: int = 0
    by_band: dict = field(default_factory=dict)

    @property
    def available(self):
        return self.G_star_pct is not None

    def to_json(self):
        return {"G_star_pct": self.G_star_pct, "phase_deg": self.phase_deg, "G_sd_pct": self.G_sd_pct,
                "phase_sd_deg": self.phase_sd_deg, "n_replicate_groups": self.n_groups,
                "n_replicate_points": self.n_points, "by_band": self.by_band}


_floor_stats = replicates.stats


def replicate_deviations(sweep):
    """Per point: deviation from its replicate-group mean (modulus %, phase °), corrected by sqrt(n/(n−1));
    NaN for points without replicates (:func:`asphalt_dem.replicates.deviations`)."""
    return replicates.deviations(sweep.temperature_C, sweep.frequency_Hz, sweep.modulus_Pa, sweep.phase_deg,
                                 sweep.specimen, sweep.conditions)


def noise_floor(sweep, band=None):
    """The replicate noise floor of a sweep, overall and per band (``band``: label per point, optional)."""
    dg, dp, gid = replicate_deviations(sweep)
    ok = np.isfinite(dg)
    if not ok.any():
        return NoiseFloor(None, None)
    s = _floor_stats(dg[ok], dp[ok])
    nf = NoiseFloor(s["G_star_pct"], s["phase_deg"], s["G_sd_pct"], s["phase_sd_deg"],
                    n_groups=int(len(np.unique(gid[ok]))), n_points=int(ok.sum()))
    if band is not None:
        for b in BANDS:
            m = ok & (band == b)
            st = _floor_stats(dg[m], dp[m])
            if st is not None:
                nf.by_band[b] = st
    return nf


def reduced_log_frequency(sweep, fit=None):
    """log10 of the reduced frequency (Hz) at the fit's reference temperature.

    Uses the fit's WLF constants (``C1``, ``C2_K`` and the reference temperature) when the model has
    ``tts``; without them, the log frequency itself (a single temperature, or no shift known).
    """
    logf = np.log10(sweep.frequency_Hz)
    if fit is None:
        return logf
    if hasattr(fit, "log_shift"):
        return logf + np.asarray(fit.log_shift(sweep), float)
    p = getattr(fit, "params", {}) or {}
    c1, c2 = p.get("C1"), p.get("C2_K")
    tref = getattr(fit, "tref_C", None)
    if tref is None:
        tref = p.get("tref_C", p.get("Tref_C"))
    if c1 is None or c2 is None or tref is None:
        return logf
    from rheology.isotherms import wlf

    den = c2 + sweep.temperature_C - tref
    with np.errstate(divide="ignore", invalid="ignore"):
        log_at = np.where(np.abs(den) > 1e-9, wlf(sweep.temperature_C, tref, c1, c2), 0.0)
    return logf + log_at


def bands(log_fr):
    """'low' / 'middle' / 'high' per point: thirds of the log reduced-frequency range."""
    lo, hi = float(np.min(log_fr)), float(np.max(log_fr))
    if hi - lo < 1e-12:
        return np.array(["middle"] * len(log_fr), dtype=object)
    e1, e2 = lo + (hi - lo) / 3.0, lo + 2.0 * (hi - lo) / 3.0
    out = np.where(log_fr < e1, "low", np.where(log_fr < e2, "middle", "high"))
    return out.astype(object)


def band_edges(log_fr):
    lo, hi = float(np.min(log_fr)), float(np.max(log_fr))
    return lo, lo + (hi - lo) / 3.0, lo + 2.0 * (hi - lo) / 3.0, hi


def _group_rows(labels, rg, rp, floor, order=None):
    rows = []
    sd_g = floor.G_sd_pct if floor.available else None
    sd_p = floor.phase_sd_deg if floor.available else None
    mabs_g = floor.G_star_pct if floor.available else None
    mabs_p = floor.phase_deg if floor.available else None
    keys = order if order is not None else sorted(set(labels), key=lambda v: (str(type(v)), v))
    for key in keys:
        m = labels == key
        n = int(m.sum())
        if n == 0:
            continue
        mg, mp = float(rg[m].mean()), float(rp[m].mean())
        row = {"group": key if not isinstance(key, np.generic) else key.item(), "n": n,
               "G_mean_pct": mg, "G_abs_pct": float(np.abs(rg[m]).mean()),
               "phase_mean_deg": mp, "phase_abs_deg": float(np.abs(rp[m]).mean())}
        if sd_g is not None:
            tg = mg / (sd_g / math.sqrt(n)) if sd_g > 0 else math.inf
            tp = mp / (sd_p / math.sqrt(n)) if sd_p > 0 else math.inf
            row["G_t"], row["phase_t"] = float(tg), float(tp)
            row["G_significant"] = bool(abs(tg) > T_SIGNIFICANT and abs(mg) > SIZE_SIGNIFICANT * mabs_g)
            row["phase_significant"] = bool(abs(tp) > T_SIGNIFICANT and abs(mp) > SIZE_SIGNIFICANT * mabs_p)
        rows.append(row)
    return rows


def residual_table(sweep, model, floor, log_fr=None):
    """Residual summaries of ``model`` (complex Pa per point) grouped by band, temperature, specimen and
    every condition column. Returns ``{"band": rows, "temperature_C": rows, "specimen": rows,
    "condition:COL": rows}``; each row: group, n, mean signed/absolute residuals, t and significance."""
    rg, rp = signed_residuals(sweep, model)
    if log_fr is None:
        log_fr = np.log10(sweep.frequency_Hz)
    band = bands(log_fr)
    out = {"band": _group_rows(band, rg, rp, floor, order=BANDS),
           "temperature_C": _group_rows(np.round(sweep.temperature_C, 1), rg, rp, floor),
           "specimen": _group_rows(np.asarray([str(s) for s in sweep.specimen], dtype=object), rg, rp, floor)}
    for col, v in sweep.conditions.items():
        f = v[np.isfinite(v)]
        if f.size == 0 or np.ptp(f) == 0:
            continue
        lab = np.array([_round_sig(float(x)) for x in v])
        out[f"condition:{col}"] = _group_rows(lab, rg, rp, floor)
    return out


def significant_patterns(table):
    """Human-readable list of the significant group residuals in a :func:`residual_table`."""
    out = []
    for by, rows in table.items():
        for r in rows:
            if r.get("G_significant"):
                out.append({"by": by, "group": r["group"], "quantity": "modulus", "mean": r["G_mean_pct"],
                            "unit": "%", "t": r["G_t"]})
            if r.get("phase_significant"):
                out.append({"by": by, "group": r["group"], "quantity": "phase", "mean": r["phase_mean_deg"],
                            "unit": "°", "t": r["phase_t"]})
    return out
