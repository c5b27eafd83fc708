"""Fracture and friction from two disks (issue 14): a brittle bond breaks at σ_t·2r·t in tension and at
τ·2r·t in shear — each criterion on its own, also in mixed loading — with its mode logged; afterwards the
contact's shear never exceeds μ·Fn; a disk sliding on a plate is held at μ·Fn."""
import numpy as np
import pytest

from dem2d import kernels as K
from dem2d.engine import System
from dem2d_testutil import drive_two_disk, two_disk
from asphalt_dem.specimen_io import Specimen

R = 1e-3
A = 2 * R * 1.0
LIN = dict(law="linear", kn=1e10, ks=4e9, tensile_strength_Pa=5e6, shear_strength_Pa=10e6, friction=0.4)
FT, TS = 5e6 * A, 10e6 * A


def fixed_pair(lawp=LIN):
    s = two_disk(lawp)
    s.fix([0, 1])
    return s


@pytest.mark.parametrize("case", ["tension", "shear", "mixed_shear_first", "mixed_tension_first"])
def test_brittle_bond_breaks_at_its_strength(case):
    """Driven in steps of 1e-5 of the strength displacement: the largest force carried is the strength force
    to 1e-5, the other direction's force at the break is whatever it was (no interaction), mode logged."""
    s = fixed_pair()
    un_f, us_f = FT / LIN["kn"], TS / LIN["ks"]  # displacements at the strengths
    n = 100000
    target = {"tension": (1.2 * un_f, 0.0), "shear": (0.0, 1.2 * us_f),
              "mixed_shear_first": (0.72 * un_f, 1.2 * us_f),  # shear reaches Ts at 0.6 Ft
              "mixed_tension_first": (1.2 * un_f, 0.84 * us_f)}[case]
    r = drive_two_disk(s, [(target[0], target[1], n)])
    b = r["bonded"]
    assert not b[-1] and s.brk_mode[0] == (1 if case in ("tension", "mixed_tension_first") else 2)
    k = np.flatnonzero(~b)[0]  # the break step
    if s.brk_mode[0] == 1:
        assert r["T"][:k].max() == pytest.approx(FT, rel=2e-5)
        assert r["T"][:k].max() <= FT
        if case == "mixed_tension_first":
            assert r["S"][k - 1] == pytest.approx(0.7 * TS, rel=1e-3)  # no interaction with the shear
    else:
        assert np.abs(r["S"][:k]).max() == pytest.approx(TS, rel=2e-5)
        assert np.abs(r["S"][:k]).max() <= TS
        if case == "mixed_shear_first":
            assert r["T"][k - 1] == pytest.approx(0.6 * FT, rel=1e-3)
    assert r["T"][k] <= 0.0 and s.cflag[0] == 0  # tension released, frictional contact now


@pytest.mark.parametrize("softening", [None, "bilinear"])
def test_after_breakage_shear_is_capped_by_friction(softening):
    """A compressed bond sheared to failure, then sheared on: |Fs| ≤ μ Fn at every step after the break,
    and = μ Fn while it slides (the brittle bond and a softening one once its damage is complete)."""
    p = dict(LIN)
    if softening:
        from dem2d import params as prm

        g = prm.min_fracture_energy_J_m2({"classes": {"mortar": dict(p, softening=softening)}}, "mortar", R)
        p.update(softening=softening, fracture_energy_J_m2=3 * g[0])
    s = fixed_pair(p)
    un_c = -0.5 * FT / LIN["kn"]  # compression 0.5 Ft
    us_f = TS / LIN["ks"]
    slip = 1.3 * us_f + (1.2 * s.P[5, 17] if softening else 0.0)  # past the strength (and the softening)
    r = drive_two_disk(s, [(un_c, 0.0, 2000), (un_c, slip, 20000), (un_c, slip + 2 * us_f, 10000)])
    after = ~r["bonded"]
    assert after[-1] and s.brk_mode[0] == 2
    fn = -r["T"][after]
    fs = r["S"][after]
    mu = LIN["friction"]
    assert np.all(fn > 0)
    assert np.all(np.abs(fs) <= mu * fn * (1 + 1e-12))
    assert np.abs(fs[-5000:]) == pytest.approx(mu * fn[-5000:], rel=1e-12)  # sliding: on the cap


def _disks_on_plate(mu):
    """Two bonded aggregate disks resting on the bottom plate (the top plate far away), no rotation."""
    sp = Specimen(x_mm=np.array([0.0, 2.0]), y_mm=np.zeros(2), r_mm=np.ones(2), phase=np.array([2, 2]),
                  grain=np.array([0, 0]), pixel_mm=1.0, diameter_mm=10.0, thickness_mm=10.0,
                  center_px=np.zeros(2))
    p = {"classes": {"agg_same": {"law": "linear", "kn": 1e9, "ks": 4e8}}, "damping": 0.0,
         "plate": {"friction": mu, "stiffness_factor": 2.0}}
    s = System(sp, p, require_phases=False, threads=1)
    s.W[K.W_YTOP] = 1e9
    s.iinv[:] = 0.0  # no rolling: the plate friction has to hold the disks
    return s


@pytest.mark.parametrize("push", [0.5, 2.0])
def test_disk_on_plate_is_held_at_mu_fn(push):
    """Pressed on the plate with Fn and pushed sideways with push·μ·Fn: below the cap the disks stick
    (friction = push force), above it they slide with friction = μ·Fn exactly and accelerate by
    (push − 1) μ Fn / m."""
    mu = 0.3
    s = _disks_on_plate(mu)
    Fn = 0.5
    s.fext[:, 1] = -Fn
    s.W[K.W_DAMP] = 0.7  # settle on the plate first (local damping), then push without damping
    s.step(4000)
    s.W[K.W_DAMP] = 0.0
    x0 = s.pos[:, 0].copy()
    s.fext[:, 0] = push * mu * Fn
    fr, v = [], []
    for _ in range(400):
        s.step(20)
        fr.append(s.fsw[:, 1].copy())
        v.append(s.vel[:, 0].copy())
    fr, v = np.array(fr), np.array(v)
    fnp = s.kw * (s.W[K.W_YBOT] - (s.pos[:, 1] - s.rad))  # plate normal force per disk
    assert fnp == pytest.approx(Fn, rel=1e-3)
    assert np.all(np.abs(fr) <= mu * Fn * (1 + 1e-3))
    if push < 1:  # sticks: the tangential spring deflects at most twice its static deflection
        assert np.abs(s.pos[:, 0] - x0).max() <= 2 * push * mu * Fn / s.W[K.W_KSW] * 1.01
    else:
        assert np.allclose(-fr[-50:], mu * Fn, rtol=1e-3)  # on the cap, opposing the push
        acc = np.polyfit(np.arange(200) * 20 * s.dt, v[-200:, 0], 1)[0]
        assert acc == pytest.approx((push - 1) * mu * Fn / s.mass[0], rel=0.01)
