"""Linear-viscoelastic rheology of asphalt binders, mastics and mixtures (continuum, no particles).

What it owns, module by module:

* ``models/`` — base models, one module each (burgers, kelvin:N, maxwell:N, huet-sayegh, 2s2p1d, cam);
* ``effects/`` — the effect library, one module each (tts, kelvin, springpot, network, stiffening:COL,
  shift:COL, specimen, nonlinear), each with its closed form and the facts other code asks of it;
* ``model`` (a model string → composed :class:`Model`), ``params`` (units, bounds, transforms),
  ``fitting`` (:func:`fit` → :class:`FitResult`), ``isotherms`` (model-free shifting onto a master curve),
  ``kk`` (Kramers–Kronig and superposition checks of data), ``timedomain`` (creep, relaxation),
  ``mscr`` (the ASTM D7405 protocol and its prediction from a fit), ``synthetic`` (test sweeps),
  ``plots``, ``bounds`` (composite bounds);
* ``discrete`` — the one recurrence every linear DEM contact law advances by (both DEMs read its rows),
  and ``contact`` — macroscopic parameters ↔ contact parameters;
* ``cli_fit``, ``cli_mscr`` — the ``fit`` and ``mscr`` commands (thin).

Public API::

    m = parse_model("2s2p1d+tts", sweep)          # Model: param_names, complex_modulus(theta, sweep)
    r = fit(sweep, "2s2p1d+tts", objective="default", tref_C=None, seed=0)   # FitResult
    kk_check(sweep)                                 # Kramers–Kronig consistency of the data
"""
from .fitting import OBJECTIVES, FitResult, error_measures, fit, replicate_scatter  # noqa: F401
from .model import Model, parse_model  # noqa: F401


_SUBMODULES = ("mscr", "timedomain", "kk", "isotherms", "synthetic", "plots", "models", "effects", "params")


def __getattr__(name):  # rheology.mscr.predict etc. without an explicit submodule import
    if name in _SUBMODULES:
        import importlib

        return importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module 'rheology' has no attribute '{name}'")


def kk_check(sweep, **kw):
    from .kk import kk_check as _kk

    return _kk(sweep, **kw)


__all__ = ["parse_model", "fit", "FitResult", "Model", "kk_check", "OBJECTIVES", "error_measures", "replicate_scatter"]
