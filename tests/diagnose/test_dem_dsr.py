"""``--dem dsr`` (#12): the virtual DSR on the DEM protocol — calibration recovers planted base factors from
engine-made sweeps, diagnose names a planted ``mortar:ageing_h`` and nothing on a null set, the commands' JSON and
report, the effects' closed forms on a mastic P.json and bad input refused in one line.

The "measured" sweeps are made by the engine (dem3d's virtual DSR on an 8 × 2 mm lattice cylinder of 1 mm spheres,
147 spheres: ~0.02 s per frequency) at 4 frequencies, ageing 0/20/40 h with 2 replicate sweeps each, with 2 % of
sweep-to-sweep |G*| scatter, 0.5 % per point and 0.2° of phase noise. One LocalCluster of two workers and one run
cache for the module.
"""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from asphalt_dem import cli

START = {"Km_Pa": 2e7, "Cm_Pa_s": 2e5, "Kk_Pa": 5e6, "Ck_Pa_s": 5e4}
GEO = (8.0, 2.0, 1.0)
GEO_ARGS = ["--dsr-diameter-mm", "8", "--dsr-gap-mm", "2", "--dsr-particle-mm", "1"]
FREQS = (0.1, 0.5, 2.0, 10.0)
PLANT = {"stiffness": math.log(1.3), "viscosity": math.log(0.8)}
#: the planted ageing: springs × e^(0.004 x), dashpots × e^(0.012 x), x = ageing_h − 20 (|G*| ≈ ±10-20 % at the ends)
AGEING = {"mortar_ageing_h_a": 0.004, "mortar_ageing_h_b": 0.012}
ITEMS = [(f"a{a}-{k}", {"ageing_h": float(a)}) for a in (0, 20, 40) for k in range(2)]
#: recovery tolerance in reported standard errors (as the ITT's tests: a failure is a broken calibration)
Z_TOL = 3.0


@pytest.fixture(scope="module")
def cache_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("dsr-cache")


@pytest.fixture(scope="module")
def runner(cache_dir):
    from diagnose.dem import Runner

    r = Runner(cache=cache_dir, n_workers=2, progress=False)
    yield r
    r.close()


def _make(runner, path, extra=None, seed=1):
    from diagnose.dem.dsr import make_dsr_set

    tokens = ["stiffness", "viscosity"] + (["mortar:ageing_h"] if extra else [])
    return make_dsr_set(ITEMS, START, runner, tokens=tokens, values=dict(PLANT, **(extra or {})), frequencies_Hz=FREQS,
                        geometry_mm=GEO, seed=seed, path=path)


@pytest.fixture(scope="module")
def null_set(runner, tmp_path_factory):
    p = tmp_path_factory.mktemp("null") / "sweeps.csv"
    _make(runner, p)
    return p


@pytest.fixture(scope="module")
def aged_set(runner, tmp_path_factory):
    p = tmp_path_factory.mktemp("aged") / "sweeps.csv"
    _make(runner, p, AGEING, seed=2)
    return p


def _read(path):
    from diagnose.dem.dsr import read_dsr_sweeps

    return read_dsr_sweeps(path, n_frequencies=len(FREQS), geometry_mm=GEO, params=START)


def test_calibration_recovers_planted_stiffness_and_viscosity(null_set, runner):
    from diagnose.dem.fitting import calibrate

    cal = calibrate(None, dataset=_read(null_set), params=START, fit=["stiffness", "viscosity"], runner=runner)
    out = cal.to_json()
    for k, v in PLANT.items():
        se = out["stderr_fitted_units"][k]
        z = (math.log(out["factors"][k]) - v) / se
        assert abs(z) <= Z_TOL, f"{k}: {out['factors'][k]:.4g} vs planted {math.exp(v):.4g}, z = {z:.2f}"
        assert se < 0.05  # an uncertainty that says something (4 frequencies x 6 sweeps)
    # the calibrated error is at the replicate scatter the sweeps were made with
    assert out["error"]["G_star_pct"] <= 1.5 * out["noise"]["G_star_pct"] + 0.5
    assert set(out["error"]) == {"G_star_pct", "phase_deg"}
    # a parameter set that runs again: the start's P.json with the factors applied, springs and dashpots alike
    p = out["params"]
    assert p["Km_Pa"] == pytest.approx(START["Km_Pa"] * out["factors"]["stiffness"], rel=1e-9)
    assert p["Cm_Pa_s"] == pytest.approx(START["Cm_Pa_s"] * out["factors"]["stiffness"] * out["factors"]["viscosity"],
                                         rel=1e-9)


def test_diagnose_names_a_planted_mortar_ageing(aged_set, runner):
    from diagnose.dem.ladder import diagnose_dem

    d = diagnose_dem(dataset=_read(aged_set), params=START, runner=runner)
    out = d.to_json()
    assert out["missing"] == ["mortar:ageing_h"], out["steps"][0].get("rejected")
    f = out["final_factors"]
    sd = out["steps"][1]["stderr"]
    for k, v in AGEING.items():
        assert abs(f[k] - v) <= Z_TOL * sd[k] + 1e-4, (k, f[k], v, sd[k])
    assert "mortar_ageing_h_c" not in f  # no strength on a mastic sweep
    skipped = {s["effect"]: s["reason"] for s in out["steps"][0]["skipped"]}
    for t in ("interface:rap", "friction", "softening", "strength:ageing_h"):
        assert "does not apply to --dem dsr" in skipped[t]
    assert out["final_error"]["G_star_pct"] < out["steps"][0]["error"]["G_star_pct"] / 5


def test_diagnose_null_set_names_nothing(null_set, runner):
    from diagnose.dem.ladder import diagnose_dem

    out = diagnose_dem(dataset=_read(null_set), params=START, runner=runner).to_json()
    assert out["missing"] == []
    assert out["final_model"] == "stiffness+viscosity"


def test_cli_diagnose_and_calibrate_dsr(aged_set, cache_dir, tmp_path, capsys):
    start = tmp_path / "start.json"
    start.write_text(json.dumps(START))
    js, rep = tmp_path / "diag.json", tmp_path / "report"
    rc = cli.main(["diagnose", str(aged_set), "--dem", "dsr", "--params", str(start), "--json", str(js),
                   "--report", str(rep), "--cache", str(cache_dir), "--workers", "2", "--quiet",
                   "--dsr-frequencies", "4", *GEO_ARGS])
    assert rc == 0
    out = json.loads(js.read_text())
    for k in ("start_model", "noise", "steps", "missing", "final_model", "final_error"):
        assert k in out
    assert out["test"] == "dsr" and out["missing"] == ["mortar:ageing_h"]
    assert set(out["final_error"]) == {"G_star_pct", "phase_deg"} and "G_star_pct" in out["noise"]
    assert "candidates" in out["steps"][0]
    assert len(out["inputs"]["sweeps"]) == 6
    for f in ("sweeps_start.png", "sweeps_final.png", "residuals.png", "ladder.png", "verdict.md"):
        assert (rep / f).stat().st_size > 0
    assert "missing ['mortar:ageing_h']" in capsys.readouterr().out
    cj, png = tmp_path / "cal.json", tmp_path / "cal.png"
    rc = cli.main(["calibrate", str(aged_set), "--dem", "dsr", "--params", str(start), "--json", str(cj),
                   "--fit", "stiffness,viscosity,mortar:ageing_h", "--plot", str(png), "--cache", str(cache_dir),
                   "--workers", "2", "--quiet", *GEO_ARGS])
    assert rc == 0
    c = json.loads(cj.read_text())
    assert c["model"] == "stiffness+viscosity+mortar:ageing_h" and png.stat().st_size > 0
    assert "|G*| error" in capsys.readouterr().out


def test_effects_on_a_mastic_are_the_master_curve_shifts():
    """Closed forms: ``stiffness`` s → G*(ω) × s, ``viscosity`` v → G*(v·ω); mortar:COL at x: springs e^(a x),
    dashpots e^(b x) → e^(a x)·G*(e^((b−a) x)·ω) (Burgers, kelvin:N and a network alike)."""
    from dem3d.mastic import Mastic

    from diagnose.dem import effects as E
    from diagnose.dem.dsr import DsrDataset, MeasuredSweep

    w = np.logspace(-2, 3, 11)
    for p0 in (START, {"Km_Pa": 3e7, "Cm_Pa_s": 1e5, "Kk1_Pa": 2e6, "Ck1_Pa_s": 1e4, "Kk2_Pa": 8e6, "Ck2_Pa_s": 4e5}):
        G0 = Mastic.from_params(p0).G_star
        for tok, vals, expect in (("stiffness", {"stiffness": math.log(1.7)}, lambda: 1.7 * G0(w)),
                                  ("viscosity", {"viscosity": math.log(0.4)}, lambda: G0(0.4 * w))):
            p = E.make(tok).apply(E.copy_params(p0), vals, {})
            np.testing.assert_allclose(Mastic.from_params(p).G_star(w), expect(), rtol=1e-12)
        ds = DsrDataset("dsr", [MeasuredSweep(f"s{a}", f"s{a}", 25.0, np.ones(2), np.ones(2), np.ones(2), np.ones(2),
                                              {"pav_h": float(a)}, "", []) for a in (0, 20, 40)], ["pav_h"])
        eff = E.make("mortar:pav_h", ds)
        assert [q.name for q in eff.params] == ["mortar_pav_h_a", "mortar_pav_h_b"]
        a, b, x = 0.01, 0.03, 20.0  # at pav_h = 40 (the mean is 20)
        p = eff.apply(E.copy_params(p0), {"mortar_pav_h_a": a, "mortar_pav_h_b": b}, {"pav_h": 40.0})
        np.testing.assert_allclose(Mastic.from_params(p).G_star(w), math.exp(a * x) * G0(math.exp((b - a) * x) * w),
                                   rtol=1e-12)


def _csv(path, text):
    path.write_text(text)
    return path


def test_refusals_name_file_field_and_fix(tmp_path, capsys):
    start = tmp_path / "start.json"
    start.write_text(json.dumps(START))
    base = ["--dem", "dsr", "--params", str(start), "--json", str(tmp_path / "o.json"), "--quiet"]
    itt = _csv(tmp_path / "itt.csv", "specimen,displacement_mm,load_kN\nA,0,0\nA,1,2\n")
    assert cli.main(["diagnose", str(itt), *base]) == 2
    err = capsys.readouterr().err
    assert "no dsr rows" in err and "itt.csv" in err and "column test" in err and "test = dsr" in err
    nog = _csv(tmp_path / "nog.csv", "test,specimen,temperature_C,frequency_Hz,phase_deg\ndsr,A,25,1,50\n")
    assert cli.main(["calibrate", str(nog), *base]) == 2
    err = capsys.readouterr().err
    assert "G_star_Pa" in err and "nog.csv" in err and err.count("\n") == 1
    two = _csv(tmp_path / "two.csv", "test,specimen,temperature_C,frequency_Hz,G_star_Pa,phase_deg\n"
                                     "dsr,A,25,1,1e5,50\ndsr,A,25,10,1e6,40\ndsr,A,40,1,1e4,60\ndsr,A,40,10,1e5,50\n")
    assert cli.main(["calibrate", str(two), *base]) == 2
    err = capsys.readouterr().err
    assert "WLF" in err and "--dsr-temperature-c" in err
    ok = _csv(tmp_path / "ok.csv", "test,specimen,temperature_C,frequency_Hz,G_star_Pa,phase_deg\n"
                                   "dsr,A,25,1,1e5,50\ndsr,A,25,10,1e6,40\n")
    assert cli.main(["calibrate", str(ok), *base, "--fit", "stiffness,strength"]) == 2
    err = capsys.readouterr().err
    assert "strength does not apply" in err and "does not apply to --dem dsr" in err
    assert cli.main(["calibrate", str(ok), *base, "--fit", "stiffness,mortar:pav_h"]) == 2
    assert "pav_h" in capsys.readouterr().err
    assert cli.main(["calibrate", str(ok), *base, "--rate-mm-min", "50"]) == 2
    assert "belongs to the ITT" in capsys.readouterr().err
    assert not (tmp_path / "o.json").exists()  # nothing half-written


def test_reader_sweeps_specimens_and_temperatures(tmp_path):
    """One sweep per specimen and temperature, strain_pct a per-point setting (not a condition), frequencies picked
    among the measured ones; --specimens DIR read by specimen id (a missing .npz refused); several temperatures run
    each at its own with a WLF start."""
    from asphalt_dem.errors import InputError
    from dem3d.dsr_specimen import build_specimen

    from diagnose.dem.dsr import DSR, read_dsr_sweeps

    f = np.logspace(-1, 1, 7)
    lines = ["test,specimen,temperature_C,frequency_Hz,strain_pct,pav_h,G_star_Pa,phase_deg"]
    for sid, pav in (("A", 0), ("B", 0), ("C", 20)):
        for T in (25, 40):
            lines += [f"dsr,{sid},{T},{x:.6g},{0.1 + 0.001 * i},{pav},{1e5 * x ** 0.7:.6g},{60 - 5 * i}"
                      for i, x in enumerate(f)]
    p = _csv(tmp_path / "s.csv", "\n".join(lines) + "\n")
    wlf = dict(START, C1=10.0, C2_K=120.0, Tref_C=25.0)
    ds = read_dsr_sweeps(p, n_frequencies=3, geometry_mm=GEO, params=wlf)
    assert [ms.specimen for ms in ds.specimens] == ["A@25C", "A@40C", "B@25C", "B@40C", "C@25C", "C@40C"]
    assert ds.condition_names == ["pav_h"]  # strain_pct is a setting
    assert sorted(len(g) for g in ds.groups().values()) == [1, 1, 2, 2]  # A and B replicate at each temperature
    np.testing.assert_allclose(ds.specimens[0].sim_frequencies, f[[0, 3, 6]])
    st = DSR().settings(ds.specimens[1])
    assert st["temperature_C"] == 40.0 and st["frequencies_Hz"] == pytest.approx(list(f[[0, 3, 6]]))
    d = tmp_path / "spec"
    d.mkdir()
    build_specimen(8e-3, 2e-3, 1e-3).save(d / "A.npz")
    with pytest.raises(InputError, match="specimen B has no DEM specimen"):
        read_dsr_sweeps(p, d, n_frequencies=3, params=wlf)
    for sid in ("B", "C"):
        build_specimen(8e-3, 2e-3, 1e-3).save(d / f"{sid}.npz")
    ds = read_dsr_sweeps(p, d, n_frequencies=3, params=wlf)
    assert ds.specimens[0].spec_path.endswith("A.npz") and ds.specimens[0].spec.n == 147
