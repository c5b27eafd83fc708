"""The one checkpoint format of the long 3D runs (dsr and dynmod sweeps, the capsule bench): finished
points written as they complete, reused by ``--resume`` when the settings are the same.

A checkpoint is a JSON file (written atomically after every finished point)::

    {"format": "asphalt-dem checkpoint 1", "config": {...the settings...}, "done": {KEY: record, ...}}

``config`` is whatever the caller says makes two runs the same (parameters, geometry, seed, …); a
checkpoint whose config differs is ignored, never mixed in. ``KEY`` names a point (``"1"`` for 1 Hz,
``"1@40C"`` with a temperature, a run name in the bench). Records are the JSON-able part of a point:
arrays kept only for pictures (time series) are left out (``light``), so a resumed point has none.
"""
from __future__ import annotations

import json
from pathlib import Path

from asphalt_dem.fileio import write_json

FORMAT = "asphalt-dem checkpoint 1"


def _same(a, b):
    return json.dumps(a, sort_keys=True, default=str) == json.dumps(b, sort_keys=True, default=str)


class Checkpoint:
    """``Checkpoint(path, config, resume)``: ``done`` holds the reusable records (empty unless ``resume``
    and the file has the same config); :meth:`add` records one more and rewrites the file; ``path``
    None makes every call a no-op (no checkpoint asked for)."""

    def __init__(self, path, config, resume=False, light=()):
        self.path = None if path is None else Path(path)
        self.config = config
        self.light = tuple(light)
        self.done = {}
        if self.path is not None and resume and self.path.exists():
            try:
                old = json.loads(self.path.read_text())
            except (OSError, json.JSONDecodeError):
                old = {}
            if old.get("format") == FORMAT and _same(old.get("config"), config):
                self.done = dict(old.get("done", {}))

    def __contains__(self, key):
        return str(key) in self.done

    def get(self, key):
        return self.done[str(key)]

    def add(self, key, record):
        self.done[str(key)] = {k: v for k, v in record.items() if k not in self.light}
        if self.path is not None:
            write_json(self.path, {"format": FORMAT, "config": self.config, "done": self.done})

    def remove(self):
        if self.path is not None:
            self.path.unlink(missing_ok=True)


def point_key(frequency_Hz, temperature_C=None):
    """The key of a sweep point: ``"1"``, ``"0.01@40C"``."""
    return f"{float(frequency_Hz):g}" + ("" if temperature_C is None else f"@{float(temperature_C):g}C")
