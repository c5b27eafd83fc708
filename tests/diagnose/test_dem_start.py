"""The calibration's matched start (diagnose.dem.fitting.scaling_start) on a closed-form ITT response: no DEM.

The response couples the factors as the DEM does on sheng2020 (the peak also falls as the mortar stiffens, the
early load also grows with the strength), so the one-step scaling (peak ∝ strength, early load ∝ stiffness)
misses; the secant (Broyden) iteration must find the planted factors to the start's tolerance."""
from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from diagnose.dem import fitting as F

D = np.linspace(0.0, 0.2, 41)


def curve(s, t):
    """(d, F, peak, d_peak) of a closed-form ITT: early load ∝ s^0.8 t^0.3, peak ∝ t s^-0.45."""
    k = 100.0 * s ** 0.8 * t ** 0.3
    pk = 5.0 * t * s ** -0.45
    dp = pk / k * 1.6
    f = np.where(D <= dp, pk * (1 - np.clip(1 - D / dp, 0, None) ** 1.6), pk * np.exp(-(D - dp) / 0.02))
    return D, f, pk, dp


class FakeProblem:
    def __init__(self, planted):
        self.specimens = []
        for k, c in enumerate((0.9, 1.1)):
            d, f, pk, dp = curve(planted[0] * c, planted[1])
            i = int(np.argmax(f))
            self.specimens.append(SimpleNamespace(displacement_mm=d, load_kN=f, peak_kN=float(f[i]),
                                                  displacement_at_peak_mm=float(d[i]), peak_index=i, c=c))
        self.ds = SimpleNamespace(specimens=self.specimens)
        self.calls = 0

    def evaluate(self, model, thetas, desc=""):
        out = []
        for th in thetas:
            self.calls += 1
            s, t = math.exp(th[0]), math.exp(th[1])
            res, r = [], []
            for ms in self.specimens:
                d, f, pk, dp = curve(s * ms.c, t)
                i = int(np.argmax(f))
                res.append({"displacement_mm": d.tolist(), "load_kN": f.tolist(), "peak_load_kN": float(f[i]),
                            "displacement_at_peak_mm": float(d[i])})
                r.append((f - ms.load_kN) / ms.peak_kN)
            out.append(F.Point(np.array(th, float), np.concatenate(r), res, []))
        return out


class FakeModel:
    names = ["stiffness", "strength"]

    def bounds(self):
        return np.array([-7.0, -7.0]), np.array([7.0, 7.0])

    def public(self, th):
        return {n: math.exp(v) for n, v in zip(self.names, th)}


@pytest.mark.parametrize("planted", [(0.6, 1.4), (1.5, 0.75)])
def test_matched_start_finds_planted_factors_of_a_coupled_response(planted):
    prob = FakeProblem(planted)
    th, best, p0 = F.scaling_start(prob, FakeModel(), np.zeros(2))
    got = np.exp(th)
    # the moments are matched to START_TOL (2 %) in peak and early load; with the coupling that puts each factor
    # within a few per cent of the planted one, from a start 40-50 % off
    assert got == pytest.approx(planted, rel=0.05), (got, prob.calls)
    assert best.rss < p0.rss
    assert prob.calls <= 1 + F.START_ITER
    # one scaling step alone (the earlier start) misses by more than that: the coupling is what the secant corrects
    m0, _ = F._moments(prob, p0)
    one = np.exp(-np.linalg.solve(np.array([[0.0, 1.0], [1.0, 0.0]]), m0))
    assert np.max(np.abs(one / np.array(planted) - 1)) > 0.1, one
