"""A parallel elastic network: an equilibrium modulus Ge added to the model's modulus.

G*(ω) ← G*(ω) + Ge (aggregate skeleton, polymer or crumb-rubber network).  Absent at Ge = 0.
"""
from ..params import Param
from . import Effect, register
from ..models import data_summary


@register
class Network(Effect):
    name = "network"
    kind = "parallel"
    meaning = "a parallel elastic network giving an equilibrium modulus (skeleton, polymer or rubber network)"
    needs = "a frequency sweep reaching low reduced frequencies"
    signature = "phase angle falls again at low reduced frequency"
    verdict = ("the phase angle falls again at low reduced frequency where a fluid would approach 90°: an "
               "equilibrium modulus is missing — an aggregate skeleton or a polymer network")
    acts_in_frequency = True

    def make_params(self, sweep, ctx):
        return [Param(f"Ge{self.suffix}_Pa", 1e3, null=0.0, unit="Pa", doc="equilibrium modulus")]

    def modulus_s(self, s, th, state):
        return th[0]

    def guess(self, w, G, ctx):
        return {self.params[0].name: 0.3 * data_summary(w, G)["gmin"]}
