"""The real-data sample (samples/itt_vs_lab.py) loaded as a module for the tests of its readings."""
from __future__ import annotations

import importlib.util
from pathlib import Path

SAMPLE = Path(__file__).resolve().parents[2] / "samples" / "itt_vs_lab.py"


def load_itt_vs_lab():
    spec = importlib.util.spec_from_file_location("itt_vs_lab_sample", SAMPLE)
    m = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(m)
    return m
