"""The two rigid loading plates (top and bottom): constant rate or servo control on force.

Both plates move toward each other, each at half the closing speed (the specimen stays centred).
A controller's ``update(system)`` is called between chunks of steps and sets the plate velocities.
"""
from __future__ import annotations


class ConstantRate:
    """Plates close at ``speed`` m/s (simulated time)."""

    def __init__(self, speed):
        self.speed = float(speed)

    def update(self, s):
        s.set_plates(-0.5 * self.speed, 0.5 * self.speed)


class ServoForce:
    """Servo on the plate force: closing speed = gain × (target − force), limited to ``vmax``.

    ``target`` is a force (N) or a function of simulated time returning one; ``gain`` in m/(s·N).
    """

    def __init__(self, target, gain, vmax):
        self.target, self.gain, self.vmax = target, float(gain), float(vmax)

    def update(self, s):
        tgt = self.target(s.time) if callable(self.target) else float(self.target)
        v = self.gain * (tgt - s.load())
        v = max(-self.vmax, min(self.vmax, v))
        s.set_plates(-0.5 * v, 0.5 * v)
