"""``mortar:COL`` — the mortar's Burgers stiffness, viscosity and the strength of every mortar-bearing bond
change with a numeric condition COL as exp(a·x), exp(b·x), exp(c·x), x = COL − mean(COL).

On the virtual DSR and the virtual dynamic-modulus test (a dem3d mastic P.json) it has a and b only — the mastic's
springs × exp(a·x), dashpots × exp(b·x): a small-strain sweep loads no bond, so a strength parameter would have no
column."""
from __future__ import annotations

import math

from . import BURGERS_C, BURGERS_K, MORTAR_CLASSES, STRENGTHS, Param, is_mastic, register, scale, scale_macro
from ._column import ColumnEffect


@register
class MortarCol(ColumnEffect):
    name = "mortar"
    meaning = ("the mortar changes with COL (ageing time, rejuvenator dose, temperature): its Burgers stiffness "
               "× exp(a·COL), viscosity × exp(b·COL), the mortar-bearing bond strengths × exp(c·COL)")
    signature = "the pre-peak slope, peak load and displacement at peak move with COL"
    # the residual components the signature names: the mortar's Burgers stiffness acts first on the pre-peak
    # slope (before bonds break the response is the contacts' own, the least jittery component); without it the
    # condition-level test saw a planted ageing (stiffness x 1.8 over 0-40 h) only through the displacement at
    # peak, the jitteriest component (38 % run jitter), and scored it p = 0.82
    # (the virtual DSR's components: |G*| and phase, both moved by an ageing trend; a test's condition-level check
    # keeps the kinds it has)
    kinds = ("pre_peak", "peak_load", "displacement_at_peak", "G_star", "E_star", "phase")
    tests = ("itt", "dsr", "dynmod")
    acts_on = "the mortar's springs, dashpots and bond strengths"
    verdict = "the mortar's stiffness, viscosity and strength change with COL"
    # (bounds and steps per unit of COL: ColumnEffect.params)
    PARAMS = (Param("mortar_COL_a"), Param("mortar_COL_b"), Param("mortar_COL_c"))

    #: the virtual tests that load no bond: there the effect has a and b only
    NO_BONDS = ("dsr", "dynmod")

    @property
    def dsr(self):
        """True on a sweep test (``NO_BONDS``: the DSR, the dynamic modulus), which has no strength parameter."""
        return getattr(self, "_dataset_test", None) in self.NO_BONDS

    def __init__(self, column=None, dataset=None):
        super().__init__(column, dataset)
        self._dataset_test = getattr(dataset, "test", None)

    @property
    def verdict_text(self):
        return ("the mastic's stiffness and viscosity change with COL" if self.dsr else type(self).verdict)

    @property
    def params(self):
        ps = super().params
        return [p for p in ps if not p.name.endswith("_c")] if self.dsr else ps

    def apply(self, params, values, conditions):
        x = self.x(conditions)
        c = self.column
        if is_mastic(params):
            scale_macro(params, math.exp(values[f"mortar_{c}_a"] * x), math.exp(values[f"mortar_{c}_b"] * x))
            return params
        scale(params, MORTAR_CLASSES, BURGERS_K, math.exp(values[f"mortar_{c}_a"] * x))
        scale(params, MORTAR_CLASSES, BURGERS_C, math.exp(values[f"mortar_{c}_b"] * x))
        scale(params, MORTAR_CLASSES, STRENGTHS, math.exp(values[f"mortar_{c}_c"] * x))
        return params
