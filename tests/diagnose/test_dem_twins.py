"""The twin profile of a post-peak effect (diagnose.dem.twins) on a DEM-free chaotic simulator: the real Problem,
Model, effects, ITT residuals and ladder statistics, with the DEM run replaced by a closed-form curve plus a
chaotic jitter, so the test runs in a second.

The fake run is what a bonded-disk run is to the diagnosis (measured on the hidden-effect matrix, docs/
diagnose_dem.md "Post-peak effects"): a linear rise to a peak ∝ strength, slope ∝ stiffness, then a linear
decline whose length grows with the friction factor — and friction also raises the peak (the base's strength
absorbs that), each specimen with its own microstructure; and a jitter that is a fresh draw for every parameter
set (the same again for the same set: a deterministic run), 4 % on the peak and 25 % on the post-peak length.
"Measured" curves are one run at the planted parameters plus 2 % load scatter. The base is the luckiest of
many single runs near the matched base factors (a fit keeps its lowest RSS), as the calibrated base is.

The planted friction (× 2.5) must pass every gate of the twin test (BIC, F, profile z, signature) in most draws,
a null set in at most one of eight. It fails without the base factors re-matched at every profile point
(``TWIN_MATCH = 0``: friction's peak rise is then paid again, 2 of 8 planted draws named)."""
from __future__ import annotations

import hashlib
import math
from types import SimpleNamespace

import numpy as np
import pytest

from diagnose.dem import ladder as L
from diagnose.dem import twins
from diagnose.dem.fitting import Fit, Model, Problem, refresh_jacobian
from diagnose.dem.protocol import Dataset, MeasuredSpecimen
from diagnose.dem.synthetic import _dense

RAP = (0.0, 15.0, 30.0, 45.0)
N_REP = 3
JIT_PEAK, JIT_POST = 0.04, 0.25


def _factors(params, start):
    """(stiffness, strength, friction) factors of a resolved parameter set against the start's."""
    s = params["classes"]["mortar"]["Kmn"] / start["classes"]["mortar"]["Kmn"]
    t = params["classes"]["mortar"]["tensile_strength_Pa"] / start["classes"]["mortar"]["tensile_strength_Pa"]
    mu = params["friction_by_rap_pct"]["0"] / start["friction_by_rap_pct"]["0"]
    return s, t, mu


def _jitter(spec_hash, params, salt):
    key = repr(sorted((c, sorted(v.items())) for c, v in params["classes"].items())) + repr(params["friction_by_rap_pct"])
    h = hashlib.sha256(f"{salt}|{spec_hash}|{key}".encode()).digest()
    return np.random.default_rng(int.from_bytes(h[:8], "little")).normal(size=2)


def fake_run(ms, params, start, salt=0):
    """The fake ITT curve of one specimen (a result dict as the ITT's runs give)."""
    s, t, mu = _factors(params, start)
    g = int(hashlib.sha256(ms.spec_hash.encode()).hexdigest()[:8], 16)
    a = 1.0 + 0.1 * ((g % 97) / 97 - 0.5)  # the specimen's own microstructure
    e = _jitter(ms.spec_hash, params, salt)
    k = 20.0 * s * a
    peak = 2.0 * t * a * (1.0 + 0.12 * math.log(mu)) * (1.0 + JIT_PEAK * e[0])
    dp = peak / k
    length = dp * 1.2 * (1.0 + 0.45 * math.log(mu)) * max(1.0 + JIT_POST * e[1], 0.2)
    d = np.concatenate([np.linspace(0.0, dp, 30), dp + np.linspace(0.0, length, 40)[1:]])
    f = np.where(d <= dp, k * d, peak * (1.0 - (d - dp) / length))
    f = np.maximum(f, 0.0)
    return {"displacement_mm": d.tolist(), "load_kN": f.tolist(), "peak_load_kN": float(peak),
            "displacement_at_peak_mm": float(dp), "status": "ok"}


class FakeRunner:
    def __init__(self, ds, start, salt=0):
        self.by_hash = {ms.spec_hash: ms for ms in ds.specimens}
        self.start, self.salt, self.runs = start, salt, 0
        self.n_workers = 2

    def run(self, jobs, desc=""):
        self.runs += len(jobs)
        return [fake_run(self.by_hash[j.spec_hash], j.params, self.start, self.salt) for j in jobs]


def _dataset(planted, start, seed):
    geo = SimpleNamespace(diameter_mm=22.0, thickness_mm=50.0, r_mm=np.full(3, 0.5), phase=np.array([1, 2, 3]))
    specs = []
    for rap in RAP:
        for k in range(N_REP):
            specs.append(MeasuredSpecimen(f"r{rap:g}-{k}", np.zeros(2), np.ones(2), {"rap_pct": rap},
                                          {"diameter_mm": 22.0, "thickness_mm": 50.0, "rate_mm_min": 50.0}, "", [],
                                          geo, "", f"spec-{rap:g}-{k}"))
    ds = Dataset("itt", specs, ["rap_pct"])
    m = Model(["stiffness", "strength", "friction"], ds)
    rng = np.random.default_rng(seed)
    for ms in ds.specimens:
        r = fake_run(ms, m.resolved(start, np.array(planted), ms.conditions), start, salt=f"data-{seed}")  # the data: one run (its own draw) + 2 % scatter
        pts = _dense(np.asarray(r["displacement_mm"]), np.asarray(r["load_kN"]) * (1 + rng.normal(0, 0.02)), 24)
        ms.displacement_mm = np.array([p[0] for p in pts])
        ms.load_kN = np.array([p[1] for p in pts])
    return Problem(ds, start, FakeRunner(ds, start))


def _lucky_base(prob, rng):
    """The base as a fit leaves it: matched on the twins' mean moments, then the luckiest of 24 single runs
    within ±5 % of that (the calibration's Levenberg-Marquardt keeps its lowest-RSS run)."""
    mb = prob.model(["stiffness", "strength"])
    best, _ = twins.twin_profile(prob, mb, [np.zeros(2)], n_match=3)
    c = best[0]["theta"]
    cands = [c + rng.uniform(-0.05, 0.05, 2) for _ in range(24)]
    pts = prob.evaluate(mb, cands)
    p = min(pts, key=lambda q: q.rss)
    # its finite-difference Jacobian (step 0.1, one run per column), as the ladder's base has it
    return refresh_jacobian(prob, Fit(mb, p, np.zeros((p.r.size, 2)), 0))


def _test(prob, seed):
    fit = _lucky_base(prob, np.random.default_rng(seed))
    m2 = prob.model(["stiffness", "strength", "friction"])
    th0 = np.concatenate([fit.theta, [0.0]])
    scan = [np.concatenate([fit.theta, [m * 0.3]]) for m in (-2.0, 2.0, 4.0)]
    rows = L._kind_rows(prob, fit.point.results)
    groups = list(prob.ds.groups().values())
    gid = np.empty(len(prob.ds.specimens), int)
    for g, idx in enumerate(groups):
        gid[idx] = g
    cl = {"kinds": ["post_peak"], "n_specimens": len(gid), "df": [1, len(gid) - len(groups)], "_gid": gid}
    res = twins.twin_test(prob, fit, m2, th0, scan, ["post_peak"], lambda a: L._within(prob, cl, a), L.n_eff(prob))
    named = (res["delta_bic"] < -6 and res["F_p"] < 1e-3 and res["wald_z"] >= L.WALD_Z
             and res["condition_level"]["p"] < L.SIGNATURE_ALPHA)
    return named, res, fit


@pytest.fixture(scope="module")
def start():
    from dem2d.params import load_params

    return load_params()


def test_twin_profile_names_planted_friction_and_not_null(start):
    """Eight planted draws and eight null draws (each its own data jitter, scatter and lucky base). Measured on
    seeds 1-12: the planted friction named in 10, a null in 1 (its data's mean post-peak jitter +8.5 %, which a
    global post-peak factor absorbs) — why the ladder does not run the twin test by default. Asserted: most
    planted draws named, at most one null."""
    planted = [math.log(0.7), math.log(1.3), math.log(2.5)]
    null = [math.log(0.7), math.log(1.3), 0.0]
    hits, false = [], []
    for seed in range(1, 9):
        named, res, _ = _test(_dataset(planted, start, seed), seed)
        hits.append(named)
        if named:
            assert 0.45 < res["theta"][2] < 1.3  # planted ln 2.5 = 0.92: the scan values 0.6 or 1.2
        false.append(_test(_dataset(null, start, seed), seed)[0])
    assert sum(hits) >= 4, hits
    assert sum(false) <= 1, false


def test_twin_thetas_centre_and_profile_z():
    m = SimpleNamespace(names=["stiffness", "strength", "friction"],
                        bounds=lambda: (np.full(3, -5.0), np.full(3, 5.0)))
    th = np.array([0.1, -0.2, 0.5])
    tw = twins.twin_thetas(m, th)
    assert np.allclose(np.mean(tw, axis=0), th)  # the twins' mean is the centre
    assert {tuple(np.round(t[:2] - th[:2], 12)) for t in tw} == {(a * twins.TWIN_STEP, b * twins.TWIN_STEP)
                                                                 for a, b in twins.TWIN_SIGNS}
    # the profile z: sqrt((RSS at the null - min RSS) / sigma^2) at the best point
    v = np.array([0.0, 0.5, 1.0, 1.5])
    z, vh, se = twins.profile_z(v, np.array([20.0, 14.0, 11.0, 13.0]), 0.0, 1.0)
    assert z == pytest.approx(3.0) and vh == 1.0 and se == pytest.approx(1.0 / 3.0)
    assert twins.profile_z(v, np.array([10.0, 11.0, 12.0, 13.0]), 0.0, 1.0)[0] == 0.0  # the null is best

