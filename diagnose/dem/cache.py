"""A content-addressed cache of DEM runs: one JSON file per (specimen, resolved parameters, test settings).

The key is the SHA-256 of the specimen's content hash, the resolved parameter set and the test settings
(canonical JSON) plus :data:`VERSION` (bumped when a run's meaning changes). A rerun is free and an
interrupted calibration or diagnosis resumes where it stopped: every finished run is written (atomically)
as soon as it comes back. Refused runs (blow-up, unstable step) are cached too, with their reason.
"""
from __future__ import annotations

import hashlib
import json
from pathlib import Path

from asphalt_dem.fileio import write_json

#: cache format/meaning version: part of every key
VERSION = "dem-run-1"
#: meaning versions of single contact laws: a run whose parameter set uses the law (a class's ``softening``)
#: gets the law's version in its key, so a change of one law does not throw away every other cached run.
#: bridging-2 (2026-12-17): a closed crack that slips past the knee breaks; bridging-3: a crack past the knee that
#: closes breaks and becomes the frictional contact
LAW_VERSIONS = {"bridging": "bridging-3"}
#: settings that only say where a specimen came from, not what runs
_NOT_KEYED = ("source",)


def _law_versions(params):
    classes = params.get("classes", {}) if isinstance(params, dict) else {}
    used = {c.get("softening") for c in classes.values() if isinstance(c, dict)}
    return [LAW_VERSIONS[k] for k in sorted(k for k in used if k in LAW_VERSIONS)]


def _canon(o):
    return json.dumps(o, sort_keys=True, separators=(",", ":"), default=lambda x: float(x))


def run_key(spec_hash, params, settings):
    s = {k: v for k, v in settings.items() if k not in _NOT_KEYED}
    h = hashlib.sha256()
    h.update(VERSION.encode())
    for v in _law_versions(params):  # nothing for a set without such a law: its keys are unchanged
        h.update(v.encode())
    h.update(spec_hash.encode())
    h.update(_canon(params).encode())
    h.update(_canon(s).encode())
    return h.hexdigest()


class RunCache:
    """``get(key)`` → stored result or None; ``put(key, result)``. ``directory=None``: in memory only;
    ``enabled=False``: no cache at all (every get misses, nothing is kept)."""

    def __init__(self, directory=None, enabled=True):
        self.dir = Path(directory) if directory is not None and enabled else None
        self.enabled = bool(enabled)
        self.mem = {}

    def _path(self, key):
        return self.dir / key[:2] / f"{key}.json"

    def get(self, key):
        if not self.enabled:
            return None
        if key in self.mem:
            return self.mem[key]
        if self.dir is None:
            return None
        p = self._path(key)
        if not p.exists():
            return None
        try:
            r = json.loads(p.read_text())
        except (OSError, json.JSONDecodeError):
            return None  # a damaged entry is a miss (atomic writes make this rare)
        self.mem[key] = r
        return r

    def put(self, key, result):
        if not self.enabled:
            return
        self.mem[key] = result
        if self.dir is not None:
            write_json(self._path(key), result)
