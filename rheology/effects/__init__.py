"""Composable physical effects, one module each, registered by name (``tts``, ``kelvin`` …).

An effect declares ``name``, ``takes_column`` (``stiffening:COL``), ``kind`` — ``"time"`` (adds to
log10 of the reduced frequency), ``"series"`` (adds a compliance), ``"parallel"`` (adds a modulus) or
``"vertical"`` (multiplies the modulus) — ``meaning`` (one sentence), ``needs`` (the data it needs),
``signature`` (the residual pattern it explains), ``verdict`` (its sentence in a diagnosis, ``{col}``
for the condition column), ``applicable(sweep) -> None | reason`` and, after ``bind(sweep, ctx)``, its
``params`` (each with unit, bounds, transform, init and ``null``: the value at which the effect is absent).

Facts other packages ask instead of naming effects (class attributes; defaults in :class:`Effect`):
``repeatable`` (one more of it is one more element, so diagnose may add it again), ``duplicates``
(tokens such as ``stiffening:strain_pct`` that are exactly this effect: only this one is offered),
``params_from_data`` (its parameters depend on the data: bind to a sweep before naming them),
``temperature_shift`` (it is the log10 a_T(T) of the master curve; the fit starts it from model-free
shifts), ``column`` (the condition column it reads, or None) and ``acts_in_frequency`` (its effect is
confined to a range of reduced frequency, so a diagnosis says where), ``per_specimen`` (a free factor
per specimen: the rival a condition effect is weighed against).

Evaluation hooks, each vectorised over the points of a *state* (dict with ``temperature_C``,
``specimen``, ``conditions``):
``log_shift(th, state)`` (time), ``compliance_s(s, th, state)`` (series),
``modulus_s(s, th, state)`` (parallel), ``log_factor(th, state)`` (vertical, natural log).

A new effect is one new module here (a registered :class:`Effect` subclass with its closed form and
these attributes), listed in ``_MODULES``; nothing outside this folder names it.
"""
from __future__ import annotations

import numpy as np

from asphalt_dem.errors import InputError
from asphalt_dem.registry import lazy_registry

EFFECTS = {}
_MODULES = ("tts", "kelvin", "springpot", "network", "stiffening", "shift", "specimen", "nonlinear")
KIND_ORDER = {"time": 0, "series": 1, "parallel": 2, "vertical": 3}
#: what an effect of each kind adds, in words (for messages)
KIND_NOUN = {"time": "time shift", "series": "series element", "parallel": "parallel element",
             "vertical": "vertical factor"}


register, _load, known, get = lazy_registry(__name__, _MODULES, EFFECTS)


class Effect:
    name = ""
    takes_column = False
    takes_arg = False  # an option that is not a column (tts:arrhenius)
    kind = ""
    meaning = ""
    needs = ""
    signature = ""
    #: its sentence in a diagnosis's verdict; ``{col}`` stands for the condition column (``takes_column``)
    verdict = ""
    #: one more of it is one more element (a wider spectrum): a model may hold it again and diagnose offers it
    repeatable = False
    #: effect tokens (``name:COL``) that are exactly this effect; diagnose offers this one instead of them
    duplicates = ()
    #: its parameters (names, reference values) depend on the data: bind the model to a sweep first
    params_from_data = False
    #: it is the temperature shift log10 a_T(T) of the master curve (started from model-free shifts)
    temperature_shift = False
    #: its change to the model is confined to a range of reduced frequency (a diagnosis says where)
    acts_in_frequency = False
    #: it is a free factor per specimen, the rival every condition effect is weighed against (diagnose)
    per_specimen = False

    def __init__(self, arg=None, index=1):
        self.arg = arg
        self.index = index  # 1 for the first effect of this name in a model string, 2 for the next …
        self.params = []
        self.bound = False

    @property
    def string(self):
        return f"{self.name}:{self.arg}" if self.arg not in (None, "") else self.name

    @property
    def column(self):
        """The condition column this effect reads (its argument for ``takes_column`` effects), or None."""
        return self.arg if self.takes_column else None

    def verdict_text(self):
        """Its sentence in a verdict: ``verdict`` with the column filled in (else signature, else meaning)."""
        text = self.verdict or self.signature or self.meaning
        return text.format(col=self.arg) if self.takes_column else text

    @property
    def suffix(self):
        return "" if self.index == 1 else str(self.index)

    def applicable(self, sweep):
        """None if the effect can be fitted to ``sweep``, else the reason it cannot."""
        return None

    def bind(self, sweep, ctx):
        """Set the data-dependent parts (reference values, parameter names) from ``sweep``."""
        reason = self.applicable(sweep)
        if reason:
            raise InputError(f"effect '{self.string}' cannot be fitted: {reason}",
                             path=_files(sweep), field="--model", fix=self.needs)
        self.params = self.make_params(sweep, ctx)
        self.bound = True

    def make_params(self, sweep, ctx):
        return []

    def guess(self, w, G, ctx):
        """Initial natural values (dict) from the data on the (initially) reduced frequency axis."""
        return {}

    def describe(self):
        return {"name": self.name, "kind": self.kind, "meaning": self.meaning, "needs": self.needs,
                "signature": self.signature,
                "params": [{"name": p.name, "unit": p.unit, "init": p.init, "lo": p.lo, "hi": p.hi,
                            "transform": p.transform, "null": p.null} for p in self.params]}


class ColumnEffect(Effect):
    """An effect of a condition column COL (``name:COL``): it acts through COL − COL_ref, COL_ref = the
    smallest COL in the data (the base parameters describe that material). Subclasses give ``column_param()``
    (their one parameter) and use :meth:`offset` in their hook."""

    takes_column = True
    params_from_data = True  # the reference value of COL
    example = "COL"  # a typical column, for the message when COL is missing

    @property
    def needs(self):
        return f"a numeric condition column '{self.arg or 'COL'}' that varies across the data"

    def applicable(self, sweep):
        if not self.arg:
            return f"{self.name} needs a column: write {self.name}:COL (e.g. {self.name}:{self.example})"
        return check_column(sweep, self.arg, self.string)

    def make_params(self, sweep, ctx):
        self.ref = float(np.min(sweep.conditions[self.arg]))
        return [self.column_param()]

    def column_param(self):
        raise NotImplementedError

    def offset(self, state):
        """COL − COL_ref at the points of ``state``."""
        return column_values(state, self.arg, self.string) - self.ref


def _files(sweep):
    if sweep is None or not getattr(sweep, "source", None):
        return None
    files = dict.fromkeys(s.rsplit(":", 1)[0] for s in sweep.source)
    return ", ".join(files)


def column_values(sweep_or_state, col, effect):
    """The condition column ``col`` of a sweep or state; clear error when missing or empty."""
    conds = sweep_or_state["conditions"] if isinstance(sweep_or_state, dict) else sweep_or_state.conditions
    if col not in conds:
        raise InputError(f"effect '{effect}' needs condition column '{col}', which the data lack",
                         path=None if isinstance(sweep_or_state, dict) else _files(sweep_or_state),
                         field=f"column {col}", fix=f"add a numeric column {col} or drop '{effect}'")
    return np.asarray(conds[col], float)


def check_column(sweep, col, effect):
    """Reason the column cannot drive an effect (missing, empty cells, constant), else None."""
    if col not in sweep.conditions:
        have = ", ".join(sweep.conditions) or "none"
        return f"condition column '{col}' is missing (condition columns present: {have})"
    v = sweep.conditions[col]
    bad = np.flatnonzero(~np.isfinite(v))
    if bad.size:
        where = sweep.source[bad[0]] if sweep.source else f"point {bad[0]}"
        return f"column '{col}' has empty cells (first at {where})"
    if np.ptp(v) == 0:
        return f"column '{col}' is constant ({v[0]:g}) in the data, so its effect cannot be identified"
    return None
