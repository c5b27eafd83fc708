"""``bridging`` — an opened crack still carries load: the mortar-bearing bonds' softening gets a long low tail
(dem2d/contacts/softening.py, shape ``bridging``: the first branch down to a knee at force ratio ψ, then a
tail to zero at the opening w_tail), mastic ligaments stretching across the crack and aggregate interlock.

One fitted parameter, the knee's force ratio ψ = ``bridging_force_ratio`` (linear, 0–0.6; null 0). The tail's
end w_tail is a material length in metres of contact opening, not fitted: it is read from the start
parameters where a mortar-bearing class gives ``bridging_opening_m`` (a class may carry it with
``"softening": "bridging"`` and ψ = 0, which is the bilinear bond), else :data:`TAIL_OPENING_M`. It is not a
second fitted parameter because at the null (ψ = 0) the curves do not depend on it: its Jacobian column
vanishes there, and the ladder screens and tests a candidate from its null.

The first branch is what the set already has: the ``softening`` effect's G_f where that effect is in the model
(this one is applied after it: ``late = 2``), else the brittle bond (G_f = the snap-back minimum, the first
branch vertical: at the strength the force drops to ψ F and the tail begins). Where a class's first branch is
longer than w_tail the tail is null there (w_tail clamped to δc; contacts/softening.py).

The null ψ = 0 returns the parameter set unchanged (exactly today's model, whatever else the model holds).
"""
from __future__ import annotations

import math

from . import MORTAR_CLASSES, Effect, Param, register

#: the tail's end (m of normal contact opening) when the start parameters do not give one: the post-peak of
#: the lab's IDEAL-CT discs declines from 85 to 65 % of the peak over 2–3.5 mm of plate travel (152 mm discs);
#: an opening crack of a split disc opens by about the plate travel (docs/itt_vs_lab.md "Crack bridging")
TAIL_OPENING_M = 3.0e-3
#: G/G_min margin above 1 for a brittle class's first branch (the kernel refuses G < G_min·(1 − 1e-12))
_MARGIN = 1.0 + 1e-9


def tail_opening(params):
    """w_tail (m): the first mortar-bearing class's ``bridging_opening_m`` in ``params``, else the default."""
    for c in MORTAR_CLASSES:
        cl = params.get("classes", {}).get(c) or {}
        if "bridging_opening_m" in cl:
            return float(cl["bridging_opening_m"])
    return TAIL_OPENING_M


@register
class Bridging(Effect):
    name = "bridging"
    late = 2  # after every other effect, softening included (its first branch is the set's)
    #: offered by the ladder only with --include bridging: its post-peak signature overlaps friction's and
    #: softening's, and as a default candidate it took friction's refit slot on the hidden bench's friction set
    #: (friction x 2.5 no longer named: 8 -> 7 of 9; docs/diagnose_dem.md "Crack bridging in the library")
    opt_in = True
    meaning = ("an opened crack still carries load: the mortar-bearing bonds' softening ends in a long tail from "
               "a knee at force ratio ψ to zero at a material opening (crack bridging; ψ = 0 = no tail)")
    signature = ("post-peak displacements too short at the right peak: the load falls from 85 to 65 % of the peak "
                 "within a fraction of the lab's travel")
    kinds = ("post_peak",)
    gate_kinds = ("pre_peak", "peak_load", "displacement_at_peak", "post_peak")
    twin_scan = (1.0, 2.0, 3.0)
    verdict = ("the cracks let go too early: an opened crack of the mixture still carries load over millimetres "
               "(mastic ligaments, aggregate interlock) that the bonds' softening does not carry")
    acts_on = "the tail of the bonds' softening after their crack has opened"
    PARAMS = (Param("bridging_force_ratio", 0.0, 0.0, 0.6, 0.05, log_factor=False),)

    def needs(self, dataset):
        try:
            from dem2d.contacts.softening import SHAPES
        except ImportError:
            return "this dem2d has no softening bonds"
        if "bridging" not in SHAPES:
            return "this dem2d has no bridging softening (dem2d/contacts/softening.py)"
        return None

    def apply(self, params, values, conditions):
        psi = float(values["bridging_force_ratio"])
        if psi == 0.0:
            return params  # the null: today's model, bitwise
        from dem2d.contacts.softening import SHAPES, critical_opening
        from dem2d.params import CLASS_ID, min_fracture_energy_J_m2

        bond = conditions.get("_bond")
        if bond is None:
            raise ValueError("bridging needs the specimen's bond radii (conditions['_bond'])")
        w = tail_opening(params)
        for c in MORTAR_CLASSES:
            cl = params["classes"].get(c)
            if cl is None or not math.isfinite(float(cl.get("tensile_strength_Pa", math.inf))):
                continue
            if cl.get("softening", "none") == "none":  # brittle: the first branch at the snap-back minimum
                r = bond["r_bond_m"][CLASS_ID[c]]
                cl["softening"] = "bilinear"
                gmin, _ = min_fracture_energy_J_m2(params, c, r, bond["thickness_m"], bond["rap_pct"])
                cl["fracture_energy_J_m2"] = float(gmin * _MARGIN)
            # the first branch's opening as the class table computes it (per unit bond area: F = strength)
            dc = critical_opening(float(cl["fracture_energy_J_m2"]), float(cl["tensile_strength_Pa"]), 1.0,
                                  SHAPES["bridging"])
            cl["softening"] = "bridging"
            cl["bridging_force_ratio"] = psi
            cl["bridging_opening_m"] = float(max(w, dc * (1.0 + 1e-9)))
        return params
