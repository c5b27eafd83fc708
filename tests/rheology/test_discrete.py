"""The shared recurrence (rheology/discrete.py): each row generator against the element network it
stands for, stepped directly; the 2D kernel's five numbers; the closed forms' limits."""
import numpy as np
import pytest

from rheology import discrete

B = dict(Km=2.0e4, Cm=4.0e4, Kk=1.0e3, Ck=5.0e3)
DT = 1e-3


def _drive(row, du):
    F, u, out = 0.0, np.zeros(discrete.n_states(row)), []
    for d in du:
        F, u = discrete.step(row, F, u, d)
        out.append(F)
    return np.array(out)


def _pfc_burgers(du, Km, Cm, Kk, Ck, dt, Ke=0.0):
    """PFC's Burgers contact written out (A, B, C, D) on F − Fe, with a parallel spring Fe += Ke·Δu."""
    A = 1 + Kk * dt / (2 * Ck)
    Bq = 1 - Kk * dt / (2 * Ck)
    C = dt / (2 * Ck * A) + 1 / Km + dt / (2 * Cm)
    D = dt / (2 * Ck * A) - 1 / Km + dt / (2 * Cm)
    Fv = uk = Fe = 0.0
    out = []
    for d in du:
        Fn = (d + (1 - Bq / A) * uk - D * Fv) / C
        uk = (Bq * uk + dt / (2 * Ck) * (Fn + Fv)) / A
        Fv, Fe = Fn, Fe + Ke * d
        out.append(Fv + Fe)
    return np.array(out)


DU = np.random.default_rng(0).normal(size=2000) * 1e-6


def test_burgers_and_network_rows_equal_the_element_steps():
    ref = _pfc_burgers(DU, **B, dt=DT)
    assert np.allclose(_drive(discrete.burgers_row(**B, dt=DT), DU), ref, rtol=1e-10, atol=1e-12 * np.abs(ref).max())
    ref = _pfc_burgers(DU, **B, dt=DT, Ke=4e2)
    row = discrete.burgers_network_row(**B, Ke=4e2, dt=DT)
    assert discrete.n_states(row) == 2
    assert np.allclose(_drive(row, DU), ref, rtol=1e-10, atol=1e-12 * np.abs(ref).max())


def test_gk1_spring_and_series_rows():
    gk1 = discrete.gk_row(B["Km"], B["Cm"], [B["Kk"]], [B["Ck"]], DT)
    assert np.allclose(gk1, discrete.burgers_row(**B, dt=DT), rtol=1e-12, atol=0)
    F = _drive(discrete.spring_row(3e4), DU)
    assert np.allclose(F, 3e4 * np.cumsum(DU), rtol=1e-12, atol=1e-20)
    # a spring K in series: the same as Burgers with Km' = K·Km/(K + Km)
    sb = discrete.spring_burgers_row(5e4, **B, dt=DT)
    assert np.allclose(sb, discrete.burgers_row(5e4 * B["Km"] / (5e4 + B["Km"]), B["Cm"], B["Kk"], B["Ck"], DT))


def test_five_numbers_are_pfcs_burgers_update():
    """The one-state five numbers (c_du, c_uk, c_f, k_b, k_g) of a Burgers row are PFC's A, B, C, D update
    written out (the 2D kernel read these before it read rows)."""
    Km, Cm, Kk, Ck = B["Km"], B["Cm"], B["Kk"], B["Ck"]
    A = 1.0 + Kk * DT / (2.0 * Ck)
    Bb = 1.0 - Kk * DT / (2.0 * Ck)
    C = 1.0 / Km + DT / (2.0 * Cm) + DT / (2.0 * Ck * A)
    D = DT / (2.0 * Ck * A) + DT / (2.0 * Cm) - 1.0 / Km
    assert np.allclose(discrete.five_numbers(discrete.burgers_row(**B, dt=DT)),
                       (1.0 / C, (1.0 - Bb / A) / C, -D / C, Bb / A, DT / (2.0 * Ck * A)), rtol=1e-12)
    assert discrete.five_numbers(discrete.spring_row(7.0)) == (7.0, 0.0, 1.0, 0.0, 0.0)
    with pytest.raises(ValueError):
        discrete.five_numbers(discrete.burgers_network_row(**B, Ke=1.0, dt=DT))


@pytest.mark.parametrize("gen, creep, args", [
    (discrete.burgers_row, discrete.burgers_creep, (B["Km"], B["Cm"], B["Kk"], B["Ck"])),
    (discrete.spring_burgers_row, discrete.spring_burgers_creep, (5e4, B["Km"], B["Cm"], B["Kk"], B["Ck"])),
    (discrete.burgers_network_row, discrete.burgers_network_creep, (B["Km"], B["Cm"], B["Kk"], B["Ck"], 4e2)),
])
def test_discrete_creep_follows_the_closed_form(gen, creep, args):
    u = discrete.creep_by_recurrence(gen(*args, DT), 2.0, 3000)
    J = creep((np.arange(3000) + 0.5) * DT, *args)
    assert np.allclose(u, 2.0 * J, rtol=1e-5)


def test_one_state_form_is_where_the_straight_line_is_the_step():
    """one_state_form(row) holds exactly where the kernels' straight line F⁺ = a_du·Δu + a_f·F + a₀·u₀,
    u₀⁺ = b₀·u₀ + g₀·(F⁺ + F) is the row's full step (spring, Burgers, spring+Burgers, gk:1), and not for
    rows with more states or a Δu term in a state (gk:2, burgers+network)."""
    rows = {"spring": discrete.spring_row(3e4), "burgers": discrete.burgers_row(**B, dt=DT),
            "spring+burgers": discrete.spring_burgers_row(5e4, **B, dt=DT),
            "gk:1": discrete.gk_row(B["Km"], B["Cm"], [B["Kk"]], [B["Ck"]], DT),
            "gk:2": discrete.gk_row(B["Km"], B["Cm"], [B["Kk"], 3e3], [B["Ck"], 40.0], DT),
            "network": discrete.burgers_network_row(**B, Ke=4e2, dt=DT)}
    rows["one state, h ≠ 0"] = rows["burgers"].copy()
    rows["one state, h ≠ 0"][6] = 0.3
    rng = np.random.default_rng(1)
    for name, r in rows.items():
        n = discrete.n_states(r)
        agree = True
        for _ in range(5):
            F, du, u = rng.normal(), 1e-4 * rng.normal(), rng.normal(size=n) * 1e-4
            Fg, ug = discrete.step(r, F, u, du)
            u0 = u[0] if n else 0.0
            Fl = r[1] * du + r[3] * u0 + r[2] * F
            ul = r[4] * u0 + r[5] * (Fl + F)
            agree &= bool(np.isclose(Fl, Fg, rtol=1e-12, atol=0) and np.allclose(ul, ug[:1] if n else 0.0,
                                                                                 rtol=1e-12, atol=0)
                          and n <= 1)
        assert discrete.one_state_form(r) == agree, name
    assert [discrete.one_state_form(rows[k]) for k in rows] == [True, True, True, True, False, False, False]
