"""``--dem dynmod`` (#12): the virtual dynamic-modulus test on the DEM protocol — calibration recovers planted base
factors from engine-made |E*| sweeps, diagnose names a planted ``mortar:rejuvenator_pct`` and nothing on a null set,
the commands' JSON and report, the base factors' closed forms on the engine's prism, and bad input refused in one
line.

The "measured" sweeps are made by the engine (dem3d's tension–compression prism, 10 × 10 × 16 mm of 2 mm elements,
225 elements with 2–4 mm aggregates at 35 %: ~0.05 s per frequency) at 4 frequencies, rejuvenator 0/5/10 % with 2
replicate specimens each, 2 % of specimen-to-specimen |E*| scatter, 0.5 % per point and 0.2° of phase noise. One
LocalCluster of two workers and one run cache for the module.
"""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from asphalt_dem import cli

#: a kelvin:3 mastic (tensile, Pa, Pa·s) in a prism with 35 % of 2–4 mm aggregates
START = {"Km_Pa": 3.0e10, "Cm_Pa_s": 3e10, "Kk1_Pa": 4e10, "Ck1_Pa_s": 4e8, "Kk2_Pa": 2e10, "Ck2_Pa_s": 2e9,
         "Kk3_Pa": 8e9, "Ck3_Pa_s": 8e9, "aggregate_fraction": 0.35, "gradation_mm": {"2": 0, "4": 100}}
SIZE, EL = (10.0, 10.0, 16.0), 2.0
PRISM_ARGS = ["--dynmod-size-mm", "10,10,16", "--dynmod-element-mm", "2"]
FREQS = (0.3, 1.0, 3.0, 10.0)
PLANT = {"stiffness": math.log(1.3), "viscosity": math.log(0.7)}
#: the planted rejuvenator: springs × e^(−0.03 x), dashpots × e^(−0.08 x), x = rejuvenator_pct − 5 (|E*| ≈ ±20 %)
REJ = {"mortar_rejuvenator_pct_a": -0.03, "mortar_rejuvenator_pct_b": -0.08}
ITEMS = [(f"r{a}-{k}", {"rejuvenator_pct": float(a)}) for a in (0, 5, 10) for k in range(2)]
#: recovery tolerance in reported standard errors (as the ITT's and DSR's tests: a failure is a broken calibration)
Z_TOL = 3.0


@pytest.fixture(scope="module")
def cache_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("dynmod-cache")


@pytest.fixture(scope="module")
def runner(cache_dir):
    from diagnose.dem import Runner

    r = Runner(cache=cache_dir, n_workers=2, progress=False)
    yield r
    r.close()


def _make(runner, path, extra=None, seed=1):
    from diagnose.dem.dynmod import make_dynmod_set

    tokens = ["stiffness", "viscosity"] + (["mortar:rejuvenator_pct"] if extra else [])
    return make_dynmod_set(ITEMS, START, runner, tokens=tokens, values=dict(PLANT, **(extra or {})),
                           frequencies_Hz=FREQS, size_mm=SIZE, element_mm=EL, seed=seed, path=path)


@pytest.fixture(scope="module")
def null_set(runner, tmp_path_factory):
    p = tmp_path_factory.mktemp("null") / "sweeps.csv"
    _make(runner, p)
    return p


@pytest.fixture(scope="module")
def rejuvenated_set(runner, tmp_path_factory):
    p = tmp_path_factory.mktemp("rej") / "sweeps.csv"
    _make(runner, p, REJ, seed=2)
    return p


def _read(path):
    from diagnose.dem.dynmod import read_dynmod_sweeps

    return read_dynmod_sweeps(path, n_frequencies=len(FREQS), size_mm=SIZE, element_mm=EL, params=START)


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
    assert out["error"]["E_star_pct"] == out["error"]["G_star_pct"]  # the contract's measure, on |E*|
    assert set(out["error"]) == {"G_star_pct", "phase_deg", "E_star_pct"}
    # a parameter set that runs again: the start's P.json with the factors applied, springs and dashpots alike
    p = out["params"]
    assert p["Kk2_Pa"] == pytest.approx(START["Kk2_Pa"] * out["factors"]["stiffness"], rel=1e-9)
    assert p["Ck2_Pa_s"] == pytest.approx(START["Ck2_Pa_s"] * out["factors"]["stiffness"] * out["factors"]["viscosity"],
                                          rel=1e-9)
    assert p["aggregate_fraction"] == START["aggregate_fraction"]  # the aggregates are not a base factor's


def test_diagnose_names_a_planted_rejuvenator_trend(rejuvenated_set, runner):
    from diagnose.dem.ladder import diagnose_dem

    d = diagnose_dem(dataset=_read(rejuvenated_set), params=START, runner=runner)
    out = d.to_json()
    assert out["missing"] == ["mortar:rejuvenator_pct"], out["steps"][0].get("rejected")
    f = out["final_factors"]
    sd = out["steps"][1]["stderr"]
    for k, v in REJ.items():
        assert abs(f[k] - v) <= Z_TOL * sd[k] + 1e-4, (k, f[k], v, sd[k])
    assert "mortar_rejuvenator_pct_c" not in f  # no bond strength in a small-strain sweep
    skipped = {s["effect"]: s["reason"] for s in out["steps"][0]["skipped"]}
    for t in ("interface:rap", "friction", "softening", "strength:rejuvenator_pct"):
        assert "does not apply to --dem dynmod" in skipped[t]
    assert out["final_error"]["G_star_pct"] < out["steps"][0]["error"]["G_star_pct"] / 5
    assert "mortar:rejuvenator_pct" in [c["effect"] for c in out["steps"][0]["candidates"]]


def test_diagnose_null_set_names_nothing(null_set, runner):
    from diagnose.dem.ladder import diagnose_dem

    out = diagnose_dem(dataset=_read(null_set), params=START, runner=runner).to_json()
    assert out["missing"] == []
    assert out["final_model"] == "stiffness+viscosity"


def test_cli_diagnose_and_calibrate_dynmod(rejuvenated_set, cache_dir, tmp_path, capsys):
    start = tmp_path / "start.json"
    start.write_text(json.dumps(START))
    js, rep = tmp_path / "diag.json", tmp_path / "report"
    rc = cli.main(["diagnose", str(rejuvenated_set), "--dem", "dynmod", "--params", str(start), "--json", str(js),
                   "--report", str(rep), "--cache", str(cache_dir), "--workers", "2", "--quiet",
                   "--dynmod-frequencies", "4", *PRISM_ARGS])
    assert rc == 0
    out = json.loads(js.read_text())
    for k in ("start_model", "noise", "steps", "missing", "final_model", "final_error"):
        assert k in out
    assert out["test"] == "dynmod" and out["missing"] == ["mortar:rejuvenator_pct"]
    assert {"G_star_pct", "phase_deg"} <= set(out["final_error"]) and "G_star_pct" in out["noise"]
    assert out["noise"]["E_star_pct"] == out["noise"]["G_star_pct"]
    assert "candidates" in out["steps"][0]
    assert len(out["inputs"]["sweeps"]) == 6
    prism = next(iter(out["inputs"]["specimens"].values()))
    assert prism["prism_mm"] == pytest.approx([10.0, 10.0, 16.0]) and prism["n_aggregates"] > 0
    for f in ("sweeps_start.png", "sweeps_final.png", "residuals.png", "ladder.png", "verdict.md"):
        assert (rep / f).stat().st_size > 0
    assert "|E*|" in (rep / "verdict.txt").read_text()
    assert "missing ['mortar:rejuvenator_pct']" in capsys.readouterr().out
    cj, png = tmp_path / "cal.json", tmp_path / "cal.png"
    # (the diagnosis' base is this calibration: its runs are in the cache)
    rc = cli.main(["calibrate", str(rejuvenated_set), "--dem", "dynmod", "--params", str(start), "--json", str(cj),
                   "--plot", str(png), "--cache", str(cache_dir), "--workers", "2", "--quiet", *PRISM_ARGS])
    assert rc == 0
    c = json.loads(cj.read_text())
    assert c["model"] == "stiffness+viscosity" and png.stat().st_size > 0 and c["runs"]["runs"] == 0
    assert "|E*| error" in capsys.readouterr().out


def test_base_factors_and_wlf_are_exact_on_the_prism():
    """Closed forms on the engine: ``viscosity`` v → the mixture's E*(ω) becomes E*(v·ω) (its aggregates are elastic,
    every relaxation time is a mastic dashpot's); ``stiffness`` s on a prism of mastic only → |E*| × s, phase kept
    (with aggregates |E*| rises by less); a WLF start at T runs as the start with every dashpot × aT at Tref; a
    mastic-only prism gives the mastic's own analytic E* (the lattice is exact, within the drive's inertia)."""
    from rheology.isotherms import wlf

    from diagnose.dem import effects as E
    from diagnose.dem.dynmod import DynMod, build_prism

    t = DynMod()
    st = {"frequencies_Hz": [0.5, 2.0], "temperature_C": 20.0, "omega_ratio": 0.2, "n_cycles": 3}
    spec = build_prism(START, SIZE, EL, 0)
    r0 = t.simulate(spec, START, st)
    v = 0.5
    pv = E.make("viscosity").apply(E.copy_params(START), {"viscosity": math.log(v)}, {})
    rv = t.simulate(spec, pv, {**st, "frequencies_Hz": [f / v for f in st["frequencies_Hz"]]})
    np.testing.assert_allclose(rv["E_star_MPa"], r0["E_star_MPa"], rtol=1e-9)
    np.testing.assert_allclose(rv["phase_deg"], r0["phase_deg"], atol=1e-9)
    ps = E.make("stiffness").apply(E.copy_params(START), {"stiffness": math.log(1.7)}, {})
    rs = t.simulate(spec, ps, st)
    gain = np.array(rs["E_star_MPa"]) / np.array(r0["E_star_MPa"])
    assert np.all((gain > 1.3) & (gain < 1.7 - 1e-3))  # the elastic aggregates are not scaled
    m = dict(START, aggregate_fraction=0.0)
    spec0 = build_prism(m, SIZE, EL, 0)
    a = t.simulate(spec0, m, st)
    b = t.simulate(spec0, E.make("stiffness").apply(E.copy_params(m), {"stiffness": math.log(1.7)}, {}), st)
    np.testing.assert_allclose(np.array(b["E_star_MPa"]) / np.array(a["E_star_MPa"]), 1.7, rtol=1e-9)
    np.testing.assert_allclose(b["phase_deg"], a["phase_deg"], atol=1e-9)
    np.testing.assert_allclose(a["E_star_MPa"], a["mastic_E_star_MPa"], rtol=0.01)
    np.testing.assert_allclose(a["phase_deg"], a["mastic_phase_deg"], atol=0.3)
    w = dict(START, C1=20.0, C2_K=150.0, Tref_C=20.0)
    aT = 10.0 ** float(wlf(10.0, 20.0, 20.0, 150.0))
    c = t.simulate(spec, w, {**st, "temperature_C": 10.0})
    d = t.simulate(spec, E.make("viscosity").apply(E.copy_params(w), {"viscosity": math.log(aT)}, {}), st)
    np.testing.assert_allclose(c["E_star_MPa"], d["E_star_MPa"], rtol=1e-9)
    assert c["E_star_MPa"][0] > 1.5 * r0["E_star_MPa"][0]  # 10 °C is stiffer than 20 °C


def _csv(path, text):
    path.write_text(text)
    return path


HEAD = "test,specimen,rejuvenator_pct,temperature_C,frequency_Hz,E_star_MPa,phase_deg\n"


def test_refusals_name_file_field_and_fix(tmp_path, capsys):
    start = tmp_path / "start.json"
    start.write_text(json.dumps(START))
    base = ["--dem", "dynmod", "--params", str(start), "--json", str(tmp_path / "o.json"), "--quiet", *PRISM_ARGS]

    def refused(path, *extra, option=False):
        assert cli.main(["calibrate", str(path), *base, *extra]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "fix:" in err, err
        assert option or path.name in err, err  # an option's refusal names the option, a file's the file
        return err

    nocol = _csv(tmp_path / "nocol.csv", "test,specimen,temperature_C,frequency_Hz,phase_deg\ndynmod,A,20,1,30\n")
    err = refused(nocol)
    assert "E_star_MPa" in err and "header" in err
    nan = _csv(tmp_path / "nan.csv", HEAD + "dynmod,A,0,20,1,5000,30\ndynmod,A,0,20,10,nan,25\n")
    err = refused(nan)
    assert "row 3, column E_star_MPa" in err and "finite" in err
    kpa = _csv(tmp_path / "kpa.csv", HEAD + "dynmod,A,0,20,1,5.0e6,30\ndynmod,A,0,20,10,1.2e7,25\n")
    err = refused(kpa)
    assert "row 3, column E_star_MPa" in err and "kPa" in err and "divide the column by 1000" in err
    pa = _csv(tmp_path / "pa.csv", HEAD + "dynmod,A,0,20,1,5.0e9,30\ndynmod,A,0,20,10,1.2e10,25\n")
    err = refused(pa)
    assert "in Pa" in err and "1e6" in err
    gpa = _csv(tmp_path / "gpa.csv", HEAD + "dynmod,A,0,20,1,5.0,30\ndynmod,A,0,20,10,12,25\n")
    err = refused(gpa)
    assert "GPa" in err and "multiply the column by 1000" in err
    const = _csv(tmp_path / "const.csv", HEAD + "dynmod,A,5,20,1,5000,30\ndynmod,A,5,20,10,12000,25\n"
                                              "dynmod,B,5,20,1,5100,30\ndynmod,B,5,20,10,12100,25\n")
    err = refused(const, "--fit", "stiffness,viscosity,mortar:rejuvenator_pct")
    assert "column rejuvenator_pct" in err and "does not vary" in err and "A@20C … B@20C" in err
    itt = _csv(tmp_path / "itt.csv", "specimen,displacement_mm,load_kN\nA,0,0\nA,1,2\n")
    err = refused(itt)
    assert "no dynmod rows" in err and "column test" in err and "test = dynmod" in err
    ok = _csv(tmp_path / "ok.csv", HEAD + "dynmod,A,0,20,1,5000,30\ndynmod,A,0,20,10,12000,25\n")
    err = refused(ok, "--fit", "stiffness,strength")
    assert "does not apply to --dem dynmod" in err
    err = refused(ok, "--dsr-gap-mm", "2", option=True)
    assert "belongs to the virtual DSR" in err
    two = _csv(tmp_path / "two.csv", HEAD + "dynmod,A,0,20,1,5000,30\ndynmod,A,0,20,10,12000,25\n"
                                            "dynmod,A,0,40,1,500,40\ndynmod,A,0,40,10,1500,35\n")
    err = refused(two)
    assert "WLF" in err and "--dynmod-temperature-c" in err
    assert cli.main(["diagnose", str(ok), "--dem", "dynmod", "--params", str(start), "--json",
                     str(tmp_path / "o.json"), "--quiet", "--dynmod-size-mm", "10,10,16", "--dynmod-element-mm", "6"]) == 2
    assert "--dynmod-element-mm" in capsys.readouterr().err
    assert not (tmp_path / "o.json").exists()  # nothing half-written


def test_reader_sweeps_temperatures_and_specimens(tmp_path):
    """One sweep per specimen and temperature (|E*| in MPa), strain_pct a per-point setting, frequencies picked among
    the measured ones, several temperatures with a WLF start; --specimens DIR read by specimen id (a missing .npz
    refused)."""
    from asphalt_dem.errors import InputError

    from diagnose.dem.dynmod import DynMod, build_prism, read_dynmod_sweeps

    f = np.logspace(-1, 1, 7)
    lines = ["test,specimen,temperature_C,frequency_Hz,strain_pct,rap_pct,E_star_MPa,phase_deg"]
    for sid, rap in (("A", 0), ("B", 0), ("C", 20)):
        for T in (4.4, 21.1):
            lines += [f"dynmod,{sid},{T},{x:.6g},{0.01 + 0.0001 * i},{rap},{3000 * x ** 0.3:.6g},{30 - i}"
                      for i, x in enumerate(f)]
    p = _csv(tmp_path / "s.csv", "\n".join(lines) + "\n")
    wlf = dict(START, C1=20.0, C2_K=150.0, Tref_C=21.1)
    ds = read_dynmod_sweeps(p, n_frequencies=3, size_mm=SIZE, element_mm=EL, params=wlf)
    assert [ms.specimen for ms in ds.specimens] == ["A@4.4C", "A@21.1C", "B@4.4C", "B@21.1C", "C@4.4C", "C@21.1C"]
    assert ds.condition_names == ["rap_pct"]
    assert sorted(len(g) for g in ds.groups().values()) == [1, 1, 2, 2]
    assert ds.specimens[0].E_star_MPa[0] == pytest.approx(3000 * 0.1 ** 0.3, rel=1e-5)  # MPa, as the file says
    np.testing.assert_allclose(ds.specimens[0].sim_frequencies, f[[0, 3, 6]])
    st = DynMod().settings(ds.specimens[1])
    assert st["temperature_C"] == pytest.approx(21.1) and st["frequencies_Hz"] == pytest.approx(list(f[[0, 3, 6]]))
    assert len({ms.spec_hash for ms in ds.specimens}) == 1  # one prism shared by every sweep
    d = tmp_path / "spec"
    d.mkdir()
    build_prism(START, SIZE, EL, 3).save(d / "A.npz")
    with pytest.raises(InputError, match="specimen B has no DEM specimen"):
        read_dynmod_sweeps(p, d, n_frequencies=3, params=wlf)
    for sid in ("B", "C"):
        build_prism(START, SIZE, EL, 3).save(d / f"{sid}.npz")
    ds = read_dynmod_sweeps(p, d, n_frequencies=3, params=wlf)
    assert ds.specimens[0].spec_path.endswith("A.npz") and ds.specimens[0].spec.n == 225
