"""The real-data sample's naming rule (samples/itt_vs_lab.py ``missing``): a later ladder step (bridging on top of
softening) is named only when it lowers the calibration's post-peak error beyond the replicates' scatter *and*
its new parameter is resolved from its null (z ≥ 2). A missing, zero or NaN standard error is not a resolved
parameter (the reviewer's case: ``all([])`` and z = inf had named it)."""
from __future__ import annotations

import math

import pytest

from _sample import load_itt_vs_lab


@pytest.fixture(scope="module")
def ivl():
    return load_itt_vs_lab()


def _step(model, tokens, post_pct, theta=None, stderr=None, bic=None):
    row = {"role": "calibration", "post_peak_displacement_error_pct": post_pct,
           "post_peak_travel_mm": {"85": {"model": 0.5, "lab": 1.0}}}
    cal = {"bic": bic}
    if stderr is not None:
        cal["stderr"] = stderr
    return {"model": model, "tokens": tokens, "rows": [row], "calibration": cal, "theta": theta or {}}


def _ladder(se):
    base = _step("stiffness+strength", ["stiffness", "strength"], 60.0)
    soft = _step("stiffness+strength+softening", ["stiffness", "strength", "softening"], 40.0, bic=100.0)
    stderr = {} if se == "absent" else {"bridging_force_ratio": se}
    br = _step("stiffness+strength+softening+bridging", ["stiffness", "strength", "softening", "bridging"], 20.0,
               theta={"bridging_force_ratio": 0.01}, stderr=stderr, bic=80.0)
    return [base, soft, br]


STATS = {(1, 0): {"scatter_post_peak_travel_pct": 9.0}}


@pytest.mark.parametrize("se", ["absent", None, 0.0, math.nan])
def test_a_step_without_a_usable_standard_error_is_not_named(ivl, se):
    miss = ivl.missing(_ladder(se), STATS)
    miss = miss[0] if isinstance(miss, tuple) else miss
    assert "softening" in miss and "bridging" not in miss


def test_a_resolved_step_that_lowers_the_post_peak_beyond_the_scatter_is_named(ivl):
    for se, named in ((0.002, True), (0.02, False)):  # z = 5 and 0.5
        miss = ivl.missing(_ladder(se), STATS)
        miss = miss[0] if isinstance(miss, tuple) else miss
        assert ("bridging" in miss) is named, (se, miss)
