"""``mortar:COL`` — the mortar's Burgers stiffness, viscosity and the strength of every mortar-bearing bond
change with a numeric condition COL as exp(a·x), exp(b·x), exp(c·x), x = COL − mean(COL)."""
from __future__ import annotations

import math

from . import BURGERS_C, BURGERS_K, MORTAR_CLASSES, STRENGTHS, Param, register, scale
from ._column import ColumnEffect


@register
class MortarCol(ColumnEffect):
    name = "mortar"
    meaning = ("the mortar changes with COL (ageing time, rejuvenator dose, temperature): its Burgers stiffness "
               "× exp(a·COL), viscosity × exp(b·COL), the mortar-bearing bond strengths × exp(c·COL)")
    signature = "peak load and displacement at peak both move with COL"
    kinds = ("peak_load", "displacement_at_peak")  # the residual components the signature names
    verdict = "the mortar's stiffness, viscosity and strength change with COL"
    # (bounds and steps per unit of COL: ColumnEffect.params)
    PARAMS = (Param("mortar_COL_a"), Param("mortar_COL_b"), Param("mortar_COL_c"))

    def apply(self, params, values, conditions):
        x = self.x(conditions)
        c = self.column
        scale(params, MORTAR_CLASSES, BURGERS_K, math.exp(values[f"mortar_{c}_a"] * x))
        scale(params, MORTAR_CLASSES, BURGERS_C, math.exp(values[f"mortar_{c}_b"] * x))
        scale(params, MORTAR_CLASSES, STRENGTHS, math.exp(values[f"mortar_{c}_c"] * x))
        return params
