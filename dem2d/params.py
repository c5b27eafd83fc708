"""Contact classes, parameter sets (JSON or named preset) and the class table the kernel reads.

Contact classes follow from the phases of the two disks (phase ids: 1 mortar, 2 aggregate, 3 RAP):

| class | disks | default law |
|---|---|---|
| ``agg_same`` | aggregate–aggregate, same grain | linear |
| ``rap_same`` | RAP–RAP, same grain | linear |
| ``agg_agg`` | aggregate–aggregate, different grains | linear |
| ``agg_rap`` | aggregate–RAP (different grains) | linear |
| ``rap_rap`` | RAP–RAP, different grains | linear |
| ``mortar`` | mortar–mortar | burgers |
| ``agg_mortar`` | aggregate–mortar | spring+burgers |
| ``rap_mortar`` | RAP–mortar (aged binder film) | spring+burgers |

Units of a parameter file (PFC2D convention, disks of unit thickness): stiffnesses in N/m and
viscosities in N·s/m **per metre of specimen thickness** (the engine multiplies them by the thickness),
strengths in Pa (a bond's strength force is strength × 2 r × thickness, r the smaller radius),
densities in kg/m³. Presets: ``sheng2020`` (default, Sheng et al. 2020 Tables 4–5, reading in
docs/seeds.md) and ``project2026`` (the numbers used before those tables were at hand, docs/dem2d.md).
RAP-dependent tables (``friction_by_rap_pct``, ``bond_stiffness_by_rap_pct``) interpolate linearly between
the listed contents and hold constant beyond them.
"""
from __future__ import annotations

import copy
import json
import math
from pathlib import Path

import numpy as np

from asphalt_dem.errors import InputError
from asphalt_dem.phases import is_mortar_bearing

from rheology import discrete

from . import contacts
from .contacts import core

CLASSES = ("agg_same", "rap_same", "agg_agg", "agg_rap", "rap_rap", "mortar", "agg_mortar", "rap_mortar")
CLASS_ID = {c: i for i, c in enumerate(CLASSES)}
#: class-table columns, read by these names (the kernel, the engine, softening, the hard core): 10
#: instantaneous normal stiffness (the frictional contact's, and the reference overlap at a break), 11 shear,
#: 12 friction, 13/14 tensile/shear bond strength (N), 15-19 the softening bond (contacts/softening.py: shape,
#: δcn, δcs, mixed-mode exponent, κ_end; shape 0 = brittle), 20 the hard core's overlap fraction
#: (contacts/core.py; 1e300: none), then the law's rheology.discrete row per direction (normal, shear: NCOEF
#: numbers each). Column 9 (softening.C_PSI) holds the bridging knee's force ratio ψ of a ``bridging`` bond. Column 0 (C_ONE) is 1 where both rows have the one-state form
#: (rheology.discrete.one_state_form: at most one state, no Δu term; linear, burgers, spring+burgers), which
#: the kernel steps on a straight line; other rows take its loop over the states. Columns 1-8 are free (the
#: law's five numbers before the rows; kept free so that the named columns kept their positions).
C_ONE = 0
C_KN, C_KS, C_MU, C_TN, C_TS = 10, 11, 12, 13, 14
C_CORE = core.C_CORE
C_ROW_N = 21
C_ROW_S = C_ROW_N + contacts.NCOEF
NCOL = C_ROW_S + contacts.NCOEF


def class_of(pi, pj, same_grain):
    """Contact class name of two disks of phases pi, pj (1 mortar, 2 aggregate, 3 RAP)."""
    a, b = sorted((int(pi), int(pj)))
    if a == 1 and b == 1:
        return "mortar"
    if a == 1:
        return "agg_mortar" if b == 2 else "rap_mortar"
    if a == 2 and b == 2:
        return "agg_same" if same_grain else "agg_agg"
    if a == 3 and b == 3:
        return "rap_same" if same_grain else "rap_rap"
    return "agg_rap"


def class_lookup():
    """int32 table [phase_i, phase_j, same_grain] -> class id, for kernels (phases 1..3)."""
    t = np.full((4, 4, 2), -1, np.int32)
    for a in (1, 2, 3):
        for b in (1, 2, 3):
            for s in (0, 1):
                t[a, b, s] = CLASS_ID[class_of(a, b, bool(s))]
    return t


#: the classes with a mortar-bearing phase (asphalt_dem.phases.MORTAR_BEARING), in CLASSES order
MORTAR_BEARING_CLASSES = tuple(c for c in CLASSES if any(
    class_of(a, b, bool(s)) == c and is_mortar_bearing(a, b) for a in (1, 2, 3) for b in (1, 2, 3) for s in (0, 1)))


_MORTAR = dict(Kmn=1.0e9, Cmn=3.0e10, Kkn=0.5e9, Ckn=2.5e9, Kms=0.4e9, Cms=1.2e10, Kks=0.2e9, Cks=1.0e9)
_AGED = {k: v * (1.5 if k.startswith("K") else 2.0) for k, v in _MORTAR.items()}

#: Sheng et al. (2020) Table 5 in the reading of docs/seeds.md (rows 1-4 Maxwell, 5-8 Kelvin; viscosities
#: with the stiffness rows' 10^9 multiplier, N s/m; unit thickness: per metre)
SHENG_BURGERS = dict(Kmn=70.0e9, Cmn=6.0e9, Kms=25.0e9, Cms=2.0e9, Kkn=4.0e9, Ckn=0.5e9, Kks=1.5e9, Cks=0.1e9)
#: Table 4: the particle spring (normal = shear) and the linear contact of two such springs in series
SHENG_PARTICLE_K = 2.0e9
SHENG_CONTACT_K = 1.0e9  # Table 4: the contact value = 1/(1/2.0e9 + 1/2.0e9), two particle springs in series
_SH_BOND = {"tensile_strength_Pa": 1.0e6, "shear_strength_Pa": 2.0e6}  # project's choice (provenance)
_SH_GRAIN = {"tensile_strength_Pa": 30e6, "shear_strength_Pa": 60e6}  # project's choice (provenance)
_SH_LIN = {"law": "linear", "kn": SHENG_CONTACT_K, "ks": SHENG_CONTACT_K}
_SH_SB = {"law": "spring+burgers", "Kn": SHENG_PARTICLE_K, "Ks": SHENG_PARTICLE_K, **SHENG_BURGERS}

#: named presets. ``sheng2020`` (the default): Sheng et al. (2020) Tables 4-5 and the RAP-dependent lists
#: of their text; ``project2026``: the numbers this project used before the tables were at hand.
PRESETS = {
    "sheng2020": {
        "name": "sheng2020",
        "reference": ("Sheng, Jia, Lv, Chen, Zhao, Wang, Meng (2020), Study on mesoscopic mechanics of recycled "
                      "asphalt mixture in the indirect tensile test (PFC2D ITT of 0/10/20/40 % RAP mixtures): "
                      "Tables 4-5 and Sect. 3.2"),
        "provenance": (
            "PAPER: Table 4 (aggregate and reclaimed-aggregate particles 2.0e9 N/m normal = shear, density 2650 "
            "kg/m3; the linear contact inside and between aggregates 1.0e9 N/m = two particle springs in series); "
            "Table 5 (mortar Burgers contact K_mn 70, C_mn 6.0, K_ms 25, C_ms 2.0, K_kn 4.0, C_kn 0.5, K_ks 1.5, "
            "C_ks 0.1, x1e9 N/m and N s/m per metre of thickness: rows 1-4 Maxwell, 5-8 Kelvin, the viscosities "
            "with the stiffness rows' 1e9 multiplier); aggregate-mortar and RAP-mortar = the particle spring in "
            "series with the Burgers element (Fig. 5b); friction at all contacts 0.5/0.3/0.1/0.1 and bond "
            "stiffness 4/1/0.5/1 at 0/10/20/40 % RAP (Sect. 3.2, 'respectively'). READING: the bond stiffness "
            "has no unit; it multiplies the stiffnesses of the mortar-bearing contacts relative to the 0 % RAP "
            "value (4), because Table 5's friction 0.5 is the 0 % RAP value, so Tables 4-5 are read as the 0 % "
            "specimen. PROJECT'S CHOICES (the paper gives none readable): bond strengths ('the bond strength of "
            "the digital specimens was 4 %' has no quantity) 1.0 MPa tensile / 2.0 MPa shear for every bond "
            "outside a grain, one value for all classes so that any RAP effect comes from the paper's own "
            "RAP-dependent numbers, and of the size that gives the ITS of about 1 MPa of a 25 C lab mixture; "
            "30/60 MPa inside a grain (rock); mortar density 2300 kg/m3 (Table 4 covers aggregates only); "
            "local damping 0.05 and the plates (docs/dem2d.md). See docs/seeds.md."),
        "units": "stiffness N/m and viscosity N s/m per metre thickness; strength Pa; density kg/m3",
        "density_kg_m3": {"mortar": 2300.0, "aggregate": 2650.0, "rap": 2650.0},
        "damping": 0.05,
        "plate": {"friction": 0.5, "stiffness_factor": 2.0},
        "friction_by_rap_pct": {"0": 0.5, "10": 0.3, "20": 0.1, "40": 0.1},
        "bond_stiffness_by_rap_pct": {"0": 4.0, "10": 1.0, "20": 0.5, "40": 1.0},
        "bond_stiffness_reference": 4.0,
        "rap_factor_classes": ["mortar", "agg_mortar", "rap_mortar"],
        # no class gives its own "friction": friction_by_rap_pct holds for every contact (a class's own
        # "friction", e.g. in a --params file over this preset, would win for that class)
        "classes": {
            "agg_same": {**_SH_LIN, **_SH_GRAIN},
            "rap_same": {**_SH_LIN, **_SH_GRAIN},
            "agg_agg": {**_SH_LIN, **_SH_BOND},
            "agg_rap": {**_SH_LIN, **_SH_BOND},
            "rap_rap": {**_SH_LIN, **_SH_BOND},
            "mortar": {"law": "burgers", **SHENG_BURGERS, **_SH_BOND},
            "agg_mortar": {**_SH_SB, **_SH_BOND},
            "rap_mortar": {**_SH_SB, **_SH_BOND},
        },
    },
    "project2026": {
        "name": "project2026",
        "reference": "this project's numbers of 2026-12-13 (the default until Sheng et al.'s Tables 4-5 were at hand)",
        "provenance": ("PROJECT'S NUMBERS, not the values of Sheng et al.'s Tables 4-5 (which were not available "
                       "then): Sheng's structure (laws per class) with the friction list 0.5/0.3/0.1/0.1 misread as "
                       "per contact class (aggregate-aggregate, aggregate-mortar, mortar, RAP-mortar), a mortar "
                       "with relaxation times of seconds (Kmn 1e9, Cmn 3e10 N s/m per m), aggregate 1.5e10 N/m, an "
                       "aged RAP film (Burgers stiffness x1.5, viscosity x2), a bond stiffness factor growing with "
                       "RAP (1.0/1.08/1.16/1.32) and strengths that give ITS about 1 MPa; kept so the two can be "
                       "compared (docs/dem2d.md, docs/seeds.md)"),
        "units": "stiffness N/m and viscosity N s/m per metre thickness; strength Pa; density kg/m3",
        "density_kg_m3": {"mortar": 2300.0, "aggregate": 2650.0, "rap": 2550.0},
        # local damping: low on purpose. PFC's 0.7 acts as a rate-dependent resistance while cracks grow
        # and raised the peak by 15-20 % and made it rate dependent (docs/dem2d.md); the Burgers dashpots
        # dissipate already
        "damping": 0.05,
        "plate": {"friction": 0.5, "stiffness_factor": 2.0},
        "bond_stiffness_factor_by_rap_pct": {"0": 1.0, "10": 1.08, "20": 1.16, "40": 1.32},
        "rap_factor_classes": ["mortar", "rap_mortar"],
        "classes": {
            "agg_same": {"law": "linear", "kn": 1.5e10, "ks": 0.6e10, "tensile_strength_Pa": 30e6,
                         "shear_strength_Pa": 60e6, "friction": 0.5},
            "rap_same": {"law": "linear", "kn": 1.5e10, "ks": 0.6e10, "tensile_strength_Pa": 30e6,
                         "shear_strength_Pa": 60e6, "friction": 0.5},
            "agg_agg": {"law": "linear", "kn": 5.0e9, "ks": 2.0e9, "tensile_strength_Pa": 1.0e6,
                        "shear_strength_Pa": 2.0e6, "friction": 0.5},
            "agg_rap": {"law": "linear", "kn": 5.0e9, "ks": 2.0e9, "tensile_strength_Pa": 0.9e6,
                        "shear_strength_Pa": 1.8e6, "friction": 0.5},
            "rap_rap": {"law": "linear", "kn": 5.0e9, "ks": 2.0e9, "tensile_strength_Pa": 0.8e6,
                        "shear_strength_Pa": 1.6e6, "friction": 0.5},
            "mortar": {"law": "burgers", **_MORTAR, "tensile_strength_Pa": 1.3e6,
                       "shear_strength_Pa": 2.6e6, "friction": 0.1},
            "agg_mortar": {"law": "spring+burgers", "Kn": 3.0e10, "Ks": 1.2e10, **_MORTAR,
                           "tensile_strength_Pa": 1.0e6, "shear_strength_Pa": 2.0e6, "friction": 0.3},
            "rap_mortar": {"law": "spring+burgers", "Kn": 3.0e10, "Ks": 1.2e10, **_AGED,
                           "tensile_strength_Pa": 0.8e6, "shear_strength_Pa": 1.6e6, "friction": 0.1},
        },
    },
}
DEFAULT_PRESET = "sheng2020"


def _num(v, field, path, positive=True, allow_inf=False):
    try:
        x = float(v)
    except (TypeError, ValueError):
        raise InputError(f"{v!r} is not a number", path=path, field=field, fix="give a number") from None
    if math.isnan(x) or (math.isinf(x) and not allow_inf):
        raise InputError(f"{x} is not a finite number", path=path, field=field, fix="give a finite number")
    if x < 0 or (positive and x == 0):
        raise InputError(f"{x} must be {'positive' if positive else 'non-negative'}", path=path, field=field,
                         fix="parameters are magnitudes in SI units")
    return x


def _merge(base, over):
    out = copy.deepcopy(base)
    for k, v in over.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = _merge(out[k], v)
        else:
            out[k] = v
    return out


def load_params(preset=None, path=None):
    """A parameter set: a named preset, or a JSON file (which may say ``"base": PRESET`` and override)."""
    if path is not None:
        path = Path(path)
        try:
            d = json.loads(path.read_text())
        except FileNotFoundError:
            raise InputError("no such file", path=path, fix="give a parameter JSON file") from None
        except (json.JSONDecodeError, UnicodeDecodeError) as e:
            raise InputError(f"not valid JSON ({e})", path=path, fix="check the file's syntax") from None
        if not isinstance(d, dict):
            raise InputError("the parameter file must hold a JSON object", path=path, fix="see docs/dem2d.md")
        if "base" in d:
            base = d.pop("base")
            if not isinstance(base, str) or base not in PRESETS:
                raise InputError(f"unknown base preset {base!r}", path=path, field="base",
                                 fix=f"choose one of {sorted(PRESETS)} (asphalt-dem params NAME prints one)")
            d.setdefault("provenance", f"{path.name} over the preset {base}")
            d = _merge(load_params(preset=base), d)
        d.setdefault("name", path.stem)
        validate(d, path)
        return d
    name = preset or DEFAULT_PRESET
    if name not in PRESETS:
        raise InputError(f"unknown preset '{name}'", field="preset", fix=f"choose one of {sorted(PRESETS)}")
    d = copy.deepcopy(PRESETS[name])
    validate(d, None)
    return d


def validate(d, path):
    """Check every number (positive, finite) and every law and class name; errors name the field."""
    cl = d.get("classes")
    if not isinstance(cl, dict) or not cl:
        raise InputError("no contact classes", path=path, field="classes",
                         fix=f"give a 'classes' object with entries among {list(CLASSES)}")
    for name, c in cl.items():
        if name not in CLASSES:
            raise InputError(f"unknown contact class '{name}'", path=path, field=f"classes.{name}",
                             fix=f"use class names among {list(CLASSES)}")
        law = contacts.get(c.get("law", ""))
        try:
            law.check(c, f"classes.{name}")
        except InputError as e:
            raise InputError(str(e), path=path) from None
        for k in ("tensile_strength_Pa", "shear_strength_Pa"):
            x = _num(c.get(k, math.inf), f"classes.{name}.{k}", path, allow_inf=True)
            if k in c:
                c[k] = x  # "inf" (as summary.json writes an unbreakable bond) becomes the number
        _num(c.get("friction", 0.0), f"classes.{name}.friction", path, positive=False)
        _check_softening(c, name, path)
        if "core_overlap_fraction" in c:
            _num(c["core_overlap_fraction"], f"classes.{name}.core_overlap_fraction", path, allow_inf=True)
    for ph, v in d.get("density_kg_m3", {}).items():
        _num(v, f"density_kg_m3.{ph}", path)
    dmp = _num(d.get("damping", 0.0), "damping", path, positive=False)
    if dmp >= 1:
        raise InputError(f"local damping {dmp} must be below 1", path=path, field="damping",
                         fix="use 0 (none) to 0.8 (PFC's usual 0.7)")
    for k, v in d.get("plate", {}).items():
        _num(v, f"plate.{k}", path, positive=(k != "friction"))
    if "bond_stiffness_factor_by_rap_pct" in d and "bond_stiffness_by_rap_pct" in d:
        raise InputError("both bond_stiffness_factor_by_rap_pct and bond_stiffness_by_rap_pct are given",
                         path=path, field="bond_stiffness_by_rap_pct",
                         fix="give one: factors, or printed values with bond_stiffness_reference")
    for key, positive in (("bond_stiffness_factor_by_rap_pct", True), ("bond_stiffness_by_rap_pct", True),
                          ("friction_by_rap_pct", False)):
        _rap_table(d, key, path, positive)
    if "bond_stiffness_by_rap_pct" in d:
        _num(d.get("bond_stiffness_reference", 1.0), "bond_stiffness_reference", path)
    fc = d.get("rap_factor_classes", [])
    if not isinstance(fc, list) or any(c not in CLASSES for c in fc):
        raise InputError(f"rap_factor_classes {fc!r} must be a list of class names", path=path,
                         field="rap_factor_classes", fix=f"use class names among {list(CLASSES)}")


def _rap_table(d, key, path, positive):
    """A {RAP %: value} table: keys are RAP contents 0-100, values checked numbers; returns (xs, ys) sorted."""
    tab = d.get(key)
    if tab is None:
        return None
    if not isinstance(tab, dict) or not tab:
        raise InputError(f"{key} must be an object {{RAP %: value}}", path=path, field=key,
                         fix='e.g. {"0": 0.5, "10": 0.3, "20": 0.1, "40": 0.1}')
    pts = []
    for k, v in tab.items():
        try:
            x = float(k)
        except (TypeError, ValueError):
            x = float("nan")
        if not (0.0 <= x <= 100.0):
            raise InputError(f"{k!r} is not a RAP content in %", path=path, field=f"{key}.{k}",
                             fix="keys are RAP contents 0-100 (% of the aggregate)")
        pts.append((x, _num(v, f"{key}.{k}", path, positive=positive)))
    pts.sort()
    return np.array([a for a, _ in pts]), np.array([b for _, b in pts])


def rap_friction(d, rap_pct):
    """The friction of every contact at the specimen's RAP content (``friction_by_rap_pct``, linear
    interpolation between the listed contents, constant beyond), or None without such a table."""
    t = _rap_table(d, "friction_by_rap_pct", None, False)
    return None if t is None else float(np.interp(rap_pct, *t))


#: the keys of the ``bridging`` softening (contacts/softening.py): the knee's force ratio ψ and the tail's end
BRIDGING_KEYS = ("bridging_force_ratio", "bridging_opening_m")


def _check_softening(c, name, path):
    """The softening keys of a class (the snap-back minimum needs the bond radius: build_table checks it)."""
    from .contacts import softening as soft

    sh = c.get("softening", "none")
    if sh not in soft.SHAPES:
        raise InputError(f"unknown softening '{sh}'", path=path, field=f"classes.{name}.softening",
                         fix=f"choose one of {sorted(soft.SHAPES)}")
    for k in ("fracture_energy_J_m2", "fracture_energy_shear_J_m2", "mixed_mode_exponent"):
        if k in c:
            v = _num(c[k], f"classes.{name}.{k}", path, allow_inf=(k == "mixed_mode_exponent"))
            if k == "mixed_mode_exponent" and v < 1:
                raise InputError(f"mixed_mode_exponent {v} must be at least 1", path=path,
                                 field=f"classes.{name}.{k}", fix="use 2 (quadratic onset) or more")
    for k in BRIDGING_KEYS:
        if k in c:
            v = _num(c[k], f"classes.{name}.{k}", path, positive=(k == "bridging_opening_m"))
            if k == "bridging_force_ratio" and not v < 1.0:
                raise InputError(f"bridging_force_ratio {v} must be below 1 (the knee's force / the strength)",
                                 path=path, field=f"classes.{name}.{k}", fix="use 0 (no tail) to about 0.5")
            if sh != "bridging":
                raise InputError(f"{k} is a key of the 'bridging' softening, not of '{sh}'", path=path,
                                 field=f"classes.{name}.{k}", fix='set "softening": "bridging" or drop the key')
    if sh == "bridging":
        for k in BRIDGING_KEYS:
            if k not in c:
                raise InputError(f"softening 'bridging' needs {k}", path=path, field=f"classes.{name}.{k}",
                                 fix=("give the knee's force ratio ψ (0 to < 1; 0 = the bilinear bond)"
                                      if k == "bridging_force_ratio" else
                                      "give the normal cohesive opening (m) where the tail ends, at least the "
                                      "first branch's δc = 2 G_f/strength"))
    if sh == "none":
        return
    if "fracture_energy_J_m2" not in c:
        raise InputError(f"softening '{sh}' needs a mode-I fracture energy", path=path,
                         field=f"classes.{name}.fracture_energy_J_m2",
                         fix="give G_f in J/m² per unit bond area 2·r·t (see min_fracture_energy_J_m2)")
    for k in ("tensile_strength_Pa", "shear_strength_Pa"):
        if not math.isfinite(float(c.get(k, math.inf))):
            raise InputError(f"a softening bond needs a finite {k}", path=path, field=f"classes.{name}.{k}",
                             fix="give the bond strength in Pa")


def _law_params(d, class_name, thickness_m, rap_pct, time_scale=1.0):
    """(law module, its coefficients in SI) of a class: per metre of thickness times the thickness, the
    stiffnesses (``law.STIFFNESS``) times the RAP bond factor where the class is one of the
    ``rap_factor_classes``, the viscosities (``law.VISCOUS``) divided by ``time_scale``. A list-valued
    coefficient (gk:N) stays a list."""
    c = d["classes"][class_name]
    law = contacts.get(c["law"])
    f = rap_factor(d, rap_pct) if class_name in set(d.get("rap_factor_classes", [])) else 1.0
    p = {}
    for k in law.PARAMS:
        v = np.asarray(c[k], float) * thickness_m
        if k in law.VISCOUS:
            v = v / time_scale
        if k in law.STIFFNESS:
            v = v * f
        p[k] = float(v) if v.ndim == 0 else v
    return law, p


def _soft_class(d, class_name, r_bond_m, thickness_m, rap_pct):
    """(shape, Ft, Ts, kn_inst, ks_inst, area, mixed-mode exponent p) of a class (SI, forces in N)."""
    from .contacts import softening as soft

    c = d["classes"][class_name]
    law, p = _law_params(d, class_name, thickness_m, rap_pct)
    _, _, (kn, ks) = law.coefficients(p, 1.0)  # instantaneous stiffnesses do not depend on dt
    area = 2.0 * float(r_bond_m) * thickness_m
    Ft = float(c.get("tensile_strength_Pa", math.inf)) * area
    Ts = float(c.get("shear_strength_Pa", math.inf)) * area
    shape = soft.SHAPES.get(c.get("softening", "none"), 0)
    return shape, Ft, Ts, float(kn), float(ks), area, float(c.get("mixed_mode_exponent", math.inf))


def min_fracture_energy_J_m2(params, class_name, r_bond_m, thickness_m=1.0, rap_pct=0.0):
    """(GI_min, GII_min) in J/m² of bond area 2·r·t: the fracture energies below which a softening bond of
    this class snaps back in series with the law's instantaneous stiffness (bilinear: the elastic energy at
    the strength, F²/(2 k A); exponential: twice that × (1 − 10⁻³)); see contacts/softening.py.
    A class without ``softening`` is taken as bilinear."""
    from .contacts import softening as soft

    shape, Ft, Ts, kn, ks, area, _ = _soft_class(params, class_name, r_bond_m, thickness_m, rap_pct)
    shape = shape or 1
    return soft.min_energy(Ft, kn, area, shape), soft.min_energy(Ts, ks, area, shape)


def softening_energies(params, class_name, r_bond_m, thickness_m=1.0, rap_pct=0.0):
    """(GI, GII) in J/m² that a softening class runs with (GII by the default rule if not given)."""
    c = params["classes"][class_name]
    GI_min, GII_min = min_fracture_energy_J_m2(params, class_name, r_bond_m, thickness_m, rap_pct)
    GI = float(c["fracture_energy_J_m2"])
    GII = float(c["fracture_energy_shear_J_m2"]) if "fracture_energy_shear_J_m2" in c else GI * GII_min / GI_min
    return GI, GII


def rap_factor(d, rap_pct):
    """Bond-stiffness factor for the specimen's RAP content (linear interpolation in the preset's table,
    constant beyond its ends): ``bond_stiffness_factor_by_rap_pct`` as factors, or
    ``bond_stiffness_by_rap_pct`` divided by ``bond_stiffness_reference`` (the value at which the class
    stiffnesses hold). It multiplies every stiffness of the ``rap_factor_classes``."""
    t = _rap_table(d, "bond_stiffness_factor_by_rap_pct", None, True)
    if t is not None:
        return float(np.interp(rap_pct, *t))
    t = _rap_table(d, "bond_stiffness_by_rap_pct", None, True)
    if t is not None:  # printed values, relative to the one the contact tables hold at
        return float(np.interp(rap_pct, *t)) / float(d.get("bond_stiffness_reference", 1.0))
    return 1.0


def build_table(d, used, dt, thickness_m, r_bond_m, time_scale=1.0, rap_pct=0.0):
    """The float64 class table [n_classes, NCOL] (columns: the ``C_*`` names above) and per-class element
    info: ``elems`` [n_classes, 8] = (Km, Cm, Kk, Ck) normal then shear (Maxwell part, first Kelvin element; a
    summary), ``kdt`` [n_classes, 2] the instantaneous stiffnesses (for the critical time step), the RAP factor.

    ``time_scale``: the loading runs ``time_scale`` times faster than in the lab, so every viscosity is
    divided by it (relaxation times shrink with the loading time: Deborah numbers are kept).
    ``r_bond_m[c]``: the radius used for the bond strength of class c.
    """
    P = np.zeros((len(CLASSES), NCOL))
    P[:, C_ONE] = 1.0  # (an unused class: zero rows, trivially one-state)
    elems = np.zeros((len(CLASSES), 8))
    elems[:] = np.inf
    kdt = np.zeros((len(CLASSES), 2))
    fac = rap_factor(d, rap_pct)
    mu_rap = rap_friction(d, rap_pct)  # every class without its own "friction"
    for name in used:
        if name not in d["classes"]:
            raise InputError(f"the specimen has '{name}' contacts but the parameters do not define that class",
                             field=f"classes.{name}", fix=f"add '{name}' (or start from \"base\": \"sheng2020\")")
        c = d["classes"][name]
        law, p = _law_params(d, name, thickness_m, rap_pct, time_scale)
        row_n, row_s, (kn_el, ks_el) = law.coefficients(p, dt)
        i = CLASS_ID[name]
        P[i, C_ROW_N:C_ROW_N + contacts.NCOEF] = row_n
        P[i, C_ROW_S:C_ROW_S + contacts.NCOEF] = row_s
        P[i, C_ONE] = float(discrete.one_state_form(row_n) and discrete.one_state_form(row_s))
        P[i, C_KN] = kn_el
        P[i, C_KS] = ks_el
        P[i, C_MU] = float(c["friction"]) if "friction" in c else (mu_rap if mu_rap is not None else 0.0)
        area = 2.0 * r_bond_m[i] * thickness_m
        P[i, C_TN] = float(c.get("tensile_strength_Pa", math.inf)) * area
        P[i, C_TS] = float(c.get("shear_strength_Pa", math.inf)) * area
        if c.get("softening", "none") != "none":
            _soft_columns(P[i], d, name, r_bond_m[i], thickness_m, rap_pct)
        P[i, C_CORE] = float(c.get("core_overlap_fraction", math.inf))  # the hard core (contacts/core.py)
        elems[i, 0:4] = law.elements(p, "n")
        elems[i, 4:8] = law.elements(p, "s")
        kdt[i] = (kn_el, ks_el)
    P[~np.isfinite(P)] = 1e300
    return P, elems, kdt, fac


def n_states(P):
    """How many internal states per direction the contacts keep: 1 where every class row has the one-state
    form (C_ONE; a frictional contact keeps its reference overlap in state 0), else NSTATE_MAX (the kernel
    steps the other rows over all NSTATE_MAX states, unrolled; the padding states have zero coefficients
    and stay 0)."""
    return 1 if bool(np.all(P[:, C_ONE] != 0.0)) else contacts.NSTATE_MAX


def energy_forms(d, used, thickness_m, rap_pct=0.0):
    """Per class and direction the law's stored-energy form Q (stored = ½ xᵀQx, x = (F, u₀, …, u₃); zero
    beyond the law's states): float64 [n_classes, 2, 1 + NSTATE_MAX, 1 + NSTATE_MAX]. Springs only, so it
    holds for every time step and time scale."""
    m = 1 + contacts.NSTATE_MAX
    Q = np.zeros((len(CLASSES), 2, m, m))
    for name in used:
        law, p = _law_params(d, name, thickness_m, rap_pct)
        for k, direction in enumerate("ns"):
            q = law.energy_form(p, direction)
            Q[CLASS_ID[name], k, :q.shape[0], :q.shape[1]] = q
    return Q


def _soft_columns(row, d, name, r_bond, thickness_m, rap_pct):
    """Fill the softening columns of one class row; refuse G below the snap-back minimum."""
    from .contacts import softening as soft

    shape, Ft, Ts, kn, ks, area, pexp = _soft_class(d, name, r_bond, thickness_m, rap_pct)
    GI_min, GII_min = min_fracture_energy_J_m2(d, name, r_bond, thickness_m, rap_pct)
    GI, GII = softening_energies(d, name, r_bond, thickness_m, rap_pct)
    for G, Gmin, key in ((GI, GI_min, "fracture_energy_J_m2"), (GII, GII_min, "fracture_energy_shear_J_m2")):
        if G < Gmin * (1 - 1e-12):
            raise InputError(f"fracture energy {G:.6g} J/m² is below the snap-back minimum {Gmin:.6g} J/m² "
                             f"(below it the bond snaps back in series with the law's instantaneous stiffness; bond radius "
                             f"{r_bond * 1e3:.4g} mm)", path=d.get("name"), field=f"classes.{name}.{key}",
                             fix=f"give at least {Gmin:.6g} J/m² (that value is the brittle bond)")
    dcn = soft.critical_opening(GI, Ft, area, shape)
    xend = soft.KAPPA_END.get(shape, 1.0)
    psi = 0.0
    if shape == soft.SHAPES["bridging"]:
        c = d["classes"][name]
        psi = float(c["bridging_force_ratio"])
        w = float(c["bridging_opening_m"])
        if psi > 0.0 and w < dcn * (1 - 1e-12):  # ψ = 0 is the null whatever the tail (the bilinear bond)
            raise InputError(f"bridging_opening_m {w:.6g} m ends the tail before the first branch's opening "
                             f"{dcn:.6g} m (the tail would be steeper than the first branch)", path=d.get("name"),
                             field=f"classes.{name}.bridging_opening_m",
                             fix=f"give at least {dcn:.6g} m (that value is the bilinear bond)")
        xend = max(w / dcn, 1.0)
        if psi == 0.0 or xend == 1.0:  # the nulls: the tail lies on the first branch, the bilinear law (bitwise)
            shape, psi, xend = soft.SHAPES["bilinear"], 0.0, 1.0
    row[soft.C_SHAPE] = shape
    row[soft.C_DCN] = dcn
    row[soft.C_DCS] = soft.critical_opening(GII, Ts, area, shape)
    row[soft.C_P] = pexp
    row[soft.C_XEND] = xend
    row[soft.C_PSI] = psi
