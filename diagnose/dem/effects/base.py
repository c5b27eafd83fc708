"""The base factors of the DEM calibrations and diagnoses: ``stiffness`` and ``strength`` (ITT), ``stiffness``
and ``viscosity`` (the virtual DSR, :mod:`.viscosity`).

On a dem3d mastic parameter set (the virtual DSR's or the dynamic-modulus test's P.json) ``stiffness`` multiplies
every macroscopic spring and dashpot of the binder or mastic (:func:`~diagnose.dem.effects.scale_macro`): the mastic's
modulus × the factor at every frequency, its phase unchanged (a mixture's |E*| rises by a little less: its elastic
aggregates are not scaled)."""
from __future__ import annotations

import math

from . import BURGERS_C, BURGERS_K, MORTAR_CLASSES, STRENGTHS, Effect, Param, is_mastic, register, scale, scale_macro


@register
class Stiffness(Effect):
    name = "stiffness"
    base = True
    meaning = ("one factor on every Burgers element of the mortar-bearing classes (mortar, agg_mortar, "
               "rap_mortar), stiffnesses and viscosities together, so relaxation times are kept")
    signature = "displacement at peak and initial slope off, at every condition alike"
    verdict = "the mortar's stiffness sets the pre-peak slope and the displacement at peak"
    PARAMS = (Param("stiffness", 0.0, math.log(1e-3), math.log(1e3), 0.1),)
    tests = ("itt", "dsr", "dynmod")
    acts_on = "the mortar's (mastic's) springs and dashpots"

    def apply(self, params, values, conditions):
        f = math.exp(values["stiffness"])
        if is_mastic(params):
            scale_macro(params, f, f)
            return params
        scale(params, MORTAR_CLASSES, BURGERS_K + BURGERS_C, f)
        return params


@register
class Strength(Effect):
    name = "strength"
    base = True
    meaning = "one factor on every bond strength, tensile and shear, of every contact class"
    signature = "peak load off at every condition alike"
    verdict = "the bond strengths set the peak load"
    PARAMS = (Param("strength", 0.0, math.log(1e-3), math.log(1e3), 0.1),)
    acts_on = "bond strengths"

    def apply(self, params, values, conditions):
        f = math.exp(values["strength"])
        scale(params, list(params["classes"]), STRENGTHS, f)
        return params
