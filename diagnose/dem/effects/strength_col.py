"""``strength:COL`` — every bond strength changes with a numeric condition COL as exp(c·x), x = COL − mean;
stiffness unchanged."""
from __future__ import annotations

import math

from . import STRENGTHS, Param, register, scale
from ._column import ColumnEffect


@register
class StrengthCol(ColumnEffect):
    name = "strength"
    meaning = "every bond strength × exp(c·COL), stiffness unchanged"
    signature = "peak load moves with COL, the pre-peak slope does not"
    kinds = ("peak_load",)  # the residual components the signature names
    verdict = "the bonds' strength changes with COL while the mortar's stiffness does not"
    # (bounds and steps per unit of COL: ColumnEffect.params)
    acts_on = "bond strengths"
    PARAMS = (Param("strength_COL_c"),)

    def apply(self, params, values, conditions):
        scale(params, list(params["classes"]), STRENGTHS, math.exp(values[f"strength_{self.column}_c"] * self.x(conditions)))
        return params
