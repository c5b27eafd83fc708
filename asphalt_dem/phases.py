"""The phase table: one row per phase id, used by imaging, dem2d, dem3d and diagnose.

Ids 0–4 are the contract's (ARCHITECTURE.md "Phases and specimens"): label images, specimen arrays,
plots. Ids 5 and 6 are dem3d's mastic inclusions (limestone filler, crumb rubber) on lattice sites.

Phase 1 is the matrix that carries the binder: in a mixture section it is the mortar (mastic with the
fine aggregate), in a 3D DSR mastic specimen it is the bitumen the filler sits in. Both are the same
phase (the viscoelastic matrix) and have one name, ``mortar``; ``bitumen``, ``binder`` and ``mastic``
are accepted as its aliases wherever a name is read (``masses_g`` in a dsr P.json, for example).

``mortar_bearing``: the phase carries the matrix's viscoelasticity, so a contact with it is a
mortar-bearing contact (dem2d's classes ``mortar``, ``agg_mortar``, ``rap_mortar``; the ones a
``stiffness`` factor scales). RAP aggregate carries an aged binder film, which belongs to its own
classes, not to the mortar's.

``colour`` is the phase's colour in every picture; ``tint`` a pale version of it for a background
under an overlay (dem2d's force chains).
"""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Phase:
    id: int
    name: str  #: the one name (JSON keys, counts, CSV values)
    label: str  #: what a legend says
    colour: str  #: "#rrggbb"
    mortar_bearing: bool = False
    aliases: tuple = ()

    @property
    def tint(self):
        """``colour`` mixed 70 % with white: a background that overlays stay readable on."""
        return _mix_white(self.colour, 0.7)

    @property
    def rgb(self):
        """``colour`` as three floats 0..1."""
        return tuple(int(self.colour[i:i + 2], 16) / 255.0 for i in (1, 3, 5))


def _mix_white(hexcol, w):
    c = [int(hexcol[i:i + 2], 16) for i in (1, 3, 5)]
    return "#" + "".join(f"{round(v + (255 - v) * w):02x}" for v in c)


OUTSIDE, MORTAR, AGGREGATE, RAP, VOID, LIMESTONE, RUBBER = range(7)

TABLE = (
    Phase(OUTSIDE, "outside", "outside", "#ffffff"),
    Phase(MORTAR, "mortar", "mortar", "#59595f", mortar_bearing=True, aliases=("bitumen", "binder", "mastic")),
    Phase(AGGREGATE, "aggregate", "virgin aggregate", "#e6bf59"),
    Phase(RAP, "rap", "RAP aggregate", "#cc3326"),
    Phase(VOID, "void", "air void", "#1a73f2"),
    Phase(LIMESTONE, "limestone", "limestone filler", "#7fb3d5"),
    Phase(RUBBER, "rubber", "crumb rubber", "#2e8b57"),
)
BY_ID = {p.id: p for p in TABLE}
#: id -> name
NAMES = {p.id: p.name for p in TABLE}
#: the contract's phases (0–4): what an image, a 2D specimen and its JSON counts hold
CONTRACT = (OUTSIDE, MORTAR, AGGREGATE, RAP, VOID)
#: the phases inside a 2D specimen (JSON counts, area fractions, IoU): 1–4
INSIDE = (MORTAR, AGGREGATE, RAP, VOID)
MORTAR_BEARING = tuple(p.id for p in TABLE if p.mortar_bearing)

_LOOKUP = {n: p.id for p in TABLE for n in (p.name, *p.aliases)}


def phase_id(key):
    """The id of a phase given by id or by name (aliases included); ``None`` when unknown."""
    if isinstance(key, (int,)) or hasattr(key, "__index__"):
        k = int(key)
        return k if k in BY_ID else None
    return _LOOKUP.get(str(key).strip().lower())


def name(pid):
    """The phase's name (``str(pid)`` for an id outside the table)."""
    p = BY_ID.get(int(pid))
    return p.name if p else str(pid)


def label(pid):
    p = BY_ID.get(int(pid))
    return p.label if p else f"phase {pid}"


def colour(pid, default="#000000"):
    p = BY_ID.get(int(pid))
    return p.colour if p else default


def rgb_table():
    """(max id + 1, 3) float array of the colours by id (index it with a label image)."""
    import numpy as np

    out = np.ones((max(BY_ID) + 1, 3))
    for p in TABLE:
        out[p.id] = p.rgb
    return out


def is_mortar_bearing(pi, pj=None):
    """True when phase ``pi`` (or either of a contact's phases ``pi``, ``pj``) carries the mortar."""
    return int(pi) in MORTAR_BEARING or (pj is not None and int(pj) in MORTAR_BEARING)
