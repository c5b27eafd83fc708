"""diagnose: hold a model against measurements, find which physical effect is missing, add it.

What it owns: the noise floor and residual tables (``residuals``), the candidates read from rheology's
effect library without naming any effect (``library``), the score test, refits and the ladder's decisions
(``ranking``), the one-shot :func:`diagnose` (``core``), the verdict (``verdict``), the MSCR comparison
(``mscr_check``), the report (``report``), planted-effect test data (``synthetic``) and the ``diagnose``
command (``cli_diagnose``); ``diagnose/dem/`` is the same for the DEM (calibrate, DEM effects, the
virtual-test protocol).

Public functions (imported lazily, so ``import diagnose`` stays cheap):

* :func:`diagnose` (``diagnose.core``) — the error ladder from a start model; returns a ``Diagnosis``
  whose ``to_json()`` is the contract's JSON;
* :func:`write_report` (``diagnose.report``) — plots and verdict into a folder;
* :func:`make_sweep` (``diagnose.synthetic``) — synthetic sweeps with planted effects;
* :func:`noise_floor`, :func:`residual_table` (``diagnose.residuals``);
* :func:`compare_mscr` (``diagnose.mscr_check``).
"""
from __future__ import annotations

import importlib

_LAZY = {"diagnose": "core", "Diagnosis": "core", "write_report": "report", "make_sweep": "synthetic",
         "noise_floor": "residuals", "residual_table": "residuals", "compare_mscr": "mscr_check"}
__all__ = sorted(_LAZY)


def __getattr__(name):
    if name in _LAZY:
        return getattr(importlib.import_module(f"{__name__}.{_LAZY[name]}"), name)
    raise AttributeError(f"module 'diagnose' has no attribute '{name}'")
