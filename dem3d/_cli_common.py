"""Helpers shared by the dem3d subcommands: reading P.json, frequency lists, measurements."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from asphalt_dem.errors import InputError


def read_params(path):
    """P.json as a dict; a ``fit`` JSON (``{"params": {...}}``) is accepted too, and so is the name of
    a preset (:mod:`dem3d.presets`) or a P.json naming one (``{"preset": NAME, ...overrides}``)."""
    from .presets import PRESETS, expand, resolve

    p = Path(path)
    if not p.exists() and str(path) in PRESETS:
        return resolve(str(path))
    try:
        data = json.loads(p.read_text())
    except FileNotFoundError:
        raise InputError("file not found", path=p, fix="give the path of a JSON parameter file, or a preset name: "
                         + ", ".join(sorted(PRESETS))) from None
    except json.JSONDecodeError as e:
        raise InputError(f"not valid JSON ({e.msg} at line {e.lineno})", path=p,
                         fix='write e.g. {"Km_Pa": 2e7, "Cm_Pa_s": 4e7, "Kk_Pa": 1e6, "Ck_Pa_s": 5e6}') from None
    if not isinstance(data, dict):
        raise InputError("top level must be an object", path=p, fix="write a JSON object of parameters")
    if isinstance(data.get("params"), dict):
        data = {**data["params"], **{k: v for k, v in data.items() if k != "params" and not isinstance(v, (dict, list, str))}}
    return expand(data, str(p))


def parse_frequencies(text, field="--frequencies-hz"):
    try:
        f = [float(x) for x in str(text).split(",") if x.strip()]
    except ValueError:
        raise InputError(f"cannot read frequencies {text!r}", field=field,
                         fix="give comma-separated numbers in Hz, e.g. 0.01,0.1,1,10") from None
    return f


def measured_sweep(path, test):
    from asphalt_dem.measurements import load

    m = load([path])
    if test not in m.sweeps:
        raise InputError(f"no {test} rows", path=path, field="test",
                         fix=f"give a measurement CSV with test = {test}")
    s = m.sweeps[test]
    scale = 1.0 if test == "dsr" else 1e-6
    key = "G_star_Pa" if test == "dsr" else "E_star_MPa"
    return {"frequency_Hz": np.asarray(s.frequency_Hz), key: np.asarray(s.modulus_Pa) * scale,
            "phase_deg": np.asarray(s.phase_deg), "temperature_C": np.asarray(s.temperature_C, float),
            "specimen": np.asarray(s.specimen).astype(str),
            **{f"condition:{c}": np.asarray(v, float) for c, v in s.conditions.items()}, "path": str(path)}
