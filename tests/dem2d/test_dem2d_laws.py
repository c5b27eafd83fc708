"""Contact laws against their closed forms: creep J(t) and the phase lag under sinusoidal displacement,
through the kernel (two disks) for every one-, two- and N-state law, and at the level of the row for every
registered law."""
import types

import numpy as np
import pytest

from dem2d import contacts
from dem2d.contacts import burgers
from rheology import discrete

from dem2d_testutil import BURGERS, SPRING_BURGERS, two_disk

#: generalized Kelvin with two Kelvin elements (retardation times 0.1 s and 2 ms normal, 75 ms and 2 ms shear)
GK2 = dict(law="gk:2", Kmn=1e6, Cmn=2e5, Kkn=[5e5, 2e6], Ckn=[5e4, 4e3], Kms=8e5, Cms=1.5e5, Kks=[4e5, 1.5e6],
           Cks=[3e4, 3e3])
#: generalized Kelvin with four Kelvin elements (every state the kernel steps for a row that is not one-state)
GK4 = dict(law="gk:4", Kmn=1e6, Cmn=2e5, Kkn=[5e5, 2e6, 1e6, 3e6], Ckn=[5e4, 4e3, 2e4, 1.5e4], Kms=8e5, Cms=1.5e5,
           Kks=[4e5, 1.5e6, 8e5, 2e6], Cks=[3e4, 3e3, 1.2e4, 1e4])
#: Burgers with an elastic spring in parallel (two states)
NETWORK = dict(BURGERS, law="burgers+network", Ken=2e5, Kes=1.5e5)
THROUGH_KERNEL = [BURGERS, SPRING_BURGERS, GK2, GK4, NETWORK]
IDS = [p["law"] for p in THROUGH_KERNEL]


def _closed(lawp, d="n"):
    law = contacts.get(lawp["law"])
    args = law.closed_form_args(lawp, d)
    return (lambda t: law.creep_compliance(t, *args)), (lambda w: law.complex_modulus(w, *args))


def _tau(lawp, d):
    """The (first) Kelvin element's retardation time of direction d."""
    return np.atleast_1d(lawp[f"Ck{d}"])[0] / np.atleast_1d(lawp[f"Kk{d}"])[0]


@pytest.mark.parametrize("lawp", THROUGH_KERNEL, ids=IDS)
def test_two_disk_creep_follows_closed_form(lawp):
    """Constant force on a two-disk contact: displacement / force = J(t) within 1 % after the inertial start."""
    J, _ = _closed(lawp)
    _two_disk_creep(lawp, J, 300)


def _two_disk_creep(lawp, J, calls, F0=10.0):
    """Push disk 1 onto the fixed disk 0 with F0: displacement / F0 = J(t) within 1 % after 20 periods of the
    contact's instantaneous vibration, and the compliance grows at least twofold over the window."""
    s = two_disk(lawp, damping=0.7)
    s.fix([0])
    s.fext[1, 0] = -F0
    ts, us = [], []
    for _ in range(calls):
        s.step(100)
        ts.append(s.time)
        us.append(s.pos0[1, 0] - s.pos[1, 0])
    ts, us = np.array(ts), np.array(us)
    period = 2 * np.pi * np.sqrt(s.mass[1] / lawp["Kmn"])
    m = ts > 20 * period
    err = np.abs(us[m] / (F0 * J(ts[m])) - 1)
    assert err.max() < 0.01, err.max()
    # creep is not trivial over the window
    assert J(ts[-1]) / J(ts[m][0]) > 2


@pytest.mark.parametrize("lawp", THROUGH_KERNEL, ids=IDS)
@pytest.mark.parametrize("direction", ["n", "s"])
def test_sinusoidal_phase_lag(lawp, direction):
    """Prescribed u = u0 sin(ωt): the force lags by arg E*(ω) within 0.5°, |E*| within 1 %."""
    s = two_disk(lawp)
    s.fix([0, 1])
    _, Estar = _closed(lawp, direction)
    tau = _tau(lawp, direction)
    w = 1.0 / tau
    nper = 2000
    s.dt = 2 * np.pi / w / nper
    s.P, s.elems, s.kdt, _ = s._table(s.dt)
    u0 = 1e-5
    f, t = [], []
    comp = 0 if direction == "n" else 1
    for k in range(4 * nper):
        t0 = k * s.dt
        v = u0 * (np.sin(w * (t0 + s.dt)) - np.sin(w * t0)) / s.dt
        s.vel[1, :] = 0.0
        s.vel[1, comp] = -v if direction == "n" else v  # normal: compression positive
        s.step(1)
        t.append(t0 + s.dt)
        f.append(s.fn[0] if direction == "n" else s.fs[0])
    t, f = np.array(t), np.array(f)
    m = t > 2 * 2 * np.pi / w  # after two cycles the start transient of the Maxwell dashpot has decayed... mostly
    # fit f = a sin + b cos + c + d t (the Maxwell dashpot drifts under a displacement that starts at 0)
    A = np.stack([np.sin(w * t[m]), np.cos(w * t[m]), np.ones(m.sum()), t[m]], 1)
    a, b, _, _ = np.linalg.lstsq(A, f[m], rcond=None)[0]
    phase = np.degrees(np.arctan2(b, a))
    E = Estar(w)
    # the bound is 0.5° and 1 %; measured 0.012° and 0.024 % (both laws, both directions)
    assert abs(phase - np.degrees(np.angle(E))) < 0.05
    assert abs(np.hypot(a, b) / u0 / abs(E) - 1) < 1e-3


ROW_CASES = {"linear": dict(law="linear", kn=2e6, ks=1e6), "burgers": BURGERS, "spring+burgers": SPRING_BURGERS,
             "gk": GK2, "burgers+network": NETWORK}


@pytest.mark.parametrize("name", sorted(contacts.LAWS))
@pytest.mark.parametrize("direction", ["n", "s"])
def test_every_law_row_creep(name, direction):
    """Every registered law, its row driven with the force held constant, follows its own closed-form creep
    (1000 steps per retardation time: the time-centred rule is within 1e-5 of J((k + ½)Δt) after k + 1
    steps); a law missing here fails (add it to ROW_CASES)."""
    lawp = ROW_CASES[name]
    law = contacts.get(lawp["law"])
    law.check(lawp, "test")
    tau = _tau(lawp, direction) if name != "linear" else 1.0
    dt = 1e-3 * tau
    row = law.coefficients(lawp, dt)[0 if direction == "n" else 1]
    n = 5000
    u = discrete.creep_by_recurrence(row, 5.0, n)
    J, _ = _closed(lawp, direction)
    assert np.allclose(u, 5.0 * J((np.arange(n) + 0.5) * dt), rtol=1e-5)


def test_a_new_law_is_a_module_and_a_registry_entry(monkeypatch):
    """A Maxwell law (no internal state) defined here, registered by one entry, runs through the unchanged
    kernel: two-disk creep under a constant force follows J(t) = 1/Km + t/Cm."""
    mx = types.SimpleNamespace(
        NAME="maxwell", PARAMS=("Kmn", "Cmn", "Kms", "Cms"), STIFFNESS=("Kmn", "Kms"), VISCOUS=("Cmn", "Cms"),
        check=lambda p, where: contacts.check_positive("maxwell", p, ("Kmn", "Cmn", "Kms", "Cms"), where),
        coefficients=lambda p, dt: (discrete.gk_row(p["Kmn"], p["Cmn"], [], [], dt),
                                    discrete.gk_row(p["Kms"], p["Cms"], [], [], dt), (p["Kmn"], p["Kms"])),
        elements=lambda p, d: (p["Km" + d], p["Cm" + d], np.inf, np.inf),
        energy_form=lambda p, d: contacts.diagonal_form(1.0 / p["Km" + d]))
    monkeypatch.setitem(contacts.LAWS, "maxwell", mx)
    lawp = dict(law="maxwell", Kmn=1e6, Cmn=2e4, Kms=8e5, Cms=1.5e4)
    _two_disk_creep(lawp, lambda t: 1.0 / lawp["Kmn"] + t / lawp["Cmn"], 100)


def test_two_disk_stress_relaxation_follows_pfc_closed_form():
    """Two fixed disks given a displacement step: the normal force relaxes as A1 e^(z1 t) + A2 e^(z2 t)
    (Itasca's Burgers verification example), within 1 % of the initial force."""
    s = two_disk(BURGERS)
    s.fix([0, 1])
    tau = BURGERS["Ckn"] / BURGERS["Kkn"]
    s.dt = tau / 4000
    s.P, s.elems, s.kdt, _ = s._table(s.dt)
    u0 = 1e-6
    s.vel[1, 0] = -u0 / s.dt  # one step closes the contact by u0
    s.step(1)
    s.vel[1, 0] = 0.0
    ts, fs = [], []
    for _ in range(200):
        s.step(100)
        ts.append(s.time)
        fs.append(s.fn[0])
    # the step happened over [0, dt]: compare against the closed form from its middle
    ref = u0 * burgers.relaxation_modulus(np.array(ts) - 0.5 * s.dt, BURGERS["Kmn"], BURGERS["Cmn"],
                                          BURGERS["Kkn"], BURGERS["Ckn"])
    err = np.abs(np.array(fs) - ref) / (u0 * BURGERS["Kmn"])
    assert err.max() < 0.01, err.max()
    assert fs[-1] < 0.2 * u0 * BURGERS["Kmn"]  # it really relaxed


def _pushed(lawp):
    s = two_disk(lawp, damping=0.7)
    s.fix([0])
    s.fext[1, 0] = -10.0
    s.step(300)
    return s


def _continued(s, n=400):
    out = []
    for _ in range(4):
        s.step(n // 4)
        out.append((s.pos[1, 0], s.fn[0], *s.ukn[:, 0]))
    return np.array(out)


@pytest.mark.parametrize("lawp", [BURGERS, GK4], ids=["burgers", "gk:4"])
def test_states_survive_rebuilds_and_checkpoints(lawp):
    """The law's states [S, contacts] (S = 1 for one-state tables, 4 otherwise) through a forced neighbour
    rebuild and through state()/restore() into a fresh system: the continued creep is bitwise the
    uninterrupted one. A checkpoint from before the rows (1-D ukn, uks) restores into a one-state table; one
    with more states than the laws carry is refused."""
    ref = _pushed(lawp)
    st = ref.state()
    assert ref.ukn.shape == (1 if lawp is BURGERS else 4, len(ref.ci)) and np.all(ref.ukn[:, 0] != 0)
    want = _continued(ref)
    s = _pushed(lawp)
    assert s.maybe_rebuild(force=True)
    assert np.array_equal(_continued(s), want)
    s = two_disk(lawp, damping=0.7)
    s.fix([0])
    s.fext[1, 0] = -10.0
    s.restore(st)
    assert np.array_equal(_continued(s), want)
    if lawp is BURGERS:  # the pre-rows checkpoint layout
        old = dict(st, ukn=st["ukn"][0].copy(), uks=st["uks"][0].copy())
        s = two_disk(lawp, damping=0.7)
        s.fix([0])
        s.fext[1, 0] = -10.0
        s.restore(old)
        assert np.array_equal(_continued(s), want)
    else:
        from asphalt_dem.errors import InputError

        with pytest.raises(InputError, match="states"):
            two_disk(BURGERS).restore(st)
