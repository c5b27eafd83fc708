"""Contact laws of the 2D DEM, registered by name.

Every linear viscoelastic law is the one discrete recurrence of :mod:`rheology.discrete` (also the 3D
DEM's): per direction (normal, shear) a contact carries its force F and at most ``NSTATE_MAX`` internal
states uₑ, and one step with the displacement increment Δu is

    F⁺  = a_du·Δu + a_f·F + Σₑ aₑ·uₑ
    uₑ⁺ = bₑ·uₑ + gₑ·(F⁺ + F) + hₑ·Δu

A law is a module with ``NAME``, ``PARAMS`` (coefficient names, units in ``UNITS``), ``STIFFNESS`` and
``VISCOUS`` (the names the class table scales: stiffnesses by the thickness and the RAP bond factor,
viscosities by the thickness and 1/time_scale), ``check(p, where)`` (ranges checked at setup, naming law and
coefficient), ``coefficients(p, dt)`` → (normal row, shear row, (kn, ks) instantaneous), ``elements(p, d)``
(Maxwell spring and dashpot, first Kelvin element: a summary), ``closed_form_args(p, d)`` (the
arguments of its closed forms for direction d), ``energy_form(p, d)`` (the stored energy
½ xᵀQx of x = (F, u₀, …)) and its closed forms (``creep_compliance``, ``complex_modulus``, from
:mod:`rheology.discrete`). The kernel reads the rows (``params.build_table``) and never branches on the law:
**a new linear law is a row generator in rheology/discrete.py, a module here and one entry in** :data:`LAWS`.

| name | coefficients | states | law |
|---|---|---|---|
| ``linear`` | kn, ks | 0 | normal + shear springs |
| ``burgers`` | Kmn, Cmn, Kkn, Ckn, Kms, Cms, Kks, Cks | 1 | Maxwell + Kelvin in series (PFC's scheme) |
| ``spring+burgers`` | Kn, Ks + the Burgers 8 | 1 | a spring in series with a Burgers element |
| ``gk:N`` | Kmn, Cmn, Kms, Cms, lists Kkn, Ckn, Kks, Cks of N | N ≤ 4 | Maxwell + N Kelvin elements |
| ``burgers+network`` | the Burgers 8 + Ken, Kes | 2 | Burgers ∥ an elastic spring Ke |

A bond of any law may soften (class key ``softening``: ``bilinear`` or ``exponential``, module
``softening``): a cohesive element with a fracture energy in series with the law. Friction after a break
and the softening element are the nonlinear parts: they are the kernel's own branches.
"""
from __future__ import annotations

import math

import numpy as np

from asphalt_dem.errors import InputError
from rheology import discrete

#: numbers of one direction's row in the class table (rheology.discrete.ROW)
NCOEF = discrete.ROW
NSTATE_MAX = discrete.NSTATE_MAX
#: a row step of one direction (numpy reference of what the kernel does): (F⁺, u⁺) = row_step(row, F, u, Δu)
row_step = discrete.step


def check_positive(law, p, names, where):
    for n in names:
        if n not in p:
            raise InputError(f"law '{law}' needs coefficient '{n}'", field=f"{where}.{n}",
                             fix=f"give all of {list(names)}")
        _positive(law, n, p[n], where)


def _positive(law, n, v, where):
    try:
        v = float(v)
    except (TypeError, ValueError):
        raise InputError(f"law '{law}': coefficient '{n}' = {v!r} is not a number", field=f"{where}.{n}",
                         fix="give a positive number") from None
    if not math.isfinite(v) or v <= 0:
        raise InputError(f"law '{law}': coefficient '{n}' = {v} must be positive and finite",
                         field=f"{where}.{n}", fix="give a positive, finite value (SI units)")
    return v


def diagonal_form(inv_spring, springs=()):
    """The energy form ½ xᵀQx of a law whose states are Kelvin displacements: Q = diag(1/K_F, K₀, …)."""
    q = np.zeros((1 + len(springs),) * 2)
    q[0, 0] = inv_spring
    for e, k in enumerate(springs):
        q[1 + e, 1 + e] = k
    return q


from . import burgers, burgers_network, gk, linear, softening, spring_burgers  # noqa: E402

#: name -> law module (``gk:N`` is the module ``gk`` with N Kelvin elements)
LAWS = {m.NAME: m for m in (linear, burgers, spring_burgers, gk, burgers_network)}
#: bond softening shapes (a cohesive element in series with any of the laws, per class key "softening")
SOFTENING = softening.SHAPES


def get(name):
    base = name.split(":", 1)[0] if isinstance(name, str) else name
    if base not in LAWS or (base != name and not getattr(LAWS[base], "COUNTED", False)):
        raise InputError(f"unknown contact law '{name}'", field="law",
                         fix=f"choose one of {sorted(LAWS)} (gk:N with N = 1..{NSTATE_MAX} Kelvin elements)")
    return LAWS[base]
