"""A virtual sweep against measurements: the measurement CSV's rows (:func:`measured_sweep`, what
``--measured`` reads), the measured rows at a temperature, the measured curve
(replicates averaged by the one rule of :mod:`asphalt_dem.replicates`), its noise floor, and the DEM's and
the macroscopic model's errors at the sweep points inside the measured range."""
from __future__ import annotations

import numpy as np

from asphalt_dem import replicates
from asphalt_dem.errors import InputError


def measured_sweep(path, test):
    """The ``test`` rows (``dsr`` or ``dynmod``) of a measurement CSV (the contract schema) as the dict the
    comparisons below read: ``frequency_Hz``, ``G_star_Pa`` (dsr) or ``E_star_MPa`` (dynmod), ``phase_deg``,
    ``temperature_C``, ``specimen``, ``condition:NAME`` per condition column, and ``path``."""
    from asphalt_dem.measurements import load

    m = load([path])
    if test not in m.sweeps:
        raise InputError(f"no {test} rows", path=path, field="test",
                         fix=f"give a measurement CSV with test = {test}")
    s = m.sweeps[test]
    scale = 1.0 if test == "dsr" else 1e-6
    key = "G_star_Pa" if test == "dsr" else "E_star_MPa"
    return {"frequency_Hz": np.asarray(s.frequency_Hz), key: np.asarray(s.modulus_Pa) * scale,
            "phase_deg": np.asarray(s.phase_deg), "temperature_C": np.asarray(s.temperature_C, float),
            "specimen": np.asarray(s.specimen).astype(str),
            **{f"condition:{c}": np.asarray(v, float) for c, v in s.conditions.items()}, "path": str(path)}


def frequency_groups(f_sorted):
    """Group ids of frequencies (asphalt_dem.replicates' rule: within 0.5 %), ascending."""
    return replicates.frequency_groups(f_sorted)


def measured_rows(measured, temperature_C=None, origin=""):
    """Mask of the measured rows at one temperature (±0.5 °C); ``None``: every row, and the file must
    hold one temperature. ``origin`` says where the temperature came from, for the message."""
    T = np.asarray(measured.get("temperature_C", np.full(len(measured["frequency_Hz"]), np.nan)), float)
    where = measured.get("path", "--measured")
    if temperature_C is None:
        ts = np.unique(T[np.isfinite(T)])
        if ts.size > 1:
            raise InputError(f"the measurements hold {ts.size} temperatures ({', '.join(f'{t:g}' for t in ts)} °C)",
                             path=where, field="temperature_C",
                             fix="say which one the sweep is at with --measured-temperature-c")
        return np.ones(T.size, bool)
    sel = np.abs(T - float(temperature_C)) <= 0.5
    if not sel.any():
        raise InputError(f"no measured rows at {origin}{temperature_C:g} °C", path=where, field="temperature_C",
                         fix="name a temperature the file has with --measured-temperature-c")
    return sel


def in_measured_range(f, fm):
    """Which frequencies f lie inside the measured range fm[0]…fm[-1] (0.5 % tolerance)."""
    f = np.asarray(f, float)
    return (f >= fm[0] * 0.995) & (f <= fm[-1] * 1.005)


def measured_curve(measured, temperature_C=None, origin=""):
    """The measured sweep at one temperature (see :func:`measured_rows`), replicates averaged per
    frequency (within 0.5 %): arrays (f Hz, |G*| Pa geometric mean, δ deg mean)."""
    sel = measured_rows(measured, temperature_C, origin)
    f = np.asarray(measured["frequency_Hz"], float)[sel]
    G = np.asarray(measured["G_star_Pa"], float)[sel]
    d = np.asarray(measured["phase_deg"], float)[sel]
    return replicates.average_by_frequency(f, G, d)


def measured_noise(measured, rows=None):
    """The replicate noise floor of the measured rows (``rows``: mask; the one rule of
    :mod:`asphalt_dem.replicates`, as fit and diagnose report it); None without specimens or replicates."""
    if "specimen" not in measured:
        return None
    m = np.ones(len(measured["frequency_Hz"]), bool) if rows is None else np.asarray(rows, bool)
    cond = {k.split(":", 1)[1]: np.asarray(v)[m] for k, v in measured.items() if k.startswith("condition:")}
    T = np.asarray(measured.get("temperature_C", np.zeros(m.size)), float)[m]
    return replicates.noise(T, np.asarray(measured["frequency_Hz"])[m], np.asarray(measured["G_star_Pa"])[m],
                            np.asarray(measured["phase_deg"])[m], np.asarray(measured["specimen"])[m], cond)


def compare_with_measured(out, measured, temperature_C=None):
    """Each sweep point against the measured curve at its temperature (log–log interpolation in
    frequency, inside the measured range only); adds ``measured_G_star_Pa``/``measured_phase_deg`` to
    the points and returns the mean errors of the DEM and of the macroscopic model beside it."""
    eG, ed, mG, md, temps = [], [], [], [], set()
    curves = {}
    for p, a in zip(out["points"], out["analytic"]):
        T = p.get("temperature_C", temperature_C)
        if T not in curves:
            curves[T] = measured_curve(measured, T)
        fm, Gm, dm = curves[T]
        f = p["frequency_Hz"]
        if not in_measured_range(f, fm):
            continue
        x = np.log(np.clip(f, fm[0], fm[-1]))
        G = float(np.exp(np.interp(x, np.log(fm), np.log(Gm))))
        d = float(np.interp(x, np.log(fm), dm))
        p["measured_G_star_Pa"], p["measured_phase_deg"] = G, d
        eG.append(abs(p["G_star_Pa"] / G - 1) * 100)
        ed.append(abs(p["phase_deg"] - d))
        mG.append(abs(a["G_star_Pa"] / G - 1) * 100)
        md.append(abs(a["phase_deg"] - d))
        temps.add(T)
    if not eG:
        raise InputError("no sweep frequency lies inside the measured frequency range",
                         path=measured.get("path", "--measured"), field="frequency_Hz",
                         fix="run at the measured frequencies (--frequencies-hz measured)")
    rows = np.zeros(len(measured["frequency_Hz"]), bool)
    for T in curves:
        rows |= measured_rows(measured, T)
    return {"G_star_pct": float(np.mean(eG)), "phase_deg": float(np.mean(ed)),
            "G_star_pct_max": float(np.max(eG)), "phase_deg_max": float(np.max(ed)),
            "replicate_noise": measured_noise(measured, rows),
            "model_G_star_pct": float(np.mean(mG)), "model_phase_deg": float(np.mean(md)),
            "n_points": len(eG), "temperatures_C": sorted((t for t in temps if t is not None)),
            "how": "mean |DEM/measured - 1| and |δ DEM - δ measured| at the sweep points inside the measured "
                   "range (replicates averaged, log-log interpolation in frequency); model_*: the macroscopic "
                   "model of P.json at the same points"}


def comparison_temperature(params, measured_temperature_C=None, temperatures=None):
    """Which measured temperature a sweep is held against: ``measured_temperature_C`` if given; else, for a
    sweep without ``temperatures``, P.json's ``Tref_C``; else None (the file's only temperature, or each
    point's own). Returns (T or None, origin text for messages)."""
    if measured_temperature_C is not None:
        return float(measured_temperature_C), ""
    tref = params.get("Tref_C", params.get("tref_C"))
    if temperatures is None and tref is not None:
        return float(tref), "P.json's Tref_C = "
    return None, ""


def settle(measured, frequencies, params, measured_temperature_C=None, temperatures=None):
    """Everything about the measurements settled before any compute: the comparison temperature, the
    sweep frequencies (``frequencies`` = "measured": those of the first compared curve) and that some lie
    in every compared curve's range. Returns (frequencies array, T_cmp)."""
    from .oscillation import check_frequencies

    T_cmp, origin = None, ""
    curves = []
    if measured is not None:
        T_cmp, origin = comparison_temperature(params, measured_temperature_C, temperatures)
        curves = [measured_curve(measured, T, origin) for T in (temperatures or [T_cmp])]
    if isinstance(frequencies, str) and frequencies.strip() == "measured":
        if measured is None:
            raise InputError("--frequencies-hz measured needs --measured", field="--frequencies-hz",
                             fix="give --measured DATA.csv or a list of frequencies")
        freqs = curves[0][0]  # (with temperatures: the first temperature's frequencies for every one)
    else:
        freqs = check_frequencies(frequencies)
    for fm, _, _ in curves:
        if not in_measured_range(freqs, fm).any():
            raise InputError(f"no sweep frequency lies in the measured range {fm[0]:g}–{fm[-1]:g} Hz",
                             path=measured.get("path", "--measured"), field="--frequencies-hz",
                             fix="run at the measured frequencies (--frequencies-hz measured)")
    return freqs, T_cmp


def overlay(measured, T_cmp=None, temperatures=None, modulus="G_star_Pa"):
    """The measured rows to draw and report beside a sweep (those compared with: all of a temperature sweep,
    else the rows at ``T_cmp``), as JSON rows."""
    keep = np.ones(len(measured["frequency_Hz"]), bool) if temperatures is not None else measured_rows(measured, T_cmp)
    T = np.asarray(measured.get("temperature_C", np.full(keep.size, np.nan)), float)
    return [{"frequency_Hz": float(f), modulus: float(g), "phase_deg": float(d), "temperature_C": float(t)}
            for f, g, d, t in zip(np.asarray(measured["frequency_Hz"])[keep], np.asarray(measured[modulus])[keep],
                                  np.asarray(measured["phase_deg"])[keep], T[keep])]


def subset(measured, rows):
    """The measured dict restricted to ``rows`` (a mask): what the picture overlays."""
    return {k: (v[rows] if isinstance(v, np.ndarray) else v) for k, v in measured.items()}
