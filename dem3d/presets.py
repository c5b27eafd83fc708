"""Named dem3d parameter sets: the seed papers' own numbers, each with its provenance, and the
project's two example sets (``dsr-example``, ``dynmod-example``, marked as the project's numbers).

``PRESETS`` maps a name to a parameter set (a dict that is a valid ``--params`` file of the command
named in its ``command`` key); :func:`resolve` returns a copy, or raises :class:`InputError` listing
the known names; :func:`read_params` reads a ``--params`` argument (a file, a ``fit`` JSON or a name). ``dsr``/``dynmod`` accept a preset name wherever they take ``--params P.json``, and
a P.json may name one (``{"preset": NAME, ...overrides}``). Every value a paper prints is used as
printed (converted to SI); every value a paper does not print is the project's choice, said so in
``provenance`` with the reason. Papers: ``../shared/papers/`` (Lin et al. = 000_*, capsule study =
001_*, Vignali et al. 2016 = 003_*); ``docs/seeds.md`` maps every equation and table value.
"""
from __future__ import annotations

import copy
import json
from pathlib import Path

from asphalt_dem.errors import InputError

# ------------------------------------------------------------------ Vignali et al. (2016), Table 8
#: Table 8 "Burger values" (MPa, MPa·s) as printed, column order MasSMA, Mas0.7, Mas1.2
VIGNALI_TABLE8 = {
    "MasSMA": {"Kk_MPa": 0.13, "Km_MPa": 22.67, "Ck_MPa_s": 6.97, "Cm_MPa_s": 44.50},
    "Mas0.7": {"Kk_MPa": 0.10, "Km_MPa": 5.51, "Ck_MPa_s": 2.10, "Cm_MPa_s": 37.46},
    "Mas1.2": {"Kk_MPa": 0.19, "Km_MPa": 13.90, "Ck_MPa_s": 7.72, "Cm_MPa_s": 144.59},
}
#: Table 5 volumetric composition (V_f, V_r, V_b in %) as printed
VIGNALI_TABLE5 = {"MasSMA": (33, 0, 67), "Mas1.2": (16, 11, 73), "Mas0.7": (19, 7, 74)}
#: sphere densities of the DEM text (kg/m³): bitumen, limestone filler, crumb rubber
VIGNALI_DEM_DENSITY = {"bitumen": 1040.0, "limestone": 2560.0, "rubber": 1200.0}

_VIGNALI_GEOMETRY = {
    "diameter_mm": 8.0, "gap_mm": 2.0, "particle_mm": 0.2,
    # Eqs. 15–18: normal parameters = shear parameters
    "normal_equals_shear": True,
    # "The cylinder has a contact stiffness equal to 10² N/m"
    "cylinder_wall_N_m": 1.0e2,
}


def _vignali_binder(name):
    t = VIGNALI_TABLE8[name]
    return {"Km_Pa": t["Km_MPa"] * 1e6, "Cm_Pa_s": t["Cm_MPa_s"] * 1e6,
            "Kk_Pa": t["Kk_MPa"] * 1e6, "Ck_Pa_s": t["Ck_MPa_s"] * 1e6}


def _vignali(name, with_phases):
    vf, vr, vb = VIGNALI_TABLE5[name]
    p = {"command": "dsr", **_vignali_binder(name), **_VIGNALI_GEOMETRY}
    prov = {
        "paper": "Vignali et al. 2016 (003_75aecad5023a7195.txt)",
        "Km_Pa, Cm_Pa_s, Kk_Pa, Ck_Pa_s": f"Table 8, column {name} (MPa, MPa·s × 1e6); fitted with Excel Solver "
                                          "on Eq. 24 to the MASTIC's DSR data: macroscopic shear Burgers of the "
                                          "whole mastic. Temperature not printed; T_ref 30 °C is the most "
                                          "defensible reading (TABLES.md).",
        "geometry": "8 mm × 2 mm (§3.1 and §3.2.2); 0.2 mm = the bitumen spheres' diameter (200 µm)",
        "normal_equals_shear": "Eqs. 15–18",
        "cylinder_wall_N_m": "§3.2.2: cylinder contact stiffness 10² N/m (from a calibration in [42])",
        "caveat": "Table 8 cannot produce the paper's own master curves (Figs. 5–7): δ at 10 Hz is "
                  "1.7–3.4° and |G*| plateaus at K_m (5.5–22.7 MPa) where the text reports 10⁸–10⁹ Pa; "
                  "see docs/seeds.md",
    }
    if with_phases:
        p.update(filler_volume_fraction=vf / 100.0, rubber_volume_fraction=vr / 100.0,
                 densities_kg_m3=dict(VIGNALI_DEM_DENSITY), rubber_G_Pa=1.5e6)
        prov.update({
            "filler_volume_fraction, rubber_volume_fraction":
                f"Table 5 ({vf} %, {vr} %): the paper says the sphere numbers follow Table 5, and Table 5 is "
                "what Table 3's densities (2.73, 1.01 Mg/m³, S_b ≈ 1.03) give; the DEM text's densities "
                "(1040/2560/1200) would give other fractions (TABLES.md), so Table 5 is used as printed",
            "densities_kg_m3": "the DEM text's sphere densities (1040, 2560, 1200 kg/m³), recorded; the "
                               "virtual DSR scales the density per frequency (quasi-static), so they do not "
                               "enter the result (the paper used no density scaling)",
            "filler and rubber spheres": "the paper's 100 µm filler/rubber spheres in 200 µm bitumen are "
                                         "lattice sites of the one spacing here (a simple-cubic lattice has one "
                                         "size); the phase VOLUMES are the paper's",
            "rubber_G_Pa": "not printed (project's choice, 1.5 MPa, a crumb-rubber shear modulus)",
            "double counting": "Table 8 is the fit of the whole mastic; the paper puts those contacts "
                               "between spheres AND adds filler/rubber spheres, so the filler counts twice "
                               "— reproduced as the paper did it, stated here",
        })
    p["provenance"] = prov
    return p


# ------------------------------------------------------------------ Lin et al., DSR specimen
_LIN_DSR = {
    "command": "dsr",
    "diameter_mm": 5.0, "gap_mm": 1.0, "particle_mm": 0.1, "test_temperature_C": 64.0,
    "bitumen_filler_rule": "lin",
    # Table 2 / §6.1.1: filler < 75 µm, mean 14.592 µm, "normal distribution" (laser diffraction)
    "filler_gradation_um": {"1": 1.0, "5": 5.5, "10": 22.0, "14.592": 50.0, "20": 82.0, "30": 99.5,
                            "75": 100.0},
    "filler_rigid_clumps": True,
    # §4.2.2: filler-asphalt ratio 0.9 by mass; Eq. 6.1: volumes from masses and densities
    "masses_g": {"bitumen": 1.0, "limestone": 0.9},
    "densities_kg_m3": {"bitumen": 1030.0, "limestone": 2750.0},
    "provenance": {
        "paper": "Lin et al. (000_c5017afdd8f4c12b.txt)",
        "geometry": "§6.1.2: the 25 mm × 1 mm DSR specimen discretised to 5 mm × 1 mm; 64 °C (§6.3)",
        "particle_mm": "not printed (\"graded spherical elements\"); 0.1 mm is the project's choice "
                       "(50 × 10 sites across the 5 × 1 mm specimen, ~20,000 spheres)",
        "filler": "Table 2: limestone 2.750 g/cm³, mean size 14.592 µm; §6.1.1 normal size distribution "
                  "(the cumulative curve here is a normal of mean 14.6 µm, σ ≈ 6 µm: the figure's numbers "
                  "are not printed). Clumps of 14.6 µm are far below a 0.1 mm site, so every grain is one "
                  "site here (stated, not hidden)",
        "masses_g, densities_kg_m3": "§4.2.2: filler-asphalt ratio 0.9 by mass; Eq. 6.1 (not printed) read as "
                                     "V = m/ρ with limestone 2750 kg/m³ (Table 2) and asphalt 1030 kg/m³ "
                                     "(not printed: project's choice) → 25.2 % filler by volume",
        "bitumen_filler_rule": "Eq. 6.3 as written: 1/K′m = 1/K + 1/Km, the other elements unchanged",
        "binder": "Lin et al. print no Burgers values (Figs. 3–4 only): give Km_Pa, Cm_Pa_s, Kk_Pa, "
                  "Ck_Pa_s yourself ({\"preset\": \"lin-dsr\", \"Km_Pa\": ...})",
    },
}


# ------------------------------------------------------------------ capsule study, prism
_CAPSULE = {
    "command": "dynmod",
    "size_mm": [50.0, 50.0, 80.0],
    "element_mm": 1.95,
    "aggregate_fraction": 0.45,
    "gradation_mm": {"2": 0.0, "4": 35.0, "8": 100.0},
    "contact_delta": 1.88,
    "shear_ratio_mastic": 0.10,
    "aggregate_E_Pa": 1.2e11,
    "shear_ratio_aggregate": 0.05,
    "strain": 1e-4,
    "provenance": {
        "paper": "capsule–asphalt mixture study (001_a2a2842c9a598cd4.txt)",
        "size_mm": "§4.1: 80 × 50 × 50 mm³, loaded along 80 mm (uniaxial tension–compression)",
        "element_mm": "1.95 mm gives 28,392 lattice elements (27,040 free + two plate layers), the paper's "
                      "27,646 particles; the paper's particles are not of one size (2,739 aggregates > 2 mm "
                      "among 24,907 mastic elements), a lattice's are",
        "aggregate_fraction, gradation_mm": "not printed: 45 % by volume of grains 2–8 mm (35 % "
                                            "passing 4 mm), ~2,700 grains > 2 mm asked for (the paper's 2,739)",
        "contact_delta": "Eq. 6: κ = E·A·δ/L, η = C·A·δ/L, δ = 1.88 (mastic), A = π r² of the contacting "
                         "spheres, L = sum of radii",
        "shear_ratio_mastic": "α = κs/κn = 0.10 for every contact involving mastic",
        "aggregate_E_Pa, shear_ratio_aggregate": "§4.1: aggregate phase elastic, 1.20×10⁸ kPa, ratio 0.05",
        "cases": "Case 1: every mastic element modified (--modified-fraction all); Case 2: 0.30 wt % of the "
                 "mixture (--modified-fraction 0.003; the paper: 235 of 24,907 mastic elements, 2,355 contacts); "
                 "1, 2, 5, 10 Hz at strain 1e-4 (§4.2)",
        "mastic": "the GK parameters of AM-0/2.5/10 come from ref. [4] and are NOT printed: give them "
                  "({\"preset\": \"capsule-prism\", \"Km_Pa\": ..., \"modified\": {...}})",
    },
}

PRESETS: dict = {
    "dsr-example": {
        "name": "dsr-example",
        "command": "dsr",
        "reference": "this project's example binder (docs/dem3d.md, dem3d/studies.py P)",
        "provenance": {"paper": "none: PROJECT'S NUMBERS", "note": ("a macroscopic shear Burgers binder with relaxation times "
                       "of 2 s (Maxwell) and 5 s (Kelvin), used by the docs' first dsr command and the "
                       "convergence, law-comparison and scaling studies")},
        "Km_Pa": 2.0e7, "Cm_Pa_s": 4.0e7, "Kk_Pa": 1.0e6, "Ck_Pa_s": 5.0e6,
    },
    "dynmod-example": {
        "name": "dynmod-example",
        "command": "dynmod",
        "reference": "this project's example mastic (docs/dem3d.md, samples/demo.py step 7)",
        "provenance": {"paper": "none: PROJECT'S NUMBERS", "note": ("a macroscopic tensile Burgers mastic (Km 30 GPa, Kk 9 GPa) "
                       "for the dynamic-modulus prism of the docs and the demo; the capsule study's own "
                       "generalized Kelvin parameters come from its ref. [4] and are not printed")},
        "Km_Pa": 3.0e10, "Cm_Pa_s": 4.0e9, "Kk_Pa": 9.0e9, "Ck_Pa_s": 4.5e8,
    },
    **{f"vignali-{n.lower()}": _vignali(n, False) for n in VIGNALI_TABLE8},
    **{f"vignali-{n.lower()}-mastic": _vignali(n, True) for n in VIGNALI_TABLE8},
    "lin-dsr": _LIN_DSR,
    "capsule-prism": _CAPSULE,
}


# every preset names itself (``asphalt-dem params`` prints it; dsr/dynmod ignore the descriptive keys)
for _n, _p in PRESETS.items():
    _p.setdefault("name", _n)
#: keys of a preset that describe it (``dsr``/``dynmod`` read only the numbers)
META = ("name", "command", "reference", "provenance")


def resolve(name):
    """A copy of the named parameter set; an unknown name is an InputError listing the known ones."""
    if name not in PRESETS:
        raise InputError(f"unknown preset {name!r}", field="preset",
                         fix=f"use one of {', '.join(sorted(PRESETS))}")
    return copy.deepcopy(PRESETS[name])


def expand(params, where="--params"):
    """A parameter dict that names a preset (``"preset": NAME``) → the preset updated by the dict's
    own keys (the overrides win); any other dict is returned unchanged."""
    if not isinstance(params, dict) or "preset" not in params:
        return params
    base = resolve(params["preset"])
    base.update({k: v for k, v in params.items() if k != "preset"})
    return base


def read_params(path):
    """A ``--params`` file as a dict: a P.json; a ``fit`` JSON (``{"params": {...}}``) is accepted too, and so
    is the name of a preset or a P.json naming one (``{"preset": NAME, ...overrides}``)."""
    p = Path(path)
    if not p.exists() and str(path) in PRESETS:
        return resolve(str(path))
    try:
        data = json.loads(p.read_text())
    except FileNotFoundError:
        raise InputError("file not found", path=p, fix="give the path of a JSON parameter file, or a preset name: "
                         + ", ".join(sorted(PRESETS))) from None
    except json.JSONDecodeError as e:
        raise InputError(f"not valid JSON ({e.msg} at line {e.lineno})", path=p,
                         fix='write e.g. {"Km_Pa": 2e7, "Cm_Pa_s": 4e7, "Kk_Pa": 1e6, "Ck_Pa_s": 5e6}') from None
    if not isinstance(data, dict):
        raise InputError("top level must be an object", path=p, fix="write a JSON object of parameters")
    if isinstance(data.get("params"), dict):
        data = {**data["params"], **{k: v for k, v in data.items() if k != "params" and not isinstance(v, (dict, list, str))}}
    return expand(data, str(p))
