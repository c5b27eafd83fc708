"""The calibration's uncertainty (diagnose.dem.fitting.surrogate_fit) on a stochastic simulator with a known
answer: no DEM, so it can be repeated hundreds of times.

The fake simulator is what a bonded-disk run is to the fit (measured: bench/calibration_coverage.py): a smooth
response of the two factors plus a *chaotic* jitter — each θ gives its own independent draw, the same draw
again for the same θ (a deterministic run), correlated within a specimen (a crack path moves all its points) —
and "measured" curves that are one such run at the planted θ* plus a specimen-level scatter. A fit that keeps
its best run, or reads finite differences through the jitter, reports an uncertainty that does not cover θ*
at its stated level; the response-surface fit's must: over 150 planted draws the RMS of z = (θ̂ − θ*)/SE is
about 1 and |z| ≤ 2 in about 95 % of them. The same fits scored with the finite-difference covariance formula
(what `calibrate` reported before) under-cover: the test can fail."""
from __future__ import annotations

import hashlib
import math
from types import SimpleNamespace

import numpy as np
import pytest

from diagnose.dem import fitting as F

G, NS = 4, 7  # specimens, residuals per specimen


class Sim:
    """Specimen s, residual i: f_si(θ) = M_si · θ + q_si θ₀² (mildly nonlinear, weak in θ₀ like the DEM's
    stiffness), jitter σ (c_s + z_si)/√2 with a specimen-common part c_s."""

    def __init__(self, rng, sigma=1.0):
        self.M = rng.normal(0.0, 1.0, (G, NS, 2)) * np.array([3.0, 8.0])
        self.q = rng.normal(0.0, 2.0, (G, NS))
        self.sigma = sigma
        self.salt = int(rng.integers(1 << 30))

    def f(self, th):
        return self.M @ th + self.q * th[0] ** 2

    def jitter(self, th):
        h = hashlib.sha256(np.asarray(th, float).tobytes() + self.salt.to_bytes(8, "little")).digest()
        r = np.random.default_rng(int.from_bytes(h[:8], "little"))
        return self.sigma * (r.normal(size=(G, 1)) + r.normal(size=(G, NS))) / math.sqrt(2.0)

    def run(self, th):
        return self.f(th) + self.jitter(th)


class FakeProblem:
    def __init__(self, sim, data):
        self.sim = sim
        self.ds = SimpleNamespace(specimens=[SimpleNamespace(y=data[s]) for s in range(G)])
        self.test = SimpleNamespace(residuals=lambda ms, res, scales: np.asarray(res) - ms.y)
        self.scales = {}
        self.archive = []
        self.runs = 0

    def evaluate(self, model, thetas, desc=""):
        out = []
        for th in thetas:
            self.runs += 1
            y = self.sim.run(np.asarray(th, float))
            res = [y[s] for s in range(G)]
            r = np.concatenate([res[s] - self.ds.specimens[s].y for s in range(G)])
            out.append(F.Point(np.array(th, float), r, res, []))
        self.archive.extend((model.string, p) for p in out)
        return out


class FakeModel:
    names = ["stiffness", "strength"]
    string = "stiffness+strength"
    params = [SimpleNamespace(name=n, step=0.1, log_factor=True) for n in names]

    def bounds(self):
        return np.array([-3.0, -3.0]), np.array([3.0, 3.0])

    def public(self, th):
        return {n: math.exp(v) for n, v in zip(self.names, th)}


def one_fit(seed, sigma=1.0):
    rng = np.random.default_rng(seed)
    sim = Sim(rng, sigma)
    truth = rng.normal(0.0, 0.15, 2)
    data = sim.run(truth) + rng.normal(0.0, 0.3, (G, 1))  # the measured curves: one run at θ* plus scatter
    prob = FakeProblem(sim, data)
    start = truth + rng.normal(0.0, 0.1, 2)  # a matched start near the optimum
    fit = F.surrogate_fit(prob, FakeModel(), start)
    return fit, truth, prob


def _z(fit, truth, cov):
    return (fit.theta - truth) / np.sqrt(np.diag(cov))


def test_surface_covariance_covers_the_truth_at_its_stated_level():
    zs, zs_fd, runs = [], [], []
    for seed in range(150):
        fit, truth, prob = one_fit(seed)
        cov, _ = fit.covariance()
        zs.append(_z(fit, truth, cov))
        # the same fit scored by the finite-difference fit's covariance (classical / clustered sandwich of the
        # best run's residual, JᵀJ of the slopes, no jitter term): what calibrate reported before
        fd = F.Fit(fit.model, fit.point, fit.J, fit.iterations, point_sizes=fit.point_sizes)
        zs_fd.append(_z(fit, truth, fd.covariance()[0]))
        runs.append(prob.runs)
    z, zf = np.array(zs), np.array(zs_fd)
    rms, within2 = float(np.sqrt(np.mean(z ** 2))), float(np.mean(np.abs(z) <= 2))
    # measured: RMS z 0.89, |z| <= 2 in 97 % (the jitter floor of the data term errs on the safe side)
    assert 0.75 <= rms <= 1.15, (rms, within2)
    assert 0.92 <= within2 <= 0.995, (rms, within2)
    # the finite-difference formula claims to know θ better than it does (measured: RMS z 1.6, 85 % within 2)
    rms_fd, within2_fd = float(np.sqrt(np.mean(zf ** 2))), float(np.mean(np.abs(zf) <= 2))
    assert rms_fd > 1.4 * rms, (rms_fd, rms)
    assert within2_fd < within2 - 0.07, (within2_fd, within2)
    # tens of runs, not hundreds: the start, design and steps (each one run of every specimen; measured 15.6)
    assert np.mean(runs) <= 20, np.mean(runs)


def test_surface_fit_recovers_a_noise_free_response_exactly():
    """Without jitter or scatter the plane is exact for a linear response: θ̂ = θ* to rounding, and every
    variance term is ~0."""
    rng = np.random.default_rng(3)
    sim = Sim(rng, sigma=0.0)
    sim.q[:] = 0.0
    truth = np.array([0.2, -0.1])
    prob = FakeProblem(sim, sim.run(truth))
    fit = F.surrogate_fit(prob, FakeModel(), np.array([0.1, 0.0]))
    assert fit.theta == pytest.approx(truth, abs=1e-9)
    assert np.max(np.abs(fit.covariance()[0])) < 1e-15


def test_corrected_bread_removes_the_slopes_noise_from_jtj():
    """E[ĴᵀĴ] = JᵀJ + Σu²/(K−p−1) · (T_cᵀT_c)⁻¹ for slopes fitted through noisy runs: (JᵀJ − C)⁻¹ by hand."""
    rng = np.random.default_rng(0)
    J = rng.normal(size=(12, 2))
    U = rng.normal(size=(6, 12)) * 0.15
    T = rng.normal(size=(6, 2)) * 0.3
    X = np.column_stack([np.ones(6), T])
    XtXi = np.linalg.inv(X.T @ X)
    Tc = T - T.mean(axis=0)
    C = np.sum(U ** 2) / 3 * np.linalg.inv(Tc.T @ Tc)
    want = np.linalg.inv(J.T @ J - C)
    got, keep = F._corrected_bread(J, U, XtXi, 3)
    assert np.all(keep > F.MIN_INFO)  # no clipping in this example (kept: 0.90 and 0.66 of JᵀJ)
    assert got == pytest.approx(want, rel=1e-9)
    assert not np.allclose(got, np.linalg.inv(J.T @ J), rtol=0.1)  # the correction matters here
