"""Binder sweep → mortar contacts, IDEAL-CT points ↔ ITT curves (dem2d.mortar, dem2d.idealct). Self-made data;
the FHWA data is read only where ../shared holds it. (Gradation → specimen: tests/imaging/test_sections.py.)"""
import math
from pathlib import Path

import numpy as np
import pytest

from asphalt_dem.errors import InputError

SHARED = Path(__file__).resolve().parents[2] / ".." / "shared" / "data" / "fhwa-ptf-polymer"


# ------------------------------------------------------------------------------------ binder → mortar

PLANTED = {"Km_Pa": 2.0e7, "Cm_Pa_s": 5.0e6, "Kk_Pa": 3.0e6, "Ck_Pa_s": 1.0e6, "Ea_J_mol": 1.5e5}


def test_binder_to_mortar_recovers_planted_burgers():
    """A Burgers binder with Arrhenius shifts planted at 10/22/34 °C: the chain (TTS fit of the isotherms,
    the 25 °C window, a Burgers fit) gives back the planted 25 °C Burgers set, and the mortar contacts are
    factor × 3G (normal) and normal/2.5 (shear), whose contact law reproduces factor × 3 G*(ω)."""
    from dem2d.contacts import burgers as law
    from dem2d.mortar import binder_burgers, mortar_contacts
    from rheology.synthetic import make_sweep

    sw, _, _ = make_sweep("burgers+tts:arrhenius", PLANTED, noise_pct=0.5, noise_deg=0.1, seed=2, tref_C=25.0,
                          temperatures_C=(10.0, 22.0, 34.0, 58.0), omega=2 * np.pi * np.logspace(-2, 1, 12))
    b = binder_burgers(sw, 25.0, model="burgers+tts:arrhenius", fit_temperatures_C=(10, 34))
    assert b["master"]["fit_temperatures_C"] == [10.0, 22.0, 34.0]  # 58 °C left out
    for k in ("Km_Pa", "Cm_Pa_s", "Kk_Pa", "Ck_Pa_s"):
        assert b["burgers_G"][k] == pytest.approx(PLANTED[k], rel=0.02), k
    S = 7.0
    c = mortar_contacts(b["burgers_G"], S)
    for k, m in zip(("Km", "Cm", "Kk", "Ck"), ("Km_Pa", "Cm_Pa_s", "Kk_Pa", "Ck_Pa_s")):
        assert c[k + "n"] == pytest.approx(S * 3.0 * b["burgers_G"][m], rel=1e-12)
        assert c[k + "s"] == pytest.approx(c[k + "n"] / 2.5, rel=1e-12)
    w = 2 * np.pi * np.logspace(-2, 1, 7)
    Gc = law.complex_modulus(w, c["Kmn"], c["Cmn"], c["Kkn"], c["Ckn"]) / (3.0 * S)
    Gp = law.complex_modulus(w, *(PLANTED[k] for k in ("Km_Pa", "Cm_Pa_s", "Kk_Pa", "Ck_Pa_s")))
    assert np.max(np.abs(Gc / Gp - 1)) < 0.02
    with pytest.raises(InputError, match="factor"):
        mortar_contacts(b["burgers_G"], -1.0)


def test_with_mortar_sets_only_the_mortar_classes():
    from dem2d.mortar import mortar_contacts, with_mortar
    from dem2d.params import load_params, validate

    base = load_params("sheng2020")
    kmn0 = base["classes"]["mortar"]["Kmn"]
    c = mortar_contacts({k: PLANTED[k] for k in ("Km_Pa", "Cm_Pa_s", "Kk_Pa", "Ck_Pa_s")}, 10.0)
    p = with_mortar(base, c)
    validate(p, None)
    assert p["classes"]["mortar"]["Kmn"] == c["Kmn"] and p["classes"]["agg_mortar"]["Cks"] == c["Cks"]
    assert p["classes"]["agg_mortar"]["Kn"] == base["classes"]["agg_mortar"]["Kn"]  # series spring kept
    assert p["classes"]["rap_mortar"] == base["classes"]["rap_mortar"]
    assert base["classes"]["mortar"]["Kmn"] == kmn0 != c["Kmn"]  # the input is not changed
    assert p["classes"]["mortar"]["core_overlap_fraction"] == 0.2 and "core_overlap_fraction" not in p["classes"]["rap_mortar"]
    assert "core_overlap_fraction" not in with_mortar(base, c, core=None)["classes"]["mortar"]


# ------------------------------------------------------------------------------------ IDEAL-CT points

def _spec(**kw):
    e = {"specimen": "a", "lane": 1.0, "ltoa": 0.0, "diameter_mm": 150.0, "thickness_mm": 60.0,
         "rate_mm_min": 50.0, "temperature_C": 25.0, "peak_mm": 3.0, "peak_kN": 18.0,
         "post_mm": {85: 4.0, 75: 4.4, 65: 4.8}, "post_kN": {85: 15.3, 75: 13.5, 65: 11.7}}
    e.update(kw)
    return e


def test_similarity_keeps_stress_strain_and_time():
    from dem2d.idealct import to_section

    e = _spec()
    s = to_section(e, 100.0, 50.0)
    its = lambda x: 2 * x["peak_kN"] / (math.pi * x["diameter_mm"] * x["thickness_mm"])  # noqa: E731
    assert its(s) == pytest.approx(its(e), rel=1e-12)
    assert s["peak_mm"] / s["diameter_mm"] == pytest.approx(e["peak_mm"] / e["diameter_mm"], rel=1e-12)
    assert s["peak_mm"] / s["rate_mm_min"] == pytest.approx(e["peak_mm"] / e["rate_mm_min"], rel=1e-12)
    assert s["post_mm"][65] == pytest.approx(4.8 * 100 / 150)


def test_curve_points_and_compare_on_a_drawn_curve():
    """A piecewise-linear curve with known crossings: the post-peak travel, the work and the errors."""
    from dem2d.idealct import compare, curve_points

    d = np.array([0.0, 1.0, 2.0, 2.5, 3.0])
    f = np.array([0.0, 8.0, 10.0, 8.0, 6.0])  # peak 10 at 2.0; 8.5 at 2.375, 7.5 at 2.625, 6.5 at 2.875
    c = curve_points(d, f)
    assert c["peak_kN"] == 10.0 and c["displacement_at_peak_mm"] == 2.0
    for q, want in ((85, 0.375), (75, 0.625), (65, 0.875)):
        assert c["post_peak_travel_mm"][q] == pytest.approx(want, abs=1e-12)
    assert c["work_J"][85] == pytest.approx(4 + 9 + 0.375 * (10 + 8.5) / 2, rel=1e-12)
    e = _spec(peak_mm=2.5, peak_kN=12.5, post_mm={85: 3.0, 75: 3.5, 65: 4.0})
    r = compare(c, e)
    assert r["peak_load_error_pct"] == pytest.approx(-20.0)
    assert r["displacement_at_peak_error_pct"] == pytest.approx(-20.0)
    errs = [100 * (0.375 - 0.5) / 0.5, 100 * (0.625 - 1.0) / 1.0, 100 * (0.875 - 1.5) / 1.5]
    assert r["post_peak_displacement_error_pct"] == pytest.approx(np.mean(np.abs(errs)))
    # a run that stopped before 65 %: counted with its last travel beyond the peak, flagged
    c2 = curve_points(d[:4], f[:4])
    assert c2["post_peak_travel_mm"][65] is None
    r2 = compare(c2, e)
    assert r2["post_peak"][65]["reached"] is False and r2["post_peak"][65]["model_mm"] == pytest.approx(0.5)


def test_parallel_slices_add_loads_under_one_travel():
    """Side-by-side sections under one plate travel: the mean load at each travel, exact for piecewise-linear
    curves; two brittle triangles whose peaks are 1 mm apart give a stack that declines over their spread."""
    from dem2d.idealct import curve_points, parallel_slices

    a = ([0.0, 1.0, 2.0], [0.0, 10.0, 0.0])
    b = ([0.0, 2.0, 3.0], [0.0, 10.0, 0.0])
    d, f = parallel_slices([a, b])
    assert d.tolist() == [0.0, 1.0, 2.0, 3.0]
    assert f.tolist() == pytest.approx([0.0, 7.5, 5.0, 0.0], abs=1e-12)
    c = curve_points(d, f)  # peak 7.5 at 1; 85 % = 6.375 on the -2.5 kN/mm segment, 65 % = 4.875 on the -5 one
    assert c["peak_kN"] == pytest.approx(7.5) and c["displacement_at_peak_mm"] == 1.0
    assert c["post_peak_travel_mm"][85] == pytest.approx(1.125 / 2.5, abs=1e-12)
    assert c["post_peak_travel_mm"][65] == pytest.approx(1.0 + 0.125 / 5.0, abs=1e-12)
    # one section alone (or N copies of it) is itself
    d1, f1 = parallel_slices([a, a, a])
    assert d1.tolist() == a[0] and f1.tolist() == pytest.approx(a[1], abs=1e-12)
    # a run stopped early (at 60 % of its peak): its load held (upper bound) or dropped (lower bound)
    short = ([0.0, 1.0, 1.5], [0.0, 10.0, 6.0])
    dh, fh = parallel_slices([short, b], fill="hold")
    dz, fz = parallel_slices([short, b], fill="zero")
    assert dh.tolist() == dz.tolist() == [0.0, 1.0, 1.5, 2.0, 3.0]
    assert fh.tolist() == pytest.approx([0.0, 7.5, 6.75, 8.0, 3.0], abs=1e-12)
    assert fz.tolist() == pytest.approx([0.0, 7.5, 6.75, 5.0, 0.0], abs=1e-12)
    with pytest.raises(ValueError, match="backwards"):
        parallel_slices([([0.0, 2.0, 1.0], [0.0, 1.0, 0.5])])
    with pytest.raises(ValueError, match="fill"):
        parallel_slices([a], fill="mean")


def test_written_curves_read_back_as_itt_curves(tmp_path):
    from asphalt_dem.measurements import load
    from dem2d.idealct import to_section, write_curves

    pts = [to_section(_spec(specimen=n, lane=float(k)), 100.0, 62.0) for k, n in enumerate(("a", "b"), 1)]
    p = write_curves(tmp_path / "c.csv", pts)
    m = load(p)
    assert [c.specimen for c in m.itt] == ["a", "b"]
    c = m.itt[0]
    assert np.allclose(c.displacement_mm, [0.0, 2.0, 4 * 2 / 3, 4.4 * 2 / 3, 4.8 * 2 / 3], rtol=1e-5)
    assert c.load_kN[1] == pytest.approx(18.0 * (100 / 150) * (62 / 60), rel=1e-5)


@pytest.mark.skipif(not SHARED.exists(), reason="../shared/data/fhwa-ptf-polymer is not here")
def test_fhwa_points_scatter_matches_the_data_readme():
    """The replicate scatter per condition, computed from the points, is the data README's table
    (computed there from the summary file)."""
    from dem2d.idealct import condition_stats, load_points, load_summary

    pts = load_points(SHARED / "ideal_ct_points.csv")
    assert len(pts) == 44
    st = condition_stats(pts, load_summary(SHARED / "ideal_ct_summary.csv"))
    readme = {(1, 0): 7.1, (1, 1): 0.6, (2, 0): 5.0, (2, 1): 8.0, (3, 0): 4.2, (3, 1): 3.6, (4, 0): 3.7, (4, 1): 1.8}
    for k, v in readme.items():
        assert st[k]["scatter_peak_load_pct"] == pytest.approx(v, abs=0.06), k
    assert st[(1, 0)]["its_MPa"] == pytest.approx(1.30, abs=0.006)
    assert 11000 < st[(1, 0)]["fracture_energy_J_m2"] < 14000


# ------------------------------------------------------------------------------- the mortar's hard core
def _creep_two_disk(core, F0, t_end, record_until=None):
    """Disk 1 pushed onto the fixed disk 0 by F0 (Burgers mortar contact, ± a hard core); overlaps by time."""
    import sys

    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from dem2d_testutil import BURGERS, two_disk

    lawp = dict(BURGERS, **({"core_overlap_fraction": core} if core is not None else {}))
    s = two_disk(lawp, damping=0.7)
    s.fix([0])
    s.fext[1, 0] = -F0
    ts, us = [], []
    while s.time < t_end:
        s.step(200)
        ts.append(s.time)
        us.append(s.pos0[1, 0] - s.pos[1, 0])
    return s, np.array(ts), np.array(us)


def test_hard_core_stops_the_creep_at_its_closed_form_limit():
    """Constant compression on a bonded Burgers contact: without a core the overlap creeps without bound
    (t/Cm); with core_overlap_fraction h it tends to h·r + F/k (k the law's instantaneous stiffness Km: the
    law relaxes to zero force at constant overlap and the core carries F)."""
    from dem2d.contacts import core
    from dem2d_testutil import BURGERS

    r, h, F0 = 1e-3, 0.1, 50.0
    k = BURGERS["Kmn"]
    lim = core.creep_limit(F0, r, h, k)
    s1, t1, u1 = _creep_two_disk(h, F0, 3.0)
    s0, t0, u0 = _creep_two_disk(None, F0, 1.2)  # (it reaches the blow-up bound, half a radius, at ~1.4 s)
    assert abs(u1[-1] - lim) < 0.05 * (F0 / k), (u1[-1], lim)
    # … at the closed-form rate: the slowest pole of the Burgers law with the core in parallel
    rate = core.creep_rates(BURGERS["Kmn"], BURGERS["Cmn"], BURGERS["Kkn"], BURGERS["Ckn"], k)[0]
    w = (t1 > 1.5) & (t1 < 3.0)
    slope = np.polyfit(t1[w], np.log(lim - u1[w]), 1)[0]
    assert abs(slope / rate - 1) < 0.03, (slope, rate)
    assert u0[-1] > 3 * lim  # the plain Burgers contact keeps flowing
    # the core is inert below its threshold: the same path until the overlap first reaches h·r
    # (the time steps differ: the core enters the critical step, so compare at equal times by interpolation)
    m = t1 < t1[np.argmax(u1 > h * r)]
    assert m.sum() > 10
    assert np.allclose(np.interp(t1[m], t0, u0), u1[m], rtol=2e-3, atol=1e-3 * h * r)
    # the energy budget closes with the core's stored energy counted
    e = s1.energies()
    assert abs(e["residual_J"]) < 1e-3 * e["external_work_J"], e
    assert e["strain_energy_J"] >= float(core.stored(u1[-1], r, h, k)) * (1 - 1e-6)
