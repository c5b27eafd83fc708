"""The DEM effect library: each effect one module, registered by name.

An effect (:class:`Effect`) changes the *parameter set* a DEM run gets — never the kernel. It declares

* ``name`` (a token, ``mortar:COL`` for a condition effect bound to column COL), ``meaning``, ``signature``
  (the residual pattern it explains) and ``verdict`` (its sentence in the diagnosis);
* ``params``: :class:`Param` (name, null value, bounds, finite-difference step), fitted in the units given
  (log factors: the factor is exp(value));
* ``needs(dataset)`` → None when it applies, else the reason it does not (a varying numeric condition, RAP
  disks present …);
* ``apply(params, values, conditions)`` → a new resolved parameter set for one specimen (conditions: that
  specimen's condition values).

The two base factors every diagnosis fits, ``stiffness`` and ``strength``, are effects of the same kind
(:mod:`.base`). A new effect is a new module here that calls :func:`register`; nothing else changes.
"""
from __future__ import annotations

import copy
import dataclasses
import importlib
import math
import pkgutil
import re
from dataclasses import dataclass

from asphalt_dem.errors import InputError

#: contact classes that carry mortar (their Burgers elements are the mortar's viscoelasticity)
from dem2d.params import MORTAR_BEARING_CLASSES as MORTAR_CLASSES  # noqa: E402
BURGERS_K = ("Kmn", "Kkn", "Kms", "Kks")
BURGERS_C = ("Cmn", "Ckn", "Cms", "Cks")
STRENGTHS = ("tensile_strength_Pa", "shear_strength_Pa")


@dataclass
class Param:
    name: str
    null: float = 0.0
    lo: float = -math.inf
    hi: float = math.inf
    step: float = 0.05  # finite-difference step (in the fitted units)
    log_factor: bool = True  # value v means a factor exp(v)
    unit: str = ""
    #: the ladder's screening step (fitted units, its sign the side screened): None = the ladder's default,
    #: ``diagnose.dem.ladder.SCREEN_MULT`` × ``step`` (a per-parameter setting for an effect that needs its own)
    screen_step: float | None = None

    def public(self, v):
        """What the JSON reports: the factor exp(v) for a log factor, v otherwise."""
        return math.exp(v) if self.log_factor else v


class Effect:
    """Base class; subclasses set the class attributes and implement ``apply`` (and ``needs``)."""

    name = ""
    meaning = ""
    signature = ""
    #: the residual components (the test's ``components``) its signature names: the ladder tests a candidate
    #: on these at the condition level; () = all components pooled
    kinds = ()
    #: the kinds on which a refit must confirm its gain at the condition level (the ladder's signature gate);
    #: None = ``kinds``. An effect that acts alike at every condition (friction, softening) raises the peak the
    #: base's strength had absorbed, so its refit's gain lies across the components, not in the one it names
    gate_kinds = None
    #: the refit's start scan, in multiples of each parameter's difference step from its null; None = the
    #: ladder's ``SCAN_STEPS`` (a per-effect setting: an interface is scanned on both sides)
    scan_steps = None
    verdict = ""
    takes_column = False
    #: the virtual tests (``diagnose.dem.protocol.TESTS``) whose parameter set this effect edits; on another
    #: test's data it is skipped with :func:`not_applicable`'s reason (``acts_on`` says what it edits)
    tests = ("itt",)
    acts_on = ""
    #: offered by the ladder only when asked for (``diagnose_dem(include=…)``, ``--include``): an effect whose
    #: signature overlaps the default library's and which would take their refit slots (``bridging``: on the
    #: hidden bench's friction set it displaced friction from the three refits, 8 -> 7 of 9 named)
    opt_in = False

    def __init__(self, column=None, dataset=None):
        self.column = column
        self.ref = 0.0
        if column is not None and dataset is not None:
            v = dataset.condition_values(column)
            v = v[v == v]
            self.ref = float(v.mean()) if len(v) else 0.0

    @property
    def token(self):
        return f"{self.name}:{self.column}" if self.takes_column else self.name

    @property
    def params(self):
        return [dataclasses.replace(p, name=p.name.replace("COL", self.column or "COL")) for p in self.PARAMS]

    PARAMS = ()

    def needs(self, dataset):
        if self.takes_column:
            if self.column not in dataset.condition_names:
                return f"no condition column {self.column}"
            if not dataset.varying(self.column):
                return f"condition {self.column} does not vary"
        return None

    def x(self, conditions):
        """The condition value of a specimen, centred on the dataset's mean (the base factors carry the mean)."""
        v = float(conditions.get(self.column, math.nan))
        if not math.isfinite(v):
            return 0.0
        return v - self.ref

    def apply(self, params, values, conditions):  # pragma: no cover - interface
        raise NotImplementedError


_REGISTRY = {}


def register(cls):
    _REGISTRY[cls.name + (":COL" if cls.takes_column else "")] = cls
    return cls


def _load():
    if _REGISTRY.get("_loaded"):
        return
    for info in pkgutil.iter_modules(__path__):
        if not info.name.startswith("_"):
            importlib.import_module(f"{__name__}.{info.name}")
    _REGISTRY["_loaded"] = True


def known():
    """{name: Effect class} of every registered effect (base factors included)."""
    _load()
    return {k: v for k, v in _REGISTRY.items() if k != "_loaded"}


def make(token, dataset=None):
    """The Effect for ``token`` (``friction``, ``mortar:ageing_h`` …) bound to ``dataset``."""
    reg = known()
    name, _, col = token.partition(":")
    if token in reg and not reg[token].takes_column:
        return reg[token](None, dataset)
    if name + ":COL" in reg:
        if not col or col == "COL":
            raise InputError(f"effect '{name}:COL' needs a condition column", field="effect",
                             fix=f"write it as {name}:COLUMN, e.g. {name}:rap_pct")
        return reg[name + ":COL"](col, dataset)
    raise InputError(f"unknown DEM effect '{token}'", field="effect", fix=f"known: {', '.join(sorted(reg))}")


def check_names(tokens, field, dataset=None):
    """Refuse (one :class:`InputError`) a name in ``tokens`` (``--exclude`` / ``--include``) that is no DEM effect:
    an effect's registered name (``friction``, ``mortar:COL``), its bare name (``mortar``: every column) or a
    column effect bound to a column (``mortar:ageing_h``: that column only). With ``dataset``, the column must
    be one of its condition columns. The CLI checks before it reads anything, the library again with the data."""
    reg = known()
    bare = {v.name for v in reg.values() if v.takes_column}
    for x in tokens:
        name, _, col = x.partition(":")
        if x in reg or x in bare:
            continue
        cls = reg.get(name + ":COL")
        if cls is None or not col or col == "COL":
            raise InputError(f"unknown DEM effect '{x}'", field=field, fix=f"known: {', '.join(sorted(reg))}")
        if dataset is not None and col not in dataset.condition_names:
            have = ", ".join(dataset.condition_names) or "none"
            raise InputError(f"'{x}' names no condition column of the data", field=field,
                             fix=f"use {name}:COLUMN with one of the condition columns ({have}), or {name} for all")


def not_applicable(eff, dataset):
    """None when ``eff`` can act on ``dataset``'s virtual test, else the reason (an effect whose ``tests`` do not
    name the dataset's test: e.g. a bond strength on the virtual DSR, which breaks no bond), then its own
    :meth:`Effect.needs`."""
    test = getattr(dataset, "test", None)
    if test is not None and test not in eff.tests:
        what = f" it acts on {eff.acts_on}, which" if eff.acts_on else " it acts on what"
        named = {"dsr": "the virtual DSR", "dynmod": "the virtual dynamic-modulus test"}.get(test, f"the {test.upper()}")
        return (f"does not apply to --dem {test}:{what} {named} does not load "
                f"(it acts in {', '.join(eff.tests)})")
    return eff.needs(dataset)


def candidates(current, dataset, exclude=(), include=()):
    """Tokens that can extend the model ``current`` (a list of tokens) on ``dataset``, and skipped ones with
    their reasons: a condition effect attaches to every numeric condition column that varies. An ``opt_in``
    effect is offered only when ``include`` names it."""
    reg = known()
    toks, skipped = [], []
    for name, cls in sorted(reg.items()):
        if getattr(cls, "base", False):
            continue
        if name in exclude or cls.name in exclude:
            continue
        if cls.opt_in and name not in include and cls.name not in include:
            skipped.append({"effect": name, "reason": f"offered only when asked for (--include {cls.name})"})
            continue
        cols = [c for c in dataset.condition_names] if cls.takes_column else [None]
        if cls.takes_column and not cols:
            skipped.append({"effect": name, "reason": "no condition columns"})
        for c in cols:
            eff = cls(c, dataset)
            t = eff.token
            if t in current or t in exclude:
                continue
            why = not_applicable(eff, dataset)
            if why:
                skipped.append({"effect": t, "reason": why})
            else:
                toks.append(t)
    return toks, skipped


def scale(params, classes, keys, factor):
    """In place: multiply ``keys`` of ``classes`` (those present) by ``factor``."""
    for c in classes:
        cl = params["classes"].get(c)
        if cl is None:
            continue
        for k in keys:
            if k in cl and cl[k] is not None:
                cl[k] = float(cl[k]) * factor


def is_mastic(params):
    """A dem3d mastic parameter set (the virtual DSR's P.json: macroscopic Km_Pa, Cm_Pa_s … of the binder)
    rather than a resolved dem2d set (contact ``classes``)."""
    return "classes" not in params


#: the macroscopic springs and dashpots of a dem3d mastic P.json (Burgers, ``kelvin:N`` numbered, lists, the
#: parallel network ``Ge_Pa``: rheology.contact.gk_macro reads the same names)
_MACRO_SPRING = re.compile(r"^(Km_Pa|Kk_Pa|Kk\d+_Pa|K_Pa|Ge_Pa)$")
_MACRO_DASHPOT = re.compile(r"^(Cm_Pa_s|Ck_Pa_s|Ck\d+_Pa_s|C_Pa_s)$")


def scale_macro(params, springs=1.0, dashpots=1.0):
    """In place: multiply every macroscopic spring of a mastic P.json by ``springs`` and every dashpot by
    ``dashpots`` (the dem3d analogue of :func:`scale` on the mortar's Burgers K and C). Springs and dashpots by
    one factor s: G*(ω) → s·G*(ω) (a vertical shift, phase unchanged); dashpots alone by v: G*(ω) → G*(v·ω)
    (a horizontal shift of the master curve)."""
    for k in list(params):
        f = springs if _MACRO_SPRING.match(k) else dashpots if _MACRO_DASHPOT.match(k) else None
        if f is None or params[k] is None:
            continue
        v = params[k]
        params[k] = [float(x) * f for x in v] if isinstance(v, (list, tuple)) else float(v) * f


def copy_params(params):
    return copy.deepcopy(params)
