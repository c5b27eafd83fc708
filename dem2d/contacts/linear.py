"""``linear``: normal and shear springs (inside an aggregate, between aggregates).

F_n = kn u_n, F_s = ks u_s, applied incrementally (:func:`rheology.discrete.spring_row`, no internal state).
Closed forms: J(t) = 1/k, E*(ω) = k (no phase lag).
"""
import numpy as np

from rheology import discrete

NAME = "linear"
PARAMS = ("kn", "ks")
UNITS = {"kn": "N/m", "ks": "N/m"}
STIFFNESS = PARAMS
VISCOUS = ()


def check(p, where):
    from . import check_positive

    check_positive(NAME, p, PARAMS, where)


def coefficients(p, dt):
    """Return the normal row, the shear row, and the elastic (instantaneous) stiffnesses (kn, ks)."""
    return discrete.spring_row(p["kn"]), discrete.spring_row(p["ks"]), (p["kn"], p["ks"])


def elements(p, direction="n"):
    """Series elements (Km, Cm, Kk, Ck): a pure spring."""
    return (p["k" + direction], np.inf, np.inf, np.inf)


def energy_form(p, direction="n"):
    from . import diagonal_form

    return diagonal_form(1.0 / p["k" + direction])


def closed_form_args(p, direction="n"):
    """The arguments of this module's closed forms for one direction."""
    return (p["k" + direction],)


def creep_compliance(t, k):
    return np.full_like(np.asarray(t, float), 1.0 / k)


def complex_modulus(omega, k):
    return np.full_like(np.asarray(omega, float), k, dtype=complex)
