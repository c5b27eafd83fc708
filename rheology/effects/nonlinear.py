"""Strain-amplitude softening (needs a varying ``strain_pct``).

|G*| ← |G*| · exp(−c · strain_pct): the linear limit is at zero strain; phase unchanged.
Absent at c = 0.
"""
from ..params import Param
from . import Effect, check_column, column_values, register


@register
class Nonlinear(Effect):
    name = "nonlinear"
    kind = "vertical"
    meaning = "strain-amplitude softening: the modulus falls with strain at fixed frequency"
    needs = "a condition column strain_pct that varies across the data"
    signature = "modulus falls with strain at fixed frequency"
    verdict = "the modulus falls with strain amplitude at fixed frequency: the tests leave the linear range"
    column = "strain_pct"
    #: exp(b·strain) of stiffening:strain_pct is exactly exp(−c·strain) (a constant factor is absorbed by the
    #: base moduli), so only the named physical effect is offered
    duplicates = ("stiffening:strain_pct",)

    def applicable(self, sweep):
        return check_column(sweep, "strain_pct", "nonlinear")

    def make_params(self, sweep, ctx):
        return [Param("c_strain_1_pct", 0.0, transform="none", null=0.0, unit="1/%",
                      doc="ln softening per percent strain")]

    def log_factor(self, th, state):
        return -th[0] * column_values(state, "strain_pct", "nonlinear")
