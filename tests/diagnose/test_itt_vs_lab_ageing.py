"""The real-data sample's ageing-transfer reading (samples/itt_vs_lab.py ``ageing_transfer``) on a stand-in whose
answer is known: each lane's model LTOA/STOA ratio of the displacement at peak is the lab's × (F / F_true)^-p.
The factor is found on lane 1 alone; the effect (``mortar:ltoa``) is named only when the held-out lanes' ratio
errors fall beyond twice the lab ratio's standard error, and never on a null (F_true = 1) or where the held-out
lanes do not share lane 1's factor."""
from __future__ import annotations

import math
from types import SimpleNamespace

import pytest

from _sample import load_itt_vs_lab

LAB_D = {0: 3.5, 1: 3.0}  # lab displacement at peak (mm), STOA / LTOA, every lane
LAB_P = {0: 19.0, 1: 21.5}  # lab peak load (kN)


@pytest.fixture(scope="module")
def ivl():
    return load_itt_vs_lab()


def _stats():
    return {(lane, t): {"n": 5, "displacement_at_peak_mm": LAB_D[t], "peak_load_kN": LAB_P[t],
                        "scatter_displacement_at_peak_pct": 4.0, "scatter_peak_load_pct": 5.0}
            for lane in (1, 2, 3, 4) for t in (0, 1)}


def _case(f_true, p=1.3, stoa_bias=(5.0, -10.0, 20.0, 0.0)):
    """A step whose STOA rows carry a lane bias and whose LTOA rows follow the stand-in law; run_row answers
    the LTOA row at any F; calls counts the runs."""
    calls = []

    def ltoa_row(lane, ln_f):
        bs = stoa_bias[lane - 1]
        # model ratio = lab ratio × (F / F_true)^-p  →  (1 + bL) = (1 + bS) × (F / F_true)^-p
        bl = 100.0 * ((1.0 + bs / 100.0) * math.exp(-p * (ln_f - math.log(f_true[lane - 1]))) - 1.0)
        return {"displacement_at_peak_bias_pct": bl, "peak_load_bias_pct": bs + 2.0 * ln_f,
                "displacement_at_peak_error_pct": abs(bl), "peak_load_error_pct": abs(bs + 2.0 * ln_f)}

    rows = [{"lane": lane, "ltoa": 0, "displacement_at_peak_bias_pct": stoa_bias[lane - 1],
             "peak_load_bias_pct": stoa_bias[lane - 1]} for lane in (1, 2, 3, 4)]
    rows += [dict(ltoa_row(lane, 0.0), lane=lane, ltoa=1) for lane in (1, 2, 3, 4)]
    step = {"model": "stiffness+strength", "tokens": ["stiffness", "strength"], "theta": {"stiffness": 0.0},
            "rows": rows}

    def run_row(lane, ln_f, what):
        calls.append((lane, ln_f))
        return ltoa_row(lane, ln_f)

    return step, run_row, calls


def _run(ivl, step, run_row):
    return ivl.ageing_transfer(step, _stats(), None, None, None, None, None, None, SimpleNamespace(stack=0),
                               run_row=run_row)


def test_a_shared_factor_is_found_on_lane_1_and_named_on_the_held_out_lanes(ivl):
    step, run_row, calls = _case((0.55, 0.55, 0.55, 0.55))
    at = _run(ivl, step, run_row)
    assert at["status"] == "ok" and at["effect"] == "mortar:ltoa"
    assert at["factor"] == pytest.approx(0.55, rel=0.03)
    assert at["z"] >= 2.0 and at["named"]
    hm = at["held_out_mean_abs_ratio_error_pct"]["displacement_at_peak"]
    assert hm["before"] > 50.0 and hm["after"] < 2 * ivl.AGEING_TOL_PCT
    assert sum(1 for lane, _ in calls if lane == 1) <= ivl.AGEING_RUNS
    assert {lane for lane, _ in calls} == {1, 2, 3, 4}


def test_nothing_is_named_on_a_null_and_no_search_is_run(ivl):
    step, run_row, calls = _case((1.0, 1.0, 1.0, 1.0))
    at = _run(ivl, step, run_row)
    assert at["factor"] == pytest.approx(1.0) and not at["named"]
    assert not [c for c in calls if c[0] == 1]  # lane 1's prediction at F = 1 is the answer: no run


def test_a_factor_that_only_lane_1_has_is_not_named(ivl):
    # lane 1's LTOA is off, the other lanes' are right at F = 1: moving them makes them worse
    step, run_row, _ = _case((0.55, 1.0, 1.0, 1.0))
    at = _run(ivl, step, run_row)
    assert at["factor"] == pytest.approx(0.55, rel=0.03)
    assert not at["named"]
    hm = at["held_out_mean_abs_ratio_error_pct"]["displacement_at_peak"]
    assert hm["after"] > hm["before"]


def test_a_factor_not_resolved_on_lane_1_is_not_named_however_well_it_carries(ivl):
    # lane 1's replicates scatter by 40 %: its factor is not resolved from 1 (z < 2), though it helps lanes 2-4
    step, run_row, _ = _case((0.8, 0.8, 0.8, 0.8))
    stats = _stats()
    for t in (0, 1):
        stats[(1, t)]["scatter_displacement_at_peak_pct"] = 40.0
    at = ivl.ageing_transfer(step, stats, None, None, None, None, None, None, SimpleNamespace(stack=0),
                             run_row=run_row)
    hm = at["held_out_mean_abs_ratio_error_pct"]["displacement_at_peak"]
    assert at["factor"] == pytest.approx(0.8, rel=0.03)
    assert hm["before"] - hm["after"] > 2 * hm["lab_ratio_stderr_pct"]
    assert at["z"] < 2.0 and not at["named"]


def test_a_refused_run_steps_back_and_the_factor_is_still_found(ivl):
    # the stand-in refuses every run below F = 0.62 (a softer mortar's overlap limit): the search steps back
    step, run_row, calls = _case((0.66, 0.66, 0.66, 0.66))

    def refusing(lane, ln_f, what):
        if ln_f < math.log(0.62):
            calls.append((lane, ln_f))
            return {"refused": ["overlap limit"], "displacement_at_peak_bias_pct": None}
        return run_row(lane, ln_f, what)

    at = _run(ivl, step, refusing)
    assert at["refused"] and at["refused"][0]["refused"] == ["overlap limit"]
    assert at["factor"] == pytest.approx(0.66, rel=0.03) and at["named"]


def test_a_refused_held_out_lane_is_left_out_and_two_must_remain(ivl):
    step, run_row, _ = _case((0.55, 0.55, 0.55, 0.55))

    def refusing(bad):
        def rr(lane, ln_f, what):
            if lane in bad:
                return {"refused": ["blow-up"], "displacement_at_peak_bias_pct": None, "peak_load_bias_pct": None}
            return run_row(lane, ln_f, what)
        return rr

    at = _run(ivl, step, refusing({2}))
    assert at["named"] and at["held_out_mean_abs_ratio_error_pct"]["displacement_at_peak"]["lanes"] == [3, 4]
    assert at["held_out"][0]["refused"] == ["blow-up"]
    at = _run(ivl, step, refusing({2, 3}))
    assert not at["named"] and at["held_out_mean_abs_ratio_error_pct"]["displacement_at_peak"]["after"] is None


def test_the_power_form_carries_lane_1s_factor_as_a_power_of_each_binders_stiffening(ivl):
    # the truth: F_L = r_L^(k−1) with k = 0.1; lane 1's factor read per unit of ltoa misses the other lanes, the
    # power form carries it exactly
    r = {1: 1.8, 2: 1.9, 3: 1.6, 4: 2.2}
    step, run_row, _ = _case(tuple(r[ln] ** (0.1 - 1.0) for ln in (1, 2, 3, 4)))
    bnd = {(ln, p): {"G_star_1Hz_Pa": 1e6 * (r[ln] if p == 20 else 1.0)} for ln in (1, 2, 3, 4) for p in (0, 20)}
    at = ivl.ageing_transfer(step, _stats(), None, bnd, None, None, None, None, SimpleNamespace(stack=0),
                             run_row=run_row)
    pf = at["power_form"]
    assert pf["k"] == pytest.approx(0.1, abs=0.03)
    const = at["held_out_mean_abs_ratio_error_pct"]["displacement_at_peak"]["after"]
    assert pf["held_out_mean_abs_ratio_error_pct"]["displacement_at_peak"] < 0.5 * const
    assert _run(ivl, step, run_row)["power_form"] is None  # no binder sweeps: no power form


def test_a_factor_that_costs_the_peak_ratio_is_not_named(ivl):
    # the displacement ratio is carried, but a softer mortar drops the peak far below the lab's on every lane
    step, run_row, _ = _case((0.55, 0.55, 0.55, 0.55))

    def peak_falls(lane, ln_f, what):
        r = run_row(lane, ln_f, what)
        r["peak_load_bias_pct"] = 30.0 * ln_f  # F 0.55 → −18 % of the peak
        return r

    at = _run(ivl, step, peak_falls)
    hm = at["held_out_mean_abs_ratio_error_pct"]
    assert at["z"] >= 2.0
    assert hm["displacement_at_peak"]["before"] - hm["displacement_at_peak"]["after"] > 20.0
    assert not at["named"]


def test_a_factor_beyond_the_search_range_is_flagged_and_not_run_twice(ivl):
    step, run_row, calls = _case((0.05, 0.05, 0.05, 0.05))
    at = _run(ivl, step, run_row)
    lane1 = [x for lane, x in calls if lane == 1]
    assert at["at_bound"] and at["factor"] == pytest.approx(0.1)
    assert len(lane1) == len({round(x, 9) for x in lane1})  # no F run twice
