"""Multiple Stress Creep Recovery (ASTM D7405) predicted from a fitted linear-viscoelastic model.

Protocol: ``n_cycles`` cycles of 1 s creep at constant shear stress and 9 s recovery at zero stress,
first at 0.1 kPa then at 3.2 kPa, back to back (20 cycles, 200 s).  The strain follows from
Boltzmann superposition of the creep compliance at the test temperature (reduced time t/a_T from
the model's TTS shift): ε(t) = Σ_k Δσ_k J(t − t_k).  Per cycle (strain ε0 at its start, εc at the
end of creep, εr at the end of recovery): ε1 = εc − ε0, ε10 = εr − ε0, recovery
R = (ε1 − ε10)/ε1 × 100 and Jnr = ε10/σ (1/kPa); each averaged over the cycles of a level, as the
standard does.  A linear model gives (almost) the same R and Jnr at both stresses; the measured
drop from 0.1 to 3.2 kPa is non-linearity that an LVE fit cannot show (see docs/rheology.md).
"""
from __future__ import annotations

import numpy as np

from . import timedomain as td


def stress_history(stress_kPa=(0.1, 3.2), n_cycles=10, t_creep=1.0, t_recovery=9.0):
    """(times of stress steps, stress jumps in Pa, cycle start times, cycle levels in kPa)."""
    steps_t, steps_ds, starts, levels = [], [], [], []
    t = 0.0
    for s in stress_kPa:
        for _ in range(n_cycles):
            starts.append(t)
            levels.append(float(s))
            steps_t += [t, t + t_creep]
            steps_ds += [s * 1e3, -s * 1e3]
            t += t_creep + t_recovery
    return np.array(steps_t), np.array(steps_ds), np.array(starts), np.array(levels)


def strain(J, times, steps_t, steps_ds):
    """ε(times) by superposition of the creep compliance function ``J`` (vectorised over t)."""
    times = np.asarray(times, float)
    dt = times[:, None] - steps_t[None, :]
    on = dt > 0
    vals = np.zeros_like(dt)
    if on.any():
        u, inv = np.unique(dt[on], return_inverse=True)
        vals[on] = J(u)[inv]
    return np.sum(vals * steps_ds[None, :], axis=1)


def analyse(eps_at, starts, levels, t_creep=1.0, t_recovery=9.0):
    """ASTM D7405 R (%) and Jnr (1/kPa) per level from a strain function eps_at(times)."""
    t0 = starts
    e0, ec, er = eps_at(t0), eps_at(t0 + t_creep), eps_at(t0 + t_creep + t_recovery)
    e1, e10 = ec - e0, er - e0
    R = (e1 - e10) / e1 * 100.0
    Jnr = e10 / levels
    out = []
    for s in dict.fromkeys(levels.tolist()):
        m = levels == s
        out.append({"stress_kPa": s, "recovery_pct": float(np.mean(R[m])), "Jnr_1_kPa": float(np.mean(Jnr[m])),
                    "recovery_pct_cycles": R[m].tolist(), "Jnr_1_kPa_cycles": Jnr[m].tolist()})
    return out


def predict(fit_or_model, theta=None, stress_kPa=(0.1, 3.2), temperature_C=64.0, n_cycles=10,
            t_creep=1.0, t_recovery=9.0, conditions=None, specimen=None, method="auto", curve=False):
    """Predicted MSCR: {"levels": [{stress_kPa, recovery_pct, Jnr_1_kPa, …}], "method", …}."""
    model, th = td._model_theta(fit_or_model, theta)
    steps_t, steps_ds, starts, levels = stress_history(stress_kPa, n_cycles, t_creep, t_recovery)

    def J(t):
        return td.creep(model, t, th, temperature_C=temperature_C, conditions=conditions, specimen=specimen,
                        method=method)

    def eps_at(times):
        return strain(J, times, steps_t, steps_ds)

    out = {"model": model.string, "temperature_C": float(temperature_C),
           "method": td.creep_method(model, th) if method == "auto" else method,
           "levels": analyse(eps_at, starts, levels, t_creep, t_recovery)}
    if curve:
        tt = np.linspace(0.0, starts[-1] + t_creep + t_recovery, 2001)
        out["time_s"] = tt.tolist()
        out["strain"] = eps_at(tt).tolist()
    return out


def measured_summary(mscr):
    """Mean measured R and Jnr per stress level (replicates averaged) from a Measurements.mscr, with the
    replicates' standard deviations (``recovery_sd``, ``Jnr_sd``; None for one replicate). Stress levels
    equal to 6 decimals are one level."""
    out = []
    for s in sorted(set(np.round(mscr.stress_kPa, 6).tolist())):
        m = np.isclose(mscr.stress_kPa, s)
        r, j, n = mscr.recovery_pct[m], mscr.Jnr_1_kPa[m], int(m.sum())
        out.append({"stress_kPa": float(s), "recovery_pct": float(np.mean(r)), "Jnr_1_kPa": float(np.mean(j)),
                    "n": n, "temperature_C": float(np.mean(mscr.temperature_C[m])),
                    "recovery_sd": float(r.std(ddof=1)) if n > 1 else None,
                    "Jnr_sd": float(j.std(ddof=1)) if n > 1 else None})
    return out


def matching_level(measured, stress_kPa):
    """The measured summary (:func:`measured_summary` row) at ``stress_kPa``, or None."""
    mm = [m for m in measured or () if abs(m["stress_kPa"] - stress_kPa) < 1e-9]
    return mm[0] if mm else None


def compare(pred_levels, measured):
    """Predicted against measured R and Jnr, one row per predicted stress level that was measured."""
    out = []
    for lv in pred_levels:
        m = matching_level(measured, lv["stress_kPa"])
        if m is not None:
            out.append({"stress_kPa": lv["stress_kPa"],
                        "recovery_pct_predicted": lv["recovery_pct"], "recovery_pct_measured": m["recovery_pct"],
                        "Jnr_1_kPa_predicted": lv["Jnr_1_kPa"], "Jnr_1_kPa_measured": m["Jnr_1_kPa"],
                        "Jnr_ratio": lv["Jnr_1_kPa"] / m["Jnr_1_kPa"]})
    return out


def from_sweep(sweep, model, measured=None, *, temperature_C=64.0, stress_kPa=(0.1, 3.2), n_cycles=10,
               objective="default", tref_C=None, curve=False):
    """Fit ``model`` to the frequency ``sweep``, predict MSCR at ``temperature_C`` and compare it with the
    ``measured`` MSCR (:class:`asphalt_dem.measurements.Mscr`, optional).

    Returns ``(document, prediction, measured summary or None)``: the document is the ``mscr`` command's
    JSON (model, fit, temperature_C, method, predicted, and with measurements measured and comparison).
    A stress level ≤ 0, fewer than one cycle or a temperature far (> 15 °C) outside the sweep's is an
    :class:`~asphalt_dem.errors.InputError`.
    """
    from asphalt_dem.errors import InputError

    from .fitting import fit

    levels = tuple(float(s) for s in stress_kPa)
    if not levels or min(levels) <= 0:
        raise InputError("stress levels must be positive", field="--stress-kPa", fix="write e.g. 0.1,3.2")
    if n_cycles < 1:
        raise InputError("--cycles must be ≥ 1", field="--cycles", fix="ASTM D7405 uses 10")
    T = sweep.temperature_C
    if not (T.min() - 15 <= temperature_C <= T.max() + 15):
        raise InputError(f"{temperature_C:g} °C is far outside the sweep's {T.min():g}–{T.max():g} °C",
                         field="--temperature-C", fix="give sweep data that bracket the MSCR temperature")
    res = fit(sweep, model, objective=objective, tref_C=tref_C)
    pred = predict(res, stress_kPa=levels, temperature_C=temperature_C, n_cycles=n_cycles, curve=curve)
    doc = {"model": res.model.string, "fit": res.to_json(), "temperature_C": temperature_C,
           "method": pred["method"], "predicted": pred["levels"]}
    meas_sum = None
    if measured is not None:
        meas_sum = measured_summary(measured)
        doc["measured"] = meas_sum
        doc["comparison"] = compare(pred["levels"], meas_sum)
    return doc, pred, meas_sum
