"""The frequency-sweep model asked for MSCR (ASTM D7405) and held against the measured MSCR.

:func:`rheology.mscr.predict` runs the creep–recovery cycles on a fitted linear-viscoelastic model. A
linear model gives the same percent recovery and Jnr at 0.1 and 3.2 kPa; a measured difference larger
than the replicate scatter is therefore a stress-dependent non-linearity that no linear effect can
supply. The mismatch at 0.1 kPa (the near-linear level) says what the linear part gets wrong at the
long loading times of creep (1 s creep, 9 s recovery at 64 °C): too little delayed elasticity
(recovery too low → a retarded/network elasticity missing) or a wrong long-time viscosity (Jnr off).
"""
from __future__ import annotations

import math

import numpy as np


def predict_levels(fit, stresses, temperature_C):
    """{stress_kPa: {"recovery_pct", "Jnr_1_kPa"}} of :func:`rheology.mscr.predict` on ``fit``."""
    from rheology import mscr as rm

    with np.errstate(all="ignore"):
        pred = rm.predict(fit, stress_kPa=tuple(stresses), temperature_C=temperature_C)
    return {float(v["stress_kPa"]): {"recovery_pct": float(v["recovery_pct"]), "Jnr_1_kPa": float(v["Jnr_1_kPa"])}
            for v in pred["levels"]}


def measured_levels(m):
    """Mean, scatter and count of the measured MSCR per stress level (:func:`rheology.mscr.measured_summary`)."""
    from rheology.mscr import measured_summary

    keys = ("recovery_pct", "Jnr_1_kPa", "n", "recovery_sd", "Jnr_sd")
    return {row["stress_kPa"]: {k: row[k] for k in keys} for row in measured_summary(m)}


def compare_mscr(m, fits):
    """Compare measured MSCR ``m`` (:class:`asphalt_dem.measurements.Mscr`) with the predictions of the
    fits in ``fits`` ({label: FitResult}). Returns a JSON-ready dict with a plain-language ``text``."""
    temps = sorted(set(np.round(m.temperature_C, 3)))
    T = float(temps[0])
    meas = measured_levels(m)
    stresses = sorted(meas)
    res = {"temperature_C": T, "stress_kPa": stresses, "measured": {str(s): meas[s] for s in stresses},
           "models": {}, "text": ""}
    if len(temps) > 1:
        res["note"] = f"MSCR at several temperatures {temps}; compared at {T:g} °C only"
    for label, fit in fits.items():
        try:
            pred = predict_levels(fit, stresses, T)
        except Exception as e:  # noqa: BLE001 - report, do not hide
            res["models"][label] = {"model": str(getattr(fit, "model", label)), "error": f"{type(e).__name__}: {e}"}
            continue
        lv = {}
        for s in stresses:
            p = pred.get(s) or pred[min(pred, key=lambda k: abs(k - s))]
            mm = meas[s]
            lv[str(s)] = {**p, "recovery_diff_points": p["recovery_pct"] - mm["recovery_pct"],
                          "Jnr_diff_pct": 100.0 * (p["Jnr_1_kPa"] / mm["Jnr_1_kPa"] - 1.0)}
        res["models"][label] = {"model": str(getattr(fit, "model", label)), "levels": lv}
    if len(stresses) >= 2:
        lo, hi = stresses[0], stresses[-1]
        a, b = meas[lo], meas[hi]
        sd_r = max([x for x in (a["recovery_sd"], b["recovery_sd"]) if x is not None] or [0.0])
        sd_j = max([x / y["Jnr_1_kPa"] * 100 for x, y in ((a["Jnr_sd"], a), (b["Jnr_sd"], b)) if x is not None]
                   or [0.0])
        d_r = b["recovery_pct"] - a["recovery_pct"]
        d_j = 100.0 * (b["Jnr_1_kPa"] / a["Jnr_1_kPa"] - 1.0)
        res["measured_stress_effect"] = {"recovery_change_points": d_r, "Jnr_diff_pct": d_j,
                                         "recovery_sd_points": sd_r, "Jnr_sd_pct": sd_j,
                                         "significant": bool(abs(d_r) > 3 * max(sd_r, 0.1)
                                                             or abs(d_j) > 3 * max(sd_j, 0.5))}
    res["text"] = mscr_text(res)
    return res


def mscr_text(res):
    T = res["temperature_C"]
    stresses = res["stress_kPa"]
    meas = res["measured"]
    lines = []
    label = "final" if "final" in res["models"] else next(iter(res["models"]), None)
    mod = res["models"].get(label) if label else None
    if not mod or "levels" not in mod:
        return (f"MSCR at {T:g} °C was given but the model could not be asked for it"
                f"{': ' + mod['error'] if mod and 'error' in mod else ''}.")
    lv = mod["levels"]
    parts = []
    for s in stresses:
        p, mm = lv[str(s)], meas[str(s)]
        parts.append(f"at {s:g} kPa it predicts R = {p['recovery_pct']:.1f} % and Jnr = {p['Jnr_1_kPa']:.3g} 1/kPa "
                     f"against measured {mm['recovery_pct']:.1f} % and {mm['Jnr_1_kPa']:.3g} 1/kPa "
                     f"(R off by {p['recovery_diff_points']:+.1f} points, Jnr by {p['Jnr_diff_pct']:+.0f} %)")
    lines.append(f"Asked for MSCR at {T:g} °C, the fitted model {mod['model']}: " + "; ".join(parts) + ".")
    first = lv[str(stresses[0])]
    if first["recovery_diff_points"] < -5:
        lines.append("Even at the near-linear 0.1 kPa level it recovers too little: the frequency sweep does not "
                     "pin down the delayed elasticity at creep times of 1–10 s at this temperature — a retarded "
                     "or network elasticity (polymer modification) is under-represented.")
    elif first["recovery_diff_points"] > 5:
        lines.append("At 0.1 kPa it recovers more than measured: the model's delayed elasticity at 1–10 s is too "
                     "strong (extrapolated from the sweep's shortest times).")
    if abs(first["Jnr_diff_pct"]) > 20:
        lines.append(f"Its non-recoverable compliance at 0.1 kPa is {first['Jnr_diff_pct']:+.0f} % off: the "
                     "long-time (flow) viscosity at this temperature is "
                     f"{'under' if first['Jnr_diff_pct'] > 0 else 'over'}estimated by the sweep's model.")
    eff = res.get("measured_stress_effect")
    if eff:
        lo, hi = stresses[0], stresses[-1]
        pl, ph = lv[str(lo)], lv[str(hi)]
        model_dr = ph["recovery_pct"] - pl["recovery_pct"]
        if eff["significant"]:
            lines.append(f"Measured, going from {lo:g} to {hi:g} kPa changes R by {eff['recovery_change_points']:+.1f} "
                         f"points and Jnr by {eff['Jnr_diff_pct']:+.0f} % (replicate scatter ≈ "
                         f"{eff['recovery_sd_points']:.2f} points, {eff['Jnr_sd_pct']:.1f} %); the linear model "
                         f"changes R by {model_dr:+.1f} points — it cannot follow the stress dependence. This points "
                         "to stress-dependent non-linearity (e.g. a polymer network that is damaged at higher "
                         "stress, or non-linear flow), which no linear-viscoelastic effect can add; a "
                         "stress-dependent (non-linear) model is needed for MSCR.")
        else:
            lines.append(f"The measured R and Jnr do not differ between {lo:g} and {hi:g} kPa beyond the replicate "
                         "scatter: the binder is stress-insensitive here, as a linear model assumes.")
    return " ".join(lines)


def _finite(x):
    return x is not None and math.isfinite(x)
