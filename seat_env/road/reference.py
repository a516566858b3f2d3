"""Desired seat motions ``x_hd(t)`` for tracking (chapter section 4.2) — not excitations."""

from __future__ import annotations

import numpy as np

from .._jit import kernel
from .._numerics import sincos
from ._base import Reference, as_time, check_finite


@kernel(error_model="numpy")
def sine_reference(ti, b, w):
    """``(x_hd, ẋ_hd, ẍ_hd)`` of ``b sin(w t)`` at ``ti`` (compiled, scalar; shared with the envs)."""
    s, c = sincos(w * ti)
    return b * s, b * w * c, -b * w * w * s


@kernel(python=True, error_model="numpy")
def _sine_reference_batch(t, b, w):
    n = t.shape[0]
    x = np.empty(n)
    v = np.empty(n)
    a = np.empty(n)
    for i in range(n):
        x[i], v[i], a[i] = sine_reference(t[i], b, w)
    return x, v, a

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
        return _sine_reference_batch(as_time(t), self.amplitude, self.omega)

    def kernel_spec(self) -> tuple[float, float]:
        """``(B, ω_d)`` for compiled callers."""
        return self.amplitude, self.omega

    def episode_shift_range(self) -> tuple[float, float]:
        """``(0, 2π/|ω_d|)`` s: one period, so the drawn phase ``ω_d τ`` is uniform on ``[0, 2π)``
        (``(0, 0)`` for ``ω_d = 0``)."""
        return 0.0, (2.0 * np.pi / abs(self.omega) if self.omega != 0.0 else 0.0)

    def __repr__(self) -> str:
        return f"SineReference(amplitude={self.amplitude!r}, omega={self.omega!r})"


class ZeroReference(Reference):
    """``x_hd ≡ 0``: pure vibration isolation (hold the seat at its static position)."""

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Three zero arrays of shape (N,) [m, m/s, m/s²]."""
        z = np.zeros(as_time(t).shape)
        return z, z.copy(), z.copy()

    def kernel_spec(self) -> tuple[float, float]:
        """``(0, 0)``: a zero-amplitude sine."""
        return 0.0, 0.0

    def __repr__(self) -> str:
        return "ZeroReference()"
