"""The specimen file now lives in the ground package: :mod:`asphalt_dem.specimen_io` (re-exported here so
``imaging.specimen_io`` and ``imaging.save_specimen`` keep working)."""
from asphalt_dem.specimen_io import REQUIRED, Specimen, load_specimen, save_specimen  # noqa: F401
