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
from numba import prange

from .._jit import PARALLEL_MIN_N, kernel, rebound_copies, serial_and_parallel
from ..params import SEAT_ONLY_PARAM_NAMES
from ..road.sweep import literal_branch, literal_road
from .common import literal_sweep_args, nonlinear_force, stage_hermite_table

__all__ = ["SEAT_ONLY_STATE_NAMES", "seat_only_rhs", "seat_only_step"]

SEAT_ONLY_STATE_NAMES = ("x_h", "xdot_h")
N_SEAT_OUT = 1  # seat acceleration at the end of the step
# Rows of the packed parameters (seat_env.params.pack_seat_only), by name.
_P_MASS, _P_K1, _P_K2, _P_C1, _P_C2 = (SEAT_ONLY_PARAM_NAMES.index(k) for k in ("mass", "k1", "k2", "c1", "c2"))


@kernel()
def _accel(p, i, x, v, xs, vs, force, nonlinear):
    d = x - xs
    if nonlinear:
        fh = nonlinear_force(p[_P_K1, i], p[_P_K2, i], p[_P_C1, i], p[_P_C2, i], d, v - vs)
    else:
        fh = p[_P_K1, i] * d
    return (force - fh) / p[_P_MASS, i]


@kernel(python=True)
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


@kernel(error_model="numpy")
def _literal_floor(t, amp, branch):
    """The literal sweep ``x_s = A sin(ω(t)·t)`` and its exact rate at ``t`` (s): (m, m/s).

    ``branch``: the smooth piece of the sweep (:func:`seat_env.road.sweep.literal_road`).
    """
    r = literal_road(t, amp, 0.0, 0.0, branch)
    return r[0], r[2]


@kernel(inline="always", error_model="numpy")
def _hermite_node(herm, sub, node, a0, a1, b0, b1):
    """Floor ``(x_s, ẋ_s)`` at RK4 node ``node`` of substep ``sub``: the cubic Hermite interpolant
    of the knots ``(x_s, ẋ_s)`` at the period's start ``(a0, a1)`` and end ``(b0, b1)``."""
    xs = (herm[sub, node, 0, 0] * a0 + herm[sub, node, 0, 1] * a1
          + herm[sub, node, 0, 2] * b0 + herm[sub, node, 0, 3] * b1)
    vs = (herm[sub, node, 1, 0] * a0 + herm[sub, node, 1, 1] * a1
          + herm[sub, node, 1, 2] * b0 + herm[sub, node, 1, 3] * b1)
    return xs, vs


@kernel(error_model="numpy")
def _hermite_floor(herm, sub, knots0, knots1, i):
    """Floor ``(x_s, ẋ_s)`` of env ``i`` at RK4's nodes 0, 1/2 and 1 of substep ``sub``: one call
    for the three (the node a literal inside), so one compiled specialisation serves them."""
    a0, a1, b0, b1 = knots0[0, i], knots0[1, i], knots1[0, i], knots1[1, i]
    xs0, vs0 = _hermite_node(herm, sub, 0, a0, a1, b0, b1)
    xsm, vsm = _hermite_node(herm, sub, 1, a0, a1, b0, b1)
    xs1, vs1 = _hermite_node(herm, sub, 2, a0, a1, b0, b1)
    return xs0, vs0, xsm, vsm, xs1, vs1


#: Whether :func:`_seat_block` has the literal sweep's path: a global, so numba prunes the branch at
#: compile time in :data:`seat_block_interpolated`, whose copy reads it as False.
_literal_path = True


@kernel(error_model="numpy")
def _seat_block(state, params, knots0, knots1, force, h, n_sub, herm, nonlinear, lo, hi, out,
                literal_amp, t0):
    """Advance envs ``lo .. hi`` by ``n_sub`` RK4 substeps of ``h`` seconds (force held).

    ``literal_amp`` > 0: the floor is the literal sweep of that amplitude (m), evaluated in
    closed form at every stage time ``t0[i] + (sub + c) h`` (it chirps far above what a cubic
    between 1 ms knots follows); otherwise the Hermite interpolant of the knots.
    """
    literal = literal_amp > 0.0
    for i in range(lo, hi):
        x = state[0, i]
        v = state[1, i]
        dt = h * n_sub
        for sub in range(n_sub):
            if _literal_path and literal:  # one smooth piece of the sweep per substep: the one at its midpoint
                tm = t0[i] + ((sub + 0.5) / n_sub) * dt
                b = literal_branch(tm)
                xs0, vs0 = _literal_floor(t0[i] + (sub / n_sub) * dt, literal_amp, b)
                xsm, vsm = _literal_floor(tm, literal_amp, b)
                xs1, vs1 = _literal_floor(t0[i] + ((sub + 1.0) / n_sub) * dt, literal_amp, b)
            else:
                xs0, vs0, xsm, vsm, xs1, vs1 = _hermite_floor(herm, sub, knots0, knots1, i)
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


def _seat_only_step(state, params, knots0, knots1, force, dt, n_sub, herm, nonlinear, out, literal_amp, t0):
    n = state.shape[1]
    h = dt / n_sub
    for b in prange((n + BLOCK - 1) // BLOCK):
        lo = b * BLOCK
        _seat_block(state, params, knots0, knots1, force, h, n_sub, herm, nonlinear, lo, min(n, lo + BLOCK), out,
                    literal_amp, t0)


_seat_step_serial, _seat_step_parallel = serial_and_parallel(_seat_only_step)
#: :func:`_seat_block` without the literal sweep's path: the serial kernel of every other
#: excitation, whose first compile skips the literal floor. Called with ``literal_amp > 0`` it
#: would interpolate the knots instead: callers pick it only when the excitation is not the
#: literal sweep.
seat_block_interpolated = rebound_copies({"_seat_block": _seat_block}, "_interpolated",
                                         overrides={"_literal_path": False})["_seat_block"]
_HERM: dict[tuple[int, float], np.ndarray] = {}


def seat_only_step(state, params, knots0, knots1, force, dt, n_sub, nonlinear=False, out=None,
                   literal_sweep=None):
    """Advance a batch of seat-only plants by one control period ``dt`` (s), in place.

    RK4 with ``n_sub`` substeps, force held over the period; ``knots0``/``knots1`` are (2, N)
    arrays ``(x_s, ẋ_s)`` at the start and end of the period, interpolated by cubic Hermite.
    ``literal_sweep=(A, t0)``: the floor is instead the chapter's literal sweep
    ``A sin(ω(t)·t)`` (A in m, > 0), evaluated exactly at every RK4 stage; ``t0`` (N,) the
    period's start times (s). ``out`` (1, N) receives the seat acceleration (m/s²) at the end
    of the period.
    """
    if out is None:
        out = np.empty((N_SEAT_OUT, state.shape[1]))
    key = (int(n_sub), float(dt))
    herm = _HERM.get(key)
    if herm is None:
        herm = _HERM[key] = stage_hermite_table(n_sub, dt)
    compiled_step = _seat_step_parallel if state.shape[1] >= PARALLEL_MIN_N else _seat_step_serial
    amp, t0 = literal_sweep_args(literal_sweep, state.shape[1])
    compiled_step(state, params, knots0, knots1, force, float(dt), int(n_sub), herm, bool(nonlinear), out, amp, t0)
    return out
