"""``friction`` — one factor on the post-breakage friction coefficient of every contact.

The friction in force is a class's own ``friction`` where it gives one, else the start's RAP-dependent table
``friction_by_rap_pct`` (sheng2020: 0.5/0.3/0.1/0.1 at 0/10/20/40 % RAP, no class friction), else none (0). The
factor multiplies whichever holds, so at its null (factor 1) the parameter set is the start's own: writing a
class friction where the start had none would replace the table's values by 0 (friction removed) at every value
of the factor, the null included.
"""
from __future__ import annotations

import math

from . import Effect, Param, register

#: friction coefficients are capped here (the factor's upper bound times a steep 1.0)
MU_MAX = 5.0


@register
class Friction(Effect):
    name = "friction"
    meaning = "the friction of broken bonds and new contacts (every class) × a factor"
    signature = "post-peak load too high or too low at the right peak"
    kinds = ("post_peak",)  # the residual components the signature names
    #: its refit confirms its gain on every component at the condition level (it acts alike at every condition
    #: and frees the strength the base had bent to absorb it: measured on the planted sets, docs/diagnose_dem.md)
    gate_kinds = ("pre_peak", "peak_load", "displacement_at_peak", "post_peak")
    #: tested by the twin profile (diagnose.dem.twins) at these multiples of its difference step from the null:
    #: its one-run difference column is the post-peak jitter over the step, and the base's run is the luckiest of
    #: its fit's (docs/diagnose_dem.md "Post-peak effects")
    twin_scan = (-2.0, 2.0, 4.0)
    verdict = "the friction of the cracked faces carries a different share of the post-peak load"
    acts_on = "the friction of broken bonds"
    PARAMS = (Param("friction", 0.0, math.log(0.05), math.log(5.0), 0.3),)

    def apply(self, params, values, conditions):
        f = math.exp(values["friction"])
        for cl in params["classes"].values():
            if "friction" in cl and cl["friction"] is not None:
                cl["friction"] = min(float(cl["friction"]) * f, MU_MAX)
        table = params.get("friction_by_rap_pct")
        if table:
            params["friction_by_rap_pct"] = {k: min(float(v) * f, MU_MAX) for k, v in table.items()}
        return params
