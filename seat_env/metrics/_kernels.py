"""Compiled (numba) per-step kernels behind :class:`CausalSOS` and
:class:`EpisodeMetricsAccumulator`.

Every kernel performs exactly the floating-point operations, in the same
order, of the whole-array numpy code it replaces (no ``fastmath``, so no
re-association or FMA contraction): results are bit-identical.

Layouts:

* ``sos``: (n_sections, 6) ``[b0, b1, b2, 1, a1, a2]`` (scipy layout)
* ``zi``: (n_sections, 2, n_envs) direct-form-II-transposed state, env index
  innermost, so the filter's env loop vectorises for large batches
* ``E``: (n_envs, n_quantities) running sums of the accumulator (env-major,
  see :class:`EpisodeMetricsAccumulator`), columns given by the ``Q_*``
  indices below (the order of :data:`QUANTITIES`).
"""

from __future__ import annotations

import numba
import numpy as np

from numba import uint64

from .._jit import PARALLEL_MIN_N, kernel, serial_and_parallel

__all__ = ["QUANTITIES", "sos_step", "sos_filter_into", "sos_filter_range", "accumulate", "accumulate_range",
           "as_kernel_vec"]

#: Quantities of the accumulator state (columns of ``E``, rows of its
#: transpose ``S``; order matters: Q_* indices below).
QUANTITIES = (
    "n_all", "n_win", "n_inc",
    "e2_all", "emax_all", "e2_win", "emax_win",
    "fpk_all", "fpk_win", "f2_win", "hp2_win",
    "absdf_win", "df2_win", "n_lim",
    "aws2_win", "aws4_win", "awsmax_win", "awf2_win", "ms", "msmax_win",
    "f_prev", "has_prev",
    "smax", "s_prev_hit", "hits",
    "e_hyd", "e_hyd_abs", "p_hyd_pk", "p_hyd_win", "e_sup",
    "n_lift", "tratio_pk",
)
(Q_N_ALL, Q_N_WIN, Q_N_INC,
 Q_E2_ALL, Q_EMAX_ALL, Q_E2_WIN, Q_EMAX_WIN,
 Q_FPK_ALL, Q_FPK_WIN, Q_F2_WIN, Q_HP2_WIN,
 Q_ABSDF_WIN, Q_DF2_WIN, Q_N_LIM,
 Q_AWS2_WIN, Q_AWS4_WIN, Q_AWSMAX_WIN, Q_AWF2_WIN, Q_MS, Q_MSMAX_WIN,
 Q_F_PREV, Q_HAS_PREV,
 Q_SMAX, Q_S_PREV_HIT, Q_HITS,
 Q_E_HYD, Q_E_HYD_ABS, Q_P_HYD_PK, Q_P_HYD_WIN, Q_E_SUP,
 Q_N_LIFT, Q_TRATIO_PK) = range(len(QUANTITIES))


@kernel()
def _npmax(m, a):
    """``np.maximum(m, a)`` for floats (NaN in either argument propagates)."""
    if a > m or a != a:
        return a
    return m


@kernel(error_model="numpy")
def sos_filter_range(sos, zf, n, x, y, lo, hi):
    """One DF-II-transposed step of envs ``lo .. hi`` through all sections into ``y``.

    ``zf`` is the flat view of a C-contiguous (n_sections, 2, n) state. ``y`` may alias
    ``x``. Same recursion as ``scipy.signal.sosfilt``::

        y = b0 x + z0;  z0 <- (b1 x - a1 y) + z1;  z1 <- b2 x - a2 y

    (Flat offsets ``c * n`` into one array are provably disjoint and the unsigned env index
    rules out numba's negative-index wraparound, so the env loop vectorises.)
    """
    m = hi - lo
    base = uint64(lo)
    for jj in range(m):
        j = base + uint64(jj)
        y[j] = x[j]
    for k in range(sos.shape[0]):
        b0 = sos[k, 0]
        b1 = sos[k, 1]
        b2 = sos[k, 2]
        a1 = sos[k, 4]
        a2 = sos[k, 5]
        o0 = uint64(2 * k * n) + base
        o1 = o0 + uint64(n)
        for jj in range(m):
            j = base + uint64(jj)
            u = y[j]
            v = u * b0 + zf[o0 + uint64(jj)]
            zf[o0 + uint64(jj)] = (u * b1 - v * a1) + zf[o1 + uint64(jj)]
            zf[o1 + uint64(jj)] = u * b2 - v * a2
            y[j] = v


@kernel()
def sos_filter_into(sos, zi, x, y):
    """One DF-II-transposed step of every env (``zi``: C-contiguous (n_sections, 2, n_envs)).

    :func:`sos_filter_range` over all envs; ``y`` may alias ``x``.
    """
    n = x.shape[0]
    sos_filter_range(sos, zi.reshape(-1), n, x, y, 0, n)


@kernel(python=True)
def sos_step(sos, zi, x):
    """:func:`sos_filter_into` into a new array (returned)."""
    y = np.empty(x.shape[0])
    sos_filter_into(sos, zi, x, y)
    return y


@kernel(error_model="numpy")
def accumulate_range(E, sos_w, zf_seat, zf_floor, sos_hp, zf_hp, buf,
                     t, x_h, x_hd, seat_accel, floor_accel, F, stroke, load_pressure, load_flow,
                     tire_lift, tire_ratio,
                     t_win, force_thr, stroke_limit, alpha, one_m_alpha, dt, sup_dt,
                     has_force_limit, has_stroke, has_stroke_limit, has_flow, has_supply, has_pressure,
                     has_tires, lo, hi):
    """One :meth:`EpisodeMetricsAccumulator.update` step for envs ``lo .. hi``, in place.

    ``buf`` (4, n_envs) scratch receives the high-passed force, the Wk-weighted seat and
    floor accelerations and the window indicator. ``E`` (n_envs, n_quantities) and ``buf``
    are C-contiguous; ``zf_*`` are the flat views of the (n_sections, 2, n_envs) filter
    states. Scalars are precomputed by the caller exactly as the numpy version computed them
    (``t_win = t_reach - WINDOW_EPS``, ``force_thr = (1 - rtol) * force_limit``,
    ``one_m_alpha = 1 - alpha``, ``sup_dt = supply_pressure * dt``). The filters vectorise
    over envs; the sums loop is scalar per env (one env's sums are contiguous). Optional
    blocks run as separate loops.
    """
    n = t.shape[0]
    hp = buf[0]
    aws_b = buf[1]
    awf_b = buf[2]
    win = buf[3]
    sos_filter_range(sos_hp, zf_hp, n, F, hp, lo, hi)
    sos_filter_range(sos_w, zf_seat, n, seat_accel, aws_b, lo, hi)
    sos_filter_range(sos_w, zf_floor, n, floor_accel, awf_b, lo, hi)
    for j in range(lo, hi):
        w = 1.0 if t[j] >= t_win else 0.0
        win[j] = w
        E[j, Q_N_ALL] += 1.0
        E[j, Q_N_WIN] += w

        # tracking error
        a = abs(x_h[j] - x_hd[j])
        E[j, Q_EMAX_ALL] = _npmax(E[j, Q_EMAX_ALL], a)
        E[j, Q_EMAX_WIN] = _npmax(E[j, Q_EMAX_WIN], a * w)
        a = a * a
        E[j, Q_E2_ALL] += a
        E[j, Q_E2_WIN] += a * w

        # force peak / rms
        f = F[j]
        a = abs(f)
        E[j, Q_FPK_ALL] = _npmax(E[j, Q_FPK_ALL], a)
        E[j, Q_FPK_WIN] = _npmax(E[j, Q_FPK_WIN], a * w)
        E[j, Q_F2_WIN] += (f * f) * w

        # chattering: high-passed force power, increments
        h = hp[j]
        E[j, Q_HP2_WIN] += (h * h) * w
        b = w * E[j, Q_HAS_PREV]
        a = (f - E[j, Q_F_PREV]) * b
        E[j, Q_N_INC] += b
        E[j, Q_DF2_WIN] += a * a
        E[j, Q_ABSDF_WIN] += abs(a)
        E[j, Q_F_PREV] = f
        E[j, Q_HAS_PREV] = 1.0

        # comfort: Wk-weighted seat and floor
        aws = aws_b[j]
        E[j, Q_AWSMAX_WIN] = _npmax(E[j, Q_AWSMAX_WIN], abs(aws) * w)
        aws = aws * aws
        a = aws * w
        E[j, Q_AWS2_WIN] += a
        E[j, Q_AWS4_WIN] += a * aws
        ms = E[j, Q_MS] * alpha
        ms += one_m_alpha * aws
        E[j, Q_MS] = ms
        E[j, Q_MSMAX_WIN] = _npmax(E[j, Q_MSMAX_WIN], ms * w)
        awf = awf_b[j]
        E[j, Q_AWF2_WIN] += (awf * awf) * w

    if has_force_limit:
        for j in range(lo, hi):
            E[j, Q_N_LIM] += (1.0 if abs(F[j]) >= force_thr else 0.0) * win[j]

    if has_stroke:
        for j in range(lo, hi):
            a = abs(stroke[j])
            E[j, Q_SMAX] = _npmax(E[j, Q_SMAX], a)
        if has_stroke_limit:
            for j in range(lo, hi):
                b = 1.0 if abs(stroke[j]) >= stroke_limit else 0.0
                E[j, Q_HITS] += (1.0 - E[j, Q_S_PREV_HIT]) * b
                E[j, Q_S_PREV_HIT] = b

    if has_flow:
        if has_supply:
            for j in range(lo, hi):
                E[j, Q_E_SUP] += abs(load_flow[j]) * sup_dt
        if has_pressure:
            for j in range(lo, hi):
                a = load_pressure[j] * load_flow[j]
                E[j, Q_P_HYD_WIN] += a * win[j]
                E[j, Q_E_HYD] += a * dt
                a = abs(a)
                E[j, Q_E_HYD_ABS] += a * dt
                E[j, Q_P_HYD_PK] = _npmax(E[j, Q_P_HYD_PK], a)

    if has_tires:
        for j in range(lo, hi):
            E[j, Q_N_LIFT] += 1.0 if tire_lift[j] > 0.0 else 0.0
            E[j, Q_TRATIO_PK] = _npmax(E[j, Q_TRATIO_PK], tire_ratio[j])



#: Envs per block of the batched kernels (a block's working set stays in cache).
BLOCK = 256


def _accumulate(E, sos_w, zi_seat, zi_floor, sos_hp, zi_hp, buf,
                t, x_h, x_hd, seat_accel, floor_accel, F, stroke, load_pressure, load_flow, tire_lift, tire_ratio,
                t_win, force_thr, stroke_limit, alpha, one_m_alpha, dt, sup_dt,
                has_force_limit, has_stroke, has_stroke_limit, has_flow, has_supply, has_pressure, has_tires):
    """:func:`accumulate_range` over all envs, in blocks of ``BLOCK`` (``zi_*`` (n_sections, 2, n_envs))."""
    n = t.shape[0]
    zs = zi_seat.reshape(-1)
    zfl = zi_floor.reshape(-1)
    zh = zi_hp.reshape(-1)
    for b in numba.prange((n + BLOCK - 1) // BLOCK):
        lo = b * BLOCK
        accumulate_range(E, sos_w, zs, zfl, sos_hp, zh, buf, t, x_h, x_hd, seat_accel, floor_accel, F,
                         stroke, load_pressure, load_flow, tire_lift, tire_ratio, t_win, force_thr, stroke_limit,
                         alpha, one_m_alpha, dt, sup_dt, has_force_limit, has_stroke, has_stroke_limit, has_flow,
                         has_supply, has_pressure, has_tires, lo, min(n, lo + BLOCK))


_accumulate_serial, _accumulate_parallel = serial_and_parallel(_accumulate)


def accumulate(E, *args):
    """:func:`_accumulate` (arguments as there), threaded for batches of ``PARALLEL_MIN_N`` or more."""
    (_accumulate_parallel if E.shape[0] >= PARALLEL_MIN_N else _accumulate_serial)(E, *args)


def as_kernel_vec(a: np.ndarray) -> np.ndarray:
    """``a`` (float64 ndarray) itself if C-contiguous, aligned and writeable, else a copy.

    Keeps the kernels on one compiled specialisation (numba specialises on
    layout and read-only-ness) instead of compiling new ones at run time.
    """
    return a if a.flags.carray else np.array(a, dtype=np.float64, order="C")
