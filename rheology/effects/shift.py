"""Time shift growing with a condition column COL (``shift:COL``): binder ageing or blending,
rejuvenator softening.  log10 of the reduced frequency ← + a (COL − COL_ref), COL_ref = min COL.
Absent at a = 0.
"""
from ..params import Param
from . import ColumnEffect, register


@register
class Shift(ColumnEffect):
    name = "shift"
    kind = "time"
    meaning = "a time shift growing with a condition (binder ageing/blending, rejuvenator softening)"
    signature = "horizontal shift with COL, phase moves"
    verdict = ("the curves at different {col} are shifted along the frequency axis, phase included: {col} changes "
               "the material's time scale (ageing, blending, rejuvenation)")
    example = "rejuvenator_pct"

    def column_param(self):
        return Param(f"a_{self.arg}", 0.0, transform="none", null=0.0, unit=f"log10/{self.arg}",
                     doc=f"decades of reduced frequency per unit {self.arg}")

    def log_shift(self, th, state):
        return th[0] * self.offset(state)
