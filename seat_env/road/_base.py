"""Shared base classes and argument checks for the excitation library.

Nothing here imports from other parts of :mod:`seat_env` (the excitation library is
self-contained: numpy/scipy, and the shared helpers ``seat_env._numerics`` and ``seat_env._checks``).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .._checks import check_finite

__all__ = ["Excitation", "Reference"]


# --------------------------------------------------------------------------- checks
def check_positive(name: str, value: Any) -> float:
    """Return ``value`` as a float; raise ``ValueError`` naming ``name`` unless finite and > 0."""
    v = check_finite(name, value)
    if v <= 0.0:
        raise ValueError(f"{name} must be > 0, got {value!r}")
    return v


def check_nonnegative(name: str, value: Any) -> float:
    """Return ``value`` as a float; raise ``ValueError`` naming ``name`` unless finite and >= 0."""
    v = check_finite(name, value)
    if v < 0.0:
        raise ValueError(f"{name} must be >= 0, got {value!r}")
    return v


def check_n_envs(value: Any) -> int:
    """Validate the number of parallel environments (an int >= 1)."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise ValueError(f"n_envs must be an integer >= 1, got {value!r}")
    return int(value)


def as_time(t: Any, *, checked: bool = True) -> np.ndarray:
    """Return ``t`` as a 1-D float64 array (a scalar becomes shape (1,)); raise on bad shape/values.

    ``checked=False`` leaves the finiteness check to the caller's compiled code, which tests
    each time as it reads it (the excitations' per-period :meth:`Excitation.sample_into`), so
    the environments' own time arrays are not scanned twice every control period.
    """
    if type(t) is np.ndarray and t.ndim == 1 and t.dtype == np.float64:
        arr = t  # the environments' own time arrays: no conversion
    else:
        arr = np.atleast_1d(np.asarray(t, dtype=np.float64))
        if arr.ndim != 1:
            raise ValueError(f"t must have shape (N,), got shape {arr.shape}")
    if checked and not np.isfinite(arr).all():
        raise ValueError("t must be finite")
    return arr


# ---------------------------------------------------------------------- base classes
class Excitation:
    """Base class of every excitation (batched-first interface).

    Attributes
    ----------
    n_tracks : int
        1 for a prescribed sprung-mass (cab-floor) displacement (seat-only model); 2 for road
        displacements under the left and right tires (truck model), row 0 = left, row 1 = right.
    n_envs : int
        Number of parallel environments, fixed at construction.

    Methods
    -------
    sample(t) -> (z, z_dot)
        ``t`` has shape (N,) [s]; ``z`` [m] and ``z_dot`` [m/s] have shape (n_tracks, N), float64.
        ``z_dot`` is the exact derivative of ``z`` (the integrator interpolates between control
        steps with cubic Hermite polynomials built from these knot values).
    frequency_hz(t) -> ndarray (N,)
        Instantaneous excitation frequency [Hz] where a sweep drives it, NaN otherwise.
    resample(index, rng) -> None
        Draw a new random realisation for environment ``index``; deterministic excitations do
        nothing.
    """

    n_tracks: int = 1

    def __init__(self, n_envs: int = 1) -> None:
        self.n_envs = check_n_envs(n_envs)

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:  # pragma: no cover
        raise NotImplementedError

    def sample_into(self, t: np.ndarray, out: np.ndarray) -> None:
        """:meth:`sample` written into ``out`` (2·n_tracks, N): rows ``z`` then ``ż``.

        The environments call this every control period; excitations override it where a
        compiled path avoids the intermediate arrays.
        """
        z, z_dot = self.sample(t)
        m = z.shape[0]
        out[:m] = z
        out[m:] = z_dot

    def frequency_hz(self, t: np.ndarray) -> np.ndarray:
        """No sweep drives this excitation: NaN for every time."""
        return np.full(as_time(t).shape, np.nan)

    def kernel_spec(self):
        """``None``: the environments sample this excitation through :meth:`sample`.

        Excitations the environments' fused compiled step evaluates itself (the sweeps)
        return ``(kind, amplitude, offsets)`` instead.
        """
        return None

    def episode_shift_range(self) -> tuple[float, float]:
        """``(lo, hi)`` s: the range of the time shift ``τ`` an episode draws under
        ``random_phase=True`` (the excitation is then evaluated at ``t + τ``, ``τ ~ U[lo, hi)``).

        ``(0, 0)`` here: an excitation that draws its own signal per episode (:meth:`resample`)
        needs no shift; the sweeps and the bump override it (docs/excitation.md, "Episode draws").
        """
        return 0.0, 0.0

    def resample(self, index: int, rng: np.random.Generator) -> None:
        """Deterministic excitation: nothing to draw (``index`` is still range-checked)."""
        self._check_index(index)

    def _check_index(self, index: int) -> int:
        if isinstance(index, bool) or not isinstance(index, (int, np.integer)):
            raise ValueError(f"index must be an integer, got {index!r}")
        if not 0 <= index < self.n_envs:
            raise ValueError(f"index must be in [0, {self.n_envs}), got {index}")
        return int(index)

    def __repr__(self) -> str:
        return f"{type(self).__name__}(n_tracks={self.n_tracks}, n_envs={self.n_envs})"


class Reference:
    """Base class of desired seat motions ``x_hd(t)`` (not an excitation).

    ``sample(t)`` with ``t`` of shape (N,) [s] returns ``(x_hd, xdot_hd, xddot_hd)``, each of shape
    (N,), float64, in m, m/s and m/s².
    """

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # pragma: no cover
        raise NotImplementedError

    def kernel_spec(self) -> tuple[float, float]:  # pragma: no cover
        """``(B, ω_d)`` of ``x_hd = B sin(ω_d t)`` for compiled callers (every reference has one)."""
        raise NotImplementedError

    def episode_shift_range(self) -> tuple[float, float]:
        """``(lo, hi)`` s: the range of the time shift ``τ`` an episode draws under
        ``random_phase=True`` (the reference is then ``x_hd(t + τ)``); ``(0, 0)`` unless overridden."""
        return 0.0, 0.0
