"""diagnose.dem.ladder.resolution (no DEM runs): the fit's residual RMS per component over the runs' jitter,
in closed form on hand-made curves whose "simulated" curves are the measured ones with every load × (1 + δ_s):
then the peak-load residual is 100 δ_s %, the pre-peak one (the rise read horizontally on a linear rise: each
level reached at 1/(1 + δ_s) of its measured displacement) −100 δ_s / (1 + δ_s) % at each of the rise levels,
and the displacements at peak
and post peak are the measured ones (a scaled curve falls to its own fractions at the same displacements)."""
from __future__ import annotations

import math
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


def test_condition_level_start_is_the_effects_part_of_the_weighted_gauss_newton_step():
    """With the kind-level residual a = −X δ exactly, the start is θ with the effect's part of δ added (the base
    factors held: the profile re-matches them); an effect left at its null gives None; bounds clip."""
    from diagnose.dem.ladder import condition_level_start

    rng = np.random.default_rng(3)
    X = rng.normal(size=(12, 4))  # 2 base columns, 2 effect columns
    delta = np.array([0.1, -0.2, 0.03, -0.05])
    w = rng.uniform(0.5, 2.0, 12)
    info = {"theta": np.array([0.2, 0.3, 0.0, 0.0]),
            "cl": {"_X": X, "_a": -X @ delta, "w": w, "_k0": 2}}
    lo, hi = np.full(4, -1.0), np.full(4, 1.0)
    th = condition_level_start(info, lo, hi)
    assert th == pytest.approx([0.2, 0.3, 0.03, -0.05], abs=1e-12)
    info["cl"]["_a"] = -X @ np.array([0.1, -0.2, 0.0, 0.0])
    assert condition_level_start(info, lo, hi) is None
    info["cl"]["_a"] = -X @ np.array([0.0, 0.0, 3.0, 0.0])
    assert condition_level_start(info, lo, hi)[2] == pytest.approx(1.0)
    assert condition_level_start({"cl": None, "theta": info["theta"]}, lo, hi) is None


def test_condition_level_route_needs_both_levels_and_a_pooled_fall():
    from diagnose.dem.ladder import condition_level_accepts
    from diagnose.ranking import BIC_MARGIN, F_ALPHA

    ok = {"delta_bic": -1.0, "condition_level_refit": {"delta_bic": -BIC_MARGIN - 1, "p": F_ALPHA / 10}}
    assert condition_level_accepts(ok)
    assert not condition_level_accepts({**ok, "delta_bic": 0.5})  # the pooled fit must improve too
    assert not condition_level_accepts({**ok, "condition_level_refit": {"delta_bic": -BIC_MARGIN + 1, "p": 1e-9}})
    assert not condition_level_accepts({**ok, "condition_level_refit": {"delta_bic": -50.0, "p": F_ALPHA * 2}})
    assert not condition_level_accepts({**ok, "condition_level_refit": {"p": 1e-9}})  # a twin test: no BIC of its own
    assert not condition_level_accepts({"delta_bic": -1.0})


def test_drop_gates_in_closed_form():
    """The backward check keeps an earlier effect only if the model with it still passes the gates that accepted
    it, against the model refitted without it: ΔBIC = n ln(RSS_with / RSS_without) + Δk ln n below −BIC_MARGIN and
    F = ΔRSS/Δk / (RSS_with / (n − k)) at p < F_ALPHA; or the same levels at the condition level, with a pooled
    fall."""
    from scipy import stats

    from diagnose.dem.ladder import drop_gates
    from diagnose.ranking import BIC_MARGIN, F_ALPHA

    n, k_with, k_without = 48, 4, 3
    # the RSS ratio at which the pooled ΔBIC sits exactly at the margin
    ratio = math.exp((-BIC_MARGIN - math.log(n)) / n)
    kept, nums = drop_gates(70.0, 100.0, k_with, k_without, n)
    assert kept and nums["delta_bic"] == pytest.approx(n * math.log(0.7) + math.log(n))
    F = 30.0 / (70.0 / (n - k_with))
    assert nums["F"] == pytest.approx(F) and nums["F_p"] == pytest.approx(stats.f.sf(F, 1, n - k_with))
    assert nums["F_p"] < F_ALPHA
    # past the BIC margin but not the F test (p = 0.0017 ≥ 0.001): dropped
    kept, nums = drop_gates(100.0 * ratio * 0.98, 100.0, k_with, k_without, n)
    assert not kept and nums["delta_bic"] < -BIC_MARGIN and nums["F_p"] > F_ALPHA
    kept, nums = drop_gates(100.0 * ratio * 1.02, 100.0, k_with, k_without, n)
    assert not kept and -BIC_MARGIN < nums["delta_bic"] < 0  # a fall, but not past the margin: dropped
    # the condition-level route keeps it where the pooled gates do not, when the pooled BIC still falls
    cl = {"kinds": ["peak_load"], "rss_full": 10.0, "rss_red": 40.0, "n": 12, "dfw": 8}
    kept, nums = drop_gates(100.0 * ratio * 1.02, 100.0, k_with, k_without, n, cl)
    assert kept and nums["condition_level"]["delta_bic"] < -BIC_MARGIN and nums["condition_level"]["p"] < F_ALPHA
    assert not drop_gates(100.5, 100.0, k_with, k_without, n, cl)[0]  # the pooled fit is worse with it
    assert not drop_gates(100.0 * ratio * 1.02, 100.0, k_with, k_without, n, {**cl, "rss_full": 30.0})[0]


def test_rise_reading_of_a_curve_with_a_seating_load_and_of_a_run_that_never_loads():
    from diagnose.dem.protocol import ITT, MeasuredSpecimen, rise_levels, rise_displacements

    d = np.linspace(0.0, 1.0, 11)
    f = np.array([2.5, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0, 8.0, 6.0])  # 2.5 kN at d = 0 (seating)
    ms = MeasuredSpecimen("a", d, f, {}, {}, "x", [])
    lv = rise_levels(ms)
    assert lv.min() > 2.5 and len(lv) > 0  # 20 % of the 10 kN peak is held at d = 0: no crossing to read
    parts = ITT().residual_parts(ms, {"displacement_mm": d, "load_kN": f, "peak_load_kN": 10.0,
                                      "displacement_at_peak_mm": 0.8})
    assert np.all(np.isfinite(parts["pre_peak"])) and parts["pre_peak"] == pytest.approx(0.0, abs=1e-12)
    never = rise_displacements(d, np.zeros_like(d), lv)
    assert np.all(np.isfinite(never)) and np.all(never >= 10 * d[-1])
    nan = rise_displacements(d, np.full_like(d, np.nan), lv)
    assert np.all(np.isfinite(nan))
