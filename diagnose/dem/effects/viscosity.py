"""``viscosity`` — one factor on every dashpot of the mortar (mastic), springs unchanged: the relaxation times
× the factor, a horizontal shift of the master curve. The virtual DSR's second base factor (with ``stiffness``:
|G*|(ω) → s·|G*|(v·ω), the measured sweep's vertical and horizontal position); on an ITT it is a factor on the
mortar-bearing classes' Burgers dashpots (``--fit stiffness,strength,viscosity``). On the virtual dynamic-modulus
test (``--dem dynmod``) the mixture's whole response shifts: its aggregates are elastic, so every relaxation time of
the mixture is a mastic dashpot's, and E*(ω) → E*(v·ω) exactly (up to the drive's inertia)."""
from __future__ import annotations

import math

from . import BURGERS_C, MORTAR_CLASSES, Effect, Param, is_mastic, register, scale, scale_macro


@register
class Viscosity(Effect):
    name = "viscosity"
    base = True
    meaning = ("one factor on every dashpot (viscosity) of the mortar, springs unchanged: every relaxation time "
               "× the factor")
    signature = "the sweep shifted along the frequency axis: phase and |G*| off in the pattern of a time shift"
    verdict = "the mortar's viscosities set the time scale of its relaxation"
    PARAMS = (Param("viscosity", 0.0, math.log(1e-3), math.log(1e3), 0.1),)
    tests = ("itt", "dsr", "dynmod")
    acts_on = "the mortar's (mastic's) dashpots"

    def apply(self, params, values, conditions):
        f = math.exp(values["viscosity"])
        if is_mastic(params):
            scale_macro(params, 1.0, f)
            return params
        scale(params, MORTAR_CLASSES, BURGERS_C, f)
        return params
