"""The ``bridging`` effect's parameter-set algebra (no DEM runs): its null (ψ = 0) is exactly the model without it,
on the brittle base and on a softened one; at ψ > 0 every mortar-bearing class bridges from the first branch the
set already had (softening's G_f, or the snap-back minimum where brittle) to the tail's end, in whatever order
the tokens come; the kernel's class table accepts it; it is a candidate beside softening."""
from __future__ import annotations

import math

import numpy as np
import pytest

from diagnose.dem import effects as E
from diagnose.dem.effects import bridging as B
from diagnose.dem.fitting import Model, bond_info
from diagnose.dem.protocol import Dataset, MeasuredSpecimen, specimen_hash

MORTAR = ("mortar", "agg_mortar", "rap_mortar")


@pytest.fixture(scope="module")
def case():
    from dem2d.fixture import make_disc_specimen
    from dem2d.params import load_params

    sp = make_disc_specimen(8.0, 0.5, rap_pct=20.0, seed=5, grain_mm=(1.0, 1.5), thickness_mm=50)
    ms = MeasuredSpecimen("s0", np.zeros(2), np.ones(2), {"rap_pct": 20.0}, {}, "", [], sp, "", specimen_hash(sp))
    start = load_params("sheng2020")
    bond = bond_info(ms, start, {"thickness_mm": 50.0, "itt_options": {}})
    return Dataset("itt", [ms], ["rap_pct"]), start, {"rap_pct": 20.0, "_bond": bond}


@pytest.mark.parametrize("soft", [None, 1.0, 40.0])
def test_null_is_the_model_without_it(case, soft):
    ds, start, cond = case
    base = ["stiffness", "strength"] + (["softening"] if soft else [])
    th = [math.log(1.3), math.log(0.7)] + ([math.log(soft)] if soft else [])
    without = Model(base, ds).resolved(start, np.array(th), cond)
    with_ = Model(base + ["bridging"], ds).resolved(start, np.array(th + [0.0]), cond)
    assert with_ == without


@pytest.mark.parametrize("order", ["softening first", "bridging first"])
def test_bridged_classes_keep_the_first_branch_and_end_at_the_tail(case, order, monkeypatch):
    """The tail's end is set below some classes' softened first branch (δc = 2 G_f / strength at 20 G_min): those
    are clamped to their δc (no tail), the others end at w_tail — whichever token comes first."""
    from dem2d.engine import System
    from dem2d.contacts import softening as soft
    from dem2d.params import CLASS_ID, min_fracture_energy_J_m2

    ds, start, cond = case
    ref = Model(["stiffness", "strength", "softening"], ds).resolved(start, np.array([0.0, 0.0, math.log(20.0)]), cond)
    dcs = {c: 2 * ref["classes"][c]["fracture_energy_J_m2"] / ref["classes"][c]["tensile_strength_Pa"] for c in MORTAR}
    w = 0.5 * (min(dcs.values()) + max(dcs.values()))
    assert min(dcs.values()) < w < max(dcs.values())
    monkeypatch.setattr(B, "TAIL_OPENING_M", w)
    toks = ["stiffness", "strength", "softening", "bridging"]
    th = [0.0, 0.0, math.log(20.0), 0.25]
    if order == "bridging first":
        toks = ["bridging", "stiffness", "strength", "softening"]
        th = [0.25, 0.0, 0.0, math.log(20.0)]
    p = Model(toks, ds).resolved(start, np.array(th), cond)
    bond = cond["_bond"]
    for c in MORTAR:
        cl = p["classes"][c]
        assert cl["softening"] == "bridging" and cl["bridging_force_ratio"] == 0.25
        assert cl["fracture_energy_J_m2"] == ref["classes"][c]["fracture_energy_J_m2"]  # softening's first branch
        assert cl["bridging_opening_m"] == (w if dcs[c] < w else pytest.approx(dcs[c], rel=1e-8))
        gmin, _ = min_fracture_energy_J_m2(p, c, bond["r_bond_m"][CLASS_ID[c]], bond["thickness_m"], bond["rap_pct"])
        assert cl["fracture_energy_J_m2"] == pytest.approx(20.0 * gmin, rel=1e-6)
    for c in set(p["classes"]) - set(MORTAR):
        assert p["classes"][c] == ref["classes"][c]
    s = System(ds.specimens[0].spec, p, threads=1, check_dt=False)  # the kernel's table accepts it
    used = [c for c in MORTAR if s.P[CLASS_ID[c], 13] > 0]  # the classes this specimen has (column C_TN)
    assert len(used) >= 2
    for c in used:
        row = s.P[CLASS_ID[c]]
        assert row[soft.C_SHAPE] == 3 and row[soft.C_PSI] == 0.25 and row[soft.C_XEND] > 1.0


def test_on_the_brittle_base_the_first_branch_is_the_snap_back_minimum_and_the_start_may_give_the_tail(case):
    import copy

    from dem2d.params import CLASS_ID, min_fracture_energy_J_m2

    ds, start, cond = case
    st = copy.deepcopy(start)
    st["classes"]["mortar"].update(softening="bridging", bridging_force_ratio=0.0, bridging_opening_m=1.5e-3,
                                   fracture_energy_J_m2=2 * min_fracture_energy_J_m2(
                                       st, "mortar", cond["_bond"]["r_bond_m"][CLASS_ID["mortar"]], 0.05, 20.0)[0])
    p = Model(["stiffness", "strength", "bridging"], ds).resolved(start, np.array([0.0, 0.0, 0.4]), cond)
    bond = cond["_bond"]
    for c in MORTAR:
        gmin, _ = min_fracture_energy_J_m2(p, c, bond["r_bond_m"][CLASS_ID[c]], bond["thickness_m"], bond["rap_pct"])
        assert p["classes"][c]["fracture_energy_J_m2"] == pytest.approx(gmin, rel=1e-6)
    q = Model(["stiffness", "strength", "bridging"], ds).resolved(st, np.array([0.0, 0.0, 0.4]), cond)
    assert {q["classes"][c]["bridging_opening_m"] for c in MORTAR} == {1.5e-3}


def test_bridging_is_a_candidate_beside_softening_when_asked_for(case):
    """Opt-in: not offered by default (it took friction's refit slot on the hidden bench), and said so in the
    skipped list; with include it is a candidate beside softening and after it."""
    ds, _, _ = case
    toks, skipped = E.candidates(["stiffness", "strength"], ds)
    assert "bridging" not in toks and "softening" in toks
    assert any(s["effect"] == "bridging" and "--include bridging" in s["reason"] for s in skipped)
    toks, skipped = E.candidates(["stiffness", "strength"], ds, include=("bridging",))
    assert {"softening", "bridging"} <= set(toks) and not any(s["effect"] == "bridging" for s in skipped)
    toks, _ = E.candidates(["stiffness", "strength", "softening"], ds, include=("bridging",))
    assert "bridging" in toks
    eff = E.make("bridging", ds)
    assert eff.kinds == ("post_peak",) and [p.null for p in eff.params] == [0.0]
