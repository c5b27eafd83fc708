"""One more Kelvin element in series (a wider retardation spectrum).

Adds the compliance J*(ω) = Jx / (1 + iω τx): creep Jx (1 − e^{−t/τx}).  Absent at Jx = 0.
"""
from ..params import Param
from . import Effect, register
from ..models import data_summary


@register
class KelvinEffect(Effect):
    name = "kelvin"
    kind = "series"
    meaning = "one more Kelvin element in series: a wider retardation spectrum"
    needs = "a frequency sweep (any data)"
    signature = "residual waves across frequency decades"
    verdict = ("the residuals wave across the frequency decades: the retardation spectrum is wider than one "
               "Kelvin element can give — another delayed-elastic mechanism")
    repeatable = True
    acts_in_frequency = True

    def make_params(self, sweep, ctx):
        s = self.suffix
        return [Param(f"Jx{s}_1_Pa", 1e-6, null=0.0, unit="1/Pa", doc="compliance of the element"),
                Param(f"taux{s}_s", 1.0, null=None, unit="s", doc="retardation time")]

    def compliance_s(self, s, th, state):
        return th[0] / (1.0 + s * th[1])

    def creep(self, t, th):
        import numpy as np
        return th[0] * (1.0 - np.exp(-np.asarray(t) / th[1]))

    def guess(self, w, G, ctx):
        d = data_summary(w, G)
        return {self.params[0].name: 0.1 / d["wcross"] / max(d["eta"], 1e-9) + 0.05 / d["gmin"],
                self.params[1].name: 1.0 / d["wcross"]}
