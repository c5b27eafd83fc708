"""The disk-specimen file (``.npz``) of the contract: writer and loader (the ground package's, so that
imaging writes it and dem2d / diagnose read it without importing each other).

A specimen holds, at least, ``x_mm``, ``y_mm``, ``r_mm`` (disk centres and radii, millimetres from the
specimen centre, x to the right, y up), ``phase`` (0 outside, 1 mortar, 2 virgin aggregate, 3 RAP
aggregate, 4 air void), ``grain`` (aggregate id, -1 for mortar and voids), ``pixel_mm``,
``diameter_mm``, ``thickness_mm``, ``center_px`` (column, row of the centre in the image),
``image_sha256`` and ``image_path``. Extra arrays (``lattice``, ``disk_mm``, …) are kept as they are.
:func:`load_specimen` returns the same arrays bit for bit.
"""
from __future__ import annotations

import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import phases
from .errors import InputError
from .fileio import atomic_path

REQUIRED = ("x_mm", "y_mm", "r_mm", "phase", "grain", "pixel_mm", "diameter_mm", "thickness_mm", "center_px")


@dataclass
class Specimen:
    x_mm: np.ndarray
    y_mm: np.ndarray
    r_mm: np.ndarray
    phase: np.ndarray
    grain: np.ndarray
    pixel_mm: float
    diameter_mm: float
    thickness_mm: float
    center_px: np.ndarray
    image_sha256: str = ""
    image_path: str = ""
    extra: dict = field(default_factory=dict)

    @property
    def n(self):
        return len(self.x_mm)

    def arrays(self):
        """All fields as a dict of numpy arrays (what the file holds)."""
        d = {k: np.asarray(getattr(self, k)) for k in REQUIRED}
        d["image_sha256"] = np.asarray(self.image_sha256)
        d["image_path"] = np.asarray(self.image_path)
        d.update({k: np.asarray(v) for k, v in self.extra.items()})
        return d

    def counts_by_phase(self):
        return {phases.NAMES[p]: int(np.count_nonzero(self.phase == p)) for p in phases.INSIDE}


def save_specimen(path, spec: Specimen):
    """Write ``spec`` to ``path`` (.npz, compressed) atomically."""
    if spec.n == 0:
        raise InputError("the specimen has no disks", path=path, fix="check the image scale and --disk-mm")
    with atomic_path(path, suffix=".npz") as tmp:
        np.savez_compressed(tmp, **spec.arrays())


def load_specimen(path) -> Specimen:
    """Read a specimen file; a clear error if it is not one."""
    path = Path(path)
    if not path.exists():
        raise InputError("no such file", path=path, fix="give the .npz written by 'asphalt-dem specimen'")
    try:
        z = np.load(path, allow_pickle=False)
        files = set(z.files)
    except (zipfile.BadZipFile, ValueError, OSError, EOFError) as e:
        raise InputError(f"not a specimen file ({e.__class__.__name__})", path=path,
                         fix="give the .npz written by 'asphalt-dem specimen'") from None
    missing = [k for k in REQUIRED if k not in files]
    if missing:
        raise InputError(f"not a specimen file: arrays {missing} are missing", path=path,
                         fix="write it with 'asphalt-dem specimen' (or imaging.save_specimen)")
    d = {k: z[k] for k in z.files}
    n = len(d["x_mm"])
    for k in ("y_mm", "r_mm", "phase", "grain"):
        if len(d[k]) != n:
            raise InputError(f"array {k} has {len(d[k])} entries, x_mm has {n}", path=path,
                             fix="the arrays of a specimen must have one entry per disk")
    for k in ("x_mm", "y_mm", "r_mm"):
        if not np.all(np.isfinite(d[k])):
            raise InputError(f"array {k} holds NaN or infinite values", path=path, fix="regenerate the specimen")
    if np.any(d["r_mm"] <= 0):
        raise InputError("disk radii must be positive", path=path, field="r_mm", fix="regenerate the specimen")
    spec = Specimen(**{k: d.pop(k) for k in REQUIRED[:5]},
                    pixel_mm=d.pop("pixel_mm")[()], diameter_mm=d.pop("diameter_mm")[()],
                    thickness_mm=d.pop("thickness_mm")[()], center_px=d.pop("center_px"),
                    image_sha256=str(d.pop("image_sha256", np.asarray(""))[()]),
                    image_path=str(d.pop("image_path", np.asarray(""))[()]))
    spec.extra = d
    return spec
