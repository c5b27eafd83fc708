"""Renamed: the sinusoid estimators live in :mod:`dem3d.sinusoid` (this name kept for old imports)."""
from .sinusoid import fit_sinusoid, peak_ratio, time_lag_phase  # noqa: F401
