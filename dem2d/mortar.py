"""The mortar's Burgers contacts from a binder's DSR sweep (dem2d's mortar-bearing classes).

Three steps, each stated so a user can change it:

1. **Binder at the test temperature.** The sweep's isotherms around the test temperature
   (``fit_temperatures_C``, default 10–34 °C for a 25 °C test) are fitted with a broad-spectrum model with
   time–temperature superposition (``2s2p1d+tts:arrhenius``, Tref = the test temperature); the model's
   G*(ω) at the test temperature over ``window_hz`` (default 0.01–10 Hz, the DSR's own range, which holds
   the IDEAL-CT's loading time of ~4 s) is then fitted with a shear Burgers model (the dem2d contact law
   is a Burgers law). Both fits' errors are returned.
2. **Binder → mortar.** The mortar (mastic with the fine aggregate below the section's smallest grain) is
   stiffer than the binder. Rule used: one frequency-independent factor ``factor`` on every Burgers element
   (stiffnesses and viscosities together, so the binder's relaxation times are kept: fillers and fine
   aggregate stiffen a binder vertically in Black space, to first order). The factor is not known a priori;
   it is what calibration's ``stiffness`` factor fits (it also absorbs the lattice factor below).
3. **Macro → contact (2D).** Tensile elements E = 2(1 + ν_b) G with ν_b = 0.5 (binder,
   ``rheology.contact.shear_to_tensile``); normal contacts per metre of thickness = E (the 2D square-lattice
   conversion of ``rheology.contact``, k_n = E·t, dem2d multiplies by the thickness); shear contacts =
   normal / (2(1 + ν_c)) with ν_c = 0.25 (PFC's Burgers conversion, Liu, Dai & You 2009, as
   ``rheology.contact.pfc_burgers_contact``; 0.25 is the normal/shear ratio 2.5 of the sheng2020 preset).
"""
from __future__ import annotations

import copy

import numpy as np

from asphalt_dem.errors import InputError
from asphalt_dem.measurements import Sweep

#: classes that carry the mortar's Burgers elements (rap_mortar keeps its own aged film)
MORTAR_CLASSES = ("mortar", "agg_mortar")
#: the mortar's compressive hard core (dem2d/contacts/core.py): a bonded mortar-bearing contact compressed
#: beyond this fraction of the smaller radius (10 % strain of the 2r mortar bridge, where the sand of the
#: fine-aggregate matrix locks) carries the extra overlap elastically. Without it the binder-derived Burgers
#: mortar of the soft lane 3/4 binders flows under the IDEAL-CT's loading strips to 0.39-0.45 radii of
#: overlap at the calibrated factors (the blow-up bound is 0.5; docs/itt_vs_lab.md)
HARD_CORE = 0.2
BINDER_POISSON = 0.5
CONTACT_POISSON = 0.25


def sweep_subset(sweep, mask, where="sweep"):
    m = np.asarray(mask, bool)
    if not m.any():
        raise InputError("no sweep points for this selection", path=where, field="lane/pav_h",
                         fix="check the condition values of the binder sweep")
    return Sweep(sweep.test, sweep.specimen[m], sweep.temperature_C[m], sweep.frequency_Hz[m], sweep.modulus_Pa[m],
                 sweep.phase_deg[m], {c: v[m] for c, v in sweep.conditions.items()},
                 [s for s, k in zip(sweep.source, m) if k])


def binder_burgers(sweep, temperature_C=25.0, *, window_hz=(0.01, 10.0), fit_temperatures_C=(10.0, 34.0),
                   model="2s2p1d+tts:arrhenius", n_window=31, seed=0, where="sweep"):
    """A shear Burgers binder (Km_Pa, Cm_Pa_s, Kk_Pa, Ck_Pa_s) at ``temperature_C`` from a DSR sweep."""
    import rheology
    from rheology.synthetic import grid_sweep

    lo, hi = (float(x) for x in fit_temperatures_C)
    sel = (sweep.temperature_C >= lo - 1e-9) & (sweep.temperature_C <= hi + 1e-9)
    sub = sweep_subset(sweep, sel, where)
    if len(np.unique(sub.temperature_C)) < 2 and "tts" in model:
        raise InputError(f"one temperature in {lo:g}-{hi:g} °C: TTS cannot be fitted", path=where,
                         field="temperature_C", fix="widen fit_temperatures_C to two or more isotherms")
    master = rheology.fit(sub, model, tref_C=float(temperature_C), seed=seed)
    f = np.logspace(np.log10(window_hz[0]), np.log10(window_hz[1]), int(n_window))
    g = grid_sweep(temperatures_C=(float(temperature_C),), omega=2 * np.pi * f)
    G = master.predict(g)
    g.modulus_Pa = np.abs(G)
    g.phase_deg = np.degrees(np.angle(G))
    b = rheology.fit(g, "burgers", seed=seed)
    return {"burgers_G": {k: float(v) for k, v in b.params.items()}, "temperature_C": float(temperature_C),
            "window_hz": [float(window_hz[0]), float(window_hz[1])],
            "master": {"model": model, "error": master.error, "n_points": int(master.n_points),
                       "fit_temperatures_C": sorted(float(t) for t in np.unique(sub.temperature_C))},
            "burgers_error_vs_master": b.error,
            "G_star_1Hz_Pa": float(np.interp(0.0, np.log10(f), g.modulus_Pa)),
            "phase_1Hz_deg": float(np.interp(0.0, np.log10(f), g.phase_deg))}


def mortar_contacts(burgers_G, factor=1.0, *, binder_poisson=BINDER_POISSON, contact_poisson=CONTACT_POISSON):
    """Per-metre-thickness Burgers contact coefficients (normal and shear, dem2d's names) of the mortar:
    ``factor`` × the binder's tensile Burgers elements, shear = normal / (2(1 + ν_c))."""
    from rheology.contact import pfc_burgers_contact, shear_to_tensile

    if not (float(factor) > 0 and np.isfinite(factor)):
        raise InputError(f"binder-to-mortar factor {factor} must be positive", field="factor",
                         fix="give a positive number (calibration's stiffness factor fits it)")
    E = shear_to_tensile(burgers_G, poisson=binder_poisson)
    E = {k: float(factor) * v for k, v in E.items()}
    n, s = pfc_burgers_contact(E, 1.0, poisson=contact_poisson)  # 1 m: values per metre of thickness
    out = {}
    for k, v in n.items():
        out[k + "n"] = v
    for k, v in s.items():
        out[k + "s"] = v
    return out


def with_mortar(params, contacts, *, classes=MORTAR_CLASSES, note="", core=HARD_CORE):
    """A copy of a dem2d parameter set whose mortar-bearing classes carry ``contacts`` (their series spring,
    strengths and frictions are kept) and, unless ``core`` is None, the hard core ``core_overlap_fraction``."""
    out = copy.deepcopy(params)
    for c in classes:
        if c not in out["classes"]:
            raise InputError(f"the parameter set has no class '{c}'", field=f"classes.{c}",
                             fix="start from a full parameter set (e.g. the sheng2020 preset)")
        out["classes"][c].update({k: float(v) for k, v in contacts.items()})
        if core is not None:
            out["classes"][c]["core_overlap_fraction"] = float(core)
    if note:
        out["provenance"] = note
    return out
