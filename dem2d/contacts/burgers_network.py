"""``burgers+network``: a Burgers element (Km, Cm, Kk, Ck) with an elastic spring Ke in parallel, in normal
and shear direction — a binder whose stiffness does not relax to zero (a network).

The two-state row :func:`rheology.discrete.burgers_network_row` (states s = uk + Fe/Kk and the spring's
force Fe). Coefficients: the Burgers 8 and ``Ken``, ``Kes``. Closed forms
:func:`rheology.discrete.burgers_network_creep`, :func:`rheology.discrete.burgers_network_complex_stiffness`.
"""
import numpy as np

from rheology import discrete

from . import burgers

NAME = "burgers+network"
PARAMS = burgers.PARAMS + ("Ken", "Kes")
UNITS = {**burgers.UNITS, "Ken": "N/m", "Kes": "N/m"}
STIFFNESS = burgers.STIFFNESS + ("Ken", "Kes")
VISCOUS = burgers.VISCOUS

creep_compliance = discrete.burgers_network_creep
complex_modulus = discrete.burgers_network_complex_stiffness


def check(p, where):
    from . import check_positive

    check_positive(NAME, p, PARAMS, where)


elements = burgers.elements


def closed_form_args(p, direction="n"):
    """The arguments of this module's closed forms for one direction."""
    return elements(p, direction) + (p["Ke" + direction],)


def coefficients(p, dt):
    n = discrete.burgers_network_row(*elements(p, "n"), p["Ken"], dt)
    s = discrete.burgers_network_row(*elements(p, "s"), p["Kes"], dt)
    return n, s, (p["Kmn"] + p["Ken"], p["Kms"] + p["Kes"])


def energy_form(p, direction="n"):
    """(F − Fe)²/(2Km) + ½ Kk (s − Fe/Kk)² + Fe²/(2Ke) as ½ xᵀQx, x = (F, s, Fe)."""
    Km, _, Kk, _ = elements(p, direction)
    Ke = p["Ke" + direction]
    return np.array([[1.0 / Km, 0.0, -1.0 / Km],
                     [0.0, Kk, -1.0],
                     [-1.0 / Km, -1.0, 1.0 / Km + 1.0 / Kk + 1.0 / Ke]])
