"""The ITT: quasi-static honesty, energy budget, determinism, threads, checkpoints, CLI, measured curves."""
import copy
import json

import numpy as np
import pytest

from asphalt_dem.cli import main
from dem2d import params as prm
from dem2d.engine import System
from dem2d.fixture import make_disc_specimen
from dem2d.itt import run_itt
from dem2d_testutil import ELASTIC
from asphalt_dem.specimen_io import save_specimen


@pytest.fixture(scope="module")
def tiny():
    """20 mm disc, 0.5 mm disks (~330 disks), aggregates, RAP and mortar."""
    return make_disc_specimen(20.0, 0.5, rap_pct=20, seed=5, grain_mm=(1.2, 3.0))


@pytest.fixture(scope="module")
def tiny_default(tiny):
    # determinism, resume and the CLI's outputs do not depend on the preset's numbers: the fast project2026
    return run_itt(tiny, None, preset="project2026", progress=False)


def test_itt_plausible_and_rate_scaling_insensitive(small_mix):
    """Halving the rate scaling (twice the steps) changes the peak load by at most 3 % (30 mm disc, 757
    disks; the peak of a brittle lattice also scatters by a few % with any perturbation of the path).

    On the default preset, sheng2020 (Sheng et al. Tables 4-5): measured 3.263 -> 3.270 kN (0.2 %), ITS 1.38
    MPa, 0.58 mm at the peak, 289 tensile / 22 shear breaks, closure 0.002 %."""
    s1, r1 = run_itt(small_mix, None, progress=False)
    assert s1["preset"] == "sheng2020"
    s2, _ = run_itt(small_mix, None, progress=False, steps_to_reference=2 * r1.steps_to_reference)
    assert abs(s2["peak_load_kN"] / s1["peak_load_kN"] - 1) < 0.03, (s1["peak_load_kN"], s2["peak_load_kN"])
    assert s2["scaling"]["time_scale"] == pytest.approx(0.5 * s1["scaling"]["time_scale"], rel=1e-9)
    # (the ITS itself is checked against the bond strength in test_dem2d_brazilian: its_follows_bond_strength)
    assert 0.02 < s1["displacement_at_peak_mm"] < 3.0
    assert s1["broken_bonds"]["total"] > 0 and s1["broken_bonds"]["tensile"] > s1["broken_bonds"]["shear"]
    # post-peak stop as asked
    d, f = r1.curve()
    assert f[-1] < 0.7 * f.max()
    assert s1["energy"]["closure_pct"] < 1.0
    # the closure cannot see a wrong stored energy (dissipation is defined as work minus stored):
    # a second law demands that what the contacts dissipated is not negative
    assert s1["energy"]["contact_dissipation_J"] >= 0.0


def test_undamped_elastic_energy_budget_closes():
    p = copy.deepcopy(ELASTIC)
    p["damping"] = 0.0
    p["plate"]["friction"] = 0.0
    s = System(make_disc_specimen(50.0, 1.25, homogeneous="aggregate"), p, require_phases=False, threads=1)
    v = 1e-4 / (3000 * s.dt)
    s.set_plates(-v / 2, v / 2)
    s.step(3000)
    e = s.energies()
    assert e["damping_J"] == 0.0
    assert abs(e["plate_work_J"] - (e["strain_energy_J"] + e["kinetic_J"])) < 0.01 * e["plate_work_J"]
    assert abs(e["contact_dissipation_J"]) < 0.01 * e["plate_work_J"]


def test_same_seed_same_result(tiny, tiny_default):
    again = make_disc_specimen(20.0, 0.5, rap_pct=20, seed=5, grain_mm=(1.2, 3.0))
    s, r = run_itt(again, None, preset="project2026", progress=False)
    d0, f0 = tiny_default[1].curve()
    d1, f1 = r.curve()
    assert np.array_equal(f0, f1) and np.array_equal(d0, d1)
    other = make_disc_specimen(20.0, 0.5, rap_pct=20, seed=6, grain_mm=(1.2, 3.0))
    assert not np.array_equal(other.phase, again.phase)


def test_serial_equals_parallel(small_mix):
    """Two threads (two force buffers) give the serial result within round-off (before any bond breaks).

    Without local damping: its sign(v) switch is discontinuous, so round-off differences in a velocity near
    zero flip a force of alpha |F| and grow to a visible (0.3 %) difference; physics unchanged."""
    p = prm.load_params("sheng2020")
    p["damping"] = 0.0
    for c in p["classes"].values():
        c["tensile_strength_Pa"] = c["shear_strength_Pa"] = 1e12
    out = []
    for th in (1, 2):
        s = System(small_mix, p, threads=th, time_scale=1e4)
        assert s.fbuf.shape[0] == th
        s.set_plates(-0.2, 0.2)
        s.step(1500)
        out.append((s.pos.copy(), s.fn.copy(), s.load()))
    scale = np.abs(out[0][1]).max()
    assert np.allclose(out[0][0], out[1][0], rtol=0, atol=1e-14)
    assert np.allclose(out[0][1], out[1][1], rtol=0, atol=1e-9 * scale)
    assert out[0][2] == pytest.approx(out[1][2], rel=1e-9)


def test_checkpoint_resume_gives_the_uninterrupted_result(tiny, tiny_default, tmp_path):
    s1, r1 = tiny_default
    part, _ = run_itt(tiny, tmp_path, preset="project2026", progress=False, pictures=False,
                      max_steps=r1.sys.steps // 2)
    assert (tmp_path / "checkpoint.npz").exists() and part["steps"] < s1["steps"]
    s2, r2 = run_itt(tiny, tmp_path, preset="project2026", progress=False, pictures=False, resume=True)
    assert s2["steps"] == s1["steps"]
    assert s2["peak_load_kN"] == s1["peak_load_kN"]
    assert np.array_equal(r2.curve()[1], r1.curve()[1])


def test_cli_writes_contract_outputs_and_compares_measured(tiny, tiny_default, tmp_path):
    spec = tmp_path / "spec.npz"
    save_specimen(spec, tiny)
    # a "lab" curve: the simulated one, 10 % stronger (so the peak error is known: -1/11)
    d, f = tiny_default[1].curve()
    lab = tmp_path / "lab.csv"
    lab.write_text("specimen,displacement_mm,load_kN\n" + "".join(f"A,{a},{1.1 * b}\n" for a, b in zip(d, f)))
    out = tmp_path / "out"
    rc = main(["itt", str(spec), "--out", str(out), "--no-progress", "--measured", str(lab),
               "--preset", "project2026"])
    assert rc == 0
    for name in ("curve.csv", "summary.json", "curve.png", "force_chains_initial.png", "force_chains_final.png",
                 "velocity_initial.png", "velocity_final.png", "cracks.png"):
        assert (out / name).stat().st_size > 0, name
    assert (out / "curve.csv").read_text().splitlines()[0] == "displacement_mm,load_kN"
    summ = json.loads((out / "summary.json").read_text())
    for k in ("peak_load_kN", "its_MPa", "displacement_at_peak_mm", "n_disks", "n_contacts", "broken_bonds",
              "scaling", "wall_s", "steps", "energy"):
        assert k in summ
    assert summ["its_MPa"] == pytest.approx(2 * summ["peak_load_kN"] * 1e3 / (np.pi * 0.02 * 0.05) / 1e6)
    # the old preset says in the summary that its numbers are the project's, not the published tables
    assert summ["preset"] == "project2026" and "not the values" in summ["params_provenance"]
    # and the summary carries the full parameter set it ran with: itt --params takes it back unchanged
    assert summ["params"] == prm.load_params("project2026")
    (tmp_path / "again.json").write_text(json.dumps(summ["params"]))
    assert prm.load_params(path=tmp_path / "again.json") == summ["params"]
    m = summ["measured"]["specimens"]["A"]
    assert m["peak_load_error_pct"] == pytest.approx(100 * (1 / 1.1 - 1), abs=0.01)
    assert m["displacement_at_peak_error_mm"] == pytest.approx(0.0, abs=1e-9)
    assert m["initial_stiffness_error_pct"] == pytest.approx(100 * (1 / 1.1 - 1), abs=0.5)
    # lab = 1.1 × sim at the same points, so the RMS difference is 0.1·rms(sim) over those points
    # and its share of the lab peak is 0.1·rms(sim)/(1.1·max(sim)) exactly
    assert m["curve_rms_pct_of_peak"] == pytest.approx(100 * 0.1 * np.sqrt(np.mean(f ** 2)) / (1.1 * f.max()),
                                                       rel=1e-6)


def test_ctrl_c_keeps_complete_files(tiny, tmp_path, monkeypatch):
    """An interrupt mid-run leaves a complete curve.csv and the last checkpoint, nothing half-written."""
    from dem2d import itt

    calls = {"n": 0}
    orig = itt.IttRun.advance

    def advance(self, n_chunks=1):
        calls["n"] += 1
        if calls["n"] == 6:
            raise KeyboardInterrupt
        return orig(self, n_chunks)

    monkeypatch.setattr(itt.IttRun, "advance", advance)
    with pytest.raises(KeyboardInterrupt):
        run_itt(tiny, tmp_path, progress=False, checkpoint_every_s=0.0)
    lines = (tmp_path / "curve.csv").read_text().splitlines()
    assert lines[0] == "displacement_mm,load_kN" and len(lines) > 10
    assert all(len(l.split(",")) == 2 for l in lines)
    assert (tmp_path / "checkpoint.npz").exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no temporary files left


def test_mass_scaling_is_explicit(tiny):
    """Density scaling ×4 doubles the time step and is reported; the viscosities follow the time scale."""
    a = System(tiny, prm.load_params())
    b = System(tiny, prm.load_params(), mass_scale=4.0)
    assert b.dt == pytest.approx(2 * a.dt, rel=1e-12)
    s, _ = run_itt(tiny, None, progress=False, mass_scale=4.0, max_steps=200)
    sc = s["scaling"]
    assert sc["mass_scale"] == 4.0 and sc["viscosity_factor"] == pytest.approx(1 / sc["time_scale"])
    assert sc["lab_time_equivalent_s"] == pytest.approx(sc["simulated_time_s"] * sc["time_scale"])


def test_overlap_blow_up_near_the_peak_says_the_disc_flows():
    """An overlap blow-up while the load is still near its peak is a disc that flows (the mortar relaxes faster
    than the bonds load): the error names the two fixes; a blow-up after the load has dropped keeps the
    engine's own message."""
    from dem2d.itt import IttRun

    run = IttRun(make_disc_specimen(12.0, 0.5, rap_pct=0, seed=1, grain_mm=(1.2, 2.5)), prm.load_params(),
                 rate_mm_min=1.0)
    engine_msg = "blow-up at step 10: contact overlap 0.50 radii (bound 0.5); lower the time step or the loading rate"
    run.disp, run.force, run.peak_i = [0.0, 1e-4, 3e-4], [0.0, 1000.0, 980.0], 1
    msg = run._why_blow_up(engine_msg)
    assert msg.startswith(engine_msg) and "flows instead of cracking" in msg
    assert "98 % of its peak" in msg and "--rate-mm-min" in msg and "core_overlap_fraction" in msg
    assert "2.5 % of the diameter" in msg  # 0.3 mm of a 12 mm disc
    run.force = [0.0, 1000.0, 500.0]  # cracked: the load fell, the overlap is something else
    assert run._why_blow_up(engine_msg) == engine_msg
    assert run._why_blow_up("blow-up at step 3: velocity 1e9 m/s") == "blow-up at step 3: velocity 1e9 m/s"
