"""diagnose.dem.ladder.resolution (no DEM runs): the fit's residual RMS per component over the runs' jitter,
in closed form on hand-made curves whose "simulated" curves are the measured ones with every load × (1 + δ_s):
then the peak-load residual is 100 δ_s %, the pre-peak one (the rise read horizontally on a linear rise: each
level reached at 1/(1 + δ_s) of its measured displacement) −100 δ_s / (1 + δ_s) % at each of the rise levels,
and the displacements at peak
and post peak are the measured ones (a scaled curve falls to its own fractions at the same displacements)."""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from diagnose.dem.fitting import Problem
from diagnose.dem.ladder import SCATTER_FACTOR, resolution
from diagnose.dem.protocol import MIN_SCALE, Dataset, MeasuredSpecimen

D = np.linspace(0.0, 1.0, 11)
F = np.array([0.0, 2.0, 4.0, 6.0, 8.0, 10.0, 9.0, 8.0, 7.0, 6.0, 5.0])


def _problem(n=4):
    # what the settings read of a DEM specimen: its size, and its disks' radii and phases (the quasi-static
    # scaling counts the disks across the diameter)
    geo = SimpleNamespace(diameter_mm=22.0, thickness_mm=50.0, r_mm=np.full(3, 0.5), phase=np.array([1, 2, 3]))
    ms = [MeasuredSpecimen(f"s{k}", D.copy(), F * (1.0 + 0.01 * k), {"rap_pct": 10.0 * (k // 2)},
                           {"diameter_mm": 22.0, "thickness_mm": 50.0, "rate_mm_min": 50.0}, "", [], geo)
          for k in range(n)]
    return Problem(Dataset("itt", ms, ["rap_pct"]), {"classes": {}}, runner=None)


def _results(prob, delta):
    return [{"displacement_mm": ms.displacement_mm.tolist(), "load_kN": (ms.load_kN * (1 + d)).tolist(),
             "peak_load_kN": ms.peak_kN * (1 + d), "displacement_at_peak_mm": ms.displacement_at_peak_mm}
            for ms, d in zip(prob.ds.specimens, delta)]


def test_ratio_is_the_rms_over_the_jitter():
    prob = _problem()
    delta = np.array([0.03, -0.05, 0.04, -0.02])
    jit = {"pre_peak": 2.0, "peak_load": 2.5, "displacement_at_peak": 4.0, "post_peak": 3.0}
    prob.noise.jitter = dict(jit)
    ratio, ok = resolution(prob, _results(prob, delta))
    assert ratio["peak_load"] == pytest.approx(100 * np.sqrt(np.mean(delta ** 2)) / 2.5)
    from diagnose.dem.protocol import RISE_FRACTIONS

    pre = np.concatenate([np.full(len(RISE_FRACTIONS), -100 * d / (1 + d)) for d in delta])
    assert ratio["pre_peak"] == pytest.approx(np.sqrt(np.mean(pre ** 2)) / 2.0)
    assert ratio["displacement_at_peak"] == pytest.approx(0.0, abs=1e-9)
    assert ratio["post_peak"] == pytest.approx(0.0, abs=1e-9)
    assert ok == (max(ratio.values()) <= SCATTER_FACTOR) and not ok  # 3.8 % RMS peak-load miss at 2.5 % jitter
    # a jitter below a component's floor counts as the floor
    prob.noise.jitter = {k: 0.0 for k in jit}
    ratio, _ = resolution(prob, _results(prob, delta))
    assert ratio["peak_load"] == pytest.approx(100 * np.sqrt(np.mean(delta ** 2)) / MIN_SCALE["peak_load"])


def test_at_the_jitter_is_at_resolution_and_no_probe_decides_nothing():
    prob = _problem()
    delta = np.array([0.01, -0.01, 0.01, -0.01])
    prob.noise.jitter = {"pre_peak": 2.0, "peak_load": 1.0, "displacement_at_peak": 4.0, "post_peak": 3.0}
    ratio, ok = resolution(prob, _results(prob, delta))
    assert ratio["peak_load"] == pytest.approx(1.0) and ok
    prob.noise.jitter = {}
    assert resolution(prob, _results(prob, delta)) == ({}, True)
