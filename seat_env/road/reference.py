"""Desired seat motions ``x_hd(t)`` for tracking (chapter section 4.2) — not excitations."""

from __future__ import annotations

import numpy as np

from ._base import Reference, as_time, check_finite

__all__ = ["SineReference", "ZeroReference"]


class SineReference(Reference):
    """``x_hd = B sin(ω_d t)`` (chapter section 4.2).

    Parameters
    ----------
    amplitude : float
        ``B`` [m]; default 0.05 m (chapter section 4.2).
    omega : float
        ``ω_d`` [rad/s]; default ``2π·0.5 = π`` rad/s, the chapter's 0.5 Hz "comfortable" seat
        motion.
    """

    def __init__(self, amplitude: float = 0.05, omega: float = np.pi) -> None:
        self.amplitude = check_finite("amplitude", amplitude)
        self.omega = check_finite("omega", omega)

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(x_hd, ẋ_hd, ẍ_hd)`` [m, m/s, m/s²], each of shape (N,)."""
        t = as_time(t)
        s, c = np.sin(self.omega * t), np.cos(self.omega * t)
        b, w = self.amplitude, self.omega
        return b * s, b * w * c, -b * w * w * s

    def __repr__(self) -> str:
        return f"SineReference(amplitude={self.amplitude!r}, omega={self.omega!r})"


class ZeroReference(Reference):
    """``x_hd ≡ 0``: pure vibration isolation (hold the seat at its static position)."""

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Three zero arrays of shape (N,) [m, m/s, m/s²]."""
        z = np.zeros(as_time(t).shape)
        return z, z.copy(), z.copy()

    def __repr__(self) -> str:
        return "ZeroReference()"
