"""Each contact law against its closed forms: creep compliance (scheme run force-controlled) and the
steady sinusoidal force of a two-sphere contact in the DEM kernel (amplitude and phase lag)."""
import numpy as np
import pytest

from dem3d.contacts import LAWS, get_law
from rheology import discrete
from dem3d.contacts.burgers import Burgers
from dem3d.contacts.gk import GeneralizedKelvin
from dem3d.engine import Model3D
from dem3d.sinusoid import fit_sinusoid
from asphalt_dem.errors import InputError

BURG = {"Km": 2.0e4, "Cm": 4.0e4, "Kk": 1.0e3, "Ck": 5.0e3}
GK3 = {"Km": 2.0e4, "Cm": 4.0e4, "K": [1.0e3, 5.0e3, 2.0e4], "C": [5.0e3, 2.0e3, 1.0e3]}
CASES = {
    "linear": {"k": 3.0e4},
    "burgers": BURG,
    "gk": GK3,
    "compliance-linear": {**BURG, "t_load": 0.7},
    "burgers+network": {**BURG, "Ke": 4.0e2},
    "spring+burgers": {**BURG, "K": 5.0e4},
}


def test_every_registered_law_has_a_case():
    assert set(CASES) == set(LAWS)


def _creep_by_scheme(law, p, F0, dt, n):
    """The kernel's recurrence (the law's row) solved for the displacement under a constant force F0."""
    return discrete.creep_by_recurrence(law.kernel_row(p, dt), F0, n)


@pytest.mark.parametrize("name", sorted(CASES))
def test_creep_matches_closed_form(name):
    law = get_law(name)
    p = CASES[name]
    dt, n = 1e-3, 3000
    u = _creep_by_scheme(law, p, 2.0, dt, n)
    # after k+1 steps; the trapezoidal rule averages the force jump at t=0 over the first step,
    # which delays the viscous parts by dt/2: u_k = F0·J((k + 1/2)·dt) + O(dt²)
    t = (np.arange(n) + 0.5) * dt
    J = law.creep_compliance(p, t)
    assert np.allclose(u, 2.0 * J, rtol=1e-5), np.max(np.abs(u / (2 * J) - 1))


def test_gk1_equals_burgers_to_roundoff():
    dt = 1e-3
    ub = _creep_by_scheme(Burgers, BURG, 1.0, dt, 500)
    ug = _creep_by_scheme(GeneralizedKelvin, GeneralizedKelvin.from_burgers(BURG), 1.0, dt, 500)
    assert np.allclose(ub, ug, rtol=1e-12, atol=0)


def _two_spheres(law, pn, ps):
    pos = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 1e-3]])
    rad = np.full(2, 0.5e-3)
    # the lower sphere is the fixed plate, the upper one the driven plate: a pure contact test
    return Model3D(pos, rad, 1000.0, np.array([1, 2]), np.array([0]), np.array([1]), np.array([0]),
                   [(law, pn, ps)], threads=1)


@pytest.mark.parametrize("name", ["burgers", "gk", "linear", "burgers+network", "spring+burgers"])
def test_sinusoid_amplitude_and_phase_lag(name):
    law = get_law(name)
    p = CASES[name]
    m = _two_spheres(law, p, p)
    f = 0.5
    w = 2 * np.pi * f
    dt = 1.0 / f / 4000
    m.set_dt(dt)
    t = np.arange(4000 * 6 + 1) * dt
    u0 = 1e-6
    top, bot = m.run(u0 * np.sin(w * t), mode=1)
    sel = t[:-1] >= 3.0 / f
    amp, ph = fit_sinusoid(t[:-1][sel], bot[sel], w)
    k = law.complex_stiffness(p, w)
    # bottom sphere is pulled up by the tensile force: load on bottom = +F
    assert amp / u0 == pytest.approx(abs(k), rel=2e-3)
    assert np.degrees(ph) == pytest.approx(np.degrees(np.angle(k)), abs=0.1)
    # action = reaction
    assert np.allclose(top, -bot, rtol=1e-12, atol=1e-18)


def test_network_closed_forms_limits_and_ode():
    """burgers+network: J(0) = 1/(Km + Ke), J(∞) = 1/Ke, k*(ω) = Ke + Burgers k*; J(t) against a direct
    integration of the element's ODEs (so the closed form is not only checked against its own scheme)."""
    from scipy.integrate import solve_ivp

    law, p = get_law("burgers+network"), CASES["burgers+network"]
    assert law.creep_compliance(p, 0.0) == pytest.approx(1 / (p["Km"] + p["Ke"]), rel=1e-12)
    assert law.creep_compliance(p, 1e6) == pytest.approx(1 / p["Ke"], rel=1e-9)
    w = np.array([0.1, 1.0, 10.0])
    assert np.allclose(law.complex_stiffness(p, w) - p["Ke"], Burgers.complex_stiffness(p, w), rtol=1e-14)
    # states: Maxwell dashpot displacement um, Kelvin displacement uk; u = total; under force F0:
    # Fb = Km·(u − um − uk) = Cm·um' = Kk·uk + Ck·uk', F0 = Fb + Ke·u  (u eliminated algebraically)
    Km, Cm, Kk, Ck, Ke = (p[k] for k in law.coefficients)
    F0 = 2.0

    def u_of(um, uk):
        return (F0 + Km * (um + uk)) / (Km + Ke)

    def rhs(_, y):
        fb = Km * (u_of(*y) - y[0] - y[1])
        return [fb / Cm, (fb - Kk * y[1]) / Ck]

    t = np.linspace(0.0, 40.0, 81)
    sol = solve_ivp(rhs, (0, t[-1]), [0.0, 0.0], t_eval=t, rtol=1e-11, atol=1e-16, method="LSODA")
    assert np.allclose(u_of(*sol.y), F0 * law.creep_compliance(p, t), rtol=1e-6)
    # and without a Maxwell dashpot (a solid: standard linear solid plus spring)
    q = {**p, "Cm": np.inf}
    assert law.creep_compliance(q, 1e6) == pytest.approx(
        1 / (p["Ke"] + p["Km"] * p["Kk"] / (p["Km"] + p["Kk"])), rel=1e-9)


def test_bad_coefficients_named():
    with pytest.raises(InputError, match="Cm"):
        Burgers.check({"Km": 1.0, "Cm": -1.0, "Kk": 1.0, "Ck": 1.0})
    with pytest.raises(InputError, match="unknown contact law"):
        get_law("maxwellish")
    with pytest.raises(InputError, match="equal length"):
        GeneralizedKelvin.check({"Km": 1.0, "Cm": 1.0, "K": [1.0, 2.0], "C": [1.0]})


def test_network_state_turns_with_the_contact():
    """burgers+network under shear while the pair turns through 60°: its force must equal a Burgers
    contact plus a linear spring Ke driven through the same motion (each with its state projected on
    the turning tangent plane); an unprojected spring force Fe would leave the two apart."""
    from dem3d.contacts.linear import Linear
    from dem3d.kernels import contact_forces

    p = CASES["burgers+network"]
    laws = {"net": (get_law("burgers+network"), p, p), "burg": (Burgers, BURG, BURG),
            "lin": (Linear, {"k": p["Ke"]}, {"k": p["Ke"]})}
    ms = {k: _two_spheres(*v) for k, v in laws.items()}
    dt, n, turn = 2e-3, 600, np.pi / 3
    w = turn / (n * dt)  # rigid rotation rate about the x axis through the lower sphere
    for m in ms.values():
        m.set_dt(dt)
    for step in range(n):
        a = w * step * dt
        e = np.array([0.0, -np.sin(a), np.cos(a)])  # the pair's axis
        for m in ms.values():
            m.pos[1] = 1e-3 * e
            # rigid rotation (no relative motion at the contact) + a slip of the upper sphere along the
            # tangent in the plane of rotation (so old shear states tilt out of the new tangent plane),
            # along x, and along the axis
            t = np.array([0.0, -np.cos(a), -np.sin(a)])
            m.vel[1] = w * np.cross([1.0, 0.0, 0.0], m.pos[1]) + 2e-7 * t + [1e-7, 0.0, 0.0] + 1e-7 * e
            m.omg[:] = [w, 0.0, 0.0]
            contact_forces(m.pos, m.vel, m.omg, m.lever, m.ci, m.cj, m.ctype, m.coef, m.st, m.dt, m.buf)
            m.buf[:] = 0.0
    net, burg, lin = ms["net"], ms["burg"], ms["lin"]
    assert np.abs(net.fs[0]).max() > 1e-4 and abs(net.fs[0] @ e) < 1e-12 * np.abs(net.fs[0]).max()
    np.testing.assert_allclose(net.fs[0], burg.fs[0] + lin.fs[0], rtol=1e-9, atol=1e-15)
    assert net.fn[0] == pytest.approx(burg.fn[0] + lin.fn[0], rel=1e-9)


def test_registry_gives_unique_ids_in_order_and_rows_fit_the_state():
    assert [L.law_id for L in LAWS.values()] == list(range(len(LAWS)))
    for name, p in CASES.items():
        row = get_law(name).kernel_row(p, 1e-3)
        assert row.shape == (discrete.ROW,) and 0 <= discrete.n_states(row) <= discrete.NSTATE_MAX
    from dem3d.contacts import binder_law_names

    assert set(binder_law_names()) == {"burgers", "gk", "compliance-linear", "gk:1"}


def test_a_new_law_is_a_row_maxwell_in_the_kernel_unchanged():
    """A law the kernel has never seen (Maxwell: spring Km and dashpot Cm in series, the zero-state
    row F⁺ = (Δu − D·F)/C) runs through the unchanged kernel and matches its closed form."""
    from dem3d.contacts.base import ContactLaw

    class Maxwell(ContactLaw):
        name = "maxwell-test"
        coefficients = ("Km", "Cm")

        @classmethod
        def kernel_row(cls, p, dt):
            C = 1.0 / p["Km"] + dt / (2.0 * p["Cm"])
            D = -1.0 / p["Km"] + dt / (2.0 * p["Cm"])
            return discrete._row(1.0 / C, -D / C)

        @classmethod
        def complex_stiffness(cls, p, omega):
            return 1.0 / (1.0 / p["Km"] + 1.0 / (1j * omega * p["Cm"]))

        @classmethod
        def instantaneous_stiffness(cls, p):
            return p["Km"]

    p = {"Km": 2.0e4, "Cm": 4.0e3}
    m = _two_spheres(Maxwell, p, p)
    f = 0.5
    w = 2 * np.pi * f
    dt = 1.0 / f / 4000
    m.set_dt(dt)
    t = np.arange(4000 * 6 + 1) * dt
    _, bot = m.run(1e-6 * np.sin(w * t), mode=1)
    sel = t[:-1] >= 3.0 / f
    amp, ph = fit_sinusoid(t[:-1][sel], bot[sel], w)
    k = Maxwell.complex_stiffness(p, w)
    assert amp / 1e-6 == pytest.approx(abs(k), rel=2e-3)
    assert np.degrees(ph) == pytest.approx(np.degrees(np.angle(k)), abs=0.1)
