"""The presets hold the papers' numbers: Sheng et al. (2020) Tables 4-5 and the RAP lists of its Sect. 3.2,
down to the class table the kernel reads; old parameter files load as before; bad numbers name the field."""
import copy
import json

import numpy as np
import pytest

from asphalt_dem.cli import main
from asphalt_dem.errors import InputError
from dem2d import params as prm
from dem2d.engine import System
from dem2d.fixture import make_disc_specimen

# as printed (TABLES.md; paper 002 Tables 4-5, Sect. 3.2), typed here independently of dem2d/params.py
TABLE4 = {"density": 2650.0, "k_particle": 2.0e9, "k_contact": 1.0e9}
TABLE5 = {"Kmn": 70.0, "Cmn": 6.0, "Kms": 25.0, "Cms": 2.0, "Kkn": 4.0, "Ckn": 0.5, "Kks": 1.5, "Cks": 0.1}
RAP = (0, 10, 20, 40)
MU = (0.5, 0.3, 0.1, 0.1)
BOND = (4.0, 1.0, 0.5, 1.0)


def test_sheng2020_holds_tables_4_and_5():
    d = prm.load_params("sheng2020")
    cl = d["classes"]
    # Table 4: the contact of two particle springs in series is the printed contact stiffness
    assert 1 / (2 / TABLE4["k_particle"]) == pytest.approx(TABLE4["k_contact"], rel=1e-15)
    for c in ("agg_same", "rap_same", "agg_agg", "agg_rap", "rap_rap"):
        assert cl[c]["law"] == "linear" and cl[c]["kn"] == cl[c]["ks"] == TABLE4["k_contact"], c
    assert d["density_kg_m3"]["aggregate"] == d["density_kg_m3"]["rap"] == TABLE4["density"]
    # Table 5 (x1e9, rows 1-4 Maxwell, 5-8 Kelvin) in the mortar; aggregate-mortar = particle spring + Burgers
    for c, law in (("mortar", "burgers"), ("agg_mortar", "spring+burgers"), ("rap_mortar", "spring+burgers")):
        assert cl[c]["law"] == law
        for k, v in TABLE5.items():
            assert cl[c][k] == pytest.approx(v * 1e9, rel=1e-15), (c, k)
        if law == "spring+burgers":
            assert cl[c]["Kn"] == cl[c]["Ks"] == TABLE4["k_particle"]
    # Sect. 3.2: friction and bond stiffness by RAP content, "respectively"; no per-class friction
    assert {float(k): v for k, v in d["friction_by_rap_pct"].items()} == dict(zip(map(float, RAP), MU))
    assert {float(k): v for k, v in d["bond_stiffness_by_rap_pct"].items()} == dict(zip(map(float, RAP), BOND))
    assert not any("friction" in c for c in cl.values())
    assert "PROJECT'S CHOICES" in d["provenance"] and "4 %" in d["provenance"]


@pytest.mark.parametrize("rap,mu,bond", list(zip(RAP, MU, BOND)))
def test_kernel_table_carries_the_rap_numbers(rap, mu, bond):
    """End to end: the class table of a System at each RAP content has the paper's friction at every contact
    and the mortar stiffnesses x bond/bond(0 %) (Tables 4-5 read as the 0 % specimen), viscosities as printed."""
    sp = make_disc_specimen(12.0, 0.5, rap_pct=20, seed=1, grain_mm=(1.0, 2.5))
    s = System(sp, prm.load_params("sheng2020"), rap_pct=rap, threads=1)
    t = s.thickness
    used = [prm.CLASS_ID[c] for c in s.used]
    assert np.all(s.P[used, 12] == mu)
    f = bond / BOND[0]
    assert s.rap_stiffness_factor == pytest.approx(f)
    i = prm.CLASS_ID["mortar"]
    assert s.P[i, 10] == pytest.approx(TABLE5["Kmn"] * 1e9 * t * f, rel=1e-12)  # instantaneous normal
    assert s.P[i, 11] == pytest.approx(TABLE5["Kms"] * 1e9 * t * f, rel=1e-12)
    Km, Cm, Kk, Ck = s.elems[i, 0:4]
    assert (Km, Kk) == pytest.approx((TABLE5["Kmn"] * 1e9 * t * f, TABLE5["Kkn"] * 1e9 * t * f), rel=1e-12)
    assert (Cm, Ck) == pytest.approx((TABLE5["Cmn"] * 1e9 * t, TABLE5["Ckn"] * 1e9 * t), rel=1e-12)  # time_scale 1
    j = prm.CLASS_ID["agg_mortar"]  # particle spring in series with the Maxwell spring, both x f
    kp, km = TABLE4["k_particle"] * t * f, TABLE5["Kmn"] * 1e9 * t * f
    assert s.P[j, 10] == pytest.approx(kp * km / (kp + km), rel=1e-12)
    k = prm.CLASS_ID["agg_same"]  # aggregates keep Table 4 at every RAP content
    assert s.P[k, 10] == pytest.approx(TABLE4["k_contact"] * t, rel=1e-12)


def test_rap_tables_interpolate_between_the_listed_contents():
    d = prm.load_params("sheng2020")
    assert prm.rap_friction(d, 15.0) == pytest.approx(0.2)
    assert prm.rap_factor(d, 30.0) == pytest.approx(0.75 / 4)
    assert prm.rap_friction(d, 60.0) == 0.1 and prm.rap_factor(d, 60.0) == 0.25  # constant beyond


def test_a_class_of_its_own_friction_wins_over_the_rap_table(tmp_path):
    f = tmp_path / "p.json"
    f.write_text(json.dumps({"base": "sheng2020", "classes": {"mortar": {"friction": 0.7}}}))
    sp = make_disc_specimen(12.0, 0.5, rap_pct=20, seed=1, grain_mm=(1.0, 2.5))
    s = System(sp, prm.load_params(path=f), rap_pct=10, threads=1)
    assert s.P[prm.CLASS_ID["mortar"], 12] == 0.7 and s.P[prm.CLASS_ID["agg_mortar"], 12] == 0.3


def test_a_full_classes_file_loads_as_before(tmp_path):
    """A dem2d parameter JSON with a full "classes" object and no "base" (the old format) loads unchanged:
    per-class friction, the old factor table, nothing from any preset merged in."""
    old = copy.deepcopy(prm.PRESETS["project2026"])
    for k in ("name", "reference", "provenance", "units"):
        old.pop(k)
    f = tmp_path / "mine.json"
    f.write_text(json.dumps(old))
    d = prm.load_params(path=f)
    assert d == {**old, "name": "mine"}
    sp = make_disc_specimen(12.0, 0.5, rap_pct=20, seed=1, grain_mm=(1.0, 2.5))
    s = System(sp, d, rap_pct=10, threads=1)
    assert s.rap_stiffness_factor == pytest.approx(1.08)
    for c in s.used:
        assert s.P[prm.CLASS_ID[c], 12] == old["classes"][c]["friction"]


@pytest.mark.parametrize("patch,field", [
    ({"friction_by_rap_pct": {"ten": 0.3}}, "friction_by_rap_pct.ten"),
    ({"friction_by_rap_pct": {"120": 0.3}}, "friction_by_rap_pct.120"),
    ({"friction_by_rap_pct": {"10": -0.3}}, "friction_by_rap_pct.10"),
    ({"bond_stiffness_by_rap_pct": {"20": 0.0}}, "bond_stiffness_by_rap_pct.20"),
    ({"bond_stiffness_reference": -4}, "bond_stiffness_reference"),
    ({"rap_factor_classes": ["mortar", "bitumen"]}, "rap_factor_classes"),
    ({"classes": {"mortar": {"Kmn": -7e10}}}, "classes.mortar.Kmn"),
    ({"classes": {"agg_mortar": {"Kn": 0}}}, "classes.agg_mortar.Kn"),
    ({"base": "sheng2021"}, "base"),
])
def test_params_file_out_of_bounds_names_the_field(patch, field, tmp_path, capsys):
    f = tmp_path / "bad.json"
    f.write_text(json.dumps({"base": "sheng2020", **patch}))
    with pytest.raises(InputError) as e:
        prm.load_params(path=f)
    assert f"[{field}]" in str(e.value) and str(f) in str(e.value) and "fix" in str(e.value)
    spec = tmp_path / "s.npz"
    from asphalt_dem.specimen_io import save_specimen

    save_specimen(spec, make_disc_specimen(12.0, 0.5, seed=1, grain_mm=(1.0, 2.5)))
    assert main(["itt", str(spec), "--out", str(tmp_path / "o"), "--params", str(f), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert f"[{field}]" in err and len(err.strip().splitlines()) == 1


def test_summary_params_with_an_unbreakable_bond_reload(tmp_path):
    """summary.json is strict JSON; an infinite strength (allowed: a bond that never breaks) is written as
    "inf" and the summary's params load back as the same parameter set."""
    from dem2d.itt import run_itt

    f = tmp_path / "p.json"
    f.write_text('{"base": "project2026", "classes": {"agg_same": {"tensile_strength_Pa": 1e400}}}')
    p = prm.load_params(path=f)
    assert p["classes"]["agg_same"]["tensile_strength_Pa"] == float("inf")
    run_itt(make_disc_specimen(12.0, 0.5, seed=1, grain_mm=(1.0, 2.5)), tmp_path / "o", params_path=f,
            progress=False, pictures=False, max_steps=300)
    summ = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert summ["params"]["classes"]["agg_same"]["tensile_strength_Pa"] == "inf"
    (tmp_path / "again.json").write_text(json.dumps(summ["params"]))
    assert prm.load_params(path=tmp_path / "again.json") == p
