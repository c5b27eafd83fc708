"""Real FHWA binder (sweep + MSCR) and the CLI, in-process, with bad input."""
import json

import numpy as np
import pytest

from asphalt_dem import cli
from asphalt_dem.measurements import write_sweep_csv
from asphalt_dem.paths import fhwa_dir
from diagnose.synthetic import make_sweep


@pytest.fixture(scope="module")
def lane01(tmp_path_factory):
    d = fhwa_dir()
    out = tmp_path_factory.mktemp("lane01")
    rc = cli.main(["diagnose", str(d / "lane01.csv"), str(d / "mscr_lane01.csv"), "--model", "burgers+tts",
                   "--json", str(out / "d.json"), "--report", str(out / "rep"), "--quiet"])
    assert rc == 0
    return json.loads((out / "d.json").read_text()), out / "rep"


def test_real_binder_ladder_reaches_the_replicate_scatter(lane01):
    d, _ = lane01
    assert set(d) >= {"start_model", "noise", "steps", "missing", "final_model", "final_error"}
    assert set(d["noise"]) >= {"G_star_pct", "phase_deg"}
    for s in d["steps"]:
        assert set(s) >= {"model", "error", "bic", "candidates"}
        for c in s["candidates"]:
            assert set(c) >= {"effect", "score", "error", "bic"}
    assert d["missing"] and d["final_model"] == d["steps"][-1]["model"]
    e, nf = d["final_error"], d["noise"]
    assert e["G_star_pct"] <= 1.5 * nf["G_star_pct"] + 1.0
    assert e["phase_deg"] <= 1.5
    # the ladder only goes down in BIC
    b = [s["bic"] for s in d["steps"]]
    assert all(y < x for x, y in zip(b, b[1:]))
    assert d["kramers_kronig"]["ok"]


def test_real_binder_mscr_comparison_names_the_stress_dependence(lane01):
    d, _ = lane01
    m = d["mscr"]
    lv = m["models"]["final"]["levels"]
    # a linear model: the same R at both stress levels; the binder: R drops from 0.1 to 3.2 kPa
    assert abs(lv["0.1"]["recovery_pct"] - lv["3.2"]["recovery_pct"]) < 1.0
    assert m["measured"]["3.2"]["recovery_pct"] < m["measured"]["0.1"]["recovery_pct"] - 3
    assert m["measured_stress_effect"]["significant"]
    assert "stress-dependent non-linearity" in m["text"] and "stress-dependent non-linearity" in d["verdict"]


def test_report_has_plots_and_verdict(lane01):
    d, rep = lane01
    pngs = sorted(p.name for p in rep.glob("*.png"))
    assert {"master_curves.png", "black_space.png", "residuals.png", "ladder.png", "mscr.png"} <= set(pngs)
    assert all((rep / p).stat().st_size > 10_000 for p in pngs)
    v = (rep / "verdict.txt").read_text()
    assert v.strip() == d["verdict"].strip() and "springpot" in v
    assert "| floor |" in (rep / "verdict.md").read_text()


def _csv(tmp_path, sw, name="s.csv"):
    p = tmp_path / name
    write_sweep_csv(p, sw)
    return p


def _run(args, capsys):
    rc = cli.main(["diagnose", *map(str, args), "--quiet"])
    return rc, capsys.readouterr().err


def test_cli_synthetic_roundtrip_finds_the_planted_effect(tmp_path, capsys):
    sw, _ = make_sweep(["stiffening:rap_pct"], seed=4)
    p = _csv(tmp_path, sw)
    rc, _ = _run([p, "--model", "burgers+tts", "--json", tmp_path / "o.json"], capsys)
    assert rc == 0
    d = json.loads((tmp_path / "o.json").read_text())
    assert d["missing"] == ["stiffening:rap_pct"] and d["start_model"] == "burgers+tts"


def test_bad_input_effect_column_missing_or_constant(tmp_path, capsys):
    sw, _ = make_sweep((), seed=0, conditions=("rap_pct",))
    p = _csv(tmp_path, sw)
    rc, err = _run([p, "--model", "burgers+tts+stiffening:filler_ratio", "--json", tmp_path / "o.json"], capsys)
    assert rc == 2 and "filler_ratio" in err and "fix:" in err
    sw.conditions["rap_pct"][:] = 10.0
    p2 = _csv(tmp_path, sw, "c.csv")
    rc, err = _run([p2, "--model", "burgers+tts+shift:rap_pct", "--json", tmp_path / "o.json"], capsys)
    assert rc == 2 and "constant" in err and "rap_pct" in err
    assert not (tmp_path / "o.json").exists()  # nothing half-written


def test_bad_input_dataset_too_small(tmp_path, capsys):
    sw, _ = make_sweep((), seed=0, n_replicates=1, temperatures_C=(20.0, 30.0), n_freq=3)
    p = _csv(tmp_path, sw)
    rc, err = _run([p, "--model", "burgers+tts+springpot", "--json", tmp_path / "o.json"], capsys)
    assert rc == 2 and "too small" in err and "cannot support" in err


def test_bad_input_fails_kramers_kronig(tmp_path, capsys):
    sw, _ = make_sweep((), seed=0)
    sw.phase_deg = 90.0 - sw.phase_deg  # phase reported as its complement: no LVE material does this
    p = _csv(tmp_path, sw)
    rc, err = _run([p, "--model", "burgers+tts", "--json", tmp_path / "o.json"], capsys)
    assert rc == 2 and "Kramers" in err and "cannot" in err


def test_dynamic_modulus_data_take_the_same_path(tmp_path, capsys):
    sw, _ = make_sweep(["springpot"], seed=6, test="dynmod")
    sw.modulus_Pa = sw.modulus_Pa * 300.0  # a mixture is stiffer than its binder; the physics is the same
    p = _csv(tmp_path, sw)
    rc, _ = _run([p, "--model", "burgers+tts", "--json", tmp_path / "o.json"], capsys)
    assert rc == 0
    d = json.loads((tmp_path / "o.json").read_text())
    assert d["test"] == "dynmod" and d["missing"] == ["springpot"] and "|E*|" in d["verdict"]


def _planted_on_lane1_grid(model, params, noise, seed):
    """lane 1's own grid (specimens, temperatures, frequencies, strain column) with |G*| and δ of
    ``model`` at ``params``, plus noise at the real data's replicate scatter (log |G*| sd, δ sd)."""
    import rheology
    from asphalt_dem import measurements as M

    sw = M.load([fhwa_dir() / "lane01.csv"]).sweep
    m = rheology.parse_model(model, sw)
    G = m.complex_modulus(np.array([params[k] for k in m.param_names]), sw)
    rng = np.random.default_rng(seed)
    s = sw.subset(np.ones(sw.n, bool))
    s.modulus_Pa = np.abs(G) * np.exp(noise["G_sd_pct"] / 100.0 * rng.standard_normal(sw.n))
    s.phase_deg = np.degrees(np.angle(G)) + noise["phase_sd_deg"] * rng.standard_normal(sw.n)
    return sw, s


def test_springpot_is_named_only_when_planted_on_the_lane1_grid(lane01):
    """A planted truth for lane 1's verdict (which names springpot, a remembered output otherwise):
    on lane 1's own points at its replicate scatter (3.0 % in |G*|, 0.37° in δ), a sweep from lane 1's
    final fit (burgers+tts+springpot+kelvin) must be diagnosed as missing springpot, and one from lane
    1's best fit WITHOUT a springpot (burgers+tts+kelvin refitted to the real data) must not — there
    the planted kelvin is what is missing. Measured (noise seed 1): missing [springpot, kelvin] and
    [kelvin], both ending at the planted model with errors at the noise (2.1 %, 0.33°)."""
    from diagnose.core import _fit, diagnose

    d, _ = lane01
    assert d["final_model"] == "burgers+tts+springpot+kelvin"
    real, with_sp = _planted_on_lane1_grid(d["final_model"], d["final_params"], d["noise"], seed=1)
    nosp = _fit(real, "burgers+tts+kelvin", None, 0, None)
    _, without = _planted_on_lane1_grid("burgers+tts+kelvin", dict(zip(nosp.model.param_names, nosp.theta)),
                                        d["noise"], seed=1)
    for s, planted in ((with_sp, ["springpot", "kelvin"]), (without, ["kelvin"])):
        r = diagnose(s, "burgers+tts")
        assert ("springpot" in r.missing) == ("springpot" in planted), (planted, r.missing)
        assert sorted(r.missing) == sorted(planted), (planted, r.missing)
        e = r.to_json()["final_error"]
        assert e["G_star_pct"] < 1.5 * d["noise"]["G_star_pct"] and e["phase_deg"] < 1.5 * d["noise"]["phase_deg"], e
