"""What a DSR mastic specimen is made of: the binder's macroscopic model read from P.json (Burgers,
generalized Kelvin ``kelvin:N``, a parallel network ``Ge_Pa``), the filler and rubber fractions (given, or
from masses and densities, Vignali et al. Eqs. 1–7), their moduli, the WLF shift, the bitumen–filler
contact rule. :class:`Mastic` owns the parsing of P.json and every refusal of it; nothing here runs a DEM.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from asphalt_dem import phases
from asphalt_dem.errors import InputError
from rheology import contact as rc
from rheology.isotherms import wlf

from . import specimen as sp
from .contacts import NMAX_KELVIN
from .contacts.burgers import Burgers
from .contacts.gk import GeneralizedKelvin

BITUMEN_DENSITY = 1030.0
#: filler/rubber shear moduli (Pa) and Poisson ratios unless P.json gives them (Lin et al. print
#: neither E_r nor ν of their limestone: the project's choice, E = 2(1+ν)G = 50 GPa)
LIMESTONE_G_PA = 20e9
LIMESTONE_POISSON = 0.25
RUBBER_G_PA = 1.5e6
RUBBER_POISSON = 0.49
#: optional cap of the filler contact stiffness, in units of the bitumen contact's Maxwell spring
#: (``filler_cap`` in P.json). NOT in Lin et al.: off by default (None). It is a cost device: local
#: density scaling keeps the MEAN density, so very stiff filler spheres (heavier) leave the bitumen
#: spheres lighter and the step shorter (33 % limestone, 0.4 mm: 189,378 steps uncapped, 31,758 with
#: a cap of 20, which lowers |G*| by up to 9 % there: docs/seeds.md)
FILLER_CAP = None
DEFAULT_STRAIN = 1e-3
#: the readings of the bitumen–filler contact (see :class:`Mastic`): "lin" = Lin et al. Eq. 6.3 as
#: written (default); "series" (two half-contacts, 2× Lin's coefficients) and "parallel" (the filler
#: spring beside the Burgers element) are named extensions without a basis in the equation
BITUMEN_FILLER_RULES = ("lin", "series", "parallel")
#: the phases of a DSR mastic specimen (asphalt_dem.phases: 1 is the bitumen matrix, alias "bitumen")
MASTIC_PHASES = (phases.MORTAR, phases.LIMESTONE, phases.RUBBER)

def burgers_G_star(params, omega):
    """Macroscopic Burgers complex shear modulus (Pa) at ω (rad/s)."""
    p = rc.burgers_macro(params)
    return Burgers.complex_stiffness({"Km": p["Km_Pa"], "Cm": p["Cm_Pa_s"], "Kk": p["Kk_Pa"],
                                      "Ck": p["Ck_Pa_s"]}, omega)


def linear_range_strain(G_star_Pa):
    """SHRP linear-viscoelastic strain limit (fraction): γ_L = 12 %·(|G*|/kPa)^−0.24 (SHRP-A-369),
    capped at 5 % where the small-strain contact kinematics stays valid."""
    return np.minimum(0.12 * (np.asarray(G_star_Pa) / 1e3) ** -0.24, 0.05)

@dataclass
class Mastic:
    """What a mastic specimen is made of (macroscopic shear parameters, SI)."""

    burgers: dict
    filler_volume_fraction: float = 0.0
    rubber_volume_fraction: float = 0.0
    limestone_G_Pa: float = LIMESTONE_G_PA
    rubber_G_Pa: float = RUBBER_G_PA
    filler_cap: float | None = FILLER_CAP
    clump_size: int = 1
    filler_gradation_um: dict | None = None
    #: limestone grains of several sites as rigid clumps (engine rigid bodies) instead of
    #: stiffly bonded clusters (``filler_rigid_clumps`` in P.json)
    rigid_clumps: bool = True
    #: WLF time–temperature shift (optional): log10 aT = −C1 (T − Tref)/(C2 + T − Tref)
    wlf: tuple | None = None
    #: how a bitumen–filler contact combines the bitumen's Burgers element with the filler's spring
    #: (``bitumen_filler_rule`` in P.json): "lin" (default; Lin et al. Eq. 6.3 as written:
    #: 1/K′m = 1/K + 1/Km with K the filler contact of Eq. 6.2, Cm, Kk, Ck unchanged), "series" (two
    #: half-contacts in series: every coefficient 2× Lin's) or "parallel" (the filler spring beside the
    #: Burgers element: contact law ``burgers+network``)
    bitumen_filler_rule: str = "lin"
    #: equilibrium modulus of a parallel elastic network in the binder (``Ge_Pa``, as ``fit`` writes
    #: for ``burgers+network``): bitumen–bitumen contacts become ``burgers+network``
    network_G_Pa: float = 0.0
    #: Kelvin elements beyond the first ((K_Pa, C_Pa_s) pairs) of a generalized Kelvin binder
    #: (``kelvin:N`` fit: Kk1_Pa, Ck1_Pa_s … KkN_Pa, CkN_Pa_s; N ≤ 4): bitumen contacts become gk:N
    extra_kelvin: tuple = ()
    #: Poisson ratios of filler and rubber in Lin et al.'s Eq. 6.2 (Ks = Kn/(2(1+ν)))
    limestone_poisson: float = LIMESTONE_POISSON
    rubber_poisson: float = RUBBER_POISSON
    #: Vignali et al. Eqs. 15–18: the bitumen contacts' normal coefficients = the shear ones (default:
    #: normal 1.5 × shear, E = 3G)
    normal_equals_shear: bool = False
    #: a confining cylinder wall of this contact stiffness (N/m, normal = shear, no friction limit
    #: reached): Vignali et al. §3.2.2, 10² N/m; None = no wall
    cylinder_wall_N_m: float | None = None

    def filler_E_Pa(self):
        return 2.0 * (1.0 + self.limestone_poisson) * self.limestone_G_Pa

    def rubber_E_Pa(self):
        return 2.0 * (1.0 + self.rubber_poisson) * self.rubber_G_Pa

    @property
    def n_kelvin(self):
        return 1 + len(self.extra_kelvin)

    def gk_macro(self):
        """The generalized Kelvin binder in the contact laws' names (macroscopic Pa, Pa·s)."""
        b = self.burgers
        return {"Km": b["Km_Pa"], "Cm": b["Cm_Pa_s"], "K": [b["Kk_Pa"]] + [k for k, _ in self.extra_kelvin],
                "C": [b["Ck_Pa_s"]] + [c for _, c in self.extra_kelvin]}

    def G_star(self, omega):
        """The binder's macroscopic complex shear modulus (Pa): Burgers or generalized Kelvin (+ Ge)."""
        if self.extra_kelvin:
            return GeneralizedKelvin.complex_stiffness(self.gk_macro(), omega) + self.network_G_Pa
        return burgers_G_star(self.burgers, omega) + self.network_G_Pa

    def shift_factor(self, temperature_C):
        """aT of the macroscopic WLF shift (1 without one)."""
        if temperature_C is None or self.wlf is None:
            if temperature_C is not None and self.wlf is None:
                raise InputError("a temperature was asked for but P.json has no WLF shift",
                                 field="C1, C2_K, Tref_C", fix="add C1, C2_K and Tref_C (as `fit` writes with +tts)")
            return 1.0
        C1, C2, Tr = self.wlf
        if C2 + float(temperature_C) - Tr <= 0:
            raise InputError(f"temperature {temperature_C} °C below the WLF singularity", field="--temperatures-c",
                             fix=f"use temperatures above {Tr - C2:.1f} °C")
        return 10.0 ** float(wlf(float(temperature_C), Tr, C1, C2))

    @classmethod
    def from_params(cls, params, where="--params"):
        gk = rc.gk_macro(params, where, nmax=NMAX_KELVIN)
        b = {"Km_Pa": gk["Km"], "Cm_Pa_s": gk["Cm"], "Kk_Pa": gk["K"][0], "Ck_Pa_s": gk["C"][0]}
        extra = tuple(zip(gk["K"][1:], gk["C"][1:]))
        f = float(params.get("filler_volume_fraction", 0.0) or 0.0)
        r = float(params.get("rubber_volume_fraction", 0.0) or 0.0)
        if isinstance(params.get("masses_g"), dict):
            # phase volumes from masses and densities (Vignali et al. Eqs. 1–7)
            if f or r:
                raise InputError("give either masses_g or volume fractions, not both", path=where,
                                 field="masses_g", fix="drop filler_volume_fraction/rubber_volume_fraction")
            unknown = {k for k in params["masses_g"] if phases.phase_id(k) not in MASTIC_PHASES}
            if unknown:
                raise InputError(f"unknown phase(s) {sorted(unknown)} in masses_g", path=where, field="masses_g",
                                 fix="use bitumen (or mortar), limestone, rubber")
            dens = {k: float(v) for k, v in (params.get("densities_kg_m3") or {}).items()}
            vf = sp.phase_volume_fractions({k: float(v) for k, v in params["masses_g"].items()}, dens)
            f, r = (sum(v for k, v in vf.items() if phases.phase_id(k) == pid) for pid in (sp.LIMESTONE, sp.RUBBER))
        sp.check_fractions(f, r, where)
        wlf = None
        if "C1" in params:
            try:
                wlf = (float(params["C1"]), float(params["C2_K"]), float(params.get("Tref_C", params.get("tref_C"))))
            except (KeyError, TypeError, ValueError):
                raise InputError("WLF shift needs C1, C2_K and Tref_C", path=where, field="C2_K",
                                 fix="give all three (C2 in K, Tref in °C)") from None
        grad = params.get("filler_gradation_um")
        if grad is not None:
            try:
                grad = {float(k): float(v) for k, v in grad.items()}
            except (AttributeError, ValueError):
                raise InputError("filler_gradation_um must map size (µm) to % passing", path=where,
                                 field="filler_gradation_um", fix='e.g. {"2": 10, "20": 50, "75": 100}') from None
        rule = params.get("bitumen_filler_rule", "lin")
        if rule not in BITUMEN_FILLER_RULES:
            raise InputError(f"unknown bitumen_filler_rule {rule!r}", path=where, field="bitumen_filler_rule",
                             fix=f"use one of {', '.join(BITUMEN_FILLER_RULES)}")
        Ge = params.get("Ge_Pa", 0.0)
        try:
            Ge = float(Ge)
        except (TypeError, ValueError):
            Ge = float("nan")
        if not (np.isfinite(Ge) and Ge >= 0):
            raise InputError(f"Ge_Pa={params.get('Ge_Pa')!r} must be a finite modulus ≥ 0", path=where,
                             field="Ge_Pa", fix="give the network's equilibrium modulus in Pa, or leave it out")
        if Ge > 0 and extra:
            raise InputError("a network (Ge_Pa) on a kelvin:N binder is not supported", path=where, field="Ge_Pa",
                             fix="give a Burgers binder with Ge_Pa, or the kelvin:N binder without it")
        if Ge > 0 and (f or r):
            raise InputError("a network binder (Ge_Pa > 0) with filler or rubber is not supported", path=where,
                             field="Ge_Pa", fix="run the network binder alone, or drop Ge_Pa for the mastic")
        def num(key, default, lo=0.0, hi=np.inf, allow_none=False):
            v = params.get(key, default)
            if v is None and allow_none:
                return None
            try:
                v = float(v)
            except (TypeError, ValueError):
                v = float("nan")
            if not (np.isfinite(v) and lo < v < hi):
                raise InputError(f"{key}={params.get(key)!r} outside ({lo:g}, {hi:g})", path=where, field=key,
                                 fix="see docs/dem3d.md (dsr parameters)" + (" or null" if allow_none else ""))
            return v

        nu_l = num("limestone_poisson", LIMESTONE_POISSON, -1.0, 0.5)
        nu_r = num("rubber_poisson", RUBBER_POISSON, -1.0, 0.5)
        G_l = num("limestone_G_Pa", LIMESTONE_G_PA)
        if "limestone_E_Pa" in params:  # Lin et al.'s E_r directly
            G_l = num("limestone_E_Pa", None) / (2.0 * (1.0 + nu_l))
        wall = num("cylinder_wall_N_m", None, allow_none=True)
        return cls(b, f, r, G_l, num("rubber_G_Pa", RUBBER_G_PA),
                   num("filler_cap", FILLER_CAP, allow_none=True), int(params.get("filler_clump_size", 1)),
                   grad, bool(params.get("filler_rigid_clumps", True)), wlf, rule, Ge, extra, nu_l, nu_r,
                   bool(params.get("normal_equals_shear", False)), wall)

    def at_temperature(self, temperature_C):
        """The mastic at another temperature: every viscosity × aT (thermorheologically simple)."""
        a = self.shift_factor(temperature_C)
        b = dict(self.burgers)
        b["Cm_Pa_s"] *= a
        b["Ck_Pa_s"] *= a
        from dataclasses import replace

        return replace(self, burgers=b, extra_kelvin=tuple((k, c * a) for k, c in self.extra_kelvin))
