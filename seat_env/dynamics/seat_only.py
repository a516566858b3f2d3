"""Seat-only model of chapter section 4.3: the chapter's own simulation plant.

The driver-plus-seat mass ``m_h`` rides on the seat spring over a prescribed cab-floor
(sprung-mass) motion ``x_s(t)`` and is pushed by an ideal force actuator ``U`` (N).
State rows of the ``(2, N)`` array: ``x_h`` (m), ``ẋ_h`` (m/s), about static equilibrium.

* ``linear`` (default, the section's state-space form with the errata's correction that the
  plant is driven by ``x_s(t)``, not a constant ``x_es``)::

      ẋ(1) = x(2),   ẋ(2) = −(k_h1/m_h)(x(1) − x_s(t)) + U/m_h

* ``nonlinear``: the full seat law of eq. (34),
  ``m_h ẍ_h = −F_h(d_h, ḋ_h) + U`` with ``d_h = x_h − x_s`` and
  ``F_h = k_h1 d + k_h2 d³ + C_h1 ḋ + C_h2 ḋ|ḋ|``.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from .._jit import serial_and_parallel
from .common import nonlinear_force, stage_hermite_table

__all__ = ["SEAT_ONLY_STATE_NAMES", "seat_only_rhs", "seat_only_step"]

SEAT_ONLY_STATE_NAMES = ("x_h", "xdot_h")
N_SEAT_OUT = 1  # seat acceleration at the end of the step


@njit(inline="always", cache=True)
def _accel(p, i, x, v, xs, vs, force, nonlinear):
    d = x - xs
    if nonlinear:
        fh = nonlinear_force(p[1, i], p[2, i], p[3, i], p[4, i], d, v - vs)
    else:
        fh = p[1, i] * d
    return (force - fh) / p[0, i]


@njit(cache=True)
def seat_only_rhs(state, params, x_s, xdot_s, force, nonlinear):
    """Pure right-hand side over a batch: ``dstate/dt`` (2, N).

    ``params`` (5, N) packed by :func:`seat_env.params.pack_seat_only`
    (``m_h, k_h1, k_h2, C_h1, C_h2``); ``x_s``, ``xdot_s`` (N,) floor motion (m, m/s);
    ``force`` (N,) actuator force (N); ``nonlinear`` selects eq. (34) over the linear spring.
    """
    n = state.shape[1]
    out = np.empty((2, n))
    for i in range(n):
        out[0, i] = state[1, i]
        out[1, i] = _accel(params, i, state[0, i], state[1, i], x_s[i], xdot_s[i], force[i], nonlinear)
    return out


@njit(cache=True, error_model="numpy")
def _seat_block(state, params, knots0, knots1, force, h, n_sub, herm, nonlinear, lo, hi, out):
    """Advance envs ``lo .. hi`` by ``n_sub`` RK4 substeps of ``h`` seconds (force held)."""
    for i in range(lo, hi):
        x = state[0, i]
        v = state[1, i]
        for sub in range(n_sub):
            xs0 = herm[sub, 0, 0, 0] * knots0[0, i] + herm[sub, 0, 0, 1] * knots0[1, i] + herm[sub, 0, 0, 2] * knots1[0, i] + herm[sub, 0, 0, 3] * knots1[1, i]
            vs0 = herm[sub, 0, 1, 0] * knots0[0, i] + herm[sub, 0, 1, 1] * knots0[1, i] + herm[sub, 0, 1, 2] * knots1[0, i] + herm[sub, 0, 1, 3] * knots1[1, i]
            xsm = herm[sub, 1, 0, 0] * knots0[0, i] + herm[sub, 1, 0, 1] * knots0[1, i] + herm[sub, 1, 0, 2] * knots1[0, i] + herm[sub, 1, 0, 3] * knots1[1, i]
            vsm = herm[sub, 1, 1, 0] * knots0[0, i] + herm[sub, 1, 1, 1] * knots0[1, i] + herm[sub, 1, 1, 2] * knots1[0, i] + herm[sub, 1, 1, 3] * knots1[1, i]
            xs1 = herm[sub, 2, 0, 0] * knots0[0, i] + herm[sub, 2, 0, 1] * knots0[1, i] + herm[sub, 2, 0, 2] * knots1[0, i] + herm[sub, 2, 0, 3] * knots1[1, i]
            vs1 = herm[sub, 2, 1, 0] * knots0[0, i] + herm[sub, 2, 1, 1] * knots0[1, i] + herm[sub, 2, 1, 2] * knots1[0, i] + herm[sub, 2, 1, 3] * knots1[1, i]
            k1x = v
            k1v = _accel(params, i, x, v, xs0, vs0, force[i], nonlinear)
            k2x = v + 0.5 * h * k1v
            k2v = _accel(params, i, x + 0.5 * h * k1x, k2x, xsm, vsm, force[i], nonlinear)
            k3x = v + 0.5 * h * k2v
            k3v = _accel(params, i, x + 0.5 * h * k2x, k3x, xsm, vsm, force[i], nonlinear)
            k4x = v + h * k3v
            k4v = _accel(params, i, x + h * k3x, k4x, xs1, vs1, force[i], nonlinear)
            x += (h / 6.0) * (k1x + 2.0 * k2x + 2.0 * k3x + k4x)
            v += (h / 6.0) * (k1v + 2.0 * k2v + 2.0 * k3v + k4v)
        state[0, i] = x
        state[1, i] = v
        out[0, i] = _accel(params, i, x, v, knots1[0, i], knots1[1, i], force[i], nonlinear)


#: Envs per block of the threaded step.
BLOCK = 256


def _seat_only_step(state, params, knots0, knots1, force, dt, n_sub, herm, nonlinear, out):
    n = state.shape[1]
    h = dt / n_sub
    for b in prange((n + BLOCK - 1) // BLOCK):
        lo = b * BLOCK
        _seat_block(state, params, knots0, knots1, force, h, n_sub, herm, nonlinear, lo, min(n, lo + BLOCK), out)


_seat_step_serial, _seat_step_parallel = serial_and_parallel(_seat_only_step)
_HERM: dict[tuple[int, float], np.ndarray] = {}


def seat_only_step(state, params, knots0, knots1, force, dt, n_sub, nonlinear=False, out=None):
    """Advance a batch of seat-only plants by one control period ``dt`` (s), in place.

    RK4 with ``n_sub`` substeps, force held over the period; ``knots0``/``knots1`` are (2, N)
    arrays ``(x_s, ẋ_s)`` at the start and end of the period, interpolated by cubic Hermite.
    ``out`` (1, N) receives the seat acceleration (m/s²) at the end of the period.
    """
    if out is None:
        out = np.empty((N_SEAT_OUT, state.shape[1]))
    key = (int(n_sub), float(dt))
    herm = _HERM.get(key)
    if herm is None:
        herm = _HERM[key] = stage_hermite_table(n_sub, dt)
    kernel = _seat_step_parallel if state.shape[1] >= 1024 else _seat_step_serial
    kernel(state, params, knots0, knots1, force, float(dt), int(n_sub), herm, bool(nonlinear), out)
    return out
