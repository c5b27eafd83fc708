"""The ``bridging`` softening shape (contacts/softening.py: the bilinear first branch to a knee at force ratio
ψ, then a tail to the opening w_tail) on two disks against closed forms: the two-branch envelope in both
modes, the area = the energy the parameters imply, unloading to the origin along the secant from the tail,
the snap-back minimum (the first branch's), the nulls (ψ = 0, w_tail = δc: bitwise the bilinear bond),
refusals."""
import copy
import json
import math

import numpy as np
import pytest

from asphalt_dem.errors import InputError
from dem2d import params as prm
from dem2d.contacts import softening as soft
from dem2d_testutil import area, drive_two_disk, two_disk

R = 1e-3
A = 2 * R * 1.0
LIN = dict(law="linear", kn=1e10, ks=4e9, tensile_strength_Pa=5e6, shear_strength_Pa=10e6, friction=0.5)
FT, TS = 5e6 * A, 10e6 * A
PSI, TAIL = 0.3, 4.0  # knee's force ratio; the tail's end as a multiple of the first branch's δc


def gmin():
    return prm.min_fracture_energy_J_m2({"classes": {"mortar": dict(LIN, softening="bilinear")}}, "mortar", R)


def bridged(ratio=5.0, psi=PSI, tail=TAIL, **extra):
    """Two fixed disks with a bridging bond of G_f = ratio × G_min; the tail ends at ``tail`` × δcn."""
    GI = ratio * gmin()[0]
    dcn = soft.critical_opening(GI, FT, A, 1)
    p = dict(LIN, softening="bridging", fracture_energy_J_m2=GI, bridging_force_ratio=psi,
             bridging_opening_m=tail * dcn, **extra)
    s = two_disk(p)
    s.fix([0, 1])
    return s, GI


def test_envelope_is_the_two_branch_closed_form():
    """φ: 1 − κ to the knee (1 − ψ, ψ), then linear to (κ_end, 0); continuous; area ½(1 + ψ(κ_end − 1))."""
    k = np.linspace(0, 5, 50001)
    f = soft.phi(k, 3, PSI, TAIL)
    assert soft.phi(1 - PSI, 3, PSI, TAIL) == pytest.approx(PSI)
    assert np.all(np.diff(f) <= 0) and f[-1] == 0 and np.max(np.abs(np.diff(f))) < 1.1 * (k[1] - k[0])
    assert np.trapezoid(f, k) == pytest.approx(0.5 * (1 + PSI * (TAIL - 1)), rel=1e-6)
    assert soft.total_energy(2.0, PSI, TAIL) == pytest.approx(2.0 * 0.5 * (1 + PSI * (TAIL - 1)) / 0.5)
    # ψ = 0 and κ_end = 1 are the bilinear shape
    assert np.allclose(soft.phi(k, 3, 0.0, TAIL), soft.phi(k, 1)) and np.allclose(soft.phi(k, 3, PSI, 1.0),
                                                                                   soft.phi(k, 1))


@pytest.mark.parametrize("mode", ["I", "II"])
def test_force_opening_follows_the_envelope_and_its_area_is_the_total_energy(mode):
    """Pure mode I (pull) and II (slip) to beyond the tail's end: peak = the strength force, the curve on the
    two-branch envelope (force vs cohesive opening), area = G_F A = G_f A (1 + ψ(κ_end − 1)) within 1 %, damage
    only grows, the break is logged at the tail's end with its mode."""
    s, GI = bridged()
    i = soft.C_DCN if mode == "I" else soft.C_DCS
    dc = s.P[5, i]
    assert s.P[5, soft.C_SHAPE] == 3 and s.P[5, soft.C_XEND] == pytest.approx(TAIL) and s.P[5, soft.C_PSI] == PSI
    F = FT if mode == "I" else TS
    k = LIN["kn"] if mode == "I" else LIN["ks"]
    G = GI if mode == "I" else prm.softening_energies(s.params, "mortar", R)[1]
    u_end = 1.05 * (TAIL * dc + F / k)
    r = drive_two_disk(s, [(u_end, 0.0, 8000)] if mode == "I" else [(0.0, u_end, 8000)])
    u, f = (r["un"], r["T"]) if mode == "I" else (r["us"], r["S"])
    assert f.max() == pytest.approx(F, rel=2e-3)
    assert area(u, f) == pytest.approx(soft.total_energy(G, PSI, TAIL) * A, rel=0.01)
    assert not r["bonded"][-1] and s.brk_mode[0] == (1 if mode == "I" else 2)
    m = r["bonded"] & (r["kap"] > 0.02) & (r["kap"] < 0.98 * TAIL)
    delta = u[m] - f[m] / k
    ref = soft.envelope(delta, F, dc, 3, PSI, TAIL)
    assert np.max(np.abs(f[m] - ref)) < 2e-3 * F
    tail = m & (r["kap"] > 1.05 * (1 - PSI))
    assert tail.sum() > 1000  # most of the path lies on the tail
    assert np.all(np.diff(r["kap"][r["bonded"]]) >= 0)


def test_unloading_from_the_tail_goes_to_the_origin_along_the_secant():
    """Opened into the tail, unloaded to a small opening, reloaded: no damage inside, the force on the secant
    through the origin; the energy spent at damage κ is the area
    under the envelope less the secant's triangle, F δc (∫₀^κ φ − ½ κ φ(κ)); the whole path spends G_F A."""
    s, GI = bridged()
    dcn = s.P[5, soft.C_DCN]
    u0 = FT / LIN["kn"]
    u1 = u0 + 1.6 * dcn  # κ ≈ 1.6: on the tail (knee at 0.7)
    # unloaded to a small opening, not into compression: a crack past the knee that closes breaks (next test)
    r = drive_two_disk(s, [(u1, 0, 3000), (0.2 * u0, 0, 2000), (u1, 0, 2000), (1.05 * (u0 + TAIL * dcn), 0, 4000)],
                       energies=True)
    un, T, kap = r["un"], r["T"], r["kap"]
    T1, k1 = T[2999], kap[2999]
    assert 1 - PSI < k1 < TAIL and T1 == pytest.approx(FT * soft.phi(k1, 3, PSI, TAIL), rel=2e-3)
    kk = np.linspace(0, k1, 20001)
    spent = FT * dcn * (np.trapezoid(soft.phi(kk, 3, PSI, TAIL), kk) - 0.5 * k1 * soft.phi(k1, 3, PSI, TAIL))
    assert r["fracture_J"][2999] == pytest.approx(spent, rel=1e-3)
    seg = slice(3000, 7000)
    assert np.all(kap[seg] == k1)
    assert np.allclose(r["fracture_J"][seg], spent, rtol=1e-3)
    op = un[seg] > 0
    sec = T1 / un[2999]
    assert np.allclose(T[seg][op], sec * un[seg][op], rtol=1e-9, atol=1e-9 * FT)
    assert area(un, T) == pytest.approx(soft.total_energy(GI, PSI, TAIL) * A, rel=0.01)
    assert not r["bonded"][-1]


@pytest.mark.parametrize("null", ["psi0", "tail_at_dc"])
def test_the_nulls_are_bitwise_the_bilinear_bond(null):
    """ψ = 0, or the tail ending at the first branch's δc: the class table holds the bilinear shape, and a
    pull through the whole softening gives the bilinear bond's force history to the last bit."""
    out = []
    for sh in ("bilinear", "bridging"):
        GI = 5.0 * gmin()[0]
        p = dict(LIN, softening=sh, fracture_energy_J_m2=GI)
        if sh == "bridging":
            dcn = soft.critical_opening(GI, FT, A, 1)
            p.update(bridging_force_ratio=0.0 if null == "psi0" else PSI,
                     bridging_opening_m=(TAIL if null == "psi0" else 1.0) * dcn)
        s = two_disk(p)
        s.fix([0, 1])
        r = drive_two_disk(s, [(1.2 * (FT / LIN["kn"] + s.P[5, soft.C_DCN]), 0, 3000)])
        out.append((s.P.copy(), r, s.brk_t[0]))
    (Pa, a, ta), (Pb, b, tb) = out
    assert np.array_equal(Pa, Pb)
    assert np.array_equal(a["T"], b["T"]) and np.array_equal(a["kap"], b["kap"]) and ta == tb


def test_snap_back_minimum_is_the_first_branch_s():
    """The minimum G_f is the bilinear one (the first branch is the steeper): at G_f = G_min the bond drops to
    the knee at constant opening (the brittle drop, to ψ F) and then carries the tail; below it, refused."""
    GI = gmin()[0]
    s, _ = bridged(ratio=1.0, tail=TAIL * 20)  # the same tail length in metres as the other tests' ratio 5
    dcn = s.P[5, soft.C_DCN]
    u0 = FT / LIN["kn"]
    r = drive_two_disk(s, [(u0 * 1.5, 0, 3000), (1.05 * (u0 + 20 * TAIL * dcn), 0, 6000)])
    T, un = r["T"], r["un"]
    assert T.max() == pytest.approx(FT, rel=2e-3)
    j = int(np.argmax(T))
    assert T[j + 1] == pytest.approx(PSI * FT, rel=0.02)  # one step: the vertical first branch
    assert area(un, T) == pytest.approx(soft.total_energy(GI, PSI, 20 * TAIL) * A, rel=0.01)
    with pytest.raises(InputError, match=r"classes\.mortar\.fracture_energy_J_m2(.|\n)*minimum"):
        bridged(ratio=0.9)


def test_a_tail_shorter_than_the_first_branch_is_refused_with_the_minimum():
    GI = 5.0 * gmin()[0]
    dcn = soft.critical_opening(GI, FT, A, 1)
    with pytest.raises(InputError, match=rf"classes\.mortar\.bridging_opening_m(.|\n)*at least {dcn:.6g} m"):
        bridged(tail=0.5)
    # ψ = 0 is the null whatever the tail: a start set that carries the shape with no tail yet is the bilinear bond
    s, _ = bridged(tail=0.5, psi=0.0)
    assert s.P[5, soft.C_SHAPE] == soft.SHAPES["bilinear"] and s.P[5, soft.C_XEND] == 1.0


@pytest.mark.parametrize("extra,field,msg", [
    ({"bridging_force_ratio": 1.0}, "bridging_force_ratio", "below 1"),
    ({"bridging_force_ratio": -0.1}, "bridging_force_ratio", "non-negative"),
    ({"bridging_opening_m": 0.0}, "bridging_opening_m", "positive"),
    ({"bridging_opening_m": "x"}, "bridging_opening_m", "not a number"),
    ({"bridging_opening_m": None, "_drop": "bridging_opening_m"}, "bridging_opening_m", "needs"),
    ({"softening": "bilinear"}, "bridging_force_ratio", "key of the 'bridging'"),
])
def test_bad_bridging_keys_name_the_field(tmp_path, extra, field, msg):
    c = {"softening": "bridging", "fracture_energy_J_m2": 50.0, "bridging_force_ratio": 0.2,
         "bridging_opening_m": 1e-3}
    c.update({k: v for k, v in extra.items() if k != "_drop"})
    if "_drop" in extra:
        c.pop(extra["_drop"])
    f = tmp_path / "p.json"
    f.write_text(json.dumps({"base": "sheng2020", "classes": {"mortar": c}}))
    with pytest.raises(InputError, match=rf"classes\.mortar\.{field}(.|\n)*({msg})"):
        prm.load_params(path=f)


def _itt_params(shape, psi=0.0, w_m=0.0):
    p = prm.load_params("sheng2020")
    for name, c in p["classes"].items():
        c["softening"] = shape
        c["fracture_energy_J_m2"] = 4.0 * prm.min_fracture_energy_J_m2(p, name, 0.5e-3, rap_pct=20)[0]
        if shape == "bridging" and name in prm.MORTAR_BEARING_CLASSES:
            c.update(bridging_force_ratio=psi, bridging_opening_m=w_m)
        elif shape == "bridging":
            c["softening"] = "bilinear"  # the grains' own bonds stay bilinear
    return p


def test_itt_with_bridging_bonds_closes_its_energy_budget():
    """A 20 mm ITT, every class softening at G_f = 4 G_min, bilinear and with bridged mortar-bearing bonds
    (ψ = 0.3, tail to 0.05 mm of opening): the bridged budget closes within 1 %, the tails' work is in the
    cohesive dissipation (more of it than the bilinear run's), and bonds sit on their tails at the end. (The post-peak of this small disc hardly moves:
    peak 2.01 → 2.28, travel from the peak to 65 % 0.0051 → 0.0059 mm; docs/itt_vs_lab.md "Crack bridging".)"""
    from dem2d.fixture import make_disc_specimen
    from dem2d.itt import run_itt

    sp = make_disc_specimen(20.0, 0.5, rap_pct=20, seed=5, grain_mm=(1.2, 3.0))
    out = []
    for p in (_itt_params("bilinear"), _itt_params("bridging", 0.3, 5e-5)):
        s, r = run_itt(sp, None, params=p, progress=False, stop_fraction=0.6)
        out.append(s)
    s0, s1 = out
    # bonds still carrying load on their tails at the end (κ beyond the bilinear end, 1, and still bonded)
    assert np.count_nonzero((r.sys.kap > 1.0) & (r.sys.cflag == 1)) > 0
    assert s1["energy"]["closure_pct"] < 1.0
    assert 0 < s1["energy"]["fracture_J"] < s1["energy"]["contact_dissipation_J"]
    assert s1["energy"]["fracture_J"] > s0["energy"]["fracture_J"]


@pytest.mark.parametrize("psi", [1e-6, 0.05])
def test_a_closed_crack_past_the_knee_slips_on_friction_as_the_bilinear_bond(psi):
    """Compressed to half the strength's elastic opening, then slipped 5 δcs: past the knee a closed bond breaks
    and carries μ·fn, as the bilinear bond past κ = 1 does (the tail is what an opened crack carries). Before
    the fix the bridged bond stayed bonded with the tail's ψ-scaled shear only (0.019 N at ψ = 1e-6, 959 N at
    0.05, against μ·fn = 2500 N), so ψ → 0⁺ was not the bilinear bond."""
    GI = 5.0 * gmin()[0]
    dcn = soft.critical_opening(GI, FT, A, 1)
    out = {}
    for name, extra in (("bilinear", dict(softening="bilinear")),
                        ("bridging", dict(softening="bridging", bridging_force_ratio=psi, bridging_opening_m=100 * dcn))):
        s = two_disk(dict(LIN, fracture_energy_J_m2=GI, **extra))
        s.fix([0, 1])
        dcs = s.P[5, soft.C_DCS]
        u0 = FT / LIN["kn"]
        out[name] = drive_two_disk(s, [(-0.5 * u0, 0.0, 500), (-0.5 * u0, 5 * dcs, 4000)])
    b, t = out["bilinear"], out["bridging"]
    fn = -t["T"][-1]
    assert fn == pytest.approx(0.5 * FT, rel=1e-6)
    assert not t["bonded"][-1] and not b["bonded"][-1]
    assert abs(t["S"][-1]) == pytest.approx(LIN["friction"] * fn, rel=1e-6)
    assert abs(t["S"][-1]) == pytest.approx(abs(b["S"][-1]), rel=1e-6)
    # the shear history converges to the bilinear one as ψ → 0 (the first branch is shared up to the knee)
    if psi < 1e-3:
        assert np.max(np.abs(t["S"] - b["S"])) < 2e-3 * TS


def test_a_crack_past_the_knee_that_closes_becomes_the_frictional_contact():
    """Opened into the tail, then pushed into compression: the bond breaks as it closes and from there carries the
    frictional contact's compression at the law's stiffness; a crack opened only to the first branch (before the
    knee) that closes stays bonded (its first branch is the bilinear law's, which also stays bonded there)."""
    s, GI = bridged()
    dcn = s.P[5, soft.C_DCN]
    u0 = FT / LIN["kn"]
    r = drive_two_disk(s, [(u0 + 1.6 * dcn, 0, 3000), (-0.5 * u0, 0, 2000)])
    assert r["bonded"][2999] and not r["bonded"][-1]
    assert -r["T"][-1] == pytest.approx(0.5 * FT, rel=1e-6)
    s2, _ = bridged()
    r2 = drive_two_disk(s2, [(u0 + 0.3 * dcn, 0, 3000), (-0.5 * u0, 0, 2000)])  # κ ≈ 0.3 < 1 − ψ = 0.7
    assert r2["bonded"][-1] and 0.0 < r2["kap"][-1] < 1 - PSI
