"""Time-domain response of a fitted model: creep compliance J(t), relaxation modulus G(t).

Three routes, chosen per model (``method="auto"``):

* ``closed``: closed forms where they exist — creep of burgers, kelvin:N, huet-sayegh and 2s2p1d
  with G0 = 0, plus series kelvin/springpot effects; relaxation of burgers and maxwell:N, plus a
  network's Ge. Time effects enter as reduced time t/a_T, vertical effects as a factor.
* ``talbot``: numerical inversion of the Laplace transform (fixed Talbot contour, Abate & Valkó
  2004, M = 32 nodes) of J̄(s) = 1/(s·G*(s)) or Ḡ(s) = G*(s)/s, using the model's operational
  modulus.  Agrees with the closed forms to better than 1e-6 relative (tests/rheology/test_timedomain.py).
* ``spectrum``: for models without a Laplace form (cam): a discrete retardation (creep) or
  relaxation spectrum, 30 modes per decade, fitted by non-negative least squares to J*(ω) or G*(ω)
  on a grid 3 decades wider than the times asked: 1e-4 relative on a smooth spectrum (2s2p1d creep),
  0.25 % on the worst case of a two-line spectrum (Burgers relaxation), both checked in the tests.

The *state* (temperature, conditions, specimen) is one point: ``temperature_C`` defaults to the
model's reference temperature.
"""
from __future__ import annotations

import numpy as np
from scipy.optimize import nnls

TALBOT_M = 32


def one_state(model, temperature_C=None, conditions=None, specimen=None):
    T = model.tref_C if temperature_C is None else float(temperature_C)
    if T is None:
        T = 25.0
    conds = {k: np.array([float(v)]) for k, v in (conditions or {}).items()}
    # condition columns an effect needs but the caller did not give: at their reference value
    for e in model.effects:
        col = e.column
        if col and col not in conds:
            conds[col] = np.array([getattr(e, "ref", 0.0)])
    return {"temperature_C": np.array([T]), "specimen": np.array([specimen], dtype=object), "conditions": conds}


def _shift_and_factor(model, theta, state):
    la = float(model.log_shift(theta, state)[0])
    lf = 0.0
    for i, e in enumerate(model.effects, 1):
        if e.kind == "vertical":
            lf += float(np.atleast_1d(e.log_factor(model.component(theta, i), state))[0])
    return 10.0 ** la, np.exp(lf)


def closed_creep(model, theta, t, state):
    """Closed-form J(t) or None when the composition has none."""
    base_th = model.component(theta, 0)
    a, f = _shift_and_factor(model, theta, state)
    tr = np.asarray(t, float) / a
    J = model.base.creep(tr, base_th)
    if J is None:
        return None
    for i, e in enumerate(model.effects, 1):
        if e.kind == "parallel":
            return None
        if e.kind == "series":
            if not hasattr(e, "creep"):
                return None
            J = J + e.creep(tr, model.component(theta, i))
    return J / f


def closed_relaxation(model, theta, t, state):
    base_th = model.component(theta, 0)
    a, f = _shift_and_factor(model, theta, state)
    tr = np.asarray(t, float) / a
    G = model.base.relaxation(tr, base_th)
    if G is None:
        return None
    for i, e in enumerate(model.effects, 1):
        if e.kind == "series":
            return None
        if e.kind == "parallel":
            G = G + e.modulus_s(0.0, model.component(theta, i), state)
    return G * f


def talbot(F, t, M=TALBOT_M):
    """f(t) from its Laplace transform F(s) (vectorised over s), fixed Talbot contour."""
    t = np.atleast_1d(np.asarray(t, float))
    k = np.arange(1, M)
    th = k * np.pi / M
    cot = 1.0 / np.tan(th)
    r = 2.0 * M / (5.0 * t)  # (nt,)
    s = r[:, None] * th[None, :] * (cot[None, :] + 1j)
    sig = th + (th * cot - 1.0) * cot
    s0 = r.astype(complex)
    Fs = F(s.ravel()).reshape(s.shape)
    F0 = F(s0)
    val = 0.5 * np.real(F0 * np.exp(r * t)) + np.sum(
        np.real(np.exp(t[:, None] * s) * Fs * (1.0 + 1j * sig[None, :])), axis=1)
    return r / M * val


def _state_rep(state, n):
    return {"temperature_C": np.repeat(state["temperature_C"], n), "specimen": np.repeat(state["specimen"], n),
            "conditions": {k: np.repeat(v, n) for k, v in state["conditions"].items()}}


def talbot_creep(model, theta, t, state):
    def F(s):
        G = model.evaluate(theta, s, _state_rep(state, len(s)), s_domain=True)
        return 1.0 / (s * G)
    return talbot(F, t)


def talbot_relaxation(model, theta, t, state):
    def F(s):
        return model.evaluate(theta, s, _state_rep(state, len(s)), s_domain=True) / s
    return talbot(F, t)


def _grid(t, per_decade=30, margin=3):
    t = np.atleast_1d(np.asarray(t, float))
    tp = t[t > 0]
    lo, hi = np.log10(tp.min()) - margin, np.log10(tp.max()) + margin
    tau = np.logspace(lo, hi, int((hi - lo) * per_decade) + 1)
    w = np.logspace(-hi - 1, -lo + 1, int((hi - lo + 2) * per_decade * 2) + 1)
    return tau, w


def nnls_fit(cols, target, maxiter_per_column):
    """Non-negative weights c with cols @ c ≈ target (complex), each point's real and imaginary parts
    scaled by its |target| (relative error); scipy's NNLS with ``maxiter_per_column`` × columns steps."""
    scale = np.abs(target)[:, None]
    A = np.concatenate([(cols / scale).real, (cols / scale).imag])
    b = np.concatenate([(target / scale[:, 0]).real, (target / scale[:, 0]).imag])
    c, _ = nnls(A, b, maxiter=maxiter_per_column * A.shape[1])
    return c


def spectrum_creep(model, theta, t, state):
    """J(t) from a non-negative discrete retardation spectrum fitted to J*(ω) = 1/G*(ω)."""
    tau, w = _grid(t)
    G = model.evaluate(theta, w, _state_rep(state, len(w)))
    J = 1.0 / G
    iw = 1j * w[:, None]
    cols = np.concatenate([np.ones((len(w), 1)), 1.0 / iw, 1.0 / (1.0 + iw * tau[None, :])], axis=1)
    c = nnls_fit(cols, J, 50)
    tt = np.asarray(t, float)
    return c[0] + c[1] * tt + np.sum(c[2:] * (1.0 - np.exp(-tt[..., None] / tau)), axis=-1)


def spectrum_relaxation(model, theta, t, state):
    tau, w = _grid(t)
    G = model.evaluate(theta, w, _state_rep(state, len(w)))
    iwt = 1j * w[:, None] * tau[None, :]
    cols = np.concatenate([np.ones((len(w), 1)), iwt / (1.0 + iwt)], axis=1)
    c = nnls_fit(cols, G, 50)
    tt = np.asarray(t, float)
    return c[0] + np.sum(c[1:] * np.exp(-tt[..., None] / tau), axis=-1)


def _model_theta(obj, theta):
    if theta is None:
        return obj.model, np.asarray(obj.theta, float)
    return obj, np.asarray(theta, float)


def _response(what, closed, talbot, spectrum, fit_or_model, t, theta, temperature_C, conditions, specimen, method):
    """One time-domain response by ``method``: closed form, Talbot inversion or the spectrum ("auto":
    the closed form where the model has one, else Talbot for Laplace-domain models, else spectrum)."""
    model, theta = _model_theta(fit_or_model, theta)
    state = one_state(model, temperature_C, conditions, specimen)
    if method in ("auto", "closed"):
        out = closed(model, theta, t, state)
        if out is not None or method == "closed":
            if out is None:
                raise ValueError(f"{model.string} has no closed-form {what}")
            return out
    if method == "talbot" or (method == "auto" and model.base.laplace):
        return talbot(model, theta, t, state)
    return spectrum(model, theta, t, state)


def creep(fit_or_model, t, theta=None, temperature_C=None, conditions=None, specimen=None, method="auto"):
    """Creep compliance J(t) in 1/Pa (t in s) of a FitResult or a (Model, theta)."""
    return _response("creep compliance", closed_creep, talbot_creep, spectrum_creep, fit_or_model, t, theta,
                     temperature_C, conditions, specimen, method)


def relaxation(fit_or_model, t, theta=None, temperature_C=None, conditions=None, specimen=None, method="auto"):
    """Relaxation modulus G(t) in Pa (t in s)."""
    return _response("relaxation modulus", closed_relaxation, talbot_relaxation, spectrum_relaxation,
                     fit_or_model, t, theta, temperature_C, conditions, specimen, method)


def creep_method(model, theta):
    """Which route ``creep(method='auto')`` takes for this model."""
    state = one_state(model)
    if closed_creep(model, np.asarray(theta, float), np.array([1.0]), state) is not None:
        return "closed"
    return "talbot" if model.base.laplace else "spectrum"
