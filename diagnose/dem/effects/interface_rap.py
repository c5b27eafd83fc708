"""``interface:rap`` — the bonds between RAP and mortar (RAP's aged binder film) get their own strength factor."""
from __future__ import annotations

from asphalt_dem import phases

from . import register
from ._interface import Interface, strength_param


@register
class InterfaceRap(Interface):
    name = "interface:rap"
    CLASS = "rap_mortar"
    PHASE = phases.RAP
    PHASE_NAME = "RAP"
    meaning = ("the RAP–mortar bonds (RAP's aged binder film) have their own strength: weak or strong blending "
               "of the aged and virgin binders")
    signature = "peak load error grows with the specimens' RAP content; cracks follow the RAP grains"
    kinds = ("peak_load",)  # the residual components the signature names
    verdict = ("the bond between RAP and mortar is not as strong as the mortar's own: the aged film of the RAP "
               "does not blend as the start parameters assume")
    PARAMS = strength_param("rap_mortar_strength")
