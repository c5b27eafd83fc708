"""diagnose.dem: a measured specimen as a stack of N DEM sections through its thickness (#12).

A 2D section is one slice of the specimen's thickness; one section has one fracture path. A stacked specimen runs
each of its sections (one Job, one cache entry each) and its result is their combination under one plate travel
(dem2d.idealct.parallel_slices: the mean load per section). Small lattice discs (dem2d.fixture, 14 and 18 mm of
0.5 mm disks, ~150 and ~250 disks); one LocalCluster of two workers and one run cache for the module.
"""
from __future__ import annotations

import math
import os

import numpy as np
import pytest

from asphalt_dem import cli
from asphalt_dem.errors import InputError

from _dem_sets import _check_recovery, runner, start  # noqa: F401  (fixtures: this module's own cluster and cache)

PLANT = {"stiffness": math.log(0.6), "strength": math.log(1.4)}


@pytest.fixture(scope="module")
def secs():
    """Three small sections of one mix (different seeds: different fracture paths)."""
    from dem2d.fixture import make_disc_specimen

    return [make_disc_specimen(14.0, 0.5, seed=300 + k, grain_mm=(1.5, 3.0), thickness_mm=50) for k in range(3)]


@pytest.fixture(scope="module")
def curve_file(secs, start, runner, tmp_path_factory):
    """Engine-made curves (dense) of two specimens on sections 0 and 1: the 'measured' file of the stack tests."""
    from diagnose.dem import make_itt_set

    p = tmp_path_factory.mktemp("curves") / "curves.csv"
    make_itt_set([("a", secs[0], {}), ("b", secs[1], {})], start, runner, scatter=0.0, path=p,
                 max_travel_fraction=0.03)
    return p


def _problem(curve_file, specimens, start, runner):
    from diagnose.dem import read_itt_curves
    from diagnose.dem.fitting import Problem

    ds = read_itt_curves(curve_file, specimens=specimens)
    return Problem(ds, start, runner)


def test_a_stack_of_one_section_is_the_single_run(curve_file, secs, start, runner, tmp_path):
    """[A] and A: the same jobs (cache keys), the same result and residuals to the bit; the same through
    --specimens DIR/SPECIMEN/ (a folder with one .npz) and DIR/SPECIMEN.npz."""
    from asphalt_dem.specimen_io import save_specimen
    from diagnose.dem import read_itt_curves
    from diagnose.dem.fitting import Problem

    single = _problem(curve_file, {"a": secs[0], "b": secs[1]}, start, runner)
    one = _problem(curve_file, {"a": [secs[0]], "b": [secs[1]]}, start, runner)
    m = single.model(["stiffness", "strength", "softening"])  # softening: resolved on the section's bond radii
    th = np.array([math.log(0.8), math.log(1.2), math.log(3.0)])
    assert [j.key for j in one.jobs(m, th)] == [j.key for j in single.jobs(m, th)]
    from diagnose.dem.protocol import specimen_hash

    # a stack of one is no stack: the specimen's own content hash, no section list
    assert [ms.spec_hash for ms in one.ds.specimens] == [specimen_hash(secs[0]), specimen_hash(secs[1])]
    assert all(ms.n_sections == 1 and ms.specs == [] for ms in one.ds.specimens)
    p1, p0 = one.evaluate(m, [th])[0], single.evaluate(m, [th])[0]
    assert p1.ok and np.array_equal(p1.r, p0.r)
    assert p1.results == p0.results
    # the folder form
    flat, folders = tmp_path / "flat", tmp_path / "folders"
    for sid, sp in (("a", secs[0]), ("b", secs[1])):
        save_specimen(flat / f"{sid}.npz", sp)
        save_specimen(folders / sid / "section-1.npz", sp)
    pf = Problem(read_itt_curves(curve_file, folders), start, runner)
    pn = Problem(read_itt_curves(curve_file, flat), start, runner)
    assert [ms.n_sections for ms in pf.ds.specimens] == [1, 1]
    assert [j.key for j in pf.jobs(m, th)] == [j.key for j in pn.jobs(m, th)] == [j.key for j in single.jobs(m, th)]


def test_a_stack_is_parallel_slices_of_its_section_runs(curve_file, secs, start, runner):
    """A two-section specimen: two Jobs (each section its own hash and bond radii, run to stop/2 of its own peak);
    its result is parallel_slices of the two section runs, peak and displacement at peak read off that curve."""
    from dem2d.idealct import parallel_slices
    from diagnose.dem.protocol import specimen_hash

    pr = _problem(curve_file, {"a": [secs[0], secs[1]], "b": secs[1]}, start, runner)
    ms = pr.ds.specimens[0]
    assert ms.n_sections == 2 and ms.spec is secs[0]
    assert ms.spec_hashes == [specimen_hash(secs[0]), specimen_hash(secs[1])]
    m = pr.model(["stiffness", "strength", "softening"])
    th = np.array([math.log(0.8), math.log(1.2), math.log(3.0)])
    jobs = pr.jobs(m, th)
    assert len(jobs) == 3 and [j.spec_hash for j in jobs] == [*ms.spec_hashes, pr.ds.specimens[1].spec_hash]
    single_stop = pr.settings[0]["stop_fraction"]
    assert [j.settings["stop_fraction"] for j in jobs[:2]] == [round(single_stop / 2, 4)] * 2
    assert jobs[2].settings["stop_fraction"] == pr.settings[1]["stop_fraction"]
    # each section's G_f is resolved on its own bond radii (softening_ratio x that section's snap-back minimum):
    # the parameters a single-section specimen on that section gets
    for k in (0, 1):
        alone = _problem(curve_file, {"a": secs[k], "b": secs[1]}, start, runner).jobs(m, th)[0]
        assert jobs[k].params == alone.params
    pt = pr.evaluate(m, [th])[0]
    assert pt.ok
    raw = runner.run(jobs[:2])  # the section runs, from the cache
    d, f = parallel_slices([(r["displacement_mm"], r["load_kN"]) for r in raw], fill="hold")
    got = pt.results[0]
    np.testing.assert_array_equal(got["displacement_mm"], d)
    np.testing.assert_array_equal(got["load_kN"], f)
    i = int(np.argmax(f))
    assert got["peak_load_kN"] == f[i] and got["displacement_at_peak_mm"] == d[i]
    assert got["peak_load_kN"] <= np.mean([r["peak_load_kN"] for r in raw]) + 1e-12
    assert got["stack"]["n"] == 2 and got["stack"]["fill"] == "hold"
    # the residuals are the ITT's on the combined curve
    own = pr.test.residuals(ms, got, pr.scales)
    np.testing.assert_array_equal(pt.r[:own.size], own)
    # the inputs JSON's quasi-static rule names each section's own steps, as each section's run used them
    from diagnose.dem.protocol import scaling_rule, steps_to_reference

    per = scaling_rule(pr.ds)["steps_per_1pct_diameter_travel"]
    assert per["a"] == [steps_to_reference(secs[0]), steps_to_reference(secs[1])]
    assert per["b"] == steps_to_reference(secs[1])
    assert [j.settings["itt_options"]["steps_to_reference"] for j in jobs[:2]] == per["a"]


def test_stack_results_closed_form_and_refusal():
    """Two triangles out of step: the mean load at each travel; a refused section refuses the specimen, naming it."""
    from diagnose.dem.protocol import stack_hold_flags, stack_results

    a = {"status": "ok", "displacement_mm": [0.0, 1.0, 2.0], "load_kN": [0.0, 4.0, 2.0], "stop_reason": "x"}
    b = {"status": "ok", "displacement_mm": [0.0, 2.0, 3.0], "load_kN": [0.0, 6.0, 1.0], "stop_reason": "y"}
    r = stack_results([a, b])
    np.testing.assert_allclose(r["displacement_mm"], [0, 1, 2, 3])
    np.testing.assert_allclose(r["load_kN"], [0, (4 + 3) / 2, (2 + 6) / 2, (2 + 1) / 2])  # a's last load (2) held
    assert r["peak_load_kN"] == 4.0 and r["displacement_at_peak_mm"] == 2.0
    assert stack_results([a]) is a
    assert r["stack"]["held_from_mm"] == 2.0  # a ended at 2 mm while b went on to 3
    # the review's case: A peaks at 10 kN at 1 mm and stops at 2.9 kN, B peaks at 12 kN at 3 mm. The hold puts the
    # stack's peak on A's held load (7.45 kN at 3 mm); the zero fill at A's own peak (7.0 kN at 1 mm)
    A = {"status": "ok", "displacement_mm": [0.0, 1.0, 2.0], "load_kN": [0.0, 10.0, 2.9]}
    B = {"status": "ok", "displacement_mm": [0.0, 3.0, 4.0], "load_kN": [0.0, 12.0, 4.0]}
    s = stack_results([A, B])
    assert s["peak_load_kN"] == pytest.approx(7.45) and s["displacement_at_peak_mm"] == 3.0
    assert s["stack"]["zero_fill"] == {"peak_load_kN": pytest.approx(7.0), "displacement_at_peak_mm": 1.0}
    assert s["stack"]["held_from_mm"] == 2.0
    assert s["stack"]["hold_minus_zero_max_pct"] == pytest.approx(100 * 1.45 / 7.45)
    assert stack_hold_flags(s, last_measured_mm=1.5) == {"peak": True, "last_point": False}
    assert stack_hold_flags(s, last_measured_mm=2.5)["last_point"] is True
    same = stack_results([B, B])  # no early end: nothing held, the two fills agree
    assert same["stack"]["held_from_mm"] is None and same["stack"]["hold_minus_zero_max_pct"] == 0.0
    assert stack_hold_flags(same, 3.5) == {} and stack_hold_flags(B, 3.5) == {}
    bad = stack_results([a, {"status": "refused", "reason": "blow-up: overlap 0.5"}])
    assert bad["status"] == "refused" and "section 2 of 2" in bad["reason"] and "overlap" in bad["reason"]


def test_the_cache_reuses_section_runs(curve_file, secs, start, runner):
    """Each section run is its own cache entry: a rerun of a stack is free, and so is the same stack with its
    sections in another order (the combination is order-free: the same curve)."""
    p1 = _problem(curve_file, {"a": [secs[0], secs[1]], "b": [secs[1], secs[2]]}, start, runner)
    m = p1.model(["stiffness", "strength"])
    th = np.array([math.log(0.9), math.log(1.1)])
    def asked():  # runs asked for: run now or read from the cache (ASPHALT_DEM_TEST_CACHE may hold them already)
        return runner.stats["runs"] + runner.stats["cache_hits"]

    n0, a0 = runner.stats["runs"], asked()
    r1 = p1.evaluate(m, [th])[0]
    assert asked() - a0 == 4  # two sections per specimen (b's section 1 runs to b's measured travel)
    assert r1.ok
    n1, h1 = runner.stats["runs"], runner.stats["cache_hits"]
    p2 = _problem(curve_file, {"a": [secs[1], secs[0]], "b": [secs[2], secs[1]]}, start, runner)
    r2 = p2.evaluate(m, [th])[0]
    assert runner.stats["runs"] == n1 and runner.stats["cache_hits"] - h1 == 4  # nothing new: 4 from the cache
    assert n1 - n0 <= 4
    for x, y in zip(r1.results, r2.results):
        np.testing.assert_allclose(x["load_kN"], y["load_kN"], rtol=0, atol=1e-12)
        assert x["peak_load_kN"] == pytest.approx(y["peak_load_kN"], abs=1e-12)


def test_calibration_on_two_section_stacks_recovers_planted_factors(start, runner):
    """Curves made by the engine on three specimens, each a stack of two 18 mm sections (planted stiffness 0.6,
    strength 1.4, 2 % scatter), calibrated from sheng2020 on the same stacks: each factor within 3 reported SE."""
    from dem2d.fixture import make_disc_specimen
    from diagnose.dem import calibrate, make_itt_set, read_itt_curves

    sec = [make_disc_specimen(18.0, 0.5, seed=200 + k, grain_mm=(1.5, 3.5), thickness_mm=50) for k in range(6)]
    items = [(f"s{k}", [sec[2 * k], sec[2 * k + 1]], {}) for k in range(3)]
    import tempfile

    with tempfile.TemporaryDirectory() as td:
        path = os.path.join(td, "curves.csv")
        make_itt_set(items, start, runner, tokens=["stiffness", "strength"], values=PLANT, scatter=0.02, seed=1,
                     path=path)
        ds = read_itt_curves(path, specimens={sid: sp for sid, sp, _ in items})
        assert [ms.n_sections for ms in ds.specimens] == [2, 2, 2]
        cal = calibrate(None, dataset=ds, params=start, runner=runner)
    j = cal.to_json()
    zs = _check_recovery(j, PLANT, start)
    print(f"stack recovery z: {zs}; factors {j['factors']} +- {j['stderr']}")
    assert len(j["section_settings"]) == 3 and all(len(s) == 2 for s in j["section_settings"])


# ------------------------------------------------------------------------------------------------ bad input
def test_refuses_a_folder_without_sections_and_mixed_diameters(curve_file, secs, tmp_path):
    from asphalt_dem.specimen_io import save_specimen
    from dem2d.fixture import make_disc_specimen
    from diagnose.dem import read_itt_curves

    d = tmp_path / "specs"
    save_specimen(d / "b.npz", secs[1])
    (d / "a").mkdir()
    with pytest.raises(InputError) as e:
        read_itt_curves(curve_file, d)
    assert "holds no section .npz" in str(e.value) and str(d / "a") in str(e.value) and "fix" in str(e.value)
    save_specimen(d / "a" / "s1.npz", secs[0])
    save_specimen(d / "a" / "s2.npz", make_disc_specimen(16.0, 0.5, seed=9, grain_mm=(1.5, 3.0), thickness_mm=50))
    with pytest.raises(InputError) as e:
        read_itt_curves(curve_file, d)
    msg = str(e.value)
    assert "differ in diameter" in msg and "diameter_mm" in msg and "s2.npz" in msg
    # sections of one diameter but two thicknesses, where the curves give no thickness_mm: which one runs?
    import copy

    thin = copy.copy(secs[2])
    thin.thickness_mm = 25.0
    save_specimen(d / "a" / "s2.npz", thin)
    read_itt_curves(curve_file, d)  # the curves' thickness_mm column sets every section's: no question
    import csv

    with open(curve_file, newline="") as fh:
        rows = list(csv.DictReader(fh))
    nothk = tmp_path / "no_thickness.csv"
    with open(nothk, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=[k for k in rows[0] if k != "thickness_mm"], extrasaction="ignore")
        w.writeheader()
        w.writerows(rows)
    with pytest.raises(InputError) as e:
        read_itt_curves(nothk, d)
    msg = str(e.value)
    assert "differ in thickness" in msg and "thickness_mm" in msg and "s2.npz" in msg and "25" in msg
    # both forms for one specimen
    save_specimen(d / "a" / "s2.npz", secs[2])
    save_specimen(d / "a.npz", secs[0])
    with pytest.raises(InputError) as e:
        read_itt_curves(curve_file, d)
    assert "both" in str(e.value)
    (d / "a.npz").unlink()
    ds = read_itt_curves(curve_file, d)
    ms = ds.specimens[0]
    assert ms.n_sections == 2 and [os.path.basename(p) for p in ms.spec_paths] == ["s1.npz", "s2.npz"]


def test_cli_refuses_an_empty_section_folder_in_one_line(curve_file, secs, tmp_path, capsys):
    from asphalt_dem.specimen_io import save_specimen

    d = tmp_path / "specs"
    save_specimen(d / "b.npz", secs[1])
    (d / "a").mkdir()
    out = tmp_path / "out.json"
    rc = cli.main(["calibrate", str(curve_file), "--specimens", str(d), "--json", str(out), "--quiet"])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and len(err.splitlines()) == 1 and "holds no section .npz" in err, err
    assert not out.exists()
    rc = cli.main(["calibrate", str(curve_file), "--specimens", str(d), "--synth-slices", "2", "--json", str(out),
                   "--quiet"])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and "--synth-slices" in err and "--synth-gradation" in err, err


def test_synth_slices_plan_seeds_and_stacks(tmp_path):
    """--synth-slices M: n stacks of M sections per condition, seeds seed + n·M·g + M·k + j (M = 1: the old rule)."""
    from diagnose.dem.protocol import Dataset, MeasuredSpecimen
    from diagnose.dem.synthetic import GradationSections

    g = tmp_path / "grad.csv"
    g.write_text("sieve_mm,pct\n19,100\n12.5,95\n9.5,85\n4.75,60\n2.36,40\n1.18,28\n0.6,20\n0.3,12\n0.15,8\n0.075,5\n")

    def ds():
        sp = [MeasuredSpecimen(f"x{k}", np.zeros(2), np.ones(2), {"rap_pct": float(10 * (k // 3))}, {}, "", [])
              for k in range(6)]
        return Dataset("itt", sp, ["rap_pct"])

    plan1, a1 = GradationSections(f"{g}:pct", tmp_path, n=2, seed=5).plan(ds())
    assert [p[1] for p in plan1] == [[5, 6], [7, 8]]
    assert a1 == {"x0": "sec-c1-s5", "x1": "sec-c1-s6", "x2": "sec-c1-s5", "x3": "sec-c2-s7", "x4": "sec-c2-s8",
                  "x5": "sec-c2-s7"}
    gs = GradationSections(f"{g}:pct", tmp_path, n=2, seed=5, slices=3)
    plan3, a3 = gs.plan(ds())
    assert [p[1] for p in plan3] == [[5, 6, 7, 8, 9, 10], [11, 12, 13, 14, 15, 16]]
    assert a3["x0"] == ["sec-c1-s5", "sec-c1-s6", "sec-c1-s7"] and a3["x1"] == ["sec-c1-s8", "sec-c1-s9", "sec-c1-s10"]
    assert a3["x2"] == a3["x0"] and a3["x5"] == ["sec-c2-s11", "sec-c2-s12", "sec-c2-s13"]
    assert gs.to_json()["slices_per_specimen"] == 3
    with pytest.raises(InputError) as e:
        GradationSections(f"{g}:pct", tmp_path, slices=0)
    assert "--synth-slices" in str(e.value)
