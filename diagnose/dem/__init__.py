"""diagnose.dem: calibrate the DEM against measured curves and find the micro-mechanical effect it misses.

Public API (imported lazily):

* :func:`read_itt_curves` — measured ITT curves + their DEM specimens → a :class:`Dataset`;
* :class:`Runner` — every DEM run: content cache, Dask cluster, progress bar;
* :func:`calibrate` — fit named factors (``stiffness``, ``strength``, effect parameters); a
  :class:`Calibration` whose ``to_json()`` is the ``asphalt-dem calibrate`` JSON;
* :func:`diagnose_dem` — the error ladder from the calibrated base; a :class:`DemDiagnosis` whose
  ``to_json()`` is the ``asphalt-dem diagnose --dem itt`` JSON;
* :func:`make_itt_set` — engine-made curve sets with planted effects; :mod:`.effects` — the effect library;
* :data:`TESTS` — the virtual tests by name (``itt``; ``dsr``: :mod:`.dsr`, the dem3d virtual DSR against measured
  sweeps, :func:`read_dsr_sweeps`, :func:`make_dsr_set`; ``dynmod``: :mod:`.dynmod`, the dem3d tension–compression
  prism against measured |E*| sweeps, :func:`read_dynmod_sweeps`, :func:`make_dynmod_set`).
"""
from __future__ import annotations

import importlib

_LAZY = {"read_itt_curves": "protocol", "Dataset": "protocol", "MeasuredSpecimen": "protocol", "ITT": "protocol",
         "TESTS": "protocol", "VirtualTest": "protocol", "itt_noise": "protocol", "Runner": "runner",
         "Job": "runner", "RunCache": "cache", "calibrate": "fitting", "Calibration": "fitting",
         "Problem": "fitting", "Model": "fitting", "levenberg_marquardt": "fitting",
         "diagnose_dem": "ladder", "DemDiagnosis": "ladder", "make_itt_set": "synthetic",
         "write_report": "report", "plot_overlay": "report", "DSR": "dsr", "read_dsr_sweeps": "dsr",
         "make_dsr_set": "dsr", "DynMod": "dynmod", "read_dynmod_sweeps": "dynmod", "make_dynmod_set": "dynmod"}
__all__ = sorted(_LAZY)


def __getattr__(name):
    if name in _LAZY:
        return getattr(importlib.import_module(f"{__name__}.{_LAZY[name]}"), name)
    raise AttributeError(f"module 'diagnose.dem' has no attribute '{name}'")
