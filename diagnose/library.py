"""The candidate effects diagnose can add: rheology's effect library, read through its metadata.

The effects themselves (their closed forms, parameters with nulls, meaning, needs, signature, verdict
sentence, whether they may repeat, which tokens they duplicate) are rheology's modules in
``rheology/effects/``; this module names none of them. It only

* lists them (:func:`effects`) and makes one from a token (:func:`instance`),
* turns them into *candidates* for a given model and dataset (:func:`candidates`): a condition effect
  (``takes_column``) attaches to every numeric condition column that varies; an effect that does not
  apply (``applicable(sweep)`` gives a reason) is listed as skipped with that reason,
* finds the :class:`rheology.params.Param` objects of a parsed model (for the score test's nulls).
"""
from __future__ import annotations

import numpy as np

from asphalt_dem.errors import InputError


def effects():
    """{name: effect class} of rheology's effect library (its registry)."""
    import rheology.effects as E

    return {n: E.get(n) for n in E.known()}


def _instance(effect, arg=None):
    if isinstance(effect, type):
        try:
            return effect(arg)
        except Exception:  # noqa: BLE001 - metadata only
            return effect
    return effect


def instance(token):
    """The effect object of a token (``kelvin``, ``stiffening:rap_pct``), or None for an unknown name."""
    name, _, arg = token.partition(":")
    cls = effects().get(name)
    return None if cls is None else _instance(cls, arg or None)


def meta(effect, key, default=None, arg=None):
    effect = _instance(effect, arg)
    v = getattr(effect, key, None)
    if isinstance(v, property):
        v = None
    return v if v is not None else default


def duplicated():
    """{token: effect name}: condition-effect tokens that are exactly a named library effect (each effect's
    ``duplicates``), so only the named one is offered."""
    return {tok: name for name, e in effects().items() for tok in getattr(e, "duplicates", ())}


def specimen_effect():
    """Name of the library's per-specimen factor (the rival of condition effects), or None."""
    return next((n for n, e in sorted(effects().items()) if getattr(e, "per_specimen", False)), None)


def describe():
    """One record per library effect: name, kind, meaning, needs, signature, takes_column, params."""
    out = []
    for name, e in sorted(effects().items()):
        out.append({"name": name, "kind": meta(e, "kind", ""), "meaning": meta(e, "meaning", ""),
                    "needs": meta(e, "needs", ""), "signature": meta(e, "signature", ""),
                    "takes_column": bool(meta(e, "takes_column", False))})
    return out


def model_effects(model_string):
    """Effect tokens of a model string (the part after the base), e.g. ['tts', 'stiffening:rap_pct']."""
    return [t.strip() for t in model_string.split("+")[1:] if t.strip()]


def effect_name(token):
    return token.split(":", 1)[0]


def _applicable(effect, sweep, column=None):
    e = _instance(effect, column)
    f = getattr(e, "applicable", None)
    if f is None:
        return None
    return f(sweep)


def candidates(model_string, sweep, exclude=()):
    """Candidate effect tokens for ``model_string`` on ``sweep``.

    Returns ``(tokens, skipped)``: tokens such as ``network`` or ``shift:rap_pct``; skipped is a list
    of ``{"effect", "reason"}`` for effects that do not apply to these data.
    """
    from rheology.effects import KIND_NOUN

    present = model_effects(model_string)
    have = set(present)
    varying = sweep.varying_conditions()
    dup = duplicated()
    lib = effects()
    toks, skipped = [], []
    for name, e in sorted(lib.items()):
        if name in exclude:
            continue
        if meta(e, "takes_column", False):
            if not varying:
                skipped.append({"effect": f"{name}:COL", "reason": "no numeric condition column varies"})
            for col in varying:
                tok = f"{name}:{col}"
                if tok in have:
                    continue
                if tok in dup:
                    noun = KIND_NOUN.get(meta(lib[dup[tok]], "kind", ""), "effect")
                    skipped.append({"effect": tok, "reason": f"the same {noun} as '{dup[tok]}', "
                                                             "which is offered instead"})
                    continue
                why = _applicable(e, sweep, col)
                if why:
                    skipped.append({"effect": tok, "reason": str(why)})
                else:
                    toks.append(tok)
            continue
        if name in have and not meta(e, "repeatable", False):
            continue
        why = _applicable(e, sweep)
        if why:
            skipped.append({"effect": name, "reason": str(why)})
        else:
            toks.append(name)
    return toks, skipped


def check_effect_columns(model_string, sweep, path=None):
    """InputError if an effect of the model names a condition column missing from / constant in the data."""
    lib = effects()
    for tok in model_effects(model_string):
        if ":" not in tok:
            continue
        name, col = tok.split(":", 1)
        if not meta(lib.get(name), "takes_column", False):  # an option (tts:arrhenius), not a column
            continue
        if col not in sweep.conditions:
            have = ", ".join(sweep.conditions) or "none"
            raise InputError(f"effect '{tok}' needs condition column '{col}', which the data do not have "
                             f"(condition columns: {have})", path=path, field="--model",
                             fix=f"add a numeric column {col} to the CSV, or drop '{tok}' from the model")
        v = sweep.conditions[col]
        f = v[np.isfinite(v)]
        if f.size == 0 or np.ptp(f) == 0:
            raise InputError(f"effect '{tok}' needs column '{col}' to vary, but it is "
                             f"{'empty' if f.size == 0 else f'constant ({f[0]:g})'}: the data cannot "
                             f"tell how the material changes with {col}", path=path, field="--model",
                             fix=f"give measurements at several {col} values, or drop '{tok}'")


def param_objects(model):
    """The :class:`~rheology.params.Param` list of a parsed model, in ``param_names`` order (or None)."""
    for attr in ("params", "paramset", "param_set", "pset", "parameters"):
        ps = getattr(model, attr, None)
        if ps is None:
            continue
        if callable(ps) and not hasattr(ps, "params"):
            try:
                ps = ps()
            except TypeError:
                continue
        lst = getattr(ps, "params", ps)
        try:
            lst = list(lst)
        except TypeError:
            continue
        if lst and hasattr(lst[0], "null") and hasattr(lst[0], "name"):
            by = {p.name: p for p in lst}
            if all(n in by for n in model.param_names):
                return [by[n] for n in model.param_names]
    return None
