"""diagnose.dem: calibrate the DEM on engine-made ITT curves; the null set names nothing (#12).

The sets and fixtures: tests/diagnose/_dem_sets.py; the planted-effect diagnosis and the second planted
calibration: test_dem_planted.py (a module of its own, so pytest-xdist runs it beside this one).

Specimens are small lattice discs (dem2d.fixture, 22 mm of 0.5 mm disks, ~380 disks) with RAP at five
contents, two replicates each; "measured" curves are made by the engine with planted factors and 2 % of
specimen-to-specimen load scatter. Runs go through one LocalCluster of two workers and one run cache for the
whole module (the null set's calibration is the diagnosis' base: its runs are reused from the cache).
Every calibration starts from sheng2020, the ladder's start (here the null set's: planted stiffness 0.6,
strength 1.4, ten specimens).
"""
from __future__ import annotations

import csv
import json
import math
import os

import numpy as np
import pytest

from asphalt_dem import cli
from asphalt_dem.errors import InputError

from _dem_sets import PLANT, RAP_LEVELS, _check_recovery, _make, items, null_set, runner, spec_dir, start  # noqa: F401  (fixtures)


def test_calibration_recovers_planted_factors(null_set, spec_dir, start, runner, tmp_path):
    """From sheng2020 (the ladder's own start: these runs are the null diagnosis' base, taken from the cache)."""
    import shutil

    from diagnose.dem import calibrate

    cal = calibrate(null_set, spec_dir, params=start, runner=runner)
    j = cal.to_json()
    zs = _check_recovery(j, PLANT, start)
    print(f"recovery z (SE units): {zs}; factors {j['factors']} +- {j['stderr']}; runs {runner.stats['runs']}")
    # the runs used the diagnosis' quasi-static scaling, reported with each run
    from diagnose.dem.protocol import STEPS_MIN

    assert {r["scaling"]["steps_per_1pct_diameter_travel"] for r in cal.fit.point.results} == {STEPS_MIN}  # 22 mm: the floor
    # a rerun is free: every run comes from the cache, and the answer is the same — also with the specimens in
    # another folder (the cache is keyed by content: specimen hash, resolved parameters, settings; not by path)
    moved = tmp_path / "moved-specimens"
    shutil.copytree(spec_dir, moved)
    before = dict(runner.stats)
    for d in (spec_dir, moved):
        again = calibrate(null_set, d, params=start, runner=runner).to_json()
        assert runner.stats["runs"] == before["runs"], d
        assert again["factors"] == j["factors"]


def test_diagnose_null_set_names_nothing(null_set, spec_dir, start, runner):
    from diagnose.dem import diagnose_dem

    d = diagnose_dem(null_set, spec_dir, params=start, runner=runner, max_steps=1)
    j = d.to_json()
    assert set(j) >= {"start_model", "noise", "steps", "missing", "final_model", "final_error"}
    assert j["steps"][0]["model"] == "stiffness+strength"
    assert j["missing"] == [], j["verdict"]
    assert "No effect" in j["verdict"]


def test_refused_runs_are_points_with_their_reason(items, start, runner):
    from diagnose.dem.protocol import specimen_hash
    from diagnose.dem.runner import Job

    sid, spec, _ = items[0]
    st = {"test": "itt", "scale": 1.0, "diameter_lab_mm": 22.0, "thickness_mm": 50.0, "rate_lab_mm_min": 50.0,
          "rate_dem_mm_min": 50.0, "stop_fraction": 0.6, "max_travel_fraction": 0.01, "itt_options": {"dt": 1.0}}
    r = runner.run([Job(spec, specimen_hash(spec), start, st)])[0]
    assert r["status"] == "refused" and "critical" in r["reason"]


# ------------------------------------------------------------------------------------------------ bad input
def _rows(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def _write(path, rows):
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)


def _cli_refuses(tmp_path, capsys, curves, spec_dir, *extra, expect=()):
    out = tmp_path / "out.json"
    rc = cli.main(["calibrate", str(curves), "--specimens", str(spec_dir), "--json", str(out), "--quiet", *extra])
    err = capsys.readouterr().err.strip()
    assert rc == 2, err
    assert len(err.splitlines()) == 1, err
    for s in expect:
        assert s in err, (s, err)
    assert not out.exists()
    return err


@pytest.fixture()
def curves(tmp_path, items):
    """A small hand-made curve file for the refusals (no runs happen before they are refused)."""
    rows = []
    for sid, _, cd in items:
        for d, f in ((0.0, 0.0), (0.05, 2.0), (0.1, 3.5), (0.12, 3.0)):
            rows.append({"test": "itt", "specimen": sid, "rap_pct": cd["rap_pct"], "displacement_mm": d, "load_kN": f})
    p = tmp_path / "curves.csv"
    _write(p, rows)
    return p, rows


def test_refuses_a_specimen_without_its_npz(tmp_path, capsys, curves, spec_dir):
    p, rows = curves
    rows[0]["specimen"] = rows[1]["specimen"] = rows[2]["specimen"] = rows[3]["specimen"] = "ghost"
    _write(p, rows)
    _cli_refuses(tmp_path, capsys, p, spec_dir, expect=(str(p), "ghost", "column specimen", "fix:"))


def test_refuses_displacements_that_go_backwards(tmp_path, capsys, curves, spec_dir):
    p, rows = curves
    rows[2]["displacement_mm"] = 0.01
    _write(p, rows)
    _cli_refuses(tmp_path, capsys, p, spec_dir, expect=(str(p), rows[0]["specimen"], "row 4, column displacement_mm",
                                                        "backwards", "fix:"))


def test_refuses_a_load_column_in_newtons(tmp_path, capsys, curves, spec_dir):
    p, rows = curves
    for r in rows:
        r["load_kN"] = float(r["load_kN"]) * 1000.0
    _write(p, rows)
    _cli_refuses(tmp_path, capsys, p, spec_dir, expect=(str(p), rows[0]["specimen"], "column load_kN", "in N",
                                                        "divide the loads by 1000"))


def test_refuses_an_effect_whose_condition_does_not_vary(tmp_path, capsys, curves, spec_dir):
    p, rows = curves
    for r in rows:
        r["rap_pct"] = 25.0
    _write(p, rows)
    _cli_refuses(tmp_path, capsys, p, spec_dir, "--fit", "stiffness,strength,mortar:rap_pct",
                 expect=(str(p), "rap_pct", "does not vary", "fix:"))


def test_refuses_unknown_effect(tmp_path, capsys, curves, spec_dir):
    p, _ = curves
    _cli_refuses(tmp_path, capsys, p, spec_dir, "--fit", "stiffness,glue", expect=("glue", "known"))


# ------------------------------------------------------------------------------------------------ protocol
def test_run_key_is_content_only(items, start):
    """The cache key: specimen content + resolved parameters + settings; the specimen's path (``source``) is
    not in it, the quasi-static scaling (a setting) is."""
    from diagnose.dem.cache import run_key
    from diagnose.dem.protocol import ITT, MeasuredSpecimen, specimen_hash

    sid, spec, cd = items[0]
    ms = MeasuredSpecimen(sid, np.array([0, 0.05, 0.08]), np.array([0, 1.0, 0.7]), cd, {}, "x", [2, 3, 4], spec,
                          "/a/r0-0.npz", specimen_hash(spec))
    st = ITT().settings(ms)
    k = run_key(ms.spec_hash, start, st)
    assert run_key(ms.spec_hash, start, {**st, "source": "/elsewhere/r0-0.npz"}) == k
    assert run_key(ms.spec_hash, start, {**st, "itt_options": {"steps_to_reference": 10000}}) != k
    assert run_key(specimen_hash(items[1][1]), start, st) != k
    # a law's own meaning version enters only the keys of runs that use it (cache.LAW_VERSIONS)
    import copy

    from diagnose.dem import cache

    br = copy.deepcopy(start)
    br["classes"]["mortar"]["softening"] = "bridging"
    kb = run_key(ms.spec_hash, br, st)
    old = cache.LAW_VERSIONS["bridging"]
    try:
        cache.LAW_VERSIONS["bridging"] = old + "-next"
        assert run_key(ms.spec_hash, br, st) != kb  # a bridging run is keyed anew when its law changes
        assert run_key(ms.spec_hash, start, st) == k  # every other run keeps its key
    finally:
        cache.LAW_VERSIONS["bridging"] = old


def test_post_peak_displacements_closed_form():
    from diagnose.dem.protocol import post_peak_displacements

    d = np.array([0.0, 1.0, 2.0, 4.0])
    f = np.array([0.0, 10.0, 6.0, 2.0])
    # after the peak at d = 1 the load falls linearly 10 -> 6 over 1 mm, then 6 -> 2 over 2 mm
    got = post_peak_displacements(d, f, [0.85, 0.6, 0.4, 0.1])
    assert got == pytest.approx([1.375, 2.0, 3.0, 4.0])


def test_rise_displacements_closed_form():
    from diagnose.dem.protocol import rise_displacements

    d = np.array([0.0, 1.0, 2.0, 3.0, 4.0, 5.0])
    f = np.array([0.0, 4.0, 8.0, 5.0, 9.0, 10.0])  # a first crack at d = 2 (8 -> 5), then on to the peak
    # first crossings, linear between points: 2 kN at 0.5 mm, 6 kN at 1.5 mm, 8.5 kN after the drop at
    # 3.875 mm; 12 kN above the peak: the secant 5 mm × 12 / 10
    assert rise_displacements(d, f, [2.0, 6.0, 8.5, 12.0]) == pytest.approx([0.5, 1.5, 3.875, 6.0])


def test_pre_peak_residual_is_the_compliance_error_and_ignores_a_first_crack():
    """A simulated curve that is the measured one stretched in displacement by s (a mortar s× softer) reads
    pre_peak = 100 (s − 1) at every rise level, whatever a drop before the peak does to the loads at fixed
    displacements; the same curve with a first crack moved before the peak reads 0 at every level below it."""
    from diagnose.dem.protocol import ITT, MeasuredSpecimen, RISE_FRACTIONS

    d = np.linspace(0.0, 1.0, 21)

    def curve(crack_mm):  # 10 kN/mm to the 6 kN peak at 0.6 mm, 1.5 kN lost from a first crack on, then a fall
        f = np.where(d <= 0.6 + 1e-9, 10 * d, np.maximum(6.0 - 30 * (d - 0.6), 0.0))
        return f - np.where((d > crack_mm) & (d < 0.59), 1.5, 0.0)

    f = curve(0.47)
    ms = MeasuredSpecimen("a", d, f, {}, {}, "x", [])
    s = 1.25
    res = {"displacement_mm": d * s, "load_kN": f, "peak_load_kN": float(f.max()),
           "displacement_at_peak_mm": float(d[np.argmax(f)] * s)}
    parts = ITT().residual_parts(ms, res)
    assert len(parts["pre_peak"]) == len(RISE_FRACTIONS)
    assert parts["pre_peak"] == pytest.approx(100 * (s - 1), rel=1e-9)
    # the first crack moved from 0.47 to 0.52 mm: the loads at 0.5 mm differ by 1.5 kN (25 % of the peak) …
    f2 = curve(0.52)
    res2 = {"displacement_mm": d, "load_kN": f2, "peak_load_kN": float(f2.max()),
            "displacement_at_peak_mm": float(d[np.argmax(f2)])}
    assert np.max(np.abs(f2 - f)) / f.max() > 0.2
    # … the rise to 20 … 70 % of the 6 kN peak (1.2 … 4.2 kN: reached by 0.42 mm, before either crack) does not
    assert ITT().residual_parts(ms, res2)["pre_peak"] == pytest.approx(0.0, abs=1e-9)


def test_sparse_curves_have_no_pre_peak_component():
    from diagnose.dem.protocol import ITT, MeasuredSpecimen

    d = np.array([0.0, 2.0, 2.6, 3.0, 3.4])
    f = np.array([0.0, 10.0, 8.5, 7.5, 6.5])
    ms = MeasuredSpecimen("a", d, f, {}, {}, "x", [])
    res = {"displacement_mm": np.linspace(0, 4, 41), "load_kN": 10 * np.sin(np.linspace(0, 4, 41) / 4 * 2.2),
           "peak_load_kN": 10.0, "displacement_at_peak_mm": 2.86}
    assert ITT().residual_parts(ms, res)["pre_peak"].size == 0


def test_itt_noise_from_replicates_of_known_scatter():
    """Replicates that are one curve times factors (1 + e): the peak scatter is the factors' and the curve
    scatter (% of peak) is the factors' too; a singleton group contributes nothing."""
    from diagnose.dem.protocol import Dataset, MeasuredSpecimen, itt_noise

    d = np.linspace(0, 1, 11)
    base = np.sin(np.pi * d / 1.2) + 0.01
    specs = []
    for k, e in enumerate((-0.03, 0.0, 0.03)):
        specs.append(MeasuredSpecimen(f"a{k}", d, base * (1 + e), {"c": 1.0}, {}, "x", []))
    specs.append(MeasuredSpecimen("b0", d, base * 2, {"c": 2.0}, {}, "x", []))
    nz = itt_noise(Dataset("itt", specs, ["c"]))
    assert nz.available and nz.n_groups == 1 and nz.n_specimens == 3
    # each replicate against the others' mean, scaled by sqrt((n-1)/n): |e_k - mean(others)| sqrt(2/3)
    dev = [abs(-0.03 - 0.015), abs(0.0), abs(0.03 + 0.015)]
    want = 100 * np.mean([dv / (1 + e) for dv, e in zip(dev, (-0.03, 0.0, 0.03))]) * math.sqrt(2 / 3)
    assert nz.peak_load_pct == pytest.approx(want, rel=1e-9)
    assert nz.displacement_at_peak_pct == pytest.approx(0.0, abs=1e-9)


def test_lab_to_dem_similarity_settings(items):
    from diagnose.dem.protocol import ITT, MeasuredSpecimen, specimen_hash

    sid, spec, _ = items[0]
    ms = MeasuredSpecimen(sid, np.array([0, 3.0, 4.5]), np.array([0, 20.0, 17.0]), {},
                          {"diameter_mm": 150.0, "thickness_mm": 62.0, "rate_mm_min": 50.0}, "x", [2, 3, 4], spec,
                          "", specimen_hash(spec))
    st = ITT().settings(ms)
    assert st["scale"] == pytest.approx(150.0 / 22.0)  # lab / DEM diameter
    assert st["rate_dem_mm_min"] == pytest.approx(50.0 * 22.0 / 150.0)  # the lab's strain rate
    assert st["thickness_mm"] == 62.0
    assert st["stop_fraction"] == pytest.approx(0.85 - 0.05)
    assert st["max_travel_fraction"] == pytest.approx(max(1.15 * 4.5, 6.0) / 150.0)
    # the quasi-static scaling is a setting (part of the cache key): max(20000, 350 x disks across the diameter)
    from dem2d.fixture import make_disc_specimen
    from diagnose.dem.protocol import steps_to_reference

    assert st["itt_options"]["steps_to_reference"] == 20000  # 22 disks across: the floor
    assert steps_to_reference(make_disc_specimen(80.0, 0.5, grain_mm=(2.0, 6.0))) == 350 * 80
    assert ITT({"steps_to_reference": 5000}).settings(ms)["itt_options"]["steps_to_reference"] == 5000  # a user's wins


def test_diagnose_dem_cli_refuses_before_any_run(tmp_path, capsys, curves, spec_dir):
    p, rows = curves
    for r in rows[:4]:
        r["specimen"] = "ghost"
    _write(p, rows)
    out = tmp_path / "d.json"
    rc = cli.main(["diagnose", str(p), "--dem", "itt", "--specimens", str(spec_dir), "--json", str(out), "--quiet"])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and len(err.splitlines()) == 1 and "ghost" in err and str(p) in err
    assert not out.exists()
    # the rheology diagnose refuses the DEM's options without --dem (and keeps its own path)
    rc = cli.main(["diagnose", str(p), "--model", "burgers", "--specimens", str(spec_dir), "--json", str(out)])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and "--specimens" in err and "--dem" in err


def test_softening_effect_null_is_the_snap_back_minimum(items, start):
    """softening at its null gives every mortar-bearing class G_f at the kernel's snap-back minimum (the brittle
    bond), a ratio r gives r times it; the kernel accepts the set (no snap-back refusal)."""
    from dem2d.itt import IttRun
    from dem2d.params import CLASS_ID, min_fracture_energy_J_m2
    from diagnose.dem.fitting import bond_info
    from diagnose.dem.protocol import Dataset, MeasuredSpecimen, specimen_hash

    sid, spec, cd = items[-1]
    ms = MeasuredSpecimen(sid, np.array([0, 1.0]), np.array([0, 1.0]), cd, {}, "x", [2, 3], spec, "", specimen_hash(spec))
    ds = Dataset("itt", [ms], ["rap_pct"])
    from diagnose.dem.fitting import Model

    m = Model(["stiffness", "strength", "softening"], ds)
    st = {"thickness_mm": 50.0, "itt_options": {}}
    bond = bond_info(ms, start, st)
    for ratio in (1.0, 3.0):
        p = m.resolved(start, np.array([math.log(0.6), math.log(1.4), math.log(ratio)]), {**cd, "_bond": bond})
        for c in ("mortar", "agg_mortar", "rap_mortar"):
            gmin, _ = min_fracture_energy_J_m2(p, c, bond["r_bond_m"][CLASS_ID[c]], bond["thickness_m"], bond["rap_pct"])
            assert p["classes"][c]["softening"] == "bilinear"
            assert p["classes"][c]["fracture_energy_J_m2"] == pytest.approx(ratio * gmin, rel=1e-6)
        IttRun(spec, p, rate_mm_min=50.0, threads=1)  # builds the class table: refuses G below the minimum


def test_diagnosis_that_names_softening_writes_its_final_params(items, start):
    """A diagnosis whose final model holds softening resolves its final parameter set on the first specimen's bond
    radii (as calibrate does) instead of failing in to_json for want of them (measured: the planted softening set
    of bench/diagnose_dem_hidden.py named softening, then raised in final_params)."""
    from types import SimpleNamespace

    from diagnose.dem.fitting import Model, Problem
    from diagnose.dem.ladder import DemDiagnosis
    from diagnose.dem.protocol import Dataset, MeasuredSpecimen, specimen_hash

    sid, spec, cd = items[-1]
    ms = MeasuredSpecimen(sid, np.array([0, 1.0]), np.array([0, 1.0]), cd,
                          {"diameter_mm": 22.0, "thickness_mm": 50.0, "rate_mm_min": 50.0}, "x", [2, 3], spec, "",
                          specimen_hash(spec))
    prob = Problem(Dataset("itt", [ms], ["rap_pct"]), start, runner=None)
    m = Model(["stiffness", "strength", "softening"], prob.ds)
    fit = SimpleNamespace(model=m, theta=np.array([0.0, 0.0, math.log(4.0)]))
    p = DemDiagnosis(prob, [SimpleNamespace(fit=fit)]).final_params()
    assert p["classes"]["mortar"]["softening"] == "bilinear" and p["classes"]["mortar"]["fracture_energy_J_m2"] > 0
    assert sid in p["provenance"]


def test_condition_level_test_is_the_one_way_anova_of_the_named_kind():
    """Six specimens in three conditions, one residual kind named: with the current model's column a constant
    and the effect's column the condition value, F is the lack-of-fit reduction of the condition trend over the
    within-condition scatter, on (1, S - G): the textbook regression-with-replicates F, by hand. A kind the
    effect does not name (pre_peak, here pure noise of any size) does not enter."""
    from types import SimpleNamespace

    from scipy import stats

    from diagnose.dem.ladder import condition_level

    x = np.array([0.0, 0.0, 20.0, 20.0, 40.0, 40.0])
    e = np.array([0.3, -0.3, -0.2, 0.2, 0.1, -0.1])
    peak = 0.1 * x + e  # per specimen: one peak row; two pre-peak rows of large noise
    pre = np.array([[5.0, -7.0], [9.0, 2.0], [-8.0, 3.0], [1.0, 6.0], [-4.0, -9.0], [7.0, 8.0]])
    spec, comp, r0, jc, jx = [], [], [], [], []
    for s in range(6):
        for v in pre[s]:
            spec.append(s), comp.append("pre_peak"), r0.append(v), jc.append(1.0), jx.append(0.0)
        spec.append(s), comp.append("peak_load"), r0.append(peak[s]), jc.append(1.0), jx.append(x[s])
    rows = (np.array(spec), np.array(comp, dtype=object))
    groups = {0: [0, 1], 1: [2, 3], 2: [4, 5]}
    prob = SimpleNamespace(test=SimpleNamespace(components=("pre_peak", "peak_load")),
                           ds=SimpleNamespace(groups=lambda: groups, specimens=list(range(6))),
                           noise=SimpleNamespace(jitter={}), scales={"pre_peak": 1.0, "peak_load": 1.0})
    got = condition_level(prob, rows, np.array(r0), np.array(jc)[:, None], [np.array(jx)], ("peak_load",))
    s2 = float(np.sum(e ** 2)) / 3  # within-condition scatter (group means of e are 0)
    rss_cur = float(np.sum((peak - peak.mean()) ** 2))
    lr = stats.linregress(x, peak)
    rss_new = float(np.sum((peak - lr.intercept - lr.slope * x) ** 2))
    F = (rss_cur - rss_new) / s2
    assert got["df"] == [1, 3]
    assert got["F"] == pytest.approx(F, rel=1e-9)
    assert got["p"] == pytest.approx(stats.f.sf(F, 1, 3), rel=1e-9)
    # without replicate degrees of freedom there is no condition-level test
    prob.ds = SimpleNamespace(groups=lambda: {k: [k] for k in range(6)}, specimens=list(range(6)))
    assert condition_level(prob, rows, np.array(r0), np.array(jc)[:, None], [np.array(jx)], ("peak_load",)) is None
