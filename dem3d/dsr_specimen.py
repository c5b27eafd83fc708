"""The DSR specimen: the cylinder between the plates (simple-cubic lattice, a random packing, or a saved
dem3d specimen) with the mastic's filler and rubber on lattice sites."""
from __future__ import annotations

from . import specimen as sp


def build_specimen(diameter=8e-3, gap=2e-3, particle=0.2e-3, mastic=None, seed=0, clump_size=1,
                   specimen=None):
    """The DSR lattice cylinder with filler/rubber sites when the mastic has them."""
    if specimen == "random":
        spec = sp.random_cylinder(diameter, gap, particle, seed=seed)
    elif specimen and specimen != "sc":
        spec = sp.Specimen3D.load(specimen)
    else:
        spec = sp.sc_cylinder(diameter, gap, particle)
    if specimen not in (None, "sc", "random"):
        return spec  # a loaded specimen keeps its own phases
    if mastic is not None:
        if mastic.filler_volume_fraction > 0:
            sp.assign_phases(spec, {sp.LIMESTONE: mastic.filler_volume_fraction}, seed=seed,
                             clump_size=max(clump_size, mastic.clump_size), gradation_um=mastic.filler_gradation_um)
        if mastic.rubber_volume_fraction > 0:
            sp.assign_phases(spec, {sp.RUBBER: mastic.rubber_volume_fraction}, seed=seed + 1,
                             clump_size=max(clump_size, mastic.clump_size))
    return spec
