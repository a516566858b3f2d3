"""Pieces shared by the models: the chapter's nonlinear force law and the input interpolation."""

from __future__ import annotations

import math

import numpy as np

from .._jit import kernel
from .._numerics import fma

__all__ = ["nonlinear_force", "hermite_weights", "stage_hermite_table", "literal_sweep_args"]

_NO_TIMES = np.zeros(0)


@kernel()
def nonlinear_force(k1: float, k2: float, c1: float, c2: float, d: float, d_dot: float) -> float:
    """The chapter's spring–damper law (section 4.1, "Nonlinear force equations").

    ``F = k1 d + k2 d³ + c1 ḋ + c2 ḋ² sgn(ḋ)`` (N) for deflection ``d`` (m, extension
    positive) and deflection rate ``ḋ`` (m/s). ``ḋ² sgn ḋ`` is written ``ḋ|ḋ|``; the sums are
    fused multiply-adds (:func:`seat_env._numerics.fma`).
    """
    return fma(k1, d, fma(k2 * d * d, d, fma(c1, d_dot, c2 * d_dot * abs(d_dot))))


def hermite_weights(s: float, dt: float) -> np.ndarray:
    """Cubic Hermite weights at fraction ``s`` of a control period ``dt``.

    Returns a (2, 4) array: row 0 gives the value, row 1 the rate, as weights on the knots
    ``(z0, ż0, z1, ż1)``. Inputs between control steps (road under the tires, the prescribed
    floor motion) are interpolated with these, so the interpolant and its derivative agree with
    the excitation's exact values and rates at both ends of every period.
    """
    h00 = 2 * s**3 - 3 * s**2 + 1
    h10 = s**3 - 2 * s**2 + s
    h01 = -2 * s**3 + 3 * s**2
    h11 = s**3 - s**2
    d00 = (6 * s**2 - 6 * s) / dt
    d10 = 3 * s**2 - 4 * s + 1
    d01 = (-6 * s**2 + 6 * s) / dt
    d11 = 3 * s**2 - 2 * s
    return np.array([[h00, h10 * dt, h01, h11 * dt], [d00, d10, d01, d11]], dtype=np.float64)


def stage_hermite_table(n_sub: int, dt: float) -> np.ndarray:
    """Hermite weights at every RK4 stage time of every substep: shape (n_sub, 3, 2, 4).

    Stage times within substep ``j`` are ``(j + c)/n_sub`` of the period for RK4's nodes
    ``c = 0, 1/2, 1`` (index 0, 1, 2).
    """
    table = np.empty((n_sub, 3, 2, 4), dtype=np.float64)
    for j in range(n_sub):
        for m, c in enumerate((0.0, 0.5, 1.0)):
            table[j, m] = hermite_weights((j + c) / n_sub, dt)
    return table


def literal_sweep_args(literal_sweep, n: int) -> tuple[float, np.ndarray]:
    """``(A, t0)`` of a step's ``literal_sweep=(A, ..., t0)`` argument; ``(0.0, [])`` for None.

    The kernels read ``A > 0`` as "the input is the literal sweep, evaluated exactly".
    """
    if literal_sweep is None:
        return 0.0, _NO_TIMES
    amp = float(literal_sweep[0])
    t0 = np.ascontiguousarray(literal_sweep[-1], dtype=np.float64)
    if not (amp > 0.0 and math.isfinite(amp)):
        raise ValueError(f"literal_sweep amplitude must be a finite number > 0 m, got {amp!r}")
    if t0.shape != (n,):
        raise ValueError(f"literal_sweep t0 must have shape ({n},), got {t0.shape}")
    return amp, t0
