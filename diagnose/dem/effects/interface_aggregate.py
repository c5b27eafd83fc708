"""``interface:aggregate`` — the bonds between virgin aggregate and mortar get their own strength factor."""
from __future__ import annotations

from asphalt_dem import phases

from . import register
from ._interface import Interface, strength_param


@register
class InterfaceAggregate(Interface):
    name = "interface:aggregate"
    CLASS = "agg_mortar"
    PHASE = phases.AGGREGATE
    PHASE_NAME = "virgin aggregate"
    meaning = ("the virgin aggregate–mortar bonds have their own strength: dusty or stripped aggregate, "
               "or an adhesion different from the mortar's cohesion")
    signature = "peak load error grows with the aggregate content; cracks run around the aggregates"
    kinds = ("peak_load",)  # the residual components the signature names
    verdict = "the adhesion between aggregate and mortar differs from the mortar's cohesion"
    PARAMS = strength_param("agg_mortar_strength")
