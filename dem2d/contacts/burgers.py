"""``burgers``: Maxwell spring Km and dashpot Cm in series with a Kelvin element (Kk ∥ Ck), in normal and
shear direction (inside mortar).

Integrated as the Itasca PFC Burgers contact model does (central differences of the Kelvin equation
F = Kk u_k + Ck du_k/dt and of the Maxwell dashpot du_c/dt = F/Cm): the one-state row
:func:`rheology.discrete.burgers_row`. Reference: Itasca PFC 9 documentation, "Burger's Model" contact
model (docs.itascacg.com/itasca900/common/contactmodel/burger/doc/manual/cmburger.html), force update and
the stress-relaxation verification example. Closed forms (Findley et al. 1976): creep
J(t) = 1/Km + t/Cm + (1/Kk)(1 − exp(−t Kk/Ck)) (:func:`rheology.discrete.burgers_creep`), complex
stiffness 1/(1/Km + 1/(iωCm) + 1/(Kk + iωCk)) (:func:`rheology.discrete.burgers_complex_stiffness`),
relaxation after a unit displacement step (:func:`rheology.models.burgers.burgers_relaxation`).
"""
from rheology import discrete
from rheology.models.burgers import burgers_relaxation

NAME = "burgers"
PARAMS = ("Kmn", "Cmn", "Kkn", "Ckn", "Kms", "Cms", "Kks", "Cks")
UNITS = {"Kmn": "N/m", "Cmn": "N s/m", "Kkn": "N/m", "Ckn": "N s/m",
         "Kms": "N/m", "Cms": "N s/m", "Kks": "N/m", "Cks": "N s/m"}
STIFFNESS = ("Kmn", "Kkn", "Kms", "Kks")
VISCOUS = ("Cmn", "Ckn", "Cms", "Cks")

creep_compliance = discrete.burgers_creep
complex_modulus = discrete.burgers_complex_stiffness
#: force after a unit displacement step (PFC's stress-relaxation example), N/m
relaxation_modulus = burgers_relaxation


def closed_form_args(p, direction="n"):
    """The arguments of this module's closed forms for one direction."""
    return elements(p, direction)


def check(p, where):
    from . import check_positive

    check_positive(NAME, p, PARAMS, where)


def elements(p, direction="n"):
    d = direction
    return (p[f"Km{d}"], p[f"Cm{d}"], p[f"Kk{d}"], p[f"Ck{d}"])


def coefficients(p, dt):
    n = discrete.burgers_row(*elements(p, "n"), dt)
    s = discrete.burgers_row(*elements(p, "s"), dt)
    return n, s, (p["Kmn"], p["Kms"])


def energy_form(p, direction="n"):
    """F²/(2Km) + ½ Kk uk² (the Maxwell dashpot stores nothing)."""
    from . import diagonal_form

    Km, _, Kk, _ = elements(p, direction)
    return diagonal_form(1.0 / Km, (Kk,))
