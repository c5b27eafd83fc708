"""``spring+burgers``: a linear spring (the aggregate side, K) in series with a Burgers element (the mortar
side) — aggregate–mortar and RAP–mortar contacts.

Two springs in series are one spring: the law is a Burgers element with Km' = K Km / (K + Km)
(:func:`rheology.discrete.spring_burgers_row`). Closed forms: J(t) = 1/K + J_burgers(t);
J*(ω) = 1/K + J*_burgers (:func:`rheology.discrete.spring_burgers_creep`, ``..._complex_stiffness``).
"""
from rheology import discrete

from . import burgers

NAME = "spring+burgers"
PARAMS = ("Kn", "Ks") + burgers.PARAMS
UNITS = {"Kn": "N/m", "Ks": "N/m", **burgers.UNITS}
STIFFNESS = ("Kn", "Ks") + burgers.STIFFNESS
VISCOUS = burgers.VISCOUS

creep_compliance = discrete.spring_burgers_creep
complex_modulus = discrete.spring_burgers_complex_stiffness


def closed_form_args(p, direction="n"):
    """The arguments of this module's closed forms for one direction."""
    return (p["K" + direction],) + burgers.elements(p, direction)


def check(p, where):
    from . import check_positive

    check_positive(NAME, p, PARAMS, where)


def elements(p, direction="n"):
    K = p["K" + direction]
    Km, Cm, Kk, Ck = burgers.elements(p, direction)
    return (discrete.series_spring(K, Km), Cm, Kk, Ck)


def coefficients(p, dt):
    n = discrete.spring_burgers_row(p["Kn"], *burgers.elements(p, "n"), dt)
    s = discrete.spring_burgers_row(p["Ks"], *burgers.elements(p, "s"), dt)
    return n, s, (elements(p, "n")[0], elements(p, "s")[0])


def energy_form(p, direction="n"):
    from . import diagonal_form

    Km, _, Kk, _ = elements(p, direction)
    return diagonal_form(1.0 / Km, (Kk,))
