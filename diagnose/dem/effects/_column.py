"""Shared by the condition effects ``mortar:COL`` and ``strength:COL``: parameters per unit of a condition
column, x = COL − mean(COL), with bounds and difference steps scaled by the column's span."""
from __future__ import annotations

from . import Effect, Param


class ColumnEffect(Effect):
    takes_column = True

    def __init__(self, column=None, dataset=None):
        super().__init__(column, dataset)
        # steps and bounds per unit of COL: a step moves the extreme specimen's factor by ~15 %
        self.span = 1.0
        if column is not None and dataset is not None:
            v = dataset.condition_values(column)
            v = v[v == v]
            if len(v):
                self.span = max(float(max(abs(v - self.ref))), 1e-12)

    @property
    def params(self):
        return [Param(p.name.replace("COL", self.column or "COL"), 0.0, -3.0 / self.span, 3.0 / self.span,
                      0.15 / self.span, False, f"1/{self.column}",
                      None if p.screen_step is None else p.screen_step / self.span) for p in self.PARAMS]
