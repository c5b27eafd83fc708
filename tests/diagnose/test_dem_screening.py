"""The ladder's candidate screening (diagnose.dem.ladder._score) on a DEM-free simulator with chaotic jitter.

A bonded-disk run is chaotic in its parameters: each θ gives the smooth response plus its own draw of jitter
(the same draw again for the same θ), of the size measured on the 22 mm discs (pre-peak 4 %, peak load 6 %,
displacement at peak 20 %, post-peak 20 %). The fake "measured" curves are one run at the planted θ* plus 2 %
specimen scatter, on five RAP contents × 2 replicates; an interface-like effect lowers each specimen's peak in
proportion to its RAP content. The screening must see a planted effect of a size the condition means resolve
(× 0.6 on the RAP-mortar bonds: −31 % peak at 40 % RAP, of which the base's strength absorbs the mean, against
6 % jitter per run) and not call one on a null set more often than its level says. The screening before 2026-12-16 (base columns by one-run finite differences at step
0.1, candidate column at its difference step against the fit's own run) scored the same planted draws far less
often: the test compares the two on the same draws, so it fails when the smoothed base columns, the larger
screening step or the plane-referenced candidate column are undone.
"""
from __future__ import annotations

import hashlib
import math
from types import SimpleNamespace

import numpy as np
import pytest

from diagnose.dem import effects as E
from diagnose.dem import ladder as L
from diagnose.dem.fitting import Fit, Point

COMP = ("pre_peak", "peak_load", "displacement_at_peak", "post_peak")
JIT = {"pre_peak": 4.0, "peak_load": 6.0, "displacement_at_peak": 20.0, "post_peak": 20.0}
RAP = (0.0, 10.0, 20.0, 30.0, 40.0)
NPRE = 3


class Sim:
    """Smooth response (percent) of specimen s at θ = (ln stiffness, ln strength[, ln interface]), plus the
    chaotic jitter: a hash of θ and s seeds the draw."""

    def __init__(self, salt, curvature=0.0):
        self.salt = salt
        self.curvature = curvature  # pre-peak load + curvature · |θ_base|² (percent): a response curved over ±0.1
        self.x = np.repeat(np.array(RAP) / 40.0, 2)

    def smooth(self, s, th):
        st, sg = th[0], th[1]
        e = th[2] if len(th) > 2 else 0.0
        # a weaker interface (e < 0) lowers the peak in proportion to the RAP content, and (less) the post-peak
        return {"pre_peak": 100.0 * st * (1.0 + 0.2 * np.arange(NPRE)) + self.curvature * (st ** 2 + sg ** 2),
                "peak_load": np.array([100.0 * (sg - 0.3 * st) + 60.0 * e * self.x[s]]),
                "displacement_at_peak": np.array([100.0 * (sg - st)]),
                "post_peak": np.array([40.0 * sg, 60.0 * sg]) + 10.0 * e * self.x[s]}

    def run(self, s, th):
        h = hashlib.sha256(np.round(np.asarray(th, float), 12).tobytes() + bytes([s]) + self.salt.to_bytes(8, "little"))
        rng = np.random.default_rng(int.from_bytes(h.digest()[:8], "little"))
        return {c: v + JIT[c] * rng.normal(size=v.size) for c, v in self.smooth(s, th).items()}


class FakeModel:
    def __init__(self, tokens):
        self.tokens = list(tokens)
        base = [E.Param("stiffness", 0.0, -7, 7, 0.1), E.Param("strength", 0.0, -7, 7, 0.1)]
        self.params = base + [p for t in self.tokens[2:] for p in E.make(t).params]
        self.names = [p.name for p in self.params]

    @property
    def string(self):
        return "+".join(self.tokens)

    def null(self):
        return np.array([p.null for p in self.params])

    def bounds(self):
        return np.array([p.lo for p in self.params]), np.array([p.hi for p in self.params])


class FakeProblem:
    def __init__(self, sim, data):
        self.sim = sim
        self.ds = SimpleNamespace(specimens=[SimpleNamespace(y=y, specimen=f"s{s}") for s, y in enumerate(data)],
                                  groups=lambda: {r: [2 * i, 2 * i + 1] for i, r in enumerate(RAP)})
        self.test = SimpleNamespace(components=COMP, residual_parts=self.parts,
                                    residuals=lambda ms, res, scales: np.concatenate(
                                        [self.parts(ms, res)[c] / scales[c] for c in COMP]))
        self.scales = dict(JIT)
        self.noise = SimpleNamespace(jitter=dict(JIT), available=True)
        self.archive = []
        self.runner = SimpleNamespace(run=lambda jobs, desc="": [{"status": "ok", **self.sim.run(s, th)}
                                                                  for s, th in jobs])

    @staticmethod
    def parts(ms, res):
        return {c: np.asarray(res[c]) - ms.y[c] for c in COMP}

    def model(self, tokens):
        return FakeModel(tokens)

    def jobs(self, model, theta):
        return [(s, np.asarray(theta, float)) for s in range(len(self.ds.specimens))]

    def points(self, pairs, desc=""):
        """Problem.points: a Point per (model, θ), not archived (the ladder's screening batch)."""
        out = []
        for model, th in pairs:
            res = self.runner.run(self.jobs(model, th))
            r = np.concatenate([self.test.residuals(ms, x, self.scales) for ms, x in zip(self.ds.specimens, res)])
            out.append(Point(np.array(th, float), r, res, []))
        return out

    def evaluate(self, model, thetas, desc=""):
        out = self.points([(model, th) for th in thetas], desc)
        self.archive.extend((model.string, p) for p in out)
        return out


def base_fit(seed, planted, curvature=0.0):
    """A calibrated base as the ladder gets it: the fit's run at the base optimum (least squares on the smooth
    response), its step-0.1 finite-difference Jacobian and the runs a Levenberg–Marquardt fit leaves around it
    (jitter probe, difference columns, a few trials)."""
    rng = np.random.default_rng(seed)
    sim = Sim(int(rng.integers(1 << 30)), curvature)
    truth = np.array([math.log(0.8), math.log(1.2), planted])
    data = []
    for s in range(10):
        y = sim.run(s, truth)
        eps = rng.normal(0.0, 2.0)  # 2 % specimen scatter on the loads
        data.append({c: (v + eps if c in ("pre_peak", "peak_load") else v) for c, v in y.items()})
    prob = FakeProblem(sim, data)
    m = FakeModel(["stiffness", "strength"])
    # the base optimum on the smooth response (linear in θ): two probes of the noise-free model
    def flat(th):
        return np.concatenate([np.concatenate([(sim.smooth(s, th)[c] - data[s][c]) / JIT[c] for c in COMP])
                               for s in range(10)])
    r0 = flat(np.zeros(2))
    A = np.column_stack([flat(np.eye(2)[i]) - r0 for i in range(2)])
    tb = np.linalg.lstsq(A, -r0, rcond=None)[0]
    # Levenberg-Marquardt's runs: the matched start θs, its jitter probe θs ± (0.1, -0.1) and difference
    # columns, the accepted step to the optimum and the difference columns there (the fit's Jacobian)
    d = 0.1
    ts = tb + rng.normal(0.0, 0.08, 2)
    prob.evaluate(m, [ts, ts + [d, -d], ts - [d, -d], ts + [d, 0], ts + [0, d]])
    p0, pa, pb = prob.evaluate(m, [tb, tb + [d, 0], tb + [0, d]])
    J = np.column_stack([(pa.r - p0.r) / d, (pb.r - p0.r) / d])
    return prob, Fit(m, p0, J, 1)


def scores(planted, n, old=False, monkeypatch=None, verbose=False):
    ps = []
    for seed in range(n):
        prob, fit = base_fit(seed, planted)
        if old:  # the screening before: finite-difference base columns, difference step, reference the fit's run
            with monkeypatch.context() as mp:
                mp.setattr(L, "SCREEN_MULT", 1.0)
                mp.setattr(L, "smooth_jacobian", lambda prob, fit, radius=0: (fit.J, fit.point.r, 0, "fd"))
                sc = L._score(prob, fit, ["interface:rap"])
        else:
            sc = L._score(prob, fit, ["interface:rap"])
        ps.append(sc["interface:rap"]["p"])
    return np.array(ps)


def test_screening_sees_a_planted_interface_the_one_run_columns_miss(monkeypatch):
    n = 60
    new = scores(math.log(0.6), n)
    old = scores(math.log(0.6), n, old=True, monkeypatch=monkeypatch)
    hit_new, hit_old = float(np.mean(new < 0.01)), float(np.mean(old < 0.01))
    # measured on these 60 draws: condition-level p < 0.01 in 0.55 (new) against 0.27 (old); p < 0.05 in 0.90
    # against 0.72
    assert hit_new >= 0.4, (hit_new, hit_old)
    assert hit_new >= hit_old + 0.15, (hit_new, hit_old)
    assert float(np.mean(new < 0.05)) >= 0.8, new


def test_screening_calls_nothing_on_a_null_set_beyond_its_level():
    p = scores(0.0, 60)
    # measured: 0.017 of 60 null draws at p < 0.05 (the level 0.05; binomial SD 0.028), none at p < 0.001
    assert float(np.mean(p < 0.05)) <= 0.12, p
    assert float(np.mean(p < 0.001)) <= 0.02, p


def test_smooth_jacobian_reads_the_slopes_through_the_jitter():
    """The plane through the fit's runs against the true smooth slopes: about half the error of the step-0.1
    forward differences (measured 6.3 against 14.0 in units of one run's jitter, over 20 draws), and the
    fit's own differences where too few runs are near."""
    e_plane, e_fd = [], []
    for seed in range(20):
        prob, fit = base_fit(seed, 0.0)
        J, a, n, how = L.smooth_jacobian(prob, fit)
        assert how == "plane" and n >= 6
        sim = prob.sim

        def flat(th):
            return np.concatenate([np.concatenate([sim.smooth(s, th)[c] / JIT[c] for c in COMP]) for s in range(10)])

        t = fit.theta
        Jt = np.column_stack([(flat(t + 1e-6 * np.eye(2)[i]) - flat(t)) / 1e-6 for i in range(2)])
        e_plane.append(float(np.sqrt(np.mean((J - Jt) ** 2))))
        e_fd.append(float(np.sqrt(np.mean((fit.J - Jt) ** 2))))
    assert np.mean(e_plane) < 0.6 * np.mean(e_fd), (np.mean(e_plane), np.mean(e_fd))
    prob.archive = prob.archive[:3]
    J2, a2, n2, how2 = L.smooth_jacobian(prob, fit)
    assert how2 == "finite differences" and J2 is fit.J and a2 is fit.point.r


def test_fine_jitter_probe_reads_the_jitter_not_the_curvature():
    """Runs at θ ± 1e-3 give the runs' jitter (the simulator's, known); the calibration's probe at ±0.1 adds
    the response's curvature — here a pre-peak load that grows as exp(2·ln stiffness), as damage onset moves."""
    from diagnose.dem.fitting import estimate_jitter

    prob, fit = base_fit(3, 0.0, curvature=2000.0)
    prob.noise = SimpleNamespace(jitter=dict(JIT), available=True, scales=dict(JIT))
    jf = L.estimate_fine_jitter(prob, fit)
    for c in COMP:
        assert jf[c] == pytest.approx(JIT[c], rel=0.35), (c, jf[c])
    assert prob.noise.jitter_fine is jf
    jc = estimate_jitter(prob, fit.model, fit.point)
    assert jc["pre_peak"] > 2.0 * jf["pre_peak"], (jc, jf)
