"""``gk:N``: generalized Kelvin contact — a Maxwell spring Km and dashpot Cm in series with N Kelvin
elements (Kᵢ ∥ Cᵢ), in normal and shear direction.

The N-state row :func:`rheology.discrete.gk_row` (the time-centred scheme of the capsule–asphalt study,
Câmara et al. 2023/2024, Eqs. 1–3; with N = 1 algebraically the Burgers row). Coefficients: ``Kmn``,
``Cmn``, ``Kms``, ``Cms`` and lists ``Kkn``, ``Ckn``, ``Kks``, ``Cks`` of N numbers each (N ≤ 4; the law is
named ``gk:N``, plain ``gk`` takes N from the lists). Closed forms :func:`rheology.discrete.gk_creep`,
:func:`rheology.discrete.gk_complex_stiffness`.
"""
import numpy as np

from asphalt_dem.errors import InputError
from rheology import discrete

NAME = "gk"
#: named ``gk:N`` with N its Kelvin elements
COUNTED = True
PARAMS = ("Kmn", "Cmn", "Kkn", "Ckn", "Kms", "Cms", "Kks", "Cks")
UNITS = {"Kmn": "N/m", "Cmn": "N s/m", "Kkn": "N/m (list)", "Ckn": "N s/m (list)",
         "Kms": "N/m", "Cms": "N s/m", "Kks": "N/m (list)", "Cks": "N s/m (list)"}
STIFFNESS = ("Kmn", "Kkn", "Kms", "Kks")
VISCOUS = ("Cmn", "Ckn", "Cms", "Cks")

creep_compliance = discrete.gk_creep
complex_modulus = discrete.gk_complex_stiffness


def check(p, where):
    from . import _positive

    law = str(p.get("law", NAME))
    n = None
    if ":" in law:
        try:
            n = int(law.split(":", 1)[1])
        except ValueError:
            n = -1
        if not 1 <= n <= discrete.NSTATE_MAX:
            raise InputError(f"law '{law}': N must be 1..{discrete.NSTATE_MAX}", field=f"{where}.law",
                             fix=f"name it gk:N with N = 1..{discrete.NSTATE_MAX} Kelvin elements")
    for k in PARAMS:
        if k not in p:
            raise InputError(f"law '{law}' needs coefficient '{k}'", field=f"{where}.{k}",
                             fix=f"give all of {list(PARAMS)} (Kk*, Ck* as lists of N numbers)")
        v = np.atleast_1d(np.asarray(p[k], dtype=object))
        if k in ("Kmn", "Cmn", "Kms", "Cms") and v.size != 1:
            raise InputError(f"law '{law}': '{k}' must be one number", field=f"{where}.{k}", fix="give one number")
        if k not in ("Kmn", "Cmn", "Kms", "Cms"):
            m = n if n is not None else np.atleast_1d(p["Kkn"]).size
            if v.size != m or not 1 <= m <= discrete.NSTATE_MAX:
                raise InputError(f"law '{law}': '{k}' has {v.size} numbers, {m} Kelvin elements expected",
                                 field=f"{where}.{k}", fix=f"give one number per Kelvin element (1..{discrete.NSTATE_MAX})")
        for x in v:
            _positive(law, k, x, where)


def _dir(p, d):
    return (float(np.squeeze(p[f"Km{d}"])), float(np.squeeze(p[f"Cm{d}"])),
            np.atleast_1d(np.asarray(p[f"Kk{d}"], float)), np.atleast_1d(np.asarray(p[f"Ck{d}"], float)))


def closed_form_args(p, direction="n"):
    """The arguments of this module's closed forms for one direction: (Km, Cm, K list, C list)."""
    return _dir(p, direction)


def elements(p, direction="n"):
    """(Km, Cm, K₀, C₀): the Maxwell part and the first Kelvin element (a summary)."""
    Km, Cm, K, C = _dir(p, direction)
    return (Km, Cm, float(K[0]), float(C[0]))


def coefficients(p, dt):
    n = discrete.gk_row(*_dir(p, "n"), dt)
    s = discrete.gk_row(*_dir(p, "s"), dt)
    return n, s, (_dir(p, "n")[0], _dir(p, "s")[0])


def energy_form(p, direction="n"):
    """F²/(2Km) + Σ ½ Kᵢ uᵢ² (the states are the Kelvin displacements)."""
    from . import diagonal_form

    Km, _, K, _ = _dir(p, direction)
    return diagonal_form(1.0 / Km, tuple(K))
