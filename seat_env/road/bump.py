"""A single discrete road event: a half-cosine bump or pothole."""

from __future__ import annotations

import math

import numpy as np

from .._jit import kernel
from ._base import Excitation, as_time, check_finite, check_nonnegative, check_positive

__all__ = ["Bump"]

_TRACKS = ("both", "left", "right")
#: How late (s) a ``random_phase`` episode's bump may arrive after ``t_start``.
ARRIVAL_SPREAD_S = 0.5


@kernel(python=True, nrt=False)  # allocates nothing: its arrays need no NRT records (seat_env._jit.kernel)
def _bump_knots(t, height, length, speed, t_start, mask_left, mask_right, out):
    """Rows ``(z_L, z_R, ż_L, ż_R)`` of ``out`` at times ``t`` (N,) (see :class:`Bump`).

    Returns False (and writes nothing) if some ``t`` is not finite.
    """
    for j in range(t.shape[0]):
        if not math.isfinite(t[j]):
            return False
    k = 2.0 * np.pi / length
    half = 0.5 * height
    for j in range(t.shape[0]):
        s = speed * (t[j] - t_start)
        on = s >= 0.0 and s <= length
        z = half * (1.0 - math.cos(k * s)) if on else 0.0
        z_dot = half * k * speed * math.sin(k * s) if on else 0.0
        out[0, j] = mask_left * z
        out[1, j] = mask_right * z
        out[2, j] = mask_left * z_dot
        out[3, j] = mask_right * z_dot
    return True


class Bump(Excitation):
    """A (1 − cos) bump (``height > 0``) or pothole (``height < 0``) under the tires, ``n_tracks = 2``.

    With ``s = speed·(t − t_start)`` the distance travelled onto the bump [m],

        ``z(s) = (h/2)(1 − cos(2π s / L))`` for ``0 ≤ s ≤ L``, else 0,
        ``ż = speed · (h/2)(2π/L) sin(2π s / L)``,

    the usual "(1 − cos)" single-event profile of ride and shock studies. It is C¹ (zero slope at
    both ends) and analytic, so ``ż`` is exact.

    Parameters
    ----------
    height : float
        Peak height ``h`` [m]; negative for a pothole; default 0.05 m.
    length : float
        Length ``L`` of the event along the road [m] (> 0); default 0.5 m.
    speed : float
        Vehicle speed [m/s] (> 0); default 10 m/s (so the event lasts 0.05 s, a ~20 Hz pulse).
    t_start : float
        Time the tires reach the start of the bump [s] (≥ 0); default 1 s (after the initial
        transient). The front axle only — the 5-DOF model has one axle.
    tracks : {"both", "left", "right"}
        Which tires see the event; "left" (or "right") excites roll.
    n_envs : int
    """

    n_tracks = 2

    def __init__(self, height: float = 0.05, length: float = 0.5, speed: float = 10.0,
                 t_start: float = 1.0, tracks: str = "both", n_envs: int = 1) -> None:
        super().__init__(n_envs)
        self.height = check_finite("height", height)
        self.length = check_positive("length", length)
        self.speed = check_positive("speed", speed)
        self.t_start = check_nonnegative("t_start", t_start)
        if tracks not in _TRACKS:
            raise ValueError(f"tracks must be one of {_TRACKS}, got {tracks!r}")
        self.tracks = tracks
        self._mask = (float(tracks in ("both", "left")), float(tracks in ("both", "right")))  # left, right

    def episode_shift_range(self) -> tuple[float, float]:
        """``(−ARRIVAL_SPREAD_S, 0)`` = (−0.5, 0] s: the bump arrives 0–0.5 s after ``t_start``,
        a spread of several of the body's 1–2 Hz periods that keeps its response inside the
        episode (the default 5 s task: arrival by 1.5 s, ≥ 3.5 s to settle)."""
        return -ARRIVAL_SPREAD_S, 0.0

    @property
    def duration(self) -> float:
        """Time spent on the event, ``L / speed`` [s]."""
        return self.length / self.speed

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(z, ż)`` of shape (2, N) [m, m/s]: row 0 left, row 1 right."""
        t = as_time(t)
        out = np.empty((4, t.shape[0]))
        self._knots(t, out)
        return out[:2], out[2:]

    def sample_into(self, t: np.ndarray, out: np.ndarray) -> None:
        """:meth:`sample` written into the rows ``(z_L, z_R, ż_L, ż_R)`` of ``out`` (4, N)."""
        self._knots(as_time(t, checked=False), out)  # _bump_knots refuses a non-finite time

    def _knots(self, t: np.ndarray, out: np.ndarray) -> None:
        if not _bump_knots(t, self.height, self.length, self.speed, self.t_start,
                           self._mask[0], self._mask[1], out):
            as_time(t)  # raises: a time is not finite

    def __repr__(self) -> str:
        return (f"Bump(height={self.height!r}, length={self.length!r}, speed={self.speed!r}, "
                f"t_start={self.t_start!r}, tracks={self.tracks!r}, n_envs={self.n_envs})")
