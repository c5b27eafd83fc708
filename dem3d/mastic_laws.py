"""The DSR's law table: which contact law and coefficients each bonded phase pair of a mastic specimen gets
(bitumen–bitumen, bitumen–limestone, limestone–limestone, … ; Lin et al. Eqs. 6.2–6.3, the lattice
conversion of :mod:`rheology.contact`), with the binder's law taken from the contact-law registry."""
from __future__ import annotations

import numpy as np

from asphalt_dem import phases
from asphalt_dem.errors import InputError
from rheology import contact as rc

from .contacts import get_law
from .contacts.burgers_network import BurgersNetwork
from .contacts.gk import GeneralizedKelvin
from .contacts.linear import Linear


def mastic_laws(spec, mastic, beta=1.0, law="burgers", omega=None):
    """Contact type per bond from the phase pair, and the law table.

    Returns (ctype array, laws list of (law class, normal params, shear params), names).
    """
    d = spec.spacing
    cs = rc.sphere_length_factor(d, "sc", "shear") * beta
    # E = 3G (ν = 0.5) for the normal springs, or Vignali et al.'s Eqs. 15–18 (normal = shear)
    cn = cs if mastic.normal_equals_shear else rc.sphere_length_factor(d, "sc", "normal") * 3.0 * beta
    bb_n = rc.burgers_to_contact(mastic.burgers, cn)
    bb_s = rc.burgers_to_contact(mastic.burgers, cs)
    # filler–filler and rubber–rubber contacts: Lin et al. Eq. 6.2, Kn = A·E_r/(2R), Ks = Kn/(2(1+ν)),
    # A = π r² (PFC's contact area of two spheres of radius r = d/2), 2R = d
    area = np.pi * (d / 2) ** 2
    kf_n, kf_s = rc.lin_filler_contact(mastic.filler_E_Pa(), mastic.limestone_poisson, area, d)
    kr_n, kr_s = rc.lin_filler_contact(mastic.rubber_E_Pa(), mastic.rubber_poisson, area, d)
    if mastic.filler_cap is not None:  # (not in the paper: an optional cap, see FILLER_CAP)
        kf_n, kf_s = min(kf_n, mastic.filler_cap * bb_n["Km"]), min(kf_s, mastic.filler_cap * bb_s["Km"])

    if mastic.extra_kelvin:  # a kelvin:N binder: its own generalized Kelvin contacts (gk:N)
        if not (law == "burgers" or law.startswith("gk")):
            raise InputError(f"a kelvin:{mastic.n_kelvin} binder needs the gk law, not {law!r}", field="law",
                             fix="use --law burgers or gk (the binder's own generalized Kelvin contacts)")
        bit_n, bit_s = (rc.scale_gk(mastic.gk_macro(), c) for c in (cn, cs))
    else:
        bit_n, bit_s = bb_n, bb_s

    def visco(pn, ps):
        if mastic.extra_kelvin:
            return (GeneralizedKelvin, pn, ps)
        L = get_law(law)  # the registry's binder laws build their coefficients from the Burgers contact
        return (L, L.binder_params(pn, omega), L.binder_params(ps, omega))

    def bitumen_filler(k_n, k_s):
        if mastic.bitumen_filler_rule == "lin":  # Eq. 6.3 as written
            return visco(rc.lin_bitumen_filler_contact(bit_n, k_n), rc.lin_bitumen_filler_contact(bit_s, k_s))
        if mastic.bitumen_filler_rule == "series":
            return visco(rc.bitumen_filler_contact(bit_n, k_n), rc.bitumen_filler_contact(bit_s, k_s))
        if law != "burgers" or mastic.extra_kelvin:
            raise InputError(f"bitumen_filler_rule 'parallel' needs a Burgers binder and the burgers law, not {law!r}"
                             + (f" with a kelvin:{mastic.n_kelvin} binder" if mastic.extra_kelvin else ""),
                             field="bitumen_filler_rule", fix="use --law burgers or the series rule")
        return (BurgersNetwork, {**bb_n, "Ke": k_n}, {**bb_s, "Ke": k_s})

    if mastic.network_G_Pa > 0:
        if law != "burgers":
            raise InputError(f"a network binder (Ge_Pa > 0) needs the burgers law, not {law!r}",
                             field="Ge_Pa", fix="use --law burgers")
        bitumen = (BurgersNetwork, {**bb_n, "Ke": cn * mastic.network_G_Pa}, {**bb_s, "Ke": cs * mastic.network_G_Pa})
    else:
        bitumen = visco(bit_n, bit_s)
    B, F, R = phases.MORTAR, phases.LIMESTONE, phases.RUBBER  # the bitumen matrix is phase 1
    table = {  # built only for the phase pairs the specimen has
        (B, B): ("bitumen-bitumen", lambda: bitumen),
        (B, F): ("bitumen-limestone", lambda: bitumen_filler(kf_n, kf_s)),
        (F, F): ("limestone-limestone", lambda: (Linear, {"k": kf_n}, {"k": kf_s})),
        (B, R): ("bitumen-rubber", lambda: bitumen_filler(kr_n, kr_s)),
        (R, R): ("rubber-rubber", lambda: (Linear, {"k": kr_n}, {"k": kr_s})),
        (F, R): ("limestone-rubber", lambda: (Linear, {"k": rc.series_springs(kf_n, kr_n)},
                                              {"k": rc.series_springs(kf_s, kr_s)})),
    }
    a = spec.phase[spec.ci]
    b = spec.phase[spec.cj]
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    keys = sorted(set(zip(lo.tolist(), hi.tolist())))
    names, laws = [], []
    ctype = np.zeros(len(a), np.int64)
    for t, key in enumerate(keys):
        name, entry = table[key]
        names.append(name)
        laws.append(entry())
        ctype[(lo == key[0]) & (hi == key[1])] = t
    return ctype, laws, names
