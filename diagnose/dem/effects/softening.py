"""``softening`` — the mortar-bearing bonds soften (a cohesive damage law, dem2d/contacts/softening.py) with a
fracture energy G_f = ratio × the snap-back minimum; ratio 1 (the null) is today's brittle bond.

The minimum (``dem2d.params.min_fracture_energy_J_m2``: the elastic energy at the strength per unit bond
area) depends on each class's strength and instantaneous stiffness and on the specimen's bond radius, so the
ratio is the natural, dimensionless parameter: it stays valid while the base factors move, and the effect is
applied after every other one (``late``). The mode II energy follows the kernel's default rule (the same
ratio to its own minimum).
"""
from __future__ import annotations

import math

from . import MORTAR_CLASSES, Effect, Param, register

#: G/G_min is applied with this margin above 1 (the kernel refuses G < G_min·(1 − 1e-12))
_MARGIN = 1.0 + 1e-9


@register
class Softening(Effect):
    name = "softening"
    late = True
    meaning = ("the mortar-bearing bonds soften with a fracture energy G_f = ratio × the snap-back minimum "
               "(bilinear cohesive law; ratio 1 = the brittle bond)")
    signature = "post-peak displacements too short at the right peak: the curve drops where the lab's declines"
    kinds = ("post_peak",)  # the residual components the signature names
    #: its refit confirms its gain on every component at the condition level (it acts alike at every condition
    #: and frees the strength the base had bent to absorb it: measured on the planted sets, docs/diagnose_dem.md)
    gate_kinds = ("pre_peak", "peak_load", "displacement_at_peak", "post_peak")
    #: tested by the twin profile (diagnose.dem.twins) at these multiples of its difference step from the null:
    #: its one-run difference column is the post-peak jitter over the step, and the base's run is the luckiest of
    #: its fit's (docs/diagnose_dem.md "Post-peak effects")
    twin_scan = (1.0, 2.0, 3.0)
    verdict = ("the bonds break too brittlely: the mortar's cracks have a fracture energy to spend (a process "
               "zone) that brittle bonds do not have")
    acts_on = "the bonds' softening after their strength"
    PARAMS = (Param("softening_ratio", 0.0, 0.0, math.log(1e4), 0.7),)

    def needs(self, dataset):
        try:
            from dem2d.params import min_fracture_energy_J_m2  # noqa: F401
        except ImportError:
            return "this dem2d has no softening bonds (dem2d.params.min_fracture_energy_J_m2)"
        return None

    def apply(self, params, values, conditions):
        from dem2d.params import CLASS_ID, min_fracture_energy_J_m2

        ratio = math.exp(values["softening_ratio"])
        bond = conditions.get("_bond")
        if bond is None:
            raise ValueError("softening needs the specimen's bond radii (conditions['_bond'])")
        for c in MORTAR_CLASSES:
            cl = params["classes"].get(c)
            if cl is None or not math.isfinite(float(cl.get("tensile_strength_Pa", math.inf))):
                continue
            r = bond["r_bond_m"][CLASS_ID[c]]
            cl["softening"] = cl.get("softening", "bilinear") if cl.get("softening", "none") != "none" else "bilinear"
            cl.pop("fracture_energy_J_m2", None)
            gmin, _ = min_fracture_energy_J_m2(params, c, r, bond["thickness_m"], bond["rap_pct"])
            cl["fracture_energy_J_m2"] = float(gmin * ratio * _MARGIN)
        return params
