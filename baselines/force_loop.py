"""Turning a desired actuator force into the task's action.

On ``PaperSeat`` the action is the force itself (``a = U/max_force``). On the hydraulic tasks
the chapter's laws still produce a force; an inner force-tracking loop, built on the
**nominal** valve and pressure model of eqs. (35)–(36), turns it into a spool command:

1. desired load pressure ``P* = U/A``, limited to ±95 % of the relief setting;
2. desired pressure rate ``Ṗ* = ω_p (P* − P_L)`` (first-order pressure loop, ``ω_p`` rad/s);
3. eq. (35)–(36) inverted for the spool position that produces it, with the measured stroke
   velocity ``v = ẋ_h − ẋ_s``::

       x_v* = (Ṗ* + β P_L + α A v) / (γ √(P_s − sgn(x_v*) P_L))

   (the sign of ``x_v*`` is the numerator's, since the root is positive);
4. the spool lag ``τ ẋ_v = u − x_v`` is sped up by spool-position feedback,
   ``u = x_v + τ ω_v (x_v* − x_v)``, so the spool follows ``x_v*`` at ``ω_v`` rad/s until the
   command saturates at the spool travel; action ``a = u / x_v,max``.

Only nominal values and measured signals (load pressure, spool position, seat and floor
velocity) are used.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .base import Signals

__all__ = ["ForceToAction"]


class ForceToAction:
    """Maps a desired force (N, batched) to the normalised action of the task."""

    def __init__(self, nominal: dict[str, Any], pressure_bandwidth: float = 300.0, spool_bandwidth: float = 300.0):
        if pressure_bandwidth <= 0 or spool_bandwidth <= 0:
            raise ValueError("pressure_bandwidth and spool_bandwidth must be > 0 rad/s")
        self.hydraulic = nominal["model"] == "truck"
        self.max_force = float(nominal["max_force"])
        self.omega_p = float(pressure_bandwidth)
        self.omega_v = float(spool_bandwidth)
        if self.hydraulic:
            h = nominal["hydraulic"]
            self.area = h["piston_area"]
            self.p_s = h["supply_pressure"]
            self.alpha = h["alpha"]
            self.beta = h["beta"]
            self.gamma = h["gamma"]
            self.tau = h["spool_time_constant"]
            self.xv_max = h["spool_travel"]
            self.p_max = 0.95 * h["relief_pressure"]

    def __call__(self, force: np.ndarray, sig: Signals) -> np.ndarray:
        if not self.hydraulic:
            return force / self.max_force
        p_star = np.clip(force / self.area, -self.p_max, self.p_max)
        p_l = sig.load_pressure
        v = sig.xdot_h - sig.xdot_s
        num = self.omega_p * (p_star - p_l) + self.beta * p_l + self.alpha * self.area * v
        dp = self.p_s - np.sign(num) * p_l
        xv_star = np.clip(num / (self.gamma * np.sqrt(np.maximum(dp, 1e3))), -self.xv_max, self.xv_max)
        x_v = sig.spool_position
        u = x_v + self.tau * self.omega_v * (xv_star - x_v)
        return u / self.xv_max

    def force_of(self, sig: Signals) -> np.ndarray:
        """The force the actuator produces now (N): ``A·P_L``, or 0 without hydraulics."""
        return self.area * sig.load_pressure if self.hydraulic else np.zeros_like(sig.x_h)
