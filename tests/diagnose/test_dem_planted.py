"""diagnose.dem on planted sets (#12): the planted `interface:rap` is named, and a second planted calibration
case (stiffness 1.5, strength 0.75: the other side of the sheng2020 start) is recovered. Sets and fixtures:
tests/diagnose/_dem_sets.py (this module's own cluster and run cache)."""
from __future__ import annotations

import math

import pytest
from _dem_sets import PLANT, _check_recovery, _make, items, runner, spec_dir, start  # noqa: F401  (fixtures)


#: the second planted case: other factors (a stiffer, weaker mortar than sheng2020), on four of the specimens
PLANT2 = {"stiffness": math.log(1.5), "strength": math.log(0.75)}
SUBSET2 = ("r0-0", "r0-1", "r40-0", "r40-1")


@pytest.fixture(scope="module")
def cal2_set(items, start, runner, tmp_path_factory):
    p = tmp_path_factory.mktemp("cal2") / "curves.csv"
    from diagnose.dem import make_itt_set

    make_itt_set([it for it in items if it[0] in SUBSET2], start, runner, tokens=["stiffness", "strength"],
                 values=PLANT2, scatter=0.02, seed=2, path=p)
    return p


@pytest.fixture(scope="module")
def rap_set(items, start, runner, tmp_path_factory):
    p = tmp_path_factory.mktemp("rap") / "curves.csv"
    _make(items, start, runner, p, tokens=("stiffness", "strength", "interface:rap"),
          extra={"rap_mortar_strength": math.log(0.4)})
    return p


def test_calibration_recovers_other_planted_factors(cal2_set, spec_dir, start, runner):
    """A second planted case (stiffness 1.5, strength 0.75: the other side of the start) on four specimens."""
    from diagnose.dem import calibrate

    j = calibrate(cal2_set, spec_dir, params=start, runner=runner).to_json()
    zs = _check_recovery(j, PLANT2, start)
    print(f"recovery z (SE units): {zs}; factors {j['factors']} +- {j['stderr']}")


@pytest.fixture(scope="module")
def rap_diagnosis(rap_set, spec_dir, start, runner):
    from diagnose.dem import diagnose_dem

    # one step: the planted effect is the first one named (a second step would score the rest again)
    return diagnose_dem(rap_set, spec_dir, params=start, runner=runner, max_steps=1)


def test_diagnose_names_planted_interface_rap(rap_diagnosis, tmp_path):
    from diagnose.dem import write_report

    d = rap_diagnosis
    j = d.to_json()
    assert j["missing"] == ["interface:rap"], j["verdict"]
    f = j["final_factors"]["rap_mortar_strength"]
    assert 0.25 < f < 0.6  # planted 0.4
    assert j["final_error"]["peak_load_pct"] < j["steps"][0]["error"]["peak_load_pct"]
    files = write_report(d, tmp_path / "report")
    assert {p.name for p in files} >= {"curves_start.png", "curves_final.png", "residuals.png", "ladder.png",
                                       "verdict.md"}




def test_backward_check_drops_an_unplanted_effect_and_keeps_the_planted_one(rap_diagnosis):
    """The backward check (ladder.backward_check) on engine-made curves with interface:rap planted: in a model
    fitted with interface:rap and friction, friction (not planted) is refitted out and dropped — the model
    without it passes — and interface:rap is kept: the model without it (friction refitted in its place) fails
    the gates that accepted it."""
    import numpy as np

    from diagnose.dem.fitting import Point, levenberg_marquardt
    from diagnose.dem.ladder import backward_check

    d = rap_diagnosis
    prob, f1 = d.problem, d.steps[-1].fit
    assert f1.model.tokens == ["stiffness", "strength", "interface:rap"]
    m = prob.model(f1.model.tokens + ["friction"])
    th = np.concatenate([f1.theta, m.null()[f1.k:]])
    # friction's column at the fit (one run per specimen), the rest of the Jacobian the fit's own
    h = m.params[-1].step
    col = prob.evaluate(m, [th + np.eye(len(th))[-1] * h], desc="friction column")[0]
    J0 = np.column_stack([f1.J, (col.r - f1.point.r) / h])
    # friction at its null runs the fit's own parameter sets: the same runs
    p0 = Point(th, f1.point.r, f1.point.results, [])
    full = levenberg_marquardt(prob, m, th, start=p0, J0=J0, max_iter=2, broyden=True, desc="+friction")
    fit, rows = backward_check(prob, full, ["friction"], {}, max_iter=2)
    assert rows[0]["dropped"], rows[0]["reason"]
    assert fit.model.tokens == f1.model.tokens
    assert 0.25 < fit.model.public(fit.theta)["rap_mortar_strength"] < 0.6  # planted 0.4
    fit2, rows2 = backward_check(prob, full, ["interface:rap"], {}, max_iter=2)
    assert not rows2[0]["dropped"], rows2[0]["reason"]
    print(f"friction: {rows[0]['reason']}; interface:rap: {rows2[0]['reason']}")
    assert fit2 is full and rows2[0]["delta_bic"] < -20


def test_extend_refit_carries_a_refit_that_stopped_short_to_the_planted_value(rap_diagnosis):
    """ladder.extend_refit on engine-made curves (interface:rap × 0.4 planted): a refit left half way from the
    null in ln (× 0.63: where the hidden bench's mortar × 3 refit had stopped) is tried at 1.5 × and 2 × its
    distance from the null, base factors re-matched, and Levenberg–Marquardt goes on from the best: it ends
    nearer the planted value, with a lower RSS."""
    import math

    import numpy as np

    from diagnose.dem.fitting import Fit
    from diagnose.dem.ladder import _kind_rows, extend_refit

    d = rap_diagnosis
    prob, f1, base = d.problem, d.steps[-1].fit, d.steps[0].fit
    th = f1.theta.copy()
    j = f1.model.names.index("rap_mortar_strength")
    th[j] = math.log(0.4) / 2.0
    short = prob.evaluate(f1.model, [th], desc="short refit")[0]
    f_short = Fit(f1.model, short, f1.J.copy(), 1)
    t, f3, row = extend_refit(prob, base, ("interface:rap", f_short, {"factors": f1.model.public(th)}), {},
                              _kind_rows(prob, base.point.results), {"interface:rap": {}}, max_iter=2)
    assert row["extended"]["used"], row["extended"]
    assert f3.rss < f_short.rss
    got = f3.model.public(f3.theta)["rap_mortar_strength"]
    print(f"short {math.exp(th[j]):.3f} (RSS {f_short.rss:.1f}) -> {got:.3f} (RSS {f3.rss:.1f}); planted 0.4")
    assert abs(math.log(got) - math.log(0.4)) < 0.5 * abs(th[j] - math.log(0.4))
