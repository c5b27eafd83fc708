"""asphalt-dem calibrate / diagnose --dem itt at their edges (#12): DEM specimens synthesised from a gradation
(``--synth-gradation``), bad input refused in one line before anything is written, the one ITT curve reader
(a text ``point`` column) and the one plate-speed rule.

The round trip runs on tiny sections (20 mm of 0.5 mm disks, ~310 disks) of a tiny gradation: the "measured"
curves are made by the engine on the very sections the CLI synthesises (same gradation and seeds), with planted
stiffness and strength factors, 2 % specimen scatter, and brought to a 30 mm lab specimen by similarity
(displacement and load × 1.5, plate speed × 1.5), so the calibration must undo the similarity to recover them.
"""
from __future__ import annotations

import csv
import hashlib
import json
import math
from pathlib import Path

import numpy as np
import pytest

from asphalt_dem import cli
from asphalt_dem.errors import InputError

GRADATION = """sieve_mm,fine_pct_passing,other_pct_passing
9.5,100,100
4.75,90,95
2.36,55,60
1.18,35,40
0.6,22,25
0.3,14,15
0.075,5,6
"""
PLANT = {"stiffness": 0.6, "strength": 1.4}
L = 1.5  # lab diameter / section diameter
SYNTH = ["--synth-n", "2", "--synth-size-mm", "20", "--synth-seed", "5", "--synth-disk-mm", "0.5"]


def _write(path, rows):
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    return path


def _rows(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


@pytest.fixture(scope="module")
def gradation(tmp_path_factory):
    p = tmp_path_factory.mktemp("grad") / "gradation.csv"
    p.write_text(GRADATION)
    return p


@pytest.fixture(scope="module")
def synth_set(tmp_path_factory, gradation):
    """Curves made by the engine on the sections the CLI will synthesise (2 RAP contents × 3 specimens, 2
    sections per condition: the third specimen of each condition shares the first's section)."""
    from dem2d.params import load_params
    from diagnose.dem import Runner, make_itt_set
    from diagnose.dem.protocol import read_itt_curves
    from diagnose.dem.synthetic import GradationSections, write_itt_csv

    d = tmp_path_factory.mktemp("synth")
    shape = _write(d / "shape.csv", [{"specimen": f"c{rap:g}-{k}", "rap_pct": rap, "displacement_mm": x, "load_kN": 1.0}
                                     for rap in (0.0, 20.0) for k in range(3) for x in (0.0, 0.1)])
    secs = GradationSections(f"{gradation}:fine_pct_passing", d / "sections", n=2, size_mm=20, seed=5, disk_mm=0.5)
    ds = read_itt_curves(shape, sections=secs)
    items = [(ms.specimen, ms.spec, ms.conditions) for ms in ds.specimens]
    with Runner(cache=d / "cache", n_workers=2, progress=False) as r:
        rows, _ = make_itt_set(items, load_params("project2026"), r, tokens=["stiffness", "strength"],
                               values={k: math.log(v) for k, v in PLANT.items()}, scatter=0.02, seed=3)
    for row in rows:
        row["displacement_mm"] *= L
        row["load_kN"] *= L
        row["diameter_mm"] = 20.0 * L
        row["rate_mm_min"] *= L
    write_itt_csv(d / "curves.csv", rows)
    start = d / "start.json"
    start.write_text(json.dumps(load_params("project2026")))
    return d, d / "curves.csv", start, {f["name"]: f for f in secs.files}


def test_calibrate_and_diagnose_on_sections_from_a_gradation(synth_set, gradation, capsys):
    d, curves, start, planted_secs = synth_set
    mtimes = {n: (d / "sections" / f"{n}.npz").stat().st_mtime_ns for n in planted_secs}
    out = d / "cal.json"
    rc = cli.main(["calibrate", str(curves), "--synth-gradation", f"{gradation}:fine_pct_passing", *SYNTH,
                   "--params", str(start), "--json", str(out), "--cache", str(d / "cache"), "--workers", "2", "--quiet"])
    assert rc == 0, capsys.readouterr().err
    j = json.loads(out.read_text())
    s = j["inputs"]["synth_sections"]
    assert s["gradation"] == f"{gradation}:fine_pct_passing" and s["n_per_condition"] == 2 and s["size_mm"] == 20
    # seeds: first seed + n × condition index (conditions sorted) + k; round-robin within each condition
    assert [(f["name"], f["seed"], f["condition"]["rap_pct"]) for f in s["sections"]] == [
        ("sec-c1-s5", 5, 0.0), ("sec-c1-s6", 6, 0.0), ("sec-c2-s7", 7, 20.0), ("sec-c2-s8", 8, 20.0)]
    assert s["assignment"] == {"c0-0": "sec-c1-s5", "c0-1": "sec-c1-s6", "c0-2": "sec-c1-s5",
                               "c20-0": "sec-c2-s7", "c20-1": "sec-c2-s8", "c20-2": "sec-c2-s7"}
    for f in s["sections"]:
        assert f["sha256"] == hashlib.sha256(Path(f["path"]).read_bytes()).hexdigest()
        assert (f["by_phase"]["rap"] > 0) == (f["rap_pct"] > 0)  # the rap_pct condition sets the section's RAP
    # the same sections were reused, not drawn again
    assert {n: (d / "sections" / f"{n}.npz").stat().st_mtime_ns for n in planted_secs} == mtimes
    assert "152.4" in s["representation"] and "D_lab / D_section" in s["representation"]
    # the planted factors come back through the similarity (L = 1.5) on the sections the CLI made: at the runs'
    # resolution (docs/diagnose_dem.md: a fit lands where the runs' jitter tilts the residual; measured here
    # 0.625 +- 0.018 and 1.410 +- 0.032), far inside the 50 % a wrong similarity scale would put them off
    for k, v in PLANT.items():
        assert abs(j["factors"][k] - v) < max(3 * j["stderr"][k], 0.05 * v), (k, j["factors"][k], j["stderr"][k])
    assert j["inputs"]["rate_mm_min"]["by_specimen"]["c0-0"] == {"rate_mm_min": 75.0, "from": "column rate_mm_min"}
    assert all(st["scale"] == pytest.approx(L) and st["rate_dem_mm_min"] == pytest.approx(50.0) for st in j["settings"])

    # diagnose on the same cache: the base starts from the calibration's own runs (the matched start and the
    # jitter probe come from the cache; its Levenberg–Marquardt steps are its own)
    out2 = d / "diag.json"
    rc = cli.main(["diagnose", str(curves), "--dem", "itt", "--synth-gradation", f"{gradation}:fine_pct_passing",
                   *SYNTH, "--params", str(start), "--json", str(out2), "--cache", str(d / "cache"), "--workers", "2",
                   "--max-steps", "0", "--no-backward-check", "--polish", "never", "--include", "bridging", "--quiet"])
    msg = capsys.readouterr().out
    assert rc == 0
    j2 = json.loads(out2.read_text())
    assert j2["ladder_options"] == {"refit_top": 3, "max_steps": 0, "exclude": [], "include": ["bridging"],
                                    "backward_check": False,
                                    "polish": "never"}
    for k in ("start_model", "noise", "steps", "missing", "final_model", "final_error"):
        assert k in j2
    n_start = len(j["start_trail"]) * len(s["assignment"])  # the matched start: one run per specimen per step
    assert j2["runs"]["cache_hits"] >= n_start, (j2["runs"], n_start)
    assert j2["runs"]["runs"] < j["runs"]["runs"], (j2["runs"], j["runs"])
    assert j2["inputs"]["synth_sections"]["assignment"] == s["assignment"]
    # both JSONs say which code made their runs (diagnose.dem.cache.code_version) and that none came from other code
    from diagnose.dem.cache import code_version

    for jj in (j, j2):
        assert jj["code_version"]["fingerprint"] == code_version("itt") and jj["code_version"]["cache_code"] == "check"
        assert jj["code_version"]["cache_hits_other_code"] == 0 and jj["code_version"]["runs_other_worker_code"] == 0


# ------------------------------------------------------------------------------------------------ refusals
def _refused(argv, capsys, *expect, absent=()):
    rc = cli.main(argv)
    err = capsys.readouterr().err.strip()
    assert rc == 2, err
    assert len(err.splitlines()) == 1, err
    for s in expect:
        assert s in err, (s, err)
    for p in absent:
        assert not p.exists(), p
    return err


@pytest.fixture()
def small_curves(tmp_path):
    rows = [{"test": "itt", "specimen": f"s{rap:g}-{k}", "rap_pct": rap, "displacement_mm": x, "load_kN": f}
            for rap in (0.0, 20.0) for k in range(2) for x, f in ((0.0, 0.0), (0.2, 3.0), (0.3, 2.0))]
    return _write(tmp_path / "curves.csv", rows), rows


@pytest.mark.parametrize("command", ["calibrate", "diagnose"])
def test_refuses_specimens_and_synth_gradation_together(tmp_path, capsys, small_curves, gradation, command):
    p, _ = small_curves
    out = tmp_path / "out.json"
    dem = ["--dem", "itt"] if command == "diagnose" else []
    _refused([command, str(p), *dem, "--specimens", str(tmp_path), "--synth-gradation", f"{gradation}:fine_pct_passing",
              "--json", str(out), "--quiet"], capsys, "--synth-gradation", "--specimens", "not both",
             absent=(out, tmp_path / "sections"))


@pytest.mark.parametrize("command", ["calibrate", "diagnose"])
def test_refuses_a_gradation_file_without_the_column(tmp_path, capsys, small_curves, gradation, command):
    p, _ = small_curves
    out = tmp_path / "out.json"
    dem = ["--dem", "itt"] if command == "diagnose" else []
    _refused([command, str(p), *dem, "--synth-gradation", f"{gradation}:lane9_pct_passing", "--json", str(out),
              "--quiet"], capsys, str(gradation), "lane9_pct_passing", "fine_pct_passing", "fix:",
             absent=(out, tmp_path / "sections"))
    # a file of two mixtures without a column: which one?
    _refused([command, str(p), *dem, "--synth-gradation", str(gradation), "--json", str(out), "--quiet"], capsys,
             str(gradation), "which one", f"{gradation}:fine_pct_passing", absent=(out, tmp_path / "sections"))


def test_refuses_loads_in_newtons_before_any_section_is_written(tmp_path, capsys, small_curves, gradation):
    p, rows = small_curves
    for r in rows:
        r["load_kN"] = float(r["load_kN"]) * 1000
    _write(p, rows)
    out = tmp_path / "out.json"
    _refused(["calibrate", str(p), "--synth-gradation", f"{gradation}:fine_pct_passing", "--json", str(out), "--quiet"],
             capsys, str(p), "s0-0", "column load_kN", "in N", "divide the loads by 1000",
             absent=(out, tmp_path / "sections"))


def test_refuses_a_constant_condition_an_effect_needs_before_any_section(tmp_path, capsys, small_curves, gradation):
    p, rows = small_curves
    for r in rows:
        r["rap_pct"] = 25.0
    _write(p, rows)
    out = tmp_path / "out.json"
    _refused(["calibrate", str(p), "--synth-gradation", f"{gradation}:fine_pct_passing", "--fit",
              "stiffness,strength,mortar:rap_pct", "--json", str(out), "--quiet"], capsys,
             str(p), "s0-0", "s20-1", "column rap_pct", "does not vary", "rap_pct = 25", "fix:",
             absent=(out, tmp_path / "sections"))
    _refused(["calibrate", str(p), "--synth-gradation", f"{gradation}:fine_pct_passing", "--fit",
              "stiffness,strength,strength:ageing_h", "--json", str(out), "--quiet"], capsys,
             str(p), "column ageing_h", "add a column ageing_h", absent=(out, tmp_path / "sections"))


def test_refuses_synth_options_without_a_gradation_and_bad_counts(tmp_path, capsys, small_curves, gradation):
    p, _ = small_curves
    out = tmp_path / "out.json"
    _refused(["calibrate", str(p), "--specimens", str(tmp_path), "--synth-n", "2", "--json", str(out), "--quiet"],
             capsys, "--synth-n", "--synth-gradation", absent=(out,))
    _refused(["calibrate", str(p), "--synth-gradation", f"{gradation}:fine_pct_passing", "--synth-n", "0",
              "--json", str(out), "--quiet"], capsys, "--synth-n", absent=(out, tmp_path / "sections"))
    _refused(["calibrate", str(p), "--synth-gradation", f"{gradation}:fine_pct_passing", "--synth-size-mm", "2",
              "--json", str(out), "--quiet"], capsys, "--synth-size-mm", absent=(out, tmp_path / "sections"))
    # the rheology diagnose refuses the DEM's options
    _refused(["diagnose", str(p), "--model", "burgers", "--polish", "always", "--json", str(out)], capsys,
             "--polish", "DEM diagnosis", absent=[out])
    _refused(["diagnose", str(p), "--model", "burgers", "--synth-gradation", str(gradation), "--json", str(out)],
             capsys, "--synth-gradation", "--dem", absent=(out,))


def test_refuses_a_curve_without_its_npz_and_backward_displacement(tmp_path, capsys, small_curves):
    """(also in test_dem.py for calibrate; here through diagnose --dem, which reads the same way)"""
    from asphalt_dem.specimen_io import save_specimen
    from dem2d.fixture import make_disc_specimen

    p, rows = small_curves
    sd = tmp_path / "specs"
    sd.mkdir()
    for sid in ("s0-0", "s0-1", "s20-0"):
        save_specimen(sd / f"{sid}.npz", make_disc_specimen(12.0, 0.5, seed=1, thickness_mm=50))
    out = tmp_path / "out.json"
    _refused(["diagnose", str(p), "--dem", "itt", "--specimens", str(sd), "--json", str(out), "--quiet"], capsys,
             str(p), "s20-1", "row 11, column specimen", "fix:", absent=(out,))
    rows[4]["displacement_mm"] = 0.1  # s0-1: 0.0, 0.1, 0.3 is fine; make it go back
    rows[5]["displacement_mm"] = 0.05
    _write(p, rows)
    _refused(["diagnose", str(p), "--dem", "itt", "--specimens", str(sd), "--json", str(out), "--quiet"], capsys,
             str(p), "s0-1", "row 7, column displacement_mm", "backwards", "fix:", absent=(out,))


# ------------------------------------------------------------------------------------ one reader, one rate rule
def test_measurements_reads_a_text_point_column_and_keeps_file_order(tmp_path):
    from asphalt_dem import measurements

    p = tmp_path / "pts.csv"
    p.write_text("test,specimen,lane,temperature_C,rate_mm_min,diameter_mm,thickness_mm,displacement_mm,load_kN,point\n"
                 "itt,a,1,25,50,152.4,62,0,0,origin\nitt,a,1,25,50,152.4,62,3.5,20.3,peak\n"
                 "itt,a,1,25,50,152.4,62,4.9,17.3,post85\nitt,b,2,25,,150,60,0,0,origin\nitt,b,2,25,,150,60,3,19,peak\n")
    m = measurements.load(p)
    a, b = m.itt
    assert a.points == ["origin", "peak", "post85"] and a.rows == [2, 3, 4] and a.source == str(p)
    assert a.conditions == {"lane": 1.0, "temperature_C": 25.0}  # point is a label; test columns are not conditions
    assert a.test == {"diameter_mm": 152.4, "thickness_mm": 62.0, "rate_mm_min": 50.0}
    assert b.test == {"diameter_mm": 150.0, "thickness_mm": 60.0}  # an empty rate cell: none given
    # loading order is kept and a displacement that goes backwards is refused (it used to be sorted away)
    p.write_text("specimen,displacement_mm,load_kN\na,0,0\na,2,5\na,1,3\n")
    with pytest.raises(InputError) as e:
        measurements.load(p)
    assert "backwards" in str(e.value) and "row 4, column displacement_mm" in str(e.value) and str(p) in str(e.value)


def test_the_fhwa_ideal_ct_points_read_as_they_are():
    from asphalt_dem import measurements
    from asphalt_dem.paths import REPO

    f = REPO.parent / "shared" / "data" / "fhwa-ptf-polymer" / "ideal_ct_points.csv"
    if not f.exists():
        pytest.skip("../shared/data/fhwa-ptf-polymer is not here")
    m = measurements.load(f)
    assert len(m.itt) == 44
    c = m.itt[0]
    assert c.points == ["origin", "peak", "post85", "post75", "post65"]
    assert set(c.conditions) == {"lane", "ltoa", "temperature_C"} and c.test["diameter_mm"] == 152.4
    assert all(np.argmax(x.load_kN) == 1 for x in m.itt)


def test_one_plate_speed_rule(tmp_path):
    """The file's per-specimen rate_mm_min wins, else --rate-mm-min, else the documented 50 mm/min; the DEM runs
    at the lab's strain rate (rate / L)."""
    from asphalt_dem.measurements import DEFAULT_RATE_MM_MIN
    from dem2d.fixture import make_disc_specimen
    from diagnose.dem.protocol import ITT, rate_rule, read_itt_curves

    spec = make_disc_specimen(12.0, 0.5, seed=1, thickness_mm=50)
    p = tmp_path / "c.csv"
    p.write_text("specimen,rate_mm_min,diameter_mm,displacement_mm,load_kN\n"
                 "a,75,24,0,0\na,75,24,0.1,2\nb,,24,0,0\nb,,24,0.1,2\n")
    specs = {"a": spec, "b": spec}
    for opt, want_b, src in ((None, DEFAULT_RATE_MM_MIN, "default"), (10.0, 10.0, "--rate-mm-min")):
        ds = read_itt_curves(p, specimens=specs, rate_mm_min=opt)
        st = [ITT().settings(ms) for ms in ds.specimens]
        assert [s["rate_lab_mm_min"] for s in st] == [75.0, want_b]
        assert [s["rate_dem_mm_min"] for s in st] == pytest.approx([75.0 / 2, want_b / 2])  # L = 24 / 12
        assert rate_rule(ds)["by_specimen"]["b"] == {"rate_mm_min": want_b, "from": src}
        assert rate_rule(ds)["by_specimen"]["a"]["from"] == "column rate_mm_min"
    assert DEFAULT_RATE_MM_MIN == 50.0
    with pytest.raises(InputError, match="--rate-mm-min"):
        read_itt_curves(p, specimens=specs, rate_mm_min=-1.0)


def test_one_effect_name_rule_in_the_cli_and_the_library(tmp_path, capsys, small_curves, gradation):
    """--exclude / --include take what the ladder's candidates understand: an effect's name, the bare name of
    a column effect (every column) or a column effect bound to one column; the CLI refuses before any section
    is written, the library (diagnose_dem) with the same words."""
    from diagnose.dem import effects as E

    class D:
        condition_names = ["rap_pct"]

    for ok in (["friction", "interface:rap", "mortar", "mortar:rap_pct", "strength:rap_pct", "bridging"],):
        E.check_names(ok, "--exclude", D())
    p, _ = small_curves
    out = tmp_path / "out.json"
    base = ["diagnose", str(p), "--dem", "itt", "--synth-gradation", f"{gradation}:fine_pct_passing",
            "--json", str(out), "--quiet"]
    # 'interface' alone is no effect (two are: interface:rap, interface:aggregate); excluding it would exclude nothing
    _refused([*base, "--exclude", "interface"], capsys, "--exclude", "unknown DEM effect 'interface'",
             "interface:rap", absent=(out, tmp_path / "sections"))
    # a column effect on a column the data do not have: refused with the data's columns, before any section
    _refused([*base, "--exclude", "mortar:ageing_h"], capsys, "--exclude", "mortar:ageing_h", "rap_pct",
             absent=(out, tmp_path / "sections"))
    _refused([*base, "--include", "strength:ageing_h"], capsys, "--include", "rap_pct",
             absent=(out, tmp_path / "sections"))
    from diagnose.dem.ladder import diagnose_dem
    from diagnose.dem.protocol import read_itt_curves

    ds = read_itt_curves(p, attach=False)
    for bad, words in ((["interface"], "unknown DEM effect"), (["mortar:ageing_h"], "rap_pct")):
        with pytest.raises(InputError, match=words):
            diagnose_dem(dataset=ds, params="project2026", exclude=bad)
