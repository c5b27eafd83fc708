"""One discrete recurrence for every linear viscoelastic contact law, its coefficient generators and
closed forms — the single place a DEM kernel learns how a linear law advances in time.

Per direction (normal, or each shear component), a contact carries its force F and at most
:data:`NSTATE_MAX` internal states uₑ. One time step with the displacement increment Δu is::

    F⁺  = a_du·Δu + a_f·F + Σₑ aₑ·uₑ
    uₑ⁺ = bₑ·uₑ + gₑ·(F⁺ + F) + hₑ·Δu

Every law below is this recurrence with its own numbers, the time-centred (trapezoidal) discretisation
of its element network: its steady response equals the continuous one at the warped frequency
(2/Δt)·tan(ωΔt/2), exact to O((ωΔt)²); under a force step it follows F0·J((k + ½)Δt) after k + 1
steps (the rule averages the jump over the first step). A coefficient **row** (:data:`ROW` numbers)
is ``[n_states, a_du, a_f, (aₑ, bₑ, gₑ, hₑ) for e < NSTATE_MAX]``; the DEM kernels read rows and
never branch on the law.

==========================  =======  =========================================================
generator                   states   network
==========================  =======  =========================================================
:func:`spring_row`          0        linear spring k (also compliance-linear: k = 1/J(t_load))
:func:`burgers_row`         1        Maxwell (Km, Cm) + Kelvin (Kk ∥ Ck), PFC's A, B, C, D
:func:`gk_row`              N ≤ 4    Maxwell + N Kelvin elements (capsule study Eqs. 1–3)
:func:`spring_burgers_row`  1        a spring K in series with a Burgers element
:func:`burgers_network_row` 2        Burgers ∥ elastic spring Ke (network)
==========================  =======  =========================================================

A new linear law is a row generator here (with its closed forms) plus a registry row in the DEM's
contact-law table; only a law that is not linear in (F, uₑ, Δu) needs a kernel branch.

The 2D kernel's five numbers (dem2d.contacts: f⁺ = c_du·du + c_uk·uk + c_f·f, uk⁺ = k_b·uk +
k_g·(f⁺ + f)) are the one-state rows with h = 0: :func:`five_numbers`.
"""
from __future__ import annotations

import math

import numba
import numpy as np

from asphalt_dem.jit import INLINE

# the closed forms are the rheology models' own (one formula for model and contact law)
from .models.burgers import burgers_creep, burgers_modulus_s  # noqa: F401
from .models.kelvin import gk_creep, gk_modulus_s  # noqa: F401

#: most internal states a row may carry (per direction)
NSTATE_MAX = 4
#: numbers per state in a row (aₑ, bₑ, gₑ, hₑ) and the row length
PER_STATE = 4
ROW = 3 + PER_STATE * NSTATE_MAX


def _inv(x):
    """1/x with 1/inf = 0 (an absent Maxwell dashpot is an infinite viscosity)."""
    return 0.0 if math.isinf(x) else 1.0 / x


def _row(a_du, a_f, states=()):
    """A coefficient row from the force coefficients and (aₑ, bₑ, gₑ, hₑ) per state."""
    if len(states) > NSTATE_MAX:
        raise ValueError(f"{len(states)} internal states: at most {NSTATE_MAX}")
    r = np.zeros(ROW)
    r[0], r[1], r[2] = len(states), a_du, a_f
    for e, s in enumerate(states):
        r[3 + PER_STATE * e:3 + PER_STATE * (e + 1)] = s
    return r


def n_states(row):
    return int(row[0])


# --------------------------------------------------------------------------- generators
def spring_row(k):
    """Linear spring: F⁺ = F + k·Δu (incremental, so it keeps its history like the viscous laws)."""
    return _row(float(k), 1.0)


def burgers_row(Km, Cm, Kk, Ck, dt):
    """PFC's Burgers contact (Itasca, "Burger's model")::

        A = 1 + Kk·Δt/(2Ck),  B = 1 − Kk·Δt/(2Ck)
        C = Δt/(2Ck·A) + 1/Km + Δt/(2Cm),  D = Δt/(2Ck·A) − 1/Km + Δt/(2Cm)
        F⁺ = (Δu + (1 − B/A)·uk − D·F)/C,  uk⁺ = (B·uk + Δt/(2Ck)·(F⁺ + F))/A
    """
    Km, Cm, Kk, Ck = float(Km), float(Cm), float(Kk), float(Ck)
    A = 1.0 + Kk * dt / (2.0 * Ck)
    B = 1.0 - Kk * dt / (2.0 * Ck)
    C = dt / (2.0 * Ck * A) + 1.0 / Km + dt * _inv(Cm) / 2.0
    D = dt / (2.0 * Ck * A) - 1.0 / Km + dt * _inv(Cm) / 2.0
    return _row(1.0 / C, -D / C, [((1.0 - B / A) / C, B / A, dt / (2.0 * Ck * A), 0.0)])


def gk_row(Km, Cm, K, C, dt):
    """Generalized Kelvin: Maxwell (Km, Cm) + N Kelvin elements (Kᵢ ∥ Cᵢ), the time-centred scheme of
    the capsule–asphalt study (Câmara et al. 2023/2024, Eqs. 1–3)::

        aᵢ = 1 + Kᵢ·Δt/(2Cᵢ),  bᵢ = (1 − Kᵢ·Δt/(2Cᵢ))/aᵢ,  cᵢ = Δt/(2Cᵢ·aᵢ)
        C = 1/Km + Δt/(2Cm) + Σ cᵢ,  D = −1/Km + Δt/(2Cm) + Σ cᵢ
        F⁺ = (Δu + Σ (1 − bᵢ)·uᵢ − D·F)/C,  uᵢ⁺ = bᵢ·uᵢ + cᵢ·(F⁺ + F)

    With N = 1 it is algebraically the Burgers row (the tests check both agree to roundoff).
    """
    K = np.atleast_1d(np.asarray(K, float))
    Cv = np.atleast_1d(np.asarray(C, float))
    a = 1.0 + K * dt / (2.0 * Cv)
    b = (1.0 - K * dt / (2.0 * Cv)) / a
    c = dt / (2.0 * Cv * a)
    Cc = 1.0 / float(Km) + dt * _inv(float(Cm)) / 2.0 + c.sum()
    Dc = -1.0 / float(Km) + dt * _inv(float(Cm)) / 2.0 + c.sum()
    return _row(1.0 / Cc, -Dc / Cc, [((1.0 - bi) / Cc, bi, ci, 0.0) for bi, ci in zip(b, c)])


def series_spring(k1, k2):
    """Two springs in series: k1·k2/(k1 + k2)."""
    return k1 * k2 / (k1 + k2)


def spring_burgers_row(K, Km, Cm, Kk, Ck, dt):
    """A spring K in series with a Burgers element: a Burgers element with Km' = K·Km/(K + Km)."""
    return burgers_row(series_spring(float(K), float(Km)), Cm, Kk, Ck, dt)


def burgers_network_row(Km, Cm, Kk, Ck, Ke, dt):
    """A Burgers element (force Fv) with an elastic spring Ke in parallel (force Fe): F = Fv + Fe.

    The Burgers part takes PFC's step on Fv = F − Fe and the spring Fe⁺ = Fe + Ke·Δu. Written in the
    states s = uk + Fe/Kk and Fe the coupling between them drops out (1 − B/A = Kk·Δt/(Ck·A))::

        F⁺ = (1/C + Ke)·Δu − (D/C)·F + ((1 − B/A)/C)·s + (Δt/(Cm·C))·Fe
        s⁺ = (B/A)·s + Δt/(2Ck·A)·(F⁺ + F) + (Ke/Kk − Δt·Ke/(2Ck·A))·Δu
        Fe⁺ = Fe + Ke·Δu
    """
    Km, Cm, Kk, Ck, Ke = (float(x) for x in (Km, Cm, Kk, Ck, Ke))
    r = burgers_row(Km, Cm, Kk, Ck, dt)
    invC, aF, a1, b1, g1 = r[1], r[2], r[3], r[4], r[5]
    return _row(invC + Ke, aF, [(a1, b1, g1, Ke / Kk - g1 * Ke), (dt * _inv(Cm) * invC, 1.0, 0.0, Ke)])


def one_state_form(row):
    """True where the row is F⁺ = a_du·Δu + a_f·F + a₀·u₀, u₀⁺ = b₀·u₀ + g₀·(F⁺ + F): at most one state and
    no Δu term in it (spring, Burgers, spring+Burgers). A kernel may step such a row on a straight line (a
    zero-state row: a₀ = b₀ = g₀ = 0, u₀ stays 0) and step the others over all their states."""
    n = n_states(row)
    return n == 0 or (n == 1 and row[6] == 0.0)


def five_numbers(row):
    """The 2D kernel's (c_du, c_uk, c_f, k_b, k_g) of a row with at most one state and h = 0."""
    n = n_states(row)
    if n > 1 or (n == 1 and row[6] != 0.0):
        raise ValueError("the 2D five-number step takes one internal state without a Δu term")
    if n == 0:
        return (row[1], 0.0, row[2], 0.0, 0.0)
    return (row[1], row[3], row[2], row[4], row[5])


# --------------------------------------------------------------------------- the step itself
@numba.njit(**INLINE)
def state_step(u, b, g, h, F_new, F, du):
    """One internal state after the step (scalars only)."""
    return b * u + g * (F_new + F) + h * du


def step(row, F, u, du):
    """Reference (numpy) step of one direction: returns (F⁺, u⁺). ``u`` has n_states entries."""
    n = n_states(row)
    u = np.asarray(u, float)
    a = row[3:3 + PER_STATE * n:PER_STATE]
    b = row[4:4 + PER_STATE * n:PER_STATE]
    g = row[5:5 + PER_STATE * n:PER_STATE]
    h = row[6:6 + PER_STATE * n:PER_STATE]
    Fn = row[1] * du + row[2] * F + float(a @ u[:n])
    return Fn, b * u[:n] + g * (Fn + F) + h * du


def creep_by_recurrence(row, F0, n):
    """Displacement after each of n steps under a constant force F0 from t = 0+ (the recurrence
    solved for Δu each step): the discrete creep compliance times F0."""
    k = n_states(row)
    a = row[3:3 + PER_STATE * k:PER_STATE]
    u = np.zeros(k)
    F, x = 0.0, 0.0
    out = np.empty(n)
    for s in range(n):
        du = (F0 - row[2] * F - float(a @ u)) / row[1]
        F1, u = step(row, F, u, du)
        F, x = F1, x + du
        out[s] = x
    return out


# --------------------------------------------------------------------------- closed forms
def burgers_complex_stiffness(omega, Km, Cm, Kk, Ck):
    """k*(ω) = 1/(1/Km + 1/(iωCm) + 1/(Kk + iωCk)): the Burgers model's closed form
    (:func:`rheology.models.burgers.burgers_modulus_s` at s = iω), in contact units."""
    return burgers_modulus_s(1j * np.asarray(omega, dtype=float), Km, Cm, Kk, Ck)


def gk_complex_stiffness(omega, Km, Cm, K, C):
    """k*(ω) of Maxwell + N Kelvin elements: :func:`rheology.models.kelvin.gk_modulus_s` at s = iω."""
    return gk_modulus_s(1j * np.asarray(omega, dtype=float), Km, Cm, K, C)


def spring_burgers_complex_stiffness(omega, K, Km, Cm, Kk, Ck):
    return 1.0 / (1.0 / K + 1.0 / burgers_complex_stiffness(omega, Km, Cm, Kk, Ck))


def spring_burgers_creep(t, K, Km, Cm, Kk, Ck):
    return 1.0 / K + burgers_creep(t, Km, Cm, Kk, Ck)


def burgers_network_complex_stiffness(omega, Km, Cm, Kk, Ck, Ke):
    return Ke + burgers_complex_stiffness(omega, Km, Cm, Kk, Ck)


def burgers_network_creep(t, Km, Cm, Kk, Ck, Ke):
    """Partial fractions of U(s) = Jb(s)/(s·(1 + Ke·Jb(s))), Jb the Burgers compliance: J(t) = 1/Ke +
    Σ_p N(p)/(p·Q′(p))·e^{pt} over the two (real, negative) poles; J(0) = 1/(Km + Ke), J(∞) = 1/Ke."""
    t = np.asarray(t, dtype=float)
    # Jb(s) = N(s)/Db(s): N = Cm·Ck s² + (Cm·Kk + Km·Ck + Km·Cm) s + Km·Kk, Db = Km·Cm·Ck s² + Km·Cm·Kk s
    if np.isinf(Cm):  # no Maxwell dashpot: Jb = 1/Km + 1/(Kk + Ck s)
        N = np.array([Ck, Kk + Km])
        Db = np.array([Km * Ck, Km * Kk])
    else:
        N = np.array([Cm * Ck, Cm * Kk + Km * Ck + Km * Cm, Km * Kk])
        Db = np.array([Km * Cm * Ck, Km * Cm * Kk, 0.0])
    Q = np.polyadd(Db, Ke * N)  # U(s) = N / (s Q)
    dQ = np.polyder(Q)
    J = np.full(t.shape, np.polyval(N, 0.0) / np.polyval(Q, 0.0))
    for pole in np.roots(Q):
        J = J + np.real(np.polyval(N, pole) / (pole * np.polyval(dQ, pole)) * np.exp(pole * t))
    return J
