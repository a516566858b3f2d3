"""Context baselines: passive, locked actuator, and a skyhook/PD tracking controller."""

from __future__ import annotations

import math

import numpy as np

from .base import BaselinePolicy
from .force_loop import ForceToAction
from .smc import SeatModelEstimate

__all__ = ["Passive", "Locked", "SkyhookPD"]


class Passive(BaselinePolicy):
    """Zero desired actuator force: the seat suspension acts alone.

    On ``PaperSeat`` that is a zero action. On the hydraulic tasks the inner force loop holds
    the load pressure at zero (the actuator follows the stroke without pushing), the behaviour
    of a passive seat; a zero *spool* command instead locks the cylinder (see :class:`Locked`).
    """

    name = "passive"

    def _setup(self, nominal):
        self.to_action = ForceToAction(nominal)

    def _action(self, sig):
        return self.to_action(np.zeros_like(sig.x_h), sig)


class Locked(BaselinePolicy):
    """Zero action: on the hydraulic tasks the spool stays centred and the oil column locks the seat."""

    name = "locked"

    def _action(self, sig):
        return np.zeros_like(sig.x_h)


class SkyhookPD(BaselinePolicy):
    """Skyhook damping on the absolute seat velocity error plus a PD spring to the reference.

    ``U = F_h,nom(d, ḋ) + m_hes [ẍ_d − 2ζω(ẋ_h − ẋ_d) − ω²(x_h − x_d)]`` — the nominal seat
    suspension force is fed forward, the closed loop is a second-order system of natural
    frequency ``ω = 2π f_n`` (default 2 Hz) and damping ``ζ`` (default 1); with ``x_d = 0`` it is
    the classical skyhook seat with a weak position spring.
    """

    name = "skyhook"

    def __init__(self, natural_frequency_hz: float = 2.0, damping_ratio: float = 1.0):
        super().__init__()
        if not (natural_frequency_hz > 0 and damping_ratio > 0):
            raise ValueError("natural_frequency_hz and damping_ratio must be > 0")
        self.omega = 2 * math.pi * natural_frequency_hz
        self.zeta = damping_ratio

    def _setup(self, nominal):
        self.est = SeatModelEstimate(nominal)
        self.to_action = ForceToAction(nominal)

    def _action(self, sig):
        x, xd = sig.x_h, sig.xdot_h
        d, d_dot = self.est.deflection(x, xd, sig)
        accel = sig.xddot_hd - 2 * self.zeta * self.omega * (xd - sig.xdot_hd) - self.omega**2 * (x - sig.x_hd)
        force = self.est.seat_force(d, d_dot) + self.est.m_es * accel
        return self.to_action(force, sig)
