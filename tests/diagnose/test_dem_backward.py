"""The ladder's backward check (diagnose.dem.ladder.backward_check) on a linear stand-in for the DEM runs, where
least squares is the truth: the residual is r(θ) = Σ θ_j x_j − y over named columns x_j, one "run" per θ. The
data are made by the base and effect B only; effect A's column mimics B's first one (a confounded earlier
effect, as interface:rap mimicked friction on the hidden bench's friction × 4 set), C is absent. In the model
with all of them, A and C are refitted out and dropped, the model left is the least-squares fit of base + B,
and B is kept; removing an effect from the middle of the parameter vector gives the reduced model's
least-squares fit (the θ and Jacobian columns that stay are the right ones)."""
from __future__ import annotations

from types import SimpleNamespace as NS

import numpy as np
import pytest

from diagnose.dem import ladder as L
from diagnose.dem.fitting import Point, levenberg_marquardt

S, P = 12, 4  # specimens, residual points each
N = S * P
PARAMS = {"base": ["b0", "b1"], "A": ["a1"], "B": ["bb1", "bb2"], "C": ["c1"]}
NAMES = [n for v in PARAMS.values() for n in v]
TRUTH = {"b0": 0.3, "b1": -0.2, "bb1": 0.5, "bb2": -0.4, "c1": 0.0, "a1": 0.0}


class Par:
    def __init__(self, name):
        self.name, self.null, self.step, self.lo, self.hi, self.log_factor = name, 0.0, 0.05, -5.0, 5.0, False

    def public(self, t):
        return t


class Model:
    def __init__(self, toks):
        self.tokens = list(toks)
        self.params = [Par(n) for t in toks for n in PARAMS[t]]
        self.names = [p.name for p in self.params]

    string = property(lambda self: "+".join(self.tokens))

    def null(self):
        return np.zeros(len(self.params))

    def bounds(self):
        return np.full(len(self.params), -5.0), np.full(len(self.params), 5.0)

    def public(self, th):
        return dict(zip(self.names, map(float, th)))


class Test:
    components = ("c",)

    def residuals(self, ms, x, sc):
        return x["r"] / sc["c"]

    def residual_parts(self, ms, x):
        return {"c": x["r"]}


class Prob:
    def __init__(self, X, y):
        self.X, self.y = X, y
        self.ds = NS(specimens=list(range(S)), groups=lambda: {g: list(range(3 * g, 3 * g + 3)) for g in range(4)})
        self.test, self.scales, self.archive = Test(), {"c": 1.0}, []
        self.runner, self.noise = NS(n_workers=1), NS(jitter={}, jitter_fine=None)

    def model(self, toks):
        return Model(toks)

    def evaluate(self, m, thetas, desc=""):
        out = []
        for th in thetas:
            r = sum(t * self.X[n] for n, t in zip(m.names, th)) - self.y
            out.append(Point(np.array(th, float), r, [{"r": r[i * P:(i + 1) * P]} for i in range(S)], []))
        return out

    def errors(self, results):
        return {"rms": float(np.sqrt(np.mean(np.concatenate([x["r"] for x in results]) ** 2)))}, []


@pytest.fixture(scope="module")
def prob():
    rng = np.random.default_rng(0)
    X = {n: rng.normal(size=N) for n in NAMES}
    X["a1"] = 0.9 * X["bb1"] + 0.1 * rng.normal(size=N)  # A mimics B's first column
    y = sum(TRUTH[n] * X[n] for n in NAMES) + 0.05 * rng.normal(size=N)
    return Prob(X, y)


def lsq(prob, toks):
    m = Model(toks)
    A = np.column_stack([prob.X[n] for n in m.names])
    return dict(zip(m.names, np.linalg.lstsq(A, prob.y, rcond=None)[0]))


def full_fit(prob):
    m = Model(["base", "A", "B", "C"])
    return levenberg_marquardt(prob, m, m.null(), max_iter=30)


def test_confounded_and_absent_earlier_effects_are_dropped_and_the_true_one_kept(prob):
    full = full_fit(prob)
    fit, rows = L.backward_check(prob, full, ["A", "C"], {}, max_iter=30)
    assert fit.model.tokens == ["base", "B"]
    assert [r["effect"] for r in rows if r["dropped"]] and all(
        r["dropped"] for r in rows if r["effect"] in ("A", "C") and "kept for now" not in r["reason"])
    want = lsq(prob, ["base", "B"])
    got = fit.model.public(fit.theta)
    assert got == pytest.approx(want, abs=0.02)  # the Broyden LM stops at its tolerance
    fit_b, rows_b = L.backward_check(prob, full, ["B"], {}, max_iter=30)
    assert fit_b is full and not rows_b[0]["dropped"] and rows_b[0]["delta_bic"] < -30


def test_removing_an_effect_from_the_middle_gives_the_reduced_least_squares_fit(prob):
    full = full_fit(prob)
    fit, rows = L.backward_check(prob, full, ["B"], {}, max_iter=30)
    # B is kept, but its test's refit without it is the least-squares fit of base + A + C
    assert rows[0]["without"] == "base+A+C"
    assert rows[0]["factors_without"] == pytest.approx(lsq(prob, ["base", "A", "C"]), abs=0.02)  # the Broyden LM stops at its tolerance


def test_missing_holds_the_effects_left_in_the_final_model_and_dropped_the_rest():
    steps = [NS(accepted="interface:rap", drop_tests=[]),
             NS(accepted="friction", drop_tests=[{"effect": "interface:rap", "dropped": True}]),
             NS(accepted=None, drop_tests=[])]
    d = L.DemDiagnosis(problem=None, steps=steps)
    assert d.missing == ["friction"] and d.dropped == ["interface:rap"]
    steps[1].drop_tests[0]["dropped"] = False
    assert d.missing == ["interface:rap", "friction"] and d.dropped == []


def test_polish_takes_a_refit_whose_iterations_ran_out_to_its_optimum(prob):
    """ladder.polish_fit: a fit stopped after one iteration is taken on to the least-squares optimum of its own
    model (the next step then scores candidates against the model at its optimum, not against its unfinished
    convergence); a fit already at its optimum is left as it is."""
    from diagnose.dem.fitting import Fit

    m = Model(["base", "B"])
    want = lsq(prob, ["base", "B"])
    # a refit that stopped 0.2 short in every parameter, with its (exact) Jacobian
    th = np.array([want[n] for n in m.names]) + 0.2
    short = Fit(m, prob.evaluate(m, [th])[0], np.column_stack([prob.X[n] for n in m.names]), 1)
    fit, info = L.polish_fit(prob, short, max_iter=30)
    assert info["used"] and fit.rss < short.rss
    assert fit.model.public(fit.theta) == pytest.approx(want, abs=0.02)
    again, info2 = L.polish_fit(prob, fit, max_iter=30)
    assert again.model.public(again.theta) == pytest.approx(want, abs=0.02)


def test_after_a_drop_the_steps_own_effect_is_tested_again_against_the_model_left():
    """ladder.after_acceptance: data made by the base alone, a model that accepted A and then B (both absent).
    The backward check drops A; the step's own effect B, accepted against a model that held A, is then tested
    against what remains and dropped too — the backward check alone would leave base + B."""
    rng = np.random.default_rng(3)
    X = {n: rng.normal(size=N) for n in NAMES}
    y = 0.3 * X["b0"] - 0.2 * X["b1"] + 0.05 * rng.normal(size=N)
    pr = Prob(X, y)
    m = Model(["base", "A", "B"])
    full = levenberg_marquardt(pr, m, m.null(), max_iter=30)
    only_earlier, rows0 = L.backward_check(pr, full, ["A"], {}, max_iter=30)
    assert rows0[0]["dropped"] and only_earlier.model.tokens == ["base", "B"]
    fit, rows = L.after_acceptance(pr, full, ["A", "B"], {}, max_iter=30)
    assert [r["effect"] for r in rows] == ["A", "B"] and all(r["dropped"] for r in rows)
    assert rows[1].get("retest") and "tested again" in rows[1]["reason"]
    assert fit.model.tokens == ["base"]
    assert fit.model.public(fit.theta) == pytest.approx(lsq(pr, ["base"]), abs=0.02)
    from diagnose.dem.verdict import drop_sentences

    said = drop_sentences(NS(drop_tests=rows), "B", err=lambda e: f"rms {e['rms']:.3f}")
    assert said[0].startswith("With B in the model, A was refitted out: dropped")
    assert said[1].startswith("With A gone, B itself was refitted out: dropped") and "the model is now base" in said[1]


def test_after_acceptance_keeps_the_later_effect_that_explains_the_dropped_one(prob):
    """The module's data (base + B, A mimicking B's first column): A is dropped, B tested again and kept; where
    nothing is dropped the step's own effect is not tested again (no extra refit)."""
    m = Model(["base", "A", "B"])
    full = levenberg_marquardt(prob, m, m.null(), max_iter=30)
    fit, rows = L.after_acceptance(prob, full, ["A", "B"], {}, max_iter=30)
    assert [(r["effect"], r["dropped"]) for r in rows] == [("A", True), ("B", False)] and rows[1]["retest"]
    assert fit.model.tokens == ["base", "B"]
    m2 = Model(["base", "B", "C"])
    full2 = levenberg_marquardt(prob, m2, m2.null(), max_iter=30)
    fit2, rows2 = L.after_acceptance(prob, full2, ["B", "C"], {}, max_iter=30)
    assert [r["effect"] for r in rows2] == ["B"] and not rows2[0]["dropped"] and fit2 is full2


def test_missing_replays_the_ladder_an_effect_offered_again_and_accepted_is_missing():
    """A accepted, then B; the backward check drops A, the retest drops B too; A, offered again, is accepted at
    the next step: the final model holds A (missing = [A]) and only B is reported dropped."""
    steps = [NS(accepted="A", drop_tests=[]),
             NS(accepted="B", drop_tests=[{"effect": "A", "dropped": True},
                                          {"effect": "B", "dropped": True, "retest": True}]),
             NS(accepted="A", drop_tests=[]),
             NS(accepted=None, drop_tests=[])]
    d = L.DemDiagnosis(problem=None, steps=steps)
    assert d.missing == ["A"] and d.dropped == ["B"]
    steps[2].accepted = None
    assert d.missing == [] and d.dropped == ["A", "B"]
