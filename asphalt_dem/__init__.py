"""asphalt-dem: image-based discrete-element modelling of asphalt mixtures.

Packages beside this one: ``imaging`` (image → disk specimen), ``dem2d`` (bonded 2D DEM, ITT),
``dem3d`` (3D DEM: DSR, dynamic modulus), ``rheology`` (linear-viscoelastic models and fitting),
``diagnose`` (model against measurement, missing-effect search). This package holds what they
share: the CLI, user-facing errors, atomic file output, numba settings, the measurement CSV, the phase
table (``phases``), the specimen file (``specimen_io``) and the plotting setup (``plotting``).
"""
__version__ = "0.1.0"

from .phases import CONTRACT as _CONTRACT, NAMES as _NAMES

#: the contract's phase ids and names (the whole table, colours and 3D phases: asphalt_dem.phases)
PHASES = {pid: _NAMES[pid] for pid in _CONTRACT}
PHASE_IDS = {name: pid for pid, name in PHASES.items()}
