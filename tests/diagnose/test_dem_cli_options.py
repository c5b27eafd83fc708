"""The DEM commands' options do what their help says (found while writing the reference of docs/diagnose_dem.md).

* ``calibrate --max-iter N`` reaches the fit the ITT calibration uses (the response surface; it used to reach only
  Levenberg–Marquardt, which an ITT calibration does not run, so the option did nothing);
* ``diagnose --dem`` refuses the rheology diagnose's own options (``--seed``, ``--tref-c``, ``--no-kk``) in one line
  instead of dropping them silently.
"""
from __future__ import annotations

import json

import pytest

from asphalt_dem import cli


@pytest.mark.parametrize("extra", [["--seed", "3"], ["--tref-c", "20"], ["--no-kk"]])
def test_diagnose_dem_refuses_the_rheology_options(tmp_path, capsys, extra):
    out = tmp_path / "d.json"
    rc = cli.main(["diagnose", str(tmp_path / "curves.csv"), "--dem", "itt", "--specimens", str(tmp_path),
                   "--json", str(out), *extra])
    err = capsys.readouterr().err
    assert rc == 2 and extra[0] in err and "rheology" in err and "fix:" in err, err
    assert len(err.strip().splitlines()) == 1 and not out.exists()


@pytest.fixture(scope="module")
def tiny_set(tmp_path_factory):
    """Two 10 mm lattice discs (0 and 30 % RAP), their curves made by the engine at stiffness 0.8, strength 1.2."""
    import math

    from asphalt_dem.specimen_io import save_specimen
    from dem2d.fixture import make_disc_specimen
    from dem2d.params import load_params
    from diagnose.dem import Runner, make_itt_set

    d = tmp_path_factory.mktemp("tiny")
    items = [(f"r{rap}", make_disc_specimen(10.0, 0.5, rap_pct=rap, seed=7 + rap, grain_mm=(1.5, 3.0),
                                            thickness_mm=50), {"rap_pct": float(rap)}) for rap in (0, 30)]
    for sid, spec, _ in items:
        save_specimen(d / f"{sid}.npz", spec)
    start = load_params()
    (d / "start.json").write_text(json.dumps(start))
    with Runner(cache=d / "cache", n_workers=1, progress=False) as r:
        make_itt_set(items, start, r, tokens=["stiffness", "strength"],
                     values={"stiffness": math.log(0.8), "strength": math.log(1.2)}, path=d / "curves.csv")
    return d


def test_calibrate_max_iter_reaches_the_surface_fit(tiny_set, monkeypatch, capsys):
    from diagnose.dem import fitting

    seen = []
    real = fitting.surrogate_fit

    def spy(*a, **kw):
        seen.append(kw.get("max_iter"))
        return real(*a, **kw)

    monkeypatch.setattr(fitting, "surrogate_fit", spy)
    d = tiny_set
    common = ["calibrate", str(d / "curves.csv"), "--specimens", str(d), "--params", str(d / "start.json"),
              "--cache", str(d / "cache"), "--workers", "1", "--quiet"]
    assert cli.main([*common, "--json", str(d / "one.json"), "--max-iter", "1"]) == 0, capsys.readouterr().err
    assert seen == [1]
    assert json.loads((d / "one.json").read_text())["iterations"] <= 1
    assert cli.main([*common, "--json", str(d / "default.json")]) == 0, capsys.readouterr().err
    assert seen == [1, fitting.SURROGATE_ITER]  # left out: the surface's own default, as before
    assert cli.main([*common, "--json", str(d / "bad.json"), "--max-iter", "0"]) == 2
    assert "--max-iter" in capsys.readouterr().err and not (d / "bad.json").exists()


@pytest.mark.parametrize("command", ["calibrate", "diagnose"])
def test_params_and_preset_exclude_each_other(tmp_path, capsys, command):
    """One start: ``--params`` and ``--preset`` together are refused by both commands (argparse, exit 2), where
    ``diagnose --dem`` took --params and dropped --preset without a word."""
    args = [command, str(tmp_path / "c.csv"), "--dem", "itt", "--specimens", str(tmp_path), "--params",
            str(tmp_path / "p.json"), "--preset", "sheng2020", "--json", str(tmp_path / "o.json")]
    with pytest.raises(SystemExit) as e:
        cli.main(args)
    assert e.value.code == 2 and "not allowed with argument" in capsys.readouterr().err
