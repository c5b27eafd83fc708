"""The engine-made ITT sets of the DEM diagnose tests (test_dem.py, test_dem_planted.py): small lattice discs
(dem2d.fixture, 22 mm of 0.5 mm disks, ~380 disks) with RAP at five contents, two replicates each; "measured"
curves made by the engine with planted factors and 2 % of specimen-to-specimen load scatter. Each test module
that imports these fixtures gets its own LocalCluster of two workers and its own run cache (module scope), so
the two modules can run on two pytest-xdist workers side by side.
"""
from __future__ import annotations

import math
import os

import pytest

PLANT = {"stiffness": math.log(0.6), "strength": math.log(1.4)}
# five RAP contents, 0 % among them: interface:rap acts only where RAP-mortar bonds exist, strength:rap_pct moves
# every content along exp(c x) - the condition means tell them apart only with more conditions than the base
# and the effect have parameters, and the condition-level test needs replicate degrees of freedom (S - G = 5)
RAP_LEVELS = (0.0, 10.0, 20.0, 30.0, 40.0)


@pytest.fixture(scope="module")
def runner(tmp_path_factory):
    from diagnose.dem import Runner

    # ASPHALT_DEM_TEST_CACHE: a run cache kept across sessions, for reruns while developing (runs are keyed by
    # specimen, parameters, settings and the cache VERSION, and reused only by the code that made them:
    # diagnose.dem.cache.code_version); by default a fresh one per session
    r = Runner(cache=os.environ.get("ASPHALT_DEM_TEST_CACHE") or tmp_path_factory.mktemp("dem-cache"), n_workers=2,
               progress=False)
    yield r
    r.close()


@pytest.fixture(scope="module")
def items():
    from dem2d.fixture import make_disc_specimen

    out = []
    for rap in RAP_LEVELS:
        for k in range(2):
            out.append((f"r{rap:g}-{k}", make_disc_specimen(22.0, 0.5, rap_pct=rap, seed=100 + int(rap) + k,
                                                           grain_mm=(1.5, 3.5), thickness_mm=50), {"rap_pct": rap}))
    return out


@pytest.fixture(scope="module")
def start():
    from dem2d.params import load_params

    return load_params()  # sheng2020 (Sheng et al. Tables 4-5): the ladder tests' start


@pytest.fixture(scope="module")
def spec_dir(items, tmp_path_factory):
    from asphalt_dem.specimen_io import save_specimen

    d = tmp_path_factory.mktemp("specimens")
    for sid, spec, _ in items:
        save_specimen(d / f"{sid}.npz", spec)
    return d


def _make(items, start, runner, path, tokens=("stiffness", "strength"), extra=None, seed=1):
    from diagnose.dem import make_itt_set

    vals = dict(PLANT, **(extra or {}))
    return make_itt_set(items, start, runner, tokens=list(tokens), values=vals, scatter=0.02, seed=seed, path=path)


@pytest.fixture(scope="module")
def null_set(items, start, runner, tmp_path_factory):
    p = tmp_path_factory.mktemp("null") / "curves.csv"
    _make(items, start, runner, p)
    return p


#: recovery tolerance, in the fit's reported standard errors (ln units): the calibration's uncertainty covers the
#: truth at its stated level (bench/calibration_coverage.py: RMS z 0.85, |z| <= 2 in 96 % of 24 planted fits on
#: these specimens), so a planted factor is more than 3 SE off in ~0.3 % of sets: a failure is a broken calibration
Z_TOL = 3.0


def _check_recovery(j, plant, start):
    """Each planted factor within Z_TOL reported standard errors of the fitted one (z in ln units, where the
    covariance is computed), the uncertainty informative (< 20 %), the correlation reported; returns {name: z}."""
    assert set(j) >= {"params", "factors", "stderr", "error", "specimens", "correlation", "uncertainty"}
    zs = {}
    for name, planted in plant.items():
        f, sd = j["factors"][name], j["stderr_fitted_units"][name]
        zs[name] = (math.log(f) - planted) / sd
        assert abs(zs[name]) <= Z_TOL, (name, f, sd, math.exp(planted), zs[name])
        # informative: the factor known within 25 % (bench/calibration_coverage.py measured SE_ln 0.04-0.24 on
        # stiffness, 0.02-0.12 on strength; the jitter floor of one engine-made curve per specimen sets it)
        assert sd < 0.25, (name, f, sd)
        # the public SE is the delta-method image of the fitted one
        assert j["stderr"][name] == pytest.approx(f * sd, rel=1e-9)
    assert j["uncertainty"]["method"] == "response surface"
    c = j["correlation"]["matrix"]
    assert abs(c[0][1]) <= 1.0 and c[0][1] == pytest.approx(c[1][0])
    # the fitted set is a valid --params file with the factors in it
    from dem2d.params import validate

    validate(j["params"], None)
    assert j["params"]["classes"]["mortar"]["Kmn"] == pytest.approx(start["classes"]["mortar"]["Kmn"] * j["factors"]["stiffness"])
    assert j["params"]["classes"]["agg_agg"]["tensile_strength_Pa"] == pytest.approx(
        start["classes"]["agg_agg"]["tensile_strength_Pa"] * j["factors"]["strength"])
    return zs


