"""Virtual DSR sweep: the ``asphalt-dem dsr`` library entry point (:func:`sweep`) and the analysis the
command reports (errors against the macroscopic model and the measurements).

The DSR is split by what each part owns (each file's opening comment says more):

* :mod:`dem3d.mastic` — what the specimen is made of: P.json → :class:`Mastic` (and every refusal);
* :mod:`dem3d.mastic_laws` — the law table: contact law and coefficients per phase pair;
* :mod:`dem3d.dsr_specimen` — the cylinder between the plates, with filler and rubber sites;
* :mod:`dem3d.virtual_dsr` — the test on one specimen (:class:`VirtualDSR`), on the shared oscillation
  of :mod:`dem3d.oscillation` (which dynmod runs too);
* this module — the sweep over frequencies and temperatures, its checkpoint (:mod:`dem3d.checkpoint`),
  the JSON, and the command's comparisons;
* :mod:`dem3d.measured` — the measured curve, its replicate noise and the errors against it;
* :mod:`dem3d.loading_time` — the time-dependent-stiffness readings of Lin / Vignali beside it.

Every name that lived here before the split is importable from here still (``dsr.Mastic``,
``dsr.mastic_laws``, ``dsr.measured_curve``, ``dsr.loading_time_sweep``, …).
"""
from __future__ import annotations

import time

import numpy as np

from . import specimen as sp
from .checkpoint import Checkpoint, point_key
from .contacts.burgers import Burgers  # noqa: F401  (re-exported)
from .contacts.burgers_network import BurgersNetwork  # noqa: F401
from .contacts.gk import GeneralizedKelvin  # noqa: F401
from .contacts.linear import Linear  # noqa: F401
from .dsr_specimen import build_specimen
from .loading_time import (LOADING_TIME_READINGS, burgers_J, loading_time, loading_time_sweep,  # noqa: F401
                           running_stiffness_response)
from .mastic import (BITUMEN_DENSITY, BITUMEN_FILLER_RULES, DEFAULT_STRAIN, FILLER_CAP, LIMESTONE_G_PA,  # noqa: F401
                     LIMESTONE_POISSON, RUBBER_G_PA, RUBBER_POISSON, Mastic, burgers_G_star, linear_range_strain)
from .mastic_laws import mastic_laws
from .measured import (compare_with_measured, frequency_groups, in_measured_range, measured_curve,  # noqa: F401
                       measured_noise, measured_rows)
from .oscillation import check_frequencies
from .virtual_dsr import VirtualDSR, _start_twisting  # noqa: F401


def sweep(params, frequencies=(0.01, 0.1, 1.0, 10.0), diameter=8e-3, gap=2e-3, particle=0.2e-3,
          law="burgers", strain=DEFAULT_STRAIN, omega_ratio=None, n_cycles=3, seed=0, specimen=None,
          calibrate=True, threads=None, keep_series=False, temperatures=None, checkpoint=None,
          resume=False):
    """A DSR frequency sweep from macroscopic parameters; returns the contract's JSON dict."""
    t0 = time.perf_counter()
    freqs = check_frequencies(frequencies)
    check_settings(strain, omega_ratio, n_cycles)
    mastic = params if isinstance(params, Mastic) else Mastic.from_params(params)
    spec = build_specimen(diameter, gap, particle, mastic, seed=seed, specimen=specimen)
    if omega_ratio is None:
        # a random packing has weakly bonded spheres with local modes below the continuum's first
        # torsional mode: load it further from resonance (measured: δ error 1° at r = 0.2, 0.2° at 0.1)
        omega_ratio = 0.1 if spec.kind == "dsr-random" else 0.2
    test = VirtualDSR(spec, mastic, law=law, omega_ratio=omega_ratio, n_cycles=n_cycles, strain=strain,
                      threads=threads)
    if mastic.cylinder_wall_N_m:
        test.add_cylinder_wall(mastic.cylinder_wall_N_m)
    for T in (temperatures if temperatures is not None else [None]):
        saved = test.mastic
        test.mastic = saved.at_temperature(T) if T is not None else saved
        for f in freqs:  # every point checked before any compute
            test.check_strain(float(f))
        mastic_laws(spec, test.mastic, 1.0, law, omega=2 * np.pi * float(freqs[0]))  # law/binder pairing
        test.mastic = saved
    if calibrate:
        test.calibrate_lattice()
    # checkpoint (dem3d.checkpoint): every finished point is written as it completes; ``resume`` reuses
    # the points of a checkpoint made with the same configuration
    config = dict(params={k: v for k, v in (params.items() if isinstance(params, dict) else [])},
                  diameter=diameter, gap=gap, particle=particle, law=law, strain=strain,
                  omega_ratio=omega_ratio, n_cycles=n_cycles, seed=seed, specimen=specimen,
                  calibrate=calibrate, beta=test.beta)
    if test.n_rigid_clumps:  # (a checkpoint of bonded clusters is not resumed as rigid clumps)
        config["rigid_clumps"] = test.n_rigid_clumps
    cp = Checkpoint(checkpoint, config, resume=resume, light=("t", "theta", "torque"))
    runs = []
    base = test.mastic
    for T in (temperatures if temperatures is not None else [None]):
        test.mastic = base.at_temperature(float(T)) if T is not None else base
        for f in freqs:
            key = point_key(f, T)
            if key in cp:
                runs.append(cp.get(key))
                continue
            r = test.frequency(float(f))
            if T is not None:
                r["temperature_C"] = float(T)
            runs.append(r)
            cp.add(key, r)
    test.mastic = base
    out = {
        "points": [{"frequency_Hz": r["frequency_Hz"], "G_star_Pa": r["G"], "phase_deg": r["delta"],
                    **({"temperature_C": r["temperature_C"]} if "temperature_C" in r else {}),
                    "G_star_peak_ratio_Pa": r["G_peak"], "phase_time_lag_deg": r["delta_lag"],
                    "G_star_top_torque_only_Pa": r["G_top"]} for r in runs],
        "analytic": [{"frequency_Hz": r["frequency_Hz"], "G_star_Pa": r["analytic_G"],
                      **({"temperature_C": r["temperature_C"]} if "temperature_C" in r else {}),
                      "phase_deg": r["analytic_delta"]} for r in runs],
        "analytic_is": ("the macroscopic model of P.json (the whole specimen is that material)"
                        if not (mastic.filler_volume_fraction or mastic.rubber_volume_fraction) else
                        "the macroscopic model of P.json for the BITUMEN phase only (filler/rubber not in it)"),
        "n_particles": int(spec.n), "n_contacts": int(len(spec.ci)),
        "particle_mm": spec.spacing * 1e3,
        "phases": {sp.PHASES[int(p)]: int((spec.phase == p).sum()) for p in np.unique(spec.phase)},
        "contact_types": test.type_names,
        "rigid_clumps": test.n_rigid_clumps,
        "scaling": test.scaling(runs),
        "steps": test.steps_total,
        "wall_s": time.perf_counter() - t0,
    }
    if keep_series:
        out["_series"] = runs
        out["_test"] = test
    return out


def check_settings(strain, omega_ratio=None, n_cycles=3):
    """The drive's settings, refused with the command's option names: strain > 0, 0 < r ≤ 0.5, ≥ 2 cycles."""
    from asphalt_dem.errors import InputError

    if not strain > 0:
        raise InputError(f"strain amplitude {strain} must be positive", field="--strain",
                         fix="use e.g. 1e-3 (inside the linear range)")
    if omega_ratio is not None and not 0 < omega_ratio <= 0.5:
        raise InputError(f"--omega-ratio {omega_ratio} outside (0, 0.5]", field="--omega-ratio",
                         fix="use 0.2 (inertia error ~1e-4) or smaller")
    if n_cycles < 2:
        raise InputError("at least 2 cycles are needed (the first is start-up)", field="--cycles", fix="use 3")


def geometry(params, diameter_mm=None, gap_mm=None, particle_mm=None, where="--params"):
    """Plate diameter, gap and sphere size (mm): the command line's, else P.json's (a preset's), else 8, 2,
    0.2; positive numbers or an InputError."""
    from asphalt_dem.errors import InputError

    out = []
    for given, key, default, opt in ((diameter_mm, "diameter_mm", 8.0, "--diameter-mm"),
                                     (gap_mm, "gap_mm", 2.0, "--gap-mm"), (particle_mm, "particle_mm", 0.2, "--particle-mm")):
        if given is None:
            try:
                given = float(params.get(key, default))
            except (TypeError, ValueError):
                raise InputError(f"{key}={params.get(key)!r} is not a number", path=where, field=key,
                                 fix=f"e.g. {default}") from None
        out.append(float(given))
    if out[0] <= 0 or out[1] <= 0:
        raise InputError("diameter and gap must be positive", field="--diameter-mm/--gap-mm",
                         fix="e.g. --diameter-mm 8 --gap-mm 2")
    return tuple(out)


def analytic_curve(mastic, freqs, n=60):
    """The macroscopic model's |G*| and δ on a fine grid half a decade beyond the sweep (for the picture)."""
    f = np.asarray(freqs, float)
    fc = np.logspace(np.log10(f.min()) - 0.5, np.log10(f.max()) + 0.5, n)
    Gc = mastic.G_star(2 * np.pi * fc)
    return {"frequency_Hz": fc.tolist(), "G_star_Pa": np.abs(Gc).tolist(), "phase_deg": np.degrees(np.angle(Gc)).tolist()}


def error_vs_analytic(out):
    """Mean and largest |DEM/model − 1| (%) and |δ DEM − δ model| (°) over the sweep's points."""
    err = [abs(p["G_star_Pa"] / a["G_star_Pa"] - 1) * 100 for p, a in zip(out["points"], out["analytic"])]
    derr = [abs(p["phase_deg"] - a["phase_deg"]) for p, a in zip(out["points"], out["analytic"])]
    return {"G_star_pct": float(np.mean(err)), "phase_deg": float(np.mean(derr)),
            "G_star_pct_max": float(np.max(err)), "phase_deg_max": float(np.max(derr))}


def loops(runs, test):
    """Stress–strain loops of the runs that carry a time series (resumed points carry none)."""
    R, h = test.R, test.h
    out = [dict(r) for r in runs if "theta" in r]
    for r in out:
        r["strain"] = r["theta"] * R / h
        r["stress"] = 2.0 * r["torque"] / (np.pi * R ** 3)
        r["n_cycles"] = test.n_cycles
    return out
