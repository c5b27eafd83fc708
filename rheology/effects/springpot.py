"""A springpot (fractional, parabolic element) in series: power-law retardation spectrum.

Adds the compliance J*(ω) = Js (iω / 1 rad/s)^(−α), 0 < α < 1; creep Js t^α / Γ(α+1) (t in s).
Absent at Js = 0.  (Scott Blair; the parabolic element of Huet's model.)
"""
from math import gamma

import numpy as np

from ..params import Param
from . import Effect, register
from ..models import data_summary


@register
class Springpot(Effect):
    name = "springpot"
    kind = "series"
    meaning = "a fractional (parabolic) element in series: a power-law spectrum"
    needs = "a frequency sweep (any data)"
    signature = "constant-slope, constant-phase stretches"
    verdict = ("the master curve has long stretches of constant slope and nearly constant phase: a power-law "
               "(fractional) spectrum, typical of bitumen's broad relaxation")
    acts_in_frequency = True

    def make_params(self, sweep, ctx):
        s = self.suffix
        return [Param(f"Js{s}_1_Pa", 1e-7, null=0.0, unit="1/Pa", doc="compliance at 1 rad/s"),
                Param(f"alpha{s}", 0.5, lo=0.0, hi=1.0, transform="logit", null=None, unit="")]

    def compliance_s(self, s, th, state):
        return th[0] * s ** (-th[1])

    def creep(self, t, th):
        return th[0] * np.asarray(t, float) ** th[1] / gamma(th[1] + 1.0)

    def guess(self, w, G, ctx):
        d = data_summary(w, G)
        return {self.params[0].name: 0.05 / np.sqrt(d["gmax"] * d["gmin"]), self.params[1].name: 0.5}
