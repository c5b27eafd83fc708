"""dem3d presets: the seed papers' numbers in place (docs/seeds.md), cheap checks without a DEM run."""
import json

import numpy as np
import pytest

from asphalt_dem.errors import InputError
from dem3d import dsr, dynmod
from dem3d.presets import read_params
from dem3d.presets import PRESETS, VIGNALI_TABLE5, expand, resolve
from dem3d.specimen import phase_volume_fractions, sc_cylinder


def test_registry_names_and_errors(tmp_path):
    assert {"vignali-massma", "vignali-mas0.7", "vignali-mas1.2", "lin-dsr", "capsule-prism"} <= set(PRESETS)
    for name, p in PRESETS.items():
        assert p["command"] in ("dsr", "dynmod") and p["provenance"]["paper"], name
    with pytest.raises(InputError, match="vignali-massma"):  # an unknown name lists the known ones
        resolve("vignali-mas2.0")
    r = resolve("vignali-massma")
    r["Km_Pa"] = 0.0
    assert PRESETS["vignali-massma"]["Km_Pa"] == 22.67e6  # a copy, the registry unchanged
    # --params NAME, and a P.json naming a preset with overrides (the overrides win)
    assert read_params("vignali-mas0.7")["Cm_Pa_s"] == 37.46e6
    f = tmp_path / "p.json"
    f.write_text(json.dumps({"preset": "lin-dsr", "Km_Pa": 1e6, "Cm_Pa_s": 2e6, "Kk_Pa": 3e5, "Ck_Pa_s": 4e5}))
    p = read_params(f)
    assert p["diameter_mm"] == 5.0 and p["Km_Pa"] == 1e6 and p["bitumen_filler_rule"] == "lin"
    assert expand({"Km_Pa": 1.0}) == {"Km_Pa": 1.0}
    with pytest.raises(InputError, match="Km_Pa"):  # Lin prints no Burgers values: refused, named
        dsr.Mastic.from_params(resolve("lin-dsr"))


def test_vignali_table5_from_table4_ratios_and_table3_densities():
    """Eqs. 5–7 (the code's phase_volume_fractions) on Table 4's R_f, R_r with Table 3's particle
    densities (2.73, 1.01 Mg/m³; bitumen S_b = 1.03, not printed) give Table 5 within one point of
    its printed integers (MasSMA 33.9/0/66.1 is printed 33/0/67: cut, not rounded), the DEM text's
    sphere densities (1040/2560/1200) do not (MasSMA 35.6 % filler, 2.6 points off): the preset takes
    Table 5's fractions."""
    R = {"MasSMA": (1.36, 0.0), "Mas1.2": (0.59, 0.14), "Mas0.7": (0.67, 0.10)}
    for name, (rf, rr) in R.items():
        v = phase_volume_fractions({"bitumen": 1.0, "limestone": rf, "rubber": rr},
                                   {"bitumen": 1030.0, "limestone": 2730.0, "rubber": 1010.0})
        vf, vr, vb = VIGNALI_TABLE5[name]
        assert abs(100 * v["limestone"] - vf) < 1.0 and abs(100 * v["rubber"] - vr) < 1.0
        assert abs(100 * v["bitumen"] - vb) < 1.0
        p = resolve(f"vignali-{name.lower()}-mastic")
        assert p["filler_volume_fraction"] == vf / 100 and p["rubber_volume_fraction"] == vr / 100
    dem = phase_volume_fractions({"bitumen": 1.0, "limestone": 1.36}, {"bitumen": 1040.0, "limestone": 2560.0})
    assert 100 * dem["limestone"] == pytest.approx(35.6, abs=0.05)


def test_vignali_eqs15_18_normal_equals_shear_and_the_wall():
    """Eqs. 15–18 (normal = shear) put the same coefficients on a bitumen contact's two directions;
    without them the normal ones are 1.5× (E = 3G). The cylinder wall of 10² N/m (§3.2.2) is read."""
    spec = sc_cylinder(3e-3, 1e-3, 0.5e-3)
    m = dsr.Mastic.from_params(resolve("vignali-massma"))
    assert m.normal_equals_shear and m.cylinder_wall_N_m == 1e2
    _, laws, names = dsr.mastic_laws(spec, m)
    (_, pn, ps), = laws
    assert pn == ps
    _, laws, _ = dsr.mastic_laws(spec, dsr.Mastic.from_params({**resolve("vignali-massma"),
                                                               "normal_equals_shear": False}))
    assert laws[0][1]["Km"] == pytest.approx(1.5 * laws[0][2]["Km"])


def test_lin_eq62_and_eq63_in_the_dsr_law_table():
    """The DSR's bitumen–limestone contact is Eq. 6.3 on the filler spring of Eq. 6.2 (A = π r²,
    2R = d, Ks = Kn/(2(1+ν))), with no cap unless asked; "series" is the named 2× extension."""
    spec = sc_cylinder(4e-3, 1e-3, 0.5e-3)
    P = {"Km_Pa": 2.0e7, "Cm_Pa_s": 4.0e7, "Kk_Pa": 1.0e6, "Ck_Pa_s": 5.0e6, "filler_volume_fraction": 0.3}
    from dem3d.specimen import assign_phases, LIMESTONE

    assign_phases(spec, {LIMESTONE: 0.3}, seed=0)
    d = spec.spacing
    for rule in ("lin", "series"):
        m = dsr.Mastic.from_params({**P, "bitumen_filler_rule": rule})
        _, laws, names = dsr.mastic_laws(spec, m)
        L = dict(zip(names, laws))
        bb, bf, ff = L["bitumen-bitumen"], L["bitumen-limestone"], L["limestone-limestone"]
        E = 2 * (1 + 0.25) * 20e9
        kn = np.pi * (d / 2) ** 2 * E / d
        assert ff[1]["k"] == pytest.approx(kn) and ff[2]["k"] == pytest.approx(kn / 2.5)
        for dirn, kf in ((1, kn), (2, kn / 2.5)):
            b, x = bb[dirn], bf[dirn]
            fac = 1.0 if rule == "lin" else 2.0
            assert x["Km"] == pytest.approx(fac / (1 / b["Km"] + 1 / kf), rel=1e-12)
            assert (x["Cm"], x["Kk"], x["Ck"]) == pytest.approx((fac * b["Cm"], fac * b["Kk"], fac * b["Ck"]))
            if rule == "lin":
                assert x["Km"] < b["Km"]  # softer than a bitumen–bitumen contact, never stiffer
    m = dsr.Mastic.from_params({**P, "filler_cap": 10.0})
    _, laws, names = dsr.mastic_laws(spec, m)
    L = dict(zip(names, laws))
    assert L["limestone-limestone"][1]["k"] == pytest.approx(10.0 * L["bitumen-bitumen"][1]["Km"])


def test_capsule_prism_preset_counts():
    """The preset's prism: 80 × 50 × 50 mm of 1.95 mm elements = 28,392 (27,040 free, the paper's
    27,646 particles) with ~2,600 aggregate grains > 2 mm (the paper's 2,739); 0.30 wt % of the
    mixture is the count the element masses give."""
    p = resolve("capsule-prism")
    g = {float(k): float(v) for k, v in p["gradation_mm"].items()}
    spec = dynmod.build_prism(tuple(x * 1e-3 for x in p["size_mm"]), p["element_mm"] * 1e-3,
                              p["aggregate_fraction"], g, 0)
    assert spec.n == 28392 and int((spec.group == 0).sum()) == 27040
    n_agg = len(np.unique(spec.grain[spec.grain >= 0]))
    assert 2300 < n_agg < 3100
    share = dynmod.mastic_mass_share(spec)
    mask = dynmod.pick_modified(spec, 0.003)
    free = spec.group == 0
    nm = int(((spec.phase == 1) & free).sum())
    assert mask.sum() == round(0.003 / (share / nm))
    assert dynmod.pick_modified(spec, n_elements=235).sum() == 235
