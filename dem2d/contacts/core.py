"""``core_overlap_fraction``: the compressive hard core of a bonded contact (a class key, any law).

A bonded viscoelastic contact (``burgers``, ``spring+burgers``) has no long-term stiffness: under a sustained
compression its Maxwell dashpot flows without limit, so the mortar under an ITT's loading strip keeps
squeezing until two disks overlap by half a radius (the engine's blow-up bound). A real mortar bridge holds
fine aggregate (the sand below the section's smallest grain): once it is compressed far enough the sand
skeleton locks and carries the load elastically. The hard core is that skeleton: with
``core_overlap_fraction`` = h on a class, a *bonded* contact of the class whose geometric overlap
ov = r_i + r_j − d exceeds h · min(r_i, r_j) carries, in parallel with its law, the elastic force

    F_core = k · (ov − h · r_min),   k = the class's frictional normal stiffness (table column 10),

the stiffness the same contact has in compression once its bond has broken (the law's instantaneous normal
stiffness): a bonded contact is then never softer in deep compression than the broken one. Below the
threshold, and without the key (h = ∞, the default), nothing changes: the runs are bitwise those of the law
alone. The core has no shear part and never acts in tension (ov < h r_min ⇒ F_core = 0). The bond's
strength criteria read the law's force (the mortar bridge's), not the core's. When the bond breaks the
frictional contact takes over the total force (law + core), continuously.

Energy: the core is a spring; its stored energy ½ k (ov − h r_min)² is part of the contact strain energy
(``System.energies``), its work part of the contact work. The time step counts the core's stiffness in
parallel with the law's (classes with a core: normal stiffness 2 k in the critical-step estimate).

Closed forms (two disks; tests/dem2d/test_dem2d_lab.py): the core force at a given overlap (:func:`force`);
under a constant compressive force F the Burgers law creeps without bound, J(t) = 1/Km + t/Cm + …, while
with the core the overlap tends to h r_min + F / k (the law relaxes to zero force at constant overlap;
:func:`creep_limit`).
"""
from __future__ import annotations

import numpy as np

NAME = "core_overlap_fraction"
#: class-table column of the threshold (fraction of the smaller radius; 1e300: no core)
C_CORE = 20
#: the table value of "no core"
NONE = 1e300


def force(overlap_m, r_min_m, fraction, k_N_m):
    """Core force (N, compression positive) at geometric overlap ``overlap_m`` (numpy)."""
    x = np.asarray(overlap_m, float) - fraction * np.asarray(r_min_m, float)
    return k_N_m * np.clip(x, 0.0, None)


def stored(overlap_m, r_min_m, fraction, k_N_m):
    """Elastic energy (J) in the core at overlap ``overlap_m`` (numpy)."""
    x = np.clip(np.asarray(overlap_m, float) - fraction * np.asarray(r_min_m, float), 0.0, None)
    return 0.5 * k_N_m * x * x


def creep_limit(F_N, r_min_m, fraction, k_N_m):
    """Overlap (m) a bonded Burgers contact with a core tends to under a constant compressive force F."""
    return fraction * r_min_m + F_N / k_N_m


def creep_rates(Km, Cm, Kk, Ck, k_N_m):
    """The two decay rates (1/s, negative) of the approach to :func:`creep_limit` once the core is engaged:
    the poles of u = F / (1/J̄(s) + k), J̄(s) = 1/Km + 1/(Cm s) + 1/(Kk + Ck s) the Burgers compliance,
    i.e. the roots of a Cm Ck s² + (a Cm Kk + Ck + Cm) s + Kk = 0 with a = 1/Km + 1/k."""
    a = 1.0 / Km + 1.0 / k_N_m
    return np.sort(np.roots([a * Cm * Ck, a * Cm * Kk + Ck + Cm, Kk]).real)[::-1]
