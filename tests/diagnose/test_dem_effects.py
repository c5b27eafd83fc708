"""The DEM effect library's parameter-set algebra (no DEM runs): every effect at its null value leaves the start's
parameter set as it is (the ladder's score columns difference a run at null + step against the current fit's
runs, which never applied the effect), and each factor acts on the quantity that is in force."""
from __future__ import annotations

import math

import numpy as np
import pytest

from diagnose.dem import effects as E
from diagnose.dem.fitting import Model
from diagnose.dem.protocol import Dataset, MeasuredSpecimen, specimen_hash


@pytest.fixture(scope="module")
def dataset():
    from dem2d.fixture import make_disc_specimen

    sp = [make_disc_specimen(8.0, 0.5, rap_pct=r, seed=5 + k, grain_mm=(1.0, 1.5), thickness_mm=50)
          for k, r in enumerate((0.0, 20.0, 40.0))]
    ms = [MeasuredSpecimen(f"s{k}", np.zeros(2), np.ones(2), {"rap_pct": r, "ageing_h": a}, {}, "", [], s, "",
                           specimen_hash(s))
          for k, (s, r, a) in enumerate(zip(sp, (0.0, 20.0, 40.0), (0.0, 10.0, 40.0)))]
    return Dataset("itt", ms, ["ageing_h", "rap_pct"])


def _tokens(dataset):
    toks, _ = E.candidates(["stiffness", "strength"], dataset)
    return [t for t in toks if not getattr(E.make(t, dataset), "late", False)]


@pytest.mark.parametrize("preset", ["sheng2020", "project2026"])
def test_every_effect_at_its_null_is_the_start(dataset, preset):
    from dem2d.params import load_params

    start = load_params(preset)
    toks = _tokens(dataset)
    assert {"friction", "interface:rap", "interface:aggregate", "mortar:ageing_h", "strength:rap_pct"} <= set(toks)
    for t in toks:
        m = Model(["stiffness", "strength", t], dataset)
        for ms in dataset.specimens:
            assert m.resolved(start, m.null(), ms.conditions) == start, (preset, t, ms.specimen)


@pytest.mark.parametrize("preset", ["sheng2020", "project2026"])
@pytest.mark.parametrize("rap", [0.0, 15.0, 40.0])
def test_friction_factor_multiplies_the_friction_in_force(dataset, preset, rap):
    """sheng2020 gives friction as a RAP table (no class friction), project2026 per class: either way the
    kernel's friction column of every class is the start's × the factor."""
    from dem2d.params import CLASSES, build_table, load_params

    start = load_params(preset)
    m = Model(["friction"], dataset)
    used = [c for c in CLASSES if c in start["classes"]]
    r = np.full(len(CLASSES), 2.5e-4)

    def mu(p):
        return build_table(p, used, 1e-7, 0.05, r, rap_pct=rap)[0][:, 12]

    f = 2.0
    base = mu(start)
    got = mu(m.resolved(start, np.array([math.log(f)]), {}))
    assert np.all(base[[CLASSES.index(c) for c in used]] > 0)
    np.testing.assert_allclose(got, np.minimum(base * f, 5.0))
