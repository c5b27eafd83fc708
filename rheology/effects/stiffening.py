"""Frequency-independent stiffening that grows with a condition column COL (``stiffening:COL``).

|G*| ← |G*| · exp(b (COL − COL_ref)), phase unchanged; COL_ref = the smallest COL in the data (the
base parameters describe that material).  For fillers, inclusions, black-rock RAP.  Absent at b = 0.
"""
from ..params import Param
from . import ColumnEffect, register


@register
class Stiffening(ColumnEffect):
    name = "stiffening"
    kind = "vertical"
    meaning = "frequency-independent reinforcement growing with a condition (fillers, inclusions, black-rock RAP)"
    signature = "vertical shift with COL, phase unchanged"
    verdict = ("the modulus moves up or down with {col} with the phase unchanged: a frequency-independent "
               "reinforcement growing with {col} (filler, inclusions, black-rock RAP)")
    example = "rap_pct"

    def column_param(self):
        return Param(f"b_{self.arg}", 0.0, transform="none", null=0.0, unit=f"1/{self.arg}",
                     doc=f"ln stiffening per unit {self.arg}")

    def log_factor(self, th, state):
        return th[0] * self.offset(state)
