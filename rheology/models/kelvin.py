"""Generalized Kelvin model ``kelvin:N``: Maxwell spring Km and dashpot Cm in series with N Kelvin
elements (Kk_i ‖ Ck_i).  ``kelvin:1`` is the Burgers model.

J*(ω) = 1/Km + 1/(iω Cm) + Σ 1/(Kk_i + iω Ck_i);  J(t) = 1/Km + t/Cm + Σ (1 − e^{−t Kk_i/Ck_i})/Kk_i.
Relaxation has no compact closed form for N > 1 (roots of a degree-N+1 polynomial): it is computed
numerically (Talbot inversion, see :mod:`rheology.timedomain`).
"""
import numpy as np

from ..params import Param
from . import BaseModel, data_summary, register


def gk_modulus_s(s, Km, Cm, K, C):
    """G(s) = 1/(1/Km + 1/(s·Cm) + Σ 1/(Kᵢ + s·Cᵢ)) (s = iω: the complex modulus): the one closed form of
    the generalized Kelvin family (this model, :mod:`rheology.models.burgers` with one element, and the
    contact laws of both DEMs through :mod:`rheology.discrete`). Cm = inf (no flow) is allowed."""
    J = 1.0 / Km + (1.0 / Cm) / s
    for Ki, Ci in zip(np.atleast_1d(K), np.atleast_1d(C)):
        J = J + 1.0 / (Ki + s * Ci)
    return 1.0 / J


def gk_creep(t, Km, Cm, K, C):
    """J(t) = 1/Km + t/Cm + Σ (1 − exp(−t·Kᵢ/Cᵢ))/Kᵢ (the family's one creep compliance; Cm = inf allowed)."""
    t = np.asarray(t, float)
    J = 1.0 / Km + t * (1.0 / Cm)
    for Ki, Ci in zip(np.atleast_1d(K), np.atleast_1d(C)):
        J = J + (1.0 - np.exp(-t * Ki / Ci)) / Ki
    return J


@register
class Kelvin(BaseModel):
    name = "kelvin"
    takes_arg = True
    meaning = "Maxwell spring and dashpot in series with N Kelvin elements (generalized Kelvin)"

    def __init__(self, arg=None):
        n = 2 if arg in (None, "") else arg
        try:
            n = int(n)
        except (TypeError, ValueError):
            raise ValueError(f"kelvin:N needs an integer N, got '{arg}'") from None
        if not 1 <= n <= 12:
            raise ValueError(f"kelvin:N needs 1 ≤ N ≤ 12, got {n}")
        self.n = n
        super().__init__(n)

    def make_params(self):
        ps = [Param("Km_Pa", 1e6, unit="Pa"), Param("Cm_Pa_s", 1e4, unit="Pa·s")]
        for i in range(1, self.n + 1):
            ps += [Param(f"Kk{i}_Pa", 1e5, unit="Pa"), Param(f"Ck{i}_Pa_s", 1e3 * 10 ** i, unit="Pa·s")]
        return ps

    def modulus_s(self, s, th):
        return gk_modulus_s(s, th[0], th[1], th[2::2], th[3::2])

    def creep(self, t, th):
        return gk_creep(t, th[0], th[1], th[2::2], th[3::2])

    def guess(self, w, G):
        d = data_summary(w, G)
        out = {"Km_Pa": 2.0 * d["gmax"], "Cm_Pa_s": d["eta"]}
        taus = np.geomspace(1.0 / d["wmax"], 1.0 / d["wmin"], self.n + 2)[1:-1]
        gs = np.geomspace(d["gmax"], d["gmin"] * 3, self.n + 2)[1:-1]
        for i, (tau, g) in enumerate(zip(taus, gs), start=1):
            out[f"Kk{i}_Pa"] = g
            out[f"Ck{i}_Pa_s"] = g * tau
        return out
