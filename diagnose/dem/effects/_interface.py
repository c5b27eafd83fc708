"""Shared by ``interface:rap`` and ``interface:aggregate``: a strength factor on the bonds between one phase
and the mortar."""
from __future__ import annotations

import math

from . import STRENGTHS, Effect, Param, scale


class Interface(Effect):
    CLASS = ""
    PHASE = 0
    PHASE_NAME = ""
    # the refit's start scan on both sides of the null, in difference steps (−0.3 ln each: 1.82, 1.35 | 0.74,
    # 0.55, 0.41): a stronger interface acts until the mortar limits the crack, so its optimum may lie beyond
    # one step to the strong side (planted × 2 in the hidden-effect matrix)
    acts_on = "the bonds between a phase and the mortar"
    scan_steps = (-2.0, -1.0, 1.0, 2.0, 3.0)

    def needs(self, dataset):
        if not dataset.has_phase(self.PHASE):
            return f"no {self.PHASE_NAME} disks (phase {self.PHASE}) in any specimen"
        return None

    def apply(self, params, values, conditions):
        f = math.exp(values[self.PARAMS[0].name])
        scale(params, (self.CLASS,), STRENGTHS, f)
        return params


def strength_param(name):
    # the difference step weakens the interface: a weaker interface always acts (it becomes the limiting bond),
    # a stronger one stops acting once another class limits — a kink a step to the strong side would not see
    return (Param(name, 0.0, math.log(1e-2), math.log(1e2), -0.3),)
