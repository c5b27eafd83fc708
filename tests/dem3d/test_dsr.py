"""Virtual DSR against the homogeneous-Burgers closed form, mass-scaling insensitivity, filler
trends, and bad input through the CLI."""
import json

import numpy as np
import pytest

from asphalt_dem.cli import main
from asphalt_dem.errors import InputError
from dem3d import dsr
from dem3d.specimen import phase_volume_fractions

P = {"Km_Pa": 2.0e7, "Cm_Pa_s": 4.0e7, "Kk_Pa": 1.0e6, "Ck_Pa_s": 5.0e6}


def _err(out):
    return [(p["G_star_Pa"] / a["G_star_Pa"] - 1, p["phase_deg"] - a["phase_deg"])
            for p, a in zip(out["points"], out["analytic"])]


def test_homogeneous_burgers_reproduces_the_macroscopic_model():
    out = dsr.sweep(P, [0.01, 0.1, 1.0, 10.0], particle=0.5e-3)
    # the issue asks 3 % and 1°; β is calibrated on ONE elastic run, so the viscoelastic points are
    # predictions and are held tighter (measured: |G*| ≤ 0.25 %, δ ≤ 0.19°): a 1–3 % error in the
    # Burgers integration must fail here
    for eG, ed in _err(out):
        assert abs(eG) < 0.01 and abs(ed) < 0.5
    # the analytic lattice factor alone is within 2 %, calibration is a small correction
    sc = out["scaling"]
    assert abs(sc["lattice_factor_beta"] / sc["lattice_factor_analytic"] - 1) < 0.02


def test_error_shrinks_as_the_particle_count_grows():
    """The issue's convergence claim on three sizes (985, 1,902, 3,087 spheres) at 0.1 Hz, the
    frequency with the largest error (measured |G*| −0.24/−0.20/−0.20 %, δ −0.19/−0.17/−0.14°);
    the bench's 0.25 mm row continues it (docs/dem3d.md)."""
    e = [_err(dsr.sweep(P, [0.1], particle=d))[0] for d in (0.5e-3, 0.4e-3, 0.333e-3)]
    eG, ed = np.abs([x[0] for x in e]), np.abs([x[1] for x in e])
    assert np.all(np.diff(eG) < 0) and np.all(np.diff(ed) < 0), e


def test_mass_scaling_does_not_change_the_answer():
    a = dsr.sweep(P, [0.1], particle=0.5e-3, omega_ratio=0.2)
    b = dsr.sweep(P, [0.1], particle=0.5e-3, omega_ratio=0.1)
    assert a["scaling"]["mass_scale"]["0.1"] == pytest.approx(4 * b["scaling"]["mass_scale"]["0.1"])
    ga, gb = a["points"][0]["G_star_Pa"], b["points"][0]["G_star_Pa"]
    assert ga == pytest.approx(gb, rel=5e-3)
    assert a["points"][0]["phase_deg"] == pytest.approx(b["points"][0]["phase_deg"], abs=0.3)


def test_limestone_raises_modulus_and_rubber_lowers_low_frequency_phase():
    """Lin et al.'s contacts as written (Eq. 6.2 filler springs, Eq. 6.3 bitumen–filler contacts, no
    cap): every bitumen–filler contact is SOFTER than a bitumen–bitumen one, so single-site filler
    stiffens only through the filler–filler bonds (measured at 1 Hz: ×1.114 at 15 %, ×1.479 at 30 %
    limestone, δ within 0.2° of the bitumen's). (Crumb rubber's drop of δ at 0.01 Hz, 35.3° → 18.4°, is
    held against Tellegen's cone and the Stieltjes lens in tests/dem3d/test_rubber_bounds.py.)"""
    kw = dict(particle=0.5e-3, diameter=6e-3, calibrate=False)  # trends: relative, β cancels
    base = dsr.sweep(P, [0.01, 1.0], **kw)["points"]
    lime = [dsr.sweep({**P, "filler_volume_fraction": f}, [1.0], **kw)["points"][0] for f in (0.15, 0.3)]
    G = [base[1]["G_star_Pa"]] + [p["G_star_Pa"] for p in lime]
    assert 1.05 * G[0] < G[1] < 1.25 * G[0] and 1.3 * G[0] < G[2] < 1.7 * G[0]
    assert all(abs(p["phase_deg"] - base[1]["phase_deg"]) < 1.0 for p in lime)


def test_network_binder_reproduces_burgers_plus_equilibrium_modulus():
    """Ge_Pa turns every contact into ``burgers+network``; the sweep must give G*_Burgers + Ge
    (measured at Ge = 1 MPa: |G*| −0.06/−0.09 %, δ −0.06/−0.12° at 0.01/1 Hz) — the phase at
    0.01 Hz drops from 35° to 16°, so a network spring that is lost fails here (its projection with the
    turning contact frame: tests/dem3d/test_contacts.py::test_network_state_turns_with_the_contact)."""
    out = dsr.sweep({**P, "Ge_Pa": 1e6}, [0.01, 1.0], particle=0.5e-3)
    assert out["points"][0]["phase_deg"] < 20.0
    for eG, ed in _err(out):
        assert abs(eG) < 0.01 and abs(ed) < 0.5


def test_bitumen_filler_rules_lin_series_and_parallel_differ_as_their_mechanics_says():
    """The three readings of the bitumen–filler contact on one specimen (15 % limestone, 0.01 Hz,
    |G*| against the filler-free specimen; measured ×1.115 Lin's Eq. 6.3 as written, the default;
    ×1.461 "series", two half-contacts, every coefficient 2× Lin's; "parallel", the filler spring
    beside the Burgers element, ×9.9 at δ 12.7° with filler_cap 10: the contacts around each grain
    are elastic paths, which at 15 % limestone already percolate)."""
    kw = dict(particle=0.5e-3, diameter=6e-3, calibrate=False)
    q = {**P, "filler_volume_fraction": 0.15}
    base = dsr.sweep(P, [0.01], **kw)["points"][0]
    lin = dsr.sweep(q, [0.01], **kw)["points"][0]
    ser = dsr.sweep({**q, "bitumen_filler_rule": "series"}, [0.01], **kw)["points"][0]
    par = dsr.sweep({**q, "bitumen_filler_rule": "parallel", "filler_cap": 10.0}, [0.01], **kw)["points"][0]
    assert base["G_star_Pa"] < lin["G_star_Pa"] < 1.25 * base["G_star_Pa"] < 1.3 * base["G_star_Pa"] < ser["G_star_Pa"]
    assert par["G_star_Pa"] > 3.0 * ser["G_star_Pa"]
    assert par["phase_deg"] < ser["phase_deg"] - 10.0
    assert dsr.Mastic.from_params(q).bitumen_filler_rule == "lin"
    with pytest.raises(InputError, match="bitumen_filler_rule"):
        dsr.Mastic.from_params({**q, "bitumen_filler_rule": "sideways"})
    with pytest.raises(InputError, match="burgers law"):
        dsr.sweep({**q, "bitumen_filler_rule": "parallel"}, [0.01], law="gk:1", **kw)
    with pytest.raises(InputError, match="Ge_Pa"):
        dsr.Mastic.from_params({**P, "Ge_Pa": -1.0})
    with pytest.raises(InputError, match="limestone_poisson"):
        dsr.Mastic.from_params({**q, "limestone_poisson": 0.5})


GK3 = {"Km_Pa": 2e7, "Cm_Pa_s": 4e7, "Kk1_Pa": 1e6, "Ck1_Pa_s": 5e6, "Kk2_Pa": 5e6, "Ck2_Pa_s": 2e5,
       "Kk3_Pa": 2e5, "Ck3_Pa_s": 4e6}


def test_kelvin_n_binder_reproduces_its_generalized_kelvin_modulus(monkeypatch):
    """A kelvin:3 parameter set (as ``fit`` writes it) runs on gk:3 contacts and reproduces the
    generalized Kelvin G*(ω) (measured: |G*| −0.13/−0.12 %, δ −0.15/−0.10° at 0.01/1 Hz); its phase
    at 0.1 Hz (63°) is far from any Burgers of the same first element, so a dropped element fails."""
    out = dsr.sweep(GK3, [0.01, 0.1, 1.0], particle=0.5e-3)
    assert out["scaling"]["contact_law"].startswith("gk:3")
    for eG, ed in _err(out):
        assert abs(eG) < 0.01 and abs(ed) < 0.5
    assert out["analytic"][1]["phase_deg"] > 60.0
    with pytest.raises(InputError, match="Kk5_Pa"):
        dsr.Mastic.from_params({**GK3, "Kk4_Pa": 1e5, "Ck4_Pa_s": 1e4, "Kk5_Pa": 1e5, "Ck5_Pa_s": 1e4})
    with pytest.raises(InputError, match="not both"):
        dsr.Mastic.from_params({**GK3, "Kk_Pa": 1e6, "Ck_Pa_s": 5e6})
    with pytest.raises(InputError, match="Ck2_Pa_s"):
        dsr.Mastic.from_params({k: v for k, v in GK3.items() if k != "Ck2_Pa_s"})
    # refused before any DEM run (the calibration included)
    monkeypatch.setattr(dsr.VirtualDSR, "_run", lambda *a, **k: pytest.fail("a DEM run before the check"))
    with pytest.raises(InputError, match="gk law"):
        dsr.sweep(GK3, [1.0], particle=0.5e-3, law="compliance-linear")
    with pytest.raises(InputError, match="burgers law"):
        dsr.sweep({**P, "Ge_Pa": 1e5}, [1.0], particle=0.5e-3, law="gk:1")


def test_cli_against_a_measured_binder(tmp_path):
    """FHWA lane 1 at 58 °C: a kelvin:4 fit, then the DEM sweep at the measured frequencies with the
    error against the measurements. The DEM adds almost nothing to the model's own error (measured:
    DEM 0.64 % / 0.35°, model 0.59 % / 0.34° on all 31 frequencies; at these 4: 0.86 % / 0.25° and
    0.74 % / 0.10°)."""
    import rheology
    from asphalt_dem.measurements import load
    from asphalt_dem.paths import fhwa_dir

    lane = fhwa_dir() / "lane01.csv"
    sw = load([lane]).sweeps["dsr"]
    sw = sw.subset(sw.temperature_C == 58)
    fit = rheology.fit(sw, "kelvin:4", seed=0).to_json()
    rc, out = _cli(tmp_path, fit, "--frequencies-hz", "0.02,0.2,2,15", "--particle-mm", "0.5",
                   "--measured", str(lane), "--measured-temperature-c", "58")
    assert rc == 0
    e = json.loads(out.read_text())["error_vs_measured"]
    assert e["n_points"] == 4 and e["temperatures_C"] == [58.0]
    assert e["model_G_star_pct"] < 3.0 and e["model_phase_deg"] < 1.5
    assert abs(e["G_star_pct"] - e["model_G_star_pct"]) < 0.5 and abs(e["phase_deg"] - e["model_phase_deg"]) < 0.5
    # a file of seven temperatures, none named (and the fit has no Tref): refused before any compute
    for i, extra in enumerate((["--frequencies-hz", "1"], ["--frequencies-hz", "1", "--measured-temperature-c", "99"],
                               ["--frequencies-hz", "100", "--measured-temperature-c", "58"])):
        d = tmp_path / f"bad{i}"
        d.mkdir()
        rc, out2 = _cli(d, fit["params"] if i == 0 else fit, *extra, "--particle-mm", "0.5", "--measured", str(lane))
        assert rc == 2 and not out2.exists() and not list(d.glob("*.partial.json"))


def test_compliance_linear_law_has_no_phase_lag():
    out = dsr.sweep(P, [1.0], particle=0.5e-3, law="compliance-linear")
    p = out["points"][0]
    assert abs(p["phase_deg"]) < 0.05  # measured 0.0006°
    # its modulus is 1/J(1/ω) of the Burgers creep compliance
    from dem3d.contacts.burgers import Burgers

    J = Burgers.creep_compliance({"Km": P["Km_Pa"], "Cm": P["Cm_Pa_s"], "Kk": P["Kk_Pa"],
                                  "Ck": P["Ck_Pa_s"]}, 1 / (2 * np.pi))
    assert p["G_star_Pa"] == pytest.approx(1 / J, rel=0.005)  # measured 0.12 %


def test_phase_volumes_from_masses():
    f = phase_volume_fractions({"bitumen": 1.0, "limestone": 1.0})
    assert f["limestone"] == pytest.approx(1030 / (1030 + 2700))


def _cli(tmp_path, params, *extra):
    pj = tmp_path / "p.json"
    pj.write_text(json.dumps(params))
    out = tmp_path / "out.json"
    rc = main(["dsr", "--params", str(pj), "--json", str(out), *extra])
    return rc, out


def test_cli_contract_json(tmp_path):
    rc, out = _cli(tmp_path, P, "--frequencies-hz", "1", "--particle-mm", "0.5", "--plot",
                   str(tmp_path / "s.png"), "--vtk", str(tmp_path / "vtk"))
    assert rc == 0
    d = json.loads(out.read_text())
    assert set(d) >= {"points", "analytic", "n_particles", "scaling", "wall_s"}
    assert set(d["points"][0]) >= {"frequency_Hz", "G_star_Pa", "phase_deg"}
    assert (tmp_path / "s.png").exists() and (tmp_path / "s_loops.png").exists()
    import meshio

    m = meshio.read(tmp_path / "vtk" / "dsr_particles.vtu")
    assert len(m.points) == d["n_particles"]


@pytest.mark.parametrize("params, extra, msg", [
    ({**P, "filler_volume_fraction": 0.6, "rubber_volume_fraction": 0.5}, [], "do not add up"),
    (P, ["--gap-mm", "9"], "not smaller than the diameter"),
    (P, ["--strain", "0.3"], "outside the linear range"),
    (P, ["--frequencies-hz", "0,1"], "must be positive"),
    (P, ["--frequencies-hz", "-1"], "must be positive"),
    ({**P, "Km_Pa": -1}, [], "Km_Pa"),
])
def test_bad_input_is_a_clear_error(tmp_path, capsys, params, extra, msg):
    rc, out = _cli(tmp_path, params, "--particle-mm", "0.5", "--frequencies-hz", "1", *extra) if \
        "--frequencies-hz" not in extra else _cli(tmp_path, params, "--particle-mm", "0.5", *extra)
    assert rc == 2
    err = capsys.readouterr().err
    assert msg in err and "fix:" in err
    assert not out.exists()


def test_frequency_check_direct():
    with pytest.raises(InputError):
        dsr.check_frequencies([])


def test_temperature_sweep_follows_the_wlf_shift():
    q = {**P, "C1": 10.0, "C2_K": 100.0, "Tref_C": 40.0}
    out = dsr.sweep(q, [1.0], particle=0.5e-3, temperatures=[50.0])
    p, a = out["points"][0], out["analytic"][0]
    assert p["temperature_C"] == 50.0
    # 10 °C above Tref: aT = 10^(-10·10/110); the reference is the shifted Burgers model
    aT = 10 ** (-100 / 110)
    Ga = dsr.burgers_G_star({**P, "Cm_Pa_s": P["Cm_Pa_s"] * aT, "Ck_Pa_s": P["Ck_Pa_s"] * aT}, 2 * np.pi)
    assert a["G_star_Pa"] == pytest.approx(abs(Ga), rel=1e-9)
    assert p["G_star_Pa"] == pytest.approx(abs(Ga), rel=0.01)  # measured 0.25 %
    assert p["phase_deg"] == pytest.approx(np.degrees(np.angle(Ga)), abs=0.5)  # measured 0.19°
    with pytest.raises(InputError, match="WLF"):
        dsr.sweep(P, [1.0], particle=0.5e-3, temperatures=[50.0])


def test_filler_clumps_from_a_size_curve():
    from dem3d.specimen import LIMESTONE, assign_phases, sc_cylinder

    s = sc_cylinder(6e-3, 2e-3, 0.4e-3)
    assign_phases(s, {LIMESTONE: 0.2}, seed=1, gradation_um={200: 0.0, 1200: 100.0})
    lime = s.phase == LIMESTONE
    assert abs(lime.sum() / s.n - 0.2) < 0.01
    sizes = np.bincount(s.grain[lime])
    sizes = sizes[sizes > 0]
    assert sizes.max() > 1 and sizes.mean() > 2  # grains of several sites, not single spheres


def test_random_packing_without_large_overlaps_reproduces_burgers(tmp_path):
    from dem3d.specimen import Specimen3D, random_cylinder

    s = random_cylinder(5e-3, 1.6e-3, 0.4e-3, seed=2)
    assert s.size["max_overlap"] < 0.01 and s.size["coordination"] > 3.0
    out = dsr.sweep(P, [1.0], diameter=5e-3, gap=1.6e-3, particle=0.4e-3, specimen="random", seed=2)
    (eG, ed), = _err(out)
    assert abs(eG) < 0.015 and abs(ed) < 0.75  # measured 0.50 %, 0.36° (issue: 3 %, 1°)
    s.save(tmp_path / "s.npz")
    back = Specimen3D.load(tmp_path / "s.npz")
    assert np.allclose(back.pos, s.pos, rtol=0, atol=1e-15) and np.array_equal(back.ci, s.ci)


def test_masses_give_volume_fractions_and_measured_overlay(tmp_path):
    m = dsr.Mastic.from_params({**P, "masses_g": {"bitumen": 100.0, "limestone": 100.0}})
    assert m.filler_volume_fraction == pytest.approx(1030 / (1030 + 2700))
    csv = tmp_path / "m.csv"
    csv.write_text("test,specimen,temperature_C,frequency_Hz,G_star_Pa,phase_deg\n"
                   "dsr,A,40,1,1.6e7,35\ndsr,A,40,10,2.0e7,4\n")
    rc, out = _cli(tmp_path, P, "--frequencies-hz", "1", "--particle-mm", "0.5", "--measured", str(csv),
                   "--plot", str(tmp_path / "p.png"))
    assert rc == 0
    assert len(json.loads(out.read_text())["measured"]) == 2


def test_checkpoint_resume_reuses_finished_points(tmp_path):
    cp = tmp_path / "c.json"
    a = dsr.sweep(P, [1.0, 10.0], particle=0.5e-3, checkpoint=cp)
    assert cp.exists()
    b = dsr.sweep(P, [1.0, 10.0], particle=0.5e-3, checkpoint=cp, resume=True)
    # only the calibration ran again: its steps are all the resumed sweep took
    cal = b["scaling"]["calibration"]
    assert len(cal["tries"]) == 1 and b["steps"] == cal["steps"] < a["steps"]
    assert a["steps"] == a["scaling"]["calibration"]["steps"] + sum(a["scaling"]["steps"].values())
    assert [p["G_star_Pa"] for p in a["points"]] == [p["G_star_Pa"] for p in b["points"]]
