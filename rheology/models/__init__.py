"""Base linear-viscoelastic models, one module each, registered by name.

A model is a class with ``name``, ``takes_arg`` (``kelvin:N``, ``maxwell:N``), ``meaning``,
``params`` (list of :class:`~rheology.params.Param`, natural units in the names), and

* ``modulus_s(s, th)``: the operational modulus Ĝ(s)·s, i.e. the complex modulus at ``s = iω``,
  valid off the imaginary axis where ``laplace`` is true (used for numerical Laplace inversion);
* ``complex_modulus(omega, th)``: G*(ω) in Pa (default ``modulus_s(1j·ω)``);
* ``creep(t, th)`` / ``relaxation(t, th)``: closed forms J(t) (1/Pa) and G(t) (Pa) where they
  exist, else ``None``;
* ``guess(w, G)``: initial natural values from master-curve data (reduced ω, complex Pa).

``th`` is the model's slice of the parameter vector, in ``params`` order.
"""
from __future__ import annotations

import numpy as np

from asphalt_dem.registry import lazy_registry

MODELS = {}
_MODULES = ("burgers", "kelvin", "maxwell", "huet_sayegh", "s2p1d", "cam")


register, _load, known, get = lazy_registry(__name__, _MODULES, MODELS)


class BaseModel:
    name = ""
    takes_arg = False
    laplace = True
    meaning = ""
    citation = ""

    def __init__(self, arg=None):
        self.arg = arg
        self.params = self.make_params()

    @property
    def string(self):
        return f"{self.name}:{self.arg}" if self.takes_arg else self.name

    def make_params(self):
        raise NotImplementedError

    def modulus_s(self, s, th):
        raise NotImplementedError

    def complex_modulus(self, omega, th):
        return self.modulus_s(1j * np.asarray(omega, float), th)

    def creep(self, t, th):
        return None

    def relaxation(self, t, th):
        return None

    def guess(self, w, G):
        return {p.name: p.init for p in self.params}


def data_summary(w, G):
    """Quantities most guesses start from: max |G*|, low-frequency viscosity, mid frequency."""
    w = np.asarray(w, float)
    a = np.abs(G)
    o = np.argsort(w)
    w, a, G = w[o], a[o], G[o]
    nlow = max(1, len(w) // 20)
    eta = float(np.median(G.imag[:nlow] / w[:nlow]))
    gmax = float(a.max())
    gmin = float(a.min())
    wmid = float(np.exp(np.mean(np.log(w))))
    # frequency where |G*| crosses the geometric middle of the data
    mid = np.sqrt(gmax * gmin)
    k = int(np.argmin(np.abs(np.log(a / mid))))
    return dict(gmax=gmax, gmin=gmin, eta=max(eta, 1e-9), wmid=wmid, wcross=float(w[k]),
                wmin=float(w[0]), wmax=float(w[-1]))
