"""A model string ``base+effect+effect:COL…`` parsed into a composed model.

Composition order (docs/dev/interfaces.md): time effects (tts, shift) give the reduced frequency
ω_r = ω·10^(Σ log a); the base model gives G*(ω_r); series effects add compliances
(1/G* + ΣJ*); parallel effects add moduli; vertical effects multiply by exp(Σ ln f).
"""
from __future__ import annotations

import numpy as np

from asphalt_dem.errors import InputError

from . import effects as _effects
from . import models as _models
from .effects import KIND_ORDER
from .params import ParamSet


def state_of(sweep):
    """The evaluation state (arrays per point) of a Sweep."""
    return {"temperature_C": sweep.temperature_C, "specimen": sweep.specimen, "conditions": sweep.conditions}


class Model:
    """A composed model.  Bound to data (``bind``) it knows all its parameter names."""

    def __init__(self, base, effects, text):
        self.base = base
        self.effects = sorted(effects, key=lambda e: KIND_ORDER[e.kind])  # stable: keeps user order
        self.text = text
        self.bound = False
        self.tref_C = None
        self._build()

    # -- structure -------------------------------------------------------------------------
    @property
    def string(self):
        return "+".join([self.base.string] + [e.string for e in self.effects])

    def __str__(self):
        return self.string

    def _build(self):
        comps = [self.base] + self.effects
        ps, self.slices = [], []
        for c in comps:
            a = len(ps)
            ps += c.params
            self.slices.append(slice(a, len(ps)))
        self.pset = ParamSet(ps)

    @property
    def params(self):
        return self.pset.params

    @property
    def param_names(self):
        if not self.bound and any(not e.bound for e in self.effects):
            raise RuntimeError("parameter names of effects depend on the data: parse_model(text, sweep) first")
        return list(self.pset.names)

    def bind(self, sweep, tref_C=None):
        """Bind the data-dependent parts (reference temperature, columns, specimens) to ``sweep``."""
        self.tref_C = choose_tref(sweep, tref_C)
        ctx = {"tref_C": self.tref_C}
        for e in self.effects:
            e.bind(sweep, ctx)
        self.bound = True
        self._build()
        return self

    def component(self, theta, i):
        return np.asarray(theta, float)[self.slices[i]]

    # -- evaluation ------------------------------------------------------------------------
    def log_shift(self, theta, state):
        n = len(np.atleast_1d(state["temperature_C"]))
        la = np.zeros(n)
        for i, e in enumerate(self.effects, start=1):
            if e.kind == "time":
                la = la + e.log_shift(self.component(theta, i), state)
        return la

    def evaluate(self, theta, x, state, s_domain=False):
        """G* at ω = x (or at Laplace variable s = x when ``s_domain``), per state point."""
        theta = np.asarray(theta, float)
        a = 10.0 ** self.log_shift(theta, state)
        if s_domain:
            s = x * a
            G = self.base.modulus_s(s, self.component(theta, 0))
        else:
            w = np.asarray(x, float) * a
            s = 1j * w
            G = self.base.complex_modulus(w, self.component(theta, 0))
        series = [(i, e) for i, e in enumerate(self.effects, 1) if e.kind == "series"]
        if series:
            J = 1.0 / G
            for i, e in series:
                J = J + e.compliance_s(s, self.component(theta, i), state)
            G = 1.0 / J
        for i, e in enumerate(self.effects, 1):
            if e.kind == "parallel":
                G = G + e.modulus_s(s, self.component(theta, i), state)
        lf = 0.0
        for i, e in enumerate(self.effects, 1):
            if e.kind == "vertical":
                lf = lf + e.log_factor(self.component(theta, i), state)
        if not np.isscalar(lf) or lf != 0.0:
            G = G * np.exp(lf)
        return G

    def complex_modulus(self, theta, sweep):
        """Model G* (Pa, complex) at the sweep's points (natural parameter values ``theta``)."""
        return self.evaluate(theta, sweep.omega, state_of(sweep))

    def describe(self):
        return {"model": self.string, "base": self.base.name, "meaning": self.base.meaning,
                "effects": [e.describe() for e in self.effects],
                "params": [{"name": p.name, "unit": p.unit, "transform": p.transform, "null": p.null}
                           for p in self.params]}


def choose_tref(sweep, tref_C=None):
    """The reference temperature: ``tref_C`` if given, else the data temperature nearest the middle."""
    if tref_C is not None:
        return float(tref_C)
    if sweep is None:
        return 25.0
    T = np.unique(sweep.temperature_C)
    mid = 0.5 * (T.min() + T.max())
    return float(T[np.argmin(np.abs(T - mid))])


def parse_model(text, sweep=None, tref_C=None):
    """Parse ``base+effect+effect:COL…``; bind it to ``sweep`` when given.

    Unknown base or effect, a malformed argument, an effect whose column is missing or constant in
    ``sweep`` (or ``tts`` on one temperature): :class:`InputError` naming it and the fix.
    """
    if not isinstance(text, str) or not text.strip():
        raise InputError("empty model string", field="--model",
                         fix=f"give e.g. burgers+tts; bases: {', '.join(_models.known())}")
    parts = [p.strip() for p in text.strip().split("+")]
    if any(not p for p in parts):
        raise InputError(f"model '{text}' has an empty part (two '+' in a row or a trailing '+')",
                         field="--model", fix="write base+effect+effect, e.g. 2s2p1d+tts")
    bname, _, barg = parts[0].partition(":")
    bcls = _models.get(bname.lower())
    if bcls is None:
        hint = " (it is an effect: start with a base model)" if _effects.get(bname.lower()) else ""
        raise InputError(f"unknown base model '{bname}' in '{text}'{hint}", field="--model",
                         fix=f"start the model with one of: {', '.join(_models.known())}")
    if bcls.takes_arg:
        try:
            base = bcls(barg or None)
        except ValueError as e:
            raise InputError(f"'{parts[0]}' in '{text}': {e}", field="--model", fix=f"write e.g. {bname}:3") from None
    else:
        if barg:
            raise InputError(f"base '{bname}' takes no ':' argument (got '{parts[0]}')", field="--model",
                             fix=f"write just {bname}")
        base = bcls()
    effs, count = [], {}
    for p in parts[1:]:
        ename, _, earg = p.partition(":")
        ecls = _effects.get(ename.lower())
        if ecls is None:
            raise InputError(f"unknown effect '{ename}' in '{text}'", field="--model",
                             fix=f"known effects: {', '.join(_effects.known())}")
        if earg and not (ecls.takes_column or ecls.takes_arg):
            raise InputError(f"effect '{ename}' takes no ':' argument (got '{p}')", field="--model",
                             fix=f"write just {ename}")
        if ecls.takes_column and not earg:
            raise InputError(f"effect '{ename}' needs a condition column: '{ename}:COL'", field="--model",
                             fix=f"e.g. {ename}:rap_pct")
        count[ename] = count.get(ename, 0) + 1
        if count[ename] > 1 and ecls.kind in ("time", "vertical") and not ecls.takes_column:
            raise InputError(f"effect '{ename}' appears twice in '{text}'", field="--model", fix="give it once")
        try:
            eff = ecls(earg or None, index=count[ename])
        except ValueError as e:
            raise InputError(f"'{p}' in '{text}': {e}", field="--model", fix="see docs/rheology.md") from None
        effs.append(eff)
    strings = [e.string for e in effs if e.takes_column]
    if len(set(strings)) != len(strings):
        raise InputError(f"an effect with the same column appears twice in '{text}'", field="--model",
                         fix="give each effect:COL once")
    m = Model(base, effs, text)
    if sweep is not None:
        m.bind(sweep, tref_C)
    elif not effs or all(not e.params_from_data for e in effs):
        m.bind_static()
    return m


def _bind_static(self):
    """Bind effects whose parameters do not depend on data (kelvin, springpot, network, …)."""
    for e in self.effects:
        e.params = e.make_params(None, {"tref_C": self.tref_C})
        e.bound = True
    self.bound = True
    self._build()


Model.bind_static = _bind_static
