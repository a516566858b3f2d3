"""The environments' fused compiled step: one call advances all N envs by one control period.

One call per control step does, env by env (in blocks of ``BLOCK``, threaded for large N):
the action delay line, the excitation at the end of the period (sweeps are evaluated here;
other excitations are sampled by Python into the ``knots1`` rows first; under the literal sweep
the physics kernel also evaluates it at every integrator stage), the physics kernel
(:func:`seat_env.dynamics.truck._step_block` or :func:`seat_env.dynamics.seat_only._seat_block`,
the same code ``truck_step`` / ``seat_only_step`` run), the reference, the causal Wk comfort
filter of the reward (and its chattering high-pass when the chattering term is on the force),
reward / termination / observation / info, and the streaming episode metrics
(:func:`seat_env.metrics._kernels.accumulate_range`). Numba's argument dispatch costs
~0.1 µs per array, so everything lives in nine arrays:

* ``W`` (rows, N) float64 — every per-env mutable quantity, one row each;
* ``P`` (P, N) the packed model parameters; ``C`` (1-D) task constants and coefficient tables;
* ``action`` (N,) the clipped actions; ``obs`` (N, n_obs) float32 and ``info`` (INFO_ROWS, N)
  float64 outputs; ``noise`` (chunk, channels, N) pre-drawn sensor noise; ``E``, ``Z`` the metrics
  accumulator's running sums and flat filter states (``EpisodeMetricsAccumulator.kernel_spec``).

The layouts of ``W``, ``C``, ``info`` and the observation are declared in
:mod:`seat_env.envs.schema`; the index constants below are looked up there by name. The step is
compiled once per model (:data:`STEP_KERNELS`), so a task compiles only its own physics kernel;
resets (:func:`env_reset`) end with the step's own measurement and observation code.

Pure: no state outside the arguments. Every per-env operation is the one the unfused code did,
in the same order, so results are bit-identical to stepping the pieces one by one.
"""

from __future__ import annotations

import math

import numpy as np
from numba import prange, uint64

from .._jit import PARALLEL_MIN_N, kernel, rebound_copies, serial_and_parallel
from .._numerics import fma
from ..dynamics.seat_only import _accel, _seat_block, seat_block_interpolated
from ..dynamics.truck import (BLOCK, N_TRUCK_OUT, N_TRUCK_STATE, SMALL_BATCH, TRUCK_OUTPUT_NAMES,
                              TRUCK_STATE_NAMES, _step_block, eval_one, params_of_one, step_block_interpolated,
                              step_block_one, step_block_one_interpolated)
from ..metrics._kernels import accumulate_range, sos_filter_range
from ..road.reference import sine_reference
from ..road.sweep import sweep_frequency_scalar, sweep_knot, sweep_phase_rate
from .schema import CONSTS, INFO_ROWS, W_FIXED, index

__all__ = ["INFO_ROWS", "W_FIXED", "CONSTS", "BLOCK", "MAX_COST", "STEP_KERNELS", "RESET_KERNELS", "step_kernel",
           "is_literal_sweep", "env_reset", "END_BLOCK_CALLS"]

# Index constants, by name from the declared layouts (seat_env.envs.schema).
_R = index(INFO_ROWS)
(R_T, R_XH, R_XHD, R_ERR, R_ACC, R_XS, R_FACC, R_F, R_PL, R_XV, R_STROKE, R_FREQ, R_CMD, R_CT, R_CC, R_CCH,
 R_CE, R_Q, R_VH, R_VF, R_REWARD, R_TERM, R_TRUNC, R_STOP, R_NONPHYS, R_LIFT, R_TRATIO) = (
    _R[k] for k in ("t", "x_h", "x_hd", "tracking_error", "seat_accel", "x_s", "floor_accel", "actuator_force",
                    "load_pressure", "spool_position", "stroke", "excitation_freq_hz", "action_applied",
                    "cost_tracking", "cost_comfort", "cost_chattering", "cost_effort", "load_flow", "xdot_h",
                    "floor_vel", "reward", "terminated", "truncated", "end_stop", "nonphysical", "tire_lift_off",
                    "tire_force_ratio"))
N_INFO = len(INFO_ROWS)
_WI = index(W_FIXED)
W_T, W_STEPS, W_PREV, W_FACC, W_NPOS, W_REF_V, W_REF_A, W_TFRAC, W_REF_SHIFT, W_EXC_SHIFT = (
    _WI[k] for k in ("t", "steps", "prev_action", "floor_accel", "noise_pos", "ref_vel", "ref_accel",
                     "time_fraction", "reference_shift", "excitation_shift"))
_C = index(CONSTS)
(C_TRUCK, C_DT, C_NSUB, C_ACTION_SCALE, C_NDELAY, C_EXC_KIND, C_EXC_AMP, C_EXC_TRACKS, C_EXC_OFF0, C_EXC_OFF1,
 C_REF_AMP, C_REF_OMEGA, C_W_TRACK, C_W_COMFORT, C_W_CHATTER, C_W_EFFORT, C_FORCE_LIMIT, C_STROKE_LIMIT,
 C_TERM_END_STOP, C_NSTEPS, C_MAX_COST, C_PENALTY, C_NONPHYS, C_USE_NOISE, C_OBS_BOUND, C_DURATION,
 C_NONLINEAR, C_HAS_FREQ, C_ROW_STATE, C_ROW_K0, C_ROW_K1, C_ROW_OUT, C_ROW_ZC, C_ROW_BUF, C_ROW_DELAY,
 C_NSEC_C, C_N_OBS, C_M_T_WIN, C_M_FORCE_THR, C_M_STROKE_LIMIT, C_M_ALPHA, C_M_ONE_M_ALPHA, C_M_DT, C_M_SUP_DT,
 C_M_HAS_FORCE_LIMIT, C_M_HAS_STROKE_LIMIT, C_M_HAS_SUPPLY, C_M_NSEC_W, C_M_NSEC_HP, C_TIRE_CONTACT,
 C_REWARD_LOG, C_FLOOR_TRACK, C_FLOOR_COMFORT, C_FLOOR_CHATTER, C_FLOOR_EFFORT, C_OFF_SOS_C, C_OFF_HERM,
 C_OFF_OBS_SCALE, C_OFF_OBS_SOURCE, C_OFF_OBS_NOISE, C_M_OFF_SOS_W, C_M_OFF_SOS_HP) = (
    _C[k] for k in ("truck", "dt", "n_sub", "action_scale", "n_delay", "exc_kind", "exc_amplitude", "exc_tracks",
                    "exc_offset0", "exc_offset1", "ref_amplitude", "ref_omega", "w_tracking", "w_comfort",
                    "w_chattering", "w_effort", "force_limit", "stroke_limit", "terminate_on_end_stop", "n_steps",
                    "max_cost", "penalty", "nonphysical_displacement", "use_noise", "obs_bound", "duration",
                    "nonlinear", "has_freq", "row_state", "row_knots0", "row_knots1", "row_out", "row_comfort",
                    "row_scratch", "row_delay", "nsec_c", "n_obs", "m_t_win", "m_force_thr", "m_stroke_limit",
                    "m_alpha", "m_one_m_alpha", "m_dt", "m_sup_dt", "m_has_force_limit", "m_has_stroke_limit",
                    "m_has_supply", "m_nsec_w", "m_nsec_hp", "tire_contact", "reward_log", "floor_tracking",
                    "floor_comfort", "floor_chattering", "floor_effort", "off_sos_c", "off_herm", "off_obs_scale",
                    "off_obs_source", "off_obs_noise", "off_m_sos_w", "off_m_sos_hp"))
# the reward's chattering high-pass (RewardWeights.chattering_signal == "force")
C_NSEC_CH, C_OFF_SOS_CH, C_ROW_CH = _C["nsec_ch"], _C["off_sos_ch"], _C["row_chatter"]
_S = index(TRUCK_STATE_NAMES)
S_XH, S_VH, S_PL, S_XV = (_S[k] for k in ("x_h", "xdot_h", "load_pressure", "spool_position"))
_O = index(TRUCK_OUTPUT_NAMES)
(O_SEAT_ACC, O_FLOOR_POS, O_FLOOR_VEL, O_FLOOR_ACC, O_FORCE, O_FLOW, O_LIFT, O_TRATIO) = (
    _O[k] for k in ("seat_accel", "floor_pos", "floor_vel", "floor_accel", "actuator_force", "load_flow",
                    "tire_lift_off", "tire_force_ratio"))
#: Excitation kinds: sampled by Python into the ``knots1`` rows, or a sweep evaluated here.
EXC_EXTERNAL, EXC_SWEEP, EXC_SWEEP_LITERAL = 0, 1, 2


@kernel(error_model="numpy")
def _observe(W, C, obs, info, noise, i):
    """Env ``i``'s observation: the gather over the declared entries (``schema.OBSERVATIONS``).

    Entry ``k`` reads ``W[src, i]`` (``src >= 0``) or ``info[-1 - src, i]``, adds its noise
    channel's pre-drawn sample (channel ``>= 0`` with noise on) and writes
    ``clip(value / scale, -bound, bound)`` (NaN -> 0). Steps and resets both end with it.
    """
    n_obs = int(C[C_N_OBS])
    o_scale = int(C[C_OFF_OBS_SCALE])
    o_src = int(C[C_OFF_OBS_SOURCE])
    o_ch = int(C[C_OFF_OBS_NOISE])
    bound = C[C_OBS_BOUND]
    use_noise = C[C_USE_NOISE] != 0.0
    p = int(W[W_NPOS, i]) % noise.shape[0]  # bounded by construction (the shell refills at the end)
    for k in range(n_obs):
        src = int(C[o_src + k])
        v = W[src, i] if src >= 0 else info[-1 - src, i]
        ch = int(C[o_ch + k])
        if use_noise and ch >= 0:
            v += noise[p, ch, i]
        v = v / C[o_scale + k]
        if v != v:  # NaN -> 0; +-inf clip to the bound
            v = 0.0
        obs[i, k] = min(max(v, -bound), bound)
    if use_noise:
        W[W_NPOS, i] = p + 1


@kernel(error_model="numpy")
def _measure(truck, i, state, out, knots, floor_acc, force):
    """Env ``i``'s measured signals at its state and outputs, for steps and resets alike.

    ``(x_h, xdot_h, seat_accel, floor_pos, floor_vel, floor_accel, actuator_force, load_flow,
    load_pressure, spool_position, tire_lift_off, tire_force_ratio)``. On the seat-only model the
    floor motion comes from the excitation ``knots`` and ``floor_acc``, ``force`` from the caller.
    """
    if truck:
        return (state[S_XH, i], state[S_VH, i], out[O_SEAT_ACC, i], out[O_FLOOR_POS, i], out[O_FLOOR_VEL, i],
                out[O_FLOOR_ACC, i], out[O_FORCE, i], out[O_FLOW, i], state[S_PL, i], state[S_XV, i],
                out[O_LIFT, i], out[O_TRATIO, i])
    return (state[0, i], state[1, i], out[0, i], knots[0, i], knots[1, i], floor_acc, force, 0.0, 0.0, 0.0, 0.0,
            0.0)


@kernel(error_model="numpy")
def _write_measurements(info, i, m):
    """The info rows of :func:`_measure`'s signals ``m`` (and stroke, tracking error from ``x_hd``)."""
    x_h, xdot_h, seat_acc, floor_pos, floor_vel, floor_acc, force, load_flow, p_l, x_v, lift, tire_ratio = m
    info[R_XH, i] = x_h
    info[R_ERR, i] = x_h - info[R_XHD, i]
    info[R_ACC, i] = seat_acc
    info[R_XS, i] = floor_pos
    info[R_FACC, i] = floor_acc
    info[R_F, i] = force
    info[R_PL, i] = p_l
    info[R_XV, i] = x_v
    info[R_STROKE, i] = x_h - floor_pos
    info[R_Q, i] = load_flow
    info[R_VH, i] = xdot_h
    info[R_VF, i] = floor_vel
    info[R_LIFT, i] = lift
    info[R_TRATIO, i] = tire_ratio


#: Cap of the per-step cost in the reward ``exp(-min(c, MAX_COST))`` ≥ 1.8e-35: without it
#: ``exp(-c)`` underflows to 0 for errors above ~0.27 m (and float32 rewards below ~1e-38).
MAX_COST = 80.0
#: e^(-n/2), n = 0 .. 2 MAX_COST: the table of :func:`_exp_neg`.
_EXP_NEG_HALF = np.exp(-0.5 * np.arange(2 * MAX_COST + 1))
_INV_FACT = tuple(1.0 / math.factorial(j) for j in range(16))


@kernel(error_model="numpy")
def _exp_neg(c):
    """``exp(-c)`` for ``0 ≤ c ≤ MAX_COST`` without a libm call, so the reward loop vectorises.

    ``c = n/2 + f`` with ``0 ≤ f < 1/2``: ``e^(-n/2)`` from a table times the degree-15 Taylor
    polynomial of ``e^(-f)`` (truncation ``0.5^16/16! < 1e-18``, below half an ulp); within
    2 ulp of libm.
    """
    n = math.floor(2.0 * c)
    f = -(c - 0.5 * n)
    p = _INV_FACT[15]
    for j in range(14, -1, -1):  # Horner; a constant trip count, unrolled by LLVM
        p = fma(p, f, _INV_FACT[j])
    return _EXP_NEG_HALF[int(n)] * p


@kernel(error_model="numpy")
def _finish_env(truck, i, W, C, state, out, knots0, knots1, cmd, action, info, a_wk, dt):
    """Reward, termination and the info rows of env ``i`` after its physics step (branch-free)."""
    W[W_STEPS, i] += 1.0
    if truck:
        # non-short-circuit "|" keeps the body branch-free; every state row is checked
        bad = ((not math.isfinite(state[0, i])) | (not math.isfinite(state[1, i]))
               | (not math.isfinite(state[2, i])) | (not math.isfinite(state[3, i]))
               | (not math.isfinite(state[4, i])) | (not math.isfinite(state[5, i]))
               | (not math.isfinite(state[6, i])) | (not math.isfinite(state[7, i]))
               | (not math.isfinite(state[8, i])) | (not math.isfinite(state[9, i]))
               | (not math.isfinite(state[10, i])) | (not math.isfinite(state[11, i])))
        # the displacement rows x_u, theta_u, x_s, theta_s, x_h
        big = max(max(max(abs(state[0, i]), abs(state[1, i])), max(abs(state[2, i]), abs(state[3, i]))),
                  abs(state[4, i]))
    else:
        bad = (not math.isfinite(state[0, i])) | (not math.isfinite(state[1, i]))
        big = abs(state[0, i])
    m = _measure(truck, i, state, out, knots1, (knots1[1, i] - knots0[1, i]) / dt, cmd[i])
    x_h = m[0]
    floor_pos = m[3]
    force = m[6]
    x_hd = info[R_XHD, i]
    stroke = x_h - floor_pos
    err = x_h - x_hd
    # chattering signal: the action increment, or the high-passed force over its limit (the
    # filter's output sits in the cost_chattering row until this env's cost overwrites it)
    da = action[i] - W[W_PREV, i]
    ch = info[R_CCH, i] / C[C_FORCE_LIMIT] if C[C_NSEC_CH] != 0.0 else da
    aw = a_wk[i]
    fr = force / C[C_FORCE_LIMIT]
    log_form = C[C_REWARD_LOG] != 0.0
    if log_form:  # RewardWeights(form="log"): w_k ln(1 + (q_k / q0_k)^2), docs/protocol.md
        e = err / C[C_FLOOR_TRACK]
        ct = C[C_W_TRACK] * math.log1p(e * e)
        q = aw / C[C_FLOOR_COMFORT]
        cc = C[C_W_COMFORT] * math.log1p(q * q)
        q = ch / C[C_FLOOR_CHATTER]
        cch = C[C_W_CHATTER] * math.log1p(q * q)
        q = fr / C[C_FLOOR_EFFORT]
        ce = C[C_W_EFFORT] * math.log1p(q * q)
    else:
        e = err / 0.01
        ct = C[C_W_TRACK] * (e * e)
        cc = C[C_W_COMFORT] * (aw * aw)
        cch = C[C_W_CHATTER] * ch * ch
        ce = C[C_W_EFFORT] * (fr * fr)
    cost = ct + cc + cch + ce
    max_cost = C[C_MAX_COST]
    cost = cost if cost <= max_cost else max_cost  # also catches NaN
    nonphys = bad | (big > C[C_NONPHYS])
    stop = abs(stroke) > C[C_STROKE_LIMIT]
    term = nonphys | (stop & (C[C_TERM_END_STOP] != 0.0))
    if log_form:
        # ending early costs the capped cost of every step left, so it never beats staying in the episode
        info[R_REWARD, i] = -max_cost * (C[C_NSTEPS] - W[W_STEPS, i] + 1.0) if term else -cost
    else:
        info[R_REWARD, i] = C[C_PENALTY] if term else _exp_neg(cost)
    info[R_TERM, i] = 1.0 if term else 0.0
    info[R_TRUNC, i] = 1.0 if ((W[W_STEPS, i] >= C[C_NSTEPS]) & (not term)) else 0.0
    info[R_STOP, i] = 1.0 if stop else 0.0
    info[R_NONPHYS, i] = 1.0 if nonphys else 0.0
    _write_measurements(info, i, m)
    info[R_CT, i] = ct
    info[R_CC, i] = cc
    info[R_CCH, i] = cch
    info[R_CE, i] = ce


@kernel(error_model="numpy")
def _model_rows(W, C, truck):
    """The model-sized blocks of ``W``: ``(state, knots0, knots1, out)``."""
    n_state = N_TRUCK_STATE if truck else 2
    n_knots = 4 if truck else 2
    n_out = N_TRUCK_OUT if truck else 1
    r_x = int(C[C_ROW_STATE])
    r_k0 = int(C[C_ROW_K0])
    r_k1 = int(C[C_ROW_K1])
    r_out = int(C[C_ROW_OUT])
    return W[r_x:r_x + n_state], W[r_k0:r_k0 + n_knots], W[r_k1:r_k1 + n_knots], W[r_out:r_out + n_out]


@kernel(inline="always", error_model="numpy")
def _track_offset(C, k):
    """The sweep's phase offset (rad) of wheel track ``k`` (0 left, 1 right)."""
    return C[C_EXC_OFF0] if k == 0 else C[C_EXC_OFF1]


@kernel(error_model="numpy")
def _begin_block(W, C, action, info, knots1, lo, hi):
    """The period's inputs for envs ``lo .. hi``: the action delay line, the command, the time at
    the end of the period and the sweep knots there. Returns the RK4 stages' Hermite table, the
    substeps and the literal sweep's amplitude for the physics kernel (0 under other excitations)."""
    dt = C[C_DT]
    n_sub = int(C[C_NSUB])
    r_buf = int(C[C_ROW_BUF])
    r_d = int(C[C_ROW_DELAY])
    n_delay = int(C[C_NDELAY])
    herm = C[int(C[C_OFF_HERM]):int(C[C_OFF_HERM]) + n_sub * 24].reshape((n_sub, 3, 2, 4))
    scale = C[C_ACTION_SCALE]
    exc_kind = int(C[C_EXC_KIND])
    literal = exc_kind == EXC_SWEEP_LITERAL
    tracks = int(C[C_EXC_TRACKS])
    amp = C[C_EXC_AMP]
    cmd = info[R_CMD]
    t1 = info[R_T]

    # action delay line, command and end-of-period time
    for i in range(lo, hi):
        a = action[i]
        if n_delay > 0:
            applied = W[r_d, i]
            for k in range(n_delay - 1):
                W[r_d + k, i] = W[r_d + k + 1, i]
            W[r_d + n_delay - 1, i] = a
        else:
            applied = a
        cmd[i] = applied * scale
        t1[i] = W[W_T, i] + dt

    # sweep excitation knots at the end of the period (at the episode's shifted time); the metrics
    # scratch rows (W[r_buf:]) hold the phase and its rate until the metrics overwrite them.
    # Branch-free loops with unsigned indices, so they vectorise.
    base = uint64(lo)
    m = hi - lo
    if exc_kind != EXC_EXTERNAL:
        phase = W[r_buf]
        rate = W[r_buf + 1]
        shift = W[W_EXC_SHIFT]
        for j in range(m):
            i = base + uint64(j)
            phase[i], rate[i] = sweep_phase_rate(t1[i] + shift[i], literal)
        for k in range(tracks):
            off = _track_offset(C, k)
            z = knots1[k]
            z_dot = knots1[tracks + k]
            for j in range(m):
                i = base + uint64(j)
                z[i], z_dot[i] = sweep_knot(amp, phase[i], rate[i], off)
    return herm, n_sub, amp if literal else 0.0


@kernel(error_model="numpy")
def _end_block(truck, W, C, action, obs, info, noise, E, Z, lo, hi, state, knots0, knots1, out):
    """After the physics kernel, for envs ``lo .. hi``: the reward's comfort filter, the
    reference, reward / termination / info, the metrics, the period's end and the observation."""
    n = W.shape[1]
    dt = C[C_DT]
    n_state = state.shape[0]
    n_knots = knots0.shape[0]
    r_zc = int(C[C_ROW_ZC])
    r_buf = int(C[C_ROW_BUF])
    nsec_c = int(C[C_NSEC_C])
    sos_c = C[int(C[C_OFF_SOS_C]):int(C[C_OFF_SOS_C]) + nsec_c * 6].reshape((nsec_c, 6))
    cmd = info[R_CMD]
    t1 = info[R_T]
    base = uint64(lo)
    m = hi - lo
    # reward's causal Wk comfort filter on the seat acceleration (into the cost_comfort row)
    a_wk = info[R_CC]
    sos_filter_range(sos_c, W[r_zc:r_zc + 2 * nsec_c].reshape(-1), n, out[0], a_wk, lo, hi)
    # reward's causal chattering high-pass on the actuator force (into the cost_chattering row):
    # the chattering-energy metric's Butterworth filter, only when the reward's term is on the force
    nsec_ch = int(C[C_NSEC_CH])
    if nsec_ch > 0:
        r_ch = int(C[C_ROW_CH])
        sos_ch = C[int(C[C_OFF_SOS_CH]):int(C[C_OFF_SOS_CH]) + nsec_ch * 6].reshape((nsec_ch, 6))
        # the force _measure reports: the truck's actuator output, the seat-only model's command
        force = out[O_FORCE] if truck else cmd
        sos_filter_range(sos_ch, W[r_ch:r_ch + 2 * nsec_ch].reshape(-1), n, force, info[R_CCH], lo, hi)

    # reference x_hd (into its info row; rate and acceleration into scratch rows) and the
    # sweep frequency, in vectorisable loops
    ref_b, ref_w = C[C_REF_AMP], C[C_REF_OMEGA]
    ref_x = info[R_XHD]
    ref_v = W[W_REF_V]
    ref_a = W[W_REF_A]
    ref_shift = W[W_REF_SHIFT]
    for j in range(m):
        i = base + uint64(j)
        ref_x[i], ref_v[i], ref_a[i] = sine_reference(t1[i] + ref_shift[i], ref_b, ref_w)
    freq = info[R_FREQ]
    if C[C_HAS_FREQ] != 0.0:
        exc_shift = W[W_EXC_SHIFT]
        for j in range(m):
            i = base + uint64(j)
            freq[i] = sweep_frequency_scalar(t1[i] + exc_shift[i])
    else:
        for j in range(m):
            freq[base + uint64(j)] = 0.0

    for j in range(m):
        _finish_env(truck, base + uint64(j), W, C, state, out, knots0, knots1, cmd, action, info, a_wk, dt)
    for i in range(lo, hi):
        if info[R_NONPHYS, i] != 0.0:  # the episode ends here: keep the outputs and the state finite
            for k in range(N_INFO):
                if not math.isfinite(info[k, i]):
                    info[k, i] = 0.0
            for k in range(n_state):
                if not math.isfinite(state[k, i]):
                    state[k, i] = 0.0

    # streaming episode metrics, on the (cleaned) info rows
    n_w = int(C[C_M_NSEC_W])
    n_hp = int(C[C_M_NSEC_HP])
    size_w = 2 * n_w * n
    o_w = int(C[C_M_OFF_SOS_W])
    o_hp = int(C[C_M_OFF_SOS_HP])
    accumulate_range(E, C[o_w:o_w + 6 * n_w].reshape((n_w, 6)), Z[:size_w], Z[size_w:2 * size_w],
                     C[o_hp:o_hp + 6 * n_hp].reshape((n_hp, 6)), Z[2 * size_w:], W[r_buf:r_buf + 4],
                     t1, info[R_XH], info[R_XHD], info[R_ACC], info[R_FACC], info[R_F], info[R_STROKE],
                     info[R_PL], info[R_Q], info[R_LIFT], info[R_TRATIO], C[C_M_T_WIN], C[C_M_FORCE_THR],
                     C[C_M_STROKE_LIMIT], C[C_M_ALPHA], C[C_M_ONE_M_ALPHA], C[C_M_DT], C[C_M_SUP_DT],
                     C[C_M_HAS_FORCE_LIMIT] != 0.0, True, C[C_M_HAS_STROKE_LIMIT] != 0.0, truck,
                     C[C_M_HAS_SUPPLY] != 0.0, truck, truck, lo, hi)

    # the period ends: its end becomes the next one's start
    duration = C[C_DURATION]
    for i in range(lo, hi):
        for k in range(n_knots):
            knots0[k, i] = knots1[k, i]
        W[W_T, i] = t1[i]
        W[W_PREV, i] = action[i]
        W[W_FACC, i] = info[R_FACC, i]
        W[W_TFRAC, i] = t1[i] / duration

    # observations (row-major (N, n_obs) float32), from the end-of-period values
    for i in range(lo, hi):
        _observe(W, C, obs, info, noise, i)


@kernel(error_model="numpy")
def _truck_block(W, P, C, action, obs, info, noise, E, Z, lo, hi):
    """One control step of truck envs ``lo .. hi`` (at most ``BLOCK``); see the module docstring."""
    state, knots0, knots1, out = _model_rows(W, C, True)
    herm, n_sub, amp = _begin_block(W, C, action, info, knots1, lo, hi)
    # the physics kernel (the one truck_step runs)
    _step_block(state, P, knots0, knots1, info[R_CMD], herm, n_sub, C[C_DT] / n_sub, lo, hi, out,
                C[C_TIRE_CONTACT] != 0.0, amp, C[C_EXC_OFF0], C[C_EXC_OFF1], W[W_T])
    _end_block(True, W, C, action, obs, info, noise, E, Z, lo, hi, state, knots0, knots1, out)


@kernel(error_model="numpy")
def _seat_only_block(W, P, C, action, obs, info, noise, E, Z, lo, hi):
    """One control step of seat-only envs ``lo .. hi`` (at most ``BLOCK``)."""
    state, knots0, knots1, out = _model_rows(W, C, False)
    herm, n_sub, amp = _begin_block(W, C, action, info, knots1, lo, hi)
    # the physics kernel (the one seat_only_step runs)
    _seat_block(state, P, knots0, knots1, info[R_CMD], C[C_DT] / n_sub, n_sub, herm, C[C_NONLINEAR] != 0.0, lo, hi,
                out, amp, W[W_T])
    _end_block(False, W, C, action, obs, info, noise, E, Z, lo, hi, state, knots0, knots1, out)


def _env_step_truck(W, P, C, action, obs, info, noise, E, Z):
    n = W.shape[1]
    for b in prange((n + BLOCK - 1) // BLOCK):
        lo = b * BLOCK
        _truck_block(W, P, C, action, obs, info, noise, E, Z, lo, min(n, lo + BLOCK))


def _env_step_seat_only(W, P, C, action, obs, info, noise, E, Z):
    n = W.shape[1]
    for b in prange((n + BLOCK - 1) // BLOCK):
        lo = b * BLOCK
        _seat_only_block(W, P, C, action, obs, info, noise, E, Z, lo, min(n, lo + BLOCK))


@kernel(python=True, error_model="numpy")
def _end_block_call_truck(W, C, action, obs, info, noise, E, Z, lo, hi):
    """:func:`_end_block` called as :func:`_truck_block` calls it (the same argument types, so
    the same compiled specialisation). Its one use: the first-use compile helper
    (:mod:`seat_env.envs._compile_helper`) calls it with ``lo == hi``, which compiles and caches
    ``_end_block`` in a second process while the user's process compiles the rest."""
    state, knots0, knots1, out = _model_rows(W, C, True)
    _end_block(True, W, C, action, obs, info, noise, E, Z, lo, hi, state, knots0, knots1, out)


@kernel(python=True, error_model="numpy")
def _end_block_call_seat_only(W, C, action, obs, info, noise, E, Z, lo, hi):
    """:func:`_end_block_call_truck` for :func:`_seat_only_block`'s call."""
    state, knots0, knots1, out = _model_rows(W, C, False)
    _end_block(False, W, C, action, obs, info, noise, E, Z, lo, hi, state, knots0, knots1, out)


#: ``{model: _end_block's call}``, for the compile helper.
END_BLOCK_CALLS = {"truck": _end_block_call_truck, "seat_only": _end_block_call_seat_only}


#: ``{model: (serial, threaded)}`` compiled steps: one per model, so a task compiles only its
#: own physics kernel (the serial variant for small batches, the single env's).
STEP_KERNELS = {"truck": serial_and_parallel(_env_step_truck),
                "seat_only": serial_and_parallel(_env_step_seat_only)}


#: The truck steps of batches below ``SMALL_BATCH`` envs (the single env), ``{literal sweep?:
#: step}``: the same code over the physics kernel whose helpers are not IR-inlined
#: (``truck.step_block_one``), so a first single-env step compiles in seconds rather than a
#: minute (docs/model.md, "Integrator"); without the literal sweep's path where the excitation
#: is another (``truck.step_block_one_interpolated``: less to compile, the same arithmetic).
SMALL_TRUCK_STEPS = {
    literal: rebound_copies({"_truck_block": _truck_block, "_env_step_truck": _env_step_truck}, suffix,
                            overrides={"_step_block": physics}, inline=("_truck_block",),
                            python=("_env_step_truck",), no_nrt=("_env_step_truck",))["_env_step_truck"]
    for literal, suffix, physics in ((True, "_small", step_block_one),
                                    (False, "_small_interpolated", step_block_one_interpolated))}


_truck_block_interpolated = rebound_copies({"_truck_block": _truck_block}, "_interpolated",
                                           overrides={"_step_block": step_block_interpolated})["_truck_block"]
#: The truck steps of batches of ``SMALL_BATCH`` envs or more, ``(serial, threaded)``, under every
#: excitation but the literal sweep: :data:`STEP_KERNELS`' truck step over the vectorised physics
#: kernel without that path (``truck.step_block_interpolated``), so a vector env's first step
#: compiles one RK4 substep form instead of two.
TRUCK_STEPS_INTERPOLATED = tuple(
    rebound_copies({"_env_step_truck": _env_step_truck}, f"_interpolated_{variant}",
                   overrides={"_truck_block": _truck_block_interpolated}, python=("_env_step_truck",),
                   parallel=parallel)["_env_step_truck"]
    for variant, parallel in (("serial", False), ("parallel", True)))


#: The serial seat-only step (batches below ``PARALLEL_MIN_N``) under every excitation but the
#: literal sweep: the same code over ``seat_only.seat_block_interpolated``, without that path.
SEAT_ONLY_STEP_INTERPOLATED = rebound_copies(
    {"_seat_only_block": _seat_only_block, "_env_step_seat_only": _env_step_seat_only}, "_interpolated",
    overrides={"_seat_block": seat_block_interpolated}, inline=("_seat_only_block",),
    python=("_env_step_seat_only",), no_nrt=("_env_step_seat_only",))["_env_step_seat_only"]


def is_literal_sweep(C) -> bool:
    """Whether the constants ``C`` of a task give it the literal sweep excitation."""
    return int(C[C_EXC_KIND]) == EXC_SWEEP_LITERAL


def step_kernel(model: str, n_envs: int, literal_sweep: bool):
    """The compiled step a batch of ``n_envs`` envs of ``model`` runs (threaded for large N);
    ``literal_sweep`` (:func:`is_literal_sweep` of its constants) False picks a step without
    that path (every truck step, and the seat-only serial step)."""
    if model == "truck" and n_envs < SMALL_BATCH:
        return SMALL_TRUCK_STEPS[bool(literal_sweep)]
    if model == "seat_only" and n_envs < PARALLEL_MIN_N and not literal_sweep:
        return SEAT_ONLY_STEP_INTERPOLATED
    kernels = TRUCK_STEPS_INTERPOLATED if model == "truck" and not literal_sweep else STEP_KERNELS[model]
    return kernels[1 if n_envs >= PARALLEL_MIN_N else 0]


@kernel(inline="always", error_model="numpy")  # called once in each reset kernel
def _reset_env(truck, W, C, obs, info, noise, i, state, knots0, out):
    """Env ``i``'s first info rows and observation once its outputs at rest are in ``out``."""
    W[W_FACC, i] = out[O_FLOOR_ACC, i] if truck else 0.0
    t = W[W_T, i]
    for k in range(N_INFO):
        info[k, i] = 0.0
    info[R_T, i] = t
    info[R_XHD, i], W[W_REF_V, i], W[W_REF_A, i] = sine_reference(t + W[W_REF_SHIFT, i], C[C_REF_AMP],
                                                                  C[C_REF_OMEGA])
    info[R_FREQ, i] = sweep_frequency_scalar(t + W[W_EXC_SHIFT, i]) if C[C_HAS_FREQ] != 0.0 else 0.0
    u = uint64(i)  # the index type the step passes: one specialisation of both serves them
    _write_measurements(info, u, _measure(truck, u, state, out, knots0, 0.0, 0.0))
    W[W_TFRAC, i] = t / C[C_DURATION]
    _observe(W, C, obs, info, noise, i)


@kernel(inline="always", error_model="numpy")  # called once in each reset kernel
def _start_knots(C, knots0, i, t):
    """Env ``i``'s sweep knots ``(z, ż)`` at its (shifted) start time ``t`` (s) into ``knots0``, by
    :func:`_begin_block`'s ``road.sweep.sweep_knot`` (bit for bit its ``sample``), so a reset
    does not compile the Python-side sampler. Other excitations' knots are sampled by the shell."""
    exc_kind = int(C[C_EXC_KIND])
    if exc_kind != EXC_EXTERNAL:
        tracks = int(C[C_EXC_TRACKS])
        amp = C[C_EXC_AMP]
        phase, rate = sweep_phase_rate(t, exc_kind == EXC_SWEEP_LITERAL)
        for k in range(tracks):
            knots0[k, i], knots0[tracks + k, i] = sweep_knot(amp, phase, rate, _track_offset(C, k))


@kernel(python=True, error_model="numpy")
def _env_reset_truck(W, P, C, obs, info, noise, index):
    state, knots0, _, out = _model_rows(W, C, True)
    unilateral = C[C_TIRE_CONTACT] != 0.0
    for j in range(index.shape[0]):
        i = index[j]
        _start_knots(C, knots0, i, W[W_T, i] + W[W_EXC_SHIFT, i])
        # the model's outputs at the reset state (spool command 0), by the step's own right-hand side
        r = eval_one(params_of_one(P, i, unilateral), state[0, i], state[1, i], state[2, i], state[3, i],
                     state[4, i], state[5, i], state[6, i], state[7, i], state[8, i], state[9, i], state[10, i],
                     state[11, i], knots0[0, i], knots0[1, i], knots0[2, i], knots0[3, i], 0.0)
        for k in range(N_TRUCK_OUT):
            out[k, i] = r[N_TRUCK_STATE + k]
        _reset_env(True, W, C, obs, info, noise, i, state, knots0, out)


@kernel(python=True, error_model="numpy")
def _env_reset_seat_only(W, P, C, obs, info, noise, index):
    state, knots0, _, out = _model_rows(W, C, False)
    nonlinear = C[C_NONLINEAR] != 0.0
    for j in range(index.shape[0]):
        i = index[j]
        _start_knots(C, knots0, i, W[W_T, i] + W[W_EXC_SHIFT, i])
        # the seat acceleration at the reset state (actuator force 0), by the step's own law
        out[0, i] = _accel(P, i, state[0, i], state[1, i], knots0[0, i], knots0[1, i], 0.0, nonlinear)
        _reset_env(False, W, C, obs, info, noise, i, state, knots0, out)


#: ``{model: compiled reset}``.
RESET_KERNELS = {"truck": _env_reset_truck, "seat_only": _env_reset_seat_only}


def env_reset(W, P, C, obs, info, noise, index):
    """The first observation and info rows of the envs ``index`` (int64 array) just reset.

    The shell has set their state and time (and the start knots of an excitation it samples);
    this computes a sweep's start knots, evaluates the model's outputs at that state (actuator
    command 0, by the same right-hand side as the physics step), the reference and the sweep
    frequency, then the same measurement rows and observation gather as a step. Only the envs
    in ``index`` are touched (their noise positions advance by one).
    """
    RESET_KERNELS["truck" if C[C_TRUCK] != 0.0 else "seat_only"](W, P, C, obs, info, noise, index)
