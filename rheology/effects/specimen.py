"""A vertical factor per specimen *within its condition group* (geometry, gap or trimming error,
specimen-to-specimen variation among replicates).

|G*| ← |G*| · exp(lnf_s) for specimen s. In a laboratory series each condition (RAP content, filler
ratio, ageing …) is tested on its own specimens; a free factor for every specimen would then reproduce
any vertical effect of the condition exactly, with many more parameters, and a condition effect could
never be told from specimen variation. So the factors are normalised within each *condition group*:
specimens that share the values of every condition column that is constant within each specimen
(a specimen-level condition: ``rap_pct``, ``filler_ratio``; not ``strain_pct``, which a specimen is
swept through) form a group, and the first specimen of each group is its reference (lnf = 0). The
effect explains only what varies among replicates of one condition; what differs between conditions
is left to ``stiffening:COL`` / ``shift:COL``. Without specimen-level conditions there is one group
and the first specimen of the data is the reference, as before. Absent at lnf = 0 for all.
"""
import math

import numpy as np

from ..params import Param
from . import Effect, register


def _pname(s):
    return "lnf_" + "".join(c if c.isalnum() or c in "-_." else "_" for c in str(s))


def _key(x):
    """A condition value as a hashable key: 6 significant figures, NaN (an empty cell) as None."""
    x = float(x)
    if not math.isfinite(x):
        return None
    return float(f"{x:.6g}")


def specimen_groups(sweep):
    """Condition groups of the specimens: ``(columns, {specimen: group key})``.

    ``columns`` are the condition columns that are constant within every specimen (specimen-level
    conditions) and vary across the data; a specimen's key is the tuple of its values of them. With no
    such column every specimen has the key ``()``.
    """
    spec = np.asarray(sweep.specimen, dtype=object)
    names = list(dict.fromkeys(spec))
    cols = []
    for c, v in sweep.conditions.items():
        keys = [_key(x) for x in v]
        per = {}
        ok = True
        for s, k in zip(spec, keys):
            if per.setdefault(s, k) != k:
                ok = False
                break
        if ok and len(set(per.values())) > 1:
            cols.append(c)
    first = {}
    for k, s in enumerate(spec):
        first.setdefault(s, k)
    groups = {s: tuple(_key(sweep.conditions[c][first[s]]) for c in cols) for s in names}
    return cols, groups


@register
class SpecimenEffect(Effect):
    name = "specimen"
    kind = "vertical"
    meaning = ("a vertical factor per specimen among the replicates of one condition (geometry, gap or "
               "trimming error, specimen-to-specimen variation)")
    needs = "at least two specimens of one condition (replicates, column specimen)"
    signature = "replicates of one condition agree in phase, differ in modulus"
    verdict = ("the replicates of one condition agree in phase but not in modulus: a specimen-to-specimen "
               "factor (gap, trimming, geometry or genuine specimen variation)")
    params_from_data = True  # one factor per specimen of the data
    per_specimen = True  # the per-specimen factor that condition effects are weighed against (diagnose)

    def applicable(self, sweep):
        n = len(dict.fromkeys(sweep.specimen))
        if n < 2:
            return "the data hold one specimen only; a per-specimen factor needs replicates"
        cols, groups = specimen_groups(sweep)
        if len(set(groups.values())) == n:
            return (f"every condition group ({', '.join(cols)}) holds one specimen only: a factor per specimen "
                    f"would stand in for the conditions' own effect; with no replicates of a condition "
                    f"there is no specimen-to-specimen variation to explain (use stiffening:COL / shift:COL)")
        return None

    def make_params(self, sweep, ctx):
        self.columns, self.groups = specimen_groups(sweep)
        seen = set()
        self.specimens = []  # the specimens with a free factor (not the first of their group)
        for s in dict.fromkeys(sweep.specimen):
            g = self.groups[s]
            if g in seen:
                self.specimens.append(s)
            seen.add(g)
        return [Param(_pname(s), 0.0, transform="none", null=0.0, unit="ln",
                      doc=f"ln factor of {s} against the first specimen of its condition group")
                for s in self.specimens]

    def log_factor(self, th, state):
        spec = np.asarray(state["specimen"], dtype=object)
        out = np.zeros(len(spec))
        for j, s in enumerate(self.specimens):
            out[spec == s] = th[j]
        return out
